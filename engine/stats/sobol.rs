//! Variance-based sensitivity: Sobol indices from a Saltelli design
//! (docs/guide.md "Which tolerance to tighten").
//!
//! The outputs `y` come in the design's order, block `b` of base sample `j`
//! at `j (D + 2) + b`: `b = 0` is matrix A, `b = 1..=D` the mixed matrices
//! A_B⁽ⁱ⁾ (A with group `i` taken from B), `b = D + 1` matrix B, as SALib's
//! Saltelli sampler lays them out (`calc_second_order = False`).
//!
//! - The outputs are first centred and scaled by the mean and standard
//!   deviation of every row (SALib does the same: the Saltelli 2010
//!   estimator is biased for outputs far from zero), so the indices agree
//!   with `SALib.analyze.sobol.analyze` to rounding.
//! - First order, Saltelli et al. (2010): `S₁ᵢ = mean(f_B (f_ABᵢ − f_A)) / V`.
//! - Total, Jansen (1999): `S_Tᵢ = mean((f_A − f_ABᵢ)²) / (2V)`, with
//!   `V` the variance of the A and B rows together.
//! - The 95 % interval is `S ± z sd*`, `sd*` the standard deviation of the
//!   index over bootstrap resamples of the base samples (SALib's form).
//!
//! A base sample with a non-finite output in any of its blocks is left out
//! whole (and counted), so the blocks stay paired.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha12Rng;

use super::intervals::Z95;

/// One input group's indices.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Index {
    /// First-order index S₁ (Saltelli 2010).
    pub s1: f64,
    /// Its 95 % bootstrap interval.
    pub s1_ci95: [f64; 2],
    /// Total index S_T (Jansen 1999).
    pub st: f64,
    /// Its 95 % bootstrap interval.
    pub st_ci95: [f64; 2],
}

/// The indices of one output.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// The output's mean over every row used.
    pub mean: f64,
    /// Its variance over every row used.
    pub var: f64,
    /// One entry per input group, in design order.
    pub indices: Vec<Index>,
    /// Base samples used.
    pub used: usize,
    /// Base samples left out for a non-finite output.
    pub dropped: usize,
}

/// Mean and population variance.
fn moments(v: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = v.clone().count().max(1) as f64;
    let m = v.clone().sum::<f64>() / n;
    (m, v.map(|x| (x - m).powi(2)).sum::<f64>() / n)
}

/// The point estimates `(S₁, S_T)` of group `i` over base samples `rows`.
fn estimate(a: &[f64], b: &[f64], ab: &[Vec<f64>], i: usize, rows: &[usize]) -> (f64, f64) {
    let (lo, hi) = rows
        .iter()
        .flat_map(|&j| [a[j], b[j]])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)));
    if !(hi - lo > f64::EPSILON) {
        return (0.0, 0.0);
    }
    let (_, var) = moments(rows.iter().flat_map(|&j| [a[j], b[j]]));
    if !(var > f64::EPSILON) {
        return (0.0, 0.0);
    }
    let n = rows.len() as f64;
    let s1 = rows.iter().map(|&j| b[j] * (ab[i][j] - a[j])).sum::<f64>() / n / var;
    let st = 0.5 * rows.iter().map(|&j| (a[j] - ab[i][j]).powi(2)).sum::<f64>() / n / var;
    (s1, st)
}

/// The Sobol indices of `y` (design order, `groups` input groups), with
/// `resamples` bootstrap resamples drawn from `seed`.
pub fn analyze(y: &[f64], groups: usize, resamples: usize, seed: u64) -> Analysis {
    let step = groups + 2;
    let n_all = y.len() / step;
    let keep: Vec<usize> = (0..n_all).filter(|&j| y[j * step..(j + 1) * step].iter().all(|v| v.is_finite())).collect();
    let used: Vec<f64> = keep.iter().flat_map(|&j| y[j * step..(j + 1) * step].iter().copied()).collect();
    let (mean, var) = moments(used.iter().copied());
    let sd = var.sqrt();
    let norm = |v: f64| if sd > 0.0 { (v - mean) / sd } else { v - mean };
    let n = keep.len();
    let a: Vec<f64> = (0..n).map(|j| norm(used[j * step])).collect();
    let b: Vec<f64> = (0..n).map(|j| norm(used[j * step + groups + 1])).collect();
    let ab: Vec<Vec<f64>> = (0..groups).map(|i| (0..n).map(|j| norm(used[j * step + 1 + i])).collect()).collect();
    let all: Vec<usize> = (0..n).collect();
    let mut rng = ChaCha12Rng::seed_from_u64(seed);
    let draws: Vec<Vec<usize>> =
        (0..resamples).map(|_| (0..n).map(|_| rng.random_range(0..n.max(1))).collect()).collect();
    let indices = (0..groups)
        .map(|i| {
            let (s1, st) = estimate(&a, &b, &ab, i, &all);
            let boot: Vec<(f64, f64)> = draws.iter().map(|r| estimate(&a, &b, &ab, i, r)).collect();
            let sd = |v: &dyn Fn(&(f64, f64)) -> f64| {
                let m = boot.iter().map(v).sum::<f64>() / boot.len().max(1) as f64;
                (boot.iter().map(|x| (v(x) - m).powi(2)).sum::<f64>() / (boot.len().max(2) - 1) as f64).sqrt()
            };
            let (h1, ht) = (Z95 * sd(&|x| x.0), Z95 * sd(&|x| x.1));
            Index { s1, s1_ci95: [s1 - h1, s1 + h1], st, st_ci95: [st - ht, st + ht] }
        })
        .collect();
    Analysis { mean, var, indices, used: n, dropped: n_all - n }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A Saltelli design of `f` on `dims` uniform inputs of `[lo, hi]`, pseudo-random, from `seed`.
    fn design(f: impl Fn(&[f64]) -> f64, dims: usize, n: usize, lo: f64, hi: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha12Rng::seed_from_u64(seed);
        let mut y = Vec::with_capacity(n * (dims + 2));
        for _ in 0..n {
            let a: Vec<f64> = (0..dims).map(|_| lo + (hi - lo) * rng.random::<f64>()).collect();
            let b: Vec<f64> = (0..dims).map(|_| lo + (hi - lo) * rng.random::<f64>()).collect();
            y.push(f(&a));
            for i in 0..dims {
                let mut m = a.clone();
                m[i] = b[i];
                y.push(f(&m));
            }
            y.push(f(&b));
        }
        y
    }

    fn ishigami(x: &[f64]) -> f64 {
        x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin()
    }

    /// Ishigami (a = 7, b = 0.1) on [-π, π]³: S₁ = (0.3139, 0.4424, 0),
    /// S_T = (0.5576, 0.4424, 0.2437) (Ishigami & Homma 1990; Saltelli 2010).
    const ISHIGAMI_S1: [f64; 3] = [0.313_905, 0.442_411, 0.0];
    const ISHIGAMI_ST: [f64; 3] = [0.557_589, 0.442_411, 0.243_684];

    #[test]
    fn ishigamis_indices_are_inside_their_intervals_in_47_of_50_seeds() {
        // Each of the six indices, over 50 independent designs of N = 4096.
        let mut hits = [[0u32; 2]; 3];
        for seed in 0..50 {
            let y = design(ishigami, 3, 4096, -PI, PI, seed);
            let an = analyze(&y, 3, 200, seed + 1000);
            for i in 0..3 {
                let x = an.indices[i];
                hits[i][0] += (x.s1_ci95[0]..=x.s1_ci95[1]).contains(&ISHIGAMI_S1[i]) as u32;
                hits[i][1] += (x.st_ci95[0]..=x.st_ci95[1]).contains(&ISHIGAMI_ST[i]) as u32;
            }
        }
        for (i, h) in hits.iter().enumerate() {
            assert!(h[0] >= 47 && h[1] >= 47, "x{i}: S1 inside in {} and ST in {} of 50 seeds", h[0], h[1]);
        }
    }

    #[test]
    fn a_linear_model_splits_its_variance_by_the_squared_coefficients() {
        // y = x₀ + 2 x₁ + 3 x₂ on uniform inputs: S₁ = S_T = c²/Σc² = (1, 4, 9)/14.
        let y = design(|x| x[0] + 2.0 * x[1] + 3.0 * x[2], 3, 20_000, 0.0, 1.0, 7);
        let an = analyze(&y, 3, 50, 1);
        for (i, c) in [1.0, 4.0, 9.0].into_iter().enumerate() {
            let want = c / 14.0;
            assert!((an.indices[i].s1 - want).abs() < 0.02, "S1[{i}] = {} (want {want})", an.indices[i].s1);
            assert!((an.indices[i].st - want).abs() < 0.02, "ST[{i}] = {} (want {want})", an.indices[i].st);
        }
        assert!((an.mean - 3.0).abs() < 0.05 && (an.var - 14.0 / 12.0).abs() < 0.05, "{} {}", an.mean, an.var);
    }

    #[test]
    fn a_base_sample_with_a_nan_is_left_out_whole_and_a_constant_output_has_no_indices() {
        let mut y = design(|x| x[0], 2, 100, 0.0, 1.0, 3);
        y[4 * 5 + 2] = f64::NAN;
        let an = analyze(&y, 2, 10, 1);
        assert_eq!((an.used, an.dropped), (99, 1));
        assert!(an.indices[0].st > 0.9 && an.indices[1].st.abs() < 1e-12);
        let flat = analyze(&vec![1.0; 40], 2, 10, 1);
        assert_eq!(flat.indices[0].s1, 0.0);
    }
}
