//! Coarse-graining invariance on canned study results (no simulation): settings pooled over s,
//! the cells and the seed; the cohesion scaling rule compared at each s; and the committed
//! invariance table read back and used to place the shipped studies' s.

use granmix::findings::METRICS;
use granmix::invariance::{
    analyse, compare_field, scale_validity, Agreement, InvarianceTable, Standing, TABLE_VERSION,
};
use granmix::scenario::{CohesionScalingSpec, Scenario};
use granmix::study::{AxisValue, PointResult, PointStatus, Study, StudyPoint};
use granmix::summary::RunSummary;
use std::collections::BTreeMap;
use std::path::Path;

/// The canned summary with mixing degree `m`, a porosity and the fields the invariance reads.
fn summary(m: f64, porosity: f64) -> RunSummary {
    RunSummary {
        filled_mass: 0.15,
        mix_end: 0.3,
        porosity: Some(porosity),
        mixing_curve: vec![(0.0, m - 0.1), (0.3, m)],
        torque_mean: Some(-0.015),
        ..granmix_tests::canned_summary(m)
    }
}

fn value(json: serde_json::Value, label: &str) -> AxisValue {
    AxisValue { number: json.as_f64(), json, label: label.into() }
}

/// Finished replicates at coarse-graining factor `s`, cells scaled with s, one per (m, porosity).
fn at(s: f64, rule: Option<CohesionScalingSpec>, runs: &[(f64, f64)]) -> Vec<PointResult> {
    runs.iter()
        .enumerate()
        .map(|(r, &(m, por))| {
            let mut scenario = Scenario::default();
            scenario.fill.coarse_graining = s;
            let c = 0.02 * s / 60.0;
            scenario.analysis.cell = (c, c, 0.8 * c);
            let mut coords = BTreeMap::new();
            coords.insert("fill.coarse_graining".to_string(), value(serde_json::json!(s), &format!("{s}")));
            coords.insert("analysis.cell".to_string(), value(serde_json::json!([c, c, 0.8 * c]), "20 mm x s/60"));
            if let Some(rule) = rule {
                scenario.fill.cohesion_scaling = rule;
                coords.insert(
                    "fill.cohesion_scaling".into(),
                    value(serde_json::to_value(rule).unwrap(), &format!("{rule:?}")),
                );
            }
            PointResult {
                point: StudyPoint {
                    index: 0,
                    blocks: vec!["canned".into()],
                    coords,
                    replicate: r as u32,
                    scenario,
                    key: format!("{s}-{rule:?}-{r}"),
                    parcels: 0,
                    steps: 0,
                    particle_steps: 0.0,
                    estimated_seconds: 0.0,
                },
                status: PointStatus::Done(Box::new(summary(m, por))),
                cached: false,
                shared_fill: false,
            }
        })
        .collect()
}

#[test]
fn settings_are_pooled_over_s_and_the_cells_that_follow_it() {
    let mut results = Vec::new();
    // The mixing degree drifts by 0.06 at s = 60; porosity stays within 0.001.
    results.extend(at(30.0, None, &[(0.500, 0.400), (0.502, 0.401), (0.498, 0.399)]));
    results.extend(at(45.0, None, &[(0.501, 0.400), (0.503, 0.401), (0.499, 0.400)]));
    results.extend(at(60.0, None, &[(0.560, 0.400), (0.562, 0.401), (0.558, 0.399)]));
    let settings = analyse(&results);
    assert_eq!(settings.len(), 1, "{settings:?}");
    let st = &settings[0];
    assert_eq!(st.s, vec![30.0, 45.0, 60.0]);
    let q = |name: &str| st.quantities.iter().find(|q| q.quantity == name).unwrap();
    assert_eq!(q("mixing_degree").invariant_up_to, Some(45.0));
    assert_eq!(q("mixing_degree").first_difference, Some(60.0));
    assert_eq!(q("porosity").invariant_up_to, Some(60.0));
    // The curve's first frame and the torque per kg are quantities of their own.
    assert_eq!(q("mixing_degree_start").levels.len(), 3);
    let torque = &q("torque_per_kg").levels[0].stat;
    assert!((torque.mean - 0.1).abs() < 1e-12, "{torque:?}");
    // Identical replicates of the torque decide nothing.
    assert_eq!(q("torque_per_kg").levels[1].agreement, Agreement::Undecided);
    // Quantities without values are left out.
    assert!(st.quantities.iter().all(|q| q.quantity != "lacey"));
}

#[test]
fn the_cohesion_scaling_rule_is_compared_at_each_s() {
    let mut results = Vec::new();
    for s in [50.0, 60.0] {
        results.extend(at(s, Some(CohesionScalingSpec::StressPreserving), &[(0.50, 0.40), (0.51, 0.41), (0.49, 0.39)]));
        results.extend(at(s, Some(CohesionScalingSpec::BondPreserving), &[(0.40, 0.50), (0.41, 0.51), (0.39, 0.49)]));
    }
    let rules = compare_field(&results, "fill.cohesion_scaling");
    let m: Vec<_> = rules.iter().filter(|c| c.quantity == "mixing_degree").collect();
    assert_eq!(m.len(), 2);
    for c in m {
        assert_eq!((c.a.as_str(), c.b.as_str()), ("StressPreserving", "BondPreserving"));
        assert!((c.difference - 0.1).abs() < 1e-12);
        assert_eq!(c.agreement, Agreement::Different);
    }
    // Each rule is a setting of its own across s.
    assert_eq!(analyse(&results).len(), 2);
}

#[test]
fn the_committed_table_places_the_shipped_studies() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let text = std::fs::read_to_string(root.join("reports/coarse_graining/invariance.ron")).unwrap();
    let table: InvarianceTable = ron::from_str(&text).unwrap();
    assert_eq!(table.version, TABLE_VERSION);
    assert_eq!(table.study, "studies/coarse_graining.ron");
    assert!(table.tested.len() >= 4 && table.tested.last().unwrap() / table.tested[0] >= 2.0, "{:?}", table.tested);
    assert!(table.replicates >= 3);
    let names: Vec<&str> = METRICS.iter().map(|m| m.name).collect();
    for name in ["mixing_degree", "sampling.excess_rsd", "porosity"] {
        assert!(table.entries.iter().any(|e| e.quantity == name), "{name} missing from the table");
    }
    for study in ["ci.ron", "paper.ron"] {
        let st = Study::load(&root.join("studies").join(study)).unwrap();
        let s: Vec<f64> = vec![st.points[0].scenario.fill.coarse_graining];
        let v = scale_validity(&table, &s, &names);
        assert_eq!(v.len(), names.len());
        for x in &v {
            let e = table.entries.iter().find(|e| e.quantity == x.quantity);
            let expect = match e {
                None => Standing::NotMeasured,
                Some(e) if e.invariant_up_to.is_some_and(|u| x.s <= u) => Standing::ShownInvariant,
                Some(e) if e.first_difference.is_some_and(|f| x.s >= f) => Standing::Differs,
                Some(_) => Standing::NotShown,
            };
            assert_eq!(x.standing, expect, "{study}: {x:?}");
        }
    }
}
