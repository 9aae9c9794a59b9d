//! The vessel's bounding geometry, as the run driver and the analysis need it: the box holding
//! its inside, the wall's radius at each height, where powder enters and where it leaves.
//!
//! The generated conical chamber has it in closed form ([`MixerGeometry::generated`]); a vessel
//! of STL parts of any shape has it measured from its meshes ([`MixerGeometry::from_meshes`]).

use crate::tool::{mixer, TriMesh};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Where the vessel's geometry comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum VesselSource {
    /// The generated conical chamber of `docs/geometry.md`, scaled.
    Generated,
    /// Measured from the vessel's meshes.
    Meshes,
}

/// A feed inlet: a vertical column of `radius` [m] centred at (`x`, `y`) [m] under the top of
/// the vessel, through which parcels fall in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inlet {
    /// Centre, x [m].
    pub x: f64,
    /// Centre, y [m].
    pub y: f64,
    /// Radius [m].
    pub radius: f64,
}

/// The outlet at the vessel's bottom, through which it discharges.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Outlet {
    /// Radius [m].
    pub radius: f64,
    /// Height of the opening [m].
    pub z: f64,
}

/// The dimensions of the vessel that the run driver and the analysis need [m].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixerGeometry {
    /// Where the dimensions come from.
    pub source: VesselSource,
    /// Geometric scale λ of the generated parts against the paper-sized chamber [-].
    pub scale: f64,
    /// Lower and upper corner of the box holding the vessel's inside [m].
    pub bounds: (DVec3, DVec3),
    /// The wall's distance from the z axis at heights from the bottom up: `(z, r)` [m], linear in
    /// between and held beyond the ends. For a vessel that is not round, `r` is the largest
    /// distance of its wall from the axis at that height.
    pub wall_profile: Vec<(f64, f64)>,
    /// Radius of the wall at the floor the bed rests on [m]: the generated chamber's at the top
    /// of its bottom cone (z = 0), a meshed vessel's at its lowest height.
    pub floor_radius: f64,
    /// The feed inlets; for a meshed vessel, one column over its whole cross-section.
    pub inlets: Vec<Inlet>,
    /// The outlet, where the vessel has one that opens.
    pub outlet: Option<Outlet>,
    /// Volume of the vessel's inside [m³].
    pub capacity: f64,
}

/// Height of the column under a vessel's top through which parcels fall in, at scale 1 [m].
const FEED_COLUMN: f64 = 0.100;

impl MixerGeometry {
    /// The generated chamber scaled by `scale`.
    pub fn generated(scale: f64) -> Self {
        let (top, bottom) = (mixer::CHAMBER_TOP_RADIUS * scale, mixer::CHAMBER_BOTTOM_RADIUS * scale);
        let (height, cone) = (mixer::CHAMBER_HEIGHT * scale, mixer::CONE_DEPTH * scale);
        let outlet = mixer::OUTLET_RADIUS * scale;
        let (inlet_radius, offset) = (mixer::INLET.0 * scale, mixer::INLET.1 * scale);
        Self {
            source: VesselSource::Generated,
            scale,
            bounds: (DVec3::new(-top, -top, -cone), DVec3::new(top, top, height)),
            wall_profile: vec![(-cone, outlet), (0.0, bottom), (height, top)],
            floor_radius: bottom,
            inlets: vec![
                Inlet { x: offset, y: 0.0, radius: inlet_radius },
                Inlet { x: -offset, y: 0.0, radius: inlet_radius },
            ],
            outlet: Some(Outlet { radius: outlet, z: -cone }),
            capacity: (mixer::chamber_volume() + mixer::cone_volume()) * scale.powi(3),
        }
    }

    /// The geometry of a vessel made of `parts` (meshes [m], facing the powder): the box of
    /// their vertices, the wall profile measured on 64 horizontal sections, the capacity
    /// integrated over that profile, and one feed column over the cross-section under the top.
    /// Fails when the parts hold no wall (no triangle spans a height).
    pub fn from_meshes(parts: &[TriMesh], scale: f64) -> Result<Self, String> {
        let (lo, hi) = parts
            .iter()
            .map(TriMesh::bounding_box)
            .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(a, b), (c, d)| {
                (a.min(c), b.max(d))
            });
        if !(lo.is_finite() && hi.is_finite()) || hi.z - lo.z <= 0.0 {
            return Err("the vessel parts hold no vertices spanning a height: give the vessel's wall".into());
        }
        const SECTIONS: usize = 64;
        let span = hi.z - lo.z;
        let mut profile: Vec<(f64, Option<f64>)> = (0..=SECTIONS)
            .map(|k| {
                // The end sections lie just inside, off a flat bottom or lid.
                let z = lo.z + span * (k as f64 / SECTIONS as f64).clamp(1e-6, 1.0 - 1e-6);
                (z, section_radius(parts, z))
            })
            .collect();
        if profile.iter().all(|p| p.1.is_none()) {
            return Err(format!(
                "no triangle of the vessel parts crosses a height between z = {:.1} and {:.1} mm: the parts are flat; \
                 give the vessel's side wall",
                lo.z * 1e3,
                hi.z * 1e3
            ));
        }
        // Sections without a wall (a gap between parts) take their nearest neighbours' radius.
        let known: Vec<(f64, f64)> = profile.iter().filter_map(|&(z, r)| r.map(|r| (z, r))).collect();
        for p in &mut profile {
            if p.1.is_none() {
                p.1 = Some(interpolate(&known, p.0));
            }
        }
        let wall_profile: Vec<(f64, f64)> = profile.into_iter().map(|(z, r)| (z, r.unwrap_or(0.0))).collect();
        let capacity = wall_profile
            .windows(2)
            .map(|w| {
                let ((z0, r0), (z1, r1)) = (w[0], w[1]);
                std::f64::consts::PI / 3.0 * (z1 - z0) * (r0 * r0 + r0 * r1 + r1 * r1)
            })
            .sum();
        let mut g = Self {
            source: VesselSource::Meshes,
            scale,
            bounds: (lo, hi),
            floor_radius: wall_profile[0].1,
            wall_profile,
            inlets: Vec::new(),
            outlet: None,
            capacity,
        };
        // One feed column over the cross-section: as wide as the wall is narrowest along it.
        let bottom = g.feed_top(0.0) - g.feed_column();
        let narrowest =
            g.wall_profile.iter().filter(|(z, _)| *z >= bottom).map(|p| p.1).fold(g.wall_radius(bottom), f64::min);
        g.inlets = vec![Inlet { x: 0.0, y: 0.0, radius: 0.9 * narrowest }];
        Ok(g)
    }

    /// Radius of the vessel's wall at height `z` [m]: linear between the profile's heights, held
    /// beyond its ends.
    pub fn wall_radius(&self, z: f64) -> f64 {
        interpolate(&self.wall_profile, z)
    }

    /// Radius of the wall at height `z` [m], `None` above or below the vessel.
    pub fn wall_radius_within(&self, z: f64) -> Option<f64> {
        let (lo, hi) = (self.wall_profile[0].0, self.wall_profile[self.wall_profile.len() - 1].0);
        (lo..=hi).contains(&z).then(|| self.wall_radius(z))
    }

    /// Radius of the wall at the vessel's top [m].
    pub fn top_radius(&self) -> f64 {
        self.wall_profile[self.wall_profile.len() - 1].1
    }

    /// Largest distance of the wall from the axis [m].
    pub fn max_radius(&self) -> f64 {
        self.wall_profile.iter().map(|p| p.1).fold(0.0, f64::max)
    }

    /// Lower corner of the box holding the vessel's inside [m].
    pub fn lower(&self) -> DVec3 {
        self.bounds.0
    }

    /// Upper corner of the box holding the vessel's inside [m].
    pub fn upper(&self) -> DVec3 {
        self.bounds.1
    }

    /// Height from the vessel's lowest point to its top [m].
    pub fn depth(&self) -> f64 {
        self.bounds.1.z - self.bounds.0.z
    }

    /// Height of the feed column's top for parcels of radius up to `r_max` [m].
    pub fn feed_top(&self, r_max: f64) -> f64 {
        self.bounds.1.z - r_max - 0.5e-3
    }

    /// Height of the feed column [m]: 100 mm at the generated chamber's scale 1, at most a
    /// quarter of a meshed vessel's depth (so that it stays above the bed).
    pub fn feed_column(&self) -> f64 {
        match self.source {
            VesselSource::Generated => FEED_COLUMN * self.scale,
            VesselSource::Meshes => (FEED_COLUMN * self.scale).min(0.25 * self.depth()),
        }
    }
}

/// Piecewise-linear `(x, y)` table at `x`, held beyond the ends.
fn interpolate(table: &[(f64, f64)], x: f64) -> f64 {
    let k = table.partition_point(|p| p.0 <= x);
    if k == 0 {
        return table[0].1;
    }
    if k == table.len() {
        return table[k - 1].1;
    }
    let ((x0, y0), (x1, y1)) = (table[k - 1], table[k]);
    y0 + (y1 - y0) * ((x - x0) / (x1 - x0))
}

/// Largest distance from the z axis of the points where the parts' triangles cross height `z`
/// [m], or `None` where none does.
fn section_radius(parts: &[TriMesh], z: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    for m in parts {
        for t in 0..m.triangles.len() {
            let c = m.corners(t);
            for (a, b) in [(c[0], c[1]), (c[1], c[2]), (c[2], c[0])] {
                if (a.z - z) * (b.z - z) < 0.0 || (a.z == z && b.z != z) {
                    let p = a + (b - a) * ((z - a.z) / (b.z - a.z));
                    let r = p.truncate().length();
                    best = Some(best.map_or(r, |q: f64| q.max(r)));
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generated_profile_is_the_cone_and_the_chamber() {
        let g = MixerGeometry::generated(1.0);
        let (top, bottom) = (mixer::CHAMBER_TOP_RADIUS, mixer::CHAMBER_BOTTOM_RADIUS);
        let h = mixer::CHAMBER_HEIGHT;
        // Bit for bit the closed form the run driver used before the profile.
        for z in [0.0, 0.25 * h, 0.5 * h, 0.99 * h] {
            assert_eq!(g.wall_radius(z), bottom + (top - bottom) * (z / h), "{z}");
        }
        assert_eq!(g.wall_radius(2.0 * h), top);
        let (cone, outlet) = (mixer::CONE_DEPTH, mixer::OUTLET_RADIUS);
        for z in [-cone, -0.5 * cone, -0.1 * cone, -2.0 * cone] {
            let closed = outlet + (bottom - outlet) * ((z + cone) / cone).max(0.0);
            assert_eq!(g.wall_radius(z), closed, "{z}");
        }
        assert_eq!(g.wall_radius_within(h * 1.01), None);
        assert_eq!(g.wall_radius_within(-cone * 1.01), None);
    }

    #[test]
    fn a_meshed_cone_gives_back_its_radii_and_volume() {
        // The generated chamber and bottom cone as meshes: the measured profile, box and capacity
        // match the closed form within the facets' chord error.
        let parts = [mixer::chamber(), mixer::bottom_cone(), mixer::top_cover()];
        let m = MixerGeometry::from_meshes(&parts, 1.0).unwrap();
        let g = MixerGeometry::generated(1.0);
        assert_eq!(m.source, VesselSource::Meshes);
        for z in [-0.5 * mixer::CONE_DEPTH, 0.1 * mixer::CHAMBER_HEIGHT, 0.9 * mixer::CHAMBER_HEIGHT] {
            let (a, b) = (m.wall_radius(z), g.wall_radius(z));
            assert!((a / b - 1.0).abs() < 0.01, "z = {z}: {a} vs {b}");
        }
        assert!((m.upper().z - g.upper().z).abs() < 1e-9);
        assert!((m.capacity / g.capacity - 1.0).abs() < 0.02, "{} vs {}", m.capacity, g.capacity);
        assert_eq!(m.inlets.len(), 1);
        assert!(m.inlets[0].radius < m.top_radius());
    }

    #[test]
    fn flat_parts_are_refused() {
        let lid = mixer::outlet_plate();
        assert!(MixerGeometry::from_meshes(&[lid], 1.0).is_err());
        assert!(MixerGeometry::from_meshes(&[], 1.0).is_err());
    }
}
