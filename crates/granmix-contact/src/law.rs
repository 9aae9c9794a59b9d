//! Composition of the four slots into one contact law, and the two pairwise kernels
//! [`contact_sphere_sphere`] and [`contact_sphere_wall`].
//!
//! Sign convention: the unit normal `n` points from the partner (sphere j or the wall) to
//! sphere i; forces and torques are returned for i (and the torque for j). Slot order is that of
//! LIGGGHTS: normal, cohesion, tangential, rolling.

use crate::cohesion::{self, CohesionModel};
use crate::normal::{self, NormalInput, NormalModel};
use crate::rolling::{self, RollingInput, RollingModel};
use crate::tangential::{self, TangentialInput, TangentialModel};
use crate::PairParams;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// How the relative rolling rate of a sphere against a wall is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum WallRollingRule {
    /// `ω_r = ω_i - ω_wall`: the physically right rate; a sphere co-rotating with an impeller
    /// blade feels no rolling torque.
    #[default]
    Relative,
    /// LIGGGHTS 3.8: `ω_r = (R - δ/2)/(R - δ) ω_i`; the wall's own spin is ignored.
    Liggghts,
}

/// The contact law: one model per slot plus the switches LIGGGHTS exposes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactLaw {
    /// Normal slot.
    pub normal: NormalModel,
    /// Tangential slot.
    pub tangential: TangentialModel,
    /// Rolling slot.
    pub rolling: RollingModel,
    /// Cohesion slot.
    pub cohesion: CohesionModel,
    /// LIGGGHTS `tangential_reduce`: when `true`, the cohesive force is added to the `F_n` that the
    /// Coulomb cap and the rolling limit see (as LIGGGHTS's code does, not as its doc says).
    pub tangential_reduce: bool,
    /// LIGGGHTS `limitForce`: clip attractive normal damping forces at zero.
    pub limit_force: bool,
    /// Tangential dashpot on (LIGGGHTS default) or off.
    pub tangential_damping: bool,
    /// Rolling rate against walls.
    pub wall_rolling: WallRollingRule,
}

impl ContactLaw {
    /// The paper's law: Hertz + tangential history + SJKR cohesion + EPSD2, LIGGGHTS defaults.
    pub fn paper() -> Self {
        Self {
            normal: NormalModel::Hertz,
            tangential: TangentialModel::History,
            rolling: RollingModel::Epsd2,
            cohesion: CohesionModel::Sjkr,
            tangential_reduce: false,
            limit_force: false,
            tangential_damping: true,
            wall_rolling: WallRollingRule::Relative,
        }
    }

    /// Hertz + tangential history only (frictional, no rolling resistance, no cohesion).
    pub fn hertz_mindlin() -> Self {
        Self { rolling: RollingModel::Off, cohesion: CohesionModel::Off, ..Self::paper() }
    }

    /// Frictionless, cohesionless Hertz (normal slot only).
    pub fn hertz_only() -> Self {
        Self { tangential: TangentialModel::Off, ..Self::hertz_mindlin() }
    }
}

impl Default for ContactLaw {
    fn default() -> Self {
        Self::paper()
    }
}

/// Per-contact state of the slots. Antisymmetric: seen from the other partner both vectors flip sign.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactHistory {
    /// Tangential shear displacement `ξ` [m].
    pub shear: DVec3,
    /// EPSD2 stored rolling torque `M_r` [N m].
    pub rolling_torque: DVec3,
}

impl ContactHistory {
    /// The empty state of a new contact.
    pub const ZERO: Self = Self { shear: DVec3::ZERO, rolling_torque: DVec3::ZERO };

    /// The same state seen from the other partner.
    pub fn flipped(self) -> Self {
        Self { shear: -self.shear, rolling_torque: -self.rolling_torque }
    }
}

/// Contact geometry shared by all slots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairGeometry {
    /// Unit normal from j (or the wall) to i.
    pub normal: DVec3,
    /// Overlap `δn > 0` [m].
    pub overlap: f64,
    /// Effective radius `R*` [m].
    pub effective_radius: f64,
    /// Effective mass `m*` [kg].
    pub effective_mass: f64,
    /// Lever arm from the centre of i to the contact point, `R_i - δ/2` [m].
    pub lever_i: f64,
    /// Lever arm from the centre of j, `R_j - δ/2` [m] (0 for a wall).
    pub lever_j: f64,
    /// Contact area for cohesion [m²].
    pub cohesion_area: f64,
}

/// Contact kinematics shared by all slots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairKinematics {
    /// Relative translational velocity `v_i - v_j` (for a wall, minus the wall's velocity at the contact point) [m/s].
    pub relative_velocity: DVec3,
    /// `c_i ω_i + c_j ω_j` [m/s]: the surface slip is `v_t + n × spin_term`.
    pub spin_term: DVec3,
    /// Relative rolling rate `ω_r` [rad/s].
    pub relative_omega: DVec3,
}

/// What a contact does to its two partners.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForces {
    /// Force on i [N] (j receives the opposite).
    pub force_on_i: DVec3,
    /// Torque on i [N m].
    pub torque_on_i: DVec3,
    /// Torque on j [N m] (for a wall: the torque the wall receives about the sphere centre is not
    /// meaningful; use the force and the contact point instead).
    pub torque_on_j: DVec3,
    /// Normal force of the normal slot, elastic plus damping, positive = repulsive [N].
    pub normal_force: f64,
    /// Cohesive force along the normal, negative = attractive [N].
    pub cohesion_force: f64,
}

/// Evaluates the slots in order for one touching contact and updates its history.
#[inline(always)]
pub fn evaluate_contact(
    law: &ContactLaw,
    params: &PairParams,
    geom: &PairGeometry,
    kin: &PairKinematics,
    history: &mut ContactHistory,
    dt: f64,
) -> ContactForces {
    let n = geom.normal;
    let vn = kin.relative_velocity.dot(n);
    let nin = NormalInput {
        overlap: geom.overlap,
        normal_velocity: vn,
        effective_radius: geom.effective_radius,
        effective_mass: geom.effective_mass,
    };
    let normal_out = match law.normal {
        NormalModel::Hertz => normal::hertz(params, &nin, law.limit_force, law.tangential_damping),
    };
    let cohesion_force = match law.cohesion {
        CohesionModel::Off => 0.0,
        CohesionModel::Sjkr => cohesion::sjkr_force(params.interaction.cohesion_energy_density, geom.cohesion_area),
    };
    let limit_force = if law.tangential_reduce { normal_out.force + cohesion_force } else { normal_out.force };

    let mut force = n * (normal_out.force + cohesion_force);
    let mut torque_i = DVec3::ZERO;
    let mut torque_j = DVec3::ZERO;

    match law.tangential {
        TangentialModel::Off => {}
        TangentialModel::History => {
            let vt = kin.relative_velocity - n * vn;
            let slip = vt + n.cross(kin.spin_term);
            let tin = TangentialInput {
                normal: n,
                slip_velocity: slip,
                stiffness: normal_out.tangential_stiffness,
                damping: normal_out.tangential_damping,
                friction: params.interaction.friction,
                normal_force: limit_force,
            };
            let ft = tangential::history(&tin, &mut history.shear, dt);
            force += ft;
            let nxf = n.cross(ft);
            torque_i = -geom.lever_i * nxf;
            torque_j = -geom.lever_j * nxf;
        }
    }
    match law.rolling {
        RollingModel::Off => {}
        RollingModel::Epsd2 => {
            let rin = RollingInput {
                normal: n,
                relative_omega: kin.relative_omega,
                tangential_stiffness: normal_out.tangential_stiffness,
                effective_radius: geom.effective_radius,
                rolling_friction: params.interaction.rolling_friction,
                normal_force: limit_force,
            };
            let mr = rolling::epsd2(&rin, &mut history.rolling_torque, dt);
            torque_i -= mr;
            torque_j += mr;
        }
    }
    ContactForces {
        force_on_i: force,
        torque_on_i: torque_i,
        torque_on_j: torque_j,
        normal_force: normal_out.force,
        cohesion_force,
    }
}

/// State of one sphere as the kernels see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereState {
    /// Centre [m].
    pub position: DVec3,
    /// Velocity [m/s].
    pub velocity: DVec3,
    /// Angular velocity [rad/s].
    pub omega: DVec3,
    /// Radius [m].
    pub radius: f64,
    /// Mass [kg].
    pub mass: f64,
}

/// Sphere–sphere contact. Returns `None` (and clears the history) when the spheres do not overlap.
///
/// The geometry uses one division for `1/r`, `R*` and `m*` together; [`crate::batch`] repeats
/// these operations lane by lane, so both give the same bits.
#[inline(always)]
pub fn contact_sphere_sphere(
    law: &ContactLaw,
    params: &PairParams,
    a: &SphereState,
    b: &SphereState,
    history: &mut ContactHistory,
    dt: f64,
) -> Option<ContactForces> {
    let d = a.position - b.position;
    let rsum = a.radius + b.radius;
    let r2 = d.length_squared();
    if r2 >= rsum * rsum {
        *history = ContactHistory::ZERO;
        return None;
    }
    let (geom, kin) = sphere_pair_frame(law, d, r2, a, b);
    Some(evaluate_contact(law, params, &geom, &kin, history, dt))
}

/// Contact frame of two touching spheres from their centre difference `d = x_a - x_b` and `|d|²`.
#[inline(always)]
pub(crate) fn sphere_pair_frame(
    law: &ContactLaw,
    d: DVec3,
    r2: f64,
    a: &SphereState,
    b: &SphereState,
) -> (PairGeometry, PairKinematics) {
    let (ri, rj) = (a.radius, b.radius);
    let rsum = ri + rj;
    let r = r2.sqrt();
    let msum = a.mass + b.mass;
    let inv = 1.0 / (r * rsum * msum);
    let inv_r = rsum * msum * inv;
    let n = d * inv_r;
    let overlap = rsum - r;
    let lever_i = ri - 0.5 * overlap;
    let lever_j = rj - 0.5 * overlap;
    let cohesion_area = match law.cohesion {
        CohesionModel::Off => 0.0,
        CohesionModel::Sjkr => {
            let f = (r - ri - rj) * (r + ri - rj) * (r - ri + rj) * (r + ri + rj);
            -0.25 * std::f64::consts::PI * f * inv_r * inv_r
        }
    };
    let geom = PairGeometry {
        normal: n,
        overlap,
        effective_radius: ri * rj * r * msum * inv,
        effective_mass: a.mass * b.mass * r * rsum * inv,
        lever_i,
        lever_j,
        cohesion_area,
    };
    let kin = PairKinematics {
        relative_velocity: a.velocity - b.velocity,
        spin_term: lever_i * a.omega + lever_j * b.omega,
        relative_omega: a.omega - b.omega,
    };
    (geom, kin)
}

/// The wall side of a sphere–wall contact, as found by the caller's closest-point query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallPoint {
    /// Unit normal from the wall's closest point to the sphere centre.
    pub normal: DVec3,
    /// Distance from the sphere centre to the closest point of the wall [m].
    pub distance: f64,
    /// Velocity of the wall material at the contact point, e.g. `ω × r` for a rotating tool [m/s].
    pub velocity: DVec3,
    /// Angular velocity of the wall [rad/s].
    pub omega: DVec3,
}

/// Sphere–wall contact: the same law with the wall as infinite mass and radius
/// (`m* = m_i`, `R* = R_i`). Returns `None` (and clears the history) without overlap.
#[inline(always)]
pub fn contact_sphere_wall(
    law: &ContactLaw,
    params: &PairParams,
    a: &SphereState,
    wall: &WallPoint,
    history: &mut ContactHistory,
    dt: f64,
) -> Option<ContactForces> {
    let overlap = a.radius - wall.distance;
    if overlap <= 0.0 {
        *history = ContactHistory::ZERO;
        return None;
    }
    let lever_i = a.radius - 0.5 * overlap;
    let cohesion_area = match law.cohesion {
        CohesionModel::Off => 0.0,
        CohesionModel::Sjkr => cohesion::contact_area_sphere_wall(a.radius, overlap),
    };
    let relative_omega = match law.wall_rolling {
        WallRollingRule::Relative => a.omega - wall.omega,
        WallRollingRule::Liggghts => a.omega * (lever_i / wall.distance),
    };
    let geom = PairGeometry {
        normal: wall.normal,
        overlap,
        effective_radius: a.radius,
        effective_mass: a.mass,
        lever_i,
        lever_j: 0.0,
        cohesion_area,
    };
    let kin =
        PairKinematics { relative_velocity: a.velocity - wall.velocity, spin_term: lever_i * a.omega, relative_omega };
    Some(evaluate_contact(law, params, &geom, &kin, history, dt))
}
