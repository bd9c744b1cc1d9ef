//! The `[study]` header of a study file: its name, run counts and times,
//! how each run starts (docs/model.md §14) and the estimation method with
//! its stopping rule, validated with the rest of stage 2 (`build.rs`).

use serde_spanned::Spanned;

use super::error::word;
use super::error::{word_error, Ctx};
use super::keys::describe_range;
use super::method::{Estimation, Method};
use super::raw::{RawStudy, RawStudyHeader};
use super::varied::{Swept, Varied};
use crate::integrate::numerics::Tolerances;
use crate::integrate::Integrator;
use crate::integrate::Start;

/// The `[study]` header's run counts and times, in file units.
pub(super) struct Header {
    pub(super) name: String,
    pub(super) runs: u64,
    pub(super) seed: u64,
    pub(super) duration_ms: f64,
    pub(super) settle_ms: f64,
    pub(super) dt_ns: f64,
}

/// `[study]`: name, runs, seed, duration, settle and dt.
pub(super) fn study_header(raw: &RawStudy, header: Option<&RawStudyHeader>, cx: &mut Ctx) -> Header {
    let name = match header.and_then(|h| h.name.as_ref()) {
        Some(n) if valid_name(n.get_ref()) => n.get_ref().clone(),
        Some(n) => {
            cx.err(
                n,
                "name",
                format!("study.name = {:?}: use letters, digits, '-', '_' and '.', not starting with '.'", n.get_ref()),
            );
            String::new()
        }
        None => {
            match &raw.study {
                Some(s) => cx.err(s, "name", "study.name is required (results go to results/<name>/)"),
                None => {
                    cx.err_nospan("name", "a [study] section with `name` is required (results go to results/<name>/)")
                }
            }
            String::new()
        }
    };
    let int = |v: Option<&Spanned<i64>>, key: &str, default: i64, min: i64, cx: &mut Ctx| -> i64 {
        match v {
            Some(x) if *x.get_ref() >= min => *x.get_ref(),
            Some(x) => {
                cx.err(x, key, format!("{key} = {} is out of range: valid is [{min}, ∞), whole numbers", x.get_ref()));
                default
            }
            None => default,
        }
    };
    let pos_f = |v: Option<&Spanned<f64>>, key: &str, default: f64, cx: &mut Ctx| -> f64 {
        match v {
            Some(x) if x.get_ref().is_finite() && *x.get_ref() > 0.0 => *x.get_ref(),
            Some(x) => {
                cx.err(
                    x,
                    key,
                    format!(
                        "{key} = {} is out of range: valid is {}",
                        super::error::shown(*x.get_ref()),
                        describe_range(0.0, f64::INFINITY, true, false)
                    ),
                );
                default
            }
            None => default,
        }
    };
    let runs = int(header.and_then(|h| h.runs.as_ref()), "runs", 1000, 1, cx) as u64;
    let seed = int(header.and_then(|h| h.seed.as_ref()), "seed", 1, 0, cx) as u64;
    let duration_ms = pos_f(header.and_then(|h| h.duration_ms.as_ref()), "duration_ms", 1.0, cx);
    let dt_ns = pos_f(header.and_then(|h| h.dt_ns.as_ref()), "dt_ns", 10.0, cx);
    let settle_ms = match header.and_then(|h| h.settle_ms.as_ref()) {
        Some(x) if x.get_ref().is_finite() && *x.get_ref() >= 0.0 && *x.get_ref() < duration_ms => *x.get_ref(),
        Some(x) => {
            cx.err(
                x,
                "settle_ms",
                format!(
                    "settle_ms = {} must be in [0, duration_ms = {})",
                    super::error::shown(*x.get_ref()),
                    super::error::shown(duration_ms)
                ),
            );
            0.0
        }
        None if 0.2 < duration_ms => 0.2,
        None => 0.0,
    };
    if dt_ns * 1e-6 > duration_ms {
        if let Some(x) = header.and_then(|h| h.dt_ns.as_ref()) {
            cx.err(x, "dt_ns", format!("dt_ns = {dt_ns} is longer than duration_ms = {duration_ms}"));
        }
    }
    let steps_per_run = duration_ms * 1e6 / dt_ns;
    if steps_per_run > 1e10 {
        let msg = format!(
            "{steps_per_run:.3e} steps per run (duration_ms = {duration_ms} at dt_ns = {dt_ns}) is more than 1e10"
        );
        match header.and_then(|h| h.duration_ms.as_ref().or(h.dt_ns.as_ref())) {
            Some(x) => cx.err(x, "duration_ms", msg),
            None => cx.err_nospan("duration_ms", msg),
        }
    }
    // The statistics need at least one counted step: a shorter window gives
    // NaN statistics that would read as `ok`.
    let counted = ((duration_ms - settle_ms) * 1e6 / dt_ns).floor();
    if dt_ns * 1e-6 <= duration_ms && counted < 1.0 {
        let msg = format!(
            "duration_ms - settle_ms = {} ms is shorter than one step (dt_ns = {dt_ns}): no step would be counted",
            duration_ms - settle_ms
        );
        match header.and_then(|h| h.settle_ms.as_ref().or(h.duration_ms.as_ref())) {
            Some(x) => cx.err(x, "settle_ms", msg),
            None => cx.err_nospan("settle_ms", msg),
        }
    }
    Header { name, runs, seed, duration_ms, settle_ms, dt_ns }
}

/// `[study] start` and `fade_in_ms` (docs/model.md §14): where each run starts, and
/// how long the disk takes to fade in (default `settle_ms / 2`; the
/// statistics start after it).
pub(super) fn start(header: Option<&RawStudyHeader>, settle_ms: f64, cx: &mut Ctx) -> (Start, f64) {
    let mut start = Start::default();
    word(header.and_then(|h| h.start.as_ref()), "start", &mut start, cx);
    let fade_in_ms = match header.and_then(|h| h.fade_in_ms.as_ref()) {
        Some(x) if x.get_ref().is_finite() && *x.get_ref() >= 0.0 && *x.get_ref() <= settle_ms => *x.get_ref(),
        Some(x) => {
            cx.err(
                x,
                "fade_in_ms",
                format!(
                    "fade_in_ms = {} must be in [0, settle_ms = {settle_ms}]: the statistics start once the disk is in",
                    x.get_ref()
                ),
            );
            0.0
        }
        None => 0.5 * settle_ms,
    };
    (start, fade_in_ms)
}

/// `[study] method`, `target_rel_ci` and `level_runs`: a
/// rare-event method estimates one probability (no sweep) over the
/// per-run `[vary]` inputs, within `runs` runs, and writes no traces;
/// plain Monte Carlo stops early only at one point (its parts run point
/// by point).
pub(super) fn estimation(
    raw: &RawStudy,
    header: Option<&RawStudyHeader>,
    vary: &[Varied],
    sweep: &[Swept],
    points: u64,
    runs: u64,
    cx: &mut Ctx,
) -> Estimation {
    let mut e = Estimation::default();
    let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
    let method = header.and_then(|h| h.method.as_ref());
    if let Some(m) = method {
        match Method::ALL.iter().find(|x| x.name() == m.get_ref()) {
            Some(x) => e.method = *x,
            None => cx.err(m, "method", word_error("method", m.get_ref(), &names)),
        }
    }
    let target = header.and_then(|h| h.target_rel_ci.as_ref());
    if let Some(t) = target {
        let v = *t.get_ref();
        if v.is_finite() && v > 0.0 && v <= 1.0 {
            e.target_rel_ci = Some(v);
        } else {
            cx.err(
                t,
                "target_rel_ci",
                format!("target_rel_ci = {} is out of range: valid is (0, 1]", super::error::shown(v)),
            );
        }
    }
    let mut level_ok = true;
    if let Some(l) = header.and_then(|h| h.level_runs.as_ref()) {
        let v = *l.get_ref();
        if v >= 100 && v % 10 == 0 && (v as u64) <= runs.max(100) {
            e.level_runs = v as u64;
        } else {
            level_ok = false;
            cx.err(
                l,
                "level_runs",
                format!("level_runs = {v} is out of range: valid is [100, runs = {runs}], a multiple of 10 (1/p0)"),
            );
        }
    }
    if e.method == Method::Mc {
        if let (Some(t), true) = (target, points > 1) {
            cx.err(
                t,
                "target_rel_ci",
                format!(
                    "target_rel_ci stops a study at a part boundary, and the {points} sweep points run one after another: run each point as its own study to stop it early"
                ),
            );
        }
        return e;
    }
    let m = method.expect("a rare method was written");
    if e.method == Method::Sobol {
        let what = "method = \"sobol\" decomposes the variance of one population";
        if !sweep.is_empty() {
            cx.err(m, "method", format!("{what}: remove [sweep] (or run each point as its own study)"));
        }
        if !vary.iter().any(|v| !v.key.per_bump()) {
            cx.err(m, "method", format!("{what} over the [vary] inputs drawn per run, and there are none"));
        }
        if let Some(t) = target {
            cx.err(t, "target_rel_ci", format!("{what} from its whole design: target_rel_ci cannot stop it early"));
        }
        return e;
    }
    let what = format!("method = \"{}\" estimates one failure probability", e.method.name());
    if !sweep.is_empty() {
        cx.err(m, "method", format!("{what}: remove [sweep] (or run each point as its own study)"));
    }
    if !vary.iter().any(|v| !v.key.per_bump()) {
        cx.err(m, "method", format!("{what} over the [vary] inputs drawn per run, and there are none"));
    }
    // (An invalid level_runs has its own error; the default is not in force.)
    if level_ok && runs < e.level_runs.max(100) {
        cx.err(m, "method", format!("{what} within `runs` runs: give at least level_runs = {} of them", e.level_runs));
    }
    if let Some(t) = raw.output.as_ref().and_then(|o| o.get_ref().trace_runs.as_ref()) {
        if !t.get_ref().is_empty() {
            cx.err(t, "trace_runs", format!("{what}; its runs are chosen as it goes, so trace_runs cannot name them"));
        }
    }
    e
}

fn valid_name(n: &str) -> bool {
    !n.is_empty() && !n.starts_with('.') && n.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}

/// The integrator a study names (`[study] integrator`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum IntegratorWord {
    Rk4,
    Adaptive,
}

impl crate::model::params::Word for IntegratorWord {
    const WORDS: &'static [(&'static str, Self)] =
        &[("rk4", IntegratorWord::Rk4), ("adaptive", IntegratorWord::Adaptive)];
}

/// Default relative tolerance of the adaptive integrator.
pub const DEFAULT_RTOL: f64 = 1e-6;

/// Default absolute tolerance of the adaptive integrator's gap states (nm).
pub const DEFAULT_ATOL_NM: f64 = 3e-2;

/// The valid `rtol`: from 1e-12, about 4,500 ulp of 1 and the precision of
/// the disk's phasor series (2.6e-13), below which the error estimate is
/// round-off and the step shrinks without end.
pub const RTOL_RANGE: (f64, f64) = (1e-12, 0.1);
const RTOL_WHY: &str = "the error estimate of a step is round-off below about 1e-12";

/// The valid `atol_nm`: from 1e-9 nm, a millionth of the gap's 2.35 nm scale
/// to the round-off of the phasors' heights.
pub const ATOL_NM_RANGE: (f64, f64) = (1e-9, 1.0);
const ATOL_WHY: &str = "the disk's heights are exact to about 1e-12 nm, and the gap's states to round-off";

/// `[study] integrator`, `rtol` and `atol_nm` (docs/model.md §9): the
/// adaptive pair under the tolerances, which apply only to it, or fixed-step
/// RK4. A study that names neither `integrator` nor `dt_ns` gets the
/// adaptive pair (chosen by the model's definition), and the flag that says
/// it was not asked for (the study falls back to RK4 where the adaptive
/// pair cannot run it: [`super::physics::adaptive_unfit`]); `dt_ns` alone
/// means RK4.
pub(super) fn integrator(header: Option<&RawStudyHeader>, cx: &mut Ctx) -> (Integrator, bool) {
    let named = header.and_then(|h| h.integrator.as_ref());
    let defaulted = named.is_none() && header.and_then(|h| h.dt_ns.as_ref()).is_none();
    let mut which = if defaulted { IntegratorWord::Adaptive } else { IntegratorWord::Rk4 };
    word(named, "integrator", &mut which, cx);
    let mut tol = |key: &'static str, v: Option<&Spanned<f64>>, default: f64, (lo, hi): (f64, f64), why: &str| match v {
        Some(x) if which == IntegratorWord::Rk4 => {
            cx.err(
                x,
                key,
                format!(
                    "{key} applies to integrator = \"adaptive\"; this study steps with rk4 (dt_ns alone means rk4)"
                ),
            );
            default
        }
        Some(x) if x.get_ref().is_finite() && *x.get_ref() >= lo && *x.get_ref() <= hi => *x.get_ref(),
        Some(x) => {
            let v = *x.get_ref();
            let (what, reason) = if v.is_finite() && v > 0.0 && v < lo {
                ("below what f64 arithmetic can meet", format!(" ({why})"))
            } else {
                ("out of range", String::new())
            };
            let (v, lo, hi) = (super::error::shown(v), super::error::shown(lo), super::error::shown(hi));
            cx.err(x, key, format!("{key} = {v} is {what}: valid is [{lo}, {hi}]{reason}"));
            default
        }
        None => default,
    };
    let rtol = tol("rtol", header.and_then(|h| h.rtol.as_ref()), DEFAULT_RTOL, RTOL_RANGE, RTOL_WHY);
    let atol_nm = tol("atol_nm", header.and_then(|h| h.atol_nm.as_ref()), DEFAULT_ATOL_NM, ATOL_NM_RANGE, ATOL_WHY);
    let integrator = match which {
        IntegratorWord::Rk4 => Integrator::Rk4,
        IntegratorWord::Adaptive => Integrator::Adaptive(Tolerances::new(rtol, atol_nm * 1e-9)),
    };
    (integrator, defaulted)
}
