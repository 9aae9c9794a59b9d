//! Bed porosity, the paper's eq. 4: `ε = 1 − BD / ρ_p`, here from the solid volume in the bed's
//! interior.
//!
//! The bed is binned into cubic cells a few particle diameters wide; the solid volume of each
//! particle is given to the cell holding its centre. A cell is *interior* when it and its six
//! face neighbours hold a solid fraction of at least [`OCCUPIED_SOLID_FRACTION`]: this keeps the
//! loose layer at the free surface, the walls and the stirrer out of the estimate, which a
//! process engineer's tapped-volume measurement does not see either. Centre binning is unbiased
//! over many cells.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Solid fraction from which a cell counts as occupied by the bed [-].
pub const OCCUPIED_SOLID_FRACTION: f64 = 0.2;

/// Porosity of a bed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Porosity {
    /// Void fraction `ε` [-].
    pub porosity: f64,
    /// Bulk density of the interior, mass over volume [kg/m³].
    pub bulk_density: f64,
    /// Mean true density of the particles there, mass over solid volume [kg/m³].
    pub particle_density: f64,
    /// Interior cells used.
    pub cells: usize,
    /// Edge of the cubic cells [m].
    pub cell_size: f64,
}

/// Porosity of the bed of particles with centres `position` [m], volumes `volume` [m³] and masses
/// `mass` [kg], binned into cubes of edge `cell` [m] (two to three particle diameters). `None` if
/// no interior cell exists (a bed thinner than three cells) or the cells are too small for a
/// grid in memory.
pub fn bed_porosity(position: &[DVec3], volume: &[f64], mass: &[f64], cell: f64) -> Option<Porosity> {
    let grid = crate::grid::AnalysisGrid::try_around(position, DVec3::splat(cell))?;
    let n = grid.len();
    let (mut solid, mut m) = (vec![0.0; n], vec![0.0; n]);
    for ((x, v), w) in position.iter().zip(volume).zip(mass) {
        if let Some(c) = grid.cell_of(*x) {
            solid[c] += v;
            m[c] += w;
        }
    }
    let vc = grid.cell_volume();
    let occupied = |i: isize, j: isize, k: isize| -> bool {
        let d = grid.dims;
        if i < 0 || j < 0 || k < 0 || i >= d[0] as isize || j >= d[1] as isize || k >= d[2] as isize {
            return false;
        }
        solid[i as usize + d[0] * (j as usize + d[1] * k as usize)] >= OCCUPIED_SOLID_FRACTION * vc
    };
    let (mut vs, mut ms, mut cells) = (0.0, 0.0, 0usize);
    for c in 0..n {
        let [i, j, k] = grid.coords(c).map(|v| v as isize);
        let interior = occupied(i, j, k)
            && occupied(i - 1, j, k)
            && occupied(i + 1, j, k)
            && occupied(i, j - 1, k)
            && occupied(i, j + 1, k)
            && occupied(i, j, k - 1)
            && occupied(i, j, k + 1);
        if interior {
            vs += solid[c];
            ms += m[c];
            cells += 1;
        }
    }
    if cells == 0 || vs <= 0.0 {
        return None;
    }
    let volume = cells as f64 * vc;
    let bulk_density = ms / volume;
    let particle_density = ms / vs;
    Some(Porosity {
        porosity: 1.0 - bulk_density / particle_density,
        bulk_density,
        particle_density,
        cells,
        cell_size: cell,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simple_cubic_packing_has_porosity_one_minus_pi_over_six() {
        let d = 1e-3;
        let mut x = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                for k in 0..30 {
                    x.push(DVec3::new(i as f64, j as f64, k as f64) * d + DVec3::splat(0.5 * d + 1e-9));
                }
            }
        }
        let v = std::f64::consts::PI / 6.0 * d * d * d;
        let vol = vec![v; x.len()];
        let mass = vec![v * 1500.0; x.len()];
        let p = bed_porosity(&x, &vol, &mass, 3.0 * d).unwrap();
        assert!((p.porosity - (1.0 - std::f64::consts::PI / 6.0)).abs() < 1e-9, "{p:?}");
        assert!((p.particle_density - 1500.0).abs() < 1e-9);
        assert!(p.cells >= 8 * 8 * 8);
    }
}
