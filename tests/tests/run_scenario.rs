//! A scenario run end to end through the run driver: filling through the inlets, settling,
//! mixing; outputs in the run directory; stopped and resumed, it ends bit for bit like the
//! uninterrupted run.

use granmix::run::{Outcome, Runner};
use granmix::scenario::{GeneratedPart, PartSpec, Scenario};
use granmix_tests::state_hash;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use granmix_tests::TINY_SCENARIO as TINY;

fn dir(name: &str) -> PathBuf {
    granmix_tests::fresh_temp_path("run", name)
}

fn start(d: &Path) -> Runner {
    let s = Scenario::parse(TINY, Path::new("tiny.ron")).unwrap();
    Runner::start_scenario(s, Path::new("tiny.ron"), d).unwrap()
}

#[test]
fn a_run_fills_mixes_and_writes_its_outputs() {
    let d = dir("full");
    let mut r = start(&d);
    assert_eq!(r.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    let (inserted, planned) = r.fill_status();
    assert_eq!(inserted, planned, "every parcel was fed in");
    assert_eq!(r.world.particles.len(), planned);
    for f in [
        "scenario.ron",
        "timeseries.csv",
        "particles.pvd",
        "stirrer.pvd",
        "checkpoint.bin",
        "particles_00000.vtu",
        "stirrer_00000.vtp",
    ] {
        assert!(d.join(f).exists(), "{f} written");
    }
    let csv = std::fs::read_to_string(d.join("timeseries.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows.len() >= 9, "{} rows", rows.len());
    assert!(rows.iter().any(|r| r.contains(",fill,")) && rows.iter().any(|r| r.contains(",mix,400.0,")));
    // The resolved scenario in the run directory reads back as the same scenario.
    let again = Scenario::load(&d.join("scenario.ron")).unwrap();
    assert_eq!(again, Scenario::parse(TINY, Path::new("tiny.ron")).unwrap());
}

#[test]
fn a_stopped_run_resumes_bit_for_bit() {
    let d1 = dir("straight");
    let mut a = start(&d1);
    a.run(&AtomicBool::new(false), |_| {}).unwrap();
    let reference = (state_hash(&a.world), a.world.time.to_bits());

    let d2 = dir("stopped");
    let mut b = start(&d2);
    // Stop in the middle of filling, at a frame: a checkpoint is written on the way out.
    let stop = AtomicBool::new(false);
    let mut frames = 0;
    let out = b
        .run(&stop, |_| {
            frames += 1;
            if frames == 2 {
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
            }
        })
        .unwrap();
    assert_eq!(out, Outcome::Stopped);
    drop(b);
    let mut c = Runner::resume(&d2).unwrap();
    assert_eq!(c.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    assert_eq!((state_hash(&c.world), c.world.time.to_bits()), reference);
    // The time series has no duplicated rows after the resume.
    let t1 = std::fs::read_to_string(d1.join("timeseries.csv")).unwrap();
    let t2 = std::fs::read_to_string(d2.join("timeseries.csv")).unwrap();
    assert_eq!(t1, t2, "same time series");
}

#[test]
fn discharge_needs_an_outlet_to_open() {
    let mut s = Scenario::parse(TINY, Path::new("tiny.ron")).unwrap();
    s.phases.discharge = 1.0;
    s.mixer.vessel.retain(|p| *p != PartSpec::Generated(GeneratedPart::OutletPlate));
    let e = Runner::start_scenario(s, Path::new("tiny.ron"), &dir("discharge")).err().unwrap().to_string();
    assert!(e.contains("phases.discharge") && e.contains("OutletPlate"), "{e}");
}
