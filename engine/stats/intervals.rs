//! 95 % intervals and the estimators behind them, with the normal quantile
//! written once ([`Z95`]): Wilson's interval of a proportion, the exact
//! Poisson interval of a count, the likelihood-ratio interval of a per-bump
//! failure probability, the plain Monte Carlo runs an estimate is worth, the
//! paired difference of two proportions on the same sliders, and the
//! distribution-free interval of a quantile.

/// The standard normal's 97.5 % quantile: the `z` of every two-sided 95 %
/// interval in cfp-mc.
pub const Z95: f64 = 1.959963984540054;

/// 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let z = Z95;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let den = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / den;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / den;
    // At k = 0 (k = n) the bound is 0 (1) exactly; `centre - half` leaves
    // round-off there (8.7e-19 for 0 of 1000), which reads as a rate.
    let lo = if k == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if k as f64 == n { 1.0 } else { (centre + half).min(1.0) };
    (lo, hi)
}

/// The maximum-likelihood per-bump failure probability, with its 95 %
/// likelihood-ratio interval, from `(bumps met, passed runs, failed runs)`
/// groups: `log L(p) = Σ pass·N ln(1-p) + Σ fail·ln(1 - (1-p)^N)`.
pub fn per_bump_failure(groups: &[(u64, u64, u64)]) -> (f64, (f64, f64)) {
    let ll = |p: f64| -> f64 {
        let q = (1.0 - p).max(1e-300);
        groups
            .iter()
            .map(|&(n, ok, fail)| {
                let n = n as f64;
                ok as f64 * n * q.ln()
                    + if fail > 0 { fail as f64 * (-(n * q.ln()).exp_m1()).max(1e-300).ln() } else { 0.0 }
            })
            .sum()
    };
    // log L is concave in p: golden-section search for its maximum on [0, 1).
    let (mut a, mut b) = (0.0f64, 1.0 - 1e-12);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..200 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if ll(c) >= ll(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let p = 0.5 * (a + b);
    let p = if p < 1e-12 { 0.0 } else { p };
    let top = ll(p);
    // 2 (log L(p̂) - log L(p)) = 3.841 on each side.
    let edge = |mut inside: f64, mut outside: f64| {
        for _ in 0..200 {
            let m = 0.5 * (inside + outside);
            if 2.0 * (top - ll(m)) < 3.841458820694124 {
                inside = m;
            } else {
                outside = m;
            }
        }
        0.5 * (inside + outside)
    };
    let lo = if p <= 1e-12 { 0.0 } else { edge(p, 0.0) };
    (p, (lo, edge(p, 1.0 - 1e-12)))
}

/// 95 % interval of a Poisson mean from `k` events: the exact (Garwood)
/// limits by bisection on the Poisson distribution function for k ≤ 100, the
/// Wilson–Hilferty approximation of the chi-square limits above (within 0.1 %
/// there).
pub fn poisson_interval(k: u64) -> (f64, f64) {
    if k > 100 {
        let z = Z95;
        let (kl, ku) = (k as f64, k as f64 + 1.0);
        let lo = kl * (1.0 - 1.0 / (9.0 * kl) - z / (3.0 * kl.sqrt())).powi(3);
        let hi = ku * (1.0 - 1.0 / (9.0 * ku) + z / (3.0 * ku.sqrt())).powi(3);
        return (lo, hi);
    }
    // P(X ≤ n; μ), summed in log space.
    let cdf = |n: u64, mu: f64| -> f64 {
        let mut term = -mu;
        let mut sum = term.exp();
        for i in 1..=n {
            term += mu.ln() - (i as f64).ln();
            sum += term.exp();
        }
        sum
    };
    // The μ at which `f` (decreasing in μ) crosses `target`.
    let solve = |f: &dyn Fn(f64) -> f64, target: f64| {
        let (mut a, mut b) = (0.0f64, 10.0 + 4.0 * k as f64);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if f(m) > target {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    };
    let lo = if k == 0 { 0.0 } else { solve(&|mu| cdf(k - 1, mu), 0.975) };
    let hi = solve(&|mu| cdf(k, mu), 0.025);
    (lo, hi)
}

/// Plain Monte Carlo runs for the relative half-width `h` at probability `p`.
pub fn equivalent_mc_runs(p: f64, h: f64) -> f64 {
    if p > 0.0 && h > 0.0 && h.is_finite() {
        Z95.powi(2) * (1.0 - p) / (p * h * h)
    } else {
        f64::NAN
    }
}

/// The difference `b - a` of two proportions measured on the same units
/// (run `i` of `a` is the same slider as run `i` of `b`), with its 95 %
/// interval: `d = (n01 - n10)/n ± z sqrt(n10 + n01 - n d²)/n`, the Wald
/// interval of the McNemar setting, where `n10` units are 1 in `a` and 0 in
/// `b` and `n01` the other way. Returns `(d, (lo, hi), n10, n01)`.
pub fn paired_difference(a: &[bool], b: &[bool]) -> (f64, (f64, f64), u64, u64) {
    debug_assert_eq!(a.len(), b.len());
    let (mut n10, mut n01) = (0u64, 0u64);
    for (&x, &y) in a.iter().zip(b) {
        n10 += (x && !y) as u64;
        n01 += (!x && y) as u64;
    }
    let n = a.len().max(1) as f64;
    let d = (n01 as f64 - n10 as f64) / n;
    let se = ((n10 + n01) as f64 - n * d * d).max(0.0).sqrt() / n;
    (d, (d - Z95 * se, d + Z95 * se), n10, n01)
}

/// The distribution-free 95 % interval of the `q`-quantile of the sorted
/// values `v`: the order statistics at ranks `nq ∓ z sqrt(nq(1-q))`
/// (the binomial count below the quantile, normal approximation), clamped
/// to the sample.
pub fn quantile_interval(sorted: &[f64], q: f64) -> (f64, f64) {
    if sorted.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = sorted.len() as f64;
    let half = Z95 * (n * q * (1.0 - q)).sqrt();
    let at = |r: f64| sorted[(r.clamp(1.0, n) as usize).saturating_sub(1)];
    (at((n * q - half).floor()), at((n * q + half).ceil() + 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paired_difference_counts_the_sliders_that_changed() {
        let a = [true, true, false, false, true];
        let b = [true, false, true, true, true];
        let (d, (lo, hi), n10, n01) = paired_difference(&a, &b);
        assert_eq!((n10, n01), (1, 2));
        assert!((d - 0.2).abs() < 1e-15 && lo < d && d < hi);
        // The same sliders with the same fate: no difference, no width.
        assert_eq!(paired_difference(&a, &a).1, (0.0, 0.0));
    }

    #[test]
    fn the_quantile_interval_brackets_the_quantile() {
        let v: Vec<f64> = (1..=1000).map(f64::from).collect();
        let (lo, hi) = quantile_interval(&v, 0.99);
        // The 99th percentile of 1..1000 is 990: ranks 990 ∓ 6.2.
        assert!(lo <= 990.0 && 990.0 <= hi && hi - lo < 20.0, "{lo} {hi}");
        assert_eq!(quantile_interval(&v[..3], 0.5), (1.0, 3.0));
    }

    #[test]
    fn wilson_matches_known_values() {
        // 8 of 10: Wilson 95 % interval 0.4902–0.9433.
        let (lo, hi) = wilson(8, 10);
        assert!((lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4, "{lo} {hi}");
        assert_eq!(wilson(0, 5).0, 0.0);
    }

    #[test]
    fn poisson_interval_matches_the_exact_limits() {
        // Exact 95 % limits (Garwood): k = 0: (0, 3.6889); 1: (0.02532, 5.5716); 10: (4.7954, 18.390).
        let (lo, hi) = poisson_interval(0);
        assert!(lo == 0.0 && (hi - 3.6889).abs() < 1e-4, "{hi}");
        let (lo, hi) = poisson_interval(1);
        assert!((lo - 0.02532).abs() < 1e-5 && (hi - 5.5716).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = poisson_interval(10);
        assert!((lo - 4.7954).abs() < 1e-3 && (hi - 18.390).abs() < 1e-3, "{lo} {hi}");
        // The approximation takes over smoothly.
        let (a, b) = (poisson_interval(100), poisson_interval(101));
        assert!(b.0 > a.0 && b.1 > a.1 && (b.1 - a.1) < 2.0, "{a:?} {b:?}");
    }

    #[test]
    fn per_bump_failure_recovers_a_known_probability() {
        // Runs meeting 1..=6 bumps, each bump failing with p = 0.05, in expectation.
        let p = 0.05f64;
        let groups: Vec<(u64, u64, u64)> = (1..=6u64)
            .map(|n| {
                let fail = (10000.0 * (1.0 - (1.0 - p).powi(n as i32))).round() as u64;
                (n, 10000 - fail, fail)
            })
            .collect();
        let (got, (lo, hi)) = per_bump_failure(&groups);
        assert!((got - p).abs() < 2e-4, "{got}");
        assert!(lo < p && p < hi && hi - lo < 0.01, "{lo} {hi}");
        // No failure: 0, with an upper bound of about 3/(bumps met)... (LR: 1.92/N).
        let (zero, (lo, hi)) = per_bump_failure(&[(2, 1000, 0)]);
        assert!(zero < 1e-9 && lo == 0.0 && (hi * 2000.0 - 1.92).abs() < 0.05, "{zero} {hi}");
    }
}
