//! The Sobol indices of a `method = "sobol"` study, from its rows:
//! `summary.json`'s `sobol` block, the terminal's table sorted by S_T, and
//! the tolerance allocation in words (the inputs that explain most of the
//! failures, and the share left to interactions, Σ S_T − Σ S₁).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::quantiles::nan_if_null;
use crate::stats::sobol::{analyze, Index};
use crate::store::table::read_columns;
use crate::store::BadPart;
use crate::study::sobol::DISK_GROUP;
use crate::study::Study;

/// One output's decomposition in `summary.json`: its mean and variance, and
/// per input group `{s1, s1_ci95, st, st_ci95}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolOutput {
    /// The output's mean over the rows used.
    #[serde(deserialize_with = "nan_if_null")]
    pub mean: f64,
    /// Its variance.
    #[serde(deserialize_with = "nan_if_null")]
    pub var: f64,
    /// Base samples used (those with a non-finite output in a block are left out).
    pub base_samples: u64,
    /// Base samples left out.
    pub dropped: u64,
    /// The indices, by input group.
    #[serde(flatten)]
    pub inputs: BTreeMap<String, Index>,
}

/// The indices of every `[sobol]` output of `study`, from the parts in `dir`.
pub fn from_parts(dir: &std::path::Path, study: &Study) -> Result<BTreeMap<String, SobolOutput>, BadPart> {
    let Some(design) = study.sobol() else { return Ok(BTreeMap::new()) };
    let mut names: Vec<&str> = vec!["run_id"];
    names.extend(design.outputs.iter().map(String::as_str));
    let cols = read_columns(dir, &names, usize::MAX)?;
    let ids = cols.get("run_id");
    let mut out = BTreeMap::new();
    for (k, name) in design.outputs.iter().enumerate() {
        let mut y = vec![f64::NAN; study.total_runs() as usize];
        for (&id, &v) in ids.iter().zip(cols.get(name)) {
            if let Some(slot) = y.get_mut(id as usize) {
                *slot = v;
            }
        }
        // Each output has its own bootstrap stream, the same on every run.
        let an =
            analyze(&y, design.groups.len(), design.resamples, study.seed() ^ (k as u64 + 1).wrapping_mul(0x9e37_79b9));
        out.insert(
            name.clone(),
            SobolOutput {
                mean: an.mean,
                var: an.var,
                base_samples: an.used as u64,
                dropped: an.dropped as u64,
                inputs: design.groups.iter().cloned().zip(an.indices).collect(),
            },
        );
    }
    Ok(out)
}

/// The inputs of `o` by S_T, largest first.
pub fn ranked(o: &SobolOutput) -> Vec<(&String, &Index)> {
    let mut v: Vec<(&String, &Index)> = o.inputs.iter().collect();
    v.sort_by(|a, b| b.1.st.total_cmp(&a.1.st).then(a.0.cmp(b.0)));
    v
}

/// A 95 % interval as the table prints it; one of no width (every resample
/// the same: no spread to estimate from) is not an interval, and says so.
fn interval(ci: [f64; 2]) -> String {
    let fixed = (format!("{:.3}", ci[0]), format!("{:.3}", ci[1]));
    if !(ci[1] - ci[0] > 0.0) {
        "(no spread)".to_string()
    } else if fixed.0 == fixed.1 {
        // Narrower than the table's digits: in significant digits instead.
        format!("[{:.2e}, {:.2e}]", ci[0], ci[1])
    } else {
        format!("[{}, {}]", fixed.0, fixed.1)
    }
}

/// The table for the terminal: per output, the inputs sorted by S_T.
pub fn table(sobol: &BTreeMap<String, SobolOutput>) -> String {
    let mut o = String::new();
    for (name, s) in sobol {
        let _ = writeln!(
            o,
            "\nSobol indices of {name} (mean {:.4e}, variance {:.4e}, {} base samples{}; 95 % bootstrap intervals)",
            s.mean,
            s.var,
            s.base_samples,
            if s.dropped > 0 { format!(", {} left out for a non-finite value", s.dropped) } else { String::new() }
        );
        let _ = writeln!(o, "{:<18} {:>8} {:>20} {:>8} {:>20}", "input", "S1", "95% CI", "ST", "95% CI");
        for (k, i) in ranked(s) {
            let _ = writeln!(
                o,
                "{k:<18} {:>8.3} {:>20} {:>8.3} {:>20}",
                i.s1,
                interval(i.s1_ci95),
                i.st,
                interval(i.st_ci95)
            );
        }
    }
    o
}

/// The tolerance allocation in words, from the indices of `pass`: which
/// inputs explain most of the failures, and how much is left to interactions.
pub fn allocation(sobol: &BTreeMap<String, SobolOutput>) -> Option<String> {
    let s = sobol.get("pass")?;
    if !(s.var > 0.0) {
        return Some("every run has the same fate: no input explains a failure".into());
    }
    let r = ranked(s);
    let mut named = Vec::new();
    let mut covered = 0.0;
    for (k, i) in r.iter().filter(|(k, _)| k.as_str() != DISK_GROUP) {
        if covered >= 0.8 || i.st < 0.05 {
            break;
        }
        named.push(format!("{k} (S_T {:.2}, S1 {:.2})", i.st, i.s1));
        covered += i.st;
    }
    let sum_st: f64 = s.inputs.values().map(|i| i.st).sum();
    let sum_s1: f64 = s.inputs.values().map(|i| i.s1).sum();
    let mut head = if named.is_empty() {
        "no tolerance explains 5 % of the variance of pass/fail".to_string()
    } else {
        format!(
            "of the tolerances, {} explain most of the failures: tighten {} first",
            named.join(" and "),
            if named.len() == 1 { "it" } else { "these" }
        )
    };
    if let Some(d) = s.inputs.get(DISK_GROUP).filter(|d| d.st >= 0.05) {
        head = format!("the disk (waviness phases, bumps) carries S_T {:.2}, which no tolerance removes; {head}", d.st);
    }
    Some(format!("{head}; interactions carry Σ S_T − Σ S1 = {:.2} ({:.2} − {:.2})", sum_st - sum_s1, sum_st, sum_s1))
}
