//! The crossing to `parry3d-f64`, which does the tool meshes' topology and pseudo-normals.
//!
//! parry brings its own glam (0.33, through glamx) while granmix is on glam 0.29, so vectors
//! cross by component. They cross only while a mesh is built or checked, never in the contact
//! loop: the per-sphere closest point stays in [`closest`](crate::closest), which measured faster
//! than parry's projection (docs/performance.md, "Mesh geometry on parry3d").

use crate::Feature;
use glam::DVec3;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQueryWithLocation;
use parry3d_f64::shape::{Triangle, TrianglePointLocation};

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
