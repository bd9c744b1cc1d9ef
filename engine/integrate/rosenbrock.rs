//! The adaptive integrator's method (docs/model.md §9): a Rosenbrock–W
//! method, linearly implicit in a run's own linearisation, so that the
//! observer's fast poles (and the cantilever's mode) do not bound its step.
//!
//! A W-method solves, per stage, a linear system with `I - γ h J` for any
//! matrix `J`: its order conditions hold for every `J`, and with `J` the
//! Jacobian it is L-stable (Rang & Angermann, "New Rosenbrock W-methods of
//! order 3 for partial differential algebraic equations of index 1", *BIT*
//! 45 (2005) 761–787; Hairer & Wanner, *Solving ODEs II*, §IV.7). Here `J`
//! is the run's closed-loop linearisation about its equilibrium (the one
//! [`super::margin()`] takes), known before the run starts; the stiff part
//! of the system is linear and design-time known (the observer's error
//! dynamics, the law's gains), so the linearisation holds it wherever the
//! slider flies. The matrices `(I - γ h J)⁻¹` are prepared on a ladder of
//! steps ([`rung`], four per octave) and the step is the rung at or below
//! the controller's: with the matrix of another step (`J̃ = (h_k / h) J`)
//! the method keeps its order but not its Prothero–Robinson property, and
//! the disk's forcing of the stiff modes took 35 times the steps
//! (`benches/README.md`). The time derivative `∂f/∂t = (∂f/∂d) ḋ` enters
//! each stage (the disk moves), with `ḋ` the disk's secant over the step.
//!
//! The method damps what it does not resolve: a lightly damped mode loses
//! amplitude each step, as `|R(hλ)| < |e^{hλ}|`. [`WMethod::fidelity_step`]
//! bounds the step so that no mode's decay rate moves by more than 1 %
//! (or 10 /s), and a run takes this method only where the explicit pair's
//! stable step is short and this bound longer (`lanes::StepMethod::of`).
//!
//! This file holds the method's coefficients, the linear part and its stage
//! matrices, and a scalar driver over one run: the lane kernel's test
//! oracle (`engine/integrate/lanes/adaptive.rs` runs the same method).

// Matrix loops index several arrays by the same row and column.
#![allow(clippy::needless_range_loop)]

use super::embedded::{AdaptiveRun, Recorder, StepControl, Verdict};
use super::numerics::{Numerics, Tolerances};
use super::start::InitialState;
use super::system::{RunModel, STATES};
use crate::model::plant::DiskInput;

/// A Rosenbrock–W method with `S` stages as published: `X_i = x₀ + Σ_{j<i}
/// α_ij k_j`, `(I - γhJ) k_i = h f(t + α_i h, X_i) + hJ Σ_{j<i} γ_ij k_j`,
/// `x₁ = x₀ + Σ b_j k_j`, the embedded solution with `b̂`.
#[derive(Clone, Copy, Debug)]
pub struct WMethod<const S: usize> {
    /// Name, as in the literature.
    pub name: &'static str,
    /// Order of the propagated solution (as a W-method).
    pub order: u32,
    /// The diagonal γ.
    pub gamma: f64,
    /// `α_ij`, strictly lower triangular.
    pub alpha: [[f64; S]; S],
    /// `γ_ij`, strictly lower triangular (the diagonal is `gamma`).
    pub gammas: [[f64; S]; S],
    /// Weights of the propagated solution.
    pub b: [f64; S],
    /// Weights of the embedded solution (order `order - 1`).
    pub b_hat: [f64; S],
}

/// ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 with an embedded
/// order 2 as a W-method, stiffly accurate, L-stable.
pub const ROS34PW2: WMethod<4> = WMethod {
    name: "ROS34PW2",
    order: 3,
    gamma: 0.435866521508459,
    alpha: [
        [0.0; 4],
        [0.871733043016918, 0.0, 0.0, 0.0],
        [0.8445706001536942, -0.11299064236484185, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ],
    gammas: [
        [0.0; 4],
        [-0.871733043016918, 0.0, 0.0, 0.0],
        [-0.9033805701304408, 0.054180672388095326, 0.0, 0.0],
        [0.24212380706095346, -1.2232505839045147, 0.5452602553351021, 0.0],
    ],
    b: [0.24212380706095346, -1.2232505839045147, 1.545260255335102, 0.435866521508459],
    b_hat: [0.3781090314581937, -0.09604229221242318, 0.5, 0.2179332607542295],
};

/// A W-method in the variables `u_i = Σ_{j≤i} Γ_ij k_j` (Hairer & Wanner
/// IV.7, (7.25)), where one stage costs one evaluation and one product
/// with the stage matrix: `X_i = x₀ + Σ_{j<i} a_ij u_j`,
/// `u_i = γh M (f(t + c_i h, X_i) + Σ_{j<i} (c_ij / h) u_j)` with
/// `M = (I - γhJ)⁻¹`, `x₁ = x₀ + Σ m_j u_j`, and the error estimate
/// `Σ e_j u_j`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transformed<const S: usize> {
    /// γ.
    pub gamma: f64,
    /// `a = α Γ⁻¹`.
    pub a: [[f64; S]; S],
    /// `c_ij = -(Γ⁻¹)_ij` below the diagonal.
    pub c: [[f64; S]; S],
    /// `m = b Γ⁻¹`.
    pub m: [f64; S],
    /// `e = (b - b̂) Γ⁻¹`.
    pub e: [f64; S],
    /// The stage times `Σ_j α_ij` (fractions of the step).
    pub nodes: [f64; S],
    /// `γ_i = Σ_{j≤i} γ_ij`: stage `i` adds `γ_i h ∂f/∂t` to its
    /// right-hand side (the system is not autonomous: the disk moves).
    pub time_weights: [f64; S],
    /// Order of the error estimate's leading term minus one (the
    /// embedded solution's order plus one), for the step controller.
    pub error_order: f64,
}

impl<const S: usize> WMethod<S> {
    /// The method in transformed variables ([`Transformed`]).
    pub fn transformed(&self) -> Transformed<S> {
        // Γ⁻¹ of the lower triangular Γ, by forward substitution.
        let mut g = self.gammas;
        for (i, row) in g.iter_mut().enumerate() {
            row[i] = self.gamma;
        }
        let mut inv = [[0.0; S]; S];
        for col in 0..S {
            for i in 0..S {
                let mut v = if i == col { 1.0 } else { 0.0 };
                for j in 0..i {
                    v -= g[i][j] * inv[j][col];
                }
                inv[i][col] = v / g[i][i];
            }
        }
        let times = |w: &[f64; S]| -> [f64; S] { std::array::from_fn(|j| (0..S).map(|k| w[k] * inv[k][j]).sum()) };
        let diff: [f64; S] = std::array::from_fn(|j| self.b[j] - self.b_hat[j]);
        Transformed {
            gamma: self.gamma,
            a: std::array::from_fn(|i| times(&self.alpha[i])),
            c: std::array::from_fn(|i| std::array::from_fn(|j| if j < i { -inv[i][j] } else { 0.0 })),
            m: times(&self.b),
            e: times(&diff),
            nodes: std::array::from_fn(|i| self.alpha[i].iter().sum()),
            time_weights: std::array::from_fn(|i| self.gamma + self.gammas[i].iter().sum::<f64>()),
            error_order: self.order as f64,
        }
    }

    /// The stability function `R(z, αz)` of the method on `y' = λy` with
    /// `J = αλ`, `z = λh = (re, im)`, as `|R|²`.
    pub fn amplification2(&self, (re, im): (f64, f64), ratio: f64) -> f64 {
        type C = (f64, f64);
        let mul = |(a, b): C, (c, d): C| (a * c - b * d, a * d + b * c);
        let div = |(a, b): C, (c, d): C| {
            let n = c * c + d * d;
            ((a * c + b * d) / n, (b * c - a * d) / n)
        };
        let (z, zt) = ((re, im), (ratio * re, ratio * im));
        let mut k = [(0.0, 0.0); S];
        for i in 0..S {
            let (mut sa, mut sg) = ((1.0, 0.0), (0.0, 0.0));
            for j in 0..i {
                sa = (sa.0 + self.alpha[i][j] * k[j].0, sa.1 + self.alpha[i][j] * k[j].1);
                sg = (sg.0 + self.gammas[i][j] * k[j].0, sg.1 + self.gammas[i][j] * k[j].1);
            }
            let (p, q) = (mul(z, sa), mul(zt, sg));
            k[i] = div((p.0 + q.0, p.1 + q.1), (1.0 - self.gamma * zt.0, -self.gamma * zt.1));
        }
        let r = (0..S).fold((1.0, 0.0), |r, i| (r.0 + self.b[i] * k[i].0, r.1 + self.b[i] * k[i].1));
        r.0 * r.0 + r.1 * r.1
    }
}

/// The damping ratio from which a mode is one the method need not resolve
/// (the observer's poles are placed at 0.7): it decays within a few of
/// its periods either way.
pub const RESOLVE_BELOW_ZETA: f64 = 0.3;

/// How far the method may move a resolved mode's decay rate: 1 % of it, or
/// 10 /s (1 % of amplitude over a 1 ms run) for a mode that barely decays
/// or grows.
pub const DECAY_TOLERANCE: (f64, f64) = (0.01, 10.0);

impl<const S: usize> WMethod<S> {
    /// The longest step (s) at which the method (with `J` exact) keeps the
    /// decay rate `Re λ` of every mode `λ = (re, im)` (rad/s) of `modes`
    /// with damping ratio below [`RESOLVE_BELOW_ZETA`] within
    /// [`DECAY_TOLERANCE`]: the rate `ln|R(hλ)| / h` against `Re λ`, scanned
    /// down from 1 µs in steps of 3 %. ∞ without such modes.
    pub fn fidelity_step(&self, modes: &[(f64, f64)]) -> f64 {
        let resolved = |&(re, im): &(f64, f64)| {
            let r = re.hypot(im);
            r > 0.0 && -re / r < RESOLVE_BELOW_ZETA
        };
        let ok = |h: f64| {
            modes.iter().filter(|m| resolved(m)).all(|&(re, im)| {
                let rate = 0.5 * self.amplification2((re * h, im * h), 1.0).ln() / h;
                (rate - re).abs() <= (DECAY_TOLERANCE.0 * re.abs()).max(DECAY_TOLERANCE.1)
            })
        };
        if !modes.iter().any(resolved) {
            return f64::INFINITY;
        }
        let mut h = LADDER_TOP;
        while h > 1e-12 && !ok(h) {
            h *= 0.97;
        }
        h
    }
}

/// Rungs of the ladder per octave of step.
pub const RUNGS_PER_OCTAVE: f64 = 4.0;

/// The top of the ladder (s): the adaptive kernel's longest step.
pub const LADDER_TOP: f64 = 1e-6;

/// The lowest rung: below it (1 µs / 2^25, 30 fs) a step uses that rung's
/// matrix (a ratio `h_k / h` above 2: still a W-method, no longer
/// A-stable; the kernel stops a run long before, [`SMALLEST_STEP`]).
///
/// [`SMALLEST_STEP`]: super::lanes
pub const LAST_RUNG: usize = 100;

/// The rung of step `h` (s): the `k` with `h_k = LADDER_TOP · 2^(-k/4)`
/// the largest rung step at or below `h` (`h / h_k` in [1, 2^¼)).
#[inline(always)]
pub fn rung(h: f64) -> usize {
    let k = ((LADDER_TOP / h).log2() * RUNGS_PER_OCTAVE).ceil();
    if k.is_nan() || k < 0.0 {
        0
    } else {
        (k as usize).min(LAST_RUNG)
    }
}

/// The step of rung `k` (s).
#[inline(always)]
pub fn rung_step(k: usize) -> f64 {
    LADDER_TOP * (-(k as f64) / RUNGS_PER_OCTAVE).exp2()
}

/// A run's linear part: the Jacobian of its right-hand side about its
/// equilibrium in the scaled units of [`super::margin()`] (state over
/// [`RunModel::state_scale`], time in µs), from which the stage matrices
/// are computed in those units and returned in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearPart {
    /// `∂f/∂x` (scaled, 1/µs); zero rows and columns for states the run does not move.
    pub jac: [[f64; STATES]; STATES],
    /// The state scales.
    pub scale: [f64; STATES],
    /// `∂f/∂d` (SI): how each state's rate moves with each disk input
    /// ([`DiskInput`]'s fields in order), so that `∂f/∂t = (∂f/∂d) ḋ`.
    pub disk: [[f64; 6]; STATES],
    /// `∂V/∂x` (V per SI state unit) of the unclipped control voltage:
    /// the error estimate holds the voltage's error too.
    pub volt: [f64; STATES],
}

/// A stage matrix `(I - γ h J)⁻¹` (SI: entry `(i, j)` in units of state
/// `i` per state `j`).
pub type StageMatrix = [[f64; STATES]; STATES];

impl LinearPart {
    /// No linear part: `J = 0`, the method explicit (a run without an
    /// equilibrium to linearise about).
    pub const NONE: LinearPart = LinearPart {
        jac: [[0.0; STATES]; STATES],
        scale: [1.0; STATES],
        disk: [[0.0; 6]; STATES],
        volt: [0.0; STATES],
    };

    /// `∂f/∂t = (∂f/∂d) ḋ` for the disk inputs' rates `d_dot` (SI).
    #[inline(always)]
    pub fn time_derivative(&self, d_dot: &[f64; 6]) -> [f64; STATES] {
        std::array::from_fn(|i| (0..6).fold(0.0, |s, j| self.disk[i][j].mul_add(d_dot[j], s)))
    }

    /// `(I - γ_h J)⁻¹` for `gamma_h = γ h` (s), by Gauss–Jordan
    /// elimination with partial pivoting in scaled units; the identity
    /// where `I - γ h J` is singular.
    pub fn stage_matrix(&self, gamma_h: f64) -> StageMatrix {
        let g = gamma_h * 1e6;
        let mut a: [[f64; STATES]; STATES] =
            std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 1.0 } else { 0.0 } - g * self.jac[i][j]));
        let mut inv: [[f64; STATES]; STATES] =
            std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 1.0 } else { 0.0 }));
        for col in 0..STATES {
            let p = (col..STATES).max_by(|&r, &s| a[r][col].abs().total_cmp(&a[s][col].abs())).unwrap_or(col);
            if !(a[p][col].abs() > 0.0) {
                return std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 1.0 } else { 0.0 }));
            }
            a.swap(col, p);
            inv.swap(col, p);
            let d = 1.0 / a[col][col];
            for j in 0..STATES {
                a[col][j] *= d;
                inv[col][j] *= d;
            }
            for r in 0..STATES {
                if r != col && a[r][col] != 0.0 {
                    let f = a[r][col];
                    for j in 0..STATES {
                        a[r][j] -= f * a[col][j];
                        inv[r][j] -= f * inv[col][j];
                    }
                }
            }
        }
        std::array::from_fn(|i| std::array::from_fn(|j| inv[i][j] * self.scale[i] / self.scale[j]))
    }
}

/// `M v` for a stage matrix `m`.
#[inline(always)]
pub(crate) fn apply(m: &StageMatrix, v: &[f64; STATES]) -> [f64; STATES] {
    std::array::from_fn(|i| (0..STATES).fold(0.0, |s, j| m[i][j].mul_add(v[j], s)))
}

/// The disk inputs' secant rates over the step `h` (s) from `t` (s), as
/// [`DiskInput`]'s fields: the `ḋ` of `∂f/∂t` (any approximation keeps a
/// W-method's order; the secant follows the forcing over the step).
fn disk_secant(model: &RunModel, num: &Numerics, t: f64, h: f64) -> [f64; 6] {
    let fields = |d: DiskInput| [d.z_l, d.v_l, d.z_t, d.v_t, d.z_tip, d.v_tip];
    let (a, b) = (fields(num.disk_at(model, t)), fields(num.disk_at(model, t + h)));
    std::array::from_fn(|j| (b[j] - a[j]) / h)
}

/// One run of the continuous loop (no sensor noise) from `start` over
/// `num`'s duration by `method` with the linear part `linear`, as
/// [`super::embedded::simulate`] does with an explicit pair: a step lands on
/// every checkpoint `k · every` (s), the gap and voltage are recorded
/// there, and the step is at most `h_max` (s).
///
/// # Panics
/// If the run has a sampled loop.
#[allow(clippy::too_many_arguments)]
pub fn simulate<const S: usize>(
    model: &RunModel,
    num: &Numerics,
    start: &InitialState,
    method: &WMethod<S>,
    linear: &LinearPart,
    tol: &Tolerances,
    every: f64,
    h_max: f64,
) -> AdaptiveRun {
    assert!(model.digital_loop.is_none(), "the adaptive oracle covers the continuous loop");
    let tm = method.transformed();
    let t_end = num.end();
    let f = |t: f64, x: &[f64; STATES]| model.rhs(x, &num.disk_at(model, t), 0.0);
    let mut x = start.x;
    let mut t = 0.0f64;
    let (mut k0, aux) = f(0.0, &x);
    let mut run = AdaptiveRun::started(&aux);
    let mut rec = Recorder::new(model, num, &x, &aux, every);
    let mut ctl = StepControl::new(tm.error_order, h_max);
    let mut matrices: Vec<Option<StageMatrix>> = vec![None; LAST_RUNG + 1];
    while t < t_end * (1.0 - 1e-12) {
        let target = rec.next_check().min(t_end);
        // The step is the rung at or below the controller's, unless it lands.
        let k = rung(ctl.h);
        let lands = t + rung_step(k) >= target * (1.0 - 1e-12);
        let step = if lands { target - t } else { rung_step(k) };
        let m = if lands {
            linear.stage_matrix(tm.gamma * step)
        } else {
            *matrices[k].get_or_insert_with(|| linear.stage_matrix(tm.gamma * step))
        };
        let ft = linear.time_derivative(&disk_secant(model, num, t, step));
        let mut u = [[0.0; STATES]; S];
        for s in 0..S {
            let xs: [f64; STATES] = std::array::from_fn(|i| (0..s).fold(x[i], |v, j| tm.a[s][j].mul_add(u[j][i], v)));
            let fs = if s == 0 { k0 } else { f(t + tm.nodes[s] * step, &xs).0 };
            let tw = tm.time_weights[s] * step;
            let r: [f64; STATES] = std::array::from_fn(|i| {
                (0..s).fold(tw.mul_add(ft[i], fs[i]), |v, j| (tm.c[s][j] / step).mul_add(u[j][i], v))
            });
            let mr = apply(&m, &r);
            u[s] = std::array::from_fn(|i| tm.gamma * step * mr[i]);
        }
        run.rhs_evaluations += (S - 1) as u64;
        let mut x_new = x;
        let mut err2 = 0.0;
        for i in 0..STATES {
            let (v, e) =
                (0..S).fold((x[i], 0.0), |(v, e), j| (tm.m[j].mul_add(u[j][i], v), tm.e[j].mul_add(u[j][i], e)));
            x_new[i] = v;
            let sc = tol.atol[i] + tol.rtol * x[i].abs().max(v.abs());
            err2 += (e / sc) * (e / sc);
        }
        let ev: f64 = (0..STATES).map(|i| linear.volt[i] * (0..S).fold(0.0, |e, j| tm.e[j].mul_add(u[j][i], e))).sum();
        let err = (err2 / STATES as f64 + (ev / tol.atol_v) * (ev / tol.atol_v)).sqrt();
        match ctl.decide(&mut run, err, x_new.iter().all(|v| v.is_finite()), step, lands) {
            Verdict::Diverged => break,
            Verdict::Retry => continue,
            Verdict::Accept => {}
        }
        let t0 = t;
        t += step;
        x = x_new;
        let (k_end, a) = f(t, &x);
        k0 = k_end;
        run.rhs_evaluations += 1;
        rec.accept(&mut run, (model, num), (t0, t, step), &x, &a, lands, target);
    }
    run.stats = rec.finish();
    run
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transformed coefficients give back the published method: the
    /// same stability function at a few points (`J` exact).
    #[test]
    fn the_transformed_method_is_the_published_one() {
        let tm = ROS34PW2.transformed();
        // R(z) of the transformed form on y' = λy, J = λ.
        let r = |z: f64| {
            let mut u = [0.0; 4];
            for s in 0..4 {
                let xs = 1.0 + (0..s).map(|j| tm.a[s][j] * u[j]).sum::<f64>();
                let rr = z * xs + (0..s).map(|j| tm.c[s][j] * u[j]).sum::<f64>();
                u[s] = tm.gamma * rr / (1.0 - tm.gamma * z);
            }
            1.0 + (0..4).map(|j| tm.m[j] * u[j]).sum::<f64>()
        };
        for z in [-0.1, -1.0, -10.0, -1e3] {
            let want = ROS34PW2.amplification2((z, 0.0), 1.0).sqrt();
            assert!((r(z).abs() - want).abs() < 1e-12, "z {z}: {} against {want}", r(z));
        }
        // Stiffly accurate: the last stage time is the step's end.
        assert!((tm.nodes[3] - 1.0).abs() < 1e-15);
    }

    /// Order 3 for any `J`: on `y' = -y² + sin t` with `J` a wrong
    /// constant, halving the step divides the error by about 8.
    #[test]
    fn the_method_is_of_order_3_whatever_its_jacobian() {
        let tm = ROS34PW2.transformed();
        let solve = |n: usize, jac: f64| {
            let (mut y, h) = (1.0f64, 1.0 / n as f64);
            let f = |t: f64, y: f64| -y * y + t.sin();
            for step in 0..n {
                let t = step as f64 * h;
                let m = 1.0 / (1.0 - tm.gamma * h * jac);
                let mut u = [0.0; 4];
                for s in 0..4 {
                    let xs = y + (0..s).map(|j| tm.a[s][j] * u[j]).sum::<f64>();
                    let r = f(t + tm.nodes[s] * h, xs) + (0..s).map(|j| tm.c[s][j] / h * u[j]).sum::<f64>();
                    u[s] = tm.gamma * h * m * r;
                }
                y += (0..4).map(|j| tm.m[j] * u[j]).sum::<f64>();
            }
            y
        };
        for jac in [0.0, -1.0, -7.0, 3.0] {
            let exact = solve(8192, jac);
            let (e1, e2) = ((solve(64, jac) - exact).abs(), (solve(128, jac) - exact).abs());
            let order = (e1 / e2).log2();
            assert!((order - 3.0).abs() < 0.3, "J = {jac}: observed order {order:.2} ({e1:e}, {e2:e})");
        }
    }

    /// A-stable (and with `J̃ = αJ` for α in [1, 2]), L-stable (|R(-∞)|
    /// near 0) at α = 1, the ladder's case; α below 1/2 is not A-stable.
    #[test]
    fn the_method_is_l_stable() {
        let worst = |ratio: f64| {
            let mut w = 0.0f64;
            for i in 0..200 {
                let r = 10f64.powf(-2.0 + i as f64 * 0.03);
                for a in 0..=40 {
                    let th = std::f64::consts::FRAC_PI_2 * (1.0 + a as f64 / 40.0);
                    w = w.max(ROS34PW2.amplification2((r * th.cos(), r * th.sin()), ratio));
                }
            }
            w.sqrt()
        };
        for ratio in [1.0, 2f64.powf(0.25), 1.5, 2.0] {
            assert!(worst(ratio) <= 1.0 + 1e-9, "ratio {ratio}: |R| up to {}", worst(ratio));
        }
        assert!(ROS34PW2.amplification2((-1e8, 0.0), 1.0).sqrt() < 1e-4);
        assert!(worst(0.4) > 1.5, "ratio 0.4: {}", worst(0.4));
    }

    #[test]
    fn a_step_takes_the_rung_at_or_below_it() {
        for h in [1e-6, 9.9e-7, 3.3e-7, 1.7e-7, 4.2e-8, 1e-9, 1e-12] {
            let k = rung(h);
            let ratio = h / rung_step(k);
            assert!((1.0 - 1e-12..2f64.powf(0.25)).contains(&ratio), "{h:e}: rung {k}, ratio {ratio}");
        }
        assert_eq!(rung(2e-6), 0);
        assert_eq!(rung(1e-30), LAST_RUNG);
        assert_eq!(rung(f64::NAN), 0);
    }

    /// A mode of 0.2 % damping at 330 kHz (the paper physics' closed loop)
    /// needs steps of tens of ns to keep its decay; one of 5 % at 70 kHz
    /// and the observer's well damped poles do not bound the step.
    #[test]
    fn the_fidelity_step_follows_the_least_damped_mode() {
        let mode = |f_hz: f64, zeta: f64| {
            let w = 2.0 * std::f64::consts::PI * f_hz;
            (-zeta * w, w * (1.0 - zeta * zeta).sqrt())
        };
        let light = ROS34PW2.fidelity_step(&[mode(330e3, 0.002)]);
        assert!(light > 1e-8 && light < 1e-7, "{light:e}");
        let damped = ROS34PW2.fidelity_step(&[mode(70e3, 0.05)]);
        assert!(damped > 2e-7, "{damped:e}");
        assert_eq!(ROS34PW2.fidelity_step(&[mode(20e6, 0.7), mode(5e6, 0.7)]), f64::INFINITY);
        // Checked against the rule itself just beyond the bound.
        let (re, im) = mode(330e3, 0.002);
        let h = light / 0.97;
        let rate = 0.5 * ROS34PW2.amplification2((re * h, im * h), 1.0).ln() / h;
        assert!((rate - re).abs() > (0.01 * re.abs()).max(10.0));
    }

    /// The stage matrix inverts `I - γhJ`, in SI, on a badly scaled `J`.
    #[test]
    fn the_stage_matrix_inverts() {
        let mut lin = LinearPart::NONE;
        let mut seed = 7u64;
        for i in 0..STATES {
            lin.scale[i] = 10f64.powi((i as i32 % 5) * 3 - 9);
            for j in 0..STATES {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                lin.jac[i][j] = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10.0;
            }
        }
        let gh = 3e-8;
        let m = lin.stage_matrix(gh);
        // (I - γhJ_SI) M = I, with J_SI = D J D⁻¹ · 1e6.
        for i in 0..STATES {
            for j in 0..STATES {
                let mut v = m[i][j];
                for k in 0..STATES {
                    let j_si = lin.jac[i][k] * lin.scale[i] / lin.scale[k] * 1e6;
                    v -= gh * j_si * m[k][j];
                }
                let want = if i == j { 1.0 } else { 0.0 };
                let size = lin.scale[i] / lin.scale[j];
                assert!((v - want).abs() < 1e-9 * size.max(1.0), "({i}, {j}): {v}");
            }
        }
    }
}
