//! `cfp-mc run --report` / `cfp-mc report`: every figure is there, each SVG
//! parses as XML and holds data marks, and `index.html` is self-contained.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_cfp-mc");

const SPEC: &str = r#"
[study]
name = "report"
runs = 40
seed = 3
duration_ms = 0.05
settle_ms = 0.01

[[disk.harmonic]]
amplitude_pkpk_nm = 2.0
wavelength_mm = 0.2

[vary]
length_mm = { dist = "uniform", rel = 0.02 }
fh0_nm = { dist = "normal", sd = 0.05, clip = [2.2, 2.5] }

[sweep]
bias_v = [0.0, 1.0]

[output]
trace_runs = [0, 41]
trace_decimate = 5
"#;

/// `cfp-mc run SPEC --report` of `text` in a fresh temporary folder `tag`:
/// the folder and the study folder in it.
fn run_with_report(tag: &str, text: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("cfp-mc-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, text).unwrap();
    let out = dir.join("study");
    let o = Command::new(BIN)
        .args(["run", spec.to_str().unwrap(), "--quiet", "--report", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (dir, out)
}

/// Elements that carry data in plotters' SVG output.
fn marks(doc: &roxmltree::Document) -> usize {
    doc.descendants()
        .filter(|n| matches!(n.tag_name().name(), "rect" | "circle" | "polyline" | "path" | "line"))
        .count()
}

#[test]
fn the_report_has_every_figure_as_valid_svg_with_data() {
    let (dir, out) = run_with_report("report", SPEC);
    let report = out.join("report");
    let figures = [
        "yield_vs_bias_v.svg",
        "status_by_point.svg",
        "hist_fhm_rms_nm.svg",
        "hist_fhm_max_abs_nm.svg",
        "hist_v_peak_v.svg",
        "contact_rate.svg",
        "trace_gap_nm.svg",
        "trace_v_ctrl_v.svg",
        "sensitivity.svg",
    ];
    let html = std::fs::read_to_string(report.join("index.html")).unwrap();
    for f in figures {
        let text = std::fs::read_to_string(report.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{f} is not XML: {e}"));
        assert_eq!(doc.root_element().tag_name().name(), "svg", "{f}");
        assert!(marks(&doc) > 10, "{f} holds {} marks", marks(&doc));
        assert!(html.contains(&format!("<figure id=\"{f}\">")), "index.html lacks {f}");
    }
    // The ±10 %-of-FH0 limit is marked on the FHM histograms.
    let hist = std::fs::read_to_string(report.join("hist_fhm_max_abs_nm.svg")).unwrap();
    assert!(hist.contains("10 % of FH0 = 0.235 nm"), "limit not marked");
    // Self-contained: no external resources, no scripts.
    for external in ["http://", "https://", "<script", "<link", "src="] {
        assert!(!html.replace("http://www.w3.org", "").contains(external), "index.html has {external}");
    }
    // The worst-run table offers the re-run command, and the sensitivity table names the varied inputs.
    assert!(html.contains("cfp-mc trace ") && html.contains("--run-id "), "no re-run commands");
    assert!(html.contains("length_mm") && html.contains("fh0_nm") && html.contains("ρ with pass"));
    // summary.json ranks the same inputs.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let keys: Vec<&str> =
        summary["sensitivity"].as_array().unwrap().iter().map(|s| s["key"].as_str().unwrap()).collect();
    assert_eq!(keys.len(), 2);
    assert!(keys.contains(&"length_mm") && keys.contains(&"fh0_nm"), "{keys:?}");
    // `cfp-mc report` on a folder that is not a study: exit 2.
    let o = Command::new(BIN).args(["report", dir.to_str().unwrap()]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A design comparison (`[sweep] law` × `design`, words): the report draws
/// the yield per point, its table names each point's law and design with the
/// p95 columns, and the worst runs show the words.
#[test]
fn a_design_comparison_report_names_the_designs() {
    let text = SPEC.replace(
        "[sweep]\nbias_v = [0.0, 1.0]\n",
        "[sweep]\nlaw = [\"paper\", \"disturbance_observer\"]\ndesign = [\"nominal\", \"per_run\"]\n",
    );
    let (dir, out) = run_with_report("report-designs", &text);
    let html = std::fs::read_to_string(out.join("report").join("index.html")).unwrap();
    for want in ["design = per_run, law = disturbance_observer", "V peak p95", "max |FHM| p95", "Yield per sweep point"]
    {
        assert!(html.contains(want), "the report lacks {want:?}");
    }
    let svg = std::fs::read_to_string(out.join("report").join("yield.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(marks(&doc) > 4);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["points"][3]["sweep"][1][1], "disturbance_observer");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The column reader names a column it was asked for and did not find, and
/// reads a word column as text (not as an empty numeric one).
#[test]
fn a_missing_column_is_named() {
    let (_dir, out) = run_with_report("report-columns", SPEC);
    let parts = out.join("parts");
    let e = cfp_mc::store::table::read_columns(&parts, &["run_id", "no_such_column"], 100).unwrap_err();
    assert!(e.to_string().contains("no_such_column"), "{e}");
    let c = cfp_mc::store::table::read_columns(&parts, &["run_id", "status"], 100).unwrap();
    assert_eq!(c.get("run_id").len(), 80);
    assert_eq!(c.status.len(), 80);
    assert_eq!(c.rows(), 80);
}

/// A copy of yield-baseline, short: its report leads with the answer.
fn baseline_copy(name: &str, kappa: f64) -> String {
    let text = std::fs::read_to_string("specs/yield-baseline.toml").unwrap();
    text.replacen("name = \"yield-baseline\"", &format!("name = \"{name}\""), 1)
        .replacen("runs = 10000", "runs = 300", 1)
        .replacen("duration_ms = 1.0", "duration_ms = 0.3", 1)
        .replacen("settle_ms = 0.2", "settle_ms = 0.1", 1)
        .replacen("[controller]\n", &format!("[controller]\nobserver_kappa = {kappa}\n"), 1)
}

#[test]
fn the_report_leads_with_the_yield_its_failure_modes_and_the_top_input() {
    let (_dir, out) = run_with_report("report-overview", &baseline_copy("overview", 3.0));
    let html = std::fs::read_to_string(out.join("report/index.html")).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // The top input by |ρ| with pass.
    let top = summary["sensitivity"]
        .as_array()
        .unwrap()
        .iter()
        .max_by(|a, b| a["rho_pass"].as_f64().unwrap().abs().total_cmp(&b["rho_pass"].as_f64().unwrap().abs()))
        .unwrap()["key"]
        .as_str()
        .unwrap()
        .to_string();
    let overview = html.find("id=\"overview\"").expect("an overview");
    let first_figure = html.find("<figure id=\"").expect("figures");
    assert!(overview < first_figure, "the overview comes first");
    let id = &html[first_figure + "<figure id=\"".len()..];
    let id = &id[..id.find('"').unwrap()];
    assert_eq!(id, format!("yield_by_{top}.svg"), "the first figure is the top input's");
    let head = &html[overview..first_figure];
    assert!(head.contains("class=\"headline\">Yield <b>"), "the yield as a number");
    assert!(head.contains("class=\"modes\"") && head.contains("title=\"ok "), "the failure-mode bar");
    assert!(head.contains("class=\"drivers\">What decides it"), "the driver sentence:\n{head}");
    // A failure map of the top two inputs, drawn, with a title for screen readers.
    let map = std::fs::read_dir(out.join("report"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .find(|f| f.starts_with(&format!("map_{top}_")))
        .expect("a failure map of the top input");
    let svg = std::fs::read_to_string(out.join("report").join(&map)).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(marks(&doc) > 100, "the map holds the runs");
    // The instability boundary of the paper's physics is a line in the plane of its two top inputs.
    assert!(svg.contains("margin = 0 (plane fit"), "the margin's zero line on {map}");
    assert!(html.contains("<title>Where sliders fail"), "figures carry an SVG <title>");
}

#[test]
fn a_compare_report_shows_the_paired_differences_and_the_sliders_that_changed() {
    let (dir, a) = run_with_report("report-compare-a", &baseline_copy("slow", 3.0));
    let (_d, b) = run_with_report("report-compare-b", &baseline_copy("fast", 6.5));
    let page = dir.join("page");
    let o = Command::new(BIN)
        .args(["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--report", "--out", page.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(page.join("index.html")).unwrap();
    assert!(html.contains("Paired: run i is the same slider"), "paired");
    assert!(html.contains("<th>B − A</th><th>95 % CI</th>") && html.contains(" pts</td><td>["));
    assert!(html.contains("The sliders that changed status"), "the changed sliders are listed");
    let doc = roxmltree::Document::parse(&html[html.find("<svg").unwrap()..html.find("</svg>").unwrap() + 6]).unwrap();
    assert!(marks(&doc) > 3);
    // A second page into the same folder replaces the first; a foreign folder is refused.
    let o = Command::new(BIN)
        .args(["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--report", "--out", page.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success());
    let o = Command::new(BIN)
        .args(["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--report", "--out", a.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}
