//! `cargo xtask bench`: runs granmix (and optionally LIGGGHTS) on the reference cases and prints
//! particle-steps per second and the granmix / LIGGGHTS ratio.

use crate::{liggghts, project_root};
use serde::Serialize;
use std::path::PathBuf;
use std::process::Command;

/// Benchmark case.
#[derive(Clone, Copy, Debug, clap::ValueEnum, Serialize)]
pub enum Case {
    /// Reference case A: spheres settling in a box of plane walls.
    Settle,
    /// Reference case B: spheres in an STL cylinder stirred by an STL paddle at 400 rpm.
    Stir,
    /// A study point's case: the generated chamber and paddle, the paper's 2 kg of lactose and
    /// 10 % API coarse grained by s = 60 (about 20,900 parcels), stirred at 400 rpm from a
    /// settled bed (`granmix::mixer_case`).
    Mixer,
}

/// Peer code.
#[derive(Clone, Copy, Debug, clap::ValueEnum, Serialize)]
pub enum Peer {
    /// LIGGGHTS 3.8 (Debian package `liggghts`).
    Liggghts,
}

/// What to run.
pub struct BenchParams {
    pub case: Case,
    pub vs: Option<Peer>,
    pub sizes: Vec<usize>,
    pub threads: Vec<usize>,
    pub steps: u64,
    pub repeats: usize,
    pub out: PathBuf,
    pub meshes: Option<PathBuf>,
    /// Settle only: 80,000 and 1,002,528 (= 32 · 177²) spheres instead of `sizes`, with the
    /// engine's bytes per particle.
    pub large: bool,
}

#[derive(Serialize)]
struct Row {
    case: &'static str,
    particles: usize,
    threads: usize,
    steps: u64,
    granmix_particle_steps_per_s: f64,
    granmix_runs: Vec<serde_json::Value>,
    liggghts_particle_steps_per_s: Option<f64>,
    liggghts_runs: Vec<liggghts::Timing>,
    ratio: Option<f64>,
}

fn lattice_side(particles: usize) -> granmix::Result<usize> {
    let n = ((particles / 32) as f64).sqrt().round() as usize;
    if n * n * 32 != particles {
        return Err(format!("--sizes: {particles} is not 32 n² (use 20000 = 32·25² or 80000 = 32·50²)").into());
    }
    Ok(n)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

pub fn run(p: &BenchParams) -> granmix::Result<()> {
    let root = project_root();
    eprintln!("building the benchmark cases (release)…");
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet", "-p", "granmix", "--examples"])
        .current_dir(&root)
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("building the benchmark examples failed".into());
    }
    let (case_name, rows, notes) = match p.case {
        Case::Settle if p.large => ("settle-large", settle(p, &root)?, String::new()),
        Case::Settle => ("settle", settle(p, &root)?, String::new()),
        Case::Stir => ("stir", stir(p, &root)?, String::new()),
        Case::Mixer => {
            let (rows, notes) = mixer(p, &root)?;
            ("mixer", rows, notes)
        }
    };
    let mut md = String::from(
        "| case | N | threads / ranks | granmix [M particle-steps/s] | LIGGGHTS [M particle-steps/s] | granmix / LIGGGHTS |\n|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        md.push_str(&format!(
            "| {} | {} | {} | {:.2} | {} | {} |\n",
            r.case,
            r.particles,
            r.threads,
            r.granmix_particle_steps_per_s / 1e6,
            r.liggghts_particle_steps_per_s.map_or("–".into(), |l| format!("{:.2}", l / 1e6)),
            r.ratio.map_or("–".into(), |x| format!("{x:.2}×"))
        ));
    }
    md.push_str(&memory_table(&rows));
    md.push_str(&notes);
    println!("{md}");
    std::fs::create_dir_all(&p.out).map_err(|e| format!("cannot create {}: {e}", p.out.display()))?;
    let json = serde_json::to_string_pretty(&rows).expect("rows serialise");
    let write =
        |path: std::path::PathBuf, text: &str| granmix_io::atomic::write(&path, text).map_err(|e| e.to_string());
    write(p.out.join(format!("{case_name}.json")), &json)?;
    write(p.out.join(format!("{case_name}.md")), &md)?;
    eprintln!("reports written to {}", p.out.display());
    Ok(())
}

/// Bytes per particle of the engine's buffers (capacities: particles, neighbour list, contact
/// histories, rebuild scratch) and of the process's peak resident set, per row.
fn memory_table(rows: &[Row]) -> String {
    let mut md = String::from(
        "\n| case | N | threads | engine [B/particle] | of which particles / list / pair histories / wall histories / scratch | peak RSS [B/particle] |\n|---|---|---|---|---|---|\n",
    );
    let mut any = false;
    for r in rows {
        let Some(v) = r.granmix_runs.last() else { continue };
        let (Some(bytes), Some(n)) = (v["engine_bytes"].as_f64(), v["particles"].as_f64()) else { continue };
        any = true;
        let m = &v["engine_memory"];
        let part = |k: &str| m[k].as_f64().map_or("–".into(), |b| format!("{:.0}", b / n));
        md.push_str(&format!(
            "| {} | {} | {} | {:.0} | {} / {} / {} / {} / {} | {} |\n",
            r.case,
            r.particles,
            r.threads,
            bytes / n,
            part("particles"),
            part("neighbor_list"),
            part("pair_histories"),
            part("wall_histories"),
            part("scratch"),
            v["peak_rss_bytes"].as_f64().map_or("–".into(), |b| format!("{:.0}", b / n)),
        ));
    }
    if any {
        md
    } else {
        String::new()
    }
}

fn run_json(exe: &std::path::Path, args: &[String], threads: usize) -> granmix::Result<serde_json::Value> {
    let out = Command::new(exe)
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .output()
        .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
    if !out.status.success() {
        return Err(format!("{} failed: {}", exe.display(), String::from_utf8_lossy(&out.stderr)).into());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or("");
    serde_json::from_str(line.trim()).map_err(|e| format!("bad benchmark output {line}: {e}").into())
}

fn finish(
    case: &'static str,
    size: usize,
    threads: usize,
    steps: u64,
    runs: Vec<serde_json::Value>,
    mut pss: Vec<f64>,
    lruns: Vec<liggghts::Timing>,
) -> Row {
    let g = median(&mut pss);
    let mut lpss: Vec<f64> = lruns.iter().map(|t| t.particle_steps_per_s).collect();
    let l = if lpss.is_empty() { None } else { Some(median(&mut lpss)) };
    Row {
        case,
        particles: size,
        threads,
        steps,
        granmix_particle_steps_per_s: g,
        granmix_runs: runs,
        liggghts_particle_steps_per_s: l,
        liggghts_runs: lruns,
        ratio: l.map(|l| g / l),
    }
}

fn settle(p: &BenchParams, root: &std::path::Path) -> granmix::Result<Vec<Row>> {
    let exe = root.join("target/release/examples/settle");
    let peer = match p.vs {
        Some(Peer::Liggghts) => Some(liggghts::Liggghts::prepare(&root.join("target/liggghts-bench"))?),
        None => None,
    };
    let mut rows = Vec::new();
    let sizes = if p.large { vec![80_000, 1_002_528] } else { p.sizes.clone() };
    for &size in &sizes {
        let n = lattice_side(size)?;
        for &threads in &p.threads {
            let (mut runs, mut pss, mut lruns) = (Vec::new(), Vec::new(), Vec::new());
            for rep in 0..p.repeats.max(1) {
                let v = run_json(&exe, &[n.to_string(), p.steps.to_string(), "--json".into()], threads)?;
                let r = v["particle_steps_per_s"].as_f64().unwrap_or(0.0);
                eprintln!(
                    "granmix   settle N {size:>6}  {threads} thread(s)  rep {}: {:.2} M particle-steps/s",
                    rep + 1,
                    r / 1e6
                );
                pss.push(r);
                runs.push(v);
                if let Some(l) = &peer {
                    let t = l.run_settle(size, n, threads, p.steps)?;
                    eprintln!(
                        "LIGGGHTS  settle N {size:>6}  {threads} rank(s)   rep {}: {:.2} M particle-steps/s",
                        rep + 1,
                        t.particle_steps_per_s / 1e6
                    );
                    lruns.push(t);
                }
            }
            rows.push(finish("settle", size, threads, p.steps, runs, pss, lruns));
        }
    }
    Ok(rows)
}

/// Settling steps before the timed stirring (paddle at rest), as in the reference case.
const STIR_SETTLE_STEPS: u64 = 10_000;

fn stir(p: &BenchParams, root: &std::path::Path) -> granmix::Result<Vec<Row>> {
    let exe = root.join("target/release/examples/stir");
    let meshes = p.meshes.clone().unwrap_or_else(|| root.join("../shared/reference/liggghts/meshes"));
    let meshes = meshes.canonicalize().map_err(|_| {
        format!(
            "{}: the reference meshes (container.stl, paddle.stl, lid.stl) are not there; pass --meshes DIR",
            meshes.display()
        )
    })?;
    let peer = match p.vs {
        Some(Peer::Liggghts) => {
            let l = liggghts::Liggghts::prepare(&root.join("target/liggghts-bench"))?;
            let lattice = root.join("target/liggghts-bench/stir_lattice.txt");
            let status = Command::new(&exe)
                .args([meshes.display().to_string(), "--lattice-out".into(), lattice.display().to_string()])
                .status()
                .map_err(|e| e.to_string())?;
            if !status.success() {
                return Err("writing the stirred-case lattice failed".into());
            }
            let text = std::fs::read_to_string(&lattice).map_err(|e| e.to_string())?;
            let pts: Vec<[f64; 3]> = text
                .lines()
                .map(|l| {
                    let v: Vec<f64> = l.split_whitespace().filter_map(|x| x.parse().ok()).collect();
                    [v[0], v[1], v[2]]
                })
                .collect();
            eprintln!("LIGGGHTS: settling the stirred case ({STIR_SETTLE_STEPS} steps, not timed)…");
            l.prepare_stir(&pts, &meshes, STIR_SETTLE_STEPS, 2)?;
            Some((l, pts.len()))
        }
        None => None,
    };
    let mut rows = Vec::new();
    for &threads in &p.threads {
        let (mut runs, mut pss, mut lruns) = (Vec::new(), Vec::new(), Vec::new());
        for rep in 0..p.repeats.max(1) {
            let args =
                [meshes.display().to_string(), STIR_SETTLE_STEPS.to_string(), p.steps.to_string(), "--json".into()];
            let v = run_json(&exe, &args, threads)?;
            let r = v["particle_steps_per_s"].as_f64().unwrap_or(0.0);
            eprintln!(
                "granmix   stir N 20000  {threads} thread(s)  rep {}: {:.2} M particle-steps/s",
                rep + 1,
                r / 1e6
            );
            pss.push(r);
            runs.push(v);
            if let Some((l, n)) = &peer {
                let t = l.run_stir(*n, &meshes, threads, p.steps)?;
                eprintln!(
                    "LIGGGHTS  stir N {n}  {threads} rank(s)   rep {}: {:.2} M particle-steps/s",
                    rep + 1,
                    t.particle_steps_per_s / 1e6
                );
                lruns.push(t);
            }
        }
        rows.push(finish("stir", 20_000, threads, p.steps, runs, pss, lruns));
    }
    Ok(rows)
}

/// The mixer case: granmix settles the bed once (not timed) and writes it as a checkpoint, a
/// LIGGGHTS data file and STL parts; then per thread count granmix stirs from the checkpoint and
/// LIGGGHTS from the data file with the same parts, materials, step and skin. Returns the rows
/// and the check that both ran an equivalent case.
fn mixer(p: &BenchParams, root: &std::path::Path) -> granmix::Result<(Vec<Row>, String)> {
    let exe = root.join("target/release/examples/mixer");
    let dir = root.join("target/bench-mixer");
    let settle_threads = p.threads.iter().copied().max().unwrap_or(1);
    eprintln!("granmix: building and settling the mixer case on {settle_threads} thread(s) (not timed)…");
    let prep = run_json(&exe, &["prepare".into(), dir.display().to_string()], settle_threads)?;
    let particles = prep["particles"].as_u64().unwrap_or(0) as usize;
    eprintln!(
        "settled: {particles} parcels ({} API), <z> {:.1} mm, highest centre {:.1} mm, KE {:.3e} J after {} steps ({:.0} s)",
        prep["api_particles"],
        prep["zmean"].as_f64().unwrap_or(0.0) * 1e3,
        prep["zmax"].as_f64().unwrap_or(0.0) * 1e3,
        prep["ke"].as_f64().unwrap_or(0.0),
        prep["settle_steps"],
        prep["settle_wall_s"].as_f64().unwrap_or(0.0)
    );
    let peer = match p.vs {
        Some(Peer::Liggghts) => {
            let l = liggghts::Liggghts::prepare(&root.join("target/liggghts-bench"))?;
            let case = granmix::mixer_case::MixerCase::study();
            let plan = case.plan()?;
            let params = case.step_params()?;
            let parts: Vec<(String, PathBuf)> = prep["parts"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .map(|v| {
                            (
                                v["name"].as_str().unwrap_or("").to_string(),
                                PathBuf::from(v["file"].as_str().unwrap_or("")),
                            )
                        })
                        .collect()
                })
                .unwrap_or_default();
            if !parts.iter().any(|(name, _)| name == "stirrer") {
                return Err("the prepared mixer case names no stirrer part".into());
            }
            let text = liggghts::mixer_input(&parts, &plan.table, params.dt, params.skin, case.rpm);
            Some((l, text))
        }
        None => None,
    };
    let data = dir.join("bed.data");
    let mut rows = Vec::new();
    let mut checks = Vec::new();
    for &threads in &p.threads {
        let (mut runs, mut pss, mut lruns) = (Vec::new(), Vec::new(), Vec::new());
        for rep in 0..p.repeats.max(1) {
            let args = ["run".into(), dir.display().to_string(), p.steps.to_string(), "--json".into()];
            let v = run_json(&exe, &args, threads)?;
            let r = v["particle_steps_per_s"].as_f64().unwrap_or(0.0);
            eprintln!(
                "granmix   mixer N {particles}  {threads} thread(s)  rep {}: {:.2} M particle-steps/s ({} rebuilds)",
                rep + 1,
                r / 1e6,
                v["rebuilds"]
            );
            if let Some((l, text)) = &peer {
                let (t, row) = l.run_mixer(text, &data, particles, threads, p.steps)?;
                eprintln!(
                    "LIGGGHTS  mixer N {particles}  {threads} rank(s)   rep {}: {:.2} M particle-steps/s",
                    rep + 1,
                    t.particle_steps_per_s / 1e6
                );
                checks.push(check_row(threads, &v, &row));
                lruns.push(t);
            }
            pss.push(r);
            runs.push(v);
        }
        rows.push(finish("mixer", particles, threads, p.steps, runs, pss, lruns));
    }
    let mut notes = String::new();
    if !checks.is_empty() {
        notes.push_str(&format!(
            "\nSame case? State after the {} timed steps (granmix / LIGGGHTS):\n\n| threads / ranks | particles | KE [J] | rotational KE [J] | mean centre height [mm] | highest centre [mm] |\n|---|---|---|---|---|---|\n",
            p.steps
        ));
        for c in &checks {
            notes.push_str(c);
        }
        eprint!("{notes}");
    }
    Ok((rows, notes))
}

/// One row of the equivalence check: granmix's state after the window (`g`) against LIGGGHTS's
/// last thermo row (`l`: step, atoms, KE, rotational KE, mean and highest centre).
fn check_row(threads: usize, g: &serde_json::Value, l: &[f64]) -> String {
    let get = |k: &str| g[k].as_f64().unwrap_or(f64::NAN);
    let at = |k: usize| l.get(k).copied().unwrap_or(f64::NAN);
    format!(
        "| {threads} | {} / {} | {:.4e} / {:.4e} | {:.4e} / {:.4e} | {:.2} / {:.2} | {:.2} / {:.2} |\n",
        get("particles"),
        at(1),
        get("ke"),
        at(2),
        get("ke_rot"),
        at(3),
        get("zmean") * 1e3,
        at(4) * 1e3,
        get("zmax") * 1e3,
        at(5) * 1e3
    )
}
