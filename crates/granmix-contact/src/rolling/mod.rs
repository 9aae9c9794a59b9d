//! Rolling slot: a resisting torque against the relative rolling of the two surfaces.
//!
//! Models: [`epsd2`] (elastic-plastic spring) and `Off`.

mod epsd2;

use crate::lane::Lane;
pub use epsd2::epsd2;
use serde::{Deserialize, Serialize};

/// Which rolling-resistance model a [`crate::ContactLaw`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum RollingModel {
    /// No rolling resistance.
    Off,
    /// EPSD2 elastic-plastic spring ([`epsd2`]).
    #[default]
    Epsd2,
}

impl RollingModel {
    /// Every model under the name a scenario gives it.
    pub const NAMES: [(&'static str, RollingModel); 2] = [("epsd2", RollingModel::Epsd2), ("off", RollingModel::Off)];
}

/// Inputs of the rolling slot, on lanes ([`crate::lane`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingInput<L: Lane = f64> {
    /// Unit contact normal (from j to i).
    pub normal: L::Vec3,
    /// Relative angular velocity `ω_r` [rad/s].
    pub relative_omega: L::Vec3,
    /// Tangential stiffness `k_t` [N/m] from the normal slot.
    pub tangential_stiffness: L,
    /// Effective rolling radius `R*` [m] (the particle radius for a wall).
    pub effective_radius: L,
    /// Rolling friction coefficient `μ_r` [-].
    pub rolling_friction: L,
    /// Normal force magnitude the limit sees `|F_n|` [N].
    pub normal_force: L,
}
