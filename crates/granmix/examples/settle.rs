//! Runs the reference settle case and prints the peer observables; used by `cargo xtask bench settle`.
//!
//! `cargo run --release -p granmix --example settle -- [n] [steps] [--json] [--window K] [--no-cohesion] [--liggghts-wall-rolling]`
//! (`n = 25`: 20,000 spheres; `n = 50`: 80,000). The thread count is rayon's (`RAYON_NUM_THREADS`).
//!
//! `--window K` times every `K` steps on their own (`window_wall_s` in the JSON; default 1,000, a
//! divisor of 1,000; the kinetic energy is still recorded every 1,000 steps and at the end). The
//! result is the same bit for bit whatever `K`. On a shared machine the fastest windows of the
//! settled bed compare two builds with less noise than the whole run does.

use granmix::contact::{cohesion::CohesionModel, WallRollingRule};
use granmix::sim::{settle, Pipeline};

/// Peak resident set size of this process [bytes] (Linux `VmHWM`), if known.
fn peak_rss() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse::<f64>().ok().map(|kb| kb * 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let nums: Vec<u64> = args.iter().take_while(|a| !a.starts_with("--")).filter_map(|s| s.parse().ok()).collect();
    let n = *nums.first().unwrap_or(&25) as usize;
    let steps = *nums.get(1).unwrap_or(&5000);
    let json = args.iter().any(|a| a == "--json");
    let (mut world, mut params) = settle::settle_case(n, true);
    if let Some(k) = args.iter().position(|a| a == "--skin") {
        params.skin = args[k + 1].parse().expect("--skin takes a length in metres");
    }
    if args.iter().any(|a| a == "--no-cohesion") {
        world.law.cohesion = CohesionModel::Off;
    }
    if args.iter().any(|a| a == "--liggghts-wall-rolling") {
        world.law.wall_rolling = WallRollingRule::Liggghts;
    }
    let window: u64 = match args.iter().position(|a| a == "--window") {
        Some(k) => args[k + 1].parse().expect("--window takes a step count"),
        None => 1000,
    };
    assert!(window > 0 && 1000u64.is_multiple_of(window), "--window must divide 1000");
    let mut pipe = Pipeline::new();
    let mut ke = Vec::new();
    let mut windows = Vec::new();
    let mut done = 0u64;
    let t = std::time::Instant::now();
    let mut last = t;
    pipe.run_chunked(&mut world, &params, steps, window, |w| {
        let now = std::time::Instant::now();
        windows.push((now - last).as_secs_f64());
        last = now;
        done = (done + window).min(steps);
        if done.is_multiple_of(1000) || done == steps {
            ke.push(w.kinetic_energy());
        }
    })
    .expect("settle case runs");
    let wall = t.elapsed().as_secs_f64();
    let n_particles = world.particles.len();
    let pss = n_particles as f64 * steps as f64 / wall;
    let tm = pipe.timers;
    let total = tm.total().as_secs_f64().max(1e-12);
    let mut memory = world.memory_use();
    memory.scratch += pipe.memory_bytes();
    if json {
        // Numbers at full precision: the benchmark and the parity checks read them back.
        let report = serde_json::json!({
            "particles": n_particles,
            "steps": steps,
            "threads": rayon::current_num_threads(),
            "wall_s": wall,
            "particle_steps_per_s": pss,
            "pair_frac": tm.pair_forces.as_secs_f64() / total,
            "wall_frac": tm.wall_forces.as_secs_f64() / total,
            "neighbor_frac": tm.neighbors.as_secs_f64() / total,
            "integrate_frac": tm.integrate.as_secs_f64() / total,
            "rebuilds": tm.rebuilds,
            "deferred_pair_stages": tm.deferred_pair_stages,
            "ke": ke,
            "window_steps": window,
            "window_wall_s": windows,
            "ke_rot": world.rotational_energy(),
            "zmax": world.max_height(),
            "zmean": world.mean_height(),
            "phi": settle::packing_fraction(&world, n),
            "contacts": world.coordination_number(),
            "neighbor_pairs": world.contacts.list.pair_count(),
            "wall_candidates": world.contacts.wall_candidates.len(),
            "engine_bytes": memory.total(),
            "engine_memory": memory,
            "peak_rss_bytes": peak_rss(),
        });
        println!("{report}");
    } else {
        for (k, e) in ke.iter().enumerate() {
            println!("step {:5}  KE {e:.4e} J", (k + 1) * 1000);
        }
        println!(
            "N {n_particles}  KErot {:.4e} J  zmax {:.3} mm  <z> {:.3} mm  phi {:.4}  contacts {:.3}",
            world.rotational_energy(),
            world.max_height() * 1e3,
            world.mean_height() * 1e3,
            settle::packing_fraction(&world, n),
            world.coordination_number()
        );
        println!(
            "{wall:.2} s, {:.2} M particle-steps/s on {} threads; pair {:.0} %, wall {:.0} %, neighbours {:.0} % ({} builds), integrate {:.0} %",
            pss / 1e6,
            rayon::current_num_threads(),
            100.0 * tm.pair_forces.as_secs_f64() / total,
            100.0 * tm.wall_forces.as_secs_f64() / total,
            100.0 * tm.neighbors.as_secs_f64() / total,
            tm.rebuilds,
            100.0 * tm.integrate.as_secs_f64() / total
        );
        println!(
            "engine memory {:.0} B per particle ({:?}); peak RSS {:.0} B per particle",
            memory.total() as f64 / n_particles as f64,
            memory,
            peak_rss().unwrap_or(0.0) / n_particles as f64
        );
    }
}
