//! The adaptive driver of the lane kernel (docs/model.md §9): every lane on
//! its own time `t` and step `h`, stepped by one of two methods
//! ([`Method`]), chosen per run ([`super::lane::StepMethod::of`]): Dormand–Prince
//! 5(4) (`dp54.rs`) or the Rosenbrock–W method ROS34PW2 (`rosenbrock.rs`).
//!
//! Each attempt advances every running lane by its own step; whether a lane
//! accepts is a mask, so the stages run over all lanes without branches.
//! A lane's sequence of attempts depends on its own run only, so its row is
//! the same in any batch, lane width or kernel level. The step of a lane is
//! bounded by
//! - the error estimate, normed by `atol + rtol |x|` per state (PI control,
//!   Hairer & Wanner, *Solving ODEs II*, §IV.2);
//! - the method's bound for the run's modes ([`super::lane::StepMethod::bound`]);
//! - the tones: at most [`MAX_ANGLE`](super::clock::MAX_ANGLE) of phase of the fastest one;
//! - the bumps: [`STEPS_PER_SIGMA`](super::clock::STEPS_PER_SIGMA) steps per width σ while one is in
//!   reach of a pad;
//! - the settling time and the end of the run, on which steps land;
//! - [`MAX_STEP`].
//!
//! The statistics are time integrals over the accepted steps
//! ([`FlightAccumulator`]), watched at every step end; the gap's extremes
//! also at its turning points inside each step, on the cubic Hermite
//! interpolant of its values and rates at the step's ends
//! ([`hermite_turns`]); a trace receives every accepted step's end
//! (numbered by the lane's accepted steps).

use super::clock::{DiskClock, EXACT_EVERY};
use super::disk::DiskSoa;
use super::lane::Lane;
use super::level::{Job, Level};
use super::observe::{self, trace_row};
use super::params::Params;
use super::state::{sound_lanes, Aligned, AuxSoa, LaneMask, State};
use super::step_control::{control, LN_ERR_FLOOR};
use crate::integrate::numerics::Numerics;
use crate::integrate::numerics::Tolerances;
use crate::integrate::start::fade_series;
use crate::integrate::system::STATES;
use crate::integrate::trace::StepObserver;
use crate::math::lanes::{Blend, Lanes};
use crate::model::plant::DiskInput;
use crate::stats::flight::{hermite_turns, FlightAccumulator};
use crate::stats::{RunStats, Sample};

/// The longest step (s).
pub const MAX_STEP: f64 = 1e-6;

/// The first step of every lane (s): the controller grows it by up to
/// [`GROW`](super::step_control::GROW) per accepted step.
const FIRST_STEP: f64 = 1e-9;

/// A step below this (s) that is still rejected stops the lane with status
/// `step_limit` (1/25,000 of RK4's 2.5 ns reference step: the tolerances
/// cannot be met in f64 there).
const SMALLEST_STEP: f64 = 1e-13;

/// The most attempts a run may take per second of simulated time: 100 times
/// the steps of RK4 at its default 10 ns, past which fixed steps would be
/// the cheaper method. A run that needs more stops with status `step_limit`.
const MAX_ATTEMPTS_PER_S: f64 = 1e10;

/// An adaptive method of the lane kernel: its own buffers beside the
/// batch's [`AdaptiveLanes`], and one attempt of every lane.
pub(super) trait Method<const W: usize> {
    /// Right-hand-side evaluations per attempt (with the new state's own,
    /// which starts the next step).
    const EVALUATIONS: u64;
    /// The order `q` of the error estimate's step controller.
    const ORDER: f64;

    /// The method's buffers for a batch.
    fn new() -> Self;

    /// Lane `l` runs `lane` from now on.
    fn set_lane(&mut self, l: usize, lane: &Lane<'_>);

    /// The steps this attempt takes, from the controller's `hs` (s), before
    /// they land on the settling time or the end (the Rosenbrock–W method
    /// takes the rung of its ladder at or below each).
    fn quantise(&mut self, hs: &mut [f64; W]);

    /// One attempt of every lane from `(t, x, f(x))` with steps `hs` (s),
    /// `land` non-NaN where a lane's step lands: the new state in
    /// `xs[1 - cur]`, its derivative in `k0s[1 - cur]` and its side outputs
    /// in `aux`; returns each lane's squared error sum (over the states,
    /// normed by `tol`) and `bad` (NaN for a non-finite new state: `x · 0`
    /// is NaN exactly for ±∞ and NaN).
    #[allow(clippy::too_many_arguments)]
    fn attempt<Lv: Level>(
        &mut self,
        lv: Lv,
        par: &Params<W>,
        num: &Numerics,
        al: &mut AdaptiveLanes<W>,
        hs: &[f64; W],
        land: &[f64; W],
        tol: &Tolerances,
    ) -> ([f64; W], [f64; W]);
}

/// Every state and side output of an adaptive batch that both methods
/// share. The state at the step starts and an attempt's new state take
/// turns in `xs` (`cur` and `1 - cur`), and so do their derivatives in
/// `k0s`, so that accepting a step flips `cur` instead of copying.
pub(super) struct AdaptiveLanes<const W: usize> {
    pub xs: Aligned<[State<W>; 2]>,
    pub k0s: Aligned<[State<W>; 2]>,
    pub cur: usize,
    pub aux: AuxSoa<W>,
    pub d: DiskSoa<W>,
    pub disk: DiskClock<W>,
    /// Each lane's time and proposed step (s), and the log of its last
    /// accepted error (at least [`LN_ERR_FLOOR`]).
    pub t: [f64; W],
    h: [f64; W],
    ln_err_prev: [f64; W],
}

impl<const W: usize> AdaptiveLanes<W> {
    /// The lanes' states at their step starts.
    #[inline(always)]
    fn x(&self) -> &State<W> {
        &self.xs.0[self.cur]
    }
}

/// The disk in `d` weighted by the fade-in at each lane's `t + δ`
/// ([`fade_series`], over all lanes at once).
#[inline(always)]
pub(super) fn fade_in<const W: usize>(d: &mut DiskSoa<W>, num: &Numerics, t: &[f64; W], delta: &[f64; W]) {
    if (0..W).fold(false, |any, l| any | num.fading(t[l] + delta[l])) {
        let inv = 1.0 / num.fade_in;
        // A loop, not `std::array::from_fn`: the closure was not inlined
        // into the level's copy, so its `mul_add`s ran as the baseline's
        // library `fma` calls (a tenth of an AVX-512 run's time).
        let mut r = [1.0; W];
        for l in 0..W {
            let at = t[l] + delta[l];
            let f = fade_series(at * inv);
            if num.fading(at) {
                r[l] = f;
            }
        }
        for a in [&mut d.z_l, &mut d.v_l, &mut d.z_t, &mut d.v_t, &mut d.z_tip, &mut d.v_tip] {
            for l in 0..W {
                a[l] *= r[l];
            }
        }
    }
}

/// The sample the statistics take of lane `l` (the loop is continuous and noiseless).
#[inline(always)]
fn sample<const W: usize>(par: &Params<W>, l: usize, x: &State<W>, aux: &AuxSoa<W>) -> Sample {
    observe::sample::<W, false>(par, l, x, aux, &[0.0; W])
}

/// The adaptive driver as a [`Job`]: lanes `picks` of `lanes`, each taking
/// method `M` ([`kernel`]).
pub(super) struct AdaptiveJob<'l, 'a, const W: usize, O, M> {
    /// The batch's lanes.
    pub lanes: &'l [Lane<'a>],
    /// The lanes this job runs.
    pub picks: &'l [usize],
    /// The time program.
    pub num: &'l Numerics,
    /// The tolerances.
    pub tol: &'l Tolerances,
    /// Who sees the steps.
    pub observer: &'l mut O,
    /// The method.
    pub method: std::marker::PhantomData<M>,
}

impl<const W: usize, O: StepObserver, M: Method<W>> Job for AdaptiveJob<'_, '_, W, O, M> {
    type Output = Vec<RunStats>;

    #[inline(always)]
    fn run<Lv: Level>(self, lv: Lv) -> Vec<RunStats> {
        kernel::<W, O, Lv, M>(lv, self.lanes, self.picks, self.num, self.tol, self.observer)
    }
}

/// Run the lanes `picks` of `lanes` (any number) with method `M` under
/// `tol` to the end of `num`, `W` at a time: a lane whose run ends takes
/// the next run (refill), so that no lane idles while runs wait. `observer`
/// sees every accepted step's end, by the run's index in `lanes`;
/// statistics in the order of `picks`. A run's row depends on that run only (each lane keeps
/// its own time, step, counters and exact-phasor instants), not on the
/// lane or batch it ran in. The loop must be continuous and noiseless
/// (validated: `[study] integrator`).
#[inline(always)]
pub(super) fn kernel<const W: usize, O: StepObserver, Lv: Level, M: Method<W>>(
    lv: Lv,
    lanes: &[Lane<'_>],
    picks: &[usize],
    num: &Numerics,
    tol: &Tolerances,
    observer: &mut O,
) -> Vec<RunStats> {
    let mut run = Driver::<W, M>::begin(lv, lanes, picks, num, observer);
    while let Some(running) = run.running() {
        let (hs, land) = run.steps(&running);
        let take = run.attempt(lv, tol, &running, &hs, &land);
        run.observe(&running, &take, &hs, &land, observer);
        run.refill(lv, observer);
    }
    run.finish()
}

/// The adaptive driver's state between its phases ([`kernel`]): the batch's
/// problem and method, the lanes' state, each lane's run and the rows
/// handed in.
struct Driver<'l, 'a, const W: usize, M> {
    mine: Vec<&'l Lane<'a>>,
    picks: &'l [usize],
    num: &'l Numerics,
    par: Params<W>,
    method: M,
    dp: AdaptiveLanes<W>,
    slots: Slots<W>,
    mask: LaneMask<W>,
    results: Vec<Option<RunStats>>,
    /// The next run of `mine` to load.
    next: usize,
    t_end: f64,
    settle: f64,
    /// Attempts after which a run stops as `step_limit`.
    work_bound: f64,
}

impl<'l, 'a, const W: usize, M: Method<W>> Driver<'l, 'a, W, M> {
    /// Load the first `W` runs (padding lanes hold the last run, never
    /// active) and start them.
    #[inline(always)]
    fn begin<Lv: Level, O: StepObserver>(
        lv: Lv,
        lanes: &'l [Lane<'a>],
        picks: &'l [usize],
        num: &'l Numerics,
        observer: &mut O,
    ) -> Self {
        let n = picks.len();
        let mine: Vec<&Lane<'_>> = picks.iter().map(|&j| &lanes[j]).collect();
        let par = Params::<W>::refilled(&mine);
        debug_assert!(par.digital_loop.is_none(), "the adaptive kernel runs the continuous loop");
        let tones = mine.iter().map(|l| l.model.disk.tones.len()).max().unwrap_or(0);
        let bumps = mine.iter().any(|l| !l.model.disk.bumps.is_empty());
        let dp = AdaptiveLanes {
            xs: Aligned([[[0.0; W]; STATES]; 2]),
            k0s: Aligned([[[0.0; W]; STATES]; 2]),
            cur: 0,
            aux: AuxSoa::zeroed(),
            d: DiskInput::zeroed(),
            disk: DiskClock::new(tones, bumps, MAX_STEP),
            t: [0.0; W],
            h: [FIRST_STEP; W],
            ln_err_prev: [LN_ERR_FLOOR; W],
        };
        let (t_end, settle) = (num.end(), num.settle_time());
        let mut run = Driver {
            mine,
            picks,
            num,
            par,
            method: M::new(),
            dp,
            slots: Slots::<W>::new(),
            mask: LaneMask::<W>::first(0),
            results: vec![None; n],
            next: n.min(W),
            t_end,
            settle,
            work_bound: (t_end * MAX_ATTEMPTS_PER_S).max(1e4),
        };
        for l in 0..W {
            run.load(l, l.min(n - 1));
        }
        prime(lv, &[true; W], num, &run.par, &mut run.dp);
        for l in 0..n.min(W) {
            start(l, settle, &run.par, &mut run.dp, &mut run.slots, &mut run.mask, observer);
        }
        run
    }

    /// The lanes still running, or `None` when none is: the loop stops.
    #[inline(always)]
    fn running(&self) -> Option<[bool; W]> {
        let running: [bool; W] = std::array::from_fn(|l| self.mask.active[l] & (self.dp.t[l] < self.t_end));
        running.iter().any(|&r| r).then_some(running)
    }

    /// This attempt's step per lane, and where it lands exactly (the
    /// settling time or the end; NaN elsewhere and for lanes that do not
    /// run, which take a harmless step that is never accepted). Renews the
    /// phasors of lanes due for an exact evaluation.
    #[inline(always)]
    fn steps(&mut self, running: &[bool; W]) -> ([f64; W], [f64; W]) {
        let (dp, slots) = (&mut self.dp, &mut self.slots);
        let due: [bool; W] = std::array::from_fn(|l| running[l] & (slots.attempts[l] >= EXACT_EVERY));
        if due.iter().any(|&d| d) {
            dp.disk.exact(&dp.t, &due);
        }
        for l in 0..W {
            slots.attempts[l] = if due[l] { 1 } else { slots.attempts[l] + 1 };
        }
        let mut hs: [f64; W] =
            std::array::from_fn(|l| dp.h[l].min(MAX_STEP).min(dp.disk.tone_step[l]).min(slots.cap[l]));
        dp.disk.prepare(&dp.t, &mut hs);
        self.method.quantise(&mut hs);
        let mut land = [f64::NAN; W];
        for l in 0..W {
            let target = if dp.t[l] < self.settle { self.settle } else { self.t_end };
            if dp.t[l] + hs[l] >= target * (1.0 - 1e-12) {
                hs[l] = target - dp.t[l];
                land[l] = target;
            }
            if !running[l] {
                hs[l] = FIRST_STEP;
                land[l] = f64::NAN;
            }
        }
        (hs, land)
    }

    /// Attempt the steps `hs` and decide them: the take masks (all ones =
    /// accepted), the next proposals, and the runs that reached the step
    /// limit.
    #[inline(always)]
    fn attempt<Lv: Level>(
        &mut self,
        lv: Lv,
        tol: &Tolerances,
        running: &[bool; W],
        hs: &[f64; W],
        land: &[f64; W],
    ) -> [u64; W] {
        let (err2, bad) = self.method.attempt(lv, &self.par, self.num, &mut self.dp, hs, land, tol);
        let dp = &mut self.dp;
        let take = control(M::ORDER, &mut dp.h, &mut dp.ln_err_prev, hs, land, running, &err2, &bad);
        let slots = &mut self.slots;
        for l in 0..W {
            if running[l] & (take[l] == 0) {
                slots.rejected[l] += 1;
            }
            let attempts = (slots.accepted[l] + slots.rejected[l]) as f64;
            let over = attempts > self.work_bound || (take[l] == 0 && hs[l] < SMALLEST_STEP);
            if running[l] & over {
                self.mask.active[l] = false;
                slots.limited[l] = true;
            }
        }
        take
    }

    /// The accepted lanes move to their step's end (the last stage: FSAL)
    /// and their statistics, turning points and trace see it. Lanes that no
    /// longer run may move too (nothing reads them again), so that when
    /// every running lane accepts the move is a flip.
    #[inline(always)]
    fn observe<O: StepObserver>(
        &mut self,
        running: &[bool; W],
        take: &[u64; W],
        hs: &[f64; W],
        land: &[f64; W],
        observer: &mut O,
    ) {
        let (dp, slots, par, settle) = (&mut self.dp, &mut self.slots, &self.par, self.settle);
        let moved: [u64; W] = std::array::from_fn(|l| if running[l] { take[l] } else { u64::MAX });
        dp.disk.accept(&moved);
        if !moved.iter().all(|&m| m != 0) {
            let (c, n) = (dp.cur, 1 - dp.cur);
            for i in 0..STATES {
                for l in 0..W {
                    dp.xs.0[n][i][l] = f64::blend(dp.xs.0[n][i][l], dp.xs.0[c][i][l], take[l]);
                    dp.k0s.0[n][i][l] = f64::blend(dp.k0s.0[n][i][l], dp.k0s.0[c][i][l], take[l]);
                }
            }
        }
        dp.cur = 1 - dp.cur;
        let ok = sound_lanes(dp.x(), &dp.aux);
        for l in 0..W {
            if take[l] == 0 {
                continue;
            }
            let t_new = if land[l].is_nan() { dp.t[l] + hs[l] } else { land[l] };
            slots.accepted[l] += 1;
            dp.t[l] = t_new;
            if !ok[l] {
                self.mask.active[l] = false;
                self.mask.stopped_at[l] = t_new;
                continue;
            }
            if O::ACTIVE {
                observer.observe(slots.run[l], slots.accepted[l], &trace_row(par, l, t_new, dp.x(), &dp.aux, &dp.d));
            }
            let s = sample(par, l, dp.x(), &dp.aux);
            slots.stats[l].watch(t_new, hs[l], s.penetration);
            if t_new >= settle {
                slots.stats[l].add(&s, if t_new > settle { hs[l] } else { 0.0 });
            }
            // The gap's turning points inside a counted step, on the cubic
            // through its values and rates at the step's ends.
            let rate = dp.x()[5][l] - dp.d.v_tip[l];
            if t_new - hs[l] >= settle {
                let turns = hermite_turns(slots.gap[l], s.h, hs[l] * slots.gap_rate[l], hs[l] * rate);
                for h in turns {
                    if !h.is_nan() {
                        slots.stats[l].turn(h, h - par.fh0_design[l]);
                    }
                }
            }
            slots.gap[l] = s.h;
            slots.gap_rate[l] = rate;
        }
    }

    /// Lanes whose run has ended hand in its row and take the next run.
    #[inline(always)]
    fn refill<Lv: Level, O: StepObserver>(&mut self, lv: Lv, observer: &mut O) {
        let mut fresh = [false; W];
        for l in 0..W {
            let ended = self.slots.live[l] & !(self.mask.active[l] & (self.dp.t[l] < self.t_end));
            if !ended {
                continue;
            }
            self.results[self.slots.slot[l]] = Some(self.slots.finish(l, &self.par, &self.mask, M::EVALUATIONS));
            self.slots.live[l] = false;
            if self.next < self.mine.len() {
                self.load(l, self.next);
                fresh[l] = true;
                self.next += 1;
            }
        }
        if fresh.iter().any(|&f| f) {
            prime(lv, &fresh, self.num, &self.par, &mut self.dp);
            for l in 0..W {
                if fresh[l] {
                    start(l, self.settle, &self.par, &mut self.dp, &mut self.slots, &mut self.mask, observer);
                }
            }
        }
    }

    /// The rows, in the order of the picks.
    #[inline(always)]
    fn finish(mut self) -> Vec<RunStats> {
        for l in 0..W {
            if self.slots.live[l] {
                self.results[self.slots.slot[l]] = Some(self.slots.finish(l, &self.par, &self.mask, M::EVALUATIONS));
            }
        }
        self.results.into_iter().map(|r| r.expect("every run ran")).collect()
    }

    /// Lane `l` takes run `j` of `mine` (`picks[j]` of the batch) at its
    /// time 0: its problem, disk and state; [`prime`] then gives its
    /// phasors, first derivative and side outputs.
    #[inline(always)]
    fn load(&mut self, l: usize, j: usize) {
        let (lane, dp, slots) = (self.mine[j], &mut self.dp, &mut self.slots);
        self.par.set_lane(l, lane);
        self.method.set_lane(l, lane);
        dp.t[l] = 0.0;
        dp.h[l] = FIRST_STEP;
        dp.ln_err_prev[l] = LN_ERR_FLOOR;
        dp.disk.set_lane(l, (&lane.model.disk, &lane.model.pads), &dp.t);
        for i in 0..STATES {
            dp.xs.0[dp.cur][i][l] = lane.start.x[i];
        }
        slots.run[l] = self.picks[j];
        slots.slot[l] = j;
        slots.attempts[l] = 0;
        slots.accepted[l] = 0;
        slots.rejected[l] = 0;
        slots.limited[l] = false;
        slots.cap[l] = lane.method.bound();
        slots.stats[l] = FlightAccumulator::default();
    }
}

/// What each lane keeps of the run it holds besides the state.
struct Slots<const W: usize> {
    /// The run's index in the batch's lanes (for the observer) and in the
    /// picks (for its row), and whether it still runs or awaits its row.
    run: [usize; W],
    slot: [usize; W],
    live: [bool; W],
    /// Attempts since the last exact phasors, accepted steps (a trace
    /// numbers its rows by them), rejected attempts.
    attempts: [u64; W],
    accepted: [u64; W],
    rejected: [u64; W],
    /// The run was stopped at the work bound ([`SMALLEST_STEP`], [`MAX_ATTEMPTS_PER_S`]).
    limited: [bool; W],
    /// The run's step bound for its method ([`super::lane::StepMethod::bound`], s).
    cap: [f64; W],
    /// The gap (m) and its rate (m/s) at the last step end.
    gap: [f64; W],
    gap_rate: [f64; W],
    stats: [FlightAccumulator; W],
}

impl<const W: usize> Slots<W> {
    fn new() -> Self {
        Slots {
            run: [0; W],
            slot: [0; W],
            live: [false; W],
            attempts: [0; W],
            accepted: [0; W],
            rejected: [0; W],
            limited: [false; W],
            cap: [f64::INFINITY; W],
            gap: [0.0; W],
            gap_rate: [0.0; W],
            stats: [FlightAccumulator::default(); W],
        }
    }

    /// The row of lane `l`'s run.
    fn finish(&self, l: usize, par: &Params<W>, mask: &LaneMask<W>, evaluations: u64) -> RunStats {
        let at = (!mask.stopped_at[l].is_nan()).then_some(mask.stopped_at[l]);
        self.stats[l]
            .finish(par.fh0_design[l], par.closed[l], at)
            .with_adaptive_steps(self.accepted[l], self.rejected[l], evaluations + 1)
            .with_step_limit(self.limited[l])
    }
}

/// The lanes `fresh`, just loaded ([`load`]), at their time 0: exact
/// phasors, and the derivative and side outputs there (evaluated for every
/// lane, kept for `fresh`; the other lanes' side outputs and disk input are
/// not read again before the next attempt writes them).
#[inline(always)]
fn prime<const W: usize, Lv: Level>(
    lv: Lv,
    fresh: &[bool; W],
    num: &Numerics,
    par: &Params<W>,
    dp: &mut AdaptiveLanes<W>,
) {
    dp.disk.exact(&dp.t, fresh);
    let zero = [0.0; W];
    dp.disk.at_start(&mut dp.d);
    fade_in(&mut dp.d, num, &dp.t, &zero);
    let mut k0 = [[0.0; W]; STATES];
    par.rhs(lv, &dp.xs.0[dp.cur], &dp.d, &zero, &mut k0, &mut dp.aux);
    for i in 0..STATES {
        for l in 0..W {
            if fresh[l] {
                dp.k0s.0[dp.cur][i][l] = k0[i][l];
            }
        }
    }
}

/// Lane `l`, just loaded ([`load`]), starts: its first sample, and it runs
/// unless its start is not sound.
#[inline(always)]
fn start<const W: usize, O: StepObserver>(
    l: usize,
    settle: f64,
    par: &Params<W>,
    dp: &mut AdaptiveLanes<W>,
    slots: &mut Slots<W>,
    mask: &mut LaneMask<W>,
    observer: &mut O,
) {
    slots.live[l] = true;
    slots.gap[l] = dp.aux.h[l];
    slots.gap_rate[l] = dp.x()[5][l] - dp.d.v_tip[l];
    slots.stats[l].watch(0.0, 0.0, par.plant.contact.h_contact[l] - dp.aux.h[l]);
    if settle <= 0.0 {
        slots.stats[l].add(&sample(par, l, dp.x(), &dp.aux), 0.0);
    }
    mask.stopped_at[l] = f64::NAN;
    mask.active[l] = sound_lanes(dp.x(), &dp.aux)[l];
    if !mask.active[l] {
        mask.stopped_at[l] = 0.0;
    } else if O::ACTIVE {
        observer.observe(slots.run[l], 0, &trace_row(par, l, 0.0, dp.x(), &dp.aux, &dp.d));
    }
}
