//! The reference stirred case (LIGGGHTS case B: 20,000 spheres, STL cylinder, lid and two-blade
//! paddle at 400 rpm) against LIGGGHTS 3.8.0: the settled bed, then 5,000 stirring steps.
//! Figures from `shared/reference/liggghts/README.md` (1 rank); tolerances in docs/validation.md.

use granmix::stir;
use granmix_sim::Pipeline;

/// Translational KE after +1000..+5000 stirring steps [J], LIGGGHTS 1 rank.
const KE: [f64; 5] = [0.4522, 0.4752, 0.2774, 0.0983, 0.1084];
/// LIGGGHTS after 5,000 stirring steps: zmax [m], <z> [m], contacts per particle.
const END: (f64, f64, f64) = (0.11805, 0.06510, 2.58);

#[test]
fn stirred_case_matches_liggghts() {
    let (mut w, params) = stir::stir_case_with(stir::reference_meshes(), 10_000, 400.0);
    let mut pipe = Pipeline::new();
    pipe.run(&mut w, &params, 10_000).unwrap();
    let settled = w.max_height();
    let mut ke = Vec::new();
    for _ in 0..5 {
        pipe.run(&mut w, &params, 1000).unwrap();
        ke.push(w.kinetic_energy());
        assert!(w.tool_load("paddle").unwrap().power > 0.0, "the paddle drives the bed");
    }
    let rel = |a: f64, b: f64| (a - b) / b;
    eprintln!("settled top centre {:.2} mm (LIGGGHTS 94.9 mm)", settled * 1e3);
    for k in 0..5 {
        eprintln!("KE +{}: {:.4} J vs {:.4} J ({:+.1} %)", 1000 * (k + 1), ke[k], KE[k], 100.0 * rel(ke[k], KE[k]));
    }
    let (zmax, zmean, cn) = (w.max_height(), w.mean_height(), w.coordination_number());
    eprintln!("zmax {:.2} mm, <z> {:.2} mm, contacts {cn:.3}", zmax * 1e3, zmean * 1e3);
    assert!(rel(settled, 0.0949).abs() < 0.005);
    for k in 0..5 {
        assert!(rel(ke[k], KE[k]).abs() < 0.08, "KE at +{} steps", 1000 * (k + 1));
    }
    assert!(rel(zmax, END.0).abs() < 0.01);
    assert!(rel(zmean, END.1).abs() < 0.01);
    assert!(rel(cn, END.2).abs() < 0.03);
    assert_eq!(w.particles.len(), stir::PARTICLES);
}
