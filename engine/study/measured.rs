//! `[measured]`: measured sliders, whole (docs/model.md §15). Each run takes
//! one row of a CSV table, drawn uniformly with replacement from its own
//! stream (keyed by the run's replicate, as every draw), so the rows are the
//! same on any thread count, shard or resume. The table's columns are study
//! keys; `[vary]` still draws every key the table does not give.

use serde_spanned::Spanned;

use super::error::Ctx;
use super::keys::Key;
use super::raw::RawMeasured;
use super::varied::Varied;

/// The validated table: its keys and one row of values per measured slider.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// The keys the table gives, in its column order.
    pub keys: Vec<Key>,
    /// Each slider's values (file units), in the order of `keys`.
    pub rows: Vec<Vec<f64>>,
}

/// The fewest sliders a `[measured]` table takes (**chosen**, as a data marginal).
pub const MIN_SLIDERS: usize = super::dist::MIN_DATA_ROWS;

/// Validate `[measured]` (`None` without one): every column a per-run
/// numeric study key not drawn by `[vary]` (or listed in `ignore`), every
/// cell a number in its key's range, at least [`MIN_SLIDERS`] rows.
pub(super) fn measured(
    raw: Option<&Spanned<RawMeasured>>,
    vary: &[Varied],
    harmonics: usize,
    cx: &mut Ctx,
) -> Option<Measured> {
    let r = raw?;
    let Some(file) = r.get_ref().file.as_ref() else {
        cx.err(r, "measured", "[measured] needs file = \"…\": a CSV table of measured sliders, one row each");
        return None;
    };
    let table = match super::data::read_table(file.get_ref(), cx.base) {
        Ok(t) => t,
        Err(m) => {
            cx.err(file, "file", format!("[measured] {m}"));
            return None;
        }
    };
    let shown = table.file.resolved.display().to_string();
    let ignore: Vec<String> = r.get_ref().ignore.as_ref().map(|i| i.get_ref().clone()).unwrap_or_default();
    let mut keys = Vec::new();
    let mut columns = Vec::new();
    for (c, name) in table.names.iter().enumerate() {
        if ignore.contains(name) {
            continue;
        }
        let key = match Key::parse(name, harmonics) {
            Ok(k @ Key::Param(p)) if !p.per_bump() => k,
            Ok(_) => {
                cx.err(file, "file", format!("[measured] {shown}: column `{name}` is not a per-run numeric key"));
                return None;
            }
            Err(m) => {
                cx.err(
                    file,
                    "file",
                    format!("[measured] {shown}: column `{name}`: {m}; list a column that is not a key in `ignore`"),
                );
                return None;
            }
        };
        if vary.iter().any(|v| v.key == key) {
            cx.err(
                file,
                "file",
                format!("[measured] {shown} gives {name}, which [vary] also draws: keep one of the two"),
            );
            return None;
        }
        keys.push(key);
        columns.push(c);
    }
    if keys.is_empty() {
        cx.err(file, "file", format!("[measured] {shown} has no column that is a study key"));
        return None;
    }
    let mut rows = Vec::with_capacity(table.rows.len());
    for (line, cells) in &table.rows {
        let mut row = Vec::with_capacity(keys.len());
        for (&key, &c) in keys.iter().zip(&columns) {
            let cell = &cells[c];
            let v = match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => {
                    let name = key.name();
                    cx.err(
                        file,
                        "file",
                        format!("[measured] {shown}:{line}: `{name}` is {cell:?}, not a finite number"),
                    );
                    return None;
                }
            };
            if let Err(m) = key.check(v) {
                cx.err(file, "file", format!("[measured] {shown}:{line}: {m}"));
                return None;
            }
            row.push(v);
        }
        rows.push(row);
    }
    if rows.len() < MIN_SLIDERS {
        cx.err(file, "file", format!("[measured] {shown} has {} sliders; give at least {MIN_SLIDERS}", rows.len()));
        return None;
    }
    if !cx.data.iter().any(|d| d.resolved == table.file.resolved) {
        cx.data.push(table.file);
    }
    Some(Measured { keys, rows })
}
