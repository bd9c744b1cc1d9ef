//! The fourth round's wrong numbers (D2, D5, D9, D10, D16 and the default
//! study's warning): tolerances f64 cannot meet, Sobol indices from too few
//! samples, statuses that disagree with their rates, and warnings that fire
//! only where they measure something.

use super::{arena, cfp, err};

/// A short adaptive study without a disk, with `lines` in `[study]`.
fn adaptive(lines: &str) -> String {
    format!(
        "[study]\nname = \"a\"\nruns = 20\nduration_ms = 0.1\nsettle_ms = 0.05\nintegrator = \"adaptive\"\n{lines}\n\
         [vary]\nlength_mm = {{ dist = \"uniform\", rel = 0.02 }}\n"
    )
}

/// D2: tolerances below what f64 can meet are refused with the limit in
/// the message; a run that exhausts the work bound is `step_limit`, never
/// `diverged`.
#[test]
fn tolerances_at_round_off_are_refused() {
    let d = arena("tolerances");
    for (lines, key, limit) in
        [("rtol = 1e-15\natol_nm = 1e-100", "rtol", "1e-12"), ("rtol = 1e-6\natol_nm = 1e-300", "atol_nm", "1e-9")]
    {
        std::fs::write(d.join("a.toml"), adaptive(lines)).unwrap();
        let o = cfp(&d, &["check", "a.toml", "--no-calibrate"]);
        assert_eq!(o.status.code(), Some(2), "{lines}: {}", err(&o));
        let e = err(&o);
        assert!(e.contains(key) && e.contains(limit) && e.contains("a.toml:"), "{lines}: {e}");
    }
    // At the tightest tolerances allowed the runs still fly, and in time.
    std::fs::write(d.join("a.toml"), adaptive("rtol = 1e-12\natol_nm = 1e-9")).unwrap();
    let o = cfp(&d, &["run", "a.toml", "--out", "st", "--quiet", "--json"]);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["points"][0]["status"]["diverged"], 0, "{v}");
    assert_eq!(v["points"][0]["status"]["step_limit"], 0, "{v}");
}

/// D5: a Sobol study with fewer than 20 base samples is refused, and no
/// index is printed with an interval of no width.
#[test]
fn sobol_with_too_few_base_samples_is_refused() {
    let d = arena("sobol-few");
    let spec = |runs: u64| {
        format!(
            "[study]\nname = \"s\"\nmethod = \"sobol\"\nruns = {runs}\nduration_ms = 0.05\nsettle_ms = 0.02\n\
             [vary]\nlength_mm = {{ dist = \"uniform\", rel = 0.02 }}\nbias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n"
        )
    };
    for runs in [1u64, 2, 19] {
        std::fs::write(d.join("s.toml"), spec(runs)).unwrap();
        let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
        assert_eq!(o.status.code(), Some(2), "runs = {runs}: {}", err(&o));
        assert!(err(&o).contains("at least 20 base samples"), "{}", err(&o));
    }
    std::fs::write(d.join("s.toml"), spec(24)).unwrap();
    let o = cfp(&d, &["run", "s.toml", "--out", "st"]);
    assert!(o.status.success(), "{}", err(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("Sobol indices of pass"), "{text}");
    for line in text.lines() {
        for w in line.split('[').skip(1) {
            if let Some((a, b)) = w.split_once(']').and_then(|(iv, _)| iv.split_once(", ")) {
                assert!(a != b || a.parse::<f64>().is_err(), "a zero-width interval: {line}");
            }
        }
    }
    let o = cfp(&d, &["run", "s.toml", "--out", "st2", "--runs", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
}

/// D10: a run with no flying equilibrium (bias 5 V against a 40 V amplifier)
/// is `unstable`, as docs/model.md §14 says; the status count, the rate and
/// the sentence agree.
#[test]
fn no_equilibrium_is_unstable_everywhere() {
    let d = arena("no-equilibrium");
    let spec = "[study]\nname = \"n\"\nphysics = \"corrected\"\nruns = 20\nduration_ms = 0.1\nsettle_ms = 0.05\n\
                [forces]\nbias_v = 5.0\n[controller]\nv_max_v = 40.0\n\
                [vary]\nlength_mm = { dist = \"uniform\", rel = 0.02 }\n";
    std::fs::write(d.join("n.toml"), spec).unwrap();
    let o = cfp(&d, &["run", "n.toml", "--out", "st"]);
    assert!(o.status.success(), "{}", err(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("no flying equilibrium"), "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("st/summary.json")).unwrap()).unwrap();
    let p = &v["points"][0];
    assert_eq!(p["status"]["unstable"], 20, "{p}");
    assert_eq!(p["status"]["contact"], 0, "{p}");
    assert_eq!(p["unstable_rate"], 1.0, "{p}");
}

/// D9 (case 14): a `[loop]` held over each RK4 step warns in `run` and in
/// `summary.json`, not only in `check`.
#[test]
fn a_loop_held_over_the_step_warns_in_the_run() {
    let d = arena("loop-warn");
    let spec = super::TINY
        .replace("runs = 200", "runs = 20")
        .replace("[vary]\n", "[loop]\nsensor_bandwidth_mhz = 1e6\n[vary]\n");
    std::fs::write(d.join("l.toml"), spec).unwrap();
    let o = cfp(&d, &["run", "l.toml", "--out", "st"]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("warning: [loop] without sample_rate_mhz"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("st/summary.json")).unwrap()).unwrap();
    assert!(v["warnings"][0].as_str().unwrap().contains("dt_ns"), "{v}");
}

/// D16: with no failure the plain Monte Carlo interval starts at 0, not at
/// a round-off rate.
#[test]
fn no_failure_has_a_lower_bound_of_zero() {
    let d = arena("zero-failures");
    let spec = "[study]\nname = \"z\"\nruns = 50\nduration_ms = 0.05\nsettle_ms = 0.02\n\
                [vary]\nlength_mm = { dist = \"uniform\", rel = 0.0001 }\n";
    std::fs::write(d.join("z.toml"), spec).unwrap();
    let o = cfp(&d, &["run", "z.toml", "--out", "st", "--quiet", "--json"]);
    assert!(o.status.success(), "{}", err(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["failure_probability"], 0.0, "{v}");
    assert_eq!(v["failure_probability_ci95"][0], 0.0, "{v}");
}

/// The default study prints no warning; a start that is really in the
/// statistics (from rest, with little settling) still warns.
#[test]
fn the_settling_warning_fires_only_where_the_start_is_in_the_window() {
    let d = arena("settle-warning");
    let o = cfp(&d, &["run", "--out", "default"]);
    assert!(o.status.success(), "{}", err(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned() + &err(&o);
    assert!(!text.contains("warning"), "{text}");
    let rest = "[study]\nname = \"r\"\nphysics = \"corrected\"\nruns = 40\nduration_ms = 0.05\nsettle_ms = 0.01\n\
                start = \"rest\"\nfade_in_ms = 0\n[cantilever]\nzeta_c = 0.01\n[slider]\nzeta_t = 0.01\n\
                [vary]\nlength_mm = { dist = \"uniform\", rel = 0.02 }\n";
    std::fs::write(d.join("r.toml"), rest).unwrap();
    let o = cfp(&d, &["run", "r.toml", "--out", "r"]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("switch-on transient"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}
