//! `cfp-mc compare A B [--json]`: the yield difference per sweep point between
//! two finished studies, with a 95 % interval (paired when they share draws),
//! and the inputs whose sensitivity changed.

use std::path::PathBuf;

use clap::Args;

use crate::output::compare::compare;

/// `compare` arguments.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The baseline study folder.
    pub a: PathBuf,
    /// The changed study folder.
    pub b: PathBuf,
    /// Print the comparison as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Run `compare`; returns what to print.
pub fn run(args: &CompareArgs) -> anyhow::Result<String> {
    let c = compare(&args.a, &args.b)?;
    if args.json {
        return Ok(serde_json::to_string_pretty(&c)? + "\n");
    }
    Ok(c.table())
}
