//! What a failure-probability estimate reports beside itself
//! (`summary.json`'s `estimator`): its spread, the rare-event methods'
//! diagnostics, where the failures lie, and the estimate as a line.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::format::significant;
use super::quantiles::nan_if_null;
use crate::stats::Status;

/// What the estimator of `Summary::failure_probability` reports beside it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorSummary {
    /// Estimated coefficient of variation of the estimate.
    #[serde(deserialize_with = "nan_if_null")]
    pub cov: f64,
    /// Effective sample size (plain Monte Carlo: the runs).
    pub effective_samples: f64,
    /// Plain Monte Carlo runs that would give the same relative half-width:
    /// `1.96² (1 - p) / (p h²)`, `h` the achieved relative half-width.
    #[serde(deserialize_with = "nan_if_null")]
    pub equivalent_mc_runs: f64,
    /// The `target_rel_ci` in force, if any.
    pub target_rel_ci: Option<f64>,
    /// Rows that failed (badness ≥ 0).
    pub failing_runs: u64,
    /// Subset simulation's intermediate badness thresholds.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub levels: Vec<f64>,
    /// Importance sampling's proposal: each Gaussian's share and centre,
    /// the centre in the inputs' file units.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub proposal: Vec<ProposalComponent>,
    /// Importance sampling: the estimate split by the status the failing
    /// draws had (`contact`, `unstable`, ...): which failure mode costs what.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub by_status: BTreeMap<Status, f64>,
    /// The failure modes' scales the rare-event methods climbed them on
    /// (`flight`, `stability`; [`crate::rare::ModeScales`]): `levels` are
    /// in these units.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mode_scales: Vec<(String, f64)>,
    /// Subset simulation's diagnostics per level: acceptance rate, the
    /// proposal-spread scale, the chains' correlation γ and how many
    /// chains reach failure.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub level_stats: Vec<crate::rare::subset::LevelStats>,
    /// Where the failures lie: the failing sliders' mean under the true
    /// density, and each input's importance factor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failures: Option<FailureDescription>,
    /// `method = "form"`: the design-point searches, FORM and SORM.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub form: Option<FormSummary>,
    /// The estimate against runs used (plain Monte Carlo with
    /// `target_rel_ci`: after each part; empty without it).
    pub history: Vec<crate::rare::HistoryPoint>,
}

/// One Gaussian of an importance-sampling proposal, in file units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProposalComponent {
    /// Its weight in the mixture.
    pub share: f64,
    /// Its centre: each varied input's value there.
    pub centre: Vec<(String, f64)>,
}

/// FORM's and SORM's answers beside the sampled estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FormSummary {
    /// The governing failure mode (the smallest β), if a search converged.
    pub mode: Option<String>,
    /// Its reliability index β (none without a governing mode).
    pub beta: Option<f64>,
    /// FORM's `Φ(-β)`.
    pub p_form: f64,
    /// Breitung's SORM (none where it does not apply, or where the budget
    /// left no room for the Hessian).
    pub p_sorm: Option<f64>,
    /// The principal curvatures there (1/σ).
    pub curvatures: Vec<f64>,
    /// Each mode's search.
    pub modes: Vec<FormMode>,
    /// Runs the searches and the Hessian used (the rest are the draws).
    pub evaluations: u64,
}

/// One failure mode's design-point search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FormMode {
    /// The mode (`flight`, `stability`).
    pub name: String,
    /// `|u|` where its search ended (its β when converged).
    pub beta: f64,
    /// Whether it converged; a mode that did not has no design point
    /// within `beta_max` σ (or met a run without the mode's value).
    pub converged: bool,
    /// HL-RF iterations.
    pub iterations: usize,
}

impl FormSummary {
    /// "FORM: β 5.15 (stability), P 1.30e-7; SORM 1.02e-7; flight: no design point within 10 σ".
    pub fn sentence(&self) -> String {
        let (Some(mode), Some(beta)) = (&self.mode, self.beta) else {
            return "FORM: no design-point search converged; the estimate samples about N(0, I)".into();
        };
        let mut line = format!("FORM: β {beta:.3} ({mode}), P {}", significant(self.p_form, 3));
        line.push_str(&match self.p_sorm {
            Some(p) => format!("; SORM {}", significant(p, 3)),
            None if self.curvatures.is_empty() => "; no SORM (the budget left no room for its Hessian)".into(),
            None => "; SORM does not apply (a curvature below -1/β)".into(),
        });
        for m in self.modes.iter().filter(|m| !m.converged) {
            line.push_str(&format!("; {}: no design point found (search ended {:.1} σ out)", m.name, m.beta.abs()));
        }
        line
    }
}

/// Where a rare answer's failures lie, in the inputs' file units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailureDescription {
    /// What `at` is: `"failing mean"` (the failing samples' mean under the
    /// true density: importance sampling's weighted by their likelihood
    /// ratios) or `"design point"` (FORM's most likely failing slider).
    pub basis: String,
    /// Each varied input's value there.
    pub at: Vec<(String, f64)>,
    /// Each input's importance factor `α_k²` (summing to 1): its share of
    /// the squared distance to the failures in standard normal space,
    /// from the direction of `at` there ([`crate::rare::importance_factors`]).
    pub importance: Vec<(String, f64)>,
    /// That distance, `|u|` of `at` in standard normal space (at a design
    /// point, the reliability index β).
    pub distance: f64,
}

impl FailureDescription {
    /// "failing mean: k_t_n_per_m 2.64e5, bias_v 0.82; importance factors
    /// k_t_n_per_m 0.56, bias_v 0.44" (inputs with a factor of at least 1 %).
    pub fn sentence(&self) -> String {
        let mut order: Vec<usize> = (0..self.importance.len()).collect();
        order.sort_by(|&a, &b| self.importance[b].1.total_cmp(&self.importance[a].1));
        let major: Vec<usize> = order.into_iter().filter(|&i| self.importance[i].1 >= 0.01).collect();
        let at: Vec<String> = major
            .iter()
            .filter_map(|&i| {
                let (k, _) = &self.importance[i];
                self.at.iter().find(|(n, _)| n == k).map(|(n, v)| format!("{n} {}", significant(*v, 4)))
            })
            .collect();
        let factors: Vec<String> =
            major.iter().map(|&i| format!("{} {:.2}", self.importance[i].0, self.importance[i].1)).collect();
        format!(
            "{} ({:.2} σ out): {}; importance factors {}",
            self.basis,
            self.distance,
            at.join(", "),
            factors.join(", ")
        )
    }
}
