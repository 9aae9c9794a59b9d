//! Per-material properties and the per-material-pair table built from them once.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Index of a material in a [`PairTable`] (particles and walls share one numbering).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, Default)]
pub struct MaterialId(pub u16);

/// Bulk elastic properties of one solid material (a powder's particles or a wall).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Young's modulus `E` [Pa].
    pub youngs_modulus: f64,
    /// Poisson's ratio `ν` [-].
    pub poisson_ratio: f64,
    /// True (particle) density `ρ` [kg/m³]; unused for walls.
    pub density: f64,
}

impl Material {
    /// Shear modulus `G = E / (2 (1 + ν))` [Pa].
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// Interaction coefficients of one material pair, as a user states them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interaction {
    /// Coefficient of restitution `e` [-], `0.05 < e <= 1`.
    pub restitution: f64,
    /// Coefficient of sliding (Coulomb) friction `μ` [-].
    pub friction: f64,
    /// Coefficient of rolling friction `μ_r` [-] (EPSD2).
    pub rolling_friction: f64,
    /// Cohesion energy density `k_c` [J/m³] (SJKR).
    pub cohesion_energy_density: f64,
}

impl Interaction {
    /// The first coefficient outside its range, as `(field, value, allowed range in words)`.
    pub fn invalid_field(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(self.restitution > 0.05 && self.restitution <= 1.0) {
            return Some(("restitution", self.restitution, "above 0.05 and at most 1"));
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return Some(("friction", self.friction, "a finite value of at least 0"));
        }
        if !(self.rolling_friction >= 0.0 && self.rolling_friction.is_finite()) {
            return Some(("rolling_friction", self.rolling_friction, "a finite value of at least 0"));
        }
        if !(self.cohesion_energy_density >= 0.0 && self.cohesion_energy_density.is_finite()) {
            return Some((
                "cohesion_energy_density",
                self.cohesion_energy_density,
                "a finite value of at least 0 J/m³",
            ));
        }
        None
    }
}

impl Material {
    /// The first property outside its physical range, as `(field, value, allowed range in words)`.
    pub fn invalid_field(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(self.youngs_modulus > 0.0 && self.youngs_modulus.is_finite()) {
            return Some(("youngs_modulus", self.youngs_modulus, "a finite value above 0 Pa"));
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return Some(("poisson_ratio", self.poisson_ratio, "between -1 and 0.5 (exclusive)"));
        }
        if !(self.density > 0.0 && self.density.is_finite()) {
            return Some(("density", self.density, "a finite value above 0 kg/m³"));
        }
        None
    }
}

/// Derived, ready-to-use parameters of one material pair. Built once by [`PairTableBuilder`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairParams {
    /// Effective Young's modulus `E* = [(1-νi²)/Ei + (1-νj²)/Ej]⁻¹` [Pa].
    pub effective_youngs_modulus: f64,
    /// Effective shear modulus `G* = [2(2-νi)(1+νi)/Ei + 2(2-νj)(1+νj)/Ej]⁻¹` [Pa].
    pub effective_shear_modulus: f64,
    /// Damping ratio `β = ln e / sqrt(ln² e + π²)` [-] (≤ 0).
    pub damping_ratio: f64,
    /// `-2 sqrt(5/6) β` [-] (≥ 0), the prefactor of the Hertz dashpot coefficient.
    pub damping_prefactor: f64,
    /// `sqrt(St / Sn) = sqrt(4 G* / E*)` [-]: the tangential dashpot coefficient is `γn` times this.
    pub tangential_damping_ratio: f64,
    /// Interaction coefficients as given.
    pub interaction: Interaction,
}

impl PairParams {
    /// The coefficients the slot models read.
    #[inline(always)]
    pub fn coefficients(&self) -> PairCoefficients {
        PairCoefficients {
            effective_youngs_modulus: self.effective_youngs_modulus,
            effective_shear_modulus: self.effective_shear_modulus,
            damping_prefactor: self.damping_prefactor,
            tangential_damping_ratio: self.tangential_damping_ratio,
            friction: self.interaction.friction,
            rolling_friction: self.interaction.rolling_friction,
            cohesion_energy_density: self.interaction.cohesion_energy_density,
        }
    }
}

/// The coefficients of a material pair that the slot models read, on lanes ([`crate::lane`]):
/// one [`PairParams`]'s ([`PairParams::coefficients`]), or one pair's per lane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairCoefficients<L = f64> {
    /// `E*` [Pa].
    pub effective_youngs_modulus: L,
    /// `G*` [Pa].
    pub effective_shear_modulus: L,
    /// `-2 sqrt(5/6) β` [-].
    pub damping_prefactor: L,
    /// `sqrt(4 G*/E*)` [-].
    pub tangential_damping_ratio: L,
    /// Friction coefficient `μ` [-].
    pub friction: L,
    /// Rolling friction coefficient `μ_r` [-].
    pub rolling_friction: L,
    /// Cohesion energy density `k_c` [J/m³].
    pub cohesion_energy_density: L,
}

/// Why a material table could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum MaterialError {
    /// A material property is outside its physical range.
    Material {
        /// Index of the material.
        material: usize,
        /// Field name.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// Allowed range, in words.
        allowed: &'static str,
    },
    /// An interaction coefficient is outside its range.
    Interaction {
        /// The pair.
        pair: (usize, usize),
        /// Field name.
        field: &'static str,
        /// Offending value.
        value: f64,
        /// Allowed range, in words.
        allowed: &'static str,
    },
    /// A pair was given no interaction coefficients.
    MissingPair((usize, usize)),
}

impl fmt::Display for MaterialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MaterialError::Material { material, field, value, allowed } => {
                write!(f, "material {material}: `{field}` = {value} is invalid; it must be {allowed}")
            }
            MaterialError::Interaction { pair, field, value, allowed } => write!(
                f,
                "material pair ({}, {}): `{field}` = {value} is invalid; it must be {allowed}",
                pair.0, pair.1
            ),
            MaterialError::MissingPair(pair) => write!(
                f,
                "material pair ({}, {}) has no interaction coefficients; give them with `pair` or `all_pairs`",
                pair.0, pair.1
            ),
        }
    }
}

impl std::error::Error for MaterialError {}

/// Symmetric table of [`PairParams`] indexed by two [`MaterialId`]s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairTable {
    materials: Vec<Material>,
    entries: Vec<PairParams>,
}

impl PairTable {
    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }

    /// `true` if the table holds no material.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    /// The materials, in id order.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// Parameters of the pair `(a, b)` (symmetric).
    #[inline(always)]
    pub fn get(&self, a: MaterialId, b: MaterialId) -> &PairParams {
        &self.entries[a.0 as usize * self.materials.len() + b.0 as usize]
    }
}

/// Builds a [`PairTable`]: materials first, then interaction coefficients per pair.
#[derive(Debug, Clone)]
pub struct PairTableBuilder {
    materials: Vec<Material>,
    pairs: Vec<Option<Interaction>>,
}

impl PairTableBuilder {
    /// Starts a table over the given materials (their position is their [`MaterialId`]).
    pub fn new(materials: Vec<Material>) -> Self {
        let n = materials.len();
        Self { materials, pairs: vec![None; n * n] }
    }

    /// Sets the same interaction for every pair.
    pub fn all_pairs(mut self, interaction: Interaction) -> Self {
        self.pairs.iter_mut().for_each(|p| *p = Some(interaction));
        self
    }

    /// Sets the interaction of the pair `(a, b)` and `(b, a)`.
    pub fn pair(mut self, a: MaterialId, b: MaterialId, interaction: Interaction) -> Self {
        let n = self.materials.len();
        self.pairs[a.0 as usize * n + b.0 as usize] = Some(interaction);
        self.pairs[b.0 as usize * n + a.0 as usize] = Some(interaction);
        self
    }

    /// Validates every value and derives the pair parameters.
    pub fn build(self) -> Result<PairTable, MaterialError> {
        let n = self.materials.len();
        for (k, m) in self.materials.iter().enumerate() {
            if let Some((field, value, allowed)) = m.invalid_field() {
                return Err(MaterialError::Material { material: k, field, value, allowed });
            }
        }
        let mut entries = Vec::with_capacity(n * n);
        for a in 0..n {
            for b in 0..n {
                let it = self.pairs[a * n + b].ok_or(MaterialError::MissingPair((a, b)))?;
                if let Some((field, value, allowed)) = it.invalid_field() {
                    return Err(MaterialError::Interaction { pair: (a, b), field, value, allowed });
                }
                entries.push(derive_pair(&self.materials[a], &self.materials[b], it));
            }
        }
        Ok(PairTable { materials: self.materials, entries })
    }
}

/// Applies the mixing rules of LIGGGHTS `global_properties.cpp` (see `docs/physics.md` §1).
fn derive_pair(a: &Material, b: &Material, it: Interaction) -> PairParams {
    let e_star = 1.0
        / ((1.0 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus
            + (1.0 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
    let g_star = 1.0
        / (2.0 * (2.0 - a.poisson_ratio) * (1.0 + a.poisson_ratio) / a.youngs_modulus
            + 2.0 * (2.0 - b.poisson_ratio) * (1.0 + b.poisson_ratio) / b.youngs_modulus);
    let damping_ratio = damping_ratio_from_restitution(it.restitution);
    PairParams {
        effective_youngs_modulus: e_star,
        effective_shear_modulus: g_star,
        damping_ratio,
        damping_prefactor: -2.0 * (5.0f64 / 6.0).sqrt() * damping_ratio,
        tangential_damping_ratio: (4.0 * g_star / e_star).sqrt(),
        interaction: it,
    }
}

/// `β = ln e / sqrt(ln² e + π²)`; `β = 0` for `e = 1`.
pub(crate) fn damping_ratio_from_restitution(e: f64) -> f64 {
    let l = e.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat() -> Material {
        Material { youngs_modulus: 2.6e7, poisson_ratio: 0.3, density: 1536.0 }
    }
    fn inter(e: f64) -> Interaction {
        Interaction { restitution: e, friction: 0.5, rolling_friction: 0.1, cohesion_energy_density: 0.0 }
    }

    #[test]
    fn equal_materials_give_textbook_effective_moduli() {
        let t = PairTableBuilder::new(vec![mat()]).all_pairs(inter(0.5)).build().unwrap();
        let p = t.get(MaterialId(0), MaterialId(0));
        let e = 2.6e7;
        assert!((p.effective_youngs_modulus - e / (2.0 * (1.0 - 0.09))).abs() < 1e-6);
        assert!((p.effective_shear_modulus - e / (4.0 * 1.7 * 1.3)).abs() < 1e-6);
        // β for e = 0.5: ln 0.5 / sqrt(ln² 0.5 + π²)
        assert!((p.damping_ratio + 0.215_453_762).abs() < 1e-9);
    }

    #[test]
    fn restitution_of_one_has_no_damping() {
        assert_eq!(damping_ratio_from_restitution(1.0), 0.0);
    }

    #[test]
    fn invalid_values_are_named() {
        let err = PairTableBuilder::new(vec![mat()]).all_pairs(inter(0.01)).build().unwrap_err();
        assert!(err.to_string().contains("restitution"), "{err}");
        let mut m = mat();
        m.density = -1.0;
        let err = PairTableBuilder::new(vec![m]).all_pairs(inter(0.5)).build().unwrap_err();
        assert!(err.to_string().contains("density"), "{err}");
        let err = PairTableBuilder::new(vec![mat(), mat()])
            .pair(MaterialId(0), MaterialId(0), inter(0.5))
            .build()
            .unwrap_err();
        assert_eq!(err, MaterialError::MissingPair((0, 1)));
    }

    #[test]
    fn pair_entries_are_symmetric() {
        let mut soft = mat();
        soft.youngs_modulus = 1e6;
        let t = PairTableBuilder::new(vec![mat(), soft])
            .all_pairs(inter(0.5))
            .pair(MaterialId(0), MaterialId(1), inter(0.3))
            .build()
            .unwrap();
        assert_eq!(t.get(MaterialId(0), MaterialId(1)), t.get(MaterialId(1), MaterialId(0)));
        assert_eq!(t.get(MaterialId(1), MaterialId(0)).interaction.restitution, 0.3);
    }
}
