//! The kernel level as a type: [`Baseline`], [`V3`] or [`V4`] (a token that
//! exists only on a CPU with the level, as pulp's `V3`), and the one
//! dispatch into code compiled for it. This module holds the kernel's only
//! `unsafe`: calls into `#[target_feature]` copies, each sound because the
//! token proves the CPU has the features.

use super::adaptive::{self, Method};
use super::params::Params;
use super::state::{AuxSoa, State};
use super::{kernel, Lane};
use crate::integrate::embedded::Tolerances;
use crate::integrate::isa::Isa;
use crate::integrate::system::Numerics;
use crate::integrate::trace::StepObserver;
use crate::math::lanes::Lanes;
use crate::model::plant::DiskInput;
use crate::stats::RunStats;

/// A kernel level: the step loop and the right-hand side compiled for its
/// CPU features.
pub(super) trait Level: Copy {
    /// The level this type stands for.
    const ISA: Isa;

    /// [`kernel`] compiled for the level.
    fn kernel<const W: usize, O: StepObserver>(
        self,
        lanes: &mut [Lane<'_>],
        num: &Numerics,
        observer: &mut O,
    ) -> Vec<RunStats>;

    /// [`adaptive::kernel`] with method `M` compiled for the level, apart
    /// from the fixed-step driver (one function holding both moved the
    /// fixed-step loop's inlining: 4 % more instructions).
    #[allow(clippy::too_many_arguments)]
    fn adaptive<const W: usize, O: StepObserver, M: Method<W>>(
        self,
        lanes: &[Lane<'_>],
        picks: &[usize],
        num: &Numerics,
        tol: &Tolerances,
        observer: &mut O,
    ) -> Vec<RunStats>;

    /// The level's non-inlined copy of [`Params::rhs_body`].
    #[allow(clippy::too_many_arguments)]
    fn rhs<const W: usize, const L: u8, const CLOSED: bool, const TERMS: bool>(
        self,
        par: &Params<W>,
        x: &State<W>,
        d: &<DiskInput as Lanes>::Soa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    );
}

/// Run `lanes` at level `isa`.
///
/// # Panics
/// If this CPU lacks `isa` ([`Isa::supported`]).
pub(super) fn dispatch<const W: usize, O: StepObserver>(
    isa: Isa,
    lanes: &mut [Lane<'_>],
    num: &Numerics,
    observer: &mut O,
) -> Vec<RunStats> {
    let lacks = || -> ! { panic!("this CPU cannot run the {isa} kernel") };
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::V4 => V4::new().unwrap_or_else(|| lacks()).kernel::<W, O>(lanes, num, observer),
        #[cfg(target_arch = "x86_64")]
        Isa::V3 => V3::new().unwrap_or_else(|| lacks()).kernel::<W, O>(lanes, num, observer),
        _ => Baseline::new().unwrap_or_else(|| lacks()).kernel::<W, O>(lanes, num, observer),
    }
}

/// The level type `$t` standing for `$isa`, its step loop `$kernel` and its
/// one non-inlined right-hand side `$rhs`, compiled with the CPU features
/// `$features`. A level with features is a token made only by `new`, on a
/// CPU that has them, so calling its `#[target_feature]` copies is sound
/// (the `unsafe` below); the baseline has neither.
macro_rules! level {
    (@call safe, $e:expr) => {
        $e
    };
    (@call unsafe, $e:expr) => {
        // SAFETY: the token `self` exists only where the CPU has every
        // feature of the level (`new`); debug-asserted.
        unsafe { $e }
    };
    ($(#[$doc:meta])* $t:ident, $isa:expr, $kernel:ident, $adaptive:ident, $rhs:ident, $mode:ident $(, $features:literal)?) => {
        $(#[$doc])*
        #[derive(Clone, Copy)]
        pub(super) struct $t(());

        impl $t {
            /// The token, if this CPU has the level.
            pub(super) fn new() -> Option<Self> {
                $isa.supported().then_some($t(()))
            }
        }

        $(#[target_feature(enable = $features)])?
        fn $kernel<const W: usize, O: StepObserver>(
            lv: $t,
            lanes: &mut [Lane<'_>],
            num: &Numerics,
            observer: &mut O,
        ) -> Vec<RunStats> {
            kernel::<W, O, $t>(lv, lanes, num, observer)
        }

        $(#[target_feature(enable = $features)])?
        fn $adaptive<const W: usize, O: StepObserver, M: Method<W>>(
            lv: $t,
            lanes: &[Lane<'_>],
            picks: &[usize],
            num: &Numerics,
            tol: &Tolerances,
            observer: &mut O,
        ) -> Vec<RunStats> {
            adaptive::kernel::<W, O, $t, M>(lv, lanes, picks, num, tol, observer)
        }

        $(#[target_feature(enable = $features)])?
        #[inline(never)]
        fn $rhs<const W: usize, const L: u8, const CLOSED: bool, const TERMS: bool>(
            par: &Params<W>,
            x: &State<W>,
            d: &<DiskInput as Lanes>::Soa<W>,
            w: &[f64; W],
            out: &mut State<W>,
            aux: &mut AuxSoa<W>,
        ) {
            par.rhs_body::<L, CLOSED, TERMS>(x, d, w, out, aux)
        }

        impl Level for $t {
            const ISA: Isa = $isa;

            fn kernel<const W: usize, O: StepObserver>(
                self,
                lanes: &mut [Lane<'_>],
                num: &Numerics,
                observer: &mut O,
            ) -> Vec<RunStats> {
                debug_assert!($isa.supported());
                level!(@call $mode, $kernel::<W, O>(self, lanes, num, observer))
            }

            fn adaptive<const W: usize, O: StepObserver, M: Method<W>>(
                self,
                lanes: &[Lane<'_>],
                picks: &[usize],
                num: &Numerics,
                tol: &Tolerances,
                observer: &mut O,
            ) -> Vec<RunStats> {
                debug_assert!($isa.supported());
                level!(@call $mode, $adaptive::<W, O, M>(self, lanes, picks, num, tol, observer))
            }

            #[inline(always)]
            fn rhs<const W: usize, const L: u8, const CLOSED: bool, const TERMS: bool>(
                self,
                par: &Params<W>,
                x: &State<W>,
                d: &<DiskInput as Lanes>::Soa<W>,
                w: &[f64; W],
                out: &mut State<W>,
                aux: &mut AuxSoa<W>,
            ) {
                debug_assert!($isa.supported());
                level!(@call $mode, $rhs::<W, L, CLOSED, TERMS>(par, x, d, w, out, aux))
            }
        }
    };
}

level!(
    /// The build target's baseline (x86-64: SSE2).
    Baseline,
    Isa::Baseline,
    kernel_baseline,
    adaptive_baseline,
    rhs_baseline,
    safe
);
#[cfg(target_arch = "x86_64")]
level!(
    /// x86-64-v3: AVX2 and FMA.
    V3,
    Isa::V3,
    kernel_v3,
    adaptive_v3,
    rhs_v3,
    unsafe,
    "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c"
);
#[cfg(target_arch = "x86_64")]
level!(
    /// x86-64-v4: v3 and AVX-512.
    V4,
    Isa::V4,
    kernel_v4,
    adaptive_v4,
    rhs_v4,
    unsafe,
    "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c,avx512f,avx512bw,avx512cd,avx512dq,avx512vl"
);
