//! Whole columns of a study folder's parts, for the report and the
//! sensitivity ranking: numeric columns as f64 (integers and booleans
//! converted), `status` as text. A column asked for and absent, or of
//! another type, is an error that names it, never an empty column.

use std::collections::BTreeMap;
use std::path::Path;

use super::readback::{open_projected, BadPart};
use arrow_array::{Array, BooleanArray, Float64Array, Int32Array, Int64Array, StringArray};

/// Columns read from a study's parts, in run-id order of the part files.
#[derive(Clone, Debug, Default)]
pub struct Columns {
    /// Numeric columns by name.
    pub numeric: BTreeMap<String, Vec<f64>>,
    /// The `status` column, when asked for.
    pub status: Vec<String>,
    /// Other text columns (the words of a swept `law` or `design`) by name.
    pub text: BTreeMap<String, Vec<String>>,
}

impl Columns {
    /// Numeric column `name` (empty for a text column).
    pub fn get(&self, name: &str) -> &[f64] {
        self.numeric.get(name).map_or(&[], |v| v.as_slice())
    }

    /// Rows read.
    pub fn rows(&self) -> usize {
        self.numeric.values().next().map_or(self.status.len(), Vec::len)
    }
}

/// The part files in the parts folder `dir` ([`super::folder::StudyFolder::parts_dir`]), sorted.
pub fn part_files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .map(|it| {
            it.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    let n = p.file_name().unwrap_or_default().to_string_lossy();
                    super::folder::is_part_file_name(&n)
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Read `names` (and `status` if listed) from the parts of `dir`, at most
/// `max_rows` rows (the first parts first).
pub fn read_columns(dir: &Path, names: &[&str], max_rows: usize) -> Result<Columns, BadPart> {
    read_files(&part_files(dir), names, max_rows)
}

/// [`read_columns`] over the Parquet `files`, in order.
pub fn read_files(files: &[std::path::PathBuf], names: &[&str], max_rows: usize) -> Result<Columns, BadPart> {
    let mut out = Columns::default();
    let mut rows = 0usize;
    for path in files {
        if rows >= max_rows {
            break;
        }
        let bad = |reason: String| BadPart { path: path.display().to_string(), reason };
        let (_, reader) = open_projected(path, names)?;
        for batch in reader {
            let batch = batch.map_err(|e| bad(e.to_string()))?;
            let take = batch.num_rows().min(max_rows - rows);
            for name in names {
                let Some(col) = batch.column_by_name(name) else {
                    return Err(bad(format!("has no column {name:?} (written by another engine?)")));
                };
                let a = col.as_any();
                if *name == "status" {
                    let s =
                        a.downcast_ref::<StringArray>().ok_or_else(|| bad("its status column is not text".into()))?;
                    out.status.extend((0..take).map(|i| s.value(i).to_string()));
                    continue;
                }
                if let Some(v) = a.downcast_ref::<StringArray>() {
                    let dst = out.text.entry(name.to_string()).or_default();
                    dst.extend((0..take).map(|i| v.value(i).to_string()));
                    continue;
                }
                let dst = out.numeric.entry(name.to_string()).or_default();
                if let Some(v) = a.downcast_ref::<Float64Array>() {
                    // A null ("not applicable") reads as NaN.
                    dst.extend((0..take).map(|i| if v.is_null(i) { f64::NAN } else { v.value(i) }));
                } else if let Some(v) = a.downcast_ref::<Int64Array>() {
                    dst.extend((0..take).map(|i| v.value(i) as f64));
                } else if let Some(v) = a.downcast_ref::<Int32Array>() {
                    dst.extend((0..take).map(|i| v.value(i) as f64));
                } else if let Some(v) = a.downcast_ref::<BooleanArray>() {
                    dst.extend((0..take).map(|i| if v.value(i) { 1.0 } else { 0.0 }));
                } else {
                    return Err(bad(format!("its column {name:?} is {}, neither a number nor text", col.data_type())));
                }
            }
            rows += take;
            if rows >= max_rows {
                break;
            }
        }
    }
    Ok(out)
}
