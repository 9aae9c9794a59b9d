//! Tangential slot: the friction force in the tangent plane of the contact.
//!
//! Models: [`mindlin`] (Mindlin history spring with a Coulomb cap) and `Off`.

mod mindlin;

use crate::lane::Lane;
pub use mindlin::mindlin;
use serde::{Deserialize, Serialize};

/// Which tangential model a [`crate::ContactLaw`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum TangentialModel {
    /// No tangential force.
    Off,
    /// Mindlin history spring with Coulomb cap ([`mindlin`]).
    #[default]
    History,
}

impl TangentialModel {
    /// Every model under the name a scenario gives it.
    pub const NAMES: [(&'static str, TangentialModel); 2] =
        [("mindlin", TangentialModel::History), ("off", TangentialModel::Off)];
}

/// Inputs of the tangential slot, on lanes ([`crate::lane`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialInput<L: Lane = f64> {
    /// Unit contact normal (from j to i).
    pub normal: L::Vec3,
    /// Relative tangential velocity of the surfaces at the contact point `v_tr` [m/s].
    pub slip_velocity: L::Vec3,
    /// Tangential stiffness `k_t` [N/m] from the normal slot.
    pub stiffness: L,
    /// Tangential dashpot coefficient `γ_t` [kg/s] from the normal slot.
    pub damping: L,
    /// Friction coefficient `μ` [-].
    pub friction: L,
    /// Normal force magnitude the Coulomb cap sees `|F_n|` [N].
    pub normal_force: L,
}
