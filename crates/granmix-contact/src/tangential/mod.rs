//! Tangential slot: Mindlin history spring with a Coulomb cap (LIGGGHTS `tangential_model_history.h`).
//!
//! Per contact a shear displacement `ξ` [m] is kept. Each step:
//! 1. `ξ += v_tr Δt`, then `ξ` is projected onto the current tangent plane (its lost length is not restored);
//! 2. trial force `F_t = -k_t ξ` (total-displacement form with the current `k_t`);
//! 3. if `|k_t ξ| > μ |F_n|` the force is scaled to the Coulomb limit and `ξ = -F_t / k_t`
//!    (no dashpot while sliding); otherwise `F_t -= γ_t v_tr`.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Which tangential model a [`crate::ContactLaw`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum TangentialModel {
    /// No tangential force.
    Off,
    /// Mindlin history spring with Coulomb cap.
    #[default]
    History,
}

/// Inputs of the history model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialInput {
    /// Unit contact normal (from j to i).
    pub normal: DVec3,
    /// Relative tangential velocity of the surfaces at the contact point `v_tr` [m/s].
    pub slip_velocity: DVec3,
    /// Tangential stiffness `k_t` [N/m] from the normal slot.
    pub stiffness: f64,
    /// Tangential dashpot coefficient `γ_t` [kg/s] from the normal slot.
    pub damping: f64,
    /// Friction coefficient `μ` [-].
    pub friction: f64,
    /// Normal force magnitude the Coulomb cap sees `|F_n|` [N].
    pub normal_force: f64,
}

/// Updates the shear displacement `shear` [m] and returns the tangential force on particle i [N].
#[inline(always)]
pub fn history(input: &TangentialInput, shear: &mut DVec3, dt: f64) -> DVec3 {
    let n = input.normal;
    let mut xi = *shear + input.slip_velocity * dt;
    xi -= n * xi.dot(n);
    let kt = input.stiffness;
    let mut ft = -kt * xi;
    let ft_limit = input.friction * input.normal_force.abs();
    // Compare squares: the common sticking case needs no square root.
    let ft_elastic2 = kt * kt * xi.length_squared();
    if ft_elastic2 > ft_limit * ft_limit {
        let ft_elastic = ft_elastic2.sqrt();
        if ft_elastic > 0.0 {
            ft *= ft_limit / ft_elastic;
            xi = -ft / kt;
        } else {
            ft = DVec3::ZERO;
        }
    } else {
        ft -= input.damping * input.slip_velocity;
    }
    *shear = xi;
    ft
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let f = history(&input(DVec3::X * 1e-3, 10.0), &mut xi, 1e-3);
        assert!((f.x + 1e4 * 1e-6).abs() < 1e-15);
        assert_eq!(xi, DVec3::X * 1e-6);
    }

    #[test]
    fn slides_at_the_coulomb_limit_and_truncates_history() {
        let mut xi = DVec3::ZERO;
        for _ in 0..1000 {
            let f = history(&input(DVec3::X, 1.0), &mut xi, 1e-3);
            assert!(f.length() <= 0.5 + 1e-12);
        }
        assert!((xi.x - 0.5 / 1e4).abs() < 1e-15);
    }

    #[test]
    fn history_stays_in_the_tangent_plane() {
        let mut xi = DVec3::new(1e-6, 0.0, 1e-6);
        history(&input(DVec3::new(0.0, 0.0, 1.0), 100.0), &mut xi, 1e-3);
        assert_eq!(xi.z, 0.0);
    }
}
