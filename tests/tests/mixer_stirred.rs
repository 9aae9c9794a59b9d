//! A bed in a closed cylindrical vessel stirred by a two-blade paddle: no particle leaves the
//! vessel or enters a blade at 400 rpm, and the stirrer torque opposes the rotation and grows
//! with speed.

use glam::DVec3;
use granmix_contact::{ContactLaw, Interaction, MaterialId};
use granmix_sim::{ParticleSet, Pipeline, StepParams, World};
use granmix_tests::*;
use granmix_tool::{shapes, Motion, Phase, SpeedSchedule, Tool};

const R: f64 = 1.5e-3;
const VESSEL_R: f64 = 0.03;
const VESSEL_H: f64 = 0.06;
const TIP: f64 = 0.025;
const BLADE_T: f64 = 0.004;
const BLADE_Z: (f64, f64) = (0.003, 0.013);
const SHAFT: f64 = 0.003;
pub(crate) const SETTLE: f64 = 0.08;

fn inside_paddle(xb: DVec3) -> bool {
    let blade = xb.x.abs() < TIP && xb.y.abs() < BLADE_T / 2.0 && xb.z > BLADE_Z.0 && xb.z < BLADE_Z.1;
    let shaft = xb.x.abs() < SHAFT && xb.y.abs() < SHAFT && xb.z > BLADE_Z.0;
    blade || shaft
}

/// A settled bed, paddle at rest until `SETTLE`, then `rpm`.
pub(crate) fn stirred(rpm: f64) -> World {
    let mut particles = ParticleSet::new();
    let a = 2.0 * R + 0.3e-3;
    let m = (VESSEL_R / a) as i32 + 1;
    for k in 0..9 {
        for j in -m..=m {
            for i in -m..=m {
                let off = if k % 2 == 0 { 0.0 } else { 0.5 * a };
                let x = DVec3::new(i as f64 * a + off, j as f64 * a + off, R + 0.2e-3 + k as f64 * a);
                let clear = x.truncate().length() < VESSEL_R - R - 0.3e-3
                    && !inside_paddle(x + DVec3::new(R + 0.3e-3, 0.0, 0.0))
                    && !inside_paddle(x - DVec3::new(R + 0.3e-3, 0.0, 0.0))
                    && !inside_paddle(x + DVec3::new(0.0, R + 0.3e-3, 0.0))
                    && !inside_paddle(x - DVec3::new(0.0, R + 0.3e-3, 0.0))
                    && !inside_paddle(x + DVec3::new(0.0, 0.0, R + 0.3e-3))
                    && !inside_paddle(x);
                if clear {
                    particles.push(sphere(x, DVec3::ZERO, R, MATERIAL.density));
                }
            }
        }
    }
    let it = Interaction { restitution: 0.3, friction: 0.5, rolling_friction: 0.1, cohesion_energy_density: 0.0 };
    let mut w = World::new(particles, vec![], table(it), ContactLaw::paper());
    let vessel = shapes::cylinder_vessel(VESSEL_R, VESSEL_H, 48, true, true);
    w.add_tool(Tool::new("vessel", vessel, Motion::Fixed, MaterialId(1), 3e-3));
    let paddle = shapes::paddle(TIP, BLADE_T, BLADE_Z.0, BLADE_Z.1, SHAFT, VESSEL_H - 1e-4);
    let schedule =
        SpeedSchedule::phases(vec![Phase { rpm: 0.0, duration: SETTLE }, Phase { rpm, duration: 10.0 }], None).unwrap();
    w.add_tool(Tool::new(
        "paddle",
        paddle,
        Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule },
        MaterialId(1),
        3e-3,
    ));
    w
}

fn escaped(w: &World) -> usize {
    let pose = w.tools[1].motion.pose(w.time);
    w.particles
        .position
        .iter()
        .filter(|x| x.truncate().length() > VESSEL_R || x.z < 0.0 || x.z > VESSEL_H || inside_paddle(pose.to_body(**x)))
        .count()
}

#[test]
fn nothing_leaves_the_vessel_or_crosses_a_blade_at_400_rpm() {
    let mut w = stirred(400.0);
    let n = w.particles.len();
    assert!(n > 1000, "{n} particles");
    let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
    let mut pipe = Pipeline::new();
    let settle_steps = (SETTLE / params.dt) as u64;
    pipe.run(&mut w, &params, settle_steps).unwrap();
    assert_eq!(escaped(&w), 0);
    // Three revolutions at 400 rpm (0.15 s each), checked every 1000 steps.
    let steps = (0.45 / params.dt) as u64;
    let mut worst = 0;
    let mut max_ke = 0.0f64;
    for _ in 0..steps / 1000 {
        pipe.run(&mut w, &params, 1000).unwrap();
        worst = worst.max(escaped(&w));
        max_ke = max_ke.max(w.kinetic_energy());
    }
    eprintln!(
        "{n} particles, {:.2} revolutions, escaped or inside a blade: {worst}, peak KE {max_ke:.3e} J",
        w.tools[1].motion.pose(w.time).angle / std::f64::consts::TAU
    );
    assert_eq!(worst, 0);
    assert_eq!(w.particles.len(), n);
    assert!(max_ke > 1e-4, "the paddle really stirred the bed");
}

#[test]
fn stirrer_torque_opposes_rotation_and_grows_with_speed() {
    let mut drag = Vec::new();
    for rpm in [100.0, 400.0] {
        let mut w = stirred(rpm);
        let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
        let mut pipe = Pipeline::new();
        pipe.run(&mut w, &params, (SETTLE / params.dt) as u64).unwrap();
        let (mut torque, mut power, mut samples) = (0.0, 0.0, 0);
        for _ in 0..80 {
            pipe.run(&mut w, &params, 100).unwrap();
            torque += -w.tool_loads[1].axial_torque;
            power += w.tool_loads[1].power;
            samples += 1;
        }
        let (t, p) = (torque / samples as f64, power / samples as f64);
        eprintln!("{rpm} rpm: mean drag torque {t:.4e} N m, mean power {p:.4e} W");
        assert!(t > 0.0 && p > 0.0, "the bed resists the paddle at {rpm} rpm");
        drag.push(t);
    }
    assert!(drag[1] > drag[0], "torque grows with speed: {drag:?}");
}

/// The generated paper mixer: chamber, covers, outlet plate and the paddle (PA) at 400 rpm for
/// three revolutions. Every particle stays inside the vessel and outside the stirrer.
#[test]
fn generated_mixer_keeps_every_particle_at_400_rpm() {
    use granmix_tool::mixer;
    let r = 2.0e-3;
    let vessel_parts = [mixer::chamber(), mixer::bottom_cone(), mixer::outlet_plate(), mixer::top_cover()];
    let paddle = mixer::paddle();
    let margin = r + 1e-3;
    let probe_vessel: Vec<Tool> =
        vessel_parts.iter().map(|m| Tool::new("part", m.clone(), Motion::Fixed, MaterialId(1), margin)).collect();
    let inside_vessel = |x: DVec3| {
        let rmax = if x.z >= 0.0 {
            mixer::wall_radius(x.z)
        } else {
            mixer::OUTLET_RADIUS
                + (mixer::CHAMBER_BOTTOM_RADIUS - mixer::OUTLET_RADIUS) * (x.z + mixer::CONE_DEPTH) / mixer::CONE_DEPTH
        };
        x.truncate().length() < rmax && x.z > -mixer::CONE_DEPTH && x.z < mixer::CHAMBER_HEIGHT
    };
    // Fill: a lattice, keeping sites inside the vessel, clear of every wall and of the paddle.
    let mut particles = ParticleSet::new();
    let a = 2.0 * r + 0.4e-3;
    let probe_paddle = Tool::new("paddle", paddle.clone(), Motion::Fixed, MaterialId(1), margin);
    let mut buf = [granmix_tool::MeshContact::NONE; granmix_tool::MAX_CONTACTS_PER_TOOL];
    let pose = granmix_tool::Pose::IDENTITY;
    'fill: for k in 0..60 {
        for j in -30..=30 {
            for i in -30..=30 {
                let x = DVec3::new(i as f64 * a, j as f64 * a, -mixer::CONE_DEPTH + r + 0.5e-3 + k as f64 * a);
                let clear = inside_vessel(x)
                    && probe_vessel.iter().all(|t| t.contacts(x, r + 0.3e-3, &pose, &mut buf) == 0)
                    && probe_paddle.contacts(x, r + 0.3e-3, &pose, &mut buf) == 0
                    && paddle.winding_number(x) < 0.5;
                if clear {
                    particles.push(sphere(x, DVec3::ZERO, r, MATERIAL.density));
                    if particles.len() == 3000 {
                        break 'fill;
                    }
                }
            }
        }
    }
    let n = particles.len();
    let it = Interaction { restitution: 0.3, friction: 0.5, rolling_friction: 0.1, cohesion_energy_density: 0.0 };
    let mut w = World::new(particles, vec![], table(it), ContactLaw::paper());
    for m in vessel_parts {
        w.add_tool(Tool::new("vessel", m, Motion::Fixed, MaterialId(1), margin));
    }
    let settle = 0.06;
    let schedule =
        SpeedSchedule::phases(vec![Phase { rpm: 0.0, duration: settle }, Phase { rpm: 400.0, duration: 10.0 }], None)
            .unwrap();
    w.add_tool(Tool::new(
        "paddle",
        paddle.clone(),
        Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule },
        MaterialId(1),
        margin,
    ));
    let params = StepParams::from_rayleigh(&w.particles, &w.materials, 0.2);
    let mut pipe = Pipeline::new();
    pipe.run(&mut w, &params, (settle / params.dt) as u64).unwrap();
    let outside = |w: &World| {
        let pose = w.tools[4].motion.pose(w.time);
        w.particles
            .position
            .iter()
            .filter(|x| !inside_vessel(**x) || paddle.winding_number(pose.to_body(**x)) > 0.5)
            .count()
    };
    let mut worst = outside(&w);
    let steps = (0.45 / params.dt) as u64;
    for _ in 0..steps / 2000 {
        pipe.run(&mut w, &params, 2000).unwrap();
        worst = worst.max(outside(&w));
    }
    let revs = w.tools[4].motion.pose(w.time).angle / std::f64::consts::TAU;
    eprintln!("generated mixer: {n} particles, {revs:.2} revolutions at 400 rpm, outside the vessel or inside the paddle: {worst}");
    assert!(n >= 2000, "{n}");
    assert!(revs > 2.8);
    assert_eq!(worst, 0);
    assert!(w.tool_loads[4].power > 0.0);
}

/// A step looks only at the triangles kept near each particle since the last list build. Those
/// lists must hold every triangle a particle can touch before the next build: kept lists and
/// lists built afresh at every step give the same run, bit for bit.
#[test]
fn kept_candidate_lists_give_the_contacts_of_fresh_ones_bit_for_bit() {
    let spinning = |w: &mut World| {
        let (origin, axis) = w.tools[1].motion.axis();
        w.tools[1].motion = Motion::Rotation { origin, axis, schedule: SpeedSchedule::constant(400.0) };
    };
    let mut kept = stirred(400.0);
    spinning(&mut kept);
    let mut fresh = kept.clone();
    let params = StepParams::from_rayleigh(&kept.particles, &kept.materials, 0.2);
    let steps = 1500;
    let mut pipe = Pipeline::new();
    pipe.run(&mut kept, &params, steps).unwrap();
    let mut pipe_fresh = Pipeline::new();
    for _ in 0..steps {
        fresh.contacts.mesh_candidates.invalidate();
        pipe_fresh.run(&mut fresh, &params, 1).unwrap();
    }
    let (t, tf) = (pipe.timers, pipe_fresh.timers);
    eprintln!(
        "{} particles, {steps} steps: {} neighbour rebuilds, {} list builds kept, {} fresh; paddle contacts {}",
        kept.particles.len(),
        t.rebuilds,
        t.mesh_list_builds,
        tf.mesh_list_builds,
        kept.tool_loads[1].contacts
    );
    assert!(t.mesh_list_builds < steps / 4, "the lists were kept between builds");
    assert!(tf.mesh_list_builds >= steps, "fresh lists at every step");
    assert!(kept.tool_loads[0].contacts > 100 && kept.tool_loads[1].contacts > 10, "{:?}", kept.tool_loads);
    assert_eq!(kept.particles.position, fresh.particles.position);
    assert_eq!(kept.particles.velocity, fresh.particles.velocity);
    assert_eq!(kept.particles.omega, fresh.particles.omega);
    assert_eq!(kept.tool_loads, fresh.tool_loads);
    assert_eq!(kept.contacts.mesh_slots, fresh.contacts.mesh_slots);
}

/// Particles at rest, without gravity, in the path of a turning blade: nothing moves them until
/// the blade comes, so no neighbour rebuild renews the lists and the tool's own motion must.
#[test]
fn a_turning_blade_renews_the_lists_of_particles_at_rest() {
    let mut particles = ParticleSet::new();
    // Clear of the blades (along x at t = 0), which turn towards them.
    for k in 0..16 {
        let a = 0.45 + (k % 8) as f64 * 0.3 + if k < 8 { 0.0 } else { std::f64::consts::PI };
        for rho in [0.012, 0.018] {
            let x = DVec3::new(rho * a.cos(), rho * a.sin(), 0.5 * (BLADE_Z.0 + BLADE_Z.1));
            particles.push(sphere(x, DVec3::ZERO, R, MATERIAL.density));
        }
    }
    let it = Interaction { restitution: 0.3, friction: 0.5, rolling_friction: 0.1, cohesion_energy_density: 0.0 };
    let mut kept = World::new(particles, vec![], table(it), ContactLaw::paper());
    kept.gravity = DVec3::ZERO;
    let vessel = shapes::cylinder_vessel(VESSEL_R, VESSEL_H, 48, true, true);
    kept.add_tool(Tool::new("vessel", vessel, Motion::Fixed, MaterialId(1), 3e-3));
    let paddle = shapes::paddle(TIP, BLADE_T, BLADE_Z.0, BLADE_Z.1, SHAFT, VESSEL_H - 1e-4);
    let spin = Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule: SpeedSchedule::constant(400.0) };
    kept.add_tool(Tool::new("paddle", paddle, spin, MaterialId(1), 3e-3));
    let mut fresh = kept.clone();
    let params = StepParams::from_rayleigh(&kept.particles, &kept.materials, 0.2);
    // A fifth of a turn: the blades reach the first particles after a fourteenth.
    let steps = (0.2 * 0.15 / params.dt) as u64 / 10 * 10;
    let mut pipe = Pipeline::new();
    let mut most = 0;
    for _ in 0..steps / 10 {
        pipe.run(&mut kept, &params, 10).unwrap();
        most = most.max(kept.tool_loads[1].contacts);
    }
    let mut pipe_fresh = Pipeline::new();
    for _ in 0..steps {
        fresh.contacts.mesh_candidates.invalidate();
        pipe_fresh.run(&mut fresh, &params, 1).unwrap();
    }
    let t = pipe.timers;
    eprintln!(
        "{steps} steps: {} neighbour rebuilds, {} list builds; most blade contacts {most}",
        t.rebuilds, t.mesh_list_builds
    );
    assert!(most > 0, "the blade reached the particles");
    assert!(t.mesh_list_builds > t.rebuilds + 5, "the blade's motion renewed the lists");
    assert_eq!(kept.particles.position, fresh.particles.position);
    assert_eq!(kept.particles.velocity, fresh.particles.velocity);
    assert_eq!(kept.tool_loads, fresh.tool_loads);
}
