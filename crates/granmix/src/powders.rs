//! The study's powders as presets (its Tables 1–3), the rule for the lactose–API pair, and
//! coarse graining after Bierwisch et al. (2009).
//!
//! Every value is a public field and can be overridden. Values the paper does not give are
//! marked "not in the paper" with the choice made here.

use granmix_contact::{Interaction, Material};

/// How cohesion is scaled when particles are coarse grained by a factor `s`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CohesionScaling {
    /// Keep `k_c` (the default): cohesive stress and bulk strength are invariant; the cohesive
    /// force of a pair grows as `s²` (Bierwisch et al. 2009; Thakur et al. 2016).
    #[default]
    StressPreserving,
    /// `k_c' = s k_c`: the granular Bond number of a single parcel is invariant, but dense regions
    /// become about `s` times too strong.
    BondPreserving,
}

/// A powder as the study characterised it, before coarse graining.
#[derive(Debug, Clone, PartialEq)]
pub struct Powder {
    /// Name.
    pub name: &'static str,
    /// Volume-moment mean diameter D\[4,3\] of the real particles [m] (Table 2).
    pub diameter: f64,
    /// True (pycnometer) density [kg/m³] (Table 2).
    pub true_density: f64,
    /// Bulk density [kg/m³] (Table 2).
    pub bulk_density: f64,
    /// Young's modulus [Pa] (Table 3, softened for DEM).
    pub youngs_modulus: f64,
    /// Poisson's ratio [-] (Table 3).
    pub poisson_ratio: f64,
    /// Interaction with itself (Table 3, particle–particle).
    pub self_interaction: Interaction,
    /// Interaction with the stainless-steel walls (Table 3, particle–wall).
    pub wall_interaction: Interaction,
}

impl Powder {
    /// SpheroLac 100 (free-flowing lactose, the excipient).
    pub fn spherolac_100() -> Self {
        Self {
            name: "SpheroLac 100",
            diameter: 115e-6,
            true_density: 1536.1,
            bulk_density: 758.0,
            youngs_modulus: 0.026e9,
            poisson_ratio: 0.3,
            self_interaction: Interaction {
                restitution: 0.17,
                friction: 0.6,
                rolling_friction: 0.2,
                cohesion_energy_density: 4000.0,
            },
            wall_interaction: Interaction {
                restitution: 0.17,
                friction: 0.4,
                rolling_friction: 0.15,
                cohesion_energy_density: 4000.0,
            },
        }
    }

    /// Ascorbic acid (vitamin C, the cohesive API).
    pub fn ascorbic_acid() -> Self {
        Self {
            name: "ascorbic acid",
            diameter: 42e-6,
            true_density: 1693.6,
            bulk_density: 523.0,
            youngs_modulus: 0.026e9,
            poisson_ratio: 0.3,
            self_interaction: Interaction {
                restitution: 0.2,
                friction: 0.473,
                rolling_friction: 0.14,
                cohesion_energy_density: 200_000.0,
            },
            wall_interaction: Interaction {
                restitution: 0.2,
                friction: 0.368,
                rolling_friction: 0.12,
                cohesion_energy_density: 200_000.0,
            },
        }
    }

    /// The elastic material of the particles.
    pub fn material(&self) -> Material {
        Material { youngs_modulus: self.youngs_modulus, poisson_ratio: self.poisson_ratio, density: self.true_density }
    }

    /// Radius of a coarse-grained parcel, `s · d / 2` [m].
    pub fn parcel_radius(&self, scale: f64) -> f64 {
        0.5 * self.diameter * scale
    }

    /// Mass of one parcel [kg].
    pub fn parcel_mass(&self, scale: f64) -> f64 {
        self.true_density * 4.0 / 3.0 * std::f64::consts::PI * self.parcel_radius(scale).powi(3)
    }

    /// Number of parcels that make up `mass` [kg] (rounded to the nearest, at least 1 for a
    /// positive mass).
    pub fn parcels_for_mass(&self, mass: f64, scale: f64) -> usize {
        let n = (mass / self.parcel_mass(scale)).round() as usize;
        if mass > 0.0 {
            n.max(1)
        } else {
            0
        }
    }

    /// The powder coarse grained by `scale` (Bierwisch et al. 2009): the same density, elastic
    /// constants, restitution and friction; `k_c` scaled by `cohesion`.
    pub fn coarse_grained(&self, scale: f64, cohesion: CohesionScaling) -> Powder {
        let k = match cohesion {
            CohesionScaling::StressPreserving => 1.0,
            CohesionScaling::BondPreserving => scale,
        };
        let scale_kc = |i: Interaction| Interaction { cohesion_energy_density: i.cohesion_energy_density * k, ..i };
        Powder {
            diameter: self.diameter * scale,
            self_interaction: scale_kc(self.self_interaction),
            wall_interaction: scale_kc(self.wall_interaction),
            ..self.clone()
        }
    }
}

/// The pair rule between two powders (not in the paper): restitution, sliding and rolling
/// friction are the arithmetic means of the two self-interactions; the cohesion energy density is
/// their geometric mean, the combining rule of surface energies (Berthelot).
pub fn mixed_interaction(a: &Interaction, b: &Interaction) -> Interaction {
    Interaction {
        restitution: 0.5 * (a.restitution + b.restitution),
        friction: 0.5 * (a.friction + b.friction),
        rolling_friction: 0.5 * (a.rolling_friction + b.rolling_friction),
        cohesion_energy_density: (a.cohesion_energy_density * b.cohesion_energy_density).sqrt(),
    }
}

/// Stainless steel for chamber and tools. Not in the paper (its values come "from literature"):
/// granmix softens the wall like the powders (E = 26 MPa, ν = 0.3), as the reference LIGGGHTS
/// cases do, so that the wall contact is as soft as a particle contact; override for a stiff wall.
pub fn stainless_steel() -> Material {
    Material { youngs_modulus: 0.026e9, poisson_ratio: 0.3, density: 7900.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use granmix_contact::timestep::rayleigh_time;

    #[test]
    fn coarse_grained_sizes_are_the_papers_table_3() {
        let lac = Powder::spherolac_100().coarse_grained(6.0, CohesionScaling::StressPreserving);
        let api = Powder::ascorbic_acid().coarse_grained(6.0, CohesionScaling::StressPreserving);
        assert!((lac.diameter - 690e-6).abs() < 1e-12);
        // Table 3 gives 253.2 µm for 6 × 42 µm = 252 µm (0.5 % apart).
        assert!((api.diameter - 253.2e-6).abs() / 253.2e-6 < 0.005);
        assert_eq!(api.self_interaction.cohesion_energy_density, 200_000.0);
        let bond = Powder::ascorbic_acid().coarse_grained(6.0, CohesionScaling::BondPreserving);
        assert_eq!(bond.self_interaction.cohesion_energy_density, 1_200_000.0);
    }

    #[test]
    fn particle_counts_and_time_step_follow_from_the_tables() {
        let lac = Powder::spherolac_100();
        let api = Powder::ascorbic_acid();
        // 1980 g of lactose and 20 g of API at s = 6 (Table 3's fill).
        let n_lac = lac.parcels_for_mass(1.980, 6.0);
        let n_api = api.parcels_for_mass(0.020, 6.0);
        assert!((n_lac as f64 / 7.494e6 - 1.0).abs() < 1e-3, "{n_lac}");
        assert!((n_api as f64 / 1.4094e6 - 1.0).abs() < 1e-3, "{n_api}");
        // Rayleigh time of the API parcel and the 20 % step.
        let m = api.coarse_grained(6.0, CohesionScaling::StressPreserving);
        let mut mat = m.material();
        mat.density = m.true_density;
        let tr = rayleigh_time(m.diameter / 2.0, &mat);
        assert!((tr - 5.59e-6).abs() / 5.59e-6 < 0.01, "{tr}");
    }

    #[test]
    fn mixed_pair_rule() {
        let m = mixed_interaction(&Powder::spherolac_100().self_interaction, &Powder::ascorbic_acid().self_interaction);
        assert!((m.restitution - 0.185).abs() < 1e-12);
        assert!((m.cohesion_energy_density - (4000.0f64 * 200_000.0).sqrt()).abs() < 1e-9);
    }
}
