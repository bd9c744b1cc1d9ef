//! Executing a rare-event study (`[study] method = "importance" | "subset" | "form"`,
//! `engine/rare/README.md`): the estimators of [`crate::rare`] drive the lane kernel through
//! [`EngineLimitState`]. Each batch the estimator asks for is one Parquet
//! part (`parts/part-<stage>.parquet`) of consecutive run ids, with the
//! columns `stage`, `level`, `weight` and `badness`. The estimators are
//! deterministic given the badness of what they asked, so a resumed study
//! replays them: a batch whose part the manifest vouches for is read back
//! instead of simulated, and the study continues where it was stopped, with
//! the same rows.

use std::sync::atomic::{AtomicU64, Ordering};

use super::batch::simulate_with;
use super::record::{io_err, manifest_of};
use super::{PartFormat, PartsRun, RunError};
use crate::analysis::summary::{
    equivalent_mc_runs, EstimatorSummary, FailureDescription, FormMode, FormSummary, ProposalComponent,
};
use crate::analysis::Summary;
use crate::rare::badness::{badness, modes, MODE_NAMES};
use crate::rare::form::{self, FormSettings};
use crate::rare::importance::{self, ImportanceSettings};
use crate::rare::importance_factors;
use crate::rare::subset::{self, SubsetSettings};
use crate::rare::{Estimate, LimitState, Stage};
use crate::stats::Status;
use crate::store::write_parquet_atomic;
use crate::store::PartEntry;
use crate::store::RowDigest;
use crate::study::{Draws, Method, Study};

/// The lane kernel as a limit state: each batch of standard normal points
/// becomes runs (their `[vary]` inputs by the isoprobabilistic transform),
/// one Parquet part, and the runs' badness.
pub(super) struct EngineLimitState<'a> {
    cx: &'a PartsRun<'a>,
    format: PartFormat,
    done: &'a AtomicU64,
    dim: usize,
    fh0_design_nm: f64,
    next_id: u64,
    stage: u32,
    /// Parts written or kept, in stage order.
    pub entries: Vec<PartEntry>,
    /// Parts kept by `--resume`, their runs, and the ones redone (why).
    pub kept: (u64, u64, Vec<String>),
    /// Rows that failed.
    pub failing: u64,
    /// Importance-sampling draws so far, and their `Σ w·1[fail]` by status.
    by_status: (u64, std::collections::BTreeMap<Status, f64>),
}

impl<'a> EngineLimitState<'a> {
    pub(super) fn new(cx: &'a PartsRun<'a>, done: &'a AtomicU64) -> Self {
        EngineLimitState {
            cx,
            format: PartFormat::new(cx.study),
            done,
            dim: cx.sampler.normal_dim(),
            fh0_design_nm: cx.study.point_settings(0).params.slider.fh0 * 1e9,
            next_id: 0,
            stage: 0,
            entries: Vec::new(),
            kept: (0, 0, Vec::new()),
            failing: 0,
            by_status: (0, Default::default()),
        }
    }

    fn of_digest(&self, d: &RowDigest) -> f64 {
        badness(d.status, d.fhm_max_abs_nm, d.margin_per_s, self.fh0_design_nm)
    }

    /// Run `points` as one part (or read it back on `--resume`): each run's
    /// digest of what the estimators need.
    fn evaluate(&mut self, points: &[Vec<f64>], stage: Stage) -> Result<Vec<RowDigest>, RunError> {
        if points.is_empty() {
            return Ok(Vec::new());
        }
        let cx = self.cx;
        let first = self.next_id;
        let n = points.len() as u64;
        let index = self.stage;
        self.next_id += n;
        self.stage += 1;
        let path = cx.folder.part(index as u64);
        let entry = PartEntry {
            file: crate::store::folder::part_file_name(index as u64),
            first_run: first,
            runs: n,
            digest: String::new(),
        };
        let kept = match cx.kept(&self.format, &path, &entry) {
            Some(Ok((digests, digest))) => {
                self.kept.0 += 1;
                self.kept.1 += entry.runs;
                self.done.fetch_add(entry.runs, Ordering::Relaxed);
                self.entries.push(PartEntry { digest, ..entry.clone() });
                Some(digests)
            }
            Some(Err(bad)) => {
                self.kept.2.push(bad);
                None
            }
            None => None,
        };
        let digests = match kept {
            Some(digests) => digests,
            None => {
                let idx: Vec<usize> = (0..points.len()).collect();
                let prepare = |i: usize| {
                    let id = first + i as u64;
                    let draws = Draws::Normal { u: &points[i], index: draw_index(cx.study, stage.level, id) };
                    cx.sampler.prepare_with(id, true, draws).map_err(|source| RunError::Design { run_id: id, source })
                };
                let mut rows = simulate_with(cx.sampler, &idx, prepare, cx.lanes, self.done)?;
                for (i, r) in rows.iter_mut().enumerate() {
                    r.rare = Some(crate::store::parquet::RareTag {
                        stage: index,
                        level: stage.level,
                        weight: stage.weights.map(|w| w[i]),
                        badness: self.of_digest(&RowDigest::from(&*r)),
                        u: points[i].clone(),
                    });
                }
                let f = &self.format;
                let batch =
                    crate::store::parquet::rows_to_batch(&f.schema, &f.inputs, &rows, &path.display().to_string())?;
                write_parquet_atomic(&path, cx.folder.root(), &f.schema, &[batch], &f.meta)?;
                let digest = crate::store::file_digest(&path).map_err(io_err(&path))?;
                self.entries.push(PartEntry { digest, ..entry });
                rows.iter().map(RowDigest::from).collect()
            }
        };
        let bad: Vec<f64> = digests.iter().map(|d| self.of_digest(d)).collect();
        if let Some(w) = stage.weights {
            self.by_status.0 += w.len() as u64;
            for ((d, b), w) in digests.iter().zip(&bad).zip(w) {
                if *b >= 0.0 {
                    *self.by_status.1.entry(d.status).or_default() += w;
                }
            }
        }
        self.failing += bad.iter().filter(|&&b| b >= 0.0).count() as u64;
        let manifest = manifest_of(cx.study, cx.plan, cx.lanes.lanes(), &self.entries, false);
        manifest.write(&cx.plan.manifest_path(cx.folder))?;
        Ok(digests)
    }
}

impl LimitState for EngineLimitState<'_> {
    type Error = RunError;

    fn dim(&self) -> usize {
        self.dim
    }

    fn badness(&mut self, points: &[Vec<f64>], stage: Stage) -> Result<Vec<f64>, RunError> {
        Ok(self.evaluate(points, stage)?.iter().map(|d| self.of_digest(d)).collect())
    }

    /// The slider's two failure modes, flight and stability
    /// ([`crate::rare::badness::modes`]), each on its own scale.
    fn modes(&mut self, points: &[Vec<f64>], stage: Stage) -> Result<Vec<Vec<f64>>, RunError> {
        let fh0 = self.fh0_design_nm;
        let digests = self.evaluate(points, stage)?;
        Ok(digests.iter().map(|d| modes(d.status, d.fhm_max_abs_nm, d.margin_per_s, fh0).to_vec()).collect())
    }
}

/// Run the study's rare-event method over the lane kernel; its summary and
/// the engine state (parts written and kept).
///
/// The estimate is a probability, so it and its interval stay in [0, 1]. A
/// method that met no failing run (or nothing but failing runs) has no
/// spread to put an interval on: it reports the rule of three over its
/// effective samples instead, `[0, 3/n]` (or `[1 - 3/n, 1]`), never a
/// zero-width interval.
pub(super) fn run<'a>(cx: &'a PartsRun<'a>, done: &'a AtomicU64) -> Result<(Summary, EngineLimitState<'a>), RunError> {
    let st = cx.study;
    let e = &st.estimation();
    let mut ls = EngineLimitState::new(cx, done);
    let estimate: Estimate = match e.method {
        Method::Importance => importance::estimate(
            &mut ls,
            &ImportanceSettings {
                budget: st.runs(),
                block: e.level_runs as usize,
                target_rel_ci: e.target_rel_ci,
                seed: st.seed(),
                ..Default::default()
            },
        )?,
        Method::Subset => subset::estimate(
            &mut ls,
            &SubsetSettings {
                n: e.level_runs as usize,
                seed: st.seed(),
                budget: st.runs(),
                target_rel_ci: e.target_rel_ci,
                ..Default::default()
            },
        )?,
        Method::Form => form::estimate(
            &mut ls,
            &FormSettings {
                budget: st.runs(),
                block: e.level_runs as usize,
                target_rel_ci: e.target_rel_ci,
                seed: st.seed(),
                ..Default::default()
            },
        )?,
        Method::Mc | Method::Sobol => unreachable!("plain Monte Carlo and Saltelli's design run through run_parts"),
    };
    let names = st.varied_columns();
    let in_file_units = |u: &[f64]| -> Vec<(String, f64)> { names.iter().cloned().zip(file_values(st, u)).collect() };
    let proposal = estimate
        .proposal
        .iter()
        .map(|(share, centre)| ProposalComponent { share: *share, centre: in_file_units(centre) })
        .collect();
    let failures = failure_description(st, &estimate);
    let (p, ci95) =
        bounded(estimate.probability, estimate.ci95, ls.failing, estimate.evaluations, estimate.effective_samples);
    let summary = Summary {
        study: st.name().to_string(),
        spec_hash: st.hash(),
        runs: estimate.evaluations,
        points: Vec::new(),
        sensitivity: Vec::new(),
        causes: Vec::new(),
        sobol: Default::default(),
        method: e.method,
        failure_probability: p,
        failure_probability_ci95: ci95,
        runs_used: estimate.evaluations,
        stopped_because: estimate.stopped_because,
        estimator: Some(EstimatorSummary {
            cov: estimate.cov,
            effective_samples: estimate.effective_samples,
            equivalent_mc_runs: equivalent_mc_runs(p, estimate.rel_half_width()),
            target_rel_ci: e.target_rel_ci,
            failing_runs: ls.failing,
            levels: estimate.levels,
            proposal,
            by_status: ls.by_status.1.iter().map(|(k, w)| (*k, w / ls.by_status.0.max(1) as f64)).collect(),
            mode_scales: MODE_NAMES.iter().map(|m| m.to_string()).zip(estimate.scales.iter().copied()).collect(),
            level_stats: estimate.level_stats,
            failures,
            form: estimate.form.as_ref().map(form_summary),
            history: estimate.history,
        }),
        warnings: st.result_warnings(),
        correlations: Vec::new(),
    };
    Ok((summary, ls))
}

/// The index of the other randomness (disk, per-bump values, noise) of
/// rare-event run `run_id` at `level`: its own, but run 0's for a FORM
/// search row ([`crate::rare::form::SEARCH_LEVEL`]), so that its finite
/// differences are the inputs' alone. The runs and `trace` both use it.
pub fn draw_index(study: &Study, level: u32, run_id: u64) -> u64 {
    let search = study.estimation().method == Method::Form && level == crate::rare::form::SEARCH_LEVEL;
    if search {
        0
    } else {
        run_id
    }
}

/// The per-run `[vary]` inputs, in file units, of the standard normal point `u`.
fn file_values(st: &Study, u: &[f64]) -> Vec<f64> {
    let per_run = st.vary().iter().filter(|v| !v.key.per_bump());
    st.key_normals(u.to_vec()).into_iter().zip(per_run).map(|(z, v)| v.dist.from_normal(z)).collect()
}

/// FORM's answers as `summary.json` has them.
fn form_summary(f: &crate::rare::form::FormResult) -> FormSummary {
    let g = f.governing;
    FormSummary {
        mode: g.map(|k| MODE_NAMES.get(k).map_or(format!("mode {k}"), |m| m.to_string())),
        beta: g.map(|k| f.modes[k].beta),
        p_form: f.p_form,
        p_sorm: f.p_sorm.is_finite().then_some(f.p_sorm),
        curvatures: f.curvatures.clone(),
        modes: f
            .modes
            .iter()
            .enumerate()
            .map(|(k, m)| FormMode {
                name: MODE_NAMES.get(k).map_or(format!("mode {k}"), |m| m.to_string()),
                beta: m.beta,
                converged: m.converged,
                iterations: m.iterations,
            })
            .collect(),
        evaluations: f.evaluations,
    }
}

/// Where the estimate's failures lie: FORM's design point where it has
/// one, else the failing samples' mean under the true density, in file
/// units, with the importance factors of that point in the keys' standard
/// normal space (`None` without either).
fn failure_description(st: &Study, e: &Estimate) -> Option<FailureDescription> {
    let names = st.varied_columns();
    let design = e.form.as_ref().and_then(|f| f.governing.map(|k| f.modes[k].point.clone()));
    let (basis, at, z) = match design {
        Some(u) => ("design point", file_values(st, &u), st.key_normals(u.clone())),
        None => {
            ("failing mean", e.failure_mean(|u| file_values(st, u))?, e.failure_mean(|u| st.key_normals(u.to_vec()))?)
        }
    };
    Some(FailureDescription {
        basis: basis.into(),
        at: names.iter().cloned().zip(at).collect(),
        importance: names.iter().cloned().zip(importance_factors(&z)).collect(),
        distance: z.iter().map(|x| x * x).sum::<f64>().sqrt(),
    })
}

/// `p` and `ci` of an estimate from `runs` runs, `failing` of which failed,
/// with `effective` effective samples: clamped to [0, 1], and at the
/// extremes the rule of three (a 95 % bound) instead of a zero-width interval.
pub(super) fn bounded(p: f64, ci: [f64; 2], failing: u64, runs: u64, effective: f64) -> (f64, [f64; 2]) {
    let n = if effective.is_finite() && effective >= 1.0 { effective } else { runs.max(1) as f64 };
    let rule_of_three = (3.0 / n).min(1.0);
    if failing == 0 {
        return (0.0, [0.0, rule_of_three]);
    }
    if failing >= runs {
        return (1.0, [1.0 - rule_of_three, 1.0]);
    }
    let clamp = |v: f64| v.clamp(0.0, 1.0);
    (clamp(p), [clamp(ci[0]), clamp(ci[1])])
}

#[cfg(test)]
mod tests {
    use super::bounded;

    #[test]
    fn estimates_at_the_extremes_are_bounds_not_points() {
        assert_eq!(bounded(0.0, [0.0, 0.0], 0, 1000, 1000.0), (0.0, [0.0, 0.003]));
        assert_eq!(bounded(1.0006, [0.992, 1.009], 1000, 1000, 600.0), (1.0, [0.995, 1.0]));
        assert_eq!(bounded(0.2, [0.1, 0.3], 20, 100, 80.0), (0.2, [0.1, 0.3]));
    }
}
