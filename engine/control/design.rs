//! Controller design on a set of design parameters (docs/model.md §8): the A matrix of
//! paper Eq. 9, its modes, and observer gains `L` by pole placement (Ackermann
//! in scaled units), verified by an eigen-decomposition of `A - L C`.

use nalgebra::{Complex, DMatrix, DVector, Matrix6, SMatrix, Vector6};

use super::settings::{ControllerSettings, Law};
use super::terms::LawTerms;
use crate::model::linear::{balanced_eigenvalues, eigenvalues, modes_of, Mode};
use crate::model::params::ShortRange;
use crate::model::Plant;

/// Largest accepted relative error between a requested and a placed pole.
pub const POLE_TOLERANCE: f64 = 1e-9;

/// Why a controller could not be designed.
#[derive(Clone, Debug, thiserror::Error, PartialEq)]
pub enum DesignError {
    /// The pair (A, C) is not observable from the gap measurement.
    #[error("the design plant is not observable from the gap (observability matrix is singular)")]
    NotObservable,
    /// The design plant does not have three underdamped modes to place poles on.
    #[error("the design plant has {found} underdamped modes, 3 are needed for the observer poles")]
    Modes {
        /// Modes found.
        found: usize,
    },
    /// A placed pole is off its target.
    #[error(
        "observer pole placement failed: wanted {want_re:.6e}{want_im:+.6e}j rad/s, \
         A - LC has {got_re:.6e}{got_im:+.6e}j (relative error {rel:.2e} > {tol:.0e})"
    )]
    Placement {
        /// Real part of the requested pole (rad/s).
        want_re: f64,
        /// Imaginary part of the requested pole (rad/s).
        want_im: f64,
        /// Real part of the nearest eigenvalue of A - LC (rad/s).
        got_re: f64,
        /// Imaginary part of the nearest eigenvalue of A - LC (rad/s).
        got_im: f64,
        /// Relative error.
        rel: f64,
        /// The tolerance it exceeds (relative).
        tol: f64,
    },
}

/// State scaling to nm, nm/µs, µrad, µrad/µs for design-time algebra.
const SCALE: [f64; 6] = [1e9, 1e3, 1e6, 1.0, 1e9, 1e3];
/// Time unit of the scaled system (s).
const TAU: f64 = 1e-6;

/// A designed controller: the model it is built on, its observer gains and the
/// sliding-mode constants, all SI.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerDesign {
    /// `A` of Eq. 9 on the design parameters (1/s, 1/s²).
    pub a: Matrix6<f64>,
    /// Observer gain `L` (Eq. 10).
    pub l_gain: Vector6<f64>,
    /// Design tip mass `m` (kg), in `B = [0,…,-1/m]`.
    pub m: f64,
    /// `B` of the design plant for `u = -F_u`: `[0, r/M, 0, -r l/I_θ, 0, -1/m]`,
    /// `r` = 1 when the actuator reacts on the body (docs/model.md §13), else 0.
    pub b: Vector6<f64>,
    /// Design actuator gain `gᵈ` (N/V).
    pub g: f64,
    /// Design gap `FH0ᵈ` (m).
    pub fh0: f64,
    /// Design short-range constants (the run's bias is applied per run).
    pub forces: ShortRange,
    /// Saturation gap of the force model (m).
    pub h_contact: f64,
    /// Sliding-surface slope λ and reaching rate η (rad/s), amplifier limit (V), assumed bias (V).
    pub settings: ControllerSettings,
    /// Modes of `A` (the design plant), by frequency.
    pub plant_modes: Vec<Mode>,
    /// Placed observer poles (rad/s), as requested, `(re, im)`.
    pub observer_poles: Vec<(f64, f64)>,
    /// Eigenvalues of `A - L C` (rad/s), matched to `observer_poles`.
    pub observer_eigenvalues: Vec<(f64, f64)>,
    /// The law's coefficients ([`LawTerms`]); for the disturbance observer
    /// `l_gain` and the poles are those of the 7-state extended observer.
    pub terms: LawTerms,
}

/// `A` of paper Eq. 9 for the plant `p`, centre pad at `k(FH0)`, `c(FH0)`.
pub fn a_matrix(p: &Plant) -> Matrix6<f64> {
    let fh0_nm = p.fh0 * 1e9;
    let (k, c) = (p.air.stiffness(fh0_nm), p.air.damping(fh0_nm));
    let (kc, cc, l) = (p.cantilever.k_c, p.c_c, p.l);
    let (m_b, i_t, m) = (p.m_body, p.inertia, p.cantilever.m);
    let (kt, ct, kl, cl, dl, dt) = (p.k_t, p.c_t, p.k_l, p.c_l, p.d_l, p.d_t);
    #[rustfmt::skip]
    let a = Matrix6::new(
        0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
        -(kt + kl + kc) / m_b, -(ct + cl + cc) / m_b, -(-dt * kt + dl * kl - l * kc) / m_b,
            -(-dt * ct + dl * cl - l * cc) / m_b, kc / m_b, cc / m_b,
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        -(-dt * kt + dl * kl - l * kc) / i_t, -(-dt * ct + dl * cl - l * cc) / i_t,
            -(dt * dt * kt + dl * dl * kl + l * l * kc) / i_t,
            -(dt * dt * ct + dl * dl * cl + l * l * cc) / i_t, -l * kc / i_t, -l * cc / i_t,
        0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        kc / m, cc / m, -l * kc / m, -l * cc / m, -(k + kc) / m, -(c + cc) / m,
    );
    a
}

/// `B` of the plant `p` for the paper's input `u = -F_u` (Eq. 9, with the
/// actuator's reaction on the body of docs/model.md §13).
pub fn b_vector(p: &Plant) -> Vector6<f64> {
    Vector6::new(0.0, p.reaction / p.m_body, 0.0, -p.reaction * p.l / p.inertia, 0.0, -1.0 / p.cantilever.m)
}

fn scaled(a: &Matrix6<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| a[(i, j)] * SCALE[i] / SCALE[j] * TAU)
}

/// Eigenvalues (rad/s) of a 6×6 SI system matrix, computed in scaled units.
fn eig6(a: &Matrix6<f64>) -> Vec<(f64, f64)> {
    let s = scaled(a);
    eigenvalues(6, |i, j| s[(i, j)]).into_iter().map(|(re, im)| (re / TAU, im / TAU)).collect()
}

impl ControllerDesign {
    /// Design on plant `p` (whose parameters are the design parameters) with
    /// force constants `forces` and `settings` (docs/model.md §8).
    pub fn new(p: &Plant, forces: &ShortRange, settings: &ControllerSettings) -> Result<Self, DesignError> {
        let a = a_matrix(p);
        let plant_modes = modes_of(&eig6(&a));
        if plant_modes.len() != 3 {
            return Err(DesignError::Modes { found: plant_modes.len() });
        }
        let (kappa, zeta) = (settings.observer_kappa, settings.observer_zeta);
        let mut poles = Vec::with_capacity(6);
        for m in &plant_modes {
            let w = kappa * 2.0 * std::f64::consts::PI * m.freq_hz;
            let im = w * (1.0 - zeta * zeta).max(0.0).sqrt();
            poles.push((-zeta * w, im));
            poles.push((-zeta * w, -im));
        }
        let s = settings;
        let (l_gain, observer_eigenvalues, terms) = match s.law {
            Law::DisturbanceObserver => {
                poles.push((-s.disturbance_omega, 0.0));
                let (l_gain, l7, got) = place_extended(&a, &poles)?;
                let terms = LawTerms { a_e: l7, d_in: 1.0, z_scale: 1.0, ..LawTerms::default() };
                (l_gain, verify_poles(&poles, &got)?, terms)
            }
            law => {
                let l_gain = place_observer(&a, &poles)?;
                let closed = a - l_gain * Vector6::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0).transpose();
                let terms = match law {
                    Law::BoundaryLayer => LawTerms {
                        rho: s.switching_gain,
                        inv_phi: 1.0 / s.boundary_layer,
                        z_scale: 1.0,
                        ..LawTerms::default()
                    },
                    Law::Integral => LawTerms {
                        k_z: s.integral_omega * s.lambda,
                        a_y: 1.0,
                        z_scale: INTEGRAL_SCALE,
                        ..LawTerms::default()
                    },
                    _ => LawTerms { z_scale: 1.0, ..LawTerms::default() },
                };
                (l_gain, verify_poles(&poles, &observer_eigenvalues(6, |i| SCALE[i], |i, j| closed[(i, j)]))?, terms)
            }
        };
        Ok(ControllerDesign {
            a,
            l_gain,
            b: b_vector(p),
            m: p.cantilever.m,
            g: p.cantilever.g,
            fh0: p.fh0,
            forces: forces.clone(),
            h_contact: p.contact.h_contact,
            settings: settings.clone(),
            plant_modes,
            observer_poles: poles,
            observer_eigenvalues,
            terms,
        })
    }
}

/// Observer gain `L_s` (scaled units) for `A_s` and output `C = e_outᵀ`
/// with the requested `poles` (scaled units, in conjugate pairs, `+Im` first,
/// and real poles), by the eigenvector form of pole placement on the dual
/// system (the single-input case of Kautsky, Nichols & Van Dooren, "Robust
/// pole assignment in linear state feedback", *Int. J. Control* 41 (1985)).
///
/// With one output the gain is unique. The closed loop's characteristic
/// function is `det(sI - A) (1 + g(s))`, `g(s) = Lᵀ (sI - Aᵀ)⁻¹ c`, so each
/// pole `p` of multiplicity `m` gives `m` linear conditions on `L`:
/// `Lᵀ x₁ = -1`, `Lᵀ x_k = 0` for `k = 2..m`, with the Krylov chain
/// `x₁ = (pI - Aᵀ)⁻¹ c`, `x_{k+1} = (pI - Aᵀ)⁻¹ x_k` (the derivatives of `g`).
/// A complex pole gives the real and imaginary parts of each condition. It
/// avoids Ackermann's powers `A⁶` and the observability matrix: at κ = 12 on
/// the corrected physics the gain is within 1e-12 of a 60-digit Ackermann
/// gain, against 2e-10 for Ackermann in f64. `None` when the dual system is
/// singular (not observable) or a pole is an eigenvalue of `A`.
fn place_dual(s: &DMatrix<f64>, out: usize, poles: &[(f64, f64)]) -> Option<DVector<f64>> {
    let n = s.nrows();
    let shifted =
        |p: Complex<f64>| DMatrix::from_fn(n, n, |i, j| if i == j { p } else { Complex::new(0.0, 0.0) } - s[(j, i)]);
    // Distinct poles with their multiplicity, one per conjugate pair.
    let mut distinct: Vec<(Complex<f64>, usize)> = Vec::new();
    for &(re, im) in poles.iter().filter(|p| p.1 >= 0.0) {
        let p = Complex::new(re, im);
        match distinct.iter_mut().find(|(q, _)| (q - p).norm() <= 1e-12 * p.norm()) {
            Some((_, m)) => *m += 1,
            None => distinct.push((p, 1)),
        }
    }
    // A pair with Im = ±0 is a double real pole: both halves were kept above.
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n);
    for &(p, m) in &distinct {
        let lu = shifted(p).lu();
        let mut x = DVector::from_fn(n, |i, _| Complex::new(if i == out { 1.0 } else { 0.0 }, 0.0));
        for k in 0..m {
            x = lu.solve(&x)?;
            let target = if k == 0 { -1.0 } else { 0.0 };
            rows.push((x.iter().map(|v| v.re).collect(), target));
            if p.im != 0.0 {
                rows.push((x.iter().map(|v| v.im).collect(), 0.0));
            }
        }
    }
    if rows.len() != n {
        return None;
    }
    let x = DMatrix::from_fn(n, n, |i, j| rows[i].0[j]);
    let rhs = DVector::from_fn(n, |i, _| rows[i].1);
    let l = x.lu().solve(&rhs)?;
    l.iter().all(|v| v.is_finite()).then_some(l)
}

/// Observer gain `L` (SI) on the dual system in scaled units ([`place_dual`]),
/// `C = e₅ᵀ`.
fn place_observer(a: &Matrix6<f64>, poles: &[(f64, f64)]) -> Result<Vector6<f64>, DesignError> {
    let s = scaled(a);
    let sd = DMatrix::from_fn(6, 6, |i, j| s[(i, j)]);
    let ps: Vec<(f64, f64)> = poles.iter().map(|&(re, im)| (re * TAU, im * TAU)).collect();
    let ls = place_dual(&sd, 4, &ps).ok_or(DesignError::NotObservable)?;
    // Back to SI: x̂' ⊃ L e with e in m; scaled e_s = 1e9 e.
    Ok(Vector6::from_fn(|i, _| ls[i] / SCALE[i] * SCALE[4] / TAU))
}

/// The eigenvalues (rad/s) of an observer's error dynamics `A - L C` (SI,
/// `n × n`), found to the [`POLE_TOLERANCE`]: balanced QR
/// ([`balanced_eigenvalues`]) in scaled units, then each refined by Newton's
/// method on `det(sI - M)`, `s ← s - 1/tr((sI - M)⁻¹)`. A fast observer's
/// `A - L C` is far from normal; QR alone resolves its eigenvalues to ~2e-9,
/// the refinement to ~1e-12 (both against 60-digit eigenvalues at κ = 12).
fn observer_eigenvalues(n: usize, scale: impl Fn(usize) -> f64, m: impl Fn(usize, usize) -> f64) -> Vec<(f64, f64)> {
    let ms = DMatrix::from_fn(n, n, |i, j| m(i, j) * scale(i) / scale(j) * TAU);
    let refine = |(re, im): (f64, f64)| {
        let mut z = Complex::new(re, im);
        for _ in 0..8 {
            let shifted = DMatrix::from_fn(n, n, |i, j| if i == j { z } else { Complex::new(0.0, 0.0) } - ms[(i, j)]);
            let Some(inv) = shifted.try_inverse() else { break };
            let step = Complex::new(1.0, 0.0) / inv.trace();
            if !step.re.is_finite() || !step.im.is_finite() || step.norm() > 1e-3 * z.norm() {
                break;
            }
            z -= step;
            if step.norm() <= 1e-15 * z.norm() {
                break;
            }
        }
        (z.re / TAU, z.im / TAU)
    };
    let raw = balanced_eigenvalues(n, |i, j| ms[(i, j)]);
    // Newton converges to one root of a cluster from every start, so only an
    // isolated eigenvalue is refined; a cluster keeps QR's values, whose
    // mean is well conditioned (see `verify_poles`).
    let isolated = |k: usize| {
        let z = Complex::new(raw[k].0, raw[k].1);
        raw.iter().enumerate().all(|(j, &(re, im))| j == k || (Complex::new(re, im) - z).norm() > 1e-3 * z.norm())
    };
    (0..n).map(|k| if isolated(k) { refine(raw[k]) } else { (raw[k].0 / TAU, raw[k].1 / TAU) }).collect()
}

/// Scale of the integral law's state `∫y dt` (m·s) for the margin's Jacobian.
const INTEGRAL_SCALE: f64 = 1e-15;
/// Scaled unit of the disturbance state: m/s² in nm/µs².
const SCALE_D: f64 = 1e-3;

/// `L` (SI), `l₇` (1/s²) and the eigenvalues of `A_e - L_e C` (rad/s).
type ExtendedGains = (Vector6<f64>, f64, Vec<(f64, f64)>);

/// The extended-state observer (paper Eq. 10 with a seventh state `d̂`, the
/// lumped unmodelled acceleration of the tip: `x̂₆' ⊃ d̂`, `d̂' = l₇ e`):
/// Ackermann's formula on `A_e = [A e₆; 0 0]`, `C = e₅ᵀ`, for the six
/// observer poles and the real pole `poles[6]`, in scaled units. Returns the
/// gains `L` (SI), `l₇` (1/s²) and the eigenvalues of `A_e - L_e C` (rad/s).
fn place_extended(a: &Matrix6<f64>, poles: &[(f64, f64)]) -> Result<ExtendedGains, DesignError> {
    let scale = |i: usize| if i < 6 { SCALE[i] } else { SCALE_D };
    let mut ae = SMatrix::<f64, 7, 7>::zeros();
    for i in 0..6 {
        for j in 0..6 {
            ae[(i, j)] = a[(i, j)];
        }
    }
    ae[(5, 6)] = 1.0;
    let s = DMatrix::from_fn(7, 7, |i, j| ae[(i, j)] * scale(i) / scale(j) * TAU);
    let ps: Vec<(f64, f64)> = poles.iter().map(|&(re, im)| (re * TAU, im * TAU)).collect();
    let ls = place_dual(&s, 4, &ps).ok_or(DesignError::NotObservable)?;
    let l: Vec<f64> = (0..7).map(|i| ls[i] / scale(i) * SCALE[4] / TAU).collect();
    let mut closed = ae;
    for i in 0..7 {
        closed[(i, 4)] -= l[i];
    }
    let got = observer_eigenvalues(7, scale, |i, j| closed[(i, j)]);
    Ok((Vector6::from_fn(|i, _| l[i]), l[6], got))
}

/// Tolerance for a cluster of coincident poles, and the cap for close ones.
pub const CLUSTER_TOLERANCE: f64 = 1e-6;

/// Requested poles closer than this (relative) form one cluster (ζ = 1 gives
/// a double real pole per mode).
const CLUSTER: f64 = 1e-6;

/// Match each requested pole to the nearest unused eigenvalue; fail above
/// [`POLE_TOLERANCE`] relative error for poles at least 30 % apart, more for
/// closer ones (at most [`CLUSTER_TOLERANCE`]). A cluster of `k` coincident requested
/// poles `p` (a Jordan block: its eigenvalues split by the square root of any
/// rounding) is checked by the well-conditioned symmetric functions of its
/// matched eigenvalues `λᵢ`: the mean, `|mean λᵢ - p| / |p|`, and the product,
/// `|Π (λᵢ - p)| / |p|ᵏ`.
fn verify_poles(want: &[(f64, f64)], got: &[(f64, f64)]) -> Result<Vec<(f64, f64)>, DesignError> {
    let mut used = vec![false; got.len()];
    let mut matched = Vec::with_capacity(want.len());
    for &(wr, wi) in want {
        let (idx, _) = got
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, &(gr, gi))| (i, (gr - wr).hypot(gi - wi)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("as many eigenvalues as poles");
        used[idx] = true;
        matched.push(got[idx]);
    }
    for (k, &(wr, wi)) in want.iter().enumerate() {
        let w = Complex::new(wr, wi);
        let cluster: Vec<usize> = (0..want.len())
            .filter(|&j| (Complex::new(want[j].0, want[j].1) - w).norm() <= CLUSTER * w.norm())
            .collect();
        let (sum, prod) = cluster.iter().fold((Complex::new(0.0, 0.0), Complex::new(1.0, 0.0)), |(s, p), &j| {
            let d = Complex::new(matched[j].0, matched[j].1) - w;
            (s + d, p * d / w.norm())
        });
        let rel = if cluster.len() == 1 {
            sum.norm() / w.norm()
        } else {
            (sum.norm() / cluster.len() as f64 / w.norm()).max(prod.norm())
        };
        // Nearby poles are ill conditioned (a pair δ apart moves as 1/δ), so
        // the tolerance grows as the separation falls below 30 %.
        let sep = (0..want.len())
            .filter(|j| !cluster.contains(j))
            .map(|j| (Complex::new(want[j].0, want[j].1) - w).norm() / w.norm())
            .fold(f64::INFINITY, f64::min)
            .min(if cluster.len() > 1 { CLUSTER } else { f64::INFINITY });
        let tol = (POLE_TOLERANCE * (0.3 / sep).max(1.0)).min(CLUSTER_TOLERANCE);
        if !(rel < tol) {
            let (got_re, got_im) = matched[k];
            return Err(DesignError::Placement { want_re: wr, want_im: wi, got_re, got_im, rel, tol });
        }
    }
    Ok(matched)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;

    fn nominal() -> ControllerDesign {
        let p = Params::default();
        let plant = Plant::new(&p, &p);
        ControllerDesign::new(&plant, &p.forces, &ControllerSettings::default()).unwrap()
    }

    #[test]
    fn nominal_modes_are_the_spec_ones() {
        let d = nominal();
        let f: Vec<f64> = d.plant_modes.iter().map(|m| m.freq_hz / 1e3).collect();
        for (got, want) in f.iter().zip([68.8, 149.7, 652.0]) {
            assert!((got / want - 1.0).abs() < 2e-3, "{f:?}");
        }
    }

    #[test]
    fn poles_are_placed() {
        let d = nominal();
        assert_eq!(d.observer_eigenvalues.len(), 6);
        for (w, g) in d.observer_poles.iter().zip(&d.observer_eigenvalues) {
            assert!((w.0 - g.0).hypot(w.1 - g.1) / w.0.hypot(w.1) < POLE_TOLERANCE);
        }
    }

    #[test]
    fn a_wrong_gain_is_caught() {
        let d = nominal();
        let mut l = d.l_gain;
        l[5] *= 1.001;
        let closed = d.a - l * Vector6::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0).transpose();
        assert!(matches!(
            verify_poles(&d.observer_poles, &observer_eigenvalues(6, |i| SCALE[i], |i, j| closed[(i, j)])),
            Err(DesignError::Placement { .. })
        ));
    }

    /// Fast observers, κ up to 12 and ζ from 0.3 to 1, on both physics and
    /// with the disturbance observer's seventh pole, are designed; with poles
    /// 30 % or more apart (ζ ≤ 0.7) every pole is within 1e-9 relative.
    #[test]
    fn fast_observers_are_placed_within_1e_9() {
        for corrected in [false, true] {
            let mut p = Params::default();
            if corrected {
                p.correct();
            }
            let plant = Plant::new(&p, &p);
            for law in [Law::Paper, Law::DisturbanceObserver] {
                for kappa in [1.0, 2.0, 3.0, 4.5, 6.5, 8.0, 10.0, 12.0] {
                    for zeta in [0.3, 0.7, 0.99, 0.999, 0.9999, 1.0] {
                        let settings = ControllerSettings {
                            observer_kappa: kappa,
                            observer_zeta: zeta,
                            law,
                            ..ControllerSettings::default()
                        };
                        let d = ControllerDesign::new(&plant, &p.forces, &settings);
                        assert!(d.is_ok(), "corrected {corrected}, {law:?}, κ {kappa}, ζ {zeta}: {d:?}");
                        let d = d.unwrap();
                        if zeta <= 0.7 {
                            for (w, g) in d.observer_poles.iter().zip(&d.observer_eigenvalues) {
                                let rel = (w.0 - g.0).hypot(w.1 - g.1) / w.0.hypot(w.1);
                                assert!(rel < 1e-9, "corrected {corrected}, {law:?}, κ {kappa}, ζ {zeta}: {rel:e}");
                            }
                        }
                    }
                }
            }
        }
    }
}
