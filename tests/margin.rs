//! SPEC §12: the per-run linear stability margin.

mod common;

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
    let st = common::study(&text);
    let sampler = Sampler::new(&st).unwrap();
    let run = sampler.prepare(0, true).unwrap();
    margin(&run.model)
}

#[test]
fn spec_12_reference_margins() {
    // (length factor, max Re λ (1/s), frequency (kHz)), SPEC §12.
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
    // SPEC §11: open loop with forces at 0.5 V snaps into contact. Newton finds
    // only a balance with the tip through the disk: no margin, status unstable
    // (and the time-domain run reports the contact).
    let m = length_run(0.5, false);
    assert!(m.margin_per_s.is_nan(), "{m:?}");
    let s = cfp_mc::stats::StatsAccumulator::default()
        .finish(1e-8, 2.35e-9, false, None)
        .with_stability(&m.stability(1e-8));
    assert_eq!(s.status, cfp_mc::stats::Status::Unstable);
}

#[test]
fn the_passive_slider_without_forces_is_stable_at_fh0() {
    let text = "[study]\nname = \"m\"\nruns = 1\n[controller]\nenabled = false\n[forces]\nenabled = false\n";
    let st = common::study(text);
    let run = Sampler::new(&st).unwrap().prepare(0, true).unwrap();
    let m = margin(&run.model);
    assert!((m.equilibrium_gap - 2.35e-9).abs() < 1e-15, "{m:?}");
    // The least-damped passive mode is the 2-DOF air bearing's pitch mode
    // (SPEC §11 Table 1: 68.8 kHz at 2.35 nm, ζ ≈ 4.8 %), damped by c_l only.
    assert!(m.margin_per_s > 0.0 && m.critical_zeta > 0.0 && m.critical_zeta < 0.1, "{m:?}");
}

/// The growth (or decay) rate (1/s) of the oscillation envelope over
/// `[t0, t1]` µs of a trace, as `cfp-mc validate` measures it.
fn envelope_rate(rows: &[cfp_mc::integrate::TraceRow], t0: f64, t1: f64) -> f64 {
    cfp_mc::validate::second_round::envelope_rate(rows, t0, t1).0
}

#[test]
fn margins_agree_with_the_time_domain_growth_and_decay_rates() {
    // A flat disk, closed loop, forces at 0.5 V: the run starts from rest away
    // from its equilibrium, so its own transient excites every mode; after
    // 1 ms the least-stable one dominates the envelope.
    for f in [0.996, 0.997, 1.003, 1.004] {
        let text = format!(
            "[study]\nname = \"v\"\nruns = 1\nduration_ms = 5.0\nsettle_ms = 0.1\n\
             [vary]\nlength_mm = {{ dist = \"uniform\", lo = {l}, hi = {l} }}\n",
            l = 0.5 * f
        );
        let st = common::study(&text);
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
