//! Coarse-graining invariance: whether a run's figures stay the same when the coarse-graining
//! factor s changes, and whether a study's s lies where the figures it compares were shown to.
//!
//! How it works: the finished points of a study are grouped into settings that differ only in s
//! (the mixing-degree cell and its minimum population may follow s, the seed is pooled). For each
//! [`Quantity`] a setting gives one [`Stat`] per s; every coarser s is compared with the finest by
//! the project's rule ([`crate::findings::RULE`]): d = mean_s − mean_finest, se_d = √(se_s² +
//! se_finest²), a difference when |d| > 2 se_d, an equivalence when |d| + 2 se_d < δ (the
//! quantity's [`Margin`]), undecided otherwise and always with fewer than two replicates on a
//! side or se_d = 0. A quantity is *shown invariant* up to the largest s below which every tested
//! s is equivalent to the finest; it *differs* from the first s that is different.
//!
//! The ranges of one such study become an [`InvarianceTable`] (a RON file in the repository);
//! [`scale_validity`] then tells, for any study's s, which of its compared quantities lie in the
//! range where they were shown invariant and which do not.
//!
//! ```
//! use granmix::findings::Stat;
//! use granmix::invariance::{compare_levels, Agreement, Margin};
//! let levels = [
//!     (30.0, Stat::of(&[0.500, 0.502, 0.498]).unwrap()),
//!     (60.0, Stat::of(&[0.601, 0.603, 0.599]).unwrap()),
//! ];
//! let q = compare_levels("mixing_degree", &levels, Margin::Absolute(0.02));
//! assert_eq!(q.levels[1].agreement, Agreement::Different);
//! assert_eq!(q.invariant_up_to, None);
//! assert_eq!(q.first_difference, Some(60.0));
//! ```

use crate::findings::{Stat, EQUIVALENCE_MARGIN};
use crate::run::RunSummary;
use crate::study::PointResult;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Version of the [`InvarianceTable`] format.
pub const TABLE_VERSION: u32 = 1;

/// The coordinates that may change with s inside one setting: s itself, the cells that follow it,
/// and the seed of the replicates.
pub const SCALE_FIELDS: &[&str] = &["fill.coarse_graining", "analysis.cell", "analysis.min_population", "seed"];

/// How large a difference may be and still count as none (the equivalence margin δ).
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq)]
pub enum Margin {
    /// δ in the quantity's unit.
    Absolute(f64),
    /// δ as a share of the magnitude of the finest s's mean [-].
    Relative(f64),
}

impl Margin {
    /// δ for a reference mean.
    pub fn at(&self, reference: f64) -> f64 {
        match *self {
            Margin::Absolute(d) => d,
            Margin::Relative(r) => r * reference.abs(),
        }
    }

    /// The margin in words ("0.02", "10 % of the finest s's mean").
    pub fn describe(&self) -> String {
        match *self {
            Margin::Absolute(d) => format!("{d}"),
            Margin::Relative(r) => format!("{} % of the finest s's mean", r * 100.0),
        }
    }
}

/// A figure of a run that the invariance analysis compares across s.
#[derive(Debug, Clone, Copy)]
pub struct Quantity {
    /// Name: the summary field path where there is one (`mixing_degree`, `sampling.excess_rsd`),
    /// the same names the findings' metrics use.
    pub name: &'static str,
    /// In words, for reports.
    pub label: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// The equivalence margin δ.
    pub margin: Margin,
    /// The value of a run, when it has one.
    pub value: fn(&RunSummary) -> Option<f64>,
}

/// The resisting torque of the stirrer per kg of powder, −mean torque / filled mass [N m/kg].
fn torque_per_kg(s: &RunSummary) -> Option<f64> {
    s.torque_mean.filter(|_| s.filled_mass > 0.0).map(|t| -t / s.filled_mass)
}

/// Every quantity the analysis compares; the findings' metrics are among them.
pub const QUANTITIES: &[Quantity] = &[
    Quantity {
        name: "mixing_degree",
        label: "mixing degree (paper eq. 3), end of mixing",
        unit: "-",
        margin: Margin::Absolute(EQUIVALENCE_MARGIN),
        value: |s| s.mixing_degree,
    },
    Quantity {
        name: "mixing_degree_start",
        label: "mixing degree at the start of mixing",
        unit: "-",
        margin: Margin::Absolute(EQUIVALENCE_MARGIN),
        value: |s| s.mixing_curve.first().map(|p| p.1),
    },
    Quantity {
        name: "mixing_degree_normalised",
        label: "normalised mixing degree m†",
        unit: "-",
        margin: Margin::Absolute(EQUIVALENCE_MARGIN),
        value: |s| s.mixing_degree_normalised,
    },
    Quantity { name: "lacey", label: "Lacey index", unit: "-", margin: Margin::Absolute(0.05), value: |s| s.lacey },
    Quantity {
        name: "torque_per_kg",
        label: "resisting torque per kg",
        unit: "N m/kg",
        margin: Margin::Relative(0.1),
        value: torque_per_kg,
    },
    Quantity { name: "porosity", label: "porosity", unit: "-", margin: Margin::Absolute(0.01), value: |s| s.porosity },
    Quantity {
        name: "sampling.excess_rsd",
        label: "virtual UV/Vis excess RSD",
        unit: "-",
        margin: Margin::Absolute(0.05),
        value: |s| s.sampling.as_ref().map(|x| x.excess_rsd),
    },
    Quantity { name: "t90", label: "t90", unit: "s", margin: Margin::Absolute(0.02), value: |s| s.t90 },
    Quantity {
        name: "bed.axis_fill_ratio",
        label: "axis fill ratio",
        unit: "-",
        margin: Margin::Absolute(0.05),
        value: |s| s.bed.map(|b| b.axis_fill_ratio),
    },
    Quantity {
        name: "bed.occupied_fraction",
        label: "occupied volume share",
        unit: "-",
        margin: Margin::Absolute(0.02),
        value: |s| s.bed.map(|b| b.occupied_fraction),
    },
];

/// How one s compares with the finest.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agreement {
    /// The finest s itself.
    Reference,
    /// |d| + 2 se_d < δ: the same within the margin.
    Equivalent,
    /// |d| > 2 se_d: a difference beyond the replicate spread.
    Different,
    /// Neither, or fewer than two replicates on a side, or se_d = 0.
    Undecided,
}

impl Agreement {
    /// In words, for reports.
    pub fn text(&self) -> &'static str {
        match self {
            Agreement::Reference => "reference",
            Agreement::Equivalent => "equivalent",
            Agreement::Different => "different",
            Agreement::Undecided => "undecided",
        }
    }
}

/// Compares two statistics by the project's rule with margin `delta`: d = a − b and se_d.
pub fn agreement(a: &Stat, b: &Stat, delta: f64) -> (f64, Option<f64>, Agreement) {
    let d = a.mean - b.mean;
    let se = match (a.se, b.se) {
        (Some(x), Some(y)) if a.n >= 2 && b.n >= 2 => Some(x.hypot(y)),
        _ => None,
    };
    // Replicates that agree exactly say nothing about the noise; their se is zero up to the
    // rounding of the mean.
    let exact = 1e-12 * (a.mean.abs() + b.mean.abs());
    let verdict = match se {
        None => Agreement::Undecided,
        Some(se) if se <= exact => Agreement::Undecided,
        Some(se) if d.abs() > 2.0 * se => Agreement::Different,
        Some(se) if d.abs() + 2.0 * se < delta => Agreement::Equivalent,
        Some(_) => Agreement::Undecided,
    };
    (d, se, verdict)
}

/// One s of a quantity against the finest s.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct LevelComparison {
    /// Coarse-graining factor [-].
    pub s: f64,
    /// The quantity over the replicates at this s.
    pub stat: Stat,
    /// d = mean_s − mean_finest, in the quantity's unit.
    pub difference: f64,
    /// se_d; none with fewer than two replicates on a side.
    pub se: Option<f64>,
    /// The equivalence margin δ used.
    pub margin: f64,
    /// The verdict.
    pub agreement: Agreement,
}

/// A quantity over the s of one setting.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct QuantityInvariance {
    /// The quantity's name.
    pub quantity: String,
    /// The finest s, the reference [-].
    pub reference_s: f64,
    /// Every s, finest first, each compared with the finest.
    pub levels: Vec<LevelComparison>,
    /// The largest s up to which every tested s is equivalent to the finest; none when the next
    /// s after the finest is not.
    pub invariant_up_to: Option<f64>,
    /// The largest s up to which no tested s differs from the finest (a weaker statement: no
    /// difference detected, equivalence not shown); none when the next s after the finest differs.
    pub no_difference_up_to: Option<f64>,
    /// The finest s that differs from the finest s's value.
    pub first_difference: Option<f64>,
}

/// Compares the `levels` (s, statistic) of a quantity with the finest s, by the rule of this
/// module. The levels may come in any order; they are sorted by s.
pub fn compare_levels(quantity: &str, levels: &[(f64, Stat)], margin: Margin) -> QuantityInvariance {
    let mut sorted: Vec<(f64, Stat)> = levels.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some((s0, r)) = sorted.first().cloned() else {
        return QuantityInvariance {
            quantity: quantity.into(),
            reference_s: f64::NAN,
            levels: Vec::new(),
            invariant_up_to: None,
            no_difference_up_to: None,
            first_difference: None,
        };
    };
    let delta = margin.at(r.mean);
    let levels: Vec<LevelComparison> = sorted
        .iter()
        .enumerate()
        .map(|(k, (s, stat))| {
            let (difference, se, agreement) =
                if k == 0 { (0.0, None, Agreement::Reference) } else { agreement(stat, &r, delta) };
            LevelComparison { s: *s, stat: stat.clone(), difference, se, margin: delta, agreement }
        })
        .collect();
    // The longest run of coarser s from the finest on that satisfies `ok`.
    let up_to = |ok: &dyn Fn(Agreement) -> bool| {
        let n = levels.iter().skip(1).take_while(|l| ok(l.agreement)).count();
        (n > 0).then(|| levels[n].s)
    };
    let invariant_up_to = up_to(&|a| a == Agreement::Equivalent);
    let no_difference_up_to = up_to(&|a| a != Agreement::Different);
    let first_difference = levels.iter().find(|l| l.agreement == Agreement::Different).map(|l| l.s);
    QuantityInvariance {
        quantity: quantity.into(),
        reference_s: s0,
        levels,
        invariant_up_to,
        no_difference_up_to,
        first_difference,
    }
}

/// The settings of a study that differ only in s, with every quantity compared across their s.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct SettingInvariance {
    /// The setting's other coordinates, `field=label; …` (empty for the base).
    pub setting: String,
    /// The setting's coordinates without the scale fields.
    pub coords: BTreeMap<String, String>,
    /// The tested s, finest first.
    pub s: Vec<f64>,
    /// One entry per quantity of [`QUANTITIES`] that has values.
    pub quantities: Vec<QuantityInvariance>,
}

/// The coordinates of a point without [`SCALE_FIELDS`], as field → label.
fn setting_coords(r: &PointResult) -> BTreeMap<String, String> {
    r.point
        .coords
        .iter()
        .filter(|(k, _)| !SCALE_FIELDS.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), v.label.clone()))
        .collect()
}

/// A setting's coordinates (without the scale fields) and its values per s: (s, one per run).
type SettingValues = (BTreeMap<String, String>, Vec<(f64, Vec<f64>)>);

/// The values of `value` per setting and s over the finished points of `results` (a run shared
/// by several points counts once), settings in order of first appearance.
fn collect(results: &[PointResult], value: fn(&RunSummary) -> Option<f64>) -> Vec<SettingValues> {
    let mut out: Vec<SettingValues> = Vec::new();
    let mut seen: Vec<&str> = Vec::new();
    for r in results {
        let Some(v) = r.summary().and_then(value).filter(|v| v.is_finite()) else { continue };
        if seen.contains(&r.point.key.as_str()) {
            continue;
        }
        seen.push(&r.point.key);
        let s = r.point.scenario.fill.coarse_graining;
        let coords = setting_coords(r);
        let i = match out.iter().position(|x| x.0 == coords) {
            Some(i) => i,
            None => {
                out.push((coords, Vec::new()));
                out.len() - 1
            }
        };
        match out[i].1.iter_mut().find(|l| l.0 == s) {
            Some(l) => l.1.push(v),
            None => out[i].1.push((s, vec![v])),
        }
    }
    out
}

/// Every setting of `results` run at two or more s, with each quantity compared across them.
pub fn analyse(results: &[PointResult]) -> Vec<SettingInvariance> {
    let mut out: Vec<SettingInvariance> = Vec::new();
    for q in QUANTITIES {
        for (coords, levels) in collect(results, q.value) {
            if levels.len() < 2 {
                continue;
            }
            let stats: Vec<(f64, Stat)> = levels.iter().filter_map(|(s, v)| Stat::of(v).map(|x| (*s, x))).collect();
            let qi = compare_levels(q.name, &stats, q.margin);
            match out.iter_mut().find(|x| x.coords == coords) {
                Some(x) => {
                    for l in &qi.levels {
                        if !x.s.contains(&l.s) {
                            x.s.push(l.s);
                        }
                    }
                    x.s.sort_by(f64::total_cmp);
                    x.quantities.push(qi);
                }
                None => out.push(SettingInvariance {
                    setting: coords.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join("; "),
                    coords,
                    s: qi.levels.iter().map(|l| l.s).collect(),
                    quantities: vec![qi],
                }),
            }
        }
    }
    out
}

/// One comparison of two settings at the same s that differ in one coordinate (e.g. the cohesion
/// scaling rule).
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct PairComparison {
    /// The quantity.
    pub quantity: String,
    /// Coarse-graining factor [-].
    pub s: f64,
    /// Side A's value of the coordinate.
    pub a: String,
    /// Side B's value of the coordinate.
    pub b: String,
    /// Side A.
    pub stat_a: Stat,
    /// Side B.
    pub stat_b: Stat,
    /// d = mean_A − mean_B.
    pub difference: f64,
    /// se_d.
    pub se: Option<f64>,
    /// By the rule (the margin of the quantity, at side B's mean).
    pub agreement: Agreement,
}

/// For each quantity and s, every pair of settings of `results` that differ only in `field`
/// (e.g. `fill.cohesion_scaling`), compared by the rule: the effect of that coordinate at each s.
pub fn compare_field(results: &[PointResult], field: &str) -> Vec<PairComparison> {
    let mut out = Vec::new();
    for q in QUANTITIES {
        let settings = collect(results, q.value);
        for (i, (ca, la)) in settings.iter().enumerate() {
            for (cb, lb) in settings.iter().skip(i + 1) {
                let (Some(va), Some(vb)) = (ca.get(field), cb.get(field)) else { continue };
                let rest = |c: &BTreeMap<String, String>| {
                    c.iter()
                        .filter(|(k, _)| k.as_str() != field)
                        .map(|(k, v)| (k.clone(), v.clone()))
                        .collect::<Vec<_>>()
                };
                if va == vb || rest(ca) != rest(cb) {
                    continue;
                }
                for (s, xa) in la {
                    let Some((_, xb)) = lb.iter().find(|l| l.0 == *s) else { continue };
                    let (Some(a), Some(b)) = (Stat::of(xa), Stat::of(xb)) else { continue };
                    let (difference, se, agreement) = agreement(&a, &b, q.margin.at(b.mean));
                    out.push(PairComparison {
                        quantity: q.name.into(),
                        s: *s,
                        a: va.clone(),
                        b: vb.clone(),
                        stat_a: a,
                        stat_b: b,
                        difference,
                        se,
                        agreement,
                    });
                }
            }
        }
    }
    out
}

/// One quantity's range in an [`InvarianceTable`].
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct InvarianceEntry {
    /// The quantity's name (as [`Quantity::name`]).
    pub quantity: String,
    /// The equivalence margin it was judged by.
    pub margin: Margin,
    /// Shown invariant from the finest tested s up to this s; none when not shown at any.
    pub invariant_up_to: Option<f64>,
    /// No difference detected up to this s.
    pub no_difference_up_to: Option<f64>,
    /// The finest s whose value differs from the finest tested s's.
    pub first_difference: Option<f64>,
}

/// The coarse-graining ranges a study's s is judged against: a small versioned file written by
/// the coarse-graining study's report and read by every other study's report.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct InvarianceTable {
    /// Format version ([`TABLE_VERSION`]).
    pub version: u32,
    /// The study that measured the ranges.
    pub study: String,
    /// The case it ran, in words (stirrer, chamber, fill, mixing time).
    pub case: String,
    /// granmix version of the runs.
    pub granmix_version: String,
    /// The tested s, finest first.
    pub tested: Vec<f64>,
    /// Replicates per s [-].
    pub replicates: usize,
    /// One range per quantity.
    pub entries: Vec<InvarianceEntry>,
}

impl InvarianceTable {
    /// The table of one setting's invariance analysis.
    pub fn from_setting(
        setting: &SettingInvariance,
        study: &str,
        case: &str,
        granmix_version: &str,
    ) -> InvarianceTable {
        let replicates = setting.quantities.iter().flat_map(|q| q.levels.iter().map(|l| l.stat.n)).min().unwrap_or(0);
        let entries = setting
            .quantities
            .iter()
            .map(|q| InvarianceEntry {
                quantity: q.quantity.clone(),
                margin: QUANTITIES.iter().find(|x| x.name == q.quantity).map_or(Margin::Absolute(0.0), |x| x.margin),
                invariant_up_to: q.invariant_up_to,
                no_difference_up_to: q.no_difference_up_to,
                first_difference: q.first_difference,
            })
            .collect();
        InvarianceTable {
            version: TABLE_VERSION,
            study: study.into(),
            case: case.into(),
            granmix_version: granmix_version.into(),
            tested: setting.s.clone(),
            replicates,
            entries,
        }
    }
}

/// Where a study's s stands for one quantity.
#[derive(Serialize, Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Standing {
    /// In the range where the quantity was shown invariant.
    ShownInvariant,
    /// Inside the tested range, where invariance was not shown (no difference either).
    NotShown,
    /// At or above an s whose value differed from the finest s's.
    Differs,
    /// Finer than the finest tested s: the table says nothing.
    Finer,
    /// Coarser than the coarsest tested s: the table says nothing.
    Coarser,
    /// The quantity was not measured across s.
    NotMeasured,
}

/// What the invariance table says of one quantity at a study's s.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct ScaleValidity {
    /// The quantity.
    pub quantity: String,
    /// The study's coarse-graining factor [-].
    pub s: f64,
    /// Where it stands.
    pub standing: Standing,
    /// In words, for the report.
    pub text: String,
}

/// For each quantity in `quantities` and each s in `study_s`, whether the study's s lies in the
/// range of `table` where the quantity was shown invariant, and in words what follows when not.
pub fn scale_validity(table: &InvarianceTable, study_s: &[f64], quantities: &[&str]) -> Vec<ScaleValidity> {
    let lo = table.tested.first().copied().unwrap_or(f64::NAN);
    let hi = table.tested.last().copied().unwrap_or(f64::NAN);
    let mut out = Vec::new();
    for &q in quantities {
        let entry = table.entries.iter().find(|e| e.quantity == q);
        for &s in study_s {
            let (standing, text) = match entry {
                None => (Standing::NotMeasured, format!("{q} was not measured across s: its invariance is unknown")),
                Some(_) if s < lo => (
                    Standing::Finer,
                    format!(
                        "s = {s} is finer than the finest tested s = {lo}: {q}'s invariance was not measured there"
                    ),
                ),
                Some(_) if s > hi => (
                    Standing::Coarser,
                    format!(
                        "s = {s} is coarser than the coarsest tested s = {hi}: {q} is outside the range where it was \
                         measured, and its verdicts may be artefacts of the coarse graining"
                    ),
                ),
                Some(e) if e.invariant_up_to.is_some_and(|u| s <= u) => (
                    Standing::ShownInvariant,
                    format!(
                        "s = {s} lies in the range s = {lo}…{} where {q} was shown invariant (within ±{})",
                        e.invariant_up_to.unwrap_or(lo),
                        e.margin.describe()
                    ),
                ),
                Some(e) if e.first_difference.is_some_and(|f| s >= f) => (
                    Standing::Differs,
                    format!(
                        "{q} at s ≥ {} differed from its value at s = {lo} beyond the replicate spread: at s = {s} \
                         its value depends on the coarse graining",
                        e.first_difference.unwrap_or(hi)
                    ),
                ),
                Some(_) => (
                    Standing::NotShown,
                    format!(
                        "{q} was not shown invariant at s = {s} (no difference from s = {lo} detected, but the \
                         replicate spread is too wide to show equivalence): its verdicts hold at this s only"
                    ),
                ),
            };
            out.push(ScaleValidity { quantity: q.into(), s, standing, text });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(v: &[f64]) -> Stat {
        Stat::of(v).unwrap()
    }

    #[test]
    fn tight_replicates_show_invariance_up_to_the_first_drift() {
        // 30, 40 and 50 agree within 0.004 and a spread of 0.002; 60 lies 0.05 above.
        let levels = [
            (50.0, st(&[0.502, 0.500, 0.504])),
            (30.0, st(&[0.500, 0.498, 0.502])),
            (60.0, st(&[0.550, 0.552, 0.548])),
            (40.0, st(&[0.499, 0.501, 0.503])),
        ];
        let q = compare_levels("mixing_degree", &levels, Margin::Absolute(0.02));
        assert_eq!(q.reference_s, 30.0);
        let a: Vec<Agreement> = q.levels.iter().map(|l| l.agreement).collect();
        assert_eq!(a, [Agreement::Reference, Agreement::Equivalent, Agreement::Equivalent, Agreement::Different]);
        assert_eq!(q.invariant_up_to, Some(50.0));
        assert_eq!(q.no_difference_up_to, Some(50.0));
        assert_eq!(q.first_difference, Some(60.0));
        assert!((q.levels[3].difference - 0.05).abs() < 1e-12);
    }

    #[test]
    fn wide_replicates_are_undecided_not_invariant() {
        // The means agree but the spread (se ≈ 0.03) is wider than the margin allows.
        let levels = [(30.0, st(&[0.45, 0.50, 0.55])), (60.0, st(&[0.46, 0.51, 0.56]))];
        let q = compare_levels("mixing_degree", &levels, Margin::Absolute(0.02));
        assert_eq!(q.levels[1].agreement, Agreement::Undecided);
        assert_eq!(q.invariant_up_to, None);
        assert_eq!(q.no_difference_up_to, Some(60.0));
        assert_eq!(q.first_difference, None);
    }

    #[test]
    fn one_replicate_or_identical_replicates_decide_nothing() {
        let one = [(30.0, st(&[0.5])), (60.0, st(&[0.9, 0.91]))];
        assert_eq!(compare_levels("x", &one, Margin::Absolute(0.02)).levels[1].agreement, Agreement::Undecided);
        let same = [(30.0, st(&[0.5, 0.5])), (60.0, st(&[0.7, 0.7]))];
        assert_eq!(compare_levels("x", &same, Margin::Absolute(0.02)).levels[1].agreement, Agreement::Undecided);
    }

    #[test]
    fn relative_margin_scales_with_the_finest_mean() {
        // Torque per kg: 10.0 ± 0.06 against 10.3 ± 0.06; δ = 10 % of 10 = 1.
        let levels = [(30.0, st(&[9.9, 10.0, 10.1])), (40.0, st(&[10.2, 10.3, 10.4]))];
        let q = compare_levels("torque_per_kg", &levels, Margin::Relative(0.1));
        assert!((q.levels[1].margin - 1.0).abs() < 1e-12);
        // |d| = 0.3 > 2 se_d ≈ 0.16: different, although inside the margin.
        assert_eq!(q.levels[1].agreement, Agreement::Different);
        let wider = [(30.0, st(&[9.8, 10.0, 10.2])), (40.0, st(&[9.9, 10.1, 10.3]))];
        assert_eq!(compare_levels("t", &wider, Margin::Relative(0.1)).levels[1].agreement, Agreement::Equivalent);
    }

    #[test]
    fn an_undecided_step_ends_the_shown_range() {
        let levels = [
            (30.0, st(&[0.500, 0.501, 0.499])),
            (40.0, st(&[0.501, 0.500, 0.502])),
            (50.0, st(&[0.48, 0.52, 0.50])),
            (60.0, st(&[0.500, 0.502, 0.501])),
        ];
        let q = compare_levels("m", &levels, Margin::Absolute(0.02));
        assert_eq!(q.invariant_up_to, Some(40.0));
        assert_eq!(q.no_difference_up_to, Some(60.0));
    }

    fn table() -> InvarianceTable {
        let e = |q: &str, inv: Option<f64>, diff: Option<f64>| InvarianceEntry {
            quantity: q.into(),
            margin: Margin::Absolute(0.02),
            invariant_up_to: inv,
            no_difference_up_to: diff.map(|d| d - 10.0),
            first_difference: diff,
        };
        InvarianceTable {
            version: TABLE_VERSION,
            study: "studies/coarse_graining.ron".into(),
            case: "test".into(),
            granmix_version: "0".into(),
            tested: vec![30.0, 40.0, 50.0, 60.0],
            replicates: 3,
            entries: vec![e("mixing_degree", Some(50.0), Some(60.0)), e("porosity", None, None)],
        }
    }

    #[test]
    fn a_study_scale_is_placed_against_the_table() {
        let v = scale_validity(&table(), &[45.0, 60.0, 20.0, 80.0], &["mixing_degree", "porosity", "t90"]);
        let standing = |q: &str, s: f64| v.iter().find(|x| x.quantity == q && x.s == s).unwrap().standing;
        assert_eq!(standing("mixing_degree", 45.0), Standing::ShownInvariant);
        assert_eq!(standing("mixing_degree", 60.0), Standing::Differs);
        assert_eq!(standing("mixing_degree", 20.0), Standing::Finer);
        assert_eq!(standing("mixing_degree", 80.0), Standing::Coarser);
        assert_eq!(standing("porosity", 45.0), Standing::NotShown);
        assert_eq!(standing("t90", 45.0), Standing::NotMeasured);
        assert_eq!(v.len(), 12);
        assert!(v.iter().find(|x| x.standing == Standing::Coarser).unwrap().text.contains("outside the range"));
    }

    #[test]
    fn the_table_round_trips_through_ron() {
        let t = table();
        let text = ron::ser::to_string_pretty(&t, ron::ser::PrettyConfig::default()).unwrap();
        assert_eq!(ron::from_str::<InvarianceTable>(&text).unwrap(), t);
    }
}
