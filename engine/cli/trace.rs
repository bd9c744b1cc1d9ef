//! `cfp-mc trace SPEC [--run-id N] [--out FILE]`: one run's time series to
//! Parquet (columns `t_us, gap_nm, fhm_nm, disk_nm, zm_nm, v_ctrl_v, zhat5_nm,
//! f_short_n`), and its statistics.

use std::path::PathBuf;

use clap::Args;

use crate::runner::{file_metadata, trace_prepared};
use crate::store::parquet::trace_schema;
use crate::store::write_parquet_atomic;
use crate::store::StudyFolder;
use crate::store::TraceTable;
use crate::study::Sampler;

/// `trace` arguments.
#[derive(Debug, Args)]
pub struct TraceArgs {
    /// Study file, or a study folder (its manifest's spec is used).
    pub spec: PathBuf,
    /// Which run (0-based, as the `run_id` column).
    #[arg(long, default_value_t = 0)]
    pub run_id: u64,
    /// Output file (default: `results/NAME/_traces/run-N.parquet`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Keep every n-th step.
    #[arg(long, default_value_t = 1)]
    pub decimate: u64,
}

/// The study of `path`: a study file, or a study folder (its manifest's spec,
/// seed and runs per point, so run ids name the folder's rows).
fn load(path: &std::path::Path) -> anyhow::Result<crate::study::Study> {
    let folder = StudyFolder::new(path);
    if !path.is_dir() {
        return Ok(super::load_study(Some(path))?);
    }
    let m = crate::store::Manifest::read(&folder.manifest())
        .map_err(|e| super::BadInput(format!("{} is a folder but not a finished study: {e}", path.display())))?;
    // The rerun must be of the sliders the rows hold.
    m.verify(&folder).map_err(super::BadInput)?;
    let study = m
        .study(&folder.manifest().display().to_string())?
        .with_overrides(crate::study::Overrides { runs: Some(m.runs_per_point), seed: Some(m.seed) })?;
    // The traces go into that folder, whatever its spec's [output] dir says.
    Ok(study.with_out_dir(path.display().to_string()))
}

/// The standard normal point of run `id` (its `u_<key>` columns) as the
/// rare-event study folder `dir` recorded it in its rows, and the index of
/// its other randomness (run 0's for a FORM search row, else its own).
fn rare_row_values(dir: &std::path::Path, study: &crate::study::Study, id: u64) -> anyhow::Result<(Vec<f64>, u64)> {
    let method = study.estimation().method.name();
    if !dir.is_dir() {
        return Err(super::BadInput(format!(
            "{} estimates by method = \"{method}\": its runs are chosen as it goes, so trace one from its study \
             folder (cfp-mc trace <folder> --run-id N), whose rows hold the draws",
            dir.display()
        ))
        .into());
    }
    let names: Vec<String> = study.varied_columns().iter().map(|k| format!("u_{k}")).collect();
    let mut cols: Vec<&str> = vec!["run_id", crate::store::parquet::RARE_COLUMNS[1]];
    cols.extend(names.iter().map(String::as_str));
    let table = crate::store::table::read_columns(&StudyFolder::new(dir).parts_dir(), &cols, usize::MAX)?;
    let row = table.get("run_id").iter().position(|&r| r == id as f64).ok_or_else(|| {
        super::BadInput(format!("--run-id {id}: {} has no row with that run id ({} rows)", dir.display(), table.rows()))
    })?;
    let level = table.get(crate::store::parquet::RARE_COLUMNS[1])[row] as u32;
    Ok((names.iter().map(|n| table.get(n)[row]).collect(), crate::runner::draw_index(study, level, id)))
}

/// Refuse a trace file that would replace what is not a trace: a folder, a
/// file in a study's `parts/` (where only its rows live), or an existing
/// file that is not a trace cfp-mc wrote.
fn trace_target(out: &std::path::Path) -> Result<(), super::BadInput> {
    let refuse = |why: &str| super::BadInput(format!("--out {}: {why}", out.display()));
    if out.is_dir() {
        return Err(refuse("is a folder; name a file, such as run-3.parquet"));
    }
    if out.parent().and_then(|p| p.file_name()).is_some_and(|n| n == crate::store::folder::PARTS_DIR) {
        return Err(refuse("is in a parts/ folder, where only a study's rows live; name a file elsewhere"));
    }
    if std::fs::symlink_metadata(out).is_ok() {
        let is_trace = crate::store::readback::open_projected(out, &["t_us"]).is_ok_and(|(meta, reader)| {
            use arrow_array::RecordBatchReader;
            meta.iter().any(|(k, _)| k == "cfp_mc.spec_hash") && reader.schema().column_with_name("t_us").is_some()
        });
        if !is_trace {
            return Err(refuse("exists and is not a trace cfp-mc wrote; name another file"));
        }
    }
    Ok(())
}

/// Run `trace`; returns the text to print.
pub fn run(args: &TraceArgs) -> anyhow::Result<String> {
    let study = load(&args.spec)?;
    if args.decimate == 0 {
        return Err(super::BadInput("--decimate must be at least 1".into()).into());
    }
    let sampler = Sampler::new(&study)?;
    // A rare-event study's run ids do not name their draws: its rows hold
    // them, so its runs are traced from its folder's rows.
    let given = if study.is_rare() { Some(rare_row_values(&args.spec, &study, args.run_id)?) } else { None };
    let prepared = |closed: bool| -> anyhow::Result<crate::study::PreparedRun> {
        Ok(match &given {
            Some((values, index)) => {
                let draws = crate::study::Draws::Normal { u: values, index: *index };
                sampler.prepare_with(args.run_id, closed, draws)?
            }
            None => {
                if args.run_id >= study.total_runs() {
                    return Err(super::BadInput(format!(
                        "--run-id {}: the study has runs 0..{}",
                        args.run_id,
                        study.total_runs()
                    ))
                    .into());
                }
                sampler.prepare(args.run_id, closed)?
            }
        })
    };
    let traced = trace_prepared(&sampler, prepared(true)?, args.decimate)?;
    let table = TraceTable { run_id: vec![args.run_id as i64; traced.rows.len()], rows: traced.rows };
    let (run, stats) = (traced.run, traced.stats);
    let out = args.out.clone().unwrap_or_else(|| StudyFolder::new(study.out_dir()).trace_of_run(args.run_id));
    trace_target(&out)?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        if args.out.is_none() {
            crate::runner::folder::own_subdir(parent)?;
        } else {
            std::fs::create_dir_all(parent)
                .map_err(|e| anyhow::anyhow!(e).context(format!("cannot create {}", parent.display())))?;
        }
    }
    let batch = table.to_batch(&out.display().to_string())?;
    let tmp_dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
    write_parquet_atomic(&out, tmp_dir, &trace_schema(), &[batch], &file_metadata(&study))?;
    let mut text =
        format!("study {} run {} ({} samples) -> {}\n", study.name(), args.run_id, table.rows.len(), out.display());
    let inputs: Vec<String> =
        study.input_columns().iter().zip(&run.inputs).map(|(k, v)| format!("{} = {v}", k.name())).collect();
    if !inputs.is_empty() {
        text.push_str(&format!("inputs: {}\n", inputs.join(", ")));
    }
    text.push_str(&super::format_stats(&stats));
    if study.open_loop_baseline() {
        let o = trace_prepared(&sampler, prepared(false)?, u64::MAX)?.stats;
        text.push_str(&format!(
            "\nopen loop (controller off, same run): status {}, gap_min_nm {:.4}, contact_events {}, contact_time_us {:.1}\n",
            o.status.name(), o.gap_min_nm, o.contact_events, o.contact_time_us
        ));
    }
    Ok(text)
}
