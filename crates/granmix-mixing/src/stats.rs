//! Binomial and χ² helpers for random-mixture expectations and confidence bands.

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

/// Quantile of the standard normal distribution (Acklam's rational approximation, relative
/// error below 1.2e-9), for `0 < prob < 1`.
pub fn normal_quantile(prob: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] =
        [7.784_695_709_041_462e-3, 3.224_671_290_700_398e-1, 2.445_134_137_142_996, 3.754_408_661_907_416];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if prob < 0.02425 {
        tail((-2.0 * prob.ln()).sqrt())
    } else if prob > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - prob).ln()).sqrt())
    } else {
        let q = prob - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// Regularised lower incomplete gamma function `P(a, x)` (series below `x = a + 1`, Lentz's
/// continued fraction above), to about 1e-14.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_front = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        sum * log_front.exp()
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        1.0 - log_front.exp() * h
    }
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, nine terms; relative error about 1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Quantile of the χ² distribution with `dof` degrees of freedom: the Wilson–Hilferty value
/// refined by bisection on `P(dof/2, x/2)` to a relative 1e-12.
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
    }
}
