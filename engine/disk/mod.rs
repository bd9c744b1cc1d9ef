//! Disk morphology (docs/model.md §7): the surface height `w(ξ)` along the track as a sum
//! of sinusoidal tones (harmonic and random band-limited waviness) and Gaussian
//! bumps, and the heights the three pads see at time `t`.

pub mod bumps;
pub mod track;
pub mod waviness;

pub use bumps::Bump;
pub use waviness::Tone;

use crate::model::plant::DiskInput;

/// One run's disk surface: tones plus bumps, with the slider's pad positions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiskProfile {
    /// Sinusoidal components (harmonic waviness first, then random tones).
    pub tones: Vec<Tone>,
    /// Gaussian asperities, sorted by position.
    pub bumps: Vec<Bump>,
}

impl DiskProfile {
    /// Bumps whose centre passes under the pole tip (at `s = -l`) while the
    /// track position of the mass centre runs over `[from, to)` (m).
    pub fn bumps_under_tip(&self, pads: &PadGeometry, from: f64, to: f64) -> u64 {
        self.bumps.iter().filter(|b| (from - pads.l..to - pads.l).contains(&b.centre)).count() as u64
    }

    /// The tallest of those bumps (m); 0 when there is none.
    pub fn tallest_bump_under_tip(&self, pads: &PadGeometry, from: f64, to: f64) -> f64 {
        self.bumps
            .iter()
            .filter(|b| (from - pads.l..to - pads.l).contains(&b.centre))
            .map(|b| b.height)
            .fold(0.0, f64::max)
    }
}

/// Pad positions along the slider (m from the mass centre, positive toward the
/// leading edge, docs/model.md §1) and the disk velocity (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PadGeometry {
    /// Leading pads at `+d_l`.
    pub d_l: f64,
    /// Side trailing pads at `-d_t`.
    pub d_t: f64,
    /// Pole tip at `-l`.
    pub l: f64,
    /// Disk velocity `V`.
    pub velocity: f64,
}

impl DiskProfile {
    /// Surface height and slope `(w, dw/dξ)` at track position `xi` (m).
    pub fn eval(&self, xi: f64) -> (f64, f64) {
        let mut w = 0.0;
        let mut dw = 0.0;
        for t in &self.tones {
            let (s, c) = (t.wavenumber * xi + t.phase).sin_cos();
            w += t.amplitude * s;
            dw += t.amplitude * t.wavenumber * c;
        }
        for b in &self.bumps {
            let (h, dh) = b.eval(xi);
            w += h;
            dw += dh;
        }
        (w, dw)
    }

    /// Heights and rates under the pads at time `t` (s): the pad at `s` sees
    /// `w(V t + s)`, and `ż = V w'` (docs/model.md §7).
    pub fn input(&self, g: &PadGeometry, t: f64) -> DiskInput {
        let xi = g.velocity * t;
        let (z_l, s_l) = self.eval(xi + g.d_l);
        let (z_t, s_t) = self.eval(xi - g.d_t);
        let (z_tip, s_tip) = self.eval(xi - g.l);
        DiskInput { z_l, v_l: g.velocity * s_l, z_t, v_t: g.velocity * s_t, z_tip, v_tip: g.velocity * s_tip }
    }
}
