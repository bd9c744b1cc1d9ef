//! The adaptive method of the lane kernel (docs/model.md §9): Dormand–Prince
//! 5(4) ([`DP54`]) with every lane on its own time `t` and step `h`.
//!
//! Each attempt advances every running lane by its own step; whether a lane
//! accepts is a mask, so the stages run over all lanes without branches.
//! A lane's sequence of attempts depends on its own run only, so its row is
//! the same in any batch, lane width or kernel level. The step of a lane is
//! bounded by
//! - the error estimate, normed by `atol + rtol |x|` per state (PI control,
//!   Hairer & Wanner, *Solving ODEs II*, §IV.2);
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

use super::clock::{hermite, Basis, DiskClock, EXACT_EVERY};
use super::level::Level;
use super::observe::{self, trace_row};
use super::params::Params;
use super::state::{sound, Aligned, AuxSoa, LaneMask, State};
use super::step::DiskSoa;
use super::Lane;
use crate::integrate::embedded::{Tolerances, DP54};
use crate::integrate::start::fade_series;
use crate::integrate::system::{Numerics, STATES};
use crate::integrate::trace::StepObserver;
use crate::math::lanes::{Blend, Lanes};
use crate::model::plant::DiskInput;
use crate::stats::flight::{hermite_turns, FlightAccumulator};
use crate::stats::{RunStats, Sample};

/// The longest step (s).
pub const MAX_STEP: f64 = 1e-6;

/// The fraction of its stable step ([`Lane::stable_step`]) a lane's step
/// keeps to: at the stability boundary of its fastest mode the error
/// estimate, not accuracy, would set the step, and rejections follow.
const STABLE_FRACTION: f64 = 1.0;

/// The first step of every lane (s): the controller grows it by up to
/// [`GROW`] per accepted step.
const FIRST_STEP: f64 = 1e-9;

/// Largest and smallest step ratio per attempt, and the safety factor.
const GROW: f64 = 5.0;
const SHRINK: f64 = 0.2;
const SAFETY: f64 = 0.9;

/// The log of the smallest error the controller remembers (1e-4): a step
/// of nearly no error grows by at most the controller's own factor.
const LN_ERR_FLOOR: f64 = -9.210_340_371_976_182;

/// A step below this (s) that is still rejected stops the lane with status
/// `step_limit` (1/25,000 of RK4's 2.5 ns reference step: the tolerances
/// cannot be met in f64 there).
const SMALLEST_STEP: f64 = 1e-13;

/// The most attempts a run may take per second of simulated time: 100 times
/// the steps of RK4 at its default 10 ns, past which fixed steps would be
/// the cheaper method. A run that needs more stops with status `step_limit`.
const MAX_ATTEMPTS_PER_S: f64 = 1e10;

/// Stages of the pair.
const S: usize = 7;

/// Every state and side output of an adaptive batch. The state at the
/// step starts and an attempt's new state take turns in `xs` (`cur` and
/// `1 - cur`), and so do their derivatives in `k0s` (the pair is FSAL), so
/// that accepting a step flips `cur` instead of copying.
struct DpLanes<const W: usize> {
    xs: Aligned<[State<W>; 2]>,
    k0s: Aligned<[State<W>; 2]>,
    cur: usize,
    /// The derivatives of stages 1–5.
    k: Aligned<[State<W>; S - 2]>,
    stage: Aligned<State<W>>,
    /// The error estimate's sum over stages 0–5, `h Σ e_j k_j`.
    err: Aligned<State<W>>,
    aux: AuxSoa<W>,
    d: DiskSoa<W>,
    disk: DiskClock<W>,
    /// Each lane's time and proposed step (s), and the log of its last
    /// accepted error (at least [`LN_ERR_FLOOR`]).
    t: [f64; W],
    h: [f64; W],
    ln_err_prev: [f64; W],
    /// The interpolation basis at each stage's node (inner stages only).
    basis: [Basis; S],
}

impl<const W: usize> DpLanes<W> {
    /// The lanes' states at their step starts.
    #[inline(always)]
    fn x(&self) -> &State<W> {
        &self.xs.0[self.cur]
    }
}

/// The disk in `d` weighted by the fade-in at each lane's `t + δ`
/// ([`fade_series`], over all lanes at once).
#[inline(always)]
fn fade_in<const W: usize>(d: &mut DiskSoa<W>, num: &Numerics, t: &[f64; W], delta: &[f64; W]) {
    if (0..W).fold(false, |any, l| any | num.fading(t[l] + delta[l])) {
        let inv = 1.0 / num.fade_in;
        let r: [f64; W] = std::array::from_fn(|l| {
            let at = t[l] + delta[l];
            let r = fade_series(at * inv);
            if num.fading(at) {
                r
            } else {
                1.0
            }
        });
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

/// Run `lanes` (any number) with the adaptive method under `tol` to the end
/// of `num`, `W` at a time: a lane whose run ends takes the next run
/// (refill), so that no lane idles while runs wait. `observer` sees every
/// accepted step's end, by the run's index in `lanes`; statistics in the
/// order of `lanes`. A run's row depends on that run only (each lane keeps
/// its own time, step, counters and exact-phasor instants), not on the
/// lane or batch it ran in. The loop must be continuous and noiseless
/// (validated: `[study] integrator`).
#[inline(always)]
pub(super) fn kernel<const W: usize, O: StepObserver, Lv: Level>(
    lv: Lv,
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    tol: &Tolerances,
    observer: &mut O,
) -> Vec<RunStats> {
    let n = lanes.len();
    let mut par = Params::<W>::refilled(lanes);
    debug_assert!(par.digital_loop.is_none(), "the adaptive kernel runs the continuous loop");
    let tones = lanes.iter().map(|l| l.model.disk.tones.len()).max().unwrap_or(0);
    let bumps = lanes.iter().any(|l| !l.model.disk.bumps.is_empty());
    let mut dp = DpLanes {
        xs: Aligned([[[0.0; W]; STATES]; 2]),
        k0s: Aligned([[[0.0; W]; STATES]; 2]),
        cur: 0,
        k: Aligned([[[0.0; W]; STATES]; S - 2]),
        stage: Aligned([[0.0; W]; STATES]),
        err: Aligned([[0.0; W]; STATES]),
        aux: AuxSoa::zeroed(),
        d: DiskInput::zeroed(),
        disk: DiskClock::new(tones, bumps, MAX_STEP),
        t: [0.0; W],
        h: [FIRST_STEP; W],
        ln_err_prev: [LN_ERR_FLOOR; W],
        basis: DP54.c.map(hermite),
    };
    let (t_end, settle) = (num.end(), num.settle_time());
    let work_bound = (t_end * MAX_ATTEMPTS_PER_S).max(1e4);
    let mut slots = Slots::<W>::new();
    let mut mask = LaneMask::<W>::first(0);
    let mut results: Vec<Option<RunStats>> = vec![None; n];
    // Padding lanes (fewer runs than lanes) hold the last run, never active.
    for l in 0..W {
        load(l, l.min(n - 1), lanes, &mut par, &mut dp, &mut slots);
    }
    prime(lv, &[true; W], num, &par, &mut dp);
    let mut next = n.min(W);
    for l in 0..n.min(W) {
        start(l, settle, &par, &mut dp, &mut slots, &mut mask, observer);
    }
    loop {
        let running: [bool; W] = std::array::from_fn(|l| mask.active[l] & (dp.t[l] < t_end));
        if !running.iter().any(|&r| r) {
            break;
        }
        let due: [bool; W] = std::array::from_fn(|l| running[l] & (slots.attempts[l] >= EXACT_EVERY));
        if due.iter().any(|&d| d) {
            dp.disk.exact(&dp.t, &due);
        }
        for l in 0..W {
            slots.attempts[l] = if due[l] { 1 } else { slots.attempts[l] + 1 };
        }
        // This attempt's step per lane, and whether it lands on the settling
        // time or the end.
        let mut hs: [f64; W] =
            std::array::from_fn(|l| dp.h[l].min(MAX_STEP).min(dp.disk.tone_step[l]).min(slots.cap[l]));
        dp.disk.prepare(&dp.t, &mut hs);
        let mut land = [f64::NAN; W];
        for l in 0..W {
            let target = if dp.t[l] < settle { settle } else { t_end };
            if dp.t[l] + hs[l] >= target * (1.0 - 1e-12) {
                hs[l] = target - dp.t[l];
                land[l] = target;
            }
            // Padding and finished lanes take a harmless step that is never accepted.
            if !running[l] {
                hs[l] = FIRST_STEP;
            }
        }
        attempt_step(lv, &par, num, &mut dp, &hs);
        // The error of each lane, normed per state: the last stage's term
        // added to the sum of the others; a non-finite new state makes
        // `bad` NaN (`x · 0` is NaN exactly for ±∞ and NaN).
        let mut err2 = [0.0; W];
        let mut bad = [0.0; W];
        let (x, xn, kn) = (&dp.xs.0[dp.cur], &dp.xs.0[1 - dp.cur], &dp.k0s.0[1 - dp.cur]);
        let coef: [f64; W] = std::array::from_fn(|l| hs[l] * DP54.e[S - 1]);
        for i in 0..STATES {
            for l in 0..W {
                let e = coef[l].mul_add(kn[i][l], dp.err.0[i][l]);
                let sc = tol.atol[i] + tol.rtol * x[i][l].abs().max(xn[i][l].abs());
                err2[l] += (e / sc) * (e / sc);
                bad[l] += xn[i][l] * 0.0;
            }
        }
        let take = control(&mut dp, &hs, &land, &running, &err2, &bad);
        for l in 0..W {
            if running[l] & (take[l] == 0) {
                slots.rejected[l] += 1;
            }
            let attempts = (slots.accepted[l] + slots.rejected[l]) as f64;
            let over = attempts > work_bound || (take[l] == 0 && hs[l] < SMALLEST_STEP);
            if running[l] & over {
                mask.active[l] = false;
                slots.limited[l] = true;
            }
        }
        // The accepted lanes move to their step's end (the last stage: FSAL).
        // Lanes that no longer run may move too (nothing reads them again),
        // so that when every running lane accepts the move is a flip.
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
        for l in 0..W {
            if take[l] == 0 {
                continue;
            }
            let t_new = if land[l].is_nan() { dp.t[l] + hs[l] } else { land[l] };
            slots.accepted[l] += 1;
            dp.t[l] = t_new;
            if !sound(dp.x(), &dp.aux, l) {
                mask.active[l] = false;
                mask.stopped_at[l] = t_new;
                continue;
            }
            if O::ACTIVE {
                observer.observe(slots.run[l], slots.accepted[l], &trace_row(&par, l, t_new, dp.x(), &dp.aux, &dp.d));
            }
            let s = sample(&par, l, dp.x(), &dp.aux);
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
        // Lanes whose run has ended hand in its row and take the next run.
        let mut fresh = [false; W];
        for l in 0..W {
            let ended = slots.live[l] & !(mask.active[l] & (dp.t[l] < t_end));
            if !ended {
                continue;
            }
            results[slots.run[l]] = Some(slots.finish(l, &par, &mask));
            slots.live[l] = false;
            if next < n {
                load(l, next, lanes, &mut par, &mut dp, &mut slots);
                fresh[l] = true;
                next += 1;
            }
        }
        if fresh.iter().any(|&f| f) {
            prime(lv, &fresh, num, &par, &mut dp);
            for l in 0..W {
                if fresh[l] {
                    start(l, settle, &par, &mut dp, &mut slots, &mut mask, observer);
                }
            }
        }
    }
    for l in 0..W {
        if slots.live[l] {
            results[slots.run[l]] = Some(slots.finish(l, &par, &mask));
        }
    }
    results.into_iter().map(|r| r.expect("every run ran")).collect()
}

/// What each lane keeps of the run it holds besides the state.
struct Slots<const W: usize> {
    /// The run's index in the batch's lanes, and whether it still runs or
    /// awaits its row.
    run: [usize; W],
    live: [bool; W],
    /// Attempts since the last exact phasors, accepted steps (a trace
    /// numbers its rows by them), rejected attempts.
    attempts: [u64; W],
    accepted: [u64; W],
    rejected: [u64; W],
    /// The run was stopped at the work bound ([`SMALLEST_STEP`], [`MAX_ATTEMPTS_PER_S`]).
    limited: [bool; W],
    /// The run's step bound ([`STABLE_FRACTION`] of its stable step, s).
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
    fn finish(&self, l: usize, par: &Params<W>, mask: &LaneMask<W>) -> RunStats {
        let at = (!mask.stopped_at[l].is_nan()).then_some(mask.stopped_at[l]);
        self.stats[l]
            .finish(par.fh0_design[l], par.closed[l], at)
            .with_adaptive_steps(self.accepted[l], self.rejected[l], S as u64)
            .with_step_limit(self.limited[l])
    }
}

/// Lane `l` takes run `j` of `lanes` at its time 0: its problem, disk and
/// state; [`prime`] then gives its phasors, first derivative and side
/// outputs.
#[inline(always)]
fn load<const W: usize>(
    l: usize,
    j: usize,
    lanes: &[Lane<'_>],
    par: &mut Params<W>,
    dp: &mut DpLanes<W>,
    slots: &mut Slots<W>,
) {
    let lane = &lanes[j];
    par.set_lane(l, lane);
    dp.t[l] = 0.0;
    dp.h[l] = FIRST_STEP;
    dp.ln_err_prev[l] = LN_ERR_FLOOR;
    dp.disk.set_lane(l, (&lane.model.disk, &lane.model.pads), &dp.t);
    for i in 0..STATES {
        dp.xs.0[dp.cur][i][l] = lane.start.x[i];
    }
    slots.run[l] = j;
    slots.attempts[l] = 0;
    slots.accepted[l] = 0;
    slots.rejected[l] = 0;
    slots.limited[l] = false;
    slots.cap[l] = STABLE_FRACTION * lane.stable_step;
    slots.stats[l] = FlightAccumulator::default();
}

/// The lanes `fresh`, just loaded ([`load`]), at their time 0: exact
/// phasors, and the derivative and side outputs there (evaluated for every
/// lane, kept for `fresh`; the other lanes' side outputs and disk input are
/// not read again before the next attempt writes them).
#[inline(always)]
fn prime<const W: usize, Lv: Level>(lv: Lv, fresh: &[bool; W], num: &Numerics, par: &Params<W>, dp: &mut DpLanes<W>) {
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
    dp: &mut DpLanes<W>,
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
    mask.active[l] = sound(dp.x(), &dp.aux, l);
    if !mask.active[l] {
        mask.stopped_at[l] = 0.0;
    } else if O::ACTIVE {
        observer.observe(slots.run[l], 0, &trace_row(par, l, 0.0, dp.x(), &dp.aux, &dp.d));
    }
}

/// The step controller of every lane at once, branch-free: whether each
/// running lane accepts (all bits set) and its next step in `dp.h`, from the
/// squared error sums `err2` (over [`STATES`]) and `bad` (NaN for a
/// non-finite new state). PI control, `err^(-0.7/q) prev^(0.4/q)` with the
/// safety factor, clamped to [`SHRINK`], [`GROW`]; a lane that lands keeps
/// its proposed step; a rejected one shrinks (at least to `SHRINK` for a
/// non-finite state).
#[inline(always)]
fn control<const W: usize>(
    dp: &mut DpLanes<W>,
    hs: &[f64; W],
    land: &[f64; W],
    running: &[bool; W],
    err2: &[f64; W],
    bad: &[f64; W],
) -> [u64; W] {
    let q = DP54.order as f64;
    let mut take = [0u64; W];
    for l in 0..W {
        let err = (err2[l] * (1.0 / STATES as f64)).sqrt();
        // NaN-safe: `finite` is false for a NaN or infinite error or state.
        let finite = (err < f64::INFINITY) & (bad[l] == 0.0);
        let ok = running[l] & finite & (err <= 1.0);
        let ln_err = rough_ln(crate::math::max(err, 1e-300));
        let pi = SAFETY * rough_exp((-0.7 / q) * ln_err + (0.4 / q) * dp.ln_err_prev[l]);
        let pi = crate::math::min(crate::math::max(pi, SHRINK), GROW);
        let ratio = if finite {
            if err == 0.0 {
                GROW
            } else {
                pi
            }
        } else {
            SHRINK
        };
        let grown = if land[l].is_nan() { hs[l] * ratio } else { dp.h[l].max(hs[l]) };
        let shrunk = hs[l] * crate::math::min(ratio, 1.0);
        dp.h[l] = if running[l] {
            if ok {
                grown
            } else {
                shrunk
            }
        } else {
            dp.h[l]
        };
        dp.ln_err_prev[l] = if ok { crate::math::max(ln_err, LN_ERR_FLOOR) } else { dp.ln_err_prev[l] };
        take[l] = if ok { u64::MAX } else { 0 };
    }
    take
}

/// Stages 1–6 of one attempt from every lane's `(t, x, k₀)` with steps
/// `hs`: the last stage's state (the new solution) is left in
/// `xs[1 - cur]`, its derivative in `k0s[1 - cur]`, its side outputs in
/// `aux`, and the error estimate's sum over the other stages in `err`.
#[inline(always)]
fn attempt_step<const W: usize, Lv: Level>(
    lv: Lv,
    par: &Params<W>,
    num: &Numerics,
    dp: &mut DpLanes<W>,
    hs: &[f64; W],
) {
    let zero = [0.0; W];
    // The step's end first: the stages inside interpolate towards it.
    let mut end = dp.d;
    dp.disk.at_end(&dp.t, hs, &mut end);
    fade_in(&mut end, num, &dp.t, hs);
    let (c, n) = (dp.cur, 1 - dp.cur);
    for s in 1..S - 1 {
        {
            let (x, k0, k, stage) = (&dp.xs.0[c], &dp.k0s.0[c], &dp.k.0, &mut dp.stage.0);
            match s {
                1 => combine::<W, 1>(x, k0, k, DP54.a[1], hs, stage),
                2 => combine::<W, 2>(x, k0, k, DP54.a[2], hs, stage),
                3 => combine::<W, 3>(x, k0, k, DP54.a[3], hs, stage),
                4 => combine::<W, 4>(x, k0, k, DP54.a[4], hs, stage),
                _ => combine::<W, 5>(x, k0, k, DP54.a[5], hs, stage),
            }
        }
        // The stages inside the step between its ends; the last two at the
        // end (c = 1).
        if s < S - 2 {
            let delta: [f64; W] = std::array::from_fn(|l| DP54.c[s] * hs[l]);
            dp.disk.between(&dp.basis[s], &mut dp.d);
            fade_in(&mut dp.d, num, &dp.t, &delta);
        } else {
            dp.d = end;
        }
        par.rhs(lv, &dp.stage.0, &dp.d, &zero, &mut dp.k.0[s - 1], &mut dp.aux);
    }
    {
        let [x0, x1] = &mut dp.xs.0;
        let (x, xn) = if c == 0 { (&*x0, x1) } else { (&*x1, x0) };
        last_combine(x, &dp.k0s.0[c], &dp.k.0, hs, xn, &mut dp.err.0);
    }
    let [k00, k01] = &mut dp.k0s.0;
    let kn = if n == 0 { k00 } else { k01 };
    par.rhs(lv, &dp.xs.0[n], &dp.d, &zero, kn, &mut dp.aux);
}

/// `ln x` to about 1e-8 absolute for a positive, normal, finite `x`,
/// branch-free, for the step controller (see [`rough_exp`]): `x = 2^e m`,
/// `m ∈ [1, 2)`, `ln m = 2 atanh u`, `u = (m - 1)/(m + 1) ≤ ⅓`, by its
/// series to `u¹³` (the first omitted term is below 1e-8 at `u = ⅓`).
#[inline(always)]
fn rough_ln(x: f64) -> f64 {
    const TWO52: f64 = 4_503_599_627_370_496.0;
    let bits = x.to_bits();
    // The biased exponent as a float: the bits of 2^52 + e_biased.
    let e = f64::from_bits((bits >> 52) | TWO52.to_bits()) - (TWO52 + 1023.0);
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 1f64.to_bits());
    let u = (m - 1.0) / (m + 1.0);
    let u2 = u * u;
    let p = (1.0 / 13.0f64).mul_add(u2, 1.0 / 11.0).mul_add(u2, 1.0 / 9.0).mul_add(u2, 1.0 / 7.0);
    let p = p.mul_add(u2, 1.0 / 5.0).mul_add(u2, 1.0 / 3.0).mul_add(u2, 1.0);
    e.mul_add(std::f64::consts::LN_2, 2.0 * u * p)
}

/// `e^y` to about 1e-7 relative for `|y| ≤ 700`, branch-free: the step
/// controller's ratio needs no more (it is clamped to [0.2, 5] and
/// multiplied by a safety factor), and it must be cheap for every lane and
/// attempt. `y log₂e = n + f`, `|f| ≤ ½`, `2^f` by its Taylor series to
/// `f⁷`, `2^n` in the exponent bits.
#[inline(always)]
fn rough_exp(y: f64) -> f64 {
    let z = crate::math::min(crate::math::max(y * std::f64::consts::LOG2_E, -1000.0), 1000.0);
    let n = z.round_ties_even();
    let f = (z - n) * std::f64::consts::LN_2;
    let mut p: f64 = 1.0 / 5040.0;
    for c in [1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p.mul_add(f, c);
    }
    // 2^n from the bits of 2^52 + n + 1023, whose low 11 bits are n + 1023
    // (in [23, 2023]): a shift, where `n as i64` has no AVX2 instruction.
    p * f64::from_bits((n + (1023.0 + 4_503_599_627_370_496.0)).to_bits() << 52)
}

/// Stage derivative `j` of an attempt: `k₀` or stage `j`'s.
#[inline(always)]
fn stage_k<'a, const W: usize>(k0: &'a State<W>, k: &'a [State<W>; S - 2], j: usize) -> &'a State<W> {
    if j == 0 {
        k0
    } else {
        &k[j - 1]
    }
}

/// `out = x + h Σ_{j<J} a_j k_j` per lane, in one pass over the state
/// (each stage derivative read once; the pair's zero coefficients skipped).
#[inline(always)]
fn combine<const W: usize, const J: usize>(
    x: &State<W>,
    k0: &State<W>,
    k: &[State<W>; S - 2],
    a: [f64; S],
    hs: &[f64; W],
    out: &mut State<W>,
) {
    let coef: [[f64; W]; J] = std::array::from_fn(|j| std::array::from_fn(|l| hs[l] * a[j]));
    for i in 0..STATES {
        for l in 0..W {
            let mut v = x[i][l];
            for j in 0..J {
                if a[j] != 0.0 {
                    v = coef[j][l].mul_add(stage_k(k0, k, j)[i][l], v);
                }
            }
            out[i][l] = v;
        }
    }
}

/// The last stage's state `out = x + h Σ_{j<6} b_j k_j` and, in the same
/// pass, the error estimate's sum over those stages `err = h Σ_{j<6} e_j k_j`
/// (the last stage's term is added once its derivative is known).
#[inline(always)]
fn last_combine<const W: usize>(
    x: &State<W>,
    k0: &State<W>,
    k: &[State<W>; S - 2],
    hs: &[f64; W],
    out: &mut State<W>,
    err: &mut State<W>,
) {
    let (a, e) = (DP54.a[S - 1], DP54.e);
    let coef: [[f64; W]; S - 1] = std::array::from_fn(|j| std::array::from_fn(|l| hs[l] * a[j]));
    let ecoef: [[f64; W]; S - 1] = std::array::from_fn(|j| std::array::from_fn(|l| hs[l] * e[j]));
    for i in 0..STATES {
        for l in 0..W {
            let (mut v, mut r) = (x[i][l], 0.0);
            for j in 0..S - 1 {
                let kj = stage_k(k0, k, j)[i][l];
                if a[j] != 0.0 {
                    v = coef[j][l].mul_add(kj, v);
                }
                if e[j] != 0.0 {
                    r = ecoef[j][l].mul_add(kj, r);
                }
            }
            out[i][l] = v;
            err[i][l] = r;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_floor_is_the_log_of_1e_4() {
        assert!((LN_ERR_FLOOR - 1e-4f64.ln()).abs() < 1e-15);
    }

    #[test]
    fn the_rough_logarithm_is_within_2e_7() {
        for i in -3000..=3000 {
            let x = 10f64.powf(i as f64 * 0.1);
            assert!((rough_ln(x) - x.ln()).abs() < 2e-7, "{x}: {} against {}", rough_ln(x), x.ln());
        }
    }

    #[test]
    fn the_rough_exponential_is_within_1e_7() {
        for i in -300..=300 {
            let y = i as f64 * 0.05;
            assert!((rough_exp(y) / y.exp() - 1.0).abs() < 1e-7, "{y}");
        }
    }
}
