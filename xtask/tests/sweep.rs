//! `cargo xtask sweep` on tiny studies of real runs: the cache skips finished points, a crashed
//! point is reported while the others finish, a sweep killed with SIGKILL resumes its
//! half-finished point from the checkpoint and gets the uninterrupted result, and a Slurm array
//! emitted and run task by task merges into the same findings as the local sweep.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn xtask() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.stdin(Stdio::null());
    c
}

/// The `granmix` binary the sweeps run. With `GRANMIX_CLI_PROFILE=test` (CI), the one beside
/// this test's xtask: the same target folder and profile, built by the same
/// `cargo test --workspace` (granmix-cli's own tests need it), so never stale. Else the
/// workspace's release build when there is one, else one built into a target folder of its own
/// (a nested cargo must not wait for the lock of the `cargo test` that runs this).
fn granmix() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    if std::env::var("GRANMIX_CLI_PROFILE").is_ok_and(|p| p == "test") {
        let beside = Path::new(env!("CARGO_BIN_EXE_xtask")).with_file_name("granmix");
        assert!(
            beside.exists(),
            "GRANMIX_CLI_PROFILE=test, but {} is not built: run `cargo test --workspace` (or add `-p granmix-cli`)",
            beside.display()
        );
        return beside;
    }
    let built = root.join("target/release/granmix");
    if built.exists() {
        return built;
    }
    let own = root.join("target/sweep-tests");
    let status = Command::new(env!("CARGO"))
        .args(["build", "--release", "--quiet", "-p", "granmix-cli", "--target-dir"])
        .arg(&own)
        .current_dir(&root)
        .status()
        .unwrap();
    assert!(status.success());
    own.join("release/granmix")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("granmix-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A study of `seeds` tiny runs (about 200 parcels, `mix` seconds of mixing).
fn study(dir: &Path, seeds: &[u64], mix: f64) -> PathBuf {
    study_of(dir, seeds, mix, 0.02)
}

/// A study of `seeds` runs of `mass` kg.
fn study_of(dir: &Path, seeds: &[u64], mix: f64, mass: f64) -> PathBuf {
    let seeds: Vec<String> = seeds.iter().map(|s| s.to_string()).collect();
    let text = format!(
        r#"(name: "tiny", base: Inline((name: "tiny", fill: (total_mass: {mass}, api_fraction: 0.1, coarse_graining: 60.0),
            phases: (fill: 0.04, settle: 0.02, mix: {mix}, discharge: 0.0), output: (every: 0.01, checkpoint_every: 0.02),
            analysis: (cell: (0.02, 0.02, 0.016), sampling: BedLayers, sample_mass: None, min_population: 2))),
        blocks: [(name: "seeds", axes: [(field: "seed", values: [{}])])])"#,
        seeds.join(", ")
    );
    let p = dir.join("tiny.ron");
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep(study: &Path, dir: &Path, granmix: &Path) -> std::process::Output {
    xtask()
        .args(["sweep"])
        .arg(study)
        .args(["--jobs", "2", "--cache"])
        .arg(dir.join("cache"))
        .arg("--out")
        .arg(dir.join("report"))
        .arg("--granmix")
        .arg(granmix)
        .output()
        .unwrap()
}

fn results(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report/results.json")).unwrap()).unwrap()
}

fn mixing_degrees(v: &serde_json::Value) -> Vec<Option<f64>> {
    v.as_array().unwrap().iter().map(|r| r["status"]["Done"]["mixing_degree"].as_f64()).collect()
}

#[test]
fn cache_hit_and_a_crashed_point() {
    let granmix = granmix();
    let dir = temp("cache");
    // A wrapper that makes the point with seed 99 crash, like a run that fails part way.
    let wrapper = dir.join("granmix-wrapper.sh");
    std::fs::write(
        &wrapper,
        format!(
            "#!/bin/bash\nif [ \"$1\" = run ] && grep -q 'seed: 99' \"$2\"; then echo 'error: injected failure' >&2; exit 1; fi\nexec '{}' \"$@\"\n",
            granmix.display()
        ),
    )
    .unwrap();
    Command::new("chmod").arg("+x").arg(&wrapper).status().unwrap();
    let s = study(&dir, &[1, 99, 2], 0.02);
    let out = sweep(&s, &dir, &wrapper);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a failed point fails the sweep");
    assert!(err.contains("injected failure"), "{err}");
    let r = results(&dir);
    let m = mixing_degrees(&r);
    assert_eq!(m.len(), 3);
    assert!(m[0].is_some() && m[2].is_some(), "the others finished: {m:?}");
    assert!(m[1].is_none());
    assert!(r[1]["status"]["Failed"].as_str().unwrap().contains("injected failure"));
    // Rerun with the real binary: the two finished points come from the cache, the third runs.
    let out = sweep(&s, &dir, &granmix);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("2 from the cache, 1 runs to do"), "{err}");
    let again = mixing_degrees(&results(&dir));
    assert_eq!(again[0], m[0]);
    assert_eq!(again[2], m[2]);
    assert!(again[1].is_some());
    // A change of the study's physics invalidates: a longer mixing time is a new key.
    let s2 = study(&dir, &[1, 99, 2], 0.03);
    let out = sweep(&s2, &dir, &granmix);
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 from the cache, 3 runs to do"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whether the process `pid` still runs (a zombie does not).
fn process_alive(pid: &str) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        stat.rsplit_once(')').and_then(|(_, rest)| rest.split_whitespace().next()).is_some_and(|s| s != "Z" && s != "X")
    })
}

#[test]
fn a_killed_sweep_resumes_its_half_finished_point() {
    let granmix = granmix();
    let dir = temp("kill");
    let s = study_of(&dir, &[3], 0.4, 0.06);
    let mut child = xtask()
        .args(["sweep"])
        .arg(&s)
        .args(["--jobs", "1", "--cache"])
        .arg(dir.join("cache"))
        .arg("--out")
        .arg(dir.join("report"))
        .arg("--granmix")
        .arg(&granmix)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    // Wait for the point to get going, then kill the sweep and its run together.
    let started = Instant::now();
    let run_dir = loop {
        let found = std::fs::read_dir(dir.join("cache"))
            .ok()
            .and_then(|mut d| d.find_map(|e| e.ok().map(|e| e.path()).filter(|p| p.join("checkpoint.bin").exists())));
        // Past a tenth of a second of simulated time, so several checkpoints lie behind.
        let progressed = |d: &Path| {
            std::fs::read_to_string(d.with_extension("log")).is_ok_and(|log| {
                log.lines()
                    .filter_map(|l| l.strip_prefix("t ")?.split_whitespace().next()?.parse::<f64>().ok())
                    .any(|t| t >= 0.1)
            })
        };
        if let Some(d) = found.filter(|d| progressed(d)) {
            break d;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "no checkpoint appeared");
        std::thread::sleep(Duration::from_millis(10));
    };
    let pgid = child.id();
    let killed = Command::new("kill").args(["-s", "KILL", "--", &format!("-{pgid}")]).status().unwrap();
    assert!(killed.success());
    let _ = child.wait();
    // The run itself was a grandchild: SIGKILL reaches it at once, but it may take a moment to
    // die. Until it has, its lock is live and the next sweep rightly refuses the point.
    let lock = run_dir.with_extension("lock");
    let run_pid = std::fs::read_to_string(&lock).unwrap_or_default().trim().to_string();
    let waited = Instant::now();
    while !run_pid.is_empty() && process_alive(&run_pid) {
        assert!(waited.elapsed() < Duration::from_secs(60), "the killed run {run_pid} did not end");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!run_dir.join("summary.json").exists(), "killed before the end");
    let out = sweep(&s, &dir, &granmix);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let log = std::fs::read_to_string(run_dir.with_extension("log")).unwrap();
    let times: Vec<f64> =
        log.lines().filter(|l| l.starts_with("t ")).filter_map(|l| l.split_whitespace().nth(1)?.parse().ok()).collect();
    // Both attempts wrote to it; only a start from scratch prints the frame at t = 0, so one
    // such line means the second attempt resumed from a checkpoint.
    assert!(times.iter().any(|t| *t >= 0.1), "the first attempt got past 0.1 s: {times:?}");
    assert_eq!(times.iter().filter(|t| **t == 0.0).count(), 1, "resumed, not restarted: {times:?}");
    assert!(log.contains("done:"), "the second attempt finished");
    let resumed = mixing_degrees(&results(&dir));
    // The same point run without interruption gives the same figures, bit for bit.
    let fresh = temp("kill-fresh");
    let out = sweep(&s, &fresh, &granmix);
    assert!(out.status.success());
    assert_eq!(resumed, mixing_degrees(&results(&fresh)));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&fresh);
}

#[test]
fn slurm_array_round_trip() {
    let granmix = granmix();
    let dir = temp("slurm");
    let s = study(&dir, &[4, 5], 0.02);
    let emit = dir.join("slurm");
    let out =
        xtask().args(["sweep"]).arg(&s).arg("--emit-slurm").arg(&emit).arg("--granmix").arg(&granmix).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script = std::fs::read_to_string(emit.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-1"), "{script}");
    assert!(script.contains("#SBATCH --time="));
    // Run each array task as Slurm would (the real cluster test is xtask/scripts/slurm-study.sh).
    for task in 0..2 {
        let st = Command::new("bash")
            .arg(emit.join("sweep.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_CPUS_PER_TASK", "1")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap();
        assert!(st.success());
    }
    let out = xtask()
        .args(["report"])
        .arg(&s)
        .arg("--from")
        .arg(&emit)
        .arg("--out")
        .arg(dir.join("merged"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let local = sweep(&s, &dir, &granmix);
    assert!(local.status.success());
    let merged = std::fs::read_to_string(dir.join("merged/findings.json")).unwrap();
    let here = std::fs::read_to_string(dir.join("report/findings.json")).unwrap();
    assert_eq!(merged, here, "the merged report's findings equal the local sweep's");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("merged/results.json")).unwrap()).unwrap();
    assert_eq!(mixing_degrees(&m), mixing_degrees(&results(&dir)));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_change_of_the_analysis_reanalyses_the_cached_runs() {
    let granmix = granmix();
    let dir = temp("reanalyse");
    let s = study(&dir, &[6], 0.02);
    let out = sweep(&s, &dir, &granmix);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let before = results(&dir)[0]["status"]["Done"]["mixing_degree"].as_f64().unwrap();
    // Coarser analysis cells: the same simulation, scored differently.
    let text = std::fs::read_to_string(&s).unwrap().replace("cell: (0.02, 0.02, 0.016)", "cell: (0.03, 0.03, 0.024)");
    std::fs::write(&s, text).unwrap();
    let out = sweep(&s, &dir, &granmix);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("1 from the cache, 0 runs to do"), "{err}");
    let after = results(&dir)[0]["status"]["Done"]["mixing_degree"].as_f64().unwrap();
    assert_ne!(before, after, "the cached run was scored on the new cells");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A study of the tiny runs at three speeds and two seeds.
fn speed_study(dir: &Path, speeds: &[f64]) -> PathBuf {
    let speeds: Vec<String> = speeds.iter().map(|s| format!("Constant({s:.1})")).collect();
    let text = format!(
        r#"(name: "speeds", base: Inline((name: "tiny", fill: (total_mass: 0.02, api_fraction: 0.1, coarse_graining: 60.0),
            phases: (fill: 0.04, settle: 0.02, mix: 0.02, discharge: 0.0), output: (every: 0.01, checkpoint_every: 0.02),
            analysis: (cell: (0.02, 0.02, 0.016), sampling: BedLayers, sample_mass: None, min_population: 2))),
        blocks: [(name: "speeds", axes: [(field: "seed", values: [1, 2]), (field: "schedule", values: [{}])])])"#,
        speeds.join(", ")
    );
    let p = dir.join("speeds.ron");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn the_speeds_of_a_study_share_their_fill_and_end_with_the_same_bits() {
    let granmix = granmix();
    let dir = temp("shared-fill");
    let speeds = [100.0, 250.0, 400.0];
    let out = sweep(&speed_study(&dir, &speeds), &dir, &granmix);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    // Two seeds, two fills: the other four runs start from a settled bed.
    assert!(err.contains("6 runs finished, 0 failed") && err.contains("4 started from the settled bed"), "{err}");
    let shared = results(&dir);
    // Each point alone, in a cache of its own: every run fills its own bed.
    for (k, s) in speeds.iter().enumerate() {
        let own = dir.join(format!("own-{k}"));
        std::fs::create_dir_all(&own).unwrap();
        let out = sweep(&speed_study(&own, &[*s]), &own, &granmix);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success() && err.contains("0 started from the settled bed"), "{err}");
        for point in results(&own).as_array().unwrap() {
            let key = point["point"]["key"].as_str().unwrap();
            let read = |d: &Path, f: &str| std::fs::read(d.join("cache").join(key).join(f)).unwrap();
            for f in ["checkpoint.bin", "timeseries.csv", "mixing.csv", "particles_00008.vtu"] {
                assert!(read(&dir, f) == read(&own, f), "{key} at {s} rpm: {f} differs");
            }
            let same = shared.as_array().unwrap().iter().find(|p| p["point"]["key"] == point["point"]["key"]).unwrap();
            // The summaries agree but for the run's own speed.
            let summary = |p: &serde_json::Value| {
                let mut d = p["status"]["Done"].clone();
                let d_map = d.as_object_mut().unwrap();
                d_map.remove("wall_time_s");
                d_map.remove("particle_steps_per_s");
                d
            };
            assert!(summary(same)["mixing_degree"].is_number());
            assert_eq!(summary(same), summary(point));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
