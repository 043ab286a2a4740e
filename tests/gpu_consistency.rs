//! The GPU backend against the CPU reference (on lavapipe in CI: WGPU_BACKEND=vulkan).
//!
//! A test that finds no adapter fails with the how-to message; it never skips. Each test
//! prints the adapter it ran on.

use thinsheet::backend::cpu::CpuBackend;
use thinsheet::backend::gpu::{self, kernels, GpuBackend, GpuError, GpuOptions, Precision};
use thinsheet::backend::{Backend, Eval};
use thinsheet::config::SceneConfig;
use thinsheet::scene::Scene;

fn scene(text: &str) -> Scene {
    Scene::build(&SceneConfig::from_toml(text, "test.toml").unwrap_or_else(|e| panic!("{e}")))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn open(s: &Scene, opts: GpuOptions) -> GpuBackend {
    let b = GpuBackend::new(s.model.clone(), &opts).unwrap_or_else(|e| panic!("GPU backend unavailable: {e}"));
    println!("{}", b.describe());
    b
}

fn opts(p: Precision) -> GpuOptions {
    GpuOptions { precision: p, ..Default::default() }
}

fn dcone(rings: usize, h: f64, perturb: f64, seed: u64) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.1\n\
         [initial]\nshape = \"cone\"\ndepth = 0.1\nperturb = {perturb}\nseed = {seed}\n"
    )
}

fn dcone_force(rings: usize, h: f64, perturb: f64, seed: u64) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.5\n\
         [[lattice.density]]\nr = 0.0\nw = 0.2\ns = -0.01\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"force\"\nforce = 1e-6\n\
         [initial]\nshape = \"cone\"\ndepth = 0.08\nperturb = {perturb}\nseed = {seed}\n"
    )
}

fn ccone(rings: usize, h: f64, perturb: f64, seed: u64) -> String {
    format!(
        "[lattice]\nkind = \"cone\"\nrings = {rings}\nside = 1.5\nhalf_angle_deg = 84.29\nboundary_bending = \"ghost\"\n\
         [material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [container]\nradius = 1.0\n[loading]\nmode = \"deflection\"\ndeflection = 0.05\n\
         [initial]\nshape = \"cone\"\nperturb = {perturb}\nseed = {seed}\n"
    )
}

fn free_sheet(rings: usize, h: f64, perturb: f64, seed: u64) -> String {
    format!(
        "[lattice]\nkind = \"disk\"\nrings = {rings}\nside = 1.0\n[material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n\
         [loading]\nmode = \"none\"\n[initial]\nshape = \"sphere\"\nradius = 2.0\nperturb = {perturb}\nseed = {seed}\n"
    )
}

/// Every scene kind, with small random deformations (1e-3 to 1e-2 of the spacing) of a
/// cone (or sphere): deflection control (held centre, rim wall), force control (push,
/// wall, variable density), c-cone (seam, ghost boundary bending), free sheet (no wall).
fn scenes() -> Vec<(String, Scene)> {
    let mut v = Vec::new();
    for (i, amp) in [1e-3, 1e-2].iter().enumerate() {
        let seed = 11 + i as u64;
        v.push((format!("d-cone deflection, perturb {amp}"), scene(&dcone(8, 0.01, *amp, seed))));
        v.push((format!("d-cone force, perturb {amp}"), scene(&dcone_force(7, 0.01, *amp, seed))));
        v.push((format!("c-cone deflection, perturb {amp}"), scene(&ccone(8, 0.01, *amp, seed))));
        v.push((format!("free sphere cap, perturb {amp}"), scene(&free_sheet(6, 0.02, *amp, seed))));
    }
    v
}

fn cpu_eval(s: &Scene, x: &[f64]) -> (Eval, Vec<f64>) {
    let mut b = CpuBackend::new(s.model.clone());
    let (xv, gv) = (b.alloc(), b.alloc());
    b.upload(xv, x);
    let e = b.evaluate(xv, gv);
    (e, b.download(gv))
}

fn gpu_eval(b: &mut GpuBackend, x: &[f64]) -> (Eval, Vec<f64>) {
    let (xv, gv) = (b.alloc(), b.alloc());
    b.upload(xv, x);
    let e = b.evaluate(xv, gv);
    let g = b.download(gv);
    b.health().unwrap();
    (e, g)
}

fn terms(e: &Eval) -> [(&'static str, f64); 6] {
    let en = e.energy;
    [
        ("stretching", en.stretching),
        ("bending_mean", en.bending_mean),
        ("bending_gauss", en.bending_gauss),
        ("rim", en.rim),
        ("push", en.push),
        ("reaction", e.reaction),
    ]
}

/// The f32 rounding unit, 2⁻²⁴.
const U32: f64 = 1.0 / 16_777_216.0;

/// Componentwise bound on the f32 gradient's error, from backward error analysis. The
/// positions handed to the device are f32 already, so a coordinate difference of two points
/// (an edge, a hinge or patch vector) is rounded relative to its own length: every elastic
/// kernel works on quantities of the local spacing s and adds O(u) relative errors (squared
/// lengths, the 3×3 strain and curvature operators, stresses, the chain rule, the gather of
/// ≤ ~12 terms per component; rest lengths and operators are stored with relative error u),
/// u = 2⁻²⁴. So the f32 elastic gradient is the exact one at positions moved by ≤ c·u·s per
/// point. The wall and the push read absolute positions (the radius √(x²+y²) − R, z₁ + a),
/// rounded to u·X with X = max|x|. The error of component i is then ≤ c·u·(Σ_j |H^el_ij| s_j
/// + Σ_j |H^ext_ij| X) with the exact Hessians of the elastic and the external terms.
/// c = 16: the ~16 roundings along the longest path, each ≤ u, taken as if aligned (a worst
/// case; they accumulate like a random walk in practice, so the measured error sits well
/// below: 2.0–2.7% of the bound, which is ≈ 2·10⁻⁴ of max |g|, on lavapipe, 2026-12-15). A
/// wrong kernel shows far above it.
fn f32_gradient_bound(s: &Scene, x: &[f64]) -> Vec<f64> {
    const C: f64 = 16.0;
    let mut elastic = s.model.clone();
    (elastic.wall, elastic.push) = (None, None);
    let mut external = s.model.clone();
    (external.material.stretch, external.material.kappa, external.material.kappa_g) = (0.0, 0.0, 0.0);
    let spacing: Vec<f64> = s.model.local_spacing().iter().flat_map(|&a| [a; 3]).collect();
    let reach_el = abs_hessian_times(&elastic, x, &spacing);
    let reach_ext = abs_hessian_times(&external, x, &vec![max_abs(x); x.len()]);
    reach_el.iter().zip(&reach_ext).map(|(e, w)| C * U32 * (e + w)).collect()
}

/// |H| w for the exact Hessian H of model m at x (|·| entrywise).
fn abs_hessian_times(m: &thinsheet::model::Model, x: &[f64], w: &[f64]) -> Vec<f64> {
    use thinsheet::model::hessian::{HessianKind, HessianPattern};
    let p = HessianPattern::new(m, HessianKind::Exact);
    let h: Vec<f64> = p.assemble(m, x).iter().map(|v| v.abs()).collect();
    p.multiply(&h, w)
}

/// max_i |g_i − c_i| / bound_i over the free components: ≤ 1 when the bound holds.
fn worst_against_bound(s: &Scene, cpu: &[f64], gpu: &[f64], bound: &[f64]) -> f64 {
    (0..cpu.len()).filter(|&i| !s.model.held[i / 3]).map(|i| (cpu[i] - gpu[i]).abs() / bound[i]).fold(0.0, f64::max)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[test]
fn gpu_f64_evaluation_matches_the_cpu() {
    for (name, s) in scenes() {
        let mut b = open(&s, opts(Precision::F64));
        let (ec, gc) = cpu_eval(&s, &s.initial);
        let (eg, gg) = gpu_eval(&mut b, &s.initial);
        let tot = ec.energy.total();
        let rel = (eg.energy.total() - tot).abs() / tot.abs();
        println!("{name}: E = {tot:.6e}, GPU−CPU relative {rel:.2e}");
        assert!(rel <= 1e-12, "{name}: total energy GPU {} vs CPU {tot} (rel {rel:e})", eg.energy.total());
        for ((t, c), (_, g)) in terms(&ec).iter().zip(terms(&eg).iter()) {
            let scale = c.abs().max(1e-300);
            assert!((g - c).abs() <= 1e-12 * scale, "{name}: {t}: GPU {g:e} vs CPU {c:e}");
        }
        let gmax = max_abs(&gc);
        let worst = gc.iter().zip(&gg).map(|(c, g)| (c - g).abs()).fold(0.0f64, f64::max);
        println!("{name}: max |g| = {gmax:.3e}, worst component difference {:.2e} of it", worst / gmax);
        assert!(worst <= 1e-10 * gmax, "{name}: gradient differs by {worst:e} (max |g| {gmax:e})");
    }
}

#[test]
fn gpu_f32_energy_is_within_1e_minus_5_and_the_gradient_within_its_rounding_bound() {
    // h/R = 0.01. Positions rounded to f32 first (what the device holds), so the test
    // measures the f32 evaluation, not the rounding of the input.
    for (acc_f32, label) in [(false, "f64 reductions"), (true, "f32 reductions")] {
        for text in [dcone(8, 0.01, 0.01, 3), ccone(8, 0.01, 0.01, 4), dcone_force(7, 0.01, 0.01, 5)] {
            let s = scene(&text);
            let x: Vec<f64> = s.initial.iter().map(|&v| v as f32 as f64).collect();
            let mut b =
                open(&s, GpuOptions { precision: Precision::F32, f32_accumulation: acc_f32, ..Default::default() });
            let (ec, gc) = cpu_eval(&s, &x);
            let (eg, gg) = gpu_eval(&mut b, &x);
            let tot = ec.energy.total();
            let rel = (eg.energy.total() - tot).abs() / tot.abs();
            let gerr = gc.iter().zip(&gg).map(|(c, g)| (c - g).abs()).fold(0.0f64, f64::max) / max_abs(&gc);
            let (e64, _) = cpu_eval(&s, &s.initial);
            let rel_unrounded = (eg.energy.total() - e64.energy.total()).abs() / e64.energy.total().abs();
            let used = worst_against_bound(&s, &gc, &gg, &f32_gradient_bound(&s, &x));
            println!("f32 ({label}): E rel error {rel:.2e} ({rel_unrounded:.2e} against the unrounded f64 positions), gradient error {gerr:.2e} of max |g|, {used:.2e} of its rounding bound");
            assert!(used <= 1.0, "f32 ({label}): the gradient error exceeds its rounding bound {used:.2e}-fold");
            assert!(rel <= 1e-5, "f32 ({label}): energy {} vs {tot} (rel {rel:e})", eg.energy.total());
            assert!(
                rel_unrounded <= 1e-5,
                "f32 ({label}): energy {} vs unrounded {} (rel {rel_unrounded:e})",
                eg.energy.total(),
                e64.energy.total()
            );
        }
    }
}

#[test]
fn two_gpu_runs_are_bitwise_identical() {
    let s = scene(&dcone_force(8, 0.01, 0.01, 7));
    for p in [Precision::F32, Precision::F64] {
        let mut b1 = open(&s, opts(p));
        let mut b2 = open(&s, opts(p));
        let (e1, g1) = gpu_eval(&mut b1, &s.initial);
        let (e1b, g1b) = gpu_eval(&mut b1, &s.initial);
        let (e2, g2) = gpu_eval(&mut b2, &s.initial);
        for (a, b) in [(&e1, &e1b), (&e1, &e2)] {
            for ((t, x), (_, y)) in terms(a).iter().zip(terms(b).iter()) {
                assert_eq!(x.to_bits(), y.to_bits(), "{p:?}: {t} differs between runs: {x:e} vs {y:e}");
            }
        }
        for (a, b) in [(&g1, &g1b), (&g1, &g2)] {
            assert!(
                a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits()),
                "{p:?}: gradients differ between runs"
            );
        }
        let (va, vb) = (b1.alloc(), b1.alloc());
        b1.upload(va, &s.initial);
        b1.upload(vb, &g1);
        let d1 = b1.dot(va, vb);
        let d2 = b1.dot(va, vb);
        assert_eq!(d1.to_bits(), d2.to_bits(), "{p:?}: dot differs between runs");
    }
}

#[test]
fn vector_operations_match_the_cpu() {
    let s = scene(&dcone(6, 0.02, 0.01, 9));
    let n = 3 * s.model.n_points;
    let mut r = Lcg(42);
    let data: Vec<Vec<f64>> = (0..4).map(|_| (0..n).map(|_| r.next()).collect()).collect();
    let mut cap: Vec<f64> = (0..n).map(|_| 0.02 + 0.01 * r.next()).collect();
    for p in 0..s.model.n_points {
        let c = cap[3 * p];
        cap[3 * p + 1] = c;
        cap[3 * p + 2] = c;
    }
    let mut g = open(&s, opts(Precision::F64));
    let mut c = CpuBackend::new(s.model.clone());
    fn setup<B: Backend>(b: &mut B, data: &[Vec<f64>], cap: &[f64]) -> Vec<thinsheet::backend::Vector> {
        let mut v: Vec<_> = data
            .iter()
            .map(|d| {
                let h = b.alloc();
                b.upload(h, d);
                h
            })
            .collect();
        let h = b.alloc();
        b.upload(h, cap);
        v.push(h);
        v
    }
    fn ops<B: Backend>(b: &mut B, v: &[thinsheet::backend::Vector]) -> (Vec<f64>, Vec<Vec<f64>>) {
        let mut s = vec![b.dot(v[0], v[1]), b.dot(v[2], v[2])];
        let (m, r) = b.point_norms(v[3]);
        s.push(m);
        s.push(r);
        b.axpby(0.3, v[0], -1.7, v[1]);
        b.axpby(0.25, v[2], 0.5, v[2]);
        b.axpy_weighted(-0.7, v[3], v[0], v[2]);
        b.copy(v[1], v[3]);
        b.step_capped(v[0], v[2], 0.9, v[4]);
        s.push(b.dot(v[1], v[2]));
        (s, v.iter().map(|&h| b.download(h)).collect())
    }
    let vg = setup(&mut g, &data, &cap);
    let vc = setup(&mut c, &data, &cap);
    let (sg, dg) = ops(&mut g, &vg);
    let (sc, dc) = ops(&mut c, &vc);
    for (i, (a, b)) in sg.iter().zip(&sc).enumerate() {
        assert!((a - b).abs() <= 1e-13 * b.abs().max(1.0), "scalar {i}: GPU {a} vs CPU {b}");
    }
    for (i, (a, b)) in dg.iter().zip(&dc).enumerate() {
        let d = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(d <= 1e-15, "vector {i}: GPU and CPU differ by {d:e}");
    }
    println!("syncs on the GPU: {}", g.syncs());
    assert!(g.syncs() >= 6);
}

/// Deterministic pseudo-random numbers in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[test]
fn every_shader_variant_compiles() {
    let report = gpu::compile_all_variants(&GpuOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    println!("adapter: {}", report.adapter);
    for (variant, kernel) in &report.compiled {
        println!("  compiled {kernel} [{variant}]");
    }
    let variants = kernels::variants(report.has_f64);
    assert_eq!(report.compiled.len(), variants.len() * kernels::Kernel::ALL.len());
    assert!(report.has_f64, "the CI adapter (lavapipe) has f64; this one does not: {}", report.adapter);
}

/// Built-in function calls of a WGSL source (comments removed): identifiers followed by
/// `(` that are neither declared functions, types, conversions nor keywords.
fn builtin_calls(src: &str) -> Vec<String> {
    let text: String = src.lines().map(|l| l.split("//").next().unwrap()).collect::<Vec<_>>().join("\n");
    // Declared functions, and structs (their constructors look like calls).
    let name_after = |kw: &str, end: char| -> Vec<String> {
        text.split(kw).skip(1).map(|s| s.split(end).next().unwrap().trim().to_string()).collect()
    };
    let mut declared = name_after("fn ", '(');
    declared.extend(name_after("struct ", '{'));
    let skip = [
        "if", "for", "while", "return", "loop", "switch", "real", "acc", "f32", "f64", "u32", "i32", "bool", "vec2",
        "vec3", "vec4", "array",
    ];
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if (b[i].is_ascii_alphabetic() || b[i] == b'_')
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_' || b[i - 1] == b'@'))
        {
            let start = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            let id = &text[start..i];
            let mut j = i;
            while j < b.len() && b[j] == b' ' {
                j += 1;
            }
            if j < b.len() && b[j] == b'(' && !skip.contains(&id) && !declared.iter().any(|d| d == id) {
                out.push(id.to_string());
            }
        } else {
            i += 1;
        }
    }
    out
}

#[test]
fn shaders_call_only_exactly_rounded_builtins() {
    for (file, src) in kernels::SHADER_FILES {
        // Every file with the shared snippets a kernel may be assembled with.
        let mut all = format!("{}\n{}\n{}\n", kernels::COMMON, kernels::PHYSICS, kernels::REDUCE_PARTIALS);
        all.push_str(src);
        for call in builtin_calls(&all) {
            assert!(
                kernels::ALLOWED_BUILTINS.contains(&call.as_str()),
                "{file}: calls built-in `{call}`, which is not checked against the CPU"
            );
        }
    }
}

fn ulps(a: f64, b: f64) -> f64 {
    if a == b {
        return 0.0;
    }
    (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE))
}

fn ulps32(a: f64, b: f64) -> f64 {
    if a == b {
        return 0.0;
    }
    (a - b).abs() / (f32::EPSILON as f64 * b.abs().max(f32::MIN_POSITIVE as f64))
}

/// Inputs for the built-in check: random magnitudes over many decades and signs, the
/// atan2 cases (axes, diagonals, the tan(π/8) fold, near-equal pairs, tiny and huge).
fn check_inputs() -> (Vec<f64>, Vec<f64>) {
    let mut r = Lcg(7);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..3000 {
        let ea = (r.next() * 30.0).round();
        let eb = (r.next() * 30.0).round();
        a.push(r.next() * 10f64.powf(ea / 3.0));
        b.push(r.next() * 10f64.powf(eb / 3.0));
    }
    for _ in 0..2000 {
        // angles all around the circle at several radii
        let t = r.next() * std::f64::consts::PI;
        let rad = 10f64.powf(r.next() * 6.0);
        a.push(rad * t.sin());
        b.push(rad * t.cos());
    }
    let t8 = std::f64::consts::FRAC_PI_8.tan();
    for (y, x) in [
        (0.0, 1.0),
        (1.0, 0.0),
        (0.0, -1.0),
        (-1.0, 0.0),
        (1.0, 1.0),
        (-1.0, 1.0),
        (1.0, -1.0),
        (-1.0, -1.0),
        (t8, 1.0),
        (t8 * (1.0 + 1e-15), 1.0),
        (t8 * (1.0 - 1e-15), 1.0),
        (1.0, t8),
        (1e-300, 1.0),
        (1.0, 1e-300),
        (1e-20, -1.0),
        (-1e-20, -1.0),
        (3.0, 3.0 * (1.0 + 1e-16)),
        (1e200, 3e199),
        (2.5e-8, 0.999999),
        (0.0, 0.0),
    ] {
        a.push(y);
        b.push(x);
    }
    (a, b)
}

fn atan_fdlibm_kernel(t: f64) -> f64 {
    t.atan()
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[test]
fn f64_builtins_and_atan2_match_the_cpu() {
    let s = scene(&dcone(3, 0.02, 0.0, 1));
    let mut g = open(&s, opts(Precision::F64));
    let (a, b) = check_inputs();
    let (out, out_acc) = g.check_builtins(&a, &b).unwrap();
    let mut worst_atan2: f64 = 0.0;
    let mut worst = [0.0f64; 16];
    for i in 0..a.len() {
        let (x, y) = (a[i], b[i]);
        let o = &out[16 * i..16 * i + 16];
        let c = cross3([x, y, 1.0], [y, 2.0, x]);
        let exact = [
            x + y,
            x - y,
            x * y,
            x / y,
            x.abs().sqrt(),
            x.abs(),
            x.min(y),
            x.max(y),
            if x < y { y } else { x },
            x.atan2(y),
            -x,
            x * y + y * x + x * y,
            c[0],
            c[1],
            c[2],
            if x.abs() <= 0.4142 { atan_fdlibm_kernel(x) } else { o[15] },
        ];
        for k in 0..16 {
            let err = match k {
                // sums of products may be contracted to fma by a driver: compare with the
                // magnitude of the terms
                11 => (o[k] - exact[k]).abs() / (3.0 * (x * y).abs() * f64::EPSILON).max(f64::MIN_POSITIVE),
                12..=14 => (o[k] - exact[k]).abs() / ((x * y).abs() + 2.0 * x.abs().max(y.abs()) + 1.0) / f64::EPSILON,
                _ => ulps(o[k], exact[k]),
            };
            worst[k] = worst[k].max(err);
        }
        let ea = ulps(o[9], exact[9]);
        if ea > worst_atan2 {
            worst_atan2 = ea;
        }
        assert!(ea <= 4.0, "atan2({x:e}, {y:e}): GPU {:e} vs CPU {:e} ({ea} ulp)", o[9], exact[9]);
        let oa = &out_acc[4 * i..4 * i + 4];
        assert_eq!(oa[0], x + y);
        assert_eq!(oa[1], x.abs().sqrt());
        assert_eq!(oa[3], x.max(y));
    }
    let names = [
        "+",
        "−",
        "×",
        "÷",
        "sqrt",
        "abs",
        "min",
        "max",
        "select",
        "atan2r",
        "neg",
        "dot3",
        "cross3.x",
        "cross3.y",
        "cross3.z",
        "atan kernel",
    ];
    for k in 0..16 {
        println!("f64 {:>12}: worst {:.2} ulp", names[k], worst[k]);
    }
    // + − × abs min max select neg exact; ÷ and sqrt correctly rounded on lavapipe, within
    // 1 ulp allowed elsewhere; atan2 within 4 ulp (measured about 1 on lavapipe).
    for k in [0, 1, 2, 5, 6, 7, 8, 10] {
        assert_eq!(worst[k], 0.0, "f64 {} is not exact", names[k]);
    }
    for k in [3, 4] {
        assert!(worst[k] <= 1.0, "f64 {}: {} ulp", names[k], worst[k]);
    }
    for k in 11..15 {
        assert!(worst[k] <= 4.0, "f64 {}: {} ulp of the terms", names[k], worst[k]);
    }
    assert!(worst[15] <= 2.0, "f64 atan kernel: {} ulp", worst[15]);
    println!("f64 atan2: worst {worst_atan2:.2} ulp over {} pairs", a.len());

    // The finite test used for FIRE's failure detection.
    let specials = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, -f64::MAX, 0.0, 1e-310];
    let (_, acc) = g.check_builtins(&specials, &[1.0; 7]).unwrap();
    let finite: Vec<bool> = (0..7).map(|i| acc[4 * i + 2] == 1.0).collect();
    assert_eq!(
        finite,
        vec![false, false, false, true, true, true, true],
        "finite_acc on NaN, ±inf, ±MAX, 0, subnormal"
    );
}

#[test]
fn f32_builtins_and_atan2_match_the_cpu() {
    let s = scene(&dcone(3, 0.02, 0.0, 1));
    let mut g = open(&s, opts(Precision::F32));
    let (a, b) = check_inputs();
    let a: Vec<f64> = a.iter().map(|&v| v as f32 as f64).collect();
    let b: Vec<f64> = b.iter().map(|&v| v as f32 as f64).collect();
    let (out, _) = g.check_builtins(&a, &b).unwrap();
    for i in 0..a.len() {
        let (x, y) = (a[i] as f32, b[i] as f32);
        let o = &out[16 * i..16 * i + 16];
        let r = |v: f32| v as f64;
        let checks = [
            (0, r(x + y), 0.0),
            (1, r(x - y), 0.0),
            (2, r(x * y), 0.0),
            (3, r(x / y), 2.5),
            (4, r(x.abs().sqrt()), 3.0),
            (5, r(x.abs()), 0.0),
        ];
        for (k, want, tol) in checks {
            if want.is_finite() && want.abs() > 1e-37 && want.abs() < 1e37 {
                assert!(ulps32(o[k], want) <= tol, "f32 op {k} on ({x:e}, {y:e}): GPU {:e} vs CPU {want:e}", o[k]);
            }
        }
        let at = (a[i]).atan2(b[i]);
        if a[i].abs().max(b[i].abs()) > 1e-30 && a[i].abs().max(b[i].abs()) < 1e30 {
            assert!(
                ulps32(o[9], at) <= 4.0 || (o[9] - at).abs() < 1e-37,
                "f32 atan2({x:e}, {y:e}): {:e} vs {at:e}",
                o[9]
            );
        }
    }
}

#[test]
fn a_lattice_too_large_for_the_adapter_is_refused() {
    let s = scene(&dcone(8, 0.01, 0.0, 1));
    let e = GpuBackend::new(s.model.clone(), &GpuOptions { max_binding_size: Some(4096), ..Default::default() }).err();
    let msg = match e {
        Some(e @ GpuError::TooLarge { .. }) => e.to_string(),
        Some(other) => panic!("expected TooLarge, got: {other}"),
        None => panic!("a 4 KiB binding limit accepted a lattice of {} points", s.model.n_points),
    };
    println!("{msg}");
    assert!(
        msg.contains("max_storage_buffer_binding_size") && msg.contains("4096") && msg.contains("buffer `"),
        "{msg}"
    );
    // The check alone, against a buffer-size limit.
    let e = gpu::check_model(&s.model, Precision::F64, Precision::F64, "test adapter", u64::MAX, 1000).unwrap_err();
    assert!(e.to_string().contains("max_buffer_size"), "{e}");
    assert!(gpu::check_model(&s.model, Precision::F64, Precision::F64, "test adapter", 1 << 27, 1 << 32).is_ok());
}

#[test]
fn missing_adapters_fail_with_the_how_to_message() {
    let s = scene(&dcone(3, 0.02, 0.0, 1));
    let e = GpuBackend::new(
        s.model.clone(),
        &GpuOptions { adapter: Some("no-such-adapter-xyz".into()), ..Default::default() },
    )
    .err()
    .expect("no such adapter");
    let msg = e.to_string();
    println!("{msg}");
    assert!(matches!(e, GpuError::NoAdapter { .. }), "{msg}");
    assert!(msg.contains("apt-get install mesa-vulkan-drivers") && msg.contains("WGPU_BACKEND=vulkan"), "{msg}");
    let no64 = GpuError::NoF64 { adapter: "Some GPU".into(), others_with_f64: vec![] }.to_string();
    assert!(no64.contains("SHADER_F64") && no64.contains("f32"), "{no64}");
    let adapters = gpu::list_adapters();
    for a in &adapters {
        println!("listed: {}", a.describe());
    }
    assert!(!adapters.is_empty(), "{}", gpu::HOW_TO_GET_AN_ADAPTER);
}

/// Max over free components of |a − b|, in units of the scene's force scale.
fn force_error(s: &Scene, a: &[f64], b: &[f64]) -> f64 {
    (0..a.len()).filter(|&i| !s.model.held[i / 3]).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
        / s.resolved.force_scale
}

#[test]
fn anchored_f32_positions_cut_the_gradient_error_of_a_thin_sheet() {
    // R/h = 1000 on a 10-ring d-cone: strains ~1e-4 of the spacing's rounding in absolute
    // f32 coordinates. Two states: the anchor itself (taken at the first upload) and a
    // state moved from it by ~1e-3 of the spacing (what the anchor sees between moves).
    let s = scene(&dcone(10, 0.001, 0.01, 21));
    let spacing = s.model.local_spacing();
    let mut rng = Lcg(99);
    let moved: Vec<f64> = s.initial.iter().enumerate().map(|(i, &x)| x + 1e-3 * spacing[i / 3] * rng.next()).collect();
    let mut anchored = open(&s, opts(Precision::F32));
    let mut absolute = open(&s, GpuOptions { precision: Precision::F32, absolute_f32: true, ..Default::default() });
    for (label, x) in [("at the anchor", &s.initial), ("moved from it", &moved)] {
        let (ec, gc) = cpu_eval(&s, x);
        let one = |b: &mut GpuBackend| {
            let (xv, gv) = (b.alloc(), b.alloc());
            b.upload_positions(xv, &s.initial); // fixes the anchor
            b.upload_positions(xv, x);
            let e = b.evaluate(xv, gv);
            let g = b.download(gv);
            b.health().unwrap();
            ((e.energy.total() - ec.energy.total()).abs() / ec.energy.total().abs(), force_error(&s, &g, &gc))
        };
        let (ea, ga) = one(&mut anchored);
        let (eb, gb) = one(&mut absolute);
        println!("{label}: anchored f32 E rel {ea:.2e}, |Δg| {ga:.2e} F; absolute f32 E rel {eb:.2e}, |Δg| {gb:.2e} F");
        assert!(ea <= 1e-6, "{label}: anchored f32 energy off by {ea:e}");
        assert!(ga * 10.0 <= gb, "{label}: the anchor should cut the gradient error tenfold: {ga:e} vs {gb:e}");
    }
}

#[test]
fn anchored_vectors_keep_differences_exact_and_survive_a_move_of_the_anchor() {
    // Two states 1e-6 apart on coordinates of order 1: their difference (an L-BFGS step) in
    // absolute f32 would be rounded to ~6e-8, i.e. 6% of it; anchored it is exact to f32
    // relative to itself. Moving the anchor keeps every vector's value.
    let s = scene(&dcone(6, 0.01, 0.01, 5));
    let mut b = open(&s, opts(Precision::F32));
    let mut rng = Lcg(7);
    let step: Vec<f64> = s.initial.iter().map(|_| 1e-6 * rng.next()).collect();
    let x2: Vec<f64> = s.initial.iter().zip(&step).map(|(x, d)| x + d).collect();
    let (xa, xb, d, tmp) = (b.alloc(), b.alloc(), b.alloc(), b.alloc());
    b.upload_positions(xa, &s.initial);
    b.upload_positions(xb, &x2);
    b.copy(xb, d);
    b.axpby(-1.0, xa, 1.0, d); // d = xb − xa: a plain vector
    let got = b.download(d);
    let worst = got.iter().zip(&step).map(|(g, w)| (g - w).abs() / 1e-6).fold(0.0, f64::max);
    println!("difference of two anchored states: worst error {worst:.2e} of the step");
    assert!(worst <= 1e-6, "the difference of two anchored states lost {worst:e} of the step");
    // dot and norms of a plain vector built from positions
    let dd = b.dot(d, d);
    let want: f64 = step.iter().map(|v| v * v).sum();
    assert!((dd - want).abs() <= 1e-5 * want, "d·d {dd:e} vs {want:e}");
    b.copy(xb, tmp);
    let before = (b.download(xb), b.download(tmp));
    b.upload_positions(xa, &x2.iter().map(|v| v + 3e-3).collect::<Vec<_>>());
    b.recenter(xa);
    let after = (b.download(xb), b.download(tmp));
    for (u, v) in before.0.iter().zip(&after.0).chain(before.1.iter().zip(&after.1)) {
        // The new stored part (≤ 3.1e-3 from the new anchor) is rounded once.
        assert!((u - v).abs() <= U32 * 3.1e-3, "a vector changed by {:e} when the anchor moved", (u - v).abs());
    }
    // The moved anchor evaluates like a fresh one.
    let g = b.alloc();
    let e1 = b.evaluate(xb, g);
    let (ec, _) = cpu_eval(&s, &x2);
    let rel = (e1.energy.total() - ec.energy.total()).abs() / ec.energy.total().abs();
    assert!(rel <= 1e-6, "energy after the anchor moved: rel error {rel:e}");
}
