//! The sphere–sphere contact law evaluated on four contacts at once.
//!
//! [`contact_sphere_sphere_x4`] performs, lane by lane, exactly the floating-point operations of
//! [`crate::contact_sphere_sphere`] in the same order (IEEE arithmetic is exact per lane and no
//! fused multiply-add is used), so its results are bit-identical to the scalar kernel's; the test
//! below checks this on random contacts. The lane arrays are plain `[f64; 4]`, which the compiler
//! turns into SSE2 or AVX instructions; the branches of the Coulomb cap and the rolling limit
//! become lane selects.

use crate::cohesion::CohesionModel;
use crate::rolling::RollingModel;
use crate::tangential::TangentialModel;
use crate::{ContactLaw, PairParams};

/// Number of contacts evaluated together.
pub const LANES: usize = 4;

/// Four `f64` lanes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct F4(pub [f64; LANES]);

impl std::ops::Add for F4 {
    type Output = F4;
    #[inline(always)]
    fn add(self, o: F4) -> F4 {
        F4(std::array::from_fn(|l| self.0[l] + o.0[l]))
    }
}
impl std::ops::Sub for F4 {
    type Output = F4;
    #[inline(always)]
    fn sub(self, o: F4) -> F4 {
        F4(std::array::from_fn(|l| self.0[l] - o.0[l]))
    }
}
impl std::ops::Mul for F4 {
    type Output = F4;
    #[inline(always)]
    fn mul(self, o: F4) -> F4 {
        F4(std::array::from_fn(|l| self.0[l] * o.0[l]))
    }
}
impl std::ops::Div for F4 {
    type Output = F4;
    #[inline(always)]
    fn div(self, o: F4) -> F4 {
        F4(std::array::from_fn(|l| self.0[l] / o.0[l]))
    }
}
impl std::ops::Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(std::array::from_fn(|l| -self.0[l]))
    }
}

impl F4 {
    /// All lanes equal to `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> F4 {
        F4([x; LANES])
    }
    /// Lane-wise square root.
    #[inline(always)]
    pub fn sqrt(self) -> F4 {
        F4(std::array::from_fn(|l| self.0[l].sqrt()))
    }
    /// Lane-wise absolute value.
    #[inline(always)]
    pub fn abs(self) -> F4 {
        F4(std::array::from_fn(|l| self.0[l].abs()))
    }
    /// Lane-wise `self > o`.
    #[inline(always)]
    pub fn gt(self, o: F4) -> [bool; LANES] {
        std::array::from_fn(|l| self.0[l] > o.0[l])
    }
    /// Lane-wise `self < o`.
    #[inline(always)]
    pub fn lt(self, o: F4) -> [bool; LANES] {
        std::array::from_fn(|l| self.0[l] < o.0[l])
    }
    /// `if mask { a } else { b }`, lane-wise.
    #[inline(always)]
    pub fn select(mask: [bool; LANES], a: F4, b: F4) -> F4 {
        F4(std::array::from_fn(|l| if mask[l] { a.0[l] } else { b.0[l] }))
    }
}

/// Four 3-vectors, one per lane (structure of arrays).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct V4 {
    /// x components.
    pub x: F4,
    /// y components.
    pub y: F4,
    /// z components.
    pub z: F4,
}

impl std::ops::Add for V4 {
    type Output = V4;
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
}
impl std::ops::Sub for V4 {
    type Output = V4;
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
}
impl std::ops::Neg for V4 {
    type Output = V4;
    #[inline(always)]
    fn neg(self) -> V4 {
        V4 { x: -self.x, y: -self.y, z: -self.z }
    }
}

impl V4 {
    /// `self * s`, component-wise (as `DVec3 * f64`).
    #[inline(always)]
    pub fn scale(self, s: F4) -> V4 {
        V4 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    /// `s * self` (as `f64 * DVec3`; the same bits as [`V4::scale`]).
    #[inline(always)]
    pub fn scaled_by(self, s: F4) -> V4 {
        V4 { x: s * self.x, y: s * self.y, z: s * self.z }
    }
    /// `self / s`, component-wise.
    #[inline(always)]
    pub fn div_lanes(self, s: F4) -> V4 {
        V4 { x: self.x / s, y: self.y / s, z: self.z / s }
    }
    /// Dot product in glam's order `(x·x + y·y) + z·z`.
    #[inline(always)]
    pub fn dot(self, o: V4) -> F4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product in glam's order.
    #[inline(always)]
    pub fn cross(self, o: V4) -> V4 {
        V4 { x: self.y * o.z - o.y * self.z, y: self.z * o.x - o.z * self.x, z: self.x * o.y - o.x * self.y }
    }
    /// Lane-wise select.
    #[inline(always)]
    pub fn select(mask: [bool; LANES], a: V4, b: V4) -> V4 {
        V4 { x: F4::select(mask, a.x, b.x), y: F4::select(mask, a.y, b.y), z: F4::select(mask, a.z, b.z) }
    }
    /// Writes lane `l` of each component.
    #[inline(always)]
    pub fn set(&mut self, l: usize, v: [f64; 3]) {
        self.x.0[l] = v[0];
        self.y.0[l] = v[1];
        self.z.0[l] = v[2];
    }
    /// Lane `l` as `[x, y, z]`.
    #[inline(always)]
    pub fn get(&self, l: usize) -> [f64; 3] {
        [self.x.0[l], self.y.0[l], self.z.0[l]]
    }
}

/// Four touching sphere pairs, laid out lane by lane. Lanes not in use must hold a copy of a used
/// lane (their results are ignored).
#[derive(Debug, Clone, Copy, Default)]
pub struct SpherePairBatch {
    /// `x_i - x_j` [m].
    pub d: V4,
    /// `|x_i - x_j|²` [m²].
    pub r2: F4,
    /// Radii [m].
    pub radius_i: F4,
    /// Radii [m].
    pub radius_j: F4,
    /// Masses [kg].
    pub mass_i: F4,
    /// Masses [kg].
    pub mass_j: F4,
    /// Velocities [m/s].
    pub velocity_i: V4,
    /// Velocities [m/s].
    pub velocity_j: V4,
    /// Angular velocities [rad/s].
    pub omega_i: V4,
    /// Angular velocities [rad/s].
    pub omega_j: V4,
    /// `E*` [Pa].
    pub effective_youngs_modulus: F4,
    /// `G*` [Pa].
    pub effective_shear_modulus: F4,
    /// `-2 sqrt(5/6) β`.
    pub damping_prefactor: F4,
    /// `sqrt(4 G*/E*)`.
    pub tangential_damping_ratio: F4,
    /// `μ`.
    pub friction: F4,
    /// `μ_r`.
    pub rolling_friction: F4,
    /// `k_c` [J/m³].
    pub cohesion_energy_density: F4,
    /// Shear history `ξ` [m], updated in place.
    pub shear: V4,
    /// Rolling history `M_r` [N m], updated in place.
    pub rolling_torque: V4,
}

impl SpherePairBatch {
    /// Copies the pair parameters into lane `l`.
    #[inline(always)]
    pub fn set_params(&mut self, l: usize, p: &PairParams) {
        self.effective_youngs_modulus.0[l] = p.effective_youngs_modulus;
        self.effective_shear_modulus.0[l] = p.effective_shear_modulus;
        self.damping_prefactor.0[l] = p.damping_prefactor;
        self.tangential_damping_ratio.0[l] = p.tangential_damping_ratio;
        self.friction.0[l] = p.interaction.friction;
        self.rolling_friction.0[l] = p.interaction.rolling_friction;
        self.cohesion_energy_density.0[l] = p.interaction.cohesion_energy_density;
    }

    /// Copies lane `from` into every lane from `first` on (padding of a partial batch).
    pub fn pad_from(&mut self, from: usize, first: usize) {
        fn p4(v: &mut F4, from: usize, first: usize) {
            for l in first..LANES {
                v.0[l] = v.0[from];
            }
        }
        fn pv(v: &mut V4, from: usize, first: usize) {
            p4(&mut v.x, from, first);
            p4(&mut v.y, from, first);
            p4(&mut v.z, from, first);
        }
        pv(&mut self.d, from, first);
        p4(&mut self.r2, from, first);
        p4(&mut self.radius_i, from, first);
        p4(&mut self.radius_j, from, first);
        p4(&mut self.mass_i, from, first);
        p4(&mut self.mass_j, from, first);
        pv(&mut self.velocity_i, from, first);
        pv(&mut self.velocity_j, from, first);
        pv(&mut self.omega_i, from, first);
        pv(&mut self.omega_j, from, first);
        p4(&mut self.effective_youngs_modulus, from, first);
        p4(&mut self.effective_shear_modulus, from, first);
        p4(&mut self.damping_prefactor, from, first);
        p4(&mut self.tangential_damping_ratio, from, first);
        p4(&mut self.friction, from, first);
        p4(&mut self.rolling_friction, from, first);
        p4(&mut self.cohesion_energy_density, from, first);
        pv(&mut self.shear, from, first);
        pv(&mut self.rolling_torque, from, first);
    }
}

/// Forces and torques of four contacts.
#[derive(Debug, Clone, Copy, Default)]
pub struct ForcesX4 {
    /// Force on i [N].
    pub force_on_i: V4,
    /// Torque on i [N m].
    pub torque_on_i: V4,
    /// Torque on j [N m].
    pub torque_on_j: V4,
}

/// Evaluates four touching sphere–sphere contacts (`r2 < (R_i + R_j)²` in every lane) and updates
/// their histories in `batch`. Bit-identical, lane by lane, to [`crate::contact_sphere_sphere`].
#[inline(always)]
pub fn contact_sphere_sphere_x4(law: &ContactLaw, batch: &mut SpherePairBatch, dt: f64) -> ForcesX4 {
    let b = &*batch;
    let (ri, rj) = (b.radius_i, b.radius_j);
    // Geometry (law::sphere_pair_frame).
    let rsum = ri + rj;
    let r = b.r2.sqrt();
    let msum = b.mass_i + b.mass_j;
    let inv = F4::splat(1.0) / (r * rsum * msum);
    let inv_r = rsum * msum * inv;
    let n = b.d.scale(inv_r);
    let overlap = rsum - r;
    let half = F4::splat(0.5);
    let lever_i = ri - half * overlap;
    let lever_j = rj - half * overlap;
    let area = match law.cohesion {
        CohesionModel::Off => F4::splat(0.0),
        CohesionModel::Sjkr => {
            let f = (r - ri - rj) * (r + ri - rj) * (r - ri + rj) * (r + ri + rj);
            F4::splat(-0.25 * std::f64::consts::PI) * f * inv_r * inv_r
        }
    };
    let r_eff = ri * rj * r * msum * inv;
    let m_eff = b.mass_i * b.mass_j * r * rsum * inv;
    let rel_v = b.velocity_i - b.velocity_j;
    let spin = b.omega_i.scaled_by(lever_i) + b.omega_j.scaled_by(lever_j);
    let rel_w = b.omega_i - b.omega_j;

    // Normal slot (normal::hertz).
    let vn = rel_v.dot(n);
    let sqrt_rd = (r_eff * overlap).sqrt();
    let sn = F4::splat(2.0) * b.effective_youngs_modulus * sqrt_rd;
    let st = F4::splat(8.0) * b.effective_shear_modulus * sqrt_rd;
    let kn = F4::splat(4.0 / 3.0) * b.effective_youngs_modulus * sqrt_rd;
    let gamma_n = b.damping_prefactor * (sn * m_eff).sqrt();
    let gamma_t = if law.tangential_damping { gamma_n * b.tangential_damping_ratio } else { F4::splat(0.0) };
    let elastic = kn * overlap;
    let mut fnorm = elastic - gamma_n * vn;
    if law.limit_force {
        fnorm = F4::select(fnorm.lt(F4::splat(0.0)), F4::splat(0.0), fnorm);
    }
    // Cohesion slot.
    let fcoh = match law.cohesion {
        CohesionModel::Off => F4::splat(0.0),
        CohesionModel::Sjkr => -b.cohesion_energy_density * area,
    };
    let fn_limit = if law.tangential_reduce { fnorm + fcoh } else { fnorm };
    let mut force = n.scale(fnorm + fcoh);
    let mut torque_i = V4::default();
    let mut torque_j = V4::default();

    // Tangential slot (tangential::history).
    let mut shear = b.shear;
    if let TangentialModel::History = law.tangential {
        let vt = rel_v - n.scale(vn);
        let slip = vt + n.cross(spin);
        let mut xi = shear + slip.scale(F4::splat(dt));
        xi = xi - n.scale(xi.dot(n));
        let kt = st;
        let ft = xi.scaled_by(-kt);
        let ft_limit = b.friction * fn_limit.abs();
        let e2 = kt * kt * xi.dot(xi);
        let sliding = e2.gt(ft_limit * ft_limit);
        let ratio = ft_limit / e2.sqrt();
        let ft_slide = ft.scale(ratio);
        let xi_slide = (-ft_slide).div_lanes(kt);
        let ft_stick = ft - slip.scaled_by(gamma_t);
        let ft = V4::select(sliding, ft_slide, ft_stick);
        shear = V4::select(sliding, xi_slide, xi);
        force = force + ft;
        let nxf = n.cross(ft);
        torque_i = nxf.scaled_by(-lever_i);
        torque_j = nxf.scaled_by(-lever_j);
    }
    // Rolling slot (rolling::epsd2).
    let mut rolling = b.rolling_torque;
    if let RollingModel::Epsd2 = law.rolling {
        let wt = rel_w - n.scale(rel_w.dot(n));
        let kr = st * r_eff * r_eff;
        let m = rolling + wt.scale(F4::splat(dt) * kr);
        let m = m - n.scale(m.dot(n));
        let limit = fn_limit.abs() * r_eff * b.rolling_friction;
        let mag2 = m.dot(m);
        let capped = m.scale(limit / mag2.sqrt());
        rolling = V4::select(mag2.gt(limit * limit), capped, m);
        torque_i = torque_i - rolling;
        torque_j = torque_j + rolling;
    }
    batch.shear = shear;
    batch.rolling_torque = rolling;
    ForcesX4 { force_on_i: force, torque_on_i: torque_i, torque_on_j: torque_j }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::*;
    use glam::DVec3;

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    #[test]
    fn batch_is_bit_identical_to_the_scalar_kernel() {
        let mat = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 };
        let soft = Material { youngs_modulus: 5e6, poisson_ratio: 0.25, density: 1693.6 };
        let table = PairTableBuilder::new(vec![mat, soft])
            .all_pairs(Interaction {
                restitution: 0.17,
                friction: 0.6,
                rolling_friction: 0.2,
                cohesion_energy_density: 4000.0,
            })
            .pair(
                MaterialId(0),
                MaterialId(1),
                Interaction { restitution: 0.5, friction: 0.05, rolling_friction: 0.01, cohesion_energy_density: 2e5 },
            )
            .build()
            .unwrap();
        let mut rnd = rng(11);
        let laws = [
            ContactLaw::paper(),
            ContactLaw { tangential_reduce: true, limit_force: true, ..ContactLaw::paper() },
            ContactLaw::hertz_mindlin(),
            ContactLaw::hertz_only(),
        ];
        for law in laws {
            let mut hist = [ContactHistory::ZERO; LANES];
            for _step in 0..2000 {
                let mut batch = SpherePairBatch::default();
                let mut scalar = Vec::new();
                for l in 0..LANES {
                    let ri = 1e-3 * (1.0 + 0.8 * rnd());
                    let rj = 0.4e-3 * (1.0 + 0.8 * rnd());
                    let dir = DVec3::new(rnd(), rnd(), rnd()).normalize();
                    let overlap = (ri + rj) * 1e-3 * (0.5 + rnd());
                    let a = SphereState {
                        position: DVec3::new(rnd(), rnd(), rnd()) * 0.01,
                        velocity: DVec3::new(rnd(), rnd(), rnd()),
                        omega: DVec3::new(rnd(), rnd(), rnd()) * 300.0,
                        radius: ri,
                        mass: 6e-6 * (1.0 + 0.5 * rnd()),
                    };
                    let b = SphereState {
                        position: a.position - dir * (ri + rj - overlap),
                        velocity: DVec3::new(rnd(), rnd(), rnd()),
                        omega: DVec3::new(rnd(), rnd(), rnd()) * 300.0,
                        radius: rj,
                        mass: 1e-6 * (1.0 + 0.5 * rnd()),
                    };
                    let p = table.get(MaterialId((l % 2) as u16), MaterialId(1));
                    let d = a.position - b.position;
                    batch.d.set(l, d.to_array());
                    batch.r2.0[l] = d.length_squared();
                    batch.radius_i.0[l] = a.radius;
                    batch.radius_j.0[l] = b.radius;
                    batch.mass_i.0[l] = a.mass;
                    batch.mass_j.0[l] = b.mass;
                    batch.velocity_i.set(l, a.velocity.to_array());
                    batch.velocity_j.set(l, b.velocity.to_array());
                    batch.omega_i.set(l, a.omega.to_array());
                    batch.omega_j.set(l, b.omega.to_array());
                    batch.set_params(l, p);
                    batch.shear.set(l, hist[l].shear.to_array());
                    batch.rolling_torque.set(l, hist[l].rolling_torque.to_array());
                    let out = contact_sphere_sphere(&law, p, &a, &b, &mut hist[l], 1e-6).unwrap();
                    scalar.push(out);
                }
                let out = contact_sphere_sphere_x4(&law, &mut batch, 1e-6);
                for l in 0..LANES {
                    assert_eq!(out.force_on_i.get(l), scalar[l].force_on_i.to_array());
                    assert_eq!(out.torque_on_i.get(l), scalar[l].torque_on_i.to_array());
                    assert_eq!(out.torque_on_j.get(l), scalar[l].torque_on_j.to_array());
                    assert_eq!(batch.shear.get(l), hist[l].shear.to_array());
                    assert_eq!(batch.rolling_torque.get(l), hist[l].rolling_torque.to_array());
                }
            }
        }
    }
}
