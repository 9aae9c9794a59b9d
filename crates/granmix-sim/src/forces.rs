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
use granmix_contact::batch::{contact_sphere_sphere_x4, SpherePairBatch, F4, LANES, V4};
use granmix_contact::lane::Vec3Lane;
use granmix_contact::{ContactHistory, ContactLaw, MaterialId, PairParams, PairTable, SphereState};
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

/// One chunk, serially. `f`, `t` start at particle `s_k`; `h` and `touching` at the first pair
/// of `s_k`. Uses AVX2 when the processor has it; both paths perform the same operations and
/// give the same bits.
fn run_chunk(
    inp: &PairInputs<'_>,
    k: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    h: &mut [ContactHistory],
    touching: &mut [u8],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor supports AVX2 (checked just above), the only requirement of
            // calling a function compiled with `target_feature(enable = "avx2")`.
            #[allow(unsafe_code)]
            unsafe {
                run_chunk_avx2(inp, k, f, t, h, touching)
            };
            return;
        }
    }
    run_chunk_body(inp, k, f, t, h, touching);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_chunk_avx2(
    inp: &PairInputs<'_>,
    k: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    h: &mut [ContactHistory],
    touching: &mut [u8],
) {
    run_chunk_body(inp, k, f, t, h, touching);
}

/// Pending contacts of a chunk: `(i, j, q)` per used lane (particle indices, pair index).
struct Lanes {
    slot: [(usize, usize, usize); LANES],
    used: usize,
}

/// Per-row accumulator of the force and torque on particle `i`.
struct RowSum {
    i: usize,
    force: DVec3,
    torque: DVec3,
    open: bool,
}

impl RowSum {
    /// Adds the row's sums to particle `i` (slices start at particle `base`).
    #[inline(always)]
    fn commit(&self, base: usize, f: &mut [DVec3], t: &mut [DVec3]) {
        if self.open {
            f[self.i - base] += self.force;
            t[self.i - base] += self.torque;
        }
    }
}

#[inline(always)]
fn run_chunk_body(
    inp: &PairInputs<'_>,
    k: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    h: &mut [ContactHistory],
    touching: &mut [u8],
) {
    let base = inp.bounds[k] as usize;
    let hbase = inp.offsets[base] as usize;
    let mut lanes = Lanes { slot: [(0, 0, 0); LANES], used: 0 };
    let mut row = RowSum { i: base, force: DVec3::ZERO, torque: DVec3::ZERO, open: false };
    for i in base..inp.bounds[k + 1] as usize {
        let xi = inp.position[i];
        let ri = inp.radius[i];
        for p in inp.offsets[i] as usize..inp.offsets[i + 1] as usize {
            let j = inp.neighbors[p] as usize;
            let d = xi - inp.position[j];
            let rsum = ri + inp.radius[j];
            let q = p - hbase;
            if d.length_squared() >= rsum * rsum {
                // Only a pair that touched last step has history to clear; the flag byte keeps
                // the 48-byte history out of the cache for the many near-miss pairs.
                if touching[q] != 0 {
                    touching[q] = 0;
                    h[q] = ContactHistory::ZERO;
                }
                continue;
            }
            if touching[q] == 0 {
                // A new contact starts from no history; the slot may hold a stale one (a
                // rebuild leaves the histories of non-touching pairs as they were).
                touching[q] = 1;
                h[q] = ContactHistory::ZERO;
            }
            lanes.slot[lanes.used] = (i, j, q);
            lanes.used += 1;
            if lanes.used == LANES {
                flush(inp, &mut lanes, &mut row, base, f, t, h);
            }
        }
    }
    flush(inp, &mut lanes, &mut row, base, f, t, h);
    row.commit(base, f, t);
}

#[inline(always)]
fn gather3(a: &[DVec3], idx: [usize; LANES]) -> V4 {
    let v = [a[idx[0]], a[idx[1]], a[idx[2]], a[idx[3]]];
    V4 {
        x: F4([v[0].x, v[1].x, v[2].x, v[3].x]),
        y: F4([v[0].y, v[1].y, v[2].y, v[3].y]),
        z: F4([v[0].z, v[1].z, v[2].z, v[3].z]),
    }
}

#[inline(always)]
fn gather1(a: &[f64], idx: [usize; LANES]) -> F4 {
    F4([a[idx[0]], a[idx[1]], a[idx[2]], a[idx[3]]])
}

/// Evaluates the pending lanes and adds their results in pair order: the sequence of additions
/// into every particle is the one of a plain loop over the list (row sums are added to particle
/// `i` when its row ends, reactions to `j` at once).
#[inline(always)]
fn flush(
    inp: &PairInputs<'_>,
    lanes: &mut Lanes,
    row: &mut RowSum,
    base: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    h: &mut [ContactHistory],
) {
    let used = lanes.used;
    if used == 0 {
        return;
    }
    // Unused lanes repeat lane 0; their results are dropped.
    let sl = |l: usize| if l < used { lanes.slot[l] } else { lanes.slot[0] };
    let ii = [sl(0).0, sl(1).0, sl(2).0, sl(3).0];
    let jj = [sl(0).1, sl(1).1, sl(2).1, sl(3).1];
    let qq = [sl(0).2, sl(1).2, sl(2).2, sl(3).2];
    let xi = gather3(inp.position, ii);
    let xj = gather3(inp.position, jj);
    let d = xi - xj;
    let params: [&PairParams; LANES] = std::array::from_fn(|l| inp.table.get(inp.material[ii[l]], inp.material[jj[l]]));
    let pf = |g: fn(&PairParams) -> f64| F4(std::array::from_fn(|l| g(params[l])));
    let hs = [h[qq[0]], h[qq[1]], h[qq[2]], h[qq[3]]];
    let mut batch = SpherePairBatch {
        d,
        r2: d.dot(d),
        radius_i: gather1(inp.radius, ii),
        radius_j: gather1(inp.radius, jj),
        mass_i: gather1(inp.mass, ii),
        mass_j: gather1(inp.mass, jj),
        velocity_i: gather3(inp.velocity, ii),
        velocity_j: gather3(inp.velocity, jj),
        omega_i: gather3(inp.omega, ii),
        omega_j: gather3(inp.omega, jj),
        effective_youngs_modulus: pf(|p| p.effective_youngs_modulus),
        effective_shear_modulus: pf(|p| p.effective_shear_modulus),
        damping_prefactor: pf(|p| p.damping_prefactor),
        tangential_damping_ratio: pf(|p| p.tangential_damping_ratio),
        friction: pf(|p| p.interaction.friction),
        rolling_friction: pf(|p| p.interaction.rolling_friction),
        cohesion_energy_density: pf(|p| p.interaction.cohesion_energy_density),
        shear: V4 {
            x: F4(std::array::from_fn(|l| hs[l].shear.x)),
            y: F4(std::array::from_fn(|l| hs[l].shear.y)),
            z: F4(std::array::from_fn(|l| hs[l].shear.z)),
        },
        rolling_torque: V4 {
            x: F4(std::array::from_fn(|l| hs[l].rolling_torque.x)),
            y: F4(std::array::from_fn(|l| hs[l].rolling_torque.y)),
            z: F4(std::array::from_fn(|l| hs[l].rolling_torque.z)),
        },
    };
    let out = contact_sphere_sphere_x4(inp.law, &mut batch, inp.dt);
    for l in 0..used {
        let (i, j, q) = (ii[l], jj[l], qq[l]);
        h[q] = ContactHistory {
            shear: DVec3::from_array(batch.shear.get(l)),
            rolling_torque: DVec3::from_array(batch.rolling_torque.get(l)),
        };
        if !row.open || row.i != i {
            row.commit(base, f, t);
            *row = RowSum { i, force: DVec3::ZERO, torque: DVec3::ZERO, open: true };
        }
        let fo = DVec3::from_array(out.force_on_i.get(l));
        row.force += fo;
        row.torque += DVec3::from_array(out.torque_on_i.get(l));
        f[j - base] -= fo;
        t[j - base] += DVec3::from_array(out.torque_on_j.get(l));
    }
    lanes.used = 0;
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
