//! The engine's lane kernel against a hand-written C kernel of the same
//! model on the same runs (issue 16): `benches/c/paper_kernel.c`, built here
//! with the system C compiler (`cc -O3 -march=x86-64-v3 -fopenmp`, FMA
//! contraction, no fast-math) and fed the engine's prepared runs, so both
//! integrate identical parameters. The C kernel's statistics must agree with
//! the engine's rows (gap extremes and mean voltage to 1e-9), so the speeds
//! compare the same work.
//!
//! `cargo bench --bench versus_c` prints both rates on 1 and 2 threads
//! (2,048 runs of the paper case, 5,000 steps, the best of 5);
//! `cargo test --benches` runs a small agreement check only. Without a C
//! compiler or OpenMP it says so and exits 0.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use cfp_mc::stats::RunStats;
use cfp_mc::study::{parse_study, PreparedRun, Sampler};
use rayon::prelude::*;

/// The C kernel's parameters of one run, in its `enum param` order.
fn params(run: &PreparedRun) -> Vec<f64> {
    let m = &run.model;
    let p = &m.plant;
    let c = m.controller.as_ref().expect("closed loop");
    let tone = m.disk.tones.first().expect("one tone");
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
    v.extend([tone.amplitude, tone.wavenumber, tone.phase, m.pads.velocity, m.pads.d_l, -m.pads.d_t, -m.pads.l]);
    v
}

/// Build the C kernel in `dir`; `None` (with the reason printed) without a compiler.
fn build_c(dir: &Path) -> Option<PathBuf> {
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/c/paper_kernel.c");
    let exe = dir.join("paper_kernel");
    let out = Command::new("cc")
        .args(["-O3", "-march=x86-64-v3", "-ffp-contract=fast", "-fno-trapping-math", "-fopenmp", "-o"])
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

/// The engine's kernel on `runs` at 8 lanes and `threads` threads: lane-steps/s and rows.
fn run_engine(runs: &[PreparedRun], num: &cfp_mc::integrate::Numerics, threads: usize) -> (f64, Vec<RunStats>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let mut runs = runs.to_vec();
    let t0 = Instant::now();
    let rows: Vec<RunStats> = pool
        .install(|| runs.par_chunks_mut(8).flat_map_iter(|chunk| common::simulate_chunk::<8>(chunk, num)).collect());
    let secs = t0.elapsed().as_secs_f64();
    ((runs.len() * num.steps) as f64 / secs, rows)
}

fn main() {
    let bench = std::env::args().any(|a| a == "--bench");
    let (n, steps_ms, reps) = if bench { (2048, 0.05, 5) } else { (64, 0.012, 1) };
    let spec = common::paper_spec(n).replace("duration_ms = 0.0125", &format!("duration_ms = {steps_ms}"));
    let study = parse_study(&spec, "versus-c").expect("valid spec");
    let sampler = Sampler::new(&study).expect("designed");
    let runs: Vec<PreparedRun> = (0..study.runs()).map(|i| sampler.prepare(i, true).expect("run")).collect();
    let num = study.numerics();
    let dir = std::env::temp_dir().join(format!("cfp-mc-versus-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let Some(exe) = build_c(&dir) else { return };
    let mut bytes = Vec::new();
    let rows: Vec<Vec<f64>> = runs.iter().map(params).collect();
    for v in [runs.len() as f64, num.steps as f64, num.settle_step as f64, num.dt, rows[0].len() as f64]
        .into_iter()
        .chain(rows.into_iter().flatten())
    {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    let input = dir.join("params.bin");
    std::fs::write(&input, bytes).unwrap();
    let mode = if bench { "" } else { " (a check: too small to time; `cargo bench --bench versus_c` times it)" };
    println!("versus_c: paper case, {} runs x {} steps, 8 lanes{mode}", runs.len(), num.steps);
    for threads in [1, 2] {
        let mut best_c = 0.0f64;
        let mut best_e = 0.0f64;
        for _ in 0..reps {
            let (rate_c, c_rows) = run_c(&exe, &input, &dir, threads);
            let (rate_e, e_rows) = run_engine(&runs, &num, threads);
            for (i, (c, e)) in c_rows.iter().zip(&e_rows).enumerate() {
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1e-3);
                assert!(
                    close(c[0], e.gap_min_nm) && close(c[1], e.gap_max_nm) && close(c[2], e.v_mean_v),
                    "run {i}: C {c:?} against the engine's gap {} .. {} nm, v_mean {} V",
                    e.gap_min_nm,
                    e.gap_max_nm,
                    e.v_mean_v
                );
                assert_eq!(c[3] as i64, e.contact_events, "run {i}: contact events");
            }
            best_c = best_c.max(rate_c);
            best_e = best_e.max(rate_e);
        }
        println!(
            "  {threads} thread(s): engine {:.1} M lane-steps/s, C {:.1} M lane-steps/s, engine/C {:.2} (best of {reps})",
            best_e / 1e6,
            best_c / 1e6,
            best_e / best_c
        );
    }
    println!(
        "versus_c: the C kernel's rows agree with the engine's (gap extremes, mean voltage to 1e-9; contact events)"
    );
    if std::env::var_os("CFP_MC_KEEP_C").is_some() {
        println!("versus_c: kept {}", dir.display());
    } else {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
