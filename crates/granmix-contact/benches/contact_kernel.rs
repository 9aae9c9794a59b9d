//! Criterion micro-benchmark of the paper's full contact law on one sphere pair.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use glam::DVec3;
use granmix_contact::*;

fn bench(c: &mut Criterion) {
    let mat = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 };
    let table = PairTableBuilder::new(vec![mat])
        .all_pairs(Interaction {
            restitution: 0.17,
            friction: 0.6,
            rolling_friction: 0.2,
            cohesion_energy_density: 4000.0,
        })
        .build()
        .unwrap();
    let p = *table.get(MaterialId(0), MaterialId(0));
    let law = ContactLaw::paper();
    let a = SphereState {
        position: DVec3::ZERO,
        velocity: DVec3::new(0.01, 0.002, -0.003),
        omega: DVec3::new(1.0, 2.0, -3.0),
        radius: 2e-3,
        mass: 5.147e-5,
    };
    let b = SphereState { position: DVec3::new(3.99e-3, 1e-4, 2e-4), velocity: DVec3::ZERO, omega: DVec3::ZERO, ..a };
    c.bench_function("contact_sphere_sphere (hertz+history+sjkr+epsd2)", |bench| {
        let mut h = ContactHistory::ZERO;
        bench.iter(|| contact_sphere_sphere(&law, black_box(&p), black_box(&a), black_box(&b), &mut h, 1e-5))
    });
    let wall = WallPoint { normal: DVec3::Z, distance: 1.99e-3, velocity: DVec3::ZERO, omega: DVec3::ZERO };
    c.bench_function("contact_sphere_wall (hertz+history+sjkr+epsd2)", |bench| {
        let mut h = ContactHistory::ZERO;
        bench.iter(|| contact_sphere_wall(&law, black_box(&p), black_box(&a), black_box(&wall), &mut h, 1e-5))
    });
}

#[allow(missing_docs)]
mod harness {
    use super::*;
    criterion_group!(benches, bench);
}
use harness::benches;
criterion_main!(benches);
