//! Triangle meshes, their topology (neighbours and pseudo-normals from parry3d-f64's half-edge
//! mesh, smooth patches) and load checks.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt;

/// An indexed triangle mesh in a tool's body frame [m]. Triangle normals (right-hand rule on
/// the vertex order) point to the side where particles are.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TriMesh {
    /// Vertex positions [m].
    pub vertices: Vec<DVec3>,
    /// Vertex indices of each triangle, counter-clockwise seen from the particle side.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Builds an indexed mesh from a triangle soup (as read from STL), merging vertices closer
    /// than `weld_tolerance` [m] so that neighbouring triangles share edges.
    pub fn from_triangle_soup(soup: &[[DVec3; 3]], weld_tolerance: f64) -> Self {
        let tol = weld_tolerance.max(f64::MIN_POSITIVE);
        let mut map: HashMap<[i64; 3], u32> = HashMap::new();
        let mut mesh = TriMesh::default();
        for tri in soup {
            let mut idx = [0u32; 3];
            for (k, v) in tri.iter().enumerate() {
                let key = [(v.x / tol).round() as i64, (v.y / tol).round() as i64, (v.z / tol).round() as i64];
                idx[k] = *map.entry(key).or_insert_with(|| {
                    mesh.vertices.push(*v);
                    (mesh.vertices.len() - 1) as u32
                });
            }
            mesh.triangles.push(idx);
        }
        mesh
    }

    /// Corners of triangle `t`.
    #[inline]
    pub fn corners(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]]
    }

    /// Non-normalised normal `(b - a) × (c - a)` of triangle `t` (length = twice the area).
    #[inline]
    pub fn area_normal(&self, t: usize) -> DVec3 {
        let [a, b, c] = self.corners(t);
        (b - a).cross(c - a)
    }

    /// Axis-aligned bounding box `(min, max)` [m].
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        self.vertices.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        })
    }

    /// Appends `other` (e.g. several parts that move together).
    pub fn append(&mut self, other: &TriMesh) {
        let off = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.triangles.extend(other.triangles.iter().map(|t| [t[0] + off, t[1] + off, t[2] + off]));
    }

    /// The same mesh with every triangle's orientation reversed.
    pub fn flipped(&self) -> TriMesh {
        TriMesh {
            vertices: self.vertices.clone(),
            triangles: self.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect(),
        }
    }

    /// The same mesh with every vertex scaled by `s` (e.g. millimetres to metres: `1e-3`).
    pub fn scaled(&self, s: f64) -> TriMesh {
        TriMesh { vertices: self.vertices.iter().map(|v| *v * s).collect(), triangles: self.triangles.clone() }
    }

    /// Generalised winding number of `p` (Jacobson et al. 2013): the sum of the solid angles of
    /// the triangles seen from `p` over 4π. For closed parts with outward normals it is 1 inside,
    /// 0 outside (2 where two solids overlap), so it tells whether a particle centre is inside a
    /// blade, whatever its depth.
    pub fn winding_number(&self, p: DVec3) -> f64 {
        let mut omega = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            let (a, b, c) = (a - p, b - p, c - p);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let num = a.dot(b.cross(c));
            let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            omega += 2.0 * num.atan2(den);
        }
        omega / (4.0 * std::f64::consts::PI)
    }

    /// Fraction of the surface area [-] whose normals face the point `p` [m]: the area of the
    /// triangles with `(p - centroid) · normal > 0`, over the total area (0 for an empty mesh).
    ///
    /// Seen from a point where particles will be (inside a vessel, above a floor), 1 means the
    /// normals point to the particles, as [`Sidedness::OneSided`](crate::Sidedness) contacts
    /// need, and 0 that they all point away (an outward-normal vessel: flip it or use two-sided
    /// contacts); values in between mean mixed orientations or a point that sees part of the
    /// surface from behind (for a convex vessel every wall faces an inside point). For a closed
    /// solid (a blade) [`TriMesh::signed_volume`] says more: positive for outward normals.
    ///
    /// ```
    /// use glam::DVec3;
    /// use granmix_tool::shapes;
    /// let vessel = shapes::cylinder_vessel(0.06, 0.12, 36, true, false); // inward normals
    /// assert_eq!(vessel.facing_fraction(DVec3::new(0.01, 0.0, 0.03)), 1.0);
    /// assert_eq!(vessel.flipped().facing_fraction(DVec3::new(0.01, 0.0, 0.03)), 0.0);
    /// ```
    pub fn facing_fraction(&self, p: DVec3) -> f64 {
        let (mut facing, mut total) = (0.0, 0.0);
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            let n = (b - a).cross(c - a);
            let area = 0.5 * n.length();
            total += area;
            if (p - (a + b + c) / 3.0).dot(n) > 0.0 {
                facing += area;
            }
        }
        if total > 0.0 {
            facing / total
        } else {
            0.0
        }
    }

    /// Total surface area [m²].
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| 0.5 * self.area_normal(t).length()).sum()
    }

    /// Enclosed volume [m³] by the divergence theorem (positive for a closed mesh whose normals
    /// point outward).
    pub fn signed_volume(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }
}

/// A problem found when a mesh is checked on load.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshIssue {
    /// A triangle with (nearly) zero area.
    Degenerate {
        /// Triangle index.
        triangle: usize,
    },
    /// An edge used by only one triangle, in a part that must be closed.
    OpenEdge {
        /// Vertex indices of the edge.
        edge: (u32, u32),
    },
    /// An edge shared by more than two triangles.
    NonManifoldEdge {
        /// Vertex indices of the edge.
        edge: (u32, u32),
        /// Number of triangles.
        count: usize,
    },
    /// Two neighbouring triangles traverse their shared edge in the same direction: their
    /// normals point to opposite sides.
    InconsistentWinding {
        /// The two triangles.
        triangles: (usize, usize),
    },
}

impl fmt::Display for MeshIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshIssue::Degenerate { triangle } => write!(f, "triangle {triangle} is degenerate (zero area); remove it"),
            MeshIssue::OpenEdge { edge } => {
                write!(f, "edge ({}, {}) belongs to one triangle only: the part is not closed", edge.0, edge.1)
            }
            MeshIssue::NonManifoldEdge { edge, count } => {
                write!(f, "edge ({}, {}) is shared by {count} triangles (at most 2 allowed)", edge.0, edge.1)
            }
            MeshIssue::InconsistentWinding { triangles } => write!(
                f,
                "triangles {} and {} have opposite orientation across their shared edge; re-orient the mesh",
                triangles.0, triangles.1
            ),
        }
    }
}

/// Checks a mesh: degenerate triangles, non-manifold edges, inconsistent winding, and (when
/// `closed` is set) open edges.
pub fn check_mesh(mesh: &TriMesh, closed: bool) -> Vec<MeshIssue> {
    let mut issues = Vec::new();
    let (lo, hi) = mesh.bounding_box();
    let scale = (hi - lo).length().max(f64::MIN_POSITIVE);
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangles[t];
        if a == b || b == c || a == c || mesh.area_normal(t).length() <= 1e-12 * scale * scale {
            issues.push(MeshIssue::Degenerate { triangle: t });
        }
    }
    let mut edges: HashMap<(u32, u32), Vec<(usize, bool)>> = HashMap::new();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            edges.entry(key).or_default().push((t, a < b));
        }
    }
    let mut keys: Vec<_> = edges.keys().copied().collect();
    keys.sort_unstable();
    for key in keys {
        let users = &edges[&key];
        match users.len() {
            1 if closed => issues.push(MeshIssue::OpenEdge { edge: key }),
            1 => {}
            2 => {
                if users[0].1 == users[1].1 {
                    issues.push(MeshIssue::InconsistentWinding { triangles: (users[0].0, users[1].0) });
                }
            }
            n => issues.push(MeshIssue::NonManifoldEdge { edge: key, count: n }),
        }
    }
    issues
}

/// Per-triangle topology used by the contact search.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MeshTopology {
    /// Unit normal of each triangle.
    pub normals: Vec<DVec3>,
    /// Pseudo-normal of each triangle edge `k` (0 = ab, 1 = bc, 2 = ca): the normalised sum of the
    /// normals of the triangles sharing it (its own normal on an open edge).
    pub edge_normals: Vec<[DVec3; 3]>,
    /// Angle-weighted pseudo-normal of each vertex (Bærentzen & Aanæs 2005).
    pub vertex_normals: Vec<DVec3>,
    /// Triangle across each edge (`u32::MAX` on an open edge, and on the edges of a triangle that
    /// does not fit the half-edge mesh: see [`MeshTopology::build`]).
    pub neighbors: Vec<[u32; 3]>,
    /// Triangles using each vertex (CSR: `vertex_start[v]..vertex_start[v + 1]` into `vertex_triangles`).
    pub vertex_start: Vec<u32>,
    /// See `vertex_start`.
    pub vertex_triangles: Vec<u32>,
    /// Smooth patch of each triangle: triangles joined across edges whose dihedral angle is
    /// below the smoothing angle form one surface, which gives a sphere one contact.
    pub patch: Vec<u32>,
    /// Number of patches.
    pub patch_count: u32,
}

impl MeshTopology {
    /// Builds the topology; neighbouring triangles whose normals differ by less than
    /// `smooth_angle` [rad] belong to one smooth patch.
    ///
    /// Neighbours and pseudo-normals come from parry's half-edge mesh: a triangle's edge `k`
    /// (from its vertex `k` to vertex `k + 1`) is paired with the opposite half-edge of the
    /// triangle across it. parry refuses an edge that two triangles traverse in the same
    /// direction (inconsistent winding, or more than two triangles on one edge): it drops the
    /// later triangle from its half-edge mesh, and that triangle gets no neighbours and takes no
    /// part in the pseudo-normals of its edges and vertices. [`check_mesh`] reports such meshes,
    /// and the STL loader refuses them.
    pub fn build(mesh: &TriMesh, smooth_angle: f64) -> Self {
        let nt = mesh.triangles.len();
        let normals: Vec<DVec3> = (0..nt).map(|t| mesh.area_normal(t).normalize_or_zero()).collect();
        let mut neighbors = vec![[u32::MAX; 3]; nt];
        let mut edge_normals: Vec<[DVec3; 3]> = normals.iter().map(|n| [*n; 3]).collect();
        let mut vertex_normals = vec![DVec3::ZERO; mesh.vertices.len()];
        if let Some(half) = crate::parry::HalfEdgeMesh::build(mesh) {
            for (t, kept) in half.kept.iter().enumerate() {
                let Some(f) = *kept else { continue };
                for k in 0..3 {
                    let Some(nb) = half.across(f, k) else { continue };
                    neighbors[t][k] = nb;
                    edge_normals[t][k] = half.edge_normal(f, k).normalize_or_zero();
                }
            }
            for (v, n) in vertex_normals.iter_mut().enumerate() {
                *n = half.vertex_normal(v).normalize_or_zero();
            }
        }
        // Smooth patches: union-find over the neighbour pairs, numbered in order of their
        // lowest triangle.
        let mut parent: Vec<u32> = (0..nt as u32).collect();
        fn find(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        let cos_smooth = smooth_angle.cos();
        for t in 0..nt {
            for &nb in &neighbors[t] {
                if nb != u32::MAX && normals[t].dot(normals[nb as usize]) >= cos_smooth {
                    let (a, b) = (find(&mut parent, t as u32), find(&mut parent, nb));
                    if a != b {
                        parent[a.max(b) as usize] = a.min(b);
                    }
                }
            }
        }
        let mut patch = vec![0u32; nt];
        let mut id_of_root: HashMap<u32, u32> = HashMap::new();
        for t in 0..nt {
            let r = find(&mut parent, t as u32);
            let next = id_of_root.len() as u32;
            patch[t] = *id_of_root.entry(r).or_insert(next);
        }
        let patch_count = id_of_root.len() as u32;
        let nv = mesh.vertices.len();
        let mut counts = vec![0u32; nv + 1];
        for tri in &mesh.triangles {
            for &v in tri {
                counts[v as usize + 1] += 1;
            }
        }
        for v in 0..nv {
            counts[v + 1] += counts[v];
        }
        let mut fill = counts.clone();
        let mut vertex_triangles = vec![0u32; counts[nv] as usize];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                vertex_triangles[fill[v as usize] as usize] = t as u32;
                fill[v as usize] += 1;
            }
        }
        Self {
            normals,
            edge_normals,
            vertex_normals,
            neighbors,
            vertex_start: counts,
            vertex_triangles,
            patch,
            patch_count,
        }
    }

    /// Triangles that use vertex `v`.
    pub fn triangles_at_vertex(&self, v: u32) -> &[u32] {
        &self.vertex_triangles[self.vertex_start[v as usize] as usize..self.vertex_start[v as usize + 1] as usize]
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Unit cube with outward normals, 12 triangles.
    pub(crate) fn cube() -> TriMesh {
        let v = |x, y, z| DVec3::new(x, y, z);
        let corners = [
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(0., 1., 0.),
            v(0., 0., 1.),
            v(1., 0., 1.),
            v(1., 1., 1.),
            v(0., 1., 1.),
        ];
        let quads = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 4, 7, 3]];
        let mut soup = Vec::new();
        for q in quads {
            soup.push([corners[q[0]], corners[q[1]], corners[q[2]]]);
            soup.push([corners[q[0]], corners[q[2]], corners[q[3]]]);
        }
        TriMesh::from_triangle_soup(&soup, 1e-9)
    }

    #[test]
    fn overlapping_shells_count_twice_in_the_winding_number() {
        let c = cube();
        let mut two = c.clone();
        let shift = DVec3::new(0.5, 0.0, 0.0);
        let base = two.vertices.len() as u32;
        two.vertices.extend(c.vertices.iter().map(|v| *v + shift));
        two.triangles.extend(c.triangles.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
        assert!((two.winding_number(DVec3::new(0.75, 0.5, 0.5)) - 2.0).abs() < 1e-9);
        assert!((two.winding_number(DVec3::new(1.25, 0.5, 0.5)) - 1.0).abs() < 1e-9);
        assert!(two.winding_number(DVec3::new(1.75, 0.5, 0.5)).abs() < 1e-9);
    }

    #[test]
    fn cube_is_closed_consistent_and_has_six_patches() {
        let m = cube();
        assert_eq!(m.vertices.len(), 8);
        assert!(check_mesh(&m, true).is_empty(), "{:?}", check_mesh(&m, true));
        assert!((m.signed_volume() - 1.0).abs() < 1e-12);
        let topo = MeshTopology::build(&m, 10f64.to_radians());
        assert_eq!(topo.patch_count, 6);
        let corner = topo.vertex_normals[6];
        assert!((corner - DVec3::ONE.normalize()).length() < 1e-12);
    }

    #[test]
    fn winding_number_tells_inside_from_outside() {
        let m = cube();
        assert!((m.winding_number(DVec3::splat(0.5)) - 1.0).abs() < 1e-9);
        assert!(m.winding_number(DVec3::new(1.5, 0.5, 0.5)).abs() < 1e-9);
        assert!(m.winding_number(DVec3::new(0.5, 0.5, 0.999)) > 0.99);
    }

    #[test]
    fn problems_are_reported() {
        let mut m = cube();
        m.triangles[0] = [m.triangles[0][0], m.triangles[0][2], m.triangles[0][1]];
        let issues = check_mesh(&m, true);
        assert!(issues.iter().any(|i| matches!(i, MeshIssue::InconsistentWinding { .. })), "{issues:?}");
        m.triangles.pop();
        assert!(check_mesh(&m, true).iter().any(|i| matches!(i, MeshIssue::OpenEdge { .. })));
        assert!(!check_mesh(&m, false).iter().any(|i| matches!(i, MeshIssue::OpenEdge { .. })));
        m.triangles.push([0, 0, 1]);
        assert!(check_mesh(&m, false).iter().any(|i| matches!(i, MeshIssue::Degenerate { .. })));
    }

    /// Every edge of a closed, consistently wound mesh has the triangle across it, which
    /// traverses it the other way and has this triangle across it in turn; the edge's
    /// pseudo-normal is the normalised sum of the two unit normals.
    fn assert_consistent_topology(m: &TriMesh) {
        let topo = MeshTopology::build(m, 15f64.to_radians());
        for (t, tri) in m.triangles.iter().enumerate() {
            for k in 0..3 {
                let nb = topo.neighbors[t][k];
                assert_ne!(nb, u32::MAX, "triangle {t} edge {k} has a neighbour");
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let o = m.triangles[nb as usize];
                let j = (0..3).find(|&j| o[j] == b && o[(j + 1) % 3] == a).expect("the neighbour runs the edge back");
                assert_eq!(topo.neighbors[nb as usize][j], t as u32);
                let sum = (topo.normals[t] + topo.normals[nb as usize]).normalize();
                assert_eq!(topo.edge_normals[t][k], sum);
            }
        }
        for (v, n) in topo.vertex_normals.iter().enumerate() {
            assert!((n.length() - 1.0).abs() < 1e-12, "vertex {v}");
        }
    }

    #[test]
    fn closed_parts_have_full_neighbour_tables() {
        assert_consistent_topology(&cube());
        assert_consistent_topology(&crate::shapes::paddle(0.05, 0.006, 0.008, 0.028, 0.004, 0.12));
        assert_consistent_topology(&crate::shapes::cylinder_vessel(0.06, 0.12, 36, true, true));
    }

    #[test]
    fn open_edges_keep_their_own_normal_and_a_flat_sheet_is_one_patch() {
        let m = crate::shapes::floor((0.0, 1.0), (0.0, 1.0), 0.0, 4, 4);
        let topo = MeshTopology::build(&m, 15f64.to_radians());
        assert_eq!(topo.patch_count, 1);
        let mut open = 0;
        for t in 0..m.triangles.len() {
            for k in 0..3 {
                if topo.neighbors[t][k] == u32::MAX {
                    open += 1;
                    assert_eq!(topo.edge_normals[t][k], topo.normals[t]);
                }
            }
        }
        assert_eq!(open, 16, "the sheet's rim");
        assert!(topo.vertex_normals.iter().all(|n| (*n - DVec3::Z).length() < 1e-15));
    }

    /// parry's half-edge mesh takes every triangle exactly when the checks find no edge
    /// traversed twice in one direction (inconsistent winding, non-manifold edges).
    #[test]
    fn parry_refuses_what_the_checks_report() {
        let takes_all = |m: &TriMesh| crate::parry::HalfEdgeMesh::build(m).unwrap().kept.iter().all(Option::is_some);
        let edge_problem = |m: &TriMesh| {
            check_mesh(m, false)
                .iter()
                .any(|i| matches!(i, MeshIssue::InconsistentWinding { .. } | MeshIssue::NonManifoldEdge { .. }))
        };
        let mut m = cube();
        assert!(takes_all(&m) && !edge_problem(&m));
        m.triangles.pop();
        assert!(takes_all(&m) && !edge_problem(&m), "an open edge is no half-edge problem");
        let mut m = cube();
        m.triangles[0] = [m.triangles[0][0], m.triangles[0][2], m.triangles[0][1]];
        assert!(!takes_all(&m) && edge_problem(&m));
        let mut m = cube();
        let fin = m.vertices.len() as u32;
        m.vertices.push(DVec3::new(0.5, -1.0, 0.0));
        m.triangles.push([m.triangles[0][0], m.triangles[0][1], fin]);
        assert!(!takes_all(&m) && edge_problem(&m), "a fin on a cube edge makes it non-manifold");
        // The topology of a refused mesh still builds; the dropped triangle has no neighbours.
        let topo = MeshTopology::build(&m, 15f64.to_radians());
        assert_eq!(topo.neighbors[m.triangles.len() - 1], [u32::MAX; 3]);
    }
}
