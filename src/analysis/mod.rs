//! Observables of relaxed sheets (§II–IV) and the analytic c-cone solution (appendix B).

pub mod ccone_theory;
pub mod curvature;
pub mod dcone_theory;
pub mod figures;
pub mod kelvin;
pub mod plots;
pub mod rim;

use crate::backend::cpu_eval::triangle_tensors;
use crate::scene::Scene;

/// Analysis fields per triangle for state files: C_rr, C_θθ, C_rθ, principal curvatures.
pub fn cell_fields(scene: &Scene, x: &[f64]) -> Vec<(String, usize, Vec<f64>)> {
    let curv: Vec<[f64; 3]> = triangle_tensors(&scene.model, x).into_iter().map(|(_, c)| c).collect();
    let a = curvature::analyze(&scene.lattice, &curv);
    vec![
        ("C_rr".into(), 1, a.iter().map(|t| t.c_rr).collect()),
        ("C_tt".into(), 1, a.iter().map(|t| t.c_tt).collect()),
        ("C_rt".into(), 1, a.iter().map(|t| t.c_rt).collect()),
        ("k1".into(), 1, a.iter().map(|t| t.k1).collect()),
        ("k2".into(), 1, a.iter().map(|t| t.k2).collect()),
    ]
}
