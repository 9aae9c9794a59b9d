//! A scenario run end to end through the run driver: filling through the inlets, settling,
//! mixing; outputs in the run directory; stopped and resumed, it ends bit for bit like the
//! uninterrupted run.

use granmix::run::{Outcome, Runner};
use granmix::scenario::{GeneratedPart, PartSpec, Scenario};
use granmix_tests::{run_until_frame, state_hash};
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
    assert_eq!(run_until_frame(&mut b, 2), Outcome::Stopped);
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

#[test]
fn loads_every_writes_the_stirrer_loads_without_changing_the_run_and_survives_a_resume() {
    let with_loads = |d: &Path| {
        let mut s = Scenario::parse(TINY, Path::new("tiny.ron")).unwrap();
        s.output.loads_every = Some(0.002);
        Runner::start_scenario(s, Path::new("tiny.ron"), d).unwrap()
    };
    // Without loads_every the run writes no loads.csv; with it, the state is the same bit for bit.
    let d0 = dir("loads-none");
    let mut a = start(&d0);
    a.run(&AtomicBool::new(false), |_| {}).unwrap();
    assert!(!d0.join("loads.csv").exists());
    let d1 = dir("loads-straight");
    let mut b = with_loads(&d1);
    b.run(&AtomicBool::new(false), |_| {}).unwrap();
    assert_eq!((state_hash(&b.world), b.world.time.to_bits()), (state_hash(&a.world), a.world.time.to_bits()));
    let rows: Vec<granmix::io::tables::LoadsRow> = granmix::io::tables::read_table(&d1.join("loads.csv")).unwrap();
    // 0.12 s of run at 2 ms: 60 rows, one every 2 ms to within a step.
    assert_eq!(rows.len(), 60, "{} rows", rows.len());
    for (k, r) in rows.iter().enumerate() {
        assert!((r.time - 0.002 * (k + 1) as f64).abs() < 1e-4, "row {k} at {} s", r.time);
    }
    let mixing: Vec<_> = rows.iter().filter(|r| r.time > 0.09 + 1e-9).collect();
    assert!(mixing.iter().all(|r| r.stirrer_rpm == 400.0) && mixing.iter().any(|r| r.stirrer_torque != 0.0));
    // Stopped at the second frame and resumed: the same loads.csv, byte for byte.
    let d2 = dir("loads-stopped");
    let mut c = with_loads(&d2);
    run_until_frame(&mut c, 2);
    drop(c);
    let mut c = Runner::resume(&d2).unwrap();
    assert_eq!(c.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    let (l1, l2) = (std::fs::read_to_string(d1.join("loads.csv")), std::fs::read_to_string(d2.join("loads.csv")));
    assert_eq!(l1.unwrap(), l2.unwrap(), "same loads.csv after the resume");
}
