//! One chart for every figure the engine draws, the report's and the
//! validation page's alike: a frame (title, axes, linear or log scales, tick
//! format) and layers of marks (lines, markers, intervals, bars, a limit
//! line, text), drawn with plotters' SVG backend without system fonts.
//!
//! A figure is data first: the report and the validation page compute their
//! series, and [`Chart::draw`] is the only place that talks to plotters.

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

/// A figure that could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {figure}: {message}")]
pub struct DrawError {
    /// The figure's file name.
    pub figure: String,
    /// What went wrong (plotters' message, or "no finite points").
    pub message: String,
}

/// A drawn figure: its file name, its caption and its SVG text.
#[derive(Clone, Debug)]
pub struct Figure {
    /// File name (`fig05_deflection.svg`).
    pub file: String,
    /// Caption.
    pub title: String,
    /// The SVG text.
    pub svg: String,
}

impl Figure {
    /// The figure inlined in a page: a `<figure>` with its caption, the SVG
    /// without its XML prolog and with a `<title>` for screen readers.
    pub fn inline(&self) -> String {
        let esc = |s: &str| s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
        let body = self.svg.find("<svg").map_or(self.svg.as_str(), |i| &self.svg[i..]);
        let body = match body.find('>') {
            Some(end) => format!("{}><title>{}</title>{}", &body[..end], esc(&self.title), &body[end + 1..]),
            None => body.to_string(),
        };
        format!("<figure id=\"{}\"><figcaption>{}</figcaption>\n{body}\n</figure>\n", self.file, esc(&self.title))
    }
}

/// A series' colour: the `k`-th of plotters' 99-colour palette, or one of
/// the two the report uses for "good" and "bad".
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colour {
    /// `Palette99::pick(k)`.
    Palette(usize),
    /// Blue: passing, stable, positive.
    Good,
    /// Red: failing, unstable, negative, a limit.
    Bad,
    /// Black: a boundary.
    Ink,
    /// Any colour: a run status's ([`super::html::status_rgb`]).
    Rgb(u8, u8, u8),
}

impl Colour {
    fn rgba(self) -> RGBAColor {
        match self {
            Colour::Palette(k) => Palette99::pick(k).to_rgba(),
            Colour::Good => RGBColor(40, 120, 200).to_rgba(),
            Colour::Bad => RGBColor(200, 60, 40).to_rgba(),
            Colour::Ink => BLACK.to_rgba(),
            Colour::Rgb(r, g, b) => RGBColor(r, g, b).to_rgba(),
        }
    }
}

/// What a series draws.
#[derive(Clone, Debug, PartialEq)]
pub enum Mark {
    /// A line through `(x, y)` points.
    Line(Vec<(f64, f64)>),
    /// A dashed line.
    Dashed(Vec<(f64, f64)>),
    /// A filled circle at each point (a paper table's values, an estimate).
    Points(Vec<(f64, f64)>),
    /// A vertical interval `(x, lo, hi)` at each point.
    Intervals(Vec<(f64, f64, f64)>),
    /// Filled rectangles `[x0, y0, x1, y1]` (histogram bins, bars).
    Bars(Vec<[f64; 4]>),
    /// A vertical line across the frame at `x` (a limit).
    Vertical(f64),
    /// Text anchored at `(x, y)`.
    Text(Vec<(String, (f64, f64))>),
}

/// One layer of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text; none keeps it out of the legend.
    pub label: Option<String>,
    /// What it draws.
    pub mark: Mark,
    /// Its colour; none takes the palette's colour of its position.
    pub colour: Option<Colour>,
}

impl Series {
    /// A series drawing `mark`, without a legend entry.
    pub fn of(mark: Mark) -> Self {
        Series { label: None, mark, colour: None }
    }

    /// A line.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::of(Mark::Line(points)).labelled(label)
    }

    /// A dashed line.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::of(Mark::Dashed(points)).labelled(label)
    }

    /// Markers.
    pub fn points(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::of(Mark::Points(points)).labelled(label)
    }

    /// With a legend entry.
    pub fn labelled(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    /// In `colour`.
    pub fn coloured(mut self, colour: Colour) -> Self {
        self.colour = Some(colour);
        self
    }

    /// The `(x, y)` corners the series spans, finite or not; a vertical line
    /// spans x only.
    fn extent(&self) -> Vec<(f64, f64)> {
        match &self.mark {
            Mark::Line(p) | Mark::Dashed(p) | Mark::Points(p) => p.clone(),
            Mark::Intervals(p) => p.iter().flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)]).collect(),
            Mark::Bars(r) => r.iter().flat_map(|b| [(b[0], b[1]), (b[2], b[3])]).collect(),
            Mark::Vertical(x) => vec![(*x, f64::NAN)],
            Mark::Text(t) => t.iter().map(|(_, p)| *p).collect(),
        }
    }
}

/// How an axis maps values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear.
    #[default]
    Linear,
    /// Logarithmic (positive values only).
    Log,
}

/// How an axis writes its tick labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Ticks {
    /// plotters' own.
    #[default]
    Auto,
    /// Whole numbers (run counts).
    Whole,
    /// Three significant digits.
    Significant,
    /// `1e-6`.
    Exponent,
}

impl Ticks {
    fn format(self, v: f64) -> String {
        match self {
            Ticks::Auto => format!("{v}"),
            Ticks::Whole => format!("{v:.0}"),
            Ticks::Significant => crate::analysis::format::significant(v, 3),
            Ticks::Exponent => format!("{v:.0e}"),
        }
    }
}

/// One axis: its label, scale, tick format and range (none: the data's,
/// padded on y).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Axis {
    /// Axis label.
    pub label: String,
    /// Linear or log.
    pub scale: Scale,
    /// Tick labels.
    pub ticks: Ticks,
    /// Fixed range `(lo, hi)`.
    pub range: Option<(f64, f64)>,
    /// Whether the axis (labels and ticks) is drawn.
    pub hidden: bool,
}

/// A chart's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// File name.
    pub file: String,
    /// Caption above the chart.
    pub title: String,
    /// The x axis.
    pub x: Axis,
    /// The y axis.
    pub y: Axis,
    /// Width and height (px).
    pub size: (u32, u32),
}

/// The frame of a figure without a fixed range: the data's extent, the y
/// range padded by 6 % (a flat series by half its value), an empty x range
/// widened to one unit; log axes keep positive values only.
fn range(values: impl Iterator<Item = f64>, scale: Scale, pad: bool) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && (scale == Scale::Linear || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return None;
    }
    Some(match (scale, pad) {
        (Scale::Log, _) if hi > lo => (lo / 1.5, hi * 1.5),
        (Scale::Log, _) => (lo / 10.0, lo * 10.0),
        (Scale::Linear, true) if hi > lo => (lo - 0.06 * (hi - lo), hi + 0.06 * (hi - lo)),
        (Scale::Linear, true) => (lo - 0.5 * lo.abs().max(1e-12), hi + 0.5 * hi.abs().max(1e-12)),
        (Scale::Linear, false) if hi > lo => (lo, hi),
        (Scale::Linear, false) => (lo, lo + 1.0),
    })
}

impl Chart {
    /// A 640 × 360 chart with linear axes fitted to its data.
    pub fn new(file: impl Into<String>, title: impl Into<String>) -> Self {
        Chart { file: file.into(), title: title.into(), x: Axis::default(), y: Axis::default(), size: (640, 360) }
    }

    /// With x axis label `label`.
    pub fn x(mut self, label: impl Into<String>) -> Self {
        self.x.label = label.into();
        self
    }

    /// With y axis label `label`.
    pub fn y(mut self, label: impl Into<String>) -> Self {
        self.y.label = label.into();
        self
    }

    /// With the x axis set by `f`.
    pub fn x_axis(mut self, f: impl FnOnce(&mut Axis)) -> Self {
        f(&mut self.x);
        self
    }

    /// With the y axis set by `f`.
    pub fn y_axis(mut self, f: impl FnOnce(&mut Axis)) -> Self {
        f(&mut self.y);
        self
    }

    /// With size `(width, height)` px.
    pub fn sized(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    fn error(&self, message: impl std::fmt::Debug) -> DrawError {
        DrawError { figure: self.file.clone(), message: format!("{message:?}") }
    }

    /// Draw `series` (the `k`-th series without a colour takes the palette's
    /// `k`-th); an error when no series has a finite point to fit an axis to.
    pub fn draw(&self, series: &[Series]) -> Result<Figure, DrawError> {
        let corners: Vec<(f64, f64)> = series.iter().flat_map(Series::extent).collect();
        let fit = |axis: &Axis, pad: bool, pick: fn(&(f64, f64)) -> f64| {
            axis.range.or_else(|| range(corners.iter().map(pick), axis.scale, pad))
        };
        let (Some(x), Some(y)) = (fit(&self.x, false, |p| p.0), fit(&self.y, true, |p| p.1)) else {
            return Err(DrawError { figure: self.file.clone(), message: "no finite points".into() });
        };
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, self.size).into_drawing_area();
            root.fill(&WHITE).map_err(|e| self.error(e))?;
            let (x0, x1, y0, y1) = (x.0..x.1, (x.0..x.1).log_scale(), y.0..y.1, (y.0..y.1).log_scale());
            match (self.x.scale, self.y.scale) {
                (Scale::Linear, Scale::Linear) => self.render(&root, x0, y0, y, series),
                (Scale::Log, Scale::Linear) => self.render(&root, x1, y0, y, series),
                (Scale::Linear, Scale::Log) => self.render(&root, x0, y1, y, series),
                (Scale::Log, Scale::Log) => self.render(&root, x1, y1, y, series),
            }?;
            root.present().map_err(|e| self.error(e))?;
        }
        Ok(Figure { file: self.file.clone(), title: self.title.clone(), svg })
    }

    /// Draw the frame on coordinates `x` × `y` (`y` spanning `(y_lo, y_hi)`), then each series.
    fn render<X, Y>(
        &self,
        root: &DrawingArea<SVGBackend<'_>, Shift>,
        x: X,
        y: Y,
        (y_lo, y_hi): (f64, f64),
        series: &[Series],
    ) -> Result<(), DrawError>
    where
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(if self.x.hidden { 10 } else { 40 })
            .y_label_area_size(if self.y.hidden { 10 } else { 72 })
            .build_cartesian_2d(x, y)
            .map_err(|e| self.error(e))?;
        let (xt, yt) = (self.x.ticks, self.y.ticks);
        let x_format = move |v: &f64| xt.format(*v);
        let y_format = move |v: &f64| yt.format(*v);
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(&self.x.label).y_desc(&self.y.label);
        if xt != Ticks::Auto {
            mesh.x_label_formatter(&x_format);
        }
        if yt != Ticks::Auto {
            mesh.y_label_formatter(&y_format);
        }
        if self.x.hidden {
            mesh.disable_x_axis();
        }
        if self.y.hidden {
            mesh.disable_y_axis();
        }
        mesh.draw().map_err(|e| self.error(e))?;
        let mut legend = false;
        for (k, s) in series.iter().enumerate() {
            let colour = s.colour.unwrap_or(Colour::Palette(k)).rgba();
            let finite = |p: &Vec<(f64, f64)>| -> Vec<(f64, f64)> {
                p.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect()
            };
            let anno = match &s.mark {
                Mark::Line(p) => chart.draw_series(LineSeries::new(finite(p), colour.stroke_width(2))),
                Mark::Dashed(p) => chart.draw_series(DashedLineSeries::new(finite(p), 6, 4, colour.stroke_width(2))),
                Mark::Points(p) => chart.draw_series(finite(p).into_iter().map(|p| Circle::new(p, 4, colour.filled()))),
                Mark::Intervals(p) => chart.draw_series(
                    p.iter()
                        .filter(|(x, lo, hi)| x.is_finite() && lo.is_finite() && hi.is_finite())
                        .map(|&(x, lo, hi)| PathElement::new(vec![(x, lo.max(y_lo)), (x, hi)], colour.stroke_width(2))),
                ),
                Mark::Bars(r) => chart.draw_series(
                    r.iter()
                        .filter(|b| b.iter().all(|v| v.is_finite()))
                        .map(|b| Rectangle::new([(b[0], b[1]), (b[2], b[3])], colour.mix(0.75).filled())),
                ),
                Mark::Vertical(v) => chart.draw_series(std::iter::once(PathElement::new(
                    vec![(*v, y_lo), (*v, y_hi)],
                    colour.stroke_width(2),
                ))),
                Mark::Text(t) => chart.draw_series(t.iter().map(|(s, p)| Text::new(s.clone(), *p, ("sans-serif", 13)))),
            }
            .map_err(|e| self.error(e))?;
            if let Some(label) = &s.label {
                legend = true;
                anno.label(label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
            }
        }
        if legend {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .draw()
                .map_err(|e| self.error(e))?;
        }
        Ok(())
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
