//! The one atomic file writer: every output that a reader may open while a run is writing
//! (states, checkpoints, summaries, tables) goes through it.

use std::io::Write;
use std::path::Path;

/// Write `bytes` to `path` atomically: to `.NAME.PID.tmp` beside it, fsync, rename over
/// `path`, fsync of the directory. If any step fails (disk full, file-size limit,
/// permissions) the temporary file is removed and `path` keeps its previous content; the
/// error says so.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, bytes, || {})
}

/// [`write_atomic`], calling `before_rename` once the temporary file is complete.
pub fn write_atomic_with(path: &Path, bytes: &[u8], before_rename: impl FnOnce()) -> std::io::Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        before_rename();
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        let kept = if path.exists() { "the previous file is left unchanged" } else { "nothing was written" };
        return Err(std::io::Error::new(e.kind(), format!("{e} ({kept})")));
    }
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
