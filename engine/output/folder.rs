//! The study folder's file names (STUDY-SPEC "Output folder"), in one place:
//! every reader and writer of a study folder asks [`StudyFolder`] for its
//! paths.

use std::path::{Path, PathBuf};

use super::layout::Shard;

/// `manifest.json`: spec, hash, engine, seed and the parts written.
pub const MANIFEST: &str = "manifest.json";
/// `summary.json`: per sweep point yield, rates and quantiles.
pub const SUMMARY: &str = "summary.json";
/// The traced runs' folder (pyarrow and DuckDB's `*.parquet` skip `_` names).
pub const TRACES_DIR: &str = "_traces";
/// The `[output] trace_runs` time series.
pub const TRACES_FILE: &str = "traces.parquet";
/// The shard manifests' folder.
pub const SHARDS_DIR: &str = "_shards";
/// The report's folder.
pub const REPORT_DIR: &str = "report";
/// The report's page.
pub const REPORT_INDEX: &str = "index.html";
/// Prefix and suffix of part files: `part-NNNNN.parquet`.
pub const PART_PREFIX: &str = "part-";
/// See [`PART_PREFIX`].
pub const PART_SUFFIX: &str = ".parquet";

/// A study folder and the paths of what it holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StudyFolder {
    root: PathBuf,
}

impl StudyFolder {
    /// The folder at `root`.
    pub fn new(root: impl Into<PathBuf>) -> Self {
        StudyFolder { root: root.into() }
    }

    /// The folder itself.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `manifest.json`.
    pub fn manifest(&self) -> PathBuf {
        self.root.join(MANIFEST)
    }

    /// `summary.json`.
    pub fn summary(&self) -> PathBuf {
        self.root.join(SUMMARY)
    }

    /// Where the parts live.
    pub fn parts_dir(&self) -> PathBuf {
        self.root.clone()
    }

    /// Part number `index`.
    pub fn part(&self, index: u64) -> PathBuf {
        self.parts_dir().join(part_file_name(index))
    }

    /// The traces' folder.
    pub fn traces_dir(&self) -> PathBuf {
        self.root.join(TRACES_DIR)
    }

    /// The study's traces file.
    pub fn traces(&self) -> PathBuf {
        self.traces_dir().join(TRACES_FILE)
    }

    /// `cfp-mc trace`'s default file for run `id`.
    pub fn trace_of_run(&self, id: u64) -> PathBuf {
        self.traces_dir().join(format!("run-{id}.parquet"))
    }

    /// The shard manifests' folder.
    pub fn shards_dir(&self) -> PathBuf {
        self.root.join(SHARDS_DIR)
    }

    /// The manifest of shard `s`.
    pub fn shard_manifest(&self, s: Shard) -> PathBuf {
        self.shards_dir().join(format!("shard-{}-of-{}.json", s.index, s.count))
    }

    /// The report's folder.
    pub fn report_dir(&self) -> PathBuf {
        self.root.join(REPORT_DIR)
    }
}

/// `part-NNNNN.parquet` for part `index`.
pub fn part_file_name(index: u64) -> String {
    format!("{PART_PREFIX}{index:05}{PART_SUFFIX}")
}

/// Whether `name` is a part file's name.
pub fn is_part_file_name(name: &str) -> bool {
    name.starts_with(PART_PREFIX) && name.ends_with(PART_SUFFIX)
}
