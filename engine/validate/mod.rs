//! `cfp-mc validate`: the paper's tables and figures regenerated beside the
//! paper's own numbers, each with a tolerance and a mark, and the checks of
//! the model's later additions (docs/model.md §12, §13) against their limit cases.
//!
//! [`run`] computes every section; [`html::write`] renders them as one
//! self-contained page. `tests/it/validate.rs` runs the same [`run`] and fails on
//! any [`Mark::Fail`], so the page and the test suite cannot disagree.
//!
//! Sections (the order of the page):
//! 1. Table 1: the 2-DOF modes of Eq. 3 on Table 2 ([`tables`]).
//! 2. Table 3 against the fits of Eq. 4 and 5, with residuals ([`tables`]).
//! 3. Fig. 5: tip deflection per volt against the PZT thickness ([`tables`]).
//! 4. Fig. 9: k(h) and c(h) ([`tables`]).
//! 5. Figs. 16–24: the time-domain cases ([`time_domain`]).
//! 6. Convergence in dt, a contact case included ([`time_domain`]).
//! 7. docs/model.md §12 margins against time-domain rates, docs/model.md §13 options against
//!    their limits ([`margins`]).
//! 8. The paper's known inconsistencies, both readings ([`tables`]).

pub mod html;
pub mod margins;
pub mod tables;
pub mod time_domain;

use crate::control::DesignError;
use crate::report::chart::{Chart, Ticks};
use crate::runner::RunError;
use crate::store::OutputError;
use crate::study::StudyError;

/// How an item compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// Within the tolerance.
    Pass,
    /// Outside the tolerance: a regression or a model error.
    Fail,
    /// The paper disagrees with itself here; the note says how, and the
    /// engine's reading is shown beside the other.
    PaperInconsistency,
}

impl Mark {
    /// `Pass` when `ok`, else `Fail`.
    pub fn of(ok: bool) -> Self {
        if ok {
            Mark::Pass
        } else {
            Mark::Fail
        }
    }

    /// `Pass` when `ok`, else a documented paper inconsistency.
    pub fn or_paper(ok: bool) -> Self {
        if ok {
            Mark::Pass
        } else {
            Mark::PaperInconsistency
        }
    }

    /// The mark as printed.
    pub fn label(self) -> &'static str {
        match self {
            Mark::Pass => "pass",
            Mark::Fail => "FAIL",
            Mark::PaperInconsistency => "paper inconsistency",
        }
    }
}

/// One compared value.
#[derive(Clone, Debug)]
pub struct Check {
    /// What is compared, e.g. "f2 at 2.35 nm".
    pub item: String,
    /// Where the reference comes from, e.g. "paper Table 1" or "docs/model.md §11".
    pub source: String,
    /// The reference value as the source states it.
    pub reference: String,
    /// The engine's value.
    pub engine: String,
    /// The tolerance applied.
    pub tolerance: String,
    /// The outcome.
    pub mark: Mark,
    /// Why, where the mark needs a word (always for an inconsistency).
    pub note: String,
}

impl Check {
    /// A check with no note.
    pub fn new(
        item: impl Into<String>,
        source: impl Into<String>,
        reference: impl Into<String>,
        engine: impl Into<String>,
        tolerance: impl Into<String>,
        mark: Mark,
    ) -> Self {
        Check {
            item: item.into(),
            source: source.into(),
            reference: reference.into(),
            engine: engine.into(),
            tolerance: tolerance.into(),
            mark,
            note: String::new(),
        }
    }

    /// The same check with `note`.
    pub fn note(mut self, note: impl Into<String>) -> Self {
        self.note = note.into();
        self
    }
}

pub use crate::report::chart::Figure;

/// The validation page's frame: 720 × 380, tick labels of three significant
/// digits on y.
fn chart(file: &str, title: &str, x_label: &str, y_label: &str) -> Chart {
    Chart::new(file, title).x(x_label).y(y_label).sized(720, 380).y_axis(|a| a.ticks = Ticks::Significant)
}

/// One section of the report.
#[derive(Clone, Debug)]
pub struct Section {
    /// Heading, e.g. "1. Table 1: modes of the 2-DOF air bearing".
    pub title: String,
    /// What is checked and how, in a paragraph (plain text).
    pub intro: String,
    /// The compared values.
    pub checks: Vec<Check>,
    /// The figures.
    pub figures: Vec<Figure>,
}

/// Every section, in page order.
#[derive(Clone, Debug)]
pub struct Validation {
    /// The sections.
    pub sections: Vec<Section>,
}

impl Validation {
    /// Every check of every section.
    pub fn checks(&self) -> impl Iterator<Item = &Check> {
        self.sections.iter().flat_map(|s| s.checks.iter())
    }

    /// How many checks carry `mark`.
    pub fn count(&self, mark: Mark) -> usize {
        self.checks().filter(|c| c.mark == mark).count()
    }

    /// A plain-text table of every check, for the terminal.
    pub fn text(&self) -> String {
        let mut out = String::new();
        for s in &self.sections {
            out.push_str(&format!("{}\n", s.title));
            for c in &s.checks {
                out.push_str(&format!(
                    "  {:<20} {:<46} {:<22} engine {:<22} tol {}\n",
                    c.mark.label(),
                    c.item,
                    c.reference,
                    c.engine,
                    c.tolerance
                ));
            }
        }
        out.push_str(&format!(
            "\n{} checks: {} pass, {} documented paper inconsistencies, {} FAIL\n",
            self.checks().count(),
            self.count(Mark::Pass),
            self.count(Mark::PaperInconsistency),
            self.count(Mark::Fail)
        ));
        out
    }
}

/// Why the validation could not be computed or written.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// A built-in case did not parse (a bug: the cases are fixed text).
    #[error("validation case {case}: {source}")]
    Case {
        /// The case.
        case: String,
        /// The study errors.
        source: StudyError,
    },
    /// A controller could not be designed for a case.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// A case could not be run.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Draw(#[from] crate::report::chart::DrawError),
    /// Writing the page failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Compute every section.
pub fn run() -> Result<Validation, ValidateError> {
    let sections = vec![
        tables::table1()?,
        tables::table3()?,
        tables::fig5()?,
        tables::fig9()?,
        time_domain::paper_figures()?,
        time_domain::convergence()?,
        margins::section()?,
        tables::inconsistencies()?,
    ];
    Ok(Validation { sections })
}

/// `|got - want| ≤ max(rel·|want|, abs)`.
pub fn within(got: f64, want: f64, rel: f64, abs: f64) -> bool {
    (got - want).abs() <= (rel * want.abs()).max(abs)
}

/// `got/want - 1` as a signed percentage, e.g. "-1.3 %".
pub fn rel_pct(got: f64, want: f64) -> String {
    format!("{:+.1} %", 100.0 * (got / want - 1.0))
}

/// A study from the fixed text of a validation case.
fn study(case: &str, text: &str) -> Result<crate::study::Study, ValidateError> {
    crate::study::parse_study(text, case).map_err(|source| ValidateError::Case { case: case.to_string(), source })
}
