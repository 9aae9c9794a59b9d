//! Hertz normal contact with the damping of Tsuji et al. (1992) as used by LIGGGHTS
//! (`normal_model_hertz.h`).
//!
//! * `Sn = 2 E* sqrt(R* δ)`, `St = 8 G* sqrt(R* δ)` (tangent stiffnesses)
//! * `kn = 4/3 E* sqrt(R* δ)` (secant), so `kn δ = 4/3 E* sqrt(R*) δ^{3/2}`
//! * `γn = -2 sqrt(5/6) β sqrt(Sn m*)`, `γt = -2 sqrt(5/6) β sqrt(St m*)`
//! * `Fn = kn δ - γn vn`
//!
//! The restitution this produces is only approximately the input `e` (see the validation tests).

use super::{NormalInput, NormalOutput};
use crate::lane::Lane;
use crate::PairCoefficients;

/// Evaluates the Hertz normal force. `limit_force` clips attractive damping forces at zero.
/// `tangential_damping` turns the tangential dashpot coefficient on.
#[inline(always)]
pub fn hertz<L: Lane>(
    params: &PairCoefficients<L>,
    input: &NormalInput<L>,
    limit_force: bool,
    tangential_damping: bool,
) -> NormalOutput<L> {
    let sqrt_rd = (input.effective_radius * input.overlap).sqrt();
    let sn = L::splat(2.0) * params.effective_youngs_modulus * sqrt_rd;
    let st = L::splat(8.0) * params.effective_shear_modulus * sqrt_rd;
    let kn = L::splat(4.0 / 3.0) * params.effective_youngs_modulus * sqrt_rd;
    let gamma_n = params.damping_prefactor * (sn * input.effective_mass).sqrt();
    // γt = -2 sqrt(5/6) β sqrt(St m*) = γn sqrt(St/Sn): one square root fewer per contact.
    let gamma_t = if tangential_damping { gamma_n * params.tangential_damping_ratio } else { L::splat(0.0) };
    let elastic = kn * input.overlap;
    let mut force = elastic - gamma_n * input.normal_velocity;
    if limit_force {
        force = L::select(force.lt(L::splat(0.0)), L::splat(0.0), force);
    }
    NormalOutput { force, elastic_force: elastic, tangential_stiffness: st, tangential_damping: gamma_t }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Interaction, Material, MaterialId, PairTableBuilder};

    #[test]
    fn static_force_is_hertz_and_matches_energy_derivative() {
        let m = Material { youngs_modulus: 1e7, poisson_ratio: 0.3, density: 1000.0 };
        let it = Interaction { restitution: 0.5, friction: 0.0, rolling_friction: 0.0, cohesion_energy_density: 0.0 };
        let t = PairTableBuilder::new(vec![m]).all_pairs(it).build().unwrap();
        let p = t.get(MaterialId(0), MaterialId(0));
        let r: f64 = 1e-3;
        // elastic energy U = 8/15 E* sqrt(R) δ^{5/2}; F = dU/dδ
        let energy = |d: f64| 8.0 / 15.0 * p.effective_youngs_modulus * r.sqrt() * d.powf(2.5);
        let d = 1e-5;
        let h = 1e-9;
        let fd = (energy(d + h) - energy(d - h)) / (2.0 * h);
        let out = hertz(
            &p.coefficients(),
            &NormalInput { overlap: d, normal_velocity: 0.0, effective_radius: r, effective_mass: 1e-6 },
            false,
            true,
        );
        assert!((out.force - fd).abs() / fd < 1e-7, "{} vs {}", out.force, fd);
    }
}
