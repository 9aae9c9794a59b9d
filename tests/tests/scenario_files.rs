//! Every scenario in `scenarios/` passes the check; every bad input in `tests/scenarios/bad/`
//! fails with the error its first line expects, naming the file.

use granmix::scenario::Scenario;
use std::path::{Path, PathBuf};

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_scenario_passes_the_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
    let all = files(&dir);
    assert!(all.len() >= 25, "the paper's cases are all there: {}", all.len());
    for f in all {
        let s = Scenario::load(&f).unwrap_or_else(|e| panic!("{e}"));
        let plan = s.plan(&f).unwrap_or_else(|e| panic!("{e}"));
        assert!(plan.particles.0 > 0 && plan.particles.1 > 0, "{}", f.display());
        assert!(plan.dt <= 0.2 * plan.rayleigh_time * (1.0 + 1e-12));
    }
}

#[test]
fn the_quickstart_is_small() {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/quickstart.ron");
    let plan = Scenario::load(&f).unwrap().plan(&f).unwrap();
    let minutes = plan.estimated_seconds() / 60.0;
    assert!(minutes < 3.0, "quickstart estimated at {minutes:.1} min");
}

#[test]
fn bad_inputs_give_clear_errors_naming_file_and_field() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/bad");
    let all = files(&dir);
    assert_eq!(all.len(), 43);
    let mut wrong = Vec::new();
    for f in all {
        let text = String::from_utf8_lossy(&std::fs::read(&f).unwrap()).into_owned();
        let expect = text.lines().next().unwrap().trim_start_matches("// expect:").trim().to_string();
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let Err(err) = Scenario::load(&f).and_then(|s| s.plan(&f).map(|_| ())) else {
            wrong.push(format!("{name} must fail"));
            continue;
        };
        let msg = err.to_string();
        eprintln!("{msg}");
        if !msg.contains(&name) {
            wrong.push(format!("error names the file: {msg}"));
        }
        if !msg.contains(&expect) {
            wrong.push(format!("{name}: expected `{expect}` in: {msg}"));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn a_byte_order_mark_is_skipped() {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/quickstart.ron");
    let text = format!("\u{feff}{}", std::fs::read_to_string(&f).unwrap());
    let s = Scenario::parse(&text, &f).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s, Scenario::load(&f).unwrap());
}

#[test]
fn the_contact_law_is_chosen_by_name() {
    use granmix::contact::{rolling::RollingModel, ContactLaw};
    let f = Path::new("law.ron");
    let world_law = |text: &str| {
        let s = Scenario::parse(text, f).unwrap_or_else(|e| panic!("{e}"));
        let plan = s.plan(f).unwrap_or_else(|e| panic!("{e}"));
        granmix::run::build_world(&s, &plan).unwrap().0.law
    };
    let tiny = granmix_tests::TINY_SCENARIO;
    assert_eq!(world_law(tiny), ContactLaw::paper());
    let body = tiny.trim_end().strip_suffix(')').unwrap();
    let named =
        format!(r#"{body} contact_law: (normal: "hertz", tangential: "mindlin", cohesion: "sjkr", rolling: "epsd2"))"#);
    assert_eq!(world_law(&named), ContactLaw::paper());
    let off = format!(r#"{body} contact_law: (tangential: "off", cohesion: "off", rolling: "off"))"#);
    assert_eq!(world_law(&off), ContactLaw::hertz_only());
    let rolling_off = format!(r#"{body} contact_law: (rolling: "off"))"#);
    assert_eq!(world_law(&rolling_off), ContactLaw { rolling: RollingModel::Off, ..ContactLaw::paper() });
    let liggghts_walls = format!(r#"{body} contact_law: (wall_rolling: "liggghts"))"#);
    assert_eq!(
        world_law(&liggghts_walls),
        ContactLaw { wall_rolling: granmix::contact::WallRollingRule::Liggghts, ..ContactLaw::paper() }
    );
    let bad_rule = format!(r#"{body} contact_law: (wall_rolling: "absolute"))"#);
    let e = Scenario::parse(&bad_rule, f).unwrap().plan(f).unwrap_err().to_string();
    assert!(e.contains("contact_law.wall_rolling: \"absolute\" is not a wall rolling rule; it must be one of \"relative\", \"liggghts\""), "{e}");
    let bad = format!(r#"{body} contact_law: (tangential: "coulomb"))"#);
    let e = Scenario::parse(&bad, f).unwrap().plan(f).unwrap_err().to_string();
    assert!(
        e.contains("law.ron: contact_law.tangential: \"coulomb\" is not a tangential model; it must be one of \"mindlin\", \"off\""),
        "{e}"
    );
}
