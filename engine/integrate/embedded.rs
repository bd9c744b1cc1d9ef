//! Embedded Runge–Kutta pairs and a scalar adaptive driver over one run's
//! system (docs/model.md §9), for choosing the pair of the adaptive lane
//! kernel by measurement (`benches/pairs.rs`) and as its test oracle. Each
//! pair gives a solution of order `p` and an embedded one of order `p - 1`
//! whose difference estimates the local error; the step follows Hairer's PI
//! controller (Hairer & Wanner, *Solving ODEs II*, §IV.2) on the error
//! normed by `atol + rtol |x|` per state.

use super::numerics::{Numerics, Tolerances};
use super::start::InitialState;
use super::system::{Aux, RunModel, STATES};
use crate::stats::flight::hermite_turns;

/// An explicit embedded pair with `S` stages: `a` lower triangular, `b` the
/// propagated weights, `e = b - b̂` the error weights, `c` the nodes.
#[derive(Clone, Copy, Debug)]
pub struct Pair<const S: usize> {
    /// Name, as in the literature.
    pub name: &'static str,
    /// Order of the propagated solution.
    pub order: u32,
    /// Stage coefficients (row i uses stages 0..i).
    pub a: [[f64; S]; S],
    /// Weights of the propagated solution.
    pub b: [f64; S],
    /// `b - b̂`: weights of the local error estimate.
    pub e: [f64; S],
    /// Nodes.
    pub c: [f64; S],
    /// First stage of a step is the last of the one before (FSAL).
    pub fsal: bool,
}

impl<const S: usize> Pair<S> {
    /// `|R(z)|²`, the squared amplification of the propagated solution on
    /// `y' = λy` for `z = λh = (re, im)`: `R = 1 + z Σ bᵢ gᵢ`, `gᵢ = 1 + z Σⱼ aᵢⱼ gⱼ`.
    pub fn amplification2(&self, (re, im): (f64, f64)) -> f64 {
        let mul = |(a, b): (f64, f64), (c, d): (f64, f64)| (a * c - b * d, a * d + b * c);
        let mut g = [(0.0, 0.0); S];
        for i in 0..S {
            let sum = g[..i].iter().zip(&self.a[i]).fold((0.0, 0.0), |s, (gj, a)| (s.0 + a * gj.0, s.1 + a * gj.1));
            let zs = mul((re, im), sum);
            g[i] = (1.0 + zs.0, zs.1);
        }
        let sum = g.iter().zip(&self.b).fold((0.0, 0.0), |s, (gi, b)| (s.0 + b * gi.0, s.1 + b * gi.1));
        let r = mul((re, im), sum);
        (1.0 + r.0) * (1.0 + r.0) + r.1 * r.1
    }

    /// The longest step (s) at which the pair damps every decaying mode
    /// `λ = (re, im)` (rad/s) of `modes`: along each `λ`'s ray, the first
    /// `|λh|` where `|R(λh)|` exceeds 1 (a scan in 0.1 of `|λh|` up to 8,
    /// refined by bisection). Growing and neutral modes bound nothing; ∞
    /// without modes.
    pub fn stable_step(&self, modes: &[(f64, f64)]) -> f64 {
        const SCAN: f64 = 0.1;
        let mut h = f64::INFINITY;
        for &(re, im) in modes {
            let r = re.hypot(im);
            if !(re < 0.0) || !r.is_finite() {
                continue;
            }
            let (u, v) = (re / r, im / r);
            let grows = |x: f64| self.amplification2((x * u, x * v)) > 1.0;
            let mut hi = SCAN;
            while hi < 8.0 && !grows(hi) {
                hi += SCAN;
            }
            let mut lo = hi - SCAN;
            for _ in 0..20 {
                let mid = 0.5 * (lo + hi);
                if grows(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            h = h.min(lo / r);
        }
        h
    }
}

/// Bogacki & Shampine, "A 3(2) pair of Runge–Kutta formulas", *Appl. Math.
/// Lett.* 2 (1989) 321–325 (FSAL, 3 new stages per step).
pub const BS32: Pair<4> = Pair {
    name: "Bogacki–Shampine 3(2)",
    order: 3,
    a: [[0.0; 4], [0.5, 0.0, 0.0, 0.0], [0.0, 0.75, 0.0, 0.0], [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0]],
    b: [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    e: [2.0 / 9.0 - 7.0 / 24.0, 1.0 / 3.0 - 0.25, 4.0 / 9.0 - 1.0 / 3.0, -0.125],
    c: [0.0, 0.5, 0.75, 1.0],
    fsal: true,
};

/// Dormand & Prince, "A family of embedded Runge–Kutta formulae", *J. Comput.
/// Appl. Math.* 6 (1980) 19–26 (FSAL, 6 new stages per step).
pub const DP54: Pair<7> = Pair {
    name: "Dormand–Prince 5(4)",
    order: 5,
    a: [
        [0.0; 7],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
    ],
    b: [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0],
    e: [
        35.0 / 384.0 - 5179.0 / 57600.0,
        0.0,
        500.0 / 1113.0 - 7571.0 / 16695.0,
        125.0 / 192.0 - 393.0 / 640.0,
        -2187.0 / 6784.0 + 92097.0 / 339200.0,
        11.0 / 84.0 - 187.0 / 2100.0,
        -1.0 / 40.0,
    ],
    c: [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    fsal: true,
};

/// What an adaptive run did.
#[derive(Clone, Debug, PartialEq)]
pub struct AdaptiveRun {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// The gap (m) at each checkpoint `k · every` (s), from `t = 0`.
    pub gaps: Vec<f64>,
    /// The applied voltage (V) at each checkpoint.
    pub volts: Vec<f64>,
    /// Whether the run left the finite state (it then stops).
    pub diverged: bool,
    /// The statistics of the solution after the settling time.
    pub stats: FlightStats,
}

impl AdaptiveRun {
    /// A run at its start, whose first evaluation gave the side outputs `aux`.
    pub(crate) fn started(aux: &crate::integrate::system::Aux) -> Self {
        AdaptiveRun {
            steps: 0,
            rejected: 0,
            rhs_evaluations: 1,
            gaps: vec![aux.h],
            volts: vec![aux.v],
            diverged: false,
            stats: FlightStats::default(),
        }
    }
}

/// A run's statistics from the continuous solution after `settle`: means
/// and rms as time integrals (the trapezoid rule over the accepted steps),
/// extremes over the step ends (not yet on the interpolant between them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FlightStats {
    /// Mean FHM (nm).
    pub fhm_mean_nm: f64,
    /// FHM standard deviation about its mean (nm), as `RunStats::fhm_rms_nm`.
    pub fhm_rms_nm: f64,
    /// Largest |FHM| (nm).
    pub fhm_max_abs_nm: f64,
    /// Smallest gap (nm).
    pub gap_min_nm: f64,
    /// Mean control voltage (V).
    pub v_mean_v: f64,
    /// Voltage standard deviation about its mean (V).
    pub v_rms_v: f64,
    /// Largest |V| (V).
    pub v_peak_v: f64,
}

/// Time integrals of FHM and voltage and their squares, and the extremes.
#[derive(Clone, Copy, Debug)]
struct Integrals {
    time: f64,
    d: f64,
    d2: f64,
    v: f64,
    v2: f64,
    max_abs_d: f64,
    h_min: f64,
    v_peak: f64,
}

impl Integrals {
    fn new() -> Self {
        Integrals { time: 0.0, d: 0.0, d2: 0.0, v: 0.0, v2: 0.0, max_abs_d: 0.0, h_min: f64::INFINITY, v_peak: 0.0 }
    }

    /// The step from `(d0, v0)` to `(d1, v1)` (FHM in nm, V) of length `h` (s).
    fn add(&mut self, h: f64, (d0, v0): (f64, f64), (d1, v1): (f64, f64), h_nm: f64) {
        let half = 0.5 * h;
        self.time += h;
        self.d += half * (d0 + d1);
        self.d2 += half * (d0 * d0 + d1 * d1);
        self.v += half * (v0 + v1);
        self.v2 += half * (v0 * v0 + v1 * v1);
        self.max_abs_d = self.max_abs_d.max(d1.abs()).max(d0.abs());
        self.h_min = self.h_min.min(h_nm);
        self.v_peak = self.v_peak.max(v1.abs()).max(v0.abs());
    }

    /// A turning point of the gap inside a step: FHM `d` and gap `h_nm` (nm).
    fn turn(&mut self, d: f64, h_nm: f64) {
        self.max_abs_d = self.max_abs_d.max(d.abs());
        self.h_min = self.h_min.min(h_nm);
    }

    fn finish(&self) -> FlightStats {
        let t = self.time.max(f64::MIN_POSITIVE);
        let (md, mv) = (self.d / t, self.v / t);
        FlightStats {
            fhm_mean_nm: md,
            fhm_rms_nm: (self.d2 / t - md * md).max(0.0).sqrt(),
            fhm_max_abs_nm: self.max_abs_d,
            gap_min_nm: self.h_min,
            v_mean_v: mv,
            v_rms_v: (self.v2 / t - mv * mv).max(0.0).sqrt(),
            v_peak_v: self.v_peak,
        }
    }
}

/// What an adaptive oracle records over its accepted steps: the run's
/// statistics after the settling time (time integrals, the gap's turning
/// points inside each counted step, as the lanes take them) and the gap
/// and voltage at every checkpoint `k · every` (s). One record for both
/// oracles ([`simulate`] and [`super::rosenbrock::simulate`]).
pub(crate) struct Recorder {
    settle: f64,
    fh0_design: f64,
    every: f64,
    next_check: f64,
    /// FHM (nm) and voltage (V) at the last step end.
    at: (f64, f64),
    /// The gap (m) and its rate (m/s) at the last step end.
    gap: (f64, f64),
    integrals: Integrals,
}

impl Recorder {
    /// The record of `model` under `num` from state `x` with side outputs `aux` at `t = 0`.
    pub(crate) fn new(model: &RunModel, num: &Numerics, x: &[f64; STATES], aux: &Aux, every: f64) -> Self {
        Recorder {
            settle: num.settle_time(),
            fh0_design: model.fh0_design,
            every,
            next_check: every,
            at: ((aux.h - model.fh0_design) * 1e9, aux.v),
            gap: (aux.h, x[5] - num.disk_at(model, 0.0).v_tip),
            integrals: Integrals::new(),
        }
    }

    /// The next checkpoint (s).
    pub(crate) fn next_check(&self) -> f64 {
        self.next_check
    }

    /// An accepted step of `step` (s) from `t0` to `t` (s), to state `x`
    /// with side outputs `a`, landing on `target` (s) if `lands`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn accept(
        &mut self,
        run: &mut AdaptiveRun,
        (model, num): (&RunModel, &Numerics),
        (t0, t, step): (f64, f64, f64),
        x: &[f64; STATES],
        a: &Aux,
        lands: bool,
        target: f64,
    ) {
        let fhm_nm = |h: f64| (h - self.fh0_design) * 1e9;
        // A step across `settle` counts its part after it.
        let next = (fhm_nm(a.h), a.v);
        if t > self.settle {
            self.integrals.add(t - t0.max(self.settle), self.at, next, a.h * 1e9);
        }
        let rate = x[5] - num.disk_at(model, t).v_tip;
        if t0 >= self.settle {
            for y in hermite_turns(self.gap.0, a.h, step * self.gap.1, step * rate) {
                if !y.is_nan() {
                    self.integrals.turn(fhm_nm(y), y * 1e9);
                }
            }
        }
        self.gap = (a.h, rate);
        self.at = next;
        run.steps += 1;
        if lands && target == self.next_check {
            run.gaps.push(a.h);
            run.volts.push(a.v);
            self.next_check += self.every;
        }
    }

    /// The statistics of the run.
    pub(crate) fn finish(&self) -> FlightStats {
        self.integrals.finish()
    }
}

/// Largest step ratio per step, smallest, and the safety factor (Hairer).
const GROW: f64 = 5.0;
pub(crate) const SHRINK: f64 = 0.2;
const SAFETY: f64 = 0.9;

/// The scalar oracles' step ratio after an attempt of error `err` (the
/// last accepted one `err_prev`) for a method of order `q`: PI control,
/// exponents 0.7/q and 0.4/q (Hairer & Wanner), within [`SHRINK`, `GROW`].
pub(crate) fn step_ratio(err: f64, err_prev: f64, q: f64) -> f64 {
    if err == 0.0 {
        GROW
    } else {
        (SAFETY * err.powf(-0.7 / q) * err_prev.powf(0.4 / q)).clamp(SHRINK, GROW)
    }
}

/// What the scalar oracles' step controller makes of an attempt ([`StepControl::decide`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Not finite at a step below 1e-15 s: the run has diverged.
    Diverged,
    /// Rejected: the next attempt takes the new proposal.
    Retry,
    /// Accepted.
    Accept,
}

/// The scalar oracles' step controller: the proposal `h` (s, from 1 ns),
/// the last accepted error, the method's order and the largest step.
pub(crate) struct StepControl {
    /// The next attempt's proposed step (s).
    pub h: f64,
    err_prev: f64,
    q: f64,
    h_max: f64,
}

impl StepControl {
    /// Starting at 1 ns (at most `h_max`, s) for a method of order `q`.
    pub fn new(q: f64, h_max: f64) -> Self {
        StepControl { h: 1e-9f64.min(h_max), err_prev: 1e-4, q, h_max }
    }

    /// Decide the attempt of `step` (s; `lands` on a checkpoint) with
    /// normed error `err` and a new state that is `finite`, counting a
    /// rejection or the divergence in `run`: a non-finite attempt shrinks
    /// the step by [`SHRINK`]; otherwise PI control ([`step_ratio`]), a
    /// landing step keeping the proposal it cut short.
    pub fn decide(&mut self, run: &mut AdaptiveRun, err: f64, finite: bool, step: f64, lands: bool) -> Verdict {
        if !err.is_finite() || !finite {
            if step < 1e-15 {
                run.diverged = true;
                return Verdict::Diverged;
            }
            self.h = step * SHRINK;
            run.rejected += 1;
            return Verdict::Retry;
        }
        let ratio = step_ratio(err, self.err_prev, self.q);
        if err <= 1.0 {
            self.err_prev = err.max(1e-4);
            self.h = if lands { self.h.max(step) } else { step * ratio }.min(self.h_max);
            Verdict::Accept
        } else {
            run.rejected += 1;
            self.h = (step * ratio.min(1.0)).min(self.h_max);
            Verdict::Retry
        }
    }
}

/// Integrate one run of the continuous loop (no sensor noise) from `start`
/// over `num`'s duration with `pair`, landing a step on every checkpoint
/// `k · every` (s) and recording the gap and voltage there. The step is at
/// most `h_max` (s).
///
/// # Panics
/// If the run has a sampled loop (its sample instants would bound the step;
/// not covered here).
pub fn simulate<const S: usize>(
    model: &RunModel,
    num: &Numerics,
    start: &InitialState,
    pair: &Pair<S>,
    tol: &Tolerances,
    every: f64,
    h_max: f64,
) -> AdaptiveRun {
    assert!(model.digital_loop.is_none(), "the adaptive oracle covers the continuous loop");
    let t_end = num.steps as f64 * num.dt;
    let f = |t: f64, x: &[f64; STATES]| model.rhs(x, &num.disk_at(model, t), 0.0);
    let mut x = start.x;
    let mut t = 0.0f64;
    let (k0, aux) = f(0.0, &x);
    // The side outputs (gap, voltage) of the last stage evaluated.
    let mut last = aux;
    let mut run = AdaptiveRun::started(&aux);
    let mut rec = Recorder::new(model, num, &x, &aux, every);
    let mut k = [[0.0; STATES]; S];
    k[0] = k0;
    let mut ctl = StepControl::new((pair.order - 1) as f64 + 1.0, h_max);
    while t < t_end * (1.0 - 1e-12) {
        let target = rec.next_check().min(t_end);
        let lands = t + ctl.h >= target * (1.0 - 1e-12);
        let step = if lands { target - t } else { ctl.h };
        for s in 1..S {
            let xs: [f64; STATES] =
                std::array::from_fn(|i| (0..s).fold(x[i], |v, j| (step * pair.a[s][j]).mul_add(k[j][i], v)));
            (k[s], last) = f(t + pair.c[s] * step, &xs);
        }
        run.rhs_evaluations += (S - 1) as u64;
        let mut x_new = x;
        let mut err2 = 0.0;
        for i in 0..STATES {
            let (v, e) = k.iter().zip(pair.b.iter().zip(&pair.e)).fold((x[i], 0.0), |(v, e), (kj, (b, be))| {
                ((step * b).mul_add(kj[i], v), (step * be).mul_add(kj[i], e))
            });
            x_new[i] = v;
            let sc = tol.atol[i] + tol.rtol * x[i].abs().max(v.abs());
            err2 += (e / sc) * (e / sc);
        }
        let err = (err2 / STATES as f64).sqrt();
        match ctl.decide(&mut run, err, x_new.iter().all(|v| v.is_finite()), step, lands) {
            Verdict::Diverged => break,
            Verdict::Retry => continue,
            Verdict::Accept => {}
        }
        let t0 = t;
        t += step;
        x = x_new;
        // FSAL: the last stage was evaluated at the new point, so its
        // derivative starts the next step and its side outputs are the
        // statistics'; otherwise one evaluation serves both.
        let a = if pair.fsal {
            k[0] = k[S - 1];
            last
        } else {
            let (k_end, a) = f(t, &x);
            k[0] = k_end;
            run.rhs_evaluations += 1;
            a
        };
        rec.accept(&mut run, (model, num), (t0, t, step), &x, &a, lands, target);
    }
    run.stats = rec.finish();
    run
}

/// What bounds the adaptive pair's step at the nominal run: the stable
/// step of its closed-loop linearisation (docs/model.md §9; `cfp-mc check` prints it), and that of
/// the observer's poles and of the plant's modes alone, so that the one
/// that binds can be named.
pub struct StepBound {
    /// `"the observer's poles"`, `"the plant's modes"` or `"the closed loop"`.
    pub by: &'static str,
    /// The stable step on the observer's poles alone (s).
    pub observer: f64,
    /// The stable step on the plant's open-loop modes alone (s).
    pub plant: f64,
}

impl StepBound {
    /// From the closed loop's stable step `closed` (s), the observer's poles
    /// `(re, im)` (rad/s) and the plant's modes `(f kHz, ζ)`.
    pub fn of(closed: f64, poles: &[(f64, f64)], modes: &[(f64, f64)]) -> Self {
        let observer = DP54.stable_step(poles);
        let plant_ev: Vec<(f64, f64)> = modes
            .iter()
            .map(|&(f, z)| {
                let w = 2.0 * std::f64::consts::PI * f * 1e3;
                (-z * w, w * (1.0 - z * z).max(0.0).sqrt())
            })
            .collect();
        let plant = DP54.stable_step(&plant_ev);
        // The closed loop's modes are near the two sets': the one within
        // 10 % of its bound binds.
        let near = |h: f64| h.is_finite() && (h / closed - 1.0).abs() < 0.1;
        let by = if near(observer) && observer <= plant {
            "the observer's poles"
        } else if near(plant) {
            "the plant's modes"
        } else {
            "the closed loop"
        };
        StepBound { by, observer, plant }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound is named by the set of modes whose own stable step it is.
    #[test]
    fn the_step_bound_names_what_binds() {
        let poles = [(-2.0e7, 6.0e7), (-2.0e7, -6.0e7)];
        let slow_plant = [(100.0, 0.02)];
        let closed = DP54.stable_step(&poles);
        let b = StepBound::of(closed, &poles, &slow_plant);
        assert_eq!(b.by, "the observer's poles");
        assert!(b.observer < b.plant, "{} {}", b.observer, b.plant);
        // A plant mode at 50 MHz binds before slow observer poles.
        let (fast_plant, slow_poles) = ([(5.0e4, 0.02)], [(-1.0e5, 1.0e5)]);
        let plant = StepBound::of(1.0, &slow_poles, &fast_plant).plant;
        assert_eq!(StepBound::of(plant, &slow_poles, &fast_plant).by, "the plant's modes");
        assert_eq!(StepBound::of(plant / 3.0, &slow_poles, &fast_plant).by, "the closed loop");
    }

    /// The quadrature and consistency conditions of a pair: rows of `a` sum
    /// to `c`, `Σ b c^(k-1) = 1/k` up to the pair's order, the embedded
    /// weights `b - e` up to one less, and (a fourth-order condition that
    /// quadrature alone misses) `Σ b_i c_i a_ij c_j = 1/8` from order 4.
    fn conditions<const S: usize>(p: &Pair<S>) {
        for i in 0..S {
            let row: f64 = p.a[i].iter().sum();
            assert!((row - p.c[i]).abs() < 1e-14, "{}: row {i} sums to {row}, c = {}", p.name, p.c[i]);
        }
        let quad = |w: &[f64; S], k: i32| -> f64 { (0..S).map(|i| w[i] * p.c[i].powi(k - 1)).sum() };
        let bhat: [f64; S] = std::array::from_fn(|i| p.b[i] - p.e[i]);
        for k in 1..=p.order as i32 {
            assert!((quad(&p.b, k) - 1.0 / k as f64).abs() < 1e-14, "{}: b fails order {k}", p.name);
        }
        for k in 1..p.order as i32 {
            assert!((quad(&bhat, k) - 1.0 / k as f64).abs() < 1e-14, "{}: b̂ fails order {k}", p.name);
        }
        if p.order >= 4 {
            let s: f64 = (0..S).map(|i| p.b[i] * p.c[i] * (0..S).map(|j| p.a[i][j] * p.c[j]).sum::<f64>()).sum();
            assert!((s - 0.125).abs() < 1e-14, "{}: Σ b c a c = {s}", p.name);
        }
        if p.fsal {
            assert_eq!(p.a[S - 1], p.b, "{}: FSAL needs the last row to be b", p.name);
        }
    }

    /// Dormand–Prince's stability boundary: 3.31 on the negative real axis
    /// (Hairer & Wanner, *Solving ODEs II*, Fig. IV.2.1), RK4's 2.785.
    #[test]
    fn the_stable_step_is_the_stability_boundary() {
        let h = DP54.stable_step(&[(-1e7, 0.0)]);
        assert!((h * 1e7 - 3.307).abs() < 2e-3, "{}", h * 1e7);
        let rk4 = Pair::<4> {
            name: "RK4",
            order: 4,
            a: [[0.0; 4], [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
            b: [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
            e: [0.0; 4],
            c: [0.0, 0.5, 0.5, 1.0],
            fsal: false,
        };
        assert!((rk4.stable_step(&[(-1.0, 0.0)]) - 2.7853).abs() < 1e-3);
        // Growing modes bound nothing; the fastest decaying one binds.
        assert_eq!(DP54.stable_step(&[(1.0, 5.0)]), f64::INFINITY);
        let both = DP54.stable_step(&[(-1e6, 1e6), (-2.45e7, 2.5e7)]);
        assert!(both < 3.4 / 3.5e7 && both > 3.0 / 3.5e7, "{both}");
    }

    #[test]
    fn the_pairs_meet_their_order_conditions() {
        conditions(&BS32);
        conditions(&DP54);
    }

    /// A wrong coefficient is caught.
    #[test]
    #[should_panic(expected = "fails order")]
    fn a_wrong_weight_fails() {
        let mut p = DP54;
        // Still consistent (Σ b = 1, the last row b), but not of order 2.
        p.b[2] += 1e-6;
        p.b[3] -= 1e-6;
        p.a[6] = p.b;
        conditions(&p);
    }
}
