//! A batch's state in lanes: the state vectors, the stage buffers' type, the
//! per-stage side outputs, and which lanes still run ([`LaneMask`]).

use super::super::rk4::rk4_combine;
use super::super::system::{GAP_LIMITS, STATES};
use crate::math::lanes::Blend;

/// The state of `W` lanes: row `i` holds state element `i` of every lane
/// (docs/model.md §9: body, observer, law state).
pub(super) type State<const W: usize> = [[f64; W]; STATES];

/// A value on a 64-byte boundary. A batch's arrays are rows of `W` lanes,
/// 32 bytes at 4 lanes and 64 at 8: on such a boundary no vector load of a
/// row straddles two cache lines (which costs a second load). Every array
/// the step reads (the `*Lanes` structs, [`super::params::Params`], the
/// tones, the state buffers) is aligned so: with only the alignment of
/// `f64`, where an array lands would differ per thread and binary, and so
/// would its speed (`benches/README.md`).
#[derive(Clone, Copy)]
#[repr(align(64))]
pub(super) struct Aligned<T>(pub T);

/// Per-lane side outputs of a stage: the gap `h` (m), the tip's air-bearing,
/// short-range and contact force (N) and the applied voltage (V).
#[derive(Clone, Copy)]
#[repr(align(64))]
pub(super) struct AuxSoa<const W: usize> {
    pub h: [f64; W],
    pub f_tip: [f64; W],
    pub v: [f64; W],
}

impl<const W: usize> AuxSoa<W> {
    pub fn zeroed() -> Self {
        AuxSoa { h: [0.0; W], f_tip: [0.0; W], v: [0.0; W] }
    }
}

/// Which lanes of state `x` with side outputs `aux` (of that state) are
/// sound: a finite state with the gap in [`GAP_LIMITS`]; a lane that is
/// not stops as diverged (docs/model.md §9). A state is finite where
/// `Σ_i x_i · 0` is zero (a NaN or infinity makes it NaN): that sum runs
/// over the rows in order with the lanes innermost, each row one vector
/// (the state's column of one lane, or an `is_finite` per element, was
/// vectorised across the rows by gathers at x86-64-v4).
#[inline(always)]
pub(super) fn sound_lanes<const W: usize>(x: &State<W>, aux: &AuxSoa<W>) -> [bool; W] {
    let mut bad = [0.0; W];
    for row in x {
        for l in 0..W {
            bad[l] += row[l] * 0.0;
        }
    }
    let mut ok = [false; W];
    for l in 0..W {
        let h = aux.h[l];
        ok[l] = (bad[l] == 0.0) & (h >= GAP_LIMITS.0) & (h <= GAP_LIMITS.1);
    }
    ok
}

/// Which lanes still run. A lane stops (is frozen, keeping its state and
/// statistics) when its state leaves the finite gap range; it is then
/// written with its status, not dropped (a failed run is data).
pub(super) struct LaneMask<const W: usize> {
    /// Lanes that run; padding lanes (beyond the batch's runs) never do.
    pub active: [bool; W],
    /// `active` as a bit mask for every state element, refreshed when a lane
    /// stops: the masked update is then one flat loop of bit blends.
    pub on: Aligned<[[u64; W]; STATES]>,
    /// Every lane active (the common case): the update stores without masks.
    pub all_on: bool,
    /// When each stopped lane stopped (s), NaN while it runs.
    pub stopped_at: [f64; W],
}

impl<const W: usize> LaneMask<W> {
    /// The first `n` lanes running.
    #[inline(always)]
    pub fn first(n: usize) -> Self {
        let active = std::array::from_fn(|l| l < n);
        LaneMask { active, on: Aligned(on_mask(&active)), all_on: n == W, stopped_at: [f64::NAN; W] }
    }

    /// Stop the running lanes that are not `sound` at time `t` (s); whether
    /// any lane still runs.
    #[inline(always)]
    pub fn stop_unless(&mut self, sound: impl Fn(usize) -> bool, t: f64) -> bool {
        let mut any = false;
        let mut stopped = false;
        let mut stops = [false; W];
        for l in 0..W {
            let ok = sound(l);
            stops[l] = self.active[l] & !ok;
            stopped |= stops[l];
            self.active[l] &= ok;
            any |= self.active[l];
        }
        if stopped {
            // Rare: a branch rather than a select, which would be a masked store.
            for l in 0..W {
                if stops[l] {
                    self.stopped_at[l] = t;
                }
            }
            self.on = Aligned(on_mask(&self.active));
            self.all_on = false;
        }
        any
    }

    /// The bit mask of lane `l` (all ones = running).
    #[inline(always)]
    pub fn bits(&self, l: usize) -> u64 {
        self.on.0[0][l]
    }
}

/// `active` spread over the state rows as bit masks (all ones = active,
/// zero = frozen).
fn on_mask<const W: usize>(active: &[bool; W]) -> [[u64; W]; STATES] {
    [std::array::from_fn(|l| if active[l] { u64::MAX } else { 0 }); STATES]
}

/// The RK4 update `x += dt/6 (k0 + 2 k1 + 2 k2 + k3)` (`dt_6` = dt/6); with
/// `MASKED`, only on the elements whose mask `on` is all ones (the others
/// keep `x`). One flat loop over the state: written as loops over rows and
/// lanes, LLVM vectorised across rows with interleaving shuffles. The mask is
/// applied with bit operations ([`Blend`]) and the whole state stored: as a
/// select, LLVM makes the update a masked store (`vmaskmovpd`), which AMD's
/// cores run in microcode.
#[inline(always)]
pub(super) fn rk4_update<const W: usize, const MASKED: bool>(
    x: &mut State<W>,
    k: [&State<W>; 4],
    dt_6: f64,
    on: &[[u64; W]; STATES],
) {
    let (k0, k1, k2, k3) = (k[0].as_flattened(), k[1].as_flattened(), k[2].as_flattened(), k[3].as_flattened());
    for ((j, x), on) in x.as_flattened_mut().iter_mut().enumerate().zip(on.as_flattened()) {
        let next = rk4_combine(*x, dt_6, k0[j], k1[j], k2[j], k3[j]);
        *x = if MASKED { f64::blend(next, *x, *on) } else { next };
    }
}

/// `out = x + c k`, lane by lane, as a multiply-add.
#[inline(always)]
pub(super) fn axpy<const W: usize>(x: &State<W>, c: f64, k: &State<W>, out: &mut State<W>) {
    for i in 0..STATES {
        for l in 0..W {
            out[i][l] = c.mul_add(k[i][l], x[i][l]);
        }
    }
}
