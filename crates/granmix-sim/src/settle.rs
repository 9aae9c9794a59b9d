//! The reference "settle" case (LIGGGHTS case A): monodisperse 4 mm spheres dropped from a
//! closed-form body-centred lattice into an open box of plane walls.
//!
//! The lattice is the one of the peer inputs: square spacing `a = 4.4 mm`, `n × n` sites per
//! layer, 32 layers, layer `k` at `z = 2.05 mm + 2.75 mm k`, even layers at `(i + ½) a`, odd
//! layers at `(i + 1) a`; walls `x = 0, L`, `y = 0, L`, `z = 0` with `L = (n + ½) a`. Material:
//! `E = 26 MPa`, `ν = 0.3`, `ρ = 1536 kg/m³`, `e = 0.17`, `μ = 0.6` (particle–particle) and
//! `0.4` (particle–wall), `μ_r = 0.2`, `k_c = 4000 J/m³`, `Δt = 10 µs`, skin 1 mm.

use crate::{ParticleInit, ParticleSet, PlaneWall, StepParams, World};
use glam::DVec3;
use granmix_contact::{
    cohesion::CohesionModel, ContactLaw, Interaction, Material, MaterialId, PairTable, PairTableBuilder,
};

/// Sphere diameter [m].
pub const DIAMETER: f64 = 4.0e-3;
/// Horizontal lattice spacing [m].
pub const SPACING: f64 = 4.4e-3;
/// Vertical layer spacing [m].
pub const LAYER_HEIGHT: f64 = 2.75e-3;
/// Number of layers.
pub const LAYERS: usize = 32;

/// Box side `L = (n + ½) a` [m] for `n` sites per row.
pub fn box_side(n: usize) -> f64 {
    (n as f64 + 0.5) * SPACING
}

/// Material table of the reference cases: 0 = particles, 1 = walls (same elastic properties).
pub fn reference_materials(cohesion: bool) -> PairTable {
    let particle = MaterialId(0);
    let wall = MaterialId(1);
    let mat = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 };
    let kc = if cohesion { 4000.0 } else { 0.0 };
    let pp = Interaction { restitution: 0.17, friction: 0.6, rolling_friction: 0.2, cohesion_energy_density: kc };
    let pw = Interaction { friction: 0.4, ..pp };
    PairTableBuilder::new(vec![mat, mat])
        .pair(particle, particle, pp)
        .pair(particle, wall, pw)
        .pair(wall, wall, pw)
        .build()
        .expect("reference material is valid")
}

/// Builds the case with `n` sites per row (`n = 25`: 20,000 spheres; `n = 50`: 80,000).
pub fn settle_case(n: usize, cohesion: bool) -> (World, StepParams) {
    let particle = MaterialId(0);
    let wall = MaterialId(1);
    let table = reference_materials(cohesion);
    let mut particles = ParticleSet::new();
    for k in 0..LAYERS {
        let off = if k % 2 == 0 { 0.5 } else { 1.0 };
        let z = DIAMETER / 2.0 + 0.05e-3 + k as f64 * LAYER_HEIGHT;
        for j in 0..n {
            for i in 0..n {
                particles.push(ParticleInit {
                    position: DVec3::new((i as f64 + off) * SPACING, (j as f64 + off) * SPACING, z),
                    velocity: DVec3::ZERO,
                    omega: DVec3::ZERO,
                    radius: DIAMETER / 2.0,
                    density: 1536.0,
                    material: particle,
                });
            }
        }
    }
    let l = box_side(n);
    let planes = PlaneWall::box_walls(DVec3::ZERO, DVec3::new(l, l, 1.0), false, wall);
    let mut law = ContactLaw::paper();
    if !cohesion {
        law.cohesion = CohesionModel::Off;
    }
    let world = World::new(particles, planes, table, law);
    (world, StepParams::new(1.0e-5, 1.0e-3))
}

/// Packing fraction as the peer defines it: `N (π/6) d³ / (L² · 2 <z>)`.
pub fn packing_fraction(world: &World, n: usize) -> f64 {
    let l = box_side(n);
    world.particles.len() as f64 * std::f64::consts::PI / 6.0 * DIAMETER.powi(3) / (l * l * 2.0 * world.mean_height())
}
