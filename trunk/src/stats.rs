//! Non-parametric tests of chapter 4: Friedman's test across models, Wilcoxon signed-rank
//! tests between pairs of models, and Holm's correction of their p-values.
//!
//! Conventions follow SciPy's defaults: Friedman with the tie correction; Wilcoxon drops zero
//! differences, uses the exact null distribution when there are at most 25 non-zero
//! differences and no ties among their absolute values, and otherwise the normal
//! approximation with the tie-corrected variance and no continuity correction; p-values are
//! two-sided.

/// Natural log of the gamma function (Lanczos approximation, g = 7, 9 terms; ~1e-15).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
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
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma function `Q(a, x) = Γ(a, x) / Γ(a)`.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    if x < a + 1.0 {
        // Series for P.
        let mut sum = 1.0 / a;
        let mut term = sum;
        let mut n = a;
        for _ in 0..1000 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        let p = sum * (-x + a * x.ln() - ln_gamma(a)).exp();
        (1.0 - p).max(0.0)
    } else {
        // Continued fraction for Q (modified Lentz).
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
        (-x + a * x.ln() - ln_gamma(a)).exp() * h
    }
}

/// Upper tail of the χ² distribution with `dof` degrees of freedom.
pub fn chi2_sf(x: f64, dof: f64) -> f64 {
    gamma_q(0.5 * dof, 0.5 * x)
}

/// Standard normal cumulative distribution function.
pub fn normal_cdf(z: f64) -> f64 {
    // erfc(t) = Q(1/2, t²) for t ≥ 0.
    let t = z.abs() / std::f64::consts::SQRT_2;
    let tail = 0.5 * gamma_q(0.5, t * t);
    if z >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// Ranks (1-based) with ties given their average rank, and the tie groups' sizes.
pub fn rank_with_ties(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut ties = Vec::new();
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && values[order[j + 1]] == values[order[i]] {
            j += 1;
        }
        let average = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            ranks[k] = average;
        }
        if j > i {
            ties.push(j - i + 1);
        }
        i = j + 1;
    }
    (ranks, ties)
}

/// Result of a test: statistic and p-value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestResult {
    /// Test statistic (Friedman's χ²; Wilcoxon's T = min(W+, W−)).
    pub statistic: f64,
    /// p-value.
    pub p_value: f64,
    /// Whether the p-value is exact (Wilcoxon) rather than asymptotic.
    pub exact: bool,
}

/// Friedman's test. `data[subject][treatment]`; needs ≥ 2 subjects and ≥ 2 treatments.
pub fn friedman(data: &[Vec<f64>]) -> Option<TestResult> {
    let n = data.len();
    let k = data.first()?.len();
    if n < 2 || k < 2 || data.iter().any(|row| row.len() != k) {
        return None;
    }
    let mut rank_sums = vec![0.0; k];
    let mut tie_sum = 0.0;
    for row in data {
        let (ranks, ties) = rank_with_ties(row);
        for (j, r) in ranks.iter().enumerate() {
            rank_sums[j] += r;
        }
        tie_sum += ties.iter().map(|&t| (t * t * t - t) as f64).sum::<f64>();
    }
    let (nf, kf) = (n as f64, k as f64);
    let q = 12.0 / (nf * kf * (kf + 1.0)) * rank_sums.iter().map(|r| r * r).sum::<f64>()
        - 3.0 * nf * (kf + 1.0);
    let correction = 1.0 - tie_sum / (nf * (kf * kf * kf - kf));
    let statistic = if correction > 0.0 {
        q / correction
    } else {
        0.0
    };
    Some(TestResult {
        statistic,
        p_value: chi2_sf(statistic, kf - 1.0),
        exact: false,
    })
}

/// Wilcoxon signed-rank test of paired samples `x` and `y` (two-sided).
pub fn wilcoxon(x: &[f64], y: &[f64]) -> Option<TestResult> {
    if x.len() != y.len() {
        return None;
    }
    let d: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(a, b)| a - b)
        .filter(|d| *d != 0.0)
        .collect();
    let n = d.len();
    if n == 0 {
        return Some(TestResult {
            statistic: 0.0,
            p_value: 1.0,
            exact: true,
        });
    }
    let abs: Vec<f64> = d.iter().map(|v| v.abs()).collect();
    let (ranks, ties) = rank_with_ties(&abs);
    let w_plus: f64 = d
        .iter()
        .zip(&ranks)
        .filter(|(v, _)| **v > 0.0)
        .map(|(_, r)| r)
        .sum();
    let total = (n * (n + 1)) as f64 / 2.0;
    // `+ 0.0` turns the empty sum's −0.0 into 0.0.
    let t = w_plus.min(total - w_plus) + 0.0;
    if n <= 25 && ties.is_empty() {
        // Exact: number of subsets of {1..n} with each rank sum.
        let max = n * (n + 1) / 2;
        let mut counts = vec![0f64; max + 1];
        counts[0] = 1.0;
        for r in 1..=n {
            for s in (r..=max).rev() {
                counts[s] += counts[s - r];
            }
        }
        let below: f64 = counts[..=(t.floor() as usize)].iter().sum();
        let p = (2.0 * below / 2f64.powi(n as i32)).min(1.0);
        return Some(TestResult {
            statistic: t,
            p_value: p,
            exact: true,
        });
    }
    let nf = n as f64;
    let mean = nf * (nf + 1.0) / 4.0;
    let tie_term: f64 = ties.iter().map(|&t| (t * t * t - t) as f64).sum::<f64>() / 48.0;
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie_term;
    let z = (t - mean) / var.sqrt();
    Some(TestResult {
        statistic: t,
        p_value: (2.0 * normal_cdf(-z.abs())).min(1.0),
        exact: false,
    })
}

/// Holm's step-down adjustment of p-values (same order as given).
pub fn holm(p_values: &[f64]) -> Vec<f64> {
    let m = p_values.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p_values[a].total_cmp(&p_values[b]));
    let mut adjusted = vec![0.0; m];
    let mut running: f64 = 0.0;
    for (i, &k) in order.iter().enumerate() {
        let v = ((m - i) as f64 * p_values[k]).min(1.0);
        running = running.max(v);
        adjusted[k] = running;
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_with_two_dof_is_exponential() {
        for x in [0.1, 1.0, 5.0, 20.0] {
            assert!((chi2_sf(x, 2.0) - (-x / 2.0f64).exp()).abs() < 1e-13);
        }
    }

    #[test]
    fn known_quantiles() {
        assert!((chi2_sf(3.841_458_820_694_124, 1.0) - 0.05).abs() < 1e-12);
        assert!((chi2_sf(11.070_497_693_516_35, 5.0) - 0.05).abs() < 1e-12);
        assert!((normal_cdf(1.959_963_984_540_054) - 0.975).abs() < 1e-13);
        assert!((normal_cdf(-1.0) - 0.158_655_253_931_457_05).abs() < 1e-13);
        assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn friedman_of_identical_rankings() {
        // Three subjects ranking three treatments 1, 2, 3: Q = 6, p = e^-3.
        let data = vec![
            vec![1.0, 2.0, 3.0],
            vec![10.0, 20.0, 30.0],
            vec![0.1, 0.2, 0.3],
        ];
        let r = friedman(&data).unwrap();
        assert!((r.statistic - 6.0).abs() < 1e-12);
        assert!((r.p_value - (-3.0f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn friedman_with_ties_applies_the_correction() {
        // Rows with a tie: ranks [1.5, 1.5, 3] and [1, 2, 3] -> sums [2.5, 3.5, 6].
        let data = vec![vec![1.0, 1.0, 2.0], vec![1.0, 2.0, 3.0]];
        let r = friedman(&data).unwrap();
        let q = 12.0 / (2.0 * 3.0 * 4.0) * (6.25 + 12.25 + 36.0) - 3.0 * 2.0 * 4.0;
        let c = 1.0 - 6.0 / (2.0 * 24.0);
        assert!((r.statistic - q / c).abs() < 1e-12);
    }

    #[test]
    fn wilcoxon_exact_extremes() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [0.0; 5];
        let r = wilcoxon(&x, &y).unwrap();
        assert!(r.exact);
        assert_eq!(r.statistic, 0.0);
        assert!((r.p_value - 2.0 / 32.0).abs() < 1e-15);
        let x: Vec<f64> = (1..=10).map(|v| v as f64 * 1.1).collect();
        let r = wilcoxon(&x, &[0.0; 10]).unwrap();
        assert!((r.p_value - 2.0 / 1024.0).abs() < 1e-15);
    }

    #[test]
    fn wilcoxon_exact_middle_value() {
        // n = 4, differences 1, -2, 3, 4: W+ = 1 + 3 + 4 = 8, W- = 2, T = 2. Subsets of
        // {1,2,3,4} with sum <= 2: {}, {1}, {2} -> 3 of 16; p = 2 * 3/16 = 0.375.
        let r = wilcoxon(&[1.0, -2.0, 3.0, 4.0], &[0.0; 4]).unwrap();
        assert_eq!(r.statistic, 2.0);
        assert!((r.p_value - 0.375).abs() < 1e-15);
    }

    #[test]
    fn wilcoxon_normal_approximation_with_ties() {
        // 30 differences, all +1 except ten −1: ranks tie at 15.5; W- = 155.
        let mut d = vec![1.0; 20];
        d.extend(vec![-1.0; 10]);
        let r = wilcoxon(&d, &[0.0; 30]).unwrap();
        assert!(!r.exact);
        let n = 30.0f64;
        let var = n * (n + 1.0) * (2.0 * n + 1.0) / 24.0 - (27000.0 - 30.0) / 48.0;
        let z = (155.0 - n * (n + 1.0) / 4.0) / var.sqrt();
        assert!((r.p_value - 2.0 * normal_cdf(z)).abs() < 1e-15);
    }

    #[test]
    fn holm_adjustment() {
        let adjusted = holm(&[0.01, 0.04, 0.03]);
        let expected = [0.03, 0.06, 0.06];
        for (a, b) in adjusted.iter().zip(expected) {
            assert!((a - b).abs() < 1e-15);
        }
    }
}
