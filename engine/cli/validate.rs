//! `cfp-mc validate`: regenerate the paper's tables and figures beside the
//! paper's numbers (`engine/validate/`) and write them as one HTML page.

use std::path::PathBuf;

use clap::Args;

use crate::validate::{html, Mark};

/// `validate` arguments.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Output folder for index.html and the SVG figures.
    #[arg(long, default_value = "results/validation")]
    pub out: PathBuf,
}

/// Run `validate`: the checks, the page, and a table of every check on
/// stdout. Fails (exit 1) after writing the page when any check fails.
pub fn run(args: &ValidateArgs) -> anyhow::Result<String> {
    let v = crate::validate::run()?;
    let index = html::write(&v, &args.out)?;
    let mut out = v.text();
    out.push_str(&format!("validation report: {}\n", index.display()));
    let failed: Vec<&str> = v.checks().filter(|c| c.mark == Mark::Fail).map(|c| c.item.as_str()).collect();
    if !failed.is_empty() {
        print!("{out}");
        anyhow::bail!("{} validation check(s) failed: {}", failed.len(), failed.join("; "));
    }
    Ok(out)
}
