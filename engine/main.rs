//! `cfp-mc`: the command-line front end. Errors print their whole chain on
//! stderr; exit codes are 0 ok, 1 failure, 2 bad input (a study file that is
//! missing or invalid, bad arguments, an output folder that cannot be created
//! or belongs to another study).

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

use cfp_mc::cli::{self, exit_code, Cli, Command};
use cfp_mc::integrate::isa::Isa;

fn main() -> ExitCode {
    let args = Cli::parse();
    // A kernel level forced by CFP_MC_ISA that this CPU lacks is bad input.
    let result = Isa::from_env().map_err(anyhow::Error::from).and_then(|_| match &args.command {
        None => cli::run::run(&args.run),
        Some(Command::Run(a)) => cli::run::run(a),
        Some(Command::Modal(a)) => cli::modal::run(a),
        Some(Command::Trace(a)) => cli::trace::run(a),
        Some(Command::Summarize(a)) => cli::summarize::run(a),
        Some(Command::Check(a)) => cli::check::run(a),
        Some(Command::Report(a)) => cli::report::run(a),
        Some(Command::Keys(a)) => cli::keys::run(a),
        Some(Command::Docs(a)) => cli::docs::run(a),
        Some(Command::Compare(a)) => cli::compare::run(a),
        Some(Command::Validate(a)) => cli::validate::run(a),
        Some(Command::Optimize(a)) => cli::optimize::run(a),
    });
    match result {
        Ok(text) => {
            let _ = std::io::stdout().write_all(text.as_bytes());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(exit_code(&e))
        }
    }
}
