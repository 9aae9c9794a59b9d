//! The experiment dataset: a RON manifest (`dataset.ron`) and CSV files beside it, format 1
//! (`docs/gap.md`).
//!
//! A dataset holds conditions; each is the model scenario with some fields set (the syntax of a
//! study's extra point) and what was measured under it: discharge or thief samples in order, the
//! RSD of samples, scalar observables, time series and particle snapshots.

use crate::io::tables::{read_table_lines, write_table, SampleRow, SeriesRow, TableError};
use crate::study::AxisSpec;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The format version this build reads.
pub const FORMAT: u32 = 1;

/// A dataset as written in its manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetSpec {
    /// Format version (1).
    pub format: u32,
    /// Name (the report goes to `reports/gap/NAME/`).
    pub name: String,
    /// What the data are.
    #[serde(default)]
    pub description: String,
    /// Where the data come from (paper, instrument, code).
    #[serde(default)]
    pub source: String,
    /// The conditions measured.
    pub conditions: Vec<ConditionSpec>,
}

/// One measured condition.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionSpec {
    /// Name in reports.
    pub name: String,
    /// Factor level the condition belongs to: conditions of one group are held out of a fit
    /// together (default: the condition's own name).
    #[serde(default)]
    pub group: Option<String>,
    /// The fill the condition started from: conditions naming the same fill were mixed from
    /// one filled and settled bed (one filling, one settle, then each its own schedule), so
    /// they share its seed noise, and the diagnosis draws one seed deviation for all of them
    /// (default: a fill of its own, a separate batch). A name of its own, not a scenario field:
    /// the model's `fill.*` fields are set with `set`.
    #[serde(default)]
    pub fill: Option<String>,
    /// Fields of the model scenario this condition sets: `[(field: "schedule", value:
    /// Constant(100.0))]`, as a study's extra point.
    #[serde(default)]
    pub set: Vec<AxisSpec>,
    /// What was measured.
    #[serde(default)]
    pub measured: MeasuredSpec,
}

/// What was measured under a condition; every part is optional.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasuredSpec {
    /// Sample concentrations in order.
    pub samples: Option<SamplesSpec>,
    /// Only the RSD of a set of samples.
    pub rsd: Option<RsdSpec>,
    /// Scalar observables.
    pub scalars: Vec<ScalarSpec>,
    /// Time series.
    pub series: Vec<SeriesSpec>,
    /// Particle snapshots.
    pub snapshots: Vec<SnapshotSpec>,
}

/// How samples are ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SampleOrder {
    /// In the order they left the opened outlet (first out first).
    #[default]
    Discharge,
    /// Equal-mass layers of the bed from the bottom up (thief samples by height).
    BedLayers,
}

/// Sample concentrations: a CSV with columns `sample,api_mass_fraction` (1-based sample number,
/// API mass fraction [-]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplesSpec {
    /// The CSV file, relative to the manifest.
    pub file: PathBuf,
    /// Mass of each sample [kg]; none: each sample is a whole tenth of the batch.
    pub sample_mass: Option<f64>,
    /// How the samples are ordered.
    #[serde(default)]
    pub order: SampleOrder,
    /// Relative standard deviation of the assay on one homogeneous solution [-] (UV/Vis: 0.005–0.02).
    #[serde(default)]
    pub assay_rsd: f64,
    /// Mass of one particle in the samples, (API, excipient) [kg]: their random-mixture variance
    /// is the samples' counting floor. None: the real particles of the model's powders (a real
    /// powder); a particle code's output gives its parcels' masses.
    #[serde(default)]
    pub particle_masses: Option<(f64, f64)>,
}

/// The RSD of `samples` samples of `sample_mass` (when the individual values are not known).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RsdSpec {
    /// The RSD [-] (0.019 for 1.9 %).
    pub value: f64,
    /// Number of samples.
    pub samples: usize,
    /// Mass of each sample [kg]; none: each sample is a whole share of the batch.
    pub sample_mass: Option<f64>,
    /// How the samples were taken.
    #[serde(default)]
    pub order: SampleOrder,
    /// Assay RSD [-].
    #[serde(default)]
    pub assay_rsd: f64,
}

/// A quantity a scalar or a series can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Quantity {
    /// The paper's cell mixing degree (eq. 3) [-].
    MixingDegree,
    /// The mixing degree over its random-mixture expectation [-].
    MixingDegreeNormalised,
    /// Lacey index, number basis [-].
    Lacey,
    /// Bed porosity [-].
    Porosity,
    /// Stirrer torque about its axis, magnitude [N m].
    Torque,
    /// Stirrer power [W].
    Power,
    /// Height below which 95 % of the bed's volume lies [m] (z = 0 at the top of the cone).
    BedHeight,
}

impl Quantity {
    /// Short name in feature names.
    pub fn key(self) -> &'static str {
        match self {
            Quantity::MixingDegree => "mixing_degree",
            Quantity::MixingDegreeNormalised => "mixing_degree_normalised",
            Quantity::Lacey => "lacey",
            Quantity::Porosity => "porosity",
            Quantity::Torque => "torque",
            Quantity::Power => "power",
            Quantity::BedHeight => "bed_height",
        }
    }

    /// Unit.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Torque => "N m",
            Quantity::Power => "W",
            Quantity::BedHeight => "m",
            _ => "-",
        }
    }
}

/// A scalar observable as mixing ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalarSpec {
    /// What it is.
    pub quantity: Quantity,
    /// Its value, in the quantity's unit.
    pub value: f64,
    /// Its standard uncertainty; none: 5 % of the value (said in the report).
    #[serde(default)]
    pub sigma: Option<f64>,
}

/// A time series over mixing: a CSV with columns `time_s,value` and optionally `sigma`, the time
/// counted from the start of mixing [s].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeriesSpec {
    /// What it holds.
    pub quantity: Quantity,
    /// The CSV file, relative to the manifest.
    pub file: PathBuf,
}

/// Particle positions at one time: a CSV with columns `id,species,x,y,z` and optionally
/// `radius` (species `excipient`/`api` or 0/1; positions and radius [m]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnapshotSpec {
    /// The CSV file, relative to the manifest.
    pub file: PathBuf,
    /// Time since mixing began [s].
    pub time: f64,
}

/// One reading of a series: time since mixing began [s], value, its σ where known.
pub type Reading = (f64, f64, Option<f64>);

/// A read, checked dataset.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The manifest.
    pub spec: DatasetSpec,
    /// The manifest's path.
    pub file: PathBuf,
    /// Each condition's data, in the manifest's order.
    pub conditions: Vec<ConditionData>,
}

/// One condition's data, read from its files.
#[derive(Debug, Clone)]
pub struct ConditionData {
    /// Name.
    pub name: String,
    /// Group held out together.
    pub group: String,
    /// The fill it started from (`None`: a fill of its own).
    pub fill: Option<String>,
    /// The fields set on the model.
    pub set: Vec<AxisSpec>,
    /// Samples: their API mass fractions in order, with how they were taken.
    pub samples: Option<(SamplesSpec, Vec<f64>)>,
    /// An RSD alone.
    pub rsd: Option<RsdSpec>,
    /// Scalars.
    pub scalars: Vec<ScalarSpec>,
    /// Series: quantity and `(time [s], value, sigma)` rows.
    pub series: Vec<(Quantity, Vec<Reading>)>,
    /// Snapshots: time [s] and particles.
    pub snapshots: Vec<(f64, Snapshot)>,
}

/// Particles at one time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Snapshot {
    /// Identifier of each particle.
    pub id: Vec<u64>,
    /// `true` for the API.
    pub api: Vec<bool>,
    /// Centre [m].
    pub position: Vec<DVec3>,
    /// Radius [m], when the data have it.
    pub radius: Option<Vec<f64>>,
}

/// A dataset that cannot be read, with the file, the place in it and what to do.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetError {
    /// The file at fault.
    pub file: PathBuf,
    /// Where in it (a field path or a line).
    pub location: String,
    /// What is wrong and how to fix it.
    pub message: String,
}

impl fmt::Display for DatasetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.file.display(), self.location, self.message)
    }
}

impl std::error::Error for DatasetError {}

fn err(file: &Path, location: impl Into<String>, message: impl Into<String>) -> DatasetError {
    DatasetError { file: file.to_path_buf(), location: location.into(), message: message.into() }
}

/// The manifest of a dataset given as a folder (its `dataset.ron`) or as the file itself.
pub fn manifest_path(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join("dataset.ron")
    } else {
        path.to_path_buf()
    }
}

impl Dataset {
    /// Reads and checks the dataset at `path` (a folder holding `dataset.ron`, or the manifest).
    pub fn load(path: &Path) -> Result<Dataset, DatasetError> {
        let file = manifest_path(path);
        let text = std::fs::read_to_string(&file).map_err(|e| {
            err(&file, "file", format!("cannot read it ({e}); give a dataset folder or its dataset.ron"))
        })?;
        let spec: DatasetSpec = crate::io::documents::parse_ron(&text, &file).map_err(|e| {
            err(
                &file,
                e.at.map_or("file".into(), |(line, col)| format!("line {line}, column {col}")),
                format!("{}; see docs/gap.md for the dataset format", e.reason),
            )
        })?;
        Self::resolve(spec, &file)
    }

    /// Checks a manifest already read and reads its CSV files (relative to `file`'s folder).
    pub fn resolve(spec: DatasetSpec, file: &Path) -> Result<Dataset, DatasetError> {
        if spec.format != FORMAT {
            return Err(err(
                file,
                "format",
                format!("format {} is not one this build reads (it reads {FORMAT}); see docs/gap.md", spec.format),
            ));
        }
        if spec.conditions.is_empty() {
            return Err(err(file, "conditions", "the dataset has no conditions; add at least one"));
        }
        let dir = file.parent().unwrap_or(Path::new("."));
        let mut conditions = Vec::new();
        let mut names = std::collections::BTreeSet::new();
        for (i, c) in spec.conditions.iter().enumerate() {
            let at = |f: &str| format!("conditions[{i}] ({}).{f}", c.name);
            if c.name.trim().is_empty() || !names.insert(c.name.clone()) {
                return Err(err(file, format!("conditions[{i}].name"), "each condition needs a name of its own"));
            }
            if c.fill.as_ref().is_some_and(|f| f.trim().is_empty()) {
                return Err(err(
                    file,
                    at("fill"),
                    "an empty fill name; name the settled bed the condition was mixed from, or leave `fill` out for a batch of its own",
                ));
            }
            let m = &c.measured;
            let samples = match &m.samples {
                Some(s) => {
                    if let Some(mass) = s.sample_mass {
                        positive(file, &at("measured.samples.sample_mass"), mass)?;
                    }
                    fraction(file, &at("measured.samples.assay_rsd"), s.assay_rsd)?;
                    if let Some((a, e)) = s.particle_masses {
                        positive(file, &at("measured.samples.particle_masses"), a)?;
                        positive(file, &at("measured.samples.particle_masses"), e)?;
                    }
                    let values = read_samples(&dir.join(&s.file))?;
                    if values.len() < 3 {
                        return Err(err(
                            &dir.join(&s.file),
                            "rows",
                            format!("{} samples; a trend and a variance need at least 3", values.len()),
                        ));
                    }
                    Some((s.clone(), values))
                }
                None => None,
            };
            if let Some(r) = &m.rsd {
                if samples.is_some() {
                    return Err(err(file, at("measured.rsd"), "give either `samples` or `rsd`, not both"));
                }
                if !(r.value.is_finite() && r.value >= 0.0) {
                    return Err(err(file, at("measured.rsd.value"), "an RSD is a number ≥ 0 (0.019 for 1.9 %)"));
                }
                if r.samples < 2 {
                    return Err(err(file, at("measured.rsd.samples"), "an RSD needs at least 2 samples"));
                }
                fraction(file, &at("measured.rsd.assay_rsd"), r.assay_rsd)?;
            }
            for (k, s) in m.scalars.iter().enumerate() {
                if !s.value.is_finite() {
                    return Err(err(file, at(&format!("measured.scalars[{k}].value")), "give a finite number"));
                }
                if let Some(sig) = s.sigma {
                    positive(file, &at(&format!("measured.scalars[{k}].sigma")), sig)?;
                }
            }
            let mut series = Vec::new();
            for s in &m.series {
                series.push((s.quantity, read_series(&dir.join(&s.file))?));
            }
            let mut snapshots = Vec::new();
            for (k, s) in m.snapshots.iter().enumerate() {
                if !(s.time.is_finite() && s.time >= 0.0) {
                    return Err(err(
                        file,
                        at(&format!("measured.snapshots[{k}].time")),
                        "the time since mixing began, in s, ≥ 0",
                    ));
                }
                snapshots.push((s.time, read_snapshot(&dir.join(&s.file))?));
            }
            if samples.is_none() && m.rsd.is_none() && m.scalars.is_empty() && series.is_empty() && snapshots.is_empty()
            {
                return Err(err(
                    file,
                    at("measured"),
                    "nothing measured; give samples, rsd, scalars, series or snapshots",
                ));
            }
            conditions.push(ConditionData {
                name: c.name.clone(),
                group: c.group.clone().unwrap_or_else(|| c.name.clone()),
                fill: c.fill.clone(),
                set: c.set.clone(),
                samples,
                rsd: m.rsd.clone(),
                scalars: m.scalars.clone(),
                series,
                snapshots,
            });
        }
        Ok(Dataset { spec, file: file.to_path_buf(), conditions })
    }

    /// The distinct groups, in order of first appearance.
    pub fn groups(&self) -> Vec<String> {
        distinct(self.conditions.iter().map(|c| &c.group))
    }

    /// How many fills the conditions were mixed from: each named fill once, and every
    /// condition without one as a fill of its own.
    pub fn fill_count(&self) -> usize {
        let named = distinct(self.conditions.iter().filter_map(|c| c.fill.as_ref())).len();
        named + self.conditions.iter().filter(|c| c.fill.is_none()).count()
    }
}

fn positive(file: &Path, at: &str, v: f64) -> Result<(), DatasetError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(err(file, at, format!("{v} is not a positive number")))
    }
}

fn fraction(file: &Path, at: &str, v: f64) -> Result<(), DatasetError> {
    if v.is_finite() && (0.0..1.0).contains(&v) {
        Ok(())
    } else {
        Err(err(file, at, format!("{v}: give a relative deviation between 0 and 1 (0.01 for 1 %)")))
    }
}

fn table_err(e: TableError) -> DatasetError {
    let at = e.line.map_or("file".to_string(), |l| format!("line {l}"));
    err(&e.path, at, e.reason)
}

/// Reads a samples CSV: `sample,api_mass_fraction`, samples numbered 1, 2, … in order.
pub fn read_samples(path: &Path) -> Result<Vec<f64>, DatasetError> {
    let mut out = Vec::new();
    for (k, (line, row)) in read_table_lines::<SampleRow>(path).map_err(table_err)?.into_iter().enumerate() {
        if row.sample != k + 1 {
            return Err(err(
                path,
                format!("line {line}"),
                format!("sample {} where {} was due; number the samples 1, 2, … in order", row.sample, k + 1),
            ));
        }
        if !(row.api_mass_fraction.is_finite() && (0.0..=1.0).contains(&row.api_mass_fraction)) {
            return Err(err(path, format!("line {line}"), "api_mass_fraction is a mass fraction between 0 and 1"));
        }
        out.push(row.api_mass_fraction);
    }
    Ok(out)
}

/// Reads a series CSV: `time_s,value[,sigma]`, times rising.
pub fn read_series(path: &Path) -> Result<Vec<Reading>, DatasetError> {
    let mut out: Vec<Reading> = Vec::new();
    for (line, row) in read_table_lines::<SeriesRow>(path).map_err(table_err)? {
        let line = format!("line {line}");
        if !row.time.is_finite() || !row.value.is_finite() || row.sigma.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
            return Err(err(path, line, "time_s, value and sigma must be finite numbers (sigma ≥ 0)"));
        }
        if out.last().is_some_and(|l| l.0 >= row.time) {
            return Err(err(path, line, "times must rise from row to row"));
        }
        out.push((row.time, row.value, row.sigma));
    }
    if out.len() < 2 {
        return Err(err(path, "rows", "a series needs at least 2 rows"));
    }
    Ok(out)
}

/// Reads a snapshot CSV: `id,species,x,y,z[,radius]` (`granmix::io::positions::parse_csv`).
pub fn read_snapshot(path: &Path) -> Result<Snapshot, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(|e| err(path, "file", format!("cannot read it ({e})")))?;
    let p = crate::io::positions::parse_csv(text.trim_start_matches('\u{feff}'))
        .map_err(|(line, reason)| err(path, line.map_or("row".to_string(), |l| format!("line {l}")), reason))?;
    if p.is_empty() {
        return Err(err(path, "rows", "the snapshot holds no particles"));
    }
    Ok(Snapshot { id: p.id, api: p.species.iter().map(|s| *s == 1).collect(), position: p.position, radius: p.radius })
}

/// Writes a samples CSV of the API mass fractions `values` [-], numbered from 1.
pub fn write_samples(path: &Path, values: &[f64]) -> Result<(), TableError> {
    let rows: Vec<SampleRow> =
        values.iter().enumerate().map(|(k, v)| SampleRow { sample: k + 1, api_mass_fraction: *v }).collect();
    write_table(path, &rows)
}

/// Writes a series CSV of `rows` (time [s], value, standard deviation).
pub fn write_series(path: &Path, rows: &[Reading]) -> Result<(), TableError> {
    let rows: Vec<SeriesRow> = rows.iter().map(|&(time, value, sigma)| SeriesRow { time, value, sigma }).collect();
    write_table(path, &rows)
}

/// Writes a snapshot CSV.
pub fn snapshot_csv(s: &Snapshot) -> String {
    let mut out = String::from(if s.radius.is_some() { "id,species,x,y,z,radius\n" } else { "id,species,x,y,z\n" });
    for k in 0..s.id.len() {
        let p = s.position[k];
        out.push_str(&format!(
            "{},{},{:?},{:?},{:?}",
            s.id[k],
            if s.api[k] { "api" } else { "excipient" },
            p.x,
            p.y,
            p.z
        ));
        if let Some(r) = &s.radius {
            out.push_str(&format!(",{:?}", r[k]));
        }
        out.push('\n');
    }
    out
}

/// The distinct names, in order of first appearance.
fn distinct<'a>(names: impl Iterator<Item = &'a String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        if !out.contains(n) {
            out.push(n.clone());
        }
    }
    out
}
