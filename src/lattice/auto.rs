//! Lattices sized by the physics (issue 13, `[lattice] resolve`): the rim band that carries
//! a d-cone's or c-cone's physics has width b ≈ 1.5√(hR) (README: the c-cone grid's fit;
//! the d-cones of fig. 3 give 1.3–1.5), so a lattice tuned at one thickness over-resolves
//! thicker sheets and under-resolves thinner ones. `resolve` keeps the number of rim
//! spacings across b fixed:
//! - without `density` regions, the map is the paper lattice's (`configs/dcone-paper.toml`)
//!   with its rim region scaled to b — width w = 0.97 b and the same radial compression
//!   s/w² = −0.90 (rim spacing ×0.18 radially), centred where the map puts the rim — and
//!   its centre, middle and outer regions as they are;
//! - with `density` regions, the map is the user's;
//! - then `rings` is the smallest count (near 1/b's proportion) whose rim spacing (the mean
//!   edge length at the rim, as `thinsheet lattice` reports it) is at most
//!   b / `rim_spacings_per_b`.
//! With the rim compression fixed, the rings grow as 1/b and the points as R/h.

use super::{Lattice, RadialMap};
use crate::config::{DensityRegion, LatticeConfig, LatticeKind, SceneConfig, SceneError, MAX_RINGS};

/// b ≈ B_PER_SQRT_HR·√(hR).
pub const B_PER_SQRT_HR: f64 = 1.5;
/// The paper lattice's rim region against b = 1.5√(h R) at R/h = 866 (0.0493 / 0.05097),
/// and its radial compression s/w² (−0.00218 / 0.0493²).
const RIM_WIDTH_PER_B: f64 = 0.967;
const RIM_COMPRESSION: f64 = -0.897;
/// The paper lattice's other regions (r, w, s), units of the rim radius: a denser centre,
/// a coarser middle and a coarser outside.
const PAPER_REGIONS: [(f64, f64, f64); 3] = [(0.0, 0.0373, -0.000773), (0.387, 0.35, 0.0239), (2.9, 0.18, 0.0905)];
/// The ring count the rim spacing is first measured at (it scales as 1/rings).
const PROBE_RINGS: usize = 40;

/// The rim band's width b ≈ 1.5√(hR).
pub fn rim_width(thickness: f64, radius: f64) -> f64 {
    B_PER_SQRT_HR * (thickness * radius).sqrt()
}

/// Material radius that meets the ring: R, or R/sin θ₀ on a c-cone's compressed sector.
fn rim_material_radius(cfg: &SceneConfig, radius: f64) -> f64 {
    match (cfg.lattice.kind, cfg.lattice.half_angle_deg) {
        (LatticeKind::Cone, Some(deg)) => radius / deg.to_radians().sin(),
        _ => radius,
    }
}

/// The paper's map for a rim at material radius `rm` with band width b.
pub fn paper_regions(rm: f64, b: f64) -> Vec<DensityRegion> {
    let mut regions: Vec<DensityRegion> =
        PAPER_REGIONS.iter().map(|&(r, w, s)| DensityRegion { r: r * rm, w: w * rm, s: s * rm * rm }).collect();
    let w = RIM_WIDTH_PER_B * b;
    let mut rim = DensityRegion { r: rm, w, s: RIM_COMPRESSION * w * w };
    // Centre the rim region on the uniform radius that the whole map sends to the rim. The
    // region's own shift at its centre, (s/w)·atan(r/w), barely moves with r, so the others'
    // slope is the derivative of the miss.
    let others = RadialMap::new(&regions);
    for _ in 0..100 {
        let mut all = regions.clone();
        all.push(rim);
        let miss = RadialMap::new(&all).map(rim.r) - rm;
        rim.r -= miss / others.slope(rim.r);
        if miss.abs() < 1e-13 * rm {
            break;
        }
    }
    regions.insert(1, rim);
    regions
}

/// The lattice config `cfg.lattice.resolve` asks for: rings (and the map) filled in,
/// `resolve` dropped. Unchanged where there is no `resolve`.
pub fn resolve(cfg: &SceneConfig) -> Result<LatticeConfig, SceneError> {
    let mut l = cfg.lattice.clone();
    let Some(want) = l.resolve.take() else {
        return Ok(l);
    };
    // validate: resolve needs a container.
    let radius = cfg.container.as_ref().map(|c| c.radius).unwrap_or(1.0);
    let b = rim_width(cfg.material.thickness, radius);
    let rm = rim_material_radius(cfg, radius);
    if l.density.is_empty() {
        l.density = paper_regions(rm, b);
    }
    let target = b / want.rim_spacings_per_b;
    let spacing_at = |rings: usize| -> Result<f64, SceneError> {
        let mut c = l.clone();
        c.rings = rings;
        Ok(Lattice::build(&c)?.rim_spacing(rm))
    };
    let too_many = |rings: usize| {
        SceneError::new(
            "lattice.resolve.rim_spacings_per_b",
            format!(
                "asks for about {rings} rings (b = {b:.3e} R at h = {:e}), more than the {MAX_RINGS} a lattice may have",
                cfg.material.thickness
            ),
        )
    };
    // The rim spacing falls nearly as 1/rings (the band of points it averages over moves in
    // steps): proportional steps until they settle, then single rings up until met and
    // down while still met.
    let mut rings = PROBE_RINGS;
    let mut s = spacing_at(rings)?;
    for _ in 0..8 {
        let next = ((rings as f64 * s / target).ceil() as usize).max(2);
        if next > MAX_RINGS {
            return Err(too_many(next));
        }
        if next == rings {
            break;
        }
        rings = next;
        s = spacing_at(rings)?;
    }
    let meets = |s: f64| s <= target * (1.0 + 1e-12);
    for _ in 0..16 {
        if meets(s) {
            break;
        }
        rings += 1;
        s = spacing_at(rings)?;
    }
    for _ in 0..16 {
        if rings <= 2 || !meets(spacing_at(rings - 1)?) {
            break;
        }
        rings -= 1;
    }
    l.rings = rings;
    Ok(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dcone(h: f64, per_b: f64) -> SceneConfig {
        SceneConfig::from_toml(
            &format!(
                "[lattice]\nkind = \"disk\"\nside = 1.77\nresolve = {{ rim_spacings_per_b = {per_b} }}\n\
                 [material]\nyoung = 1.0\npoisson = 0.3\nthickness = {h}\n[container]\nradius = 1.0\n\
                 [loading]\nmode = \"deflection\"\ndeflection = 0.1\n[initial]\nshape = \"cone\"\ndepth = 0.1\n"
            ),
            "auto.toml",
        )
        .unwrap()
    }

    #[test]
    fn the_rim_region_lands_on_the_rim_and_matches_the_papers_at_866() {
        let b = rim_width(1.0 / 866.0, 1.0);
        let regions = paper_regions(1.0, b);
        let map = RadialMap::new(&regions);
        assert!((map.map(regions[1].r) - 1.0).abs() < 1e-10);
        // configs/dcone-paper.toml: r = 0.959, w = 0.0493, s = −0.00218.
        assert!((regions[1].r - 0.959).abs() < 0.01, "{:?}", regions[1]);
        assert!((regions[1].w - 0.0493).abs() < 1e-4 && (regions[1].s + 0.00218).abs() < 1e-5, "{:?}", regions[1]);
    }

    #[test]
    fn the_rim_spacing_holds_across_thickness() {
        let mut last = 0;
        for r_over_h in [100.0, 433.0, 866.0, 1732.0] {
            let cfg = dcone(1.0 / r_over_h, 5.0);
            let l = resolve(&cfg).unwrap();
            assert!(l.resolve.is_none() && l.density.len() == 4);
            let lat = Lattice::build(&l).unwrap();
            let b = rim_width(1.0 / r_over_h, 1.0);
            let per_b = b / lat.rim_spacing(1.0);
            // The smallest ring count that meets it: one ring fewer does not.
            assert!((5.0..5.2).contains(&per_b), "R/h {r_over_h}: {per_b} rim spacings per b on {} rings", l.rings);
            let mut fewer = l.clone();
            fewer.rings -= 1;
            assert!(b / Lattice::build(&fewer).unwrap().rim_spacing(1.0) < 5.0);
            // Rings grow as 1/b (√2 per doubling of R/h), within a ring or two.
            if last > 0 && r_over_h > 433.0 {
                let grow = l.rings as f64 / last as f64;
                assert!((1.3..1.55).contains(&grow), "{r_over_h}: {last} → {} rings", l.rings);
            }
            last = l.rings;
        }
    }
}
