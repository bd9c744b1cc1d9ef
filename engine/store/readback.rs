//! Reading parts back: checking that a part on disk is complete and belongs to
//! the study (for `--resume`), and the few columns the summary needs (for the
//! end of a run and `cfp-mc summarize`).

use std::fs::File;
use std::path::Path;

use arrow_array::{Array, BooleanArray, Float64Array, Int32Array, Int64Array, StringArray};
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use parquet::arrow::ProjectionMask;

use super::parquet::RunRow;
use crate::stats::Status;

/// What the summary needs of one row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowDigest {
    /// Global run index.
    pub run_id: u64,
    /// Sweep point.
    pub point: u64,
    /// Run status.
    pub status: Status,
    /// Whether the run passed.
    pub pass: bool,
    /// Contact events.
    pub contact_events: i64,
    /// In contact at the last counted step (captured).
    pub in_contact_at_end: bool,
    /// RMS FHM (nm).
    pub fhm_rms_nm: f64,
    /// max |FHM| (nm).
    pub fhm_max_abs_nm: f64,
    /// Peak |V_ctrl| (V).
    pub v_peak_v: f64,
    /// Linear stability margin (1/s), docs/model.md §12.
    pub margin_per_s: f64,
    /// Frequency of the least-stable mode (kHz), docs/model.md §12.
    pub critical_mode_khz: f64,
    /// Bumps met over the statistics window.
    pub bumps_met: u64,
    /// Track flown over the statistics window (mm).
    pub track_mm: f64,
    /// Steps taken, rejected attempts, right-hand-side evaluations.
    pub work: [u64; 3],
}

impl From<&RunRow> for RowDigest {
    fn from(r: &RunRow) -> Self {
        RowDigest {
            run_id: r.id.run_id,
            point: r.id.point,
            status: r.stats.status,
            pass: r.stats.pass(),
            contact_events: r.stats.contact_events,
            in_contact_at_end: r.stats.in_contact_at_end,
            fhm_rms_nm: r.stats.fhm_rms_nm,
            fhm_max_abs_nm: r.stats.fhm_max_abs_nm,
            v_peak_v: r.stats.v_peak_v,
            margin_per_s: r.stats.margin_per_s,
            critical_mode_khz: r.stats.critical_mode_khz,
            bumps_met: r.exposure.bumps_met,
            track_mm: r.exposure.track_mm,
            work: [r.stats.steps as u64, r.stats.rejected_steps as u64, r.stats.rhs_evaluations as u64],
        }
    }
}

/// A part that cannot be used.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct BadPart {
    /// The file.
    pub path: String,
    /// Why.
    pub reason: String,
}

/// A reader of `names` in the Parquet file at `path`, with the file's
/// key-value metadata; a file whose footer does not read is not complete.
pub fn open_projected(
    path: &Path,
    names: &[&str],
) -> Result<(Vec<(String, String)>, ParquetRecordBatchReader), BadPart> {
    let bad = |reason: String| BadPart { path: path.display().to_string(), reason };
    let f = File::open(path).map_err(|e| bad(e.to_string()))?;
    let b =
        ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| bad(format!("not a complete Parquet file ({e})")))?;
    let meta = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| kv.iter().map(|k| (k.key.clone(), k.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();
    let mask = ProjectionMask::columns(b.parquet_schema(), names.iter().copied());
    Ok((meta, b.with_projection(mask).build().map_err(|e| bad(e.to_string()))?))
}

/// What a part must be to belong to a study: written for its spec, seed,
/// runs per point and engine version, and (when the manifest recorded it)
/// bit for bit the file that was written.
#[derive(Clone, Debug, PartialEq)]
pub struct PartIdentity {
    /// `cfp_mc.spec_hash`.
    pub spec_hash: String,
    /// `cfp_mc.seed`.
    pub seed: u64,
    /// `cfp_mc.runs_per_point`.
    pub runs_per_point: u64,
    /// `cfp_mc.engine_version`.
    pub engine_version: String,
    /// The file's xxh3 digest as the manifest recorded it, if it did.
    pub digest: Option<String>,
}

impl PartIdentity {
    /// Why the part at `path` with key-value metadata `meta` is not this one.
    fn mismatch(&self, path: &Path, meta: &[(String, String)]) -> Option<String> {
        let get = |k: &str| meta.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str()).unwrap_or("(none)");
        let want: [(&str, String); 4] = [
            ("cfp_mc.spec_hash", self.spec_hash.clone()),
            ("cfp_mc.seed", self.seed.to_string()),
            ("cfp_mc.runs_per_point", self.runs_per_point.to_string()),
            ("cfp_mc.engine_version", self.engine_version.clone()),
        ];
        for (k, v) in want {
            if get(k) != v {
                let what = k.trim_start_matches("cfp_mc.").replace('_', " ");
                return Some(format!("written with {what} {}, not {v}", get(k)));
            }
        }
        if let Some(d) = &self.digest {
            match super::file::file_digest(path) {
                Ok(got) if &got == d => {}
                Ok(got) => return Some(format!("its content digest is {got}, not the {d} the manifest recorded")),
                Err(e) => return Some(e.to_string()),
            }
        }
        None
    }
}

/// Read the summary columns of the part at `path`, checking that its footer is
/// intact and, when `expect` is given, that it is that study's part.
pub fn read_digests(path: &Path, expect: Option<&PartIdentity>) -> Result<Vec<RowDigest>, BadPart> {
    let bad = |reason: String| BadPart { path: path.display().to_string(), reason };
    let names = [
        "run_id",
        "point",
        "status",
        "pass",
        "contact_events",
        "in_contact_at_end",
        "fhm_rms_nm",
        "fhm_max_abs_nm",
        "v_peak_v",
        "margin_per_s",
        "critical_mode_khz",
        "bumps_met",
        "track_mm",
        "steps",
        "rejected_steps",
        "rhs_evaluations",
    ];
    let (meta, reader) = open_projected(path, &names)?;
    if let Some(why) = expect.and_then(|e| e.mismatch(path, &meta)) {
        return Err(bad(why));
    }
    let mut out = Vec::new();
    for batch in reader {
        let batch = batch.map_err(|e| bad(format!("unreadable ({e})")))?;
        let col = |name: &str| batch.column_by_name(name).ok_or_else(|| bad(format!("no column {name}")));
        macro_rules! typed {
            ($name:literal, $t:ty) => {
                col($name)?
                    .as_any()
                    .downcast_ref::<$t>()
                    .ok_or_else(|| bad(format!("column {} has the wrong type", $name)))?
            };
        }
        let run_id = typed!("run_id", Int64Array);
        let point = typed!("point", Int32Array);
        let status = typed!("status", StringArray);
        let pass = typed!("pass", BooleanArray);
        let events = typed!("contact_events", Int64Array);
        let captured = typed!("in_contact_at_end", BooleanArray);
        let rms = typed!("fhm_rms_nm", Float64Array);
        let max_abs = typed!("fhm_max_abs_nm", Float64Array);
        let v_peak = typed!("v_peak_v", Float64Array);
        let margin = typed!("margin_per_s", Float64Array);
        let mode = typed!("critical_mode_khz", Float64Array);
        let bumps = typed!("bumps_met", Int64Array);
        let track = typed!("track_mm", Float64Array);
        let work =
            [typed!("steps", Int64Array), typed!("rejected_steps", Int64Array), typed!("rhs_evaluations", Int64Array)];
        for i in 0..batch.num_rows() {
            let name = status.value(i);
            let status = Status::ALL
                .into_iter()
                .find(|s| s.name() == name)
                .ok_or_else(|| bad(format!("unknown status {name:?}")))?;
            out.push(RowDigest {
                run_id: run_id.value(i) as u64,
                point: point.value(i) as u64,
                status,
                pass: pass.value(i),
                contact_events: events.value(i),
                in_contact_at_end: captured.value(i),
                fhm_rms_nm: rms.value(i),
                fhm_max_abs_nm: max_abs.value(i),
                v_peak_v: v_peak.value(i),
                margin_per_s: if margin.is_null(i) { f64::NAN } else { margin.value(i) },
                critical_mode_khz: if mode.is_null(i) { f64::NAN } else { mode.value(i) },
                bumps_met: bumps.value(i) as u64,
                track_mm: track.value(i),
                work: work.map(|c| c.value(i) as u64),
            });
        }
        if batch.column(0).null_count() > 0 {
            return Err(bad("null run_id".into()));
        }
    }
    Ok(out)
}

/// Check that the part at `path` is `expect`'s and holds exactly runs
/// `first..end`, in order, and return their digests.
pub fn check_part(path: &Path, expect: &PartIdentity, first: u64, end: u64) -> Result<Vec<RowDigest>, BadPart> {
    let rows = read_digests(path, Some(expect))?;
    let in_order = rows.len() as u64 == end - first && rows.iter().zip(first..end).all(|(r, id)| r.run_id == id);
    if !in_order {
        return Err(BadPart {
            path: path.display().to_string(),
            reason: format!("holds {} rows, not runs {first}..{end} in order", rows.len()),
        });
    }
    Ok(rows)
}
