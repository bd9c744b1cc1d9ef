//! `cfp-mc optimize SPEC [--out DIR] [--threads N] [--resume | --force]
//! [--quiet] [--json]`: which design to build (the study's `[optimize]`).

use std::path::PathBuf;

use clap::Args;

use crate::optimize::{run_optimize, OptimizeOptions};
use crate::runner::Existing;

/// `optimize` arguments.
#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// Study file with an `[optimize]` section.
    pub spec: PathBuf,
    /// Output folder (default: the `[output]` dir, else `results/NAME`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores; the candidates do not depend on it).
    #[arg(long, value_parser = super::parse_threads)]
    pub threads: Option<usize>,
    /// Complete an interrupted optimization: the same candidates, the
    /// finished ones kept.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace an optimization in the folder.
    #[arg(long)]
    pub force: bool,
    /// No line per candidate.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print optimize.json instead of the answer in words.
    #[arg(long)]
    pub json: bool,
}

/// Run `optimize`; returns what to print on stdout.
pub fn run(args: &OptimizeArgs) -> anyhow::Result<String> {
    let study = crate::study::read_study(&args.spec)?;
    let out_dir = args.out.clone().unwrap_or_else(|| study.out_dir());
    let opts = OptimizeOptions {
        out_dir,
        threads: args.threads,
        existing: match (args.resume, args.force) {
            (true, _) => Existing::Resume,
            (_, true) => Existing::Replace,
            _ => Existing::Refuse,
        },
        verbose: !args.quiet && !args.json,
    };
    let rep = run_optimize(&study, &args.spec.display().to_string(), &opts)?;
    if args.json {
        return Ok(serde_json::to_string_pretty(&rep.answer)? + "\n");
    }
    Ok(crate::optimize::record::answer_lines(&rep) + &format!("report: {}\n", rep.report.display()))
}
