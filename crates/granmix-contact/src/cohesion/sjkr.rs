//! Simplified JKR cohesion (SJKR): an attraction `k_c A` over the contact area `A` (after
//! K. L. Johnson, K. Kendall, A. D. Roberts, "Surface energy and the contact of elastic solids",
//! Proc. R. Soc. Lond. A 324 (1971) 301; as LIGGGHTS `cohesion_model_sjkr.h`).
//!
//! The force acts only while the surfaces overlap; `k_c` is the "cohesion energy density"
//! [J/m³]. For small overlaps `A ≈ 2π R* δ`, so `F ≈ 2π k_c R* δ`.

use crate::lane::Lane;

/// Area [m²] of the circle in which two sphere surfaces of radii `ri`, `rj` [m] at centre distance `r` [m]
/// intersect: `A = -π/4 (r-Ri-Rj)(r+Ri-Rj)(r-Ri+Rj)(r+Ri+Rj) / r²`, with `inv_r = 1/r` [1/m] as
/// the caller has it.
#[inline(always)]
pub fn contact_area_sphere_sphere<L: Lane>(r: L, inv_r: L, ri: L, rj: L) -> L {
    let f = (r - ri - rj) * (r + ri - rj) * (r - ri + rj) * (r + ri + rj);
    L::splat(-0.25 * std::f64::consts::PI) * f * inv_r * inv_r
}

/// Area [m²] of the cap cut from a sphere of radius `radius` [m] by a wall at overlap `overlap` [m]:
/// `A = π (R² - (R-δ)²)`.
#[inline(always)]
pub fn contact_area_sphere_wall<L: Lane>(radius: L, overlap: L) -> L {
    let r = radius - overlap;
    L::splat(std::f64::consts::PI) * (radius * radius - r * r)
}

/// SJKR cohesive force along the contact normal [N]: `-k_c A` (negative = attractive).
#[inline(always)]
pub fn sjkr_force<L: Lane>(cohesion_energy_density: L, area: L) -> L {
    -cohesion_energy_density * area
}

/// Overlap [m] at which a resting SJKR contact settles: the smallest `δ` where the Hertz
/// repulsion `4/3 E* √R* δ^{3/2}` [N] catches up with the attraction `k_c A(δ)` (exact lens or
/// cap area), searched up to the smaller radius. `None` when the attraction wins at every
/// overlap up to there: the parcels would sink into each other.
///
/// `e_star` [Pa] is the pair's effective modulus, `k_c` [J/m³] its cohesion energy density,
/// `ri` [m] the sphere's radius and `rj` [m] the other sphere's, `None` for a flat wall. Small
/// overlaps give `δ_eq ≈ (3π k_c / (2E*))² R*`; the exact areas grow slower than `2π R* δ`, so
/// the true overlap is smaller.
pub fn resting_overlap(e_star: f64, k_c: f64, ri: f64, rj: Option<f64>) -> Option<f64> {
    let r_star = rj.map_or(ri, |rj| ri * rj / (ri + rj));
    let limit = rj.map_or(ri, |rj| ri.min(rj));
    let net = |d: f64| {
        let area = match rj {
            Some(rj) => {
                let r = ri + rj - d;
                contact_area_sphere_sphere(r, 1.0 / r, ri, rj)
            }
            None => contact_area_sphere_wall(ri, d),
        };
        4.0 / 3.0 * e_star * r_star.sqrt() * d.powf(1.5) - k_c * area
    };
    const STEPS: usize = 2000;
    let mut lo = 0.0;
    for k in 1..=STEPS {
        let d = limit * k as f64 / STEPS as f64;
        if net(d) >= 0.0 {
            let mut hi = d;
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if net(mid) >= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        lo = d;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resting_overlap_balances_hertz_and_sjkr() {
        use std::f64::consts::PI;
        let e_star = 1.429e7;
        // k_c for a cohesion number Co = 3π k_c / (2E*).
        let k_c = |co: f64| co * 2.0 * e_star / (3.0 * PI);
        let r = 1.26e-3;
        // Weak cohesion: the small-overlap law δ = Co² R*.
        let d = resting_overlap(e_star, k_c(0.05), r, Some(r)).unwrap();
        assert!((d / (0.0025 * 0.5 * r) - 1.0).abs() < 0.02, "δ/R* = {}", d / (0.5 * r));
        // Two equal spheres at Co = 1: √(2x)/Co = 1 − x/4 with x = δ/R gives x = 0.40.
        let x = resting_overlap(e_star, k_c(1.0), r, Some(r)).unwrap() / r;
        assert!((2.0 * x).sqrt() - (1.0 - x / 4.0) < 1e-9 && (x - 0.40).abs() < 0.01, "x = {x}");
        // A sphere on a wall at Co = 1.15: (2/Co)√x = 2 − x gives 0.63 R (measured 0.14–0.16 R at
        // Co = 0.4, 0.63 R at 1.15 in the runs of docs/physics.md §3).
        let x = resting_overlap(e_star, k_c(1.15), r, None).unwrap() / r;
        assert!((x - 0.63).abs() < 0.01, "x = {x}");
        // Bond-preserving cohesion at s = 60: no balance inside the sphere.
        assert_eq!(resting_overlap(e_star, k_c(3.96), r, Some(r)), None);
        assert_eq!(resting_overlap(e_star, k_c(11.9), r, None), None);
    }

    #[test]
    fn lens_area_matches_circle_of_intersection() {
        // Radius a of the intersection circle from plane geometry.
        let (ri, rj, r) = (1.0e-3, 0.5e-3, 1.4e-3);
        let x = (r * r - rj * rj + ri * ri) / (2.0 * r);
        let a2 = ri * ri - x * x;
        let area = contact_area_sphere_sphere(r, 1.0 / r, ri, rj);
        assert!((area - std::f64::consts::PI * a2).abs() / area < 1e-12);
        // small overlap limit 2π R* δ
        let d = 1e-8;
        let reff = ri * rj / (ri + rj);
        let small = contact_area_sphere_sphere(ri + rj - d, 1.0 / (ri + rj - d), ri, rj);
        assert!((small / (2.0 * std::f64::consts::PI * reff * d) - 1.0).abs() < 1e-4);
    }

    #[test]
    fn wall_area_is_cap_base() {
        let a = contact_area_sphere_wall(1e-3, 1e-4);
        assert!((a - std::f64::consts::PI * (2.0 * 1e-3 * 1e-4 - 1e-8)).abs() < 1e-20);
    }
}
