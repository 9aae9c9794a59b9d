//! The paper's cell-size study: shrink the cells until the mixing degree stops changing.
//!
//! The raw index of a random mixture keeps falling as cells shrink (fewer particles per cell,
//! see [`crate::degree`]), so the plateau is sought in the normalised value, which is 1 for a
//! random mixture at every cell size and drops once the cells resolve real segregation.

use crate::degree::{mixing_degree, MixingDegree};
use crate::grid::{AnalysisGrid, CellCounts};
use crate::Bed;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Fewest used cells a size needs to take part in the choice.
pub const MIN_CELLS: usize = 50;

/// One cell size of the study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CellSizePoint {
    /// Cell size [m].
    pub cell: DVec3,
    /// The mixing degree at that size (`None` if no cell held enough particles).
    pub degree: Option<MixingDegree>,
    /// Mean particles per used cell.
    pub mean_population: f64,
}

/// The curve and the size chosen from it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CellSizeStudy {
    /// From the largest cells to the smallest.
    pub points: Vec<CellSizePoint>,
    /// Index of the chosen size: the first whose normalised value the next two smaller sizes
    /// change by at most `tolerance` each (sizes with fewer than [`MIN_CELLS`] used cells do not
    /// count).
    pub chosen: Option<usize>,
    /// Tolerance on the normalised value [-].
    pub tolerance: f64,
}

/// Runs the study on `bed` with cells `base × scale` for each scale (sorted from large to small
/// here), using cells of at least `min_population` particles.
pub fn cell_size_study(bed: &Bed, base: DVec3, scales: &[f64], min_population: u32, tolerance: f64) -> CellSizeStudy {
    let mut scales = scales.to_vec();
    scales.sort_by(|a, b| b.total_cmp(a));
    let mut counts = CellCounts::default();
    let points: Vec<CellSizePoint> = scales
        .iter()
        .map(|&s| {
            let cell = base * s;
            // A size too fine for a grid in memory is reported without a value.
            let degree = AnalysisGrid::try_around(bed.position, cell).and_then(|g| {
                counts.rebin(&g, bed);
                mixing_degree(&counts, min_population)
            });
            let mean_population = degree.map_or(0.0, |d| d.particles as f64 / d.cells as f64);
            CellSizePoint { cell, degree, mean_population }
        })
        .collect();
    // A size counts only with enough used cells to stand for the bed.
    let value = |p: &CellSizePoint| p.degree.filter(|d| d.cells >= MIN_CELLS).map(|d| d.normalised);
    let close = |a: usize, b: usize| match (points.get(a).and_then(value), points.get(b).and_then(value)) {
        (Some(x), Some(y)) => (x - y).abs() <= tolerance,
        _ => false,
    };
    // The plateau: the next smaller size does not change the value, nor the one after it (when
    // there is one), so that two sizes agreeing by chance are not taken for convergence.
    let chosen = (0..points.len().saturating_sub(1)).find(|&k| {
        close(k, k + 1) && (k + 2 >= points.len() || value(&points[k + 2]).is_none() || close(k + 1, k + 2))
    });
    CellSizeStudy { points, chosen, tolerance }
}
