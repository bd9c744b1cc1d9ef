//! The batched kernel: `W` runs advance together in structure-of-arrays lanes
//! (docs/model.md §9 per lane).
//!
//! Every per-lane parameter lives in an `[f64; W]` array (each model struct
//! has its structure-of-arrays form beside its definition,
//! [`crate::math::lanes`]), and so do the state, the stage derivatives and
//! the statistics. The folder keeps problem, state, method and observers
//! apart:
//! - `params.rs`: the batch's problem, transposed, and its right-hand side;
//! - `state.rs`: the state in lanes and which lanes still run (`LaneMask`);
//! - `step.rs`: one RK4 step of every lane;
//! - `adaptive.rs`: the adaptive driver, each lane on its own step, with
//!   one of two methods per run ([`StepMethod`]): `dp54.rs` (Dormand–Prince
//!   5(4)) and `rosenbrock.rs` (the Rosenbrock–W method ROS34PW2), and
//!   `step_control.rs`, their step controller; `clock.rs`: the disk at each
//!   lane's own time;
//! - `observe.rs`: the statistics and the trace rows at each step start;
//! - `level.rs`: the kernel level as a type, the one dispatch (and the only
//!   `unsafe`);
//! - `disk.rs`: the disk by phasor rotation;
//! - here: the lane widths, the public entry points and the driver `kernel`.
//!
//!  Each stage runs one loop over the lanes that
//! evaluates the same scalar physics as the oracle
//! ([`super::oracle::simulate`]) — plant, air bearing, forces, contact,
//! observer, law — with selects instead of branches, so the compiler
//! vectorises it. Open-loop lanes and lanes that have diverged are masked: a
//! frozen lane keeps its state and statistics while its neighbours go on.
//! Nothing is allocated inside the step loop.
//!
//! The disk is evaluated by phasor rotation (one complex multiply per tone and
//! half step, projected onto the three pads, with an exact `sin_cos` every
//! [`RENORM_HALF_STEPS`] half steps), and bumps only near the pads (both in
//! `disk.rs`); this is the one place the kernel differs from the oracle: by
//! about 1e-11 relative at most (a peak-to-peak of nearly equal extremes;
//! tested to 1e-9).

// Lane loops index several SoA arrays by the same lane: that is the layout.
#![allow(clippy::needless_range_loop)]

mod adaptive;
mod clock;
mod disk;
mod dp54;
mod level;
mod observe;
mod params;
mod rosenbrock;
mod state;
mod step;
mod step_control;

use super::isa::Isa;
use super::margin::Margin;
use super::noise::SensorNoise;
use super::rosenbrock::LinearPart;
use super::start::InitialState;
use super::system::{Integrator, Numerics, RunModel};
use super::trace::{NoTrace, StepObserver};
use crate::stats::RunStats;
use level::Level;
use observe::{trace, LaneStats};
use params::Params;
use state::{Aligned, LaneMask};
use step::Rk4Lanes;

/// The lane widths the kernel is compiled for. Results do not depend on the
/// width (tested); only speed does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LaneWidth {
    /// One run at a time.
    W1,
    /// 2 lanes.
    W2,
    /// 4 lanes (one 256-bit vector per value).
    W4,
    /// 8 lanes.
    W8,
    /// 16 lanes.
    W16,
}

impl LaneWidth {
    /// Every width, narrowest first.
    pub const ALL: [LaneWidth; 5] = [LaneWidth::W1, LaneWidth::W2, LaneWidth::W4, LaneWidth::W8, LaneWidth::W16];

    /// Lanes per batch.
    pub const fn lanes(self) -> usize {
        match self {
            LaneWidth::W1 => 1,
            LaneWidth::W2 => 2,
            LaneWidth::W4 => 4,
            LaneWidth::W8 => 8,
            LaneWidth::W16 => 16,
        }
    }

    /// The width of `n` lanes, if the kernel is compiled for it.
    pub fn from_lanes(n: usize) -> Option<Self> {
        LaneWidth::ALL.into_iter().find(|w| w.lanes() == n)
    }
}

impl std::fmt::Display for LaneWidth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.lanes())
    }
}

/// Lane width for runs with `tones` disk tones and (if `bumps`) bumps at
/// kernel level `isa`: the fastest on the measured scenarios
/// (`benches/README.md`). With AVX-512 (x86-64-v4) 8 lanes, one 512-bit
/// vector per value, on both scenarios. With AVX2 and FMA (x86-64-v3) 8
/// lanes for a disk of few tones and no bumps (the right-hand side dominates;
/// 8 and 4 lanes within 5 % of each other) and 4 for many tones or bumps (the
/// disk dominates: on an AVX2-only EPYC, 4 lanes were 3 % faster in the kernel
/// bench on 2 threads and 11 % end to end on the yield-baseline study; a batch
/// of 16 tones needs about 16 KB at 4 lanes and 32 KB, all of Zen 3's L1D, at
/// 8; `benches/README.md`). The baseline (no FMA; a fallback, not measured)
/// takes 4 lanes for one tone and 8 for many tones or bumps. Results do not
/// depend on it.
pub fn preferred_lanes(tones: usize, bumps: bool, isa: Isa) -> LaneWidth {
    let busy_disk = tones >= 4 || bumps;
    match isa {
        Isa::V4 => LaneWidth::W8,
        Isa::V3 if busy_disk => LaneWidth::W4,
        Isa::V3 => LaneWidth::W8,
        _ if busy_disk => LaneWidth::W8,
        _ => LaneWidth::W4,
    }
}

/// [`preferred_lanes`] for runs like `model` at the active kernel level.
pub fn lanes_for(model: &RunModel) -> LaneWidth {
    preferred_lanes(model.disk.tones.len(), !model.disk.bumps.is_empty(), Isa::active())
}

/// Simulate `lanes` (at most `width` of them) as one batch of the kernel
/// compiled for `width`, with `observer` at every step start; statistics in
/// lane order.
pub fn simulate_batch<O: StepObserver>(
    lanes: &mut [Lane<'_>],
    width: LaneWidth,
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    match width {
        LaneWidth::W1 => simulate_lanes_observed::<1, O>(lanes, num, observer),
        LaneWidth::W2 => simulate_lanes_observed::<2, O>(lanes, num, observer),
        LaneWidth::W4 => simulate_lanes_observed::<4, O>(lanes, num, observer),
        LaneWidth::W8 => simulate_lanes_observed::<8, O>(lanes, num, observer),
        LaneWidth::W16 => simulate_lanes_observed::<16, O>(lanes, num, observer),
    }
}

/// Half steps between exact re-evaluations of the disk phasors.
pub const RENORM_HALF_STEPS: u64 = 1024;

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
    /// ([`Numerics::start_of`]).
    pub fn new(model: &'a RunModel, noise: &'a mut SensorNoise, num: &Numerics) -> Self {
        if num.fixed_step().is_some() {
            let method = StepMethod::Explicit { bound: f64::INFINITY };
            return Lane { start: num.start_of(model), model, noise, method };
        }
        let m = crate::integrate::margin(model);
        Lane::with_margin(model, noise, num, &m)
    }

    /// [`Self::new`] with the run's margin `m` already computed.
    pub fn with_margin(model: &'a RunModel, noise: &'a mut SensorNoise, num: &Numerics, m: &Margin) -> Self {
        Lane { start: num.initial_state(model, m), model, noise, method: StepMethod::of(m) }
    }
}

/// Simulate up to `W` runs together; returns their statistics in lane order.
/// Fewer than `W` lanes are padded with masked copies of the last lane.
pub fn simulate_lanes<const W: usize>(lanes: &mut [Lane<'_>], num: &Numerics) -> Vec<RunStats> {
    simulate_lanes_observed::<W, NoTrace>(lanes, num, &mut NoTrace)
}

/// [`simulate_lanes`] with `observer` receiving every step start of every
/// active lane (after the divergence check, as the statistics see it), at the
/// process's kernel level ([`Isa::active`]).
pub fn simulate_lanes_observed<const W: usize, O: StepObserver>(
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    simulate_lanes_at::<W, O>(Isa::active(), lanes, num, observer)
}

/// [`simulate_lanes_observed`] in the kernel copy compiled for `isa`.
///
/// # Panics
/// If this CPU lacks `isa` ([`Isa::supported`]).
pub fn simulate_lanes_at<const W: usize, O: StepObserver>(
    isa: Isa,
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    level::dispatch::<W, O>(isa, lanes, num, observer)
}

/// The driver of [`simulate_lanes_at`]: set up the problem, the method's
/// state and the observers, then step until the end or until no lane runs.
/// Inlined into one function per level (`Lv`), so that it is compiled with
/// that level's features.
#[inline(always)]
fn kernel<const W: usize, O: StepObserver, Lv: Level>(
    lv: Lv,
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    debug_assert!(Lv::ISA.supported());
    let n = lanes.len();
    if let Integrator::Adaptive(tol) = num.integrator {
        assert!(n > 0, "at least one lane");
        // Each method runs its own lanes (a batch's stages are one method's);
        // the rows go back in the lanes' order.
        let (row, dp): (Vec<usize>, Vec<usize>) =
            (0..n).partition(|&i| matches!(lanes[i].method, StepMethod::RosenbrockW { .. }));
        let mut out: Vec<Option<RunStats>> = vec![None; n];
        if !dp.is_empty() {
            let stats = lv.adaptive::<W, O, dp54::Dp54<W>>(lanes, &dp, num, &tol, observer);
            for (i, s) in dp.into_iter().zip(stats) {
                out[i] = Some(s);
            }
        }
        if !row.is_empty() {
            let stats = lv.adaptive::<W, O, rosenbrock::RosenbrockW<W>>(lanes, &row, num, &tol, observer);
            for (i, s) in row.into_iter().zip(stats) {
                out[i] = Some(s);
            }
        }
        return out.into_iter().map(|s| s.expect("every lane ran")).collect();
    }
    assert!(n > 0 && n <= W, "1..={W} lanes, got {n}");
    let mut par = Params::<W>::new(lanes);
    let mut rk = Rk4Lanes::<W>::new(lanes, num);
    let mut mask = LaneMask::<W>::first(n);
    let mut stats = LaneStats::<W>::new();
    let noisy = lanes.iter().any(|l| l.noise.is_active());
    let mut noise = Aligned([0.0; W]);
    for step in 0..=num.steps as u64 {
        let t = step as f64 * num.dt;
        if noisy {
            for l in 0..n {
                noise.0[l] = if mask.active[l] { lanes[l].noise.next_sample() } else { 0.0 };
            }
        }
        rk.begin(lv, &mut par, step, &noise.0);
        let any = mask.stop_unless(|l| rk.sound(l), t);
        if step == num.steps as u64 || !any {
            break;
        }
        stats.watch(step, &par, &rk, &mask);
        if O::ACTIVE {
            trace(observer, n, step, t, &par, &rk, &mask);
        }
        if step >= num.settle_step as u64 {
            stats.add(&par, &rk, &noise.0, &mask);
        }
        rk.finish(lv, &par, num, t, &noise.0, &mask);
    }
    stats.finish(n, num, &par, &mask)
}

#[cfg(test)]
mod tests {
    use super::params::Params;
    use super::state::{Aligned, AuxSoa, State};
    use super::step::DiskSoa;
    use crate::control::{Controller, LoopState};
    use crate::math::lanes::Lanes;
    use crate::model::Plant;
    use crate::stats::StatsAccumulator;

    /// Every array the step reads starts on a cache line (see [`Aligned`]);
    /// a type that lost its `repr(align(64))` fails here (the tones:
    /// `disk::tests::the_tones_are_on_cache_lines`).
    #[test]
    fn every_batch_array_is_on_a_cache_line() {
        fn lines<const W: usize>() -> [usize; 8] {
            use std::mem::align_of;
            [
                align_of::<Params<W>>(),
                align_of::<<Plant as Lanes>::Soa<W>>(),
                align_of::<<Controller as Lanes>::Soa<W>>(),
                align_of::<AuxSoa<W>>(),
                align_of::<DiskSoa<W>>(),
                align_of::<<StatsAccumulator as Lanes>::Soa<W>>(),
                align_of::<Aligned<State<W>>>(),
                align_of::<<LoopState as Lanes>::Soa<W>>(),
            ]
        }
        assert_eq!(lines::<4>(), [64; 8]);
        assert_eq!(lines::<8>(), [64; 8]);
    }
}
