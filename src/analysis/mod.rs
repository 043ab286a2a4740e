//! Observables of relaxed sheets (§II–IV) and the analytic c-cone solution (appendix B).

pub mod ccone_theory;
pub mod dcone_theory;
pub mod figures;
pub mod kelvin;
pub mod plots;
pub mod rim;
