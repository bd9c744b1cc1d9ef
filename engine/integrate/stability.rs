//! The RK4 step-size check of docs/model.md §9: `|λ_max| dt < 2.78` over the fastest
//! eigenvalue of the closed loop (plant + observer + law, linearised at rest by
//! central differences of the real right-hand side) and of the contact penalty.

use super::system::{RunModel, STATES};
use crate::model::linear::eigenvalues;
use crate::model::plant::DiskInput;

/// RK4's stability limit on the negative real axis, `|λ| dt < 2.78` (docs/model.md §9).
pub const RK4_LIMIT: f64 = 2.78;

/// Where the fastest eigenvalue comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FastestSource {
    /// The linearised closed loop (plant, observer, control law) at rest.
    Loop,
    /// The contact penalty oscillator `m s² + c_k s + (k_k + k_c + k(h_c))`.
    Contact,
}

impl std::fmt::Display for FastestSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FastestSource::Loop => "plant/observer loop",
            FastestSource::Contact => "contact penalty",
        })
    }
}

/// Eigenvalue magnitudes that bound the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityReport {
    /// Fastest closed-loop eigenvalue `(re, im)` (rad/s).
    pub loop_fastest: (f64, f64),
    /// Contact eigenvalue `(re, im)` (rad/s).
    pub contact_fastest: (f64, f64),
    /// `|λ_max|` (rad/s).
    pub lambda_max: f64,
    /// Which one is fastest.
    pub source: FastestSource,
}

impl StabilityReport {
    /// Largest stable step `2.78 / |λ_max|` (s).
    pub fn dt_max(&self) -> f64 {
        RK4_LIMIT / self.lambda_max
    }

    /// `|λ_max| dt / 2.78`: below 1 is stable.
    pub fn usage(&self, dt: f64) -> f64 {
        self.lambda_max * dt / RK4_LIMIT
    }
}

/// A step RK4 cannot hold stable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{}",
    if re.is_finite() && im.is_finite() {
        format!(
            "dt = {dt_ns} ns is unstable for RK4: the fastest eigenvalue ({origin}) is \
             {re:.4e}{im:+.4e}j rad/s, |λ|·dt = {product:.3} ≥ {RK4_LIMIT}; use dt_ns < {}",
            significant(*dt_max_ns)
        )
    } else {
        format!(
            "the {origin} has no finite eigenvalues: a parameter is beyond what f64 arithmetic can hold; \
             bring it back to a physical value"
        )
    }
)]
pub struct UnstableDt {
    /// Requested step (ns).
    pub dt_ns: f64,
    /// Real part of the fastest eigenvalue (rad/s).
    pub re: f64,
    /// Imaginary part of the fastest eigenvalue (rad/s).
    pub im: f64,
    /// Where it comes from.
    pub origin: FastestSource,
    /// `|λ| dt`.
    pub product: f64,
    /// Largest stable step (ns).
    pub dt_max_ns: f64,
}

/// `v` with four significant digits, however small (`0.0003421`, not `0.000`).
fn significant(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

/// Eigenvalues bounding the step for `model`.
pub fn analyse(model: &RunModel) -> StabilityReport {
    let n = model.states();
    // Perturbation sizes matched to each state's scale (m, m/s, rad, rad/s).
    let scale: Vec<f64> = (0..n).map(|i| model.state_scale(i)).collect();
    let rest = DiskInput::default();
    let mut jac = vec![0.0; n * n];
    for j in 0..n {
        let delta = 1e-4 * scale[j];
        let mut xp = [0.0; STATES];
        let mut xm = [0.0; STATES];
        xp[j] = delta;
        xm[j] = -delta;
        let (fp, _) = model.rhs(&xp, &rest, 0.0);
        let (fm, _) = model.rhs(&xm, &rest, 0.0);
        for i in 0..n {
            jac[i * n + j] = (fp[i] - fm[i]) / (2.0 * delta);
        }
    }
    // Eigenvalues are similarity-invariant: scale to nm, µs for conditioning.
    let s = |i: usize| 1.0 / scale[i];
    let eig = eigenvalues(n, |i, j| jac[i * n + j] * s(i) / s(j) * 1e-6);
    let loop_fastest = eig
        .into_iter()
        .map(|(re, im)| (re * 1e6, im * 1e6))
        .max_by(|a, b| a.0.hypot(a.1).total_cmp(&b.0.hypot(b.1)))
        .unwrap_or((0.0, 0.0));
    let contact_fastest = contact_eigenvalue(model);
    let (lm, cm) = (loop_fastest.0.hypot(loop_fastest.1), contact_fastest.0.hypot(contact_fastest.1));
    StabilityReport {
        loop_fastest,
        contact_fastest,
        // A NaN eigenvalue (a parameter too large for f64) must fail the
        // check, not be skipped by `max`.
        lambda_max: if lm.is_nan() || cm.is_nan() { f64::NAN } else { lm.max(cm) },
        source: if lm >= cm { FastestSource::Loop } else { FastestSource::Contact },
    }
}

/// The faster eigenvalue `(re, im)` (rad/s) of the contact penalty
/// oscillator `m s² + (c_k + c(h_c)) s + (k_k + k_c + k(h_c))` of `model`'s tip.
pub fn contact_eigenvalue(model: &RunModel) -> (f64, f64) {
    let p = &model.plant;
    let m = p.cantilever.m;
    let k = p.contact.k + p.cantilever.k_c + p.air.stiffness(p.contact.h_contact * 1e9);
    let c = p.contact.c + p.air.damping(p.contact.h_contact * 1e9);
    let re = -c / (2.0 * m);
    let disc = k / m - re * re;
    if disc >= 0.0 {
        (re, disc.sqrt())
    } else {
        (re - (-disc).sqrt(), 0.0)
    }
}

/// Refuse `dt` (s) if RK4 cannot hold `model` stable (docs/model.md §9).
pub fn check_dt(model: &RunModel, dt: f64) -> Result<StabilityReport, UnstableDt> {
    let r = analyse(model);
    let product = r.lambda_max * dt;
    if product < RK4_LIMIT {
        return Ok(r);
    }
    let (re, im) = match r.source {
        FastestSource::Loop => r.loop_fastest,
        FastestSource::Contact => r.contact_fastest,
    };
    Err(UnstableDt { dt_ns: dt * 1e9, re, im, origin: r.source, product, dt_max_ns: r.dt_max() * 1e9 })
}
