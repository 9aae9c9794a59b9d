//! The coarse-graining parts of a study's report: the invariance analysis of a study that runs
//! one setting at several s (`invariance.json`, the table `invariance.ron`, tables and plots),
//! and for every study the standing of its s against the committed table
//! (`reports/coarse_graining/invariance.ron`): `scale_validity.json` and a report section that
//! says plainly which compared quantities lie outside the range where they were shown invariant.

use granmix::findings::{Stat, METRICS};
use granmix::invariance::{
    analyse, compare_field, scale_validity, Agreement, InvarianceTable, SettingInvariance, Standing, QUANTITIES,
};
use granmix::io::charts::{write_chart, LineChart, Point, Series};
use granmix::study::{PointResult, PointStatus, Study};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The committed table other studies are judged against.
pub fn table_path() -> PathBuf {
    crate::project_root().join("reports").join("coarse_graining").join("invariance.ron")
}

/// Reads an invariance table.
pub fn read_table(path: &Path) -> granmix::Result<InvarianceTable> {
    Ok(granmix::io::documents::read_ron(path)?)
}

fn write_text(path: &Path, text: &str) -> granmix::Result<()> {
    Ok(granmix::io::atomic::write(path, text)?)
}

fn pm(s: &Stat) -> String {
    match s.se {
        Some(se) => format!("{:.4} ± {:.4}", s.mean, se),
        None => format!("{:.4} (n = {})", s.mean, s.n),
    }
}

fn label(quantity: &str) -> (&'static str, &'static str) {
    QUANTITIES.iter().find(|q| q.name == quantity).map_or(("?", "-"), |q| (q.label, q.unit))
}

fn range_text(lo: f64, up_to: Option<f64>) -> String {
    up_to.map_or("–".into(), |u| format!("{lo} … {u}"))
}

/// The setting an invariance table is made of: the one with the most s (the first of those).
fn main_setting(settings: &[SettingInvariance]) -> Option<&SettingInvariance> {
    let most = settings.iter().map(|s| s.s.len()).max()?;
    settings.iter().find(|s| s.s.len() == most)
}

/// The case of a study's first point, in words, for the table.
fn case_text(study: &Study) -> String {
    let b = &study.points[0].scenario;
    format!(
        "{} in the generated vessel × {}, {} kg, {} % API, {:?} fill, {}, {} s of mixing, {} sampling",
        match &b.mixer.stirrer {
            granmix::scenario::PartSpec::Generated(g) => format!("{g:?}"),
            _ => "an STL stirrer".into(),
        },
        b.mixer.scale,
        b.fill.total_mass,
        100.0 * b.fill.api_fraction,
        b.fill.mode,
        match &b.schedule {
            granmix::scenario::ScheduleSpec::Constant(r) => format!("{r} rpm"),
            _ => "a speed schedule".into(),
        },
        b.phases.mix,
        b.analysis.sampling.describe()
    )
}

/// Mean mixing curves per s of the setting with these coordinates (replicates averaged frame by
/// frame, error bars one standard error).
fn curves_by_s(results: &[PointResult], setting: &SettingInvariance) -> Vec<Series> {
    let mut out = Vec::new();
    for &s in &setting.s {
        let mut seen: Vec<&str> = Vec::new();
        let mut cs: Vec<&Vec<(f64, f64)>> = Vec::new();
        for r in results {
            let Some(sum) = r.summary() else { continue };
            let coords: std::collections::BTreeMap<String, String> = r
                .point
                .coords
                .iter()
                .filter(|(k, _)| !granmix::invariance::SCALE_FIELDS.contains(&k.as_str()))
                .map(|(k, v)| (k.clone(), v.label.clone()))
                .collect();
            if coords != setting.coords
                || r.point.scenario.fill.coarse_graining != s
                || seen.contains(&r.point.key.as_str())
            {
                continue;
            }
            seen.push(&r.point.key);
            cs.push(&sum.mixing_curve);
        }
        let len = cs.iter().map(|c| c.len()).min().unwrap_or(0);
        let points = (0..len)
            .map(|k| {
                let v: Vec<f64> = cs.iter().map(|c| c[k].1).collect();
                let st = Stat::of(&v).expect("at least one curve");
                Point { x: cs[0][k].0, y: st.mean, err: st.se }
            })
            .collect();
        out.push(Series { name: format!("s = {s}"), points });
    }
    out
}

/// Finished and failed runs per setting and s, with the first error of each: a setting whose
/// runs all failed has no row in the tables above, and this says why.
fn runs_per_setting(results: &[PointResult]) -> String {
    let mut rows: Vec<(String, f64, usize, usize, String)> = Vec::new();
    for r in results {
        let setting: Vec<String> = r
            .point
            .coords
            .iter()
            .filter(|(k, _)| !granmix::invariance::SCALE_FIELDS.contains(&k.as_str()))
            .map(|(k, v)| format!("{k}={}", v.label))
            .collect();
        let setting = if setting.is_empty() { "base".to_string() } else { setting.join("; ") };
        let s = r.point.scenario.fill.coarse_graining;
        let i = match rows.iter().position(|x| x.0 == setting && x.1 == s) {
            Some(i) => i,
            None => {
                rows.push((setting, s, 0, 0, String::new()));
                rows.len() - 1
            }
        };
        match &r.status {
            PointStatus::Done(_) => rows[i].2 += 1,
            PointStatus::Failed(e) => {
                rows[i].3 += 1;
                if rows[i].4.is_empty() {
                    rows[i].4 = e.chars().take(160).collect::<String>().replace('|', "/");
                }
            }
            PointStatus::Missing => {}
        }
    }
    let mut md = String::from(
        "### Runs per setting\n\n| setting | s | finished | failed | first error |\n|---|---|---|---|---|\n",
    );
    for (setting, s, done, failed, e) in rows {
        let _ = writeln!(md, "| {setting} | {s} | {done} | {failed} | {e} |");
    }
    md.push('\n');
    md
}

fn setting_name(s: &SettingInvariance) -> String {
    if s.coords.is_empty() {
        "base".into()
    } else {
        s.coords.iter().map(|(k, v)| format!("{}={v}", granmix::study::short_field(k))).collect::<Vec<_>>().join(", ")
    }
}

/// The section of a study whose settings run at several s, with its files; none when no setting
/// does.
pub fn invariance_section(study: &Study, results: &[PointResult], out: &Path) -> granmix::Result<Option<String>> {
    let settings = analyse(results);
    let Some(main) = main_setting(&settings) else { return Ok(None) };
    let rules = compare_field(results, "fill.cohesion_scaling");
    let json = serde_json::json!({ "settings": settings, "cohesion_scaling": rules });
    granmix::io::documents::write_json(&out.join("invariance.json"), &json)?;
    let version = results.iter().find_map(|r| r.summary()).map_or(String::new(), |s| s.granmix_version.clone());
    let file = study.file.strip_prefix(crate::project_root()).unwrap_or(&study.file).display().to_string();
    let table = InvarianceTable::from_setting(main, &file, &case_text(study), &version);
    let ron_text = ron::ser::to_string_pretty(&table, ron::ser::PrettyConfig::default()).map_err(|e| e.to_string())?;
    write_text(
        &out.join("invariance.ron"),
        &format!(
            "// Coarse-graining invariance ranges, written by `cargo xtask report {file}` from the runs of that study.\n\
             // Every study's report reads reports/coarse_graining/invariance.ron to say whether its s lies where the\n\
             // quantities it compares were shown invariant. Regenerate it with the study, never by hand.\n{ron_text}\n"
        ),
    )?;

    let mut md = String::new();
    let _ = writeln!(md, "## Coarse-graining invariance\n");
    let _ = writeln!(
        md,
        "Each coarser s compared with the finest, d = mean_s − mean_finest, se_d = √(se_s² + se_finest²): \
         *different* when |d| > 2 se_d, *equivalent* when |d| + 2 se_d < δ (the quantity's margin), *undecided* \
         otherwise and whenever a side has fewer than 2 replicates. A quantity is shown invariant up to the largest s \
         below which every tested s is equivalent. Runs with load warnings are left out. Data: `invariance.json`; \
         the ranges: `invariance.ron`.\n"
    );
    for setting in &settings {
        let _ = writeln!(md, "### Setting: {}\n", setting_name(setting));
        let mut head = String::from("| quantity | δ |");
        let mut rule = String::from("|---|---|");
        for s in &setting.s {
            let _ = write!(head, " s = {s} |");
            rule.push_str("---|");
        }
        let _ = writeln!(md, "{head} shown invariant | no difference | first difference |\n{rule}---|---|---|");
        for q in &setting.quantities {
            let (l, unit) = label(&q.quantity);
            let margin =
                QUANTITIES.iter().find(|x| x.name == q.quantity).map_or(String::new(), |x| x.margin.describe());
            let mut row = format!("| {l} [{unit}] | {margin} |");
            for s in &setting.s {
                match q.levels.iter().find(|x| x.s == *s) {
                    Some(x) if x.agreement == Agreement::Reference => {
                        let _ = write!(row, " {} |", pm(&x.stat));
                    }
                    Some(x) => {
                        let _ = write!(
                            row,
                            " {} (d {:+.4}{}, {}) |",
                            pm(&x.stat),
                            x.difference,
                            x.se.map_or(String::new(), |s| format!(" ± {s:.4}")),
                            x.agreement.text()
                        );
                    }
                    None => row.push_str(" – |"),
                }
            }
            let _ = writeln!(
                md,
                "{row} {} | {} | {} |",
                range_text(q.reference_s, q.invariant_up_to),
                range_text(q.reference_s, q.no_difference_up_to),
                q.first_difference.map_or("none".into(), |f| format!("s = {f}"))
            );
        }
        let _ = writeln!(md);
    }
    md.push_str(&runs_per_setting(results));
    if !rules.is_empty() {
        let _ = writeln!(md, "### Cohesion scaling rule\n");
        let _ = writeln!(
            md,
            "Settings that differ only in `fill.cohesion_scaling`, compared at each s by the same rule (d = A − B, δ at \
             B's mean).\n\n| quantity | s | A | B | A | B | d ± se_d | verdict |\n|---|---|---|---|---|---|---|---|"
        );
        for c in &rules {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {:+.4}{} | {} |",
                label(&c.quantity).0,
                c.s,
                c.a,
                c.b,
                pm(&c.stat_a),
                pm(&c.stat_b),
                c.difference,
                c.se.map_or(String::new(), |s| format!(" ± {s:.4}")),
                c.agreement.text()
            );
        }
        let _ = writeln!(md);
    }
    // Plots: every quantity against s, one series per setting; the mixing curves of the main setting.
    let mut figs = String::new();
    let mut add = |stem: &str, caption: &str, svg: String| -> granmix::Result<()> {
        write_chart(&out.join(stem), &svg)?;
        let _ = writeln!(figs, "![{caption}]({stem}.png)\n\n*{caption}* ([SVG]({stem}.svg))\n");
        Ok(())
    };
    let curves = curves_by_s(results, main);
    if curves.iter().any(|c| c.points.len() >= 2) {
        add(
            "cg_curves",
            &format!("Mixing degree during mixing per s ({}; cells as the study sets them)", setting_name(main)),
            LineChart {
                title: "Mixing degree curve per coarse-graining factor".into(),
                x_label: "time since mixing began [s]".into(),
                y_label: "mixing degree (eq. 3) [-]".into(),
                series: curves,
                y_range: None,
                x_categories: None,
                markers_only: false,
            }
            .svg(),
        )?;
    }
    for q in QUANTITIES {
        let series: Vec<Series> = settings
            .iter()
            .filter_map(|st| {
                let qi = st.quantities.iter().find(|x| x.quantity == q.name)?;
                let points: Vec<Point> =
                    qi.levels.iter().map(|l| Point { x: l.s, y: l.stat.mean, err: l.stat.se }).collect();
                (points.len() >= 2).then(|| Series { name: setting_name(st), points })
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        let stem = format!("cg_{}", q.name.replace('.', "_"));
        add(
            &stem,
            &format!("{} against the coarse-graining factor s", q.label),
            LineChart {
                title: format!("{} against s", q.label),
                x_label: "coarse-graining factor s [-]".into(),
                y_label: format!("{} [{}]", q.label, q.unit),
                series,
                y_range: None,
                x_categories: None,
                markers_only: false,
            }
            .svg(),
        )?;
    }
    let _ = writeln!(md, "### Plots\n\nError bars: one standard error over the replicates.\n\n{figs}");
    Ok(Some(md))
}

/// The report section on the study's s against the committed invariance table, with
/// `scale_validity.json`: for each quantity the findings compare, whether each s of the study lies
/// where it was shown invariant.
pub fn scale_section(study: &Study, out: &Path, table: &Path) -> granmix::Result<String> {
    let mut md = String::from("## Coarse-graining validity\n\n");
    let table = match read_table(table) {
        Ok(t) => t,
        Err(e) => {
            let _ = writeln!(md, "No invariance table ({e}): whether this study's s is fine enough is unknown.\n");
            return Ok(md);
        }
    };
    let mut s: Vec<f64> = study.points.iter().map(|p| p.scenario.fill.coarse_graining).collect();
    s.sort_by(f64::total_cmp);
    s.dedup();
    let quantities: Vec<&str> = METRICS.iter().map(|m| m.name).collect();
    let v = scale_validity(&table, &s, &quantities);
    granmix::io::documents::write_json(&out.join("scale_validity.json"), &v)?;
    let outside: Vec<&str> = {
        let mut q: Vec<&str> =
            v.iter().filter(|x| x.standing != Standing::ShownInvariant).map(|x| x.quantity.as_str()).collect();
        q.dedup();
        q
    };
    let tested: Vec<String> = table.tested.iter().map(|x| format!("{x}")).collect();
    let _ = writeln!(
        md,
        "The study runs at s = {}. The invariance table (`reports/coarse_graining/invariance.ron`, from `{}`: {}; \
         s = {}, at least {} replicates) says, for each quantity the findings compare:\n",
        s.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", "),
        table.study,
        table.case,
        tested.join(", "),
        table.replicates
    );
    if outside.is_empty() {
        let _ = writeln!(md, "**Every compared quantity lies in the range where it was shown invariant.**\n");
    } else {
        let _ = writeln!(
            md,
            "**This study's s lies outside the range where {} {} shown invariant: verdicts that rest on {} hold at this \
             coarse graining only, not for the real powder.**\n",
            outside.join(", "),
            if outside.len() == 1 { "was" } else { "were" },
            if outside.len() == 1 { "it" } else { "them" }
        );
    }
    let _ = writeln!(md, "| quantity | s | standing | what it means |\n|---|---|---|---|");
    for x in &v {
        let _ = writeln!(md, "| {} | {} | {:?} | {} |", x.quantity, x.s, x.standing, x.text);
    }
    let _ = writeln!(
        md,
        "\nThe ranges were measured for one case ({}); for other stirrers, fills or mixing times they are the \
         nearest measurement, not a proof.\n",
        table.case
    );
    Ok(md)
}
