//! The report's "Inputs as drawn" (docs/model.md §15): each requested rank
//! correlation against the one the rows realise, and each measured input's
//! histogram of draws against its file's values, so that a reader sees the
//! population the study flew before reading what it did.

use std::fmt::Write as _;

use super::chart::{Chart, Colour, Figure, Mark, Series, Ticks};
use super::error::ReportError;
use crate::analysis::sensitivity::RealisedCorrelation;
use crate::study::dist::Dist;
use crate::study::Study;

/// Bins of a measured input's histogram.
const BINS: usize = 20;

/// The section's HTML (empty when nothing was drawn from data or correlated)
/// and its figures; `column` gives a drawn input's values from the rows.
pub(super) fn section<'c>(
    study: &Study,
    correlations: &[RealisedCorrelation],
    column: impl Fn(&str) -> &'c [f64],
) -> Result<(String, Vec<Figure>), ReportError> {
    let mut measured: Vec<(String, Vec<f64>)> = Vec::new();
    for v in study.vary() {
        if let Dist::Data { sorted } = &v.dist {
            measured.push((v.key.name(), sorted.to_vec()));
        }
    }
    if let Some(m) = study.measured() {
        for (j, k) in m.keys.iter().enumerate() {
            measured.push((k.name(), m.rows.iter().map(|r| r[j]).collect()));
        }
    }
    if correlations.is_empty() && measured.is_empty() {
        return Ok((String::new(), Vec::new()));
    }
    let mut html = String::from("<h2>The inputs as drawn</h2>\n");
    if !correlations.is_empty() {
        html.push_str("<table><tr><th>inputs</th><th>Spearman ρ requested</th><th>realised in the rows</th></tr>\n");
        for c in correlations {
            let _ = writeln!(
                html,
                "<tr><td>{} and {}</td><td>{}</td><td>{:.3}</td></tr>",
                super::html::esc(&c.keys[0]),
                super::html::esc(&c.keys[1]),
                c.requested,
                c.realised
            );
        }
        html.push_str("</table>\n");
    }
    let mut figures = Vec::new();
    for (key, file) in &measured {
        let name = format!("drawn_{key}.svg");
        let svg = drawn_figure(&name, key, column(key), file)?;
        figures.push(Figure {
            title: format!("{key}: the draws against the measured values they come from"),
            file: name,
            svg,
        });
    }
    Ok((html, figures))
}

/// The share of `values` in each of [`BINS`] equal bins of `[lo, hi]`.
fn shares(values: &[f64], lo: f64, hi: f64) -> Vec<f64> {
    let mut counts = [0usize; BINS];
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    for v in &finite {
        let b = if hi > lo { ((v - lo) / (hi - lo) * BINS as f64) as usize } else { 0 };
        counts[b.min(BINS - 1)] += 1;
    }
    counts.iter().map(|&c| c as f64 / finite.len().max(1) as f64).collect()
}

/// The draws of `key` as bars and the file's values as a line, both as
/// shares per bin over the file's range (the draws never leave it).
fn drawn_figure(name: &str, key: &str, drawn: &[f64], file: &[f64]) -> Result<String, ReportError> {
    let (lo, hi) = file.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let (ours, theirs) = (shares(drawn, lo, hi), shares(file, lo, hi));
    let width = if hi > lo { (hi - lo) / BINS as f64 } else { 1.0 };
    let edge = |i: usize| lo + i as f64 * width;
    let bars = ours.iter().enumerate().map(|(i, &s)| [edge(i), 0.0, edge(i + 1), s]).collect();
    let line = theirs.iter().enumerate().flat_map(|(i, &s)| [(edge(i), s), (edge(i + 1), s)]).collect();
    let top = ours.iter().chain(&theirs).copied().fold(0.0, f64::max) * 1.15;
    let chart = Chart::new(name, format!("{key}: {} draws, {} measured values", drawn.len(), file.len()))
        .x(key)
        .y("share per bin")
        .x_axis(|a| (a.range, a.ticks) = (Some((lo - width, hi + width)), Ticks::Significant))
        .y_axis(|a| (a.range, a.ticks) = (Some((0.0, top.max(1e-3))), Ticks::Auto));
    let series = [
        Series::of(Mark::Bars(bars)).coloured(Colour::Good).labelled("drawn (the rows)"),
        Series::line("measured (the file)", line).coloured(Colour::Ink),
    ];
    Ok(chart.draw(&series)?.svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_sum_to_one_and_place_the_ends() {
        let s = shares(&[0.0, 0.5, 1.0, 1.0], 0.0, 1.0);
        assert!((s.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert_eq!((s[0], s[BINS / 2], s[BINS - 1]), (0.25, 0.25, 0.5));
    }
}
