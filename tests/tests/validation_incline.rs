//! A sphere on an inclined plane (gravity tilted by θ over a plane wall): at rest below the
//! friction and rolling limits; above them the analytic accelerations of rolling without slipping
//! (`5/7 g sin θ`), rolling against EPSD2 at its plastic limit (`5/7 g (sin θ - μ_r cos θ)`) and
//! sliding (`g (sin θ - μ cos θ)`).

use glam::DVec3;
use granmix_contact::{rolling::RollingModel, ContactLaw, Interaction, MaterialId};
use granmix_sim::{Pipeline, PlaneWall, StepParams, World};
use granmix_tests::*;

const R: f64 = 2e-3;
const G: f64 = 9.81;

fn incline(theta_deg: f64, friction: f64, rolling_friction: f64, rolling: bool) -> World {
    let it = Interaction { restitution: 0.5, friction, rolling_friction, cohesion_energy_density: 0.0 };
    let t = table(it);
    let e_star = t.get(MaterialId(0), MaterialId(1)).effective_youngs_modulus;
    let th = theta_deg.to_radians();
    let m = MATERIAL.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    // Start at the static overlap so that the normal transient is small.
    let delta = (m * G * th.cos() / (4.0 / 3.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    let s = sphere(DVec3::Z * (R - delta), DVec3::ZERO, R, MATERIAL.density);
    let mut law = ContactLaw::hertz_mindlin();
    if rolling {
        law.rolling = RollingModel::Epsd2;
    }
    let mut w = world(&[s], vec![PlaneWall::new(DVec3::ZERO, DVec3::Z, MaterialId(1))], t, law);
    w.gravity = G * DVec3::new(th.sin(), 0.0, -th.cos());
    w
}

/// Mean acceleration along the slope between 0.05 s and 0.15 s [m/s²].
fn acceleration(w: &mut World) -> f64 {
    let params = StepParams::new(2e-6, 1e-4);
    let mut pipe = Pipeline::new();
    pipe.run(w, &params, 25_000).unwrap();
    let v1 = w.particles.velocity[0].x;
    pipe.run(w, &params, 50_000).unwrap();
    let v2 = w.particles.velocity[0].x;
    (v2 - v1) / 0.1
}

#[test]
fn at_rest_below_the_friction_and_rolling_limits() {
    // tan θ = 0.1 < μ_r = 0.2 < μ = 0.5
    let mut w = incline(0.1f64.atan().to_degrees(), 0.5, 0.2, true);
    let params = StepParams::new(2e-6, 1e-4);
    let mut pipe = Pipeline::new();
    pipe.run(&mut w, &params, 100_000).unwrap();
    let x0 = w.particles.position[0].x;
    pipe.run(&mut w, &params, 50_000).unwrap();
    let drift = (w.particles.position[0].x - x0).abs();
    let v = w.particles.velocity[0].length();
    eprintln!("at rest: drift over 0.1 s {drift:.3e} m, speed {v:.3e} m/s");
    assert!(drift < 1e-7, "sphere creeps {drift} m");
    assert!(v < 1e-5);
}

#[test]
fn rolls_without_slipping_at_five_sevenths_g_sin_theta() {
    let th: f64 = 20.0;
    let mut w = incline(th, 0.5, 0.0, false);
    let a = acceleration(&mut w);
    let expected = 5.0 / 7.0 * G * th.to_radians().sin();
    eprintln!("rolling: a = {a:.5} m/s², analytic {expected:.5}");
    assert!((a - expected).abs() / expected < 0.01);
    // No slip: surface velocity at the contact point vanishes.
    let p = &w.particles;
    let slip = p.velocity[0] + p.omega[0].cross(-DVec3::Z * R);
    assert!(slip.length() < 1e-3 * p.velocity[0].length());
}

#[test]
fn rolls_against_epsd2_at_its_plastic_limit() {
    let th: f64 = 20.0;
    let mu_r = 0.1;
    let mut w = incline(th, 0.5, mu_r, true);
    let a = acceleration(&mut w);
    let r = th.to_radians();
    let expected = 5.0 / 7.0 * G * (r.sin() - mu_r * r.cos());
    eprintln!("rolling with EPSD2: a = {a:.5} m/s², analytic {expected:.5}");
    assert!((a - expected).abs() / expected < 0.01);
}

#[test]
fn slides_at_g_sin_theta_minus_mu_cos_theta() {
    // tan 30° = 0.577 > 7/2 μ = 0.35: the sphere slips.
    let th: f64 = 30.0;
    let mu = 0.1;
    let mut w = incline(th, mu, 0.0, false);
    let a = acceleration(&mut w);
    let r = th.to_radians();
    let expected = G * (r.sin() - mu * r.cos());
    eprintln!("sliding: a = {a:.5} m/s², analytic {expected:.5}");
    assert!((a - expected).abs() / expected < 0.01);
}
