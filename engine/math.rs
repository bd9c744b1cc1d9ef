//! Branch-free elementary functions that the compiler can vectorise across
//! lanes (libm's `ln` is an opaque call that stops vectorisation).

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
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const SQRT2: f64 = std::f64::consts::SQRT_2;
    // 2^52 + 1023: the biased exponent `b`, put in a mantissa under the
    // exponent of 2^52, reads as 2^52 + b; less this, it is `e` exactly, with
    // no integer-to-float conversion (AVX2 has none for 64-bit integers).
    const EXP_OFFSET: f64 = 4_503_599_627_371_519.0;
    let bits = x.to_bits();
    let biased = f64::from_bits(((bits >> 52) & 0x7ff) | 0x4330_0000_0000_0000);
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let big = m > SQRT2;
    let m = if big { 0.5 * m } else { m };
    let e = (biased - EXP_OFFSET) + if big { 1.0 } else { 0.0 };
    let u = (m - 1.0) / (m + 1.0);
    let s = u * u;
    // 2 atanh(u) = 2u (1 + s/3 + s²/5 + …)
    // p(s) = Σ_{i=0..10} s^i / (2i + 3) by Estrin's scheme: the terms pair up
    // independently, so the dependency chain is 4 FMAs deep instead of 10.
    let c = |i: i32| 1.0 / (2 * i + 3) as f64;
    let s2 = s * s;
    let s4 = s2 * s2;
    let s8 = s4 * s4;
    let p01 = c(1).mul_add(s, c(0));
    let p23 = c(3).mul_add(s, c(2));
    let p45 = c(5).mul_add(s, c(4));
    let p67 = c(7).mul_add(s, c(6));
    let p89 = c(9).mul_add(s, c(8));
    let p0_3 = p23.mul_add(s2, p01);
    let p4_7 = p67.mul_add(s2, p45);
    let p8_10 = c(10).mul_add(s2, p89);
    let p: f64 = p8_10.mul_add(s8, p4_7.mul_add(s4, p0_3));
    let two_u = 2.0 * u;
    let lnm = two_u.mul_add(s * p, two_u);
    e.mul_add(LN2_HI, e.mul_add(LN2_LO, lnm))
}

#[cfg(test)]
mod tests {
    use super::*;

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
