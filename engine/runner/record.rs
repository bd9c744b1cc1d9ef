//! What a run records beside its rows: the Parquet key-value metadata, the
//! manifest and the summary (docs/reference.md "Output folder").

use std::path::Path;

use super::{RunError, ENGINE_VERSION};
use crate::analysis::summary::{equivalent_mc_runs, wilson, Coord, EstimatorSummary, PointAccumulator};
use crate::analysis::Summary;
use crate::integrate::isa::Isa;
use crate::rare;
use crate::store::Manifest;
use crate::store::OutputError;
use crate::store::PartEntry;
use crate::store::PartPlan;
use crate::store::StudyFolder;
use crate::study::keys::Key;
use crate::study::Study;

/// Key-value metadata of every Parquet file of `study`: the spec, its hash,
/// the engine version, and the seed and runs per point in effect.
pub fn file_metadata(study: &Study) -> Vec<(String, String)> {
    vec![
        ("cfp_mc.spec".into(), study.text().to_string()),
        ("cfp_mc.spec_hash".into(), study.hash()),
        ("cfp_mc.engine_version".into(), ENGINE_VERSION.into()),
        ("cfp_mc.git_commit".into(), super::GIT_COMMIT.into()),
        ("cfp_mc.target_features".into(), super::TARGET_FEATURES.into()),
        ("cfp_mc.kernel_isa".into(), Isa::active().name().into()),
        ("cfp_mc.study".into(), study.name().to_string()),
        ("cfp_mc.seed".into(), study.seed().to_string()),
        ("cfp_mc.runs_per_point".into(), study.runs().to_string()),
    ]
}

/// The manifest of `study` run with `plan` and `lanes`, listing `parts`.
pub(super) fn manifest_of(
    study: &Study,
    plan: &PartPlan,
    lanes: usize,
    parts: &[PartEntry],
    complete: bool,
) -> Manifest {
    Manifest {
        engine: "cfp-mc".into(),
        engine_version: ENGINE_VERSION.into(),
        git_commit: super::GIT_COMMIT.into(),
        target_features: super::TARGET_FEATURES.into(),
        kernel_isa: Isa::active().name().into(),
        study: study.name().to_string(),
        spec_hash: study.hash(),
        spec: study.text().to_string(),
        seed: study.seed(),
        points: study.points(),
        runs_per_point: study.runs(),
        runs_total: study.total_runs(),
        part_runs: plan.part_runs,
        lanes,
        columns: study.input_columns().iter().map(|k| k.name()).collect(),
        shard: plan.shard.map(|s| s.to_string()),
        parts: parts.to_vec(),
        complete,
        study_dir: (!study.data_files().is_empty())
            .then(|| study.base_dir().map(|d| d.display().to_string()))
            .flatten(),
        data_files: study
            .data_files()
            .iter()
            .map(|d| crate::store::manifest::DataFileEntry {
                path: d.written.clone(),
                resolved: d.resolved.display().to_string(),
                digest: d.digest.clone(),
            })
            .collect(),
    }
}

/// The plain Monte Carlo estimate of P(fail) over `points`: failures over
/// runs with the Wilson interval, and the details its summary carries.
pub(super) fn mc_estimate(points: &[PointAccumulator]) -> (f64, [f64; 2], EstimatorSummary) {
    let runs: u64 = points.iter().map(|p| p.runs()).sum();
    let fails = runs - points.iter().map(|p| p.passes()).sum::<u64>();
    let p = fails as f64 / runs.max(1) as f64;
    let (lo, hi) = wilson(fails, runs);
    let estimator = EstimatorSummary {
        cov: ((1.0 - p) / (p * runs as f64)).sqrt(),
        effective_samples: runs as f64,
        equivalent_mc_runs: equivalent_mc_runs(p, rare::rel_half_width(p, [lo, hi])),
        target_rel_ci: None,
        failing_runs: fails,
        levels: Vec::new(),
        proposal: Vec::new(),
        by_status: Default::default(),
        mode_scales: Vec::new(),
        level_stats: Vec::new(),
        failures: None,
        form: None,
        history: Vec::new(),
    };
    (p, [lo, hi], estimator)
}

/// The per-point summary of `points` accumulated for `study`.
pub(super) fn summary_of(study: &Study, points: Vec<PointAccumulator>) -> Summary {
    let (failure_probability, failure_probability_ci95, mut estimator) = mc_estimate(&points);
    estimator.target_rel_ci = study.estimation().target_rel_ci;
    let runs = points.iter().map(|p| p.runs()).sum();
    Summary {
        method: study.estimation().method,
        failure_probability,
        failure_probability_ci95,
        runs_used: runs,
        stopped_because: rare::Stop::Complete,
        estimator: Some(estimator),
        sobol: Default::default(),
        study: study.name().to_string(),
        spec_hash: study.hash(),
        runs,
        points: points
            .into_iter()
            .enumerate()
            .map(|(p, acc)| {
                let sweep = study
                    .point_values(p as u64)
                    .into_iter()
                    .map(|(k, v)| {
                        let c = match k {
                            Key::Word(w) => Coord::Word(w.word(v).to_string()),
                            _ => Coord::Num(v),
                        };
                        (k.name(), c)
                    })
                    .collect();
                acc.finish(p as u64, sweep)
            })
            .collect(),
        sensitivity: Vec::new(),
        causes: Vec::new(),
        warnings: study.result_warnings(),
        correlations: Vec::new(),
    }
}

/// The ranking of the varied inputs and the failure modes of the rows in
/// `folder`, into `summary` (plain Monte Carlo: the rows are draws of the
/// slider population).
pub(super) fn explain(summary: &mut Summary, study: &Study, folder: &StudyFolder) -> Result<(), RunError> {
    let (dir, inputs) = (folder.parts_dir(), study.varied_columns());
    let bad = |e: crate::store::BadPart| RunError::Folder(e.to_string());
    summary.sensitivity = crate::analysis::sensitivity::from_parts(&dir, &inputs).map_err(bad)?;
    summary.causes = crate::analysis::causes::from_parts(&dir, &inputs).map_err(bad)?;
    summary.sobol = crate::analysis::sobol::from_parts(&dir, study).map_err(bad)?;
    let pairs = study.copula().map(|c| c.pairs.clone()).unwrap_or_default();
    summary.correlations = crate::analysis::sensitivity::realised_correlations(&dir, &pairs).map_err(bad)?;
    Ok(())
}

pub(super) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Output(OutputError::Io { path: path.display().to_string(), source })
}

pub(super) fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), RunError> {
    let text = serde_json::to_string_pretty(value).expect("JSON of plain data") + "\n";
    Ok(crate::store::file::write_atomic(path, text.as_bytes())?)
}
