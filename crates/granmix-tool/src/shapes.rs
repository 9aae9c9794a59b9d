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

/// A closed box with half-extents `half`, rotated by `rot` and centred at `centre`.
pub fn oriented_box(centre: DVec3, half: DVec3, rot: glam::DMat3) -> TriMesh {
    let mut m = box_solid(DVec3::ZERO, half);
    for v in &mut m.vertices {
        *v = rot * *v + centre;
    }
    m
}

/// Sweeps the closed convex polygon `profile` (counter-clockwise in the `(u, v)` plane of each
/// frame) along a path of frames `(origin, u, v)`, with flat end caps: a closed solid with outward
/// normals when `u × v` points along the path.
pub fn sweep(profile: &[glam::DVec2], frames: &[(DVec3, DVec3, DVec3)]) -> TriMesh {
    let np = profile.len();
    let ring =
        |f: &(DVec3, DVec3, DVec3)| -> Vec<DVec3> { profile.iter().map(|p| f.0 + f.1 * p.x + f.2 * p.y).collect() };
    let rings: Vec<Vec<DVec3>> = frames.iter().map(ring).collect();
    let mut soup = Vec::new();
    for s in 0..rings.len() - 1 {
        let (a, b) = (&rings[s], &rings[s + 1]);
        for k in 0..np {
            let k1 = (k + 1) % np;
            soup.push([a[k], a[k1], b[k1]]);
            soup.push([a[k], b[k1], b[k]]);
        }
    }
    let (first, last) = (&rings[0], &rings[rings.len() - 1]);
    for k in 1..np - 1 {
        soup.push([first[0], first[k + 1], first[k]]);
        soup.push([last[0], last[k], last[k + 1]]);
    }
    TriMesh::from_triangle_soup(&soup, WELD)
}

/// A surface of revolution about z through the profile points `(r, z)` (in order), `segments`
/// facets around; normals point to the axis when the profile runs upwards with r > 0 (a vessel
/// wall seen from inside).
pub fn revolve(profile: &[(f64, f64)], segments: usize) -> TriMesh {
    let p = |k: usize, (r, z): (f64, f64)| {
        let a = TAU * (k % segments) as f64 / segments as f64;
        DVec3::new(r * a.cos(), r * a.sin(), z)
    };
    let mut soup = Vec::new();
    for w in profile.windows(2) {
        for k in 0..segments {
            let (a0, a1, b0, b1) = (p(k, w[0]), p(k + 1, w[0]), p(k, w[1]), p(k + 1, w[1]));
            soup.push([a0, b1, a1]);
            soup.push([a0, b0, b1]);
        }
    }
    TriMesh::from_triangle_soup(&soup, WELD)
}

/// A flat annulus-like cover at height `z` over `r_in..r_out` on a polar grid (`rings × segments`
/// cells), without the cells whose centre lies in one of the circular `holes` (`(x, y, radius)`);
/// normals point down when `down` (a lid seen from the particles below).
pub fn cover_with_holes(
    z: f64,
    r_in: f64,
    r_out: f64,
    rings: usize,
    segments: usize,
    holes: &[(f64, f64, f64)],
    down: bool,
) -> TriMesh {
    let p = |i: usize, k: usize| {
        let r = r_in + (r_out - r_in) * i as f64 / rings as f64;
        let a = TAU * (k % segments) as f64 / segments as f64;
        DVec3::new(r * a.cos(), r * a.sin(), z)
    };
    let mut soup = Vec::new();
    for i in 0..rings {
        for k in 0..segments {
            let c = (p(i, k) + p(i + 1, k + 1)) * 0.5;
            if holes.iter().any(|&(x, y, r)| (c.x - x).hypot(c.y - y) < r) {
                continue;
            }
            let (a, b, cc, d) = (p(i, k), p(i + 1, k), p(i + 1, k + 1), p(i, k + 1));
            // At the centre of a full disk the inner edge has zero length: one triangle only.
            let fan = i == 0 && r_in == 0.0;
            if down {
                soup.push([a, cc, b]);
                if !fan {
                    soup.push([a, d, cc]);
                }
            } else {
                soup.push([a, b, cc]);
                if !fan {
                    soup.push([a, cc, d]);
                }
            }
        }
    }
    TriMesh::from_triangle_soup(&soup, WELD)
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
