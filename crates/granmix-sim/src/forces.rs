//! Force stages: particle–particle contacts over the Verlet list and particle–plane contacts.
//!
//! Pair forces are accumulated in two phases over [`granmix_grid::ForceChunks`]: first all even
//! chunks in parallel, then all odd chunks. Chunk `k` writes only particles of chunks `k` and
//! `k + 1`, so no two running chunks touch the same particle, no atomics are needed, and the
//! order of the additions into any particle's force is fixed by the list: the result is
//! bit-identical for any thread count.

use crate::contacts::ContactState;
use crate::particles::ParticleSet;
use crate::walls::PlaneWall;
use glam::DVec3;
use granmix_contact::{
    cohesion, evaluate_contact, ContactHistory, ContactLaw, MaterialId, PairGeometry, PairKinematics, PairTable,
    SphereState,
};
use rayon::prelude::*;

/// Read-only particle fields the pair kernel needs.
struct PairInputs<'a> {
    position: &'a [DVec3],
    velocity: &'a [DVec3],
    omega: &'a [DVec3],
    radius: &'a [f64],
    mass: &'a [f64],
    material: &'a [MaterialId],
    offsets: &'a [u32],
    neighbors: &'a [u32],
    bounds: &'a [u32],
    table: &'a PairTable,
    law: &'a ContactLaw,
    dt: f64,
}

/// Sets every force to the particle's weight `m g` and every torque to zero.
pub fn reset_forces(particles: &mut ParticleSet, gravity: DVec3) {
    particles
        .force
        .par_iter_mut()
        .zip(particles.torque.par_iter_mut())
        .zip(particles.mass.par_iter())
        .with_min_len(4096)
        .for_each(|((f, t), &m)| {
            *f = gravity * m;
            *t = DVec3::ZERO;
        });
}

/// Adds all particle–particle contact forces and torques.
pub fn pair_forces(
    particles: &mut ParticleSet,
    contacts: &mut ContactState,
    table: &PairTable,
    law: &ContactLaw,
    dt: f64,
) {
    let ParticleSet { position, velocity, omega, force, torque, radius, mass, material, .. } = particles;
    let list = &contacts.list;
    let inputs = PairInputs {
        position,
        velocity,
        omega,
        radius,
        mass,
        material,
        offsets: list.offsets(),
        neighbors: list.neighbors(),
        bounds: list.chunks().bounds(),
        table,
        law,
        dt,
    };
    let nchunks = inputs.bounds.len() - 1;
    if nchunks == 0 {
        return;
    }
    let history = &mut contacts.pair_history[..];
    let touching_all = &mut contacts.pair_touching[..];
    for phase in 0..2usize {
        if phase >= nchunks {
            break;
        }
        // Chunks phase, phase+2, …: chunk k writes particles [s_k, s_{k+2}) and pairs of its own rows.
        let first = phase;
        let p0 = inputs.bounds[first] as usize;
        let h0 = inputs.offsets[p0] as usize;
        let (_, f) = force.split_at_mut(p0);
        let (_, t) = torque.split_at_mut(p0);
        let (_, h) = history.split_at_mut(h0);
        let (_, c) = touching_all.split_at_mut(h0);
        run_chunks(&inputs, first, nchunks, f, t, h, c);
    }
}

/// Runs chunks `first, first + 2, …` below `end` in parallel; `f`, `t` start at particle
/// `s_first`, `h` at the first pair of particle `s_first`.
fn run_chunks(
    inp: &PairInputs<'_>,
    first: usize,
    end: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    h: &mut [ContactHistory],
    touching: &mut [u8],
) {
    let count = (end - first).div_ceil(2);
    if count == 1 {
        run_chunk(inp, first, f, t, h, touching);
        return;
    }
    // Split between the left half of the chunks and the right half, at the start of chunk `mid`.
    let mid = first + 2 * (count / 2);
    let base_p = inp.bounds[first] as usize;
    let base_h = inp.offsets[base_p] as usize;
    let split_p = inp.bounds[mid] as usize - base_p;
    let split_h = inp.offsets[inp.bounds[mid] as usize] as usize - base_h;
    let (fl, fr) = f.split_at_mut(split_p);
    let (tl, tr) = t.split_at_mut(split_p);
    let (hl, hr) = h.split_at_mut(split_h);
    let (cl, cr) = touching.split_at_mut(split_h);
    rayon::join(|| run_chunks(inp, first, mid, fl, tl, hl, cl), || run_chunks(inp, mid, end, fr, tr, hr, cr));
}

/// One chunk, serially. `f`, `t` start at particle `s_k`; `h` at the first pair of `s_k`.
#[inline(never)]
fn run_chunk(
    inp: &PairInputs<'_>,
    k: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    h: &mut [ContactHistory],
    touching: &mut [u8],
) {
    let base = inp.bounds[k] as usize;
    let hbase = inp.offsets[base] as usize;
    let law = inp.law;
    let dt = inp.dt;
    for i in base..inp.bounds[k + 1] as usize {
        let xi = inp.position[i];
        let ri = inp.radius[i];
        let vi = inp.velocity[i];
        let wi = inp.omega[i];
        let mi = inp.mass[i];
        let mat_i = inp.material[i];
        let mut fi = DVec3::ZERO;
        let mut ti = DVec3::ZERO;
        for p in inp.offsets[i] as usize..inp.offsets[i + 1] as usize {
            let j = inp.neighbors[p] as usize;
            let d = xi - inp.position[j];
            let rj = inp.radius[j];
            let rsum = ri + rj;
            let r2 = d.length_squared();
            if r2 >= rsum * rsum {
                // Only a pair that touched last step has history to clear; the flag byte keeps
                // the 48-byte history out of the cache for the many near-miss pairs.
                if touching[p - hbase] != 0 {
                    touching[p - hbase] = 0;
                    h[p - hbase] = ContactHistory::ZERO;
                }
                continue;
            }
            touching[p - hbase] = 1;
            let hist = &mut h[p - hbase];
            let r = r2.sqrt();
            let mj = inp.mass[j];
            let msum = mi + mj;
            // One division gives 1/r, R* and m*.
            let inv = 1.0 / (r * rsum * msum);
            let inv_r = rsum * msum * inv;
            let n = d * inv_r;
            let overlap = rsum - r;
            let lever_i = ri - 0.5 * overlap;
            let lever_j = rj - 0.5 * overlap;
            let wj = inp.omega[j];
            let params = inp.table.get(mat_i, inp.material[j]);
            let cohesion_area = match law.cohesion {
                cohesion::CohesionModel::Off => 0.0,
                cohesion::CohesionModel::Sjkr => {
                    let f = (r - ri - rj) * (r + ri - rj) * (r - ri + rj) * (r + ri + rj);
                    -0.25 * std::f64::consts::PI * f * inv_r * inv_r
                }
            };
            let geom = PairGeometry {
                normal: n,
                overlap,
                effective_radius: ri * rj * r * msum * inv,
                effective_mass: mi * mj * r * rsum * inv,
                lever_i,
                lever_j,
                cohesion_area,
            };
            let kin = PairKinematics {
                relative_velocity: vi - inp.velocity[j],
                spin_term: lever_i * wi + lever_j * wj,
                relative_omega: wi - wj,
            };
            let out = evaluate_contact(law, params, &geom, &kin, hist, dt);
            fi += out.force_on_i;
            ti += out.torque_on_i;
            f[j - base] -= out.force_on_i;
            t[j - base] += out.torque_on_j;
        }
        f[i - base] += fi;
        t[i - base] += ti;
    }
}

/// Adds all particle–plane contact forces and torques, over the candidate pairs of the last
/// neighbour build. Blocks of particles run in parallel; within a particle the planes are taken
/// in candidate order, so the result does not depend on the thread count. History is at
/// `i * planes.len() + w`.
pub fn plane_forces(
    particles: &mut ParticleSet,
    contacts: &mut ContactState,
    planes: &[PlaneWall],
    table: &PairTable,
    law: &ContactLaw,
    dt: f64,
) {
    const BLOCK: usize = 2048;
    let np = planes.len();
    if np == 0 {
        return;
    }
    let ParticleSet { position, velocity, omega, force, torque, radius, mass, material, .. } = particles;
    let candidates = &contacts.wall_candidates;
    force
        .par_chunks_mut(BLOCK)
        .zip(torque.par_chunks_mut(BLOCK))
        .zip(contacts.wall_history.par_chunks_mut(BLOCK * np))
        .enumerate()
        .for_each(|(b, ((f, t), hist))| {
            let lo = (b * BLOCK) as u32;
            let hi = lo + f.len() as u32;
            let start = candidates.partition_point(|c| c.0 < lo);
            let end = candidates.partition_point(|c| c.0 < hi);
            for &(i, w) in &candidates[start..end] {
                let (i, w) = (i as usize, w as usize);
                let k = i - lo as usize;
                let plane = &planes[w];
                let x = position[i];
                let sphere = SphereState {
                    position: x,
                    velocity: velocity[i],
                    omega: omega[i],
                    radius: radius[i],
                    mass: mass[i],
                };
                let params = table.get(material[i], plane.material);
                if let Some(out) = granmix_contact::contact_sphere_wall(
                    law,
                    params,
                    &sphere,
                    &plane.wall_point(x),
                    &mut hist[k * np + w],
                    dt,
                ) {
                    f[k] += out.force_on_i;
                    t[k] += out.torque_on_i;
                }
            }
        });
}
