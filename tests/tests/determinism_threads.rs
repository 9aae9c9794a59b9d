//! The same case on 1 and 2 threads gives a bit-identical final state.

use granmix_sim::{settle, Pipeline};
use granmix_tests::state_hash;

fn run(threads: usize, cohesion: bool) -> (u64, usize) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let (mut w, params) = settle::settle_case(10, cohesion);
        let mut pipe = Pipeline::new();
        pipe.run(&mut w, &params, 3000).unwrap();
        (state_hash(&w), w.contacts.list.chunks().len())
    })
}

/// The stirred vessel on `threads` threads: the state's hash, the stirrer's torque bits and how
/// many force evaluations took the deferred pair stage.
fn run_stirred(threads: usize) -> (u64, u64, u64) {
    use granmix_sim::StepParams;
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
        let mut w = crate::mixer_stirred::stirred(400.0);
        let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
        let mut pipe = Pipeline::new();
        pipe.run(&mut w, &params, (crate::mixer_stirred::SETTLE / params.dt) as u64 + 1500).unwrap();
        (state_hash(&w), w.tool_loads[1].axial_torque.to_bits(), pipe.timers.deferred_pair_stages)
    })
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    for cohesion in [true, false] {
        let (h1, chunks) = run(1, cohesion);
        let (h2, _) = run(2, cohesion);
        let (h3, _) = run(3, cohesion);
        assert!(chunks >= 8, "the case must exercise parallel chunks: {chunks}");
        assert_eq!(h1, h2, "1 vs 2 threads");
        assert_eq!(h1, h3, "1 vs 3 threads");
    }
}

#[test]
fn repeated_runs_give_identical_bits() {
    assert_eq!(run(2, true).0, run(2, true).0);
}

/// With rotating mesh tools too: a stirred vessel on 1, 2 and 3 threads. One thread always
/// takes the direct pair stage; on three threads the bed's few chunks make the deferred one
/// pay (on two threads this bed's chunks balance well enough), so the test also holds the two
/// paths to the same bits.
#[test]
fn stirred_vessel_is_identical_on_one_two_and_three_threads() {
    let (h1, t1, d1) = run_stirred(1);
    let (h2, t2, d2) = run_stirred(2);
    let (h3, t3, d3) = run_stirred(3);
    eprintln!("deferred pair stages: {d1} / {d2} / {d3} on 1 / 2 / 3 threads");
    assert_eq!(d1, 0, "one thread never defers");
    assert!(d3 > 0, "the case must exercise the deferred pair stage: {d2}, {d3}");
    assert_eq!((h1, t1), (h2, t2), "1 vs 2 threads");
    assert_eq!((h1, t1), (h3, t3), "1 vs 3 threads");
}
