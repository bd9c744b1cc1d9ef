//! Data destroyed: cfp-mc writes and deletes only its own files in the
//! study folder (cases 1–6, 16, 24, 27).

use std::os::unix::fs::symlink;

use super::{arena, cfp, err, row_count};

/// Case 1: a symbolic link at one of cfp-mc's own names is never followed.
#[test]
fn a_symlink_at_an_own_name_is_refused_and_its_target_kept() {
    let d = arena("symlink-lock");
    std::fs::write(d.join("victim.txt"), "precious").unwrap();
    std::fs::create_dir(d.join("st")).unwrap();
    symlink(d.join("victim.txt"), d.join("st/.lock")).unwrap();
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("symbolic link"), "{}", err(&o));
    assert_eq!(std::fs::read_to_string(d.join("victim.txt")).unwrap(), "precious");
    // Subfolders: parts/, traces/ (through trace's default) and report/.
    for sub in ["parts", "report"] {
        let d = arena(&format!("symlink-{sub}"));
        std::fs::create_dir(d.join("elsewhere")).unwrap();
        std::fs::write(d.join("elsewhere/keep.svg"), "<svg/>").unwrap();
        std::fs::write(d.join("elsewhere/index.html"), "mine").unwrap();
        if sub == "report" {
            assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"]).status.success());
        } else {
            std::fs::create_dir(d.join("st")).unwrap();
        }
        symlink(d.join("elsewhere"), d.join("st").join(sub)).unwrap();
        let o = if sub == "report" {
            cfp(&d, &["report", "st"])
        } else {
            cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"])
        };
        assert_eq!(o.status.code(), Some(2), "{sub}: {}", err(&o));
        assert!(err(&o).contains("symbolic link"), "{sub}: {}", err(&o));
        assert_eq!(std::fs::read_to_string(d.join("elsewhere/index.html")).unwrap(), "mine", "{sub}");
        assert!(d.join("elsewhere/keep.svg").exists(), "{sub}");
        assert_eq!(std::fs::read_dir(d.join("elsewhere")).unwrap().count(), 2, "{sub}: nothing written there");
    }
}

/// Case 2: the lock is the folder itself; deleting `.lock` lets no second
/// writer in.
#[test]
fn deleting_the_lock_file_lets_no_second_writer_in() {
    let d = arena("lock-deleted");
    let spec = super::TINY.replace("runs = 200", "runs = 4000");
    std::fs::write(d.join("big.toml"), spec).unwrap();
    let mut first = std::process::Command::new(super::bin())
        .current_dir(&d)
        .args(["run", "big.toml", "--out", "st", "--quiet", "--part-runs", "100", "--threads", "1"])
        .spawn()
        .unwrap();
    let lock = d.join("st/.lock");
    let t0 = std::time::Instant::now();
    while !lock.exists() && t0.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::fs::remove_file(&lock).unwrap();
    let second = cfp(&d, &["run", "tiny.toml", "--out", "st", "--force", "--seed", "9", "--quiet"]);
    let first = first.wait().unwrap();
    assert!(first.success());
    assert_eq!(second.status.code(), Some(2), "the second writer is refused: {}", err(&second));
    assert!(err(&second).contains("being written"), "{}", err(&second));
    assert_eq!(row_count(&d.join("st")), 4000, "the first study is whole");
}

/// Case 3: a shard into a finished study is refused; `--force` replaces the
/// whole study, so no summary counts rows that are gone.
#[test]
fn a_shard_into_a_finished_study_is_refused() {
    let d = arena("shard-into-whole");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"]).status.success());
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--shard", "1/2", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("holds the whole study"), "{}", err(&o));
    assert_eq!(row_count(&d.join("st")), 200);
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--shard", "1/2", "--force", "--quiet"]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(!d.join("st/manifest.json").exists() && !d.join("st/summary.json").exists());
    assert_eq!(row_count(&d.join("st")), 100);
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--shard", "2/2", "--quiet"]).status.success());
    assert!(cfp(&d, &["summarize", "st"]).status.success());
    assert_eq!(row_count(&d.join("st")), 200);
}

/// Case 4: shards of another count are refused.
#[test]
fn shards_of_another_count_are_refused() {
    let d = arena("shard-counts");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--shard", "1/2", "--quiet"]).status.success());
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--shard", "2/3", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("shards of 2"), "{}", err(&o));
    assert_eq!(row_count(&d.join("st")), 100);
}

/// Cases 5 and 24: `report` removes and replaces only what its listing
/// names; `run --force` takes the old report away with the old rows.
#[test]
fn report_keeps_the_users_files_and_force_removes_the_old_report() {
    let d = arena("report-files");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"]).status.success());
    std::fs::create_dir(d.join("st/report")).unwrap();
    std::fs::write(d.join("st/report/mine.svg"), "<svg/>").unwrap();
    std::fs::write(d.join("st/report/index.html"), "mine").unwrap();
    let o = cfp(&d, &["report", "st"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert_eq!(std::fs::read_to_string(d.join("st/report/index.html")).unwrap(), "mine");
    assert!(d.join("st/report/mine.svg").exists());
    std::fs::remove_dir_all(d.join("st/report")).unwrap();
    assert!(cfp(&d, &["report", "st"]).status.success());
    assert!(cfp(&d, &["report", "st"]).status.success(), "its own report is replaced");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--force", "--seed", "2", "--quiet"]).status.success());
    assert!(!d.join("st/report/index.html").exists(), "the old report went with the old rows");
}

/// Case 6: `validate --out` has the folder rules of `run`.
#[test]
fn validate_writes_only_into_its_own_or_an_empty_folder() {
    let d = arena("validate-out");
    std::fs::create_dir(d.join("site")).unwrap();
    std::fs::write(d.join("site/index.html"), "mine").unwrap();
    let o = cfp(&d, &["validate", "--out", "site"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert_eq!(std::fs::read_to_string(d.join("site/index.html")).unwrap(), "mine");
    let o = cfp(&d, &["validate", "--out", "/"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
}

/// Case 16: the user's own `parts/part-00000.parquet`, in a folder with no
/// manifest, is not replaced.
#[test]
fn a_users_part_file_is_not_overwritten() {
    let d = arena("users-part");
    // A Parquet file that is not cfp-mc's: a trace of another study, renamed,
    // has cfp-mc metadata; a plain file has none.
    std::fs::create_dir_all(d.join("st/parts")).unwrap();
    std::fs::write(d.join("st/parts/part-00000.parquet"), "invoice").unwrap();
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert_eq!(std::fs::read_to_string(d.join("st/parts/part-00000.parquet")).unwrap(), "invoice");
}

/// Case 27: `trace --out` replaces no part and names no folder.
#[test]
fn trace_out_replaces_no_part_and_is_no_folder() {
    let d = arena("trace-out");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet", "--part-runs", "100"]).status.success());
    let before = std::fs::read(d.join("st/parts/part-00001.parquet")).unwrap();
    let o = cfp(&d, &["trace", "tiny.toml", "--out", "st/parts/part-00001.parquet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert_eq!(std::fs::read(d.join("st/parts/part-00001.parquet")).unwrap(), before);
    let o = cfp(&d, &["trace", "tiny.toml", "--out", "."]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    std::fs::write(d.join("notes.parquet"), "mine").unwrap();
    let o = cfp(&d, &["trace", "tiny.toml", "--out", "notes.parquet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(cfp(&d, &["trace", "tiny.toml", "--out", "t.parquet"]).status.success());
    assert!(cfp(&d, &["trace", "tiny.toml", "--out", "t.parquet"]).status.success(), "a trace replaces a trace");
}

/// Case 18: `trace` before `run` leaves the study folder usable.
#[test]
fn a_trace_before_the_run_does_not_block_the_study() {
    let d = arena("trace-first");
    std::fs::write(d.join("tiny.toml"), super::TINY.replace("[vary]", "[output]\ndir = \"st\"\n[vary]")).unwrap();
    assert!(cfp(&d, &["trace", "tiny.toml"]).status.success());
    let o = cfp(&d, &["run", "tiny.toml", "--quiet"]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(row_count(&d.join("st")), 200);
}
