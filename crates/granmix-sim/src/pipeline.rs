//! The time step as a recipe of named, timed stages, and the scratch buffers they reuse.

use crate::drag::AirGrid;
use crate::forces;
use crate::integrate;
use crate::mesh_walls::{self, MeshSlot, ToolLoad, MESH_SLOTS};
use crate::params::{check_time_step, StepParams, TimeStepTooLarge};
use crate::particles::{ParticleId, PermuteScratch};
use crate::team::{SpinBarrier, Team};
use crate::world::World;
use glam::DVec3;
use granmix_grid::CellGrid;
use granmix_tool::Pose;
use std::fmt;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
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
    /// Threads that take the steps between rebuilds of a world without air drag
    /// ([`crate::team`]); started with the first such run on two threads or more.
    team: Option<Team>,
    /// The team's chunk order, chunk flags and per-thread displacements, reused.
    chunk_order: Vec<u32>,
    chunk_done: Vec<AtomicBool>,
    partial_d2: Vec<AtomicU64>,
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
    /// buffers, tool poses and block loads, the air grid, the team's chunk order and flags.
    pub fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
            + self.permute.memory_bytes()
            + self.poses.capacity() * std::mem::size_of::<Pose>()
            + self.block_loads.capacity() * std::mem::size_of::<ToolLoad>()
            + self.air.memory_bytes()
            + self.chunk_order.capacity() * std::mem::size_of::<u32>()
            + self.chunk_done.capacity() * std::mem::size_of::<AtomicBool>()
            + self.partial_d2.capacity() * std::mem::size_of::<AtomicU64>()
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
            let mut s = 0;
            while s < steps {
                if let Some((done, drifted)) =
                    self.team_fits(world, params).then(|| self.team_steps(world, params, steps - s, s > 0)).flatten()
                {
                    for _ in 0..done {
                        world.time += params.dt;
                        world.step += 1;
                        self.timers.steps += 1;
                    }
                    s += done;
                    if let Some(max_d2) = drifted {
                        // The team drifted the next step and stopped for its rebuild.
                        self.after_drift(world, params, max_d2, Instant::now())?;
                        world.time += params.dt;
                        world.step += 1;
                        self.timers.steps += 1;
                        s += 1;
                    }
                    continue;
                }
                self.advance(world, params, s > 0)?;
                world.time += params.dt;
                world.step += 1;
                self.timers.steps += 1;
                s += 1;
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
        self.after_drift(world, params, max_d2, t1)
    }

    /// The rest of a step after its drift, which found the largest squared displacement
    /// `max_d2` [m²] (timed from `t1`): the rebuild if one is due, then the forces.
    fn after_drift(
        &mut self,
        world: &mut World,
        params: &StepParams,
        max_d2: f64,
        t1: Instant,
    ) -> Result<(), StepError> {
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

    /// `true` when the next steps can be taken by the team: two threads or more, no air drag and
    /// a list that fits the particles (starts the team when needed).
    fn team_fits(&mut self, world: &World, params: &StepParams) -> bool {
        let threads = rayon::current_num_threads();
        if threads < 2
            || params.air_drag.is_some()
            || world.contacts.is_stale(&world.particles)
            || world.contacts.list.chunks().is_empty()
        {
            return false;
        }
        if self.team.as_ref().is_none_or(|t| t.threads() != threads) {
            self.team = Some(Team::new(threads));
        }
        // Whether the tool slots and block loads fit is left to `team_steps`, which falls back
        // when they do not.
        true
    }

    /// Takes up to `steps` steps on the team, the first with the previous step's final half
    /// kick when `pending_kick`, stopping at a step whose drift calls for a rebuild of the
    /// neighbour list or of the tool candidate lists (or found a non-finite position). Returns
    /// the steps completed and, when it stopped so, that step's largest squared displacement
    /// [m²]: the step is drifted and the rest of it is left to [`Self::after_drift`]. `None`
    /// when the world does not fit the team after all (nothing was done). Each stage
    /// is the rayon path's, divided among the threads so that every particle and pair gets the
    /// same operations in the same order: the results are the same bits.
    fn team_steps(
        &mut self,
        world: &mut World,
        params: &StepParams,
        steps: u64,
        pending_kick: bool,
    ) -> Option<(u64, Option<f64>)> {
        let Pipeline { team, chunk_order, chunk_done, partial_d2, block_loads, timers, .. } = self;
        let team = team.as_ref().expect("team_fits started the team");
        let threads = team.threads();
        let (dt, gravity, start_time) = (params.dt, world.gravity, world.time);
        let half_skin = 0.5 * params.skin;
        let World { particles, contacts, planes, materials, law, tools, .. } = world;
        let arrays = forces::TeamArrays::new(particles, contacts, planes, materials, law, tools, block_loads, threads)?;
        forces::team_chunk_order(&arrays, chunk_order);
        let order = &chunk_order[..];
        chunk_done.resize_with(order.len(), || AtomicBool::new(false));
        partial_d2.resize_with(threads, || AtomicU64::new(0));
        let (done, partial) = (&chunk_done[..order.len()], &partial_d2[..threads]);
        let next = AtomicUsize::new(0);
        let next_block = AtomicUsize::new(0);
        // Set by thread 0 during the drift, read by all after it: the tool candidate lists hold
        // at the step's poses (one decision, so that every thread stops at the same step).
        let lists_hold = AtomicBool::new(true);
        // Written by thread 0 only: steps completed, the stopping step's displacement, timers.
        let completed = AtomicU64::new(0);
        let stopped = AtomicU64::new(u64::MAX);
        let times: [AtomicU64; 4] = Default::default();
        let job = |index: usize, barrier: &SpinBarrier| {
            let share = arrays.share(index, threads);
            let lead = index == 0;
            let mut kick = pending_kick;
            let mut time = start_time;
            let mut poses = Vec::with_capacity(arrays.tools.len());
            for _ in 0..steps {
                let t0 = lead.then(Instant::now);
                let d2 = arrays.drift(share.clone(), dt, gravity, kick);
                partial[index].store(d2.to_bits(), Ordering::Relaxed);
                if lead {
                    next.store(0, Ordering::Relaxed);
                    next_block.store(0, Ordering::Relaxed);
                    for d in done {
                        d.store(false, Ordering::Relaxed);
                    }
                }
                kick = true;
                // The forces are those at the end of the step (`compute_contact_forces`).
                mesh_walls::tool_poses(arrays.tools, time + dt, &mut poses);
                if lead {
                    let hold =
                        arrays.tools.is_empty() || arrays.mesh_candidates.hold_for(arrays.n, arrays.tools, &poses);
                    lists_hold.store(hold, Ordering::Relaxed);
                }
                barrier.wait();
                let max_d2 = partial.iter().map(|p| f64::from_bits(p.load(Ordering::Relaxed))).fold(0.0, f64::max);
                if max_d2 > half_skin * half_skin || !lists_hold.load(Ordering::Relaxed) {
                    if let Some(t0) = t0 {
                        stopped.store(max_d2.to_bits(), Ordering::Relaxed);
                        times[0].fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
                    }
                    break;
                }
                let t1 = lead.then(Instant::now);
                if arrays.deferred {
                    forces::team_deferred_stage(&arrays, dt, &next_block, order, &next, done, barrier);
                } else {
                    forces::team_pair_stage(&arrays, dt, order, &next, done, barrier);
                }
                barrier.wait();
                let t2 = lead.then(Instant::now);
                forces::team_plane_stage(&arrays, dt, share.clone());
                let t3 = lead.then(Instant::now);
                mesh_walls::team_mesh_stage(&arrays, &poses, time + dt, dt, share.clone());
                barrier.wait();
                time += dt;
                if let (Some(t0), Some(t1), Some(t2), Some(t3)) = (t0, t1, t2, t3) {
                    let ns = |d: Duration| d.as_nanos() as u64;
                    times[0].fetch_add(ns(t1 - t0), Ordering::Relaxed);
                    times[1].fetch_add(ns(t2 - t1), Ordering::Relaxed);
                    times[2].fetch_add(ns(t3 - t2), Ordering::Relaxed);
                    times[3].fetch_add(ns(t3.elapsed()), Ordering::Relaxed);
                    completed.fetch_add(1, Ordering::Relaxed);
                }
            }
        };
        team.run(&job);
        let ns = |a: &AtomicU64| Duration::from_nanos(a.load(Ordering::Relaxed));
        timers.integrate += ns(&times[0]);
        timers.pair_forces += ns(&times[1]);
        timers.wall_forces += ns(&times[2]);
        timers.mesh_forces += ns(&times[3]);
        let completed = completed.load(Ordering::Relaxed);
        if arrays.deferred {
            timers.deferred_pair_stages += completed;
        }
        if completed > 0 && !world.tools.is_empty() {
            // The loads of the last step the team completed, at that step's poses.
            let mut time = start_time;
            for _ in 1..completed {
                time += dt;
            }
            let mut poses = Vec::new();
            mesh_walls::tool_poses(&world.tools, time + dt, &mut poses);
            mesh_walls::sum_tool_loads(&world.tools, &poses, block_loads, &mut world.tool_loads);
        }
        let stop = stopped.load(Ordering::Relaxed);
        Some((completed, (stop != u64::MAX).then(|| f64::from_bits(stop))))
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
