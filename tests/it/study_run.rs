//! A study end to end: Parquet parts with the documented schema, identical
//! rows on 1 and 2 threads and on two lane widths, manifest and summary.

use std::path::PathBuf;

use arrow_array::RecordBatch;
use arrow_schema::DataType;
use cfp_mc::runner::{run_study, Progress, RunOptions};
use cfp_mc::study::{parse_study, Overrides};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

const SMALL: &str = r#"
[study]
name = "small"
runs = 9
seed = 5
duration_ms = 0.25
settle_ms = 0.1
open_loop_baseline = true
[[disk.harmonic]]
amplitude_pkpk_nm = 2.0
wavelength_mm = 0.2
phase_rad = "random"
[disk.random]
waviness_rms_nm = 0.2
[vary]
k_t_n_per_m = { dist = "normal", rel_sd = 0.05, clip = [2.4e5, 3.6e5] }
length_mm = { dist = "uniform", rel = 0.01 }
[sweep]
bias_v = [0.0, 1.0]
[output]
trace_runs = [3]
trace_decimate = 5
"#;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cfp-mc-test-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(threads: usize, lanes: usize, part_runs: u64, tag: &str) -> (PathBuf, Vec<RecordBatch>) {
    let study = parse_study(SMALL, "small.toml").unwrap();
    let mut opts = RunOptions::for_study(&study);
    opts.out_dir = temp_dir(tag);
    opts.threads = Some(threads);
    opts.lanes = Some(cfp_mc::integrate::lanes::LaneWidth::from_lanes(lanes).unwrap());
    opts.part_runs = part_runs;
    opts.progress = Progress::Quiet;
    run_study(&study, &opts).unwrap();
    let mut parts: Vec<PathBuf> = std::fs::read_dir(opts.out_dir.join("parts"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    parts.sort();
    let mut batches = Vec::new();
    for p in parts {
        let f = std::fs::File::open(&p).unwrap();
        let reader = ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap();
        batches.extend(reader.map(|b| b.unwrap()));
    }
    (opts.out_dir, batches)
}

fn rows_text(b: &[RecordBatch]) -> Vec<String> {
    let schema = b[0].schema();
    let mut out = Vec::new();
    for batch in b {
        for r in 0..batch.num_rows() {
            let mut line = String::new();
            for (i, f) in schema.fields().iter().enumerate() {
                let col = batch.column(i);
                let v = match f.data_type() {
                    DataType::Float64 => {
                        let a = col.as_any().downcast_ref::<arrow_array::Float64Array>().unwrap();
                        format!("{:016x}", a.value(r).to_bits())
                    }
                    DataType::Int64 => {
                        col.as_any().downcast_ref::<arrow_array::Int64Array>().unwrap().value(r).to_string()
                    }
                    DataType::Int32 => {
                        col.as_any().downcast_ref::<arrow_array::Int32Array>().unwrap().value(r).to_string()
                    }
                    DataType::Boolean => {
                        col.as_any().downcast_ref::<arrow_array::BooleanArray>().unwrap().value(r).to_string()
                    }
                    DataType::Utf8 => {
                        col.as_any().downcast_ref::<arrow_array::StringArray>().unwrap().value(r).to_string()
                    }
                    other => panic!("unexpected type {other}"),
                };
                line.push_str(&format!("{}={v};", f.name()));
            }
            out.push(line);
        }
    }
    out
}

#[test]
fn rows_are_identical_across_threads_lanes_and_parts() {
    let (dir_a, a) = run(1, 8, 16384, "t1");
    let (dir_b, b) = run(2, 8, 16384, "t2");
    let (dir_c, c) = run(2, 4, 4, "w4");
    let (ra, rb, rc) = (rows_text(&a), rows_text(&b), rows_text(&c));
    assert_eq!(ra.len(), 18);
    assert_eq!(ra, rb, "1 vs 2 threads");
    assert_eq!(ra, rc, "lane width 8 vs 4, 1 part vs 5 parts");
    for d in [dir_a, dir_b, dir_c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn schema_metadata_manifest_summary() {
    let (dir, batches) = run(2, 8, 16384, "schema");
    let schema = batches[0].schema();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    for want in [
        "run_id",
        "point",
        "replicate",
        "bias_v",
        "k_t_n_per_m",
        "length_mm",
        "fhm_mean_nm",
        "fhm_rms_nm",
        "fhm_pkpk_nm",
        "fhm_max_abs_nm",
        "gap_min_nm",
        "gap_max_nm",
        "contact_events",
        "contact_time_us",
        "max_penetration_nm",
        "v_mean_v",
        "v_rms_v",
        "v_peak_v",
        "v_pkpk_v",
        "v_saturated_frac",
        "obs_err_rms_nm",
        "status",
        "pass",
        "open_fhm_rms_nm",
        "open_status",
        "open_pass",
    ] {
        assert!(names.contains(&want), "missing column {want}: {names:?}");
    }
    for f in schema.fields() {
        assert!(
            matches!(
                f.data_type(),
                DataType::Float64 | DataType::Int64 | DataType::Int32 | DataType::Boolean | DataType::Utf8
            ),
            "{} has type {}",
            f.name(),
            f.data_type()
        );
        // Only "not applicable" values are nulls (docs/reference.md): the divergence
        // time of a run that did not diverge, the first contact of a run that
        // never touched, the observer error open loop.
        let may_be_null =
            ["diverged_at_us", "first_contact_us", "obs_err_rms_nm"].iter().any(|n| f.name().ends_with(n));
        assert_eq!(f.is_nullable(), may_be_null, "{} nullable: {}", f.name(), f.is_nullable());
    }
    let rows = rows_text(&batches);
    // Point 1 is bias 1 V; common random numbers: replicate r has the same k_t at both points.
    assert!(rows[0].contains("point=0;") && rows[9].contains("point=1;"));
    let kt = |r: &str| r.split(';').find(|c| c.starts_with("k_t_n_per_m=")).unwrap().to_string();
    assert_eq!(kt(&rows[2]), kt(&rows[11]));
    // The open loop with forces has no equilibrium out of contact: it
    // starts from rest, snaps in, and is `unstable` (docs/model.md §14).
    assert!(rows.iter().all(|r| r.contains("open_status=unstable;")), "the open loop with forces cannot fly");
    let part = std::fs::File::open(dir.join("parts").join("part-00000.parquet")).unwrap();
    let meta = ParquetRecordBatchReaderBuilder::try_new(part).unwrap().metadata().clone();
    let kv = meta.file_metadata().key_value_metadata().unwrap();
    let get = |k: &str| kv.iter().find(|e| e.key == k).and_then(|e| e.value.clone()).unwrap();
    assert_eq!(get("cfp_mc.spec"), SMALL);
    assert_eq!(get("cfp_mc.engine_version"), env!("CARGO_PKG_VERSION"));
    // The build's provenance beside the version: the commit (12 hex digits in
    // a checkout) and the vector features it was compiled for.
    let commit = get("cfp_mc.git_commit");
    assert!(commit == "unknown" || (commit.len() == 12 && commit.chars().all(|c| c.is_ascii_hexdigit())), "{commit}");
    assert!(get("cfp_mc.target_features").contains("sse2") || cfg!(not(target_arch = "x86_64")));
    // The portable build: no AVX in the compile-time features; the level is chosen at run time.
    assert!(!get("cfp_mc.target_features").contains("avx"), "{}", get("cfp_mc.target_features"));
    assert_eq!(get("cfp_mc.kernel_isa"), cfp_mc::integrate::isa::Isa::active().name());
    assert_eq!(get("cfp_mc.spec_hash").len(), 16);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["complete"], true);
    assert_eq!(manifest["runs_total"], 18);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let points = summary["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    for p in points {
        let (y, lo, hi) =
            (p["yield"].as_f64().unwrap(), p["yield_lo"].as_f64().unwrap(), p["yield_hi"].as_f64().unwrap());
        assert!(lo <= y && y <= hi);
        assert_eq!(p["runs"], 9);
    }
    assert!(dir.join("traces").join("traces.parquet").exists());
    let err = run_study(
        &parse_study(SMALL, "small.toml").unwrap(),
        &RunOptions {
            out_dir: dir.clone(),
            progress: Progress::Quiet,
            ..RunOptions::for_study(&parse_study(SMALL, "s").unwrap())
        },
    );
    assert!(err.unwrap_err().to_string().contains("--force"), "an existing study is not overwritten");
    // `--runs` lowered below a traced run: refused before anything runs.
    let fewer = parse_study(SMALL, "small.toml").unwrap();
    let e = fewer.with_overrides(Overrides { runs: Some(1), seed: None }).unwrap_err().to_string();
    assert!(e.contains("trace_runs names run 3"), "{e}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn not_applicable_values_are_nulls() {
    // A closed-loop study with open-loop twins: no run diverges, the twins
    // have no observer.
    let study = parse_study(SMALL, "small.toml").unwrap();
    let mut opts = RunOptions::for_study(&study);
    opts.out_dir = temp_dir("nulls");
    opts.progress = Progress::Quiet;
    run_study(&study, &opts).unwrap();
    let f = std::fs::File::open(opts.out_dir.join("parts").join("part-00000.parquet")).unwrap();
    let batch = ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap().next().unwrap().unwrap();
    let nulls = |name: &str| batch.column_by_name(name).unwrap().null_count();
    let n = batch.num_rows();
    assert_eq!(nulls("diverged_at_us"), n);
    assert_eq!(nulls("open_obs_err_rms_nm"), n);
    assert_eq!(nulls("obs_err_rms_nm"), 0);
    let _ = std::fs::remove_dir_all(&opts.out_dir);
}

#[test]
fn a_failed_per_run_design_is_a_row_not_the_end_of_the_study() {
    let text = "[study]\nname = \"pr\"\nruns = 16\nseed = 2\nduration_ms = 0.02\nsettle_ms = 0.005\n\
                [controller]\ndesign = \"per_run\"\n\
                [vary]\nk_t_n_per_m = { dist = \"choice\", values = [3.0e5, 1.0e300] }\n";
    let study = parse_study(text, "pr.toml").unwrap();
    let mut opts = RunOptions::for_study(&study);
    opts.out_dir = temp_dir("design-failed");
    opts.progress = Progress::Quiet;
    let rep = run_study(&study, &opts).unwrap();
    let p = &rep.summary.points[0];
    assert_eq!(p.runs, 16);
    let failed = p.status["design_failed"];
    assert!(failed > 0 && failed < 16, "{:?}", p.status);
    assert_eq!(p.passes + failed, 16, "the others fly: {:?}", p.status);
    let _ = std::fs::remove_dir_all(&opts.out_dir);
}
