//! What the kernel watches at every step start: the per-run statistics
//! (docs/model.md §10) as a structure-of-arrays accumulator, and the rows
//! a [`StepObserver`] (a trace) receives.

use super::params::Params;
use super::state::{AuxSoa, LaneMask, State};
use super::step::Rk4Lanes;
use crate::integrate::numerics::Numerics;
use crate::integrate::trace::{StepObserver, TraceRow};
use crate::math::lanes::Lanes;
use crate::model::plant::DiskInput;
use crate::model::Plant;
use crate::stats::{RunStats, Sample, StatsAccumulator};

/// The statistics of `W` lanes.
pub(super) struct LaneStats<const W: usize>(<StatsAccumulator as Lanes>::Soa<W>);

impl<const W: usize> LaneStats<W> {
    /// Every lane's accumulator empty.
    #[inline(always)]
    pub fn new() -> Self {
        let mut stats = StatsAccumulator::zeroed();
        for l in 0..W {
            StatsAccumulator::set(&mut stats, l, &StatsAccumulator::default());
        }
        LaneStats(stats)
    }

    /// The first contact, from `t = 0` ([`StatsAccumulator::watch`]; frozen
    /// lanes keep theirs), at step `step` with the gap of the step start.
    #[inline(always)]
    pub fn watch(&mut self, step: u64, par: &Params<W>, rk: &Rk4Lanes<W>, mask: &LaneMask<W>) {
        let s = &mut self.0;
        for l in 0..W {
            let first =
                (par.plant.contact.h_contact[l] - rk.aux.h[l] > 0.0) & (s.first_contact[l] < 0) & mask.active[l];
            s.first_contact[l] += first as i64 * (step as i64 + 1);
        }
    }

    /// Add the step start of every running lane (after the settling time).
    /// One loop over the lanes per case, each vectorised: the accumulators'
    /// update is branch-free ([`StatsAccumulator::add`]), and whether the
    /// loop is sampled is decided once, outside the loop.
    #[inline(always)]
    pub fn add(&mut self, par: &Params<W>, rk: &Rk4Lanes<W>, noise: &[f64; W], mask: &LaneMask<W>) {
        if par.digital_loop.is_some() {
            self.add_as::<true>(par, rk, noise, mask)
        } else {
            self.add_as::<false>(par, rk, noise, mask)
        }
    }

    /// [`Self::add`] for a sampled (`SAMPLED`) or continuous loop.
    #[inline(always)]
    fn add_as<const SAMPLED: bool>(&mut self, par: &Params<W>, rk: &Rk4Lanes<W>, noise: &[f64; W], mask: &LaneMask<W>) {
        let (x, aux) = (&rk.x.0, &rk.aux);
        let stats = &mut self.0;
        let after = |stats: &<StatsAccumulator as Lanes>::Soa<W>, l: usize| {
            let mut a = StatsAccumulator::get(stats, l);
            a.add(&sample::<W, SAMPLED>(par, l, x, aux, noise));
            a
        };
        if mask.all_on {
            for l in 0..W {
                let a = after(stats, l);
                StatsAccumulator::set(stats, l, &a);
            }
        } else {
            for l in 0..W {
                let a = after(stats, l);
                StatsAccumulator::merge(stats, l, &a, mask.bits(l));
            }
        }
    }

    /// The statistics of the first `n` lanes, with the steps of `num`
    /// (a stopped lane took those before it stopped).
    pub fn finish(&self, n: usize, num: &Numerics, par: &Params<W>, mask: &LaneMask<W>) -> Vec<RunStats> {
        (0..n)
            .map(|l| {
                let at = (!mask.stopped_at[l].is_nan()).then_some(mask.stopped_at[l]);
                let steps = at.map_or(num.steps as u64, |t| (t / num.dt).round() as u64);
                StatsAccumulator::get(&self.0, l)
                    .finish(num.dt, par.fh0_design[l], par.closed[l], at)
                    .with_fixed_steps(steps)
            })
            .collect()
    }
}

/// The sample the statistics take of lane `l` at state `x` with side
/// outputs `aux` and sensor noise `noise` (a `SAMPLED` loop: its held values).
#[inline(always)]
pub(super) fn sample<const W: usize, const SAMPLED: bool>(
    par: &Params<W>,
    l: usize,
    x: &State<W>,
    aux: &AuxSoa<W>,
    noise: &[f64; W],
) -> Sample {
    let (saturated, obs_err) = par.stage0_controller::<SAMPLED>(l, x, aux, noise);
    Sample {
        fhm: aux.h[l] - par.fh0_design[l],
        h: aux.h[l],
        penetration: par.plant.contact.h_contact[l] - aux.h[l],
        v: aux.v[l],
        saturated,
        obs_err,
    }
}

/// Hand the step start `step` (time `t`, s) of every running lane of the
/// first `n` to `observer`.
#[inline(always)]
pub(super) fn trace<const W: usize, O: StepObserver>(
    observer: &mut O,
    n: usize,
    step: u64,
    t: f64,
    par: &Params<W>,
    rk: &Rk4Lanes<W>,
    mask: &LaneMask<W>,
) {
    for l in 0..n {
        if mask.active[l] {
            observer.observe(l, step, &trace_row(par, l, t, &rk.x.0, &rk.aux, &rk.d0));
        }
    }
}

/// The trace row of lane `l` at time `t` (s), state `x`, side outputs `aux`
/// and disk `d`.
#[inline(always)]
pub(super) fn trace_row<const W: usize>(
    par: &Params<W>,
    l: usize,
    t: f64,
    x: &State<W>,
    aux: &AuxSoa<W>,
    d: &<DiskInput as Lanes>::Soa<W>,
) -> TraceRow {
    let plant = Plant::get(&par.plant, l);
    let xp: [f64; 6] = std::array::from_fn(|i| x[i][l]);
    TraceRow {
        t_us: t * 1e6,
        gap_nm: aux.h[l] * 1e9,
        fhm_nm: (aux.h[l] - par.fh0_design[l]) * 1e9,
        disk_nm: d.z_tip[l] * 1e9,
        zm_nm: x[4][l] * 1e9,
        v_ctrl_v: aux.v[l],
        zhat5_nm: x[10][l] * 1e9,
        f_short_n: plant.tip(&xp, &DiskInput::get(d, l)).f_sr,
    }
}
