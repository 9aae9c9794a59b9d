//! `cargo xtask sweep STUDY`: runs a parameter study's points through [`granmix::sweep`] (separate
//! `granmix` processes, `--jobs` at a time with `--threads` each, in a cache of run directories
//! keyed by each point's hash, `runs/cache/` unless `--cache`), then writes the study's results
//! and report. `--force` runs every point again from the start.

use crate::report;
use granmix::run::SUMMARY;
use granmix::study::{PointStatus, Study};
pub use granmix::sweep::{collect, write_point_scenario};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Options of a sweep.
pub struct SweepParams {
    /// The study file.
    pub study: PathBuf,
    /// Points run at once.
    pub jobs: usize,
    /// Threads per point.
    pub threads: usize,
    /// Only print the points and their cost.
    pub dry_run: bool,
    /// Run every point again.
    pub force: bool,
    /// The cache of run directories.
    pub cache: Option<PathBuf>,
    /// Write a Slurm job array here instead of running.
    pub emit_slurm: Option<PathBuf>,
    /// Report folder (default `reports/NAME`).
    pub out: Option<PathBuf>,
    /// The `granmix` binary (default: built with cargo).
    pub granmix: Option<PathBuf>,
}

/// The default cache of run directories.
pub fn default_cache() -> PathBuf {
    crate::project_root().join("runs").join("cache")
}

/// The default report folder of a study.
pub fn default_report_dir(study: &Study) -> PathBuf {
    crate::project_root().join("reports").join(&study.spec.name)
}

/// Prints the points, their parcels, steps and estimated cost, and the total.
pub fn print_plan(study: &Study, cache: &Path, jobs: usize, threads: usize) {
    println!("study {} ({}): {} points", study.spec.name, study.file.display(), study.points.len());
    if let Some(l) = study.spec.similarity {
        println!("geometric similarity λ = {l}: fill × {:.4}, speed × {:.4}", l.powi(3), l.powf(-0.5));
    }
    println!(
        "{:>4}  {:<16}  {:>8}  {:>9}  {:>10}  {:>9}  {:<6}  setting",
        "#", "key", "parcels", "steps", "part-steps", "estimate", "cache"
    );
    for p in &study.points {
        let state = if cache.join(&p.key).join(SUMMARY).exists() {
            "done"
        } else if cache.join(&p.key).join("checkpoint.bin").exists() {
            "part"
        } else {
            "-"
        };
        println!(
            "{:>4}  {:<16}  {:>8}  {:>9}  {:>10.3e}  {:>9}  {:<6}  {}",
            p.index,
            p.key,
            p.parcels,
            p.steps,
            p.particle_steps,
            granmix::sweep::minutes(p.estimated_seconds),
            state,
            p.label()
        );
    }
    let total = study.estimated_seconds();
    let unique: std::collections::BTreeSet<&str> = study.points.iter().map(|p| p.key.as_str()).collect();
    println!(
        "total: {:.3e} particle-steps, about {} on 2 threads; with --jobs {jobs} --threads {threads} about {}",
        study.points.iter().map(|p| p.particle_steps).sum::<f64>(),
        granmix::sweep::minutes(total),
        granmix::sweep::minutes(total * 2.0 / (jobs * threads).max(1) as f64)
    );
    if unique.len() < study.points.len() {
        println!("({} points share a run with another point)", study.points.len() - unique.len());
    }
}

/// The `granmix` binary: the one given, or the workspace's build in the Cargo profile named by
/// `GRANMIX_CLI_PROFILE` (default `release`), built when stale. CI names `test`, the profile its
/// xtask and tests already build in (the same arithmetic, so the same results), so that the
/// workspace is built once, not twice.
pub fn granmix_binary(given: &Option<PathBuf>) -> granmix::Result<PathBuf> {
    if let Some(p) = given {
        return Ok(p.clone());
    }
    let profile = std::env::var("GRANMIX_CLI_PROFILE").unwrap_or_else(|_| "release".into());
    let root = crate::project_root();
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["build", "--profile", &profile, "--quiet", "-p", "granmix-cli"])
        .current_dir(&root)
        .status()
        .map_err(|e| format!("cannot run cargo to build granmix ({e})"))?;
    if !status.success() {
        return Err(format!("building granmix in the Cargo profile `{profile}` (GRANMIX_CLI_PROFILE) failed").into());
    }
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    Ok(target.join(profile_dir(&profile)).join("granmix"))
}

/// The folder under `target/` that holds a Cargo profile's build: `dev` and `test` build into
/// `debug`, `bench` into `release`, a custom profile into its own name.
fn profile_dir(profile: &str) -> &str {
    match profile {
        "dev" | "test" => "debug",
        "bench" => "release",
        other => other,
    }
}

/// `cargo xtask sweep`.
pub fn run(p: &SweepParams) -> granmix::Result<()> {
    let study = Study::load(&p.study)?;
    let cache = p.cache.clone().unwrap_or_else(default_cache);
    if p.jobs == 0 || p.threads == 0 {
        return Err("--jobs and --threads must be at least 1".into());
    }
    if p.dry_run {
        print_plan(&study, &cache, p.jobs, p.threads);
        return Ok(());
    }
    if let Some(dir) = &p.emit_slurm {
        return crate::slurm::emit(&study, dir, p);
    }
    let opts = granmix::sweep::RunnerOptions {
        jobs: p.jobs,
        threads: p.threads,
        force: p.force,
        granmix: granmix_binary(&p.granmix)?,
    };
    let results = granmix::sweep::run_points(&study, &opts, &cache)?;
    let out = p.out.clone().unwrap_or_else(|| default_report_dir(&study));
    report::write(&study, &results, &out)?;
    let failed = results.iter().filter(|r| matches!(r.status, PointStatus::Failed(_))).count();
    if failed > 0 {
        return Err(
            format!("{failed} of {} points failed; the report marks them ({})", results.len(), out.display()).into()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::profile_dir;

    #[test]
    fn each_cargo_profile_builds_into_its_own_folder() {
        assert_eq!(profile_dir("release"), "release");
        assert_eq!(profile_dir("bench"), "release");
        assert_eq!(profile_dir("test"), "debug");
        assert_eq!(profile_dir("dev"), "debug");
        assert_eq!(profile_dir("ci-fast"), "ci-fast");
    }
}
