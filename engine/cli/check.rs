//! `cfp-mc check SPEC [--json] [--no-calibrate]`: validate a study file (the
//! same errors as `run`) and say what it will do — resolved nominal
//! parameters, the cantilever's lumped quantities, nominal modes and observer
//! poles, the RK4 stability margin of dt, the run count and an estimated run
//! time from a short calibration on this machine — before any compute is spent.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use rayon::prelude::*;
use serde_json::json;

use super::physics::{physics_views, PhysicsView};
use crate::analysis::settling::{Settling, SLOW_SETTLING_WARN};
use crate::integrate::embedded::StepBound;
use crate::integrate::lanes::lanes_for;
use crate::integrate::lanes::StepMethod;
use crate::integrate::stability::StabilityReport;
use crate::integrate::{check_dt, margin, Margin, NoTrace, Numerics, Tolerances};
use crate::model::cantilever::CantileverLumped;
use crate::runner::simulate_runs;
use crate::study::keys::{Key, ParamKey};
use crate::study::sample::{design_on, nominal_model};
use crate::study::{read_study, PreparedRun, Sampler, Study};

/// `check` arguments.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Study file.
    pub spec: PathBuf,
    /// Print what was found as JSON.
    #[arg(long)]
    pub json: bool,
    /// Skip the calibration run (no run-time estimate).
    #[arg(long)]
    pub no_calibrate: bool,
    /// Worker threads for the calibration and the estimate (default: all cores).
    #[arg(long, value_parser = super::parse_threads)]
    pub threads: Option<usize>,
}

/// What the calibration measured: the kernel on a sample of the study's
/// own runs, with the study's own integrator (and tolerances).
#[derive(Clone, Copy, Debug)]
struct Calibration {
    /// Simulated run time per wall second (s/s), all threads together.
    run_s_per_s: f64,
    /// Mean accepted steps, rejected attempts and right-hand-side
    /// evaluations per simulated millisecond of one run.
    steps_per_ms: f64,
    rejected_per_ms: f64,
    rhs_per_ms: f64,
    /// Runs measured.
    runs: u64,
}

/// Run a sample of `study`'s runs (at most 256, over at most 40 µs of
/// simulated time each) on `threads`, twice, and keep the faster pass.
fn calibrate(study: &Study, threads: Option<usize>) -> anyhow::Result<Calibration> {
    let sampler = Sampler::new(study)?;
    let full = study.numerics();
    let steps = full.steps.min(4000);
    let num = Numerics { steps, settle_step: full.settle_step.min(steps / 2), ..full };
    let simulated = steps as f64 * num.dt;
    let n = study.total_runs().min(256);
    let runs: Vec<PreparedRun> = (0..n).map(|i| sampler.prepare(i, true)).collect::<Result<_, _>>()?;
    let lanes = lanes_for(&runs[0].model);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
    // Twice: the first pass warms up the threads, caches and clock.
    let mut best = 0.0f64;
    let mut work = (0i64, 0i64, 0i64);
    for _ in 0..2 {
        let mut runs = runs.clone();
        let start = Instant::now();
        let rows: Vec<crate::stats::RunStats> = pool.install(|| {
            runs.par_chunks_mut(lanes.lanes())
                .flat_map_iter(|chunk| simulate_runs(chunk, lanes, &num, &mut NoTrace))
                .collect()
        });
        best = best.max(n as f64 * simulated / start.elapsed().as_secs_f64());
        work = rows.iter().fold((0, 0, 0), |(a, r, e), s| (a + s.steps, r + s.rejected_steps, e + s.rhs_evaluations));
    }
    let per_ms = |v: i64| v as f64 / (n as f64 * simulated * 1e3);
    Ok(Calibration {
        run_s_per_s: best,
        steps_per_ms: per_ms(work.0),
        rejected_per_ms: per_ms(work.1),
        rhs_per_ms: per_ms(work.2),
        runs: n,
    })
}

/// A step (s) in ns for a line, `∞` when unbounded.
fn ns(h: f64) -> String {
    if h.is_finite() {
        format!("{:.1}", h * 1e9)
    } else {
        "∞".to_string()
    }
}

/// What `check` found, for the text and the JSON alike.
struct Found {
    study: Study,
    adaptive: Option<Tolerances>,
    stab: StabilityReport,
    views: Vec<PhysicsView>,
    cant: CantileverLumped,
    total: u64,
    steps: u64,
    lane_steps: u64,
    rate: Option<Calibration>,
    warnings: Vec<String>,
    estimate_s: Option<f64>,
    nominal: Margin,
    nominal_step: f64,
    method: StepMethod,
    rosenbrock: bool,
    params: Vec<(&'static str, &'static str, f64)>,
    modes: Vec<(f64, f64)>,
    poles: Vec<(f64, f64)>,
    bound: StepBound,
    varied: Vec<String>,
    closed: bool,
}

/// Run `check`; returns what to print on stdout.
pub fn run(args: &CheckArgs) -> anyhow::Result<String> {
    let f = found(args)?;
    if args.json {
        return json_report(&f);
    }
    let mut o = String::new();
    plan_lines(&f, args, &mut o);
    model_lines(&f, args, &mut o);
    Ok(o)
}

/// Read, design, calibrate and measure what `check` reports.
fn found(args: &CheckArgs) -> anyhow::Result<Found> {
    let study = read_study(&args.spec)?;
    let base = &study.base();
    let model = nominal_model(&study, base)?;
    let design = design_on(base, base)?;
    let adaptive = study.tolerances();
    // RK4's limit bounds a fixed step only (docs/model.md §9): an adaptive
    // study's step is its error control's, bounded by each run's own modes.
    let stab = match adaptive {
        None => check_dt(&model, study.dt()).map_err(|e| anyhow::anyhow!("{e}"))?,
        Some(_) => crate::integrate::stability::analyse(&model),
    };
    let views = physics_views(&study)?;
    let cant = model.plant.cantilever;
    let total = study.total_runs();
    let steps = study.steps();
    let twins = if study.open_loop_baseline() { 2 } else { 1 };
    let lane_steps = total * steps * twins;
    let rate = if args.no_calibrate { None } else { Some(calibrate(&study, args.threads)?) };
    let run_seconds = (total * twins) as f64 * study.duration();
    let mut warnings = warnings(&study);
    warnings.extend(settling_warning(&study)?);
    let estimate_s = rate.map(|r| run_seconds / r.run_s_per_s);
    let nominal = margin(&model);
    let (nominal_step, method) = (nominal.stable_step, crate::integrate::lanes::StepMethod::of(&nominal));
    let rosenbrock = method.linear().is_some();
    let params: Vec<(&str, &str, f64)> = ParamKey::ALL
        .iter()
        .filter(|p| !p.per_bump())
        .map(|&p| (p.def().section.name(), p.name(), base.get(Key::Param(p))))
        .filter(|(_, _, v)| !v.is_nan())
        .collect();
    let modes: Vec<(f64, f64)> =
        design.as_ref().map(|d| d.plant_modes.iter().map(|m| (m.freq_hz / 1e3, m.zeta)).collect()).unwrap_or_default();
    let poles: Vec<(f64, f64)> = design.as_ref().map(|d| d.observer_eigenvalues.clone()).unwrap_or_default();
    let bound = crate::integrate::embedded::StepBound::of(nominal_step, &poles, &modes);
    let varied: Vec<String> = study.vary().iter().map(|v| v.key.name()).collect();
    let closed = design.is_some();
    Ok(Found {
        study,
        adaptive,
        stab,
        views,
        cant,
        total,
        steps,
        lane_steps,
        rate,
        warnings,
        estimate_s,
        nominal,
        nominal_step,
        method,
        rosenbrock,
        params,
        modes,
        poles,
        bound,
        varied,
        closed,
    })
}

/// `check --json`.
fn json_report(f: &Found) -> anyhow::Result<String> {
    let Found { study, adaptive, stab, views, cant, total, steps, lane_steps, rate, warnings, estimate_s, .. } = f;
    let (adaptive, rate, steps, total, lane_steps) = (*adaptive, *rate, *steps, *total, *lane_steps);
    let Found { nominal, nominal_step, method, rosenbrock, params, modes, poles, bound, varied, .. } = f;
    let (nominal_step, rosenbrock) = (*nominal_step, *rosenbrock);
    let v = json!({
        "study": study.name(),
        "spec_hash": study.hash(),
        "points": study.points(),
        "runs_per_point": study.runs(),
        "runs_total": total,
        "open_loop_baseline": study.open_loop_baseline(),
        "integrator": if adaptive.is_some() { "adaptive" } else { "rk4" },
        "steps_per_run": if adaptive.is_some() { rate.map(|r| r.steps_per_ms * study.duration() * 1e3) }
                         else { Some(steps as f64) },
        "dt_s": adaptive.is_none().then(|| study.dt()),
        "lane_steps": adaptive.is_none().then_some(lane_steps),
        "adaptive": adaptive.map(|t| json!({"rtol": t.rtol, "atol_nm": t.atol[4] * 1e9,
            "nominal_stable_step_s": nominal_step,
            "nominal_method": if rosenbrock { "rosenbrock_w" } else { "dormand_prince" },
            "nominal_step_bound_s": method.bound(), "nominal_fidelity_step_s": nominal.fidelity_step,
            "step_bound": {"by": bound.by, "observer_s": bound.observer, "plant_s": bound.plant},
            "calibration": rate.map(|r| json!({"runs": r.runs, "steps_per_ms": r.steps_per_ms,
                "rejected_per_ms": r.rejected_per_ms, "rhs_evaluations_per_ms": r.rhs_per_ms}))})),
        "varied": varied,
        "swept": study.sweep().iter().map(|s| s.key.name()).collect::<Vec<_>>(),
        "nominal": params.iter().map(|(s, n, v)| json!({"section": s, "key": n, "value": v})).collect::<Vec<_>>(),
        "cantilever": {"k_c_n_per_m": cant.k_c, "b_m": cant.b, "m_kg": cant.m, "g_n_per_v": cant.g,
                       "f_c_khz": cant.frequency_hz() / 1e3},
        "physics": views.iter().map(PhysicsView::json).collect::<Vec<_>>(),
        "modes": modes.iter().map(|(f, z)| json!({"f_khz": f, "zeta": z})).collect::<Vec<_>>(),
        "observer_poles": poles.iter().map(|(re, im)| json!({"re": re, "im": im})).collect::<Vec<_>>(),
        "rk4": adaptive.is_none().then(|| json!({"dt_max_s": stab.dt_max(), "margin": stab.dt_max() / study.dt(),
                "fastest": stab.source.to_string(), "lambda_max_rad_s": stab.lambda_max})),
        "sobol": study.sobol().map(|d| json!({"base_samples": study.runs(), "groups": d.groups, "blocks": d.blocks(),
                                              "outputs": d.outputs})),
        "optimize": study.optimize().map(|o| json!({
            "objective": o.objective.name(),
            "keys": o.keys.iter().map(|b| json!({"key": b.key.name(), "lo": b.lo, "hi": b.hi})).collect::<Vec<_>>(),
            "constraints": o.constraints.iter().map(|c| c.text()).collect::<Vec<_>>(),
            "runs_per_candidate": o.runs_per_candidate,
            "budget_runs": o.budget_runs,
            "estimated_seconds": rate.map(|r| o.budget_runs as f64 * study.duration() / r.run_s_per_s),
        })),
        "calibration_run_seconds_per_s": rate.map(|r| r.run_s_per_s),
        "warnings": warnings,
        "estimated_seconds": estimate_s,
    });
    Ok(serde_json::to_string_pretty(&v)? + "\n")
}

/// The text's first half: what the study runs, how and for how long.
fn plan_lines(f: &Found, args: &CheckArgs, o: &mut String) {
    let Found { study, adaptive, rate, total, steps, lane_steps, varied, .. } = f;
    let (adaptive, rate, steps, total, lane_steps) = (*adaptive, *rate, *steps, *total, *lane_steps);
    o.push_str(&format!("study {} ({}): valid\n\n", study.name(), args.spec.display()));
    o.push_str(&format!(
        "runs       {} sweep point{} × {} runs = {} runs{}\n",
        study.points(),
        if study.points() == 1 { "" } else { "s" },
        study.runs(),
        total,
        if study.open_loop_baseline() { ", each also open loop" } else { "" }
    ));
    let e = &study.estimation();
    if study.is_rare() || e.target_rel_ci.is_some() {
        o.push_str(&format!(
            "method     {}: at most {} runs{}{}\n",
            e.method.name(),
            total,
            e.target_rel_ci
                .map_or(String::new(), |t| format!(", stopping once the 95 % interval is within ±{:.0} %", 100.0 * t)),
            if study.is_rare() { format!(", {} runs per batch", e.level_runs) } else { String::new() }
        ));
    }
    if let Some(d) = study.sobol() {
        o.push_str(&format!(
            "method     sobol: {} base samples × {} blocks (A, B and one per group: {}), outputs {}\n",
            study.runs(),
            d.blocks(),
            d.groups.join(", "),
            d.outputs.join(", ")
        ));
    }
    if let Some(opt) = study.optimize() {
        let keys: Vec<String> = opt.keys.iter().map(|b| format!("{} [{}, {}]", b.key.name(), b.lo, b.hi)).collect();
        o.push_str(&format!(
            "optimize   {} {} over {}{}; {} runs per candidate, at most {} runs with the fresh replicate{}: \
             `cfp-mc optimize {}` (`run` runs the design as written)\n",
            if opt.objective.maximised() { "maximise" } else { "minimise" },
            opt.objective.name(),
            keys.join(", "),
            if opt.constraints.is_empty() {
                String::new()
            } else {
                format!(" subject to {}", opt.constraints.iter().map(|c| c.text()).collect::<Vec<_>>().join(", "))
            },
            opt.runs_per_candidate,
            opt.budget_runs,
            rate.map_or(String::new(), |r| format!(
                " (about {})",
                human_duration(opt.budget_runs as f64 * study.duration() / r.run_s_per_s)
            )),
            args.spec.display()
        ));
    }
    match (adaptive, rate) {
        (None, _) => o.push_str(&format!(
            "time       {} ms per run ({} ms settling), rk4 at dt {} ns: {} steps; {:.3e} lane-steps in all\n",
            number(study.duration() * 1e3),
            number(study.settle() * 1e3),
            number(study.dt() * 1e9),
            steps,
            lane_steps as f64
        )),
        (Some(t), r) => o.push_str(&format!(
            "time       {} ms per run ({} ms settling), adaptive at rtol {} and atol {} nm: {}\n",
            number(study.duration() * 1e3),
            number(study.settle() * 1e3),
            number(t.rtol),
            number(t.atol[4] * 1e9),
            r.map_or("steps not measured (--no-calibrate)".to_string(), |r| format!(
                "about {:.0} steps per run ({:.0} ns mean step, {:.1} % rejected, {:.0} evaluations per ms; \
                 measured on {} runs)",
                r.steps_per_ms * study.duration() * 1e3,
                1e6 / r.steps_per_ms.max(1e-300),
                100.0 * r.rejected_per_ms / (r.steps_per_ms + r.rejected_per_ms).max(1e-300),
                r.rhs_per_ms,
                r.runs
            ))
        )),
    }
    if !varied.is_empty() {
        o.push_str(&format!("varied     {}\n", varied.join(", ")));
    }
    o.push_str(&data_lines(study));
    if !study.sweep().is_empty() {
        let swept: Vec<String> = study.sweep().iter().map(|s| s.key.name()).collect();
        o.push_str(&format!("swept      {}\n", swept.join(", ")));
    }
}

/// The text's second half: the nominal slider, its physics, its step and
/// the estimate.
fn model_lines(f: &Found, args: &CheckArgs, o: &mut String) {
    let Found { study, adaptive, stab, views, cant, rate, warnings, estimate_s, .. } = f;
    let (adaptive, rate, estimate_s) = (*adaptive, *rate, *estimate_s);
    let Found { nominal, nominal_step, method, rosenbrock, params, modes, poles, bound, closed, .. } = f;
    let (nominal_step, rosenbrock) = (*nominal_step, *rosenbrock);
    o.push_str("\nnominal parameters (file units)\n");
    let mut section = "";
    for (s, n, v) in params.iter() {
        if *s != section {
            o.push_str(&format!("  [{s}]\n"));
            section = s;
        }
        o.push_str(&format!("    {n:<28} {}\n", number(*v)));
    }
    o.push_str(&format!(
        "\ncantilever  k_c {:.4e} N/m, b {:.4e} m, m {:.4e} kg, g {:.4e} N/V, mode {:.0} kHz\n",
        cant.k_c,
        cant.b,
        cant.m,
        cant.g,
        cant.frequency_hz() / 1e3
    ));
    if *closed {
        let m: Vec<String> = modes.iter().map(|(f, z)| format!("{f:.1} kHz (ζ {:.1} %)", z * 100.0)).collect();
        o.push_str(&format!("modes       {}\n", m.join(", ")));
        let p: Vec<String> = poles.iter().map(|(re, im)| format!("{re:.3e}{im:+.3e}j")).collect();
        o.push_str(&format!("observer    poles {} rad/s\n", p.join(", ")));
    } else {
        o.push_str("controller  off (open loop)\n");
    }
    o.push_str("physics     the nominal slider as the study has it, and under the paper's and the corrected physics (docs/model.md §13)\n");
    for v in views.iter() {
        o.push_str(&v.text());
    }
    if adaptive.is_none() {
        o.push_str(&format!(
            "RK4         dt {} ns, stable up to {:.2} ns ({}): margin {:.1}×\n",
            number(study.dt() * 1e9),
            stab.dt_max() * 1e9,
            stab.source,
            stab.dt_max() / study.dt()
        ));
    } else {
        let (taken, other) = if rosenbrock {
            (
                "the Rosenbrock–W method (ROS34PW2), its step bounded at",
                "by its fidelity to the slow modes; Dormand–Prince's would be",
            )
        } else {
            ("Dormand–Prince 5(4), its step bounded at", "by its stability; the Rosenbrock–W method's would be")
        };
        let (first, second) =
            if rosenbrock { (method.bound(), nominal_step) } else { (nominal_step, nominal.fidelity_step) };
        o.push_str(&format!(
            "adaptive    the nominal run takes {taken} {} ns {other} {} ns ({}; the pair's stability on the observer's \
             poles alone: {} ns, on the plant's modes alone: {} ns); RK4's dt limit does not apply\n",
            ns(first),
            ns(second),
            if rosenbrock { format!("Dormand–Prince is bound by {}", bound.by) } else { format!("bound by {}", bound.by) },
            ns(bound.observer),
            ns(bound.plant),
        ));
    }
    match (rate, estimate_s) {
        (Some(r), Some(s)) => o.push_str(&format!(
            "estimate    {:.3} ms of run per second here (calibration on {} threads): about {}\n",
            r.run_s_per_s * 1e3,
            args.threads.map_or_else(|| rayon::current_num_threads().to_string(), |t| t.to_string()),
            human_duration(s)
        )),
        _ => o.push_str("estimate    skipped (--no-calibrate)\n"),
    }
    for w in warnings.iter() {
        o.push_str(&format!("warning     {w}\n"));
    }
}

/// What a study may have left out that a drive would not.
pub fn warnings(study: &Study) -> Vec<String> {
    let mut w = study.result_warnings();
    if study.base().controller.enabled && study.base().controller.v_max.is_none() {
        w.push(
            "no amplifier limit ([controller] v_max_v): the control voltage is unbounded, as no drive's is; \
             runs that would saturate a real amplifier pass here"
                .to_string(),
        );
    }
    w
}

/// Draws `check` takes the margin of, for [`settling_warning`].
const SETTLING_DRAWS: u64 = 256;

/// What the study read from data and how its draws are joined: each
/// measured marginal's values and range (draws stay within it), each data
/// file with its digest, and each requested rank correlation.
fn data_lines(study: &Study) -> String {
    use crate::analysis::format::significant;
    let mut o = String::new();
    for v in study.vary() {
        if let crate::study::dist::Dist::Data { sorted } = &v.dist {
            o.push_str(&format!(
                "data       {}: {} measured values from {} to {} (the empirical distribution; no draw beyond them)\n",
                v.key.name(),
                sorted.len(),
                significant(sorted[0], 6),
                significant(sorted[sorted.len() - 1], 6)
            ));
        }
    }
    if let Some(m) = study.measured() {
        let keys: Vec<String> = m.keys.iter().map(|k| k.name()).collect();
        o.push_str(&format!(
            "measured   {} sliders, each run one of them whole (with replacement): {}\n",
            m.rows.len(),
            keys.join(", ")
        ));
    }
    let disk = study.measured_disk();
    if let Some(p) = &disk.profile {
        let s = &p.series;
        o.push_str(&format!(
            "profile    {} samples at {} µm ({} mm of track, periodic): {} tone{} of wavelength ≥ {} mm carry rms {} \
             of the file's {} nm{}; offset {}\n",
            p.samples,
            significant(s.spacing * 1e6, 4),
            significant(s.length * 1e3, 6),
            s.tones.len(),
            if s.tones.len() == 1 { "" } else { "s" },
            significant(p.cutoff * 1e3, 4),
            significant(s.rms_kept * 1e9, 4),
            significant(s.rms_file * 1e9, 4),
            if s.dropped > 0 {
                format!(" ({} smaller terms left out: power_kept {}, max_tones)", s.dropped, p.power_kept)
            } else {
                String::new()
            },
            p.offset.map_or("random (each run its own place along the track)".to_string(), |o| format!(
                "{} mm",
                significant(o * 1e3, 6)
            ))
        ));
    }
    if let Some(p) = &disk.psd {
        let (lo, hi) = p.spectrum.band();
        o.push_str(&format!(
            "psd        {} points, wavelengths {} to {} mm, rms {} nm: each run a random track of {} tones\n",
            p.points,
            significant(1e3 / hi, 4),
            significant(1e3 / lo, 4),
            significant(p.spectrum.rms() * 1e9, 4),
            p.spectrum.tones()
        ));
    }
    for d in study.data_files() {
        o.push_str(&format!("read       {} (digest {})\n", d.resolved.display(), d.digest));
    }
    for (a, b, rho) in study.copula().map(|c| c.pairs.clone()).unwrap_or_default() {
        o.push_str(&format!("correlated {a} and {b}: Spearman ρ {rho} (Gaussian copula)\n"));
    }
    o
}

/// What a drive engineer should know when the start is still in the
/// statistics window (docs/model.md §14): the share of the first
/// [`SETTLING_DRAWS`] draws that are stable but keep more than 5 % of a
/// switch-on transient at `settle_ms` ([`Settling::left`]), when it is at
/// least [`SLOW_SETTLING_WARN`]. The same rule as the run's summary.
fn settling_warning(study: &Study) -> anyhow::Result<Option<String>> {
    let sampler = Sampler::new(study)?;
    let n = study.total_runs().min(SETTLING_DRAWS);
    let settling = Settling::of(study);
    let modes: Vec<(f64, f64)> = (0..n)
        .into_par_iter()
        .map(|i| {
            sampler.prepare(i, true).map(|r| {
                let m = margin(&r.model);
                (m.margin_per_s, m.critical_mode_khz)
            })
        })
        .collect::<Result<_, _>>()?;
    let slow: Vec<(f64, f64)> = modes.iter().copied().filter(|&(m, f)| !settling.settled(m, f)).collect();
    let share = slow.len() as f64 / n.max(1) as f64;
    if share < SLOW_SETTLING_WARN {
        return Ok(None);
    }
    let worst = slow.iter().map(|&(m, f)| settling.left(m, f)).fold(0.0, f64::max);
    Ok(Some(format!(
        "at settle_ms = {}, {:.0} % of {n} draws keep more than 5 % of a switch-on transient (up to {:.0} %, from \
         their own margin and mode{}): their start is still in the statistics window; a longer settle_ms{}, or \
         more damping, removes it",
        study.settle() * 1e3,
        100.0 * share,
        100.0 * worst,
        if settling.from_rest { ", starting from rest" } else { " and the fade-in" },
        if settling.from_rest { "" } else { " or fade_in_ms" },
    )))
}

/// `v` plainly when that is short, else in exponent form.
fn number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// `s` seconds as `under a second`, `12 s`, `3.4 min` or `2.1 h`.
fn human_duration(s: f64) -> String {
    if s < 1.0 {
        "under a second".to_string()
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}
