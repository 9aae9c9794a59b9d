//! File formats for granmix. Everything that touches the file system lives here or above, never
//! in the physics kernels.
//!
//! * [`stl`]: STL meshes (ASCII and binary read, binary written atomically), converted to
//!   [`granmix_tool::TriMesh`] in metres and checked on load;
//! * [`checkpoint`]: versioned, checksummed, atomically written snapshots of a whole `World`.

pub mod checkpoint;
pub mod stl;
