//! `granmix analyze` on a run directory: the indices re-derived from the saved frames equal the
//! ones the run computed live, the map is the bed as mixing ended, and the discharge is sampled.

use granmix::analysis::analyze_run;
use granmix::io::vti::read_cell_map_vti;
use granmix::io::vtu_read::read_pvd;

/// Column `name` of a CSV text, one string per row.
fn column(text: &str, name: &str) -> Vec<String> {
    let mut lines = text.lines();
    let k = lines.next().unwrap().split(',').position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    lines.map(|l| l.split(',').nth(k).unwrap().to_string()).collect()
}

#[test]
fn analysis_of_the_saved_frames_matches_the_live_run() {
    let r = crate::discharge::reference();
    let a = analyze_run(&r.dir).expect("the run directory is complete");
    let frames = read_pvd(&r.dir.join("particles.pvd")).unwrap();
    assert_eq!(a.frames.len(), frames.len());
    for f in &a.files {
        let len = std::fs::metadata(r.dir.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} written");
    }
    // The live time series and the re-analysis agree value for value (number basis: exact).
    let live = std::fs::read_to_string(r.dir.join("timeseries.csv")).unwrap();
    let again = std::fs::read_to_string(r.dir.join("mixing.csv")).unwrap();
    assert_eq!(column(&live, "mixing_degree"), column(&again, "mixing_degree"));
    assert_eq!(column(&live, "mixing_degree_normalised"), column(&again, "mixing_degree_normalised"));
    assert_eq!(column(&live, "lacey"), column(&again, "lacey_number"));
    assert!(column(&again, "mixing_degree").iter().any(|v| !v.is_empty()), "both powders were in");
    // The map shows the last frame before the outlet opened, and its cells are the index's cells.
    let t_open = 0.1 + 0.05 + 0.05;
    let t = a.map_time.expect("a frame before the discharge");
    assert!(t <= t_open + 1e-4 && t > t_open - 0.011, "map at {t} s");
    let at = a.frames.iter().find(|f| f.time == t).unwrap();
    let m = at.mixing.expect("mixing degree at the end of mixing");
    let map = read_cell_map_vti(&r.dir.join("mixing_map.vti")).unwrap();
    let cells: Vec<f64> = map.field("mixing_degree").unwrap().iter().copied().filter(|v| !v.is_nan()).collect();
    assert_eq!(cells.len(), m.cells);
    let mean = cells.iter().sum::<f64>() / cells.len() as f64;
    assert!((mean - m.mean).abs() < 1e-12, "{mean} vs {}", m.mean);
    // The discharge was sampled: ten samples, most of them a whole tenth of the few grams that left.
    let s = a.sampling.clone().expect("virtual sampling");
    assert_eq!(s.samples.len(), 10);
    let total: f64 = s.samples.iter().map(|x| x.mass).sum();
    assert!(total <= s.discharged_mass * (1.0 + 1e-12) && s.rsd.is_finite());
    assert!(s.short_samples >= 8, "the tenths of a few grams are lighter than the 1 g sample: {s:?}");
    assert!(s.floor_rsd_simulated > s.floor_rsd_real, "coarse parcels have the higher random floor");
    // Analysing again gives the same reports.
    let b = analyze_run(&r.dir).unwrap();
    assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
}

#[test]
fn a_run_stopped_before_the_api_came_in_is_analysed_without_indices() {
    // Layered filling feeds lactose first: stopped after 10 ms, no frame holds both powders.
    let text = r#"(
        name: "early",
        fill: (total_mass: 0.08, api_fraction: 0.1, coarse_graining: 60.0, mode: Layered),
        phases: (fill: 0.05, settle: 0.04, mix: 0.03, discharge: 0.0),
        output: (every: 0.005, checkpoint_every: 1.0),
    )"#;
    let d = std::env::temp_dir().join(format!("granmix-analyze-{}-early", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let s = granmix::scenario::Scenario::parse(text, std::path::Path::new("early.ron")).unwrap();
    let mut r = granmix::run::Runner::start_scenario(s, std::path::Path::new("early.ron"), &d).unwrap();
    let stop = std::sync::atomic::AtomicBool::new(false);
    let out = r.run(&stop, |p| stop.store(p.time >= 0.01, std::sync::atomic::Ordering::Relaxed)).unwrap();
    assert_eq!(out, granmix::run::Outcome::Stopped);
    let a = analyze_run(&d).expect("an early run is analysed too");
    assert!(!a.frames.is_empty());
    assert!(a.frames.iter().all(|f| f.mixing.is_none() && f.lacey.is_none()), "no API yet");
    assert!(a.sampling.is_none());
    assert!(!a.files.iter().any(|f| f == "mixing_curve.svg"), "no curve without values");
    assert!(d.join("analysis.json").exists());
}

#[test]
fn bad_frames_and_discharge_records_are_refused_with_the_file_named() {
    let r = crate::discharge::reference();
    let d = std::env::temp_dir().join(format!("granmix-analyze-{}-bad", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    // The frames, the scenario and the discharge (reports another test may be rewriting are
    // not needed).
    for e in std::fs::read_dir(&r.dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        if name.ends_with(".vtu") || ["particles.pvd", "scenario.ron", "discharge.csv"].contains(&name.as_str()) {
            std::fs::copy(r.dir.join(&name), d.join(&name)).unwrap();
        }
    }
    let csv = std::fs::read_to_string(d.join("discharge.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    lines[1] = lines[1].replacen(",0,", ",7,", 1).replacen(",1,", ",7,", 1);
    std::fs::write(d.join("discharge.csv"), lines.join("\n") + "\n").unwrap();
    let e = analyze_run(&d).unwrap_err().to_string();
    assert!(e.contains("discharge.csv") && e.contains("line 2"), "{e}");
}

#[test]
fn a_liggghts_dump_is_scored_by_the_same_functions() {
    use granmix::io::dump::read_dump;
    use granmix::mixing::degree::mixing_degree;
    use granmix::mixing::grid::{AnalysisGrid, CellCounts, PAPER_CELL};
    use granmix::mixing::Bed;
    // Two paper cells side by side: the first holds 3 type-1 and 1 type-2 atoms, the second 1 and
    // 3, so the global ratio is 1:1 and each cell scores 1 - |3 - 1| / 4 = 0.5.
    let mut text = String::from("ITEM: TIMESTEP\n1000\nITEM: NUMBER OF ATOMS\n8\nITEM: BOX BOUNDS ff ff ff\n");
    text.push_str("0 0.02\n0 0.01\n0 0.008\nITEM: ATOMS id type x y z radius\n");
    for (k, (ty, x)) in [(1, 0.001), (1, 0.003), (1, 0.005), (2, 0.007), (1, 0.011), (2, 0.013), (2, 0.015), (2, 0.017)]
        .iter()
        .enumerate()
    {
        text.push_str(&format!("{} {ty} {x} 0.005 0.004 0.0005\n", k + 1));
    }
    let path = std::env::temp_dir().join(format!("granmix-dump-{}.liggghts", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let frames = read_dump(&path).unwrap();
    let f = &frames[0];
    let tracer: Vec<bool> = f.species.iter().map(|&t| t == 2).collect();
    let mass = vec![1.0; f.position.len()];
    let bed = Bed { position: &f.position, mass: &mass, tracer: &tracer };
    let counts = CellCounts::bin(&AnalysisGrid::around(&f.position, PAPER_CELL), &bed);
    let m = mixing_degree(&counts, 2).unwrap();
    assert_eq!(m.cells, 2);
    assert!((m.mean - 0.5).abs() < 1e-15, "{m:?}");
}
