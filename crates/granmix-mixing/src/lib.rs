//! Mixing-index analysis: how well two powders are mixed, from particle positions, species and
//! masses alone. Nothing here knows the engine, so saved frames and other codes' output (e.g. a
//! LIGGGHTS dump) are analysed the same way.
//!
//! * [`grid`]: a regular grid of analysis cells (default 10 × 10 × 8 mm as in the paper) and the
//!   per-cell counts and masses of the two species, binned in one pass;
//! * [`degree`]: the paper's cell mixing degree (eq. 3), averaged over cells, and its value
//!   divided by the expectation for a random mixture with the same cell populations;
//! * [`lacey`]: the Lacey index with population-weighted variance and the random-mixture
//!   variance of the actual cell populations, and the RSD of cell concentrations;
//! * [`convergence`]: the paper's cell-size study (shrink the cells until the value stops
//!   changing);
//! * [`sampling`]: virtual UV/Vis sampling of a discharge: ten samples of a given mass, their
//!   RSD, the random-mixture floors for coarse-grained and real particles, the excess variance;
//! * [`porosity`]: bed porosity (paper eq. 4) from the solid volume in the bed's interior;
//! * [`stats`]: binomial and χ² helpers.
//!
//! Species: one species is the *tracer* (the API); every other particle counts as the second
//! component (the excipient). Concentrations are tracer fractions.
//!
//! ```
//! use glam::DVec3;
//! use granmix_mixing::{grid::{AnalysisGrid, CellCounts}, degree::mixing_degree, Bed};
//! // Two particles of each species in one 10 mm cell: locally the global ratio, m = 1.
//! let x = [DVec3::splat(0.001), DVec3::splat(0.002), DVec3::splat(0.003), DVec3::splat(0.004)];
//! let bed = Bed { position: &x, mass: &[1.0; 4], tracer: &[true, false, true, false] };
//! let grid = AnalysisGrid::around(&x, DVec3::splat(0.010));
//! let counts = CellCounts::bin(&grid, &bed);
//! let m = mixing_degree(&counts, 1).expect("both species present");
//! assert_eq!(m.mean, 1.0);
//! ```

pub mod convergence;
pub mod degree;
pub mod grid;
pub mod lacey;
pub mod porosity;
pub mod sampling;
pub mod stats;

use glam::DVec3;

/// The particles to analyse, one entry per particle in each slice.
#[derive(Debug, Clone, Copy)]
pub struct Bed<'a> {
    /// Centres [m].
    pub position: &'a [DVec3],
    /// Masses [kg] (for mass-basis concentrations).
    pub mass: &'a [f64],
    /// `true` for the tracer (API) particles.
    pub tracer: &'a [bool],
}

impl Bed<'_> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// `true` if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Mean mass [kg] and coefficient of variation of the particle mass of one species, the inputs of
/// the mass-basis random-mixture variance (Stange; Poole, Taylor & Wall).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SpeciesMass {
    /// Mean particle mass [kg].
    pub mean: f64,
    /// Coefficient of variation of the particle mass [-] (0 for one size).
    pub cv: f64,
}

impl SpeciesMass {
    /// One particle size: mass `m` [kg], no spread.
    pub fn uniform(m: f64) -> Self {
        Self { mean: m, cv: 0.0 }
    }

    /// From a list of masses [kg].
    pub fn of(masses: impl Iterator<Item = f64>) -> Self {
        let (mut n, mut s, mut s2) = (0.0, 0.0, 0.0);
        for m in masses {
            n += 1.0;
            s += m;
            s2 += m * m;
        }
        if n == 0.0 {
            return Self::default();
        }
        let mean = s / n;
        let var = (s2 / n - mean * mean).max(0.0);
        Self { mean, cv: if mean > 0.0 { var.sqrt() / mean } else { 0.0 } }
    }
}

/// Random-mixture variance of the tracer mass fraction of a sample of mass `sample_mass` [kg]
/// (Stange 1954; Poole, Taylor & Wall 1964): `σ² = p q / M · [p m̄_q (1 + c_q²) + q m̄_p (1 + c_p²)]`,
/// `p` the tracer mass fraction, `q = 1 − p`. For equal single-size particles it is the binomial
/// `p q / n`.
pub fn random_mixture_variance(p: f64, sample_mass: f64, tracer: SpeciesMass, other: SpeciesMass) -> f64 {
    let q = 1.0 - p;
    p * q / sample_mass
        * (p * other.mean * (1.0 + other.cv * other.cv) + q * tracer.mean * (1.0 + tracer.cv * tracer.cv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stange_variance_by_hand() {
        // p = 0.2 tracer of mean particle mass 2 mg (CoV 0.5), excipient 5 mg (CoV 0.2), 1 g sample:
        // σ² = 0.2·0.8/1e-3 · [0.2·5e-6·(1 + 0.04) + 0.8·2e-6·(1 + 0.25)] = 160 · 3.04e-6 = 4.864e-4.
        let v = random_mixture_variance(
            0.2,
            1e-3,
            SpeciesMass { mean: 2e-6, cv: 0.5 },
            SpeciesMass { mean: 5e-6, cv: 0.2 },
        );
        assert!((v / 4.864e-4 - 1.0).abs() < 1e-12, "{v}");
        // Equal single-size particles: the binomial p q / n.
        let u = random_mixture_variance(0.1, 100.0 * 3e-6, SpeciesMass::uniform(3e-6), SpeciesMass::uniform(3e-6));
        assert!((u / (0.09 / 100.0) - 1.0).abs() < 1e-12);
        let m = SpeciesMass::of([1.0, 2.0, 3.0].into_iter());
        assert!((m.mean - 2.0).abs() < 1e-15 && (m.cv - (2.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-15);
    }
}
