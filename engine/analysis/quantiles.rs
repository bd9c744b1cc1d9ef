//! Quantiles of row statistics: exact from the values up to
//! [`EXACT_QUANTILE_LIMIT`] runs, and a relative-error sketch beyond (so a
//! million-run summary needs no million-value buffer).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Quantiles p50/p95/p99 (linear interpolation between order statistics).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    /// Median.
    #[serde(deserialize_with = "nan_if_null")]
    pub p50: f64,
    /// 95th percentile.
    #[serde(deserialize_with = "nan_if_null")]
    pub p95: f64,
    /// 99th percentile.
    #[serde(deserialize_with = "nan_if_null")]
    pub p99: f64,
}

/// Low quantiles of the stability margin (1/s): the tail that matters is the
/// least stable.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LowQuantiles {
    /// 1st percentile.
    #[serde(deserialize_with = "nan_if_null")]
    pub p01: f64,
    /// 5th percentile.
    #[serde(deserialize_with = "nan_if_null")]
    pub p05: f64,
    /// Median.
    #[serde(deserialize_with = "nan_if_null")]
    pub p50: f64,
}

/// A number that JSON may hold as `null` (serde_json writes NaN so): NaN.
pub fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// `q`-quantile of sorted `v` (type 7); NaN when empty.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let pos = q * (v.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    if i + 1 < v.len() {
        v[i] + f * (v[i + 1] - v[i])
    } else {
        v[i]
    }
}

impl Quantiles {
    /// Quantiles of the finite values in `v`.
    pub fn of(mut v: Vec<f64>) -> Self {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        Quantiles { p50: quantile(&v, 0.5), p95: quantile(&v, 0.95), p99: quantile(&v, 0.99) }
    }
}

/// Values kept exactly before a [`QuantileSketch`] switches to buckets.
pub const EXACT_QUANTILE_LIMIT: usize = 65_536;

/// Relative accuracy of the bucketed quantiles.
pub const SKETCH_RELATIVE_ERROR: f64 = 0.005;

/// Quantiles in bounded memory: exact (every value kept) up to
/// [`EXACT_QUANTILE_LIMIT`] values, then logarithmic buckets of relative width
/// `2·SKETCH_RELATIVE_ERROR` per sign (as DDSketch), so that memory stays flat
/// in the run count and each reported quantile is within 0.5 % of the value of
/// the requested rank.
#[derive(Clone, Debug, Default)]
pub struct QuantileSketch {
    exact: Vec<f64>,
    buckets: BTreeMap<i64, u64>,
    zeros: u64,
    count: u64,
    bucketed: bool,
}

/// Offset that keeps positive keys positive and negative keys negative.
const KEY_OFFSET: i64 = 1 << 40;

impl QuantileSketch {
    fn gamma() -> f64 {
        (1.0 + SKETCH_RELATIVE_ERROR) / (1.0 - SKETCH_RELATIVE_ERROR)
    }

    /// Bucket key: ordered as the values (negatives, then positives).
    fn key(v: f64) -> i64 {
        let k = (v.abs().ln() / Self::gamma().ln()).ceil() as i64 + KEY_OFFSET;
        if v > 0.0 {
            k
        } else {
            -k
        }
    }

    /// The representative value of a bucket (relative error ≤ SKETCH_RELATIVE_ERROR).
    fn value(key: i64) -> f64 {
        let g = Self::gamma();
        let v = 2.0 * g.powi((key.abs() - KEY_OFFSET) as i32) / (g + 1.0);
        if key > 0 {
            v
        } else {
            -v
        }
    }

    fn bucket(&mut self, v: f64) {
        if v.abs() < 1e-300 {
            self.zeros += 1;
        } else {
            *self.buckets.entry(Self::key(v)).or_insert(0) += 1;
        }
    }

    /// Add a value; non-finite values are left out.
    pub fn add(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        self.count += 1;
        if self.bucketed {
            self.bucket(v);
            return;
        }
        self.exact.push(v);
        if self.exact.len() > EXACT_QUANTILE_LIMIT {
            self.bucketed = true;
            for x in std::mem::take(&mut self.exact) {
                self.bucket(x);
            }
        }
    }

    /// The `q`-quantile (NaN when empty).
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        if !self.bucketed {
            let mut v = self.exact.clone();
            v.sort_by(f64::total_cmp);
            return quantile(&v, q);
        }
        // Keys sort in value order: negatives, then zero, then positives.
        let rank = (q * (self.count - 1) as f64).round() as u64;
        let mut seen = 0u64;
        let negatives = self.buckets.range(..0i64).map(|(&k, &c)| (k, c));
        let positives = self.buckets.range(0i64..).map(|(&k, &c)| (k, c));
        for (k, c) in negatives.chain(std::iter::once((0, self.zeros))).chain(positives) {
            seen += c;
            if rank < seen {
                return if k == 0 { 0.0 } else { Self::value(k) };
            }
        }
        self.buckets.keys().next_back().map_or(0.0, |&k| Self::value(k))
    }

    /// p50, p95 and p99.
    pub fn quantiles(&self) -> Quantiles {
        Quantiles { p50: self.quantile(0.5), p95: self.quantile(0.95), p99: self.quantile(0.99) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sketch_is_exact_when_small_and_within_half_a_percent_when_large() {
        let mut small = QuantileSketch::default();
        for v in [4.0, 1.0, 3.0, 2.0, f64::NAN] {
            small.add(v);
        }
        assert_eq!(small.quantile(0.5), 2.5);
        let mut big = QuantileSketch::default();
        let n = 300_000;
        let mut all = Vec::with_capacity(n);
        for i in 0..n {
            // A spread-out sample with zeros and negatives.
            let v = if i % 97 == 0 { 0.0 } else { ((i * 7919) % n) as f64 / n as f64 * 10.0 - 0.5 };
            big.add(v);
            all.push(v);
        }
        all.sort_by(f64::total_cmp);
        for q in [0.01, 0.5, 0.95, 0.99] {
            let want = all[(q * (n - 1) as f64).round() as usize];
            let got = big.quantile(q);
            assert!((got - want).abs() <= 0.0051 * want.abs() + 1e-12, "q {q}: {got} vs {want}");
        }
        assert!(big.buckets.len() < 3000, "{} buckets", big.buckets.len());
    }

    #[test]
    fn quantiles_interpolate() {
        let q = Quantiles::of(vec![4.0, 1.0, 3.0, 2.0, f64::NAN]);
        assert_eq!(q.p50, 2.5);
        assert!((q.p95 - 3.85).abs() < 1e-12);
    }
}
