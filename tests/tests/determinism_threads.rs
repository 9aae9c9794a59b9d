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

/// With rotating mesh tools too: a stirred vessel on 1 and 2 threads.
#[test]
fn stirred_vessel_is_identical_on_one_and_two_threads() {
    use granmix_sim::StepParams;
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
            let mut w = crate::mixer_stirred::stirred(400.0);
            let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
            let mut pipe = Pipeline::new();
            pipe.run(&mut w, &params, (crate::mixer_stirred::SETTLE / params.dt) as u64 + 1500).unwrap();
            (state_hash(&w), w.tool_loads[1].axial_torque.to_bits())
        })
    };
    assert_eq!(run(1), run(2));
}
