//! Shared helpers of the integration tests.
#![allow(dead_code)]

use cfp_mc::integrate::simulate_prepared;
use cfp_mc::stats::RunStats;
use cfp_mc::study::{parse_study, Sampler, Study};

/// Parse a study from text, panicking with its errors.
pub fn study(text: &str) -> Study {
    parse_study(text, "<test>").unwrap_or_else(|e| panic!("{e}"))
}

/// Run `run_id` of `text` on the single-run reference path.
pub fn single(text: &str, run_id: u64, closed: bool) -> RunStats {
    let st = study(text);
    let sampler = Sampler::new(&st).unwrap();
    let mut run = sampler.prepare(run_id, closed).unwrap();
    simulate_prepared(&mut run, &st.numerics(), None)
}

/// `|got - want| ≤ max(rel·|want|, abs)`.
pub fn close(got: f64, want: f64, rel: f64, abs: f64) -> bool {
    (got - want).abs() <= (rel * want.abs()).max(abs)
}

/// A paper case: harmonic 2 nm pk-pk at `lambda_mm`, duration 0.5 ms.
pub fn paper_case(lambda_mm: f64, closed: bool, forces: bool, bias: f64) -> String {
    format!(
        "[study]\nname = \"case\"\nruns = 1\nduration_ms = 0.5\nsettle_ms = 0.2\n\
         [forces]\nenabled = {forces}\nbias_v = {bias}\n[controller]\nenabled = {closed}\n\
         [[disk.harmonic]]\namplitude_pkpk_nm = 2.0\nwavelength_mm = {lambda_mm}\nphase_rad = 0.0\n"
    )
}
