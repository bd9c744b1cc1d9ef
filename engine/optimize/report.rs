//! `report/index.html` of an optimization: the answer first (the chosen
//! design against the start on fresh draws, the paired difference), then
//! the objective against candidates run, against each key (feasible and
//! infeasible apart), and, with a constraint, the Pareto front of the
//! objective against the constrained quantity. Self-contained: SVG inlined.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::record::{short, CandidateRow};
use super::{OptimizeError, OptimizeJson};
use crate::analysis::format::significant;
use crate::report::chart::{Chart, Colour, Figure, Series, Ticks};
use crate::report::html::esc;
use crate::study::optimize::{Optimize, Side};
use crate::study::Study;

fn split(rows: &[CandidateRow], x: impl Fn(&CandidateRow) -> f64) -> Vec<Series> {
    let pts = |feasible: bool| -> Vec<(f64, f64)> {
        rows.iter().filter(|r| r.feasible == feasible && r.objective.is_finite()).map(|r| (x(r), r.objective)).collect()
    };
    let mut s = vec![Series::points("feasible", pts(true)).coloured(Colour::Good)];
    let bad = pts(false);
    if !bad.is_empty() {
        s.push(Series::points("infeasible", bad).coloured(Colour::Bad));
    }
    s
}

/// The objective against the candidates run, with the best so far.
fn progress(opt: &Optimize, rows: &[CandidateRow]) -> Result<Figure, OptimizeError> {
    let mut best: Option<&CandidateRow> = None;
    let mut line = Vec::new();
    for r in rows {
        if r.feasible && best.is_none_or(|b| r.fitness < b.fitness) {
            best = Some(r);
        }
        if let Some(b) = best {
            line.push((r.candidate as f64, b.objective));
        }
    }
    let mut series = split(rows, |r| r.candidate as f64);
    series.push(Series::line("best feasible so far", line).coloured(Colour::Ink));
    let chart = Chart::new("candidates.svg", format!("{} against candidates run", opt.objective.name()))
        .x("candidate")
        .y(opt.objective.name())
        .x_axis(|a| a.ticks = Ticks::Whole)
        .y_axis(|a| a.ticks = Ticks::Significant);
    Ok(chart.draw(&series)?)
}

/// The objective against one key.
fn against_key(opt: &Optimize, rows: &[CandidateRow], i: usize) -> Result<Figure, OptimizeError> {
    let b = opt.keys[i];
    let name = b.key.name();
    let chart = Chart::new(format!("key_{name}.svg"), format!("{} against {name}", opt.objective.name()))
        .x(name.clone())
        .y(opt.objective.name())
        .x_axis(|a| (a.range, a.ticks) = (Some((b.lo, b.hi)), Ticks::Significant))
        .y_axis(|a| a.ticks = Ticks::Significant);
    Ok(chart.draw(&split(rows, |r| r.value(b.key)))?)
}

/// The objective against constraint `i`'s quantity, and the front of the
/// candidates no other beats on both.
fn pareto(opt: &Optimize, rows: &[CandidateRow], i: usize) -> Result<Figure, OptimizeError> {
    let c = &opt.constraints[i];
    let better_obj = |a: f64, b: f64| if opt.objective.maximised() { a >= b } else { a <= b };
    let better_c = |a: f64, b: f64| if c.side == Side::AtMost { a <= b } else { a >= b };
    let pts: Vec<(f64, f64)> =
        rows.iter().map(|r| (r.constraints[i], r.objective)).filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    let mut front: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|&(x, y)| !pts.iter().any(|&(u, v)| better_c(u, x) && better_obj(v, y) && (u, v) != (x, y)))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    front.dedup();
    let name = c.quantity.name();
    let mut series = split(rows, |r| r.constraints[i]);
    series.push(Series::line("Pareto front", front).coloured(Colour::Ink));
    series.push(Series::of(crate::report::chart::Mark::Vertical(c.bound)).labelled(c.text()).coloured(Colour::Bad));
    let chart = Chart::new(
        format!("pareto_{}.svg", name.replace(':', "_")),
        format!("{} against {name}: the Pareto front", opt.objective.name()),
    )
    .x(name)
    .y(opt.objective.name())
    .x_axis(|a| a.ticks = Ticks::Significant)
    .y_axis(|a| a.ticks = Ticks::Significant);
    Ok(chart.draw(&series)?)
}

fn sig(v: f64) -> String {
    significant(v, 4)
}

/// The answer: start and best on fresh draws, side by side.
fn answer_table(a: &OptimizeJson) -> String {
    let mut keys: Vec<&String> = a.best.keys.keys().collect();
    keys.extend(a.start.keys.keys().filter(|k| !a.best.keys.contains_key(*k)));
    let mut t = String::from("<table><tr><th></th><th>start (the file as written)</th><th>best</th></tr>");
    let val = |v: Option<&serde_json::Value>| {
        v.map_or("—".to_string(), |v| match v {
            serde_json::Value::Number(n) => sig(n.as_f64().unwrap_or(f64::NAN)),
            other => other.as_str().unwrap_or("").to_string(),
        })
    };
    for k in keys {
        let _ = write!(
            t,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(k),
            val(a.start.keys.get(k)),
            val(a.best.keys.get(k))
        );
    }
    let est = |v: f64, ci: [f64; 2]| format!("{} [{}, {}]", sig(v), sig(ci[0]), sig(ci[1]));
    let _ = write!(
        t,
        "<tr><th>{} (fresh draws, 95 %)</th><td>{}</td><td>{}</td></tr>",
        esc(&a.objective),
        est(a.start.objective, a.start.objective_ci95),
        est(a.best.objective, a.best.objective_ci95)
    );
    if a.objective != "yield" && a.best.yield_.is_finite() {
        let _ = write!(
            t,
            "<tr><td>yield (fresh draws)</td><td>{}</td><td>{}</td></tr>",
            est(a.start.yield_, a.start.yield_ci95),
            est(a.best.yield_, a.best.yield_ci95)
        );
    }
    for (k, v) in &a.best.constraints {
        let s = a.start.constraints.get(k).copied().unwrap_or(f64::NAN);
        let _ = write!(t, "<tr><td>{}</td><td>{}</td><td>{}</td></tr>", esc(k), sig(s), sig(*v));
    }
    let _ = write!(t, "<tr><td>feasible</td><td>{}</td><td>{}</td></tr></table>", a.start.feasible, a.best.feasible);
    t
}

/// The ten best candidates.
fn top_table(opt: &Optimize, rows: &[CandidateRow]) -> String {
    let mut order: Vec<&CandidateRow> = rows.iter().collect();
    order.sort_by(|a, b| a.fitness.total_cmp(&b.fitness).then(a.candidate.cmp(&b.candidate)));
    let mut t = String::from("<table><tr><th>candidate</th>");
    let keys: Vec<_> = rows.first().map_or(Vec::new(), |r| r.design.iter().map(|(k, _)| *k).collect());
    for k in &keys {
        let _ = write!(t, "<th>{}</th>", esc(&k.name()));
    }
    let _ = write!(t, "<th>{} [95 %]</th>", esc(&opt.objective.name()));
    for c in &opt.constraints {
        let _ = write!(t, "<th>{}</th>", esc(&c.quantity.name()));
    }
    t.push_str("<th>feasible</th></tr>");
    for r in order.iter().take(10) {
        let _ = write!(t, "<tr><td>{}</td>", r.folder);
        for k in &keys {
            let _ = write!(t, "<td>{}</td>", short(*k, r.value(*k)));
        }
        let _ = write!(t, "<td>{} [{}, {}]</td>", sig(r.objective), sig(r.objective_ci95[0]), sig(r.objective_ci95[1]));
        for v in &r.constraints {
            let _ = write!(t, "<td>{}</td>", sig(*v));
        }
        let _ = write!(t, "<td>{}</td></tr>", r.feasible);
    }
    t.push_str("</table>");
    t
}

/// Write `dir/report/index.html`; returns its path.
pub fn write(
    study: &Study,
    opt: &Optimize,
    dir: &Path,
    rows: &[CandidateRow],
    a: &OptimizeJson,
) -> Result<PathBuf, OptimizeError> {
    let mut figures = vec![progress(opt, rows)?];
    for i in 0..opt.keys.len() {
        figures.push(against_key(opt, rows, i)?);
    }
    for i in 0..opt.constraints.len() {
        figures.push(pareto(opt, rows, i)?);
    }
    let d = &a.paired_difference;
    let mut html = String::new();
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>cfp-mc optimize: {name}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;font-size:13px;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 6px;text-align:right}}\
         th{{background:#f3f3f3}}.grid{{display:grid;grid-template-columns:repeat(auto-fit,minmax(560px,1fr));gap:1em}}\
         figure{{margin:0}}figcaption{{font-weight:bold}}svg{{max-width:100%;height:auto}}\
         .answer{{font-size:18px}}pre{{background:#f7f7f7;padding:1em;overflow-x:auto;font-size:12px}}\
         @media print{{.grid{{display:block}}}}</style></head><body>\n\
         <h1>Which design to build: {name}</h1>\n\
         <p class=\"answer\">The chosen design changes {obj} by <b>{d} [{lo}, {hi}]</b> against the study file as written \
         (95 %, paired on {n} fresh sliders that neither the search nor the choice saw).</p>\n{table}\n\
         <p>{cands} candidates on the same {rpc} sliders each (common random numbers), {runs} runs in all of a budget of {budget}; \
         the search stopped: {why}. Search seed {seed}, fresh replicate seed {fresh}.</p>\n{bounds}<div class=\"grid\">\n",
        name = esc(study.name()),
        obj = esc(&a.objective),
        d = sig(d.estimate),
        lo = sig(d.ci95[0]),
        hi = sig(d.ci95[1]),
        n = a.runs_per_candidate,
        table = answer_table(a),
        cands = a.candidates_run,
        rpc = a.runs_per_candidate,
        runs = a.runs_used,
        budget = a.budget_runs,
        why = esc(&a.stopped_because),
        seed = a.seed,
        fresh = a.fresh_seed,
        bounds = a.on_bounds.iter().map(|b| format!("<p class=\"answer\"><b>Note:</b> {}.</p>\n", esc(b))).collect::<String>(),
    );
    for f in &figures {
        html.push_str(&f.inline());
    }
    let _ = write!(
        html,
        "</div>\n<h2>The best candidates (search draws)</h2>\n{}\n<h2>Spec</h2>\n<pre>{}</pre>\n</body></html>\n",
        top_table(opt, rows),
        esc(study.text())
    );
    let out = dir.join("report");
    std::fs::create_dir_all(&out)
        .map_err(|e| crate::store::OutputError::Io { path: out.display().to_string(), source: e })?;
    let index = out.join("index.html");
    crate::store::file::write_atomic(&index, html.as_bytes())?;
    Ok(index)
}
