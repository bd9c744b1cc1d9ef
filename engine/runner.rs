//! Executing a study: runs grouped into lane batches, rayon over batches,
//! results collected in run-id order and streamed into Parquet parts (one part
//! per block of runs, so memory stays bounded), then `summary.json` and
//! `manifest.json`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde_json::json;

use crate::control::DesignError;
use crate::integrate::lanes::{preferred_lanes, simulate_lanes, Lane};
use crate::integrate::simulate_prepared;
use crate::output::parquet::{rows_to_batch, run_schema, trace_schema};
use crate::output::summary::PointAccumulator;
use crate::output::{write_parquet_atomic, OutputError, RunRow, Summary, TraceTable};
use crate::study::{PreparedRun, Sampler, Study};

/// The engine version written into outputs.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// A progress bar on a terminal, plain log lines otherwise.
    Auto,
    /// Nothing.
    Quiet,
}

/// How to run a study.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    /// Lane width of the batched kernel (1, 2, 4, 8 or 16); `None` = the
    /// [`preferred_lanes`] for the study's disk. Results do not depend on it.
    pub lanes: Option<usize>,
    /// Runs per Parquet part (and row group).
    pub part_runs: u64,
    /// Progress display.
    pub progress: Progress,
    /// Replace an existing study folder.
    pub force: bool,
}

impl RunOptions {
    /// Defaults for `study`: `results/<name>`, all cores, automatic lanes, 16384 runs per part.
    pub fn for_study(study: &Study) -> Self {
        RunOptions {
            out_dir: PathBuf::from(study.output.dir.clone().unwrap_or_else(|| format!("results/{}", study.name))),
            threads: None,
            lanes: None,
            part_runs: 16384,
            progress: Progress::Auto,
            force: false,
        }
    }
}

/// Why a study could not be run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The controller could not be designed for run `run_id`.
    #[error("controller design failed for run {run_id}")]
    Design {
        /// The run.
        run_id: u64,
        /// The cause.
        #[source]
        source: DesignError,
    },
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The folder holds a study already.
    #[error("{path} already holds a study (manifest.json); pass --force to replace it")]
    Exists {
        /// The folder.
        path: String,
    },
    /// Bad run options.
    #[error("{0}")]
    Options(String),
}

/// What a finished study reports.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The summary written to `summary.json`.
    pub summary: Summary,
    /// Wall time (s).
    pub seconds: f64,
    /// Runs simulated (closed loop and open-loop twins count once each).
    pub simulated_runs: u64,
    /// Lane-steps: runs × steps.
    pub lane_steps: u64,
    /// Output folder.
    pub out_dir: PathBuf,
    /// Lane width used.
    pub lanes: usize,
}

/// Simulate runs `ids` of `sampler` in batches of `W` lanes, in parallel; rows in id order.
fn simulate_ids<const W: usize>(sampler: &Sampler, ids: &[u64], done: &AtomicU64) -> Result<Vec<RunRow>, RunError> {
    let st = sampler.study();
    let num = st.numerics();
    let batches: Vec<Result<Vec<RunRow>, RunError>> = ids
        .par_chunks(W)
        .map(|chunk| {
            let prep = || -> Result<Vec<PreparedRun>, RunError> {
                chunk
                    .iter()
                    .map(|&id| sampler.prepare(id, true).map_err(|source| RunError::Design { run_id: id, source }))
                    .collect()
            };
            let run = |runs: &mut Vec<PreparedRun>| {
                let mut lanes: Vec<Lane> =
                    runs.iter_mut().map(|r| Lane { model: &r.model, noise: &mut r.noise }).collect();
                simulate_lanes::<W>(&mut lanes, &num)
            };
            let mut closed = prep()?;
            // The open-loop twin is the same prepared run with the controller
            // removed (as `Sampler::prepare(id, false)` gives), cloned before
            // the closed run consumes its noise stream.
            let mut twins: Option<Vec<PreparedRun>> = st.open_loop_baseline.then(|| {
                closed
                    .iter()
                    .cloned()
                    .map(|mut r| {
                        r.model.controller = None;
                        r
                    })
                    .collect()
            });
            let stats = run(&mut closed);
            let open = twins.as_mut().map(run);
            done.fetch_add(chunk.len() as u64, Ordering::Relaxed);
            Ok(closed
                .into_iter()
                .zip(stats)
                .enumerate()
                .map(|(i, (r, s))| RunRow {
                    run_id: r.run_id,
                    point: r.point,
                    replicate: r.replicate,
                    inputs: r.inputs,
                    stats: s,
                    open: open.as_ref().map(|o| o[i]),
                })
                .collect())
        })
        .collect();
    let mut rows = Vec::with_capacity(ids.len());
    for b in batches {
        rows.extend(b?);
    }
    Ok(rows)
}

fn simulate_ids_dyn(sampler: &Sampler, ids: &[u64], lanes: usize, done: &AtomicU64) -> Result<Vec<RunRow>, RunError> {
    match lanes {
        1 => simulate_ids::<1>(sampler, ids, done),
        2 => simulate_ids::<2>(sampler, ids, done),
        4 => simulate_ids::<4>(sampler, ids, done),
        8 => simulate_ids::<8>(sampler, ids, done),
        16 => simulate_ids::<16>(sampler, ids, done),
        n => Err(RunError::Options(format!("--lanes {n}: use 1, 2, 4, 8 or 16"))),
    }
}

/// Key-value metadata of every Parquet file of `study`.
pub fn file_metadata(study: &Study) -> Vec<(String, String)> {
    vec![
        ("cfp_mc.spec".into(), study.text.clone()),
        ("cfp_mc.spec_hash".into(), study.hash()),
        ("cfp_mc.engine_version".into(), ENGINE_VERSION.into()),
        ("cfp_mc.study".into(), study.name.clone()),
    ]
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Output(OutputError::Io { path: path.display().to_string(), source })
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), RunError> {
    let tmp = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(value).expect("JSON of plain data");
    std::fs::write(&tmp, text + "\n").map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io_err(path))
}

/// Ticks progress while `work` runs: an indicatif bar on a terminal, a log
/// line every 10 s otherwise, nothing when quiet.
fn with_progress<T>(total: u64, mode: Progress, done: Arc<AtomicU64>, work: impl FnOnce() -> T) -> T {
    if mode == Progress::Quiet {
        return work();
    }
    let stop = Arc::new(AtomicBool::new(false));
    let ticker = {
        let (stop, done) = (stop.clone(), done.clone());
        std::thread::spawn(move || {
            let start = Instant::now();
            if std::io::stderr().is_terminal() {
                let bar = indicatif::ProgressBar::new(total);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:40.cyan/blue} {pos}/{len} runs  {per_sec}  ETA {eta}  {elapsed}",
                    )
                    .expect("valid template"),
                );
                while !stop.load(Ordering::Relaxed) {
                    bar.set_position(done.load(Ordering::Relaxed));
                    std::thread::sleep(Duration::from_millis(100));
                }
                bar.set_position(done.load(Ordering::Relaxed));
                bar.finish();
            } else {
                let mut last = Instant::now();
                while !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(100));
                    if last.elapsed() >= Duration::from_secs(10) {
                        last = Instant::now();
                        let d = done.load(Ordering::Relaxed);
                        let rate = d as f64 / start.elapsed().as_secs_f64();
                        eprintln!(
                            "cfp-mc: {d}/{total} runs ({:.1} %), {rate:.0} runs/s",
                            100.0 * d as f64 / total.max(1) as f64
                        );
                    }
                }
            }
        })
    };
    let out = work();
    stop.store(true, Ordering::Relaxed);
    let _ = ticker.join();
    out
}

/// Run `study` with `opts`: parts, traces, summary and manifest in `opts.out_dir`.
pub fn run_study(study: &Study, opts: &RunOptions) -> Result<RunReport, RunError> {
    let start = Instant::now();
    let dir = &opts.out_dir;
    let manifest_path = dir.join("manifest.json");
    if manifest_path.exists() && !opts.force {
        return Err(RunError::Exists { path: dir.display().to_string() });
    }
    if let Some(n) = opts.lanes.filter(|n| ![1, 2, 4, 8, 16].contains(n)) {
        return Err(RunError::Options(format!("--lanes {n}: use 1, 2, 4, 8 or 16")));
    }
    if let Some(&id) = study.output.trace_runs.iter().find(|&&id| id >= study.total_runs()) {
        return Err(RunError::Options(format!(
            "[output] trace_runs names run {id}, but the study has runs 0..{} (was --runs lowered?)",
            study.total_runs()
        )));
    }
    let sampler = Sampler::new(study).map_err(|source| RunError::Design { run_id: 0, source })?;
    let lanes = match opts.lanes {
        Some(n) => n,
        None => {
            let first = sampler.prepare(0, true).map_err(|source| RunError::Design { run_id: 0, source })?;
            preferred_lanes(first.model.disk.tones.len(), !first.model.disk.bumps.is_empty())
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Options(format!("cannot start worker threads: {e}")))?;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    if opts.force {
        for entry in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
            let name = entry.file_name().to_string_lossy().to_string();
            if name.starts_with("part-") || name == "summary.json" {
                std::fs::remove_file(entry.path()).map_err(io_err(&entry.path()))?;
            } else if name == "_traces" {
                std::fs::remove_dir_all(entry.path()).map_err(io_err(&entry.path()))?;
            }
        }
    }
    let total = study.total_runs();
    let input_names: Vec<String> = study.input_columns().iter().map(|k| k.name()).collect();
    let schema = run_schema(&input_names, study.open_loop_baseline);
    let meta = file_metadata(study);
    let mut points: Vec<PointAccumulator> = vec![PointAccumulator::default(); study.points() as usize];
    let mut parts = Vec::new();
    let manifest = |parts: &Vec<serde_json::Value>, complete: bool| {
        json!({
            "engine": "cfp-mc",
            "engine_version": ENGINE_VERSION,
            "study": study.name,
            "spec_hash": study.hash(),
            "spec": study.text,
            "seed": study.seed,
            "points": study.points(),
            "runs_per_point": study.runs,
            "runs_total": total,
            "part_runs": opts.part_runs,
            "lanes": lanes,
            "columns": input_names,
            "parts": parts,
            "complete": complete,
        })
    };
    write_json(&manifest_path, &manifest(&parts, false))?;
    let done = Arc::new(AtomicU64::new(0));
    let result: Result<(), RunError> = with_progress(total, opts.progress, done.clone(), || {
        pool.install(|| {
            let part_runs = opts.part_runs.max(1);
            let mut first = 0u64;
            while first < total {
                let last = (first + part_runs).min(total);
                let ids: Vec<u64> = (first..last).collect();
                let rows = simulate_ids_dyn(&sampler, &ids, lanes, &done)?;
                let index = first / part_runs;
                let name = format!("part-{index:05}.parquet");
                let path = dir.join(&name);
                let batch = rows_to_batch(&schema, &rows, &path.display().to_string())?;
                write_parquet_atomic(&path, &schema, &[batch], &meta)?;
                for r in &rows {
                    points[r.point as usize].add(r);
                }
                parts.push(json!({"file": name, "first_run": first, "runs": last - first}));
                write_json(&manifest_path, &manifest(&parts, false))?;
                first = last;
            }
            Ok(())
        })
    });
    result?;
    write_traces(study, &sampler, dir, &meta)?;
    let summary = Summary {
        study: study.name.clone(),
        spec_hash: study.hash(),
        runs: total,
        points: points
            .into_iter()
            .enumerate()
            .map(|(p, acc)| {
                let sweep = study.point_values(p as u64).into_iter().map(|(k, v)| (k.name(), v)).collect();
                acc.finish(p as u64, sweep)
            })
            .collect(),
    };
    write_json(&dir.join("summary.json"), &serde_json::to_value(&summary).expect("serialisable"))?;
    write_json(&manifest_path, &manifest(&parts, true))?;
    let simulated = total * if study.open_loop_baseline { 2 } else { 1 };
    Ok(RunReport {
        summary,
        seconds: start.elapsed().as_secs_f64(),
        simulated_runs: simulated,
        lane_steps: simulated * study.steps(),
        out_dir: dir.clone(),
        lanes,
    })
}

/// The `[output] trace_runs` time series, decimated, to `_traces/traces.parquet`.
fn write_traces(study: &Study, sampler: &Sampler, dir: &Path, meta: &[(String, String)]) -> Result<(), RunError> {
    if study.output.trace_runs.is_empty() {
        return Ok(());
    }
    let mut table = TraceTable::default();
    let num = study.numerics();
    let every = study.output.trace_decimate.max(1) as usize;
    for &id in &study.output.trace_runs {
        let mut run = sampler.prepare(id, true).map_err(|source| RunError::Design { run_id: id, source })?;
        let mut i = 0usize;
        let mut rec = |r: &crate::integrate::TraceRow| {
            if i.is_multiple_of(every) {
                table.run_id.push(id as i64);
                table.rows.push(*r);
            }
            i += 1;
        };
        simulate_prepared(&mut run, &num, Some(&mut rec));
    }
    // A subfolder that `read_parquet('<dir>/*.parquet')` (DuckDB) and
    // `pandas.read_parquet('<dir>')` (pyarrow skips `_` names) leave out.
    let tdir = dir.join("_traces");
    std::fs::create_dir_all(&tdir).map_err(io_err(&tdir))?;
    let path = tdir.join("traces.parquet");
    let batch = table.to_batch(&path.display().to_string())?;
    write_parquet_atomic(&path, &trace_schema(), &[batch], meta)?;
    Ok(())
}
