//! `cfp-mc report DIR`: figures and a self-contained `index.html` in `DIR/report/`.

use std::path::PathBuf;

use clap::Args;

use crate::report::page::write_report;

/// `report` arguments.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The study folder (a finished study, or a sharded one after `summarize`).
    pub dir: PathBuf,
}

/// Run `report`; returns what to print on stdout.
pub fn run(args: &ReportArgs) -> anyhow::Result<String> {
    let rep = write_report(&args.dir)?;
    Ok(format!("report: {} ({} figures)\n", rep.index.display(), rep.figures.len()))
}
