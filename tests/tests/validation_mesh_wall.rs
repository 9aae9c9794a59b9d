//! Triangle-mesh walls: a flat tessellated floor behaves like the analytic plane wall, and a
//! sphere sliding across its edges and vertices feels no bump.

use glam::DVec3;
use granmix_contact::{ContactLaw, Interaction, MaterialId};
use granmix_sim::{Pipeline, PlaneWall, StepParams, World};
use granmix_tests::*;
use granmix_tool::{shapes, Motion, Tool};

const R: f64 = 2e-3;

fn interaction() -> Interaction {
    Interaction { restitution: 0.5, friction: 0.4, rolling_friction: 0.1, cohesion_energy_density: 4000.0 }
}

fn with_floor(mesh: bool, x0: DVec3, v0: DVec3, omega0: DVec3) -> World {
    with_floor_and(mesh, x0, v0, omega0, interaction())
}

fn with_floor_and(mesh: bool, x0: DVec3, v0: DVec3, omega0: DVec3, it: Interaction) -> World {
    let mut s = sphere(x0, v0, R, MATERIAL.density);
    s.omega = omega0;
    let planes = if mesh { vec![] } else { vec![PlaneWall::new(DVec3::ZERO, DVec3::Z, MaterialId(1))] };
    let mut w = world(&[s], planes, table(it), ContactLaw::paper());
    if mesh {
        let floor = shapes::floor((-0.05, 0.05), (-0.05, 0.05), 0.0, 7, 7);
        w.add_tool(Tool::new("floor", floor, Motion::Fixed, MaterialId(1), 4e-3));
    }
    w.gravity = -DVec3::Z * 9.81;
    w
}

fn rel(a: DVec3, b: DVec3) -> f64 {
    (a - b).length() / b.length().max(1e-300)
}

#[test]
fn flat_mesh_wall_equals_the_plane_wall() {
    // An oblique, spinning impact that bounces, slides and then rolls.
    let x0 = DVec3::new(-0.01, 0.003, R + 1e-4);
    let v0 = DVec3::new(0.3, 0.1, -0.4);
    let w0 = DVec3::new(20.0, -50.0, 5.0);
    let params = StepParams::new(2e-6, 1e-4);
    let mut a = with_floor(false, x0, v0, w0);
    let mut b = with_floor(true, x0, v0, w0);
    let (mut pa, mut pb) = (Pipeline::new(), Pipeline::new());
    for _ in 0..50 {
        pa.run(&mut a, &params, 1000).unwrap();
        pb.run(&mut b, &params, 1000).unwrap();
        let (sa, sb) = (&a.particles, &b.particles);
        assert!(rel(sb.velocity[0], sa.velocity[0]) < 1e-9, "{:?} vs {:?}", sb.velocity[0], sa.velocity[0]);
        assert!(rel(sb.omega[0], sa.omega[0]) < 1e-9);
        assert!(rel(sb.position[0], sa.position[0]) < 1e-12);
    }
    assert!(a.particles.velocity[0].length() > 0.01, "still moving, so friction and rolling were exercised");
}

#[test]
fn sliding_across_edges_and_vertices_feels_no_bump() {
    // Sliding along a diagonal that crosses edges and passes through vertices, starting at the
    // static overlap so that the sphere never leaves the floor.
    let it = Interaction { cohesion_energy_density: 0.0, friction: 0.2, ..interaction() };
    let e_star = table(it).get(MaterialId(0), MaterialId(1)).effective_youngs_modulus;
    let m = MATERIAL.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let delta = (m * 9.81 / (4.0 / 3.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    let x0 = DVec3::new(-0.04, -0.04, R - delta);
    let v0 = DVec3::new(0.5, 0.5, 0.0);
    let params = StepParams::new(1e-6, 1e-4);
    let mut a = with_floor_and(false, x0, v0, DVec3::ZERO, it);
    let mut b = with_floor_and(true, x0, v0, DVec3::ZERO, it);
    let (mut pa, mut pb) = (Pipeline::new(), Pipeline::new());
    let mut worst = 0.0f64;
    for _ in 0..100_000 {
        pa.step(&mut a, &params).unwrap();
        pb.step(&mut b, &params).unwrap();
        let load = b.tool_loads[0];
        assert_eq!(load.contacts, 1, "exactly one contact at x = {:?}", b.particles.position[0]);
        let fz_mesh = -load.force.z;
        let (fz_plane, _) = (a.particles.force[0].z + a.particles.mass[0] * 9.81, 0);
        worst = worst.max((fz_mesh - fz_plane).abs() / fz_plane.abs());
    }
    eprintln!("largest relative normal-force difference mesh vs plane: {worst:.2e}");
    assert!(worst < 1e-6);
    assert!(b.particles.position[0].x > 0.0, "the sphere crossed many triangles");
}
