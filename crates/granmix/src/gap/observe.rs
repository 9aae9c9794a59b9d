//! Observables: the same virtual measurement on measured data and on a simulated run.
//!
//! Every feature of a condition is computed by one function from what both sides share (sample
//! concentrations, scalars, series, particle positions), so a simulation is measured exactly as
//! the experiment was: the same number of samples of the same mass, the same slabs and cells,
//! the same time windows. What differs is the noise a measurement carries beyond the batch's own
//! variation (assay, a sensor's σ, and the counting noise of its particles where they are coarser
//! than the model's parcels): it goes into the feature's `sigma`; the batch-to-batch variation,
//! the parcels' own counting noise included, comes from the replicate seeds of the model.
//! Variances are compared as excess variances over each side's own random-mixture floor,
//! so the far fewer parcels in a coarse-grained sample are not blamed on the physics.

use super::dataset::{ConditionData, Quantity, Reading, SampleOrder, Snapshot};
use crate::analysis::{Analyzer, RunAnalysis};
use crate::io::documents::read_json;
use crate::io::tables::{read_table, MixingRow, TimeSeriesRow};
use crate::mixing::{random_mixture_variance, SpeciesMass};
use crate::run::RunSummary;
use crate::scenario::{MixerGeometry, Plan, Scenario, API, EXCIPIENT};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

/// One observable of one condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Feature {
    /// Name, e.g. `samples.top`, `torque.late`, `snapshot@0.30.slab1`.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Standard uncertainty of the measurement beyond the batch's own variation (0 for a
    /// simulation: its noise is the spread of its replicate seeds).
    pub sigma: f64,
    /// Chamber region it describes, where it describes one (`top layer`, `wall`, `axis`, `bottom`).
    pub region: Option<String>,
    /// Time window (`transient`, `steady`), where the observable has one.
    pub window: Option<String>,
}

impl Feature {
    fn new(name: impl Into<String>, value: f64, sigma: f64) -> Self {
        Self { name: name.into(), value, sigma, region: None, window: None }
    }
    fn region(mut self, r: &str) -> Self {
        self.region = Some(r.into());
        self
    }
    fn window(mut self, w: &str) -> Self {
        self.window = Some(w.into());
        self
    }
}

/// What both sides of a condition share: the model's powders and vessel.
#[derive(Debug, Clone)]
pub struct Context {
    /// Nominal API mass fraction of the fill [-].
    pub api_fraction: f64,
    /// Mass of one real particle: (API, excipient) [kg].
    pub real_masses: (f64, f64),
    /// Parcel diameter (API, excipient) [m].
    pub parcel_diameters: (f64, f64),
    /// True density (API, excipient) [kg/m³].
    pub densities: (f64, f64),
    /// Mass filled [kg].
    pub fill_mass: f64,
    /// Duration of mixing [s].
    pub mix_duration: f64,
    /// The vessel.
    pub geometry: MixerGeometry,
}

impl Context {
    /// Mass of one parcel of the model: (API, excipient) [kg].
    pub fn parcel_masses(&self) -> (f64, f64) {
        let m = |d: f64, rho: f64| rho * PI / 6.0 * d * d * d;
        (m(self.parcel_diameters.0, self.densities.0), m(self.parcel_diameters.1, self.densities.1))
    }

    /// Parcels in the model's fill [-].
    pub fn parcel_count(&self) -> f64 {
        let (ma, me) = self.parcel_masses();
        self.fill_mass * (self.api_fraction / ma + (1.0 - self.api_fraction) / me)
    }

    /// The context of a scenario and its plan.
    pub fn new(scenario: &Scenario, plan: &Plan) -> Self {
        let s = scenario.fill.coarse_graining;
        let real = |p: &crate::powders::Powder| p.true_density * PI / 6.0 * (p.diameter / s).powi(3);
        Self {
            api_fraction: scenario.fill.api_fraction,
            real_masses: (real(&plan.api), real(&plan.excipient)),
            parcel_diameters: (plan.api.diameter, plan.excipient.diameter),
            densities: (plan.api.true_density, plan.excipient.true_density),
            fill_mass: scenario.fill.total_mass,
            mix_duration: scenario.phases.mix,
            geometry: plan.geometry.clone(),
        }
    }
}

/// The thirds of a sample order and the region each maps to.
fn sample_groups(order: SampleOrder) -> [(&'static str, &'static str); 3] {
    match order {
        // Bed layers are numbered from the bottom up.
        SampleOrder::BedLayers => [("bottom", "bottom"), ("middle", "middle height"), ("top", "top layer")],
        // The first powder out of a funnel-flow outlet is the cone and the axis above it; the
        // last is the top layer and the wall.
        SampleOrder::Discharge => {
            [("first_out", "bottom cone and axis"), ("middle_out", "middle height"), ("last_out", "top layer and wall")]
        }
    }
}

/// How the noise of one sample is modelled on the measured side.
#[derive(Debug, Clone, Copy)]
pub struct SampleNoise {
    /// Assay RSD [-].
    pub assay_rsd: f64,
    /// Random-mixture variance of one sample of real particles [-²] (0 when the data's counting
    /// noise is their own).
    pub counting_variance: f64,
}

/// Features of samples in order: the mean content of each third of the order over the nominal
/// content, minus one, and the excess variance of the samples over the nominal content squared,
/// `(s² − floor) / p²`, where `floor` is the variance a random mixture shows in samples of
/// these particles (and, measured, the assay's).
pub fn sample_features(
    values: &[f64],
    order: SampleOrder,
    p: f64,
    floor: f64,
    noise: Option<SampleNoise>,
) -> Vec<Feature> {
    let n = values.len();
    let mut out = Vec::new();
    let groups = sample_groups(order);
    let per_sample_var = noise.map_or(0.0, |m| (m.assay_rsd * p).powi(2) + m.counting_variance);
    for (g, (name, region)) in groups.iter().enumerate() {
        let members: Vec<f64> =
            values.iter().enumerate().filter(|(j, _)| (3 * j) / n.max(1) == g).map(|(_, v)| *v).collect();
        if members.is_empty() {
            continue;
        }
        let mean = members.iter().sum::<f64>() / members.len() as f64;
        let sigma = (per_sample_var / members.len() as f64).sqrt() / p;
        out.push(Feature::new(format!("samples.{name}"), mean / p - 1.0, sigma).region(region));
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0).max(1.0);
    out.push(Feature::new("samples.excess_var", (var - floor - per_sample_var) / (p * p), 0.0));
    out
}

/// Median of a series over the transient (first third of mixing) and steady (second half)
/// windows.
pub fn series_features(q: Quantity, rows: &[Reading], mix: f64) -> Vec<Feature> {
    let mut out = Vec::new();
    for (name, lo, hi) in [("transient", 0.0, mix / 3.0), ("steady", mix / 2.0, mix)] {
        let inside: Vec<&Reading> = rows.iter().filter(|r| r.0 >= lo - 1e-9 && r.0 <= hi + 1e-9).collect();
        if inside.is_empty() {
            continue;
        }
        // The median: a torque trace of a shallow bed holds rare spikes (a parcel caught between
        // blade and wall) that would make a mean a lottery.
        let k = inside.len() as f64;
        let mut v: Vec<f64> = inside.iter().map(|r| r.1).collect();
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
        // The median of k readings has about 1.25 times the error of their mean.
        let sigma = 1.25 * inside.iter().map(|r| r.2.unwrap_or(0.0).powi(2)).sum::<f64>().sqrt() / k;
        out.push(Feature::new(format!("{}.{name}", q.key()), median, sigma).window(name));
    }
    out
}

/// Slabs of a snapshot's vertical API profile.
pub const SLABS: usize = 4;

/// Features of particles at one time: the API mass share in each of four equal-height slabs of
/// the bed and in the axis core (r < 0.5 R(z)) and the wall annulus (r > 0.75 R(z)), over the
/// bed's own API share, minus one; the bed height; the cell mixing degree.
pub fn snapshot_features(
    tag: &str,
    s: &Snapshot,
    ctx: &Context,
    analyzer: &mut Analyzer,
    counting_noise: bool,
) -> Vec<Feature> {
    let n = s.position.len();
    let radius: Vec<f64> = match &s.radius {
        Some(r) => r.clone(),
        None => s.api.iter().map(|a| 0.5 * if *a { ctx.parcel_diameters.0 } else { ctx.parcel_diameters.1 }).collect(),
    };
    let mass: Vec<f64> = (0..n)
        .map(|k| {
            let rho = if s.api[k] { ctx.densities.0 } else { ctx.densities.1 };
            rho * 4.0 / 3.0 * PI * radius[k].powi(3)
        })
        .collect();
    let volume: Vec<f64> = radius.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).collect();
    let total: f64 = mass.iter().sum();
    let api_total: f64 = (0..n).filter(|k| s.api[*k]).map(|k| mass[k]).sum();
    let p = api_total / total.max(1e-300);
    let mut out = Vec::new();
    let mut by_height: Vec<(f64, f64)> = (0..n).map(|k| (s.position[k].z, volume[k])).collect();
    by_height.sort_by(|a, b| a.0.total_cmp(&b.0));
    let vtotal: f64 = volume.iter().sum();
    let mut acc = 0.0;
    let mut top = by_height.last().map_or(0.0, |h| h.0);
    for (z, v) in &by_height {
        acc += v;
        if acc >= 0.95 * vtotal {
            top = *z;
            break;
        }
    }
    let bottom = by_height.first().map_or(0.0, |h| h.0);
    let share = |pick: &dyn Fn(usize) -> bool| -> Option<(f64, f64)> {
        let (mut m, mut a, mut count) = (0.0, 0.0, 0usize);
        for k in (0..n).filter(|k| pick(*k)) {
            m += mass[k];
            count += 1;
            if s.api[k] {
                a += mass[k];
            }
        }
        if count < 5 || p <= 0.0 {
            return None;
        }
        // Counting noise beyond the model's own: the model holds about `count · N_model / n`
        // parcels where the snapshot holds `count` particles, and its replicate spread already
        // carries their binomial noise.
        let sigma = if counting_noise {
            let count_model = count as f64 * ctx.parcel_count() / n as f64;
            (p * (1.0 - p) * (1.0 / count as f64 - 1.0 / count_model)).max(0.0).sqrt() / p
        } else {
            0.0
        };
        Some((a / m / p - 1.0, sigma))
    };
    let names = ["bottom", "lower middle", "upper middle", "top layer"];
    for slab in 0..SLABS {
        let lo = bottom + (top - bottom) * slab as f64 / SLABS as f64;
        let hi = bottom + (top - bottom) * (slab + 1) as f64 / SLABS as f64;
        let last = slab + 1 == SLABS;
        let pick = |k: usize| {
            let z = s.position[k].z;
            z >= lo && (z < hi || (last && z >= hi))
        };
        if let Some((v, sig)) = share(&pick) {
            out.push(Feature::new(format!("{tag}.slab{}", slab + 1), v, sig).region(names[slab]));
        }
    }
    let g = &ctx.geometry;
    let rel = |k: usize| {
        let q = s.position[k];
        (q.x * q.x + q.y * q.y).sqrt() / g.wall_radius(q.z).max(1e-12)
    };
    if let Some((v, sig)) = share(&|k| rel(k) < 0.5) {
        out.push(Feature::new(format!("{tag}.axis"), v, sig).region("axis"));
    }
    if let Some((v, sig)) = share(&|k| rel(k) > 0.75) {
        out.push(Feature::new(format!("{tag}.wall"), v, sig).region("wall"));
    }
    out.push(Feature::new(format!("{tag}.bed_height"), top, 0.0));
    let material: Vec<_> = s.api.iter().map(|a| if *a { API } else { EXCIPIENT }).collect();
    if let Some(m) = analyzer.frame(0.0, &s.position, &material, &mass, &radius).mixing {
        out.push(Feature::new(format!("{tag}.mixing_degree"), m.mean, 0.0));
    }
    out
}

/// Name prefix of a snapshot's features.
pub fn snapshot_tag(time: f64) -> String {
    format!("snapshot@{:.0}ms", 1000.0 * time)
}

fn scalar_default_sigma(value: f64) -> f64 {
    0.05 * value.abs()
}

/// The features of a measured condition, with the measurement's own noise.
pub fn measured_features(c: &ConditionData, ctx: &Context, analyzer: &mut Analyzer) -> Vec<Feature> {
    let p = ctx.api_fraction;
    let mut out = Vec::new();
    if let Some((spec, values)) = &c.samples {
        let mass = spec.sample_mass.unwrap_or(ctx.fill_mass / values.len() as f64);
        let (ma, me) = spec.particle_masses.unwrap_or(ctx.real_masses);
        // The model's replicate spread already holds the counting noise of its own parcels, so
        // the measurement adds only what its particles count beyond that: nothing for particles
        // as fine as the parcels or finer (a twin of the model, the real powder), the
        // difference for coarser ones.
        let (pa, pe) = ctx.parcel_masses();
        let counting = (random_mixture_variance(p, mass, SpeciesMass::uniform(ma), SpeciesMass::uniform(me))
            - random_mixture_variance(p, mass, SpeciesMass::uniform(pa), SpeciesMass::uniform(pe)))
        .max(0.0);
        let noise = SampleNoise { assay_rsd: spec.assay_rsd, counting_variance: counting };
        out.extend(sample_features(values, spec.order, p, 0.0, Some(noise)));
    }
    if let Some(r) = &c.rsd {
        let mass = r.sample_mass.unwrap_or(ctx.fill_mass / r.samples as f64);
        let counting = random_mixture_variance(
            p,
            mass,
            SpeciesMass::uniform(ctx.real_masses.0),
            SpeciesMass::uniform(ctx.real_masses.1),
        );
        let excess = r.value * r.value - counting / (p * p) - r.assay_rsd * r.assay_rsd;
        out.push(Feature::new("rsd.excess_var", excess, 0.0));
    }
    for s in &c.scalars {
        out.push(Feature::new(s.quantity.key(), s.value, s.sigma.unwrap_or_else(|| scalar_default_sigma(s.value))));
    }
    for (q, rows) in &c.series {
        out.extend(series_features(*q, rows, ctx.mix_duration));
    }
    for (t, snap) in &c.snapshots {
        out.extend(snapshot_features(&snapshot_tag(*t), snap, ctx, analyzer, true));
    }
    out
}

/// A simulated run could not be measured.
#[derive(Debug, Clone, PartialEq)]
pub struct ObserveError(pub String);

impl std::fmt::Display for ObserveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ObserveError {}

fn oerr(dir: &Path, what: impl std::fmt::Display) -> ObserveError {
    ObserveError(format!("{}: {what}", dir.display()))
}

/// A finished run, read once for measuring.
pub struct RunRecord {
    /// Its scenario.
    pub scenario: Scenario,
    /// Its plan.
    pub plan: Plan,
    /// Its summary.
    pub summary: RunSummary,
    /// Its analysis.
    pub analysis: RunAnalysis,
    dir: std::path::PathBuf,
}

impl RunRecord {
    /// Reads the run directory `dir`.
    pub fn read(dir: &Path) -> Result<RunRecord, ObserveError> {
        let scenario_path = dir.join("scenario.ron");
        let scenario = Scenario::load(&scenario_path).map_err(|e| oerr(dir, e))?;
        let plan = scenario.plan(&scenario_path).map_err(|e| oerr(dir, e))?;
        let summary: RunSummary = read_json(&dir.join(crate::run::SUMMARY)).map_err(|e| oerr(dir, e))?;
        let analysis: RunAnalysis = read_json(&dir.join("analysis.json")).map_err(|e| oerr(dir, e))?;
        // A bed that is not the planned fill measures a different experiment.
        let manifest_path = dir.join("manifest.json");
        let manifest: serde_json::Value = if manifest_path.exists() {
            read_json(&manifest_path).map_err(|e| oerr(dir, e))?
        } else {
            serde_json::Value::Null
        };
        if let Some(w) = crate::summary::fill_shortfall(&manifest) {
            return Err(oerr(dir, format!("{w} in {}", scenario_path.display())));
        }
        Ok(RunRecord { scenario, plan, summary, analysis, dir: dir.to_path_buf() })
    }

    /// The run's context.
    pub fn context(&self) -> Context {
        Context::new(&self.scenario, &self.plan)
    }

    /// The run's sample API fractions in order.
    pub fn samples(&self) -> Option<Vec<f64>> {
        self.analysis.sampling.as_ref().map(|s| s.samples.iter().map(|x| x.tracer_fraction).collect())
    }

    /// A series of the run over mixing: `(time since mixing began [s], value, None)`.
    pub fn series(&self, q: Quantity) -> Result<Vec<Reading>, ObserveError> {
        let t0 = self.summary.mix_start;
        let t1 = self.summary.mix_end;
        let dir = &self.dir;
        let within = |t: f64| t >= t0 - 1e-9 && t <= t1 + 1e-9;
        let loads = |value: fn(&TimeSeriesRow) -> f64| -> Result<Vec<Reading>, ObserveError> {
            let rows = read_table::<TimeSeriesRow>(&dir.join("timeseries.csv")).map_err(|e| oerr(dir, e))?;
            Ok(rows.iter().filter(|r| within(r.time)).map(|r| (r.time - t0, value(r), None)).collect())
        };
        let indices = |value: fn(&MixingRow) -> Option<f64>| -> Result<Vec<Reading>, ObserveError> {
            let rows = read_table::<MixingRow>(&dir.join("mixing.csv")).map_err(|e| oerr(dir, e))?;
            Ok(rows.iter().filter(|r| within(r.time)).filter_map(|r| Some((r.time - t0, value(r)?, None))).collect())
        };
        let abs = |mut v: Vec<Reading>| {
            for r in &mut v {
                r.1 = r.1.abs();
            }
            v
        };
        match q {
            Quantity::Torque => loads(|r| r.stirrer_torque).map(abs),
            Quantity::Power => loads(|r| r.stirrer_power),
            Quantity::MixingDegree => indices(|r| r.mixing_degree),
            Quantity::MixingDegreeNormalised => indices(|r| r.mixing_degree_normalised),
            Quantity::Lacey => indices(|r| r.lacey_number),
            Quantity::Porosity => indices(|r| r.porosity),
            Quantity::BedHeight => {
                let mut out = Vec::new();
                let (ctx, mut a) = (self.context(), Analyzer::new(&self.scenario, &self.plan));
                for (t, f) in self.frames()? {
                    if t >= t0 - 1e-9 && t <= t1 + 1e-9 {
                        let snap = self.snapshot_file(&f)?;
                        let feats = snapshot_features("x", &snap, &ctx, &mut a, false);
                        if let Some(h) = feats.iter().find(|f| f.name == "x.bed_height") {
                            out.push((t - t0, h.value, None));
                        }
                    }
                }
                Ok(out)
            }
        }
    }

    fn frames(&self) -> Result<Vec<(f64, std::path::PathBuf)>, ObserveError> {
        crate::io::vtu_read::read_pvd(&self.dir.join("particles.pvd")).map_err(|e| oerr(&self.dir, e))
    }

    fn snapshot_file(&self, f: &Path) -> Result<Snapshot, ObserveError> {
        let frame = crate::io::vtu_read::read_particles_vtu(f).map_err(|e| oerr(&self.dir, e))?;
        Ok(Snapshot {
            id: frame.id.iter().map(|i| *i as u64).collect(),
            api: frame.species.iter().map(|s| *s == API.0 as i32).collect(),
            position: frame.position.clone(),
            radius: Some(frame.radius.clone()),
        })
    }

    /// The particles of the frame nearest `time` after mixing began.
    pub fn snapshot(&self, time: f64) -> Result<(f64, Snapshot), ObserveError> {
        let t = self.summary.mix_start + time;
        let frames = self.frames()?;
        let (ft, f) = frames
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .ok_or_else(|| oerr(&self.dir, "the run has no frames"))?;
        // Frames land on whole steps: within one and a half of the time asked for, or the
        // snapshot would be compared at another time.
        if (ft - t).abs() > 1.5 * self.plan.dt {
            return Err(oerr(
                &self.dir,
                format!(
                    "no frame at {time} s into mixing (the nearest is at {:.6} s): write frames at the \
                     snapshot times (`output.every` dividing them)",
                    ft - self.summary.mix_start
                ),
            ));
        }
        Ok((ft - self.summary.mix_start, self.snapshot_file(f)?))
    }

    /// A scalar of the run as mixing ended.
    pub fn scalar(&self, q: Quantity) -> Option<f64> {
        let s = &self.summary;
        match q {
            Quantity::MixingDegree => s.mixing_degree,
            Quantity::MixingDegreeNormalised => s.mixing_degree_normalised,
            Quantity::Lacey => s.lacey,
            Quantity::Porosity => s.porosity,
            Quantity::Torque => s.torque_mean.map(f64::abs),
            Quantity::Power => s.power_mean,
            Quantity::BedHeight => s.bed.map(|b| b.bed_top),
        }
    }
}

/// The features of a simulated run measured as condition `c` was: same samples, quantities,
/// windows and snapshot times, in the same order as [`measured_features`].
pub fn simulated_features(run: &RunRecord, c: &ConditionData) -> Result<Vec<Feature>, ObserveError> {
    let ctx = run.context();
    let p = ctx.api_fraction;
    let dir = &run.dir;
    let mut out = Vec::new();
    let sampled = || -> Result<(Vec<f64>, f64), ObserveError> {
        let s = run.analysis.sampling.as_ref().ok_or_else(|| oerr(dir, "the run took no samples"))?;
        let floor = (s.floor_rsd_simulated * s.mean).powi(2);
        Ok((s.samples.iter().map(|x| x.tracer_fraction).collect(), floor))
    };
    if let Some((spec, values)) = &c.samples {
        let (sim, floor) = sampled()?;
        if sim.len() != values.len() {
            return Err(oerr(dir, format!("the run took {} samples, the data {}", sim.len(), values.len())));
        }
        out.extend(sample_features(&sim, spec.order, p, floor, None));
    }
    if c.rsd.is_some() {
        let s = run.analysis.sampling.as_ref().ok_or_else(|| oerr(dir, "the run took no samples"))?;
        let excess = s.rsd * s.rsd - s.floor_rsd_simulated * s.floor_rsd_simulated;
        out.push(Feature::new("rsd.excess_var", excess, 0.0));
    }
    // A scalar the run could not measure (a porosity of a bed too thin for interior cells) is
    // NaN: the diagnosis leaves out a cell that not every run measured.
    for sc in &c.scalars {
        out.push(Feature::new(sc.quantity.key(), run.scalar(sc.quantity).unwrap_or(f64::NAN), 0.0));
    }
    for (q, _) in &c.series {
        out.extend(series_features(*q, &run.series(*q)?, ctx.mix_duration));
    }
    let mut analyzer = (!c.snapshots.is_empty()).then(|| Analyzer::new(&run.scenario, &run.plan));
    for (t, _) in &c.snapshots {
        let (_, snap) = run.snapshot(*t)?;
        let a = analyzer.as_mut().expect("made when there are snapshots");
        out.extend(snapshot_features(&snapshot_tag(*t), &snap, &ctx, a, false));
    }
    Ok(out)
}
