//! `[disk.profile]` and `[disk.psd]`: measured disks (docs/model.md §7, §15).
//! A measured track becomes its Fourier series and a measured spectrum the
//! random tracks that realise it ([`crate::disk::track`]); this module reads
//! and checks their CSV files, placing every problem at its file and line.

use serde_spanned::Spanned;

use super::entries::NumOrWord;
use super::entries::{RawProfile, RawPsd};
use super::error::Ctx;
use crate::disk::track::{profile_series, ProfileSeries, Spectrum};

/// The shortest wavelength a profile keeps by default (**chosen**): 0.05 mm
/// is 300 kHz at 15 m/s, above the slider's modes and half the random
/// waviness's shortest default wavelength.
pub const DEFAULT_CUTOFF_MM: f64 = 0.05;
/// The share of a profile's power above the cut-off its kept terms carry by
/// default (**chosen**): the rest is the roughness of every term.
pub const DEFAULT_POWER_KEPT: f64 = 0.999;
/// The most terms a profile keeps by default (**chosen**): each tone costs the
/// kernel about as much as a bump in reach.
pub const DEFAULT_MAX_TONES: usize = 64;
/// Tones per octave of a synthesised track by default (**chosen**; today's
/// random waviness has 16 tones over 4.3 octaves).
pub const DEFAULT_TONES_PER_OCTAVE: usize = 4;
/// The fewest samples a profile takes.
pub const MIN_PROFILE_ROWS: usize = 16;
/// How far one step may stray from the profile's mean spacing, as a share of
/// it (**chosen**: a CSV's printed digits, not a resampling).
pub const SPACING_TOLERANCE: f64 = 1e-3;

/// A validated `[disk.profile]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// The track's Fourier series.
    pub series: ProfileSeries,
    /// Where along the track the mass centre is at t = 0 (m); `None`: drawn
    /// per run, uniform over the track's length.
    pub offset: Option<f64>,
    /// The shortest wavelength kept (m).
    pub cutoff: f64,
    /// The share of the power above the cut-off the kept terms carry, as asked.
    pub power_kept: f64,
    /// Samples in the file.
    pub samples: usize,
}

/// A validated `[disk.psd]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Psd {
    /// The spectrum the runs' tracks realise.
    pub spectrum: Spectrum,
    /// Points in the file.
    pub points: usize,
}

/// The measured parts of a study's disk.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeasuredDisk {
    /// `[disk.profile]`.
    pub profile: Option<Profile>,
    /// `[disk.psd]`.
    pub psd: Option<Psd>,
}

/// Read the table of `file` and its two `columns`, or say why not at `file`.
fn columns(file: &Spanned<String>, section: &str, names: [&str; 2], cx: &mut Ctx) -> Option<Vec<(usize, f64, f64)>> {
    let table = match super::data::read_table(file.get_ref(), cx.base) {
        Ok(t) => t,
        Err(m) => {
            cx.err(file, "file", format!("[{section}] {m}"));
            return None;
        }
    };
    let (a, b) = match (table.column(names[0]), table.column(names[1])) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(m), _) | (_, Err(m)) => {
            cx.err(file, "file", format!("[{section}] {m}"));
            return None;
        }
    };
    if !cx.data.iter().any(|d| d.resolved == table.file.resolved) {
        cx.data.push(table.file);
    }
    Some(a.into_iter().zip(b).map(|((line, x), (_, y))| (line, x, y)).collect())
}

/// A whole number in `[lo, hi]` at `key`, or `default`.
fn count(v: Option<&Spanned<i64>>, key: &str, lo: i64, hi: i64, default: usize, cx: &mut Ctx) -> usize {
    match v {
        None => default,
        Some(s) if (lo..=hi).contains(s.get_ref()) => *s.get_ref() as usize,
        Some(s) => {
            cx.err(s, key, format!("{key} = {} is outside its valid range [{lo}, {hi}]", s.get_ref()));
            default
        }
    }
}

/// Validate `[disk.profile]` and `[disk.psd]`.
pub(super) fn measured_disk(
    profile: Option<&Spanned<RawProfile>>,
    psd: Option<&Spanned<RawPsd>>,
    cx: &mut Ctx,
) -> MeasuredDisk {
    MeasuredDisk { profile: profile.and_then(|p| track(p, cx)), psd: psd.and_then(|p| spectrum(p, cx)) }
}

fn track(raw: &Spanned<RawProfile>, cx: &mut Ctx) -> Option<Profile> {
    let r = raw.get_ref();
    let cutoff = match &r.cutoff_mm {
        None => DEFAULT_CUTOFF_MM,
        Some(c) if c.get_ref().is_finite() && *c.get_ref() >= 0.0 => *c.get_ref(),
        Some(c) => {
            cx.err(c, "cutoff_mm", format!("cutoff_mm = {} must be a wavelength ≥ 0 (mm)", c.get_ref()));
            DEFAULT_CUTOFF_MM
        }
    } * 1e-3;
    let max_tones = count(r.max_tones.as_ref(), "max_tones", 1, 4096, DEFAULT_MAX_TONES, cx);
    let power_kept = match &r.power_kept {
        None => DEFAULT_POWER_KEPT,
        Some(p) if *p.get_ref() > 0.0 && *p.get_ref() <= 1.0 => *p.get_ref(),
        Some(p) => {
            cx.err(p, "power_kept", format!("power_kept = {} must be a share in (0, 1]", p.get_ref()));
            DEFAULT_POWER_KEPT
        }
    };
    let offset = match r.offset.as_ref().map(|o| (o, o.get_ref())) {
        None => None,
        Some((_, NumOrWord::Word(w))) if w == "random" => None,
        Some((_, NumOrWord::Num(v))) if v.is_finite() => Some(v * 1e-3),
        Some((o, _)) => {
            cx.err(o, "offset", "offset: give \"random\" (each run its own place along the track) or a position in mm");
            None
        }
    };
    let Some(file) = r.file.as_ref() else {
        cx.err(
            raw,
            "disk.profile",
            "[disk.profile] needs file = \"…\": a CSV track with columns position_mm, height_nm",
        );
        return None;
    };
    let rows = columns(file, "disk.profile", ["position_mm", "height_nm"], cx)?;
    let shown = super::data::resolve(file.get_ref(), cx.base).map(|p| p.display().to_string()).unwrap_or_default();
    if rows.len() < MIN_PROFILE_ROWS {
        let msg = format!("[disk.profile] {shown} has {} samples; give at least {MIN_PROFILE_ROWS}", rows.len());
        cx.err(file, "file", msg);
        return None;
    }
    let n = rows.len();
    let spacing = (rows[n - 1].1 - rows[0].1) / (n - 1) as f64;
    for w in rows.windows(2) {
        let step = w[1].1 - w[0].1;
        if !(spacing > 0.0 && (step - spacing).abs() <= SPACING_TOLERANCE * spacing) {
            let msg = format!(
                "[disk.profile] {shown}:{}: position_mm steps by {} from the line before, where the track's spacing \
                 is {}: a profile needs rising positions at uniform spacing (resample it first)",
                w[1].0,
                super::error::shown(step),
                super::error::shown(spacing)
            );
            cx.err(file, "file", msg);
            return None;
        }
    }
    let series = profile_series(
        &rows.iter().map(|r| r.1 * 1e-3).collect::<Vec<_>>(),
        &rows.iter().map(|r| r.2 * 1e-9).collect::<Vec<_>>(),
        cutoff,
        power_kept,
        max_tones,
    );
    if series.tones.is_empty() {
        let msg = format!(
            "[disk.profile] {shown}: no term of wavelength ≥ {} mm is left (the track is flat, or shorter than the \
             cut-off): lower cutoff_mm or drop [disk.profile]",
            super::error::shown(cutoff * 1e3)
        );
        cx.err(file, "file", msg);
        return None;
    }
    Some(Profile { series, offset, cutoff, power_kept, samples: n })
}

fn spectrum(raw: &Spanned<RawPsd>, cx: &mut Ctx) -> Option<Psd> {
    let r = raw.get_ref();
    let per_octave = count(r.tones_per_octave.as_ref(), "tones_per_octave", 1, 256, DEFAULT_TONES_PER_OCTAVE, cx);
    let Some(file) = r.file.as_ref() else {
        cx.err(raw, "disk.psd", "[disk.psd] needs file = \"…\": a CSV spectrum with columns wavelength_mm, psd_nm2_mm");
        return None;
    };
    let rows = columns(file, "disk.psd", ["wavelength_mm", "psd_nm2_mm"], cx)?;
    let shown = super::data::resolve(file.get_ref(), cx.base).map(|p| p.display().to_string()).unwrap_or_default();
    for &(line, lambda, s) in &rows {
        let msg = if lambda <= 0.0 {
            format!("wavelength_mm is {}; a wavelength is > 0", super::error::shown(lambda))
        } else if s < 0.0 {
            format!("psd_nm2_mm is {}; a power spectral density is ≥ 0", super::error::shown(s))
        } else {
            continue;
        };
        cx.err(file, "file", format!("[disk.psd] {shown}:{line}: {msg}"));
        return None;
    }
    // Frequencies 1/λ (cycles/m) and densities nm²·mm → m²·m, rising.
    let mut points: Vec<(usize, f64, f64)> = rows.iter().map(|&(l, lambda, s)| (l, 1e3 / lambda, s * 1e-21)).collect();
    points.sort_by(|a, b| a.1.total_cmp(&b.1));
    if let Some(w) = points.windows(2).find(|w| w[0].1 == w[1].1) {
        let msg = format!("[disk.psd] {shown}:{}: wavelength {} mm again (line {})", w[1].0, 1e3 / w[1].1, w[0].0);
        cx.err(file, "file", msg);
        return None;
    }
    if points.len() < 2 || points.iter().all(|p| p.2 == 0.0) {
        let msg = format!("[disk.psd] {shown}: give at least two wavelengths and a density above zero");
        cx.err(file, "file", msg);
        return None;
    }
    let spectrum = Spectrum::new(&points.iter().map(|p| (p.1, p.2)).collect::<Vec<_>>(), per_octave);
    Some(Psd { spectrum, points: points.len() })
}
