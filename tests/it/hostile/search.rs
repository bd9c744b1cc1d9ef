//! The fourth round's attacks on `cfp-mc optimize` (D1, D3, D4, D6): a
//! search keeps its folder to itself, and a search that cannot mean what
//! it says is refused before it runs.

use super::{arena, cfp, err};

/// A small adaptive search (the round's `k.toml`, shortened).
fn search_spec(runs_per_candidate: u64, budget: u64) -> String {
    format!(
        "[study]\nname = \"k\"\nruns = 40\nduration_ms = 0.2\nsettle_ms = 0.1\nintegrator = \"adaptive\"\n\
         [vary]\nlength_mm = {{ dist = \"uniform\", rel = 0.02 }}\nbias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n\
         [optimize]\nobjective = \"yield\"\nkeys = {{ observer_kappa = [1.5, 10.0], lambda_khz = [30.0, 400.0] }}\n\
         constraints = [\"p99:v_peak_v <= 3\"]\nruns_per_candidate = {runs_per_candidate}\nbudget_runs = {budget}\n"
    )
}

/// D1: a second search, a `--force` and a `--resume` into a folder a search
/// is running in are refused (exit 2, naming the holder), and the running
/// search keeps every candidate folder it lists.
#[test]
fn a_running_search_keeps_its_folder() {
    let d = arena("search-lock");
    std::fs::write(d.join("k.toml"), search_spec(40, 1600)).unwrap();
    let mut first = std::process::Command::new(super::bin())
        .current_dir(&d)
        .args(["optimize", "k.toml", "--out", "K", "--quiet"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Until the search has begun writing its candidates.
    let begun = std::time::Instant::now();
    while !d.join("K/candidates").exists() && begun.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let mut refused = 0;
    for extra in [None, Some("--force"), Some("--resume")] {
        let mut args = vec!["optimize", "k.toml", "--out", "K", "--quiet"];
        args.extend(extra);
        let o = cfp(&d, &args);
        if first.try_wait().unwrap().is_some() {
            break; // it finished first: nothing left to attack
        }
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", err(&o));
        assert!(err(&o).contains("being written by cfp-mc pid"), "{extra:?}: {}", err(&o));
        refused += 1;
    }
    let status = first.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(first.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(status.success(), "{stderr}");
    assert!(refused >= 1, "the search finished before any attack");
    // Every candidate it lists is still there, with its rows.
    let rows = crate::common::file_rows(&[d.join("K/candidates.parquet")]);
    assert!(!rows.is_empty());
    for i in 0..rows.len() {
        let folder = d.join(format!("K/candidates/c{i:04}"));
        assert!(folder.join("summary.json").is_file(), "{} is gone", folder.display());
    }
}

/// D3: a searched key that `[vary]` draws on an absolute range (or by
/// choice, or about a mean or median of its own) is refused, naming both lines.
#[test]
fn a_search_key_drawn_apart_from_its_nominal_is_refused() {
    let d = arena("search-absolute");
    for (draw, word) in [
        ("{ dist = \"uniform\", lo = 0.0, hi = 1.0 }", "lo/hi"),
        ("{ dist = \"normal\", mean = 0.5, sd = 0.1 }", "mean"),
        ("{ dist = \"lognormal\", median = 0.5, sigma = 0.1 }", "median"),
        ("{ dist = \"choice\", values = [0.2, 0.8] }", "choice"),
    ] {
        let spec = format!(
            "[study]\nname = \"b\"\nruns = 20\nduration_ms = 0.1\nsettle_ms = 0.05\n[vary]\nbias_v = {draw}\n\
             [optimize]\nkeys = {{ bias_v = [0.0, 1.0] }}\nruns_per_candidate = 20\nbudget_runs = 400\n"
        );
        std::fs::write(d.join("b.toml"), spec).unwrap();
        let o = cfp(&d, &["check", "b.toml", "--no-calibrate"]);
        assert_eq!(o.status.code(), Some(2), "{draw}: {}", err(&o));
        let e = err(&o);
        assert!(e.contains("b.toml:9:") && e.contains("line 7") && e.contains(word), "{draw}: {e}");
    }
    // Drawn about its nominal, the same key is a search.
    let spec = "[study]\nname = \"b\"\nruns = 20\nduration_ms = 0.1\nsettle_ms = 0.05\n[vary]\n\
                bias_v = { dist = \"normal\", sd = 0.05 }\n[optimize]\nkeys = { bias_v = [0.1, 1.0] }\n\
                runs_per_candidate = 20\nbudget_runs = 400\n";
    std::fs::write(d.join("b.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "b.toml", "--no-calibrate"]);
    assert!(o.status.success(), "{}", err(&o));
}

/// D4 and D6: objectives on columns that are null when nothing happens,
/// and constraints no design can meet, are refused at parse time.
#[test]
fn objectives_and_constraints_that_cannot_rank_are_refused() {
    let d = arena("search-objective");
    let base = search_spec(40, 400);
    for (from, to, needle) in [
        ("objective = \"yield\"", "objective = \"mean:first_contact_us\"", "first_contact_us"),
        ("objective = \"yield\"", "objective = \"p90:diverged_at_us\"", "diverged_at_us"),
        ("\"p99:v_peak_v <= 3\"", "\"p99:v_peak_v <= nan\"", "finite"),
        ("\"p99:v_peak_v <= 3\"", "\"yield >= 2\"", "[0, 1]"),
        ("\"p99:v_peak_v <= 3\"", "\"contact_rate <= -0.1\"", "[0, 1]"),
    ] {
        std::fs::write(d.join("k.toml"), base.replace(from, to)).unwrap();
        let o = cfp(&d, &["check", "k.toml", "--no-calibrate"]);
        assert_eq!(o.status.code(), Some(2), "{to}: {}", err(&o));
        assert!(err(&o).contains(needle) && err(&o).contains("k.toml:"), "{to}: {}", err(&o));
    }
}
