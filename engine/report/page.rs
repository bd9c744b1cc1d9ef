//! `DIR/report/`: SVG figures drawn with plotters (SVG backend, no system
//! fonts) and a self-contained `index.html` that inlines them — yield with its
//! 95 % interval against each swept key, histograms of FHM and voltage with
//! the ±10 %-of-FH0 limit, the contact-event rate, the traced runs' gap and
//! voltage against time (the paper's Fig. 18–20 style), the worst runs with
//! their sampled inputs, and the sensitivity ranking.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::chart::Figure;
use super::charts::*;
use super::error::ReportError;
use super::html::esc;
use crate::analysis::format::significant;
use crate::analysis::sensitivity::Sensitivity;
use crate::analysis::summary::PointSummary;
use crate::analysis::Summary;
use crate::store::table::{read_columns, read_files, Columns};
use crate::store::Manifest;
use crate::store::StudyFolder;
use crate::study::keys::Key;
use crate::study::Study;

/// Rows read for the histograms and the worst-run table at most.
pub const REPORT_ROWS: usize = 1_000_000;

/// What the report holds.
#[derive(Debug, Clone)]
pub struct Report {
    /// The `index.html` written.
    pub index: PathBuf,
    /// The SVG figures written, by file name.
    pub figures: Vec<String>,
}

/// What a report is drawn from: the study folder's manifest, summary, spec,
/// rows and traces.
struct Inputs {
    manifest: Manifest,
    summary: Summary,
    study: Study,
    /// Run columns (the listed statistics and every input column).
    cols: Columns,
    /// Trace columns (`run_id`, `t_us`, `gap_nm`, `v_ctrl_v`); empty without traces.
    traces: Columns,
}

impl Inputs {
    /// Read what the report needs from the finished study in `folder`.
    fn read(folder: &StudyFolder) -> Result<Self, ReportError> {
        let dir = folder.root();
        let manifest = Manifest::read(&folder.manifest()).map_err(|e| ReportError::Folder(e.to_string()))?;
        manifest.verify(folder).map_err(ReportError::Folder)?;
        let summary_text = std::fs::read_to_string(folder.summary()).map_err(|_| {
            ReportError::Folder(format!(
                "{} has no summary.json: finish the study (a sharded one with `cfp-mc summarize`)",
                dir.display()
            ))
        })?;
        let summary: Summary =
            serde_json::from_str(&summary_text).map_err(|e| ReportError::Folder(format!("summary.json: {e}")))?;
        let study = manifest
            .study("manifest.json")
            .map_err(|e| ReportError::Folder(format!("the spec in manifest.json does not parse: {e}")))?;
        let missing: Vec<&str> = manifest
            .parts
            .iter()
            .filter(|p| !folder.parts_dir().join(&p.file).is_file())
            .map(|p| p.file.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(ReportError::Folder(format!(
                "{}: the manifest lists parts that are missing ({}); the report would leave their runs out: \
                 run the study again with --resume",
                dir.display(),
                missing.join(", ")
            )));
        }
        let stats = [
            "run_id",
            "point",
            "replicate",
            "pass",
            "fhm_rms_nm",
            "fhm_max_abs_nm",
            "v_peak_v",
            "margin_per_s",
            "bump_max_nm",
            "status",
        ];
        let mut names: Vec<&str> = stats.to_vec();
        names.extend(manifest.columns.iter().map(String::as_str));
        let cols = read_columns(&folder.parts_dir(), &names, REPORT_ROWS)?;
        let traces = folder.traces();
        let traces = if traces.exists() {
            read_files(&[traces], &["run_id", "t_us", "gap_nm", "v_ctrl_v"], usize::MAX)?
        } else {
            Columns::default()
        };
        Ok(Inputs { manifest, summary, study, cols, traces })
    }

    /// 10 % of the nominal FH0 (nm): the FHM limit.
    fn limit_nm(&self) -> f64 {
        0.1 * self.study.base().params.slider.fh0 * 1e9
    }
}

/// The report's figures by place on the page: the lead (the two most
/// important inputs and the failure maps, drawn large), the other inputs
/// (small multiples), and the rest.
struct Sections {
    lead: Vec<Figure>,
    inputs: Vec<Figure>,
    /// "The inputs as drawn" ([`super::drawn`]): its table and figures.
    drawn: (String, Vec<Figure>),
    rest: Vec<Figure>,
}

impl Sections {
    fn all(&self) -> impl Iterator<Item = &Figure> {
        self.lead.iter().chain(&self.inputs).chain(&self.drawn.1).chain(&self.rest)
    }
}

/// The inputs' figures, most important first ([`super::overview::importance`]):
/// the top two large with the failure map of their plane, the rest small;
/// then the maps the study names (`[output] maps`).
fn input_figures(inp: &Inputs) -> Result<(Vec<Figure>, Vec<Figure>), ReportError> {
    let (mut lead, mut small) = (Vec::new(), Vec::new());
    let pass = inp.cols.get("pass");
    let order = super::overview::importance(&inp.summary, &inp.study);
    for (i, (k, _)) in order.iter().enumerate() {
        let pts = binned_yield(inp.cols.get(k), pass, YIELD_BINS);
        if pts.len() < 2 {
            continue;
        }
        let file = format!("yield_by_{k}.svg");
        let size = if i < 2 { (640, 360) } else { (440, 260) };
        let svg = input_figure(&file, k, &pts, inp.cols.get(k), size)?;
        let f = Figure {
            title: format!("{}. Yield against the drawn {k} ({YIELD_BINS} bins of equal counts)", i + 1),
            file,
            svg,
        };
        if i < 2 {
            lead.push(f);
        } else {
            small.push(f);
        }
    }
    let mut pairs: Vec<(String, String)> = Vec::new();
    if order.len() >= 2 {
        pairs.push((order[0].0.clone(), order[1].0.clone()));
    }
    for (a, b) in &inp.study.output().maps {
        if !pairs.iter().any(|(x, y)| (x == a && y == b) || (x == b && y == a)) {
            pairs.push((a.clone(), b.clone()));
        }
    }
    for (a, b) in pairs {
        let file = format!("map_{a}_{b}.svg");
        let svg = map_figure(
            &file,
            (&a, inp.cols.get(&a)),
            (&b, inp.cols.get(&b)),
            &inp.cols.status,
            inp.cols.get("margin_per_s"),
        )?;
        lead.push(Figure { title: format!("Where sliders fail: {b} against {a}, coloured by status"), file, svg });
    }
    Ok((lead, small))
}

/// Every figure of the report.
fn figures(inp: &Inputs) -> Result<Sections, ReportError> {
    let (lead, inputs) = if inp.study.is_rare() { (Vec::new(), Vec::new()) } else { input_figures(inp)? };
    let mut figures = Vec::new();
    let mut add = |file: String, title: String, svg: String| figures.push(Figure { file, title, svg });
    let history = inp.summary.estimator.as_ref().map_or(&[][..], |e| &e.history[..]);
    if history.len() > 1 || inp.study.is_rare() {
        let file = "failure_estimate.svg".to_string();
        let svg = history_figure(&file, inp.summary.method.name(), history)?;
        add(file, "The failure-probability estimate as the runs came in".into(), svg);
    }
    // A rare-event study's rows are the method's samples, not the slider
    // population: no yields or distributions are drawn from them.
    if inp.study.is_rare() {
        return Ok(Sections { lead, inputs, drawn: Default::default(), rest: figures });
    }
    let drawn = super::drawn::section(&inp.study, &inp.summary.correlations, |k| inp.cols.get(k))?;
    let points = &inp.summary.points;
    // Yield against each swept key, or against the point index.
    let yield_pts = |key: Option<&str>| -> Vec<(f64, f64, f64, f64)> {
        points
            .iter()
            .map(|p| {
                let x = match key {
                    Some(k) => p.sweep.iter().find(|(n, _)| n == k).map_or(f64::NAN, |(_, v)| v.as_f64()),
                    None => p.point as f64,
                };
                (x, p.yield_, p.yield_lo, p.yield_hi)
            })
            .collect()
    };
    // Numeric sweeps get a figure each; word sweeps (law, design) are compared
    // point by point (the figure per point and the table of the page).
    let swept: Vec<String> =
        inp.study.sweep().iter().filter(|s| !matches!(s.key, Key::Word(_))).map(|s| s.key.name()).collect();
    if swept.is_empty() && points.len() > 1 {
        let words = inp.study.sweep().iter().any(|s| matches!(s.key, Key::Word(_)));
        let title = if words {
            "Yield per sweep point with its 95 % interval (the points are named in the table above)"
        } else {
            "Yield"
        };
        add("yield.svg".into(), title.into(), yield_figure("yield.svg", "sweep point", &yield_pts(None))?);
    }
    if points.len() > 1 {
        let svg = status_figure("status_by_point.svg", points)?;
        add("status_by_point.svg".into(), "What fails at each sweep point".into(), svg);
    }
    for k in &swept {
        let file = format!("yield_vs_{k}.svg");
        let svg = yield_figure(&file, k, &yield_pts(Some(k)))?;
        add(file, format!("Yield against {k}"), svg);
    }
    let limit = inp.limit_nm();
    // The limit line only where the pass rule uses it: max |FHM|.
    for (col, label, lim) in [
        ("fhm_rms_nm", "fhm_rms_nm (nm)", None),
        ("fhm_max_abs_nm", "fhm_max_abs_nm (nm)", Some(limit)),
        ("v_peak_v", "v_peak_v (V)", None),
    ] {
        let file = format!("hist_{col}.svg");
        let svg = histogram_figure(&file, label, inp.cols.get(col), lim)?;
        add(file, format!("Distribution of {col}"), svg);
    }
    let svg = margin_figure("hist_margin_per_s.svg", inp.cols.get("margin_per_s"))?;
    add("hist_margin_per_s.svg".into(), "Distribution of the stability margin (docs/model.md §12)".into(), svg);
    let contact: Vec<f64> = points.iter().map(|p| p.contact_rate).collect();
    let svg = bars_figure("contact_rate.svg", "Runs with at least one contact event", &contact)?;
    add("contact_rate.svg".into(), "Contact-event rate".into(), svg);
    let t = &inp.traces;
    if t.rows() > 0 {
        let mut ids: Vec<i64> = t.get("run_id").iter().map(|v| *v as i64).collect();
        ids.dedup();
        for (col, label) in [("gap_nm", "gap h (nm)"), ("v_ctrl_v", "control voltage (V)")] {
            let series: Vec<(i64, Vec<(f64, f64)>)> = ids
                .iter()
                .map(|&id| {
                    let s = (0..t.rows())
                        .filter(|&i| t.get("run_id")[i] as i64 == id)
                        .map(|i| (t.get("t_us")[i], t.get(col)[i]))
                        .collect();
                    (id, s)
                })
                .collect();
            let file = format!("trace_{col}.svg");
            let svg = trace_figure(&file, label, &series)?;
            add(file, format!("Traced runs: {label}"), svg);
        }
    }
    // Sobol indices, one panel per output, `pass` first.
    let mut outputs: Vec<&String> = inp.summary.sobol.keys().collect();
    outputs.sort_by_key(|k| (k.as_str() != "pass", k.as_str()));
    for k in outputs {
        let file = format!("sobol_{k}.svg");
        let svg = sobol_figure(&file, k, &inp.summary.sobol[k])?;
        add(file, format!("Which tolerance to tighten: the Sobol indices of {k}"), svg);
    }
    // Sensitivity: the ranking `summary.json` holds (computed when the summary was written).
    if !inp.summary.sensitivity.is_empty() {
        let svg = sensitivity_figure("sensitivity.svg", &inp.summary.sensitivity)?;
        add("sensitivity.svg".into(), "Sensitivity".into(), svg);
    }
    Ok(Sections { lead, inputs, drawn, rest: figures })
}

/// The worst runs by max |FHM|, with their inputs and re-run commands.
fn worst_table(inp: &Inputs, folder: &Path) -> String {
    let cols = &inp.cols;
    let columns = &inp.manifest.columns;
    let mut order: Vec<usize> = (0..cols.rows()).collect();
    let fmax = cols.get("fhm_max_abs_nm");
    order.sort_by(|&a, &b| fmax[b].total_cmp(&fmax[a]));
    // With common random numbers replicate r is the same slider at every
    // sweep point: show each slider once, at its worst.
    if inp.study.common_random_numbers() && inp.study.points() > 1 {
        let mut seen = std::collections::BTreeSet::new();
        order.retain(|&i| seen.insert(cols.get("replicate")[i] as i64));
    }
    let mut worst = String::from("<table><tr><th>run_id</th><th>point</th><th>status</th><th>fhm_max_abs_nm</th><th>fhm_rms_nm</th><th>v_peak_v</th><th>margin_per_s</th><th>bump_max_nm</th>");
    for c in columns {
        let _ = write!(worst, "<th>{}</th>", esc(c));
    }
    worst.push_str("<th>re-run</th></tr>\n");
    for &i in order.iter().take(15) {
        let id = cols.get("run_id")[i] as i64;
        let _ = write!(
            worst,
            "<tr><td>{id}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{:.4}</td><td>{:.3}</td><td>{:.0}</td><td>{:.2}</td>",
            cols.get("point")[i],
            esc(cols.status.get(i).map_or("", String::as_str)),
            fmax[i],
            cols.get("fhm_rms_nm")[i],
            cols.get("v_peak_v")[i],
            cols.get("margin_per_s")[i],
            cols.get("bump_max_nm")[i]
        );
        let point = cols.get("point")[i] as u64;
        for c in columns {
            // A swept word setting (law, design) is a text column: its word at the point.
            let word =
                inp.study.point_values(point).into_iter().find(|(k, _)| matches!(k, Key::Word(_)) && k.name() == *c);
            match word {
                Some((k, v)) => {
                    let _ = write!(worst, "<td>{}</td>", esc(&k.format(v)));
                }
                None => {
                    let _ = write!(worst, "<td>{}</td>", significant(cols.get(c)[i], 6));
                }
            }
        }
        let _ = writeln!(
            worst,
            "<td><code>cfp-mc trace {} --run-id {id}</code></td></tr>",
            esc(&folder.display().to_string())
        );
    }
    worst.push_str("</table>");
    worst
}

/// The sensitivity ranking as a table.
fn sensitivity_table(ranking: &[Sensitivity]) -> String {
    let mut sens =
        String::from("<table><tr><th>input</th><th>ρ with pass</th><th>ρ with fhm_rms_nm</th><th>ρ with margin_per_s</th><th>runs</th></tr>\n");
    for s in ranking {
        let _ = writeln!(
            sens,
            "<tr><td>{}</td><td>{:+.3}</td><td>{:+.3}</td><td>{:+.3}</td><td>{}</td></tr>",
            esc(&s.key),
            s.rho_pass,
            s.rho_fhm_rms,
            s.rho_margin,
            s.runs
        );
    }
    sens.push_str("</table>");
    sens
}

/// One row per sweep point: yield, interval, contact rate and status counts.
fn points_table(points: &[PointSummary]) -> String {
    let mut pts = String::from("<table><tr><th>point</th><th>sweep</th><th>runs</th><th>yield</th><th>95 % CI</th><th>contact</th><th>unstable</th><th>margin p05 (1/s)</th><th>max |FHM| p95 (nm)</th><th>V peak p95 (V)</th><th>status</th></tr>\n");
    for p in points {
        let sweep: Vec<String> = p.sweep.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let status: Vec<String> = p.status.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(
            pts,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.1} %</td><td>{:.1}–{:.1} %</td><td>{:.1} %</td><td>{:.1} %</td><td>{:.0}</td><td>{:.4}</td><td>{:.3}</td><td>{}</td></tr>",
            p.point,
            esc(&sweep.join(", ")),
            p.runs,
            100.0 * p.yield_,
            100.0 * p.yield_lo,
            100.0 * p.yield_hi,
            100.0 * p.contact_rate,
            100.0 * p.unstable_rate,
            p.margin_per_s.p05,
            p.fhm_max_abs_nm.p95,
            p.v_peak_v.p95,
            esc(&status.join(", "))
        );
    }
    pts.push_str("</table>");
    pts
}

/// The self-contained page: header, tables and the figures inlined.
fn page(inp: &Inputs, sections: &Sections, folder: &Path) -> String {
    let (m, summary) = (&inp.manifest, &inp.summary);
    let n_sens = summary.sensitivity.first().map_or(0, |s| s.runs);
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>cfp-mc report: {name}</title>\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<style>{css}</style></head><body>\n\
         <h1>Study {name}</h1>\n{overview}<p class=\"small\">{runs} runs, {npts} sweep point(s); spec hash {hash}, engine {ver}, seed {seed}. \
         A run passes when max |FHM| stays within 10 % of FH0 ({limit:.3} nm at the nominal FH0), it never touches the disk, \
         and it is linearly stable at its own equilibrium (stability margin ≥ 0, docs/model.md §12), so the yield does not depend on the run length.</p>\n\
         {estimate}{pts}\n",
        // The estimate line only where it adds to the overview: a rare-event
        // method, a stopping target, Saltelli's design.
        estimate = if inp.study.is_rare()
            || inp.study.estimation().target_rel_ci.is_some()
            || inp.study.sobol().is_some()
        {
            format!("<h2>Failure probability</h2>\n<pre>{}</pre>\n", esc(&summary.estimate_line()))
        } else {
            String::new()
        },
        css = super::html::CSS,
        overview = super::overview::html(summary, &inp.study, &inp.cols),
        name = esc(inp.study.name()),
        runs = summary.runs,
        npts = summary.points.len(),
        hash = esc(&m.spec_hash),
        ver = esc(&m.engine_version),
        seed = m.seed,
        limit = inp.limit_nm(),
        pts = if inp.study.is_rare() {
            format!(
                "<p>Estimated by {}: the rows in parts/ are the method's samples (columns stage, level, weight and \
                 badness), not draws of the slider population, so no yields or distributions are shown. \
                 A run fails when one of its two failure modes is ≥ 0: flight, max|FHM|/(0.1 FH0) - 1 (contact \
                 and the FHM budget), and stability, -margin/1000 s⁻¹; the method climbs each on the scale it \
                 has in direct draws (summary.json estimator.mode_scales).</p>",
                esc(summary.method.name())
            )
        } else if summary.points.len() > 1 {
            format!("<h2>Sweep points</h2>\n{}", points_table(&summary.points))
        } else {
            String::new()
        },
    );
    let block = |html: &mut String, class: &str, figs: &[Figure]| {
        if figs.is_empty() {
            return;
        }
        let _ = writeln!(html, "<div class=\"{class}\">");
        for f in figs {
            html.push_str(&f.inline());
        }
        html.push_str("</div>\n");
    };
    if !sections.lead.is_empty() {
        html.push_str("<h2>What decides the yield</h2>\n");
        block(&mut html, "wide", &sections.lead);
    }
    if !sections.inputs.is_empty() {
        html.push_str("<h2>The other inputs, in order of importance</h2>\n");
        block(&mut html, "grid", &sections.inputs);
    }
    html.push_str(&sections.drawn.0);
    block(&mut html, "grid", &sections.drawn.1);
    block(&mut html, "grid", &sections.rest);
    if inp.study.is_rare() {
        let _ = write!(html, "<h2>Spec</h2>\n<pre>{}</pre>\n</body></html>\n", esc(&m.spec));
        return html;
    }
    if let Some(pass) = summary.sobol.get("pass") {
        let mut t = String::from(
            "<h2>Which tolerance to tighten (Sobol indices of pass)</h2>\n<table><tr><th>input</th><th>S_T</th>\
             <th>95 % CI</th><th>S1</th><th>95 % CI</th></tr>\n",
        );
        for (k, i) in crate::analysis::sobol::ranked(pass) {
            let _ = writeln!(
                t,
                "<tr><td>{}</td><td>{:.3}</td><td>[{:.3}, {:.3}]</td><td>{:.3}</td><td>[{:.3}, {:.3}]</td></tr>",
                esc(k),
                i.st,
                i.st_ci95[0],
                i.st_ci95[1],
                i.s1,
                i.s1_ci95[0],
                i.s1_ci95[1]
            );
        }
        t.push_str("</table>\n");
        if let Some(words) = crate::analysis::sobol::allocation(&summary.sobol) {
            let _ = writeln!(t, "<p>{}.</p>", esc(&words));
        }
        html.push_str(&t);
    }
    let _ = write!(
        html,
        "<h2>Which input costs yield</h2>\n<p>Spearman rank correlation of each varied input with pass (1) / fail (0) \
         and with fhm_rms_nm, over the first {n_sens} runs; largest |ρ with pass| first.</p>\n{sens}\n\
         <h2>Worst runs by max |FHM|</h2>\n{worst}\n<h2>Spec</h2>\n<pre>{spec}</pre>\n</body></html>\n",
        sens = sensitivity_table(&summary.sensitivity),
        worst = worst_table(inp, folder),
        spec = esc(&m.spec)
    );
    html
}

/// Write `dir/report/` for the finished study in `dir` (the spec comes from
/// its manifest; the worst runs' re-run commands name the folder itself,
/// which `cfp-mc trace` accepts).
pub fn write_report(dir: &Path) -> Result<Report, ReportError> {
    let folder = StudyFolder::new(dir);
    let inp = Inputs::read(&folder)?;
    // Only into a new report folder or cfp-mc's own; figures of an earlier
    // report that this one does not draw are stale and go.
    let out = crate::store::folder::OwnedFiles::claim(&folder.report_dir())?;
    let sections = figures(&inp)?;
    for f in sections.all() {
        crate::store::file::write_atomic(&out.path(&f.file), f.svg.as_bytes())?;
    }
    let index = out.path(crate::store::folder::REPORT_INDEX);
    crate::store::file::write_atomic(&index, page(&inp, &sections, dir).as_bytes())?;
    let mut written: Vec<String> = sections.all().map(|f| f.file.clone()).collect();
    written.push(crate::store::folder::REPORT_INDEX.to_string());
    out.finish(&written)?;
    Ok(Report { index, figures: sections.all().map(|f| f.file.clone()).collect() })
}
