//! Runs the reference settle case and prints the peer observables.
//! `cargo run --release -p granmix-sim --example settle -- 25 5000`

use granmix_sim::{settle, Pipeline};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(25);
    let steps: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5000);
    let cohesion = std::env::var("SETTLE_NO_COHESION").is_err();
    let (mut world, params) = settle::settle_case(n, cohesion);
    if std::env::var("SETTLE_LIGGGHTS_WALL_ROLLING").is_ok() {
        world.law.wall_rolling = granmix_contact::WallRollingRule::Liggghts;
    }
    let mut pipe = Pipeline::new();
    let t = std::time::Instant::now();
    for s in 0..steps / 1000 {
        pipe.run(&mut world, &params, 1000).expect("step");
        {
            let _ = s;
            println!("step {:5}  KE {:.4e} J  KErot {:.4e} J", world.step, world.kinetic_energy(), world.rotational_energy());
        }
    }
    let el = t.elapsed().as_secs_f64();
    println!(
        "N {}  zmax {:.3} mm  <z> {:.3} mm  phi {:.4}  contacts {:.3}",
        world.particles.len(),
        world.max_height() * 1e3,
        world.mean_height() * 1e3,
        settle::packing_fraction(&world, n),
        world.coordination_number()
    );
    let tm = pipe.timers;
    println!(
        "{:.2} s, {:.2} M particle-steps/s; pair {:.2} s, wall {:.2} s, neigh {:.2} s ({} builds), integrate {:.2} s",
        el,
        world.particles.len() as f64 * steps as f64 / el / 1e6,
        tm.pair_forces.as_secs_f64(),
        tm.wall_forces.as_secs_f64(),
        tm.neighbors.as_secs_f64(),
        tm.rebuilds,
        tm.integrate.as_secs_f64()
    );
}
