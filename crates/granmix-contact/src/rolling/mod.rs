//! Rolling slot: a resisting torque against the relative rolling of the two surfaces.
//!
//! Models: [`epsd2`] (elastic-plastic spring), [`epsd2_unprojected`] (the same as LIGGGHTS
//! updates it, for comparisons) and `Off`.

mod epsd2;

use crate::lane::Lane;
pub use epsd2::{epsd2, epsd2_unprojected};
use serde::{Deserialize, Serialize};

/// Which rolling-resistance model a [`crate::ContactLaw`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum RollingModel {
    /// No rolling resistance.
    Off,
    /// EPSD2 elastic-plastic spring ([`epsd2`]).
    #[default]
    Epsd2,
    /// EPSD2 as LIGGGHTS updates it, the stored torque not projected onto the tangent plane
    /// ([`epsd2_unprojected`]); for comparisons with LIGGGHTS.
    Epsd2Unprojected,
}

impl RollingModel {
    /// Every model under the name a scenario gives it.
    pub const NAMES: [(&'static str, RollingModel); 3] = [
        ("epsd2", RollingModel::Epsd2),
        ("epsd2-unprojected", RollingModel::Epsd2Unprojected),
        ("off", RollingModel::Off),
    ];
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
