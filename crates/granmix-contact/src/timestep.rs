//! Time-step criteria: the Rayleigh time (paper eq. 2) and the Hertz contact duration.

use crate::Material;

/// Rayleigh time of a sphere [s]: `T_R = π R sqrt(ρ/G) / (0.1631 ν + 0.8766)`, with `G = E/(2(1+ν))`.
///
/// ```
/// use granmix_contact::{timestep::rayleigh_time, Material};
/// let m = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 };
/// let t = rayleigh_time(2e-3, &m);
/// assert!((t - 8.414e-5).abs() < 1e-8);
/// ```
pub fn rayleigh_time(radius: f64, material: &Material) -> f64 {
    std::f64::consts::PI * radius * (material.density / material.shear_modulus()).sqrt()
        / (0.1631 * material.poisson_ratio + 0.8766)
}

/// Duration [s] of an elastic Hertz impact at normal approach speed `speed` [m/s]:
/// `t_c = 2.8683 (m*² / (R* E*² v))^{1/5}` (Johnson, *Contact Mechanics*, §11.4).
pub fn hertz_contact_time(
    effective_mass: f64,
    effective_radius: f64,
    effective_youngs_modulus: f64,
    speed: f64,
) -> f64 {
    HERTZ_TIME_FACTOR
        * (effective_mass * effective_mass
            / (effective_radius * effective_youngs_modulus * effective_youngs_modulus * speed))
            .powf(0.2)
}

/// `t_c (R* E*² v / m*²)^{1/5}` for an elastic Hertz impact:
/// `2 (15/16)^{2/5} ∫₀¹ dx/√(1-x^{5/2}) = 2 (15/16)^{2/5} (2/5) B(2/5, 1/2)`.
pub const HERTZ_TIME_FACTOR: f64 = 2.868_265_699_195_3;
