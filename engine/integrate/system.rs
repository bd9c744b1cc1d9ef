//! The combined ODE of one run: plant (docs/model.md §2) in `x[0..6]`, observer
//! (docs/model.md §8) in `x[6..12]` and the law's own state in `x[12]` (the integral
//! or the disturbance estimate; 0 for the paper's law), with the controller
//! evaluated at every stage.

use crate::control::{Controller, DigitalLoop, LoopState};
use crate::disk::{DiskProfile, PadGeometry};
use crate::model::plant::DiskInput;
use crate::model::Plant;

/// States of the combined system: 6 plant, 6 observer, 1 law state.
pub const STATES: usize = 13;

/// Scale of each plant (and observer) state for the linearisations: m, m/s,
/// rad, rad/s of a typical excursion.
pub const STATE_SCALE: [f64; 6] = [1e-9, 1e-4, 1e-6, 1.0, 1e-9, 1e-4];

/// Gap range outside which a run is stopped as diverged (m), docs/model.md §9.
pub const GAP_LIMITS: (f64, f64) = (-100e-9, 1e-6);

/// Everything that defines one run's dynamics.
#[derive(Clone, Debug, PartialEq)]
pub struct RunModel {
    /// The run's own plant.
    pub plant: Plant,
    /// The controller prepared for this run; `None` for the passive slider.
    pub controller: Option<Controller>,
    /// Design gap `FH0ᵈ` (m): FHM and the measurement are taken against it.
    pub fh0_design: f64,
    /// The run's disk surface.
    pub disk: DiskProfile,
    /// Where the pads see the disk.
    pub pads: PadGeometry,
    /// The sampled loop (`[loop]`); `None` for the paper's continuous loop.
    pub digital_loop: Option<DigitalLoop>,
}

/// Side outputs of a right-hand-side evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aux {
    /// Gap (m).
    pub h: f64,
    /// Applied control voltage (V).
    pub v: f64,
    /// Amplifier limit active.
    pub saturated: bool,
    /// Observer error `y - x̂5` (m); NaN open loop.
    pub obs_err: f64,
    /// Short-range force (N).
    pub f_sr: f64,
}

impl RunModel {
    /// States that move: 6 open loop, 12 closed loop, 13 with a law state.
    pub fn states(&self) -> usize {
        match &self.controller {
            None => 6,
            Some(c) => 12 + c.has_state() as usize,
        }
    }

    /// Typical size of state `i` ([`STATE_SCALE`]; the law state's own).
    pub fn state_scale(&self, i: usize) -> f64 {
        match (&self.controller, i) {
            (Some(c), 12) => c.terms.z_scale,
            _ => STATE_SCALE[i % 6],
        }
    }

    /// Disk inputs at time `t` (s).
    #[inline]
    pub fn disk_at(&self, t: f64) -> DiskInput {
        self.disk.input(&self.pads, t)
    }

    /// `dx/dt` of the [`STATES`]-state system at disk input `d`, with measurement noise `noise` (m).
    #[inline(always)]
    pub fn rhs(&self, x: &[f64; STATES], d: &DiskInput, noise: f64) -> ([f64; STATES], Aux) {
        let xp: &[f64; 6] = x[..6].try_into().expect("6 plant states");
        let tip = self.plant.tip(xp, d);
        let mut out = [0.0; STATES];
        let (v, saturated, obs_err) = match &self.controller {
            Some(c) => {
                let q: &[f64; 6] = x[6..12].try_into().expect("6 observer states");
                let y = tip.h - self.fh0_design + noise;
                let co = c.evaluate(q, x[12], y);
                out[6..12].copy_from_slice(&co.q_dot);
                out[12] = co.z_dot;
                (co.v, co.saturated, y - q[4])
            }
            None => (0.0, false, f64::NAN),
        };
        let f_u = self.plant.cantilever.g * v;
        out[..6].copy_from_slice(&self.plant.derivatives(xp, d, &tip, f_u));
        (out, Aux { h: tip.h, v, saturated, obs_err, f_sr: tip.f_sr })
    }

    /// [`Self::rhs`] of a sampled loop ([`DigitalLoop`]): the observer sees the
    /// held sample and the plant and observer the applied voltage of `held`,
    /// both constant over the step.
    #[inline(always)]
    pub fn rhs_held(&self, x: &[f64; STATES], d: &DiskInput, held: &LoopState) -> ([f64; STATES], Aux) {
        let xp: &[f64; 6] = x[..6].try_into().expect("6 plant states");
        let tip = self.plant.tip(xp, d);
        let mut out = [0.0; STATES];
        let c = self.controller.as_ref().expect("a sampled loop is closed");
        let q: &[f64; 6] = x[6..12].try_into().expect("6 observer states");
        let (q_dot, z_dot) = c.observe_held(q, x[12], held.y_held, held.v_applied);
        out[6..12].copy_from_slice(&q_dot);
        out[12] = z_dot;
        let v = held.v_applied;
        let f_u = self.plant.cantilever.g * v;
        out[..6].copy_from_slice(&self.plant.derivatives(xp, d, &tip, f_u));
        let obs_err = held.y_held - q[4];
        (out, Aux { h: tip.h, v, saturated: held.saturated, obs_err, f_sr: tip.f_sr })
    }

    /// Advance the loop state `held` at step `step` from the state `x` at the
    /// step start: sensor, sample and command, delay, amplifier.
    #[inline(always)]
    pub fn advance_loop(&self, held: &mut LoopState, x: &[f64; STATES], d: &DiskInput, noise: f64, step: u64) {
        let (Some(lp), Some(c)) = (&self.digital_loop, &self.controller) else { return };
        let xp: &[f64; 6] = x[..6].try_into().expect("6 plant states");
        let y = self.plant.tip(xp, d).h - self.fh0_design + noise;
        let q: &[f64; 6] = x[6..12].try_into().expect("6 observer states");
        held.advance(lp, step, y, |yh| {
            let co = c.evaluate(q, x[12], yh);
            (co.v, co.saturated)
        });
    }
}
