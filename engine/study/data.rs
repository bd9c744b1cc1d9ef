//! Data files of a study (docs/model.md §15): CSV tables of measured values,
//! read once when the study is, with every problem placed at its file and
//! line. A data file is part of the study: its digest enters the study's
//! hash, so `--resume`, shards, `compare` and the readers of a study folder
//! refuse a study whose data changed since it ran.

use std::path::{Path, PathBuf};

/// A data file the study read: the path as written, where it was found, and
/// the xxh3-64 digest of its bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DataFile {
    /// As the study file writes it.
    pub written: String,
    /// Where it was read (relative paths: from the study file's folder).
    pub resolved: PathBuf,
    /// xxh3-64 of the file's bytes, 16 hex digits.
    pub digest: String,
}

/// A CSV table: the header's names and the numeric rows, each with its line.
#[derive(Clone, Debug)]
pub struct Table {
    /// The file as read.
    pub file: DataFile,
    /// Column names, from the header row.
    pub names: Vec<String>,
    /// `(line, cells)` of every data row; cells as written (trimmed, quotes removed).
    pub rows: Vec<(usize, Vec<String>)>,
}

/// Resolve `written` against `base` (the study file's folder).
pub fn resolve(written: &str, base: Option<&Path>) -> Result<PathBuf, String> {
    let p = Path::new(written);
    match base {
        _ if p.is_absolute() => Ok(p.to_path_buf()),
        Some(b) => Ok(b.join(p)),
        None => Err(format!(
            "{written} is relative to the study file, and this study was not read from a file; give an absolute path"
        )),
    }
}

/// Read the CSV table at `written` (relative to `base`).
pub fn read_table(written: &str, base: Option<&Path>) -> Result<Table, String> {
    let resolved = resolve(written, base)?;
    let bytes = std::fs::read(&resolved).map_err(|e| format!("{}: cannot read it ({e})", resolved.display()))?;
    let digest = {
        let mut h = twox_hash::XxHash3_64::new();
        std::hash::Hasher::write(&mut h, &bytes);
        format!("{:016x}", std::hash::Hasher::finish(&h))
    };
    let text = String::from_utf8(bytes).map_err(|_| format!("{}: not a text (UTF-8) CSV file", resolved.display()))?;
    let split = |line: &str| -> Vec<String> {
        line.split(',').map(|c| c.trim().trim_matches('"').trim().to_string()).collect()
    };
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(format!("{}: empty; a CSV file starts with a header row of column names", resolved.display()));
    };
    let names = split(header);
    let rows: Vec<(usize, Vec<String>)> = lines.map(|(i, l)| (i + 1, split(l))).collect();
    for (line, cells) in &rows {
        if cells.len() != names.len() {
            return Err(format!(
                "{}:{line}: {} cells where the header has {} columns",
                resolved.display(),
                cells.len(),
                names.len()
            ));
        }
    }
    Ok(Table { file: DataFile { written: written.to_string(), resolved, digest }, names, rows })
}

impl Table {
    /// The values of `column`, each with its line: numbers, finite.
    pub fn column(&self, column: &str) -> Result<Vec<(usize, f64)>, String> {
        let shown = self.file.resolved.display();
        let Some(c) = self.names.iter().position(|n| n == column) else {
            return Err(format!("{shown}: no column `{column}` (the header has {})", self.names.join(", ")));
        };
        self.rows
            .iter()
            .map(|(line, cells)| {
                let cell = &cells[c];
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok((*line, v)),
                    Ok(_) => Err(format!("{shown}:{line}: `{column}` is {cell}, not a finite number")),
                    Err(_) => Err(format!("{shown}:{line}: `{column}` is {cell:?}, not a number")),
                }
            })
            .collect()
    }
}
