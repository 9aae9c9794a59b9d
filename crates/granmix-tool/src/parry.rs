//! The crossing to `parry3d-f64`, which does the tool meshes' topology and pseudo-normals.
//!
//! parry brings its own glam (0.33, through glamx) while granmix is on glam 0.29, so vectors
//! cross by component. They cross only while a tool's topology is built, never in the contact
//! loop: the per-sphere closest point stays [`closest_point_triangle`](crate::closest_point_triangle),
//! which measured faster than parry's projection (docs/performance.md, "Mesh geometry on
//! parry3d").

use crate::{Feature, TriMesh};
use glam::DVec3;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::{TriMesh as ParryMesh, TriMeshFlags, Triangle, TrianglePointLocation};

/// A granmix vector as a parry vector.
#[inline]
pub(crate) fn to_parry(v: DVec3) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// A parry vector as a granmix vector.
#[inline]
pub(crate) fn from_parry(v: Vector) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

/// The mesh's vertices as parry vectors.
fn vertices(mesh: &TriMesh) -> Vec<Vector> {
    mesh.vertices.iter().map(|v| to_parry(*v)).collect()
}

/// Closest point on triangle `(a, b, c)` to `p` and its feature, by parry's projection (its edge
/// 2 is `ac`, which is our edge 2, `ca`). Same contract as
/// [`closest_point_triangle`](crate::closest_point_triangle), which the contact search uses; this
/// one is the cross-check in the tests and the parry side of the closest-point benchmark.
#[doc(hidden)]
pub fn closest_point_triangle_parry(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let tri = Triangle::new(to_parry(a), to_parry(b), to_parry(c));
    let (proj, loc) = tri.project_local_point_and_get_location(to_parry(p), false);
    let feature = match loc {
        TrianglePointLocation::OnVertex(k) => Feature::Vertex(k as u8),
        TrianglePointLocation::OnEdge(k, _) => Feature::Edge(k as u8),
        TrianglePointLocation::OnFace(..) | TrianglePointLocation::OnSolid => Feature::Face,
    };
    (from_parry(proj.point), feature)
}

/// A mesh as parry's half-edge mesh, with its pseudo-normals.
pub(crate) struct HalfEdgeMesh {
    mesh: parry3d_f64::shape::TriMesh,
    /// For each of our triangles, its face in parry's mesh (`None`: parry dropped it).
    pub(crate) kept: Vec<Option<u32>>,
    /// For each of parry's faces, our triangle.
    back: Vec<u32>,
}

impl HalfEdgeMesh {
    /// parry's half-edge mesh of `mesh` (`None` for a mesh without triangles). Triangles that
    /// do not fit one consistent half-edge structure (a repeated vertex, or an edge that an
    /// earlier triangle already traverses in the same direction) are dropped.
    pub(crate) fn build(mesh: &TriMesh) -> Option<Self> {
        let flags =
            TriMeshFlags::HALF_EDGE_TOPOLOGY | TriMeshFlags::DELETE_BAD_TOPOLOGY_TRIANGLES | TriMeshFlags::ORIENTED;
        let pm = ParryMesh::with_flags(vertices(mesh), mesh.triangles.clone(), flags).ok()?;
        // parry keeps the surviving triangles in their order, and a dropped triangle is never
        // followed by a kept copy of itself, so one greedy pass matches them.
        let mut kept = vec![None; mesh.triangles.len()];
        let mut back = Vec::with_capacity(pm.indices().len());
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if pm.indices().get(back.len()) == Some(tri) {
                kept[t] = Some(back.len() as u32);
                back.push(t as u32);
            }
        }
        pm.topology()?;
        pm.pseudo_normals()?;
        Some(Self { mesh: pm, kept, back })
    }

    /// Our triangle across edge `k` (vertex `k` to `k + 1`) of parry's face `f`, if any.
    pub(crate) fn across(&self, f: u32, k: usize) -> Option<u32> {
        let topo = self.mesh.topology().expect("built with its half-edge topology");
        let he = topo.half_edges[topo.faces[f as usize].half_edge as usize + k];
        (he.twin != u32::MAX).then(|| self.back[topo.half_edges[he.twin as usize].face as usize])
    }

    /// Pseudo-normal (not normalised) of edge `k` of parry's face `f`: the sum of the unit
    /// normals of the triangles on it.
    pub(crate) fn edge_normal(&self, f: u32, k: usize) -> DVec3 {
        from_parry(self.mesh.pseudo_normals().expect("built oriented").edges_pseudo_normal[f as usize][k])
    }

    /// Angle-weighted pseudo-normal (not normalised) of vertex `v` (Bærentzen & Aanæs 2005).
    pub(crate) fn vertex_normal(&self, v: usize) -> DVec3 {
        from_parry(self.mesh.pseudo_normals().expect("built oriented").vertices_pseudo_normal[v])
    }
}
