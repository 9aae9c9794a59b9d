//! The library of candidate unmodelled effects: each a physical extension of the engine set by
//! scenario fields, with one magnitude whose neutral value is the base model.

use serde::{Deserialize, Serialize};

/// One candidate effect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Short name (`cohesion`, `air_drag`, …).
    pub name: String,
    /// What it stands for, for the report.
    pub effect: String,
    /// Scenario fields its magnitude sets (all to the same value).
    pub fields: Vec<String>,
    /// The magnitude of the base model (0 for an added effect, 1 for a factor).
    pub neutral: f64,
    /// Magnitudes the library runs besides the neutral one, away from it; the diagnosis fits
    /// within the range they span with the neutral one.
    pub levels: Vec<f64>,
    /// `true`: the field is set to the model's own value times the magnitude (a factor);
    /// `false`: to the magnitude itself.
    pub relative: bool,
    /// Unit or meaning of the magnitude.
    pub unit: String,
}

impl Candidate {
    fn new(
        name: &str,
        effect: &str,
        fields: &[&str],
        neutral: f64,
        levels: &[f64],
        relative: bool,
        unit: &str,
    ) -> Self {
        Self {
            name: name.into(),
            effect: effect.into(),
            fields: fields.iter().map(|f| f.to_string()).collect(),
            neutral,
            levels: levels.to_vec(),
            relative,
            unit: unit.into(),
        }
    }

    /// The magnitudes the library runs, the neutral one first.
    pub fn all_levels(&self) -> Vec<f64> {
        std::iter::once(self.neutral).chain(self.levels.iter().copied()).collect()
    }

    /// The magnitude farthest from the neutral one that the library covers.
    pub fn max_level(&self) -> f64 {
        self.levels.last().copied().unwrap_or(self.neutral)
    }

    /// The value set into the scenario for magnitude `m`, given the model's own value.
    pub fn value(&self, m: f64, model_value: f64) -> f64 {
        if self.relative {
            model_value * m
        } else {
            m
        }
    }
}

/// The built-in library, in the order of `docs/gap.md`.
pub fn library() -> Vec<Candidate> {
    vec![
        Candidate::new(
            "size_distribution",
            "size distribution of the API (log-normal width σ_ln of the real diameter): size segregation and packing of the fines; the excipient keeps one size, since at s = 60 its parcels (6.9 mm) could not spread without jamming the 12 mm blade gap",
            &["materials.api.size_spread"],
            0.0,
            &[0.2, 0.4],
            false,
            "σ_ln",
        ),
        Candidate::new(
            "cohesion",
            "stronger particle–particle cohesion (humidity, liquid bridges): factor on every k_c",
            &["materials.cohesion_factor"],
            1.0,
            &[2.0, 4.0],
            true,
            "× k_c",
        ),
        Candidate::new(
            "wall_adhesion",
            "particle–wall and blade adhesion (residue that stays unmixed): factor on the particle–wall k_c",
            &["materials.wall_cohesion_factor"],
            1.0,
            &[4.0, 10.0],
            true,
            "× k_c,wall",
        ),
        Candidate::new(
            "rolling_resistance",
            "rolling resistance of non-spherical particles: factor on every rolling friction coefficient",
            &["materials.rolling_friction_factor"],
            1.0,
            &[2.0, 4.0],
            true,
            "× μ_r",
        ),
        Candidate::new(
            "air_drag",
            "interstitial-air drag on the powders (Stokes drag of the real particles against the air the bed carries)",
            &["materials.air_drag"],
            0.0,
            &[1.0, 3.0],
            false,
            "× Stokes drag",
        ),
        Candidate::new(
            "coarse_graining",
            "coarse-graining level: the real powder is finer than the model's parcels (factor on s)",
            &["fill.coarse_graining"],
            1.0,
            &[0.8, 0.65],
            true,
            "× s",
        ),
    ]
}

/// The candidates named in `names` (all when empty; none for `["none"]`, which answers only
/// where the gap lies), in library order; an unknown name is an error that lists the known ones.
pub fn select(names: &[String]) -> crate::Result<Vec<Candidate>> {
    let all = library();
    if names.is_empty() {
        return Ok(all);
    }
    if names.len() == 1 && names[0] == "none" {
        return Ok(Vec::new());
    }
    for n in names {
        if !all.iter().any(|c| &c.name == n) {
            let known: Vec<&str> = all.iter().map(|c| c.name.as_str()).collect();
            return Err(crate::Error::run(format!("no candidate effect `{n}`; the library has: {}", known.join(", "))));
        }
    }
    Ok(all.into_iter().filter(|c| names.contains(&c.name)).collect())
}
