//! No value of any field makes a scenario panic: every float field of a full scenario (every
//! option filled in, each kind of speed schedule, a fixed and a rule-derived time step) set to
//! NaN, ±inf, 0, a negative value or 10³⁰⁰, and every integer field set to 0, is either refused
//! with an error naming the file or planned into a run with a finite, positive time step, step
//! count and cost. The fields are found by walking the scenario's serialisation, so a field added
//! later is covered without editing this test.

use granmix::powders::{stainless_steel, Powder};
use granmix::scenario::{PowderSpec, Scenario, ScheduleSpec};
use serde_json::Value;
use std::path::Path;

/// A value no scenario holds, exactly representable, to find a field in the RON text.
const SENTINEL: f64 = 1234567.125;

fn powder_spec(p: &Powder) -> PowderSpec {
    PowderSpec {
        diameter: Some(p.diameter),
        true_density: Some(p.true_density),
        bulk_density: Some(p.bulk_density),
        youngs_modulus: Some(p.youngs_modulus),
        poisson_ratio: Some(p.poisson_ratio),
        self_interaction: Some(p.self_interaction),
        wall_interaction: Some(p.wall_interaction),
        cohesion_energy_density: Some(p.self_interaction.cohesion_energy_density),
        wall_cohesion_energy_density: Some(p.wall_interaction.cohesion_energy_density),
        size_spread: 0.0,
    }
}

/// Scenarios with every optional field given, one per schedule kind and time-step rule.
fn full_scenarios() -> Vec<Scenario> {
    let mut base = Scenario::default();
    base.fill.density_ratio = Some(1.2);
    base.phases.discharge_rpm = Some(200.0);
    base.materials.excipient = powder_spec(&Powder::spherolac_100());
    base.materials.api = powder_spec(&Powder::ascorbic_acid());
    base.materials.excipient_api = Some(Powder::ascorbic_acid().self_interaction);
    base.materials.wall = Some(stainless_steel());
    base.materials.air_drag = 0.5;
    base.materials.rolling_friction_factor = 1.5;
    base.materials.wall_cohesion_factor = 2.0;
    base.limits.max_tip_speed = 25.0;
    base.limits.max_parcels = 60_000_000;
    let mut all = Vec::new();
    for schedule in [
        ScheduleSpec::Constant(400.0),
        ScheduleSpec::Phases { phases: vec![(400.0, 1.0), (100.0, 2.0)], acceleration: Some(1000.0) },
        ScheduleSpec::ThreePhase { time_scale: 0.5 },
    ] {
        for dt in [None, Some(1e-6)] {
            let mut s = base.clone();
            s.schedule = schedule.clone();
            s.time_step.dt = dt;
            all.push(s);
        }
    }
    all
}

/// Paths (object keys and array indices) of every number in `v`, with whether it is a float.
fn numbers(v: &Value, path: &mut Vec<Value>, out: &mut Vec<(Vec<Value>, bool)>) {
    match v {
        Value::Number(n) => out.push((path.clone(), n.is_f64())),
        Value::Array(a) => {
            for (k, x) in a.iter().enumerate() {
                path.push(Value::from(k));
                numbers(x, path, out);
                path.pop();
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                path.push(Value::from(k.as_str()));
                numbers(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn at<'a>(v: &'a mut Value, path: &[Value]) -> &'a mut Value {
    path.iter().fold(v, |v, key| match key {
        Value::String(k) => &mut v[k.as_str()],
        Value::Number(k) => &mut v[k.as_u64().unwrap() as usize],
        _ => unreachable!(),
    })
}

fn label(path: &[Value]) -> String {
    path.iter().map(|k| k.to_string().trim_matches('"').to_string()).collect::<Vec<_>>().join(".")
}

/// The scenario's RON text with the field at `path` set to `value` (written as RON: `NaN`, `inf`).
fn with_value(json: &Value, path: &[Value], value: &str) -> String {
    let mut v = json.clone();
    if let Ok(integer) = value.parse::<u64>() {
        *at(&mut v, path) = Value::from(integer);
        return ron::to_string(&serde_json::from_value::<Scenario>(v).unwrap()).unwrap();
    }
    *at(&mut v, path) = Value::from(SENTINEL);
    let s: Scenario = serde_json::from_value(v).unwrap();
    let text = ron::to_string(&s).unwrap();
    let needle = format!("{SENTINEL}");
    assert_eq!(text.matches(&needle).count(), 1, "{} in {text}", label(path));
    text.replace(&needle, value)
}

#[test]
fn no_value_of_any_field_panics() {
    let file = Path::new("fields.ron");
    let (mut checked, mut planned) = (0, 0);
    let mut failures = Vec::new();
    for scenario in full_scenarios() {
        let base = scenario.plan(file).unwrap_or_else(|e| panic!("the full scenario plans: {e}"));
        assert!(base.dt > 0.0);
        let json = serde_json::to_value(&scenario).unwrap();
        let mut found = Vec::new();
        numbers(&json, &mut Vec::new(), &mut found);
        assert!(found.len() > 40, "{} numbers", found.len());
        for (path, float) in found {
            let values: &[&str] = if float { &["NaN", "inf", "-inf", "0.0", "-1.5", "1e300"] } else { &["0"] };
            for value in values {
                let text = with_value(&json, &path, value);
                checked += 1;
                let outcome = std::panic::catch_unwind(|| {
                    Scenario::parse(&text, file)
                        .and_then(|s| s.plan(file))
                        .map(|p| (p.dt, p.steps, p.estimated_seconds(), p.disk_bytes, p.particles, p.rayleigh_time))
                });
                let what = format!("{} = {value}", label(&path));
                match outcome {
                    Err(_) => failures.push(format!("{what}: panicked")),
                    Ok(Err(e)) => {
                        if !e.to_string().contains("fields.ron") {
                            failures.push(format!("{what}: the error does not name the file: {e}"));
                        }
                    }
                    Ok(Ok((dt, steps, seconds, disk, particles, rayleigh))) => {
                        planned += 1;
                        let sane = dt > 0.0
                            && dt.is_finite()
                            && dt <= 0.4 * rayleigh
                            && steps > 0
                            && (steps as f64) < 1e11
                            && seconds.is_finite()
                            && disk.is_finite()
                            && particles.0 > 0
                            && particles.1 > 0;
                        if !sane {
                            failures.push(format!(
                                "{what}: planned into nonsense: dt {dt}, {steps} steps, {seconds} s, {disk} bytes, \
                                 {particles:?} parcels"
                            ));
                        }
                    }
                }
            }
        }
    }
    eprintln!("{checked} values tried, {planned} planned, the rest refused");
    assert!(checked > 1000, "{checked} values tried");
    assert!(failures.is_empty(), "{} of {checked}:\n{}", failures.len(), failures.join("\n"));
}
