//! Closest point of a triangle to a point, with the feature (face, edge, vertex) it lies on.

use glam::DVec3;

/// The feature of a triangle `(a, b, c)` on which a closest point lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Feature {
    /// Interior of the face.
    Face,
    /// Edge between local vertices `(k, (k + 1) % 3)`: 0 = ab, 1 = bc, 2 = ca.
    Edge(u8),
    /// Local vertex 0, 1 or 2.
    Vertex(u8),
}

/// Closest point on triangle `(a, b, c)` to `p` and its feature, by the Voronoi regions of the
/// triangle (Ericson, *Real-Time Collision Detection*, §5.1.5).
pub fn closest_point_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + v * ab, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + w * ac, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + w * (c - b), Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Feature::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_are_classified() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let (q, f) = closest_point_triangle(DVec3::new(0.2, 0.2, 1.0), a, b, c);
        assert!((q - DVec3::new(0.2, 0.2, 0.0)).length() < 1e-15 && f == Feature::Face);
        assert_eq!(closest_point_triangle(DVec3::new(-1.0, -1.0, 0.5), a, b, c).1, Feature::Vertex(0));
        assert_eq!(closest_point_triangle(DVec3::new(2.0, -0.1, 0.0), a, b, c).1, Feature::Vertex(1));
        assert_eq!(
            closest_point_triangle(DVec3::new(0.5, -1.0, 0.0), a, b, c),
            (DVec3::new(0.5, 0.0, 0.0), Feature::Edge(0))
        );
        assert_eq!(
            closest_point_triangle(DVec3::new(1.0, 1.0, 0.3), a, b, c),
            (DVec3::new(0.5, 0.5, 0.0), Feature::Edge(1))
        );
        assert_eq!(
            closest_point_triangle(DVec3::new(-0.5, 0.5, 0.0), a, b, c),
            (DVec3::new(0.0, 0.5, 0.0), Feature::Edge(2))
        );
    }

    #[test]
    fn matches_brute_force_sampling() {
        let (a, b, c) = (DVec3::new(0.1, 0.0, 0.2), DVec3::new(1.0, 0.3, 0.0), DVec3::new(0.2, 0.9, 0.4));
        let mut s = 1u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.0
        };
        for _ in 0..200 {
            let p = DVec3::new(rnd(), rnd(), rnd());
            let (q, _) = closest_point_triangle(p, a, b, c);
            let mut best = f64::INFINITY;
            for i in 0..=100 {
                for j in 0..=(100 - i) {
                    let (u, v) = (i as f64 / 100.0, j as f64 / 100.0);
                    best = best.min((a + (b - a) * u + (c - a) * v - p).length());
                }
            }
            let d = (q - p).length();
            assert!(d <= best + 1e-12 && d >= best - 0.02, "{d} vs {best}");
        }
    }

    /// parry's projection, which the contact search does not use because it is slower, finds the
    /// same feature and the same point to rounding, away from the region borders and on them.
    #[test]
    fn agrees_with_parry() {
        use crate::parry::closest_point_triangle_parry;
        let (a, b, c) = (DVec3::new(0.1, 0.0, 0.2), DVec3::new(1.0, 0.3, 0.0), DVec3::new(0.2, 0.9, 0.4));
        let mut s = 3u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.0
        };
        let mut seen = std::collections::HashSet::new();
        for _ in 0..20_000 {
            let p = DVec3::new(rnd(), rnd(), rnd());
            let (q, f) = closest_point_triangle(p, a, b, c);
            let (qp, fp) = closest_point_triangle_parry(p, a, b, c);
            assert_eq!(f, fp, "at {p:?}");
            assert!((q - qp).length() < 1e-14, "at {p:?}: {q:?} vs {qp:?}");
            seen.insert(f);
        }
        assert_eq!(seen.len(), 7, "every region is visited: {seen:?}");
        // On the borders (the corners, the edges' midpoints, the centroid, offset along the
        // normal) both put the point on the same spot; the feature may differ only in which of
        // two coinciding answers is reported.
        let n = (b - a).cross(c - a).normalize();
        for base in [a, b, c, (a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0, (a + b + c) / 3.0] {
            for h in [0.0, 0.5, -0.5] {
                let p = base + h * n;
                let (q, _) = closest_point_triangle(p, a, b, c);
                let (qp, _) = closest_point_triangle_parry(p, a, b, c);
                assert!((q - qp).length() < 1e-14, "at {p:?}: {q:?} vs {qp:?}");
            }
        }
    }
}
