//! Parameter studies: a base scenario, axes that set one scenario field each (crossed in full
//! factorial or zipped), explicit extra points, replicate seeds; every point resolved to a
//! complete scenario with a cache key before anything runs.
//!
//! A study file (RON, under `studies/`):
//!
//! ```ron
//! (
//!     name: "ci",
//!     base: File("../scenarios/quickstart.ron"),   // or Inline(( ...a scenario... ))
//!     similarity: Some(0.7),                        // geometric scale λ (optional, see below)
//!     replicates: 2,                                // seeds base.seed, base.seed + 1, …
//!     blocks: [(
//!         name: "mass and ratio",
//!         axes: [
//!             (field: "fill.total_mass", values: [2.0, 4.0]),
//!             (zip: [
//!                 (field: "mixer.stirrer", values: [Generated(Rotor), Generated(Paddle)], labels: ["RS", "PA"]),
//!                 (field: "mixer.fixed", values: [[Generated(Stator)], []]),
//!             ]),
//!         ],
//!         extra: [[(field: "materials.cohesion_factor", value: 4.0)]],
//!     )],
//! )
//! ```
//!
//! Axes of a block are crossed in full factorial; a `zip` group steps its axes together. Extra
//! points set their fields on the base alone. Points that resolve to the same scenario (e.g. the
//! paddle at 2 kg and 400 rpm in two blocks) share one run.
//!
//! `similarity: Some(λ)` runs every point in a geometrically similar mixer: the generated parts
//! scaled by λ, the fill mass by λ³ and every stirrer speed by λ^(-1/2), so that the fill level
//! and the Froude number stay the paper's. The points keep the paper's values as their labels
//! (a point labelled 2 kg holds 2 λ³ kg).

use crate::run::RunSummary;
use crate::scenario::{CohesionScalingSpec, FillMode, PartSpec, SamplingSource, Scenario, ScenarioError, ScheduleSpec};
use serde::de::{self, DeserializeSeed, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The scenario fields a study axis can set, with the type of their values.
pub const AXIS_FIELDS: &[(&str, &str)] = &[
    ("fill.total_mass", "kg"),
    ("fill.api_fraction", "mass fraction"),
    ("fill.density_ratio", "API true density over the excipient's"),
    ("fill.coarse_graining", "s"),
    ("fill.cohesion_scaling", "StressPreserving | BondPreserving"),
    ("fill.mode", "Inlets | Layered"),
    ("materials.cohesion_factor", "factor on every k_c"),
    ("materials.excipient.cohesion_energy_density", "J/m³"),
    ("materials.api.cohesion_energy_density", "J/m³"),
    ("materials.excipient.wall_cohesion_energy_density", "J/m³"),
    ("materials.api.wall_cohesion_energy_density", "J/m³"),
    ("materials.excipient.size_spread", "σ of ln d"),
    ("materials.api.size_spread", "σ of ln d"),
    ("materials.air_drag", "factor on Stokes air drag"),
    ("materials.rolling_friction_factor", "factor on every μ_r"),
    ("materials.wall_cohesion_factor", "factor on the particle–wall k_c"),
    ("mixer.stirrer", "a part: Generated(Paddle) or Stl(file: .., unit: ..)"),
    ("mixer.fixed", "a list of parts"),
    ("mixer.vessel", "a list of parts"),
    ("mixer.scale", "λ"),
    ("schedule", "Constant(rpm) | Phases(..) | ThreePhase(time_scale: ..)"),
    ("phases.fill", "s"),
    ("phases.settle", "s"),
    ("phases.mix", "s"),
    ("phases.discharge", "s"),
    ("phases.discharge_rpm", "rpm"),
    ("analysis.sampling", "Discharge | BedLayers"),
    ("analysis.cell", "(x, y, z) m: the mixing-degree cell"),
    ("analysis.min_population", "fewest particles a cell needs to count"),
    ("seed", "integer"),
];

/// One value of an axis: the JSON form that is set into the scenario and a label for reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisValue {
    /// The value as the scenario's JSON form.
    pub json: serde_json::Value,
    /// Label in reports (the RON text of the value, or the axis's own label).
    pub label: String,
    /// The value as a number, where it is one.
    pub number: Option<f64>,
}

fn typed_values<'de, D: Deserializer<'de>>(field: &str, d: D, one: bool) -> Result<Vec<AxisValue>, D::Error> {
    fn wrap<T: Serialize>(v: T) -> Result<AxisValue, String> {
        let json = serde_json::to_value(&v).map_err(|e| e.to_string())?;
        let label = match json.as_f64() {
            Some(x) => format!("{x}"),
            None => ron::to_string(&v).map_err(|e| e.to_string())?,
        };
        Ok(AxisValue { number: json.as_f64(), json, label })
    }
    fn list<'de, T: Serialize + Deserialize<'de>, D: Deserializer<'de>>(
        d: D,
        one: bool,
    ) -> Result<Vec<AxisValue>, D::Error> {
        let values: Vec<T> = if one { vec![T::deserialize(d)?] } else { Vec::<T>::deserialize(d)? };
        values.into_iter().map(|v| wrap(v).map_err(de::Error::custom)).collect()
    }
    match field {
        "fill.total_mass"
        | "fill.api_fraction"
        | "fill.density_ratio"
        | "fill.coarse_graining"
        | "materials.cohesion_factor"
        | "materials.excipient.cohesion_energy_density"
        | "materials.api.cohesion_energy_density"
        | "materials.excipient.wall_cohesion_energy_density"
        | "materials.api.wall_cohesion_energy_density"
        | "materials.excipient.size_spread"
        | "materials.api.size_spread"
        | "materials.air_drag"
        | "materials.rolling_friction_factor"
        | "materials.wall_cohesion_factor"
        | "mixer.scale"
        | "phases.fill"
        | "phases.settle"
        | "phases.mix"
        | "phases.discharge"
        | "phases.discharge_rpm" => list::<f64, D>(d, one),
        "fill.cohesion_scaling" => list::<CohesionScalingSpec, D>(d, one),
        "fill.mode" => list::<FillMode, D>(d, one),
        "mixer.stirrer" => list::<PartSpec, D>(d, one),
        "mixer.fixed" | "mixer.vessel" => list::<Vec<PartSpec>, D>(d, one),
        "schedule" => list::<ScheduleSpec, D>(d, one),
        "analysis.sampling" => list::<SamplingSource, D>(d, one),
        "analysis.cell" => list::<(f64, f64, f64), D>(d, one),
        "analysis.min_population" => list::<u32, D>(d, one),
        "seed" => list::<u64, D>(d, one),
        other => Err(de::Error::custom(unknown_field(other))),
    }
}

fn unknown_field(field: &str) -> String {
    let names: Vec<&str> = AXIS_FIELDS.iter().map(|f| f.0).collect();
    format!("`{field}` is not a field a study can set; use one of: {}", names.join(", "))
}

/// The fields one point sets and their values.
type Setting = Vec<(String, AxisValue)>;

/// One axis: a scenario field and its values, or a group of axes stepped together. It is written
/// back in the form it is read, `(field: "schedule", values: [Constant(100.0)], labels: [..])`,
/// each value typed by its field.
#[derive(Debug, Clone, PartialEq)]
pub enum AxisSpec {
    /// A field and its values.
    Field {
        /// Scenario field path, e.g. `fill.total_mass`.
        field: String,
        /// The values in order.
        values: Vec<AxisValue>,
    },
    /// Axes of equal length stepped together.
    Zip(Vec<AxisSpec>),
}

/// A value serialised as the type of its field, so RON writes `Constant(100.0)`, not a map.
struct TypedValue<'a> {
    field: &'a str,
    json: &'a serde_json::Value,
}

impl Serialize for TypedValue<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        fn typed<T: serde::de::DeserializeOwned + Serialize, S: serde::Serializer>(
            j: &serde_json::Value,
            s: S,
        ) -> Result<S::Ok, S::Error> {
            let v: T = serde_json::from_value(j.clone()).map_err(serde::ser::Error::custom)?;
            v.serialize(s)
        }
        match self.field {
            "mixer.stirrer" => typed::<PartSpec, S>(self.json, s),
            "mixer.fixed" | "mixer.vessel" => typed::<Vec<PartSpec>, S>(self.json, s),
            "schedule" => typed::<ScheduleSpec, S>(self.json, s),
            "fill.cohesion_scaling" => typed::<CohesionScalingSpec, S>(self.json, s),
            "fill.mode" => typed::<FillMode, S>(self.json, s),
            "analysis.sampling" => typed::<SamplingSource, S>(self.json, s),
            "analysis.cell" => typed::<(f64, f64, f64), S>(self.json, s),
            "analysis.min_population" => typed::<u32, S>(self.json, s),
            "seed" => typed::<u64, S>(self.json, s),
            _ if self.json.is_number() => typed::<f64, S>(self.json, s),
            _ => self.json.serialize(s),
        }
    }
}

impl Serialize for AxisSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        match self {
            AxisSpec::Field { field, values } => {
                let mut st = s.serialize_struct("AxisSpec", 3)?;
                st.serialize_field("field", field)?;
                let typed: Vec<TypedValue> = values.iter().map(|v| TypedValue { field, json: &v.json }).collect();
                st.serialize_field("values", &typed)?;
                let labels: Vec<&str> = values.iter().map(|v| v.label.as_str()).collect();
                st.serialize_field("labels", &labels)?;
                st.end()
            }
            AxisSpec::Zip(a) => {
                let mut st = s.serialize_struct("AxisSpec", 1)?;
                st.serialize_field("zip", a)?;
                st.end()
            }
        }
    }
}

struct ValuesSeed<'a> {
    field: &'a str,
    one: bool,
}

impl<'de> DeserializeSeed<'de> for ValuesSeed<'_> {
    type Value = Vec<AxisValue>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        typed_values(self.field, d, self.one)
    }
}

struct ZipSeed;

impl<'de> DeserializeSeed<'de> for ZipSeed {
    type Value = Vec<AxisSpec>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        Vec::<AxisSpec>::deserialize(d)
    }
}

const AXIS_KEYS: &[&str] = &["field", "values", "value", "labels", "zip"];

impl<'de> Deserialize<'de> for AxisSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct AxisVisitor;
        impl<'de> Visitor<'de> for AxisVisitor {
            type Value = AxisSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an axis `(field: \"fill.total_mass\", values: [2.0, 4.0])` or a group `(zip: [...])`")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<AxisSpec, A::Error> {
                let mut field: Option<String> = None;
                let mut values: Option<Vec<AxisValue>> = None;
                let mut labels: Option<Vec<String>> = None;
                let mut zip: Option<Vec<AxisSpec>> = None;
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "field" => {
                            let f: String = map.next_value()?;
                            if !AXIS_FIELDS.iter().any(|a| a.0 == f) {
                                return Err(de::Error::custom(unknown_field(&f)));
                            }
                            field = Some(f);
                        }
                        "values" | "value" => {
                            let Some(f) = field.as_deref() else {
                                return Err(de::Error::custom(
                                    "give `field` before `values`, so they can be read as its type",
                                ));
                            };
                            values = Some(map.next_value_seed(ValuesSeed { field: f, one: key == "value" })?);
                        }
                        "labels" => labels = Some(map.next_value()?),
                        "zip" => zip = Some(map.next_value_seed(ZipSeed)?),
                        other => return Err(de::Error::unknown_field(other, AXIS_KEYS)),
                    }
                }
                if let Some(z) = zip {
                    if field.is_some() || values.is_some() {
                        return Err(de::Error::custom("an axis has either `field` and `values` or `zip`, not both"));
                    }
                    return Ok(AxisSpec::Zip(z));
                }
                let field = field.ok_or_else(|| de::Error::missing_field("field"))?;
                let mut values = values.ok_or_else(|| de::Error::missing_field("values"))?;
                if values.is_empty() {
                    return Err(de::Error::custom(format!("axis `{field}` has no values")));
                }
                if let Some(l) = labels {
                    if l.len() != values.len() {
                        return Err(de::Error::custom(format!(
                            "axis `{field}`: {} labels for {} values; give one label per value",
                            l.len(),
                            values.len()
                        )));
                    }
                    for (v, l) in values.iter_mut().zip(l) {
                        v.label = l;
                    }
                }
                Ok(AxisSpec::Field { field, values })
            }
        }
        d.deserialize_struct("AxisSpec", AXIS_KEYS, AxisVisitor)
    }
}

impl AxisSpec {
    /// Number of steps of the axis (a zip group's common length).
    fn len(&self) -> usize {
        match self {
            AxisSpec::Field { values, .. } => values.len(),
            AxisSpec::Zip(a) => a.first().map_or(0, |a| a.len()),
        }
    }

    /// The settings of step `k`.
    fn step(&self, k: usize, out: &mut Vec<(String, AxisValue)>) {
        match self {
            AxisSpec::Field { field, values } => out.push((field.clone(), values[k].clone())),
            AxisSpec::Zip(a) => a.iter().for_each(|a| a.step(k, out)),
        }
    }

    /// Fields of a zip group that disagree in length, as a message.
    fn check(&self) -> Result<(), String> {
        if let AxisSpec::Zip(a) = self {
            let n = self.len();
            if a.is_empty() {
                return Err("a `zip` group holds no axes".into());
            }
            for x in a {
                x.check()?;
                if x.len() != n {
                    return Err(format!(
                        "the axes of a `zip` group need the same number of values ({} and {n})",
                        x.len()
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The base scenario of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum BaseSpec {
    /// A scenario file, relative to the study file.
    File(String),
    /// A scenario written in the study file.
    Inline(Box<Scenario>),
}

/// A block of a study: axes crossed in full factorial, plus extra points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    /// Name in reports.
    pub name: String,
    /// Axes, crossed in full factorial.
    #[serde(default)]
    pub axes: Vec<AxisSpec>,
    /// Extra points: each a list of `(field: .., value: ..)` set on the base alone.
    #[serde(default)]
    pub extra: Vec<Vec<AxisSpec>>,
    /// Replicates of this block's points, in place of the study's `replicates` (seeds
    /// `base.seed + r` as there; a point that several blocks hold runs the largest count).
    #[serde(default)]
    pub replicates: Option<u32>,
}

fn one() -> u32 {
    1
}

/// A study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// Name (the report goes to `reports/NAME/`).
    pub name: String,
    /// What the study is for, printed at the top of its report.
    #[serde(default)]
    pub description: String,
    /// The base scenario.
    pub base: BaseSpec,
    /// Geometric similarity: run every point in a mixer scaled by λ (fill × λ³, speed × λ^(-1/2)).
    #[serde(default)]
    pub similarity: Option<f64>,
    /// Replicates per point (seeds `base.seed + r`).
    #[serde(default = "one")]
    pub replicates: u32,
    /// Blocks of points.
    pub blocks: Vec<BlockSpec>,
}

/// Why a study cannot be used: the file, where, and the fix.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyError {
    /// The study file.
    pub file: PathBuf,
    /// Where: `line L, column C`, or a block and point.
    pub location: String,
    /// What is wrong and how to fix it.
    pub message: String,
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}: {}", self.file.display(), self.location, self.message)
    }
}

impl std::error::Error for StudyError {}

/// One point of a study, resolved.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudyPoint {
    /// Position in the study (0-based; replicates of a setting are consecutive).
    pub index: usize,
    /// Blocks the setting belongs to.
    pub blocks: Vec<String>,
    /// The fields the point sets and their values (the paper's values under similarity).
    pub coords: BTreeMap<String, AxisValue>,
    /// Replicate number (0-based).
    pub replicate: u32,
    /// The complete scenario the point runs.
    pub scenario: Scenario,
    /// Cache key: a hash of the resolved scenario, the STL files it reads and the granmix version.
    pub key: String,
    /// Parcels in the fill [-].
    pub parcels: usize,
    /// Time steps [-].
    pub steps: u64,
    /// Particle-steps [-].
    pub particle_steps: f64,
    /// Estimated wall time on 2 threads of this kind of machine [s].
    pub estimated_seconds: f64,
}

impl StudyPoint {
    /// `field=label` pairs, for tables and logs.
    pub fn label(&self) -> String {
        let mut s: Vec<String> = self.coords.iter().map(|(k, v)| format!("{}={}", short_field(k), v.label)).collect();
        s.push(format!("rep {}", self.replicate + 1));
        s.join(", ")
    }

    /// The setting without the replicate: points of one setting share it.
    pub fn setting(&self) -> String {
        self.coords.iter().map(|(k, v)| format!("{k}={}", v.label)).collect::<Vec<_>>().join("; ")
    }
}

/// The last part of a field path (`fill.total_mass` → `total_mass`).
pub fn short_field(field: &str) -> &str {
    field.rsplit('.').next().unwrap_or(field)
}

/// A study with every point resolved and checked.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Study {
    /// The study file as read.
    pub spec: StudySpec,
    /// The study file.
    pub file: PathBuf,
    /// Path STL files of the scenarios are relative to (the base scenario's file).
    pub scenario_path: PathBuf,
    /// Every point, replicates included.
    pub points: Vec<StudyPoint>,
}

/// Sets `value` at the dotted `field` of `scenario`.
pub fn set_field(scenario: &Scenario, field: &str, value: &serde_json::Value) -> Result<Scenario, String> {
    let mut json = serde_json::to_value(scenario).map_err(|e| e.to_string())?;
    let mut at = &mut json;
    for part in field.split('.') {
        at = at.get_mut(part).ok_or_else(|| unknown_field(field))?;
    }
    *at = value.clone();
    serde_json::from_value(json).map_err(|e| format!("`{field}` = {value}: {e}"))
}

fn scale_schedule(s: &ScheduleSpec, k: f64) -> ScheduleSpec {
    match s {
        ScheduleSpec::Constant(rpm) => ScheduleSpec::Constant(rpm * k),
        ScheduleSpec::Phases { phases, acceleration } => ScheduleSpec::Phases {
            phases: phases.iter().map(|&(rpm, t)| (rpm * k, t)).collect(),
            acceleration: acceleration.map(|a| a * k),
        },
        ScheduleSpec::ThreePhase { time_scale } => ScheduleSpec::Phases {
            phases: vec![
                (400.0 * k, 20.0 * time_scale),
                (100.0 * k, 20.0 * time_scale),
                (400.0 * k, 20.0 * time_scale),
            ],
            acceleration: None,
        },
    }
}

/// Applies geometric similarity λ to a scenario: generated parts × λ, fill mass × λ³, every
/// stirrer speed × λ^(-1/2) (Froude number kept).
pub fn apply_similarity(mut s: Scenario, lambda: f64) -> Scenario {
    let k = lambda.powf(-0.5);
    s.mixer.scale *= lambda;
    s.fill.total_mass *= lambda.powi(3);
    s.schedule = scale_schedule(&s.schedule, k);
    s.phases.discharge_rpm = s.phases.discharge_rpm.map(|r| r * k);
    s
}

/// The version a cache key is made with: the package version and the engine's
/// [`PHYSICS_REVISION`](crate::sim::PHYSICS_REVISION), so that a change of results invalidates
/// the cached runs.
pub fn cache_version() -> String {
    format!("{}+physics.{}", env!("CARGO_PKG_VERSION"), crate::sim::PHYSICS_REVISION)
}

/// The cache key of a resolved scenario: SHA-256 over the granmix version, the scenario (its
/// name and its analysis left out: they do not change what is simulated), the contents of the
/// STL files and the positions file it reads and the triangles of the generated parts it uses.
pub fn cache_key(scenario: &Scenario, scenario_path: &Path, version: &str) -> String {
    let mut s = scenario.clone();
    s.name = String::new();
    // How a run is scored does not change what it simulates: a change of the analysis re-analyses
    // the cached run (`cargo xtask sweep`) instead of running it again.
    s.analysis = crate::scenario::AnalysisSpec::default();
    let mut h = Sha256::new();
    h.update(version.as_bytes());
    h.update([0]);
    h.update(serde_json::to_string(&s).unwrap_or_default().as_bytes());
    let dir = scenario_path.parent().unwrap_or(Path::new("."));
    for part in s.mixer.vessel.iter().chain(&s.mixer.fixed).chain([&s.mixer.stirrer]) {
        match part {
            PartSpec::Stl { file, .. } => {
                h.update([1]);
                h.update(std::fs::read(dir.join(file)).unwrap_or_default());
            }
            // A generated part's triangles, so that a change of the generator is a new key.
            PartSpec::Generated(g) => {
                h.update([2]);
                let mesh = g.mesh();
                for v in &mesh.vertices {
                    for c in v.to_array() {
                        h.update(c.to_bits().to_le_bytes());
                    }
                }
                for t in &mesh.triangles {
                    for i in t {
                        h.update(i.to_le_bytes());
                    }
                }
            }
        }
    }
    if let crate::scenario::FillMode::Positions { file, .. } = &s.fill.mode {
        h.update([3]);
        h.update(std::fs::read(dir.join(file)).unwrap_or_default());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect::<String>()[..16].to_string()
}

impl Study {
    /// Reads, resolves and checks the study file at `path`: every point's scenario is planned
    /// (validated) before anything runs.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|e| StudyError {
            file: path.into(),
            location: "file".into(),
            message: format!("cannot read it ({e}); check the path"),
        })?;
        Self::parse(&text, path)
    }

    /// Parses and resolves study text as the contents of `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Study, StudyError> {
        let spec: StudySpec = crate::io::documents::parse_ron(text, path).map_err(|e| StudyError {
            file: path.into(),
            location: e.at.map_or("file".into(), |(line, col)| format!("line {line}, column {col}")),
            message: format!("{}; see docs/study.md for the study file's fields", e.reason),
        })?;
        Self::resolve(spec, path)
    }

    /// Resolves a study already read.
    pub fn resolve(spec: StudySpec, path: &Path) -> Result<Study, StudyError> {
        let err =
            |location: &str, message: String| StudyError { file: path.into(), location: location.into(), message };
        let dir = path.parent().unwrap_or(Path::new("."));
        let (base, scenario_path) = match &spec.base {
            BaseSpec::File(f) => {
                let p = dir.join(f);
                let s = Scenario::load(&p).map_err(|e| err("base", e.to_string()))?;
                (s, p)
            }
            BaseSpec::Inline(s) => ((**s).clone(), path.to_path_buf()),
        };
        if spec.replicates == 0 || spec.replicates > 100 {
            return Err(err("replicates", format!("{} must lie between 1 and 100", spec.replicates)));
        }
        if let Some(l) = spec.similarity {
            if !(l.is_finite() && (0.2..=5.0).contains(&l)) {
                return Err(err(
                    "similarity",
                    format!("{l} must be a length scale between 0.2 and 5 (1 = the paper's mixer)"),
                ));
            }
        }
        if spec.blocks.is_empty() {
            return Err(err("blocks", "the study has no blocks; give at least one `(name: .., axes: [..])`".into()));
        }
        if spec.name.is_empty() || !spec.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
            return Err(err(
                "name",
                format!("`{}`: use letters, digits, `_` and `-` (it names the report folder)", spec.name),
            ));
        }
        let version = &cache_version();
        // Settings in order of first appearance; one setting may come from several blocks.
        let mut settings: Vec<(Vec<String>, Setting)> = Vec::new();
        // Replicates of each setting: the largest count of the blocks that hold it.
        let mut setting_replicates: Vec<u32> = Vec::new();
        for (b, block) in spec.blocks.iter().enumerate() {
            let at = format!("blocks[{b}] ({})", block.name);
            let block_replicates = block.replicates.unwrap_or(spec.replicates);
            if block_replicates == 0 || block_replicates > 100 {
                return Err(err(
                    &format!("{at}: replicates"),
                    format!("{block_replicates} must lie between 1 and 100"),
                ));
            }
            for a in &block.axes {
                a.check().map_err(|m| err(&at, m))?;
            }
            let mut combos: Vec<Setting> = Vec::new();
            if !block.axes.is_empty() {
                combos.push(Vec::new());
                for a in &block.axes {
                    let mut next = Vec::new();
                    for c in &combos {
                        for k in 0..a.len() {
                            let mut c = c.clone();
                            a.step(k, &mut c);
                            next.push(c);
                        }
                    }
                    combos = next;
                }
            }
            for e in &block.extra {
                let mut c = Vec::new();
                for a in e {
                    a.check().map_err(|m| err(&at, m))?;
                    a.step(0, &mut c);
                }
                combos.push(c);
            }
            if combos.is_empty() {
                return Err(err(&at, "the block has no axes and no extra points".into()));
            }
            for c in combos {
                let mut fields: Vec<&str> = c.iter().map(|(f, _)| f.as_str()).collect();
                fields.sort_unstable();
                if let Some(w) = fields.windows(2).find(|w| w[0] == w[1]) {
                    return Err(err(&at, format!("`{}` is set twice in one point", w[0])));
                }
                match settings.iter().position(|(_, s)| *s == c) {
                    Some(k) => {
                        if !settings[k].0.contains(&block.name) {
                            settings[k].0.push(block.name.clone());
                        }
                        setting_replicates[k] = setting_replicates[k].max(block_replicates);
                    }
                    None => {
                        settings.push((vec![block.name.clone()], c));
                        setting_replicates.push(block_replicates);
                    }
                }
            }
        }
        let mut points = Vec::new();
        for ((blocks, setting), replicates) in settings.into_iter().zip(setting_replicates) {
            let mut scenario = base.clone();
            for (field, value) in &setting {
                scenario = set_field(&scenario, field, &value.json)
                    .map_err(|m| err(&format!("block {}: {field}", blocks.join(", ")), m))?;
            }
            if let Some(l) = spec.similarity {
                scenario = apply_similarity(scenario, l);
            }
            let coords: BTreeMap<String, AxisValue> = setting.into_iter().collect();
            if coords.contains_key("seed") && replicates > 1 {
                return Err(err(
                    "replicates",
                    format!(
                        "block {} sets `seed`, so its {replicates} replicates would all be one run; use `replicates: 1` with a \
                         seed axis, or leave the seed to the replicates",
                        blocks.join(", "),
                    ),
                ));
            }
            for r in 0..replicates {
                let mut s = scenario.clone();
                if !coords.contains_key("seed") {
                    s.seed = base.seed + r as u64;
                }
                let key = cache_key(&s, &scenario_path, version);
                s.name = format!("{}-{key}", spec.name);
                let index = points.len();
                let plan = s.plan(&scenario_path).map_err(|e: ScenarioError| {
                    let label: Vec<String> = coords.iter().map(|(k, v)| format!("{k} = {}", v.label)).collect();
                    err(&format!("point {index} ({})", label.join(", ")), format!("{}: {}", e.location, e.message))
                })?;
                points.push(StudyPoint {
                    index,
                    blocks: blocks.clone(),
                    coords: coords.clone(),
                    replicate: r,
                    key,
                    parcels: plan.particles.0 + plan.particles.1,
                    steps: plan.steps,
                    particle_steps: plan.particle_steps,
                    estimated_seconds: plan.estimated_seconds(),
                    scenario: s,
                });
            }
        }
        Ok(Study { spec, file: path.to_path_buf(), scenario_path, points })
    }

    /// Estimated wall time of all points on 2 threads [s].
    pub fn estimated_seconds(&self) -> f64 {
        self.points.iter().map(|p| p.estimated_seconds).sum()
    }
}

/// What became of one point.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub enum PointStatus {
    /// Finished; its summary.
    Done(Box<RunSummary>),
    /// Failed with this error.
    Failed(String),
    /// Not run (yet).
    Missing,
}

/// A point and its result.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointResult {
    /// The point.
    pub point: StudyPoint,
    /// Its result.
    pub status: PointStatus,
    /// Whether it was taken from the cache instead of run by this sweep.
    pub cached: bool,
    /// Whether this sweep ran it from the settled bed of another point with the same fill
    /// (`docs/study.md`, "Points that share their fill").
    #[serde(default)]
    pub shared_fill: bool,
}

impl PointResult {
    /// The summary, when the point finished.
    pub fn summary(&self) -> Option<&RunSummary> {
        match &self.status {
            PointStatus::Done(s) => Some(s),
            _ => None,
        }
    }
}
