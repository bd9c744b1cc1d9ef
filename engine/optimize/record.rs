//! What an optimization writes: `candidates.parquet`, one row per candidate
//! in evaluation order (its design, the objective with its interval, each
//! constraint's quantity, feasibility, the yield, its folder), and
//! `optimize.json`.

use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray};
use arrow_schema::{DataType, Field, Schema};

use super::candidate::Evaluation;
use super::search::Trial;
use super::OptimizeJson;
use crate::store::write_parquet_atomic;
use crate::store::OutputError;
use crate::study::keys::Key;
use crate::study::optimize::Optimize;
use crate::study::Study;

/// One candidate as `candidates.parquet` has it.
#[derive(Clone, Debug)]
pub struct CandidateRow {
    /// Evaluation order, from 0 (the start of the first outer choice).
    pub candidate: u64,
    /// CMA-ES generation (0: a start).
    pub generation: u64,
    /// The design (outer choices first), file units; words by index.
    pub design: Vec<(Key, f64)>,
    /// The objective (NaN for an invalid candidate).
    pub objective: f64,
    /// Its 95 % interval.
    pub objective_ci95: [f64; 2],
    /// Each constraint's quantity.
    pub constraints: Vec<f64>,
    /// Whether every constraint holds.
    pub feasible: bool,
    /// The yield and its Wilson interval.
    pub yield_: [f64; 3],
    /// Runs spent.
    pub runs: u64,
    /// The fitness CMA-ES ranked (lower is better).
    pub fitness: f64,
    /// The candidate's study folder, relative to the optimization's.
    pub folder: String,
    /// Why it is not a study, if it is not.
    pub invalid: Option<String>,
}

impl CandidateRow {
    /// The row of trial `t`, candidate `i`.
    pub fn of(i: u64, t: &Trial<Evaluation>, opt: &Optimize) -> Self {
        let e = &t.result;
        let (objective, ci) =
            e.objective.as_ref().map_or((f64::NAN, [f64::NAN; 2]), |m| (m.estimate.value, m.estimate.ci95));
        let mut constraints: Vec<f64> = e.constraints.iter().map(|c| c.value).collect();
        constraints.resize(opt.constraints.len(), f64::NAN);
        let folder = e.folder.iter().rev().take(2).collect::<Vec<_>>();
        let folder: std::path::PathBuf = folder.into_iter().rev().collect();
        CandidateRow {
            candidate: i,
            generation: t.generation as u64,
            design: e.design.clone(),
            objective,
            objective_ci95: ci,
            constraints,
            feasible: e.feasible,
            yield_: [e.yield_.value, e.yield_.ci95[0], e.yield_.ci95[1]],
            runs: e.runs,
            fitness: t.fitness,
            folder: folder.display().to_string(),
            invalid: e.invalid.clone(),
        }
    }

    /// The value of `key` in this candidate's design.
    pub fn value(&self, key: Key) -> f64 {
        self.design.iter().find(|(k, _)| *k == key).map_or(f64::NAN, |(_, v)| *v)
    }
}

/// One line about a candidate for the terminal: its design, the objective
/// with its interval, and what it violates.
pub fn describe(opt: &Optimize, e: &Evaluation) -> String {
    let design: Vec<String> = e.design.iter().map(|(k, v)| format!("{} = {}", k.name(), short(*k, *v))).collect();
    let mut s = design.join(", ");
    if let Some(why) = &e.invalid {
        s.push_str(&format!(": not a valid design ({why})"));
        return s;
    }
    if let Some(m) = &e.objective {
        s.push_str(&format!(
            ": {} {} [{}, {}]",
            opt.objective.name(),
            sig(m.estimate.value),
            sig(m.estimate.ci95[0]),
            sig(m.estimate.ci95[1])
        ));
    }
    for (c, v) in opt.constraints.iter().zip(&e.constraints) {
        if c.violation(v.value) > 0.0 {
            s.push_str(&format!("; infeasible: {} = {}", c.quantity.name(), sig(v.value)));
        }
    }
    s
}

/// `v` to 4 significant digits.
fn sig(v: f64) -> String {
    crate::analysis::format::significant(v, 4)
}

/// A design value for a line: the word of a word key, else 4 significant digits.
pub fn short(k: Key, v: f64) -> String {
    match k {
        Key::Word(w) => w.word(v).to_string(),
        _ => sig(v),
    }
}

/// The columns of `candidates.parquet`.
fn columns(opt: &Optimize, rows: &[CandidateRow]) -> (Vec<Field>, Vec<ArrayRef>) {
    let f64s = |name: String, v: Vec<f64>, fields: &mut Vec<Field>, cols: &mut Vec<ArrayRef>| {
        fields.push(Field::new(name, DataType::Float64, false));
        cols.push(Arc::new(Float64Array::from(v)));
    };
    let (mut fields, mut cols): (Vec<Field>, Vec<ArrayRef>) = (Vec::new(), Vec::new());
    fields.push(Field::new("candidate", DataType::Int64, false));
    cols.push(Arc::new(Int64Array::from(rows.iter().map(|r| r.candidate as i64).collect::<Vec<_>>())));
    fields.push(Field::new("generation", DataType::Int64, false));
    cols.push(Arc::new(Int64Array::from(rows.iter().map(|r| r.generation as i64).collect::<Vec<_>>())));
    for (w, _) in &opt.choices {
        let k = Key::Word(*w);
        fields.push(Field::new(k.name(), DataType::Utf8, false));
        cols.push(Arc::new(StringArray::from(rows.iter().map(|r| w.word(r.value(k))).collect::<Vec<_>>())));
    }
    for b in &opt.keys {
        f64s(b.key.name(), rows.iter().map(|r| r.value(b.key)).collect(), &mut fields, &mut cols);
    }
    f64s("objective".into(), rows.iter().map(|r| r.objective).collect(), &mut fields, &mut cols);
    f64s("objective_lo".into(), rows.iter().map(|r| r.objective_ci95[0]).collect(), &mut fields, &mut cols);
    f64s("objective_hi".into(), rows.iter().map(|r| r.objective_ci95[1]).collect(), &mut fields, &mut cols);
    for (i, c) in opt.constraints.iter().enumerate() {
        f64s(c.text(), rows.iter().map(|r| r.constraints[i]).collect(), &mut fields, &mut cols);
    }
    fields.push(Field::new("feasible", DataType::Boolean, false));
    cols.push(Arc::new(BooleanArray::from(rows.iter().map(|r| r.feasible).collect::<Vec<_>>())));
    for (j, name) in ["yield", "yield_lo", "yield_hi"].into_iter().enumerate() {
        f64s(name.into(), rows.iter().map(|r| r.yield_[j]).collect(), &mut fields, &mut cols);
    }
    fields.push(Field::new("runs", DataType::Int64, false));
    cols.push(Arc::new(Int64Array::from(rows.iter().map(|r| r.runs as i64).collect::<Vec<_>>())));
    f64s("fitness".into(), rows.iter().map(|r| r.fitness).collect(), &mut fields, &mut cols);
    fields.push(Field::new("folder", DataType::Utf8, false));
    cols.push(Arc::new(StringArray::from(rows.iter().map(|r| r.folder.as_str()).collect::<Vec<_>>())));
    fields.push(Field::new("invalid", DataType::Utf8, true));
    cols.push(Arc::new(StringArray::from(rows.iter().map(|r| r.invalid.as_deref()).collect::<Vec<_>>())));
    (fields, cols)
}

/// Write `candidates.parquet` and `optimize.json` into `dir`.
pub fn write(
    study: &Study,
    opt: &Optimize,
    dir: &Path,
    rows: &[CandidateRow],
    answer: &OptimizeJson,
) -> Result<(), OutputError> {
    let (fields, cols) = columns(opt, rows);
    let schema = Arc::new(Schema::new(fields));
    let path = dir.join("candidates.parquet");
    let batch = RecordBatch::try_new(schema.clone(), cols)
        .map_err(|e| OutputError::Encode { path: path.display().to_string(), message: e.to_string() })?;
    write_parquet_atomic(&path, dir, &schema, &[batch], &crate::runner::file_metadata(study))?;
    let json = serde_json::to_string_pretty(answer).expect("serialisable") + "\n";
    crate::store::file::write_atomic(&dir.join("optimize.json"), json.as_bytes())
}

/// The names of `candidates.parquet`'s columns for `opt` (for the reference).
pub fn column_names(opt: &Optimize) -> Vec<String> {
    columns(opt, &[]).0.iter().map(|f| f.name().clone()).collect()
}

/// The answer in words, for the terminal.
pub fn answer_lines(rep: &super::OptimizeReport) -> String {
    let a = &rep.answer;
    let design = |d: &super::DesignAnswer| {
        d.keys
            .iter()
            .map(|(k, v)| match v {
                serde_json::Value::Number(n) => format!("{k} = {}", sig(n.as_f64().unwrap_or(f64::NAN))),
                other => format!("{k} = {}", other.as_str().unwrap_or("")),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let est = |v: f64, ci: [f64; 2]| format!("{} [{}, {}]", sig(v), sig(ci[0]), sig(ci[1]));
    let feasible = |d: &super::DesignAnswer| if d.feasible { "" } else { " (infeasible)" };
    format!(
        "optimize {study}: {sense} {obj}{cons}\n\
         {cands} candidates × {rpc} runs on the same sliders; {runs} runs of a budget of {budget} in {secs:.1} s; stopped: {why}\n\
         best  ({best_c}, fresh draws): {bd}: {obj} {be}{bf}\n\
         start (the file, fresh draws): {sd}: {obj} {se}{sf}\n\
         best − start, paired on {rpc} fresh sliders: {d}\n{bounds}",
        study = a.study,
        sense = if a.maximised { "maximise" } else { "minimise" },
        obj = a.objective,
        cons = if a.constraints.is_empty() { String::new() } else { format!(" subject to {}", a.constraints.join(", ")) },
        cands = a.candidates_run,
        rpc = a.runs_per_candidate,
        runs = a.runs_used,
        budget = a.budget_runs,
        secs = rep.seconds,
        why = a.stopped_because,
        best_c = a.best.candidate.map_or("start".to_string(), |c| format!("c{c:04}")),
        bd = design(&a.best),
        be = est(a.best.objective, a.best.objective_ci95),
        bf = feasible(&a.best),
        sd = design(&a.start),
        se = est(a.start.objective, a.start.objective_ci95),
        sf = feasible(&a.start),
        d = est(a.paired_difference.estimate, a.paired_difference.ci95),
        bounds = a.on_bounds.iter().map(|b| format!("note: {b}\n")).collect::<String>(),
    )
}
