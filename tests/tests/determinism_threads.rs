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
