//! A run that starts its mixing from another run's settled bed (`settled.bin`) ends with the
//! same bits as the run that fills and settles its own bed: the stirrer rests until mixing
//! starts, so a study's speeds can share one fill.

use granmix::io::checkpoint::read_checkpoint;
use granmix::run::{Outcome, Runner, SETTLED};
use granmix::scenario::{Scenario, ScheduleSpec};
use granmix_tests::{run_until_frame, state_hash};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use granmix_tests::TINY_SCENARIO as TINY;

fn dir(name: &str) -> PathBuf {
    granmix_tests::fresh_temp_path("settled", name)
}

fn tiny(schedule: ScheduleSpec) -> Scenario {
    let mut s = Scenario::parse(TINY, Path::new("tiny.ron")).unwrap();
    s.schedule = schedule;
    s.output.loads_every = Some(0.002);
    s
}

fn finish(mut r: Runner) -> Runner {
    assert_eq!(r.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    r
}

fn read(d: &Path, f: &str) -> Vec<u8> {
    std::fs::read(d.join(f)).unwrap_or_else(|e| panic!("{}: {e}", d.join(f).display()))
}

#[test]
fn runs_at_other_speeds_started_from_a_settled_bed_end_with_the_same_bits() {
    let donor = dir("donor-400");
    let a = finish(Runner::start_scenario(tiny(ScheduleSpec::Constant(400.0)), Path::new("tiny.ron"), &donor).unwrap());
    // The bed is saved at the last step that ends at least half a step before the stirrer
    // starts (0.09 s), the stirrer at rest.
    let bed = read_checkpoint(&donor.join(SETTLED)).unwrap();
    let dt = a.world.time / a.world.step as f64;
    assert!(bed.time < 0.09 - 0.5 * dt + 1e-12 && bed.time > 0.09 - 1.6 * dt, "bed at {} s, dt {dt}", bed.time);
    for (name, schedule) in [
        ("100rpm", ScheduleSpec::Constant(100.0)),
        // A motor ramp and a speed change in the mixing time.
        ("ramp", ScheduleSpec::Phases { phases: vec![(250.0, 0.01), (-300.0, 1.0)], acceleration: Some(20_000.0) }),
    ] {
        let own = dir(&format!("own-{name}"));
        let b = finish(Runner::start_scenario(tiny(schedule.clone()), Path::new("tiny.ron"), &own).unwrap());
        let shared = dir(&format!("shared-{name}"));
        let c = finish(Runner::from_settled(tiny(schedule), Path::new("tiny.ron"), &donor, &shared).unwrap());
        assert_ne!(state_hash(&b.world), state_hash(&a.world), "{name}: the speed changes the run");
        assert_eq!(
            (state_hash(&c.world), c.world.time.to_bits()),
            (state_hash(&b.world), b.world.time.to_bits()),
            "{name}: the same end state"
        );
        for f in ["timeseries.csv", "loads.csv", "checkpoint.bin", "particles.pvd", "particles_00012.vtu"] {
            assert!(read(&own, f) == read(&shared, f), "{name}: {f} differs");
        }
    }
}

#[test]
fn a_settled_bed_of_another_fill_or_none_at_all_is_refused() {
    let donor = dir("donor-seed1");
    finish(Runner::start_scenario(tiny(ScheduleSpec::Constant(400.0)), Path::new("tiny.ron"), &donor).unwrap());
    let mut other = tiny(ScheduleSpec::Constant(100.0));
    other.seed = 2;
    let e = Runner::from_settled(other, Path::new("tiny.ron"), &donor, &dir("other-seed")).err().unwrap().to_string();
    assert!(e.contains("another bed") && e.contains("schedule"), "{e}");
    let mut scored = tiny(ScheduleSpec::Constant(100.0));
    scored.analysis.min_population += 1;
    let e =
        Runner::from_settled(scored, Path::new("tiny.ron"), &donor, &dir("other-analysis")).err().unwrap().to_string();
    assert!(e.contains("analysis"), "{e}");
    let empty = dir("no-bed");
    std::fs::create_dir_all(&empty).unwrap();
    let e = Runner::from_settled(tiny(ScheduleSpec::Constant(100.0)), Path::new("tiny.ron"), &empty, &dir("x"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains(SETTLED) && e.contains("on its own"), "{e}");
}

#[test]
fn a_donor_resumed_from_before_its_bed_withdraws_the_bed_until_it_writes_it_again() {
    let donor = dir("donor-resumed");
    let mut a = Runner::start_scenario(tiny(ScheduleSpec::Constant(400.0)), Path::new("tiny.ron"), &donor).unwrap();
    // Stopped at its second frame, well before its bed: keep that checkpoint.
    run_until_frame(&mut a, 2);
    drop(a);
    let early = read(&donor, "checkpoint.bin");
    finish(Runner::resume(&donor).unwrap());
    let bed = read(&donor, SETTLED);
    // Killed after its bed with only the early checkpoint left, it is resumed from there: its
    // tables are cut back, so the bed goes until the run reaches it again.
    std::fs::write(donor.join("checkpoint.bin"), early).unwrap();
    let again = Runner::resume(&donor).unwrap();
    assert!(!donor.join(SETTLED).exists(), "the bed was withdrawn");
    let e = Runner::from_settled(tiny(ScheduleSpec::Constant(100.0)), Path::new("tiny.ron"), &donor, &dir("too-early"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains(SETTLED), "{e}");
    finish(again);
    assert!(read(&donor, SETTLED) == bed, "the same bed, written again");
}
