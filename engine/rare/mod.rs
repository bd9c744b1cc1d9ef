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

/// A limit state in standard normal space.
pub trait LimitState {
    /// Why an evaluation could not be made (the engine: a part not written).
    type Error;
    /// Dimension of `u`.
    fn dim(&self) -> usize;
    /// The badness of each point (failure at `≥ 0`), in order.
    fn badness(&mut self, points: &[Vec<f64>], stage: Stage) -> Result<Vec<f64>, Self::Error>;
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
    /// The estimate as it developed (subset simulation: the probability of
    /// each level's threshold, then each replicate's combined estimate).
    pub history: Vec<HistoryPoint>,
}

impl Estimate {
    /// The interval's half-width relative to the estimate (∞ at 0).
    pub fn rel_half_width(&self) -> f64 {
        rel_half_width(self.probability, self.ci95)
    }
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
