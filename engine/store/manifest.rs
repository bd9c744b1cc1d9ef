//! `manifest.json` (and a shard's `_shards/shard-I-of-N.json`): what was run —
//! spec text and hash, engine version, seed, run counts, the part layout — and
//! which parts are complete. Rewritten (atomically) after every part.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::file::{write_atomic, OutputError};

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
    /// The study file's folder, against which its data files are read
    /// again (only for a study with data files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub study_dir: Option<String>,
    /// The data files the study read, each with its digest (docs/model.md
    /// §15): part of the spec hash, so a study whose data changed is refused.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub data_files: Vec<DataFileEntry>,
}

/// A data file in a manifest.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct DataFileEntry {
    /// The path as the study file writes it.
    pub path: String,
    /// Where it was read.
    pub resolved: String,
    /// xxh3-64 of its bytes.
    pub digest: String,
}

impl Manifest {
    /// Read the manifest's spec again as a study, its data files from where
    /// the study read them; `label` names it in errors.
    pub fn study(&self, label: &str) -> Result<crate::study::Study, crate::study::StudyError> {
        crate::study::build::parse_study_in(&self.spec, label, self.study_dir.as_deref().map(std::path::Path::new))
    }

    /// The hash the spec text and the data files' recorded digests give.
    pub fn expected_hash(&self) -> String {
        crate::study::validated::study_hash(
            &self.spec,
            self.data_files.iter().map(|d| (d.path.as_str(), d.digest.as_str())),
        )
    }

    /// The first data file whose bytes no longer have the recorded digest.
    pub fn changed_data(&self) -> Option<String> {
        self.data_files.iter().find_map(|d| {
            let now = super::file::file_digest(std::path::Path::new(&d.resolved)).ok();
            (now.as_deref() != Some(d.digest.as_str())).then(|| {
                format!(
                    "the data file {} changed (or went) since the study ran: its digest was {}",
                    d.resolved, d.digest
                )
            })
        })
    }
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

impl Manifest {
    /// Why the study `folder` is not the one this manifest describes, if it
    /// is not: its spec text must give its spec hash (an edited spec would
    /// rerun other sliders), its parts must hold runs `0..n` in order (a
    /// rare-event study's `n` is the runs it used, not its budget), each
    /// with the digest the manifest recorded, and `parts/` may hold no part
    /// it does not list. What `compare`, `report`, `trace` and `summarize`
    /// check before they read a row.
    pub fn verify(&self, folder: &super::folder::StudyFolder) -> Result<(), String> {
        if self.expected_hash() != self.spec_hash {
            return Err(format!(
                "the spec in {} does not give its spec_hash {} (was it edited?)",
                folder.manifest().display(),
                self.spec_hash
            ));
        }
        if let Some(why) = self.changed_data() {
            return Err(format!("{}: {why}", folder.manifest().display()));
        }
        let mut parts: Vec<&PartEntry> = self.parts.iter().collect();
        parts.sort_by_key(|p| p.first_run);
        let mut next = 0u64;
        for p in parts {
            let path = folder.parts_dir().join(&p.file);
            if p.first_run != next {
                return Err(format!("{}: runs {next}..{} are in no listed part", folder.root().display(), p.first_run));
            }
            if p.digest.is_empty() {
                return Err(format!(
                    "{}: its manifest records no digest, so cfp-mc cannot vouch for it",
                    path.display()
                ));
            }
            match super::file::file_digest(&path) {
                Ok(d) if d == p.digest => {}
                Ok(d) => return Err(format!("{}: its digest is {d}, not the {} recorded", path.display(), p.digest)),
                Err(e) => {
                    return Err(format!(
                        "{}: listed in the manifest but missing ({e}); run the study with --resume",
                        path.display()
                    ))
                }
            }
            next += p.runs;
        }
        let listed: Vec<&str> = self.parts.iter().map(|p| p.file.as_str()).collect();
        if let Some(extra) = super::table::part_files(&folder.parts_dir())
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().to_string()))
            .find(|n| !listed.contains(&n.as_str()))
        {
            return Err(format!("{}: part {extra} is not in the manifest", folder.parts_dir().display()));
        }
        Ok(())
    }
}
