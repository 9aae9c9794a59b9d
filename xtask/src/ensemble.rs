//! `cargo xtask ensemble`: stirred parity with LIGGGHTS as ensembles, not single runs. A stirred
//! bed is chaotic, so one run of each code says little; here each code runs the same case from
//! `members` perturbed copies of one initial state (the lattice of `data/liggghts-stir/bed.data`,
//! every sphere displaced by a seeded uniform jitter of ±0.1 µm), and their distributions are
//! compared observable by observable with Welch's two-sample t-test.
//!
//! The case is the LIGGGHTS gap model (`data/liggghts-stir/model.ron`, written by `cargo xtask
//! gap-liggghts`): 6000 spheres of 4 mm in the reference cylinder, excipient below and API on
//! top, the paddle at rest for 0.08 s, then 0.2 s at `rpm`. The observables, each computed the
//! same way from both codes' outputs sampled every 10 ms of mixing:
//!
//! * paddle torque about z (magnitude), mean and standard deviation over 0.05–0.2 s [N m];
//! * translational kinetic energy, mean over that window [J];
//! * contacts per particle (particle–particle overlaps; LIGGGHTS's counted from its dumped
//!   positions, every 10 ms, since its `contact/atom/gran` counts more than the overlaps), mean
//!   over that window [-];
//! * mean particle height at the end [m] and the bed height (95 % of the volume below) [m];
//! * the cell mixing degree at 0.1 and 0.2 s (the model's analysis cells) [-];
//! * the vertical API profile at 0.2 s: the API share of four equal-height slabs over the bed's
//!   own, minus one, and of the axis core and the wall annulus (`granmix::gap::observe`).
//!
//! A difference counts when the Holm-corrected two-sided p-value is below 0.05 over all
//! observables; every difference is reported with its 95 % interval. Writes `report.md` and
//! `ensemble.json` to `reports/ensemble/`.

use crate::gap_liggghts::{input_for, run_once, DT, MIX_STEPS, ROLLING_MODEL, SETTLE_STEPS, SNAPSHOTS};
use granmix::analysis::Analyzer;
use granmix::gap::dataset::Quantity;
use granmix::gap::export::snapshot_from_frames;
use granmix::gap::observe::{snapshot_features, Context, RunRecord};
use granmix::io::tables::{read_table, LoadsRow, TimeSeriesRow};
use granmix::scenario::{Scenario, ScheduleSpec};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The case both codes run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Case {
    /// The LIGGGHTS gap case (`data/liggghts-stir/`): 6000 spheres, excipient below, API on top.
    Layered,
    /// The shared stirred reference case B (`shared/reference/liggghts/in.stir`): 20,000 spheres
    /// of one material in the same cylinder under the same paddle and lid, the top 40 % labelled
    /// as a tracer so that the mixing observables apply (written to `WORK/case/`).
    Reference,
}

impl Case {
    /// Spheres in the case [-].
    fn particles(self) -> usize {
        match self {
            Case::Layered => crate::gap_liggghts::PARTICLES,
            Case::Reference => 20_000,
        }
    }
}

/// What `cargo xtask ensemble` runs.
pub struct Params {
    /// The case.
    pub case: Case,
    /// Runs per code [-].
    pub members: usize,
    /// Paddle speed [rpm].
    pub rpm: f64,
    /// Report folder.
    pub out: PathBuf,
    /// Working folder of both codes' runs.
    pub work: PathBuf,
    /// Runs at once, of either code (one thread or one rank each) [-].
    pub jobs: usize,
    /// Rolling friction μ_r of every pair in both codes, instead of the model's [-]: `Some(0.0)`
    /// takes EPSD2 out of the comparison, and with it both of granmix's deliberate departures from
    /// LIGGGHTS (docs/validation.md).
    pub rolling: Option<f64>,
    /// granmix's members take LIGGGHTS's rolling rate against a wall (`contact_law.wall_rolling:
    /// "liggghts"`, the wall's spin ignored) instead of `ω_i − ω_wall`; they run in their own
    /// folders (`granmix_liggghts_walls_K`), beside the default members, against the same
    /// LIGGGHTS members.
    pub liggghts_walls: bool,
    /// granmix's members update the stored EPSD2 torque as LIGGGHTS does, without projecting it
    /// onto the tangent plane (`contact_law.rolling: "epsd2-unprojected"`); with
    /// `liggghts_walls` both of granmix's deliberate departures are undone. Own folders too.
    pub liggghts_epsd2: bool,
}

impl Params {
    /// The folder of granmix member `k`.
    fn granmix_dir(&self, k: usize) -> PathBuf {
        let mut tag = String::from("granmix");
        if self.liggghts_walls {
            tag.push_str("_liggghts_walls");
        }
        if self.liggghts_epsd2 {
            tag.push_str("_liggghts_epsd2");
        }
        self.work.join(format!("{tag}_{k}"))
    }
}

/// Mixing window over which time series are averaged [s] (from the start of mixing).
const WINDOW: (f64, f64) = (0.05, 0.2);
/// Sampling interval of every time series [s].
const EVERY: f64 = 0.01;
/// Level of the Holm-corrected test.
const LEVEL: f64 = 0.05;
/// Sampling interval of the torque for its spectrum [s].
const SPECTRUM_EVERY: f64 = 0.001;
/// Frequency bands of the torque spectrum [Hz]: the blade passing (13.3 Hz for two blades at
/// 400 rpm) with the slow drift, the collisional band above it, and the fastest fluctuations.
const BANDS: [(f64, f64); 3] = [(0.0, 30.0), (30.0, 150.0), (150.0, 500.0)];

/// One code's values of every observable, member by member.
type Table = Vec<(String, Vec<f64>)>;

/// One observable compared.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    /// Observable.
    pub name: String,
    /// Mean and standard deviation over the granmix members.
    pub granmix: (f64, f64),
    /// Mean and standard deviation over the LIGGGHTS members.
    pub liggghts: (f64, f64),
    /// granmix − LIGGGHTS and its 95 % interval.
    pub difference: (f64, f64, f64),
    /// Difference relative to the LIGGGHTS mean [-].
    pub relative: f64,
    /// Welch's two-sided p-value, and Holm-corrected over all observables.
    pub p: (f64, f64),
    /// Whether the difference counts.
    pub significant: bool,
}

/// One run of the pool: a LIGGGHTS member (its folder and input) or a granmix member (its folder).
enum Job {
    Liggghts(PathBuf, String),
    Granmix(PathBuf),
}

/// Runs both ensembles (runs already finished are kept) and writes the comparison.
pub fn run(p: &Params) -> granmix::Result<()> {
    let root = crate::project_root();
    let io = |e: std::io::Error| e.to_string();
    std::fs::create_dir_all(&p.work).map_err(io)?;
    let data = match p.case {
        Case::Layered => root.join("data/liggghts-stir"),
        Case::Reference => {
            let dir = p.work.join("case");
            crate::gap_liggghts::write_case(&dir, p.case.particles())?;
            dir
        }
    };
    let model_file = data.join("model.ron");
    if !model_file.exists() {
        return Err(format!("{} is missing: run `cargo xtask gap-liggghts` first", model_file.display()).into());
    }
    let bed = granmix::io::positions::read_positions(&data.join("bed.data"))?;
    crate::liggghts::Liggghts::prepare(&p.work)?;
    // LIGGGHTS members: one jittered lattice each; they run in the pool below, beside granmix's.
    let mut liggghts_jobs = Vec::new();
    for k in 0..p.members {
        let dir = p.work.join(format!("liggghts_{k}"));
        std::fs::create_dir_all(&dir).map_err(io)?;
        let mut jittered = bed.clone();
        let mut state = 0x5eed_0000 + k as u64;
        for q in &mut jittered.position {
            let mut u = || 2.0 * uniform(&mut state) - 1.0;
            *q += 1e-7 * glam::DVec3::new(u(), u(), u());
        }
        let density = jittered.density.clone().unwrap_or_default();
        let (lo, hi) = (glam::DVec3::new(-0.062, -0.062, -0.001), glam::DVec3::new(0.062, 0.062, 0.125));
        let data_file = dir.join("bed.data");
        let text = input_for(&data, &data_file, p.rolling.unwrap_or(ROLLING_MODEL), p.rpm, true);
        // The jittered lattice is written before its run; a kept run keeps its lattice.
        let kept = std::fs::read_to_string(dir.join("in.ens")).is_ok_and(|t| t == text) && data_file.exists();
        if !kept {
            granmix::io::positions::write_data(&data_file, &jittered, &density, lo, hi, 3)?;
        }
        liggghts_jobs.push((dir, text));
    }
    // granmix members: the model at the speed, one seed each (the seed draws the jitter).
    let model = Scenario::load(&model_file)?;
    let exe = crate::sweep::granmix_binary(&None)?;
    let mut todo = Vec::new();
    for k in 0..p.members {
        let dir = p.granmix_dir(k);
        std::fs::create_dir_all(&dir).map_err(io)?;
        let mut s = model.with_absolute_paths(&model_file);
        s.name = format!("ensemble-{k}");
        s.schedule = ScheduleSpec::Constant(p.rpm);
        s.seed = 1000 + k as u64;
        // The paddle's loads every 1 ms for the torque spectrum (LIGGGHTS: a thermo row every
        // 100 steps).
        s.output.loads_every = Some(SPECTRUM_EVERY);
        if p.liggghts_walls {
            s.contact_law.wall_rolling = "liggghts".into();
        }
        if p.liggghts_epsd2 {
            s.contact_law.rolling = "epsd2-unprojected".into();
        }
        if let Some(mu_r) = p.rolling {
            set_rolling_friction(&mut s, mu_r);
        }
        let file = dir.join("scenario.ron");
        let text = granmix::io::documents::ron_string(&s)?;
        let same = std::fs::read_to_string(&file).is_ok_and(|t| t == text);
        if same && dir.join("run/summary.json").exists() {
            continue;
        }
        granmix_io::atomic::write(&file, text)?;
        let _ = std::fs::remove_dir_all(dir.join("run"));
        todo.push(dir);
    }
    // One pool of single-threaded runs of both codes (LIGGGHTS on one rank), the longer LIGGGHTS
    // runs taken first. A kept LIGGGHTS run is checked and not run again.
    let mut jobs: Vec<Job> = todo.into_iter().map(Job::Granmix).collect();
    jobs.extend(liggghts_jobs.into_iter().map(|(dir, text)| Job::Liggghts(dir, text)));
    let queue = std::sync::Mutex::new(jobs);
    let failed = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..p.jobs.max(1) {
            scope.spawn(|| loop {
                let Some(job) = queue.lock().expect("queue").pop() else { break };
                let outcome = match &job {
                    Job::Liggghts(dir, text) => run_once(dir, "in.ens", text).map(|ran| {
                        if ran {
                            eprintln!("[ensemble] LIGGGHTS {} finished", dir.display());
                        }
                    }),
                    Job::Granmix(dir) => {
                        eprintln!("[ensemble] granmix {}…", dir.display());
                        let ok = Command::new(&exe)
                            .args(["run", "scenario.ron", "--out", "run", "--threads", "1"])
                            .current_dir(dir)
                            .stdout(std::process::Stdio::null())
                            .stderr(std::process::Stdio::null())
                            .status()
                            .is_ok_and(|s| s.success());
                        if ok {
                            Ok(())
                        } else {
                            Err(format!("granmix failed in {}", dir.display()).into())
                        }
                    }
                };
                if let Err(e) = outcome {
                    failed.lock().expect("failed").push(e.to_string());
                }
            });
        }
    });
    let failed = failed.into_inner().expect("failed");
    if !failed.is_empty() {
        return Err(format!("runs failed: {}", failed.join("; ")).into());
    }
    // Observables.
    let plan = model.plan(&model_file)?;
    let ctx = Context::new(&model, &plan);
    let mut analyzer = Analyzer::new(&model, &plan);
    let mut g_table: Table = Vec::new();
    let mut l_table: Table = Vec::new();
    let (mut g_series, mut l_series) = (Vec::new(), Vec::new());
    let (mut g_spectra, mut l_spectra) = (Vec::new(), Vec::new());
    let (mut g_contacts, mut l_contacts) = (Vec::new(), Vec::new());
    for k in 0..p.members {
        let g = granmix_member(&p.granmix_dir(k).join("run"), &ctx, &mut analyzer)?;
        let l = liggghts_member(&p.work.join(format!("liggghts_{k}")), &ctx, &mut analyzer)?;
        push(&mut g_table, g.0);
        push(&mut l_table, l.0);
        g_series.push(g.1);
        l_series.push(l.1);
        g_spectra.push(g.2);
        l_spectra.push(l.2);
        g_contacts.push(g.3);
        l_contacts.push(l.3);
    }
    let comparisons = compare(&g_table, &l_table)?;
    std::fs::create_dir_all(&p.out).map_err(io)?;
    let (g_mean, l_mean) = (mean_spectrum(&g_spectra), mean_spectrum(&l_spectra));
    spectrum_chart(&p.out.join("torque_spectrum"), p, &g_mean, &l_mean)?;
    let case = match p.case {
        Case::Layered => "data/liggghts-stir/model.ron".to_string(),
        Case::Reference => format!("{}/case/model.ron (reference case B)", p.work.display()),
    };
    let json = serde_json::json!({
        "case": case,
        "particles": p.case.particles(),
        // Mean over the members of the torque amplitude spectrum over the window: (f [Hz], N m).
        "granmix_spectrum": g_mean,
        "liggghts_spectrum": l_mean,
        "rpm": p.rpm,
        "members": p.members,
        "level": LEVEL,
        "comparisons": comparisons,
        "granmix": g_table,
        "liggghts": l_table,
        // Per member: (time since mixing began [s], |paddle torque| [N m], kinetic energy [J]).
        "granmix_series": g_series,
        "liggghts_series": l_series,
        // Per member: (time since mixing began [s], overlapping pairs per particle × 2 [-]) every
        // 10 ms (LIGGGHTS's from its dumped positions).
        "granmix_contacts": g_contacts,
        "liggghts_contacts": l_contacts,
    });
    granmix_io::documents::write_json(&p.out.join("ensemble.json"), &json)?;
    granmix_io::atomic::write(&p.out.join("report.md"), report(p, &comparisons, &l_table))?;
    let n = comparisons.iter().filter(|c| c.significant).count();
    eprintln!("[ensemble] {n} of {} observables differ at the Holm-corrected 5 % level", comparisons.len());
    println!("{}", report(p, &comparisons, &l_table));
    Ok(())
}

/// The members' mean amplitude spectrum (root of the mean power per frequency).
fn mean_spectrum(spectra: &[Vec<(f64, f64)>]) -> Vec<(f64, f64)> {
    let Some(first) = spectra.first() else { return Vec::new() };
    first
        .iter()
        .enumerate()
        .map(|(k, &(f, _))| {
            let powers: Vec<f64> = spectra.iter().filter_map(|s| s.get(k)).map(|(_, a)| a * a).collect();
            (f, (powers.iter().sum::<f64>() / powers.len() as f64).sqrt())
        })
        .collect()
}

/// Both codes' mean torque spectra in one chart (`STEM.svg` and `STEM.png`).
fn spectrum_chart(stem: &Path, p: &Params, g: &[(f64, f64)], l: &[(f64, f64)]) -> granmix::Result<()> {
    use granmix::io::charts::{write_chart, LineChart, Point, Series};
    let series = |name: &str, s: &[(f64, f64)]| Series {
        name: name.to_string(),
        points: s.iter().map(|&(x, y)| Point { x, y: 1e3 * y, err: None }).collect(),
    };
    let chart = LineChart {
        title: format!(
            "Paddle torque spectrum, {} members each, {:.0} rpm, {}–{} s of mixing",
            p.members, p.rpm, WINDOW.0, WINDOW.1
        ),
        x_label: "frequency [Hz]".into(),
        y_label: "torque amplitude [mN m]".into(),
        series: vec![series("granmix", g), series("LIGGGHTS", l)],
        y_range: None,
        x_categories: None,
        markers_only: false,
    };
    write_chart(stem, &chart.svg())?;
    Ok(())
}

/// Sets the rolling friction of every interaction of `s` (particle pairs and walls) to `mu_r`.
fn set_rolling_friction(s: &mut Scenario, mu_r: f64) {
    let m = &mut s.materials;
    for i in [
        &mut m.excipient.self_interaction,
        &mut m.excipient.wall_interaction,
        &mut m.api.self_interaction,
        &mut m.api.wall_interaction,
        &mut m.excipient_api,
    ]
    .into_iter()
    .flatten()
    {
        i.rolling_friction = mu_r;
    }
}

fn push(table: &mut Table, member: Vec<(String, f64)>) {
    for (name, v) in member {
        match table.iter_mut().find(|(n, _)| *n == name) {
            Some((_, vs)) => vs.push(v),
            None => table.push((name, vec![v])),
        }
    }
}

fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Mean and standard deviation of the values of `rows` (time since mixing began, value) inside
/// the window.
fn window_stats(rows: &[(f64, f64)]) -> (f64, f64) {
    let v: Vec<f64> =
        rows.iter().filter(|(t, _)| *t >= WINDOW.0 - 1e-9 && *t <= WINDOW.1 + 1e-9).map(|r| r.1).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, var.sqrt())
}

fn snapshot_observables(
    snaps: &[(f64, granmix::gap::dataset::Snapshot)],
    ctx: &Context,
    analyzer: &mut Analyzer,
) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (k, (t, s)) in snaps.iter().enumerate() {
        let last = k + 1 == snaps.len();
        let tag = format!("{:.0} ms", t * 1e3);
        for f in snapshot_features("s", s, ctx, analyzer, false) {
            let key = f.name.trim_start_matches("s.");
            if key == "mixing_degree" || last {
                out.push((format!("{key} @ {tag}"), f.value));
            }
        }
        if last {
            let mean_z = s.position.iter().map(|p| p.z).sum::<f64>() / s.position.len() as f64;
            out.push((format!("mean height @ {tag} [m]"), mean_z));
        }
    }
    out
}

/// A member's observables, its torque and kinetic-energy series `(t [s], torque [N m], KE [J])`
/// every 10 ms, its torque amplitude spectrum `(f [Hz], amplitude [N m])` over the window, and
/// its contacts per particle `(t [s], 2 × overlapping pairs / particles)` every 10 ms of mixing.
type Member = (Vec<(String, f64)>, Vec<(f64, f64, f64)>, Vec<(f64, f64)>, Vec<(f64, f64)>);

/// The one-sided spectrum of the torque `(t [s], torque [N m])` sampled every
/// [`SPECTRUM_EVERY`] inside the averaging window: the mean removed, a Hann window, and scaled so
/// that the sum of the squared amplitudes is the variance of the torque; `(f [Hz], amplitude)`
/// from the first non-zero frequency to the Nyquist frequency.
pub(crate) fn torque_spectrum(torque: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let x: Vec<f64> = torque.iter().filter(|r| r.0 >= WINDOW.0 - 1e-9 && r.0 <= WINDOW.1 + 1e-9).map(|r| r.1).collect();
    let n = x.len();
    if n < 8 {
        return Vec::new();
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> =
        (0..n).map(|k| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos()).collect();
    let w2: f64 = w.iter().map(|v| v * v).sum();
    (1..=n / 2)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            for (j, (xj, wj)) in x.iter().zip(&w).enumerate() {
                let phase = -2.0 * std::f64::consts::PI * (k * j) as f64 / n as f64;
                re += (xj - mean) * wj * phase.cos();
                im += (xj - mean) * wj * phase.sin();
            }
            // One-sided: every bin but the Nyquist one stands for its negative twin too.
            let twice = if 2 * k == n { 1.0 } else { 2.0 };
            (k as f64 / (n as f64 * SPECTRUM_EVERY), (twice * (re * re + im * im) / (n as f64 * w2)).sqrt())
        })
        .collect()
}

/// The RMS torque fluctuation in each of [`BANDS`] from a spectrum [N m].
fn band_rms(spectrum: &[(f64, f64)]) -> Vec<(String, f64)> {
    BANDS
        .iter()
        .map(|&(lo, hi)| {
            let power: f64 = spectrum.iter().filter(|(f, _)| *f > lo && *f <= hi).map(|(_, a)| a * a).sum();
            (format!("torque RMS {lo:.0}–{hi:.0} Hz [N m]"), power.sqrt())
        })
        .collect()
}

/// The torque rows with the kinetic energy of the same time, over mixing.
fn series_of(torque: &[(f64, f64)], ke: &[(f64, f64)]) -> Vec<(f64, f64, f64)> {
    torque
        .iter()
        .filter(|a| a.0 > 1e-9)
        .filter_map(|a| ke.iter().find(|b| (b.0 - a.0).abs() < 1e-6).map(|b| (a.0, a.1, b.1)))
        .collect()
}

fn granmix_member(dir: &Path, ctx: &Context, analyzer: &mut Analyzer) -> granmix::Result<Member> {
    let run = RunRecord::read(dir)?;
    let torque: Vec<(f64, f64)> = run.series(Quantity::Torque)?.iter().map(|r| (r.0, r.1.abs())).collect();
    // Kinetic energy and contacts per particle from the time series.
    let rows = read_table::<TimeSeriesRow>(&dir.join("timeseries.csv"))?;
    let mix_start = run.summary.mix_start;
    let (mut ke, mut cn) = (Vec::new(), Vec::new());
    for r in &rows {
        let parcels = (r.excipient_parcels + r.api_parcels) as f64;
        ke.push((r.time - mix_start, r.kinetic_energy));
        cn.push((r.time - mix_start, 2.0 * r.contacts as f64 / parcels));
    }
    let mut snaps = Vec::new();
    for t in SNAPSHOTS {
        snaps.push(run.snapshot(t)?);
    }
    let fine: Vec<(f64, f64)> = read_table::<LoadsRow>(&dir.join(granmix::run::LOADS_FILE))?
        .iter()
        .filter(|r| r.time > mix_start + 1e-9)
        .map(|r| (r.time - mix_start, r.stirrer_torque))
        .collect();
    Ok(finish(&torque, &fine, &ke, &cn, &snaps, ctx, analyzer))
}

fn liggghts_member(dir: &Path, ctx: &Context, analyzer: &mut Analyzer) -> granmix::Result<Member> {
    let log = std::fs::read_to_string(dir.join("log.lammps")).map_err(|e| e.to_string())?;
    let (mut torque, mut ke, mut cn, mut fine) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut cols: Option<(usize, usize, usize)> = None;
    let fine_every = (SPECTRUM_EVERY / DT).round() as u64;
    let every = (EVERY / DT).round() as u64;
    for line in log.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if w.first() == Some(&"Step") {
            let at = |n: &str| w.iter().position(|x| *x == n);
            cols = match (at("KinEng"), at("tz").or(at("v_tz")), at("c_cnave").or(at("cnave"))) {
                (Some(a), Some(b), Some(c)) => Some((a, b, c)),
                _ => None,
            };
            continue;
        }
        let Some((a, b, c)) = cols else { continue };
        let Ok(step) = w.first().map_or(Err(()), |s| s.parse::<u64>().map_err(|_| ())) else { continue };
        let num = |k: usize| w.get(k).and_then(|v| v.parse::<f64>().ok());
        if let (Some(e), Some(tz), Some(c)) = (num(a), num(b), num(c)) {
            if step > SETTLE_STEPS && (step - SETTLE_STEPS).is_multiple_of(fine_every) {
                fine.push(((step - SETTLE_STEPS) as f64 * DT, tz));
            }
            // The same sampling as granmix's time series: every 10 ms of mixing.
            if step > SETTLE_STEPS && (step - SETTLE_STEPS).is_multiple_of(every) {
                let t = (step - SETTLE_STEPS) as f64 * DT;
                torque.push((t, tz.abs()));
                ke.push((t, e));
                cn.push((t, c));
            }
        }
    }
    if torque.len() < 10 {
        return Err(format!("{}: {} thermo rows of mixing; the run is incomplete", dir.display(), torque.len()).into());
    }
    // One read of the dump for the snapshots and the contact frames.
    let dump = dir.join("dump.mix");
    let frames = granmix::io::dump::read_dump(&dump).map_err(|e| e.to_string())?;
    let mut snaps = Vec::new();
    for t in SNAPSHOTS {
        let step = SETTLE_STEPS + (t / DT).round() as u64;
        snaps.push((t, snapshot_from_frames(&frames, &dump, Some(step), &[2], 1.0)?));
    }
    let _ = MIX_STEPS;
    // The contacts per particle are counted as granmix counts them, from the overlaps of the
    // dumped positions (a frame every 10 ms): LIGGGHTS's `contact/atom/gran` also counts every
    // neighbour pair flagged in its contact history, and in a flowing bed some of those no longer
    // overlap (docs/validation.md). Its own figure is kept beside.
    let mut touching = Vec::new();
    for f in frames.iter().filter(|f| f.step > SETTLE_STEPS) {
        let t = (f.step - SETTLE_STEPS) as f64 * DT;
        let radius = f.radius.as_ref().ok_or_else(|| format!("{}: the dump has no radius", dir.display()))?;
        touching.push((t, 2.0 * touching_pairs(&f.position, radius) as f64 / f.position.len().max(1) as f64));
    }
    if touching.iter().filter(|(t, _)| *t >= WINDOW.0 - 1e-9 && *t <= WINDOW.1 + 1e-9).count() < 2 {
        return Err(format!("{}: fewer than two dump frames in the averaging window", dir.display()).into());
    }
    let mut m = finish(&torque, &fine, &ke, &touching, &snaps, ctx, analyzer);
    m.0.push((COMPUTE_CONTACTS.to_string(), window_stats(&cn).0));
    Ok(m)
}

/// LIGGGHTS's own contacts per particle (`compute contact/atom/gran`), a LIGGGHTS-only entry of
/// its table: no granmix member has it, so it is reported, not compared.
const COMPUTE_CONTACTS: &str = "contacts per particle (LIGGGHTS contact/atom/gran)";

/// Pairs of spheres that overlap, `|x_i − x_j| < r_i + r_j` (granmix's count, `World::contact_count`).
fn touching_pairs(position: &[glam::DVec3], radius: &[f64]) -> usize {
    let largest = radius.iter().copied().fold(0.0f64, f64::max);
    if position.len() < 2 || largest <= 0.0 {
        return 0;
    }
    let h = 2.0 * largest;
    let cell = |x: glam::DVec3| ((x.x / h).floor() as i64, (x.y / h).floor() as i64, (x.z / h).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = std::collections::HashMap::new();
    for (i, &x) in position.iter().enumerate() {
        grid.entry(cell(x)).or_default().push(i);
    }
    let mut n = 0;
    for (i, &x) in position.iter().enumerate() {
        let (cx, cy, cz) = cell(x);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(members) = grid.get(&(cx + dx, cy + dy, cz + dz)) else { continue };
                    for &j in members.iter().filter(|&&j| j > i) {
                        let rs = radius[i] + radius[j];
                        if (x - position[j]).length_squared() < rs * rs {
                            n += 1;
                        }
                    }
                }
            }
        }
    }
    n
}

/// A member from its torque (every 10 ms, and every 1 ms for the spectrum), kinetic-energy and
/// contact series `(t, value)` and its snapshots.
fn finish(
    torque: &[(f64, f64)],
    fine: &[(f64, f64)],
    ke: &[(f64, f64)],
    cn: &[(f64, f64)],
    snaps: &[(f64, granmix::gap::dataset::Snapshot)],
    ctx: &Context,
    analyzer: &mut Analyzer,
) -> Member {
    let spectrum = torque_spectrum(fine);
    let mut obs = member(window_stats(torque), window_stats(ke).0, window_stats(cn).0, band_rms(&spectrum));
    obs.extend(snapshot_observables(snaps, ctx, analyzer));
    (obs, series_of(torque, ke), spectrum, cn.iter().filter(|r| r.0 > 1e-9).copied().collect())
}

fn member(torque: (f64, f64), ke: f64, cn: f64, bands: Vec<(String, f64)>) -> Vec<(String, f64)> {
    let mut out = vec![("torque mean [N m]".to_string(), torque.0), ("torque std [N m]".to_string(), torque.1)];
    out.extend(bands);
    out.push(("kinetic energy [J]".to_string(), ke));
    out.push(("contacts per particle".to_string(), cn));
    out
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (m, (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
}

/// Welch's test of every observable, Holm-corrected.
fn compare(g: &Table, l: &Table) -> granmix::Result<Vec<Comparison>> {
    let mut out = Vec::new();
    for (name, gv) in g {
        let Some((_, lv)) = l.iter().find(|(n, _)| n == name) else { continue };
        let ((mg, sg), (ml, sl)) = (mean_sd(gv), mean_sd(lv));
        let (ng, nl) = (gv.len() as f64, lv.len() as f64);
        let (vg, vl) = (sg * sg / ng, sl * sl / nl);
        let se = (vg + vl).sqrt();
        let d = mg - ml;
        let df = if se > 0.0 { (vg + vl).powi(2) / (vg * vg / (ng - 1.0) + vl * vl / (nl - 1.0)) } else { 1.0 };
        let t = StudentsT::new(0.0, 1.0, df.max(1.0)).map_err(|e| e.to_string())?;
        let p = if se > 0.0 {
            2.0 * (1.0 - t.cdf((d / se).abs()))
        } else if d == 0.0 {
            1.0
        } else {
            0.0
        };
        let half = t.inverse_cdf(0.975) * se;
        out.push(Comparison {
            name: name.clone(),
            granmix: (mg, sg),
            liggghts: (ml, sl),
            difference: (d, d - half, d + half),
            relative: if ml != 0.0 { d / ml.abs() } else { f64::NAN },
            p: (p, p),
            significant: false,
        });
    }
    // Holm: the k-th smallest p times (m − k), made monotone.
    let m = out.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| out[a].p.0.total_cmp(&out[b].p.0));
    let mut running = 0.0f64;
    for (k, &i) in order.iter().enumerate() {
        running = running.max(((m - k) as f64 * out[i].p.0).min(1.0));
        out[i].p.1 = running;
        out[i].significant = running < LEVEL;
    }
    Ok(out)
}

fn report(p: &Params, c: &[Comparison], liggghts: &Table) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Stirred parity with LIGGGHTS as ensembles\n");
    let (flag, case) = match p.case {
        Case::Layered => (
            "",
            "the case of `data/liggghts-stir/model.ron` (6000 spheres of 4 mm, excipient below and API on top, in the \
             reference cylinder)",
        ),
        Case::Reference => (
            " --case reference",
            "the shared stirred reference case B (20,000 spheres of 4 mm of one material in the reference cylinder \
             under its paddle and lid; the top 40 % labelled as a tracer for the mixing observables)",
        ),
    };
    let mut rolling = p.rolling.map_or(String::new(), |r| format!(" --rolling {r}"));
    if p.liggghts_walls {
        rolling.push_str(" --liggghts-walls");
    }
    if p.liggghts_epsd2 {
        rolling.push_str(" --liggghts-epsd2");
    }
    let _ = writeln!(
        s,
        "`cargo xtask ensemble{flag} --members {} --rpm {}{rolling}`: {case}; paddle at rest 0.08 s, then 0.2 s at {} \
         rpm; {} runs of each code from jittered copies of one lattice (±0.1 µm){}. Time series sampled every 10 ms of \
         mixing and averaged over {}–{} s; the torque spectrum from the torque every 1 ms over the same window (Hann \
         window, {} Hz resolution), its RMS in bands. Welch's two-sided t-test per observable; a difference counts \
         when its Holm-corrected p-value over all {} observables is below {LEVEL}.\n",
        p.members,
        p.rpm,
        p.rpm,
        p.members,
        p.rolling.map_or(String::new(), |r| format!(", rolling friction {r} on every pair in both codes"))
            + if p.liggghts_walls {
                "; granmix with LIGGGHTS's rolling rate against a wall (`contact_law.wall_rolling: \"liggghts\"`, the \
                 wall's spin ignored)"
            } else {
                ""
            }
            + if p.liggghts_epsd2 {
                "; granmix with LIGGGHTS's EPSD2 update (`contact_law.rolling: \"epsd2-unprojected\"`, the stored \
                 torque not projected onto the tangent plane)"
            } else {
                ""
            },
        WINDOW.0,
        WINDOW.1,
        (1.0 / (WINDOW.1 - WINDOW.0 + SPECTRUM_EVERY)).round(),
        c.len()
    );
    let _ =
        writeln!(s, "| observable | granmix (mean ± sd) | LIGGGHTS (mean ± sd) | granmix − LIGGGHTS [95 % CI] | relative | p | p (Holm) | counts |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for x in c {
        let _ = writeln!(
            s,
            "| {} | {} ± {} | {} ± {} | {} [{}, {}] | {:+.1} % | {:.3} | {:.3} | {} |",
            x.name,
            g4(x.granmix.0),
            g4(x.granmix.1),
            g4(x.liggghts.0),
            g4(x.liggghts.1),
            g4(x.difference.0),
            g4(x.difference.1),
            g4(x.difference.2),
            100.0 * x.relative,
            x.p.0,
            x.p.1,
            if x.significant { "**yes**" } else { "no" }
        );
    }
    let own = liggghts.iter().find(|(n, _)| n == COMPUTE_CONTACTS).map(|(_, v)| mean_sd(v));
    let overlaps = c.iter().find(|x| x.name == "contacts per particle");
    if let (Some((m, sd)), Some(x)) = (own, overlaps) {
        let _ = writeln!(
            s,
            "\nThe contacts per particle are the overlapping pairs in both codes, LIGGGHTS's counted from its dumped \
             positions. LIGGGHTS's own `compute contact/atom/gran` gives {} ± {} over the same window ({:+.1} % on its \
             overlaps): besides the overlaps it counts every neighbour pair flagged in its contact history, and in a \
             flowing bed some flagged pairs no longer overlap (at rest the two counts agree).",
            g4(m),
            g4(sd),
            100.0 * (m / x.liggghts.0 - 1.0)
        );
    }
    let _ = writeln!(
        s,
        "\n![Paddle torque spectrum of both codes](torque_spectrum.png)\n\n*The members' mean torque amplitude spectrum \
         (SVG beside the PNG; the spectra per code in `ensemble.json`).*"
    );
    s
}

/// Four significant digits.
fn g4(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_touching_pairs_are_those_a_full_search_finds() {
        let mut state = 7u64;
        let mut u = || uniform(&mut state);
        let n = 600;
        let position: Vec<glam::DVec3> =
            (0..n).map(|_| 0.03 * glam::DVec3::new(u(), u(), u()) - glam::DVec3::splat(0.01)).collect();
        let radius: Vec<f64> = (0..n).map(|k| if k % 3 == 0 { 0.002 } else { 0.001 }).collect();
        let mut brute = 0;
        for i in 0..n {
            for j in i + 1..n {
                let rs = radius[i] + radius[j];
                brute += usize::from((position[i] - position[j]).length_squared() < rs * rs);
            }
        }
        assert!(brute > 100, "the case must have contacts: {brute}");
        assert_eq!(touching_pairs(&position, &radius), brute);
        assert_eq!(touching_pairs(&position[..1], &radius[..1]), 0);
    }

    /// A torque of mean 0.2 N m with a 13.3 Hz oscillation of amplitude 0.05 N m and a 200 Hz one
    /// of 0.01 N m, sampled every 1 ms over the window.
    fn signal() -> Vec<(f64, f64)> {
        (0..=200)
            .map(|k| {
                let t = k as f64 * SPECTRUM_EVERY;
                let w = 2.0 * std::f64::consts::PI * t;
                (t, 0.2 + 0.05 * (w * 40.0 / 3.0).sin() + 0.01 * (w * 200.0).cos())
            })
            .collect()
    }

    #[test]
    fn the_spectrum_carries_the_variance_in_the_right_bands() {
        let spectrum = torque_spectrum(&signal());
        // 151 samples in 0.05–0.2 s: bins of 6.6 Hz up to the Nyquist 500 Hz.
        assert_eq!(spectrum.len(), 75);
        assert!((spectrum[0].0 - 1000.0 / 151.0).abs() < 1e-9);
        // Parseval with the Hann window: the total is the variance, 0.05²/2 + 0.01²/2, within
        // the leakage of tones that do not fall on a bin.
        let total: f64 = spectrum.iter().map(|(_, a)| a * a).sum();
        let variance = 0.5 * (0.05f64.powi(2) + 0.01f64.powi(2));
        assert!((total / variance - 1.0).abs() < 0.05, "total {total:.3e} against {variance:.3e}");
        let bands = band_rms(&spectrum);
        let rms = |k: usize| bands[k].1;
        assert!((rms(0) / (0.05 / 2f64.sqrt()) - 1.0).abs() < 0.05, "{bands:?}");
        assert!(rms(1) < 0.1 * rms(0), "{bands:?}");
        assert!((rms(2) / (0.01 / 2f64.sqrt()) - 1.0).abs() < 0.05, "{bands:?}");
    }

    #[test]
    fn a_constant_torque_has_no_spectrum() {
        let flat: Vec<(f64, f64)> = (0..=200).map(|k| (k as f64 * SPECTRUM_EVERY, 0.3)).collect();
        assert!(torque_spectrum(&flat).iter().all(|(_, a)| *a < 1e-12));
        assert!(torque_spectrum(&flat[..20]).is_empty());
    }
}
