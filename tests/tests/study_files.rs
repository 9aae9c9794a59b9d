//! Study files: points resolved from axes, zips, blocks and replicates; bad files refused with
//! the file, the line or point, and the fix; cache keys that change with what changes the run.

use granmix::scenario::{GeneratedPart, PartSpec, ScheduleSpec};
use granmix::study::{cache_key, cache_version, Study};
use std::path::{Path, PathBuf};

fn file() -> PathBuf {
    PathBuf::from("studies/test.ron")
}

fn parse(text: &str) -> Result<Study, String> {
    Study::parse(text, &file()).map_err(|e| e.to_string())
}

const BASE: &str = r#"base: Inline((name: "b", fill: (total_mass: 0.2, api_fraction: 0.1, coarse_graining: 60.0),
    phases: (fill: 0.1, settle: 0.05, mix: 0.1, discharge: 0.0), analysis: (sampling: BedLayers), seed: 5)),"#;

#[test]
fn factorial_zip_extra_replicates_and_shared_points() {
    let text = format!(
        r#"(name: "t", {BASE} replicates: 2, blocks: [
        (name: "a", axes: [
            (field: "fill.total_mass", values: [0.2, 0.3]),
            (zip: [
                (field: "mixer.stirrer", values: [Generated(Paddle), Generated(Rotor)], labels: ["PA", "RS"]),
                (field: "mixer.fixed", values: [[], [Generated(Stator)]]),
            ]),
        ], extra: [[(field: "materials.cohesion_factor", value: 4.0)]]),
        (name: "b", axes: [(field: "fill.total_mass", values: [0.2])]),
    ])"#
    );
    let s = parse(&text).unwrap();
    // 2 × 2 factorial + 1 extra + 1 point of block b (not shared: it sets fewer fields) = 6
    // settings, × 2 replicates.
    assert_eq!(s.points.len(), 12);
    let rs: Vec<_> =
        s.points.iter().filter(|p| p.coords.get("mixer.stirrer").is_some_and(|v| v.label == "RS")).collect();
    assert_eq!(rs.len(), 4);
    for p in &rs {
        assert_eq!(p.scenario.mixer.stirrer, PartSpec::Generated(GeneratedPart::Rotor));
        assert_eq!(p.scenario.mixer.fixed, vec![PartSpec::Generated(GeneratedPart::Stator)]);
    }
    // Replicates differ only in the seed, so in the key.
    assert_eq!(s.points[0].scenario.seed, 5);
    assert_eq!(s.points[1].scenario.seed, 6);
    assert_ne!(s.points[0].key, s.points[1].key);
    let extra = s.points.iter().find(|p| p.coords.contains_key("materials.cohesion_factor")).unwrap();
    assert_eq!(extra.scenario.materials.cohesion_factor, 4.0);
    assert_eq!(extra.scenario.fill.total_mass, 0.2);
    // Block b's 0.2 kg point resolves like the base.
    let b = s.points.iter().find(|p| p.blocks == vec!["b".to_string()]).unwrap();
    assert_eq!(b.scenario.mixer.stirrer, PartSpec::Generated(GeneratedPart::Paddle));
}

#[test]
fn the_same_setting_in_two_blocks_is_one_point() {
    let text = format!(
        r#"(name: "t", {BASE} blocks: [
        (name: "a", axes: [(field: "fill.total_mass", values: [0.2, 0.3])]),
        (name: "b", axes: [(field: "fill.total_mass", values: [0.3, 0.4])]),
    ])"#
    );
    let s = parse(&text).unwrap();
    assert_eq!(s.points.len(), 3);
    let shared = s.points.iter().find(|p| p.coords["fill.total_mass"].label == "0.3").unwrap();
    assert_eq!(shared.blocks, vec!["a".to_string(), "b".to_string()]);
}

#[test]
fn a_block_sets_its_own_replicates_and_a_shared_point_runs_the_most() {
    let text = format!(
        r#"(name: "t", {BASE} replicates: 2, blocks: [
        (name: "a", axes: [(field: "fill.total_mass", values: [0.2, 0.3])], replicates: Some(4)),
        (name: "b", axes: [(field: "fill.total_mass", values: [0.3, 0.4])]),
    ])"#
    );
    let s = parse(&text).unwrap();
    let seeds = |label: &str| -> Vec<u64> {
        s.points.iter().filter(|p| p.coords["fill.total_mass"].label == label).map(|p| p.scenario.seed).collect()
    };
    // Block a's points get 4 seeds, the one it shares with b too, b's own 2.
    assert_eq!(seeds("0.2"), vec![5, 6, 7, 8]);
    assert_eq!(seeds("0.3"), vec![5, 6, 7, 8]);
    assert_eq!(seeds("0.4"), vec![5, 6]);
    // The first two seeds are the runs a two-replicate study makes: the same cache keys.
    let two = parse(&text.replace(", replicates: Some(4)", "")).unwrap();
    let key = |st: &Study, label: &str, r: u32| {
        st.points.iter().find(|p| p.coords["fill.total_mass"].label == label && p.replicate == r).unwrap().key.clone()
    };
    assert_eq!(key(&s, "0.2", 1), key(&two, "0.2", 1));
    let e = parse(&text.replace("Some(4)", "Some(0)")).unwrap_err();
    assert!(e.to_string().contains("replicates") && e.to_string().contains("between 1 and 100"), "{e}");
}

#[test]
fn similarity_scales_geometry_mass_and_speed() {
    let text = format!(
        r#"(name: "t", {BASE} similarity: Some(2.0), blocks: [(name: "a", axes: [(field: "schedule", values: [Constant(400.0), ThreePhase(time_scale: 0.01)])])])"#
    );
    let s = parse(&text).unwrap();
    let p = &s.points[0];
    assert_eq!(p.scenario.mixer.scale, 2.0);
    assert!((p.scenario.fill.total_mass - 1.6).abs() < 1e-12);
    match p.scenario.schedule {
        ScheduleSpec::Constant(rpm) => assert!((rpm - 400.0 / 2f64.sqrt()).abs() < 1e-9, "{rpm}"),
        ref other => panic!("{other:?}"),
    }
    match &s.points[1].scenario.schedule {
        ScheduleSpec::Phases { phases, .. } => {
            assert_eq!(phases.len(), 3);
            assert!((phases[1].0 - 100.0 / 2f64.sqrt()).abs() < 1e-9);
            assert!((phases[0].1 - 0.2).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    // Labels stay the paper's.
    assert_eq!(p.coords["schedule"].label, "Constant(400.0)");
}

#[test]
fn bad_study_files_name_the_place_and_the_fix() {
    let cases: &[(&str, &str)] = &[
        // An unknown field path.
        (
            r#"blocks: [(name: "a", axes: [(field: "fill.total_mas", values: [1.0])])]"#,
            "`fill.total_mas` is not a field a study can set",
        ),
        // A value of the wrong type, with its line.
        ("blocks: [(name: \"a\", axes: [\n(field: \"mixer.stirrer\", values: [Paddle])])]", "line 3"),
        // Values before the field.
        (r#"blocks: [(name: "a", axes: [(values: [1.0], field: "fill.total_mass")])]"#, "give `field` before `values`"),
        // Zip groups of unequal length.
        (
            r#"blocks: [(name: "a", axes: [(zip: [(field: "fill.total_mass", values: [0.2, 0.3]), (field: "fill.api_fraction", values: [0.1])])])]"#,
            "the same number of values",
        ),
        // A point the scenario checks refuse, named with its setting and field.
        (
            r#"blocks: [(name: "a", axes: [(field: "fill.api_fraction", values: [0.1, 1.5])])]"#,
            "point 1 (fill.api_fraction = 1.5): fill.api_fraction",
        ),
        // Labels that do not match the values.
        (
            r#"blocks: [(name: "a", axes: [(field: "fill.total_mass", values: [0.2, 0.3], labels: ["x"])])]"#,
            "1 labels for 2 values",
        ),
        // An unknown study field.
        (r#"blocks: [(name: "a", axes: [(field: "fill.total_mass", values: [0.2])])], replicate: 3"#, "replicate"),
        // No blocks.
        ("blocks: []", "has no blocks"),
        // Zero replicates.
        (r#"replicates: 0, blocks: [(name: "a", axes: [(field: "fill.total_mass", values: [0.2])])]"#, "replicates"),
        // One field twice in a point.
        (
            r#"blocks: [(name: "a", axes: [(field: "fill.total_mass", values: [0.2]), (field: "fill.total_mass", values: [0.3])])]"#,
            "set twice",
        ),
        // Jamming: a half-size chamber with s = 60 parcels.
        (
            r#"similarity: Some(0.5), blocks: [(name: "a", axes: [(field: "fill.total_mass", values: [2.0])])]"#,
            "parcels would jam",
        ),
    ];
    for (body, expect) in cases {
        let text = format!("(name: \"t\", {BASE} {body})");
        let e = parse(&text).expect_err(body);
        assert!(e.contains("studies/test.ron"), "{e}");
        assert!(e.contains(expect), "expected `{expect}` in: {e}");
    }
}

#[test]
fn cache_keys_follow_the_physics_and_the_version() {
    let text =
        format!(r#"(name: "t", {BASE} blocks: [(name: "a", axes: [(field: "fill.total_mass", values: [0.2])])])"#);
    let s = parse(&text).unwrap();
    let p = &s.points[0];
    let path = Path::new("studies/test.ron");
    let version = cache_version();
    // The version holds the engine's physics revision: a change of results is a new key.
    assert!(version.ends_with(&format!("+physics.{}", granmix::sim::PHYSICS_REVISION)), "{version}");
    let key = cache_key(&p.scenario, path, &version);
    assert_eq!(key, p.key);
    // The name does not change the run.
    let mut renamed = p.scenario.clone();
    renamed.name = "other".into();
    assert_eq!(cache_key(&renamed, path, &version), key);
    // A field or the version does.
    let mut faster = p.scenario.clone();
    faster.schedule = ScheduleSpec::Constant(401.0);
    assert_ne!(cache_key(&faster, path, &version), key);
    assert_ne!(cache_key(&p.scenario, path, "9.9.9"), key);
    // How a run is scored does not change what it simulates.
    let mut scored = p.scenario.clone();
    scored.analysis.cell = (0.03, 0.03, 0.024);
    assert_eq!(cache_key(&scored, path, &version), key);
    // The paper's contact law, written out or left out, is not serialised, so the keys of every
    // scenario from before the field existed stay; another model in a slot is another run.
    let json = serde_json::to_string(&p.scenario).unwrap();
    assert!(!json.contains("contact_law"), "{json}");
    let mut written = p.scenario.clone();
    written.contact_law = granmix::scenario::ContactLawSpec::default();
    assert_eq!(cache_key(&written, path, &version), key);
    let mut rolling_off = p.scenario.clone();
    rolling_off.contact_law.rolling = "off".into();
    assert_ne!(cache_key(&rolling_off, path, &version), key);
}

#[test]
fn shipped_studies_resolve() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    for name in ["ci.ron", "paper.ron", "coarse_graining.ron"] {
        let s = Study::load(&root.join("studies").join(name)).unwrap_or_else(|e| panic!("{e}"));
        assert!(s.points.len() >= 10, "{name}: {}", s.points.len());
    }
    let ci = Study::load(&root.join("studies/ci.ron")).unwrap();
    // The CI study must stay within its 10-minute budget on 2 cores (estimate on 2 threads).
    assert!(ci.estimated_seconds() < 600.0, "{}", ci.estimated_seconds());
}

#[test]
fn cells_zip_with_the_coarse_graining_and_leave_the_key_alone() {
    let text = format!(
        r#"(name: "t", {BASE} blocks: [(name: "a", axes: [(zip: [
            (field: "fill.coarse_graining", values: [30.0, 60.0]),
            (field: "analysis.cell", values: [(0.01, 0.01, 0.008), (0.02, 0.02, 0.016)], labels: ["x s/60", "x s/60"]),
        ])]),
        (name: "b", axes: [(field: "fill.coarse_graining", values: [30.0]), (field: "analysis.min_population", values: [5])])])"#
    );
    let s = parse(&text).unwrap();
    assert_eq!(s.points.len(), 3);
    assert_eq!(s.points[0].scenario.analysis.cell, (0.01, 0.01, 0.008));
    assert_eq!(s.points[1].scenario.analysis.cell, (0.02, 0.02, 0.016));
    assert_eq!(s.points[0].coords["analysis.cell"].label, "x s/60");
    assert_eq!(s.points[2].scenario.analysis.min_population, 5);
    // Scoring is not simulating: the cells and the population leave the run's key alone.
    assert_eq!(s.points[0].key, s.points[2].key);
    // The study writes its axes back in the form it reads them.
    let back = ron::to_string(&s.spec).unwrap();
    assert!(back.contains("(0.01,0.01,0.008)"), "{back}");
    let again = Study::parse(&back, &file()).unwrap();
    assert_eq!(again.points[1].scenario.analysis.cell, (0.02, 0.02, 0.016));
}
