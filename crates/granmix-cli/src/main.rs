//! The `granmix` command line.
//!
//! `granmix check SCENARIO`: validate a scenario file and print what it resolves to: particles per
//! species, Rayleigh time, time step, steps, particle-steps and the estimated run time.

use clap::{Parser, Subcommand};
use granmix::scenario::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "granmix", version, about = "DEM simulation of powder mixing in stirred mixers")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a scenario and print the derived quantities.
    Check {
        /// The scenario file (RON).
        scenario: PathBuf,
    },
}

fn check(path: &PathBuf) -> Result<(), String> {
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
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
