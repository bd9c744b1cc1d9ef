//! Sinusoidal waviness (docs/model.md §7): harmonic tones `(a_pp/2) sin(2π ξ/λ + φ)` and
//! random band-limited waviness (K tones, log-uniform wavelengths, amplitude ∝
//! `λ^γ`, scaled to a target rms, uniform phases).

use rand::{Rng, RngExt};

/// One sinusoid `amplitude · sin(wavenumber · ξ + phase)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tone {
    /// Amplitude (m), half the peak-to-peak.
    pub amplitude: f64,
    /// Wavenumber `2π/λ` (rad/m).
    pub wavenumber: f64,
    /// Phase `φ` (rad).
    pub phase: f64,
}

impl Tone {
    /// The harmonic of peak-to-peak amplitude `a_pp` (m), wavelength `lambda` (m) and phase `phi` (rad).
    pub fn harmonic(a_pp: f64, lambda: f64, phi: f64) -> Self {
        Tone { amplitude: 0.5 * a_pp, wavenumber: 2.0 * std::f64::consts::PI / lambda, phase: phi }
    }
}

/// Settings of random band-limited waviness (study `[disk.random]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RandomWaviness {
    /// Target rms of the sum (m); 0 switches it off.
    pub rms: f64,
    /// Number of tones K.
    pub tones: usize,
    /// Shortest wavelength (m).
    pub lambda_min: f64,
    /// Longest wavelength (m).
    pub lambda_max: f64,
    /// Amplitude slope γ: amplitude ∝ λ^γ.
    pub slope: f64,
}

impl RandomWaviness {
    /// Draw the K tones: wavelengths log-uniform in `[λ_min, λ_max]`, phases
    /// uniform in `[0, 2π)`, amplitudes `c λ^γ` with `c` making the rms of the
    /// sum (`sqrt(Σ a²/2)`) equal to `rms`. Always consumes `2 K` draws, so the
    /// stream position after it does not depend on `rms`.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut Vec<Tone>) {
        let first = out.len();
        let (ln_lo, ln_hi) = (self.lambda_min.ln(), self.lambda_max.ln());
        let mut sum_sq = 0.0;
        for _ in 0..self.tones {
            let u: f64 = rng.random();
            let phase = 2.0 * std::f64::consts::PI * rng.random::<f64>();
            let lambda = (ln_lo + u * (ln_hi - ln_lo)).exp();
            let a = lambda.powf(self.slope);
            sum_sq += a * a;
            out.push(Tone { amplitude: a, wavenumber: 2.0 * std::f64::consts::PI / lambda, phase });
        }
        let scale = if sum_sq > 0.0 { self.rms * (2.0 / sum_sq).sqrt() } else { 0.0 };
        for t in &mut out[first..] {
            t.amplitude *= scale;
        }
        if self.rms == 0.0 {
            out.truncate(first);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn random_tones_have_the_target_rms_and_band() {
        let w = RandomWaviness { rms: 0.3e-9, tones: 16, lambda_min: 0.1e-3, lambda_max: 2.0e-3, slope: 0.5 };
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(7);
        let mut tones = Vec::new();
        w.sample(&mut rng, &mut tones);
        assert_eq!(tones.len(), 16);
        let ms: f64 = tones.iter().map(|t| t.amplitude * t.amplitude / 2.0).sum();
        assert!((ms.sqrt() / 0.3e-9 - 1.0).abs() < 1e-12);
        for t in &tones {
            let lambda = 2.0 * std::f64::consts::PI / t.wavenumber;
            assert!((0.1e-3..=2.0e-3).contains(&lambda));
        }
        // A long stretch of the sum has the target rms (ergodic check).
        let n = 200_000;
        let len = 200e-3;
        let mut acc = 0.0;
        for i in 0..n {
            let xi = len * i as f64 / n as f64;
            let w: f64 = tones.iter().map(|t| t.amplitude * (t.wavenumber * xi + t.phase).sin()).sum();
            acc += w * w;
        }
        let rms = (acc / n as f64).sqrt();
        assert!((rms / 0.3e-9 - 1.0).abs() < 0.1, "{rms}");
    }
}
