//! `cfp-mc summarize DIR [--json]`: rebuild a study folder's `summary.json`
//! and `manifest.json` from its parts (after the shards of a sharded study).

use std::path::PathBuf;

use clap::Args;

use crate::runner::summarize;

/// `summarize` arguments.
#[derive(Debug, Args)]
pub struct SummarizeArgs {
    /// The study folder.
    pub dir: PathBuf,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Recover a folder that lost its manifest.json from its parts (each
    /// carries its spec, seed and runs per point).
    #[arg(long)]
    pub rebuild: bool,
}

/// Run `summarize`; returns what to print on stdout.
pub fn run(args: &SummarizeArgs) -> anyhow::Result<String> {
    let rep = summarize(&args.dir, args.rebuild)?;
    if args.json {
        return Ok(serde_json::to_string_pretty(&rep.summary)? + "\n");
    }
    Ok(format!(
        "study {} in {}: {} runs from {} parts; wrote summary.json and manifest.json\n\n{}",
        rep.study.name(),
        args.dir.display(),
        rep.summary.runs,
        rep.parts,
        rep.summary
    ))
}
