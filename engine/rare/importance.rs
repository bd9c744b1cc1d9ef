//! Importance sampling about the FORM design point.
//!
//! The design point `u*` (the most likely failure point, nearest the origin
//! on `b = 0`) is found by the Hasofer–Lind–Rackwitz–Fiessler iteration
//! `u ← (∇b·u - b) ∇b / |∇b|²` with central-difference gradients (one batch
//! of `2d + 1` points per iteration). Points are then drawn from N(u*, I);
//! each carries the likelihood ratio `w = φ(u)/φ(u - u*) = exp(|u*|²/2 - u·u*)`,
//! and `P = mean(w·1[b ≥ 0])` with its standard error, a normal 95 % interval
//! (clamped at 0) and the effective sample size `(Σw)²/Σw²` of the failures.
//! (R. Rackwitz & B. Fiessler, *Computers & Structures* 9 (1978) 489–494;
//! R. Melchers, *Structural Safety* 6 (1989) 3–10.)

use rand_distr::{Distribution, StandardNormal};

use super::{stream, Estimate, LimitState};

/// Settings of an importance-sampling estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImportanceSettings {
    /// Points drawn about the design point.
    pub n: usize,
    /// HL-RF iterations at most.
    pub form_iterations: usize,
    /// Central-difference step of the gradient (standard normal units).
    pub step: f64,
    /// Seed of the sampling stream (`importance:sample`).
    pub seed: u64,
}

impl Default for ImportanceSettings {
    fn default() -> Self {
        ImportanceSettings { n: 2000, form_iterations: 30, step: 1e-3, seed: 1 }
    }
}

/// The FORM design point of `ls` and the evaluations used.
pub fn design_point(ls: &dyn LimitState, s: &ImportanceSettings) -> (Vec<f64>, u64) {
    let d = ls.dim();
    let mut u = vec![0.0; d];
    let mut calls = 0;
    for _ in 0..s.form_iterations {
        let mut batch = vec![u.clone()];
        for j in 0..d {
            for sign in [1.0, -1.0] {
                let mut p = u.clone();
                p[j] += sign * s.step;
                batch.push(p);
            }
        }
        let b = ls.badness(&batch);
        calls += batch.len() as u64;
        // b ≥ 0 fails; HL-RF is written for g = -b (g ≤ 0 fails).
        let g = -b[0];
        let grad: Vec<f64> = (0..d).map(|j| -(b[1 + 2 * j] - b[2 + 2 * j]) / (2.0 * s.step)).collect();
        let norm2: f64 = grad.iter().map(|x| x * x).sum();
        if !(norm2 > 0.0) || !g.is_finite() {
            break;
        }
        let dot: f64 = grad.iter().zip(&u).map(|(a, x)| a * x).sum();
        let next: Vec<f64> = grad.iter().map(|a| (dot - g) / norm2 * a).collect();
        let moved: f64 = next.iter().zip(&u).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        u = next;
        if moved < 1e-6 {
            break;
        }
    }
    (u, calls)
}

/// Estimate P(b ≥ 0) of `ls` by importance sampling about its design point.
pub fn estimate(ls: &dyn LimitState, s: &ImportanceSettings) -> Estimate {
    let (centre, form_calls) = design_point(ls, s);
    let d = ls.dim();
    let c2: f64 = centre.iter().map(|x| x * x).sum();
    let points: Vec<Vec<f64>> = (0..s.n)
        .map(|i| {
            let mut r = stream(s.seed, "importance:sample", i as u64);
            centre
                .iter()
                .map(|&c| {
                    let z: f64 = StandardNormal.sample(&mut r);
                    c + z
                })
                .collect()
        })
        .collect();
    debug_assert!(points.iter().all(|p| p.len() == d));
    let bad = ls.badness(&points);
    let weights: Vec<f64> = points
        .iter()
        .zip(&bad)
        .map(|(u, &b)| {
            let dot: f64 = u.iter().zip(&centre).map(|(a, c)| a * c).sum();
            if b >= 0.0 {
                (0.5 * c2 - dot).exp()
            } else {
                0.0
            }
        })
        .collect();
    let n = s.n as f64;
    let p = weights.iter().sum::<f64>() / n;
    let var = (weights.iter().map(|w| w * w).sum::<f64>() / n - p * p).max(0.0) / (n - 1.0);
    let se = var.sqrt();
    let sw2: f64 = weights.iter().map(|w| w * w).sum();
    Estimate {
        probability: p,
        cov: if p > 0.0 { se / p } else { f64::INFINITY },
        ci95: [(p - 1.96 * se).max(0.0), p + 1.96 * se],
        evaluations: form_calls + s.n as u64,
        effective_samples: if sw2 > 0.0 { weights.iter().sum::<f64>().powi(2) / sw2 } else { 0.0 },
        levels: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::analytic::{assert_covers_50_seeds, linear, within_999, Parabolic};
    use super::super::normal_tail;
    use super::*;

    #[test]
    fn the_design_point_of_a_linear_limit_state_is_at_beta() {
        let (u, _) = design_point(&linear(10, 4.75), &ImportanceSettings::default());
        let r: f64 = u.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((r - 4.75).abs() < 1e-6, "{r}");
    }

    #[test]
    fn linear_and_parabolic_limit_states() {
        for (dim, beta) in [(2, 3.09), (10, 3.09), (2, 4.75), (10, 4.75)] {
            let want = normal_tail(beta);
            let ls = linear(dim, beta);
            let e = estimate(&ls, &ImportanceSettings { seed: 4, ..Default::default() });
            assert_eq!(e.evaluations, ls.calls.get(), "every limit-state call is counted");
            assert!(within_999(&e, want, false), "d {dim} β {beta}: {e:?} vs {want:e}");
            assert!(e.cov < 0.1 && e.effective_samples > 100.0, "{e:?}");
        }
        let ls = Parabolic { beta: 4.0, kappa: 0.1 };
        let want = ls.exact();
        let e = estimate(&ls, &ImportanceSettings { seed: 5, ..Default::default() });
        assert!(within_999(&e, want, false), "{e:?} vs {want:e}");
    }

    /// 50 seeds: coverage consistent with 95 % and no bias (fixed seeds, so
    /// the test cannot flake; see `subset`).
    #[test]
    fn intervals_cover_and_the_estimator_is_unbiased() {
        for (dim, beta) in [(2, 3.09), (10, 4.75)] {
            assert_covers_50_seeds(&format!("d {dim} β {beta}"), normal_tail(beta), |seed| {
                estimate(&linear(dim, beta), &ImportanceSettings { n: 500, seed, ..Default::default() })
            });
        }
    }
}
