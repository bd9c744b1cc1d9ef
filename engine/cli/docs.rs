//! `cfp-mc docs [--out FILE] [--check]`: `docs/reference.md`, generated
//! from the definitions themselves (the key table of `cfp-mc keys`, the
//! command line's own help, the row schema, and the fields of
//! `summary.json` and `manifest.json`), so the reference cannot drift. CI
//! runs `--check`, which fails when the committed copy differs.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, CommandFactory};

use crate::analysis::summary::PointAccumulator;
use crate::analysis::Summary;
use crate::store::parquet::run_schema;
use crate::store::Manifest;
use crate::store::PartEntry;

/// `docs` arguments.
#[derive(Debug, Args)]
pub struct DocsArgs {
    /// Where to write the reference.
    #[arg(long, default_value = "docs/reference.md")]
    pub out: PathBuf,
    /// Compare the file with what would be generated; fail if they differ.
    #[arg(long)]
    pub check: bool,
}

/// The study-file, output-folder and reproducibility rules (the contract
/// users and scripts rely on: keys are added, never renamed).
const CONTRACT: &str = "\
## Study files

A study file is TOML. Every key is optional except `study.name`; a missing key
takes the model's default ([`model.md`](model.md)). Unknown keys, wrong types
and impossible values are refused before any run starts, all at once, each with
its line, column and valid range. Parameter keys carry their unit and are
globally unique, so `[vary]` and `[sweep]` name them bare, and each varied or
swept key becomes a Parquet column of the same name. `[vary]` draws a run's own
values (`normal`: `sd` or `rel_sd`, optional `mean` and `clip = [lo, hi]`;
`uniform`: `lo`/`hi` or `rel`; `lognormal`: `median`, `sigma`; `choice`:
`values`, optional `weights`; `data`: `file`, `column`, a measured marginal
from a CSV file relative to the study file, whose digest joins the spec hash;
whole-number keys only by `choice`). `[correlation] spearman = [[a, b, rho], …]`
joins `[vary]` keys by rank correlation (a Gaussian copula); `[measured] file`
gives each run one row of a CSV table of measured sliders. `[disk.profile]
file` (columns `position_mm`, `height_nm`, uniform spacing; `offset =
\"random\"` or mm, `cutoff_mm`, `power_kept`, `max_tones`) flies a measured
track as its Fourier series, and `[disk.psd] file` (columns `wavelength_mm`,
`psd_nm2_mm`, one-sided; `tones_per_octave`) random tracks of a measured
spectrum (docs/model.md §7). `[sweep]` is
a cartesian product, the first key slowest; each point is a design of its own.

## Output folder

`results/<name>/` (or `--out`, or `[output] dir`) holds `parts/part-NNNNN.parquet`
(one row per run; nothing else lives there, so DuckDB, pandas, pyarrow and polars
read the folder plainly), `manifest.json` (spec, hash, engine, seed, the parts
with their digests), `summary.json`, and `report/`, `traces/`, `shards/`. The
spec text, its hash and the engine version are also in every Parquet file's
key-value metadata. cfp-mc writes only into a new or empty folder or its own,
never through a symbolic link, and removes only what it wrote.

`cfp-mc optimize` writes `DIR/optimize.json` (the answer: `start` and `best`
on fresh draws, each with its keys, objective and 95 % interval, the
`paired_difference`, `candidates_run`, `runs_used`, `stopped_because`),
`DIR/candidates.parquet` (one row per candidate), `DIR/candidates/cNNNN/`
(each candidate's study folder), `DIR/start/` and `DIR/best/` (the fresh
replicate's study folders) and `DIR/report/`.

## Reproducibility

A run's random draws come from a stream keyed by `(seed, replicate)` (with
`common_random_numbers = true`, the default) or `(seed, run_id)`, and by what is
drawn, never by thread, batch, lane width, kernel level or shard: the same spec
gives the same rows on any of them, whole, in shards, or after a kill and
`--resume`.
";

/// The JSON fields of `v` as `path: type` lines, objects recursed (the
/// first element of an array stands for all).
fn fields(v: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    use serde_json::Value as V;
    match v {
        V::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                fields(x, &p, out);
            }
        }
        V::Array(a) => match a.first() {
            Some(first @ (V::Object(_) | V::Array(_))) => fields(first, &format!("{path}[]"), out),
            Some(x) => out.push(format!("| `{path}` | array of {} |", kind(x))),
            None => out.push(format!("| `{path}` | array |")),
        },
        x => out.push(format!("| `{path}` | {} |", kind(x))),
    }
}

fn kind(v: &serde_json::Value) -> &'static str {
    use serde_json::Value as V;
    match v {
        V::Null => "number or null",
        V::Bool(_) => "boolean",
        V::Number(_) => "number",
        V::String(_) => "string",
        V::Array(_) => "array",
        V::Object(_) => "object",
    }
}

/// A summary with one point, as `summary.json` writes it.
fn sample_summary() -> serde_json::Value {
    let point = PointAccumulator::new(crate::analysis::settling::Settling::from_rest(2e-4))
        .finish(0, vec![("bias_v".into(), crate::analysis::summary::Coord::Num(0.5))]);
    let s = Summary {
        study: "name".into(),
        spec_hash: "0".into(),
        runs: 0,
        points: vec![point],
        sensitivity: Vec::new(),
        causes: Vec::new(),
        method: crate::study::Method::Mc,
        failure_probability: 0.0,
        failure_probability_ci95: [0.0, 0.0],
        runs_used: 0,
        stopped_because: crate::rare::Stop::Complete,
        estimator: Some(sample_estimator()),
        sobol: [(
            "pass".to_string(),
            crate::analysis::sobol::SobolOutput {
                mean: 0.0,
                var: 0.0,
                base_samples: 0,
                dropped: 0,
                inputs: [(
                    "length_mm".to_string(),
                    crate::stats::sobol::Index { s1: 0.0, s1_ci95: [0.0; 2], st: 0.0, st_ci95: [0.0; 2] },
                )]
                .into_iter()
                .collect(),
            },
        )]
        .into_iter()
        .collect(),
        warnings: vec!["what the study's settings make of its answer".into()],
        correlations: vec![crate::analysis::sensitivity::RealisedCorrelation {
            keys: ["k_t_n_per_m".into(), "k_l_n_per_m".into()],
            requested: 0.8,
            realised: 0.8,
        }],
    };
    serde_json::to_value(&s).expect("serialisable")
}

/// A rare-event estimator's block with every field present.
fn sample_estimator() -> crate::analysis::summary::EstimatorSummary {
    use crate::analysis::summary::{EstimatorSummary, FailureDescription, FormMode, FormSummary, ProposalComponent};
    let named = || vec![("k_t_n_per_m".to_string(), 0.0)];
    EstimatorSummary {
        cov: 0.0,
        effective_samples: 0.0,
        equivalent_mc_runs: 0.0,
        target_rel_ci: Some(0.1),
        failing_runs: 0,
        levels: vec![0.0],
        proposal: vec![ProposalComponent { share: 1.0, centre: named() }],
        by_status: [(crate::stats::Status::Unstable, 0.0)].into_iter().collect(),
        mode_scales: named(),
        level_stats: vec![crate::rare::subset::LevelStats {
            threshold: 0.0,
            acceptance: Some(0.44),
            spread_scale: Some(0.6),
            gamma: 0.0,
            chains_failing: 0,
        }],
        failures: Some(FailureDescription { basis: String::new(), at: named(), importance: named(), distance: 0.0 }),
        form: Some(FormSummary {
            mode: Some(String::new()),
            beta: Some(0.0),
            p_form: 0.0,
            p_sorm: Some(0.0),
            curvatures: vec![0.0],
            modes: vec![FormMode { name: String::new(), beta: 0.0, converged: true, iterations: 0 }],
            evaluations: 0,
        }),
        history: vec![crate::rare::HistoryPoint { evaluations: 0, probability: 0.0, ci95: [0.0; 2] }],
    }
}

/// A manifest with one part, as `manifest.json` writes it.
fn sample_manifest() -> serde_json::Value {
    let m = Manifest {
        engine: "cfp-mc".into(),
        engine_version: String::new(),
        git_commit: String::new(),
        target_features: String::new(),
        kernel_isa: String::new(),
        study: String::new(),
        spec_hash: String::new(),
        spec: String::new(),
        seed: 0,
        points: 0,
        runs_per_point: 0,
        runs_total: 0,
        part_runs: 0,
        lanes: 0,
        columns: vec![String::new()],
        shard: None,
        parts: vec![PartEntry { file: String::new(), first_run: 0, runs: 0, digest: String::new() }],
        complete: true,
        study_dir: Some(String::new()),
        data_files: vec![crate::store::manifest::DataFileEntry {
            path: String::new(),
            resolved: String::new(),
            digest: String::new(),
        }],
    };
    serde_json::to_value(&m).expect("serialisable")
}

/// `optimize.json` as `cfp-mc optimize` writes it, and the columns of
/// `candidates.parquet`, for a sample `[optimize]`.
fn sample_optimize() -> (serde_json::Value, Vec<String>) {
    use crate::optimize::{DesignAnswer, OptimizeJson, PairedDifference};
    let text = "[study]\nname = \"x\"\n[optimize]\nkeys = { observer_kappa = [1.5, 10.0] }\n\
                choices = { law = [\"paper\"] }\nconstraints = [\"p99:v_peak_v <= 35\"]\n\
                runs_per_candidate = 10\nbudget_runs = 1000\n";
    let study = crate::study::parse_study(text, "sample").expect("a valid sample");
    let opt = study.optimize().expect("[optimize]");
    let answer = || DesignAnswer {
        keys: [("observer_kappa".to_string(), serde_json::Value::from(3.0))].into_iter().collect(),
        objective: 0.0,
        objective_ci95: [0.0, 0.0],
        feasible: true,
        constraints: [("p99:v_peak_v <= 35".to_string(), 0.0)].into_iter().collect(),
        yield_: 0.0,
        yield_ci95: [0.0, 0.0],
        folder: String::new(),
        candidate: Some(0),
        search_objective: Some(0.0),
    };
    let j = OptimizeJson {
        study: String::new(),
        spec_hash: String::new(),
        engine_version: String::new(),
        objective: String::new(),
        maximised: true,
        constraints: vec![String::new()],
        runs_per_candidate: 0,
        budget_runs: 0,
        seed: 0,
        fresh_seed: 0,
        start: answer(),
        best: answer(),
        paired_difference: PairedDifference { estimate: 0.0, ci95: [0.0, 0.0] },
        candidates_run: 0,
        runs_used: 0,
        stopped_because: String::new(),
        on_bounds: vec![String::new()],
    };
    (serde_json::to_value(&j).expect("serialisable"), crate::optimize::record::column_names(opt))
}

/// The reference, as `docs/reference.md` holds it.
pub fn reference() -> String {
    let mut o = String::from(
        "# cfp-mc reference\n\n<!-- Generated by `cfp-mc docs`; do not edit (CI checks it with `cfp-mc docs --check`). -->\n\n\
         Every command and option, every study-file key, every row column and every field of `summary.json`,\n\
         `manifest.json` and `optimize.json`, generated from their definitions. How to use them: [`guide.md`](guide.md).\n\n",
    );
    o.push_str(CONTRACT);
    o.push_str("\n## Commands\n\n");
    let mut cli = super::Cli::command();
    let _ = writeln!(o, "### `cfp-mc`\n\n```text\n{}```\n", cli.render_long_help());
    for sub in cli.get_subcommands_mut() {
        let name = sub.get_name().to_string();
        if name == "help" {
            continue;
        }
        let help = sub.render_long_help().to_string();
        let _ = writeln!(o, "### `cfp-mc {name}`\n\n```text\n{}\n```\n", help.trim_end());
    }
    o.push_str("## Study-file keys (`cfp-mc keys`)\n\n```toml\n");
    o.push_str(&super::keys::annotated());
    o.push_str("```\n\n## Row columns\n\nEvery part has these columns, in this order. Each swept or varied key adds a column of its own\n\
                name after `replicate` (file units); `open_loop_baseline` repeats the statistics as `open_*`; a\n\
                rare-event study adds `stage`, `level`, `weight`, `badness` and `u_<key>`. A nullable column is\n\
                null where the value does not apply. Meanings: [`model.md` §10](model.md#10-what-every-run-reports).\n\n\
                | column | type | nullable |\n|---|---|---|\n");
    for f in run_schema(&[], false, crate::store::parquet::Extra::None).fields() {
        let _ = writeln!(o, "| `{}` | {} | {} |", f.name(), f.data_type(), if f.is_nullable() { "yes" } else { "no" });
    }
    let (optimize_json, columns) = sample_optimize();
    o.push_str(
        "\n## `candidates.parquet` (`cfp-mc optimize`)\n\nOne row per candidate, in evaluation order. For a study with \
         `keys = { observer_kappa = … }`, `choices = { law = … }` and `constraints = [\"p99:v_peak_v <= 35\"]`: \
         each outer choice is a text column, each key a number (file units), each constraint a number named by \
         its text.\n\n",
    );
    let _ = writeln!(o, "{}", columns.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", "));
    for (title, v) in
        [("summary.json", sample_summary()), ("manifest.json", sample_manifest()), ("optimize.json", optimize_json)]
    {
        let mut lines = Vec::new();
        fields(&v, "", &mut lines);
        let _ = writeln!(o, "\n## `{title}`\n\n| field | type |\n|---|---|\n{}", lines.join("\n"));
    }
    o
}

/// Run `docs`: write the reference, or with `--check` compare it.
pub fn run(args: &DocsArgs) -> anyhow::Result<String> {
    let text = reference();
    if args.check {
        let have = std::fs::read_to_string(&args.out).unwrap_or_default();
        if have != text {
            anyhow::bail!(
                "{} is not what `cfp-mc docs` generates: run `cargo run --release -- docs` and commit it",
                args.out.display()
            );
        }
        return Ok(format!("{} is up to date\n", args.out.display()));
    }
    docs_target(&args.out)?;
    crate::store::file::write_atomic(&args.out, text.as_bytes()).map_err(|e| match e {
        crate::store::OutputError::Io { source, .. } => {
            anyhow::Error::from(super::BadInput(format!("--out {}: {source}", args.out.display())))
        }
        other => other.into(),
    })?;
    Ok(format!("wrote {}\n", args.out.display()))
}

/// The line every generated reference carries: how `docs` knows a file it
/// may replace.
const GENERATED: &str = "<!-- Generated by `cfp-mc docs`";

/// Refuse `--out` where the reference would replace what `docs` did not
/// write: a symbolic link, a folder, or a file without the generated line.
fn docs_target(out: &std::path::Path) -> Result<(), super::BadInput> {
    let refuse = |why: &str| super::BadInput(format!("--out {}: {why}", out.display()));
    match std::fs::symlink_metadata(out) {
        Err(_) => {
            let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
            if !parent.is_dir() {
                return Err(refuse(&format!("its folder {} does not exist", parent.display())));
            }
            Ok(())
        }
        Ok(m) if m.file_type().is_symlink() => {
            Err(refuse("it is a symbolic link; cfp-mc writes none of its files through one"))
        }
        Ok(m) if m.is_dir() => Err(refuse("it is a folder; name the file to write (docs/reference.md)")),
        Ok(_) => {
            let head = std::fs::read_to_string(out).unwrap_or_default();
            if head.lines().take(5).any(|l| l.starts_with(GENERATED)) {
                Ok(())
            } else {
                Err(refuse("it exists and is not a reference cfp-mc docs wrote; choose another file or remove it"))
            }
        }
    }
}
