//! `cfp-mc compare A B`: what changing one design knob did. Per sweep point,
//! the yield of B minus the yield of A with a 95 % interval — paired when the
//! two studies share their draws (same seed, runs per point and points: run
//! `i` of A is the same slider as run `i` of B), unpaired otherwise — and the
//! varied inputs whose sensitivity changed.
//!
//! Paired: with `n10` sliders that pass in A and fail in B and `n01` the other
//! way, `d = (n01 - n10)/n`, and the Wald interval of the paired difference
//! `d ± z sqrt(n10 + n01 - n d²)/n` (the McNemar setting). Unpaired:
//! Newcombe's hybrid score interval from the two Wilson intervals.

use std::path::Path;

use serde::Serialize;

use crate::analysis::summary::wilson;
use crate::analysis::Summary;
use crate::stats::intervals::paired_difference;
use crate::store::table::read_columns;
use crate::store::Manifest;
use crate::store::StudyFolder;

/// One sweep point's comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointComparison {
    /// Sweep point index (the same in both).
    pub point: u64,
    /// Yield of A.
    pub yield_a: f64,
    /// Yield of B.
    pub yield_b: f64,
    /// `yield_b - yield_a`.
    pub difference: f64,
    /// 95 % interval of the difference.
    pub ci: (f64, f64),
    /// Sliders that pass in A and fail in B (paired only).
    pub lost: Option<u64>,
    /// Sliders that fail in A and pass in B (paired only).
    pub gained: Option<u64>,
}

/// An input whose Spearman ρ with `pass` moved.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensitivityChange {
    /// The input column.
    pub key: String,
    /// ρ with pass in A (NaN when A does not vary it).
    pub rho_a: f64,
    /// ρ with pass in B.
    pub rho_b: f64,
}

/// The whole comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Study names.
    pub a: String,
    /// See `a`.
    pub b: String,
    /// Whether the runs were paired (shared draws).
    pub paired: bool,
    /// Per sweep point.
    pub points: Vec<PointComparison>,
    /// Inputs whose ρ with pass moved by more than 0.1, largest move first.
    pub sensitivity: Vec<SensitivityChange>,
    /// The sliders that pass in one study and fail in the other (paired
    /// only; at most [`CHANGED_LISTED`], in run order).
    pub changed: Vec<ChangedSlider>,
}

/// Most changed sliders a comparison lists.
pub const CHANGED_LISTED: usize = 200;

/// A slider whose fate changed between A and B.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChangedSlider {
    /// Its run id (the same slider in both).
    pub run_id: u64,
    /// Its status in A.
    pub status_a: String,
    /// Its status in B.
    pub status_b: String,
}

/// Why two folders cannot be compared.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CompareError(pub String);

fn read(folder: &StudyFolder) -> Result<(Manifest, Summary), CompareError> {
    let bad = |e: String| CompareError(format!("{}: {e}", folder.root().display()));
    let m = Manifest::read(&folder.manifest()).map_err(|e| bad(e.to_string()))?;
    m.verify(folder).map_err(CompareError)?;
    let text =
        std::fs::read_to_string(folder.summary()).map_err(|_| bad("no summary.json: finish the study first".into()))?;
    let s: Summary = serde_json::from_str(&text).map_err(|e| bad(format!("summary.json: {e}")))?;
    if s.points.is_empty() {
        return Err(bad(format!(
            "{} {} study estimates one failure probability ({:.3e} [{:.3e}, {:.3e}]) and has no sliders per point \
             to pair; compare their failure_probability instead",
            if s.method.name().starts_with(['a', 'e', 'i', 'o', 'u']) { "an" } else { "a" },
            s.method.name(),
            s.failure_probability,
            s.failure_probability_ci95[0],
            s.failure_probability_ci95[1]
        )));
    }
    Ok((m, s))
}

/// Pass (1/0) and status by run id, every run of the study once (`runs` of them).
fn passes(folder: &StudyFolder, runs: u64) -> Result<(Vec<f64>, Vec<String>), CompareError> {
    let c = read_columns(&folder.parts_dir(), &["run_id", "pass", "status"], usize::MAX)
        .map_err(|e| CompareError(e.to_string()))?;
    let mut v = vec![f64::NAN; runs as usize];
    let mut status = vec![String::new(); runs as usize];
    for (i, (&r, &p)) in c.get("run_id").iter().zip(c.get("pass")).enumerate() {
        if let Some(slot) = v.get_mut(r as usize) {
            *slot = p;
            status[r as usize] = c.status[i].clone();
        }
    }
    if let Some(missing) = v.iter().position(|p| p.is_nan()) {
        return Err(CompareError(format!(
            "{}: run {missing} has no row (of {runs}); run the study with --resume",
            folder.root().display()
        )));
    }
    Ok((v, status))
}

/// Compare the finished studies in `a` and `b`.
pub fn compare(a: &Path, b: &Path) -> Result<Comparison, CompareError> {
    let (fa, fb) = (StudyFolder::new(a), StudyFolder::new(b));
    let ((ma, sa), (mb, sb)) = (read(&fa)?, read(&fb)?);
    if sa.points.len() != sb.points.len() {
        return Err(CompareError(format!(
            "{} has {} sweep points and {} has {}: compare studies of the same points",
            a.display(),
            sa.points.len(),
            b.display(),
            sb.points.len()
        )));
    }
    for (p, q) in sa.points.iter().zip(&sb.points) {
        if p.sweep.iter().map(|(k, _)| k).ne(q.sweep.iter().map(|(k, _)| k)) {
            let keys = |s: &crate::analysis::PointSummary| {
                s.sweep.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>().join(", ")
            };
            return Err(CompareError(format!(
                "{} sweeps {} and {} sweeps {}: compare studies of the same sweep",
                a.display(),
                keys(p),
                b.display(),
                keys(q)
            )));
        }
    }
    let paired = ma.seed == mb.seed && ma.runs_per_point == mb.runs_per_point && ma.runs_total == mb.runs_total;
    let ((pa, sta), (pb, stb)) =
        if paired { (passes(&fa, ma.runs_total)?, passes(&fb, mb.runs_total)?) } else { Default::default() };
    let changed: Vec<ChangedSlider> = (0..pa.len())
        .filter(|&i| pa[i] != pb[i])
        .take(CHANGED_LISTED)
        .map(|i| ChangedSlider { run_id: i as u64, status_a: sta[i].clone(), status_b: stb[i].clone() })
        .collect();
    let mut points = Vec::new();
    for (p, q) in sa.points.iter().zip(&sb.points) {
        let d = q.yield_ - p.yield_;
        let (ci, lost, gained) = if paired {
            let range = (p.point * ma.runs_per_point) as usize..((p.point + 1) * ma.runs_per_point) as usize;
            let pass = |v: &[f64]| v[range.clone()].iter().map(|x| *x == 1.0).collect::<Vec<bool>>();
            let (_, ci, n10, n01) = paired_difference(&pass(&pa), &pass(&pb));
            (ci, Some(n10), Some(n01))
        } else {
            let (l1, u1) = wilson(p.passes, p.runs);
            let (l2, u2) = wilson(q.passes, q.runs);
            let lo = d - ((q.yield_ - l2).powi(2) + (u1 - p.yield_).powi(2)).sqrt();
            let hi = d + ((u2 - q.yield_).powi(2) + (p.yield_ - l1).powi(2)).sqrt();
            ((lo, hi), None, None)
        };
        points.push(PointComparison {
            point: p.point,
            yield_a: p.yield_,
            yield_b: q.yield_,
            difference: d,
            ci,
            lost,
            gained,
        });
    }
    let mut keys: Vec<String> = sa.sensitivity.iter().chain(&sb.sensitivity).map(|s| s.key.clone()).collect();
    keys.sort();
    keys.dedup();
    let rho = |s: &Summary, k: &str| s.sensitivity.iter().find(|x| x.key == k).map_or(f64::NAN, |x| x.rho_pass);
    let mut sensitivity: Vec<SensitivityChange> = keys
        .into_iter()
        .map(|k| SensitivityChange { rho_a: rho(&sa, &k), rho_b: rho(&sb, &k), key: k })
        .filter(|c| !((c.rho_b - c.rho_a).abs() <= 0.1))
        .collect();
    sensitivity.sort_by(|x, y| {
        let m = |c: &SensitivityChange| (c.rho_b - c.rho_a).abs();
        m(y).total_cmp(&m(x))
    });
    Ok(Comparison { a: sa.study, b: sb.study, paired, points, sensitivity, changed })
}

impl Comparison {
    /// As a table for a terminal.
    pub fn table(&self) -> String {
        let mut o = format!(
            "B = {} minus A = {}, {} (95 % intervals)\n\npoint  yield A  yield B  difference            95 % CI{}\n",
            self.b,
            self.a,
            if self.paired { "paired: the same sliders in both" } else { "unpaired (different draws)" },
            if self.paired { "   lost  gained" } else { "" }
        );
        for p in &self.points {
            o.push_str(&format!(
                "{:>5}  {:>6.1} %  {:>6.1} %  {:>+8.1} pts  [{:+.1}, {:+.1}] pts",
                p.point,
                100.0 * p.yield_a,
                100.0 * p.yield_b,
                100.0 * p.difference,
                100.0 * p.ci.0,
                100.0 * p.ci.1
            ));
            if let (Some(l), Some(g)) = (p.lost, p.gained) {
                o.push_str(&format!("  {l:>5}  {g:>6}"));
            }
            o.push('\n');
        }
        if !self.sensitivity.is_empty() {
            let moved: Vec<String> =
                self.sensitivity.iter().map(|c| format!("{} {:+.2} → {:+.2}", c.key, c.rho_a, c.rho_b)).collect();
            o.push_str(&format!("\nsensitivity moved (ρ with pass, A → B): {}\n", moved.join(", ")));
        }
        o
    }
}

impl Comparison {
    /// The paired page: the difference per point with its interval (a figure
    /// and a table), and the sliders that changed status. Self-contained.
    pub fn page(&self) -> Result<String, super::chart::DrawError> {
        use super::chart::{Chart, Colour, Mark, Series, Ticks};
        use std::fmt::Write as _;
        let pts: Vec<(f64, f64, f64)> =
            self.points.iter().map(|p| (p.point as f64, 100.0 * p.ci.0, 100.0 * p.ci.1)).collect();
        let mid: Vec<(f64, f64)> = self.points.iter().map(|p| (p.point as f64, 100.0 * p.difference)).collect();
        let n = self.points.len() as f64;
        let zero = vec![(-0.5, 0.0), (n - 0.5, 0.0)];
        let chart = Chart::new("difference.svg", format!("Yield of {} minus {} per point (95 %)", self.b, self.a))
            .x("sweep point")
            .y("difference (points of yield)")
            .x_axis(|a| (a.range, a.ticks) = (Some((-0.5, n - 0.5)), Ticks::Whole))
            .y_axis(|a| a.ticks = Ticks::Significant);
        let fig = chart.draw(&[
            Series::of(Mark::Dashed(zero)).coloured(Colour::Ink),
            Series::of(Mark::Intervals(pts)).coloured(Colour::Good),
            Series::points("difference", mid).coloured(Colour::Good),
        ])?;
        let esc = super::html::esc;
        let mut h = format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>cfp-mc compare: {b} against {a}</title>\n\
             <style>{css}</style></head><body>\n<h1>{b} against {a}</h1>\n<p class=\"headline\">{kind}</p>\n",
            a = esc(&self.a),
            b = esc(&self.b),
            css = super::html::CSS,
            kind = if self.paired {
                "Paired: run i is the same slider in both studies, so the differences are those of the design alone."
            } else {
                "Unpaired: the studies drew different sliders (Newcombe's interval)."
            }
        );
        h.push_str(&fig.inline());
        h.push_str("<table><tr><th>point</th><th>yield A</th><th>yield B</th><th>B − A</th><th>95 % CI</th><th>lost</th><th>gained</th></tr>\n");
        for p in &self.points {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{:.1} %</td><td>{:.1} %</td><td>{:+.1} pts</td><td>[{:+.1}, {:+.1}]</td><td>{}</td><td>{}</td></tr>",
                p.point,
                100.0 * p.yield_a,
                100.0 * p.yield_b,
                100.0 * p.difference,
                100.0 * p.ci.0,
                100.0 * p.ci.1,
                p.lost.map_or("—".into(), |v| v.to_string()),
                p.gained.map_or("—".into(), |v| v.to_string())
            );
        }
        h.push_str("</table>\n");
        if !self.changed.is_empty() {
            let _ = writeln!(
                h,
                "<h2>The sliders that changed status{}</h2>\n<p>Rerun one with <code>cfp-mc trace &lt;folder&gt; --run-id N</code> in either study.</p>\n\
                 <table><tr><th>run_id</th><th>in {}</th><th>in {}</th></tr>",
                if self.changed.len() == CHANGED_LISTED { format!(" (the first {CHANGED_LISTED})") } else { String::new() },
                esc(&self.a),
                esc(&self.b)
            );
            for c in &self.changed {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
                    c.run_id,
                    esc(&c.status_a),
                    esc(&c.status_b)
                );
            }
            h.push_str("</table>\n");
        }
        h.push_str("</body></html>\n");
        Ok(h)
    }
}
