//! The method: one classical RK4 step of every lane (docs/model.md §9), with
//! the disk advanced by phasor rotation at the half and full step
//! ([`DiskLanes`]) and the sampled loop advanced at the step start.

use super::disk::{DiskLanes, DiskSoa};
use super::lane::Lane;
use super::level::Level;
use super::params::{padded, Params};
use super::state::{axpy, rk4_update, Aligned, AuxSoa, LaneMask, State};
use crate::control::{Controller, LoopState};
use crate::integrate::numerics::Numerics;
use crate::integrate::start::fade;
use crate::integrate::system::STATES;
use crate::math::lanes::Lanes;
use crate::model::plant::DiskInput;
use crate::model::Plant;

/// Every height and rate of `d` weighted by the fade-in of `num` at time `t`
/// (s), while it fades in ([`fade`]; the oracle's [`Numerics::disk_at`]).
#[inline(always)]
fn fade_in<const W: usize>(d: &mut DiskSoa<W>, num: &Numerics, t: f64) {
    if num.fading(t) {
        let r = fade(t, num.fade_in);
        for a in [&mut d.z_l, &mut d.v_l, &mut d.z_t, &mut d.v_t, &mut d.z_tip, &mut d.v_tip] {
            for v in a.iter_mut() {
                *v *= r;
            }
        }
    }
}

/// RK4 over `W` lanes: the state, the four stage derivatives, the stage
/// state, the disk at the step start (`d0`) and half step (`dh`), and the
/// side outputs of the last stage evaluated (`aux`; at the step start after
/// [`Rk4Lanes::begin`]). Buffers are on cache lines ([`Aligned`]); nothing is
/// allocated per step.
pub(super) struct Rk4Lanes<const W: usize> {
    pub x: Aligned<State<W>>,
    k: Aligned<[State<W>; 4]>,
    stage: Aligned<State<W>>,
    pub aux: AuxSoa<W>,
    pub d0: DiskSoa<W>,
    dh: DiskSoa<W>,
    disk: DiskLanes<W>,
    dt: f64,
}

impl<const W: usize> Rk4Lanes<W> {
    /// The lanes at their initial states, the disk at `t = 0`.
    #[inline(always)]
    pub fn new(lanes: &[Lane<'_>], num: &Numerics) -> Self {
        let models = padded::<W>(lanes);
        let mut x = Aligned([[0.0; W]; STATES]);
        for l in 0..W {
            let x0 = &lanes[l.min(lanes.len() - 1)].start.x;
            for i in 0..STATES {
                x.0[i][l] = x0[i];
            }
        }
        let mut rk = Rk4Lanes {
            x,
            k: Aligned([[[0.0; W]; STATES]; 4]),
            stage: Aligned([[0.0; W]; STATES]),
            aux: AuxSoa::zeroed(),
            d0: DiskInput::zeroed(),
            dh: DiskInput::zeroed(),
            disk: DiskLanes::new(models.map(|m| (&m.disk, &m.pads)), num.dt),
            dt: num.dt,
        };
        rk.disk.sample(&mut rk.d0);
        fade_in(&mut rk.d0, num, 0.0);
        rk
    }

    /// The start of step `step`: the sampled loop (sensor, sample and
    /// command, delay, amplifier: `RunModel::advance_loop`), then stage 0
    /// (its gap in `aux`).
    #[inline(always)]
    pub fn begin<Lv: Level>(&mut self, lv: Lv, par: &mut Params<W>, step: u64, noise: &[f64; W]) {
        let x = &self.x.0;
        if let Some(lp) = par.digital_loop {
            for l in 0..W {
                let plant = Plant::get(&par.plant, l);
                let xp: [f64; 6] = std::array::from_fn(|i| x[i][l]);
                let y = plant.tip(&xp, &DiskInput::get(&self.d0, l)).h - par.fh0_design[l] + noise[l];
                let ctrl = Controller::get(&par.ctrl, l);
                let q: [f64; 6] = std::array::from_fn(|i| x[6 + i][l]);
                let z = x[12][l];
                let mut st = LoopState::get(&par.held, l);
                st.advance(&lp, step, y, |yh| {
                    let co = ctrl.evaluate(&q, z, yh);
                    (co.v, co.saturated)
                });
                LoopState::set(&mut par.held, l, &st);
            }
        }
        par.rhs(lv, x, &self.d0, noise, &mut self.k.0[0], &mut self.aux);
    }

    /// Whether each lane is sound after [`Self::begin`]: a finite state with
    /// the gap in [`GAP_LIMITS`].
    #[inline(always)]
    pub fn sound_lanes(&self) -> [bool; W] {
        super::state::sound_lanes(&self.x.0, &self.aux)
    }

    /// The rest of the step from time `t` (s): stages 1–3 and the update of
    /// the lanes that run (`mask`).
    #[inline(always)]
    pub fn finish<Lv: Level>(
        &mut self,
        lv: Lv,
        par: &Params<W>,
        num: &Numerics,
        t: f64,
        noise: &[f64; W],
        mask: &LaneMask<W>,
    ) {
        let dt = self.dt;
        let (x, k, stage) = (&mut self.x.0, &mut self.k.0, &mut self.stage.0);
        self.disk.advance(&mut self.dh);
        fade_in(&mut self.dh, num, t + 0.5 * dt);
        let (k0, rest) = k.split_at_mut(1);
        let (k1, rest) = rest.split_at_mut(1);
        let (k2, k3) = rest.split_at_mut(1);
        axpy(x, 0.5 * dt, &k0[0], stage);
        par.rhs(lv, stage, &self.dh, noise, &mut k1[0], &mut self.aux);
        axpy(x, 0.5 * dt, &k1[0], stage);
        par.rhs(lv, stage, &self.dh, noise, &mut k2[0], &mut self.aux);
        self.disk.advance(&mut self.d0);
        fade_in(&mut self.d0, num, t + dt);
        axpy(x, dt, &k2[0], stage);
        par.rhs(lv, stage, &self.d0, noise, &mut k3[0], &mut self.aux);
        let ks = [&k0[0], &k1[0], &k2[0], &k3[0]];
        let dt_6 = dt / 6.0;
        if mask.all_on {
            rk4_update::<W, false>(x, ks, dt_6, &mask.on.0);
        } else {
            rk4_update::<W, true>(x, ks, dt_6, &mask.on.0);
        }
    }
}
