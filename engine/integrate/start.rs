//! How a run starts (docs/model.md §14): the state at `t = 0` and the disk's fade-in.
//!
//! A drive's slider is already flying when a stretch of track is observed,
//! so by default a run starts in steady flight: the whole closed-loop state
//! (plant, observer, the law's own state and a sampled loop's filters, held
//! sample and delay line) at the run's own equilibrium on a flat disk with
//! the short-range forces on and contact off, the point the stability margin
//! linearises about ([`super::margin()`]). The disk then enters over
//! `fade_in` through a raised-cosine ramp ([`fade`]), so it does not arrive
//! as a step. A run with no equilibrium it can hold starts from rest (and is
//! `unstable`). `Start::Rest` is the zero state of the paper's own time
//! series, for start-up studies.

use super::system::{RunModel, STATES};
use crate::control::{LoopState, MAX_DELAY};
use crate::model::plant::DiskInput;

/// Where a run's state starts (`[study] start`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Start {
    /// At the run's own flying equilibrium (**chosen** default).
    #[default]
    Equilibrium,
    /// The zero state: forces, bias and disk switched on at `t = 0`.
    Rest,
}

impl crate::model::params::Word for Start {
    const WORDS: &'static [(&'static str, Self)] = &[("equilibrium", Start::Equilibrium), ("rest", Start::Rest)];
}

/// The state of one run at `t = 0`: the [`STATES`] integrated states and
/// the sampled loop's discrete state (unused by the continuous loop).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialState {
    /// Plant, observer and law state (SI: m, m/s, rad, rad/s, …).
    pub x: [f64; STATES],
    /// The sampled loop's filters, held sample and delay line.
    pub held: LoopState,
}

impl InitialState {
    /// The zero state: every deviation zero, the loop's memory empty.
    pub const REST: InitialState = InitialState {
        x: [0.0; STATES],
        held: LoopState { y_filtered: 0.0, y_held: 0.0, ring: [0.0; MAX_DELAY + 1], v_applied: 0.0, saturated: false },
    };

    /// Steady flight at the equilibrium `x` of `model` (flat disk, no
    /// noise): the sensor filter and the held sample at that point's
    /// measurement, the delay line and the amplifier at its voltage, so the
    /// first sample changes nothing.
    pub fn at_equilibrium(model: &RunModel, x: [f64; STATES]) -> InitialState {
        let (_, aux) = model.rhs(&x, &DiskInput::default(), 0.0);
        let y = aux.h - model.fh0_design;
        let held = LoopState {
            y_filtered: y,
            y_held: y,
            ring: [aux.v; MAX_DELAY + 1],
            v_applied: aux.v,
            saturated: aux.saturated,
        };
        InitialState { x, held }
    }
}

/// The disk's weight at time `t` (s) for a fade-in over `t_f` (s): the
/// raised cosine `(1 - cos(π t / t_f)) / 2` for `t < t_f`, then 1 (docs/model.md §14;
/// `t_f = 0`: the disk is there from the start). It multiplies the height,
/// the rate and the bumps under every pad.
#[inline]
pub fn fade(t: f64, t_f: f64) -> f64 {
    if t < t_f {
        0.5 * (1.0 - (std::f64::consts::PI * t / t_f).cos())
    } else {
        1.0
    }
}

/// [`fade`] at `u = t / t_f` in `[0, 1]` by a polynomial, branch-free, for
/// lanes that evaluate it at every stage (the adaptive kernel): within
/// 4e-16 of `fade`. `(1 - cos πu) / 2 = (1 + sin x) / 2` with
/// `x = π (u - ½)`, `|x| ≤ π/2`, and `sin x` by its Taylor series to `x²¹`
/// (the first omitted term is below 1.2e-18 there).
#[inline(always)]
pub fn fade_series(u: f64) -> f64 {
    let x = std::f64::consts::PI * (u - 0.5);
    let x2 = x * x;
    // Σ (-1)^n x^{2n} / (2n+1)!, n = 10 down to 0, by Horner.
    let mut p: f64 = 1.0 / 51_090_942_171_709_440_000.0;
    for c in [
        -1.0 / 121_645_100_408_832_000.0,
        1.0 / 355_687_428_096_000.0,
        -1.0 / 1_307_674_368_000.0,
        1.0 / 6_227_020_800.0,
        -1.0 / 39_916_800.0,
        1.0 / 362_880.0,
        -1.0 / 5_040.0,
        1.0 / 120.0,
        -1.0 / 6.0,
        1.0,
    ] {
        p = p.mul_add(x2, c);
    }
    0.5 * x.mul_add(p, 1.0)
}

/// `d` weighted by `r` (every height and rate).
#[inline]
pub fn faded(d: DiskInput, r: f64) -> DiskInput {
    DiskInput { z_l: d.z_l * r, v_l: d.v_l * r, z_t: d.z_t * r, v_t: d.v_t * r, z_tip: d.z_tip * r, v_tip: d.v_tip * r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_series_is_the_raised_cosine() {
        let tf = 1e-4;
        for i in 0..=10_000 {
            let u = i as f64 / 10_000.0;
            let (a, b) = (fade_series(u), fade(u * tf, tf));
            assert!((a - b).abs() < 4e-16 || (u == 1.0 && (a - 1.0).abs() < 4e-16), "u = {u}: {a} against {b}");
        }
        assert!(fade_series(0.0).abs() < 1e-16);
    }

    #[test]
    fn the_ramp_is_a_raised_cosine_from_0_to_1() {
        let tf = 1e-4;
        assert_eq!(fade(0.0, tf), 0.0);
        assert!((fade(0.5 * tf, tf) - 0.5).abs() < 1e-15);
        assert!((fade(0.25 * tf, tf) - (1.0 - std::f64::consts::FRAC_1_SQRT_2) / 2.0).abs() < 1e-15);
        assert_eq!(fade(tf, tf), 1.0);
        assert_eq!(fade(2.0 * tf, tf), 1.0);
        // No fade: the disk is there from the start.
        assert_eq!(fade(0.0, 0.0), 1.0);
    }
}
