//! Guard of the stirred ensemble parity with LIGGGHTS at a size CI affords (`cargo xtask ensemble`,
//! `docs/validation.md`, "Stirred parity as ensembles"): three granmix members of the LIGGGHTS
//! gap model at 400 rpm (the ensemble's first three seeds), stirred 0.1 s instead of 0.2 s,
//! against the eight LIGGGHTS members committed in `reports/ensemble/ensemble.json`. Over
//! 0.05–0.1 s of mixing the kinetic energy must agree within three standard errors of the
//! difference and 5 %, the contacts per particle (overlapping pairs; LIGGGHTS's counted from its
//! dumped positions) within three standard errors and 3 %, and the paddle torque within three
//! standard errors and 20 % (the ensemble
//! measured granmix's torque 8 % below LIGGGHTS's over 0.05–0.2 s, p = 0.06: not significant,
//! but not zero either).

use granmix::run::{Outcome, Runner};
use granmix::scenario::{Scenario, ScheduleSpec};
use std::path::Path;
use std::sync::atomic::AtomicBool;

const WINDOW: (f64, f64) = (0.05, 0.1);

fn mean_var(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0))
}

/// Per member, the window means of (torque, kinetic energy) from `(t, torque, KE)` rows.
fn window_means(series: &[Vec<(f64, f64, f64)>]) -> (Vec<f64>, Vec<f64>) {
    series
        .iter()
        .map(|s| {
            let rows: Vec<_> = s.iter().filter(|r| r.0 >= WINDOW.0 - 1e-9 && r.0 <= WINDOW.1 + 1e-9).collect();
            let n = rows.len() as f64;
            (rows.iter().map(|r| r.1).sum::<f64>() / n, rows.iter().map(|r| r.2).sum::<f64>() / n)
        })
        .unzip()
}

#[test]
fn a_short_stirred_ensemble_agrees_with_the_liggghts_members() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("reports/ensemble/ensemble.json")).unwrap()).unwrap();
    let liggghts: Vec<Vec<(f64, f64, f64)>> = serde_json::from_value(json["liggghts_series"].clone()).unwrap();
    assert_eq!(liggghts.len(), 8);
    let model_file = root.join("data/liggghts-stir/model.ron");
    let model = Scenario::load(&model_file).unwrap().with_absolute_paths(&model_file);
    let liggghts_contacts: Vec<Vec<(f64, f64)>> = serde_json::from_value(json["liggghts_contacts"].clone()).unwrap();
    assert_eq!(liggghts_contacts.len(), 8);
    let mut granmix = Vec::new();
    let mut granmix_contacts = Vec::new();
    for k in 0..3u64 {
        let dir = granmix_tests::fresh_temp_path("ensemble", &k.to_string());
        let mut s = model.clone();
        s.name = format!("ensemble-{k}");
        s.schedule = ScheduleSpec::Constant(400.0);
        s.seed = 1000 + k;
        s.phases.mix = WINDOW.1;
        let mut r = Runner::start_scenario(s, &model_file, &dir).unwrap();
        assert_eq!(r.run(&AtomicBool::new(false), |_| {}).unwrap(), Outcome::Finished);
        let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
        let (ct, cp, ck, cq) = (col("time_s"), col("phase"), col("kinetic_energy_J"), col("stirrer_torque_Nm"));
        let (cc, ce, ca) = (col("contacts"), col("excipient_parcels"), col("api_parcels"));
        let mix_start = model.phases.fill + model.phases.settle;
        let fields: Vec<Vec<&str>> =
            lines.map(|l| l.split(',').collect::<Vec<_>>()).filter(|f| f[cp] == "mix").collect();
        let rows: Vec<(f64, f64, f64)> = fields
            .iter()
            .map(|f| {
                (f[ct].parse::<f64>().unwrap() - mix_start, f[cq].parse::<f64>().unwrap().abs(), f[ck].parse().unwrap())
            })
            .collect();
        let per_particle = |f: &Vec<&str>| {
            let n = f[ce].parse::<f64>().unwrap() + f[ca].parse::<f64>().unwrap();
            2.0 * f[cc].parse::<f64>().unwrap() / n
        };
        // The contacts in the same layout as the torque rows: (t, contacts, unused).
        granmix_contacts.push(rows.iter().zip(&fields).map(|(r, f)| (r.0, per_particle(f), 0.0)).collect::<Vec<_>>());
        granmix.push(rows);
        let _ = std::fs::remove_dir_all(&dir);
    }
    let (gt, gk) = window_means(&granmix);
    let (lt, lk) = window_means(&liggghts);
    let (gc, _) = window_means(&granmix_contacts);
    let liggghts_contacts: Vec<Vec<(f64, f64, f64)>> =
        liggghts_contacts.iter().map(|s| s.iter().map(|&(t, c)| (t, c, 0.0)).collect()).collect();
    let (lc, _) = window_means(&liggghts_contacts);
    for (name, g, l, relative) in
        [("kinetic energy", &gk, &lk, 0.05), ("contacts per particle", &gc, &lc, 0.03), ("torque", &gt, &lt, 0.20)]
    {
        let ((mg, vg), (ml, vl)) = (mean_var(g), mean_var(l));
        let se = (vg / g.len() as f64 + vl / l.len() as f64).sqrt();
        let d = mg - ml;
        eprintln!("{name}: granmix {mg:.5} vs LIGGGHTS {ml:.5}: {:+.1} %, {:.2} se", 100.0 * d / ml, d / se);
        assert!(d.abs() < 3.0 * se, "{name}: {d} is more than 3 se ({se})");
        assert!((d / ml).abs() < relative, "{name}: {:+.1} %", 100.0 * d / ml);
    }
}
