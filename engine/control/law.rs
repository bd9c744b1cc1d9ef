//! The observer (paper Eq. 10) and sliding-mode law (Eq. 12–14) as they run on
//! one run's plant (SPEC §8). The observer is `x̂' = A x̂ + B u + f(x̂) + L e`
//! with `B = [0, r/M, 0, -r l/I_θ, 0, -1/m]` (`r` = 1 for an internal actuator,
//! SPEC §13); the law only involves rows 5 and 6, which `B`'s body rows leave
//! unchanged.

use super::design::ControllerDesign;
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
    /// `B` rows 2 and 4 (the actuator's reaction on the body, SPEC §13):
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
}

impl Controller {
    /// Prepare `design` for a run at bias `run_bias_v` (V) (SPEC §8: the run's own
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
        }
    }

    /// Observer derivative and control voltage for observer state `q` and
    /// measurement `y = h - FH0ᵈ` (m).
    #[inline(always)]
    pub fn evaluate(&self, q: &[f64; 6], y: f64) -> ControlOutput {
        // Fused multiply-adds: one instruction per term with FMA hardware.
        let dot = |r: &[f64; 6]| {
            r[5].mul_add(
                q[5],
                r[4].mul_add(q[4], r[3].mul_add(q[3], r[2].mul_add(q[2], r[1].mul_add(q[1], r[0] * q[0])))),
            )
        };
        let l = &self.l_gain;
        let e = y - q[4];
        let f_act = self.f_act.force(self.fh0 + q[4]);
        let a6q = dot(&self.a_rows[2]);
        let s = q[5] + self.lambda * q[4];
        // Eq. 14 with m·(A row 6)·x̂ = k_c x̂1 + c_c x̂2 - l k_c x̂3 - l c_c x̂4 - (k+k_c) x̂5 - (c+c_c) x̂6.
        // u = m (A₆x̂ + l₆e + λ(x̂₆ + l₅e) + η s) + F_act, as multiply-adds.
        let u = self
            .m
            .mul_add(self.eta.mul_add(s, self.lambda.mul_add(l[4].mul_add(e, q[5]), l[5].mul_add(e, a6q))), f_act);
        let v_raw = -u * self.inv_g;
        // max/min rather than clamp: no panic path, so the lane loop vectorises.
        let v = min(max(v_raw, -self.v_max), self.v_max);
        let u_applied = -self.g * v;
        ControlOutput {
            v,
            saturated: v_raw.abs() >= self.v_max,
            // Rows 2 and 4 carry B u: zero unless the actuator reacts on the body.
            q_dot: [
                q[1] + l[0] * e,
                self.b_z.mul_add(u_applied, dot(&self.a_rows[0]) + l[1] * e),
                q[3] + l[2] * e,
                self.b_theta.mul_add(u_applied, dot(&self.a_rows[1]) + l[3] * e),
                q[5] + l[4] * e,
                a6q + (f_act - u_applied) * self.inv_m + l[5] * e,
            ],
        }
    }
}
