//! Why a report could not be made.

use super::chart::DrawError;
use crate::store::OutputError;

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The folder is not a finished study.
    #[error("{0}")]
    Folder(String),
    /// A part could not be read.
    #[error(transparent)]
    Part(#[from] crate::store::BadPart),
    /// A figure could not be drawn.
    #[error(transparent)]
    Draw(#[from] DrawError),
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}
