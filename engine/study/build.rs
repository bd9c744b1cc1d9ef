//! Stage 2 of reading a study file: the raw layer becomes a validated
//! [`Study`] in SI units. Every problem is collected with its line, column and
//! valid range; nothing runs unless there are none. Each section has its own
//! function below; the `[vary]` distributions are built in `study/vary.rs` and
//! the physics checks are in `study/physics.rs`.

use serde_spanned::Spanned;

use super::entries::NumOrWord;
use super::error::{word, Ctx, StudyError};
use super::header::{estimation, start, study_header};
use super::keys::{HarmonicField, Key, ParamKey, Section, WordKey};
use super::physics::check_physics;
use super::raw::{self, RawStudy};
use super::settings::{HarmonicSpec, RunSettings};
use super::validated::{OutputSettings, Study, MAX_RUNS};
use super::varied::{Swept, Varied};
use super::vary::build_dist;
use crate::control::DesignMode;
use crate::model::params::{Physics, Word};

/// Read and validate study `text`; `path` names it in errors. A study
/// with data files takes [`parse_study_in`].
pub fn parse_study(text: &str, path: &str) -> Result<Study, StudyError> {
    parse_study_in(text, path, None)
}

/// Read and validate study `text`, whose relative data paths are read
/// from `base` (the study file's folder).
pub fn parse_study_in(text: &str, path: &str, base: Option<&std::path::Path>) -> Result<Study, StudyError> {
    let parsed = raw::parse(text);
    let mut cx = Ctx { text, errors: parsed.errors, base, data: Vec::new() };
    let study = if parsed.syntax {
        None
    } else {
        let mut st = build(&parsed.raw, &mut cx);
        st.data_files = std::mem::take(&mut cx.data);
        st.base_dir = base.map(std::path::Path::to_path_buf);
        Some(st)
    };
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
    let base = path.parent().map(|p| if p.as_os_str().is_empty() { std::path::Path::new(".") } else { p });
    parse_study_in(&text, &path.display().to_string(), base)
}

fn build(raw: &RawStudy, cx: &mut Ctx) -> Study {
    let mut base = RunSettings::default();
    numeric_keys(raw, &mut base, cx);
    words(raw, &mut base, cx);
    harmonics(raw, &mut base, cx);
    let harmonics = base.harmonics.len();
    let header = raw.study.as_ref().map(|s| s.get_ref());
    let h = study_header(raw, header, cx);
    let vary = vary(raw, &base, harmonics, cx);
    let sweep = sweep(raw, &vary, harmonics, cx);
    calibration_needs_its_design(raw, &base, &sweep, cx);
    law_keys_need_their_law(raw, &base, &sweep, cx);
    loop_checks(raw, &base, h.dt_ns, &vary, &sweep, cx);
    let points: u64 = sweep.iter().map(|s| s.values.len() as u64).fold(1, u64::saturating_mul);
    if points > MAX_POINTS {
        cx.err_nospan(
            "sweep",
            format!("{points} sweep points is more than {MAX_POINTS}: each is a design of its own; sweep fewer values"),
        );
    } else if points.saturating_mul(h.runs) > MAX_RUNS {
        cx.err_nospan("runs", format!("{points} sweep points × {} runs is too many", h.runs));
    }
    // Saltelli's design has N (D + 2) runs: `[output] trace_runs` may name any.
    let blocks = match header.and_then(|h| h.method.as_ref()) {
        Some(m) if m.get_ref() == "sobol" => vary.iter().filter(|v| !v.key.per_bump()).count() as u64 + 3,
        _ => 1,
    };
    let mut output = output(raw, points.saturating_mul(h.runs).saturating_mul(blocks), cx);
    output.maps = maps(raw, &vary, cx);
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
    let estimation = estimation(raw, header, &vary, &sweep, points, h.runs, cx);
    let (start, fade_in_ms) = start(header, h.settle_ms, cx);
    let (integrator, integrator_defaulted) = super::header::integrator(header, cx);
    let optimize = super::optimize::optimize(raw, harmonics, estimation.method, h.runs, cx);
    let copula = super::correlation::copula(raw.correlation.as_ref(), &vary, cx);
    let measured = super::measured::measured(raw.measured.as_ref(), &vary, harmonics, cx);
    let disk = raw.disk.as_ref().map(|d| d.get_ref());
    let measured_disk =
        super::surface::measured_disk(disk.and_then(|d| d.profile.as_ref()), disk.and_then(|d| d.psd.as_ref()), cx);
    if let (Some(m), true) = (&raw.measured, measured.is_some() && estimation.method != super::method::Method::Mc) {
        cx.err(
            m,
            "measured",
            format!(
                "[measured] draws whole table rows, which have no place in the standard normal space that method = \
                 \"{}\" works in: use method = \"mc\" (or draw the keys by dist = \"data\")",
                estimation.method.name()
            ),
        );
    }
    let sobol =
        super::sobol::sobol(raw, estimation.method == super::method::Method::Sobol, &vary, copula.as_ref(), h.runs, cx);
    let mut study = Study {
        measured,
        measured_disk,
        data_files: Vec::new(),
        base_dir: None,
        copula,
        sobol,
        optimize,
        start,
        integrator,
        fade_in: fade_in_ms * 1e-3,
        estimation,
        name: h.name,
        text: cx.text.to_string(),
        runs: h.runs,
        seed: h.seed,
        duration: h.duration_ms * 1e-3,
        settle: h.settle_ms * 1e-3,
        dt: h.dt_ns * 1e-9,
        open_loop_baseline,
        common_random_numbers,
        base,
        vary,
        sweep,
        output,
    };
    // The default adaptive pair covers the continuous, noiseless loop; a
    // study that did not ask for it and has a sampled loop, a loop filter
    // or sensor noise steps with RK4 instead (docs/model.md §9).
    if integrator_defaulted && cx.errors.is_empty() {
        let unfit = (0..study.points()).find_map(|p| super::physics::adaptive_unfit(&study, &study.point_settings(p)));
        if unfit.is_some() {
            study.integrator = crate::integrate::Integrator::Rk4;
        }
    }
    if cx.errors.is_empty() {
        check_physics(&study, raw, cx);
    }
    study
}

/// The numeric keys of every section, range-checked, into `base`.
fn numeric_keys(raw: &RawStudy, base: &mut RunSettings, cx: &mut Ctx) {
    let sections: Vec<Vec<(ParamKey, &Spanned<f64>)>> = vec![
        raw.slider.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.air_bearing.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.forces.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.contact.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.cantilever.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.controller.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.calibration.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.digital_loop.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.sensor.as_ref().map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.disk.as_ref().and_then(|d| d.get_ref().random.as_ref()).map(|s| s.get_ref().numbers()).unwrap_or_default(),
        raw.disk.as_ref().and_then(|d| d.get_ref().bumps.as_ref()).map(|s| s.get_ref().numbers()).unwrap_or_default(),
    ];
    let mut numbers: Vec<(ParamKey, &Spanned<f64>)> = sections.into_iter().flatten().collect();
    numbers.extend(raw.disk.as_ref().map(|d| d.get_ref().numbers()).unwrap_or_default());
    for (p, v) in numbers {
        let key = Key::Param(p);
        match key.check(*v.get_ref()) {
            Ok(()) => base.set(key, *v.get_ref()),
            Err(m) => cx.err(v, p.name(), m),
        }
    }
}

/// The words and switches: `air_bearing.law`, `forces.enabled`, `controller.enabled` and `.design`.
fn words(raw: &RawStudy, base: &mut RunSettings, cx: &mut Ctx) {
    let header = raw.study.as_ref().map(|s| s.get_ref());
    // The preset first: an option given on its own then overrides it.
    let mut physics = Physics::Paper;
    word(header.and_then(|h| h.physics.as_ref()), "physics", &mut physics, cx);
    physics.apply(&mut base.params);
    let p = &mut base.params;
    if let Some(ab) = &raw.air_bearing {
        word(ab.get_ref().law.as_ref(), "law", &mut p.air_bearing.law, cx);
    }
    if let Some(f) = raw.forces.as_ref().and_then(|f| f.get_ref().enabled.as_ref()) {
        p.forces.enabled = *f.get_ref();
    }
    if let Some(s) = &raw.slider {
        word(s.get_ref().body_mass.as_ref(), "body_mass", &mut p.slider.body_mass, cx);
    }
    if let Some(c) = &raw.cantilever {
        let c = c.get_ref();
        word(c.compliance.as_ref(), "compliance", &mut p.cantilever.compliance, cx);
        word(c.actuator.as_ref(), "actuator", &mut p.cantilever.actuator, cx);
        word(c.tip_mass.as_ref(), "tip_mass", &mut p.cantilever.tip_mass, cx);
    }
    if let Some(c) = &raw.controller {
        let c = c.get_ref();
        if let Some(e) = &c.enabled {
            base.controller.enabled = *e.get_ref();
        }
        word(c.design.as_ref(), "design", &mut base.controller.design, cx);
        word(c.law.as_ref(), "law", &mut base.controller.law, cx);
    }
}

/// `[loop]`: fixed per study (a sample boundary is the same step for every
/// lane), a sample period of whole steps, one way to give the sensor noise.
fn loop_checks(raw: &RawStudy, base: &RunSettings, dt_ns: f64, vary: &[Varied], sweep: &[Swept], cx: &mut Ctx) {
    // Whether or not the file has a [loop] section: a drawn or swept loop
    // key would give the lanes of one batch different sample instants.
    let in_loop = |k: &Key| matches!(k, Key::Param(p) if p.def().section == Section::Loop);
    for k in vary.iter().map(|v| v.key).chain(sweep.iter().map(|s| s.key)).filter(in_loop) {
        cx.err_nospan(
            &k.name(),
            format!(
                "{}: [loop] keys are fixed per study (the drive's design): they cannot be varied or swept",
                k.name()
            ),
        );
    }
    let Some(l) = &raw.digital_loop else { return };
    let lp = &base.digital_loop;
    if lp.sample_rate > 0.0 {
        let steps = 1.0 / (lp.sample_rate * dt_ns * 1e-9);
        if steps > MAX_SAMPLE_STEPS {
            cx.err(
                l,
                "sample_rate_mhz",
                format!(
                    "sample_rate_mhz = {}: a sample period of {steps:.3e} steps of dt = {dt_ns} ns is longer than \
                     the {MAX_SAMPLE_STEPS} steps a loop may hold (at least {} MHz at this dt)",
                    lp.sample_rate / 1e6,
                    1e3 / (MAX_SAMPLE_STEPS * dt_ns)
                ),
            );
            return;
        }
        let whole = steps.round();
        if whole < 1.0 || (steps - whole).abs() > 1e-6 * whole {
            let rate = |n: f64| 1e3 / (n.max(1.0) * dt_ns);
            let msg = format!(
                "sample_rate_mhz = {}: the sample period is {steps:.4} steps of dt = {dt_ns} ns; it must be whole steps \
                 (e.g. {} or {} MHz)",
                lp.sample_rate / 1e6,
                rate(steps.floor().max(1.0)),
                rate(steps.ceil().max(1.0))
            );
            cx.err(l, "sample_rate_mhz", msg);
        }
    }
    if lp.sensor_density > 0.0 && base.noise_rms > 0.0 {
        cx.err(
            l,
            "sensor_noise_fm_rthz",
            "give the sensor noise once: [loop] sensor_noise_fm_rthz or [sensor] noise_rms_nm",
        );
    }
}

/// The most sweep points a study may have (**chosen**): each point is a
/// controller design of its own, made before any run.
pub const MAX_POINTS: u64 = 100_000;

/// The longest sample period of a `[loop]`, in steps (**chosen**: 1,000,
/// 10 µs at 10 ns, a 100 kHz controller): the margin steps through one
/// period per linearisation column, so a longer one costs seconds per run.
const MAX_SAMPLE_STEPS: f64 = 1000.0;

/// A law's own keys apply to that law: `integral_khz` to `"integral"`,
/// `switching_gain_m_s2` and `boundary_layer_um_s` to `"boundary_layer"`,
/// `disturbance_khz` to `"disturbance_observer"` (the base law, or one
/// that `[sweep] law` names). Like `[calibration]` without its design, a key
/// that cannot apply is refused rather than ignored.
fn law_keys_need_their_law(raw: &RawStudy, base: &RunSettings, sweep: &[Swept], cx: &mut Ctx) {
    use crate::control::Law;
    let Some(c) = &raw.controller else { return };
    let swept: Vec<Law> = sweep
        .iter()
        .filter(|s| s.key == Key::Word(WordKey::Law))
        .flat_map(|s| s.values.iter().filter_map(|&v| Law::WORDS.get(v as usize).map(|(_, l)| *l)))
        .collect();
    let runs = |law: Law| base.controller.law == law || swept.contains(&law);
    for (p, v) in c.get_ref().numbers() {
        let law = match p.name() {
            "integral_khz" => Law::Integral,
            "switching_gain_m_s2" | "boundary_layer_um_s" => Law::BoundaryLayer,
            "disturbance_khz" => Law::DisturbanceObserver,
            _ => continue,
        };
        if !runs(law) {
            let word = Law::WORDS.iter().find(|(_, l)| *l == law).map_or("", |(w, _)| *w);
            cx.err(
                v,
                p.name(),
                format!("{} applies to law = \"{word}\", and no run of this study uses that law", p.name()),
            );
        }
    }
}

/// `[calibration]` errors apply to a calibrated design: the base one, or a
/// sweep point's (`[sweep] design = [..., "calibrated"]`).
fn calibration_needs_its_design(raw: &RawStudy, base: &RunSettings, sweep: &[Swept], cx: &mut Ctx) {
    let Some(c) = &raw.calibration else { return };
    let calibrated = DesignMode::WORDS.iter().position(|(_, d)| *d == DesignMode::Calibrated).map(|i| i as f64);
    let swept =
        sweep.iter().any(|s| s.key == Key::Word(WordKey::Design) && s.values.iter().any(|v| Some(*v) == calibrated));
    if base.controller.design != DesignMode::Calibrated && !swept && !c.get_ref().numbers().is_empty() {
        cx.err(
            c,
            "calibration",
            "[calibration] sets the errors of a calibrated design: add controller.design = \"calibrated\"",
        );
    }
}

/// The `[[disk.harmonic]]` entries, and the random-waviness band.
fn harmonics(raw: &RawStudy, base: &mut RunSettings, cx: &mut Ctx) {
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
}

/// `[vary]`: each key's distribution, in registry order.
fn vary(raw: &RawStudy, base: &RunSettings, harmonics: usize, cx: &mut Ctx) -> Vec<Varied> {
    let mut vary: Vec<Varied> = Vec::new();
    if let Some(v) = &raw.vary {
        for (k, d) in v {
            let Some(key) = resolve_key(k, harmonics, "vary", cx) else {
                continue;
            };
            if let Key::Word(w) = key {
                let msg =
                    format!("[vary] {}: a word setting cannot be drawn per run; sweep it under [sweep]", w.name());
                cx.err(k, k.get_ref(), msg);
                continue;
            }
            if let Some(dist) = build_dist(base, key, k, d, cx) {
                if matches!(key, Key::Param(p) if p.def().section == Section::Controller)
                    && base.controller.design == DesignMode::Nominal
                {
                    cx.err(
                        k,
                        k.get_ref(),
                        format!(
                            "[vary] {}: controller settings can vary per run only with controller.design = \"per_run\" or \"calibrated\"",
                            k.get_ref()
                        ),
                    );
                }
                vary.push(Varied { key, dist });
            }
        }
    }
    vary.sort_by_key(|v| v.key);
    vary
}

/// `[sweep]`: each key's values.
fn sweep(raw: &RawStudy, vary: &[Varied], harmonics: usize, cx: &mut Ctx) -> Vec<Swept> {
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
            if key.per_bump() {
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
            let mut values = Vec::with_capacity(vals.get_ref().len());
            for v in vals.get_ref() {
                let value = match (key, v) {
                    (Key::Word(w), NumOrWord::Word(word)) => match w.words().iter().position(|x| x == word) {
                        Some(i) => i as f64,
                        None => {
                            let msg = format!("[sweep] {} = {word:?} is not one of {:?}", w.name(), w.words());
                            cx.err(vals, k.get_ref(), msg);
                            ok = false;
                            continue;
                        }
                    },
                    (Key::Word(w), NumOrWord::Num(x)) => {
                        let msg = format!("[sweep] {} takes words ({:?}), not the number {x}", w.name(), w.words());
                        cx.err(vals, k.get_ref(), msg);
                        ok = false;
                        continue;
                    }
                    (_, NumOrWord::Word(word)) => {
                        cx.err(vals, k.get_ref(), format!("[sweep] {} takes numbers, not {word:?}", k.get_ref()));
                        ok = false;
                        continue;
                    }
                    (_, NumOrWord::Num(x)) => *x,
                };
                if let Err(m) = key.check(value) {
                    cx.err(vals, k.get_ref(), format!("[sweep] {m}"));
                    ok = false;
                }
                values.push(value);
            }
            if ok {
                sweep.push(Swept { key, values });
            }
        }
    }
    sweep
}

/// `[output]`, with trace runs checked against the study's `total_runs`.
fn output(raw: &RawStudy, total_runs: u64, cx: &mut Ctx) -> OutputSettings {
    let mut output = OutputSettings { dir: None, trace_runs: Vec::new(), trace_decimate: 1, maps: Vec::new() };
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
                if r < 0 || (r as u64) >= total_runs {
                    cx.err(
                        t,
                        "trace_runs",
                        format!("trace_runs: run {r} does not exist (run ids are 0..{})", total_runs),
                    );
                } else {
                    output.trace_runs.push(r as u64);
                }
            }
        }
    }
    output
}

/// `[output] maps`: pairs of per-run `[vary]` keys.
fn maps(raw: &RawStudy, vary: &[Varied], cx: &mut Ctx) -> Vec<(String, String)> {
    let Some(m) = raw.output.as_ref().and_then(|o| o.get_ref().maps.as_ref()) else { return Vec::new() };
    let varied: Vec<String> = vary.iter().filter(|v| !v.key.per_bump()).map(|v| v.key.name()).collect();
    let mut out = Vec::new();
    for pair in m.get_ref() {
        match pair.as_slice() {
            [a, b] if a != b => {
                let bad: Vec<&String> = [a, b].into_iter().filter(|k| !varied.contains(k)).collect();
                if bad.is_empty() {
                    out.push((a.clone(), b.clone()));
                } else {
                    let names: Vec<&str> = bad.iter().map(|s| s.as_str()).collect();
                    cx.err(
                        m,
                        "maps",
                        format!(
                            "[output] maps: {} is not drawn per run under [vary] (varied: {})",
                            names.join(", "),
                            varied.join(", ")
                        ),
                    );
                }
            }
            _ => cx.err(m, "maps", format!("[output] maps: {pair:?} is not a pair of two different varied keys")),
        }
    }
    out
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
