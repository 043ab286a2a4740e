//! Checkpoints: the minimizer's full state, written atomically (temporary file, fsync,
//! rename, fsync of the directory), so a run killed at any moment leaves either the old or
//! the new checkpoint, never a torn one. A checksum catches files damaged otherwise.
//!
//! Layout: magic `THINSHEETCKPT1\n`, u64 header length, JSON header, then each named vector
//! as little-endian f64, then the FNV-1a 64-bit hash of everything before it.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const MAGIC: &[u8] = b"THINSHEETCKPT1\n";

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Header {
    pub version: String,
    /// Hash of the physics of the scene (everything but solver limits).
    pub scene_hash: String,
    pub method: String,
    pub n_values: usize,
    /// Names of the stored vectors, in order.
    pub vectors: Vec<String>,
    /// Minimizer scalars (method-specific JSON).
    pub scalars: serde_json::Value,
    /// Run bookkeeping (iterations, evaluations, elapsed seconds, history rows).
    pub run: serde_json::Value,
}

pub struct Checkpoint {
    pub header: Header,
    pub vectors: Vec<Vec<f64>>,
}

#[derive(Debug)]
pub struct CheckpointError {
    pub path: PathBuf,
    pub what: String,
}
impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "checkpoint {}: {}", self.path.display(), self.what)
    }
}
impl std::error::Error for CheckpointError {}

pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Test hook: milliseconds a checkpoint write waits between its complete, fsynced
/// temporary file and the rename, so a test can SIGKILL a run inside the write
/// (`tests/run_directory.rs`). Unset (the normal case), there is no wait.
pub const TEST_CHECKPOINT_DELAY_ENV: &str = "THINSHEET_TEST_CHECKPOINT_DELAY_MS";

fn test_checkpoint_delay() {
    if let Some(ms) = std::env::var(TEST_CHECKPOINT_DELAY_ENV).ok().and_then(|v| v.parse::<u64>().ok()) {
        std::thread::sleep(std::time::Duration::from_millis(ms));
    }
}

impl Checkpoint {
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let header = serde_json::to_vec(&self.header).expect("header serializes");
        let mut buf = Vec::with_capacity(64 + header.len() + 8 * self.header.n_values * self.vectors.len());
        buf.extend_from_slice(MAGIC);
        buf.extend_from_slice(&(header.len() as u64).to_le_bytes());
        buf.extend_from_slice(&header);
        for v in &self.vectors {
            assert_eq!(v.len(), self.header.n_values);
            for x in v {
                buf.extend_from_slice(&x.to_le_bytes());
            }
        }
        let h = fnv1a(&buf);
        buf.extend_from_slice(&h.to_le_bytes());
        super::atomic::write_atomic_with(path, &buf, test_checkpoint_delay)
    }

    pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let err = |what: String| CheckpointError { path: path.to_path_buf(), what };
        let buf = std::fs::read(path).map_err(|e| err(format!("cannot be read: {e}")))?;
        if buf.len() < MAGIC.len() + 16 || &buf[..MAGIC.len()] != MAGIC {
            return Err(err("is not a thinsheet checkpoint (bad magic)".into()));
        }
        let body = &buf[..buf.len() - 8];
        let stored = u64::from_le_bytes(buf[buf.len() - 8..].try_into().unwrap());
        if fnv1a(body) != stored {
            return Err(err("is damaged (checksum mismatch); delete it to start afresh".into()));
        }
        let hl = u64::from_le_bytes(body[MAGIC.len()..MAGIC.len() + 8].try_into().unwrap()) as usize;
        let hs = MAGIC.len() + 8;
        // Checked: a crafted length near usize::MAX must not wrap past the test.
        if hs.checked_add(hl).is_none_or(|end| end > body.len()) {
            return Err(err("is damaged (header length)".into()));
        }
        let header: Header =
            serde_json::from_slice(&body[hs..hs + hl]).map_err(|e| err(format!("has an unreadable header: {e}")))?;
        let data = &body[hs + hl..];
        let need = header.n_values.checked_mul(header.vectors.len()).and_then(|n| n.checked_mul(8));
        if need != Some(data.len()) {
            return Err(err(format!(
                "is damaged ({} data bytes for {} vectors of {} values)",
                data.len(),
                header.vectors.len(),
                header.n_values
            )));
        }
        let vectors = data
            .chunks(8 * header.n_values.max(1))
            .take(header.vectors.len())
            .map(|c| c.chunks(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect())
            .collect();
        Ok(Checkpoint { header, vectors })
    }

    pub fn vector(&self, name: &str) -> Option<&[f64]> {
        self.header.vectors.iter().position(|n| n == name).map(|i| self.vectors[i].as_slice())
    }
}
