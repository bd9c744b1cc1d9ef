//! One run's complete configuration in SI units, and the mapping from the key
//! registry onto it.

use super::keys::{HarmonicField, Key, KEYS};
use crate::control::ControllerSettings;
use crate::model::Params;

/// A `[[disk.harmonic]]` entry in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HarmonicSpec {
    /// Peak-to-peak amplitude (m).
    pub amplitude_pkpk: f64,
    /// Wavelength (m).
    pub wavelength: f64,
    /// Phase (rad); NaN = drawn uniformly per run.
    pub phase: f64,
}

/// Every setting of one run, SI units; a study's nominal point is one of these.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    /// Physical parameters.
    pub params: Params,
    /// Controller settings (`v_max`, `assumed_bias_v` as options).
    pub controller: ControllerSettings,
    /// Sensor noise rms (m).
    pub noise_rms: f64,
    /// Harmonic waviness.
    pub harmonics: Vec<HarmonicSpec>,
    /// Random waviness rms (m).
    pub waviness_rms: f64,
    /// Random waviness tone count.
    pub waviness_tones: f64,
    /// Random waviness shortest wavelength (m).
    pub waviness_lambda_min: f64,
    /// Random waviness longest wavelength (m).
    pub waviness_lambda_max: f64,
    /// Random waviness amplitude slope.
    pub waviness_slope: f64,
    /// Bumps per metre of track.
    pub bumps_per_m: f64,
    /// Bump height (m).
    pub bump_height: f64,
    /// Bump width σ (m).
    pub bump_sigma: f64,
    /// Amplifier limit (V), ∞ when absent.
    pub v_max: f64,
    /// Bias assumed by the controller (V), NaN when absent.
    pub assumed_bias: f64,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            params: Params::default(),
            controller: ControllerSettings::default(),
            noise_rms: 0.0,
            harmonics: Vec::new(),
            waviness_rms: 0.0,
            waviness_tones: 16.0,
            waviness_lambda_min: 0.1e-3,
            waviness_lambda_max: 2.0e-3,
            waviness_slope: 0.5,
            bumps_per_m: 0.0,
            bump_height: 1e-9,
            bump_sigma: 20e-6,
            v_max: f64::INFINITY,
            assumed_bias: f64::NAN,
        }
    }
}

/// One list of `key => field` pairs generates both accessors.
macro_rules! slots {
    ($($name:ident => $($f:ident).+,)*) => {
        impl RunSettings {
            /// The SI slot of registry key `name`.
            fn slot_mut(&mut self, name: &str) -> &mut f64 {
                match name {
                    $(stringify!($name) => &mut self.$($f).+,)*
                    other => unreachable!("key `{other}` is in the registry but has no slot"),
                }
            }

            /// The SI value of registry key `name`.
            fn slot(&self, name: &str) -> f64 {
                match name {
                    $(stringify!($name) => self.$($f).+,)*
                    other => unreachable!("key `{other}` is in the registry but has no slot"),
                }
            }
        }
    };
}

slots! {
    fh0_nm => params.slider.fh0,
    mass_kg => params.slider.mass,
    inertia_kg_m2 => params.slider.inertia,
    k_t_n_per_m => params.slider.k_t,
    c_t_ns_per_m => params.slider.c_t,
    k_l_n_per_m => params.slider.k_l,
    c_l_ns_per_m => params.slider.c_l,
    d_l_mm => params.slider.d_l,
    d_t_mm => params.slider.d_t,
    l_mm => params.slider.l,
    beta_k_n_per_m => params.air_bearing.beta_k,
    alpha_k_n_per_m => params.air_bearing.alpha_k,
    k_floor_n_per_m => params.air_bearing.k_floor,
    beta_c_ns_per_m => params.air_bearing.beta_c,
    alpha_c_ns_per_m => params.air_bearing.alpha_c,
    c_knee_nm => params.air_bearing.c_knee_nm,
    a_prime_n_m => params.forces.a_prime,
    b_prime_n_m7 => params.forces.b_prime,
    a_eq_m2 => params.forces.a_eq,
    k_e => params.forces.k_e,
    bias_v => params.forces.bias_v,
    h_contact_nm => params.contact.h_contact,
    k_contact_n_per_m => params.contact.k_contact,
    zeta_contact => params.contact.zeta,
    length_mm => params.cantilever.length,
    width_mm => params.cantilever.width,
    t_pzt_um => params.cantilever.t_pzt,
    t_slider_um => params.cantilever.t_slider,
    e_pzt_gpa => params.cantilever.e_pzt,
    e_slider_gpa => params.cantilever.e_slider,
    d31_pm_per_v => params.cantilever.d31,
    f_n_khz => params.cantilever.f_n,
    c_c_ns_per_m => params.cantilever.c_c,
    noise_rms_nm => noise_rms,
    velocity_m_s => params.velocity,
    waviness_rms_nm => waviness_rms,
    waviness_tones => waviness_tones,
    waviness_lambda_min_mm => waviness_lambda_min,
    waviness_lambda_max_mm => waviness_lambda_max,
    waviness_slope => waviness_slope,
    bumps_per_mm => bumps_per_m,
    bump_height_nm => bump_height,
    bump_sigma_um => bump_sigma,
    observer_kappa => controller.observer_kappa,
    observer_zeta => controller.observer_zeta,
    lambda_khz => controller.lambda,
    eta_khz => controller.eta,
    v_max_v => v_max,
    assumed_bias_v => assumed_bias,
}

impl RunSettings {
    /// Set `key` to `v` in file units (nm, mm, …).
    pub fn set(&mut self, key: Key, v: f64) {
        match key {
            Key::Param(id) => {
                *self.slot_mut(KEYS[id].name) = v * KEYS[id].to_si;
                self.sync();
            }
            Key::Harmonic(i, f) => {
                let h = &mut self.harmonics[i];
                match f {
                    HarmonicField::AmplitudePkpk => h.amplitude_pkpk = v * 1e-9,
                    HarmonicField::Wavelength => h.wavelength = v * 1e-3,
                    HarmonicField::Phase => h.phase = v,
                }
            }
        }
    }

    /// `key` in file units; NaN for an absent optional.
    pub fn get(&self, key: Key) -> f64 {
        match key {
            Key::Param(id) => tidy(self.slot(KEYS[id].name) / KEYS[id].to_si),
            Key::Harmonic(i, f) => {
                let h = &self.harmonics[i];
                match f {
                    HarmonicField::AmplitudePkpk => tidy(h.amplitude_pkpk * 1e9),
                    HarmonicField::Wavelength => tidy(h.wavelength * 1e3),
                    HarmonicField::Phase => h.phase,
                }
            }
        }
    }

    /// Copy the flat optional slots into the controller settings.
    fn sync(&mut self) {
        self.controller.v_max = self.v_max.is_finite().then_some(self.v_max);
        self.controller.assumed_bias_v = (!self.assumed_bias.is_nan()).then_some(self.assumed_bias);
    }
}

/// Round to 12 significant digits: undoes the unit round trip (2.35 nm → m → nm
/// gives 2.3499999999999996) without touching any meaningful digit.
fn tidy(v: f64) -> f64 {
    if v.is_finite() && v != 0.0 {
        format!("{v:.11e}").parse().unwrap_or(v)
    } else {
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_has_a_slot_and_round_trips() {
        let mut s = RunSettings::default();
        for (id, def) in KEYS.iter().enumerate() {
            let k = Key::Param(id);
            let v = s.get(k);
            let probe = if v.is_finite() && v != 0.0 { v * 1.25 } else { 0.75 };
            s.set(k, probe);
            assert!((s.get(k) - probe).abs() <= 1e-12 * probe.abs(), "{}", def.name);
        }
    }

    #[test]
    fn defaults_in_file_units() {
        let s = RunSettings::default();
        let get = |n: &str| s.get(Key::Param(super::super::keys::key_id(n).unwrap()));
        assert!((get("fh0_nm") - 2.35).abs() < 1e-12);
        assert!((get("lambda_khz") - 150.0).abs() < 1e-9);
        assert!((get("c_knee_nm") - 3.0).abs() < 1e-12);
        assert!((get("f_n_khz") - 538.0).abs() < 1e-9);
    }
}
