//! The `granmix` command line.
//!
//! * `granmix run [SCENARIO] [--out DIR]`: run a scenario (default: the built-in quickstart);
//! * `granmix resume DIR`: continue a run from its last checkpoint;
//! * `granmix check SCENARIO`: validate a scenario file and print what it resolves to: particles
//!   per species, Rayleigh time, time step, steps, particle-steps and the estimated run time.
//!
//! Ctrl-C writes a checkpoint and exits; `granmix resume` continues bit for bit.

use clap::{Parser, Subcommand};
use granmix::run::{Outcome, Runner};
use granmix::scenario::Scenario;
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
    },
    /// Continue a run from its last checkpoint.
    Resume {
        /// The run directory.
        dir: PathBuf,
    },
    /// Validate a scenario and print the derived quantities.
    Check {
        /// The scenario file (RON).
        scenario: PathBuf,
    },
}

fn check(path: &Path) -> Result<(), String> {
    let scenario = Scenario::load(path).map_err(|e| e.to_string())?;
    let plan = scenario.plan(path).map_err(|e| e.to_string())?;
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
    Ok(())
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

fn drive(mut runner: Runner, dir: &Path) -> Result<(), String> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    let started = std::time::Instant::now();
    let step0 = runner.world.step;
    let outcome = runner
        .run(&stop, |p| {
            let eta = if p.time > 0.0 { p.wall_seconds / p.time * (p.end - p.time) } else { 0.0 };
            eprintln!(
                "t {:8.4} / {:.3} s  {:6}  {:6.1} rpm  {:7} particles  KE {:.3e} J  torque {:+.3e} N m  ETA {:.0} s",
                p.time,
                p.end,
                p.phase.name(),
                p.rpm,
                p.particles,
                p.kinetic_energy,
                p.torque,
                eta
            );
        })
        .map_err(|e| e.to_string())?;
    let wall = started.elapsed().as_secs_f64();
    let steps = runner.world.step - step0;
    let (inserted, planned) = runner.fill_status();
    if inserted < planned {
        eprintln!(
            "warning: only {inserted} of {planned} parcels were fed in before mixing began; lengthen `phases.fill` or `phases.settle`"
        );
    }
    let manifest = serde_json::json!({
        "scenario": runner.scenario.name,
        "granmix_version": env!("CARGO_PKG_VERSION"),
        "git_revision": git_revision(),
        "seed": runner.scenario.seed,
        "particles": runner.world.particles.len(),
        "parcels_planned": planned,
        "simulated_time_s": runner.world.time,
        "steps": runner.world.step,
        "wall_time_s": wall,
        "particle_steps_per_s": runner.world.particles.len() as f64 * steps as f64 / wall.max(1e-9),
        "outcome": format!("{outcome:?}"),
    });
    std::fs::write(dir.join("manifest.json"), serde_json::to_string_pretty(&manifest).expect("json"))
        .map_err(|e| e.to_string())?;
    match outcome {
        Outcome::Finished => eprintln!("done: {} (open particles.pvd in ParaView)", dir.display()),
        Outcome::Stopped => eprintln!("stopped; checkpoint written. Continue with: granmix resume {}", dir.display()),
    }
    Ok(())
}

fn run(scenario: &Option<PathBuf>, out: &Option<PathBuf>) -> Result<(), String> {
    let (scenario, path) = match scenario {
        Some(p) => (Scenario::load(p).map_err(|e| e.to_string())?, p.clone()),
        None => {
            let p = PathBuf::from("built-in quickstart.ron");
            (Scenario::parse(QUICKSTART, &p).map_err(|e| e.to_string())?, p)
        }
    };
    let dir = out.clone().unwrap_or_else(|| PathBuf::from("runs").join(&scenario.name));
    let runner = Runner::start_scenario(scenario, &path, &dir).map_err(|e| e.to_string())?;
    drive(runner, &dir)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run { scenario, out } => run(scenario, out),
        Command::Resume { dir } => Runner::resume(dir).map_err(|e| e.to_string()).and_then(|r| drive(r, dir)),
        Command::Check { scenario } => check(scenario),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
