//! The engine's lane kernel against a hand-written C kernel of the same
//! model on the same runs: `benches/c/lane_kernel.c`, built here with the
//! system C compiler (`cc -O3 -march=x86-64-v3 -fopenmp`, FMA contraction,
//! no fast-math; at 8 and at 4 lanes, the faster taken per case) and fed the
//! engine's prepared runs and start states, so both integrate identical
//! parameters. The C kernel's statistics must agree with the engine's fixed-step
//! rows (gap extremes and mean voltage to 1e-9, contact events exactly), so
//! the speeds compare the same work.
//!
//! Two cases:
//! - **paper**: one tone, no bumps, from rest (2,048 runs, 5,000 steps);
//! - **yield**: `specs/yield-physical.toml` (corrected physics, 16 tones,
//!   bumps, the 40 V limit; each run from its equilibrium, the disk faded in),
//!   256 runs of 1 ms. Here the engine's adaptive integrator runs the same
//!   runs too, against the C kernel's fixed 10 ns step: runs/s side by side
//!   (the adaptive rows within the accuracy of `docs/model.md` §9 of the
//!   fixed-step ones, not to 1e-9; their differences are printed).
//!
//! `cargo bench --bench versus_c` prints both rates on 1 and 2 threads (the
//! best of 3 or 5); `cargo test --benches` runs a small agreement check only.
//! Without a C compiler or OpenMP it says so and exits 0. Each run's start
//! state and adaptive step bound (the runner computes both with the margin
//! every row reports) are computed before the clock starts, for both.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use cfp_mc::integrate::lanes::{lanes_for, simulate_batch, Lane, LaneWidth, StepMethod};
use cfp_mc::integrate::{InitialState, NoTrace, Numerics};
use cfp_mc::stats::RunStats;
use cfp_mc::study::{parse_study, PreparedRun, Sampler};
use rayon::prelude::*;

/// The C kernel's parameters of one run, in its `enum param` order.
fn fixed(run: &PreparedRun) -> Vec<f64> {
    let m = &run.model;
    let p = &m.plant;
    let c = m.controller.as_ref().expect("closed loop");
    assert!(c.terms.rhs_terms_zero() && m.digital_loop.is_none(), "the C kernel runs the paper's law, continuous");
    let mut v = vec![
        p.fh0,
        p.inv_m_body,
        p.inv_inertia,
        p.inv_m,
        p.k_t,
        p.c_t,
        p.k_l,
        p.c_l,
        p.d_l,
        p.d_t,
        p.l,
        p.cantilever.k_c,
        p.c_c,
        p.reaction,
        p.cantilever.g,
        p.air.fit.beta_k,
        p.air.fit.alpha_k,
        p.air.fit.k_floor,
        p.air.fit.beta_c,
        p.air.fit.alpha_c,
        p.air.fit.c_knee_nm,
        p.air.h_star_nm,
        p.air.g_star,
        p.air.g_fh0,
        p.short_range.a_prime,
        p.short_range.b_prime,
        p.short_range.elec,
        p.short_range.h_sat,
        p.contact.h_contact,
        p.contact.k,
        p.contact.c,
    ];
    v.extend(c.a_rows.iter().flatten());
    v.extend(c.l_gain);
    v.extend([c.b_z, c.b_theta, c.m, c.inv_m, c.inv_g, c.g, c.fh0, c.lambda, c.eta, c.v_max]);
    v.extend([c.f_act.a_prime, c.f_act.b_prime, c.f_act.elec, c.f_act.h_sat]);
    v.push(m.fh0_design);
    v.extend([m.pads.velocity, m.pads.d_l, -m.pads.d_t, -m.pads.l]);
    v
}

/// The C kernel's input of one run: [`fixed`], its 12 start states, the
/// tone and bump counts, then the tones (amplitude, wavenumber, phase) and
/// bumps (centre, height, sigma).
fn params(run: &PreparedRun, start: &InitialState) -> Vec<f64> {
    let m = &run.model;
    let mut v = fixed(run);
    v.extend(&start.x[..12]);
    v.extend([m.disk.tones.len() as f64, m.disk.bumps.len() as f64]);
    v.extend(m.disk.tones.iter().flat_map(|t| [t.amplitude, t.wavenumber, t.phase]));
    v.extend(m.disk.bumps.iter().flat_map(|b| [b.centre, b.height, b.sigma]));
    v
}

/// Build the C kernel at `lanes` lanes in `dir`; `None` (with the reason
/// printed) without a compiler.
fn build_c(dir: &Path, lanes: usize) -> Option<PathBuf> {
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/c/lane_kernel.c");
    let exe = dir.join(format!("lane_kernel_w{lanes}"));
    let out = Command::new("cc")
        .args(["-O3", "-march=x86-64-v3", "-ffp-contract=fast", "-fno-trapping-math", "-fopenmp"])
        .arg(format!("-DW={lanes}"))
        .arg("-o")
        .arg(&exe)
        .arg(src)
        .arg("-lm")
        .output();
    match out {
        Ok(o) if o.status.success() => Some(exe),
        Ok(o) => {
            println!("versus_c: skipped, the C kernel did not build:\n{}", String::from_utf8_lossy(&o.stderr));
            None
        }
        Err(e) => {
            println!("versus_c: skipped, no C compiler (cc): {e}");
            None
        }
    }
}

/// Run the C kernel on `threads` threads: its lane-steps/s and per-run
/// (h_min_nm, h_max_nm, v_mean_v, contact_events).
fn run_c(exe: &Path, input: &Path, dir: &Path, threads: usize) -> (f64, Vec<[f64; 4]>) {
    let res = dir.join("c_rows.txt");
    let out = Command::new(exe).arg(input).arg(&res).env("OMP_NUM_THREADS", threads.to_string()).output().unwrap();
    assert!(out.status.success(), "C kernel: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    let rate: f64 = text.split_whitespace().nth(1).and_then(|s| s.parse().ok()).expect("a rate");
    let rows = std::fs::read_to_string(&res)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    (rate, rows)
}

/// The engine's kernel on `runs` (starts and step bounds given) in batches
/// of `batch` runs at `width` lanes on `threads` threads: seconds and rows.
fn run_engine(
    runs: &[PreparedRun],
    starts: &[(InitialState, StepMethod)],
    num: &Numerics,
    width: LaneWidth,
    batch: usize,
    threads: usize,
) -> (f64, Vec<RunStats>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let mut runs = runs.to_vec();
    let t0 = Instant::now();
    let rows: Vec<RunStats> = pool.install(|| {
        runs.par_chunks_mut(batch)
            .zip(starts.par_chunks(batch))
            .flat_map_iter(|(chunk, starts)| {
                let mut lanes: Vec<Lane> = chunk
                    .iter_mut()
                    .zip(starts)
                    .map(|(r, (start, method))| Lane {
                        model: &r.model,
                        start: *start,
                        noise: &mut r.noise,
                        method: *method,
                    })
                    .collect();
                simulate_batch(&mut lanes, width, num, &mut NoTrace)
            })
            .collect()
    });
    (t0.elapsed().as_secs_f64(), rows)
}

/// One case: its prepared runs, each run's start and step bound, numerics.
struct Case {
    name: &'static str,
    runs: Vec<PreparedRun>,
    starts: Vec<(InitialState, StepMethod)>,
    num: Numerics,
    /// The same runs on the adaptive integrator, if the case compares it.
    adaptive: Option<Numerics>,
}

impl Case {
    fn new(name: &'static str, spec: &str, adaptive: bool) -> Self {
        let study = parse_study(spec, name).expect("valid spec");
        let sampler = Sampler::new(&study).expect("designed");
        let runs: Vec<PreparedRun> = (0..study.runs()).map(|i| sampler.prepare(i, true).expect("run")).collect();
        let num = study.numerics();
        let starts = runs
            .iter()
            .map(|r| {
                let m = cfp_mc::integrate::margin(&r.model);
                (m.initial_state(&r.model, num.start), StepMethod::of(&m))
            })
            .collect();
        let adaptive = adaptive.then(|| {
            let text = spec.replace("integrator = \"rk4\"", "integrator = \"adaptive\"");
            parse_study(&text, name).expect("valid spec").numerics()
        });
        Case { name, runs, starts, num, adaptive }
    }

    /// The C kernel's input file in `dir`.
    fn write_input(&self, dir: &Path) -> PathBuf {
        let mut bytes = Vec::new();
        let n = &self.num;
        let head = [self.runs.len() as f64, n.steps as f64, n.settle_step as f64, n.dt, n.fade_in];
        let rows = self.runs.iter().zip(&self.starts).flat_map(|(r, (s, _))| params(r, s));
        let nparam = fixed(&self.runs[0]).len();
        for v in head.into_iter().chain([nparam as f64]).chain(rows) {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        let input = dir.join(format!("{}.bin", self.name));
        std::fs::write(&input, bytes).unwrap();
        input
    }
}

/// `c` (the C kernel's rows) against `e` (the engine's fixed-step rows):
/// runs that fly agree to 1e-9 and in their contact events; a run that
/// touches the disk in one touches it in the other (a trajectory in and out
/// of contact amplifies the kernels' different roundings, chaotically).
/// Returns the number of runs that touch.
fn assert_agree(case: &str, c: &[[f64; 4]], e: &[RunStats]) -> usize {
    assert_eq!(c.len(), e.len(), "{case}: rows");
    let mut touching = 0;
    for (i, (c, e)) in c.iter().zip(e).enumerate() {
        if e.contact_events > 0 {
            assert!(c[3] > 0.0, "{case} run {i}: the engine's run touches ({} events), C's does not", e.contact_events);
            touching += 1;
            continue;
        }
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-3);
        assert!(
            close(c[0], e.gap_min_nm) && close(c[1], e.gap_max_nm) && close(c[2], e.v_mean_v),
            "{case} run {i}: C {c:?} against the engine's gap {} .. {} nm, v_mean {} V",
            e.gap_min_nm,
            e.gap_max_nm,
            e.v_mean_v
        );
        assert_eq!(c[3] as i64, e.contact_events, "{case} run {i}: contact events");
    }
    touching
}

/// The median and largest relative difference of the adaptive rows' gap
/// extremes and mean voltage from the C kernel's, over the runs that fly in
/// both.
fn spread(c: &[[f64; 4]], a: &[RunStats]) -> (f64, f64) {
    let mut d: Vec<f64> = c
        .iter()
        .zip(a)
        .filter(|(c, a)| c[3] == 0.0 && a.contact_events == 0)
        .flat_map(|(c, a)| {
            [(c[0], a.gap_min_nm), (c[1], a.gap_max_nm), (c[2], a.v_mean_v)]
                .map(|(x, y)| ((x - y) / x.abs().max(1e-3)).abs())
        })
        .collect();
    d.sort_by(f64::total_cmp);
    (d[d.len() / 2], d[d.len() - 1])
}

fn main() {
    let bench = std::env::args().any(|a| a == "--bench");
    let dir = std::env::temp_dir().join(format!("cfp-mc-versus-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let Some(c8) = build_c(&dir, 8) else { return };
    let Some(c4) = build_c(&dir, 4) else { return };
    let (paper_runs, paper_ms, yield_runs, yield_ms, reps) =
        if bench { (2048, 0.05, 256, 1.0, 3) } else { (64, 0.012, 16, 0.03, 1) };
    let paper = common::paper_spec(paper_runs).replace("duration_ms = 0.0125", &format!("duration_ms = {paper_ms}"));
    let yield_text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/yield-physical.toml"))
        .expect("specs/yield-physical.toml")
        .replace("runs = 10000", &format!("runs = {yield_runs}\nintegrator = \"rk4\""))
        .replace("duration_ms = 1.0", &format!("duration_ms = {yield_ms}"))
        .replace("settle_ms = 0.2", if bench { "settle_ms = 0.2" } else { "settle_ms = 0.01" })
        .replace("trace_runs = [0]", "trace_runs = []");
    let mode = if bench { "" } else { " (a check: too small to time; `cargo bench --bench versus_c` times it)" };
    let threads_list: &[usize] = if bench { &[1, 2] } else { &[2] };
    for case in [Case::new("paper", &paper, false), Case::new("yield", &yield_text, true)] {
        let input = case.write_input(&dir);
        let steps = case.num.steps;
        let n = case.runs.len();
        let width = lanes_for(&case.runs[0].model);
        println!("versus_c: {} case, {n} runs x {steps} steps, engine at {width} lanes{mode}", case.name);
        for &threads in threads_list {
            let (mut best_c, mut best_w, mut best_e, mut best_a) = (0.0f64, 0, 0.0f64, 0.0f64);
            let mut spreads = (0.0f64, 0.0f64);
            let mut touching = 0;
            for _ in 0..reps {
                let mut c_rows = Vec::new();
                for (exe, w) in [(&c8, 8), (&c4, 4)] {
                    let (rate, rows) = run_c(exe, &input, &dir, threads);
                    if rate > best_c {
                        (best_c, best_w) = (rate, w);
                    }
                    c_rows = rows;
                }
                let (secs, e_rows) = run_engine(&case.runs, &case.starts, &case.num, width, width.lanes(), threads);
                touching = assert_agree(case.name, &c_rows, &e_rows);
                best_e = best_e.max((n * steps) as f64 / secs);
                if let Some(num) = &case.adaptive {
                    // Batches as the runner makes them: the lanes refilled.
                    let batch = cfp_mc::runner::refill_batch(n, width.lanes(), threads);
                    let (secs, a_rows) = run_engine(&case.runs, &case.starts, num, width, batch, threads);
                    best_a = best_a.max((n * steps) as f64 / secs);
                    spreads = spread(&c_rows, &a_rows);
                }
            }
            println!(
                "  {threads} thread(s): engine {:.1} M lane-steps/s, C {:.1} M lane-steps/s ({best_w} lanes), engine/C {:.2} \
                 (best of {reps}; {touching} of {n} runs touch the disk)",
                best_e / 1e6,
                best_c / 1e6,
                best_e / best_c
            );
            if case.adaptive.is_some() {
                let per_run = |rate: f64| rate / steps as f64;
                println!(
                    "  {threads} thread(s): adaptive engine {:.0} runs/s, C at 10 ns {:.0} runs/s: adaptive/C {:.2} \
                     (gap extremes and mean voltage of the runs that fly against C's: median {:.1e}, largest {:.1e} \
                     relative)",
                    per_run(best_a),
                    per_run(best_c),
                    best_a / best_c,
                    spreads.0,
                    spreads.1
                );
            }
        }
    }
    println!(
        "versus_c: the C kernel's rows agree with the engine's fixed-step rows (runs that fly: gap extremes, mean \
         voltage to 1e-9, contact events; runs that touch: in both)"
    );
    if std::env::var_os("CFP_MC_KEEP_C").is_some() {
        println!("versus_c: kept {}", dir.display());
    } else {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
