//! Traces come from the lane kernel, the one production integrator: a traced
//! run's statistics equal its Parquet row bit for bit, and its time series
//! agrees with the scalar oracle's.

use std::sync::atomic::AtomicU64;

use cfp_mc::integrate::lanes::LaneWidth;
use cfp_mc::integrate::start_of;
use cfp_mc::integrate::{oracle, TraceRow};
use cfp_mc::runner::{simulate_ids, trace_run};
use cfp_mc::study::Sampler;

/// Closed loop with sensor noise, random waviness, bumps and varied
/// tolerances (some runs touch the disk), plus the open-loop twins.
const SPEC: &str = r#"
[study]
name = "trace-equals-row"
runs = 12
seed = 11
duration_ms = 0.05
settle_ms = 0.01
open_loop_baseline = true

[sensor]
noise_rms_nm = 0.01

[disk.random]
waviness_rms_nm = 0.3
waviness_tones = 8

[disk.bumps]
bumps_per_mm = 2.0
bump_height_nm = 1.5

[vary]
length_mm = { dist = "uniform", rel = 0.01 }
bias_v = { dist = "uniform", lo = 0.0, hi = 1.0 }
"#;

#[test]
fn a_traced_run_has_its_rows_statistics_bit_for_bit() {
    let study = crate::common::study(SPEC);
    let sampler = Sampler::new(&study).unwrap();
    let ids: Vec<u64> = (0..study.total_runs()).collect();
    for width in [LaneWidth::W4, LaneWidth::W8] {
        let rows = simulate_ids(&sampler, &ids, width, &AtomicU64::new(0)).unwrap();
        for row in &rows {
            let closed = trace_run(&sampler, row.id.run_id, true, 1).unwrap();
            assert_eq!(
                format!("{:?}", closed.stats),
                format!("{:?}", row.stats),
                "run {} ({width} lanes)",
                row.id.run_id
            );
            let open = trace_run(&sampler, row.id.run_id, false, 1).unwrap();
            assert_eq!(
                format!("{:?}", Some(open.stats)),
                format!("{:?}", row.open),
                "open twin of run {}",
                row.id.run_id
            );
        }
    }
}

#[test]
fn trace_rows_match_the_oracle() {
    let study = crate::common::study(SPEC);
    let sampler = Sampler::new(&study).unwrap();
    for id in [0, 5] {
        let traced = trace_run(&sampler, id, true, 1).unwrap();
        let mut run = sampler.prepare(id, true).unwrap();
        let noise = &mut run.noise;
        let mut want: Vec<TraceRow> = Vec::new();
        let mut rec = |r: &TraceRow| want.push(*r);
        let num = study.numerics();
        oracle::simulate(&run.model, &num, &start_of(&run.model, num.start), || noise.next_sample(), Some(&mut rec));
        assert_eq!(traced.rows.len(), want.len(), "run {id}");
        assert_eq!(traced.rows.len() as u64, study.steps(), "run {id} traces every step start");
        for (g, w) in traced.rows.iter().zip(&want) {
            assert_eq!(g.t_us, w.t_us);
            for (a, b) in [(g.gap_nm, w.gap_nm), (g.v_ctrl_v, w.v_ctrl_v), (g.zm_nm, w.zm_nm), (g.zhat5_nm, w.zhat5_nm)]
            {
                assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-3), "run {id} at {} µs: {a} vs {b}", g.t_us);
            }
        }
    }
}

#[test]
fn decimation_keeps_every_nth_step_start() {
    let study = crate::common::study(SPEC);
    let sampler = Sampler::new(&study).unwrap();
    let all = trace_run(&sampler, 3, true, 1).unwrap();
    let tenth = trace_run(&sampler, 3, true, 10).unwrap();
    assert_eq!(tenth.rows.len(), all.rows.len().div_ceil(10));
    for (i, r) in tenth.rows.iter().enumerate() {
        assert_eq!(r, &all.rows[10 * i]);
    }
    assert_eq!(format!("{:?}", tenth.stats), format!("{:?}", all.stats));
}
