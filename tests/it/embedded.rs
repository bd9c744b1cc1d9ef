//! The embedded pairs of `integrate::embedded` on the scalar oracle: the
//! adaptive solution of a drawn run (corrected physics, random waviness,
//! bumps, a 40 V amplifier) stays on fixed-step RK4 at 2.5 ns, its row
//! statistics as time integrals agree with RK4's within 0.1 %, with a
//! fraction of the right-hand-side evaluations of RK4 at 10 ns.

use cfp_mc::integrate::embedded::{self, BS32, DP54};
use cfp_mc::integrate::start_of;
use cfp_mc::integrate::Tolerances;
use cfp_mc::integrate::{oracle, Numerics, TraceRow};

const SPEC: &str =
    "[study]\nname = \"pairs\"\nphysics = \"corrected\"\nruns = 3\nduration_ms = 0.06\nsettle_ms = 0.01\n\
    [cantilever]\nzeta_c = 0.01\n[slider]\nzeta_t = 0.01\n[controller]\nv_max_v = 40.0\n\
    [[disk.harmonic]]\namplitude_pkpk_nm = 2.0\nwavelength_mm = 0.2\nphase_rad = \"random\"\n\
    [disk.random]\nwaviness_rms_nm = 0.3\nwaviness_tones = 16\n\
    [disk.bumps]\nbumps_per_mm = 5.0\nbump_height_nm = 1.0\nbump_sigma_um = 20.0\n\
    [vary]\nlength_mm = { dist = \"uniform\", rel = 0.01 }\n";

/// The gap (m) every 1 µs of RK4 at `dt` (s), and its statistics after the settling time.
fn rk4_gaps(model: &cfp_mc::integrate::RunModel, base: &Numerics, dt: f64) -> (Vec<f64>, cfp_mc::stats::RunStats) {
    let settle = base.settle_step as f64 * base.dt;
    let num = Numerics::new(dt, base.steps as f64 * base.dt, settle).starting(base.start, base.fade_in);
    let every = (1e-6 / dt).round() as u64;
    let (mut gaps, mut n) = (Vec::new(), 0u64);
    let mut rec = |r: &TraceRow| {
        if n % every == 0 {
            gaps.push(r.gap_nm * 1e-9);
        }
        n += 1;
    };
    let stats = oracle::simulate(model, &num, &start_of(model, num.start), || 0.0, Some(&mut rec));
    (gaps, stats)
}

#[test]
fn adaptive_pairs_follow_the_fine_reference_with_less_work() {
    let st = crate::common::study(SPEC);
    let sampler = cfp_mc::study::Sampler::new(&st).unwrap();
    let num = st.numerics();
    for id in 0..3 {
        let run = sampler.prepare(id, true).unwrap();
        let (reference, want) = rk4_gaps(&run.model, &num, 2.5e-9);
        assert_eq!(want.contact_events, 0, "run {id} flies");
        let rk4_evals = 4.0 * num.steps as f64;
        let tol = Tolerances::new(1e-5, 1e-12);
        let start = start_of(&run.model, num.start);
        let bs = embedded::simulate(&run.model, &num, &start, &BS32, &tol, 1e-6, 1e-6);
        let dp = embedded::simulate(&run.model, &num, &start, &DP54, &tol, 1e-6, 1e-6);
        for (name, a) in [("BS32", &bs), ("DP54", &dp)] {
            assert!(!a.diverged, "run {id} {name}");
            // The trace sees step starts, 0 to 59 µs; the adaptive run also lands on the end.
            assert_eq!(a.gaps.len(), reference.len() + 1, "run {id} {name}: one gap per checkpoint");
            let worst = a.gaps.iter().zip(&reference).map(|(g, r)| (g - r).abs()).fold(0.0, f64::max);
            assert!(worst < 1e-3 * 1e-9, "run {id} {name}: gap off the reference by {:.2e} nm", worst * 1e9);
            // Time integrals of the solution against RK4's step starts at 2.5 ns.
            for (what, got, want) in [
                ("fhm_rms_nm", a.stats.fhm_rms_nm, want.fhm_rms_nm),
                ("fhm_max_abs_nm", a.stats.fhm_max_abs_nm, want.fhm_max_abs_nm),
                ("v_rms_v", a.stats.v_rms_v, want.v_rms_v),
                ("v_peak_v", a.stats.v_peak_v, want.v_peak_v),
            ] {
                assert!(((got - want) / want).abs() < 1e-3, "run {id} {name}: {what} {got} against {want}");
            }
            let share = a.rhs_evaluations as f64 / rk4_evals;
            assert!(share < 0.4, "run {id} {name}: {:.0} % of RK4's evaluations at 10 ns", 100.0 * share);
        }
    }
}
