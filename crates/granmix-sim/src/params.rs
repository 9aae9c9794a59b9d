//! Immutable inputs of a step and the time-step rule.

use granmix_contact::timestep::rayleigh_time;
use granmix_contact::PairTable;
use serde::{Deserialize, Serialize};
use std::fmt;

use crate::drag::AirDrag;
use crate::particles::ParticleSet;

/// Default fraction of the Rayleigh time allowed as time step (the paper's 20 %).
pub const DEFAULT_RAYLEIGH_FRACTION: f64 = 0.2;

/// How the step is run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepParams {
    /// Time step `Δt` [s].
    pub dt: f64,
    /// Verlet skin [m]; the list is rebuilt when some particle moved more than half of it.
    pub skin: f64,
    /// Largest allowed `Δt / T_R` (default 0.2).
    pub max_rayleigh_fraction: f64,
    /// Accept a `Δt` above the limit (the user takes responsibility).
    pub force_time_step: bool,
    /// Stokes drag of the interstitial air; `None` (the default): no air, the stage is skipped.
    #[serde(default)]
    pub air_drag: Option<AirDrag>,
}

impl StepParams {
    /// A step of `dt` [s] with skin `skin` [m] and the default 20 % Rayleigh limit.
    pub fn new(dt: f64, skin: f64) -> Self {
        Self { dt, skin, max_rayleigh_fraction: DEFAULT_RAYLEIGH_FRACTION, force_time_step: false, air_drag: None }
    }

    /// The default step for `particles`: `fraction · T_R,min`, with a skin of half the smallest radius.
    pub fn from_rayleigh(particles: &ParticleSet, table: &PairTable, fraction: f64) -> Self {
        let tr = min_rayleigh_time(particles, table);
        let rmin = particles.radius.iter().copied().fold(f64::INFINITY, f64::min);
        Self::new(fraction * tr, 0.5 * rmin)
    }
}

/// Smallest Rayleigh time over all particles [s] (`∞` without particles).
pub fn min_rayleigh_time(particles: &ParticleSet, table: &PairTable) -> f64 {
    let mut best = f64::INFINITY;
    let mats = table.materials();
    for ((r, m), mass) in particles.radius.iter().zip(&particles.material).zip(&particles.mass) {
        // The particle's own density decides (a density-ratio study may override the material's).
        let density = mass / (4.0 / 3.0 * std::f64::consts::PI * r.powi(3));
        let mat = granmix_contact::Material { density, ..mats[m.0 as usize] };
        best = best.min(rayleigh_time(*r, &mat));
    }
    best
}

/// A time step above the Rayleigh limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepTooLarge {
    /// Requested `Δt` [s].
    pub dt: f64,
    /// Smallest Rayleigh time [s].
    pub rayleigh_time: f64,
    /// Largest allowed `Δt` [s].
    pub max_dt: f64,
    /// Allowed fraction.
    pub fraction: f64,
}

impl fmt::Display for TimeStepTooLarge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "time step {:.4e} s is {:.1} % of the Rayleigh time {:.4e} s; the largest allowed step is {:.4e} s \
             ({:.0} % of T_R). Lower the time step, or force it if you accept an unstable run.",
            self.dt,
            100.0 * self.dt / self.rayleigh_time,
            self.rayleigh_time,
            self.max_dt,
            100.0 * self.fraction
        )
    }
}

impl std::error::Error for TimeStepTooLarge {}

/// Checks `params.dt` against `fraction · T_R,min`.
pub fn check_time_step(
    params: &StepParams,
    particles: &ParticleSet,
    table: &PairTable,
) -> Result<(), TimeStepTooLarge> {
    let tr = min_rayleigh_time(particles, table);
    let max_dt = params.max_rayleigh_fraction * tr;
    if params.dt > max_dt && !params.force_time_step {
        return Err(TimeStepTooLarge {
            dt: params.dt,
            rayleigh_time: tr,
            max_dt,
            fraction: params.max_rayleigh_fraction,
        });
    }
    Ok(())
}
