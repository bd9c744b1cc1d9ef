//! Executing a study: runs grouped into lane batches, rayon over batches,
//! results collected in run-id order and streamed into Parquet parts (one part
//! per fixed block of runs, so memory stays bounded and a killed study can be
//! resumed part by part), then `summary.json` and `manifest.json`. A shard
//! (`--shard I/N`) runs every N-th part; [`summarize`] merges the shards.
//!
//! [`run_study`] reads as its four steps: open the folder (`open_folder`),
//! run or keep each part (`run_parts`), write the traces, and finish the
//! summary and manifest.

mod batch;
pub mod folder;
mod open;
mod progress;
mod rare;
mod record;
mod summarize;

pub use batch::{prepare, refill_batch, simulate_ids, simulate_runs, trace_prepared, trace_run, TracedRun};
pub use progress::Progress;
pub use rare::draw_index;
pub use record::file_metadata;
pub use summarize::{summarize, SummarizeReport};

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

use crate::analysis::summary::PointAccumulator;
use crate::analysis::Summary;
use crate::control::DesignError;
use crate::integrate::lanes::{lanes_for, LaneWidth};
use crate::rare::{rel_half_width, HistoryPoint, Stop};
use crate::store::parquet::{rows_to_batch, run_schema, trace_schema, Extra, InputColumn};
use crate::store::readback::{check_part, PartIdentity};
use crate::store::write_parquet_atomic;
use crate::store::ManifestError;
use crate::store::OutputError;
use crate::store::PartEntry;
use crate::store::PartPlan;
use crate::store::PartSpec;
use crate::store::RowDigest;
use crate::store::Shard;
use crate::store::StudyFolder;
use crate::store::TraceTable;
use crate::study::keys::Key;
use crate::study::{Sampler, Study};
use open::open_folder;
use progress::with_progress;
use record::{explain, io_err, manifest_of, summary_of, write_json};

/// The engine version written into outputs.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit the engine was built from (`unknown` outside a checkout).
pub const GIT_COMMIT: &str = env!("CFP_MC_GIT_COMMIT");

/// The CPU vector features the engine was built for (`avx2,fma,avx512f,…`).
pub const TARGET_FEATURES: &str = env!("CFP_MC_TARGET_FEATURES");

/// What a run does with a study already in its folder.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Existing {
    /// Refuse it, naming `--resume` and `--force` (the default).
    #[default]
    Refuse,
    /// Complete an interrupted study (`--resume`): keep the parts that are
    /// intact and belong to the same spec, seed and engine version; redo
    /// the rest.
    Resume,
    /// Replace the study folder, or this shard's parts (`--force`).
    Replace,
}

/// How to run a study.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Worker threads; `None` = all cores.
    pub threads: Option<usize>,
    /// Lane width of the batched kernel; `None` = the
    /// [`crate::integrate::lanes::preferred_lanes`] for the study's disk.
    /// Results do not depend on it.
    pub lanes: Option<LaneWidth>,
    /// Runs per Parquet part (and row group).
    pub part_runs: u64,
    /// Progress display.
    pub progress: Progress,
    /// What to do with a study already in the folder.
    pub existing: Existing,
    /// Run only this slice of the parts.
    pub shard: Option<Shard>,
}

impl RunOptions {
    /// Defaults for `study`: `results/<name>`, all cores, automatic lanes, 16384 runs per part.
    pub fn for_study(study: &Study) -> Self {
        RunOptions {
            out_dir: study.out_dir(),
            threads: None,
            lanes: None,
            part_runs: 16384,
            progress: Progress::Auto,
            existing: Existing::Refuse,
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
    /// The folder holds a different study (or one of another engine).
    #[error("{path} holds a different study or one written by another engine ({what}); choose another --out, or pass --force to replace it")]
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
    /// The output folder is not one to write into.
    #[error("refusing to write into {path}: {why}")]
    UnsafeDir {
        /// The folder.
        path: String,
        /// Why.
        why: String,
    },
    /// Another process writes the folder.
    #[error("{path} is being written by {holder}; wait for it to finish (or stop it) and try again")]
    Busy {
        /// The folder.
        path: String,
        /// Who holds the lock.
        holder: String,
    },
    /// The folder holds files but no cfp-mc study.
    #[error(
        "{path} holds files cfp-mc did not write (no manifest.json); cfp-mc writes only into an empty or new \
         folder, or its own study folder: choose another --out"
    )]
    NotOurs {
        /// The folder.
        path: String,
    },
    /// A file in `parts/` that cfp-mc did not write.
    #[error("{path} was not written by cfp-mc; remove it (nothing but parts lives in parts/)")]
    Foreign {
        /// The file.
        path: String,
    },
    /// Parts that do not belong to the study's layout.
    #[error(
        "{path} holds parts that do not belong to this study's layout ({} runs per part): {}; \
         pass --force to replace the folder",
        part_runs,
        parts.join(", ")
    )]
    Stray {
        /// The parts folder.
        path: String,
        /// The stray part files.
        parts: Vec<String>,
        /// The plan's runs per part.
        part_runs: u64,
    },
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
    pub lanes: LaneWidth,
    /// The shard run, if any (the summary then covers its runs only).
    pub shard: Option<Shard>,
    /// Parts found intact and kept by `--resume`.
    pub kept_parts: u64,
    /// Parts `--resume` found unusable and redid, with the reason.
    pub redone_parts: Vec<String>,
}

/// Run `study` with `opts`: parts, traces, summary and manifest in
/// `opts.out_dir` (a shard writes its parts and `_shards/shard-I-of-N.json`;
/// `summarize` writes the study's summary once all shards are done). Nothing
/// is created before the options and the folder's state are checked.
pub fn run_study(study: &Study, opts: &RunOptions) -> Result<RunReport, RunError> {
    let start = Instant::now();
    let folder = StudyFolder::new(&opts.out_dir);
    if let Some(m) = study.missing_trace_run() {
        return Err(RunError::Options(m));
    }
    if let (Some(s), true) = (opts.shard, study.is_rare() || study.estimation().target_rel_ci.is_some()) {
        return Err(RunError::Options(format!(
            "--shard {s}: {} decides what to run from what it has seen, so its runs cannot be split into shards; \
             run it whole (it needs far fewer runs than plain Monte Carlo)",
            if study.is_rare() {
                format!("method = \"{}\"", study.estimation().method.name())
            } else {
                "target_rel_ci".to_string()
            }
        )));
    }
    let sampler = Sampler::new(study).map_err(|source| RunError::Design { run_id: 0, source })?;
    let lanes = match opts.lanes {
        Some(w) => w,
        None => lanes_for(&prepare(&sampler, 0, true)?.model),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Options(format!("cannot start worker threads: {e}")))?;
    let (plan, _lock, vouched) = open_folder(study, opts, &folder, lanes)?;
    let owned = plan.owned();
    let owned_runs: u64 = owned.iter().map(|p| p.runs()).sum();
    let done = Arc::new(AtomicU64::new(0));
    let ctx = PartsRun {
        study,
        sampler: &sampler,
        folder: &folder,
        plan: &plan,
        lanes,
        resume: opts.existing == Existing::Resume,
        vouched: &vouched,
    };
    let (summary, parts) = if study.is_rare() {
        let (summary, ls) =
            with_progress(owned_runs, opts.progress, done.clone(), || pool.install(|| rare::run(&ctx, &done)))?;
        let (kept, kept_runs, redone) = ls.kept;
        let parts = PartsDone {
            points: Vec::new(),
            stopped: Stop::Complete,
            history: Vec::new(),
            entries: ls.entries,
            kept,
            kept_runs,
            redone,
        };
        write_json(&folder.summary(), &serde_json::to_value(&summary).expect("serialisable"))?;
        (summary, parts)
    } else {
        let mut parts =
            with_progress(owned_runs, opts.progress, done.clone(), || pool.install(|| run_parts(&ctx, &owned, &done)))?;
        // Traces belong to the whole study: written by it, or by shard 1.
        if plan.shard.is_none_or(|s| s.index == 1) {
            write_traces(study, &sampler, &folder)?;
        }
        let mut summary = summary_of(study, std::mem::take(&mut parts.points));
        summary.stopped_because = parts.stopped;
        // The history of a plain study depends on its part size, so only a
        // study that stops by it (never sharded) records it.
        if let (Some(e), Some(_)) = (summary.estimator.as_mut(), study.estimation().target_rel_ci) {
            e.history = std::mem::take(&mut parts.history);
        }
        if plan.shard.is_none() {
            explain(&mut summary, study, &folder)?;
            write_json(&folder.summary(), &serde_json::to_value(&summary).expect("serialisable"))?;
        }
        (summary, parts)
    };
    manifest_of(study, &plan, lanes.lanes(), &parts.entries, true).write(&plan.manifest_path(&folder))?;
    let ran = parts.entries.iter().map(|e| e.runs).sum::<u64>() - parts.kept_runs;
    let simulated = ran * if study.open_loop_baseline() { 2 } else { 1 };
    Ok(RunReport {
        summary,
        seconds: start.elapsed().as_secs_f64(),
        simulated_runs: simulated,
        lane_steps: simulated * study.steps(),
        out_dir: opts.out_dir.clone(),
        lanes,
        shard: plan.shard,
        kept_parts: parts.kept,
        redone_parts: parts.redone,
    })
}

/// How a study's parts are written: input columns, schema and file metadata.
struct PartFormat {
    inputs: Vec<InputColumn>,
    schema: arrow_schema::SchemaRef,
    meta: Vec<(String, String)>,
}

impl PartFormat {
    fn new(study: &Study) -> Self {
        let inputs: Vec<InputColumn> = study
            .input_columns()
            .iter()
            .map(|k| InputColumn {
                name: k.name(),
                words: match k {
                    Key::Word(w) => Some(w.words()),
                    _ => None,
                },
            })
            .collect();
        let rare = study.is_rare().then(|| study.varied_columns());
        let extra = match (&rare, study.sobol()) {
            (Some(keys), _) => Extra::Rare(keys),
            (None, Some(_)) => Extra::Sobol,
            (None, None) => Extra::None,
        };
        let schema = run_schema(&inputs, study.open_loop_baseline(), extra);
        PartFormat { inputs, schema, meta: file_metadata(study) }
    }

    /// What a part of `study` must be (`digest`: as its manifest recorded it).
    fn identity(&self, study: &Study, digest: Option<String>) -> PartIdentity {
        PartIdentity {
            spec_hash: study.hash(),
            seed: study.seed(),
            runs_per_point: study.runs(),
            engine_version: ENGINE_VERSION.to_string(),
            digest,
        }
    }
}

/// What [`run_parts`] needs beside the parts.
struct PartsRun<'a> {
    study: &'a Study,
    sampler: &'a Sampler<'a>,
    folder: &'a StudyFolder,
    plan: &'a PartPlan,
    lanes: LaneWidth,
    resume: bool,
    /// The parts the study's manifest listed before this run, with digests.
    vouched: &'a [PartEntry],
}

impl PartsRun<'_> {
    /// With `--resume`, the part at `path` that `entry` describes, kept when
    /// the manifest vouches for it bit for bit: `Some(Ok)` with its rows'
    /// digests and its file digest, `Some(Err)` with why it must be redone,
    /// `None` when there is nothing to keep.
    fn kept(
        &self,
        format: &PartFormat,
        path: &std::path::Path,
        entry: &PartEntry,
    ) -> Option<Result<(Vec<RowDigest>, String), String>> {
        if !self.resume || !path.exists() {
            return None;
        }
        let Some(v) = self.vouched.iter().find(|e| e.file == entry.file && !e.digest.is_empty()) else {
            return Some(Err(format!(
                "{}: not listed with a digest in the manifest (written as the run was stopped?)",
                path.display()
            )));
        };
        let identity = format.identity(self.study, Some(v.digest.clone()));
        Some(
            check_part(path, &identity, entry.first_run, entry.first_run + entry.runs)
                .map(|digests| (digests, v.digest.clone()))
                .map_err(|bad| bad.to_string()),
        )
    }
}

/// What [`run_parts`] did.
struct PartsDone {
    points: Vec<PointAccumulator>,
    /// Why the parts stopped (before the last only with `target_rel_ci`).
    stopped: Stop,
    /// The failure estimate after each part.
    history: Vec<HistoryPoint>,
    entries: Vec<PartEntry>,
    kept: u64,
    kept_runs: u64,
    redone: Vec<String>,
}

/// Run (or, resuming, keep when intact) each of `owned` in order, writing
/// each part and then the manifest that lists it.
fn run_parts(cx: &PartsRun, owned: &[PartSpec], done: &AtomicU64) -> Result<PartsDone, RunError> {
    let study = cx.study;
    let format = PartFormat::new(study);
    let (inputs, schema, meta) = (&format.inputs, &format.schema, &format.meta);
    let manifest_path = cx.plan.manifest_path(cx.folder);
    let mut out = PartsDone {
        points: vec![PointAccumulator::new(crate::analysis::settling::Settling::of(study)); study.points() as usize],
        stopped: if study.estimation().target_rel_ci.is_some() { Stop::Runs } else { Stop::Complete },
        history: Vec::new(),
        entries: Vec::new(),
        kept: 0,
        kept_runs: 0,
        redone: Vec::new(),
    };
    for part in owned {
        // `target_rel_ci`: stop at the first part boundary where the interval
        // is tight enough (the same boundary on any thread count or resume).
        if target_met(study, &out.history) {
            break;
        }
        let path = cx.folder.part(part.index);
        let mut entry =
            PartEntry { file: part.file_name(), first_run: part.first, runs: part.runs(), digest: String::new() };
        match cx.kept(&format, &path, &entry) {
            Some(Ok((digests, digest))) => {
                entry.digest = digest;
                for d in &digests {
                    out.points[d.point as usize].add(d);
                }
                out.kept += 1;
                out.kept_runs += part.runs();
                out.history.push(progress_of(&out.points));
                done.fetch_add(part.runs(), Ordering::Relaxed);
                out.entries.push(entry);
                manifest_of(study, cx.plan, cx.lanes.lanes(), &out.entries, false).write(&manifest_path)?;
                continue;
            }
            Some(Err(bad)) => out.redone.push(bad),
            None => {}
        }
        let ids: Vec<u64> = (part.first..part.end).collect();
        let rows = simulate_ids(cx.sampler, &ids, cx.lanes, done)?;
        let batch = rows_to_batch(schema, inputs, &rows, &path.display().to_string())?;
        write_parquet_atomic(&path, cx.folder.root(), schema, &[batch], meta)?;
        entry.digest = crate::store::file_digest(&path).map_err(io_err(&path))?;
        for r in &rows {
            out.points[r.id.point as usize].add(&RowDigest::from(r));
        }
        out.history.push(progress_of(&out.points));
        out.entries.push(entry);
        manifest_of(study, cx.plan, cx.lanes.lanes(), &out.entries, false).write(&manifest_path)?;
    }
    if target_met(study, &out.history) {
        out.stopped = Stop::TargetRelCi;
    }
    Ok(out)
}

/// Whether the last estimate of `history` meets the study's `target_rel_ci`.
fn target_met(study: &Study, history: &[HistoryPoint]) -> bool {
    let (Some(t), Some(last)) = (study.estimation().target_rel_ci, history.last()) else { return false };
    rel_half_width(last.probability, last.ci95) <= t
}

/// The plain Monte Carlo failure estimate of `points` as a history point.
fn progress_of(points: &[PointAccumulator]) -> HistoryPoint {
    let (probability, ci95, _) = record::mc_estimate(points);
    HistoryPoint { evaluations: points.iter().map(|p| p.runs()).sum(), probability, ci95 }
}

/// The `[output] trace_runs` time series, decimated, to `_traces/traces.parquet`,
/// from the lane kernel (so each trace's statistics are its row's).
fn write_traces(study: &Study, sampler: &Sampler, folder: &StudyFolder) -> Result<(), RunError> {
    if study.output().trace_runs.is_empty() {
        return Ok(());
    }
    let mut table = TraceTable::default();
    for &id in &study.output().trace_runs {
        let traced = trace_run(sampler, id, true, study.output().trace_decimate)?;
        table.run_id.extend(std::iter::repeat_n(id as i64, traced.rows.len()));
        table.rows.extend(traced.rows);
    }
    folder::own_subdir(&folder.traces_dir())?;
    let path = folder.traces();
    let batch = table.to_batch(&path.display().to_string())?;
    write_parquet_atomic(&path, folder.root(), &trace_schema(), &[batch], &file_metadata(study))?;
    Ok(())
}
