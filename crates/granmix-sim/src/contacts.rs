//! Contact bookkeeping: the Verlet list, the per-pair contact history that lives beside it, and
//! the per-(particle, wall) history. History survives neighbour rebuilds and particle
//! reordering: before a rebuild every active contact is stored under its pair of persistent
//! [`ParticleId`]s, and each new pair looks its state up again.

use crate::forces::PairScratch;
use crate::mesh_walls::{slot_mask, MeshCandidates, MeshSlot, MESH_SLOTS};
use crate::particles::{ParticleId, ParticleSet, PermuteScratch};
use crate::walls::PlaneWall;
use crate::world::RemovedParticle;
use granmix_contact::ContactHistory;
use granmix_grid::{CellGrid, NeighborList, NonFiniteParticle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// A contact history keyed by the persistent ids of its pair, in canonical orientation (`a < b`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CarriedContact {
    /// Smaller id.
    pub a: ParticleId,
    /// Larger id.
    pub b: ParticleId,
    /// State as seen from `a`.
    pub history: ContactHistory,
}

/// Heap bytes the engine holds for its particles, by what they hold: capacities of the arrays,
/// not their lengths, so that it is what the allocator gave out (tool meshes not counted).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MemoryUse {
    /// Particle arrays (`ParticleSet`) [bytes].
    pub particles: usize,
    /// Verlet list: offsets, neighbours, reference positions, build blocks, force chunks [bytes].
    pub neighbor_list: usize,
    /// Pair contact histories and touching flags [bytes].
    pub pair_histories: usize,
    /// Plane-wall and tool contact histories and the wall candidates [bytes].
    pub wall_histories: usize,
    /// Buffers reused by neighbour rebuilds: history carry-over, permutation, cell grid [bytes].
    pub scratch: usize,
}

impl MemoryUse {
    /// Sum of the parts [bytes].
    pub fn total(&self) -> usize {
        self.particles + self.neighbor_list + self.pair_histories + self.wall_histories + self.scratch
    }
}

/// Wall-clock time of the parts of the neighbour rebuilds, summed over rebuilds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RebuildTimes {
    /// Collecting the touching pairs' histories by id.
    pub collect: Duration,
    /// Binning, ordering and permuting the particles and their wall and tool histories.
    pub sort: Duration,
    /// Building the Verlet list.
    pub list: Duration,
    /// Finding the plane-wall candidates.
    pub walls: Duration,
    /// Carrying the pair histories over into the new list.
    pub carry: Duration,
}

/// Neighbour list plus contact histories.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ContactState {
    /// Verlet half list over the current particle order.
    pub list: NeighborList,
    /// History of pair `p` of `list` (oriented from `i` to `j`); zero for a pair that did not
    /// touch at the last force evaluation.
    pub pair_history: Vec<ContactHistory>,
    /// 1 if pair `p` touched at the last force evaluation.
    pub pair_touching: Vec<u8>,
    /// History of plane-wall candidate `k` (`wall_candidates[k]`), one per candidate; zero
    /// for a candidate not in contact at the last force evaluation. A particle–plane pair that
    /// is not a candidate cannot touch before the next rebuild, so it holds no history
    /// ([`plane_history`](Self::plane_history) reads one by particle and plane).
    pub wall_history: Vec<ContactHistory>,
    /// Number of plane walls the candidates and histories are for.
    pub n_planes: usize,
    /// Tool contact histories of particle `i` at `i * MESH_SLOTS ..`; empty until the first
    /// force evaluation with a tool (a world without tools holds none).
    pub mesh_slots: Vec<MeshSlot>,
    /// `(particle, plane)` pairs closer than `R + skin` at the last build, sorted.
    pub wall_candidates: Vec<(u32, u32)>,
    /// Candidate tool triangles of each particle (derived, never saved).
    #[serde(skip)]
    pub mesh_candidates: MeshCandidates,
    /// Wall-clock time of the rebuilds' parts, summed (not saved).
    #[serde(skip)]
    pub rebuild_times: RebuildTimes,
    /// Per particle, a bit per tool slot in use (derived from `mesh_slots`, never saved; empty
    /// when out of date). When not empty it must hold exactly the slots whose key is not
    /// empty: the tool stage reads and chooses slots through it. Clear it after changing
    /// `mesh_slots` by hand.
    #[serde(skip)]
    pub mesh_slots_in_use: Vec<u8>,
    /// Buffers of the deferred pair stage (derived, never saved).
    #[serde(skip)]
    pub(crate) pair_scratch: PairScratch,
    /// The touching pairs collected at a rebuild, per block of [`COLLECT_BLOCK`] particles; their
    /// histories stay in `pair_history` meanwhile ([`CarriedBlock`]).
    #[serde(skip)]
    carried: Vec<CarriedBlock>,
    #[serde(skip)]
    order: Vec<u32>,
    #[serde(skip)]
    slot_of_id: Vec<u32>,
    /// Plane contacts with a history, by id and plane, kept through a rebuild.
    #[serde(skip)]
    plane_carried: Vec<(ParticleId, u32, ContactHistory)>,
    #[serde(skip)]
    mesh_scratch: Vec<MeshSlot>,
}

impl ContactState {
    /// Heap bytes held (capacities), split as [`MemoryUse`] counts them; `particles` is left 0.
    pub fn memory_use(&self) -> MemoryUse {
        use std::mem::size_of;
        let history = size_of::<ContactHistory>();
        MemoryUse {
            particles: 0,
            neighbor_list: self.list.memory_bytes(),
            pair_histories: self.pair_history.capacity() * history + self.pair_touching.capacity(),
            wall_histories: self.wall_history.capacity() * history
                + self.mesh_slots.capacity() * size_of::<MeshSlot>()
                + self.wall_candidates.capacity() * size_of::<(u32, u32)>()
                + self.mesh_candidates.memory_bytes()
                + self.mesh_slots_in_use.capacity(),
            scratch: self.pair_scratch.memory_bytes()
                + self.carried.iter().map(CarriedBlock::memory_bytes).sum::<usize>()
                + self.carried.capacity() * size_of::<CarriedBlock>()
                + (self.order.capacity() + self.slot_of_id.capacity()) * size_of::<u32>()
                + self.plane_carried.capacity() * size_of::<(ParticleId, u32, ContactHistory)>()
                + self.mesh_scratch.capacity() * size_of::<MeshSlot>(),
        }
    }

    /// History of particle `i` against plane wall `w` (zero when they are not in contact).
    pub fn plane_history(&self, i: usize, w: usize) -> ContactHistory {
        match self.wall_candidates.binary_search(&(i as u32, w as u32)) {
            Ok(k) => self.wall_history.get(k).copied().unwrap_or(ContactHistory::ZERO),
            Err(_) => ContactHistory::ZERO,
        }
    }

    /// Converts plane histories laid out by particle and plane (particle `i` against plane `w`
    /// at `i * n_planes + w`, as checkpoint format 2 stored them) into one per candidate. Does
    /// nothing when the histories are already one per candidate.
    pub fn adopt_plane_history_by_particle(&mut self, n_particles: usize) {
        let np = self.n_planes;
        if self.wall_history.len() == self.wall_candidates.len() || self.wall_history.len() != n_particles * np {
            return;
        }
        let by_particle = std::mem::take(&mut self.wall_history);
        self.wall_history =
            self.wall_candidates.iter().map(|&(i, w)| by_particle[i as usize * np + w as usize]).collect();
    }

    /// `true` when the list must be rebuilt (some particle moved more than half the skin).
    pub fn needs_rebuild(&self, particles: &ParticleSet) -> Result<bool, NonFiniteParticle> {
        if self.is_stale(particles) {
            return Ok(true);
        }
        self.list.needs_rebuild(&particles.position)
    }

    /// `true` when the list was built for another particle count.
    pub fn is_stale(&self, particles: &ParticleSet) -> bool {
        self.list.offsets().len() != particles.len() + 1
    }

    /// Every active pair contact keyed by ids (sorted), e.g. for checkpoints and tests.
    pub fn active_contacts(&self, particles: &ParticleSet) -> Vec<CarriedContact> {
        let mut out = Vec::new();
        collect_active(&self.list, &self.pair_history, &self.pair_touching, particles, &mut out);
        out
    }

    /// Reorders particles (into cell order, or the given `order`: new slot `k` holds old slot
    /// `order[k]`), rebuilds the list with `skin` [m] and carries every contact history over.
    /// `grid` and `scratch` are reusable buffers.
    pub fn rebuild(
        &mut self,
        particles: &mut ParticleSet,
        planes: &[PlaneWall],
        skin: f64,
        grid: &mut CellGrid,
        scratch: &mut PermuteScratch,
        order: Option<&[u32]>,
    ) {
        self.rebuild_removing(particles, planes, skin, grid, scratch, order, None, &mut Vec::new());
    }

    /// [`rebuild`](Self::rebuild) that also takes out every particle whose centre lies below
    /// `sink.0` [m], appending them to `removed` stamped with time `sink.1` [s] (lowest first,
    /// then by id, so the record does not depend on the particle order).
    pub fn rebuild_removing(
        &mut self,
        particles: &mut ParticleSet,
        planes: &[PlaneWall],
        skin: f64,
        grid: &mut CellGrid,
        scratch: &mut PermuteScratch,
        order: Option<&[u32]>,
        sink: Option<(f64, f64)>,
        removed: &mut Vec<RemovedParticle>,
    ) {
        if let Some(o) = order {
            // Checked before anything moves: the histories are rearranged in place from here on.
            assert_eq!(o.len(), particles.len(), "an ordering must name every particle once");
        }
        self.set_plane_count(planes.len());
        self.mesh_candidates.invalidate();
        // The tool slots in use are carried through the reorder (and stay valid).
        let mut slots_in_use = std::mem::take(&mut self.mesh_slots_in_use);
        let mut carried = std::mem::take(&mut self.carried);
        let t0 = Instant::now();
        let histories_cleared =
            collect_touching(&self.list, &mut self.pair_history, &self.pair_touching, particles, &mut carried);
        let t1 = Instant::now();
        self.rebuild_times.collect += t1 - t0;

        // Plane contacts by id: the new candidates find them again after the reorder.
        self.plane_carried.clear();
        if self.wall_history.len() == self.wall_candidates.len() {
            for (&(i, w), h) in self.wall_candidates.iter().zip(&self.wall_history) {
                if *h != ContactHistory::ZERO {
                    self.plane_carried.push((particles.id[i as usize], w, *h));
                }
            }
        }

        let n = particles.len();
        let mut removed_any = false;
        let cell = 2.0 * particles.max_radius() + skin;
        if n > 0 {
            grid.bin(&particles.position, cell);
            let order_is_grids = order.is_none();
            let mut leaving = Vec::new();
            if let Some((z, time)) = sink {
                let p = &*particles;
                leaving.extend((0..n).filter(|&i| p.position[i].z < z));
                if !leaving.is_empty() {
                    removed_any = true;
                    leaving.sort_by(|&a, &b| p.position[a].z.total_cmp(&p.position[b].z).then(p.id[a].cmp(&p.id[b])));
                    removed.extend(leaving.iter().map(|&i| RemovedParticle {
                        id: p.id[i],
                        time,
                        material: p.material[i],
                        mass: p.mass[i],
                        radius: p.radius[i],
                    }));
                }
            }
            // The grid's own cell order is used as it is; an order of the caller's, or one that
            // drops the leavers, is kept in a buffer of its own for this rebuild.
            self.order.clear();
            let order: &[u32] = match order {
                None if !removed_any => {
                    self.order = Vec::new();
                    grid.cell_order()
                }
                given => {
                    let p = &*particles;
                    match given {
                        Some(o) => self.order.extend_from_slice(o),
                        None => self.order.extend_from_slice(grid.cell_order()),
                    }
                    if let Some((z, _)) = sink.filter(|_| removed_any) {
                        self.order.retain(|&o| p.position[o as usize].z >= z);
                    }
                    &self.order
                }
            };
            particles.permute(order, scratch);
            // Particles inserted since the last build sit at the end, with no tool contacts yet.
            // A world without tools holds no tool slots at all.
            if !self.mesh_slots.is_empty() {
                let before = self.mesh_slots.len() / MESH_SLOTS;
                if slots_in_use.len() != before {
                    slots_in_use.clear();
                    slots_in_use.extend(self.mesh_slots.chunks(MESH_SLOTS).map(slot_mask));
                }
                self.mesh_slots.resize(n * MESH_SLOTS, MeshSlot::FREE);
                slots_in_use.resize(n, 0);
                permute_slots(&mut self.mesh_slots, &mut slots_in_use, order, &mut self.mesh_scratch);
                self.mesh_slots_in_use = slots_in_use;
            }
            if order_is_grids && !removed_any {
                // The particles are now in the grid's own cell order: the same grid, renumbered.
                grid.adopt_cell_order();
            } else {
                grid.bin(&particles.position, cell);
            }
        }
        let n = particles.len();
        if !self.mesh_slots.is_empty() {
            self.mesh_slots.resize(n * MESH_SLOTS, MeshSlot::FREE);
            if self.mesh_slots_in_use.len() != n {
                self.mesh_slots_in_use.clear();
            }
        }
        // The remaining particles are in the cell order of the grid binned before the removal;
        // the grid binned after it spans a smaller box, so its cells can order them differently
        // and the build may not rely on cell order (it would skip pairs whose later particle
        // lies in an earlier cell).
        let sorted_by_cell = n > 0 && order.is_none() && !removed_any;
        let t2 = Instant::now();
        self.rebuild_times.sort += t2 - t1;
        self.list.build_with(grid, &particles.position, &particles.radius, skin, sorted_by_cell);
        let t3 = Instant::now();
        self.rebuild_times.list += t3 - t2;
        self.wall_candidates.clear();
        for (i, (x, r)) in particles.position.iter().zip(&particles.radius).enumerate() {
            for (w, plane) in planes.iter().enumerate() {
                if plane.distance(*x) < r + skin {
                    self.wall_candidates.push((i as u32, w as u32));
                }
            }
        }

        let carrying_pairs = carried.iter().any(|b| !b.ids.is_empty());
        if carrying_pairs || !self.plane_carried.is_empty() {
            // Slot of every persistent id after the reorder.
            self.slot_of_id.clear();
            self.slot_of_id.resize(particles.id_capacity(), u32::MAX);
            for (k, id) in particles.id.iter().enumerate() {
                self.slot_of_id[id.0 as usize] = k as u32;
            }
        }
        self.wall_history.clear();
        self.wall_history.resize(self.wall_candidates.len(), ContactHistory::ZERO);
        for &(id, w, h) in &self.plane_carried {
            let slot = self.slot_of_id[id.0 as usize];
            // A plane contact is closer than R, so it is a candidate again unless it left.
            if let Ok(k) = self.wall_candidates.binary_search(&(slot, w)) {
                self.wall_history[k] = h;
            }
        }

        let t4 = Instant::now();
        self.rebuild_times.walls += t4 - t3;
        let pairs = self.list.pair_count();
        // The collection left every history zero but the touching pairs', which it moved to the
        // front of their block's range; a list that outgrew its histories gets room with
        // little headroom (doubling would hold up to twice the pairs for the rest of the run).
        if !histories_cleared {
            self.pair_history = Vec::new();
        }
        if self.pair_history.capacity() < pairs {
            self.pair_history.reserve_exact(pairs + pairs / 32 - self.pair_history.len());
        }
        if self.pair_history.len() < pairs {
            self.pair_history.resize(pairs, ContactHistory::ZERO);
        }
        if self.pair_touching.capacity() < pairs {
            self.pair_touching = Vec::new();
            self.pair_touching.reserve_exact(pairs + pairs / 32);
        }
        zero_fill(&mut self.pair_touching, pairs, 0);
        if carrying_pairs {
            assert!(pairs < CarriedBlock::MOVED as usize, "more pairs than a carried contact can address");
            // Each carried contact is found in the (sorted) row of its lower slot: the
            // searches in parallel, the moves after.
            let offsets = self.list.offsets();
            let neighbors = self.list.neighbors();
            let slot_of_id = &self.slot_of_id;
            carried.par_iter_mut().for_each(|block| {
                block.at.clear();
                let count = block.ids.len();
                if block.at.capacity() < count || block.at.capacity() > count + count / 4 {
                    block.at = Vec::with_capacity(count);
                }
                block.at.extend(block.ids.iter().map(|&(a, b)| {
                    let (sa, sb) = (slot_of_id[a.0 as usize], slot_of_id[b.0 as usize]);
                    if sa == u32::MAX || sb == u32::MAX {
                        return CarriedBlock::GONE; // a partner left the simulation
                    }
                    let (lo, hi) = (sa.min(sb), sa.max(sb));
                    let row = offsets[lo as usize] as usize..offsets[lo as usize + 1] as usize;
                    // The history was seen from `a`; from the new list's `i` when `a` is first.
                    let flip = if sa > sb { CarriedBlock::FLIP } else { 0 };
                    neighbors[row.clone()]
                        .binary_search(&hi)
                        .map_or(CarriedBlock::GONE, |k| (row.start + k) as u32 | flip)
                }));
            });
            move_carried(&mut self.pair_history, &mut self.pair_touching, &mut carried);
        }
        self.pair_history.truncate(pairs);
        self.carried = carried;
        self.rebuild_times.carry += t4.elapsed();
    }

    /// Keeps the plane candidates and histories consistent with the number of planes: another
    /// number drops them (the next rebuild finds the candidates of the new planes).
    pub fn set_plane_count(&mut self, n_planes: usize) {
        if n_planes != self.n_planes {
            self.n_planes = n_planes;
            self.wall_history.clear();
            self.wall_candidates.clear();
        }
    }
}

/// Particles per block of the parallel collection of touching pairs at a rebuild.
const COLLECT_BLOCK: usize = 2048;

/// The touching pairs of one block of [`COLLECT_BLOCK`] particles, collected at a rebuild. Their
/// histories are not copied out: they stay in the pair histories, moved to the front of the
/// block's range of pairs (`start ..`, in the order of `ids`), until the new list's pairs take
/// them, so that a rebuild holds 12 bytes a touching pair beside the histories, not 60.
#[derive(Debug, Clone, Default)]
struct CarriedBlock {
    /// First pair of the block in the list the contacts were collected from.
    start: u32,
    /// Ids of the pair `(i, j)` as that list oriented it: the history is as seen from `i`.
    ids: Vec<(ParticleId, ParticleId)>,
    /// Pair index each contact goes to in the new list, [`Self::FLIP`] set when the new list
    /// orients the pair the other way; [`Self::GONE`] when it holds no such pair.
    at: Vec<u32>,
}

impl CarriedBlock {
    /// No pair in the new list (a partner left the simulation).
    const GONE: u32 = u32::MAX;
    /// Set in `at` when the history must be seen from the other partner.
    const FLIP: u32 = 1 << 31;
    /// In `at`, a contact already moved (while [`move_carried`] runs).
    const MOVED: u32 = Self::FLIP - 1;

    fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.ids.capacity() * size_of::<(ParticleId, ParticleId)>() + self.at.capacity() * size_of::<u32>()
    }
}

/// Collects the active contacts, using the touching flags to skip the many near-miss pairs: each
/// block of [`COLLECT_BLOCK`] particles moves its touching pairs' histories to the front of its
/// own range of `history` and records their ids in its [`CarriedBlock`], the blocks in parallel.
/// Every other history is zero afterwards (near-miss pairs hold none); returns `false`,
/// collecting nothing and moving nothing, when the list does not match the particles.
fn collect_touching(
    list: &NeighborList,
    history: &mut [ContactHistory],
    touching: &[u8],
    particles: &ParticleSet,
    out: &mut Vec<CarriedBlock>,
) -> bool {
    out.iter_mut().for_each(|b| b.ids.clear());
    let n = particles.len();
    if history.len() != list.pair_count() || touching.len() != history.len() || list.offsets().len() != n + 1 {
        return false;
    }
    out.resize_with(n.div_ceil(COLLECT_BLOCK), Default::default);
    collect_blocks(list, history, touching, particles, 0, out);
    true
}

/// [`collect_touching`] for the blocks of `out`, the first being block `first`, halving the
/// range in parallel; `history` starts at the first pair of block `first`.
fn collect_blocks(
    list: &NeighborList,
    history: &mut [ContactHistory],
    touching: &[u8],
    particles: &ParticleSet,
    first: usize,
    out: &mut [CarriedBlock],
) {
    let n = particles.len();
    let offsets = list.offsets();
    let row = |b: usize| (b * COLLECT_BLOCK).min(n);
    if out.len() > 1 {
        let mid = out.len() / 2;
        let split = (offsets[row(first + mid)] - offsets[row(first)]) as usize;
        let (hl, hr) = history.split_at_mut(split);
        let (ol, or) = out.split_at_mut(mid);
        rayon::join(
            || collect_blocks(list, hl, touching, particles, first, ol),
            || collect_blocks(list, hr, touching, particles, first + mid, or),
        );
        return;
    }
    let Some(block) = out.first_mut() else { return };
    let neighbors = list.neighbors();
    let h0 = offsets[row(first)] as usize;
    block.start = h0 as u32;
    // Room for the block's touching pairs with little to spare: grown by doubling, the buffers
    // would hold up to twice the touching pairs' ids for the rest of the run.
    let pairs = offsets[row(first)] as usize..offsets[row(first + 1)] as usize;
    let count = touching[pairs].iter().filter(|&&t| t != 0).count();
    if block.ids.capacity() < count || block.ids.capacity() > count + count / 4 {
        block.ids = Vec::new();
        block.ids.reserve_exact(count + count / 16);
    }
    // The k-th contact moves to `h0 + k`, never after where it was.
    let mut front = 0;
    for i in row(first)..row(first + 1) {
        let idi = particles.id[i];
        for p in offsets[i] as usize..offsets[i + 1] as usize {
            if touching[p] == 0 || history[p - h0] == ContactHistory::ZERO {
                continue;
            }
            history[front] = std::mem::replace(&mut history[p - h0], ContactHistory::ZERO);
            front += 1;
            block.ids.push((idi, particles.id[neighbors[p] as usize]));
        }
    }
}

/// Moves every carried history from the front of its block's range, where
/// [`collect_touching`] left it, to its pair in the new list (`at`), flipped where the new list
/// orients the pair the other way, and sets that pair's touching flag; a history with no pair is
/// dropped. Every place a history leaves ends zero unless another arrives there. The moves are in
/// place: before a history is written over one not yet moved, that one is picked up and moved
/// next, so that no copy of the histories is needed.
fn move_carried(history: &mut [ContactHistory], touching: &mut [u8], blocks: &mut [CarriedBlock]) {
    // Where a pair index holds a history still to move: the block and the contact's index in
    // it. A history mostly moves within its block or to the next, so `near` is tried first.
    let pending_at = |blocks: &[CarriedBlock], p: usize, near: usize| -> Option<(usize, usize)> {
        let within =
            |b: usize| blocks[b].start as usize <= p && blocks.get(b + 1).is_none_or(|next| p < next.start as usize);
        let b = if within(near) {
            near
        } else if near + 1 < blocks.len() && within(near + 1) {
            near + 1
        } else {
            blocks.partition_point(|b| b.start as usize <= p).checked_sub(1)?
        };
        let k = p - blocks[b].start as usize;
        (k < blocks[b].at.len() && blocks[b].at[k] != MOVED).then_some((b, k))
    };
    const MOVED: u32 = CarriedBlock::MOVED;
    for b in 0..blocks.len() {
        for k in 0..blocks[b].at.len() {
            if blocks[b].at[k] == MOVED {
                continue;
            }
            let (mut b, mut k) = (b, k);
            let src = blocks[b].start as usize + k;
            let mut value = std::mem::replace(&mut history[src], ContactHistory::ZERO);
            loop {
                let at = std::mem::replace(&mut blocks[b].at[k], MOVED);
                if at == CarriedBlock::GONE {
                    break;
                }
                let dst = (at & !CarriedBlock::FLIP) as usize;
                let h = if at & CarriedBlock::FLIP != 0 { value.flipped() } else { value };
                touching[dst] = 1;
                match pending_at(blocks, dst, b) {
                    Some((nb, nk)) => {
                        value = std::mem::replace(&mut history[dst], h);
                        (b, k) = (nb, nk);
                    }
                    None => {
                        history[dst] = h;
                        break;
                    }
                }
            }
        }
    }
}

/// Reorders the tool slots (`MESH_SLOTS` per particle) and their in-use masks by `order` (new
/// particle `k` is old `order[k]`), moving only the particles that hold a contact: a free
/// particle's slots are all [`MeshSlot::FREE`], so the rest of the array needs no copy.
/// `moved` keeps the moving particles' slots meanwhile.
fn permute_slots(slots: &mut Vec<MeshSlot>, in_use: &mut Vec<u8>, order: &[u32], moved: &mut Vec<MeshSlot>) {
    moved.clear();
    for &o in order {
        let o = o as usize;
        if in_use[o] != 0 {
            moved.extend_from_slice(&slots[o * MESH_SLOTS..(o + 1) * MESH_SLOTS]);
        }
    }
    for (o, &u) in in_use.iter().enumerate() {
        if u != 0 {
            slots[o * MESH_SLOTS..(o + 1) * MESH_SLOTS].fill(MeshSlot::FREE);
        }
    }
    let old_mask = std::mem::take(in_use);
    slots.truncate(order.len() * MESH_SLOTS);
    in_use.extend(order.iter().map(|&o| old_mask[o as usize]));
    let mut blocks = moved.chunks_exact(MESH_SLOTS);
    for (k, &u) in in_use.iter().enumerate() {
        if u != 0 {
            let block = blocks.next().expect("one moved block per particle in use");
            slots[k * MESH_SLOTS..(k + 1) * MESH_SLOTS].copy_from_slice(block);
        }
    }
    debug_assert!(blocks.next().is_none());
}

/// Sets `v` to `len` copies of `value`, in parallel over what it already holds.
fn zero_fill<T: Copy + Send + Sync>(v: &mut Vec<T>, len: usize, value: T) {
    v.truncate(len);
    v.par_chunks_mut(8192).for_each(|c| c.fill(value));
    v.resize(len, value);
}

fn collect_active(
    list: &NeighborList,
    history: &[ContactHistory],
    touching: &[u8],
    particles: &ParticleSet,
    out: &mut Vec<CarriedContact>,
) {
    out.clear();
    if history.len() != list.pair_count()
        || touching.len() != history.len()
        || list.offsets().len() != particles.len() + 1
    {
        return;
    }
    for (p, (i, j)) in list.pairs().enumerate() {
        let h = history[p];
        if touching[p] != 0 && h != ContactHistory::ZERO {
            let (idi, idj) = (particles.id[i], particles.id[j]);
            out.push(if idi < idj {
                CarriedContact { a: idi, b: idj, history: h }
            } else {
                CarriedContact { a: idj, b: idi, history: h.flipped() }
            });
        }
    }
    out.sort_unstable_by_key(|c| (c.a, c.b));
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// A small deterministic generator (xorshift) for the shuffles below.
    struct Shuffler(u64);

    impl Shuffler {
        fn below(&mut self, n: usize) -> usize {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 % n as u64) as usize
        }
    }

    fn history(k: usize) -> ContactHistory {
        let x = k as f64 + 1.0;
        ContactHistory { shear: DVec3::new(x, -x, 0.5 * x), rolling_torque: DVec3::new(0.25 * x, x, -2.0 * x) }
    }

    /// The in-place moves give what moving every history through a copy gives, whatever the
    /// chains and cycles of destinations over sources, with flips, contacts that go and a list
    /// that grows or shrinks.
    #[test]
    fn carried_histories_moved_in_place_land_where_a_copy_would_put_them() {
        let mut rng = Shuffler(0x9e37_79b9_7f4a_7c15);
        for case in 0..400 {
            let old_len = 1 + rng.below(300);
            let new_len = 1 + rng.below(300);
            let len = old_len.max(new_len);
            // Blocks of the old list: contiguous ranges, each with its carried contacts at the front.
            let mut blocks = Vec::new();
            let mut start = 0;
            while start < old_len {
                let size = (1 + rng.below(40)).min(old_len - start);
                let count = rng.below(size + 1);
                blocks.push((start, count));
                start += size;
            }
            let total: usize = blocks.iter().map(|b| b.1).sum();
            // Distinct destinations in the new list for the contacts that stay.
            let mut free: Vec<usize> = (0..new_len).collect();
            let mut history_of = vec![ContactHistory::ZERO; len];
            let mut expected = vec![ContactHistory::ZERO; len];
            let mut expected_touching = vec![0u8; len];
            let mut carried = Vec::new();
            let mut k = 0;
            for &(start, count) in &blocks {
                let mut at = Vec::new();
                for c in 0..count {
                    let h = history(k);
                    history_of[start + c] = h;
                    k += 1;
                    if free.is_empty() || rng.below(10) == 0 {
                        at.push(CarriedBlock::GONE);
                        continue;
                    }
                    let dst = free.swap_remove(rng.below(free.len()));
                    let flip = rng.below(2) == 1;
                    expected[dst] = if flip { h.flipped() } else { h };
                    expected_touching[dst] = 1;
                    at.push(dst as u32 | if flip { CarriedBlock::FLIP } else { 0 });
                }
                carried.push(CarriedBlock {
                    start: start as u32,
                    ids: vec![(ParticleId(0), ParticleId(1)); count],
                    at,
                });
            }
            assert_eq!(k, total);
            let mut touching = vec![0u8; len];
            move_carried(&mut history_of, &mut touching, &mut carried);
            assert_eq!(history_of, expected, "case {case}: histories");
            assert_eq!(touching, expected_touching, "case {case}: touching flags");
        }
    }
}
