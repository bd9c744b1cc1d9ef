//! The one table of numeric parameter keys (docs/reference.md "Sections and keys").
//!
//! Each key is declared once, in the `define_keys!` invocation below: its
//! section, name (with its unit), valid range, SI factor, the [`RunSettings`]
//! slot it sets, and its documentation. From that one line the macro
//! generates
//! - the registry [`KEYS`] (name, section, unit factor, range, doc),
//! - the typed id [`ParamKey`] (one variant per key, in registry order),
//! - the raw serde field of its section (`RawSlider::fh0_nm`, …, with
//!   `deny_unknown_fields`), and
//! - the exhaustive accessors `RunSettings::slot` / `slot_mut`.
//!
//! Adding a key is one line here plus the physics that reads its slot. Keys
//! are globally unique, so `[vary]` and `[sweep]` name them bare and each
//! becomes a Parquet column of the same name.

use serde::Deserialize;
use serde_spanned::Spanned;

use super::entries::RawHarmonic;
use super::error::suggest;
use super::settings::RunSettings;

/// Valid values of a key, in file units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Smallest valid value.
    pub min: f64,
    /// Largest valid value.
    pub max: f64,
    /// Whether `min` itself is excluded.
    pub min_open: bool,
    /// Whether only whole numbers are valid.
    pub integer: bool,
    /// Whether a `[vary]` entry is drawn per bump rather than per run.
    pub per_bump: bool,
}

const INF: f64 = f64::INFINITY;

impl Bounds {
    /// `(0, ∞)`.
    pub const fn pos() -> Self {
        Bounds { min: 0.0, max: INF, min_open: true, integer: false, per_bump: false }
    }
    /// `[0, ∞)`.
    pub const fn nonneg() -> Self {
        Bounds { min: 0.0, max: INF, min_open: false, integer: false, per_bump: false }
    }
    /// `[min, max]`.
    pub const fn range(min: f64, max: f64) -> Self {
        Bounds { min, max, min_open: false, integer: false, per_bump: false }
    }
    /// `(min, max]`.
    pub const fn open_range(min: f64, max: f64) -> Self {
        Bounds { min, max, min_open: true, integer: false, per_bump: false }
    }
    /// Whole numbers in `[min, max]`.
    pub const fn whole(min: f64, max: f64) -> Self {
        Bounds { min, max, min_open: false, integer: true, per_bump: false }
    }
    /// `[min, max]`, drawn per bump.
    pub const fn per_bump(min: f64, max: f64) -> Self {
        Bounds { min, max, min_open: false, integer: false, per_bump: true }
    }
    /// `(min, max]`, drawn per bump.
    pub const fn per_bump_open(min: f64, max: f64) -> Self {
        Bounds { min, max, min_open: true, integer: false, per_bump: true }
    }
}

/// Where a key lives and what values it takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyDef {
    /// Key name with its unit, e.g. `k_t_n_per_m`.
    pub name: &'static str,
    /// Study-file section.
    pub section: Section,
    /// Multiply by this to get SI.
    pub to_si: f64,
    /// Valid values (file units).
    pub bounds: Bounds,
    /// What the key is, with its unit and the docs/model.md section or paper equation.
    pub doc: &'static str,
}

macro_rules! define_keys {
    ($(
        $(#[$sdoc:meta])*
        $sec:ident $sname:literal => $raw:ident {
            $( $key:ident : $b:ident ( $($barg:expr),* ), $to_si:expr, $($slot:ident).+, $kdoc:literal; )*
        } $( + extra { $( $(#[$edoc:meta])* $ef:ident : $et:ty ),* $(,)? } )?
    )*) => {
        /// A study-file section that holds numeric keys.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Section {
            $( $(#[$sdoc])* $sec, )*
        }

        impl Section {
            /// The section as written in study files (`disk.random`, …).
            pub const fn name(self) -> &'static str {
                match self { $( Section::$sec => $sname, )* }
            }
        }

        /// A numeric key, by its name; the order is the registry's (and the
        /// column order of varied inputs).
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum ParamKey {
            $( $( #[doc = $kdoc] $key, )* )*
        }

        impl ParamKey {
            /// Every key, in registry order.
            pub const ALL: &'static [ParamKey] = &[ $( $( ParamKey::$key, )* )* ];
        }

        /// Every numeric per-run parameter, in [`ParamKey`] order.
        pub const KEYS: &[KeyDef] = &[ $( $(
            KeyDef {
                name: stringify!($key),
                section: Section::$sec,
                to_si: $to_si,
                bounds: Bounds::$b($($barg),*),
                doc: $kdoc,
            },
        )* )* ];

        $(
            $(#[$sdoc])*
            #[derive(Debug, Default, Deserialize)]
            #[serde(deny_unknown_fields)]
            pub struct $raw {
                $( #[doc = $kdoc] pub $key: Option<Spanned<f64>>, )*
                $( $( $(#[$edoc])* pub $ef: $et, )* )?
            }

            impl $raw {
                /// The numeric keys present, with their spans.
                pub fn numbers(&self) -> Vec<(ParamKey, &Spanned<f64>)> {
                    let mut v = Vec::new();
                    $( if let Some(x) = &self.$key { v.push((ParamKey::$key, x)); } )*
                    v
                }
            }
        )*

        impl RunSettings {
            /// The SI slot of `key`.
            pub(super) fn slot_mut(&mut self, key: ParamKey) -> &mut f64 {
                match key { $( $( ParamKey::$key => &mut self.$($slot).+, )* )* }
            }

            /// The SI value of `key`.
            pub(super) fn slot(&self, key: ParamKey) -> f64 {
                match key { $( $( ParamKey::$key => self.$($slot).+, )* )* }
            }
        }
    };
}

const TWO_PI_KHZ: f64 = 2.0 * std::f64::consts::PI * 1e3;

define_keys! {
    /// `[slider]`: slider body and air-bearing pads (docs/model.md §2, paper Table 3).
    Slider "slider" => RawSlider {
        fh0_nm: range(0.6, 50.0), 1e-9, params.slider.fh0, "Passive (force-free) gap at the pole tip FH0 (nm), docs/model.md §1.";
        mass_kg: pos(), 1.0, params.slider.mass, "Slider mass M (kg), paper §2.2.";
        inertia_kg_m2: pos(), 1.0, params.slider.inertia, "Pitch moment of inertia I_θ (kg·m²), paper §2.2.";
        k_t_n_per_m: pos(), 1.0, params.slider.k_t, "Side trailing-pad stiffness k_t (N/m), Table 3.";
        c_t_ns_per_m: nonneg(), 1.0, params.slider.c_t, "Side trailing-pad damping c_t (N·s/m), docs/model.md §2 (0 by the chosen reading of Table 3).";
        k_l_n_per_m: pos(), 1.0, params.slider.k_l, "Leading-pad stiffness k_l (N/m), Table 3.";
        c_l_ns_per_m: nonneg(), 1.0, params.slider.c_l, "Leading-pad damping c_l (N·s/m), Table 3.";
        d_l_mm: pos(), 1e-3, params.slider.d_l, "Mass centre to the leading pads d_l (mm), Table 3.";
        d_t_mm: pos(), 1e-3, params.slider.d_t, "Mass centre to the side trailing pads d_t (mm), Table 3.";
        l_mm: pos(), 1e-3, params.slider.l, "Mass centre to the pole tip l (mm), paper §2.2.";
        zeta_t: range(0.0, 1.0), 1.0, params.slider.zeta_t, "Side-pad damping ratio ζ_t: c_t = 2ζ_t sqrt(k_t M), docs/model.md §13 (instead of c_t_ns_per_m).";
    } + extra {
        /// `"whole"` or `"less_tip"` (docs/model.md §13).
        body_mass: Option<Spanned<String>>,
    }
    /// `[air_bearing]`: the centre-pad air bearing (docs/model.md §3, paper Eq. 4–5).
    AirBearing "air_bearing" => RawAirBearing {
        beta_k_n_per_m: range(-INF, 0.0), 1.0, params.air_bearing.beta_k, "β_k of Eq. 4 (N/m per ln nm).";
        alpha_k_n_per_m: pos(), 1.0, params.air_bearing.alpha_k, "α_k of Eq. 4 (N/m).";
        k_floor_n_per_m: pos(), 1.0, params.air_bearing.k_floor, "Stiffness floor k_floor (N/m), docs/model.md §3 (chosen).";
        beta_c_ns_per_m: nonneg(), 1.0, params.air_bearing.beta_c, "β_c of Eq. 5 (N·s/m per nm).";
        alpha_c_ns_per_m: nonneg(), 1.0, params.air_bearing.alpha_c, "α_c of Eq. 5 (N·s/m).";
        c_knee_nm: pos(), 1.0, params.air_bearing.c_knee_nm, "Gap above which c(h) is constant (nm), docs/model.md §3.";
    } + extra {
        /// `"integrated"` or `"paper"` (docs/model.md §3).
        law: Option<Spanned<String>>,
    }
    /// `[forces]`: intermolecular and electrostatic forces (docs/model.md §4, paper Eq. 6–7).
    Forces "forces" => RawForces {
        a_prime_n_m: nonneg(), 1.0, params.forces.a_prime, "Attractive constant A' (N·m), Eq. 6.";
        b_prime_n_m7: nonneg(), 1.0, params.forces.b_prime, "Repulsive constant B' (N·m⁷), Eq. 6.";
        a_eq_m2: nonneg(), 1.0, params.forces.a_eq, "Equivalent electrostatic area A_eq (m²), docs/model.md §4 (chosen).";
        k_e: pos(), 1.0, params.forces.k_e, "Dielectric constant of the medium k_e (-), Eq. 7.";
        bias_v: range(-100.0, 100.0), 1.0, params.forces.bias_v, "Slider–disk bias potential V_b (V), Eq. 7.";
    } + extra {
        /// Short-range forces on (default) or off, in plant and controller alike (docs/model.md §4).
        enabled: Option<Spanned<bool>>,
    }
    /// `[contact]`: the contact penalty (docs/model.md §5, chosen).
    Contact "contact" => RawContact {
        h_contact_nm: pos(), 1e-9, params.contact.h_contact, "Contact threshold h_contact (nm), docs/model.md §5.";
        k_contact_n_per_m: pos(), 1.0, params.contact.k_contact, "Penalty stiffness k_k (N/m), docs/model.md §5.";
        zeta_contact: nonneg(), 1.0, params.contact.zeta, "Penalty damping ratio: c_k = 2ζ sqrt(k_k m), docs/model.md §5.";
    }
    /// `[cantilever]`: the piezoelectric cantilever actuator (docs/model.md §6, paper Eq. 1–2).
    Cantilever "cantilever" => RawCantilever {
        length_mm: pos(), 1e-3, params.cantilever.length, "Beam length L (mm), docs/model.md §6 (chosen).";
        width_mm: pos(), 1e-3, params.cantilever.width, "Beam width w (mm), docs/model.md §6 (chosen).";
        t_pzt_um: pos(), 1e-6, params.cantilever.t_pzt, "PZT thickness t_p (µm), Fig. 6.";
        t_slider_um: pos(), 1e-6, params.cantilever.t_slider, "Slider-material thickness t_s (µm), Fig. 6.";
        e_pzt_gpa: pos(), 1e9, params.cantilever.e_pzt, "PZT Young's modulus E_p (GPa), Fig. 5.";
        e_slider_gpa: pos(), 1e9, params.cantilever.e_slider, "Slider Young's modulus E_s (GPa), Fig. 5.";
        d31_pm_per_v: range(-INF, INF), 1e-12, params.cantilever.d31, "Piezoelectric coefficient d31 (pm/V), Fig. 5.";
        f_n_khz: pos(), 1e3, params.cantilever.f_n, "First natural frequency of the nominal beam f_n (kHz), Eq. 2 (538, corrected).";
        c_c_ns_per_m: nonneg(), 1.0, params.cantilever.c_c, "Cantilever damping c_c (N·s/m), paper §2.1.";
        zeta_c: range(0.0, 1.0), 1.0, params.cantilever.zeta_c, "Cantilever damping ratio ζ_c: c_c = 2ζ_c sqrt(k_c m), docs/model.md §13 (instead of c_c_ns_per_m).";
        rho_slider_kg_m3: pos(), 1.0, params.cantilever.rho_slider, "Slider-material density ρ_s (kg/m³) for tip_mass = \"beam\", docs/model.md §13 (AlTiC 4250).";
        rho_pzt_kg_m3: pos(), 1.0, params.cantilever.rho_pzt, "PZT density ρ_p (kg/m³) for tip_mass = \"beam\", docs/model.md §13 (7600).";
    } + extra {
        /// `"paper"` or `"bilayer"` (docs/model.md §13).
        compliance: Option<Spanned<String>>,
        /// `"tip_force"` or `"internal"` (docs/model.md §13).
        actuator: Option<Spanned<String>>,
        /// `"paper"` or `"beam"` (docs/model.md §13).
        tip_mass: Option<Spanned<String>>,
    }
    /// `[calibration]`: per-unit calibration errors for `controller.design = "calibrated"`.
    Calibration "calibration" => RawCalibration {
        length_rel_sd: range(0.0, 0.5), 1.0, calibration.length_rel_sd, "Relative sd of the calibrated cantilever length the design uses (design = \"calibrated\").";
        t_pzt_rel_sd: range(0.0, 0.5), 1.0, calibration.t_pzt_rel_sd, "Relative sd of the calibrated PZT thickness the design uses (design = \"calibrated\").";
        k_t_rel_sd: range(0.0, 0.5), 1.0, calibration.k_t_rel_sd, "Relative sd of the calibrated trailing-pad stiffness the design uses (design = \"calibrated\").";
        k_l_rel_sd: range(0.0, 0.5), 1.0, calibration.k_l_rel_sd, "Relative sd of the calibrated leading-pad stiffness the design uses (design = \"calibrated\").";
        fh0_rel_sd: range(0.0, 0.5), 1.0, calibration.fh0_rel_sd, "Relative sd of the calibrated flying height the design uses (design = \"calibrated\").";
    }
    /// `[loop]`: the loop as a drive runs it (engine/control/README.md); all off by default.
    Loop "loop" => RawLoop {
        sample_rate_mhz: nonneg(), 1e6, digital_loop.sample_rate, "Controller sample rate (MHz), zero-order hold; 0 = the continuous law. The period must be whole steps of dt.";
        delay_samples: whole(0.0, 8.0), 1.0, digital_loop.delay_samples, "Computational delay (whole samples, at most 8).";
        sensor_noise_fm_rthz: nonneg(), 1e-15, digital_loop.sensor_density, "Sensor noise density (fm/√Hz, one-sided white), instead of sensor.noise_rms_nm: the rms then does not depend on dt.";
        sensor_bandwidth_mhz: nonneg(), 1e6, digital_loop.sensor_bandwidth, "Sensor bandwidth (MHz, first order); 0 = ideal.";
        amp_bandwidth_khz: nonneg(), 1e3, digital_loop.amp_bandwidth, "Amplifier bandwidth (kHz, first order); 0 = ideal.";
        amp_slew_v_per_us: nonneg(), 1e6, digital_loop.amp_slew, "Amplifier slew limit (V/µs); 0 = none.";
    }
    /// `[sensor]`: the read-back measurement (docs/model.md §8).
    Sensor "sensor" => RawSensor {
        noise_rms_nm: nonneg(), 1e-9, noise_rms, "Gaussian sensor noise rms per step (nm), docs/model.md §8.";
    }
    /// `[disk]`: the disk and its morphology (docs/model.md §7).
    Disk "disk" => RawDisk {
        velocity_m_s: pos(), 1.0, params.velocity, "Disk linear velocity V (m/s), paper §2.2.";
    } + extra {
        /// `[[disk.harmonic]]` entries.
        harmonic: Option<Vec<Spanned<RawHarmonic>>>,
        /// `[disk.random]`.
        random: Option<Spanned<RawRandom>>,
        /// `[disk.bumps]`.
        bumps: Option<Spanned<RawBumps>>,
        /// `[disk.profile]`: a measured track.
        profile: Option<Spanned<super::entries::RawProfile>>,
        /// `[disk.psd]`: a measured spectrum.
        psd: Option<Spanned<super::entries::RawPsd>>,
    }
    /// `[disk.random]`: band-limited random waviness (docs/model.md §7).
    Random "disk.random" => RawRandom {
        waviness_rms_nm: nonneg(), 1e-9, waviness_rms, "Rms of the random waviness (nm), docs/model.md §7.";
        waviness_tones: whole(1.0, 4096.0), 1.0, waviness_tones, "Number of random tones K, docs/model.md §7.";
        waviness_lambda_min_mm: pos(), 1e-3, waviness_lambda_min, "Shortest random wavelength (mm), docs/model.md §7.";
        waviness_lambda_max_mm: pos(), 1e-3, waviness_lambda_max, "Longest random wavelength (mm), docs/model.md §7.";
        waviness_slope: range(-4.0, 4.0), 1.0, waviness_slope, "Amplitude slope γ: amplitudes ∝ λ^γ, docs/model.md §7.";
    }
    /// `[disk.bumps]`: Gaussian asperities (docs/model.md §7).
    Bumps "disk.bumps" => RawBumps {
        bumps_per_mm: range(0.0, 1e4), 1e3, bumps_per_m, "Poisson rate of bumps along the track (per mm), docs/model.md §7.";
        bump_height_nm: per_bump(-1e3, 1e3), 1e-9, bump_height, "Bump height H (nm), drawn per bump, docs/model.md §7.";
        bump_sigma_um: per_bump_open(0.0, 1e4), 1e-6, bump_sigma, "Bump width σ (µm), drawn per bump, docs/model.md §7.";
    }
    /// `[controller]`: observer and sliding-mode law (docs/model.md §8, paper Eq. 9–15).
    Controller "controller" => RawController {
        observer_kappa: open_range(0.0, 100.0), 1.0, controller.observer_kappa, "Observer pole radius factor κ, docs/model.md §8 (chosen 3).";
        observer_zeta: open_range(0.0, 1.0), 1.0, controller.observer_zeta, "Observer pole damping ζ, docs/model.md §8 (chosen 0.7).";
        lambda_khz: open_range(0.0, 1e5), TWO_PI_KHZ, controller.lambda, "Sliding-surface slope λ/2π (kHz), Eq. 12 (chosen 150).";
        eta_khz: open_range(0.0, 1e5), TWO_PI_KHZ, controller.eta, "Reaching rate η/2π (kHz), Eq. 14 (chosen 150).";
        v_max_v: pos(), 1.0, v_max, "Amplifier limit |V_ctrl| ≤ v_max (V), docs/model.md §6; none by default.";
        assumed_bias_v: range(-100.0, 100.0), 1.0, assumed_bias, "Bias the controller assumes (V), docs/model.md §8; the run's own by default.";
        switching_gain_m_s2: range(0.0, 1e12), 1.0, controller.switching_gain, "Switching gain ρ of law = \"boundary_layer\" (m/s²), engine/control/README.md (chosen 1000).";
        boundary_layer_um_s: pos(), 1e-6, controller.boundary_layer, "Boundary-layer width φ of law = \"boundary_layer\" (µm/s, on σ = s + λe), engine/control/README.md (chosen 20).";
        integral_khz: range(0.1, 1e5), TWO_PI_KHZ, controller.integral_omega, "Integral corner ω_I/2π of law = \"integral\" (kHz), engine/control/README.md (chosen 30).";
        disturbance_khz: range(0.1, 1e5), TWO_PI_KHZ, controller.disturbance_omega, "Real pole ω_d/2π of the disturbance state, law = \"disturbance_observer\" (kHz), engine/control/README.md (chosen 50).";
    } + extra {
        /// Closed loop (default) or the passive slider.
        enabled: Option<Spanned<bool>>,
        /// `"nominal"`, `"per_run"` (docs/model.md §8) or `"calibrated"`.
        design: Option<Spanned<String>>,
        /// `"paper"`, `"boundary_layer"`, `"integral"` or `"disturbance_observer"`.
        law: Option<Spanned<String>>,
    }
}

/// Field of a `[[disk.harmonic]]` entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum HarmonicField {
    /// `amplitude_pkpk_nm`.
    AmplitudePkpk,
    /// `wavelength_mm`.
    Wavelength,
    /// `phase_rad`.
    Phase,
}

impl HarmonicField {
    /// All fields in file order.
    pub const ALL: [HarmonicField; 3] = [HarmonicField::AmplitudePkpk, HarmonicField::Wavelength, HarmonicField::Phase];

    /// Key suffix.
    pub fn suffix(self) -> &'static str {
        match self {
            HarmonicField::AmplitudePkpk => "amplitude_pkpk_nm",
            HarmonicField::Wavelength => "wavelength_mm",
            HarmonicField::Phase => "phase_rad",
        }
    }

    /// Valid range `(min, max, min_open)`.
    pub fn range(self) -> (f64, f64, bool) {
        match self {
            HarmonicField::AmplitudePkpk => (0.0, 1e4, false),
            HarmonicField::Wavelength => (0.0, 1e4, true),
            HarmonicField::Phase => (-1e3, 1e3, false),
        }
    }
}

/// A word setting that `[sweep]` may name: the design choices a design
/// comparison runs side by side on the same draws. Its value is the index of
/// the word in [`WordKey::words`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum WordKey {
    /// `controller.law`.
    Law,
    /// `controller.design`.
    Design,
}

impl WordKey {
    /// Every word key.
    pub const ALL: [WordKey; 2] = [WordKey::Law, WordKey::Design];

    /// The key's name.
    pub const fn name(self) -> &'static str {
        match self {
            WordKey::Law => "law",
            WordKey::Design => "design",
        }
    }

    /// The valid words, in index order.
    pub fn words(self) -> Vec<&'static str> {
        use crate::control::{DesignMode, Law};
        use crate::model::params::Word;
        match self {
            WordKey::Law => Law::WORDS.iter().map(|(w, _)| *w).collect(),
            WordKey::Design => DesignMode::WORDS.iter().map(|(w, _)| *w).collect(),
        }
    }

    /// The word of index `v` (as stored in a sweep).
    pub fn word(self, v: f64) -> &'static str {
        self.words().get(v as usize).copied().unwrap_or("?")
    }
}

/// A key that `[vary]` and `[sweep]` may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Key {
    /// A registry parameter.
    Param(ParamKey),
    /// Field of harmonic number `i` (`harmonic<i>_*`).
    Harmonic(usize, HarmonicField),
    /// A word setting (sweeps only), valued by the word's index.
    Word(WordKey),
}

impl Key {
    /// The key's name as written in files and columns.
    pub fn name(&self) -> String {
        match *self {
            Key::Param(p) => p.name().to_string(),
            Key::Harmonic(i, f) => format!("harmonic{i}_{}", f.suffix()),
            Key::Word(w) => w.name().to_string(),
        }
    }

    /// `v` as written in files and tables: the word of a word key, else the number.
    pub fn format(&self, v: f64) -> String {
        match *self {
            Key::Word(w) => w.word(v).to_string(),
            _ => format!("{v}"),
        }
    }

    /// Whether `[vary]` draws this key per bump rather than per run.
    pub fn per_bump(&self) -> bool {
        matches!(self, Key::Param(p) if p.per_bump())
    }

    /// Valid range `(min, max, min_open)` in file units.
    pub fn range(&self) -> (f64, f64, bool) {
        match *self {
            Key::Param(p) => (p.def().bounds.min, p.def().bounds.max, p.def().bounds.min_open),
            Key::Harmonic(_, f) => f.range(),
            Key::Word(w) => (0.0, (w.words().len() - 1) as f64, false),
        }
    }

    /// Resolve `name` against the registry and `harmonics` entries.
    pub fn parse(name: &str, harmonics: usize) -> Result<Key, String> {
        if let Some(p) = ParamKey::from_name(name) {
            return Ok(Key::Param(p));
        }
        if let Some(w) = WordKey::ALL.into_iter().find(|w| w.name() == name) {
            return Ok(Key::Word(w));
        }
        if let Some(rest) = name.strip_prefix("harmonic") {
            let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
            if let (Ok(i), Some(field)) = (digits.parse::<usize>(), rest[digits.len()..].strip_prefix('_')) {
                if let Some(f) = HarmonicField::ALL.into_iter().find(|f| f.suffix() == field) {
                    if i < harmonics {
                        return Ok(Key::Harmonic(i, f));
                    }
                    return Err(match harmonics {
                        0 => format!("`{name}` names harmonic {i}, but the study has no [[disk.harmonic]] entries"),
                        n => format!("`{name}` names harmonic {i}, but the study has {n} [[disk.harmonic]] entries (harmonic0 to harmonic{})", n - 1),
                    });
                }
            }
        }
        let mut msg = format!("unknown parameter key `{name}`");
        if let Some(s) = suggest(name, all_names(harmonics).iter().map(String::as_str)) {
            msg.push_str(&format!("; did you mean `{s}`?"));
        }
        Err(msg)
    }

    /// Whether `v` (file units) is valid for this key; the message states the range.
    pub fn check(&self, v: f64) -> Result<(), String> {
        let (min, max, open) = self.range();
        let integer = matches!(self, Key::Param(p) if p.def().bounds.integer) || matches!(self, Key::Word(_));
        let ok = v.is_finite() && (if open { v > min } else { v >= min }) && v <= max && (!integer || v.fract() == 0.0);
        if ok {
            Ok(())
        } else {
            Err(format!(
                "{} = {} is out of range: valid is {}",
                self.name(),
                super::error::shown(v),
                describe_range(min, max, open, integer)
            ))
        }
    }
}

/// Human-readable interval.
pub fn describe_range(min: f64, max: f64, open: bool, integer: bool) -> String {
    let lo = if min == f64::NEG_INFINITY {
        "(-∞".to_string()
    } else {
        format!("{}{}", if open { "(" } else { "[" }, super::error::shown(min))
    };
    let hi = if max == f64::INFINITY { "∞)".to_string() } else { format!("{}]", super::error::shown(max)) };
    format!("{lo}, {hi}{}", if integer { ", whole numbers" } else { "" })
}

impl ParamKey {
    /// The key's registry entry.
    pub fn def(self) -> &'static KeyDef {
        &KEYS[self as usize]
    }

    /// The key's name as written in files and columns.
    pub fn name(self) -> &'static str {
        self.def().name
    }

    /// The key called `name`, if any.
    pub fn from_name(name: &str) -> Option<ParamKey> {
        ParamKey::ALL.iter().copied().find(|p| p.name() == name)
    }

    /// Whether `[vary]` draws this key per bump rather than per run.
    pub fn per_bump(self) -> bool {
        self.def().bounds.per_bump
    }
}

fn all_names(harmonics: usize) -> Vec<String> {
    let mut v: Vec<String> = KEYS.iter().map(|k| k.name.to_string()).collect();
    for i in 0..harmonics.max(1) {
        for f in HarmonicField::ALL {
            v.push(Key::Harmonic(i, f).name());
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_resolve() {
        assert_eq!(KEYS.len(), ParamKey::ALL.len());
        for (i, p) in ParamKey::ALL.iter().enumerate() {
            assert_eq!(*p as usize, i);
            assert_eq!(ParamKey::from_name(p.name()), Some(*p));
        }
        assert_eq!(Key::parse("harmonic0_wavelength_mm", 1), Ok(Key::Harmonic(0, HarmonicField::Wavelength)));
        assert!(Key::parse("harmonic1_wavelength_mm", 1).unwrap_err().contains("harmonic 1, but the study has 1"));
        assert!(Key::parse("k_t_n_per_mm", 0).unwrap_err().contains("did you mean `k_t_n_per_m`"));
        assert!(Key::parse("zzz", 0).unwrap_err().starts_with("unknown parameter key `zzz`"));
    }

    #[test]
    fn range_check_names_the_range() {
        let k = Key::Param(ParamKey::mass_kg);
        assert!(k.check(1e-6).is_ok());
        let e = k.check(-1.0).unwrap_err();
        assert!(e.contains("(0, ∞)"), "{e}");
    }
}
