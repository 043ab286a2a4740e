//! `thinsheet theory` (in progress).
pub fn run(_t: crate::cli::Theory) -> Result<(), String> {
    Err("theory not implemented yet".into())
}
