//! The radial density map of §II: a point of the uniform lattice at radius r moves to
//! r̃(r) = r + Σ_i g_i(r; r_i, w_i, s_i), g_i = (s_i/w_i)[atan((r−r_i)/w_i) − atan(−r_i/w_i)],
//! ∂g_i/∂r = s_i/((r−r_i)² + w_i²). The local point density becomes ρ_init/(r̃′ · r̃/r).

use super::DensityRegion;

#[derive(Debug, Clone, Default)]
pub struct RadialMap {
    pub regions: Vec<DensityRegion>,
}

/// Where a map stops being strictly increasing, and the region most responsible.
#[derive(Debug, Clone, Copy)]
pub struct Fold {
    pub r: f64,
    pub slope: f64,
    pub region: usize,
}

/// Why no uniform radius maps to a target radius.
#[derive(Debug, Clone, Copy)]
pub enum MapError {
    /// The map stops increasing on the way (a fold would turn triangles inside out).
    Fold(Fold),
    /// The scan needed more than `steps` steps (regions far too narrow for the target).
    Unresolved { steps: usize },
}

/// Most scan steps [`RadialMap::uniform_radius_for`] takes before giving up: regions of
/// width ≥ 1e-5 × target need at most 2·10⁶ steps to reach it (about 0.1 s).
pub const MAX_SCAN_STEPS: usize = 5_000_000;

impl RadialMap {
    pub fn new(regions: &[DensityRegion]) -> Self {
        RadialMap { regions: regions.to_vec() }
    }

    /// r̃(r).
    pub fn map(&self, r: f64) -> f64 {
        r + self.regions.iter().map(|g| (g.s / g.w) * (((r - g.r) / g.w).atan() - (-g.r / g.w).atan())).sum::<f64>()
    }

    /// ∂r̃/∂r.
    pub fn slope(&self, r: f64) -> f64 {
        1.0 + self.regions.iter().map(|g| g.s / ((r - g.r).powi(2) + g.w * g.w)).sum::<f64>()
    }

    /// Local point density relative to the uniform lattice's, at uniform radius r:
    /// 1/(r̃′ r̃/r), which tends to 1/r̃′(0)² at the centre.
    pub fn density_ratio(&self, r: f64) -> f64 {
        let s = self.slope(r);
        if r < 1e-12 {
            1.0 / (s * s)
        } else {
            1.0 / (s * self.map(r) / r)
        }
    }

    /// The uniform radius r with r̃(r) = target, checking on the way that the map is strictly
    /// increasing (a fold would turn triangles inside out). The scan is bounded: at most
    /// [`MAX_SCAN_STEPS`] steps, and a non-finite map or slope counts as a fold.
    pub fn uniform_radius_for(&self, target: f64) -> Result<f64, MapError> {
        if !(target.is_finite() && target > 0.0) {
            return Err(MapError::Unresolved { steps: 0 });
        }
        // Scan in steps fine against every region's width, then bisect.
        let wmin = self.regions.iter().map(|g| g.w).fold(target, f64::min);
        let step = (wmin / 20.0).min(target / 200.0);
        if step.is_nan() || step <= 0.0 {
            return Err(MapError::Unresolved { steps: 0 });
        }
        let mut r = 0.0;
        let mut steps = 0usize;
        loop {
            let s = self.slope(r);
            if !(s > 0.0 && s.is_finite()) {
                return Err(MapError::Fold(self.fold_at(r, s)));
            }
            let next = self.map(r + step);
            if next.is_nan() {
                return Err(MapError::Fold(self.fold_at(r, s)));
            }
            if next >= target {
                break;
            }
            r += step;
            steps += 1;
            if r > 1e3 * target {
                return Err(MapError::Fold(self.fold_at(r, s)));
            }
            if steps >= MAX_SCAN_STEPS {
                return Err(MapError::Unresolved { steps });
            }
        }
        // The slope stays positive on [r, r+step]: check the end, then bisect.
        let s_end = self.slope(r + step);
        if !(s_end > 0.0 && s_end.is_finite()) {
            return Err(MapError::Fold(self.fold_at(r + step, s_end)));
        }
        let (mut lo, mut hi) = (r, r + step);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.map(mid) < target {
                lo = mid
            } else {
                hi = mid
            }
            if hi - lo <= 1e-16 * target {
                break;
            }
        }
        Ok(0.5 * (lo + hi))
    }

    fn fold_at(&self, r: f64, slope: f64) -> Fold {
        let region = self
            .regions
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let da = a.1.s / ((r - a.1.r).powi(2) + a.1.w * a.1.w);
                let db = b.1.s / ((r - b.1.r).powi(2) + b.1.w * b.1.w);
                da.partial_cmp(&db).unwrap_or(std::cmp::Ordering::Equal)
            })
            .map(|(i, _)| i)
            .unwrap_or(0);
        Fold { r, slope, region }
    }

    /// Inverse map: the uniform radius whose image is r̃ (map must be valid).
    pub fn inverse(&self, rt: f64) -> f64 {
        if rt <= 0.0 {
            return 0.0;
        }
        self.uniform_radius_for(rt).unwrap_or(rt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn derivative_matches_paper_form() {
        let m = RadialMap::new(&[DensityRegion { r: 0.5, w: 0.2, s: -0.01 }]);
        let h = 1e-6;
        for &r in &[0.0, 0.3, 0.5, 0.9] {
            let fd = (m.map(r + h) - m.map((r - h).max(0.0))) / (r + h - (r - h).max(0.0));
            assert!((fd - m.slope(r)).abs() < 1e-7, "r={r}");
        }
        assert_eq!(m.map(0.0), 0.0);
    }
    #[test]
    fn fold_is_detected_with_region() {
        let m =
            RadialMap::new(&[DensityRegion { r: 0.2, w: 0.1, s: -0.001 }, DensityRegion { r: 1.0, w: 0.1, s: -0.02 }]);
        match m.uniform_radius_for(1.77) {
            Err(MapError::Fold(f)) => assert_eq!(f.region, 1),
            other => panic!("expected a fold, got {other:?}"),
        }
    }
}
