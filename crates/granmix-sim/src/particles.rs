//! Particle storage: one array per field (structure of arrays).

use glam::DVec3;
use granmix_contact::MaterialId;
use serde::{Deserialize, Serialize};

/// Persistent identity of a particle; survives reordering. Index newtype.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ParticleId(pub u32);

/// What is needed to insert one sphere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleInit {
    /// Centre [m].
    pub position: DVec3,
    /// Velocity [m/s].
    pub velocity: DVec3,
    /// Angular velocity [rad/s].
    pub omega: DVec3,
    /// Radius [m].
    pub radius: f64,
    /// True density [kg/m³].
    pub density: f64,
    /// Material (also the species for analysis).
    pub material: MaterialId,
}

/// All particles, one array per field. Index `i` is the particle's current slot (it changes when
/// particles are reordered by cell); `id[i]` is its persistent identity.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ParticleSet {
    /// Persistent identity.
    pub id: Vec<ParticleId>,
    /// Centre position [m].
    pub position: Vec<DVec3>,
    /// Velocity [m/s].
    pub velocity: Vec<DVec3>,
    /// Angular velocity [rad/s].
    pub omega: Vec<DVec3>,
    /// Force accumulator [N].
    pub force: Vec<DVec3>,
    /// Torque accumulator [N m].
    pub torque: Vec<DVec3>,
    /// Radius [m].
    pub radius: Vec<f64>,
    /// Mass [kg].
    pub mass: Vec<f64>,
    /// Inverse mass [1/kg].
    pub inv_mass: Vec<f64>,
    /// Inverse moment of inertia of a solid sphere, `1 / (2/5 m R²)` [1/(kg m²)].
    pub inv_inertia: Vec<f64>,
    /// Material.
    pub material: Vec<MaterialId>,
    next_id: u32,
}

impl ParticleSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// `true` if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Adds a sphere and returns its id.
    pub fn push(&mut self, p: ParticleInit) -> ParticleId {
        let mass = p.density * 4.0 / 3.0 * std::f64::consts::PI * p.radius.powi(3);
        let id = ParticleId(self.next_id);
        self.next_id += 1;
        self.id.push(id);
        self.position.push(p.position);
        self.velocity.push(p.velocity);
        self.omega.push(p.omega);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.radius.push(p.radius);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / (0.4 * mass * p.radius * p.radius));
        self.material.push(p.material);
        id
    }

    /// Reorders every field so that new slot `k` holds old slot `order[k]`; slots not named in
    /// `order` are dropped (how particles leave the simulation).
    pub fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch) {
        debug_assert!(order.len() <= self.len());
        permute_vec(&mut self.id, order, &mut scratch.ids);
        permute_vec(&mut self.position, order, &mut scratch.vectors);
        permute_vec(&mut self.velocity, order, &mut scratch.vectors);
        permute_vec(&mut self.omega, order, &mut scratch.vectors);
        permute_vec(&mut self.force, order, &mut scratch.vectors);
        permute_vec(&mut self.torque, order, &mut scratch.vectors);
        permute_vec(&mut self.radius, order, &mut scratch.scalars);
        permute_vec(&mut self.mass, order, &mut scratch.scalars);
        permute_vec(&mut self.inv_mass, order, &mut scratch.scalars);
        permute_vec(&mut self.inv_inertia, order, &mut scratch.scalars);
        permute_vec(&mut self.material, order, &mut scratch.materials);
    }

    /// One more than the largest id ever given out (ids are dense from 0).
    pub fn id_capacity(&self) -> usize {
        self.next_id as usize
    }

    /// Largest radius [m] (0 for an empty set).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    /// Heap bytes held by the arrays (capacities).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let vectors = [&self.position, &self.velocity, &self.omega, &self.force, &self.torque];
        let scalars = [&self.radius, &self.mass, &self.inv_mass, &self.inv_inertia];
        vectors.iter().map(|v| v.capacity() * size_of::<DVec3>()).sum::<usize>()
            + scalars.iter().map(|v| v.capacity() * size_of::<f64>()).sum::<usize>()
            + self.id.capacity() * size_of::<ParticleId>()
            + self.material.capacity() * size_of::<MaterialId>()
    }
}

/// Reusable buffers for [`ParticleSet::permute`].
#[derive(Debug, Clone, Default)]
pub struct PermuteScratch {
    ids: Vec<ParticleId>,
    vectors: Vec<DVec3>,
    scalars: Vec<f64>,
    materials: Vec<MaterialId>,
}

impl PermuteScratch {
    /// Heap bytes held (capacities).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.ids.capacity() * size_of::<ParticleId>()
            + self.vectors.capacity() * size_of::<DVec3>()
            + self.scalars.capacity() * size_of::<f64>()
            + self.materials.capacity() * size_of::<MaterialId>()
    }
}

/// `v[k] = old v[order[k]]`, through a reusable buffer (in parallel).
pub(crate) fn permute_vec<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32], scratch: &mut Vec<T>) {
    use rayon::prelude::*;
    let n = order.len();
    scratch.clear();
    if !capacity_fits(scratch.capacity(), n) {
        // A fresh buffer of the exact size: growth by doubling, or a set that lost particles,
        // would leave arrays holding up to twice what they use.
        *scratch = Vec::new();
        scratch.reserve_exact(n);
    }
    scratch.par_extend(order.par_iter().map(|&o| v[o as usize]));
    std::mem::swap(v, scratch);
    if !capacity_fits(scratch.capacity(), n) {
        *scratch = Vec::new();
    }
}

/// `true` when a buffer of `capacity` elements holds `len` with at most an eighth to spare.
fn capacity_fits(capacity: usize, len: usize) -> bool {
    capacity >= len && capacity <= len + len / 8
}
