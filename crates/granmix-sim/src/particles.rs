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
        let n = self.len();
        debug_assert!(order.len() <= n);
        let keep = order.len();
        let PermuteScratch { seen, full } = scratch;
        let words = n.div_ceil(64);
        let mark = |seen: &mut [u64], k: usize| seen[k / 64] |= 1 << (k % 64);
        let marked = |seen: &[u64], k: usize| seen[k / 64] & (1 << (k % 64)) != 0;
        seen.clear();
        seen.resize(words, 0);
        // An order that drops slots, completed into a permutation of all the slots.
        let full = if keep < n {
            for &o in order {
                mark(seen, o as usize);
            }
            full.clear();
            full.extend_from_slice(order);
            full.extend((0..n as u32).filter(|&k| !marked(seen, k as usize)));
            seen.fill(0);
            &full[..]
        } else {
            *full = Vec::new();
            order
        };
        // Along each cycle of the permutation, every field at once, with no copy of the arrays:
        // slot `j` takes slot `full[j]`, and the cycle's first slot is kept aside.
        for s in 0..n {
            if marked(seen, s) || full[s] as usize == s {
                continue;
            }
            let first = Slot::take(self, s);
            let mut j = s;
            loop {
                mark(seen, j);
                let o = full[j] as usize;
                if o == s {
                    first.put(self, j);
                    break;
                }
                assert!(!marked(seen, o), "an ordering must name every particle once (slot {o} twice)");
                self.move_slot(o, j);
                j = o;
            }
        }
        let shrink = |capacity: usize| !capacity_fits(capacity, keep);
        macro_rules! keep_first {
            ($($field:ident),*) => {$(
                self.$field.truncate(keep);
                if shrink(self.$field.capacity()) {
                    self.$field.shrink_to_fit();
                }
            )*};
        }
        keep_first!(id, position, velocity, omega, force, torque, radius, mass, inv_mass, inv_inertia, material);
    }

    /// Copies every field of slot `from` into slot `to`.
    #[inline]
    fn move_slot(&mut self, from: usize, to: usize) {
        self.id[to] = self.id[from];
        self.position[to] = self.position[from];
        self.velocity[to] = self.velocity[from];
        self.omega[to] = self.omega[from];
        self.force[to] = self.force[from];
        self.torque[to] = self.torque[from];
        self.radius[to] = self.radius[from];
        self.mass[to] = self.mass[from];
        self.inv_mass[to] = self.inv_mass[from];
        self.inv_inertia[to] = self.inv_inertia[from];
        self.material[to] = self.material[from];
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
    /// A bit per slot: moved already (or named by an order that drops some).
    seen: Vec<u64>,
    /// An order that drops slots, completed into a permutation by the dropped slots.
    full: Vec<u32>,
}

impl PermuteScratch {
    /// Heap bytes held (capacities).
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.full.capacity() * size_of::<u32>() + self.seen.capacity() * size_of::<u64>()
    }
}

/// Every field of one particle slot, kept aside while a cycle of a reorder moves the others.
struct Slot {
    id: ParticleId,
    vectors: [DVec3; 5],
    scalars: [f64; 4],
    material: MaterialId,
}

impl Slot {
    fn take(p: &ParticleSet, k: usize) -> Self {
        Self {
            id: p.id[k],
            vectors: [p.position[k], p.velocity[k], p.omega[k], p.force[k], p.torque[k]],
            scalars: [p.radius[k], p.mass[k], p.inv_mass[k], p.inv_inertia[k]],
            material: p.material[k],
        }
    }

    fn put(&self, p: &mut ParticleSet, k: usize) {
        p.id[k] = self.id;
        [p.position[k], p.velocity[k], p.omega[k], p.force[k], p.torque[k]] = self.vectors;
        [p.radius[k], p.mass[k], p.inv_mass[k], p.inv_inertia[k]] = self.scalars;
        p.material[k] = self.material;
    }
}

/// `true` when a buffer of `capacity` elements holds `len` with at most an eighth to spare.
fn capacity_fits(capacity: usize, len: usize) -> bool {
    capacity >= len && capacity <= len + len / 8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numbered(n: usize) -> ParticleSet {
        let mut p = ParticleSet::new();
        for k in 0..n {
            let x = k as f64;
            p.push(ParticleInit {
                position: DVec3::new(x, 2.0 * x, -x),
                velocity: DVec3::splat(x + 0.5),
                omega: DVec3::new(-x, 0.0, x),
                radius: 1e-3 * (1.0 + x),
                density: 1000.0 + x,
                material: MaterialId((k % 3) as u16),
            });
            p.force[k] = DVec3::new(x, x, 1.0);
            p.torque[k] = DVec3::new(0.0, x, x);
        }
        p
    }

    /// An order that names a slot twice is refused instead of walking a cycle for ever.
    #[test]
    #[should_panic(expected = "an ordering must name every particle once")]
    fn an_order_naming_a_slot_twice_is_refused() {
        numbered(3).permute(&[1, 1, 2], &mut PermuteScratch::default());
    }

    /// Reordering in place gives, field by field, what gathering every field through a copy
    /// gives: for the identity, a reversal, shuffles with long and short cycles, and orders that
    /// drop slots.
    #[test]
    fn a_reorder_in_place_gives_what_a_gather_through_a_copy_gives() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut below = |n: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n as u64) as usize
        };
        let mut scratch = PermuteScratch::default();
        for case in 0..200 {
            let n = 1 + below(200);
            let mut order: Vec<u32> = (0..n as u32).collect();
            match case % 4 {
                0 => {}
                1 => order.reverse(),
                2 => {
                    for k in (1..n).rev() {
                        order.swap(k, below(k + 1));
                    }
                }
                _ => {
                    // A few local swaps, then some slots dropped.
                    for _ in 0..n / 4 {
                        let k = below(n);
                        order.swap(k, (k + 1).min(n - 1));
                    }
                    order.retain(|_| below(5) != 0);
                }
            }
            let before = numbered(n);
            let gather = |v: &[DVec3]| order.iter().map(|&o| v[o as usize]).collect::<Vec<_>>();
            let gather_s = |v: &[f64]| order.iter().map(|&o| v[o as usize]).collect::<Vec<_>>();
            let mut p = before.clone();
            p.permute(&order, &mut scratch);
            assert_eq!(p.id, order.iter().map(|&o| before.id[o as usize]).collect::<Vec<_>>(), "case {case}");
            assert_eq!(p.position, gather(&before.position), "case {case}");
            assert_eq!(p.velocity, gather(&before.velocity));
            assert_eq!(p.omega, gather(&before.omega));
            assert_eq!(p.force, gather(&before.force));
            assert_eq!(p.torque, gather(&before.torque));
            assert_eq!(p.radius, gather_s(&before.radius));
            assert_eq!(p.mass, gather_s(&before.mass));
            assert_eq!(p.inv_mass, gather_s(&before.inv_mass));
            assert_eq!(p.inv_inertia, gather_s(&before.inv_inertia));
            assert_eq!(p.material, order.iter().map(|&o| before.material[o as usize]).collect::<Vec<_>>());
            assert!(
                p.position.capacity() <= order.len() + order.len() / 8,
                "case {case}: a set that lost slots is shrunk"
            );
        }
    }
}
