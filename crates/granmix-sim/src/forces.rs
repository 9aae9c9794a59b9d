//! Force stages: particle–particle contacts over the Verlet list and particle–plane contacts.
//!
//! Pair forces are accumulated in two phases over [`granmix_grid::ForceChunks`]: first all even
//! chunks in parallel, then all odd chunks. Chunk `k` writes only particles of chunks `k` and
//! `k + 1`, so no two running chunks touch the same particle, no atomics are needed, and the
//! order of the additions into any particle's force is fixed by the list: the result is
//! bit-identical for any thread count.

use crate::contacts::ContactState;
use crate::mesh_walls::{MeshCandidates, MeshSlot, ToolLoad, BLOCK as MESH_BLOCK, MESH_SLOTS};
use crate::particles::ParticleSet;
use crate::walls::PlaneWall;
use glam::DVec3;
use granmix_contact::batch::{contact_sphere_sphere_x4, SpherePairBatch, F4, LANES, V4};
use granmix_contact::lane::Vec3Lane;
use granmix_contact::{ContactHistory, ContactLaw, MaterialId, PairParams, PairTable, SphereState};
use granmix_tool::Tool;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Read-only particle fields the pair kernel needs (the plane stage reads the same fields and
/// leaves the list's empty).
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

/// Adds all particle–particle contact forces and torques; returns `true` when it took the
/// deferred path ([`deferring_pays`]).
pub fn pair_forces(
    particles: &mut ParticleSet,
    contacts: &mut ContactState,
    table: &PairTable,
    law: &ContactLaw,
    dt: f64,
) -> bool {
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
        return false;
    }
    if deferring_pays(&inputs, rayon::current_num_threads()) {
        let ContactState { pair_history, pair_touching, pair_scratch, .. } = contacts;
        deferred_pair_forces(&inputs, pair_scratch, pair_history, pair_touching, force, torque);
        return true;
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
    false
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

granmix_grid::avx2_dispatch!(
    /// One chunk, serially. `f`, `t` start at particle `s_k`; `h` and `touching` at the first
    /// pair of `s_k`. Uses AVX2 when the processor has it; both paths perform the same
    /// operations and give the same bits.
    fn run_chunk(
        inp: &PairInputs<'_>,
        k: usize,
        f: &mut [DVec3],
        t: &mut [DVec3],
        h: &mut [ContactHistory],
        touching: &mut [u8],
    ) {
        let base = inp.bounds[k] as usize;
        // Forces and torques cut to one length: one bounds check covers both writes of a pair.
        let len = f.len().min(t.len());
        let (f, t) = (&mut f[..len], &mut t[..len]);
        let mut sink = Direct { base, f, t, i: base, force: DVec3::ZERO, torque: DVec3::ZERO, open: false };
        evaluate_rows(inp, base..inp.bounds[k + 1] as usize, h, touching, &mut sink);
    }
);

/// Pending contacts of a chunk or block: `(i, j, q)` per used lane (particle indices, pair
/// index in the history slices).
struct Lanes {
    slot: [(usize, usize, usize); LANES],
    used: usize,
}

/// Where evaluated contacts go, in pair order.
trait ContactSink {
    /// Row `i` starts.
    fn begin_row(&mut self, i: usize);
    /// Row `i` ended with `contacts` contacts.
    fn end_row(&mut self, i: usize, contacts: u32);
    /// Contact `(i, j)`: the force on `i` [N], the torques on `i` and on `j` [N m].
    fn add(&mut self, i: usize, j: usize, force_on_i: DVec3, torque_on_i: DVec3, torque_on_j: DVec3);
    /// The last contact was added.
    fn finish(&mut self);
}

/// Adds each contact to the particles at once: row sums are added to particle `i` when its
/// row ends, reactions to `j` at once (slices start at particle `base`).
struct Direct<'a> {
    base: usize,
    f: &'a mut [DVec3],
    t: &'a mut [DVec3],
    i: usize,
    force: DVec3,
    torque: DVec3,
    open: bool,
}

impl Direct<'_> {
    #[inline(always)]
    fn commit(&mut self) {
        if self.open {
            self.f[self.i - self.base] += self.force;
            self.t[self.i - self.base] += self.torque;
        }
    }
}

impl ContactSink for Direct<'_> {
    #[inline(always)]
    fn begin_row(&mut self, _: usize) {}
    #[inline(always)]
    fn end_row(&mut self, _: usize, _: u32) {}
    #[inline(always)]
    fn add(&mut self, i: usize, j: usize, force_on_i: DVec3, torque_on_i: DVec3, torque_on_j: DVec3) {
        if !self.open || self.i != i {
            self.commit();
            (self.i, self.force, self.torque, self.open) = (i, DVec3::ZERO, DVec3::ZERO, true);
        }
        self.force += force_on_i;
        self.torque += torque_on_i;
        self.f[j - self.base] -= force_on_i;
        self.t[j - self.base] += torque_on_j;
    }
    #[inline(always)]
    fn finish(&mut self) {
        self.commit();
    }
}

/// Keeps each row's sums and each contact's reaction for [`accumulate_chunk`] (row slices
/// start at row `base`).
struct Deferred<'a> {
    base: usize,
    rows: RowOut<'a>,
    reactions: &'a mut Vec<Reaction>,
    first: u32,
}

impl ContactSink for Deferred<'_> {
    #[inline(always)]
    fn begin_row(&mut self, i: usize) {
        let k = i - self.base;
        self.rows.force[k] = DVec3::ZERO;
        self.rows.torque[k] = DVec3::ZERO;
        self.rows.first[k] = self.first;
    }
    #[inline(always)]
    fn end_row(&mut self, i: usize, contacts: u32) {
        self.rows.contacts[i - self.base] = contacts;
        self.first += contacts;
    }
    #[inline(always)]
    fn add(&mut self, i: usize, j: usize, force_on_i: DVec3, torque_on_i: DVec3, torque_on_j: DVec3) {
        let k = i - self.base;
        self.rows.force[k] += force_on_i;
        self.rows.torque[k] += torque_on_i;
        self.reactions.push(Reaction { force_on_i, torque_on_j, j: j as u32 });
    }
    #[inline(always)]
    fn finish(&mut self) {}
}

/// Evaluates the contacts of `rows` in pair order into `sink`; `h` and `touching` start at the
/// first pair of the first row.
#[inline(always)]
fn evaluate_rows<S: ContactSink>(
    inp: &PairInputs<'_>,
    rows: std::ops::Range<usize>,
    h: &mut [ContactHistory],
    touching: &mut [u8],
    sink: &mut S,
) {
    let hbase = inp.offsets[rows.start] as usize;
    let mut lanes = Lanes { slot: [(0, 0, 0); LANES], used: 0 };
    // Arrays read together cut to one length, so that one bounds check covers each pair.
    let n = inp.position.len();
    let (position, radius) = (&inp.position[..n], &inp.radius[..n]);
    let m = touching.len().min(h.len());
    let (touching, h) = (&mut touching[..m], &mut h[..m]);
    for i in rows {
        let xi = position[i];
        let ri = radius[i];
        sink.begin_row(i);
        let mut count = 0u32;
        for p in inp.offsets[i] as usize..inp.offsets[i + 1] as usize {
            let j = inp.neighbors[p] as usize;
            let d = xi - position[j];
            let rsum = ri + radius[j];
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
                // A new contact starts from no history (the slot holds none already unless the
                // state came from elsewhere with a stale one).
                touching[q] = 1;
                h[q] = ContactHistory::ZERO;
            }
            count += 1;
            lanes.slot[lanes.used] = (i, j, q);
            lanes.used += 1;
            if lanes.used == LANES {
                flush(inp, &mut lanes, h, sink);
            }
        }
        sink.end_row(i, count);
    }
    flush(inp, &mut lanes, h, sink);
    sink.finish();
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

/// Evaluates the pending lanes and hands their results to `sink` in pair order.
#[inline(always)]
fn flush<S: ContactSink>(inp: &PairInputs<'_>, lanes: &mut Lanes, h: &mut [ContactHistory], sink: &mut S) {
    let used = lanes.used;
    if used == 0 {
        return;
    }
    // Unused lanes repeat lane 0; their results are dropped.
    let sl = |l: usize| if l < used { lanes.slot[l] } else { lanes.slot[0] };
    let ii = [sl(0).0, sl(1).0, sl(2).0, sl(3).0];
    let jj = [sl(0).1, sl(1).1, sl(2).1, sl(3).1];
    let qq = [sl(0).2, sl(1).2, sl(2).2, sl(3).2];
    // One check that every lane's particles and history lie within the arrays, and every array
    // cut to the same length: the gathers below then carry no bounds checks of their own.
    let n = inp.position.len();
    let nh = h.len();
    assert!(
        ii[0] < n && ii[1] < n && ii[2] < n && ii[3] < n && jj[0] < n && jj[1] < n && jj[2] < n && jj[3] < n,
        "a listed pair names a particle outside the arrays"
    );
    assert!(qq[0] < nh && qq[1] < nh && qq[2] < nh && qq[3] < nh, "a listed pair has no history slot");
    let (position, velocity, omega) = (&inp.position[..n], &inp.velocity[..n], &inp.omega[..n]);
    let (radius, mass, material) = (&inp.radius[..n], &inp.mass[..n], &inp.material[..n]);
    let h = &mut h[..nh];
    let xi = gather3(position, ii);
    let xj = gather3(position, jj);
    let d = xi - xj;
    let params: [&PairParams; LANES] = std::array::from_fn(|l| inp.table.get(material[ii[l]], material[jj[l]]));
    let pf = |g: fn(&PairParams) -> f64| F4(std::array::from_fn(|l| g(params[l])));
    let hs = [h[qq[0]], h[qq[1]], h[qq[2]], h[qq[3]]];
    let mut batch = SpherePairBatch {
        d,
        r2: d.dot(d),
        radius_i: gather1(radius, ii),
        radius_j: gather1(radius, jj),
        mass_i: gather1(mass, ii),
        mass_j: gather1(mass, jj),
        velocity_i: gather3(velocity, ii),
        velocity_j: gather3(velocity, jj),
        omega_i: gather3(omega, ii),
        omega_j: gather3(omega, jj),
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
        sink.add(
            i,
            j,
            DVec3::from_array(out.force_on_i.get(l)),
            DVec3::from_array(out.torque_on_i.get(l)),
            DVec3::from_array(out.torque_on_j.get(l)),
        );
    }
    lanes.used = 0;
}

/// Rows (particles) per block of the deferred evaluation.
const EVAL_BLOCK: usize = 512;

/// What a contact adds to its second particle `j`, kept from the deferred evaluation for the
/// accumulation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reaction {
    /// Force on `i` [N], subtracted from `j`'s.
    force_on_i: DVec3,
    /// Torque on `j` [N m].
    torque_on_j: DVec3,
    /// The particle `j`.
    j: u32,
}

/// Buffers of the deferred pair stage, reused from step to step (no simulation state).
#[derive(Debug, Clone, Default)]
pub(crate) struct PairScratch {
    /// Sum over row `i`'s contacts of the force on `i` [N], in pair order.
    row_force: Vec<DVec3>,
    /// Sum over row `i`'s contacts of the torque on `i` [N m], in pair order.
    row_torque: Vec<DVec3>,
    /// Contacts of row `i`.
    row_contacts: Vec<u32>,
    /// Index of row `i`'s first reaction in its block's buffer.
    row_first: Vec<u32>,
    /// Per block of [`EVAL_BLOCK`] rows, the reactions of its contacts in pair order.
    reactions: Vec<Vec<Reaction>>,
}

impl PairScratch {
    /// Sizes the buffers for `n` rows.
    fn size_for(&mut self, n: usize) {
        self.row_force.resize(n, DVec3::ZERO);
        self.row_torque.resize(n, DVec3::ZERO);
        self.row_contacts.resize(n, 0);
        self.row_first.resize(n, 0);
        self.reactions.resize_with(n.div_ceil(EVAL_BLOCK), Vec::new);
    }

    /// Heap bytes held (capacities).
    pub(crate) fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.row_force.capacity() + self.row_torque.capacity()) * size_of::<DVec3>()
            + (self.row_contacts.capacity() + self.row_first.capacity()) * size_of::<u32>()
            + self.reactions.iter().map(|r| r.capacity() * size_of::<Reaction>()).sum::<usize>()
            + self.reactions.capacity() * size_of::<Vec<Reaction>>()
    }
}

/// `true` when the deferred pair stage is expected to be faster on `threads` threads: the
/// direct one runs each chunk on one thread, so a chunk holding a large share of the pairs
/// (a dense layer of fine parcels in cell order) leaves the other threads waiting. Both give
/// the same bits, so the choice never changes a result.
fn deferring_pays(inp: &PairInputs<'_>, threads: usize) -> bool {
    deferring_pays_on(inp.offsets, inp.bounds, threads)
}

/// [`deferring_pays`] for the list with `offsets` and chunk `bounds`.
fn deferring_pays_on(offsets: &[u32], bounds: &[u32], threads: usize) -> bool {
    if threads < 2 {
        return false;
    }
    let b = bounds;
    let pairs = |k: usize| (offsets[b[k + 1] as usize] - offsets[b[k] as usize]) as f64;
    let total = offsets[offsets.len() - 1] as f64;
    // Each phase takes at least its largest chunk, and at least its share per thread.
    let direct: f64 = (0..2)
        .map(|phase| {
            let (mut sum, mut largest) = (0.0f64, 0.0f64);
            for k in (phase..b.len() - 1).step_by(2) {
                sum += pairs(k);
                largest = largest.max(pairs(k));
            }
            largest.max(sum / threads as f64)
        })
        .sum();
    // The deferred stage spreads the evaluation evenly; the accumulation and the extra memory
    // traffic are charged at a quarter of the evaluation.
    let deferred = 1.25 * total / threads as f64;
    deferred < direct
}

/// The pair stage in two passes, for when a few chunks hold most of the pairs:
///
/// 1. every contact is evaluated, blocks of [`EVAL_BLOCK`] rows in parallel: each pair's
///    history is its own, each row's sums of the force and torque on `i` are summed in pair
///    order, and what each contact adds to `j` is kept;
/// 2. the sums and reactions are added to the particles over the chunks as the direct stage
///    does (even chunks, then odd chunks, each in row order).
///
/// Every particle receives the same additions in the same order as from the direct stage.
fn deferred_pair_forces(
    inp: &PairInputs<'_>,
    scratch: &mut PairScratch,
    history: &mut [ContactHistory],
    touching: &mut [u8],
    force: &mut [DVec3],
    torque: &mut [DVec3],
) {
    let n = inp.offsets.len() - 1;
    scratch.size_for(n);
    let PairScratch { row_force, row_torque, row_contacts, row_first, reactions } = scratch;
    let rows = RowOut { force: row_force, torque: row_torque, contacts: row_contacts, first: row_first };
    evaluate_blocks(inp, 0..n.div_ceil(EVAL_BLOCK), history, touching, rows, reactions);
    let sums = RowSums { force: row_force, torque: row_torque, contacts: row_contacts, first: row_first, reactions };
    let nchunks = inp.bounds.len() - 1;
    for phase in 0..2usize.min(nchunks) {
        let p0 = inp.bounds[phase] as usize;
        let (_, f) = force.split_at_mut(p0);
        let (_, t) = torque.split_at_mut(p0);
        accumulate_chunks(inp, &sums, phase, nchunks, f, t);
    }
}

/// Per-row outputs of the deferred evaluation, for the rows of a range of blocks.
struct RowOut<'a> {
    force: &'a mut [DVec3],
    torque: &'a mut [DVec3],
    contacts: &'a mut [u32],
    first: &'a mut [u32],
}

/// The deferred evaluation's outputs, read by the accumulation.
struct RowSums<'a> {
    force: &'a [DVec3],
    torque: &'a [DVec3],
    contacts: &'a [u32],
    first: &'a [u32],
    reactions: &'a [Vec<Reaction>],
}

/// Evaluates the rows of `blocks`, halving the range in parallel; `h`, `touching` start at the
/// first pair of the first block, `rows` at its first row, `reactions` at its buffer.
fn evaluate_blocks(
    inp: &PairInputs<'_>,
    blocks: std::ops::Range<usize>,
    h: &mut [ContactHistory],
    touching: &mut [u8],
    rows: RowOut<'_>,
    reactions: &mut [Vec<Reaction>],
) {
    if blocks.len() <= 1 {
        if let Some(b) = blocks.clone().next() {
            evaluate_block(inp, b, h, touching, rows, &mut reactions[0]);
        }
        return;
    }
    let mid = blocks.start + blocks.len() / 2;
    let (r0, rm) = (blocks.start * EVAL_BLOCK, mid * EVAL_BLOCK);
    let split_h = (inp.offsets[rm] - inp.offsets[r0]) as usize;
    let (hl, hr) = h.split_at_mut(split_h);
    let (cl, cr) = touching.split_at_mut(split_h);
    let (fl, fr) = rows.force.split_at_mut(rm - r0);
    let (tl, tr) = rows.torque.split_at_mut(rm - r0);
    let (nl, nr) = rows.contacts.split_at_mut(rm - r0);
    let (sl, sr) = rows.first.split_at_mut(rm - r0);
    let (el, er) = reactions.split_at_mut(mid - blocks.start);
    rayon::join(
        || {
            let rows = RowOut { force: fl, torque: tl, contacts: nl, first: sl };
            evaluate_blocks(inp, blocks.start..mid, hl, cl, rows, el)
        },
        || {
            let rows = RowOut { force: fr, torque: tr, contacts: nr, first: sr };
            evaluate_blocks(inp, mid..blocks.end, hr, cr, rows, er)
        },
    );
}

granmix_grid::avx2_dispatch!(
    /// One block of rows of the deferred evaluation, serially (AVX2 when the processor has it).
    fn evaluate_block(
        inp: &PairInputs<'_>,
        b: usize,
        h: &mut [ContactHistory],
        touching: &mut [u8],
        rows: RowOut<'_>,
        reactions: &mut Vec<Reaction>,
    ) {
        let n = inp.offsets.len() - 1;
        let base = b * EVAL_BLOCK;
        reactions.clear();
        let mut sink = Deferred { base, rows, reactions, first: 0 };
        evaluate_rows(inp, base..((b + 1) * EVAL_BLOCK).min(n), h, touching, &mut sink);
    }
);

/// Accumulates chunks `first, first + 2, …` below `end` in parallel; `f`, `t` start at
/// particle `s_first`.
fn accumulate_chunks(
    inp: &PairInputs<'_>,
    sums: &RowSums<'_>,
    first: usize,
    end: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
) {
    let count = (end - first).div_ceil(2);
    if count == 1 {
        accumulate_chunk(inp, sums, first, f, t);
        return;
    }
    let mid = first + 2 * (count / 2);
    let split_p = (inp.bounds[mid] - inp.bounds[first]) as usize;
    let (fl, fr) = f.split_at_mut(split_p);
    let (tl, tr) = t.split_at_mut(split_p);
    rayon::join(|| accumulate_chunks(inp, sums, first, mid, fl, tl), || accumulate_chunks(inp, sums, mid, end, fr, tr));
}

/// Adds chunk `k`'s row sums and reactions in row order (`f`, `t` start at particle `s_k`).
/// Into any particle this is the direct stage's sequence of additions: a row's sum goes to `i`
/// after the reactions of the chunk's earlier rows, and its own reactions go to `j > i`.
fn accumulate_chunk(inp: &PairInputs<'_>, sums: &RowSums<'_>, k: usize, f: &mut [DVec3], t: &mut [DVec3]) {
    let base = inp.bounds[k] as usize;
    for i in base..inp.bounds[k + 1] as usize {
        let count = sums.contacts[i] as usize;
        if count == 0 {
            continue;
        }
        f[i - base] += sums.force[i];
        t[i - base] += sums.torque[i];
        let first = sums.first[i] as usize;
        for r in &sums.reactions[i / EVAL_BLOCK][first..first + count] {
            f[r.j as usize - base] -= r.force_on_i;
            t[r.j as usize - base] += r.torque_on_j;
        }
    }
}

/// Adds all particle–plane contact forces and torques, over the candidate pairs of the last
/// neighbour build (history `k` belongs to candidate `k`). Blocks of particles run in parallel;
/// within a particle the planes are taken in candidate order, so the result does not depend on
/// the thread count.
pub fn plane_forces(
    particles: &mut ParticleSet,
    contacts: &mut ContactState,
    planes: &[PlaneWall],
    table: &PairTable,
    law: &ContactLaw,
    dt: f64,
) {
    if planes.is_empty() || contacts.wall_candidates.is_empty() {
        return;
    }
    // Normally a no-op: every rebuild gives each candidate its history.
    contacts.wall_history.resize(contacts.wall_candidates.len(), ContactHistory::ZERO);
    let ParticleSet { position, velocity, omega, force, torque, radius, mass, material, .. } = particles;
    let (offsets, neighbors, bounds) = (&[][..], &[][..], &[][..]);
    let inp =
        PairInputs { position, velocity, omega, radius, mass, material, offsets, neighbors, bounds, table, law, dt };
    let blocks = force.len().div_ceil(PLANE_BLOCK);
    plane_blocks(&inp, planes, 0..blocks, force, torque, &contacts.wall_candidates, &mut contacts.wall_history);
}

/// Particles per block of the parallel plane stage.
const PLANE_BLOCK: usize = 2048;

/// The plane contacts of particle blocks `blocks`, halving the range in parallel: `f` and `t`
/// start at the first particle of the first block, `candidates` and `history` are the blocks'
/// candidates.
fn plane_blocks(
    inp: &PairInputs<'_>,
    planes: &[PlaneWall],
    blocks: std::ops::Range<usize>,
    f: &mut [DVec3],
    t: &mut [DVec3],
    candidates: &[(u32, u32)],
    history: &mut [ContactHistory],
) {
    if candidates.is_empty() {
        return;
    }
    let lo = blocks.start * PLANE_BLOCK;
    if blocks.len() > 1 {
        let mid = blocks.start + blocks.len() / 2;
        let split_p = (mid * PLANE_BLOCK - lo).min(f.len());
        let split_c = candidates.partition_point(|c| (c.0 as usize) < mid * PLANE_BLOCK);
        let (fl, fr) = f.split_at_mut(split_p);
        let (tl, tr) = t.split_at_mut(split_p);
        let (cl, cr) = candidates.split_at(split_c);
        let (hl, hr) = history.split_at_mut(split_c);
        rayon::join(
            || plane_blocks(inp, planes, blocks.start..mid, fl, tl, cl, hl),
            || plane_blocks(inp, planes, mid..blocks.end, fr, tr, cr, hr),
        );
        return;
    }
    plane_contacts(inp, planes, lo, f, t, candidates, history);
}

/// The plane contacts of `candidates` (sorted by particle); `f` and `t` start at particle `lo`.
#[inline]
fn plane_contacts(
    inp: &PairInputs<'_>,
    planes: &[PlaneWall],
    lo: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    candidates: &[(u32, u32)],
    history: &mut [ContactHistory],
) {
    for (&(i, w), h) in candidates.iter().zip(history) {
        let i = i as usize;
        let plane = &planes[w as usize];
        let x = inp.position[i];
        let sphere = SphereState {
            position: x,
            velocity: inp.velocity[i],
            omega: inp.omega[i],
            radius: inp.radius[i],
            mass: inp.mass[i],
        };
        let params = inp.table.get(inp.material[i], plane.material);
        if let Some(out) =
            granmix_contact::contact_sphere_wall(inp.law, params, &sphere, &plane.wall_point(x), h, inp.dt)
        {
            f[i - lo] += out.force_on_i;
            t[i - lo] += out.torque_on_i;
        }
    }
}

/// The arrays the engine's team ([`crate::team`]) works on during a run of steps between two
/// neighbour rebuilds, as raw parts: every stage hands each thread disjoint pieces of them
/// (see [`TeamArrays::drift`], [`team_pair_stage`] and [`team_plane_stage`]).
pub(crate) struct TeamArrays<'a> {
    pub(crate) n: usize,
    pub(crate) position: *mut DVec3,
    pub(crate) velocity: *mut DVec3,
    pub(crate) omega: *mut DVec3,
    pub(crate) force: *mut DVec3,
    pub(crate) torque: *mut DVec3,
    pub(crate) radius: &'a [f64],
    pub(crate) mass: &'a [f64],
    pub(crate) inv_mass: &'a [f64],
    pub(crate) inv_inertia: &'a [f64],
    pub(crate) material: &'a [MaterialId],
    pub(crate) reference: &'a granmix_grid::ReferencePositions,
    pub(crate) offsets: &'a [u32],
    pub(crate) neighbors: &'a [u32],
    pub(crate) bounds: &'a [u32],
    pub(crate) history: *mut ContactHistory,
    pub(crate) touching: *mut u8,
    pub(crate) wall_candidates: &'a [(u32, u32)],
    pub(crate) wall_history: *mut ContactHistory,
    pub(crate) planes: &'a [PlaneWall],
    pub(crate) table: &'a PairTable,
    pub(crate) law: &'a ContactLaw,
    /// The tools, their contact slots, slot masks and candidate lists, and the per-block loads.
    pub(crate) tools: &'a [Tool],
    pub(crate) mesh_slots: *mut MeshSlot,
    pub(crate) mesh_in_use: *mut u8,
    pub(crate) mesh_candidates: &'a MeshCandidates,
    pub(crate) block_loads: *mut ToolLoad,
    /// `true` when the pair stage takes the deferred path ([`deferring_pays`]), with its
    /// buffers (sized for the particles).
    pub(crate) deferred: bool,
    row_force: *mut DVec3,
    row_torque: *mut DVec3,
    row_contacts: *mut u32,
    row_first: *mut u32,
    reactions: *mut Vec<Reaction>,
}

// SAFETY: the raw parts are only turned into slices that no other thread of the team holds at
// the same time: the drift and the plane stage give each thread its own range of particles,
// the pair stage follows the chunk rule of `take_chunks`, and the stages are
// separated by the team's barrier. The arrays outlive the team's job (they are borrowed from the
// world for the whole run of steps).
#[allow(unsafe_code)]
unsafe impl Sync for TeamArrays<'_> {}

// The shared references in `TeamArrays` are of types that are `Sync` themselves: the
// `unsafe impl` above speaks for its raw pointers only.
const _: fn() = || {
    fn sync<T: Sync + ?Sized>() {}
    sync::<[Tool]>();
    sync::<MeshCandidates>();
    sync::<PairTable>();
    sync::<ContactLaw>();
    sync::<[PlaneWall]>();
    sync::<[MaterialId]>();
};

impl<'a> TeamArrays<'a> {
    /// The raw parts of `particles` and `contacts` (their lengths are checked against each
    /// other here, once, so that the stages may rely on them).
    /// `None` when the tools' slots or the block loads are not sized for the particles yet (the
    /// rayon path sizes them at the first force evaluation).
    pub(crate) fn new(
        particles: &'a mut ParticleSet,
        contacts: &'a mut ContactState,
        planes: &'a [PlaneWall],
        table: &'a PairTable,
        law: &'a ContactLaw,
        tools: &'a [Tool],
        block_loads: &'a mut Vec<ToolLoad>,
        threads: usize,
    ) -> Option<Self> {
        let n = particles.len();
        if !tools.is_empty() {
            let sized = contacts.mesh_slots.len() == n * MESH_SLOTS
                && contacts.mesh_slots_in_use.len() == n
                && block_loads.len() == n.div_ceil(MESH_BLOCK) * tools.len();
            if !sized {
                return None;
            }
        }
        let ParticleSet {
            position, velocity, omega, force, torque, radius, mass, inv_mass, inv_inertia, material, ..
        } = particles;
        for len in [velocity.len(), omega.len(), force.len(), torque.len(), radius.len(), mass.len()] {
            assert_eq!(len, n, "particle arrays of unequal length");
        }
        assert!(inv_mass.len() == n && inv_inertia.len() == n && material.len() == n);
        contacts.wall_history.resize(contacts.wall_candidates.len(), ContactHistory::ZERO);
        let ContactState {
            list,
            pair_history,
            pair_touching,
            wall_candidates,
            wall_history,
            mesh_slots,
            mesh_slots_in_use,
            mesh_candidates,
            pair_scratch,
            ..
        } = contacts;
        let (offsets, bounds) = (list.offsets(), list.chunks().bounds());
        let deferred = deferring_pays_on(offsets, bounds, threads);
        if deferred {
            pair_scratch.size_for(n);
        }
        let PairScratch { row_force, row_torque, row_contacts, row_first, reactions } = pair_scratch;
        assert!(offsets.len() == n + 1 && bounds.last().is_some_and(|&b| b as usize == n), "list of another size");
        assert!(pair_history.len() == offsets[n] as usize && pair_touching.len() == pair_history.len());
        assert!(wall_candidates.iter().all(|&(i, _)| (i as usize) < n));
        Some(Self {
            n,
            position: position.as_mut_ptr(),
            velocity: velocity.as_mut_ptr(),
            omega: omega.as_mut_ptr(),
            force: force.as_mut_ptr(),
            torque: torque.as_mut_ptr(),
            radius,
            mass,
            inv_mass,
            inv_inertia,
            material,
            reference: list.reference_positions(),
            offsets,
            neighbors: list.neighbors(),
            bounds,
            history: pair_history.as_mut_ptr(),
            touching: pair_touching.as_mut_ptr(),
            wall_candidates,
            wall_history: wall_history.as_mut_ptr(),
            planes,
            table,
            law,
            tools,
            mesh_slots: mesh_slots.as_mut_ptr(),
            mesh_in_use: mesh_slots_in_use.as_mut_ptr(),
            mesh_candidates,
            block_loads: block_loads.as_mut_ptr(),
            deferred,
            row_force: row_force.as_mut_ptr(),
            row_torque: row_torque.as_mut_ptr(),
            row_contacts: row_contacts.as_mut_ptr(),
            row_first: row_first.as_mut_ptr(),
            reactions: reactions.as_mut_ptr(),
        })
    }

    /// The blocks of [`MESH_BLOCK`] particles thread `index` of `threads` works on in the drift,
    /// the plane and the tool stage: each thread only ever touches its own particles there.
    pub(crate) fn share(&self, index: usize, threads: usize) -> std::ops::Range<usize> {
        let blocks = self.n.div_ceil(MESH_BLOCK);
        let block = |k: usize| (blocks * k / threads * MESH_BLOCK).min(self.n);
        block(index)..block(index + 1)
    }

    /// The first half kick and drift of the particles `range` (with the previous step's final
    /// half kick when `pending_kick`); returns their largest squared displacement.
    pub(crate) fn drift(&self, range: std::ops::Range<usize>, dt: f64, gravity: DVec3, pending_kick: bool) -> f64 {
        let (lo, len) = (range.start, range.len());
        assert!(range.end <= self.n);
        // SAFETY: `range` lies within the arrays (asserted); each thread drifts its own range
        // (`share`), and no other stage runs during the drift (the team's barrier).
        #[allow(unsafe_code)]
        let d = unsafe {
            crate::integrate::Drift {
                x: std::slice::from_raw_parts_mut(self.position.add(lo), len),
                v: std::slice::from_raw_parts_mut(self.velocity.add(lo), len),
                w: std::slice::from_raw_parts_mut(self.omega.add(lo), len),
                f: std::slice::from_raw_parts_mut(self.force.add(lo), len),
                t: std::slice::from_raw_parts_mut(self.torque.add(lo), len),
            }
        };
        let c = crate::integrate::BlockConstants {
            mass: &self.mass[range.clone()],
            inv_mass: &self.inv_mass[range.clone()],
            inv_inertia: &self.inv_inertia[range.clone()],
        };
        let reference = if self.reference.len() == self.n {
            self.reference.slice(range)
        } else {
            granmix_grid::ReferenceSlice::default()
        };
        crate::integrate::drift_block(d, c, reference, dt, gravity, pending_kick)
    }

    /// Positions, velocities and spins, read-only (while no thread drifts).
    pub(crate) fn motion(&self) -> (&[DVec3], &[DVec3], &[DVec3]) {
        let p = self.inputs(0.0);
        (p.position, p.velocity, p.omega)
    }

    /// The read-only inputs of a force stage (while no thread drifts).
    fn inputs(&self, dt: f64) -> PairInputs<'_> {
        // SAFETY: called only in the force stages, after the barrier that ends the drift and
        // before the one that starts the next: nothing writes positions, velocities or spins
        // while the slices live.
        #[allow(unsafe_code)]
        let (position, velocity, omega) = unsafe {
            (
                std::slice::from_raw_parts(self.position as *const DVec3, self.n),
                std::slice::from_raw_parts(self.velocity as *const DVec3, self.n),
                std::slice::from_raw_parts(self.omega as *const DVec3, self.n),
            )
        };
        PairInputs {
            position,
            velocity,
            omega,
            radius: self.radius,
            mass: self.mass,
            material: self.material,
            offsets: self.offsets,
            neighbors: self.neighbors,
            bounds: self.bounds,
            table: self.table,
            law: self.law,
            dt,
        }
    }
}

/// The chunk order of the team's pair stage ([`chunk_sequence`]).
pub(crate) fn team_chunk_order(arrays: &TeamArrays<'_>, out: &mut Vec<u32>) {
    chunk_sequence(arrays.bounds.len() - 1, out);
}

/// One thread's part of the direct pair stage: runs the chunks it takes ([`take_chunks`]).
/// Every particle receives the additions of the two-phase rayon stage in the same order: when
/// it lies in an odd chunk, the chunk below's before its own chunk's; in an even chunk, its own
/// chunk's before the chunk below's.
pub(crate) fn team_pair_stage(
    arrays: &TeamArrays<'_>,
    dt: f64,
    order: &[u32],
    next: &AtomicUsize,
    done: &[AtomicBool],
    barrier: &crate::team::SpinBarrier,
) {
    let inp = arrays.inputs(dt);
    take_chunks(inp.bounds.len() - 1, order, next, done, barrier, |k| {
        let (p0, p1, p2) = write_span(&inp, k);
        let (h0, h1) = (inp.offsets[p0] as usize, inp.offsets[p1] as usize);
        // SAFETY: within the arrays (`TeamArrays::new` checked the list against them). Chunk
        // `k` is taken by one thread only; its pairs are its own rows'; its particles
        // `[s_k, s_{k+2})` overlap only chunks `k - 1` and `k + 1`, and of each such pair the
        // odd chunk starts after the even one is `done` (`take_chunks`).
        #[allow(unsafe_code)]
        let (f, t, h, c) = unsafe {
            (
                std::slice::from_raw_parts_mut(arrays.force.add(p0), p2 - p0),
                std::slice::from_raw_parts_mut(arrays.torque.add(p0), p2 - p0),
                std::slice::from_raw_parts_mut(arrays.history.add(h0), h1 - h0),
                std::slice::from_raw_parts_mut(arrays.touching.add(h0), h1 - h0),
            )
        };
        run_chunk(&inp, k, f, t, h, c);
    });
}

/// Takes chunks in `order` from `next` until none is left and runs `work` on each: an odd
/// chunk once both its neighbours are `done`, and every chunk marked `done` after it (with
/// release, read with acquire), so that two chunks whose particles overlap never run at once.
fn take_chunks(
    nchunks: usize,
    order: &[u32],
    next: &AtomicUsize,
    done: &[AtomicBool],
    barrier: &crate::team::SpinBarrier,
    mut work: impl FnMut(usize),
) {
    while let Some(&k) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
        let k = k as usize;
        if k % 2 == 1 {
            for dep in [k - 1, k + 1].into_iter().filter(|&d| d < nchunks) {
                barrier.spin_until(|| done[dep].load(Ordering::Acquire));
            }
        }
        work(k);
        done[k].store(true, Ordering::Release);
    }
}

/// One thread's part of the plane stage: the plane contacts of the particles `range`.
pub(crate) fn team_plane_stage(arrays: &TeamArrays<'_>, dt: f64, range: std::ops::Range<usize>) {
    // As `plane_forces`: no planes, no plane stage (candidates may outlive removed planes until
    // the next rebuild).
    if arrays.planes.is_empty() {
        return;
    }
    let cands = arrays.wall_candidates;
    let c0 = cands.partition_point(|c| (c.0 as usize) < range.start);
    let c1 = cands.partition_point(|c| (c.0 as usize) < range.end);
    if c0 == c1 {
        return;
    }
    let inp = arrays.inputs(dt);
    let (lo, len) = (range.start, range.len());
    // SAFETY: each thread takes its own range of particles and the candidates of those
    // particles (the candidates are sorted by particle), so no two threads hold overlapping
    // slices; `range` lies within the arrays (`share`).
    #[allow(unsafe_code)]
    let (f, t, h) = unsafe {
        (
            std::slice::from_raw_parts_mut(arrays.force.add(lo), len),
            std::slice::from_raw_parts_mut(arrays.torque.add(lo), len),
            std::slice::from_raw_parts_mut(arrays.wall_history.add(c0), c1 - c0),
        )
    };
    plane_contacts(&inp, arrays.planes, lo, f, t, &cands[c0..c1], h);
}

/// Order in which the team takes the chunks: the even chunks, then the odd ones, each in list
/// order. An odd chunk waits only for its two neighbours, taken at least half the chunks before
/// it, so a thread moves on to the odd chunks while another still runs the last even ones.
fn chunk_sequence(nchunks: usize, out: &mut Vec<u32>) {
    out.clear();
    out.extend((0..nchunks as u32).step_by(2));
    out.extend((1..nchunks as u32).step_by(2));
}

/// Chunk `k`'s first particle, the first particle after it and the end of the particles it may
/// write: `s_k`, `s_{k+1}` and `s_{k+2}` (capped at the list's end).
fn write_span(inp: &PairInputs<'_>, k: usize) -> (usize, usize, usize) {
    let b = inp.bounds;
    (b[k] as usize, b[k + 1] as usize, b[(k + 2).min(b.len() - 1)] as usize)
}

/// One thread's part of the deferred pair stage on the team: the evaluation of the blocks of
/// rows it takes from `next_block`, then (after the barrier) the accumulation of the chunks it
/// takes ([`take_chunks`]; the accumulation writes what the direct stage's chunk writes, in the
/// same order).
#[allow(clippy::too_many_arguments)]
pub(crate) fn team_deferred_stage(
    arrays: &TeamArrays<'_>,
    dt: f64,
    next_block: &AtomicUsize,
    order: &[u32],
    next: &AtomicUsize,
    done: &[AtomicBool],
    barrier: &crate::team::SpinBarrier,
) {
    let inp = arrays.inputs(dt);
    let n = arrays.n;
    let nblocks = n.div_ceil(EVAL_BLOCK);
    loop {
        let b = next_block.fetch_add(1, Ordering::Relaxed);
        if b >= nblocks {
            break;
        }
        let (r0, r1) = (b * EVAL_BLOCK, ((b + 1) * EVAL_BLOCK).min(n));
        let (h0, h1) = (inp.offsets[r0] as usize, inp.offsets[r1] as usize);
        // SAFETY: block `b` is taken by one thread only (the counter); its rows, their pairs
        // and its reaction buffer are its own; all lie within the arrays (`TeamArrays::new`
        // checked the list and sized the buffers for `n` rows).
        #[allow(unsafe_code)]
        let (h, c, rows, reactions) = unsafe {
            (
                std::slice::from_raw_parts_mut(arrays.history.add(h0), h1 - h0),
                std::slice::from_raw_parts_mut(arrays.touching.add(h0), h1 - h0),
                RowOut {
                    force: std::slice::from_raw_parts_mut(arrays.row_force.add(r0), r1 - r0),
                    torque: std::slice::from_raw_parts_mut(arrays.row_torque.add(r0), r1 - r0),
                    contacts: std::slice::from_raw_parts_mut(arrays.row_contacts.add(r0), r1 - r0),
                    first: std::slice::from_raw_parts_mut(arrays.row_first.add(r0), r1 - r0),
                },
                &mut *arrays.reactions.add(b),
            )
        };
        evaluate_block(&inp, b, h, c, rows, reactions);
    }
    barrier.wait();
    // SAFETY: after the barrier nothing writes the row sums or the reactions until the stage
    // ends; they were sized for `n` rows and `nblocks` blocks.
    #[allow(unsafe_code)]
    let sums = unsafe {
        RowSums {
            force: std::slice::from_raw_parts(arrays.row_force as *const DVec3, n),
            torque: std::slice::from_raw_parts(arrays.row_torque as *const DVec3, n),
            contacts: std::slice::from_raw_parts(arrays.row_contacts as *const u32, n),
            first: std::slice::from_raw_parts(arrays.row_first as *const u32, n),
            reactions: std::slice::from_raw_parts(arrays.reactions as *const Vec<Reaction>, nblocks),
        }
    };
    take_chunks(inp.bounds.len() - 1, order, next, done, barrier, |k| {
        let (p0, _, p2) = write_span(&inp, k);
        // SAFETY: as in `team_pair_stage`: chunk `k` is one thread's, and of two chunks whose
        // particles overlap the odd one starts after the even one is `done`.
        #[allow(unsafe_code)]
        let (f, t) = unsafe {
            (
                std::slice::from_raw_parts_mut(arrays.force.add(p0), p2 - p0),
                std::slice::from_raw_parts_mut(arrays.torque.add(p0), p2 - p0),
            )
        };
        accumulate_chunk(&inp, &sums, k, f, t);
    });
}
