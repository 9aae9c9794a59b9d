//! Contact history survives neighbour rebuilds and particle reordering.

use glam::DVec3;
use granmix_contact::{ContactLaw, Interaction, MaterialId};
use granmix_sim::{settle, Pipeline, StepParams};
use granmix_tests::*;

#[test]
fn history_is_carried_across_a_rebuild_with_any_particle_order() {
    let (mut w, params) = settle::settle_case(8, true);
    let mut pipe = Pipeline::new();
    pipe.run(&mut w, &params, 3000).unwrap();
    let before = w.contacts.active_contacts(&w.particles);
    assert!(before.len() > 1000, "a settling bed has many sticking contacts: {}", before.len());
    let wall_before: Vec<_> = (0..w.particles.len())
        .flat_map(|i| {
            let id = w.particles.id[i];
            let np = w.planes.len();
            (0..np).map(move |k| (id, k)).collect::<Vec<_>>()
        })
        .map(|(id, k)| {
            let i = w.particles.id.iter().position(|x| *x == id).unwrap();
            (id, k, w.contacts.plane_history(i, k))
        })
        .collect();
    // Reverse-and-interleave order: far from the cell order, so chunks and pairs all change.
    let n = w.particles.len() as u32;
    let order: Vec<u32> = (0..n).map(|k| if k % 2 == 0 { n - 1 - k / 2 } else { k / 2 }).collect();
    pipe.rebuild_with_order(&mut w, &params, Some(&order)).unwrap();
    let after = w.contacts.active_contacts(&w.particles);
    assert_eq!(before, after);
    for (id, k, h) in wall_before {
        let i = w.particles.id.iter().position(|x| *x == id).unwrap();
        assert_eq!(w.contacts.plane_history(i, k), h);
    }
    // And the run goes on from the shuffled order.
    pipe.run(&mut w, &params, 100).unwrap();
}

/// An oblique, sticking collision run with a tiny skin (the list is rebuilt almost every step,
/// mid-contact) ends exactly like the same collision with no rebuild during the contact.
#[test]
fn sliding_contact_keeps_its_spring_across_rebuilds() {
    let it = Interaction { restitution: 0.5, friction: 0.5, rolling_friction: 0.1, cohesion_energy_density: 4000.0 };
    let r = 1e-3;
    let run = |skin: f64| {
        let a = sphere(DVec3::ZERO, DVec3::new(0.2, 0.15, 0.0), r, MATERIAL.density);
        let b = sphere(DVec3::new(2.0 * r + 2e-6, r, 0.0), DVec3::new(-0.2, -0.1, 0.05), r, MATERIAL.density);
        let mut w = world(&[a, b], vec![], table(it), ContactLaw::paper());
        let params = StepParams::new(2e-7, skin);
        let mut pipe = Pipeline::new();
        pipe.run(&mut w, &params, 10_000).unwrap();
        let i = if w.particles.id[0].0 == 0 { 0 } else { 1 };
        (w.particles.velocity[i], w.particles.omega[i], pipe.timers.rebuilds)
    };
    let (v_ref, w_ref, builds_ref) = run(1e-3);
    let (v, w, builds) = run(1e-8);
    eprintln!("rebuilds: {builds_ref} vs {builds}; velocity {v_ref:?} vs {v:?}");
    assert!(builds > 1000 && builds_ref <= 3);
    assert!((v - v_ref).length() <= 1e-12 * v_ref.length(), "velocity {v:?} vs {v_ref:?}");
    assert!((w - w_ref).length() <= 1e-12 * w_ref.length(), "spin {w:?} vs {w_ref:?}");
    assert!(w_ref.length() > 1.0, "friction spun the spheres up");
    let _ = MaterialId(0);
}
