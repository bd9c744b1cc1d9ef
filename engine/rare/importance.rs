//! Adaptive importance sampling: a Gaussian proposal N(c, diag(σ²)) in
//! standard normal space whose centre and spreads are found by the
//! cross-entropy method
//! (R. Rubinstein & D. Kroese, *The Cross-Entropy Method*, Springer 2004;
//! for reliability: N. Kurtz & J. Song, *Structural Safety* 42 (2013)
//! 35–44). It needs no gradient, so a badness with kinks or jumps (a slider
//! that snaps into contact) does not throw it off, as it did the FORM
//! design-point search first tried here.
//!
//! Each search stage draws from the proposal, keeps the fraction ρ of worst
//! points (or every failure once at least ρ fail) and moves the proposal to
//! their mean and spread, weighted by the likelihood ratio to N(0, I)
//! ([`search`]). The draws then come from the proposal in batches; each
//! carries `w = φ(u)/q(u)`, and `P = mean(w·1[b ≥ 0])` over
//! the draws only (the search points are not reused, so the estimate is
//! unbiased whatever the centre), with its standard error, a normal 95 %
//! interval (clamped at 0) and the effective sample size `(Σw)²/Σw²` of the
//! failures. After each batch the estimate is checked against
//! `target_rel_ci` and the run budget; the search spends at most half the
//! budget.

use crate::stats::intervals::Z95;
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};

use super::{rel_half_width, stream, Estimate, HistoryPoint, LimitState, ModeScales, Stage, Stop};

/// Settings of an importance-sampling estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImportanceSettings {
    /// Evaluations at most, the search included (which takes at most half).
    pub budget: u64,
    /// Points per search stage and per batch of draws (the target is
    /// checked after each batch).
    pub block: usize,
    /// Stop once the 95 % half-width is at most this fraction of the
    /// estimate; `None`: use the whole budget.
    pub target_rel_ci: Option<f64>,
    /// The elite fraction ρ of each search stage.
    pub rho: f64,
    /// Search stages at most.
    pub max_stages: usize,
    /// Gaussians in the proposal (chosen default 2: the slider has two
    /// failure regions, contact and instability; a unimodal failure region
    /// gets two nearby ones).
    pub components: usize,
    /// Seed of the streams (`importance:search<k>`, `importance:sample`).
    pub seed: u64,
}

impl Default for ImportanceSettings {
    fn default() -> Self {
        ImportanceSettings {
            budget: 2000,
            block: 200,
            target_rel_ci: None,
            rho: 0.1,
            max_stages: 20,
            components: 2,
            seed: 1,
        }
    }
}

/// One Gaussian of the proposal: N(c, diag(σ²)) with weight `share`.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// Its weight in the mixture.
    pub share: f64,
    /// Centre `c`.
    pub centre: Vec<f64>,
    /// Standard deviations `σ`, kept in [`SPREAD_RANGE`].
    pub spread: Vec<f64>,
}

impl Component {
    /// `ln N(u; c, diag(σ²))` without the `-d/2 ln 2π` every density shares.
    fn ln_density(&self, u: &[f64]) -> f64 {
        let mut l = 0.0;
        for ((&x, &c), &s) in u.iter().zip(&self.centre).zip(&self.spread) {
            let z = (x - c) / s;
            l -= 0.5 * z * z + s.ln();
        }
        l
    }
}

/// The proposal: a mixture of Gaussians in standard normal space, so that
/// failure regions in different directions (the slider's contact at high
/// bias and its instability at low pitch stiffness) are each sampled.
#[derive(Clone, Debug, PartialEq)]
pub struct Proposal {
    /// The components, shares summing to 1.
    pub components: Vec<Component>,
}

/// The range the cross-entropy update may give each `σ_i` (chosen). Never
/// narrower than N(0, I): a narrower proposal's weights grow without bound
/// in its tails, and its intervals under-cover (measured with a floor of
/// 0.3: 37 of 50 intervals covered at 10⁻³ in 2 dimensions). Wider, to 1.5,
/// where the failures spread out more than the nominal distribution.
pub const SPREAD_RANGE: (f64, f64) = (1.0, 1.5);

/// EM iterations of each mixture fit.
const EM_ITERATIONS: usize = 30;

impl Proposal {
    /// N(0, I) in `d` dimensions.
    pub fn standard(d: usize) -> Self {
        Proposal { components: vec![Component { share: 1.0, centre: vec![0.0; d], spread: vec![1.0; d] }] }
    }

    /// `block` points from the stream `stage`, numbered from `from`: each
    /// picks its component, then its coordinates.
    pub fn draw(&self, seed: u64, stage: &str, from: u64, block: usize) -> Vec<Vec<f64>> {
        (from..from + block as u64)
            .map(|i| {
                let mut r = stream(seed, stage, i);
                let pick: f64 = r.random();
                let mut acc = 0.0;
                let k = self
                    .components
                    .iter()
                    .position(|c| {
                        acc += c.share;
                        pick < acc
                    })
                    .unwrap_or(self.components.len() - 1);
                let c = &self.components[k];
                c.centre
                    .iter()
                    .zip(&c.spread)
                    .map(|(&m, &s)| {
                        let z: f64 = StandardNormal.sample(&mut r);
                        s.mul_add(z, m)
                    })
                    .collect()
            })
            .collect()
    }

    /// The likelihood ratio `φ(u)/q(u)` of N(0, I) to this proposal.
    pub fn ratio(&self, u: &[f64]) -> f64 {
        let ln_phi = -0.5 * u.iter().map(|x| x * x).sum::<f64>();
        let ln: Vec<f64> = self.components.iter().map(|c| c.share.ln() + c.ln_density(u)).collect();
        let top = ln.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ln_q = top + ln.iter().map(|l| (l - top).exp()).sum::<f64>().ln();
        (ln_phi - ln_q).exp()
    }

    /// The mixture of `k` components fitted to the weighted points `elite`
    /// by EM (diagonal spreads clamped to [`SPREAD_RANGE`]), started from the
    /// heaviest point and then, for each further component, the point
    /// farthest from the centres so far.
    fn fit(elite: &[(&Vec<f64>, f64)], k: usize) -> Self {
        let d = elite[0].0.len();
        let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
        let heaviest = elite.iter().max_by(|a, b| a.1.total_cmp(&b.1)).expect("elite is not empty");
        let mut centres = vec![heaviest.0.clone()];
        while centres.len() < k.min(elite.len()) {
            let far = elite
                .iter()
                .max_by(|a, b| {
                    let m = |u: &[f64]| centres.iter().map(|c| dist2(u, c)).fold(f64::INFINITY, f64::min);
                    m(a.0).total_cmp(&m(b.0))
                })
                .expect("elite is not empty");
            centres.push(far.0.clone());
        }
        let n = centres.len();
        let mut q = Proposal {
            components: centres
                .into_iter()
                .map(|c| Component { share: 1.0 / n as f64, centre: c, spread: vec![1.0; d] })
                .collect(),
        };
        for _ in 0..EM_ITERATIONS {
            // Responsibilities times the point weights.
            let resp: Vec<Vec<f64>> = elite
                .iter()
                .map(|(u, w)| {
                    let ln: Vec<f64> = q.components.iter().map(|c| c.share.ln() + c.ln_density(u)).collect();
                    let top = ln.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let e: Vec<f64> = ln.iter().map(|l| (l - top).exp()).collect();
                    let sum: f64 = e.iter().sum();
                    e.iter().map(|x| w * x / sum).collect()
                })
                .collect();
            let total: f64 = resp.iter().flatten().sum();
            for (j, c) in q.components.iter_mut().enumerate() {
                let rj: f64 = resp.iter().map(|r| r[j]).sum();
                if !(rj > 0.0) {
                    c.share = 0.0;
                    continue;
                }
                c.share = rj / total;
                for i in 0..d {
                    let m = elite.iter().zip(&resp).map(|((u, _), r)| r[j] * u[i]).sum::<f64>() / rj;
                    let v = elite.iter().zip(&resp).map(|((u, _), r)| r[j] * (u[i] - m).powi(2)).sum::<f64>() / rj;
                    c.centre[i] = m;
                    c.spread[i] = v.sqrt().clamp(SPREAD_RANGE.0, SPREAD_RANGE.1);
                }
            }
            q.components.retain(|c| c.share > 0.0);
        }
        q
    }
}

/// The cross-entropy search for the proposal and the evaluations it used:
/// from N(0, I), each stage draws `block` points of the current proposal,
/// takes the level `γ = min(0, (1-ρ) quantile of b)` and fits the mixture
/// of `components` Gaussians to the points with `b ≥ γ`, weighted by their
/// likelihood ratio to N(0, I) (Kurtz & Song 2013). It ends once `γ`
/// reaches 0 (the proposal then matches the failures), or when another
/// stage would pass half the budget.
pub fn search<L: LimitState>(ls: &mut L, s: &ImportanceSettings) -> Result<(Proposal, ModeScales, u64), L::Error> {
    let d = ls.dim();
    let mut q = Proposal::standard(d);
    let mut calls = 0u64;
    let mut scales: Option<ModeScales> = None;
    for stage in 0..s.max_stages {
        if calls + s.block as u64 > s.budget / 2 {
            break;
        }
        let points = q.draw(s.seed, &format!("importance:search{stage}"), 0, s.block);
        // The first stage draws from N(0, I): each mode's scale comes from it.
        let modes = ls.modes(&points, Stage::at(0))?;
        let b = scales.get_or_insert_with(|| ModeScales::learn(&modes)).badness(&modes);
        calls += points.len() as u64;
        let mut order: Vec<usize> = (0..b.len()).collect();
        order.sort_by(|&i, &j| b[j].total_cmp(&b[i]));
        let elite_n = ((s.rho * b.len() as f64).ceil() as usize).clamp(1, b.len());
        let gamma = b[order[elite_n - 1]].min(0.0);
        let elite: Vec<(&Vec<f64>, f64)> = points
            .iter()
            .zip(&b)
            .filter(|(_, &bi)| bi >= gamma)
            .map(|(u, _)| (u, q.ratio(u)))
            .filter(|(_, w)| *w > 0.0 && w.is_finite())
            .collect();
        if !elite.is_empty() {
            q = Proposal::fit(&elite, s.components);
        }
        if gamma >= 0.0 {
            break;
        }
    }
    // No stage ran (a budget below two blocks): every mode on scale 1.
    Ok((q, scales.unwrap_or(ModeScales(Vec::new())), calls))
}

/// The running sums of the weighted failure indicator.
#[derive(Default)]
struct Sums {
    n: f64,
    w: f64,
    w2: f64,
}

impl Sums {
    /// Estimate, 95 % interval (normal, clamped at 0) and effective failures.
    fn estimate(&self) -> (f64, f64, [f64; 2], f64) {
        let p = self.w / self.n;
        let var = (self.w2 / self.n - p * p).max(0.0) / (self.n - 1.0).max(1.0);
        let se = var.sqrt();
        let ess = if self.w2 > 0.0 { self.w * self.w / self.w2 } else { 0.0 };
        (p, se, [(p - Z95 * se).max(0.0), p + Z95 * se], ess)
    }
}

/// Estimate P(b ≥ 0) of `ls` by importance sampling about the
/// cross-entropy centre, in batches of `block` draws until the target or
/// the budget is reached. Only the draws count in the estimate.
pub fn estimate<L: LimitState>(ls: &mut L, s: &ImportanceSettings) -> Result<Estimate, L::Error> {
    let (q, scales, search_calls) = search(ls, s)?;
    sample(ls, s, &q, &scales, search_calls)
}

/// Draw from the proposal `q` in batches of `block` (stream
/// `importance:sample`) until `target_rel_ci` or the budget, `search_calls`
/// of which are spent: the estimate `mean(w·1[b ≥ 0])`, `w = φ(u)/q(u)`
/// (unbiased whatever `q`, as long as it covers the failures).
pub fn sample<L: LimitState>(
    ls: &mut L,
    s: &ImportanceSettings,
    q: &Proposal,
    scales: &ModeScales,
    search_calls: u64,
) -> Result<Estimate, L::Error> {
    let mut sums = Sums::default();
    let mut history = Vec::new();
    let mut drawn = 0u64;
    let mut failures = Vec::new();
    let available = s.budget.saturating_sub(search_calls);
    let stopped_because = loop {
        let block = (s.block as u64).min(available - drawn) as usize;
        if block == 0 {
            break if s.target_rel_ci.is_some() { Stop::Runs } else { Stop::Complete };
        }
        let points = q.draw(s.seed, "importance:sample", drawn, block);
        // w = φ(u)/q(u) for every draw; the estimator uses w·1[b ≥ 0].
        let weights: Vec<f64> = points.iter().map(|u| q.ratio(u)).collect();
        let bad = scales.badness(&ls.modes(&points, Stage { level: 1, weights: Some(&weights) })?);
        drawn += block as u64;
        for ((w, b), u) in weights.iter().zip(&bad).zip(&points) {
            if *b >= 0.0 {
                failures.push((u.clone(), *w));
            }
            let fw = if *b >= 0.0 { *w } else { 0.0 };
            sums.n += 1.0;
            sums.w += fw;
            sums.w2 += fw * fw;
        }
        let (p, _, ci95, _) = sums.estimate();
        history.push(HistoryPoint { evaluations: search_calls + drawn, probability: p, ci95 });
        if s.target_rel_ci.is_some_and(|t| rel_half_width(p, ci95) <= t) {
            break Stop::TargetRelCi;
        }
    };
    let (p, se, ci95, ess) = sums.estimate();
    Ok(Estimate {
        probability: p,
        cov: if p > 0.0 { se / p } else { f64::INFINITY },
        ci95,
        evaluations: search_calls + drawn,
        effective_samples: ess,
        levels: Vec::new(),
        proposal: q.components.iter().map(|c| (c.share, c.centre.clone())).collect(),
        scales: scales.0.clone(),
        level_stats: Vec::new(),
        failures,
        form: None,
        stopped_because,
        history,
    })
}

#[cfg(test)]
mod tests {
    use super::super::analytic::{assert_covers_50_seeds, linear, within_999, Parabolic};
    use super::super::normal_tail;
    use super::*;

    /// The centre of a linear limit state lies on its normal, past β (the
    /// mean of the failure domain's standard normal mass is near β + 1/β).
    #[test]
    fn the_centre_of_a_linear_limit_state_is_on_its_normal_past_beta() {
        let s = ImportanceSettings { block: 1000, budget: 20_000, ..Default::default() };
        let (q, _, calls) = search(&mut linear(10, 4.75), &s).unwrap();
        let u = &q.components.iter().max_by(|a, b| a.share.total_cmp(&b.share)).unwrap().centre;
        let r: f64 = u.iter().map(|x| x * x).sum::<f64>().sqrt();
        let along: f64 = u.iter().sum::<f64>() / 10f64.sqrt();
        assert!((4.75..5.6).contains(&r) && along / r > 0.97, "{r} {along}");
        assert!(calls <= 5000, "{calls}");
    }

    #[test]
    fn linear_and_parabolic_limit_states() {
        for (dim, beta) in [(2, 3.09), (10, 3.09), (2, 4.75), (10, 4.75)] {
            let want = normal_tail(beta);
            let mut ls = linear(dim, beta);
            let e = estimate(&mut ls, &ImportanceSettings { seed: 4, ..Default::default() }).unwrap();
            assert_eq!(e.evaluations, ls.calls, "every limit-state call is counted");
            assert_eq!((e.evaluations, e.stopped_because), (2000, Stop::Complete));
            assert!(within_999(&e, want, false), "d {dim} β {beta}: {e:?} vs {want:e}");
            assert!(e.cov < 0.1 && e.effective_samples > 100.0, "{e:?}");
        }
        let mut ls = Parabolic { beta: 4.0, kappa: 0.1 };
        let want = ls.exact();
        let e = estimate(&mut ls, &ImportanceSettings { seed: 5, ..Default::default() }).unwrap();
        assert!(within_999(&e, want, false), "{e:?} vs {want:e}");
    }

    /// 50 seeds: coverage consistent with 95 % and no bias (fixed seeds, so
    /// the test cannot flake; see `subset`).
    #[test]
    fn intervals_cover_and_the_estimator_is_unbiased() {
        for (dim, beta) in [(2, 3.09), (10, 4.75)] {
            assert_covers_50_seeds(&format!("d {dim} β {beta}"), normal_tail(beta), |seed| {
                let s = ImportanceSettings { budget: 3000, seed, ..Default::default() };
                estimate(&mut linear(dim, beta), &s).unwrap()
            });
        }
    }

    /// With a target the draws stop once the interval is that tight, and
    /// the interval of the stopped estimate still covers (sequential
    /// stopping at a tight target biases little).
    #[test]
    fn a_target_stops_the_draws_and_still_covers() {
        let want = normal_tail(4.75);
        let s = |seed| ImportanceSettings {
            budget: 100_000,
            block: 200,
            target_rel_ci: Some(0.1),
            seed,
            ..Default::default()
        };
        let e = estimate(&mut linear(6, 4.75), &s(2)).unwrap();
        assert_eq!(e.stopped_because, Stop::TargetRelCi);
        assert!(e.rel_half_width() <= 0.1 && e.evaluations < 8_000, "{e:?}");
        assert!(e.history.len() >= 2 && e.history.last().unwrap().probability == e.probability);
        assert_covers_50_seeds("stopped at 10 %", want, |seed| estimate(&mut linear(6, 4.75), &s(seed)).unwrap());
        // A budget too small for the target says so.
        let tight = ImportanceSettings { budget: 300, target_rel_ci: Some(0.001), ..s(3) };
        assert_eq!(estimate(&mut linear(6, 4.75), &tight).unwrap().stopped_because, Stop::Runs);
    }

    /// Two failure regions apart: the mixture puts a Gaussian on each, and
    /// the estimate is the sum (one Gaussian would see one region, half).
    #[test]
    fn two_failure_regions_are_both_sampled() {
        use super::super::analytic::TwoModes;
        let beta = 4.0;
        let want = 1.0 - (1.0 - normal_tail(beta)).powi(2);
        let s = |seed| ImportanceSettings { budget: 4000, seed, ..Default::default() };
        let e = estimate(&mut TwoModes { beta }, &s(3)).unwrap();
        assert!(within_999(&e, want, false), "{e:?} vs {want:e}");
        let shares: Vec<f64> = e.proposal.iter().map(|p| p.0).collect();
        assert!(shares.len() == 2 && shares.iter().all(|&x| x > 0.25), "{:?}", e.proposal);
        assert_covers_50_seeds("two regions", want, |seed| estimate(&mut TwoModes { beta }, &s(seed)).unwrap());
        let one = ImportanceSettings { components: 1, ..s(3) };
        let e1 = estimate(&mut TwoModes { beta }, &one).unwrap();
        assert!(e1.probability < 0.75 * want, "one Gaussian sees one region: {:e} vs {want:e}", e1.probability);
    }
}
