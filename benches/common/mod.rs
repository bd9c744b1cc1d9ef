//! The two target scenarios of the kernel benches (`kernel.rs`,
//! `instructions.rs`, and the paper case of `versus_c.rs`). Both start from
//! rest with the disk there at once: the benches time the step, and a start
//! at equilibrium would add each run's Newton solve to it.
#![allow(dead_code)]

/// Paper case with `runs` runs: closed loop, short-range forces, 0.5 V bias,
/// one harmonic, dt 10 ns, 1,250 steps.
pub fn paper_spec(runs: u64) -> String {
    format!(
        "[study]\nname = \"bench-paper\"\nruns = {runs}\nduration_ms = 0.0125\nsettle_ms = 0.01\n\
         start = \"rest\"\nfade_in_ms = 0.0\nintegrator = \"rk4\"\n\
         [forces]\nbias_v = 0.5\n[[disk.harmonic]]\namplitude_pkpk_nm = 2.0\nwavelength_mm = 0.2\n"
    )
}

/// The yield-baseline runs (tolerances, 16-tone random waviness, bumps),
/// shortened, on RK4 at 10 ns (the fixed step the kernel benches time).
pub fn yield_spec(runs: u64, duration_ms: f64) -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/yield-baseline.toml"))
        .expect("specs/yield-baseline.toml")
        .replace("runs = 10000", &format!("runs = {runs}"))
        .replace("duration_ms = 1.0", &format!("duration_ms = {duration_ms}"))
        .replace("settle_ms = 0.2", "settle_ms = 0.01\nstart = \"rest\"\nfade_in_ms = 0.0\nintegrator = \"rk4\"")
        .replace("trace_runs = [0]", "trace_runs = []")
}

/// [`yield_spec`]'s settings on `specs/yield-physical.toml` (the corrected
/// physics) at the design `optimize` recommends (κ 10, λ = η = 30 kHz),
/// adaptive: its runs take the Rosenbrock–W method.
pub fn fast_observer_spec(runs: u64, duration_ms: f64) -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/specs/yield-physical.toml"))
        .expect("specs/yield-physical.toml")
        .replace("runs = 10000", &format!("runs = {runs}"))
        .replace("duration_ms = 1.0", &format!("duration_ms = {duration_ms}"))
        .replace("settle_ms = 0.2", "settle_ms = 0.01\nstart = \"rest\"\nfade_in_ms = 0.0\nintegrator = \"adaptive\"")
        .replace("v_max_v = 40.0", "v_max_v = 40.0\nobserver_kappa = 10\nlambda_khz = 30\neta_khz = 30")
        .replace("trace_runs = [0]", "trace_runs = []")
}

/// The lane kernel over one chunk of at most `W` prepared runs (their noise
/// streams advance): the rows, in run order.
pub fn simulate_chunk<const W: usize>(
    chunk: &mut [cfp_mc::study::PreparedRun],
    num: &cfp_mc::integrate::Numerics,
) -> Vec<cfp_mc::stats::RunStats> {
    let mut lanes: Vec<cfp_mc::integrate::lanes::Lane> =
        chunk.iter_mut().map(|r| cfp_mc::integrate::lanes::Lane::new(&r.model, &mut r.noise, num)).collect();
    cfp_mc::integrate::lanes::simulate_lanes::<W>(&mut lanes, num)
}

/// Each run's adaptive method and step bound
/// ([`cfp_mc::integrate::lanes::StepMethod::of`]), computed outside a timed
/// or counted region, as the runner computes it with the margin every row
/// reports.
pub fn step_methods(runs: &[cfp_mc::study::PreparedRun]) -> Vec<cfp_mc::integrate::lanes::StepMethod> {
    runs.iter().map(|r| cfp_mc::integrate::lanes::StepMethod::of(&cfp_mc::integrate::margin(&r.model))).collect()
}

/// [`simulate_chunk`] with the runs' methods given (`methods`, one per
/// run of `chunk`), so that the kernel alone is measured.
pub fn simulate_chunk_bounded<const W: usize>(
    chunk: &mut [cfp_mc::study::PreparedRun],
    methods: &[cfp_mc::integrate::lanes::StepMethod],
    num: &cfp_mc::integrate::Numerics,
) -> Vec<cfp_mc::stats::RunStats> {
    let mut lanes: Vec<cfp_mc::integrate::lanes::Lane> = chunk
        .iter_mut()
        .zip(methods)
        .map(|(r, &method)| cfp_mc::integrate::lanes::Lane {
            start: cfp_mc::integrate::start_of(&r.model, num.start),
            model: &r.model,
            noise: &mut r.noise,
            method,
        })
        .collect();
    cfp_mc::integrate::lanes::simulate_lanes::<W>(&mut lanes, num)
}
