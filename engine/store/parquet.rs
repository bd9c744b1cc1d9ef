//! Parquet part files: one row per run with `run_id`, `point`, `replicate`,
//! every swept or varied key, the docs/model.md §10 statistics and, with
//! `open_loop_baseline`, the `open_*` statistics of the same run with the
//! controller off. Plain types only (f64, i64, i32, bool, utf8), zstd, and the
//! spec text, its hash and the engine version in the key-value metadata.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int32Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

use super::file::OutputError;
use crate::integrate::TraceRow;
use crate::stats::RunStats;
use crate::study::RunIndex;

/// One run's output row.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    /// Which run it is.
    pub id: RunIndex,
    /// Swept and varied inputs (file units), in column order.
    pub inputs: Vec<f64>,
    /// What the run was exposed to while its statistics were taken.
    pub exposure: Exposure,
    /// Closed-loop (or the study's) statistics.
    pub stats: RunStats,
    /// The same run with the controller off, with `open_loop_baseline`.
    pub open: Option<RunStats>,
    /// What a rare-event method made of the run.
    pub rare: Option<RareTag>,
    /// Its place in Saltelli's design (`method = "sobol"`).
    pub sobol: Option<crate::study::sample::SobolTag>,
}

/// The rare-event columns of a row (`engine/rare/README.md`).
#[derive(Clone, Debug, PartialEq)]
pub struct RareTag {
    /// The batch of the estimator that asked for the run (one part each).
    pub stage: u32,
    /// Subset simulation's level; importance sampling's 0 (search) or 1 (draws).
    pub level: u32,
    /// The likelihood ratio of an importance-sampling draw; `None` otherwise.
    pub weight: Option<f64>,
    /// The run's badness ([`crate::rare::badness`]): `≥ 0` fails.
    pub badness: f64,
    /// The standard normal point the run was drawn from, one per per-run
    /// `[vary]` key (columns `u_<key>`): exact, where the input columns are
    /// rounded to 12 digits, so `cfp-mc trace` reruns the row bit for bit.
    pub u: Vec<f64>,
}

/// A run's exposure over its statistics window `[settle, duration)`: the
/// track its pole tip flew over and the bumps it met there. Rates per bump
/// and per mm of track do not depend on the run length; counts do.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Exposure {
    /// Bumps whose centre passed under the pole tip.
    pub bumps_met: u64,
    /// Track flown, `V (duration - settle)` (mm).
    pub track_mm: f64,
    /// The tallest bump met (nm); 0 without bumps. Tells the worst runs apart by cause.
    pub bump_max_nm: f64,
}

pub use crate::stats::{StatGetter, F64_STATS};

/// The statistic columns that may be "not applicable" (a null, not a NaN):
/// the divergence time of a run that did not diverge, the first contact of
/// a run that never touched, the observer error of an open-loop run.
pub const NULLABLE_STATS: [&str; 3] = ["diverged_at_us", "first_contact_us", "obs_err_rms_nm"];

fn stat_fields(prefix: &str, fields: &mut Vec<Field>) {
    for (name, _) in F64_STATS {
        fields.push(Field::new(format!("{prefix}{name}"), DataType::Float64, NULLABLE_STATS.contains(&name)));
    }
    fields.push(Field::new(format!("{prefix}contact_events"), DataType::Int64, false));
    fields.push(Field::new(format!("{prefix}in_contact_at_end"), DataType::Boolean, false));
    fields.push(Field::new(format!("{prefix}status"), DataType::Utf8, false));
    fields.push(Field::new(format!("{prefix}pass"), DataType::Boolean, false));
    for name in WORK_COLUMNS {
        fields.push(Field::new(format!("{prefix}{name}"), DataType::Int64, false));
    }
}

/// What a run cost, after its statistics: steps taken, rejected attempts
/// and right-hand-side evaluations.
pub const WORK_COLUMNS: [&str; 3] = ["steps", "rejected_steps", "rhs_evaluations"];

/// An input column of the run table: a number in file units, or, for a swept
/// word setting (`law`, `design`), the word its index names.
#[derive(Clone, Debug, PartialEq)]
pub struct InputColumn {
    /// Column name (the key's).
    pub name: String,
    /// The words of a word setting, by index; `None` for a number.
    pub words: Option<Vec<&'static str>>,
}

/// The columns a rare-event study adds at the end of each row.
pub const RARE_COLUMNS: [&str; 4] = ["stage", "level", "weight", "badness"];

/// The columns a `method = "sobol"` study adds at the end of each row.
pub const SOBOL_COLUMNS: [&str; 2] = ["sobol_block", "sobol_index"];

/// What a study adds at the end of each row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extra<'a> {
    /// Nothing.
    None,
    /// The [`RARE_COLUMNS`] and `u_<key>` for each per-run `[vary]` key.
    Rare(&'a [String]),
    /// The [`SOBOL_COLUMNS`].
    Sobol,
}

/// The run-table schema for input columns `inputs`, with `open_*` columns
/// when `open`, and the columns of `extra`.
pub fn run_schema(inputs: &[InputColumn], open: bool, extra: Extra) -> SchemaRef {
    let mut fields = vec![
        Field::new("run_id", DataType::Int64, false),
        Field::new("point", DataType::Int32, false),
        Field::new("replicate", DataType::Int64, false),
    ];
    for c in inputs {
        let kind = if c.words.is_some() { DataType::Utf8 } else { DataType::Float64 };
        fields.push(Field::new(&c.name, kind, false));
    }
    fields.push(Field::new("bumps_met", DataType::Int64, false));
    fields.push(Field::new("track_mm", DataType::Float64, false));
    fields.push(Field::new("bump_max_nm", DataType::Float64, false));
    stat_fields("", &mut fields);
    if open {
        stat_fields("open_", &mut fields);
    }
    if extra == Extra::Sobol {
        fields.push(Field::new(SOBOL_COLUMNS[0], DataType::Utf8, false));
        fields.push(Field::new(SOBOL_COLUMNS[1], DataType::Int64, false));
    }
    if let Extra::Rare(keys) = extra {
        fields.push(Field::new(RARE_COLUMNS[0], DataType::Int32, false));
        fields.push(Field::new(RARE_COLUMNS[1], DataType::Int32, false));
        fields.push(Field::new(RARE_COLUMNS[2], DataType::Float64, true));
        fields.push(Field::new(RARE_COLUMNS[3], DataType::Float64, false));
        for k in keys {
            fields.push(Field::new(format!("u_{k}"), DataType::Float64, false));
        }
    }
    Arc::new(Schema::new(fields))
}

fn stat_columns<'a>(stats: impl Iterator<Item = &'a RunStats> + Clone, cols: &mut Vec<ArrayRef>) {
    for (name, get) in F64_STATS {
        if NULLABLE_STATS.contains(&name) {
            cols.push(Arc::new(Float64Array::from_iter(stats.clone().map(|s| Some(get(s)).filter(|v| !v.is_nan())))));
        } else {
            cols.push(Arc::new(Float64Array::from_iter_values(stats.clone().map(get))));
        }
    }
    cols.push(Arc::new(Int64Array::from_iter_values(stats.clone().map(|s| s.contact_events))));
    cols.push(Arc::new(BooleanArray::from_iter(stats.clone().map(|s| Some(s.in_contact_at_end)))));
    cols.push(Arc::new(StringArray::from_iter_values(stats.clone().map(|s| s.status.name()))));
    cols.push(Arc::new(BooleanArray::from_iter(stats.clone().map(|s| Some(s.pass())))));
    cols.push(Arc::new(Int64Array::from_iter_values(stats.clone().map(|s| s.steps))));
    cols.push(Arc::new(Int64Array::from_iter_values(stats.clone().map(|s| s.rejected_steps))));
    cols.push(Arc::new(Int64Array::from_iter_values(stats.map(|s| s.rhs_evaluations))));
}

/// Rows as one record batch of `schema` (made by [`run_schema`] from `inputs`).
pub fn rows_to_batch(
    schema: &SchemaRef,
    inputs: &[InputColumn],
    rows: &[RunRow],
    path: &str,
) -> Result<RecordBatch, OutputError> {
    let mut cols: Vec<ArrayRef> = vec![
        Arc::new(Int64Array::from_iter_values(rows.iter().map(|r| r.id.run_id as i64))),
        Arc::new(Int32Array::from_iter_values(rows.iter().map(|r| r.id.point as i32))),
        Arc::new(Int64Array::from_iter_values(rows.iter().map(|r| r.id.replicate as i64))),
    ];
    for (i, c) in inputs.iter().enumerate() {
        match &c.words {
            None => cols.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.inputs[i])))),
            Some(words) => cols.push(Arc::new(StringArray::from_iter_values(
                rows.iter().map(|r| words.get(r.inputs[i] as usize).copied().unwrap_or("?")),
            ))),
        }
    }
    cols.push(Arc::new(Int64Array::from_iter_values(rows.iter().map(|r| r.exposure.bumps_met as i64))));
    cols.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.exposure.track_mm))));
    cols.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.exposure.bump_max_nm))));
    stat_columns(rows.iter().map(|r| &r.stats), &mut cols);
    if rows.first().is_some_and(|r| r.open.is_some()) {
        stat_columns(rows.iter().map(|r| r.open.as_ref().expect("every row has open stats")), &mut cols);
    }
    if schema.column_with_name(SOBOL_COLUMNS[0]).is_some() {
        fn tag(r: &RunRow) -> &crate::study::sample::SobolTag {
            r.sobol.as_ref().expect("every row of a sobol study has its block")
        }
        cols.push(Arc::new(StringArray::from_iter_values(rows.iter().map(|r| tag(r).block.as_str()))));
        cols.push(Arc::new(Int64Array::from_iter_values(rows.iter().map(|r| tag(r).index as i64))));
    }
    if schema.column_with_name(RARE_COLUMNS[0]).is_some() {
        fn tag(r: &RunRow) -> &RareTag {
            r.rare.as_ref().expect("every row of a rare-event study has its tag")
        }
        cols.push(Arc::new(Int32Array::from_iter_values(rows.iter().map(|r| tag(r).stage as i32))));
        cols.push(Arc::new(Int32Array::from_iter_values(rows.iter().map(|r| tag(r).level as i32))));
        cols.push(Arc::new(Float64Array::from_iter(rows.iter().map(|r| tag(r).weight))));
        cols.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| tag(r).badness))));
        let dim = rows.first().map_or(0, |r| tag(r).u.len());
        for j in 0..dim {
            cols.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| tag(r).u[j]))));
        }
    }
    RecordBatch::try_new(schema.clone(), cols)
        .map_err(|e| OutputError::Encode { path: path.into(), message: e.to_string() })
}

/// A traced run's time series, ready to write.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceTable {
    /// Run of each row.
    pub run_id: Vec<i64>,
    /// Rows.
    pub rows: Vec<TraceRow>,
}

/// The trace schema.
pub fn trace_schema() -> SchemaRef {
    let f = |n: &str| Field::new(n, DataType::Float64, false);
    Arc::new(Schema::new(vec![
        Field::new("run_id", DataType::Int64, false),
        f("t_us"),
        f("gap_nm"),
        f("fhm_nm"),
        f("disk_nm"),
        f("zm_nm"),
        f("v_ctrl_v"),
        f("zhat5_nm"),
        f("f_short_n"),
    ]))
}

impl TraceTable {
    /// As one record batch of [`trace_schema`].
    pub fn to_batch(&self, path: &str) -> Result<RecordBatch, OutputError> {
        let col =
            |g: fn(&TraceRow) -> f64| -> ArrayRef { Arc::new(Float64Array::from_iter_values(self.rows.iter().map(g))) };
        let cols: Vec<ArrayRef> = vec![
            Arc::new(Int64Array::from(self.run_id.clone())),
            col(|r| r.t_us),
            col(|r| r.gap_nm),
            col(|r| r.fhm_nm),
            col(|r| r.disk_nm),
            col(|r| r.zm_nm),
            col(|r| r.v_ctrl_v),
            col(|r| r.zhat5_nm),
            col(|r| r.f_short_n),
        ];
        RecordBatch::try_new(trace_schema(), cols)
            .map_err(|e| OutputError::Encode { path: path.into(), message: e.to_string() })
    }
}

/// Write `batches` to `path` atomically (see [`super::file::write_atomic_with`]),
/// the temporary file in `tmp_dir`: zstd, with `metadata` as key-value
/// metadata (parquet 60 writes no page checksums; the manifest holds a
/// digest of every part instead).
pub fn write_parquet_atomic(
    path: &Path,
    tmp_dir: &Path,
    schema: &SchemaRef,
    batches: &[RecordBatch],
    metadata: &[(String, String)],
) -> Result<(), OutputError> {
    let shown = path.display().to_string();
    let enc = |e: parquet::errors::ParquetError| OutputError::Encode { path: shown.clone(), message: e.to_string() };
    super::file::write_atomic_with(path, tmp_dir, |file: File| {
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).map_err(enc)?))
            .set_key_value_metadata(Some(metadata.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect()))
            .build();
        let mut w = ArrowWriter::try_new(file, schema.clone(), Some(props)).map_err(enc)?;
        for b in batches {
            w.write(b).map_err(enc)?;
        }
        w.into_inner().map_err(enc)
    })
}
