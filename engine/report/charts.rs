//! The report's figures as data: yield against a key, the rare-event
//! history, histograms with their limit, the margin, bars, traces and the
//! sensitivity ranking, each handed to the one [`Chart`].

use super::chart::{Chart, Colour, Mark, Scale, Series, Ticks};
use super::error::ReportError;
use crate::analysis::sensitivity::Sensitivity;

/// An SVG document, or why it could not be drawn.
pub(super) type Svg = Result<String, ReportError>;

/// `chart` drawn with `series`, as SVG text.
fn svg(chart: Chart, series: &[Series]) -> Svg {
    Ok(chart.draw(series)?.svg)
}

/// A padded range around `lo..hi` (`frac` of the span each side; ±0.5 when flat).
fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let pad = if hi > lo { frac * (hi - lo) } else { 0.5 };
    (lo - pad, hi + pad)
}

/// A point estimate with its interval: a line through the estimates, a
/// marker at each and its interval, in the report's blue.
fn estimates(pts: &[(f64, f64, f64, f64)]) -> [Series; 3] {
    [
        Series::of(Mark::Intervals(pts.iter().map(|&(x, _, lo, hi)| (x, lo, hi)).collect())),
        Series::of(Mark::Line(pts.iter().map(|p| (p.0, p.1)).collect())),
        Series::of(Mark::Points(pts.iter().map(|p| (p.0, p.1)).collect())),
    ]
    .map(|s| s.coloured(Colour::Good))
}

/// Yield ± 95 % interval against `x` (one point per sweep point or bin).
pub(super) fn yield_figure(name: &str, xlabel: &str, pts: &[(f64, f64, f64, f64)]) -> Svg {
    let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let chart = Chart::new(name, format!("Yield against {xlabel} (95 % Wilson interval)"))
        .x(xlabel)
        .y("yield")
        .x_axis(|a| a.range = Some(padded(lo, hi, 0.08)))
        .y_axis(|a| a.range = Some((0.0, 1.0)));
    svg(chart, &estimates(pts))
}

/// The failure-probability estimate with its 95 % interval against the runs
/// used (log scale), as [`crate::analysis::summary::EstimatorSummary::history`] has it.
pub(super) fn history_figure(name: &str, method: &str, history: &[crate::rare::HistoryPoint]) -> Svg {
    let pts: Vec<_> = history.iter().filter(|h| h.probability > 0.0).collect();
    let lo = pts.iter().map(|h| h.ci95[0].max(h.probability * 1e-3)).fold(f64::INFINITY, f64::min);
    let hi = pts.iter().map(|h| h.ci95[1]).fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo < hi { (lo / 1.5, hi * 1.5) } else { (1e-9, 1.0) };
    let xmax = history.iter().map(|h| h.evaluations).max().unwrap_or(1) as f64 * 1.05;
    let est: Vec<_> = pts.iter().map(|h| (h.evaluations as f64, h.probability, h.ci95[0].max(lo), h.ci95[1])).collect();
    let chart = Chart::new(name, format!("P(fail) against runs used ({method}, 95 % interval)"))
        .x("runs used")
        .y("P(fail)")
        .x_axis(|a| (a.range, a.ticks) = (Some((0.0, xmax)), Ticks::Whole))
        .y_axis(|a| (a.range, a.scale, a.ticks) = (Some((lo, hi)), Scale::Log, Ticks::Exponent));
    svg(chart, &estimates(&est))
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
            let (lo, hi) = crate::analysis::summary::wilson(k, c.len() as u64);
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
    let edge = |i: usize| 10f64.powf(l0 + i as f64 * width);
    let bars = counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(i, &c)| [edge(i), 0.0, edge(i + 1), c as f64]);
    let mut series = vec![Series::of(Mark::Bars(bars.collect())).coloured(Colour::Good)];
    if let Some(l) = limit {
        series.push(Series::of(Mark::Vertical(l)).coloured(Colour::Bad).labelled(format!("10 % of FH0 = {l:.3} nm")));
    }
    let chart = Chart::new(name, format!("{label}: {} runs", values.len()))
        .x(label)
        .y("runs")
        .x_axis(|a| (a.range, a.scale) = (Some((10f64.powf(l0), 10f64.powf(l1))), Scale::Log))
        .y_axis(|a| (a.range, a.ticks) = (Some((0.0, top)), Ticks::Whole));
    svg(chart, &series)
}

/// Histogram of the stability margin (1/s, signed, linear bins) with the
/// stability boundary at 0 (docs/model.md §12): unstable bins red.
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
    let bars = |below: bool| {
        let rects = counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(i, &c)| {
            let a = lo + i as f64 * width;
            (a + width <= 0.0, [a, 0.0, a + width, c as f64])
        });
        Mark::Bars(rects.filter(|(b, _)| *b == below).map(|(_, r)| r).collect())
    };
    let mut series = vec![Series::of(bars(true)).coloured(Colour::Bad), Series::of(bars(false)).coloured(Colour::Good)];
    if lo < 0.0 && hi > 0.0 {
        series.push(Series::of(Mark::Vertical(0.0)).coloured(Colour::Ink));
    }
    let chart = Chart::new(
        name,
        format!("Stability margin: {unstable} of {} runs unstable (margin < 0 or none)", values.len()),
    )
    .x("margin_per_s (1/s)")
    .y("runs")
    .x_axis(|a| a.range = Some((lo, hi)))
    .y_axis(|a| (a.range, a.ticks) = (Some((0.0, top)), Ticks::Whole));
    svg(chart, &series)
}

/// A bar per sweep point of `values` (fractions).
pub(super) fn bars_figure(name: &str, title: &str, values: &[f64]) -> Svg {
    let top = values.iter().copied().fold(0.0f64, f64::max).max(0.01) * 1.15;
    let bars = values.iter().enumerate().map(|(i, &v)| [i as f64 - 0.35, 0.0, i as f64 + 0.35, v]);
    let chart = Chart::new(name, title)
        .x("sweep point")
        .y("fraction of runs")
        .x_axis(|a| a.range = Some((-0.5, values.len() as f64 - 0.5)))
        .y_axis(|a| a.range = Some((0.0, top)));
    svg(chart, &[Series::of(Mark::Bars(bars.collect())).coloured(Colour::Bad)])
}

/// `y` against `t` for each traced run.
pub(super) fn trace_figure(name: &str, ylabel: &str, series: &[(i64, Vec<(f64, f64)>)]) -> Svg {
    let lines: Vec<Series> = series.iter().map(|(id, s)| Series::line(format!("run {id}"), s.clone())).collect();
    svg(Chart::new(name, format!("{ylabel} against time, traced runs")).x("t (µs)").y(ylabel), &lines)
}

/// Sensitivity: ρ with pass per input, one bar each (red when the input
/// costs yield as it grows), largest first from the top.
pub(super) fn sensitivity_figure(name: &str, ranking: &[Sensitivity]) -> Svg {
    let n = ranking.len().max(1) as f64;
    let bar = |i: usize, s: &Sensitivity| [0.0, n - i as f64 - 0.8, s.rho_pass, n - i as f64 - 0.2];
    let side = |negative: bool| {
        let bars = ranking.iter().enumerate().filter(|(_, s)| (s.rho_pass < 0.0) == negative);
        Mark::Bars(bars.map(|(i, s)| bar(i, s)).collect())
    };
    let labels = ranking
        .iter()
        .enumerate()
        .map(|(i, s)| (format!("{} ({:+.2})", s.key, s.rho_pass), (-0.98, n - i as f64 - 0.5)))
        .collect();
    let chart = Chart::new(name, "Which input costs yield: Spearman ρ with pass")
        .x("ρ (input, pass)")
        .x_axis(|a| a.range = Some((-1.0, 1.0)))
        .y_axis(|a| (a.range, a.hidden) = (Some((0.0, n)), true));
    let series = [
        Series::of(side(true)).coloured(Colour::Bad),
        Series::of(side(false)).coloured(Colour::Good),
        Series::of(Mark::Text(labels)).coloured(Colour::Ink),
    ];
    svg(chart, &series)
}

/// The Sobol indices of one output: per input (largest S_T on top), S_T in
/// blue and S₁ in the palette's first colour, each bar with its 95 %
/// bootstrap interval as a black line.
pub(super) fn sobol_figure(name: &str, output: &str, s: &crate::analysis::sobol::SobolOutput) -> Svg {
    let ranked = crate::analysis::sobol::ranked(s);
    let n = ranked.len().max(1) as f64;
    let row = |i: usize| n - i as f64;
    let bars = |pick: fn(&crate::stats::sobol::Index) -> f64, lo: f64, hi: f64| {
        Mark::Bars(ranked.iter().enumerate().map(|(i, (_, x))| [0.0, row(i) - hi, pick(x), row(i) - lo]).collect())
    };
    let ci = |pick: fn(&crate::stats::sobol::Index) -> [f64; 2], mid: f64| {
        Mark::Bars(
            ranked
                .iter()
                .enumerate()
                .map(|(i, (_, x))| {
                    let [a, b] = pick(x);
                    [a, row(i) - mid - 0.015, b, row(i) - mid + 0.015]
                })
                .collect(),
        )
    };
    let labels =
        ranked.iter().enumerate().map(|(i, (k, x))| (format!("{k} ({:.2})", x.st), (-0.58, row(i) - 0.5))).collect();
    let chart = Chart::new(name, format!("Sobol indices of {output}: S_T (blue) and S1, 95 % intervals"))
        .x("share of the variance")
        .x_axis(|a| a.range = Some((-0.6, 1.05)))
        .y_axis(|a| (a.range, a.hidden) = (Some((0.0, n)), true));
    let series = [
        Series::of(bars(|x| x.st, 0.2, 0.5)).labelled("S_T (total)").coloured(Colour::Good),
        Series::of(bars(|x| x.s1, 0.55, 0.85)).labelled("S1 (first order)").coloured(Colour::Palette(1)),
        Series::of(ci(|x| x.st_ci95, 0.35)).coloured(Colour::Ink),
        Series::of(ci(|x| x.s1_ci95, 0.7)).coloured(Colour::Ink),
        Series::of(Mark::Text(labels)).coloured(Colour::Ink),
    ];
    svg(chart, &series)
}

/// Yield against a drawn input with the population's histogram under it:
/// the yield in bins of equal counts (with intervals), and the runs in 20
/// bins of equal width as light bars scaled to a quarter of the frame, so
/// a bin's count is visible.
pub(super) fn input_figure(name: &str, key: &str, pts: &[(f64, f64, f64, f64)], x: &[f64], size: (u32, u32)) -> Svg {
    let finite: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    let (lo, hi) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let bins = 20usize;
    let width = if hi > lo { (hi - lo) / bins as f64 } else { 1.0 };
    let mut counts = vec![0u64; bins];
    for v in &finite {
        counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let bars: Vec<[f64; 4]> = counts
        .iter()
        .enumerate()
        .map(|(i, &c)| [lo + i as f64 * width, 0.0, lo + (i as f64 + 0.92) * width, 0.25 * c as f64 / top])
        .collect();
    let chart = Chart::new(name, format!("Yield against {key} (95 % Wilson; bars: runs, the tallest {top:.0})"))
        .x(key)
        .y("yield")
        .sized(size.0, size.1)
        .x_axis(|a| (a.range, a.ticks) = (Some(padded(lo, hi, 0.04)), Ticks::Significant))
        .y_axis(|a| a.range = Some((0.0, 1.0)));
    let mut series = vec![Series::of(Mark::Bars(bars)).coloured(Colour::Rgb(205, 215, 228))];
    series.extend(estimates(pts));
    svg(chart, &series)
}

/// The least-squares plane `m ≈ a + b x + c y` of the margin over the
/// plane's runs, and its R²; `None` with fewer than 30 finite runs.
fn margin_plane(x: &[f64], y: &[f64], m: &[f64]) -> Option<([f64; 3], f64)> {
    let rows: Vec<(f64, f64, f64)> = (0..x.len().min(y.len()).min(m.len()))
        .map(|i| (x[i], y[i], m[i]))
        .filter(|r| r.0.is_finite() && r.1.is_finite() && r.2.is_finite())
        .collect();
    if rows.len() < 30 {
        return None;
    }
    let n = rows.len() as f64;
    let mean = |f: &dyn Fn(&(f64, f64, f64)) -> f64| rows.iter().map(f).sum::<f64>() / n;
    let (mx, my, mm) = (mean(&|r| r.0), mean(&|r| r.1), mean(&|r| r.2));
    let (mut sxx, mut sxy, mut syy, mut sxm, mut sym, mut smm) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(a, b, c) in &rows {
        let (a, b, c) = (a - mx, b - my, c - mm);
        sxx += a * a;
        sxy += a * b;
        syy += b * b;
        sxm += a * c;
        sym += b * c;
        smm += c * c;
    }
    let det = sxx * syy - sxy * sxy;
    if !(det > 0.0 && smm > 0.0) {
        return None;
    }
    let b = (sxm * syy - sym * sxy) / det;
    let c = (sym * sxx - sxm * sxy) / det;
    let r2 = (b * sxm + c * sym) / smm;
    Some(([mm - b * mx - c * my, b, c], r2))
}

/// The margin's zero line across the frame, where the margin is close to
/// a plane in the two inputs (R² ≥ [`CONTOUR_R2`]) and the line crosses it.
fn zero_margin_line(plane: [f64; 3], (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> Vec<(f64, f64)> {
    let [a, b, c] = plane;
    let mut pts: Vec<(f64, f64)> = (0..=100)
        .filter_map(|i| {
            let t = i as f64 / 100.0;
            if c.abs() * (y1 - y0) >= b.abs() * (x1 - x0) {
                let x = x0 + t * (x1 - x0);
                let y = -(a + b * x) / c;
                (y0..=y1).contains(&y).then_some((x, y))
            } else {
                let y = y0 + t * (y1 - y0);
                let x = -(a + c * y) / b;
                (x0..=x1).contains(&x).then_some((x, y))
            }
        })
        .collect();
    if pts.len() < 2 {
        pts.clear();
    }
    pts
}

/// The R² a plane fit of the margin needs before its zero line is drawn.
pub(super) const CONTOUR_R2: f64 = 0.6;

/// Where in the tolerance space sliders fail: each run at `(x, y)` coloured
/// by its status (at most 4,000 drawn, every k-th), the yield written in
/// the cells of a 6 × 6 grid that hold at least 25 runs, and the stability
/// margin's zero line (docs/model.md §12) where a plane in the two inputs
/// explains the margin (R² ≥ [`CONTOUR_R2`]).
pub(super) fn map_figure(
    name: &str,
    (kx, x): (&str, &[f64]),
    (ky, y): (&str, &[f64]),
    status: &[String],
    margin: &[f64],
) -> Svg {
    use crate::stats::Status;
    let n = x.len().min(y.len()).min(status.len());
    let idx: Vec<usize> = (0..n).filter(|&i| x[i].is_finite() && y[i].is_finite()).collect();
    let ext = |v: &[f64]| idx.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &i| (a.min(v[i]), b.max(v[i])));
    let ((x0, x1), (y0, y1)) = (ext(x), ext(y));
    let step = idx.len().div_ceil(4000).max(1);
    let mut series = Vec::new();
    // Passing runs first, so the failures are drawn over them.
    for s in Status::ALL {
        let pts: Vec<(f64, f64)> =
            idx.iter().step_by(step).filter(|&&i| status[i] == s.name()).map(|&i| (x[i], y[i])).collect();
        if !pts.is_empty() {
            let (r, g, b) = super::html::status_rgb(s);
            series.push(Series::points(s.name(), pts).coloured(Colour::Rgb(r, g, b)));
        }
    }
    let cells = 6usize;
    let (wx, wy) =
        (((x1 - x0) / cells as f64).max(f64::MIN_POSITIVE), ((y1 - y0) / cells as f64).max(f64::MIN_POSITIVE));
    let mut grid = vec![(0u64, 0u64); cells * cells];
    for &i in &idx {
        let cx = (((x[i] - x0) / wx) as usize).min(cells - 1);
        let cy = (((y[i] - y0) / wy) as usize).min(cells - 1);
        grid[cy * cells + cx].0 += 1;
        grid[cy * cells + cx].1 += (status[i] == "ok") as u64;
    }
    let labels: Vec<(String, (f64, f64))> = grid
        .iter()
        .enumerate()
        .filter(|(_, (runs, _))| *runs >= 25)
        .map(|(c, (runs, ok))| {
            let (cx, cy) = (c % cells, c / cells);
            (
                format!("{:.0}%", 100.0 * *ok as f64 / *runs as f64),
                (x0 + (cx as f64 + 0.3) * wx, y0 + (cy as f64 + 0.55) * wy),
            )
        })
        .collect();
    series.push(Series::of(Mark::Text(labels)).coloured(Colour::Ink));
    if let Some((plane, r2)) = margin_plane(x, y, margin).filter(|(_, r2)| *r2 >= CONTOUR_R2) {
        let line = zero_margin_line(plane, (x0, x1), (y0, y1));
        if !line.is_empty() {
            series.push(Series::dashed(format!("margin = 0 (plane fit, R² {r2:.2})"), line).coloured(Colour::Ink));
        }
    }
    let chart = Chart::new(name, format!("Failure map: {ky} against {kx} (yield per cell of 25 runs or more)"))
        .x(kx)
        .y(ky)
        .sized(640, 460)
        .x_axis(|a| (a.range, a.ticks) = (Some(padded(x0, x1, 0.02)), Ticks::Significant))
        .y_axis(|a| (a.range, a.ticks) = (Some(padded(y0, y1, 0.02)), Ticks::Significant));
    svg(chart, &series)
}

/// The runs of each sweep point by status, stacked (ok at the bottom, in the
/// overview's colours), with the yield's 95 % interval on the ok share.
pub(super) fn status_figure(name: &str, points: &[crate::analysis::PointSummary]) -> Svg {
    use crate::stats::Status;
    let mut series = Vec::new();
    let mut base = vec![0.0; points.len()];
    for s in Status::ALL {
        let bars: Vec<[f64; 4]> = points
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                let share = *p.status.get(s.name())? as f64 / p.runs.max(1) as f64;
                let b = [i as f64 - 0.4, base[i], i as f64 + 0.4, base[i] + share];
                base[i] += share;
                (share > 0.0).then_some(b)
            })
            .collect();
        if !bars.is_empty() {
            let (r, g, b) = super::html::status_rgb(s);
            series.push(Series::of(Mark::Bars(bars)).labelled(s.name()).coloured(Colour::Rgb(r, g, b)));
        }
    }
    let ci = points.iter().enumerate().map(|(i, p)| (i as f64, p.yield_lo, p.yield_hi)).collect();
    series.push(Series::of(Mark::Intervals(ci)).coloured(Colour::Ink));
    let n = points.len() as f64;
    let chart = Chart::new(name, "Runs by status per sweep point (black: the yield's 95 % interval)")
        .x("sweep point")
        .y("share of the runs")
        .x_axis(|a| (a.range, a.ticks) = (Some((-0.6, n - 0.4)), Ticks::Whole))
        .y_axis(|a| a.range = Some((0.0, 1.0)));
    svg(chart, &series)
}
