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

use super::embedded::{AdaptiveRun, Recorder, StepControl, Verdict};
use super::numerics::{Numerics, Tolerances};
use super::rosenbrock::{rung, rung_step, LinearPart, StageMatrix};
use super::start::InitialState;
use super::system::{RunModel, STATES};
use crate::model::linear::balance;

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

/// One step's matrices (SI: entry `(i, j)` in units of state `i` per unit
/// of rate `j` times seconds), each the product the stages take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepMatrices {
    /// `(h/3) φ₁(hN/3)`: `U₂ = x + p2 f₁`.
    pub p2: StageMatrix,
    /// `(2h/3) φ₁(2hN/3)`.
    pub p3: StageMatrix,
    /// `(4h/3) φ₂(2hN/3)`: `U₃ = x + p3 f₁ + q3 D₂`.
    pub q3: StageMatrix,
    /// `h φ₁(hN)`.
    pub p: StageMatrix,
    /// `h (6φ₂ - 18φ₃)(hN)`: the weight of `D₂` in `x₁` and in the error.
    pub b2: StageMatrix,
    /// `h (9φ₃ - 3φ₂/2)(hN)`: `x₁ = x + p f₁ + b2 D₂ + b3 D₃`.
    pub b3: StageMatrix,
    /// `h (-φ₂ + 9φ₃ - 27φ₄)(hN)`: the error `e (D₄ - 3D₃ + 3D₂)`.
    pub e: StageMatrix,
}

/// A matrix of the linear part's size.
type Mat = [[f64; STATES]; STATES];

/// `1/n!` for `n` up to 20.
const INV_FACTORIAL: [f64; 21] = {
    let mut f = [1.0; 21];
    let mut n = 1;
    while n < 21 {
        f[n] = f[n - 1] / n as f64;
        n += 1;
    }
    f
};

/// Terms of the Taylor series of `φ_k` at a matrix of norm at most 1/2
/// (the first left out is below `2⁻¹³/17! ≈ 3e-19` of the sum).
const TAYLOR_TERMS: usize = 12;

/// `a b`, each entry's sum over `k` in order (plain products and sums, not
/// `mul_add`: this runs once per step size, compiled for the baseline
/// level, where `mul_add` is a library call).
fn mul(a: &Mat, b: &Mat) -> Mat {
    let mut c = [[0.0; STATES]; STATES];
    for i in 0..STATES {
        for k in 0..STATES {
            let aik = a[i][k];
            for j in 0..STATES {
                c[i][j] += aik * b[k][j];
            }
        }
    }
    c
}

/// `a + c I`.
fn plus_identity(mut a: Mat, c: f64) -> Mat {
    for i in 0..STATES {
        a[i][i] += c;
    }
    a
}

/// `φ_0…φ_{K-1}` at `2B` from those at `B` (they commute):
/// `φ_k(2B) = 2⁻ᵏ [φ_0(B) φ_k(B) + Σ_{j=1..k} φ_j(B)/(k-j)!]`
/// (Skaflestad & Wright, "The scaling and modified squaring method for
/// matrix functions related to the exponential", *Appl. Numer. Math.* 59
/// (2009) 783–799).
fn double<const K: usize>(set: &[Mat; K]) -> [Mat; K] {
    std::array::from_fn(|k| {
        let mut m = mul(&set[0], &set[k]);
        for j in 1..=k {
            for i in 0..STATES {
                for c in 0..STATES {
                    m[i][c] += set[j][i][c] * INV_FACTORIAL[k - j];
                }
            }
        }
        let scale = (-(k as f64)).exp2();
        m.map(|row| row.map(|v| v * scale))
    })
}

/// `φ_0(zJ)…φ_{K-1}(zJ)` (scaled units) for the scaled Jacobian `jac`
/// (1/µs) and `z` (µs): the Taylor series of `φ_{K-1}` at `B = zJ/2ˢ`
/// (`‖B‖₁ ≤ 1/2`), `φ_j(B) = B φ_{j+1}(B) + I/j!` down to `φ_0`, then `s`
/// doublings ([`double`]).
fn phis<const K: usize>(jac: &Mat, z: f64) -> [Mat; K] {
    let k = K - 1;
    let norm = (0..STATES).map(|j| (0..STATES).map(|i| (z * jac[i][j]).abs()).sum::<f64>()).fold(0.0, f64::max);
    let s = if norm > 0.5 { (norm / 0.5).log2().ceil() as i32 } else { 0 };
    let scale = z * (-(s as f64)).exp2();
    let b: Mat = jac.map(|row| row.map(|v| v * scale));
    let mut top = plus_identity([[0.0; STATES]; STATES], INV_FACTORIAL[TAYLOR_TERMS + k]);
    for j in (0..TAYLOR_TERMS).rev() {
        top = plus_identity(mul(&b, &top), INV_FACTORIAL[j + k]);
    }
    let mut set = [top; K];
    for j in (0..k).rev() {
        set[j] = plus_identity(mul(&b, &set[j + 1]), INV_FACTORIAL[j]);
    }
    for _ in 0..s {
        set = double(&set);
    }
    set
}

/// A linear part balanced for its matrix functions: `D⁻¹ J D` (scaled
/// units) by powers of two (exact), so that the scaling's norm is near the
/// spectral radius (the high-gain observer's rows are strongly
/// non-normal), with `D` and the state scales, to return SI matrices.
#[derive(Clone, Copy, Debug)]
struct Balanced {
    jac: Mat,
    /// `d_i · scale_i`: SI entry `(i, j)` is the balanced one times `to_si[i] / to_si[j]`.
    to_si: [f64; STATES],
}

impl Balanced {
    /// `linear` balanced; a linear part with a non-finite entry is `N = 0`
    /// (the method explicit).
    fn new(linear: &LinearPart) -> Self {
        let finite = linear.jac.iter().flatten().all(|v| v.is_finite());
        let mut flat = [0.0; STATES * STATES];
        for (f, &v) in flat.iter_mut().zip(linear.jac.iter().flatten()) {
            *f = if finite { v } else { 0.0 };
        }
        let d = balance(STATES, &mut flat);
        Balanced {
            jac: std::array::from_fn(|i| std::array::from_fn(|j| flat[i * STATES + j])),
            to_si: std::array::from_fn(|i| d[i] * linear.scale[i]),
        }
    }

    /// The step matrices of `h` (s) from the φ functions at `h/3` (`third`,
    /// `φ_0…φ_2`), `2h/3` (`two_thirds`) and `h` (`whole`, `φ_0…φ_4`), in SI.
    fn matrices(&self, h: f64, third: &[Mat; 3], two_thirds: &[Mat; 3], whole: &[Mat; 5]) -> StepMatrices {
        let (s2, s3, s1) = (third, two_thirds, whole);
        let zero = [[0.0; STATES]; STATES];
        let mut m = StepMatrices { p2: zero, p3: zero, q3: zero, p: zero, b2: zero, b3: zero, e: zero };
        for i in 0..STATES {
            for j in 0..STATES {
                let r = h * self.to_si[i] / self.to_si[j];
                let (f2, f3, f4) = (s1[2][i][j], s1[3][i][j], s1[4][i][j]);
                m.p2[i][j] = r * (s2[1][i][j] / 3.0);
                m.p3[i][j] = r * (2.0 * s3[1][i][j] / 3.0);
                m.q3[i][j] = r * (4.0 * s3[2][i][j] / 3.0);
                m.p[i][j] = r * s1[1][i][j];
                m.b2[i][j] = r * (6.0 * f2 - 18.0 * f3);
                m.b3[i][j] = r * (9.0 * f3 - 1.5 * f2);
                m.e[i][j] = r * (-f2 + 9.0 * f3 - 27.0 * f4);
            }
        }
        m
    }
}

impl StepMatrices {
    /// The matrices of step `h` (s) on the linear part `linear`, by their
    /// series (a landing step's own; the ladder's rungs come from
    /// [`MatrixLadder`]). A linear part with a non-finite entry gives the
    /// matrices of `N = 0` (the method explicit).
    pub fn new(linear: &LinearPart, h: f64) -> Self {
        let b = Balanced::new(linear);
        let z = h * 1e6;
        let third = phis::<3>(&b.jac, z / 3.0);
        b.matrices(h, &third, &double(&third), &phis::<5>(&b.jac, z))
    }
}

/// The rung from which the ladder's matrices are computed by their series
/// (rungs `BASE_RUNG..BASE_RUNG + 4`, one per rung of an octave, 7.4–4.4
/// ns); every longer rung `k` is the doubling of rung `k + 4` (half its
/// step): 8 products of 13 × 13 matrices instead of about 100. **Chosen**:
/// the runs measured step from about 1 µs down to 30 ns, and a base's
/// series is cheap at a short step (few doublings inside it).
pub const BASE_RUNG: usize = 28;

/// Rungs a [`MatrixLadder`] holds: `0..BASE_RUNG + 4`; a shorter rung's
/// matrices come from their series each time ([`StepMatrices::new`]).
pub const LADDER_RUNGS: usize = BASE_RUNG + 4;

/// One rung's matrices and the φ functions its doubling takes: at a third
/// of its step (those at two thirds are the next rung's third) and at the
/// whole step.
#[derive(Clone, Copy, Debug)]
struct Rung {
    matrices: StepMatrices,
    third: [Mat; 3],
    whole: [Mat; 5],
}

/// One run's step matrices on the rungs of the ladder, each computed when
/// first needed: a rung at or below [`BASE_RUNG`]'s step by its series, a
/// longer one as the doubling of the rung of half its step (computed first
/// the same way). So a rung's matrices depend on the run and the rung
/// only, whatever was asked before. Its storage (about 20 KB per rung) is
/// allocated once and reused by [`Self::reset`].
#[derive(Clone, Debug)]
pub struct MatrixLadder {
    balanced: Balanced,
    filled: [bool; LADDER_RUNGS],
    rungs: Vec<Rung>,
    /// Rungs computed by their series and by doubling, for measurement.
    pub computed: (u32, u32),
}

impl MatrixLadder {
    /// No rung computed yet, for `linear`.
    pub fn new(linear: &LinearPart) -> Self {
        let zero = [[0.0; STATES]; STATES];
        let empty = StepMatrices { p2: zero, p3: zero, q3: zero, p: zero, b2: zero, b3: zero, e: zero };
        MatrixLadder {
            balanced: Balanced::new(linear),
            filled: [false; LADDER_RUNGS],
            rungs: vec![Rung { matrices: empty, third: [zero; 3], whole: [zero; 5] }; LADDER_RUNGS],
            computed: (0, 0),
        }
    }

    /// Forget every rung: the ladder of `linear` from now on.
    pub fn reset(&mut self, linear: &LinearPart) {
        self.balanced = Balanced::new(linear);
        self.filled = [false; LADDER_RUNGS];
        self.computed = (0, 0);
    }

    /// The matrices of rung `k` ([`rung_step`]), `k < LADDER_RUNGS`.
    pub fn rung(&mut self, k: usize) -> &StepMatrices {
        self.fill(k);
        &self.rungs[k].matrices
    }

    /// Compute rung `k` (and the shorter rungs it doubles) if not yet done.
    fn fill(&mut self, k: usize) {
        if self.filled[k] {
            return;
        }
        let (h, b) = (rung_step(k), self.balanced);
        let (third, whole) = if k >= BASE_RUNG {
            self.computed.0 += 1;
            let z = h * 1e6;
            (phis::<3>(&b.jac, z / 3.0), phis::<5>(&b.jac, z))
        } else {
            self.fill(k + 4);
            self.computed.1 += 1;
            let half = &self.rungs[k + 4];
            (double(&half.third), double(&half.whole))
        };
        let matrices = b.matrices(h, &third, &double(&third), &whole);
        self.rungs[k] = Rung { matrices, third, whole };
        self.filled[k] = true;
    }
}

/// `N` in SI (1/s) of the linear part `linear` (`0` where it is not finite).
pub fn linear_si(linear: &LinearPart) -> StageMatrix {
    let finite = linear.jac.iter().flatten().all(|v| v.is_finite());
    std::array::from_fn(|i| {
        std::array::from_fn(|j| if finite { linear.jac[i][j] * 1e6 * linear.scale[i] / linear.scale[j] } else { 0.0 })
    })
}

/// `M v`.
#[inline(always)]
fn apply(m: &StageMatrix, v: &[f64; STATES]) -> [f64; STATES] {
    std::array::from_fn(|i| (0..STATES).fold(0.0, |s, j| m[i][j].mul_add(v[j], s)))
}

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

    /// The matrix functions of a diagonal `N` are the scalar functions.
    #[test]
    fn the_matrices_are_the_phi_functions() {
        let mut lin = LinearPart::NONE;
        let lambdas: [f64; STATES] = std::array::from_fn(|i| -(10f64.powf(i as f64 * 0.5 - 2.0)));
        for i in 0..STATES {
            lin.jac[i][i] = lambdas[i];
            lin.scale[i] = 10f64.powi(i as i32 % 4 - 2);
        }
        let h = 3e-7;
        let m = StepMatrices::new(&lin, h);
        let phi = |k: usize, z: f64| -> f64 {
            // φ_k(z) = Σ z^j / (j + k)! for small |z|, else the recurrence.
            if z.abs() < 2.0 {
                (0..40).map(|j| z.powi(j as i32) / (1..=j + k).map(|v| v as f64).product::<f64>()).sum()
            } else {
                let mut p = z.exp();
                let mut fact = 1.0;
                for j in 0..k {
                    p = (p - 1.0 / fact) / z;
                    fact *= (j + 1) as f64;
                }
                p
            }
        };
        for i in 0..STATES {
            let z = lambdas[i] * h * 1e6;
            let close = |got: f64, want: f64, what: &str| {
                // Relative, and absolute on the sums' terms (each at most about 18h).
                assert!((got - want).abs() <= 1e-12 * want.abs() + 2e-11 * h, "{i} {what}: {got:e} against {want:e}");
            };
            close(m.p2[i][i], h / 3.0 * phi(1, z / 3.0), "p2");
            close(m.p3[i][i], 2.0 * h / 3.0 * phi(1, 2.0 * z / 3.0), "p3");
            close(m.q3[i][i], 4.0 * h / 3.0 * phi(2, 2.0 * z / 3.0), "q3");
            close(m.p[i][i], h * phi(1, z), "p");
            close(m.b2[i][i], h * (6.0 * phi(2, z) - 18.0 * phi(3, z)), "b2");
            close(m.b3[i][i], h * (9.0 * phi(3, z) - 1.5 * phi(2, z)), "b3");
            close(m.e[i][i], h * (-phi(2, z) + 9.0 * phi(3, z) - 27.0 * phi(4, z)), "e");
            for j in 0..STATES {
                if j != i {
                    assert_eq!(m.p[i][j], 0.0);
                }
            }
        }
    }

    /// The φ functions of a full, stiff matrix agree with nalgebra's
    /// exponential of the augmented matrix `[[zJ, I, 0], [0, 0, I], [0, 0, 0]]`,
    /// whose first block row is `e^{zJ}, φ₁(zJ), φ₂(zJ)`.
    #[test]
    fn the_phi_functions_agree_with_an_augmented_exponential() {
        let mut seed = 11u64;
        let mut jac = [[0.0; STATES]; STATES];
        for i in 0..STATES {
            for j in 0..STATES {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                jac[i][j] = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 20.0;
            }
            jac[i][i] -= 60.0;
        }
        for z in [1e-3, 0.1, 0.3, 1.0] {
            let ours = phis::<3>(&jac, z);
            let n = 3 * STATES;
            let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
            for i in 0..STATES {
                for j in 0..STATES {
                    a[(i, j)] = z * jac[i][j];
                }
                a[(i, STATES + i)] = 1.0;
                a[(STATES + i, 2 * STATES + i)] = 1.0;
            }
            let e = a.exp();
            for (k, m) in ours.iter().enumerate() {
                let size = (0..STATES)
                    .flat_map(|i| (0..STATES).map(move |j| (i, j)))
                    .map(|(i, j)| m[i][j].abs())
                    .fold(0.0, f64::max);
                for i in 0..STATES {
                    for j in 0..STATES {
                        let want = e[(i, k * STATES + j)];
                        assert!(
                            (m[i][j] - want).abs() <= 1e-11 * size,
                            "z {z} φ{k} ({i}, {j}): {} against {want}",
                            m[i][j]
                        );
                    }
                }
            }
        }
    }

    /// A doubled rung is the rung computed by its series, to round-off,
    /// on a run-like stiff, badly scaled linear part; and it does not
    /// depend on which rungs were asked for before.
    #[test]
    fn the_ladder_doubles_to_the_series() {
        let mut lin = LinearPart::NONE;
        let mut seed = 5u64;
        for i in 0..STATES {
            lin.scale[i] = 10f64.powi((i as i32 % 4) * 3 - 9);
            for j in 0..STATES {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                lin.jac[i][j] = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 8.0;
            }
            lin.jac[i][i] -= 30.0;
        }
        let mut up = MatrixLadder::new(&lin);
        let mut down = MatrixLadder::new(&lin);
        for k in (0..BASE_RUNG + 4).rev() {
            up.rung(k);
        }
        for k in [3, 17, 9, 30, 0] {
            let (a, b) = (*up.rung(k), *down.rung(k));
            let own = StepMatrices::new(&lin, rung_step(k));
            assert_eq!(a, b, "rung {k}: the order of the requests matters");
            for (name, x, y) in [("p", a.p, own.p), ("b2", a.b2, own.b2), ("e", a.e, own.e), ("q3", a.q3, own.q3)] {
                for i in 0..STATES {
                    let size = (0..STATES).map(|j| (y[i][j] * lin.scale[j]).abs()).fold(0.0, f64::max);
                    for j in 0..STATES {
                        let diff = ((x[i][j] - y[i][j]) * lin.scale[j]).abs();
                        assert!(diff <= 1e-10 * size, "rung {k} {name} ({i}, {j}): {} against {}", x[i][j], y[i][j]);
                    }
                }
            }
        }
        assert_eq!(up.computed, (4, BASE_RUNG as u32));
    }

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
