//! The time step as a recipe of named, timed stages, and the scratch buffers they reuse.

use crate::drag::AirGrid;
use crate::forces;
use crate::integrate;
use crate::mesh_walls::{self, MeshSlot, ToolLoad, MESH_SLOTS};
use crate::params::{check_time_step, StepParams, TimeStepTooLarge};
use crate::particles::{ParticleId, PermuteScratch};
use crate::world::World;
use glam::DVec3;
use granmix_grid::CellGrid;
use granmix_tool::Pose;
use std::fmt;
use std::time::{Duration, Instant};

/// Wall-clock time spent in each stage, summed over steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimers {
    /// Half kicks and drift.
    pub integrate: Duration,
    /// Displacement check, sorting, list build and history carry-over.
    pub neighbors: Duration,
    /// Particle–particle contacts.
    pub pair_forces: Duration,
    /// Particle–plane contacts.
    pub wall_forces: Duration,
    /// Particle–tool (mesh) contacts.
    pub mesh_forces: Duration,
    /// Air drag (zero when it is off).
    pub drag_forces: Duration,
    /// Of `neighbors`, the builds of the tool candidate lists.
    pub mesh_lists: Duration,
    /// Number of neighbour-list builds.
    pub rebuilds: u64,
    /// Number of tool candidate-list builds (every neighbour rebuild, and whenever a tool moved
    /// more than the lists allow).
    pub mesh_list_builds: u64,
    /// Number of steps timed.
    pub steps: u64,
    /// Force evaluations whose pair stage took the deferred path (evaluation in even blocks,
    /// then accumulation over the chunks; chosen when a few chunks hold most pairs).
    pub deferred_pair_stages: u64,
}

impl StageTimers {
    /// Total time over all stages.
    pub fn total(&self) -> Duration {
        self.integrate + self.neighbors + self.pair_forces + self.wall_forces + self.mesh_forces + self.drag_forces
    }
}

/// Scratch buffers and timers. Holds no simulation state: a fresh pipeline continues a world
/// exactly.
#[derive(Debug, Default)]
pub struct Pipeline {
    grid: CellGrid,
    permute: PermuteScratch,
    poses: Vec<Pose>,
    block_loads: Vec<ToolLoad>,
    air: AirGrid,
    /// Stage timers.
    pub timers: StageTimers,
}

/// Why a step could not be taken. The world is left as it was at the failing stage.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// The time step is above the Rayleigh limit.
    TimeStep(TimeStepTooLarge),
    /// A particle's position became NaN or infinite (usually a time step far too large or an
    /// extreme overlap).
    NonFinite {
        /// The particle.
        id: ParticleId,
        /// Step at which it was found.
        step: u64,
    },
    /// A particle left the simulation domain (`World::domain`), e.g. through a gap in a mesh.
    LeftDomain {
        /// The particle.
        id: ParticleId,
        /// Its position [m].
        position: DVec3,
        /// Its velocity [m/s].
        velocity: DVec3,
        /// Step at which it was found.
        step: u64,
    },
    /// The particles are spread over more cells of the air-drag grid than it may hold.
    AirGridTooLarge {
        /// Cells the particles' box would need.
        cells: f64,
        /// Step at which it was found.
        step: u64,
    },
    /// A particle's centre crossed a plane wall.
    Escaped {
        /// The particle.
        id: ParticleId,
        /// Its position [m].
        position: DVec3,
        /// Index of the plane.
        plane: usize,
        /// Step at which it was found.
        step: u64,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::TimeStep(e) => e.fmt(f),
            StepError::NonFinite { id, step } => write!(
                f,
                "particle {} has a non-finite position at step {step}; the run was stopped. \
                 Check the time step and the initial overlaps.",
                id.0
            ),
            StepError::LeftDomain { id, position, velocity, step } => write!(
                f,
                "particle {} left the simulation domain at step {step} (position {position:?} m, speed {:.3} m/s); \
                 the run was stopped. Check the vessel meshes for gaps, or enlarge the domain.",
                id.0,
                velocity.length()
            ),
            StepError::AirGridTooLarge { cells, step } => write!(
                f,
                "at step {step} the particles are spread over {cells:.3e} air-drag cells, more than {:.3e}; the run \
                 was stopped. Bound the particles with a domain or a vessel, or coarsen the air grid.",
                crate::drag::MAX_AIR_CELLS as f64
            ),
            StepError::Escaped { id, position, plane, step } => write!(
                f,
                "particle {} crossed plane wall {plane} at step {step} (position {position:?} m); \
                 the run was stopped. Lower the time step or the insertion speed.",
                id.0
            ),
        }
    }
}

impl std::error::Error for StepError {}

impl Pipeline {
    /// A new pipeline with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Heap bytes held by the scratch buffers (capacities): the cell grid, the permutation
    /// buffers, tool poses and block loads, the air grid.
    pub fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
            + self.permute.memory_bytes()
            + self.poses.capacity() * std::mem::size_of::<Pose>()
            + self.block_loads.capacity() * std::mem::size_of::<ToolLoad>()
            + self.air.memory_bytes()
    }

    /// Validates `params` for `world` (time step against the Rayleigh limit).
    pub fn check(&self, world: &World, params: &StepParams) -> Result<(), StepError> {
        check_time_step(params, &world.particles, &world.materials).map_err(StepError::TimeStep)
    }

    /// Advances `world` by one time step.
    pub fn step(&mut self, world: &mut World, params: &StepParams) -> Result<(), StepError> {
        self.run(world, params, 1)
    }

    /// Runs `steps` steps in calls of at most `chunk` steps, calling `each` with the world after
    /// every call (a benchmark samples the kinetic energy this way, outside the time loop).
    pub fn run_chunked(
        &mut self,
        world: &mut World,
        params: &StepParams,
        steps: u64,
        chunk: u64,
        mut each: impl FnMut(&World),
    ) -> Result<(), StepError> {
        let mut done = 0;
        while done < steps {
            let n = (steps - done).min(chunk.max(1));
            self.run(world, params, n)?;
            done += n;
            each(world);
        }
        Ok(())
    }

    /// Runs `steps` steps on rayon's global pool (the calling thread only waits, which avoids
    /// waking the pool for every parallel stage). Between two steps of one call the final half
    /// kick of a step is fused with the first half kick of the next: the particle arrays are
    /// streamed once per step, with bit-identical results.
    pub fn run(&mut self, world: &mut World, params: &StepParams, steps: u64) -> Result<(), StepError> {
        if steps == 0 {
            return Ok(());
        }
        rayon::scope(|_| {
            if !world.forces_valid {
                self.check(world, params)?;
                self.rebuild(world, params)?;
                self.compute_forces(world, params, 0.0)?;
                world.forces_valid = true;
            }
            for s in 0..steps {
                self.advance(world, params, s > 0)?;
                world.time += params.dt;
                world.step += 1;
                self.timers.steps += 1;
            }
            let t = Instant::now();
            integrate::final_integrate(&mut world.particles, params.dt);
            self.timers.integrate += t.elapsed();
            Ok(())
        })
    }

    /// Drift and forces of one step; `pending_kick` applies the previous step's final half kick.
    fn advance(&mut self, world: &mut World, params: &StepParams, pending_kick: bool) -> Result<(), StepError> {
        let t0 = Instant::now();
        let max_d2 = integrate::initial_integrate(
            &mut world.particles,
            params.dt,
            world.gravity,
            world.contacts.list.reference_positions(),
            pending_kick,
        );
        let t1 = Instant::now();
        self.timers.integrate += t1 - t0;
        let half_skin = 0.5 * params.skin;
        if max_d2 == f64::INFINITY {
            if let Some(i) = world.particles.position.iter().position(|x| !x.is_finite()) {
                return Err(StepError::NonFinite { id: world.particles.id[i], step: world.step });
            }
        }
        if max_d2 > half_skin * half_skin || world.contacts.is_stale(&world.particles) {
            self.rebuild_at(world, params, None, world.time + params.dt)?;
        }
        self.timers.neighbors += t1.elapsed();
        self.compute_contact_forces(world, params, params.dt, world.time + params.dt)
    }

    fn rebuild(&mut self, world: &mut World, params: &StepParams) -> Result<(), StepError> {
        self.rebuild_at(world, params, None, world.time)
    }

    /// Rebuilds the neighbour list now, reordering the particles into cell order or into `order`
    /// (new slot `k` holds old slot `order[k]`); contact histories are carried over by id.
    pub fn rebuild_with_order(
        &mut self,
        world: &mut World,
        params: &StepParams,
        order: Option<&[u32]>,
    ) -> Result<(), StepError> {
        self.rebuild_at(world, params, order, world.time)
    }

    /// The rebuild, with `time` [s] the time of the positions (particles leaving through the
    /// sink are stamped with it): inside a step the drift has already reached `t + dt`.
    fn rebuild_at(
        &mut self,
        world: &mut World,
        params: &StepParams,
        order: Option<&[u32]>,
        time: f64,
    ) -> Result<(), StepError> {
        let p = &world.particles;
        if let Some(i) = p.position.iter().position(|x| !x.is_finite()) {
            return Err(StepError::NonFinite { id: p.id[i], step: world.step });
        }
        let sink = world.sink_below;
        if let Some((lo, hi)) = world.domain {
            let outside = |x: &DVec3| (x.cmplt(lo).any() || x.cmpgt(hi).any()) && sink.is_none_or(|z| x.z >= z);
            if let Some(i) = p.position.iter().position(outside) {
                return Err(StepError::LeftDomain {
                    id: p.id[i],
                    position: p.position[i],
                    velocity: p.velocity[i],
                    step: world.step,
                });
            }
        }
        for (w, plane) in world.planes.iter().enumerate() {
            if let Some(i) = p.position.iter().position(|x| plane.distance(*x) < 0.0 && sink.is_none_or(|z| x.z >= z)) {
                return Err(StepError::Escaped { id: p.id[i], position: p.position[i], plane: w, step: world.step });
            }
        }
        world.contacts.rebuild_removing(
            &mut world.particles,
            &world.planes,
            params.skin,
            &mut self.grid,
            &mut self.permute,
            order,
            sink.map(|z| (z, time)),
            &mut world.removed,
        );
        self.timers.rebuilds += 1;
        if let Some(drag) = &params.air_drag {
            self.air
                .resize(&world.particles, drag, params.skin)
                .map_err(|e| StepError::AirGridTooLarge { cells: e.cells, step: world.step })?;
        }
        Ok(())
    }

    fn compute_forces(&mut self, world: &mut World, params: &StepParams, dt: f64) -> Result<(), StepError> {
        forces::reset_forces(&mut world.particles, world.gravity);
        self.compute_contact_forces(world, params, dt, world.time)
    }

    /// Contact forces, then the air drag, at the current positions; `time` [s] sets the tool
    /// poses, `dt` [s] the history increments.
    fn compute_contact_forces(
        &mut self,
        world: &mut World,
        params: &StepParams,
        dt: f64,
        time: f64,
    ) -> Result<(), StepError> {
        let t0 = Instant::now();
        if forces::pair_forces(&mut world.particles, &mut world.contacts, &world.materials, &world.law, dt) {
            self.timers.deferred_pair_stages += 1;
        }
        let t1 = Instant::now();
        forces::plane_forces(
            &mut world.particles,
            &mut world.contacts,
            &world.planes,
            &world.materials,
            &world.law,
            dt,
        );
        let t2 = Instant::now();
        // Start of the contact evaluation proper, after the candidate lists.
        let mut mesh_from = t2;
        if !world.tools.is_empty() {
            mesh_walls::tool_poses(&world.tools, time, &mut self.poses);
            let c = &mut world.contacts;
            let n = world.particles.len();
            if c.mesh_slots.len() != n * MESH_SLOTS {
                // The first force evaluation with tools: every particle starts with free slots.
                debug_assert!(c.mesh_slots.is_empty());
                c.mesh_slots.clear();
                c.mesh_slots.resize(n * MESH_SLOTS, MeshSlot::FREE);
                c.mesh_slots_in_use.clear();
            }
            let builds = c.mesh_candidates.builds();
            c.mesh_candidates.update(
                &world.particles,
                c.list.reference_positions(),
                &world.tools,
                &self.poses,
                params.skin,
            );
            self.timers.mesh_list_builds += c.mesh_candidates.builds() - builds;
            mesh_from = Instant::now();
            self.timers.neighbors += mesh_from - t2;
            self.timers.mesh_lists += mesh_from - t2;
            mesh_walls::mesh_forces(
                &mut world.particles,
                &mut world.contacts.mesh_slots,
                &mut world.contacts.mesh_slots_in_use,
                &world.contacts.mesh_candidates,
                &world.tools,
                &self.poses,
                time,
                &world.materials,
                &world.law,
                dt,
                &mut self.block_loads,
                &mut world.tool_loads,
            );
        }
        let t3 = Instant::now();
        self.timers.pair_forces += t1 - t0;
        self.timers.wall_forces += t2 - t1;
        self.timers.mesh_forces += t3 - mesh_from;
        if let Some(drag) = &params.air_drag {
            if !self.air.fits(world.particles.len(), drag) {
                // A fresh pipeline on a world whose forces are valid: the grid's cells are
                // anchored to a lattice, so sizing it now gives the same cells.
                self.air
                    .resize(&world.particles, drag, params.skin)
                    .map_err(|e| StepError::AirGridTooLarge { cells: e.cells, step: world.step })?;
            }
            self.air.apply(&mut world.particles, drag);
            self.timers.drag_forces += t3.elapsed();
        }
        Ok(())
    }
}
