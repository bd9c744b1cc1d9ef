//! An exponential Runge–Kutta method, a candidate for the adaptive integrator
//! (docs/model.md §9): the run's closed-loop linearisation `N` (the one
//! [`super::margin()`] takes, [`LinearPart`]) is integrated exactly and only
//! the remainder `g(t, x) = f(t, x) - N x` explicitly, so that neither the
//! observer's fast poles nor a lightly damped mode bounds the step: a mode
//! of `N` keeps its decay whatever the step (the Rosenbrock–W method damps
//! what it does not resolve, [`super::rosenbrock::WMethod::fidelity_step`]),
//! and the step follows the remainder (the disk's forcing, the gap's
//! nonlinearity, contact).
//!
//! The method ([`ETD3`]) has three stages at `c = (0, 1/3, 2/3)` (Hochbruck
//! & Ostermann, "Explicit exponential Runge–Kutta methods for semilinear
//! parabolic problems", *SIAM J. Numer. Anal.* 43 (2005) 1069–1090, §5;
//! "Exponential integrators", *Acta Numerica* 19 (2010) 209–286, §2.3),
//! with `φ_k` the functions `φ_0(z) = e^z`, `φ_{k+1}(z) = (φ_k(z) - 1/k!)/z`:
//! - `U₂ = x + (h/3) φ₁(hN/3) f₁`,
//! - `U₃ = x + (2h/3) φ₁(2hN/3) f₁ + (4h/3) φ₂(2hN/3) D₂`,
//! - `x₁ = x + h φ₁(hN) f₁ + h (6φ₂ - 18φ₃)(hN) D₂ + h (9φ₃ - 3φ₂/2)(hN) D₃`,
//!
//! where `f₁ = f(t, x)` and `D_j = g(U_j) - g(x) = f(t + c_j h, U_j) - f₁ - N (U_j - x)`.
//! The weights of `x₁` make the step exact for a remainder quadratic in
//! time (`Σ b_i c_i = φ₂`, `Σ b_i c_i²/2 = φ₃`), even in the stiff
//! modes, whose quasi-static response to the disk's forcing an integrating
//! factor (Lawson) method gets wrong at long steps. The error is `x₁`'s
//! distance from the solution of the same stages and the new state's
//! change `D₄ = f(t + h, x₁) - f₁ - N (x₁ - x)` that is exact for a
//! remainder cubic in time: `e (D₄ - 3D₃ + 3D₂)` with
//! `e = h (-φ₂ + 9φ₃ - 27φ₄)(hN)`, a third difference of the changes (an
//! embedded solution exact only for a linear remainder bounded the step on
//! the disk-driven observer states, `benches/README.md`). The new state's
//! `f` starts the next step (FSAL): three evaluations per step.
//!
//! The matrix functions depend only on the run and the step, so a step is
//! the rung of the Rosenbrock–W method's ladder at or below the
//! controller's ([`rung`]) and its matrices are computed once per rung
//! ([`MatrixLadder`]: Taylor series at a scaled-down step, then doublings;
//! a long rung as the doubling of the one of half its step).
//!
//! This file holds the method, its matrices and a scalar driver over one
//! run. It is not yet a method of the lane kernel: on the scalar oracle it
//! takes from a seventh to half of Dormand–Prince's evaluations at the same
//! accuracy (`benches/pairs.rs`), but its matrices per run and rung (and ten products of 13 × 13
//! matrices per step) cost more than they save in the kernel as measured
//! (`benches/README.md`, "An exponential method").

// Matrix loops index several arrays by the same row and column.
#![allow(clippy::needless_range_loop)]

mod matrices;

pub use matrices::{linear_si, MatrixLadder, StepMatrices, BASE_RUNG, LADDER_RUNGS};

use super::embedded::{AdaptiveRun, Recorder, StepControl, Verdict};
use super::numerics::{Numerics, Tolerances};
use super::rosenbrock::{apply, rung, rung_step, LinearPart, StageMatrix};
use super::start::InitialState;
use super::system::{RunModel, STATES};

/// The exponential method's constants: its stage times and the order its
/// step controller takes.
#[derive(Clone, Copy, Debug)]
pub struct ExpMethod {
    /// Name.
    pub name: &'static str,
    /// Order of the propagated solution.
    pub order: u32,
    /// Stage times (fractions of the step).
    pub nodes: [f64; 3],
}

/// The three-stage exponential Runge–Kutta method of order 3 (see the
/// module's documentation).
pub const ETD3: ExpMethod = ExpMethod { name: "ETD3(2)", order: 3, nodes: [0.0, 1.0 / 3.0, 2.0 / 3.0] };

/// `D = f_s - f₁ - N (U - x)`: the remainder's change from the step start.
#[inline(always)]
fn remainder_change(
    n: &StageMatrix,
    fs: &[f64; STATES],
    f1: &[f64; STATES],
    u: &[f64; STATES],
    x: &[f64; STATES],
) -> [f64; STATES] {
    let du: [f64; STATES] = std::array::from_fn(|i| u[i] - x[i]);
    let nd = apply(n, &du);
    std::array::from_fn(|i| (fs[i] - f1[i]) - nd[i])
}

/// One run of the continuous loop (no sensor noise) from `start` over
/// `num`'s duration by [`ETD3`] on the linear part `linear`, as
/// [`super::rosenbrock::simulate`] does: a step lands on every checkpoint
/// `k · every` (s), the gap and voltage are recorded there, and the step
/// is at most `h_max` (s). The error is normed per state and, as the
/// Rosenbrock–W method's, with the voltage's (`linear.volt`).
///
/// # Panics
/// If the run has a sampled loop.
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    model: &RunModel,
    num: &Numerics,
    start: &InitialState,
    linear: &LinearPart,
    tol: &Tolerances,
    every: f64,
    h_max: f64,
) -> AdaptiveRun {
    assert!(model.digital_loop.is_none(), "the adaptive oracle covers the continuous loop");
    let t_end = num.end();
    let f = |t: f64, x: &[f64; STATES]| model.rhs(x, &num.disk_at(model, t), 0.0);
    let nn = linear_si(linear);
    let mut x = start.x;
    let mut t = 0.0f64;
    let (mut f1, aux) = f(0.0, &x);
    let mut run = AdaptiveRun::started(&aux);
    let mut rec = Recorder::new(model, num, &x, &aux, every);
    let mut ctl = StepControl::new(ETD3.order as f64, h_max);
    let mut ladder = MatrixLadder::new(linear);
    let c = ETD3.nodes;
    while t < t_end * (1.0 - 1e-12) {
        let target = rec.next_check().min(t_end);
        let k = rung(ctl.h);
        let lands = t + rung_step(k) >= target * (1.0 - 1e-12);
        let step = if lands { target - t } else { rung_step(k) };
        let own;
        let m: &StepMatrices = if lands || k >= LADDER_RUNGS {
            // A landing step, or a rung shorter than the ladder holds: its own.
            own = StepMatrices::new(linear, step);
            &own
        } else {
            ladder.rung(k)
        };
        let p2 = apply(&m.p2, &f1);
        let u2: [f64; STATES] = std::array::from_fn(|i| x[i] + p2[i]);
        let d2 = remainder_change(&nn, &f(t + c[1] * step, &u2).0, &f1, &u2, &x);
        let (p3, q3) = (apply(&m.p3, &f1), apply(&m.q3, &d2));
        let u3: [f64; STATES] = std::array::from_fn(|i| (x[i] + p3[i]) + q3[i]);
        let d3 = remainder_change(&nn, &f(t + c[2] * step, &u3).0, &f1, &u3, &x);
        run.rhs_evaluations += 2;
        let (p, b2, b3) = (apply(&m.p, &f1), apply(&m.b2, &d2), apply(&m.b3, &d3));
        let x_new: [f64; STATES] = std::array::from_fn(|i| x[i] + (p[i] + (b2[i] + b3[i])));
        let (f_end, a_end) = f(t + step, &x_new);
        run.rhs_evaluations += 1;
        let d4 = remainder_change(&nn, &f_end, &f1, &x_new, &x);
        let third: [f64; STATES] = std::array::from_fn(|i| 3.0f64.mul_add(d2[i] - d3[i], d4[i]));
        let e = apply(&m.e, &third);
        let mut err2 = 0.0;
        let mut ev = 0.0;
        for i in 0..STATES {
            let sc = tol.atol[i] + tol.rtol * x[i].abs().max(x_new[i].abs());
            err2 += (e[i] / sc) * (e[i] / sc);
            ev = linear.volt[i].mul_add(e[i], ev);
        }
        let err = (err2 / STATES as f64 + (ev / tol.atol_v) * (ev / tol.atol_v)).sqrt();
        match ctl.decide(&mut run, err, x_new.iter().all(|v| v.is_finite()), step, lands) {
            Verdict::Diverged => break,
            Verdict::Retry => continue,
            Verdict::Accept => {}
        }
        let t0 = t;
        t += step;
        x = x_new;
        f1 = f_end;
        rec.accept(&mut run, (model, num), (t0, t, step), &x, &a_end, lands, target);
    }
    run.stats = rec.finish();
    run
}
#[cfg(test)]
mod tests {
    use super::*;

    /// One step of the method on `y' = λy + r(t)` (scalar), `N = λ`.
    fn step(lambda: f64, y: f64, t: f64, h: f64, r: &dyn Fn(f64) -> f64) -> f64 {
        let mut lin = LinearPart::NONE;
        lin.jac[0][0] = lambda * 1e-6;
        let m = StepMatrices::new(&lin, h);
        let f = |t: f64, y: f64| lambda * y + r(t);
        let f1 = f(t, y);
        let u2 = y + m.p2[0][0] * f1;
        let d2 = f(t + h / 3.0, u2) - f1 - lambda * (u2 - y);
        let u3 = y + m.p3[0][0] * f1 + m.q3[0][0] * d2;
        let d3 = f(t + 2.0 * h / 3.0, u3) - f1 - lambda * (u3 - y);
        y + m.p[0][0] * f1 + m.b2[0][0] * d2 + m.b3[0][0] * d3
    }

    /// Exact, at any step, for a forcing quadratic in time, however stiff
    /// the mode; the error estimate then measures the quadratic's part.
    #[test]
    fn a_quadratic_forcing_is_integrated_exactly_at_any_step() {
        let r = |t: f64| 1.0 + 2e5 * t - 3e11 * t * t;
        for lambda in [-1e3, -1e6, -1e8, -1e10] {
            let (y0, t0, h) = (0.7, 1e-6, 4e-7);
            // y(t0 + h) = e^{λh} y0 + ∫ e^{λ(h-s)} r(t0 + s) ds, by a fine Simpson rule.
            let n = 200_000;
            let w = |s: f64| (lambda * (h - s)).exp() * r(t0 + s);
            let ds = h / n as f64;
            let integral: f64 = (0..n)
                .map(|k| {
                    let s = k as f64 * ds;
                    (w(s) + 4.0 * w(s + ds / 2.0) + w(s + ds)) * ds / 6.0
                })
                .sum();
            let exact = (lambda * h).exp() * y0 + integral;
            let got = step(lambda, y0, t0, h, &r);
            // Relative, and absolute on the start's round-off (the step
            // cancels y0 against h φ₁ f₁ where the mode is stiff).
            let tol = 1e-9 * exact.abs() + 1e-15 * y0;
            assert!((got - exact).abs() <= tol, "λ {lambda:e}: {got} against {exact}");
        }
    }

    /// Order 3 on a nonlinear remainder: on `y' = -50 y - y² + sin t`,
    /// halving the step divides the error by about 8.
    #[test]
    fn the_method_is_of_order_3() {
        let solve = |n: usize| {
            let (mut y, h) = (1.0f64, 1.0 / n as f64);
            let lambda = -50.0;
            for s in 0..n {
                let t = s as f64 * h;
                let mut lin = LinearPart::NONE;
                lin.jac[0][0] = lambda * 1e-6;
                // Times in seconds are the test's own units here.
                let m = StepMatrices::new(&lin, h);
                let g = |t: f64, y: f64| -y * y + t.sin();
                let f = |t: f64, y: f64| lambda * y + g(t, y);
                let f1 = f(t, y);
                let u2 = y + m.p2[0][0] * f1;
                let d2 = g(t + h / 3.0, u2) - g(t, y);
                let u3 = y + m.p3[0][0] * f1 + m.q3[0][0] * d2;
                let d3 = g(t + 2.0 * h / 3.0, u3) - g(t, y);
                y += m.p[0][0] * f1 + m.b2[0][0] * d2 + m.b3[0][0] * d3;
            }
            y
        };
        let exact = solve(16384);
        let (e1, e2) = ((solve(64) - exact).abs(), (solve(128) - exact).abs());
        let order = (e1 / e2).log2();
        assert!((order - 3.0).abs() < 0.3, "observed order {order:.2} ({e1:e}, {e2:e})");
    }

    /// A lightly damped mode keeps its decay at any step: the method's
    /// amplitude after a step is the mode's own.
    #[test]
    fn a_lightly_damped_mode_keeps_its_decay() {
        let w = 2.0 * std::f64::consts::PI * 330e3;
        let (re, im) = (-0.002 * w, w);
        let mut lin = LinearPart::NONE;
        lin.jac[0][0] = re * 1e-6;
        lin.jac[0][1] = -im * 1e-6;
        lin.jac[1][0] = im * 1e-6;
        lin.jac[1][1] = re * 1e-6;
        for h in [1e-8, 1e-7, 1e-6] {
            let m = StepMatrices::new(&lin, h);
            let nn = linear_si(&lin);
            let mut x = [0.0; STATES];
            x[0] = 1.0;
            let f1 = apply(&nn, &x);
            let p = apply(&m.p, &f1);
            let amp = (x[0] + p[0]).hypot(x[1] + p[1]);
            let want = (re * h).exp();
            assert!((amp - want).abs() < 1e-12, "h {h:e}: {amp} against {want}");
        }
    }
}
