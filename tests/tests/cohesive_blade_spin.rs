//! API parcels held on the faces of the rotating paddle by strong wall cohesion (the gap
//! validation's wall adhesion × 6.2 at s = 60, 250 rpm) ride with the blade: they are not spun up
//! about the contact normal, and none is shot off. Before the EPSD2 torque was kept in the
//! tangent plane, the turning blade normal left a torsional part in the stored rolling torque
//! that spun such parcels up exponentially; in the mixer they reached about 10⁶ rad/s, and
//! friction at the next contact threw them at 100–375 m/s.

use glam::DVec3;
use granmix_contact::{ContactLaw, Interaction, Material, MaterialId, PairTableBuilder};
use granmix_sim::{ParticleInit, ParticleSet, Pipeline, StepParams, World};
use granmix_tool::{mixer, Motion, SpeedSchedule, Tool};

/// The API parcel at s = 60: 60 × 42 µm.
const R: f64 = 1.26e-3;
const RPM: f64 = 250.0;

fn blade_world() -> World {
    let api = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1693.6 };
    let wall = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 7900.0 };
    // Ascorbic acid against steel with the wall cohesion × 6.2.
    let on_wall = Interaction {
        restitution: 0.2,
        friction: 0.368,
        rolling_friction: 0.12,
        cohesion_energy_density: 6.2 * 200_000.0,
    };
    let table = PairTableBuilder::new(vec![api, wall]).all_pairs(on_wall).build().expect("valid materials");
    let paddle = mixer::paddle();
    // One parcel on the middle of each upward-facing blade triangle away from the shaft, at the
    // equilibrium overlap of this cohesion (δ ≈ 0.14 R), moving with the blade.
    let omega = RPM * std::f64::consts::TAU / 60.0;
    let mut particles = ParticleSet::new();
    let mut placed: Vec<DVec3> = Vec::new();
    for t in 0..paddle.triangles.len() {
        let [a, b, c] = paddle.corners(t);
        let n = (b - a).cross(c - a).normalize();
        let centre = (a + b + c) / 3.0;
        if n.z < 0.5 || centre.truncate().length() < 0.02 {
            continue;
        }
        let x = centre + n * (0.86 * R);
        if placed.iter().any(|p| (*p - x).length() < 3.0 * R) {
            continue;
        }
        placed.push(x);
        particles.push(ParticleInit {
            position: x,
            velocity: DVec3::Z.cross(x) * omega,
            omega: DVec3::ZERO,
            radius: R,
            density: api.density,
            material: MaterialId(0),
        });
    }
    let mut w = World::new(particles, vec![], table, ContactLaw::paper());
    let schedule = SpeedSchedule::constant(RPM);
    w.add_tool(Tool::new(
        "paddle",
        paddle,
        Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule },
        MaterialId(1),
        2.0 * R,
    ));
    w
}

#[test]
fn parcels_held_on_a_turning_blade_by_cohesion_are_not_spun_up() {
    let mut w = blade_world();
    let n = w.particles.len();
    assert!(n >= 4, "{n} parcels on the blades");
    let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
    let tip = RPM * std::f64::consts::TAU / 60.0 * 0.083;
    let mut pipeline = Pipeline::new();
    let (mut spin, mut speed) = (0.0f64, 0.0f64);
    // 0.3 s, 7.9 rad of the blade. The torsion left in an unprojected torque grew by about a
    // quarter every 10 ms and brought the fastest parcel to 340 m/s at its surface (3 m/s after
    // 0.1 s); a parcel riding the blade spins at the blade's rate, 0.03 m/s at its surface.
    for _ in 0..300 {
        pipeline.run(&mut w, &params, 100).expect("no parcel is shot off");
        let p = &w.particles;
        spin = spin.max(p.omega.iter().map(|o| o.length() * R).fold(0.0, f64::max));
        speed = speed.max(p.velocity.iter().map(|v| v.length()).fold(0.0, f64::max));
    }
    eprintln!("{n} parcels; fastest surface spin {spin:.3} m/s, fastest parcel {speed:.3} m/s, tip {tip:.2} m/s");
    let held = w.tool_loads[0].contacts;
    assert!(held as usize * 2 >= n, "cohesion keeps most parcels on the blades ({held} of {n})");
    assert!(spin < tip, "surface spin {spin:.1} m/s against a blade tip of {tip:.2} m/s");
    assert!(speed < 3.0 * tip, "parcel speed {speed:.1} m/s against a blade tip of {tip:.2} m/s");
}
