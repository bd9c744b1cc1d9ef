//! The batch's problem, transposed: every lane's plant and controller as
//! structure-of-arrays ([`Lanes`]), the copy of the right-hand side the
//! batch runs, and the right-hand side itself (docs/model.md §2–8 per lane).

use super::disk::DiskSoa;
use super::lane::Lane;
use super::level::{Body, Level};
use super::state::{AuxSoa, State};
use crate::control::law::at_limit;
use crate::control::{Controller, DigitalLoop, LawTerms, LoopState};
use crate::integrate::system::RunModel;
use crate::math::lanes::Lanes;
use crate::model::air_bearing::LawChoice;
use crate::model::plant::DiskInput;
use crate::model::short_range::ShortRangeModel;
use crate::model::Plant;

/// The compiled copies of the right-hand side: batches whose lanes share one
/// air-bearing law and are all closed loop run a copy for that law, without
/// the other laws' terms when every lane runs the paper's sliding-mode law
/// ([`LawTerms::rhs_terms_zero`]) on the continuous loop; any other batch runs the
/// general copy (both air-bearing laws, open-loop masks, every term).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RhsCopy {
    IntegratedPlain,
    IntegratedTerms,
    PaperPlain,
    PaperTerms,
    General,
}

impl RhsCopy {
    /// The copy for a batch of runs `models`.
    fn of(models: &[&RunModel]) -> Self {
        let law = models[0].plant.air.fit.law;
        let one_law = models.iter().all(|m| m.plant.air.fit.law == law);
        let all_closed = models.iter().all(|m| m.controller.is_some());
        let plain = models.iter().all(|m| m.controller.as_ref().is_none_or(|c| c.terms.rhs_terms_zero()))
            && models.iter().all(|m| m.digital_loop.is_none());
        match (one_law && all_closed, LawChoice::fixed(law), plain) {
            (true, LawChoice::INTEGRATED, true) => RhsCopy::IntegratedPlain,
            (true, LawChoice::INTEGRATED, false) => RhsCopy::IntegratedTerms,
            (true, LawChoice::PAPER, true) => RhsCopy::PaperPlain,
            (true, LawChoice::PAPER, false) => RhsCopy::PaperTerms,
            _ => RhsCopy::General,
        }
    }
}

/// The parameters of a batch, transposed.
#[repr(align(64))]
pub(super) struct Params<const W: usize> {
    pub plant: <Plant as Lanes>::Soa<W>,
    pub ctrl: <Controller as Lanes>::Soa<W>,
    pub closed: [bool; W],
    pub fh0_design: [f64; W],
    /// The copy of the right-hand side this batch runs, chosen once.
    copy: RhsCopy,
    /// The batch's sampled loop (the study's `[loop]`, the same for every
    /// lane), `None` for the continuous loop, and each lane's loop state.
    pub digital_loop: Option<DigitalLoop>,
    pub held: <LoopState as Lanes>::Soa<W>,
}

/// A controller that computes zeros (for open-loop lanes, whose outputs are masked).
fn idle_controller() -> Controller {
    Controller {
        a_rows: [[0.0; 6]; 3],
        l_gain: [0.0; 6],
        b_z: 0.0,
        b_theta: 0.0,
        m: 1.0,
        inv_m: 1.0,
        inv_g: 0.0,
        g: 0.0,
        fh0: 1e-9,
        lambda: 0.0,
        eta: 0.0,
        v_max: f64::INFINITY,
        f_act: ShortRangeModel { a_prime: 0.0, b_prime: 0.0, elec: 0.0, h_sat: 1e-9 },
        terms: LawTerms::default(),
    }
}

/// The models of a batch of `lanes`, padded to `W` with the last one.
pub(super) fn padded<'a, const W: usize>(lanes: &[Lane<'a>]) -> [&'a RunModel; W] {
    std::array::from_fn(|l| lanes[l.min(lanes.len() - 1)].model)
}

impl<const W: usize> Params<W> {
    /// The transposed problem of `lanes` (1 to `W`; padded with the last).
    ///
    /// # Panics
    /// If the lanes do not share their sampled loop (a sample boundary is one
    /// step for the whole batch; the runner splits batches by loop).
    #[inline(always)]
    pub fn new(lanes: &[Lane<'_>]) -> Self {
        let models = padded::<W>(lanes);
        let mut par = Self::unset(&models);
        assert!(
            models.iter().all(|m| m.digital_loop == par.digital_loop),
            "the lanes of a batch share their [loop] (a sample boundary is one step for all)"
        );
        for l in 0..W {
            par.set_lane(l, &lanes[l.min(lanes.len() - 1)]);
        }
        par
    }

    /// The problem of the first `W` of `lanes` (padded with the last), with
    /// the copy of the right-hand side chosen for all of them: the batch's
    /// lanes are refilled from the rest ([`Self::set_lane`]). The adaptive
    /// kernel's batches (the continuous loop only).
    pub fn refilled(lanes: &[&Lane<'_>]) -> Self {
        let models: Vec<&RunModel> = lanes.iter().map(|l| l.model).collect();
        let mut par = Self::unset(&models);
        for l in 0..W {
            par.set_lane(l, lanes[l.min(lanes.len() - 1)]);
        }
        par
    }

    /// A batch of `models` with the copy of the right-hand side chosen for
    /// them and their first's loop, before any lane is set.
    fn unset(models: &[&RunModel]) -> Self {
        Params {
            plant: Plant::zeroed(),
            ctrl: Controller::zeroed(),
            closed: [false; W],
            fh0_design: [0.0; W],
            copy: RhsCopy::of(models),
            digital_loop: models[0].digital_loop,
            held: LoopState::zeroed(),
        }
    }

    /// Lane `l` runs `lane` from now on.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, lane: &Lane<'_>) {
        let m = lane.model;
        LoopState::set(&mut self.held, l, &lane.start.held);
        Plant::set(&mut self.plant, l, &m.plant);
        Controller::set(&mut self.ctrl, l, m.controller.as_ref().unwrap_or(&idle_controller()));
        self.closed[l] = m.controller.is_some();
        self.fh0_design[l] = m.fh0_design;
    }

    /// `dx/dt` of every lane at disk `d` with noise `w`: the per-lane formula of
    /// [`RunModel::rhs`] (with the controller masked instead of optional), in
    /// three passes over the lanes — tip forces, controller, body — so that each
    /// loop keeps few values live and vectorises without spilling. The body is
    /// not inlined into the step (one non-inlined copy per [`Level`]): one
    /// copy of the code instead of four per step keeps the loop in the CPU's
    /// decoded-instruction cache.
    ///
    /// The batch runs the copy chosen for it once ([`RhsCopy`]).
    #[inline(always)]
    pub fn rhs<Lv: Level>(
        &self,
        lv: Lv,
        x: &State<W>,
        d: &<DiskInput as Lanes>::Soa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    ) {
        const INT: u8 = LawChoice::INTEGRATED;
        const PAP: u8 = LawChoice::PAPER;
        match self.copy {
            RhsCopy::IntegratedPlain => lv.rhs::<W, INT, true, false, Self>(self, x, d, w, out, aux),
            RhsCopy::IntegratedTerms => lv.rhs::<W, INT, true, true, Self>(self, x, d, w, out, aux),
            RhsCopy::PaperPlain => lv.rhs::<W, PAP, true, false, Self>(self, x, d, w, out, aux),
            RhsCopy::PaperTerms => lv.rhs::<W, PAP, true, true, Self>(self, x, d, w, out, aux),
            RhsCopy::General => lv.rhs::<W, { LawChoice::PER_MODEL }, false, true, Self>(self, x, d, w, out, aux),
        }
    }

    /// The body of [`Self::rhs`] for law choice `L`; `CLOSED` = every lane is
    /// closed loop. Inlined into one non-inlined copy per level.
    #[inline(always)]
    pub fn rhs_body<const L: u8, const CLOSED: bool, const TERMS: bool>(
        &self,
        x: &State<W>,
        d: &<DiskInput as Lanes>::Soa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    ) {
        let xp = |l: usize| -> [f64; 6] { std::array::from_fn(|i| x[i][l]) };
        for l in 0..W {
            let plant = Plant::get(&self.plant, l);
            let tip = plant.tip(&xp(l), &DiskInput::get(d, l));
            aux.h[l] = tip.h;
            aux.f_tip[l] = plant.tip_forces_as::<L>(&tip);
        }
        if TERMS && self.digital_loop.is_some() {
            // A sampled loop: the observer runs on the held sample and the
            // applied voltage (`RunModel::rhs_held`).
            for l in 0..W {
                let ctrl = Controller::get(&self.ctrl, l);
                let q: [f64; 6] = std::array::from_fn(|i| x[6 + i][l]);
                let (y, v) = (self.held.y_held[l], self.held.v_applied[l]);
                let (q_dot, z_dot) = ctrl.observe_held(&q, x[12][l], y, v);
                let closed = CLOSED || self.closed[l];
                for i in 0..6 {
                    out[6 + i][l] = if closed { q_dot[i] } else { 0.0 };
                }
                out[12][l] = if closed { z_dot } else { 0.0 };
                aux.v[l] = if closed { v } else { 0.0 };
            }
        } else {
            self.controller_pass::<TERMS, CLOSED>(x, w, out, aux);
        }
        for l in 0..W {
            let plant = Plant::get(&self.plant, l);
            let f = plant.body_derivatives(&xp(l), &DiskInput::get(d, l), aux.f_tip[l], plant.cantilever.g * aux.v[l]);
            for i in 0..6 {
                out[i][l] = f[i];
            }
        }
    }

    /// The controller pass of [`Self::rhs_body`] for the continuous loop:
    /// observer and law at this stage's measurement.
    #[inline(always)]
    fn controller_pass<const TERMS: bool, const CLOSED: bool>(
        &self,
        x: &State<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    ) {
        for l in 0..W {
            let ctrl = Controller::get(&self.ctrl, l);
            let q: [f64; 6] = std::array::from_fn(|i| x[6 + i][l]);
            let y = self.measured(l, aux, w);
            let co = ctrl.evaluate_as::<TERMS>(&q, x[12][l], y);
            let closed = CLOSED || self.closed[l];
            for i in 0..6 {
                out[6 + i][l] = if closed { co.q_dot[i] } else { 0.0 };
            }
            out[12][l] = if closed { co.z_dot } else { 0.0 };
            aux.v[l] = if closed { co.v } else { 0.0 };
        }
    }

    /// The measurement `y = h - FH0ᵈ + noise` (m) of lane `l` at a stage
    /// whose gap is in `aux`, with sensor noise `w`.
    #[inline(always)]
    pub fn measured(&self, l: usize, aux: &AuxSoa<W>, w: &[f64; W]) -> f64 {
        aux.h[l] - self.fh0_design[l] + w[l]
    }

    /// What the statistics take from the controller at the step start
    /// (stage 0), for lane `l` with state `x`, that stage's outputs `aux` and
    /// sensor noise `w`: whether the amplifier limit is active ([`at_limit`]
    /// of the clipped voltage, the rule of [`Controller::evaluate`]) and the
    /// observer error `y - x̂5` (m; NaN open loop). Computed here once per
    /// step rather than in every stage of the right-hand side. `SAMPLED`:
    /// the batch runs a sampled loop (the caller decides once per step).
    #[inline(always)]
    pub fn stage0_controller<const SAMPLED: bool>(
        &self,
        l: usize,
        x: &State<W>,
        aux: &AuxSoa<W>,
        w: &[f64; W],
    ) -> (bool, f64) {
        debug_assert_eq!(SAMPLED, self.digital_loop.is_some());
        let closed = self.closed[l];
        let (saturated, y) = if SAMPLED {
            (self.held.saturated[l], self.held.y_held[l])
        } else {
            (at_limit(aux.v[l], self.ctrl.v_max[l]), self.measured(l, aux, w))
        };
        (closed & saturated, if closed { y - x[10][l] } else { f64::NAN })
    }
}

impl<const W: usize> Body<W> for Params<W> {
    #[inline(always)]
    fn body<const L: u8, const CLOSED: bool, const TERMS: bool>(
        &self,
        x: &State<W>,
        d: &DiskSoa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    ) {
        self.rhs_body::<L, CLOSED, TERMS>(x, d, w, out, aux)
    }
}
