//! A static grid over a mesh in its body frame: each cell lists the triangles that come within
//! a margin of it, so a sphere's candidate triangles are one lookup away.

use crate::{closest_point_triangle, TriMesh};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Most cells a triangle grid may have.
const MAX_CELLS: f64 = 2.0e6;

/// Uniform grid of triangle lists (CSR).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct TriangleGrid {
    origin: DVec3,
    inv_cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    margin: f64,
}

impl TriangleGrid {
    /// Builds the grid so that every triangle closer than `margin` [m] to a point is listed in
    /// that point's cell.
    pub fn build(mesh: &TriMesh, margin: f64) -> Self {
        let (lo, hi) = mesh.bounding_box();
        if mesh.triangles.is_empty() {
            return Self { dims: [1, 1, 1], start: vec![0, 0], margin, inv_cell: 1.0, ..Default::default() };
        }
        let lo = lo - DVec3::splat(margin);
        let hi = hi + DVec3::splat(margin);
        let ext = hi - lo;
        let mut cell = margin.max(1e-9);
        while (ext.x / cell + 1.0) * (ext.y / cell + 1.0) * (ext.z / cell + 1.0) > MAX_CELLS {
            cell *= 1.25;
        }
        let dims = [(ext.x / cell) as usize + 1, (ext.y / cell) as usize + 1, (ext.z / cell) as usize + 1];
        let ncell = dims[0] * dims[1] * dims[2];
        let half_diag = 0.5 * cell * 3f64.sqrt();
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for t in 0..mesh.triangles.len() {
            let [a, b, c] = mesh.corners(t);
            let tlo = a.min(b).min(c) - DVec3::splat(margin) - lo;
            let thi = a.max(b).max(c) + DVec3::splat(margin) - lo;
            let i0 = [(tlo.x / cell) as usize, (tlo.y / cell) as usize, (tlo.z / cell) as usize];
            let i1 = [
                ((thi.x / cell) as usize).min(dims[0] - 1),
                ((thi.y / cell) as usize).min(dims[1] - 1),
                ((thi.z / cell) as usize).min(dims[2] - 1),
            ];
            for z in i0[2]..=i1[2] {
                for y in i0[1]..=i1[1] {
                    for x in i0[0]..=i1[0] {
                        let centre = lo + (DVec3::new(x as f64, y as f64, z as f64) + 0.5) * cell;
                        let (q, _) = closest_point_triangle(centre, a, b, c);
                        if (q - centre).length() <= margin + half_diag {
                            pairs.push(((x + dims[0] * (y + dims[1] * z)) as u32, t as u32));
                        }
                    }
                }
            }
        }
        pairs.sort_unstable();
        let mut start = vec![0u32; ncell + 1];
        for &(c, _) in &pairs {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        Self { origin: lo, inv_cell: 1.0 / cell, dims, start, items: pairs.into_iter().map(|p| p.1).collect(), margin }
    }

    /// Margin the grid was built for [m].
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// Calls `f` with the triangle list of every cell that overlaps the box `lo..hi` (body
    /// frame [m]; cells outside the grid hold nothing). A triangle may come in several lists.
    pub fn for_each_cell_list(&self, lo: DVec3, hi: DVec3, mut f: impl FnMut(&[u32])) {
        let a = ((lo - self.origin) * self.inv_cell).floor();
        let b = ((hi - self.origin) * self.inv_cell).floor();
        let clamp = |v: f64, d: usize| v.clamp(0.0, d as f64 - 1.0) as usize;
        if b.x < 0.0 || b.y < 0.0 || b.z < 0.0 {
            return;
        }
        if a.x >= self.dims[0] as f64 || a.y >= self.dims[1] as f64 || a.z >= self.dims[2] as f64 {
            return;
        }
        let (x0, x1) = (clamp(a.x, self.dims[0]), clamp(b.x, self.dims[0]));
        let (y0, y1) = (clamp(a.y, self.dims[1]), clamp(b.y, self.dims[1]));
        let (z0, z1) = (clamp(a.z, self.dims[2]), clamp(b.z, self.dims[2]));
        for z in z0..=z1 {
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = x + self.dims[0] * (y + self.dims[1] * z);
                    f(&self.items[self.start[c] as usize..self.start[c + 1] as usize]);
                }
            }
        }
    }

    /// Candidate triangles near body-frame point `p` (sorted by index; empty outside the grid).
    #[inline]
    pub fn candidates(&self, p: DVec3) -> &[u32] {
        let q = (p - self.origin) * self.inv_cell;
        if q.x < 0.0 || q.y < 0.0 || q.z < 0.0 {
            return &[];
        }
        let (x, y, z) = (q.x as usize, q.y as usize, q.z as usize);
        if x >= self.dims[0] || y >= self.dims[1] || z >= self.dims[2] {
            return &[];
        }
        let c = x + self.dims[0] * (y + self.dims[1] * z);
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }
}
