//! The CSV tables granmix writes and reads, one row type per table. The header is the row
//! type's field names (or their serde renames), so header and rows cannot drift apart, and
//! every table is read back into the same type it was written from.
//!
//! * Numbers are written in the shortest form that reads back to the same `f64` (so a table
//!   round-trips bit for bit), and zero, negative zero included, as `0`.
//! * A missing value (`Option::None`) is an empty cell.
//! * Readers take columns by name, skip columns they do not know, ignore lines starting with
//!   `#` and spaces around cells; their errors name the file and the line.
//!
//! Whole tables are written atomically ([`write_table`]); the tables a run grows frame by
//! frame are appended to ([`append_rows`]) and cut back to the rows a checkpoint knows of on
//! resume ([`keep_rows`]).
//!
//! ```
//! use granmix_io::tables::{read_table, write_table, SamplingRow};
//! let path = std::env::temp_dir().join(format!("granmix-tables-doc-{}.csv", std::process::id()));
//! let rows = vec![SamplingRow { sample: 1, time: 0.25, mass: 1e-3, parcels: 40, api_mass_fraction: 0.1 }];
//! write_table(&path, &rows).unwrap();
//! assert_eq!(std::fs::read_to_string(&path).unwrap(), "sample,time_s,mass_kg,parcels,api_mass_fraction\n1,0.25,0.001,40,0.1\n");
//! assert_eq!(read_table::<SamplingRow>(&path).unwrap(), rows);
//! # std::fs::remove_file(&path).unwrap();
//! ```

mod clean;

use crate::atomic;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// A table that could not be written or read.
#[derive(Debug)]
pub struct TableError {
    /// The file.
    pub path: PathBuf,
    /// The line of the file (1-based), where the problem is on one.
    pub line: Option<u64>,
    /// What is wrong.
    pub reason: String,
}

impl TableError {
    /// An error about line `line` of `path`.
    pub fn at_line(path: &Path, line: u64, reason: impl Into<String>) -> Self {
        Self { path: path.to_path_buf(), line: Some(line), reason: reason.into() }
    }

    fn of_csv(path: &Path, e: csv::Error) -> Self {
        let line = e.position().map(|p| p.line());
        let reason = match e.into_kind() {
            csv::ErrorKind::Io(e) => format!("cannot read or write it ({e})"),
            csv::ErrorKind::Deserialize { err, .. } => match err.field() {
                Some(k) => format!("column {}: {}", k + 1, err.kind()),
                None => err.kind().to_string(),
            },
            csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
                format!("{len} cells where the header has {expected_len}")
            }
            csv::ErrorKind::Utf8 { err, .. } => format!("not UTF-8 ({err})"),
            other => format!("{other:?}"),
        };
        Self { path: path.to_path_buf(), line, reason }
    }

    fn io(path: &Path, e: std::io::Error) -> Self {
        Self { path: path.to_path_buf(), line: None, reason: format!("cannot read or write it ({e})") }
    }
}

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}: line {line}: {}", self.path.display(), self.reason),
            None => write!(f, "{}: {}", self.path.display(), self.reason),
        }
    }
}

impl std::error::Error for TableError {}

impl From<atomic::AtomicWriteError> for TableError {
    fn from(e: atomic::AtomicWriteError) -> Self {
        Self { path: e.path, line: None, reason: format!("cannot write ({})", e.source) }
    }
}

/// The header line of the table of `R` (without the line end), e.g. `time_s,id,species,…`.
pub fn header<R: Serialize + Default>() -> String {
    let mut w = csv::WriterBuilder::new().has_headers(true).from_writer(Vec::new());
    w.serialize(clean::Clean(&R::default())).expect("a row type serialises");
    let bytes = w.into_inner().expect("writing to memory");
    let text = String::from_utf8(bytes).expect("CSV of UTF-8 names");
    text.lines().next().unwrap_or_default().to_string()
}

fn serialize_rows<W: std::io::Write, R: Serialize>(w: &mut csv::Writer<W>, rows: &[R]) -> csv::Result<()> {
    for r in rows {
        w.serialize(clean::Clean(r))?;
    }
    w.flush()?;
    Ok(())
}

fn to_io(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        other => std::io::Error::other(format!("{other:?}")),
    }
}

/// Writes `rows` with their header as the table `path`, atomically (the header alone when there
/// are no rows).
pub fn write_table<R: Serialize + Default>(path: &Path, rows: &[R]) -> Result<(), TableError> {
    atomic::write_with(path, |file| {
        if rows.is_empty() {
            return writeln!(file, "{}", header::<R>());
        }
        let mut w = csv::WriterBuilder::new().has_headers(true).from_writer(file);
        serialize_rows(&mut w, rows).map_err(to_io)
    })?;
    Ok(())
}

/// Writes a table whose columns are those of `L`, then `middle` (a block of text columns named
/// at run time, such as a study's settings), then those of `R`, atomically.
pub fn write_table_with_columns<L, R>(
    path: &Path,
    middle: &[String],
    rows: &[(L, Vec<String>, R)],
) -> Result<(), TableError>
where
    L: Serialize + Default,
    R: Serialize + Default,
{
    let mut names: Vec<String> = header::<L>().split(',').map(String::from).collect();
    names.extend(middle.iter().cloned());
    names.extend(header::<R>().split(',').map(String::from));
    if let Some((k, row)) = rows.iter().enumerate().find(|(_, r)| r.1.len() != middle.len()) {
        return Err(TableError {
            path: path.to_path_buf(),
            line: Some(k as u64 + 2),
            reason: format!("{} middle cells where {} columns are named", row.1.len(), middle.len()),
        });
    }
    atomic::write_with(path, |file| {
        let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(file);
        w.write_record(&names).map_err(to_io)?;
        for (l, m, r) in rows {
            w.serialize(clean::Clean(&(l, m, r))).map_err(to_io)?;
        }
        w.flush()
    })?;
    Ok(())
}

/// Appends `rows` to the table `path`, writing the header first when the file is new or empty.
/// Appending is not atomic: a row cut short by a kill is dropped by [`keep_rows`] on resume.
pub fn append_rows<R: Serialize>(path: &Path, rows: &[R]) -> Result<(), TableError> {
    if rows.is_empty() {
        return Ok(());
    }
    let file = std::fs::OpenOptions::new().append(true).create(true).open(path).map_err(|e| TableError::io(path, e))?;
    let empty = file.metadata().map_err(|e| TableError::io(path, e))?.len() == 0;
    let mut w = csv::WriterBuilder::new().has_headers(empty).from_writer(file);
    serialize_rows(&mut w, rows).map_err(|e| TableError::of_csv(path, e))
}

/// Reads the table `path` into rows of `R`, each with its line in the file.
pub fn read_table_lines<R: DeserializeOwned>(path: &Path) -> Result<Vec<(u64, R)>, TableError> {
    let bytes = std::fs::read(path).map_err(|e| TableError::io(path, e))?;
    // The reader's own line count leaves out comment lines; the lines are counted here instead.
    let line_ends: Vec<usize> = bytes.iter().enumerate().filter(|(_, b)| **b == b'\n').map(|(k, _)| k).collect();
    let line_of = |byte: u64| {
        // A record's position is where the reader began looking for it, before the comment and
        // blank lines it skipped.
        let mut at = byte as usize;
        while at < bytes.len() && matches!(bytes[at], b'#' | b'\n' | b'\r') {
            at = bytes[at..].iter().position(|&b| b == b'\n').map_or(bytes.len(), |k| at + k + 1);
        }
        line_ends.partition_point(|&k| k < at) as u64 + 1
    };
    let fail = |e: csv::Error| {
        let byte = e.position().map(|p| p.byte());
        let mut e = TableError::of_csv(path, e);
        e.line = byte.map(line_of).or(e.line);
        e
    };
    let mut r = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(&bytes[..]);
    let headers = r.byte_headers().map_err(fail)?.clone();
    let mut record = csv::ByteRecord::new();
    let mut out = Vec::new();
    while r.read_byte_record(&mut record).map_err(fail)? {
        let line = record.position().map_or(0, |p| line_of(p.byte()));
        let row = record.deserialize(Some(&headers)).map_err(|e| TableError { line: Some(line), ..fail(e) })?;
        out.push((line, row));
    }
    Ok(out)
}

/// Reads the table `path` into rows of `R`.
pub fn read_table<R: DeserializeOwned>(path: &Path) -> Result<Vec<R>, TableError> {
    Ok(read_table_lines(path)?.into_iter().map(|(_, r)| r).collect())
}

/// Cuts the table `path` back to its header and its first `rows` whole rows, byte for byte
/// (whatever follows them, a row cut short included, goes), atomically.
pub fn keep_rows(path: &Path, rows: usize) -> Result<(), TableError> {
    let bytes = std::fs::read(path).map_err(|e| TableError::io(path, e))?;
    let mut r = csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(&bytes[..]);
    r.byte_headers().map_err(|e| TableError::of_csv(path, e))?;
    let mut record = csv::ByteRecord::new();
    for _ in 0..rows {
        if !r.read_byte_record(&mut record).map_err(|e| TableError::of_csv(path, e))? {
            break;
        }
    }
    let mut end = r.position().byte() as usize;
    // A last row without its line end was cut short by a kill.
    if end > 0 && !matches!(bytes[end - 1], b'\n') {
        end = bytes[..end].iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    }
    atomic::write(path, &bytes[..end])?;
    Ok(())
}

/// A row of `timeseries.csv`, written with every frame of a run. The mixing indices are empty
/// until both powders are in.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TimeSeriesRow {
    /// Simulated time [s].
    #[serde(rename = "time_s")]
    pub time: f64,
    /// The phase of the step that led to the frame: `fill`, `settle`, `mix`, `discharge`.
    pub phase: String,
    /// Stirrer speed [rpm].
    pub stirrer_rpm: f64,
    /// Excipient parcels in the vessel.
    pub excipient_parcels: usize,
    /// API parcels in the vessel.
    pub api_parcels: usize,
    /// Translational kinetic energy of the bed [J].
    #[serde(rename = "kinetic_energy_J")]
    pub kinetic_energy: f64,
    /// Rotational kinetic energy of the bed [J].
    #[serde(rename = "rotational_energy_J")]
    pub rotational_energy: f64,
    /// Torque of the bed on the stirrer about its axis [N m].
    #[serde(rename = "stirrer_torque_Nm")]
    pub stirrer_torque: f64,
    /// Power the stirrer puts into the bed [W].
    #[serde(rename = "stirrer_power_W")]
    pub stirrer_power: f64,
    /// Particle–particle contacts.
    pub contacts: usize,
    /// Mixing degree (paper eq. 3, mean over the analysis cells) [-].
    pub mixing_degree: Option<f64>,
    /// Mixing degree divided by its random-mixture expectation [-].
    pub mixing_degree_normalised: Option<f64>,
    /// Lacey index, number basis [-].
    pub lacey: Option<f64>,
    /// Relative standard deviation of the cell concentrations, number basis [-].
    pub rsd_cells: Option<f64>,
    /// Bed porosity (paper eq. 4) [-].
    pub porosity: Option<f64>,
    /// Mass that left through the outlet so far [kg].
    #[serde(rename = "discharged_kg")]
    pub discharged: f64,
}

/// A row of `loads.csv`: the stirrer's instantaneous loads at the interval `output.loads_every`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LoadsRow {
    /// Simulated time [s].
    #[serde(rename = "time_s")]
    pub time: f64,
    /// Stirrer speed [rpm].
    pub stirrer_rpm: f64,
    /// Torque of the bed on the stirrer about its axis [N m].
    #[serde(rename = "stirrer_torque_Nm")]
    pub stirrer_torque: f64,
    /// Power the stirrer puts into the bed [W].
    #[serde(rename = "stirrer_power_W")]
    pub stirrer_power: f64,
}

/// A row of `discharge.csv`: one parcel that left through the outlet, in the order they left.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DischargeRow {
    /// Time it left [s].
    #[serde(rename = "time_s")]
    pub time: f64,
    /// Particle id.
    pub id: u32,
    /// Species (material index): 0 excipient, 1 API.
    pub species: u16,
    /// Parcel mass [kg].
    #[serde(rename = "mass_kg")]
    pub mass: f64,
    /// Parcel radius [m].
    #[serde(rename = "radius_m")]
    pub radius: f64,
}

/// A row of `mixing.csv`: the indices of one saved frame (`granmix analyze`). Indices are empty
/// where the frame does not hold both powders.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MixingRow {
    /// Simulated time [s].
    #[serde(rename = "time_s")]
    pub time: f64,
    /// Mixing degree (paper eq. 3, mean over the analysis cells) [-].
    pub mixing_degree: Option<f64>,
    /// Mixing degree divided by its random-mixture expectation [-].
    pub mixing_degree_normalised: Option<f64>,
    /// Mixing degree with the cells weighted by their population [-].
    pub mixing_degree_weighted: Option<f64>,
    /// Expected mixing degree of a random mixture of the same cells [-].
    pub random_expectation: Option<f64>,
    /// Analysis cells counted.
    pub cells: Option<usize>,
    /// Lacey index, number basis [-].
    pub lacey_number: Option<f64>,
    /// Lacey index, mass basis [-].
    pub lacey_mass: Option<f64>,
    /// Relative standard deviation of the cell concentrations, number basis [-].
    pub rsd_cells: Option<f64>,
    /// The same relative standard deviation for a random mixture [-].
    pub rsd_cells_random: Option<f64>,
    /// Bed porosity (paper eq. 4) [-].
    pub porosity: Option<f64>,
    /// Bulk density of the bed [kg/m³].
    #[serde(rename = "bulk_density_kg_m3")]
    pub bulk_density: Option<f64>,
}

/// A row of `cell_size_study.csv`: the mixing degree of the bed as mixing ended for one
/// analysis-cell size.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CellSizeRow {
    /// Cell edge along x [mm].
    #[serde(rename = "cell_x_mm")]
    pub cell_x: f64,
    /// Cell edge along y [mm].
    #[serde(rename = "cell_y_mm")]
    pub cell_y: f64,
    /// Cell edge along z [mm].
    #[serde(rename = "cell_z_mm")]
    pub cell_z: f64,
    /// Mean particles per counted cell.
    pub mean_population: f64,
    /// Cells counted.
    pub cells: usize,
    /// Mixing degree (paper eq. 3) [-].
    pub mixing_degree: Option<f64>,
    /// Mixing degree divided by its random-mixture expectation [-].
    pub mixing_degree_normalised: Option<f64>,
    /// Whether this is the size the study chose.
    pub chosen: bool,
}

/// A row of `sampling.csv`: one virtual UV/Vis sample of the discharge (or of the bed in layers).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SamplingRow {
    /// Sample number, from 1.
    pub sample: usize,
    /// Time the sample's last parcel left [s] (its height [m] when sampling the bed in layers).
    #[serde(rename = "time_s")]
    pub time: f64,
    /// Sample mass [kg].
    #[serde(rename = "mass_kg")]
    pub mass: f64,
    /// Parcels in the sample.
    pub parcels: usize,
    /// API mass fraction of the sample [-].
    pub api_mass_fraction: f64,
}

/// A row of a gap dataset's samples table (`*_samples.csv`): one measured sample.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SampleRow {
    /// Sample number, from 1.
    pub sample: usize,
    /// API mass fraction of the sample [-].
    pub api_mass_fraction: f64,
}

/// A row of a gap dataset's series table (`*_torque.csv`, …): one reading over mixing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SeriesRow {
    /// Time since mixing began [s].
    #[serde(rename = "time_s")]
    pub time: f64,
    /// The reading, in the unit of its quantity.
    pub value: f64,
    /// Standard deviation of the reading, in the same unit (empty: not known).
    #[serde(default)]
    pub sigma: Option<f64>,
}

/// The columns of a study's `results.csv` before the study's settings: which point it is.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StudyPointColumns {
    /// Point index in the study.
    pub index: usize,
    /// Cache key of the point's scenario.
    pub key: String,
    /// Blocks of the study file the point belongs to, `; `-separated.
    pub blocks: String,
    /// Replicate number, from 1.
    pub replicate: u32,
    /// Random seed of the run.
    pub seed: u64,
    /// `done`, `failed` or `missing`.
    pub status: String,
}

/// The columns of a study's `results.csv` after the study's settings: the point's figures
/// (empty for a point without a summary or a figure its run does not have).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StudyResultColumns {
    /// Mixing degree as mixing ended (paper eq. 3) [-].
    pub mixing_degree: Option<f64>,
    /// Mixing degree divided by its random-mixture expectation [-].
    pub mixing_degree_normalised: Option<f64>,
    /// Time to 90 % of the final mixing degree [s].
    #[serde(rename = "t90_s")]
    pub t90: Option<f64>,
    /// Lacey index, number basis [-].
    pub lacey: Option<f64>,
    /// Relative standard deviation of the cell concentrations [-].
    pub rsd_cells: Option<f64>,
    /// Relative standard deviation of the virtual UV/Vis samples [-].
    pub uv_rsd: Option<f64>,
    /// Random-mixture floor of that deviation for the simulated parcels [-].
    pub uv_rsd_floor: Option<f64>,
    /// Random-mixture floor of that deviation for the real particles [-].
    pub uv_rsd_floor_real: Option<f64>,
    /// Sample deviation in excess of the parcels' floor [-].
    pub uv_excess_rsd: Option<f64>,
    /// Fraction of the filled mass that was sampled [-].
    pub sampled_fraction: Option<f64>,
    /// Bed porosity [-].
    pub porosity: Option<f64>,
    /// Mean stirrer torque over mixing [N m].
    #[serde(rename = "torque_mean_Nm")]
    pub torque_mean: Option<f64>,
    /// Mean stirrer power over mixing [W].
    #[serde(rename = "power_mean_W")]
    pub power_mean: Option<f64>,
    /// Stirrer energy over mixing per filled mass [J/kg].
    #[serde(rename = "energy_per_kg_J")]
    pub energy_per_kg: Option<f64>,
    /// Share of the bed's volume near the axis over that of a uniformly filled section [-].
    pub axis_fill_ratio: Option<f64>,
    /// Share of the vessel's volume in analysis cells holding a particle [-].
    pub occupied_fraction: Option<f64>,
    /// Mean height of the API parcels minus that of the excipient parcels [m].
    #[serde(rename = "api_height_excess_m")]
    pub api_height_excess: Option<f64>,
    /// Filled mass [kg].
    #[serde(rename = "filled_mass_kg")]
    pub filled_mass: Option<f64>,
    /// Wall-clock time of the run [s].
    #[serde(rename = "wall_time_s")]
    pub wall_time: Option<f64>,
    /// Simulation speed [particle-steps/s].
    pub particle_steps_per_s: Option<f64>,
    /// Parcels planned for the point.
    pub parcels: usize,
    /// Whether the result came from the cache.
    pub cached: bool,
    /// Why the point failed.
    pub error: String,
    /// The run's warnings, `; `-separated.
    pub warnings: String,
}

#[cfg(test)]
mod tests;
