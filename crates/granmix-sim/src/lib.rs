//! The granmix DEM engine.
//!
//! * [`ParticleSet`]: particles stored one array per field, reordered by grid cell at every
//!   neighbour rebuild for memory locality;
//! * [`ContactState`]: the Verlet list and the contact histories, carried across rebuilds and
//!   reorders by persistent particle id;
//! * [`PlaneWall`]: analytic plane walls (triangle-mesh tools come from the tool crate);
//! * [`World`] (state) + [`StepParams`] (inputs) + [`Pipeline`] (scratch and timers):
//!   [`Pipeline::step`] runs the named stages of one velocity-Verlet step (LIGGGHTS
//!   `nve/sphere`);
//! * [`diagnostics`]: per-species figures (mean height, energy, contacts) and the thief-sample
//!   slab profile;
//! * [`settle`]: the reference settle case and its parameterised builder ([`settle::SettleCase`]).
//!
//! Results are bit-identical for any number of rayon threads. On two threads or more the steps
//! between two neighbour rebuilds are taken by a team of that many threads that stays awake
//! from stage to stage (spin barriers, one wake-up per run of steps); rebuilds, the first force
//! evaluation and air drag run on rayon's pool.

mod contacts;
mod drag;
mod forces;
mod integrate;
mod mesh_walls;
mod params;
mod particles;
mod pipeline;
mod team;
mod walls;
mod world;

pub use contacts::{CarriedContact, ContactState, MemoryUse, RebuildTimes};
pub use drag::{AirDrag, AIR_VISCOSITY, CARRIED_SOLIDS_FRACTION, MAX_AIR_CELLS};
pub use mesh_walls::{MeshCandidates, MeshSlot, ToolLoad, MESH_SLOTS};
pub use params::{check_time_step, min_rayleigh_time, StepParams, TimeStepTooLarge, DEFAULT_RAYLEIGH_FRACTION};
pub use particles::{ParticleId, ParticleInit, ParticleSet, PermuteScratch};
pub use pipeline::{Pipeline, StageTimers, StepError};
pub use walls::PlaneWall;
pub use world::{RemovedParticle, StartMotionError, World};

/// Revision of the engine's results: raised by every change that alters trajectories (a contact
/// law, the integrator, the neighbour search), so that cached runs of an earlier revision are
/// not taken for runs of this one (`granmix::study::cache_key`).
///
/// * 1: the engine as validated against LIGGGHTS;
/// * 2: the EPSD2 rolling torque kept in the tangent plane of the current normal; neighbour
///   rebuilds after removals at the sink search every neighbouring cell;
/// * 3: on one-sided tools, when the closest feature says a centre is outside, no farther
///   triangle may read it as "behind the surface" (such a reading kicked parcels off a thin
///   blade), and an edge or vertex on a patch that already has a contact adds none.
pub const PHYSICS_REVISION: u32 = 3;

pub mod diagnostics;
pub mod settle;

pub use granmix_tool as tool;
