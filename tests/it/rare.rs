//! Rare-event methods on the engine (issue 14): importance sampling and
//! subset simulation against 100,000 plain Monte Carlo runs of the same
//! study at P(fail) ≈ 2·10⁻³; the same rows on any thread count and lane
//! width and after a resume; sequential stopping of plain Monte Carlo; and
//! the study-file rules of `method` and `target_rel_ci`.

use cfp_mc::analysis::Summary;
use cfp_mc::integrate::lanes::LaneWidth;
use cfp_mc::runner::{run_study, Progress, RunOptions};
use cfp_mc::study::{parse_study, Study};

/// Corrected physics, 1 % damping, a 40 V amplifier: a slider fails (mostly
/// by contact) when the bias nears 1 V; 20 µs runs keep 100,000 of them cheap.
const E2E: &str = r#"
[study]
name = "rare-e2e"
physics = "corrected"
runs = 100000
seed = 7
duration_ms = 0.02
settle_ms = 0.0
[cantilever]
zeta_c = 0.01
[slider]
zeta_t = 0.01
[controller]
v_max_v = 40.0
[vary]
k_t_n_per_m = { dist = "normal", rel_sd = 0.05 }
length_mm   = { dist = "normal", rel_sd = 0.01 }
bias_v      = { dist = "normal", mean = 0.5, sd = 0.15 }
"#;

/// `E2E` with `[study]` lines added after the seed (`runs` replaced).
fn with(lines: &str, runs: u64) -> String {
    E2E.replace("runs = 100000\nseed = 7\n", &format!("runs = {runs}\nseed = 7\n{lines}\n"))
}

fn run(text: &str, tag: &str, threads: usize, lanes: usize, part_runs: u64) -> (std::path::PathBuf, Summary) {
    let study: Study = crate::common::study(text);
    let mut opts = RunOptions::for_study(&study);
    opts.out_dir = crate::common::temp_dir(tag);
    opts.threads = Some(threads);
    opts.lanes = Some(LaneWidth::from_lanes(lanes).unwrap());
    opts.part_runs = part_runs;
    opts.progress = Progress::Quiet;
    let rep = run_study(&study, &opts).unwrap_or_else(|e| panic!("{tag}: {e}"));
    let on_disk: Summary =
        serde_json::from_str(&std::fs::read_to_string(opts.out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(on_disk.failure_probability, rep.summary.failure_probability);
    (opts.out_dir, rep.summary)
}

fn overlap(a: [f64; 2], b: [f64; 2]) -> bool {
    a[0] <= b[1] && b[0] <= a[1]
}

#[test]
fn importance_and_subset_agree_with_100k_plain_runs() {
    let (_, mc) = run(E2E, "rare-mc", 2, 8, 16384);
    assert_eq!((mc.method.name(), mc.runs_used), ("mc", 100_000));
    let p = mc.failure_probability;
    assert!((5e-4..5e-3).contains(&p), "the reference is at the 1e-3 level: {p}");
    let (dir, is) = run(&with("method = \"importance\"\ntarget_rel_ci = 0.15", 20_000), "rare-is", 2, 8, 16384);
    let (_, ss) = run(&with("method = \"subset\"", 20_000), "rare-ss", 2, 8, 16384);
    let (form_dir, fo) = run(&with("method = \"form\"\ntarget_rel_ci = 0.15", 20_000), "rare-form", 2, 8, 16384);
    for e in [&is, &ss, &fo] {
        assert!(
            overlap(e.failure_probability_ci95, mc.failure_probability_ci95),
            "{}: {:.3e} {:?} vs plain MC {p:.3e} {:?}",
            e.method.name(),
            e.failure_probability,
            e.failure_probability_ci95,
            mc.failure_probability_ci95
        );
        assert!(e.points.is_empty(), "a rare-event study has no population per point");
    }
    // Importance sampling reaches ±15 % in a fraction of the plain runs.
    assert_eq!(is.stopped_because, cfp_mc::rare::Stop::TargetRelCi);
    assert!(is.runs_used <= 10_000, "{}", is.runs_used);
    let est = is.estimator.as_ref().unwrap();
    assert!(est.equivalent_mc_runs > 5.0 * is.runs_used as f64, "{est:?}");
    let split: f64 = est.by_status.values().sum();
    assert!((split / is.failure_probability - 1.0).abs() < 1e-9, "{:?}", est.by_status);
    let heaviest = est.proposal.iter().max_by(|a, b| a.share.total_cmp(&b.share)).unwrap();
    assert!(heaviest.centre.iter().any(|(k, v)| k == "bias_v" && *v > 0.8), "{:?}", est.proposal);
    // Subset simulation climbs through levels and records them.
    let sse = ss.estimator.as_ref().unwrap();
    assert!(!sse.levels.is_empty() && sse.levels.iter().all(|&c| c < 0.0), "{sse:?}");
    // FORM: the design point of the instability and its importance
    // factors, in a fraction of the runs; a search row traces bit for bit
    // although it ran on run 0's disk.
    let fe = fo.estimator.as_ref().unwrap();
    let f = fe.form.as_ref().expect("FORM's answers");
    assert_eq!(f.mode.as_deref(), Some("stability"), "{f:?}");
    assert!(
        f.p_sorm.is_some_and(|p| p > 0.0 && (p / fo.failure_probability).ln().abs() < 0.5),
        "{f:?} vs {}",
        fo.failure_probability
    );
    let d = fe.failures.as_ref().unwrap();
    assert_eq!(d.basis, "design point");
    let factor = |k: &str| d.importance.iter().find(|(n, _)| n == k).unwrap().1;
    assert!(factor("k_t_n_per_m") > 0.3 && factor("bias_v") > 0.3, "{d:?}");
    assert!(fo.runs_used <= 10_000, "{}", fo.runs_used);
    trace_matches_row(&form_dir, 3);
    // Every row records its stage, level, weight and badness; the weights
    // of the draws reproduce the estimate.
    let rows = crate::common::rows(&dir);
    assert_eq!(rows.len() as u64, is.runs_used);
    let names = cfp_mc::store::parquet::RARE_COLUMNS;
    let schema = first_schema(&dir);
    let col = |n: &str| schema.iter().position(|c| c == n).unwrap();
    let (level, weight, badness) = (col(names[1]), col(names[2]), col(names[3]));
    let f = |s: &str| f64::from_bits(u64::from_str_radix(s, 16).unwrap());
    let drawn: Vec<_> = rows.iter().filter(|r| r[level] == "1").collect();
    assert!(rows.iter().filter(|r| r[level] == "0").all(|r| r[weight] == "null"), "search rows carry no weight");
    let sum: f64 = drawn.iter().filter(|r| f(&r[badness]) >= 0.0).map(|r| f(&r[weight])).sum();
    let estimate = sum / drawn.len() as f64;
    assert!((estimate / is.failure_probability - 1.0).abs() < 1e-9, "{estimate} vs {}", is.failure_probability);
    // A failing draw traced from the folder is its row, bit for bit (from
    // its `u_<key>` columns): the printed statistics equal the row's.
    let failing = drawn.iter().find(|r| f(&r[badness]) >= 0.0).expect("a failing draw");
    trace_matches_row(&dir, failing[0].parse().unwrap());
    // The report shows the estimate and its history, and draws no yields
    // from rows that are not the slider population.
    let report = cfp_mc::report::page::write_report(&dir).unwrap();
    assert_eq!(report.figures, vec!["failure_estimate.svg".to_string()]);
    let html = std::fs::read_to_string(&report.index).unwrap();
    assert!(html.contains("P(fail) = ") && html.contains("not draws of the slider population"), "{html}");
}

/// `cfp-mc trace <dir> --run-id <id>` prints the statistics of the row.
fn trace_matches_row(dir: &std::path::Path, id: u64) {
    let rows = crate::common::rows(dir);
    let schema = first_schema(dir);
    let col = |n: &str| schema.iter().position(|c| c == n).unwrap();
    let f = |s: &str| f64::from_bits(u64::from_str_radix(s, 16).unwrap());
    let row = rows.iter().find(|r| r[0] == id.to_string()).expect("the row");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cfp-mc"))
        .args(["trace", dir.to_str().unwrap(), "--run-id", &id.to_string()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains(&format!("{:<20} {}", "status", row[col("status")])), "{text}");
    for name in ["fhm_max_abs_nm", "gap_min_nm", "v_peak_v", "margin_per_s"] {
        let want = format!("{name:<20} {:.6}", f(&row[col(name)]));
        assert!(text.contains(&want), "run {id}: {want} not in\n{text}");
    }
}

fn first_schema(dir: &std::path::Path) -> Vec<String> {
    let f = std::fs::File::open(dir.join("parts/part-00000.parquet")).unwrap();
    let b = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f).unwrap();
    b.schema().fields().iter().map(|f| f.name().to_string()).collect()
}

#[test]
fn rare_rows_are_the_same_on_any_threads_and_lanes_and_after_a_resume() {
    for method in ["importance", "subset", "form"] {
        let text = with(&format!("method = \"{method}\"\nlevel_runs = 200"), 1500);
        let (a, sa) = run(&text, &format!("{method}-t1"), 1, 4, 16384);
        let (b, sb) = run(&text, &format!("{method}-t2"), 2, 8, 16384);
        assert_eq!(crate::common::rows(&a), crate::common::rows(&b), "{method}");
        assert_eq!(sa, sb, "{method}");
        // Lose the later parts, as a killed run would, and resume.
        let mut parts: Vec<_> = std::fs::read_dir(b.join("parts")).unwrap().flatten().map(|e| e.path()).collect();
        parts.sort();
        assert!(parts.len() >= 3, "{method}: {} parts", parts.len());
        for p in &parts[parts.len() / 2..] {
            std::fs::remove_file(p).unwrap();
        }
        let study = crate::common::study(&text);
        let opts = RunOptions {
            out_dir: b.clone(),
            threads: Some(2),
            existing: cfp_mc::runner::Existing::Resume,
            progress: Progress::Quiet,
            ..RunOptions::for_study(&study)
        };
        let rep = run_study(&study, &opts).unwrap();
        assert_eq!(rep.kept_parts as usize, parts.len() / 2, "{method}");
        assert_eq!(crate::common::rows(&a), crate::common::rows(&b), "{method} resumed");
        assert_eq!(rep.summary, sa, "{method} resumed");
    }
}

#[test]
fn plain_monte_carlo_stops_once_its_interval_is_tight() {
    let text = with("target_rel_ci = 0.5", 100_000);
    let (a, s1) = run(&text, "mc-stop-1", 1, 4, 2000);
    let (b, s2) = run(&text, "mc-stop-2", 2, 8, 2000);
    assert_eq!(s1, s2);
    assert_eq!(crate::common::rows(&a), crate::common::rows(&b));
    assert_eq!(s1.stopped_because, cfp_mc::rare::Stop::TargetRelCi);
    assert!(s1.runs_used < 100_000 && s1.runs_used % 2000 == 0, "{}", s1.runs_used);
    let [lo, hi] = s1.failure_probability_ci95;
    assert!((hi - lo) / 2.0 <= 0.5 * s1.failure_probability);
    let h = &s1.estimator.as_ref().unwrap().history;
    assert_eq!(h.len() as u64, s1.runs_used / 2000);
    assert!(
        h.iter().rev().skip(1).all(|p| (p.ci95[1] - p.ci95[0]) / 2.0 > 0.5 * p.probability),
        "stopped at the first"
    );
    // Without a target the whole budget runs and says so.
    let (_, s3) = run(&with("", 4000), "mc-nostop", 2, 8, 2000);
    assert_eq!((s3.stopped_because.name(), s3.runs_used), ("complete", 4000));
}

#[test]
fn the_study_file_rules_of_method_and_target() {
    let bad = |lines: &str, extra: &str| -> String {
        let text = with(lines, 1000) + extra;
        match parse_study(&text, "s.toml") {
            Ok(_) => panic!("accepted: {lines} {extra}"),
            Err(e) => e.to_string(),
        }
    };
    assert!(bad("method = \"mcmc\"", "").contains("importance"), "lists the methods");
    assert!(bad("target_rel_ci = 0", "").contains("(0, 1]"));
    assert!(bad("method = \"subset\"\nlevel_runs = 155", "").contains("multiple of 10"));
    assert!(bad("method = \"subset\"", "[sweep]\nbias_v = [0.0, 1.0]\n").contains("remove [sweep]"));
    assert!(bad("target_rel_ci = 0.2", "[sweep]\nzeta_c = [0.01, 0.02]\n").contains("own study"));
    assert!(bad("method = \"importance\"", "[output]\ntrace_runs = [0]\n").contains("trace_runs"));
    let no_vary = E2E[..E2E.find("[vary]").unwrap()].replace("seed = 7\n", "seed = 7\nmethod = \"subset\"\n");
    assert!(parse_study(&no_vary, "s").unwrap_err().to_string().contains("there are none"));
    // A shard of a study that decides as it goes is refused before anything is written.
    let study = crate::common::study(&with("method = \"importance\"", 1000));
    let out = crate::common::temp_dir("rare-shard").join("x");
    let opts = RunOptions {
        out_dir: out.clone(),
        shard: Some(cfp_mc::store::Shard { index: 1, count: 2 }),
        progress: Progress::Quiet,
        ..RunOptions::for_study(&study)
    };
    let err = run_study(&study, &opts).unwrap_err().to_string();
    assert!(err.contains("cannot be split into shards") && !out.exists(), "{err}");
}

#[test]
fn check_names_the_method_and_its_stopping_rule() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_cfp-mc"))
        .args(["check", "specs/rare-failure.toml"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("method     importance: at most 50000 runs") && out.contains("within ±10 %"), "{out}");
}
