//! The Lacey index (Lacey 1954) with the variances defined for the actual cell populations
//! (Chandratilleke et al. 2010, 2014), and the RSD of the cell concentrations.
//!
//! `M = (σ₀² − S²) / (σ₀² − σ_r²)`, with `S²` the population-weighted variance of the cell
//! tracer fractions about the global fraction `P`, `σ₀² = P(1 − P)` (fully segregated) and
//! `σ_r²` the variance a random mixture would show with the same cell populations:
//! number basis `σ_r² = P(1 − P) N_c / N` (weights `n_i/N`, `N_c` cells used); mass basis
//! `σ_r² = Σ w_i σ²_{R,i}` with the Stange variance of each cell's mass (weights `M_i/M`).
//! `M` runs from 0 (segregated) to 1 (random); values above 1 are sampling noise.

use crate::grid::CellCounts;
use crate::{random_mixture_variance, SpeciesMass};
use serde::{Deserialize, Serialize};

/// What the concentrations count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Basis {
    /// Particle numbers.
    Number,
    /// Particle masses (the UV/Vis assay measures mass).
    Mass,
}

/// The Lacey index and the cell-concentration statistics behind it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lacey {
    /// `M` [-]: 0 segregated, 1 random.
    pub index: f64,
    /// Observed weighted variance of the cell tracer fractions `S²` [-].
    pub variance: f64,
    /// Fully segregated variance `σ₀²` [-].
    pub segregated: f64,
    /// Random-mixture variance for the cell populations `σ_r²` [-].
    pub random: f64,
    /// Global tracer fraction `P` over the cells used [-].
    pub tracer_fraction: f64,
    /// RSD of the cell concentrations, `S / P` [-].
    pub rsd: f64,
    /// RSD a random mixture would show, `σ_r / P` [-].
    pub random_rsd: f64,
    /// Cells used.
    pub cells: usize,
    /// Basis of the concentrations.
    pub basis: Basis,
}

/// The Lacey index over the cells with at least `min_population` particles; on the mass basis
/// `masses` gives each species' particle-mass statistics (tracer, other). `None` without both
/// species, without a usable cell, or when the cells are so small that a random mixture's
/// variance reaches the segregated one.
pub fn lacey(
    counts: &CellCounts,
    min_population: u32,
    basis: Basis,
    masses: (SpeciesMass, SpeciesMass),
) -> Option<Lacey> {
    let min_population = min_population.max(1);
    // First pass: the global fraction over the cells used.
    let (mut tracer, mut total, mut cells) = (0.0, 0.0, 0usize);
    for c in 0..counts.len() {
        if counts.population(c) < min_population {
            continue;
        }
        let (t, o) = amounts(counts, c, basis);
        tracer += t;
        total += t + o;
        cells += 1;
    }
    if cells == 0 || tracer <= 0.0 || tracer >= total {
        return None;
    }
    let p = tracer / total;
    let (mut s2, mut r2) = (0.0, 0.0);
    for c in 0..counts.len() {
        let n = counts.population(c);
        if n < min_population {
            continue;
        }
        let (t, o) = amounts(counts, c, basis);
        let w = (t + o) / total;
        s2 += w * (t / (t + o) - p).powi(2);
        if basis == Basis::Mass {
            r2 += w * random_mixture_variance(p, t + o, masses.0, masses.1);
        }
    }
    let s0 = p * (1.0 - p);
    let random = match basis {
        Basis::Number => s0 * cells as f64 / total,
        Basis::Mass => r2,
    };
    if s0 - random <= 1e-12 * s0 || random.is_nan() {
        // Cells too small to tell a random mixture from a segregated one.
        return None;
    }
    Some(Lacey {
        index: (s0 - s2) / (s0 - random),
        variance: s2,
        segregated: s0,
        random,
        tracer_fraction: p,
        rsd: s2.sqrt() / p,
        random_rsd: random.sqrt() / p,
        cells,
        basis,
    })
}

#[inline]
fn amounts(counts: &CellCounts, c: usize, basis: Basis) -> (f64, f64) {
    match basis {
        Basis::Number => (counts.tracer[c] as f64, counts.other[c] as f64),
        Basis::Mass => (counts.tracer_mass[c], counts.other_mass[c]),
    }
}
