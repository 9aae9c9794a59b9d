//! Contact physics for granmix.
//!
//! The contact law is composed of four slots, evaluated in a fixed order for every touching pair:
//!
//! 1. **normal** ([`normal`]): Hertz spring with restitution damping; its typed output
//!    ([`normal::NormalOutput`]) carries the normal force and the stiffnesses the other slots need;
//! 2. **cohesion** ([`cohesion`]): SJKR, an attraction proportional to the contact area;
//! 3. **tangential** ([`tangential`]): Mindlin history spring with a Coulomb cap;
//! 4. **rolling** ([`rolling`]): EPSD2 elastic-plastic spring torque.
//!
//! Each slot but the normal one has an `Off` model; each model lives in a file named after it
//! (`normal/hertz.rs`, `tangential/mindlin.rs`, `rolling/epsd2.rs`, `cohesion/sjkr.rs`) and owns
//! its part of the per-contact state ([`ContactHistory`]). The models are written once over a
//! lane type ([`lane`]): `f64` for the scalar kernels, four lanes for [`batch`]. Material parameters are per-material-pair tables built once
//! ([`PairTable`]). Everything here is a pure function from contact geometry and kinematics to
//! forces, torques and the new contact state: no neighbour search, no I/O.
//!
//! Formulas follow LIGGGHTS-PUBLIC 3.8 (`pair gran model hertz tangential history cohesion sjkr
//! rolling_friction epsd2`); where LIGGGHTS has a quirk, the physically right behaviour is the
//! default and the LIGGGHTS behaviour is available through [`WallRollingRule`]. See
//! `docs/physics.md` for the equations with units and sources.
//!
//! ```
//! use granmix_contact::*;
//! use glam::DVec3;
//! let mat = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 };
//! let table = PairTableBuilder::new(vec![mat])
//!     .all_pairs(Interaction { restitution: 0.5, friction: 0.5, rolling_friction: 0.1, cohesion_energy_density: 0.0 })
//!     .build()
//!     .unwrap();
//! let law = ContactLaw::paper();
//! let a = SphereState { position: DVec3::ZERO, velocity: DVec3::X, omega: DVec3::ZERO, radius: 1e-3, mass: 6.4e-6 };
//! let b = SphereState { position: DVec3::new(1.999e-3, 0.0, 0.0), velocity: DVec3::ZERO, ..a };
//! let mut h = ContactHistory::default();
//! let out = contact_sphere_sphere(&law, table.get(MaterialId(0), MaterialId(0)), &a, &b, &mut h, 1e-7).unwrap();
//! assert!(out.force_on_i.x < 0.0); // pushed back, away from b
//! ```

pub mod batch;
pub mod cohesion;
pub mod lane;
mod law;
mod material;
pub mod normal;
pub mod rolling;
pub mod tangential;
pub mod timestep;

pub use law::{
    contact_sphere_sphere, contact_sphere_wall, evaluate_contact, ContactForces, ContactHistory, ContactLaw,
    PairGeometry, PairKinematics, SphereState, WallPoint, WallRollingRule,
};
pub use material::{
    Interaction, Material, MaterialError, MaterialId, PairCoefficients, PairParams, PairTable, PairTableBuilder,
};
