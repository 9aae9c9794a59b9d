//! Virtual UV/Vis sampling of a discharge, the observable the paper measures.
//!
//! The paper opens the lower cover after mixing and takes ten 1 g samples at ten times while the
//! mixer empties, then reports the RSD of their API concentration. Here the discharged stream
//! (parcels in the order they left) is split into `samples` equal sequential mass fractions; from
//! the middle of each fraction a sample of `sample_mass` is drawn (consecutive parcels until the
//! mass is reached; the whole fraction if no sample mass is given). Concentrations are tracer
//! *mass* fractions, as the assay measures.
//!
//! A coarse-grained sample holds far fewer parcels than the real sample holds particles, so its
//! random-mixture RSD floor is much higher. The result gives both floors (Stange's mass-basis
//! variance for the parcel masses and for the real particle masses) and the excess variance
//! above the simulated floor, which is what can be set beside the experiment's excess variance.

use crate::stats::std_dev_band;
use crate::{random_mixture_variance, SpeciesMass};
use serde::{Deserialize, Serialize};

/// One parcel that left the mixer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Discharged {
    /// When it left [s].
    pub time: f64,
    /// Its mass [kg].
    pub mass: f64,
    /// `true` for the tracer (API).
    pub tracer: bool,
}

/// How to sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SamplingPlan {
    /// Number of samples (paper: 10).
    pub samples: usize,
    /// Mass of each sample [kg] (paper: 1 g); `None` takes each whole fraction.
    pub sample_mass: Option<f64>,
}

impl Default for SamplingPlan {
    fn default() -> Self {
        Self { samples: 10, sample_mass: Some(1e-3) }
    }
}

/// One sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Exit time of its first parcel [s].
    pub time: f64,
    /// Its mass [kg].
    pub mass: f64,
    /// Parcels in it.
    pub parcels: usize,
    /// Tracer mass fraction [-].
    pub tracer_fraction: f64,
}

/// The samples and their statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SamplingResult {
    /// The samples in discharge order.
    pub samples: Vec<Sample>,
    /// Mean tracer mass fraction `x̄` [-].
    pub mean: f64,
    /// Sample standard deviation `s` [-].
    pub std_dev: f64,
    /// `s / x̄` [-].
    pub rsd: f64,
    /// 95 % band of the true RSD given ten samples (χ², physics reference C.1) [-].
    pub rsd_band: (f64, f64),
    /// Random-mixture RSD for samples of this mass made of the simulated parcels [-] (all RSDs
    /// here are relative to the sample mean `x̄`).
    pub floor_rsd_simulated: f64,
    /// Random-mixture RSD for samples of this mass made of the real particles [-].
    pub floor_rsd_real: f64,
    /// `s² − σ²_R,sim`, the structured variance the simulation shows [-].
    pub excess_variance: f64,
    /// `√max(0, excess) / x̄` [-].
    pub excess_rsd: f64,
    /// Mass discharged in all [kg].
    pub discharged_mass: f64,
    /// Samples that got less than the planned mass (their fraction was smaller).
    pub short_samples: usize,
}

/// Samples the discharged `stream` (in exit order) per `plan`; `real` gives the real particle
/// masses (tracer, other) for the real-particle floor. `None` with fewer than two samples'
/// worth of parcels or without tracer.
pub fn virtual_sampling(
    stream: &[Discharged],
    plan: &SamplingPlan,
    real: (SpeciesMass, SpeciesMass),
) -> Option<SamplingResult> {
    let k = plan.samples;
    if k < 2 || stream.len() < k {
        return None;
    }
    let total: f64 = stream.iter().map(|d| d.mass).sum();
    // Cumulative mass at the start of each parcel.
    let mut samples = Vec::with_capacity(k);
    let mut short = 0;
    let mut start = 0usize;
    let mut acc = 0.0;
    for s in 0..k {
        let end_mass = total * (s + 1) as f64 / k as f64;
        let from = start;
        let from_mass = acc;
        while start < stream.len() && (acc < end_mass * (1.0 - 1e-12) || s == k - 1) {
            acc += stream[start].mass;
            start += 1;
        }
        let fraction = &stream[from..start];
        let fraction_mass = acc - from_mass;
        let picked: &[Discharged] = match plan.sample_mass {
            Some(m) if m <= fraction_mass * (1.0 + 1e-12) => {
                // Centre the sample in the fraction.
                let skip_mass = 0.5 * (fraction_mass - m);
                let (mut a, mut skipped) = (0usize, 0.0);
                while a < fraction.len() && skipped + fraction[a].mass <= skip_mass * (1.0 + 1e-12) {
                    skipped += fraction[a].mass;
                    a += 1;
                }
                let (mut b, mut got) = (a, 0.0);
                while b < fraction.len() && got < m * (1.0 - 1e-12) {
                    got += fraction[b].mass;
                    b += 1;
                }
                &fraction[a..b]
            }
            Some(_) => {
                short += 1;
                fraction
            }
            None => fraction,
        };
        if picked.is_empty() {
            return None;
        }
        let mass: f64 = picked.iter().map(|d| d.mass).sum();
        let tracer: f64 = picked.iter().filter(|d| d.tracer).map(|d| d.mass).sum();
        samples.push(Sample { time: picked[0].time, mass, parcels: picked.len(), tracer_fraction: tracer / mass });
    }
    let mean = samples.iter().map(|s| s.tracer_fraction).sum::<f64>() / k as f64;
    if mean <= 0.0 {
        return None;
    }
    let var = samples.iter().map(|s| (s.tracer_fraction - mean).powi(2)).sum::<f64>() / (k - 1) as f64;
    let std_dev = var.sqrt();
    let parcel_tracer = SpeciesMass::of(stream.iter().filter(|d| d.tracer).map(|d| d.mass));
    let parcel_other = SpeciesMass::of(stream.iter().filter(|d| !d.tracer).map(|d| d.mass));
    // Global tracer fraction of the discharged mass, for the floors.
    let p = stream.iter().filter(|d| d.tracer).map(|d| d.mass).sum::<f64>() / total;
    let floor = |t: SpeciesMass, o: SpeciesMass| -> f64 {
        samples.iter().map(|s| random_mixture_variance(p, s.mass, t, o)).sum::<f64>() / k as f64
    };
    let floor_sim = floor(parcel_tracer, parcel_other);
    let floor_real = floor(real.0, real.1);
    let (lo, hi) = std_dev_band(std_dev, k, 0.95);
    let excess = var - floor_sim;
    Some(SamplingResult {
        samples,
        mean,
        std_dev,
        rsd: std_dev / mean,
        rsd_band: (lo / mean, hi / mean),
        floor_rsd_simulated: floor_sim.sqrt() / mean,
        floor_rsd_real: floor_real.sqrt() / mean,
        excess_variance: excess,
        excess_rsd: excess.max(0.0).sqrt() / mean,
        discharged_mass: total,
        short_samples: short,
    })
}
