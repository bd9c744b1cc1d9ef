//! One chart shape for every validation figure: lines (the engine's curves
//! and traces) and markers (the paper's tabulated points), drawn with
//! plotters' SVG backend without system fonts.

use plotters::prelude::*;

use super::{Figure, ValidateError};
use crate::output::report::DrawError;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A line through the points.
    Line,
    /// A dashed line.
    Dashed,
    /// A marker at each point (a paper table's values).
    Points,
}

/// One named series.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
}

impl Series {
    /// A line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.into(), points, style: Style::Line }
    }

    /// A dashed line.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.into(), points, style: Style::Dashed }
    }

    /// Markers.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series { label: label.into(), points, style: Style::Points }
    }
}

/// A chart's frame.
#[derive(Clone, Debug)]
pub struct Chart<'a> {
    /// File name.
    pub file: &'a str,
    /// Caption above the chart.
    pub title: &'a str,
    /// Axis labels.
    pub x_label: &'a str,
    /// Axis labels.
    pub y_label: &'a str,
}

const W: u32 = 720;
const H: u32 = 380;

/// Every point of every series, with finite coordinates only.
fn finite(series: &[Series]) -> impl Iterator<Item = (f64, f64)> + '_ {
    series.iter().flat_map(|s| s.points.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite())
}

impl Chart<'_> {
    /// Draw `series` (the first colour of the palette to the first series).
    pub fn draw(&self, series: &[Series]) -> Result<Figure, ValidateError> {
        let err = |e: &dyn std::fmt::Debug| {
            ValidateError::Draw(DrawError { figure: self.file.to_string(), message: format!("{e:?}") })
        };
        let (x0, x1, y0, y1) = finite(series)
            .fold((f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY), |a, (x, y)| {
                (a.0.min(x), a.1.max(x), a.2.min(y), a.3.max(y))
            });
        if !x0.is_finite() {
            return Err(ValidateError::Draw(DrawError {
                figure: self.file.to_string(),
                message: "no finite points".into(),
            }));
        }
        let pad = if y1 > y0 { 0.06 * (y1 - y0) } else { 0.5 * y0.abs().max(1e-12) };
        let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(&e))?;
            let mut chart = ChartBuilder::on(&root)
                .caption(self.title, ("sans-serif", 17))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(72)
                .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc(self.x_label)
                .y_desc(self.y_label)
                .y_label_formatter(&|v| crate::output::summary::significant(*v, 3))
                .draw()
                .map_err(|e| err(&e))?;
            for (k, s) in series.iter().enumerate() {
                let color = Palette99::pick(k).to_rgba();
                let pts: Vec<(f64, f64)> =
                    s.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
                let anno = match s.style {
                    Style::Line => chart.draw_series(LineSeries::new(pts, color.stroke_width(2))),
                    Style::Dashed => chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2))),
                    Style::Points => chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled()))),
                }
                .map_err(|e| err(&e))?;
                anno.label(s.label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(&e))?;
            root.present().map_err(|e| err(&e))?;
        }
        Ok(Figure { file: self.file.to_string(), title: self.title.to_string(), svg })
    }
}

/// Every `n`-th point of `pts` (and the last), to keep a trace's SVG small.
pub fn thin(pts: Vec<(f64, f64)>, max_points: usize) -> Vec<(f64, f64)> {
    let n = pts.len().div_ceil(max_points.max(1)).max(1);
    let last = pts.last().copied();
    let mut out: Vec<(f64, f64)> = pts.into_iter().step_by(n).collect();
    if let (Some(l), Some(o)) = (last, out.last()) {
        if *o != l {
            out.push(l);
        }
    }
    out
}
