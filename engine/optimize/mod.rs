//! `cfp-mc optimize`: which design to build. A study with an `[optimize]`
//! section names design keys with bounds, an objective, constraints and a
//! budget; the search tries candidate designs on the same sliders (common
//! random numbers: candidate `c`'s run `r` draws what every candidate's run
//! `r` draws), picks the best feasible one, and re-runs it and the start on
//! fresh draws so that the answer is not the search's luck (docs/guide.md
//! "Which design to build").
//!
//! The output folder:
//! - `candidates/cNNNN/`: every candidate's study folder (its rows);
//! - `candidates.parquet`: one row per candidate ([`record`]);
//! - `start/` and `best/`: the study file as written and the chosen design,
//!   on the fresh replicate (seed [`fresh_seed`]);
//! - `optimize.json`: the answer ([`OptimizeJson`]); `report/index.html`.
//!
//! A kill loses at most the candidate being run: `--resume` replays the
//! search, which is deterministic, and keeps every candidate folder that
//! is complete ([`crate::runner::Existing::Resume`]).

pub mod candidate;
pub mod record;
pub mod report;
pub mod search;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::runner::{Existing, RunError};
use crate::store::OutputError;
use crate::study::keys::Key;
use crate::study::optimize::Optimize;
use crate::study::{Overrides, Study, StudyError};
use candidate::{evaluate, paired, Estimate, Evaluation};
use search::{minimise, Problem, Stopped, Trial};

/// Why an optimization could not be run.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// The study has no `[optimize]` section.
    #[error("{path} has no [optimize] section: add one (docs/guide.md \"Which design to build\"), or run it with `cfp-mc run`")]
    NoSection {
        /// The study file.
        path: String,
    },
    /// The start design is not a valid study.
    #[error("the start design cannot be run: {0}")]
    Start(String),
    /// The folder holds an optimization already, or something else.
    #[error("{path} {what}")]
    Folder {
        /// The folder.
        path: String,
        /// What is wrong and what to do.
        what: String,
    },
    /// The folder could not be locked: another search (or study) writes it.
    #[error(transparent)]
    Lock(RunError),
    /// A candidate's study could not be run.
    #[error("candidate {candidate}")]
    Run {
        /// The candidate's label (`c0007`, `start`, `best`).
        candidate: String,
        /// The cause.
        #[source]
        source: RunError,
    },
    /// A study file or override.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Draw(#[from] crate::report::chart::DrawError),
}

/// How to run an optimization.
#[derive(Clone, Debug)]
pub struct OptimizeOptions {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Worker threads (`None`: all cores); the candidates do not depend on it.
    pub threads: Option<usize>,
    /// Refuse, resume or replace an optimization in the folder.
    pub existing: Existing,
    /// A line per candidate on stderr.
    pub verbose: bool,
}

/// The seed of the fresh replicate: the study's seed moved by a fixed odd
/// constant (the golden-ratio increment of SplitMix64), so its draws are
/// independent of the search's.
pub fn fresh_seed(seed: u64) -> u64 {
    seed.wrapping_add(0x9e37_79b9_7f4a_7c15)
}

/// "observer_kappa is at its upper bound 10: the box, not the physics, limits
/// the answer; widen it to see past it" for each key of `design` within
/// [`search::RESOLUTION`] of its range from a bound.
fn on_bounds(opt: &Optimize, design: &[(Key, f64)]) -> Vec<String> {
    opt.keys
        .iter()
        .filter_map(|b| {
            let v = design.iter().find(|(k, _)| *k == b.key)?.1;
            let tol = search::RESOLUTION * (b.hi - b.lo).abs();
            let (side, at) = if (v - b.hi).abs() <= tol {
                ("upper", b.hi)
            } else if (v - b.lo).abs() <= tol {
                ("lower", b.lo)
            } else {
                return None;
            };
            Some(format!(
                "{} is at its {side} bound {}: the box, not the physics, limits the answer; widen it to see past it",
                b.key.name(),
                record::short(b.key, at)
            ))
        })
        .collect()
}

/// A design's keys as `optimize.json` and the tables write them: numbers in
/// file units, words as words.
fn keys_json(design: &[(Key, f64)]) -> BTreeMap<String, serde_json::Value> {
    design
        .iter()
        .map(|&(k, v)| {
            let value = match k {
                Key::Word(w) => serde_json::Value::from(w.word(v)),
                _ => serde_json::Value::from(v),
            };
            (k.name(), value)
        })
        .collect()
}

/// A design's answer in `optimize.json`.
#[derive(Clone, Debug, Serialize)]
pub struct DesignAnswer {
    /// The design keys (and outer choices).
    pub keys: BTreeMap<String, serde_json::Value>,
    /// The objective on the fresh replicate.
    pub objective: f64,
    /// Its 95 % interval.
    pub objective_ci95: [f64; 2],
    /// Whether every constraint holds on the fresh replicate.
    pub feasible: bool,
    /// Each constraint's quantity on the fresh replicate.
    pub constraints: BTreeMap<String, f64>,
    /// The yield on the fresh replicate (NaN with a rare-event method).
    #[serde(rename = "yield")]
    pub yield_: f64,
    /// Its 95 % Wilson interval.
    pub yield_ci95: [f64; 2],
    /// The study folder of the fresh replicate.
    pub folder: String,
    /// The candidate it is (`None` for the start as written).
    pub candidate: Option<u64>,
    /// The objective on the search's draws, where the search chose it.
    pub search_objective: Option<f64>,
}

/// The difference of the objective, best − start, on the same fresh draws.
#[derive(Clone, Debug, Serialize)]
pub struct PairedDifference {
    /// `best - start`.
    pub estimate: f64,
    /// Its 95 % interval (McNemar for the yield, a paired bootstrap for quantiles).
    pub ci95: [f64; 2],
}

/// `optimize.json`.
#[derive(Clone, Debug, Serialize)]
pub struct OptimizeJson {
    /// Study name.
    pub study: String,
    /// Hash of the study file.
    pub spec_hash: String,
    /// Engine version.
    pub engine_version: String,
    /// The objective, as written.
    pub objective: String,
    /// Whether it is maximised (the yield) or minimised.
    pub maximised: bool,
    /// The constraints, as written.
    pub constraints: Vec<String>,
    /// Runs per candidate.
    pub runs_per_candidate: u64,
    /// The budget.
    pub budget_runs: u64,
    /// The search's seed (every candidate's draws).
    pub seed: u64,
    /// The fresh replicate's seed.
    pub fresh_seed: u64,
    /// The study file as written, on the fresh replicate.
    pub start: DesignAnswer,
    /// The chosen design, on the fresh replicate.
    pub best: DesignAnswer,
    /// best − start on the fresh replicate.
    pub paired_difference: PairedDifference,
    /// Candidates run (the start's candidate included).
    pub candidates_run: u64,
    /// Every run, the fresh replicate's included (at most `budget_runs`).
    pub runs_used: u64,
    /// `budget`, `converged` or `indistinct` (the last outer choice's search).
    pub stopped_because: String,
    /// The design keys the chosen design holds at a bound of the box, each
    /// as a sentence: there the box, not the physics, limits the answer.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub on_bounds: Vec<String>,
}

/// What a finished optimization reports.
#[derive(Clone, Debug)]
pub struct OptimizeReport {
    /// `optimize.json`.
    pub answer: OptimizeJson,
    /// Every candidate, in evaluation order.
    pub candidates: Vec<record::CandidateRow>,
    /// Wall time (s).
    pub seconds: f64,
    /// The report page.
    pub report: PathBuf,
}

/// The names optimize writes into its folder; with `--force` these (and only these) are replaced.
const OURS: [&str; 6] = ["candidates", "candidates.parquet", "start", "best", "optimize.json", "report"];

/// Take the optimization folder's lock for the whole search: the folder
/// itself locked exclusively, with this process's pid in `.lock` (the lock
/// of `runner::folder`, so a second search, a `--force`, a `--resume` or a
/// `cfp-mc run` into the same folder is refused, naming the holder, before
/// anything is read or removed). A folder created here and then refused is
/// removed again.
fn lock_folder(dir: &Path) -> Result<crate::runner::folder::FolderLock, OptimizeError> {
    let existed = dir.exists();
    crate::runner::folder::check_out_dir(dir).map_err(OptimizeError::Lock)?;
    std::fs::create_dir_all(dir).map_err(|e| OutputError::Io { path: dir.display().to_string(), source: e })?;
    let folder = crate::store::StudyFolder::new(dir);
    crate::runner::folder::lock(&folder, None).map_err(|e| {
        if !existed {
            let _ = std::fs::remove_file(folder.lock());
            let _ = std::fs::remove_dir(dir);
        }
        OptimizeError::Lock(e)
    })
}

/// Check the output folder: new or empty, or an optimization to resume or replace.
fn open_folder(dir: &Path, existing: Existing) -> Result<(), OptimizeError> {
    let shown = dir.display().to_string();
    let lock = crate::store::folder::LOCK;
    let entries: Vec<String> = match std::fs::read_dir(dir) {
        Ok(it) => it.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n != lock).collect(),
        Err(_) => Vec::new(),
    };
    if entries.is_empty() {
        return Ok(());
    }
    let foreign: Vec<&String> = entries.iter().filter(|e| !OURS.contains(&e.as_str())).collect();
    if !foreign.is_empty() {
        return Err(OptimizeError::Folder {
            path: shown,
            what: format!(
                "holds files optimize did not write ({}); choose another --out",
                foreign.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
            ),
        });
    }
    match existing {
        Existing::Resume => Ok(()),
        Existing::Refuse => Err(OptimizeError::Folder {
            path: shown,
            what: "holds an optimization already; pass --resume to complete it or --force to replace it".into(),
        }),
        Existing::Replace => {
            for name in OURS {
                let p = dir.join(name);
                let gone = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
                if let Err(e) = gone {
                    if e.kind() != std::io::ErrorKind::NotFound {
                        return Err(OutputError::Io { path: p.display().to_string(), source: e }.into());
                    }
                }
            }
            Ok(())
        }
    }
}

/// `--resume` found candidates of another version of the study file: the
/// file was edited since the search began.
fn edited(dir: &Path, path: &str) -> OptimizeError {
    OptimizeError::Folder {
        path: dir.display().to_string(),
        what: format!(
            "holds a search of another version of {path}: the file was edited since the search began, and \
             --resume completes only the search it began; run it again with --force, or into another --out"
        ),
    }
}

/// The design of unit-box point `unit` with the outer `choice`.
fn design_of(opt: &Optimize, unit: &[f64], choice: &[(Key, f64)]) -> Vec<(Key, f64)> {
    let mut d: Vec<(Key, f64)> = choice.to_vec();
    d.extend(opt.keys.iter().zip(unit).map(|(b, &u)| (b.key, six_digits(b.lo + u * (b.hi - b.lo)))));
    d
}

/// `v` to 6 significant digits: a design is written as an engineer would
/// write it (the search's resolution is 1/1000 of each range).
fn six_digits(v: f64) -> f64 {
    format!("{v:.5e}").parse().unwrap_or(v)
}

/// The study of `design`, with the candidate's run count and `seed`.
fn candidate_study(study: &Study, design: &[(Key, f64)], runs: u64, seed: u64, label: &str) -> Result<Study, String> {
    study
        .with_design(design, label)
        .and_then(|s| s.with_overrides(Overrides { runs: Some(runs), seed: Some(seed) }))
        .map_err(|e| format!("{e:#}"))
}

/// Run the optimization of `study` (it must have `[optimize]`).
pub fn run_optimize(study: &Study, path: &str, opts: &OptimizeOptions) -> Result<OptimizeReport, OptimizeError> {
    let started = Instant::now();
    let opt = study.optimize().ok_or_else(|| OptimizeError::NoSection { path: path.to_string() })?.clone();
    let _lock = lock_folder(&opts.out_dir)?;
    open_folder(&opts.out_dir, opts.existing)?;
    std::fs::create_dir_all(opts.out_dir.join("candidates"))
        .map_err(|e| OutputError::Io { path: opts.out_dir.display().to_string(), source: e })?;
    let resume = opts.existing == Existing::Resume;
    let rpc = opt.runs_per_candidate;
    let combos = opt.combinations();
    let searchable = (opt.budget_runs / rpc).saturating_sub(2) as usize;
    let per_combo = (searchable / combos.len()).max(2);
    let mut evaluated: Vec<(Trial<Evaluation>, usize)> = Vec::new();
    let mut stopped = Stopped::Budget;
    for (ci, choice) in combos.iter().enumerate() {
        let start: Vec<f64> =
            opt.keys.iter().map(|b| ((study.base().get(b.key) - b.lo) / (b.hi - b.lo)).clamp(0.0, 1.0)).collect();
        let problem = Problem {
            start,
            population: opt.population,
            max_candidates: per_combo,
            seed: study.seed() ^ (ci as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15),
        };
        let first = evaluated.len();
        let mut count = 0usize;
        let outcome = minimise(
            &problem,
            |unit: &[f64], generation| -> Result<(f64, Evaluation), OptimizeError> {
                let index = first + count;
                count += 1;
                let label = format!("c{index:04}");
                let design = design_of(&opt, unit, choice);
                let cand = candidate_study(study, &design, rpc, study.seed(), &label);
                if index == first {
                    if let Err(why) = &cand {
                        return Err(OptimizeError::Start(why.clone()));
                    }
                }
                let folder = opts.out_dir.join("candidates").join(&label);
                let e = evaluate(cand, design, &folder, opts.threads, resume).map_err(|source| match source {
                    RunError::Mismatch { .. } if resume => edited(&opts.out_dir, path),
                    source => OptimizeError::Run { candidate: label.clone(), source },
                })?;
                if opts.verbose {
                    eprintln!("cfp-mc: {label} (generation {generation}) {}", record::describe(&opt, &e));
                }
                Ok((e.fitness(&opt), e))
            },
            |best, runner_up| indistinct(&opt, best, runner_up, study.seed()),
        )?;
        stopped = outcome.stopped;
        evaluated.extend(outcome.trials.into_iter().map(|t| (t, ci)));
    }
    let best_at = (0..evaluated.len())
        .min_by(|&a, &b| evaluated[a].0.fitness.total_cmp(&evaluated[b].0.fitness).then(a.cmp(&b)))
        .expect("the start was evaluated");
    let best_trial = &evaluated[best_at].0;
    // The fresh replicate: the file as written and the chosen design, on new draws.
    let fresh = fresh_seed(study.seed());
    let run_fresh = |label: &str, design: &[(Key, f64)]| -> Result<Evaluation, OptimizeError> {
        let cand = candidate_study(study, design, rpc, fresh, label).map_err(OptimizeError::Start)?;
        evaluate(Ok(cand), design.to_vec(), &opts.out_dir.join(label), opts.threads, resume).map_err(|source| {
            match source {
                RunError::Mismatch { .. } if resume => edited(&opts.out_dir, path),
                source => OptimizeError::Run { candidate: label.to_string(), source },
            }
        })
    };
    let start_fresh = run_fresh("start", &[])?;
    let best_fresh = run_fresh("best", &best_trial.result.design)?;
    let start_design: Vec<(Key, f64)> = {
        let mut d: Vec<(Key, f64)> =
            opt.choices.iter().map(|(w, _)| (Key::Word(*w), study.base().get(Key::Word(*w)))).collect();
        d.extend(opt.keys.iter().map(|b| (b.key, study.base().get(b.key))));
        d
    };
    let difference = match (&start_fresh.objective, &best_fresh.objective) {
        (Some(a), Some(b)) => paired(&opt.objective, a, b, fresh),
        _ => Estimate { value: f64::NAN, ci95: [f64::NAN; 2] },
    };
    let rows: Vec<record::CandidateRow> =
        evaluated.iter().enumerate().map(|(i, (t, _))| record::CandidateRow::of(i as u64, t, &opt)).collect();
    let runs_used = rows.iter().map(|r| r.runs).sum::<u64>() + start_fresh.runs + best_fresh.runs;
    let answer = OptimizeJson {
        study: study.name().to_string(),
        spec_hash: study.hash(),
        engine_version: crate::runner::ENGINE_VERSION.to_string(),
        objective: opt.objective.name(),
        maximised: opt.objective.maximised(),
        constraints: opt.constraints.iter().map(|c| c.text()).collect(),
        runs_per_candidate: rpc,
        budget_runs: opt.budget_runs,
        seed: study.seed(),
        fresh_seed: fresh,
        start: answer_of(&opt, &start_design, &start_fresh, None, &opts.out_dir),
        best: answer_of(
            &opt,
            &best_trial.result.design,
            &best_fresh,
            Some((best_at as u64, best_trial)),
            &opts.out_dir,
        ),
        paired_difference: PairedDifference { estimate: difference.value, ci95: difference.ci95 },
        candidates_run: rows.len() as u64,
        runs_used,
        stopped_because: stopped.name().to_string(),
        on_bounds: on_bounds(&opt, &best_trial.result.design),
    };
    record::write(study, &opt, &opts.out_dir, &rows, &answer)?;
    let report = report::write(study, &opt, &opts.out_dir, &rows, &answer)?;
    Ok(OptimizeReport { answer, candidates: rows, seconds: started.elapsed().as_secs_f64(), report })
}

/// Whether the judge cannot tell `best` from `runner_up` on the search's draws:
/// their paired difference's 95 % interval holds 0 (both must be feasible).
fn indistinct(opt: &Optimize, best: &Trial<Evaluation>, runner_up: &Trial<Evaluation>, seed: u64) -> bool {
    let (a, b) = (&best.result, &runner_up.result);
    match (&a.objective, &b.objective) {
        (Some(x), Some(y)) if a.feasible && b.feasible => {
            let d = paired(&opt.objective, x, y, seed);
            d.ci95[0] <= 0.0 && 0.0 <= d.ci95[1]
        }
        _ => false,
    }
}

/// A design's entry in `optimize.json`.
fn answer_of(
    opt: &Optimize,
    design: &[(Key, f64)],
    fresh: &Evaluation,
    searched: Option<(u64, &Trial<Evaluation>)>,
    root: &Path,
) -> DesignAnswer {
    let (objective, ci) =
        fresh.objective.as_ref().map_or((f64::NAN, [f64::NAN; 2]), |m| (m.estimate.value, m.estimate.ci95));
    DesignAnswer {
        keys: keys_json(design),
        objective,
        objective_ci95: ci,
        feasible: fresh.feasible,
        constraints: opt.constraints.iter().zip(&fresh.constraints).map(|(c, e)| (c.text(), e.value)).collect(),
        yield_: fresh.yield_.value,
        yield_ci95: fresh.yield_.ci95,
        folder: fresh.folder.strip_prefix(root).unwrap_or(&fresh.folder).display().to_string(),
        candidate: searched.map(|(i, _)| i),
        search_objective: searched.and_then(|(_, t)| t.result.objective.as_ref().map(|m| m.estimate.value)),
    }
}
