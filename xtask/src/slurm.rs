//! `cargo xtask sweep STUDY --emit-slurm DIR`: a Slurm job array with one task per run of the
//! study, and the manifest that `cargo xtask report STUDY --from DIR` merges back.
//!
//! `DIR/points/KEY.ron` are the points' scenarios (STL paths absolute), `DIR/points.txt` their
//! keys in array-task order, `DIR/sweep.sbatch` the array script, `DIR/manifest.json` the study
//! and its points. Each task runs `granmix run` into `DIR/runs/KEY` (or resumes it from its
//! checkpoint when the task is requeued) and leaves a finished run with its `summary.json`.

use crate::sweep::{granmix_binary, write_point_scenario, SweepParams};
use granmix::study::Study;
use std::fmt::Write as _;
use std::path::Path;

/// Wall-time limit of one array task: three times the largest estimate (this machine's speed is
/// the estimate's basis), plus 10 minutes for start-up and the analysis [s].
pub fn task_time_limit(study: &Study, threads: usize) -> f64 {
    let worst = study.points.iter().map(|p| p.estimated_seconds).fold(0.0, f64::max);
    3.0 * worst * 2.0 / threads.max(1) as f64 + 600.0
}

fn hms(s: f64) -> String {
    let s = s.ceil() as u64;
    format!("{:02}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
}

/// Memory for one task [MiB]: 2 KiB per parcel (engine, neighbour list, histories, frames) and
/// 512 MiB for the process and the analysis.
pub fn task_memory_mib(study: &Study) -> u64 {
    let parcels = study.points.iter().map(|p| p.parcels).max().unwrap_or(0) as u64;
    512 + parcels * 2 / 1024
}

/// Writes the array script, the points and the manifest to `dir`.
pub fn emit(study: &Study, dir: &Path, p: &SweepParams) -> granmix::Result<()> {
    let dir = std::path::absolute(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let points_dir = dir.join("points");
    for d in [&dir, &points_dir, &dir.join("runs"), &dir.join("logs")] {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: cannot create it ({e})", d.display()))?;
    }
    // One task per distinct run.
    let mut keys: Vec<&str> = Vec::new();
    for pt in &study.points {
        if !keys.contains(&pt.key.as_str()) {
            keys.push(&pt.key);
            write_point_scenario(study, pt, &points_dir.join(format!("{}.ron", pt.key)))?;
        }
    }
    let write = |name: &str, text: &str| granmix::io::atomic::write(&dir.join(name), text).map_err(|e| e.to_string());
    write("points.txt", &(keys.join("\n") + "\n"))?;
    let granmix = granmix_binary(&p.granmix)?;
    let granmix = std::path::absolute(&granmix).unwrap_or(granmix);
    let mut s = String::new();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(s, "# granmix study `{}`: one array task per run ({} runs).", study.spec.name, keys.len());
    let _ = writeln!(
        s,
        "# Submit with `sbatch {}`; merge with `cargo xtask report STUDY --from {}`.",
        dir.join("sweep.sbatch").display(),
        dir.display()
    );
    let _ = writeln!(s, "#SBATCH --job-name=granmix-{}", study.spec.name);
    let _ = writeln!(s, "#SBATCH --array=0-{}", keys.len().saturating_sub(1));
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", p.threads);
    let _ = writeln!(s, "#SBATCH --mem={}M", task_memory_mib(study));
    let _ = writeln!(s, "#SBATCH --time={}", hms(task_time_limit(study, p.threads)));
    let _ = writeln!(s, "#SBATCH --output={}/logs/%a.log", dir.display());
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(s, "DIR='{}'", dir.display());
    let _ = writeln!(s, "GRANMIX=\"${{GRANMIX:-{}}}\"", granmix.display());
    let _ = writeln!(s, "KEY=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" \"$DIR/points.txt\")");
    let _ = writeln!(
        s,
        "[ -n \"$KEY\" ] || {{ echo \"no run for array task $SLURM_ARRAY_TASK_ID in $DIR/points.txt\" >&2; exit 1; }}"
    );
    let _ = writeln!(s, "RUN=\"$DIR/runs/$KEY\"");
    let _ = writeln!(s, "THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"");
    let _ = writeln!(s, "# A finished run is kept; a requeued task resumes from its checkpoint.");
    let _ = writeln!(s, "if [ -f \"$RUN/summary.json\" ]; then exit 0; fi");
    let _ = writeln!(
        s,
        "if [ -f \"$RUN/checkpoint.bin\" ]; then exec \"$GRANMIX\" resume \"$RUN\" --threads \"$THREADS\"; fi"
    );
    let _ = writeln!(s, "rm -rf \"$RUN\"");
    let _ = writeln!(s, "exec \"$GRANMIX\" run \"$DIR/points/$KEY.ron\" --out \"$RUN\" --threads \"$THREADS\"");
    write("sweep.sbatch", &s)?;
    let manifest = serde_json::json!({
        "study": study.spec.name,
        "study_file": std::path::absolute(&study.file).unwrap_or(study.file.clone()),
        "granmix_version": env!("CARGO_PKG_VERSION"),
        "runs": keys,
        "points": study.points.iter().map(|p| serde_json::json!({
            "index": p.index, "key": p.key, "setting": p.label(), "estimated_seconds": p.estimated_seconds,
        })).collect::<Vec<_>>(),
    });
    granmix::io::documents::write_json(&dir.join("manifest.json"), &manifest)?;
    println!(
        "{}: {} array tasks ({} threads, {} MiB, time limit {} each); submit with: sbatch {}",
        dir.display(),
        keys.len(),
        p.threads,
        task_memory_mib(study),
        hms(task_time_limit(study, p.threads)),
        dir.join("sweep.sbatch").display()
    );
    Ok(())
}
