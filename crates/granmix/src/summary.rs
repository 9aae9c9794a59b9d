//! The figures of one finished run that a parameter study compares: the final mixing degree and
//! how fast it was reached, Lacey, the RSD of the cells and of the virtual UV/Vis samples, the
//! porosity, the stirrer's torque, power and energy input, the bed's shape and the cost.
//!
//! [`RunSummary::from_run_dir`] reads them from a run directory (its `manifest.json`,
//! `timeseries.csv` and the analysis), so a summary can be made again from any finished run,
//! including runs made elsewhere (a cluster) and copied back.

use crate::analysis::{BedShape, FrameIndices, RunAnalysis};
use crate::error::Error;
use crate::scenario::{SamplingSource, Scenario};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The virtual UV/Vis figures of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SamplingSummary {
    /// Where the samples came from.
    pub source: SamplingSource,
    /// Share of the batch's mass the samples were taken from [-].
    pub sampled_fraction: f64,
    /// Number of samples [-].
    pub samples: usize,
    /// RSD of the samples' API mass fractions [-].
    pub rsd: f64,
    /// 95 % band of the true RSD given this many samples [-].
    pub rsd_band: (f64, f64),
    /// Random-mixture RSD of samples of this mass made of the simulated parcels [-].
    pub floor_rsd: f64,
    /// Random-mixture RSD of samples of this mass made of the real particles [-].
    pub floor_rsd_real: f64,
    /// RSD of the structured variance above the parcel floor [-].
    pub excess_rsd: f64,
}

/// The figures of one finished run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// granmix version that made the run.
    pub granmix_version: String,
    /// Seed of the random insertion.
    pub seed: u64,
    /// Parcels planned for the fill [-].
    pub parcels: usize,
    /// Mass filled [kg].
    pub filled_mass: f64,
    /// Start of mixing [s] (end of filling and settling).
    pub mix_start: f64,
    /// End of mixing [s] (the outlet opens).
    pub mix_end: f64,
    /// Time of the frame the final indices come from [s].
    pub final_time: Option<f64>,
    /// The paper's mixing degree (eq. 3) as mixing ended [-].
    pub mixing_degree: Option<f64>,
    /// The mixing degree over its random-mixture expectation [-].
    pub mixing_degree_normalised: Option<f64>,
    /// Lacey index, number basis [-].
    pub lacey: Option<f64>,
    /// RSD of the cell API fractions, number basis [-].
    pub rsd_cells: Option<f64>,
    /// Bed porosity [-].
    pub porosity: Option<f64>,
    /// Time after the start of mixing at which the mixing degree first covered 90 % of its rise
    /// from the start of mixing to its final value [s]; `None` when it did not rise.
    pub t90: Option<f64>,
    /// The mixing degree during mixing: (time since mixing began [s], mixing degree [-]), from the
    /// frame at the start of mixing to the one as it ended.
    pub mixing_curve: Vec<(f64, f64)>,
    /// Mean stirrer torque about its axis over the mixing frames [N m].
    pub torque_mean: Option<f64>,
    /// Mean stirrer power over the mixing frames [W].
    pub power_mean: Option<f64>,
    /// Energy the stirrer put into the powder during mixing, per kg of powder [J/kg].
    pub energy_per_kg: Option<f64>,
    /// Virtual UV/Vis sampling.
    pub sampling: Option<SamplingSummary>,
    /// The bed's shape as mixing ended.
    pub bed: Option<BedShape>,
    /// Wall-clock time of the simulation [s].
    pub wall_time_s: f64,
    /// Simulated particle-steps per wall-clock second [1/s].
    pub particle_steps_per_s: f64,
    /// Signs that the run's figures are artefacts (a jam, an unstable contact); a study leaves
    /// such runs out of its findings and says so.
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// Signs of a jam or an instability in the stirrer's load during mixing: a negative mean power
/// (the powder driving the stirrer), or torque far above the run's typical torque in three or
/// more frames.
pub fn load_warnings(rows: &[&LoadRow]) -> Vec<String> {
    let mut out = Vec::new();
    if rows.is_empty() {
        return out;
    }
    let mean_power = rows.iter().map(|r| r.3).sum::<f64>() / rows.len() as f64;
    if mean_power < 0.0 {
        out.push(format!(
            "the stirrer's mean power while mixing is {mean_power:.3e} W, below zero: the powder drove the stirrer, \
             which only a jam or an unstable contact does"
        ));
    }
    // A jam holds: torque far above the run's typical torque in several frames. A single peak is
    // the stirrer starting from rest or changing speed, which every run shows.
    let mut torque: Vec<f64> = rows.iter().map(|r| r.2.abs()).collect();
    torque.sort_by(f64::total_cmp);
    let median = torque[torque.len() / 2];
    let level = (10.0 * median).max(1.0);
    let high = torque.iter().filter(|t| **t > level).count();
    if high >= 3 {
        out.push(format!(
            "the stirrer's torque exceeded {level:.3e} N m (ten times its median of {median:.3e} N m, and 1 N m) in \
             {high} of {} frames: parcels jammed between the stirrer and a wall",
            torque.len()
        ));
    }
    out
}

/// A row of `timeseries.csv` as a summary needs it: (time [s], phase, torque [N m], power [W]).
pub type LoadRow = (f64, String, f64, f64);

/// The rows of `timeseries.csv` a summary needs.
fn read_loads(path: &Path) -> Result<Vec<LoadRow>, Error> {
    let rows = crate::io::tables::read_table::<crate::io::tables::TimeSeriesRow>(path)
        .map_err(|e| Error::run(format!("{e}; is this a granmix time series?")))?;
    Ok(rows.into_iter().map(|r| (r.time, r.phase, r.stirrer_torque, r.stirrer_power)).collect())
}

/// The first time [s] of `curve` (time, value) at which the value has covered `fraction` of its
/// rise from the first value to `target`; `None` when `target` is not above the first value.
pub fn time_to_fraction(curve: &[(f64, f64)], target: f64, fraction: f64) -> Option<f64> {
    let start = curve.first()?.1;
    if target <= start {
        return None;
    }
    let level = start + fraction * (target - start);
    curve.iter().find(|(_, m)| *m >= level).map(|(t, _)| *t)
}

impl RunSummary {
    /// The summary of the finished run in `dir`, from its manifest, time series and `analysis`.
    pub fn from_run_dir(dir: &Path, scenario: &Scenario, analysis: &RunAnalysis) -> Result<Self, Error> {
        let manifest_path = dir.join("manifest.json");
        let manifest: serde_json::Value = crate::io::documents::read_json(&manifest_path)
            .map_err(|e| Error::run(format!("{e}; did the run finish?")))?;
        let number = |k: &str| manifest.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
        let ph = &scenario.phases;
        let mix_start = ph.fill + ph.settle;
        let mix_end = mix_start + ph.mix;
        let final_frame: Option<&FrameIndices> =
            analysis.map_time.and_then(|t| analysis.frames.iter().find(|f| (f.time - t).abs() < 1e-12));
        let mixing = final_frame.and_then(|f| f.mixing);
        // The curve from the last frame at or before the start of mixing to the end of mixing.
        let eps = 1e-9;
        let first = analysis.frames.iter().rposition(|f| f.time <= mix_start + eps).unwrap_or(0);
        let mixing_curve: Vec<(f64, f64)> = analysis.frames[first..]
            .iter()
            .filter(|f| f.time <= analysis.map_time.unwrap_or(mix_end) + eps)
            .filter_map(|f| f.mixing.map(|m| ((f.time - mix_start).max(0.0), m.mean)))
            .collect();
        let t90 = mixing.and_then(|m| time_to_fraction(&mixing_curve, m.mean, 0.9));
        let loads = read_loads(&dir.join("timeseries.csv"))?;
        let mixing_rows: Vec<&LoadRow> = loads.iter().filter(|r| r.1 == "mix").collect();
        let mean = |f: &dyn Fn(&LoadRow) -> f64| {
            (!mixing_rows.is_empty()).then(|| mixing_rows.iter().map(|r| f(r)).sum::<f64>() / mixing_rows.len() as f64)
        };
        let filled_mass = scenario.fill.total_mass;
        let energy_per_kg = (!mixing_rows.is_empty()).then(|| {
            // Trapezoids over the mixing rows, from the start of mixing (at rest before it).
            let mut e = 0.0;
            let (mut t0, mut p0) = (mix_start, 0.0);
            for r in &mixing_rows {
                e += 0.5 * (p0 + r.3) * (r.0 - t0);
                (t0, p0) = (r.0, r.3);
            }
            e / filled_mass
        });
        let sampling = analysis.sampling.as_ref().map(|s| SamplingSummary {
            source: analysis.sampling_source,
            sampled_fraction: analysis.sampled_fraction,
            samples: s.samples.len(),
            rsd: s.rsd,
            rsd_band: s.rsd_band,
            floor_rsd: s.floor_rsd_simulated,
            floor_rsd_real: s.floor_rsd_real,
            excess_rsd: s.excess_rsd,
        });
        Ok(Self {
            scenario: scenario.name.clone(),
            granmix_version: manifest.get("granmix_version").and_then(|v| v.as_str()).unwrap_or("unknown").into(),
            seed: scenario.seed,
            parcels: manifest.get("parcels_planned").and_then(|v| v.as_u64()).unwrap_or(0) as usize,
            filled_mass,
            mix_start,
            mix_end,
            final_time: final_frame.map(|f| f.time),
            mixing_degree: mixing.map(|m| m.mean),
            mixing_degree_normalised: mixing.map(|m| m.normalised),
            lacey: final_frame.and_then(|f| f.lacey).map(|l| l.index),
            rsd_cells: final_frame.and_then(|f| f.lacey).map(|l| l.rsd),
            porosity: final_frame.and_then(|f| f.porosity).map(|p| p.porosity),
            t90,
            mixing_curve,
            torque_mean: mean(&|r| r.2),
            power_mean: mean(&|r| r.3),
            energy_per_kg,
            sampling,
            bed: analysis.bed,
            wall_time_s: number("wall_time_s"),
            particle_steps_per_s: number("particle_steps_per_s"),
            warnings: {
                let mut w = load_warnings(&mixing_rows);
                w.extend(fill_shortfall(&manifest));
                w
            },
        })
    }
}

/// The warning for a run whose `manifest` says it fed in fewer than 98 % of its planned parcels
/// before mixing began (its bed is not the planned fill), or none. A study leaves such a run out
/// of its findings; a gap diagnosis refuses to measure it.
pub fn fill_shortfall(manifest: &serde_json::Value) -> Option<String> {
    let count = |k: &str| manifest.get(k).and_then(|v| v.as_u64());
    let (inserted, planned) = (count("parcels_inserted")?, count("parcels_planned")?);
    ((inserted as f64) < 0.98 * planned as f64).then(|| {
        format!(
            "only {inserted} of {planned} parcels were fed in before mixing began: the bed is not the planned fill; \
             lengthen `phases.fill`"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(torque: &[f64], power: &[f64]) -> Vec<LoadRow> {
        torque.iter().zip(power).enumerate().map(|(k, (t, p))| (k as f64 * 0.01, "mix".into(), *t, *p)).collect()
    }

    #[test]
    fn a_steady_stirrer_gives_no_warning() {
        let r = rows(&[-0.2, -0.25, -0.22, -0.3], &[8.0, 10.0, 9.0, 12.0]);
        assert!(load_warnings(&r.iter().collect::<Vec<_>>()).is_empty());
    }

    #[test]
    fn a_jam_is_named() {
        // The powder driving the stirrer.
        let r = rows(&[20.0, 53.0, -22.0, 40.0], &[-800.0, -2200.0, 900.0, -1600.0]);
        let w = load_warnings(&r.iter().collect::<Vec<_>>());
        assert!(w.iter().any(|m| m.contains("below zero")), "{w:?}");
        // One spike in an otherwise steady run is the start-up, not a jam.
        let r = rows(&[-14.0, -0.2, -0.2, -0.25, -0.22], &[500.0, 8.0, 8.0, 9.0, 9.0]);
        assert!(load_warnings(&r.iter().collect::<Vec<_>>()).is_empty());
        // Three frames far above the rest are.
        let r = rows(&[-0.2, -9.0, -0.2, -12.0, -0.25, -14.0, -0.22], &[8.0, 300.0, 8.0, 400.0, 9.0, 500.0, 9.0]);
        let w = load_warnings(&r.iter().collect::<Vec<_>>());
        assert_eq!(w.len(), 1);
        assert!(w[0].contains("in 3 of 7 frames"), "{w:?}");
    }

    #[test]
    fn t90_covers_the_rise_and_none_without_one() {
        let curve = [(0.0, 0.2), (0.1, 0.5), (0.2, 0.65), (0.3, 0.7)];
        // 90 % of the rise from 0.2 to 0.7 is 0.65.
        assert_eq!(time_to_fraction(&curve, 0.7, 0.9), Some(0.2));
        let falling = [(0.0, 0.6), (0.1, 0.55), (0.2, 0.52)];
        assert_eq!(time_to_fraction(&falling, 0.52, 0.9), None);
    }
}
