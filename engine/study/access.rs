//! A run's settings read and written by key, in file units (nm, mm, …):
//! what `[vary]`, `[sweep]` and `optimize` set, and what the rows report.

use super::keys::{HarmonicField, Key, WordKey};
use super::settings::RunSettings;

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
