//! The `granmix` command line.
//!
//! * `granmix run [SCENARIO] [--out DIR]`: run a scenario (default: the built-in quickstart);
//! * `granmix resume DIR`: continue a run from its last checkpoint;
//! * `granmix analyze DIR`: re-run the mixing analysis on a run directory (also done at the end
//!   of `run`): indices per frame, maps, curves, cell-size study, virtual UV/Vis sampling;
//! * `granmix gap DATA --model SCENARIO`: diagnose the gap between measurements and the model
//!   (`docs/gap.md`); `granmix gap-export RUN… --out DIR` writes runs as a dataset, `granmix
//!   gap-dump DUMP --out FILE` a LIGGGHTS dump frame as a snapshot;
//! * `granmix check SCENARIO`: validate a scenario file and print what it resolves to: particles
//!   per species, Rayleigh time, time step, steps, particle-steps, the estimated run time and the
//!   frames' disk use, then what coarse graining changed for each powder (real particle against
//!   parcel).
//!
//! While a run goes on, a progress bar over simulated time shows on a terminal; when stderr is not
//! a terminal (CI, a pipe, a log file), every frame writes one plain line instead.
//!
//! Ctrl-C writes a checkpoint and exits; `granmix resume` continues bit for bit.

use clap::{Parser, Subcommand};
use granmix::analysis::{analyze_run, RunAnalysis};
use granmix::contact::timestep::rayleigh_time;
use granmix::contact::Interaction;
use granmix::powders::Powder;
use granmix::run::{write_summary, Outcome, Progress, RunOptions, Runner, MANIFEST};
use granmix::scenario::{CohesionScalingSpec, Plan, Scenario};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(name = "granmix", version, about = "DEM simulation of powder mixing in stirred mixers")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (default: the built-in quickstart).
    Run {
        /// The scenario file (RON); leave out for the built-in quickstart.
        scenario: Option<PathBuf>,
        /// Run directory (default: `runs/` followed by the scenario name).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: one per core); results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Start mixing from the settled bed of the run in this directory (its `settled.bin`),
        /// instead of filling and settling again: for a scenario that differs from that run
        /// only in speed schedule, mixing or discharge time. The result is the same to the bit.
        #[arg(long, value_name = "RUN_DIR")]
        settled_from: Option<PathBuf>,
    },
    /// Continue a run from its last checkpoint.
    Resume {
        /// The run directory.
        dir: PathBuf,
        /// Worker threads (default: one per core); results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Validate a scenario and print the derived quantities.
    Check {
        /// The scenario file (RON).
        scenario: PathBuf,
    },
    /// Re-run the mixing analysis on a run directory's saved frames and discharge.
    Analyze {
        /// The run directory.
        dir: PathBuf,
    },
    /// Diagnose the gap between measurements and a model: where it lies, which candidate
    /// effect causes it, how far it shrinks on withheld conditions (docs/gap.md).
    Gap {
        /// The dataset: a folder holding `dataset.ron`, or the manifest itself.
        data: PathBuf,
        /// The model scenario the conditions are set on.
        #[arg(long)]
        model: PathBuf,
        /// Candidate effects to try, comma-separated (default: the whole library).
        #[arg(long, value_delimiter = ',')]
        candidates: Vec<String>,
        /// Replicate seeds of each candidate at each magnitude (at least 2).
        #[arg(long, default_value_t = 2)]
        replicates: u32,
        /// Replicate seeds of the base model in each condition (at least `--replicates`; by
        /// default 6, or `--replicates` when that is more): the mean every residual is measured
        /// from, shared by every candidate's response.
        #[arg(long)]
        base_replicates: Option<u32>,
        /// Take the seed noise from the base model's own seeds (at least 4), each candidate
        /// variant with its own multiple of it, instead of pooling it over the library.
        #[arg(long)]
        own_seed_spread: bool,
        /// Worlds without an effect drawn for the targeted test (at least 20; 1,000 narrow the
        /// Monte Carlo error of a p-value the report calls borderline from ±0.015 to ±0.007).
        #[arg(long, default_value_t = 200)]
        worlds: usize,
        /// Measure the worlds without an effect with the seed noise of any library replicate
        /// instead of the base model's replicates' only (a more conservative test).
        #[arg(long)]
        library_null_noise: bool,
        /// Library magnitudes per candidate (1 or 2: the first N of each candidate's levels),
        /// to halve a costly library.
        #[arg(long, default_value_t = 2)]
        levels: usize,
        /// Cache of run directories shared with `cargo xtask sweep`.
        #[arg(long, default_value = "runs/cache")]
        cache: PathBuf,
        /// Report folder (default: reports/gap/DATASET).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Library runs at once.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Threads per run.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Print the library's size and cost only.
        #[arg(long)]
        dry_run: bool,
    },
    /// Write the measurements of finished granmix runs as a dataset (one condition per run),
    /// with lab-like noise: samples, torque, mixing degree, porosity and a snapshot as mixing ended.
    GapExport {
        /// Run directories, one per condition.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        /// The dataset folder to write.
        #[arg(long)]
        out: PathBuf,
        /// Dataset name.
        #[arg(long, default_value = "exported")]
        name: String,
        /// Assay RSD of each sample [-].
        #[arg(long, default_value_t = 0.01)]
        assay_rsd: f64,
        /// Seed of the noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Convert one frame of a LIGGGHTS `dump custom` file to a snapshot CSV of a dataset.
    GapDump {
        /// The dump file.
        dump: PathBuf,
        /// The snapshot CSV to write.
        #[arg(long)]
        out: PathBuf,
        /// Atom types that are the API, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "2")]
        api_types: Vec<i32>,
        /// Time step of the frame (default: the last).
        #[arg(long)]
        step: Option<u64>,
        /// Metres per length unit of the dump.
        #[arg(long, default_value_t = 1.0)]
        unit: f64,
    },
}

fn gap(
    data: &Path,
    model: &Path,
    candidates: &[String],
    (replicates, base_replicates, levels, own_seed_spread, worlds, library_null_noise): (
        u32,
        Option<u32>,
        usize,
        bool,
        usize,
        bool,
    ),
    cache: &Path,
    out: &Option<PathBuf>,
    (jobs, threads, dry_run): (usize, usize, bool),
) -> granmix::Result<()> {
    use granmix::gap::{dataset::Dataset, effects, run_gap_with, GapOptions};
    if levels == 0 {
        return Err(granmix::Error::run("--levels must be at least 1"));
    }
    if replicates < 2 {
        return Err(granmix::Error::run("--replicates must be at least 2: the seed spread is the model's noise"));
    }
    let base_replicates = base_replicates.unwrap_or(replicates.max(6));
    if base_replicates < replicates {
        return Err(granmix::Error::run(format!(
            "--base-replicates {base_replicates} is below --replicates {replicates}: give the base model at least as many seeds as a candidate"
        )));
    }
    let own_minimum = granmix::gap::diagnose::OWN_SPREAD_REPLICATES;
    if own_seed_spread && (base_replicates as usize) < own_minimum {
        return Err(granmix::Error::run(format!(
            "--own-seed-spread takes the seed noise from the base model's seeds and needs --base-replicates {own_minimum} or more (given {base_replicates})"
        )));
    }
    if jobs == 0 || threads == 0 {
        return Err(granmix::Error::run("--jobs and --threads must be at least 1"));
    }
    granmix::gap::diagnose::check_worlds(worlds).map_err(granmix::Error::run)?;
    let name = Dataset::load(data)?.spec.name;
    let out = out.clone().unwrap_or_else(|| PathBuf::from("reports").join("gap").join(&name));
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the granmix binary ({e})"))?;
    let opt = GapOptions {
        data: data.to_path_buf(),
        model: model.to_path_buf(),
        candidates: candidates.to_vec(),
        replicates: granmix::gap::LibraryReplicates { base: base_replicates, candidates: replicates },
        cache: cache.to_path_buf(),
        out: out.clone(),
        runner: granmix::sweep::RunnerOptions { jobs, threads, force: false, granmix: exe },
        dry_run,
        diagnose: granmix::gap::diagnose::DiagnoseOptions {
            own_seed_spread,
            null_draws: worlds,
            null_noise: if library_null_noise {
                granmix::gap::diagnose::NullNoise::Library
            } else {
                granmix::gap::diagnose::NullNoise::BaseModel
            },
            ..Default::default()
        },
    };
    let mut lib = effects::select(candidates)?;
    for c in &mut lib {
        c.levels.truncate(levels);
    }
    if let Some(r) = run_gap_with(&opt, &lib)? {
        let d = &r.diagnosis;
        println!("{}", d.verdict);
        for c in &d.candidates {
            println!(
                "  {:<20} magnitude {:>8.3}  held-out ΔG {:>7.1}  GR {:>6.1} % [{:.0}, {:.0}]  signature {:+.2}{}",
                c.name,
                c.magnitude,
                c.delta_g,
                100.0 * c.gap_reduction,
                100.0 * c.gap_reduction_interval.0,
                100.0 * c.gap_reduction_interval.1,
                c.signature,
                if c.explains { "  explains" } else { "" }
            );
        }
        println!("report: {}", out.join("report.md").display());
    }
    Ok(())
}

fn gap_export(runs: &[PathBuf], out: &Path, name: &str, assay_rsd: f64, seed: u64) -> granmix::Result<()> {
    use granmix::gap::dataset::{DatasetSpec, FORMAT};
    use granmix::gap::export::{condition_from_run, LabNoise};
    let mut conditions = Vec::new();
    for (k, dir) in runs.iter().enumerate() {
        let cname = dir.file_name().map_or(format!("run{k}"), |n| n.to_string_lossy().replace(' ', "_"));
        let noise = LabNoise { assay_rsd, seed: seed.wrapping_add(k as u64), ..Default::default() };
        conditions.push(condition_from_run(dir, &cname, None, Vec::new(), out, &noise)?);
    }
    let spec = DatasetSpec {
        format: FORMAT,
        name: name.to_string(),
        description: format!("exported from {} granmix run(s) with lab-like noise", runs.len()),
        source: runs.iter().map(|r| r.display().to_string()).collect::<Vec<_>>().join(", "),
        conditions,
    };
    granmix::io::documents::write_ron(&out.join("dataset.ron"), &spec)?;
    eprintln!(
        "wrote {} (give each condition its `set` fields and `group` before diagnosing)",
        out.join("dataset.ron").display()
    );
    Ok(())
}

fn gap_dump(dump: &Path, out: &Path, api_types: &[i32], step: Option<u64>, unit: f64) -> granmix::Result<()> {
    let snap = granmix::gap::export::snapshot_from_dump(dump, step, api_types, unit)?;
    let csv = granmix::gap::dataset::snapshot_csv(&snap);
    granmix::io::atomic::write(out, csv)?;
    eprintln!("wrote {} particles to {}", snap.id.len(), out.display());
    Ok(())
}

fn check(path: &Path) -> granmix::Result<()> {
    let scenario = Scenario::load(path)?;
    let plan = scenario.plan(path)?;
    for w in &plan.warnings {
        eprintln!("warning: {w}");
    }
    let f = &scenario.fill;
    println!("scenario        {} ({})", scenario.name, path.display());
    println!(
        "fill            {:.3} kg, API {:.1} %, coarse graining s = {}",
        f.total_mass,
        100.0 * f.api_fraction,
        f.coarse_graining
    );
    println!(
        "excipient       {}: {} parcels of {:.1} µm, {:.1} kg/m³",
        plan.excipient.name,
        plan.particles.0,
        plan.excipient.diameter * 1e6,
        plan.excipient.true_density
    );
    println!(
        "API             {}: {} parcels of {:.1} µm, {:.1} kg/m³",
        plan.api.name,
        plan.particles.1,
        plan.api.diameter * 1e6,
        plan.api.true_density
    );
    println!("Rayleigh time   {:.4e} s (smallest parcel)", plan.rayleigh_time);
    println!("time step       {:.4e} s ({:.1} % of T_R)", plan.dt, 100.0 * plan.dt / plan.rayleigh_time);
    let p = &scenario.phases;
    println!(
        "phases          fill {} s, settle {} s, mix {} s, discharge {} s: {} steps",
        p.fill, p.settle, p.mix, p.discharge, plan.steps
    );
    let phases: Vec<String> = plan.schedule.phase_list().iter().map(|p| format!("{} rpm", p.rpm)).collect();
    println!("stirrer         {}", phases.join(" / "));
    println!(
        "cost            {:.3e} particle-steps, about {:.1} min on this kind of machine (2 cores)",
        plan.particle_steps,
        plan.estimated_seconds() / 60.0
    );
    println!(
        "disk            {} frames (every {} s), about {} of frames",
        plan.frames,
        scenario.output.every,
        bytes_text(plan.disk_bytes)
    );
    coarse_graining_table(&scenario, &plan);
    Ok(())
}

/// The real powder behind a coarse-grained parcel: diameter `d / s`, cohesion energy density
/// undone by the factor the scaling applied (`k`); every other property is shared.
fn real_powder(parcel: &Powder, s: f64, k: f64) -> Powder {
    let undo = |i: Interaction| Interaction { cohesion_energy_density: i.cohesion_energy_density / k, ..i };
    Powder {
        diameter: parcel.diameter / s,
        self_interaction: undo(parcel.self_interaction),
        wall_interaction: undo(parcel.wall_interaction),
        ..parcel.clone()
    }
}

/// `v` with four significant digits, without an exponent for everyday magnitudes.
fn sig4(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    if (-3..7).contains(&magnitude) {
        format!("{v:.*}", (3 - magnitude).max(0) as usize)
    } else {
        format!("{v:.3e}")
    }
}

/// A size on disk [bytes] in kB, MB or GB.
fn bytes_text(b: f64) -> String {
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else if b >= 1e6 {
        format!("{:.1} MB", b / 1e6)
    } else {
        format!("{:.0} kB", b / 1e3)
    }
}

/// A mass [kg] in mg, µg or ng, whichever gives a number of at least 1.
fn mass_text(kg: f64) -> String {
    let (value, unit) = if kg >= 1e-6 {
        (kg * 1e6, "mg")
    } else if kg >= 1e-9 {
        (kg * 1e9, "µg")
    } else {
        (kg * 1e12, "ng")
    };
    format!("{} {unit}", sig4(value))
}

/// A count: in full up to ten million, with an exponent above.
fn count_text(n: f64) -> String {
    if n < 1e7 {
        format!("{n:.0}")
    } else {
        format!("{n:.3e}")
    }
}

/// The factor from `real` to `parcel`: `×6`, `÷216`, `×1`.
fn change_text(real: f64, parcel: f64) -> String {
    let short = |v: f64| {
        let t = sig4(v);
        if t.contains('.') && !t.contains('e') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    };
    let r = parcel / real;
    if (r - 1.0).abs() < 1e-9 {
        "×1".into()
    } else if r > 1.0 {
        format!("×{}", short(r))
    } else {
        format!("÷{}", short(1.0 / r))
    }
}

/// `granmix check`'s table of what coarse graining changed, powder by powder.
fn coarse_graining_table(scenario: &Scenario, plan: &Plan) {
    let f = &scenario.fill;
    let s = f.coarse_graining;
    let (k, rule) = match f.cohesion_scaling {
        CohesionScalingSpec::StressPreserving => (1.0, "StressPreserving: k_c kept"),
        CohesionScalingSpec::BondPreserving => (s, "BondPreserving: k_c × s"),
    };
    let row = |label: &str, real: &str, parcel: &str, change: &str| {
        println!("  {label:<28}{real:>14}{parcel:>14}{change:>11}");
    };
    println!();
    println!("coarse graining (s = {s}, {rule})");
    row("", "real", "parcel", "change");
    let api_mass = f.total_mass * f.api_fraction;
    for (parcel, parcels, mass) in
        [(&plan.excipient, plan.particles.0, f.total_mass - api_mass), (&plan.api, plan.particles.1, api_mass)]
    {
        let real = real_powder(parcel, s, k);
        println!("{} ({mass:.3} kg)", parcel.name);
        let (d_real, d_parcel) = (real.diameter, parcel.diameter);
        row("diameter [µm]", &sig4(d_real * 1e6), &sig4(d_parcel * 1e6), &change_text(d_real, d_parcel));
        let (n_parcel, n_real) = (parcels as f64, parcels as f64 * s.powi(3));
        row("particles in the fill", &count_text(n_real), &count_text(n_parcel), &change_text(n_real, n_parcel));
        let (m_real, m_parcel) = (real.parcel_mass(1.0), parcel.parcel_mass(1.0));
        row("mass per particle", &mass_text(m_real), &mass_text(m_parcel), &change_text(m_real, m_parcel));
        for (label, before, after) in [
            ("k_c particle–particle [J/m³]", &real.self_interaction, &parcel.self_interaction),
            ("k_c particle–wall [J/m³]", &real.wall_interaction, &parcel.wall_interaction),
        ] {
            let (b, a) = (before.cohesion_energy_density, after.cohesion_energy_density);
            row(label, &sig4(b), &sig4(a), &change_text(b, a));
        }
        let t_real = rayleigh_time(d_real / 2.0, &real.material());
        let t_parcel = rayleigh_time(d_parcel / 2.0, &parcel.material());
        row("Rayleigh time [µs]", &sig4(t_real * 1e6), &sig4(t_parcel * 1e6), &change_text(t_real, t_parcel));
    }
    println!("kept as they are (Bierwisch et al. 2009; docs/physics.md §7, §9): true density, Young's modulus,");
    println!("  Poisson's ratio, restitution, friction, rolling friction coefficient");
}

/// The built-in default scenario.
const QUICKSTART: &str = include_str!("../../../scenarios/quickstart.ron");

fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

/// Progress bar resolution: the bar runs over the simulated time in this many ticks.
const BAR_TICKS: u64 = 10_000;

/// The mixing degree as `m 0.873`, or `m –` before both powders are in.
fn mixing_text(p: &Progress) -> String {
    match p.mixing_degree {
        Some(m) => format!("m {m:.3}"),
        None => "m –".into(),
    }
}

/// The bar's message: phase, simulated time, stirrer speed, particles, mixing degree.
fn bar_message(p: &Progress) -> String {
    format!(
        "{:<6} t {:.4} / {:.3} s  {:5.1} rpm  {} particles  {}",
        p.phase.name(),
        p.time,
        p.end,
        p.rpm,
        p.particles,
        mixing_text(p)
    )
}

/// A progress bar over simulated time, starting at `time` of `end` (both [s]).
fn progress_bar(time: f64, end: f64) -> ProgressBar {
    // `msg`, not `wide_msg`: on a narrow terminal the line wraps instead of cutting off the end of
    // the message (the mixing degree).
    let style = ProgressStyle::with_template("{spinner} [{bar:20}] {percent:>3}%  {msg}  ETA {eta}")
        .expect("valid progress template")
        .progress_chars("=> ");
    let bar = ProgressBar::new(BAR_TICKS).with_style(style).with_position(bar_position(time, end));
    bar.set_message(format!("starting at t {time:.4} / {end:.3} s"));
    // A resumed run starts part way: the ETA counts only the progress made from here.
    bar.reset_eta();
    bar.enable_steady_tick(std::time::Duration::from_millis(250));
    bar
}

fn bar_position(time: f64, end: f64) -> u64 {
    if end > 0.0 {
        ((time / end).clamp(0.0, 1.0) * BAR_TICKS as f64).round() as u64
    } else {
        BAR_TICKS
    }
}

/// Whether the terminal on stdin echoes a Ctrl-C as `^C` (`stty` settings `echo` and `echoctl`,
/// on by default).
fn ctrl_c_echo_wraps() -> bool {
    if !std::io::stdin().is_terminal() {
        return false;
    }
    let Ok(out) = std::process::Command::new("stty").arg("-a").stdin(std::process::Stdio::inherit()).output() else {
        return false;
    };
    let text = String::from_utf8_lossy(&out.stdout);
    let flags: Vec<&str> = text.split(|c: char| c.is_whitespace() || c == ';').collect();
    out.status.success() && flags.contains(&"echo") && flags.contains(&"echoctl")
}

fn drive(runner: Runner, dir: &Path) -> granmix::Result<()> {
    let ph = &runner.scenario.phases;
    let end = ph.fill + ph.settle + ph.mix + ph.discharge;
    let bar = std::io::stderr().is_terminal().then(|| progress_bar(runner.world.time, end));
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let weak_bar = bar.as_ref().map(ProgressBar::downgrade);
    let _ = ctrlc::set_handler(move || {
        flag.store(true, Ordering::Relaxed);
        if let Some(b) = weak_bar.as_ref().and_then(|w| w.upgrade()) {
            b.set_message("stopping: writing a checkpoint…");
        }
    });
    let mut show = |p: &Progress| match &bar {
        Some(b) => {
            if !stop.load(Ordering::Relaxed) {
                b.set_message(bar_message(p));
            }
            b.set_position(bar_position(p.time, p.end));
        }
        None => {
            let eta = if p.time > 0.0 { p.wall_seconds / p.time * (p.end - p.time).max(0.0) } else { 0.0 };
            eprintln!(
                "t {:8.4} / {:.3} s  {:6}  {:6.1} rpm  {:7} particles  {}  KE {:.3e} J  torque {:+.3e} N m  ETA {:.0} s",
                p.time,
                p.end,
                p.phase.name(),
                p.rpm,
                p.particles,
                mixing_text(p),
                p.kinetic_energy,
                p.torque,
                eta
            );
        }
    };
    let options = RunOptions { stop: Some(&stop), progress: Some(&mut show), revision: Some(git_revision()) };
    let result = runner.run_to_completion(options);
    // Everything printed from here on goes below a cleared bar.
    if let Some(b) = &bar {
        b.finish_and_clear();
        if stop.load(Ordering::Relaxed) && ctrl_c_echo_wraps() {
            // indicatif pads the bar to the terminal's full width, so the terminal's `^C` echo
            // wrapped onto a new line, where the bar was redrawn and cleared: the line above still
            // shows the bar as it stood when Ctrl-C came. Erase it too.
            eprint!("\x1b[1A\x1b[2K");
        }
    }
    let report = result?;
    if let Some((inserted, planned)) = report.fill_shortfall {
        eprintln!(
            "warning: only {inserted} of {planned} parcels were fed in before mixing began; lengthen `phases.fill` or `phases.settle`"
        );
    }
    if let Some(a) = &report.analysis {
        print_analysis(a, dir);
        eprintln!(
            "analysis took {:.2} s ({:.2} % of the run)",
            report.analysis_wall_time_s,
            100.0 * report.analysis_wall_time_s / report.wall_time_s.max(1e-9)
        );
    }
    match report.outcome {
        Outcome::Finished => eprintln!("done: {} (open particles.pvd in ParaView)", dir.display()),
        Outcome::Stopped => eprintln!("stopped; checkpoint written. Continue with: granmix resume {}", dir.display()),
    }
    Ok(())
}

/// Prints what a process engineer reads first: the final mixing degree, its normalised value,
/// Lacey, and the virtual UV/Vis RSD beside its random-mixture floors.
fn print_analysis(a: &RunAnalysis, dir: &Path) {
    let at_map = a.map_time.and_then(|t| a.frames.iter().find(|f| (f.time - t).abs() < 1e-12));
    if let Some(f) = at_map {
        if let Some(m) = f.mixing {
            eprintln!(
                "mixing degree at t = {:.3} s: {:.3} (paper eq. 3, {} cells of at least {} particles); {:.3} of a random \
                 mixture's {:.3}",
                f.time, m.mean, m.cells, m.min_population, m.normalised, m.random
            );
        }
        if let Some(l) = f.lacey {
            eprintln!(
                "Lacey index {:.3}, RSD of the cells {:.1} % (random mixture {:.1} %)",
                l.index,
                100.0 * l.rsd,
                100.0 * l.random_rsd
            );
        }
        if let Some(p) = f.porosity {
            eprintln!("bed porosity {:.3} (bulk density {:.0} kg/m³)", p.porosity, p.bulk_density);
        }
    }
    if let Some(study) = &a.cell_study {
        if let Some(k) = study.chosen {
            let c = study.points[k].cell * 1e3;
            eprintln!("cell-size study: converged at {:.1} × {:.1} × {:.1} mm (cell_size_study.csv)", c.x, c.y, c.z);
        } else {
            eprintln!("cell-size study: no plateau within the sizes tried (cell_size_study.csv)");
        }
    }
    match &a.sampling {
        Some(s) => {
            eprintln!(
                "virtual UV/Vis: {} samples of {:.2} g from {:.3} kg discharged: API {:.2} %, RSD {:.1} % (95 % band {:.1}–{:.1} %)",
                s.samples.len(),
                1e3 * s.samples.iter().map(|x| x.mass).sum::<f64>() / s.samples.len() as f64,
                s.discharged_mass,
                100.0 * s.mean,
                100.0 * s.rsd,
                100.0 * s.rsd_band.0,
                100.0 * s.rsd_band.1
            );
            eprintln!(
                "  random-mixture floor: {:.1} % for these parcels, {:.3} % for the real particles; excess RSD {:.1} %",
                100.0 * s.floor_rsd_simulated,
                100.0 * s.floor_rsd_real,
                100.0 * s.excess_rsd
            );
            if s.short_samples > 0 {
                eprintln!("  {} samples are smaller than planned: too little was discharged", s.short_samples);
            }
        }
        None => eprintln!("no virtual UV/Vis sampling: the run did not discharge enough (phases.discharge)"),
    }
    eprintln!("reports: {} (mixing.csv, mixing_map.vti, mixing_slice_*.svg/png, mixing_curve.svg)", dir.display());
}

fn analyze(dir: &Path) -> granmix::Result<()> {
    let t = std::time::Instant::now();
    let a = analyze_run(dir)?;
    if dir.join(MANIFEST).exists() {
        let path = dir.join("scenario.ron");
        let scenario = Scenario::load(&path)?;
        write_summary(dir, &scenario, &a)?;
    }
    print_analysis(&a, dir);
    eprintln!("analysis took {:.2} s for {} frames", t.elapsed().as_secs_f64(), a.frames.len());
    Ok(())
}

fn run(scenario: &Option<PathBuf>, out: &Option<PathBuf>, settled_from: &Option<PathBuf>) -> granmix::Result<()> {
    let (scenario, path) = match scenario {
        Some(p) => (Scenario::load(p)?, p.clone()),
        None => {
            let p = PathBuf::from("built-in quickstart.ron");
            (Scenario::parse(QUICKSTART, &p)?, p)
        }
    };
    let dir = out.clone().unwrap_or_else(|| PathBuf::from("runs").join(&scenario.name));
    let runner = match settled_from {
        Some(donor) => Runner::from_settled(scenario, &path, donor, &dir)?,
        None => Runner::start_scenario(scenario, &path, &dir)?,
    };
    drive(runner, &dir)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Command::Run { threads: Some(n), .. } | Command::Resume { threads: Some(n), .. } = &cli.command {
        if *n == 0 {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::FAILURE;
        }
        // The first and only configuration of the global pool, before any parallel work.
        let _ = rayon::ThreadPoolBuilder::new().num_threads(*n).build_global();
    }
    let result = match &cli.command {
        Command::Run { scenario, out, settled_from, .. } => run(scenario, out, settled_from),
        Command::Resume { dir, .. } => Runner::resume(dir).and_then(|r| drive(r, dir)),
        Command::Check { scenario } => check(scenario),
        Command::Analyze { dir } => analyze(dir),
        Command::Gap {
            data,
            model,
            candidates,
            replicates,
            base_replicates,
            levels,
            own_seed_spread,
            worlds,
            library_null_noise,
            cache,
            out,
            jobs,
            threads,
            dry_run,
        } => gap(
            data,
            model,
            candidates,
            (*replicates, *base_replicates, *levels, *own_seed_spread, *worlds, *library_null_noise),
            cache,
            out,
            (*jobs, *threads, *dry_run),
        ),
        Command::GapExport { runs, out, name, assay_rsd, seed } => gap_export(runs, out, name, *assay_rsd, *seed),
        Command::GapDump { dump, out, api_types, step, unit } => gap_dump(dump, out, api_types, *step, *unit),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The message, then each cause on its own line.
            eprintln!("error: {}", e.chain());
            ExitCode::FAILURE
        }
    }
}
