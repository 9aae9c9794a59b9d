//! granmix: discrete element simulation of powder mixing in stirred mixers.
//!
//! This crate re-exports the public API of the workspace:
//!
//! * [`contact`]: materials, pair tables and the contact law (Hertz–Mindlin, EPSD2, SJKR);
//! * [`grid`]: cell grid and Verlet neighbour lists;
//! * [`tool`]: triangle-mesh tools, motions and stirrer speed schedules;
//! * [`sim`]: the engine (`World`, `StepParams`, `Pipeline`);
//! * [`mixing`]: mixing indices (the paper's mixing degree, Lacey, RSD, virtual sampling, porosity);
//! * [`io`]: STL meshes, checkpoints, VTK output;
//! * [`scenario`], [`run`], [`analysis`]: scenario files, running them, analysing the runs;
//! * [`stir`], [`mixer_case`]: the benchmark cases with meshes (the reference cylinder, a study's mixer);
//! * [`Error`]: why any of it could not be done, with its causes.
//!
//! ```
//! use granmix::sim::{settle, Pipeline};
//! let (mut world, params) = settle::settle_case(4, true); // 512 spheres
//! Pipeline::new().run(&mut world, &params, 10).unwrap();
//! assert_eq!(world.step, 10);
//! ```

/// The vector crate of the API (`DVec3`), re-exported so that programs using granmix need not
/// match its version.
pub use glam;

pub use granmix_contact as contact;
pub use granmix_grid as grid;
pub use granmix_io as io;
pub use granmix_mixing as mixing;
pub use granmix_sim as sim;
pub use granmix_tool as tool;

pub mod analysis;
pub mod error;
pub mod findings;
pub mod gap;
pub mod invariance;
pub mod lognormal;
pub mod mixer_case;
pub mod plausibility;
pub mod powders;
pub mod run;
pub mod scenario;
pub mod stir;
pub mod study;
pub mod summary;
pub mod sweep;
pub mod vessel;

pub use error::{Error, Result};

/// The README's code examples, compiled and run as doctests.
#[doc = include_str!("../../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
