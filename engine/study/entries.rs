//! Raw entries nested inside sections (stage 1, the serde layer): a number
//! or a word, a `[[disk.harmonic]]`, a measured `[disk.profile]` and
//! `[disk.psd]`.

use serde::Deserialize;
use serde_spanned::Spanned;

/// A number or a word (`phase_rad = "random"`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum NumOrWord {
    /// A number.
    Num(f64),
    /// A word.
    Word(String),
}

/// One `[[disk.harmonic]]` entry.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHarmonic {
    /// Peak-to-peak amplitude (nm).
    pub amplitude_pkpk_nm: Option<Spanned<f64>>,
    /// Wavelength (mm).
    pub wavelength_mm: Option<Spanned<f64>>,
    /// Phase (rad) or `"random"`.
    pub phase_rad: Option<Spanned<NumOrWord>>,
}

/// `[disk.profile]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProfile {
    /// The CSV track: columns `position_mm`, `height_nm`, uniform spacing.
    pub file: Option<Spanned<String>>,
    /// `"random"` (default) or a number (mm): where along the track run 0 is at t = 0.
    pub offset: Option<Spanned<NumOrWord>>,
    /// Shortest wavelength kept (mm).
    pub cutoff_mm: Option<Spanned<f64>>,
    /// Share of the power above the cut-off the kept terms carry.
    pub power_kept: Option<Spanned<f64>>,
    /// Most terms kept (the largest).
    pub max_tones: Option<Spanned<i64>>,
}

/// `[disk.psd]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPsd {
    /// The CSV spectrum: columns `wavelength_mm`, `psd_nm2_mm` (one-sided).
    pub file: Option<Spanned<String>>,
    /// Tones per octave of each synthesised track.
    pub tones_per_octave: Option<Spanned<i64>>,
}
