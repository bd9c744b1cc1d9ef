//! tests/golden: three runs away from the nominal point, within 2 % or 0.002 nm
//! (0.005 V for voltages), whichever is larger.

use crate::common::{close, single};

fn check(path: &str, want: [f64; 11]) {
    let text = std::fs::read_to_string(path).unwrap();
    let s = single(&text, 0, true);
    let got = [
        s.fhm_mean_nm,
        s.fhm_rms_nm,
        s.fhm_pkpk_nm,
        s.fhm_max_abs_nm,
        s.gap_min_nm,
        s.gap_max_nm,
        s.v_mean_v,
        s.v_rms_v,
        s.v_peak_v,
        s.obs_err_rms_nm,
        s.contact_events as f64,
    ];
    let names = [
        "fhm_mean",
        "fhm_rms",
        "fhm_pkpk",
        "fhm_max_abs",
        "gap_min",
        "gap_max",
        "v_mean",
        "v_rms",
        "v_peak",
        "obs_err_rms",
        "contacts",
    ];
    for i in 0..11 {
        let abs = if (6..9).contains(&i) { 0.005 } else { 0.002 };
        if want[i].is_nan() {
            assert!(got[i].is_nan(), "{path} {}: {} should be NaN", names[i], got[i]);
        } else {
            assert!(close(got[i], want[i], 0.02, abs), "{path} {}: got {} want {}", names[i], got[i], want[i]);
        }
    }
}

#[test]
fn golden_1_closed_offnominal() {
    check(
        "tests/golden/golden-1.toml",
        [0.001056, 0.003385, 0.010271, 0.006284, 2.346014, 2.356284, 2.262517, 0.342054, 2.791642, 0.000156, 0.0],
    );
}

#[test]
fn golden_2_open_no_forces() {
    check(
        "tests/golden/golden-2.toml",
        [0.005433, 0.262521, 0.838090, 0.437801, 1.949711, 2.787801, 0.0, 0.0, 0.0, f64::NAN, 0.0],
    );
}

#[test]
fn golden_3_closed_paper_law() {
    check(
        "tests/golden/golden-3.toml",
        [-0.023508, 0.004693, 0.013309, 0.029836, 2.320164, 2.333474, 1.425395, 0.785278, 2.672804, 0.000949, 0.0],
    );
}

/// The tolerance is tight enough to tell the conventions apart: designing on
/// the run's own gap instead of FH0ᵈ (a different case) misses golden 1.
#[test]
fn golden_1_tells_the_design_gap_apart() {
    let text = std::fs::read_to_string("tests/golden/golden-1.toml").unwrap();
    let moved = text
        .replace("[vary]", "[slider]\nfh0_nm = 2.45\n[vary]")
        .replace("fh0_nm      = { dist = \"choice\", values = [2.45] }\n", "");
    let s = single(&moved, 0, true);
    assert!(!close(s.fhm_mean_nm, 0.001056, 0.02, 0.002) || !close(s.gap_min_nm, 2.346014, 0.02, 0.002));
}
