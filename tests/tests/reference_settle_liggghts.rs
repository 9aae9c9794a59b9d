//! The reference settle case (LIGGGHTS case A, N = 20,000) after 5,000 steps against the
//! LIGGGHTS 3.8.0 figures of `shared/reference/liggghts/README.md`. Tolerances are justified in
//! `docs/validation.md`.

use granmix_sim::{settle, Pipeline};

/// LIGGGHTS, 1 rank, step 5000: <z> [m], zmax [m], φ, contacts per particle.
const LIGGGHTS: (f64, f64, f64, f64) = (0.040_705_75, 0.080_242_908, 0.653_938_83, 4.5674);
/// Translational kinetic energy at steps 1000..5000 [J].
const KE_HISTORY: [f64; 5] = [4.6462e-3, 1.5016e-2, 2.0494e-2, 3.8863e-3, 6.7215e-5];
/// Allowed relative deviation of each KE sample (see docs/validation.md).
const KE_TOLERANCE: [f64; 5] = [0.01, 0.01, 0.01, 0.02, 0.10];

#[test]
fn settle_case_matches_liggghts() {
    let (mut w, params) = settle::settle_case(25, true);
    let mut pipe = Pipeline::new();
    let mut ke = Vec::new();
    for _ in 0..5 {
        pipe.run(&mut w, &params, 1000).unwrap();
        ke.push(w.kinetic_energy());
    }
    let (z, zmax, phi, cn) =
        (w.mean_height(), w.max_height(), settle::packing_fraction(&w, 25), w.coordination_number());
    eprintln!("granmix : <z> {:.4} mm  zmax {:.4} mm  phi {phi:.5}  contacts {cn:.4}", z * 1e3, zmax * 1e3);
    eprintln!(
        "LIGGGHTS: <z> {:.4} mm  zmax {:.4} mm  phi {:.5}  contacts {:.4}",
        LIGGGHTS.0 * 1e3,
        LIGGGHTS.1 * 1e3,
        LIGGGHTS.2,
        LIGGGHTS.3
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(rel(z, LIGGGHTS.0) < 0.01, "mean height");
    assert!(rel(zmax, LIGGGHTS.1) < 0.01, "top height");
    assert!(rel(phi, LIGGGHTS.2) < 0.01, "packing fraction");
    assert!(rel(cn, LIGGGHTS.3) < 0.01, "coordination number");
    for k in 0..5 {
        eprintln!(
            "KE step {}: {:.5e} J vs {:.5e} J ({:+.2} %)",
            1000 * (k + 1),
            ke[k],
            KE_HISTORY[k],
            100.0 * (ke[k] / KE_HISTORY[k] - 1.0)
        );
        assert!(rel(ke[k], KE_HISTORY[k]) < KE_TOLERANCE[k], "KE at step {}", 1000 * (k + 1));
    }
}
