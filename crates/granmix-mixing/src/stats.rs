//! Binomial and χ² helpers for random-mixture expectations and confidence bands. The binomial
//! table is built here (one table per cell and frame, faster than a general library's pmf); the
//! normal, χ² and incomplete-gamma functions come from `statrs`.

/// The binomial distribution `B(n, p)` as a probability mass table `pmf[k]`, `k = 0..=n`.
/// Built outward from the mode with the ratio recurrence and normalised at the end, so it neither
/// underflows nor overflows for large `n`.
pub fn binomial_pmf(n: u32, p: f64, out: &mut Vec<f64>) {
    out.clear();
    out.resize(n as usize + 1, 0.0);
    if p <= 0.0 {
        out[0] = 1.0;
        return;
    }
    if p >= 1.0 {
        out[n as usize] = 1.0;
        return;
    }
    let mode = (((n as f64 + 1.0) * p).floor() as usize).min(n as usize);
    let odds = p / (1.0 - p);
    out[mode] = 1.0;
    for k in mode..n as usize {
        // P(k+1)/P(k) = (n-k)/(k+1) · p/(1-p)
        out[k + 1] = out[k] * (n as f64 - k as f64) / (k as f64 + 1.0) * odds;
    }
    for k in (0..mode).rev() {
        // P(k)/P(k+1) = (k+1)/(n-k) · (1-p)/p
        out[k] = out[k + 1] * (k as f64 + 1.0) / (n as f64 - k as f64) / odds;
    }
    let sum: f64 = out.iter().sum();
    for v in out.iter_mut() {
        *v /= sum;
    }
}

/// Quantile of the standard normal distribution, for `0 < prob < 1` (`statrs`).
pub fn normal_quantile(prob: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, Normal};
    Normal::standard().inverse_cdf(prob)
}

/// The standard normal deviate with the same signed tail probability as Student's `t` with
/// `dof` degrees of freedom (`statrs`): `z` with `Φ(−|z|) = T_dof(−|t|)`, signed as `t`. A
/// statistic whose scale was estimated from few replicates is put on the normal scale this way;
/// above 1000 degrees of freedom (and for an infinite `dof`) it is `t` itself, and where the
/// tail probability underflows, `t` too (it is then beyond any threshold either way).
pub fn t_as_normal_deviate(t: f64, dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    if !t.is_finite() || !(dof < 1000.0) || t == 0.0 {
        return t;
    }
    let Ok(dist) = StudentsT::new(0.0, 1.0, dof.max(1e-3)) else { return t };
    let tail = dist.cdf(-t.abs());
    if !(tail > 1e-300) {
        return t;
    }
    -normal_quantile(tail) * t.signum()
}

/// Regularised lower incomplete gamma function `P(a, x)` (`statrs`); 0 for `x ≤ 0`.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    statrs::function::gamma::gamma_lr(a, x)
}

/// `ln Γ(x)` for `x > 0` (`statrs`).
pub fn ln_gamma(x: f64) -> f64 {
    statrs::function::gamma::ln_gamma(x)
}

/// Quantile of the χ² distribution with `dof` degrees of freedom: the Wilson–Hilferty value
/// refined by bisection on `statrs`' regularised gamma `P(dof/2, x/2)` to a relative 1e-12
/// (`statrs`' own generic inverse stops at about 1e-3).
pub fn chi2_quantile(prob: f64, dof: f64) -> f64 {
    let z = normal_quantile(prob);
    let a = 2.0 / (9.0 * dof);
    let guess = dof * (1.0 - a + z * a.sqrt()).powi(3).max(1e-3);
    let (mut lo, mut hi) = (0.0, guess.max(1.0));
    while gamma_p(0.5 * dof, 0.5 * hi) < prob {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if gamma_p(0.5 * dof, 0.5 * mid) < prob {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Band `[lo, hi]` that holds the true standard deviation with probability `level` (e.g. 0.95)
/// when `s` was measured from `n` normally distributed samples: `s √((n−1)/χ²)`.
pub fn std_dev_band(s: f64, n: usize, level: f64) -> (f64, f64) {
    if n < 2 {
        return (0.0, f64::INFINITY);
    }
    let dof = (n - 1) as f64;
    let tail = 0.5 * (1.0 - level);
    (s * (dof / chi2_quantile(1.0 - tail, dof)).sqrt(), s * (dof / chi2_quantile(tail, dof)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomial_table_sums_to_one_and_has_the_right_moments() {
        let mut pmf = Vec::new();
        for (n, p) in [(1, 0.5), (10, 0.1), (200, 0.03), (5000, 0.5), (20_000, 0.01)] {
            binomial_pmf(n, p, &mut pmf);
            let s: f64 = pmf.iter().sum();
            let mean: f64 = pmf.iter().enumerate().map(|(k, w)| k as f64 * w).sum();
            let var: f64 = pmf.iter().enumerate().map(|(k, w)| (k as f64 - mean).powi(2) * w).sum();
            assert!((s - 1.0).abs() < 1e-12);
            assert!((mean - n as f64 * p).abs() < 1e-9 * n as f64, "{n} {p}: {mean}");
            assert!((var / (n as f64 * p * (1.0 - p)) - 1.0).abs() < 1e-9, "{n} {p}: {var}");
        }
        binomial_pmf(4, 0.5, &mut pmf);
        assert!((pmf[2] - 6.0 / 16.0).abs() < 1e-15);
    }

    #[test]
    fn binomial_table_agrees_with_statrs() {
        use statrs::distribution::{Binomial, Discrete};
        let mut pmf = Vec::new();
        for (n, p) in [(10u32, 0.1), (200, 0.03), (5000, 0.5), (20_000, 0.01)] {
            binomial_pmf(n, p, &mut pmf);
            let b = Binomial::new(p, n as u64).unwrap();
            for (k, w) in pmf.iter().enumerate() {
                let reference = b.pmf(k as u64);
                assert!((w - reference).abs() <= 1e-12 + 1e-9 * reference, "B({n}, {p}) at {k}: {w} vs {reference}");
            }
        }
    }

    #[test]
    fn chi2_band_for_ten_samples_is_the_reference_one() {
        // physics reference C.1: [0.69 s, 1.83 s] from χ²(9) quantiles 2.70 and 19.02.
        assert!((chi2_quantile(0.975, 9.0) - 19.022_77).abs() < 1e-4);
        assert!((chi2_quantile(0.025, 9.0) - 2.700_39).abs() < 1e-4);
        assert!((chi2_quantile(0.5, 1.0) - 0.454_936).abs() < 1e-5);
        assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        let (lo, hi) = std_dev_band(1.0, 10, 0.95);
        assert!((lo - 0.69).abs() < 0.005 && (hi - 1.83).abs() < 0.01, "{lo} {hi}");
        assert!((normal_quantile(0.975) - 1.959_964).abs() < 1e-6);
        assert!((normal_quantile(0.001) + 3.090_232).abs() < 1e-5);
        // Against statrs' χ² CDF.
        use statrs::distribution::{ChiSquared, ContinuousCDF};
        for (p, dof) in [(0.025, 9.0), (0.975, 9.0), (0.5, 1.0), (0.999, 44.0), (0.01, 3.0)] {
            let x = chi2_quantile(p, dof);
            assert!((ChiSquared::new(dof).unwrap().cdf(x) - p).abs() < 1e-10, "{p} {dof}");
        }
    }

    #[test]
    fn a_t_statistic_becomes_the_normal_deviate_of_its_tail() {
        // One degree of freedom is the Cauchy distribution: P(T < −t) = 1/2 − atan(t)/π.
        for t in [0.5f64, 2.0, 7.86, 103.0] {
            let tail = 0.5 - t.atan() / std::f64::consts::PI;
            let z = t_as_normal_deviate(-t, 1.0);
            assert!(z < 0.0 && (normal_quantile(tail) - z).abs() < 1e-9, "t {t}: z {z}");
        }
        // z = −103 from a 1-dof variance is a 0.6 % tail, 2.7 normal standard deviations.
        let z = t_as_normal_deviate(-103.0, 1.0);
        assert!((z + 2.73).abs() < 0.01, "{z}");
        // Many degrees of freedom: nearly the normal itself; 1000 and more: exactly.
        assert!((t_as_normal_deviate(2.0, 500.0) - 2.0).abs() < 0.01);
        assert_eq!(t_as_normal_deviate(2.0, 1000.0), 2.0);
        assert_eq!(t_as_normal_deviate(2.0, f64::INFINITY), 2.0);
        assert_eq!(t_as_normal_deviate(0.0, 1.0), 0.0);
    }
}
