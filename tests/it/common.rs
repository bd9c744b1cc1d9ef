//! Shared helpers of the integration tests.
#![allow(dead_code)]

use cfp_mc::integrate::start_of;
use cfp_mc::integrate::{oracle, Numerics};
use cfp_mc::stats::RunStats;
use cfp_mc::study::{parse_study, PreparedRun, Sampler, Study};

/// Parse a study from text, panicking with its errors.
pub fn study(text: &str) -> Study {
    parse_study(text, "<test>").unwrap_or_else(|e| panic!("{e}"))
}

/// A prepared run on the scalar oracle path (`integrate::oracle`).
pub fn simulate_prepared(run: &mut PreparedRun, num: &Numerics) -> RunStats {
    let noise = &mut run.noise;
    oracle::simulate(&run.model, num, &start_of(&run.model, num.start), || noise.next_sample(), None)
}

/// Run `run_id` of `text` on the scalar oracle path.
pub fn single(text: &str, run_id: u64, closed: bool) -> RunStats {
    let st = study(text);
    let sampler = Sampler::new(&st).unwrap();
    let mut run = sampler.prepare(run_id, closed).unwrap();
    simulate_prepared(&mut run, &st.numerics())
}

/// `|got - want| ≤ max(rel·|want|, abs)`.
pub fn close(got: f64, want: f64, rel: f64, abs: f64) -> bool {
    (got - want).abs() <= (rel * want.abs()).max(abs)
}

/// A paper case: harmonic 2 nm pk-pk at `lambda_mm`, duration 0.5 ms, from
/// rest with the disk present from the start (the paper's time series,
/// docs/model.md §11).
pub fn paper_case(lambda_mm: f64, closed: bool, forces: bool, bias: f64) -> String {
    format!(
        "[study]\nname = \"case\"\nruns = 1\nduration_ms = 0.5\nsettle_ms = 0.2\nstart = \"rest\"\nfade_in_ms = 0\n\
         [forces]\nenabled = {forces}\nbias_v = {bias}\n[controller]\nenabled = {closed}\n\
         [[disk.harmonic]]\namplitude_pkpk_nm = 2.0\nwavelength_mm = {lambda_mm}\nphase_rad = 0.0\n"
    )
}

/// Every row of the Parquet parts in `dir`, each as strings (f64 by bit
/// pattern), sorted by `run_id` (the first column): equal values, equal rows.
pub fn rows(dir: &std::path::Path) -> Vec<Vec<String>> {
    let mut names: Vec<_> = std::fs::read_dir(dir.join("parts"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.file_name().unwrap().to_string_lossy().starts_with("part-"))
        .collect();
    names.sort();
    file_rows(&names)
}

/// Every row of the Parquet `files`, each as strings (f64 by bit pattern),
/// sorted by the first column.
pub fn file_rows(files: &[std::path::PathBuf]) -> Vec<Vec<String>> {
    use arrow_array::{Array, BooleanArray, Float64Array, Int32Array, Int64Array, StringArray};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let mut out = Vec::new();
    for path in files {
        let reader =
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap().build().unwrap();
        for batch in reader {
            let batch = batch.unwrap();
            for i in 0..batch.num_rows() {
                let row = batch
                    .columns()
                    .iter()
                    .map(|c| {
                        let a = c.as_any();
                        if c.is_null(i) {
                            "null".to_string()
                        } else if let Some(v) = a.downcast_ref::<Int64Array>() {
                            v.value(i).to_string()
                        } else if let Some(v) = a.downcast_ref::<Int32Array>() {
                            v.value(i).to_string()
                        } else if let Some(v) = a.downcast_ref::<Float64Array>() {
                            format!("{:016x}", v.value(i).to_bits())
                        } else if let Some(v) = a.downcast_ref::<BooleanArray>() {
                            v.value(i).to_string()
                        } else if let Some(v) = a.downcast_ref::<StringArray>() {
                            v.value(i).to_string()
                        } else {
                            panic!("unexpected column type {:?}", c.data_type())
                        }
                    })
                    .collect();
                out.push(row);
            }
        }
    }
    out.sort_by_key(|r: &Vec<String>| r[0].parse::<i64>().unwrap());
    out
}

/// A fresh empty folder under the system temp dir.
pub fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("cfp-mc-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
