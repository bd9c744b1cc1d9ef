//! Measured marginals, `dist = "data"` (docs/model.md §15): the draws
//! reproduce the file's quantiles, stay within its extremes, follow a
//! correlation, and the file is part of the study (a changed file is
//! refused by `--resume` and the readers); bad data is refused with its
//! file and line.

use std::path::Path;
use std::process::Command;

use cfp_mc::study::{read_study, Sampler};

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

/// `n` measured values of k_t (N/m), deterministic and skewed.
fn measured(n: usize) -> Vec<f64> {
    (0..n).map(|i| 2.7e5 + 6.0e4 * ((i * 7919 % n) as f64 / n as f64).powf(1.5)).collect()
}

/// A study in `dir` whose `k_t_n_per_m` is the column `k_t` of `sliders.csv`.
fn study(dir: &Path, runs: u64, extra: &str) -> std::path::PathBuf {
    let values = measured(200);
    let mut csv = String::from("serial,k_t\n");
    for (i, v) in values.iter().enumerate() {
        csv.push_str(&format!("s{i},{v}\n"));
    }
    std::fs::create_dir_all(dir.join("data")).unwrap();
    std::fs::write(dir.join("data/sliders.csv"), csv).unwrap();
    let spec = format!(
        "[study]\nname = \"d\"\nruns = {runs}\nduration_ms = 0.05\nsettle_ms = 0.02\n\
         [vary]\nk_t_n_per_m = {{ dist = \"data\", file = \"data/sliders.csv\", column = \"k_t\" }}\n\
         length_mm = {{ dist = \"uniform\", rel = 0.01 }}\n{extra}"
    );
    let p = dir.join("d.toml");
    std::fs::write(&p, spec).unwrap();
    p
}

/// 100,000 draws reproduce the file's quantiles within 1/n and never leave
/// its extremes.
#[test]
fn a_data_marginal_reproduces_the_files_quantiles() {
    let dir = crate::common::temp_dir("data-quantiles");
    let st = read_study(&study(&dir, 100_000, "[controller]\nenabled = false\n")).unwrap_or_else(|e| panic!("{e}"));
    let sampler = Sampler::new(&st).unwrap();
    let col = st.input_columns().iter().position(|k| k.name() == "k_t_n_per_m").unwrap();
    let mut draws: Vec<f64> = (0..100_000).map(|i| sampler.prepare(i, false).unwrap().inputs[col]).collect();
    draws.sort_by(f64::total_cmp);
    let mut data = measured(200);
    data.sort_by(f64::total_cmp);
    let n = data.len() as f64;
    assert!(draws[0] >= data[0] && draws[draws.len() - 1] <= data[data.len() - 1]);
    // The empirical CDF of the draws at each order statistic is within 1/n
    // of the file's (type 7: (i) / (n - 1) at x_(i)).
    for (i, &x) in data.iter().enumerate() {
        let below = draws.partition_point(|&d| d <= x) as f64 / draws.len() as f64;
        let want = i as f64 / (n - 1.0);
        assert!((below - want).abs() <= 1.0 / n, "x_({i}) = {x}: {below} against {want}");
    }
}

/// The data file is part of the study: its digest is in the manifest, and
/// `--resume` and `report` refuse the study once the file changed.
#[test]
fn a_changed_data_file_is_refused() {
    let dir = crate::common::temp_dir("data-changed");
    let spec = study(&dir, 20, "");
    let run = |args: &[&str]| Command::new(BIN).current_dir(&dir).args(args).output().unwrap();
    let o = run(&["run", spec.to_str().unwrap(), "--out", "st", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("st/manifest.json")).unwrap()).unwrap();
    assert_eq!(m["data_files"][0]["path"], "data/sliders.csv", "{m}");
    assert_eq!(m["data_files"][0]["digest"].as_str().unwrap().len(), 16, "{m}");
    let o = run(&["report", "st"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.join("data/sliders.csv")).unwrap();
    std::fs::write(dir.join("data/sliders.csv"), csv.replace("s0,", "s0x,")).unwrap();
    for args in [vec!["run", spec.to_str().unwrap(), "--out", "st", "--quiet", "--resume"], vec!["report", "st"]] {
        let o = run(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// Bad data is refused with the file and the line: a missing file or
/// column, a non-numeric cell, NaN, too few rows, and a value outside the
/// key's valid range.
#[test]
fn bad_data_is_refused_with_file_and_line() {
    let dir = crate::common::temp_dir("data-bad");
    let spec = |file: &str, column: &str| {
        format!(
            "[study]\nname = \"b\"\nruns = 10\n[vary]\nk_t_n_per_m = {{ dist = \"data\", file = \"{file}\", column = \"{column}\" }}\n"
        )
    };
    let good: String = (0..20).map(|i| format!("{}\n", 2.9e5 + i as f64)).collect();
    for (name, body, column, needle) in [
        ("none.csv", None, "k_t", "cannot read it"),
        ("cols.csv", Some(format!("k\n{good}")), "k_t", "no column `k_t`"),
        ("text.csv", Some(format!("k_t\n{}abc\n", good)), "k_t", "text.csv:22: `k_t` is \"abc\""),
        ("nan.csv", Some(format!("k_t\n290000\nNaN\n{good}")), "k_t", "nan.csv:3: `k_t` is NaN"),
        ("few.csv", Some("k_t\n290000\n300000\n".to_string()), "k_t", "at least 10"),
        ("range.csv", Some(format!("k_t\n{good}-5\n")), "k_t", "range.csv:22: k_t_n_per_m = -5 is out of range"),
    ] {
        if let Some(b) = body {
            std::fs::write(dir.join(name), b).unwrap();
        }
        let p = dir.join("b.toml");
        std::fs::write(&p, spec(name, column)).unwrap();
        let e = read_study(&p).expect_err(name).to_string();
        assert!(e.contains(needle) && e.contains("b.toml:5:"), "{name}: {e}");
    }
}

/// A `[measured]` table of 30 sliders (k_t, k_l, length) with a serial column.
fn measured_study(dir: &Path, runs: u64) -> std::path::PathBuf {
    let mut csv = String::from("serial,k_t_n_per_m,k_l_n_per_m,length_mm\n");
    for i in 0..30 {
        let f = i as f64 / 29.0;
        csv.push_str(&format!("S{i:03},{},{},{}\n", 2.8e5 + 4.0e4 * f, 1.8e5 + 3.0e4 * f * f, 0.497 + 0.006 * f));
    }
    std::fs::write(dir.join("sliders.csv"), csv).unwrap();
    let spec = format!(
        "[study]\nname = \"m\"\nruns = {runs}\nduration_ms = 0.05\nsettle_ms = 0.02\n\
         [measured]\nfile = \"sliders.csv\"\nignore = [\"serial\"]\n\
         [vary]\nbias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n"
    );
    let p = dir.join("m.toml");
    std::fs::write(&p, spec).unwrap();
    p
}

/// Every run of a `[measured]` study carries exactly one file row's values
/// (and its own `[vary]` draws), with the same rows on 1 and 2 threads and
/// after a kill and `--resume`.
#[test]
fn measured_sliders_are_whole_rows_on_any_thread_count_and_after_resume() {
    let dir = crate::common::temp_dir("measured");
    let spec = measured_study(&dir, 2000);
    let run = |args: &[&str]| Command::new(BIN).current_dir(&dir).args(args).output().unwrap();
    for t in ["1", "2"] {
        let o = run(&[
            "run",
            spec.to_str().unwrap(),
            "--out",
            &format!("t{t}"),
            "--threads",
            t,
            "--quiet",
            "--part-runs",
            "250",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let one = crate::common::rows(&dir.join("t1"));
    assert_eq!(one, crate::common::rows(&dir.join("t2")));
    // Each run's (k_t, k_l, length) is one row of the table.
    let st = read_study(&spec).unwrap();
    let sampler = Sampler::new(&st).unwrap();
    let names: Vec<String> = st.input_columns().iter().map(|k| k.name()).collect();
    let at = |k: &str| names.iter().position(|n| n == k).unwrap();
    let table: Vec<Vec<f64>> = std::fs::read_to_string(dir.join("sliders.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|c| c.parse().unwrap()).collect())
        .collect();
    let mut used = std::collections::BTreeSet::new();
    for id in 0..2000 {
        let r = sampler.prepare(id, true).unwrap();
        let got = [r.inputs[at("k_t_n_per_m")], r.inputs[at("k_l_n_per_m")], r.inputs[at("length_mm")]];
        // The row columns carry file units to 12 significant digits.
        let same = |t: &[f64]| t.iter().zip(&got).all(|(a, b)| (a - b).abs() <= 1e-11 * a.abs());
        let row = table.iter().position(|t| same(t)).unwrap_or_else(|| panic!("run {id}: {got:?}"));
        used.insert(row);
    }
    assert_eq!(used.len(), 30, "2,000 draws with replacement reach every one of 30 sliders");
    // Killed after its first part and resumed: the same rows.
    let out = dir.join("killed");
    let mut child = Command::new(BIN)
        .current_dir(&dir)
        .args(["run", spec.to_str().unwrap(), "--quiet", "--threads", "1", "--part-runs", "250", "--out"])
        .arg(&out)
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !out.join("parts/part-00000.parquet").exists() && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let o = run(&["run", spec.to_str().unwrap(), "--out", "killed", "--quiet", "--part-runs", "250", "--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(crate::common::rows(&out), one);
}

/// A `[measured]` table is refused with its file and line: a column that is
/// not a key, a key `[vary]` also draws, a bad cell, a value out of range,
/// too few sliders; and with a rare-event method.
#[test]
fn bad_measured_tables_are_refused_with_file_and_line() {
    let dir = crate::common::temp_dir("measured-bad");
    let rows: String = (0..12).map(|i| format!("{},0.5\n", 2.9e5 + i as f64)).collect();
    for (body, vary, extra, needle) in [
        (format!("k_t_n_per_m,serial\n{rows}"), "", "", "column `serial`"),
        (
            format!("k_t_n_per_m,length_mm\n{rows}"),
            "length_mm = { dist = \"uniform\", rel = 0.01 }\n",
            "",
            "[vary] also draws",
        ),
        (format!("k_t_n_per_m,length_mm\n{rows}x,0.5\n"), "", "", "t.csv:14: `k_t_n_per_m` is \"x\""),
        (format!("k_t_n_per_m,length_mm\n{rows}-1,0.5\n"), "", "", "t.csv:14: k_t_n_per_m = -1 is out of range"),
        ("k_t_n_per_m,length_mm\n2.9e5,0.5\n".to_string(), "", "", "at least 10"),
        (
            format!("k_t_n_per_m,length_mm\n{rows}"),
            "",
            "method = \"importance\"\nlevel_runs = 100\n",
            "method = \"mc\"",
        ),
    ] {
        std::fs::write(dir.join("t.csv"), body).unwrap();
        let text = format!(
            "[study]\nname = \"t\"\nruns = 100\n{extra}[measured]\nfile = \"t.csv\"\n[vary]\nbias_v = {{ dist = \"uniform\", lo = 0.0, hi = 1.0 }}\n{vary}"
        );
        std::fs::write(dir.join("t.toml"), text).unwrap();
        let e = read_study(&dir.join("t.toml")).expect_err(needle).to_string();
        assert!(e.contains(needle) && e.contains("t.toml:"), "{needle}: {e}");
    }
}

/// The report shows the inputs as drawn: the requested against the realised
/// rank correlation, and each measured input's draws against its file.
#[test]
fn the_report_shows_the_inputs_as_drawn() {
    let dir = crate::common::temp_dir("data-report");
    let spec = study(
        &dir,
        400,
        "k_l_n_per_m = { dist = \"normal\", rel_sd = 0.05 }\n\
         [correlation]\nspearman = [[\"k_t_n_per_m\", \"k_l_n_per_m\", 0.7]]\n",
    );
    let run = |args: &[&str]| Command::new(BIN).current_dir(&dir).args(args).output().unwrap();
    let o = run(&["run", spec.to_str().unwrap(), "--out", "st", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&["report", "st"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(dir.join("st/report/index.html")).unwrap();
    assert!(html.contains("<h2>The inputs as drawn</h2>"), "no section");
    let row = html.find("<td>k_t_n_per_m and k_l_n_per_m</td><td>0.7</td><td>").expect("the correlation row");
    let realised: f64 = html[row..].split("<td>").nth(3).unwrap().split('<').next().unwrap().parse().unwrap();
    assert!((realised - 0.7).abs() < 0.1, "realised {realised} of 400 rows");
    let svg = std::fs::read_to_string(dir.join("st/report/drawn_k_t_n_per_m.svg")).unwrap();
    assert!(svg.contains("400 draws, 200 measured values"), "{}", &svg[..svg.len().min(400)]);
    assert!(html.contains("<figure id=\"drawn_k_t_n_per_m.svg\">"));
}
