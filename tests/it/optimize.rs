//! `cfp-mc optimize`: the search finds what a grid finds with half its runs,
//! the answer is re-checked on fresh draws, a killed search resumes to the
//! same candidates, the thread count changes nothing, and a bad
//! `[optimize]` section is refused whole.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{file_rows, temp_dir};

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

/// The yield-baseline tolerances on the paper's physics, short runs.
fn tolerances(name: &str, runs: u64) -> String {
    format!(
        "[study]\nname = \"{name}\"\nruns = {runs}\nseed = 5\nduration_ms = 0.3\nsettle_ms = 0.1\n\n\
         [disk.random]\nwaviness_rms_nm = 0.3\nwaviness_tones = 8\n\n\
         [controller]\nv_max_v = 40.0\n\n\
         [vary]\n\
         k_t_n_per_m = {{ dist = \"normal\", rel_sd = 0.05, clip = [2.4e5, 3.6e5] }}\n\
         k_l_n_per_m = {{ dist = \"normal\", rel_sd = 0.05, clip = [1.5e5, 2.4e5] }}\n\
         c_l_ns_per_m = {{ dist = \"normal\", rel_sd = 0.10, clip = [0.03, 0.06] }}\n\
         length_mm = {{ dist = \"uniform\", rel = 0.02 }}\n\
         t_pzt_um = {{ dist = \"uniform\", rel = 0.03 }}\n\
         bias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n"
    )
}

fn optimize_text(name: &str, runs: u64, budget: u64) -> String {
    tolerances(name, runs)
        + &format!(
            "\n[optimize]\nobjective = \"yield\"\nkeys = {{ observer_kappa = [1.5, 10.0], lambda_khz = [30.0, 400.0] }}\n\
             runs_per_candidate = {runs}\nbudget_runs = {budget}\n"
        )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn optimize(spec: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(BIN)
        .args(["optimize", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"])
        .args(extra)
        .output()
        .unwrap()
}

fn answer(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("optimize.json")).unwrap()).unwrap()
}

fn candidates(out: &Path) -> Vec<Vec<String>> {
    file_rows(&[out.join("candidates.parquet")])
}

#[test]
fn two_keys_find_the_best_of_an_8_by_8_grid_with_half_its_runs() {
    let dir = temp_dir("optimize-grid");
    let runs = 80;
    // The grid: 64 designs on the same sliders (common random numbers).
    let axis = |lo: f64, hi: f64| {
        (0..8).map(|i| format!("{}", lo + (hi - lo) * i as f64 / 7.0)).collect::<Vec<_>>().join(", ")
    };
    let grid = tolerances("grid", runs)
        + &format!("\n[sweep]\nobserver_kappa = [{}]\nlambda_khz = [{}]\n", axis(1.5, 10.0), axis(30.0, 400.0));
    let grid_spec = write(&dir, "grid", &grid);
    let g = Command::new(BIN)
        .args(["run", grid_spec.to_str().unwrap(), "--out", dir.join("grid").to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(g.status.success(), "{}", String::from_utf8_lossy(&g.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("grid/summary.json")).unwrap()).unwrap();
    let best = summary["points"]
        .as_array()
        .unwrap()
        .iter()
        .max_by(|a, b| a["yield"].as_f64().unwrap().total_cmp(&b["yield"].as_f64().unwrap()))
        .unwrap();
    let (lo, hi) = (best["yield_lo"].as_f64().unwrap(), best["yield_hi"].as_f64().unwrap());
    let grid_runs = 64 * runs;
    // The search, with at most half of the grid's runs, the fresh replicate included.
    let spec = write(&dir, "opt", &optimize_text("opt", runs, grid_runs / 2));
    let o = optimize(&spec, &dir.join("opt"), &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = answer(&dir.join("opt"));
    let chosen = a["best"]["yield"].as_f64().unwrap();
    assert!(a["runs_used"].as_u64().unwrap() <= grid_runs / 2, "{a}");
    assert!(
        lo <= chosen && chosen <= hi,
        "the chosen design's yield on fresh draws, {chosen}, is outside the grid best's interval [{lo}, {hi}] \
         ({best}); answer {a}"
    );
    // The answer is the paired difference against the file as written, on the same fresh sliders.
    let d = &a["paired_difference"];
    let start = a["start"]["yield"].as_f64().unwrap();
    assert!((d["estimate"].as_f64().unwrap() - (chosen - start)).abs() < 1e-12, "{a}");
    assert!(d["ci95"][0].as_f64().unwrap() <= d["estimate"].as_f64().unwrap());
    assert_eq!(a["start"]["keys"]["observer_kappa"].as_f64(), Some(3.0));
    // A key held at a bound of the box is named as such (the box, not the
    // physics, limits the answer there), and no other.
    let notes: Vec<String> =
        a["on_bounds"].as_array().map_or(Vec::new(), |v| v.iter().map(|n| n.as_str().unwrap().to_string()).collect());
    for (key, lo, hi) in [("observer_kappa", 1.5, 10.0), ("lambda_khz", 30.0, 400.0)] {
        let v = a["best"]["keys"][key].as_f64().unwrap();
        let at_bound = (v - lo).abs() <= 1e-3 * (hi - lo) || (v - hi).abs() <= 1e-3 * (hi - lo);
        let named = notes.iter().any(|n| n.starts_with(&format!("{key} is at its")));
        assert_eq!(at_bound, named, "{key} = {v}: {notes:?}");
    }
    let printed = String::from_utf8_lossy(&o.stdout);
    for n in &notes {
        assert!(printed.contains(n.as_str()), "the terminal names {n}: {printed}");
    }
    for f in ["candidates.parquet", "start/summary.json", "best/summary.json", "report/index.html"] {
        assert!(dir.join("opt").join(f).exists(), "{f} missing");
    }
    let page = std::fs::read_to_string(dir.join("opt/report/index.html")).unwrap();
    assert!(page.contains("yield against observer_kappa") && page.contains("yield against candidates run"));
}

#[test]
fn a_killed_search_resumes_to_the_same_candidates_on_any_thread_count() {
    let dir = temp_dir("optimize-resume");
    let spec = write(&dir, "opt", &optimize_text("opt", 12, 12 * 20));
    let whole = dir.join("whole");
    let o = optimize(&spec, &whole, &["--threads", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = candidates(&whole);
    assert!(reference.len() >= 6, "{} candidates", reference.len());
    // Two threads: the same candidates, bit for bit.
    let two = dir.join("two");
    assert!(optimize(&spec, &two, &["--threads", "2"]).status.success());
    assert_eq!(candidates(&two), reference);
    // Kill a search once its third candidate is under way, then resume it.
    let killed = dir.join("killed");
    let mut child = Command::new(BIN)
        .args(["optimize", spec.to_str().unwrap(), "--out", killed.to_str().unwrap(), "--quiet", "--threads", "2"])
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !killed.join("candidates/c0003").exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!killed.join("optimize.json").exists(), "the search finished before it was killed");
    let again = optimize(&spec, &killed, &[]);
    assert!(!again.status.success(), "a second start without --resume must refuse");
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));
    let resumed = optimize(&spec, &killed, &["--resume"]);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    assert_eq!(candidates(&killed), reference);
    let (a, b) = (answer(&whole), answer(&killed));
    assert_eq!(a["best"], b["best"]);
    assert_eq!(a["paired_difference"], b["paired_difference"]);
}

#[test]
fn a_bad_optimize_section_is_refused_whole_with_lines() {
    let dir = temp_dir("optimize-errors");
    let text = tolerances("bad", 10)
        + "\n[sweep]\nzeta_c = [0.0, 0.01]\n\n[optimize]\nobjective = \"p99:v_peek_v\"\n\
           keys = { observer_kapa = [1.0, 5.0], lambda_khz = [400.0, 30.0] }\n\
           constraints = [\"contact_rate < 0.1\"]\nruns_per_candidate = 10\nbudget_runs = 20\n";
    let spec = write(&dir, "bad", &text);
    let o = optimize(&spec, &dir.join("out"), &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    for want in [
        "takes no [sweep]",
        "did you mean `v_peak_v`",
        "did you mean `observer_kappa`",
        "lo < hi",
        "write `quantity <= bound`",
        "budget_runs = 20",
    ] {
        assert!(err.contains(want), "missing {want:?} in\n{err}");
    }
    assert!(err.contains(":27:") || err.contains("line 27"), "errors carry their line:\n{err}");
    assert!(!dir.join("out").exists(), "nothing is written for a refused study");
    // A study without [optimize] says what to do.
    let plain = write(&dir, "plain", &tolerances("plain", 10));
    let o = optimize(&plain, &dir.join("out"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("has no [optimize] section"));
}

#[test]
fn an_outer_choice_searches_each_word_on_its_own() {
    let dir = temp_dir("optimize-choices");
    let text = tolerances("choices", 8)
        + "\n[optimize]\nobjective = \"yield\"\nkeys = { observer_kappa = [1.5, 10.0] }\n\
           choices = { law = [\"paper\", \"boundary_layer\"] }\nconstraints = [\"p99:v_peak_v <= 39\"]\n\
           runs_per_candidate = 8\nbudget_runs = 112\n";
    let spec = write(&dir, "choices", &text);
    let out = dir.join("out");
    let o = optimize(&spec, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = candidates(&out);
    // candidate, generation, law, observer_kappa, …: both words were searched, each from its own start.
    let laws: Vec<&str> = rows.iter().map(|r| r[2].as_str()).collect();
    assert!(laws.contains(&"paper") && laws.contains(&"boundary_layer"), "{laws:?}");
    for law in ["paper", "boundary_layer"] {
        assert!(rows.iter().any(|r| r[1] == "0" && r[2] == law), "generation 0 of {law}");
    }
    let a = answer(&out);
    assert!(a["best"]["keys"]["law"].is_string(), "{a}");
    assert!(a["best"]["constraints"]["p99:v_peak_v <= 39"].is_number(), "{a}");
    assert!(a["runs_used"].as_u64().unwrap() <= 112);
}
