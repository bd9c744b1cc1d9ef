//! What failed and why, in words: the failure modes of a study's runs (from
//! their statuses and the capture column) with, for each, the varied input
//! whose one threshold best separates the runs that failed so from the rest.
//! This is what a run's closing lines say ("4.1 % captured in contact, 61 %
//! of them after a bump; 0.8 % linearly unstable, 100 % at length_mm below
//! 0.4933"), built from the rows, never from a fixed text.

use serde::{Deserialize, Serialize};

use super::sensitivity::SENSITIVITY_ROWS;
use crate::stats::Status;

/// A failure mode: a set of runs that failed the same way.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// In contact at the last step.
    Captured,
    /// Touched the disk and flew again.
    Touched,
    /// Linearly unstable at its equilibrium.
    Unstable,
    /// No flying equilibrium it can hold (none out of contact, or its
    /// voltage beyond `v_max_v`): it starts from rest and cannot fly
    /// (docs/model.md §12, §14).
    NoEquilibrium,
    /// FHM beyond ±10 % of the design gap, without contact.
    FhmExceeded,
    /// The state left the model (non-finite, or the gap out of range).
    Diverged,
    /// The study's step is too long for the run's own dynamics.
    DtUnstable,
    /// The adaptive integrator could not meet the tolerances within its work bound.
    StepLimit,
    /// The run's controller could not be designed.
    DesignFailed,
}

impl Mode {
    /// The mode of a failed run with `status`, in contact at its end or
    /// not, of stability margin `margin_per_s` (NaN: no equilibrium).
    pub fn of(status: Status, in_contact_at_end: bool, margin_per_s: f64) -> Option<Mode> {
        match status {
            Status::Ok => None,
            Status::Contact if in_contact_at_end => Some(Mode::Captured),
            Status::Contact => Some(Mode::Touched),
            Status::Unstable if margin_per_s.is_nan() => Some(Mode::NoEquilibrium),
            Status::Unstable => Some(Mode::Unstable),
            Status::FhmExceeded => Some(Mode::FhmExceeded),
            Status::Diverged => Some(Mode::Diverged),
            Status::DtUnstable => Some(Mode::DtUnstable),
            Status::StepLimit => Some(Mode::StepLimit),
            Status::DesignFailed => Some(Mode::DesignFailed),
        }
    }

    /// Whether a bump can cause it (the sentence then says how many met one).
    pub fn from_the_disk(self) -> bool {
        matches!(self, Mode::Captured | Mode::Touched | Mode::FhmExceeded | Mode::Diverged)
    }

    /// How the closing line says it.
    pub fn phrase(self) -> &'static str {
        match self {
            Mode::Captured => "captured in contact",
            Mode::Touched => "touched the disk and flew again",
            Mode::Unstable => "linearly unstable",
            Mode::NoEquilibrium => {
                "with no flying equilibrium it can hold (none out of contact, or not within v_max_v)"
            }
            Mode::FhmExceeded => "beyond ±10 % FHM",
            Mode::Diverged => "diverged",
            Mode::DtUnstable => "unstable at this dt",
            Mode::StepLimit => "stopped at the adaptive step's work bound (tolerances it could not meet)",
            Mode::DesignFailed => "without a controller design",
        }
    }
}

/// The threshold of one input that best separates a mode's runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Driver {
    /// The input column.
    pub key: String,
    /// `true`: the mode's runs lie below `threshold`; `false`: above.
    pub below: bool,
    /// The threshold (file units), midway between two drawn values.
    pub threshold: f64,
    /// Share of the mode's runs on that side.
    pub covers: f64,
    /// Share of the runs on that side that fail in this mode.
    pub rate_there: f64,
}

/// One failure mode of a study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cause {
    /// The mode.
    pub mode: Mode,
    /// Runs that failed so.
    pub runs: u64,
    /// Their share of all runs read.
    pub share: f64,
    /// Share of them that met a bump in the statistics window.
    pub after_bump: f64,
    /// The input that separates them best, when one does (Youden's
    /// J = covers − false-alarm share ≥ [`MIN_SEPARATION`]).
    pub driver: Option<Driver>,
}

/// A driver is named only when its threshold separates at least this well
/// (Youden's J, **chosen**).
pub const MIN_SEPARATION: f64 = 0.5;

/// The best threshold of `x` for the indicator `f` (same length, no NaN in
/// `x`): the side and cut maximising Youden's J = TPR − FPR, with its J.
pub fn best_threshold(x: &[f64], f: &[bool]) -> Option<(bool, f64, f64, f64, f64)> {
    let n = x.len();
    let k = f.iter().filter(|&&b| b).count();
    if k == 0 || k == n {
        return None;
    }
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let (kf, nf) = (k as f64, (n - k) as f64);
    let mut best: Option<(f64, bool, f64, usize, usize)> = None;
    let (mut tp, mut fp) = (0usize, 0usize);
    for w in 0..n - 1 {
        if f[idx[w]] {
            tp += 1;
        } else {
            fp += 1;
        }
        let (a, b) = (x[idx[w]], x[idx[w + 1]]);
        if a == b {
            continue;
        }
        let cut = 0.5 * (a + b);
        // Below the cut: (tp, fp); above: the rest.
        for (below, t, p) in [(true, tp, fp), (false, k - tp, (n - k) - fp)] {
            let j = t as f64 / kf - p as f64 / nf;
            if best.is_none_or(|(bj, ..)| j > bj) {
                best = Some((j, below, cut, t, p));
            }
        }
    }
    best.map(|(j, below, cut, t, p)| (below, cut, j, t as f64 / kf, t as f64 / (t + p).max(1) as f64))
}

/// The failure modes of runs with `status`, `captured` (in contact at the
/// end), `margins` (1/s, NaN without an equilibrium) and `bumps` met, with
/// drivers among `inputs` (name, values), most frequent first.
pub fn causes(
    status: &[Status],
    captured: &[bool],
    margins: &[f64],
    bumps: &[f64],
    inputs: &[(String, &[f64])],
) -> Vec<Cause> {
    let n = status.len();
    let modes: Vec<Option<Mode>> =
        (0..n).map(|i| Mode::of(status[i], captured[i], margins.get(i).copied().unwrap_or(0.0))).collect();
    let mut present: Vec<Mode> = modes.iter().flatten().copied().collect();
    present.sort();
    present.dedup();
    let mut out: Vec<Cause> = present
        .into_iter()
        .map(|mode| {
            let f: Vec<bool> = modes.iter().map(|m| *m == Some(mode)).collect();
            let runs = f.iter().filter(|&&b| b).count();
            let met = f.iter().zip(bumps).filter(|(&b, &m)| b && m > 0.0).count();
            let driver = inputs
                .iter()
                .filter(|(_, v)| v.len() == n && v.iter().all(|x| x.is_finite()))
                .filter_map(|(key, v)| {
                    let (below, threshold, j, covers, rate_there) = best_threshold(v, &f)?;
                    Some((j, Driver { key: key.clone(), below, threshold, covers, rate_there }))
                })
                .filter(|(j, _)| *j >= MIN_SEPARATION)
                .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.key.cmp(&a.1.key)))
                .map(|(_, d)| d);
            Cause {
                mode,
                runs: runs as u64,
                share: runs as f64 / n as f64,
                after_bump: met as f64 / runs.max(1) as f64,
                driver,
            }
        })
        .collect();
    out.sort_by(|a, b| b.runs.cmp(&a.runs).then(a.mode.cmp(&b.mode)));
    out
}

/// The causes over the parts in `dir` (the first [`SENSITIVITY_ROWS`] runs),
/// with drivers among the varied `inputs`.
pub fn from_parts(dir: &std::path::Path, inputs: &[String]) -> Result<Vec<Cause>, crate::store::BadPart> {
    let mut names: Vec<&str> = vec!["status", "in_contact_at_end", "margin_per_s", "bumps_met"];
    names.extend(inputs.iter().map(String::as_str));
    let cols = crate::store::table::read_columns(dir, &names, SENSITIVITY_ROWS)?;
    let status: Vec<Status> = cols
        .status
        .iter()
        .map(|s| Status::ALL.into_iter().find(|v| v.name() == s).unwrap_or(Status::Diverged))
        .collect();
    let captured: Vec<bool> = cols.get("in_contact_at_end").iter().map(|&v| v != 0.0).collect();
    let pairs: Vec<(String, &[f64])> = inputs.iter().map(|k| (k.clone(), cols.get(k))).collect();
    Ok(causes(&status, &captured, cols.get("margin_per_s"), cols.get("bumps_met"), &pairs))
}

/// The causes as one sentence: "what failed: 4.1 % captured in contact (61 %
/// after a bump; 93 % at bias_v above 0.84, where 12 % of the runs fail
/// so), …"; `None` when nothing failed.
pub fn sentence(causes: &[Cause]) -> Option<String> {
    if causes.is_empty() {
        return None;
    }
    let parts: Vec<String> = causes
        .iter()
        .map(|c| {
            let mut notes = Vec::new();
            if c.mode.from_the_disk() && c.after_bump > 0.0 {
                notes.push(format!("{:.0} % after a bump", 100.0 * c.after_bump));
            }
            if let Some(d) = &c.driver {
                notes.push(format!(
                    "{:.0} % at {} {} {}, where {} of the runs fail so",
                    100.0 * d.covers,
                    d.key,
                    if d.below { "below" } else { "above" },
                    super::format::significant(d.threshold, 4),
                    percent(d.rate_there)
                ));
            }
            let notes = if notes.is_empty() { String::new() } else { format!(" ({})", notes.join("; ")) };
            format!("{} {}{notes}", percent(c.share), c.mode.phrase())
        })
        .collect();
    Some(format!("what failed: {}", parts.join(", ")))
}

/// A share as a percentage with the digits it needs (0.012 % stays visible).
fn percent(share: f64) -> String {
    if share >= 0.1 {
        format!("{:.0} %", 100.0 * share)
    } else {
        format!("{} %", super::format::significant(100.0 * share, 2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_that_separates_a_mode_is_found() {
        // Runs fail below 0.495 in x; y is unrelated.
        let x: Vec<f64> = (0..200).map(|i| 0.49 + 0.02 * i as f64 / 199.0).collect();
        let y: Vec<f64> = (0..200).map(|i| ((i * 37) % 200) as f64).collect();
        let status: Vec<Status> = x.iter().map(|&v| if v < 0.495 { Status::Unstable } else { Status::Ok }).collect();
        let c = causes(&status, &[false; 200], &[1.0; 200], &[0.0; 200], &[("y".into(), &y), ("x".into(), &x)]);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].mode, Mode::Unstable);
        let d = c[0].driver.as_ref().expect("x separates");
        assert_eq!(d.key, "x");
        assert!(d.below && (d.threshold - 0.495).abs() < 1e-4, "{d:?}");
        assert_eq!((d.covers, d.rate_there), (1.0, 1.0));
        let s = sentence(&c).unwrap();
        assert!(s.starts_with("what failed: 25 % linearly unstable (100 % at x below 0.495"), "{s}");
    }

    #[test]
    fn captured_and_touched_runs_are_told_apart() {
        let status = [Status::Contact, Status::Contact, Status::Ok, Status::Contact];
        let captured = [true, false, false, true];
        let c = causes(&status, &captured, &[1.0; 4], &[1.0, 0.0, 0.0, 0.0], &[]);
        assert_eq!((c[0].mode, c[0].runs, c[0].after_bump), (Mode::Captured, 2, 0.5));
        assert_eq!((c[1].mode, c[1].runs), (Mode::Touched, 1));
        assert!(c.iter().all(|c| c.driver.is_none()));
        assert_eq!(sentence(&[]), None);
    }
}
