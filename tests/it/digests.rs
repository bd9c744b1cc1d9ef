//! Results pinned to stored digests: every shipped spec (`specs/*.toml`), run
//! with at most 24 runs per point through the `cfp-mc` binary, must give the
//! rows and `summary.json` recorded in `tests/data/digests.txt`, bit for bit,
//! and traces within 1e-9 (relative) of the recorded aggregates.
//!
//! `tests/data/digests-rest.txt` holds the rows and traces of the engine
//! before runs started in steady flight: every shipped spec run with
//! `start = "rest"` and `fade_in_ms = 0` must still give them bit for bit
//! (re-record it, with `CFP_MC_RECORD_REST_DIGESTS=1`, only for a change
//! meant to change runs from rest, or a spec whose text changed).
//!
//! Each Parquet column is digested on its own (FNV-1a over the values' bit
//! patterns in run order), so a change that adds a column leaves the others'
//! digests as they were; a digest line names what it covers. After a change
//! that is meant to change results, re-record with
//! `CFP_MC_RECORD_DIGESTS=1 cargo test --release --test it digests::` and say why in the
//! commit.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use arrow_array::{Array, BooleanArray, Float64Array, Int32Array, Int64Array, StringArray};
use cfp_mc::integrate::isa::{Isa, ISA_ENV};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

const RECORD: &str = "tests/data/digests.txt";
const RECORD_REST: &str = "tests/data/digests-rest.txt";
const MAX_RUNS: u64 = 24;

fn fnv(hash: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *hash ^= *b as u64;
        *hash = hash.wrapping_mul(0x100000001b3);
    }
}

/// Every Parquet file below `dir` whose name starts with `part-`, in name order.
fn part_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().unwrap().to_string_lossy().starts_with("part-")
                && p.extension().is_some_and(|x| x == "parquet")
            {
                out.push(p);
            }
        }
    }
    out.sort_by_key(|p| p.file_name().unwrap().to_os_string());
    out
}

/// Per column: the FNV-1a digest of its values in file and row order.
fn column_digests(files: &[PathBuf]) -> BTreeMap<String, u64> {
    let mut out: BTreeMap<String, u64> = BTreeMap::new();
    for path in files {
        let reader =
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap().build().unwrap();
        for batch in reader {
            let batch = batch.unwrap();
            for (field, col) in batch.schema().fields().iter().zip(batch.columns()) {
                let h = out.entry(field.name().to_string()).or_insert(0xcbf29ce484222325);
                let any = col.as_any();
                for i in 0..col.len() {
                    if col.is_null(i) {
                        fnv(h, b"null");
                    } else if let Some(a) = any.downcast_ref::<Float64Array>() {
                        fnv(h, &a.value(i).to_bits().to_le_bytes());
                    } else if let Some(a) = any.downcast_ref::<Int64Array>() {
                        fnv(h, &a.value(i).to_le_bytes());
                    } else if let Some(a) = any.downcast_ref::<Int32Array>() {
                        fnv(h, &(a.value(i) as i64).to_le_bytes());
                    } else if let Some(a) = any.downcast_ref::<BooleanArray>() {
                        fnv(h, &[a.value(i) as u8]);
                    } else if let Some(a) = any.downcast_ref::<StringArray>() {
                        fnv(h, a.value(i).as_bytes());
                        fnv(h, &[0]);
                    } else {
                        panic!(
                            "{}: column {} has an unexpected type {:?}",
                            path.display(),
                            field.name(),
                            col.data_type()
                        );
                    }
                }
            }
        }
    }
    out
}

/// Per trace column: `sum |x|` and `sum x²` over the file.
fn trace_aggregates(path: &Path) -> BTreeMap<String, (f64, f64)> {
    let mut out: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap().build().unwrap();
    for batch in reader {
        let batch = batch.unwrap();
        for (field, col) in batch.schema().fields().iter().zip(batch.columns()) {
            let e = out.entry(field.name().to_string()).or_insert((0.0, 0.0));
            let any = col.as_any();
            let vals: Vec<f64> = if let Some(a) = any.downcast_ref::<Float64Array>() {
                (0..a.len()).filter(|&i| !a.is_null(i)).map(|i| a.value(i)).collect()
            } else if let Some(a) = any.downcast_ref::<Int64Array>() {
                a.values().iter().map(|&v| v as f64).collect()
            } else {
                continue;
            };
            for v in vals {
                e.0 += v.abs();
                e.1 += v * v;
            }
        }
    }
    out
}

fn shipped_specs() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("specs")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    v
}

/// Runs per point in the spec text (`[study] runs`).
fn spec_runs(path: &Path) -> u64 {
    let text = std::fs::read_to_string(path).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    table["study"].get("runs").and_then(|v| v.as_integer()).unwrap_or(1000) as u64
}

/// The runs a spec is checked with: at most `MAX_RUNS` per point; a
/// rare-event spec (`method`) gets two of its levels.
fn check_runs(path: &Path) -> u64 {
    let table: toml::Table = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    match table["study"].get("method") {
        Some(_) => 2 * table["study"].get("level_runs").and_then(|v| v.as_integer()).unwrap_or(1000) as u64,
        None => spec_runs(path).min(MAX_RUNS),
    }
}

/// Digest lines (`spec kind name value`) of `specs`, run at the kernel level
/// `isa` (`CFP_MC_ISA`; `None`: the best this CPU has).
fn digest_lines(tmp: &Path, specs: &[PathBuf], isa: Option<Isa>) -> Vec<String> {
    let bin = env!("CARGO_BIN_EXE_cfp-mc");
    let mut lines = Vec::new();
    for spec in specs {
        let stem = spec.file_stem().unwrap().to_string_lossy().to_string();
        let out = tmp.join(&stem);
        let runs = check_runs(spec);
        let mut cmd = Command::new(bin);
        cmd.args(["run", spec.to_str().unwrap(), "--quiet", "--threads", "2", "--runs", &runs.to_string(), "--out"])
            .arg(&out);
        if let Some(isa) = isa {
            cmd.env(ISA_ENV, isa.name());
        }
        let status = cmd.status().unwrap();
        assert!(status.success(), "cfp-mc run {} failed", spec.display());
        let manifest: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
        let want = isa.unwrap_or_else(Isa::best).name();
        assert_eq!(manifest["kernel_isa"], want, "{stem}: the manifest names the level the parts ran at");
        for (col, h) in column_digests(&part_files(&out)) {
            lines.push(format!("{stem} column {col} {h:016x}"));
        }
        let summary = std::fs::read(out.join("summary.json")).unwrap();
        let mut h = 0xcbf29ce484222325;
        fnv(&mut h, &summary);
        lines.push(format!("{stem} summary summary.json {h:016x}"));
        let traces = ["traces/traces.parquet", "_traces/traces.parquet"].map(|t| out.join(t));
        if let Some(t) = traces.iter().find(|p| p.exists()) {
            for (col, (a, s)) in trace_aggregates(t) {
                lines.push(format!("{stem} trace {col} {a:.17e} {s:.17e}"));
            }
        }
    }
    lines
}

#[test]
fn shipped_specs_match_stored_digests() {
    let tmp = std::env::temp_dir().join(format!("cfp-mc-digests-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let lines = digest_lines(&tmp, &shipped_specs(), None);
    let _ = std::fs::remove_dir_all(&tmp);
    if std::env::var_os("CFP_MC_RECORD_DIGESTS").is_some() {
        std::fs::create_dir_all("tests/data").unwrap();
        std::fs::write(RECORD, lines.join("\n") + "\n").unwrap();
        return;
    }
    let stored = std::fs::read_to_string(RECORD).expect("tests/data/digests.txt (record with CFP_MC_RECORD_DIGESTS=1)");
    check_against(&lines, stored.lines());
}

/// `spec` as a copy in `dir` (same file name) that starts its runs from rest
/// with the disk there at once.
fn from_rest(spec: &Path, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(spec).unwrap();
    let text = if text.contains("start = \"rest\"") {
        text
    } else {
        text.replacen("[study]\n", "[study]\nstart = \"rest\"\nfade_in_ms = 0.0\n", 1)
    };
    let out = dir.join(spec.file_name().unwrap());
    std::fs::write(&out, text).unwrap();
    out
}

/// `start = "rest"` reproduces the rows and traces of every shipped spec as
/// the engine wrote them before runs started in steady flight (the summary,
/// which gained fields, aside).
#[test]
fn starting_from_rest_reproduces_the_earlier_rows() {
    let tmp = std::env::temp_dir().join(format!("cfp-mc-digests-rest-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let specs_dir = tmp.join("specs");
    std::fs::create_dir_all(&specs_dir).unwrap();
    let specs: Vec<PathBuf> = shipped_specs().iter().map(|s| from_rest(s, &specs_dir)).collect();
    // The copies read their data files (relative to the study file) beside them.
    std::fs::create_dir_all(specs_dir.join("data")).unwrap();
    for e in std::fs::read_dir("specs/data").unwrap().flatten() {
        std::fs::copy(e.path(), specs_dir.join("data").join(e.file_name())).unwrap();
    }
    let lines = digest_lines(&tmp.join("out"), &specs, None);
    let _ = std::fs::remove_dir_all(&tmp);
    if std::env::var_os("CFP_MC_RECORD_REST_DIGESTS").is_some() {
        let rows: Vec<&String> = lines.iter().filter(|l| !l.contains(" summary ")).collect();
        std::fs::write(RECORD_REST, rows.iter().map(|l| format!("{l}\n")).collect::<String>()).unwrap();
        return;
    }
    let stored = std::fs::read_to_string(RECORD_REST).expect("tests/data/digests-rest.txt");
    assert!(stored.lines().count() > 400, "the record covers every shipped spec");
    check_against(&lines, stored.lines());
}

/// The portable binary forced to each kernel level this CPU has (baseline,
/// x86-64-v3, x86-64-v4) writes the stored rows bit for bit: a study with
/// tolerances, random waviness and bumps, and the paper's contact case.
#[test]
fn every_kernel_level_matches_the_stored_digests() {
    let specs: Vec<PathBuf> = ["specs/yield-physical.toml", "specs/paper-fig24.toml"].map(PathBuf::from).to_vec();
    let stored = std::fs::read_to_string(RECORD).expect("tests/data/digests.txt (record with CFP_MC_RECORD_DIGESTS=1)");
    let ours =
        |l: &&str| specs.iter().any(|p| l.starts_with(&format!("{} ", p.file_stem().unwrap().to_string_lossy())));
    let wanted: Vec<&str> = stored.lines().filter(ours).collect();
    assert!(wanted.len() > 40, "the stored digests cover both specs");
    eprintln!("kernel levels checked: {:?}", Isa::available());
    for isa in Isa::available() {
        let tmp = std::env::temp_dir().join(format!("cfp-mc-digests-{}-{}", isa.name(), std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let lines = digest_lines(&tmp, &specs, Some(isa));
        let _ = std::fs::remove_dir_all(&tmp);
        check_against(&lines, wanted.iter().copied());
    }
}

/// Every stored line in `stored` is matched by `lines` (traces within 1e-9).
fn check_against<'a>(lines: &[String], stored: impl Iterator<Item = &'a str>) {
    let got: BTreeMap<String, String> = lines
        .iter()
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').unwrap();
            (k.to_string(), v.to_string())
        })
        .collect();
    let mut bad = Vec::new();
    for want in stored.filter(|l| !l.trim().is_empty()) {
        let parts: Vec<&str> = want.split(' ').collect();
        if parts[1] == "trace" {
            let key = parts[..3].join(" ");
            let found = lines.iter().find(|l| l.starts_with(&format!("{key} ")));
            let Some(found) = found else {
                bad.push(format!("missing: {key}"));
                continue;
            };
            let f: Vec<f64> = found.split(' ').skip(3).map(|v| v.parse().unwrap()).collect();
            let w: Vec<f64> = parts[3..].iter().map(|v| v.parse().unwrap()).collect();
            for (g, w) in f.iter().zip(&w) {
                if (g - w).abs() > 1e-9 * w.abs().max(1e-300) {
                    bad.push(format!("{key}: {g:e} vs stored {w:e}"));
                }
            }
        } else {
            let (key, value) = want.rsplit_once(' ').unwrap();
            match got.get(key) {
                Some(v) if v == value => {}
                Some(v) => bad.push(format!("{key}: {v} vs stored {value}")),
                None => bad.push(format!("missing: {key}")),
            }
        }
    }
    assert!(bad.is_empty(), "results differ from tests/data/digests.txt:\n{}", bad.join("\n"));
}
