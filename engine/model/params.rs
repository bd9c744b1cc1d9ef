//! Nominal parameters of the slider, its air bearing, forces, contact and
//! cantilever (docs/model.md §2–6, paper Tables 2–3 and §2.1–2.3). All SI.

/// Slider body and air-bearing pads (docs/model.md §2, paper Table 3 at FH_pt = 2.35 nm).
#[derive(Clone, Debug, PartialEq)]
pub struct Slider {
    /// Slider mass `M` (kg), paper §2.2.
    pub mass: f64,
    /// Pitch moment of inertia `I_θ` (kg·m²), paper §2.2.
    pub inertia: f64,
    /// Side trailing-pad stiffness `k_t` (N/m), Table 3.
    pub k_t: f64,
    /// Side trailing-pad damping `c_t` (N·s/m); 0 by the **chosen** reading of Table 3.
    pub c_t: f64,
    /// Leading-pad stiffness `k_l` (N/m), Table 3.
    pub k_l: f64,
    /// Leading-pad damping `c_l` (N·s/m), Table 3.
    pub c_l: f64,
    /// Mass centre to leading pads `d_l` (m), Table 3.
    pub d_l: f64,
    /// Mass centre to side trailing pads `d_t` (m), Table 3.
    pub d_t: f64,
    /// Mass centre to the pole tip `l` (m), paper §2.2.
    pub l: f64,
    /// Passive (force-free) gap at the pole tip `FH0` (m), docs/model.md §1.
    pub fh0: f64,
    /// Which body carries the tip mass (docs/model.md §13 `slider.body_mass`).
    pub body_mass: BodyMass,
    /// Side-pad damping as a fraction of critical, `c_t = 2 ζ_t sqrt(k_t M)`
    /// (docs/model.md §13); NaN = not given (then `c_t` stands).
    pub zeta_t: f64,
}

/// What the slider body's `M` and `I_θ` stand for (docs/model.md §13 `slider.body_mass`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BodyMass {
    /// The whole slider's `M`, `I_θ` (the paper's model: the tip mass counted twice).
    #[default]
    Whole,
    /// The body less the tip: `M - m`, `I_θ - m l²`.
    LessTip,
}

/// The cantilever compliance `a = 1/k_c` (docs/model.md §13 `cantilever.compliance`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compliance {
    /// Eq. 1 as printed: `αβ(1+β)` in the numerator (the `b` numerator).
    #[default]
    Paper,
    /// The Euler–Bernoulli two-layer beam: `(1+αβ)` in the numerator.
    Bilayer,
}

/// Where the actuator force acts (docs/model.md §13 `cantilever.actuator`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Actuator {
    /// `F_u` on the tip only (the paper's model).
    #[default]
    TipForce,
    /// `F_u` on the tip and `-F_u` on the body at `s = -l` (the beam bends
    /// against the slider it is built into).
    Internal,
}

/// The cantilever's equivalent tip mass (docs/model.md §13 `cantilever.tip_mass`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TipMass {
    /// Eq. 2, `m = k_c⁰/ω_n²` with the FEA `f_n`, scaled by volume (docs/model.md §6).
    #[default]
    Paper,
    /// Rayleigh's first-mode tip mass of a uniform cantilever,
    /// `m = (33/140) L w (ρ_s t_s + ρ_p t_p)`.
    Beam,
}

/// A study-file word of one of the option enums.
pub trait Word: Sized + Copy + 'static {
    /// Every value with its spelling.
    const WORDS: &'static [(&'static str, Self)];

    /// The spelling of `self`.
    fn word(self) -> &'static str
    where
        Self: PartialEq,
    {
        Self::WORDS.iter().find(|(_, v)| *v == self).map(|(w, _)| *w).expect("every value has a word")
    }
}

impl Word for AirBearingLaw {
    const WORDS: &'static [(&'static str, Self)] =
        &[("integrated", AirBearingLaw::Integrated), ("paper", AirBearingLaw::Paper)];
}
impl Word for BodyMass {
    const WORDS: &'static [(&'static str, Self)] = &[("whole", BodyMass::Whole), ("less_tip", BodyMass::LessTip)];
}
impl Word for Compliance {
    const WORDS: &'static [(&'static str, Self)] = &[("paper", Compliance::Paper), ("bilayer", Compliance::Bilayer)];
}
impl Word for Actuator {
    const WORDS: &'static [(&'static str, Self)] =
        &[("tip_force", Actuator::TipForce), ("internal", Actuator::Internal)];
}
impl Word for TipMass {
    const WORDS: &'static [(&'static str, Self)] = &[("paper", TipMass::Paper), ("beam", TipMass::Beam)];
}

/// The physics preset of `[study] physics` (docs/model.md §13): the paper's
/// model, or every correction on ([`Params::correct`]). Options given on
/// their own then override it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Physics {
    /// The paper's model (the default).
    #[default]
    Paper,
    /// Bilayer compliance, internal actuator, beam tip mass, body less the tip.
    Corrected,
}

impl Word for Physics {
    const WORDS: &'static [(&'static str, Self)] = &[("paper", Physics::Paper), ("corrected", Physics::Corrected)];
}

impl Physics {
    /// Apply the preset to `p`.
    pub fn apply(self, p: &mut Params) {
        if self == Physics::Corrected {
            p.correct();
        }
    }
}

/// Which centre-pad force law to use (docs/model.md §3, study key `air_bearing.law`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AirBearingLaw {
    /// `F = -∫_{FH0}^{h} k(s) ds - c(h) ḣ`: tangent stiffness `k(h)` (default, **chosen**).
    #[default]
    Integrated,
    /// `F = -k(h)(h - FH0) - c(h) ḣ`: the paper's Eq. 8 with a state-dependent `k`.
    Paper,
}

crate::lanes!(enum AirBearingLaw);

/// Centre trailing-pad air bearing fits (paper Eq. 4, 5; docs/model.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirBearing {
    /// Force law.
    pub law: AirBearingLaw,
    /// `β_k` of Eq. 4 (N/m per ln nm).
    pub beta_k: f64,
    /// `α_k` of Eq. 4 (N/m).
    pub alpha_k: f64,
    /// Stiffness floor (N/m), **chosen** = Table 3 value at 9.02 nm.
    pub k_floor: f64,
    /// `β_c` of Eq. 5 (N·s/m per nm).
    pub beta_c: f64,
    /// `α_c` of Eq. 5 (N·s/m).
    pub alpha_c: f64,
    /// Gap above which `c` is constant (nm), paper: "almost constant between 3 and 9".
    pub c_knee_nm: f64,
}

crate::lanes!(AirBearing => AirBearingFitLanes {
    law: AirBearingLaw, beta_k: f64, alpha_k: f64, k_floor: f64, beta_c: f64, alpha_c: f64, c_knee_nm: f64,
});

/// Intermolecular and electrostatic forces on the tip (paper Eq. 6, 7; docs/model.md §4).
#[derive(Clone, Debug, PartialEq)]
pub struct ShortRange {
    /// Whether `F_sr` acts at all (plant and controller model alike).
    pub enabled: bool,
    /// Hamaker-type constant `A'` (N·m).
    pub a_prime: f64,
    /// Repulsive constant `B'` (N·m⁷).
    pub b_prime: f64,
    /// Equivalent electrostatic area `A_eq` (m²), **chosen** 3.3e-9.
    pub a_eq: f64,
    /// Dielectric constant of the medium `k_e` (1 for air).
    pub k_e: f64,
    /// Slider–disk bias potential `V_b` (V).
    pub bias_v: f64,
}

/// Vacuum permittivity `ε₀` (F/m) as the paper uses it (Eq. 7).
pub const EPSILON_0: f64 = 8.85e-12;

/// Contact penalty (docs/model.md §5, **chosen**).
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// Contact threshold `h_contact` (m).
    pub h_contact: f64,
    /// Penalty stiffness `k_k` (N/m).
    pub k_contact: f64,
    /// Damping ratio of the penalty: `c_k = 2 ζ sqrt(k_k m)`.
    pub zeta: f64,
}

/// Piezoelectric composite cantilever (paper Eq. 1, 2; docs/model.md §6).
#[derive(Clone, Debug, PartialEq)]
pub struct Cantilever {
    /// Beam length `L` (m), **chosen** 0.5 mm.
    pub length: f64,
    /// Beam width `w` (m), **chosen** 0.3 mm.
    pub width: f64,
    /// PZT thickness `t_p` (m), Fig. 6.
    pub t_pzt: f64,
    /// Slider-material thickness `t_s` (m), Fig. 6.
    pub t_slider: f64,
    /// PZT Young's modulus `E_p` (Pa), Fig. 5.
    pub e_pzt: f64,
    /// Slider Young's modulus `E_s` (Pa), Fig. 5.
    pub e_slider: f64,
    /// Piezoelectric coefficient `d31` (m/V), Fig. 5.
    pub d31: f64,
    /// First natural frequency of the nominal beam `f_n` (Hz), Fig. 6 (538 kHz, **corrected**).
    pub f_n: f64,
    /// Cantilever damping `c_c` (N·s/m), 0 (paper §2.1).
    pub c_c: f64,
    /// Cantilever damping as a fraction of critical, `c_c = 2 ζ_c sqrt(k_c m)`
    /// (docs/model.md §13); NaN = not given (then `c_c` stands).
    pub zeta_c: f64,
    /// Compliance formula (docs/model.md §13).
    pub compliance: Compliance,
    /// Where the actuator force acts (docs/model.md §13).
    pub actuator: Actuator,
    /// Tip-mass rule (docs/model.md §13).
    pub tip_mass: TipMass,
    /// Density of the slider material `ρ_s` (kg/m³), for `tip_mass = "beam"` (AlTiC, 4250).
    pub rho_slider: f64,
    /// Density of the PZT `ρ_p` (kg/m³), for `tip_mass = "beam"` (7600).
    pub rho_pzt: f64,
}

/// Every physical parameter of one run (or of the design point).
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// Slider body and pads.
    pub slider: Slider,
    /// Centre-pad air bearing.
    pub air_bearing: AirBearing,
    /// Short-range forces.
    pub forces: ShortRange,
    /// Contact penalty.
    pub contact: Contact,
    /// Cantilever actuator.
    pub cantilever: Cantilever,
    /// Disk linear velocity `V` (m/s), paper §2.2.
    pub velocity: f64,
}

impl Params {
    /// docs/model.md §13 `physics = "corrected"`: every correction on (bilayer
    /// compliance, internal actuator, beam tip mass, body less the tip); the
    /// damping stays as given.
    pub fn correct(&mut self) {
        self.cantilever.compliance = Compliance::Bilayer;
        self.cantilever.actuator = Actuator::Internal;
        self.cantilever.tip_mass = TipMass::Beam;
        self.slider.body_mass = BodyMass::LessTip;
    }
}

impl Default for Params {
    /// The model's defaults: Table 3 at 2.35 nm and the **chosen** values of docs/model.md §3–6.
    fn default() -> Self {
        Params {
            slider: Slider {
                mass: 1.6e-6,
                inertia: 2.2e-13,
                k_t: 0.3e6,
                c_t: 0.0,
                k_l: 0.194725e6,
                c_l: 0.04386,
                d_l: 0.2717e-3,
                d_t: 0.5358e-3,
                l: 0.595e-3,
                fh0: 2.35e-9,
                body_mass: BodyMass::Whole,
                zeta_t: f64::NAN,
            },
            air_bearing: AirBearing {
                law: AirBearingLaw::Integrated,
                beta_k: -211456.0,
                alpha_k: 460671.0,
                k_floor: 0.04e6,
                beta_c: 0.0044,
                alpha_c: 0.005,
                c_knee_nm: 3.0,
            },
            forces: ShortRange {
                enabled: true,
                a_prime: 1.8e-30,
                b_prime: 2.7e-88,
                a_eq: 3.3e-9,
                k_e: 1.0,
                bias_v: 0.5,
            },
            contact: Contact { h_contact: 0.5e-9, k_contact: 1e9, zeta: 0.3 },
            cantilever: Cantilever {
                length: 0.5e-3,
                width: 0.3e-3,
                t_pzt: 80e-6,
                t_slider: 300e-6,
                e_pzt: 62e9,
                e_slider: 398e9,
                d31: -360e-12,
                f_n: 538e3,
                c_c: 0.0,
                zeta_c: f64::NAN,
                compliance: Compliance::Paper,
                actuator: Actuator::TipForce,
                tip_mass: TipMass::Paper,
                rho_slider: 4250.0,
                rho_pzt: 7600.0,
            },
            velocity: 15.0,
        }
    }
}
