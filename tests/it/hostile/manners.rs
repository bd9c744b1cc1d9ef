//! Messages and manners: a refusal names the key and says what to do
//! (cases 19, 21, 22, 23, 30).

use super::{arena, cfp, err};

/// Case 19: `check` accepts what `run` accepts (a heavy beam whose
/// corrected-physics view cannot be built is left out of the comparison).
#[test]
fn check_accepts_what_run_accepts() {
    let d = arena("check-run");
    let spec = super::TINY.replace("[vary]\n", "[cantilever]\ntip_mass = \"beam\"\nrho_slider_kg_m3 = 1e6\n[vary]\n");
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let run = cfp(&d, &["run", "s.toml", "--out", "st", "--quiet"]);
    let check = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert!(run.status.success(), "{}", err(&run));
    assert!(check.status.success(), "{}", err(&check));
}

/// Case 21: a gain beyond reason is refused by its own key's range.
#[test]
fn an_absurd_gain_names_its_key() {
    let d = arena("absurd");
    for (key, law) in [("integral_khz", "integral"), ("switching_gain_m_s2", "boundary_layer")] {
        let spec = super::TINY.replace("[vary]\n", &format!("[controller]\nlaw = \"{law}\"\n{key} = 1e300\n[vary]\n"));
        std::fs::write(d.join("s.toml"), spec).unwrap();
        let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", err(&o));
        assert!(err(&o).contains(key) && !err(&o).contains("NaN"), "{key}: {}", err(&o));
    }
}

/// Cases 22 and 23: `compare` refuses what it cannot pair: rare-event
/// studies, and studies of other sweeps.
#[test]
fn compare_refuses_what_it_cannot_pair() {
    let d = arena("compare-refuse");
    let sweep = |key: &str, values: &str| {
        super::TINY.replace("runs = 200", "runs = 20") + &format!("[sweep]\n{key} = {values}\n")
    };
    std::fs::write(d.join("b.toml"), sweep("bias_v", "[0.0, 1.0]")).unwrap();
    std::fs::write(d.join("z.toml"), sweep("zeta_c", "[0.0, 0.01]")).unwrap();
    assert!(cfp(&d, &["run", "b.toml", "--out", "b", "--quiet"]).status.success());
    assert!(cfp(&d, &["run", "z.toml", "--out", "z", "--quiet"]).status.success());
    let o = cfp(&d, &["compare", "b", "z"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("bias_v") && err(&o).contains("zeta_c"), "{}", err(&o));
    let rare = super::TINY.replace("runs = 200\n", "runs = 100\nmethod = \"importance\"\nlevel_runs = 100\n");
    std::fs::write(d.join("r.toml"), &rare).unwrap();
    std::fs::write(d.join("s.toml"), rare.replace("importance", "subset")).unwrap();
    assert!(cfp(&d, &["run", "r.toml", "--out", "r", "--quiet"]).status.success());
    assert!(cfp(&d, &["run", "s.toml", "--out", "s", "--quiet"]).status.success());
    let o = cfp(&d, &["compare", "r", "s"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("failure_probability"), "{}", err(&o));
}

/// Case 30: an invalid `level_runs` gets one error, not a contradiction.
#[test]
fn an_invalid_level_runs_is_not_contradicted() {
    let d = arena("level-runs");
    let spec = super::TINY.replace("runs = 200\n", "runs = 200\nmethod = \"subset\"\nlevel_runs = 15\n");
    std::fs::write(d.join("s.toml"), spec).unwrap();
    let o = cfp(&d, &["check", "s.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("level_runs = 15 is out of range"), "{}", err(&o));
    assert!(!err(&o).contains("give at least level_runs = 1000"), "{}", err(&o));
}

/// Case 25: with `manifest.json` lost, `summarize --rebuild` recovers the
/// folder from its parts (each carries its spec), and the rows and summary
/// are those of the intact study.
#[test]
fn a_lost_manifest_is_recovered_from_the_parts() {
    let d = arena("lost-manifest");
    assert!(cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet", "--part-runs", "50"]).status.success());
    let before: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("st/summary.json")).unwrap()).unwrap();
    std::fs::remove_file(d.join("st/manifest.json")).unwrap();
    let o = cfp(&d, &["summarize", "st"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("--rebuild"), "{}", err(&o));
    let o = cfp(&d, &["summarize", "st", "--rebuild"]);
    assert!(o.status.success(), "{}", err(&o));
    let after: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("st/summary.json")).unwrap()).unwrap();
    assert_eq!(before["points"], after["points"]);
    // The recovered folder is a study again: resume keeps every part.
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--resume"]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(super::row_count(&d.join("st")), 200);
}
