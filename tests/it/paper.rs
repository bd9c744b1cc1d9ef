//! The paper's results and docs/model.md §11: Table 1, the reference table, the linear
//! check, step-size convergence, and pole placement.

use crate::common::{close, paper_case, single, study};

use cfp_mc::model::linear::{gap_response, two_dof_modes, TABLE1, TABLE2};
use cfp_mc::model::{Params, Plant};
use cfp_mc::stats::Status;

#[test]
fn table1_within_1_5_percent() {
    for (row, t1) in TABLE2.iter().zip(TABLE1.iter()) {
        let m = two_dof_modes(row, 1.6e-6, 2.2e-13);
        for (got, want) in [(m[0].freq_hz / 1e3, t1.1), (m[1].freq_hz / 1e3, t1.2)] {
            assert!((got / want - 1.0).abs() < 0.015, "FH {}: {got} kHz vs Table 1 {want}", t1.0);
        }
    }
}

const LAMBDAS: [f64; 3] = [1.0, 0.5, 0.2];

#[test]
fn spec11_open_loop_no_forces() {
    for (lam, want) in LAMBDAS.iter().zip([0.46, 0.86, 3.61]) {
        let s = single(&paper_case(*lam, false, false, 0.5), 0, true);
        assert!(close(s.fhm_pkpk_nm, want, 0.02, 0.002), "λ {lam}: {}", s.fhm_pkpk_nm);
        assert_eq!(s.contact_events, 0);
    }
}

#[test]
fn spec11_closed_loop_no_forces() {
    for (lam, want) in LAMBDAS.iter().zip([0.013, 0.020, 0.0084]) {
        let s = single(&paper_case(*lam, true, false, 0.5), 0, true);
        assert!(close(s.fhm_pkpk_nm, want, 0.02, 0.002), "λ {lam}: {}", s.fhm_pkpk_nm);
        assert_eq!(s.status, Status::Ok);
    }
}

#[test]
fn spec11_open_loop_with_forces_snaps_into_contact() {
    for lam in LAMBDAS {
        let s = single(&paper_case(lam, false, true, 0.5), 0, true);
        assert_eq!(s.status, Status::Contact, "λ {lam}");
        assert!(s.gap_min_nm < 0.5 && s.contact_time_us > 250.0, "λ {lam}: stays in contact");
    }
}

#[test]
fn spec11_closed_loop_with_forces() {
    for (lam, want) in LAMBDAS.iter().zip([0.013, 0.020, 0.0084]) {
        let s = single(&paper_case(*lam, true, true, 0.5), 0, true);
        assert!(close(s.fhm_pkpk_nm, want, 0.02, 0.002), "λ {lam}: {}", s.fhm_pkpk_nm);
        // docs/model.md §11 quotes the voltages to 0.01 V ("0.18", "1.00", "3.47"): the
        // tolerance is 2 % (or 0.005 V, as tests/golden) plus that rounding, 0.005 V.
        let v_ok = |got: f64, want: f64| (got - want).abs() <= (0.02 * want).max(0.005) + 0.005;
        assert!(v_ok(s.v_mean_v, 1.00), "λ {lam}: {}", s.v_mean_v);
        for (bias, v) in [(0.0, 0.18), (1.0, 3.47)] {
            let s = single(&paper_case(*lam, true, true, bias), 0, true);
            assert!(v_ok(s.v_mean_v, v), "λ {lam} bias {bias}: {}", s.v_mean_v);
        }
    }
}

/// Small-amplitude open loop without forces against |H(jω)| of the linearised
/// model, within 1 % (docs/model.md §11: 0.2008, 0.3789, 0.8617).
#[test]
fn linear_frequency_response() {
    let p = Params::default();
    let plant = Plant::new(&p, &p);
    for (lam, spec) in LAMBDAS.iter().zip([0.2008, 0.3789, 0.8617]) {
        let h = gap_response(&plant, lam * 1e-3);
        assert!((h / spec - 1.0).abs() < 1e-3, "λ {lam}: |H| {h} vs docs/model.md §11 {spec}");
        let text = format!(
            "[study]\nname = \"lin\"\nruns = 1\nduration_ms = 2.5\nsettle_ms = 2.0\n[forces]\nenabled = false\n\
             [controller]\nenabled = false\n[[disk.harmonic]]\namplitude_pkpk_nm = 0.02\nwavelength_mm = {lam}\n"
        );
        let s = single(&text, 0, true);
        let amp = s.fhm_pkpk_nm / 2.0 / 0.01;
        assert!((amp / h - 1.0).abs() < 0.01, "λ {lam}: simulated {amp} vs |H| {h}");
    }
}

/// Halving dt changes the §11 statistics by < 1 %. A mean voltage near zero
/// (no forces) is compared on the voltage's own scale, its rms.
#[test]
fn halving_dt_changes_statistics_below_1_percent() {
    for lam in LAMBDAS {
        for (closed, forces) in [(false, false), (true, false), (true, true)] {
            let base = paper_case(lam, closed, forces, 0.5);
            let a = single(&base, 0, true);
            let b = single(&base.replace("settle_ms = 0.2", "settle_ms = 0.2\ndt_ns = 5.0"), 0, true);
            let checks = [
                (a.fhm_pkpk_nm, b.fhm_pkpk_nm, b.fhm_pkpk_nm, "fhm_pkpk"),
                (a.fhm_rms_nm, b.fhm_rms_nm, b.fhm_rms_nm, "fhm_rms"),
                (a.fhm_max_abs_nm, b.fhm_max_abs_nm, b.fhm_max_abs_nm, "fhm_max_abs"),
                (a.v_mean_v, b.v_mean_v, b.v_mean_v.abs().max(b.v_rms_v), "v_mean"),
                (a.v_rms_v, b.v_rms_v, b.v_rms_v, "v_rms"),
                (a.v_peak_v, b.v_peak_v, b.v_peak_v, "v_peak"),
            ];
            for (x, y, scale, what) in checks {
                assert!(
                    (x - y).abs() <= 0.01 * scale.abs().max(1e-12),
                    "λ {lam} closed {closed} forces {forces} {what}: {x} vs {y}"
                );
            }
        }
    }
}

#[test]
fn nominal_modes_and_observer_poles() {
    let st = study("[study]\nname = \"m\"\n");
    let sampler = cfp_mc::study::Sampler::new(&st).unwrap();
    let d = sampler.point_design(0).unwrap();
    let f: Vec<f64> = d.plant_modes.iter().map(|m| m.freq_hz / 1e3).collect();
    for (g, w) in f.iter().zip([68.8, 149.7, 652.0]) {
        assert!((g / w - 1.0).abs() < 2e-3, "{f:?}");
    }
    for (w, g) in d.observer_poles.iter().zip(&d.observer_eigenvalues) {
        assert!((w.0 - g.0).hypot(w.1 - g.1) / w.0.hypot(w.1) < 1e-6);
    }
}
