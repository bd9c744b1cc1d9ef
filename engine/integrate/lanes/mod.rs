//! The batched kernel: `W` runs advance together in structure-of-arrays lanes
//! (docs/model.md §9 per lane).
//!
//! Every per-lane parameter lives in an `[f64; W]` array (the `*Soa` types
//! below transpose the model structs), and so do the state, the stage
//! derivatives and the statistics. Each stage runs one loop over the lanes that
//! evaluates the same scalar physics as the oracle
//! ([`super::oracle::simulate`]) — plant, air bearing, forces, contact,
//! observer, law — with selects instead of branches, so the compiler
//! vectorises it. Open-loop lanes and lanes that have diverged are masked: a
//! frozen lane keeps its state and statistics while its neighbours go on.
//! Nothing is allocated inside the step loop.
//!
//! The disk is evaluated by phasor rotation (one complex multiply per tone and
//! half step, projected onto the three pads, with an exact `sin_cos` every
//! [`RENORM_HALF_STEPS`] half steps), and bumps only near the pads (both in
//! `disk.rs`); this is the one place the kernel differs from the oracle: by
//! about 1e-11 relative at most (a peak-to-peak of nearly equal extremes;
//! tested to 1e-9).

// Lane loops index several SoA arrays by the same lane: that is the layout.
#![allow(clippy::needless_range_loop)]

mod disk;

use super::isa::Isa;
use super::noise::SensorNoise;
use super::rk4::rk4_combine;
use super::start::{fade, InitialState};
use super::system::{Numerics, RunModel, GAP_LIMITS, STATES};
use super::trace::{NoTrace, StepObserver, TraceRow};
use crate::control::law::at_limit;
use crate::control::{Controller, DigitalLoop, LawTerms, LoopState, MAX_DELAY};
use crate::math::LnCoefficients;
use crate::model::air_bearing::{AirBearingModel, LawChoice};
use crate::model::cantilever::CantileverLumped;
use crate::model::contact::ContactModel;
use crate::model::params::AirBearingLaw;
use crate::model::plant::DiskInput;
use crate::model::short_range::ShortRangeModel;
use crate::model::Plant;
use crate::stats::{RunStats, Sample, StatsAccumulator};
use disk::DiskLanes;

/// The lane widths the kernel is compiled for. Results do not depend on the
/// width (tested); only speed does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LaneWidth {
    /// One run at a time.
    W1,
    /// 2 lanes.
    W2,
    /// 4 lanes (one 256-bit vector per value).
    W4,
    /// 8 lanes.
    W8,
    /// 16 lanes.
    W16,
}

impl LaneWidth {
    /// Every width, narrowest first.
    pub const ALL: [LaneWidth; 5] = [LaneWidth::W1, LaneWidth::W2, LaneWidth::W4, LaneWidth::W8, LaneWidth::W16];

    /// Lanes per batch.
    pub const fn lanes(self) -> usize {
        match self {
            LaneWidth::W1 => 1,
            LaneWidth::W2 => 2,
            LaneWidth::W4 => 4,
            LaneWidth::W8 => 8,
            LaneWidth::W16 => 16,
        }
    }

    /// The width of `n` lanes, if the kernel is compiled for it.
    pub fn from_lanes(n: usize) -> Option<Self> {
        LaneWidth::ALL.into_iter().find(|w| w.lanes() == n)
    }
}

impl std::fmt::Display for LaneWidth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.lanes())
    }
}

/// Lane width for runs with `tones` disk tones and (if `bumps`) bumps at
/// kernel level `isa`: the fastest on the measured scenarios
/// (`benches/README.md`). With AVX-512 (x86-64-v4) 8 lanes, one 512-bit
/// vector per value, on both scenarios. With AVX2 and FMA (x86-64-v3) 8
/// lanes for a disk of few tones and no bumps (the right-hand side dominates;
/// 8 and 4 lanes within 5 % of each other) and 4 for many tones or bumps (the
/// disk dominates: on an AVX2-only EPYC, 4 lanes were 3 % faster in the kernel
/// bench on 2 threads and 11 % end to end on the yield-baseline study; a batch
/// of 16 tones needs about 16 KB at 4 lanes and 32 KB, all of Zen 3's L1D, at
/// 8; `benches/README.md`). The baseline (no FMA; a fallback, not measured)
/// takes 4 lanes for one tone and 8 for many tones or bumps. Results do not
/// depend on it.
pub fn preferred_lanes(tones: usize, bumps: bool, isa: Isa) -> LaneWidth {
    let busy_disk = tones >= 4 || bumps;
    match isa {
        Isa::V4 => LaneWidth::W8,
        Isa::V3 if busy_disk => LaneWidth::W4,
        Isa::V3 => LaneWidth::W8,
        _ if busy_disk => LaneWidth::W8,
        _ => LaneWidth::W4,
    }
}

/// [`preferred_lanes`] for runs like `model` at the active kernel level.
pub fn lanes_for(model: &RunModel) -> LaneWidth {
    preferred_lanes(model.disk.tones.len(), !model.disk.bumps.is_empty(), Isa::active())
}

/// Simulate `lanes` (at most `width` of them) as one batch of the kernel
/// compiled for `width`, with `observer` at every step start; statistics in
/// lane order.
pub fn simulate_batch<O: StepObserver>(
    lanes: &mut [Lane<'_>],
    width: LaneWidth,
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    match width {
        LaneWidth::W1 => simulate_lanes_observed::<1, O>(lanes, num, observer),
        LaneWidth::W2 => simulate_lanes_observed::<2, O>(lanes, num, observer),
        LaneWidth::W4 => simulate_lanes_observed::<4, O>(lanes, num, observer),
        LaneWidth::W8 => simulate_lanes_observed::<8, O>(lanes, num, observer),
        LaneWidth::W16 => simulate_lanes_observed::<16, O>(lanes, num, observer),
    }
}

/// Half steps between exact re-evaluations of the disk phasors.
pub const RENORM_HALF_STEPS: u64 = 1024;

/// One lane's inputs: its dynamics, where it starts and its noise stream.
pub struct Lane<'a> {
    /// The run's dynamics.
    pub model: &'a RunModel,
    /// Its state at `t = 0` (docs/model.md §14).
    pub start: InitialState,
    /// The run's sensor noise.
    pub noise: &'a mut SensorNoise,
}

/// Generates `$soa<W>`: the struct `$t` with every field as a `[T; W]` array,
/// and `set`/`get` of lane `l`. Nested structs use their own SoA type.
/// `soa!(merge …)` adds `merge`, which sets lane `l` to `v` where `mask` is
/// all ones and keeps it where it is zero ([`Blend`]: no select, so no
/// masked store).
macro_rules! soa {
    (merge $soa:ident for $t:ident { $($f:ident : $ft:ty),* $(,)? }) => {
        soa!($soa for $t { $($f: $ft),* });

        impl<const W: usize> $soa<W> {
            #[inline(always)]
            fn merge(&mut self, l: usize, v: &$t, mask: u64) {
                $(self.$f[l] = Blend::blend(v.$f, self.$f[l], mask);)*
            }
        }
    };
    ($soa:ident for $t:ident { $($f:ident : $ft:ty),* $(,)? } $(nested { $($n:ident : $nt:ident),* $(,)? })?) => {
        #[derive(Clone, Copy)]
        #[repr(align(64))]
        struct $soa<const W: usize> {
            $($f: [$ft; W],)*
            $($($n: $nt<W>,)*)?
        }

        impl<const W: usize> $soa<W> {
            fn zeroed() -> Self {
                $soa { $($f: [<$ft>::default(); W],)* $($($n: $nt::zeroed(),)*)? }
            }

            #[allow(dead_code)]
            fn set(&mut self, l: usize, v: &$t) {
                $(self.$f[l] = v.$f;)*
                $($(self.$n.set(l, &v.$n);)*)?
            }

            #[inline(always)]
            fn get(&self, l: usize) -> $t {
                $t { $($f: self.$f[l],)* $($($n: self.$n.get(l),)*)? }
            }
        }
    };
}

/// A value chosen bitwise by a mask: `a` where `mask` is all ones, `b` where
/// it is zero. AVX2 has no cheap masked store on AMD's cores (`vmaskmovpd` is
/// microcoded there), and LLVM turns `x = if m { a } else { x }` into one;
/// with the mask an opaque `u64` from memory the merge stays three bit
/// operations and a plain store.
trait Blend: Copy {
    fn blend(a: Self, b: Self, mask: u64) -> Self;
}

impl Blend for f64 {
    #[inline(always)]
    fn blend(a: f64, b: f64, mask: u64) -> f64 {
        f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
    }
}

impl Blend for i64 {
    #[inline(always)]
    fn blend(a: i64, b: i64, mask: u64) -> i64 {
        (a & mask as i64) | (b & !mask as i64)
    }
}

impl Blend for bool {
    #[inline(always)]
    fn blend(a: bool, b: bool, mask: u64) -> bool {
        (a & (mask != 0)) | (b & (mask == 0))
    }
}

soa!(CantileverSoa for CantileverLumped { k_c: f64, b: f64, m: f64, g: f64 });
soa!(LnSoa for LnCoefficients {
    c0: f64, c1: f64, c2: f64, c3: f64, c4: f64, c5: f64, c6: f64, c7: f64, c8: f64, c9: f64, c10: f64,
    sqrt2: f64, exp_offset: f64, ln2_hi: f64, ln2_lo: f64, one: f64, half: f64,
    exp_mask: u64, exp_2p52: u64, mantissa_mask: u64,
});
soa!(AirSoa for AirBearingModel {
    law: AirBearingLaw, beta_k: f64, alpha_k: f64, k_floor: f64, beta_c: f64, alpha_c: f64, c_knee_nm: f64,
    h_star_nm: f64, g_star: f64, fh0_nm: f64, g_fh0: f64, h_min_paper_nm: f64,
} nested { ln: LnSoa });
soa!(ShortRangeSoa for ShortRangeModel { a_prime: f64, b_prime: f64, elec: f64, h_sat: f64 });
soa!(ContactSoa for ContactModel { h_contact: f64, k: f64, c: f64 });
soa!(PlantSoa for Plant {
    m_body: f64, inertia: f64, k_t: f64, c_t: f64, k_l: f64, c_l: f64, d_l: f64, d_t: f64, l: f64, fh0: f64,
    c_c: f64, reaction: f64, velocity: f64, inv_m_body: f64, inv_inertia: f64, inv_m: f64,
} nested { cantilever: CantileverSoa, air: AirSoa, short_range: ShortRangeSoa, contact: ContactSoa });
soa!(LawTermsSoa for LawTerms { rho: f64, inv_phi: f64, k_z: f64, a_y: f64, a_e: f64, d_in: f64, z_scale: f64 });
soa!(ControllerScalarsSoa for ControllerScalars {
    b_z: f64, b_theta: f64, m: f64, inv_m: f64, inv_g: f64, g: f64, fh0: f64, lambda: f64, eta: f64, v_max: f64,
} nested { f_act: ShortRangeSoa, terms: LawTermsSoa });

/// The scalar fields of a [`Controller`] (its matrices are transposed apart).
struct ControllerScalars {
    b_z: f64,
    b_theta: f64,
    m: f64,
    inv_m: f64,
    inv_g: f64,
    g: f64,
    fh0: f64,
    lambda: f64,
    eta: f64,
    v_max: f64,
    f_act: ShortRangeModel,
    terms: LawTerms,
}

/// A batch's controllers, with the observer rows and gains stored lane-minor
/// (`a_rows[r][c][lane]`) so that each coefficient is one contiguous vector
/// load rather than a gather across lanes.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct ControllerSoa<const W: usize> {
    a_rows: [[[f64; W]; 6]; 3],
    l_gain: [[f64; W]; 6],
    scalars: ControllerScalarsSoa<W>,
}

impl<const W: usize> ControllerSoa<W> {
    fn zeroed() -> Self {
        ControllerSoa { a_rows: [[[0.0; W]; 6]; 3], l_gain: [[0.0; W]; 6], scalars: ControllerScalarsSoa::zeroed() }
    }

    fn set(&mut self, l: usize, c: &Controller) {
        for r in 0..3 {
            for j in 0..6 {
                self.a_rows[r][j][l] = c.a_rows[r][j];
            }
        }
        for j in 0..6 {
            self.l_gain[j][l] = c.l_gain[j];
        }
        let Controller { b_z, b_theta, m, inv_m, inv_g, g, fh0, lambda, eta, v_max, f_act, terms, .. } = *c;
        self.scalars
            .set(l, &ControllerScalars { b_z, b_theta, m, inv_m, inv_g, g, fh0, lambda, eta, v_max, f_act, terms });
    }

    #[inline(always)]
    fn get(&self, l: usize) -> Controller {
        let ControllerScalars { b_z, b_theta, m, inv_m, inv_g, g, fh0, lambda, eta, v_max, f_act, terms } =
            self.scalars.get(l);
        Controller {
            a_rows: std::array::from_fn(|r| std::array::from_fn(|j| self.a_rows[r][j][l])),
            l_gain: std::array::from_fn(|j| self.l_gain[j][l]),
            b_z,
            b_theta,
            m,
            inv_m,
            inv_g,
            g,
            fh0,
            lambda,
            eta,
            v_max,
            f_act,
            terms,
        }
    }
}
soa!(LoopStateSoa for LoopState {
    y_filtered: f64, y_held: f64, ring: [f64; MAX_DELAY + 1], v_applied: f64, saturated: bool,
});
soa!(DiskSoa for DiskInput { z_l: f64, v_l: f64, z_t: f64, v_t: f64, z_tip: f64, v_tip: f64 });

impl<const W: usize> DiskSoa<W> {
    /// Every height and rate weighted by the fade-in `r` of `num` at time
    /// `t` (s), while it fades in ([`fade`]; the oracle's
    /// [`Numerics::disk_at`]).
    #[inline(always)]
    fn fade_in(&mut self, num: &Numerics, t: f64) {
        if num.fading(t) {
            let r = fade(t, num.fade_in);
            for a in [&mut self.z_l, &mut self.v_l, &mut self.z_t, &mut self.v_t, &mut self.z_tip, &mut self.v_tip] {
                for v in a.iter_mut() {
                    *v *= r;
                }
            }
        }
    }
}
soa!(merge StatsSoa for StatsAccumulator {
    n: i64, sum_d: f64, sum_d2: f64, h_min: f64, h_max: f64, max_abs_d: f64, contact_steps: i64, events: i64,
    prev_contact: bool, max_pen: f64, sum_v: f64, sum_v2: f64, v_min: f64, v_max: f64, sat_steps: i64, sum_e2: f64,
    shift_d: f64, shift_v: f64, first_contact: i64,
});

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

/// A value on a 64-byte boundary. A batch's arrays are rows of `W` lanes,
/// 32 bytes at 4 lanes and 64 at 8: on such a boundary no vector load of a
/// row straddles two cache lines (which costs a second load). Every array
/// the step reads (the `*Soa` structs, [`Params`], the tones, the state
/// buffers) is aligned so: with only the alignment of `f64`, where an array
/// lands would differ per thread and binary, and so would its speed
/// (`benches/README.md`).
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Aligned<T>(T);

/// Per-lane side outputs of a stage.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct AuxSoa<const W: usize> {
    h: [f64; W],
    f_tip: [f64; W],
    v: [f64; W],
}

type State<const W: usize> = [[f64; W]; STATES];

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
        let law = models[0].plant.air.law;
        let one_law = models.iter().all(|m| m.plant.air.law == law);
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
struct Params<const W: usize> {
    plant: PlantSoa<W>,
    ctrl: ControllerSoa<W>,
    closed: [bool; W],
    fh0_design: [f64; W],
    /// The copy of the right-hand side this batch runs, chosen once.
    copy: RhsCopy,
    /// The batch's sampled loop (the study's `[loop]`, the same for every
    /// lane), `None` for the continuous loop, and each lane's loop state.
    digital_loop: Option<DigitalLoop>,
    held: LoopStateSoa<W>,
}

impl<const W: usize> Params<W> {
    /// `dx/dt` of every lane at disk `d` with noise `w`: the per-lane formula of
    /// [`RunModel::rhs`] (with the controller masked instead of optional), in
    /// three passes over the lanes — tip forces, controller, body — so that each
    /// loop keeps few values live and vectorises without spilling. The body is
    /// not inlined into the step ([`rhs_at_baseline`] and its twins per
    /// [`Isa`]): one copy of the code instead of four per step keeps the loop in
    /// the CPU's decoded-instruction cache.
    ///
    /// The batch runs the copy chosen for it once ([`RhsCopy`]).
    #[inline(always)]
    fn rhs<const ISA: u8>(&self, x: &State<W>, d: &DiskSoa<W>, w: &[f64; W], out: &mut State<W>, aux: &mut AuxSoa<W>) {
        const INT: u8 = LawChoice::INTEGRATED;
        const PAP: u8 = LawChoice::PAPER;
        match self.copy {
            RhsCopy::IntegratedPlain => self.rhs_at::<ISA, INT, true, false>(x, d, w, out, aux),
            RhsCopy::IntegratedTerms => self.rhs_at::<ISA, INT, true, true>(x, d, w, out, aux),
            RhsCopy::PaperPlain => self.rhs_at::<ISA, PAP, true, false>(x, d, w, out, aux),
            RhsCopy::PaperTerms => self.rhs_at::<ISA, PAP, true, true>(x, d, w, out, aux),
            RhsCopy::General => self.rhs_at::<ISA, { LawChoice::PER_MODEL }, false, true>(x, d, w, out, aux),
        }
    }

    /// [`Self::rhs`] for law choice `L` (`CLOSED` = every lane is closed loop)
    /// in the copy compiled for level `ISA`.
    #[inline(always)]
    fn rhs_at<const ISA: u8, const L: u8, const CLOSED: bool, const TERMS: bool>(
        &self,
        x: &State<W>,
        d: &DiskSoa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    ) {
        match ISA {
            // SAFETY: `kernel::<_, _, ISA>` with ISA = V3 or V4 runs only inside
            // `kernel_v3`/`kernel_v4`, which `simulate_lanes_at` enters after
            // asserting the CPU has the level (and `kernel` debug-asserts it).
            #[cfg(target_arch = "x86_64")]
            ISA_V4 => unsafe { rhs_at_v4::<W, L, CLOSED, TERMS>(self, x, d, w, out, aux) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above, for V3.
            ISA_V3 => unsafe { rhs_at_v3::<W, L, CLOSED, TERMS>(self, x, d, w, out, aux) },
            _ => rhs_at_baseline::<W, L, CLOSED, TERMS>(self, x, d, w, out, aux),
        }
    }

    /// The body of [`Self::rhs`] for law choice `L`; `CLOSED` = every lane is
    /// closed loop. Inlined into one non-inlined copy per level.
    #[inline(always)]
    fn rhs_body<const L: u8, const CLOSED: bool, const TERMS: bool>(
        &self,
        x: &State<W>,
        d: &DiskSoa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    ) {
        let xp = |l: usize| -> [f64; 6] { std::array::from_fn(|i| x[i][l]) };
        for l in 0..W {
            let plant = self.plant.get(l);
            let tip = plant.tip(&xp(l), &d.get(l));
            aux.h[l] = tip.h;
            aux.f_tip[l] = plant.tip_forces_as::<L>(&tip);
        }
        if TERMS && self.digital_loop.is_some() {
            // A sampled loop: the observer runs on the held sample and the
            // applied voltage (`RunModel::rhs_held`).
            for l in 0..W {
                let ctrl = self.ctrl.get(l);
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
            let plant = self.plant.get(l);
            let f = plant.body_derivatives(&xp(l), &d.get(l), aux.f_tip[l], plant.cantilever.g * aux.v[l]);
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
            let ctrl = self.ctrl.get(l);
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
    fn measured(&self, l: usize, aux: &AuxSoa<W>, w: &[f64; W]) -> f64 {
        aux.h[l] - self.fh0_design[l] + w[l]
    }

    /// What the statistics take from the controller at the step start
    /// (stage 0), for lane `l` with state `x`, that stage's outputs `aux` and
    /// sensor noise `w`: whether the amplifier limit is active ([`at_limit`]
    /// of the clipped voltage, the rule of [`Controller::evaluate`]) and the
    /// observer error `y - x̂5` (m; NaN open loop). Computed here once per
    /// step rather than in every stage of the right-hand side.
    #[inline(always)]
    fn stage0_controller(&self, l: usize, x: &State<W>, aux: &AuxSoa<W>, w: &[f64; W]) -> (bool, f64) {
        let closed = self.closed[l];
        let (saturated, y) = if self.digital_loop.is_some() {
            (self.held.saturated[l], self.held.y_held[l])
        } else {
            (at_limit(aux.v[l], self.ctrl.scalars.v_max[l]), self.measured(l, aux, w))
        };
        (closed & saturated, if closed { y - x[10][l] } else { f64::NAN })
    }
}

impl<'a> Lane<'a> {
    /// Run `model` with noise `noise`, starting where `num` says
    /// ([`Numerics::start_of`]).
    pub fn new(model: &'a RunModel, noise: &'a mut SensorNoise, num: &Numerics) -> Self {
        Lane { start: num.start_of(model), model, noise }
    }
}

/// Simulate up to `W` runs together; returns their statistics in lane order.
/// Fewer than `W` lanes are padded with masked copies of the last lane.
pub fn simulate_lanes<const W: usize>(lanes: &mut [Lane<'_>], num: &Numerics) -> Vec<RunStats> {
    simulate_lanes_observed::<W, NoTrace>(lanes, num, &mut NoTrace)
}

/// [`simulate_lanes`] with `observer` receiving every step start of every
/// active lane (after the divergence check, as the statistics see it), at the
/// process's kernel level ([`Isa::active`]).
pub fn simulate_lanes_observed<const W: usize, O: StepObserver>(
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    simulate_lanes_at::<W, O>(Isa::active(), lanes, num, observer)
}

/// [`simulate_lanes_observed`] in the kernel copy compiled for `isa`.
///
/// # Panics
/// If this CPU lacks `isa` ([`Isa::supported`]).
pub fn simulate_lanes_at<const W: usize, O: StepObserver>(
    isa: Isa,
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    assert!(isa.supported(), "this CPU cannot run the {isa} kernel");
    match isa {
        // SAFETY: the CPU has every feature of the level (asserted above).
        #[cfg(target_arch = "x86_64")]
        Isa::V4 => unsafe { kernel_v4::<W, O>(lanes, num, observer) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::V3 => unsafe { kernel_v3::<W, O>(lanes, num, observer) },
        _ => kernel::<W, O, ISA_BASELINE>(lanes, num, observer),
    }
}

/// [`Isa`] as a const parameter of the kernel.
const ISA_BASELINE: u8 = 0;
#[cfg(target_arch = "x86_64")]
const ISA_V3: u8 = 1;
#[cfg(target_arch = "x86_64")]
const ISA_V4: u8 = 2;

/// The level a kernel const parameter stands for.
const fn isa_of(isa: u8) -> Isa {
    match isa {
        1 => Isa::V3,
        2 => Isa::V4,
        _ => Isa::Baseline,
    }
}

/// One non-inlined copy of [`Params::rhs_body`] named `$rhs`, with the
/// attributes `$attr` (a level's `target_feature`, none for the baseline).
macro_rules! rhs_copy {
    ($rhs:ident $(, #[$attr:meta])*) => {
        $(#[$attr])*
        #[inline(never)]
        fn $rhs<const W: usize, const L: u8, const CLOSED: bool, const TERMS: bool>(
            par: &Params<W>,
            x: &State<W>,
            d: &DiskSoa<W>,
            w: &[f64; W],
            out: &mut State<W>,
            aux: &mut AuxSoa<W>,
        ) {
            par.rhs_body::<L, CLOSED, TERMS>(x, d, w, out, aux)
        }
    };
}

rhs_copy!(rhs_at_baseline);

/// The kernel and its right-hand side compiled for the CPU features
/// `$features` of level `$isa`: `$kernel` is the step loop, `$rhs` the one
/// non-inlined copy of [`Params::rhs_body`] it calls.
macro_rules! kernel_at_level {
    ($kernel:ident, $rhs:ident, $isa:ident, $features:literal) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        fn $kernel<const W: usize, O: StepObserver>(
            lanes: &mut [Lane<'_>],
            num: &Numerics,
            observer: &mut O,
        ) -> Vec<RunStats> {
            kernel::<W, O, $isa>(lanes, num, observer)
        }

        rhs_copy!($rhs, #[cfg(target_arch = "x86_64")], #[target_feature(enable = $features)]);
    };
}

kernel_at_level!(kernel_v3, rhs_at_v3, ISA_V3, "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c");
kernel_at_level!(
    kernel_v4,
    rhs_at_v4,
    ISA_V4,
    "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c,avx512f,avx512bw,avx512cd,avx512dq,avx512vl"
);

/// The step loop of [`simulate_lanes_at`], inlined into one function per
/// level (`ISA`, see [`isa_of`]) so that it is compiled with that level's
/// features.
#[inline(always)]
fn kernel<const W: usize, O: StepObserver, const ISA: u8>(
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    debug_assert!(isa_of(ISA).supported());
    let n = lanes.len();
    assert!(n > 0 && n <= W, "1..={W} lanes, got {n}");
    let models: [&RunModel; W] = std::array::from_fn(|l| lanes[l.min(n - 1)].model);
    let mut par = Params {
        plant: PlantSoa::zeroed(),
        ctrl: ControllerSoa::zeroed(),
        closed: [false; W],
        fh0_design: [0.0; W],
        copy: RhsCopy::of(&models),
        digital_loop: models[0].digital_loop,
        held: LoopStateSoa::zeroed(),
    };
    assert!(
        models.iter().all(|m| m.digital_loop == par.digital_loop),
        "the lanes of a batch share their [loop] (a sample boundary is one step for all)"
    );
    for (l, m) in models.iter().enumerate() {
        par.held.set(l, &lanes[l.min(n - 1)].start.held);
        par.plant.set(l, &m.plant);
        par.ctrl.set(l, m.controller.as_ref().unwrap_or(&idle_controller()));
        par.closed[l] = m.controller.is_some();
        par.fh0_design[l] = m.fh0_design;
    }
    let dt = num.dt;
    let dt_6 = dt / 6.0;
    let noisy = lanes.iter().any(|l| l.noise.is_active());
    let mut disk = DiskLanes::new(models.map(|m| (&m.disk, &m.pads)), dt);
    // On cache-line boundaries, as every batch array here (`Aligned`).
    let mut x_buf = Aligned([[0.0; W]; STATES]);
    for l in 0..W {
        let x0 = &lanes[l.min(n - 1)].start.x;
        for i in 0..STATES {
            x_buf.0[i][l] = x0[i];
        }
    }
    let mut k_buf = Aligned([[[0.0; W]; STATES]; 4]);
    let mut stage_buf = Aligned([[0.0; W]; STATES]);
    let (x, k, stage) = (&mut x_buf.0, &mut k_buf.0, &mut stage_buf.0);
    let mut aux = AuxSoa { h: [0.0; W], f_tip: [0.0; W], v: [0.0; W] };
    let mut active: [bool; W] = std::array::from_fn(|l| l < n);
    // `active` as a bit mask for every state element, refreshed when a lane
    // stops: the masked update is then one flat loop of bit blends.
    let mut on_buf = Aligned(on_mask(&active));
    let on = &mut on_buf.0;
    // Every lane active (the common case): the update stores without masks.
    let mut all_on = active.iter().all(|&a| a);
    let mut stats = StatsSoa::<W>::zeroed();
    for l in 0..W {
        stats.set(l, &StatsAccumulator::default());
    }
    let mut diverged_at = [f64::NAN; W];
    let mut noise_buf = Aligned([0.0; W]);
    let noise = &mut noise_buf.0;
    let mut d0 = DiskSoa::zeroed();
    let mut dh = DiskSoa::zeroed();
    disk.sample(&mut d0);
    d0.fade_in(num, 0.0);
    for step in 0..=num.steps {
        let t = step as f64 * dt;
        if noisy {
            for l in 0..n {
                noise[l] = if active[l] { lanes[l].noise.next_sample() } else { 0.0 };
            }
        }
        if let Some(lp) = par.digital_loop {
            // The sampled loop at the step start: sensor, sample and command,
            // delay, amplifier (`RunModel::advance_loop`), per lane.
            for l in 0..W {
                let plant = par.plant.get(l);
                let xp: [f64; 6] = std::array::from_fn(|i| x[i][l]);
                let y = plant.tip(&xp, &d0.get(l)).h - par.fh0_design[l] + noise[l];
                let ctrl = par.ctrl.get(l);
                let q: [f64; 6] = std::array::from_fn(|i| x[6 + i][l]);
                let z = x[12][l];
                let mut st = par.held.get(l);
                st.advance(&lp, step as u64, y, |yh| {
                    let co = ctrl.evaluate(&q, z, yh);
                    (co.v, co.saturated)
                });
                par.held.set(l, &st);
            }
        }
        par.rhs::<ISA>(x, &d0, noise, &mut k[0], &mut aux);
        let mut any = false;
        let mut stopped = false;
        let mut stops = [false; W];
        for l in 0..W {
            let finite = (0..STATES).fold(true, |ok, i| ok & x[i][l].is_finite());
            let h = aux.h[l];
            let ok = finite & (h >= GAP_LIMITS.0) & (h <= GAP_LIMITS.1);
            stops[l] = active[l] & !ok;
            stopped |= stops[l];
            active[l] &= ok;
            any |= active[l];
        }
        if stopped {
            // Rare: a branch rather than a select, which would be a masked store.
            for l in 0..W {
                if stops[l] {
                    diverged_at[l] = t;
                }
            }
            *on = on_mask(&active);
            all_on = false;
        }
        if step == num.steps || !any {
            break;
        }
        // The first contact, from t = 0 (`StatsAccumulator::watch`; frozen
        // lanes keep theirs).
        for l in 0..W {
            let first = (par.plant.contact.h_contact[l] - aux.h[l] > 0.0) & (stats.first_contact[l] < 0) & active[l];
            stats.first_contact[l] += first as i64 * (step as i64 + 1);
        }
        if O::ACTIVE {
            for l in 0..n {
                if active[l] {
                    let plant = par.plant.get(l);
                    let xp: [f64; 6] = std::array::from_fn(|i| x[i][l]);
                    let row = TraceRow {
                        t_us: t * 1e6,
                        gap_nm: aux.h[l] * 1e9,
                        fhm_nm: (aux.h[l] - par.fh0_design[l]) * 1e9,
                        disk_nm: d0.z_tip[l] * 1e9,
                        zm_nm: x[4][l] * 1e9,
                        v_ctrl_v: aux.v[l],
                        zhat5_nm: x[10][l] * 1e9,
                        f_short_n: plant.tip(&xp, &d0.get(l)).f_sr,
                    };
                    observer.observe(l, step as u64, &row);
                }
            }
        }
        if step >= num.settle_step {
            // One loop over the lanes per case, each vectorised: the
            // accumulators' update is branch-free (`StatsAccumulator::add`).
            let after = |stats: &StatsSoa<W>, l: usize| {
                let mut a = stats.get(l);
                let (saturated, obs_err) = par.stage0_controller(l, x, &aux, noise);
                a.add(&Sample {
                    fhm: aux.h[l] - par.fh0_design[l],
                    h: aux.h[l],
                    penetration: par.plant.contact.h_contact[l] - aux.h[l],
                    v: aux.v[l],
                    saturated,
                    obs_err,
                });
                a
            };
            if all_on {
                for l in 0..W {
                    let a = after(&stats, l);
                    stats.set(l, &a);
                }
            } else {
                for l in 0..W {
                    let a = after(&stats, l);
                    stats.merge(l, &a, on[0][l]);
                }
            }
        }
        disk.advance(&mut dh);
        dh.fade_in(num, t + 0.5 * dt);
        let (k0, rest) = k.split_at_mut(1);
        let (k1, rest) = rest.split_at_mut(1);
        let (k2, k3) = rest.split_at_mut(1);
        axpy(x, 0.5 * dt, &k0[0], stage);
        par.rhs::<ISA>(stage, &dh, noise, &mut k1[0], &mut aux);
        axpy(x, 0.5 * dt, &k1[0], stage);
        par.rhs::<ISA>(stage, &dh, noise, &mut k2[0], &mut aux);
        disk.advance(&mut d0);
        d0.fade_in(num, t + dt);
        axpy(x, dt, &k2[0], stage);
        par.rhs::<ISA>(stage, &d0, noise, &mut k3[0], &mut aux);
        let ks = [&k0[0], &k1[0], &k2[0], &k3[0]];
        if all_on {
            rk4_update::<W, false>(x, ks, dt_6, on);
        } else {
            rk4_update::<W, true>(x, ks, dt_6, on);
        }
    }
    (0..n)
        .map(|l| {
            let at = (!diverged_at[l].is_nan()).then_some(diverged_at[l]);
            stats.get(l).finish(dt, par.fh0_design[l], par.closed[l], at)
        })
        .collect()
}

/// `active` spread over the state rows as bit masks (all ones = active,
/// zero = frozen).
fn on_mask<const W: usize>(active: &[bool; W]) -> [[u64; W]; STATES] {
    [std::array::from_fn(|l| if active[l] { u64::MAX } else { 0 }); STATES]
}

/// The RK4 update `x += dt/6 (k0 + 2 k1 + 2 k2 + k3)` (`dt_6` = dt/6); with
/// `MASKED`, only on the elements whose mask `on` is all ones (the others
/// keep `x`). One flat loop over the state: written as loops over rows and
/// lanes, LLVM vectorised across rows with interleaving shuffles. The mask is
/// applied with bit operations ([`Blend`]) and the whole state stored: as a
/// select, LLVM makes the update a masked store (`vmaskmovpd`), which AMD's
/// cores run in microcode.
#[inline(always)]
fn rk4_update<const W: usize, const MASKED: bool>(
    x: &mut State<W>,
    k: [&State<W>; 4],
    dt_6: f64,
    on: &[[u64; W]; STATES],
) {
    let (k0, k1, k2, k3) = (k[0].as_flattened(), k[1].as_flattened(), k[2].as_flattened(), k[3].as_flattened());
    for ((j, x), on) in x.as_flattened_mut().iter_mut().enumerate().zip(on.as_flattened()) {
        let next = rk4_combine(*x, dt_6, k0[j], k1[j], k2[j], k3[j]);
        *x = if MASKED { f64::blend(next, *x, *on) } else { next };
    }
}

/// `out = x + c k`, lane by lane, as a multiply-add.
#[inline(always)]
fn axpy<const W: usize>(x: &State<W>, c: f64, k: &State<W>, out: &mut State<W>) {
    for i in 0..STATES {
        for l in 0..W {
            out[i][l] = c.mul_add(k[i][l], x[i][l]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every array the step reads starts on a cache line (see [`Aligned`]);
    /// a type that lost its `repr(align(64))` fails here (the tones:
    /// `disk::tests::the_tones_are_on_cache_lines`).
    #[test]
    fn every_batch_array_is_on_a_cache_line() {
        fn lines<const W: usize>() -> [usize; 8] {
            use std::mem::align_of;
            [
                align_of::<Params<W>>(),
                align_of::<PlantSoa<W>>(),
                align_of::<ControllerSoa<W>>(),
                align_of::<AuxSoa<W>>(),
                align_of::<DiskSoa<W>>(),
                align_of::<StatsSoa<W>>(),
                align_of::<Aligned<State<W>>>(),
                align_of::<LoopStateSoa<W>>(),
            ]
        }
        assert_eq!(lines::<4>(), [64; 8]);
        assert_eq!(lines::<8>(), [64; 8]);
    }
}
