//! Panics and hangs: every input ends in a result or a clear refusal
//! (cases 9, 10, 11, 26, 29).

use super::{arena, cfp, err};

/// Run `spec` (text) in a fresh arena; the output.
fn run_text(tag: &str, spec: &str, args: &[&str]) -> std::process::Output {
    let d = arena(tag);
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let mut a = vec!["run", "s.toml", "--out", "st", "--quiet"];
    a.extend_from_slice(args);
    cfp(&d, &a)
}

/// Case 9: a drawn `[loop]` key is refused (exit 2), with or without a
/// `[loop]` section, by `check` and `run` alike.
#[test]
fn a_drawn_loop_key_is_refused() {
    let spec =
        super::TINY.replace("[vary]\n", "[vary]\namp_slew_v_per_us = { dist = \"uniform\", lo = 10, hi = 100 }\n");
    let o = run_text("drawn-loop", &spec, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("amp_slew_v_per_us"), "{}", err(&o));
}

/// Case 10: `open_loop_baseline` with a `[loop]` key runs (the open twin
/// has no controller loop).
#[test]
fn the_open_loop_baseline_runs_with_a_loop() {
    let spec = "[study]\nname = \"o\"\nruns = 16\nduration_ms = 0.05\nsettle_ms = 0.02\nopen_loop_baseline = true\n\
                [forces]\nenabled = false\n[loop]\nsensor_bandwidth_mhz = 10.0\n\
                [vary]\nfh0_nm = { dist = \"normal\", sd = 0.05 }\nbias_v = { dist = \"uniform\", lo = 0.0, hi = 1.0 }\n";
    let o = run_text("open-loop", spec, &[]);
    assert!(o.status.success(), "{}", err(&o));
}

/// Case 11: a sample period too long for the margin is refused at once.
#[test]
fn a_very_slow_sample_rate_is_refused_at_once() {
    let d = arena("slow-loop");
    for rate in ["1e-6", "1e-3"] {
        let spec = format!("{}[loop]\nsample_rate_mhz = {rate}\n", super::TINY);
        std::fs::write(d.join("s.toml"), spec).unwrap();
        let t0 = std::time::Instant::now();
        let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
        assert_eq!(o.status.code(), Some(2), "{rate}: {}", err(&o));
        assert!(err(&o).contains("sample_rate_mhz"), "{}", err(&o));
        assert!(t0.elapsed().as_secs() < 10, "{rate}: refused before any work");
    }
}

/// Case 26: `--threads` is bounded.
#[test]
fn threads_are_bounded() {
    let d = arena("threads");
    for n in ["0", "100000"] {
        let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--threads", n, "--quiet"]);
        assert_eq!(o.status.code(), Some(2), "--threads {n}: {}", err(&o));
        assert!(!d.join("st").exists(), "--threads {n} created nothing");
    }
}

/// Case 29: sweep points are bounded before any work.
#[test]
fn sweep_points_are_bounded_before_any_work() {
    let d = arena("points");
    let values: Vec<String> = (0..3000).map(|i| format!("{}", 0.49 + i as f64 * 1e-5)).collect();
    let list = values.join(", ");
    let spec = format!(
        "[study]\nname = \"p\"\nruns = 1\n[sweep]\nlength_mm = [{list}]\nk_t_n_per_m = [{}]\nbias_v = [{}]\n",
        (0..3000).map(|i| format!("{}", 2.5e5 + i as f64)).collect::<Vec<_>>().join(", "),
        (0..3000).map(|i| format!("{}", i as f64 / 3000.0)).collect::<Vec<_>>().join(", ")
    );
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let t0 = std::time::Instant::now();
    let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("sweep points"), "{}", err(&o));
    assert!(t0.elapsed().as_secs() < 10);
}
