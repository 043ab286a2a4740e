//! One writer per output directory: `thinsheet run` and `thinsheet analyze` hold an
//! exclusive advisory lock on `OUT/.lock` for as long as they write there, with the process
//! id written in the file. The lock is std's [`File::try_lock`] (`flock(2)` on Unix,
//! `LockFileEx` on Windows), which the kernel releases when the process ends, however it
//! ends (SIGKILL, OOM killer, power loss), so a lock is never stale: the file may stay
//! behind, but it only counts while a live process holds it. A second writer on the same
//! directory is refused with the first one's process id.
//!
//! The lock is advisory: it keeps thinsheet processes apart, not other programs.

use std::fs::File;
use std::path::{Path, PathBuf};

/// Name of the lock file inside the output directory.
pub const LOCK_FILE: &str = ".lock";

/// A held lock; dropping it (or the process ending) releases it.
#[derive(Debug)]
pub struct DirLock {
    _file: File,
    pub path: PathBuf,
}

#[derive(Debug)]
pub enum LockError {
    /// Another live process holds the lock; its id as written in the lock file, if readable.
    Busy {
        dir: PathBuf,
        pid: Option<u32>,
    },
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl std::fmt::Display for LockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LockError::Busy { dir, pid } => write!(
                f,
                "{}: another thinsheet run ({}) is using this output directory (it holds {}); wait for it to end or choose another --out",
                dir.display(),
                pid.map(|p| format!("process id {p}")).unwrap_or_else(|| "process id not yet written".into()),
                dir.join(LOCK_FILE).display()
            ),
            LockError::Io { path, error } => write!(f, "{}: cannot lock: {error}", path.display()),
        }
    }
}
impl std::error::Error for LockError {}

impl DirLock {
    /// Create `dir` if needed and lock it, without waiting. Temporary files that an earlier,
    /// killed run left behind (`.NAME.PID.tmp` of [`crate::io::atomic::write_atomic`])
    /// are removed once the lock is held, since no live run can be writing them.
    pub fn acquire(dir: &Path) -> Result<DirLock, LockError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |error| LockError::Io { path, error }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let path = dir.join(LOCK_FILE);
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(LockError::Busy { dir: dir.to_path_buf(), pid: read_pid(&path) })
            }
            Err(std::fs::TryLockError::Error(error)) => return Err(LockError::Io { path, error }),
        }
        use std::io::Write;
        let mut f = &file;
        f.set_len(0).map_err(io(&path))?;
        writeln!(f, "{}", std::process::id()).map_err(io(&path))?;
        remove_stale_temporaries(dir);
        Ok(DirLock { _file: file, path })
    }
}

/// The process id in a lock file; the holder writes it right after locking, so an empty
/// file is read again for up to half a second.
fn read_pid(path: &Path) -> Option<u32> {
    for _ in 0..25 {
        if let Some(pid) = std::fs::read_to_string(path).ok().and_then(|s| s.trim().parse().ok()) {
            return Some(pid);
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    None
}

fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        if is_temporary_name(name) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// `.NAME.PID.tmp`, as `write_atomic` names its temporary files.
fn is_temporary_name(name: &str) -> bool {
    let Some(stem) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp")) else { return false };
    match stem.rsplit_once('.') {
        Some((file, pid)) => !file.is_empty() && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()),
        None => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names() {
        assert!(is_temporary_name(".checkpoint.bin.1234.tmp"));
        assert!(is_temporary_name(".summary.json.7.tmp"));
        assert!(!is_temporary_name("checkpoint.bin"));
        assert!(!is_temporary_name(".lock"));
        assert!(!is_temporary_name(".x.tmp"));
        assert!(!is_temporary_name(".a.b12.tmp"));
    }

    #[test]
    fn a_second_lock_on_the_same_directory_is_refused_until_the_first_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(".checkpoint.bin.99.tmp"), b"torn").unwrap();
        let first = DirLock::acquire(dir.path()).unwrap();
        assert!(!dir.path().join(".checkpoint.bin.99.tmp").exists(), "stale temporary file kept");
        // The lock belongs to the open file (description), so a second open in the same
        // process conflicts just as another process would.
        match DirLock::acquire(dir.path()) {
            Err(LockError::Busy { pid, .. }) => assert_eq!(pid, Some(std::process::id())),
            other => panic!("expected Busy, got {other:?}"),
        }
        drop(first);
        DirLock::acquire(dir.path()).unwrap();
    }
}
