//! The observer (paper Eq. 10) and sliding-mode law (Eq. 12–14) as they run on
//! one run's plant (docs/model.md §8). The observer is `x̂' = A x̂ + B u + f(x̂) + L e`
//! with `B = [0, r/M, 0, -r l/I_θ, 0, -1/m]` (`r` = 1 for an internal actuator,
//! docs/model.md §13); the law only involves rows 5 and 6, which `B`'s body rows leave
//! unchanged.

use super::design::ControllerDesign;
use super::terms::LawTerms;
use crate::math::{max, min};
use crate::model::short_range::ShortRangeModel;

/// A designed controller prepared for one run: the observer's sparse A rows, its
/// gains, the law's constants and the force model at the run's bias. SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controller {
    /// Rows 2, 4 and 6 of `A` (the others are pure integrators).
    pub a_rows: [[f64; 6]; 3],
    /// Observer gain `L`.
    pub l_gain: [f64; 6],
    /// `B` rows 2 and 4 (the actuator's reaction on the body, docs/model.md §13):
    /// `r/M` and `-r l/I_θ` of the design plant, 0 for a tip-force actuator.
    pub b_z: f64,
    /// See `b_z`: row 4, `-r l/I_θ` (1/(kg·m)).
    pub b_theta: f64,
    /// Design tip mass `m` (kg).
    pub m: f64,
    /// `1/m` (1/kg).
    pub inv_m: f64,
    /// `1 / gᵈ` (V/N): `V_ctrl = -u/gᵈ`.
    pub inv_g: f64,
    /// Design gain `gᵈ` (N/V).
    pub g: f64,
    /// Design gap `FH0ᵈ` (m).
    pub fh0: f64,
    /// λ (rad/s).
    pub lambda: f64,
    /// η (rad/s).
    pub eta: f64,
    /// Amplifier limit (V), `f64::INFINITY` when there is none.
    pub v_max: f64,
    /// The controller's `F_act` model: design constants at the run's (or assumed) bias.
    pub f_act: ShortRangeModel,
    /// The coefficients that make Eq. 14 one of the laws of [`super::settings::Law`].
    pub terms: LawTerms,
}

crate::lanes!(Controller => ControllerLanes {
    a_rows: [[f64; 6]; 3], l_gain: [f64; 6], b_z: f64, b_theta: f64, m: f64, inv_m: f64, inv_g: f64, g: f64,
    fh0: f64, lambda: f64, eta: f64, v_max: f64, f_act: ShortRangeModel, terms: LawTerms,
});

/// Whether the clipped control voltage `v` (V) is at the amplifier limit
/// `v_max` (V): exactly when the unclipped one has `|v_raw| ≥ v_max`, for a
/// finite `v_raw`. One rule for [`Controller::evaluate`] and the lane kernel's
/// statistics, which see only the clipped voltage.
#[inline(always)]
pub fn at_limit(v: f64, v_max: f64) -> bool {
    v.abs() >= v_max
}

/// What the controller computes at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// Applied (clipped) control voltage `V_ctrl` (V).
    pub v: f64,
    /// Whether the amplifier limit is active.
    pub saturated: bool,
    /// Observer derivative `x̂'`.
    pub q_dot: [f64; 6],
    /// Derivative of the law's state `z'` (0 for stateless laws).
    pub z_dot: f64,
}

impl Controller {
    /// Prepare `design` for a run at bias `run_bias_v` (V) (docs/model.md §8: the run's own
    /// bias unless `assumed_bias_v` is set).
    pub fn new(design: &ControllerDesign, run_bias_v: f64) -> Self {
        let bias = design.settings.assumed_bias_v.unwrap_or(run_bias_v);
        let row = |i: usize| std::array::from_fn(|j| design.a[(i, j)]);
        Controller {
            a_rows: [row(1), row(3), row(5)],
            l_gain: std::array::from_fn(|i| design.l_gain[i]),
            b_z: design.b[1],
            b_theta: design.b[3],
            m: design.m,
            inv_m: 1.0 / design.m,
            inv_g: 1.0 / design.g,
            g: design.g,
            fh0: design.fh0,
            lambda: design.settings.lambda,
            eta: design.settings.eta,
            v_max: design.settings.v_max.unwrap_or(f64::INFINITY),
            f_act: ShortRangeModel::new(&design.forces, bias, design.h_contact),
            terms: design.terms,
        }
    }

    /// Whether the law has a state of its own (`x[12]` moves).
    pub fn has_state(&self) -> bool {
        self.terms.a_y != 0.0 || self.terms.a_e != 0.0
    }

    /// Observer derivative, law-state derivative and control voltage for
    /// observer state `q`, law state `z` ([`LawTerms`]) and measurement
    /// `y = h - FH0ᵈ` (m).
    #[inline(always)]
    pub fn evaluate(&self, q: &[f64; 6], z: f64, y: f64) -> ControlOutput {
        self.evaluate_as::<true>(q, z, y)
    }

    /// [`Self::evaluate`]; `TERMS = false` skips the other laws' terms, for a
    /// batch whose [`LawTerms`] are all zero (the paper's law): the same
    /// numbers, since each skipped term is an exact 0.
    #[inline(always)]
    pub fn evaluate_as<const TERMS: bool>(&self, q: &[f64; 6], z: f64, y: f64) -> ControlOutput {
        let l = &self.l_gain;
        let e = y - q[4];
        let f_act = self.f_act.force(self.fh0 + q[4]);
        let a6q = dot(&self.a_rows[2], q);
        let t = &self.terms;
        let s = if TERMS { self.lambda.mul_add(q[4], q[5]) + t.k_z * z } else { self.lambda.mul_add(q[4], q[5]) };
        let z_dot = if TERMS { t.a_y.mul_add(y, t.a_e * e) } else { 0.0 };
        // The other laws' terms (exactly 0 for the paper's): ρ sat(σ/φ), k_z z', d_in z.
        // The switching surface is σ = s + λe = x̂₆ + λy + k_z z, on the measured
        // gap: on the observer s' = -ηs holds exactly whatever the plant, so
        // s ≡ 0 from x̂(0) = 0 and a switching term in s would never act.
        let sat = min(max(self.lambda.mul_add(e, s) * t.inv_phi, -1.0), 1.0);
        let extra = t.rho.mul_add(sat, t.k_z.mul_add(z_dot, t.d_in * z));
        // Eq. 14 with m·(A row 6)·x̂ = k_c x̂1 + c_c x̂2 - l k_c x̂3 - l c_c x̂4 - (k+k_c) x̂5 - (c+c_c) x̂6.
        // u = m (A₆x̂ + l₆e + λ(x̂₆ + l₅e) + η s + extra) + F_act, as multiply-adds.
        let inner = self.eta.mul_add(s, self.lambda.mul_add(l[4].mul_add(e, q[5]), l[5].mul_add(e, a6q)));
        let u = self.m.mul_add(if TERMS { inner + extra } else { inner }, f_act);
        let v_raw = -u * self.inv_g;
        // max/min rather than clamp: no panic path, so the lane loop vectorises.
        let v = min(max(v_raw, -self.v_max), self.v_max);
        ControlOutput {
            v,
            saturated: at_limit(v, self.v_max),
            q_dot: self.observer_dot::<TERMS>(q, z, e, f_act, a6q, -self.g * v),
            z_dot,
        }
    }

    /// The observer of a sampled loop ([`crate::control::DigitalLoop`]): the
    /// derivative `x̂'`, `z'` for the held measurement `y` (m) and the applied
    /// (held) voltage `v` (V); the voltage itself is computed at the sample
    /// instants by [`Self::evaluate`].
    #[inline(always)]
    pub fn observe_held(&self, q: &[f64; 6], z: f64, y: f64, v: f64) -> ([f64; 6], f64) {
        let e = y - q[4];
        let f_act = self.f_act.force(self.fh0 + q[4]);
        let a6q = dot(&self.a_rows[2], q);
        let z_dot = self.terms.a_y.mul_add(y, self.terms.a_e * e);
        (self.observer_dot::<true>(q, z, e, f_act, a6q, -self.g * v), z_dot)
    }

    /// `x̂'` for innovation `e`, `F_act`, `A₆x̂` and the applied input `u`.
    #[inline(always)]
    fn observer_dot<const TERMS: bool>(&self, q: &[f64; 6], z: f64, e: f64, f_act: f64, a6q: f64, u: f64) -> [f64; 6] {
        let l = &self.l_gain;
        // Rows 2 and 4 carry B u: zero unless the actuator reacts on the body.
        let row6 = l[5].mul_add(e, (f_act - u).mul_add(self.inv_m, a6q));
        [
            l[0].mul_add(e, q[1]),
            self.b_z.mul_add(u, l[1].mul_add(e, dot(&self.a_rows[0], q))),
            l[2].mul_add(e, q[3]),
            self.b_theta.mul_add(u, l[3].mul_add(e, dot(&self.a_rows[1], q))),
            l[4].mul_add(e, q[5]),
            if TERMS { row6 + self.terms.d_in * z } else { row6 },
        ]
    }
}

/// `r · q` as fused multiply-adds (one instruction per term with FMA hardware).
#[inline(always)]
fn dot(r: &[f64; 6], q: &[f64; 6]) -> f64 {
    r[5].mul_add(q[5], r[4].mul_add(q[4], r[3].mul_add(q[3], r[2].mul_add(q[2], r[1].mul_add(q[1], r[0] * q[0])))))
}
