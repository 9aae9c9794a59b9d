//! Energy conservation with dissipation off: 1,000 elastic, frictionless spheres in a closed box,
//! no gravity, 10^5 steps; kinetic plus Hertz elastic energy drifts by less than 1e-4.

use glam::DVec3;
use granmix_contact::{ContactLaw, MaterialId};
use granmix_sim::{Pipeline, PlaneWall, StepParams};
use granmix_tests::*;

#[test]
fn elastic_gas_conserves_energy() {
    let r = 1e-3;
    let side = 10;
    let a = 3.0e-3;
    let l = side as f64 * a;
    let mut s = 99u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut spheres = Vec::new();
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                let x = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * a
                    + DVec3::new(rnd(), rnd(), rnd()) * 0.5e-3;
                let v = DVec3::new(rnd(), rnd(), rnd()) * 2.0;
                spheres.push(sphere(x, v, r, MATERIAL.density));
            }
        }
    }
    let planes = PlaneWall::box_walls(DVec3::ZERO, DVec3::splat(l), true, MaterialId(1));
    let mut w = world(&spheres, planes, table(frictionless(1.0)), ContactLaw::hertz_only());
    let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.05);
    let mut pipe = Pipeline::new();
    let e0 = w.kinetic_energy() + w.elastic_energy();
    let mut worst = 0.0f64;
    for _ in 0..100 {
        pipe.run(&mut w, &params, 1000).unwrap();
        let e = w.kinetic_energy() + w.elastic_energy();
        worst = worst.max(((e - e0) / e0).abs());
    }
    eprintln!(
        "energy drift over 1e5 steps (Δt = {:.3e} s, {} rebuilds): max |ΔE/E| = {worst:.3e}",
        params.dt, pipe.timers.rebuilds
    );
    assert!(worst < 1e-4);
    assert!(w.rotational_energy() == 0.0, "no friction, no spin");
}
