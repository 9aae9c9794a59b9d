//! Parcel sizes from a truncated log-normal distribution: the real particle diameter `d` of a
//! powder has `ln d ~ N(ln d_med, σ²)`, cut at `|ln d − ln d_med| ≤ 2σ`; parcels are coarse-grained
//! copies, so a parcel's diameter is `s` times a sampled real diameter and the distribution is the
//! same in parcel units.
//!
//! The median is chosen so that the number-mean diameter of the truncated distribution equals the
//! powder's diameter. Each parcel's diameter is a pure function of the scenario seed, the species
//! and the parcel's index within its species (a counter-based stream), so a run, a resumed run and
//! the plan that counted the parcels see the same sizes, whatever the thread count.
//!
//! How it works: the moments `E[d^k] = d_med^k E[exp(kσZ) | |Z| ≤ 2]` are integrated numerically
//! (composite Simpson over the standard normal density); a sample is a Box–Muller normal draw,
//! redrawn while it lies outside ±2 (4.6 % of draws).

use std::f64::consts::{PI, TAU};

/// Largest accepted `σ_ln` [-]: the truncated range spans `exp(4σ)` = 16.4 in diameter at 0.7,
/// and the time step (set by the smallest parcel) falls to `exp(-2σ)` ≈ 0.25 of the median's.
pub const MAX_SIZE_SPREAD: f64 = 0.7;

/// Truncation of the normal in `ln d`, in standard deviations.
pub const TRUNCATION: f64 = 2.0;

/// The diameters of one species' parcels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SizeDistribution {
    /// Number-mean diameter [m].
    pub mean: f64,
    /// Standard deviation of `ln d` [-] (0: every parcel has the mean diameter).
    pub sigma: f64,
    /// Median diameter of the untruncated log-normal [m].
    pub median: f64,
}

impl SizeDistribution {
    /// The distribution with number-mean diameter `mean` [m] and width `sigma` [-].
    pub fn new(mean: f64, sigma: f64) -> Self {
        let median = if sigma == 0.0 { mean } else { mean / truncated_exp_moment(sigma) };
        Self { mean, sigma, median }
    }

    /// Smallest possible diameter [m] (the lower truncation bound).
    pub fn min(&self) -> f64 {
        if self.sigma == 0.0 {
            self.mean
        } else {
            self.median * (-TRUNCATION * self.sigma).exp()
        }
    }

    /// Largest possible diameter [m] (the upper truncation bound).
    pub fn max(&self) -> f64 {
        if self.sigma == 0.0 {
            self.mean
        } else {
            self.median * (TRUNCATION * self.sigma).exp()
        }
    }

    /// The moment `E[d^k]` [m^k].
    pub fn moment(&self, k: i32) -> f64 {
        if self.sigma == 0.0 {
            return self.mean.powi(k);
        }
        self.median.powi(k) * truncated_exp_moment(f64::from(k) * self.sigma)
    }

    /// Mean and coefficient of variation of the mass of a sphere of density `density` [kg/m³]
    /// drawn from the distribution: `(E[m] [kg], cv [-])`.
    pub fn mass_stats(&self, density: f64) -> (f64, f64) {
        let c = density * PI / 6.0;
        let (m3, m6) = (self.moment(3), self.moment(6));
        let mean = c * m3;
        let cv = ((m6 / (m3 * m3)) - 1.0).max(0.0).sqrt();
        (mean, cv)
    }

    /// Diameter of parcel `index` of species `stream` in a run seeded with `seed` [m]. No random
    /// number is drawn for `σ = 0`.
    pub fn diameter(&self, seed: u64, stream: u64, index: u64) -> f64 {
        if self.sigma == 0.0 {
            return self.mean;
        }
        let mut state = mix(mix(seed ^ 0x5A17_E5B1_D15E_ED00) ^ mix(stream.wrapping_add(1)) ^ index);
        loop {
            let u = 1.0 - uniform(&mut state); // (0, 1]
            let v = uniform(&mut state);
            let z = (-2.0 * u.ln()).sqrt() * (TAU * v).cos();
            if z.abs() <= TRUNCATION {
                return self.median * (self.sigma * z).exp();
            }
        }
    }

    /// The number of parcels of species `stream` whose masses (density `density` [kg/m³]) add up
    /// nearest to `mass` [kg], with their total mass [kg]: parcels are counted in index order
    /// while the next one brings the total closer to `mass`; at least one for a positive mass.
    pub fn parcels_for_mass(&self, mass: f64, density: f64, seed: u64, stream: u64) -> (usize, f64) {
        let c = density * PI / 6.0;
        let (mut n, mut total) = (0usize, 0.0f64);
        loop {
            let d = self.diameter(seed, stream, n as u64);
            let m = c * d * d * d;
            if total + 0.5 * m > mass && !(n == 0 && mass > 0.0) {
                return (n, total);
            }
            total += m;
            n += 1;
        }
    }
}

/// `E[exp(aZ) | |Z| ≤ 2]` for a standard normal `Z`, by composite Simpson (relative error below
/// 1e-12 for `|a| ≤ 6 × 0.7`).
fn truncated_exp_moment(a: f64) -> f64 {
    const N: usize = 2000;
    let h = 2.0 * TRUNCATION / N as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for k in 0..=N {
        let z = -TRUNCATION + h * k as f64;
        let w = if k == 0 || k == N {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let phi = (-0.5 * z * z).exp();
        num += w * phi * (a * z).exp();
        den += w * phi;
    }
    num / den
}

/// The splitmix64 finaliser.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Next uniform number in `[0, 1)` of a splitmix64 stream.
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    (mix(*state) >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_log_diameters_have_the_truncated_normal_moments() {
        let sigma = 0.4;
        let dist = SizeDistribution::new(100e-6, sigma);
        let n = 2000;
        let ln: Vec<f64> = (0..n).map(|k| dist.diameter(11, 0, k).ln()).collect();
        let mean = ln.iter().sum::<f64>() / n as f64;
        let sd = (ln.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
        // A normal truncated at ±2σ has standard deviation 0.8796 σ and mean ln d_med.
        let sd_expected = 0.879_626 * sigma;
        // Standard errors for 2000 draws: σ_t/√n = 0.008 for the mean, about 0.005 for the sd.
        assert!((mean - dist.median.ln()).abs() < 3.0 * sd_expected / (n as f64).sqrt(), "{mean}");
        assert!((sd / sd_expected - 1.0).abs() < 0.04, "sd {sd} vs {sd_expected}");
        // Every draw within the truncation bounds.
        assert!(ln.iter().all(|&x| x >= dist.min().ln() - 1e-12 && x <= dist.max().ln() + 1e-12));
        // The number mean is the powder's diameter.
        let d_mean = ln.iter().map(|x| x.exp()).sum::<f64>() / n as f64;
        assert!((d_mean / 100e-6 - 1.0).abs() < 3.0 * 0.37 / (n as f64).sqrt(), "{d_mean}");
        assert!((dist.moment(1) / 100e-6 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn sizes_are_a_pure_function_of_seed_species_and_index() {
        let dist = SizeDistribution::new(1e-3, 0.3);
        assert_eq!(dist.diameter(1, 0, 5).to_bits(), dist.diameter(1, 0, 5).to_bits());
        assert_ne!(dist.diameter(1, 0, 5), dist.diameter(1, 1, 5));
        assert_ne!(dist.diameter(1, 0, 5), dist.diameter(2, 0, 5));
        // No spread: the mean, with no random number drawn.
        assert_eq!(SizeDistribution::new(1e-3, 0.0).diameter(1, 0, 5), 1e-3);
    }

    #[test]
    fn counting_by_mass_delivers_the_mass() {
        let dist = SizeDistribution::new(1e-3, 0.5);
        let rho = 1500.0;
        let (mean_mass, cv) = dist.mass_stats(rho);
        assert!(cv > 1.0, "a wide size spread makes a wide mass spread: {cv}");
        for mass in [1e-6, 1e-3, 0.05] {
            let (n, total) = dist.parcels_for_mass(mass, rho, 3, 1);
            let largest = rho * PI / 6.0 * dist.max().powi(3);
            assert!((total - mass).abs() <= 0.5 * largest, "{mass}: {total}");
            assert!(n >= 1);
            if mass > 100.0 * mean_mass {
                // Many parcels: the count follows the mean parcel mass.
                assert!((n as f64 * mean_mass / mass - 1.0).abs() < 0.1, "{n}");
            }
        }
    }
}
