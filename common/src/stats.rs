//! The statistics of `summary.csv`: mean, sample standard deviation, the
//! 95 % confidence interval of the mean from Student's t distribution,
//! median and 95th percentile (linear interpolation between order
//! statistics, numpy's default).

/// The figures of one metric over the runs of one setting that have it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stats {
    pub n: usize,
    pub mean: Option<f64>,
    /// Sample standard deviation (n − 1); needs n ≥ 2.
    pub sd: Option<f64>,
    /// mean ∓ t(0.975, n − 1) · sd / √n; needs n ≥ 2.
    pub ci95: Option<(f64, f64)>,
    pub median: Option<f64>,
    pub p95: Option<f64>,
}

/// Figures of `xs`, taken in the given order (sums in that order, so the
/// same runs give the same bits).
pub fn stats(xs: &[f64]) -> Stats {
    let n = xs.len();
    if n == 0 {
        return Stats::default();
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let (sd, ci95) = if n >= 2 {
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
        let sd = var.sqrt();
        let h = t975(n - 1) * sd / (n as f64).sqrt();
        (Some(sd), Some((mean - h, mean + h)))
    } else {
        (None, None)
    };
    let mut sorted = xs.to_vec();
    sorted.sort_by(f64::total_cmp);
    Stats {
        n,
        mean: Some(mean),
        sd,
        ci95,
        median: Some(quantile(&sorted, 0.5)),
        p95: Some(quantile(&sorted, 0.95)),
    }
}

/// The median of `v` (not empty); sorts `v`.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    quantile(v, 0.5)
}

/// Quantile `p` of sorted `v` (not empty), linear between order statistics.
pub fn quantile(v: &[f64], p: f64) -> f64 {
    let h = (v.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// The 97.5 % quantile of Student's t with `df` degrees of freedom (the
/// half-width factor of a two-sided 95 % interval), by bisection on the
/// distribution function.
pub fn t975(df: usize) -> f64 {
    let df = df.max(1) as f64;
    let (mut lo, mut hi) = (0.0f64, 1000.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, df) < 0.975 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// P(T ≤ t) for t ≥ 0.
fn t_cdf(t: f64, df: f64) -> f64 {
    let x = df / (df + t * t);
    1.0 - 0.5 * inc_beta(0.5 * df, 0.5, x)
}

/// The regularized incomplete beta function I_x(a, b).
fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// The continued fraction of the incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..500 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// ln Γ(x), x > 0 (Lanczos, g = 7, n = 9).
fn ln_gamma(x: f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        for (df, t) in [
            (1, 12.706_204_736_174_707),
            (2, 4.302_652_729_749_464),
            (5, 2.570_581_835_636_314),
            (10, 2.228_138_851_986_274_4),
            (19, 2.093_024_054_408_263),
            (30, 2.042_272_456_301_237_3),
            (100, 1.983_971_518_523_555_6),
        ] {
            let got = t975(df);
            assert!((got - t).abs() < 1e-9 * t, "df {df}: {got} vs {t}");
        }
    }

    #[test]
    fn figures_of_a_small_sample() {
        let s = stats(&[3.0, 1.0, 2.0, 4.0]);
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, Some(2.5));
        let sd = (5.0f64 / 3.0).sqrt();
        assert!((s.sd.unwrap() - sd).abs() < 1e-15);
        assert_eq!(s.median, Some(2.5));
        assert!((s.p95.unwrap() - 3.85).abs() < 1e-12);
        let (lo, hi) = s.ci95.unwrap();
        assert!(
            (hi - 2.5 - t975(3) * sd / 2.0).abs() < 1e-12 && (2.5 - lo - (hi - 2.5)).abs() < 1e-12
        );
        let one = stats(&[7.0]);
        assert_eq!(
            (one.mean, one.sd, one.ci95, one.p95),
            (Some(7.0), None, None, Some(7.0))
        );
        assert_eq!(stats(&[]).n, 0);
    }
}
