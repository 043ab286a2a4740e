//! Rim observables of §II–III: the buckled region, the radial C_rr profile in a sector,
//! the rim values of C_rr and C_θθ and their ratio, the rim width b (FWHM of the C_rr
//! peak) and depth d, for d-cones and c-cones.

use crate::backend::cpu_eval::triangle_tensors;
use crate::model::curvature::analyze;
use crate::scene::Scene;
use serde::Serialize;
use std::f64::consts::{PI, TAU};
use std::path::Path;

/// Analysis settings (the paper's values by default).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RimSettings {
    /// Angular width of the profile sector (rad).
    pub sector_width: f64,
    /// Angle between the sector's centre line and the buckled region's (rad).
    pub separation: f64,
    /// Number of sectors averaged (evenly spaced, skipping the buckled region).
    pub sectors: usize,
    /// Angular bins used to find where the sheet lifts off the rim.
    pub bins: usize,
}

impl Default for RimSettings {
    fn default() -> Self {
        RimSettings { sector_width: 0.05, separation: 5.0 * PI / 6.0, sectors: 1, bins: 120 }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Buckle {
    /// Azimuth of the buckled region's centre line (the middle of its run of lifted bins,
    /// which places the profile sectors) and its angular width (rad).
    pub center: f64,
    pub width: f64,
    /// The fold's azimuth (rad, in (−π, π]): the mean angle of the lifted bins weighted by
    /// how far each stands above the contact rule's threshold. Unlike `center` it moves
    /// continuously with the state, not in half-bin jumps, so it resolves a fold turned by
    /// less than a bin (the paper lattice's fold sits 0–15° off the lattice's mirror line
    /// by thickness, README "Model no more than a scene needs").
    pub azimuth: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct RimReport {
    /// Whether the analyzed state is a converged minimum (from summary.json).
    pub converged: Option<bool>,
    pub settings: RimSettings,
    pub buckled_region: Option<Buckle>,
    /// Number of separate places where the sheet lifts off the ring: 1 for a d-cone, 0 for
    /// an axisymmetric c-cone; a c-cone with lifted regions has buckled, and the analytic
    /// (axisymmetric) solution does not describe it.
    pub lifted_regions: usize,
    /// Centre lines of the sectors used (material angle, rad).
    pub sector_centers: Vec<f64>,
    /// Material radius of the rim contact (R, or R/sin θ₀ for c-cones).
    pub rim_material_radius: f64,
    /// Per sector, the mean of the four largest C_rr near the peak (signed as the peak) and
    /// of their C_θθ (§II), averaged over the sectors; and |C_rr/C_θθ| of those averages.
    pub c_rr_rim: f64,
    pub c_tt_rim: f64,
    pub ratio: f64,
    /// |C_rr/C_θθ| of each sector on its own (their spread is the sector uncertainty, §II).
    pub sector_ratios: Vec<f64>,
    /// The mean of `sector_ratios` over the back sectors of a d-cone ([`back_ratios`]) and
    /// how many there are; None without a buckled region. Measured on the held resolution
    /// checks, one sector reads the lattice's phase (±3% at R/h = 3464, N ≈ 6–8) where the
    /// back's mean does not (README, "Model no more than a scene needs").
    pub back_ratio_mean: Option<f64>,
    pub back_sectors: usize,
    /// Each sector's rim C_rr and C_θθ (the means of its four largest C_rr and their C_θθ).
    pub sector_c_rr: Vec<f64>,
    pub sector_c_tt: Vec<f64>,
    /// Material radius of the peak and the FWHM b of the C_rr peak (sector means).
    pub peak_radius: f64,
    pub width_b: f64,
    /// Largest deviation d of the meridian from the straight line through its flanks.
    /// None when the flanks 3b–6b lie outside the sheet.
    pub depth_d: Option<f64>,
    /// The centre's height z₁/R (the deflection the scene holds or the push reached).
    pub deflection: f64,
    /// The centre's height above the contact line, (z₁ − z_contact)/R: the depth of the
    /// cone the ring actually holds, larger than `deflection` by the wall's cushion (the
    /// sheet rides below the ring line); `contact_z` and `contact_standoff` (÷R) say where
    /// the sheet rides (see [`contact_line`]). None when nothing touches the ring.
    pub effective_deflection: Option<f64>,
    /// The centre's height above the ring's reaction (the points' mean height weighted by
    /// the wall's force on each, [`crate::deflection_hold::reaction_height`]), ÷R: the effective deflection as
    /// `loading.hold = "effective"` holds it. It moves smoothly with the state, where the
    /// bins' contact line jumps as a bin's closest point changes (measured: by up to 3·10⁻³R
    /// between passes on a 20-ring lattice); it stands about 1% of ε below
    /// `effective_deflection` on the default lattice. None when the scene has no ring.
    pub reaction_deflection: Option<f64>,
    pub contact_z: Option<f64>,
    pub contact_standoff: Option<f64>,
    /// A buckled d-cone's lift-off against the inextensible d-cone's (None otherwise).
    pub lift: Option<LiftOff>,
    /// c-cones in force control: the analytic linear solution's C_rr peak and FWHM at the
    /// same h, R, Y, ν, θ₀, F (§IV), and simulated/analytic peak ratio.
    pub analytic_c_rr_peak: Option<f64>,
    pub analytic_width_b: Option<f64>,
    pub peak_ratio_to_analytic: Option<f64>,
    pub pushing_force: Option<f64>,
    pub reaction_force: Option<f64>,
}

/// Where the sheet lifts off the ring: per azimuthal bin, the closest approach of the
/// sheet to the ring line; bins farther than twice the closest approach (at least the closest
/// plus the lattice's roughness, [`lift_limit`]) are lifted, and each
/// circular run of lifted bins is a lifted region. This is a contact-force criterion, not a
/// height threshold: the wall's force on a point is 8C_p/s⁹ at distance s from the ring, so
/// a bin is lifted exactly when the largest contact force on its points is below 2⁻⁹ of the
/// largest anywhere. Bins are made coarse enough that each
/// holds several points near the ring, and a run narrower than 0.1 rad or than two bins is
/// lattice noise: an axisymmetric sheet has no lifted region. Returns (centre, width) of
/// every region, widest first.
pub fn lifted_regions(x: &[f64], rim: f64, max_bins: usize, roughness: f64) -> Vec<Buckle> {
    RingContact::new(x, rim, max_bins, roughness).map(|r| r.lifted_regions()).unwrap_or_default()
}

impl RingContact {
    /// [`lifted_regions`] of these bins.
    fn lifted_regions(&self) -> Vec<Buckle> {
        let bins = self.near.len();
        let lifted: Vec<bool> = self.near.iter().map(|&(d, _, _)| d > self.limit).collect();
        let Some(start) = lifted.iter().position(|&l| !l) else {
            return Vec::new(); // lifted everywhere: not touching the ring at all
        };
        // Circular runs, starting just after a bin in contact.
        let w = TAU / bins as f64;
        let mut runs = Vec::new();
        let (mut run, mut run_start) = (0, 0);
        for i in 1..=bins {
            let k = (start + i) % bins;
            if lifted[k] {
                if run == 0 {
                    run_start = k;
                }
                run += 1;
            } else if run > 0 {
                if run >= 2 && (run as f64) * w >= 0.1 {
                    let center = ((run_start as f64 + run as f64 / 2.0) * w).rem_euclid(TAU);
                    // ∫ lift·e^{iψ} dψ by the trapezoid rule through each bin's closest point
                    // (its lift above the threshold at its own azimuth), from the contact bin
                    // before the run to the one after it (lift 0 there).
                    let (mut sx, mut sy) = (0.0, 0.0);
                    let mut last: Option<(f64, f64)> = None;
                    for k in -1..=run as isize {
                        let j = (run_start as isize + k).rem_euclid(bins as isize) as usize;
                        let (d, _, psi) = self.near[j];
                        // (An empty bin, d = ∞, adds nothing rather than NaN.)
                        let inside = (0..run as isize).contains(&k);
                        let lift = if inside && d.is_finite() { d - self.limit } else { 0.0 };
                        let psi = if psi.is_finite() { psi } else { (j as f64 + 0.5) * w };
                        // Unwrapped along the run: the run may cross the angle origin.
                        let psi = match last {
                            Some((p0, _)) => p0 + angle_diff(psi, p0),
                            None => psi,
                        };
                        if let Some((p0, l0)) = last {
                            let dp = 0.5 * (psi - p0);
                            sx += dp * (l0 * p0.cos() + lift * psi.cos());
                            sy += dp * (l0 * p0.sin() + lift * psi.sin());
                        }
                        last = Some((psi, lift));
                    }
                    // A run of empty bins alone has no lift to weigh: its middle stands in.
                    let azimuth = if sx == 0.0 && sy == 0.0 { angle_diff(center, 0.0) } else { sy.atan2(sx) };
                    runs.push(Buckle { center, width: run as f64 * w, azimuth });
                }
                run = 0;
            }
        }
        runs.sort_by(|a, b| b.width.total_cmp(&a.width));
        runs
    }
}

/// The ring's azimuthal bins (closest approach, its height and azimuth, [`ring_bins`]) and
/// the contact rule's threshold on the closest approach ([`lift_limit`]).
struct RingContact {
    near: Vec<(f64, f64, f64)>,
    limit: f64,
}

impl RingContact {
    /// None when no point lies near the ring.
    fn new(x: &[f64], rim: f64, max_bins: usize, roughness: f64) -> Option<RingContact> {
        let near = ring_bins(x, rim, max_bins);
        let dmin = near.iter().map(|b| b.0).fold(f64::INFINITY, f64::min);
        dmin.is_finite().then(|| RingContact { near, limit: lift_limit(dmin, roughness) })
    }

    /// The bins in contact: (closest approach, height).
    fn touching(&self) -> Vec<(f64, f64)> {
        self.near.iter().filter(|b| b.0.is_finite() && b.0 <= self.limit).map(|b| (b.0, b.1)).collect()
    }
}

/// The closest approach beyond which a bin is lifted: twice the closest anywhere (the wall's
/// force 2⁻⁹ of the largest), but at least the closest plus the lattice's own roughness at
/// the ring — half a radial row spacing, by which a bin's nearest point can sit off the ring
/// radius while the sheet touches it. With the automatic wall constant the sheet rides about
/// a row spacing off the ring, so the first term decides; a stiffer wall (a smaller
/// stand-off) would otherwise read the roughness as lift-off (measured: seven "lifted
/// regions" on a one-fold d-cone with the stand-off halved).
fn lift_limit(dmin: f64, roughness: f64) -> f64 {
    dmin + dmin.max(roughness)
}

/// Per azimuthal bin around the ring, the closest approach of the sheet to the ring line,
/// the height z of the point that makes it and that point's azimuth (∞, NaN, NaN for an
/// empty bin). Bins are coarse enough that each holds several points near the ring.
fn ring_bins(x: &[f64], rim: f64, max_bins: usize) -> Vec<(f64, f64, f64)> {
    let close = x.chunks(3).filter(|p| ((p[0] * p[0] + p[1] * p[1]).sqrt() - rim).abs() < 0.1 * rim).count();
    let bins = (close / 4).clamp(8, max_bins.max(8));
    let mut near = vec![(f64::INFINITY, f64::NAN, f64::NAN); bins];
    for p in x.chunks(3) {
        let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
        if rho == 0.0 {
            continue;
        }
        let psi = p[1].atan2(p[0]);
        let k = ((psi.rem_euclid(TAU) / TAU * bins as f64) as usize).min(bins - 1);
        let d = ((rho - rim).powi(2) + p[2] * p[2]).sqrt();
        if d < near[k].0 {
            near[k] = (d, p[2], psi);
        }
    }
    near
}

/// Where the sheet rides on the ring (issue 13's wall cushion): over the bins in contact
/// (by the rule of [`lifted_regions`]), the mean height z of the contact points and their
/// mean distance from the ring line (the stand-off the r⁻⁸ wall leaves, about one radial
/// spacing with the automatic wall constant). None when nothing touches the ring.
pub fn contact_line(x: &[f64], rim: f64, max_bins: usize, roughness: f64) -> Option<(f64, f64)> {
    RingContact::new(x, rim, max_bins, roughness)?.contact_line()
}

/// The centre's height above the contact line at height `contact_z`, ÷R: the deflection the
/// ring holds once the wall's cushion is counted (rim.json's `effective_deflection`).
fn centre_above(scene: &Scene, x: &[f64], contact_z: f64, rim: f64) -> f64 {
    (x[3 * scene.model.center + 2] - contact_z) / rim
}

/// How a d-cone's region off the ring compares with the inextensible d-cone's (issue 12:
/// the relaxed sheets lift off over far less than its 139°).
#[derive(Debug, Clone, Serialize)]
pub struct LiftOff {
    /// The top of the lifted region above the contact line, ÷R: the largest excess of the
    /// sheet's closest approach to the ring line over the contact stand-off.
    pub peak: f64,
    /// The inextensible d-cone's at the same effective deflection ε: ε(ψ(0)/ε − 1).
    pub peak_inextensible: f64,
    /// The contact rule's threshold as a height above the contact line, ÷R: a bin whose
    /// sheet stands higher is lifted ([`lifted_regions`]).
    pub threshold: f64,
    /// The width (rad) the rule would give the inextensible d-cone: the part of its lifted
    /// region higher than `threshold` — the like-for-like theory beside `buckled_region`.
    pub width_inextensible: f64,
}

/// The sheet's height above the contact line around the ring: per azimuthal bin, (angle
/// from `center` in (−π, π], closest approach minus the contact stand-off, ÷R), by angle;
/// and the rule's threshold as such a height. None when nothing touches the ring.
pub fn lift_profile(
    x: &[f64],
    rim: f64,
    max_bins: usize,
    roughness: f64,
    center: f64,
) -> Option<(Vec<(f64, f64)>, f64)> {
    RingContact::new(x, rim, max_bins, roughness)?.lift_profile(rim, center)
}

impl RingContact {
    /// [`contact_line`] of these bins.
    fn contact_line(&self) -> Option<(f64, f64)> {
        let touching = self.touching();
        if touching.is_empty() {
            return None;
        }
        let n = touching.len() as f64;
        Some((touching.iter().map(|b| b.1).sum::<f64>() / n, touching.iter().map(|b| b.0).sum::<f64>() / n))
    }

    /// [`lift_profile`] of these bins.
    fn lift_profile(&self, rim: f64, center: f64) -> Option<(Vec<(f64, f64)>, f64)> {
        let (_, standoff) = self.contact_line()?;
        let w = TAU / self.near.len() as f64;
        let mut rows: Vec<(f64, f64)> = (self.near.iter().enumerate())
            .filter(|(_, b)| b.0.is_finite())
            .map(|(k, b)| (angle_diff((k as f64 + 0.5) * w, center), (b.0 - standoff) / rim))
            .collect();
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        Some((rows, (self.limit - standoff) / rim))
    }
}

/// The comparison of [`LiftOff`] for a buckled d-cone riding at effective deflection `eps`.
fn lift_off(ring: &RingContact, rim: f64, buckle: &Buckle, eps: f64) -> Option<LiftOff> {
    let (rows, threshold) = ring.lift_profile(rim, buckle.center)?;
    let theory = super::dcone_theory::solve();
    Some(LiftOff {
        peak: rows.iter().map(|r| r.1).fold(f64::NEG_INFINITY, f64::max),
        peak_inextensible: theory.lift(0.0, eps),
        threshold,
        width_inextensible: theory.width_above(threshold / eps),
    })
}

/// The rim peak of one sector's radially ordered profile.
struct SectorPeak {
    c_rr: f64,
    c_tt: f64,
    radius: f64,
    fwhm: f64,
}

/// The extremum of C_rr within `window` of the rim, the means of the four largest C_rr there
/// (signed as the peak) and of their C_θθ, and the FWHM of the peak.
fn sector_peak(profile: &[[f64; 3]], r_rim: f64, window: f64) -> Result<SectorPeak, String> {
    let near: Vec<usize> = (0..profile.len()).filter(|&i| (profile[i][0] - r_rim).abs() < window).collect();
    let Some(&ipk) = near.iter().max_by(|&&a, &&b| profile[a][1].abs().total_cmp(&profile[b][1].abs())) else {
        return Err("no profile triangles near the rim".into());
    };
    let sign = profile[ipk][1].signum();
    let mut order = near.clone();
    order.sort_by(|&a, &b| (sign * profile[b][1]).total_cmp(&(sign * profile[a][1])));
    let top: Vec<usize> = order.into_iter().take(4).collect();
    let c_rr = top.iter().map(|&i| profile[i][1]).sum::<f64>() / top.len() as f64;
    let c_tt = top.iter().map(|&i| profile[i][2]).sum::<f64>() / top.len() as f64;
    let half = 0.5 * sign * profile[ipk][1];
    let crossing = |dir: isize| -> f64 {
        let mut i = ipk as isize;
        loop {
            let j = i + dir;
            if j < 0 || j as usize >= profile.len() {
                return profile[i as usize][0];
            }
            let (a, b) = (profile[i as usize], profile[j as usize]);
            if sign * b[1] < half {
                let t = (sign * a[1] - half) / (sign * a[1] - sign * b[1]);
                return a[0] + t * (b[0] - a[0]);
            }
            i = j;
        }
    };
    Ok(SectorPeak { c_rr, c_tt, radius: profile[ipk][0], fwhm: crossing(1) - crossing(-1) })
}

/// a − b in (−π, π] (d-cone azimuths).
pub fn angle_diff(a: f64, b: f64) -> f64 {
    angle_diff_in(a, b, TAU)
}

/// Material angles of the profile sectors' centre lines: `settings.sectors` of them evenly
/// spaced from the buckle's azimuth + the separation (d-cones map material to space angles
/// one to one), skipping those that reach into the buckled region; c-cones start opposite
/// the seam. A results table rebuilds them from rim.json's buckled region (`study::results`).
pub fn sector_centers(buckle: Option<&Buckle>, period: f64, settings: &RimSettings) -> Vec<f64> {
    let base = match buckle {
        Some(b) => (b.center + settings.separation).rem_euclid(TAU),
        None => 0.5 * period,
    };
    let n = settings.sectors.max(1);
    let mut centers: Vec<f64> = (0..n)
        .map(|k| (base + period * k as f64 / n as f64).rem_euclid(period))
        .filter(|&c| buckle.is_none_or(|b| angle_diff(c, b.center).abs() >= 0.5 * b.width + settings.sector_width))
        .collect();
    if centers.is_empty() {
        centers.push(base);
    }
    centers
}

/// The back of a d-cone's ring: the sectors that reach within 60° of the azimuth opposite
/// the buckled region (their centres within 60° and half the default sector width of it),
/// i.e. those 120°–240° from the fold. No count of sectors up to hundreds puts a centre on
/// that edge (the sectors sit at 150° + k·360°/n from the fold, the edge at an irrational
/// angle in degrees), so rounding never decides: of 8 sectors the back ones are those 150°,
/// 195° and 240° from the fold, of [`BACK_SECTORS`] every 7.5° from 120° to 240°; the
/// paper's one sector at 5π/6 is a back sector. One sector reads the lattice's phase: at
/// 5π/6 the paper lattice at ε = 0.15 reads |C_θθ| low and the ratio 12–34% high at
/// R/h = 1379–3464 against its neighbours (README, fig. 3).
pub const BACK_HALF_WIDTH: f64 = std::f64::consts::FRAC_PI_3 + 0.025;

/// Sectors that read the back every 7.5° (17 of them): what `thinsheet resolution`
/// averages, so that its verdict is not the lattice's phase in one sector (measured at
/// R/h = 3464 under a √2 refinement: the sector at 150° +7.4%, the 9 back sectors of 24
/// +3.3%, the 17 of 48 +2.35%, the last two differing mostly by the 150° sector's weight).
pub const BACK_SECTORS: usize = 48;

/// The ratios of the sectors centred within [`BACK_HALF_WIDTH`] of the azimuth opposite
/// `buckle`, in the order of `centers`.
pub fn back_ratios(centers: &[f64], ratios: &[f64], buckle: &Buckle) -> Vec<f64> {
    let back = buckle.center + PI;
    centers
        .iter()
        .zip(ratios)
        .filter(|(c, _)| angle_diff(**c, back).abs() <= BACK_HALF_WIDTH)
        .map(|(_, r)| *r)
        .collect()
}

/// a − b in (−period/2, period/2]: material angles of a c-cone have the period Θ = 2π sin θ₀,
/// so a sector across the seam gathers from both of its sides.
fn angle_diff_in(a: f64, b: f64, period: f64) -> f64 {
    (a - b + 0.5 * period).rem_euclid(period) - 0.5 * period
}

/// Half the radial row spacing (√3/2 of the edge) at the rim: the lattice's roughness.
fn ring_roughness(scene: &Scene) -> f64 {
    scene.resolved.spacing_rim.map(|s| 0.25 * 3f64.sqrt() * s).unwrap_or(0.0)
}

pub fn report(
    scene: &Scene,
    x: &[f64],
    settings: RimSettings,
    pushing: Option<f64>,
    reaction: Option<f64>,
) -> Result<(RimReport, Vec<[f64; 3]>), String> {
    let cfg = &scene.config;
    let rim = cfg.container.as_ref().ok_or("the scene has no container: no rim to analyze")?.radius;
    let sin0 = scene.lattice.half_angle.map(|t| t.sin()).unwrap_or(1.0);
    let r_rim = rim / sin0;
    let period = scene.lattice.period.unwrap_or(TAU);
    let curv: Vec<[f64; 3]> = triangle_tensors(&scene.model, x).into_iter().map(|(_, c)| c).collect();
    let tri = analyze(&scene.lattice, &curv);
    let roughness = ring_roughness(scene);
    // One binning of the ring serves the lifted regions, the contact line and the lift-off.
    let ring = RingContact::new(x, rim, settings.bins, roughness);
    let lifted = ring.as_ref().map(|r| r.lifted_regions()).unwrap_or_default();
    let contact = ring.as_ref().and_then(|r| r.contact_line());
    // A c-cone's profile is taken anywhere (it is axisymmetric) — unless it has buckled.
    let buckle = if scene.lattice.half_angle.is_some() { None } else { lifted.first().cloned() };
    let centers = sector_centers(buckle.as_ref(), period, &settings);
    // Profile: (r, C_rr, C_θθ) of the triangles of each sector, by radius.
    let sector_profile = |c: f64| -> Vec<[f64; 3]> {
        let mut p: Vec<[f64; 3]> = tri
            .iter()
            .enumerate()
            .filter(|(t, tc)| {
                scene.model.bend_area[*t] > 0.0
                    && angle_diff_in(tc.theta, c, period).abs() <= 0.5 * settings.sector_width
            })
            .map(|(_, tc)| [tc.r, tc.c_rr, tc.c_tt])
            .collect();
        p.sort_by(|a, b| a[0].total_cmp(&b[0]));
        p
    };
    let sectors: Vec<Vec<[f64; 3]>> = centers.iter().map(|&c| sector_profile(c)).collect();
    let fewest = sectors.iter().map(|p| p.len()).min().unwrap_or(0);
    if fewest < 8 {
        // Plain where that is short, else in exponent form (1e-300 printed 300 digits).
        let w = settings.sector_width;
        let shown = if (1e-4..1e4).contains(&w.abs()) { format!("{w}") } else { format!("{w:e}") };
        return Err(format!(
            "only {fewest} triangles in a profile sector: the lattice is too coarse for a sector of {shown} rad"
        ));
    }
    // Rim values per sector (§II: the four largest C_rr near the peak and their C_θθ),
    // averaged over the sectors as the paper suggests; the spread is their uncertainty.
    // The rim peak lies within about b ∝ √(hR) of the contact line (fig. 7; b ≈ 1.5√(hR)
    // measured): look within 3√(hR), at most R/4, so that the rising C_rr near a free outer
    // edge (thin c-cones at small forces) is not taken for the rim.
    let window = (3.0 * (cfg.material.thickness * rim).sqrt()).min(0.25 * rim);
    let peaks: Vec<SectorPeak> = sectors.iter().map(|p| sector_peak(p, r_rim, window)).collect::<Result<_, _>>()?;
    let n = peaks.len() as f64;
    let mean = |f: &dyn Fn(&SectorPeak) -> f64| peaks.iter().map(f).sum::<f64>() / n;
    let (c_rr, c_tt, rp, b) = (mean(&|p| p.c_rr), mean(&|p| p.c_tt), mean(&|p| p.radius), mean(&|p| p.fwhm));
    let ratios: Vec<f64> = peaks.iter().map(|p| (p.c_rr / p.c_tt).abs()).collect();
    let back = buckle.as_ref().map(|b| back_ratios(&centers, &ratios, b)).unwrap_or_default();
    let mut profile: Vec<[f64; 3]> = sectors.concat();
    profile.sort_by(|a, b| a[0].total_cmp(&b[0]));
    // Depth: deviation of the meridian (ρ, z) in the sector from the straight line fitted
    // to its flanks 3b–6b either side of the peak.
    let mut mer: Vec<(f64, f64, f64)> = Vec::new(); // (r, rho, z)
    for (v, p) in scene.lattice.rest.iter().enumerate() {
        let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let th = crate::lattice::cone::angle(*p);
        if centers.iter().any(|&c| angle_diff_in(th, c, period).abs() <= settings.sector_width) {
            let q = &x[3 * v..3 * v + 3];
            mer.push((r, (q[0] * q[0] + q[1] * q[1]).sqrt(), q[2]));
        }
    }
    let flank: Vec<&(f64, f64, f64)> =
        mer.iter().filter(|m| ((m.0 - rp).abs() >= 3.0 * b) && ((m.0 - rp).abs() <= 6.0 * b)).collect();
    let depth = if flank.len() >= 2 {
        Some({
            let n = flank.len() as f64;
            let (sx, sy) = flank.iter().fold((0.0, 0.0), |a, m| (a.0 + m.1, a.1 + m.2));
            let (mx, my) = (sx / n, sy / n);
            let (sxx, sxy) =
                flank.iter().fold((0.0, 0.0), |a, m| (a.0 + (m.1 - mx).powi(2), a.1 + (m.1 - mx) * (m.2 - my)));
            let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
            mer.iter()
                .filter(|m| (m.0 - rp).abs() < 3.0 * b)
                .map(|m| (m.2 - (my + slope * (m.1 - mx))).abs() / (1.0 + slope * slope).sqrt())
                .fold(0.0, f64::max)
        })
    } else {
        None
    };
    let effective = contact.map(|(z, _)| centre_above(scene, x, z, rim));
    let lift = (ring.as_ref().zip(buckle.as_ref()).zip(effective)).and_then(|((r, b), eps)| lift_off(r, rim, b, eps));
    let analytic = pushing
        .and_then(|f| super::ccone_theory::params_for(cfg, f))
        .and_then(|p| super::ccone_theory::CconeSolution::new(&p).ok())
        .and_then(|s| s.rim_peak());
    let rep = RimReport {
        converged: None,
        analytic_c_rr_peak: analytic.map(|a| a.crr_peak),
        analytic_width_b: analytic.map(|a| a.fwhm),
        peak_ratio_to_analytic: analytic.map(|a| c_rr / a.crr_peak),
        settings,
        buckled_region: buckle,
        lifted_regions: lifted.len(),
        sector_centers: centers,
        rim_material_radius: r_rim,
        c_rr_rim: c_rr,
        c_tt_rim: c_tt,
        ratio: (c_rr / c_tt).abs(),
        back_ratio_mean: (!back.is_empty()).then(|| back.iter().sum::<f64>() / back.len() as f64),
        back_sectors: back.len(),
        sector_ratios: ratios,
        sector_c_rr: peaks.iter().map(|p| p.c_rr).collect(),
        sector_c_tt: peaks.iter().map(|p| p.c_tt).collect(),
        peak_radius: rp,
        width_b: b,
        depth_d: depth,
        deflection: x[3 * scene.model.center + 2] / rim,
        effective_deflection: effective,
        reaction_deflection: crate::deflection_hold::reaction_deflection(scene, x),
        contact_z: contact.map(|(z, _)| z / rim),
        contact_standoff: contact.map(|(_, s)| s / rim),
        lift,
        pushing_force: pushing,
        reaction_force: reaction,
    };
    Ok((rep, profile))
}

/// Which per-point quantity colours the shape views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ColorField {
    /// Height z.
    Height,
    /// Radial curvature C_rr (mean of the point's triangles).
    CRr,
    /// Azimuthal curvature C_θθ.
    CTt,
    /// Mean curvature (C_rr + C_θθ)/2.
    Mean,
    /// Gaussian curvature k1·k2.
    Gaussian,
}

#[derive(Debug, Clone)]
pub struct AnalyzeOptions {
    /// The rim reading; its `sectors` is the scene's `[analysis] sectors` unless `sectors`
    /// below overrides it.
    pub settings: RimSettings,
    pub sectors: Option<usize>,
    /// Other analyzed run directories whose normalized profiles join this one's on a chart.
    pub compare: Vec<std::path::PathBuf>,
    pub color: ColorField,
    pub quiet: bool,
}

impl AnalyzeOptions {
    pub fn quiet() -> AnalyzeOptions {
        AnalyzeOptions {
            settings: RimSettings::default(),
            sectors: None,
            compare: Vec::new(),
            color: ColorField::Height,
            quiet: true,
        }
    }
}

/// Per-point values of a field: triangle values averaged over each point's triangles.
fn point_field(scene: &Scene, x: &[f64], field: ColorField) -> Vec<f64> {
    if field == ColorField::Height {
        return x.chunks(3).map(|p| p[2]).collect();
    }
    let curv: Vec<[f64; 3]> = triangle_tensors(&scene.model, x).into_iter().map(|(_, c)| c).collect();
    let tri = analyze(&scene.lattice, &curv);
    let n = scene.lattice.n_points();
    let (mut sum, mut cnt) = (vec![0.0; n], vec![0usize; n]);
    for (t, (tv, tc)) in scene.lattice.triangles.iter().zip(&tri).enumerate() {
        if scene.model.bend_area[t] == 0.0 {
            continue; // no curvature patch on the free edge
        }
        let v = match field {
            ColorField::CRr => tc.c_rr,
            ColorField::CTt => tc.c_tt,
            ColorField::Mean => 0.5 * (tc.c_rr + tc.c_tt),
            ColorField::Gaussian => tc.k1 * tc.k2,
            ColorField::Height => unreachable!(),
        };
        for &p in tv {
            sum[p as usize] += v;
            cnt[p as usize] += 1;
        }
    }
    sum.iter().zip(&cnt).map(|(s, &c)| if c > 0 { s / c as f64 } else { 0.0 }).collect()
}

/// Profile rows (r, C_rr, C_θθ) of an analyzed run directory.
pub fn read_profile(dir: &Path) -> Result<Vec<[f64; 3]>, String> {
    let p = dir.join("profile.csv");
    let text = std::fs::read_to_string(&p)
        .map_err(|e| format!("{}: cannot be read ({e}); run `thinsheet analyze` on it first", p.display()))?;
    text.lines()
        .skip(1)
        .enumerate()
        .map(|(i, l)| {
            let f: Vec<f64> = l
                .split(',')
                .map(|v| v.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("{}: line {}: {e}", p.display(), i + 2))?;
            if f.len() != 3 {
                return Err(format!("{}: line {}: expected 3 columns", p.display(), i + 2));
            }
            Ok([f[0], f[1], f[2]])
        })
        .collect()
}

/// Why the observables of a run directory could not be produced.
#[derive(Debug)]
pub enum AnalyzeError {
    /// The directory's files (summary.json, state.vtu, a `--compare` profile) are missing,
    /// unreadable or inconsistent.
    Input(String),
    /// The state was read but the observables cannot be extracted from it (a sector too
    /// narrow for the lattice, …) or written.
    Failed(String),
}

impl From<String> for AnalyzeError {
    fn from(e: String) -> Self {
        AnalyzeError::Failed(e)
    }
}

impl std::fmt::Display for AnalyzeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnalyzeError::Input(e) | AnalyzeError::Failed(e) => f.write_str(e),
        }
    }
}

/// `thinsheet analyze DIR`: read DIR/summary.json and DIR/state.vtu, write DIR/rim.json,
/// DIR/profile.csv and the figures.
pub fn analyze_dir(dir: &Path, opts: &AnalyzeOptions) -> Result<RimReport, AnalyzeError> {
    let quiet = opts.quiet;
    let input = AnalyzeError::Input;
    let sp = dir.join(crate::run::SUMMARY_FILE);
    let summary = crate::run::read_summary(dir).map_err(input)?;
    let cfg = &summary.config;
    cfg.validate(&sp.display().to_string()).map_err(|e| input(e.to_string()))?;
    let scene = Scene::build(cfg).map_err(|e| input(e.in_file(&sp.display().to_string()).to_string()))?;
    let x = crate::io::state::read_positions(&dir.join("state.vtu"), scene.resolved.n_points).map_err(input)?;
    let settings = RimSettings { sectors: opts.sectors.unwrap_or(cfg.analysis.sectors), ..opts.settings };
    let (mut rep, profile) = report(&scene, &x, settings, summary.pushing_force, summary.reaction_force)?;
    // A degenerate state (coincident points, collapsed triangles) has no curvature to
    // report: refuse it rather than write NaN into rim.json and profile.csv.
    let bad = profile.iter().filter(|p| p.iter().any(|v| !v.is_finite())).count();
    if bad > 0 || ![rep.c_rr_rim, rep.c_tt_rim, rep.ratio].iter().all(|v| v.is_finite()) {
        return Err(input(format!(
            "{}: the rim's curvatures are not finite ({bad} of {} profile points; C_rr at the rim {:e}): the state is degenerate (coincident points or collapsed triangles?)",
            dir.join("state.vtu").display(),
            profile.len(),
            rep.c_rr_rim
        )));
    }
    rep.converged = Some(summary.converged);
    if rep.converged == Some(false) && !quiet {
        eprintln!("warning: {} holds a state that is NOT converged; its rim values are provisional", dir.display());
    }
    let mut csv = String::from("r,c_rr,c_tt\n");
    for p in &profile {
        csv.push_str(&format!("{:e},{:e},{:e}\n", p[0], p[1], p[2]));
    }
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        crate::io::atomic::write_atomic(&p, bytes).map_err(|e| format!("{}: cannot be written: {e}", p.display()))
    };
    write("profile.csv", csv.as_bytes())?;
    write("rim.json", serde_json::to_string_pretty(&rep).unwrap().as_bytes())?;
    // A buckled d-cone's height above the ring around it, beside the inextensible d-cone's.
    let rim = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
    let lift = (rep.buckled_region.as_ref().zip(rep.effective_deflection))
        .and_then(|(b, eps)| Some((lift_profile(&x, rim, rep.settings.bins, ring_roughness(&scene), b.center)?, eps)));
    if let Some(((rows, _), eps)) = &lift {
        let theory = super::dcone_theory::solve();
        let mut csv = String::from("angle_from_center_deg,gap,gap_inextensible\n");
        for (t, g) in rows {
            csv.push_str(&format!("{:.6},{:e},{:e}\n", t.to_degrees(), g, theory.lift(*t, *eps)));
        }
        write("lift.csv", csv.as_bytes())?;
        super::figures::lift_profile(dir, rows, &theory, *eps)?;
    }
    // Figures: the profile (with the analytic c-cone curve), shape views, convergence.
    let analytic = summary
        .pushing_force
        .and_then(|f| super::ccone_theory::params_for(cfg, f))
        .and_then(|p| super::ccone_theory::CconeSolution::new(&p).ok())
        .map(|s| {
            let (lo, hi) = (profile.first().unwrap()[0], profile.last().unwrap()[0]);
            s.profile(lo.max(1e-6), hi, 600)
        });
    super::figures::profile(
        dir,
        &profile,
        analytic.as_deref(),
        &format!("C_rr profile ({})", cfg.name.clone().unwrap_or_default()),
    )?;
    let rr: Vec<f64> = (0..scene.lattice.n_points()).map(|v| scene.lattice.rest_radius(v)).collect();
    let colour = point_field(&scene, &x, opts.color);
    let label = format!("{:?}", opts.color).to_lowercase();
    super::figures::shape(dir, &x, &colour, &label, &rr)?;
    if !opts.compare.is_empty() {
        let name = |d: &Path| {
            d.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| d.display().to_string())
        };
        let mut runs = vec![(cfg.name.clone().unwrap_or_else(|| name(dir)), profile.clone())];
        for other in &opts.compare {
            runs.push((name(other), read_profile(other).map_err(input)?));
        }
        super::figures::normalized_profiles(&dir.join("profiles_normalized"), &runs)?;
    }
    if let Ok(rows) = crate::io::history::read_history(&dir.join("convergence.csv")) {
        super::figures::convergence(dir, &rows, summary.force_scale)?;
    }
    if !quiet {
        println!(
            "rim: C_rr = {:.4e}, C_θθ = {:.4e}, |C_rr/C_θθ| = {:.4}, b = {:.4e}, d = {}, ε = {:.4}{}{}",
            rep.c_rr_rim,
            rep.c_tt_rim,
            rep.ratio,
            rep.width_b,
            rep.depth_d.map(|d| format!("{d:.4e}")).unwrap_or("n/a (flanks outside the sheet)".into()),
            rep.deflection,
            rep.effective_deflection
                .map(|e| format!(
                    " (above the contact line: {e:.4}{})",
                    rep.reaction_deflection.map(|r| format!(", the ring's reaction: {r:.4}")).unwrap_or_default()
                ))
                .unwrap_or_default(),
            rep.buckled_region
                .as_ref()
                .map(|b| {
                    format!(
                        ", buckled region at {:.3} rad, width {:.3} rad, fold azimuth {:.2}°",
                        b.center,
                        b.width,
                        b.azimuth.to_degrees()
                    )
                })
                .unwrap_or_default()
        );
        if rep.sector_ratios.len() > 1 {
            let (lo, hi) =
                rep.sector_ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
            println!(
                "  the rim values are means over {} of {} sectors (those in the buckled region skipped): \
                 |C_rr/C_θθ| from {lo:.4} to {hi:.4}; each in rim.json",
                rep.sector_ratios.len(),
                rep.settings.sectors
            );
            if let Some(m) = rep.back_ratio_mean.filter(|_| rep.back_sectors > 1) {
                println!(
                    "  the back of the ring ({} sectors within {:.1}° of the azimuth opposite the fold): mean |C_rr/C_θθ| {m:.4}",
                    rep.back_sectors,
                    BACK_HALF_WIDTH.to_degrees()
                );
            }
        }
        if scene.lattice.half_angle.is_none() && rep.lifted_regions > 1 {
            eprintln!(
                "warning: this d-cone lifts off the ring in {} places; the paper's sector rule (§II: {:.3} rad \
                 from the buckled region) assumes one, and the sector may fall in another lifted region \
                 (start from [initial] fold to get the one-fold d-cone)",
                rep.lifted_regions, rep.settings.separation
            );
        }
        if scene.lattice.half_angle.is_some() && rep.lifted_regions > 0 {
            eprintln!(
                "warning: this c-cone has buckled — the sheet lifts off the ring in {} places — so the \
                 axisymmetric analytic solution (§IV) does not describe it; a smaller force keeps it axisymmetric",
                rep.lifted_regions
            );
        }
    }
    Ok(rep)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sheet_on_the_ring_with_a_rough_edge_has_no_lifted_region() {
        // Points all round the ring, 10⁻³ below it (a stiff wall's stand-off), their radius
        // off the ring by up to 10⁻² (a lattice's rows do not follow the circle): in contact
        // everywhere. Read against twice the closest approach alone, the rough stretches
        // would be "lifted"; with the roughness allowed for, none is.
        let x: Vec<f64> = (0..720)
            .flat_map(|k| {
                let psi = k as f64 * TAU / 720.0;
                let r = 1.0 + 0.005 * (1.0 + (3.0 * psi).sin());
                [r * psi.cos(), r * psi.sin(), -1e-3]
            })
            .collect();
        assert!(
            !lifted_regions(&x, 1.0, 120, 0.0).is_empty(),
            "without the roughness the rough stretches read as lifted"
        );
        assert!(lifted_regions(&x, 1.0, 120, 0.01).is_empty());
        let (z, standoff) = contact_line(&x, 1.0, 120, 0.01).unwrap();
        assert!((z + 1e-3).abs() < 1e-12 && standoff >= 1e-3, "contact at z = {z}, stand-off {standoff}");
    }

    /// A ring of points in contact but for a smooth bump of lift centred at `fold` (rad).
    fn bumped_ring(fold: f64) -> Vec<f64> {
        (0..1440)
            .flat_map(|k| {
                let psi = k as f64 * TAU / 1440.0;
                let lift = 0.05 * (-(angle_diff(psi, fold) / 0.3).powi(2)).exp();
                [psi.cos(), psi.sin(), -1e-3 - lift]
            })
            .collect()
    }

    #[test]
    fn the_fold_azimuth_follows_a_turn_smaller_than_a_bin() {
        // 120 bins are 3° wide: the run's centre moves in half-bin steps, the weighted
        // azimuth with the bump itself, also across the angle origin.
        for fold_deg in [0.0f64, 0.7, 1.3, 10.4, -7.9, 180.0] {
            let fold = fold_deg.to_radians();
            let regions = lifted_regions(&bumped_ring(fold), 1.0, 120, 0.0);
            assert_eq!(regions.len(), 1, "fold at {fold_deg}°: {regions:?}");
            let b = &regions[0];
            let off = angle_diff(b.azimuth, fold).to_degrees();
            assert!(off.abs() < 0.02, "fold at {fold_deg}°: azimuth {:.3}°", b.azimuth.to_degrees());
            assert!(angle_diff(b.center, fold).abs() <= 1.5f64.to_radians() + 1e-12, "centre {}", b.center);
        }
        // The centre cannot tell 0.7° from 1.3° (the same bins are lifted); the azimuth can.
        let at = |deg: f64| lifted_regions(&bumped_ring(deg.to_radians()), 1.0, 120, 0.0)[0].azimuth.to_degrees();
        assert!((at(1.3) - at(0.7) - 0.6).abs() < 0.02);
    }

    #[test]
    fn a_run_of_empty_bins_alone_has_its_middle_for_azimuth() {
        // Points in contact all round but for a 30° gap with no points at all, centred at
        // 100°: its empty bins are one lifted run with no lift to weigh.
        let gap = 100f64.to_radians();
        let x: Vec<f64> = (0..1440)
            .map(|k| k as f64 * TAU / 1440.0)
            .filter(|&psi| angle_diff(psi, gap).abs() > 15f64.to_radians())
            .flat_map(|psi| [psi.cos(), psi.sin(), -1e-3])
            .collect();
        let regions = lifted_regions(&x, 1.0, 120, 0.0);
        assert_eq!(regions.len(), 1, "{regions:?}");
        let b = &regions[0];
        assert!(angle_diff(b.azimuth, gap).abs() < 2f64.to_radians(), "azimuth {:.2}°", b.azimuth.to_degrees());
        assert!(b.azimuth.abs() <= std::f64::consts::PI);
    }

    #[test]
    fn the_back_sectors_are_those_facing_away_from_the_fold_and_no_edge_decides() {
        // 8 sectors: those 150°, 195° and 240° from the fold; 48: every 7.5° from 120° to 240°.
        // Each sector's ratio is its offset from the fold in degrees, so the selection reads off.
        let buckle = Buckle { center: 1.0, width: 0.6, azimuth: 1.0 };
        for (n, want) in [(8, vec![150.0, 195.0, 240.0]), (BACK_SECTORS, (16..=32).map(|k| 7.5 * k as f64).collect())] {
            let centers = sector_centers(Some(&buckle), TAU, &RimSettings { sectors: n, ..Default::default() });
            let offsets: Vec<f64> = centers
                .iter()
                .map(|c| (2.0 * (c - buckle.center).rem_euclid(TAU).to_degrees()).round() / 2.0)
                .collect();
            let mut got = back_ratios(&centers, &offsets, &buckle);
            got.sort_by(f64::total_cmp);
            assert_eq!(got, want, "{n} sectors");
            // No centre lies within 1° of the edge, so a rounding of the fold's azimuth cannot move one in or out.
            for c in &centers {
                let from_back = angle_diff(*c, buckle.center + PI).abs();
                assert!((from_back - BACK_HALF_WIDTH).abs() > 1f64.to_radians(), "{n} sectors: a centre at the edge");
            }
        }
    }
}
