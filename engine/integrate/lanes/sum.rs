//! The kernel's weighted sums of lane rows, `out = start + Σ_j c_j ⊙ t_j`
//! (a Runge–Kutta stage's state, an error estimate, a disk interpolation),
//! written so that every kernel level's compiler vectorises them along the
//! lanes.
//!
//! Row by row, each row's running sum in registers and the term sum
//! innermost: each element's sum runs over the terms in order, one fused
//! multiply-add per term, so the rows of a study do not depend on the
//! level. At x86-64-v4 the compiler vectorised that short row loop across
//! the rows instead (AVX-512 masks its tail), with gathers and scatters
//! (`vgatherqpd`, `vscatterqpd`) that made the AVX-512 kernel 2.3× slower
//! than the AVX2 one (benches/README.md). There the row index passes
//! through [`std::hint::black_box`], which leaves the row loop nothing to
//! vectorise; one whole pass over the rows per term, the other way out,
//! was 10 % slower (three memory accesses per multiply-add instead of one).

use super::level::Level;
use crate::integrate::isa::Isa;

/// `out = start + Σ_{j: on[j]} coef[j] ⊙ terms[j]`, per element (lane
/// `l` of row `i`: `coef[j][l] · terms[j][i][l]`), each element's sum over
/// `j` in order; the terms with `on[j]` false are skipped.
#[inline(always)]
pub(super) fn weighted_sum<Lv: Level, const W: usize, const N: usize, const J: usize>(
    _lv: Lv,
    start: &[[f64; W]; N],
    terms: [&[[f64; W]; N]; J],
    coef: &[[f64; W]; J],
    on: [bool; J],
    out: &mut [[f64; W]; N],
) {
    for i in 0..N {
        // At x86-64-v4 the row index is opaque to the compiler, so that it
        // cannot vectorise the row loop (by gathers) and vectorises each
        // row's lanes instead.
        let i = if Lv::ISA == Isa::V4 { std::hint::black_box(i) } else { i };
        let mut v = start[i];
        for j in 0..J {
            if on[j] {
                for l in 0..W {
                    v[l] = coef[j][l].mul_add(terms[j][i][l], v[l]);
                }
            }
        }
        out[i] = v;
    }
}

/// `h c_j` per lane for each coefficient `c_j`, and whether it is non-zero
/// (the terms a pair's zero coefficients skip).
#[inline(always)]
pub(super) fn scaled<const W: usize, const J: usize>(hs: &[f64; W], c: &[f64]) -> ([[f64; W]; J], [bool; J]) {
    let mut coef = [[0.0; W]; J];
    let mut on = [false; J];
    for j in 0..J {
        on[j] = c[j] != 0.0;
        for l in 0..W {
            coef[j][l] = hs[l] * c[j];
        }
    }
    (coef, on)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::lanes::level::{dispatch, Job};

    /// Both forms, at every level this CPU has, give the same bits.
    struct Sum;

    impl Job for Sum {
        type Output = Vec<u64>;
        #[inline(always)]
        fn run<Lv: Level>(self, lv: Lv) -> Vec<u64> {
            let t: [[[f64; 4]; 5]; 3] = std::array::from_fn(|j| {
                std::array::from_fn(|i| std::array::from_fn(|l| ((j * 31 + i * 7 + l) as f64).sin() * 1e-3))
            });
            let start: [[f64; 4]; 5] = std::array::from_fn(|i| std::array::from_fn(|l| (i + l) as f64 * 0.1));
            let (coef, on) = scaled::<4, 3>(&[1e-8, 2e-8, 3e-9, 5e-8], &[0.3, 0.0, -1.7]);
            let mut out = [[0.0; 4]; 5];
            weighted_sum(lv, &start, [&t[0], &t[1], &t[2]], &coef, on, &mut out);
            out.iter().flatten().map(|v| v.to_bits()).collect()
        }
    }

    #[test]
    fn forms_agree_across_levels() {
        let want: Vec<u64> = {
            let t: [[[f64; 4]; 5]; 3] = std::array::from_fn(|j| {
                std::array::from_fn(|i| std::array::from_fn(|l| ((j * 31 + i * 7 + l) as f64).sin() * 1e-3))
            });
            let hs: [f64; 4] = [1e-8, 2e-8, 3e-9, 5e-8];
            let mut v = Vec::new();
            for i in 0..5 {
                for l in 0..4 {
                    let mut s: f64 = (i + l) as f64 * 0.1;
                    s = (hs[l] * 0.3).mul_add(t[0][i][l], s);
                    s = (hs[l] * -1.7).mul_add(t[2][i][l], s);
                    v.push(s.to_bits());
                }
            }
            v
        };
        for isa in Isa::available() {
            assert_eq!(dispatch(isa, Sum), want, "{isa}");
        }
    }
}
