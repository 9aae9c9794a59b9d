//! All indices of one frame of 10^6 particles on one core: binning, the paper's mixing degree
//! with its random-mixture normalisation, Lacey (number and mass basis), RSD, porosity.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use granmix_mixing::degree::mixing_degree;
use granmix_mixing::grid::{AnalysisGrid, CellCounts, PAPER_CELL};
use granmix_mixing::lacey::{lacey, Basis};
use granmix_mixing::porosity::bed_porosity;
use granmix_mixing::{Bed, SpeciesMass};

/// A conical bed like the mixer's: 10^6 particles in r < 0.1 m, 0 < z < 0.12 m, 10 % tracer.
fn bed(n: usize) -> (Vec<DVec3>, Vec<f64>, Vec<f64>, Vec<bool>) {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut x = Vec::with_capacity(n);
    let mut tracer = Vec::with_capacity(n);
    while x.len() < n {
        let p = DVec3::new(0.2 * u() - 0.1, 0.2 * u() - 0.1, 0.12 * u());
        if p.x * p.x + p.y * p.y < 0.01 {
            x.push(p);
            tracer.push(u() < 0.1);
        }
    }
    let vol: Vec<f64> = tracer.iter().map(|&t| if t { 4.2e-9 } else { 1.1e-8 }).collect();
    let mass: Vec<f64> = vol.iter().map(|v| v * 1540.0).collect();
    (x, vol, mass, tracer)
}

fn indices(c: &mut Criterion) {
    let n = 1_000_000;
    let (x, vol, mass, tracer) = bed(n);
    let b = Bed { position: &x, mass: &mass, tracer: &tracer };
    let grid = AnalysisGrid::around(&x, PAPER_CELL);
    let masses = (SpeciesMass::uniform(4.2e-9 * 1540.0), SpeciesMass::uniform(1.1e-8 * 1540.0));
    let mut counts = CellCounts::default();
    c.bench_function("all indices, 1e6 particles", |bench| {
        bench.iter(|| {
            counts.rebin(&grid, &b);
            let m = mixing_degree(&counts, 10);
            let ln = lacey(&counts, 10, Basis::Number, masses);
            let lm = lacey(&counts, 10, Basis::Mass, masses);
            let p = bed_porosity(&x, &vol, &mass, 0.006);
            (m, ln, lm, p)
        })
    });
}

#[allow(missing_docs)]
mod harness {
    use super::*;
    criterion_group! {
        name = benches;
        config = Criterion::default().sample_size(20);
        targets = indices
    }
}
use harness::benches;
criterion_main!(benches);
