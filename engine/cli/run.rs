//! `cfp-mc run [SPEC] [--out DIR] [--runs N] [--seed S] [--threads N] [--quiet]`.

use std::path::PathBuf;

use clap::Args;

use crate::runner::{run_study, Progress, RunOptions};

/// `run` arguments.
#[derive(Debug, Args, Default)]
pub struct RunArgs {
    /// Study file (default: the embedded specs/default.toml).
    pub spec: Option<PathBuf>,
    /// Output folder (default: [output] dir, else results/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs per sweep point, overriding study.runs.
    #[arg(long)]
    pub runs: Option<u64>,
    /// Master seed, overriding study.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Lanes per batch of the kernel: 1, 2, 4, 8 or 16 (default: 4 or 8,
    /// whichever is faster for the study's disk; results do not depend on it).
    #[arg(long)]
    pub lanes: Option<usize>,
    /// Replace an existing study folder.
    #[arg(long)]
    pub force: bool,
    /// No progress and no summary table.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Run `run`; returns what to print on stdout.
pub fn run(args: &RunArgs) -> anyhow::Result<String> {
    let mut study = super::load_study(args.spec.as_deref())?;
    if let Some(r) = args.runs {
        if r == 0 {
            return Err(super::BadInput("--runs must be at least 1".into()).into());
        }
        study.runs = r;
    }
    if let Some(s) = args.seed {
        study.seed = s;
    }
    if args.threads == Some(0) {
        return Err(super::BadInput("--threads must be at least 1".into()).into());
    }
    if let Some(n) = args.lanes.filter(|n| ![1, 2, 4, 8, 16].contains(n)) {
        return Err(super::BadInput(format!("--lanes {n}: use 1, 2, 4, 8 or 16")).into());
    }
    let mut opts = RunOptions::for_study(&study);
    if let Some(o) = &args.out {
        opts.out_dir = o.clone();
    }
    opts.threads = args.threads;
    opts.lanes = args.lanes;
    opts.force = args.force;
    opts.progress = if args.quiet { Progress::Quiet } else { Progress::Auto };
    let rep = run_study(&study, &opts)?;
    if args.json {
        return Ok(serde_json::to_string_pretty(&rep.summary)? + "\n");
    }
    if args.quiet {
        return Ok(String::new());
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    Ok(format!(
        "study {} -> {}\n{} runs in {:.2} s: {:.0} runs/s, {:.2} M lane-steps/s ({} threads, {} lanes)\n\n{}",
        study.name,
        rep.out_dir.display(),
        rep.simulated_runs,
        rep.seconds,
        rep.simulated_runs as f64 / rep.seconds,
        rep.lane_steps as f64 / rep.seconds / 1e6,
        threads,
        rep.lanes,
        rep.summary.table()
    ))
}
