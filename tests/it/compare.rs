//! `cfp-mc compare A B`: paired when the studies share their draws.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

fn study(dir: &std::path::Path, name: &str, seed: u64, zeta_c: f64) -> std::path::PathBuf {
    let spec = dir.join(format!("{name}.toml"));
    std::fs::write(
        &spec,
        format!(
            "[study]\nname = \"{name}\"\nruns = 200\nseed = {seed}\nduration_ms = 0.02\nsettle_ms = 0.005\n\
             [cantilever]\nzeta_c = {zeta_c}\n[vary]\nlength_mm = {{ dist = \"uniform\", rel = 0.02 }}\n"
        ),
    )
    .unwrap();
    let out = dir.join(name);
    let o = Command::new(BIN)
        .args(["run", spec.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

fn compare(a: &std::path::Path, b: &std::path::Path) -> serde_json::Value {
    let o = Command::new(BIN).args(["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn paired_when_the_draws_are_shared_and_unpaired_otherwise() {
    let dir = std::env::temp_dir().join(format!("cfp-mc-compare-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let a = study(&dir, "a", 4, 0.0);
    let b = study(&dir, "b", 4, 0.01);
    let c = study(&dir, "c", 5, 0.01);
    let ab = compare(&a, &b);
    assert_eq!(ab["paired"], true);
    let p = &ab["points"][0];
    let (lost, gained) = (p["lost"].as_f64().unwrap(), p["gained"].as_f64().unwrap());
    let d = p["difference"].as_f64().unwrap();
    assert!((d - (gained - lost) / 200.0).abs() < 1e-12, "{p}");
    assert!(d > 0.0, "damping helps: {p}");
    let (lo, hi) = (p["ci"][0].as_f64().unwrap(), p["ci"][1].as_f64().unwrap());
    assert!(lo <= d && d <= hi && lo > 0.0, "{p}");
    let ac = compare(&a, &c);
    assert_eq!(ac["paired"], false);
    let q = &ac["points"][0];
    assert!(q["lost"].is_null());
    let (lo2, hi2) = (q["ci"][0].as_f64().unwrap(), q["ci"][1].as_f64().unwrap());
    // The unpaired interval is wider than the paired one of the same change.
    assert!(hi2 - lo2 > hi - lo, "{q} vs {p}");
    // Not a study: exit 2.
    let o = Command::new(BIN).args(["compare", dir.to_str().unwrap(), a.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}
