//! The sliding-mode law as coefficients (docs/model.md §8,
//! `engine/control/README.md`): what the design chooses for each
//! [`super::settings::Law`] and the law evaluates, below both.

/// The law as coefficients of one branch-free formula (all zero for the
/// paper's Eq. 14), with `z` the law's own state (`x[12]`), `y` the measured
/// gap error and `e = y - x̂₅`:
///
/// - `s = x̂₆ + λ x̂₅ + k_z z`;
/// - `z' = a_y y + a_e e`;
/// - `x̂₆' = A₆x̂ + (F_act - u)/m + l₆ e + d_in z`;
/// - `u = m (A₆x̂ + l₆e + d_in z + λ(x̂₆ + l₅e) + k_z z' + η s + ρ sat(σ/φ)) + F_act`,
///   with `σ = s + λ e` the surface on the measured gap,
///
/// so that `s' = -η s - ρ sat(σ/φ)` on the observer (`engine/control/README.md`).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LawTerms {
    /// Switching gain ρ (m/s²).
    pub rho: f64,
    /// `1/φ`, φ the boundary-layer width (s/m); 0 without a switching term.
    pub inv_phi: f64,
    /// Weight of `z` in `s` (1/s²): `ω_I λ` for the integral law.
    pub k_z: f64,
    /// `z'` per unit measured error `y` (dimensionless): 1 for the integral law.
    pub a_y: f64,
    /// `z'` per unit innovation `e` (1/s²): the disturbance state's gain `l₇`.
    pub a_e: f64,
    /// Weight of `z` in `x̂₆'`: 1 for the disturbance observer.
    pub d_in: f64,
    /// Scale of `z` for the margin's Jacobian (its unit per O(1) value).
    pub z_scale: f64,
}

crate::lanes!(LawTerms => LawTermsLanes { rho: f64, inv_phi: f64, k_z: f64, a_y: f64, a_e: f64, d_in: f64, z_scale: f64 });

impl LawTerms {
    /// Whether every term that enters the right-hand side is an exact 0, as
    /// for the paper's law (docs/model.md §7): the lane kernel then runs its copy
    /// without them (`TERMS = false` in [`super::Controller::evaluate_as`]).
    /// `z_scale` is not one of them: it only scales the margin's Jacobian
    /// (docs/model.md §12).
    pub fn rhs_terms_zero(&self) -> bool {
        LawTerms { z_scale: 0.0, ..*self } == LawTerms::default()
    }
}
