//! Files: VTK XML state files, checkpoints, summaries.

pub mod checkpoint;
pub mod state;
pub mod vtu;
