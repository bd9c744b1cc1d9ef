//! Executing a study: runs grouped into lane batches, rayon over batches,
//! results collected in run-id order and streamed into Parquet parts (one part
//! per fixed block of runs, so memory stays bounded and a killed study can be
//! resumed part by part), then `summary.json` and `manifest.json`. A shard
//! (`--shard I/N`) runs every N-th part; [`summarize`] merges the shards.

mod summarize;

pub use summarize::{summarize, SummarizeReport};

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::control::DesignError;
use crate::integrate::lanes::{lanes_for, simulate_lanes, Lane};
use crate::integrate::{simulate_prepared, Numerics};
use crate::output::layout::shard_manifest_path;
use crate::output::parquet::{rows_to_batch, run_schema, trace_schema};
use crate::output::readback::check_part;
use crate::output::summary::PointAccumulator;
use crate::output::{
    write_parquet_atomic, Manifest, ManifestError, OutputError, PartEntry, PartPlan, RowDigest, RunRow, Shard, Summary,
    TraceTable,
};
use crate::stats::RunStats;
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
    /// Replace an existing study folder (or this shard's parts).
    pub force: bool,
    /// Complete an interrupted study: keep the parts that are intact and
    /// belong to the same spec, seed and engine version; redo the rest.
    pub resume: bool,
    /// Run only this slice of the parts.
    pub shard: Option<Shard>,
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
            resume: false,
            shard: None,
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
    #[error("{path} already holds this study ({manifest}); pass --resume to complete it or --force to replace it")]
    Exists {
        /// The folder.
        path: String,
        /// The manifest found.
        manifest: String,
    },
    /// `--resume` found a manifest of a different study.
    #[error(
        "cannot resume {path}: it was written by a different study or engine ({what}); pass --force to replace it"
    )]
    Mismatch {
        /// The manifest.
        path: String,
        /// What differs.
        what: String,
    },
    /// The output folder cannot be created.
    #[error("cannot create the output folder {path}")]
    OutDir {
        /// The folder.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A manifest could not be read.
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    /// `summarize` found parts that do not make up the study.
    #[error("{0}")]
    Folder(String),
    /// `summarize` was pointed at a folder that holds no study.
    #[error("{0}")]
    NoStudy(String),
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
    /// The shard run, if any (the summary then covers its runs only).
    pub shard: Option<Shard>,
    /// Parts found intact and kept by `--resume`.
    pub kept_parts: u64,
    /// Parts `--resume` found unusable and redid, with the reason.
    pub redone_parts: Vec<String>,
}

/// The batched kernel on up to `lanes` prepared runs (`lanes` ∈ {1, 2, 4, 8, 16},
/// checked by [`run_study`]); statistics in run order.
pub fn simulate_batch(runs: &mut [PreparedRun], lanes: usize, num: &Numerics) -> Vec<RunStats> {
    let mut l: Vec<Lane> = runs.iter_mut().map(|r| Lane { model: &r.model, noise: &mut r.noise }).collect();
    match lanes {
        1 => simulate_lanes::<1>(&mut l, num),
        2 => simulate_lanes::<2>(&mut l, num),
        4 => simulate_lanes::<4>(&mut l, num),
        8 => simulate_lanes::<8>(&mut l, num),
        16 => simulate_lanes::<16>(&mut l, num),
        n => panic!("lane width {n}: use 1, 2, 4, 8 or 16"),
    }
}

/// Simulate runs `ids` of `sampler` in batches of `lanes`, in parallel; rows in id order.
fn simulate_ids(sampler: &Sampler, ids: &[u64], lanes: usize, done: &AtomicU64) -> Result<Vec<RunRow>, RunError> {
    let st = sampler.study();
    let num = st.numerics();
    let batches: Vec<Result<Vec<RunRow>, RunError>> = ids
        .par_chunks(lanes)
        .map(|chunk| {
            let prep = || -> Result<Vec<PreparedRun>, RunError> {
                chunk
                    .iter()
                    .map(|&id| sampler.prepare(id, true).map_err(|source| RunError::Design { run_id: id, source }))
                    .collect()
            };
            let run = |runs: &mut Vec<PreparedRun>| simulate_batch(runs, lanes, &num);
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

/// Key-value metadata of every Parquet file of `study`: the spec, its hash,
/// the engine version, and the seed and runs per point in effect.
pub fn file_metadata(study: &Study) -> Vec<(String, String)> {
    vec![
        ("cfp_mc.spec".into(), study.text.clone()),
        ("cfp_mc.spec_hash".into(), study.hash()),
        ("cfp_mc.engine_version".into(), ENGINE_VERSION.into()),
        ("cfp_mc.study".into(), study.name.clone()),
        ("cfp_mc.seed".into(), study.seed.to_string()),
        ("cfp_mc.runs_per_point".into(), study.runs.to_string()),
    ]
}

/// The manifest of `study` run with `plan` and `lanes`, listing `parts`.
fn manifest_of(study: &Study, plan: &PartPlan, lanes: usize, parts: &[PartEntry], complete: bool) -> Manifest {
    Manifest {
        engine: "cfp-mc".into(),
        engine_version: ENGINE_VERSION.into(),
        study: study.name.clone(),
        spec_hash: study.hash(),
        spec: study.text.clone(),
        seed: study.seed,
        points: study.points(),
        runs_per_point: study.runs,
        runs_total: study.total_runs(),
        part_runs: plan.part_runs,
        lanes,
        columns: study.input_columns().iter().map(|k| k.name()).collect(),
        shard: plan.shard.map(|s| s.to_string()),
        parts: parts.to_vec(),
        complete,
    }
}

/// The per-point summary of `points` accumulated for `study`.
fn summary_of(study: &Study, points: Vec<PointAccumulator>) -> Summary {
    Summary {
        study: study.name.clone(),
        spec_hash: study.hash(),
        runs: points.iter().map(|p| p.runs()).sum(),
        points: points
            .into_iter()
            .enumerate()
            .map(|(p, acc)| {
                let sweep = study.point_values(p as u64).into_iter().map(|(k, v)| (k.name(), v)).collect();
                acc.finish(p as u64, sweep)
            })
            .collect(),
        sensitivity: Vec::new(),
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Output(OutputError::Io { path: path.display().to_string(), source })
}

fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), RunError> {
    let text = serde_json::to_string_pretty(value).expect("JSON of plain data") + "\n";
    Ok(crate::output::manifest::write_atomic(path, text.as_bytes())?)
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

/// Run `study` with `opts`: parts, traces, summary and manifest in
/// `opts.out_dir` (a shard writes its parts and `_shards/shard-I-of-N.json`;
/// `summarize` writes the study's summary once all shards are done). Nothing
/// is created before the options and the folder's state are checked.
pub fn run_study(study: &Study, opts: &RunOptions) -> Result<RunReport, RunError> {
    let start = Instant::now();
    let dir = &opts.out_dir;
    if let Some(n) = opts.lanes.filter(|n| ![1, 2, 4, 8, 16].contains(n)) {
        return Err(RunError::Options(format!("--lanes {n}: use 1, 2, 4, 8 or 16")));
    }
    if opts.resume && opts.force {
        return Err(RunError::Options("--resume keeps parts and --force replaces them: pass one".into()));
    }
    if let Some(&id) = study.output.trace_runs.iter().find(|&&id| id >= study.total_runs()) {
        return Err(RunError::Options(format!(
            "[output] trace_runs names run {id}, but the study has runs 0..{} (was --runs lowered?)",
            study.total_runs()
        )));
    }
    let total = study.total_runs();
    let mut plan = PartPlan::new(total, opts.part_runs, opts.shard);
    let manifest_path = plan.manifest_path(dir);
    if manifest_path.exists() {
        if opts.resume {
            let found = Manifest::read(&manifest_path)?;
            if let Some(what) = manifest_of(study, &plan, 0, &[], false).identity_mismatch(&found) {
                return Err(RunError::Mismatch { path: manifest_path.display().to_string(), what });
            }
            // The parts already written fix the layout.
            plan.part_runs = found.part_runs.max(1);
        } else if !opts.force {
            return Err(RunError::Exists {
                path: dir.display().to_string(),
                manifest: manifest_path.display().to_string(),
            });
        }
    }
    let sampler = Sampler::new(study).map_err(|source| RunError::Design { run_id: 0, source })?;
    let lanes = match opts.lanes {
        Some(n) => n,
        None => {
            let first = sampler.prepare(0, true).map_err(|source| RunError::Design { run_id: 0, source })?;
            lanes_for(&first.model)
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Options(format!("cannot start worker threads: {e}")))?;
    let out_dir_err = |source| RunError::OutDir { path: dir.display().to_string(), source };
    std::fs::create_dir_all(dir).map_err(out_dir_err)?;
    if let Some(s) = plan.shard {
        let shards = shard_manifest_path(dir, s);
        std::fs::create_dir_all(shards.parent().expect("in _shards")).map_err(out_dir_err)?;
    }
    let owned = plan.owned();
    if opts.force {
        // A whole study replaces everything it writes; a shard only its own parts.
        let whole = plan.shard.is_none();
        for entry in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
            let name = entry.file_name().to_string_lossy().to_string();
            let mine = if whole {
                name.starts_with("part-") || name == "summary.json"
            } else {
                owned.iter().any(|p| p.file_name() == name)
            };
            if mine {
                std::fs::remove_file(entry.path()).map_err(io_err(&entry.path()))?;
            } else if whole && name == "_traces" {
                std::fs::remove_dir_all(entry.path()).map_err(io_err(&entry.path()))?;
            }
        }
    }
    let input_names: Vec<String> = study.input_columns().iter().map(|k| k.name()).collect();
    let schema = run_schema(&input_names, study.open_loop_baseline);
    let meta = file_metadata(study);
    let hash = study.hash();
    let mut points: Vec<PointAccumulator> = vec![PointAccumulator::default(); study.points() as usize];
    let mut parts: Vec<PartEntry> = Vec::new();
    let (mut kept, mut kept_runs, mut redone) = (0u64, 0u64, Vec::new());
    manifest_of(study, &plan, lanes, &parts, false).write(&manifest_path)?;
    let owned_runs: u64 = owned.iter().map(|p| p.runs()).sum();
    let done = Arc::new(AtomicU64::new(0));
    let result: Result<(), RunError> = with_progress(owned_runs, opts.progress, done.clone(), || {
        pool.install(|| {
            for part in &owned {
                let path = dir.join(part.file_name());
                let entry = PartEntry { file: part.file_name(), first_run: part.first, runs: part.runs() };
                if opts.resume && path.exists() {
                    match check_part(&path, &hash, part.first, part.end) {
                        Ok(digests) => {
                            for d in &digests {
                                points[d.point as usize].add(d);
                            }
                            kept += 1;
                            kept_runs += part.runs();
                            done.fetch_add(part.runs(), Ordering::Relaxed);
                            parts.push(entry);
                            manifest_of(study, &plan, lanes, &parts, false).write(&manifest_path)?;
                            continue;
                        }
                        Err(bad) => redone.push(bad.to_string()),
                    }
                }
                let ids: Vec<u64> = (part.first..part.end).collect();
                let rows = simulate_ids(&sampler, &ids, lanes, &done)?;
                let batch = rows_to_batch(&schema, &rows, &path.display().to_string())?;
                write_parquet_atomic(&path, &schema, &[batch], &meta)?;
                for r in &rows {
                    points[r.point as usize].add(&RowDigest::from(r));
                }
                parts.push(entry);
                manifest_of(study, &plan, lanes, &parts, false).write(&manifest_path)?;
            }
            Ok(())
        })
    });
    result?;
    // Traces belong to the whole study: written by it, or by shard 1.
    if plan.shard.is_none_or(|s| s.index == 1) {
        write_traces(study, &sampler, dir, &meta)?;
    }
    let mut summary = summary_of(study, points);
    if plan.shard.is_none() {
        summary.sensitivity = crate::output::sensitivity::from_parts(dir, &study.varied_columns())
            .map_err(|e| RunError::Folder(e.to_string()))?;
        write_json(&dir.join("summary.json"), &serde_json::to_value(&summary).expect("serialisable"))?;
    }
    manifest_of(study, &plan, lanes, &parts, true).write(&manifest_path)?;
    let simulated = (owned_runs - kept_runs) * if study.open_loop_baseline { 2 } else { 1 };
    Ok(RunReport {
        summary,
        seconds: start.elapsed().as_secs_f64(),
        simulated_runs: simulated,
        lane_steps: simulated * study.steps(),
        out_dir: dir.clone(),
        lanes,
        shard: plan.shard,
        kept_parts: kept,
        redone_parts: redone,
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
