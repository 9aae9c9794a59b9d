//! The simulation state: particles, walls, materials, contact state, clock.

use crate::contacts::ContactState;
use crate::mesh_walls::ToolLoad;
use crate::particles::{ParticleId, ParticleSet};
use crate::walls::PlaneWall;
use glam::DVec3;
use granmix_contact::{ContactLaw, MaterialId, PairTable};
use granmix_tool::Tool;

/// Everything that defines the state of a run (and goes into a checkpoint).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct World {
    /// The particles.
    pub particles: ParticleSet,
    /// Plane walls.
    pub planes: Vec<PlaneWall>,
    /// Triangle-mesh tools (chamber, stirrer, deflectors), moving or fixed.
    pub tools: Vec<Tool>,
    /// What the particles did to each tool at the last force evaluation.
    pub tool_loads: Vec<ToolLoad>,
    /// Material pair table (particles and walls).
    pub materials: PairTable,
    /// Contact law.
    pub law: ContactLaw,
    /// Gravitational acceleration [m/s²].
    pub gravity: DVec3,
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Neighbour list and contact histories.
    pub contacts: ContactState,
    /// `true` when `particles.force`/`torque` hold the forces of the current state.
    pub forces_valid: bool,
    /// Box `(min, max)` [m] that every particle centre must stay in (checked at each neighbour
    /// rebuild); a particle outside stops the run with an error instead of flying on unseen.
    pub domain: Option<(DVec3, DVec3)>,
    /// Height [m] below which particle centres leave the simulation, at the next neighbour
    /// rebuild (the discharge below an open outlet); `None`: nothing leaves.
    #[serde(default)]
    pub sink_below: Option<f64>,
    /// Particles that left through the sink, in the order they left.
    #[serde(default)]
    pub removed: Vec<RemovedParticle>,
}

/// A particle that left the simulation through the sink.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RemovedParticle {
    /// Its id.
    pub id: ParticleId,
    /// When it was removed [s] (the rebuild after it crossed the sink height).
    pub time: f64,
    /// Its material.
    pub material: MaterialId,
    /// Its mass [kg].
    pub mass: f64,
    /// Its radius [m].
    pub radius: f64,
}

impl World {
    /// A world at `t = 0` with standard gravity `(0, 0, -9.81) m/s²`.
    pub fn new(particles: ParticleSet, planes: Vec<PlaneWall>, materials: PairTable, law: ContactLaw) -> Self {
        let n = particles.len();
        let mut contacts = ContactState::default();
        contacts.set_plane_count(planes.len(), n);
        Self {
            particles,
            planes,
            tools: Vec::new(),
            tool_loads: Vec::new(),
            materials,
            law,
            gravity: DVec3::new(0.0, 0.0, -9.81),
            time: 0.0,
            step: 0,
            contacts,
            forces_valid: false,
            domain: None,
            sink_below: None,
            removed: Vec::new(),
        }
    }

    /// Adds a tool. Its wall material must be in the material table.
    pub fn add_tool(&mut self, tool: Tool) {
        self.tools.push(tool);
    }

    /// Translational kinetic energy `Σ ½ m v²` [J].
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        p.velocity.iter().zip(&p.mass).map(|(v, m)| 0.5 * m * v.length_squared()).sum()
    }

    /// Rotational kinetic energy `Σ ½ I ω²` [J].
    pub fn rotational_energy(&self) -> f64 {
        let p = &self.particles;
        p.omega.iter().zip(&p.inv_inertia).map(|(w, ii)| 0.5 * w.length_squared() / ii).sum()
    }

    /// Gravitational potential energy `-Σ m g·x` [J].
    pub fn potential_energy(&self) -> f64 {
        let p = &self.particles;
        p.position.iter().zip(&p.mass).map(|(x, m)| -m * self.gravity.dot(*x)).sum()
    }

    /// Elastic energy stored in Hertz contacts, `Σ 8/15 E* sqrt(R*) δ^{5/2}`, particle pairs and planes [J].
    pub fn elastic_energy(&self) -> f64 {
        let p = &self.particles;
        let mut e = 0.0;
        for (i, j) in self.contacts.list.pairs() {
            let rs = p.radius[i] + p.radius[j];
            let d = rs - (p.position[i] - p.position[j]).length();
            if d > 0.0 {
                let e_star = self.materials.get(p.material[i], p.material[j]).effective_youngs_modulus;
                let reff = p.radius[i] * p.radius[j] / rs;
                e += 8.0 / 15.0 * e_star * reff.sqrt() * d.powf(2.5);
            }
        }
        for i in 0..p.len() {
            for w in &self.planes {
                let d = p.radius[i] - w.distance(p.position[i]);
                if d > 0.0 {
                    let e_star = self.materials.get(p.material[i], w.material).effective_youngs_modulus;
                    e += 8.0 / 15.0 * e_star * p.radius[i].sqrt() * d.powf(2.5);
                }
            }
        }
        e
    }

    /// Number of touching particle pairs (walls not counted).
    pub fn contact_count(&self) -> usize {
        let p = &self.particles;
        self.contacts
            .list
            .pairs()
            .filter(|&(i, j)| {
                let rs = p.radius[i] + p.radius[j];
                (p.position[i] - p.position[j]).length_squared() < rs * rs
            })
            .count()
    }

    /// Mean number of particle–particle contacts per particle (LIGGGHTS `contact/atom/gran` averaged).
    pub fn coordination_number(&self) -> f64 {
        if self.particles.is_empty() {
            return 0.0;
        }
        2.0 * self.contact_count() as f64 / self.particles.len() as f64
    }

    /// Mean centre height `<z>` [m].
    pub fn mean_height(&self) -> f64 {
        let p = &self.particles.position;
        p.iter().map(|x| x.z).sum::<f64>() / p.len().max(1) as f64
    }

    /// Highest centre `max z` [m].
    pub fn max_height(&self) -> f64 {
        self.particles.position.iter().map(|x| x.z).fold(f64::NEG_INFINITY, f64::max)
    }
}
