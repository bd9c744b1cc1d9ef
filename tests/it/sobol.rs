//! `method = "sobol"`: Saltelli's design in the rows, indices equal to
//! SALib's on the same rows, identical on 1 and 2 threads and after resume.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::temp_dir;

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

/// A small Sobol study of the corrected physics' tolerances.
fn spec(dir: &Path, runs: u64, sequence: &str) -> PathBuf {
    let text = format!(
        "[study]\nname = \"sobol\"\nphysics = \"corrected\"\nmethod = \"sobol\"\nruns = {runs}\nseed = 4\n\
         duration_ms = 0.2\nsettle_ms = 0.05\n\n[controller]\nv_max_v = 40.0\n\n\
         [disk.random]\nwaviness_rms_nm = 0.3\nwaviness_tones = 8\n\n\
         [sobol]\nsequence = \"{sequence}\"\noutputs = [\"pass\", \"fhm_rms_nm\", \"v_peak_v\", \"margin_per_s\"]\nresamples = 100\n\n\
         [vary]\nk_t_n_per_m = {{ dist = \"normal\", rel_sd = 0.05 }}\nlength_mm = {{ dist = \"uniform\", rel = 0.02 }}\n\
         bias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n"
    );
    let p = dir.join("sobol.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(spec: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = Command::new(BIN)
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn the_rows_carry_the_design_and_salib_finds_the_same_indices() {
    let dir = temp_dir("sobol-salib");
    let out = dir.join("out");
    let summary = run(&spec(&dir, 128, "sobol"), &out, &["--threads", "2"]);
    // 3 keys and the disk: 5 blocks… of D + 2 = 6 rows per base sample.
    assert_eq!(summary["runs"], 128 * 6);
    let script = format!(
        r#"
import sys, json
try:
    import numpy as np, pyarrow.dataset as ds
    from SALib.analyze import sobol
except ImportError as e:
    print("SKIP", e); sys.exit(3)
t = ds.dataset("{parts}").to_table().to_pandas().sort_values("run_id")
D = 4
blocks = list(t["sobol_block"][: D + 2])
assert blocks == ["A", "AB_k_t_n_per_m", "AB_bias_v", "AB_length_mm", "AB_disk", "B"], blocks
assert list(t["sobol_index"][: 2 * (D + 2)]) == [0] * (D + 2) + [1] * (D + 2)
out = {{}}
for col in ["pass", "fhm_rms_nm", "v_peak_v", "margin_per_s"]:
    y = t[col].astype(float).to_numpy().reshape(-1, D + 2)
    y = y[np.isfinite(y).all(axis=1)].reshape(-1)
    problem = {{"num_vars": D, "names": ["k_t_n_per_m", "bias_v", "length_mm", "disk"], "bounds": [[0, 1]] * D}}
    s = sobol.analyze(problem, y, calc_second_order=False, num_resamples=10, seed=1)
    out[col] = {{"S1": list(s["S1"]), "ST": list(s["ST"])}}
print(json.dumps(out))
"#,
        parts = out.join("parts").display()
    );
    let o = Command::new("python3").args(["-c", &script]).output().expect("python3");
    let stdout = String::from_utf8_lossy(&o.stdout);
    if o.status.code() == Some(3) {
        assert!(std::env::var_os("CI").is_none(), "CI must check against SALib: {stdout}");
        eprintln!("SALib is not installed here; skipping the cross-check ({stdout})");
        return;
    }
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    let salib: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let names = ["k_t_n_per_m", "bias_v", "length_mm", "disk"];
    let mut compared = 0;
    for col in ["pass", "fhm_rms_nm", "v_peak_v", "margin_per_s"] {
        for (i, k) in names.iter().enumerate() {
            for (ours, theirs) in [("s1", "S1"), ("st", "ST")] {
                let a = summary["sobol"][col][k][ours].as_f64().unwrap();
                let b = salib[col][theirs][i].as_f64().unwrap();
                assert!((a - b).abs() <= 1e-6, "{col} {k} {ours}: engine {a}, SALib {b}");
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 32);
    // The varied inputs do act: length and stiffness decide the margin.
    let m = &summary["sobol"]["margin_per_s"];
    assert!(m["k_t_n_per_m"]["st"].as_f64().unwrap() + m["length_mm"]["st"].as_f64().unwrap() > 0.5, "{m}");
}

#[test]
fn the_indices_do_not_depend_on_threads_and_survive_a_resume() {
    let dir = temp_dir("sobol-threads");
    let s = spec(&dir, 32, "random");
    let one = run(&s, &dir.join("one"), &["--threads", "1", "--part-runs", "40"]);
    let two = run(&s, &dir.join("two"), &["--threads", "2", "--part-runs", "64"]);
    assert_eq!(one["sobol"], two["sobol"]);
    assert!(one["sobol"]["v_peak_v"]["bias_v"]["st"].as_f64().unwrap() > 0.0);
    // Lose a part, resume: the same rows, the same indices.
    std::fs::remove_file(dir.join("one/parts/part-00002.parquet")).unwrap();
    let resumed = run(&s, &dir.join("one"), &["--threads", "2", "--part-runs", "40", "--resume"]);
    assert_eq!(resumed["sobol"], one["sobol"]);
    assert_eq!(crate::common::rows(&dir.join("one")), crate::common::rows(&dir.join("two")));
}

#[test]
fn a_sobol_study_needs_varied_inputs_and_no_sweep() {
    let dir = temp_dir("sobol-errors");
    let p = dir.join("bad.toml");
    std::fs::write(
        &p,
        "[study]\nname = \"bad\"\nmethod = \"sobol\"\nruns = 100000\n\n[sweep]\nbias_v = [0.0, 1.0]\n\n\
         [sobol]\noutputs = [\"v_peek_v\"]\n",
    )
    .unwrap();
    let o = Command::new(BIN).args(["check", p.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    for want in ["remove [sweep]", "there are none", "did you mean `v_peak_v`", "65536 points"] {
        assert!(err.contains(want), "missing {want:?} in\n{err}");
    }
}
