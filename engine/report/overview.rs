//! The report's overview, above the fold: the yield with its interval as a
//! number and as a stacked bar of the failure modes (one colour per status,
//! the same in every figure: [`status_rgb`]), the capture rate and the
//! failure probability where they add something, and a sentence built from
//! the rows that names the top drivers with their direction and size. Also
//! the order of the inputs the rest of the page follows
//! ([`importance`]): by Sobol S_T of `pass` when the study has it, else by
//! |Spearman ρ| with `pass`.

use std::fmt::Write as _;

use super::html::{esc, status_rgb};
use crate::analysis::format::significant;
use crate::analysis::summary::Summary;
use crate::stats::Status;
use crate::store::table::Columns;
use crate::study::Study;

/// `#rrggbb` of a status.
fn hex(s: Status) -> String {
    let (r, g, b) = status_rgb(s);
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// The varied inputs, the most important first: by S_T of `pass` (Sobol),
/// else by |ρ| with `pass`; with their ρ (NaN where the study has none).
pub fn importance(summary: &Summary, study: &Study) -> Vec<(String, f64)> {
    let rho = |k: &str| summary.sensitivity.iter().find(|s| s.key == k).map_or(f64::NAN, |s| s.rho_pass);
    let mut keys = study.varied_columns();
    match summary.sobol.get("pass") {
        Some(p) => {
            let st = |k: &str| p.inputs.get(k).map_or(0.0, |i| i.st);
            keys.sort_by(|a, b| st(b).total_cmp(&st(a)).then(a.cmp(b)));
        }
        None => keys.sort_by(|a, b| rho(b).abs().total_cmp(&rho(a).abs()).then(a.cmp(b))),
    }
    keys.into_iter()
        .map(|k| {
            let r = rho(&k);
            (k, r)
        })
        .collect()
}

/// "shorter length_mm fails: yield 12 % below 0.4955, 100 % above 0.5045"
/// from the lowest and highest tenth of the runs by `key`.
fn driver(key: &str, rho: f64, x: &[f64], pass: &[f64]) -> Option<String> {
    let mut v: Vec<(f64, f64)> = x.iter().zip(pass).filter(|(x, _)| x.is_finite()).map(|(&x, &p)| (x, p)).collect();
    if v.len() < 20 {
        return None;
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let tenth = v.len() / 10;
    let yield_of = |s: &[(f64, f64)]| 100.0 * s.iter().map(|p| p.1).sum::<f64>() / s.len() as f64;
    let (lo, hi) = (&v[..tenth], &v[v.len() - tenth..]);
    let (ylo, yhi) = (yield_of(lo), yield_of(hi));
    if (ylo - yhi).abs() < 2.0 {
        return None;
    }
    let worse = if ylo < yhi { "low" } else { "high" };
    let rho = if rho.is_finite() { format!(", ρ {rho:+.2}") } else { String::new() };
    Some(format!(
        "{worse} {key} fails more: yield {ylo:.0} % below {}, {yhi:.0} % above {} (the lowest and highest tenth of the runs{rho})",
        significant(lo[lo.len() - 1].0, 4),
        significant(hi[0].0, 4)
    ))
}

/// The overview section's HTML.
pub fn html(summary: &Summary, study: &Study, cols: &Columns) -> String {
    let mut o = String::from("<section id=\"overview\">\n");
    if study.is_rare() {
        let [lo, hi] = summary.failure_probability_ci95;
        let _ = writeln!(
            o,
            "<p class=\"headline\">P(fail) = <b>{}</b> [{}, {}] <span class=\"small\">(95 %, {} from {} runs)</span></p>",
            significant(summary.failure_probability, 3),
            significant(lo, 3),
            significant(hi, 3),
            esc(summary.method.name()),
            summary.runs_used
        );
        o.push_str("</section>\n");
        return o;
    }
    let runs: u64 = summary.points.iter().map(|p| p.runs).sum();
    let passes: u64 = summary.points.iter().map(|p| p.passes).sum();
    let (lo, hi) = crate::analysis::summary::wilson(passes, runs);
    let y = passes as f64 / runs.max(1) as f64;
    let scope = if summary.points.len() > 1 {
        format!(" over all {} sweep points", summary.points.len())
    } else {
        String::new()
    };
    let _ = writeln!(
        o,
        "<p class=\"headline\">Yield <b>{:.1} %</b> [{:.1}, {:.1}] <span class=\"small\">(95 % Wilson, {runs} sliders{scope})</span></p>",
        100.0 * y,
        100.0 * lo,
        100.0 * hi
    );
    // The failure modes as one stacked bar.
    let mut counts = [0u64; Status::ALL.len()];
    for p in &summary.points {
        for (k, v) in &p.status {
            if let Some(i) = Status::ALL.iter().position(|s| s.name() == k) {
                counts[i] += v;
            }
        }
    }
    o.push_str("<div class=\"modes\" role=\"img\" aria-label=\"runs by status\">");
    let mut legend = String::new();
    for (s, &c) in Status::ALL.iter().zip(&counts) {
        if c == 0 {
            continue;
        }
        let share = 100.0 * c as f64 / runs.max(1) as f64;
        let _ = write!(
            o,
            "<span style=\"width:{share:.3}%;background:{}\" title=\"{} {share:.1} %\"></span>",
            hex(*s),
            s.name()
        );
        let _ = write!(
            legend,
            "<span class=\"key\"><i style=\"background:{}\"></i>{} {share:.1} % ({c})</span> ",
            hex(*s),
            s.name()
        );
    }
    let _ = writeln!(o, "</div>\n<p class=\"legend\">{legend}</p>");
    let captured: f64 = summary.points.iter().map(|p| p.capture_rate * p.runs as f64).sum::<f64>() / runs.max(1) as f64;
    if captured > 0.0 {
        let _ = writeln!(
            o,
            "<p>{:.1} % of the sliders end the run captured in contact (they would not fly again without help).</p>",
            100.0 * captured
        );
    }
    let drivers: Vec<String> = importance(summary, study)
        .into_iter()
        .filter_map(|(k, rho)| driver(&k, rho, cols.get(&k), cols.get("pass")))
        .take(2)
        .collect();
    if !drivers.is_empty() {
        let by = if summary.sobol.contains_key("pass") { "Sobol S_T of pass" } else { "|Spearman ρ| with pass" };
        let _ = writeln!(o, "<p class=\"drivers\">What decides it (by {by}): {}.</p>", esc(&drivers.join("; ")));
    }
    if let Some(s) = crate::analysis::causes::sentence(&summary.causes) {
        let _ = writeln!(o, "<p>{}</p>", esc(&s));
    }
    o.push_str("</section>\n");
    o
}
