//! Uniform cell grid with counting-sort binning.

use glam::DVec3;
use rayon::prelude::*;

/// Most cells the grid may allocate per particle; a wider spread (a particle flung far away)
/// coarsens the cells instead of exhausting memory.
const MAX_CELLS_PER_PARTICLE: f64 = 8.0;

/// A uniform grid of cubic cells covering the particles' bounding box.
#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    origin: DVec3,
    cell_size: f64,
    inv_cell: f64,
    dims: [usize; 3],
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for cell `c`; length `ncells + 1`.
    cell_start: Vec<u32>,
    /// Particle indices in cell order.
    sorted: Vec<u32>,
    /// Cell of each particle.
    cell_of: Vec<u32>,
    /// Fill cursors of the counting sort (kept to avoid reallocating).
    cursor: Vec<u32>,
    /// The particles were in cell order when binned (`sorted` is the identity).
    in_order: bool,
}

impl CellGrid {
    /// An empty grid; call [`CellGrid::bin`] to fill it.
    pub fn new() -> Self {
        Self::default()
    }

    /// Heap bytes held (capacities of the cell starts, the sorted indices, the cell of each
    /// particle and the sort cursors).
    pub fn memory_bytes(&self) -> usize {
        (self.cell_start.capacity() + self.sorted.capacity() + self.cell_of.capacity() + self.cursor.capacity())
            * std::mem::size_of::<u32>()
    }

    /// Edge length of a cell [m].
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// Number of cells along x, y, z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Cell of particle `i` from the last [`CellGrid::bin`].
    pub fn cell_of(&self, i: usize) -> usize {
        self.cell_of[i] as usize
    }

    /// Particles of cell `c`.
    pub fn cell_particles(&self, c: usize) -> &[u32] {
        &self.sorted[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
    }

    /// Particle indices in cell order (x fastest, then y, then z; stable within a cell).
    pub fn cell_order(&self) -> &[u32] {
        &self.sorted
    }

    /// `true` when the particles binned last were already in cell order: cell `c` then holds
    /// exactly the particles `cell_span(c)`.
    pub fn in_cell_order(&self) -> bool {
        self.in_order
    }

    /// Positions in [`CellGrid::cell_order`] of the particles of cells `first..=last` (one
    /// contiguous span, as cells are stored in index order).
    #[inline]
    pub fn cell_span(&self, first: usize, last: usize) -> std::ops::Range<usize> {
        self.cell_start[first] as usize..self.cell_start[last + 1] as usize
    }

    /// Integer coordinates of cell `c`.
    #[inline]
    pub fn cell_coords(&self, c: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [c % nx, (c / nx) % ny, c / (nx * ny)]
    }

    /// Linear index of the cell with integer coordinates `(x, y, z)`.
    #[inline]
    pub fn cell_index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.dims[0] * (y + self.dims[1] * z)
    }

    /// Fits the grid to `positions` with cells of at least `min_cell_size` [m] and bins every
    /// particle by a counting sort. Non-finite positions must be rejected by the caller.
    pub fn bin(&mut self, positions: &[DVec3], min_cell_size: f64) {
        assert!(min_cell_size > 0.0, "cell size must be positive");
        let n = positions.len();
        // Minimum and maximum are exact, so the parallel reduction gives the same box.
        let empty = || (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let (lo, hi) = positions
            .par_iter()
            .with_min_len(4096)
            .fold(empty, |(lo, hi), p| (lo.min(*p), hi.max(*p)))
            .reduce(empty, |(a, b), (c, d)| (a.min(c), b.max(d)));
        let (lo, hi) = if n == 0 { (DVec3::ZERO, DVec3::ZERO) } else { (lo, hi) };
        let extent = (hi - lo).max(DVec3::splat(0.0));
        let mut cell = min_cell_size;
        let max_cells = (MAX_CELLS_PER_PARTICLE * n as f64).max(64.0);
        loop {
            let d = (extent / cell).floor() + DVec3::ONE;
            if d.x * d.y * d.z <= max_cells {
                break;
            }
            cell *= 1.25;
        }
        self.origin = lo;
        self.cell_size = cell;
        self.inv_cell = 1.0 / cell;
        self.dims = [
            (extent.x * self.inv_cell) as usize + 1,
            (extent.y * self.inv_cell) as usize + 1,
            (extent.z * self.inv_cell) as usize + 1,
        ];
        let ncells = self.dims[0] * self.dims[1] * self.dims[2];
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        let this = &*self;
        cell_of.par_extend(positions.par_iter().with_min_len(4096).map(|p| this.locate(*p) as u32));
        self.cell_of = cell_of;
        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        // Walk particles in index order and place each at the next free slot of its cell (stable).
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..ncells]);
        let mut in_order = true;
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.cursor[c as usize];
            in_order &= *slot as usize == i;
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        self.in_order = in_order;
    }

    /// Makes the grid what [`CellGrid::bin`] would give after the particles were reordered into
    /// [`CellGrid::cell_order`] (the same box and cells, each particle's cell carried along, the
    /// order the identity), without binning again.
    pub fn adopt_cell_order(&mut self) {
        let (cell_of, sorted) = (&self.cell_of, &self.sorted);
        self.cursor.clear();
        self.cursor.par_extend(sorted.par_iter().with_min_len(4096).map(|&i| cell_of[i as usize]));
        std::mem::swap(&mut self.cell_of, &mut self.cursor);
        self.sorted.par_iter_mut().enumerate().with_min_len(4096).for_each(|(k, s)| *s = k as u32);
        self.in_order = true;
    }

    /// Cell containing `p`, clamped to the grid (so a stray particle lands in a border cell; pairs
    /// are still found because clamping never increases a coordinate difference).
    #[inline]
    pub fn locate(&self, p: DVec3) -> usize {
        let q = (p - self.origin) * self.inv_cell;
        let cx = (q.x.max(0.0) as usize).min(self.dims[0] - 1);
        let cy = (q.y.max(0.0) as usize).min(self.dims[1] - 1);
        let cz = (q.z.max(0.0) as usize).min(self.dims[2] - 1);
        self.cell_index(cx, cy, cz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counting_sort_is_stable_and_complete() {
        let pts: Vec<DVec3> = (0..100).map(|i| DVec3::new((i % 7) as f64, (i % 3) as f64, (i % 5) as f64)).collect();
        let mut g = CellGrid::new();
        g.bin(&pts, 1.0);
        let mut seen = vec![false; pts.len()];
        let mut last_cell = 0;
        let mut last_i = None;
        for &i in g.cell_order() {
            let c = g.cell_of(i as usize);
            assert!(c >= last_cell);
            if c == last_cell {
                if let Some(l) = last_i {
                    assert!(i > l, "stable within a cell");
                }
            }
            last_cell = c;
            last_i = Some(i);
            seen[i as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn adopting_the_cell_order_equals_binning_the_reordered_particles() {
        let pts: Vec<DVec3> =
            (0..5000).map(|i| DVec3::new((i * 37 % 101) as f64, (i * 53 % 97) as f64, (i * 11 % 89) as f64)).collect();
        let mut g = CellGrid::new();
        g.bin(&pts, 7.0);
        let reordered: Vec<DVec3> = g.cell_order().iter().map(|&i| pts[i as usize]).collect();
        g.adopt_cell_order();
        let mut fresh = CellGrid::new();
        fresh.bin(&reordered, 7.0);
        assert!(fresh.in_cell_order() && g.in_cell_order());
        assert_eq!((g.origin, g.cell_size, g.dims), (fresh.origin, fresh.cell_size, fresh.dims));
        assert_eq!((&g.cell_start, &g.sorted, &g.cell_of), (&fresh.cell_start, &fresh.sorted, &fresh.cell_of));
    }

    #[test]
    fn far_outlier_coarsens_instead_of_exploding() {
        let mut pts = vec![DVec3::ZERO; 10];
        pts.push(DVec3::splat(1e6));
        let mut g = CellGrid::new();
        g.bin(&pts, 1e-3);
        let [a, b, c] = g.dims();
        assert!(((a * b * c) as f64) <= 8.0 * 11.0f64.max(8.0) + 64.0);
    }
}
