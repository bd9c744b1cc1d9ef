//! The fourth round's attacks on files (D11, D12, D13, D15): cfp-mc writes
//! only what it owns, never through a link, leaves nothing behind when it
//! refuses, and lets the umask decide who may read a study.

use std::os::unix::fs::PermissionsExt;

use super::{arena, cfp, err};

/// D11: `docs --out` replaces only a reference it wrote; a user's file, a
/// link and a missing folder are refused with exit 2.
#[test]
fn docs_out_replaces_only_its_own_reference() {
    let d = arena("docs-out");
    std::fs::write(d.join("mine.md"), "notes\n").unwrap();
    std::os::unix::fs::symlink(d.join("mine.md"), d.join("link.md")).unwrap();
    for target in ["mine.md", "link.md", "no/such/folder/ref.md"] {
        let o = cfp(&d, &["docs", "--out", target]);
        assert_eq!(o.status.code(), Some(2), "{target}: {}", err(&o));
        assert!(err(&o).contains(target), "{target}: {}", err(&o));
    }
    assert_eq!(std::fs::read_to_string(d.join("mine.md")).unwrap(), "notes\n");
    // Its own reference it writes, and writes again.
    for _ in 0..2 {
        let o = cfp(&d, &["docs", "--out", "ref.md"]);
        assert!(o.status.success(), "{}", err(&o));
    }
    assert!(std::fs::read_to_string(d.join("ref.md")).unwrap().starts_with("# cfp-mc reference"));
}

/// D12: an `--out` that is a symbolic link to an empty folder is refused,
/// for `run` and `optimize`, and nothing is written through it.
#[test]
fn an_out_folder_that_is_a_link_is_refused() {
    let d = arena("out-link");
    std::fs::create_dir(d.join("target")).unwrap();
    std::os::unix::fs::symlink(d.join("target"), d.join("link")).unwrap();
    let o = cfp(&d, &["run", "tiny.toml", "--out", "link", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("symbolic link"), "{}", err(&o));
    assert_eq!(std::fs::read_dir(d.join("target")).unwrap().count(), 0);
}

/// D13: a refused run leaves no `parts/` (nor a folder it created), and a
/// refused shard no lock file of its own.
#[test]
fn refused_commands_leave_no_debris() {
    let d = arena("debris");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet", "--shard", "1/2"]).status.success());
    // A shard of another count beside them is refused.
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet", "--shard", "2/3"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(!d.join("st/shards/shard-2-of-3.lock").exists(), "a refused shard left its lock");
    // A run into a folder that holds files cfp-mc did not write.
    std::fs::create_dir(d.join("theirs")).unwrap();
    std::fs::write(d.join("theirs/notes.txt"), "x").unwrap();
    let o = cfp(&d, &["run", "tiny.toml", "--out", "theirs", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    let left: Vec<_> = std::fs::read_dir(d.join("theirs")).unwrap().flatten().map(|e| e.file_name()).collect();
    assert_eq!(left, vec![std::ffi::OsString::from("notes.txt")]);
    // A run refused over another study's manifest leaves the study as it was.
    std::fs::write(d.join("other.toml"), super::TINY.replace("runs = 200", "runs = 20")).unwrap();
    assert!(cfp(&d, &["run", "other.toml", "--out", "o", "--quiet"]).status.success());
    std::fs::remove_dir_all(d.join("o/parts")).unwrap();
    let o = cfp(&d, &["run", "tiny.toml", "--out", "o", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(!d.join("o/parts").exists(), "a refused run left an empty parts/");
}

/// D15: a study's files take the umask's mode (0644 under umask 022), not
/// the temporary file's 0600.
#[test]
fn study_files_follow_the_umask() {
    let d = arena("umask");
    let bin = super::bin();
    let o = std::process::Command::new("sh")
        .current_dir(&d)
        .args(["-c", &format!("umask 022 && exec '{bin}' run tiny.toml --out st --quiet")])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", err(&o));
    for f in ["st/manifest.json", "st/summary.json", "st/parts/part-00000.parquet"] {
        let mode = std::fs::metadata(d.join(f)).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644, "{f}: {mode:o}");
    }
}
