//! One run's complete configuration in SI units. The key table
//! ([`super::keys`]) generates the mapping from each key onto its slot here.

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

#[cfg(test)]
mod tests {
    use super::super::keys::{Key, ParamKey, KEYS};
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
