//! Branch-free elementary functions that the compiler can vectorise across
//! lanes (libm's `ln` is an opaque call that stops vectorisation), and the
//! lanes' structure-of-arrays layout ([`lanes`]).

pub mod lanes;

/// `max(a, b)` as one `vmaxpd`: `a` if `a > b`, else `b` (so a NaN `a` gives
/// `b`, like [`f64::max`]; a NaN `b` is propagated, which callers avoid by
/// passing the constant bound second). `f64::max` lowers to a compare, a blend
/// and the max, because it must also ignore a NaN `b`.
#[inline(always)]
pub fn max(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `min(a, b)` as one `vminpd`: `a` if `a < b`, else `b` (see [`max`]).
#[inline(always)]
pub fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Natural logarithm of a positive, normal, finite `x`, branch-free, to within
/// 2 ulp of `f64::ln` (tested). For other inputs the result is unspecified
/// (finite garbage for 0 and subnormals, NaN-free): callers select it away.
///
/// `x = 2^e m` with `m ∈ [√½, √2)`; `ln m = 2 atanh(u)`, `u = (m-1)/(m+1)`,
/// `|u| ≤ 0.1716`, by its series to `u²³` (truncation < 1e-19).
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    LnCoefficients::DEFAULT.ln(x)
}

/// The constants of [`ln`] as data. Where the lane kernel evaluates the log
/// for a vector of lanes it reads them from per-lane copies
/// (`AirBearingModel::ln`): from memory, each is an operand of the
/// instruction that uses it, where as a literal LLVM (AVX2) broadcasts it
/// into a register first, one extra instruction per constant and use. The
/// values and the operations are those of [`ln`], so the results are equal
/// bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LnCoefficients {
    /// `1/(2i + 3)` for i = 0: the series of `atanh(u)/u` in `u²`.
    pub c0: f64,
    /// `1/(2i + 3)` for i = 1.
    pub c1: f64,
    /// `1/(2i + 3)` for i = 2.
    pub c2: f64,
    /// `1/(2i + 3)` for i = 3.
    pub c3: f64,
    /// `1/(2i + 3)` for i = 4.
    pub c4: f64,
    /// `1/(2i + 3)` for i = 5.
    pub c5: f64,
    /// `1/(2i + 3)` for i = 6.
    pub c6: f64,
    /// `1/(2i + 3)` for i = 7.
    pub c7: f64,
    /// `1/(2i + 3)` for i = 8.
    pub c8: f64,
    /// `1/(2i + 3)` for i = 9.
    pub c9: f64,
    /// `1/(2i + 3)` for i = 10.
    pub c10: f64,
    /// √2, the mantissa's upper bound.
    pub sqrt2: f64,
    /// 2^52 + 1023: the biased exponent `b`, put in a mantissa under the
    /// exponent of 2^52, reads as 2^52 + b; less this, it is `e` exactly,
    /// with no integer-to-float conversion (AVX2 has none for 64-bit integers).
    pub exp_offset: f64,
    /// ln 2 split in two, `e ln 2` without rounding of the large part: the
    /// high part (exact in `e · ln2_hi` for |e| < 2^11).
    pub ln2_hi: f64,
    /// The low part, ln 2 - `ln2_hi`.
    pub ln2_lo: f64,
    /// 1.
    pub one: f64,
    /// ½.
    pub half: f64,
    /// The exponent field after a shift by 52 (`0x7ff`).
    pub exp_mask: u64,
    /// The exponent bits of 2^52 (`0x4330…`).
    pub exp_2p52: u64,
    /// The mantissa field (`0x000f…f`).
    pub mantissa_mask: u64,
}

crate::lanes!(LnCoefficients => LnLanes {
    c0: f64, c1: f64, c2: f64, c3: f64, c4: f64, c5: f64, c6: f64, c7: f64, c8: f64, c9: f64, c10: f64,
    sqrt2: f64, exp_offset: f64, ln2_hi: f64, ln2_lo: f64, one: f64, half: f64,
    exp_mask: u64, exp_2p52: u64, mantissa_mask: u64,
});

impl LnCoefficients {
    /// The coefficients of [`ln`].
    pub const DEFAULT: LnCoefficients = LnCoefficients {
        c0: 1.0 / 3.0,
        c1: 1.0 / 5.0,
        c2: 1.0 / 7.0,
        c3: 1.0 / 9.0,
        c4: 1.0 / 11.0,
        c5: 1.0 / 13.0,
        c6: 1.0 / 15.0,
        c7: 1.0 / 17.0,
        c8: 1.0 / 19.0,
        c9: 1.0 / 21.0,
        c10: 1.0 / 23.0,
        sqrt2: std::f64::consts::SQRT_2,
        exp_offset: 4_503_599_627_371_519.0,
        ln2_hi: 6.931_471_803_691_238e-1,
        ln2_lo: 1.908_214_929_270_587_7e-10,
        one: 1.0,
        half: 0.5,
        exp_mask: 0x7ff,
        exp_2p52: 0x4330_0000_0000_0000,
        mantissa_mask: 0x000f_ffff_ffff_ffff,
    };

    /// [`ln`] with these coefficients.
    #[inline(always)]
    pub fn ln(&self, x: f64) -> f64 {
        let k = self;
        let bits = x.to_bits();
        let biased = f64::from_bits(((bits >> 52) & k.exp_mask) | k.exp_2p52);
        let m = f64::from_bits((bits & k.mantissa_mask) | k.one.to_bits());
        let big = m > k.sqrt2;
        let m = if big { k.half * m } else { m };
        let e = (biased - k.exp_offset) + if big { k.one } else { 0.0 };
        let u = (m - k.one) / (m + k.one);
        let s = u * u;
        // 2 atanh(u) = 2u (1 + s/3 + s²/5 + …)
        // p(s) = Σ_{i=0..10} s^i / (2i + 3) by Estrin's scheme: the terms pair up
        // independently, so the dependency chain is 4 FMAs deep instead of 10.
        let s2 = s * s;
        let s4 = s2 * s2;
        let s8 = s4 * s4;
        let p01 = k.c1.mul_add(s, k.c0);
        let p23 = k.c3.mul_add(s, k.c2);
        let p45 = k.c5.mul_add(s, k.c4);
        let p67 = k.c7.mul_add(s, k.c6);
        let p89 = k.c9.mul_add(s, k.c8);
        let p0_3 = p23.mul_add(s2, p01);
        let p4_7 = p67.mul_add(s2, p45);
        let p8_10 = k.c10.mul_add(s2, p89);
        let p: f64 = p8_10.mul_add(s8, p4_7.mul_add(s4, p0_3));
        let two_u = 2.0 * u;
        let lnm = two_u.mul_add(s * p, two_u);
        e.mul_add(k.ln2_hi, e.mul_add(k.ln2_lo, lnm))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The constants as data are those the log was written with.
    #[test]
    fn the_coefficients_are_the_series() {
        let k = LnCoefficients::DEFAULT;
        let c = [k.c0, k.c1, k.c2, k.c3, k.c4, k.c5, k.c6, k.c7, k.c8, k.c9, k.c10];
        for (i, ci) in c.into_iter().enumerate() {
            assert_eq!(ci, 1.0 / (2 * i + 3) as f64, "c{i}");
        }
        assert_eq!(k.ln2_hi + k.ln2_lo, std::f64::consts::LN_2);
        assert_eq!(k.exp_offset, 2f64.powi(52) + 1023.0);
        assert_eq!(f64::from_bits(k.exp_2p52), 2f64.powi(52));
        assert_eq!((k.exp_mask, k.mantissa_mask), (0x7ff, (1 << 52) - 1));
        assert_eq!(k.ln(8.0), 3.0 * k.ln2_hi + 3.0 * k.ln2_lo);
    }

    #[test]
    fn ln_is_within_2_ulp_of_std() {
        let mut x = 1e-12f64;
        let mut worst = 0.0f64;
        while x < 1e12 {
            let r2 = std::f64::consts::SQRT_2;
            for f in [1.0, 1.0000001, r2 * (1.0 - 1e-9), r2 * (1.0 + 1e-9), 1.5, 1.999999] {
                let v = x * f;
                let want = v.ln();
                let got = ln(v);
                let ulp = want.abs().max(1e-300) * f64::EPSILON;
                let err = (got - want).abs() / ulp;
                worst = worst.max(if want == 0.0 { (got - want).abs() / f64::EPSILON } else { err });
            }
            x *= 1.37;
        }
        assert!(worst <= 2.0, "worst error {worst} ulp");
        assert_eq!(ln(1.0), 0.0);
        assert!((ln(2.35) - 2.35f64.ln()).abs() < 1e-15);
    }
}
