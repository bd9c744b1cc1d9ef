//! Errors of reading a study file: each with its line, column and key.

use std::fmt;
use std::ops::Range;

use serde_spanned::Spanned;

use crate::model::params::Word;

/// One problem in a study file.
#[derive(Clone, Debug, PartialEq)]
pub struct SpecError {
    /// 1-based line (1 for something missing from the file).
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
    /// The key concerned, when there is one.
    pub key: Option<String>,
    /// What is wrong and what is valid.
    pub message: String,
}

impl SpecError {
    /// An error at byte span `span` of `text`; without a span (something
    /// missing from the file) it is placed at 1:1, the start of the file.
    pub fn at(text: &str, span: Option<Range<usize>>, key: Option<&str>, message: impl Into<String>) -> Self {
        let (line, column) = match span {
            Some(s) => line_col(text, s.start),
            None => (1, 1),
        };
        SpecError { line, column, key: key.map(str::to_string), message: message.into() }
    }
}

/// 1-based line and column of byte offset `pos`.
pub fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = &text[..pos];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

/// Why a study could not be read.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The file could not be read.
    #[error("cannot read study file {path}")]
    Read {
        /// The path.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file has errors; all of them are listed.
    #[error("{path}: {} error{} in the study file:\n{}", errors.len(), if errors.len() == 1 { "" } else { "s" }, list(path, errors))]
    Invalid {
        /// The file's path (or `<embedded default>`).
        path: String,
        /// Every error found.
        errors: Vec<SpecError>,
    },
    /// A command-line value that replaces the file's is not valid.
    #[error("{message}")]
    Override {
        /// The flag, e.g. `--runs`.
        flag: String,
        /// What is wrong.
        message: String,
    },
}

fn list(path: &str, errors: &[SpecError]) -> String {
    errors.iter().map(|e| format!("  {path}:{e}")).collect::<Vec<_>>().join("\n")
}

/// Collects the errors of one study file, each placed at its span.
pub(super) struct Ctx<'a> {
    /// The file's text.
    pub text: &'a str,
    /// Every error so far.
    pub errors: Vec<SpecError>,
    /// The study file's folder, against which its data files are read.
    pub base: Option<&'a std::path::Path>,
    /// The data files read so far (docs/model.md §15).
    pub data: Vec<super::data::DataFile>,
}

impl Ctx<'_> {
    /// An error at `at`, about `key`.
    pub fn err<T>(&mut self, at: &Spanned<T>, key: &str, msg: impl Into<String>) {
        self.errors.push(SpecError::at(self.text, Some(at.span()), Some(key), msg));
    }
    /// An error about `key`, which has no place in the file.
    pub fn err_nospan(&mut self, key: &str, msg: impl Into<String>) {
        self.errors.push(SpecError::at(self.text, None, Some(key), msg));
    }
}

/// `key = "got"` is not one of `valid`, with a near miss suggested.
pub(super) fn word_error(key: &str, got: &str, valid: &[&str]) -> String {
    let mut m = format!(
        "{key} = \"{got}\" is not one of {}",
        valid.iter().map(|v| format!("\"{v}\"")).collect::<Vec<_>>().join(", ")
    );
    if let Some(s) = suggest(got, valid.iter().copied()) {
        m.push_str(&format!("; did you mean \"{s}\"?"));
    }
    m
}

/// The closest candidate to `name` if it is a near miss (a third of its length or less).
pub fn suggest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .map(|c| (strsim::levenshtein(name, c), c))
        .filter(|(d, c)| *d <= (name.len().max(c.len()) / 3).max(1))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// Set `slot` from the word `w` of `key`, if given; an error names the valid words.
pub(super) fn word<T: Word + PartialEq>(w: Option<&Spanned<String>>, key: &str, slot: &mut T, cx: &mut Ctx) {
    let Some(w) = w else { return };
    match T::WORDS.iter().find(|(name, _)| *name == w.get_ref().as_str()) {
        Some((_, v)) => *slot = *v,
        None => {
            let valid: Vec<&str> = T::WORDS.iter().map(|(n, _)| *n).collect();
            cx.err(w, key, word_error(key, w.get_ref(), &valid));
        }
    }
}

/// A number as a person writes it in a message: the shortest text that
/// reads back to `x`, in scientific notation outside [1e-4, 1e7) (so 1e300
/// is `1e300`, not 301 digits).
pub fn shown(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e7).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// `x` with at most 6 significant digits, for messages.
pub(crate) fn summary_number(x: f64) -> String {
    let s = format!("{x:.6e}");
    match s.parse::<f64>() {
        Ok(v) if (1e-3..1e7).contains(&v.abs()) => format!("{}", (v * 1e6).round() / 1e6),
        _ => format!("{x:.5e}"),
    }
}
