//! Analytic walls: infinite planes (triangle-mesh walls live in the tool crate).

use glam::DVec3;
use granmix_contact::{MaterialId, WallPoint};
use serde::{Deserialize, Serialize};

/// An infinite plane wall. Particles live on the side its normal points to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneWall {
    /// A point on the plane [m].
    pub point: DVec3,
    /// Unit normal pointing into the particle domain.
    pub normal: DVec3,
    /// Wall material.
    pub material: MaterialId,
    /// Translational velocity of the wall surface [m/s] (the plane itself does not move).
    pub velocity: DVec3,
}

impl PlaneWall {
    /// A resting plane through `point` with inward normal `normal` (normalised here).
    pub fn new(point: DVec3, normal: DVec3, material: MaterialId) -> Self {
        Self { point, normal: normal.normalize(), material, velocity: DVec3::ZERO }
    }

    /// The five or six planes of an axis-aligned box `[lo, hi]`; `lid` adds the top plane `z = hi.z`.
    pub fn box_walls(lo: DVec3, hi: DVec3, lid: bool, material: MaterialId) -> Vec<PlaneWall> {
        let mut w = vec![
            PlaneWall::new(lo, DVec3::X, material),
            PlaneWall::new(hi, -DVec3::X, material),
            PlaneWall::new(lo, DVec3::Y, material),
            PlaneWall::new(hi, -DVec3::Y, material),
            PlaneWall::new(lo, DVec3::Z, material),
        ];
        if lid {
            w.push(PlaneWall::new(hi, -DVec3::Z, material));
        }
        w
    }

    /// Signed distance of `x` from the plane [m] (positive on the particle side).
    #[inline(always)]
    pub fn distance(&self, x: DVec3) -> f64 {
        (x - self.point).dot(self.normal)
    }

    /// The wall side of a contact with a sphere centred at `x`.
    #[inline(always)]
    pub fn wall_point(&self, x: DVec3) -> WallPoint {
        WallPoint { normal: self.normal, distance: self.distance(x), velocity: self.velocity, omega: DVec3::ZERO }
    }
}
