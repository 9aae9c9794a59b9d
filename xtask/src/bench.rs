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

fn lattice_side(particles: usize) -> Result<usize, String> {
    let n = ((particles / 32) as f64).sqrt().round() as usize;
    if n * n * 32 != particles {
        return Err(format!("--sizes: {particles} is not 32 n² (use 20000 = 32·25² or 80000 = 32·50²)"));
    }
    Ok(n)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

pub fn run(p: &BenchParams) -> Result<(), String> {
    let Case::Settle = p.case;
    let root = project_root();
    eprintln!("building the settle benchmark (release)…");
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet", "-p", "granmix-sim", "--example", "settle"])
        .current_dir(&root)
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("building the settle example failed".into());
    }
    let exe = root.join("target/release/examples/settle");
    let peer = match p.vs {
        Some(Peer::Liggghts) => Some(liggghts::Liggghts::prepare(&root.join("target/liggghts-bench"))?),
        None => None,
    };
    let mut rows = Vec::new();
    for &size in &p.sizes {
        let n = lattice_side(size)?;
        for &threads in &p.threads {
            let mut runs = Vec::new();
            let mut pss = Vec::new();
            let mut lruns = Vec::new();
            let mut lpss = Vec::new();
            for rep in 0..p.repeats.max(1) {
                let out = Command::new(&exe)
                    .args([n.to_string(), p.steps.to_string(), "--json".into()])
                    .env("RAYON_NUM_THREADS", threads.to_string())
                    .output()
                    .map_err(|e| format!("cannot run {}: {e}", exe.display()))?;
                if !out.status.success() {
                    return Err(format!("granmix settle run failed: {}", String::from_utf8_lossy(&out.stderr)));
                }
                let line = String::from_utf8_lossy(&out.stdout);
                let v: serde_json::Value =
                    serde_json::from_str(line.trim()).map_err(|e| format!("bad benchmark output {line}: {e}"))?;
                let r = v["particle_steps_per_s"].as_f64().unwrap_or(0.0);
                eprintln!(
                    "granmix   N {size:>6}  {threads} thread(s)  rep {}: {:.2} M particle-steps/s",
                    rep + 1,
                    r / 1e6
                );
                pss.push(r);
                runs.push(v);
                if let Some(l) = &peer {
                    let t = l.run_settle(size, n, threads, p.steps)?;
                    eprintln!(
                        "LIGGGHTS  N {size:>6}  {threads} rank(s)   rep {}: {:.2} M particle-steps/s",
                        rep + 1,
                        t.particle_steps_per_s / 1e6
                    );
                    lpss.push(t.particle_steps_per_s);
                    lruns.push(t);
                }
            }
            let g = median(&mut pss);
            let l = if lpss.is_empty() { None } else { Some(median(&mut lpss)) };
            rows.push(Row {
                case: "settle",
                particles: size,
                threads,
                steps: p.steps,
                granmix_particle_steps_per_s: g,
                granmix_runs: runs,
                liggghts_particle_steps_per_s: l,
                liggghts_runs: lruns,
                ratio: l.map(|l| g / l),
            });
        }
    }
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
    write_atomic(&p.out.join("settle.json"), &json)?;
    write_atomic(&p.out.join("settle.md"), &md)?;
    eprintln!("reports written to {}", p.out.display());
    Ok(())
}

/// Writes through a temporary file and a rename, so a report is never half written.
pub fn write_atomic(path: &std::path::Path, text: &str) -> Result<(), String> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))
}
