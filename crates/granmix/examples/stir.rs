//! Runs the reference stirred case (used by `cargo xtask bench stir`):
//! `cargo run --release -p granmix --example stir -- MESH_DIR [settle_steps] [stir_steps] [--json]`.
//! `MESH_DIR` holds `container.stl`, `paddle.stl`, `lid.stl`. Threads: `RAYON_NUM_THREADS`.

use granmix::sim::Pipeline;
use granmix::stir;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(args.first().expect("usage: stir MESH_DIR [settle_steps] [stir_steps] [--json]"));
    let nums: Vec<u64> =
        args.iter().skip(1).take_while(|a| !a.starts_with("--")).filter_map(|s| s.parse().ok()).collect();
    let settle_steps = *nums.first().unwrap_or(&10_000);
    let steps = *nums.get(1).unwrap_or(&5000);
    let json = args.iter().any(|a| a == "--json");
    if let Some(k) = args.iter().position(|a| a == "--lattice-out") {
        let text: String = stir::lattice().iter().map(|p| format!("{:.9} {:.9} {:.9}\n", p.x, p.y, p.z)).collect();
        std::fs::write(&args[k + 1], text).expect("the lattice file can be written");
        return;
    }
    let (mut world, params) = stir::stir_case(&dir, settle_steps, 400.0).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    let mut pipe = Pipeline::new();
    pipe.run(&mut world, &params, settle_steps).expect("settling runs");
    let settled_zmax = world.max_height();
    pipe.timers = Default::default();
    let t = std::time::Instant::now();
    let mut ke = Vec::new();
    let mut torque = Vec::new();
    let mut done = 0;
    while done < steps {
        let chunk = (steps - done).min(1000);
        pipe.run(&mut world, &params, chunk).expect("stirring runs");
        done += chunk;
        ke.push(world.kinetic_energy());
        torque.push(world.tool_load("paddle").expect("the case has a paddle").axial_torque);
    }
    let wall = t.elapsed().as_secs_f64();
    let n = world.particles.len();
    let pss = n as f64 * steps as f64 / wall;
    let tm = pipe.timers;
    let total = tm.total().as_secs_f64().max(1e-12);
    if json {
        let report = serde_json::json!({
            "particles": n,
            "steps": steps,
            "threads": rayon::current_num_threads(),
            "wall_s": wall,
            "particle_steps_per_s": pss,
            "pair_frac": tm.pair_forces.as_secs_f64() / total,
            "mesh_frac": tm.mesh_forces.as_secs_f64() / total,
            "neighbor_frac": tm.neighbors.as_secs_f64() / total,
            "integrate_frac": tm.integrate.as_secs_f64() / total,
            "rebuilds": tm.rebuilds,
            "deferred_pair_stages": tm.deferred_pair_stages,
            "mesh_list_builds": tm.mesh_list_builds,
            "mesh_list_frac": tm.mesh_lists.as_secs_f64() / total,
            "settled_zmax": settled_zmax,
            "ke": ke,
            "paddle_torque": torque,
            "ke_rot": world.rotational_energy(),
            "zmax": world.max_height(),
            "zmean": world.mean_height(),
            "contacts": world.coordination_number(),
        });
        println!("{report}");
    } else {
        println!("settled: highest centre {:.2} mm", settled_zmax * 1e3);
        for (k, e) in ke.iter().enumerate() {
            println!("stir step +{:5}  KE {e:.4e} J  paddle torque {:+.4e} N m", (k + 1) * 1000, torque[k]);
        }
        println!(
            "N {n}  KErot {:.4e} J  zmax {:.2} mm  <z> {:.2} mm  contacts {:.3}",
            world.rotational_energy(),
            world.max_height() * 1e3,
            world.mean_height() * 1e3,
            world.coordination_number()
        );
        println!(
            "{wall:.2} s, {:.2} M particle-steps/s on {} threads; pair {:.0} %, mesh {:.0} %, neighbours {:.0} % ({} builds), integrate {:.0} %",
            pss / 1e6,
            rayon::current_num_threads(),
            100.0 * tm.pair_forces.as_secs_f64() / total,
            100.0 * tm.mesh_forces.as_secs_f64() / total,
            100.0 * tm.neighbors.as_secs_f64() / total,
            tm.rebuilds,
            100.0 * tm.integrate.as_secs_f64() / total
        );
    }
}
