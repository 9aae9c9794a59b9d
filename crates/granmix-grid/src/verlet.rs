//! Verlet half neighbour list with a skin.

use crate::{CellGrid, ForceChunks};
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Particles per parallel build block.
const BLOCK: usize = 1024;

/// A particle whose position is NaN or infinite, found by [`NeighborList::needs_rebuild`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NonFiniteParticle {
    /// Index of the particle.
    pub index: usize,
    /// Its position.
    pub position: DVec3,
}

impl fmt::Display for NonFiniteParticle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "particle {} has a non-finite position {:?}", self.index, self.position)
    }
}

impl std::error::Error for NonFiniteParticle {}

/// Verlet half list: for each `i`, the `j > i` with `|x_i - x_j| < R_i + R_j + skin` at build time.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct NeighborList {
    offsets: Vec<u32>,
    neighbors: Vec<u32>,
    skin: f64,
    /// Positions at the last build, one array per axis: the displacement test's reference and
    /// the search's input (saved as one position per particle).
    reference: ReferencePositions,
    #[serde(skip)]
    blocks: Vec<Vec<u32>>,
    chunks: ForceChunks,
    builds: u64,
}

/// Positions at the last build of a [`NeighborList`] [m], one array per axis, so that the
/// search tests four candidates at once. Serialized as a sequence of positions.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReferencePositions {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

/// The reference positions of a range of particles (empty when the list does not match them).
#[derive(Debug, Clone, Copy, Default)]
pub struct ReferenceSlice<'a> {
    x: &'a [f64],
    y: &'a [f64],
    z: &'a [f64],
}

impl ReferencePositions {
    /// Number of positions.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// `true` when there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Position `i` [m].
    #[inline]
    pub fn get(&self, i: usize) -> DVec3 {
        DVec3::new(self.x[i], self.y[i], self.z[i])
    }

    /// The positions of `range`.
    pub fn slice(&self, range: std::ops::Range<usize>) -> ReferenceSlice<'_> {
        ReferenceSlice { x: &self.x[range.clone()], y: &self.y[range.clone()], z: &self.z[range] }
    }

    /// Heap bytes held (capacities).
    pub fn memory_bytes(&self) -> usize {
        (self.x.capacity() + self.y.capacity() + self.z.capacity()) * std::mem::size_of::<f64>()
    }

    /// Copies `positions`, in parallel.
    fn fill(&mut self, positions: &[DVec3]) {
        let n = positions.len();
        for (axis, v) in [&mut self.x, &mut self.y, &mut self.z].into_iter().enumerate() {
            if v.capacity() < n || v.capacity() > n + n / 8 {
                *v = Vec::new();
                v.reserve_exact(n);
            }
            v.clear();
            v.resize(n, 0.0);
            v.par_chunks_mut(4096).zip(positions.par_chunks(4096)).for_each(|(out, x)| {
                for (o, x) in out.iter_mut().zip(x) {
                    *o = x[axis];
                }
            });
        }
    }
}

impl<'a> ReferenceSlice<'a> {
    /// Number of positions.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// `true` when there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The slice's x, y and z coordinates [m].
    #[inline]
    pub fn axes(&self) -> (&'a [f64], &'a [f64], &'a [f64]) {
        (self.x, self.y, self.z)
    }

    /// Position `k` of the slice [m].
    #[inline]
    pub fn get(&self, k: usize) -> DVec3 {
        DVec3::new(self.x[k], self.y[k], self.z[k])
    }
}

impl Serialize for ReferencePositions {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = serializer.serialize_seq(Some(self.len()))?;
        for i in 0..self.len() {
            seq.serialize_element(&self.get(i))?;
        }
        seq.end()
    }
}

impl<'de> Deserialize<'de> for ReferencePositions {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let positions = Vec::<DVec3>::deserialize(deserializer)?;
        Ok(Self {
            x: positions.iter().map(|p| p.x).collect(),
            y: positions.iter().map(|p| p.y).collect(),
            z: positions.iter().map(|p| p.z).collect(),
        })
    }
}

impl NeighborList {
    /// An empty list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Heap bytes held (capacities): offsets, neighbours, reference positions, the per-block
    /// build buffers and the force chunks.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let blocks: usize = self.blocks.iter().map(|b| b.capacity() * size_of::<u32>()).sum();
        (self.offsets.capacity() + self.neighbors.capacity()) * size_of::<u32>()
            + self.reference.memory_bytes()
            + self.blocks.capacity() * size_of::<Vec<u32>>()
            + blocks
            + self.chunks.memory_bytes()
    }

    /// Rebuilds the list for `positions` [m] and `radii` [m] with the given `skin` [m] using `grid`,
    /// which must have been binned on the same positions with cells of at least
    /// `2 max(R) + skin`. Runs in parallel; the result does not depend on the thread count.
    pub fn build(&mut self, grid: &CellGrid, positions: &[DVec3], radii: &[f64], skin: f64) {
        self.build_with(grid, positions, radii, skin, false)
    }

    /// As [`NeighborList::build`]; `sorted_by_cell` promises that particle indices are in the
    /// grid's cell order ([`CellGrid::cell_order`] is the identity), so that only the cell itself
    /// and its 13 forward neighbours need searching.
    pub fn build_with(&mut self, grid: &CellGrid, positions: &[DVec3], radii: &[f64], skin: f64, sorted_by_cell: bool) {
        let n = positions.len();
        debug_assert_eq!(radii.len(), n);
        let max_r = radii.iter().copied().fold(0.0, f64::max);
        assert!(grid.cell_size() >= 2.0 * max_r + skin - 1e-15 || n == 0, "grid cells smaller than the cutoff");
        self.skin = skin;
        let nblocks = n.div_ceil(BLOCK);
        self.blocks.resize_with(nblocks, Default::default);
        let dims = grid.dims();
        // Particles in cell order: each row of three neighbouring cells along x is one
        // contiguous run of particle indices, read straight from the arrays.
        let contiguous = sorted_by_cell && grid.in_cell_order();
        self.reference.fill(positions);
        let reference = &self.reference;
        // Each row's count goes to `offsets[i + 1]`, summed into offsets after the search.
        self.offsets.clear();
        self.offsets.resize(n + 1, 0);
        self.blocks.par_iter_mut().zip(self.offsets[1..].par_chunks_mut(BLOCK)).enumerate().for_each(
            |(b, (nbrs, counts))| {
                nbrs.clear();
                if contiguous {
                    search_contiguous(grid, reference, radii, skin, b * BLOCK, counts, nbrs);
                    return;
                }
                for (i, count) in (b * BLOCK..).zip(counts.iter_mut()) {
                    let before = nbrs.len();
                    let own = grid.cell_of(i);
                    let [cx, cy, cz] = grid.cell_coords(own);
                    let xi = positions[i];
                    let ri = radii[i];
                    for z in cz.saturating_sub(1)..=(cz + 1).min(dims[2] - 1) {
                        for y in cy.saturating_sub(1)..=(cy + 1).min(dims[1] - 1) {
                            for x in cx.saturating_sub(1)..=(cx + 1).min(dims[0] - 1) {
                                let c = grid.cell_index(x, y, z);
                                // In cell order every j > i lies in this cell or a later one.
                                if sorted_by_cell && c < own {
                                    continue;
                                }
                                for &j in grid.cell_particles(c) {
                                    if (j as usize) <= i {
                                        continue;
                                    }
                                    let cut = ri + radii[j as usize] + skin;
                                    if (xi - positions[j as usize]).length_squared() < cut * cut {
                                        nbrs.push(j);
                                    }
                                }
                            }
                        }
                    }
                    // Deterministic, cache-friendly order within a particle's list.
                    nbrs[before..].sort_unstable();
                    *count = (nbrs.len() - before) as u32;
                }
            },
        );
        let mut total = 0u32;
        for o in &mut self.offsets[1..] {
            total += *o;
            *o = total;
        }
        self.neighbors.clear();
        let pairs = total as usize;
        if self.neighbors.capacity() < pairs || self.neighbors.capacity() > pairs + pairs / 8 {
            // A little headroom, not the doubling of a growing vector (the list is the
            // largest array after the contact histories).
            self.neighbors = Vec::new();
            self.neighbors.reserve_exact(pairs + pairs / 16);
        }
        for nbrs in &mut self.blocks {
            self.neighbors.extend_from_slice(nbrs);
            // A block's buffer grew by doubling in the search: one with more than a quarter to
            // spare is given back for one with an eighth (its pages are not touched until the
            // next search writes them).
            let len = nbrs.len();
            if nbrs.capacity() > len + len / 4 {
                *nbrs = Vec::new();
                nbrs.reserve_exact(len + len / 8);
            }
        }
        self.chunks = ForceChunks::from_half_list(&self.offsets, &self.neighbors, 64);
        self.builds += 1;
    }

    /// `true` if some particle moved more than half the skin since the last build (or the
    /// particle count changed). A non-finite position is an error naming the particle.
    pub fn needs_rebuild(&self, positions: &[DVec3]) -> Result<bool, NonFiniteParticle> {
        if positions.len() != self.reference.len() {
            return Ok(true);
        }
        let reference = &self.reference;
        let max_d2 = positions
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let d2 = (*p - reference.get(i)).length_squared();
                if d2.is_nan() {
                    f64::INFINITY
                } else {
                    d2
                }
            })
            .reduce(|| 0.0, f64::max);
        if max_d2 == f64::INFINITY {
            if let Some(index) = positions.iter().position(|p| !p.is_finite()) {
                return Err(NonFiniteParticle { index, position: positions[index] });
            }
        }
        let half = 0.5 * self.skin;
        Ok(max_d2 > half * half)
    }

    /// Positions at the last build [m].
    pub fn reference_positions(&self) -> &ReferencePositions {
        &self.reference
    }

    /// CSR offsets, length `N + 1`.
    pub fn offsets(&self) -> &[u32] {
        &self.offsets
    }

    /// All neighbours, concatenated.
    pub fn neighbors(&self) -> &[u32] {
        &self.neighbors
    }

    /// Neighbours `j > i` of particle `i`.
    pub fn neighbors_of(&self, i: usize) -> &[u32] {
        &self.neighbors[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Number of pairs.
    pub fn pair_count(&self) -> usize {
        self.neighbors.len()
    }

    /// Skin used at the last build [m].
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// How many times the list was built.
    pub fn build_count(&self) -> u64 {
        self.builds
    }

    /// The force-accumulation partition of the last build.
    pub fn chunks(&self) -> &ForceChunks {
        &self.chunks
    }

    /// Iterates all pairs `(i, j)`, `i < j`.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.offsets.len().saturating_sub(1))
            .flat_map(move |i| self.neighbors_of(i).iter().map(move |&j| (i, j as usize)))
    }
}

crate::avx2_dispatch!(
    /// The search of the particles `rows` when they are in the grid's cell order: each row of
    /// three neighbouring cells along x is one contiguous run of particle indices. Uses AVX2
    /// when the processor has it; both paths perform the same operations and give the same list.
    fn search_contiguous(
        grid: &CellGrid,
        reference: &ReferencePositions,
        radii: &[f64],
        skin: f64,
        first: usize,
        counts: &mut [u32],
        nbrs: &mut Vec<u32>,
    ) {
        let dims = grid.dims();
        let (xs, ys, zs, rs) = (&reference.x[..], &reference.y[..], &reference.z[..], radii);
        for (i, count) in (first..).zip(counts.iter_mut()) {
            let before = nbrs.len();
            let own = grid.cell_of(i);
            let [cx, cy, cz] = grid.cell_coords(own);
            let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(dims[0] - 1));
            let (xi, yi, zi, ri) = (xs[i], ys[i], zs[i], rs[i]);
            // The same arithmetic as `(x_i - x_j).length_squared() < (R_i + R_j + skin)²`, four
            // candidates at a time.
            let hit = |j: usize| {
                let (dx, dy, dz) = (xi - xs[j], yi - ys[j], zi - zs[j]);
                let cut = ri + rs[j] + skin;
                dx * dx + dy * dy + dz * dz < cut * cut
            };
            for z in cz.saturating_sub(1)..=(cz + 1).min(dims[2] - 1) {
                for y in cy.saturating_sub(1)..=(cy + 1).min(dims[1] - 1) {
                    let last = grid.cell_index(x1, y, z);
                    // Every j > i lies in the own cell or a later one.
                    if last < own {
                        continue;
                    }
                    let span = grid.cell_span(grid.cell_index(x0, y, z), last);
                    let j0 = span.start.max(i + 1);
                    if j0 >= span.end {
                        continue;
                    }
                    // The span's coordinates as slices of one length, walked four at a time:
                    // one bounds check per span instead of four per group of candidates.
                    let (sx, sy, sz, sr) = (&xs[j0..span.end], &ys[j0..span.end], &zs[j0..span.end], &rs[j0..span.end]);
                    let groups =
                        sx.chunks_exact(4).zip(sy.chunks_exact(4)).zip(sz.chunks_exact(4)).zip(sr.chunks_exact(4));
                    let mut j = j0;
                    for (((x4, y4), z4), r4) in groups {
                        let mut d2 = [0.0; 4];
                        let mut c2 = [0.0; 4];
                        for l in 0..4 {
                            let (dx, dy, dz) = (xi - x4[l], yi - y4[l], zi - z4[l]);
                            let cut = ri + r4[l] + skin;
                            d2[l] = dx * dx + dy * dy + dz * dz;
                            c2[l] = cut * cut;
                        }
                        let mut bits = 0u32;
                        for l in 0..4 {
                            bits |= ((d2[l] < c2[l]) as u32) << l;
                        }
                        while bits != 0 {
                            nbrs.push((j + bits.trailing_zeros() as usize) as u32);
                            bits &= bits - 1;
                        }
                        j += 4;
                    }
                    for j in j..span.end {
                        if hit(j) {
                            nbrs.push(j as u32);
                        }
                    }
                }
            }
            // Rows come in cell order, so the list is sorted already.
            debug_assert!(nbrs[before..].windows(2).all(|w| w[0] < w[1]));
            *count = (nbrs.len() - before) as u32;
        }
    }
);

/// All pairs `(i, j)`, `i < j`, closer than `R_i + R_j + skin`, by testing every pair. For tests.
pub fn brute_force_pairs(positions: &[DVec3], radii: &[f64], skin: f64) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for i in 0..positions.len() {
        for j in i + 1..positions.len() {
            let cut = radii[i] + radii[j] + skin;
            if (positions[i] - positions[j]).length_squared() < cut * cut {
                out.push((i, j));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn build(positions: &[DVec3], radii: &[f64], skin: f64) -> NeighborList {
        build_sorted(positions, radii, skin, false)
    }

    fn build_sorted(positions: &[DVec3], radii: &[f64], skin: f64, sorted: bool) -> NeighborList {
        let mut grid = CellGrid::new();
        let maxr = radii.iter().copied().fold(0.0, f64::max);
        grid.bin(positions, 2.0 * maxr + skin);
        if sorted {
            assert!(grid.cell_order().iter().enumerate().all(|(k, &i)| k == i as usize), "input is in cell order");
        }
        let mut list = NeighborList::new();
        list.build_with(&grid, positions, radii, skin, sorted);
        list
    }

    fn check_chunks(list: &NeighborList) {
        let ch = list.chunks();
        for k in 0..ch.len() {
            let w = ch.write_range(k);
            for i in ch.chunk(k) {
                for &j in list.neighbors_of(i) {
                    assert!(w.contains(&(j as usize)), "pair ({i},{j}) of chunk {k} outside {w:?}");
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn equals_brute_force_on_random_bidisperse_packings(
            pts in prop::collection::vec((0.0..0.02f64, 0.0..0.02f64, 0.0..0.01f64, prop::bool::ANY), 1..400),
            skin in 0.0..5e-4f64,
        ) {
            let positions: Vec<DVec3> = pts.iter().map(|p| DVec3::new(p.0, p.1, p.2)).collect();
            // Two species with the paper's size ratio (690 µm and 253 µm diameters).
            let radii: Vec<f64> = pts.iter().map(|p| if p.3 { 345e-6 } else { 126.6e-6 }).collect();
            let list = build(&positions, &radii, skin);
            let mut got: Vec<(usize, usize)> = list.pairs().collect();
            got.sort_unstable();
            prop_assert_eq!(got, brute_force_pairs(&positions, &radii, skin));
            check_chunks(&list);
        }
    }

    #[test]
    fn equals_brute_force_after_reordering_by_cell() {
        let mut positions = Vec::new();
        let mut radii = Vec::new();
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..3000 {
            positions.push(DVec3::new(rnd(), rnd(), rnd()) * 0.03);
            radii.push(if rnd() < 0.5 { 5e-4 } else { 2e-4 });
        }
        let mut grid = CellGrid::new();
        grid.bin(&positions, 2.0 * 5e-4 + 1e-4);
        let order: Vec<usize> = grid.cell_order().iter().map(|&i| i as usize).collect();
        let p2: Vec<DVec3> = order.iter().map(|&i| positions[i]).collect();
        let r2: Vec<f64> = order.iter().map(|&i| radii[i]).collect();
        let list = build_sorted(&p2, &r2, 1e-4, true);
        let mut got: Vec<(usize, usize)> = list
            .pairs()
            .map(|(a, b)| {
                let (x, y) = (order[a], order[b]);
                (x.min(y), x.max(y))
            })
            .collect();
        got.sort_unstable();
        assert_eq!(got, brute_force_pairs(&positions, &radii, 1e-4));
        check_chunks(&list);
        assert!(list.chunks().len() > 4, "sorted particles give many chunks: {}", list.chunks().len());
    }

    #[test]
    fn rebuild_is_triggered_exactly_past_half_the_skin() {
        let positions = vec![DVec3::ZERO, DVec3::X * 1e-2];
        let radii = vec![1e-3, 1e-3];
        let list = build(&positions, &radii, 1e-3);
        let mut moved = positions.clone();
        moved[1].y += 0.5e-3 * 0.999;
        assert!(!list.needs_rebuild(&moved).unwrap());
        moved[1].y = 0.5e-3 * 1.001;
        assert!(list.needs_rebuild(&moved).unwrap());
        moved[0].x = f64::NAN;
        assert_eq!(list.needs_rebuild(&moved).unwrap_err().index, 0);
    }
}
