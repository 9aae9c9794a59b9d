//! Checkpoints: the whole [`World`] (particles, contact histories, neighbour list, walls, tools,
//! clock) in a versioned, checksummed binary file, written to a temporary file, flushed to disk
//! and renamed, so a kill at any moment leaves the last good checkpoint intact. A run resumed
//! from a checkpoint continues bit for bit as the uninterrupted run would have.
//!
//! Layout: `GRMXCKPT` (8 bytes), format version (u32 LE), payload length (u64 LE), FNV-1a hash
//! of the payload (u64 LE), payload (bincode of `(World, extra bytes)`).

use granmix_sim::World;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Format version written by this build.
pub const CHECKPOINT_VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"GRMXCKPT";
const HEADER: usize = 8 + 4 + 8 + 8;

/// Why a checkpoint could not be written or read.
#[derive(Debug)]
pub enum CheckpointError {
    /// File system error.
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The file is not a granmix checkpoint, is truncated, corrupt, or of another version.
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong and what to do.
        reason: String,
    },
}

impl fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CheckpointError::Io { path, reason } => write!(f, "{}: {reason}", path.display()),
            CheckpointError::Invalid { path, reason } => {
                write!(f, "{}: not a usable checkpoint: {reason}", path.display())
            }
        }
    }
}

impl std::error::Error for CheckpointError {}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Writes `world` to `path` atomically ([`crate::atomic`]: temporary file, fsync, rename).
pub fn write_checkpoint(path: &Path, world: &World) -> Result<(), CheckpointError> {
    write_checkpoint_with(path, world, &[])
}

/// As [`write_checkpoint`], with `extra` bytes of the caller's own state (e.g. a run's insertion
/// counters), stored in the same file so that both are always consistent.
pub fn write_checkpoint_with(path: &Path, world: &World, extra: &[u8]) -> Result<(), CheckpointError> {
    let payload = bincode::serialize(&(world, extra)).map_err(|e| CheckpointError::Io {
        path: path.to_path_buf(),
        reason: format!("cannot encode the state: {e}"),
    })?;
    crate::atomic::write_with(path, |file| {
        file.write_all(MAGIC)?;
        file.write_all(&CHECKPOINT_VERSION.to_le_bytes())?;
        file.write_all(&(payload.len() as u64).to_le_bytes())?;
        file.write_all(&fnv1a(&payload).to_le_bytes())?;
        file.write_all(&payload)
    })
    .map_err(|e| CheckpointError::Io { path: e.path, reason: format!("cannot write ({})", e.source) })
}

/// Reads a checkpoint written by [`write_checkpoint`].
pub fn read_checkpoint(path: &Path) -> Result<World, CheckpointError> {
    read_checkpoint_with(path).map(|(w, _)| w)
}

/// Reads a checkpoint and its extra bytes.
pub fn read_checkpoint_with(path: &Path) -> Result<(World, Vec<u8>), CheckpointError> {
    let bytes =
        std::fs::read(path).map_err(|e| CheckpointError::Io { path: path.to_path_buf(), reason: e.to_string() })?;
    let invalid = |reason: String| CheckpointError::Invalid { path: path.to_path_buf(), reason };
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err(invalid("it does not start with the granmix checkpoint header".into()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != CHECKPOINT_VERSION {
        return Err(invalid(format!(
            "format version {version}, this granmix reads version {CHECKPOINT_VERSION}; resume it with the granmix that wrote it"
        )));
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes")) as usize;
    let hash = u64::from_le_bytes(bytes[20..28].try_into().expect("8 bytes"));
    let payload = &bytes[HEADER..];
    if payload.len() != len {
        return Err(invalid(format!("truncated: {} of {len} payload bytes", payload.len())));
    }
    if fnv1a(payload) != hash {
        return Err(invalid("its checksum does not match (the file is corrupt)".into()));
    }
    bincode::deserialize::<(World, Vec<u8>)>(payload).map_err(|e| invalid(format!("cannot decode the state: {e}")))
}
