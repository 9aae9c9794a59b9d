//! The diagnosis itself, free of files and runs: standardised residuals (where the gap lies),
//! candidate magnitudes fitted on grouped training conditions and scored on the withheld ones
//! (which effect causes it), and the gap before and after (how far it shrinks).
//!
//! Method (`docs/gap.md`, physics reference §D.5):
//! * For condition c and feature f, `t = (y − μ) / sqrt(σ_meas² + σ_seed² (1 + 1/R))`: μ is the
//!   base model's mean over its replicate seeds, R the fewest seeds of any library variant,
//!   σ_seed the model's seed-to-seed spread in that condition, pooled over the base model and
//!   every library variant (its stand-in for batch-to-batch variation; the base model's own
//!   with [`DiagnoseOptions::own_seed_spread`]), σ_meas the measurement's own noise. σ_seed is
//!   estimated, so t has Student's distribution with the Welch–Satterthwaite degrees of freedom of the denominator; the residual `z` is the normal
//!   deviate with the same tail probability (equal to t with a large library, much smaller than
//!   t when two replicates happen to agree).
//! * A gap exists where |z| > 2 after a Holm correction over all cells, when Σz² is improbable
//!   under χ² with as many degrees of freedom as cells (p < 0.05), or when the targeted test of
//!   the library says so ([`TargetedTest`]: some candidate's held-out ΔG beyond the 95 % point
//!   of the largest ΔG any candidate reaches in redrawn worlds without an effect).
//! * A candidate's response in its magnitude is the piecewise-linear surface through its library
//!   levels. Its magnitude is fitted (least Σ of the cells' Student-t deviances `ν ln(1 + t²/ν)`,
//!   which is Σt² with many degrees of freedom) on the conditions of all groups but one and
//!   scored on the withheld group, for every group in turn: the held-out deviance reduction `ΔG`, the
//!   gap reduction `GR = 1 − G_e / G_0`, with 5–95 % intervals from a parametric bootstrap of the
//!   measurements and of the library's replicates (the draws' spread, centred on the estimate:
//!   see `centred_interval`). A candidate explains the gap when there is one, its `ΔG` is above 4
//!   and above the targeted test's threshold (without the test, `null_draws: 0`: above 4 with
//!   the lower bound of GR above 0), and its signature (the residual change it makes) points
//!   along the residuals (cosine > 0.3; each cell weighed as its deviance weighs it).

use super::export::Noise;
use crate::mixing::stats::{gamma_p, t_as_normal_deviate, t_deviance};
use serde::{Deserialize, Serialize};

/// One feature of one condition: what was measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Condition index.
    pub condition: usize,
    /// Feature name.
    pub feature: String,
    /// Region, where the feature has one.
    pub region: Option<String>,
    /// Window, where the feature has one.
    pub window: Option<String>,
    /// Measured value.
    pub measured: f64,
    /// Measurement noise σ_meas.
    pub sigma_meas: f64,
}

/// Simulated values of every cell: `[replicate][cell]`.
pub type Replicates = Vec<Vec<f64>>;

/// What the diagnosis works on.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GapInput {
    /// Condition names.
    pub conditions: Vec<String>,
    /// Group of each condition.
    pub groups: Vec<String>,
    /// Fill of each condition: the measurements of conditions of one fill share their seed
    /// deviation in the targeted test's worlds and in the bootstrap, as a library seed's
    /// conditions do. `None`, or a list shorter than `conditions`: a fill of its own.
    #[serde(default)]
    pub fills: Vec<Option<String>>,
    /// The measured cells.
    pub cells: Vec<Cell>,
    /// The base model's replicates.
    pub base: Replicates,
    /// Candidates: name, magnitudes (neutral first) and the replicates at each non-neutral one.
    pub candidates: Vec<CandidateRuns>,
}

/// A candidate's library runs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CandidateRuns {
    /// Name.
    pub name: String,
    /// The neutral magnitude.
    pub neutral: f64,
    /// Non-neutral magnitudes and their replicates.
    pub levels: Vec<(f64, Replicates)>,
}

/// Settings of the diagnosis.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct DiagnoseOptions {
    /// Held-out χ² reduction an explaining candidate needs.
    pub min_delta_g: f64,
    /// Smallest signature cosine of an explaining candidate.
    pub min_signature: f64,
    /// Bootstrap draws.
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// Grid points of a magnitude fit.
    pub grid: usize,
    /// Draws of the no-effect world behind the targeted test (0: no targeted test).
    #[serde(default = "default_null_draws")]
    pub null_draws: usize,
    /// σ_seed from the base model's own seeds (at least [`OWN_SPREAD_REPLICATES`]), each
    /// candidate variant carrying its own multiple of it, and every model scored by its
    /// likelihood; off (the default): σ_seed pooled over the whole library, one for all models.
    ///
    /// The candidates change the spread as well as the mean (a stronger cohesion or air drag
    /// makes the bed-layer samples vary three to seven times as much from seed to seed), so the
    /// pooled spread overstates the base model's and blunts the tests on weak effects. But on
    /// the twin validation the own spread identified fewer causes (5 of 12, where the pooled
    /// spread scored the same way identified 10 of 12): with the base σ small, the candidates' piecewise-linear surfaces through two seeds a
    /// level miss the data by more than σ, which the pooled spread absorbs (`docs/gap.md`).
    #[serde(default)]
    pub own_seed_spread: bool,
    /// Whose seed noise the measurements of the targeted test's worlds without an effect carry.
    /// [`NullNoise::BaseModel`] (the default): one of the base model's replicates' deviations,
    /// since such a world's data are a base-model run. [`NullNoise::Library`]: a deviation of
    /// any library replicate, the candidate variants that scatter up to six times as much
    /// included; the test is then conservative (on 90 null scorings of the twin validation, 1
    /// p-value below 0.05 against 4 with the base model's noise, where a calibrated test puts
    /// 4.5; `docs/gap.md`, "Twin datasets"). With fewer than [`BASE_NOISE_REPLICATES`] base
    /// replicates the library's is used: two base seeds give one deviation and its mirror
    /// image, too few to stand for the seed noise.
    #[serde(default)]
    pub null_noise: NullNoise,
}

/// The seed noise of the measurements in the targeted test's worlds without an effect
/// ([`DiagnoseOptions::null_noise`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum NullNoise {
    /// A whole deviation of any library replicate, the base model's or a candidate variant's.
    Library,
    /// A whole deviation of one of the base model's replicates.
    #[default]
    BaseModel,
}

/// The fewest base-model replicates whose deviations the worlds' measurements draw from under
/// [`NullNoise::BaseModel`]; below, they draw from the whole library's.
pub const BASE_NOISE_REPLICATES: usize = 4;

/// What a targeted test read from a file written before [`TargetedTest::noise`] existed used.
fn library_noise() -> NullNoise {
    NullNoise::Library
}

/// The fewest worlds without an effect a targeted test takes: its 95 % point needs 20.
pub const MIN_WORLDS: usize = 20;

/// Refuses a world count below [`MIN_WORLDS`], in the words of the `--worlds` option.
pub fn check_worlds(worlds: usize) -> Result<(), String> {
    if worlds < MIN_WORLDS {
        return Err(format!(
            "--worlds {worlds}: the targeted test's 95 % point needs at least {MIN_WORLDS} worlds without an effect \
             (default {})",
            default_null_draws()
        ));
    }
    Ok(())
}

fn default_null_draws() -> usize {
    200
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        Self {
            min_delta_g: 4.0,
            min_signature: 0.3,
            bootstrap: 200,
            seed: 7,
            grid: 201,
            null_draws: 200,
            own_seed_spread: false,
            null_noise: NullNoise::BaseModel,
        }
    }
}

/// One cell's residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    /// The cell.
    pub cell: Cell,
    /// The base model's mean.
    pub simulated: f64,
    /// Seed-to-seed standard deviation of the model ([`Where::seed_spread`] says whence).
    pub sigma_seed: f64,
    /// Combined σ.
    pub sigma: f64,
    /// Degrees of freedom of σ (Welch–Satterthwaite: those of the seed variance, more
    /// where the measurement's known noise dominates; `None` without seed noise).
    #[serde(default)]
    pub dof: Option<f64>,
    /// Standardised residual on the normal scale: `(y − μ) / σ` has Student's t distribution with
    /// `dof` degrees of freedom and is reported as the normal deviate with the same tail
    /// probability, so a seed variance from two replicates that agree by chance does not make
    /// noise look like a large gap.
    pub z: f64,
    /// Two-sided p-value of |z|.
    pub p: f64,
    /// Significant after the Holm correction at 5 %.
    pub significant: bool,
}

/// The gap summed over a grouping (condition, feature family, region, window).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contribution {
    /// The group's label.
    pub label: String,
    /// Σz² over its cells.
    pub chi2: f64,
    /// Cells in it.
    pub cells: usize,
    /// Its share of the total Σz².
    pub share: f64,
}

/// Where the gap lies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Where {
    /// Every cell, largest |z| first.
    pub residuals: Vec<Residual>,
    /// Σz² of the base model over all cells.
    pub chi2: f64,
    /// Its p-value under χ² with `residuals.len()` degrees of freedom.
    pub p: f64,
    /// Whether a gap exists: p < 0.05, a Holm-significant cell, or the targeted test below 5 %.
    pub gap: bool,
    /// The targeted test of the candidate library (none without candidates).
    #[serde(default)]
    pub targeted: Option<TargetedTest>,
    /// Where σ_seed comes from, in words: the base model's own seeds, or the library pooled.
    #[serde(default)]
    pub seed_spread: String,
    /// By condition, feature family, region and window.
    pub by_condition: Vec<Contribution>,
    /// By feature family (the part of the name before its first dot).
    pub by_observable: Vec<Contribution>,
    /// By region.
    pub by_region: Vec<Contribution>,
    /// By window.
    pub by_window: Vec<Contribution>,
}

/// The targeted test: is the best candidate's held-out deviance reduction larger than any
/// candidate reaches in a world without an effect?
///
/// Σz² over every cell tests for a gap in any direction and spends its degrees of freedom on
/// directions no candidate can take; a weak effect of one candidate moves a few cells by a
/// fraction of σ each and hides in it. Each draw of the no-effect world redraws the base
/// replicates and the measurements around the base model's means, every candidate replicate
/// around its variant's mean (so the seed spread's own estimate is redrawn too), and runs the
/// same held-out scoring; the largest ΔG over the candidates in each draw gives the null
/// distribution, which holds the multiple comparison over the library. The seed noise of each
/// drawn replicate is a whole deviation vector of one library replicate from its variant's
/// mean, so it is correlated across cells as real seed noise is, and each measured fill (a
/// condition, or the conditions mixed from one bed, [`GapInput::fills`]) draws one of the base
/// model's replicates' ([`DiagnoseOptions::null_noise`]; with
/// [`DiagnoseOptions::own_seed_spread`]: each cell drawn on its own, with its variant's
/// multiple of σ_seed); the measurements add their own noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetedTest {
    /// The largest held-out ΔG of any candidate on the data.
    pub max_delta_g: f64,
    /// The 95 % point of that largest ΔG over the no-effect draws: a candidate explains the gap
    /// only above it.
    pub threshold: f64,
    /// Share of the no-effect draws whose largest ΔG reaches the data's: `(1 + k) / (1 + B)`.
    pub p: f64,
    /// Draws.
    pub draws: usize,
    /// Whose seed noise the worlds' measurements carried: [`DiagnoseOptions::null_noise`], or
    /// the library's where the base model has fewer than [`BASE_NOISE_REPLICATES`] replicates
    /// or the own spread draws every cell on its own (a file written before this field existed
    /// used the library's).
    #[serde(default = "library_noise")]
    pub noise: NullNoise,
}

impl TargetedTest {
    /// Two Monte Carlo standard errors of a p-value at the 5 % level from this test's draws:
    /// `2 √(0.05 × 0.95 / B)`, 0.031 with 200 worlds and 0.014 with 1,000.
    pub fn monte_carlo_margin(&self) -> f64 {
        2.0 * (0.05 * 0.95 / self.draws.max(1) as f64).sqrt()
    }

    /// Whether p lies within [`Self::monte_carlo_margin`] of the 5 % level: more worlds could
    /// put it on the other side, so the verdict says so.
    pub fn borderline(&self) -> bool {
        (self.p - 0.05).abs() < self.monte_carlo_margin()
    }
}

/// A candidate's score.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateScore {
    /// Name.
    pub name: String,
    /// Magnitude fitted on all conditions.
    pub magnitude: f64,
    /// Its interval (Δχ² ≤ 1, scaled by the fit's reduced χ² when above 1).
    pub magnitude_interval: (f64, f64),
    /// Held-out deviance (Σt² with many degrees of freedom) of the base model, summed over the
    /// folds.
    pub g0: f64,
    /// Held-out deviance with the candidate at each fold's fitted magnitude.
    pub ge: f64,
    /// `g0 − ge`.
    pub delta_g: f64,
    /// `1 − ge / g0`.
    pub gap_reduction: f64,
    /// 5–95 % bootstrap interval of the gap reduction, centred on `gap_reduction`.
    pub gap_reduction_interval: (f64, f64),
    /// Cosine between the residuals and the change the candidate makes.
    pub signature: f64,
    /// Whether it explains the gap.
    pub explains: bool,
    /// Magnitude fitted in each fold (withheld group, magnitude).
    pub folds: Vec<(String, f64)>,
}

/// A pair of candidates scored together (their effects added).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairScore {
    /// The two names.
    pub names: (String, String),
    /// Magnitudes fitted on all conditions.
    pub magnitudes: (f64, f64),
    /// Held-out deviance with the pair.
    pub ge: f64,
    /// `1 − ge / g0`.
    pub gap_reduction: f64,
    /// Held-out χ² below the best single candidate's (positive: better).
    pub gain_over_best: f64,
    /// Whether it does clearly better (gain > the explaining threshold).
    pub clearly_better: bool,
}

/// The diagnosis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// Where the gap lies.
    pub r#where: Where,
    /// Candidates, best first (by held-out χ² reduction).
    pub candidates: Vec<CandidateScore>,
    /// The verdict's top candidate, if one explains the gap.
    pub top: Option<String>,
    /// The verdict in one sentence.
    pub verdict: String,
    /// Pairs of the leading candidates.
    pub pairs: Vec<PairScore>,
    /// Cells per condition in the held-out test sets.
    pub held_out_cells: usize,
}

/// The diagnosis cannot run on these inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnoseError(pub String);

impl std::fmt::Display for DiagnoseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DiagnoseError {}

fn mean_var(reps: &Replicates, cell: usize) -> (f64, f64, usize) {
    let n = reps.len();
    let m = reps.iter().map(|r| r[cell]).sum::<f64>() / n as f64;
    let ss = reps.iter().map(|r| (r[cell] - m).powi(2)).sum::<f64>();
    (m, ss, n)
}

/// Two-sided p-value of a standard normal |z|.
pub fn p_two_sided(z: f64) -> f64 {
    (1.0 - gamma_p(0.5, 0.5 * z * z)).clamp(0.0, 1.0)
}

/// The fewest base-model seeds [`DiagnoseOptions::own_seed_spread`] takes: below, the base
/// model's own spread rests on too few degrees of freedom per cell to stand alone.
pub const OWN_SPREAD_REPLICATES: usize = 4;

/// The model's surfaces: mean per cell at every library magnitude, and the seed variance.
struct Surfaces {
    base: Vec<f64>,
    /// Per candidate: sorted magnitudes with their mean vectors (the neutral one holds `base`).
    cand: Vec<Vec<(f64, Vec<f64>)>>,
    /// The seed variance of the model without an effect: pooled over the library, or the base
    /// model's own ([`DiagnoseOptions::own_seed_spread`]).
    seed_var: Vec<f64>,
    /// Degrees of freedom of each cell's seed variance.
    seed_dof: Vec<usize>,
    /// Per candidate, at each of `cand`'s magnitudes: each cell's seed variance as a multiple
    /// of `seed_var` (1 at the neutral magnitude; with the spread pooled over the library, 1
    /// everywhere). The multiple is the variant's summed over the cells of one feature family
    /// in every condition against the base model's, at least [`MIN_SPREAD_RATIO`].
    ratio: Vec<Vec<(f64, Vec<f64>)>>,
    /// The library's seed noise as it came: every replicate's deviation from its variant's mean
    /// over all cells, scaled to one seed's variance (empty with the own spread). Seed noise is
    /// correlated across cells (a seed that leaves more API at the top shifts every top-layer
    /// sample, snapshot cell and mixing degree together), and drawn whole it keeps that.
    deviations: Vec<Vec<f64>>,
    /// How many of `deviations`, from the first, are the base model's replicates'.
    base_deviations: usize,
    /// Whether `seed_var` is the base model's own.
    own_spread: bool,
    inv_r: f64,
}

/// The smallest seed-variance multiple a candidate variant is given: its own rests on two
/// seeds per cell, and a variant that happens to agree with itself must not become a model
/// without noise.
pub const MIN_SPREAD_RATIO: f64 = 0.25;

impl Surfaces {
    fn new(input: &GapInput, own_spread: bool) -> Result<Self, DiagnoseError> {
        let n = input.cells.len();
        if own_spread && input.base.len() < OWN_SPREAD_REPLICATES {
            return Err(DiagnoseError(format!(
                "the base model's own seed spread needs at least {OWN_SPREAD_REPLICATES} base seeds, the library has {}; give more base seeds (--base-replicates) or pool the spread over the library",
                input.base.len()
            )));
        }
        if input.base.len() < 2 {
            return Err(DiagnoseError(
                "the base model needs at least 2 replicate seeds to tell noise from a gap".into(),
            ));
        }
        let mut ss = vec![0.0; n];
        let mut dof = vec![0usize; n];
        let mut base = vec![0.0; n];
        for c in 0..n {
            let (m, s, k) = mean_var(&input.base, c);
            base[c] = m;
            ss[c] += s;
            dof[c] += k - 1;
        }
        let base_var: Vec<f64> = (0..n).map(|c| ss[c] / dof[c].max(1) as f64).collect();
        let base_dof = dof.clone();
        let mut cand = Vec::new();
        let mut min_r = input.base.len();
        for cr in &input.candidates {
            let mut levels = vec![(cr.neutral, base.clone())];
            for (m, reps) in &cr.levels {
                if reps.is_empty() {
                    return Err(DiagnoseError(format!("candidate {} has no runs at magnitude {m}", cr.name)));
                }
                min_r = min_r.min(reps.len());
                let mut mean = vec![0.0; n];
                for c in 0..n {
                    let (mu, s, k) = mean_var(reps, c);
                    mean[c] = mu;
                    ss[c] += s;
                    dof[c] += k - 1;
                }
                levels.push((*m, mean));
            }
            levels.sort_by(|a, b| a.0.total_cmp(&b.0));
            cand.push(levels);
        }
        let pooled_var: Vec<f64> = (0..n).map(|c| ss[c] / dof[c].max(1) as f64).collect();
        // Feature families: the part of a cell's feature name before its first dot.
        let family: Vec<&str> = input.cells.iter().map(|c| c.feature.split('.').next().unwrap_or("")).collect();
        let ratio = cand
            .iter()
            .enumerate()
            .map(|(e, levels)| {
                levels
                    .iter()
                    .map(|(m, _)| {
                        let reps = input.candidates[e].levels.iter().find(|l| l.0 == *m).map(|l| &l.1);
                        let r = match reps {
                            // A level left with one seed (the others failed) has no spread of
                            // its own to measure: it keeps the base model's.
                            Some(reps) if own_spread && reps.len() >= 2 => {
                                let own: Vec<f64> = (0..n)
                                    .map(|c| {
                                        let (_, s, k) = mean_var(reps, c);
                                        s / (k.max(2) - 1) as f64
                                    })
                                    .collect();
                                (0..n)
                                    .map(|c| {
                                        let same = (0..n).filter(|&d| family[d] == family[c]);
                                        let (v, b) = same.fold((0.0, 0.0), |(v, b), d| (v + own[d], b + base_var[d]));
                                        if b > 0.0 {
                                            (v / b).max(MIN_SPREAD_RATIO)
                                        } else {
                                            1.0
                                        }
                                    })
                                    .collect()
                            }
                            _ => vec![1.0; n],
                        };
                        (*m, r)
                    })
                    .collect()
            })
            .collect();
        let (seed_var, seed_dof) = if own_spread { (base_var, base_dof) } else { (pooled_var, dof) };
        // Every replicate's deviation from its variant's mean, over all cells, scaled to the
        // variance of one seed: `sqrt(k / (k − 1))` for k replicates.
        let mut deviations = Vec::new();
        if !own_spread {
            let groups =
                std::iter::once(&input.base).chain(input.candidates.iter().flat_map(|c| c.levels.iter().map(|l| &l.1)));
            for reps in groups.filter(|r| r.len() >= 2) {
                let k = reps.len() as f64;
                let scale = (k / (k - 1.0)).sqrt();
                let mean: Vec<f64> = (0..n).map(|c| reps.iter().map(|r| r[c]).sum::<f64>() / k).collect();
                deviations.extend(reps.iter().map(|r| (0..n).map(|c| (r[c] - mean[c]) * scale).collect::<Vec<f64>>()));
            }
        }
        // The base model's replicates come first (it has at least two).
        let base_deviations = if deviations.is_empty() { 0 } else { input.base.len() };
        Ok(Self {
            base,
            cand,
            seed_var,
            seed_dof,
            ratio,
            deviations,
            base_deviations,
            own_spread,
            inv_r: 1.0 / min_r as f64,
        })
    }

    /// Welch–Satterthwaite degrees of freedom of `sigma`: the measurement's σ is taken as known.
    fn dof(&self, cells: &[Cell], c: usize) -> f64 {
        let seed = self.seed_var[c] * (1.0 + self.inv_r);
        if seed <= 0.0 {
            return f64::INFINITY;
        }
        (cells[c].sigma_meas.powi(2) + seed).powi(2) / (seed * seed / self.seed_dof[c].max(1) as f64)
    }

    fn sigma(&self, cells: &[Cell], c: usize) -> f64 {
        self.sigma_scaled(&cells[c], c, 1.0)
    }

    /// The combined σ of cell `c` with the seed variance `ratio` times the base model's.
    fn sigma_scaled(&self, cell: &Cell, c: usize, ratio: f64) -> f64 {
        (cell.sigma_meas.powi(2) + self.seed_var[c] * ratio * (1.0 + self.inv_r)).sqrt().max(1e-12)
    }

    /// The candidate's mean in cell `c` at magnitude `m`.
    fn at(&self, e: usize, m: f64, c: usize) -> f64 {
        interpolate(&self.cand[e], m, c)
    }

    /// The candidate's seed variance in cell `c` at magnitude `m`, as a multiple of `seed_var`.
    fn ratio_at(&self, e: usize, m: f64, c: usize) -> f64 {
        interpolate(&self.ratio[e], m, c)
    }

    fn range(&self, e: usize) -> (f64, f64) {
        let l = &self.cand[e];
        (l[0].0, l[l.len() - 1].0)
    }
}

/// The piecewise-linear surface through `levels` (sorted magnitudes with a value per cell) at
/// magnitude `m` in cell `c`, constant beyond its ends.
fn interpolate(l: &[(f64, Vec<f64>)], m: f64, c: usize) -> f64 {
    if l.len() == 1 {
        return l[0].1[c];
    }
    let k = l.iter().position(|x| x.0 >= m).unwrap_or(l.len() - 1).clamp(1, l.len() - 1);
    let (m0, m1) = (l[k - 1].0, l[k].0);
    let w = if m1 > m0 { ((m - m0) / (m1 - m0)).clamp(0.0, 1.0) } else { 0.0 };
    l[k - 1].1[c] * (1.0 - w) + l[k].1[c] * w
}

struct Fitter<'a> {
    s: &'a Surfaces,
    cells: &'a [Cell],
    /// The base model's combined σ of each cell.
    sigma: Vec<f64>,
    /// Degrees of freedom of each cell's σ (infinite without seed noise).
    dof: Vec<f64>,
    grid: usize,
}

impl<'a> Fitter<'a> {
    fn new(s: &'a Surfaces, cells: &'a [Cell], grid: usize) -> Self {
        let sigma = (0..cells.len()).map(|c| s.sigma(cells, c)).collect();
        let dof = (0..cells.len()).map(|c| s.dof(cells, c)).collect();
        Self { s, cells, sigma, dof, grid: grid.max(3) }
    }

    /// Σ of the masked cells' Student-t deviances `ν ln(1 + t²/ν)` ([`t_deviance`]): Σt² when
    /// the seed variances rest on many degrees of freedom, while a cell whose σ came from two
    /// replicates that agreed by chance cannot dominate a fit or a held-out score.
    ///
    /// `model` gives each cell's mean and its seed variance as a multiple of the base model's
    /// (1: the base model's spread). A model with another spread is scored by its likelihood:
    /// the residual over its own σ, plus `ln(σ² / σ_base²)`, so a wider spread is no free gain.
    fn chi2(&self, y: &[f64], mask: &[bool], model: impl Fn(usize) -> (f64, f64)) -> f64 {
        (0..y.len())
            .filter(|c| mask[*c])
            .map(|c| {
                let (mean, ratio) = model(c);
                if ratio == 1.0 {
                    return t_deviance((y[c] - mean) / self.sigma[c], self.dof[c]);
                }
                let sigma = self.s.sigma_scaled(&self.cells[c], c, ratio);
                t_deviance((y[c] - mean) / sigma, self.dof[c]) + 2.0 * (sigma / self.sigma[c]).ln()
            })
            .sum()
    }

    /// Candidate `e` at magnitude `m` in cell `c`: mean and seed-variance multiple.
    fn model(&self, e: usize, m: f64, c: usize) -> (f64, f64) {
        (self.s.at(e, m, c), self.s.ratio_at(e, m, c))
    }

    /// The base model in cell `c`.
    fn base(&self, c: usize) -> (f64, f64) {
        (self.s.base[c], 1.0)
    }

    fn grid_of(&self, e: usize) -> Vec<f64> {
        let (lo, hi) = self.s.range(e);
        (0..self.grid).map(|k| lo + (hi - lo) * k as f64 / (self.grid - 1) as f64).collect()
    }

    /// Best magnitude of candidate `e` on the masked cells, and its χ² profile.
    fn fit(&self, e: usize, y: &[f64], mask: &[bool]) -> (f64, Vec<(f64, f64)>) {
        let profile: Vec<(f64, f64)> =
            self.grid_of(e).into_iter().map(|m| (m, self.chi2(y, mask, |c| self.model(e, m, c)))).collect();
        let best = profile.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map_or(0.0, |b| b.0);
        (best, profile)
    }

    fn fit_pair(&self, a: usize, b: usize, y: &[f64], mask: &[bool]) -> (f64, f64) {
        let n = 41;
        let (ga, gb) = (self.grid_of(a), self.grid_of(b));
        let pick = |g: &[f64], k: usize| g[k * (g.len() - 1) / (n - 1)];
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for i in 0..n {
            for j in 0..n {
                let (ma, mb) = (pick(&ga, i), pick(&gb, j));
                let x = self.chi2(y, mask, |c| self.pair_at(a, ma, b, mb, c));
                if x < best.0 {
                    best = (x, ma, mb);
                }
            }
        }
        (best.1, best.2)
    }

    /// Two candidates together: their changes of the mean and of the seed variance add.
    fn pair_at(&self, a: usize, ma: f64, b: usize, mb: f64, c: usize) -> (f64, f64) {
        let mean = self.s.at(a, ma, c) + self.s.at(b, mb, c) - self.s.base[c];
        let ratio = (self.s.ratio_at(a, ma, c) + self.s.ratio_at(b, mb, c) - 1.0).max(MIN_SPREAD_RATIO);
        (mean, ratio)
    }

    /// Held-out χ² of the base model and of candidate `e` over the folds, with each fold's fit.
    fn held_out(&self, e: usize, y: &[f64], folds: &[(String, Vec<bool>)]) -> (f64, f64, Vec<(String, f64)>) {
        let (mut g0, mut ge) = (0.0, 0.0);
        let mut fitted = Vec::new();
        for (name, test) in folds {
            let train: Vec<bool> = test.iter().map(|t| !t).collect();
            let (m, _) = self.fit(e, y, &train);
            g0 += self.chi2(y, test, |c| self.base(c));
            ge += self.chi2(y, test, |c| self.model(e, m, c));
            fitted.push((name.clone(), m));
        }
        (g0, ge, fitted)
    }

    fn held_out_pair(&self, a: usize, b: usize, y: &[f64], folds: &[(String, Vec<bool>)]) -> f64 {
        let mut ge = 0.0;
        for (_, test) in folds {
            let train: Vec<bool> = test.iter().map(|t| !t).collect();
            let (ma, mb) = self.fit_pair(a, b, y, &train);
            ge += self.chi2(y, test, |c| self.pair_at(a, ma, b, mb, c));
        }
        ge
    }
}

fn contributions(res: &[Residual], key: impl Fn(&Residual) -> Option<String>) -> Vec<Contribution> {
    let total: f64 = res.iter().map(|r| r.z * r.z).sum::<f64>().max(1e-300);
    let mut map: std::collections::BTreeMap<String, (f64, usize)> = Default::default();
    for r in res {
        if let Some(k) = key(r) {
            let e = map.entry(k).or_default();
            e.0 += r.z * r.z;
            e.1 += 1;
        }
    }
    let mut out: Vec<Contribution> = map
        .into_iter()
        .map(|(label, (chi2, cells))| Contribution { label, chi2, cells, share: chi2 / total })
        .collect();
    out.sort_by(|a, b| b.chi2.total_cmp(&a.chi2));
    out
}

fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    if na > 0.0 && nb > 0.0 {
        dot / (na * nb)
    } else {
        0.0
    }
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    v[k]
}

/// The 5–95 % interval of an estimate from its bootstrap values, centred on the estimate.
///
/// The bootstrap draws add measurement noise to data that already carry it, so every draw holds
/// the noise twice: both Σz² of the held-out gap grow by about the number of held-out cells, and
/// the draws' gap reduction lies below the estimate by a shift that is not sampling spread. The
/// spread of the draws around their median is kept and moved onto the estimate; a reduction is
/// at most 1, so the upper end is clamped there.
fn centred_interval(boot: &mut [f64], estimate: f64) -> (f64, f64) {
    let shift = percentile(boot, 0.5) - estimate;
    let lo = percentile(boot, 0.05) - shift;
    let hi = percentile(boot, 0.95) - shift;
    (lo.min(estimate), hi.max(estimate).min(1.0))
}

/// Held-out `(G_0, G_e)` of every candidate on `input`'s measurements.
fn held_out_all(
    input: &GapInput,
    folds: &[(String, Vec<bool>)],
    opt: &DiagnoseOptions,
) -> Result<Vec<(f64, f64)>, DiagnoseError> {
    let grid = opt.grid;
    let s = Surfaces::new(input, opt.own_seed_spread)?;
    let fitter = Fitter::new(&s, &input.cells, grid);
    let y: Vec<f64> = input.cells.iter().map(|c| c.measured).collect();
    Ok((0..input.candidates.len())
        .map(|e| {
            let (g0, ge, _) = fitter.held_out(e, &y, folds);
            (g0, ge)
        })
        .collect())
}

/// `input` drawn anew (the library as it is, with new seeds): the base replicates around the
/// base model's means, every candidate replicate around its variant's mean, and the
/// measurements around the measured values, or around the base model's means when `null` (a
/// world in which the data have no effect), each with seed noise (a whole deviation vector of
/// the library, or with the own spread independent normal draws) and the measurements with
/// their own noise too. The measured conditions of one fill ([`GapInput::fills`]) share one
/// seed deviation; in a world without an effect (`null`) under [`NullNoise::BaseModel`] it is
/// one of the base model's replicates' deviations.
fn redraw(input: &GapInput, s: &Surfaces, null: bool, noise: NullNoise, rng: &mut Noise) -> GapInput {
    let n = input.cells.len();
    let sd: Vec<f64> = s.seed_var.iter().map(|v| v.sqrt()).collect();
    let pick_among =
        |k: usize, rng: &mut Noise| -> &Vec<f64> { &s.deviations[((rng.uniform() * k as f64) as usize).min(k - 1)] };
    let pick = |rng: &mut Noise| pick_among(s.deviations.len(), rng);
    // A measurement's seed noise: the base model's replicates' alone in a world without an
    // effect under `NullNoise::BaseModel`, the whole library's otherwise.
    let pick_measured = |rng: &mut Noise| {
        if null && noise == NullNoise::BaseModel {
            pick_among(s.base_deviations, rng)
        } else {
            pick(rng)
        }
    };
    // A replicate: a whole deviation vector of the library (its cells' correlation kept, and
    // the conditions' too: a library seed fills one bed for every speed), or independent normal
    // draws with the own spread.
    let reps = |centre: &[f64], sd: &[f64], k: usize, rng: &mut Noise| -> Replicates {
        (0..k)
            .map(|_| {
                if s.deviations.is_empty() {
                    (0..n).map(|c| centre[c] + sd[c] * rng.normal()).collect()
                } else {
                    let d = pick(rng);
                    (0..n).map(|c| centre[c] + d[c]).collect()
                }
            })
            .collect()
    };
    // A measurement: the seed noise of each fill from a deviation vector of its own (by default
    // every condition is a fill of its own, a separate batch; conditions mixed from one settled
    // bed share theirs, as a library seed's do), plus the measurement noise. With the own spread
    // every cell is drawn on its own, and fills do not enter.
    let fill_of: Vec<usize> = (0..input.conditions.len())
        .map(|c| match input.fills.get(c) {
            Some(Some(f)) => input.fills.iter().position(|g| g.as_ref() == Some(f)).unwrap_or(c),
            _ => c,
        })
        .collect();
    let per_fill: Vec<Option<&Vec<f64>>> = (0..input.conditions.len())
        .map(|c| (fill_of[c] == c && !s.deviations.is_empty()).then(|| pick_measured(rng)))
        .collect();
    let per_condition: Vec<Option<&Vec<f64>>> = fill_of.iter().map(|&f| per_fill[f]).collect();
    let base = reps(&s.base, &sd, input.base.len(), rng);
    let candidates = input
        .candidates
        .iter()
        .enumerate()
        .map(|(e, cr)| CandidateRuns {
            name: cr.name.clone(),
            neutral: cr.neutral,
            levels: cr
                .levels
                .iter()
                .map(|(m, r)| {
                    let centre = s.cand[e].iter().find(|l| l.0 == *m).map_or(&s.base, |l| &l.1);
                    let sd: Vec<f64> = match s.ratio[e].iter().find(|l| l.0 == *m) {
                        Some((_, ratio)) => (0..n).map(|c| (s.seed_var[c] * ratio[c]).sqrt()).collect(),
                        None => sd.clone(),
                    };
                    (*m, reps(centre, &sd, r.len(), rng))
                })
                .collect(),
        })
        .collect();
    let cells = input
        .cells
        .iter()
        .enumerate()
        .map(|(c, cell)| {
            let centre = if null { s.base[c] } else { cell.measured };
            let measured = match per_condition[cell.condition] {
                Some(d) => centre + d[c] + cell.sigma_meas * rng.normal(),
                None => centre + (cell.sigma_meas.powi(2) + s.seed_var[c]).sqrt() * rng.normal(),
            };
            Cell { measured, ..cell.clone() }
        })
        .collect();
    GapInput {
        conditions: input.conditions.clone(),
        groups: input.groups.clone(),
        fills: input.fills.clone(),
        cells,
        base,
        candidates,
    }
}

/// Runs the diagnosis.
pub fn diagnose(input: &GapInput, opt: &DiagnoseOptions) -> Result<Diagnosis, DiagnoseError> {
    let n = input.cells.len();
    if n == 0 {
        return Err(DiagnoseError("no feature is both measured and simulated".into()));
    }
    for (k, r) in input.base.iter().enumerate() {
        if r.len() != n {
            return Err(DiagnoseError(format!("base replicate {k} has {} values for {n} cells", r.len())));
        }
    }
    let s = Surfaces::new(input, opt.own_seed_spread)?;
    let fitter = Fitter::new(&s, &input.cells, opt.grid);
    let sigma = fitter.sigma.clone();
    let dof = fitter.dof.clone();
    let y: Vec<f64> = input.cells.iter().map(|c| c.measured).collect();

    // Where.
    let mut residuals: Vec<Residual> = (0..n)
        .map(|c| {
            let dof = dof[c];
            let z = t_as_normal_deviate((y[c] - s.base[c]) / sigma[c], dof);
            Residual {
                cell: input.cells[c].clone(),
                simulated: s.base[c],
                sigma_seed: s.seed_var[c].sqrt(),
                sigma: sigma[c],
                dof: Some(dof).filter(|d| d.is_finite()),
                z,
                p: p_two_sided(z),
                significant: false,
            }
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|a, b| residuals[*a].p.total_cmp(&residuals[*b].p));
    for (rank, &c) in order.iter().enumerate() {
        if residuals[c].p * (n - rank) as f64 <= 0.05 {
            residuals[c].significant = true;
        } else {
            break;
        }
    }
    let chi2: f64 = residuals.iter().map(|r| r.z * r.z).sum();
    let p = 1.0 - gamma_p(0.5 * n as f64, 0.5 * chi2);
    let omnibus_gap = p < 0.05 || residuals.iter().any(|r| r.significant);
    let names = &input.conditions;
    let mut w = Where {
        by_condition: contributions(&residuals, |r| Some(names[r.cell.condition].clone())),
        by_observable: contributions(&residuals, |r| Some(r.cell.feature.split('.').next().unwrap_or("").to_string())),
        by_region: contributions(&residuals, |r| r.cell.region.clone()),
        by_window: contributions(&residuals, |r| r.cell.window.clone()),
        residuals: {
            let mut v = residuals.clone();
            v.sort_by(|a, b| b.z.abs().total_cmp(&a.z.abs()));
            v
        },
        chi2,
        p,
        gap: omnibus_gap,
        targeted: None,
        seed_spread: if s.own_spread {
            format!(
                "the base model's own spread over its {} seeds ({} degrees of freedom per cell)",
                input.base.len(),
                input.base.len() - 1
            )
        } else if input.candidates.is_empty() {
            format!("the spread over the base model's {} seeds", input.base.len())
        } else {
            format!(
                "pooled over the base model's {} seeds and every candidate variant's (a candidate that widens the spread widens it for all)",
                input.base.len()
            )
        },
    };

    // Folds: one per group.
    let mut groups: Vec<String> = Vec::new();
    for g in &input.groups {
        if !groups.contains(g) {
            groups.push(g.clone());
        }
    }
    if groups.len() < 2 && !input.candidates.is_empty() {
        return Err(DiagnoseError(
            "all conditions are in one group: the diagnosis needs at least two groups to score candidates on conditions withheld from their fit".into(),
        ));
    }
    let folds: Vec<(String, Vec<bool>)> = groups
        .iter()
        .map(|g| (g.clone(), input.cells.iter().map(|c| &input.groups[c.condition] == g).collect()))
        .collect();
    let all = vec![true; n];

    let mut scores = Vec::new();
    let mut rng = Noise::new(opt.seed);
    // The bootstrap of the gap reduction redraws the measurements and the whole library around
    // their means, so its interval holds the library's seed noise as well as the data's.
    let mut boot_scores: Vec<Vec<(f64, f64)>> = Vec::with_capacity(opt.bootstrap);
    if !input.candidates.is_empty() {
        for _ in 0..opt.bootstrap {
            boot_scores.push(held_out_all(&redraw(input, &s, false, opt.null_noise, &mut rng), &folds, opt)?);
        }
    }
    // The signature compares directions cell by cell, each cell weighed as its deviance weighs
    // it in the fit (1 with many degrees of freedom, less for a large t on few).
    let t_base: Vec<f64> = (0..n).map(|c| (y[c] - s.base[c]) / sigma[c]).collect();
    let weight: Vec<f64> = (0..n)
        .map(|c| if t_base[c] == 0.0 { 1.0 } else { (t_deviance(t_base[c], dof[c]) / (t_base[c] * t_base[c])).sqrt() })
        .collect();
    let r_base: Vec<f64> = (0..n).map(|c| weight[c] * t_base[c]).collect();
    for (e, cr) in input.candidates.iter().enumerate() {
        let (g0, ge, fold_fits) = fitter.held_out(e, &y, &folds);
        let (m_all, profile) = fitter.fit(e, &y, &all);
        let chi_min = profile.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let scale = (chi_min / (n as f64 - 1.0).max(1.0)).max(1.0);
        let inside: Vec<f64> = profile.iter().filter(|p| p.1 <= chi_min + scale).map(|p| p.0).collect();
        let interval = (
            inside.iter().copied().fold(f64::INFINITY, f64::min),
            inside.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        );
        let mut boot: Vec<f64> = boot_scores.iter().map(|b| 1.0 - b[e].1 / b[e].0.max(1e-300)).collect();
        let gap_reduction = 1.0 - ge / g0.max(1e-300);
        let gr_interval = centred_interval(&mut boot, gap_reduction);
        let change: Vec<f64> = (0..n).map(|c| weight[c] * (s.at(e, m_all, c) - s.base[c]) / sigma[c]).collect();
        let signature = cosine(&r_base, &change);
        let delta_g = g0 - ge;
        scores.push(CandidateScore {
            name: cr.name.clone(),
            magnitude: m_all,
            magnitude_interval: interval,
            g0,
            ge,
            delta_g,
            gap_reduction,
            gap_reduction_interval: gr_interval,
            signature,
            // Decided below, once the targeted test is known.
            explains: false,
            folds: fold_fits,
        });
    }
    // The targeted test over the library: the data's largest ΔG against the no-effect world's.
    if !scores.is_empty() && opt.null_draws > 0 {
        let max_delta_g = scores.iter().map(|c| c.delta_g).fold(f64::NEG_INFINITY, f64::max);
        let mut null_max = Vec::with_capacity(opt.null_draws);
        let noise = if opt.null_noise == NullNoise::BaseModel && s.base_deviations >= BASE_NOISE_REPLICATES {
            NullNoise::BaseModel
        } else {
            NullNoise::Library
        };
        for _ in 0..opt.null_draws {
            let h = held_out_all(&redraw(input, &s, true, noise, &mut rng), &folds, opt)?;
            null_max.push(h.iter().map(|(g0, ge)| g0 - ge).fold(f64::NEG_INFINITY, f64::max));
        }
        let reach = null_max.iter().filter(|x| **x >= max_delta_g).count();
        let threshold = percentile(&mut null_max, 0.95);
        let p = (1 + reach) as f64 / (1 + opt.null_draws) as f64;
        w.gap = w.gap || p < 0.05;
        w.targeted = Some(TargetedTest { max_delta_g, threshold, p, draws: opt.null_draws, noise });
    }
    let gap = w.gap;
    // The targeted test is the significance test of a candidate's held-out gain, calibrated for
    // the library's noise and for the choice among candidates; the bootstrap interval of GR then
    // describes the gain and is not asked to pass a second, uncalibrated test of it. Without the
    // test (`null_draws: 0`) GR's lower bound stands in for it.
    let threshold = w.targeted.as_ref().map(|t| t.threshold);
    for c in &mut scores {
        let gain = match threshold {
            Some(t) => c.delta_g > opt.min_delta_g.max(t),
            None => c.delta_g > opt.min_delta_g && c.gap_reduction_interval.0 > 0.0,
        };
        c.explains = gap && gain && c.signature > opt.min_signature;
    }
    let mut ranked: Vec<usize> = (0..scores.len()).collect();
    ranked.sort_by(|a, b| scores[*b].delta_g.total_cmp(&scores[*a].delta_g));

    // Pairs of the three leading candidates.
    let mut pairs = Vec::new();
    let lead: Vec<usize> = ranked.iter().copied().take(3).collect();
    if let Some(&best) = lead.first() {
        for i in 0..lead.len() {
            for j in i + 1..lead.len() {
                let (a, b) = (lead[i], lead[j]);
                let ge = fitter.held_out_pair(a, b, &y, &folds);
                let (ma, mb) = fitter.fit_pair(a, b, &y, &all);
                let g0 = scores[best].g0;
                let gain = scores[best].ge - ge;
                pairs.push(PairScore {
                    names: (scores[a].name.clone(), scores[b].name.clone()),
                    magnitudes: (ma, mb),
                    ge,
                    gap_reduction: 1.0 - ge / g0.max(1e-300),
                    gain_over_best: gain,
                    clearly_better: gap && gain > opt.min_delta_g,
                });
            }
        }
    }
    let candidates: Vec<CandidateScore> = ranked.iter().map(|k| scores[*k].clone()).collect();
    let top = candidates.iter().find(|c| c.explains).map(|c| c.name.clone());
    let targeted = w.targeted.as_ref().map_or(String::new(), |t| {
        format!(
            "; the best candidate's held-out ΔG is {:.1} against {:.1} that some candidate reaches in 5 % of {} worlds without an effect (targeted p = {:.3})",
            t.max_delta_g, t.threshold, t.draws, t.p
        )
    });
    // A p-value within the worlds' Monte Carlo error of the 5 % level decides nothing firmly.
    let borderline = w.targeted.as_ref().filter(|t| t.borderline()).map_or(String::new(), |t| {
        let next = if t.draws < 1000 {
            format!("rerun with more worlds (`granmix gap --worlds {}`) before taking the verdict as established", (5 * t.draws).max(1000))
        } else {
            "with this many worlds p's own error is small, so the evidence itself sits at the level and only more data or replicates can move it"
                .to_string()
        };
        format!(
            " This is borderline: targeted p = {:.3} lies within the Monte Carlo error of {} worlds (±{:.3}) of the 5 % level; {next}.",
            t.p,
            t.draws,
            t.monte_carlo_margin()
        )
    });
    let verdict = if !gap {
        format!(
            "No significant gap: Σz² = {chi2:.1} over {n} cells (p = {p:.2}), no cell beyond the Holm-corrected 5 % level{targeted}; the data are consistent with the model within its noise, so no candidate is needed."
        )
    } else if input.candidates.is_empty() {
        format!(
            "There is a gap (Σz² = {chi2:.1} over {n} cells, p = {p:.3}); no candidate effect was tried, so this diagnosis says only where it lies."
        )
    } else if let Some(t) = &top {
        let c = candidates.iter().find(|c| &c.name == t).expect("top is a candidate");
        format!(
            "The gap is best explained by {t} at magnitude {:.3} [{:.3}, {:.3}]: on withheld conditions it removes {:.0} % of the gap (5–95 %: {:.0} to {:.0} %; held-out ΔG {:.1}, targeted p = {:.3}).",
            c.magnitude,
            c.magnitude_interval.0,
            c.magnitude_interval.1,
            100.0 * c.gap_reduction,
            100.0 * c.gap_reduction_interval.0,
            100.0 * c.gap_reduction_interval.1,
            c.delta_g,
            w.targeted.as_ref().map_or(f64::NAN, |t| t.p)
        )
    } else {
        format!(
            "There is a gap (Σz² = {chi2:.1} over {n} cells, p = {p:.3}{targeted}), but no candidate explains it: none removes a significant part of it on withheld conditions."
        )
    };
    let verdict = verdict + &borderline;
    let held_out_cells = n;
    Ok(Diagnosis { r#where: w, candidates, top, verdict, pairs, held_out_cells })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three conditions in three groups, four features each (`f0.x` … `f3.x`), in condition
    /// order; the measured values are set by the caller.
    fn three_conditions(base: Replicates, candidates: Vec<CandidateRuns>, measured: &[f64]) -> GapInput {
        let cells = (0..12)
            .map(|i| Cell {
                condition: i / 4,
                feature: format!("f{}.x", i % 4),
                region: None,
                window: None,
                measured: measured.get(i).copied().unwrap_or(0.0),
                sigma_meas: 0.0,
            })
            .collect();
        GapInput {
            conditions: vec!["c0".into(), "c1".into(), "c2".into()],
            groups: vec!["c0".into(), "c1".into(), "c2".into()],
            fills: Vec::new(),
            cells,
            base,
            candidates,
        }
    }

    /// A synthetic library: 3 conditions × 4 features; candidate `a` shifts features 0 and 1
    /// linearly with its magnitude and more so in condition 2; `b` shifts feature 3.
    fn library(noise: f64, seed: u64) -> (GapInput, impl Fn(usize, usize, f64, f64) -> f64) {
        let model = |c: usize, f: usize, a: f64, b: f64| {
            let base = [1.0, 2.0, 3.0, 4.0][f] + 0.1 * c as f64;
            let sa = if f < 2 { a * (1.0 + c as f64 * 0.5) } else { 0.0 };
            let sb = if f == 3 { b } else { 0.0 };
            base + sa + sb
        };
        let mut rng = Noise::new(seed);
        let mut reps = |a: f64, b: f64| -> Replicates {
            (0..3)
                .map(|_| {
                    (0..3)
                        .flat_map(|c| (0..4).map(move |f| (c, f)))
                        .map(|(c, f)| model(c, f, a, b) + noise * rng.normal())
                        .collect()
                })
                .collect()
        };
        let base = reps(0.0, 0.0);
        let a1 = reps(1.0, 0.0);
        let a2 = reps(2.0, 0.0);
        let b1 = reps(0.0, 1.0);
        let b2 = reps(0.0, 2.0);
        let input = three_conditions(
            base,
            vec![
                CandidateRuns { name: "a".into(), neutral: 0.0, levels: vec![(1.0, a1), (2.0, a2)] },
                CandidateRuns { name: "b".into(), neutral: 0.0, levels: vec![(1.0, b1), (2.0, b2)] },
            ],
            &[],
        );
        (input, model)
    }

    fn measure(
        input: &mut GapInput,
        model: &dyn Fn(usize, usize, f64, f64) -> f64,
        a: f64,
        b: f64,
        noise: f64,
        seed: u64,
    ) {
        let mut rng = Noise::new(seed);
        for cell in &mut input.cells {
            let f: usize = cell.feature[1..2].parse().unwrap();
            cell.measured = model(cell.condition, f, a, b) + noise * rng.normal();
        }
    }

    #[test]
    fn finds_the_hidden_effect_and_its_magnitude() {
        let (mut input, model) = library(0.02, 3);
        measure(&mut input, &model, 1.3, 0.0, 0.02, 99);
        let d = diagnose(&input, &DiagnoseOptions::default()).unwrap();
        assert!(d.r#where.gap, "{}", d.verdict);
        assert_eq!(d.top.as_deref(), Some("a"), "{}", d.verdict);
        let a = &d.candidates[0];
        assert!((a.magnitude - 1.3).abs() < 0.1, "fitted {}", a.magnitude);
        assert!(a.magnitude_interval.0 <= 1.3 && 1.3 <= a.magnitude_interval.1, "{:?}", a.magnitude_interval);
        assert!(a.gap_reduction > 0.9, "GR {}", a.gap_reduction);
        assert!(a.signature > 0.9);
        let b = d.candidates.iter().find(|c| c.name == "b").unwrap();
        assert!(!b.explains);
    }

    #[test]
    fn the_gap_reduction_interval_brackets_its_estimate() {
        // Noise large enough that the twice-noisy draws fall clearly below the estimate.
        for seed in 0..4 {
            let (mut input, model) = library(0.05, 40 + seed);
            measure(&mut input, &model, 1.0, 0.0, 0.05, 60 + seed);
            let d = diagnose(&input, &DiagnoseOptions { bootstrap: 100, ..Default::default() }).unwrap();
            let a = d.candidates.iter().find(|c| c.name == "a").unwrap();
            let (lo, hi) = a.gap_reduction_interval;
            assert!(lo <= a.gap_reduction && a.gap_reduction <= hi, "GR {} outside [{lo}, {hi}]", a.gap_reduction);
            assert!(hi - lo > 0.0 && hi <= 1.0, "[{lo}, {hi}]");
        }
    }

    #[test]
    fn centred_interval_moves_the_spread_onto_the_estimate() {
        let mut boot: Vec<f64> = (0..101).map(|k| 0.4 + 0.002 * k as f64).collect();
        let (lo, hi) = centred_interval(&mut boot, 0.66);
        assert!((lo - (0.66 - 0.09)).abs() < 1e-9 && (hi - (0.66 + 0.09)).abs() < 1e-9, "[{lo}, {hi}]");
        let (_, hi) = centred_interval(&mut boot, 0.95);
        assert_eq!(hi, 1.0);
    }

    #[test]
    fn noise_alone_is_not_called_a_gap() {
        let (mut calls, mut gaps, mut targeted) = (0, 0, 0);
        for seed in 0..40 {
            let (mut input, model) = library(0.05, 100 + seed);
            measure(&mut input, &model, 0.0, 0.0, 0.05, 500 + seed);
            let d = diagnose(&input, &DiagnoseOptions { bootstrap: 20, ..Default::default() }).unwrap();
            calls += usize::from(d.top.is_some());
            gaps += usize::from(d.r#where.gap);
            targeted += usize::from(d.r#where.targeted.as_ref().unwrap().p < 0.05);
        }
        // 5 % of 40 is 2; 6 or more has a probability of 1.4 % for a test that holds its level.
        assert!(targeted <= 5, "the targeted test below 5 % on {targeted} of 40 null datasets");
        assert!(gaps <= 7, "a gap called on {gaps} of 40 null datasets");
        assert!(calls <= 3, "{calls} of 40 null datasets got a cause");
    }

    /// An effect of candidate `a` too weak for Σz² over every cell (it moves 6 of 12 cells by
    /// one to two σ) is found by the targeted test, which asks only whether some candidate's
    /// direction removes more of the held-out gap than it would by chance; on the same data the
    /// omnibus rule alone (`null_draws: 0`) names it far less often.
    #[test]
    fn the_targeted_test_finds_a_weak_effect_that_sum_of_squares_misses() {
        let (mut targeted, mut omnibus, mut wrong) = (0, 0, 0);
        for seed in 0..12 {
            let (mut input, model) = library(0.05, 300 + seed);
            measure(&mut input, &model, 0.07, 0.0, 0.05, 700 + seed);
            let d = diagnose(&input, &DiagnoseOptions { bootstrap: 50, ..Default::default() }).unwrap();
            let t = d.r#where.targeted.as_ref().unwrap();
            assert!(t.threshold > 0.0 && t.p > 0.0 && t.p <= 1.0, "{t:?}");
            match d.top.as_deref() {
                Some("a") => targeted += 1,
                Some(_) => wrong += 1,
                None => {}
            }
            let old =
                diagnose(&input, &DiagnoseOptions { bootstrap: 50, null_draws: 0, ..Default::default() }).unwrap();
            assert!(old.r#where.targeted.is_none());
            if old.top.as_deref() == Some("a") {
                omnibus += 1;
            }
        }
        assert_eq!(wrong, 0);
        assert!(targeted >= omnibus + 3 && targeted >= 6, "targeted {targeted}, omnibus {omnibus} of 12");
    }

    #[test]
    fn a_pair_beats_either_single_when_both_act() {
        let (mut input, model) = library(0.02, 5);
        measure(&mut input, &model, 1.0, 1.5, 0.02, 7);
        let d = diagnose(&input, &DiagnoseOptions { bootstrap: 20, ..Default::default() }).unwrap();
        assert!(d.pairs.iter().any(|p| p.clearly_better), "{:?}", d.pairs);
    }

    #[test]
    fn one_group_is_refused() {
        let (mut input, _) = library(0.02, 5);
        input.groups = vec!["g".into(); 3];
        let e = diagnose(&input, &DiagnoseOptions::default()).unwrap_err();
        assert!(e.0.contains("two groups"), "{e}");
    }

    #[test]
    fn holm_and_p_values() {
        assert!((p_two_sided(1.959964) - 0.05).abs() < 1e-4);
        assert!((p_two_sided(0.0) - 1.0).abs() < 1e-9);
    }

    /// Two base replicates that happen to agree give a tiny seed σ on one degree of freedom:
    /// the residual is weighed by Student's t with that one degree of freedom, not by the normal
    /// (t = −103 is a 0.6 % tail there, z = −2.7), while a seed variance pooled over a large
    /// library keeps a residual far beyond every threshold.
    #[test]
    fn a_seed_spread_from_two_replicates_is_not_taken_at_its_word() {
        let cell = |c: usize, measured: f64| Cell {
            condition: c,
            feature: "rsd.excess_var".into(),
            region: None,
            window: None,
            measured,
            sigma_meas: 0.0,
        };
        let input = GapInput {
            conditions: vec!["MPA".into(), "PA".into()],
            groups: vec!["MPA".into(), "PA".into()],
            fills: Vec::new(),
            cells: vec![cell(0, 0.0009), cell(1, 0.0003)],
            // MPA's replicates agree to 0.0016, PA's spread 0.026.
            base: vec![vec![0.2008 - 0.0011, 0.2532 - 0.0186], vec![0.2008 + 0.0011, 0.2532 + 0.0186]],
            candidates: vec![],
        };
        let d = diagnose(&input, &DiagnoseOptions::default()).unwrap();
        let mpa = d.r#where.residuals.iter().find(|r| r.cell.condition == 0).unwrap();
        let t = (0.0009 - 0.2008) / mpa.sigma;
        assert!(t < -90.0, "{t}");
        assert_eq!(mpa.dof, Some(1.0));
        assert!((mpa.z - t_as_normal_deviate(t, 1.0)).abs() < 1e-12 && mpa.z > -3.0 && mpa.z < -2.5, "{}", mpa.z);
        // Still a 0.6 % tail: significant after Holm over two cells, but not 99 % of the gap.
        assert!(mpa.significant);
        assert!(d.r#where.chi2 < 20.0, "{}", d.r#where.chi2);
        // The same residual with a seed spread pooled over many replicates stays a t of −103.
        let mut many = input.clone();
        many.base = (0..2000)
            .map(|k| {
                let s = if k % 2 == 0 { -1.0 } else { 1.0 };
                vec![0.2008 + s * 0.0011 * (2000.0f64 / 1999.0).sqrt().recip(), 0.2532 + s * 0.0186]
            })
            .collect();
        let d = diagnose(&many, &DiagnoseOptions::default()).unwrap();
        let mpa = d.r#where.residuals.iter().find(|r| r.cell.condition == 0).unwrap();
        // (A tail beyond 10⁻³⁰⁰: held at the deviate of that tail.)
        assert!(mpa.dof.unwrap() >= 1000.0 && mpa.z <= -37.0, "{:?} {}", mpa.dof, mpa.z);
    }

    /// A library whose candidate widens the seed spread tenfold: `base` seeds of the base model
    /// (σ 0.02), two of the candidate at each magnitude (σ 0.2); 3 conditions × 4 features.
    fn widening_library(base: usize, seed: u64) -> (GapInput, impl Fn(usize, usize, f64) -> f64) {
        let model = |c: usize, f: usize, a: f64| [1.0, 2.0, 3.0, 4.0][f] + 0.1 * c as f64 + a * (1.0 + f as f64);
        let mut rng = Noise::new(seed);
        let mut reps = |k: usize, a: f64, sd: f64| -> Replicates {
            (0..k).map(|_| (0..12).map(|i| model(i / 4, i % 4, a) + sd * rng.normal()).collect()).collect()
        };
        let base_reps = reps(base, 0.0, 0.02);
        let a1 = reps(2, 0.5, 0.2);
        let a2 = reps(2, 1.0, 0.2);
        let input = three_conditions(
            base_reps,
            vec![CandidateRuns { name: "a".into(), neutral: 0.0, levels: vec![(0.5, a1), (1.0, a2)] }],
            &[],
        );
        (input, model)
    }

    /// With the base model's own spread a candidate that widens the spread no longer widens it
    /// for the base model: noise is still not called a gap, and an effect of a few base σ is
    /// found (six base seeds), which the spread pooled over the library of a two-seed base
    /// hides (here, where the candidate's surface is exactly linear in its magnitude). Too few
    /// base seeds for it are refused.
    #[test]
    fn a_candidate_that_widens_the_spread_does_not_widen_the_base_models() {
        let opt = DiagnoseOptions { bootstrap: 20, null_draws: 100, ..Default::default() };
        // The diagnosis of data with effect `a` (σ 0.02), own spread with six base seeds.
        let diagnosis = |base: usize, library_seed: u64, data_seed: u64, a: f64| {
            let (mut input, model) = widening_library(base, library_seed);
            let mut rng = Noise::new(data_seed);
            for (i, cell) in input.cells.iter_mut().enumerate() {
                cell.measured = model(i / 4, i % 4, a) + 0.02 * rng.normal();
            }
            diagnose(&input, &DiagnoseOptions { own_seed_spread: base == 6, ..opt }).unwrap()
        };
        let (mut z2_own, mut z2_pooled, mut false_gaps) = (0.0, 0.0, 0);
        for k in 0..10 {
            for (base, z2) in [(6, &mut z2_own), (2, &mut z2_pooled)] {
                let d = diagnosis(base, 100 + k, 200 + k, 0.0);
                *z2 += d.r#where.chi2 / 12.0 / 10.0;
                if base == 6 {
                    assert!(d.r#where.seed_spread.contains("own spread over its 6 seeds"), "{}", d.r#where.seed_spread);
                    false_gaps += usize::from(d.top.is_some());
                } else {
                    assert!(d.r#where.seed_spread.contains("pooled"), "{}", d.r#where.seed_spread);
                }
            }
        }
        // Σz² per cell: near 1 with the base's own spread (its mean's error is counted with the
        // fewest seeds of any variant, 2, so a little below), far below with the pooled one.
        assert!((0.5..1.3).contains(&z2_own), "own spread: Σz²/cell {z2_own}");
        assert!(z2_pooled < 0.2, "pooled spread: Σz²/cell {z2_pooled}");
        assert!(false_gaps <= 1, "{false_gaps} of 10 noise-only datasets got a cause");
        // An effect of 0.03 (1.5 to 6 base σ across the features) is found with the own spread,
        // not with the pooled one.
        let (mut found_own, mut found_pooled) = (0, 0);
        for k in 0..5 {
            for (base, found) in [(6, &mut found_own), (2, &mut found_pooled)] {
                let d = diagnosis(base, 300 + k, 400 + k, 0.03);
                *found += usize::from(d.top.as_deref() == Some("a"));
            }
        }
        assert!(found_own >= 4, "own spread found the effect {found_own} times of 5");
        let (input, _) = widening_library(3, 1);
        let e = diagnose(&input, &DiagnoseOptions { own_seed_spread: true, ..opt }).unwrap_err();
        assert!(e.0.contains("at least 4 base seeds") && e.0.contains("--base-replicates"), "{e}");
        assert!(
            found_pooled + 2 <= found_own,
            "pooled spread found the effect {found_pooled} times of 5, own {found_own}"
        );
    }

    /// Seed noise that moves all of a condition's cells together, along the direction a
    /// candidate moves them, is what an effect looks like; the library's seeds share it across
    /// conditions (one fill for every speed), the data's do not. Noise alone still rarely gets
    /// a cause (one of 20 expected at 5 %), and a real effect twice the noise's σ along the same
    /// direction is found. (Here the grouped folds alone already hold the level: the worlds
    /// that draw each cell independently name `a` as rarely. The twin validation is where
    /// whole deviations made the difference, `docs/gap.md`.)
    #[test]
    fn seed_noise_along_a_candidates_direction_is_not_called_a_cause() {
        let direction = |c: usize, f: usize| if f < 2 { 1.0 + 0.5 * c as f64 } else { 0.2 };
        let model = |c: usize, f: usize, a: f64| [1.0, 2.0, 3.0, 4.0][f] + 0.1 * c as f64 + a * direction(c, f);
        // One seed: a shift of σ 0.05 along the direction, and 0.005 per cell. A library seed
        // fills one bed for all conditions, so its shift is one for all of them; the data's
        // conditions are separate fills, each with a shift of its own.
        let run = |a: f64, shared: bool, rng: &mut Noise| -> Vec<f64> {
            let first = 0.05 * rng.normal();
            let shift: Vec<f64> = (0..3).map(|c| if shared || c == 0 { first } else { 0.05 * rng.normal() }).collect();
            (0..12)
                .map(|i| model(i / 4, i % 4, a) + shift[i / 4] * direction(i / 4, i % 4) + 0.005 * rng.normal())
                .collect()
        };
        let opt = DiagnoseOptions { bootstrap: 10, null_draws: 100, ..Default::default() };
        let mut named = [0usize; 2];
        for (k, truth) in [0.0, 0.1].into_iter().enumerate() {
            for trial in 0..20u64 {
                let mut rng = Noise::new(1000 * k as u64 + trial);
                let seed_run = |a: f64, rng: &mut Noise| run(a, true, rng);
                let reps =
                    |a: f64, r: usize, rng: &mut Noise| -> Replicates { (0..r).map(|_| seed_run(a, rng)).collect() };
                let base = reps(0.0, 3, &mut rng);
                let levels_a = vec![(0.5, reps(0.5, 3, &mut rng)), (1.0, reps(1.0, 3, &mut rng))];
                let b_model = |a: f64, rng: &mut Noise| -> Vec<f64> {
                    let mut v = seed_run(0.0, rng);
                    for c in 0..3 {
                        v[4 * c + 3] += a;
                    }
                    v
                };
                let levels_b = vec![
                    (0.5, (0..3).map(|_| b_model(0.5, &mut rng)).collect()),
                    (1.0, (0..3).map(|_| b_model(1.0, &mut rng)).collect()),
                ];
                let y = run(truth, false, &mut rng);
                let input = three_conditions(
                    base,
                    vec![
                        CandidateRuns { name: "a".into(), neutral: 0.0, levels: levels_a },
                        CandidateRuns { name: "b".into(), neutral: 0.0, levels: levels_b },
                    ],
                    &y,
                );
                let d = diagnose(&input, &opt).unwrap();
                named[k] += usize::from(d.top.as_deref() == Some("a"));
            }
        }
        assert!(named[0] <= 3, "noise alone got candidate a in {} of 20 worlds", named[0]);
        assert!(named[1] >= 14, "an effect of twice the noise's σ was found in {} of 20", named[1]);
    }

    /// The no-effect worlds' seed noise: one deviation vector per library replicate, summing to
    /// zero within its variant, scaled to one seed's variance; none with the own spread.
    #[test]
    fn the_worlds_seed_noise_is_the_librarys_replicates_whole() {
        let (input, _) = widening_library(6, 5);
        let s = Surfaces::new(&input, false).unwrap();
        assert_eq!(s.deviations.len(), 6 + 2 + 2);
        for c in 0..12 {
            let base_sum: f64 = s.deviations[..6].iter().map(|d| d[c]).sum();
            assert!(base_sum.abs() < 1e-12, "{base_sum}");
            // Two seeds: the two deviations are opposite, each (r1 − r2)/√2.
            let reps = &input.candidates[0].levels[0].1;
            assert!((s.deviations[6][c] + s.deviations[7][c]).abs() < 1e-12);
            assert!((s.deviations[6][c].abs() - (reps[0][c] - reps[1][c]).abs() / 2f64.sqrt()).abs() < 1e-12);
            // Six seeds: Σd² / 6 is the base model's sample variance.
            let (_, ss, _) = mean_var(&input.base, c);
            let var: f64 = s.deviations[..6].iter().map(|d| d[c] * d[c]).sum::<f64>() / 6.0;
            assert!((var - ss / 5.0).abs() < 1e-12 * (1.0 + var));
        }
        assert!(Surfaces::new(&input, true).unwrap().deviations.is_empty());
    }

    /// Conditions mixed from one fill draw one seed deviation, in a world without an effect and
    /// in the bootstrap, as a library seed's conditions do; conditions of fills of their own
    /// draw one each.
    #[test]
    fn conditions_of_one_fill_share_their_seed_noise_in_the_worlds() {
        let (mut input, _) = widening_library(6, 11);
        let s = Surfaces::new(&input, false).unwrap();
        // With no measurement noise (σ_meas 0), a drawn measurement less its centre (the base
        // model's means without an effect, the measured values, here 0, in the bootstrap) is a
        // seed deviation: one per condition, or one per fill.
        let which = |w: &GapInput, null: bool, cond: usize| -> Option<usize> {
            (0..s.deviations.len()).find(|&k| {
                (4 * cond..4 * cond + 4).all(|c| {
                    let centre = if null { s.base[c] } else { input.cells[c].measured };
                    (w.cells[c].measured - centre - s.deviations[k][c]).abs() < 1e-12
                })
            })
        };
        let mut rng = Noise::new(5);
        for null in [true, false] {
            let mut mixed = 0;
            for _ in 0..50 {
                let w = redraw(&input, &s, null, NullNoise::Library, &mut rng);
                let k: Vec<Option<usize>> = (0..3).map(|c| which(&w, null, c)).collect();
                assert!(k.iter().all(Option::is_some), "{k:?}");
                mixed += usize::from(k[0] != k[1] || k[1] != k[2]);
            }
            assert!(mixed > 30, "separate fills drew one deviation for all conditions in {} of 50", 50 - mixed);
        }
        // The first and the last condition from one bed, the middle one a batch of its own.
        input.fills = vec![Some("bed".into()), None, Some("bed".into())];
        for null in [true, false] {
            let mut own = 0;
            for _ in 0..50 {
                let w = redraw(&input, &s, null, NullNoise::Library, &mut rng);
                let k: Vec<Option<usize>> = (0..3).map(|c| which(&w, null, c)).collect();
                assert_eq!(k[0], k[2], "conditions of one fill drew different deviations");
                own += usize::from(k[0] != k[1]);
            }
            assert!(own > 30, "the middle condition's own fill matched the shared one in {} of 50", 50 - own);
        }
    }

    /// With `NullNoise::BaseModel` a world without an effect measures with one of the base
    /// model's replicates' deviations only, while the bootstrap and the library's replicates
    /// still draw from all of them; with `NullNoise::Library` the worlds draw from all.
    #[test]
    fn base_model_noise_measures_the_worlds_with_the_base_seeds_only() {
        let (input, _) = widening_library(6, 13);
        let s = Surfaces::new(&input, false).unwrap();
        assert_eq!(s.base_deviations, 6);
        let which = |w: &GapInput, null: bool, cond: usize| -> usize {
            (0..s.deviations.len())
                .find(|&k| {
                    (4 * cond..4 * cond + 4).all(|c| {
                        let centre = if null { s.base[c] } else { input.cells[c].measured };
                        (w.cells[c].measured - centre - s.deviations[k][c]).abs() < 1e-12
                    })
                })
                .expect("a measurement's seed noise is one of the library's deviations")
        };
        let mut rng = Noise::new(17);
        let mut beyond = [0usize; 3];
        for _ in 0..40 {
            for (slot, (null, noise)) in
                [(true, NullNoise::BaseModel), (false, NullNoise::BaseModel), (true, NullNoise::Library)]
                    .into_iter()
                    .enumerate()
            {
                let w = redraw(&input, &s, null, noise, &mut rng);
                beyond[slot] += (0..3).filter(|&c| which(&w, null, c) >= s.base_deviations).count();
            }
        }
        assert_eq!(beyond[0], 0, "a world without an effect measured with a candidate variant's noise");
        // 4 of the 10 deviations are the variants': about 48 of 120 draws.
        assert!(beyond[1] > 20 && beyond[2] > 20, "{beyond:?}");
    }

    /// A targeted p within two Monte Carlo errors of the 5 % level is borderline: 0.050 of
    /// 200 worlds is, 0.005 is not, and 1,000 worlds narrow the margin from 0.031 to 0.014.
    #[test]
    fn a_p_value_at_the_level_within_the_worlds_error_is_borderline() {
        let t = |p: f64, draws: usize| TargetedTest {
            max_delta_g: 1.0,
            threshold: 1.0,
            p,
            draws,
            noise: NullNoise::Library,
        };
        assert!((t(0.05, 200).monte_carlo_margin() - 0.0308).abs() < 1e-3);
        assert!(t(0.050, 200).borderline());
        assert!(t(0.070, 200).borderline());
        assert!(!t(0.005, 200).borderline());
        assert!(!t(0.55, 200).borderline());
        assert!(t(0.030, 200).borderline());
        assert!(!t(0.030, 1000).borderline());
    }

    /// The base model's noise needs [`BASE_NOISE_REPLICATES`] base seeds: with two, the worlds
    /// measure with the library's noise, and the test says so.
    #[test]
    fn two_base_seeds_measure_the_worlds_with_the_librarys_noise() {
        let opt = DiagnoseOptions { bootstrap: 5, null_draws: 20, ..Default::default() };
        for (base, noise) in [(2, NullNoise::Library), (6, NullNoise::BaseModel)] {
            let (input, _) = widening_library(base, 3);
            let d = diagnose(&input, &opt).unwrap();
            assert_eq!(d.r#where.targeted.as_ref().map(|t| t.noise), Some(noise), "{base} base seeds");
        }
    }
}
