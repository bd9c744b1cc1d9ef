//! A run's time program (docs/model.md §9, §14): its span and fixed step, how
//! it starts, and how its steps are taken (RK4 at `dt`, or adaptive steps
//! under [`Tolerances`]). Above the system it times, below every method.

use super::start::{fade, faded, Start};
use super::system::{RunModel, STATES};
use crate::model::plant::DiskInput;

/// A run's time program: the fixed step and its counts (docs/model.md §9), and how
/// the run starts (docs/model.md §14).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Numerics {
    /// Step (s).
    pub dt: f64,
    /// Steps to take: `round(duration / dt)`.
    pub steps: usize,
    /// First counted step: `ceil(settle / dt)` (to 1e-9 of a step).
    pub settle_step: usize,
    /// Where the state starts.
    pub start: Start,
    /// The disk's fade-in time `T_f` (s); 0 = present from `t = 0`.
    pub fade_in: f64,
    /// How the steps are taken.
    pub integrator: Integrator,
}

/// How a run is integrated (docs/model.md §9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integrator {
    /// Classical RK4 at the fixed step `dt`; statistics over the step starts.
    Rk4,
    /// Dormand–Prince 5(4) with each lane's own step under these
    /// tolerances; statistics as time integrals of the solution
    /// (`stats/flight.rs`). The run still ends at `steps · dt` and its
    /// statistics start at `settle_step · dt`.
    Adaptive(Tolerances),
}

impl Numerics {
    /// Steps for `duration` and `settle` (s) at `dt` (s), from rest with the
    /// disk present from the start (the paper's time series); see
    /// [`Self::starting`].
    pub fn new(dt: f64, duration: f64, settle: f64) -> Self {
        let steps = (duration / dt).round() as usize;
        let settle_step = (settle / dt - 1e-9).ceil().max(0.0) as usize;
        Numerics { dt, steps, settle_step, start: Start::Rest, fade_in: 0.0, integrator: Integrator::Rk4 }
    }

    /// These settings with the run starting at `start` and the disk fading
    /// in over `fade_in` (s).
    pub fn starting(self, start: Start, fade_in: f64) -> Self {
        Numerics { start, fade_in, ..self }
    }

    /// These settings integrated by `integrator`.
    pub fn integrated_by(self, integrator: Integrator) -> Self {
        Numerics { integrator, ..self }
    }

    /// The fixed step (s), if the steps are fixed: RK4's stability limit
    /// applies to it (docs/model.md §9).
    pub fn fixed_step(&self) -> Option<f64> {
        (self.integrator == Integrator::Rk4).then_some(self.dt)
    }

    /// The end of the run (s): `steps · dt`.
    pub fn end(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// The first counted instant (s): `settle_step · dt`.
    pub fn settle_time(&self) -> f64 {
        self.settle_step as f64 * self.dt
    }

    /// Whether the disk is still fading in at time `t` (s).
    #[inline]
    pub fn fading(&self, t: f64) -> bool {
        t < self.fade_in
    }

    /// The disk input of `model` at time `t` (s), faded in.
    #[inline]
    pub fn disk_at(&self, model: &RunModel, t: f64) -> DiskInput {
        let d = model.disk_at(t);
        if self.fading(t) {
            faded(d, fade(t, self.fade_in))
        } else {
            d
        }
    }
}

/// The voltage's absolute tolerance per metre of the gap's (V/m): 1 mV at
/// the default 0.03 nm (**chosen** by measurement: at 10 mV the
/// Rosenbrock–W runs' `v_rms_v` was off RK4 at 2.5 ns by up to 4 %, at
/// 1 mV by 0.1 %; `benches/README.md`).
pub const VOLTS_PER_GAP_TOLERANCE: f64 = 1e-3 / 0.03e-9;

/// Absolute tolerances per state group (SI): body and tip displacements
/// (m), their rates (m/s), pitch (rad) and its rate (rad/s), and the law's
/// state; the observer copies the plant's. `rtol` applies to every state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance of each of the [`STATES`] states.
    pub atol: [f64; STATES],
    /// Absolute tolerance of the control voltage (V), which the
    /// Rosenbrock–W method's error estimate also holds
    /// ([`super::rosenbrock`]).
    pub atol_v: f64,
}

impl Tolerances {
    /// `rtol` with the gap-group tolerance `gap_m` (m): displacements at
    /// `gap_m`, rates at `gap_m` per µs, pitch at `gap_m` per mm of lever,
    /// the law's state (m·s) at `gap_m` × 1 µs, the voltage at
    /// [`VOLTS_PER_GAP_TOLERANCE`] × `gap_m`.
    pub fn new(rtol: f64, gap_m: f64) -> Self {
        let plant = [gap_m, gap_m * 1e6, gap_m * 1e3, gap_m * 1e9, gap_m, gap_m * 1e6];
        let mut atol = [0.0; STATES];
        atol[..6].copy_from_slice(&plant);
        atol[6..12].copy_from_slice(&plant);
        atol[12] = gap_m * 1e-6;
        Tolerances { rtol, atol, atol_v: gap_m * VOLTS_PER_GAP_TOLERANCE }
    }
}
