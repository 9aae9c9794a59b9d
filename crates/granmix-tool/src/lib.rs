//! Rigid tools for granmix: the chamber, stirrers, stators and deflectors of a mixer.
//!
//! * [`TriMesh`]: an in-memory triangle mesh with its topology ([`MeshTopology`]: edge
//!   adjacency and angle-weighted pseudo-normals, from parry3d-f64's half-edge mesh; smooth
//!   patches) and load checks ([`check_mesh`]).
//! * [`SpeedSchedule`]: constant speed, phases with finite motor acceleration, and the paper's
//!   400/100/400 rpm three-phase preset; `rpm(t)` and its exact integral `angle(t)`.
//! * [`Motion`]: fixed, or rotation about an axis through a point.
//! * [`Tool`]: mesh + motion + material + a body-frame triangle grid; [`Tool::contacts`] finds
//!   the contacts of a sphere with the tool: the closest feature of each triangle (face, edge or
//!   vertex), then one contact per smooth surface.
//!
//! Meshes live in the tool's body frame; a rotating tool is handled by moving the sphere into the
//! body frame, so the triangle grid never needs rebuilding or refitting. No file formats here:
//! STL reading and writing live in the I/O crate.

mod closest;
mod grid;
mod mesh;
pub mod mixer;
mod motion;
#[doc(hidden)]
pub mod parry;
mod schedule;
pub mod shapes;
mod tool;

pub use closest::{closest_point_triangle, Feature};
pub use mesh::{check_mesh, MeshIssue, MeshTopology, TriMesh};
pub use motion::{Motion, Pose};
pub use schedule::{Phase, ScheduleError, SpeedSchedule};
pub use tool::{MeshContact, Sidedness, Tool, ToolId, MAX_CONTACTS_PER_TOOL};
