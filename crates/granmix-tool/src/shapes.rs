//! Procedural meshes of simple parts, with normals on the particle side.

use crate::TriMesh;
use glam::DVec3;
use std::f64::consts::TAU;

/// Vertex-weld tolerance for generated parts [m].
const WELD: f64 = 1e-9;

/// A closed box `centre ± half` with outward normals (a solid: particles outside).
pub fn box_solid(centre: DVec3, half: DVec3) -> TriMesh {
    let c = |sx: f64, sy: f64, sz: f64| centre + DVec3::new(sx * half.x, sy * half.y, sz * half.z);
    let p = [
        c(-1., -1., -1.),
        c(1., -1., -1.),
        c(1., 1., -1.),
        c(-1., 1., -1.),
        c(-1., -1., 1.),
        c(1., -1., 1.),
        c(1., 1., 1.),
        c(-1., 1., 1.),
    ];
    let quads = [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 4, 7, 3]];
    let mut soup = Vec::new();
    for q in quads {
        soup.push([p[q[0]], p[q[1]], p[q[2]]]);
        soup.push([p[q[0]], p[q[2]], p[q[3]]]);
    }
    TriMesh::from_triangle_soup(&soup, WELD)
}

/// A vertical cylindrical vessel of `radius` [m] from `z = 0` to `height` [m], `segments` facets
/// around, with an optional bottom and lid, normals pointing inwards (particles inside).
pub fn cylinder_vessel(radius: f64, height: f64, segments: usize, bottom: bool, lid: bool) -> TriMesh {
    let ring = |z: f64, k: usize| {
        let a = TAU * (k % segments) as f64 / segments as f64;
        DVec3::new(radius * a.cos(), radius * a.sin(), z)
    };
    let mut soup = Vec::new();
    for k in 0..segments {
        let (a0, a1, b0, b1) = (ring(0.0, k), ring(0.0, k + 1), ring(height, k), ring(height, k + 1));
        // Seen from the axis the wall runs clockwise: this orientation makes the normals point in.
        soup.push([a0, b1, a1]);
        soup.push([a0, b0, b1]);
        if bottom {
            soup.push([DVec3::ZERO, ring(0.0, k), ring(0.0, k + 1)]);
        }
        if lid {
            let top = DVec3::new(0.0, 0.0, height);
            soup.push([top, ring(height, k + 1), ring(height, k)]);
        }
    }
    TriMesh::from_triangle_soup(&soup, WELD)
}

/// A flat rectangle `[x0, x1] × [y0, y1]` at height `z`, `nx × ny` quads, normals up.
pub fn floor(x: (f64, f64), y: (f64, f64), z: f64, nx: usize, ny: usize) -> TriMesh {
    let mut soup = Vec::new();
    let p = |i: usize, j: usize| {
        DVec3::new(x.0 + (x.1 - x.0) * i as f64 / nx as f64, y.0 + (y.1 - y.0) * j as f64 / ny as f64, z)
    };
    for i in 0..nx {
        for j in 0..ny {
            soup.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
            soup.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
        }
    }
    TriMesh::from_triangle_soup(&soup, WELD)
}

/// A two-blade paddle on a square shaft, as in the reference stirred case: one blade box
/// spanning `±tip` in x, `thickness` thick, from `z0` to `z1`, and a shaft of half-width
/// `shaft` from `z0` to `top` [m]. Outward normals.
pub fn paddle(tip: f64, thickness: f64, z0: f64, z1: f64, shaft: f64, top: f64) -> TriMesh {
    let mut m = box_solid(DVec3::new(0.0, 0.0, 0.5 * (z0 + z1)), DVec3::new(tip, 0.5 * thickness, 0.5 * (z1 - z0)));
    m.append(&box_solid(DVec3::new(0.0, 0.0, 0.5 * (z0 + top)), DVec3::new(shaft, shaft, 0.5 * (top - z0))));
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_mesh;

    #[test]
    fn generated_parts_are_clean_and_oriented() {
        let b = box_solid(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0));
        assert!(check_mesh(&b, true).is_empty());
        assert!((b.signed_volume() - 48.0).abs() < 1e-9);
        let v = cylinder_vessel(0.06, 0.12, 72, true, true);
        assert!(check_mesh(&v, true).is_empty(), "{:?}", check_mesh(&v, true));
        // Inward normals: negative signed volume close to the prism volume.
        let prism = 0.5 * 72.0 * 0.06f64.powi(2) * (TAU / 72.0).sin() * 0.12;
        assert!((v.signed_volume() + prism).abs() < 1e-12);
        let open = cylinder_vessel(0.06, 0.12, 72, true, false);
        assert!(!check_mesh(&open, true).is_empty());
        assert!(check_mesh(&open, false).is_empty());
    }
}
