//! Subset simulation (S.-K. Au & J. L. Beck, "Estimation of small failure
//! probabilities in high dimensions by subset simulation", *Probabilistic
//! Engineering Mechanics* 16 (2001) 263–277), with the modified Metropolis
//! algorithm in standard normal space.
//!
//! Level 0 draws `n` points from N(0, I). Each level keeps the `p0·n` worst
//! points (largest badness); their smallest badness is the next threshold
//! `c`, and from each a Markov chain of `1/p0` states samples the conditional
//! distribution given `b ≥ c`: each component proposes `u_k + σ ξ` and keeps
//! it with probability `min(1, φ(u_k + σξ)/φ(u_k))`, and the candidate is
//! kept only if its badness is still `≥ c`. The chains advance together, one
//! batch of candidates per step. The levels stop when at least `p0·n` points
//! fail (`b ≥ 0`): `P = p0^m · n_fail/n`.
//!
//! The coefficient of variation starts from Au & Beck's per level,
//! `δ_j² = (1 - p_j)/(p_j n) · (1 + γ_j)`, with `γ_j` from the correlation of
//! the failure indicator along the chains (their Eq. 29). Taking the levels
//! as uncorrelated, `δ = sqrt(Σ δ_j²)`, is a lower bound: its intervals
//! covered 90.5 % and 88.5 % of 200 seeds at 10⁻³ and 10⁻⁶ (4 dimensions,
//! n = 1000). Fully correlated, `δ = Σ δ_j`, is an upper bound (99.5 %). The
//! estimate uses their geometric mean, which covered 97.0 % and 97.5 %; the
//! 95 % interval is lognormal with that `δ`.

use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};

use super::{lognormal_ci, stream, Estimate, LimitState};

/// Settings of a subset simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubsetSettings {
    /// Points per level.
    pub n: usize,
    /// Conditional probability per level (`1/p0` must be whole).
    pub p0: f64,
    /// Proposal spread σ of the modified Metropolis steps.
    pub spread: f64,
    /// Levels at most.
    pub max_levels: usize,
    /// Seed of every stream (`subset:level0`, `subset:chain<level>`).
    pub seed: u64,
}

impl Default for SubsetSettings {
    fn default() -> Self {
        SubsetSettings { n: 1000, p0: 0.1, spread: 1.0, max_levels: 20, seed: 1 }
    }
}

/// Estimate P(b ≥ 0) of `ls` by subset simulation.
pub fn estimate(ls: &dyn LimitState, s: &SubsetSettings) -> Estimate {
    let d = ls.dim();
    let per_chain = (1.0 / s.p0).round() as usize;
    let seeds_n = s.n / per_chain;
    assert!(seeds_n >= 1 && seeds_n * per_chain == s.n, "n must be a multiple of 1/p0");
    let mut points: Vec<Vec<f64>> = (0..s.n)
        .map(|i| {
            let mut r = stream(s.seed, "subset:level0", i as u64);
            (0..d).map(|_| StandardNormal.sample(&mut r)).collect()
        })
        .collect();
    let mut bad = ls.badness(&points);
    let mut evaluations = s.n as u64;
    // Chains of the current level, as indices into `points` (chain-major):
    // empty at level 0 (independent draws).
    let mut chains: Vec<Vec<usize>> = Vec::new();
    let (mut log_p, mut var, mut sum_delta, mut ess) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut levels = Vec::new();
    for level in 0..=s.max_levels {
        let mut order: Vec<usize> = (0..s.n).collect();
        order.sort_by(|&a, &b| bad[b].total_cmp(&bad[a]));
        let threshold = bad[order[seeds_n - 1]];
        let last = threshold >= 0.0 || level == s.max_levels;
        let c = if last { 0.0 } else { threshold };
        let hits: Vec<bool> = bad.iter().map(|&b| b >= c).collect();
        let n_hit = hits.iter().filter(|&&h| h).count();
        let p_j = if last { n_hit as f64 / s.n as f64 } else { s.p0 };
        let gamma = chain_correlation(&chains, &hits, p_j);
        if p_j > 0.0 {
            let d2 = (1.0 - p_j) / (p_j * s.n as f64) * (1.0 + gamma);
            var += d2;
            sum_delta += d2.sqrt();
        }
        ess += s.n as f64 / (1.0 + gamma);
        log_p += p_j.ln();
        if last {
            let p = log_p.exp();
            // Between the bounds: levels uncorrelated (Au & Beck's, too
            // narrow: 88–90 % coverage measured) and fully correlated (too
            // wide: 99.5 %); their geometric mean covers as stated (tests).
            let cov = (var.sqrt() * sum_delta).sqrt();
            return Estimate {
                probability: p,
                cov,
                ci95: lognormal_ci(p, cov),
                evaluations,
                effective_samples: ess,
                levels,
            };
        }
        levels.push(c);
        // The next level: a chain of `per_chain` states from each of the
        // `seeds_n` worst points, all chains stepping together.
        let seeds: Vec<usize> = order[..seeds_n].to_vec();
        let mut next_points: Vec<Vec<f64>> = Vec::with_capacity(s.n);
        let mut next_bad: Vec<f64> = Vec::with_capacity(s.n);
        let mut current: Vec<Vec<f64>> = seeds.iter().map(|&i| points[i].clone()).collect();
        let mut current_bad: Vec<f64> = seeds.iter().map(|&i| bad[i]).collect();
        let mut rngs: Vec<_> =
            (0..seeds_n).map(|k| stream(s.seed, &format!("subset:chain{}", level + 1), k as u64)).collect();
        let mut chain_rows: Vec<Vec<Vec<f64>>> = vec![Vec::new(); seeds_n];
        let mut chain_bad: Vec<Vec<f64>> = vec![Vec::new(); seeds_n];
        for step in 0..per_chain {
            if step > 0 {
                let candidates: Vec<Vec<f64>> = current
                    .iter()
                    .zip(rngs.iter_mut())
                    .map(|(u, r)| {
                        u.iter()
                            .map(|&x| {
                                let xi: f64 = StandardNormal.sample(r);
                                let y = s.spread.mul_add(xi, x);
                                let ratio = (-0.5 * (y * y - x * x)).exp();
                                if r.random::<f64>() < ratio {
                                    y
                                } else {
                                    x
                                }
                            })
                            .collect()
                    })
                    .collect();
                let cb = ls.badness(&candidates);
                evaluations += candidates.len() as u64;
                for k in 0..seeds_n {
                    if cb[k] >= c {
                        current[k] = candidates[k].clone();
                        current_bad[k] = cb[k];
                    }
                }
            }
            for k in 0..seeds_n {
                chain_rows[k].push(current[k].clone());
                chain_bad[k].push(current_bad[k]);
            }
        }
        chains.clear();
        for k in 0..seeds_n {
            let start = next_points.len();
            next_points.append(&mut chain_rows[k]);
            next_bad.append(&mut chain_bad[k]);
            chains.push((start..next_points.len()).collect());
        }
        points = next_points;
        bad = next_bad;
    }
    unreachable!("the last level returns")
}

/// `γ` of Au & Beck's Eq. 29: `2 Σ_{k=1}^{Ns-1} (1 - k/Ns) ρ(k)` from the
/// correlation of the indicator `hits` along `chains` (0 for independent
/// draws).
fn chain_correlation(chains: &[Vec<usize>], hits: &[bool], p: f64) -> f64 {
    let Some(ns) = chains.first().map(Vec::len) else { return 0.0 };
    let nc = chains.len();
    let r = |k: usize| -> f64 {
        let mut s = 0.0;
        for ch in chains {
            for l in 0..ns - k {
                s += (hits[ch[l]] & hits[ch[l + k]]) as u8 as f64;
            }
        }
        s / ((ns - k) * nc) as f64 - p * p
    };
    let r0 = r(0);
    if !(r0 > 0.0) {
        return 0.0;
    }
    (1..ns).map(|k| 2.0 * (1.0 - k as f64 / ns as f64) * r(k) / r0).sum::<f64>().max(0.0)
}

#[cfg(test)]
mod tests {
    use super::super::analytic::{assert_covers_50_seeds, linear, within_999, Parabolic};
    use super::super::normal_tail;
    use super::*;

    #[test]
    fn linear_limit_states_in_2_and_10_dimensions() {
        for (dim, beta) in [(2, 3.09), (10, 3.09), (2, 4.75), (10, 4.75)] {
            let want = normal_tail(beta);
            let ls = linear(dim, beta);
            let e = estimate(&ls, &SubsetSettings { n: 2000, seed: 3, ..Default::default() });
            assert_eq!(e.evaluations, ls.calls.get(), "every limit-state call is counted");
            assert!(within_999(&e, want, true), "d {dim} β {beta}: {e:?} vs {want:e}");
            assert!(e.cov < 0.6, "d {dim} β {beta}: cov {}", e.cov);
            // ppm level in a few thousand calls instead of millions.
            assert!(e.evaluations < 20_000, "{}", e.evaluations);
        }
    }

    #[test]
    fn a_parabolic_limit_state_at_1e_5() {
        let ls = Parabolic { beta: 4.0, kappa: 0.1 };
        let want = ls.exact();
        assert!((5e-6..5e-5).contains(&want), "{want:e}");
        let e = estimate(&ls, &SubsetSettings { n: 2000, seed: 9, ..Default::default() });
        assert!(within_999(&e, want, true), "{e:?} vs {want:e}");
    }

    /// Across 50 seeds the intervals cover the true 1e-3 and 1e-6 values at
    /// a rate consistent with 95 %, and the mean of the estimates is within
    /// its own standard error of the truth (unbiased). Seeds are fixed, so
    /// the test cannot flake; a true 95 % coverage gives 43 or more of 50
    /// with probability 0.99.
    #[test]
    fn intervals_cover_and_the_estimator_is_unbiased() {
        for beta in [3.09, 4.75] {
            assert_covers_50_seeds(&format!("β {beta}"), normal_tail(beta), |seed| {
                estimate(&linear(4, beta), &SubsetSettings { n: 1000, seed, ..Default::default() })
            });
        }
    }
}
