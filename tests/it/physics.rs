//! docs/model.md §13: the physics options, each against a limit case, the refusals,
//! and the corrected values in `check --json`.

use std::process::Command;

use cfp_mc::integrate::margin;
use cfp_mc::model::params::{Actuator, BodyMass};
use cfp_mc::model::plant::DiskInput;
use cfp_mc::model::{Params, Plant};
use cfp_mc::study::{parse_study, Sampler};

fn check_json(spec: &str) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("cfp-mc-physics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    std::fs::write(&path, spec).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cfp-mc"))
        .args(["check", path.to_str().unwrap(), "--json", "--no-calibrate"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn corrected_values_appear_in_check_json() {
    let v = check_json("[study]\nname = \"c\"\nruns = 1\nphysics = \"corrected\"\n");
    let c = &v["cantilever"];
    let near = |x: &serde_json::Value, want: f64| (x.as_f64().unwrap() / want - 1.0).abs() < 1e-3;
    assert!(near(&c["k_c_n_per_m"], 7.704e6), "{c}");
    assert!(near(&c["g_n_per_v"], 3.664e-3), "{c}");
    assert!(near(&c["m_kg"], 6.658e-8), "{c}");
    assert!(near(&c["f_c_khz"], 1712.0), "{c}");
    // Both physics are shown, each with its margin.
    let physics = v["physics"].as_array().unwrap();
    let labels: Vec<&str> = physics.iter().map(|p| p["physics"].as_str().unwrap()).collect();
    assert_eq!(labels, ["paper", "corrected (the study's)"]);
    for p in physics {
        assert!(p["margin"]["margin_per_s"].as_f64().unwrap().is_finite(), "{p}");
    }
    assert!(near(&physics[0]["cantilever"]["k_c_n_per_m"], 1.689e6));
}

#[test]
fn the_paper_tip_mass_with_the_bilayer_beam_and_less_tip_is_refused() {
    let text = "[study]\nname = \"x\"\n[cantilever]\ncompliance = \"bilayer\"\ntip_mass = \"paper\"\n[slider]\nbody_mass = \"less_tip\"\n";
    let e = parse_study(text, "x.toml").unwrap_err().to_string();
    assert!(e.contains("I_θ - m l²") && e.contains("tip_mass") && e.contains("body_mass"), "{e}");
}

#[test]
fn a_damping_in_both_forms_is_refused() {
    let text = "[study]\nname = \"x\"\n[cantilever]\nc_c_ns_per_m = 0.001\nzeta_c = 0.01\n";
    let e = parse_study(text, "x.toml").unwrap_err().to_string();
    assert!(e.contains("c_c_ns_per_m and zeta_c"), "{e}");
    let text = "[study]\nname = \"x\"\n[slider]\nzeta_t = 0.01\n[vary]\nc_t_ns_per_m = { dist = \"uniform\", lo = 0.0, hi = 0.01 }\n";
    let e = parse_study(text, "x.toml").unwrap_err().to_string();
    assert!(e.contains("c_t_ns_per_m and zeta_t"), "{e}");
    let text = "[study]\nname = \"x\"\n[cantilever]\ncompliance = \"bilayr\"\n";
    let e = parse_study(text, "x.toml").unwrap_err().to_string();
    assert!(e.contains("did you mean \"bilayer\""), "{e}");
}

#[test]
fn damping_ratios_give_the_fraction_of_critical() {
    let mut p = Params::default();
    p.cantilever.zeta_c = 0.01;
    p.slider.zeta_t = 0.02;
    let plant = Plant::new(&p, &p);
    let c = plant.cantilever;
    assert!((plant.c_c - 2.0 * 0.01 * (c.k_c * c.m).sqrt()).abs() < 1e-15);
    assert!((plant.c_t - 2.0 * 0.02 * (p.slider.k_t * p.slider.mass).sqrt()).abs() < 1e-15);
    // ζ = 0 is the undamped default, row for row.
    let rows = |extra: &str| {
        crate::common::single(&format!("{}{extra}", crate::common::paper_case(0.2, true, true, 0.5)), 0, true)
    };
    assert_eq!(format!("{:?}", rows("[cantilever]\nzeta_c = 0.0\n")), format!("{:?}", rows("")));
}

#[test]
fn an_internal_actuator_moves_no_mass_centre() {
    // The actuator force pair acts inside the slider: with every other force
    // zero, M a_body + m a_tip = 0, and the body turns by l F_u / I_θ.
    for body in [BodyMass::Whole, BodyMass::LessTip] {
        let mut p = Params::default();
        p.cantilever.tip_mass = cfp_mc::model::params::TipMass::Beam;
        p.cantilever.actuator = Actuator::Internal;
        p.slider.body_mass = body;
        let plant = Plant::new(&p, &p);
        let f_u = 1e-3;
        let d = plant.body_derivatives(&[0.0; 6], &DiskInput::default(), 0.0, f_u);
        let momentum = plant.m_body * d[1] + plant.cantilever.m * d[5];
        assert!(momentum.abs() < 1e-15 * f_u, "{momentum}");
        assert!((d[3] * plant.inertia - plant.l * f_u).abs() < 1e-12 * f_u);
        // The tip-force actuator pushes the whole slider.
        p.cantilever.actuator = Actuator::TipForce;
        let plant = Plant::new(&p, &p);
        let d = plant.body_derivatives(&[0.0; 6], &DiskInput::default(), 0.0, f_u);
        assert!((plant.m_body * d[1] + plant.cantilever.m * d[5] - f_u).abs() < 1e-12 * f_u);
    }
}

#[test]
fn less_tip_takes_the_tip_off_the_body_and_a_light_tip_changes_nothing() {
    let mut p = Params::default();
    p.slider.body_mass = BodyMass::LessTip;
    p.cantilever.tip_mass = cfp_mc::model::params::TipMass::Beam;
    let plant = Plant::new(&p, &p);
    let m = plant.cantilever.m;
    assert!((plant.m_body - (p.slider.mass - m)).abs() < 1e-20);
    assert!((plant.inertia - (p.slider.inertia - m * p.slider.l * p.slider.l)).abs() < 1e-27);
    // Limit: a vanishing tip mass leaves the whole slider.
    p.cantilever.rho_pzt = 1e-9;
    p.cantilever.rho_slider = 1e-9;
    let light = Plant::new(&p, &p);
    assert!((light.m_body / p.slider.mass - 1.0).abs() < 1e-12);
    assert!((light.inertia / p.slider.inertia - 1.0).abs() < 1e-12);
}

#[test]
fn the_design_follows_the_plant_it_controls() {
    // Corrected physics: the design's B carries the body reaction, and the
    // nominal closed loop is stable (the controller inverts the right model).
    let st = crate::common::study("[study]\nname = \"c\"\nruns = 1\nphysics = \"corrected\"\n");
    let sampler = Sampler::new(&st).unwrap();
    let d = sampler.point_design(0).unwrap();
    let plant = Plant::new(&st.base().params, &st.base().params);
    assert!((d.b[1] - 1.0 / plant.m_body).abs() < 1e-9 / plant.m_body);
    assert!((d.b[3] + plant.l / plant.inertia).abs() < 1e-9 * plant.l / plant.inertia);
    let run = sampler.prepare(0, true).unwrap();
    assert!(margin(&run.model).margin_per_s > 0.0);
    // The same plant with the paper's tip-force design is wrong about B.
    let paper = crate::common::study("[study]\nname = \"p\"\nruns = 1\n");
    let pd = Sampler::new(&paper).unwrap().point_design(0).unwrap().clone();
    assert_eq!((pd.b[1], pd.b[3]), (0.0, 0.0));
}
