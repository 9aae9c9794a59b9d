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

#[cfg(test)]
mod tests {
    use super::*;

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
