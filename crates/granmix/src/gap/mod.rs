//! The sim-to-real gap diagnosis (`granmix gap DATA --model SCENARIO`, `docs/gap.md`): where the
//! mismatch between a model and measurements lies, which unmodelled effect causes it, and how far
//! it shrinks once that effect is added, scored on conditions withheld from the fit.
//!
//! * [`dataset`]: the experiment dataset (a RON manifest and CSV files);
//! * [`observe`]: the virtual measurement shared by data and simulations;
//! * [`effects`]: the library of candidate effects;
//! * [`diagnose`]: the statistics, free of files and runs;
//! * [`export`]: datasets from granmix runs (twins) and from LIGGGHTS dumps;
//! * [`report`]: `report.md`, `gap.json` and the plots.
//!
//! The candidate runs depend on the model, the candidate, its magnitude, the condition and the
//! seed, not on the data: they are the points of a study ([`library_study`]) run through the
//! study machinery's cache ([`crate::sweep`]), so a second dataset on the same model and
//! conditions costs no new runs.

pub mod dataset;
pub mod diagnose;
pub mod effects;
pub mod export;
pub mod observe;
pub mod report;

use crate::scenario::{SamplingSource, Scenario};
use crate::study::{AxisSpec, AxisValue, BaseSpec, BlockSpec, PointStatus, Study, StudyPoint, StudySpec};
use dataset::{ConditionData, Dataset, SampleOrder};
use diagnose::{CandidateRuns, Cell, GapInput};
use effects::Candidate;
use observe::{Context, Feature, RunRecord};
use std::path::{Path, PathBuf};

/// One condition's model scenario: the model with the condition's fields set and its analysis
/// taking the samples the data took.
pub fn condition_scenario(model: &Scenario, c: &ConditionData) -> Result<Scenario, String> {
    let mut s = model.clone();
    for (field, value) in condition_fields(c)? {
        s = crate::study::set_field(&s, &field, &value.json).map_err(|e| format!("condition {}: {e}", c.name))?;
    }
    apply_sampling(&mut s, c);
    Ok(s)
}

fn condition_fields(c: &ConditionData) -> Result<Vec<(String, AxisValue)>, String> {
    let mut out = Vec::new();
    for a in &c.set {
        match a {
            AxisSpec::Field { field, values } if values.len() == 1 => out.push((field.clone(), values[0].clone())),
            _ => {
                return Err(format!(
                    "condition {}: `set` takes single values, `(field: \"schedule\", value: Constant(100.0))`",
                    c.name
                ))
            }
        }
    }
    Ok(out)
}

/// Makes the scenario's analysis take the samples the condition's data took.
fn apply_sampling(s: &mut Scenario, c: &ConditionData) {
    let (n, mass, order) = match (&c.samples, &c.rsd) {
        (Some((spec, values)), _) => (values.len(), spec.sample_mass, spec.order),
        (None, Some(r)) => (r.samples, r.sample_mass, r.order),
        _ => return,
    };
    s.analysis.samples = n;
    s.analysis.sample_mass = mass;
    s.analysis.sampling = match order {
        SampleOrder::Discharge => SamplingSource::Discharge,
        SampleOrder::BedLayers => SamplingSource::BedLayers,
    };
}

/// A numeric axis value.
pub fn number(v: f64) -> AxisValue {
    AxisValue { json: serde_json::json!(v), label: format!("{v}"), number: Some(v) }
}

/// The value of a numeric field of a scenario.
pub fn field_number(s: &Scenario, field: &str) -> Result<f64, String> {
    let mut json = serde_json::to_value(s).map_err(|e| e.to_string())?;
    for part in field.split('.') {
        json = json.get(part).cloned().ok_or_else(|| format!("the scenario has no field `{field}`"))?;
    }
    json.as_f64().ok_or_else(|| format!("`{field}` is not a number in the model"))
}

/// Block name of a condition's base runs.
fn base_block(c: usize) -> String {
    format!("c{c}|base")
}

/// Block name of a candidate's runs at one magnitude.
fn candidate_block(c: usize, e: &str, m: f64) -> String {
    format!("c{c}|{e}|{m}")
}

/// Replicate seeds of a diagnosis's library.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LibraryReplicates {
    /// Seeds of the base model in each condition: its mean is what every residual is measured
    /// from, and from [`diagnose::OWN_SPREAD_REPLICATES`] seeds on its spread is the seed noise.
    pub base: u32,
    /// Seeds of each candidate at each magnitude.
    pub candidates: u32,
}

impl LibraryReplicates {
    /// The same count for the base model and the candidates.
    pub fn all(n: u32) -> Self {
        Self { base: n, candidates: n }
    }
}

/// The study of a diagnosis's runs: every condition with the base model and with each candidate
/// at each of its library magnitudes, `replicates.base` and `replicates.candidates` seeds each
/// (seeds `model.seed + r`, so a larger count adds runs to a smaller one's).
pub fn library_study(
    name: &str,
    model: &Scenario,
    model_path: &Path,
    data: &Dataset,
    candidates: &[Candidate],
    replicates: LibraryReplicates,
) -> Result<Study, String> {
    let mut blocks = Vec::new();
    for (ci, c) in data.conditions.iter().enumerate() {
        let fields = condition_fields(c)?;
        let cond_scenario = condition_scenario(model, c)?;
        let set: Vec<AxisSpec> =
            fields.iter().map(|(f, v)| AxisSpec::Field { field: f.clone(), values: vec![v.clone()] }).collect();
        blocks.push(BlockSpec {
            name: base_block(ci),
            axes: Vec::new(),
            extra: vec![set.clone()],
            replicates: Some(replicates.base),
        });
        for e in candidates {
            for &m in &e.levels {
                let mut point = set.clone();
                for f in &e.fields {
                    if fields.iter().any(|(g, _)| g == f) {
                        return Err(format!(
                            "condition {} sets `{f}`, which candidate {} varies; leave it to the candidate or drop the candidate (--candidates)",
                            c.name, e.name
                        ));
                    }
                    let own = if e.relative { field_number(&cond_scenario, f)? } else { 0.0 };
                    point.push(AxisSpec::Field { field: f.clone(), values: vec![number(e.value(m, own))] });
                }
                blocks.push(BlockSpec {
                    name: candidate_block(ci, &e.name, m),
                    axes: Vec::new(),
                    extra: vec![point],
                    replicates: None,
                });
            }
        }
    }
    let spec = StudySpec {
        name: name.to_string(),
        description: format!("candidate runs of the gap diagnosis of {}", data.spec.name),
        base: BaseSpec::Inline(Box::new(model.clone())),
        similarity: None,
        replicates: replicates.candidates,
        blocks,
    };
    let mut study = Study::resolve(spec, model_path).map_err(|e| e.to_string())?;
    // Each point's analysis takes its condition's samples (the cache key leaves the analysis out).
    for p in &mut study.points {
        let ci = condition_of(p);
        apply_sampling(&mut p.scenario, &data.conditions[ci]);
    }
    Ok(study)
}

fn condition_of(p: &StudyPoint) -> usize {
    p.blocks[0].split('|').next().and_then(|c| c[1..].parse().ok()).unwrap_or(0)
}

/// Features of a dataset's conditions, measured side: the features and each condition's context.
pub fn measured(model: &Scenario, model_path: &Path, data: &Dataset) -> Result<Vec<Vec<Feature>>, String> {
    let mut out = Vec::new();
    for c in &data.conditions {
        let s = condition_scenario(model, c)?;
        let plan = s.plan(model_path).map_err(|e| format!("condition {}: {e}", c.name))?;
        let ctx = Context::new(&s, &plan);
        let mut a = crate::analysis::Analyzer::new(&s, &plan);
        out.push(observe::measured_features(c, &ctx, &mut a));
    }
    Ok(out)
}

/// What the diagnosis ran and read.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LibraryUse {
    /// Runs in the library.
    pub runs: usize,
    /// Of them, taken from the cache.
    pub cached: usize,
    /// Of them, run from the settled bed of another run with the same fill (at another speed).
    #[serde(default)]
    pub shared_fill: usize,
    /// Failed runs (left out).
    pub failed: Vec<String>,
    /// Features measured but not simulated (left out).
    pub unmatched: Vec<String>,
}

/// Assembles the diagnosis's input from the measured features and the finished library runs
/// under `cache`.
pub fn gap_input(
    data: &Dataset,
    measured: &[Vec<Feature>],
    results: &[crate::study::PointResult],
    candidates: &[Candidate],
    cache: &Path,
) -> Result<(GapInput, LibraryUse), String> {
    let mut use_ =
        LibraryUse { runs: results.len(), cached: 0, shared_fill: 0, failed: Vec::new(), unmatched: Vec::new() };
    // Simulated features of every finished point, by block.
    let mut by_block: std::collections::BTreeMap<String, Vec<Vec<Feature>>> = Default::default();
    for r in results {
        if r.cached {
            use_.cached += 1;
        }
        if r.shared_fill {
            use_.shared_fill += 1;
        }
        match &r.status {
            PointStatus::Done(_) => {
                let ci = condition_of(&r.point);
                let measured_run = RunRecord::read(&cache.join(&r.point.key))
                    .and_then(|run| observe::simulated_features(&run, &data.conditions[ci]));
                match measured_run {
                    Ok(f) => {
                        for b in &r.point.blocks {
                            by_block.entry(b.clone()).or_default().push(f.clone());
                        }
                    }
                    Err(e) => use_.failed.push(format!("{}: cannot be measured: {e}", r.point.label())),
                }
            }
            PointStatus::Failed(e) => use_.failed.push(format!("{}: {e}", r.point.label())),
            PointStatus::Missing => use_.failed.push(format!("{}: not run", r.point.label())),
        }
    }
    // Cells: measured features that every run of the condition measured (base and candidates).
    let mut cells = Vec::new();
    for (ci, feats) in measured.iter().enumerate() {
        let prefix = format!("c{ci}|");
        let runs: Vec<&Vec<Feature>> =
            by_block.iter().filter(|(b, _)| b.starts_with(&prefix)).flat_map(|(_, v)| v.iter()).collect();
        let has_base = by_block.get(&base_block(ci)).is_some_and(|b| !b.is_empty());
        for f in feats {
            let everywhere = has_base && runs.iter().all(|r| r.iter().any(|g| g.name == f.name && g.value.is_finite()));
            if everywhere && f.value.is_finite() {
                cells.push(Cell {
                    condition: ci,
                    feature: f.name.clone(),
                    region: f.region.clone(),
                    window: f.window.clone(),
                    measured: f.value,
                    sigma_meas: f.sigma,
                });
            } else {
                use_.unmatched.push(format!("{}: {} (not measured by every run)", data.conditions[ci].name, f.name));
            }
        }
    }
    let column = |block: &str, cells: &[Cell]| -> Result<Vec<Vec<f64>>, String> {
        let reps = by_block.get(block).cloned().unwrap_or_default();
        Ok(reps
            .iter()
            .map(|r| {
                cells.iter().map(|c| r.iter().find(|g| g.name == c.feature).map_or(f64::NAN, |g| g.value)).collect()
            })
            .collect())
    };
    // Replicates are per condition; the diagnosis wants one vector over all cells per replicate:
    // replicate k of every condition side by side.
    let stack = |block_of: &dyn Fn(usize) -> String| -> Result<Vec<Vec<f64>>, String> {
        let mut per_cond = Vec::new();
        for ci in 0..data.conditions.len() {
            let cc: Vec<Cell> = cells.iter().filter(|c| c.condition == ci).cloned().collect();
            per_cond.push(column(&block_of(ci), &cc)?);
        }
        let r = per_cond.iter().map(|v| v.len()).min().unwrap_or(0);
        Ok((0..r).map(|k| per_cond.iter().flat_map(|v| v[k].clone()).collect()).collect())
    };
    // Cells are in condition order already.
    let base = stack(&|ci| base_block(ci))?;
    let mut cand_runs = Vec::new();
    for e in candidates {
        let mut levels = Vec::new();
        for &m in &e.levels {
            let reps = stack(&|ci| candidate_block(ci, &e.name, m))?;
            if reps.is_empty() {
                continue;
            }
            // A failed measurement (NaN) in a replicate drops that replicate.
            let reps: Vec<Vec<f64>> = reps.into_iter().filter(|r| r.iter().all(|v| v.is_finite())).collect();
            if !reps.is_empty() {
                levels.push((m, reps));
            }
        }
        if !levels.is_empty() {
            cand_runs.push(CandidateRuns { name: e.name.clone(), neutral: e.neutral, levels });
        }
    }
    let base: Vec<Vec<f64>> = base.into_iter().filter(|r| r.iter().all(|v| v.is_finite())).collect();
    let input = GapInput {
        conditions: data.conditions.iter().map(|c| c.name.clone()).collect(),
        groups: data.conditions.iter().map(|c| c.group.clone()).collect(),
        fills: data.conditions.iter().map(|c| c.fill.clone()).collect(),
        cells,
        base,
        candidates: cand_runs,
    };
    Ok((input, use_))
}

/// Options of `granmix gap`.
#[derive(Debug, Clone)]
pub struct GapOptions {
    /// The dataset (folder or manifest).
    pub data: PathBuf,
    /// The model scenario.
    pub model: PathBuf,
    /// Candidates to try (all when empty).
    pub candidates: Vec<String>,
    /// Replicate seeds of the library's base model and of its candidates.
    pub replicates: LibraryReplicates,
    /// The cache of runs.
    pub cache: PathBuf,
    /// The report folder.
    pub out: PathBuf,
    /// How the runs run.
    pub runner: crate::sweep::RunnerOptions,
    /// Print the library's runs and cost only.
    pub dry_run: bool,
    /// Diagnosis settings.
    pub diagnose: diagnose::DiagnoseOptions,
}

/// Everything a diagnosis produced.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct GapResult {
    /// Dataset name.
    pub dataset: String,
    /// Model file.
    pub model: String,
    /// The candidates tried.
    pub candidates: Vec<Candidate>,
    /// Candidates of the default library that the model cannot take, with the reason (e.g. a
    /// size spread on a fill read from a positions file).
    #[serde(default)]
    pub left_out: Vec<(String, String)>,
    /// What the library ran.
    pub library: LibraryUse,
    /// The input of the statistics.
    pub input: GapInput,
    /// The diagnosis.
    pub diagnosis: diagnose::Diagnosis,
}

/// Splits `candidates` into those the model can take on every condition of `data` and those it
/// cannot, each with the reason its scenario fails (e.g. a size spread on a positions fill).
pub fn applicable(
    model: &Scenario,
    model_path: &Path,
    data: &Dataset,
    candidates: &[Candidate],
) -> (Vec<Candidate>, Vec<(String, String)>) {
    let (mut kept, mut left_out) = (Vec::new(), Vec::new());
    for c in candidates {
        match library_study("applicable", model, model_path, data, std::slice::from_ref(c), LibraryReplicates::all(2)) {
            Ok(_) => kept.push(c.clone()),
            Err(e) => left_out.push((c.name.clone(), e)),
        }
    }
    (kept, left_out)
}

/// Runs a diagnosis end to end with the library's candidates named in `opt.candidates`.
pub fn run_gap(opt: &GapOptions) -> crate::Result<Option<GapResult>> {
    let candidates = effects::select(&opt.candidates)?;
    run_gap_with(opt, &candidates)
}

/// Runs a diagnosis end to end with the given candidates: the library (through the cache), the
/// measurement, the statistics, the report. `None` for a dry run.
///
/// With no candidates named (`opt.candidates` empty: the whole library), a candidate the model
/// cannot take (its scenario fails the checks, e.g. a size spread on a positions fill) is left
/// out with its reason; a candidate named on purpose fails the run instead.
pub fn run_gap_with(opt: &GapOptions, candidates: &[Candidate]) -> crate::Result<Option<GapResult>> {
    use crate::Error;
    let data = Dataset::load(&opt.data)?;
    let model = Scenario::load(&opt.model)?;
    let name = format!("gap-{}", data.spec.name);
    let (kept, left_out) = if opt.candidates.is_empty() {
        applicable(&model, &opt.model, &data, candidates)
    } else {
        (candidates.to_vec(), Vec::new())
    };
    for (c, why) in &left_out {
        eprintln!("gap {}: candidate {c} left out: {why}", data.spec.name);
    }
    let candidates = &kept[..];
    let study = library_study(&name, &model, &opt.model, &data, candidates, opt.replicates).map_err(Error::run)?;
    let cost: f64 = study.estimated_seconds();
    eprintln!(
        "gap {}: {} conditions, {} candidates, {} library runs (about {} on 2 threads, before the cache)",
        data.spec.name,
        data.conditions.len(),
        candidates.len(),
        study.points.len(),
        crate::sweep::minutes(cost)
    );
    if opt.dry_run {
        return Ok(None);
    }
    let measured = measured(&model, &opt.model, &data).map_err(Error::run)?;
    let results = crate::sweep::run_points(&study, &opt.runner, &opt.cache).map_err(Error::run)?;
    let (input, library) = gap_input(&data, &measured, &results, candidates, &opt.cache).map_err(Error::run)?;
    let diagnosis = diagnose::diagnose(&input, &opt.diagnose)?;
    let result = GapResult {
        dataset: data.spec.name.clone(),
        model: opt.model.display().to_string(),
        candidates: candidates.to_vec(),
        left_out,
        library,
        input,
        diagnosis,
    };
    report::write(&result, &data, &opt.out).map_err(Error::run)?;
    Ok(Some(result))
}
