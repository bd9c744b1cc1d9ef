//! Wrong answers accepted silently: every reader verifies the rows it uses,
//! estimates stay probabilities, and inputs that cannot mean what they say
//! are refused (cases 7, 8, 12, 13, 15, 17, 20, 31, 33).

use super::{arena, cfp, err};

/// Case 7: `compare` pairs rows by run id and verifies both folders.
#[test]
fn compare_verifies_the_parts_and_pairs_by_run_id() {
    let d = arena("compare");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "a", "--quiet", "--part-runs", "50"]).status.success());
    let o = std::process::Command::new("cp").args(["-a", "a", "b"]).current_dir(&d).status().unwrap();
    assert!(o.success());
    let same = cfp(&d, &["compare", "a", "b", "--json"]);
    assert!(same.status.success(), "{}", err(&same));
    let v: serde_json::Value = serde_json::from_slice(&same.stdout).unwrap();
    assert_eq!(v["points"][0]["lost"], 0, "{v}");
    assert_eq!(v["points"][0]["gained"], 0, "{v}");
    std::fs::remove_file(d.join("b/parts/part-00001.parquet")).unwrap();
    let o = cfp(&d, &["compare", "a", "b"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("part-00001"), "{}", err(&o));
}

/// Cases 8 and 17: `report`, `trace <folder>` and `summarize` refuse a
/// folder whose manifest no longer vouches for it (an edited spec, a part
/// without its digest).
#[test]
fn readers_refuse_an_edited_manifest() {
    let d = arena("edited");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"]).status.success());
    let path = d.join("st/manifest.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    let spec = m["spec"].as_str().unwrap().replace("rel = 0.02", "rel = 0.2");
    m["spec"] = serde_json::Value::String(spec);
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    for args in [vec!["report", "st"], vec!["trace", "st", "--run-id", "3", "--out", "t.parquet"]] {
        let o = cfp(&d, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", err(&o));
        assert!(err(&o).contains("spec_hash"), "{args:?}: {}", err(&o));
    }
    std::fs::write(&path, &text).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["parts"][0]["digest"] = serde_json::Value::String(String::new());
    std::fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let o = cfp(&d, &["summarize", "st"]);
    assert_ne!(o.status.code(), Some(0), "{}", err(&o));
    assert!(err(&o).contains("no digest"), "{}", err(&o));
}

/// A rare-event spec of `tiny` with `lines` in `[study]`.
fn rare(lines: &str) -> String {
    super::TINY.replace("runs = 200\n", &format!("runs = 100\n{lines}\n"))
}

/// Case 12: subset simulation keeps to its `runs` budget.
#[test]
fn subset_simulation_keeps_to_its_budget() {
    let d = arena("subset-budget");
    for runs in [100u64, 300] {
        // Failures about 4σ out (a cantilever 0.2 % short is unstable): several levels.
        let spec = rare("method = \"subset\"\nlevel_runs = 100")
            .replace("runs = 100\n", &format!("runs = {runs}\n"))
            .replace("{ dist = \"uniform\", rel = 0.02 }", "{ dist = \"normal\", mean = 0.505, sd = 0.0012 }");
        std::fs::write(d.join("s.toml"), spec).unwrap();
        let o = cfp(&d, &["run", "s.toml", "--out", &format!("s{runs}"), "--quiet", "--json"]);
        assert!(o.status.success(), "{}", err(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(v["runs_used"].as_u64().unwrap() <= runs, "budget {runs}: {}", v["runs_used"]);
    }
}

/// Case 13: a method that meets no failure reports an upper bound, and one
/// where everything fails stays a probability.
#[test]
fn rare_estimates_at_the_extremes_are_bounds() {
    let d = arena("extremes");
    // Nothing fails: the nominal paper slider with no tolerance to speak of.
    let none = "[study]\nname = \"n\"\nruns = 200\nmethod = \"importance\"\nlevel_runs = 100\nduration_ms = 0.02\n\
                settle_ms = 0.01\n[vary]\nk_t_n_per_m = { dist = \"normal\", rel_sd = 1e-6 }\n";
    // Everything fails: the passive slider with forces snaps in (docs/model.md §11).
    let all = format!("{none}[controller]\nenabled = false\n");
    for (tag, spec, p) in [("none", none.to_string(), 0.0), ("all", all, 1.0)] {
        std::fs::write(d.join("s.toml"), spec).unwrap();
        let o = cfp(&d, &["run", "s.toml", "--out", tag, "--quiet", "--json"]);
        assert!(o.status.success(), "{tag}: {}", err(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let (got, lo, hi) = (
            v["failure_probability"].as_f64().unwrap(),
            v["failure_probability_ci95"][0].as_f64().unwrap(),
            v["failure_probability_ci95"][1].as_f64().unwrap(),
        );
        assert_eq!(got, p, "{tag}");
        assert!((0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi) && lo < hi, "{tag}: [{lo}, {hi}]");
    }
}

/// Case 15: a whole-number key drawn from a continuous distribution is
/// refused.
#[test]
fn a_whole_number_key_cannot_be_drawn_continuously() {
    let d = arena("whole");
    let spec = super::TINY.replace(
        "[vary]\n",
        "[disk.random]\nwaviness_rms_nm = 0.3\n[vary]\nwaviness_tones = { dist = \"uniform\", lo = 4, hi = 16 }\n",
    );
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("whole numbers") && err(&o).contains(":9:"), "{}", err(&o));
}

/// Case 20: an integral corner too slow to mean anything is refused by its
/// range, not marked `unstable` run by run.
#[test]
fn an_integral_corner_below_its_range_is_refused() {
    let d = arena("integral");
    let spec = super::TINY.replace("[vary]\n", "[controller]\nlaw = \"integral\"\nintegral_khz = 1e-6\n[vary]\n");
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("integral_khz"), "{}", err(&o));
    // At its lowest valid value, the sliders keep their margins.
    let spec = super::TINY.replace("[vary]\n", "[controller]\nlaw = \"integral\"\nintegral_khz = 0.1\n[vary]\n");
    std::fs::write(d.join("s.toml"), spec.replace("runs = 200", "runs = 8")).unwrap();
    let o = cfp(&d, &["run", "s.toml", "--out", "st", "--quiet", "--json"]);
    assert!(o.status.success(), "{}", err(&o));
    let cols = cfp_mc::store::table::read_columns(&d.join("st/parts"), &["margin_per_s"], usize::MAX).unwrap();
    assert!(cols.get("margin_per_s").iter().all(|m| m.is_finite()), "{:?}", cols.get("margin_per_s"));
}

/// Case 14: a `[loop]` without a sample rate is held over each step, so its
/// answer depends on `dt_ns`: `check` says so.
#[test]
fn a_loop_held_over_each_step_is_flagged() {
    let d = arena("loop-dt");
    let spec = format!("{}[loop]\nsensor_bandwidth_mhz = 1e6\n", super::TINY);
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "s.toml", "--json", "--no-calibrate"]);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let w = v["warnings"].to_string();
    assert!(w.contains("depend on dt_ns") && w.contains("sample_rate_mhz"), "{w}");
}

/// Case 28: a law's own key under another law is refused, as
/// `[calibration]` without its design is.
#[test]
fn a_key_of_another_law_is_refused() {
    let d = arena("law-keys");
    let spec = super::TINY.replace("[vary]\n", "[controller]\nlaw = \"paper\"\nintegral_khz = 10\n[vary]\n");
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("integral_khz applies to law = \"integral\""), "{}", err(&o));
    // Swept, the law that uses it is in the study: accepted.
    let spec = super::TINY
        .replace("[vary]\n", "[controller]\nintegral_khz = 10\n[sweep]\nlaw = [\"paper\", \"integral\"]\n[vary]\n");
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert!(o.status.success(), "{}", err(&o));
}

/// Case 32: a tolerance range that allows a slider with no body (its tip
/// heavier than itself, under `less_tip`) is refused, naming the corner.
#[test]
fn a_tolerance_range_that_allows_no_body_is_refused() {
    let d = arena("no-body");
    let spec = "[study]\nname = \"b\"\nruns = 20\nduration_ms = 0.05\nsettle_ms = 0.02\n\
                [slider]\nbody_mass = \"less_tip\"\nmass_kg = 7e-8\n[cantilever]\ntip_mass = \"beam\"\n\
                [vary]\nlength_mm = { dist = \"uniform\", lo = 0.5, hi = 0.6 }\n";
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("length_mm = 0.6") && err(&o).contains("no body"), "{}", err(&o));
}

/// Case 33: fast observers are designed. `observer_kappa = 8` with
/// `lambda_khz = 30` was refused by an eigenvalue check that could not
/// resolve the poles of a strongly non-normal `A - L C`; up to κ = 12 on
/// both physics `check` now designs it and prints the placed poles.
#[test]
fn a_fast_observer_is_designed() {
    let d = arena("fast-observer");
    for physics in ["paper", "corrected"] {
        for kappa in ["8", "12"] {
            let spec = format!(
                "[study]\nname = \"k\"\nphysics = \"{physics}\"\nruns = 4\nduration_ms = 0.05\nsettle_ms = 0.02\n\
                 [controller]\nobserver_kappa = {kappa}\nlambda_khz = 30\n"
            );
            std::fs::write(d.join("s.toml"), spec).unwrap();
            let o = cfp(&d, &["check", "s.toml"]);
            assert!(o.status.success(), "{physics} κ {kappa}: {}", err(&o));
            let out = String::from_utf8_lossy(&o.stdout);
            assert!(out.contains("observer    poles"), "{physics} κ {kappa}: {out}");
        }
    }
}
