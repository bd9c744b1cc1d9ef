//! How a study spends its runs and when it stops (`[study] method`,
//! `target_rel_ci`).

/// How a study spends its runs (`[study] method`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Plain Monte Carlo: `runs` independent draws per sweep point.
    #[default]
    Mc,
    /// Importance sampling from a cross-entropy mixture proposal fitted to the badness.
    Importance,
    /// Subset simulation (Au & Beck 2001) on the badness.
    Subset,
    /// FORM and SORM at each failure mode's design point, then importance
    /// sampling about the design points (`rare/form.rs`).
    Form,
    /// Saltelli's design for Sobol indices: `runs` base samples, each in
    /// `D + 2` blocks (`study/sobol.rs`).
    Sobol,
}

impl Method {
    /// Every method, as written in study files.
    pub const ALL: [Method; 5] = [Method::Mc, Method::Importance, Method::Subset, Method::Form, Method::Sobol];

    /// The study-file and `summary.json` spelling.
    pub fn name(self) -> &'static str {
        match self {
            Method::Mc => "mc",
            Method::Importance => "importance",
            Method::Subset => "subset",
            Method::Form => "form",
            Method::Sobol => "sobol",
        }
    }
}

/// What estimates a failure probability and when it stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimation {
    /// The method.
    pub method: Method,
    /// Stop once the 95 % half-width is at most this fraction of the
    /// failure-probability estimate (`None`: run the budget).
    pub target_rel_ci: Option<f64>,
    /// Runs per subset level and per importance-sampling batch.
    pub level_runs: u64,
}

impl Default for Estimation {
    fn default() -> Self {
        Estimation { method: Method::Mc, target_rel_ci: None, level_runs: 1000 }
    }
}
