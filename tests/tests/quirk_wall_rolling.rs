//! LIGGGHTS quirk (docs/physics.md §A.8.3): EPSD2 against a wall uses `(R-δ/2)/(R-δ) ω_i` and
//! ignores the wall's own spin. granmix uses `ω_i - ω_wall` by default and offers the LIGGGHTS rule.
//! These tests show that the rolling torque is the only thing the choice changes.

use glam::DVec3;
use granmix_contact::{
    contact_sphere_wall, rolling, ContactHistory, ContactLaw, Interaction, MaterialId, SphereState, WallPoint,
    WallRollingRule,
};
use granmix_tests::*;

fn setup() -> (granmix_contact::PairTable, ContactLaw, ContactLaw) {
    let it = Interaction { restitution: 0.17, friction: 0.4, rolling_friction: 0.15, cohesion_energy_density: 4000.0 };
    let relative = ContactLaw::paper();
    let liggghts = ContactLaw { wall_rolling: WallRollingRule::Liggghts, ..relative };
    (table(it), relative, liggghts)
}

#[test]
fn a_sphere_co_rotating_with_a_blade_feels_no_rolling_torque() {
    let (t, relative, liggghts) = setup();
    let p = t.get(MaterialId(0), MaterialId(1));
    let spin = DVec3::Z * 41.9; // 400 rpm
    let a = SphereState {
        position: DVec3::new(0.03, 0.0, 0.0),
        velocity: spin.cross(DVec3::new(0.03, 0.0, 0.0)),
        omega: spin,
        radius: 1e-3,
        mass: 6.4e-6,
    };
    let wall = WallPoint { normal: DVec3::X, distance: 0.999e-3, velocity: a.velocity, omega: spin };
    let mut h = ContactHistory::ZERO;
    for _ in 0..100 {
        contact_sphere_wall(&relative, p, &a, &wall, &mut h, 1e-6).unwrap();
    }
    assert_eq!(h.rolling_torque, DVec3::ZERO);
    let mut h = ContactHistory::ZERO;
    for _ in 0..100 {
        contact_sphere_wall(&liggghts, p, &a, &wall, &mut h, 1e-6).unwrap();
    }
    assert!(h.rolling_torque.length() > 0.0, "LIGGGHTS brakes a co-rotating sphere");
}

#[test]
fn the_rule_changes_only_the_rolling_torque() {
    let (t, relative, liggghts) = setup();
    let p = t.get(MaterialId(0), MaterialId(1));
    let mut s = 3u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let (mut h1, mut h2) = (ContactHistory::ZERO, ContactHistory::ZERO);
    for _ in 0..1000 {
        let a = SphereState {
            position: DVec3::ZERO,
            velocity: DVec3::new(rnd(), rnd(), rnd()),
            omega: DVec3::new(rnd(), rnd(), rnd()) * 100.0,
            radius: 1e-3,
            mass: 6.4e-6,
        };
        let distance = 1e-3 - 1e-6 * (1.0 + rnd());
        let wall = WallPoint {
            normal: DVec3::Z,
            distance,
            velocity: DVec3::new(rnd(), rnd(), 0.0),
            omega: DVec3::new(rnd(), rnd(), rnd()) * 50.0,
        };
        let (m1, m2) = (h1.rolling_torque, h2.rolling_torque);
        let o1 = contact_sphere_wall(&relative, p, &a, &wall, &mut h1, 1e-6).unwrap();
        let o2 = contact_sphere_wall(&liggghts, p, &a, &wall, &mut h2, 1e-6).unwrap();
        // Force and tangential state are identical, bit for bit.
        assert_eq!(o1.force_on_i, o2.force_on_i);
        assert_eq!(o1.normal_force, o2.normal_force);
        assert_eq!(h1.shear, h2.shear);
        // The torques differ by exactly the difference of the two EPSD2 torques.
        let overlap = a.radius - distance;
        let kt = 8.0 * p.effective_shear_modulus * (a.radius * overlap).sqrt();
        let input = |w: DVec3| rolling::RollingInput {
            normal: DVec3::Z,
            relative_omega: w,
            tangential_stiffness: kt,
            effective_radius: a.radius,
            rolling_friction: 0.15,
            normal_force: o1.normal_force,
        };
        let (mut s1, mut s2) = (m1, m2);
        let r1 = rolling::epsd2(&input(a.omega - wall.omega), &mut s1, 1e-6);
        let lever = a.radius - 0.5 * overlap;
        let r2 = rolling::epsd2(&input(a.omega * (lever / distance)), &mut s2, 1e-6);
        let d = (o1.torque_on_i - o2.torque_on_i) - (r2 - r1);
        assert!(d.length() <= 1e-12 * (r1.length() + r2.length() + 1e-30), "torque difference {d:?}");
        assert_eq!(s1, h1.rolling_torque);
        assert_eq!(s2, h2.rolling_torque);
    }
}
