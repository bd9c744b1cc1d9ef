//! Stage 2 of reading a study file: the raw layer becomes a validated
//! [`Study`] in SI units. Every problem is collected with its line, column and
//! valid range; nothing runs unless there are none.

use serde_spanned::Spanned;

use super::dist::Dist;
use super::error::{SpecError, StudyError};
use super::keys::{describe_range, key_id, suggest, HarmonicField, Key, KEYS};
use super::raw::{self, NumOrWord, RawDist, RawStudy};
use super::settings::{HarmonicSpec, RunSettings};
use crate::control::DesignMode;
use crate::model::AirBearingLaw;

/// A varied input: a key and its distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct Varied {
    /// The key.
    pub key: Key,
    /// Its distribution (file units).
    pub dist: Dist,
}

/// A swept key and its values (file units).
#[derive(Clone, Debug, PartialEq)]
pub struct Swept {
    /// The key.
    pub key: Key,
    /// Values, one per sweep coordinate.
    pub values: Vec<f64>,
}

/// `[output]` settings.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct OutputSettings {
    /// Output folder; `results/<name>` when absent.
    pub dir: Option<String>,
    /// Runs whose time series go to `traces.parquet`.
    pub trace_runs: Vec<u64>,
    /// Keep every n-th step in traces.
    pub trace_decimate: u64,
}

/// A validated study: what to simulate, what varies, where results go. SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// `study.name`.
    pub name: String,
    /// The study file's text, as read (kept in outputs for provenance).
    pub text: String,
    /// Runs per sweep point.
    pub runs: u64,
    /// Master seed.
    pub seed: u64,
    /// Simulated time per run (s).
    pub duration: f64,
    /// Start of statistics (s).
    pub settle: f64,
    /// RK4 step (s).
    pub dt: f64,
    /// Also run each run with the controller off (`open_*` columns).
    pub open_loop_baseline: bool,
    /// Replicate r of every sweep point draws the same tolerances and disk.
    pub common_random_numbers: bool,
    /// The nominal point (before sweeps and draws).
    pub base: RunSettings,
    /// Per-run random inputs, in registry order.
    pub vary: Vec<Varied>,
    /// Sweep axes; the first varies slowest.
    pub sweep: Vec<Swept>,
    /// Output settings.
    pub output: OutputSettings,
}

impl Study {
    /// Number of sweep points (1 without a sweep).
    pub fn points(&self) -> u64 {
        self.sweep.iter().map(|s| s.values.len() as u64).product()
    }

    /// Total runs: points × runs per point.
    pub fn total_runs(&self) -> u64 {
        self.points() * self.runs
    }

    /// The swept values `(key, value)` of point `p`.
    pub fn point_values(&self, p: u64) -> Vec<(Key, f64)> {
        let mut rem = p;
        let mut out = vec![(Key::Param(0), 0.0); self.sweep.len()];
        for (i, s) in self.sweep.iter().enumerate().rev() {
            let n = s.values.len() as u64;
            out[i] = (s.key, s.values[(rem % n) as usize]);
            rem /= n;
        }
        out
    }

    /// The nominal settings of point `p` (swept keys applied): the design point
    /// of that sweep point.
    pub fn point_settings(&self, p: u64) -> RunSettings {
        let mut s = self.base.clone();
        for (k, v) in self.point_values(p) {
            s.set(k, v);
        }
        s
    }

    /// Steps per run.
    pub fn steps(&self) -> u64 {
        (self.duration / self.dt).round() as u64
    }

    /// Columns for the sampled inputs: swept keys then varied per-run keys.
    pub fn input_columns(&self) -> Vec<Key> {
        let mut v: Vec<Key> = self.sweep.iter().map(|s| s.key).collect();
        for x in &self.vary {
            if !is_per_bump(x.key) && !v.contains(&x.key) {
                v.push(x.key);
            }
        }
        v
    }

    /// The columns of the varied inputs (`[vary]` keys drawn per run; swept
    /// keys are fixed per point).
    pub fn varied_columns(&self) -> Vec<String> {
        let swept: Vec<String> = self.sweep.iter().map(|s| s.key.name()).collect();
        self.input_columns().iter().map(|k| k.name()).filter(|k| !swept.contains(k)).collect()
    }

    /// FNV-1a 64-bit hash of the study text, as 16 hex digits.
    pub fn hash(&self) -> String {
        spec_hash(&self.text)
    }
}

/// FNV-1a 64-bit hash of `text` as 16 hex digits (identifies a spec in manifests).
pub fn spec_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// Whether `key` is drawn per bump rather than per run.
pub fn is_per_bump(key: Key) -> bool {
    matches!(key, Key::Param(id) if KEYS[id].per_bump)
}

struct Ctx<'a> {
    text: &'a str,
    errors: Vec<SpecError>,
}

impl Ctx<'_> {
    fn err<T>(&mut self, at: &Spanned<T>, key: &str, msg: impl Into<String>) {
        self.errors.push(SpecError::at(self.text, Some(at.span()), Some(key), msg));
    }
    fn err_nospan(&mut self, key: &str, msg: impl Into<String>) {
        self.errors.push(SpecError::at(self.text, None, Some(key), msg));
    }
}

/// Read and validate study `text`; `path` names it in errors.
pub fn parse_study(text: &str, path: &str) -> Result<Study, StudyError> {
    let parsed = raw::parse(text);
    let mut cx = Ctx { text, errors: parsed.errors };
    let study = if parsed.syntax { None } else { Some(build(&parsed.raw, &mut cx)) };
    match study {
        Some(study) if cx.errors.is_empty() => Ok(study),
        _ => {
            cx.errors.sort_by_key(|e| (e.line, e.column));
            Err(StudyError::Invalid { path: path.to_string(), errors: cx.errors })
        }
    }
}

/// Read and validate the study file at `path`.
pub fn read_study(path: &std::path::Path) -> Result<Study, StudyError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| StudyError::Read { path: path.display().to_string(), source })?;
    parse_study(&text, &path.display().to_string())
}

fn build(raw: &RawStudy, cx: &mut Ctx) -> Study {
    let mut base = RunSettings::default();
    // Numeric sections.
    let sections: Vec<Vec<(&'static str, &Spanned<f64>)>> = vec![
        raw.slider.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.air_bearing.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.forces.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.contact.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.cantilever.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.controller.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.sensor.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.disk.as_ref().and_then(|d| d.get_ref().random.as_ref()).map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.disk.as_ref().and_then(|d| d.get_ref().bumps.as_ref()).map(|s| s.get_ref().numbers()).unwrap_or_default(),
    ];
    let mut numbers: Vec<(&'static str, &Spanned<f64>)> = sections.into_iter().flatten().collect();
    if let Some(v) = raw.disk.as_ref().and_then(|d| d.get_ref().velocity_m_s.as_ref()) {
        numbers.push(("velocity_m_s", v));
    }
    for (name, v) in numbers {
        let key = Key::Param(key_id(name).expect("raw section keys are registry keys"));
        match key.check(*v.get_ref()) {
            Ok(()) => base.set(key, *v.get_ref()),
            Err(m) => cx.err(v, name, m),
        }
    }
    // Words and switches.
    if let Some(ab) = &raw.air_bearing {
        if let Some(law) = &ab.get_ref().law {
            match law.get_ref().as_str() {
                "integrated" => base.params.air_bearing.law = AirBearingLaw::Integrated,
                "paper" => base.params.air_bearing.law = AirBearingLaw::Paper,
                other => cx.err(law, "law", word_error("law", other, &["integrated", "paper"])),
            }
        }
    }
    if let Some(f) = raw.forces.as_ref().and_then(|f| f.get_ref().enabled.as_ref()) {
        base.params.forces.enabled = *f.get_ref();
    }
    if let Some(c) = &raw.controller {
        let c = c.get_ref();
        if let Some(e) = &c.enabled {
            base.controller.enabled = *e.get_ref();
        }
        if let Some(d) = &c.design {
            match d.get_ref().as_str() {
                "nominal" => base.controller.design = DesignMode::Nominal,
                "per_run" => base.controller.design = DesignMode::PerRun,
                other => cx.err(d, "design", word_error("design", other, &["nominal", "per_run"])),
            }
        }
    }
    // Harmonics.
    if let Some(hs) = raw.disk.as_ref().and_then(|d| d.get_ref().harmonic.as_ref()) {
        for (i, h) in hs.iter().enumerate() {
            let h = h.get_ref();
            let mut spec = HarmonicSpec { amplitude_pkpk: 2e-9, wavelength: 0.2e-3, phase: 0.0 };
            let num = |v: &Option<Spanned<f64>>, f: HarmonicField, slot: &mut f64, scale: f64, cx: &mut Ctx| {
                if let Some(v) = v {
                    match Key::Harmonic(i, f).check(*v.get_ref()) {
                        Ok(()) => *slot = v.get_ref() * scale,
                        Err(m) => cx.err(v, &Key::Harmonic(i, f).name(), m),
                    }
                }
            };
            num(&h.amplitude_pkpk_nm, HarmonicField::AmplitudePkpk, &mut spec.amplitude_pkpk, 1e-9, cx);
            num(&h.wavelength_mm, HarmonicField::Wavelength, &mut spec.wavelength, 1e-3, cx);
            if let Some(p) = &h.phase_rad {
                match p.get_ref() {
                    NumOrWord::Num(v) => match Key::Harmonic(i, HarmonicField::Phase).check(*v) {
                        Ok(()) => spec.phase = *v,
                        Err(m) => cx.err(p, "phase_rad", m),
                    },
                    NumOrWord::Word(w) if w == "random" => spec.phase = f64::NAN,
                    NumOrWord::Word(w) => {
                        cx.err(p, "phase_rad", format!("phase_rad = \"{w}\": give radians or \"random\""))
                    }
                }
            }
            base.harmonics.push(spec);
        }
    }
    if base.waviness_lambda_min >= base.waviness_lambda_max {
        let at = raw.disk.as_ref().and_then(|d| d.get_ref().random.as_ref());
        let msg = format!(
            "waviness_lambda_min_mm ({}) must be below waviness_lambda_max_mm ({})",
            base.waviness_lambda_min * 1e3,
            base.waviness_lambda_max * 1e3
        );
        match at {
            Some(s) => cx.err(s, "waviness_lambda_min_mm", msg),
            None => cx.err_nospan("waviness_lambda_min_mm", msg),
        }
    }
    let harmonics = base.harmonics.len();

    // [study].
    let header = raw.study.as_ref().map(|s| s.get_ref());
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
                        x.get_ref(),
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
            cx.err(x, "settle_ms", format!("settle_ms = {} must be in [0, duration_ms = {duration_ms})", x.get_ref()));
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
        if let Some(x) = header.and_then(|h| h.duration_ms.as_ref()) {
            cx.err(x, "duration_ms", format!("{steps_per_run:.3e} steps per run is more than 1e10"));
        }
    }

    // [vary].
    let mut vary: Vec<Varied> = Vec::new();
    if let Some(v) = &raw.vary {
        for (k, d) in v {
            let Some(key) = resolve_key(k, harmonics, "vary", cx) else {
                continue;
            };
            if let Some(dist) = build_dist(&base, key, k, d, cx) {
                if matches!(key, Key::Param(id) if KEYS[id].section == "controller")
                    && base.controller.design != DesignMode::PerRun
                {
                    cx.err(
                        k,
                        k.get_ref(),
                        format!(
                            "[vary] {}: controller settings can vary per run only with controller.design = \"per_run\"",
                            k.get_ref()
                        ),
                    );
                }
                vary.push(Varied { key, dist });
            }
        }
    }
    vary.sort_by_key(|v| v.key);

    // [sweep].
    let mut sweep = Vec::new();
    if let Some(s) = &raw.sweep {
        for (k, vals) in s {
            let Some(key) = resolve_key(k, harmonics, "sweep", cx) else {
                continue;
            };
            if vals.get_ref().is_empty() {
                cx.err(vals, k.get_ref(), format!("[sweep] {} has no values", k.get_ref()));
                continue;
            }
            if vary.iter().any(|v| v.key == key) {
                cx.err(k, k.get_ref(), format!("{} is both varied and swept; choose one", k.get_ref()));
            }
            if is_per_bump(key) {
                cx.err(
                    k,
                    k.get_ref(),
                    format!(
                        "[sweep] {} is drawn per bump; sweep it by varying it per sweep point is not supported",
                        k.get_ref()
                    ),
                );
            }
            let mut ok = true;
            for v in vals.get_ref() {
                if let Err(m) = key.check(*v) {
                    cx.err(vals, k.get_ref(), format!("[sweep] {m}"));
                    ok = false;
                }
            }
            if ok {
                sweep.push(Swept { key, values: vals.get_ref().clone() });
            }
        }
    }
    let points: u64 = sweep.iter().map(|s| s.values.len() as u64).product();
    if points.saturating_mul(runs) > 1u64 << 40 {
        cx.err_nospan("runs", format!("{points} sweep points × {runs} runs is too many"));
    }

    // [output].
    let mut output = OutputSettings { dir: None, trace_runs: Vec::new(), trace_decimate: 1 };
    if let Some(o) = &raw.output {
        let o = o.get_ref();
        output.dir = o.dir.as_ref().map(|d| d.get_ref().clone());
        if let Some(d) = &o.trace_decimate {
            if *d.get_ref() >= 1 {
                output.trace_decimate = *d.get_ref() as u64;
            } else {
                cx.err(
                    d,
                    "trace_decimate",
                    format!("trace_decimate = {} is out of range: valid is [1, ∞), whole numbers", d.get_ref()),
                );
            }
        }
        if let Some(t) = &o.trace_runs {
            for &r in t.get_ref() {
                if r < 0 || (r as u64) >= points.saturating_mul(runs) {
                    cx.err(
                        t,
                        "trace_runs",
                        format!("trace_runs: run {r} does not exist (run ids are 0..{})", points.saturating_mul(runs)),
                    );
                } else {
                    output.trace_runs.push(r as u64);
                }
            }
        }
    }

    let common_random_numbers = header.and_then(|h| h.common_random_numbers.as_ref()).is_none_or(|v| *v.get_ref());
    let open_loop_baseline = header.and_then(|h| h.open_loop_baseline.as_ref()).is_some_and(|v| *v.get_ref());
    if open_loop_baseline && !base.controller.enabled {
        if let Some(v) = header.and_then(|h| h.open_loop_baseline.as_ref()) {
            cx.err(
                v,
                "open_loop_baseline",
                "open_loop_baseline needs controller.enabled = true (the runs are already open loop)",
            );
        }
    }
    let study = Study {
        name,
        text: cx.text.to_string(),
        runs,
        seed,
        duration: duration_ms * 1e-3,
        settle: settle_ms * 1e-3,
        dt: dt_ns * 1e-9,
        open_loop_baseline,
        common_random_numbers,
        base,
        vary,
        sweep,
        output,
    };
    if cx.errors.is_empty() {
        check_physics(&study, raw, cx);
    }
    study
}

/// Design the controller and check dt at every sweep point's nominal run.
fn check_physics(study: &Study, raw: &RawStudy, cx: &mut Ctx) {
    let dt_span = raw.study.as_ref().and_then(|s| s.get_ref().dt_ns.clone());
    for p in 0..study.points() {
        let at = if study.sweep.is_empty() {
            String::new()
        } else {
            let vals: Vec<String> = study.point_values(p).iter().map(|(k, v)| format!("{} = {v}", k.name())).collect();
            format!(" (sweep point {p}: {})", vals.join(", "))
        };
        let settings = study.point_settings(p);
        match super::sample::nominal_model(study, &settings) {
            Err(e) => {
                cx.err_nospan("controller", format!("controller design failed{at}: {e}"));
                return;
            }
            Ok(model) => {
                if let Err(e) = crate::integrate::check_dt(&model, study.dt) {
                    let msg = format!("{e}{at}");
                    match &dt_span {
                        Some(s) => cx.err(s, "dt_ns", msg),
                        None => cx.err_nospan("dt_ns", msg),
                    }
                    return;
                }
            }
        }
    }
}

/// The key named by a `[vary]` or `[sweep]` entry, or an error at its position.
fn resolve_key(k: &Spanned<String>, harmonics: usize, section: &str, cx: &mut Ctx) -> Option<Key> {
    match Key::parse(k.get_ref(), harmonics) {
        Ok(key) => Some(key),
        Err(m) => {
            cx.err(k, k.get_ref(), format!("[{section}] {m}"));
            None
        }
    }
}

fn valid_name(n: &str) -> bool {
    !n.is_empty() && !n.starts_with('.') && n.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
}

fn word_error(key: &str, got: &str, valid: &[&str]) -> String {
    let mut m = format!(
        "{key} = \"{got}\" is not one of {}",
        valid.iter().map(|v| format!("\"{v}\"")).collect::<Vec<_>>().join(", ")
    );
    if let Some(s) = suggest(got, valid.iter().copied()) {
        m.push_str(&format!("; did you mean \"{s}\"?"));
    }
    m
}

fn build_dist(base: &RunSettings, key: Key, k: &Spanned<String>, d: &Spanned<RawDist>, cx: &mut Ctx) -> Option<Dist> {
    let name = k.get_ref().as_str();
    let raw = d.get_ref();
    let nominal = base.get(key);
    let f = |x: &Option<Spanned<f64>>| x.as_ref().map(|v| *v.get_ref());
    let bad = |cx: &mut Ctx, msg: String| {
        cx.err(d, name, format!("[vary] {name}: {msg}"));
    };
    let Some(kind) = &raw.dist else {
        bad(cx, "`dist` is required: \"normal\", \"uniform\", \"lognormal\" or \"choice\"".into());
        return None;
    };
    let allowed: &[&str] = match kind.get_ref().as_str() {
        "normal" => &["mean", "sd", "rel_sd", "clip"],
        "uniform" => &["lo", "hi", "rel"],
        "lognormal" => &["median", "sigma"],
        "choice" => &["values", "weights"],
        other => {
            cx.err(kind, name, word_error("dist", other, &["normal", "uniform", "lognormal", "choice"]));
            return None;
        }
    };
    let present = [
        ("mean", raw.mean.is_some()),
        ("sd", raw.sd.is_some()),
        ("rel_sd", raw.rel_sd.is_some()),
        ("clip", raw.clip.is_some()),
        ("lo", raw.lo.is_some()),
        ("hi", raw.hi.is_some()),
        ("rel", raw.rel.is_some()),
        ("median", raw.median.is_some()),
        ("sigma", raw.sigma.is_some()),
        ("values", raw.values.is_some()),
        ("weights", raw.weights.is_some()),
    ];
    for (p, is) in present {
        if is && !allowed.contains(&p) {
            bad(cx, format!("`{p}` does not apply to dist = \"{}\" (it takes {})", kind.get_ref(), allowed.join(", ")));
            return None;
        }
    }
    let dist = match kind.get_ref().as_str() {
        "normal" => {
            let mean = f(&raw.mean).unwrap_or(nominal);
            let sd = match (f(&raw.sd), f(&raw.rel_sd)) {
                (Some(sd), None) => sd,
                (None, Some(r)) => r * mean.abs(),
                _ => {
                    bad(cx, "normal needs exactly one of `sd` or `rel_sd`".into());
                    return None;
                }
            };
            if !(sd >= 0.0 && sd.is_finite()) {
                bad(cx, format!("sd = {sd} must be ≥ 0"));
                return None;
            }
            let clip = match &raw.clip {
                None => None,
                Some(c) if c.get_ref().len() == 2 && c.get_ref()[0] <= c.get_ref()[1] => {
                    let (lo, hi) = (c.get_ref()[0], c.get_ref()[1]);
                    if !(lo <= mean && mean <= hi) {
                        bad(cx, format!("clip = [{lo}, {hi}] excludes the mean {mean}"));
                        return None;
                    }
                    Some((lo, hi))
                }
                Some(_) => {
                    bad(cx, "clip must be [lo, hi] with lo ≤ hi".into());
                    return None;
                }
            };
            Dist::Normal { mean, sd, clip }
        }
        "uniform" => {
            let (lo, hi) = match (f(&raw.lo), f(&raw.hi), f(&raw.rel)) {
                (Some(lo), Some(hi), None) => (lo, hi),
                (None, None, Some(r)) if r >= 0.0 => (nominal - r * nominal.abs(), nominal + r * nominal.abs()),
                (None, None, Some(r)) => {
                    bad(cx, format!("rel = {r} must be ≥ 0"));
                    return None;
                }
                _ => {
                    bad(cx, "uniform needs `lo` and `hi`, or `rel`".into());
                    return None;
                }
            };
            if lo > hi {
                bad(cx, format!("lo = {lo} is above hi = {hi}"));
                return None;
            }
            Dist::Uniform { lo, hi }
        }
        "lognormal" => {
            let median = f(&raw.median).unwrap_or(nominal);
            let Some(sigma) = f(&raw.sigma) else {
                bad(cx, "lognormal needs `sigma`".into());
                return None;
            };
            if !(median > 0.0) || !(sigma >= 0.0) {
                bad(cx, format!("lognormal needs median > 0 and sigma ≥ 0 (got median {median}, sigma {sigma})"));
                return None;
            }
            Dist::LogNormal { median, sigma }
        }
        _ => {
            let Some(values) = raw.values.as_ref().map(|v| v.get_ref().clone()).filter(|v| !v.is_empty()) else {
                bad(cx, "choice needs a non-empty `values` list".into());
                return None;
            };
            let weights = raw.weights.as_ref().map(|w| w.get_ref().clone()).unwrap_or_else(|| vec![1.0; values.len()]);
            if weights.len() != values.len()
                || weights.iter().any(|w| !(*w >= 0.0))
                || weights.iter().sum::<f64>() <= 0.0
            {
                bad(cx, "weights must be as many as values, ≥ 0, not all 0".into());
                return None;
            }
            let total: f64 = weights.iter().sum();
            let mut acc = 0.0;
            let cumulative = weights
                .iter()
                .map(|w| {
                    acc += w / total;
                    acc
                })
                .collect();
            Dist::Choice { values, cumulative }
        }
    };
    let (lo, hi) = dist.support();
    for v in [lo, hi] {
        if let Err(m) = key.check(v) {
            let hint = if matches!(dist, Dist::Normal { clip: None, .. }) {
                " (a normal without clip is checked at mean ± 6 sd; add clip)"
            } else {
                ""
            };
            bad(cx, format!("draws can leave the valid range: {m}{hint}"));
            return None;
        }
    }
    Some(dist)
}

impl Study {
    /// The fixed-step settings of every run.
    pub fn numerics(&self) -> crate::integrate::Numerics {
        crate::integrate::Numerics::new(self.dt, self.duration, self.settle)
    }
}
