//! The adaptive kernel's step controller (docs/model.md §9): PI control of
//! every lane's step at once, branch-free (Hairer & Wanner, *Solving ODEs
//! II*, §IV.2), with the rough `ln` and `exp` it needs per lane and attempt.

use crate::integrate::system::STATES;

/// Largest and smallest step ratio per attempt, and the safety factor.
pub(super) const GROW: f64 = 5.0;
pub(super) const SHRINK: f64 = 0.2;
pub(super) const SAFETY: f64 = 0.9;

/// The log of the smallest error the controller remembers (1e-4): a step
/// of nearly no error grows by at most the controller's own factor.
pub(super) const LN_ERR_FLOOR: f64 = -9.210_340_371_976_182;

/// The step controller of every lane at once, branch-free: whether each
/// running lane accepts (all bits set) and its next step in `h`, from the
/// squared error sums `err2` (over [`STATES`]) and `bad` (NaN for a
/// non-finite new state). PI control for a method of order `q`, `err^(-0.7/q) prev^(0.4/q)` with the
/// safety factor, clamped to [`SHRINK`], [`GROW`]; a lane that lands keeps
/// its proposed step; a rejected one shrinks (at least to `SHRINK` for a
/// non-finite state).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn control<const W: usize>(
    q: f64,
    h: &mut [f64; W],
    ln_err_prev: &mut [f64; W],
    hs: &[f64; W],
    land: &[f64; W],
    running: &[bool; W],
    err2: &[f64; W],
    bad: &[f64; W],
) -> [u64; W] {
    let mut take = [0u64; W];
    for l in 0..W {
        let err = (err2[l] * (1.0 / STATES as f64)).sqrt();
        // NaN-safe: `finite` is false for a NaN or infinite error or state.
        let finite = (err < f64::INFINITY) & (bad[l] == 0.0);
        let ok = running[l] & finite & (err <= 1.0);
        let ln_err = rough_ln(crate::math::max(err, 1e-300));
        let pi = SAFETY * rough_exp((-0.7 / q) * ln_err + (0.4 / q) * ln_err_prev[l]);
        let pi = crate::math::min(crate::math::max(pi, SHRINK), GROW);
        let ratio = if finite {
            if err == 0.0 {
                GROW
            } else {
                pi
            }
        } else {
            SHRINK
        };
        let grown = if land[l].is_nan() { hs[l] * ratio } else { h[l].max(hs[l]) };
        let shrunk = hs[l] * crate::math::min(ratio, 1.0);
        h[l] = if running[l] {
            if ok {
                grown
            } else {
                shrunk
            }
        } else {
            h[l]
        };
        ln_err_prev[l] = if ok { crate::math::max(ln_err, LN_ERR_FLOOR) } else { ln_err_prev[l] };
        take[l] = if ok { u64::MAX } else { 0 };
    }
    take
}

/// `ln x` to about 1e-8 absolute for a positive, normal, finite `x`,
/// branch-free, for the step controller (see [`rough_exp`]): `x = 2^e m`,
/// `m ∈ [1, 2)`, `ln m = 2 atanh u`, `u = (m - 1)/(m + 1) ≤ ⅓`, by its
/// series to `u¹³` (the first omitted term is below 1e-8 at `u = ⅓`).
#[inline(always)]
fn rough_ln(x: f64) -> f64 {
    const TWO52: f64 = 4_503_599_627_370_496.0;
    let bits = x.to_bits();
    // The biased exponent as a float: the bits of 2^52 + e_biased.
    let e = f64::from_bits((bits >> 52) | TWO52.to_bits()) - (TWO52 + 1023.0);
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 1f64.to_bits());
    let u = (m - 1.0) / (m + 1.0);
    let u2 = u * u;
    let p = (1.0 / 13.0f64).mul_add(u2, 1.0 / 11.0).mul_add(u2, 1.0 / 9.0).mul_add(u2, 1.0 / 7.0);
    let p = p.mul_add(u2, 1.0 / 5.0).mul_add(u2, 1.0 / 3.0).mul_add(u2, 1.0);
    e.mul_add(std::f64::consts::LN_2, 2.0 * u * p)
}

/// `e^y` to about 1e-7 relative for `|y| ≤ 700`, branch-free: the step
/// controller's ratio needs no more (it is clamped to [0.2, 5] and
/// multiplied by a safety factor), and it must be cheap for every lane and
/// attempt. `y log₂e = n + f`, `|f| ≤ ½`, `2^f` by its Taylor series to
/// `f⁷`, `2^n` in the exponent bits.
#[inline(always)]
fn rough_exp(y: f64) -> f64 {
    let z = crate::math::min(crate::math::max(y * std::f64::consts::LOG2_E, -1000.0), 1000.0);
    let n = z.round_ties_even();
    let f = (z - n) * std::f64::consts::LN_2;
    let mut p: f64 = 1.0 / 5040.0;
    for c in [1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p.mul_add(f, c);
    }
    // 2^n from the bits of 2^52 + n + 1023, whose low 11 bits are n + 1023
    // (in [23, 2023]): a shift, where `n as i64` has no AVX2 instruction.
    p * f64::from_bits((n + (1023.0 + 4_503_599_627_370_496.0)).to_bits() << 52)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_floor_is_the_log_of_1e_4() {
        assert!((LN_ERR_FLOOR - 1e-4f64.ln()).abs() < 1e-15);
    }

    #[test]
    fn the_rough_logarithm_is_within_2e_7() {
        for i in -3000..=3000 {
            let x = 10f64.powf(i as f64 * 0.1);
            assert!((rough_ln(x) - x.ln()).abs() < 2e-7, "{x}: {} against {}", rough_ln(x), x.ln());
        }
    }

    #[test]
    fn the_rough_exponential_is_within_1e_7() {
        for i in -300..=300 {
            let y = i as f64 * 0.05;
            assert!((rough_exp(y) / y.exp() - 1.0).abs() < 1e-7, "{y}");
        }
    }
}
