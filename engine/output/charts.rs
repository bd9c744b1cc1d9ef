//! The report's figures, each an SVG string drawn with plotters (SVG
//! backend, no system fonts): yield against a key, the rare-event history,
//! histograms with their limit, the margin, bars, traces and the
//! sensitivity ranking.

use plotters::prelude::*;

use super::report::{DrawError, ReportError};
use super::sensitivity::Sensitivity;

/// An SVG document, or why it could not be drawn.
pub(super) type Svg = Result<String, ReportError>;

fn draw_err<E: std::fmt::Debug>(figure: &str) -> impl Fn(E) -> ReportError + '_ {
    move |e| ReportError::Draw(DrawError { figure: figure.to_string(), message: format!("{e:?}") })
}

/// Run counts on an axis: whole numbers.
fn whole(v: &f64) -> String {
    format!("{v:.0}")
}

const W: u32 = 640;
const H: u32 = 360;

/// Yield ± 95 % interval against `x` (one point per sweep point).
pub(super) fn yield_figure(name: &str, xlabel: &str, pts: &[(f64, f64, f64, f64)]) -> Svg {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(name))?;
        let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let pad = if hi > lo { 0.08 * (hi - lo) } else { 0.5 };
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("Yield against {xlabel} (95 % Wilson interval)"), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..1.0)
            .map_err(draw_err(name))?;
        chart.configure_mesh().x_desc(xlabel).y_desc("yield").draw().map_err(draw_err(name))?;
        chart
            .draw_series(pts.iter().map(|&(x, _, l, h)| PathElement::new(vec![(x, l), (x, h)], BLUE.stroke_width(2))))
            .map_err(draw_err(name))?;
        chart.draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), BLUE)).map_err(draw_err(name))?;
        chart
            .draw_series(pts.iter().map(|&(x, y, _, _)| Circle::new((x, y), 4, BLUE.filled())))
            .map_err(draw_err(name))?;
        root.present().map_err(draw_err(name))?;
    }
    Ok(svg)
}

/// The failure-probability estimate with its 95 % interval against the runs
/// used (log scale), as [`crate::output::summary::EstimatorSummary::history`] has it.
pub(super) fn history_figure(name: &str, method: &str, history: &[crate::rare::HistoryPoint]) -> Svg {
    let pts: Vec<_> = history.iter().filter(|h| h.probability > 0.0).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(name))?;
        let lo = pts.iter().map(|h| h.ci95[0].max(h.probability * 1e-3)).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(|h| h.ci95[1]).fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo < hi { (lo / 1.5, hi * 1.5) } else { (1e-9, 1.0) };
        let xmax = history.iter().map(|h| h.evaluations).max().unwrap_or(1) as f64 * 1.05;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("P(fail) against runs used ({method}, 95 % interval)"), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..xmax, (lo..hi).log_scale())
            .map_err(draw_err(name))?;
        chart
            .configure_mesh()
            .x_desc("runs used")
            .y_desc("P(fail)")
            .x_label_formatter(&whole)
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()
            .map_err(draw_err(name))?;
        let at = |h: &crate::rare::HistoryPoint| h.evaluations as f64;
        chart
            .draw_series(
                pts.iter().map(|h| {
                    PathElement::new(vec![(at(h), h.ci95[0].max(lo)), (at(h), h.ci95[1])], BLUE.stroke_width(2))
                }),
            )
            .map_err(draw_err(name))?;
        chart.draw_series(LineSeries::new(pts.iter().map(|h| (at(h), h.probability)), BLUE)).map_err(draw_err(name))?;
        chart
            .draw_series(pts.iter().map(|h| Circle::new((at(h), h.probability), 3, BLUE.filled())))
            .map_err(draw_err(name))?;
        root.present().map_err(draw_err(name))?;
    }
    Ok(svg)
}

/// Bins of the yield-against-input figures.
pub(super) const YIELD_BINS: usize = 10;

/// Yield with its 95 % Wilson interval in `bins` bins of equal counts of `x`:
/// `(mean x of the bin, yield, lo, hi)`; fewer bins when `x` takes fewer values.
pub(super) fn binned_yield(x: &[f64], pass: &[f64], bins: usize) -> Vec<(f64, f64, f64, f64)> {
    let mut idx: Vec<usize> = (0..x.len().min(pass.len())).filter(|&i| x[i].is_finite()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    if idx.is_empty() {
        return Vec::new();
    }
    let per = idx.len().div_ceil(bins).max(1);
    idx.chunks(per)
        .map(|c| {
            let k = c.iter().filter(|&&i| pass[i] == 1.0).count() as u64;
            let (lo, hi) = super::summary::wilson(k, c.len() as u64);
            let mean = c.iter().map(|&i| x[i]).sum::<f64>() / c.len() as f64;
            (mean, k as f64 / c.len() as f64, lo, hi)
        })
        .collect()
}

/// Histogram of `values` on log-spaced bins, with a vertical `limit` line.
pub(super) fn histogram_figure(name: &str, label: &str, values: &[f64], limit: Option<f64>) -> Svg {
    let positive: Vec<f64> = values.iter().copied().filter(|v| v.is_finite() && *v > 0.0).collect();
    let (mut lo, mut hi) = positive.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    if let Some(l) = limit {
        lo = lo.min(l);
        hi = hi.max(l);
    }
    if !lo.is_finite() {
        (lo, hi) = (1e-3, 1.0);
    }
    let (l0, l1) = (lo.log10().floor(), hi.log10().ceil().max(lo.log10().floor() + 1.0));
    let bins = 40usize;
    let width = (l1 - l0) / bins as f64;
    let mut counts = vec![0u64; bins];
    for v in &positive {
        let b = (((v.log10() - l0) / width) as usize).min(bins - 1);
        counts[b] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(name))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{label}: {} runs", values.len()), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d((10f64.powf(l0)..10f64.powf(l1)).log_scale(), 0.0..top)
            .map_err(draw_err(name))?;
        chart.configure_mesh().x_desc(label).y_desc("runs").y_label_formatter(&whole).draw().map_err(draw_err(name))?;
        chart
            .draw_series(counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(i, &c)| {
                let a = 10f64.powf(l0 + i as f64 * width);
                let b = 10f64.powf(l0 + (i + 1) as f64 * width);
                Rectangle::new([(a, 0.0), (b, c as f64)], BLUE.mix(0.6).filled())
            }))
            .map_err(draw_err(name))?;
        if let Some(l) = limit {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(l, 0.0), (l, top)], RED.stroke_width(2))))
                .map_err(draw_err(name))?
                .label(format!("10 % of FH0 = {l:.3} nm"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
            chart
                .configure_series_labels()
                .background_style(WHITE)
                .border_style(BLACK)
                .draw()
                .map_err(draw_err(name))?;
        }
        root.present().map_err(draw_err(name))?;
    }
    Ok(svg)
}

/// Histogram of the stability margin (1/s, signed, linear bins) with the
/// stability boundary at 0 (docs/model.md §12).
pub(super) fn margin_figure(name: &str, values: &[f64]) -> Svg {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = finite.iter().fold((0.0f64, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let (lo, hi) = if hi > lo { (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)) } else { (-1.0, 1.0) };
    let bins = 50usize;
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0u64; bins];
    for v in &finite {
        counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.1;
    let unstable = values.iter().filter(|v| !(**v >= 0.0)).count();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(name))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Stability margin: {unstable} of {} runs unstable (margin < 0 or none)", values.len()),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(lo..hi, 0.0..top)
            .map_err(draw_err(name))?;
        chart
            .configure_mesh()
            .x_desc("margin_per_s (1/s)")
            .y_desc("runs")
            .y_label_formatter(&whole)
            .draw()
            .map_err(draw_err(name))?;
        chart
            .draw_series(counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(i, &c)| {
                let a = lo + i as f64 * width;
                let color = if a + width <= 0.0 { RGBColor(200, 60, 40) } else { RGBColor(40, 120, 200) };
                Rectangle::new([(a, 0.0), (a + width, c as f64)], color.mix(0.7).filled())
            }))
            .map_err(draw_err(name))?;
        if lo < 0.0 && hi > 0.0 {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (0.0, top)], BLACK.stroke_width(2))))
                .map_err(draw_err(name))?;
        }
        root.present().map_err(draw_err(name))?;
    }
    Ok(svg)
}

/// A bar per sweep point of `values` (fractions).
pub(super) fn bars_figure(name: &str, title: &str, values: &[f64]) -> Svg {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(name))?;
        let top = values.iter().copied().fold(0.0f64, f64::max).max(0.01) * 1.15;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5..(values.len() as f64 - 0.5), 0.0..top)
            .map_err(draw_err(name))?;
        chart.configure_mesh().x_desc("sweep point").y_desc("fraction of runs").draw().map_err(draw_err(name))?;
        chart
            .draw_series(values.iter().enumerate().map(|(i, &v)| {
                Rectangle::new([(i as f64 - 0.35, 0.0), (i as f64 + 0.35, v)], RGBColor(200, 80, 40).filled())
            }))
            .map_err(draw_err(name))?;
        root.present().map_err(draw_err(name))?;
    }
    Ok(svg)
}

/// `y` against `t` for each traced run.
pub(super) fn trace_figure(name: &str, ylabel: &str, series: &[(i64, Vec<(f64, f64)>)]) -> Svg {
    let all = series.iter().flat_map(|(_, s)| s.iter());
    let (t0, t1, y0, y1) = all
        .fold((f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY), |a, &(t, y)| {
            (a.0.min(t), a.1.max(t), a.2.min(y), a.3.max(y))
        });
    let pad = if y1 > y0 { 0.05 * (y1 - y0) } else { 0.5 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(name))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{ylabel} against time, traced runs"), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1.max(t0 + 1.0), (y0 - pad)..(y1 + pad))
            .map_err(draw_err(name))?;
        chart.configure_mesh().x_desc("t (µs)").y_desc(ylabel).draw().map_err(draw_err(name))?;
        for (k, (id, s)) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(s.iter().copied(), color))
                .map_err(draw_err(name))?
                .label(format!("run {id}"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw().map_err(draw_err(name))?;
        root.present().map_err(draw_err(name))?;
    }
    Ok(svg)
}

/// Sensitivity: ρ with pass per input.
pub(super) fn sensitivity_figure(name: &str, ranking: &[Sensitivity]) -> Svg {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(name))?;
        let n = ranking.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .caption("Which input costs yield: Spearman ρ with pass", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(10)
            .build_cartesian_2d(-1.0..1.0, 0.0..n as f64)
            .map_err(draw_err(name))?;
        chart.configure_mesh().x_desc("ρ (input, pass)").disable_y_axis().draw().map_err(draw_err(name))?;
        chart
            .draw_series(ranking.iter().enumerate().map(|(i, s)| {
                let y = n as f64 - i as f64;
                let color = if s.rho_pass < 0.0 { RGBColor(200, 60, 40) } else { RGBColor(40, 120, 200) };
                Rectangle::new([(0.0, y - 0.8), (s.rho_pass, y - 0.2)], color.filled())
            }))
            .map_err(draw_err(name))?;
        chart
            .draw_series(ranking.iter().enumerate().map(|(i, s)| {
                let y = n as f64 - i as f64 - 0.5;
                Text::new(format!("{} ({:+.2})", s.key, s.rho_pass), (-0.98, y), ("sans-serif", 13))
            }))
            .map_err(draw_err(name))?;
        root.present().map_err(draw_err(name))?;
    }
    Ok(svg)
}
