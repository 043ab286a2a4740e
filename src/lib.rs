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

/// Stack of the pool's threads, which run whole commands (`on_pool`): the main thread's
/// usual 8 MiB rather than rayon's 2 MiB.
const WORKER_STACK_BYTES: usize = 8 << 20;

/// Run `f` as one job on rayon's global pool (built here, with `RAYON_NUM_THREADS` threads
/// or one per core, where nothing has built it yet). Called from outside the pool, each
/// parallel section — faer's, thousands inside every sparse factorization and solve, and
/// the CPU backend's loops — is injected into the pool while the caller sleeps on a lock:
/// two context switches and a wake-up each. Inside it they are joins that a worker runs or
/// steals. Measured on the paper sheet: README, "Thread wake-ups and page faults in the
/// loop".
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    // An error means the pool exists already (a second call): that pool is used.
    let _ = rayon::ThreadPoolBuilder::new().stack_size(WORKER_STACK_BYTES).build_global();
    rayon::scope(|_| f())
}
