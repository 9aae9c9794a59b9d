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

/// Poses of all tools at time `t`.
pub fn tool_poses(tools: &[Tool], t: f64, out: &mut Vec<Pose>) {
    out.clear();
    out.extend(tools.iter().map(|tool| tool.motion.pose(t)));
}

/// Adds all particle–tool forces and torques; writes the tool loads to `loads`.
pub fn mesh_forces(
    particles: &mut ParticleSet,
    slots: &mut [MeshSlot],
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
    block_loads.clear();
    block_loads.resize(nblocks * nt, ToolLoad::default());
    let ParticleSet { position, velocity, omega, force, torque, radius, mass, material, .. } = particles;
    force
        .par_chunks_mut(BLOCK)
        .zip(torque.par_chunks_mut(BLOCK))
        .zip(slots.par_chunks_mut(BLOCK * MESH_SLOTS))
        .zip(block_loads.par_chunks_mut(nt))
        .enumerate()
        .for_each(|(b, (((f, t), s), bl))| {
            let mut buf = [MeshContact::NONE; MAX_CONTACTS_PER_TOOL];
            for k in 0..f.len() {
                let i = b * BLOCK + k;
                let x = position[i];
                let r = radius[i];
                let my = &mut s[k * MESH_SLOTS..(k + 1) * MESH_SLOTS];
                let mut seen = [false; MESH_SLOTS];
                let sphere =
                    SphereState { position: x, velocity: velocity[i], omega: omega[i], radius: r, mass: mass[i] };
                for (tid, (tool, pose)) in tools.iter().zip(poses).enumerate() {
                    if !tool.is_active(time) {
                        continue;
                    }
                    let nc = tool.contacts(x, r, pose, &mut buf);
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
