//! The nonlinear 3-DOF plant of docs/model.md §2 (paper Eq. 8 written out) in physical
//! coordinates: states `[z_M, ż_M, θ, θ̇, z_m, ż_m]`, deviations from the
//! force-free equilibrium at `h = FH0`.

use super::air_bearing::{AirBearingModel, LawChoice};
use super::cantilever::CantileverLumped;
use super::contact::ContactModel;
use super::params::{Actuator, BodyMass, Params};
use super::short_range::ShortRangeModel;

/// Disk surface heights and rates under the three pad positions at one instant
/// (docs/model.md §7): leading pads (`s = +d_l`), side trailing pads (`s = -d_t`) and the
/// pole tip (`s = -l`). Metres and m/s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiskInput {
    /// Height under the leading pads `z_dl` (m).
    pub z_l: f64,
    /// Rate under the leading pads `ż_dl` (m/s).
    pub v_l: f64,
    /// Height under the side trailing pads `z_dt` (m).
    pub z_t: f64,
    /// Rate under the side trailing pads `ż_dt` (m/s).
    pub v_t: f64,
    /// Height under the pole tip `z_d` (m).
    pub z_tip: f64,
    /// Rate under the pole tip `ż_d` (m/s).
    pub v_tip: f64,
}

crate::lanes!(DiskInput => DiskInputLanes { z_l: f64, v_l: f64, z_t: f64, v_t: f64, z_tip: f64, v_tip: f64 });

/// What the tip feels at one instant, beside the state derivative.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TipState {
    /// Gap `h = FH0 + z_m - z_d` (m), docs/model.md §1.
    pub h: f64,
    /// Gap rate `ḣ = ż_m - ż_d` (m/s).
    pub hdot: f64,
    /// Short-range force `F_sr` (N).
    pub f_sr: f64,
}

/// One run's plant: the slider's own (sampled) parameters, with the cantilever's
/// lumped quantities and the force laws prepared (docs/model.md §2–6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    /// Body mass (kg): `M`, or `M - m` with `body_mass = "less_tip"` (docs/model.md §13).
    pub m_body: f64,
    /// Body pitch inertia (kg·m²): `I_θ`, or `I_θ - m l²` with `"less_tip"`.
    pub inertia: f64,
    /// Side trailing-pad stiffness `k_t` (N/m), docs/model.md §2 `F_t`.
    pub k_t: f64,
    /// Side trailing-pad damping `c_t` (N·s/m), docs/model.md §2 `F_t`.
    pub c_t: f64,
    /// Leading-pad stiffness `k_l` (N/m), docs/model.md §2 `F_l`.
    pub k_l: f64,
    /// Leading-pad damping `c_l` (N·s/m), docs/model.md §2 `F_l`.
    pub c_l: f64,
    /// Mass centre to the leading pads `d_l` (m), docs/model.md §1.
    pub d_l: f64,
    /// Mass centre to the side trailing pads `d_t` (m), docs/model.md §1.
    pub d_t: f64,
    /// Mass centre to the pole tip `l` (m), docs/model.md §1.
    pub l: f64,
    /// Passive gap `FH0` (m).
    pub fh0: f64,
    /// Cantilever lumped quantities (`k_c`, `b`, `m`, `g`).
    pub cantilever: CantileverLumped,
    /// Cantilever damping `c_c` (N·s/m): as given, or `2 ζ_c sqrt(k_c m)` (docs/model.md §13).
    pub c_c: f64,
    /// The actuator's reaction on the body: 1 with `actuator = "internal"`
    /// (`-F_u` at `s = -l`), 0 with `"tip_force"` (docs/model.md §13).
    pub reaction: f64,
    /// Centre-pad air bearing.
    pub air: AirBearingModel,
    /// Short-range forces at this run's bias.
    pub short_range: ShortRangeModel,
    /// Contact penalty.
    pub contact: ContactModel,
    /// Disk velocity `V` (m/s).
    pub velocity: f64,
    /// `1/M` (1/kg): reciprocals, so the step multiplies instead of dividing.
    pub inv_m_body: f64,
    /// `1/I_θ` (1/(kg·m²)).
    pub inv_inertia: f64,
    /// `1/m` (1/kg) of the cantilever tip mass.
    pub inv_m: f64,
}

crate::lanes!(Plant => PlantLanes {
    m_body: f64, inertia: f64, k_t: f64, c_t: f64, k_l: f64, c_l: f64, d_l: f64, d_t: f64, l: f64, fh0: f64,
    c_c: f64, reaction: f64, velocity: f64, inv_m_body: f64, inv_inertia: f64, inv_m: f64,
    cantilever: CantileverLumped, air: AirBearingModel, short_range: ShortRangeModel, contact: ContactModel,
});

impl Plant {
    /// The plant of a run with parameters `p`; `nominal` supplies the reference
    /// cantilever of the mass volume rule (docs/model.md §6).
    ///
    /// The options of docs/model.md §13 apply here: the body carries `M - m` and
    /// `I_θ - m l²` with `body_mass = "less_tip"` (the tip is a mass of its
    /// own), damping ratios give `c_t = 2 ζ_t sqrt(k_t M_body)` and
    /// `c_c = 2 ζ_c sqrt(k_c m)`, and an `"internal"` actuator pushes back on
    /// the body. A non-positive body mass or inertia is refused at validation.
    pub fn new(p: &Params, nominal: &Params) -> Self {
        let cantilever = CantileverLumped::new(&p.cantilever, &nominal.cantilever);
        let s = &p.slider;
        let (m_body, inertia) = match s.body_mass {
            BodyMass::Whole => (s.mass, s.inertia),
            BodyMass::LessTip => (s.mass - cantilever.m, s.inertia - cantilever.m * s.l * s.l),
        };
        let c_t = if s.zeta_t.is_nan() { s.c_t } else { 2.0 * s.zeta_t * (s.k_t * m_body).sqrt() };
        let c = &p.cantilever;
        let c_c = if c.zeta_c.is_nan() { c.c_c } else { 2.0 * c.zeta_c * (cantilever.k_c * cantilever.m).sqrt() };
        Plant {
            m_body,
            inertia,
            k_t: s.k_t,
            c_t,
            k_l: s.k_l,
            c_l: s.c_l,
            d_l: s.d_l,
            d_t: s.d_t,
            l: s.l,
            fh0: s.fh0,
            cantilever,
            c_c,
            reaction: match c.actuator {
                Actuator::TipForce => 0.0,
                Actuator::Internal => 1.0,
            },
            air: AirBearingModel::new(&p.air_bearing, s.fh0, p.contact.h_contact),
            short_range: ShortRangeModel::new(&p.forces, p.forces.bias_v, p.contact.h_contact),
            contact: ContactModel::new(&p.contact, cantilever.m),
            velocity: p.velocity,
            inv_m_body: 1.0 / m_body,
            inv_inertia: 1.0 / inertia,
            inv_m: 1.0 / cantilever.m,
        }
    }

    /// Gap and gap rate at the tip for plant state `x` over disk `d`.
    #[inline(always)]
    pub fn tip(&self, x: &[f64; 6], d: &DiskInput) -> TipState {
        let h = self.fh0 + x[4] - d.z_tip;
        let hdot = x[5] - d.v_tip;
        TipState { h, hdot, f_sr: self.short_range.force(h) }
    }

    /// The gap-dependent forces on the tip (N): air bearing, short-range and
    /// contact, `F_ab + F_sr + F_k` (docs/model.md §3–5).
    #[inline(always)]
    pub fn tip_forces(&self, tip: &TipState) -> f64 {
        self.tip_forces_as::<{ LawChoice::PER_MODEL }>(tip)
    }

    /// [`Self::tip_forces`] with the air-bearing law fixed by `L` (a [`LawChoice`]).
    #[inline(always)]
    pub fn tip_forces_as<const L: u8>(&self, tip: &TipState) -> f64 {
        self.air.force_as::<L>(tip.h, tip.hdot) + tip.f_sr + self.contact.force(tip.h, tip.hdot)
    }

    /// State derivative of docs/model.md §2 with actuator force `f_u` (N) on the tip;
    /// `tip` must be [`Plant::tip`] of the same `x` and `d`.
    #[inline(always)]
    pub fn derivatives(&self, x: &[f64; 6], d: &DiskInput, tip: &TipState, f_u: f64) -> [f64; 6] {
        self.body_derivatives(x, d, self.tip_forces(tip), f_u)
    }

    /// State derivative of docs/model.md §2 given the gap forces on the tip
    /// `f_tip = F_ab + F_sr + F_k` (N) and the actuator force `f_u` (N): on the
    /// tip, and with an internal actuator `-f_u` on the body at `s = -l`
    /// (docs/model.md §13: `M z̈_M` gains `-F_u`, `I_θ θ̈` gains `+l F_u`).
    #[inline(always)]
    pub fn body_derivatives(&self, x: &[f64; 6], d: &DiskInput, f_tip: f64, f_u: f64) -> [f64; 6] {
        let [z, zd, th, thd, zm, zmd] = *x;
        // Pad and cantilever springs and dampers, as multiply-adds.
        let spring = |k: f64, c: f64, stretch: f64, rate: f64| (-k).mul_add(stretch, -(c * rate));
        let f_t = spring(self.k_t, self.c_t, (-self.d_t).mul_add(th, z) - d.z_t, (-self.d_t).mul_add(thd, zd) - d.v_t);
        let f_l = spring(self.k_l, self.c_l, self.d_l.mul_add(th, z) - d.z_l, self.d_l.mul_add(thd, zd) - d.v_l);
        let f_c =
            spring(self.cantilever.k_c, self.c_c, zm - (-self.l).mul_add(th, z), zmd - (-self.l).mul_add(thd, zd));
        let f_r = self.reaction * f_u;
        [
            zd,
            (f_t + f_l - f_c - f_r) * self.inv_m_body,
            thd,
            self.l.mul_add(f_r, self.d_l.mul_add(f_l, (-self.d_t).mul_add(f_t, self.l * f_c))) * self.inv_inertia,
            zmd,
            (f_c + (f_tip + f_u)) * self.inv_m,
        ]
    }
}
