//! The gap diagnosis's dataset format and virtual measurement: datasets read with their CSV
//! files, bad ones refused with the file, the place and the fix; the same features from the same
//! numbers on both sides; the library's runs laid out as study points; a written dataset reads
//! back as written.

use glam::DVec3;
use granmix::gap::dataset::{read_snapshot, snapshot_csv, Dataset, DatasetSpec, SampleOrder, Snapshot};
use granmix::gap::observe::{sample_features, series_features, snapshot_features, Context};
use granmix::gap::{effects, library_study, LibraryReplicates};
use granmix::scenario::Scenario;
use std::path::{Path, PathBuf};

fn temp(name: &str) -> PathBuf {
    let d = granmix_tests::fresh_temp_path("gap", name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const MANIFEST: &str = r#"(
    format: 1,
    name: "t",
    conditions: [
        (
            name: "slow",
            group: Some("speed"),
            fill: Some("bed 1"),
            set: [(field: "schedule", value: Constant(100.0))],
            measured: (
                samples: Some((file: "s.csv", sample_mass: Some(0.001), order: BedLayers, assay_rsd: 0.01)),
                scalars: [(quantity: Torque, value: 1.5, sigma: Some(0.1))],
                series: [(quantity: Torque, file: "t.csv")],
                snapshots: [(file: "p.csv", time: 0.3)],
            ),
        ),
        (name: "fast", set: [(field: "schedule", value: Constant(400.0))],
         measured: (rsd: Some((value: 0.05, samples: 10, sample_mass: None)))),
    ],
)"#;

fn write_dataset(dir: &Path, manifest: &str) {
    std::fs::write(dir.join("dataset.ron"), manifest).unwrap();
    std::fs::write(dir.join("s.csv"), "sample,api_mass_fraction\n1,0.09\n2,0.10\n3,0.11\n4,0.10\n").unwrap();
    std::fs::write(dir.join("t.csv"), "time_s,value,sigma\n0.0,1.0,0.1\n0.1,2.0,0.1\n0.2,3.0,\n").unwrap();
    std::fs::write(dir.join("p.csv"), "id,species,x,y,z\n1,api,0,0,0.01\n2,excipient,0.01,0,0.02\n").unwrap();
}

#[test]
fn a_dataset_reads_with_its_files() {
    let dir = temp("read");
    write_dataset(&dir, MANIFEST);
    let d = Dataset::load(&dir).unwrap();
    assert_eq!(d.conditions.len(), 2);
    assert_eq!(d.groups(), vec!["speed".to_string(), "fast".to_string()]);
    let slow = &d.conditions[0];
    assert_eq!(slow.samples.as_ref().unwrap().1, vec![0.09, 0.10, 0.11, 0.10]);
    assert_eq!(slow.series[0].1[2], (0.2, 3.0, None));
    assert_eq!(slow.snapshots[0].1.api, vec![true, false]);
    assert!(d.conditions[1].rsd.is_some());
    // A named fill, and a fill of its own by default.
    assert_eq!(slow.fill.as_deref(), Some("bed 1"));
    assert_eq!(d.conditions[1].fill, None);
    assert_eq!(d.fill_count(), 2);
}

#[test]
fn bad_datasets_name_the_file_the_place_and_the_fix() {
    let cases: &[(&str, &str, &str, &str)] = &[
        ("s.csv", "sample,api_mass_fraction\n1,0.1\n3,0.1\n2,0.1\n", "s.csv: line 3", "number the samples"),
        ("s.csv", "sample,api_mass_fraction\n1,0.1\n2,1.5\n3,0.1\n", "s.csv: line 3", "between 0 and 1"),
        ("s.csv", "sample,api_mass_fraction\n1,0.1\n2,abc\n3,0.1\n", "s.csv: line 3", "float"),
        ("t.csv", "time_s,value\n0.2,1\n0.1,2\n", "t.csv: line 3", "times must rise"),
        ("p.csv", "id,species,x,y,z\n1,sugar,0,0,0\n", "p.csv: line 2", "write `excipient`"),
        (
            "p.csv",
            "id,species,x,y,z,radius\n1,api,0,0,0,0.001\n2,api,0,0,0,\n",
            "p.csv: line 3",
            "every row or on none",
        ),
    ];
    for (file, text, place, fix) in cases {
        let dir = temp("bad");
        write_dataset(&dir, MANIFEST);
        std::fs::write(dir.join(file), text).unwrap();
        let e = Dataset::load(&dir).unwrap_err().to_string();
        assert!(e.contains(place) && e.contains(fix), "{file}: {e}");
    }
    let manifests: &[(&str, &str)] = &[
        ("format: 1,", "format: 2,"),
        ("name: \"fast\"", "name: \"slow\""),
        ("(rsd: Some((value: 0.05,", "(rsd: Some((value: -0.05,"),
        ("field: \"schedule\", value: Constant(100.0)", "field: \"schedul\", value: Constant(100.0)"),
        ("measured: (rsd: Some((value: 0.05, samples: 10, sample_mass: None)))", "measured: ()"),
        ("fill: Some(\"bed 1\")", "fill: Some(\" \")"),
    ];
    let expect = [
        "format 2 is not one this build reads",
        "a name of its own",
        "an RSD is a number",
        "is not a field a study can set",
        "nothing measured",
        "conditions[0] (slow).fill: an empty fill name",
    ];
    for ((from, to), want) in manifests.iter().zip(expect) {
        let dir = temp("badm");
        write_dataset(&dir, &MANIFEST.replacen(from, to, 1));
        let e = Dataset::load(&dir).unwrap_err().to_string();
        assert!(e.contains("dataset.ron") && e.contains(want), "{to}: {e}");
    }
}

#[test]
fn a_written_dataset_reads_back() {
    let dir = temp("roundtrip");
    write_dataset(&dir, MANIFEST);
    let d = Dataset::load(&dir).unwrap();
    let text = ron::ser::to_string_pretty(&d.spec, ron::ser::PrettyConfig::default()).unwrap();
    let again: DatasetSpec = ron::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(again.conditions[0].set, d.spec.conditions[0].set);
    assert!(text.contains("Constant(100.0)"), "{text}");
    let snap = Snapshot {
        id: vec![4, 9],
        api: vec![false, true],
        position: vec![DVec3::new(0.1, -0.2, 0.3), DVec3::new(1e-3, 2e-3, 3e-3)],
        radius: Some(vec![1e-3, 2e-3]),
    };
    std::fs::write(dir.join("x.csv"), snapshot_csv(&snap)).unwrap();
    assert_eq!(read_snapshot(&dir.join("x.csv")).unwrap(), snap);
}

fn model() -> (Scenario, PathBuf) {
    let path = PathBuf::from("scenarios/gap-test.ron");
    let s = Scenario::parse(
        r#"(name: "m", fill: (total_mass: 0.15, api_fraction: 0.1, coarse_graining: 60.0, mode: Layered),
            phases: (fill: 0.2, settle: 0.1, mix: 0.3, discharge: 0.0), analysis: (sampling: BedLayers), seed: 11)"#,
        &path,
    )
    .unwrap();
    (s, path)
}

#[test]
fn samples_give_regional_means_and_the_excess_variance() {
    // Ten samples in thirds of 4, 3 and 3.
    let values = [0.08, 0.08, 0.08, 0.08, 0.10, 0.10, 0.10, 0.12, 0.12, 0.12];
    let f = sample_features(&values, SampleOrder::BedLayers, 0.1, 1e-5, None);
    let get = |n: &str| f.iter().find(|x| x.name == n).unwrap().value;
    assert!((get("samples.bottom") + 0.2).abs() < 1e-12);
    assert!(get("samples.middle").abs() < 1e-12);
    assert!((get("samples.top") - 0.2).abs() < 1e-12);
    let mean = values.iter().sum::<f64>() / 10.0;
    let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / 9.0;
    assert!((get("samples.excess_var") - (var - 1e-5) / 0.01).abs() < 1e-12);
    let d = sample_features(&values, SampleOrder::Discharge, 0.1, 0.0, None);
    assert_eq!(d[0].name, "samples.first_out");
    assert_eq!(d[0].region.as_deref(), Some("bottom cone and axis"));
    // Series: the transient and the steady window.
    let rows: Vec<(f64, f64, Option<f64>)> = (0..=30).map(|k| (0.01 * k as f64, k as f64, Some(0.3))).collect();
    let s = series_features(granmix::gap::dataset::Quantity::Torque, &rows, 0.3);
    assert_eq!(s[0].name, "torque.transient");
    assert!((s[0].value - 5.0).abs() < 1e-9, "{}", s[0].value);
    assert!((s[1].value - 22.5).abs() < 1e-9, "{}", s[1].value);
}

#[test]
fn a_snapshot_shows_the_api_on_top_and_at_the_wall() {
    let (s, path) = model();
    let plan = s.plan(&path).unwrap();
    let ctx = Context::new(&s, &plan);
    let mut snap = Snapshot::default();
    let mut k = 0;
    for iz in 0..20 {
        for ir in 0..10 {
            for it in 0..12 {
                let z = 0.004 * iz as f64;
                let r = 0.9 * ctx.geometry.wall_radius(z) * (ir as f64 + 0.5) / 10.0;
                let t = std::f64::consts::TAU * it as f64 / 12.0;
                snap.id.push(k);
                k += 1;
                snap.api.push(iz >= 15 && ir >= 8);
                snap.position.push(DVec3::new(r * t.cos(), r * t.sin(), z));
            }
        }
    }
    let mut a = granmix::analysis::Analyzer::new(&s, &plan);
    let f = snapshot_features("snap", &snap, &ctx, &mut a, true);
    let get = |n: &str| f.iter().find(|x| x.name == n).map(|x| x.value).unwrap_or_else(|| panic!("{n} in {f:?}"));
    assert!(get("snap.slab4") > 1.0, "{f:?}");
    assert!((get("snap.slab1") + 1.0).abs() < 1e-12);
    assert!(get("snap.wall") > 0.5);
    assert!((get("snap.axis") + 1.0).abs() < 1e-12);
    assert!(get("snap.bed_height") > 0.07);
    // 2,400 particles where the model holds fewer parcels: their counting noise is inside the
    // model's replicate spread, and the measurement adds none.
    assert!(snap.position.len() as f64 > ctx.parcel_count());
    assert!(f.iter().filter(|x| x.region.is_some()).all(|x| x.sigma == 0.0), "{f:?}");
    // Every sixth particle: now coarser than the parcels, and the measurement adds the binomial
    // noise beyond the model's.
    let keep: Vec<usize> = (0..snap.position.len()).step_by(6).collect();
    let coarse = Snapshot {
        id: keep.iter().map(|&k| snap.id[k]).collect(),
        api: keep.iter().map(|&k| snap.api[k]).collect(),
        position: keep.iter().map(|&k| snap.position[k]).collect(),
        radius: None,
    };
    let g = snapshot_features("snap", &coarse, &ctx, &mut a, true);
    let slab = g.iter().find(|x| x.name == "snap.slab4").unwrap();
    assert!(slab.sigma > 0.0, "{g:?}");
    let off = snapshot_features("snap", &coarse, &ctx, &mut a, false);
    assert!(off.iter().all(|x| x.sigma == 0.0));
}

#[test]
fn the_library_is_a_study_of_conditions_candidates_levels_and_seeds() {
    let (s, path) = model();
    let dir = temp("lib");
    write_dataset(&dir, MANIFEST);
    let d = Dataset::load(&dir).unwrap();
    let lib = effects::select(&["cohesion".into(), "coarse_graining".into()]).unwrap();
    let study = library_study("gap-t", &s, &path, &d, &lib, LibraryReplicates::all(2)).unwrap();
    // 2 conditions × (base + 2 + 2 levels) × 2 seeds.
    assert_eq!(study.points.len(), 2 * 5 * 2);
    let cg: Vec<_> = study.points.iter().filter(|p| p.blocks[0] == "c0|coarse_graining|0.65").collect();
    assert_eq!(cg.len(), 2);
    assert!((cg[0].scenario.fill.coarse_graining - 39.0).abs() < 1e-9);
    // The condition's samples set the analysis; the key does not see it.
    assert_eq!(cg[0].scenario.analysis.sample_mass, Some(0.001));
    assert_eq!(study.points.iter().filter(|p| p.blocks[0].starts_with("c1|")).count(), 10);
    assert!(effects::select(&["humidity".into()]).unwrap_err().to_string().contains("cohesion"));
    assert!(effects::select(&["none".into()]).unwrap().is_empty());
}

/// A run whose bed is not the planned fill (fewer than 98 % of its parcels fed in before mixing
/// began) is refused by the measurement, `granmix gap-export` and the diagnosis's library alike,
/// naming the run and the field to change; the same run with its whole fill is measured.
#[test]
fn a_run_short_of_its_planned_fill_is_not_measured() {
    let d = granmix_tests::fresh_temp_path("gap", "short-fill");
    let s = Scenario::parse(granmix_tests::TINY_SCENARIO, Path::new("tiny.ron")).unwrap();
    granmix::run::run_to_completion(s, Path::new("tiny.ron"), &d, Default::default()).unwrap();
    let out = temp("short-fill-data");
    let noise = granmix::gap::export::LabNoise::default();
    granmix::gap::export::condition_from_run(&d, "whole", None, Vec::new(), &out, &noise)
        .unwrap_or_else(|e| panic!("the whole fill is measured: {e}"));
    let path = d.join("manifest.json");
    let mut manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let planned = manifest["parcels_planned"].as_u64().unwrap();
    manifest["parcels_inserted"] = serde_json::json!(planned / 2);
    std::fs::write(&path, serde_json::to_string(&manifest).unwrap()).unwrap();
    let e = granmix::gap::export::condition_from_run(&d, "short", None, Vec::new(), &out, &noise)
        .expect_err("a run with half its fill is refused")
        .to_string();
    assert!(e.contains(&format!("only {} of {planned} parcels were fed in", planned / 2)), "{e}");
    assert!(e.contains("lengthen `phases.fill`") && e.contains(&d.display().to_string()), "{e}");
}
