//! Errors of reading a study file: each with its line, column and key.

use std::fmt;
use std::ops::Range;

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
}

fn list(path: &str, errors: &[SpecError]) -> String {
    errors.iter().map(|e| format!("  {path}:{e}")).collect::<Vec<_>>().join("\n")
}
