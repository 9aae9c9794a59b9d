//! Cohesion slot: an attraction along the contact normal while the surfaces overlap.
//!
//! Models: SJKR ([`sjkr_force`], simplified JKR) and `Off`.

mod sjkr;

use serde::{Deserialize, Serialize};
pub use sjkr::{contact_area_sphere_sphere, contact_area_sphere_wall, resting_overlap, sjkr_force};

/// Which cohesion model a [`crate::ContactLaw`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum CohesionModel {
    /// No cohesion.
    Off,
    /// SJKR: `F = -k_c A` ([`sjkr_force`]).
    #[default]
    Sjkr,
}

impl CohesionModel {
    /// Every model under the name a scenario gives it.
    pub const NAMES: [(&'static str, CohesionModel); 2] = [("sjkr", CohesionModel::Sjkr), ("off", CohesionModel::Off)];
}
