//! The fourth round's wrong words (D7, D8, D14, D17): an adaptive study is
//! told about its own integrator, numbers read as a person writes them, and
//! each refusal blames what is wrong.

use super::{arena, cfp, err};

/// A short adaptive study with `extra` before `[vary]`.
fn adaptive(extra: &str) -> String {
    format!(
        "[study]\nname = \"a\"\nruns = 20\nduration_ms = 0.1\nsettle_ms = 0.05\nintegrator = \"adaptive\"\n{extra}\
         [vary]\nlength_mm = {{ dist = \"uniform\", rel = 0.02 }}\n"
    )
}

/// D7 and D17: an adaptive study with a `dt_ns` beyond RK4's limit is not
/// refused by that limit, and `check` shows its tolerances and measured
/// steps, not RK4's step count.
#[test]
fn check_speaks_of_the_adaptive_integrator() {
    let d = arena("check-adaptive");
    std::fs::write(d.join("a.toml"), adaptive("dt_ns = 30\n")).unwrap();
    let o = cfp(&d, &["check", "a.toml"]);
    assert!(o.status.success(), "{}", err(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("adaptive at rtol 1e-6 and atol 0.03 nm"), "{text}");
    assert!(text.contains("steps per run") && text.contains("measured on 20 runs"), "{text}");
    assert!(!text.contains("RK4         dt") && !text.contains("lane-steps in all"), "{text}");
    // The method the nominal run takes is named, with both methods' bounds.
    assert!(text.contains("the nominal run takes") && text.contains("ns by its"), "{text}");
    let o = cfp(&d, &["run", "a.toml", "--out", "st", "--quiet"]);
    assert!(o.status.success(), "{}", err(&o));
}

/// D8: a continuous `[loop]` filter under the adaptive integrator is
/// refused for what it is, not as "a sampled [loop]".
#[test]
fn a_loop_filter_under_adaptive_is_named() {
    let d = arena("adaptive-filter");
    std::fs::write(d.join("a.toml"), adaptive("[loop]\nsensor_bandwidth_mhz = 5.0\n")).unwrap();
    let o = cfp(&d, &["check", "a.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    let e = err(&o);
    assert!(e.contains("a [loop] filter (sensor_bandwidth_mhz)") && !e.contains("sampled"), "{e}");
}

/// D14: 1e300 reads as 1e300; a folder named `.lock` is blamed for itself;
/// a comparison's pages into a study folder are not told the study's own
/// files are foreign; "an importance study".
#[test]
fn messages_say_what_is_wrong_in_plain_words() {
    let d = arena("words");
    std::fs::write(d.join("h.toml"), super::TINY.replace("[vary]\n", "[slider]\nk_t_n_per_m = 1e300\n[vary]\n"))
        .unwrap();
    let o = cfp(&d, &["check", "h.toml", "--no-calibrate"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("k_t_n_per_m = 1e300") && !err(&o).contains("0000000000"), "{}", err(&o));

    std::fs::create_dir_all(d.join("st/.lock")).unwrap();
    let o = cfp(&d, &["run", "tiny.toml", "--out", "st", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("st/.lock") && err(&o).contains("folder where cfp-mc keeps its lock"), "{}", err(&o));

    let small = super::TINY.replace("runs = 200", "runs = 20");
    std::fs::write(d.join("s.toml"), &small).unwrap();
    assert!(cfp(&d, &["run", "s.toml", "--out", "a", "--quiet"]).status.success());
    assert!(cfp(&d, &["run", "s.toml", "--out", "c", "--quiet", "--seed", "5"]).status.success());
    let o = cfp(&d, &["compare", "a", "c", "--report", "--out", "a"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("study") && !err(&o).contains("did not write"), "{}", err(&o));

    let rare = small.replace("runs = 20\n", "runs = 100\nmethod = \"importance\"\nlevel_runs = 100\n");
    std::fs::write(d.join("r.toml"), rare).unwrap();
    assert!(cfp(&d, &["run", "r.toml", "--out", "r", "--quiet"]).status.success());
    let o = cfp(&d, &["compare", "r", "r"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("an importance study"), "{}", err(&o));
}

/// D14: `--resume` of a search whose file was edited names the edited file.
#[test]
fn resuming_an_edited_search_names_the_file() {
    let d = arena("resume-edited");
    let spec = "[study]\nname = \"k\"\nruns = 20\nduration_ms = 0.05\nsettle_ms = 0.02\n\
                [vary]\nlength_mm = { dist = \"uniform\", rel = 0.02 }\n\
                [optimize]\nkeys = { observer_kappa = [2.0, 4.0] }\nruns_per_candidate = 20\nbudget_runs = 200\n";
    std::fs::write(d.join("k.toml"), spec).unwrap();
    assert!(cfp(&d, &["optimize", "k.toml", "--out", "K", "--quiet"]).status.success());
    std::fs::write(d.join("k.toml"), spec.replace("rel = 0.02", "rel = 0.03")).unwrap();
    let o = cfp(&d, &["optimize", "k.toml", "--out", "K", "--quiet", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("k.toml") && err(&o).contains("edited"), "{}", err(&o));
}
