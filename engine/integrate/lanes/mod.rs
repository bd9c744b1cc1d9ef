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
//! - `level.rs`: the kernel level as a type and the one way into code
//!   compiled for it: the drivers are its jobs (and the only `unsafe`);
//! - `disk.rs`: the disk by phasor rotation;
//! - here: the lane widths, the public entry points, the split of a batch
//!   by method and the fixed-step driver `kernel`.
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
mod lane;
mod level;
mod observe;
mod params;
mod rosenbrock;
mod state;
mod step;
mod step_control;
mod sum;

use super::isa::Isa;
use super::numerics::{Integrator, Numerics, Tolerances};
use super::system::RunModel;
use super::trace::{NoTrace, StepObserver};
use crate::stats::RunStats;
use adaptive::{AdaptiveJob, Method};
pub use disk::RENORM_HALF_STEPS;
pub use lane::{Lane, StepMethod, ROSENBROCK_BELOW};
use level::{Job, Level};
use observe::{trace, LaneStats};
use params::Params;
use state::{Aligned, LaneMask};
use std::marker::PhantomData;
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
    let Integrator::Adaptive(tol) = num.integrator else {
        return level::dispatch(isa, Rk4Job::<W, O> { lanes, num, observer });
    };
    let n = lanes.len();
    assert!(n > 0, "at least one lane");
    // Each method runs its own lanes (a batch's stages are one method's);
    // the rows go back in the lanes' order.
    let (row, dp): (Vec<usize>, Vec<usize>) =
        (0..n).partition(|&i| matches!(lanes[i].method, StepMethod::RosenbrockW { .. }));
    let mut out: Vec<Option<RunStats>> = vec![None; n];
    run_adaptive::<W, O, dp54::Dp54<W>>(isa, lanes, &dp, num, &tol, observer, &mut out);
    run_adaptive::<W, O, rosenbrock::RosenbrockW<W>>(isa, lanes, &row, num, &tol, observer, &mut out);
    out.into_iter().map(|s| s.expect("every lane ran")).collect()
}

/// Lanes `picks` of `lanes`, every one taking method `M`, at level `isa`
/// ([`AdaptiveJob`]): their rows into `out` at their places.
fn run_adaptive<const W: usize, O: StepObserver, M: Method<W>>(
    isa: Isa,
    lanes: &[Lane<'_>],
    picks: &[usize],
    num: &Numerics,
    tol: &Tolerances,
    observer: &mut O,
    out: &mut [Option<RunStats>],
) {
    if picks.is_empty() {
        return;
    }
    let job = AdaptiveJob::<W, O, M> { lanes, picks, num, tol, observer, method: PhantomData };
    for (&i, s) in picks.iter().zip(level::dispatch(isa, job)) {
        out[i] = Some(s);
    }
}

/// The fixed-step driver ([`kernel`]) as a [`Job`].
struct Rk4Job<'l, 'a, const W: usize, O> {
    lanes: &'l mut [Lane<'a>],
    num: &'l Numerics,
    observer: &'l mut O,
}

impl<const W: usize, O: StepObserver> Job for Rk4Job<'_, '_, W, O> {
    type Output = Vec<RunStats>;

    #[inline(always)]
    fn run<Lv: Level>(self, lv: Lv) -> Vec<RunStats> {
        kernel::<W, O, Lv>(lv, self.lanes, self.num, self.observer)
    }
}

/// The fixed-step driver of [`simulate_lanes_at`]: set up the problem, the method's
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
        let ok = rk.sound_lanes();
        let any = mask.stop_unless(|l| ok[l], t);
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
    use super::disk::DiskSoa;
    use super::params::Params;
    use super::state::{Aligned, AuxSoa, State};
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
