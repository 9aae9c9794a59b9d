//! Particle–tool contacts: triangle-mesh walls that may rotate.
//!
//! Each particle keeps up to [`MESH_SLOTS`] contact histories keyed by (tool, smooth patch), so a
//! sphere sliding across the triangles of one surface keeps its friction spring. Blocks of
//! particles run in parallel; the tool reactions (force, torque about the tool's axis) are summed
//! per fixed block and then over blocks in order, so they too are independent of the thread count.

use crate::particles::ParticleSet;
use glam::DVec3;
use granmix_contact::{contact_sphere_wall, ContactHistory, ContactLaw, PairTable, SphereState, WallPoint};
use granmix_tool::{MeshContact, Pose, Tool, MAX_CONTACTS_PER_TOOL};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Most simultaneous tool contacts per particle.
pub const MESH_SLOTS: usize = 6;

/// Particles per parallel block (fixed: the reaction sums depend on it, never on threads).
const BLOCK: usize = 1024;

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
struct BlockCandidates {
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
    pub fn update(&mut self, particles: &ParticleSet, reference: &[DVec3], tools: &[Tool], poses: &[Pose], skin: f64) {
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
                let moved = reference.get(i).map_or(skin, |r| (x - *r).length());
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
    force
        .par_chunks_mut(BLOCK)
        .zip(torque.par_chunks_mut(BLOCK))
        .zip(slots.par_chunks_mut(BLOCK * MESH_SLOTS))
        .zip(block_loads.par_chunks_mut(nt))
        .zip(candidates.blocks.par_iter())
        .zip(in_use.par_chunks_mut(BLOCK))
        .enumerate()
        .for_each(|(b, (((((f, t), s), bl), cands), used))| {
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
                let mut seen = [false; MESH_SLOTS];
                let sphere =
                    SphereState { position: x, velocity: velocity[i], omega: omega[i], radius: r, mass: mass[i] };
                for (tid, (tool, pose)) in tools.iter().zip(poses).enumerate() {
                    let q = k * nt + tid;
                    let near = &cands.tris[cands.starts[q] as usize..cands.starts[q + 1] as usize];
                    if near.is_empty() || !tool.is_active(time) {
                        continue;
                    }
                    let nc = tool.contacts_among(x, r, pose, near, &mut buf);
                    for c in &buf[..nc] {
                        let key = ((tid as u64) << 32) | c.patch as u64;
                        let slot = match my.iter().position(|m| m.key == key) {
                            Some(q) => q,
                            None => match my.iter().position(|m| m.key == MeshSlot::EMPTY) {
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
                            seen[slot] = true;
                            &mut my[slot].history
                        };
                        let wall = WallPoint {
                            normal: c.normal,
                            distance: c.distance,
                            velocity: c.velocity,
                            omega: pose.omega,
                        };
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
                for (q, m) in my.iter_mut().enumerate() {
                    if !seen[q] && m.key != MeshSlot::EMPTY {
                        *m = MeshSlot::FREE;
                    }
                }
                used[k] = slot_mask(my);
            }
        });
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
