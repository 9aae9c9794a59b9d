//! A two-species bed from a LIGGGHTS data file, settled in the reference cylinder and stirred
//! by its paddle, through the library API alone:
//! `cargo run --release -p granmix --example liggghts_data_bed -- [DATA_FILE] [--stir-steps N]`.
//!
//! Without `DATA_FILE` the example first writes one itself (a layered lattice: 4 mm excipient,
//! atom type 1, below 3 mm API, type 2) to a temporary folder, so it runs standalone. Atom type
//! `k` becomes material `k − 1`; the walls are the last material. The bed settles with the
//! paddle at rest until its kinetic energy has dropped (a settle of a length known only at its
//! end), then the paddle is started at 400 rpm with `World::start_motion`. Per-species figures
//! and the API's thief-sample profile are printed, and the last state is written as a LIGGGHTS
//! dump.

use granmix::contact::{ContactLaw, Interaction, Material, MaterialId, PairTableBuilder};
use granmix::glam::DVec3;
use granmix::io::dump::{write_dump, DumpFrame};
use granmix::io::positions::{read_positions, write_data, Positions};
use granmix::sim::diagnostics::{slab_profile, species_stats};
use granmix::sim::settle::Lattice;
use granmix::sim::{ParticleInit, ParticleSet, Pipeline, StepParams, World};
use granmix::stir::{lattice_sites, paddle_rotation, reference_meshes};
use granmix::tool::{Motion, Sidedness, Tool};
use std::path::{Path, PathBuf};

/// Excipient and API of the generated file: (diameter [m], density [kg/m³], particles).
const SPECIES: [(f64, f64, usize); 2] = [(4.0e-3, 1536.0, 1500), (3.0e-3, 1200.0, 1500)];
/// Paddle speed [rpm].
const RPM: f64 = 400.0;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let stir_steps: u64 = args
        .iter()
        .position(|a| a == "--stir-steps")
        .map(|k| args[k + 1].parse().expect("--stir-steps takes a whole number"))
        .unwrap_or(6000);
    let dir = std::env::temp_dir().join(format!("granmix-liggghts-data-bed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("the temporary folder can be made");
    let data = match args.iter().find(|a| !a.starts_with("--") && a.parse::<u64>().is_err()) {
        Some(path) => PathBuf::from(path),
        None => write_layered_bed(&dir.join("bed.data")),
    };

    // The bed, read back from the data file.
    let bed = read_positions(&data).unwrap_or_else(|e| panic!("{e}"));
    let types = bed.species.iter().copied().max().unwrap_or(1).max(1) as u16;
    let radius = bed.radius.clone().expect("a granular data file gives diameters");
    let density = bed.density.clone().expect("a granular data file gives densities");
    let mut particles = ParticleSet::new();
    for k in 0..bed.len() {
        particles.push(ParticleInit {
            position: bed.position[k],
            velocity: DVec3::ZERO,
            omega: DVec3::ZERO,
            radius: radius[k],
            density: density[k],
            material: MaterialId(bed.species[k] as u16 - 1),
        });
    }
    println!("read {} particles of {types} atom types from {}", bed.len(), data.display());

    // Materials: one per atom type, then the walls; the reference case's properties.
    let wall = MaterialId(types);
    let solid = |rho: f64| Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: rho };
    let mut mats: Vec<Material> = (0..types).map(|_| solid(1536.0)).collect();
    mats.push(solid(7800.0));
    let pp = Interaction { restitution: 0.17, friction: 0.6, rolling_friction: 0.2, cohesion_energy_density: 0.0 };
    let pw = Interaction { friction: 0.4, ..pp };
    let mut table = PairTableBuilder::new(mats);
    for a in 0..=types {
        for b in a..=types {
            let is_wall = a == types || b == types;
            table = table.pair(MaterialId(a), MaterialId(b), if is_wall { pw } else { pp });
        }
    }
    let table = table.build().expect("the materials are valid");
    let mut world = World::new(particles, vec![], table, ContactLaw::paper());
    world.domain = Some((DVec3::new(-0.065, -0.065, -0.005), DVec3::new(0.065, 0.065, 0.125)));
    let params = StepParams::new(1.0e-5, 1.0e-3);
    Pipeline::new().check(&world, &params).unwrap_or_else(|e| panic!("{e}"));

    // The reference cylinder, lid and paddle; the peer's meshes have outward normals, hence
    // two-sided contacts (`facing_fraction` tells: 0 seen from inside).
    let meshes = reference_meshes();
    let inside = DVec3::new(0.03, 0.0, 0.05);
    println!("container normals facing the bed: {:.0} %", 100.0 * meshes.container.facing_fraction(inside));
    let margin = radius.iter().copied().fold(0.0, f64::max) + params.skin;
    let two = Sidedness::TwoSided;
    world.add_tool(Tool::new("container", meshes.container, Motion::Fixed, wall, margin).with_sidedness(two));
    world.add_tool(Tool::new("lid", meshes.lid, Motion::Fixed, wall, margin).with_sidedness(two));
    let paddle = world.add_tool(Tool::new("paddle", meshes.paddle, Motion::Fixed, wall, margin).with_sidedness(two));

    // Settle until the bed is nearly at rest, however long that takes.
    let mut pipe = Pipeline::new();
    let t = std::time::Instant::now();
    let per_particle = |w: &World| w.kinetic_energy() / w.particles.len() as f64;
    pipe.run(&mut world, &params, 2000).expect("the bed settles");
    while per_particle(&world) > 1e-9 && world.step < 40_000 {
        pipe.run(&mut world, &params, 500).expect("the bed settles");
    }
    println!(
        "settled after {} steps ({:.3} s): KE {:.2e} J per particle, {:.1} s wall",
        world.step,
        world.time,
        per_particle(&world),
        t.elapsed().as_secs_f64()
    );
    report(&world);

    // Start the paddle now and stir.
    world.start_motion(paddle, paddle_rotation(RPM)).expect("the paddle is at rest");
    let chunk = 1000;
    let mut done = 0;
    while done < stir_steps {
        let n = chunk.min(stir_steps - done);
        pipe.run(&mut world, &params, n).expect("stirring runs");
        done += n;
        let load = world.tool_load("paddle").expect("the paddle has a load");
        println!(
            "stir +{done:5} steps: KE {:.3e} J, paddle torque {:+.3e} N m, power {:.3e} W, {} contacts",
            world.kinetic_energy(),
            load.axial_torque,
            load.power,
            load.contacts
        );
    }
    report(&world);
    let dump = dir.join("final.dump");
    write_dump(&dump, &[DumpFrame::of_world(&world, world.step, None)]).unwrap_or_else(|e| panic!("{e}"));
    println!("last state written to {} ({:.1} s in all)", dump.display(), t.elapsed().as_secs_f64());
}

/// Per-species figures and the API (material 1) mass fraction in six slabs through the bed
/// (from the floor to twice the mean centre height, the bed height of the packing fraction).
fn report(world: &World) {
    for s in species_stats(world) {
        println!(
            "  material {}: {} particles, {:.4} kg, <z> {:.2} mm, KE {:.3e} J, {:.2} contacts per particle",
            s.material.0,
            s.count,
            s.mass,
            s.mean_height * 1e3,
            s.kinetic_energy,
            s.contacts_per_particle
        );
    }
    let top = 2.0 * world.mean_height();
    let slabs = slab_profile(world, MaterialId(1), 0.0, top, 6);
    let profile: Vec<String> =
        slabs.iter().map(|s| s.fraction().map_or("  –  ".into(), |f| format!("{:.3}", f))).collect();
    println!("  API mass fraction, bottom to top ({:.1} mm slabs): {}", top / 6.0 * 1e3, profile.join(" "));
}

/// Writes a layered lattice bed (excipient below, API above) as a LIGGGHTS data file.
fn write_layered_bed(path: &Path) -> PathBuf {
    let largest = SPECIES.iter().map(|s| s.0).fold(0.0, f64::max);
    let total: usize = SPECIES.iter().map(|s| s.2).sum();
    let sites = lattice_sites(total, largest / 2.0, &Lattice::for_diameter(largest));
    let mut bed = Positions { radius: Some(Vec::new()), ..Positions::default() };
    let mut density = Vec::new();
    let mut site = sites.into_iter();
    for (k, (d, rho, n)) in SPECIES.iter().enumerate() {
        for x in site.by_ref().take(*n) {
            bed.id.push(bed.id.len() as u64 + 1);
            bed.species.push(k as i32 + 1);
            bed.position.push(x);
            bed.radius.as_mut().expect("radii are kept").push(d / 2.0);
            density.push(*rho);
        }
    }
    let (lo, hi) = (DVec3::new(-0.06, -0.06, 0.0), DVec3::new(0.06, 0.06, 0.12));
    write_data(path, &bed, &density, lo, hi, SPECIES.len()).unwrap_or_else(|e| panic!("{e}"));
    path.to_path_buf()
}
