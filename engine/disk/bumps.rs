//! Gaussian asperities on the track (docs/model.md §7): `H exp(-(ξ-ξ₀)²/(2σ²))`, placed
//! by a Poisson process along the track.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Poisson};

/// One Gaussian bump.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bump {
    /// Centre along the track `ξ₀` (m).
    pub centre: f64,
    /// Height `H` (m).
    pub height: f64,
    /// Width `σ` (m).
    pub sigma: f64,
}

/// Beyond this many σ a bump is treated as absent (its height is below 7e-10 of `H`).
pub const BUMP_REACH_SIGMAS: f64 = 6.5;

impl Bump {
    /// Where the bump's reach begins on the track, `ξ₀ - 6.5 σ` (m).
    #[inline]
    pub fn reach_start(&self) -> f64 {
        self.centre - BUMP_REACH_SIGMAS * self.sigma
    }

    /// Where the bump's reach ends, `ξ₀ + 6.5 σ` (m).
    #[inline]
    pub fn reach_end(&self) -> f64 {
        self.centre + BUMP_REACH_SIGMAS * self.sigma
    }

    /// Height and slope `(w, dw/dξ)` of this bump at `xi` (m); exactly 0 beyond
    /// [`BUMP_REACH_SIGMAS`].
    #[inline]
    pub fn eval(&self, xi: f64) -> (f64, f64) {
        let d = xi - self.centre;
        if d.abs() > BUMP_REACH_SIGMAS * self.sigma {
            return (0.0, 0.0);
        }
        let inv_s2 = 1.0 / (self.sigma * self.sigma);
        let w = self.height * (-0.5 * d * d * inv_s2).exp();
        (w, -d * inv_s2 * w)
    }

    /// Height, slope and curvature `(w, dw/dξ, d²w/dξ²)` at `xi` (m); exactly
    /// 0 beyond [`BUMP_REACH_SIGMAS`], and `(w, dw/dξ)` those of [`Self::eval`].
    #[inline]
    pub fn eval2(&self, xi: f64) -> (f64, f64, f64) {
        let d = xi - self.centre;
        if d.abs() > BUMP_REACH_SIGMAS * self.sigma {
            return (0.0, 0.0, 0.0);
        }
        let inv_s2 = 1.0 / (self.sigma * self.sigma);
        let w = self.height * (-0.5 * d * d * inv_s2).exp();
        (w, -d * inv_s2 * w, (d * d * inv_s2 - 1.0) * inv_s2 * w)
    }
}

/// Place bumps on `[lo, hi]` (m of track) at `rate` per metre, with heights and
/// widths from `height` and `sigma` (each drawn per bump). The count is one
/// Poisson draw; positions are uniform. Sorted by centre.
pub fn sample_bumps<R: Rng + ?Sized>(
    rng: &mut R,
    rate: f64,
    lo: f64,
    hi: f64,
    mut height: impl FnMut(&mut R) -> f64,
    mut sigma: impl FnMut(&mut R) -> f64,
    out: &mut Vec<Bump>,
) {
    let mean = rate * (hi - lo);
    if mean <= 0.0 {
        return;
    }
    let n = Poisson::new(mean).map(|p| p.sample(rng)).unwrap_or(0.0) as usize;
    let first = out.len();
    for _ in 0..n {
        let centre = lo + (hi - lo) * rng.random::<f64>();
        let h = height(rng);
        let s = sigma(rng);
        out.push(Bump { centre, height: h, sigma: s });
    }
    out[first..].sort_by(|a, b| a.centre.total_cmp(&b.centre));
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bump_shape_and_slope() {
        let b = Bump { centre: 1e-3, height: 2e-9, sigma: 20e-6 };
        assert_eq!(b.eval(1e-3).0, 2e-9);
        let d = 1e-9;
        let x = 1.01e-3;
        let num = (b.eval(x + d).0 - b.eval(x - d).0) / (2.0 * d);
        assert!((num / b.eval(x).1 - 1.0).abs() < 1e-6);
        assert_eq!(b.eval(2e-3), (0.0, 0.0));
    }

    #[test]
    fn poisson_count_has_the_right_mean() {
        let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(3);
        let mut total = 0usize;
        let trials = 2000;
        for _ in 0..trials {
            let mut v = Vec::new();
            sample_bumps(&mut rng, 2000.0, 0.0, 5e-3, |_| 1e-9, |_| 20e-6, &mut v);
            assert!(v.windows(2).all(|w| w[0].centre <= w[1].centre));
            total += v.len();
        }
        let mean = total as f64 / trials as f64;
        // mean 10, sd of the mean sqrt(10/2000) = 0.07
        assert!((mean - 10.0).abs() < 0.35, "{mean}");
    }
}
