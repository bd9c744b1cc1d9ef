//! Study outputs (STUDY-SPEC "Output folder"): Parquet part files, one row per
//! run, written atomically; `manifest.json`; `summary.json`; traces.

pub mod folder;
pub mod layout;
pub mod manifest;
pub mod parquet;
pub mod readback;
pub mod report;
pub mod sensitivity;
pub mod summary;
pub mod table;

pub use self::parquet::{write_parquet_atomic, Exposure, RunRow, TraceTable};
pub use folder::StudyFolder;
pub use layout::{PartPlan, PartSpec, Shard};
pub use manifest::{Manifest, ManifestError, PartEntry};
pub use readback::{BadPart, RowDigest};
pub use summary::{PointSummary, Summary};

/// Why output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file system operation failed.
    #[error("cannot write {path}")]
    Io {
        /// The file concerned.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Arrow or Parquet refused the data.
    #[error("cannot write {path} as Parquet: {message}")]
    Encode {
        /// The file concerned.
        path: String,
        /// The encoder's message.
        message: String,
    },
}

/// The hidden temporary name `.NAME.tmp` beside `path` that atomic writes use
/// (DuckDB's `*.parquet` glob and pyarrow's folder discovery skip it).
pub fn temp_path(path: &std::path::Path) -> std::path::PathBuf {
    path.with_file_name(format!(".{}.tmp", path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default()))
}
