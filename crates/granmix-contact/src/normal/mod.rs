//! Normal contact slot: Hertz spring with restitution-based damping.

mod hertz;

pub use hertz::hertz;
use serde::{Deserialize, Serialize};

/// Which normal force model a [`crate::ContactLaw`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum NormalModel {
    /// Hertz spring `4/3 E* sqrt(R*) δ^{3/2}` plus the Tsuji-type dashpot.
    #[default]
    Hertz,
}

/// What the normal slot needs from the contact geometry and kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalInput {
    /// Overlap `δn > 0` [m].
    pub overlap: f64,
    /// Normal relative velocity `vn = (vi - vj)·n` [m/s]; negative while approaching.
    pub normal_velocity: f64,
    /// Effective radius `R*` [m].
    pub effective_radius: f64,
    /// Effective mass `m*` [kg].
    pub effective_mass: f64,
}

/// Typed output of the normal slot, passed explicitly to the cohesion, tangential and rolling slots.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NormalOutput {
    /// Normal force along `n`, elastic plus damping, positive = repulsive [N].
    pub force: f64,
    /// Elastic part `kn δn` [N].
    pub elastic_force: f64,
    /// Tangential (Mindlin) stiffness `kt = 8 G* sqrt(R* δn)` [N/m], also the base of the EPSD2 rolling stiffness.
    pub tangential_stiffness: f64,
    /// Tangential dashpot coefficient `γt` [kg/s].
    pub tangential_damping: f64,
}
