//! Per-species figures of a bed and the thief-sample (slab) profile.
//!
//! [`species_stats`] gives, for each particle material of a [`World`], the count, mass, mean
//! centre height, kinetic energy and particle–particle contacts per particle: the figures that
//! show a bed segregating or one species left behind by the stirrer. [`slab_profile`] is the
//! virtual thief probe: the mass fraction of one material (the API) in horizontal slabs.

use crate::particles::ParticleSet;
use crate::World;
use granmix_contact::MaterialId;

/// Figures of the particles of one material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeciesStats {
    /// The material.
    pub material: MaterialId,
    /// Number of particles [-].
    pub count: usize,
    /// Total mass [kg].
    pub mass: f64,
    /// Mean centre height `<z>` [m] (number average).
    pub mean_height: f64,
    /// Translational kinetic energy `Σ ½ m v²` [J].
    pub kinetic_energy: f64,
    /// Rotational kinetic energy `Σ ½ I ω²` [J].
    pub rotational_energy: f64,
    /// Touching particle–particle contacts per particle of this material [-] (a contact with
    /// a particle of another material counts for both; walls and tools are not counted).
    pub contacts_per_particle: f64,
}

/// The figures of each particle material present in `world`, in material order.
///
/// Contacts are the touching pairs of the neighbour list, so they are counted only once the
/// list has been built (by the first step, or `Pipeline::rebuild_with_order`).
///
/// ```
/// use granmix_sim::{diagnostics::species_stats, settle, Pipeline};
/// let (mut world, params) = settle::settle_case(4, false);
/// Pipeline::new().run(&mut world, &params, 100).unwrap();
/// let s = species_stats(&world);
/// assert_eq!(s.len(), 1);
/// assert_eq!(s[0].count, 512);
/// assert!((s[0].mean_height - world.mean_height()).abs() < 1e-15);
/// assert!((s[0].kinetic_energy - world.kinetic_energy()).abs() <= 1e-12 * world.kinetic_energy());
/// ```
pub fn species_stats(world: &World) -> Vec<SpeciesStats> {
    let p = &world.particles;
    let mut materials: Vec<MaterialId> = p.material.clone();
    materials.sort_unstable();
    materials.dedup();
    let slot = |m: MaterialId| materials.binary_search(&m).expect("every particle material is listed");
    let mut out: Vec<SpeciesStats> = materials
        .iter()
        .map(|&material| SpeciesStats {
            material,
            count: 0,
            mass: 0.0,
            mean_height: 0.0,
            kinetic_energy: 0.0,
            rotational_energy: 0.0,
            contacts_per_particle: 0.0,
        })
        .collect();
    for i in 0..p.len() {
        let s = &mut out[slot(p.material[i])];
        s.count += 1;
        s.mass += p.mass[i];
        s.mean_height += p.position[i].z;
        s.kinetic_energy += 0.5 * p.mass[i] * p.velocity[i].length_squared();
        s.rotational_energy += 0.5 * p.omega[i].length_squared() / p.inv_inertia[i];
    }
    for (i, j) in world.contacts.list.pairs() {
        let rs = p.radius[i] + p.radius[j];
        if (p.position[i] - p.position[j]).length_squared() < rs * rs {
            out[slot(p.material[i])].contacts_per_particle += 1.0;
            out[slot(p.material[j])].contacts_per_particle += 1.0;
        }
    }
    for s in &mut out {
        let n = s.count as f64;
        s.mean_height /= n;
        s.contacts_per_particle /= n;
    }
    out
}

/// One horizontal slab of a thief-sample profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slab {
    /// Bottom of the slab [m].
    pub z_lo: f64,
    /// Top of the slab [m].
    pub z_hi: f64,
    /// Number of particles with their centre in the slab [-].
    pub count: usize,
    /// Mass of those particles [kg].
    pub mass: f64,
    /// Mass of those of the sampled material [kg].
    pub material_mass: f64,
}

impl Slab {
    /// Mass fraction of the sampled material [-]; `None` for an empty slab.
    pub fn fraction(&self) -> Option<f64> {
        (self.mass > 0.0).then(|| self.material_mass / self.mass)
    }
}

/// The thief-sample profile of `world`: see [`slab_profile_of`].
pub fn slab_profile(world: &World, material: MaterialId, z_lo: f64, z_hi: f64, slabs: usize) -> Vec<Slab> {
    slab_profile_of(&world.particles, material, z_lo, z_hi, slabs)
}

/// The mass fraction of `material` (e.g. the API) in `slabs` horizontal slabs of equal height
/// between `z_lo` and `z_hi` [m], bottom first, as a thief probe pushed down through the bed
/// would sample it. A particle belongs to the slab holding its centre (`z_lo ≤ z < z_hi`, the
/// top slab closed at `z_hi`); particles outside `[z_lo, z_hi]` are left out. An empty range
/// or `slabs = 0` gives no slabs.
///
/// ```
/// use glam::DVec3;
/// use granmix_contact::MaterialId;
/// use granmix_sim::diagnostics::slab_profile_of;
/// use granmix_sim::{ParticleInit, ParticleSet};
/// let mut p = ParticleSet::new();
/// for (z, m) in [(0.005, 0), (0.006, 1), (0.015, 1)] {
///     p.push(ParticleInit {
///         position: DVec3::new(0.0, 0.0, z),
///         velocity: DVec3::ZERO,
///         omega: DVec3::ZERO,
///         radius: 1e-3,
///         density: 1500.0,
///         material: MaterialId(m),
///     });
/// }
/// let slabs = slab_profile_of(&p, MaterialId(1), 0.0, 0.02, 2);
/// assert_eq!(slabs[0].fraction(), Some(0.5));
/// assert_eq!(slabs[1].fraction(), Some(1.0));
/// ```
pub fn slab_profile_of(particles: &ParticleSet, material: MaterialId, z_lo: f64, z_hi: f64, slabs: usize) -> Vec<Slab> {
    if slabs == 0 || z_hi.partial_cmp(&z_lo) != Some(std::cmp::Ordering::Greater) {
        return Vec::new();
    }
    let h = (z_hi - z_lo) / slabs as f64;
    let mut out: Vec<Slab> = (0..slabs)
        .map(|k| Slab {
            z_lo: z_lo + k as f64 * h,
            z_hi: if k + 1 == slabs { z_hi } else { z_lo + (k + 1) as f64 * h },
            count: 0,
            mass: 0.0,
            material_mass: 0.0,
        })
        .collect();
    for ((x, m), mat) in particles.position.iter().zip(&particles.mass).zip(&particles.material) {
        if !(x.z >= z_lo && x.z <= z_hi) {
            continue;
        }
        let k = (((x.z - z_lo) / h) as usize).min(slabs - 1);
        let s = &mut out[k];
        s.count += 1;
        s.mass += m;
        if *mat == material {
            s.material_mass += m;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ParticleInit, Pipeline, StepParams};
    use glam::DVec3;
    use granmix_contact::{ContactLaw, Interaction, Material, PairTableBuilder};

    fn particle(z: f64, x: f64, v: f64, radius: f64, material: u16) -> ParticleInit {
        ParticleInit {
            position: DVec3::new(x, 0.0, z),
            velocity: DVec3::new(v, 0.0, 0.0),
            omega: DVec3::ZERO,
            radius,
            density: 1000.0,
            material: MaterialId(material),
        }
    }

    fn world(particles: ParticleSet) -> World {
        let mat = Material { youngs_modulus: 1e7, poisson_ratio: 0.3, density: 1000.0 };
        let it = Interaction { restitution: 0.5, friction: 0.5, rolling_friction: 0.0, cohesion_energy_density: 0.0 };
        let table = PairTableBuilder::new(vec![mat, mat, mat])
            .pair(MaterialId(0), MaterialId(0), it)
            .pair(MaterialId(0), MaterialId(2), it)
            .pair(MaterialId(2), MaterialId(2), it)
            .pair(MaterialId(0), MaterialId(1), it)
            .pair(MaterialId(1), MaterialId(1), it)
            .pair(MaterialId(1), MaterialId(2), it)
            .build()
            .unwrap();
        World::new(particles, vec![], table, ContactLaw::paper())
    }

    #[test]
    fn species_figures_of_a_hand_built_set() {
        let r = 1e-3;
        let mut p = ParticleSet::new();
        // Material 0: a touching pair at z = 0.01 (1.9 mm apart) moving at 1 m/s.
        p.push(particle(0.01, 0.0, 1.0, r, 0));
        p.push(particle(0.01, 1.9e-3, 1.0, r, 0));
        // Material 2: two at rest at z = 0.03 and 0.05, far from everything.
        p.push(particle(0.03, 0.05, 0.0, r, 2));
        p.push(particle(0.05, 0.10, 0.0, r, 2));
        // Material 0: one more at z = 0.01 touching the second (1.9 mm further), at rest.
        p.push(particle(0.01, 3.8e-3, 0.0, r, 0));
        let mut w = world(p);
        w.gravity = DVec3::ZERO;
        Pipeline::new().rebuild_with_order(&mut w, &StepParams::new(1e-7, 1e-3), None).unwrap();
        let s = species_stats(&w);
        assert_eq!(s.len(), 2);
        let m = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert_eq!((s[0].material, s[0].count), (MaterialId(0), 3));
        assert_eq!((s[1].material, s[1].count), (MaterialId(2), 2));
        assert!((s[0].mass - 3.0 * m).abs() < 1e-15 * m);
        assert!((s[0].mean_height - 0.01).abs() < 1e-15);
        assert!((s[1].mean_height - 0.04).abs() < 1e-15);
        assert!((s[0].kinetic_energy - m).abs() < 1e-12 * m, "two particles at 1 m/s: 2 · ½ m");
        assert_eq!(s[1].kinetic_energy, 0.0);
        // Two contacts among three particles: four contact ends.
        assert!((s[0].contacts_per_particle - 4.0 / 3.0).abs() < 1e-15);
        assert_eq!(s[1].contacts_per_particle, 0.0);
    }

    #[test]
    fn slab_fractions_of_a_hand_built_set() {
        let mut p = ParticleSet::new();
        // Bottom slab [0, 1 cm): two excipient (material 0) and one API (material 1) of twice the radius.
        p.push(particle(0.002, 0.0, 0.0, 1e-3, 0));
        p.push(particle(0.004, 0.01, 0.0, 1e-3, 0));
        p.push(particle(0.006, 0.02, 0.0, 2e-3, 1));
        // Middle slab [1, 2 cm): empty. Top slab [2, 3 cm]: one API exactly at the top.
        p.push(particle(0.03, 0.0, 0.0, 1e-3, 1));
        // Outside the range: left out.
        p.push(particle(0.05, 0.0, 0.0, 1e-3, 1));
        p.push(particle(-0.001, 0.0, 0.0, 1e-3, 0));
        let slabs = slab_profile_of(&p, MaterialId(1), 0.0, 0.03, 3);
        assert_eq!(slabs.len(), 3);
        assert_eq!(slabs.iter().map(|s| s.count).collect::<Vec<_>>(), vec![3, 0, 1]);
        let f = slabs[0].fraction().unwrap();
        assert!((f - 8.0 / 10.0).abs() < 1e-12, "API mass 8 of 1 + 1 + 8: {f}");
        assert_eq!(slabs[1].fraction(), None);
        assert_eq!(slabs[2].fraction(), Some(1.0));
        assert_eq!((slabs[0].z_lo, slabs[2].z_hi), (0.0, 0.03));
        assert!(slab_profile_of(&p, MaterialId(1), 0.03, 0.0, 3).is_empty());
        assert!(slab_profile_of(&p, MaterialId(1), 0.0, 0.03, 0).is_empty());
        let excipient = slab_profile(&world(p), MaterialId(0), 0.0, 0.03, 3)[0].fraction().unwrap();
        assert!((excipient - 0.2).abs() < 1e-12, "{excipient}");
    }
}
