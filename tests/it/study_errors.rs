//! Bad study files are refused with every error at once, each with its line,
//! column and valid range.

use cfp_mc::study::{parse_study, StudyError};

fn errors(text: &str) -> Vec<String> {
    match parse_study(text, "t.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(StudyError::Invalid { errors, .. }) => errors.iter().map(|e| e.to_string()).collect(),
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn negative_mass_names_key_line_and_range() {
    let e = errors("[study]\nname = \"x\"\n[slider]\nmass_kg = -1.6e-6\n");
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(e[0].starts_with("4:11:"), "{e:?}");
    assert!(e[0].contains("mass_kg") && e[0].contains("(0, ∞)"), "{e:?}");
}

#[test]
fn unstable_dt_names_the_fastest_eigenvalue() {
    let e = errors("[study]\nname = \"x\"\ndt_ns = 40.0\n");
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(e[0].starts_with("3:9:"), "{e:?}");
    assert!(e[0].contains("unstable") && e[0].contains("contact penalty") && e[0].contains("rad/s"), "{e:?}");
}

#[test]
fn all_errors_at_once() {
    let text = "\
[study]
name = \"x\"
runs = 0
settle_ms = 2.0
[slider]
k_t_n_per_mm = 3e5
mass_kg = \"heavy\"
[air_bearing]
law = \"integrate\"
[vary]
bias_v = { dist = \"uniform\", lo = 1.0, hi = 0.0 }
fh0_nm = { dist = \"normal\", sd = 0.1, clip = [2.5, 2.7] }
nope_nm = { dist = \"normal\", sd = 1.0 }
[sweep]
harmonic0_wavelength_mm = [1.0]
";
    let e = errors(text);
    let joined = e.join("\n");
    for want in [
        "3:8: runs = 0",
        "4:13: settle_ms = 2",
        "6:1: unknown key `k_t_n_per_mm`; did you mean `k_t_n_per_m`?",
        "7:11:",
        "9:7: law = \"integrate\" is not one of \"integrated\", \"paper\"; did you mean \"integrated\"?",
        "lo = 1 is above hi = 0",
        "excludes the mean 2.35",
        "unknown parameter key `nope_nm`",
        "harmonic 0, but the study has no [[disk.harmonic]]",
    ] {
        assert!(joined.contains(want), "missing {want:?} in\n{joined}");
    }
}

#[test]
fn syntax_error_has_a_position() {
    let e = errors("[study]\nname = \"x\nruns = 3\n");
    assert_eq!(e.len(), 1);
    assert!(e[0].starts_with("2:"), "{e:?}");
}

#[test]
fn missing_name_is_an_error() {
    let e = errors("[study]\nruns = 3\n");
    assert!(e[0].contains("study.name is required"), "{e:?}");
}

/// Studies that used to give silently wrong rows, or panic, are refused.
#[test]
fn silently_wrong_or_panicking_studies_are_refused() {
    let cases: &[(&str, &str)] = &[
        ("[study]\nname = \"x\"\nduration_ms = 0.2\nsettle_ms = 0.199999\n", "shorter than one step"),
        ("[study]\nname = \"x\"\n[vary]\nbias_v = { dist = \"choice\", values = [0.0, 1.0], weights = [inf, 1.0] }\n", "finite"),
        ("[study]\nname = \"x\"\n[vary]\nbias_v = { dist = \"choice\", values = [0.0, 1.0], weights = [0.0, 0.0] }\n", "not all 0"),
        ("[study]\nname = \"x\"\n[vary]\nbias_v = { dist = \"choice\", values = [nan, 1.0] }\n", "finite"),
        (
            "[study]\nname = \"x\"\n[vary]\nk_t_n_per_m = { dist = \"normal\", mean = 3e5, sd = 1.0, clip = [3e5, 3.000000000001e5] }\n",
            "of the normal's mass",
        ),
        ("[study]\nname = \"x\"\ndt_ns = 1e-6\n", "steps per run"),
        ("[study]\nname = \"x\"\n[slider]\nk_t_n_per_m = 1e308\n", "controller design failed"),
        // RK4's stability limit (the adaptive default has none to break).
        ("[study]\nname = \"x\"\ndt_ns = 10.0\n[contact]\nk_contact_n_per_m = 1e308\n", "k_contact_n_per_m = 1e308"),
    ];
    for (text, want) in cases {
        let e = errors(text).join("\n");
        assert!(e.contains(want), "{text}\n-> {e}");
    }
}

#[test]
fn runs_from_the_command_line_obey_the_files_limits() {
    let st = parse_study("[study]\nname = \"x\"\n[sweep]\nbias_v = [0.0, 1.0]\n", "t.toml").unwrap();
    let e = st.with_overrides(cfp_mc::study::Overrides { runs: Some(9223372036854775808), seed: None }).unwrap_err();
    assert!(e.to_string().contains("too many"), "{e}");
}

#[test]
fn common_slips_get_a_hint() {
    let e = errors("[study]\nname = \"x\"\nruns = 5e3\n").join("\n");
    assert!(e.contains("write a whole number"), "{e}");
    let e = errors("[study]\nname = \"x\"\n[disk.harmonic]\nwavelength_mm = 0.2\n").join("\n");
    assert!(e.contains("[[disk.harmonic]]"), "{e}");
}
