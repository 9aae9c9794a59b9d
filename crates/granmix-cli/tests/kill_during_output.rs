//! Killing `granmix run` with SIGKILL at any moment, output included, never leaves a truncated
//! file that `granmix resume` or ParaView would trip on; the run then resumes to the end.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const TINY: &str = r#"(
    name: "killed",
    fill: (total_mass: 0.08, api_fraction: 0.1, coarse_graining: 60.0),
    phases: (fill: 0.05, settle: 0.04, mix: 0.03, discharge: 0.0),
    output: (every: 0.002, checkpoint_every: 0.004),
)"#;

fn complete(dir: &Path) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if name.ends_with(".vtu") || name.ends_with(".vtp") || name.ends_with(".pvd") {
            let text = std::fs::read_to_string(&path).unwrap();
            assert!(text.trim_end().ends_with("</VTKFile>"), "{name} is truncated");
        }
    }
    granmix::io::checkpoint::read_checkpoint(&dir.join("checkpoint.bin")).expect("the last checkpoint is intact");
}

#[test]
fn sigkill_leaves_only_complete_files_and_the_run_resumes() {
    let exe = env!("CARGO_BIN_EXE_granmix");
    for (k, delay_ms) in [150u64, 400, 900].into_iter().enumerate() {
        let base = std::env::temp_dir().join(format!("granmix-kill-{}-{k}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        std::fs::create_dir_all(&base).unwrap();
        let scenario = base.join("killed.ron");
        std::fs::write(&scenario, TINY).unwrap();
        let run = base.join("run");
        let mut child = Command::new(exe)
            .args(["run", scenario.to_str().unwrap(), "--out", run.to_str().unwrap()])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // Wait for the first checkpoint, then kill after a further delay.
        let t0 = Instant::now();
        while !run.join("checkpoint.bin").exists() {
            assert!(t0.elapsed() < Duration::from_secs(60), "no checkpoint appeared");
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(delay_ms));
        let finished_early = child.try_wait().unwrap().is_some();
        child.kill().ok(); // SIGKILL
        child.wait().unwrap();
        complete(&run);
        if !finished_early {
            let status = Command::new(exe)
                .args(["resume", run.to_str().unwrap()])
                .stderr(std::process::Stdio::null())
                .status()
                .unwrap();
            assert!(status.success(), "resume after SIGKILL");
            complete(&run);
        }
        let manifest = std::fs::read_to_string(run.join("manifest.json")).unwrap_or_default();
        assert!(finished_early || manifest.contains("Finished"), "{manifest}");
    }
}
