//! The reference stirred case (LIGGGHTS case B): 20,000 spheres of 4 mm in an STL cylinder
//! (R = 60 mm, H = 120 mm, with a lid) stirred by a two-blade STL paddle at 400 rpm.
//!
//! The fill is the peer's closed-form lattice: layers as in the settle case but centred on the
//! axis, sites kept if they clear the cylinder wall (`ρ ≤ R_cyl − r − 0.1 mm`) and the paddle (by
//! `r + 0.3 mm`), filled bottom-up. The bed settles with the paddle at rest, then the paddle turns.

use crate::io::stl::{load_part, LengthUnit, PartRequirements, StlError};
use crate::sim::{settle, ParticleInit, ParticleSet, StepParams, World};
use crate::tool::{Motion, Phase, Sidedness, SpeedSchedule, Tool};
use glam::DVec3;
use granmix_contact::{ContactLaw, MaterialId};
use std::path::Path;

/// Cylinder radius [m].
pub const CYLINDER_RADIUS: f64 = 0.060;
/// Blade half-span [m].
pub const BLADE_X: f64 = 0.050;
/// Blade half-thickness [m].
pub const BLADE_T: f64 = 0.003;
/// Blade bottom and top [m].
pub const BLADE_Z: (f64, f64) = (0.008, 0.028);
/// Shaft half-width [m].
pub const SHAFT_H: f64 = 0.004;
/// Number of spheres.
pub const PARTICLES: usize = 20_000;

fn clear_of_paddle(x: f64, y: f64, z: f64, c: f64) -> bool {
    let blade = x.abs() < BLADE_X + c && y.abs() < BLADE_T + c && BLADE_Z.0 - c < z && z < BLADE_Z.1 + c;
    let shaft = x.abs() < SHAFT_H + c && y.abs() < SHAFT_H + c && z > BLADE_Z.0 - c;
    !(blade || shaft)
}

/// Initial centres of the stirred case [m].
pub fn lattice() -> Vec<DVec3> {
    let r = settle::DIAMETER / 2.0;
    let a = settle::SPACING;
    let rmax = CYLINDER_RADIUS - r - 0.1e-3;
    let m = (rmax / a) as i64 + 2;
    let mut pts = Vec::with_capacity(PARTICLES);
    let mut k = 0;
    while pts.len() < PARTICLES {
        let off = if k % 2 == 0 { 0.0 } else { 0.5 };
        let z = r + 0.05e-3 + k as f64 * settle::LAYER_HEIGHT;
        'rows: for j in -m..=m {
            for i in -m..=m {
                let (x, y) = ((i as f64 + off) * a, (j as f64 + off) * a);
                if x.hypot(y) <= rmax && clear_of_paddle(x, y, z, r + 0.3e-3) {
                    pts.push(DVec3::new(x, y, z));
                    if pts.len() == PARTICLES {
                        break 'rows;
                    }
                }
            }
        }
        k += 1;
    }
    pts
}

/// Builds the case from the folder holding `container.stl`, `paddle.stl` and `lid.stl` (metres):
/// the paddle rests for `settle_steps` steps, then turns at `rpm`.
pub fn stir_case(mesh_dir: &Path, settle_steps: u64, rpm: f64) -> Result<(World, StepParams), StlError> {
    let open = PartRequirements { closed: false };
    let part = |name: &str| load_part(&mesh_dir.join(name), LengthUnit::M, open).map(|p| p.mesh);
    let mut particles = ParticleSet::new();
    for x in lattice() {
        particles.push(ParticleInit {
            position: x,
            velocity: DVec3::ZERO,
            omega: DVec3::ZERO,
            radius: settle::DIAMETER / 2.0,
            density: 1536.0,
            material: MaterialId(0),
        });
    }
    let mut world = World::new(particles, vec![], settle::reference_materials(true), ContactLaw::paper());
    let params = StepParams::new(1.0e-5, 1.0e-3);
    let margin = settle::DIAMETER / 2.0 + params.skin;
    // The peer's meshes are two-sided (their container normals point outwards).
    world.add_tool(
        Tool::new("container", part("container.stl")?, Motion::Fixed, 1, margin).with_sidedness(Sidedness::TwoSided),
    );
    world.add_tool(Tool::new("lid", part("lid.stl")?, Motion::Fixed, 1, margin).with_sidedness(Sidedness::TwoSided));
    let start = (settle_steps as f64 + 0.5) * params.dt;
    let schedule = SpeedSchedule::phases(vec![Phase { rpm: 0.0, duration: start }, Phase { rpm, duration: 1e9 }], None)
        .expect("a valid schedule");
    let motion = Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule };
    world.add_tool(Tool::new("paddle", part("paddle.stl")?, motion, 1, margin).with_sidedness(Sidedness::TwoSided));
    Ok((world, params))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_is_the_peer_fill() {
        let pts = lattice();
        assert_eq!(pts.len(), PARTICLES);
        let r = settle::DIAMETER / 2.0;
        for p in &pts {
            assert!(p.truncate().length() <= CYLINDER_RADIUS - r - 0.1e-3 + 1e-12);
            assert!(clear_of_paddle(p.x, p.y, p.z, r));
        }
        let top = pts.iter().map(|p| p.z).fold(0.0, f64::max);
        assert!(top > 0.05 && top < 0.12, "top {top}");
    }
}
