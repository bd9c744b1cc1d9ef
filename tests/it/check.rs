//! `cfp-mc check`: the same validation as `run`, and what a study will do.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

#[test]
fn check_reports_what_the_study_will_run() {
    // The shipped sweep names no integrator: the adaptive default.
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/bias-sweep.toml");
    let o = Command::new(BIN).args(["check", shipped, "--json", "--no-calibrate"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["integrator"], "adaptive");
    // The same study pinned to RK4.
    let dir = std::env::temp_dir().join(format!("cfp-mc-check-rk4-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let pinned = dir.join("bias-sweep.toml");
    let text = std::fs::read_to_string(shipped).unwrap().replacen("[study]\n", "[study]\nintegrator = \"rk4\"\n", 1);
    std::fs::write(&pinned, text).unwrap();
    let spec = pinned.to_str().unwrap();
    let o = Command::new(BIN).args(["check", spec, "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["points"], 5);
    assert_eq!(v["runs_total"], 2500);
    assert_eq!(v["integrator"], "rk4");
    assert_eq!(v["lane_steps"].as_u64().unwrap(), 2500 * v["steps_per_run"].as_f64().unwrap() as u64);
    assert_eq!(v["swept"][0], "bias_v");
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 3);
    assert!((modes[0]["f_khz"].as_f64().unwrap() - 68.8).abs() < 0.1, "{modes:?}");
    assert_eq!(v["observer_poles"].as_array().unwrap().len(), 6);
    let margin = v["rk4"]["margin"].as_f64().unwrap();
    assert!(margin > 1.0 && v["rk4"]["dt_max_s"].as_f64().unwrap() > 1e-8, "{}", v["rk4"]);
    assert!(v["cantilever"]["k_c_n_per_m"].as_f64().unwrap() > 1e6);
    // Simulated run time per wall second: more than 1 ms of run per second.
    assert!(v["calibration_run_seconds_per_s"].as_f64().unwrap() > 1e-3);
    assert!(v["estimated_seconds"].as_f64().unwrap() > 0.0);
    // The text form names the same things.
    let o = Command::new(BIN).args(["check", spec, "--no-calibrate"]).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    for want in ["valid", "5 sweep points × 500 runs = 2500 runs", "swept      bias_v", "[cantilever]", "RK4", "margin"]
    {
        assert!(text.contains(want), "missing {want:?} in\n{text}");
    }
}

#[test]
fn check_rejects_what_run_rejects() {
    let dir = std::env::temp_dir().join(format!("cfp-mc-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[study]\nname = \"x\"\nruns = 10\nduration_ms = 0.1\nsettle_ms = 0.2\n[slider]\nk_t = 3\n")
        .unwrap();
    let check = Command::new(BIN).args(["check", bad.to_str().unwrap()]).output().unwrap();
    let run = Command::new(BIN).current_dir(&dir).args(["run", bad.to_str().unwrap()]).output().unwrap();
    assert_eq!(check.status.code(), Some(2));
    assert_eq!(run.status.code(), Some(2));
    assert_eq!(check.stderr, run.stderr, "check and run report the same errors");
    let err = String::from_utf8_lossy(&check.stderr);
    assert!(err.contains("settle_ms") && err.contains("k_t"), "{err}");
}

#[test]
fn check_warns_without_an_amplifier_limit() {
    // The amplifier warnings of `check` on `spec`.
    let warnings = |spec: &str| -> Vec<String> { amplifier(&check_warnings(spec)) };
    let w = warnings(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/margin-map.toml"));
    assert_eq!(w.len(), 1, "{w:?}");
    // The shipped yield studies set a limit.
    for spec in ["default", "yield-baseline", "yield-physical", "bias-sweep"] {
        let w = warnings(&format!("{}/specs/{spec}.toml", env!("CARGO_MANIFEST_DIR")));
        assert!(w.is_empty(), "{spec}: {w:?}");
    }
    let dir = std::env::temp_dir().join(format!("cfp-mc-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let limited = dir.join("limited.toml");
    std::fs::write(&limited, "[study]\nname = \"l\"\n[controller]\nv_max_v = 20.0\n").unwrap();
    let o = Command::new(BIN).args(["check", limited.to_str().unwrap(), "--json", "--no-calibrate"]).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let all: Vec<String> = v["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_string()).collect();
    assert!(amplifier(&all).is_empty(), "{all:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `check --json --no-calibrate`'s warnings on `spec`.
fn check_warnings(spec: &str) -> Vec<String> {
    let o = Command::new(BIN).args(["check", spec, "--json", "--no-calibrate"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_string()).collect()
}

/// The warnings about the amplifier limit among `w`.
fn amplifier(w: &[String]) -> Vec<String> {
    w.iter().filter(|w| w.contains("v_max_v")).cloned().collect()
}

/// `check` says when the statistics start before the slowest sliders have
/// settled (3/margin > settle_ms for a share of the draws), and not when
/// they start late enough.
#[test]
fn check_warns_when_settle_ms_is_shorter_than_the_sliders_settle() {
    let dir = std::env::temp_dir().join(format!("cfp-mc-check-settle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // With the disk arriving as a step (no fade-in) the start's transient
    // decays at the margin; a raised-cosine ramp leaks little of it into
    // the slider's 127 kHz mode (docs/guide.md).
    let spec = |settle: f64, fade: f64| {
        let p = dir.join(format!("s{settle}-{fade}.toml"));
        std::fs::write(
            &p,
            format!(
                "[study]\nname = \"s\"\nruns = 64\nphysics = \"corrected\"\nduration_ms = {}\nsettle_ms = {settle}\n\
                 fade_in_ms = {fade}\n\
                 [cantilever]\nzeta_c = 0.01\n[slider]\nzeta_t = 0.01\n[controller]\nv_max_v = 40.0\n\
                 [vary]\nlength_mm = {{ dist = \"uniform\", rel = 0.005 }}\n",
                settle + 0.1
            ),
        )
        .unwrap();
        check_warnings(p.to_str().unwrap())
    };
    let settle = |w: &[String]| w.iter().filter(|w| w.contains("switch-on transient")).count();
    let short = spec(0.05, 0.0);
    assert_eq!(settle(&short), 1, "{short:?}");
    assert!(short[0].contains("settle_ms = 0.05"), "{short:?}");
    let long = spec(2.0, 0.0);
    assert_eq!(settle(&long), 0, "{long:?}");
    let ramped = spec(0.05, 0.025);
    assert_eq!(settle(&ramped), 0, "{ramped:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_shows_the_search_of_an_optimize_study_and_the_design_of_a_sobol_study() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/optimize-corrected.toml");
    let o = Command::new(BIN).args(["check", spec, "--no-calibrate"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("optimize   maximise yield over") && text.contains("subject to p99:v_peak_v <= 36"),
        "{text}"
    );
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/sobol-physical.toml");
    let o = Command::new(BIN).args(["check", spec, "--no-calibrate", "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["runs_total"], 2000 * 11);
    assert_eq!(v["sobol"]["blocks"], 11);
    assert_eq!(v["sobol"]["groups"].as_array().unwrap().last().unwrap(), "disk");
    // A traced run may be any run of the design, not only one of the first N.
    let dir = crate::common::temp_dir("check-sobol-trace");
    let text = std::fs::read_to_string(spec).unwrap().replacen("runs = 2000", "runs = 20", 1)
        + "\n[output]\ntrace_runs = [100]\n";
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    let o = Command::new(BIN).args(["check", p.to_str().unwrap(), "--no-calibrate"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
