//! The study folder is the user's data: locking, a safe `--force`, and
//! parts verified before they are kept or read.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

const SPEC: &str = r#"
[study]
name = "folder"
runs = 300
seed = 3
duration_ms = 0.02
settle_ms = 0.005

[disk.random]
waviness_rms_nm = 0.3
waviness_tones = 4

[vary]
bias_v = { dist = "uniform", lo = 0.0, hi = 1.0 }
"#;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cfp-mc-folder-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("spec.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn spec_named(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", spec.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    Command::new(BIN).args(&args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn force_removes_only_what_cfp_mc_wrote() {
    let base = temp_dir("force");
    let s = spec(&base, SPEC);
    // A folder of the user's, never a cfp-mc study: refused, nothing touched.
    let d = base.join("d");
    std::fs::create_dir_all(d.join("traces")).unwrap();
    for f in ["summary.json", "part-notes.xlsx", "traces/x"] {
        std::fs::write(d.join(f), "mine").unwrap();
    }
    for extra in [&[][..], &["--force"][..]] {
        let o = run(&s, &d, extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("did not write"), "{}", stderr(&o));
    }
    for f in ["summary.json", "part-notes.xlsx", "traces/x"] {
        assert_eq!(std::fs::read_to_string(d.join(f)).unwrap(), "mine", "{f} was touched");
    }
    // In a study folder, --force replaces the study's files and keeps the user's.
    let study = base.join("study");
    assert!(run(&s, &study, &[]).status.success());
    std::fs::write(study.join("notes.txt"), "mine").unwrap();
    std::fs::write(study.join("traces").join("x"), "mine").unwrap_or_else(|_| {
        std::fs::create_dir_all(study.join("traces")).unwrap();
        std::fs::write(study.join("traces").join("x"), "mine").unwrap()
    });
    let o = run(&s, &study, &["--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(study.join("notes.txt")).unwrap(), "mine");
    assert_eq!(std::fs::read_to_string(study.join("traces").join("x")).unwrap(), "mine");
    // A file in parts/ that cfp-mc did not write is refused, not removed.
    std::fs::write(study.join("parts").join("part-99999.parquet"), "not parquet").unwrap();
    let o = run(&s, &study, &["--force"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not written by cfp-mc"), "{}", stderr(&o));
    assert!(study.join("parts").join("part-99999.parquet").exists());
}

#[test]
fn unsafe_output_folders_are_refused() {
    let base = temp_dir("unsafe");
    let s = spec(&base, SPEC);
    for dir in ["/", "/etc", "/usr", "/tmp"] {
        let o = run(&s, Path::new(dir), &[]);
        assert_eq!(o.status.code(), Some(2), "{dir}: {}", stderr(&o));
        assert!(stderr(&o).contains("refusing to write into"), "{dir}: {}", stderr(&o));
    }
    let bad = SPEC.replace("[study]", "[output]\ndir = \"/\"\n[study]");
    let s2 = base.join("root.toml");
    std::fs::write(&s2, bad).unwrap();
    let o = Command::new(BIN).args(["run", s2.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn a_symlink_at_a_temporary_name_is_never_written_through() {
    let base = temp_dir("symlink");
    let s = spec(&base, SPEC);
    let study = base.join("study");
    assert!(run(&s, &study, &[]).status.success());
    // The old fixed temporary names, pointed at a file of the user's.
    let victim = base.join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    for name in [".part-00000.parquet.tmp", ".manifest.json.tmp", ".summary.json.tmp"] {
        std::os::unix::fs::symlink(&victim, study.join(name)).unwrap();
    }
    let o = run(&s, &study, &["--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
}

#[test]
fn a_second_writer_is_refused_with_the_holders_pid() {
    let base = temp_dir("lock");
    let slow = SPEC.replace("runs = 300", "runs = 20000").replace("duration_ms = 0.02", "duration_ms = 0.1");
    let s = spec(&base, &slow);
    let study = base.join("study");
    let mut first = Command::new(BIN)
        .args(["run", s.to_str().unwrap(), "--quiet", "--threads", "1", "--out", study.to_str().unwrap()])
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !study.join("manifest.json").exists() && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let other = spec_named(&base, "other.toml", &slow.replace("seed = 3", "seed = 9"));
    for extra in [&["--force"][..], &["--resume"][..]] {
        let o = run(&other, &study, extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        let msg = stderr(&o);
        assert!(msg.contains("being written by") && msg.contains(&format!("pid {}", first.id())), "{msg}");
    }
    let o = Command::new(BIN).args(["summarize", study.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    first.kill().unwrap();
    first.wait().unwrap();
    // Once the holder is gone (killed), the lock is free again.
    let o = run(&s, &study, &["--resume", "--runs", "20000"]);
    assert!(o.status.code() != Some(2) || !stderr(&o).contains("being written by"), "{}", stderr(&o));
}

#[test]
fn shards_of_one_study_hold_the_folder_together() {
    let base = temp_dir("shards");
    let s = spec(&base, SPEC);
    let study = base.join("study");
    let kids: Vec<_> = (1..=3)
        .map(|i| {
            Command::new(BIN)
                .args(["run", s.to_str().unwrap(), "--quiet", "--shard", &format!("{i}/3"), "--out"])
                .arg(&study)
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    // All three at once: they share the folder's lock.
    for k in kids {
        let o = k.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    // A whole run into a folder of shards says what to do instead.
    let other = base.join("partial");
    let o = run(&s, &other, &["--shard", "1/3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&s, &other, &["--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("holds shards of this study") && stderr(&o).contains("summarize"), "{}", stderr(&o));
    assert!(Command::new(BIN).args(["summarize", study.to_str().unwrap()]).output().unwrap().status.success());
}

#[test]
fn parts_that_are_not_the_studys_are_never_read() {
    let base = temp_dir("verify");
    let s = spec(&base, SPEC);
    let study = base.join("study");
    assert!(run(&s, &study, &["--part-runs", "100"]).status.success());
    let part = |i: u64| study.join("parts").join(format!("part-{i:05}.parquet"));
    // A bit flipped inside a data page: the digest no longer matches.
    let mut bytes = std::fs::read(part(1)).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x10;
    std::fs::write(part(1), &bytes).unwrap();
    let o = Command::new(BIN).args(["summarize", study.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("digest"), "{}", stderr(&o));
    // --resume redoes it rather than keep it.
    let o = run(&s, &study, &["--part-runs", "100", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("part-00001.parquet"), "{}", stderr(&o));
    assert!(Command::new(BIN).args(["summarize", study.to_str().unwrap()]).output().unwrap().status.success());
    // A part of another seed, copied in, is refused by summarize.
    let other = base.join("other");
    let s9 = spec_named(&base, "other.toml", &SPEC.replace("seed = 3", "seed = 9"));
    assert!(run(&s9, &other, &["--part-runs", "100"]).status.success());
    std::fs::copy(other.join("parts").join("part-00002.parquet"), part(2)).unwrap();
    let o = Command::new(BIN).args(["summarize", study.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("written with spec hash"), "{}", stderr(&o));
    // A stale part of another layout makes the run refuse.
    assert!(run(&s, &study, &["--force", "--part-runs", "100"]).status.success());
    std::fs::copy(part(0), study.join("parts").join("part-00007.parquet")).unwrap();
    let o = run(&s, &study, &["--resume", "--part-runs", "100"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("do not belong"), "{}", stderr(&o));
    let o = Command::new(BIN).args(["summarize", study.to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success() && stderr(&o).contains("no manifest lists it"), "{}", stderr(&o));
}

#[test]
fn a_folder_holding_another_study_says_so() {
    let base = temp_dir("another");
    let s = spec(&base, SPEC);
    let study = base.join("study");
    assert!(run(&s, &study, &[]).status.success());
    let s2 = spec_named(&base, "other.toml", &SPEC.replace("name = \"folder\"", "name = \"other\""));
    let o = run(&s2, &study, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("holds a different study") && !stderr(&o).contains("--resume"), "{}", stderr(&o));
}

#[test]
fn messages_say_what_is_wrong() {
    let base = temp_dir("messages");
    let s = spec(&base, SPEC);
    let study = base.join("study");
    assert!(run(&s, &study, &["--part-runs", "100"]).status.success());
    std::fs::remove_file(study.join("parts").join("part-00001.parquet")).unwrap();
    let o = Command::new(BIN).args(["report", study.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("part-00001.parquet") && stderr(&o).contains("missing"), "{}", stderr(&o));
    // A physics error names the keys the file sets, at the first one's place.
    let bad = spec_named(&base, "big.toml", "[study]\nname = \"x\"\n[slider]\nk_t_n_per_m = 1e308\n");
    let o = Command::new(BIN).args(["check", bad.to_str().unwrap(), "--no-calibrate"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(":4:15:") && stderr(&o).contains("k_t_n_per_m = 1e308"), "{}", stderr(&o));
    // A tiny largest step is printed with its digits.
    let fine =
        spec_named(&base, "fine.toml", "[study]\nname = \"x\"\ndt_ns = 10.0\n[contact]\nk_contact_n_per_m = 1e21\n");
    let o = Command::new(BIN).args(["check", fine.to_str().unwrap(), "--no-calibrate"]).output().unwrap();
    assert!(!stderr(&o).contains("< 0.000\n") && stderr(&o).contains("use dt_ns < 0.00"), "{}", stderr(&o));
}

#[test]
fn the_bare_command_takes_runs_options_and_resume_says_complete() {
    let base = temp_dir("bare");
    let s = spec(&base, SPEC);
    let study = base.join("study");
    let o =
        Command::new(BIN).args([s.to_str().unwrap(), "--quiet", "--out", study.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = Command::new(BIN)
        .args([s.to_str().unwrap(), "--quiet", "--force", "--out", study.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "cfp-mc --force: {}", stderr(&o));
    let o = run(&s, &study, &["--resume"]);
    assert!(o.status.success() && stderr(&o).contains("already complete"), "{}", stderr(&o));
}
