//! The kernel level as a type: [`Baseline`], [`V3`] or [`V4`] (a token that
//! exists only on a CPU with the level, as pulp's `V3`), and the one way into
//! code compiled for it: a [`Job`] (pulp's `WithSimd`) run inside one
//! `#[target_feature]` function per level and job, and a right-hand side
//! ([`Body`]) given one non-inlined copy per level. The level knows no
//! kernel and no problem: the drivers are jobs and the problem is a body.
//! This module holds the kernel's only `unsafe`: calls into the
//! `#[target_feature]` copies, each sound because the token proves the CPU
//! has the features.

use super::disk::DiskSoa;
use super::state::{AuxSoa, State};
use crate::integrate::isa::Isa;

/// Work compiled for a kernel level: [`Job::run`] is inlined into one
/// `#[target_feature]` function of the level's per job type, so a driver
/// generic over [`Level`] is compiled with that level's features (and each
/// driver in a function of its own: one function holding both the
/// fixed-step and the adaptive driver moved the fixed-step loop's inlining,
/// 4 % more instructions).
pub(super) trait Job {
    /// What the job returns.
    type Output;

    /// Do the work at level `lv`. Implementations are `#[inline(always)]`.
    fn run<Lv: Level>(self, lv: Lv) -> Self::Output;
}

/// A right-hand side that each level compiles once, not inlined into the
/// step ([`Level::rhs`]): `dx/dt` of every lane at disk `d` and noise `w`
/// for law choice `L`; `CLOSED` = every lane is closed loop; `TERMS` = the
/// law's optional terms are present.
pub(super) trait Body<const W: usize> {
    /// The body, inlined into the level's copy.
    fn body<const L: u8, const CLOSED: bool, const TERMS: bool>(
        &self,
        x: &State<W>,
        d: &DiskSoa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    );
}

/// A kernel level: a token for code compiled with its CPU features.
pub(super) trait Level: Copy {
    /// The level this type stands for.
    const ISA: Isa;

    /// `job` compiled for the level.
    fn vectorize<J: Job>(self, job: J) -> J::Output;

    /// The level's non-inlined copy of `body`'s [`Body::body`].
    #[allow(clippy::too_many_arguments)]
    fn rhs<const W: usize, const L: u8, const CLOSED: bool, const TERMS: bool, B: Body<W>>(
        self,
        body: &B,
        x: &State<W>,
        d: &DiskSoa<W>,
        w: &[f64; W],
        out: &mut State<W>,
        aux: &mut AuxSoa<W>,
    );
}

/// Run `job` at level `isa`.
///
/// # Panics
/// If this CPU lacks `isa` ([`Isa::supported`]).
pub(super) fn dispatch<J: Job>(isa: Isa, job: J) -> J::Output {
    let lacks = || -> ! { panic!("this CPU cannot run the {isa} kernel") };
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::V4 => V4::new().unwrap_or_else(|| lacks()).vectorize(job),
        #[cfg(target_arch = "x86_64")]
        Isa::V3 => V3::new().unwrap_or_else(|| lacks()).vectorize(job),
        _ => Baseline::new().unwrap_or_else(|| lacks()).vectorize(job),
    }
}

/// The level type `$t` standing for `$isa`, its job entry `$run` and its
/// right-hand side copy `$rhs`, compiled with the CPU features `$features`.
/// A level with features is a token made only by `new`, on a CPU that has
/// them, so calling its `#[target_feature]` copies is sound (the `unsafe`
/// below); the baseline has neither.
macro_rules! level {
    (@call safe, $e:expr) => {
        $e
    };
    (@call unsafe, $e:expr) => {
        // SAFETY: the token `self` exists only where the CPU has every
        // feature of the level (`new`); debug-asserted.
        unsafe { $e }
    };
    ($(#[$doc:meta])* $t:ident, $isa:expr, $run:ident, $rhs:ident, $mode:ident $(, $features:literal)?) => {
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
        fn $run<J: Job>(lv: $t, job: J) -> J::Output {
            job.run(lv)
        }

        $(#[target_feature(enable = $features)])?
        #[inline(never)]
        fn $rhs<const W: usize, const L: u8, const CLOSED: bool, const TERMS: bool, B: Body<W>>(
            body: &B,
            x: &State<W>,
            d: &DiskSoa<W>,
            w: &[f64; W],
            out: &mut State<W>,
            aux: &mut AuxSoa<W>,
        ) {
            body.body::<L, CLOSED, TERMS>(x, d, w, out, aux)
        }

        impl Level for $t {
            const ISA: Isa = $isa;

            fn vectorize<J: Job>(self, job: J) -> J::Output {
                debug_assert!($isa.supported());
                level!(@call $mode, $run::<J>(self, job))
            }

            #[inline(always)]
            fn rhs<const W: usize, const L: u8, const CLOSED: bool, const TERMS: bool, B: Body<W>>(
                self,
                body: &B,
                x: &State<W>,
                d: &DiskSoa<W>,
                w: &[f64; W],
                out: &mut State<W>,
                aux: &mut AuxSoa<W>,
            ) {
                debug_assert!($isa.supported());
                level!(@call $mode, $rhs::<W, L, CLOSED, TERMS, B>(body, x, d, w, out, aux))
            }
        }
    };
}

level!(
    /// The build target's baseline (x86-64: SSE2).
    Baseline,
    Isa::Baseline,
    run_baseline,
    rhs_baseline,
    safe
);
#[cfg(target_arch = "x86_64")]
level!(
    /// x86-64-v3: AVX2 and FMA.
    V3,
    Isa::V3,
    run_v3,
    rhs_v3,
    unsafe,
    "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c"
);
#[cfg(target_arch = "x86_64")]
level!(
    /// x86-64-v4: v3 and AVX-512.
    V4,
    Isa::V4,
    run_v4,
    rhs_v4,
    unsafe,
    "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c,avx512f,avx512bw,avx512cd,avx512dq,avx512vl"
);
