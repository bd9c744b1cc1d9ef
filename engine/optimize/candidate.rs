//! One candidate design: its study (the file with the design written in),
//! its runs in a study folder of its own, and what `[optimize]` asks of them:
//! the objective and each constraint with their 95 % intervals, read back
//! from the folder's rows.
//!
//! The fitness CMA-ES minimises is the objective (negated for the yield)
//! for a feasible candidate, and `INFEASIBLE + Σ violation` otherwise, so
//! every feasible candidate ranks before every infeasible one and the less
//! infeasible before the more. For the pass-based objectives a tie-breaker
//! is added, at most a quarter of one run's worth: the mean badness
//! (`rare/badness.rs`, clamped to [-1, 1]) of the tenth of the runs closest
//! to failing ([`TIE_TAIL`]). On the plateaus of a yield on common random
//! numbers it still points towards more margin where the margin is thin,
//! which is what new sliders will test, rather than towards more margin
//! for sliders that have plenty.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::analysis::summary::quantile;
use crate::rare::badness::badness;
use crate::runner::{run_study, Existing, Progress, RunError, RunOptions};
use crate::stats::intervals::{paired_difference, quantile_interval, wilson, Z95};
use crate::stats::Status;
use crate::store::table::read_columns;
use crate::store::StudyFolder;
use crate::study::keys::Key;
use crate::study::optimize::{Optimize, Quantity};
use crate::study::stream::stream;
use crate::study::Study;

/// The fitness of every infeasible candidate starts here (above any objective).
pub const INFEASIBLE: f64 = 1e9;

/// The tie-breaker averages the badness of the worst `1/TIE_TAIL` of the runs.
pub const TIE_TAIL: usize = 10;

/// Bootstrap resamples of a paired quantile or mean difference.
pub const BOOTSTRAP: usize = 1000;

/// A quantity's value with its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its 95 % interval.
    pub ci95: [f64; 2],
}

/// A quantity of one candidate's runs: its estimate and what pairs it with
/// another candidate's (per replicate, in run order).
#[derive(Clone, Debug)]
pub struct Measured {
    /// The estimate.
    pub estimate: Estimate,
    /// Per run: the indicator (yield, contact rate, plain-MC failure) or the
    /// statistic (quantiles, means); empty for a rare-event estimate.
    pub per_run: Vec<f64>,
}

/// What one candidate's runs gave.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The design: every searched key and outer choice, file units.
    pub design: Vec<(Key, f64)>,
    /// Its study folder.
    pub folder: PathBuf,
    /// Runs spent.
    pub runs: u64,
    /// The objective.
    pub objective: Option<Measured>,
    /// Each constraint's quantity, in `[optimize] constraints` order.
    pub constraints: Vec<Estimate>,
    /// Whether every constraint holds (at its estimate).
    pub feasible: bool,
    /// The yield with its Wilson interval (NaN for a rare-event method).
    pub yield_: Estimate,
    /// Why the candidate is not a study (its file fails validation, or its
    /// nominal controller cannot be designed); it is then infeasible.
    pub invalid: Option<String>,
    /// Mean clamped badness of the runs closest to failing (the tie-breaker).
    tie: f64,
}

impl Evaluation {
    /// Lower is better; see the module documentation.
    pub fn fitness(&self, opt: &Optimize) -> f64 {
        let Some(obj) = &self.objective else { return INFEASIBLE * 10.0 };
        if !self.feasible {
            let v: f64 = opt.constraints.iter().zip(&self.constraints).map(|(c, e)| c.violation(e.value)).sum();
            return INFEASIBLE + v;
        }
        let value = obj.estimate.value;
        let sign = if opt.objective.maximised() { -1.0 } else { 1.0 };
        let tie = if obj.per_run.is_empty() || !pass_based(&opt.objective) {
            0.0
        } else {
            self.tie / (4.0 * obj.per_run.len() as f64)
        };
        let f = sign * value + tie;
        if f.is_nan() {
            INFEASIBLE * 2.0
        } else {
            f
        }
    }
}

/// Whether a quantity counts runs (one run changes it by 1/n).
fn pass_based(q: &Quantity) -> bool {
    matches!(q, Quantity::Yield | Quantity::FailureProbability | Quantity::ContactRate)
}

/// The columns a quantity reads besides `pass`.
fn column_of(q: &Quantity) -> Option<&'static str> {
    match q {
        Quantity::Quantile { column, .. } | Quantity::Mean { column } => Some(column),
        _ => None,
    }
}

/// Run `study` (the candidate `design`) into `folder` and measure it.
pub fn evaluate(
    study: Result<Study, String>,
    design: Vec<(Key, f64)>,
    folder: &Path,
    threads: Option<usize>,
    resume: bool,
) -> Result<Evaluation, RunError> {
    let invalid = |why: String| Evaluation {
        design: design.clone(),
        folder: folder.to_path_buf(),
        runs: 0,
        objective: None,
        constraints: Vec::new(),
        feasible: false,
        yield_: Estimate { value: f64::NAN, ci95: [f64::NAN; 2] },
        invalid: Some(why),
        tie: 0.0,
    };
    let study = match study {
        Ok(s) => s,
        Err(why) => return Ok(invalid(why)),
    };
    let opt = study.optimize().expect("an optimize study").clone();
    let mut opts = RunOptions::for_study(&study);
    opts.out_dir = folder.to_path_buf();
    opts.threads = threads;
    opts.progress = Progress::Quiet;
    opts.existing = if resume { Existing::Resume } else { Existing::Refuse };
    let report = match run_study(&study, &opts) {
        Ok(r) => r,
        Err(RunError::Design { run_id, source }) => {
            return Ok(invalid(format!("the controller cannot be designed (run {run_id}): {source}")))
        }
        Err(e) => return Err(e),
    };
    let summary = report.summary;
    let mut names = vec!["run_id", "pass", "contact_events", "fhm_max_abs_nm", "margin_per_s", "status"];
    for q in std::iter::once(&opt.objective).chain(opt.constraints.iter().map(|c| &c.quantity)) {
        if let Some(c) = column_of(q) {
            if !names.contains(&c) {
                names.push(c);
            }
        }
    }
    let fh0_design_nm = study.point_settings(0).params.slider.fh0 * 1e9;
    let rare = study.is_rare();
    let cols = if rare {
        None
    } else {
        Some(
            read_columns(&StudyFolder::new(folder).parts_dir(), &names, usize::MAX)
                .map_err(|e| RunError::Folder(e.to_string()))?,
        )
    };
    let measure = |q: &Quantity| -> Measured {
        let Some(c) = &cols else {
            let (p, ci) = (summary.failure_probability, summary.failure_probability_ci95);
            return Measured { estimate: Estimate { value: p, ci95: ci }, per_run: Vec::new() };
        };
        let indicator = |v: Vec<f64>| {
            let k = v.iter().filter(|&&x| x == 1.0).count() as u64;
            let (lo, hi) = wilson(k, v.len() as u64);
            Measured { estimate: Estimate { value: k as f64 / v.len().max(1) as f64, ci95: [lo, hi] }, per_run: v }
        };
        match q {
            Quantity::Yield => indicator(c.get("pass").to_vec()),
            Quantity::FailureProbability => indicator(c.get("pass").iter().map(|p| 1.0 - p).collect()),
            Quantity::ContactRate => {
                indicator(c.get("contact_events").iter().map(|&e| (e > 0.0) as u8 as f64).collect())
            }
            Quantity::Quantile { q, column } => {
                let v = c.get(column).to_vec();
                Measured { estimate: quantile_estimate(&v, *q), per_run: v }
            }
            Quantity::Mean { column } => {
                let v = c.get(column).to_vec();
                Measured { estimate: mean_estimate(&v), per_run: v }
            }
        }
    };
    let objective = measure(&opt.objective);
    let constraints: Vec<Estimate> = opt.constraints.iter().map(|c| measure(&c.quantity).estimate).collect();
    let feasible = opt.constraints.iter().zip(&constraints).all(|(c, e)| c.violation(e.value) == 0.0);
    let (yield_, tie) = match &cols {
        Some(c) => {
            let n = c.rows();
            let k = c.get("pass").iter().filter(|&&p| p == 1.0).count() as u64;
            let (lo, hi) = wilson(k, n as u64);
            let mut b: Vec<f64> = (0..n)
                .map(|i| {
                    let status = Status::ALL.into_iter().find(|s| s.name() == c.status[i]).unwrap_or(Status::Diverged);
                    badness(status, c.get("fhm_max_abs_nm")[i], c.get("margin_per_s")[i], fh0_design_nm)
                        .clamp(-1.0, 1.0)
                })
                .collect();
            // The tenth of the runs closest to failing (or failing worst).
            b.sort_by(|x, y| y.total_cmp(x));
            let tail = n.div_ceil(TIE_TAIL).max(1);
            let tie = b.iter().take(tail).sum::<f64>() / tail as f64;
            (Estimate { value: k as f64 / n.max(1) as f64, ci95: [lo, hi] }, tie)
        }
        None => (Estimate { value: f64::NAN, ci95: [f64::NAN; 2] }, 0.0),
    };
    Ok(Evaluation {
        design,
        folder: folder.to_path_buf(),
        runs: summary.runs_used.max(summary.runs),
        objective: Some(objective),
        constraints,
        feasible,
        yield_,
        invalid: None,
        tie,
    })
}

/// The `q`-quantile of the finite values of `v`, with its order-statistic interval.
fn quantile_estimate(v: &[f64], q: f64) -> Estimate {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(f64::total_cmp);
    let (lo, hi) = quantile_interval(&s, q);
    Estimate { value: quantile(&s, q), ci95: [lo, hi] }
}

/// The mean of the finite values of `v`, with its normal 95 % interval.
fn mean_estimate(v: &[f64]) -> Estimate {
    let s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let n = s.len() as f64;
    let m = s.iter().sum::<f64>() / n;
    let sd = (s.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    let h = Z95 * sd / n.sqrt();
    Estimate { value: m, ci95: [m - h, m + h] }
}

/// `b - a` of the objective on the same draws, with its 95 % interval:
/// McNemar's for counted quantities, a paired bootstrap ([`BOOTSTRAP`]
/// resamples of the replicates, seeded by `seed`) for quantiles and means,
/// and the two intervals combined for rare-event estimates (not paired).
pub fn paired(q: &Quantity, a: &Measured, b: &Measured, seed: u64) -> Estimate {
    let n = a.per_run.len();
    if n == 0 || n != b.per_run.len() {
        let d = b.estimate.value - a.estimate.value;
        let half = |m: &Measured| (m.estimate.ci95[1] - m.estimate.ci95[0]) / 2.0;
        let h = (half(a).powi(2) + half(b).powi(2)).sqrt();
        return Estimate { value: d, ci95: [d - h, d + h] };
    }
    if pass_based(q) {
        let (d, (lo, hi), _, _) = paired_difference(
            &a.per_run.iter().map(|x| *x == 1.0).collect::<Vec<_>>(),
            &b.per_run.iter().map(|x| *x == 1.0).collect::<Vec<_>>(),
        );
        return Estimate { value: d, ci95: [lo, hi] };
    }
    let stat = |v: &[f64]| match q {
        Quantity::Quantile { q, .. } => quantile_estimate(v, *q).value,
        _ => mean_estimate(v).value,
    };
    let d = stat(&b.per_run) - stat(&a.per_run);
    use rand::RngExt;
    let mut rng = stream(seed, "optimize paired bootstrap", 0);
    let (mut xa, mut xb) = (vec![0.0; n], vec![0.0; n]);
    let mut diffs: Vec<f64> = (0..BOOTSTRAP)
        .map(|_| {
            for i in 0..n {
                let j = rng.random_range(0..n);
                xa[i] = a.per_run[j];
                xb[i] = b.per_run[j];
            }
            stat(&xb) - stat(&xa)
        })
        .filter(|x| x.is_finite())
        .collect();
    diffs.sort_by(f64::total_cmp);
    Estimate { value: d, ci95: [quantile(&diffs, 0.025), quantile(&diffs, 0.975)] }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measured(v: Vec<f64>, q: &Quantity) -> Measured {
        let estimate = match q {
            Quantity::Quantile { q, .. } => quantile_estimate(&v, *q),
            _ => mean_estimate(&v),
        };
        Measured { estimate, per_run: v }
    }

    #[test]
    fn a_shift_of_every_slider_is_a_tight_paired_difference() {
        // The same 400 sliders, each 1 V higher in b: the paired bootstrap
        // sees the shift and almost nothing else.
        let q = Quantity::Quantile { q: 0.99, column: "v_peak_v" };
        let a: Vec<f64> = (0..400).map(|i| 20.0 + ((i * 37) % 101) as f64 / 10.0).collect();
        let b: Vec<f64> = a.iter().map(|x| x + 1.0).collect();
        let d = paired(&q, &measured(a, &q), &measured(b, &q), 1);
        assert!((d.value - 1.0).abs() < 1e-12, "{d:?}");
        assert!(d.ci95[0] <= 1.0 && 1.0 <= d.ci95[1] && d.ci95[1] - d.ci95[0] < 1e-9, "{d:?}");
        let m = Quantity::Mean { column: "v_peak_v" };
        let x: Vec<f64> = (0..100).map(f64::from).collect();
        let e = mean_estimate(&x);
        assert!((e.value - 49.5).abs() < 1e-12 && e.ci95[0] < 49.5 && e.ci95[1] > 49.5);
        let d = paired(&m, &measured(x.clone(), &m), &measured(x, &m), 1);
        assert_eq!(d.value, 0.0);
    }
}
