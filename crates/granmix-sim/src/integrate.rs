//! Time integration as LIGGGHTS `fix nve/sphere` does it: velocity Verlet for translation and
//! rotation (kick–drift–kick), with the contact forces evaluated on the half-step velocities.
//!
//! 1. `v += Δt/2 · F/m`, `ω += Δt/2 · τ/I`, `x += Δt · v` (initial integrate)
//! 2. forces and torques at the new positions
//! 3. `v += Δt/2 · F/m`, `ω += Δt/2 · τ/I` (final integrate)
//!
//! The initial pass also resets the accumulators to the weight `m g` and zero torque, and
//! measures the largest displacement since the last neighbour build, so that the particle
//! arrays are streamed once instead of three times.

use crate::particles::ParticleSet;
use glam::DVec3;
use granmix_grid::{ReferencePositions, ReferenceSlice};
use rayon::prelude::*;

/// Particles per parallel block.
const BLOCK: usize = 2048;

/// First half kick and drift; resets forces to `m g` and torques to zero. With `pending_kick`
/// the previous step's final half kick is applied first, in the same pass (the same operations
/// in the same order as two passes, so the result is bit-identical). Returns the largest
/// squared displacement from `reference` [m²] (`∞` if a position became non-finite; `0` when
/// `reference` does not match the particle count).
pub fn initial_integrate(
    p: &mut ParticleSet,
    dt: f64,
    gravity: DVec3,
    reference: &ReferencePositions,
    pending_kick: bool,
) -> f64 {
    let n = p.len();
    let has_ref = reference.len() == n;
    let ParticleSet { position, velocity, omega, force, torque, mass, inv_mass, inv_inertia, .. } = p;
    position
        .par_chunks_mut(BLOCK)
        .zip(velocity.par_chunks_mut(BLOCK))
        .zip(omega.par_chunks_mut(BLOCK))
        .zip(force.par_chunks_mut(BLOCK))
        .zip(torque.par_chunks_mut(BLOCK))
        .enumerate()
        .map(|(b, ((((x, v), w), f), t))| {
            let lo = b * BLOCK;
            let hi = lo + x.len();
            let r = if has_ref { reference.slice(lo..hi) } else { ReferenceSlice::default() };
            let consts =
                BlockConstants { mass: &mass[lo..hi], inv_mass: &inv_mass[lo..hi], inv_inertia: &inv_inertia[lo..hi] };
            drift_block(Drift { x, v, w, f, t }, consts, r, dt, gravity, pending_kick)
        })
        .reduce(|| 0.0, f64::max)
}

/// The arrays of one block of particles that the drift writes.
pub(crate) struct Drift<'a> {
    pub(crate) x: &'a mut [DVec3],
    pub(crate) v: &'a mut [DVec3],
    pub(crate) w: &'a mut [DVec3],
    pub(crate) f: &'a mut [DVec3],
    pub(crate) t: &'a mut [DVec3],
}

/// The constant fields of the same block.
pub(crate) struct BlockConstants<'a> {
    pub(crate) mass: &'a [f64],
    pub(crate) inv_mass: &'a [f64],
    pub(crate) inv_inertia: &'a [f64],
}

/// [`initial_integrate`] on one block of particles; `reference` is empty or the block's
/// reference positions. Returns the block's largest squared displacement.
#[inline]
pub(crate) fn drift_block(
    d: Drift<'_>,
    c: BlockConstants<'_>,
    reference: ReferenceSlice<'_>,
    dt: f64,
    gravity: DVec3,
    pending_kick: bool,
) -> f64 {
    let half = 0.5 * dt;
    let Drift { x, v, w, f, t } = d;
    // Every array cut to the block's length, so that the loops below carry no bounds checks.
    let n = x.len();
    let (v, w, f, t) = (&mut v[..n], &mut w[..n], &mut f[..n], &mut t[..n]);
    let (m, im, ii) = (&c.mass[..n], &c.inv_mass[..n], &c.inv_inertia[..n]);
    let mut max_d2 = 0.0f64;
    for k in 0..n {
        if pending_kick {
            v[k] += f[k] * (half * im[k]);
            w[k] += t[k] * (half * ii[k]);
        }
        v[k] += f[k] * (half * im[k]);
        w[k] += t[k] * (half * ii[k]);
        x[k] += v[k] * dt;
        f[k] = gravity * m[k];
        t[k] = DVec3::ZERO;
    }
    if !reference.is_empty() {
        let (rx, ry, rz) = reference.axes();
        let (rx, ry, rz) = (&rx[..n], &ry[..n], &rz[..n]);
        for k in 0..n {
            let d2 = (x[k] - DVec3::new(rx[k], ry[k], rz[k])).length_squared();
            // NaN compares false: map it to infinity so that it is never missed.
            max_d2 = max_d2.max(if d2.is_nan() { f64::INFINITY } else { d2 });
        }
    }
    max_d2
}

/// Second half kick.
pub fn final_integrate(p: &mut ParticleSet, dt: f64) {
    let half = 0.5 * dt;
    let ParticleSet { velocity, omega, force, torque, inv_mass, inv_inertia, .. } = p;
    velocity.par_chunks_mut(BLOCK).zip(omega.par_chunks_mut(BLOCK)).enumerate().for_each(|(b, (v, w))| {
        let lo = b * BLOCK;
        let hi = lo + v.len();
        let (f, t, im, ii) = (&force[lo..hi], &torque[lo..hi], &inv_mass[lo..hi], &inv_inertia[lo..hi]);
        for k in 0..v.len() {
            v[k] += f[k] * (half * im[k]);
            w[k] += t[k] * (half * ii[k]);
        }
    });
}
