//! Reliability of the `cfp-mc` binary (issue 5): a study killed with SIGKILL
//! and resumed equals the uninterrupted one row for row; `--resume` redoes
//! damaged parts and refuses another study's folder; a write error leaves only
//! complete parts; bad arguments exit 2 and create nothing; shards add up to
//! the whole study.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::common::{rows, temp_dir};

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

/// A study of short runs with tolerances, waviness and bumps.
const SPEC: &str = r#"
[study]
name = "reliability"
runs = 600
seed = 11
duration_ms = 0.02
settle_ms = 0.005

[disk.random]
waviness_rms_nm = 0.3
waviness_tones = 8

[disk.bumps]
bumps_per_mm = 5.0
bump_height_nm = 1.0
bump_sigma_um = 20.0

[vary]
length_mm = { dist = "uniform", rel = 0.02 }
bias_v = { dist = "uniform", lo = 0.0, hi = 1.0 }
"#;

fn write_spec(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("spec.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn cfp(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run cfp-mc")
}

fn run(spec: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", spec.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    cfp(&args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn complete(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("manifest.json")).is_ok_and(|m| m.contains("\"complete\": true"))
}

#[test]
fn sigkill_then_resume_equals_the_uninterrupted_study() {
    let base = temp_dir("kill");
    let spec = write_spec(&base, &SPEC.replace("runs = 600", "runs = 6000"));
    let reference = base.join("reference");
    let o = run(&spec, &reference, &["--part-runs", "200"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = rows(&reference);
    assert_eq!(want.len(), 6000);
    // Kill at a different moment after the first part each time, until one
    // kill lands before the end (the study takes about a second on 1 thread).
    let mut killed_mid_study = false;
    for (attempt, delay_ms) in [150u64, 40, 0, 0].into_iter().enumerate() {
        let out = base.join(format!("killed-{attempt}"));
        let mut child = Command::new(BIN)
            .args(["run", spec.to_str().unwrap(), "--quiet", "--threads", "1", "--part-runs", "200", "--out"])
            .arg(&out)
            .spawn()
            .unwrap();
        let start = Instant::now();
        while !out.join("parts").join("part-00000.parquet").exists() && start.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(delay_ms));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        if complete(&out) {
            continue;
        }
        killed_mid_study = true;
        let o = run(&spec, &out, &["--part-runs", "200", "--resume"]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(complete(&out));
        let got = rows(&out);
        assert_eq!(got.len(), want.len(), "no run missing, none twice");
        assert!(got == want, "resumed rows differ from the uninterrupted study");
        // No temporary files left behind by the killed process after the resume.
        let tmp: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .map(|e| e.file_name())
            .collect();
        assert!(tmp.iter().all(|n| n.to_string_lossy().starts_with('.')), "{tmp:?}");
        break;
    }
    assert!(killed_mid_study, "every kill came after the study had finished");
}

#[test]
fn resume_redoes_truncated_and_missing_parts() {
    let base = temp_dir("damaged");
    let spec = write_spec(&base, SPEC);
    let reference = base.join("reference");
    assert!(run(&spec, &reference, &["--part-runs", "100"]).status.success());
    let out = base.join("damaged");
    assert!(run(&spec, &out, &["--part-runs", "100"]).status.success());
    let p1 = out.join("parts").join("part-00001.parquet");
    let len = std::fs::metadata(&p1).unwrap().len();
    let f = std::fs::OpenOptions::new().write(true).open(&p1).unwrap();
    f.set_len(len / 2).unwrap();
    std::fs::remove_file(out.join("parts").join("part-00003.parquet")).unwrap();
    let o = run(&spec, &out, &["--part-runs", "100", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("kept 4 intact parts"), "{err}");
    assert!(err.contains("part-00001.parquet") && err.contains("not a complete Parquet file"), "{err}");
    assert_eq!(rows(&out), rows(&reference));
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        std::fs::read_to_string(reference.join("summary.json")).unwrap()
    );
}

#[test]
fn resume_refuses_another_spec_seed_or_engine() {
    let base = temp_dir("mismatch");
    let spec = write_spec(&base, SPEC);
    let out = base.join("out");
    assert!(run(&spec, &out, &[]).status.success());
    // Without --resume or --force an existing study is not touched.
    let o = run(&spec, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    let o = run(&spec, &out, &["--resume", "--seed", "12"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("seed 12 vs 11"), "{}", stderr(&o));
    let other = write_spec(&base, &SPEC.replace("duration_ms = 0.02", "duration_ms = 0.03"));
    let o = run(&other, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("spec hash"), "{}", stderr(&o));
    let manifest = out.join("manifest.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let version = format!("\"engine_version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(text.contains(&version));
    std::fs::write(&manifest, text.replace(&version, "\"engine_version\": \"0.0.0-old\"")).unwrap();
    let spec = write_spec(&base, SPEC);
    let o = run(&spec, &out, &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("engine version"), "{}", stderr(&o));
}

#[test]
fn a_write_error_stops_the_study_and_leaves_only_complete_parts() {
    let base = temp_dir("write-error");
    let spec = write_spec(&base, SPEC);
    let out = base.join("out");
    assert!(run(&spec, &out, &["--part-runs", "100"]).status.success());
    // Parts 2.. lost; a directory where part 2 must go: renaming its
    // temporary file there fails.
    for i in 2..6 {
        std::fs::remove_file(out.join("parts").join(format!("part-0000{i}.parquet"))).unwrap();
    }
    std::fs::remove_file(out.join("summary.json")).unwrap();
    std::fs::create_dir_all(out.join("parts").join("part-00002.parquet")).unwrap();
    let o = run(&spec, &out, &["--part-runs", "100", "--resume"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot write") && stderr(&o).contains("part-00002.parquet"), "{}", stderr(&o));
    let names = |d: &std::path::Path| -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    };
    assert_eq!(names(&out.join("parts")), ["part-00000.parquet", "part-00001.parquet", "part-00002.parquet"]);
    assert!(out.join("parts").join("part-00002.parquet").is_dir(), "the obstacle is still a folder");
    assert!(!names(&out).iter().any(|n| n == "summary.json" || n.ends_with(".tmp")), "{:?}", names(&out));
    assert_eq!(rows(&out).len(), 200, "the complete parts read back");
    // Once the fault is gone, --resume completes the study.
    std::fs::remove_dir(out.join("parts").join("part-00002.parquet")).unwrap();
    let o = run(&spec, &out, &["--part-runs", "100", "--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(rows(&out).len(), 600);
}

#[test]
fn bad_arguments_exit_2_and_create_nothing() {
    let base = temp_dir("args");
    let spec = write_spec(&base, SPEC);
    let spec_s = spec.to_str().unwrap();
    let out = base.join("never");
    let out_s = out.to_str().unwrap();
    let a_file = base.join("a-file");
    std::fs::write(&a_file, "x").unwrap();
    let under_file = a_file.join("sub");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["run", spec_s, "--out", out_s, "--runs", "0"], "--runs must be at least 1"),
        (vec!["run", spec_s, "--out", out_s, "--shard", "3/2"], "1 ≤ I ≤ N"),
        (vec!["run", spec_s, "--out", out_s, "--shard", "0/2"], "1 ≤ I ≤ N"),
        (vec!["run", spec_s, "--out", out_s, "--lanes", "3"], "invalid value '3' for '--lanes"),
        (vec!["run", spec_s, "--out", out_s, "--resume", "--force"], "cannot be used with"),
        (vec!["run", spec_s, "--out", out_s, "--part-runs", "0"], "--part-runs"),
        (vec!["run", spec_s, "--out", "/proc/cfp-mc-cannot-be-here"], "cannot create the output folder"),
        (vec!["run", spec_s, "--out", under_file.to_str().unwrap()], "cannot create the output folder"),
        (vec!["summarize", out_s], "no cfp-mc study"),
    ];
    for (args, msg) in cases {
        let o = cfp(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(msg), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} created the output folder");
    }
    assert!(!Path::new("/proc/cfp-mc-cannot-be-here").exists());
    // A bad study file: exit 2, and no results/ folder in the working directory.
    let bad = base.join("bad.toml");
    std::fs::write(&bad, "[study]\nname = \"bad\"\nrunz = 3\n").unwrap();
    let o = Command::new(BIN).current_dir(&base).args(["run", bad.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("runz") && stderr(&o).contains("did you mean"), "{}", stderr(&o));
    assert!(!base.join("results").exists());
}

#[test]
fn shards_add_up_to_the_whole_study() {
    let base = temp_dir("shards");
    let spec = write_spec(&base, SPEC);
    let whole = base.join("whole");
    assert!(run(&spec, &whole, &[]).status.success());
    let sharded = base.join("sharded");
    for i in 1..=3 {
        let shard = format!("{i}/3");
        let o = run(&spec, &sharded, &["--shard", &shard]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(sharded.join(format!("shards/shard-{i}-of-3.json")).exists());
        if i < 3 {
            // Not all shards done: summarize says which runs are missing.
            let o = cfp(&["summarize", sharded.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(1));
            assert!(stderr(&o).contains("runs are missing"), "{}", stderr(&o));
        }
    }
    assert!(!sharded.join("summary.json").exists(), "a shard does not write the study's summary");
    let o = cfp(&["summarize", sharded.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(rows(&sharded), rows(&whole), "the union of the shards is the study, row for row");
    assert_eq!(
        std::fs::read_to_string(sharded.join("summary.json")).unwrap(),
        std::fs::read_to_string(whole.join("summary.json")).unwrap()
    );
    assert!(complete(&sharded));
}

#[test]
fn runs_that_blow_up_are_written_as_diverged_and_leave_their_neighbours_alone() {
    // About half the runs get a trailing-pad stiffness whose mode RK4 cannot
    // follow at dt = 10 ns: they blow up within a few steps, and the per-run
    // RK4 check (docs/model.md §9) marks them `dt_unstable`, the worst status. The same
    // study with the stiffness at its nominal value for every run is the control.
    let study = |stiff: &str| {
        format!(
            "[study]\nname = \"blowup\"\nintegrator = \"rk4\"\nruns = 64\nseed = 5\nduration_ms = 0.05\nsettle_ms = 0.01\n\
             [disk.random]\nwaviness_rms_nm = 0.3\nwaviness_tones = 4\n\
             [vary]\nk_t_n_per_m = {{ dist = \"choice\", values = [3.0e5, {stiff}] }}\n\
             bias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n"
        )
    };
    let base = temp_dir("blowup");
    let bad_spec = base.join("bad.toml");
    std::fs::write(&bad_spec, study("3.0e12")).unwrap();
    let good_spec = base.join("good.toml");
    std::fs::write(&good_spec, study("3.0e5")).unwrap();
    for lanes in ["4", "8"] {
        let (bad, good) = (base.join(format!("bad-{lanes}")), base.join(format!("good-{lanes}")));
        assert!(run(&bad_spec, &bad, &["--lanes", lanes]).status.success());
        assert!(run(&good_spec, &good, &["--lanes", lanes]).status.success());
        let (bad, good) = (rows(&bad), rows(&good));
        let stiff = format!("{:016x}", 3.0e12f64.to_bits());
        let (mut blown, mut same) = (0, 0);
        for (b, g) in bad.iter().zip(&good) {
            if b[3] == stiff {
                assert!(b.contains(&"dt_unstable".to_string()), "run {} should be dt_unstable: {b:?}", b[0]);
                blown += 1;
            } else {
                assert_eq!(b, g, "run {} changed because a neighbour blew up", b[0]);
                same += 1;
            }
        }
        assert!(blown > 10 && same > 10, "{blown} blown up, {same} unaffected");
    }
}
