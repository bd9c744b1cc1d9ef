//! The standard normal distribution: tail, CDF and quantile, for the
//! isoprobabilistic transform of `[vary]` inputs and for the estimators.
//! The quantile is Wichura's AS 241 (`PPND16`, *Applied Statistics* 37
//! (1988) 477–484), relative error about 1e-16; the tails come from
//! `libm::erfc`, so a small probability keeps its digits.

/// `P(Z > x)` of a standard normal `Z`.
pub fn tail(x: f64) -> f64 {
    0.5 * libm::erfc(x / std::f64::consts::SQRT_2)
}

/// `Φ(x) = P(Z ≤ x)`.
pub fn cdf(x: f64) -> f64 {
    tail(-x)
}

/// `Φ⁻¹(p)` for `p` in `(0, 1)` (±∞ at 0 and 1, NaN outside).
pub fn quantile(p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    let poly = |c: &[f64], r: f64| c.iter().rev().fold(0.0f64, |acc, &k| acc.mul_add(r, k));
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q * poly(&A, r) / poly(&B, r);
    }
    let r = (-(if q < 0.0 { p } else { 1.0 - p }).ln()).sqrt();
    let v = if r <= 5.0 { poly(&C, r - 1.6) / poly(&D, r - 1.6) } else { poly(&E, r - 5.0) / poly(&F, r - 5.0) };
    if q < 0.0 {
        -v
    } else {
        v
    }
}

const A: [f64; 8] = [
    3.387_132_872_796_366_6,
    1.331_416_678_917_843_8e2,
    1.971_590_950_306_551_4e3,
    1.373_169_376_550_946e4,
    4.592_195_393_154_987e4,
    6.726_577_092_700_87e4,
    3.343_057_558_358_813e4,
    2.509_080_928_730_122_7e3,
];
const B: [f64; 8] = [
    1.0,
    4.231_333_070_160_091e1,
    6.871_870_074_920_579e2,
    5.394_196_021_424_751e3,
    2.121_379_430_158_659_7e4,
    3.930_789_580_009_271e4,
    2.872_908_573_572_194_3e4,
    5.226_495_278_852_854e3,
];
const C: [f64; 8] = [
    1.423_437_110_749_683_5,
    4.630_337_846_156_545,
    5.769_497_221_460_691,
    3.647_848_324_763_204_5,
    1.270_458_252_452_368_4,
    2.417_807_251_774_506e-1,
    2.272_384_498_926_918_4e-2,
    7.745_450_142_783_414e-4,
];
const D: [f64; 8] = [
    1.0,
    2.053_191_626_637_759,
    1.676_384_830_183_803_8,
    6.897_673_349_851e-1,
    1.481_039_764_274_800_8e-1,
    1.519_866_656_361_645_7e-2,
    5.475_938_084_995_345e-4,
    1.050_750_071_644_416_8e-9,
];
const E: [f64; 8] = [
    6.657_904_643_501_103,
    5.463_784_911_164_114,
    1.784_826_539_917_291_3,
    2.965_605_718_285_048_7e-1,
    2.653_218_952_657_612_4e-2,
    1.242_660_947_388_078_4e-3,
    2.711_555_568_743_487_6e-5,
    2.010_334_399_292_288_1e-7,
];
const F: [f64; 8] = [
    1.0,
    5.998_322_065_558_879e-1,
    1.369_298_809_227_358e-1,
    1.487_536_129_085_061_5e-2,
    7.868_691_311_456_133e-4,
    1.846_318_317_510_054_8e-5,
    1.421_511_758_316_446e-7,
    2.044_263_103_389_939_7e-15,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_inverts_the_cdf_into_the_far_tails() {
        for i in -380..=380 {
            let x = i as f64 * 0.02;
            let back = if x <= 0.0 { quantile(cdf(x)) } else { -quantile(tail(x)) };
            assert!((back - x).abs() <= 1e-12 * x.abs().max(1.0), "{x}: {back}");
        }
        // Known values.
        assert!((quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-15);
        assert!((quantile(1e-6) + 4.753_424_308_822_899).abs() < 1e-12);
        assert_eq!(quantile(0.5), 0.0);
        assert!(quantile(0.0).is_infinite() && quantile(1.5).is_nan());
    }

    #[test]
    fn tails_keep_their_digits() {
        assert!((tail(5.0) / 2.866_515_718_791_939e-7 - 1.0).abs() < 1e-12);
        assert!((cdf(-4.753_424_308_822_899) / 1e-6 - 1.0).abs() < 1e-12);
    }
}
