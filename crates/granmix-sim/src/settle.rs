//! The reference "settle" case (LIGGGHTS case A): monodisperse 4 mm spheres dropped from a
//! closed-form body-centred lattice into an open box of plane walls.
//!
//! The lattice is the one of the peer inputs: square spacing `a = 4.4 mm`, `n × n` sites per
//! layer, 32 layers, layer `k` at `z = 2.05 mm + 2.75 mm k`, even layers at `(i + ½) a`, odd
//! layers at `(i + 1) a`; walls `x = 0, L`, `y = 0, L`, `z = 0` with `L = (n + ½) a`. Material:
//! `E = 26 MPa`, `ν = 0.3`, `ρ = 1536 kg/m³`, `e = 0.17`, `μ = 0.6` (particle–particle) and
//! `0.4` (particle–wall), `μ_r = 0.2`, `k_c = 4000 J/m³`, `Δt = 10 µs`, skin 1 mm.
//!
//! [`settle_case`] builds exactly that; [`SettleCase`] is the same builder with every choice a
//! field: the bed as [`Band`]s of [`Species`] (diameter, density, material), the [`Lattice`]
//! (scaled to other diameters by [`Lattice::for_diameter`]), the materials and the law.
//! [`bed_packing_fraction`] takes the solid volume from the particles' radii, whatever their sizes.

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

/// One particle species of a built bed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Species {
    /// Sphere diameter [m].
    pub diameter: f64,
    /// Particle density [kg/m³].
    pub density: f64,
    /// Material (an index into the world's material table).
    pub material: MaterialId,
}

impl Species {
    /// The reference species: 4 mm spheres of 1536 kg/m³, material 0.
    pub const REFERENCE: Species = Species { diameter: DIAMETER, density: 1536.0, material: MaterialId(0) };
}

/// A band of a layered fill: `count` particles of one species, placed on the next free lattice
/// sites (bottom-up, row by row).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// The species.
    pub species: Species,
    /// Number of particles.
    pub count: usize,
}

/// The peers' body-centred lattice: square spacing `spacing` in each layer, layers
/// `layer_height` apart, the lowest layer's centres `floor_gap` above the floor plus the
/// largest radius; even layers shifted by half a spacing against odd ones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Horizontal site spacing `a` [m].
    pub spacing: f64,
    /// Vertical layer spacing [m].
    pub layer_height: f64,
    /// Clearance of the lowest spheres above the floor [m].
    pub floor_gap: f64,
}

impl Lattice {
    /// The reference lattice for 4 mm spheres: `a = 4.4 mm`, layers 2.75 mm apart, 0.05 mm
    /// above the floor.
    pub const REFERENCE: Lattice = Lattice { spacing: SPACING, layer_height: LAYER_HEIGHT, floor_gap: 0.05e-3 };

    /// The reference lattice scaled to spheres of `diameter` [m] (the largest of the bed), so
    /// that neighbours in one layer and between layers do not overlap; for 4 mm it is
    /// [`Lattice::REFERENCE`] exactly.
    pub fn for_diameter(diameter: f64) -> Lattice {
        let s = diameter / DIAMETER;
        let r = Lattice::REFERENCE;
        Lattice { spacing: r.spacing * s, layer_height: r.layer_height * s, floor_gap: r.floor_gap * s }
    }

    /// Height of layer `k`'s centres [m] for spheres of largest radius `radius` [m].
    pub fn layer_z(&self, k: usize, radius: f64) -> f64 {
        radius + self.floor_gap + k as f64 * self.layer_height
    }
}

/// Largest radius of the bands [m] (0 when there are none).
pub fn largest_radius(bands: &[Band]) -> f64 {
    bands.iter().map(|b| b.species.diameter / 2.0).fold(0.0, f64::max)
}

/// The particles of `bands` at the given sites, in order: band 0 takes the first `count` sites.
/// Stops at the end of `sites` if the bands ask for more.
pub fn band_particles(bands: &[Band], sites: &[DVec3]) -> ParticleSet {
    let mut particles = ParticleSet::new();
    let mut site = sites.iter();
    for b in bands {
        for position in site.by_ref().take(b.count) {
            particles.push(ParticleInit {
                position: *position,
                velocity: DVec3::ZERO,
                omega: DVec3::ZERO,
                radius: b.species.diameter / 2.0,
                density: b.species.density,
                material: b.species.material,
            });
        }
    }
    particles
}

/// A settle case in an open box of plane walls: the bed, lattice, materials and contact law.
///
/// [`SettleCase::reference`] is LIGGGHTS case A; change the bands (species and counts), the
/// lattice and the materials for beds of other sizes, densities and materials:
///
/// ```
/// use granmix_contact::MaterialId;
/// use granmix_sim::settle::{Band, Lattice, SettleCase, Species};
/// use granmix_sim::Pipeline;
/// let mut case = SettleCase::reference(6, false);
/// let fine = Species { diameter: 3.0e-3, density: 1536.0, material: MaterialId(0) };
/// let coarse = Species { diameter: 5.0e-3, density: 1200.0, material: MaterialId(0) };
/// case.bands = vec![Band { species: coarse, count: 72 }, Band { species: fine, count: 72 }];
/// case.lattice = Lattice::for_diameter(5.0e-3);
/// let (mut world, params) = case.build();
/// assert_eq!(world.particles.len(), 144);
/// Pipeline::new().run(&mut world, &params, 100).unwrap();
/// let phi = case.packing_fraction(&world);
/// assert!(phi > 0.0 && phi < 1.0);
/// ```
#[derive(Debug, Clone)]
pub struct SettleCase {
    /// Lattice sites per row and column; the box side is `(n + ½) a`.
    pub sites_per_row: usize,
    /// The bed, bottom-up.
    pub bands: Vec<Band>,
    /// Where the particles start.
    pub lattice: Lattice,
    /// Material table (particles and walls).
    pub materials: PairTable,
    /// Material of the walls.
    pub wall_material: MaterialId,
    /// Contact law.
    pub law: ContactLaw,
    /// Time step [s].
    pub dt: f64,
    /// Verlet skin [m].
    pub skin: f64,
}

impl SettleCase {
    /// LIGGGHTS case A with `n` sites per row: `32 n²` reference spheres (`n = 25`: 20,000;
    /// `n = 50`: 80,000), the reference materials, cohesion (SJKR) on or off, `Δt = 10 µs`,
    /// skin 1 mm.
    pub fn reference(n: usize, cohesion: bool) -> Self {
        let mut law = ContactLaw::paper();
        if !cohesion {
            law.cohesion = CohesionModel::Off;
        }
        Self {
            sites_per_row: n,
            bands: vec![Band { species: Species::REFERENCE, count: LAYERS * n * n }],
            lattice: Lattice::REFERENCE,
            materials: reference_materials(cohesion),
            wall_material: MaterialId(1),
            law,
            dt: 1.0e-5,
            skin: 1.0e-3,
        }
    }

    /// Box side `L = (n + ½) a` [m].
    pub fn box_side(&self) -> f64 {
        (self.sites_per_row as f64 + 0.5) * self.lattice.spacing
    }

    /// The lattice sites the bands fill, bottom-up, layer by layer, row by row.
    pub fn sites(&self) -> Vec<DVec3> {
        let (n, a) = (self.sites_per_row, self.lattice.spacing);
        let total: usize = self.bands.iter().map(|b| b.count).sum();
        let r = largest_radius(&self.bands);
        let mut sites = Vec::with_capacity(total);
        let mut k = 0;
        while sites.len() < total && n > 0 {
            let off = if k % 2 == 0 { 0.5 } else { 1.0 };
            let z = self.lattice.layer_z(k, r);
            for j in 0..n {
                for i in 0..n {
                    sites.push(DVec3::new((i as f64 + off) * a, (j as f64 + off) * a, z));
                }
            }
            k += 1;
        }
        sites.truncate(total);
        sites
    }

    /// The world (particles on the lattice at rest, walls `x = 0, L`, `y = 0, L`, `z = 0`) and
    /// the step parameters.
    pub fn build(&self) -> (World, StepParams) {
        let particles = band_particles(&self.bands, &self.sites());
        let l = self.box_side();
        let planes = PlaneWall::box_walls(DVec3::ZERO, DVec3::new(l, l, 1.0), false, self.wall_material);
        let world = World::new(particles, planes, self.materials.clone(), self.law);
        (world, StepParams::new(self.dt, self.skin))
    }

    /// Packing fraction of the bed in this case's box: [`bed_packing_fraction`] over the box
    /// floor `L²`.
    pub fn packing_fraction(&self, world: &World) -> f64 {
        let l = self.box_side();
        bed_packing_fraction(world, l * l)
    }
}

/// Builds the reference case with `n` sites per row (`n = 25`: 20,000 spheres; `n = 50`:
/// 80,000): [`SettleCase::reference`] built.
pub fn settle_case(n: usize, cohesion: bool) -> (World, StepParams) {
    SettleCase::reference(n, cohesion).build()
}

/// Packing fraction [-] of a bed resting on a floor of area `floor_area` [m²], as the peer
/// defines it: the particles' own volume `Σ (4/3) π rᵢ³` (from their radii) divided by the bed
/// volume `floor_area · 2 <z>`, the bed height taken as twice the mean centre height.
pub fn bed_packing_fraction(world: &World, floor_area: f64) -> f64 {
    let solid: f64 = world.particles.radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    solid / (floor_area * 2.0 * world.mean_height())
}

/// Packing fraction [-] of the reference box with `n` sites per row (side [`box_side`]`(n)`):
/// [`bed_packing_fraction`] over `L²`, the solid volume from the particles' radii.
pub fn packing_fraction(world: &World, n: usize) -> f64 {
    let l = box_side(n);
    bed_packing_fraction(world, l * l)
}
