//! Stokes drag of the interstitial air, with the air carried by the dense bed.
//!
//! A real particle of diameter `d` in air of viscosity `μ` moving at `u_air` feels
//! `F = 3π μ d (u_air − v)` (Stokes), so its velocity relaxes with `τ = ρ d² / (18 μ)`. A parcel
//! of diameter `s d` stands for `s³` real particles; giving it `s³` times their drag,
//! `F = 3π (μ s²) (s d) (u_air − v)`, keeps `τ` of the real particle. [`AirDrag::viscosity`] is
//! that effective `η = λ μ s²`, with `λ` a factor on the drag.
//!
//! The air velocity comes from a coarse Eulerian grid (cells of about three of the largest parcel
//! diameters): per cell the solids fraction `φ_c` and the volume-weighted mean parcel velocity
//! `ū_c`, and `u_air = min(1, φ_c / 0.55) ū_c`: the air moves with a dense bed and is at rest in
//! dilute regions. Each parcel sees the cell without itself, so a lone parcel falls through air
//! at rest and a parcel in a bed moving as one block feels no drag.
//!
//! The cell sums are accumulated serially in particle order and the forces applied per particle
//! in parallel, so the result does not depend on the thread count. The grid covers the particles'
//! box at the last neighbour rebuild (particles move less than the skin between rebuilds); its
//! buffers are resized only then.

use crate::particles::ParticleSet;
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Dynamic viscosity of air at 20 °C [Pa s].
pub const AIR_VISCOSITY: f64 = 1.8e-5;

/// Solids fraction above which the cell's air moves with its parcels [-].
pub const CARRIED_SOLIDS_FRACTION: f64 = 0.55;

/// Most cells the air grid may have; a wider spread of particles is an error.
pub const MAX_AIR_CELLS: usize = 1 << 24;

/// The air drag stage's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AirDrag {
    /// Effective viscosity `η` in `F = 3π η d (u_air − v)` [Pa s].
    pub viscosity: f64,
    /// Edge of the air grid's cubic cells [m].
    pub cell_size: f64,
}

impl AirDrag {
    /// The drag on parcels coarse grained by `scale` (`s`), `factor` (`λ`) times Stokes drag in
    /// air, on a grid of three `largest_diameter` [m] cells: `η = λ μ_air s²`.
    pub fn coarse_grained(factor: f64, scale: f64, largest_diameter: f64) -> Self {
        Self { viscosity: factor * AIR_VISCOSITY * scale * scale, cell_size: 3.0 * largest_diameter }
    }

    /// Relaxation time `m / (3π η d) = ρ d² / (18 η)` of a sphere of diameter `diameter` [m] and
    /// density `density` [kg/m³] [s]. The explicit integration is stable below `2 τ` and
    /// accurate to a few per mille at `0.2 τ`.
    pub fn relaxation_time(&self, diameter: f64, density: f64) -> f64 {
        density * diameter * diameter / (18.0 * self.viscosity)
    }
}

/// Why the air grid could not be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirGridTooLarge {
    /// Cells the particles' box would need.
    pub cells: f64,
}

/// Scratch of the drag stage: the air grid and its cell sums. Cells are anchored to a lattice
/// through the origin, so a particle's cell does not depend on when the grid was sized: a fresh
/// pipeline continues a world exactly.
#[derive(Debug, Default)]
pub(crate) struct AirGrid {
    /// Lattice coordinates of the grid's first cell.
    base: [i64; 3],
    cell_size: f64,
    dims: [usize; 3],
    /// Sum of `r³` of the parcels in each cell [m³] (zero between steps).
    volume: Vec<f64>,
    /// Sum of `r³ v` [m⁴/s].
    momentum: Vec<DVec3>,
    /// Cell of each particle this step.
    cell_of: Vec<u32>,
    /// Cells with parcels this step, to be cleared.
    touched: Vec<u32>,
}

impl AirGrid {
    /// Heap bytes held (capacities).
    pub(crate) fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.volume.capacity() * size_of::<f64>()
            + self.momentum.capacity() * size_of::<DVec3>()
            + (self.cell_of.capacity() + self.touched.capacity()) * size_of::<u32>()
    }

    /// Sizes the grid for the particles' box grown by `reach` [m] (the skin: how far a particle
    /// may move before the next rebuild); called at each neighbour rebuild (allocates only when
    /// the grid grows).
    pub(crate) fn resize(&mut self, p: &ParticleSet, drag: &AirDrag, reach: f64) -> Result<(), AirGridTooLarge> {
        let (lo, hi) = if p.is_empty() {
            (DVec3::ZERO, DVec3::ZERO)
        } else {
            p.position.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), x| {
                (lo.min(*x), hi.max(*x))
            })
        };
        let h = drag.cell_size;
        let first = ((lo - DVec3::splat(reach)) / h).floor() - DVec3::ONE;
        let last = ((hi + DVec3::splat(reach)) / h).floor() + DVec3::ONE;
        let dims = last - first + DVec3::ONE;
        let cells = dims.x * dims.y * dims.z;
        if cells.is_nan() || cells > MAX_AIR_CELLS as f64 {
            return Err(AirGridTooLarge { cells });
        }
        self.base = [first.x as i64, first.y as i64, first.z as i64];
        self.cell_size = h;
        self.dims = [dims.x as usize, dims.y as usize, dims.z as usize];
        let n = cells as usize;
        // Cells are zero between steps; only new cells need filling.
        self.volume.resize(n, 0.0);
        self.momentum.resize(n, DVec3::ZERO);
        self.cell_of.resize(p.len(), 0);
        self.touched.clear();
        self.touched.reserve(p.len());
        Ok(())
    }

    #[inline]
    fn cell(&self, x: DVec3) -> u32 {
        let c = (x / self.cell_size).floor();
        // The grid holds every particle that moved less than the skin since it was sized; a
        // particle beyond counts in the nearest boundary cell.
        let clamp = |v: f64, base: i64, n: usize| ((v as i64 - base).max(0) as usize).min(n - 1);
        let i = clamp(c.x, self.base[0], self.dims[0]);
        let j = clamp(c.y, self.base[1], self.dims[1]);
        let k = clamp(c.z, self.base[2], self.dims[2]);
        ((k * self.dims[1] + j) * self.dims[0] + i) as u32
    }

    /// Whether the grid was sized for `n` particles and cells of `drag`.
    pub(crate) fn fits(&self, n: usize, drag: &AirDrag) -> bool {
        self.cell_of.len() == n && self.cell_size == drag.cell_size && self.dims[0] > 0
    }

    /// Adds the drag on every particle to its force.
    pub(crate) fn apply(&mut self, p: &mut ParticleSet, drag: &AirDrag) {
        const BLOCK: usize = 2048;
        let n = p.len();
        debug_assert!(self.fits(n, drag), "the air grid is sized at every rebuild");
        // Cell sums in particle order: a fixed order of additions, whatever the thread count.
        for i in 0..n {
            let c = self.cell(p.position[i]);
            self.cell_of[i] = c;
            let r = p.radius[i];
            let w = r * r * r;
            let c = c as usize;
            if self.volume[c] == 0.0 {
                self.touched.push(c as u32);
            }
            self.volume[c] += w;
            self.momentum[c] += p.velocity[i] * w;
        }
        let h = self.cell_size;
        let cell_volume = h * h * h;
        let to_fraction = 4.0 / 3.0 * PI / cell_volume;
        let prefactor = 3.0 * PI * drag.viscosity;
        let (volume, momentum, cell_of) = (&self.volume, &self.momentum, &self.cell_of);
        let ParticleSet { velocity, radius, force, .. } = p;
        force.par_chunks_mut(BLOCK).enumerate().for_each(|(b, f)| {
            let lo = b * BLOCK;
            for (k, fk) in f.iter_mut().enumerate() {
                let i = lo + k;
                let c = cell_of[i] as usize;
                let (r, v) = (radius[i], velocity[i]);
                let w = r * r * r;
                // The cell without the parcel itself.
                let others = volume[c] - w;
                let air = if others > 0.0 {
                    let mean = (momentum[c] - v * w) / others;
                    mean * (others * to_fraction / CARRIED_SOLIDS_FRACTION).min(1.0)
                } else {
                    DVec3::ZERO
                };
                *fk += (air - v) * (prefactor * 2.0 * r);
            }
        });
        for &c in &self.touched {
            self.volume[c as usize] = 0.0;
            self.momentum[c as usize] = DVec3::ZERO;
        }
        self.touched.clear();
    }
}
