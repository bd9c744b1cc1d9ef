//! `summary.json`: per sweep point, runs, passes, yield with its 95 % Wilson
//! interval, contact rate, status counts and quantiles of FHM rms and voltage
//! peak.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::format::significant;
use super::sensitivity::Sensitivity;
use super::settling::{Settling, SLOW_SETTLING_WARN};
use crate::rare::Stop;
use crate::stats::Status;
use crate::store::readback::RowDigest;
use crate::study::Method;

pub use super::estimator::{EstimatorSummary, FailureDescription, FormMode, FormSummary, ProposalComponent};
pub use super::quantiles::{
    nan_if_null, quantile, LowQuantiles, QuantileSketch, Quantiles, EXACT_QUANTILE_LIMIT, SKETCH_RELATIVE_ERROR,
};
pub use crate::stats::intervals::{equivalent_mc_runs, per_bump_failure, poisson_interval, wilson, Z95};

/// A sweep coordinate: a number in file units, or the word of a swept word
/// setting (`law`, `design`); in `summary.json` a JSON number or string.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Coord {
    /// A number.
    Num(f64),
    /// A word.
    Word(String),
}

impl Coord {
    /// The number (NaN for a word).
    pub fn as_f64(&self) -> f64 {
        match self {
            Coord::Num(x) => *x,
            Coord::Word(_) => f64::NAN,
        }
    }
}

impl std::fmt::Display for Coord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Coord::Num(x) => write!(f, "{x}"),
            Coord::Word(w) => f.write_str(w),
        }
    }
}

/// One sweep point's summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointSummary {
    /// Sweep point index.
    pub point: u64,
    /// Swept keys and their values at this point.
    pub sweep: Vec<(String, Coord)>,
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
    /// Fraction of runs in contact at their last step: captured, where a
    /// touchdown that recovers is not (docs/model.md §14).
    #[serde(default)]
    pub capture_rate: f64,
    /// Fraction of runs that are linearly stable but in whose statistics
    /// window their start is still more than 5 % of a switch-on transient
    /// (`settling::Settling::left`: each run's own margin and mode, and the fade-in).
    #[serde(default)]
    pub slow_settling_rate: f64,
    /// Runs per status.
    pub status: BTreeMap<String, u64>,
    /// FHM rms quantiles (nm).
    pub fhm_rms_nm: Quantiles,
    /// max |FHM| quantiles (nm).
    pub fhm_max_abs_nm: Quantiles,
    /// Voltage peak quantiles (V).
    pub v_peak_v: Quantiles,
    /// Fraction of runs that are linearly unstable at their own equilibrium
    /// (`margin_per_s < 0`, or no equilibrium out of contact), docs/model.md §12:
    /// whatever else happened in the run, these fail given time.
    #[serde(default)]
    pub unstable_rate: f64,
    /// Low quantiles of `margin_per_s` (1/s), docs/model.md §12.
    #[serde(default)]
    pub margin_per_s: LowQuantiles,
    /// Contact events per bump met and per mm of track, with 95 % intervals:
    /// exposure rates that do not depend on the run length (present when the
    /// runs met bumps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bump_rates: Option<BumpRates>,
    /// What the point's runs cost: steps taken, rejected attempts (adaptive
    /// steps) and right-hand-side evaluations, summed over its runs.
    #[serde(default)]
    pub steps: u64,
    /// See `steps`.
    #[serde(default)]
    pub rejected_steps: u64,
    /// See `steps`.
    #[serde(default)]
    pub rhs_evaluations: u64,
}

/// Contact events against the exposure of the runs (docs/model.md §7 bumps): a longer
/// run meets more bumps, which is real exposure; these rates are per bump and
/// per mm of track, so they are properties of the slider and the disk. They
/// are taken over the linearly stable runs (`margin_per_s ≥ 0`): an unstable
/// slider's contacts come from its instability, and it fails anyway.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BumpRates {
    /// Bumps met by all runs.
    pub bumps_met: u64,
    /// Track flown by all runs (mm).
    pub track_mm: f64,
    /// Contact events of all runs.
    pub contact_events: u64,
    /// Contact events per bump met.
    pub events_per_bump: f64,
    /// 95 % interval of `events_per_bump` (Poisson, Wilson–Hilferty).
    pub events_per_bump_ci: (f64, f64),
    /// Contact events per mm of track.
    pub events_per_mm: f64,
    /// 95 % interval of `events_per_mm`.
    pub events_per_mm_ci: (f64, f64),
    /// Stable runs that failed (any status but ok).
    pub failed_runs: u64,
    /// Of those, runs that met no bump (failures the bump model cannot explain).
    pub failed_without_bump: u64,
    /// Probability that one bump makes a run fail: the maximum-likelihood `p`
    /// of `P(run passes) = (1-p)^N` for a run that meets `N` bumps (runs that
    /// failed without a bump left out).
    pub failure_per_bump: f64,
    /// 95 % likelihood-ratio interval of `failure_per_bump`.
    pub failure_per_bump_ci: (f64, f64),
    /// Failures per mm of track: `λ` of `P(run passes) = exp(-λ L)` for a run
    /// that flies `L` mm (the mean track of the runs).
    pub failure_per_mm: f64,
    /// 95 % interval of `failure_per_mm` (from the Wilson interval of the
    /// failed fraction).
    pub failure_per_mm_ci: (f64, f64),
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
    /// What failed and why: the failure modes with their shares and the
    /// input threshold that separates each ([`super::causes`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub causes: Vec<super::causes::Cause>,
    /// How the failure probability was estimated: `mc`, `importance` or `subset`.
    #[serde(default)]
    pub method: Method,
    /// P(a run does not pass): plain Monte Carlo's fraction over every point;
    /// a rare-event method's estimate.
    #[serde(default)]
    pub failure_probability: f64,
    /// Its 95 % interval `[lo, hi]` (Wilson for plain Monte Carlo).
    #[serde(default)]
    pub failure_probability_ci95: [f64; 2],
    /// Runs the estimate used.
    #[serde(default)]
    pub runs_used: u64,
    /// Why the study stopped: `complete`, `target_rel_ci` or `runs`.
    #[serde(default)]
    pub stopped_because: Stop,
    /// The estimator's details (absent in summaries of earlier engines).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorSummary>,
    /// With `method = "sobol"`: per output, its mean, variance and the Sobol
    /// indices of each input group ([`super::sobol`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sobol: BTreeMap<String, super::sobol::SobolOutput>,
    /// What the study's own settings make of its answer that a reader must
    /// know (`Study::result_warnings`: a `[loop]` held over each fixed step,
    /// so pass and fail depend on `dt_ns`), printed after the table.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Each `[correlation]` pair: the requested Spearman ρ against the one
    /// the rows realise (the inputs as drawn, docs/model.md §15).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub correlations: Vec<super::sensitivity::RealisedCorrelation>,
}

/// Accumulates rows of one point.
#[derive(Clone, Debug, Default)]
pub struct PointAccumulator {
    /// How the study's runs start.
    settling: Settling,
    runs: u64,
    passes: u64,
    contacts: u64,
    captured: u64,
    slow_settling: u64,
    status: [u64; Status::ALL.len()],
    fhm_rms: QuantileSketch,
    fhm_max: QuantileSketch,
    v_peak: QuantileSketch,
    unstable: u64,
    margin: QuantileSketch,
    bumps_met: u64,
    track_mm: f64,
    events: u64,
    stable_runs: u64,
    /// Stable runs by bumps met: (passed, failed).
    by_bumps: BTreeMap<u64, (u64, u64)>,
    /// Steps, rejected attempts, right-hand-side evaluations.
    work: [u64; 3],
}

impl PointAccumulator {
    /// An empty accumulator for a study that settles for `settle` (s).
    pub fn new(settling: Settling) -> Self {
        PointAccumulator { settling, ..Default::default() }
    }

    /// Passing runs added so far.
    pub fn passes(&self) -> u64 {
        self.passes
    }

    /// Runs added so far.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// Add one run.
    pub fn add(&mut self, r: &RowDigest) {
        self.runs += 1;
        self.passes += r.pass as u64;
        self.contacts += (r.contact_events > 0) as u64;
        self.captured += r.in_contact_at_end as u64;
        self.slow_settling += !self.settling.settled(r.margin_per_s, r.critical_mode_khz) as u64;
        self.status[Status::ALL.iter().position(|s| *s == r.status).expect("known status")] += 1;
        for (w, r) in self.work.iter_mut().zip(r.work) {
            *w += r;
        }
        self.fhm_rms.add(r.fhm_rms_nm);
        self.fhm_max.add(r.fhm_max_abs_nm);
        self.v_peak.add(r.v_peak_v);
        self.unstable += !(r.margin_per_s >= 0.0) as u64;
        self.margin.add(r.margin_per_s);
        // Exposure rates over the linearly stable runs: an unstable slider's
        // contacts come from its instability, not from the disk.
        if r.margin_per_s >= 0.0 {
            self.bumps_met += r.bumps_met;
            self.track_mm += r.track_mm;
            self.events += r.contact_events.max(0) as u64;
            self.stable_runs += 1;
            let g = self.by_bumps.entry(r.bumps_met).or_insert((0, 0));
            if r.pass {
                g.0 += 1;
            } else {
                g.1 += 1;
            }
        }
    }

    /// Finish as the summary of `point` with sweep values `sweep`.
    pub fn finish(self, point: u64, sweep: Vec<(String, Coord)>) -> PointSummary {
        let (lo, hi) = wilson(self.passes, self.runs);
        let n = self.runs.max(1) as f64;
        PointSummary {
            point,
            sweep,
            runs: self.runs,
            passes: self.passes,
            steps: self.work[0],
            rejected_steps: self.work[1],
            rhs_evaluations: self.work[2],
            yield_: self.passes as f64 / n,
            yield_lo: lo,
            yield_hi: hi,
            contact_rate: self.contacts as f64 / n,
            capture_rate: self.captured as f64 / n,
            slow_settling_rate: self.slow_settling as f64 / n,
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
            bump_rates: (self.bumps_met > 0).then(|| {
                let (lo, hi) = poisson_interval(self.events);
                let (b, mm) = (self.bumps_met as f64, self.track_mm);
                let failed_runs: u64 = self.by_bumps.values().map(|g| g.1).sum();
                let failed_without_bump = self.by_bumps.get(&0).map_or(0, |g| g.1);
                let groups: Vec<(u64, u64, u64)> =
                    self.by_bumps.iter().filter(|(n, _)| **n > 0).map(|(&n, &(ok, fail))| (n, ok, fail)).collect();
                let (p, p_ci) = per_bump_failure(&groups);
                let l = mm / self.stable_runs.max(1) as f64;
                let per_mm = |frac: f64| -(-frac).ln_1p() / l;
                let (flo, fhi) = wilson(failed_runs, self.stable_runs);
                BumpRates {
                    failed_runs,
                    failed_without_bump,
                    failure_per_bump: p,
                    failure_per_bump_ci: p_ci,
                    failure_per_mm: per_mm(failed_runs as f64 / self.stable_runs.max(1) as f64),
                    failure_per_mm_ci: (per_mm(flo), per_mm(fhi)),
                    bumps_met: self.bumps_met,
                    track_mm: mm,
                    contact_events: self.events,
                    events_per_bump: self.events as f64 / b,
                    events_per_bump_ci: (lo / b, hi / b),
                    events_per_mm: self.events as f64 / mm,
                    events_per_mm_ci: (lo / mm, hi / mm),
                }
            }),
        }
    }
}

/// The summary as a table for a terminal: one line per sweep point, then
/// what costs yield, slow settling and the estimate.
impl std::fmt::Display for Summary {
    fn fmt(&self, out: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.points.is_empty() {
            return out.write_str(&self.estimate_line());
        }
        self.point_table(out)?;
        self.bump_lines(out)?;
        let (runs, steps, rejected, rhs) = self
            .points
            .iter()
            .fold((0, 0, 0, 0), |a, p| (a.0 + p.runs, a.1 + p.steps, a.2 + p.rejected_steps, a.3 + p.rhs_evaluations));
        if runs > 0 && steps > 0 {
            let per = |v: u64| v as f64 / runs as f64;
            write!(
                out,
                "\nwork per run: {:.0} steps, {:.0} rejected, {:.0} right-hand-side evaluations\n",
                per(steps),
                per(rejected),
                per(rhs)
            )?;
        }
        if !self.sensitivity.is_empty() {
            let top: Vec<String> =
                self.sensitivity.iter().take(5).map(|s| format!("{} {:+.2}", s.key, s.rho_pass)).collect();
            write!(out, "\nwhat costs yield (Spearman ρ with pass): {}\n", top.join(", "))?;
        }
        if let Some(s) = super::causes::sentence(&self.causes) {
            writeln!(out, "{}{s}", if self.sensitivity.is_empty() { "\n" } else { "" })?;
        }
        if !self.sobol.is_empty() {
            out.write_str(&super::sobol::table(&self.sobol))?;
            if let Some(s) = super::sobol::allocation(&self.sobol) {
                writeln!(out, "\nwhich tolerance to tighten (Sobol S_T of pass): {s}")?;
            }
        }
        let slow: Vec<String> = self
            .points
            .iter()
            .filter(|p| p.slow_settling_rate >= SLOW_SETTLING_WARN)
            .map(|p| format!("{:.0} % of the runs at point {}", 100.0 * p.slow_settling_rate, p.point))
            .collect();
        for c in &self.correlations {
            writeln!(
                out,
                "rank correlation of {} and {}: requested {}, realised {:.3} in the rows",
                c.keys[0], c.keys[1], c.requested, c.realised
            )?;
        }
        for w in &self.warnings {
            writeln!(out, "warning: {w}")?;
        }
        if !slow.is_empty() {
            writeln!(
                out,
                "warning: more than 5 % of a switch-on transient is left at settle_ms for {}: their start is \
                 still in the statistics window (each run's own margin and mode, and the fade-in); a longer \
                 settle_ms or fade_in_ms, or more damping, removes it",
                slow.join(", ")
            )?;
        }
        if self.stopped_because != Stop::Complete || self.points.len() == 1 {
            out.write_char('\n')?;
            out.write_str(&self.estimate_line())?;
        }
        Ok(())
    }
}

impl Summary {
    /// One line per sweep point: yield, its interval, the rates and the
    /// quantiles, in aligned columns.
    fn point_table(&self, out: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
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
                "captured",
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
            r.push(format!("{:.1} %", 100.0 * p.capture_rate));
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
            out.write_str(line.join("  ").trim_end())?;
            out.write_char('\n')?;
            if i == 0 {
                out.write_str(&widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>().join("  "))?;
                out.write_char('\n')?;
            }
        }
        Ok(())
    }

    /// Each point's bump rates of its stable runs (failures and contact
    /// events per bump met and per mm of track).
    fn bump_lines(&self, out: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for p in &self.points {
            if let Some(b) = &p.bump_rates {
                write!(
                    out,
                    "\npoint {}, stable runs: {} failed; per bump met {:.3e} [{:.3e}, {:.3e}], per mm of track {:.3e} [{:.3e}, {:.3e}] (95 %){}",
                    p.point,
                    b.failed_runs,
                    b.failure_per_bump,
                    b.failure_per_bump_ci.0,
                    b.failure_per_bump_ci.1,
                    b.failure_per_mm,
                    b.failure_per_mm_ci.0,
                    b.failure_per_mm_ci.1,
                    if b.failed_without_bump > 0 {
                        format!("; {} failed without meeting a bump", b.failed_without_bump)
                    } else {
                        String::new()
                    }
                )?;
                write!(
                    out,
                    "\npoint {}, stable runs: {} contact events over {} bumps and {:.1} mm of track: {:.3e} per bump [{:.3e}, {:.3e}], {:.3e} per mm [{:.3e}, {:.3e}] (95 %)",
                    p.point,
                    b.contact_events,
                    b.bumps_met,
                    b.track_mm,
                    b.events_per_bump,
                    b.events_per_bump_ci.0,
                    b.events_per_bump_ci.1,
                    b.events_per_mm,
                    b.events_per_mm_ci.0,
                    b.events_per_mm_ci.1
                )?;
            }
        }
        if self.points.iter().any(|p| p.bump_rates.is_some()) {
            out.write_char('\n')?;
        }
        Ok(())
    }
}

impl Summary {
    /// The failure probability, its interval, the runs used and why the
    /// study stopped, as a line (with the plain-MC equivalent of a
    /// rare-event estimate).
    pub fn estimate_line(&self) -> String {
        let [lo, hi] = self.failure_probability_ci95;
        let mut line = format!(
            "P(fail) = {} [{}, {}] (95 %, {}) from {} runs; stopped: {}",
            significant(self.failure_probability, 3),
            significant(lo, 3),
            significant(hi, 3),
            self.method.name(),
            self.runs_used,
            match self.stopped_because.name() {
                "target_rel_ci" => "the interval reached target_rel_ci",
                "runs" => "the run budget was used up before target_rel_ci",
                _ => "complete",
            }
        );
        if self.method == Method::Sobol {
            line.push_str(
                "\n(over the rows of Saltelli's design: every row is a draw of the population, but the blocks of a \
                 base sample share inputs, so the interval is narrower than it should be)",
            );
        }
        if let Some(e) = self.estimator.as_ref().filter(|_| !matches!(self.method, Method::Mc | Method::Sobol)) {
            if e.failing_runs == 0 {
                line.push_str(&format!(
                    "\nno failing run: P(fail) is below {} (95 %, the rule of three)",
                    significant(self.failure_probability_ci95[1], 3)
                ));
            } else if e.equivalent_mc_runs.is_finite() && e.equivalent_mc_runs > 0.0 {
                line.push_str(&format!(
                    "\n{} failing runs; plain Monte Carlo would need about {} runs for the same interval ({:.0}× more)",
                    e.failing_runs,
                    significant(e.equivalent_mc_runs, 3),
                    e.equivalent_mc_runs / self.runs_used.max(1) as f64
                ));
            } else {
                line.push_str(&format!("\n{} failing runs", e.failing_runs));
            }
            if let Some(f) = &e.form {
                line.push_str(&format!("\n{}", f.sentence()));
            }
            if let Some(f) = &e.failures {
                line.push_str(&format!("\n{}", f.sentence()));
            }
            if !e.by_status.is_empty() {
                let parts: Vec<String> =
                    e.by_status.iter().map(|(k, p)| format!("{} {}", k.name(), significant(*p, 3))).collect();
                line.push_str(&format!("\nby failure mode: {}", parts.join(", ")));
            }
        }
        line + "\n"
    }
}
