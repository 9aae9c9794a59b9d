//! Mindlin tangential spring with history and a Coulomb cap (R. D. Mindlin, "Compliance of elastic
//! bodies in contact", J. Appl. Mech. 16 (1949) 259; as LIGGGHTS `tangential_model_history.h`).
//!
//! Per contact a shear displacement `ξ` [m] is kept. Each step:
//! 1. `ξ += v_tr Δt`, then `ξ` is projected onto the current tangent plane (its lost length is not restored);
//! 2. trial force `F_t = -k_t ξ` (total-displacement form with the current `k_t`);
//! 3. if `|k_t ξ| > μ |F_n|` the force is scaled to the Coulomb limit and `ξ = -F_t / k_t`
//!    (no dashpot while sliding); otherwise `F_t -= γ_t v_tr`.

use super::TangentialInput;
use crate::lane::{Lane, Vec3Lane};

/// Updates the shear displacement `shear` [m] and returns the tangential force on particle i [N].
///
/// The Coulomb test compares squares, so a sticking contact needs no square root; on lanes both
/// outcomes are computed and selected ([`Lane::branch`]).
#[inline(always)]
pub fn mindlin<L: Lane>(input: &TangentialInput<L>, shear: &mut L::Vec3, dt: f64) -> L::Vec3 {
    let n = input.normal;
    let xi = *shear + input.slip_velocity.scale(L::splat(dt));
    let xi = xi - n.scale(xi.dot(n));
    let kt = input.stiffness;
    let ft = xi.scale(-kt);
    let ft_limit = input.friction * input.normal_force.abs();
    let ft_elastic2 = kt * kt * xi.dot(xi);
    // Sliding implies `ft_elastic2 > 0`, so the square root below is never 0.
    let (ft, xi) = L::branch(
        ft_elastic2.gt(ft_limit * ft_limit),
        || {
            let ft = ft.scale(ft_limit / ft_elastic2.sqrt());
            (ft, (-ft).div_lanes(kt))
        },
        || (ft - input.slip_velocity.scale(input.damping), xi),
    );
    *shear = xi;
    ft
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn input(v: DVec3, fnorm: f64) -> TangentialInput {
        TangentialInput {
            normal: DVec3::Z,
            slip_velocity: v,
            stiffness: 1e4,
            damping: 0.0,
            friction: 0.5,
            normal_force: fnorm,
        }
    }

    #[test]
    fn sticks_elastically_below_the_coulomb_limit() {
        let mut xi = DVec3::ZERO;
        let f = mindlin(&input(DVec3::X * 1e-3, 10.0), &mut xi, 1e-3);
        assert!((f.x + 1e4 * 1e-6).abs() < 1e-15);
        assert_eq!(xi, DVec3::X * 1e-6);
    }

    #[test]
    fn slides_at_the_coulomb_limit_and_truncates_history() {
        let mut xi = DVec3::ZERO;
        for _ in 0..1000 {
            let f = mindlin(&input(DVec3::X, 1.0), &mut xi, 1e-3);
            assert!(f.length() <= 0.5 + 1e-12);
        }
        assert!((xi.x - 0.5 / 1e4).abs() < 1e-15);
    }

    #[test]
    fn history_stays_in_the_tangent_plane() {
        let mut xi = DVec3::new(1e-6, 0.0, 1e-6);
        mindlin(&input(DVec3::new(0.0, 0.0, 1.0), 100.0), &mut xi, 1e-3);
        assert_eq!(xi.z, 0.0);
    }
}
