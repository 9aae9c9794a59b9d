//! The run directory's lifecycle against bad input: `resume` refuses a scenario edited since
//! the checkpoint, a new run refuses a directory that holds an earlier run's output, checkpoints
//! rotate so that a corrupt one points to the one before it, and `analyze` refuses a frame with a
//! non-finite position, naming it.

use glam::DVec3;
use granmix::analysis::analyze_run;
use granmix::io::vtk::{write_particles_vtu, write_pvd};
use granmix::run::{Runner, PREVIOUS_CHECKPOINT};
use granmix::scenario::Scenario;
use granmix::sim::{ParticleInit, ParticleSet};
use granmix_contact::MaterialId;
use std::path::{Path, PathBuf};

use granmix_tests::TINY_SCENARIO as TINY;

fn dir(name: &str) -> PathBuf {
    granmix_tests::fresh_temp_path("rundir", name)
}

fn start(d: &Path) -> Result<Runner, String> {
    let s = Scenario::parse(TINY, Path::new("tiny.ron")).unwrap();
    Runner::start_scenario(s, Path::new("tiny.ron"), d).map_err(|e| e.to_string())
}

fn edit(d: &Path, from: &str, to: &str) {
    let path = d.join("scenario.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(from), "{from} in {text}");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
}

#[test]
fn resume_refuses_a_scenario_edited_since_the_checkpoint() {
    let d = dir("edited");
    start(&d).unwrap().checkpoint().unwrap();
    // How the run is scored may change; what it simulates may not.
    edit(&d, "min_population: 10", "min_population: 12");
    Runner::resume(&d).unwrap_or_else(|e| panic!("an analysis edit resumes: {e}"));
    edit(&d, "Constant(400.0)", "Constant(100.0)");
    let e = Runner::resume(&d).err().expect("a changed speed is refused").to_string();
    assert!(e.contains("scenario.ron was changed after the run started"), "{e}");
}

#[test]
fn a_new_run_refuses_a_directory_with_an_earlier_runs_output() {
    let d = dir("leftover");
    drop(start(&d).unwrap());
    assert!(!d.join("checkpoint.bin").exists() && d.join("timeseries.csv").exists());
    let e = start(&d).err().expect("refused");
    assert!(e.contains("holds the output of an earlier run (timeseries.csv) but no checkpoint"), "{e}");
    assert!(e.contains("Choose another directory"), "{e}");
}

#[test]
fn checkpoints_rotate_and_a_corrupt_one_points_to_the_one_before() {
    let d = dir("rotate");
    let r = start(&d).unwrap();
    r.checkpoint().unwrap();
    assert!(!d.join(PREVIOUS_CHECKPOINT).exists());
    r.checkpoint().unwrap();
    assert!(d.join(PREVIOUS_CHECKPOINT).exists());
    let mut bytes = std::fs::read(d.join("checkpoint.bin")).unwrap();
    let k = bytes.len() - 10;
    bytes[k] ^= 0x55;
    std::fs::write(d.join("checkpoint.bin"), &bytes).unwrap();
    let e = Runner::resume(&d).err().expect("corrupt").to_string();
    assert!(e.contains("checksum") && e.contains("rename it to checkpoint.bin"), "{e}");
    std::fs::rename(d.join(PREVIOUS_CHECKPOINT), d.join("checkpoint.bin")).unwrap();
    Runner::resume(&d).unwrap_or_else(|e| panic!("the previous checkpoint resumes: {e}"));
    // Without a previous one, the message promises none.
    std::fs::write(d.join("checkpoint.bin"), &bytes).unwrap();
    let e = Runner::resume(&d).err().expect("corrupt").to_string();
    assert!(e.contains("No earlier checkpoint is kept"), "{e}");
}

#[test]
fn analyze_refuses_a_frame_with_a_non_finite_position() {
    let d = dir("nan");
    drop(start(&d).unwrap());
    let mut p = ParticleSet::new();
    for (k, x) in [DVec3::new(0.0, 0.0, 0.05), DVec3::new(f64::NAN, 0.0, 0.05)].into_iter().enumerate() {
        p.push(ParticleInit {
            position: x,
            velocity: DVec3::ZERO,
            omega: DVec3::ZERO,
            radius: 1e-3,
            density: 1500.0,
            material: MaterialId(k as u16),
        });
    }
    write_particles_vtu(&d.join("particles_00000.vtu"), &p).unwrap();
    write_pvd(&d.join("particles.pvd"), &[(0.0, "particles_00000.vtu".into())]).unwrap();
    let e = analyze_run(&d).expect_err("refused").to_string();
    assert!(e.contains("particles_00000.vtu: particle 1 has position"), "{e}");
    assert!(e.contains("finite positions"), "{e}");
}
