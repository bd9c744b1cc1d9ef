//! Which method for the adaptive lane kernel: work against accuracy on the
//! scalar oracles (explicit pairs, `integrate/embedded.rs`; the
//! Rosenbrock–W method, `integrate/rosenbrock.rs`; the exponential method,
//! `integrate/exponential/`, which also prints the time its matrices of
//! one step size take), on runs of
//! `specs/yield-physical.toml` and `specs/yield-baseline.toml` (continuous
//! loop, tolerances, random waviness, bumps, no sensor noise) at the
//! shipped design (κ 3, λ = η = 150 kHz) and at the one `optimize`
//! recommends (κ 10, λ = η = 30 kHz), each against fixed-step RK4 at 2.5 ns. Prints, per method, right-hand-side
//! evaluations per simulated ms and the largest gap and voltage errors at
//! 1 µs checkpoints, and the relative errors of the flying runs' row
//! statistics (FHM rms, largest |FHM|, voltage rms and peak; the adaptive
//! ones as time integrals over the solution, RK4's at its step starts).
//! `cargo bench --bench pairs [runs] [duration_ms] [gap_atol_nm]`;
//! `PAIRS_EACH=1` also prints each run's statistics and relative errors;
//! `PAIRS_EXPONENTIAL_ONLY=1` runs only the exponential method (and RK4);
//! `PAIRS_SHARED_LINEAR=1` gives it the first run's linearisation for every
//! run, as one prepared per design would be.

use cfp_mc::integrate::embedded::{self, Pair, BS32, DP54};
use cfp_mc::integrate::exponential::{self, ETD3};
use cfp_mc::integrate::rosenbrock::{self, LinearPart, ROS34PW2};
use cfp_mc::integrate::start_of;
use cfp_mc::integrate::Tolerances;
use cfp_mc::integrate::{oracle, Numerics};
use cfp_mc::study::{parse_study, PreparedRun, Sampler};

/// The gap group's absolute tolerance (nm): the third argument, default
/// the studies' 0.03.
fn gap_atol_nm() -> f64 {
    std::env::args().skip(1).filter(|a| !a.starts_with('-')).nth(2).and_then(|a| a.parse().ok()).unwrap_or(0.03)
}

/// The designs compared: the shipped one, and `optimize`'s answer.
const DESIGNS: [(&str, &str); 2] =
    [("κ 3, λ = η = 150 kHz", ""), ("κ 10, λ = η = 30 kHz", "observer_kappa = 10\nlambda_khz = 30\neta_khz = 30\n")];

/// Checkpoint spacing (s).
const EVERY: f64 = 1e-6;

/// `name`'s spec with `runs` runs of `duration_ms`, statistics from 0.01
/// ms, the `design` lines added to its `[controller]`.
fn spec(name: &str, runs: u64, duration_ms: f64, design: &str) -> String {
    let text = std::fs::read_to_string(format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"))).expect("spec");
    let mut out = String::new();
    for line in text.lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        match key {
            "runs" => out.push_str(&format!("runs = {runs}\n")),
            "duration_ms" => out.push_str(&format!("duration_ms = {duration_ms}\n")),
            "settle_ms" => out.push_str("settle_ms = 0.01\n"),
            "dt_ns" | "trace_runs" | "fade_in_ms" | "integrator" => {}
            "[controller]" => {
                out.push_str(line);
                out.push('\n');
                out.push_str(design);
            }
            _ => {
                out.push_str(line);
                out.push('\n');
            }
        }
    }
    out
}

/// Gap (m) and voltage (V) at the checkpoints of fixed-step RK4 at `dt`,
/// its statistics after `settle` and its evaluations.
fn rk4(run: &PreparedRun, base: &Numerics, dt: f64) -> (Vec<f64>, Vec<f64>, u64, cfp_mc::stats::RunStats) {
    let settle = base.settle_step as f64 * base.dt;
    let num = Numerics::new(dt, base.steps as f64 * base.dt, settle).starting(base.start, base.fade_in);
    let every = (EVERY / dt).round() as u64;
    let (mut gaps, mut volts, mut n) = (Vec::new(), Vec::new(), 0u64);
    let mut rec = |r: &cfp_mc::integrate::TraceRow| {
        if n % every == 0 {
            gaps.push(r.gap_nm * 1e-9);
            volts.push(r.v_ctrl_v);
        }
        n += 1;
    };
    let stats = oracle::simulate(&run.model, &num, &start_of(&run.model, num.start), || 0.0, Some(&mut rec));
    (gaps, volts, 4 * num.steps as u64, stats)
}

/// The row statistics compared: FHM rms, largest |FHM|, voltage rms and peak.
fn stats_of(s: &cfp_mc::stats::RunStats) -> [f64; 4] {
    [s.fhm_rms_nm, s.fhm_max_abs_nm, s.v_rms_v, s.v_peak_v]
}

/// Median and largest of `v`.
fn median_max(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    (v[v.len() / 2], v[v.len() - 1])
}

/// Largest |a - b| over the common checkpoints.
fn worst(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

struct Row {
    method: String,
    evals_per_ms: f64,
    gap_nm: f64,
    volt: f64,
    rejected: f64,
    /// Relative errors of the row statistics against RK4 at 2.5 ns: median, largest.
    stats: (f64, f64),
}

/// Relative errors of `got` against `want`, flying runs only (no contact in the reference).
fn rel_errors(got: [f64; 4], want: &cfp_mc::stats::RunStats) -> Vec<f64> {
    if want.contact_events > 0 {
        return Vec::new();
    }
    let e: Vec<f64> = got.iter().zip(stats_of(want)).map(|(g, w)| ((g - w) / w).abs()).collect();
    if std::env::var("PAIRS_EACH").is_ok() {
        eprintln!(
            "rel errors got {got:?} want {:?} v_mean {} [fhm_rms, fhm_max_abs, v_rms, v_peak]: {:?}",
            stats_of(want),
            want.v_mean_v,
            e.iter().map(|v| format!("{v:.1e}")).collect::<Vec<_>>()
        );
    }
    e
}

/// A row of `method` at `rtol`: `simulate` runs one prepared run under the
/// tolerances, compared with its reference in `refs`.
fn row(
    method: &str,
    rtol: f64,
    runs: &[PreparedRun],
    num: &Numerics,
    refs: &[(Vec<f64>, Vec<f64>, cfp_mc::stats::RunStats)],
    simulate: impl Fn(&PreparedRun, &Tolerances) -> embedded::AdaptiveRun,
) -> Row {
    let tol = Tolerances::new(rtol, gap_atol_nm() * 1e-9);
    let (mut evals, mut gap, mut volt, mut steps, mut rejected) = (0u64, 0.0f64, 0.0f64, 0u64, 0u64);
    let mut errs = Vec::new();
    for (run, (g, v, st)) in runs.iter().zip(refs) {
        let a = simulate(run, &tol);
        evals += a.rhs_evaluations;
        steps += a.steps;
        rejected += a.rejected;
        gap = gap.max(worst(&a.gaps, g));
        volt = volt.max(worst(&a.volts, v));
        let s = a.stats;
        errs.extend(rel_errors([s.fhm_rms_nm, s.fhm_max_abs_nm, s.v_rms_v, s.v_peak_v], st));
    }
    let ms = runs.len() as f64 * num.steps as f64 * num.dt * 1e3;
    Row {
        stats: median_max(errs),
        method: format!("{method} rtol {rtol:.0e}"),
        evals_per_ms: evals as f64 / ms,
        gap_nm: gap * 1e9,
        volt,
        rejected: rejected as f64 / (steps + rejected).max(1) as f64,
    }
}

/// The embedded pair `pair` at `rtol`.
fn adaptive<const S: usize>(
    pair: &Pair<S>,
    rtol: f64,
    runs: &[PreparedRun],
    num: &Numerics,
    refs: &[(Vec<f64>, Vec<f64>, cfp_mc::stats::RunStats)],
) -> Row {
    row(pair.name, rtol, runs, num, refs, |run, tol| {
        embedded::simulate(&run.model, num, &start_of(&run.model, num.start), pair, tol, EVERY, 1e-6)
    })
}

/// The Rosenbrock–W method at `rtol`, on each run's own linearisation.
fn rosenbrock(
    rtol: f64,
    runs: &[PreparedRun],
    num: &Numerics,
    refs: &[(Vec<f64>, Vec<f64>, cfp_mc::stats::RunStats)],
) -> Row {
    row(ROS34PW2.name, rtol, runs, num, refs, |run, tol| {
        let linear = cfp_mc::integrate::margin(&run.model).linear.unwrap_or(LinearPart::NONE);
        let start = start_of(&run.model, num.start);
        rosenbrock::simulate(&run.model, num, &start, &ROS34PW2, &linear, tol, EVERY, 1e-6)
    })
}

/// The exponential method at `rtol`, on each run's own linearisation.
fn exponential(
    rtol: f64,
    runs: &[PreparedRun],
    num: &Numerics,
    refs: &[(Vec<f64>, Vec<f64>, cfp_mc::stats::RunStats)],
) -> Row {
    let linear_of = |r: &PreparedRun| cfp_mc::integrate::margin(&r.model).linear.unwrap_or(LinearPart::NONE);
    let shared = std::env::var("PAIRS_SHARED_LINEAR").is_ok().then(|| linear_of(&runs[0]));
    row(ETD3.name, rtol, runs, num, refs, |run, tol| {
        let linear = shared.unwrap_or_else(|| linear_of(run));
        let start = start_of(&run.model, num.start);
        exponential::simulate(&run.model, num, &start, &linear, tol, EVERY, 1e-6)
    })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let runs: u64 = args.first().and_then(|a| a.parse().ok()).unwrap_or(8);
    let duration_ms: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(0.2);
    for (name, (design, lines)) in
        ["yield-physical", "yield-baseline"].into_iter().flat_map(|n| DESIGNS.into_iter().map(move |d| (n, d)))
    {
        let study = parse_study(&spec(name, runs, duration_ms, lines), name).expect("valid spec");
        let sampler = Sampler::new(&study).expect("designed");
        let prepared: Vec<PreparedRun> = (0..runs)
            .map(|i| sampler.prepare(i, true).expect("run"))
            .filter(|r| r.model.controller.is_some() && r.model.digital_loop.is_none())
            .collect();
        let num = study.numerics();
        let refs: Vec<(Vec<f64>, Vec<f64>, cfp_mc::stats::RunStats)> = prepared
            .iter()
            .map(|r| {
                let (g, v, _, st) = rk4(r, &num, 2.5e-9);
                (g, v, st)
            })
            .collect();
        let ms = prepared.len() as f64 * num.steps as f64 * num.dt * 1e3;
        let mut rows = Vec::new();
        let (mut gap, mut volt, mut evals, mut errs) = (0.0f64, 0.0f64, 0u64, Vec::new());
        for (r, (g, v, st)) in prepared.iter().zip(&refs) {
            let (g10, v10, e, s10) = rk4(r, &num, 10e-9);
            gap = gap.max(worst(&g10, g));
            volt = volt.max(worst(&v10, v));
            evals += e;
            errs.extend(rel_errors(stats_of(&s10), st));
        }
        rows.push(Row {
            method: "RK4 at 10 ns".into(),
            evals_per_ms: evals as f64 / ms,
            gap_nm: gap * 1e9,
            volt,
            rejected: 0.0,
            stats: median_max(errs),
        });
        for rtol in [1e-5, 1e-6, 1e-7] {
            if std::env::var("PAIRS_EXPONENTIAL_ONLY").is_err() {
                rows.push(adaptive(&BS32, rtol, &prepared, &num, &refs));
                rows.push(adaptive(&DP54, rtol, &prepared, &num, &refs));
                rows.push(rosenbrock(rtol, &prepared, &num, &refs));
            }
            rows.push(exponential(rtol, &prepared, &num, &refs));
        }
        // The exponential method's matrices for one run: one step size by
        // their series, and the whole ladder from 1 µs to 4.4 ns.
        let linear =
            prepared.first().and_then(|r| cfp_mc::integrate::margin(&r.model).linear).unwrap_or(LinearPart::NONE);
        let t0 = std::time::Instant::now();
        for k in 0..20 {
            std::hint::black_box(exponential::StepMatrices::new(&linear, 1e-7 * (1.0 + 0.05 * k as f64)));
        }
        let per_set = t0.elapsed().as_secs_f64() / 20.0;
        let t0 = std::time::Instant::now();
        let mut ladder = exponential::MatrixLadder::new(&linear);
        for k in 0..exponential::BASE_RUNG + 4 {
            std::hint::black_box(ladder.rung(k));
        }
        let whole = (t0.elapsed().as_secs_f64(), ladder.computed);
        println!(
            "\n{name} at {design}: {} runs × {duration_ms} ms against RK4 at 2.5 ns (gap atol {:e} nm)",
            prepared.len(),
            gap_atol_nm()
        );
        println!(
            "| method | RHS evaluations per simulated ms | max gap error (nm) | max V error (V) | rejected \
             | row statistics: median / largest relative error |"
        );
        println!("|---|---:|---:|---:|---:|---:|");
        for r in rows {
            println!(
                "| {} | {:.0} | {:.2e} | {:.2e} | {:.1} % | {:.1e} / {:.1e} |",
                r.method,
                r.evals_per_ms,
                r.gap_nm,
                r.volt,
                100.0 * r.rejected,
                r.stats.0,
                r.stats.1
            );
        }
        println!(
            "\n{}'s matrices (the first run's linearisation): one step size by their series {:.0} µs (mean of 20); \
             the ladder's {} rungs from 1 µs to 4.4 ns {:.0} µs ({} by their series, {} doubled)",
            ETD3.name,
            per_set * 1e6,
            exponential::BASE_RUNG + 4,
            whole.0 * 1e6,
            whole.1 .0,
            whole.1 .1
        );
    }
}
