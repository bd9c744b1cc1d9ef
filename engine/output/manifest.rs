//! `manifest.json` (and a shard's `_shards/shard-I-of-N.json`): what was run —
//! spec text and hash, engine version, seed, run counts, the part layout — and
//! which parts are complete. Rewritten (atomically) after every part.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::OutputError;

/// One complete part.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PartEntry {
    /// File name in the study folder.
    pub file: String,
    /// First run id.
    pub first_run: u64,
    /// Runs in the part.
    pub runs: u64,
    /// xxh3-64 digest of the file as written (16 hex digits).
    #[serde(default)]
    pub digest: String,
}

/// The manifest of a study folder or of one shard.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Always `cfp-mc`.
    pub engine: String,
    /// Engine version that wrote the parts.
    pub engine_version: String,
    /// Git commit the engine was built from.
    #[serde(default)]
    pub git_commit: String,
    /// CPU vector features the engine was built for (the baseline of a
    /// portable build).
    #[serde(default)]
    pub target_features: String,
    /// The kernel level the parts were simulated at (`baseline`, `x86-64-v3`,
    /// `x86-64-v4`; chosen at run time, `CFP_MC_ISA`). Rows do not depend on it.
    #[serde(default)]
    pub kernel_isa: String,
    /// Study name.
    pub study: String,
    /// Hash of the spec text.
    pub spec_hash: String,
    /// The spec text.
    pub spec: String,
    /// Master seed in effect (the spec's, or `--seed`).
    pub seed: u64,
    /// Sweep points.
    pub points: u64,
    /// Runs per point in effect (the spec's, or `--runs`).
    pub runs_per_point: u64,
    /// Runs in the whole study.
    pub runs_total: u64,
    /// Runs per part.
    pub part_runs: u64,
    /// Lane width used.
    pub lanes: usize,
    /// Input columns of the parts.
    pub columns: Vec<String>,
    /// `I/N` for a shard's manifest.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
    /// Complete parts, in run order.
    pub parts: Vec<PartEntry>,
    /// Whether every part of this manifest's scope is written.
    pub complete: bool,
}

/// Why a manifest could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The file could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a cfp-mc manifest.
    #[error("{path} is not a cfp-mc manifest: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What serde said.
        message: String,
    },
}

impl Manifest {
    /// Read the manifest at `path`.
    pub fn read(path: &Path) -> Result<Manifest, ManifestError> {
        let shown = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|source| ManifestError::Read { path: shown.clone(), source })?;
        serde_json::from_str(&text).map_err(|e| ManifestError::Parse { path: shown, message: e.to_string() })
    }

    /// Write to `path` atomically (a temporary file, then a rename).
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        let text = serde_json::to_string_pretty(self).expect("JSON of plain data") + "\n";
        write_atomic(path, text.as_bytes())
    }

    /// How this manifest (the run asked for) differs from `other` (the one
    /// found) in what determines the rows (spec, engine version, seed, runs),
    /// as `what: asked vs found`; `None` when they agree.
    pub fn identity_mismatch(&self, other: &Manifest) -> Option<String> {
        let mut diffs = Vec::new();
        if self.study != other.study {
            diffs.push(format!("study {} vs {}", self.study, other.study));
        }
        if self.spec_hash != other.spec_hash {
            diffs.push(format!("spec hash {} vs {}", self.spec_hash, other.spec_hash));
        }
        if self.engine_version != other.engine_version {
            diffs.push(format!("engine version {} vs {}", self.engine_version, other.engine_version));
        }
        if self.seed != other.seed {
            diffs.push(format!("seed {} vs {}", self.seed, other.seed));
        }
        if self.runs_per_point != other.runs_per_point {
            diffs.push(format!("runs per point {} vs {}", self.runs_per_point, other.runs_per_point));
        }
        (!diffs.is_empty()).then(|| format!("asked vs found: {}", diffs.join(", ")))
    }
}

/// Write `bytes` to `path` atomically, the temporary file beside it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    super::write_atomic_with(path, dir, |mut f| {
        use std::io::Write;
        f.write_all(bytes).map_err(|source| OutputError::Io { path: path.display().to_string(), source })?;
        Ok(f)
    })
}
