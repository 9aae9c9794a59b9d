//! Stokes drag of the interstitial air (`materials.air_drag`, the engine's drag stage): a lone
//! parcel falls as the analytic Stokes solution `v(t) = g τ (1 − e^{−t/τ})` towards `g τ / λ`; a
//! dense block moving as one carries its air and feels no drag; the stage is bit-identical on 1,
//! 2 and 3 threads and a fresh pipeline continues a drag run exactly.

use glam::DVec3;
use granmix_sim::{settle, AirDrag, Pipeline, StepParams, World, AIR_VISCOSITY};
use granmix_tests::{frictionless, sphere, state_hash, table, world, MATERIAL};
use std::f64::consts::PI;

/// Parcel radius [m] and coarse-graining factor of the falling-parcel case: a 40 µm real
/// particle of 1536 kg/m³, τ = ρ d² / (18 μ) = 7.6 ms.
const RADIUS: f64 = 0.5e-3;
const SCALE: f64 = 25.0;

fn falling(factor: f64) -> (World, StepParams, f64) {
    let mut w = world(
        &[sphere(DVec3::ZERO, DVec3::ZERO, RADIUS, MATERIAL.density)],
        vec![],
        table(frictionless(0.5)),
        granmix_contact::ContactLaw::paper(),
    );
    w.gravity = DVec3::new(0.0, 0.0, -9.81);
    let drag = AirDrag::coarse_grained(factor, SCALE, 2.0 * RADIUS);
    let d_real = 2.0 * RADIUS / SCALE;
    let tau = MATERIAL.density * d_real * d_real / (18.0 * AIR_VISCOSITY);
    assert!((drag.relaxation_time(2.0 * RADIUS, MATERIAL.density) * factor / tau - 1.0).abs() < 1e-12);
    let params = StepParams { air_drag: Some(drag), ..StepParams::from_rayleigh(&w.particles, &w.materials, 0.2) };
    (w, params, tau)
}

#[test]
fn a_lone_parcel_follows_the_stokes_solution_to_its_terminal_velocity() {
    let g = 9.81;
    let (mut w, params, tau) = falling(1.0);
    let mut pipe = Pipeline::new();
    let mut worst = 0.0f64;
    for k in 1..=40 {
        let t = 0.25 * tau * k as f64;
        let steps = ((t - w.time) / params.dt).round() as u64;
        pipe.run(&mut w, &params, steps).unwrap();
        let analytic = g * tau * (1.0 - (-w.time / tau).exp());
        worst = worst.max((-w.particles.velocity[0].z - analytic).abs() / (g * tau));
    }
    eprintln!("Stokes fall: largest |v − v_analytic| / (g τ) over 10 τ = {worst:.2e} (dt = τ/{:.0})", tau / params.dt);
    assert!(worst < 0.01, "{worst}");
    assert!(w.particles.velocity[0].x == 0.0 && w.particles.velocity[0].y == 0.0);
    // λ = 2 halves the terminal velocity.
    let (mut w2, params2, _) = falling(2.0);
    pipe = Pipeline::new();
    pipe.run(&mut w2, &params2, (6.0 * tau / params2.dt) as u64).unwrap();
    let terminal = -w2.particles.velocity[0].z;
    let error = terminal / (g * tau / 2.0) - 1.0;
    eprintln!("terminal velocity at λ = 2: {terminal:.5e} m/s, {:.2e} from g τ / λ", error);
    assert!(error.abs() < 0.01, "{error}");
}

#[test]
fn a_dense_block_moving_as_one_feels_no_drag() {
    // An FCC block of 12³ unit cells (6,912 parcels, solids fraction 0.74, no contacts).
    let (r, n) = (0.5e-3, 12);
    let a = 2f64.sqrt() * 2.0 * r * 1.001;
    let basis = [DVec3::ZERO, DVec3::new(0.5, 0.5, 0.0), DVec3::new(0.5, 0.0, 0.5), DVec3::new(0.0, 0.5, 0.5)];
    let u = DVec3::new(0.3, -0.2, 0.1);
    let mut spheres = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                for b in basis {
                    let x = (DVec3::new(i as f64, j as f64, k as f64) + b) * a;
                    spheres.push(sphere(x, u, r, MATERIAL.density));
                }
            }
        }
    }
    let mut w = world(&spheres, vec![], table(frictionless(0.5)), granmix_contact::ContactLaw::paper());
    let drag = AirDrag::coarse_grained(1.0, 25.0, 2.0 * r);
    let params = StepParams { air_drag: Some(drag), ..StepParams::from_rayleigh(&w.particles, &w.materials, 0.2) };
    Pipeline::new().step(&mut w, &params).unwrap();
    let stokes = 3.0 * PI * drag.viscosity * 2.0 * r * u.length();
    let side = n as f64 * a;
    let (mut inner, mut inner_max, mut edge_max) = (0, 0.0f64, 0.0f64);
    let p = &w.particles;
    for i in 0..p.len() {
        let x = p.position[i];
        let depth = x.min_element().min((DVec3::splat(side - a) - x).min_element());
        let f = p.force[i].length() / stokes;
        if depth > drag.cell_size {
            inner += 1;
            inner_max = inner_max.max(f);
        } else if depth < 0.1 * a {
            edge_max = edge_max.max(f);
        }
    }
    eprintln!("dense block: {inner} inner parcels, largest drag {inner_max:.1e} of Stokes; faces up to {edge_max:.2}");
    assert!(inner > 500, "{inner}");
    assert!(inner_max < 1e-9, "{inner_max}");
    // The air is at rest beyond the block: parcels on its faces are slowed.
    assert!(edge_max > 0.05, "{edge_max}");
}

/// The settle case (3,200 spheres falling onto a floor) with air drag of τ = 2 ms.
fn settle_with_drag(threads: usize, split: bool) -> u64 {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
        let (mut w, params) = settle::settle_case(10, true);
        let d = settle::DIAMETER;
        let viscosity = 1536.0 * d * d / (18.0 * 2e-3);
        let params = StepParams { air_drag: Some(AirDrag { viscosity, cell_size: 3.0 * d }), ..params };
        if split {
            // A fresh pipeline halfway, as after a resume.
            Pipeline::new().run(&mut w, &params, 1500).unwrap();
            Pipeline::new().run(&mut w, &params, 1500).unwrap();
        } else {
            Pipeline::new().run(&mut w, &params, 3000).unwrap();
        }
        state_hash(&w)
    })
}

#[test]
fn drag_runs_are_identical_on_one_two_and_three_threads() {
    let h1 = settle_with_drag(1, false);
    assert_eq!(h1, settle_with_drag(2, false), "1 vs 2 threads");
    assert_eq!(h1, settle_with_drag(3, false), "1 vs 3 threads");
    assert_eq!(h1, settle_with_drag(2, true), "a fresh pipeline continues exactly");
    // The drag acts: without it the state differs.
    let (mut w, params) = settle::settle_case(10, true);
    Pipeline::new().run(&mut w, &params, 3000).unwrap();
    assert_ne!(h1, state_hash(&w));
}
