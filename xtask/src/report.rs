//! A study's report (`reports/NAME/`): `results.csv` and `results.json` (every point),
//! `findings.json`, and `report.md` with the scale and cost of the study, the findings table
//! (each of the paper's conclusions the study covers, judged by the rule of
//! `granmix::findings`), the tables and plots after the paper's (SVG and PNG).

use granmix::findings::{evaluate, setting_stats, Factors, Finding, Stat, Verdict, EQUIVALENCE_MARGIN, RULE};
use granmix::io::charts::{write_chart, BarChart, BarGroup, LineChart, Point, Series};
use granmix::io::tables::{write_table_with_columns, StudyPointColumns, StudyResultColumns};
use granmix::run::RunSummary;
use granmix::study::{PointResult, PointStatus, Study};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn write_text(path: &Path, text: &str) -> granmix::Result<()> {
    Ok(granmix::io::atomic::write(path, text)?)
}

/// `results.csv`: one row per point, the study's settings (by field, as labelled in the study)
/// between the columns that name the point and its figures.
pub fn write_results_csv(path: &Path, results: &[PointResult]) -> granmix::Result<()> {
    let mut fields: Vec<String> = Vec::new();
    for r in results {
        for k in r.point.coords.keys() {
            if !fields.contains(k) {
                fields.push(k.clone());
            }
        }
    }
    let rows: Vec<(StudyPointColumns, Vec<String>, StudyResultColumns)> = results
        .iter()
        .map(|r| {
            let p = &r.point;
            let point = StudyPointColumns {
                index: p.index,
                key: p.key.clone(),
                blocks: p.blocks.join("; "),
                replicate: p.replicate + 1,
                seed: p.scenario.seed,
                status: match &r.status {
                    PointStatus::Done(_) => "done",
                    PointStatus::Failed(_) => "failed",
                    PointStatus::Missing => "missing",
                }
                .into(),
            };
            let settings = fields.iter().map(|f| p.coords.get(f).map_or(String::new(), |v| v.label.clone())).collect();
            let s = r.summary();
            let sampling = s.and_then(|s| s.sampling.as_ref());
            let bed = s.and_then(|s| s.bed);
            let figures = StudyResultColumns {
                mixing_degree: s.and_then(|s| s.mixing_degree),
                mixing_degree_normalised: s.and_then(|s| s.mixing_degree_normalised),
                t90: s.and_then(|s| s.t90),
                lacey: s.and_then(|s| s.lacey),
                rsd_cells: s.and_then(|s| s.rsd_cells),
                uv_rsd: sampling.map(|x| x.rsd),
                uv_rsd_floor: sampling.map(|x| x.floor_rsd),
                uv_rsd_floor_real: sampling.map(|x| x.floor_rsd_real),
                uv_excess_rsd: sampling.map(|x| x.excess_rsd),
                sampled_fraction: sampling.map(|x| x.sampled_fraction),
                porosity: s.and_then(|s| s.porosity),
                torque_mean: s.and_then(|s| s.torque_mean),
                power_mean: s.and_then(|s| s.power_mean),
                energy_per_kg: s.and_then(|s| s.energy_per_kg),
                axis_fill_ratio: bed.map(|b| b.axis_fill_ratio),
                occupied_fraction: bed.map(|b| b.occupied_fraction),
                api_height_excess: bed.map(|b| b.api_height_excess),
                filled_mass: s.map(|s| s.filled_mass),
                wall_time: s.map(|s| s.wall_time_s),
                particle_steps_per_s: s.map(|s| s.particle_steps_per_s),
                parcels: p.parcels,
                cached: r.cached,
                error: match &r.status {
                    PointStatus::Failed(e) => e.clone(),
                    _ => String::new(),
                },
                warnings: s.map_or(String::new(), |s| s.warnings.join("; ")),
            };
            (point, settings, figures)
        })
        .collect();
    Ok(write_table_with_columns(path, &fields, &rows)?)
}

fn pm(s: &Stat, digits: usize) -> String {
    match s.se {
        Some(se) => format!("{:.*} ± {:.*}", digits, s.mean, digits, se),
        None => format!("{:.*} (n = {})", digits, s.mean, s.n),
    }
}

fn verdict_mark(v: &Verdict) -> &'static str {
    match v {
        Verdict::Reproduced => "**reproduced**",
        Verdict::NotReproduced => "**not reproduced**",
        Verdict::Inconclusive => "inconclusive",
        Verdict::NotCovered => "not covered",
    }
}

fn mixing(s: &RunSummary) -> Option<f64> {
    s.mixing_degree
}

/// A factor of a setting by name, as text.
fn factor(f: &Factors, name: &str) -> String {
    match name {
        "stirrer" => f.stirrer.clone(),
        "deflector" => f.deflector.clone(),
        "mass" => format!("{}", f.mass),
        "api" => format!("{}", f.api_fraction),
        "density" => format!("{}", f.density_ratio),
        "speed" => f.speed.clone(),
        "cohesion" => format!("{}", f.cohesion),
        _ => f.rest.clone(),
    }
}

const FACTOR_NAMES: [&str; 8] = ["stirrer", "deflector", "mass", "api", "density", "speed", "cohesion", "rest"];

/// The settings kept by `keep` that differ only in the factors named in `vary`: every other
/// factor at its most common value among them (the study's reference for that plot).
fn restrict(stats: &[(Factors, Stat)], keep: &dyn Fn(&Factors) -> bool, vary: &[&str]) -> Vec<(Factors, Stat)> {
    let kept: Vec<&(Factors, Stat)> = stats.iter().filter(|(f, _)| keep(f)).collect();
    let mut reference = Vec::new();
    for name in FACTOR_NAMES.iter().filter(|n| !vary.contains(n)) {
        let mut counts: Vec<(String, usize)> = Vec::new();
        for (f, _) in &kept {
            let v = factor(f, name);
            match counts.iter_mut().find(|c| c.0 == v) {
                Some(c) => c.1 += 1,
                None => counts.push((v, 1)),
            }
        }
        // The most common value; the first seen among equals.
        if let Some(best) = counts.iter().max_by(|a, b| a.1.cmp(&b.1).then(std::cmp::Ordering::Greater)) {
            reference.push((*name, best.0.clone()));
        }
    }
    kept.into_iter().filter(|(f, _)| reference.iter().all(|(n, v)| &factor(f, n) == v)).cloned().collect()
}

/// A grouped bar chart of `metric` over settings: categories by `cat`, groups by `group`.
fn bars(
    stats: &[(Factors, Stat)],
    keep: &dyn Fn(&Factors) -> bool,
    cat: &dyn Fn(&Factors) -> String,
    group: &dyn Fn(&Factors) -> String,
) -> Option<(Vec<String>, Vec<BarGroup>)> {
    let mut cats: Vec<String> = Vec::new();
    let mut groups: Vec<String> = Vec::new();
    for (f, _) in stats.iter().filter(|(f, _)| keep(f)) {
        if !cats.contains(&cat(f)) {
            cats.push(cat(f));
        }
        if !groups.contains(&group(f)) {
            groups.push(group(f));
        }
    }
    if cats.is_empty() || (cats.len() < 2 && groups.len() < 2) {
        return None;
    }
    let out = groups
        .iter()
        .map(|g| BarGroup {
            name: g.clone(),
            values: cats
                .iter()
                .map(|c| {
                    stats
                        .iter()
                        .find(|(f, _)| keep(f) && &cat(f) == c && &group(f) == g)
                        .map(|(_, s)| (s.mean, s.se.unwrap_or(0.0)))
                })
                .collect(),
        })
        .collect();
    Some((cats, out))
}

/// Series of `metric` against a numeric or categorical x, one series per `group`.
fn lines(
    stats: &[(Factors, Stat)],
    keep: &dyn Fn(&Factors) -> bool,
    x: &dyn Fn(&Factors) -> f64,
    group: &dyn Fn(&Factors) -> String,
) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    for (f, s) in stats.iter().filter(|(f, _)| keep(f)) {
        let g = group(f);
        let point = Point { x: x(f), y: s.mean, err: s.se };
        match out.iter_mut().find(|x| x.name == g) {
            Some(series) => series.points.push(point),
            None => out.push(Series { name: g, points: vec![point] }),
        }
    }
    for s in &mut out {
        s.points.sort_by(|a, b| a.x.total_cmp(&b.x));
    }
    out.retain(|s| s.points.len() >= 2);
    out
}

fn speed_x(label: &str) -> f64 {
    match label {
        "400/100/400" => 550.0,
        other => other.trim_end_matches(" rpm").parse().unwrap_or(f64::NAN),
    }
}

/// A line chart's SVG: series against x, with optional y range and category labels on x.
fn line_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: Vec<Series>,
    y_range: Option<(f64, f64)>,
    x_categories: Option<Vec<(f64, String)>>,
) -> String {
    LineChart {
        title: title.into(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        series,
        y_range,
        x_categories,
        markers_only: false,
    }
    .svg()
}

/// A grouped bar chart's SVG.
fn bar_svg(
    title: &str,
    y_label: &str,
    categories: Vec<String>,
    groups: Vec<BarGroup>,
    y_range: Option<(f64, f64)>,
) -> String {
    BarChart { title: title.into(), y_label: y_label.into(), categories, groups, y_range }.svg()
}

struct Figures<'a> {
    out: &'a Path,
    md: String,
}

impl Figures<'_> {
    fn add(&mut self, stem: &str, caption: &str, svg: String) -> granmix::Result<()> {
        write_chart(&self.out.join(stem), &svg)?;
        let _ = writeln!(self.md, "![{caption}]({stem}.png)\n\n*{caption}* ([SVG]({stem}.svg))\n");
        Ok(())
    }
}

/// A mixing curve: (time since mixing began [s], mixing degree [-]).
type Curve = Vec<(f64, f64)>;

/// Mean mixing curves of the settings kept, one series per setting (replicates averaged frame by
/// frame, error bars the standard error).
fn curves(results: &[PointResult], keep: &dyn Fn(&Factors) -> bool, name: &dyn Fn(&Factors) -> String) -> Vec<Series> {
    let mut groups: Vec<(String, Vec<&Curve>)> = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for r in results {
        let f = granmix::findings::factors(&r.point);
        let Some(s) = r.summary() else { continue };
        // A run shared by several points counts once.
        if !keep(&f) || seen.contains(&r.point.key.as_str()) {
            continue;
        }
        seen.push(&r.point.key);
        let n = name(&f);
        match groups.iter_mut().find(|g| g.0 == n) {
            Some(g) => g.1.push(&s.mixing_curve),
            None => groups.push((n, vec![&s.mixing_curve])),
        }
    }
    groups
        .into_iter()
        .map(|(name, cs)| {
            let len = cs.iter().map(|c| c.len()).min().unwrap_or(0);
            let points = (0..len)
                .map(|k| {
                    let v: Vec<f64> = cs.iter().map(|c| c[k].1).collect();
                    let n = v.len() as f64;
                    let mean = v.iter().sum::<f64>() / n;
                    let err = (v.len() >= 2)
                        .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / n.sqrt());
                    Point { x: cs[0][k].0, y: mean, err }
                })
                .collect();
            Series { name, points }
        })
        .collect()
}

/// Writes the report of `results` to `out`.
pub fn write(study: &Study, results: &[PointResult], out: &Path) -> granmix::Result<()> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create it ({e})", out.display()))?;
    // Plots of an earlier report that this one may not draw again.
    for entry in std::fs::read_dir(out).map_err(|e| format!("{}: {e}", out.display()))?.flatten() {
        let p = entry.path();
        if matches!(p.extension().and_then(|e| e.to_str()), Some("png" | "svg")) {
            let _ = std::fs::remove_file(&p);
        }
    }
    write_results_csv(&out.join("results.csv"), results)?;
    granmix::io::documents::write_json(&out.join("results.json"), results)?;
    // Runs whose figures are artefacts (a jam, an unstable contact) stay in the results table but
    // out of the findings and plots.
    let judged: Vec<PointResult> = results
        .iter()
        .map(|r| match r.summary() {
            Some(s) if !s.warnings.is_empty() => PointResult {
                status: PointStatus::Failed(format!("left out of the findings: {}", s.warnings.join("; "))),
                ..r.clone()
            },
            _ => r.clone(),
        })
        .collect();
    let results = &judged[..];
    let findings = evaluate(results);
    granmix::io::documents::write_json(&out.join("findings.json"), &findings)?;
    let md = markdown(study, results, &findings, out)?;
    write_text(&out.join("report.md"), &md)?;
    print_findings(&findings);
    println!("report: {}", out.join("report.md").display());
    Ok(())
}

/// Prints the findings table (for CI logs).
pub fn print_findings(findings: &[Finding]) {
    println!("{:>3}  {:<16}  claim", "#", "verdict");
    for f in findings {
        println!("{:>3}  {:<16}  {} ({})", f.id, f.verdict.text(), f.claim, f.source);
    }
}

fn markdown(study: &Study, results: &[PointResult], findings: &[Finding], out: &Path) -> granmix::Result<String> {
    let mut md = String::new();
    let spec = &study.spec;
    let _ = writeln!(md, "# Study `{}`\n", spec.name);
    if !spec.description.is_empty() {
        let _ = writeln!(md, "{}\n", spec.description.trim());
    }
    // Scale and cost.
    let done: Vec<&RunSummary> = results.iter().filter_map(|r| r.summary()).collect();
    let failed = results.iter().filter(|r| matches!(r.status, PointStatus::Failed(_))).count();
    let missing = results.iter().filter(|r| matches!(r.status, PointStatus::Missing)).count();
    let base = &study.points[0].scenario;
    let _ = writeln!(md, "## Scale and cost\n");
    let _ = writeln!(md, "| | |\n|---|---|");
    let _ = writeln!(md, "| study file | `{}` |", study.file.display());
    let settings = results.iter().filter(|r| r.point.replicate == 0).count();
    let replicates = if spec.blocks.iter().all(|b| b.replicates.is_none_or(|r| r == spec.replicates)) {
        format!("{} replicates", spec.replicates)
    } else {
        "the replicates their blocks set".to_string()
    };
    let _ = writeln!(
        md,
        "| points | {} ({settings} settings × {replicates}), {} finished, {failed} failed, {missing} not run |",
        results.len(),
        done.len()
    );
    match spec.similarity {
        Some(l) => {
            let _ = writeln!(
                md,
                "| geometric similarity | λ = {l}: every generated part × {l}, fill mass × {:.4}, stirrer speed × {:.4} (Froude number and fill level kept); masses and speeds below are the paper's |",
                l.powi(3),
                l.powf(-0.5)
            );
        }
        None => {
            let _ = writeln!(md, "| geometric similarity | none (the paper-sized chamber) |");
        }
    }
    let cg: std::collections::BTreeSet<String> =
        results.iter().map(|r| format!("{}", r.point.scenario.fill.coarse_graining)).collect();
    let _ = writeln!(md, "| coarse graining s | {} (paper: 6) |", cg.into_iter().collect::<Vec<_>>().join(", "));
    let mixes: std::collections::BTreeSet<String> =
        results.iter().map(|r| format!("{}", r.point.scenario.phases.mix)).collect();
    let _ = writeln!(md, "| mixing time | {} s (paper: 60 s) |", mixes.into_iter().collect::<Vec<_>>().join(", "));
    let parcels: Vec<usize> = results.iter().map(|r| r.point.parcels).collect();
    let _ = writeln!(
        md,
        "| parcels per run | {} – {} |",
        parcels.iter().min().unwrap_or(&0),
        parcels.iter().max().unwrap_or(&0)
    );
    let _ = writeln!(
        md,
        "| virtual UV/Vis samples | {} samples of {} from {} |",
        base.analysis.samples,
        base.analysis.sample_mass.map_or("each whole tenth".into(), |m| format!("{} g", m * 1e3)),
        base.analysis.sampling.describe()
    );
    let fractions: Vec<f64> = done.iter().filter_map(|s| s.sampling.as_ref().map(|x| x.sampled_fraction)).collect();
    if !fractions.is_empty() {
        let lo = fractions.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = fractions.iter().copied().fold(0.0, f64::max);
        let _ = writeln!(md, "| share of the batch sampled | {:.0} – {:.0} % |", 100.0 * lo, 100.0 * hi);
    }
    // Points that share a run count it once.
    let mut keys: Vec<&str> = Vec::new();
    let mut wall = 0.0;
    for r in results {
        if let Some(s) = r.summary() {
            if !keys.contains(&r.point.key.as_str()) {
                keys.push(&r.point.key);
                wall += s.wall_time_s;
            }
        }
    }
    let _ = writeln!(
        md,
        "| simulation wall time | {:.1} min summed over the {} distinct runs (the last attempt of each) |",
        wall / 60.0,
        keys.len()
    );
    let pss: Vec<f64> = done.iter().map(|s| s.particle_steps_per_s).filter(|v| v.is_finite()).collect();
    if !pss.is_empty() {
        let _ = writeln!(
            md,
            "| throughput | {:.2e} particle-steps/s per run (mean) |",
            pss.iter().sum::<f64>() / pss.len() as f64
        );
    }
    let _ = writeln!(md);
    // Findings.
    let _ = writeln!(md, "## Findings\n");
    let _ = writeln!(md, "Rule: {RULE} Equivalence margin δ = {EQUIVALENCE_MARGIN}.\n");
    let _ = writeln!(md, "| # | the paper's conclusion | source | verdict | checks |\n|---|---|---|---|---|");
    for f in findings {
        let checks: Vec<String> = f
            .checks
            .iter()
            .map(|c| {
                format!(
                    "{}: {:+.3}{} ({})",
                    c.what,
                    c.difference,
                    c.se.map_or(" (no se)".into(), |s| format!(" ± {s:.3}")),
                    c.verdict.text()
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            f.id,
            f.claim,
            f.source,
            verdict_mark(&f.verdict),
            if checks.is_empty() { f.detail.clone() } else { checks.join("; ") }
        );
    }
    let _ = writeln!(md);
    for f in findings.iter().filter(|f| !f.detail.is_empty() && !f.checks.is_empty()) {
        let _ = writeln!(md, "- ({}) {}", f.id, f.detail);
    }
    let _ = writeln!(md);
    // The invariance analysis first: a coarse-graining study's own table is then the one its
    // validity section reads.
    let invariance = crate::invariance_report::invariance_section(study, results, out)?;
    md.push_str(&crate::invariance_report::scale_section(study, out, &crate::invariance_report::table_path())?);
    // Tables and plots.
    let mut figs = Figures { out, md: String::new() };
    let stats_m = setting_stats(results, mixing);
    let _ = writeln!(md, "## Mixing degree of every setting\n");
    let _ = writeln!(md, "Mean ± standard error over the replicates (paper eq. 3, as mixing ended).\n");
    let _ = writeln!(md, "| stirrer | deflector | mass [kg] | API | density ratio | speed | cohesion | other | n | mixing degree |\n|---|---|---|---|---|---|---|---|---|---|");
    for (f, s) in &stats_m {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.0} % | {:.2} | {} | ×{} | {} | {} | {} |",
            f.stirrer,
            f.deflector,
            f.mass,
            100.0 * f.api_fraction,
            f.density_ratio,
            f.speed,
            f.cohesion,
            f.rest,
            s.n,
            pm(s, 3)
        );
    }
    let _ = writeln!(md);
    // Table 4 and Fig. 5 / Table 5 analogues.
    let plain = |f: &Factors| f.deflector == "none" && f.speed == "400 rpm";
    let sm = restrict(&stats_m, &plain, &["stirrer", "mass"]);
    if let Some((cats, groups)) = bars(&sm, &plain, &|f| f.stirrer.clone(), &|f| format!("{} kg", f.mass)) {
        figs.add(
            "table4_stirrers",
            "Mixing degree per stirrer and mass at 400 rpm (paper Table 4: 0.76/0.71/0.73/0.50 at 2 kg)",
            BarChart {
                title: "Mixing degree per stirrer (Table 4)".into(),
                y_label: "mixing degree (eq. 3) [-]".into(),
                categories: cats,
                groups,
                y_range: Some((0.0, 1.0)),
            }
            .svg(),
        )?;
    }
    let stats_rsd = setting_stats(results, |s| s.sampling.as_ref().map(|x| 100.0 * x.excess_rsd));
    let sr = restrict(&stats_rsd, &plain, &["stirrer", "mass"]);
    if let Some((cats, groups)) = bars(&sr, &plain, &|f| f.stirrer.clone(), &|f| format!("{} kg", f.mass)) {
        figs.add(
            "fig5_rsd",
            "Virtual UV/Vis excess RSD above the parcels' random floor per stirrer (paper Fig. 5: 1.9/3.2/2.7/15.2 %)",
            bar_svg("UV/Vis RSD above the random floor (Fig. 5)", "excess RSD [%]", cats, groups, None),
        )?;
    }
    let stats_por = setting_stats(results, |s| s.porosity);
    let sp = restrict(&stats_por, &plain, &["stirrer", "mass"]);
    if let Some((cats, groups)) = bars(&sp, &plain, &|f| f.stirrer.clone(), &|f| format!("{} kg", f.mass)) {
        figs.add(
            "table5_porosity",
            "Bed porosity as mixing ended per stirrer (paper Table 5: 0.44/0.50/0.48/0.55)",
            bar_svg("Porosity per stirrer (Table 5)", "porosity [-]", cats, groups, None),
        )?;
    }
    // Fig. 6: curves per stirrer at the lightest mass.
    let lightest = sm.iter().map(|(f, _)| f.mass).fold(f64::INFINITY, f64::min);
    let chosen: Vec<Factors> = sm.iter().filter(|(f, _)| f.mass == lightest).map(|(f, _)| f.clone()).collect();
    let series = curves(results, &|f| chosen.contains(f), &|f| f.stirrer.clone());
    if series.len() >= 2 {
        figs.add(
            "fig6_curves",
            &format!("Mixing degree over mixing time per stirrer at {lightest} kg (paper Fig. 6)"),
            LineChart {
                title: "Mixing degree over time (Fig. 6)".into(),
                x_label: "time since mixing began [s]".into(),
                y_label: "mixing degree [-]".into(),
                series,
                y_range: Some((0.0, 1.0)),
                x_categories: None,
                markers_only: false,
            }
            .svg(),
        )?;
    }
    // Fig. 8a: speed per mass.
    let pa = |f: &Factors| f.stirrer == "PA" && f.deflector == "none" && speed_x(&f.speed).is_finite();
    let s8a = restrict(&stats_m, &pa, &["speed", "mass"]);
    let series = lines(&s8a, &pa, &|f| speed_x(&f.speed), &|f| format!("{} kg", f.mass));
    if !series.is_empty() {
        let cats = vec![
            (100.0, "100 rpm".into()),
            (250.0, "250 rpm".into()),
            (400.0, "400 rpm".into()),
            (550.0, "400/100/400".into()),
        ];
        figs.add(
            "fig8a_speed",
            "Mixing degree against stirrer speed per mass, the 400/100/400 rpm scheme on the right (paper Fig. 8a)",
            line_svg("Speed (Fig. 8a)", "stirrer speed", "mixing degree [-]", series, None, Some(cats)),
        )?;
    }
    let k8b = |f: &Factors| f.stirrer == "PA" && f.deflector == "none" && f.speed == "400 rpm";
    let s8b = restrict(&stats_m, &k8b, &["api", "mass"]);
    let series = lines(&s8b, &k8b, &|f| 100.0 * f.api_fraction, &|f| format!("{} kg", f.mass));
    if !series.is_empty() {
        figs.add(
            "fig8b_ratio",
            "Mixing degree against API fraction per mass (paper Fig. 8b)",
            line_svg("API ratio (Fig. 8b)", "API mass fraction [%]", "mixing degree [-]", series, None, None),
        )?;
    }
    let k8c =
        |f: &Factors| f.stirrer == "PA" && f.deflector == "none" && (f.speed == "400 rpm" || f.speed == "400/100/400");
    let s8c = restrict(&stats_m, &k8c, &["density", "speed"]);
    let series = lines(&s8c, &k8c, &|f| f.density_ratio, &|f| f.speed.clone());
    if series.iter().any(|s| s.points.len() >= 2) && series.len() >= 2 {
        figs.add(
            "fig8c_density",
            "Mixing degree against density ratio, constant 400 rpm and 400/100/400 rpm (paper Fig. 8c)",
            line_svg(
                "Density ratio (Fig. 8c)",
                "API / excipient true density [-]",
                "mixing degree [-]",
                series,
                None,
                None,
            ),
        )?;
    }
    // The speeds the deflectors ran at: the bars compare each deflector with none at those.
    let deflector_speeds: Vec<String> =
        stats_m.iter().filter(|(g, _)| g.deflector != "none").map(|(g, _)| g.speed.clone()).collect();
    let k13 = |f: &Factors| f.stirrer == "PA" && deflector_speeds.contains(&f.speed);
    let s13 = restrict(&stats_m, &k13, &["deflector", "cohesion"]);
    if let Some((cats, groups)) =
        bars(&s13, &k13, &|f| f.deflector.clone(), &|f| format!("cohesion ×{}, {}", f.cohesion, f.speed))
    {
        figs.add(
            "fig13_deflectors",
            "Mixing degree per deflector and cohesion (paper Fig. 13)",
            BarChart {
                title: "Deflector and cohesion (Fig. 13)".into(),
                y_label: "mixing degree [-]".into(),
                categories: cats,
                groups,
                y_range: Some((0.0, 1.0)),
            }
            .svg(),
        )?;
    }
    if !figs.md.is_empty() {
        let _ = writeln!(md, "## Plots\n\nError bars: one standard error over the replicates.\n\n{}", figs.md);
    }
    if let Some(section) = invariance {
        md.push_str(&section);
    }
    // Failures.
    let fails: Vec<&PointResult> = results.iter().filter(|r| matches!(r.status, PointStatus::Failed(_))).collect();
    if !fails.is_empty() {
        let _ = writeln!(md, "## Failed points and runs left out\n\n| # | setting | error |\n|---|---|---|");
        for r in fails {
            if let PointStatus::Failed(e) = &r.status {
                let _ = writeln!(md, "| {} | {} | {} |", r.point.index, r.point.label(), e.replace('|', "/"));
            }
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md, "Data: `results.csv`, `results.json`, `findings.json`, `scale_validity.json`.");
    Ok(md)
}

/// `cargo xtask report STUDY [--from DIR]`: the report from finished run directories (a Slurm
/// folder's `runs/`, or a cache).
pub fn from_runs(study_file: &Path, from: Option<PathBuf>, out: Option<PathBuf>) -> granmix::Result<()> {
    let study = Study::load(study_file)?;
    let from = from.unwrap_or_else(crate::sweep::default_cache);
    let runs = if from.join("runs").is_dir() { from.join("runs") } else { from };
    let results = crate::sweep::collect(&study, &runs);
    let out = out.unwrap_or_else(|| crate::sweep::default_report_dir(&study));
    write(&study, &results, &out)
}
