//! How a run starts (docs/model.md §14): in steady flight at its own equilibrium with
//! the disk fading in, or from rest; the capture columns; and that the start
//! is gone from the answer (yields do not move with `settle_ms`).

use cfp_mc::analysis::Summary;
use cfp_mc::runner::{run_study, Progress, RunOptions};
use cfp_mc::stats::Status;
use cfp_mc::study::Study;

/// The nominal corrected slider with 1 % damping and a 40 V amplifier on a
/// flat disk, at `bias` V, starting as `start` says.
fn nominal_corrected(bias: f64, start: &str) -> String {
    format!(
        "[study]\nname = \"n\"\nruns = 1\nphysics = \"corrected\"\nduration_ms = 1.0\nsettle_ms = 0.2\n\
         start = \"{start}\"\n[cantilever]\nzeta_c = 0.01\n[slider]\nzeta_t = 0.01\n[controller]\nv_max_v = 40.0\n\
         [forces]\nbias_v = {bias}\n"
    )
}

#[test]
fn the_nominal_corrected_slider_flies_from_equilibrium_and_snaps_in_from_rest() {
    for (bias, volts) in [(0.95, 21.2), (1.0, 23.4)] {
        let s = crate::common::single(&nominal_corrected(bias, "equilibrium"), 0, true);
        assert_eq!(s.status, Status::Ok, "{bias} V: {s:?}");
        assert!(s.v_rms_v < 0.01, "{bias} V: v_rms {} V", s.v_rms_v);
        assert!((s.v_mean_v - volts).abs() < 0.05, "{bias} V flies at {} V", s.v_mean_v);
        assert!(s.first_contact_us.is_nan() && !s.in_contact_at_end);
        let r = crate::common::single(&nominal_corrected(bias, "rest"), 0, true);
        assert_eq!(r.status, Status::Contact, "{bias} V from rest: {r:?}");
        assert!(r.contact_events > 100, "a bouncing contact it never leaves: {r:?}");
        assert!(r.first_contact_us < 10.0, "the switch-on snaps it in: {} µs", r.first_contact_us);
    }
}

/// With the paper's tip-force actuator the nominal law cancels the forces
/// exactly: its equilibrium is the zero state, so on a flat disk the new
/// start changes nothing.
#[test]
fn the_nominal_paper_slider_on_a_flat_disk_is_unchanged_by_the_start() {
    let text = |start: &str| format!("[study]\nname = \"p\"\nruns = 1\nduration_ms = 0.5\nstart = \"{start}\"\n");
    let (a, b) = (crate::common::single(&text("rest"), 0, true), crate::common::single(&text("equilibrium"), 0, true));
    for (name, get) in cfp_mc::store::parquet::F64_STATS {
        let (x, y) = (get(&a), get(&b));
        let same = (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-9 * x.abs().max(y.abs()).max(1e-3);
        assert!(same, "{name}: {x} from rest, {y} from equilibrium");
    }
    assert_eq!(a.status, b.status);
}

/// A sampled loop starts with its filters, held sample and delay line at the
/// equilibrium: on a flat disk nothing moves. The lane kernel starts it as
/// the oracle does.
#[test]
fn a_sampled_loop_starts_at_its_equilibrium() {
    let drive = "[loop]\nsample_rate_mhz = 50.0\ndelay_samples = 1\nsensor_bandwidth_mhz = 10.0\n\
                 amp_bandwidth_khz = 5000.0\namp_slew_v_per_us = 100.0\n";
    // An off-nominal paper slider (the golden runs' first): its equilibrium is not
    // the zero state. (On the corrected physics this loop is unstable: the
    // 1.7 MHz cantilever mode against the 50 MHz sampler.)
    let text = format!(
        "[study]\nname = \"s\"\nruns = 1\nduration_ms = 0.5\n[forces]\nbias_v = 0.8\n{drive}\
         [vary]\nk_t_n_per_m = {{ dist = \"choice\", values = [3.3e5] }}\nfh0_nm = {{ dist = \"choice\", values = [2.45] }}\n\
         length_mm = {{ dist = \"choice\", values = [0.51] }}\n"
    );
    let st = crate::common::study(&text);
    let run = cfp_mc::study::Sampler::new(&st).unwrap().prepare(0, true).unwrap();
    let m = cfp_mc::integrate::margin(&run.model);
    assert!(m.margin_per_s > 0.0, "{m:?}");
    assert!(m.equilibrium.unwrap().iter().any(|x| x.abs() > 1e-12), "{m:?}");
    let s = crate::common::single(&text, 0, true);
    assert_eq!(s.status, Status::Ok, "{s:?}");
    assert!(s.v_rms_v < 1e-6 && s.fhm_rms_nm < 1e-6, "{s:?}");
    // With a disk and bumps, the kernel against the oracle.
    let text = format!(
        "{text}bias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n\
         [disk.random]\nwaviness_rms_nm = 0.3\n[disk.bumps]\nbumps_per_mm = 2.0\n"
    )
    .replace("runs = 1\n", "runs = 4\n");
    let st = crate::common::study(&text);
    let sampler = cfp_mc::study::Sampler::new(&st).unwrap();
    for id in 0..4 {
        let kernel = cfp_mc::runner::trace_run(&sampler, id, true, 1000).unwrap().stats;
        let oracle = crate::common::single(&text, id, true);
        // The oracle simulates; the margin columns are the runner's.
        let simulated = |n: &&str| !["margin_per_s", "critical_mode_khz", "critical_zeta"].contains(n);
        assert_eq!(kernel.contact_events, oracle.contact_events, "run {id}");
        for (name, get) in cfp_mc::store::parquet::F64_STATS.iter().filter(|(n, _)| simulated(n)) {
            let (x, y) = (get(&kernel), get(&oracle));
            let ok = (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-9 * x.abs().max(y.abs()) + 1e-15;
            assert!(ok, "run {id} {name}: kernel {x}, oracle {y}");
        }
    }
}

/// `study`'s runs through the runner, into a fresh folder; its summary.
fn summary_of(study: &Study, tag: &str) -> (std::path::PathBuf, Summary) {
    let mut opts = RunOptions::for_study(study);
    opts.out_dir = crate::common::temp_dir(tag);
    opts.progress = Progress::Quiet;
    let rep = run_study(study, &opts).unwrap_or_else(|e| panic!("{tag}: {e}"));
    (opts.out_dir, rep.summary)
}

/// A shipped spec with `runs` runs, the statistics from `settle_ms` on over
/// the spec's own window (`duration_ms` moves with `settle_ms`, so the bump
/// exposure is the same), no traces.
fn shipped(name: &str, runs: u64, settle_ms: Option<f64>) -> Study {
    let text = std::fs::read_to_string(format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    let head = &table["study"];
    let get = |k: &str, d: f64| head.get(k).and_then(|v| v.as_float()).unwrap_or(d);
    let (duration, settle) = (get("duration_ms", 1.0), get("settle_ms", 0.2));
    let new_settle = settle_ms.unwrap_or(settle);
    let text = text
        .replace(
            &format!("duration_ms = {duration:?}\n"),
            &format!("duration_ms = {}\n", duration - settle + new_settle),
        )
        .replace(&format!("settle_ms = {settle:?}\n"), &format!("settle_ms = {new_settle}\n"))
        .replace("trace_runs = [0]", "trace_runs = []");
    let st = crate::common::study(&text);
    assert!(((st.duration() - st.settle()) - (duration - settle) * 1e-3).abs() < 1e-12, "{name}: the window is kept");
    st.with_overrides(cfp_mc::study::Overrides { runs: Some(runs), seed: None }).unwrap()
}

/// The start is gone from the answer: the shipped yield studies give the
/// same yield, within its interval, whether the statistics start at 0.1 or
/// 0.4 ms (the same sliders, the same window length).
#[test]
fn yields_do_not_move_with_settle_ms() {
    for name in ["default", "yield-physical", "yield-baseline"] {
        let (_, early) = summary_of(&shipped(name, 400, Some(0.1)), &format!("settle-early-{name}"));
        let (_, late) = summary_of(&shipped(name, 400, Some(0.4)), &format!("settle-late-{name}"));
        for (a, b) in early.points.iter().zip(&late.points) {
            eprintln!(
                "{name} point {}: yield {:.4} [{:.4}, {:.4}] at settle 0.1 ms, {:.4} [{:.4}, {:.4}] at 0.4 ms",
                a.point, a.yield_, a.yield_lo, a.yield_hi, b.yield_, b.yield_lo, b.yield_hi
            );
            assert!(
                (b.yield_lo..=b.yield_hi).contains(&a.yield_) && (a.yield_lo..=a.yield_hi).contains(&b.yield_),
                "{name} point {}: {} at settle 0.1 ms against {} at 0.4 ms",
                a.point,
                a.yield_,
                b.yield_
            );
        }
    }
}

/// No run of the corrected yield study touches the disk in its first 10 µs:
/// nothing snaps in at switch-on any more. The capture columns are filled.
#[test]
fn no_run_of_yield_physical_touches_down_at_switch_on() {
    let (dir, summary) = summary_of(&shipped("yield-physical", 400, None), "switch-on");
    let cols = cfp_mc::store::table::read_columns(
        &dir.join("parts"),
        &["first_contact_us", "in_contact_at_end", "contact_events"],
        usize::MAX,
    )
    .unwrap();
    let first = cols.get("first_contact_us");
    assert_eq!(first.len(), 400);
    let touched = first.iter().filter(|t| !t.is_nan()).count();
    let early = first.iter().filter(|&&t| t < 10.0).count();
    eprintln!("yield-physical, 400 runs: {touched} touched the disk, {early} in the first 10 µs");
    assert_eq!(early, 0, "{:?}", first.iter().filter(|&&t| t < 10.0).collect::<Vec<_>>());
    // Every captured run touched the disk.
    for (c, t) in cols.get("in_contact_at_end").iter().zip(first) {
        assert!(*c == 0.0 || !t.is_nan());
    }
    let captured = cols.get("in_contact_at_end").iter().filter(|&&c| c != 0.0).count();
    assert_eq!(summary.points[0].capture_rate, captured as f64 / 400.0);
}
