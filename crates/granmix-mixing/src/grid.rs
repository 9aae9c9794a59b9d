//! The analysis grid and the per-cell populations of the two species.
//!
//! Cells sit on a lattice anchored at the origin of the coordinates (cell `k` along x spans
//! `[k h, (k + 1) h)`), so the same cell means the same place in every frame of a run however the
//! bed moves.

use crate::Bed;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The paper's cells: 10 mm in both horizontal directions, 8 mm in height (z up) [m].
pub const PAPER_CELL: DVec3 = DVec3::new(0.010, 0.010, 0.008);

/// A regular grid of box cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnalysisGrid {
    /// Corner of cell (0, 0, 0) [m].
    pub origin: DVec3,
    /// Cell size [m].
    pub cell: DVec3,
    /// Cells along x, y, z.
    pub dims: [usize; 3],
}

impl AnalysisGrid {
    /// Most cells a grid may have (about 0.5 GB of counts); callers check [`Self::cell_count`]
    /// first.
    pub const MAX_CELLS: f64 = 2.0e7;

    /// Number of cells of the grid that [`Self::covering`] would build (as a float, so that
    /// absurd inputs do not overflow).
    pub fn cell_count(lo: DVec3, hi: DVec3, cell: DVec3) -> f64 {
        let d = ((hi / cell).floor() - (lo / cell).floor() + DVec3::ONE).max(DVec3::ONE);
        d.x * d.y * d.z
    }

    /// The lattice-aligned grid covering the box `[lo, hi]` [m] with cells of size `cell` [m].
    /// Panics beyond [`Self::MAX_CELLS`] cells.
    pub fn covering(lo: DVec3, hi: DVec3, cell: DVec3) -> Self {
        assert!(cell.min_element() > 0.0, "cell size must be positive");
        assert!(Self::cell_count(lo, hi, cell) <= Self::MAX_CELLS, "{cell:?} m cells are too small for the box");
        let a = (lo / cell).floor();
        let b = (hi / cell).floor() + DVec3::ONE;
        let d = (b - a).max(DVec3::ONE);
        Self { origin: a * cell, cell, dims: [d.x as usize, d.y as usize, d.z as usize] }
    }

    /// The lattice-aligned grid covering every position (one cell for an empty set); `None`
    /// beyond [`Self::MAX_CELLS`] cells.
    pub fn try_around(positions: &[DVec3], cell: DVec3) -> Option<Self> {
        let (lo, hi) = bounds(positions);
        (Self::cell_count(lo, hi, cell) <= Self::MAX_CELLS).then(|| Self::covering(lo, hi, cell))
    }

    /// The lattice-aligned grid covering every position (one cell for an empty set).
    pub fn around(positions: &[DVec3], cell: DVec3) -> Self {
        let (lo, hi) = bounds(positions);
        Self::covering(lo, hi, cell)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// `true` for a grid without cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Volume of one cell [m³].
    pub fn cell_volume(&self) -> f64 {
        self.cell.x * self.cell.y * self.cell.z
    }

    /// Linear index `ix + nx (iy + ny iz)` of the cell holding `x`, if inside.
    #[inline]
    pub fn cell_of(&self, x: DVec3) -> Option<usize> {
        let f = (x - self.origin) / self.cell;
        if !(f.x >= 0.0 && f.y >= 0.0 && f.z >= 0.0) {
            return None;
        }
        let (i, j, k) = (f.x as usize, f.y as usize, f.z as usize);
        if i < self.dims[0] && j < self.dims[1] && k < self.dims[2] {
            Some(i + self.dims[0] * (j + self.dims[1] * k))
        } else {
            None
        }
    }

    /// Integer coordinates of cell `c`.
    pub fn coords(&self, c: usize) -> [usize; 3] {
        let (nx, ny) = (self.dims[0], self.dims[1]);
        [c % nx, (c / nx) % ny, c / (nx * ny)]
    }

    /// Centre of cell `c` [m].
    pub fn centre(&self, c: usize) -> DVec3 {
        let [i, j, k] = self.coords(c);
        self.origin + (DVec3::new(i as f64, j as f64, k as f64) + DVec3::splat(0.5)) * self.cell
    }
}

/// Bounding box of the finite positions (the origin for none).
fn bounds(positions: &[DVec3]) -> (DVec3, DVec3) {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for x in positions.iter().filter(|x| x.is_finite()) {
        lo = lo.min(*x);
        hi = hi.max(*x);
    }
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = (DVec3::ZERO, DVec3::ZERO);
    }
    (lo, hi)
}

/// Populations and masses of the two species in every cell of a grid.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CellCounts {
    /// The grid.
    pub grid: Option<AnalysisGrid>,
    /// Tracer (API) particles per cell.
    pub tracer: Vec<u32>,
    /// Other (excipient) particles per cell.
    pub other: Vec<u32>,
    /// Tracer mass per cell [kg].
    pub tracer_mass: Vec<f64>,
    /// Other mass per cell [kg].
    pub other_mass: Vec<f64>,
    /// Particles outside the grid (not counted).
    pub outside: usize,
}

impl CellCounts {
    /// Bins `bed` into `grid`.
    pub fn bin(grid: &AnalysisGrid, bed: &Bed) -> Self {
        let mut c = Self::default();
        c.rebin(grid, bed);
        c
    }

    /// Bins `bed` into `grid`, reusing this value's buffers.
    pub fn rebin(&mut self, grid: &AnalysisGrid, bed: &Bed) {
        let n = grid.len();
        self.grid = Some(*grid);
        for v in [&mut self.tracer, &mut self.other] {
            v.clear();
            v.resize(n, 0);
        }
        for v in [&mut self.tracer_mass, &mut self.other_mass] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.outside = 0;
        for ((x, m), t) in bed.position.iter().zip(bed.mass).zip(bed.tracer) {
            match grid.cell_of(*x) {
                Some(c) if *t => {
                    self.tracer[c] += 1;
                    self.tracer_mass[c] += m;
                }
                Some(c) => {
                    self.other[c] += 1;
                    self.other_mass[c] += m;
                }
                None => self.outside += 1,
            }
        }
    }

    /// Particles in cell `c`.
    #[inline]
    pub fn population(&self, c: usize) -> u32 {
        self.tracer[c] + self.other[c]
    }

    /// Total tracer and other particles binned.
    pub fn totals(&self) -> (u64, u64) {
        let t = self.tracer.iter().map(|&v| v as u64).sum();
        let o = self.other.iter().map(|&v| v as u64).sum();
        (t, o)
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.tracer.len()
    }

    /// `true` when nothing was binned.
    pub fn is_empty(&self) -> bool {
        self.tracer.is_empty()
    }

    /// Tracer number fraction per cell; NaN in cells with fewer than `min_population` particles.
    pub fn tracer_fraction_map(&self, min_population: u32) -> Vec<f64> {
        (0..self.len())
            .map(|c| {
                let n = self.population(c);
                if n >= min_population.max(1) {
                    self.tracer[c] as f64 / n as f64
                } else {
                    f64::NAN
                }
            })
            .collect()
    }

    /// Particles per cell as floats (for maps).
    pub fn population_map(&self) -> Vec<f64> {
        (0..self.len()).map(|c| self.population(c) as f64).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_anchored_to_the_lattice_and_covers_the_box() {
        let g = AnalysisGrid::covering(DVec3::new(-0.015, 0.001, -0.004), DVec3::new(0.021, 0.019, 0.0), PAPER_CELL);
        assert_eq!(g.origin, DVec3::new(-0.02, 0.0, -0.008));
        assert_eq!(g.dims, [5, 2, 2]);
        assert_eq!(g.cell_of(DVec3::new(-0.015, 0.001, -0.004)), Some(0));
        assert_eq!(g.cell_of(DVec3::new(0.021, 0.019, 0.0)), Some(4 + 5 * (1 + 2)));
        assert_eq!(g.cell_of(DVec3::new(0.031, 0.0, 0.0)), None);
        assert_eq!(g.cell_of(DVec3::new(f64::NAN, 0.0, 0.0)), None);
        for c in 0..g.len() {
            assert_eq!(g.cell_of(g.centre(c)), Some(c));
        }
    }

    #[test]
    fn binning_counts_each_particle_once() {
        let x: Vec<DVec3> = (0..1000).map(|i| DVec3::new(i as f64 * 1e-4, (i % 7) as f64 * 3e-3, 0.0)).collect();
        let tracer: Vec<bool> = (0..1000).map(|i| i % 3 == 0).collect();
        let mass = vec![2.0; 1000];
        let bed = Bed { position: &x, mass: &mass, tracer: &tracer };
        let c = CellCounts::bin(&AnalysisGrid::around(&x, PAPER_CELL), &bed);
        assert_eq!(c.totals(), (334, 666));
        assert_eq!(c.outside, 0);
        assert_eq!(c.tracer_mass.iter().sum::<f64>(), 668.0);
    }
}
