//! The paper's findings judged on canned study results (no simulation): each verdict of the rule
//! (reproduced, not reproduced, inconclusive, not covered), the equivalence check, and the
//! similarity undone when points are grouped into settings.

use granmix::analysis::BedShape;
use granmix::findings::{evaluate, factors, setting_stats, Check, Expect, Finding, Verdict, EQUIVALENCE_MARGIN, RULE};
use granmix::scenario::{GeneratedPart, PartSpec, Scenario, ScheduleSpec};
use granmix::study::{AxisValue, PointResult, PointStatus, StudyPoint};
use granmix::summary::RunSummary;
use std::collections::BTreeMap;

use granmix_tests::canned_summary as summary;

/// The default scenario changed by `edit`.
fn scenario(edit: impl FnOnce(&mut Scenario)) -> Scenario {
    let mut s = Scenario::default();
    edit(&mut s);
    s
}

fn stirrer(part: GeneratedPart) -> impl FnOnce(&mut Scenario) {
    move |s| {
        s.mixer.stirrer = PartSpec::Generated(part);
        // The rotor–stator stirrer is the rotor with its stator.
        if part == GeneratedPart::Rotor {
            s.mixer.fixed.push(PartSpec::Generated(GeneratedPart::Stator));
        }
    }
}

/// A cache key of its own for every canned point: each stands for a run of its own.
fn next_key() -> String {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    format!("{:016x}", COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
}

/// A point of `scenario` with the coordinates `coords` (numbers), one replicate.
fn point(scenario: &Scenario, coords: &[(&str, f64)], replicate: u32) -> StudyPoint {
    let coords: BTreeMap<String, AxisValue> = coords
        .iter()
        .map(|&(f, v)| {
            (f.to_string(), AxisValue { json: serde_json::json!(v), label: format!("{v}"), number: Some(v) })
        })
        .collect();
    StudyPoint {
        index: 0,
        blocks: vec!["canned".into()],
        coords,
        replicate,
        scenario: scenario.clone(),
        key: next_key(),
        parcels: 0,
        steps: 0,
        particle_steps: 0.0,
        estimated_seconds: 0.0,
    }
}

/// One finished replicate of `scenario` per summary.
fn replicates(scenario: &Scenario, coords: &[(&str, f64)], summaries: Vec<RunSummary>) -> Vec<PointResult> {
    summaries
        .into_iter()
        .enumerate()
        .map(|(r, s)| PointResult {
            point: point(scenario, coords, r as u32),
            status: PointStatus::Done(Box::new(s)),
            cached: false,
            shared_fill: false,
        })
        .collect()
}

/// One finished replicate of `scenario` per mixing degree in `m`.
fn mixing(scenario: &Scenario, m: &[f64]) -> Vec<PointResult> {
    replicates(scenario, &[], m.iter().map(|&m| summary(m)).collect())
}

fn finding(all: &[Finding], id: u32) -> &Finding {
    let f = &all[id as usize - 1];
    assert_eq!(f.id, id);
    f
}

fn check<'a>(f: &'a Finding, what: &str) -> &'a Check {
    f.checks.iter().find(|c| c.what == what).unwrap_or_else(|| panic!("no check `{what}` in {:#?}", f.checks))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

#[test]
fn finding_1_reproduced_when_the_spiral_mixes_clearly_worse() {
    let mut r = mixing(&scenario(stirrer(GeneratedPart::Paddle)), &[0.90, 0.91, 0.92]);
    r.extend(mixing(&scenario(stirrer(GeneratedPart::ModifiedPaddle)), &[0.88, 0.89, 0.90]));
    r.extend(mixing(&scenario(stirrer(GeneratedPart::Rotor)), &[0.86, 0.87, 0.88]));
    r.extend(mixing(&scenario(stirrer(GeneratedPart::Spiral)), &[0.60, 0.61, 0.62]));
    let all = evaluate(&r);
    let f = finding(&all, 1);
    assert_eq!(f.verdict, Verdict::Reproduced, "{f:#?}");
    assert_eq!(f.checks.len(), 3);
    let pa = check(f, "PA − SP");
    assert!(close(pa.difference, 0.30), "{}", pa.difference);
    assert_eq!((pa.a.n, pa.b.n, pa.expect), (3, 3, Expect::Positive));
    // sd 0.01 on each side: se_d = √2 · 0.01/√3.
    assert!(close(pa.se.unwrap(), 0.01 * (2.0f64 / 3.0).sqrt()));
    assert!(close(check(f, "RS − SP").difference, 0.26));
    assert!(f.detail.contains("spread 0.0400"), "{}", f.detail);
    // The same data also give finding 4's plateau checks, but no t90: those are the only ones.
    assert_eq!(finding(&all, 4).checks.len(), 3);
    assert_eq!(finding(&all, 4).verdict, Verdict::Reproduced);
}

#[test]
fn finding_6_not_reproduced_when_100_rpm_mixes_better_than_400_rpm() {
    let mut r = mixing(&scenario(|s| s.schedule = ScheduleSpec::Constant(100.0)), &[0.90, 0.91, 0.92]);
    r.extend(mixing(&scenario(|s| s.schedule = ScheduleSpec::Constant(400.0)), &[0.70, 0.71, 0.72]));
    let all = evaluate(&r);
    let f = finding(&all, 6);
    assert_eq!(f.verdict, Verdict::NotReproduced, "{f:#?}");
    assert_eq!(f.checks.len(), 1);
    let c = check(f, "400 rpm − 100 rpm");
    assert!(close(c.difference, -0.20), "{}", c.difference);
    assert_eq!(c.verdict, Verdict::NotReproduced);
}

#[test]
fn finding_2_inconclusive_when_the_difference_is_within_two_standard_errors() {
    let mut r = mixing(&scenario(|s| s.fill.total_mass = 2.0), &[0.80, 0.85, 0.90]);
    r.extend(mixing(&scenario(|s| s.fill.total_mass = 4.0), &[0.81, 0.86, 0.91]));
    let all = evaluate(&r);
    let f = finding(&all, 2);
    assert_eq!(f.verdict, Verdict::Inconclusive, "{f:#?}");
    let c = check(f, "4 kg − 2 kg");
    assert!(close(c.difference, 0.01), "{}", c.difference);
    let se = c.se.unwrap();
    assert!(close(se, 0.05 * (2.0f64 / 3.0).sqrt()), "{se}");
    assert!(c.difference < 2.0 * se);
}

#[test]
fn one_replicate_per_setting_is_inconclusive_however_large_the_difference() {
    let mut r = mixing(&scenario(stirrer(GeneratedPart::Paddle)), &[0.90]);
    r.extend(mixing(&scenario(stirrer(GeneratedPart::Spiral)), &[0.30]));
    let all = evaluate(&r);
    let f = finding(&all, 1);
    assert_eq!(f.verdict, Verdict::Inconclusive, "{f:#?}");
    let c = check(f, "PA − SP");
    assert!(close(c.difference, 0.60));
    assert_eq!((c.se, c.a.sd, c.a.n), (None, None, 1));
}

#[test]
fn findings_without_points_are_not_covered_and_there_are_always_twelve() {
    let none = evaluate(&[]);
    assert_eq!(none.iter().map(|f| f.id).collect::<Vec<_>>(), (1..=12).collect::<Vec<_>>());
    for f in &none {
        assert_eq!(f.verdict, Verdict::NotCovered, "finding {}", f.id);
        assert!(f.checks.is_empty());
        assert!(f.detail.starts_with("Not covered: needs "), "{}", f.detail);
    }
    // Two stirrers only: findings 1 and 4 are judged, the rest stay not covered. A failed and a
    // missing point count for nothing.
    let mut r = mixing(&scenario(stirrer(GeneratedPart::Paddle)), &[0.90, 0.91]);
    r.extend(mixing(&scenario(stirrer(GeneratedPart::Spiral)), &[0.60, 0.61]));
    let mut failed = r[0].clone();
    failed.status = PointStatus::Failed("diverged".into());
    failed.point.scenario.fill.total_mass = 4.0;
    let mut missing = failed.clone();
    missing.status = PointStatus::Missing;
    r.extend([failed, missing]);
    let all = evaluate(&r);
    assert_eq!(all.len(), 12);
    for f in &all {
        let judged = f.id == 1 || f.id == 4;
        assert_eq!(f.verdict == Verdict::NotCovered, !judged, "finding {}: {:?}", f.id, f.verdict);
    }
    assert_eq!(finding(&all, 1).verdict, Verdict::Reproduced);
    assert!(RULE.contains("2 se_d") && RULE.contains(&format!("δ = {EQUIVALENCE_MARGIN}")));
    assert_eq!(Verdict::NotCovered.text(), "not covered");
}

/// Finding 12's data: PA at 400 rpm, no, U and fork deflectors at cohesion ×4 (well apart) and
/// no and fork deflector at cohesion ×1 (`low_none`, `low_fork`).
fn deflector_study(low_none: &[f64], low_fork: &[f64]) -> Vec<PointResult> {
    let with = |factor: f64, fixed: Option<GeneratedPart>| {
        scenario(|s| {
            s.materials.cohesion_factor = factor;
            s.mixer.fixed = fixed.map(PartSpec::Generated).into_iter().collect();
        })
    };
    let mut r = mixing(&with(4.0, None), &[0.699, 0.700, 0.701]);
    r.extend(mixing(&with(4.0, Some(GeneratedPart::DeflectorU)), &[0.799, 0.800, 0.801]));
    r.extend(mixing(&with(4.0, Some(GeneratedPart::DeflectorFork)), &[0.899, 0.900, 0.901]));
    r.extend(mixing(&with(1.0, None), low_none));
    r.extend(mixing(&with(1.0, Some(GeneratedPart::DeflectorFork)), low_fork));
    r
}

#[test]
fn finding_12_fork_equals_none_at_low_cohesion_only_with_tight_data() {
    let tight = evaluate(&deflector_study(&[0.899, 0.900, 0.901], &[0.901, 0.902, 0.903]));
    let f = finding(&tight, 12);
    assert_eq!(f.checks.len(), 4, "{:#?}", f.checks);
    for what in ["cohesion ×4: U − none", "cohesion ×4: fork − none", "cohesion ×4: fork − U"] {
        assert_eq!(check(f, what).verdict, Verdict::Reproduced, "{what}");
    }
    let eq = check(f, "cohesion ×1: fork − none ≈ 0");
    assert_eq!((eq.expect, eq.verdict), (Expect::Equivalent, Verdict::Reproduced));
    assert!(close(eq.difference, 0.002), "{}", eq.difference);
    assert_eq!(f.verdict, Verdict::Reproduced);

    let noisy = evaluate(&deflector_study(&[0.88, 0.90, 0.92], &[0.87, 0.90, 0.93]));
    let f = finding(&noisy, 12);
    let eq = check(f, "cohesion ×1: fork − none ≈ 0");
    assert!(close(eq.difference, 0.0), "{}", eq.difference);
    assert!(eq.se.unwrap() * 2.0 > EQUIVALENCE_MARGIN);
    assert_eq!(eq.verdict, Verdict::Inconclusive);
    assert_eq!(f.verdict, Verdict::Inconclusive);

    // A fork far above none at low cohesion is a difference the paper says is not there.
    let apart = evaluate(&deflector_study(&[0.799, 0.800, 0.801], &[0.899, 0.900, 0.901]));
    let f = finding(&apart, 12);
    assert_eq!(check(f, "cohesion ×1: fork − none ≈ 0").verdict, Verdict::NotReproduced);
    assert_eq!(f.verdict, Verdict::NotReproduced);
    // Finding 11 has no bed shape to judge.
    assert_eq!(finding(&apart, 11).verdict, Verdict::NotCovered);
}

#[test]
fn similarity_is_undone_before_points_are_compared() {
    // λ = 0.5: 2 kg × λ³ = 0.25 kg, 400 rpm × λ^(-1/2) = 400 √2 rpm.
    let small = |mass: f64| {
        scenario(|s| {
            s.mixer.scale = 0.5;
            s.fill.total_mass = mass;
            s.schedule = ScheduleSpec::Constant(400.0 * 2f64.sqrt());
        })
    };
    let f = factors(&point(&small(0.25), &[("fill.total_mass", 2.0), ("seed", 7.0)], 0));
    assert_eq!((f.mass, f.speed.as_str(), f.rpm), (2.0, "400 rpm", Some(400.0)));
    assert_eq!((f.stirrer.as_str(), f.deflector.as_str(), f.cohesion, f.rest.as_str()), ("PA", "none", 1.0, ""));
    assert!(close(f.density_ratio, 1.102532), "{}", f.density_ratio);
    let three = scenario(|s| {
        s.mixer.scale = 0.5;
        let k = 2f64.sqrt();
        s.schedule = ScheduleSpec::Phases {
            phases: vec![(400.0 * k, 10.0), (100.0 * k, 10.0), (400.0 * k, 10.0)],
            acceleration: None,
        };
    });
    assert_eq!(factors(&point(&three, &[], 0)).speed, "400/100/400");

    // The scaled 2 and 4 kg points meet as the paper's 2 and 4 kg; a coarser grained point is
    // another setting, compared with neither.
    let coarse = [("fill.coarse_graining", 8.0)];
    let mut r = mixing(&small(0.25), &[0.80, 0.81, 0.82]);
    r.extend(mixing(&small(0.5), &[0.90, 0.91, 0.92]));
    r.extend(replicates(&small(0.5), &coarse, vec![summary(0.5), summary(0.5)]));
    let all = evaluate(&r);
    let f = finding(&all, 2);
    assert_eq!(f.checks.len(), 1, "{:#?}", f.checks);
    let c = check(f, "base: 4 kg − 2 kg");
    assert!(close(c.difference, 0.10), "{}", c.difference);
    assert_eq!(c.verdict, Verdict::Reproduced);
}

#[test]
fn finding_7_gain_of_the_varying_speed_is_larger_at_2_kg() {
    let at = |mass: f64, schedule: ScheduleSpec| {
        scenario(|s| {
            s.fill.total_mass = mass;
            s.schedule = schedule;
        })
    };
    let vary = ScheduleSpec::ThreePhase { time_scale: 1.0 };
    let mut r = mixing(&at(2.0, vary.clone()), &[0.899, 0.900, 0.901]);
    r.extend(mixing(&at(2.0, ScheduleSpec::Constant(400.0)), &[0.799, 0.800, 0.801]));
    r.extend(mixing(&at(4.0, vary), &[0.869, 0.870, 0.871]));
    r.extend(mixing(&at(4.0, ScheduleSpec::Constant(400.0)), &[0.849, 0.850, 0.851]));
    let all = evaluate(&r);
    let f = finding(&all, 7);
    assert_eq!(f.checks.len(), 3, "{:#?}", f.checks);
    assert!(close(check(f, "2 kg: 400/100/400 − 400 rpm").difference, 0.10));
    assert!(close(check(f, "4 kg: 400/100/400 − 400 rpm").difference, 0.02));
    let gain = check(f, "gain at 2 kg − gain at 4 kg");
    assert!(close(gain.difference, 0.08), "{}", gain.difference);
    // se of the gains' difference from all four settings, sd 0.001 each: 2 · 0.001/√3.
    assert!(close(gain.se.unwrap(), 2.0 * 0.001 / 3f64.sqrt()), "{:?}", gain.se);
    assert_eq!(f.verdict, Verdict::Reproduced);
}

#[test]
fn finding_10_one_sample_check_of_the_axis_fill_ratio() {
    let bed = |axis: f64| {
        let mut s = summary(0.9);
        s.bed = Some(BedShape { axis_fill_ratio: axis, bed_top: 0.05, occupied_fraction: 0.4, api_height_excess: 0.0 });
        s
    };
    let pa = scenario(|_| {});
    let all = evaluate(&replicates(&pa, &[], vec![bed(0.60), bed(0.62), bed(0.64)]));
    let f = finding(&all, 10);
    assert_eq!(f.verdict, Verdict::Reproduced, "{f:#?}");
    let c = &f.checks[0];
    assert!(close(c.difference, 0.38), "{}", c.difference);
    assert_eq!((c.a.n, c.a.mean, c.b.n), (0, 1.0, 3));
    // A full axis region (ratio above 1 by far) contradicts the claim.
    let all = evaluate(&replicates(&pa, &[], vec![bed(1.20), bed(1.21), bed(1.22)]));
    assert_eq!(finding(&all, 10).verdict, Verdict::NotReproduced);
}

#[test]
fn a_run_shared_by_two_points_counts_once() {
    // The same run (one key) reached from two blocks: n stays the number of runs.
    let s = scenario(|_| {});
    let mut r = mixing(&s, &[0.70, 0.72]);
    let copies: Vec<PointResult> = r.iter().map(|x| PointResult { cached: true, ..x.clone() }).collect();
    r.extend(copies);
    let stats = setting_stats(&r, |s| s.mixing_degree);
    assert_eq!(stats.len(), 1);
    assert_eq!(stats[0].1.n, 2);
    assert!((stats[0].1.se.unwrap() - 0.01).abs() < 1e-12);
}

#[test]
fn replicates_that_agree_exactly_are_inconclusive() {
    let mut r = mixing(&scenario(stirrer(GeneratedPart::Paddle)), &[0.8, 0.8]);
    r.extend(mixing(&scenario(stirrer(GeneratedPart::Spiral)), &[0.5, 0.5]));
    let f = &evaluate(&r)[0];
    assert_eq!(f.checks.len(), 1);
    assert_eq!(f.checks[0].se, Some(0.0));
    assert_eq!(f.checks[0].verdict, Verdict::Inconclusive);
}
