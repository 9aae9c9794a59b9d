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

/// Format version written by this build. Version 3 keeps a plane-wall history per candidate
/// pair; version 2 (one per particle and plane) is read and converted.
pub const CHECKPOINT_VERSION: u32 = 3;
/// The oldest format version this build reads.
const OLDEST_READ: u32 = 2;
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
    if !(OLDEST_READ..=CHECKPOINT_VERSION).contains(&version) {
        return Err(invalid(format!(
            "format version {version}, this granmix reads versions {OLDEST_READ} to {CHECKPOINT_VERSION}; resume it with the granmix that wrote it"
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
    let (mut world, extra) = bincode::deserialize::<(World, Vec<u8>)>(payload)
        .map_err(|e| invalid(format!("cannot decode the state: {e}")))?;
    if version == 2 {
        // Same fields; the plane histories were laid out by particle and plane.
        let n = world.particles.len();
        world.contacts.adopt_plane_history_by_particle(n);
    }
    Ok((world, extra))
}

#[cfg(test)]
mod tests {
    use super::*;
    use granmix_contact::ContactHistory;
    use granmix_sim::{settle, Pipeline};

    /// The neighbour list keeps its reference positions one array per axis, but saves them as
    /// one position per particle, as checkpoints of format 3 always held them: older files
    /// read the same.
    #[test]
    fn reference_positions_are_saved_as_one_position_per_particle() {
        let (mut world, params) = settle::settle_case(4, true);
        Pipeline::new().run(&mut world, &params, 50).unwrap();
        let reference = world.contacts.list.reference_positions();
        assert_eq!(reference.len(), world.particles.len());
        let as_positions: Vec<glam::DVec3> = (0..reference.len()).map(|i| reference.get(i)).collect();
        let bytes = bincode::serialize(reference).unwrap();
        assert_eq!(bytes, bincode::serialize(&as_positions).unwrap());
        let back: granmix_grid::ReferencePositions = bincode::deserialize(&bytes).unwrap();
        assert_eq!(&back, reference);
    }

    /// A state written by format 2 (plane histories by particle and plane) is read into one
    /// history per candidate, and the run goes on from it as from the same state in format 3.
    #[test]
    fn a_version_2_checkpoint_is_read_with_a_plane_history_per_candidate() {
        let (mut world, params) = settle::settle_case(6, true);
        Pipeline::new().run(&mut world, &params, 1500).unwrap();
        let c = &world.contacts;
        let touching = c.wall_history.iter().filter(|h| **h != ContactHistory::ZERO).count();
        assert!(touching > 20, "the settled bed rests on the floor: {touching} plane contacts");
        assert_eq!(c.wall_history.len(), c.wall_candidates.len());

        let (np, n) = (c.n_planes, world.particles.len());
        let mut old = world.clone();
        let mut by_particle = vec![ContactHistory::ZERO; n * np];
        for (&(i, w), h) in c.wall_candidates.iter().zip(&c.wall_history) {
            by_particle[i as usize * np + w as usize] = *h;
        }
        old.contacts.wall_history = by_particle;
        let payload = bincode::serialize(&(&old, &[] as &[u8])).unwrap();
        let dir = std::env::temp_dir().join(format!("granmix-ckpt-v2-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("v2.ckpt");
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&fnv1a(&payload).to_le_bytes());
        bytes.extend_from_slice(&payload);
        std::fs::write(&path, bytes).unwrap();

        let mut back = read_checkpoint(&path).unwrap();
        assert_eq!(back.contacts.wall_history, world.contacts.wall_history);
        for (i, w) in [(0, 4), (n / 2, 4), (n - 1, 0)] {
            assert_eq!(back.contacts.plane_history(i, w), old.contacts.wall_history[i * np + w]);
        }
        Pipeline::new().run(&mut back, &params, 300).unwrap();
        Pipeline::new().run(&mut world, &params, 300).unwrap();
        let bits = |w: &World| w.particles.position.iter().map(|x| x.to_array().map(f64::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&world));
        std::fs::remove_dir_all(&dir).ok();
    }
}
