//! How a tool moves: fixed, or rotating about an axis on a speed schedule.

use crate::SpeedSchedule;
use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

/// A tool's motion. New movers are added here without touching the mesh code.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// The tool does not move (chamber, deflector, stator).
    Fixed,
    /// Rotation about the axis through `origin` along `axis` (right-hand rule), at the speed of
    /// `schedule` (positive rpm = counter-clockwise seen from the tip of `axis`).
    Rotation {
        /// A point on the axis [m].
        origin: DVec3,
        /// Axis direction (normalised on use).
        axis: DVec3,
        /// Speed schedule.
        schedule: SpeedSchedule,
    },
}

/// Pose and velocity of a tool at one instant: `x_world = rotation · (x_body - origin) + origin`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation from body to world frame.
    pub rotation: DMat3,
    /// Fixed point of the rotation [m].
    pub origin: DVec3,
    /// Angular velocity [rad/s].
    pub omega: DVec3,
    /// Rotation angle [rad].
    pub angle: f64,
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose { rotation: DMat3::IDENTITY, origin: DVec3::ZERO, omega: DVec3::ZERO, angle: 0.0 };

    /// Body-frame point → world frame.
    #[inline]
    pub fn to_world(&self, x: DVec3) -> DVec3 {
        self.rotation * (x - self.origin) + self.origin
    }

    /// World-frame point → body frame.
    #[inline]
    pub fn to_body(&self, x: DVec3) -> DVec3 {
        self.rotation.transpose() * (x - self.origin) + self.origin
    }

    /// Body-frame direction → world frame.
    #[inline]
    pub fn dir_to_world(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }

    /// Velocity of the tool's material at world point `x` [m/s]: `ω × (x - origin)`.
    #[inline]
    pub fn velocity_at(&self, x: DVec3) -> DVec3 {
        self.omega.cross(x - self.origin)
    }
}

impl Motion {
    /// Pose at time `t` [s]. The angle is the exact integral of the schedule, so the pose does
    /// not drift with the number of steps.
    pub fn pose(&self, t: f64) -> Pose {
        match self {
            Motion::Fixed => Pose::IDENTITY,
            Motion::Rotation { origin, axis, schedule } => {
                let a = axis.normalize();
                let angle = schedule.angle(t);
                Pose {
                    rotation: DMat3::from_quat(DQuat::from_axis_angle(a, angle)),
                    origin: *origin,
                    omega: a * schedule.omega(t),
                    angle,
                }
            }
        }
    }

    /// The same motion started `t0` [s] later: a rotation rests until `t0` and then follows
    /// its schedule as from time 0 ([`SpeedSchedule::delayed`]); a fixed tool stays fixed.
    pub fn delayed(&self, t0: f64) -> Result<Motion, crate::ScheduleError> {
        Ok(match self {
            Motion::Fixed => Motion::Fixed,
            Motion::Rotation { origin, axis, schedule } => {
                Motion::Rotation { origin: *origin, axis: *axis, schedule: schedule.delayed(t0)? }
            }
        })
    }

    /// Speed at time `t` [rpm] (0 for a fixed tool).
    pub fn rpm(&self, t: f64) -> f64 {
        match self {
            Motion::Fixed => 0.0,
            Motion::Rotation { schedule, .. } => schedule.rpm(t),
        }
    }

    /// Axis through `origin` for torque reporting (`z` for a fixed tool).
    pub fn axis(&self) -> (DVec3, DVec3) {
        match self {
            Motion::Fixed => (DVec3::ZERO, DVec3::Z),
            Motion::Rotation { origin, axis, .. } => (*origin, axis.normalize()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_pose_and_wall_velocity() {
        let m = Motion::Rotation {
            origin: DVec3::new(1.0, 0.0, 0.0),
            axis: DVec3::Z,
            schedule: SpeedSchedule::constant(60.0),
        };
        let p = m.pose(0.25); // a quarter turn
        let x = p.to_world(DVec3::new(2.0, 0.0, 0.5));
        assert!((x - DVec3::new(1.0, 1.0, 0.5)).length() < 1e-12);
        assert!((p.to_body(x) - DVec3::new(2.0, 0.0, 0.5)).length() < 1e-12);
        let v = p.velocity_at(x);
        assert!((v - DVec3::new(-2.0 * std::f64::consts::PI, 0.0, 0.0)).length() < 1e-12);
    }
}
