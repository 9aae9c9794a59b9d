//! The time step is refused above 20 % of the Rayleigh time unless forced, with an error naming
//! the Rayleigh time and the largest allowed step; a run that blows up stops with an error.

use glam::DVec3;
use granmix_contact::{timestep::rayleigh_time, ContactLaw, MaterialId};
use granmix_sim::{settle, Pipeline, PlaneWall, StepError, StepParams};
use granmix_tests::*;

#[test]
fn step_above_the_rayleigh_limit_is_refused_with_the_numbers() {
    let (mut w, mut params) = settle::settle_case(4, true);
    let tr = rayleigh_time(2e-3, &MATERIAL);
    params.dt = 0.25 * tr;
    let err = Pipeline::new().step(&mut w, &params).unwrap_err();
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, StepError::TimeStep(_)));
    assert!(msg.contains(&format!("{tr:.4e}")), "names the Rayleigh time: {msg}");
    assert!(msg.contains(&format!("{:.4e}", 0.2 * tr)), "names the largest step: {msg}");
    assert_eq!(w.step, 0, "nothing was run");
    params.force_time_step = true;
    Pipeline::new().step(&mut w, &params).unwrap();
}

#[test]
fn default_step_is_a_fifth_of_the_rayleigh_time() {
    let (w, _) = settle::settle_case(4, true);
    let p = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
    assert!((p.dt - 0.2 * rayleigh_time(2e-3, &MATERIAL)).abs() < 1e-18);
}

#[test]
fn an_exploding_run_stops_with_an_error_instead_of_garbage() {
    // Two heavily overlapping spheres and a forced, absurd step.
    let a = sphere(DVec3::new(0.01, 0.01, 0.01), DVec3::ZERO, 1e-3, MATERIAL.density);
    let b = sphere(DVec3::new(0.0105, 0.01, 0.01), DVec3::ZERO, 1e-3, MATERIAL.density);
    let planes = PlaneWall::box_walls(DVec3::ZERO, DVec3::splat(0.02), true, MaterialId(1));
    let mut w = world(&[a, b], planes, table(frictionless(0.5)), ContactLaw::hertz_only());
    let params = StepParams { force_time_step: true, ..StepParams::new(1e-3, 1e-4) };
    let err = Pipeline::new().run(&mut w, &params, 1000).unwrap_err();
    eprintln!("{err}");
    assert!(matches!(err, StepError::Escaped { .. } | StepError::NonFinite { .. }));
}

#[test]
fn a_particle_leaving_the_domain_stops_the_run() {
    // A sphere thrown upwards out of an open box.
    let s = sphere(DVec3::new(0.01, 0.01, 0.005), DVec3::new(0.0, 0.0, 3.0), 1e-3, MATERIAL.density);
    let planes = PlaneWall::box_walls(DVec3::ZERO, DVec3::splat(0.02), false, MaterialId(1));
    let mut w = world(&[s], planes, table(frictionless(0.5)), ContactLaw::hertz_only());
    w.gravity = DVec3::new(0.0, 0.0, -9.81);
    w.domain = Some((DVec3::splat(-0.001), DVec3::splat(0.021)));
    let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
    let err = Pipeline::new().run(&mut w, &params, 10_000).unwrap_err();
    eprintln!("{err}");
    assert!(matches!(err, StepError::LeftDomain { .. }), "{err}");
    assert!(err.to_string().contains("left the simulation domain"));
    assert!(err.to_string().contains("m/s"), "the message gives the speed: {err}");
}
