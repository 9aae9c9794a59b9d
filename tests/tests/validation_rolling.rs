//! EPSD2 rolling resistance: a sphere rolling on a flat wall decelerates at `5/7 μ_r g` (the
//! plastic torque `μ_r R F_n` acting on a rolling sphere) and stops; the rolling torque never
//! exceeds `μ_r R* |F_n|`.

use glam::DVec3;
use granmix_contact::{
    contact_sphere_sphere, contact_sphere_wall, rolling::RollingModel, ContactHistory, ContactLaw, Interaction,
    MaterialId, SphereState, WallPoint,
};
use granmix_sim::{Pipeline, PlaneWall, StepParams};
use granmix_tests::*;

#[test]
fn rolling_sphere_decelerates_as_epsd2_predicts() {
    let (r, g, mu_r, v0): (f64, f64, f64, f64) = (2e-3, 9.81, 0.2, 0.1);
    let it = Interaction { restitution: 0.5, friction: 0.5, rolling_friction: mu_r, cohesion_energy_density: 0.0 };
    let t = table(it);
    let e_star = t.get(MaterialId(0), MaterialId(1)).effective_youngs_modulus;
    let m = MATERIAL.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let delta = (m * g / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let mut s = sphere(DVec3::Z * (r - delta), DVec3::X * v0, r, MATERIAL.density);
    s.omega = DVec3::Y * (v0 / r);
    let mut law = ContactLaw::hertz_mindlin();
    law.rolling = RollingModel::Epsd2;
    let mut w = world(&[s], vec![PlaneWall::new(DVec3::ZERO, DVec3::Z, MaterialId(1))], t, law);
    w.gravity = -DVec3::Z * g;
    let params = StepParams::new(2e-6, 1e-4);
    let mut pipe = Pipeline::new();
    pipe.run(&mut w, &params, 5_000).unwrap();
    let v1 = w.particles.velocity[0].x;
    pipe.run(&mut w, &params, 10_000).unwrap();
    let v2 = w.particles.velocity[0].x;
    let decel = (v1 - v2) / 0.02;
    let expected = 5.0 / 7.0 * mu_r * g;
    eprintln!("EPSD2 deceleration {decel:.5} m/s², model {expected:.5}");
    assert!((decel - expected).abs() / expected < 0.01);
    // It stops after about v0 / a and stays stopped.
    pipe.run(&mut w, &params, 50_000).unwrap();
    assert!(w.particles.velocity[0].x.abs() < 1e-4, "still moving at {}", w.particles.velocity[0].x);
}

#[test]
fn rolling_torque_never_exceeds_the_limit() {
    let it = Interaction { restitution: 0.3, friction: 0.5, rolling_friction: 0.15, cohesion_energy_density: 4000.0 };
    let t = table(it);
    let law = ContactLaw::paper();
    let mut s = 7u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut hw = ContactHistory::ZERO;
    let mut hp = ContactHistory::ZERO;
    let (r, m) = (1e-3, 6.4e-6);
    for step in 0..20_000 {
        let omega = DVec3::new(rnd(), rnd(), rnd()) * 400.0;
        let a = SphereState {
            position: DVec3::ZERO,
            velocity: DVec3::new(rnd(), rnd(), rnd()) * 0.1,
            omega,
            radius: r,
            mass: m,
        };
        let overlap = 1e-6 * (1.5 + rnd());
        let wall = WallPoint { normal: DVec3::Z, distance: r - overlap, velocity: DVec3::ZERO, omega: DVec3::ZERO };
        let out = contact_sphere_wall(&law, t.get(MaterialId(0), MaterialId(1)), &a, &wall, &mut hw, 1e-6).unwrap();
        let limit = 0.15 * r * out.normal_force.abs();
        assert!(hw.rolling_torque.length() <= limit * (1.0 + 1e-12), "step {step}: wall");
        let b = SphereState {
            position: DVec3::new(0.0, 0.0, 2.0 * r - overlap),
            omega: -omega,
            velocity: DVec3::ZERO,
            ..a
        };
        let out = contact_sphere_sphere(&law, t.get(MaterialId(0), MaterialId(0)), &a, &b, &mut hp, 1e-6).unwrap();
        let limit = 0.15 * (r / 2.0) * out.normal_force.abs();
        assert!(hp.rolling_torque.length() <= limit * (1.0 + 1e-12), "step {step}: pair");
    }
}
