//! Files: VTK XML state files, checkpoints, summaries, the output directory's lock.

pub mod atomic;
pub mod checkpoint;
pub mod history;
pub mod lock;
pub mod state;
pub mod steps;
pub mod vtu;
