//! A fill from a file of positions and species (`FillMode::Positions`): the committed LIGGGHTS
//! model and datasets load and plan, bad files and fields are refused with the field and the
//! fix, and the seeded jitter turns one arrangement into reproducible, distinct replicates.

use granmix::gap::dataset::Dataset;
use granmix::powders::Powder;
use granmix::run::{Outcome, Runner};
use granmix::scenario::{Scenario, VesselSource};
use granmix_tests::state_hash;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/liggghts-stir").join(rel)
}

#[test]
fn the_liggghts_model_and_its_datasets_load_and_plan() {
    let file = data("model.ron");
    let plan = Scenario::load(&file).unwrap().plan(&file).unwrap();
    assert_eq!(plan.particles, (3600, 2400));
    assert_eq!(plan.geometry.source, VesselSource::Meshes);
    assert!((plan.geometry.wall_radius(0.05) - 0.060).abs() < 1e-4);
    assert_eq!(plan.dt, 1e-5);
    let bed = plan.initial.as_ref().unwrap();
    assert!(bed.radius.iter().all(|r| *r == 0.002));
    for variant in ["rolling", "null"] {
        let d = Dataset::load(&data(variant)).unwrap();
        assert_eq!(d.conditions.len(), 3, "{variant}");
        for c in &d.conditions {
            assert_eq!(c.snapshots.len(), 2);
            assert_eq!(c.snapshots[0].1.id.len(), 6000);
            assert!(c.samples.is_some() && c.series.len() == 1);
        }
    }
    // The whole library, asked for by default, keeps what a positions fill at s = 1 can take and
    // says why it leaves the rest out.
    let model = Scenario::load(&file).unwrap();
    let d = Dataset::load(&data("rolling")).unwrap();
    let (kept, left) = granmix::gap::applicable(&model, &file, &d, &granmix::gap::effects::library());
    let names: Vec<&str> = kept.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["cohesion", "wall_adhesion", "rolling_resistance", "air_drag"]);
    let left: Vec<(&str, &str)> = left.iter().map(|(c, w)| (c.as_str(), w.as_str())).collect();
    assert_eq!(left.len(), 2, "{left:?}");
    assert!(left[0].0 == "size_distribution" && left[0].1.contains("a positions fill takes its sizes from its file"));
    assert!(left[1].0 == "coarse_graining" && left[1].1.contains("at least 1"));
}

/// A small layered lattice (CSV) inside the generated chamber at scale 1, and its masses.
fn small_bed(dir: &Path) -> (f64, f64) {
    let d = 115e-6 * 60.0;
    let (exc, api) = (Powder::spherolac_100(), Powder::ascorbic_acid());
    let rho = (exc.true_density, api.true_density);
    // Without radii in the file, each parcel has its powder's parcel diameter at s = 60.
    let volume = |d: f64| std::f64::consts::PI / 6.0 * (60.0 * d).powi(3);
    let v = (volume(exc.diameter), volume(api.diameter));
    let mut csv = String::from("id,species,x,y,z\n");
    let (mut id, mut m) = (0, (0.0, 0.0));
    for layer in 0..3 {
        // Above the paddle's blades and clear of its shaft.
        for i in 0..9 {
            for j in -4i32..=4 {
                let (x, y, z) = (0.02 + i as f64 * 1.1 * d, j as f64 * 1.1 * d, 0.13 + layer as f64 * 1.1 * d);
                let api = layer == 2;
                id += 1;
                csv.push_str(&format!("{id},{},{x},{y},{z}\n", if api { "api" } else { "excipient" }));
                if api {
                    m.1 += rho.1 * v.1;
                } else {
                    m.0 += rho.0 * v.0;
                }
            }
        }
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("bed.csv"), csv).unwrap();
    m
}

fn scenario(m: (f64, f64), extra: &str, seed: u64) -> String {
    format!(
        r#"(
    name: "positions",
    fill: (total_mass: {:?}, api_fraction: {:?}, coarse_graining: 60.0, mode: Positions(file: "bed.csv"{extra})),
    phases: (fill: 0.0, settle: 0.01, mix: 0.01, discharge: 0.0),
    output: (every: 0.005, checkpoint_every: 0.01),
    seed: {seed},
)"#,
        m.0 + m.1,
        m.1 / (m.0 + m.1)
    )
}

#[test]
fn bad_positions_fills_name_the_field_and_the_fix() {
    let dir = granmix_tests::fresh_temp_path("positions", "bad");
    let m = small_bed(&dir);
    let file = dir.join("s.ron");
    let plan = |text: String| Scenario::parse(&text, &file).unwrap().plan(&file).map(|_| ()).map_err(|e| e.to_string());
    assert!(plan(scenario(m, "", 1)).is_ok());
    let e = plan(scenario(m, ", jitter: 1e-3", 1)).unwrap_err();
    assert!(e.contains("fill.mode.Positions.jitter"), "{e}");
    let e = plan(scenario(m, "", 1).replace("bed.csv", "none.csv")).unwrap_err();
    assert!(e.contains("fill.mode.Positions.file") && e.contains("none.csv"), "{e}");
    let wrong = scenario(m, "", 1).replace(&format!("api_fraction: {:?}", m.1 / (m.0 + m.1)), "api_fraction: 0.2");
    let e = plan(wrong).unwrap_err();
    assert!(e.contains("fill.api_fraction") && e.contains("set `api_fraction:"), "{e}");
    std::fs::write(dir.join("bed.csv"), "id,species,x,y,z\n1,excipient,0.03,0,0.13\n").unwrap();
    let e = plan(scenario(m, "", 1)).unwrap_err();
    assert!(e.contains("both powders"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn run(dir: &Path, text: &str) -> u64 {
    let file = dir.join("s.ron");
    std::fs::write(&file, text).unwrap();
    let s = Scenario::load(&file).unwrap();
    let out = dir.join(format!("run-{}", state_hash_of_text(text)));
    let _ = std::fs::remove_dir_all(&out);
    let mut r = Runner::start_scenario(s, &file, &out).unwrap();
    assert_eq!(r.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
    assert_eq!(r.fill_status().0, 243);
    state_hash(&r.world)
}

fn state_hash_of_text(text: &str) -> u64 {
    text.bytes().fold(1469598103934665603u64, |h, b| (h ^ b as u64).wrapping_mul(1099511628211))
}

#[test]
fn a_jittered_fill_is_reproducible_per_seed_and_differs_between_seeds() {
    let dir = granmix_tests::fresh_temp_path("positions", "jitter");
    let m = small_bed(&dir);
    let a = run(&dir, &scenario(m, ", jitter: 1e-7", 1));
    let again = run(&dir, &scenario(m, ", jitter: 1e-7 ", 1));
    let b = run(&dir, &scenario(m, ", jitter: 1e-7", 2));
    let plain = run(&dir, &scenario(m, "", 1));
    let plain_other_seed = run(&dir, &scenario(m, "", 2));
    assert_eq!(a, again, "same seed, same run");
    assert_ne!(a, b, "another seed perturbs the lattice differently");
    assert_eq!(plain, plain_other_seed, "without jitter the seed changes nothing");
    let _ = std::fs::remove_dir_all(&dir);
}
