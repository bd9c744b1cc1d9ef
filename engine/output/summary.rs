//! `summary.json`: per sweep point, runs, passes, yield with its 95 % Wilson
//! interval, contact rate, status counts and quantiles of FHM rms and voltage
//! peak.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::readback::RowDigest;
use super::sensitivity::Sensitivity;
use crate::stats::Status;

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

/// 95 % Wilson score interval of `k` successes in `n` trials.
pub fn wilson(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let z = 1.959963984540054;
    let (n, p) = (n as f64, k as f64 / n as f64);
    let den = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / den;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / den;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// One sweep point's summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointSummary {
    /// Sweep point index.
    pub point: u64,
    /// Swept keys and their values at this point.
    pub sweep: Vec<(String, f64)>,
    /// Runs.
    pub runs: u64,
    /// Runs with `pass`.
    pub passes: u64,
    /// passes / runs.
    #[serde(rename = "yield")]
    pub yield_: f64,
    /// 95 % Wilson interval, low end.
    pub yield_lo: f64,
    /// 95 % Wilson interval, high end.
    pub yield_hi: f64,
    /// Fraction of runs with at least one contact event.
    pub contact_rate: f64,
    /// Runs per status.
    pub status: BTreeMap<String, u64>,
    /// FHM rms quantiles (nm).
    pub fhm_rms_nm: Quantiles,
    /// max |FHM| quantiles (nm).
    pub fhm_max_abs_nm: Quantiles,
    /// Voltage peak quantiles (V).
    pub v_peak_v: Quantiles,
    /// Fraction of runs that are linearly unstable at their own equilibrium
    /// (`margin_per_s < 0`, or no equilibrium out of contact), SPEC §12:
    /// whatever else happened in the run, these fail given time.
    #[serde(default)]
    pub unstable_rate: f64,
    /// Low quantiles of `margin_per_s` (1/s), SPEC §12.
    #[serde(default)]
    pub margin_per_s: LowQuantiles,
}

/// The whole study's summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Study name.
    pub study: String,
    /// Spec hash.
    pub spec_hash: String,
    /// Total runs summarised.
    pub runs: u64,
    /// Per point.
    pub points: Vec<PointSummary>,
    /// The varied inputs ranked by their effect on `pass` (Spearman ρ), largest first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensitivity: Vec<Sensitivity>,
}

/// Accumulates rows of one point.
#[derive(Clone, Debug, Default)]
pub struct PointAccumulator {
    runs: u64,
    passes: u64,
    contacts: u64,
    status: [u64; Status::ALL.len()],
    fhm_rms: QuantileSketch,
    fhm_max: QuantileSketch,
    v_peak: QuantileSketch,
    unstable: u64,
    margin: QuantileSketch,
}

impl PointAccumulator {
    /// Runs added so far.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// Add one run.
    pub fn add(&mut self, r: &RowDigest) {
        self.runs += 1;
        self.passes += r.pass as u64;
        self.contacts += (r.contact_events > 0) as u64;
        self.status[Status::ALL.iter().position(|s| *s == r.status).expect("known status")] += 1;
        self.fhm_rms.add(r.fhm_rms_nm);
        self.fhm_max.add(r.fhm_max_abs_nm);
        self.v_peak.add(r.v_peak_v);
        self.unstable += !(r.margin_per_s >= 0.0) as u64;
        self.margin.add(r.margin_per_s);
    }

    /// Finish as the summary of `point` with sweep values `sweep`.
    pub fn finish(self, point: u64, sweep: Vec<(String, f64)>) -> PointSummary {
        let (lo, hi) = wilson(self.passes, self.runs);
        let n = self.runs.max(1) as f64;
        PointSummary {
            point,
            sweep,
            runs: self.runs,
            passes: self.passes,
            yield_: self.passes as f64 / n,
            yield_lo: lo,
            yield_hi: hi,
            contact_rate: self.contacts as f64 / n,
            status: Status::ALL.iter().zip(self.status).map(|(s, c)| (s.name().to_string(), c)).collect(),
            fhm_rms_nm: self.fhm_rms.quantiles(),
            fhm_max_abs_nm: self.fhm_max.quantiles(),
            v_peak_v: self.v_peak.quantiles(),
            unstable_rate: self.unstable as f64 / n,
            margin_per_s: LowQuantiles {
                p01: self.margin.quantile(0.01),
                p05: self.margin.quantile(0.05),
                p50: self.margin.quantile(0.5),
            },
        }
    }
}

impl Summary {
    /// As a table for a terminal.
    pub fn table(&self) -> String {
        let mut out = String::new();
        let sweep_names: Vec<String> =
            self.points.first().map(|p| p.sweep.iter().map(|(k, _)| k.clone()).collect()).unwrap_or_default();
        let mut header: Vec<String> = vec!["point".into()];
        header.extend(sweep_names.iter().cloned());
        header.extend(
            [
                "runs",
                "yield",
                "95% CI",
                "contact",
                "unstable",
                "margin p05 1/s",
                "fhm_rms p50/p95 nm",
                "v_peak p50/p95 V",
            ]
            .map(String::from),
        );
        let mut rows = vec![header];
        for p in &self.points {
            let mut r = vec![p.point.to_string()];
            r.extend(p.sweep.iter().map(|(_, v)| format!("{v}")));
            r.push(p.runs.to_string());
            r.push(format!("{:.1} %", 100.0 * p.yield_));
            r.push(format!("{:.1}–{:.1} %", 100.0 * p.yield_lo, 100.0 * p.yield_hi));
            r.push(format!("{:.1} %", 100.0 * p.contact_rate));
            r.push(format!("{:.1} %", 100.0 * p.unstable_rate));
            r.push(format!("{:.0}", p.margin_per_s.p05));
            r.push(format!("{:.4} / {:.4}", p.fhm_rms_nm.p50, p.fhm_rms_nm.p95));
            r.push(format!("{:.3} / {:.3}", p.v_peak_v.p50, p.v_peak_v.p95));
            rows.push(r);
        }
        let widths: Vec<usize> =
            (0..rows[0].len()).map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
        for (i, r) in rows.iter().enumerate() {
            let line: Vec<String> = r.iter().zip(&widths).map(|(s, w)| format!("{s:>w$}")).collect();
            out.push_str(line.join("  ").trim_end());
            out.push('\n');
            if i == 0 {
                out.push_str(&widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>().join("  "));
                out.push('\n');
            }
        }
        if !self.sensitivity.is_empty() {
            let top: Vec<String> =
                self.sensitivity.iter().take(5).map(|s| format!("{} {:+.2}", s.key, s.rho_pass)).collect();
            out.push_str(&format!("\nwhat costs yield (Spearman ρ with pass): {}\n", top.join(", ")));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_known_values() {
        // 8 of 10: Wilson 95 % interval 0.4902–0.9433.
        let (lo, hi) = wilson(8, 10);
        assert!((lo - 0.4902).abs() < 1e-4 && (hi - 0.9433).abs() < 1e-4, "{lo} {hi}");
        assert_eq!(wilson(0, 5).0, 0.0);
    }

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
