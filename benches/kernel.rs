//! Throughput of the batched kernel (lane-steps per second) on the two
//! scenarios of the performance targets, on 1 and 2 threads and at several lane
//! widths, the two integrators side by side, and one end-to-end study. Settings are chosen for stable numbers on
//! two noisy cores: few samples, flat sampling, a 5 % noise threshold.
//!
//! `cargo bench` measures; `cargo test --benches` runs every bench once (CI).

mod common;

use common::{paper_spec, yield_spec};

use std::time::Duration;

use cfp_mc::integrate::Numerics;
use cfp_mc::runner::{run_study, Progress, RunOptions};
use cfp_mc::study::{parse_study, PreparedRun, Sampler, Study};
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, SamplingMode, Throughput};
use rayon::prelude::*;

fn prepared(study: &Study) -> Vec<PreparedRun> {
    let sampler = Sampler::new(study).unwrap();
    (0..study.total_runs()).map(|i| sampler.prepare(i, true).unwrap()).collect()
}

/// The kernel over `runs` (fresh copies: the runs' noise streams advance).
fn run_all<const W: usize>(mut runs: Vec<PreparedRun>, num: &Numerics) -> usize {
    runs.par_chunks_mut(W).map(|chunk| common::simulate_chunk::<W>(chunk, num).len()).sum()
}

fn kernel(c: &mut Criterion) {
    for (name, text) in [("paper", paper_spec(1024)), ("yield", yield_spec(1024, 0.0125))] {
        let study = parse_study(&text, name).unwrap();
        let runs = prepared(&study);
        let num = study.numerics();
        let lane_steps = study.total_runs() * num.steps as u64;
        let mut g = c.benchmark_group(format!("kernel/{name}"));
        g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(8));
        g.throughput(Throughput::Elements(lane_steps));
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            for lanes in [4usize, 8, 16] {
                let id = BenchmarkId::new(format!("{threads}t"), format!("w{lanes}"));
                // The copy of the runs is set-up, outside the timing.
                g.bench_with_input(id, &lanes, |b, &w| {
                    b.iter_batched(
                        || runs.clone(),
                        |runs| {
                            pool.install(|| match w {
                                4 => run_all::<4>(runs, &num),
                                8 => run_all::<8>(runs, &num),
                                _ => run_all::<16>(runs, &num),
                            })
                        },
                        BatchSize::LargeInput,
                    )
                });
            }
        }
        g.finish();
    }
}

/// The docs/model.md §12 margin of one run (Newton equilibrium, Jacobian, 12×12
/// eigenvalues), against the kernel's cost of a default 1 ms run (100,000
/// steps of the same run in a batch of 8, per run) on one thread.
fn margin(c: &mut Criterion) {
    let study = parse_study(&yield_spec(64, 1.0), "yield-margin").unwrap();
    let runs = prepared(&study);
    let mut g = c.benchmark_group("margin");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(5));
    g.throughput(Throughput::Elements(runs.len() as u64));
    g.bench_function("yield-baseline-run", |b| {
        b.iter(|| runs.iter().map(|r| cfp_mc::integrate::margin(&r.model).margin_per_s).sum::<f64>())
    });
    g.finish();
}

/// The two integrators side by side on the shipped tolerance studies (64
/// runs of 1 ms each, 2 threads, 4 lanes): runs per second (criterion's
/// throughput), and right-hand-side evaluations per simulated millisecond,
/// counted from the rows and printed once per case.
fn integrators(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    for spec in ["yield-physical", "yield-baseline"] {
        let text = std::fs::read_to_string(format!("{}/specs/{spec}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
        let mut g = c.benchmark_group(format!("integrator/{spec}"));
        g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(10));
        for integrator in ["rk4", "adaptive"] {
            let text = text.replacen("runs = 10000", &format!("runs = 64\nintegrator = \"{integrator}\""), 1);
            let study = parse_study(&text, spec).unwrap();
            let runs = prepared(&study);
            let num = study.numerics();
            let rows: Vec<cfp_mc::stats::RunStats> = pool.install(|| {
                runs.clone().par_chunks_mut(4).flat_map(|c| common::simulate_chunk::<4>(c, &num)).collect()
            });
            let rhs: i64 = rows.iter().map(|r| r.rhs_evaluations).sum();
            eprintln!(
                "integrator/{spec}/{integrator}: {:.0} right-hand-side evaluations per simulated ms",
                rhs as f64 / (rows.len() as f64 * study.duration() * 1e3)
            );
            g.throughput(Throughput::Elements(study.total_runs()));
            g.bench_function(integrator, |b| {
                b.iter_batched(|| runs.clone(), |runs| pool.install(|| run_all::<4>(runs, &num)), BatchSize::LargeInput)
            });
        }
        g.finish();
    }
}

/// A whole study: sampling, the kernel on 2 threads, Parquet, summary.
fn end_to_end(c: &mut Criterion) {
    let study = parse_study(&yield_spec(512, 1.0), "yield-e2e").unwrap();
    let dir = std::env::temp_dir().join(format!("cfp-mc-bench-{}", std::process::id()));
    let mut g = c.benchmark_group("study");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(30));
    g.throughput(Throughput::Elements(study.total_runs()));
    g.bench_function("yield-baseline-512-runs-1ms", |b| {
        b.iter(|| {
            let mut opts = RunOptions::for_study(&study);
            opts.out_dir = dir.clone();
            opts.existing = cfp_mc::runner::Existing::Replace;
            opts.threads = Some(2);
            opts.progress = Progress::Quiet;
            run_study(&study, &opts).unwrap()
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().noise_threshold(0.05).warm_up_time(Duration::from_secs(1));
    targets = kernel, margin, integrators, end_to_end
}
criterion_main!(benches);
