//! `[vary]` distributions (docs/reference.md): normal (`sd` | `rel_sd`, optional
//! `clip` by redrawing), uniform (`lo`/`hi` | `rel`), lognormal
//! (`median`/`sigma`) and choice (`values`, optional `weights`). Values are in
//! the key's file units.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};

/// The kinds of `[vary]` distribution, each with the name study files give
/// it and the parameters it takes: the one table `[vary]` is checked against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DistKind {
    /// `normal`: `mean` (default the nominal), `sd` or `rel_sd`, optional `clip`.
    Normal,
    /// `uniform`: `lo` and `hi`, or `rel` about the nominal.
    Uniform,
    /// `lognormal`: `median` (default the nominal) and `sigma`.
    LogNormal,
    /// `choice`: `values`, optional `weights`.
    Choice,
    /// `data`: a measured marginal, `file` and `column` (docs/model.md §15).
    Data,
}

impl DistKind {
    /// Every kind, in the order the reference lists them.
    pub const ALL: [DistKind; 5] =
        [DistKind::Normal, DistKind::Uniform, DistKind::LogNormal, DistKind::Choice, DistKind::Data];

    /// The name as written in study files.
    pub const fn name(self) -> &'static str {
        match self {
            DistKind::Normal => "normal",
            DistKind::Uniform => "uniform",
            DistKind::LogNormal => "lognormal",
            DistKind::Choice => "choice",
            DistKind::Data => "data",
        }
    }

    /// The parameters it takes.
    pub const fn params(self) -> &'static [&'static str] {
        match self {
            DistKind::Normal => &["mean", "sd", "rel_sd", "clip"],
            DistKind::Uniform => &["lo", "hi", "rel"],
            DistKind::LogNormal => &["median", "sigma"],
            DistKind::Choice => &["values", "weights"],
            DistKind::Data => &["file", "column"],
        }
    }

    /// The kind named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        DistKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Every name, for messages.
    pub fn names() -> Vec<&'static str> {
        DistKind::ALL.map(DistKind::name).to_vec()
    }
}

/// A per-run (or per-bump) distribution.
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    /// Normal with optional redraw window.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sd: f64,
        /// Redraw outside `[lo, hi]`.
        clip: Option<(f64, f64)>,
    },
    /// Uniform on `[lo, hi]`.
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// Lognormal: `median · exp(sigma · N(0,1))`.
    LogNormal {
        /// Median.
        median: f64,
        /// Standard deviation of the log.
        sigma: f64,
    },
    /// One of `values`, with cumulative weights.
    Choice {
        /// The values.
        values: Vec<f64>,
        /// Cumulative normalised weights (last = 1).
        cumulative: Vec<f64>,
    },
    /// The empirical distribution of measured values: the inverse CDF
    /// interpolated linearly between the order statistics (Hyndman & Fan's
    /// type 7: `u (n - 1)` places `u` between `x₍ᵢ₎` and `x₍ᵢ₊₁₎`), so every
    /// draw lies within the data's extremes.
    Data {
        /// The values, ascending (at least [`MIN_DATA_ROWS`]).
        sorted: std::sync::Arc<[f64]>,
    },
}

/// The fewest values a `data` marginal takes (**chosen**): below it the
/// empirical quantiles say little about the population.
pub const MIN_DATA_ROWS: usize = 10;

/// The empirical quantile at `u ∈ [0, 1]` of ascending `sorted` (type 7).
pub fn empirical_quantile(sorted: &[f64], u: f64) -> f64 {
    let n = sorted.len();
    let h = u.clamp(0.0, 1.0) * (n - 1) as f64;
    let i = (h.floor() as usize).min(n - 1);
    let j = (i + 1).min(n - 1);
    (h - i as f64).mul_add(sorted[j] - sorted[i], sorted[i])
}

/// Redraws before a clipped normal gives up and clamps (validation keeps the
/// window's probability well above 1e-6, so this is never reached in practice).
const MAX_REDRAWS: usize = 100_000;

impl Dist {
    /// Draw one value.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match self {
            Dist::Normal { mean, sd, clip } => {
                let draw = |rng: &mut R| -> f64 {
                    let z: f64 = StandardNormal.sample(rng);
                    mean + sd * z
                };
                match clip {
                    None => draw(rng),
                    Some((lo, hi)) => {
                        for _ in 0..MAX_REDRAWS {
                            let v: f64 = draw(rng);
                            if v >= *lo && v <= *hi {
                                return v;
                            }
                        }
                        mean.clamp(*lo, *hi)
                    }
                }
            }
            Dist::Uniform { lo, hi } => lo + (hi - lo) * rng.random::<f64>(),
            Dist::LogNormal { median, sigma } => {
                let z: f64 = StandardNormal.sample(rng);
                median * (sigma * z).exp()
            }
            Dist::Data { sorted } => empirical_quantile(sorted, rng.random::<f64>()),
            Dist::Choice { values, cumulative } => {
                if values.len() == 1 {
                    return values[0];
                }
                let u: f64 = rng.random();
                let i = cumulative.iter().position(|&c| u < c).unwrap_or(values.len() - 1);
                values[i]
            }
        }
    }

    /// The value whose CDF is `Φ(u)` (the isoprobabilistic transform of the
    /// rare-event methods): a standard normal `u` gives a draw of
    /// this distribution. A clipped normal is the truncated normal (what
    /// redrawing samples); a tail is computed from its own side, so `u = ±8`
    /// keeps its digits. A choice takes the first value whose cumulative
    /// weight exceeds `Φ(u)`.
    pub fn from_normal(&self, u: f64) -> f64 {
        use crate::rare::normal::{cdf, quantile, tail};
        match self {
            Dist::Normal { mean, sd, clip: None } => sd.mul_add(u, *mean),
            Dist::Normal { mean, sd, clip: Some((lo, hi)) } => {
                let (a, b) = ((lo - mean) / sd, (hi - mean) / sd);
                // Lower half from the lower tails, upper half mirrored.
                let z = if u <= 0.0 {
                    quantile(cdf(a) + cdf(u) * (cdf(b) - cdf(a)))
                } else {
                    -quantile(tail(b) + tail(u) * (tail(a) - tail(b)))
                };
                sd.mul_add(z, *mean).clamp(*lo, *hi)
            }
            // Each half from its own tail, so that |u| up to 8 keeps its digits.
            Dist::Uniform { lo, hi } if u <= 0.0 => lo + (hi - lo) * cdf(u),
            Dist::Uniform { lo, hi } => hi - (hi - lo) * tail(u),
            Dist::LogNormal { median, sigma } => median * (sigma * u).exp(),
            // Each half from its own tail, as the uniform.
            Dist::Data { sorted } if u <= 0.0 => empirical_quantile(sorted, cdf(u)),
            Dist::Data { sorted } => empirical_quantile(sorted, 1.0 - tail(u)),
            Dist::Choice { values, cumulative } => {
                let f = cdf(u);
                values[cumulative.iter().position(|&c| f < c).unwrap_or(values.len() - 1)]
            }
        }
    }

    /// The interval that holds every draw (for range validation), given as
    /// `(lo, hi)`; a normal without clip reports mean ± 6 sd.
    pub fn support(&self) -> (f64, f64) {
        match self {
            Dist::Normal { clip: Some((lo, hi)), .. } => (*lo, *hi),
            Dist::Normal { mean, sd, clip: None } => (mean - 6.0 * sd, mean + 6.0 * sd),
            Dist::Uniform { lo, hi } => (*lo, *hi),
            Dist::LogNormal { median, sigma } => (median * (-6.0 * sigma).exp(), median * (6.0 * sigma).exp()),
            Dist::Choice { values, .. } => (
                values.iter().copied().fold(f64::INFINITY, f64::min),
                values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
            Dist::Data { sorted } => (sorted[0], sorted[sorted.len() - 1]),
        }
    }

    /// The distribution's kind.
    pub fn kind(&self) -> DistKind {
        match self {
            Dist::Normal { .. } => DistKind::Normal,
            Dist::Uniform { .. } => DistKind::Uniform,
            Dist::LogNormal { .. } => DistKind::LogNormal,
            Dist::Choice { .. } => DistKind::Choice,
            Dist::Data { .. } => DistKind::Data,
        }
    }

    /// The distribution's name as written in study files.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn moments(d: &Dist, n: usize) -> (f64, f64) {
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(11);
        let v: Vec<f64> = (0..n).map(|_| d.sample(&mut rng)).collect();
        let m = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
        (m, var.sqrt())
    }

    #[test]
    fn sampled_moments_are_right() {
        let n = 200_000;
        // Bounds: 5 standard errors of the mean and of the sd.
        let (m, s) = moments(&Dist::Normal { mean: 3e5, sd: 1.5e4, clip: None }, n);
        assert!((m - 3e5).abs() < 5.0 * 1.5e4 / (n as f64).sqrt(), "{m}");
        assert!((s / 1.5e4 - 1.0).abs() < 5.0 / (2.0 * n as f64).sqrt(), "{s}");
        let (m, s) = moments(&Dist::Uniform { lo: 0.0, hi: 1.0 }, n);
        assert!((m - 0.5).abs() < 5.0 * 0.2887 / (n as f64).sqrt());
        assert!((s - 0.2887).abs() < 0.003);
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(5);
        let ln = Dist::LogNormal { median: 0.3, sigma: 0.4 };
        let mut logs: Vec<f64> = (0..n).map(|_| ln.sample(&mut rng).ln()).collect();
        let lm = logs.iter().sum::<f64>() / n as f64;
        assert!((lm - 0.3f64.ln()).abs() < 5.0 * 0.4 / (n as f64).sqrt());
        logs.sort_by(f64::total_cmp);
        assert!((logs[n / 2].exp() / 0.3 - 1.0).abs() < 0.01);
    }

    /// `from_normal` of standard normal draws has the distribution's
    /// moments (the same bounds as `sample`), keeps to a clip window, and
    /// is monotone.
    #[test]
    fn the_transform_from_a_standard_normal_gives_each_distribution() {
        let n = 200_000;
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(3);
        let zs: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut rng)).collect();
        let stats = |d: &Dist| {
            let v: Vec<f64> = zs.iter().map(|&z| d.from_normal(z)).collect();
            let m = v.iter().sum::<f64>() / n as f64;
            let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1) as f64;
            (m, var.sqrt(), v)
        };
        let (m, s, _) = stats(&Dist::Uniform { lo: 2.0, hi: 4.0 });
        assert!((m - 3.0).abs() < 5.0 * 0.577 / (n as f64).sqrt() && (s - 0.5774).abs() < 0.005, "{m} {s}");
        // A window of ±1 sd: the truncated normal's sd is 0.5398 sd.
        let clipped = Dist::Normal { mean: 2.35, sd: 0.1, clip: Some((2.25, 2.45)) };
        let (m, s, v) = stats(&clipped);
        assert!((m - 2.35).abs() < 1e-3 && (s / 0.05398 - 1.0).abs() < 0.01, "{m} {s}");
        assert!(v.iter().all(|x| (2.25..=2.45).contains(x)));
        // A one-sided window far in the tail stays inside and ordered.
        let tail = Dist::Normal { mean: 0.0, sd: 1.0, clip: Some((4.0, 10.0)) };
        let mut last = 4.0;
        for i in -80..=80 {
            let x = tail.from_normal(i as f64 * 0.1);
            assert!((4.0..=10.0).contains(&x) && x >= last, "{i}: {x}");
            last = x;
        }
        let (m, _, _) = stats(&Dist::LogNormal { median: 0.3, sigma: 0.4 });
        assert!((m / (0.3 * (0.08f64).exp()) - 1.0).abs() < 0.01, "{m}");
        let choice = Dist::Choice { values: vec![1.0, 2.0], cumulative: vec![0.25, 1.0] };
        let ones = zs.iter().filter(|&&z| choice.from_normal(z) == 1.0).count() as f64 / n as f64;
        assert!((ones - 0.25).abs() < 0.005, "{ones}");
    }

    #[test]
    fn clip_redraws_and_choice_weights() {
        let d = Dist::Normal { mean: 2.35, sd: 0.1, clip: Some((2.3, 2.4)) };
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(1);
        for _ in 0..10_000 {
            let v = d.sample(&mut rng);
            assert!((2.3..=2.4).contains(&v));
        }
        let c = Dist::Choice { values: vec![1.0, 2.0], cumulative: vec![0.25, 1.0] };
        let n = 100_000;
        let ones = (0..n).filter(|_| c.sample(&mut rng) == 1.0).count() as f64 / n as f64;
        assert!((ones - 0.25).abs() < 5.0 * (0.25f64 * 0.75 / n as f64).sqrt());
    }
}
