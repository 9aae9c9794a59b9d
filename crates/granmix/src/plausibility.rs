//! Plausibility checks of a scenario before any particle moves: each part against the vessel
//! (size, unit, orientation), the stirrer's tip speed, the run's name as a directory name, and the
//! stated limits of cost. [`crate::scenario::Scenario::plan`] calls them; each returns the
//! message the user reads, with what to do.
//!
//! The limits are stated here once; `docs/validation.md` ("Bad input") lists them.

use crate::io::stl::LengthUnit;
use crate::scenario::{MixerGeometry, VesselSource};
use crate::tool::TriMesh;
use glam::DVec3;

/// Highest blade tip speed a scenario may ask for without raising `limits.max_tip_speed` [m/s].
/// High-shear granulators run their impellers at up to about 15 m/s; the paper's paddle at
/// 400 rpm runs at 4.6 m/s. Above this the parcels' impact speeds leave the range in which the
/// Rayleigh-time step resolves a contact.
pub const MAX_TIP_SPEED: f64 = 20.0;

/// Largest parcel diameter as a fraction of the chamber's bottom diameter [-]: a bed a few
/// parcels across has no mixing degree to speak of.
pub const MAX_PARCEL_FRACTION: f64 = 0.1;

/// Largest time step a scenario may force, as a fraction of the Rayleigh time [-]: twice the
/// rule's 0.2. Above it contacts are not resolved at all and parcels are shot out of the vessel.
pub const MAX_FORCED_RAYLEIGH_FRACTION: f64 = 0.4;

/// Most parcels a scenario may ask for without raising `limits.max_parcels` [-]: the paper's
/// largest fill, 4 kg at 50 % API and s = 6, is 1.5·10⁸ parcels (a cluster's work); a
/// coarse-graining factor far below the paper's is refused.
pub const MAX_PARCELS: usize = 200_000_000;

/// Most time steps a run may take [-] (10¹⁰ steps are months of wall time for any fill).
pub const MAX_STEPS: f64 = 1e10;

/// Estimated frame output above which `granmix check` warns [bytes].
pub const DISK_WARNING_BYTES: f64 = 20e9;

/// Checks that `name` can be a directory under `runs/`: not empty, no path separators, no `.` or
/// `..`, no control characters.
pub fn run_name(name: &str) -> Result<(), String> {
    let fix = "the name becomes the run directory under `runs/`: use letters, digits, spaces, `-` and `_`";
    if name.trim().is_empty() {
        return Err(format!("the name is empty; {fix}"));
    }
    if let Some(c) = name.chars().find(|c| *c == '/' || *c == '\\') {
        return Err(format!("{name:?} holds the path separator `{c}`; {fix}"));
    }
    if name == "." || name == ".." || name.contains("..") {
        return Err(format!("{name:?} holds `..`, which leaves `runs/`; {fix}"));
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return Err(format!("{name:?} holds the control character {:?}; {fix}", c));
    }
    Ok(())
}

/// Largest distance of a vertex from the z axis [m].
pub fn radial_extent(mesh: &TriMesh) -> f64 {
    mesh.vertices.iter().map(|v| v.truncate().length()).fold(0.0, f64::max)
}

/// Smallest horizontal clearance of the mesh's vertices from the generated chamber and cone wall
/// [m] (negative: a vertex outside the wall), ignoring vertices above the chamber (a shaft
/// through the top cover). The inside of chamber and cone is convex, so the clearance of a
/// triangle is smallest at a vertex.
pub fn wall_clearance(mesh: &TriMesh, g: &MixerGeometry) -> f64 {
    mesh.vertices
        .iter()
        .map(|v| match g.wall_radius_within(v.z) {
            Some(r) => r - v.truncate().length(),
            None if v.z > g.upper().z => g.top_radius() - v.truncate().length(),
            None => -(g.lower().z - v.z),
        })
        .fold(f64::INFINITY, f64::min)
}

/// " Is the file in cm? Set `unit: cm`." when another unit makes a part that is `ratio` times
/// the size it should have (read in `unit`) fit; empty when none does.
pub fn unit_hint(ratio: f64, unit: LengthUnit) -> String {
    let fits = |u: LengthUnit| ratio * u.metres() / unit.metres();
    [LengthUnit::M, LengthUnit::Cm, LengthUnit::Mm]
        .into_iter()
        .filter(|&u| u != unit && (0.15..=1.0).contains(&fits(u)))
        .min_by(|a, b| (1.0 - fits(*a)).abs().total_cmp(&(1.0 - fits(*b)).abs()))
        .map_or(String::new(), |u| format!(" Is the file in {u}? Set `unit: {u}`."))
}

/// Checks that a solid part (stirrer or fixed part) lies inside the generated chamber and cone:
/// a part that reaches through the wall, or a stirrer far smaller than the vessel, is reported
/// with its size, the vessel's, and the unit that would make it fit.
pub fn solid_in_chamber(
    mesh: &TriMesh,
    stirrer: bool,
    unit: Option<LengthUnit>,
    g: &MixerGeometry,
) -> Result<(), String> {
    let reach = radial_extent(mesh);
    let (lo, hi) = mesh.bounding_box();
    let hint = |ratio: f64| unit.map_or(String::new(), |u| unit_hint(ratio, u));
    let vessel = match g.source {
        VesselSource::Generated => format!(
            "the chamber (scale {}) is {:.1} mm in radius at the top, {:.1} mm at the bottom and {:.1} mm tall above a \
             {:.1} mm cone",
            g.scale,
            g.top_radius() * 1e3,
            g.floor_radius * 1e3,
            g.upper().z * 1e3,
            -g.lower().z * 1e3
        ),
        VesselSource::Meshes => format!(
            "the vessel of `mixer.vessel` is {:.1} mm in radius at its widest, {:.1} mm at its floor and spans z = \
             {:.1} to {:.1} mm",
            g.max_radius() * 1e3,
            g.floor_radius * 1e3,
            g.lower().z * 1e3,
            g.upper().z * 1e3
        ),
    };
    let read = unit.map_or(String::new(), |u| format!(" (read in {u})"));
    if wall_clearance(mesh, g) < 0.0 {
        return Err(format!(
            "the part reaches {:.1} mm from the axis and spans z = {:.1} to {:.1} mm{read}, but {vessel}: it cuts through \
             the vessel wall.{}",
            reach * 1e3,
            lo.z * 1e3,
            hi.z * 1e3,
            hint(reach / g.top_radius())
        ));
    }
    if stirrer && reach < 0.25 * g.floor_radius {
        return Err(format!(
            "the stirrer reaches only {:.2} mm from the axis{read}, but {vessel}: it is far too small to stir it.{}",
            reach * 1e3,
            hint(reach / g.top_radius())
        ));
    }
    Ok(())
}

/// How far the normals of an open vessel part point towards `centre` (the inside of the vessel,
/// where the powder is): the area-weighted mean of `-n · (c - centre) / |c - centre|` over its
/// triangles, from -1 (every normal points out) to 1 (every normal points in).
pub fn inwardness(mesh: &TriMesh, centre: DVec3) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        let n = mesh.area_normal(t);
        let d = (a + b + c) / 3.0 - centre;
        if d.length() > 0.0 {
            sum -= n.dot(d) / d.length();
            area += n.length();
        }
    }
    if area > 0.0 {
        sum / area
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tool::mixer;

    #[test]
    fn names_that_leave_runs_are_refused() {
        for bad in ["", "  ", "../x", "a/b", "a\\b", "..", ".", "x..y", "tab\there"] {
            assert!(run_name(bad).is_err(), "{bad:?}");
        }
        for good in ["mixer", "paddle 400 rpm", "ci-0123abcd", "Mischer_ä"] {
            assert!(run_name(good).is_ok(), "{good:?}");
        }
    }

    #[test]
    fn every_generated_solid_fits_the_generated_chamber_at_every_scale() {
        for scale in [0.2, 1.0, 5.0] {
            let g = MixerGeometry::generated(scale);
            for (m, stirrer) in [
                (mixer::paddle(), true),
                (mixer::modified_paddle(), true),
                (mixer::rotor(), true),
                (mixer::spiral(), true),
                (mixer::stator(), false),
                (mixer::deflector_u(), false),
                (mixer::deflector_curved(), false),
                (mixer::deflector_fork(), false),
            ] {
                solid_in_chamber(&m.scaled(scale), stirrer, None, &g).unwrap();
            }
        }
    }

    #[test]
    fn generated_vessel_parts_face_the_powder() {
        let parts = [mixer::chamber(), mixer::top_cover(), mixer::bottom_cone(), mixer::outlet_plate()];
        let g = MixerGeometry::generated(1.0);
        let centre = (g.lower() + g.upper()) / 2.0;
        for p in &parts {
            assert!(inwardness(p, centre) > 0.2, "{}", inwardness(p, centre));
            assert!(inwardness(&p.flipped(), centre) < -0.2);
        }
    }

    #[test]
    fn the_unit_hint_finds_the_unit_that_fits() {
        assert_eq!(unit_hint(10.0, LengthUnit::Cm), " Is the file in mm? Set `unit: mm`.");
        assert_eq!(unit_hint(1000.0, LengthUnit::M), " Is the file in mm? Set `unit: mm`.");
        assert_eq!(unit_hint(0.1, LengthUnit::Mm), " Is the file in cm? Set `unit: cm`.");
        assert_eq!(unit_hint(1.5, LengthUnit::Mm), "");
    }
}
