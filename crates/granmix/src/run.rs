//! Running a scenario end to end: the world built from the plan, filling through the two top
//! inlets (or in layers), settling, mixing on the schedule; ParaView frames, a CSV time series,
//! a manifest and periodic checkpoints in a run directory; resumable bit for bit.

use crate::analysis::{Analyzer, FrameIndices};
use crate::io::checkpoint::{read_checkpoint_with, write_checkpoint_with};
use crate::io::documents::{ron_string, write_json};
use crate::io::tables::{append_rows, keep_rows, read_table, write_table, DischargeRow, LoadsRow, TimeSeriesRow};
use crate::io::vtk::{write_mesh_vtp, write_particles_vtu, write_pvd};
use crate::scenario::{FillMode, GeneratedPart, PartSpec, Plan, Scenario, SIZE_STREAM_API, SIZE_STREAM_EXCIPIENT};
use crate::sim::{ParticleInit, ParticleSet, Pipeline, RemovedParticle, StepParams, World};
pub use crate::summary::RunSummary;
use crate::tool::{mixer, Motion, Phase, Sidedness, SpeedSchedule, Tool};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

pub use crate::scenario::{API, EXCIPIENT, WALL};

/// The library's error type; a run's errors are its variants.
pub use crate::error::Error;

/// Any layer's error as the library's.
fn err(e: impl Into<Error>) -> Error {
    e.into()
}

/// Progress of a run besides the world (saved in every checkpoint).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RunState {
    /// Parcels inserted so far (excipient, API).
    pub inserted: (usize, usize),
    /// Insertion random-number state.
    pub rng: u64,
    /// Frames written.
    pub frames: Vec<(f64, u32)>,
    /// Time of the next frame [s].
    pub next_output: f64,
    /// Time of the next checkpoint [s].
    pub next_checkpoint: f64,
    /// Rows of `discharge.csv` written (parcels that left).
    pub discharge_rows: usize,
    /// [`scenario_hash`] of the run directory's `scenario.ron` as the run started: `resume`
    /// refuses a scenario edited since.
    pub scenario_hash: [u8; 32],
}

/// The run state of checkpoints written before [`RunState::scenario_hash`] existed.
#[derive(Deserialize)]
struct RunStateWithoutHash {
    inserted: (usize, usize),
    rng: u64,
    frames: Vec<(f64, u32)>,
    next_output: f64,
    next_checkpoint: f64,
    discharge_rows: usize,
}

/// SHA-256 of what a scenario simulates: all of it but its analysis, which `granmix analyze`
/// may change after the run.
pub fn scenario_hash(scenario: &Scenario) -> [u8; 32] {
    use sha2::{Digest, Sha256};
    let mut s = scenario.clone();
    s.analysis = crate::scenario::AnalysisSpec::default();
    Sha256::digest(serde_json::to_string(&s).unwrap_or_default().as_bytes()).into()
}

/// The stirrer's loads at the interval `output.loads_every` ([`LoadsRow`]).
pub const LOADS_FILE: &str = "loads.csv";

/// The checkpoint kept from before the last one (`checkpoint.bin` is rotated into it).
pub const PREVIOUS_CHECKPOINT: &str = "checkpoint.prev.bin";

/// Files a run writes into its directory besides the checkpoints: their presence marks a
/// directory that already holds a run's output.
const RUN_OUTPUTS: [&str; 8] = [
    "timeseries.csv",
    "discharge.csv",
    LOADS_FILE,
    "particles.pvd",
    "stirrer.pvd",
    "manifest.json",
    "summary.json",
    SETTLED,
];

/// The settled bed: a checkpoint written once, at the last step that ends at least half a step
/// before the stirrer starts (`phases.fill + phases.settle`; at the start itself an instant speed
/// change already acts). Up to that step a run does not depend on its stirrer's speed, so a run
/// that differs from this one only in speed, mixing or discharge starts its mixing from here
/// ([`Runner::from_settled`]) and ends with the same bits as if it had filled its own bed. A run
/// without mixing writes none; a run resumed from a checkpoint before its bed removes it and
/// writes it again as it gets there.
pub const SETTLED: &str = "settled.bin";

/// What a run simulates up to its settled bed: the scenario without what only acts once the
/// stirrer turns (its speed schedule, the mixing and discharge times, the discharge speed) and
/// without its name (its [`scenario_hash`] leaves the analysis out as well). Two scenarios with
/// equal fill parts, read from the same files by the same granmix, settle the same bed, bit for
/// bit.
pub fn fill_part(scenario: &Scenario) -> Scenario {
    let mut s = scenario.clone();
    s.name = String::new();
    s.analysis = crate::scenario::AnalysisSpec::default();
    s.schedule = crate::scenario::ScheduleSpec::default();
    s.phases.mix = 0.0;
    s.phases.discharge = 0.0;
    s.phases.discharge_rpm = None;
    s
}

/// Where the run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunPhase {
    /// Filling through the inlets.
    Fill,
    /// Settling.
    Settle,
    /// Mixing.
    Mix,
    /// Discharging through the opened outlet.
    Discharge,
    /// Past the end.
    Done,
}

impl RunPhase {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            RunPhase::Fill => "fill",
            RunPhase::Settle => "settle",
            RunPhase::Mix => "mix",
            RunPhase::Discharge => "discharge",
            RunPhase::Done => "done",
        }
    }
}

/// A snapshot for progress reports.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Simulated time [s].
    pub time: f64,
    /// End time [s].
    pub end: f64,
    /// Phase.
    pub phase: RunPhase,
    /// Stirrer speed [rpm].
    pub rpm: f64,
    /// Particles in the chamber.
    pub particles: usize,
    /// Translational kinetic energy [J].
    pub kinetic_energy: f64,
    /// Stirrer torque about its axis [N m].
    pub torque: f64,
    /// Wall-clock seconds so far.
    pub wall_seconds: f64,
    /// Paper mixing degree (eq. 3) of the last frame, once both powders are in.
    pub mixing_degree: Option<f64>,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// All phases done.
    Finished,
    /// Stopped on request (Ctrl-C) after writing a checkpoint.
    Stopped,
}

/// A run in progress.
pub struct Runner {
    /// The scenario as resolved.
    pub scenario: Scenario,
    plan: Plan,
    /// The simulation state.
    pub world: World,
    params: StepParams,
    pipeline: Pipeline,
    /// Progress besides the world.
    pub state: RunState,
    dir: PathBuf,
    t_fill: f64,
    t_mix: f64,
    t_discharge: f64,
    t_end: f64,
    stirrer: usize,
    analyzer: Analyzer,
    last: Option<FrameIndices>,
    near_inlets: Vec<(DVec3, f64)>,
    particle_steps: f64,
    /// Time of the next row of `loads.csv` [s] (infinite without `output.loads_every`).
    next_loads: f64,
    /// Rows of `loads.csv` not yet written (written at every frame and checkpoint).
    loads: Vec<LoadsRow>,
}

/// The first multiple of `every` after `t` [s] (a time within 10⁻⁶ intervals of a multiple counts
/// as on it): when the next frame or load row is due.
fn next_multiple(t: f64, every: f64) -> f64 {
    ((t / every + 1e-6).floor() + 1.0) * every
}

fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl Runner {
    /// Starts a run of the scenario file in `dir` (created; refused if it already holds a run).
    pub fn start(scenario_path: &Path, dir: &Path) -> Result<Self, Error> {
        let scenario = Scenario::load(scenario_path).map_err(err)?;
        Self::start_scenario(scenario, scenario_path, dir)
    }

    /// Starts a run of a scenario already in memory; STL paths are relative to `scenario_path`.
    pub fn start_scenario(scenario: Scenario, scenario_path: &Path, dir: &Path) -> Result<Self, Error> {
        let plan = scenario.plan(scenario_path).map_err(err)?;
        let (world, params) = build_world(&scenario, &plan)?;
        let hash = Self::new_run_directory(&scenario, scenario_path, dir, &world)?;
        let state = RunState { rng: scenario.seed, scenario_hash: hash, ..Default::default() };
        Ok(Self::assemble(scenario, plan, world, params, state, dir))
    }

    /// Makes the directory of a new run (refused where one holds a run or its output): the
    /// scenario's copy, the fixed parts at their place (the stirrer is written with every frame)
    /// and an empty time series. Returns the [`scenario_hash`] of the copy as `resume` reads it.
    fn new_run_directory(
        scenario: &Scenario,
        scenario_path: &Path,
        dir: &Path,
        world: &World,
    ) -> Result<[u8; 32], Error> {
        if dir.join("checkpoint.bin").exists() {
            return Err(Error::run(format!(
                "{} already holds a run; resume it with `granmix resume {}` or choose another directory",
                dir.display(),
                dir.display()
            )));
        }
        if let Some(f) = RUN_OUTPUTS.iter().find(|f| dir.join(f).exists()) {
            return Err(Error::run(format!(
                "{} holds the output of an earlier run ({f}) but no checkpoint to resume; a new run would mix its \
                 output with the old one. Choose another directory (`--out`, or another `name` in the scenario) or \
                 remove this one",
                dir.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create the run directory", e))?;
        // The run directory's copy names STL files by absolute path, so that `resume` and
        // `analyze` find them from there.
        let saved = scenario.with_absolute_paths(scenario_path);
        let text = ron_string(&saved).map_err(|e| Error::run(format!("cannot write the run's scenario.ron: {e}")))?;
        crate::io::atomic::write(&dir.join("scenario.ron"), &text).map_err(err)?;
        for (k, tool) in world.tools.iter().enumerate() {
            if !matches!(tool.motion, Motion::Fixed) {
                continue;
            }
            write_mesh_vtp(&dir.join(format!("{}.vtp", tool.name)), &tool.mesh, &tool.motion.pose(0.0))
                .map_err(|e| Error::run(format!("tool {k}: {e}")))?;
        }
        write_table::<TimeSeriesRow>(&dir.join("timeseries.csv"), &[]).map_err(err)?;
        Ok(scenario_hash(&Scenario::parse(&text, &dir.join("scenario.ron")).map_err(err)?))
    }

    /// Resumes the run in `dir` from its last checkpoint.
    pub fn resume(dir: &Path) -> Result<Self, Error> {
        let path = dir.join("scenario.ron");
        let scenario = Scenario::load(&path).map_err(err)?;
        let plan = scenario.plan(&path).map_err(err)?;
        let (world, extra) = read_checkpoint_with(&dir.join("checkpoint.bin")).map_err(|e| {
            if dir.join(PREVIOUS_CHECKPOINT).exists() {
                Error::run(format!(
                    "{e}. The checkpoint before it is kept as {PREVIOUS_CHECKPOINT}: rename it to checkpoint.bin and \
                     resume again (the run goes back one checkpoint interval)"
                ))
            } else {
                Error::run(format!("{e}. No earlier checkpoint is kept: start the run again in a new directory"))
            }
        })?;
        let state = match bincode::deserialize::<RunState>(&extra) {
            Ok(state) => {
                if state.scenario_hash != scenario_hash(&scenario) {
                    return Err(Error::run(format!(
                        "{} was changed after the run started (only its `analysis` may change): the checkpoint holds \
                         the state of the scenario as it was, and resuming would mix the two. Undo the edit, or start \
                         the edited scenario as a new run in another directory",
                        path.display()
                    )));
                }
                state
            }
            Err(_) => {
                let old: RunStateWithoutHash = bincode::deserialize(&extra).map_err(|e| {
                    Error::run(format!("{}: the run state in the checkpoint cannot be read ({e})", dir.display()))
                })?;
                RunState {
                    inserted: old.inserted,
                    rng: old.rng,
                    frames: old.frames,
                    next_output: old.next_output,
                    next_checkpoint: old.next_checkpoint,
                    discharge_rows: old.discharge_rows,
                    scenario_hash: scenario_hash(&scenario),
                }
            }
        };
        let params = step_params(&scenario, &plan);
        // Keep one time-series row per frame of the checkpoint; drop rows written after it.
        let series = dir.join("timeseries.csv");
        if series.exists() {
            keep_rows(&series, state.frames.len()).map_err(err)?;
        } else {
            write_table::<TimeSeriesRow>(&series, &[]).map_err(err)?;
        }
        // The discharge rows the checkpoint knows of, written again from its record.
        if state.discharge_rows > 0 || dir.join("discharge.csv").exists() {
            let rows: Vec<DischargeRow> = world.removed[..state.discharge_rows].iter().map(discharge_row).collect();
            write_table(&dir.join("discharge.csv"), &rows).map_err(err)?;
        }
        // The stirrer's load rows up to the checkpoint; the run writes the later ones again.
        let loads = dir.join(LOADS_FILE);
        if loads.exists() {
            let t = world.time;
            let rows: Vec<LoadsRow> =
                read_table::<LoadsRow>(&loads).map_err(err)?.into_iter().filter(|r| r.time <= t + 1e-12).collect();
            write_table(&loads, &rows).map_err(err)?;
        }
        let mut r = Self::assemble(scenario, plan, world, params, state, dir);
        // Resumed from before its settled bed, the run has cut back the tables a bed's followers
        // copy: the bed goes until the run writes it again, the same, as it gets there.
        if ((r.t_mix - r.world.time) / r.params.dt - 0.5).floor() >= 1.0 {
            let _ = std::fs::remove_file(dir.join(SETTLED));
        }
        let p = &r.world.particles;
        r.last = Some(r.analyzer.frame(r.world.time, &p.position, &p.material, &p.mass, &p.radius));
        Ok(r)
    }

    /// Starts a run of `scenario` in `dir` from the settled bed of the run in `donor` (its
    /// [`SETTLED`]): the donor's frames, time series and loads up to that step are copied, its
    /// world takes this scenario's tools (the stirrer on this scenario's schedule), and the run
    /// goes on from there. The donor must differ from `scenario` only in what [`fill_part`]
    /// leaves out; the result is then the same, bit for bit, as a run started with
    /// [`Runner::start_scenario`].
    pub fn from_settled(scenario: Scenario, scenario_path: &Path, donor: &Path, dir: &Path) -> Result<Self, Error> {
        let settled = donor.join(SETTLED);
        if !settled.exists() {
            return Err(Error::run(format!(
                "{} holds no settled bed ({SETTLED}): the run there has not yet reached the end of its settling, or \
                 was started by a granmix that did not keep it; start this run on its own instead",
                donor.display()
            )));
        }
        let donor_path = donor.join("scenario.ron");
        let donor_scenario = Scenario::load(&donor_path).map_err(err)?;
        let mine = scenario.with_absolute_paths(scenario_path);
        if scenario_hash(&fill_part(&donor_scenario)) != scenario_hash(&fill_part(&mine)) {
            return Err(Error::run(format!(
                "{} fills and settles another bed than this scenario: the two may differ only in `schedule`, \
                 `phases.mix`, `phases.discharge`, `phases.discharge_rpm`, `name` and `analysis`. Start this run \
                 on its own instead",
                donor_path.display()
            )));
        }
        let donor_plan = donor_scenario.plan(&donor_path).map_err(err)?;
        let plan = scenario.plan(scenario_path).map_err(err)?;
        let (built, params) = build_world(&scenario, &plan)?;
        let donor_params = step_params(&donor_scenario, &donor_plan);
        if donor_params.dt.to_bits() != params.dt.to_bits() || donor_params.skin.to_bits() != params.skin.to_bits() {
            return Err(Error::run(format!(
                "{}: its time step or skin differs from this scenario's; start this run on its own instead",
                donor_path.display()
            )));
        }
        let (mut world, extra) = read_checkpoint_with(&settled).map_err(err)?;
        let mut state: RunState = bincode::deserialize(&extra)
            .map_err(|e| Error::run(format!("{}: the run state cannot be read ({e})", settled.display())))?;
        if donor_scenario.analysis != scenario.analysis {
            return Err(Error::run(format!(
                "{} scores mixing differently (its `analysis`): its time-series rows up to the bed would carry its \
                 scoring, not this scenario's. Start this run on its own instead",
                donor_path.display()
            )));
        }
        // The same parts (an STL edited at the same path is another mesh), at rest at the bed.
        let same_part = |(a, b): (&Tool, &Tool)| {
            a.name == b.name && a.mesh == b.mesh && a.sidedness == b.sidedness && a.material == b.material
        };
        if world.tools.len() != built.tools.len() || !world.tools.iter().zip(&built.tools).all(same_part) {
            return Err(Error::run(format!(
                "{}: the bed was settled against other parts than this scenario's (a mesh file changed since, or \
                 another vessel); start this run on its own instead",
                settled.display()
            )));
        }
        let turning =
            built.tools.iter().find(|t| t.motion.rpm(world.time) != 0.0 || t.motion.pose(world.time).angle != 0.0);
        if let Some(t) = turning {
            return Err(Error::run(format!(
                "{}: this scenario's {} already turns at the bed's time, {} s; start this run on its own instead",
                settled.display(),
                t.name,
                world.time
            )));
        }
        world.tools = built.tools;
        // This run's directory, as a new run makes it, then the donor's output up to the bed.
        state.scenario_hash = Self::new_run_directory(&scenario, scenario_path, dir, &world)?;
        let copy = |name: &str| -> Result<(), Error> {
            let from = donor.join(name);
            std::fs::copy(&from, dir.join(name)).map_err(|e| Error::io(&from, "cannot copy the donor's output", e))?;
            Ok(())
        };
        for &(_, k) in &state.frames {
            copy(&format!("particles_{k:05}.vtu"))?;
            copy(&format!("stirrer_{k:05}.vtp"))?;
        }
        // The donor may still be running: only its whole rows up to the bed are taken (its frames
        // and the loads rows to the bed were written before the bed was).
        // A donor resumed from a checkpoint before its bed has cut its tables back: refuse them.
        let short = |what: &str| {
            Error::run(format!(
                "{}: its {what} does not reach its settled bed (the run there was resumed from before it); start \
                 this run on its own, or later",
                donor.display()
            ))
        };
        let t_bed = world.time;
        let frames = state.frames.len();
        let (rows, _) = copy_rows(&donor.join("timeseries.csv"), &dir.join("timeseries.csv"), |k, _| k < frames)?;
        if rows != frames {
            return Err(short("time series"));
        }
        if let Some(every) = scenario.output.loads_every {
            let (rows, last) = copy_rows(&donor.join(LOADS_FILE), &dir.join(LOADS_FILE), |_, t| t <= t_bed + 1e-12)?;
            // A row is due every `every` up to the bed.
            if t_bed >= 2.0 * every && (rows == 0 || last < t_bed - 2.0 * every) {
                return Err(short("loads table"));
            }
        }
        write_frame_lists(dir, &state.frames)?;
        let r = Self::assemble(scenario, plan, world, params, state, dir);
        r.checkpoint()?;
        // The bed serves this run's own followers as well, once the run can be resumed.
        let _ = std::fs::remove_file(dir.join(SETTLED));
        if std::fs::hard_link(&settled, dir.join(SETTLED)).is_err() {
            copy(SETTLED)?;
        }
        Self::resume(dir)
    }

    fn assemble(scenario: Scenario, plan: Plan, world: World, params: StepParams, state: RunState, dir: &Path) -> Self {
        let ph = &scenario.phases;
        let t_fill = ph.fill;
        let t_mix = ph.fill + ph.settle;
        let t_discharge = t_mix + ph.mix;
        let t_end = t_discharge + ph.discharge;
        let stirrer = world.tools.len() - 1 - scenario.mixer.fixed.len();
        let analyzer = Analyzer::new(&scenario, &plan);
        let next_loads = scenario.output.loads_every.map_or(f64::INFINITY, |every| next_multiple(world.time, every));
        Self {
            scenario,
            plan,
            world,
            params,
            pipeline: Pipeline::new(),
            state,
            dir: dir.to_path_buf(),
            t_fill,
            t_mix,
            t_discharge,
            t_end,
            stirrer,
            analyzer,
            last: None,
            near_inlets: Vec::new(),
            particle_steps: 0.0,
            next_loads,
            loads: Vec::new(),
        }
    }

    /// The phase at the current time.
    pub fn phase(&self) -> RunPhase {
        self.phase_at(self.world.time)
    }

    /// The phase at time `t` [s].
    pub fn phase_at(&self, t: f64) -> RunPhase {
        if t >= self.t_end - 1e-12 {
            RunPhase::Done
        } else if t < self.t_fill {
            RunPhase::Fill
        } else if t < self.t_mix {
            RunPhase::Settle
        } else if t < self.t_discharge - 1e-12 {
            RunPhase::Mix
        } else {
            RunPhase::Discharge
        }
    }

    /// Parcels inserted and planned (excipient + API).
    pub fn fill_status(&self) -> (usize, usize) {
        (self.state.inserted.0 + self.state.inserted.1, self.plan.particles.0 + self.plan.particles.1)
    }

    /// Runs to the end (or until `stop` is set), calling `progress` at every frame.
    pub fn run(&mut self, stop: &AtomicBool, mut progress: impl FnMut(&Progress)) -> Result<Outcome, Error> {
        let started = std::time::Instant::now();
        let dt = self.params.dt;
        while self.phase() != RunPhase::Done {
            if stop.load(Ordering::Relaxed) {
                self.flush_loads()?;
                self.checkpoint()?;
                return Ok(Outcome::Stopped);
            }
            // Whole steps left before the last one that ends at least half a step before the
            // stirrer starts: at that step the bed is saved, and no step runs past it meanwhile.
            let to_settled = ((self.t_mix - self.world.time) / dt - 0.5).floor();
            if to_settled == 0.0 && self.scenario.phases.mix > 0.0 && !self.dir.join(SETTLED).exists() {
                self.flush_loads()?;
                self.write_state(&self.dir.join(SETTLED))?;
            }
            let filling = self.state.inserted.0 + self.state.inserted.1 < self.plan.particles.0 + self.plan.particles.1;
            if self.phase() == RunPhase::Discharge && self.world.sink_below.is_none() {
                self.world.sink_below = Some(sink_height(&self.plan));
            }
            let feeding = matches!(self.phase(), RunPhase::Fill | RunPhase::Settle);
            if filling && feeding {
                self.insert()?;
            }
            // Step up to the next event: a frame, a checkpoint, the end, or one step while filling.
            let mut next_event =
                self.state.next_output.min(self.state.next_checkpoint).min(self.t_end).min(self.next_loads);
            if self.world.time < self.t_discharge - 1e-12 {
                // Frame the bed as mixing ends, before the outlet opens.
                next_event = next_event.min(self.t_discharge);
            }
            let mut steps = (((next_event - self.world.time) / dt - 1e-9).ceil() as u64).max(1);
            if filling && feeding {
                steps = 1;
            }
            if to_settled >= 1.0 {
                steps = steps.min(to_settled as u64);
            }
            steps = steps.min(1000);
            self.particle_steps += self.world.particles.len() as f64 * steps as f64;
            self.pipeline.run(&mut self.world, &self.params, steps).map_err(|e| self.step_error(e))?;
            if self.world.time >= self.next_loads - 1e-12 {
                self.record_loads();
            }
            let mix_end = self.world.time >= self.t_discharge - 1e-12
                && self.state.frames.last().is_none_or(|&(t, _)| t < self.t_discharge - 1e-12);
            if self.world.time >= self.state.next_output - 1e-12 || mix_end {
                self.frame()?;
                progress(&self.progress(started.elapsed().as_secs_f64()));
            }
            if self.world.time >= self.state.next_checkpoint - 1e-12 {
                self.flush_loads()?;
                self.checkpoint()?;
                self.state.next_checkpoint += self.scenario.output.checkpoint_every;
            }
        }
        if self.state.frames.last().is_none_or(|&(t, _)| t < self.world.time) {
            self.frame()?;
        }
        self.flush_loads()?;
        self.checkpoint()?;
        Ok(Outcome::Finished)
    }

    /// A step error with what the run knows about its cause: a parcel that left the domain far
    /// faster than the stirrer or the fall from the inlets could move it was shot out of an
    /// overlap (time step, speed, parcel size or mesh unit), a slow one found a gap.
    fn step_error(&self, e: crate::sim::StepError) -> Error {
        let crate::sim::StepError::LeftDomain { velocity, .. } = e else {
            return err(e);
        };
        let t = self.world.time;
        let omega = self.world.tools[self.stirrer].motion.rpm(t).abs() * std::f64::consts::TAU / 60.0;
        let tip = omega * crate::plausibility::radial_extent(&self.plan.stirrer);
        // Parcels enter at 2 m/s and fall at most the vessel's height.
        let fall = 2.0 + (2.0 * 9.81 * self.plan.geometry.depth()).sqrt();
        let speed = velocity.length();
        let cause = if speed > 3.0 * tip.max(fall) {
            format!(
                "It moved at {speed:.2} m/s, far faster than the blade tips ({tip:.2} m/s) or the fall from the inlets \
                 ({fall:.1} m/s) could drive it: it was shot out of a deep overlap, not through a gap. Look for a time \
                 step forced above the Rayleigh rule, an extreme stirrer speed, parcels too large for the gaps, or a \
                 mesh in the wrong unit."
            )
        } else {
            format!(
                "It moved at {speed:.2} m/s, no faster than the stirrer ({tip:.2} m/s at the blade tips) and gravity \
                 drive the powder: look for a gap in the vessel (a missing cover or plate, an STL part that does not \
                 close the vessel)."
            )
        };
        Error::run(format!("{e} {cause}"))
    }

    fn progress(&self, wall: f64) -> Progress {
        Progress {
            time: self.world.time,
            end: self.t_end,
            phase: self.phase(),
            rpm: self.world.tools[self.stirrer].motion.rpm(self.world.time),
            particles: self.world.particles.len(),
            kinetic_energy: self.world.kinetic_energy(),
            torque: self.world.tool_loads.get(self.stirrer).map_or(0.0, |l| l.axial_torque),
            wall_seconds: wall,
            mixing_degree: self.last.and_then(|f| f.mixing).map(|m| m.mean),
        }
    }

    /// Inserts the parcels due by the end of this step in the columns under the two inlets
    /// (100 mm tall, falling at 2 m/s); a crowded column defers the rest to the next step, and
    /// parcels not in by the end of filling follow during settling.
    fn insert(&mut self) -> Result<(), Error> {
        if self.plan.initial.is_some() {
            return self.insert_bed();
        }
        let (n_exc, n_api) = self.plan.particles;
        let total = n_exc + n_api;
        let due =
            ((total as f64) * ((self.world.time + self.params.dt) / self.t_fill.max(1e-300)).min(1.0)).round() as usize;
        let r_max = self.plan.max_parcel_diameter() / 2.0;
        let g = &self.plan.geometry;
        let top = g.feed_top(r_max);
        let column = g.feed_column();
        if self.state.inserted.0 + self.state.inserted.1 >= due {
            return Ok(());
        }
        // Only particles within reach of the two insertion columns can overlap a new parcel:
        // gather them once per step instead of testing every particle for every insertion.
        let near = &mut self.near_inlets;
        near.clear();
        let p = &self.world.particles;
        for (q, rq) in p.position.iter().zip(&p.radius) {
            let in_height = q.z > top - column - 2.0 * r_max - 1e-6 && q.z < top + 2.0 * r_max + 1e-6;
            let near_inlet = g.inlets.iter().any(|i| {
                let reach = i.radius + 2.0 * r_max + 1e-6;
                let (dx, dy) = (q.x - i.x, q.y - i.y);
                dx * dx + dy * dy < reach * reach
            });
            if in_height && near_inlet {
                near.push((*q, *rq));
            }
        }
        while self.state.inserted.0 + self.state.inserted.1 < due {
            let (ie, ia) = self.state.inserted;
            let api = match self.scenario.fill.mode {
                FillMode::Inlets => {
                    ia < n_api && (ie >= n_exc || (ia + 1) as f64 * n_exc as f64 <= (ie + 1) as f64 * n_api as f64)
                }
                FillMode::Layered => ie >= n_exc / 2 && ia < n_api,
                FillMode::Positions { .. } => unreachable!("a positions fill is placed by insert_bed"),
            };
            // Parcel k of a species has the k-th size of its stream, the one the plan counted.
            let radius = if api {
                self.plan.sizes.1.diameter(self.scenario.seed, SIZE_STREAM_API, ia as u64) / 2.0
            } else {
                self.plan.sizes.0.diameter(self.scenario.seed, SIZE_STREAM_EXCIPIENT, ie as u64) / 2.0
            };
            // The inlets take turns.
            let inlet = g.inlets[(ie + ia) % g.inlets.len()];
            let r_in = (inlet.radius - radius - 0.5e-3).max(0.0);
            let mut placed = false;
            for _ in 0..8 {
                let (u, v, w) =
                    (splitmix(&mut self.state.rng), splitmix(&mut self.state.rng), splitmix(&mut self.state.rng));
                let (rr, a) = (r_in * u.sqrt(), std::f64::consts::TAU * v);
                let x = DVec3::new(inlet.x + rr * a.cos(), inlet.y + rr * a.sin(), top - column * w);
                let free =
                    self.near_inlets.iter().all(|(q, rq)| (*q - x).length_squared() >= (radius + rq) * (radius + rq))
                        && clear_of_tools(&self.world, x, radius);
                if free {
                    self.near_inlets.push((x, radius));
                    push_parcel(
                        &mut self.world,
                        &mut self.state.inserted,
                        &self.plan,
                        x,
                        DVec3::new(0.0, 0.0, -2.0),
                        radius,
                        api,
                    );
                    placed = true;
                    break;
                }
            }
            if !placed {
                break; // the inlet is crowded: the rest waits for the next step
            }
        }
        Ok(())
    }

    /// Places the particles of a positions fill at rest, all at once; refuses a particle that
    /// lies outside the domain or cuts deep into a part (a tenth of its radius).
    fn insert_bed(&mut self) -> Result<(), Error> {
        let Some(bed) = &self.plan.initial else { return Ok(()) };
        let jitter = match &self.scenario.fill.mode {
            FillMode::Positions { jitter, .. } => *jitter,
            _ => 0.0,
        };
        let (lo, hi) = self.world.domain.unwrap_or((DVec3::splat(f64::NEG_INFINITY), DVec3::splat(f64::INFINITY)));
        let mut out = [crate::tool::MeshContact::NONE; crate::tool::MAX_CONTACTS_PER_TOOL];
        for k in 0..bed.position.len() {
            let (mut x, radius, api) = (bed.position[k], bed.radius[k], bed.api[k]);
            if jitter > 0.0 {
                let mut u = || 2.0 * splitmix(&mut self.state.rng) - 1.0;
                x += jitter * DVec3::new(u(), u(), u());
            }
            let fail = |what: String| {
                Error::run(format!(
                    "{}: particle {} at ({:.2}, {:.2}, {:.2}) mm {what}; fix the file or the vessel (`fill.mode`)",
                    bed.file.display(),
                    bed.id[k],
                    x.x * 1e3,
                    x.y * 1e3,
                    x.z * 1e3
                ))
            };
            if !(x.cmpge(lo).all() && x.cmple(hi).all()) {
                return Err(fail("lies outside the simulation domain around the vessel".into()));
            }
            let w = &self.world;
            for t in w.tools.iter().filter(|t| t.is_active(w.time)) {
                if t.contacts(x, 0.9 * radius, &t.motion.pose(w.time), &mut out) > 0 {
                    return Err(fail(format!("cuts into `{}` by more than a tenth of its radius", t.name)));
                }
            }
            push_parcel(&mut self.world, &mut self.state.inserted, &self.plan, x, DVec3::ZERO, radius, api);
        }
        Ok(())
    }

    fn frame(&mut self) -> Result<(), Error> {
        let k = self.state.frames.len() as u32;
        write_particles_vtu(&self.dir.join(format!("particles_{k:05}.vtu")), &self.world.particles).map_err(err)?;
        let tool = &self.world.tools[self.stirrer];
        write_mesh_vtp(&self.dir.join(format!("stirrer_{k:05}.vtp")), &tool.mesh, &tool.motion.pose(self.world.time))
            .map_err(err)?;
        self.state.frames.push((self.world.time, k));
        write_frame_lists(&self.dir, &self.state.frames)?;
        let p = &self.world.particles;
        let indices = self.analyzer.frame(self.world.time, &p.position, &p.material, &p.mass, &p.radius);
        self.last = Some(indices);
        self.append_discharge()?;
        let w = &self.world;
        let load = w.tool_loads.get(self.stirrer).copied().unwrap_or_default();
        let n_api = w.particles.material.iter().filter(|m| **m == API).count();
        let row = TimeSeriesRow {
            time: w.time,
            // A frame belongs to the phase of the step that led to it (the frame as mixing ends
            // is a mixing frame).
            phase: self.phase_at(self.world.time - 0.5 * self.params.dt).name().into(),
            stirrer_rpm: w.tools[self.stirrer].motion.rpm(w.time),
            excipient_parcels: w.particles.len() - n_api,
            api_parcels: n_api,
            kinetic_energy: w.kinetic_energy(),
            rotational_energy: w.rotational_energy(),
            stirrer_torque: load.axial_torque,
            stirrer_power: load.power,
            contacts: w.contact_count(),
            mixing_degree: indices.mixing.map(|m| m.mean),
            mixing_degree_normalised: indices.mixing.map(|m| m.normalised),
            lacey: indices.lacey.map(|l| l.index),
            rsd_cells: indices.lacey.map(|l| l.rsd),
            porosity: indices.porosity.map(|p| p.porosity),
            discharged: w.removed.iter().map(|r| r.mass).sum(),
        };
        append_rows(&self.dir.join("timeseries.csv"), &[row]).map_err(err)?;
        self.flush_loads()?;
        let every = self.scenario.output.every;
        self.state.next_output = next_multiple(self.world.time, every);
        Ok(())
    }

    /// Keeps the stirrer's loads of this step for `loads.csv` and sets the time of the next row.
    fn record_loads(&mut self) {
        let Some(every) = self.scenario.output.loads_every else { return };
        let w = &self.world;
        let load = w.tool_loads.get(self.stirrer).copied().unwrap_or_default();
        self.loads.push(LoadsRow {
            time: w.time,
            stirrer_rpm: w.tools[self.stirrer].motion.rpm(w.time),
            stirrer_torque: load.axial_torque,
            stirrer_power: load.power,
        });
        self.next_loads = next_multiple(w.time, every);
    }

    /// Writes the load rows kept since the last call to `loads.csv`.
    fn flush_loads(&mut self) -> Result<(), Error> {
        if self.scenario.output.loads_every.is_none() {
            return Ok(());
        }
        let path = self.dir.join(LOADS_FILE);
        if !path.exists() {
            write_table::<LoadsRow>(&path, &[]).map_err(err)?;
        }
        append_rows(&path, &self.loads).map_err(err)?;
        self.loads.clear();
        Ok(())
    }

    /// Appends the parcels that left since the last call to `discharge.csv`.
    fn append_discharge(&mut self) -> Result<(), Error> {
        let removed = &self.world.removed;
        if removed.len() == self.state.discharge_rows {
            return Ok(());
        }
        let rows: Vec<DischargeRow> = removed[self.state.discharge_rows..].iter().map(discharge_row).collect();
        append_rows(&self.dir.join("discharge.csv"), &rows).map_err(err)?;
        self.state.discharge_rows = removed.len();
        Ok(())
    }

    /// Particle-steps simulated by this runner (since it was started or resumed).
    pub fn particle_steps(&self) -> f64 {
        self.particle_steps
    }

    /// The indices of the last frame.
    pub fn last_indices(&self) -> Option<FrameIndices> {
        self.last
    }

    /// Writes `checkpoint.bin` (world + run state) atomically, keeping the one before as
    /// [`PREVIOUS_CHECKPOINT`]: a hard link to it is made before the new file replaces it, so a
    /// kill at any moment leaves `checkpoint.bin` whole.
    pub fn checkpoint(&self) -> Result<(), Error> {
        let (current, previous) = (self.dir.join("checkpoint.bin"), self.dir.join(PREVIOUS_CHECKPOINT));
        if current.exists() {
            let _ = std::fs::remove_file(&previous);
            if std::fs::hard_link(&current, &previous).is_err() {
                std::fs::copy(&current, &previous)
                    .map_err(|e| Error::io(&previous, "cannot keep the previous checkpoint", e))?;
            }
        }
        self.write_state(&current)
    }

    /// Writes the world and the run state to `path` atomically.
    fn write_state(&self, path: &Path) -> Result<(), Error> {
        let extra =
            bincode::serialize(&self.state).map_err(|e| Error::run(format!("cannot encode the run state ({e})")))?;
        write_checkpoint_with(path, &self.world, &extra).map_err(err)
    }
}

/// Options of [`run_to_completion`] and [`Runner::run_to_completion`].
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Set (e.g. by Ctrl-C) to stop the run after writing a checkpoint.
    pub stop: Option<&'a AtomicBool>,
    /// Called at every frame.
    pub progress: Option<&'a mut dyn FnMut(&Progress)>,
    /// Revision of the code that runs, recorded in the manifest.
    pub revision: Option<String>,
}

/// What [`run_to_completion`] did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// How the simulation ended.
    pub outcome: Outcome,
    /// The run directory.
    pub dir: PathBuf,
    /// Wall-clock time of the simulation [s].
    pub wall_time_s: f64,
    /// Parcels fed in and planned, when fewer went in than planned before mixing began.
    pub fill_shortfall: Option<(usize, usize)>,
    /// The analysis of the finished run.
    pub analysis: Option<crate::analysis::RunAnalysis>,
    /// Wall-clock time of the analysis [s].
    pub analysis_wall_time_s: f64,
    /// The figures a study compares (also in `summary.json`).
    pub summary: Option<RunSummary>,
}

/// Starts the run of `scenario` (STL paths relative to `scenario_path`) in `dir` and takes it to
/// the end: the simulation with its frames, time series and checkpoints, then `manifest.json`,
/// the mixing analysis (`granmix analyze`'s reports) and `summary.json`, written last, so that
/// its presence marks a run that finished with all its reports.
pub fn run_to_completion(
    scenario: Scenario,
    scenario_path: &Path,
    dir: &Path,
    options: RunOptions,
) -> Result<RunReport, Error> {
    Runner::start_scenario(scenario, scenario_path, dir)?.run_to_completion(options)
}

/// Resumes the run in `dir` from its checkpoint and takes it to the end like [`run_to_completion`].
pub fn resume_to_completion(dir: &Path, options: RunOptions) -> Result<RunReport, Error> {
    Runner::resume(dir)?.run_to_completion(options)
}

/// The manifest of a run directory.
pub const MANIFEST: &str = "manifest.json";
/// The summary of a finished run directory.
pub const SUMMARY: &str = "summary.json";

impl Runner {
    /// Runs to the end like [`run_to_completion`].
    pub fn run_to_completion(mut self, options: RunOptions) -> Result<RunReport, Error> {
        let never = AtomicBool::new(false);
        let stop = options.stop.unwrap_or(&never);
        let mut no_progress = |_: &Progress| {};
        let progress: &mut dyn FnMut(&Progress) = match options.progress {
            Some(p) => p,
            None => &mut no_progress,
        };
        let started = std::time::Instant::now();
        let outcome = self.run(stop, progress)?;
        let wall = started.elapsed().as_secs_f64();
        let (inserted, planned) = self.fill_status();
        let dir = self.dir.clone();
        let mut manifest = serde_json::json!({
            "scenario": self.scenario.name,
            "granmix_version": env!("CARGO_PKG_VERSION"),
            "physics_revision": crate::sim::PHYSICS_REVISION,
            "git_revision": options.revision.unwrap_or_else(|| "unknown".into()),
            "seed": self.scenario.seed,
            "particles": self.world.particles.len(),
            "parcels_planned": planned,
            "parcels_inserted": inserted,
            "parcels_discharged": self.world.removed.len(),
            "simulated_time_s": self.world.time,
            "steps": self.world.step,
            "wall_time_s": wall,
            "particle_steps_per_s": self.particle_steps() / wall.max(1e-9),
            "outcome": format!("{outcome:?}"),
        });
        let write_manifest = |m: &serde_json::Value| write_json(&dir.join(MANIFEST), m).map_err(err);
        // The manifest of the finished simulation comes first, so that a failing analysis cannot
        // lose it; `granmix analyze` can be run again later.
        write_manifest(&manifest)?;
        let mut report = RunReport {
            outcome,
            dir: dir.clone(),
            wall_time_s: wall,
            fill_shortfall: (inserted < planned).then_some((inserted, planned)),
            analysis: None,
            analysis_wall_time_s: 0.0,
            summary: None,
        };
        if outcome == Outcome::Finished {
            let t = std::time::Instant::now();
            let analysis = crate::analysis::analyze_run(&dir).map_err(|e| {
                Error::run(format!("the run finished, but its analysis failed: {e}; fix and run `granmix analyze`"))
            })?;
            report.analysis_wall_time_s = t.elapsed().as_secs_f64();
            manifest["analysis_wall_time_s"] = serde_json::json!(report.analysis_wall_time_s);
            write_manifest(&manifest)?;
            let summary = write_summary(&dir, &self.scenario, &analysis)?;
            report.analysis = Some(analysis);
            report.summary = Some(summary);
        }
        Ok(report)
    }
}

/// Makes the summary of the finished run in `dir` from its `analysis` and writes `summary.json`.
pub fn write_summary(
    dir: &Path,
    scenario: &Scenario,
    analysis: &crate::analysis::RunAnalysis,
) -> Result<RunSummary, Error> {
    let summary = RunSummary::from_run_dir(dir, scenario, analysis)?;
    write_json(&dir.join(SUMMARY), &summary).map_err(err)?;
    Ok(summary)
}

/// Copies the header of the CSV file `from` to `to`, then its whole rows (those that end in a
/// line break) while `keep(row index, first field)` holds; the first field is read as a number
/// (NaN when it is not one). Returns the rows copied and the first field of the last of them.
fn copy_rows(from: &Path, to: &Path, keep: impl Fn(usize, f64) -> bool) -> Result<(usize, f64), Error> {
    let text = std::fs::read_to_string(from).map_err(|e| Error::io(from, "cannot read the donor's table", e))?;
    let mut lines = text.split_inclusive('\n');
    let mut out = String::from(lines.next().unwrap_or_default());
    let (mut rows, mut last) = (0, f64::NAN);
    for (k, line) in lines.enumerate() {
        let first = line.split(',').next().and_then(|f| f.trim().parse::<f64>().ok()).unwrap_or(f64::NAN);
        if !line.ends_with('\n') || !keep(k, first) {
            break;
        }
        out.push_str(line);
        (rows, last) = (rows + 1, first);
    }
    crate::io::atomic::write(to, &out).map_err(err)?;
    Ok((rows, last))
}

/// Writes `particles.pvd` and `stirrer.pvd`, the ParaView lists of the frames (time, number).
fn write_frame_lists(dir: &Path, frames: &[(f64, u32)]) -> Result<(), Error> {
    let list = |stem: &str, ext: &str| -> Vec<(f64, String)> {
        frames.iter().map(|&(t, k)| (t, format!("{stem}_{k:05}.{ext}"))).collect()
    };
    write_pvd(&dir.join("particles.pvd"), &list("particles", "vtu")).map_err(err)?;
    write_pvd(&dir.join("stirrer.pvd"), &list("stirrer", "vtp")).map_err(err)
}

/// The row of `discharge.csv` of a parcel that left.
fn discharge_row(r: &RemovedParticle) -> DischargeRow {
    DischargeRow { time: r.time, id: r.id.0, species: r.material.0, mass: r.mass, radius: r.radius }
}

/// Whether a parcel of `radius` [m] at `x` [m] is clear of every active tool: of the stirrer and
/// the fixed parts inside the vessel by 2.5 mm (or the tool's search margin), so that a centre
/// inside a thin blade or ribbon counts too, of the vessel walls by 0.25 mm. A parcel fed into a
/// ribbon that reaches into the insertion columns would start deep inside it and be shot out of
/// the vessel.
pub(crate) fn clear_of_tools(world: &World, x: DVec3, radius: f64) -> bool {
    let mut out = [crate::tool::MeshContact::NONE; crate::tool::MAX_CONTACTS_PER_TOOL];
    world.tools.iter().filter(|t| t.is_active(world.time)).all(|t| {
        let solid = t.name == "stirrer" || t.name.starts_with("fixed_");
        let clearance = if solid { 2.5e-3 } else { 0.25e-3 };
        let reach = (radius + clearance).min(t.margin()).max(radius);
        let pose = t.motion.pose(world.time);
        // A site clear of a solid tool's surface may still lie inside it (a parcel that fits
        // inside a shaft): it would be trapped there, rattling against the inner faces.
        t.contacts(x, reach, &pose, &mut out) == 0 && !(solid && t.encloses(x, &pose))
    })
}

/// Adds one parcel of the API (`api`) or the excipient of `plan` at `x` [m] moving at `v`
/// [m/s] to `world`, and counts it in `inserted` (excipient, API).
pub(crate) fn push_parcel(
    world: &mut World,
    inserted: &mut (usize, usize),
    plan: &Plan,
    x: DVec3,
    v: DVec3,
    radius: f64,
    api: bool,
) {
    let powder = if api { &plan.api } else { &plan.excipient };
    world.particles.push(ParticleInit {
        position: x,
        velocity: v,
        omega: DVec3::ZERO,
        radius,
        density: powder.true_density,
        material: if api { API } else { EXCIPIENT },
    });
    if api {
        inserted.1 += 1;
    } else {
        inserted.0 += 1;
    }
}

/// Height [m] below which discharged parcels leave: a parcel diameter (and 1 mm) under the outlet.
fn sink_height(plan: &Plan) -> f64 {
    let g = &plan.geometry;
    g.outlet.map_or(g.lower().z, |o| o.z) - plan.max_parcel_diameter() - 1e-3
}

/// How particles touch a part: on both faces when the scenario says so (`two_sided`).
fn sidedness(spec: &PartSpec) -> Sidedness {
    if spec.two_sided() {
        Sidedness::TwoSided
    } else {
        Sidedness::OneSided
    }
}

/// Builds the (empty) world of a scenario: material table, vessel, stirrer on its schedule
/// (at rest through filling and settling), fixed parts, domain bounds, step parameters.
pub fn build_world(scenario: &Scenario, plan: &Plan) -> Result<(World, StepParams), Error> {
    let mut world = World::new(ParticleSet::new(), vec![], plan.table.clone(), plan.law);
    let params = step_params(scenario, plan);
    // Tool search margins reach the largest possible parcel.
    let margin = plan.max_parcel_diameter() / 2.0 + params.skin;
    let ph = &scenario.phases;
    let t_open = ph.fill + ph.settle + ph.mix;
    for (k, (m, spec)) in plan.vessel.iter().zip(&scenario.mixer.vessel).enumerate() {
        let mut tool =
            Tool::new(&format!("vessel_{k}"), m.clone(), Motion::Fixed, WALL, margin).with_sidedness(sidedness(spec));
        if *spec == PartSpec::Generated(GeneratedPart::OutletPlate) && ph.discharge > 0.0 {
            // The lower cover opens when mixing ends.
            tool = tool.with_active_until(t_open);
        }
        world.add_tool(tool);
    }
    // The feeders close the inlets once filling is over.
    if scenario.mixer.vessel.contains(&PartSpec::Generated(GeneratedPart::TopCover)) {
        let caps =
            Tool::new("inlet_caps", mixer::inlet_caps().scaled(plan.geometry.scale), Motion::Fixed, WALL, margin);
        world.add_tool(caps.with_active_from(scenario.phases.fill));
    }
    let rest = ph.fill + ph.settle;
    let mut phases = vec![Phase { rpm: 0.0, duration: rest }];
    // The schedule over the mixing time (cut there, or its last speed held), then the discharge
    // speed: the one given, or the speed the stirrer had as mixing ended.
    let mut left = ph.mix;
    for p in plan.schedule.phase_list() {
        if left <= 0.0 {
            break;
        }
        phases.push(Phase { rpm: p.rpm, duration: p.duration.min(left) });
        left -= p.duration;
    }
    if left > 0.0 {
        let last = phases.last().map_or(0.0, |p| p.rpm);
        phases.push(Phase { rpm: last, duration: left });
    }
    let rpm = ph.discharge_rpm.unwrap_or_else(|| plan.schedule.rpm(ph.mix));
    phases.push(Phase { rpm, duration: ph.discharge.max(1e-9) });
    let schedule = SpeedSchedule::phases(phases, plan.schedule.acceleration()).map_err(err)?;
    world.add_tool(
        Tool::new(
            "stirrer",
            plan.stirrer.clone(),
            Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule },
            WALL,
            margin,
        )
        .with_sidedness(sidedness(&scenario.mixer.stirrer)),
    );
    for (k, (m, spec)) in plan.fixed.iter().zip(&scenario.mixer.fixed).enumerate() {
        world.add_tool(
            Tool::new(&format!("fixed_{k}"), m.clone(), Motion::Fixed, WALL, margin).with_sidedness(sidedness(spec)),
        );
    }
    let (lo, hi) = plan.geometry.bounds;
    world.domain = Some((
        DVec3::new(lo.x - 0.02, lo.y - 0.02, (lo.z - 0.02).min(sink_height(plan) - 0.01)),
        DVec3::new(hi.x + 0.02, hi.y + 0.02, hi.z + 0.02),
    ));
    // The sink opens with the outlet (`Runner::run`): before that a parcel below the cone is a
    // leak and stops the run.
    Ok((world, params))
}

/// The step parameters of a scenario's run (time step, skin, Rayleigh check, air drag), without
/// building its world: what [`Runner::resume`] needs besides the checkpoint.
pub fn step_params(scenario: &Scenario, plan: &Plan) -> StepParams {
    // The skin is half the smaller powder's mean parcel radius: it sets how often the list is
    // rebuilt, not what it finds.
    let skin = 0.5 * plan.excipient.diameter.min(plan.api.diameter) / 2.0;
    StepParams {
        max_rayleigh_fraction: 0.2,
        force_time_step: scenario.time_step.force,
        air_drag: plan.air_drag,
        ..StepParams::new(plan.dt, skin)
    }
}
