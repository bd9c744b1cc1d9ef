//! The linear stability margin of a run (docs/model.md §12): the closed-loop right-hand
//! side (plant + observer + law: 12 states, 13 with the law's own state; open
//! loop the 6 plant states) is
//! linearised about the run's own equilibrium, with the disk flat and the
//! contact penalty inactive, and its eigenvalues (`model::linear::eigenvalues`) give
//! `margin = -max Re λ`. Unlike a run's statistics, the margin does not depend
//! on how long the run is: a slider whose least-damped mode grows at
//! 1.5·10³ s⁻¹ "passes" a 1 ms run and fails a few ms later.
//!
//! The same eigenvalues give the run's own RK4 step check (docs/model.md §9): the
//! fastest of them, and of the contact penalty oscillator, against
//! `|λ|·dt < 2.78`.
//!
//! The equilibrium is found by Newton's method on the right-hand side from the
//! zero state, and from the design gap when that does not converge; the
//! Jacobian is taken by central differences of the real right-hand side (the
//! same code the runs integrate), in scaled units (nm, µs) for conditioning.
//! The amplifier limit is not part of the linearisation: the equilibrium is
//! the flying one of the unclipped law, and a run whose equilibrium voltage
//! lies beyond the limit has no equilibrium it can hold. The same
//! equilibrium is where a run starts ([`super::start`]).

use nalgebra::{DMatrix, DVector};

use super::embedded::DP54;
use super::rk4::rk4_combine;
use super::rosenbrock::{LinearPart, ROS34PW2};
use super::stability::{contact_eigenvalue, RK4_LIMIT};
use super::start::{InitialState, Start};
use super::system::{RunModel, STATES};
use crate::control::{DigitalLoop, LoopState, MAX_DELAY};
use crate::model::linear::eigenvalues;
use crate::model::plant::DiskInput;
use crate::stats::Stability;

/// Newton iterations at most.
const NEWTON_STEPS: usize = 30;

/// The least-stable eigenvalue of a run's linearisation and what it means.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margin {
    /// `-max Re λ` (1/s): positive = linearly stable; NaN without an equilibrium.
    pub margin_per_s: f64,
    /// `|Im λ| / 2π` of that eigenvalue (kHz).
    pub critical_mode_khz: f64,
    /// `-Re λ / |λ|` of that eigenvalue.
    pub critical_zeta: f64,
    /// The fastest `|λ|` (rad/s) of the linearisation and the contact penalty,
    /// for the run's own RK4 step check.
    pub lambda_max: f64,
    /// The longest step (s) at which the adaptive integrator's pair damps
    /// every decaying mode of the linearisation (contact penalty off,
    /// [`super::embedded::Pair::stable_step`]); ∞ without an equilibrium.
    pub stable_step: f64,
    /// The longest step (s) at which the Rosenbrock–W method keeps every
    /// lightly damped mode's decay ([`super::rosenbrock::WMethod::fidelity_step`]);
    /// 0 without an equilibrium.
    pub fidelity_step: f64,
    /// Gap at the equilibrium (m); NaN when Newton found none.
    pub equilibrium_gap: f64,
    /// The equilibrium state (SI units; states the run does not move are
    /// 0), where a run that starts in steady flight starts; `None` when the
    /// run has no equilibrium it can hold.
    pub equilibrium: Option<[f64; STATES]>,
    /// The linearisation itself, the adaptive method's linear part
    /// ([`super::rosenbrock`]); `None` without an equilibrium.
    pub linear: Option<LinearPart>,
}

impl Margin {
    /// No equilibrium was found: nothing to linearise about.
    pub const NONE: Margin = Margin {
        margin_per_s: f64::NAN,
        critical_mode_khz: f64::NAN,
        critical_zeta: f64::NAN,
        lambda_max: f64::NAN,
        stable_step: f64::INFINITY,
        fidelity_step: 0.0,
        equilibrium_gap: f64::NAN,
        equilibrium: None,
        linear: None,
    };

    /// Whether RK4 at step `dt` (s) is unstable for this run (docs/model.md §9).
    pub fn dt_unstable(&self, dt: f64) -> bool {
        self.lambda_max * dt >= RK4_LIMIT
    }

    /// What a row records of this margin, for a study at step `dt` (s)
    /// whose runs are to start as `start` says (docs/model.md §14).
    pub fn stability(&self, dt: f64, start: Start) -> Stability {
        Stability {
            margin_per_s: self.margin_per_s,
            critical_mode_khz: self.critical_mode_khz,
            critical_zeta: self.critical_zeta,
            dt_unstable: self.dt_unstable(dt),
            no_equilibrium_start: start == Start::Equilibrium && self.equilibrium.is_none(),
        }
    }
}

/// The model the margin linearises: the contact penalty off (the margin is
/// taken out of contact) and the amplifier unlimited (docs/model.md §12: the
/// equilibrium is the flying one of the unclipped law).
fn linearised(model: &RunModel) -> RunModel {
    let mut m = model.clone();
    m.plant.contact.k = 0.0;
    m.plant.contact.c = 0.0;
    if let Some(c) = &mut m.controller {
        c.v_max = f64::INFINITY;
    }
    m
}

/// `dx/dt` at `x` (scaled units: state / scale, time in µs) on a flat disk.
fn rhs_scaled(model: &RunModel, n: usize, xs: &[f64]) -> DVector<f64> {
    let mut x = [0.0; STATES];
    for i in 0..n {
        x[i] = xs[i] * model.state_scale(i);
    }
    let (f, _) = model.rhs(&x, &DiskInput::default(), 0.0);
    DVector::from_fn(n, |i, _| f[i] / model.state_scale(i) * 1e-6)
}

/// Jacobian of [`rhs_scaled`] at `xs` by central differences.
fn jacobian_scaled(model: &RunModel, n: usize, xs: &[f64]) -> DMatrix<f64> {
    let mut jac = DMatrix::zeros(n, n);
    let mut xp = xs.to_vec();
    for j in 0..n {
        let delta = 1e-4;
        xp[j] = xs[j] + delta;
        let fp = rhs_scaled(model, n, &xp);
        xp[j] = xs[j] - delta;
        let fm = rhs_scaled(model, n, &xp);
        xp[j] = xs[j];
        jac.set_column(j, &((fp - fm) / (2.0 * delta)));
    }
    jac
}

/// `∂f/∂d` (SI) at state `x` on the flat disk: each disk input
/// ([`DiskInput`]'s fields: heights in m, rates in m/s) moved by ±1e-4 of
/// 1 nm or 0.1 mm/s, by central differences.
fn disk_jacobian(model: &RunModel, x: &[f64; STATES]) -> [[f64; 6]; STATES] {
    let at = |j: usize, v: f64| {
        let mut f = [0.0; 6];
        f[j] = v;
        let d = DiskInput { z_l: f[0], v_l: f[1], z_t: f[2], v_t: f[3], z_tip: f[4], v_tip: f[5] };
        model.rhs(x, &d, 0.0).0
    };
    let columns: [[f64; STATES]; 6] = std::array::from_fn(|j| {
        let delta = 1e-4 * if j % 2 == 0 { 1e-9 } else { 1e-4 };
        let (p, m) = (at(j, delta), at(j, -delta));
        std::array::from_fn(|i| (p[i] - m[i]) / (2.0 * delta))
    });
    std::array::from_fn(|i| std::array::from_fn(|j| columns[j][i]))
}

/// `∂V/∂x` (V per SI unit of each state) of the unclipped control voltage
/// at state `x` on the flat disk, by central differences (±1e-4 of each
/// state's scale); zero for the states beyond the first `n`.
fn volt_gradient(model: &RunModel, n: usize, x: &[f64; STATES]) -> [f64; STATES] {
    let mut out = [0.0; STATES];
    for (j, o) in out.iter_mut().enumerate().take(n) {
        let delta = 1e-4 * model.state_scale(j);
        let (mut p, mut m) = (*x, *x);
        p[j] += delta;
        m[j] -= delta;
        let flat = DiskInput::default();
        *o = (model.rhs(&p, &flat, 0.0).1.v - model.rhs(&m, &flat, 0.0).1.v) / (2.0 * delta);
    }
    out
}

/// The equilibrium of `model` (scaled units) by Newton from `start`, if it
/// converges.
fn equilibrium(model: &RunModel, n: usize, start: Vec<f64>) -> Option<Vec<f64>> {
    let mut xs = start;
    for _ in 0..NEWTON_STEPS {
        let f = rhs_scaled(model, n, &xs);
        let step = jacobian_scaled(model, n, &xs).lu().solve(&(-f))?;
        for (x, d) in xs.iter_mut().zip(step.iter()) {
            *x += d;
        }
        if !xs.iter().all(|v| v.is_finite()) {
            return None;
        }
        if step.amax() < 1e-10 {
            return Some(xs);
        }
    }
    None
}

/// The least stable exponent `s = ln μ / T` (1/s) of a sampled loop: `μ` the
/// eigenvalues of the map over one sample period `T` (the system as the runs
/// step it: RK4 over `sample_steps` steps with the held sample and voltage,
/// the sensor filter, the delay line and the amplifier), linearised by
/// central differences about the continuous equilibrium `xs` (scaled), which
/// the sampled loop shares (in steady state the hold changes nothing).
fn sampled_exponent(model: &RunModel, lp: &DigitalLoop, n: usize, xs: &[f64]) -> (f64, f64) {
    let flat = DiskInput::default();
    let dt = lp.dt;
    // The extended state: the run's n states, then y_filtered, y_held, the
    // delay line and the applied voltage (scaled: m as nm, V as V).
    let m = n + 3 + MAX_DELAY + 1;
    let scale = |i: usize| match i {
        i if i < n => model.state_scale(i),
        i if i < n + 2 => 1e-9,
        _ => 1.0,
    };
    let mut x0 = [0.0; STATES];
    for i in 0..n {
        x0[i] = xs[i] * scale(i);
    }
    let (_, aux) = model.rhs(&x0, &flat, 0.0);
    let y = aux.h - model.fh0_design;
    let v = aux.v;
    let mut e0 = vec![0.0; m];
    e0[..n].copy_from_slice(&x0[..n]);
    e0[n] = y;
    e0[n + 1] = y;
    for i in 0..=MAX_DELAY {
        e0[n + 2 + i] = v;
    }
    e0[m - 1] = v;
    let period = |e: &[f64]| -> Vec<f64> {
        let mut x = [0.0; STATES];
        x[..n].copy_from_slice(&e[..n]);
        let mut held = LoopState {
            y_filtered: e[n],
            y_held: e[n + 1],
            ring: [0.0; MAX_DELAY + 1],
            v_applied: e[m - 1],
            saturated: false,
        };
        held.ring.copy_from_slice(&e[n + 2..n + 3 + MAX_DELAY]);
        for step in 0..lp.sample_steps {
            model.advance_loop(&mut held, &x, &flat, 0.0, step);
            let (k1, _) = model.rhs_held(&x, &flat, &held);
            let at = |k: &[f64; STATES], c: f64| -> [f64; STATES] { std::array::from_fn(|i| c.mul_add(k[i], x[i])) };
            let (k2, _) = model.rhs_held(&at(&k1, 0.5 * dt), &flat, &held);
            let (k3, _) = model.rhs_held(&at(&k2, 0.5 * dt), &flat, &held);
            let (k4, _) = model.rhs_held(&at(&k3, dt), &flat, &held);
            for i in 0..STATES {
                x[i] = rk4_combine(x[i], dt / 6.0, k1[i], k2[i], k3[i], k4[i]);
            }
        }
        let mut out = x[..n].to_vec();
        out.extend([held.y_filtered, held.y_held]);
        out.extend(held.ring);
        out.push(held.v_applied);
        out
    };
    let mut jac = DMatrix::zeros(m, m);
    let mut ep = e0.clone();
    for j in 0..m {
        let delta = 1e-4 * scale(j);
        ep[j] = e0[j] + delta;
        let fp = period(&ep);
        ep[j] = e0[j] - delta;
        let fm = period(&ep);
        ep[j] = e0[j];
        for i in 0..m {
            jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * delta) * scale(j) / scale(i);
        }
    }
    let period_s = lp.sample_steps as f64 * dt;
    eigenvalues(m, |i, j| jac[(i, j)])
        .into_iter()
        .map(|(re, im)| {
            let r = re.hypot(im);
            (r.ln() / period_s, im.atan2(re) / period_s)
        })
        .max_by(|a, b| a.0.total_cmp(&b.0).then(a.1.abs().total_cmp(&b.1.abs())))
        .unwrap_or((f64::NAN, f64::NAN))
}

/// The closed-loop equilibrium of `free` (scaled units): Newton from the
/// zero state, then from the design gap (the tip at `FH0ᵈ`, the observer
/// at zero error) when that does not converge. The switching term
/// `ρ sat(σ/φ)` is flat outside its layer, where a Newton step can stall;
/// it vanishes at the equilibrium of the same law without it (σ = s + λe =
/// 0 there), so each start goes through that one first.
fn flying_equilibrium(free: &RunModel, n: usize) -> Option<Vec<f64>> {
    let mut smooth = free.clone();
    if let Some(c) = &mut smooth.controller {
        c.terms.rho = 0.0;
    }
    let zero = vec![0.0; n];
    let mut at_design = zero.clone();
    at_design[4] = (free.fh0_design - free.plant.fh0) / free.state_scale(4);
    [zero, at_design].into_iter().find_map(|s| {
        let warm = if smooth == *free { Some(s) } else { equilibrium(&smooth, n, s) };
        warm.and_then(|w| equilibrium(free, n, w))
    })
}

/// The docs/model.md §12 margin of `model` (its own plant, controller and bias).
pub fn margin(model: &RunModel) -> Margin {
    let free = linearised(model);
    let n = free.states();
    let Some(xs) = flying_equilibrium(&free, n) else {
        return Margin::NONE;
    };
    let mut x = [0.0; STATES];
    for i in 0..n {
        x[i] = xs[i] * free.state_scale(i);
    }
    let (_, aux) = free.rhs(&x, &DiskInput::default(), 0.0);
    let gap = aux.h;
    if !(gap >= model.plant.contact.h_contact) {
        // The only balance is in contact (the slider snaps in): nothing to
        // linearise out of contact.
        return Margin::NONE;
    }
    if model.controller.as_ref().is_some_and(|c| !(aux.v.abs() <= c.v_max)) {
        // The flying point needs more than the amplifier gives: the run
        // cannot hold it.
        return Margin::NONE;
    }
    let jac = jacobian_scaled(&free, n, &xs);
    let eig = eigenvalues(n, |i, j| jac[(i, j)]);
    let (re, im) = match &free.digital_loop {
        Some(lp) => sampled_exponent(&free, lp, n, &xs),
        None => eig
            .iter()
            .map(|&(re, im)| (re * 1e6, im * 1e6))
            .max_by(|a, b| a.0.total_cmp(&b.0).then(a.1.abs().total_cmp(&b.1.abs())))
            .unwrap_or((f64::NAN, f64::NAN)),
    };
    let fastest = eig.iter().map(|&(re, im)| re.hypot(im) * 1e6).fold(0.0, f64::max);
    let modes: Vec<(f64, f64)> = eig.iter().map(|&(re, im)| (re * 1e6, im * 1e6)).collect();
    let (cr, ci) = contact_eigenvalue(model);
    Margin {
        margin_per_s: -re,
        critical_mode_khz: im.abs() / (2.0 * std::f64::consts::PI) / 1e3,
        critical_zeta: -re / re.hypot(im),
        lambda_max: fastest.max(cr.hypot(ci)),
        stable_step: DP54.stable_step(&modes),
        fidelity_step: ROS34PW2.fidelity_step(&modes),
        equilibrium_gap: gap,
        equilibrium: Some(x),
        linear: Some(LinearPart {
            jac: std::array::from_fn(|i| std::array::from_fn(|j| if i < n && j < n { jac[(i, j)] } else { 0.0 })),
            scale: std::array::from_fn(|i| if i < n { free.state_scale(i) } else { 1.0 }),
            disk: disk_jacobian(&free, &x),
            volt: volt_gradient(&free, n, &x),
        }),
    }
}

impl Margin {
    /// Where run `model`, whose margin this is, starts when told to start at
    /// `start` (docs/model.md §14): at its equilibrium, or from rest where it
    /// has none or the study says so.
    pub fn initial_state(&self, model: &RunModel, start: Start) -> InitialState {
        match (start, self.equilibrium) {
            (Start::Equilibrium, Some(x)) => InitialState::at_equilibrium(model, x),
            _ => InitialState::REST,
        }
    }
}

/// Where run `model` starts at `start`, its equilibrium found here (the
/// runner takes it from the margin it computes anyway).
pub fn start_of(model: &RunModel, start: Start) -> InitialState {
    match start {
        Start::Equilibrium => margin(model).initial_state(model, start),
        Start::Rest => InitialState::REST,
    }
}
