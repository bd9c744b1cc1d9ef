//! The `cfp-mc` command line: raw arguments (clap) become validated options,
//! each command lives in its own file, and `main` prints the error chain.

pub mod check;
pub mod compare;
pub mod docs;
pub mod keys;
pub mod modal;
pub mod optimize;
pub mod physics;
pub mod report;
pub mod run;
pub mod summarize;
pub mod trace;
pub mod validate;

use clap::{Parser, Subcommand};

use crate::control::DesignError;
use crate::integrate::lanes::LaneWidth;
use crate::report::error::ReportError;
use crate::runner::RunError;
use crate::study::StudyError;

/// The embedded default study (a copy of `specs/default.toml`).
pub const DEFAULT_STUDY: &str = include_str!("../../specs/default.toml");

/// Monte Carlo reliability and yield studies of controlled-flying-proximity sliders.
#[derive(Debug, Parser)]
#[command(name = "cfp-mc", version, about, long_about = None, args_conflicts_with_subcommands = true,
    after_help = "With no command, `cfp-mc` runs a study as `cfp-mc run` does, with the same options \
    (`cfp-mc --force` replaces the default study's folder).")]
pub struct Cli {
    /// The command; none runs a study (the embedded default without a file).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// `run`'s arguments, when no command is given.
    #[command(flatten)]
    pub run: run::RunArgs,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a study: one Parquet row per run in `results/NAME/`.
    #[command(
        after_help = "Examples:\n  cfp-mc run                       # the embedded default study\n  cfp-mc run specs/yield-baseline.toml --threads 2\n  cfp-mc run specs/bias-sweep.toml --runs 200 --out /tmp/bias\n  cfp-mc run specs/yield-baseline.toml --resume     # after an interruption\n  cfp-mc run specs/yield-baseline.toml --shard 2/4  # one of four shards"
    )]
    Run(run::RunArgs),
    /// Write DIR/report/: SVG figures and a self-contained index.html for a finished study.
    #[command(
        after_help = "Examples:\n  cfp-mc report results/default\n  cfp-mc trace results/yield-baseline --run-id 17   # a worst run, from the folder"
    )]
    Report(report::ReportArgs),
    /// Rebuild summary.json and manifest.json from a study folder's parts (after sharded runs).
    #[command(
        after_help = "Examples:\n  cfp-mc summarize results/yield-baseline\n  cfp-mc summarize results/yield-baseline --json | jq '.points[0].yield'"
    )]
    Summarize(summarize::SummarizeArgs),
    /// Validate a study file and show what it will run: parameters, modes, dt margin, run-time estimate.
    #[command(
        after_help = "Examples:\n  cfp-mc check specs/yield-baseline.toml\n  cfp-mc check specs/bias-sweep.toml --json | jq .estimated_seconds"
    )]
    Check(check::CheckArgs),
    /// Modal frequencies and damping: paper Table 1 (2-DOF), 3-DOF modes and observer poles.
    #[command(after_help = "Examples:\n  cfp-mc modal\n  cfp-mc modal --json | jq '.two_dof[0]'")]
    Modal(modal::ModalArgs),
    /// Simulate one run of a study and write its time series to Parquet.
    #[command(
        after_help = "Examples:\n  cfp-mc trace specs/paper-fig20.toml\n  cfp-mc trace specs/yield-baseline.toml --run-id 17 --out /tmp/run17.parquet"
    )]
    Trace(trace::TraceArgs),
    /// Write docs/reference.md (every command, key, column and file field) from their definitions.
    #[command(
        after_help = "Examples:\n  cfp-mc docs\n  cfp-mc docs --check   # fails when docs/reference.md is stale"
    )]
    Docs(docs::DocsArgs),
    /// Every study-file key with its unit, default, valid range and meaning, as an annotated study file.
    #[command(after_help = "Examples:\n  cfp-mc keys > specs/my-study.toml\n  cfp-mc keys | grep bias")]
    Keys(keys::KeysArgs),
    /// The yield difference per sweep point between two finished studies (paired when they share draws).
    #[command(
        after_help = "Examples:\n  cfp-mc compare results/yield-baseline results/yield-physical\n  cfp-mc compare results/a results/b --json | jq '.points[0].ci'\n  cfp-mc compare results/a results/b --report --out /tmp/a-vs-b   # the paired page"
    )]
    Compare(compare::CompareArgs),
    /// Which design to build: search the study's [optimize] keys on common random numbers, re-check the best on fresh draws.
    #[command(
        after_help = "Examples:\n  cfp-mc optimize specs/optimize-corrected.toml\n  cfp-mc optimize specs/optimize-paper.toml --out /tmp/opt --threads 2\n  cfp-mc optimize specs/optimize-corrected.toml --resume   # after an interruption\n  cfp-mc optimize specs/optimize-paper.toml --json | jq .paired_difference"
    )]
    Optimize(optimize::OptimizeArgs),
    /// The paper's tables and figures regenerated beside its numbers, with tolerances: DIR/index.html.
    #[command(after_help = "Examples:\n  cfp-mc validate\n  cfp-mc validate --out /tmp/validation")]
    Validate(validate::ValidateArgs),
}

/// An error that is the user's input (exit code 2) rather than a failure (1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// `--lanes N`: one of the kernel's lane widths ([`LaneWidth::ALL`]).
pub fn parse_lanes(s: &str) -> Result<LaneWidth, String> {
    let all: Vec<String> = LaneWidth::ALL.iter().map(|w| w.to_string()).collect();
    s.parse()
        .ok()
        .and_then(LaneWidth::from_lanes)
        .ok_or_else(|| format!("{s:?} is not a lane width; use one of {}", all.join(", ")))
}

/// Whether an error is the user's input (exit code 2) rather than a failure
/// (1). Every error type of the library says so for each of its variants, by
/// an exhaustive match: a new variant must be classified to compile.
pub trait Usage {
    /// `true` for bad input: a study file, an argument or a folder the user named.
    fn is_usage(&self) -> bool;
}

impl Usage for crate::integrate::isa::IsaError {
    fn is_usage(&self) -> bool {
        true
    }
}

impl Usage for BadInput {
    fn is_usage(&self) -> bool {
        true
    }
}

impl Usage for StudyError {
    fn is_usage(&self) -> bool {
        match self {
            StudyError::Read { .. } | StudyError::Invalid { .. } | StudyError::Override { .. } => true,
        }
    }
}

impl Usage for RunError {
    fn is_usage(&self) -> bool {
        match self {
            RunError::Options(_)
            | RunError::Exists { .. }
            | RunError::Mismatch { .. }
            | RunError::OutDir { .. }
            | RunError::Manifest(_)
            | RunError::NoStudy(_)
            | RunError::UnsafeDir { .. }
            | RunError::Busy { .. }
            | RunError::NotOurs { .. }
            | RunError::Foreign { .. }
            | RunError::Stray { .. } => true,
            RunError::Output(e) => e.is_usage(),
            RunError::Design { .. } | RunError::Folder(_) => false,
        }
    }
}

impl Usage for crate::store::OutputError {
    fn is_usage(&self) -> bool {
        use crate::store::OutputError as E;
        matches!(self, E::Link { .. } | E::NotOurs { .. })
    }
}

impl Usage for ReportError {
    fn is_usage(&self) -> bool {
        match self {
            ReportError::Folder(_) => true,
            ReportError::Output(e) => e.is_usage(),
            ReportError::Part(_) | ReportError::Draw(_) => false,
        }
    }
}

impl Usage for crate::optimize::OptimizeError {
    fn is_usage(&self) -> bool {
        use crate::optimize::OptimizeError as E;
        match self {
            E::NoSection { .. } | E::Start(_) | E::Folder { .. } | E::Study(_) => true,
            E::Run { source, .. } | E::Lock(source) => source.is_usage(),
            E::Output(e) => e.is_usage(),
            E::Draw(_) => false,
        }
    }
}

impl Usage for crate::report::compare::CompareError {
    fn is_usage(&self) -> bool {
        true
    }
}

impl Usage for crate::validate::ValidateError {
    fn is_usage(&self) -> bool {
        use crate::validate::ValidateError as E;
        match self {
            // The folder the user named cannot be written.
            E::Output(_) => true,
            E::Run(e) => e.is_usage(),
            E::Case { .. } | E::Design(_) | E::Draw(_) => false,
        }
    }
}

impl Usage for DesignError {
    fn is_usage(&self) -> bool {
        match self {
            DesignError::NotObservable | DesignError::Modes { .. } | DesignError::Placement { .. } => false,
        }
    }
}

/// The most worker threads `--threads` takes (**chosen**: far above any
/// node's cores; more only adds stacks and scheduling).
pub const MAX_THREADS: usize = 1024;

/// `--threads N`: a whole number from 1 to [`MAX_THREADS`].
pub fn parse_threads(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        _ => Err(format!("{s:?} is not a thread count: give a whole number from 1 to {MAX_THREADS}")),
    }
}

/// The exit code of `e`: 2 when any error in its chain is the user's input
/// ([`Usage`]), else 1.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    fn usage(cause: &(dyn std::error::Error + 'static)) -> bool {
        let of = |u: Option<&dyn Usage>| u.is_some_and(Usage::is_usage);
        of(cause.downcast_ref::<BadInput>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<StudyError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<RunError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<ReportError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<DesignError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<crate::report::compare::CompareError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<crate::integrate::isa::IsaError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<crate::validate::ValidateError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<crate::optimize::OptimizeError>().map(|e| e as &dyn Usage))
            || of(cause.downcast_ref::<crate::store::OutputError>().map(|e| e as &dyn Usage))
    }
    if e.chain().any(usage) {
        2
    } else {
        1
    }
}

/// Load the study at `path`, or the embedded default.
pub fn load_study(path: Option<&std::path::Path>) -> Result<crate::study::Study, crate::study::StudyError> {
    match path {
        Some(p) => crate::study::read_study(p),
        None => crate::study::parse_study(DEFAULT_STUDY, "<embedded specs/default.toml>"),
    }
}

/// Print run statistics as aligned `name value` lines.
pub fn format_stats(s: &crate::stats::RunStats) -> String {
    let mut out = String::new();
    out.push_str(&format!("{:<20} {}\n", "status", s.status.name()));
    for (name, get) in crate::store::parquet::F64_STATS {
        out.push_str(&format!("{name:<20} {:.6}\n", get(s)));
    }
    out.push_str(&format!("{:<20} {}\n", "contact_events", s.contact_events));
    out
}
