//! The machine's FP64 FMA peak, measured the same way and in the same session
//! as the kernel: 16 independent chains of fused multiply-adds on full vector
//! registers, on 1 and 2 threads. Throughput is in flops (2 per FMA per lane).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, SamplingMode, Throughput};

const ITERS: usize = 2_000_000;
const CHAINS: usize = 16;

/// FMAs on 512-bit registers: `ITERS × CHAINS × 8` fused multiply-adds.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fma_avx512(seed: f64) -> f64 {
    use std::arch::x86_64::*;
    let b = _mm512_set1_pd(0.999_999_9);
    let c = _mm512_set1_pd(1e-9);
    let mut acc = [_mm512_set1_pd(seed); CHAINS];
    for _ in 0..ITERS {
        for a in acc.iter_mut() {
            *a = _mm512_fmadd_pd(*a, b, c);
        }
    }
    let mut s = _mm512_setzero_pd();
    for a in acc {
        s = _mm512_add_pd(s, a);
    }
    _mm512_reduce_add_pd(s)
}

/// The same on 256-bit registers, for machines with FMA but without AVX-512:
/// `4 ITERS × CHAINS / 2` four-lane FMAs, the same flops as the 512-bit loop
/// (8 chains: 16 would not fit AVX2's 16 registers and would spill).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,fma")]
fn fma_avx2(seed: f64) -> f64 {
    use std::arch::x86_64::*;
    let b = _mm256_set1_pd(0.999_999_9);
    let c = _mm256_set1_pd(1e-9);
    let mut acc = [_mm256_set1_pd(seed); CHAINS / 2];
    for _ in 0..4 * ITERS {
        for a in acc.iter_mut() {
            *a = _mm256_fmadd_pd(*a, b, c);
        }
    }
    let mut s = _mm256_setzero_pd();
    for a in acc {
        s = _mm256_add_pd(s, a);
    }
    let mut lanes = [0.0; 4];
    // SAFETY: `lanes` is four f64s, the width of one unaligned 256-bit store.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), s) };
    lanes.iter().sum()
}

/// The same with portable code, for machines without FMA (slow: `mul_add`
/// is then a libm call; the figure is not a peak).
fn fma_portable(seed: f64) -> f64 {
    let mut acc = [[seed; 8]; CHAINS];
    for _ in 0..ITERS {
        for a in acc.iter_mut() {
            for x in a.iter_mut() {
                *x = x.mul_add(0.999_999_9, 1e-9);
            }
        }
    }
    acc.iter().flatten().sum()
}

fn fma(seed: f64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F (checked just above), the only
        // requirement of `fma_avx512`.
        debug_assert!(std::arch::is_x86_feature_detected!("avx512f"));
        return unsafe { fma_avx512(seed) };
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX and FMA (checked just above), the only
        // requirements of `fma_avx2`.
        debug_assert!(std::arch::is_x86_feature_detected!("fma"));
        return unsafe { fma_avx2(seed) };
    }
    fma_portable(seed)
}

fn peak(c: &mut Criterion) {
    let mut g = c.benchmark_group("peak");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(5));
    let flops = (ITERS * CHAINS * 8 * 2) as u64;
    g.throughput(Throughput::Elements(flops));
    g.bench_function("fma_f64/1t", |b| b.iter(|| fma(black_box(1.0))));
    g.throughput(Throughput::Elements(2 * flops));
    g.bench_function("fma_f64/2t", |b| b.iter(|| rayon::join(|| fma(black_box(1.0)), || fma(black_box(2.0)))));
    g.finish();
}

criterion_group!(benches, peak);
criterion_main!(benches);
