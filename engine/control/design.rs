//! Controller design on a set of design parameters (docs/model.md §8): the A matrix of
//! paper Eq. 9, its modes, and observer gains `L` by pole placement (Ackermann
//! in scaled units), verified by an eigen-decomposition of `A - L C`.

use nalgebra::{Matrix6, SMatrix, SVector, Vector6};

use super::law::LawTerms;
use super::{ControllerSettings, Law};
use crate::model::linear::{eigenvalues, modes_of, Mode};
use crate::model::params::ShortRange;
use crate::model::Plant;

/// Largest accepted relative error between a requested and a placed pole.
pub const POLE_TOLERANCE: f64 = 1e-6;

/// Why a controller could not be designed.
#[derive(Debug, thiserror::Error, PartialEq)]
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
         A - LC has {got_re:.6e}{got_im:+.6e}j (relative error {rel:.2e} > {POLE_TOLERANCE:e})"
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
                (l_gain, verify_poles(&poles, &eig6(&closed))?, terms)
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

/// Observer gain by Ackermann's formula on the dual system, in scaled units:
/// `L_s = φ(A_s) O⁻¹ e₆`, `O = [C; C A_s; …; C A_s⁵]`, `C = e₅ᵀ`.
fn place_observer(a: &Matrix6<f64>, poles: &[(f64, f64)]) -> Result<Vector6<f64>, DesignError> {
    let s = scaled(a);
    let id = Matrix6::<f64>::identity();
    let mut obs = Matrix6::<f64>::zeros();
    let mut row = Vector6::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0).transpose();
    for i in 0..6 {
        obs.set_row(i, &row);
        row *= s;
    }
    // φ(A_s) = Π over conjugate pairs (A² - 2 Re p A + |p|² I), poles in scaled units.
    let mut phi = id;
    for pair in poles.chunks(2) {
        let (re, im) = (pair[0].0 * TAU, pair[0].1 * TAU);
        phi *= s * s - s * (2.0 * re) + id * (re * re + im * im);
    }
    let lu = obs.lu();
    let e6 = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let x = lu.solve(&e6).ok_or(DesignError::NotObservable)?;
    let ls = phi * x;
    // Back to SI: x̂' ⊃ L e with e in m; scaled e_s = 1e9 e.
    Ok(Vector6::from_fn(|i, _| ls[i] / SCALE[i] * SCALE[4] / TAU))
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
    let s = SMatrix::<f64, 7, 7>::from_fn(|i, j| ae[(i, j)] * scale(i) / scale(j) * TAU);
    let id = SMatrix::<f64, 7, 7>::identity();
    let mut obs = SMatrix::<f64, 7, 7>::zeros();
    let mut row = SVector::<f64, 7>::from_fn(|i, _| if i == 4 { 1.0 } else { 0.0 }).transpose();
    for i in 0..7 {
        obs.set_row(i, &row);
        row *= s;
    }
    let mut phi = id;
    for pair in poles[..6].chunks(2) {
        let (re, im) = (pair[0].0 * TAU, pair[0].1 * TAU);
        phi *= s * s - s * (2.0 * re) + id * (re * re + im * im);
    }
    phi *= s - id * (poles[6].0 * TAU);
    let e7 = SVector::<f64, 7>::from_fn(|i, _| if i == 6 { 1.0 } else { 0.0 });
    let x = obs.lu().solve(&e7).ok_or(DesignError::NotObservable)?;
    let ls = phi * x;
    let l = SVector::<f64, 7>::from_fn(|i, _| ls[i] / scale(i) * SCALE[4] / TAU);
    let mut closed = ae;
    for i in 0..7 {
        closed[(i, 4)] -= l[i];
    }
    let cs = SMatrix::<f64, 7, 7>::from_fn(|i, j| closed[(i, j)] * scale(i) / scale(j) * TAU);
    let got = eigenvalues(7, |i, j| cs[(i, j)]).into_iter().map(|(re, im)| (re / TAU, im / TAU)).collect();
    Ok((Vector6::from_fn(|i, _| l[i]), l[6], got))
}

/// Match each requested pole to the nearest unused eigenvalue; fail above
/// [`POLE_TOLERANCE`] relative error.
fn verify_poles(want: &[(f64, f64)], got: &[(f64, f64)]) -> Result<Vec<(f64, f64)>, DesignError> {
    let mut used = vec![false; got.len()];
    let mut matched = Vec::with_capacity(want.len());
    for &(wr, wi) in want {
        let (idx, dist) = got
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, &(gr, gi))| (i, (gr - wr).hypot(gi - wi)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("as many eigenvalues as poles");
        used[idx] = true;
        let rel = dist / wr.hypot(wi);
        let (gr, gi) = got[idx];
        if !(rel < POLE_TOLERANCE) {
            return Err(DesignError::Placement { want_re: wr, want_im: wi, got_re: gr, got_im: gi, rel });
        }
        matched.push((gr, gi));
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
        assert!(matches!(verify_poles(&d.observer_poles, &eig6(&closed)), Err(DesignError::Placement { .. })));
    }
}
