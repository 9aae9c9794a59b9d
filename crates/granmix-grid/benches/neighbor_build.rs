//! Criterion benchmark of binning plus Verlet-list construction on the settle-case lattice.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use granmix_grid::{CellGrid, NeighborList};

fn lattice(n: usize) -> Vec<DVec3> {
    let a = 4.4e-3;
    let mut pts = Vec::new();
    for k in 0..32 {
        let off = if k % 2 == 0 { 0.5 } else { 1.0 };
        for j in 0..n {
            for i in 0..n {
                pts.push(DVec3::new((i as f64 + off) * a, (j as f64 + off) * a, 2.05e-3 + 2.75e-3 * k as f64));
            }
        }
    }
    pts
}

fn bench(c: &mut Criterion) {
    let pts = lattice(25);
    let radii = vec![2e-3; pts.len()];
    let mut grid = CellGrid::new();
    let mut list = NeighborList::new();
    c.bench_function("bin + verlet build, 20000 spheres", |b| {
        b.iter(|| {
            grid.bin(&pts, 5e-3);
            list.build(&grid, &pts, &radii, 1e-3);
        })
    });
}

#[allow(missing_docs)]
mod harness {
    use super::*;
    criterion_group!(benches, bench);
}
use harness::benches;
criterion_main!(benches);
