//! Using granmix as a library: a scenario built in code (no file), run through the run driver,
//! then the stirrer torque and power read from the world.
//! `cargo run --release -p granmix --example library_run`

use granmix::run::Runner;
use granmix::scenario::{FillSpec, PhasesSpec, Scenario, ScheduleSpec};
use std::path::Path;
use std::sync::atomic::AtomicBool;

fn main() {
    let scenario = Scenario {
        name: "library-example".into(),
        fill: FillSpec { total_mass: 0.1, api_fraction: 0.1, coarse_graining: 60.0, ..FillSpec::default() },
        schedule: ScheduleSpec::ThreePhase { time_scale: 0.002 },
        phases: PhasesSpec { fill: 0.06, settle: 0.04, mix: 0.12, discharge: 0.0 },
        ..Scenario::default()
    };
    let dir = std::env::temp_dir().join("granmix-library-example");
    let _ = std::fs::remove_dir_all(&dir);
    let mut runner = Runner::start_scenario(scenario, Path::new("in-code.ron"), &dir).expect("a valid scenario");
    runner
        .run(&AtomicBool::new(false), |p| {
            println!(
                "t = {:.3} s  {:>6}  {:5.0} rpm  {} parcels  torque {:+.3e} N m",
                p.time,
                p.phase.name(),
                p.rpm,
                p.particles,
                p.torque
            );
        })
        .expect("the run finishes");
    let stirrer = runner.world.tool_loads.len() - 1;
    let load = runner.world.tool_loads[stirrer];
    println!(
        "final stirrer torque {:+.4e} N m, power {:.4e} W; outputs in {}",
        load.axial_torque,
        load.power,
        dir.display()
    );
}
