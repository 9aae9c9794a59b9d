//! The reference stirred case (LIGGGHTS case B): 20,000 spheres of 4 mm in an STL cylinder
//! (R = 60 mm, H = 120 mm, with a lid) stirred by a two-blade STL paddle at 400 rpm.
//!
//! The fill is the peer's closed-form lattice: layers as in the settle case but centred on the
//! axis, sites kept if they clear the cylinder wall (`ρ ≤ R_cyl − r − 0.1 mm`) and the paddle (by
//! `r + 0.3 mm`), filled bottom-up. The bed settles with the paddle at rest, then the paddle turns.
//!
//! [`stir_case_with`] builds exactly that; [`StirCase`] is the same builder with the bed (species
//! and counts), lattice, materials and paddle start as fields.

use crate::io::stl::{load_part, LengthUnit, PartRequirements, StlError};
use crate::sim::settle::{self, band_particles, largest_radius, Band, Lattice};
use crate::sim::{StepParams, World};
use crate::tool::{Motion, Phase, Sidedness, SpeedSchedule, Tool, TriMesh};
use glam::DVec3;
use granmix_contact::{ContactLaw, MaterialId, PairTable};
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

/// Initial centres of the stirred case [m]: [`lattice_sites`] of the reference spheres.
pub fn lattice() -> Vec<DVec3> {
    lattice_sites(PARTICLES, settle::DIAMETER / 2.0, &Lattice::REFERENCE)
}

/// The first `count` sites of the peer's fill for spheres of largest radius `radius` [m] on
/// `lattice`, centred on the axis: sites clear of the cylinder wall (`ρ ≤ R_cyl − r − 0.1 mm`)
/// and of the paddle (by `r + 0.3 mm`), bottom-up, layer by layer, row by row [m].
pub fn lattice_sites(count: usize, radius: f64, lattice: &Lattice) -> Vec<DVec3> {
    let r = radius;
    let a = lattice.spacing;
    let rmax = CYLINDER_RADIUS - r - 0.1e-3;
    let m = (rmax / a) as i64 + 2;
    let mut pts = Vec::with_capacity(count);
    let mut k = 0;
    while pts.len() < count {
        let off = if k % 2 == 0 { 0.0 } else { 0.5 };
        let z = lattice.layer_z(k, r);
        'rows: for j in -m..=m {
            for i in -m..=m {
                let (x, y) = ((i as f64 + off) * a, (j as f64 + off) * a);
                if x.hypot(y) <= rmax && clear_of_paddle(x, y, z, r + 0.3e-3) {
                    pts.push(DVec3::new(x, y, z));
                    if pts.len() == count {
                        break 'rows;
                    }
                }
            }
        }
        k += 1;
    }
    pts
}

/// The three meshes of the stirred case.
#[derive(Debug, Clone)]
pub struct StirMeshes {
    /// Cylinder side and bottom.
    pub container: TriMesh,
    /// Flat lid at the rim.
    pub lid: TriMesh,
    /// Blade box and shaft.
    pub paddle: TriMesh,
}

/// Reads the meshes from the folder holding `container.stl`, `paddle.stl` and `lid.stl` (metres).
pub fn read_meshes(mesh_dir: &Path) -> Result<StirMeshes, StlError> {
    let open = PartRequirements { closed: false };
    let part = |name: &str| load_part(&mesh_dir.join(name), LengthUnit::M, open).map(|p| p.mesh);
    Ok(StirMeshes { container: part("container.stl")?, lid: part("lid.stl")?, paddle: part("paddle.stl")? })
}

/// The same meshes built in code, triangle for triangle as the peer's generator writes them:
/// 72 facets around, the side in four rings, disks as a 12-gon fan inside an annulus of quads.
pub fn reference_meshes() -> StirMeshes {
    use std::f64::consts::TAU;
    const N_SEG: usize = 72;
    const HEIGHT: f64 = 0.120;
    let ring: Vec<(f64, f64)> = (0..N_SEG)
        .map(|s| {
            (
                CYLINDER_RADIUS * (TAU * s as f64 / N_SEG as f64).cos(),
                CYLINDER_RADIUS * (TAU * s as f64 / N_SEG as f64).sin(),
            )
        })
        .collect();
    let v = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    let disk = |z: f64| {
        let mut t = Vec::new();
        let (inner_n, rin) = (12usize, 0.5 * CYLINDER_RADIUS);
        let inner: Vec<(f64, f64)> = (0..inner_n)
            .map(|s| (rin * (TAU * s as f64 / inner_n as f64).cos(), rin * (TAU * s as f64 / inner_n as f64).sin()))
            .collect();
        for s in 0..inner_n {
            let (a, b) = (inner[s], inner[(s + 1) % inner_n]);
            t.push([v(0.0, 0.0, z), v(b.0, b.1, z), v(a.0, a.1, z)]);
        }
        let per = N_SEG / inner_n;
        for s in 0..inner_n {
            let (a, b) = (inner[s], inner[(s + 1) % inner_n]);
            for q in 0..per {
                let (o0, o1) = (ring[s * per + q], ring[(s * per + q + 1) % N_SEG]);
                let (f0, f1) = (q as f64 / per as f64, (q + 1) as f64 / per as f64);
                let i0 = (a.0 + (b.0 - a.0) * f0, a.1 + (b.1 - a.1) * f0);
                let i1 = (a.0 + (b.0 - a.0) * f1, a.1 + (b.1 - a.1) * f1);
                t.push([v(i0.0, i0.1, z), v(o1.0, o1.1, z), v(o0.0, o0.1, z)]);
                t.push([v(i0.0, i0.1, z), v(i1.0, i1.1, z), v(o1.0, o1.1, z)]);
            }
        }
        t
    };
    let mut side = Vec::new();
    for s in 0..N_SEG {
        let ((x0, y0), (x1, y1)) = (ring[s], ring[(s + 1) % N_SEG]);
        for q in 0..4 {
            let (za, zb) = (HEIGHT * q as f64 / 4.0, HEIGHT * (q + 1) as f64 / 4.0);
            side.push([v(x0, y0, za), v(x1, y1, za), v(x1, y1, zb)]);
            side.push([v(x0, y0, za), v(x1, y1, zb), v(x0, y0, zb)]);
        }
    }
    side.extend(disk(0.0));
    let boxed = |x: (f64, f64), y: (f64, f64), z: (f64, f64), skip_bottom: bool| {
        let p: Vec<DVec3> = [z.0, z.1]
            .iter()
            .flat_map(|&zz| {
                [y.0, y.1].into_iter().flat_map(move |yy| [x.0, x.1].into_iter().map(move |xx| v(xx, yy, zz)))
            })
            .collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let mut t = Vec::new();
        for q in quads.iter().skip(usize::from(skip_bottom)) {
            t.push([p[q[0]], p[q[1]], p[q[2]]]);
            t.push([p[q[0]], p[q[2]], p[q[3]]]);
        }
        t
    };
    let mut paddle = boxed((-BLADE_X, BLADE_X), (-BLADE_T, BLADE_T), BLADE_Z, false);
    paddle.extend(boxed((-SHAFT_H, SHAFT_H), (-SHAFT_H, SHAFT_H), (BLADE_Z.1, HEIGHT), true));
    let weld = 1e-9;
    StirMeshes {
        container: TriMesh::from_triangle_soup(&side, weld),
        lid: TriMesh::from_triangle_soup(&disk(HEIGHT), weld),
        paddle: TriMesh::from_triangle_soup(&paddle, weld),
    }
}

/// Builds the case from the folder holding `container.stl`, `paddle.stl` and `lid.stl` (metres):
/// the paddle rests for `settle_steps` steps, then turns at `rpm`.
pub fn stir_case(mesh_dir: &Path, settle_steps: u64, rpm: f64) -> Result<(World, StepParams), StlError> {
    Ok(stir_case_with(read_meshes(mesh_dir)?, settle_steps, rpm))
}

/// Builds the case from meshes in memory: [`StirCase::reference`] built.
pub fn stir_case_with(meshes: StirMeshes, settle_steps: u64, rpm: f64) -> (World, StepParams) {
    StirCase::reference(meshes, settle_steps, rpm).build()
}

/// Rotation about the cylinder axis (`z` through the origin) at a constant `rpm`, from `t = 0`:
/// the paddle's motion, to start with `World::start_motion` after a settle.
pub fn paddle_rotation(rpm: f64) -> Motion {
    Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule: SpeedSchedule::constant(rpm) }
}

/// The stirred case with every choice a field: the meshes, the bed ([`Band`]s of
/// [`settle::Species`], filled bottom-up on the lattice), the materials, when and how fast the
/// paddle turns.
///
/// [`StirCase::reference`] is LIGGGHTS case B. A two-species bed of other sizes, with the
/// paddle started when the bed has settled:
///
/// ```
/// use granmix::contact::MaterialId;
/// use granmix::sim::settle::{Band, Lattice, Species};
/// use granmix::sim::Pipeline;
/// use granmix::stir::{paddle_rotation, reference_meshes, StirCase};
/// let mut case = StirCase::reference(reference_meshes(), 0, 400.0);
/// let big = Species { diameter: 5.0e-3, density: 1536.0, material: MaterialId(0) };
/// let small = Species { diameter: 4.0e-3, density: 1200.0, material: MaterialId(0) };
/// case.bands = vec![Band { species: big, count: 300 }, Band { species: small, count: 300 }];
/// case.lattice = Lattice::for_diameter(5.0e-3);
/// case.settle_steps = None; // the paddle is built at rest
/// let (mut world, params) = case.build();
/// let mut pipe = Pipeline::new();
/// pipe.run(&mut world, &params, 200).unwrap();
/// let paddle = world.tool_id("paddle").unwrap();
/// world.start_motion(paddle, paddle_rotation(case.rpm)).unwrap();
/// pipe.run(&mut world, &params, 200).unwrap();
/// let turned = world.tools[paddle.0 as usize].motion.pose(world.time).angle;
/// assert!((turned - 400.0 / 60.0 * std::f64::consts::TAU * 200.0 * params.dt).abs() < 1e-9);
/// assert!(world.tool_load("paddle").is_some());
/// ```
#[derive(Debug, Clone)]
pub struct StirCase {
    /// Cylinder, lid and paddle.
    pub meshes: StirMeshes,
    /// The bed, bottom-up.
    pub bands: Vec<Band>,
    /// Where the particles start (layers as in the settle case, centred on the axis).
    pub lattice: Lattice,
    /// Material table (particles and walls).
    pub materials: PairTable,
    /// Material of the cylinder, lid and paddle.
    pub wall_material: MaterialId,
    /// Contact law.
    pub law: ContactLaw,
    /// Steps the paddle rests before it turns; `None`: it is built fixed, to be started with
    /// `World::start_motion` (e.g. [`paddle_rotation`]) once the bed has settled.
    pub settle_steps: Option<u64>,
    /// Paddle speed [rpm].
    pub rpm: f64,
    /// Time step [s].
    pub dt: f64,
    /// Verlet skin [m].
    pub skin: f64,
}

impl StirCase {
    /// LIGGGHTS case B: [`PARTICLES`] reference spheres, the reference materials with cohesion,
    /// the paddle resting `settle_steps` steps and then turning at `rpm`, `Δt = 10 µs`, skin 1 mm.
    pub fn reference(meshes: StirMeshes, settle_steps: u64, rpm: f64) -> Self {
        Self {
            meshes,
            bands: vec![Band { species: settle::Species::REFERENCE, count: PARTICLES }],
            lattice: Lattice::REFERENCE,
            materials: settle::reference_materials(true),
            wall_material: MaterialId(1),
            law: ContactLaw::paper(),
            settle_steps: Some(settle_steps),
            rpm,
            dt: 1.0e-5,
            skin: 1.0e-3,
        }
    }

    /// The world (particles at rest on the lattice; the tools `container`, `lid` and `paddle`,
    /// two-sided as the peer's meshes need) and the step parameters.
    pub fn build(&self) -> (World, StepParams) {
        let r = largest_radius(&self.bands);
        let count = self.bands.iter().map(|b| b.count).sum();
        let particles = band_particles(&self.bands, &lattice_sites(count, r, &self.lattice));
        let mut world = World::new(particles, vec![], self.materials.clone(), self.law);
        world.domain = Some((DVec3::new(-0.065, -0.065, -0.005), DVec3::new(0.065, 0.065, 0.125)));
        let params = StepParams::new(self.dt, self.skin);
        let margin = r + params.skin;
        let wall = self.wall_material;
        let meshes = &self.meshes;
        // The peer's meshes are two-sided (their container normals point outwards).
        world.add_tool(
            Tool::new("container", meshes.container.clone(), Motion::Fixed, wall, margin)
                .with_sidedness(Sidedness::TwoSided),
        );
        world.add_tool(
            Tool::new("lid", meshes.lid.clone(), Motion::Fixed, wall, margin).with_sidedness(Sidedness::TwoSided),
        );
        let motion = match self.settle_steps {
            Some(steps) => {
                let start = (steps as f64 + 0.5) * params.dt;
                let phases = vec![Phase { rpm: 0.0, duration: start }, Phase { rpm: self.rpm, duration: 1e9 }];
                let schedule = SpeedSchedule::phases(phases, None).expect("a valid schedule");
                Motion::Rotation { origin: DVec3::ZERO, axis: DVec3::Z, schedule }
            }
            None => Motion::Fixed,
        };
        world.add_tool(
            Tool::new("paddle", meshes.paddle.clone(), motion, wall, margin).with_sidedness(Sidedness::TwoSided),
        );
        (world, params)
    }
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

    #[test]
    fn built_meshes_match_the_peer_triangle_counts() {
        let m = reference_meshes();
        assert_eq!(m.container.triangles.len(), 732);
        assert_eq!(m.lid.triangles.len(), 156);
        assert_eq!(m.paddle.triangles.len(), 22);
    }
}
