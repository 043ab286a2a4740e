//! Files: VTK XML state files, checkpoints, summaries.

pub mod checkpoint;
pub mod history;
pub mod state;
pub mod vtu;
