//! Measured disks (docs/model.md §7): a measured track profile turned into its
//! Fourier series, and random tracks with a measured one-sided spectrum. Both
//! become [`Tone`]s, so the lane kernel's exact phasor rotation serves them
//! unchanged and the heights' rates stay analytic.

use rand::{Rng, RngExt};

use super::Tone;

const TAU: f64 = 2.0 * std::f64::consts::PI;

/// A profile's Fourier terms below this fraction of its largest are the
/// transform's round-off, not the track's (**chosen**): a pure sine sampled
/// over whole periods has its other terms at ~1e-16 of it.
pub const ROUND_OFF: f64 = 1e-9;

/// A measured track as its Fourier series (docs/model.md §7). The track is
/// one period of a periodic surface (a full revolution is), of length
/// `N Δ` for `N` samples at spacing `Δ`.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileSeries {
    /// The kept terms, by rising wavenumber; phases are for `offset = 0`
    /// (the pad at track position `ξ` sees the file's height at position `ξ`).
    pub tones: Vec<Tone>,
    /// The track's period `N Δ` (m).
    pub length: f64,
    /// The sample spacing Δ (m).
    pub spacing: f64,
    /// Rms of the file's heights about their mean (m).
    pub rms_file: f64,
    /// Rms of the kept terms (m).
    pub rms_kept: f64,
    /// Terms above the cut-off and the round-off left out by `power_kept` or the tone limit.
    pub dropped: usize,
}

/// The Fourier series of `heights` (m), sampled at `positions` (m, uniform
/// spacing, checked by the caller), keeping the terms of wavelength at least
/// `cutoff` (m): the largest, until they carry `power_kept` of the power
/// above the cut-off, and at most `max_tones` of them. The kernel pays for
/// every tone at every step, and a measured track's roughness spreads a
/// little power over every term.
///
/// Term `m` (wavelength `N Δ / m`) of the discrete Fourier transform
/// `X_m = Σ h_n e^{-2πi m n / N}` is the tone `|c_m| sin(k_m (x − x₀) + arg c_m + π/2)`
/// with `c_m = 2 X_m / N` and `x₀` the first position: the series interpolates
/// the samples exactly when nothing is cut. The mean (the track's datum) and
/// the Nyquist term are left out.
pub fn profile_series(
    positions: &[f64],
    heights: &[f64],
    cutoff: f64,
    power_kept: f64,
    max_tones: usize,
) -> ProfileSeries {
    let n = heights.len();
    assert!(n >= 3 && positions.len() == n, "a profile has at least 3 samples and a position each");
    let spacing = (positions[n - 1] - positions[0]) / (n - 1) as f64;
    let length = spacing * n as f64;
    let mean = heights.iter().sum::<f64>() / n as f64;
    let rms_file = (heights.iter().map(|h| (h - mean) * (h - mean)).sum::<f64>() / n as f64).sqrt();
    // The twiddles e^{-2πi j/N}, exact per index, so that term m reads
    // index (m n) mod N and no rotation error builds up over the track.
    let twiddle: Vec<(f64, f64)> = (0..n).map(|j| (TAU * j as f64 / n as f64).sin_cos()).collect();
    let mut terms: Vec<(usize, f64, f64)> = Vec::new();
    for m in 1..=(n - 1) / 2 {
        if length / (m as f64) < cutoff {
            break;
        }
        let (mut re, mut im) = (0.0, 0.0);
        let mut j = 0usize;
        for &h in heights {
            let (s, c) = twiddle[j];
            re += (h - mean) * c;
            im -= (h - mean) * s;
            j += m;
            if j >= n {
                j -= n;
            }
        }
        let (re, im) = (2.0 * re / n as f64, 2.0 * im / n as f64);
        terms.push((m, re.hypot(im), im.atan2(re)));
    }
    let largest = terms.iter().map(|t| t.1).fold(0.0, f64::max);
    terms.retain(|t| t.1 > ROUND_OFF * largest);
    // The largest terms, ties to the longer wavelength, until they carry
    // `power_kept` of the power; then back in order of wavenumber.
    terms.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let total: f64 = terms.iter().map(|t| t.1 * t.1).sum();
    let (mut kept, mut power) = (0, 0.0);
    while kept < terms.len().min(max_tones) && !(power >= power_kept * total) {
        power += terms[kept].1 * terms[kept].1;
        kept += 1;
    }
    let dropped = terms.len() - kept;
    terms.truncate(kept);
    terms.sort_by_key(|t| t.0);
    let x0 = positions[0];
    let tones: Vec<Tone> = terms
        .iter()
        .map(|&(m, a, arg)| {
            let k = TAU * m as f64 / length;
            Tone { amplitude: a, wavenumber: k, phase: (arg + 0.5 * std::f64::consts::PI - k * x0).rem_euclid(TAU) }
        })
        .collect();
    let rms_kept = (tones.iter().map(|t| t.amplitude * t.amplitude / 2.0).sum::<f64>()).sqrt();
    ProfileSeries { tones, length, spacing, rms_file, rms_kept, dropped }
}

impl ProfileSeries {
    /// The kept terms seen from `offset` (m) along the track: the pad at `ξ`
    /// sees the profile at `offset + ξ`.
    pub fn tones_at(&self, offset: f64, out: &mut Vec<Tone>) {
        out.extend(
            self.tones
                .iter()
                .map(|t| Tone { phase: (t.phase + (t.wavenumber * offset).rem_euclid(TAU)).rem_euclid(TAU), ..*t }),
        );
    }
}

/// A measured one-sided spectrum of the track height, and the random tracks
/// that realise it (docs/model.md §7).
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// Spatial frequencies `1/λ` (cycles/m), rising.
    freq: Vec<f64>,
    /// One-sided density at each (m² per cycle/m).
    psd: Vec<f64>,
    /// Tones per octave of the synthesised tracks.
    per_octave: usize,
}

impl Spectrum {
    /// The spectrum through `(frequency, density)` points (cycles/m and
    /// m²·m, rising frequency, at least two, densities ≥ 0, checked by the
    /// caller), realised with `per_octave` tones per octave.
    pub fn new(points: &[(f64, f64)], per_octave: usize) -> Self {
        assert!(points.len() >= 2 && per_octave >= 1);
        debug_assert!(points.windows(2).all(|w| w[0].0 < w[1].0) && points.iter().all(|p| p.1 >= 0.0));
        Spectrum { freq: points.iter().map(|p| p.0).collect(), psd: points.iter().map(|p| p.1).collect(), per_octave }
    }

    /// The band's lowest and highest frequency (cycles/m).
    pub fn band(&self) -> (f64, f64) {
        (self.freq[0], self.freq[self.freq.len() - 1])
    }

    /// `∫ S df` over `[a, b]` (m²), with `S` interpolated linearly in log–log
    /// between the points (the usual reading of a PSD table; linearly where
    /// a point is zero), and zero outside the band. Exact for that reading.
    pub fn power(&self, a: f64, b: f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..self.freq.len() - 1 {
            let (f0, f1, s0, s1) = (self.freq[i], self.freq[i + 1], self.psd[i], self.psd[i + 1]);
            let (lo, hi) = (a.max(f0), b.min(f1));
            if lo >= hi {
                continue;
            }
            sum += if s0 > 0.0 && s1 > 0.0 {
                // S = s0 (f/f0)^p: ∫ = s0 f0 [(f/f0)^{p+1}]/(p+1), or s0 f0 ln(f/f0) at p = −1.
                let p = (s1 / s0).ln() / (f1 / f0).ln();
                if (p + 1.0).abs() < 1e-12 {
                    s0 * f0 * (hi / lo).ln()
                } else {
                    s0 * f0 / (p + 1.0) * ((hi / f0).powf(p + 1.0) - (lo / f0).powf(p + 1.0))
                }
            } else {
                let at = |f: f64| s0 + (s1 - s0) * (f - f0) / (f1 - f0);
                0.5 * (at(lo) + at(hi)) * (hi - lo)
            };
        }
        sum
    }

    /// The rms height of the spectrum, `sqrt(∫ S df)` (m).
    pub fn rms(&self) -> f64 {
        let (a, b) = self.band();
        self.power(a, b).sqrt()
    }

    /// The synthesis bands: edges at `f_min 2^{j/per_octave}`, the last cut at
    /// `f_max`, so that whole octaves hold whole bands.
    pub fn bands(&self) -> Vec<(f64, f64)> {
        let (lo, hi) = self.band();
        let octaves = (hi / lo).log2();
        let k = ((octaves * self.per_octave as f64) - 1e-9).ceil().max(1.0) as usize;
        (0..k)
            .map(|j| {
                let edge = |j: usize| (lo * (j as f64 / self.per_octave as f64).exp2()).min(hi);
                (edge(j), if j + 1 == k { hi } else { edge(j + 1) })
            })
            .collect()
    }

    /// One random track: per band, a tone at a log-uniform frequency inside
    /// it, of amplitude `sqrt(2 P)` for the band's power `P`, at a uniform
    /// phase. The track's rms is the spectrum's exactly, and each octave
    /// carries the file's power. Always consumes two draws per band.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut Vec<Tone>) {
        for (a, b) in self.bands() {
            let u: f64 = rng.random();
            let phase = TAU * rng.random::<f64>();
            let f = a * (b / a).powf(u);
            let amplitude = (2.0 * self.power(a, b)).sqrt();
            if amplitude > 0.0 {
                out.push(Tone { amplitude, wavenumber: TAU * f, phase });
            }
        }
    }

    /// Tones per synthesised track.
    pub fn tones(&self) -> usize {
        self.bands().len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn height(tones: &[Tone], x: f64) -> f64 {
        tones.iter().map(|t| t.amplitude * (t.wavenumber * x + t.phase).sin()).sum()
    }

    #[test]
    fn a_sampled_sine_is_one_tone_of_its_amplitude_and_phase() {
        // 1 nm amplitude at λ 0.2 mm over 2 mm from x₀ = 0.3 mm: 10 whole periods.
        let n = 400;
        let x: Vec<f64> = (0..n).map(|i| 0.3e-3 + i as f64 * 5e-6).collect();
        let h: Vec<f64> = x.iter().map(|x| 1e-9 * (TAU * x / 0.2e-3 + 0.4).sin() + 3e-9).collect();
        let s = profile_series(&x, &h, 0.01e-3, 1.0, 64);
        assert_eq!(s.tones.len(), 1, "{:?}", s.tones);
        let t = s.tones[0];
        assert!((t.amplitude / 1e-9 - 1.0).abs() < 1e-12);
        assert!((t.wavenumber * 0.2e-3 / TAU - 1.0).abs() < 1e-12);
        for &xi in &[0.3e-3, 0.777e-3, 1.9e-3] {
            let want = 1e-9 * (TAU * xi / 0.2e-3 + 0.4).sin();
            assert!((height(&s.tones, xi) - want).abs() < 1e-20, "{xi}");
        }
        assert!((s.rms_kept / s.rms_file - 1.0).abs() < 1e-12);
    }

    #[test]
    fn an_uncut_series_interpolates_its_samples_and_the_cut_keeps_the_largest() {
        let n = 101;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 1e-6).collect();
        let h: Vec<f64> = (0..n).map(|i| 1e-9 * (((i * 7919) % 97) as f64 / 97.0 - 0.5)).collect();
        let mean = h.iter().sum::<f64>() / n as f64;
        let s = profile_series(&x, &h, 0.0, 1.0, usize::MAX);
        assert_eq!(s.tones.len(), 50);
        for (xi, hi) in x.iter().zip(&h) {
            assert!((height(&s.tones, *xi) - (hi - mean)).abs() < 1e-21);
        }
        let cut = profile_series(&x, &h, 0.0, 1.0, 5);
        assert_eq!((cut.tones.len(), cut.dropped), (5, 45));
        let smallest_kept = cut.tones.iter().map(|t| t.amplitude).fold(f64::INFINITY, f64::min);
        assert!(s.tones.iter().filter(|t| t.amplitude > smallest_kept).count() <= 4);
        let most = profile_series(&x, &h, 0.0, 0.9, usize::MAX);
        let share = most.rms_kept.powi(2) / s.rms_kept.powi(2);
        let without_last = share
            - most.tones.iter().map(|t| t.amplitude.powi(2) / 2.0).fold(f64::INFINITY, f64::min) / s.rms_kept.powi(2);
        assert!(share >= 0.9 && without_last < 0.9, "{share} {without_last}");
        let long = profile_series(&x, &h, 20e-6, 1.0, usize::MAX);
        assert!(long.tones.iter().all(|t| TAU / t.wavenumber >= 20e-6 * (1.0 - 1e-12)));
        assert_eq!(long.tones.len(), 5);
    }

    #[test]
    fn the_offset_shifts_the_track() {
        let x: Vec<f64> = (0..64).map(|i| i as f64 * 1e-5).collect();
        let h: Vec<f64> =
            x.iter().map(|x| (TAU * x / 0.16e-3).sin() * 1e-9 + (TAU * x / 0.32e-3).cos() * 2e-9).collect();
        let s = profile_series(&x, &h, 0.0, 1.0, 64);
        let mut shifted = Vec::new();
        s.tones_at(0.123e-3, &mut shifted);
        for xi in [0.0, 0.05e-3, 0.4e-3] {
            assert!((height(&shifted, xi) - height(&s.tones, xi + 0.123e-3)).abs() < 1e-20);
        }
    }

    /// The spectrum of today's random waviness (amplitude ∝ λ^γ on
    /// log-uniform wavelengths is S ∝ λ^{2γ+1}) scaled to `rms` (m).
    fn power_law(rms: f64) -> Spectrum {
        let pts: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let lambda = 2e-3 * (0.1f64 / 2.0).powf(i as f64 / 40.0);
                (1.0 / lambda, lambda.powf(2.0 * 0.5 + 1.0))
            })
            .collect();
        let raw = Spectrum::new(&pts, 4);
        let c = rms * rms / raw.rms().powi(2);
        Spectrum::new(&pts.iter().map(|&(f, s)| (f, s * c)).collect::<Vec<_>>(), 4)
    }

    #[test]
    fn the_power_of_a_power_law_is_exact() {
        // S = f^-1 and f^-3 between 1 and 8: ln 8 and (1 - 1/64)/2.
        let s = Spectrum::new(&[(1.0, 1.0), (8.0, 1.0 / 8.0)], 1);
        assert!((s.power(1.0, 8.0) - 8f64.ln()).abs() < 1e-12);
        let s = Spectrum::new(&[(1.0, 1.0), (8.0, 1.0 / 512.0)], 1);
        assert!((s.power(1.0, 8.0) - (1.0 - 1.0 / 64.0) / 2.0).abs() < 1e-12);
        assert!((s.power(0.0, 100.0) - s.power(1.0, 8.0)).abs() < 1e-15);
        let zero = Spectrum::new(&[(1.0, 0.0), (3.0, 2.0)], 1);
        assert!((zero.power(1.0, 3.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_random_track_has_the_spectrums_rms_and_each_octaves_power() {
        let spec = power_law(0.3e-9);
        assert_eq!(spec.tones(), 18, "4.32 octaves at 4 per octave");
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(11);
        let mut tones = Vec::new();
        spec.sample(&mut rng, &mut tones);
        let rms = (tones.iter().map(|t| t.amplitude * t.amplitude / 2.0).sum::<f64>()).sqrt();
        assert!((rms / 0.3e-9 - 1.0).abs() < 1e-12, "{rms}");
        // Welch's estimate of one synthesised track (Hann, 50 % overlap).
        let (lo, hi) = spec.band();
        let dx = 1.0 / (8.0 * hi);
        let seg = (64.0 / (lo * dx)) as usize; // bins of f_min / 64
        let segments = 15;
        let track: Vec<f64> = (0..seg * (segments + 1) / 2).map(|i| height(&tones, i as f64 * dx)).collect();
        let window: Vec<f64> = (0..seg).map(|i| 0.5 - 0.5 * (TAU * i as f64 / seg as f64).cos()).collect();
        let w2: f64 = window.iter().map(|w| w * w).sum();
        let df = 1.0 / (seg as f64 * dx);
        let bins = (1.2 * hi / df) as usize;
        let twiddle: Vec<(f64, f64)> = (0..seg).map(|j| (TAU * j as f64 / seg as f64).sin_cos()).collect();
        let mut welch = vec![0.0; bins];
        let mut count = 0;
        let mut start = 0;
        while start + seg <= track.len() {
            for (k, slot) in welch.iter_mut().enumerate().skip(1) {
                let (mut re, mut im) = (0.0, 0.0);
                for i in 0..seg {
                    let (s, c) = twiddle[(k * i) % seg];
                    let v = track[start + i] * window[i];
                    re += v * c;
                    im -= v * s;
                }
                *slot += 2.0 * (re * re + im * im) * dx / w2;
            }
            count += 1;
            start += seg / 2;
        }
        assert!(count >= 8, "{count} segments");
        let mut octave = lo;
        while octave < hi {
            let top = (2.0 * octave).min(hi);
            let got: f64 = (1..bins)
                .filter(|&k| (octave..top).contains(&(k as f64 * df)))
                .map(|k| welch[k] / count as f64 * df)
                .sum();
            let want = spec.power(octave, top);
            assert!((got / want - 1.0).abs() < 0.2, "octave from {octave} /m: Welch {got:e}, file {want:e}");
            octave = top;
        }
    }
}
