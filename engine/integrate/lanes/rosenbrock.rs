//! The Rosenbrock–W method ROS34PW2 as a method of the adaptive lane kernel
//! (docs/model.md §9; the method, its linear part and its scalar oracle in
//! [`crate::integrate::rosenbrock`]): each stage solves with the run's own
//! stage matrix `(I - γhJ)⁻¹`, so that the observer's poles and the
//! cantilever's mode do not bound the step; the step is the rung of the
//! ladder at or below the controller's, and a step that lands (on the
//! settling time or the end) takes its own matrix.
//!
//! Each lane keeps the matrices of the rungs it used last in a small
//! direct-mapped cache ([`SLOTS`] rungs, by rung number), computed when
//! first needed: a matrix depends only on the run and the rung, so a row
//! does not depend on what the cache held. The lanes' current matrices are
//! transposed into one structure-of-arrays block for the products.

use super::adaptive::{fade_in, AdaptiveLanes, Method};
use super::clock::{hermite, Basis};
use super::disk::DiskSoa;
use super::lane::Lane;
use super::level::Level;
use super::params::Params;
use super::state::{Aligned, State};
use super::sum::weighted_sum;
use crate::integrate::numerics::Numerics;
use crate::integrate::numerics::Tolerances;
use crate::integrate::rosenbrock::{rung, rung_step, LinearPart, StageMatrix, Transformed, LAST_RUNG, ROS34PW2};
use crate::integrate::system::STATES;

/// Stages of the method.
const S: usize = 4;

/// Rungs of each lane's matrix cache: a lane's steps within a factor 16
/// (four octaves) of each other never evict each other's matrices.
pub(super) const SLOTS: usize = 16;

/// A matrix key that no rung has: the lane's current matrix is a landing
/// step's own (or none yet).
const OWN: usize = usize::MAX;

/// The method's buffers: the transformed stages `u`, the stage state and
/// derivative, each lane's current stage matrix (SI, transposed), its
/// linear part's disk and voltage rows, its linear part and matrix cache.
pub(super) struct RosenbrockW<const W: usize> {
    tm: Transformed<S>,
    u: Aligned<[State<W>; S]>,
    stage: Aligned<State<W>>,
    f: Aligned<State<W>>,
    m: Aligned<[[[f64; W]; STATES]; STATES]>,
    m_key: [usize; W],
    /// Each lane's rung this attempt ([`Method::quantise`]), and the
    /// ladder's steps ([`rung_step`], s).
    rungs: [usize; W],
    ladder: [f64; LAST_RUNG + 1],
    disk: Aligned<[[[f64; W]; 6]; STATES]>,
    volt: Aligned<[[f64; W]; STATES]>,
    linear: Vec<LinearPart>,
    cache: Vec<[StageMatrix; SLOTS]>,
    tags: [[usize; SLOTS]; W],
    basis: [Basis; S],
}

impl<const W: usize> RosenbrockW<W> {
    /// Lane `l`'s current matrix becomes rung `k`'s (from its cache,
    /// computed on a miss).
    #[inline(never)]
    fn load_rung(&mut self, l: usize, k: usize) {
        let slot = k % SLOTS;
        if self.tags[l][slot] != k {
            self.cache[l][slot] = self.linear[l].stage_matrix(self.tm.gamma * rung_step(k));
            self.tags[l][slot] = k;
        }
        let m = &self.cache[l][slot];
        for i in 0..STATES {
            for j in 0..STATES {
                self.m.0[i][j][l] = m[i][j];
            }
        }
        self.m_key[l] = k;
    }

    /// Lane `l`'s current matrix becomes that of its own step `h` (s).
    #[inline(never)]
    fn load_own(&mut self, l: usize, h: f64) {
        let m = self.linear[l].stage_matrix(self.tm.gamma * h);
        for i in 0..STATES {
            for j in 0..STATES {
                self.m.0[i][j][l] = m[i][j];
            }
        }
        self.m_key[l] = OWN;
    }

    /// `u_s = γh M r` per lane, with `r` in `self.f`: column by column, so
    /// that the rows' sums are independent chains (each row's sum still
    /// runs over the columns in order).
    #[inline(always)]
    fn solve(&mut self, s: usize, hs: &[f64; W]) {
        let gh: [f64; W] = std::array::from_fn(|l| self.tm.gamma * hs[l]);
        let (m, r, u) = (&self.m.0, &self.f.0, &mut self.u.0[s]);
        let mut v = [[0.0; W]; STATES];
        for j in 0..STATES {
            for i in 0..STATES {
                for l in 0..W {
                    v[i][l] = m[i][j][l].mul_add(r[j][l], v[i][l]);
                }
            }
        }
        for i in 0..STATES {
            for l in 0..W {
                u[i][l] = gh[l] * v[i][l];
            }
        }
    }
}

/// The disk inputs of `d` as [`crate::model::plant::DiskInput`]'s fields.
#[inline(always)]
fn fields<const W: usize>(d: &DiskSoa<W>) -> [&[f64; W]; 6] {
    [&d.z_l, &d.v_l, &d.z_t, &d.v_t, &d.z_tip, &d.v_tip]
}

impl<const W: usize> Method<W> for RosenbrockW<W> {
    const EVALUATIONS: u64 = S as u64;
    const ORDER: f64 = ROS34PW2.order as f64;

    fn new() -> Self {
        let tm = ROS34PW2.transformed();
        let identity = std::array::from_fn(|i| std::array::from_fn(|j| [if i == j { 1.0 } else { 0.0 }; W]));
        RosenbrockW {
            tm,
            u: Aligned([[[0.0; W]; STATES]; S]),
            stage: Aligned([[0.0; W]; STATES]),
            f: Aligned([[0.0; W]; STATES]),
            m: Aligned(identity),
            m_key: [OWN; W],
            rungs: [0; W],
            ladder: std::array::from_fn(rung_step),
            disk: Aligned([[[0.0; W]; 6]; STATES]),
            volt: Aligned([[0.0; W]; STATES]),
            linear: vec![LinearPart::NONE; W],
            cache: vec![[[[0.0; STATES]; STATES]; SLOTS]; W],
            tags: [[OWN; SLOTS]; W],
            basis: tm.nodes.map(hermite),
        }
    }

    fn set_lane(&mut self, l: usize, lane: &Lane<'_>) {
        let linear = lane.method.linear().copied().unwrap_or(LinearPart::NONE);
        for i in 0..STATES {
            for j in 0..6 {
                self.disk.0[i][j][l] = linear.disk[i][j];
            }
            self.volt.0[i][l] = linear.volt[i];
        }
        self.linear[l] = linear;
        self.tags[l] = [OWN; SLOTS];
        self.m_key[l] = OWN;
    }

    #[inline(always)]
    fn quantise(&mut self, hs: &mut [f64; W]) {
        for l in 0..W {
            self.rungs[l] = rung(hs[l]);
            hs[l] = self.ladder[self.rungs[l]];
        }
    }

    /// The four stages from every lane's `(t, x, f(x))`, then `f` at the
    /// new state; the error holds the states (normed per state) and the
    /// voltage (its linear part's `∂V/∂x` times the states' error, against
    /// `tol.atol_v`, counted as one whole norm).
    #[inline(always)]
    fn attempt<Lv: Level>(
        &mut self,
        lv: Lv,
        par: &Params<W>,
        num: &Numerics,
        dp: &mut AdaptiveLanes<W>,
        hs: &[f64; W],
        land: &[f64; W],
        tol: &Tolerances,
    ) -> ([f64; W], [f64; W]) {
        for l in 0..W {
            let k = self.rungs[l];
            if !land[l].is_nan() {
                self.load_own(l, hs[l]);
            } else if self.ladder[k] == hs[l] && self.m_key[l] != k {
                self.load_rung(l, k);
            }
            // Otherwise a lane that does not run: any matrix serves.
        }
        let zero = [0.0; W];
        let mut start = dp.d;
        dp.disk.at_start(&mut start);
        fade_in(&mut start, num, &dp.t, &zero);
        let mut end = dp.d;
        dp.disk.at_end(&dp.t, hs, &mut end);
        fade_in(&mut end, num, &dp.t, hs);
        // ∂f/∂t = (∂f/∂d) ḋ, ḋ the disk's secant over the step.
        let mut ft = [[0.0; W]; STATES];
        let (a, b) = (fields(&start), fields(&end));
        for j in 0..6 {
            let rate: [f64; W] = std::array::from_fn(|l| (b[j][l] - a[j][l]) / hs[l]);
            for i in 0..STATES {
                for l in 0..W {
                    ft[i][l] = self.disk.0[i][j][l].mul_add(rate[l], ft[i][l]);
                }
            }
        }
        let (c, n) = (dp.cur, 1 - dp.cur);
        let tm = self.tm;
        for s in 0..S {
            if s > 0 {
                // X_s = x + Σ_j a_sj u_j, each element's sum over j in order
                // (the lanes innermost, so that each pass vectorises).
                let (x, u, stage) = (&dp.xs.0[c], &self.u.0, &mut self.stage.0);
                *stage = *x;
                for j in 0..s {
                    let a = tm.a[s][j];
                    for i in 0..STATES {
                        for l in 0..W {
                            stage[i][l] = a.mul_add(u[j][i][l], stage[i][l]);
                        }
                    }
                }
                if s < S - 1 {
                    let delta: [f64; W] = std::array::from_fn(|l| tm.nodes[s] * hs[l]);
                    dp.disk.between(lv, &self.basis[s], &mut dp.d);
                    fade_in(&mut dp.d, num, &dp.t, &delta);
                } else {
                    dp.d = end;
                }
                par.rhs(lv, &self.stage.0, &dp.d, &zero, &mut self.f.0, &mut dp.aux);
            } else {
                self.f.0 = dp.k0s.0[c];
            }
            // r = f + Σ (c_sj / h) u_j + γ_s h ∂f/∂t.
            let inv: [f64; W] = std::array::from_fn(|l| 1.0 / hs[l]);
            let tw: [f64; W] = std::array::from_fn(|l| tm.time_weights[s] * hs[l]);
            let (u, r) = (&self.u.0, &mut self.f.0);
            for i in 0..STATES {
                for l in 0..W {
                    r[i][l] = tw[l].mul_add(ft[i][l], r[i][l]);
                }
            }
            for j in 0..s {
                let cj: [f64; W] = std::array::from_fn(|l| tm.c[s][j] * inv[l]);
                for i in 0..STATES {
                    for l in 0..W {
                        r[i][l] = cj[l].mul_add(u[j][i][l], r[i][l]);
                    }
                }
            }
            self.solve(s, hs);
        }
        let mut err2 = [0.0; W];
        let mut bad = [0.0; W];
        let mut ev = [0.0; W];
        {
            let [x0, x1] = &mut dp.xs.0;
            let (x, xn) = if c == 0 { (&*x0, x1) } else { (&*x1, x0) };
            let u = &self.u.0;
            // x_new = x + Σ m_j u_j and the error Σ e_j u_j.
            let us: [&State<W>; S] = [&u[0], &u[1], &u[2], &u[3]];
            let m = tm.m.map(|c| [c; W]);
            weighted_sum(lv, x, us, &m, [true; S], xn);
            let mut e = [[0.0; W]; STATES];
            weighted_sum(lv, &[[0.0; W]; STATES], us, &tm.e.map(|c| [c; W]), [true; S], &mut e);
            for i in 0..STATES {
                for l in 0..W {
                    let (v, e) = (xn[i][l], e[i][l]);
                    let sc = tol.atol[i] + tol.rtol * x[i][l].abs().max(v.abs());
                    err2[l] += (e / sc) * (e / sc);
                    bad[l] += v * 0.0;
                    ev[l] = self.volt.0[i][l].mul_add(e, ev[l]);
                }
            }
        }
        for l in 0..W {
            let r = ev[l] / tol.atol_v;
            err2[l] = (STATES as f64 * r).mul_add(r, err2[l]);
        }
        let [k00, k01] = &mut dp.k0s.0;
        let kn = if n == 0 { k00 } else { k01 };
        par.rhs(lv, &dp.xs.0[n], &dp.d, &zero, kn, &mut dp.aux);
        (err2, bad)
    }
}
