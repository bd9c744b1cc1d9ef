//! `[loop]`: the sampled controller with zero-order hold and delay, the
//! sensor with a noise density and a bandwidth, the amplifier with a
//! bandwidth and a slew limit. The lane kernel against the oracle, the
//! sampled margin against the time domain, the noise density against dt, and
//! the study file's checks.

use crate::common::{paper_case, single, study};
use cfp_mc::control::{DigitalLoop, LoopSettings, LoopState};
use cfp_mc::integrate::lanes::{simulate_lanes, Lane};
use cfp_mc::integrate::margin;
use cfp_mc::stats::Status;
use cfp_mc::store::parquet::F64_STATS;
use cfp_mc::study::{PreparedRun, Sampler};

fn with_loop(text: &str, body: &str) -> String {
    format!("{text}[loop]\n{body}\n")
}

const DRIVE: &str = "sample_rate_mhz = 50.0\ndelay_samples = 1\nsensor_noise_fm_rthz = 2.0\nsensor_bandwidth_mhz = 10.0\namp_bandwidth_khz = 5000.0\namp_slew_v_per_us = 100.0";

/// The lane kernel steps a sampled loop as the scalar oracle does, lane by
/// lane, across tolerances and sensor noise.
#[test]
fn the_kernel_runs_the_sampled_loop_as_the_oracle() {
    let text = with_loop(
        &(paper_case(0.2, true, true, 0.5).replace("runs = 1", "runs = 12")
            + "[vary]\nk_t_n_per_m = { dist = \"normal\", rel_sd = 0.03 }\nbias_v = { dist = \"uniform\", lo = 0.0, hi = 1.0 }\n"),
        DRIVE,
    );
    let st = study(&text);
    let sampler = Sampler::new(&st).unwrap();
    let num = st.numerics();
    let mut runs: Vec<PreparedRun> = (0..12).map(|i| sampler.prepare(i, true).unwrap()).collect();
    assert!(runs[0].model.digital_loop.is_some());
    let mut oracle_runs = runs.clone();
    let oracle: Vec<_> = oracle_runs.iter_mut().map(|r| crate::common::simulate_prepared(r, &num)).collect();
    let mut batched = Vec::new();
    for chunk in runs.chunks_mut(8) {
        let mut lanes: Vec<Lane> = chunk.iter_mut().map(|r| Lane::new(&r.model, &mut r.noise, &num)).collect();
        batched.extend(simulate_lanes::<8>(&mut lanes, &num));
    }
    assert!(oracle.iter().any(|s| s.status == Status::Ok));
    for (i, (a, b)) in oracle.iter().zip(&batched).enumerate() {
        assert_eq!(a.status, b.status, "run {i}");
        for (name, get) in F64_STATS {
            let (x, y) = (get(a), get(b));
            let ok = (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-9 * x.abs().max(y.abs()) + 1e-15;
            assert!(ok, "run {i} {name}: {x} vs {y}");
        }
    }
}

/// The sampled margin (the map over one sample period) says what the time
/// domain does: the paper's observer, designed continuous, runs at 20 MHz
/// and blows up at 10 MHz, where the continuous margin still says stable.
#[test]
fn the_sampled_margin_agrees_with_the_time_domain() {
    let base = paper_case(0.2, true, true, 0.5);
    let continuous = {
        let st = study(&base);
        margin(&Sampler::new(&st).unwrap().prepare(0, true).unwrap().model).margin_per_s
    };
    for (rate, stable) in [(20.0, true), (10.0, false)] {
        let text = with_loop(&base, &format!("sample_rate_mhz = {rate}"));
        let st = study(&text);
        let run = Sampler::new(&st).unwrap().prepare(0, true).unwrap();
        let m = margin(&run.model).margin_per_s;
        assert_eq!(m > 0.0, stable, "{rate} MHz: margin {m}");
        let s = single(&text, 0, true);
        assert_eq!(s.status == Status::Ok, stable, "{rate} MHz: {:?}", s.status);
        assert!(continuous > 0.0);
    }
}

/// A loop that is all off is the continuous loop bit for bit.
#[test]
fn an_empty_loop_is_the_continuous_loop() {
    let a = single(&paper_case(0.5, true, true, 0.5), 0, true);
    let b = single(&with_loop(&paper_case(0.5, true, true, 0.5), "sample_rate_mhz = 0.0"), 0, true);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

/// A noise density S (one-sided) through a first-order sensor of bandwidth
/// f_c has rms S·sqrt(π f_c / 2), whatever the step: the per-step white
/// noise has rms S/sqrt(2 dt).
#[test]
fn the_noise_density_does_not_depend_on_dt() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let (density, fc) = (1e-12, 2e6);
    let want = density * (std::f64::consts::PI * fc / 2.0).sqrt();
    for dt in [10e-9, 2.5e-9] {
        let settings = LoopSettings { sensor_bandwidth: fc, sensor_density: density, ..LoopSettings::default() };
        let lp = DigitalLoop::new(&settings, dt).unwrap();
        let noise = Normal::new(0.0, density / (2.0 * dt).sqrt()).unwrap();
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(1);
        let mut st = LoopState::default();
        let (mut sum2, mut n) = (0.0, 0.0);
        for step in 0..400_000u64 {
            st.advance(&lp, step, noise.sample(&mut rng), |_| (0.0, false));
            if step > 1000 {
                sum2 += st.y_filtered * st.y_filtered;
                n += 1.0;
            }
        }
        let rms = (sum2 / n).sqrt();
        assert!((rms / want - 1.0).abs() < 0.05, "dt {dt}: rms {rms:e}, want {want:e}");
    }
}

/// The study file's checks: whole steps per sample, fixed per study, one
/// way to give the noise.
#[test]
fn loop_settings_are_checked() {
    let base = paper_case(0.2, true, true, 0.5);
    for (body, want) in [
        ("sample_rate_mhz = 3.0", "whole steps"),
        ("delay_samples = 9", "delay_samples"),
        ("delay_samples = 1.5", "delay_samples"),
    ] {
        let err = cfp_mc::study::parse_study(&with_loop(&base, body), "<t>").unwrap_err().to_string();
        assert!(err.contains(want), "{body}: {err}");
    }
    let varied = with_loop(&base, "sample_rate_mhz = 20.0")
        + "[vary]\nsample_rate_mhz = { dist = \"uniform\", lo = 10.0, hi = 20.0 }\n";
    let err = cfp_mc::study::parse_study(&varied, "<t>").unwrap_err().to_string();
    assert!(err.contains("fixed per study"), "{err}");
    let twice = with_loop(&base, "sensor_noise_fm_rthz = 1.0") + "[sensor]\nnoise_rms_nm = 0.01\n";
    let err = cfp_mc::study::parse_study(&twice, "<t>").unwrap_err().to_string();
    assert!(err.contains("give the sensor noise once"), "{err}");
}
