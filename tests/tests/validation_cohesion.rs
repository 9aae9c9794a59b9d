//! SJKR cohesion: the force equals `k_c A` for the geometric contact area; a cohesive pair at rest
//! stays together at the equilibrium overlap; a sphere hanging under a ceiling holds a load just
//! below the analytic pull-off force and drops under one just above it.

use glam::DVec3;
use granmix_contact::{
    cohesion::{contact_area_sphere_sphere, CohesionModel},
    contact_sphere_sphere, ContactHistory, ContactLaw, Interaction, MaterialId, SphereState,
};
use granmix_sim::{Pipeline, PlaneWall, StepParams};
use granmix_tests::*;

const KC: f64 = 2.0e5;

fn cohesive(restitution: f64) -> Interaction {
    Interaction { restitution, friction: 0.0, rolling_friction: 0.0, cohesion_energy_density: KC }
}

fn cohesive_law() -> ContactLaw {
    ContactLaw { cohesion: CohesionModel::Sjkr, ..ContactLaw::hertz_only() }
}

#[test]
fn cohesive_force_is_energy_density_times_geometric_area() {
    let t = table(cohesive(1.0));
    let p = t.get(MaterialId(0), MaterialId(0));
    for (ri, rj, overlap) in [(1e-3, 1e-3, 1e-6), (1e-3, 0.4e-3, 2e-5), (0.345e-3, 0.1266e-3, 3e-6)] {
        let r = ri + rj - overlap;
        // Radius of the intersection circle from plane geometry.
        let x = (r * r + ri * ri - rj * rj) / (2.0 * r);
        let area = std::f64::consts::PI * (ri * ri - x * x);
        let a =
            SphereState { position: DVec3::ZERO, velocity: DVec3::ZERO, omega: DVec3::ZERO, radius: ri, mass: 1e-6 };
        let b = SphereState { position: DVec3::X * r, radius: rj, ..a };
        let out = contact_sphere_sphere(&cohesive_law(), p, &a, &b, &mut ContactHistory::default(), 1e-7).unwrap();
        assert!((out.cohesion_force + KC * area).abs() <= 1e-9 * KC * area, "{} vs {}", out.cohesion_force, -KC * area);
        // Along the normal n = -x (from j to i): the net normal force on i is (F_n + F_coh) n.
        let f_expected = -(out.normal_force + out.cohesion_force);
        assert!((out.force_on_i.x - f_expected).abs() <= 1e-12 * f_expected.abs());
    }
}

/// Overlap where Hertz repulsion balances SJKR attraction for two equal spheres (bisection on the
/// exact lens area).
fn equilibrium_overlap(r: f64, e_star: f64) -> f64 {
    let net = |d: f64| {
        let dist = 2.0 * r - d;
        4.0 / 3.0 * e_star * (r / 2.0).sqrt() * d.powf(1.5) - KC * contact_area_sphere_sphere(dist, 1.0 / dist, r, r)
    };
    let (mut lo, mut hi) = (1e-12, 0.5 * r);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if net(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn cohesive_pair_at_rest_stays_together() {
    let r = 1e-3;
    let t = table(cohesive(0.3));
    let e_star = t.get(MaterialId(0), MaterialId(0)).effective_youngs_modulus;
    let a = sphere(DVec3::ZERO, DVec3::ZERO, r, MATERIAL.density);
    let b = sphere(DVec3::X * (2.0 * r - 1e-9), DVec3::ZERO, r, MATERIAL.density);
    let mut w = world(&[a, b], vec![], t, cohesive_law());
    let params = StepParams::new(1e-6, 1e-4);
    let mut pipe = Pipeline::new();
    let mut min_overlap = f64::INFINITY;
    for _ in 0..200 {
        pipe.run(&mut w, &params, 100).unwrap();
        let d = 2.0 * r - (w.particles.position[0] - w.particles.position[1]).length();
        min_overlap = min_overlap.min(d);
    }
    let d = 2.0 * r - (w.particles.position[0] - w.particles.position[1]).length();
    let d_eq = equilibrium_overlap(r, e_star);
    // Small-overlap estimate of docs/physics.md §2.5: δ/R* = (3π k_c / (2 E*))².
    let d_small = (r / 2.0) * (3.0 * std::f64::consts::PI * KC / (2.0 * e_star)).powi(2);
    eprintln!("overlap {d:.5e} m, exact equilibrium {d_eq:.5e} m, small-overlap formula {d_small:.5e} m");
    assert!(min_overlap > 0.0, "the pair separated");
    assert!((d - d_eq).abs() / d_eq < 0.01);
    assert!((d_eq - d_small).abs() / d_small < 0.05);
    assert!(w.particles.velocity[0].length() < 1e-6);
}

/// Largest net attraction of a sphere on a wall, `max_δ [k_c π (2Rδ - δ²) - 4/3 E* sqrt(R) δ^{3/2}]`,
/// and the stable overlap under a load `w` below it.
fn wall_pull_off(r: f64, e_star: f64) -> (f64, impl Fn(f64) -> f64) {
    let net =
        move |d: f64| KC * std::f64::consts::PI * (2.0 * r * d - d * d) - 4.0 / 3.0 * e_star * r.sqrt() * d.powf(1.5);
    // Golden-section search for the maximum.
    let (mut a, mut b) = (0.0, 0.1 * r);
    let gr = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..300 {
        let c = b - gr * (b - a);
        let d = a + gr * (b - a);
        if net(c) > net(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let d_star = 0.5 * (a + b);
    let f_max = net(d_star);
    let stable = move |load: f64| {
        // Root of net(δ) = load above δ*, where net decreases.
        let (mut lo, mut hi) = (d_star, 0.5 * r);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if net(mid) > load {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    (f_max, stable)
}

fn hanging_sphere_holds(load_factor: f64) -> bool {
    let r = 1e-3;
    let t = table(cohesive(0.3));
    let e_star = t.get(MaterialId(0), MaterialId(1)).effective_youngs_modulus;
    let (f_pull, stable) = wall_pull_off(r, e_star);
    let m = MATERIAL.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let g = load_factor * f_pull / m;
    // Start at the stable overlap of the 0.9 load, so both runs start alike.
    let d0 = stable(0.9 * f_pull);
    let s = sphere(DVec3::Z * -(r - d0), DVec3::ZERO, r, MATERIAL.density);
    let ceiling = PlaneWall::new(DVec3::ZERO, -DVec3::Z, MaterialId(1));
    let mut w = world(&[s], vec![ceiling], t, cohesive_law());
    w.gravity = -DVec3::Z * g;
    let params = StepParams { force_time_step: true, ..StepParams::new(5e-7, 1e-4) };
    let mut pipe = Pipeline::new();
    pipe.run(&mut w, &params, 40_000).unwrap();
    w.particles.position[0].z > -r
}

#[test]
fn hanging_sphere_holds_below_pull_off_and_drops_above() {
    assert!(hanging_sphere_holds(0.9), "0.9 × pull-off load must hold");
    assert!(!hanging_sphere_holds(1.1), "1.1 × pull-off load must drop");
}
