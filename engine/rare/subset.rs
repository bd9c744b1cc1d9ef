//! Subset simulation (S.-K. Au & J. L. Beck, "Estimation of small failure
//! probabilities in high dimensions by subset simulation", *Probabilistic
//! Engineering Mechanics* 16 (2001) 263–277), with adaptive conditional
//! sampling (I. Papaioannou, W. Betz, K. Zwirglmaier & D. Straub, "MCMC
//! algorithms for subset simulation", *Probabilistic Engineering Mechanics*
//! 41 (2015) 89–103) in standard normal space.
//!
//! Level 0 draws `n` points from N(0, I) and learns each failure mode's
//! scale from them ([`ModeScales`]); the levels climb the scaled badness
//! `max_k g_k/s_k`. Each level keeps the `p0·n` worst points (largest
//! badness); their smallest badness is the next threshold `c`, and from
//! each a Markov chain of `1/p0` states samples the conditional
//! distribution given `b ≥ c`. A step proposes `ρ_k u_k + σ_k ξ_k`
//! (`σ_k = min(1, λ σ̂_k)`, `σ̂_k` the seeds' spread in component k,
//! `ρ_k = sqrt(1 - σ_k²)`), a draw of N(0, I) given `u` that needs no
//! per-component accept step, and keeps it if its badness is still `≥ c`;
//! `ln λ` moves after each step toward an acceptance rate of 0.44. Modified
//! Metropolis with a fixed spread (the method before) took small steps in
//! the components the failure region is narrow in and left its chains
//! where they started. The chains advance together, one batch of
//! candidates per step. The levels stop when at least `p0·n` points fail
//! (`b ≥ 0`): `P = p0^m · n_fail/n`.
//!
//! The coefficient of variation is built from Au & Beck's per level,
//! `δ_j² = (1 - p_j)/(p_j n) · (1 + γ_j)`, with `γ_j` from the correlation of
//! the failure indicator along the chains (their Eq. 29). Taking the levels
//! as uncorrelated, `δ = sqrt(Σ δ_j²)`, is a lower bound, and so is the
//! geometric mean of the two bounds used before: on a failure region
//! aligned with one input (the two-scale test in `rare/mod.rs`) its
//! intervals covered 179 and 180 of 200 seeds (n = 1000, 2000). The estimate
//! takes the levels as fully correlated, `δ = Σ δ_j`, Au & Beck's
//! conservative bound: 194 and 196 of 200 there, 200 of 200 on a linear
//! limit state at β = 4. The 95 % interval is lognormal with that `δ`.
//!
//! With `target_rel_ci`, independent replicates (their own chain streams)
//! follow until the combined interval is that tight or the next replicate
//! would pass the budget: `P = mean(P_r)`, `Var = Σ (δ_r P_r)² / R²`.

use rand_distr::{Distribution, StandardNormal};

use super::{lognormal_ci, rel_half_width, stream, Estimate, HistoryPoint, LimitState, ModeScales, Stage, Stop};

/// The acceptance rate adaptive conditional sampling steers toward
/// (Papaioannou et al. 2015: near-optimal for the conditional chains).
pub const TARGET_ACCEPTANCE: f64 = 0.44;

/// How one level of a subset simulation went (`summary.json`'s
/// `estimator.level_stats`): the diagnostics that tell a reader whether to
/// trust its chains.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LevelStats {
    /// The threshold the level's points set (the scaled badness; 0 at the last level).
    pub threshold: f64,
    /// The share of the chains' candidates kept (none at level 0: direct draws).
    pub acceptance: Option<f64>,
    /// The proposal-spread scale λ the adaptation ended at (none at level 0).
    pub spread_scale: Option<f64>,
    /// Au & Beck's γ of the level's indicator along its chains (0 at level 0).
    pub gamma: f64,
    /// How many chains (distinct seeds; at level 0, draws) hold a failing point.
    pub chains_failing: u64,
}

impl LevelStats {
    /// Level 0: direct draws, no chains.
    fn direct() -> Self {
        LevelStats { threshold: 0.0, acceptance: None, spread_scale: None, gamma: 0.0, chains_failing: 0 }
    }
}

/// Settings of a subset simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubsetSettings {
    /// Points per level.
    pub n: usize,
    /// Conditional probability per level (`1/p0` must be whole).
    pub p0: f64,
    /// The starting scale λ of the adaptive conditional sampling's proposal
    /// spreads (Papaioannou et al.'s recommended 0.6).
    pub spread: f64,
    /// Levels at most.
    pub max_levels: usize,
    /// Seed of every stream (`subset:level0`, `subset:chain<level>`; replicate
    /// `r > 0` prefixes `r<r>:`).
    pub seed: u64,
    /// Evaluations at most: no replicate starts that the last one's cost
    /// would take past it (the first always runs).
    pub budget: u64,
    /// Run replicates until the 95 % half-width is at most this fraction of
    /// the estimate; `None`: one replicate.
    pub target_rel_ci: Option<f64>,
}

impl Default for SubsetSettings {
    fn default() -> Self {
        SubsetSettings { n: 1000, p0: 0.1, spread: 0.6, max_levels: 20, seed: 1, budget: u64::MAX, target_rel_ci: None }
    }
}

/// Estimate P(b ≥ 0) of `ls` by subset simulation: one replicate, or
/// replicates until `target_rel_ci` or the budget.
pub fn estimate<L: LimitState>(ls: &mut L, s: &SubsetSettings) -> Result<Estimate, L::Error> {
    let mut first = replicate(ls, s, 0, s.budget)?;
    let Some(target) = s.target_rel_ci.filter(|_| first.stopped_because != Stop::Runs) else { return Ok(first) };
    let (mut sum_p, mut sum_var) = (first.probability, (first.cov * first.probability).powi(2));
    let (mut evaluations, mut ess, mut last_cost) = (first.evaluations, first.effective_samples, first.evaluations);
    let mut history = std::mem::take(&mut first.history);
    let mut failures = std::mem::take(&mut first.failures);
    let mut r = 1u64;
    let combined = |sum_p: f64, sum_var: f64, r: u64| {
        let p = sum_p / r as f64;
        let cov = if p > 0.0 { sum_var.sqrt() / r as f64 / p } else { f64::INFINITY };
        (p, cov, lognormal_ci(p, cov))
    };
    let stopped_because = loop {
        let (p, _, ci95) = combined(sum_p, sum_var, r);
        if rel_half_width(p, ci95) <= target {
            break Stop::TargetRelCi;
        }
        if evaluations.saturating_add(last_cost) > s.budget {
            break Stop::Runs;
        }
        let mut e = replicate(ls, s, r, s.budget - evaluations)?;
        if e.stopped_because == Stop::Runs {
            // Cut by the budget before its failure level: its runs count,
            // its bound does not join the replicates' mean.
            evaluations += e.evaluations;
            break Stop::Runs;
        }
        for h in &mut e.history {
            h.evaluations += evaluations;
        }
        r += 1;
        failures.append(&mut e.failures);
        sum_p += e.probability;
        sum_var += (e.cov * e.probability).powi(2);
        evaluations += e.evaluations;
        ess += e.effective_samples;
        last_cost = e.evaluations;
        let (p, _, ci95) = combined(sum_p, sum_var, r);
        history.append(&mut e.history);
        history.push(HistoryPoint { evaluations, probability: p, ci95 });
    };
    let (probability, cov, ci95) = combined(sum_p, sum_var, r);
    Ok(Estimate {
        probability,
        cov,
        ci95,
        evaluations,
        effective_samples: ess,
        levels: first.levels,
        proposal: Vec::new(),
        scales: std::mem::take(&mut first.scales),
        level_stats: std::mem::take(&mut first.level_stats),
        failures,
        form: None,
        stopped_because,
        history,
    })
}

/// Replicate `r` of a subset simulation, within `budget` evaluations. Its
/// history has the estimate of each level's `P(b ≥ c_j)` and then the final
/// one, with evaluations counted from the replicate's start ([`estimate`]
/// offsets them). When the next level would pass the budget before the
/// failure level is reached, it stops (`Stop::Runs`) with the last level's
/// `P(b ≥ c_j)`: an upper bound on P(fail), its interval `[0, upper end]`.
fn replicate<L: LimitState>(ls: &mut L, s: &SubsetSettings, r: u64, budget: u64) -> Result<Estimate, L::Error> {
    let name = |stage: String| if r == 0 { stage } else { format!("r{r}:{stage}") };
    let d = ls.dim();
    let per_chain = (1.0 / s.p0).round() as usize;
    let seeds_n = s.n / per_chain;
    assert!(seeds_n >= 1 && seeds_n * per_chain == s.n, "n must be a multiple of 1/p0");
    let mut points: Vec<Vec<f64>> = (0..s.n)
        .map(|i| {
            let mut g = stream(s.seed, &name("subset:level0".into()), i as u64);
            (0..d).map(|_| StandardNormal.sample(&mut g)).collect()
        })
        .collect();
    // Each mode on its own scale, learned from these direct draws.
    let modes = ls.modes(&points, Stage::at(0))?;
    let scales = ModeScales::learn(&modes);
    let mut bad = scales.badness(&modes);
    let mut evaluations = s.n as u64;
    // Chains of the current level, as indices into `points` (chain-major):
    // empty at level 0 (independent draws).
    let mut chains: Vec<Vec<usize>> = Vec::new();
    let (mut log_p, mut sum_delta, mut ess) = (0.0f64, 0.0f64, 0.0f64);
    let mut levels = Vec::new();
    let mut level_stats: Vec<LevelStats> = Vec::new();
    let mut history = Vec::new();
    let mut failures = Vec::new();
    for level in 0..=s.max_levels {
        // Every state of the level is a sample of N(0, I) given `b ≥ c_j`,
        // so the failing ones are samples given failure.
        failures.extend(points.iter().zip(&bad).filter(|(_, &b)| b >= 0.0).map(|(u, _)| (u.clone(), 1.0)));
        let mut order: Vec<usize> = (0..s.n).collect();
        order.sort_by(|&a, &b| bad[b].total_cmp(&bad[a]));
        let threshold = bad[order[seeds_n - 1]];
        let last = threshold >= 0.0 || level == s.max_levels;
        let c = if last { 0.0 } else { threshold };
        let hits: Vec<bool> = bad.iter().map(|&b| b >= c).collect();
        let n_hit = hits.iter().filter(|&&h| h).count();
        let p_j = if last { n_hit as f64 / s.n as f64 } else { s.p0 };
        let gamma = chain_correlation(&chains, &hits, p_j);
        if level == 0 {
            level_stats.push(LevelStats::direct());
        }
        let stats = level_stats.last_mut().expect("one per level");
        stats.threshold = c;
        stats.gamma = gamma;
        stats.chains_failing = if chains.is_empty() {
            bad.iter().filter(|&&b| b >= 0.0).count() as u64
        } else {
            chains.iter().filter(|ch| ch.iter().any(|&i| bad[i] >= 0.0)).count() as u64
        };
        if p_j > 0.0 {
            let d2 = (1.0 - p_j) / (p_j * s.n as f64) * (1.0 + gamma);
            sum_delta += d2.sqrt();
        }
        ess += s.n as f64 / (1.0 + gamma);
        log_p += p_j.ln();
        let p = log_p.exp();
        // The levels fully correlated: the conservative bound (module
        // docs: the narrower ones covered 90 % of 200 seeds).
        let cov = sum_delta;
        history.push(HistoryPoint { evaluations, probability: p, ci95: lognormal_ci(p, cov) });
        if last {
            return Ok(Estimate {
                probability: p,
                cov,
                ci95: lognormal_ci(p, cov),
                evaluations,
                effective_samples: ess,
                levels,
                proposal: Vec::new(),
                scales: scales.0.clone(),
                level_stats,
                failures,
                form: None,
                stopped_because: Stop::Complete,
                history,
            });
        }
        levels.push(c);
        if evaluations + (s.n - seeds_n) as u64 > budget {
            return Ok(Estimate {
                probability: p,
                cov,
                ci95: [0.0, lognormal_ci(p, cov)[1]],
                evaluations,
                effective_samples: ess,
                levels,
                proposal: Vec::new(),
                scales: scales.0.clone(),
                level_stats,
                failures,
                form: None,
                stopped_because: Stop::Runs,
                history,
            });
        }
        let next = next_level(ls, s, &scales, (&points, &bad), &order[..seeds_n], c, (r, level))?;
        evaluations += next.evaluations;
        level_stats.push(next.stats);
        chains = next.chains;
        let (next_points, next_bad) = (next.points, next.bad);
        points = next_points;
        bad = next_bad;
    }
    unreachable!("the last level returns")
}

/// One level of a subset simulation: its states (chain-major), their
/// badness, the chains as indices into them, the level's statistics and
/// the evaluations it took.
struct NextLevel {
    points: Vec<Vec<f64>>,
    bad: Vec<f64>,
    chains: Vec<Vec<usize>>,
    stats: LevelStats,
    evaluations: u64,
}

/// The level after threshold `c` of replicate `r`: a chain of `per_chain` states from each of the
/// `seeds_n` worst points, all chains stepping together, by adaptive
/// conditional sampling (Papaioannou, Betz, Zwirglmaier & Straub,
/// Probabilistic Engineering Mechanics 41, 2015): the candidate
/// `ρ_k u_k + σ_k ξ_k`, `σ_k = min(1, λ σ̂_k)` with `σ̂_k` the seeds'
/// spread in component k and `ρ_k = sqrt(1 - σ_k²)`, is a draw of
/// N(0, I) given `u`, kept when its badness is still `≥ c`; after
/// each step `ln λ` moves by `(â - 0.44)/sqrt(i)` toward an
/// acceptance rate of 0.44.
fn next_level<L: LimitState>(
    ls: &mut L,
    s: &SubsetSettings,
    scales: &ModeScales,
    (points, bad): (&[Vec<f64>], &[f64]),
    seeds: &[usize],
    c: f64,
    (r, level): (u64, usize),
) -> Result<NextLevel, L::Error> {
    let name = |stage: String| if r == 0 { stage } else { format!("r{r}:{stage}") };
    let (d, seeds_n) = (ls.dim(), seeds.len());
    let per_chain = (1.0 / s.p0).round() as usize;
    let mut evaluations = 0u64;
    let spread_of = |k: usize| {
        let m = seeds.iter().map(|&i| points[i][k]).sum::<f64>() / seeds_n as f64;
        let v = seeds.iter().map(|&i| (points[i][k] - m).powi(2)).sum::<f64>() / (seeds_n.max(2) - 1) as f64;
        if v > 0.0 {
            v.sqrt()
        } else {
            1.0
        }
    };
    let seed_spread: Vec<f64> = (0..d).map(spread_of).collect();
    let mut next_points: Vec<Vec<f64>> = Vec::with_capacity(s.n);
    let mut next_bad: Vec<f64> = Vec::with_capacity(s.n);
    let mut current: Vec<Vec<f64>> = seeds.iter().map(|&i| points[i].clone()).collect();
    let mut current_bad: Vec<f64> = seeds.iter().map(|&i| bad[i]).collect();
    let mut rngs: Vec<_> =
        (0..seeds_n).map(|k| stream(s.seed, &name(format!("subset:chain{}", level + 1)), k as u64)).collect();
    let mut chain_rows: Vec<Vec<Vec<f64>>> = vec![Vec::new(); seeds_n];
    let mut chain_bad: Vec<Vec<f64>> = vec![Vec::new(); seeds_n];
    let mut ln_lambda = s.spread.ln();
    let (mut accepted, mut proposed) = (0u64, 0u64);
    for step in 0..per_chain {
        if step > 0 {
            let sigma: Vec<f64> = seed_spread.iter().map(|sd| (ln_lambda.exp() * sd).min(1.0)).collect();
            let candidates: Vec<Vec<f64>> = current
                .iter()
                .zip(rngs.iter_mut())
                .map(|(u, r)| {
                    u.iter()
                        .zip(&sigma)
                        .map(|(&x, &sg)| {
                            let xi: f64 = StandardNormal.sample(r);
                            (1.0 - sg * sg).sqrt().mul_add(x, sg * xi)
                        })
                        .collect()
                })
                .collect();
            let cb = scales.badness(&ls.modes(&candidates, Stage::at(level as u32 + 1))?);
            evaluations += candidates.len() as u64;
            let mut kept = 0u64;
            for (k, (cand, b)) in candidates.into_iter().zip(cb).enumerate() {
                if b >= c {
                    current[k] = cand;
                    current_bad[k] = b;
                    kept += 1;
                }
            }
            accepted += kept;
            proposed += seeds_n as u64;
            ln_lambda += (kept as f64 / seeds_n as f64 - TARGET_ACCEPTANCE) / (step as f64).sqrt();
        }
        for k in 0..seeds_n {
            chain_rows[k].push(current[k].clone());
            chain_bad[k].push(current_bad[k]);
        }
    }
    let stats = LevelStats {
        threshold: c,
        acceptance: (proposed > 0).then(|| accepted as f64 / proposed as f64),
        spread_scale: Some(ln_lambda.exp()),
        gamma: 0.0,
        chains_failing: 0,
    };
    let mut chains = Vec::with_capacity(seeds_n);
    for k in 0..seeds_n {
        let start = next_points.len();
        next_points.append(&mut chain_rows[k]);
        next_bad.append(&mut chain_bad[k]);
        chains.push((start..next_points.len()).collect());
    }
    Ok(NextLevel { points: next_points, bad: next_bad, chains, stats, evaluations })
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
            let mut ls = linear(dim, beta);
            let e = estimate(&mut ls, &SubsetSettings { n: 2000, seed: 3, ..Default::default() }).unwrap();
            assert_eq!(e.evaluations, ls.calls, "every limit-state call is counted");
            assert_eq!(e.stopped_because, Stop::Complete);
            assert!(within_999(&e, want, true), "d {dim} β {beta}: {e:?} vs {want:e}");
            assert!(e.cov < 0.8, "d {dim} β {beta}: cov {}", e.cov);
            // ppm level in a few thousand calls instead of millions.
            assert!(e.evaluations < 20_000, "{}", e.evaluations);
        }
    }

    #[test]
    fn a_parabolic_limit_state_at_1e_5() {
        let mut ls = Parabolic { beta: 4.0, kappa: 0.1 };
        let want = ls.exact();
        assert!((5e-6..5e-5).contains(&want), "{want:e}");
        let e = estimate(&mut ls, &SubsetSettings { n: 2000, seed: 9, ..Default::default() }).unwrap();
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
                estimate(&mut linear(4, beta), &SubsetSettings { n: 1000, seed, ..Default::default() }).unwrap()
            });
        }
    }

    /// With a target, replicates follow until the combined interval is that
    /// tight (or the budget ends), and the stopped intervals still cover.
    #[test]
    fn a_target_adds_replicates_until_it_is_met() {
        let want = normal_tail(4.75);
        let s =
            |seed| SubsetSettings { n: 1000, seed, target_rel_ci: Some(0.4), budget: 200_000, ..Default::default() };
        let e = estimate(&mut linear(4, 4.75), &s(1)).unwrap();
        assert_eq!(e.stopped_because, Stop::TargetRelCi);
        assert!(e.rel_half_width() <= 0.4, "{e:?}");
        let one = estimate(&mut linear(4, 4.75), &SubsetSettings { target_rel_ci: None, ..s(1) }).unwrap();
        assert!(e.evaluations > one.evaluations, "more than one replicate: {} vs {}", e.evaluations, one.evaluations);
        assert_covers_50_seeds("replicates to 40 %", want, |seed| estimate(&mut linear(4, 4.75), &s(seed)).unwrap());
        // A budget shorter than one replicate stops at the level it reached,
        // within the budget: the first level (its n draws) always runs, and
        // the estimate is that level's probability, an upper bound.
        let poor = SubsetSettings { budget: 1, ..s(1) };
        let e = estimate(&mut linear(4, 4.75), &poor).unwrap();
        assert_eq!((e.stopped_because, e.evaluations), (Stop::Runs, 1000));
        assert_eq!(e.ci95[0], 0.0);
        assert!(e.probability > 1e-6, "an upper bound on P(fail) ≈ 1e-6: {e:?}");
        let some = SubsetSettings { budget: 2500, ..s(1) };
        let e = estimate(&mut linear(4, 4.75), &some).unwrap();
        assert!(e.evaluations <= 2500 && e.stopped_because == Stop::Runs, "{e:?}");
    }
}
