//! One 4 mm sphere struck by the reference paddle turning at 400 rpm, against LIGGGHTS 3.8 on the
//! same case (`tests/data/blade_strike/*.txt`, written by `tests/scripts/blade_strike_liggghts.sh`):
//! the paddle's face, the top edge of its leading face, the vertical edge at its tip and the edge
//! under it, the sphere starting at rest and falling into the blade's path. These test the
//! moving-mesh contact where a stirred bed's energy comes from: the feature (face, edge, vertex)
//! found on a turning mesh, the wall velocity at the contact point, friction, rolling friction and
//! cohesion against it.
//!
//! With LIGGGHTS's rule for rolling friction against a wall (`WallRollingRule::Liggghts`, which
//! ignores the blade's own spin) granmix follows LIGGGHTS's trajectory through the first strike
//! and the flight after it (30 ms) to 2 µm and 2·10⁻⁴ m/s. A later, longer contact with the
//! turning blade departs by up to a few hundredths of a metre per second. Of the two deliberate
//! differences only one is left under that rule, and it acts in just such contacts: the stored
//! rolling torque is turned with the contact normal in granmix and not in LIGGGHTS (physics
//! revision 2). With granmix's default rule (the spin
//! of the wall subtracted; docs/validation.md, "Known differences") the face strike sends the
//! sphere off with more speed along the blade towards the axis, as documented.

use glam::DVec3;
use granmix::contact::{ContactLaw, Interaction, Material, MaterialId, PairTableBuilder, WallRollingRule};
use granmix::io::stl::{read_soup, LengthUnit};
use granmix::sim::{ParticleInit, ParticleSet, Pipeline, StepParams, World};
use granmix::stir::paddle_rotation;
use granmix::tool::{Motion, Sidedness, Tool, TriMesh};
use std::path::{Path, PathBuf};

const CASES: [&str; 4] = ["face", "topedge", "tipedge", "botedge"];
/// The first strike and the free flight after it end by then in every case [s].
const FIRST_STRIKE: f64 = 0.03;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// LIGGGHTS's rows: time [s], position [m], velocity [m/s].
fn liggghts(case: &str) -> Vec<(f64, DVec3, DVec3)> {
    let path = root().join(format!("tests/data/blade_strike/{case}.txt"));
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0], DVec3::new(v[1], v[2], v[3]), DVec3::new(v[4], v[5], v[6]))
        })
        .collect()
}

/// granmix on the case: the sphere's position and velocity every 100 steps from `start`.
fn granmix(start: DVec3, rule: WallRollingRule, rows: usize) -> Vec<(DVec3, DVec3)> {
    let mut particles = ParticleSet::new();
    particles.push(ParticleInit {
        position: start,
        velocity: DVec3::ZERO,
        omega: DVec3::ZERO,
        radius: 0.002,
        density: 1536.0,
        material: MaterialId(0),
    });
    let solid = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 };
    let pp = Interaction { restitution: 0.17, friction: 0.6, rolling_friction: 0.2, cohesion_energy_density: 4000.0 };
    let pw = Interaction { friction: 0.4, ..pp };
    let table = PairTableBuilder::new(vec![solid, solid])
        .pair(MaterialId(0), MaterialId(0), pp)
        .pair(MaterialId(0), MaterialId(1), pw)
        .pair(MaterialId(1), MaterialId(1), pw)
        .build()
        .unwrap();
    let law = ContactLaw { wall_rolling: rule, ..ContactLaw::paper() };
    let mut world = World::new(particles, vec![], table, law);
    world.domain = Some((DVec3::new(-0.065, -0.065, -0.005), DVec3::new(0.065, 0.065, 0.125)));
    let params = StepParams::new(1.0e-5, 1.0e-3);
    let dir = root().join("data/liggghts-stir/meshes");
    let mesh = |f: &str| TriMesh::from_triangle_soup(&read_soup(&dir.join(f), LengthUnit::M).unwrap(), 1e-7);
    let (wall, margin, two) = (MaterialId(1), 0.003, Sidedness::TwoSided);
    world.add_tool(Tool::new("container", mesh("container.stl"), Motion::Fixed, wall, margin).with_sidedness(two));
    world.add_tool(Tool::new("lid", mesh("lid.stl"), Motion::Fixed, wall, margin).with_sidedness(two));
    world.add_tool(Tool::new("paddle", mesh("paddle.stl"), paddle_rotation(400.0), wall, margin).with_sidedness(two));
    let mut pipe = Pipeline::new();
    let mut out = Vec::with_capacity(rows);
    for _ in 0..rows {
        out.push((world.particles.position[0], world.particles.velocity[0]));
        pipe.run(&mut world, &params, 100).unwrap();
    }
    out
}

#[test]
fn a_sphere_struck_by_the_turning_paddle_follows_liggghts() {
    for case in CASES {
        let l = liggghts(case);
        let g = granmix(l[0].1, WallRollingRule::Liggghts, l.len());
        let struck = l.iter().take_while(|r| r.0 <= FIRST_STRIKE + 1e-9).any(|r| r.2.length() > 0.3);
        assert!(struck, "{case}: the blade does not reach the sphere within {FIRST_STRIKE} s in the LIGGGHTS run");
        let (mut dx, mut dv) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
        for ((t, xl, vl), (xg, vg)) in l.iter().zip(&g) {
            let (ex, ev) = ((*xg - *xl).length(), (*vg - *vl).length());
            let first = *t <= FIRST_STRIKE + 1e-9;
            let (limit_x, limit_v) = if first { (2e-6, 2e-4) } else { (5e-4, 0.05) };
            assert!(ex < limit_x && ev < limit_v, "{case} at {t:.3} s: granmix {xg:?} {vg:?}, LIGGGHTS {xl:?} {vl:?}");
            if first {
                dx.0 = dx.0.max(ex);
                dv.0 = dv.0.max(ev);
            } else {
                dx.1 = dx.1.max(ex);
                dv.1 = dv.1.max(ev);
            }
        }
        eprintln!(
            "{case}: largest difference to {FIRST_STRIKE} s {:.1e} m, {:.1e} m/s; after {:.1e} m, {:.1e} m/s",
            dx.0, dv.0, dx.1, dv.1
        );
    }
}

#[test]
fn the_default_wall_rolling_rule_departs_from_liggghts_on_a_face_strike_as_documented() {
    let l = liggghts("face");
    let g = granmix(l[0].1, WallRollingRule::Relative, l.len());
    // 20 ms in, the sphere has left the blade. Its velocity along the blade (struck at 20.4°,
    // the blade's direction then) towards the axis: granmix's rule lets friction and the
    // unresisted spin drag it more.
    let k = l.iter().position(|r| (r.0 - 0.02).abs() < 1e-9).unwrap();
    let along = DVec3::new(20.4f64.to_radians().cos(), 20.4f64.to_radians().sin(), 0.0);
    let (vg, vl) = (g[k].1.dot(along), l[k].2.dot(along));
    assert!(vg < vl - 0.02, "granmix {vg:.4} m/s, LIGGGHTS {vl:.4} m/s along the blade");
    // The speed across the blade, which the strike itself gives, is the same in both rules.
    let across = DVec3::new(-along.y, along.x, 0.0);
    assert!((g[k].1.dot(across) - l[k].2.dot(across)).abs() < 0.01);
}
