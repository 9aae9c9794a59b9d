//! The paper's twelve conclusions tested on a study's results by a stated statistical rule.
//!
//! How it works: every finished point is reduced to its [`Factors`] (stirrer, deflector, mass,
//! API fraction, density ratio, speed, cohesion level and the other fields it sets), with the
//! study's geometric similarity undone so that a point labelled 2 kg counts as 2 kg. Points with
//! equal factors form a setting (replicates pooled), summarised per metric by a [`Stat`]. Each
//! conclusion becomes [`Check`]s that compare two settings differing only in the factor under
//! test, judged by [`RULE`]; the verdicts come from the data alone. A conclusion the study holds
//! no pair of settings for is [`Verdict::NotCovered`], and its detail names the points it needs.
//!
//! ```
//! use granmix::findings::{evaluate, Verdict};
//! let findings = evaluate(&[]);
//! assert_eq!(findings.len(), 12);
//! assert!(findings.iter().all(|f| f.verdict == Verdict::NotCovered));
//! ```

use crate::powders::Powder;
use crate::run::RunSummary;
use crate::scenario::{GeneratedPart, PartSpec, ScheduleSpec};
use crate::study::{PointResult, StudyPoint};
use serde::{Deserialize, Serialize};

/// Equivalence margin δ of the "no difference" claims, in mixing degree [-].
pub const EQUIVALENCE_MARGIN: f64 = 0.02;

/// The statistical rule every verdict follows, for the report.
pub const RULE: &str = "Points are grouped into settings by stirrer, deflector, mass, API fraction, density ratio, \
speed, cohesion level and every other field the points set except the seed (replicates pooled, a run shared by \
several points counted once; geometric similarity undone). For a metric, a setting gives n (replicates with a value), the mean, the sample standard deviation sd and \
the standard error se = sd/√n (undefined for n < 2). A check compares two settings A and B that differ only in the \
factor(s) under test: d = mean_A − mean_B, se_d = √(se_A² + se_B²). A claimed direction is reproduced when d points \
the paper's way and |d| > 2 se_d, not reproduced when d points the other way and |d| > 2 se_d, and inconclusive \
otherwise, and always when either side has fewer than 2 replicates or se_d is 0 (replicates that agree exactly say \
nothing about the noise). A claim of no difference is reproduced when \
|d| + 2 se_d < δ, not reproduced when |d| − 2 se_d > δ, and inconclusive otherwise (δ = 0.02 in mixing degree). A \
finding is not reproduced if any of its checks is, reproduced if all are, inconclusive otherwise, and not covered \
when the study holds no pair of settings for it.";

/// The verdict on a check or a finding.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The data show the paper's claim beyond two standard errors.
    Reproduced,
    /// The data show the opposite of the paper's claim beyond two standard errors.
    NotReproduced,
    /// The data cannot decide (too small a difference, or fewer than 2 replicates).
    Inconclusive,
    /// The study holds no pair of settings that could test the claim.
    NotCovered,
}

impl Verdict {
    /// The verdict in words: "reproduced", "not reproduced", "inconclusive" or "not covered".
    pub fn text(&self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::NotReproduced => "not reproduced",
            Verdict::Inconclusive => "inconclusive",
            Verdict::NotCovered => "not covered",
        }
    }
}

/// What a check expects of its difference d = mean_A − mean_B.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expect {
    /// d > 0.
    Positive,
    /// |d| below [`EQUIVALENCE_MARGIN`].
    Equivalent,
}

/// A metric over the replicates of one setting, in the metric's unit.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Stat {
    /// Replicates with a value [-] (0 for a reference constant).
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator); none for n < 2.
    pub sd: Option<f64>,
    /// Standard error sd/√n; none for n < 2. For a difference of settings, √(se_A² + se_B²).
    pub se: Option<f64>,
}

impl Stat {
    /// The statistic of `values`; none when there are none.
    pub fn of(values: &[f64]) -> Option<Stat> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n >= 2).then(|| (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        Some(Stat { n, mean, sd, se: sd.map(|s| s / (n as f64).sqrt()) })
    }

    /// A known constant (n = 0, se = 0), the reference of a one-sample check.
    fn reference(value: f64) -> Stat {
        Stat { n: 0, mean: value, sd: Some(0.0), se: Some(0.0) }
    }

    /// `self − other` as a derived statistic: n the smaller n, no sd, se = √(se² + se²).
    fn minus(&self, other: &Stat) -> Stat {
        Stat {
            n: self.n.min(other.n),
            mean: self.mean - other.mean,
            sd: None,
            se: match (self.se, other.se) {
                (Some(a), Some(b)) => Some(a.hypot(b)),
                _ => None,
            },
        }
    }
}

/// One comparison of two settings.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Check {
    /// What is compared, e.g. "2 kg: PA − SP".
    pub what: String,
    /// The metric, as a summary field path (e.g. `mixing_degree`).
    pub metric: String,
    /// d = mean_A − mean_B, in the metric's unit.
    pub difference: f64,
    /// se_d = √(se_A² + se_B²); none when either side has fewer than 2 replicates.
    pub se: Option<f64>,
    /// Side A.
    pub a: Stat,
    /// Side B.
    pub b: Stat,
    /// What the paper's claim expects of d.
    pub expect: Expect,
    /// The verdict by [`RULE`].
    pub verdict: Verdict,
}

/// One of the paper's conclusions and what the study says about it.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Finding {
    /// Number, 1 to 12.
    pub id: u32,
    /// The paper's claim.
    pub claim: String,
    /// Where the paper shows it, e.g. "Table 4".
    pub source: String,
    /// The verdict over all checks.
    pub verdict: Verdict,
    /// The comparisons.
    pub checks: Vec<Check>,
    /// Extra numbers that are reported but not judged, or the points needed when not covered.
    pub detail: String,
}

/// The factors of a point that the findings compare, at the paper's scale.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Factors {
    /// "PA", "MPA", "RS", "SP" (paddle, modified paddle, rotor, spiral) or "other".
    pub stirrer: String,
    /// "none", "U", "curved", "fork" ("+"-joined when several; "other" for STL parts); the
    /// stator does not count.
    pub deflector: String,
    /// Fill mass at the paper's scale, fill.total_mass / λ³, rounded to 1e-6 kg [kg].
    pub mass: f64,
    /// API mass fraction [-].
    pub api_fraction: f64,
    /// API true density over the excipient's [-] (the powders' own ≈ 1.10 when not set).
    pub density_ratio: f64,
    /// Speed at the paper's scale: "400 rpm", "400/100/400" or "other schedule".
    pub speed: String,
    /// The constant speed at the paper's scale, rounded to 1 rpm [rpm]; none for other schedules.
    pub rpm: Option<f64>,
    /// Cohesion level: cohesion_factor × API k_c / 200 000 J/m³ [-] (1 = the paper's powders).
    pub cohesion: f64,
    /// The point's other coordinates (`field=label; …`, seed left out), e.g. coarse graining or
    /// mixing time: points that differ in them are never compared.
    pub rest: String,
}

/// The coordinate fields that define the factors (or are ignored, like the seed).
const FACTOR_FIELDS: &[&str] = &[
    "mixer.stirrer",
    "mixer.fixed",
    "fill.total_mass",
    "fill.api_fraction",
    "fill.density_ratio",
    "schedule",
    "materials.cohesion_factor",
    "materials.api.cohesion_energy_density",
    "seed",
];

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// A number for labels: at most 6 decimals, trailing zeros dropped.
fn num(x: f64) -> String {
    format!("{}", round6(x))
}

/// The factors of `point`, from its resolved scenario with the similarity λ = mixer.scale undone.
pub fn factors(point: &StudyPoint) -> Factors {
    let s = &point.scenario;
    let lambda = s.mixer.scale;
    let stirrer = match &s.mixer.stirrer {
        PartSpec::Generated(GeneratedPart::Paddle) => "PA",
        PartSpec::Generated(GeneratedPart::ModifiedPaddle) => "MPA",
        PartSpec::Generated(GeneratedPart::Rotor)
            if s.mixer.fixed.contains(&PartSpec::Generated(GeneratedPart::Stator)) =>
        {
            "RS"
        }
        PartSpec::Generated(GeneratedPart::Rotor) => "rotor without stator",
        PartSpec::Generated(GeneratedPart::Spiral) => "SP",
        _ => "other",
    };
    let deflectors: Vec<&str> = s
        .mixer
        .fixed
        .iter()
        .filter_map(|p| match p {
            PartSpec::Generated(GeneratedPart::DeflectorU) => Some("U"),
            PartSpec::Generated(GeneratedPart::DeflectorCurved) => Some("curved"),
            PartSpec::Generated(GeneratedPart::DeflectorFork) => Some("fork"),
            PartSpec::Generated(_) => None,
            PartSpec::Stl { .. } => Some("other"),
        })
        .collect();
    let deflector = if deflectors.is_empty() { "none".to_string() } else { deflectors.join("+") };
    // Similarity scales every speed by λ^(-1/2); √λ brings it back to the paper's.
    let k = lambda.sqrt();
    let (speed, rpm) = match &s.schedule {
        ScheduleSpec::Constant(r) => {
            let r = (r * k).round();
            (format!("{r:.0} rpm"), Some(r))
        }
        ScheduleSpec::ThreePhase { .. } => ("400/100/400".to_string(), None),
        ScheduleSpec::Phases { phases, .. }
            if phases.len() == 3
                && phases.iter().zip([400.0, 100.0, 400.0]).all(|(&(r, _), want)| (r * k).round() == want) =>
        {
            ("400/100/400".to_string(), None)
        }
        ScheduleSpec::Phases { .. } => ("other schedule".to_string(), None),
    };
    let excipient = Powder::spherolac_100();
    let api = Powder::ascorbic_acid();
    let density_ratio = s.fill.density_ratio.unwrap_or_else(|| {
        s.materials.api.true_density.unwrap_or(api.true_density)
            / s.materials.excipient.true_density.unwrap_or(excipient.true_density)
    });
    let reference_kc = api.self_interaction.cohesion_energy_density;
    let kc = s
        .materials
        .api
        .cohesion_energy_density
        .or(s.materials.api.self_interaction.map(|i| i.cohesion_energy_density))
        .unwrap_or(reference_kc);
    let mut rest: Vec<String> = point
        .coords
        .iter()
        .filter(|(field, _)| !FACTOR_FIELDS.contains(&field.as_str()))
        .map(|(field, v)| format!("{field}={}", v.label))
        .collect();
    // An STL stirrer or deflector is "other": its parts keep it apart from other STL parts.
    if stirrer == "other" || deflector.contains("other") {
        rest.push(format!("parts={}", ron::to_string(&(&s.mixer.stirrer, &s.mixer.fixed)).unwrap_or_default()));
    }
    let rest = rest.join("; ");
    Factors {
        stirrer: stirrer.to_string(),
        deflector,
        mass: round6(s.fill.total_mass / lambda.powi(3)),
        api_fraction: round6(s.fill.api_fraction),
        density_ratio: round6(density_ratio),
        speed,
        rpm,
        cohesion: round6(s.materials.cohesion_factor * kc / reference_kc),
        rest,
    }
}

impl Factors {
    /// All factors in words, for tables: "PA, no deflector, 2 kg, 1 % API, DR 1.10, 400 rpm, …".
    pub fn label(&self) -> String {
        let mut s: Vec<String> = DIMS.iter().map(|&d| describe(self, d)).collect();
        if !self.rest.is_empty() {
            s.push(self.rest.clone());
        }
        s.join(", ")
    }
}

/// A factor a check can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dim {
    Stirrer,
    Deflector,
    Mass,
    Api,
    Density,
    Speed,
    Cohesion,
}

const DIMS: [Dim; 7] = [Dim::Stirrer, Dim::Deflector, Dim::Mass, Dim::Api, Dim::Density, Dim::Speed, Dim::Cohesion];

/// `f` with the factors `dims` blanked: the key of the group whose members differ only in them.
fn blank(f: &Factors, dims: &[Dim]) -> Factors {
    let mut g = f.clone();
    for d in dims {
        match d {
            Dim::Stirrer => g.stirrer.clear(),
            Dim::Deflector => g.deflector.clear(),
            Dim::Mass => g.mass = 0.0,
            Dim::Api => g.api_fraction = 0.0,
            Dim::Density => g.density_ratio = 0.0,
            Dim::Speed => {
                g.speed.clear();
                g.rpm = None;
            }
            Dim::Cohesion => g.cohesion = 0.0,
        }
    }
    g
}

fn describe(f: &Factors, d: Dim) -> String {
    match d {
        Dim::Stirrer => f.stirrer.clone(),
        Dim::Deflector if f.deflector == "none" => "no deflector".into(),
        Dim::Deflector => format!("{} deflector", f.deflector),
        Dim::Mass => format!("{} kg", num(f.mass)),
        Dim::Api => format!("{} % API", num(100.0 * f.api_fraction)),
        Dim::Density => format!("DR {:.2}", f.density_ratio),
        Dim::Speed => f.speed.clone(),
        Dim::Cohesion => format!("cohesion ×{}", num(f.cohesion)),
    }
}

/// Per setting statistics of `metric` over the finished points of `results`: settings in order of
/// first appearance, replicates pooled, only settings with at least one finite value.
pub fn setting_stats(results: &[PointResult], metric: fn(&RunSummary) -> Option<f64>) -> Vec<(Factors, Stat)> {
    // Points of different blocks can share one run (one cache key): a run counts once.
    let mut settings: Vec<(Factors, Vec<f64>, Vec<&str>)> = Vec::new();
    for r in results {
        let Some(v) = r.summary().and_then(metric).filter(|v| v.is_finite()) else { continue };
        let f = factors(&r.point);
        let key = r.point.key.as_str();
        match settings.iter_mut().find(|s| s.0 == f) {
            Some(s) if s.2.contains(&key) => {}
            Some(s) => {
                s.1.push(v);
                s.2.push(key);
            }
            None => settings.push((f, vec![v], vec![key])),
        }
    }
    settings.into_iter().filter_map(|(f, v, _)| Stat::of(&v).map(|s| (f, s))).collect()
}

/// A metric of a run the findings use.
#[derive(Debug, Clone, Copy)]
pub struct Metric {
    /// Field path in [`RunSummary`], e.g. `mixing_degree`.
    pub name: &'static str,
    /// Unit, e.g. "s" or "-".
    pub unit: &'static str,
    /// The value of a run, when it has one.
    pub value: fn(&RunSummary) -> Option<f64>,
}

/// The paper's mixing degree (eq. 3) as mixing ended [-].
pub const MIXING_DEGREE: Metric = Metric { name: "mixing_degree", unit: "-", value: |s| s.mixing_degree };
/// RSD of the virtual UV/Vis samples above the coarse parcels' random floor [-].
pub const EXCESS_RSD: Metric =
    Metric { name: "sampling.excess_rsd", unit: "-", value: |s| s.sampling.as_ref().map(|x| x.excess_rsd) };
/// Time to 90 % of the final mixing degree [s].
pub const T90: Metric = Metric { name: "t90", unit: "s", value: |s| s.t90 };
/// Bed porosity [-].
pub const POROSITY: Metric = Metric { name: "porosity", unit: "-", value: |s| s.porosity };
/// Powder near the axis over a uniform section's share [-].
pub const AXIS_FILL_RATIO: Metric =
    Metric { name: "bed.axis_fill_ratio", unit: "-", value: |s| s.bed.map(|b| b.axis_fill_ratio) };
/// Share of the vessel's cells that hold powder [-].
pub const OCCUPIED_FRACTION: Metric =
    Metric { name: "bed.occupied_fraction", unit: "-", value: |s| s.bed.map(|b| b.occupied_fraction) };
/// Every metric the findings use.
pub const METRICS: [Metric; 6] = [MIXING_DEGREE, EXCESS_RSD, T90, POROSITY, AXIS_FILL_RATIO, OCCUPIED_FRACTION];

/// Judges d = a − b by [`RULE`].
fn judge(what: String, metric: &Metric, a: &Stat, b: &Stat, expect: Expect) -> Check {
    let d = a.mean - b.mean;
    let se = match (a.se, b.se) {
        (Some(x), Some(y)) => Some(x.hypot(y)),
        _ => None,
    };
    let verdict = match (se, expect) {
        (None, _) => Verdict::Inconclusive,
        // Replicates that agree to the last digit (a quantised figure such as t90, or runs that
        // did not differ) say nothing about the noise.
        (Some(0.0), _) => Verdict::Inconclusive,
        (Some(se), Expect::Positive) if d > 2.0 * se => Verdict::Reproduced,
        (Some(se), Expect::Positive) if -d > 2.0 * se => Verdict::NotReproduced,
        (Some(se), Expect::Equivalent) if d.abs() + 2.0 * se < EQUIVALENCE_MARGIN => Verdict::Reproduced,
        (Some(se), Expect::Equivalent) if d.abs() - 2.0 * se > EQUIVALENCE_MARGIN => Verdict::NotReproduced,
        _ => Verdict::Inconclusive,
    };
    Check { what, metric: metric.name.into(), difference: d, se, a: a.clone(), b: b.clone(), expect, verdict }
}

type Setting = (Factors, Stat);

/// The settings of one metric and which factors vary across them (for labels).
struct Table {
    metric: Metric,
    settings: Vec<Setting>,
    varying: Vec<Dim>,
    rest_varies: bool,
}

impl Table {
    fn new(results: &[PointResult], metric: Metric) -> Table {
        let settings = setting_stats(results, metric.value);
        let differ = |d: Dim| settings.iter().any(|s| describe(&s.0, d) != describe(&settings[0].0, d));
        let varying = DIMS.iter().copied().filter(|&d| differ(d)).collect();
        let rest_varies = settings.iter().any(|s| s.0.rest != settings[0].0.rest);
        Table { metric, settings, varying, rest_varies }
    }

    /// Groups of settings that differ only in `tested`, in order of first appearance.
    fn groups(&self, tested: &[Dim]) -> Vec<Vec<&Setting>> {
        let mut out: Vec<(Factors, Vec<&Setting>)> = Vec::new();
        for s in &self.settings {
            let key = blank(&s.0, tested);
            match out.iter_mut().find(|g| g.0 == key) {
                Some(g) => g.1.push(s),
                None => out.push((key, vec![s])),
            }
        }
        out.into_iter().map(|g| g.1).collect()
    }

    /// The factors of `f` that vary in the study, `tested` left out, in words ("2 kg, 400 rpm").
    fn context(&self, f: &Factors, tested: &[Dim]) -> String {
        let mut s: Vec<String> = self.varying.iter().filter(|d| !tested.contains(d)).map(|&d| describe(f, d)).collect();
        if self.rest_varies {
            s.push(if f.rest.is_empty() { "base".into() } else { f.rest.clone() });
        }
        s.join(", ")
    }

    /// "context: what", or "what" alone when nothing varies.
    fn what(&self, f: &Factors, tested: &[Dim], what: &str) -> String {
        let c = self.context(f, tested);
        if c.is_empty() {
            what.to_string()
        } else {
            format!("{c}: {what}")
        }
    }

    fn judge(&self, what: String, a: &Stat, b: &Stat, expect: Expect) -> Check {
        judge(what, &self.metric, a, b, expect)
    }
}

fn find<'a>(group: &[&'a Setting], pred: impl Fn(&Factors) -> bool) -> Option<&'a Setting> {
    group.iter().copied().find(|s| pred(&s.0))
}

fn stirrer<'a>(group: &[&'a Setting], name: &str) -> Option<&'a Setting> {
    find(group, |f| f.stirrer == name)
}

/// The verdict over `checks`.
fn combine(checks: &[Check]) -> Verdict {
    if checks.is_empty() {
        Verdict::NotCovered
    } else if checks.iter().any(|c| c.verdict == Verdict::NotReproduced) {
        Verdict::NotReproduced
    } else if checks.iter().all(|c| c.verdict == Verdict::Reproduced) {
        Verdict::Reproduced
    } else {
        Verdict::Inconclusive
    }
}

fn finding(id: u32, claim: &str, source: &str, checks: Vec<Check>, detail: String, needs: &str) -> Finding {
    let verdict = combine(&checks);
    let detail = if checks.is_empty() { format!("Not covered: needs {needs}.") } else { detail };
    Finding { id, claim: claim.into(), source: source.into(), verdict, checks, detail }
}

/// Checks that the metric rises along `order` of stirrers: each present stirrer minus the one
/// before it among those present.
fn stirrer_order(t: &Table, order: &[&str]) -> Vec<Check> {
    let mut checks = Vec::new();
    for g in t.groups(&[Dim::Stirrer]) {
        let present: Vec<&Setting> = order.iter().filter_map(|s| stirrer(&g, s)).collect();
        for w in present.windows(2) {
            let what = t.what(&w[0].0, &[Dim::Stirrer], &format!("{} − {}", w[1].0.stirrer, w[0].0.stirrer));
            checks.push(t.judge(what, &w[1].1, &w[0].1, Expect::Positive));
        }
    }
    checks
}

/// Checks that the metric rises with a numeric factor: in each group, each level minus the next
/// lower level present.
fn rising(t: &Table, dim: Dim, level: fn(&Factors) -> Option<f64>) -> Vec<Check> {
    let mut checks = Vec::new();
    for g in t.groups(&[dim]) {
        let mut levels: Vec<(f64, &Setting)> = g.iter().filter_map(|s| level(&s.0).map(|l| (l, *s))).collect();
        levels.sort_by(|a, b| a.0.total_cmp(&b.0));
        for w in levels.windows(2) {
            let what =
                t.what(&w[0].1 .0, &[dim], &format!("{} − {}", describe(&w[1].1 .0, dim), describe(&w[0].1 .0, dim)));
            checks.push(t.judge(what, &w[1].1 .1, &w[0].1 .1, Expect::Positive));
        }
    }
    checks
}

/// Gains of the 400/100/400 scheme over constant 400 rpm along a second factor `dim`: per group of
/// settings differing only in speed and `dim`, the levels of `dim` with both schedules and the
/// gain's statistic, sorted by level.
fn gains(t: &Table, dim: Dim, level: fn(&Factors) -> f64) -> Vec<Vec<(f64, Factors, Stat)>> {
    let mut out = Vec::new();
    for g in t.groups(&[Dim::Speed, dim]) {
        let mut levels: Vec<(f64, Factors, Stat)> = Vec::new();
        for s in &g {
            if s.0.speed != "400/100/400" {
                continue;
            }
            let constant = find(&g, |f| f.rpm == Some(400.0) && level(f) == level(&s.0));
            if let Some(c) = constant {
                levels.push((level(&s.0), s.0.clone(), s.1.minus(&c.1)));
            }
        }
        levels.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !levels.is_empty() {
            out.push(levels);
        }
    }
    out
}

/// Ranks 1..n with ties averaged.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        for &k in &idx[i..=j] {
            r[k] = (i + j) as f64 / 2.0 + 1.0;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rank correlation of `x` and `y` [-]; none when either has no spread.
fn spearman(x: &[f64], y: &[f64]) -> Option<f64> {
    let (rx, ry) = (ranks(x), ranks(y));
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let sxy: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = rx.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = ry.iter().map(|b| (b - my).powi(2)).sum();
    (sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
}

const OTHERS: [&str; 3] = ["PA", "MPA", "RS"];

fn finding_1(m: &Table) -> Finding {
    let mut checks = Vec::new();
    let mut spreads = Vec::new();
    for g in m.groups(&[Dim::Stirrer]) {
        let others: Vec<&Setting> = OTHERS.iter().filter_map(|s| stirrer(&g, s)).collect();
        if let Some(sp) = stirrer(&g, "SP") {
            for o in &others {
                let what = m.what(&o.0, &[Dim::Stirrer], &format!("{} − SP", o.0.stirrer));
                checks.push(m.judge(what, &o.1, &sp.1, Expect::Positive));
            }
        }
        if others.len() >= 2 {
            let means: Vec<String> = others.iter().map(|s| format!("{} {:.4}", s.0.stirrer, s.1.mean)).collect();
            let hi = others.iter().map(|s| s.1.mean).fold(f64::MIN, f64::max);
            let lo = others.iter().map(|s| s.1.mean).fold(f64::MAX, f64::min);
            let c = m.context(&others[0].0, &[Dim::Stirrer]);
            let c = if c.is_empty() { String::new() } else { format!("{c}: ") };
            spreads.push(format!("{c}{} (spread {:.4})", means.join(", "), hi - lo));
        }
    }
    let detail = if spreads.is_empty() {
        "Fewer than two of PA, MPA, RS at equal settings: no spread among them.".into()
    } else {
        format!("Mixing degree among PA, MPA and RS (not judged): {}.", spreads.join("; "))
    };
    finding(
        1,
        "PA, MPA and RS mix far better than SP",
        "Table 4",
        checks,
        detail,
        "the spiral (SP) and at least one of PA, MPA, RS with all else equal, with a mixing degree, 2 replicates or more each",
    )
}

fn finding_2(m: &Table) -> Finding {
    let mut checks = Vec::new();
    for g in m.groups(&[Dim::Mass]) {
        let mut by_mass: Vec<&Setting> = g.clone();
        by_mass.sort_by(|a, b| a.0.mass.total_cmp(&b.0.mass));
        for (i, light) in by_mass.iter().enumerate() {
            for heavy in &by_mass[i + 1..] {
                let what = format!("{} kg − {} kg", num(heavy.0.mass), num(light.0.mass));
                checks.push(m.judge(m.what(&light.0, &[Dim::Mass], &what), &heavy.1, &light.1, Expect::Positive));
            }
        }
    }
    finding(
        2,
        "4 kg mixes better than 2 kg for every stirrer",
        "Table 4",
        checks,
        String::new(),
        "a stirrer at two fill masses (e.g. 2 and 4 kg) with all else equal, with a mixing degree",
    )
}

fn finding_3(rsd: &Table) -> Finding {
    finding(
        3,
        "The RSD of the samples orders PA < RS < MPA ≪ SP",
        "Fig. 5",
        stirrer_order(rsd, &["PA", "RS", "MPA", "SP"]),
        String::new(),
        "two or more of PA, RS, MPA, SP with all else equal and virtual sampling (phases.discharge > 0 or \
         analysis.sampling: BedLayers)",
    )
}

fn finding_4(t90: &Table, m: &Table) -> Finding {
    let mut checks = Vec::new();
    for g in t90.groups(&[Dim::Stirrer]) {
        for (a, b) in [("PA", "SP"), ("MPA", "SP"), ("RS", "PA"), ("RS", "MPA")] {
            if let (Some(x), Some(y)) = (stirrer(&g, a), stirrer(&g, b)) {
                checks.push(t90.judge(
                    t90.what(&x.0, &[Dim::Stirrer], &format!("{a} − {b}")),
                    &x.1,
                    &y.1,
                    Expect::Positive,
                ));
            }
        }
    }
    for g in m.groups(&[Dim::Stirrer]) {
        let Some(sp) = stirrer(&g, "SP") else { continue };
        for o in OTHERS.iter().filter_map(|s| stirrer(&g, s)) {
            let what = m.what(&o.0, &[Dim::Stirrer], &format!("{} − SP", o.0.stirrer));
            checks.push(m.judge(what, &o.1, &sp.1, Expect::Positive));
        }
    }
    finding(
        4,
        "SP rises fastest early but plateaus lowest; RS plateaus later than PA and MPA",
        "Fig. 6",
        checks,
        String::new(),
        "SP beside PA or MPA, or RS beside PA or MPA, with all else equal, with t90 and a mixing degree",
    )
}

fn finding_5(por: &Table, m: &Table) -> Finding {
    let checks = stirrer_order(por, &["PA", "RS", "MPA", "SP"]);
    let mut rhos = Vec::new();
    for g in por.groups(&[Dim::Stirrer]) {
        let pairs: Vec<(f64, f64)> =
            g.iter().filter_map(|p| m.settings.iter().find(|s| s.0 == p.0).map(|s| (p.1.mean, s.1.mean))).collect();
        if pairs.len() < 3 {
            continue;
        }
        let (x, y): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
        let c = por.context(&g[0].0, &[Dim::Stirrer]);
        let c = if c.is_empty() { String::new() } else { format!("{c}: ") };
        match spearman(&x, &y) {
            Some(r) => rhos.push(format!("{c}ρ = {r:.2} over {} stirrers", pairs.len())),
            None => rhos.push(format!("{c}ρ undefined (no spread) over {} stirrers", pairs.len())),
        }
    }
    let detail = if rhos.is_empty() {
        "Fewer than three stirrers with porosity and mixing degree at equal settings: no rank correlation.".into()
    } else {
        format!(
            "Spearman rank correlation of the setting means, porosity against mixing degree (not judged; the paper's \
             claim means ρ < 0): {}.",
            rhos.join("; ")
        )
    };
    finding(
        5,
        "Lower porosity goes with better mixing; porosity orders PA < RS < MPA < SP",
        "Table 5",
        checks,
        detail,
        "two or more of PA, RS, MPA, SP with all else equal, with a porosity",
    )
}

fn finding_6(m: &Table) -> Finding {
    finding(
        6,
        "Higher speed mixes better, 100 < 250 < 400 rpm, at both masses",
        "Fig. 8a",
        rising(m, Dim::Speed, |f| f.rpm),
        String::new(),
        "two or more constant speeds (e.g. 100, 250, 400 rpm) with all else equal, with a mixing degree",
    )
}

fn finding_7(m: &Table) -> Finding {
    let mut checks = Vec::new();
    for g in m.groups(&[Dim::Speed]) {
        let (Some(v), Some(c)) = (find(&g, |f| f.speed == "400/100/400"), find(&g, |f| f.rpm == Some(400.0))) else {
            continue;
        };
        checks.push(m.judge(m.what(&v.0, &[Dim::Speed], "400/100/400 − 400 rpm"), &v.1, &c.1, Expect::Positive));
    }
    for levels in gains(m, Dim::Mass, |f| f.mass) {
        for w in levels.windows(2) {
            let what = format!("gain at {} kg − gain at {} kg", num(w[0].0), num(w[1].0));
            checks.push(m.judge(m.what(&w[0].1, &[Dim::Speed, Dim::Mass], &what), &w[0].2, &w[1].2, Expect::Positive));
        }
    }
    finding(
        7,
        "400/100/400 rpm beats constant 400 rpm, more so at 2 kg",
        "Fig. 8a, §3.3",
        checks,
        "Gain = mixing degree at 400/100/400 minus at constant 400 rpm; its se combines both settings' se.".into(),
        "the 400/100/400 schedule and constant 400 rpm with all else equal (at two masses for the interaction), with \
         a mixing degree",
    )
}

fn finding_8(m: &Table) -> Finding {
    finding(
        8,
        "50 % API mixes best, 1 % worst",
        "Fig. 8b",
        rising(m, Dim::Api, |f| Some(f.api_fraction)),
        String::new(),
        "two or more API fractions (e.g. 1, 10, 50 %) with all else equal, with a mixing degree",
    )
}

fn finding_9(m: &Table) -> Finding {
    let mut checks = Vec::new();
    for levels in gains(m, Dim::Density, |f| f.density_ratio) {
        for w in levels.windows(2) {
            let what = format!("gain at DR {:.2} − gain at DR {:.2}", w[1].0, w[0].0);
            checks.push(m.judge(
                m.what(&w[0].1, &[Dim::Speed, Dim::Density], &what),
                &w[1].2,
                &w[0].2,
                Expect::Positive,
            ));
        }
    }
    finding(
        9,
        "The benefit of the varying speed grows with the density ratio",
        "Fig. 8c",
        checks,
        "Gain = mixing degree at 400/100/400 minus at constant 400 rpm; its se combines both settings' se.".into(),
        "the 400/100/400 schedule and constant 400 rpm at two or more density ratios with all else equal, with a \
         mixing degree",
    )
}

fn finding_10(axis: &Table) -> Finding {
    let tested = [Dim::Stirrer, Dim::Speed, Dim::Deflector];
    let checks = axis
        .settings
        .iter()
        .filter(|s| s.0.stirrer == "PA" && s.0.rpm == Some(400.0) && s.0.deflector == "none")
        .map(|s| {
            let what = axis.what(&s.0, &tested, "1 − axis fill ratio (PA, 400 rpm, no deflector)");
            axis.judge(what, &Stat::reference(1.0), &s.1, Expect::Positive)
        })
        .collect();
    finding(
        10,
        "At 400 rpm the PA leaves a low-powder region around the axis",
        "Fig. 9",
        checks,
        "One-sample check: side A is the uniform bed's ratio 1 (n = 0, se = 0).".into(),
        "the paddle (PA) at constant 400 rpm without a deflector, with the bed's shape",
    )
}

fn finding_11(occ: &Table) -> Finding {
    let mut checks = Vec::new();
    for g in occ.groups(&[Dim::Deflector]) {
        let Some(none) = find(&g, |f| f.deflector == "none") else { continue };
        for d in g.iter().filter(|s| s.0.deflector != "none") {
            let what = occ.what(&d.0, &[Dim::Deflector], &format!("{} − none", d.0.deflector));
            checks.push(occ.judge(what, &d.1, &none.1, Expect::Positive));
        }
    }
    finding(
        11,
        "A deflector spreads the powder",
        "Fig. 12",
        checks,
        String::new(),
        "a deflector and none with all else equal, with the bed's shape",
    )
}

fn finding_12(m: &Table) -> Finding {
    let tested = [Dim::Deflector, Dim::Cohesion];
    let mut checks = Vec::new();
    for g in m.groups(&tested) {
        let mut levels: Vec<f64> = g.iter().map(|s| s.0.cohesion).collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        if levels.len() < 2 {
            continue;
        }
        let (lo, hi) = (levels[0], levels[levels.len() - 1]);
        let at = |c: f64, d: &str| find(&g, |f| f.cohesion == c && f.deflector == d);
        let label = |s: &Setting, what: String| {
            let c = m.context(&s.0, &tested);
            let c = if c.is_empty() { String::new() } else { format!("{c}, ") };
            format!("{c}cohesion ×{}: {what}", num(s.0.cohesion))
        };
        let high: Vec<&Setting> = g.iter().copied().filter(|s| s.0.cohesion == hi && s.0.deflector != "none").collect();
        if let Some(none) = at(hi, "none") {
            for d in &high {
                checks.push(m.judge(label(d, format!("{} − none", d.0.deflector)), &d.1, &none.1, Expect::Positive));
            }
        }
        if let Some(fork) = at(hi, "fork") {
            for d in high.iter().filter(|s| s.0.deflector != "fork") {
                checks.push(m.judge(label(fork, format!("fork − {}", d.0.deflector)), &fork.1, &d.1, Expect::Positive));
            }
        }
        if let (Some(fork), Some(none)) = (at(lo, "fork"), at(lo, "none")) {
            checks.push(m.judge(label(fork, "fork − none ≈ 0".into()), &fork.1, &none.1, Expect::Equivalent));
        }
    }
    finding(
        12,
        "At high cohesion every deflector helps and the fork most; at low cohesion the fork adds nothing",
        "Fig. 13",
        checks,
        format!("The low-cohesion check is an equivalence test with margin δ = {EQUIVALENCE_MARGIN} in mixing degree."),
        "deflectors (the fork among them) and none at two or more cohesion levels with all else equal, with a \
         mixing degree",
    )
}

/// The paper's twelve findings judged on `results`: always 12, ids 1 to 12 in order.
pub fn evaluate(results: &[PointResult]) -> Vec<Finding> {
    let m = Table::new(results, MIXING_DEGREE);
    let rsd = Table::new(results, EXCESS_RSD);
    let t90 = Table::new(results, T90);
    let por = Table::new(results, POROSITY);
    let axis = Table::new(results, AXIS_FILL_RATIO);
    let occ = Table::new(results, OCCUPIED_FRACTION);
    vec![
        finding_1(&m),
        finding_2(&m),
        finding_3(&rsd),
        finding_4(&t90, &m),
        finding_5(&por, &m),
        finding_6(&m),
        finding_7(&m),
        finding_8(&m),
        finding_9(&m),
        finding_10(&axis),
        finding_11(&occ),
        finding_12(&m),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_of_three_values() {
        let s = Stat::of(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((s.n, s.mean, s.sd), (3, 2.0, Some(1.0)));
        assert!((s.se.unwrap() - 1.0 / 3f64.sqrt()).abs() < 1e-15);
        assert_eq!(Stat::of(&[5.0]).unwrap().se, None);
        assert!(Stat::of(&[]).is_none());
    }

    #[test]
    fn spearman_of_ties_and_reversal() {
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        assert!((spearman(&[1.0, 2.0, 3.0], &[9.0, 5.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(spearman(&[1.0, 1.0], &[1.0, 2.0]), None);
    }
}
