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
/// statistic whose scale was estimated from few replicates is put on the normal scale this way.
/// `dof` below 1 counts as 1 (the fewest a spread of two replicates has); above 10⁷, and when
/// infinite or NaN, `z` is `t` itself. Where the tail underflows (below 10⁻³⁰⁰) `z` is held at
/// the deviate of that tail, ±37.04, which is where the exact value leaves off.
pub fn t_as_normal_deviate(t: f64, dof: f64) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    const SMALLEST_TAIL: f64 = 1e-300;
    if !t.is_finite() || t == 0.0 || dof.is_nan() || dof > 1e7 {
        return t;
    }
    let Ok(dist) = StudentsT::new(0.0, 1.0, dof.max(1.0)) else { return t };
    let tail = dist.cdf(-t.abs()).max(SMALLEST_TAIL);
    -normal_quantile(tail) * t.signum()
}

/// Student-t deviance of a residual `t` with `dof` degrees of freedom, `ν ln(1 + t²/ν)`: `t²` for
/// a small `t` and for `dof` → ∞ (and when `dof` is infinite or NaN), growing only
/// logarithmically for a large `t` on few degrees of freedom. A sum of these is what a fit
/// minimises in place of Σt² when the scales were estimated from few replicates; `dof` below 1
/// counts as 1.
pub fn t_deviance(t: f64, dof: f64) -> f64 {
    if dof.is_nan() || dof.is_infinite() {
        return t * t;
    }
    let nu = dof.max(1.0);
    nu * (t * t / nu).ln_1p()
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
        // Many degrees of freedom: nearly the normal itself, with no step on the way.
        assert!((t_as_normal_deviate(2.0, 500.0) - 2.0).abs() < 0.01);
        let (a, b) = (t_as_normal_deviate(30.0, 999.0), t_as_normal_deviate(30.0, 1001.0));
        assert!(a < 30.0 && b < 30.0 && (a - b).abs() < 0.01, "{a} {b}");
        assert_eq!(t_as_normal_deviate(2.0, f64::INFINITY), 2.0);
        assert_eq!(t_as_normal_deviate(0.0, 1.0), 0.0);
        // Far tails are held at the deviate of the smallest tail, on either side.
        let far = t_as_normal_deviate(-1e12, 30.0);
        assert!((far + 37.04).abs() < 0.01, "{far}");
        assert!(t_as_normal_deviate(1e12, 30.0) > 37.0);
    }

    #[test]
    fn the_t_deviance_is_t_squared_for_small_residuals_and_many_degrees_of_freedom() {
        assert!((t_deviance(0.01, 1.0) - 1e-4).abs() < 1e-8);
        assert!((t_deviance(3.0, 1e9) - 9.0).abs() < 1e-6);
        assert_eq!(t_deviance(3.0, f64::INFINITY), 9.0);
        // One degree of freedom: ln(1 + t²), 9.27 for t = 103 instead of 10,609.
        assert!((t_deviance(103.0, 1.0) - (1.0f64 + 103.0 * 103.0).ln()).abs() < 1e-12);
        // It grows with |t| at every dof.
        for dof in [1.0, 3.0, 30.0] {
            assert!(t_deviance(2.0, dof) < t_deviance(2.5, dof) && t_deviance(-2.5, dof) == t_deviance(2.5, dof));
        }
    }
}
