//! One run as the lane kernel takes it ([`Lane`]): its dynamics, where it
//! starts, its noise, and how an adaptive lane steps ([`StepMethod`], chosen
//! from the run's own linearisation).

use crate::integrate::margin::{start_of, Margin};
use crate::integrate::noise::SensorNoise;
use crate::integrate::numerics::Numerics;
use crate::integrate::rosenbrock::LinearPart;
use crate::integrate::start::InitialState;
use crate::integrate::system::RunModel;

/// How an adaptive lane steps (docs/model.md §9), chosen per run from its
/// linearisation ([`StepMethod::of`]).
// The linear part (2 KB) is held by value: one per run, built outside the
// step, copied into the kernel's buffers once; a box would be an
// allocation per run for nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepMethod {
    /// Dormand–Prince 5(4), its step at most `bound` (s): the pair's stable
    /// step on the run's modes ([`Margin::stable_step`]).
    Explicit {
        /// The step bound (s).
        bound: f64,
    },
    /// The Rosenbrock–W method ROS34PW2 on the run's linear part, its step
    /// at most `bound` (s): the step at which it keeps every lightly damped
    /// mode's decay ([`Margin::fidelity_step`]).
    RosenbrockW {
        /// The step bound (s).
        bound: f64,
        /// The run's linearisation.
        linear: LinearPart,
    },
}

/// The pair's stable step below which a run takes the Rosenbrock–W method
/// (s; **chosen** by measurement, `benches/README.md`): an attempt of it
/// costs about 1.6 of the pair's in the kernel, and its mean step on the
/// corrected physics was 122–126 ns (the bumps, the tones and its error
/// estimate bind before its fidelity bound), so it pays where the pair's
/// mean step is below about 80 ns: at κ 10 (the pair stable to 28 ns) and
/// not at the shipped κ 3 (94 ns, a mean step of 87 ns).
pub const ROSENBROCK_BELOW: f64 = 6e-8;

impl StepMethod {
    /// The method for the run of margin `m`: the Rosenbrock–W method where
    /// the explicit pair's stability (the observer's poles, the
    /// cantilever's mode) holds its step below [`ROSENBROCK_BELOW`] and the
    /// Rosenbrock–W method's fidelity to the run's slow modes allows a
    /// longer one (the corrected physics at κ 10; never the paper's, whose
    /// closed loop has a mode of 0.2 % damping); Dormand–Prince otherwise,
    /// and without a linearisation.
    pub fn of(m: &Margin) -> Self {
        match m.linear {
            Some(linear) if m.stable_step < ROSENBROCK_BELOW && m.fidelity_step > m.stable_step => {
                StepMethod::RosenbrockW { bound: m.fidelity_step, linear }
            }
            _ => StepMethod::Explicit { bound: m.stable_step },
        }
    }

    /// The step bound (s).
    pub fn bound(&self) -> f64 {
        match self {
            StepMethod::Explicit { bound } | StepMethod::RosenbrockW { bound, .. } => *bound,
        }
    }

    /// The linear part of a Rosenbrock–W lane.
    pub fn linear(&self) -> Option<&LinearPart> {
        match self {
            StepMethod::Explicit { .. } => None,
            StepMethod::RosenbrockW { linear, .. } => Some(linear),
        }
    }
}

/// One lane's inputs: its dynamics, where it starts and its noise stream.
pub struct Lane<'a> {
    /// The run's dynamics.
    pub model: &'a RunModel,
    /// Its state at `t = 0` (docs/model.md §14).
    pub start: InitialState,
    /// The run's sensor noise.
    pub noise: &'a mut SensorNoise,
    /// How the adaptive integrator steps this run (unused at fixed steps).
    pub method: StepMethod,
}

impl<'a> Lane<'a> {
    /// Run `model` with noise `noise`, starting where `num` says
    /// ([`start_of`]).
    pub fn new(model: &'a RunModel, noise: &'a mut SensorNoise, num: &Numerics) -> Self {
        if num.fixed_step().is_some() {
            let method = StepMethod::Explicit { bound: f64::INFINITY };
            return Lane { start: start_of(model, num.start), model, noise, method };
        }
        let m = crate::integrate::margin(model);
        Lane::with_margin(model, noise, num, &m)
    }

    /// [`Self::new`] with the run's margin `m` already computed.
    pub fn with_margin(model: &'a RunModel, noise: &'a mut SensorNoise, num: &Numerics, m: &Margin) -> Self {
        Lane { start: m.initial_state(model, num.start), model, noise, method: StepMethod::of(m) }
    }
}
