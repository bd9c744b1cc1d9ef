//! `summary.json`: per sweep point, runs, passes, yield with its 95 % Wilson
//! interval, contact rate, status counts and quantiles of FHM rms and voltage
//! peak.

use std::collections::BTreeMap;

use serde::Serialize;

use super::parquet::RunRow;
use crate::stats::Status;

/// Quantiles p50/p95/p99 (linear interpolation between order statistics).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Quantiles {
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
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
#[derive(Clone, Debug, PartialEq, Serialize)]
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
}

/// The whole study's summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Study name.
    pub study: String,
    /// Spec hash.
    pub spec_hash: String,
    /// Total runs summarised.
    pub runs: u64,
    /// Per point.
    pub points: Vec<PointSummary>,
}

/// Accumulates rows of one point.
#[derive(Clone, Debug, Default)]
pub struct PointAccumulator {
    runs: u64,
    passes: u64,
    contacts: u64,
    status: [u64; 4],
    fhm_rms: Vec<f64>,
    fhm_max: Vec<f64>,
    v_peak: Vec<f64>,
}

impl PointAccumulator {
    /// Add one run.
    pub fn add(&mut self, r: &RunRow) {
        self.runs += 1;
        self.passes += r.stats.pass() as u64;
        self.contacts += (r.stats.contact_events > 0) as u64;
        self.status[Status::ALL.iter().position(|s| *s == r.stats.status).expect("known status")] += 1;
        self.fhm_rms.push(r.stats.fhm_rms_nm);
        self.fhm_max.push(r.stats.fhm_max_abs_nm);
        self.v_peak.push(r.stats.v_peak_v);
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
            fhm_rms_nm: Quantiles::of(self.fhm_rms),
            fhm_max_abs_nm: Quantiles::of(self.fhm_max),
            v_peak_v: Quantiles::of(self.v_peak),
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
        header
            .extend(["runs", "yield", "95% CI", "contact", "fhm_rms p50/p95 nm", "v_peak p50/p95 V"].map(String::from));
        let mut rows = vec![header];
        for p in &self.points {
            let mut r = vec![p.point.to_string()];
            r.extend(p.sweep.iter().map(|(_, v)| format!("{v}")));
            r.push(p.runs.to_string());
            r.push(format!("{:.1} %", 100.0 * p.yield_));
            r.push(format!("{:.1}–{:.1} %", 100.0 * p.yield_lo, 100.0 * p.yield_hi));
            r.push(format!("{:.1} %", 100.0 * p.contact_rate));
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
    fn quantiles_interpolate() {
        let q = Quantiles::of(vec![4.0, 1.0, 3.0, 2.0, f64::NAN]);
        assert_eq!(q.p50, 2.5);
        assert!((q.p95 - 3.85).abs() < 1e-12);
    }
}
