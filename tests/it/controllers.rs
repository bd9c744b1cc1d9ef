//! The controller variants (`[controller] law`) and the calibrated design:
//! every law holds docs/model.md §11's nominal cases and has a positive margin at the
//! nominal point; the integral law removes a static offset under mismatch;
//! a calibration with no errors is the per-run design bit for bit.

use crate::common::{paper_case, single, study};
use cfp_mc::control::{ControllerDesign, ControllerSettings, Law};
use cfp_mc::integrate::margin;
use cfp_mc::model::{Params, Plant};
use cfp_mc::stats::Status;
use cfp_mc::study::Sampler;

const LAWS: [&str; 4] = ["paper", "boundary_layer", "integral", "disturbance_observer"];

fn with_law(text: &str, law: &str) -> String {
    text.replace("[controller]\n", &format!("[controller]\nlaw = \"{law}\"\n"))
}

/// docs/model.md §11: every law suppresses the 0.2 mm waviness (3.61 nm pk-pk open
/// loop) to within the paper law's order (< 0.02 nm), with and without the
/// forces, and holds the slider off the disk at 0.5 V where the passive
/// slider snaps in.
#[test]
fn every_law_holds_the_nominal_cases() {
    for law in LAWS {
        for forces in [false, true] {
            let s = single(&with_law(&paper_case(0.2, true, forces, 0.5), law), 0, true);
            assert_eq!(s.status, Status::Ok, "{law}, forces {forces}");
            assert!(s.fhm_pkpk_nm < 0.02, "{law}, forces {forces}: FHM {} nm pk-pk", s.fhm_pkpk_nm);
            assert!(s.gap_min_nm > 2.3, "{law}, forces {forces}: gap_min {}", s.gap_min_nm);
        }
        let open = single(&with_law(&paper_case(0.2, false, true, 0.5), law), 0, true);
        assert_eq!(open.status, Status::Contact, "the passive slider snaps in at 0.5 V");
    }
}

/// Only the paper's law has none of the other laws' right-hand-side terms,
/// so only its batches run the lane kernel's plain copy: its margin's
/// `z_scale` is not such a term (it once sent every batch to the copy with
/// the terms, 6 % more instructions).
#[test]
fn only_the_paper_law_runs_without_the_other_laws_terms() {
    for law in LAWS {
        let st = study(&with_law(&paper_case(0.2, true, true, 0.5), law));
        let run = Sampler::new(&st).unwrap().prepare(0, true).unwrap();
        let terms = run.model.controller.expect("closed loop").terms;
        assert!(terms.z_scale > 0.0, "{law}");
        assert_eq!(terms.rhs_terms_zero(), law == "paper", "{law}");
    }
}

/// Each law's margin at the nominal point is positive, and the laws with a
/// state of their own linearise with it (13 states).
#[test]
fn every_law_has_a_positive_nominal_margin() {
    for law in LAWS {
        let st = study(&with_law(&paper_case(0.2, true, true, 0.5), law));
        let run = Sampler::new(&st).unwrap().prepare(0, true).unwrap();
        let states = run.model.states();
        let want = if matches!(law, "integral" | "disturbance_observer") { 13 } else { 12 };
        assert_eq!(states, want, "{law}");
        let m = margin(&run.model);
        assert!(m.margin_per_s > 0.0, "{law}: margin {}", m.margin_per_s);
    }
}

/// Across drawn tolerances (stable and unstable draws), every law's margin
/// is found wherever the paper law's is: the boundary layer's flat
/// saturation must not stall the equilibrium search.
#[test]
fn every_law_finds_the_margin_of_every_draw() {
    let text = "[study]\nname = \"m\"\nruns = 40\nseed = 2\nduration_ms = 0.1\nsettle_ms = 0.05\n\
                [vary]\nlength_mm = { dist = \"uniform\", rel = 0.02 }\nk_t_n_per_m = { dist = \"normal\", rel_sd = 0.05 }\n\
                [controller]\n";
    let margins = |law: &str| -> Vec<f64> {
        let st = study(&with_law(text, law));
        let sampler = Sampler::new(&st).unwrap();
        (0..40).map(|i| margin(&sampler.prepare(i, true).unwrap().model).margin_per_s).collect()
    };
    let paper = margins("paper");
    assert!(paper.iter().any(|m| *m < 0.0) && paper.iter().any(|m| *m > 0.0), "{paper:?}");
    for law in LAWS {
        let m = margins(law);
        for (i, (a, b)) in paper.iter().zip(&m).enumerate() {
            assert_eq!(a.is_finite(), b.is_finite(), "{law}, run {i}: {a} vs {b}");
        }
    }
}

/// The extended observer places all seven poles (the six of docs/model.md §8 and the
/// real disturbance pole) and its gains differ from the 6-state ones.
#[test]
fn the_disturbance_observer_places_seven_poles() {
    let p = Params::default();
    let plant = Plant::new(&p, &p);
    let paper = ControllerDesign::new(&plant, &p.forces, &ControllerSettings::default()).unwrap();
    let s = ControllerSettings { law: Law::DisturbanceObserver, ..ControllerSettings::default() };
    let eso = ControllerDesign::new(&plant, &p.forces, &s).unwrap();
    assert_eq!(eso.observer_poles.len(), 7);
    assert_eq!(eso.observer_eigenvalues.len(), 7);
    assert_eq!(eso.observer_poles[6], (-s.disturbance_omega, 0.0));
    assert!(eso.terms.a_e > 0.0 && eso.terms.d_in == 1.0);
    assert!((eso.l_gain[5] / paper.l_gain[5] - 1.0).abs() > 1e-3);
}

/// Under a mismatch (a cantilever 0.1 % longer than the design's, a stable
/// draw), the paper's law keeps a static FHM offset; the integral law and
/// the disturbance observer remove most of it.
#[test]
fn the_integral_law_removes_a_static_offset() {
    let case = |law: &str| {
        let text = with_law(&paper_case(1.0, true, true, 0.5), law)
            .replace("[forces]\n", "[cantilever]\nlength_mm = 0.5005\n[forces]\n");
        single(&text, 0, true)
    };
    let paper = case("paper");
    assert_eq!(paper.status, Status::Ok);
    for law in ["integral", "disturbance_observer"] {
        let s = case(law);
        assert_eq!(s.status, Status::Ok, "{law}");
        assert!(
            s.fhm_mean_nm.abs() < 0.5 * paper.fhm_mean_nm.abs(),
            "{law}: mean FHM {} nm against the paper law's {} nm",
            s.fhm_mean_nm,
            paper.fhm_mean_nm
        );
    }
}

const CALIBRATED: &str = r#"
[study]
name = "cal"
runs = 6
seed = 5
duration_ms = 0.2
settle_ms = 0.1
[[disk.harmonic]]
amplitude_pkpk_nm = 2.0
wavelength_mm = 0.5
[vary]
length_mm = { dist = "uniform", rel = 0.01 }
k_t_n_per_m = { dist = "normal", rel_sd = 0.05 }
[controller]
design = "calibrated"
"#;

/// A calibration without errors is the per-run design, row for row; with
/// errors the designs differ run by run, reproducibly.
#[test]
fn a_perfect_calibration_is_the_per_run_design() {
    let exact = study(CALIBRATED);
    let per_run = study(&CALIBRATED.replace("\"calibrated\"", "\"per_run\""));
    let noisy_text = format!("{CALIBRATED}[calibration]\nlength_rel_sd = 0.002\nk_t_rel_sd = 0.02\n");
    let noisy = study(&noisy_text);
    let (a, b, c) = (Sampler::new(&exact).unwrap(), Sampler::new(&per_run).unwrap(), Sampler::new(&noisy).unwrap());
    let mut differ = 0;
    for id in 0..6 {
        let (x, y, z) = (a.prepare(id, true).unwrap(), b.prepare(id, true).unwrap(), c.prepare(id, true).unwrap());
        assert_eq!(x.model, y.model, "run {id}");
        assert_eq!(x.model.plant, z.model.plant, "run {id}: the plant is the run's own");
        differ += (x.model.controller != z.model.controller) as usize;
        assert_eq!(z.model, Sampler::new(&noisy).unwrap().prepare(id, true).unwrap().model, "reproducible");
    }
    assert_eq!(differ, 6, "every run's calibrated design is its own");
}

/// `[calibration]` errors without a calibrated design are refused, naming the fix.
#[test]
fn calibration_without_a_calibrated_design_is_refused() {
    let text = CALIBRATED.replace("design = \"calibrated\"\n", "") + "[calibration]\nlength_rel_sd = 0.01\n";
    let err = cfp_mc::study::parse_study(&text, "<t>").unwrap_err().to_string();
    assert!(err.contains("design = \"calibrated\""), "{err}");
}

/// `[sweep] law` and `design` take words: each point runs its own law on the
/// same draws (the same plant, a different controller), the rows name the
/// words, and bad words or numbers are refused with the valid words.
#[test]
fn laws_and_designs_are_swept_by_word() {
    let text = format!("{CALIBRATED}[sweep]\nlaw = [\"paper\", \"integral\"]\ndesign = [\"nominal\", \"per_run\"]\n")
        .replace("design = \"calibrated\"\n", "");
    let st = study(&text);
    assert_eq!(st.points(), 4);
    let s = Sampler::new(&st).unwrap();
    let runs = st.runs();
    // design varies slowest (keys in name order): points are (nominal, paper),
    // (nominal, integral), (per_run, paper), (per_run, integral).
    let a = s.prepare(0, true).unwrap();
    let b = s.prepare(runs, true).unwrap();
    let c = s.prepare(2 * runs, true).unwrap();
    assert_eq!(a.model.plant, b.model.plant, "common random numbers: the same slider");
    assert_eq!(a.model.states(), 12);
    assert_eq!(b.model.states(), 13, "point 1 runs the integral law");
    assert_ne!(a.model.controller, c.model.controller, "point 2 designs on the run's own parameters");
    for (bad, want) in [
        ("law = [\"paper\", \"fuzzy\"]", "is not one of"),
        ("law = [1.0]", "takes words"),
        ("length_mm = [\"long\"]", "takes numbers"),
    ] {
        let t = format!("{}[sweep]\n{bad}\n", CALIBRATED.replace("design = \"calibrated\"\n", ""));
        let err = cfp_mc::study::parse_study(&t, "<t>").unwrap_err().to_string();
        assert!(err.contains(want), "{bad}: {err}");
    }
    let t = CALIBRATED.replace("design = \"calibrated\"\n", "");
    let t = t.replacen("[vary]\n", "[vary]\nlaw = { dist = \"choice\", values = [0.0, 1.0] }\n", 1);
    let err = cfp_mc::study::parse_study(&t, "<t>").unwrap_err().to_string();
    assert!(err.contains("cannot be drawn per run"), "{err}");
}
