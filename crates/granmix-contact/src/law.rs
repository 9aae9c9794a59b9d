//! Composition of the four slots into one contact law, and the two pairwise kernels
//! [`contact_sphere_sphere`] and [`contact_sphere_wall`].
//!
//! The composition [`evaluate_contact`] and the pair frame are written once over a lane type
//! ([`crate::lane`]): the scalar kernels here and the four-lane kernel of [`crate::batch`] run
//! the same slot models.
//!
//! Sign convention: the unit normal `n` points from the partner (sphere j or the wall) to
//! sphere i; forces and torques are returned for i (and the torque for j). Slot order is that of
//! LIGGGHTS: normal, cohesion, tangential, rolling.

use crate::cohesion::{self, CohesionModel};
use crate::lane::{Lane, Vec3Lane};
use crate::normal::{self, NormalInput, NormalModel};
use crate::rolling::{self, RollingInput, RollingModel};
use crate::tangential::{self, TangentialInput, TangentialModel};
use crate::{PairCoefficients, PairParams};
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

impl WallRollingRule {
    /// Each rule by the name a scenario gives it (`contact_law.wall_rolling`).
    pub const NAMES: [(&'static str, WallRollingRule); 2] =
        [("relative", WallRollingRule::Relative), ("liggghts", WallRollingRule::Liggghts)];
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

/// Per-contact state of the slots, one contact's (`V = DVec3`) or one per lane
/// ([`crate::lane::V4`]). Antisymmetric: seen from the other partner both vectors flip sign.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ContactHistory<V = DVec3> {
    /// Tangential shear displacement `ξ` [m].
    pub shear: V,
    /// EPSD2 stored rolling torque `M_r` [N m].
    pub rolling_torque: V,
}

impl ContactHistory {
    /// The empty state of a new contact.
    pub const ZERO: Self = Self { shear: DVec3::ZERO, rolling_torque: DVec3::ZERO };

    /// The same state seen from the other partner.
    pub fn flipped(self) -> Self {
        Self { shear: -self.shear, rolling_torque: -self.rolling_torque }
    }
}

/// Contact geometry shared by all slots, on lanes ([`crate::lane`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairGeometry<L: Lane = f64> {
    /// Unit normal from j (or the wall) to i.
    pub normal: L::Vec3,
    /// Overlap `δn > 0` [m].
    pub overlap: L,
    /// Effective radius `R*` [m].
    pub effective_radius: L,
    /// Effective mass `m*` [kg].
    pub effective_mass: L,
    /// Lever arm from the centre of i to the contact point, `R_i - δ/2` [m].
    pub lever_i: L,
    /// Lever arm from the centre of j, `R_j - δ/2` [m] (0 for a wall).
    pub lever_j: L,
    /// Contact area for cohesion [m²].
    pub cohesion_area: L,
}

/// Contact kinematics shared by all slots, on lanes ([`crate::lane`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairKinematics<L: Lane = f64> {
    /// Relative translational velocity `v_i - v_j` (for a wall, minus the wall's velocity at the contact point) [m/s].
    pub relative_velocity: L::Vec3,
    /// `c_i ω_i + c_j ω_j` [m/s]: the surface slip is `v_t + n × spin_term`.
    pub spin_term: L::Vec3,
    /// Relative rolling rate `ω_r` [rad/s].
    pub relative_omega: L::Vec3,
}

/// What a contact does to its two partners, on lanes ([`crate::lane`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForces<L: Lane = f64> {
    /// Force on i [N] (j receives the opposite).
    pub force_on_i: L::Vec3,
    /// Torque on i [N m].
    pub torque_on_i: L::Vec3,
    /// Torque on j [N m] (for a wall: the torque the wall receives about the sphere centre is not
    /// meaningful; use the force and the contact point instead).
    pub torque_on_j: L::Vec3,
    /// Normal force of the normal slot, elastic plus damping, positive = repulsive [N].
    pub normal_force: L,
    /// Cohesive force along the normal, negative = attractive [N].
    pub cohesion_force: L,
}

/// Evaluates the slots in order for one touching contact (or one per lane) and updates its
/// history. `params` is [`PairParams::coefficients`] for one contact.
#[inline(always)]
pub fn evaluate_contact<L: Lane>(
    law: &ContactLaw,
    params: &PairCoefficients<L>,
    geom: &PairGeometry<L>,
    kin: &PairKinematics<L>,
    history: &mut ContactHistory<L::Vec3>,
    dt: f64,
) -> ContactForces<L> {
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
        CohesionModel::Off => L::splat(0.0),
        CohesionModel::Sjkr => cohesion::sjkr_force(params.cohesion_energy_density, geom.cohesion_area),
    };
    let limit_force = if law.tangential_reduce { normal_out.force + cohesion_force } else { normal_out.force };

    let mut force = n.scale(normal_out.force + cohesion_force);
    let mut torque_i = L::Vec3::ZERO;
    let mut torque_j = L::Vec3::ZERO;

    match law.tangential {
        TangentialModel::Off => {}
        TangentialModel::History => {
            let vt = kin.relative_velocity - n.scale(vn);
            let slip = vt + n.cross(kin.spin_term);
            let tin = TangentialInput {
                normal: n,
                slip_velocity: slip,
                stiffness: normal_out.tangential_stiffness,
                damping: normal_out.tangential_damping,
                friction: params.friction,
                normal_force: limit_force,
            };
            let ft = tangential::mindlin(&tin, &mut history.shear, dt);
            force = force + ft;
            let nxf = n.cross(ft);
            torque_i = nxf.scale(-geom.lever_i);
            torque_j = nxf.scale(-geom.lever_j);
        }
    }
    match law.rolling {
        RollingModel::Off => {}
        RollingModel::Epsd2 | RollingModel::Epsd2Unprojected => {
            let rin = RollingInput {
                normal: n,
                relative_omega: kin.relative_omega,
                tangential_stiffness: normal_out.tangential_stiffness,
                effective_radius: geom.effective_radius,
                rolling_friction: params.rolling_friction,
                normal_force: limit_force,
            };
            let mr = if law.rolling == RollingModel::Epsd2 {
                rolling::epsd2(&rin, &mut history.rolling_torque, dt)
            } else {
                rolling::epsd2_unprojected(&rin, &mut history.rolling_torque, dt)
            };
            torque_i = torque_i - mr;
            torque_j = torque_j + mr;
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
/// The geometry uses one division for `1/r`, `R*` and `m*` together.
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
    let pair = SpherePair {
        d,
        r2,
        radius_i: a.radius,
        radius_j: b.radius,
        mass_i: a.mass,
        mass_j: b.mass,
        velocity_i: a.velocity,
        velocity_j: b.velocity,
        omega_i: a.omega,
        omega_j: b.omega,
    };
    let (geom, kin) = sphere_pair_frame(law, &pair);
    Some(evaluate_contact(law, &params.coefficients(), &geom, &kin, history, dt))
}

/// Two touching spheres (or one pair per lane) as the pair frame needs them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SpherePair<L: Lane> {
    /// `x_i - x_j` [m].
    pub d: L::Vec3,
    /// `|x_i - x_j|²` [m²].
    pub r2: L,
    /// Radius of i [m].
    pub radius_i: L,
    /// Radius of j [m].
    pub radius_j: L,
    /// Mass of i [kg].
    pub mass_i: L,
    /// Mass of j [kg].
    pub mass_j: L,
    /// Velocity of i [m/s].
    pub velocity_i: L::Vec3,
    /// Velocity of j [m/s].
    pub velocity_j: L::Vec3,
    /// Angular velocity of i [rad/s].
    pub omega_i: L::Vec3,
    /// Angular velocity of j [rad/s].
    pub omega_j: L::Vec3,
}

/// Contact frame of two touching spheres.
#[inline(always)]
pub(crate) fn sphere_pair_frame<L: Lane>(law: &ContactLaw, p: &SpherePair<L>) -> (PairGeometry<L>, PairKinematics<L>) {
    let (ri, rj) = (p.radius_i, p.radius_j);
    let rsum = ri + rj;
    let r = p.r2.sqrt();
    let msum = p.mass_i + p.mass_j;
    let inv = L::splat(1.0) / (r * rsum * msum);
    let inv_r = rsum * msum * inv;
    let n = p.d.scale(inv_r);
    let overlap = rsum - r;
    let half = L::splat(0.5);
    let lever_i = ri - half * overlap;
    let lever_j = rj - half * overlap;
    let cohesion_area = match law.cohesion {
        CohesionModel::Off => L::splat(0.0),
        CohesionModel::Sjkr => cohesion::contact_area_sphere_sphere(r, inv_r, ri, rj),
    };
    let geom = PairGeometry {
        normal: n,
        overlap,
        effective_radius: ri * rj * r * msum * inv,
        effective_mass: p.mass_i * p.mass_j * r * rsum * inv,
        lever_i,
        lever_j,
        cohesion_area,
    };
    let kin = PairKinematics {
        relative_velocity: p.velocity_i - p.velocity_j,
        spin_term: p.omega_i.scale(lever_i) + p.omega_j.scale(lever_j),
        relative_omega: p.omega_i - p.omega_j,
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
    Some(evaluate_contact(law, &params.coefficients(), &geom, &kin, history, dt))
}
