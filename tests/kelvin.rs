//! Kelvin functions against an independent high-precision source: Python mpmath.
//!
//! The reference tables below were generated with mpmath 1.3.0 at `mp.dps = 40` and pasted
//! here as literals (22 significant digits, more than an f64 holds). For `x ≤ 50` they are
//! mpmath's own Kelvin functions `mp.ber(0, x)`, `mp.bei(0, x)`, `mp.ker(0, x)`,
//! `mp.kei(0, x)` and their numerical derivatives `mp.diff(f, x)` (`mp.diff(f, x, 2)` for the
//! second derivatives); the generator asserted that these agree to 1e-28 with the Bessel
//! forms `ber + i bei = besseli(0, w)`, `ker + i kei = besselk(0, w)`,
//! `ber' + i bei' = e^{iπ/4}·besseli(1, w)`, `ker' + i kei' = −e^{iπ/4}·besselk(1, w)` with
//! `w = x·e^{iπ/4}`. For the scaled table (`x ≥ 50`), where mpmath's `ker` series fails to
//! converge, the Bessel forms were used, multiplied by `exp(∓x/√2)` in 40-digit arithmetic.
//! The generator, in essence:
//!
//! ```text
//! import mpmath as mp; mp.mp.dps = 40
//! w = x*mp.exp(1j*mp.pi/4)
//! vals = [mp.ber(0,x), mp.bei(0,x), mp.ker(0,x), mp.kei(0,x)]
//! ders = [mp.diff(lambda t: mp.ber(0,t), x), ...]                      # x ≤ 50
//! f, g = mp.besseli(0,w), mp.besselk(0,w)                              # all x
//! fp, gp = mp.exp(1j*mp.pi/4)*mp.besseli(1,w), -mp.exp(1j*mp.pi/4)*mp.besselk(1,w)
//! print(mp.nstr(v, 22))
//! ```
//!
//! Tolerance: each of ber, bei, ker, kei (and their derivatives) has infinitely many zeros,
//! where a componentwise relative error is meaningless (the tables deliberately include
//! points next to zeros: x = 2.848 ≈ first zero of ber, 7.238 ≈ second zero of ber, 15 ≈ a
//! zero of ker). So errors are measured relative to the *envelope* of the pair: the modulus
//! `|ber + i bei|` for ber and bei, `|ber' + i bei'|` for their derivatives, likewise for
//! ker/kei. Away from zeros this is the ordinary relative error up to a factor ≤ √2-ish.

// The tables keep mpmath's printed digits verbatim (more than an f64 holds).
#![allow(clippy::excessive_precision)]

use thinsheet::analysis::kelvin::{
    bei, bei_p, ber, ber_bei, ber_bei_scaled, ber_p, kei, kei_p, ker, ker_kei, ker_kei_scaled, ker_p, KelvinPair,
};

/// mpmath values, unscaled: [x, ber, bei, ker, kei, ber', bei', ker', kei'].
#[rustfmt::skip]
const UNSCALED: [[f64; 9]; 21] = [
    [0.01, 9.999999998437500000007e-1, 2.499999999956597222222e-5, 4.721121335628541271292, -7.852551357321915287968e-1, -6.249999999945746527778e-8, 4.999999999739583333334e-3, -9.999607338237707363851e+1, 2.610555759395424965274e-2],
    [0.1, 9.999984375000678168398e-1, 2.499999565972229003906e-3, 2.420473981038171421169, -7.768506465366610688702e-1, -6.249999457465283429181e-5, 4.999997395833401150173e-2, -9.960959394547499071924, 1.459748114285961821880e-1],
    [0.5, 9.990234639908382555545e-1, 6.249321838219945865037e-2, 8.559058721186342136916e-1, -6.715816950943676032268e-1, -7.812076147507733601057e-3, 2.499186211162102219854e-1, -1.819799753317352597258, 3.332037916033298400553e-1],
    [1.0, 9.843817812130868839656e-1, 2.495660400366597214194e-1, 2.867062087283160459542e-1, -4.949946365187199003471e-1, -6.244575217903096023586e-2, 4.973965114680973268571e-1, -6.946038911006905212308e-1, 3.523699133361705343891e-1],
    [1.9, 7.975241669915217897014e-1, 8.821223405745092970364e-1, -2.966140693732954194318e-2, -2.251422347880099634766e-1, -4.238445164986483842955e-1, 8.857369503741902769023e-1, -1.341281881327827828950e-1, 2.350656902129619654239e-1],
    [2.1, 6.986850014256353981008e-1, 1.065388160849286232192, -5.110650034423497038723e-2, -1.811726438301127898864e-1, -5.690607546531495012350e-1, 9.441813392778267582652e-1, -8.282337000027749646228e-2, 2.047896763600591725755e-1],
    [2.848, 1.250524790480899305171e-3, 1.798541265489887739289, -6.972146204348947243348e-2, -6.627889208819743908283e-2, -1.361887402417749585984, 9.443900157546030584150e-1, 1.350290360462260956204e-2, 1.076397746092534663806e-1],
    [3.0, -2.213802495986938888682e-1, 1.937586785266042766897, -6.702923330379869775200e-2, -5.112188404598678140247e-2, -1.569846632229404176774, 8.804823240578614530624e-1, 2.147618686773322110413e-2, 9.204305048030383728485e-2],
    [5.0, -6.230082478666357733185, 1.160343815502003780973e-1, -1.151172719949066247036e-2, 1.118758650986963965668e-2, -3.845339473262154523738, -4.354140514843110922486, 1.719340382839311279660e-2, -8.199865436307894680911e-4],
    [7.238, -1.474475128720420613585e-2, -2.506445532445562012927e+1, 1.952193042328764888441e-3, 1.945117795465521104566e-3, 1.776721265429130300780e+1, -1.596181915555182725095e+1, -1.339012196187985017108e-4, -2.889711291055226733047e-3],
    [8.0, 2.097395561073025606970e+1, -3.501672516488151242593e+1, 1.485834068518962537290e-3, 3.695839561259595925915e-4, 3.831132570089801858319e+1, -7.660318413649826508655, -8.797240991414723762334e-4, -1.336312914858890032348e-3],
    [10.0, 1.388404659416326472064e+2, 5.637045855390663823277e+1, 1.294663302148061221542e-4, -3.075245690881441990168e-4, 5.119525839359961138227e+1, 1.353093017159646135841e+2, -3.155969344208975021994e-4, 1.409138376126161306262e-4],
    [12.5, -4.325574962623391352088e+2, 6.535589197316416176839e+2, -5.002032136217098442041e-5, -1.013641248284213719045e-5, -7.508714717855683258059e+2, 1.294895338181141277216e+2, 3.016978394412561876606e-5, 4.296237309176477050143e-5],
    [15.0, -2.967254534635129211166e+3, -2.952707887344117275622e+3, -1.514347207347206959118e-8, 7.962894398377626618120e-6, 9.105533316976338725955e+1, -4.087755236846416412581e+3, 5.644678075955970079787e-6, -5.882222803057288350975e-6],
    [17.9, 2.836518116754168302773e+4, -8.992385360621043620983e+3, 8.331620392345574834466e-7, -4.324716362815744837507e-7, 2.561837380566285096562e+4, 1.396076597413391795940e+4, -9.180924060212025102256e-7, -2.715822774557039494915e-7],
    [18.1, 3.361916444003395999606e+4, -5.615981528055831783102e+3, 6.594864687226084173957e-7, -4.710731787580607025757e-7, 2.680735281594254150539e+4, 1.996770622964897961900e+4, -8.175848103349419472062e-7, -1.205066840640742597696e-7],
    [20.0, 4.748937026506176014506e+4, 1.147751973600662216154e+5, -7.715233109860961461142e-8, -1.858941511119437205269e-7, -4.880319784717097645945e+4, 1.118550252234971237761e+5, -7.501859210700241327344e-8, 1.906242756745311634536e-7],
    [25.0, 9.797716949735490281129e+3, -3.808789911444035686789e+6, 3.723291313643294851623e-9, 3.702703535252624073426e-9, 2.700522317949955256236e+6, -2.609578748882299607362e+6, -8.800288435651694579656e-11, -5.325000983640310090624e-9],
    [30.0, -4.611760257798499950568e+7, 1.099557131825060993008e+8, -1.293826937602080309472e-10, -5.289996606628323937431e-11, -1.095986790744419302728e+8, 4.329223721937073166465e+7, 5.622018773895056712458e-11, 1.297819134108354954560e-10],
    [40.0, -1.125966968720740749926e+11, 4.562813028564125776165e+10, -9.474811649099432498284e-14, 4.011081399400741670710e-14, -1.104707881098525011041e+11, -4.793324327388890508916e+10, 9.654092596115189836150e-14, 3.814028992938505841348e-14],
    [50.0, -1.176239685123574423317e+14, -5.019264625446221370664e+13, -2.915077089396798271751e-17, 7.255813220365598959938e-17, -4.649892379294299690074e+13, -1.181648452858648623522e+14, 7.221202712795426214350e-17, -3.141565492509425375339e-17],
];

/// mpmath values, scaled: [x, ber·e^{−x/√2}, bei·e^{−x/√2}, ker·e^{x/√2}, kei·e^{x/√2}, then
/// ber', bei' times e^{−x/√2} and ker', kei' times e^{x/√2}].
#[rustfmt::skip]
const SCALED: [[f64; 9]; 5] = [
    [50.0, -5.198369772610670175336e-2, -2.218254819970001164540e-2, -6.595970482532729617280e-2, 1.641779217516524724292e-1, -2.055011431439394792215e-2, -5.222273722678574645692e-2, 1.633947867630488816616e-1, -7.108447777558910062852e-2],
    [100.0, 1.439242458179878909890e-2, 3.724544767143065522408e-2, -5.067842486179141287688e-2, -1.145072855527555597450e-1, -1.623195082543925263334e-2, 3.632706227574909142565e-2, -4.488187393156446630011e-2, 1.173759021329808909488e-1],
    [500.0, 4.736595302694444932205e-3, 1.720427593137641239858e-2, -2.768645679108746612730e-2, -4.872311814570071236277e-2, -8.820725888013052315633e-3, 1.549733015561552362937e-2, -1.484750640676893743738e-2, 5.407844423842909016133e-2],
    [2000.0, 8.872697647492188086020e-3, 9.272227527924194993359e-4, 1.764884672116340516158e-2, -2.176802599780969578788e-2, 5.616080786813690974994e-3, 6.929358540152002946725e-3, -2.787635029511527500038e-2, 2.918140735216878396933e-3],
    [10000.0, -1.985179720493555822997e-3, 3.460467762870332705351e-3, -1.209697330144243402921e-2, -3.277208087137626070400e-3, -3.850555005756453005310e-3, 1.043013150766336149511e-3, 6.237120626584650275753e-3, 1.087135178325546164689e-2],
];

/// mpmath second derivatives `mp.diff(f, x, 2)`: [x, ber'', bei'', ker'', kei''].
#[rustfmt::skip]
const SECOND: [[f64; 5]; 4] = [
    [0.7, -9.183032168873014397246e-2, 4.968740497661435344948e-1, 2.303523051041905780486, 5.236473757669405708484e-2],
    [4.0, -1.509026831989638983440, -2.440632197100899100404, -1.006802175049955688526e-2, -4.215650134747377235268e-2],
    [10.0, -6.148998439326659937100e+1, 1.253095357700361858480e+2, 3.390842625302339492367e-4, 1.153749464535445090916e-4],
    [30.0, -1.063024238800247016251e+8, -4.756067715196402389451e+7, 5.102595980831822047016e-11, -1.337087575405692141291e-10],
];

/// Error of a computed pair against a reference row, each component relative to the envelope
/// of its pair. `r` = [ber, bei, ker, kei, ber', bei', ker', kei'] (possibly scaled).
fn envelope_errors(first: KelvinPair, second: KelvinPair, r: &[f64]) -> [f64; 8] {
    let got = [first.re, first.im, second.re, second.im, first.re_p, first.im_p, second.re_p, second.im_p];
    let env = [
        r[0].hypot(r[1]),
        r[0].hypot(r[1]),
        r[2].hypot(r[3]),
        r[2].hypot(r[3]),
        r[4].hypot(r[5]),
        r[4].hypot(r[5]),
        r[6].hypot(r[7]),
        r[6].hypot(r[7]),
    ];
    let mut e = [0.0; 8];
    for i in 0..8 {
        e[i] = (got[i] - r[i]).abs() / env[i];
    }
    e
}

const NAMES: [&str; 8] = ["ber", "bei", "ker", "kei", "ber'", "bei'", "ker'", "kei'"];

#[test]
fn unscaled_values_match_mpmath_to_1e14() {
    // The README's claim: 1e-14 relative to the envelope on 0 < x ≤ 50 (measured 6.9e-15 on
    // 2026-12-15).
    let mut worst = 0.0_f64;
    for row in &UNSCALED {
        let x = row[0];
        let e = envelope_errors(ber_bei(x), ker_kei(x), &row[1..]);
        for (i, err) in e.iter().enumerate() {
            assert!(*err <= 1e-14, "{}({x}): error {err:e} relative to envelope", NAMES[i]);
            worst = worst.max(*err);
        }
    }
    println!("worst envelope-relative error on 0 < x ≤ 50: {worst:e}");
}

#[test]
fn plain_relative_error_away_from_zeros() {
    // Where a component is not small compared to its envelope (≥ 0.1 of it), the ordinary
    // relative error is at most 10× the envelope error: ≤ 1e-13.
    let mut worst = 0.0_f64;
    for row in &UNSCALED {
        let x = row[0];
        let k = ber_bei(x);
        let g = ker_kei(x);
        let got = [k.re, k.im, g.re, g.im, k.re_p, k.im_p, g.re_p, g.im_p];
        for i in 0..8 {
            let env = if i % 4 < 2 {
                row[1 + 4 * (i / 4)].hypot(row[2 + 4 * (i / 4)])
            } else {
                row[3 + 4 * (i / 4)].hypot(row[4 + 4 * (i / 4)])
            };
            let want = row[1 + i];
            if want.abs() > 0.1 * env {
                let rel = (got[i] - want).abs() / want.abs();
                assert!(rel <= 1e-13, "{}({x}): relative error {rel:e}", NAMES[i]);
                worst = worst.max(rel);
            }
        }
    }
    println!("worst plain relative error away from zeros: {worst:e}");
}

#[test]
fn scalar_functions_equal_pair_fields() {
    for x in [0.3, 2.0, 9.5, 18.0, 33.0] {
        let k = ber_bei(x);
        let g = ker_kei(x);
        assert_eq!([ber(x), bei(x), ber_p(x), bei_p(x)], [k.re, k.im, k.re_p, k.im_p]);
        assert_eq!([ker(x), kei(x), ker_p(x), kei_p(x)], [g.re, g.im, g.re_p, g.im_p]);
    }
}

#[test]
fn scaled_values_match_mpmath_up_to_1e4() {
    for row in &SCALED {
        let x = row[0];
        let e = envelope_errors(ber_bei_scaled(x), ker_kei_scaled(x), &row[1..]);
        // The phase x/√2 is an f64: its rounding (half an ulp of x/√2 and of 1/√2, together
        // ≤ 1.6e-16·x) is an absolute phase error, i.e. an envelope-relative error of the
        // same size, on top of the 1e-14 of the unscaled forms. Measured 2026-12-15: 1.2e-15
        // at x = 50, 1.3e-14 at 500, 5.2e-14 at 2000, 6.9e-13 at 10⁴.
        let bound = 1e-14 + 2e-16 * x;
        for (i, err) in e.iter().enumerate() {
            assert!(*err <= bound, "scaled {}({x}): error {err:e} above {bound:e}", NAMES[i]);
        }
        println!("x = {x}: worst scaled error {:e}", e.iter().cloned().fold(0.0, f64::max));
    }
    // Unscaled at 1e4 would overflow/underflow; the scaled forms are finite and O(x^{-1/2}).
    let k = ber_bei_scaled(1e4);
    let g = ker_kei_scaled(1e4);
    assert!(k.re.is_finite() && g.re.is_finite() && k.re.abs() < 0.1 && g.re.abs() < 0.1);
    assert!(ber(1e4).is_infinite() && ker(1e4) == 0.0);
}

#[test]
fn scaled_and_unscaled_agree_on_0_to_50() {
    let mut x = 0.02;
    while x <= 50.0 {
        let e1 = (-x * std::f64::consts::FRAC_1_SQRT_2).exp();
        let (k, ks) = (ber_bei(x), ber_bei_scaled(x));
        let (g, gs) = (ker_kei(x), ker_kei_scaled(x));
        let env = k.re.hypot(k.im) * e1;
        let envp = k.re_p.hypot(k.im_p) * e1;
        assert!((k.re * e1 - ks.re).abs() <= 1e-14 * env && (k.im * e1 - ks.im).abs() <= 1e-14 * env);
        assert!((k.re_p * e1 - ks.re_p).abs() <= 1e-14 * envp);
        let genv = gs.re.hypot(gs.im);
        assert!((g.re / e1 - gs.re).abs() <= 1e-14 * genv && (g.im / e1 - gs.im).abs() <= 1e-14 * genv);
        x *= 1.07;
    }
}

/// The Wronskian of I0 and K0, `I0(w)K1(w) + I1(w)K0(w) = 1/w`, reads in Kelvin functions
/// `f·g' − f'·g = −1/x` with `f = ber + i bei`, `g = ker + i kei`; the exponential scale
/// factors cancel, so it holds for the scaled pairs too. Checked on a dense grid through all
/// algorithm switch points up to x = 1e4.
#[test]
fn wronskian_identity_on_dense_grid() {
    let mut worst = 0.0_f64;
    let mut x = 0.01;
    while x <= 1e4 {
        let f = ber_bei_scaled(x);
        let g = ker_kei_scaled(x);
        // (a + ib)(c + id) with f = (f.re, f.im), g' = (g.re_p, g.im_p), etc.
        let w_re = (f.re * g.re_p - f.im * g.im_p) - (f.re_p * g.re - f.im_p * g.im);
        let w_im = (f.re * g.im_p + f.im * g.re_p) - (f.re_p * g.im + f.im_p * g.re);
        let size = f.re.hypot(f.im) * g.re_p.hypot(g.im_p) + f.re_p.hypot(f.im_p) * g.re.hypot(g.im);
        let err = (w_re + 1.0 / x).hypot(w_im) / size;
        assert!(err < 1e-13, "Wronskian at x = {x}: {err:e}");
        worst = worst.max(err);
        x *= 1.013;
    }
    println!("worst Wronskian error: {worst:e}");
}

#[test]
fn second_derivatives_from_kelvin_equation_match_mpmath() {
    for row in &SECOND {
        let x = row[0];
        let (br, bi) = ber_bei(x).second_derivatives(x);
        let (kr, ki) = ker_kei(x).second_derivatives(x);
        let env1 = row[1].hypot(row[2]);
        let env2 = row[3].hypot(row[4]);
        let errs = [(br - row[1]) / env1, (bi - row[2]) / env1, (kr - row[3]) / env2, (ki - row[4]) / env2];
        let w = errs.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        println!("x = {x}: worst second-derivative error {w:e} of the envelope");
        // From the Kelvin equation f'' = −f'/x ∓ f: the value and derivative errors (1e-14
        // each) and two roundings; measured below 1e-14.
        assert!(w <= 3e-14, "second derivatives at x = {x}: {errs:?}");
    }
}

#[test]
fn abramowitz_stegun_table_values() {
    // A&S Table 9.12 at x = 1 (8 decimals), the conventions check named in A&S §9.9.
    assert!((ber(1.0) - 0.984_381_78).abs() < 5e-9);
    assert!((bei(1.0) - 0.249_566_04).abs() < 5e-9);
    assert!((ker(1.0) - 0.286_706_21).abs() < 5e-9);
    assert!((kei(1.0) + 0.494_994_64).abs() < 5e-9);
}
