//! Rare-event estimators in standard normal space: subset
//! simulation (Au & Beck 2001) and importance sampling from a cross-entropy
//! mixture proposal, for a limit state given as a scalar **badness** `b(u)`
//! of a standard normal vector `u` (failure: `b(u) ≥ 0`). The engine's limit
//! state is in `engine/runner/rare.rs`, the slider's badness in [`badness`];
//! methods and checks are in `engine/rare/README.md`.
//!
//! The limit state is evaluated in batches ([`LimitState::badness`]), so the
//! engine can hand each batch to its lane kernel; every random number comes
//! from a stream keyed by (seed, stage, index) ([`stream`]), never by thread
//! or batch, so an estimate is reproducible. The estimators are checked on
//! analytic limit states with known probabilities (unit tests here), among
//! them the coverage of their 95 % intervals across 50 seeds.

pub mod badness;
pub mod form;
pub mod importance;
pub mod normal;
pub mod subset;

use crate::stats::intervals::Z95;
use rand::SeedableRng;
use rand_chacha::ChaCha12Rng;

pub use normal::tail as normal_tail;

/// What a batch of points is for, so that an engine can record it with
/// each row and choose the points' other randomness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stage<'a> {
    /// The level: subset simulation's level (0 = direct draws); importance
    /// sampling's 0 for the design-point search and 1 for the draws.
    pub level: u32,
    /// The likelihood ratio of each point (importance-sampling draws only).
    pub weights: Option<&'a [f64]>,
}

impl Stage<'_> {
    /// A batch of `level` with its own randomness per point and no weights.
    pub fn at(level: u32) -> Self {
        Stage { level, weights: None }
    }
}

/// A limit state in standard normal space.
pub trait LimitState {
    /// Why an evaluation could not be made (the engine: a part not written).
    type Error;
    /// Dimension of `u`.
    fn dim(&self) -> usize;
    /// The badness of each point (failure at `≥ 0`), in order.
    fn badness(&mut self, points: &[Vec<f64>], stage: Stage) -> Result<Vec<f64>, Self::Error>;

    /// Each failure mode's own limit state at each point, `[point][mode]`
    /// (failure: any mode `≥ 0`). The estimators climb these on the scales
    /// [`ModeScales`] learns from direct draws, never on fixed weights of one
    /// mode against another. One mode, the badness, unless overridden.
    fn modes(&mut self, points: &[Vec<f64>], stage: Stage) -> Result<Vec<Vec<f64>>, Self::Error> {
        Ok(self.badness(points, stage)?.into_iter().map(|b| vec![b]).collect())
    }
}

/// Each failure mode's scale, learned from the limit state's values at
/// direct draws from N(0, I) (subset simulation's level 0, importance
/// sampling's first search stage): the estimators climb
/// `max_k g_k / s_k`, which fails exactly where some mode does, and in
/// which each mode counts by how many of its own spreads it is from
/// failure. Fixed weights (1000 s⁻¹ of margin against 10 % of FHM) let the
/// mode that varies most in the bulk steer the levels, whichever carries
/// the failures (issue 43: subset simulation 2.8× high on rare-failure).
#[derive(Clone, Debug, PartialEq)]
pub struct ModeScales(pub Vec<f64>);

impl ModeScales {
    /// The scales of the modes `values` (`[point][mode]`): each mode's
    /// interquartile range / 1.349 over its finite values (the standard
    /// deviation of a normal, robust to a few diverged runs), or its
    /// standard deviation where that is 0, or 1 where both are.
    pub fn learn(values: &[Vec<f64>]) -> Self {
        let modes = values.first().map_or(1, Vec::len);
        ModeScales(
            (0..modes)
                .map(|k| {
                    let mut v: Vec<f64> = values.iter().map(|m| m[k]).filter(|x| x.is_finite()).collect();
                    v.sort_by(f64::total_cmp);
                    if v.len() < 2 {
                        return 1.0;
                    }
                    let q = |p: f64| {
                        let h = p * (v.len() - 1) as f64;
                        let (i, f) = (h.floor() as usize, h - h.floor());
                        v[i] + f * (v[(i + 1).min(v.len() - 1)] - v[i])
                    };
                    let iqr = (q(0.75) - q(0.25)) / 1.349;
                    let mean = v.iter().sum::<f64>() / v.len() as f64;
                    let sd = (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (v.len() - 1) as f64).sqrt();
                    [iqr, sd].into_iter().find(|s| *s > 0.0 && s.is_finite()).unwrap_or(1.0)
                })
                .collect(),
        )
    }

    /// The scaled badness of each point: `max_k g_k / s_k` (a NaN mode
    /// counts as failing; a mode without a learned scale has scale 1).
    pub fn badness(&self, values: &[Vec<f64>]) -> Vec<f64> {
        values
            .iter()
            .map(|m| {
                m.iter()
                    .enumerate()
                    .map(|(k, g)| if g.is_nan() { f64::INFINITY } else { g / self.0.get(k).copied().unwrap_or(1.0) })
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect()
    }
}

/// Why an estimator stopped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// The 95 % interval's half-width reached `target_rel_ci` of the estimate.
    TargetRelCi,
    /// The run budget (`runs`) was used up before the target was reached.
    Runs,
    /// The method finished what it was asked without a target (all runs of
    /// a study, or one subset simulation).
    #[default]
    Complete,
}

impl Stop {
    /// The `summary.json` spelling.
    pub fn name(self) -> &'static str {
        match self {
            Stop::TargetRelCi => "target_rel_ci",
            Stop::Runs => "runs",
            Stop::Complete => "complete",
        }
    }
}

/// One point of an estimate's history: after `evaluations`, the estimate
/// and its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HistoryPoint {
    /// Limit-state evaluations (runs) so far.
    pub evaluations: u64,
    /// The estimate then.
    pub probability: f64,
    /// Its 95 % interval then.
    pub ci95: [f64; 2],
}

/// A failure probability with its uncertainty.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Estimated P(b ≥ 0).
    pub probability: f64,
    /// Estimated coefficient of variation of `probability`.
    pub cov: f64,
    /// 95 % interval `[lo, hi]`.
    pub ci95: [f64; 2],
    /// Limit-state evaluations used.
    pub evaluations: u64,
    /// Effective sample size (importance sampling: `(Σw)²/Σw²` over the
    /// failures; subset simulation: `N / (1 + γ)` summed over the levels).
    pub effective_samples: f64,
    /// Thresholds of the intermediate levels (subset simulation, of its
    /// first replicate), in order.
    pub levels: Vec<f64>,
    /// Why the estimator stopped.
    pub stopped_because: Stop,
    /// Importance sampling's proposal: each Gaussian's share and centre
    /// (empty for subset simulation).
    pub proposal: Vec<(f64, Vec<f64>)>,
    /// The failure modes' scales the levels were climbed on (of the first
    /// replicate): `levels` are in these units.
    pub scales: Vec<f64>,
    /// Subset simulation's diagnostics per level (of its first replicate).
    pub level_stats: Vec<subset::LevelStats>,
    /// The failing points the estimate rests on, each with its weight as a
    /// sample of N(0, I) given failure: importance sampling's failing draws
    /// with their likelihood ratios, subset simulation's failing states
    /// (level-0 draws and chain states, repeats included) with weight 1.
    /// [`Estimate::failure_mean`] and the importance factors come from them.
    pub failures: Vec<(Vec<f64>, f64)>,
    /// FORM's and SORM's answers (`method = "form"`).
    pub form: Option<form::FormResult>,
    /// The estimate as it developed (subset simulation: the probability of
    /// each level's threshold, then each replicate's combined estimate).
    pub history: Vec<HistoryPoint>,
}

impl Estimate {
    /// The interval's half-width relative to the estimate (∞ at 0).
    pub fn rel_half_width(&self) -> f64 {
        rel_half_width(self.probability, self.ci95)
    }

    /// `E[f(u) | failure]` estimated from [`Estimate::failures`] with their
    /// weights (`None` without a failing point): with `f` the inputs in
    /// file units, the mean failing slider under the true density, which
    /// an importance sample's plain mean is not.
    pub fn failure_mean(&self, f: impl Fn(&[f64]) -> Vec<f64>) -> Option<Vec<f64>> {
        let total: f64 = self.failures.iter().map(|(_, w)| w).sum();
        let first = self.failures.first()?;
        if !(total > 0.0) {
            return None;
        }
        let mut mean = vec![0.0; f(&first.0).len()];
        for (u, w) in &self.failures {
            for (m, x) in mean.iter_mut().zip(f(u)) {
                *m += w / total * x;
            }
        }
        Some(mean)
    }
}

/// Importance factors `α_k² = ū_k² / |ū|²` of the direction `ū` to the
/// failures in standard normal space (the design point, or the mean
/// failing point): each input's share of the reliability index, summing
/// to 1 (empty at the origin).
pub fn importance_factors(u: &[f64]) -> Vec<f64> {
    let r2: f64 = u.iter().map(|x| x * x).sum();
    if !(r2 > 0.0) {
        return Vec::new();
    }
    u.iter().map(|x| x * x / r2).collect()
}

/// `(hi - lo) / 2p`, ∞ when `p` is 0.
pub fn rel_half_width(p: f64, ci95: [f64; 2]) -> f64 {
    if p > 0.0 {
        (ci95[1] - ci95[0]) / (2.0 * p)
    } else {
        f64::INFINITY
    }
}

/// The random stream of `(seed, stage, index)`: one ChaCha12 stream per
/// sample, chain or level, independent of how the work is split.
pub fn stream(seed: u64, stage: &str, index: u64) -> ChaCha12Rng {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let h = stage.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3));
    key[8..16].copy_from_slice(&h.to_le_bytes());
    key[16..24].copy_from_slice(&index.to_le_bytes());
    ChaCha12Rng::from_seed(key)
}

/// A lognormal 95 % interval of `p` with coefficient of variation `cov`:
/// `p·exp(±z σ)` ([`Z95`]), `σ² = ln(1 + cov²)` (never below 0, as a normal one can be).
pub fn lognormal_ci(p: f64, cov: f64) -> [f64; 2] {
    if !(p > 0.0) {
        return [0.0, 0.0];
    }
    let s = (1.0 + cov * cov).ln().sqrt();
    [p * (-Z95 * s).exp(), p * (Z95 * s).exp()]
}

#[cfg(test)]
pub(crate) mod analytic {
    //! Limit states with known probabilities.
    use super::*;

    /// Whether `want` lies in the 99.9 % interval of `e` (the single-seed
    /// checks; the 95 % statement is checked by the coverage tests): the
    /// lognormal one for a lognormal estimate, else the normal one.
    pub fn within_999(e: &Estimate, want: f64, lognormal: bool) -> bool {
        let z = 3.29;
        if lognormal {
            let s = (1.0 + e.cov * e.cov).ln().sqrt();
            (want / e.probability).ln().abs() <= z * s
        } else {
            (want - e.probability).abs() <= z * e.cov * e.probability
        }
    }

    /// How many of the 95 % intervals of `estimate(seed)`, for 50 fixed
    /// seeds, cover `want`, and the mean ratio of the estimates to it.
    pub fn coverage_50_seeds(want: f64, estimate: impl Fn(u64) -> Estimate) -> (u32, f64) {
        let (mut covered, mut sum) = (0, 0.0);
        for seed in 0..50 {
            let e = estimate(seed);
            covered += (e.ci95[0] <= want && want <= e.ci95[1]) as u32;
            sum += e.probability / want;
        }
        (covered, sum / 50.0)
    }

    /// Run `estimate(seed)` for 50 fixed seeds against the true `want`: at
    /// least 43 of the 95 % intervals cover it (a true 95 % gives 43 or more
    /// with probability 0.99), and the mean of the estimates is within 3 of
    /// its standard errors of `want` (unbiased). `what` names the case.
    pub fn assert_covers_50_seeds(what: &str, want: f64, estimate: impl Fn(u64) -> Estimate) {
        let (mut covered, mut sum, mut sum2) = (0, 0.0, 0.0);
        for seed in 0..50 {
            let e = estimate(seed);
            covered += (e.ci95[0] <= want && want <= e.ci95[1]) as u32;
            sum += e.probability / want;
            sum2 += (e.probability / want).powi(2);
        }
        let mean = sum / 50.0;
        let se = ((sum2 / 50.0 - mean * mean) / 49.0).sqrt();
        assert!(covered >= 43, "{what}: {covered}/50 intervals cover");
        assert!((mean - 1.0).abs() < 3.0 * se, "{what}: mean ratio {mean} ± {se}");
    }

    /// The linear limit state of `dim` dimensions at reliability index `beta`.
    pub fn linear(dim: usize, beta: f64) -> Linear {
        Linear { dim, beta, calls: 0 }
    }

    /// `b(u) = (a·u)/|a| - β`: P = Φ(-β) in any dimension.
    pub struct Linear {
        pub dim: usize,
        pub beta: f64,
        pub calls: u64,
    }

    impl LimitState for Linear {
        type Error = std::convert::Infallible;
        fn dim(&self) -> usize {
            self.dim
        }
        fn badness(&mut self, points: &[Vec<f64>], _: Stage) -> Result<Vec<f64>, Self::Error> {
            self.calls += points.len() as u64;
            let norm = (self.dim as f64).sqrt();
            Ok(points.iter().map(|u| u.iter().sum::<f64>() / norm - self.beta).collect())
        }
    }

    /// `b(u) = max(u₁, u₂) - β` in 2 dimensions, a series system of two
    /// failure regions apart: P = 1 - (1 - Φ(-β))².
    pub struct TwoModes {
        pub beta: f64,
    }

    impl LimitState for TwoModes {
        type Error = std::convert::Infallible;
        fn dim(&self) -> usize {
            2
        }
        fn badness(&mut self, points: &[Vec<f64>], _: Stage) -> Result<Vec<f64>, Self::Error> {
            Ok(points.iter().map(|u| u[0].max(u[1]) - self.beta).collect())
        }
    }

    /// Two failure modes on scales ten times apart, in 2 dimensions:
    /// `A = 0.1 u₁ - 0.8` (fails at u₁ ≥ 8, P 6·10⁻¹⁶) and `B = u₂ - 4`
    /// (fails at u₂ ≥ 4): `A` is the larger of the two at nearly every
    /// point, but `B` carries the failures, as the FHM term and the margin
    /// do on `specs/rare-failure.toml`. P = 1 - (1 - Φ(-8))(1 - Φ(-4)).
    pub struct TwoScales;

    impl TwoScales {
        /// The exact probability.
        pub fn exact() -> f64 {
            1.0 - (1.0 - normal_tail(8.0)) * (1.0 - normal_tail(4.0))
        }
    }

    impl LimitState for TwoScales {
        type Error = std::convert::Infallible;
        fn dim(&self) -> usize {
            2
        }
        fn badness(&mut self, points: &[Vec<f64>], _: Stage) -> Result<Vec<f64>, Self::Error> {
            Ok(points.iter().map(|u| (0.1 * u[0] - 0.8).max(u[1] - 4.0)).collect())
        }
        fn modes(&mut self, points: &[Vec<f64>], _: Stage) -> Result<Vec<Vec<f64>>, Self::Error> {
            Ok(points.iter().map(|u| vec![0.1 * u[0] - 0.8, u[1] - 4.0]).collect())
        }
    }

    /// [`TwoScales`] as one mode, `max(A, B)`: the limit state the
    /// estimators climbed before they learned each mode's scale.
    pub struct TwoScalesAsOne;

    impl LimitState for TwoScalesAsOne {
        type Error = std::convert::Infallible;
        fn dim(&self) -> usize {
            2
        }
        fn badness(&mut self, points: &[Vec<f64>], stage: Stage) -> Result<Vec<f64>, Self::Error> {
            TwoScales.badness(points, stage)
        }
    }

    /// `b(u) = u₁ - β - κ u₂²` in 2 dimensions: P = ∫ φ(t) Φ(-(β + κt²)) dt.
    pub struct Parabolic {
        pub beta: f64,
        pub kappa: f64,
    }

    impl Parabolic {
        /// The exact probability by quadrature (Simpson, 4001 points on ±10).
        pub fn exact(&self) -> f64 {
            let (n, a) = (4000, 10.0);
            let h = 2.0 * a / n as f64;
            let f = |t: f64| {
                (-0.5 * t * t).exp() / (2.0 * std::f64::consts::PI).sqrt() * normal_tail(self.beta + self.kappa * t * t)
            };
            let mut s = f(-a) + f(a);
            for i in 1..n {
                s += f(-a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
            }
            s * h / 3.0
        }
    }

    impl LimitState for Parabolic {
        type Error = std::convert::Infallible;
        fn dim(&self) -> usize {
            2
        }
        fn badness(&mut self, points: &[Vec<f64>], _: Stage) -> Result<Vec<f64>, Self::Error> {
            Ok(points.iter().map(|u| u[0] - self.beta - self.kappa * u[1] * u[1]).collect())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::analytic::{coverage_50_seeds, TwoScales, TwoScalesAsOne};
    use super::importance::{self, ImportanceSettings};
    use super::subset::{self, SubsetSettings};
    use super::*;

    /// Issue 43's test: with one mode ten times the other's scale and the
    /// failures in the smaller one, both estimators meet the known
    /// probability, their intervals covering it in at least 45 of 50 seeds
    /// (90 %). Climbing `max(A, B)` as one mode, as before, they miss it:
    /// the levels and the search follow `A`, which never fails.
    #[test]
    fn two_modes_on_different_scales() {
        let want = TwoScales::exact();
        let ss = |seed| SubsetSettings { n: 1000, seed, ..Default::default() };
        let is = |seed| ImportanceSettings { budget: 4000, seed, ..Default::default() };
        let (covered, ratio) = coverage_50_seeds(want, |seed| subset::estimate(&mut TwoScales, &ss(seed)).unwrap());
        eprintln!("two scales, subset: {covered}/50 cover, mean ratio {ratio:.3}");
        assert!(covered >= 45 && (ratio - 1.0).abs() < 0.15, "subset: {covered}/50, mean ratio {ratio}");
        let (covered, ratio) = coverage_50_seeds(want, |seed| importance::estimate(&mut TwoScales, &is(seed)).unwrap());
        eprintln!("two scales, importance: {covered}/50 cover, mean ratio {ratio:.3}");
        assert!(covered >= 45 && (ratio - 1.0).abs() < 0.1, "importance: {covered}/50, mean ratio {ratio}");
        let (covered, ratio) =
            coverage_50_seeds(want, |seed| subset::estimate(&mut TwoScalesAsOne, &ss(seed)).unwrap());
        assert!(covered < 30, "subset, one mode: {covered}/50, mean ratio {ratio} (measured 10/50, 1.37)");
        let (covered, ratio) =
            coverage_50_seeds(want, |seed| importance::estimate(&mut TwoScalesAsOne, &is(seed)).unwrap());
        assert!(covered < 30, "importance, one mode: {covered}/50, mean ratio {ratio} (measured 14/50, 0.38)");
    }

    #[test]
    fn scales_are_robust_spreads() {
        let values: Vec<Vec<f64>> = (0..1001).map(|i| vec![i as f64 / 1000.0, 5.0, f64::NAN]).collect();
        let s = ModeScales::learn(&values);
        // Uniform on [0, 1]: IQR 0.5; a constant mode's sd 0 falls back to 1,
        // and so does a mode with no finite value.
        assert!((s.0[0] - 0.5 / 1.349).abs() < 1e-9 && s.0[1] == 1.0 && s.0[2] == 1.0, "{s:?}");
        let b = s.badness(&[vec![-0.5, -2.0, -1.0], vec![-1.0, -1.0, f64::NAN]]);
        assert_eq!(b[0], -1.0);
        assert_eq!(b[1], f64::INFINITY);
    }
}
