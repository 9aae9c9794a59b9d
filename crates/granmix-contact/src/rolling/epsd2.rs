//! EPSD2 elastic-plastic spring rolling torque (K. Iwashita, M. Oda, "Rolling resistance at
//! contacts in simulation of shear band development by DEM", J. Eng. Mech. 124 (1998) 285; as
//! LIGGGHTS `rolling_model_epsd2.h`). No dashpot.
//!
//! * relative rolling rate `ω_r` with its torsional part along `n` removed;
//! * rolling stiffness `k_r = k_t R*²`;
//! * `M_r = M_r,old + k_r ω_r,t Δt`, projected onto the tangent plane of the current normal, capped
//!   at `μ_r R* |F_n|`; the capped value is stored. (LIGGGHTS does not project: see
//!   `docs/physics.md` §6 for why granmix does.)
//! * Particle i receives `-M_r`, particle j `+M_r`.
//!
//! [`epsd2_unprojected`] is LIGGGHTS's update exactly (no projection), for comparisons with it.

use super::RollingInput;
use crate::lane::{Lane, Vec3Lane};

/// Updates the stored rolling torque `torque` [N m] and returns `M_r` [N m].
#[inline(always)]
pub fn epsd2<L: Lane>(input: &RollingInput<L>, torque: &mut L::Vec3, dt: f64) -> L::Vec3 {
    update(input, torque, dt, true)
}

/// As [`epsd2`] without the projection onto the current tangent plane: the stored torque keeps
/// whatever part of it the turning normal has come to lie along (LIGGGHTS 3.8,
/// `rolling_model_epsd2.h`). For comparisons with LIGGGHTS only; on a blade that holds cohesive
/// parcels this part spins them up without bound (`docs/physics.md` §6).
#[inline(always)]
pub fn epsd2_unprojected<L: Lane>(input: &RollingInput<L>, torque: &mut L::Vec3, dt: f64) -> L::Vec3 {
    update(input, torque, dt, false)
}

#[inline(always)]
fn update<L: Lane>(input: &RollingInput<L>, torque: &mut L::Vec3, dt: f64, project: bool) -> L::Vec3 {
    let n = input.normal;
    let w = input.relative_omega;
    let wt = w - n.scale(w.dot(n));
    let kr = input.tangential_stiffness * input.effective_radius * input.effective_radius;
    let m = *torque + wt.scale(L::splat(dt) * kr);
    // The stored torque was built in the tangent plane of an earlier normal. Its part along the
    // current normal would be a torsional torque that no rate unloads and nothing resists: on a
    // contact whose normal keeps turning (a parcel held on a rotating blade by cohesion) it
    // spins the sphere up about the normal without bound. Project it out, as the shear history
    // is projected.
    let m = if project { m - n.scale(m.dot(n)) } else { m };
    let limit = input.normal_force.abs() * input.effective_radius * input.rolling_friction;
    let mag2 = m.dot(m);
    // Squares are compared, so a torque below the limit needs no square root.
    let m = L::branch(mag2.gt(limit * limit), || m.scale(limit / mag2.sqrt()), || m);
    *torque = m;
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn torque_never_exceeds_the_plastic_limit() {
        let input = RollingInput {
            normal: DVec3::Z,
            relative_omega: DVec3::new(10.0, -3.0, 50.0),
            tangential_stiffness: 1e4,
            effective_radius: 1e-3,
            rolling_friction: 0.2,
            normal_force: 2.0,
        };
        let mut m = DVec3::ZERO;
        for _ in 0..10_000 {
            let out = epsd2(&input, &mut m, 1e-5);
            assert!(out.length() <= 0.2 * 1e-3 * 2.0 * (1.0 + 1e-12));
            assert_eq!(out.z, 0.0, "torsion is removed");
        }
        assert!((m.length() - 4e-4).abs() < 1e-15);
    }

    #[test]
    fn stored_torque_stays_in_the_tangent_plane_when_the_normal_turns() {
        // The face of a blade pitched 45° turning about z at 250 rpm, a sphere rolling on it at
        // the cap: without the projection a turn of 0.1 rad already leaves a tenth of the stored
        // torque along the normal, a torsion nothing unloads.
        let omega = 250.0 * std::f64::consts::TAU / 60.0;
        let dt = 1e-5;
        let mut m = DVec3::ZERO;
        for k in 0..20_000 {
            let phi = omega * dt * k as f64;
            let n = DVec3::new(phi.cos(), phi.sin(), 1.0).normalize();
            let input = RollingInput {
                normal: n,
                relative_omega: n.cross(DVec3::Z) * 5.0,
                tangential_stiffness: 1e4,
                effective_radius: 1e-3,
                rolling_friction: 0.12,
                normal_force: 2.0,
            };
            let out = epsd2(&input, &mut m, dt);
            assert!(
                out.dot(n).abs() <= 1e-15 * out.length(),
                "step {k}: torsion {:e} of {:e}",
                out.dot(n),
                out.length()
            );
            assert!(out.length() <= 0.12 * 1e-3 * 2.0 * (1.0 + 1e-12));
        }
    }

    #[test]
    fn the_unprojected_update_keeps_the_torsion_a_turning_normal_leaves() {
        // The same blade as above. LIGGGHTS's update keeps the stored torque's part along the
        // turned normal; a rolling rate that stays zero leaves the torque as it was (below the
        // cap), where the projected update takes that part out.
        let dt = 1e-5;
        let stored = DVec3::new(1.0e-4, 0.0, 0.0);
        let n = DVec3::new(0.1f64.sin(), 0.0, 0.1f64.cos());
        let input = RollingInput {
            normal: n,
            relative_omega: DVec3::ZERO,
            tangential_stiffness: 1e4,
            effective_radius: 1e-3,
            rolling_friction: 0.12,
            normal_force: 2.0,
        };
        let (mut a, mut b) = (stored, stored);
        let unprojected = epsd2_unprojected(&input, &mut a, dt);
        let projected = epsd2(&input, &mut b, dt);
        assert_eq!(unprojected, stored);
        assert!((unprojected.dot(n) - 1.0e-4 * 0.1f64.sin()).abs() < 1e-18);
        assert!(projected.dot(n).abs() < 1e-20);
        assert!((projected - (stored - n * stored.dot(n))).length() < 1e-20);
    }
}
