//! The documents stand on their own: every relative link of `README.md`,
//! `CONTRIBUTING.md` and `docs/` resolves in the repository, no file the
//! project tracks refers to a folder outside it, the generated reference is
//! current, and every command's `--help` runs.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

/// The Markdown files that document the project.
fn documents() -> Vec<PathBuf> {
    let mut v = vec![PathBuf::from("README.md"), PathBuf::from("CONTRIBUTING.md"), PathBuf::from("benches/README.md")];
    for e in std::fs::read_dir("docs").unwrap().flatten() {
        if e.path().extension().is_some_and(|x| x == "md") {
            v.push(e.path());
        }
    }
    v.sort();
    v
}

/// The targets of `[text](target)` links in `text`.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        if let Some(j) = rest.find(')') {
            out.push(rest[..j].to_string());
            rest = &rest[j..];
        }
    }
    out
}

#[test]
fn every_relative_link_resolves() {
    let mut bad = Vec::new();
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        let dir = doc.parent().unwrap_or(Path::new("."));
        for l in links(&text) {
            if l.starts_with("http") || l.starts_with('#') || l.starts_with("mailto:") || l.contains(' ') {
                continue;
            }
            let file = l.split('#').next().unwrap();
            // Folders the project makes but does not track (results/) are
            // named in prose, not linked; a link must resolve in a clone.
            if !dir.join(file).exists() {
                bad.push(format!("{}: {l}", doc.display()));
            }
        }
    }
    assert!(bad.is_empty(), "links that do not resolve:\n{}", bad.join("\n"));
}

#[test]
fn no_tracked_file_refers_outside_the_repository() {
    let out = Command::new("git").args(["ls-files"]).output().expect("git");
    if !out.status.success() {
        eprintln!("not a git checkout: nothing to check");
        return;
    }
    let outside = ["..", "/shared"].concat();
    let mut bad = Vec::new();
    for f in String::from_utf8_lossy(&out.stdout).lines() {
        if let Ok(text) = std::fs::read_to_string(f) {
            if text.contains(&outside) {
                bad.push(f.to_string());
            }
        }
    }
    assert!(bad.is_empty(), "files that refer to {outside}: {bad:?}");
}

#[test]
fn the_reference_is_current() {
    let o = Command::new(BIN).args(["docs", "--check"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn every_command_has_help() {
    for cmd in ["run", "report", "summarize", "check", "modal", "trace", "docs", "keys", "compare", "validate"] {
        let o = Command::new(BIN).args([cmd, "--help"]).output().unwrap();
        assert!(o.status.success(), "{cmd} --help");
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("Usage:") && text.contains("Examples:"), "{cmd} --help:\n{text}");
    }
}
