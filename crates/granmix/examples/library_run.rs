//! Using granmix as a library: a scenario built in code (no file), run through the run driver,
//! the mixing degree and the stirrer torque read as it runs, then the run analysed.
//! `cargo run --release -p granmix --example library_run`

use granmix::analysis::analyze_run;
use granmix::run::Runner;
use granmix::scenario::{FillSpec, PhasesSpec, Scenario, ScheduleSpec};
use std::path::Path;
use std::sync::atomic::AtomicBool;

fn main() {
    let scenario = Scenario {
        name: "library-example".into(),
        fill: FillSpec { total_mass: 0.1, api_fraction: 0.1, coarse_graining: 60.0, ..FillSpec::default() },
        schedule: ScheduleSpec::ThreePhase { time_scale: 0.002 },
        phases: PhasesSpec { fill: 0.06, settle: 0.04, mix: 0.12, discharge: 0.0, discharge_rpm: None },
        ..Scenario::default()
    };
    let dir = std::env::temp_dir().join("granmix-library-example");
    let _ = std::fs::remove_dir_all(&dir);
    let mut runner = Runner::start_scenario(scenario, Path::new("in-code.ron"), &dir).expect("a valid scenario");
    runner
        .run(&AtomicBool::new(false), |p| {
            println!(
                "t = {:.3} s  {:>6}  {:5.0} rpm  {} parcels  torque {:+.3e} N m  mixing degree {}",
                p.time,
                p.phase.name(),
                p.rpm,
                p.particles,
                p.torque,
                p.mixing_degree.map_or("–".into(), |m| format!("{m:.3}"))
            );
        })
        .expect("the run finishes");
    let load = runner.world.tool_load("stirrer").expect("the run has a stirrer");
    println!("final stirrer torque {:+.4e} N m, power {:.4e} W", load.axial_torque, load.power);
    if let Some(m) = runner.last_indices().and_then(|f| f.mixing) {
        println!("final mixing degree {:.3} (normalised {:.3}, {} cells)", m.mean, m.normalised, m.cells);
    }
    let report = analyze_run(&dir).expect("the run directory is complete");
    println!("reports in {}: {}", dir.display(), report.files.join(", "));
}
