//! `cfp-mc run [SPEC] [--out DIR] [--runs N] [--seed S] [--threads N]
//! [--lanes W] [--shard I/N] [--resume | --force] [--part-runs N] [--quiet] [--json]`.

use std::path::PathBuf;

use clap::Args;

use crate::runner::{run_study, Existing, Progress, RunOptions};
use crate::store::Shard;
use crate::study::Overrides;

/// `run` arguments.
#[derive(Debug, Args, Default)]
pub struct RunArgs {
    /// Study file (default: the embedded specs/default.toml).
    pub spec: Option<PathBuf>,
    /// Output folder (default: the `[output]` dir, else `results/NAME`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs per sweep point, overriding study.runs.
    #[arg(long)]
    pub runs: Option<u64>,
    /// Master seed, overriding study.seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = super::parse_threads)]
    pub threads: Option<usize>,
    /// Lanes per batch of the kernel: 1, 2, 4, 8 or 16 (default: 8 with
    /// AVX-512; with AVX2 8 for a disk of few tones, 4 for many tones or
    /// bumps; results do not depend on it).
    #[arg(long, value_parser = super::parse_lanes)]
    pub lanes: Option<crate::integrate::lanes::LaneWidth>,
    /// Run only shard I of N (1-based): every N-th part of the study. Shards
    /// write into one folder; `cfp-mc summarize DIR` merges them.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Complete an interrupted study: keep intact parts of the same spec,
    /// seed and engine version, redo missing or damaged ones.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Replace an existing study folder (for a shard: its own parts).
    #[arg(long)]
    pub force: bool,
    /// Runs per Parquet part (default 16384; a shard uses at most ⌈runs/N⌉).
    #[arg(long, value_name = "N")]
    pub part_runs: Option<u64>,
    /// Write the report (DIR/report/index.html and SVG figures) at the end.
    #[arg(long)]
    pub report: bool,
    /// No progress and no summary table.
    #[arg(long, short)]
    pub quiet: bool,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse()
}

/// Run `run`; returns what to print on stdout.
pub fn run(args: &RunArgs) -> anyhow::Result<String> {
    let study =
        super::load_study(args.spec.as_deref())?.with_overrides(Overrides { runs: args.runs, seed: args.seed })?;
    let mut opts = RunOptions::for_study(&study);
    if let Some(o) = &args.out {
        opts.out_dir = o.clone();
    }
    opts.threads = args.threads;
    opts.lanes = args.lanes;
    opts.existing = match (args.resume, args.force) {
        (true, _) => Existing::Resume,
        (_, true) => Existing::Replace,
        _ => Existing::Refuse,
    };
    opts.shard = args.shard;
    if let Some(p) = args.part_runs {
        if p == 0 {
            return Err(super::BadInput("--part-runs must be at least 1".into()).into());
        }
        opts.part_runs = p;
    }
    opts.progress = if args.quiet { Progress::Quiet } else { Progress::Auto };
    let rep = run_study(&study, &opts)?;
    let report = if args.report && rep.shard.is_none() {
        let r = crate::report::page::write_report(&rep.out_dir)?;
        format!("report: {}\n", r.index.display())
    } else {
        String::new()
    };
    if rep.redone_parts.is_empty() && rep.simulated_runs == 0 && rep.kept_parts > 0 {
        eprintln!("cfp-mc: the study was already complete: all {} parts intact, nothing to redo", rep.kept_parts);
    } else if rep.kept_parts > 0 || !rep.redone_parts.is_empty() {
        eprintln!("cfp-mc: resumed: kept {} intact parts", rep.kept_parts);
        for why in &rep.redone_parts {
            eprintln!("cfp-mc: redid {why}");
        }
    }
    if args.json {
        return Ok(serde_json::to_string_pretty(&rep.summary)? + "\n");
    }
    if args.quiet {
        return Ok(report);
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let shard = rep.shard.map_or(String::new(), |s| {
        format!(" (shard {s}; when every shard is done: cfp-mc summarize {})", rep.out_dir.display())
    });
    Ok(format!(
        "study {} -> {}{shard}\n{} runs in {:.2} s: {:.0} runs/s, {:.2} M lane-steps/s ({} threads, {} lanes, {})\n\n{}",
        study.name(),
        rep.out_dir.display(),
        rep.simulated_runs,
        rep.seconds,
        rep.simulated_runs as f64 / rep.seconds,
        rep.lane_steps as f64 / rep.seconds / 1e6,
        threads,
        rep.lanes,
        crate::integrate::isa::Isa::active(),
        rep.summary
    ) + &report)
}
