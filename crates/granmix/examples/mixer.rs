//! The study's mixer case (`granmix::mixer_case`), used by `cargo xtask bench mixer`:
//!
//! * `mixer prepare DIR [settle_steps]`: builds the case, settles the bed with the paddle at rest
//!   (not timed) and writes the settled state (`DIR/settled.bin`), the same particles as a
//!   LIGGGHTS data file (`DIR/bed.data`: types 1 = lactose, 2 = API) and every part as STL in
//!   metres (`DIR/meshes/NAME.stl`); prints a JSON line describing the state;
//! * `mixer run DIR [steps] [--json]`: stirs the settled bed at 400 rpm for `steps` steps
//!   (default 5,000), timed, and prints throughput, stage shares and the state after the window;
//! * `mixer kicks DIR [steps] [jump]`: the same stirring, printing every particle whose speed
//!   grows by more than `jump` m/s (default 2) in one step, with its tool contacts and pair
//!   overlaps before and after (the diagnosis of kicked parcels);
//! * `mixer speeds DIR [steps]`: the same stirring, not timed, recording after every step the
//!   fastest particle (its speed, species and place): the fastest particle sets how often the
//!   neighbour list is rebuilt (every `skin/2 / (v_max Δt)` steps). Prints a JSON line, and writes
//!   `DIR/fastest.csv` (every step's fastest particle) and `DIR/fast.csv` (every 100 steps, each
//!   particle faster than 5 m/s).
//!
//! Threads: `RAYON_NUM_THREADS`.

use granmix::glam::DVec3;
use granmix::io::checkpoint::{read_checkpoint, write_checkpoint};
use granmix::io::positions::{write_data, Positions};
use granmix::io::stl::{write_binary, LengthUnit};
use granmix::mixer_case::MixerCase;
use granmix::scenario::API;
use granmix::sim::{Pipeline, World};
use granmix::tool::{MeshContact, MAX_CONTACTS_PER_TOOL};
use std::path::{Path, PathBuf};

fn fail(e: impl std::fmt::Display) -> ! {
    eprintln!("error: {e}");
    std::process::exit(1)
}

/// Peak resident set size of this process [bytes] (Linux `VmHWM`), if known.
fn peak_rss() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse::<f64>().ok().map(|kb| kb * 1024.0)
}

fn state(world: &World) -> serde_json::Value {
    let stirrer = world.tool_load("stirrer").map_or(0.0, |l| l.axial_torque);
    serde_json::json!({
        "particles": world.particles.len(),
        "api_particles": world.particles.material.iter().filter(|m| **m == API).count(),
        "time": world.time,
        "ke": world.kinetic_energy(),
        "ke_rot": world.rotational_energy(),
        "zmean": world.mean_height(),
        "zmax": world.max_height(),
        "contacts": world.coordination_number(),
        "stirrer_torque": stirrer,
    })
}

fn prepare(dir: &Path, settle_steps: Option<u64>) {
    let mut case = MixerCase::study();
    if let Some(s) = settle_steps {
        case.settle_steps = s;
    }
    let (mut world, params) = case.build().unwrap_or_else(|e| fail(e));
    let t = std::time::Instant::now();
    Pipeline::new().run(&mut world, &params, case.settle_steps).unwrap_or_else(|e| fail(e));
    let settle_s = t.elapsed().as_secs_f64();
    std::fs::create_dir_all(dir.join("meshes")).unwrap_or_else(|e| fail(e));
    write_checkpoint(&dir.join("settled.bin"), &world).unwrap_or_else(|e| fail(e));
    let p = &world.particles;
    let volume = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let bed = Positions {
        id: (1..=p.len() as u64).collect(),
        species: p.material.iter().map(|m| i32::from(m.0) + 1).collect(),
        position: p.position.clone(),
        radius: Some(p.radius.clone()),
        density: None,
    };
    let density: Vec<f64> = p.mass.iter().zip(&p.radius).map(|(m, r)| m / volume(*r)).collect();
    let (lo, hi) = world.domain.expect("the mixer case has a domain");
    let types = world.materials.len();
    write_data(&dir.join("bed.data"), &bed, &density, lo, hi, types).unwrap_or_else(|e| fail(e));
    let mut parts = Vec::new();
    for tool in world.tools.iter().filter(|t| t.is_active(world.time)) {
        let file = dir.join("meshes").join(format!("{}.stl", tool.name));
        write_binary(&file, &tool.mesh, LengthUnit::M).unwrap_or_else(|e| fail(e));
        parts.push(serde_json::json!({ "name": tool.name, "file": file, "turns": tool.name == "stirrer" }));
    }
    let mut report = state(&world);
    report["settle_steps"] = case.settle_steps.into();
    report["settle_wall_s"] = settle_s.into();
    report["dt"] = params.dt.into();
    report["skin"] = params.skin.into();
    report["rpm"] = case.rpm.into();
    report["parts"] = parts.into();
    println!("{report}");
}

fn run(dir: &Path, steps: u64, json: bool) {
    let mut world = read_checkpoint(&dir.join("settled.bin")).unwrap_or_else(|e| fail(e));
    let params = MixerCase::study().step_params().unwrap_or_else(|e| fail(e));
    let mut pipe = Pipeline::new();
    let t = std::time::Instant::now();
    let mut ke = Vec::new();
    pipe.run_chunked(&mut world, &params, steps, 1000, |w| ke.push(w.kinetic_energy())).unwrap_or_else(|e| fail(e));
    let wall = t.elapsed().as_secs_f64();
    let n = world.particles.len();
    let pss = n as f64 * steps as f64 / wall;
    let tm = pipe.timers;
    let total = tm.total().as_secs_f64().max(1e-12);
    let share = |d: std::time::Duration| d.as_secs_f64() / total;
    let mut memory = world.memory_use();
    memory.scratch += pipe.memory_bytes();
    let mut report = state(&world);
    report["steps"] = steps.into();
    report["threads"] = rayon::current_num_threads().into();
    report["wall_s"] = wall.into();
    report["particle_steps_per_s"] = pss.into();
    report["pair_frac"] = share(tm.pair_forces).into();
    report["mesh_frac"] = share(tm.mesh_forces).into();
    report["wall_frac"] = share(tm.wall_forces).into();
    report["neighbor_frac"] = share(tm.neighbors).into();
    report["integrate_frac"] = share(tm.integrate).into();
    report["rebuilds"] = tm.rebuilds.into();
    report["deferred_pair_stages"] = tm.deferred_pair_stages.into();
    report["mesh_list_builds"] = tm.mesh_list_builds.into();
    report["mesh_list_frac"] = share(tm.mesh_lists).into();
    let rt = world.contacts.rebuild_times;
    report["rebuild_parts_frac"] = serde_json::json!({
        "collect": share(rt.collect),
        "sort": share(rt.sort),
        "list": share(rt.list),
        "walls": share(rt.walls),
        "carry": share(rt.carry),
    });
    report["ke_series"] = ke.into();
    report["engine_bytes"] = memory.total().into();
    report["engine_memory"] = serde_json::to_value(memory).expect("a struct of numbers serialises");
    report["peak_rss_bytes"] = peak_rss().into();
    if json {
        println!("{report}");
    } else {
        println!("{}", serde_json::to_string_pretty(&report).expect("a JSON value prints"));
    }
}

fn speeds(dir: &Path, steps: u64) {
    let mut world = read_checkpoint(&dir.join("settled.bin")).unwrap_or_else(|e| fail(e));
    let params = MixerCase::study().step_params().unwrap_or_else(|e| fail(e));
    let case = MixerCase::study();
    let omega = case.rpm * std::f64::consts::TAU / 60.0;
    let reach = world
        .tool("stirrer")
        .map_or(0.0, |t| t.mesh.vertices.iter().map(|v| v.truncate().length()).fold(0.0, f64::max));
    let tip = omega * reach;
    let mut pipe = Pipeline::new();
    // Per step: (largest speed [m/s], whether that particle is API, its radius from the axis [m]
    // and height [m]). Particles are reordered at rebuilds, so their species is taken at once.
    let mut fastest: Vec<(f64, bool, f64, f64)> = Vec::new();
    // Every 100 steps, each particle faster than 5 m/s: (step, speed, API, radius, height).
    let mut fast: Vec<(usize, f64, bool, f64, f64)> = Vec::new();
    pipe.run_chunked(&mut world, &params, steps, 1, |w| {
        let p = &w.particles;
        if (fastest.len() + 1).is_multiple_of(100) {
            for (i, v) in p.velocity.iter().enumerate().filter(|(_, v)| v.length() > 5.0) {
                let x = p.position[i];
                fast.push((fastest.len() + 1, v.length(), p.material[i] == API, x.truncate().length(), x.z));
            }
        }
        let (i, v) =
            p.velocity.iter().map(|v| v.length()).enumerate().fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        fastest.push((v, p.material[i] == API, p.position[i].truncate().length(), p.position[i].z));
    })
    .unwrap_or_else(|e| fail(e));
    // Every step's fastest particle, for a closer look: DIR/fastest.csv.
    let mut csv = String::from("step,speed_m_s,api,radius_m,height_m\n");
    for (k, f) in fastest.iter().enumerate() {
        csv.push_str(&format!("{},{},{},{},{}\n", k + 1, f.0, u8::from(f.1), f.2, f.3));
    }
    std::fs::write(dir.join("fastest.csv"), csv).unwrap_or_else(|e| fail(e));
    let mut csv = String::from("step,speed_m_s,api,radius_m,height_m\n");
    for f in &fast {
        csv.push_str(&format!("{},{},{},{},{}\n", f.0, f.1, u8::from(f.2), f.3, f.4));
    }
    std::fs::write(dir.join("fast.csv"), csv).unwrap_or_else(|e| fail(e));
    let mut sorted: Vec<f64> = fastest.iter().map(|f| f.0).collect();
    sorted.sort_by(f64::total_cmp);
    let q = |f: f64| sorted[((sorted.len() - 1) as f64 * f).round() as usize];
    let over_tip = fastest.iter().filter(|f| f.0 > tip).count();
    let api_fastest = fastest.iter().filter(|f| f.1).count();
    let top = fastest.iter().copied().fold((0.0, false, 0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a });
    let report = serde_json::json!({
        "steps": steps,
        "dt": params.dt,
        "skin": params.skin,
        "tip_speed": tip,
        "stirrer_reach": reach,
        "rebuilds": pipe.timers.rebuilds,
        "steps_per_rebuild": steps as f64 / pipe.timers.rebuilds.max(1) as f64,
        // A rebuild every skin/2 / (v Δt) steps if the fastest particle kept speed v.
        "implied_speed": 0.5 * params.skin / (params.dt * steps as f64 / pipe.timers.rebuilds.max(1) as f64),
        "fastest_speed_quantiles": {"p10": q(0.1), "p50": q(0.5), "p90": q(0.9), "max": q(1.0)},
        "mean_fastest_speed": sorted.iter().sum::<f64>() / sorted.len() as f64,
        "steps_fastest_over_tip_speed": over_tip,
        "steps_fastest_is_api": api_fastest,
        "top": {"speed": top.0, "api": top.1, "radius": top.2, "height": top.3},
    });
    println!("{report}");
}

/// Mesh contacts of a sphere at `x` [m] of radius `r` [m] with every tool at time `t` [s], one
/// line each: tool, patch, feature, signed distance over radius, normal.
fn contact_lines(world: &World, x: DVec3, r: f64, t: f64) -> Vec<String> {
    let mut lines = Vec::new();
    let mut out = [MeshContact::NONE; MAX_CONTACTS_PER_TOOL];
    for tool in &world.tools {
        let pose = tool.motion.pose(t);
        let n = tool.contacts(x, r, &pose, &mut out);
        for c in &out[..n] {
            lines.push(format!(
                "{} patch {} tri {} {:?} d/r {:.3} n ({:.2} {:.2} {:.2}) wall v {:.2}",
                tool.name,
                c.patch,
                c.triangle,
                c.feature,
                c.distance / r,
                c.normal.x,
                c.normal.y,
                c.normal.z,
                c.velocity.length()
            ));
        }
    }
    lines
}

/// Largest particle-particle overlap over the sum of radii of particle `i`, and its count.
fn pair_overlaps(p: &granmix::sim::ParticleSet, i: usize) -> (f64, usize) {
    let (mut worst, mut n) = (0.0f64, 0usize);
    for j in 0..p.len() {
        if j == i {
            continue;
        }
        let rs = p.radius[i] + p.radius[j];
        let d = (p.position[i] - p.position[j]).length();
        if d < rs {
            n += 1;
            worst = worst.max((rs - d) / rs);
        }
    }
    (worst, n)
}

/// `mixer kicks DIR [steps] [jump]`: every step, each particle whose speed grows by more than
/// `jump` m/s (default 2) in one step, with its tool contacts and pair overlaps before and after.
fn kicks(dir: &Path, steps: u64, jump: f64) {
    let mut world = read_checkpoint(&dir.join("settled.bin")).unwrap_or_else(|e| fail(e));
    let params = MixerCase::study().step_params().unwrap_or_else(|e| fail(e));
    let mut pipe = Pipeline::new();
    let cap = world.particles.id_capacity();
    let mut before = world.clone();
    let mut step = 0u64;
    let mut events = 0usize;
    let mut index_before = vec![usize::MAX; cap];
    for _ in 0..steps {
        for (i, id) in before.particles.id.iter().enumerate() {
            index_before[id.0 as usize] = i;
        }
        pipe.run(&mut world, &params, 1).unwrap_or_else(|e| fail(e));
        step += 1;
        let p = &world.particles;
        for i in 0..p.len() {
            let j = index_before[p.id[i].0 as usize];
            let q = &before.particles;
            let (v0, v1) = (q.velocity[j].length(), p.velocity[i].length());
            if v1 - v0 <= jump {
                continue;
            }
            events += 1;
            if events > 40 {
                continue;
            }
            let x = p.position[i];
            let phi = x.y.atan2(x.x).to_degrees();
            println!(
                "step {step} id {} api {} r_xy {:.4} z {:.4} phi {phi:.1} radius {:.5}: speed {v0:.2} -> {v1:.2} m/s, spin {:.0} -> {:.0} rad/s",
                p.id[i].0,
                p.material[i] == API,
                x.truncate().length(),
                x.z,
                p.radius[i],
                q.omega[j].length(),
                p.omega[i].length()
            );
            let (w0, n0) = pair_overlaps(q, j);
            let (w1, n1) = pair_overlaps(p, i);
            println!("  pairs before: {n0}, largest overlap {w0:.4}; after: {n1}, {w1:.4}");
            for l in contact_lines(&before, q.position[j], q.radius[j], before.time) {
                println!("  before: {l}");
            }
            for l in contact_lines(&world, x, p.radius[i], world.time) {
                println!("  after:  {l}");
            }
        }
        before.clone_from(&world);
    }
    println!("{events} kicks above {jump} m/s in {steps} steps");
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: mixer prepare DIR [settle_steps] | mixer run DIR [steps] [--json] | mixer speeds DIR [steps] | mixer kicks DIR [steps] [jump]";
    let (Some(command), Some(dir)) = (args.first(), args.get(1)) else { fail(usage) };
    let dir = PathBuf::from(dir);
    let number = args.get(2).filter(|a| !a.starts_with("--")).map(|s| s.parse::<u64>().unwrap_or_else(|e| fail(e)));
    match command.as_str() {
        "prepare" => prepare(&dir, number),
        "run" => run(&dir, number.unwrap_or(5000), args.iter().any(|a| a == "--json")),
        "speeds" => speeds(&dir, number.unwrap_or(3000)),
        "kicks" => kicks(
            &dir,
            number.unwrap_or(3000),
            args.get(3).map_or(2.0, |s| s.parse::<f64>().unwrap_or_else(|e| fail(e))),
        ),
        _ => fail(usage),
    }
}
