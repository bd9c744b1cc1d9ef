//! The batched lane kernel against the single-run reference path, lane
//! isolation, and identical output across thread counts and lane widths.

use cfp_mc::integrate::isa::Isa;
use cfp_mc::integrate::lanes::{simulate_lanes, simulate_lanes_at, Lane};
use cfp_mc::integrate::NoTrace;
use cfp_mc::stats::{RunStats, Status};
use cfp_mc::store::parquet::F64_STATS;
use cfp_mc::study::{PreparedRun, Sampler};

/// A study that exercises everything per lane: tolerances, random phase,
/// random waviness, bumps with per-bump heights, noise, bias, both laws.
const MIXED: &str = r#"
[study]
name = "mixed"
runs = 24
seed = 3
duration_ms = 0.3
settle_ms = 0.1
[sensor]
noise_rms_nm = 0.002
[[disk.harmonic]]
amplitude_pkpk_nm = 2.0
wavelength_mm = 0.5
phase_rad = "random"
[disk.random]
waviness_rms_nm = 0.3
[disk.bumps]
bumps_per_mm = 2.0
bump_height_nm = 1.0
[vary]
k_t_n_per_m = { dist = "normal", rel_sd = 0.05, clip = [2.4e5, 3.6e5] }
fh0_nm = { dist = "normal", sd = 0.1, clip = [2.0, 2.7] }
length_mm = { dist = "uniform", rel = 0.02 }
bias_v = { dist = "uniform", lo = 0.0, hi = 1.0 }
bump_height_nm = { dist = "uniform", lo = 0.5, hi = 3.0 }
"#;

/// Every f64 statistic, in the Parquet column order.
fn fields(s: &RunStats) -> Vec<f64> {
    F64_STATS.iter().map(|(_, get)| get(s)).collect()
}

fn assert_close(a: &RunStats, b: &RunStats, what: &str) {
    assert_eq!(a.status, b.status, "{what}");
    assert_eq!(a.contact_events, b.contact_events, "{what}");
    assert_eq!(a.samples, b.samples, "{what}");
    for (x, y) in fields(a).into_iter().zip(fields(b)) {
        let ok = (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-9 * x.abs().max(y.abs()) + 1e-15;
        assert!(ok, "{what}: {x} vs {y}\n{a:?}\n{b:?}");
    }
}

/// Bitwise equality of two runs' statistics (NaN equals NaN).
fn same(a: &[RunStats], b: &[RunStats]) -> Result<(), String> {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let bits = |s: &RunStats| {
            let mut v: Vec<u64> = fields(s).into_iter().map(f64::to_bits).collect();
            v.extend([s.contact_events as u64, s.samples as u64]);
            (v, s.status)
        };
        if bits(x) != bits(y) {
            return Err(format!("run {i} differs:\n{x:?}\n{y:?}"));
        }
    }
    if a.len() != b.len() {
        return Err(format!("{} vs {} runs", a.len(), b.len()));
    }
    Ok(())
}

fn lanes<const W: usize>(runs: &mut [PreparedRun], num: &cfp_mc::integrate::Numerics) -> Vec<RunStats> {
    let mut out = Vec::new();
    for chunk in runs.chunks_mut(W) {
        let mut l: Vec<Lane> = chunk.iter_mut().map(|r| Lane::new(&r.model, &mut r.noise, num)).collect();
        out.extend(simulate_lanes::<W>(&mut l, num));
    }
    out
}

#[test]
fn lanes_match_the_reference_path() {
    for text in [MIXED.to_string(), MIXED.replace("[sensor]", "[air_bearing]\nlaw = \"paper\"\n[sensor]")] {
        let st = crate::common::study(&text);
        let sampler = Sampler::new(&st).unwrap();
        let num = st.numerics();
        for closed in [true, false] {
            let mut a: Vec<PreparedRun> = (0..st.total_runs()).map(|i| sampler.prepare(i, closed).unwrap()).collect();
            let mut b = a.clone();
            let reference: Vec<RunStats> = b.iter_mut().map(|r| crate::common::simulate_prepared(r, &num)).collect();
            let batched = lanes::<8>(&mut a, &num);
            if closed {
                assert!(reference.iter().any(|s| s.status == Status::Ok));
            }
            for (i, (x, y)) in reference.iter().zip(&batched).enumerate() {
                assert_close(x, y, &format!("run {i} closed {closed}"));
            }
        }
    }
}

#[test]
fn lane_widths_give_identical_statistics() {
    let st = crate::common::study(MIXED);
    let sampler = Sampler::new(&st).unwrap();
    let num = st.numerics();
    let runs: Vec<PreparedRun> = (0..st.total_runs()).map(|i| sampler.prepare(i, true).unwrap()).collect();
    let w1 = lanes::<1>(&mut runs.clone(), &num);
    let w4 = lanes::<4>(&mut runs.clone(), &num);
    let w16 = lanes::<16>(&mut runs.clone(), &num);
    same(&w1, &w4).unwrap();
    same(&w1, &w16).unwrap();
}

/// Every kernel level this CPU has (baseline, AVX2 + FMA, AVX-512) gives the
/// same bits, closed and open loop, at two widths: the kernel's fused
/// multiply-adds round once at every level.
#[test]
fn kernel_levels_give_identical_statistics() {
    let st = crate::common::study(MIXED);
    let sampler = Sampler::new(&st).unwrap();
    let num = st.numerics();
    let levels = Isa::available();
    eprintln!("kernel levels checked: {levels:?}");
    for closed in [true, false] {
        let runs: Vec<PreparedRun> = (0..st.total_runs()).map(|i| sampler.prepare(i, closed).unwrap()).collect();
        let at = |isa: Isa, w: usize| -> Vec<RunStats> {
            let mut runs = runs.clone();
            let mut out = Vec::new();
            for chunk in runs.chunks_mut(w) {
                let mut l: Vec<Lane> = chunk.iter_mut().map(|r| Lane::new(&r.model, &mut r.noise, &num)).collect();
                out.extend(match w {
                    4 => simulate_lanes_at::<4, NoTrace>(isa, &mut l, &num, &mut NoTrace),
                    _ => simulate_lanes_at::<8, NoTrace>(isa, &mut l, &num, &mut NoTrace),
                });
            }
            out
        };
        let base = at(Isa::Baseline, 4);
        for &isa in &levels {
            for w in [4, 8] {
                same(&base, &at(isa, w)).unwrap_or_else(|e| panic!("{isa} at {w} lanes, closed {closed}: {e}"));
            }
        }
    }
}

/// A lane that blows up is frozen and reported; its neighbours are untouched.
#[test]
fn a_diverging_lane_leaves_its_neighbours_alone() {
    // From rest with the disk there at once: faded in, the feature below
    // only pushes the slider into contact.
    let st =
        crate::common::study(&MIXED.replace("settle_ms = 0.1", "settle_ms = 0.1\nstart = \"rest\"\nfade_in_ms = 0"));
    let sampler = Sampler::new(&st).unwrap();
    let num = st.numerics();
    let good: Vec<PreparedRun> = (0..3).map(|i| sampler.prepare(i, true).unwrap()).collect();
    let mut bad = good[1].clone();
    // A 5 µm disk feature: the gap leaves [-100 nm, 1 µm].
    bad.model.disk.tones[0].amplitude = 5e-6;
    let alone = lanes::<4>(&mut good.clone(), &num);
    let mut mixed = vec![good[0].clone(), bad, good[2].clone()];
    let with_bad = lanes::<4>(&mut mixed, &num);
    assert_eq!(with_bad[1].status, Status::Diverged);
    assert!(with_bad[1].diverged_at_us >= 0.0 && with_bad[1].diverged_at_us < 300.0);
    same(&[with_bad[0], with_bad[2]], &[alone[0], alone[2]]).unwrap();
}

/// The runner's open-loop twin (a clone with the controller removed) is the
/// model `Sampler::prepare(id, false)` builds.
#[test]
fn open_loop_twin_is_the_prepared_open_run() {
    let st = crate::common::study(MIXED);
    let sampler = Sampler::new(&st).unwrap();
    for id in 0..st.total_runs() {
        let mut twin = sampler.prepare(id, true).unwrap();
        twin.model.controller = None;
        assert_eq!(twin.model, sampler.prepare(id, false).unwrap().model, "run {id}");
    }
}
