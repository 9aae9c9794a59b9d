//! Datasets from other sources: a granmix run directory measured as a lab would measure it (with
//! lab-like noise, for twin experiments), and a LIGGGHTS `dump custom` frame as a snapshot.

use super::dataset::{
    snapshot_csv, write_samples, write_series, ConditionSpec, MeasuredSpec, Quantity, SampleOrder, SamplesSpec,
    ScalarSpec, SeriesSpec, Snapshot, SnapshotSpec,
};
use super::observe::RunRecord;
use crate::scenario::SamplingSource;
use crate::study::AxisSpec;
use std::path::Path;

/// How a run is measured.
#[derive(Debug, Clone)]
pub struct LabNoise {
    /// Assay RSD of each sample [-].
    pub assay_rsd: f64,
    /// Relative σ of each torque reading [-].
    pub torque_rsd: f64,
    /// σ of a measured mixing degree [-].
    pub mixing_degree_sigma: f64,
    /// Relative σ of a measured porosity [-].
    pub porosity_rsd: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Write a snapshot of the bed as mixing ended.
    pub snapshot: bool,
}

impl Default for LabNoise {
    fn default() -> Self {
        Self {
            assay_rsd: 0.01,
            torque_rsd: 0.03,
            mixing_degree_sigma: 0.01,
            porosity_rsd: 0.01,
            seed: 1,
            snapshot: true,
        }
    }
}

/// A seeded standard normal generator (xorshift, Box–Muller).
#[derive(Debug, Clone)]
pub struct Noise(u64);

impl Noise {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x2545_F491_4F6C_DD1D | 1)
    }

    /// A uniform number in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal number.
    pub fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// Measures the finished run in `run_dir` as a lab would under condition `name` (with `set`
/// fields), writing its CSV files into `out` with the prefix `name`, and returns the condition
/// for a manifest. Samples carry assay noise and keep the run's own counting noise (the
/// manifest says so with the parcels' masses); torque readings carry `torque_rsd`.
pub fn condition_from_run(
    run_dir: &Path,
    name: &str,
    group: Option<String>,
    set: Vec<AxisSpec>,
    out: &Path,
    noise: &LabNoise,
) -> crate::Result<ConditionSpec> {
    let run = RunRecord::read(run_dir)?;
    let mut rng = Noise::new(noise.seed);
    std::fs::create_dir_all(out).map_err(|e| crate::Error::io(out, "cannot create the dataset folder", e))?;
    let write = |file: &str, text: &str| crate::io::atomic::write(&out.join(file), text);
    let mut measured = MeasuredSpec::default();
    if let (Some(values), Some(s)) = (run.samples(), run.analysis.sampling.as_ref()) {
        let noisy: Vec<f64> =
            values.iter().map(|x| (x * (1.0 + noise.assay_rsd * rng.normal())).clamp(0.0, 1.0)).collect();
        let file = format!("{name}_samples.csv");
        write_samples(&out.join(&file), &noisy)?;
        let ctx = run.context();
        measured.samples = Some(SamplesSpec {
            file: file.into(),
            sample_mass: run.scenario.analysis.sample_mass,
            order: match run.scenario.analysis.sampling {
                SamplingSource::Discharge => SampleOrder::Discharge,
                SamplingSource::BedLayers => SampleOrder::BedLayers,
            },
            assay_rsd: noise.assay_rsd,
            particle_masses: Some(ctx.parcel_masses()),
        });
        let _ = s;
    }
    if let Ok(rows) = run.series(Quantity::Torque) {
        if rows.len() >= 2 {
            let noisy: Vec<super::dataset::Reading> = rows
                .iter()
                .map(|(t, v, _)| (*t, v * (1.0 + noise.torque_rsd * rng.normal()), Some(noise.torque_rsd * v.abs())))
                .collect();
            let file = format!("{name}_torque.csv");
            write_series(&out.join(&file), &noisy)?;
            measured.series.push(SeriesSpec { quantity: Quantity::Torque, file: file.into() });
        }
    }
    if let Some(m) = run.scalar(Quantity::MixingDegree) {
        let sig = noise.mixing_degree_sigma;
        measured.scalars.push(ScalarSpec {
            quantity: Quantity::MixingDegree,
            value: m + sig * rng.normal(),
            sigma: Some(sig),
        });
    }
    if let Some(p) = run.scalar(Quantity::Porosity) {
        let sig = noise.porosity_rsd * p;
        measured.scalars.push(ScalarSpec {
            quantity: Quantity::Porosity,
            value: p + sig * rng.normal(),
            sigma: Some(sig),
        });
    }
    if noise.snapshot {
        let mix = run.summary.mix_end - run.summary.mix_start;
        let (t, snap) = run.snapshot(mix)?;
        let file = format!("{name}_snapshot.csv");
        write(&file, &snapshot_csv(&snap))?;
        // The frame's time to the microsecond (a model run compares its frame at that time).
        measured.snapshots.push(SnapshotSpec { file: file.into(), time: (t * 1e6).round() / 1e6 });
    }
    // Each run its own fill unless the user says otherwise.
    Ok(ConditionSpec { name: name.to_string(), group, fill: None, set, measured })
}

/// The frame of a LIGGGHTS `dump custom` file at time step `step` (the last frame when
/// none) as a snapshot: `api_types` lists the atom types that are the API; positions and radii
/// are multiplied by `length_unit` to give metres.
pub fn snapshot_from_dump(
    path: &Path,
    step: Option<u64>,
    api_types: &[i32],
    length_unit: f64,
) -> Result<Snapshot, String> {
    let frames = crate::io::dump::read_dump(path).map_err(|e| e.to_string())?;
    snapshot_from_frames(&frames, path, step, api_types, length_unit)
}

/// [`snapshot_from_dump`] on the frames of a dump already read from `path` (named in errors),
/// for a caller that takes several snapshots, or other figures, from one dump.
pub fn snapshot_from_frames(
    frames: &[crate::io::dump::DumpFrame],
    path: &Path,
    step: Option<u64>,
    api_types: &[i32],
    length_unit: f64,
) -> Result<Snapshot, String> {
    let frame = match step {
        // Another frame would be another time: a snapshot compared with a simulation at the
        // wrong time looks like a physics gap.
        Some(s) => frames.iter().find(|f| f.step == s).ok_or_else(|| {
            let steps: Vec<String> = frames.iter().map(|f| f.step.to_string()).collect();
            format!(
                "{}: no frame at time step {s} (its frames are at steps {}): dump at that step, \
                 e.g. with an interval that divides it",
                path.display(),
                if steps.is_empty() { "none".to_string() } else { steps.join(", ") }
            )
        })?,
        None => frames.last().ok_or_else(|| format!("{}: the dump holds no frames", path.display()))?,
    };
    Ok(Snapshot {
        id: frame.id.clone(),
        api: frame.species.iter().map(|t| api_types.contains(t)).collect(),
        position: frame.position.iter().map(|p| *p * length_unit).collect(),
        radius: frame.radius.as_ref().map(|r| r.iter().map(|x| x * length_unit).collect()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::dump::{write_dump, DumpFrame};
    use glam::DVec3;

    #[test]
    fn a_dump_snapshot_is_taken_at_the_step_asked_for_or_refused() {
        let dir = std::env::temp_dir().join(format!("granmix-dump-step-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("dump.mix");
        let frame = |step: u64, z: f64| DumpFrame {
            step,
            id: vec![1, 2],
            species: vec![1, 2],
            position: vec![DVec3::new(0.0, 0.0, z), DVec3::new(0.01, 0.0, z)],
            radius: Some(vec![0.002, 0.002]),
            velocity: None,
            bounds: None,
        };
        write_dump(&path, &[frame(10_000, 0.01), frame(15_000, 0.02)]).unwrap();
        let at = snapshot_from_dump(&path, Some(15_000), &[2], 1.0).unwrap();
        assert_eq!(at.position[0].z, 0.02);
        assert_eq!(at.api, vec![false, true]);
        // Step 18 000 is nearer 15 000 than any other, but it is not a frame: refused, naming the
        // frames there are.
        let e = snapshot_from_dump(&path, Some(18_000), &[2], 1.0).unwrap_err();
        assert!(e.contains("no frame at time step 18000") && e.contains("10000, 15000"), "{e}");
        assert_eq!(snapshot_from_dump(&path, None, &[2], 1.0).unwrap().position[0].z, 0.02);
        std::fs::remove_dir_all(&dir).ok();
    }
}
