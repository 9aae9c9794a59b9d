//! Runs a study's points as separate `granmix` processes, `jobs` at a time with `threads` each,
//! in a cache of run directories keyed by each point's hash (`cargo xtask sweep`, and the
//! candidate runs of `granmix gap`).
//!
//! The cache: `KEY/` is a point's run directory, `KEY.ron` its scenario, `KEY.log` its output
//! (appended over attempts), `KEY.lock` the process running it (created exclusively, so two
//! sweeps never run one point at once). A point whose directory holds `summary.json` is finished
//! and skipped; one with a checkpoint but no summary is resumed (a sweep killed part way goes on
//! where it stopped); a crashed point is reported with its error and the others go on, and
//! `KEY.failed` remembers the error: the same binary does not run it again (a rebuilt binary
//! does). `force` runs every point again from the start.

use crate::run::SUMMARY;
use crate::scenario::Scenario;
use crate::study::{PointResult, PointStatus, Study, StudyPoint};
use std::collections::VecDeque;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How the points run.
#[derive(Debug, Clone)]
pub struct RunnerOptions {
    /// Points run at once.
    pub jobs: usize,
    /// Threads per point.
    pub threads: usize,
    /// Run every point again from the start.
    pub force: bool,
    /// The `granmix` binary that runs each point.
    pub granmix: PathBuf,
}

/// A duration for people: seconds, minutes or hours.
pub fn minutes(s: f64) -> String {
    if s < 90.0 {
        format!("{s:.0} s")
    } else if s < 5400.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.2} h", s / 3600.0)
    }
}

/// The point's scenario with every STL path absolute, so it runs from any folder.
pub fn portable_scenario(study: &Study, point: &StudyPoint) -> Scenario {
    point.scenario.with_absolute_paths(&study.scenario_path)
}

/// Writes a point's scenario file.
pub fn write_point_scenario(study: &Study, point: &StudyPoint, path: &Path) -> Result<(), String> {
    let s = portable_scenario(study, point);
    crate::io::documents::write_ron(path, &s).map_err(|e| e.to_string())
}

/// The finished result of a point in a run directory, if it has one.
pub fn read_result(dir: &Path) -> Option<crate::run::RunSummary> {
    let text = std::fs::read_to_string(dir.join(SUMMARY)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The result of a finished run in `dir` for `point`: re-analysed first when the point scores
/// mixing differently from the run (the key leaves the analysis out).
fn cached_result(dir: &Path, point: &StudyPoint, granmix: &Path) -> Result<Option<crate::run::RunSummary>, String> {
    if read_result(dir).is_none() {
        return Ok(None);
    }
    let saved_path = dir.join("scenario.ron");
    let mut saved = Scenario::load(&saved_path).map_err(|e| e.to_string())?;
    if saved.analysis != point.scenario.analysis {
        saved.analysis = point.scenario.analysis.clone();
        crate::io::documents::write_ron(&saved_path, &saved).map_err(|e| e.to_string())?;
        // The summary goes until the new analysis has written its own.
        let _ = std::fs::remove_file(dir.join(SUMMARY));
        let out = Command::new(granmix)
            .arg("analyze")
            .arg(dir)
            .stdin(Stdio::null())
            .output()
            .map_err(|e| format!("cannot run granmix analyze ({e})"))?;
        if !out.status.success() {
            return Err(format!(
                "{}: re-analysing the cached run failed: {}",
                dir.display(),
                String::from_utf8_lossy(&out.stderr).trim()
            ));
        }
    }
    Ok(read_result(dir))
}

/// The identity of a binary: its path, size and modification time (a rebuilt binary is a new one).
fn binary_identity(path: &Path) -> String {
    let meta = std::fs::metadata(path);
    let size = meta.as_ref().map_or(0, |m| m.len());
    let mtime = meta
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos());
    format!("{}|{size}|{mtime}", path.display())
}

/// The error of an earlier attempt of a point with the same binary, from its `KEY.failed`.
fn earlier_failure(file: &Path, binary: &str) -> Option<String> {
    let text = std::fs::read_to_string(file).ok()?;
    let (who, error) = text.split_once('\n')?;
    (who == binary).then(|| error.trim().to_string())
}

/// The process a lock file names, while it still runs (a killed process that nobody has reaped
/// yet, a zombie, no longer counts).
fn lock_holder(lock: &Path) -> Option<u32> {
    let pid: u32 = std::fs::read_to_string(lock).ok()?.trim().parse().ok()?;
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The state follows the parenthesised command name: `pid (comm) S …`.
    let state = stat.rsplit_once(')')?.1.split_whitespace().next()?;
    (state != "Z" && state != "X").then_some(pid)
}

/// Takes the lock of a point: `KEY.lock`, created exclusively, holding the sweep's pid until the
/// run's pid replaces it. A lock whose process has ended is stale and taken over; `Err` names
/// the process that holds a live one.
fn take_lock(lock: &Path) -> Result<(), u32> {
    for _ in 0..2 {
        match std::fs::OpenOptions::new().write(true).create_new(true).open(lock) {
            Ok(mut f) => {
                use std::io::Write;
                let _ = write!(f, "{}", std::process::id());
                return Ok(());
            }
            Err(_) => match lock_holder(lock) {
                Some(pid) => return Err(pid),
                None => {
                    let _ = std::fs::remove_file(lock);
                }
            },
        }
    }
    Err(0)
}

/// The last error line of a point's log after byte `from` (this attempt's part of the log).
fn last_error(log: &Path, from: u64) -> String {
    let bytes = std::fs::read(log).unwrap_or_default();
    let text = String::from_utf8_lossy(bytes.get(from as usize..).unwrap_or_default()).into_owned();
    text.lines()
        .rev()
        .find(|l| l.starts_with("error:") || l.contains("panicked"))
        .map(|l| l.trim_start_matches("error: ").to_string())
        .unwrap_or_else(|| format!("exited without a summary; see {}", log.display()))
}

/// Simulated and end time of a running point, from the last progress line of its log.
fn progress_of(log: &Path) -> Option<(f64, f64)> {
    let text = std::fs::read_to_string(log).ok()?;
    let line = text.lines().rev().find(|l| l.starts_with("t "))?;
    let mut w = line.split_whitespace();
    w.next()?;
    let t: f64 = w.next()?.parse().ok()?;
    w.next()?;
    let end: f64 = w.next()?.parse().ok()?;
    Some((t, end))
}

struct Running {
    point: usize,
    child: Child,
    started: Instant,
    /// Length of the point's log when this attempt began [bytes].
    log_from: u64,
    /// The run directory whose settled bed this attempt started from.
    donor: Option<PathBuf>,
}

/// The fill group of each point: points whose scenarios differ only in what acts once the stirrer
/// turns ([`crate::run::fill_part`]) settle the same bed, and all but the first start their mixing
/// from its `settled.bin`; the group holds the analysis too, as the time-series rows up to the bed
/// carry it. `None` for a point without mixing.
fn fill_groups(study: &Study) -> Vec<Option<([u8; 32], String)>> {
    study
        .points
        .iter()
        .map(|pt| {
            (pt.scenario.phases.mix > 0.0).then(|| {
                (
                    crate::run::scenario_hash(&crate::run::fill_part(&portable_scenario(study, pt))),
                    serde_json::to_string(&pt.scenario.analysis).unwrap_or_default(),
                )
            })
        })
        .collect()
}

/// Runs the study's points that the cache lacks and returns every point's result.
pub fn run_points(study: &Study, p: &RunnerOptions, cache: &Path) -> Result<Vec<PointResult>, String> {
    std::fs::create_dir_all(cache).map_err(|e| format!("{}: cannot create the cache ({e})", cache.display()))?;
    let mut results: Vec<PointResult> = study
        .points
        .iter()
        .map(|pt| PointResult { point: pt.clone(), status: PointStatus::Missing, cached: false, shared_fill: false })
        .collect();
    // One run per key: points that share a key share its result.
    let mut queue: VecDeque<usize> = VecDeque::new();
    let mut seen = std::collections::BTreeSet::new();
    let binary = binary_identity(&p.granmix);
    for (i, pt) in study.points.iter().enumerate() {
        let dir = cache.join(&pt.key);
        let failed_file = cache.join(format!("{}.failed", pt.key));
        if p.force && seen.insert(pt.key.clone()) {
            let _ = std::fs::remove_dir_all(&dir);
            let _ = std::fs::remove_file(cache.join(format!("{}.log", pt.key)));
            let _ = std::fs::remove_file(&failed_file);
        }
        if let Some(s) = cached_result(&dir, pt, &p.granmix)? {
            results[i].status = PointStatus::Done(Box::new(s));
            results[i].cached = true;
        } else if let Some(e) = earlier_failure(&failed_file, &binary) {
            // The same binary failed on the same scenario: running it again fails again.
            results[i].status = PointStatus::Failed(format!(
                "{e} (failed in an earlier sweep with this granmix; --force runs it again)"
            ));
            results[i].cached = true;
        } else if !queue.iter().any(|&j| study.points[j].key == pt.key) {
            queue.push_back(i);
        }
    }
    let cached = results.iter().filter(|r| r.cached).count();
    let todo = queue.len();
    eprintln!("sweep {}: {} points, {cached} from the cache, {todo} runs to do", study.spec.name, study.points.len());
    if todo == 0 {
        return Ok(results);
    }
    let granmix = &p.granmix;
    let estimate: f64 = queue.iter().map(|&i| study.points[i].estimated_seconds).sum::<f64>() * 2.0
        / (p.jobs * p.threads).max(1) as f64;
    let started = Instant::now();
    let mut running: Vec<Running> = Vec::new();
    let (mut done, mut failed) = (0usize, 0usize);
    let groups = fill_groups(study);
    // Points that run on their own whatever beds exist (an attempt from one failed).
    let mut own = vec![false; study.points.len()];
    let mut shared_fills = 0usize;
    let terminal = std::io::stderr().is_terminal();
    let mut last_print = Instant::now() - Duration::from_secs(3600);
    let mut last_counts = (usize::MAX, usize::MAX);
    let mut finished_cost = 0.0;
    loop {
        while running.len() < p.jobs {
            // A point whose bed another point of its group is still settling waits for that bed.
            let donor_of = |i: usize| -> Option<PathBuf> {
                let g = groups[i].as_ref()?;
                (0..study.points.len())
                    .filter(|&j| groups[j].as_ref() == Some(g) && study.points[j].key != study.points[i].key)
                    .map(|j| cache.join(&study.points[j].key))
                    .find(|d| d.join(crate::run::SETTLED).exists())
            };
            let waits = |i: usize| {
                groups[i].is_some()
                    && !own[i]
                    && running.iter().any(|r| {
                        groups[r.point] == groups[i]
                            && r.donor.is_none()
                            && !cache.join(&study.points[r.point].key).join(crate::run::SETTLED).exists()
                    })
            };
            let Some(pos) = queue.iter().position(|&i| (!own[i] && donor_of(i).is_some()) || !waits(i)) else {
                break;
            };
            let Some(i) = queue.remove(pos) else { break };
            let pt = &study.points[i];
            let dir = cache.join(&pt.key);
            let log_path = cache.join(format!("{}.log", pt.key));
            let lock = cache.join(format!("{}.lock", pt.key));
            if let Err(pid) = take_lock(&lock) {
                let e = format!("another process (pid {pid}) is running this point in {}", dir.display());
                eprintln!("point {} ({}) not started: {e}", pt.index, pt.label());
                results[i].status = PointStatus::Failed(e);
                failed += 1;
                continue;
            }
            // Another sweep may have finished it since this one looked.
            if let Some(s) = read_result(&dir) {
                let _ = std::fs::remove_file(&lock);
                results[i].status = PointStatus::Done(Box::new(s));
                results[i].cached = true;
                continue;
            }
            let scenario_file = cache.join(format!("{}.ron", pt.key));
            write_point_scenario(study, pt, &scenario_file)?;
            let mut cmd = Command::new(granmix);
            let mut donor = None;
            if dir.join("checkpoint.bin").exists() {
                cmd.arg("resume").arg(&dir);
            } else {
                // A directory without a checkpoint holds nothing worth keeping.
                let _ = std::fs::remove_dir_all(&dir);
                cmd.arg("run").arg(&scenario_file).arg("--out").arg(&dir);
                donor = if own[i] { None } else { donor_of(i) };
                if let Some(d) = &donor {
                    cmd.arg("--settled-from").arg(d);
                    shared_fills += 1;
                }
            }
            cmd.arg("--threads").arg(p.threads.to_string());
            let log_from = std::fs::metadata(&log_path).map_or(0, |m| m.len());
            let log = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&log_path)
                .map_err(|e| format!("{}: {e}", log_path.display()))?;
            let err_log = log.try_clone().map_err(|e| e.to_string())?;
            let child = cmd
                .stdin(Stdio::null())
                .stdout(log)
                .stderr(err_log)
                .spawn()
                .map_err(|e| format!("cannot start {} ({e})", granmix.display()))?;
            let _ = std::fs::write(&lock, child.id().to_string());
            running.push(Running { point: i, child, started: Instant::now(), log_from, donor });
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(250));
        let mut k = 0;
        while k < running.len() {
            let status = running[k].child.try_wait().map_err(|e| e.to_string())?;
            let Some(status) = status else {
                k += 1;
                continue;
            };
            let r = running.swap_remove(k);
            let pt = &study.points[r.point];
            let _ = std::fs::remove_file(cache.join(format!("{}.lock", pt.key)));
            let log = cache.join(format!("{}.log", pt.key));
            match (status.success(), read_result(&cache.join(&pt.key))) {
                (true, Some(s)) => {
                    results[r.point].status = PointStatus::Done(Box::new(s));
                    results[r.point].shared_fill = r.donor.is_some();
                    let _ = std::fs::remove_file(cache.join(format!("{}.failed", pt.key)));
                    done += 1;
                }
                _ if r.donor.is_some() && status.code().is_some() => {
                    // Started from another point's bed, it failed: run it again on its own
                    // before calling it failed.
                    let e = last_error(&log, r.log_from);
                    eprintln!(
                        "point {} ({}) from the settled bed of {} failed ({e}); running it again on its own",
                        pt.index,
                        pt.label(),
                        r.donor.as_ref().map_or(String::new(), |d| d.display().to_string())
                    );
                    shared_fills -= 1;
                    own[r.point] = true;
                    let _ = std::fs::remove_dir_all(cache.join(&pt.key));
                    queue.push_front(r.point);
                    continue;
                }
                _ => {
                    let e = last_error(&log, r.log_from);
                    // A run that exited with an error by itself (not killed by a signal) fails
                    // the same way next time with this binary: remember it.
                    if status.code().is_some() {
                        let _ = crate::io::atomic::write(
                            &cache.join(format!("{}.failed", pt.key)),
                            format!("{binary}\n{e}\n"),
                        );
                    }
                    eprintln!(
                        "point {} ({}) failed after {:.0} s: {e}",
                        pt.index,
                        pt.label(),
                        r.started.elapsed().as_secs_f64()
                    );
                    results[r.point].status = PointStatus::Failed(e);
                    failed += 1;
                }
            }
            finished_cost += pt.estimated_seconds;
        }
        // Progress: counts, the running points' own progress, ETA.
        let counts = (done, failed);
        let due = if terminal { Duration::from_millis(500) } else { Duration::from_secs(30) };
        if counts != last_counts || last_print.elapsed() >= due {
            let mut parts = Vec::new();
            let mut running_cost = 0.0;
            for r in &running {
                let pt = &study.points[r.point];
                let frac =
                    progress_of(&cache.join(format!("{}.log", pt.key))).map_or(0.0, |(t, e)| (t / e).clamp(0.0, 1.0));
                running_cost += frac * pt.estimated_seconds;
                parts.push(format!("#{} {:.0}%", pt.index, 100.0 * frac));
            }
            let elapsed = started.elapsed().as_secs_f64();
            let progress = (finished_cost + running_cost) / (estimate * (p.jobs * p.threads) as f64 / 2.0).max(1e-9);
            let eta = if progress > 0.02 { elapsed / progress * (1.0 - progress) } else { estimate - elapsed };
            let line = format!(
                "[{}] {done}/{todo} done, {} running, {failed} failed | {} | elapsed {} ETA {}",
                study.spec.name,
                running.len(),
                parts.join(" "),
                minutes(elapsed),
                minutes(eta.max(0.0))
            );
            if terminal {
                eprint!("\r\x1b[2K{line}");
            } else {
                eprintln!("{line}");
            }
            last_print = Instant::now();
            last_counts = counts;
        }
    }
    if terminal {
        eprintln!();
    }
    // Points that share a key with a point run here take its result.
    for i in 0..results.len() {
        if matches!(results[i].status, PointStatus::Missing) {
            if let Some(j) = (0..results.len()).find(|&j| j != i && results[j].point.key == results[i].point.key) {
                results[i].status = results[j].status.clone();
                results[i].cached = true;
            }
        }
    }
    eprintln!(
        "sweep {}: {done} runs finished, {failed} failed, in {}; {shared_fills} started from the settled bed of \
         another point with the same fill",
        study.spec.name,
        minutes(started.elapsed().as_secs_f64())
    );
    Ok(results)
}

/// Results of every point from run directories named by key under `runs` (no runs started).
pub fn collect(study: &Study, runs: &Path) -> Vec<PointResult> {
    study
        .points
        .iter()
        .map(|pt| {
            let dir = runs.join(&pt.key);
            let status = match read_result(&dir) {
                Some(s) => PointStatus::Done(Box::new(s)),
                None if dir.exists() => {
                    PointStatus::Failed(format!("{} holds no {SUMMARY}: the run did not finish", dir.display()))
                }
                None => PointStatus::Missing,
            };
            PointResult { point: pt.clone(), status, cached: true, shared_fill: false }
        })
        .collect()
}
