//! File formats for granmix. Everything that touches the file system lives here or above, never
//! in the physics kernels.
//!
//! * [`stl`]: STL meshes (ASCII and binary read, binary written atomically), converted to
//!   [`granmix_tool::TriMesh`] in metres and checked on load;
//! * [`checkpoint`]: versioned, checksummed, atomically written snapshots of a whole `World`;
//! * [`vtk`]: particles (`.vtu`), tool meshes (`.vtp`) and time series (`.pvd`) for ParaView.

pub mod checkpoint;
pub mod stl;
pub mod vtk;
