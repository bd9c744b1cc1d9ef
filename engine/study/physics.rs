//! The physics checks of a study before anything runs: the controller can be
//! designed and RK4 is stable at `dt` at every sweep point's nominal run
//! (SPEC §8, §9).

use super::error::Ctx;
use super::raw::RawStudy;
use super::validated::Study;

/// Design the controller and check dt at every sweep point's nominal run.
pub(super) fn check_physics(study: &Study, raw: &RawStudy, cx: &mut Ctx) {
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
