//! `cfp-mc compare A B [--json]`: the yield difference per sweep point between
//! two finished studies, with a 95 % interval (paired when they share draws),
//! and the inputs whose sensitivity changed.

use std::path::PathBuf;

use clap::Args;

use crate::report::compare::compare;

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
    /// Also write the paired page: DIR/index.html (see --out).
    #[arg(long)]
    pub report: bool,
    /// The page's folder (default: results/compare-A-vs-B).
    #[arg(long, requires = "report")]
    pub out: Option<PathBuf>,
}

/// Run `compare`; returns what to print.
pub fn run(args: &CompareArgs) -> anyhow::Result<String> {
    let c = compare(&args.a, &args.b)?;
    let mut written = String::new();
    if args.report {
        let dir = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("results/compare-{}-vs-{}", c.a, c.b)));
        let out = crate::store::folder::OwnedFiles::claim(&dir)?;
        let index = out.path(crate::store::folder::REPORT_INDEX);
        crate::store::file::write_atomic(&index, c.page()?.as_bytes())?;
        out.finish(&[crate::store::folder::REPORT_INDEX.to_string()])?;
        written = format!("report: {}\n", index.display());
    }
    if args.json {
        return Ok(serde_json::to_string_pretty(&c)? + "\n");
    }
    Ok(c.table() + &written)
}
