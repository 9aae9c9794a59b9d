//! `cargo xtask gap-validate [--size ci|full]`: the gap diagnosis checked on twin datasets whose
//! cause is known to the scorer and withheld from the diagnosis.
//!
//! 1. A small model (`MODEL`: paddle, 0.15 kg, 10 % API fed in layers, s = 60, 0.3 s of mixing)
//!    at three speeds (100, 250, 400 rpm), one group each: every fit is made at two speeds and
//!    scored at the third.
//! 2. Twin cases: each candidate of the library hidden at a magnitude drawn from a truth seed
//!    the diagnosis never sees (between a quarter of its library range and all of it), null
//!    cases with no effect, and double cases with two. Each is run at the three speeds with a data
//!    seed no library run uses, then measured as a lab would (`granmix::gap::export`: 1 % assay
//!    noise, 3 % torque noise, a mixing degree ± 0.01, a porosity ± 1 %, a snapshot as mixing
//!    ended) into a dataset under `data/`; its truth goes to `truth.json`, which only the scorer
//!    reads.
//! 3. The diagnosis (`granmix::gap::run_gap`, exactly what `granmix gap` runs) on every dataset;
//!    its library of candidate runs is shared through the run cache.
//! 4. The score: confusion matrix, top-1 identification, false positives on nulls, held-out gap
//!    reduction, identification against magnitude; `report.md` and `validation.json`.

use granmix::gap::dataset::{DatasetSpec, FORMAT};
use granmix::gap::effects::{self, Candidate};
use granmix::gap::export::{condition_from_run, LabNoise, Noise};
use granmix::gap::{field_number, number, run_gap_with, GapOptions};
use granmix::scenario::Scenario;
use granmix::study::{AxisSpec, AxisValue, BaseSpec, BlockSpec, PointStatus, Study, StudySpec};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The model of the twin experiments.
pub const MODEL: &str = r#"(
    name: "gap-twin-model",
    schedule: Constant(400.0),
    fill: (total_mass: 0.15, api_fraction: 0.1, coarse_graining: 60.0, mode: Layered),
    phases: (fill: 0.2, settle: 0.1, mix: 0.3, discharge: 0.0),
    output: (every: 0.05, checkpoint_every: 0.3),
    analysis: (cell: (0.02, 0.02, 0.016), sampling: BedLayers, sample_mass: None),
    seed: 11,
)"#;

/// The cheaper model of the CI size: 0.12 kg, shorter filling and mixing.
pub const MODEL_CI: &str = r#"(
    name: "gap-twin-model-ci",
    schedule: Constant(400.0),
    fill: (total_mass: 0.12, api_fraction: 0.1, coarse_graining: 60.0, mode: Layered),
    phases: (fill: 0.15, settle: 0.05, mix: 0.25, discharge: 0.0),
    output: (every: 0.05, checkpoint_every: 0.25),
    analysis: (cell: (0.02, 0.02, 0.016), sampling: BedLayers, sample_mass: None),
    seed: 11,
)"#;

/// The speeds of the three conditions [rpm].
pub const SPEEDS: [f64; 3] = [100.0, 250.0, 400.0];

/// How big a validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Size {
    /// For CI: three candidates at one library level each, three hidden and two null cases.
    Ci,
    /// The shipped size: every candidate at two levels, two hidden cases per candidate, ten
    /// nulls, two doubles.
    Full,
}

/// Options (the command line of `cargo xtask gap-validate`).
#[derive(Debug, Clone, clap::Args)]
pub struct Params {
    /// `ci` (small, for CI) or `full` (the shipped size).
    #[arg(long, value_enum, default_value = "full")]
    pub size: Size,
    /// Runs at once (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Output folder (default: reports/gap-validate or reports/gap-validate-ci).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run cache (default: runs/cache).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Seed of the hidden truth.
    #[arg(long, default_value_t = 20261215)]
    pub truth_seed: u64,
    /// Replicate seeds of each library candidate at each magnitude (consecutive: a third seed
    /// adds runs to the two-seed library's).
    #[arg(long, default_value_t = 2)]
    pub replicates: u32,
    /// Replicate seeds of the library's base model (at least `--replicates`).
    #[arg(long, default_value_t = 6)]
    pub base_replicates: u32,
    /// Candidate libraries, each with seeds of its own (the model's seed + 1000 per library):
    /// every twin case is diagnosed against each, so the rates are not one library's draw.
    #[arg(long, default_value_t = 1)]
    pub libraries: u32,
    /// Take the seed noise from the base model's own seeds (at least 4;
    /// `DiagnoseOptions::own_seed_spread`).
    #[arg(long)]
    pub own_seed_spread: bool,
    /// The worlds without an effect measure with the seed noise of any library replicate
    /// (`DiagnoseOptions::null_noise`), instead of the base model's replicates' only.
    #[arg(long)]
    pub library_null_noise: bool,
    /// Null cases beyond the size's own, appended after its shuffled cases (`twin-24` on at the
    /// full size), so that every other case keeps its name, data seeds and cached runs.
    #[arg(long, default_value_t = 0)]
    pub extra_nulls: u32,
    /// Worlds without an effect behind each diagnosis's targeted test (at least 20; default 200,
    /// as `granmix gap`): 1,000 narrow the Monte Carlo margin of a p-value near 5 % from ±0.031
    /// to ±0.014, at about 2.4 times the scoring time (15.8 min against 6.7 for three libraries).
    #[arg(long, default_value_t = 200)]
    pub worlds: usize,
}

/// The most libraries `--libraries` takes: library l's seeds start at the model's + 1000 l,
/// and the twins' data seeds at 5000.
pub const MAX_LIBRARIES: u32 = 4;

/// The first seed of library `l` (0: the model's own).
fn library_seed(model_seed: u64, l: u32) -> u64 {
    model_seed + 1000 * l as u64
}

/// One twin case's truth.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Truth {
    /// Dataset name.
    pub dataset: String,
    /// Hidden effects and magnitudes (empty: a null case).
    pub effects: Vec<(String, f64)>,
    /// Magnitude as a share of the candidate's library range, for the power curve.
    pub strength: Vec<f64>,
}

/// One scored case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Scored {
    /// The truth.
    pub truth: Truth,
    /// The candidate the diagnosis named (none: no candidate explains the gap, or no gap).
    pub named: Option<String>,
    /// The first-ranked candidate and its held-out gap reduction.
    pub first: Option<(String, f64)>,
    /// The true candidate's held-out gap reduction and fitted magnitude.
    pub true_candidate: Option<(f64, f64)>,
    /// Whether the diagnosis found a gap.
    pub gap: bool,
    /// Verdict.
    pub verdict: String,
    /// The library it was diagnosed against (0: the model's own seeds).
    #[serde(default)]
    pub library: u32,
}

fn candidates(size: Size) -> Vec<Candidate> {
    let all = effects::library();
    match size {
        Size::Full => all,
        Size::Ci => all
            .into_iter()
            .filter(|c| ["cohesion", "wall_adhesion", "rolling_resistance"].contains(&c.name.as_str()))
            .map(|mut c| {
                c.levels.truncate(1);
                c
            })
            .collect(),
    }
}

fn speed_set(rpm: f64) -> AxisSpec {
    let json = serde_json::json!({ "Constant": rpm });
    AxisSpec::Field {
        field: "schedule".into(),
        values: vec![AxisValue { json, label: format!("{rpm} rpm"), number: Some(rpm) }],
    }
}

/// The hidden cases: (name, effects with magnitudes, strengths).
fn cases(size: Size, lib: &[Candidate], truth_seed: u64, extra_nulls: u32) -> Vec<Truth> {
    let mut rng = Noise::new(truth_seed);
    let mut out = Vec::new();
    let draw = |rng: &mut Noise, c: &Candidate| {
        let u = 0.25 + 0.75 * rng.uniform();
        (c.neutral + u * (c.max_level() - c.neutral), u)
    };
    let per_candidate = if size == Size::Full { 2 } else { 1 };
    for k in 0..per_candidate {
        for c in lib {
            let (m, u) = draw(&mut rng, c);
            out.push(Truth { dataset: String::new(), effects: vec![(c.name.clone(), m)], strength: vec![u] });
            let _ = k;
        }
    }
    let nulls = if size == Size::Full { 10 } else { 2 };
    for _ in 0..nulls {
        out.push(Truth { dataset: String::new(), effects: Vec::new(), strength: Vec::new() });
    }
    if size == Size::Full {
        for (a, b) in [("cohesion", "wall_adhesion"), ("rolling_resistance", "air_drag")] {
            let ca = lib.iter().find(|c| c.name == a).expect("in the library");
            let cb = lib.iter().find(|c| c.name == b).expect("in the library");
            let (ma, ua) = draw(&mut rng, ca);
            let (mb, ub) = draw(&mut rng, cb);
            out.push(Truth {
                dataset: String::new(),
                effects: vec![(a.into(), ma), (b.into(), mb)],
                strength: vec![ua, ub],
            });
        }
    }
    // Shuffle, so a case's number says nothing about its cause.
    for i in (1..out.len()).rev() {
        let j = (rng.uniform() * (i + 1) as f64) as usize % (i + 1);
        out.swap(i, j);
    }
    // Extra nulls after the shuffle: the shuffled cases keep their names and data seeds.
    out.extend((0..extra_nulls).map(|_| Truth { dataset: String::new(), effects: Vec::new(), strength: Vec::new() }));
    for (i, t) in out.iter_mut().enumerate() {
        t.dataset = format!("twin-{i:02}");
    }
    out
}

/// Runs the validation.
pub fn run(p: &Params) -> granmix::Result<()> {
    if p.libraries == 0 || p.libraries > MAX_LIBRARIES {
        return Err(granmix::Error::run(format!(
            "--libraries {} must lie between 1 and {MAX_LIBRARIES} (library seeds step by 1000 below the twins' data seeds, 5000 on)",
            p.libraries
        )));
    }
    granmix::gap::diagnose::check_worlds(p.worlds).map_err(granmix::Error::run)?;
    if p.own_seed_spread && (p.base_replicates as usize) < granmix::gap::diagnose::OWN_SPREAD_REPLICATES {
        return Err(granmix::Error::run(format!(
            "--own-seed-spread needs --base-replicates {} or more",
            granmix::gap::diagnose::OWN_SPREAD_REPLICATES
        )));
    }
    if p.replicates < 2 || p.base_replicates < p.replicates {
        return Err(granmix::Error::run(format!(
            "--replicates {} and --base-replicates {}: give each candidate at least 2 seeds and the base model at least as many",
            p.replicates, p.base_replicates
        )));
    }
    let root = crate::project_root();
    let tag = match p.size {
        Size::Ci => "gap-validate-ci",
        Size::Full => "gap-validate",
    };
    let out = p.out.clone().unwrap_or_else(|| root.join("reports").join(tag));
    let cache = p.cache.clone().unwrap_or_else(crate::sweep::default_cache);
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let model_path = out.join("model.ron");
    let model_text = if p.size == Size::Ci { MODEL_CI } else { MODEL };
    granmix::io::atomic::write(&model_path, model_text)?;
    let model = Scenario::load(&model_path)?;
    let lib = candidates(p.size);
    let truths = cases(p.size, &lib, p.truth_seed, p.extra_nulls);
    let granmix = crate::sweep::granmix_binary(&None)?;
    let jobs = p.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
    let runner = granmix::sweep::RunnerOptions { jobs, threads: 1, force: false, granmix };
    let started = std::time::Instant::now();

    // 1. The twins' runs, with data seeds no library run uses.
    let mut blocks = Vec::new();
    for (i, t) in truths.iter().enumerate() {
        for (c, rpm) in SPEEDS.iter().enumerate() {
            let mut point = vec![speed_set(*rpm)];
            for (name, m) in &t.effects {
                let cand = lib.iter().find(|x| &x.name == name).expect("in the library");
                for f in &cand.fields {
                    let own = if cand.relative { field_number(&model, f)? } else { 0.0 };
                    point.push(AxisSpec::Field { field: f.clone(), values: vec![number(cand.value(*m, own))] });
                }
            }
            let seed = 5000 + 10 * i as u64 + c as u64;
            point.push(AxisSpec::Field {
                field: "seed".into(),
                values: vec![AxisValue {
                    json: serde_json::json!(seed),
                    label: seed.to_string(),
                    number: Some(seed as f64),
                }],
            });
            blocks.push(BlockSpec {
                name: format!("{}|{c}", t.dataset),
                axes: Vec::new(),
                extra: vec![point],
                replicates: None,
            });
        }
    }
    let twin_study = Study::resolve(
        StudySpec {
            name: format!("{tag}-twins"),
            description: "twin datasets of the gap validation".into(),
            base: BaseSpec::Inline(Box::new(model.clone())),
            similarity: None,
            replicates: 1,
            blocks,
        },
        &model_path,
    )?;
    let twin_results = granmix::sweep::run_points(&twin_study, &runner, &cache)?;

    // 2. Datasets, measured as a lab would; the truth apart.
    let data_dir = out.join("data");
    // A case whose twin runs did not all finish (a blown-up run) is left out and reported.
    let mut unsimulated: Vec<(Truth, String)> = Vec::new();
    let mut kept = Vec::new();
    'case: for t in &truths {
        let dir = data_dir.join(&t.dataset);
        let _ = std::fs::remove_dir_all(&dir);
        let mut conditions = Vec::new();
        for (c, rpm) in SPEEDS.iter().enumerate() {
            let block = format!("{}|{c}", t.dataset);
            let r = twin_results
                .iter()
                .find(|r| r.point.blocks.contains(&block))
                .ok_or_else(|| format!("no twin run for {block}"))?;
            if let PointStatus::Failed(e) = &r.status {
                unsimulated.push((t.clone(), format!("{rpm:.0} rpm: {e}")));
                continue 'case;
            }
            if !matches!(r.status, PointStatus::Done(_)) {
                return Err(format!("the twin run {block} did not run").into());
            }
            let name = format!("{rpm:.0}rpm");
            let noise = LabNoise {
                seed: p.truth_seed ^ (977 * (c as u64 + 1)) ^ r.point.key.len() as u64,
                ..Default::default()
            };
            conditions.push(condition_from_run(
                &cache.join(&r.point.key),
                &name,
                Some(format!("speed {rpm:.0} rpm")),
                vec![speed_set(*rpm)],
                &dir,
                &noise,
            )?);
        }
        let spec = DatasetSpec {
            format: FORMAT,
            name: t.dataset.clone(),
            description: "twin dataset: a granmix run measured with lab-like noise".into(),
            source: "cargo xtask gap-validate".into(),
            conditions,
        };
        granmix::io::documents::write_ron(&dir.join("dataset.ron"), &spec)?;
        kept.push(t.clone());
    }
    granmix::io::documents::write_json(&out.join("truth.json"), &truths)?;

    // 3. The diagnosis, blind, against each library.
    let mut scored = Vec::new();
    // Library runs: in all, run by this invocation, and of those started from a shared bed.
    let mut library = (0usize, 0usize, 0usize);
    for l in 0..p.libraries {
        let (library_model, diagnoses) = if l == 0 {
            (model_path.clone(), out.join("diagnoses"))
        } else {
            let dir = out.join("diagnoses").join(format!("library-{l}"));
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let path = dir.join("model.ron");
            let own = format!("seed: {},", model.seed);
            if !model_text.contains(&own) {
                return Err(format!(
                    "the twin model does not state `{own}`, so library {l} cannot take seeds of its own"
                )
                .into());
            }
            let seed = library_seed(model.seed, l);
            granmix::io::atomic::write(&path, model_text.replace(&own, &format!("seed: {seed},")))?;
            (path, dir)
        };
        let mut this = (0usize, 0usize, 0usize);
        for t in &kept {
            let opt = GapOptions {
                data: data_dir.join(&t.dataset),
                model: library_model.clone(),
                candidates: lib.iter().map(|c| c.name.clone()).collect(),
                replicates: granmix::gap::LibraryReplicates { base: p.base_replicates, candidates: p.replicates },
                cache: cache.clone(),
                out: diagnoses.join(&t.dataset),
                runner: runner.clone(),
                dry_run: false,
                diagnose: granmix::gap::diagnose::DiagnoseOptions {
                    own_seed_spread: p.own_seed_spread,
                    null_draws: p.worlds,
                    null_noise: if p.library_null_noise {
                        granmix::gap::diagnose::NullNoise::Library
                    } else {
                        granmix::gap::diagnose::NullNoise::BaseModel
                    },
                    ..Default::default()
                },
            };
            // The CI size runs fewer library levels than the built-in library.
            let r = run_gap_with(&opt, &lib)?.ok_or("a dry run has no result")?;
            // The library runs with the first diagnosis; the later ones find it in the cache.
            this.0 = this.0.max(r.library.runs);
            this.1 = this.1.max(r.library.runs - r.library.cached);
            this.2 = this.2.max(r.library.shared_fill);
            let d = &r.diagnosis;
            let first = d.candidates.first().map(|c| (c.name.clone(), c.gap_reduction));
            let true_candidate = t
                .effects
                .first()
                .and_then(|(n, _)| d.candidates.iter().find(|c| &c.name == n))
                .map(|c| (c.gap_reduction, c.magnitude));
            scored.push(Scored {
                truth: t.clone(),
                named: d.top.clone(),
                first,
                true_candidate,
                gap: d.r#where.gap,
                verdict: d.verdict.clone(),
                library: l,
            });
        }
        library = (library.0 + this.0, library.1 + this.1, library.2 + this.2);
    }
    let wall = started.elapsed().as_secs_f64();
    let twin_cached = twin_results.iter().filter(|r| r.cached).count();
    let ran = Ran {
        twins: twin_study.points.len(),
        twins_cached: twin_cached,
        library: library.0,
        library_ran: library.1,
        library_shared: library.2,
        model_seed: model.seed,
    };
    write_report(&out, &scored, &unsimulated, &lib, p, wall, &ran)
}

/// What an invocation ran: twin runs, and the library's runs.
struct Ran {
    twins: usize,
    /// Twin runs taken from the cache.
    twins_cached: usize,
    library: usize,
    /// Library runs this invocation ran.
    library_ran: usize,
    /// Of those, started from the settled bed of another speed.
    library_shared: usize,
    /// The model's seed: library 0's first.
    model_seed: u64,
}

fn write_report(
    out: &Path,
    scored: &[Scored],
    unsimulated: &[(Truth, String)],
    lib: &[Candidate],
    p: &Params,
    wall: f64,
    ran: &Ran,
) -> granmix::Result<()> {
    let model_seed = ran.model_seed;
    let hidden: Vec<&Scored> = scored.iter().filter(|s| s.truth.effects.len() == 1).collect();
    let nulls: Vec<&Scored> = scored.iter().filter(|s| s.truth.effects.is_empty()).collect();
    let doubles: Vec<&Scored> = scored.iter().filter(|s| s.truth.effects.len() == 2).collect();
    let correct = hidden.iter().filter(|s| s.named.as_deref() == Some(s.truth.effects[0].0.as_str())).count();
    let fp = nulls.iter().filter(|s| s.named.is_some()).count();
    let false_gaps = nulls.iter().filter(|s| s.gap).count();
    let top1 = correct as f64 / hidden.len().max(1) as f64;
    let fpr = fp as f64 / nulls.len().max(1) as f64;
    let mut grs: Vec<f64> = hidden.iter().filter_map(|s| s.first.as_ref().map(|f| f.1)).collect();
    grs.sort_by(|a, b| a.total_cmp(b));
    let median = if grs.is_empty() { f64::NAN } else { grs[grs.len() / 2] };
    let mut true_grs: Vec<f64> = hidden.iter().filter_map(|s| s.true_candidate.map(|t| t.0)).collect();
    true_grs.sort_by(|a, b| a.total_cmp(b));
    let true_median = if true_grs.is_empty() { f64::NAN } else { true_grs[true_grs.len() / 2] };

    let mut md = String::new();
    let _ = writeln!(md, "# Gap diagnosis on twin datasets ({:?} size)\n", p.size);
    let _ = writeln!(
        md,
        "Model: {} (three speeds, one group each: every candidate is fitted at two speeds and scored at the third). \
         {} twin runs plus the shared candidate library, {:.1} min in all for this invocation on this machine; {} of the \
         twin runs came from the run cache, and cached runs cost nothing (docs/gap.md gives the cost from an empty cache). \
         The {} {} runs ({} seeds per candidate variant and speed, {} of the base model); this invocation ran {} of them, {} from the \
         settled bed of the same fill at another speed (the twins' conditions are separate fills, with seeds of their \
         own).{}\n",
        if p.size == Size::Ci {
            "paddle, 0.12 kg, 10 % API fed in layers, s = 60, 0.25 s of mixing"
        } else {
            "paddle, 0.15 kg, 10 % API fed in layers, s = 60, 0.3 s of mixing"
        },
        ran.twins,
        wall / 60.0,
        ran.twins_cached,
        if p.libraries == 1 { "library holds".to_string() } else { format!("{} libraries hold", p.libraries) },
        ran.library,
        p.replicates,
        p.base_replicates,
        ran.library_ran,
        ran.library_shared,
        if p.libraries == 1 {
            String::new()
        } else {
            format!(
                " Every case is diagnosed against each of {} candidate libraries with seeds of their own, so the rates \
                 below count each case once per library; a null's false cause depends on the library as much as on \
                 its data (every case scored against one library shares that library's seed error).",
                p.libraries
            )
        }
    );
    let _ = writeln!(
        md,
        "Scoring: σ_seed {}; the targeted test's {} worlds without an effect measure with {}.{}\n",
        if p.own_seed_spread {
            "from the base model's own seeds (`--own-seed-spread`)"
        } else {
            "pooled over the library"
        },
        p.worlds,
        if p.library_null_noise {
            "the seed noise of any library replicate (`--library-null-noise`)"
        } else {
            "the base model's replicates' seed noise"
        },
        if p.extra_nulls > 0 {
            format!(
                " {} null cases beyond the size's own (`--extra-nulls`) follow its shuffled cases, so every other case \
                 keeps its data seeds.",
                p.extra_nulls
            )
        } else {
            String::new()
        }
    );
    let _ = writeln!(md, "| measure | reached | target |");
    let _ = writeln!(md, "|---|---|---|");
    let _ = writeln!(
        md,
        "| top-1 identification over {} hidden cases | {correct}/{} = {:.0} % | ≥ 80 % |",
        hidden.len(),
        hidden.len(),
        100.0 * top1
    );
    let _ = writeln!(
        md,
        "| false positives over {} nulls | {fp}/{} = {:.0} % | ≤ 10 % |",
        nulls.len(),
        nulls.len(),
        100.0 * fpr
    );
    let _ =
        writeln!(md, "| nulls where a gap was found (no candidate need be named) | {false_gaps}/{} | — |", nulls.len());
    let _ = writeln!(
        md,
        "| median held-out gap reduction, first-ranked candidate, hidden cases | {:.0} % | ≥ 50 % |",
        100.0 * median
    );
    let _ = writeln!(md, "| median held-out gap reduction of the true candidate | {:.0} % | — |", 100.0 * true_median);
    if p.libraries > 1 {
        let _ = writeln!(md, "\n## By library\n");
        let _ = writeln!(md, "| library (model seed) | top-1 | false positives | nulls with a gap |");
        let _ = writeln!(md, "|---|---|---|---|");
        for l in 0..p.libraries {
            let h: Vec<&&Scored> = hidden.iter().filter(|s| s.library == l).collect();
            let n: Vec<&&Scored> = nulls.iter().filter(|s| s.library == l).collect();
            let ok = h.iter().filter(|s| s.named.as_deref() == Some(s.truth.effects[0].0.as_str())).count();
            let _ = writeln!(
                md,
                "| {l} ({}) | {ok}/{} | {}/{} | {}/{} |",
                library_seed(model_seed, l),
                h.len(),
                n.iter().filter(|s| s.named.is_some()).count(),
                n.len(),
                n.iter().filter(|s| s.gap).count(),
                n.len()
            );
        }
    }
    let _ = writeln!(md, "\n## Confusion matrix (rows: hidden effect; columns: named)\n");
    let mut cols: Vec<String> = lib.iter().map(|c| c.name.clone()).collect();
    cols.push("none".into());
    let _ = writeln!(md, "| hidden \\ named | {} |", cols.join(" | "));
    let _ = writeln!(md, "|---|{}|", cols.iter().map(|_| "---").collect::<Vec<_>>().join("|"));
    let mut rows: Vec<String> = lib.iter().map(|c| c.name.clone()).collect();
    rows.push("none (null)".into());
    for row in &rows {
        let cases: Vec<&Scored> = scored
            .iter()
            .filter(|s| match s.truth.effects.as_slice() {
                [] => row == "none (null)",
                [(n, _)] => n == row,
                _ => false,
            })
            .collect();
        let counts: Vec<String> = cols
            .iter()
            .map(|c| cases.iter().filter(|s| s.named.as_deref().unwrap_or("none") == c.as_str()).count().to_string())
            .collect();
        let _ = writeln!(md, "| {row} | {} |", counts.join(" | "));
    }
    let _ = writeln!(md, "\n## Identification against magnitude (share of the library range)\n");
    let _ = writeln!(md, "| strength | hidden cases | identified |");
    let _ = writeln!(md, "|---|---|---|");
    for (lo, hi) in [(0.25, 0.5), (0.5, 0.75), (0.75, 1.01)] {
        let inside: Vec<&&Scored> =
            hidden.iter().filter(|s| s.truth.strength[0] >= lo && s.truth.strength[0] < hi).collect();
        let ok = inside.iter().filter(|s| s.named.as_deref() == Some(s.truth.effects[0].0.as_str())).count();
        let _ = writeln!(md, "| {lo:.2}–{:.2} | {} | {ok} |", hi.min(1.0), inside.len());
    }
    let _ = writeln!(md, "\nPer candidate, the weakest hidden magnitude identified and the strongest missed:\n");
    for c in lib {
        let mine: Vec<&&Scored> = hidden.iter().filter(|s| s.truth.effects[0].0 == c.name).collect();
        let found = mine
            .iter()
            .filter(|s| s.named.as_deref() == Some(c.name.as_str()))
            .map(|s| s.truth.effects[0].1)
            .fold(f64::NAN, f64::min);
        let missed = mine
            .iter()
            .filter(|s| s.named.as_deref() != Some(c.name.as_str()))
            .map(|s| s.truth.effects[0].1)
            .fold(f64::NAN, f64::max);
        let _ = writeln!(
            md,
            "- {}: identified down to {} {}, missed up to {} (cases: {})",
            c.name,
            fmt(found),
            c.unit,
            fmt(missed),
            mine.len()
        );
    }
    if !doubles.is_empty() {
        let _ = writeln!(md, "\n## Double cases\n");
        for s in &doubles {
            let _ = writeln!(
                md,
                "- {}{}: hidden {}; named {}",
                s.truth.dataset,
                if s.library == 0 { String::new() } else { format!(" (library {})", s.library) },
                names(&s.truth),
                s.named.as_deref().unwrap_or("none")
            );
        }
    }
    if !unsimulated.is_empty() {
        let _ = writeln!(md, "\n## Cases left out: a twin run did not finish\n");
        for (t, e) in unsimulated {
            let _ = writeln!(md, "- {} ({}): {e}", t.dataset, names(t));
        }
    }
    let _ = writeln!(md, "\n## Every case\n");
    let _ = writeln!(md, "| dataset | hidden | named | first-ranked (GR) | true candidate GR, magnitude | verdict |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for s in scored {
        let _ = writeln!(
            md,
            "| {}{} | {} | {} | {} | {} | {} |",
            s.truth.dataset,
            if s.library == 0 { String::new() } else { format!(" (library {})", s.library) },
            names(&s.truth),
            s.named.as_deref().unwrap_or("none"),
            s.first.as_ref().map_or("-".into(), |(n, g)| format!("{n} ({:.0} %)", 100.0 * g)),
            s.true_candidate.map_or("-".into(), |(g, m)| format!("{:.0} %, {m:.3}", 100.0 * g)),
            s.verdict.replace('|', "/")
        );
    }
    granmix::io::atomic::write(&out.join("report.md"), md)?;
    let json = serde_json::json!({
        "size": format!("{:?}", p.size),
        "top1": top1, "false_positive_rate": fpr, "median_gap_reduction": median,
        "median_true_gap_reduction": true_median, "hidden": hidden.len(), "nulls": nulls.len(),
        "wall_s": wall, "cases": scored,
        "libraries": p.libraries, "replicates": p.replicates, "base_replicates": p.base_replicates,
        "own_seed_spread": p.own_seed_spread, "extra_nulls": p.extra_nulls, "truth_seed": p.truth_seed,
        "null_noise": if p.library_null_noise { "library" } else { "base model" },
        "worlds": p.worlds,
    });
    granmix::io::documents::write_json(&out.join("validation.json"), &json)?;
    println!(
        "gap-validate: top-1 {correct}/{} ({:.0} %), false positives {fp}/{} ({:.0} %), median held-out gap reduction {:.0} %; {}",
        hidden.len(),
        100.0 * top1,
        nulls.len(),
        100.0 * fpr,
        100.0 * median,
        out.join("report.md").display()
    );
    // A sanity gate, far below the targets: the machinery must find something and must not
    // name causes for noise.
    if correct == 0 || 2 * fp > nulls.len() {
        return Err(format!(
            "the diagnosis identified {correct} of {} hidden effects and named a cause for {fp} of {} nulls",
            hidden.len(),
            nulls.len()
        )
        .into());
    }
    Ok(())
}

fn fmt(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "-".into()
    }
}

fn names(t: &Truth) -> String {
    if t.effects.is_empty() {
        "none".into()
    } else {
        t.effects.iter().map(|(n, m)| format!("{n} {m:.3}")).collect::<Vec<_>>().join(" + ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Extra nulls come after the shuffled cases, so every shipped case keeps its name, its
    /// hidden effect and magnitude, and so its data seeds and cached runs.
    #[test]
    fn extra_nulls_leave_the_shipped_cases_as_they_were() {
        let lib = candidates(Size::Full);
        let shipped = cases(Size::Full, &lib, 20261215, 0);
        let more = cases(Size::Full, &lib, 20261215, 5);
        assert_eq!(shipped.len(), 24);
        assert_eq!(more.len(), 29);
        for (a, b) in shipped.iter().zip(&more) {
            assert_eq!(a.dataset, b.dataset);
            assert_eq!(a.effects, b.effects);
        }
        assert!(more[24..].iter().all(|t| t.effects.is_empty()));
        assert_eq!(more[28].dataset, "twin-28");
        assert_eq!(shipped.iter().filter(|t| t.effects.is_empty()).count(), 10);
    }
}
