//! One run's complete configuration in SI units. The key table
//! ([`super::keys`]) generates the mapping from each key onto its slot here.

use super::keys::{HarmonicField, Key, WordKey};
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
    /// Per-unit calibration errors (`design = "calibrated"`).
    pub calibration: crate::control::CalibrationErrors,
    /// The sampled loop, sensor and amplifier (`[loop]`).
    pub digital_loop: crate::control::LoopSettings,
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
            calibration: Default::default(),
            digital_loop: Default::default(),
        }
    }
}

impl RunSettings {
    /// Set `key` to `v` in file units (nm, mm, …).
    pub fn set(&mut self, key: Key, v: f64) {
        match key {
            Key::Param(p) => {
                *self.slot_mut(p) = v * p.def().to_si;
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
            Key::Word(w) => {
                use crate::model::params::Word;
                let i = v as usize;
                match w {
                    WordKey::Law => self.controller.law = crate::control::Law::WORDS[i].1,
                    WordKey::Design => self.controller.design = crate::control::DesignMode::WORDS[i].1,
                }
            }
        }
    }

    /// `key` in file units; NaN for an absent optional.
    pub fn get(&self, key: Key) -> f64 {
        match key {
            Key::Param(p) => tidy(self.slot(p) / p.def().to_si),
            Key::Harmonic(i, f) => {
                let h = &self.harmonics[i];
                match f {
                    HarmonicField::AmplitudePkpk => tidy(h.amplitude_pkpk * 1e9),
                    HarmonicField::Wavelength => tidy(h.wavelength * 1e3),
                    HarmonicField::Phase => h.phase,
                }
            }
            Key::Word(w) => {
                use crate::model::params::Word;
                let word = match w {
                    WordKey::Law => self.controller.law.word(),
                    WordKey::Design => self.controller.design.word(),
                };
                w.words().iter().position(|x| *x == word).map_or(f64::NAN, |i| i as f64)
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
    use super::super::keys::{ParamKey, KEYS};
    use super::*;

    #[test]
    fn every_key_has_a_slot_and_round_trips() {
        let mut s = RunSettings::default();
        for (&p, def) in ParamKey::ALL.iter().zip(KEYS) {
            let k = Key::Param(p);
            let v = s.get(k);
            let probe = if v.is_finite() && v != 0.0 { v * 1.25 } else { 0.75 };
            s.set(k, probe);
            assert!((s.get(k) - probe).abs() <= 1e-12 * probe.abs(), "{}", def.name);
        }
    }

    #[test]
    fn defaults_in_file_units() {
        let s = RunSettings::default();
        let get = |p: ParamKey| s.get(Key::Param(p));
        assert!((get(ParamKey::fh0_nm) - 2.35).abs() < 1e-12);
        assert!((get(ParamKey::lambda_khz) - 150.0).abs() < 1e-9);
        assert!((get(ParamKey::c_knee_nm) - 3.0).abs() < 1e-12);
        assert!((get(ParamKey::f_n_khz) - 538.0).abs() < 1e-9);
    }
}
