//! Normal contact slot: the repulsion of the overlapping surfaces.
//!
//! Models: [`hertz`] (Hertz spring with restitution-based damping). The slot has no `Off`
//! model: without a normal force nothing keeps two particles apart.

mod hertz;

use crate::lane::Lane;
pub use hertz::hertz;
use serde::{Deserialize, Serialize};

/// Which normal force model a [`crate::ContactLaw`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum NormalModel {
    /// Hertz spring `4/3 E* sqrt(R*) δ^{3/2}` plus the Tsuji-type dashpot.
    #[default]
    Hertz,
}

impl NormalModel {
    /// Every model under the name a scenario gives it.
    pub const NAMES: [(&'static str, NormalModel); 1] = [("hertz", NormalModel::Hertz)];
}

/// What the normal slot needs from the contact geometry and kinematics, on lanes
/// ([`crate::lane`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalInput<L: Lane = f64> {
    /// Overlap `δn > 0` [m].
    pub overlap: L,
    /// Normal relative velocity `vn = (vi - vj)·n` [m/s]; negative while approaching.
    pub normal_velocity: L,
    /// Effective radius `R*` [m].
    pub effective_radius: L,
    /// Effective mass `m*` [kg].
    pub effective_mass: L,
}

/// Typed output of the normal slot, passed explicitly to the cohesion, tangential and rolling slots.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NormalOutput<L: Lane = f64> {
    /// Normal force along `n`, elastic plus damping, positive = repulsive [N].
    pub force: L,
    /// Elastic part `kn δn` [N].
    pub elastic_force: L,
    /// Tangential (Mindlin) stiffness `kt = 8 G* sqrt(R* δn)` [N/m], also the base of the EPSD2 rolling stiffness.
    pub tangential_stiffness: L,
    /// Tangential dashpot coefficient `γt` [kg/s].
    pub tangential_damping: L,
}
