//! The study folder's file names (docs/reference.md "Output folder"), in one place:
//! every reader and writer of a study folder asks [`StudyFolder`] for its
//! paths.
//!
//! ```text
//! results/<name>/
//!   parts/part-NNNNN.parquet   the rows; nothing else lives here, so DuckDB,
//!                              pandas, pyarrow and polars read the folder plainly
//!   manifest.json              spec, hash, engine, seed, parts with digests
//!   summary.json               per sweep point yield, rates, quantiles
//!   traces/ shards/ report/    time series, shard manifests, the report
//!   .lock                      held by the process writing the folder
//! ```
//!
//! Temporary files are created in the folder itself (hidden, unique names),
//! never in `parts/`, and renamed into place.

use std::path::{Path, PathBuf};

use super::shard::Shard;

/// `manifest.json`: spec, hash, engine, seed and the parts written.
pub const MANIFEST: &str = "manifest.json";
/// `summary.json`: per sweep point yield, rates and quantiles.
pub const SUMMARY: &str = "summary.json";
/// The rows' folder.
pub const PARTS_DIR: &str = "parts";
/// The traced runs' folder.
pub const TRACES_DIR: &str = "traces";
/// The `[output] trace_runs` time series.
pub const TRACES_FILE: &str = "traces.parquet";
/// The shard manifests' folder.
pub const SHARDS_DIR: &str = "shards";
/// The lock file a writer holds (`run`, `--resume`, `summarize`).
pub const LOCK: &str = ".lock";
pub use super::file::TEMP_PREFIX;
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
        self.root.join(PARTS_DIR)
    }

    /// The lock file.
    pub fn lock(&self) -> PathBuf {
        self.root.join(LOCK)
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

/// Create the subfolder `dir` if it is missing (its parent must exist or be
/// creatable); refuse it when it is a symbolic link: cfp-mc writes into and
/// deletes in no folder through a link.
pub fn own_subdir(dir: &Path) -> Result<(), super::file::OutputError> {
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.file_type().is_symlink() => Err(super::file::OutputError::Link { path: dir.display().to_string() }),
        Ok(_) => Ok(()),
        Err(_) => std::fs::create_dir_all(dir)
            .map_err(|source| super::file::OutputError::Io { path: dir.display().to_string(), source }),
    }
}

/// The listing of the files cfp-mc wrote in a folder of pages and figures
/// (`report/`, `validate --out`): only what it names is replaced or removed.
pub const FILES_LISTING: &str = ".cfp-mc-files.json";

/// A folder of pages and figures that cfp-mc writes whole: the report's, the
/// validation's. It writes only into a new or empty folder, or one whose
/// [`FILES_LISTING`] says cfp-mc wrote what is there; it removes only the
/// files that listing names.
#[derive(Debug)]
pub struct OwnedFiles {
    dir: PathBuf,
    before: Vec<String>,
}

impl OwnedFiles {
    /// Claim `dir` (created if missing, never through a symbolic link).
    pub fn claim(dir: &Path) -> Result<Self, super::file::OutputError> {
        own_subdir(dir)?;
        let listing = dir.join(FILES_LISTING);
        let before: Vec<String> = match std::fs::read(&listing) {
            Ok(bytes) => serde_json::from_slice(&bytes).map_err(|e| super::file::OutputError::NotOurs {
                path: listing.display().to_string(),
                what: format!("an unreadable listing ({e})"),
            })?,
            Err(_) => Vec::new(),
        };
        let foreign: Vec<String> = std::fs::read_dir(dir)
            .map_err(|source| super::file::OutputError::Io { path: dir.display().to_string(), source })?
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n != FILES_LISTING && !n.starts_with(TEMP_PREFIX) && !before.contains(n))
            .collect();
        if !foreign.is_empty() && ["manifest.json", "optimize.json"].iter().any(|m| dir.join(m).is_file()) {
            return Err(super::file::OutputError::NotOurs {
                path: dir.display().to_string(),
                what: "a cfp-mc study (or optimization) folder, whose files are its own: the pages go into a \
                       folder of their own (a new one, or the `report/` cfp-mc writes inside a study)"
                    .into(),
            });
        }
        if !foreign.is_empty() {
            let mut foreign = foreign;
            foreign.sort();
            return Err(super::file::OutputError::NotOurs {
                path: dir.display().to_string(),
                what: format!("files cfp-mc did not write ({})", foreign.join(", ")),
            });
        }
        Ok(OwnedFiles { dir: dir.to_path_buf(), before })
    }

    /// The path of `name` in the folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// After writing `written`: remove what the earlier listing named and
    /// this one does not, and record `written`.
    pub fn finish(self, written: &[String]) -> Result<(), super::file::OutputError> {
        for old in self.before.iter().filter(|o| !written.contains(o)) {
            let _ = std::fs::remove_file(self.dir.join(old));
        }
        let text = serde_json::to_vec_pretty(written).expect("serialisable");
        super::file::write_atomic(&self.dir.join(FILES_LISTING), &text)
    }

    /// Remove every file the listing names, and the listing (`run --force`).
    pub fn clear(dir: &Path) {
        let Ok(bytes) = std::fs::read(dir.join(FILES_LISTING)) else { return };
        let names: Vec<String> = serde_json::from_slice(&bytes).unwrap_or_default();
        for n in names.iter().filter(|n| !n.contains('/')) {
            let _ = std::fs::remove_file(dir.join(n));
        }
        let _ = std::fs::remove_file(dir.join(FILES_LISTING));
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
