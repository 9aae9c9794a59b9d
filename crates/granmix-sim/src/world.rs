//! The simulation state: particles, walls, materials, contact state, clock.

use crate::contacts::ContactState;
use crate::mesh_walls::ToolLoad;
use crate::particles::{ParticleId, ParticleSet};
use crate::walls::PlaneWall;
use glam::DVec3;
use granmix_contact::{ContactLaw, MaterialId, PairTable};
use granmix_tool::{Motion, ScheduleError, Tool, ToolId};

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

/// Why [`World::start_motion`] refused.
#[derive(Debug, Clone, PartialEq)]
pub enum StartMotionError {
    /// The world has no tool with this id.
    NoSuchTool(ToolId),
    /// The tool is turned away from its body-frame pose by `angle` [rad] now.
    Turned {
        /// The tool.
        tool: ToolId,
        /// Its rotation angle now [rad].
        angle: f64,
    },
    /// The delayed schedule is not valid (e.g. the current time is not finite).
    Schedule(ScheduleError),
}

impl std::fmt::Display for StartMotionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StartMotionError::NoSuchTool(id) => write!(f, "the world has no tool {}", id.0),
            StartMotionError::Turned { tool, angle } => write!(
                f,
                "tool {} is turned by {angle} rad now; a motion can only be started from its body-frame pose",
                tool.0
            ),
            StartMotionError::Schedule(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for StartMotionError {}

impl World {
    /// Heap bytes held by the particles, the neighbour list and the contact histories
    /// (capacities); add [`Pipeline::memory_bytes`](crate::Pipeline::memory_bytes) for the
    /// pipeline's scratch.
    pub fn memory_use(&self) -> crate::MemoryUse {
        crate::MemoryUse { particles: self.particles.memory_bytes(), ..self.contacts.memory_use() }
    }

    /// A world at `t = 0` with standard gravity `(0, 0, -9.81) m/s²`.
    pub fn new(particles: ParticleSet, planes: Vec<PlaneWall>, materials: PairTable, law: ContactLaw) -> Self {
        let mut contacts = ContactState::default();
        contacts.set_plane_count(planes.len());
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

    /// Adds a tool and returns its id. Its wall material must be in the material table.
    pub fn add_tool(&mut self, tool: Tool) -> ToolId {
        self.tools.push(tool);
        ToolId((self.tools.len() - 1) as u16)
    }

    /// The id of the first tool named `name`, if there is one.
    ///
    /// ```
    /// # use granmix_sim::{settle, World};
    /// # use granmix_sim::tool::{shapes, Motion, Tool};
    /// # use granmix_contact::MaterialId;
    /// let (mut world, _) = settle::settle_case(2, false);
    /// let floor = shapes::floor((0.0, 0.01), (0.0, 0.01), 0.0, 1, 1);
    /// let id = world.add_tool(Tool::new("floor", floor, Motion::Fixed, MaterialId(1), 3.0e-3));
    /// assert_eq!(world.tool_id("floor"), Some(id));
    /// assert_eq!(world.tool_id("paddle"), None);
    /// assert!(world.tool_load("floor").is_none()); // no force evaluation yet
    /// ```
    pub fn tool_id(&self, name: &str) -> Option<ToolId> {
        self.tools.iter().position(|t| t.name == name).map(|k| ToolId(k as u16))
    }

    /// The first tool named `name`.
    pub fn tool(&self, name: &str) -> Option<&Tool> {
        self.tools.iter().find(|t| t.name == name)
    }

    /// What the particles did to the first tool named `name` at the last force evaluation
    /// (force [N], torque [N m], power [W], contacts); `None` when there is no such tool or no
    /// forces were evaluated yet.
    pub fn tool_load(&self, name: &str) -> Option<&ToolLoad> {
        self.tool_id(name).and_then(|id| self.tool_loads.get(id.0 as usize))
    }

    /// Gives tool `tool` the motion `motion` started now: a rotation rests until the current
    /// time and then follows its schedule as from its time 0 ([`Motion::delayed`]). This is how
    /// a stirrer is started after a settle whose length is known only once it is over (e.g. run
    /// until the kinetic energy has dropped), without touching the clock.
    ///
    /// The tool must be at its body-frame pose now (fixed, or not yet turned): its mesh is kept
    /// in that frame, so the new motion starts from there. The forces are evaluated again at
    /// the next step, with the new wall velocity.
    ///
    /// ```
    /// use glam::DVec3;
    /// use granmix_sim::{settle, Pipeline};
    /// use granmix_sim::tool::{shapes, Motion, SpeedSchedule, Tool};
    /// use granmix_contact::MaterialId;
    /// let (mut world, params) = settle::settle_case(3, false);
    /// let blade = shapes::paddle(0.005, 0.002, 0.04, 0.05, 0.001, 0.1);
    /// let margin = 2.0e-3 + params.skin;
    /// let id = world.add_tool(Tool::new("paddle", blade, Motion::Fixed, MaterialId(1), margin));
    /// let mut pipe = Pipeline::new();
    /// pipe.run(&mut world, &params, 50).unwrap(); // a settle of any length
    /// let turn = Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule: SpeedSchedule::constant(100.0) };
    /// world.start_motion(id, turn).unwrap();
    /// assert_eq!(world.tools[0].motion.rpm(world.time), 100.0);
    /// assert_eq!(world.tools[0].motion.pose(world.time).angle, 0.0);
    /// pipe.run(&mut world, &params, 10).unwrap();
    /// ```
    pub fn start_motion(&mut self, tool: ToolId, motion: Motion) -> Result<(), StartMotionError> {
        let now = self.time;
        let t = self.tools.get_mut(tool.0 as usize).ok_or(StartMotionError::NoSuchTool(tool))?;
        let angle = t.motion.pose(now).angle;
        if angle != 0.0 {
            return Err(StartMotionError::Turned { tool, angle });
        }
        t.motion = motion.delayed(now).map_err(StartMotionError::Schedule)?;
        self.forces_valid = false;
        Ok(())
    }

    /// Sets the clock back to `t = 0`, step 0, keeping the particles, contact histories, walls
    /// and tools: a settled bed becomes the start of a new run, whose tool schedules, tool
    /// activation times (`Tool::active_from`, `active_until`) and outputs then count from now.
    /// The forces are evaluated again at the next step (tool poses and velocities depend on the
    /// time). Tools keep their motions, so a tool that has turned jumps back to its pose at
    /// `t = 0`; use it when the tools are at rest, or use [`World::start_motion`] to keep the
    /// clock. Times of particles that already left through the sink are kept as they were.
    ///
    /// ```
    /// use granmix_sim::{settle, Pipeline};
    /// let (mut world, params) = settle::settle_case(3, false);
    /// Pipeline::new().run(&mut world, &params, 20).unwrap();
    /// world.restart_clock();
    /// assert_eq!((world.time, world.step, world.forces_valid), (0.0, 0, false));
    /// ```
    pub fn restart_clock(&mut self) {
        self.time = 0.0;
        self.step = 0;
        self.forces_valid = false;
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
