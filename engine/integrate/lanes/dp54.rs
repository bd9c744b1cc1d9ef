//! Dormand–Prince 5(4) ([`DP54`]) as a method of the adaptive lane kernel
//! (docs/model.md §9): explicit, FSAL, its step bounded by its stability
//! on the run's fastest modes ([`crate::integrate::Margin::stable_step`]).
//! The runs whose lightly damped modes the Rosenbrock–W method would need
//! shorter steps to keep take it (`super::lane::StepMethod::of`).

use super::adaptive::{fade_in, AdaptiveLanes, Method};
use super::clock::{hermite, Basis};
use super::lane::Lane;
use super::level::Level;
use super::params::Params;
use super::state::{Aligned, State};
use super::sum::{scaled, weighted_sum};
use crate::integrate::embedded::DP54;
use crate::integrate::numerics::Numerics;
use crate::integrate::numerics::Tolerances;
use crate::integrate::system::STATES;

/// Stages of the pair.
const S: usize = 7;

/// The pair's own buffers: the derivatives of stages 1–5, the stage state,
/// the error estimate's sum over stages 0–5 (`h Σ e_j k_j`), and the
/// interpolation basis at each stage's node (inner stages only).
pub(super) struct Dp54<const W: usize> {
    k: Aligned<[State<W>; S - 2]>,
    stage: Aligned<State<W>>,
    err: Aligned<State<W>>,
    basis: [Basis; S],
}

impl<const W: usize> Method<W> for Dp54<W> {
    const EVALUATIONS: u64 = (S - 1) as u64;
    const ORDER: f64 = DP54.order as f64;

    fn new() -> Self {
        Dp54 {
            k: Aligned([[[0.0; W]; STATES]; S - 2]),
            stage: Aligned([[0.0; W]; STATES]),
            err: Aligned([[0.0; W]; STATES]),
            basis: DP54.c.map(hermite),
        }
    }

    #[inline(always)]
    fn set_lane(&mut self, _l: usize, _lane: &Lane<'_>) {}

    #[inline(always)]
    fn quantise(&mut self, _hs: &mut [f64; W]) {}

    /// Stages 1–6 from every lane's `(t, x, k₀)`: the last stage's state
    /// (the new solution) and derivative (FSAL), and the error, normed per
    /// state: the last stage's term added to the sum of the others.
    #[inline(always)]
    fn attempt<Lv: Level>(
        &mut self,
        lv: Lv,
        par: &Params<W>,
        num: &Numerics,
        dp: &mut AdaptiveLanes<W>,
        hs: &[f64; W],
        _land: &[f64; W],
        tol: &Tolerances,
    ) -> ([f64; W], [f64; W]) {
        let zero = [0.0; W];
        // The step's end first: the stages inside interpolate towards it.
        let mut end = dp.d;
        dp.disk.at_end(&dp.t, hs, &mut end);
        fade_in(&mut end, num, &dp.t, hs);
        let (c, n) = (dp.cur, 1 - dp.cur);
        for s in 1..S - 1 {
            {
                let (x, k0, k, stage) = (&dp.xs.0[c], &dp.k0s.0[c], &self.k.0, &mut self.stage.0);
                match s {
                    1 => combine::<Lv, W, 1>(lv, x, k0, k, DP54.a[1], hs, stage),
                    2 => combine::<Lv, W, 2>(lv, x, k0, k, DP54.a[2], hs, stage),
                    3 => combine::<Lv, W, 3>(lv, x, k0, k, DP54.a[3], hs, stage),
                    4 => combine::<Lv, W, 4>(lv, x, k0, k, DP54.a[4], hs, stage),
                    _ => combine::<Lv, W, 5>(lv, x, k0, k, DP54.a[5], hs, stage),
                }
            }
            // The stages inside the step between its ends; the last two at the
            // end (c = 1).
            if s < S - 2 {
                let delta: [f64; W] = std::array::from_fn(|l| DP54.c[s] * hs[l]);
                dp.disk.between(lv, &self.basis[s], &mut dp.d);
                fade_in(&mut dp.d, num, &dp.t, &delta);
            } else {
                dp.d = end;
            }
            par.rhs(lv, &self.stage.0, &dp.d, &zero, &mut self.k.0[s - 1], &mut dp.aux);
        }
        {
            let [x0, x1] = &mut dp.xs.0;
            let (x, xn) = if c == 0 { (&*x0, x1) } else { (&*x1, x0) };
            last_combine(lv, x, &dp.k0s.0[c], &self.k.0, hs, xn, &mut self.err.0);
        }
        {
            let [k00, k01] = &mut dp.k0s.0;
            let kn = if n == 0 { k00 } else { k01 };
            par.rhs(lv, &dp.xs.0[n], &dp.d, &zero, kn, &mut dp.aux);
        }
        let mut err2 = [0.0; W];
        let mut bad = [0.0; W];
        let (x, xn, kn) = (&dp.xs.0[c], &dp.xs.0[n], &dp.k0s.0[n]);
        let coef: [f64; W] = std::array::from_fn(|l| hs[l] * DP54.e[S - 1]);
        for i in 0..STATES {
            for l in 0..W {
                let e = coef[l].mul_add(kn[i][l], self.err.0[i][l]);
                let sc = tol.atol[i] + tol.rtol * x[i][l].abs().max(xn[i][l].abs());
                err2[l] += (e / sc) * (e / sc);
                bad[l] += xn[i][l] * 0.0;
            }
        }
        (err2, bad)
    }
}

/// The first `J` stage derivatives of an attempt: `k₀`, then the stages'.
#[inline(always)]
fn stages<'a, const W: usize, const J: usize>(k0: &'a State<W>, k: &'a [State<W>; S - 2]) -> [&'a State<W>; J] {
    let mut ks = [k0; J];
    for j in 1..J {
        ks[j] = &k[j - 1];
    }
    ks
}

/// `out = x + h Σ_{j<J} a_j k_j` per lane, the pair's zero coefficients
/// skipped ([`weighted_sum`]).
#[inline(always)]
fn combine<Lv: Level, const W: usize, const J: usize>(
    lv: Lv,
    x: &State<W>,
    k0: &State<W>,
    k: &[State<W>; S - 2],
    a: [f64; S],
    hs: &[f64; W],
    out: &mut State<W>,
) {
    let (coef, on) = scaled::<W, J>(hs, &a);
    weighted_sum(lv, x, stages(k0, k), &coef, on, out);
}

/// The last stage's state `out = x + h Σ_{j<6} b_j k_j` and, from the same
/// stage derivatives, the error estimate's sum over those stages
/// `err = h Σ_{j<6} e_j k_j` (the last stage's term is added once its
/// derivative is known).
#[inline(always)]
fn last_combine<Lv: Level, const W: usize>(
    lv: Lv,
    x: &State<W>,
    k0: &State<W>,
    k: &[State<W>; S - 2],
    hs: &[f64; W],
    out: &mut State<W>,
    err: &mut State<W>,
) {
    let ks = stages::<W, { S - 1 }>(k0, k);
    let (coef, on) = scaled::<W, { S - 1 }>(hs, &DP54.a[S - 1]);
    weighted_sum(lv, x, ks, &coef, on, out);
    let (coef, on) = scaled::<W, { S - 1 }>(hs, &DP54.e);
    weighted_sum(lv, &[[0.0; W]; STATES], ks, &coef, on, err);
}
