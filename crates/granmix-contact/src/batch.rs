//! The sphere–sphere contact law evaluated on four contacts at once.
//!
//! [`contact_sphere_sphere_x4`] runs the slot models of [`crate::contact_sphere_sphere`]
//! ([`crate::evaluate_contact`] and the pair frame, written once over [`crate::lane::Lane`]) with
//! the four-lane type [`F4`]. Every lane performs the floating-point operations of the scalar
//! kernel in the same order (IEEE arithmetic is exact per lane and no fused multiply-add is
//! used), so its results are bit-identical to the scalar kernel's; the test below checks this on
//! random contacts. The lanes' arithmetic is explicit four-wide vector operations (see
//! [`crate::lane`]: one 256-bit instruction each in the workspace's `x86-64-v3` build, two 128-bit
//! ones in a baseline build); the branches of the Coulomb cap and the rolling limit become lane
//! selects.

pub use crate::lane::{F4, LANES, V4};
use crate::law::{sphere_pair_frame, SpherePair};
use crate::{evaluate_contact, ContactHistory, ContactLaw, PairCoefficients, PairParams};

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
    let pair = SpherePair {
        d: b.d,
        r2: b.r2,
        radius_i: b.radius_i,
        radius_j: b.radius_j,
        mass_i: b.mass_i,
        mass_j: b.mass_j,
        velocity_i: b.velocity_i,
        velocity_j: b.velocity_j,
        omega_i: b.omega_i,
        omega_j: b.omega_j,
    };
    let params = PairCoefficients {
        effective_youngs_modulus: b.effective_youngs_modulus,
        effective_shear_modulus: b.effective_shear_modulus,
        damping_prefactor: b.damping_prefactor,
        tangential_damping_ratio: b.tangential_damping_ratio,
        friction: b.friction,
        rolling_friction: b.rolling_friction,
        cohesion_energy_density: b.cohesion_energy_density,
    };
    let mut history = ContactHistory { shear: b.shear, rolling_torque: b.rolling_torque };
    let (geom, kin) = sphere_pair_frame(law, &pair);
    let out = evaluate_contact(law, &params, &geom, &kin, &mut history, dt);
    batch.shear = history.shear;
    batch.rolling_torque = history.rolling_torque;
    ForcesX4 { force_on_i: out.force_on_i, torque_on_i: out.torque_on_i, torque_on_j: out.torque_on_j }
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
