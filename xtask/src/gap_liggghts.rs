//! `cargo xtask gap-liggghts`: gap datasets that granmix did not make. LIGGGHTS 3.8 (Debian
//! package `liggghts`) stirs a two-species bed in the reference cylinder (radius 60 mm, lid at
//! 120 mm, two-blade paddle; `granmix::stir::reference_meshes`) at 100, 250 and 400 rpm, once
//! with an effect granmix's model leaves out (rolling friction μ_r = 0.5 on every pair instead of
//! 0.2) and once without it (a null dataset, the same model in the other code). Both start from
//! one layered lattice (excipient below, API on top) that granmix reads as a positions fill.
//!
//! Written to `data/liggghts-stir/`: the meshes (STL), the lattice (`bed.data`), the model
//! scenario (`model.ron`), and per variant a dataset (`rolling/`, `null/`): two snapshots of every
//! particle (0.1 and 0.2 s into mixing), the paddle torque over mixing, and ten thief samples of
//! the bed as mixing ended (equal-mass layers, bottom up). Run the diagnosis with
//! `granmix gap data/liggghts-stir/rolling --model data/liggghts-stir/model.ron`.
//!
//! `--particles N` takes the first N lattice sites instead of 6000, in whole thousands; the case
//! then goes to `data/liggghts-stir-{N/1000}k/` (LIGGGHTS working in `target/gap-liggghts-{N}`),
//! its datasets named `liggghts-stir-{N/1000}k-*`. `data/liggghts-stir-10k/` is the issue's cost
//! case: a diagnosis of 10,000-particle models.

use granmix::gap::dataset::{
    write_samples, write_series, ConditionSpec, DatasetSpec, MeasuredSpec, Quantity, SampleOrder, SamplesSpec,
    SeriesSpec, Snapshot, SnapshotSpec, FORMAT,
};
use granmix::gap::export::snapshot_from_dump;
use granmix::study::{AxisSpec, AxisValue};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Particles of the bed [-].
pub(crate) const PARTICLES: usize = 6000;

/// The case's name for a bed of `particles` spheres: `liggghts-stir` for the shipped 6000, else
/// `liggghts-stir-{particles/1000}k`. It names the case folder under `data/` and the datasets
/// (`{case}-rolling`, `{case}-null`).
fn case_name(particles: usize) -> String {
    if particles == PARTICLES {
        "liggghts-stir".into()
    } else {
        format!("liggghts-stir-{}k", particles / 1000)
    }
}

/// The default case folder and LIGGGHTS working folder of a bed of `particles` spheres:
/// `data/{case_name}`, and `target/gap-liggghts` for the shipped 6000, else
/// `target/gap-liggghts-{particles}`.
pub fn default_folders(particles: usize) -> (PathBuf, PathBuf) {
    let work =
        if particles == PARTICLES { "target/gap-liggghts".into() } else { format!("target/gap-liggghts-{particles}") };
    (PathBuf::from("data").join(case_name(particles)), work.into())
}
/// Share of them, from the bottom, that is excipient; the rest, on top, is the API [-].
const EXCIPIENT_SHARE: f64 = 0.6;
/// Time step of both codes [s].
pub(crate) const DT: f64 = 1.0e-5;
/// Settling steps with the paddle at rest, then mixing steps [-].
pub(crate) const SETTLE_STEPS: u64 = 8_000;
pub(crate) const MIX_STEPS: u64 = 20_000;
/// Snapshot times into mixing [s].
pub(crate) const SNAPSHOTS: [f64; 2] = [0.1, 0.2];
/// Paddle speeds [rpm].
const SPEEDS: [f64; 3] = [100.0, 250.0, 400.0];
/// Rolling friction of the model and of the hidden effect [-].
pub(crate) const ROLLING_MODEL: f64 = 0.2;
const ROLLING_EFFECT: f64 = 0.5;
/// Diameter and density of every particle [m], [kg/m³].
pub(crate) const DIAMETER: f64 = 4.0e-3;
pub(crate) const DENSITY: f64 = 1536.0;

/// Writes the case of `particles` spheres into `out`: the meshes (`meshes/*.stl`), the layered
/// lattice (`bed.data`: the lowest 60 % of the spheres excipient, type 1, the rest API, type 2,
/// with one material) and granmix's model of it (`model.ron`).
pub(crate) fn write_case(out: &Path, particles: usize) -> granmix::Result<()> {
    let io = |e: std::io::Error| e.to_string();
    std::fs::create_dir_all(out.join("meshes")).map_err(io)?;
    let meshes = granmix::stir::reference_meshes();
    for (name, mesh) in [("container", &meshes.container), ("lid", &meshes.lid), ("paddle", &meshes.paddle)] {
        granmix::io::stl::write_binary(&out.join(format!("meshes/{name}.stl")), mesh, granmix::io::stl::LengthUnit::M)?;
    }
    let mut lattice = granmix::stir::lattice();
    if particles > lattice.len() {
        return Err(format!("the reference lattice has {} sites, fewer than {particles}", lattice.len()).into());
    }
    lattice.truncate(particles);
    lattice.sort_by(|a, b| a.z.total_cmp(&b.z));
    let n_exc = (EXCIPIENT_SHARE * particles as f64).round() as usize;
    let bed = granmix::io::positions::Positions {
        id: (1..=particles as u64).collect(),
        species: (0..particles).map(|k| if k < n_exc { 1 } else { 2 }).collect(),
        position: lattice,
        radius: Some(vec![DIAMETER / 2.0; particles]),
        density: None,
    };
    let (lo, hi) = (glam::DVec3::new(-0.062, -0.062, -0.001), glam::DVec3::new(0.062, 0.062, 0.125));
    granmix::io::positions::write_data(&out.join("bed.data"), &bed, &vec![DENSITY; particles], lo, hi, 3)?;
    granmix_io::atomic::write(&out.join("model.ron"), model(particles, n_exc))?;
    Ok(())
}

/// Writes the meshes, the lattice of `particles` spheres and the model, runs LIGGGHTS for both
/// variants and writes the datasets under `out`; LIGGGHTS works in `work`.
pub fn run(out: &Path, work: &Path, particles: usize) -> granmix::Result<()> {
    if particles != PARTICLES && (particles < 1000 || !particles.is_multiple_of(1000)) {
        return Err(format!(
            "--particles {particles}: give whole thousands (1000, 2000, ...), which name the datasets \
             liggghts-stir-Nk-*, or the default {PARTICLES}"
        )
        .into());
    }
    let io = |e: std::io::Error| e.to_string();
    std::fs::create_dir_all(work).map_err(io)?;
    write_case(out, particles)?;
    crate::liggghts::Liggghts::prepare(work)?;
    for (variant, rolling) in [("rolling", ROLLING_EFFECT), ("null", ROLLING_MODEL)] {
        let mut conditions = Vec::new();
        let dir = out.join(variant);
        std::fs::create_dir_all(&dir).map_err(io)?;
        for rpm in SPEEDS {
            let name = format!("{rpm:.0}rpm");
            let run = work.join(format!("{variant}_{name}"));
            std::fs::create_dir_all(&run).map_err(io)?;
            // The sphere count heads the input, so that a finished run of another bed in the same
            // working folder is never taken for this one's.
            let text =
                format!("# {particles} spheres from {}\n{}", out.join("bed.data").display(), input(out, rolling, rpm));
            let started = std::time::Instant::now();
            if run_once(&run, "in.gap", &text)? {
                eprintln!("[gap-liggghts] {variant} {name}: LIGGGHTS {:.0} s", started.elapsed().as_secs_f64());
            } else {
                eprintln!("[gap-liggghts] {variant} {name}: done before, kept");
            }
            conditions.push(condition(&run, &dir, &name, rpm)?);
        }
        let spec = DatasetSpec {
            format: FORMAT,
            name: format!("{}-{variant}", case_name(particles)),
            description: if variant == "null" {
                format!(
                    "LIGGGHTS 3.8 stirring a layered two-species bed ({particles} spheres of 4 mm) in the reference \
                     cylinder at 100/250/400 rpm with the model's own contact law (rolling friction {ROLLING_MODEL}): \
                     a null dataset, the same physics in another code."
                )
            } else {
                format!(
                    "LIGGGHTS 3.8 stirring a layered two-species bed ({particles} spheres of 4 mm) in the reference \
                     cylinder at 100/250/400 rpm with rolling friction {ROLLING_EFFECT} on every pair, where the model \
                     has {ROLLING_MODEL}: one effect the model leaves out."
                )
            },
            source: "cargo xtask gap-liggghts (LIGGGHTS 3.8.0, Debian package liggghts)".into(),
            conditions,
        };
        granmix_io::documents::write_ron(&dir.join("dataset.ron"), &spec)?;
    }
    eprintln!("[gap-liggghts] datasets in {}", out.display());
    Ok(())
}

/// Runs LIGGGHTS on the input `text` (saved as `name`) in `dir`, unless a finished run of the
/// same input is there (its log holds both runs' loop times); returns whether it ran.
pub(crate) fn run_once(dir: &Path, name: &str, text: &str) -> granmix::Result<bool> {
    let done = std::fs::read_to_string(dir.join(name)).is_ok_and(|t| t == text)
        && std::fs::read_to_string(dir.join("log.lammps")).is_ok_and(|l| l.matches("Loop time").count() == 2);
    if done {
        return Ok(false);
    }
    std::fs::write(dir.join(name), text).map_err(|e| e.to_string())?;
    let status = Command::new("liggghts")
        .args(["-in", name, "-log", "log.lammps", "-echo", "none"])
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .status()
        .map_err(|e| format!("cannot run liggghts: {e}"))?;
    if !status.success() {
        return Err(format!("LIGGGHTS failed in {}; see its log.lammps", dir.display()).into());
    }
    Ok(true)
}

/// The granmix model of the LIGGGHTS case: the same meshes, lattice, materials, contact law and
/// time step; a sub-micron jitter of the lattice makes its seeds an ensemble.
fn model(particles: usize, n_exc: usize) -> String {
    let volume = std::f64::consts::PI / 6.0 * DIAMETER.powi(3);
    let total = particles as f64 * DENSITY * volume;
    let api_fraction = (particles - n_exc) as f64 / particles as f64;
    let settle = SETTLE_STEPS as f64 * DT;
    let mix = MIX_STEPS as f64 * DT;
    format!(
        r#"// The granmix model of the LIGGGHTS datasets in this folder (cargo xtask gap-liggghts): the
// reference cylinder, lid and paddle, {particles} spheres of 4 mm (the lattice of bed.data: excipient
// below, API on top), E = 26 MPa, ν = 0.3, e = 0.17, μ = 0.6 (particles) and 0.4 (walls),
// μ_r = {ROLLING_MODEL}, k_c = 4000 J/m³, Δt = 10 µs, the paddle at rest for {settle} s, then {mix} s of
// stirring. Not coarse grained (s = 1: the spheres are what LIGGGHTS simulates).
(
    name: "liggghts-stir-model",
    mixer: (
        vessel: [
            Stl(file: "meshes/container.stl", unit: m, two_sided: true),
            Stl(file: "meshes/lid.stl", unit: m, two_sided: true),
        ],
        stirrer: Stl(file: "meshes/paddle.stl", unit: m, two_sided: true),
    ),
    schedule: Constant(400.0),
    materials: (
        excipient: (
            diameter: Some({DIAMETER:?}), true_density: Some({DENSITY:?}), bulk_density: Some(900.0),
            youngs_modulus: Some(2.6e7), poisson_ratio: Some(0.3),
            self_interaction: Some((restitution: 0.17, friction: 0.6, rolling_friction: {ROLLING_MODEL:?}, cohesion_energy_density: 4000.0)),
            wall_interaction: Some((restitution: 0.17, friction: 0.4, rolling_friction: {ROLLING_MODEL:?}, cohesion_energy_density: 4000.0)),
        ),
        api: (
            diameter: Some({DIAMETER:?}), true_density: Some({DENSITY:?}), bulk_density: Some(900.0),
            youngs_modulus: Some(2.6e7), poisson_ratio: Some(0.3),
            self_interaction: Some((restitution: 0.17, friction: 0.6, rolling_friction: {ROLLING_MODEL:?}, cohesion_energy_density: 4000.0)),
            wall_interaction: Some((restitution: 0.17, friction: 0.4, rolling_friction: {ROLLING_MODEL:?}, cohesion_energy_density: 4000.0)),
        ),
        excipient_api: Some((restitution: 0.17, friction: 0.6, rolling_friction: {ROLLING_MODEL:?}, cohesion_energy_density: 4000.0)),
        wall: Some((youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: {DENSITY:?})),
    ),
    fill: (total_mass: {total:.9}, api_fraction: {api_fraction:.9}, coarse_graining: 1.0,
           mode: Positions(file: "bed.data", api_types: [2], jitter: 1e-7)),
    time_step: (dt: Some({DT:?})),
    phases: (fill: 0.0, settle: {settle:?}, mix: {mix:?}, discharge: 0.0),
    output: (every: 0.01, checkpoint_every: 0.1),
    analysis: (cell: (0.012, 0.012, 0.012), sampling: BedLayers, sample_mass: None),
    seed: 1,
)
"#
    )
}

/// The LIGGGHTS input of one run: the same lattice, meshes and contact law, `rolling` as every
/// pair's rolling friction, settling with the paddle at rest, then stirring at `rpm` with the
/// snapshots dumped and the paddle torque in the log.
fn input(out: &Path, rolling: f64, rpm: f64) -> String {
    input_for(out, &out.join("bed.data"), rolling, rpm, false)
}

/// The LIGGGHTS input of one run from the lattice `data`; `ensemble` adds the contacts per
/// particle and the mean height to the thermo rows (`cargo xtask ensemble`).
pub(crate) fn input_for(out: &Path, data: &Path, rolling: f64, rpm: f64, ensemble: bool) -> String {
    let out = out.canonicalize().unwrap_or_else(|_| out.to_path_buf());
    let data = data.canonicalize().unwrap_or_else(|_| data.to_path_buf());
    let meshes = out.join("meshes");
    let m = |name: &str| meshes.join(name).display().to_string();
    let period = 60.0 / rpm;
    // A frame every 10 ms of mixing. LIGGGHTS dumps on multiples of the interval counted from
    // step 0, not from the start of the run: the interval divides the settling steps, so that
    // the frames fall on whole 10 ms of mixing and every snapshot time is a frame.
    let every = (0.01 / DT).round() as u64;
    debug_assert!(
        SETTLE_STEPS.is_multiple_of(every) && SNAPSHOTS.iter().all(|t| ((t / DT).round() as u64).is_multiple_of(every))
    );
    let thermo = if ensemble {
        "compute cn all contact/atom/gran\nvariable nc atom c_cn\ncompute cnave all reduce ave v_nc\nvariable zr atom z\n\
         compute zave all reduce ave v_zr\nthermo_style custom step atoms ke v_tz c_cnave c_zave"
    } else {
        "thermo_style custom step atoms ke v_tz"
    };
    let mut s = String::new();
    let _ = write!(
        s,
        "# granmix gap dataset: two-species layered bed in the reference cylinder (cargo xtask gap-liggghts)
{preamble}fix container all mesh/surface file {container} type 3
fix lid all mesh/surface file {lid} type 3
fix paddle all mesh/surface/stress file {paddle} type 3 reference_point 0. 0. 0.
fix walls all wall/gran {model} mesh n_meshes 3 meshes container lid paddle
fix integr all nve/sphere
thermo_style custom step atoms ke
thermo 1000
thermo_modify lost ignore norm no
run {SETTLE_STEPS}
fix rot all move/mesh mesh paddle rotate origin 0. 0. 0. axis 0. 0. 1. period {period}
dump snap all custom {every} dump.mix id type x y z radius
dump_modify snap first no
variable tz equal f_paddle[6]
{thermo}
thermo 100
run {MIX_STEPS}
",
        preamble =
            crate::liggghts::preamble(&format!("read_data {}", data.display()), &pair_table(rolling), DT, 1.0e-3),
        container = m("container.stl"),
        lid = m("lid.stl"),
        paddle = m("paddle.stl"),
        model = crate::liggghts::MODEL,
    );
    s
}

/// The materials of the LIGGGHTS runs: lactose (type 1), the API (type 2) and the walls (type 3),
/// one elastic material, μ = 0.6 between particles and 0.4 against walls, `rolling` as every
/// pair's rolling friction.
fn pair_table(rolling: f64) -> granmix::contact::PairTable {
    use granmix::contact::{Interaction, Material, MaterialId, PairTableBuilder};
    let material = Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: DENSITY };
    let pp =
        Interaction { restitution: 0.17, friction: 0.6, rolling_friction: rolling, cohesion_energy_density: 4000.0 };
    let pw = Interaction { friction: 0.4, ..pp };
    let (exc, api, wall) = (MaterialId(0), MaterialId(1), MaterialId(2));
    PairTableBuilder::new(vec![material; 3])
        .pair(exc, exc, pp)
        .pair(exc, api, pp)
        .pair(api, api, pp)
        .pair(exc, wall, pw)
        .pair(api, wall, pw)
        .pair(wall, wall, pw)
        .build()
        .expect("the gap datasets' materials are valid")
}

/// One condition of a dataset from the LIGGGHTS run in `run`: snapshots, torque, thief samples.
fn condition(run: &Path, dir: &Path, name: &str, rpm: f64) -> granmix::Result<ConditionSpec> {
    let io = |e: std::io::Error| e.to_string();
    let dump = run.join("dump.mix");
    let mut snapshots = Vec::new();
    let mut last: Option<Snapshot> = None;
    for t in SNAPSHOTS {
        let step = SETTLE_STEPS + (t / DT).round() as u64;
        let snap = snapshot_from_dump(&dump, Some(step), &[2], 1.0)?;
        let file = format!("{name}_snapshot_{:.0}ms.csv", t * 1e3);
        granmix_io::atomic::write(&dir.join(&file), compact_snapshot_csv(&snap))?;
        snapshots.push(SnapshotSpec { file: PathBuf::from(file), time: t });
        last = Some(snap);
    }
    // The paddle torque about z through mixing, from the log's thermo rows (magnitude).
    let log = std::fs::read_to_string(run.join("log.lammps")).map_err(io)?;
    let mut rows = Vec::new();
    let mut in_mix = false;
    for line in log.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.first() == Some(&"Step") {
            in_mix = w.contains(&"tz") || w.contains(&"v_tz");
            continue;
        }
        if in_mix && w.len() == 4 {
            if let (Ok(step), Ok(tz)) = (w[0].parse::<u64>(), w[3].parse::<f64>()) {
                if step > SETTLE_STEPS {
                    rows.push(((step - SETTLE_STEPS) as f64 * DT, tz.abs(), None));
                }
            }
        }
    }
    if rows.len() < 10 {
        return Err(format!("{}: the log holds {} torque rows; expected about 200", run.display(), rows.len()).into());
    }
    let torque = format!("{name}_torque.csv");
    write_series(&dir.join(&torque), &rows)?;
    // Ten thief samples of the bed as mixing ended: equal-count (equal-mass) layers, bottom up.
    let snap = last.expect("two snapshots");
    let mut order: Vec<usize> = (0..snap.position.len()).collect();
    order.sort_by(|&a, &b| snap.position[a].z.total_cmp(&snap.position[b].z));
    let per = order.len() / 10;
    let samples: Vec<f64> = (0..10)
        .map(|k| {
            let layer = &order[k * per..if k == 9 { order.len() } else { (k + 1) * per }];
            layer.iter().filter(|&&i| snap.api[i]).count() as f64 / layer.len() as f64
        })
        .collect();
    let samples_file = format!("{name}_samples.csv");
    write_samples(&dir.join(&samples_file), &samples)?;
    let mass = DENSITY * std::f64::consts::PI / 6.0 * DIAMETER.powi(3);
    Ok(ConditionSpec {
        name: name.to_string(),
        group: Some(name.to_string()),
        // Every speed is mixed from the one settled lattice.
        fill: Some("settled lattice".into()),
        set: vec![AxisSpec::Field {
            field: "schedule".into(),
            values: vec![AxisValue {
                json: serde_json::json!({ "Constant": rpm }),
                label: format!("{rpm} rpm"),
                number: Some(rpm),
            }],
        }],
        measured: MeasuredSpec {
            samples: Some(SamplesSpec {
                file: PathBuf::from(samples_file),
                sample_mass: None,
                order: SampleOrder::BedLayers,
                assay_rsd: 0.0,
                particle_masses: Some((mass, mass)),
            }),
            rsd: None,
            scalars: Vec::new(),
            series: vec![SeriesSpec { quantity: Quantity::Torque, file: PathBuf::from(torque) }],
            snapshots,
        },
    })
}

/// A snapshot as CSV with positions to 0.1 µm (smaller files than full precision).
fn compact_snapshot_csv(s: &Snapshot) -> String {
    let mut out = String::from("id,species,x,y,z\n");
    for k in 0..s.id.len() {
        let p = s.position[k];
        let _ = writeln!(
            out,
            "{},{},{:.7},{:.7},{:.7}",
            s.id[k],
            if s.api[k] { "api" } else { "excipient" },
            p.x,
            p.y,
            p.z
        );
    }
    out
}

#[cfg(test)]
mod folder_tests {
    use super::*;

    #[test]
    fn another_sphere_count_gets_folders_and_names_of_its_own() {
        assert_eq!(
            default_folders(PARTICLES),
            (PathBuf::from("data/liggghts-stir"), PathBuf::from("target/gap-liggghts"))
        );
        assert_eq!(
            default_folders(10_000),
            (PathBuf::from("data/liggghts-stir-10k"), PathBuf::from("target/gap-liggghts-10000"))
        );
        assert_eq!(case_name(10_000), "liggghts-stir-10k");
    }
}
