//! The scalar single-run path, kept as a test oracle (as faer keeps its naive
//! kernels): classical RK4 at fixed `dt` over the combined system (docs/model.md §9),
//! statistics accumulated at each step start (docs/model.md §10), divergence detection,
//! written as plainly as docs/model.md reads. Production runs and traces use the
//! lane kernel ([`super::lanes`]) only; the tests check it against this path.

use super::numerics::Numerics;
use super::rk4::rk4_combine;
use super::start::InitialState;
use super::system::{RunModel, GAP_LIMITS, STATES};
use super::trace::TraceRow;
use crate::control::LoopState;
use crate::stats::{RunStats, Sample, StatsAccumulator};

/// Simulate one run from `start` (docs/model.md §14), the disk faded in as `num`
/// says. `noise` gives one sensor noise sample (m) per step, held over its
/// four stages; `trace` receives every step start.
pub fn simulate(
    model: &RunModel,
    num: &Numerics,
    start: &InitialState,
    mut noise: impl FnMut() -> f64,
    mut trace: Option<&mut dyn FnMut(&TraceRow)>,
) -> RunStats {
    let dt = num.dt;
    let mut x = start.x;
    let mut acc = StatsAccumulator::default();
    let mut diverged_at = None;
    let closed = model.controller.is_some();
    let penetration = |h: f64| model.plant.contact.h_contact - h;
    let mut d0 = num.disk_at(model, 0.0);
    let mut held = start.held;
    let looped = model.digital_loop.is_some();
    // A sampled loop holds its inputs over the step (`RunModel::rhs_held`).
    let rhs = |x: &[f64; STATES], d: &crate::model::plant::DiskInput, w: f64, held: &LoopState| {
        if looped {
            model.rhs_held(x, d, held)
        } else {
            model.rhs(x, d, w)
        }
    };
    for n in 0..=num.steps {
        let t = n as f64 * dt;
        let w = noise();
        model.advance_loop(&mut held, &x, &d0, w, n as u64);
        let (k1, aux) = rhs(&x, &d0, w, &held);
        if !(x.iter().all(|v| v.is_finite()) && aux.h >= GAP_LIMITS.0 && aux.h <= GAP_LIMITS.1) {
            diverged_at = Some(t);
            break;
        }
        if n == num.steps {
            break;
        }
        acc.watch(n as i64, penetration(aux.h));
        if let Some(tr) = trace.as_deref_mut() {
            tr(&TraceRow {
                t_us: t * 1e6,
                gap_nm: aux.h * 1e9,
                fhm_nm: (aux.h - model.fh0_design) * 1e9,
                disk_nm: d0.z_tip * 1e9,
                zm_nm: x[4] * 1e9,
                v_ctrl_v: aux.v,
                zhat5_nm: x[10] * 1e9,
                f_short_n: aux.f_sr,
            });
        }
        if n >= num.settle_step {
            acc.add(&Sample {
                fhm: aux.h - model.fh0_design,
                h: aux.h,
                penetration: penetration(aux.h),
                v: aux.v,
                saturated: aux.saturated,
                obs_err: aux.obs_err,
            });
        }
        let dh = num.disk_at(model, t + 0.5 * dt);
        let d1 = num.disk_at(model, t + dt);
        let stage = |k: &[f64; STATES], c: f64| -> [f64; STATES] { std::array::from_fn(|i| c.mul_add(k[i], x[i])) };
        let (k2, _) = rhs(&stage(&k1, 0.5 * dt), &dh, w, &held);
        let (k3, _) = rhs(&stage(&k2, 0.5 * dt), &dh, w, &held);
        let (k4, _) = rhs(&stage(&k3, dt), &d1, w, &held);
        for i in 0..STATES {
            x[i] = rk4_combine(x[i], dt / 6.0, k1[i], k2[i], k3[i], k4[i]);
        }
        d0 = d1;
    }
    let steps = diverged_at.map_or(num.steps as u64, |t| (t / dt).round() as u64);
    acc.finish(dt, model.fh0_design, closed, diverged_at).with_fixed_steps(steps)
}
