//! docs/model.md §12: the per-run linear stability margin.

use cfp_mc::integrate::margin;
use cfp_mc::study::Sampler;

/// Defaults, closed loop, forces at 0.5 V, a flat disk, the cantilever length
/// drawn (degenerately) at `length_mm` while the controller is designed on the
/// nominal 0.5 mm.
fn length_run(length_mm: f64, closed: bool) -> cfp_mc::integrate::Margin {
    let text = format!(
        "[study]\nname = \"m\"\nruns = 1\n[controller]\nenabled = {closed}\n\
         [vary]\nlength_mm = {{ dist = \"uniform\", lo = {length_mm}, hi = {length_mm} }}\n"
    );
    let st = crate::common::study(&text);
    let sampler = Sampler::new(&st).unwrap();
    let run = sampler.prepare(0, true).unwrap();
    margin(&run.model)
}

#[test]
fn spec_12_reference_margins() {
    // (length factor, max Re λ (1/s), frequency (kHz)), docs/model.md §12.
    for (f, re, khz) in
        [(1.000, -108.0, 332.1), (0.998, 1514.0, 332.9), (0.990, 8230.0, 336.4), (1.010, -7857.0, 327.7)]
    {
        let m = length_run(0.5 * f, true);
        let got = -m.margin_per_s;
        assert!((got - re).abs() <= (0.02 * re.abs()).max(20.0), "length x{f}: max Re λ {got} vs {re}");
        assert!((m.critical_mode_khz - khz).abs() <= 0.02 * khz, "length x{f}: {} kHz vs {khz}", m.critical_mode_khz);
    }
}

#[test]
fn the_passive_slider_has_no_equilibrium_out_of_contact_with_forces() {
    // docs/model.md §11: open loop with forces at 0.5 V snaps into contact. Newton finds
    // only a balance with the tip through the disk: no margin, status unstable
    // (and the time-domain run reports the contact).
    let m = length_run(0.5, false);
    assert!(m.margin_per_s.is_nan(), "{m:?}");
    let s = cfp_mc::stats::StatsAccumulator::default()
        .finish(1e-8, 2.35e-9, false, None)
        .with_stability(&m.stability(1e-8, cfp_mc::integrate::Start::Rest));
    assert_eq!(s.status, cfp_mc::stats::Status::Unstable);
}

#[test]
fn the_passive_slider_without_forces_is_stable_at_fh0() {
    let text = "[study]\nname = \"m\"\nruns = 1\n[controller]\nenabled = false\n[forces]\nenabled = false\n";
    let st = crate::common::study(text);
    let run = Sampler::new(&st).unwrap().prepare(0, true).unwrap();
    let m = margin(&run.model);
    assert!((m.equilibrium_gap - 2.35e-9).abs() < 1e-15, "{m:?}");
    // The least-damped passive mode is the 2-DOF air bearing's pitch mode
    // (docs/model.md §11 Table 1: 68.8 kHz at 2.35 nm, ζ ≈ 4.8 %), damped by c_l only.
    assert!(m.margin_per_s > 0.0 && m.critical_zeta > 0.0 && m.critical_zeta < 0.1, "{m:?}");
}

/// The growth (or decay) rate (1/s) of the oscillation envelope over
/// `[t0, t1]` µs of a trace, as `cfp-mc validate` measures it.
fn envelope_rate(rows: &[cfp_mc::integrate::TraceRow], t0: f64, t1: f64) -> f64 {
    cfp_mc::validate::margins::envelope_rate(rows, t0, t1).0
}

#[test]
fn margins_agree_with_the_time_domain_growth_and_decay_rates() {
    // A flat disk, closed loop, forces at 0.5 V: the run starts from rest away
    // from its equilibrium, so its own transient excites every mode; after
    // 1 ms the least-stable one dominates the envelope.
    for f in [0.996, 0.997, 1.003, 1.004] {
        let text = format!(
            "[study]\nname = \"v\"\nintegrator = \"rk4\"\nruns = 1\nduration_ms = 5.0\nsettle_ms = 0.1\nstart = \"rest\"\n\
             [vary]\nlength_mm = {{ dist = \"uniform\", lo = {l}, hi = {l} }}\n",
            l = 0.5 * f
        );
        let st = crate::common::study(&text);
        let sampler = Sampler::new(&st).unwrap();
        let traced = cfp_mc::runner::trace_run(&sampler, 0, true, 1).unwrap();
        let m = margin(&traced.run.model);
        let rate = envelope_rate(&traced.rows, 1000.0, 5000.0);
        eprintln!("length x{f}: margin {:.1} 1/s, envelope rate {rate:.1} 1/s", m.margin_per_s);
        assert!(m.margin_per_s.abs() > 1000.0 && m.margin_per_s.abs() < 10000.0, "{m:?}");
        assert!(
            (rate + m.margin_per_s).abs() <= 0.1 * m.margin_per_s.abs(),
            "length x{f}: envelope {rate} vs -margin {}",
            -m.margin_per_s
        );
        assert_eq!(traced.stats.margin_per_s, m.margin_per_s);
    }
}

/// The margin of run 0 of `text`.
fn margin_of(text: &str) -> cfp_mc::integrate::Margin {
    let st = crate::common::study(text);
    let sampler = Sampler::new(&st).unwrap();
    margin(&sampler.prepare(0, true).unwrap().model)
}

/// docs/model.md §12: the amplifier limit is not part of the linearisation. A slider
/// that flies inside the limit gets the same margin with and without it;
/// one whose flying point needs more than the limit has no equilibrium it
/// can hold (issue 31, case 31: these came out `unstable` with a NaN
/// margin, or at a saturated false equilibrium near -7e6 1/s).
#[test]
fn an_amplifier_limit_leaves_the_margin_of_a_slider_that_flies_inside_it() {
    let corrected = "[study]\nname = \"m\"\nruns = 1\nphysics = \"corrected\"\n[forces]\nbias_v = 0.75\n\
                     [vary]\nfh0_nm = { dist = \"choice\", values = [4.5] }\n";
    let free = margin_of(corrected);
    let limited = margin_of(&format!("{corrected}[controller]\nv_max_v = 40.0\n"));
    // The values of an independent linearisation (issue 31).
    assert!((free.margin_per_s - 173.26).abs() < 0.02 * 173.26, "{free:?}");
    assert!((free.critical_mode_khz - 126.84).abs() < 0.02 * 126.84, "{free:?}");
    assert_eq!(free.margin_per_s, limited.margin_per_s);
    assert_eq!(free.critical_mode_khz, limited.critical_mode_khz);
    // A rail below its flying point (4.46 V at its equilibrium) cannot hold
    // it: no equilibrium, so `unstable`.
    let x = free.equilibrium.expect("it flies");
    let st = crate::common::study(corrected);
    let v = Sampler::new(&st).unwrap().prepare(0, true).unwrap().model.rhs(&x, &Default::default(), 0.0).1.v;
    assert!((v - 4.458).abs() < 0.01, "flies at {v} V");
    let short = margin_of(&format!("{corrected}[controller]\nv_max_v = 4.0\n"));
    assert!(short.margin_per_s.is_nan() && short.equilibrium.is_none(), "{short:?}");
    let paper = "[study]\nname = \"m\"\nruns = 1\n";
    let free = margin_of(paper);
    let limited = margin_of(&format!("{paper}[controller]\nv_max_v = 10.0\n"));
    assert!((free.margin_per_s - 108.13).abs() < 0.02 * 108.13, "{free:?}");
    assert_eq!(free.margin_per_s, limited.margin_per_s);
}

/// Passive gaps of 4–8 nm under a 40 V limit: every slider the unlimited
/// law flies within the limit gets the unlimited margin (issue 31, case 31:
/// 17 of 32 stable sliders came out unstable).
#[test]
fn passive_gaps_of_4_to_8_nm_keep_their_margins_under_the_limit() {
    let text = |limit: &str| {
        format!(
            "[study]\nname = \"m\"\nruns = 32\nphysics = \"corrected\"\n[cantilever]\nzeta_c = 0.01\n\
             [slider]\nzeta_t = 0.01\n[controller]\n{limit}\n\
             [vary]\nfh0_nm = {{ dist = \"uniform\", lo = 4.0, hi = 8.0 }}\nbias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n"
        )
    };
    let (free, limited) = (crate::common::study(&text("")), crate::common::study(&text("v_max_v = 40.0")));
    let (sf, sl) = (Sampler::new(&free).unwrap(), Sampler::new(&limited).unwrap());
    let mut inside = 0;
    for id in 0..32 {
        let (a, b) = (margin(&sf.prepare(id, true).unwrap().model), margin(&sl.prepare(id, true).unwrap().model));
        let v = {
            let run = sf.prepare(id, true).unwrap();
            let x = a.equilibrium.expect("the unlimited law flies");
            run.model.rhs(&x, &Default::default(), 0.0).1.v
        };
        if v.abs() <= 40.0 {
            inside += 1;
            assert_eq!(a.margin_per_s, b.margin_per_s, "run {id} at {v:.2} V");
        } else {
            assert!(b.margin_per_s.is_nan(), "run {id} needs {v:.2} V: no equilibrium it can hold");
        }
    }
    assert!(inside >= 16, "{inside} of 32 fly inside 40 V");
}
