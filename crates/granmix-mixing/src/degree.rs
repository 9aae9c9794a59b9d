//! The paper's mixing degree (its eq. 3) and its random-mixture normalisation.
//!
//! Per cell, `m = 1 − |C n₂ − n₁| / (C n₂ + n₁)` with `C = N₁/N₂` the global ratio, so that `m = 1`
//! where the local ratio equals the global one and `m = 0` in a cell holding one species only.
//! The index is symmetric in the two species. The chamber value is the mean over the cells that
//! hold at least `min_population` particles (the paper says "averaged over the cells"; granmix
//! reports the plain mean over those cells as the paper's value and also the population-weighted
//! mean).
//!
//! The index is biased: even a perfectly random mixture scores below 1, about `1 − √(2/(π n))` at
//! a 1:1 ratio with `n` particles per cell and far lower at a 1 % tracer ratio, so the value
//! depends on the cell size and on the coarse-graining factor. [`MixingDegree::normalised`]
//! divides the value by its exact expectation for a random mixture with the same cell
//! populations (binomial cell compositions), which makes runs comparable across cell sizes and
//! coarse-graining levels. This normalisation goes beyond the paper.

use crate::grid::CellCounts;
use crate::stats::binomial_pmf;
use serde::{Deserialize, Serialize};

/// The mixing degree of a bed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MixingDegree {
    /// Mean of the cell values over the cells used: the paper's chamber value [-].
    pub mean: f64,
    /// Population-weighted mean of the cell values [-].
    pub weighted: f64,
    /// Expectation of `mean` for a random mixture with the same cell populations [-].
    pub random: f64,
    /// Expectation of `weighted` for a random mixture [-].
    pub random_weighted: f64,
    /// `mean / random`: 1 for a random mixture whatever the cell size [-].
    pub normalised: f64,
    /// `weighted / random_weighted` [-].
    pub weighted_normalised: f64,
    /// Global tracer number fraction `P = N₁ / N` [-].
    pub tracer_fraction: f64,
    /// Cells used (population at least the minimum).
    pub cells: usize,
    /// Particles in the cells used.
    pub particles: u64,
    /// Smallest population a cell needed to be used.
    pub min_population: u32,
}

/// Value of one cell with `k` tracer particles out of `n`, for a global tracer fraction `p`.
#[inline]
pub fn cell_value(k: u32, n: u32, p: f64) -> f64 {
    // 1 − |a − b| / (a + b) = 2 min(a, b) / (a + b) with a = C n₂ ∝ P (1 − φ), b = n₁ ∝ (1 − P) φ;
    // this form is exactly 0 in a one-species cell.
    let phi = k as f64 / n as f64;
    let (a, b) = (p * (1.0 - phi), (1.0 - p) * phi);
    if a + b <= 0.0 {
        // Only when p and φ are both 0 or both 1: the cell matches the (one-species) bed.
        return 1.0;
    }
    2.0 * a.min(b) / (a + b)
}

/// Expected cell value of a random mixture, `E[m | n]` for `n = 0, 1, …`, computed exactly from
/// the binomial distribution and kept for reuse.
#[derive(Debug, Clone, Default)]
pub struct RandomExpectation {
    p: f64,
    values: Vec<f64>,
    pmf: Vec<f64>,
}

impl RandomExpectation {
    /// Expectation table for global tracer fraction `p`.
    pub fn new(p: f64) -> Self {
        Self { p, values: Vec::new(), pmf: Vec::new() }
    }

    /// `E[m | n]` for a cell of `n ≥ 1` particles.
    pub fn get(&mut self, n: u32) -> f64 {
        let n_us = n as usize;
        if n_us >= self.values.len() {
            self.values.resize(n_us + 1, f64::NAN);
        }
        if self.values[n_us].is_nan() {
            binomial_pmf(n, self.p, &mut self.pmf);
            let p = self.p;
            self.values[n_us] = self.pmf.iter().enumerate().map(|(k, w)| w * cell_value(k as u32, n, p)).sum();
        }
        self.values[n_us]
    }
}

/// The mixing degree over the cells holding at least `min_population` particles (at least 1);
/// `None` when the bed lacks one of the species, no cell qualifies, or the cells are so small
/// that even a random mixture scores 0 (single particles).
pub fn mixing_degree(counts: &CellCounts, min_population: u32) -> Option<MixingDegree> {
    let (nt, no) = counts.totals();
    if nt == 0 || no == 0 {
        return None;
    }
    let p = nt as f64 / (nt + no) as f64;
    let min_population = min_population.max(1);
    let mut expect = RandomExpectation::new(p);
    let (mut sum, mut wsum, mut esum, mut ewsum) = (0.0, 0.0, 0.0, 0.0);
    let (mut cells, mut particles) = (0usize, 0u64);
    for c in 0..counts.len() {
        let n = counts.population(c);
        if n < min_population {
            continue;
        }
        let m = cell_value(counts.tracer[c], n, p);
        let e = expect.get(n);
        sum += m;
        wsum += n as f64 * m;
        esum += e;
        ewsum += n as f64 * e;
        cells += 1;
        particles += n as u64;
    }
    // Without a used cell, or with cells so small that a random mixture scores 0 on average
    // (single particles), the index says nothing.
    if cells == 0 || esum <= 0.0 {
        return None;
    }
    let (mean, random) = (sum / cells as f64, esum / cells as f64);
    let (weighted, random_weighted) = (wsum / particles as f64, ewsum / particles as f64);
    Some(MixingDegree {
        mean,
        weighted,
        random,
        random_weighted,
        normalised: mean / random,
        weighted_normalised: weighted / random_weighted,
        tracer_fraction: p,
        cells,
        particles,
        min_population,
    })
}

/// Cell values (NaN in cells below `min_population`), e.g. for maps; `None` as for
/// [`mixing_degree`].
pub fn mixing_degree_map(counts: &CellCounts, min_population: u32) -> Option<Vec<f64>> {
    let (nt, no) = counts.totals();
    if nt == 0 || no == 0 {
        return None;
    }
    let p = nt as f64 / (nt + no) as f64;
    Some(
        (0..counts.len())
            .map(|c| {
                let n = counts.population(c);
                if n >= min_population.max(1) {
                    cell_value(counts.tracer[c], n, p)
                } else {
                    f64::NAN
                }
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_value_is_the_papers_formula() {
        // Direct form with C = N1/N2: P = 0.25 means C = 1/3.
        let (p, c) = (0.25, 1.0 / 3.0);
        for n in [1u32, 4, 7, 40] {
            for k in 0..=n {
                let (n1, n2) = (k as f64, (n - k) as f64);
                let paper = 1.0 - (c * n2 - n1).abs() / (c * n2 + n1);
                assert!((cell_value(k, n, p) - paper).abs() < 1e-12, "{k}/{n}");
            }
        }
        assert_eq!(cell_value(0, 10, 0.1), 0.0);
        assert_eq!(cell_value(10, 10, 0.1), 0.0);
        assert_eq!(cell_value(1, 10, 0.1), 1.0);
    }

    #[test]
    fn sparse_and_empty_cells_are_left_out_and_weighting_is_by_population() {
        use crate::grid::AnalysisGrid;
        use glam::DVec3;
        // Three 10 mm cells along x: 30 particles at the global ratio (m = 1), 10 particles of
        // excipient only (m = 0), 2 tracer particles (too few to count); the fourth is empty.
        let mut x = Vec::new();
        let mut tracer = Vec::new();
        let mut put = |cell: f64, n: usize, t: usize| {
            for k in 0..n {
                x.push(DVec3::new(0.01 * cell + 0.005, 0.005, 0.004 + 1e-5 * k as f64));
                tracer.push(k < t);
            }
        };
        put(0.0, 30, 9);
        put(1.0, 10, 0);
        put(2.0, 2, 2);
        let mass = vec![1.0; x.len()];
        let grid = AnalysisGrid::covering(DVec3::ZERO, DVec3::new(0.0399, 0.0099, 0.0079), crate::grid::PAPER_CELL);
        assert_eq!(grid.len(), 4);
        let counts = CellCounts::bin(&grid, &crate::Bed { position: &x, mass: &mass, tracer: &tracer });
        // Global P = 11/42 from every particle binned; the first cell holds 9/30 = 0.3, not P.
        let p = 11.0 / 42.0;
        let m0 = cell_value(9, 30, p);
        let d = mixing_degree(&counts, 10).unwrap();
        assert_eq!((d.cells, d.particles), (2, 40));
        assert!((d.mean - 0.5 * m0).abs() < 1e-15);
        assert!((d.weighted - 30.0 * m0 / 40.0).abs() < 1e-15);
        // With every non-empty cell counted, the 2-particle cell (pure tracer) adds a 0.
        let all = mixing_degree(&counts, 1).unwrap();
        assert_eq!(all.cells, 3);
        assert!((all.mean - m0 / 3.0).abs() < 1e-15);
        let map = mixing_degree_map(&counts, 10).unwrap();
        assert!(map[2].is_nan() && map[3].is_nan() && map[1] == 0.0);
    }

    #[test]
    fn random_expectation_at_half_follows_the_asymptote() {
        let mut e = RandomExpectation::new(0.5);
        for n in [200u32, 1000, 5000] {
            let asymptote = 1.0 - (2.0 / (std::f64::consts::PI * n as f64)).sqrt();
            assert!((e.get(n) - asymptote).abs() < 2.0 / n as f64, "{n}: {} vs {asymptote}", e.get(n));
        }
        // Table C.4 of the physics reference (Monte Carlo, two digits).
        for (p, n, table) in [(0.5, 10, 0.75), (0.1, 50, 0.81), (0.03, 100, 0.75), (0.2, 5, 0.54)] {
            let v = RandomExpectation::new(p).get(n);
            assert!((v - table).abs() < 0.011, "P {p} n {n}: {v} vs {table}");
        }
    }
}
