//! `integrator = "adaptive"`: each lane on its own step, by Dormand–Prince
//! 5(4) or the Rosenbrock–W method ROS34PW2, whichever the run's modes let
//! step longer. Its rows are the same at every lane width and kernel level;
//! its statistics follow fixed-step RK4 at 2.5 ns and the scalar oracle of
//! the run's method; a trace is its row's run; and what it cannot run is
//! refused by name.

use std::sync::atomic::AtomicU64;

use cfp_mc::integrate::embedded::{self, DP54};
use cfp_mc::integrate::isa::Isa;
use cfp_mc::integrate::lanes::StepMethod;
use cfp_mc::integrate::lanes::{simulate_lanes_at, Lane, LaneWidth};
use cfp_mc::integrate::rosenbrock::{self, ROS34PW2};
use cfp_mc::integrate::start_of;
use cfp_mc::integrate::Integrator;
use cfp_mc::integrate::NoTrace;
use cfp_mc::runner::{simulate_ids, trace_run};
use cfp_mc::stats::Status;
use cfp_mc::study::Sampler;

/// yield-physical in small: corrected physics, 16 tones, bumps, the 40 V
/// amplifier, drawn tolerances and bias.
fn spec(integrator: &str) -> String {
    format!(
        "[study]\nname = \"adaptive\"\nphysics = \"corrected\"\nruns = 12\nseed = 5\nduration_ms = 0.25\n\
         settle_ms = 0.05\n{integrator}\n\
         [cantilever]\nzeta_c = 0.01\n[slider]\nzeta_t = 0.01\n[controller]\nv_max_v = 40.0\n\
         [disk.random]\nwaviness_rms_nm = 0.3\nwaviness_tones = 16\nwaviness_lambda_min_mm = 0.1\n\
         waviness_lambda_max_mm = 2.0\n\
         [disk.bumps]\nbumps_per_mm = 2.0\nbump_height_nm = 1.0\nbump_sigma_um = 20.0\n\
         [vary]\nlength_mm = {{ dist = \"uniform\", rel = 0.01 }}\nbias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n\
         bump_height_nm = {{ dist = \"uniform\", lo = 0.5, hi = 3.0 }}\n"
    )
}

const ADAPTIVE: &str = "integrator = \"adaptive\"";

/// For both methods: Dormand–Prince (κ 3) and the Rosenbrock–W method (κ 10).
#[test]
fn rows_do_not_depend_on_the_lane_width_or_the_kernel_level() {
    rows_are_the_runs_own(&spec(ADAPTIVE));
    rows_are_the_runs_own(&fast(ADAPTIVE));
}

fn rows_are_the_runs_own(text: &str) {
    let study = crate::common::study(text);
    assert!(matches!(study.numerics().integrator, Integrator::Adaptive(_)));
    let sampler = Sampler::new(&study).unwrap();
    let ids: Vec<u64> = (0..study.total_runs()).collect();
    // Compared as text: a NaN (a run that never touched) equals itself there.
    let rows = |w| format!("{:?}", simulate_ids(&sampler, &ids, w, &AtomicU64::new(0)).unwrap());
    let four = rows(LaneWidth::W4);
    for width in [LaneWidth::W1, LaneWidth::W8] {
        assert!(rows(width) == four, "{width} lanes against 4");
    }
    // All twelve runs through four refilled lanes (a lane whose run ends
    // takes the next), against four lanes at a time.
    let num = study.numerics();
    let mut runs: Vec<_> = ids.iter().map(|&id| sampler.prepare(id, true).unwrap()).collect();
    let mut lanes: Vec<Lane> = runs.iter_mut().map(|r| Lane::new(&r.model, &mut r.noise, &num)).collect();
    let refilled: Vec<_> = simulate_lanes_at::<4, _>(Isa::active(), &mut lanes, &num, &mut NoTrace)
        .into_iter()
        .zip(&runs)
        .map(|(s, r)| s.with_stability(&cfp_mc::integrate::margin(&r.model).stability(0.0, num.start)))
        .collect();
    let batched: Vec<_> =
        simulate_ids(&sampler, &ids, LaneWidth::W4, &AtomicU64::new(0)).unwrap().into_iter().map(|r| r.stats).collect();
    assert_eq!(format!("{refilled:?}"), format!("{batched:?}"), "refilled lanes against batches of four");
    // The baseline level against the process's own, on four lanes.
    let mut runs: Vec<_> = (0..4).map(|id| sampler.prepare(id, true).unwrap()).collect();
    let at = |isa: Isa, runs: &mut Vec<cfp_mc::study::PreparedRun>| {
        let mut lanes: Vec<Lane> = runs.iter_mut().map(|r| Lane::new(&r.model, &mut r.noise, &num)).collect();
        simulate_lanes_at::<4, _>(isa, &mut lanes, &num, &mut NoTrace)
    };
    let baseline = format!("{:?}", at(Isa::Baseline, &mut runs));
    assert!(
        format!("{:?}", at(Isa::active(), &mut runs)) == baseline,
        "the {} level against the baseline",
        Isa::active()
    );
}

/// The spec at the design `optimize` recommends (κ 10, λ = η = 30 kHz),
/// whose observer holds the explicit pair's step below 30 ns.
fn fast(integrator: &str) -> String {
    spec(integrator).replace("v_max_v = 40.0", "v_max_v = 40.0\nobserver_kappa = 10\nlambda_khz = 30\neta_khz = 30")
}

#[test]
fn statistics_follow_rk4_at_2_5_ns_and_the_adaptive_oracle() {
    let mut rosenbrock_runs = 0;
    for design in [spec as fn(&str) -> String, fast] {
        rosenbrock_runs += follow_rk4_and_the_oracle(&design("dt_ns = 2.5"), &design(ADAPTIVE));
    }
    assert!(rosenbrock_runs >= 6, "the κ 10 runs take the Rosenbrock–W method: {rosenbrock_runs}");
}

/// The adaptive rows of `adaptive` against `fine`'s (RK4) and the scalar
/// oracle of each run's method; how many runs took the Rosenbrock–W method.
fn follow_rk4_and_the_oracle(fine: &str, adaptive: &str) -> usize {
    let fine = crate::common::study(fine);
    let adaptive = crate::common::study(adaptive);
    let ids: Vec<u64> = (0..adaptive.total_runs()).collect();
    let run = |st| {
        let sampler = Sampler::new(st).unwrap();
        simulate_ids(&sampler, &ids, LaneWidth::W4, &AtomicU64::new(0)).unwrap()
    };
    let (want, got) = (run(&fine), run(&adaptive));
    let sampler = Sampler::new(&adaptive).unwrap();
    let num = adaptive.numerics();
    let Integrator::Adaptive(tol) = num.integrator else { unreachable!() };
    let (mut flying, mut rosenbrock_runs) = (0, 0);
    for (w, g) in want.iter().zip(&got) {
        let id = g.id.run_id;
        assert_eq!(g.stats.status, w.stats.status, "run {id}");
        if w.stats.status != Status::Ok {
            continue;
        }
        flying += 1;
        let model = sampler.prepare(id, true).unwrap().model;
        let start = start_of(&model, num.start);
        let (oracle, loose) = match StepMethod::of(&cfp_mc::integrate::margin(&model)) {
            StepMethod::Explicit { .. } => {
                (embedded::simulate(&model, &num, &start, &DP54, &tol, num.end(), 1e-6), 1.0)
            }
            StepMethod::RosenbrockW { bound, linear } => {
                rosenbrock_runs += 1;
                let run =
                    rosenbrock::simulate(&model, &num, &start, &ROS34PW2, &linear, &tol, num.end(), bound.min(1e-6));
                // Order 3: three times the pair's bounds (on 1,000
                // yield-physical runs its p99 was 2.4e-3, v_rms_v).
                (run, 3.0)
            }
        };
        let rms = w.stats.fhm_rms_nm;
        // Time integrals within 1e-3 (of the FHM's rms for its mean, near 0);
        // extremes, taken at the step ends, within 5e-3.
        for (what, g, r, o, rel) in [
            ("fhm_rms_nm", g.stats.fhm_rms_nm, w.stats.fhm_rms_nm, oracle.stats.fhm_rms_nm, 1e-3),
            ("fhm_mean_nm", g.stats.fhm_mean_nm, w.stats.fhm_mean_nm, oracle.stats.fhm_mean_nm, 1e-3),
            ("v_rms_v", g.stats.v_rms_v, w.stats.v_rms_v, oracle.stats.v_rms_v, 1e-3),
            ("fhm_max_abs_nm", g.stats.fhm_max_abs_nm, w.stats.fhm_max_abs_nm, oracle.stats.fhm_max_abs_nm, 5e-3),
            ("v_peak_v", g.stats.v_peak_v, w.stats.v_peak_v, oracle.stats.v_peak_v, 5e-3),
        ] {
            let scale = loose * if what == "fhm_mean_nm" { rms } else { r.abs() };
            assert!((g - r).abs() <= rel * scale, "run {id} {what}: adaptive {g}, RK4 at 2.5 ns {r}");
            assert!((g - o).abs() <= rel * scale, "run {id} {what}: lanes {g}, scalar oracle {o}");
        }
    }
    assert!(flying >= 6, "the test means something: {flying} flying runs");
    rosenbrock_runs
}

/// Each run takes the method that steps it cheaper: on the corrected
/// physics (1 % structural damping) at κ 10 the Rosenbrock–W method, whose
/// step no observer pole bounds; at the shipped κ 3 (the pair stable to 94
/// ns) Dormand–Prince; on the paper's physics, whose closed loop has a
/// mode of 0.2 % damping near 330 kHz, Dormand–Prince at κ 10 too.
#[test]
fn each_run_takes_the_method_its_modes_let_step_longer() {
    let methods = |text: &str| -> Vec<StepMethod> {
        let study = crate::common::study(text);
        let sampler = Sampler::new(&study).unwrap();
        (0..study.total_runs())
            .map(|id| StepMethod::of(&cfp_mc::integrate::margin(&sampler.prepare(id, true).unwrap().model)))
            .collect()
    };
    let is_w = |m: &StepMethod| matches!(m, StepMethod::RosenbrockW { .. });
    let ms = methods(&fast(ADAPTIVE));
    assert!(ms.iter().all(is_w), "{ms:?}");
    // The bound is the slow modes' fidelity, well beyond the pair's stability.
    assert!(ms.iter().all(|m| m.bound() > 1.5e-7), "{:?}", ms.iter().map(|m| m.bound()).collect::<Vec<_>>());
    assert!(methods(&spec(ADAPTIVE)).iter().all(|m| !is_w(m)));
    let paper = |text: String| {
        text.replace("physics = \"corrected\"\n", "")
            .replace("[cantilever]\nzeta_c = 0.01\n[slider]\nzeta_t = 0.01\n", "")
    };
    let ms = methods(&paper(fast(ADAPTIVE)));
    assert!(ms.iter().all(|m| !is_w(m)), "{ms:?}");
}

#[test]
fn a_trace_is_its_rows_run() {
    let study = crate::common::study(&spec(ADAPTIVE));
    let sampler = Sampler::new(&study).unwrap();
    let rows = simulate_ids(&sampler, &[3], LaneWidth::W4, &AtomicU64::new(0)).unwrap();
    let traced = trace_run(&sampler, 3, true, 1).unwrap();
    assert_eq!(format!("{:?}", traced.stats), format!("{:?}", rows[0].stats));
    // One row per accepted step end (and the start), in time order, to the end.
    let t: Vec<f64> = traced.rows.iter().map(|r| r.t_us).collect();
    assert!(t.windows(2).all(|w| w[1] > w[0]), "times increase");
    assert_eq!(t[0], 0.0);
    assert!((t[t.len() - 1] - 250.0).abs() < 1e-9, "ends at 0.25 ms: {}", t[t.len() - 1]);
    // Far fewer than RK4's 25,000 steps of 10 ns.
    assert!(t.len() < 10_000, "{} steps", t.len());
    // No step is longer than the run's method's bound (the Rosenbrock–W
    // method's fidelity to the run's slow modes, beyond the pair's stability).
    let margin = cfp_mc::integrate::margin(&sampler.prepare(3, true).unwrap().model);
    let bound = StepMethod::of(&margin).bound();
    assert!(bound >= margin.stable_step && bound < 5e-7, "step bound {bound:e} s, stable {:e} s", margin.stable_step);
    let longest = t.windows(2).map(|w| (w[1] - w[0]) * 1e-6).fold(0.0, f64::max);
    assert!(longest <= bound * (1.0 + 1e-9), "a step of {longest:e} s against {bound:e} s");
}

fn refusal(text: &str) -> String {
    match cfp_mc::study::parse_study(text, "t.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn what_the_adaptive_integrator_cannot_run_is_refused_by_name() {
    let base = "[study]\nname = \"x\"\nintegrator = \"adaptive\"\n";
    let e = refusal(&format!("{base}[loop]\nsample_rate_mhz = 1.0\n"));
    assert!(e.contains("integrator") && e.contains("sampled [loop]"), "{e}");
    let e = refusal(&format!("{base}[sensor]\nnoise_rms_nm = 0.01\n"));
    assert!(e.contains("integrator") && e.contains("sensor noise"), "{e}");
    let e = refusal("[study]\nname = \"x\"\ndt_ns = 10.0\nrtol = 1e-5\n");
    assert!(e.contains("rtol applies to integrator = \"adaptive\"") && e.contains("dt_ns alone means rk4"), "{e}");
    let e = refusal(&format!("{base}atol_nm = -1.0\n"));
    assert!(e.contains("atol_nm = -1 is out of range: valid is [1e-9, 1]"), "{e}");
    let e = refusal("[study]\nname = \"x\"\nintegrator = \"euler\"\n");
    assert!(e.contains("euler") && e.contains("adaptive") && e.contains("rk4"), "{e}");
    // A step RK4 could not take is no matter for the adaptive integrator.
    assert!(cfp_mc::study::parse_study(&format!("{base}dt_ns = 40.0\n"), "t.toml").is_ok());
}

/// Which integrator a study gets (docs/model.md §9): the adaptive pair where
/// it names neither `integrator` nor `dt_ns`, RK4 where it sets `dt_ns`
/// alone, and RK4 where it names neither but only a fixed step can run it.
#[test]
fn the_default_integrator_is_adaptive_unless_the_study_needs_a_fixed_step() {
    let tolerances = |text: &str| cfp_mc::study::parse_study(text, "t.toml").unwrap().tolerances().is_some();
    let base = "[study]\nname = \"x\"\n";
    assert!(tolerances(base), "neither key: adaptive");
    assert!(tolerances(&format!("{base}rtol = 1e-5\n")), "tolerances without integrator: adaptive");
    assert!(!tolerances(&format!("{base}dt_ns = 5.0\n")), "dt_ns alone: rk4");
    assert!(!tolerances(&format!("{base}integrator = \"rk4\"\n")));
    assert!(tolerances(&format!("{base}dt_ns = 5.0\nintegrator = \"adaptive\"\n")));
    for fixed_only in ["[sensor]\nnoise_rms_nm = 0.01\n", "[loop]\nsample_rate_mhz = 1.0\n"] {
        assert!(!tolerances(&format!("{base}{fixed_only}")), "falls back to rk4: {fixed_only}");
    }
}

#[test]
fn each_row_says_what_it_cost() {
    let ids: Vec<u64> = (0..4).collect();
    let rows = |text: &str| {
        let st = crate::common::study(text);
        let sampler = Sampler::new(&st).unwrap();
        (simulate_ids(&sampler, &ids, LaneWidth::W4, &AtomicU64::new(0)).unwrap(), st.numerics().steps as i64)
    };
    let (fixed, steps) = rows(&spec("integrator = \"rk4\""));
    for r in &fixed {
        let s = &r.stats;
        assert_eq!((s.steps, s.rejected_steps, s.rhs_evaluations), (steps, 0, 4 * steps), "run {}", r.id.run_id);
    }
    let (adaptive, _) = rows(&spec(ADAPTIVE));
    for r in &adaptive {
        let s = &r.stats;
        // Dormand–Prince evaluates 6 times per attempt, ROS34PW2 4 times.
        let per = (s.rhs_evaluations - 1) / (s.steps + s.rejected_steps);
        assert!(per == 6 || per == 4, "run {}: {per}", r.id.run_id);
        assert_eq!(s.rhs_evaluations, 1 + per * (s.steps + s.rejected_steps), "run {}", r.id.run_id);
        // Under a quarter of RK4's 4 evaluations per 10 ns step.
        assert!(s.steps > 100 && s.rhs_evaluations < steps, "run {}: {s:?}", r.id.run_id);
    }
}
