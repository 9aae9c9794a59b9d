//! A run resumed from a checkpoint equals the uninterrupted run bit for bit, and damaged
//! checkpoints are refused with the file name.

use granmix_io::checkpoint::{read_checkpoint, write_checkpoint};
use granmix_sim::{Pipeline, StepParams};
use granmix_tests::state_hash;

fn tmp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("granmix-ckpt-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn resumed_run_equals_the_uninterrupted_run_bit_for_bit() {
    // A stirred vessel: rotating tool, wall and pair histories, cohesionless friction and rolling.
    let mut w = crate::mixer_stirred::stirred(400.0);
    let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
    let mut pipe = Pipeline::new();
    let first = (crate::mixer_stirred::SETTLE / params.dt) as u64 + 300;
    pipe.run(&mut w, &params, first).unwrap();
    let path = tmp_dir("resume").join("run.ckpt");
    write_checkpoint(&path, &w).unwrap();
    pipe.run(&mut w, &params, 1200).unwrap();
    let uninterrupted = (state_hash(&w), w.tool_loads[1].axial_torque.to_bits(), w.time.to_bits());

    let mut resumed = read_checkpoint(&path).unwrap();
    assert_eq!(resumed.step, first);
    Pipeline::new().run(&mut resumed, &params, 1200).unwrap();
    let again = (state_hash(&resumed), resumed.tool_loads[1].axial_torque.to_bits(), resumed.time.to_bits());
    assert_eq!(uninterrupted, again);
}

#[test]
fn damaged_checkpoints_are_refused_and_a_crash_mid_write_keeps_the_last_one() {
    let (w, _) = granmix_sim::settle::settle_case(3, true);
    let dir = tmp_dir("damage");
    let path = dir.join("good.ckpt");
    write_checkpoint(&path, &w).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // Truncated.
    let cut = dir.join("cut.ckpt");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = read_checkpoint(&cut).unwrap_err().to_string();
    assert!(e.contains("cut.ckpt") && e.contains("truncated"), "{e}");
    // Corrupt.
    let mut bad = bytes.clone();
    let k = bad.len() - 10;
    bad[k] ^= 0x55;
    let corrupt = dir.join("corrupt.ckpt");
    std::fs::write(&corrupt, &bad).unwrap();
    let e = read_checkpoint(&corrupt).unwrap_err().to_string();
    assert!(e.contains("checksum"), "{e}");
    // Not a checkpoint.
    let other = dir.join("other.ckpt");
    std::fs::write(&other, b"solid x\nendsolid x\n").unwrap();
    assert!(read_checkpoint(&other).unwrap_err().to_string().contains("header"));
    // A write killed before its rename leaves only a temporary file: the old checkpoint reads.
    std::fs::write(dir.join("good.ckpt.tmp"), &bytes[..100]).unwrap();
    assert_eq!(read_checkpoint(&path).unwrap().particles.len(), w.particles.len());
}
