//! thinsheet: energy minimization of thin elastic sheets (d-cones, c-cones) on triangulated
//! lattices, after J. W. Wang, "Rim curvature anomaly in thin conical sheets revisited".
//!
//! The data flow: config → scene → lattice → model → backend → minimizer → state →
//! analysis → output; each module talks to its neighbours only.

pub mod analysis;
pub mod backend;
pub mod bench;
pub mod certificate;
pub mod cli;
pub mod config;
pub mod deflection_hold;
pub mod frontier;
pub mod io;
pub mod lattice;
pub mod minimize;
pub mod model;
pub mod multigrid;
pub mod run;
pub mod scene;
pub mod sparse;
pub mod stability;
pub mod study;
