//! The matrix functions of the exponential method ([`super::ETD3`]): `φ_k`
//! of a run's scaled, balanced linearisation by a Taylor series at a
//! scaled-down step and doublings, the step matrices the stages take, and
//! a run's ladder of them (a long rung the doubling of the rung of half its
//! step).

// Matrix loops index several arrays by the same row and column.
#![allow(clippy::needless_range_loop)]

use crate::integrate::rosenbrock::{rung_step, LinearPart, StageMatrix};
use crate::integrate::system::STATES;
use crate::model::linear::balance;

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
}
