//! The diagnosis report: `report.md`, `gap.json`, and plots as SVG and PNG.

use super::dataset::Dataset;
use super::GapResult;
use crate::io::charts::{write_chart, BarChart, BarGroup, LineChart, Point, Series};
use std::fmt::Write as _;
use std::path::Path;

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{:.0} %", 100.0 * x)
    } else {
        "n/a".into()
    }
}

/// Writes the report of `r` into `out`.
pub fn write(r: &GapResult, data: &Dataset, out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let d = &r.diagnosis;
    let w = &d.r#where;
    crate::io::documents::write_json(&out.join("gap.json"), r).map_err(|e| e.to_string())?;
    let chart = |stem: &str, svg: String| -> Result<(), String> {
        write_chart(&out.join(stem), &svg).map(|_| ()).map_err(|e| e.to_string())
    };

    // Largest residuals.
    let top: Vec<_> = w.residuals.iter().take(12).collect();
    chart(
        "residuals",
        BarChart {
            title: "Largest standardised residuals (measured − model) / σ".into(),
            y_label: "z [-]".into(),
            categories: top
                .iter()
                .map(|x| format!("{}: {}", r.input.conditions[x.cell.condition], x.cell.feature))
                .collect(),
            groups: vec![BarGroup {
                name: "base model".into(),
                values: top.iter().map(|x| Some((x.z, 0.0))).collect(),
            }],
            y_range: None,
        }
        .svg(),
    )?;
    // Candidates: held-out gap reduction with its interval.
    chart(
        "candidates",
        BarChart {
            title: "Held-out gap reduction by candidate (5–95 % bootstrap)".into(),
            y_label: "gap reduction [-]".into(),
            categories: d.candidates.iter().map(|c| c.name.clone()).collect(),
            groups: vec![BarGroup {
                name: "1 − G_e / G_0 on withheld groups".into(),
                values: d
                    .candidates
                    .iter()
                    .map(|c| {
                        let half = 0.5 * (c.gap_reduction_interval.1 - c.gap_reduction_interval.0);
                        Some((c.gap_reduction.max(-2.0), half))
                    })
                    .collect(),
            }],
            y_range: None,
        }
        .svg(),
    )?;
    // Vertical API profile of snapshots, measured against the model.
    let mut profile_series = Vec::new();
    for (ci, name) in r.input.conditions.iter().enumerate() {
        let slabs: Vec<_> =
            w.residuals.iter().filter(|x| x.cell.condition == ci && x.cell.feature.contains(".slab")).collect();
        if slabs.is_empty() {
            continue;
        }
        let slab_no = |f: &str| f.rsplit("slab").next().and_then(|k| k.parse::<f64>().ok()).unwrap_or(0.0);
        let mut measured: Vec<Point> = slabs
            .iter()
            .map(|x| Point { x: slab_no(&x.cell.feature), y: x.cell.measured, err: Some(x.cell.sigma_meas) })
            .collect();
        let mut sim: Vec<Point> = slabs
            .iter()
            .map(|x| Point { x: slab_no(&x.cell.feature), y: x.simulated, err: Some(x.sigma_seed) })
            .collect();
        measured.sort_by(|a, b| a.x.total_cmp(&b.x));
        sim.sort_by(|a, b| a.x.total_cmp(&b.x));
        profile_series.push(Series { name: format!("{name} measured"), points: measured });
        profile_series.push(Series { name: format!("{name} model"), points: sim });
    }
    let has_profile = !profile_series.is_empty();
    if has_profile {
        chart(
            "api_profile",
            LineChart {
                title: "Vertical API profile of the snapshots".into(),
                x_label: "slab (1 = bottom, 4 = top layer)".into(),
                y_label: "API share over the bed's, − 1 [-]".into(),
                series: profile_series,
                y_range: None,
                x_categories: Some((1..=4).map(|k| (k as f64, format!("slab {k}"))).collect()),
                markers_only: false,
            }
            .svg(),
        )?;
    }

    let mut md = String::new();
    let _ = writeln!(md, "# Sim-to-real gap: {}\n", data.spec.name);
    if !data.spec.description.is_empty() {
        let _ = writeln!(md, "{}\n", data.spec.description);
    }
    if !data.spec.source.is_empty() {
        let _ = writeln!(md, "Source of the data: {}\n", data.spec.source);
    }
    let fills = data.fill_count();
    let fills = if fills == data.conditions.len() {
        "each its own fill".to_string()
    } else {
        format!(
            "mixed from {fills} fill{} (conditions of one fill share their seed noise in the worlds without an effect and in the bootstrap)",
            if fills == 1 { "" } else { "s" }
        )
    };
    let _ = writeln!(
        md,
        "Model: `{}`. {} conditions in {} groups, {fills}.\n",
        r.model,
        r.input.conditions.len(),
        data.groups().len()
    );
    let _ = writeln!(md, "**Verdict.** {}\n", d.verdict);
    let lib = &r.library;
    let _ = writeln!(
        md,
        "What ran: {} library runs ({} from the cache, {} run from the settled bed of the same fill at another \
         speed), {} base replicates per condition; {} failed.",
        lib.runs,
        lib.cached,
        lib.shared_fill,
        r.input.base.len(),
        lib.failed.len()
    );
    for f in &lib.failed {
        let _ = writeln!(md, "- failed: {f}");
    }
    if !lib.unmatched.is_empty() {
        let _ = writeln!(md, "\nMeasured but not simulated (left out): {}.", lib.unmatched.join(", "));
    }
    let _ = writeln!(md, "\n## 1. Where the gap lies\n");
    let _ = writeln!(
        md,
        "Σz² = {:.1} over {} cells, p = {:.3} under χ²({}); {} cells beyond the Holm-corrected 5 % level. \
         t = (measured − model mean) / √(σ_meas² + σ_seed²(1 + 1/R)) has Student's distribution with the \
         denominator's Welch–Satterthwaite degrees of freedom (dof; σ_seed is {}); \
         z is the normal deviate with the same tail probability.\n",
        w.chi2,
        w.residuals.len(),
        w.p,
        w.residuals.len(),
        w.residuals.iter().filter(|x| x.significant).count(),
        if w.seed_spread.is_empty() { "estimated from the replicates" } else { &w.seed_spread }
    );
    if let Some(t) = &w.targeted {
        let _ = writeln!(
            md,
            "Targeted test of the candidate library: the best candidate's held-out ΔG is {:.1}; in {} redrawn worlds \
             without an effect ({}, and the measurements with their measurement noise) the largest ΔG of any candidate \
             passed {:.1} in 5 % of them; p = {:.3}. Σz² spends its degrees of freedom on every direction, this test only on the directions \
             the candidates can take, so it finds a weak effect of one of them that Σz² misses.\n",
            t.max_delta_g,
            t.draws,
            if w.seed_spread.starts_with("the base model's own") {
                "every library replicate drawn anew around its variant's mean and every measurement around the base \
                 model's, each cell's seed noise drawn on its own with the spread of its variant"
            } else if t.noise == crate::gap::diagnose::NullNoise::BaseModel {
                "every library replicate drawn anew around its variant's mean with a whole deviation vector of one \
                 library replicate as its seed noise, and every measurement around the base model's mean with a whole \
                 deviation vector of one of the base model's replicates, so the cells' correlation is kept"
            } else {
                "every library replicate drawn anew around its variant's mean and every measurement around the base \
                 model's, each with a whole deviation vector of one library replicate as its seed noise, so the cells' \
                 correlation is kept"
            },
            t.threshold,
            t.p
        );
    }
    let _ =
        writeln!(md, "| condition | feature | region | window | measured | model | σ_meas | σ_seed | dof | z | Holm |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for x in w.residuals.iter().take(20) {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {} | {:+.2} | {} |",
            r.input.conditions[x.cell.condition],
            x.cell.feature,
            x.cell.region.as_deref().unwrap_or(""),
            x.cell.window.as_deref().unwrap_or(""),
            x.cell.measured,
            x.simulated,
            x.cell.sigma_meas,
            x.sigma_seed,
            x.dof.map_or("∞".into(), |d| format!("{d:.0}")),
            x.z,
            if x.significant { "**yes**" } else { "no" }
        );
    }
    for (title, list) in [
        ("condition", &w.by_condition),
        ("observable", &w.by_observable),
        ("region", &w.by_region),
        ("time window", &w.by_window),
    ] {
        if list.is_empty() {
            continue;
        }
        let _ = writeln!(
            md,
            "\nBy {title}: {}.",
            list.iter()
                .map(|c| format!("{} {} (Σz² {:.1}, {} cells)", c.label, pct(c.share), c.chi2, c.cells))
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
    let _ = writeln!(md, "\n![residuals](residuals.png)\n");
    if has_profile {
        let _ = writeln!(md, "![API profile](api_profile.png)\n");
    }
    if r.candidates.is_empty() {
        let _ = writeln!(md, "## 2. Which unmodelled effect, 3. how far it shrinks\n");
        let _ = writeln!(
            md,
            "No candidate effect was tried (`--candidates none`): this report says only where the gap lies."
        );
    } else {
        let _ = writeln!(md, "## 2. Which unmodelled effect\n");
        let _ = writeln!(
            md,
            "Each candidate's magnitude is fitted on all groups but one and scored on the withheld group, for every group in turn. \
             ΔG: held-out Σz² removed; GR = 1 − G_e/G_0 with its 5–95 % bootstrap interval; signature: cosine between the residuals \
             and the change the candidate makes. The GR interval's draws redraw the library's replicates too. A candidate explains the gap when ΔG > 4 and above the targeted test's threshold, the lower bound of GR > 0 and the signature > 0.3.\n"
        );
        let _ = writeln!(md, "| rank | candidate | magnitude [interval] | G_0 | G_e | ΔG | GR [5–95 %] | signature | explains | per-fold magnitudes |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
        for (k, c) in d.candidates.iter().enumerate() {
            let unit = r.candidates.iter().find(|x| x.name == c.name).map_or("", |x| x.unit.as_str());
            let _ = writeln!(
                md,
                "| {} | {} | {:.3} {unit} [{:.3}, {:.3}] | {:.1} | {:.1} | {:+.1} | {} [{}, {}] | {:+.2} | {} | {} |",
                k + 1,
                c.name,
                c.magnitude,
                c.magnitude_interval.0,
                c.magnitude_interval.1,
                c.g0,
                c.ge,
                c.delta_g,
                pct(c.gap_reduction),
                pct(c.gap_reduction_interval.0),
                pct(c.gap_reduction_interval.1),
                c.signature,
                if c.explains { "**yes**" } else { "no" },
                c.folds.iter().map(|(g, m)| format!("{g}: {m:.2}")).collect::<Vec<_>>().join(", ")
            );
        }
        let _ = writeln!(md, "\n![candidates](candidates.png)\n");
        let _ = writeln!(md, "## 3. How far it shrinks\n");
        match d.candidates.first() {
            Some(c) => {
                let _ = writeln!(
                    md,
                    "On the withheld conditions the gap goes from Σz² = {:.1} (base model) to {:.1} with {} at its fitted magnitudes: \
                     a reduction of {} (5–95 %: {} to {}).{}",
                    c.g0,
                    c.ge,
                    c.name,
                    pct(c.gap_reduction),
                    pct(c.gap_reduction_interval.0),
                    pct(c.gap_reduction_interval.1),
                    if c.explains { "" } else { " It does not pass the test above, so this is no explanation." }
                );
            }
            None => {
                let _ = writeln!(md, "No candidate was tried.");
            }
        }
    }
    if !d.pairs.is_empty() {
        let _ = writeln!(
            md,
            "\nPairs of the leading candidates (their library responses added; no pair was simulated together):\n"
        );
        let _ = writeln!(md, "| pair | magnitudes | G_e | GR | Σz² below the best single | clearly better |");
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        for p in &d.pairs {
            let _ = writeln!(
                md,
                "| {} + {} | {:.3}, {:.3} | {:.1} | {} | {:+.1} | {} |",
                p.names.0,
                p.names.1,
                p.magnitudes.0,
                p.magnitudes.1,
                p.ge,
                pct(p.gap_reduction),
                p.gain_over_best,
                if p.clearly_better { "**yes**" } else { "no" }
            );
        }
    }
    if !r.candidates.is_empty() {
        let _ = writeln!(md, "\n## Candidates tried\n");
    }
    for c in &r.candidates {
        let _ = writeln!(
            md,
            "- **{}**: {}; sets {}; magnitudes {} (neutral {}).",
            c.name,
            c.effect,
            c.fields.iter().map(|f| format!("`{f}`")).collect::<Vec<_>>().join(", "),
            c.levels.iter().map(|l| format!("{l}")).collect::<Vec<_>>().join(", "),
            c.neutral
        );
    }
    for (name, why) in &r.left_out {
        let _ = writeln!(md, "- **{name}**: left out, the model cannot take it: {why}");
    }
    crate::io::atomic::write(&out.join("report.md"), md).map_err(|e| e.to_string())?;
    Ok(())
}
