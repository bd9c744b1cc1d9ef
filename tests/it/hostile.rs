//! Hostile use of the `cfp-mc` binary: each test is one attack of a hostile
//! new user's round, which failed on the engine before its fix. One module
//! per group: data destroyed, wrong answers accepted silently, panics and
//! hangs, messages and manners (the third round); searches, files, numbers
//! and words (the fourth).

mod answers;
mod data;
mod files;
mod manners;
mod numbers;
mod panics;
mod search;
mod words;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test (`CFP_MC_HOSTILE_BIN` names another, to show
/// that an attack succeeded against an earlier engine).
pub fn bin() -> String {
    std::env::var("CFP_MC_HOSTILE_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_cfp-mc").to_string())
}

/// 200 runs of 0.1 ms with the length drawn ±2 % (the round's `tiny.toml`).
pub const TINY: &str = "[study]\nname = \"tiny\"\nruns = 200\nduration_ms = 0.1\nsettle_ms = 0.05\n\
                        [vary]\nlength_mm = { dist = \"uniform\", rel = 0.02 }\n";

/// `cfp-mc` with `args` in `dir`.
pub fn cfp(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin()).current_dir(dir).args(args).env("RUST_BACKTRACE", "0").output().expect("run cfp-mc")
}

/// A fresh folder for attack `tag`, with `tiny.toml` in it.
pub fn arena(tag: &str) -> PathBuf {
    let d = crate::common::temp_dir(&format!("hostile-{tag}"));
    std::fs::write(d.join("tiny.toml"), TINY).unwrap();
    d
}

/// Standard error as text.
pub fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Rows in the parts of study folder `dir`.
pub fn row_count(dir: &Path) -> usize {
    crate::common::rows(dir).len()
}
