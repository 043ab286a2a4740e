//! Rim observables (in progress).
use std::path::Path;
pub fn analyze_dir(_dir: &Path, _quiet: bool) -> Result<(), String> {
    Err("rim analysis not implemented yet".into())
}
