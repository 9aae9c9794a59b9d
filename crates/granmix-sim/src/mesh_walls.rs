//! Particle–tool contacts: triangle-mesh walls that may rotate.
//!
//! Each particle keeps up to [`MESH_SLOTS`] contact histories keyed by (tool, smooth patch), so a
//! sphere sliding across the triangles of one surface keeps its friction spring. Blocks of
//! particles run in parallel; the tool reactions (force, torque about the tool's axis) are summed
//! per fixed block and then over blocks in order, so they too are independent of the thread count.

use crate::particles::ParticleSet;
use glam::DVec3;
use granmix_contact::{contact_sphere_wall, ContactHistory, ContactLaw, MaterialId, PairTable, SphereState, WallPoint};
use granmix_grid::ReferencePositions;
use granmix_tool::{MeshContact, Pose, Tool, MAX_CONTACTS_PER_TOOL};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Most simultaneous tool contacts per particle.
pub const MESH_SLOTS: usize = 6;

/// Particles per parallel block (fixed: the reaction sums depend on it, never on threads).
pub(crate) const BLOCK: usize = 1024;

/// History of one particle–tool contact.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshSlot {
    /// `(tool << 32) | patch`, or [`MeshSlot::EMPTY`].
    pub key: u64,
    /// Contact state.
    pub history: ContactHistory,
}

impl MeshSlot {
    /// Key of an unused slot.
    pub const EMPTY: u64 = u64::MAX;
    /// An unused slot.
    pub const FREE: MeshSlot = MeshSlot { key: Self::EMPTY, history: ContactHistory::ZERO };
}

/// What the particles do to one tool at the last force evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ToolLoad {
    /// Force on the tool [N].
    pub force: DVec3,
    /// Torque on the tool about its rotation origin [N m].
    pub torque: DVec3,
    /// Torque about the tool's axis [N m]; for a stirrer, the torque the motor must supply is
    /// its negative when it opposes the rotation (see [`ToolLoad::power`]).
    pub axial_torque: f64,
    /// Power the tool transfers to the particles [W] (`-torque · ω`): positive when stirring.
    pub power: f64,
    /// Number of particle contacts.
    pub contacts: u32,
    /// Contacts whose particle centre is behind the (one-sided) surface.
    pub behind_surface: u32,
}

/// Candidate triangles of every particle and tool, kept between neighbour rebuilds so that a
/// step looks at the few triangles near each particle instead of the tool's triangle grid.
///
/// Built for each particle `i` with the reach `r_i + skin/2 + |x_i - x_ref_i| + budget`: until the
/// next neighbour rebuild a particle moves less than `skin/2` from its reference position
/// `x_ref_i`, so less than `skin/2 + |x_i - x_ref_i|` from where it was at the build, and the
/// list is rebuilt before any point of a tool moves more than `budget` from its pose at the
/// build. Every triangle that can come closer than `r_i` is listed, in ascending order, so the
/// contacts are the same as from the full grid, bit for bit. A derived cache: never saved,
/// rebuilt whenever it may not hold (after a neighbour rebuild, a new particle count, other
/// tools, a tool moved too far).
#[derive(Debug, Clone, Default)]
pub struct MeshCandidates {
    valid: bool,
    /// Particle count, tools and their triangle counts and poses at the build.
    particles: usize,
    triangles: Vec<usize>,
    poses: Vec<Pose>,
    /// Largest tool motion before a rebuild [m].
    budget: f64,
    /// One per [`BLOCK`] of particles.
    blocks: Vec<BlockCandidates>,
    /// Number of builds.
    builds: u64,
}

/// Candidates of one block: particle `k`'s triangles of tool `t` are
/// `tris[starts[k * nt + t] .. starts[k * nt + t + 1]]`.
#[derive(Debug, Clone, Default)]
pub(crate) struct BlockCandidates {
    starts: Vec<u32>,
    tris: Vec<u32>,
}

impl MeshCandidates {
    /// Marks the lists out of date (the neighbour list was rebuilt).
    pub fn invalidate(&mut self) {
        self.valid = false;
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Heap bytes held (capacities).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.blocks.capacity() * size_of::<BlockCandidates>()
            + self.blocks.iter().map(|b| (b.starts.capacity() + b.tris.capacity()) * 4).sum::<usize>()
            + self.triangles.capacity() * size_of::<usize>()
            + self.poses.capacity() * size_of::<Pose>()
    }

    /// `true` when the lists hold for these particles and tools at these poses.
    fn holds(&self, n: usize, tools: &[Tool], poses: &[Pose]) -> bool {
        self.valid
            && self.particles == n
            && self.triangles.len() == tools.len()
            && tools.iter().zip(&self.triangles).all(|(t, &k)| t.mesh.triangles.len() == k)
            && tools.iter().zip(poses).zip(&self.poses).all(|((t, p), q)| t.largest_displacement(p, q) <= self.budget)
    }

    /// Brings the lists up to date for the particles at their current positions and the tools
    /// at `poses`, if they do not hold; `skin` [m] is the Verlet skin of the neighbour list whose
    /// reference positions are `reference`.
    pub fn update(
        &mut self,
        particles: &ParticleSet,
        reference: &ReferencePositions,
        tools: &[Tool],
        poses: &[Pose],
        skin: f64,
    ) {
        let n = particles.len();
        if self.holds(n, tools, poses) {
            return;
        }
        let nt = tools.len();
        self.budget = 0.5 * skin;
        let budget = self.budget;
        let nblocks = n.div_ceil(BLOCK);
        self.blocks.resize_with(nblocks, BlockCandidates::default);
        let (position, radius) = (&particles.position, &particles.radius);
        self.blocks.par_iter_mut().enumerate().for_each(|(b, blk)| {
            blk.starts.clear();
            blk.tris.clear();
            let lo = b * BLOCK;
            let hi = (lo + BLOCK).min(n);
            for i in lo..hi {
                let x = position[i];
                let moved = if i < reference.len() { (x - reference.get(i)).length() } else { skin };
                let reach = radius[i] + 0.5 * skin + moved + budget;
                for (tool, pose) in tools.iter().zip(poses) {
                    blk.starts.push(blk.tris.len() as u32);
                    tool.triangles_near(x, reach, pose, &mut blk.tris);
                }
            }
            blk.starts.push(blk.tris.len() as u32);
            debug_assert_eq!(blk.starts.len(), (hi - lo) * nt + 1);
        });
        self.particles = n;
        self.triangles.clear();
        self.triangles.extend(tools.iter().map(|t| t.mesh.triangles.len()));
        self.poses.clear();
        self.poses.extend_from_slice(poses);
        self.valid = true;
        self.builds += 1;
    }
}

/// Bit `q` set when slot `q` of one particle's tool slots holds a contact.
pub(crate) fn slot_mask(slots: &[MeshSlot]) -> u8 {
    slots.iter().enumerate().filter(|(_, m)| m.key != MeshSlot::EMPTY).fold(0, |a, (q, _)| a | 1 << q)
}

/// The slots whose bits are set in `mask`, lowest first.
fn slots_of(mask: u8) -> impl Iterator<Item = usize> {
    (0..MESH_SLOTS).filter(move |&q| mask & (1 << q) != 0)
}

/// The lowest slot whose bit is clear in `mask`, if any.
fn first_free(mask: u8) -> Option<usize> {
    let q = (!mask).trailing_zeros() as usize;
    (q < MESH_SLOTS).then_some(q)
}

/// Poses of all tools at time `t`.
pub fn tool_poses(tools: &[Tool], t: f64, out: &mut Vec<Pose>) {
    out.clear();
    out.extend(tools.iter().map(|tool| tool.motion.pose(t)));
}

/// Adds all particle–tool forces and torques; writes the tool loads to `loads`. `candidates`
/// must hold for the particles and poses ([`MeshCandidates::update`]).
pub fn mesh_forces(
    particles: &mut ParticleSet,
    slots: &mut [MeshSlot],
    in_use: &mut Vec<u8>,
    candidates: &MeshCandidates,
    tools: &[Tool],
    poses: &[Pose],
    time: f64,
    table: &PairTable,
    law: &ContactLaw,
    dt: f64,
    block_loads: &mut Vec<ToolLoad>,
    loads: &mut Vec<ToolLoad>,
) {
    let nt = tools.len();
    loads.clear();
    loads.resize(nt, ToolLoad::default());
    if nt == 0 {
        return;
    }
    let n = particles.len();
    let nblocks = n.div_ceil(BLOCK);
    debug_assert!(candidates.holds(n, tools, poses));
    block_loads.clear();
    block_loads.resize(nblocks * nt, ToolLoad::default());
    if in_use.len() != n {
        in_use.clear();
        in_use.extend(slots.chunks(MESH_SLOTS).map(slot_mask));
    }
    let ParticleSet { position, velocity, omega, force, torque, radius, mass, material, .. } = particles;
    let inp = MeshInputs { position, velocity, omega, radius, mass, material, tools, poses, time, table, law, dt };
    force
        .par_chunks_mut(BLOCK)
        .zip(torque.par_chunks_mut(BLOCK))
        .zip(slots.par_chunks_mut(BLOCK * MESH_SLOTS))
        .zip(block_loads.par_chunks_mut(nt))
        .zip(candidates.blocks.par_iter())
        .zip(in_use.par_chunks_mut(BLOCK))
        .enumerate()
        .for_each(|(b, (((((f, t), s), bl), cands), used))| mesh_block(&inp, b, f, t, s, bl, cands, used));
    sum_tool_loads(tools, poses, block_loads, loads);
}

/// Adds the blocks' loads of each tool in block order into `loads`, with their axial torques and
/// powers.
pub(crate) fn sum_tool_loads(tools: &[Tool], poses: &[Pose], block_loads: &[ToolLoad], loads: &mut Vec<ToolLoad>) {
    let nt = tools.len();
    let nblocks = block_loads.len() / nt.max(1);
    loads.clear();
    loads.resize(nt, ToolLoad::default());
    for b in 0..nblocks {
        for tid in 0..nt {
            let bl = block_loads[b * nt + tid];
            let l = &mut loads[tid];
            l.force += bl.force;
            l.torque += bl.torque;
            l.contacts += bl.contacts;
            l.behind_surface += bl.behind_surface;
        }
    }
    for (tid, tool) in tools.iter().enumerate() {
        let (_, axis) = tool.motion.axis();
        let l = &mut loads[tid];
        l.axial_torque = l.torque.dot(axis);
        l.power = -l.torque.dot(poses[tid].omega);
    }
}

/// What the tool contacts of a block read.
pub(crate) struct MeshInputs<'a> {
    pub(crate) position: &'a [DVec3],
    pub(crate) velocity: &'a [DVec3],
    pub(crate) omega: &'a [DVec3],
    pub(crate) radius: &'a [f64],
    pub(crate) mass: &'a [f64],
    pub(crate) material: &'a [MaterialId],
    pub(crate) tools: &'a [Tool],
    pub(crate) poses: &'a [Pose],
    pub(crate) time: f64,
    pub(crate) table: &'a PairTable,
    pub(crate) law: &'a ContactLaw,
    pub(crate) dt: f64,
}

/// The tool contacts of block `b` of particles: `f`, `t`, `s` and `used` are the block's forces,
/// torques, slots and slot masks, `bl` its loads of each tool.
#[allow(clippy::too_many_arguments)]
pub(crate) fn mesh_block(
    inp: &MeshInputs<'_>,
    b: usize,
    f: &mut [DVec3],
    t: &mut [DVec3],
    s: &mut [MeshSlot],
    bl: &mut [ToolLoad],
    cands: &BlockCandidates,
    used: &mut [u8],
) {
    let MeshInputs { position, velocity, omega, radius, mass, material, tools, poses, time, table, law, dt } = *inp;
    let nt = tools.len();
    let mut buf = [MeshContact::NONE; MAX_CONTACTS_PER_TOOL];
    for k in 0..f.len() {
        let my = &mut s[k * MESH_SLOTS..(k + 1) * MESH_SLOTS];
        // Most particles are far from every tool: no candidate and no history to free.
        if cands.starts[k * nt] == cands.starts[(k + 1) * nt] {
            if used[k] != 0 {
                my.fill(MeshSlot::FREE);
                used[k] = 0;
            }
            continue;
        }
        let i = b * BLOCK + k;
        let x = position[i];
        let r = radius[i];
        // Slots in use (bit q: `my[q]` holds a contact) and those met in this step; only
        // these slots are read, so a particle with one contact touches one slot.
        let held = used[k];
        debug_assert_eq!(held, slot_mask(my));
        let mut seen = 0u8;
        let sphere = SphereState { position: x, velocity: velocity[i], omega: omega[i], radius: r, mass: mass[i] };
        for (tid, (tool, pose)) in tools.iter().zip(poses).enumerate() {
            let q = k * nt + tid;
            let near = &cands.tris[cands.starts[q] as usize..cands.starts[q + 1] as usize];
            if near.is_empty() || !tool.is_active(time) {
                continue;
            }
            let nc = tool.contacts_among(x, r, pose, near, &mut buf);
            for c in &buf[..nc] {
                let key = ((tid as u64) << 32) | c.patch as u64;
                let slot = match slots_of(held | seen).find(|&q| my[q].key == key) {
                    Some(q) => q,
                    // The lowest free slot, as a scan for an empty key would find.
                    None => match first_free(held | seen) {
                        Some(q) => {
                            my[q] = MeshSlot { key, history: ContactHistory::ZERO };
                            q
                        }
                        // More simultaneous contacts than slots: the extra one acts
                        // without history (it cannot happen with smooth patches of
                        // one tool below MAX_CONTACTS_PER_TOOL per tool).
                        None => usize::MAX,
                    },
                };
                let mut scratch = ContactHistory::ZERO;
                let hist = if slot == usize::MAX {
                    &mut scratch
                } else {
                    seen |= 1 << slot;
                    &mut my[slot].history
                };
                let wall =
                    WallPoint { normal: c.normal, distance: c.distance, velocity: c.velocity, omega: pose.omega };
                let params = table.get(material[i], tool.material);
                if let Some(out) = contact_sphere_wall(law, params, &sphere, &wall, hist, dt) {
                    f[k] += out.force_on_i;
                    t[k] += out.torque_on_i;
                    let load = &mut bl[tid];
                    load.force -= out.force_on_i;
                    load.torque += (c.point - pose.origin).cross(-out.force_on_i);
                    load.contacts += 1;
                    if c.distance < 0.0 {
                        load.behind_surface += 1;
                    }
                }
            }
        }
        // A contact not met in this step has ended.
        for q in slots_of(held & !seen) {
            my[q] = MeshSlot::FREE;
        }
        used[k] = seen;
    }
}

/// One thread's part of the tool stage on the engine's team: the tool contacts of the particles
/// `range` (whole blocks, [`crate::forces::TeamArrays::share`]) with the tools at `poses`
/// (time `time` [s]); each block's loads are reset and summed afresh.
pub(crate) fn team_mesh_stage(
    arrays: &crate::forces::TeamArrays<'_>,
    poses: &[Pose],
    time: f64,
    dt: f64,
    range: std::ops::Range<usize>,
) {
    let tools = arrays.tools;
    let nt = tools.len();
    if nt == 0 || range.is_empty() {
        return;
    }
    debug_assert!(range.start.is_multiple_of(BLOCK) && (range.end.is_multiple_of(BLOCK) || range.end == arrays.n));
    let (position, velocity, omega) = arrays.motion();
    let inp = MeshInputs {
        position,
        velocity,
        omega,
        radius: arrays.radius,
        mass: arrays.mass,
        material: arrays.material,
        tools,
        poses,
        time,
        table: arrays.table,
        law: arrays.law,
        dt,
    };
    for b in range.start / BLOCK..range.end.div_ceil(BLOCK) {
        let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(arrays.n));
        let len = hi - lo;
        // SAFETY: block `b` lies within the arrays (`TeamArrays::new` checked the slots, masks
        // and block loads against the particle count) and belongs to this thread's share alone;
        // no other stage runs on it meanwhile (the forces of a thread's particles are written
        // only by that thread after the pair stage's barrier).
        #[allow(unsafe_code)]
        let (f, t, s, bl, used) = unsafe {
            (
                std::slice::from_raw_parts_mut(arrays.force.add(lo), len),
                std::slice::from_raw_parts_mut(arrays.torque.add(lo), len),
                std::slice::from_raw_parts_mut(arrays.mesh_slots.add(lo * MESH_SLOTS), len * MESH_SLOTS),
                std::slice::from_raw_parts_mut(arrays.block_loads.add(b * nt), nt),
                std::slice::from_raw_parts_mut(arrays.mesh_in_use.add(lo), len),
            )
        };
        bl.fill(ToolLoad::default());
        mesh_block(&inp, b, f, t, s, bl, &arrays.mesh_candidates.blocks[b], used);
    }
}

impl MeshCandidates {
    /// `true` when the lists hold for `n` particles and the tools at `poses` (no update due).
    pub(crate) fn hold_for(&self, n: usize, tools: &[Tool], poses: &[Pose]) -> bool {
        self.holds(n, tools, poses) && self.blocks.len() == n.div_ceil(BLOCK)
    }
}
