//! The physics checks of a study before anything runs: a damping is given in
//! one form only, the body keeps a positive mass and inertia (docs/model.md §13), the
//! controller can be designed and RK4 is stable at `dt` at every sweep point's
//! nominal run (docs/model.md §8, §9).

use super::error::Ctx;
use super::keys::{Key, ParamKey};
use super::raw::RawStudy;
use super::settings::RunSettings;
use super::validated::Study;
use crate::model::params::Word;
use crate::model::Plant;

/// Whether `key` is given anywhere: its section, `[vary]` or `[sweep]`.
fn given(study: &Study, raw: &RawStudy, key: ParamKey) -> bool {
    let in_section = match key {
        ParamKey::c_c_ns_per_m => raw.cantilever.as_ref().is_some_and(|c| c.get_ref().c_c_ns_per_m.is_some()),
        ParamKey::zeta_c => raw.cantilever.as_ref().is_some_and(|c| c.get_ref().zeta_c.is_some()),
        ParamKey::c_t_ns_per_m => raw.slider.as_ref().is_some_and(|c| c.get_ref().c_t_ns_per_m.is_some()),
        ParamKey::zeta_t => raw.slider.as_ref().is_some_and(|c| c.get_ref().zeta_t.is_some()),
        _ => false,
    };
    in_section
        || study.vary.iter().any(|v| v.key == Key::Param(key))
        || study.sweep.iter().any(|s| s.key == Key::Param(key))
}

/// A damping given both as an absolute value and as a ratio (docs/model.md §13).
fn check_damping_forms(study: &Study, raw: &RawStudy, cx: &mut Ctx) {
    for (abs, ratio, what) in [
        (ParamKey::c_c_ns_per_m, ParamKey::zeta_c, "the cantilever"),
        (ParamKey::c_t_ns_per_m, ParamKey::zeta_t, "the side trailing pads"),
    ] {
        if given(study, raw, abs) && given(study, raw, ratio) {
            cx.err_nospan(
                ratio.name(),
                format!(
                    "{} and {} both give the damping of {what}: give one (the ratio sets {} = 2 ζ sqrt(k m))",
                    abs.name(),
                    ratio.name(),
                    abs.name()
                ),
            );
        }
    }
}

/// Varied keys whose corners [`drawn_body`] tries (2^12 plants at most).
const MAX_CORNER_KEYS: usize = 12;

/// A corner of the tolerance box (the varied per-run keys at the ends of
/// their ranges) of sweep point `p` where the body less the tip is not
/// positive, if one is: such a draw would have no physical body.
fn drawn_body(study: &Study, p: u64) -> Option<String> {
    let base = study.point_settings(p);
    if base.params.slider.body_mass != crate::model::params::BodyMass::LessTip {
        return None;
    }
    let keys: Vec<_> = study.vary.iter().filter(|v| !v.key.per_bump()).take(MAX_CORNER_KEYS).collect();
    (0u32..1 << keys.len()).find_map(|corner| {
        let mut s = base.clone();
        let mut at = Vec::new();
        for (i, v) in keys.iter().enumerate() {
            let (lo, hi) = v.dist.support();
            let x = if corner >> i & 1 == 1 { hi } else { lo };
            s.set(v.key, x);
            at.push(format!("{} = {}", v.key.name(), super::error::summary_number(x)));
        }
        let plant = Plant::new(&s.params, &study.base.params);
        (!(plant.m_body > 0.0 && plant.inertia > 0.0)).then(|| at.join(", "))
    })
}

/// The body less the tip must keep a positive mass and inertia (docs/model.md §13),
/// at the nominal point and across the drawn tolerances.
fn check_body(study: &Study, p: u64, at: &str, cx: &mut Ctx) -> bool {
    let s = study.point_settings(p);
    let plant = Plant::new(&s.params, &study.base.params);
    if plant.m_body > 0.0 && plant.inertia > 0.0 {
        if let Some(corner) = drawn_body(study, p) {
            cx.err_nospan(
                "body_mass",
                format!(
                    "slider.body_mass = \"less_tip\" leaves a drawn slider no body{at}: at {corner} the tip is \
                     heavier than the slider (M - m or I_θ - m l² ≤ 0); narrow those [vary] ranges, or use \
                     body_mass = \"whole\""
                ),
            );
            return false;
        }
        return true;
    }
    let c = &s.params.cantilever;
    let (what, value, unit) =
        if plant.m_body > 0.0 { ("I_θ - m l²", plant.inertia, "kg·m²") } else { ("M - m", plant.m_body, "kg") };
    cx.err_nospan(
        "body_mass",
        format!(
            "slider.body_mass = \"less_tip\" leaves the body {what} = {value:.4e} {unit} ≤ 0{at}: the tip mass m = {:.4e} kg \
             (cantilever.tip_mass = \"{}\", compliance = \"{}\") is too heavy for mass_kg and inertia_kg_m2; \
             use tip_mass = \"beam\" or body_mass = \"whole\"",
            plant.cantilever.m,
            c.tip_mass.word(),
            c.compliance.word()
        ),
    );
    false
}

/// Design the controller and check dt at every sweep point's nominal run.
pub(super) fn check_physics(study: &Study, raw: &RawStudy, cx: &mut Ctx) {
    check_damping_forms(study, raw, cx);
    let dt_span = raw.study.as_ref().and_then(|s| s.get_ref().dt_ns.clone());
    for p in 0..study.points() {
        let at = if study.sweep.is_empty() {
            String::new()
        } else {
            let vals: Vec<String> = study.point_values(p).iter().map(|(k, v)| format!("{} = {v}", k.name())).collect();
            format!(" (sweep point {p}: {})", vals.join(", "))
        };
        if !check_body(study, p, &at, cx) {
            return;
        }
        let settings = study.point_settings(p);
        match super::sample::nominal_model(study, &settings) {
            Err(e) => {
                let msg = format!("controller design failed{at}: {e}");
                blame_set_keys(raw, "controller", msg, cx);
                return;
            }
            Ok(model) => {
                if !adaptive_fits(study, &settings, raw, &at, cx) {
                    return;
                }
                // RK4's stability limit bounds a fixed step only; the adaptive
                // step is bounded by its error estimate.
                let fixed = study.integrator == crate::integrate::Integrator::Rk4;
                if let Some(e) = fixed.then(|| crate::integrate::check_dt(&model, study.dt).err()).flatten() {
                    let msg = format!("{e}{at}");
                    match (&dt_span, e.re.is_finite()) {
                        (Some(s), true) => cx.err(s, "dt_ns", msg),
                        (None, true) => cx.err_nospan("dt_ns", msg),
                        // Not a matter of the step: a parameter is out of range.
                        (_, false) => blame_set_keys(raw, "dt_ns", msg, cx),
                    }
                    return;
                }
            }
        }
    }
}

/// Whether the adaptive integrator, if the study asks for it, can run sweep
/// point `settings` (`at` names it): it covers the continuous loop without
/// sensor noise (a sampled loop's instants and a per-step noise are tied to
/// a fixed step).
fn adaptive_fits(study: &Study, settings: &RunSettings, raw: &RawStudy, at: &str, cx: &mut Ctx) -> bool {
    if study.integrator == crate::integrate::Integrator::Rk4 {
        return true;
    }
    let Some(why) = adaptive_unfit(study, settings) else { return true };
    let msg = format!(
        "integrator = \"adaptive\" covers the continuous, noiseless loop; this study has {why}{at}: use integrator = \"rk4\""
    );
    match raw.study.as_ref().and_then(|s| s.get_ref().integrator.as_ref()) {
        Some(w) => cx.err(w, "integrator", msg),
        None => cx.err_nospan("integrator", msg),
    }
    false
}

/// Why the adaptive integrator cannot run sweep point `settings` (`None`
/// where it can): a sampled loop's instants and a per-step noise or filter
/// state are tied to a fixed step.
pub(super) fn adaptive_unfit(study: &Study, settings: &RunSettings) -> Option<String> {
    let noise_varied =
        study.vary.iter().any(|v| matches!(v.key.name().as_str(), "noise_rms_nm" | "sensor_noise_fm_rthz"));
    let lp = &settings.digital_loop;
    let filters: Vec<&str> = [
        (lp.sensor_bandwidth > 0.0, "sensor_bandwidth_mhz"),
        (lp.amp_bandwidth > 0.0, "amp_bandwidth_khz"),
        (lp.amp_slew > 0.0, "amp_slew_v_per_us"),
    ]
    .into_iter()
    .filter_map(|(on, k)| on.then_some(k))
    .collect();
    Some(if lp.sample_rate > 0.0 {
        "a sampled [loop] (sample_rate_mhz)".to_string()
    } else if !filters.is_empty() {
        format!("a [loop] filter ({}), whose state the engine advances once per fixed step", filters.join(", "))
    } else if settings.noise_rms > 0.0 || lp.sensor_density > 0.0 || noise_varied {
        "sensor noise".to_string()
    } else {
        return None;
    })
}

/// An error about the physics as a whole: placed at the first numeric key the
/// file sets, and naming every key it sets, since one of them is the cause
/// (the defaults design and integrate).
fn blame_set_keys(raw: &RawStudy, key: &str, msg: String, cx: &mut Ctx) {
    let set = raw.numbers();
    if set.is_empty() {
        cx.err_nospan(key, msg);
        return;
    }
    let names: Vec<String> = set.iter().map(|(k, v)| format!("{} = {:?}", k.name(), v.get_ref())).collect();
    let first = set[0].1;
    cx.err(first, key, format!("{msg}; the keys this file sets: {}", names.join(", ")));
}
