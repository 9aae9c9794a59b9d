//! The mixer of the study, generated procedurally: a conical stainless-steel chamber with a top
//! cover (two feed inlets) and a conical bottom cover whose outlet plate is removed at
//! discharge; four stirrers (paddle PA, modified paddle MPA, rotor–stator RS with its stator,
//! spiral SP) and three deflectors (U-shape, curved, fork) mounted at the upper section.
//!
//! The paper gives no drawings, so the dimensions are designed here (see `docs/geometry.md`):
//! the chamber holds 6.18 L above its bottom cone and 6.53 L in all, so 4 kg of SpheroLac 100 at
//! its bulk density of 758 kg/m³ (5.28 L) nearly fills it (81 %) and 2 kg (2.64 L) fills it about
//! half (40 %), as the paper reports, and the paper's 4 kg at 50 % API (6.46 L) still fits.
//! Lengths in metres; the stirrer axis is z through the origin; z = 0 is the top of the bottom
//! cone. Vessel parts have normals towards the powder, solids (stirrers, stator, deflectors)
//! outward normals.

use crate::shapes::{cover_with_holes, oriented_box, revolve, sweep};
use crate::TriMesh;
use glam::{DMat3, DVec2, DVec3};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

/// Chamber radius at its bottom (z = 0) [m].
pub const CHAMBER_BOTTOM_RADIUS: f64 = 0.080;
/// Chamber radius at its top [m].
pub const CHAMBER_TOP_RADIUS: f64 = 0.122;
/// Chamber height [m].
pub const CHAMBER_HEIGHT: f64 = 0.190;
/// Depth of the bottom discharge cone [m].
pub const CONE_DEPTH: f64 = 0.040;
/// Outlet radius [m].
pub const OUTLET_RADIUS: f64 = 0.020;
/// Feed inlet radius [m] and distance of the two inlets from the axis [m].
pub const INLET: (f64, f64) = (0.015, 0.060);
/// Shaft radius [m].
pub const SHAFT_RADIUS: f64 = 0.006;
/// Smallest gap between a stirrer blade and the chamber wall [m].
pub const BLADE_WALL_CLEARANCE: f64 = 0.012;

/// Facets around the vessel.
const SEGMENTS: usize = 96;

/// Chamber wall radius at height `z` [m].
pub fn wall_radius(z: f64) -> f64 {
    CHAMBER_BOTTOM_RADIUS + (CHAMBER_TOP_RADIUS - CHAMBER_BOTTOM_RADIUS) * z / CHAMBER_HEIGHT
}

/// Volume of the conical chamber above z = 0 [m³].
pub fn chamber_volume() -> f64 {
    let (r, rr, h) = (CHAMBER_BOTTOM_RADIUS, CHAMBER_TOP_RADIUS, CHAMBER_HEIGHT);
    PI * h / 3.0 * (r * r + r * rr + rr * rr)
}

/// Volume of the bottom cone [m³].
pub fn cone_volume() -> f64 {
    let (r, rr, h) = (OUTLET_RADIUS, CHAMBER_BOTTOM_RADIUS, CONE_DEPTH);
    PI * h / 3.0 * (r * r + r * rr + rr * rr)
}

/// Height of a bed of volume `v` [m³] filled from the outlet plate up, measured from z = 0 [m]
/// (negative inside the bottom cone).
pub fn fill_height(v: f64) -> f64 {
    let (mut lo, mut hi) = (-CONE_DEPTH, CHAMBER_HEIGHT);
    let vol = |z: f64| {
        if z <= 0.0 {
            let rz = OUTLET_RADIUS + (CHAMBER_BOTTOM_RADIUS - OUTLET_RADIUS) * (z + CONE_DEPTH) / CONE_DEPTH;
            PI * (z + CONE_DEPTH) / 3.0 * (OUTLET_RADIUS.powi(2) + OUTLET_RADIUS * rz + rz * rz)
        } else {
            let r1 = wall_radius(z);
            cone_volume() + PI * z / 3.0 * (CHAMBER_BOTTOM_RADIUS.powi(2) + CHAMBER_BOTTOM_RADIUS * r1 + r1 * r1)
        }
    };
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if vol(mid) < v {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The conical chamber wall, open at both ends, normals inward.
pub fn chamber() -> TriMesh {
    let rings = 9;
    let profile: Vec<(f64, f64)> = (0..=rings)
        .map(|k| (wall_radius(CHAMBER_HEIGHT * k as f64 / rings as f64), CHAMBER_HEIGHT * k as f64 / rings as f64))
        .collect();
    revolve(&profile, SEGMENTS)
}

/// The top cover with the two feed inlets and the shaft passage, normals down.
pub fn top_cover() -> TriMesh {
    let holes = [(INLET.1, 0.0, INLET.0), (-INLET.1, 0.0, INLET.0)];
    cover_with_holes(CHAMBER_HEIGHT, SHAFT_RADIUS + 0.002, CHAMBER_TOP_RADIUS, 14, SEGMENTS, &holes, true)
}

/// Caps closing the two feed inlets (the feeders' outlets), normals down; a run puts them in place
/// once filling is over, so that powder thrown up by the stirrer cannot leave through the inlets.
pub fn inlet_caps() -> TriMesh {
    let mut m = TriMesh::default();
    for side in [1.0, -1.0] {
        let mut cap = cover_with_holes(CHAMBER_HEIGHT, 0.0, INLET.0 + 0.004, 3, 24, &[], true);
        for v in &mut cap.vertices {
            v.x += side * INLET.1;
        }
        m.append(&cap);
    }
    m
}

/// The conical bottom cover (discharge cone) down to the outlet, normals inward.
pub fn bottom_cone() -> TriMesh {
    let rings = 4;
    let profile: Vec<(f64, f64)> = (0..=rings)
        .map(|k| {
            let f = k as f64 / rings as f64;
            (OUTLET_RADIUS + (CHAMBER_BOTTOM_RADIUS - OUTLET_RADIUS) * f, -CONE_DEPTH + CONE_DEPTH * f)
        })
        .collect();
    revolve(&profile, SEGMENTS)
}

/// The outlet plate closing the bottom cone; removed to discharge. Normal up.
pub fn outlet_plate() -> TriMesh {
    cover_with_holes(-CONE_DEPTH, 0.0, OUTLET_RADIUS, 3, 24, &[], false)
}

/// The shaft common to all stirrers, from inside the bottom cone to above the cover.
fn shaft() -> TriMesh {
    let n = 16;
    let profile: Vec<DVec2> = (0..n).map(|k| DVec2::from_angle(TAU * k as f64 / n as f64) * SHAFT_RADIUS).collect();
    sweep(
        &profile,
        &[
            (DVec3::new(0.0, 0.0, -0.025), DVec3::X, DVec3::Y),
            (DVec3::new(0.0, 0.0, CHAMBER_HEIGHT + 0.02), DVec3::X, DVec3::Y),
        ],
    )
}

/// A flat blade: radial from `r0` to `r1` at angle `phi` about z, centred at height `z`,
/// `height` tall and `thickness` thick, pitched by `pitch` about its radial axis.
fn blade(phi: f64, r0: f64, r1: f64, z: f64, height: f64, thickness: f64, pitch: f64) -> TriMesh {
    let rot = DMat3::from_rotation_z(phi) * DMat3::from_rotation_x(pitch);
    let centre = DMat3::from_rotation_z(phi) * DVec3::new(0.5 * (r0 + r1), 0.0, 0.0) + DVec3::Z * z;
    oriented_box(centre, DVec3::new(0.5 * (r1 - r0), 0.5 * thickness, 0.5 * height), rot)
}

/// Paddle stirrer (PA): two pitched blades near the bottom and two at 90° higher up.
pub fn paddle() -> TriMesh {
    let mut m = shaft();
    for k in 0..2 {
        let phi = PI * k as f64;
        m.append(&blade(phi, SHAFT_RADIUS - 0.002, wall_radius(0.015) - 0.012, 0.015, 0.020, 0.004, FRAC_PI_4));
        m.append(&blade(
            phi + FRAC_PI_2,
            SHAFT_RADIUS - 0.002,
            wall_radius(0.065) - 0.012,
            0.065,
            0.020,
            0.004,
            FRAC_PI_4,
        ));
    }
    m
}

/// Modified paddle (MPA): the same levels, each arm bent by 30° half-way out (the sharp-angled
/// arms of the paper's design).
pub fn modified_paddle() -> TriMesh {
    let mut m = shaft();
    for k in 0..2 {
        for (level, z, phi0) in [(0, 0.015, 0.0), (1, 0.065, FRAC_PI_2)] {
            let _ = level;
            let phi = phi0 + PI * k as f64;
            let r_end = wall_radius(z) - 0.012;
            let r_mid = 0.5 * r_end;
            m.append(&blade(phi, SHAFT_RADIUS - 0.002, r_mid + 0.002, z, 0.020, 0.004, FRAC_PI_4));
            // Outer segment, swept back by 30° from the kink.
            let kink = DMat3::from_rotation_z(phi) * DVec3::new(r_mid, 0.0, 0.0);
            let dir = phi - PI / 6.0;
            let len = r_end - r_mid;
            let rot = DMat3::from_rotation_z(dir) * DMat3::from_rotation_x(FRAC_PI_4);
            let centre = kink + DMat3::from_rotation_z(dir) * DVec3::new(0.5 * len, 0.0, 0.0) + DVec3::Z * z;
            m.append(&oriented_box(centre, DVec3::new(0.5 * len + 0.001, 0.002, 0.010), rot));
        }
    }
    m
}

/// Rotor of the rotor–stator stirrer (RS): six vertical radial blades near the bottom.
pub fn rotor() -> TriMesh {
    let mut m = shaft();
    for k in 0..6 {
        m.append(&blade(TAU * k as f64 / 6.0, SHAFT_RADIUS - 0.002, 0.055, 0.025, 0.030, 0.004, 0.0));
    }
    m
}

/// Stator of the rotor–stator stirrer (fixed): twelve vertical plates on a ring outside the rotor.
pub fn stator() -> TriMesh {
    let mut m = TriMesh::default();
    for k in 0..12 {
        let phi = TAU * (k as f64 + 0.5) / 12.0;
        m.append(&blade(phi, 0.062, 0.072, 0.025, 0.036, 0.004, 0.0));
    }
    // Three struts from the upper plates to the wall, which hold the ring.
    for k in 0..3 {
        let phi = TAU * (k as f64 + 0.5) / 3.0;
        m.append(&blade(phi, 0.071, wall_radius(0.036) - 0.001, 0.040, 0.006, 0.004, 0.0));
    }
    m
}

/// Spiral stirrer (SP): a helical ribbon (mean radius 70 mm, 14 mm wide, 4 mm thick, pitch
/// 80 mm) from 10 mm to 150 mm, on two arms at its ends.
pub fn spiral() -> TriMesh {
    let mut m = shaft();
    // The ribbon starts 22 mm up so that its 14 mm height stays clear of the bottom cone by more than
    // the 12 mm every stirrer keeps from the walls (a lower start jammed coarse parcels).
    let (z0, z1, pitch, r): (f64, f64, f64, f64) = (0.022, 0.150, 0.080, 0.070);
    let turns = (z1 - z0) / pitch;
    let n = (turns * 48.0) as usize;
    let profile =
        [DVec2::new(-0.007, -0.002), DVec2::new(0.007, -0.002), DVec2::new(0.007, 0.002), DVec2::new(-0.007, 0.002)];
    let frames: Vec<(DVec3, DVec3, DVec3)> = (0..=n)
        .map(|k| {
            let s = k as f64 / n as f64;
            let a = TAU * turns * s;
            let rr = r.min(wall_radius(z0 + (z1 - z0) * s) - 0.016);
            let o = DVec3::new(rr * a.cos(), rr * a.sin(), z0 + (z1 - z0) * s);
            let radial = DVec3::new(a.cos(), a.sin(), 0.0);
            let tangent = DVec3::new(-a.sin() * TAU * turns * rr, a.cos() * TAU * turns * rr, z1 - z0).normalize();
            let v = tangent.cross(radial).normalize();
            (o, radial, v)
        })
        .collect();
    m.append(&sweep(&profile, &frames));
    for (z, a) in [(z0, 0.0), (z1, TAU * turns)] {
        m.append(&blade(a, SHAFT_RADIUS - 0.002, r - 0.004, z, 0.010, 0.004, 0.0));
    }
    m
}

/// Deflector plates sit at the upper section, from the wall towards the axis, sloping down so
/// that powder thrown up the wall is sent back to the centre.
const DEFLECTOR_Z: f64 = 0.140;

/// Outer radius of a deflector plate `half_width` [m] wide that clears the round wall.
fn deflector_reach(half_width: f64) -> f64 {
    (wall_radius(DEFLECTOR_Z).powi(2) - (half_width + 0.004).powi(2)).sqrt() - 0.006
}

/// U-shape deflector: a channel open towards the axis (base plate plus two side walls).
pub fn deflector_u() -> TriMesh {
    let r_out = deflector_reach(0.022);
    let (r_in, half_w) = (0.045, 0.022);
    let slope = DMat3::from_rotation_y(-0.35);
    let mut m = TriMesh::default();
    let centre = DVec3::new(0.5 * (r_in + r_out), 0.0, DEFLECTOR_Z);
    let len = r_out - r_in;
    m.append(&oriented_box(centre, DVec3::new(0.5 * len, half_w, 0.002), slope));
    for s in [-1.0, 1.0] {
        let c = centre + slope * DVec3::new(0.0, s * (half_w - 0.002), 0.010);
        m.append(&oriented_box(c, DVec3::new(0.5 * len - 0.001, 0.002, 0.010), slope));
    }
    m
}

/// Curved deflector: a plate bent along an arc from the wall towards the axis.
pub fn deflector_curved() -> TriMesh {
    let r_out = deflector_reach(0.020);
    let profile =
        [DVec2::new(-0.020, -0.002), DVec2::new(0.020, -0.002), DVec2::new(0.020, 0.002), DVec2::new(-0.020, 0.002)];
    let n = 16;
    let frames: Vec<(DVec3, DVec3, DVec3)> = (0..=n)
        .map(|k| {
            // Arc in the x–z plane from the wall (x = r_out) down and in to x = 0.045.
            let s = k as f64 / n as f64;
            let a = 0.9 * s;
            let rad = 0.060;
            let o = DVec3::new(r_out - rad * a.sin(), 0.0, DEFLECTOR_Z + 0.02 - rad * (1.0 - a.cos()));
            let tangent = DVec3::new(-a.cos(), 0.0, -a.sin());
            (o, DVec3::Y, tangent.cross(DVec3::Y).normalize())
        })
        .collect();
    sweep(&profile, &frames)
}

/// Fork deflector: a root plate at the wall with three prongs pointing at the axis, to split
/// agglomerates of cohesive powder.
pub fn deflector_fork() -> TriMesh {
    let r_out = deflector_reach(0.024);
    let slope = DMat3::from_rotation_y(-0.35);
    let mut m = TriMesh::default();
    let root = 0.020;
    m.append(&oriented_box(
        DVec3::new(r_out - 0.5 * root, 0.0, DEFLECTOR_Z),
        DVec3::new(0.5 * root, 0.024, 0.002),
        slope,
    ));
    for k in [-1.0, 0.0, 1.0] {
        let len = 0.045;
        let c =
            DVec3::new(r_out - root - 0.5 * len + 0.001, k * 0.018, DEFLECTOR_Z) + slope * DVec3::new(0.0, 0.0, 0.0);
        m.append(&oriented_box(c + DVec3::new(0.0, 0.0, 0.5 * len * 0.35), DVec3::new(0.5 * len, 0.003, 0.002), slope));
    }
    m
}

/// Every generated part: `(file stem, mesh, must be closed, description)`.
pub fn all_parts() -> Vec<(&'static str, TriMesh, bool, &'static str)> {
    vec![
        ("chamber", chamber(), false, "conical chamber wall"),
        ("top_cover", top_cover(), false, "top cover with two feed inlets"),
        ("bottom_cone", bottom_cone(), false, "conical bottom cover"),
        ("outlet_plate", outlet_plate(), false, "outlet plate (removed at discharge)"),
        ("stirrer_pa", paddle(), true, "paddle stirrer (PA)"),
        ("stirrer_mpa", modified_paddle(), true, "modified paddle stirrer (MPA)"),
        ("stirrer_rs_rotor", rotor(), true, "rotor-stator stirrer (RS): rotor"),
        ("stirrer_rs_stator", stator(), true, "rotor-stator stirrer (RS): stator (fixed)"),
        ("stirrer_sp", spiral(), true, "spiral stirrer (SP)"),
        ("deflector_u", deflector_u(), true, "U-shape deflector"),
        ("deflector_curved", deflector_curved(), true, "curved deflector"),
        ("deflector_fork", deflector_fork(), true, "fork deflector"),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check_mesh;

    #[test]
    fn chamber_is_sized_for_the_papers_fill_masses() {
        let bulk = 758.0;
        let v = chamber_volume() + cone_volume();
        let v4 = 4.0 / bulk;
        let v2 = 2.0 / bulk;
        assert!(v4 / v > 0.8 && v4 / v < 0.95, "4 kg fills {:.0} %", 100.0 * v4 / v);
        assert!(v2 / v > 0.4 && v2 / v < 0.5, "2 kg fills {:.0} %", 100.0 * v2 / v);
        assert!(fill_height(v4) > 0.75 * CHAMBER_HEIGHT);
        // The mesh volume agrees with the formula (96 facets).
        let closed = {
            let mut m = chamber();
            m.append(&cover_with_holes(0.0, 0.0, CHAMBER_BOTTOM_RADIUS, 4, SEGMENTS, &[], false));
            m.append(&cover_with_holes(CHAMBER_HEIGHT, 0.0, CHAMBER_TOP_RADIUS, 4, SEGMENTS, &[], true));
            m
        };
        assert!(((-closed.signed_volume()) / chamber_volume() - 1.0).abs() < 2e-3);
    }

    #[test]
    fn every_part_passes_the_load_checks() {
        for (name, mesh, closed, _) in all_parts() {
            let issues = check_mesh(&mesh, closed);
            assert!(issues.is_empty(), "{name}: {:?}", &issues[..issues.len().min(3)]);
            if closed {
                assert!(mesh.signed_volume() > 0.0, "{name}: solids have outward normals");
            }
            for v in &mesh.vertices {
                let inside = v.truncate().length() <= wall_radius(v.z.clamp(0.0, CHAMBER_HEIGHT)) + 1e-9 || v.z < 0.0;
                assert!(
                    inside && v.z >= -CONE_DEPTH - 0.03 && v.z <= CHAMBER_HEIGHT + 0.03,
                    "{name}: {v:?} outside the chamber"
                );
            }
        }
    }
}
