//! Head-on impacts through the whole engine: rebound against a high-precision integration of the
//! single-contact equation (0.5 %), the deviation of the Hertz dashpot's restitution from the
//! input `e`, and the elastic contact duration against Hertz theory (2 %).

use glam::DVec3;
use granmix_contact::timestep::hertz_contact_time;
use granmix_contact::{ContactLaw, MaterialId};
use granmix_sim::{Pipeline, PlaneWall, StepParams, World};
use granmix_tests::*;

/// Sizes and densities of the two spheres: (R_a, ρ_a, R_b, ρ_b).
const PAIRS: [(f64, f64, f64, f64); 2] = [(2e-3, 1536.0, 2e-3, 1536.0), (2e-3, 1536.0, 1.2e-3, 3000.0)];
const SPEED: f64 = 0.5;

/// Steps per elastic contact duration. The integrator (LIGGGHTS `nve/sphere`) evaluates the
/// dashpot on half-step velocities, which makes the rebound error first order in `Δt` (see
/// `restitution_error_is_first_order_in_the_time_step`); 400 steps per contact bring it below
/// 0.5 % for `e = 0.17`. The Rayleigh criterion of these spheres allows about 14.
const STEPS_PER_CONTACT: f64 = 400.0;

struct Impact {
    restitution: f64,
    duration: f64,
    reference: (f64, f64),
}

fn run_impact(
    world: &mut World,
    dt: f64,
    rel_speed: impl Fn(&World) -> f64,
    in_contact: impl Fn(&World) -> bool,
) -> (f64, f64) {
    let params = StepParams::new(dt, 1e-4);
    let mut pipe = Pipeline::new();
    let v0 = rel_speed(world);
    let mut touched = 0u64;
    let mut first = None;
    for _ in 0..200_000 {
        pipe.step(world, &params).unwrap();
        if in_contact(world) {
            first.get_or_insert(world.step);
            touched = world.step;
        } else if first.is_some() {
            break;
        }
    }
    let duration = (touched - first.unwrap() + 1) as f64 * dt;
    (-rel_speed(world) / v0, duration)
}

fn sphere_sphere(e: f64, pair: (f64, f64, f64, f64)) -> Impact {
    sphere_sphere_at(e, pair, STEPS_PER_CONTACT)
}

fn sphere_sphere_at(e: f64, (ra, rhoa, rb, rhob): (f64, f64, f64, f64), steps_per_contact: f64) -> Impact {
    let gap = 1e-5;
    let a = sphere(DVec3::ZERO, DVec3::X * SPEED / 2.0, ra, rhoa);
    let b = sphere(DVec3::X * (ra + rb + gap), -DVec3::X * SPEED / 2.0, rb, rhob);
    let mut w = world(&[a, b], vec![], table(frictionless(e)), ContactLaw::hertz_only());
    let p = *w.materials.get(MaterialId(0), MaterialId(0));
    let (ma, mb) = (w.particles.mass[0], w.particles.mass[1]);
    let (m_eff, r_eff) = (ma * mb / (ma + mb), ra * rb / (ra + rb));
    let tc = hertz_contact_time(m_eff, r_eff, p.effective_youngs_modulus, SPEED);
    let rel = |w: &World| {
        let p = &w.particles;
        let (ia, ib) = if p.id[0].0 == 0 { (0, 1) } else { (1, 0) };
        (p.velocity[ia] - p.velocity[ib]).x
    };
    let touching = |w: &World| {
        let p = &w.particles;
        (p.position[0] - p.position[1]).length() < p.radius[0] + p.radius[1]
    };
    let (restitution, duration) = run_impact(&mut w, tc / steps_per_contact, rel, touching);
    let reference = single_contact_reference(p.effective_youngs_modulus, p.damping_prefactor, r_eff, m_eff, SPEED, 1e5);
    Impact { restitution, duration, reference }
}

fn sphere_wall(e: f64, r: f64, rho: f64) -> Impact {
    let s = sphere(DVec3::Z * (r + 1e-5), -DVec3::Z * SPEED, r, rho);
    let plane = PlaneWall::new(DVec3::ZERO, DVec3::Z, MaterialId(1));
    let mut w = world(&[s], vec![plane], table(frictionless(e)), ContactLaw::hertz_only());
    let p = *w.materials.get(MaterialId(0), MaterialId(1));
    let m = w.particles.mass[0];
    let tc = hertz_contact_time(m, r, p.effective_youngs_modulus, SPEED);
    let rel = |w: &World| w.particles.velocity[0].z;
    let touching = |w: &World| w.particles.position[0].z < w.particles.radius[0];
    let (restitution, duration) = run_impact(&mut w, tc / STEPS_PER_CONTACT, rel, touching);
    let reference = single_contact_reference(p.effective_youngs_modulus, p.damping_prefactor, r, m, SPEED, 1e5);
    Impact { restitution, duration, reference }
}

#[test]
fn sphere_sphere_rebound_matches_single_contact_equation() {
    for e in [0.17, 0.5, 0.9] {
        for pair in PAIRS {
            let imp = sphere_sphere(e, pair);
            let err = (imp.restitution - imp.reference.0).abs() / imp.reference.0;
            eprintln!(
                "sphere-sphere e_in {e:.2} {pair:?}: e_dem {:.5}, e_ode {:.5} (dev {:.2e}); Hertz-dashpot e vs input: {:+.2} %",
                imp.restitution,
                imp.reference.0,
                err,
                100.0 * (imp.reference.0 - e) / e
            );
            assert!(err < 5e-3, "rebound {} vs reference {}", imp.restitution, imp.reference.0);
        }
    }
}

#[test]
fn sphere_wall_rebound_matches_single_contact_equation() {
    for e in [0.17, 0.5, 0.9] {
        for (r, rho) in [(2e-3, 1536.0), (0.345e-3, 1536.1), (0.1266e-3, 1693.6)] {
            let imp = sphere_wall(e, r, rho);
            let err = (imp.restitution - imp.reference.0).abs() / imp.reference.0;
            eprintln!(
                "sphere-wall e_in {e:.2} R {r:.2e}: e_dem {:.5}, e_ode {:.5} (dev {:.2e}); Hertz-dashpot e vs input: {:+.2} %",
                imp.restitution,
                imp.reference.0,
                err,
                100.0 * (imp.reference.0 - e) / e
            );
            assert!(err < 5e-3, "rebound {} vs reference {}", imp.restitution, imp.reference.0);
        }
    }
}

/// How far the Hertz dashpot's restitution is from the input `e`. The single-contact equation
/// gives `e` to better than 1e-6 relative at every `e` tried (docs/physics.md §2.2), and the
/// result does not depend on the impact speed; what remains in a DEM run is the time-step
/// error pinned by the next test.
#[test]
fn hertz_dashpot_restitution_deviation_from_input_is_stated() {
    for e in [0.17, 0.3, 0.5, 0.7, 0.9, 0.99] {
        let imp = sphere_sphere(e, PAIRS[0]);
        let dev = (imp.reference.0 - e) / e;
        eprintln!("input e {e}: single-contact equation gives {:.8} (relative deviation {dev:+.2e})", imp.reference.0);
        assert!(dev.abs() < 1e-6, "e {e}: deviation {dev}");
        // The ODE result does not depend on impact speed (the Hertz dashpot is speed-invariant).
        let p = table(frictionless(e));
        let pp = p.get(MaterialId(0), MaterialId(0));
        let slow =
            single_contact_reference(pp.effective_youngs_modulus, pp.damping_prefactor, 1e-3, 2.57e-5, 0.05, 1e5);
        let fast = single_contact_reference(pp.effective_youngs_modulus, pp.damping_prefactor, 1e-3, 2.57e-5, 2.0, 1e5);
        assert!((slow.0 - fast.0).abs() < 1e-6, "{} vs {}", slow.0, fast.0);
    }
}

#[test]
fn elastic_contact_duration_matches_hertz_theory() {
    for pair in PAIRS {
        let imp = sphere_sphere(1.0, pair);
        let (ra, rhoa, rb, rhob) = pair;
        let vol = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let (ma, mb) = (rhoa * vol(ra), rhob * vol(rb));
        let t = table(frictionless(1.0));
        let estar = t.get(MaterialId(0), MaterialId(0)).effective_youngs_modulus;
        let tc = hertz_contact_time(ma * mb / (ma + mb), ra * rb / (ra + rb), estar, SPEED);
        let err = (imp.duration - tc).abs() / tc;
        eprintln!(
            "contact time {:.4e} s vs Hertz {:.4e} s ({:.2} %), ODE {:.4e} s",
            imp.duration,
            tc,
            100.0 * err,
            imp.reference.1
        );
        assert!(err < 0.02);
        assert!((imp.restitution - 1.0).abs() < 1e-3, "elastic rebound {}", imp.restitution);
    }
    let imp = sphere_wall(1.0, 2e-3, 1536.0);
    let m = 1536.0 * 4.0 / 3.0 * std::f64::consts::PI * 8e-9;
    let estar = table(frictionless(1.0)).get(MaterialId(0), MaterialId(1)).effective_youngs_modulus;
    let tc = hertz_contact_time(m, 2e-3, estar, SPEED);
    assert!((imp.duration - tc).abs() / tc < 0.02, "{} vs {}", imp.duration, tc);
}

/// The half-step-velocity dashpot makes the rebound error first order: the log-log slope of the
/// error against `Δt` is about 1 (the exact crossing of δ = 0 inside a step adds scatter).
#[test]
fn restitution_error_is_first_order_in_the_time_step() {
    let steps = [25.0, 50.0, 100.0, 200.0, 400.0];
    let pts: Vec<(f64, f64)> = steps
        .iter()
        .map(|&spc| {
            let imp = sphere_sphere_at(0.17, PAIRS[0], spc);
            let err = (imp.restitution - imp.reference.0) / imp.reference.0;
            assert!(err < 0.0, "the discrete dashpot dissipates slightly too much: {err}");
            ((1.0 / spc).ln(), err.abs().ln())
        })
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let slope =
        pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    eprintln!(
        "rebound error vs steps per contact {steps:?}: {:?}; slope {slope:.2}",
        pts.iter().map(|p| p.1.exp()).collect::<Vec<_>>()
    );
    assert!((0.8..1.5).contains(&slope), "convergence order {slope}");
}
