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
    let (case_name, rows) = match p.case {
        Case::Settle => ("settle", settle(p, &root)?),
        Case::Stir => ("stir", stir(p, &root)?),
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
    for &size in &p.sizes {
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
