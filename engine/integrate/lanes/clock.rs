//! The disk under a batch's pads when every lane keeps its own time, as the
//! adaptive kernel's lanes do (docs/model.md §7, §9).
//!
//! The tones are evaluated exactly once per attempt, at the step's end:
//! each keeps the phasor `P = e^{iθ}` of its phase at the lane's step start,
//! rotated by `e^{i k V h}` with the sine and cosine of the small angle from
//! their Taylor series (branch-free, vectorised over lanes; the step is
//! bounded so that the angle stays below [`MAX_ANGLE`]). Heights, rates and
//! accelerations at both ends of the step give the stages inside it by
//! quintic Hermite interpolation: its error is below `(kVh)⁶ / 46080` of a
//! tone's amplitude (4e-12 at the fastest shipped tone and a typical step),
//! where evaluating every tone at every stage would cost five times as
//! much. An accepted step makes its end the next start; every
//! [`EXACT_EVERY`] of a lane's attempts its phasors are evaluated anew
//! with `sin_cos`.
//! Bumps are evaluated exactly at the step's end too (height, rate and
//! acceleration, per lane, while a pad is within their reach of the step's
//! span) and interpolated with the tones: the step is bounded to σ/8 of
//! travel, where the interpolation's error is below 2e-9 of the bump's
//! height (`15 (σ/8)⁶ / (46080 σ⁶)`).

use super::disk::DiskSoa;
use super::disk::{write_pads, PadFactors};
use super::level::Level;
use super::sum::weighted_sum;
use crate::disk::{Bump, DiskProfile, PadGeometry};

/// The largest tone angle per step (rad): it bounds the step, so that the
/// Taylor series below are within 3e-13 and the interpolation
/// inside a step to 5e-9 of a tone's amplitude; the fastest tone has at
/// least 25 steps per period.
pub(super) const MAX_ANGLE: f64 = 0.25;

/// Attempts between exact evaluations of the phasors.
pub(super) const EXACT_EVERY: u64 = 512;

/// Steps per bump width σ at least while a bump is within reach of a pad.
pub(super) const STEPS_PER_SIGMA: f64 = 8.0;

/// `(cos θ, sin θ)` for `|θ| ≤ MAX_ANGLE` from their Taylor series to the
/// 8th and 9th power: the first omitted terms are below 2.6e-13 at
/// `MAX_ANGLE` and below 3e-17 at 0.1 rad; a phasor
/// rotated by it is evaluated anew every [`EXACT_EVERY`] attempts, so that
/// a tone's height is within 1.3e-10 of its amplitude.
#[inline(always)]
pub(super) fn small_sin_cos(theta: f64) -> (f64, f64) {
    let x2 = theta * theta;
    // Horner from the highest term: cos = Σ (-1)^n x^{2n}/(2n)!, sin = x Σ (-1)^n x^{2n}/(2n+1)!.
    let c = (1.0f64 / 40_320.0).mul_add(x2, -1.0 / 720.0);
    let c = c.mul_add(x2, 1.0 / 24.0);
    let c = c.mul_add(x2, -0.5);
    let c = c.mul_add(x2, 1.0);
    let s = (1.0f64 / 362_880.0).mul_add(x2, -1.0 / 5_040.0);
    let s = s.mul_add(x2, 1.0 / 120.0);
    let s = s.mul_add(x2, -1.0 / 6.0);
    let s = s.mul_add(x2, 1.0);
    (c, s * theta)
}

/// The tones' heights, rates and accelerations under the three pads of
/// every lane at one instant (m, m/s, m/s²).
#[derive(Clone, Copy)]
#[repr(align(64))]
struct PadState<const W: usize> {
    z: [[f64; W]; 3],
    v: [[f64; W]; 3],
    a: [[f64; W]; 3],
}

impl<const W: usize> PadState<W> {
    const ZERO: Self = PadState { z: [[0.0; W]; 3], v: [[0.0; W]; 3], a: [[0.0; W]; 3] };
}

/// The Hermite data of one step: the values `(p₀, h p₀', h² p₀'', h² p₁'',
/// h p₁', p₁)` of every pad and lane, and `1 / h` (1/s), computed once per
/// attempt for the stages inside it.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct Span<const W: usize> {
    vals: [[[f64; W]; 3]; 6],
    inv_h: [f64; W],
}

impl<const W: usize> Span<W> {
    const ZERO: Self = Span { vals: [[[0.0; W]; 3]; 6], inv_h: [0.0; W] };

    #[inline(always)]
    fn new(a: &PadState<W>, b: &PadState<W>, h: &[f64; W]) -> Self {
        let mut s = Self::ZERO;
        for l in 0..W {
            s.inv_h[l] = 1.0 / h[l];
        }
        for p in 0..3 {
            for l in 0..W {
                let (hl, h2) = (h[l], h[l] * h[l]);
                s.vals[0][p][l] = a.z[p][l];
                s.vals[1][p][l] = hl * a.v[p][l];
                s.vals[2][p][l] = h2 * a.a[p][l];
                s.vals[3][p][l] = h2 * b.a[p][l];
                s.vals[4][p][l] = hl * b.v[p][l];
                s.vals[5][p][l] = b.z[p][l];
            }
        }
        s
    }
}

/// The quintic Hermite basis at one `τ` and its derivative.
pub(super) type Basis = ([f64; 6], [f64; 6]);

/// The quintic Hermite basis at `τ` and its derivative, for the values
/// `(p₀, h p₀', h² p₀'', h² p₁'', h p₁', p₁)` in that order.
pub(super) fn hermite(tau: f64) -> Basis {
    // Products, not `powi`: LLVM leaves `powi`'s order of multiplications
    // open, so that a copy of the kernel compiled elsewhere (another crate,
    // another inlining) could fold it to other roundings, and its rows with them.
    let t2 = tau * tau;
    let t3 = t2 * tau;
    let t4 = t3 * tau;
    let t5 = t4 * tau;
    let w = [
        1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5,
        tau - 6.0 * t3 + 8.0 * t4 - 3.0 * t5,
        0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5,
        0.5 * t3 - t4 + 0.5 * t5,
        -4.0 * t3 + 7.0 * t4 - 3.0 * t5,
        10.0 * t3 - 15.0 * t4 + 6.0 * t5,
    ];
    let dw = [
        -30.0 * t2 + 60.0 * t3 - 30.0 * t4,
        1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4,
        tau - 4.5 * t2 + 6.0 * t3 - 2.5 * t4,
        1.5 * t2 - 4.0 * t3 + 2.5 * t4,
        -12.0 * t2 + 28.0 * t3 - 15.0 * t4,
        30.0 * t2 - 60.0 * t3 + 30.0 * t4,
    ];
    (w, dw)
}

/// One tone of every lane (zero amplitude where a lane has fewer tones).
#[derive(Clone, Copy)]
#[repr(align(64))]
struct ToneClock<const W: usize> {
    /// The phasor at the lane's step start (slot `cur` of the clock) and at
    /// the last step end evaluated (slot `1 - cur`).
    cos: [[f64; W]; 2],
    sin: [[f64; W]; 2],
    /// Phase rate `k V` (rad/s), its square negated (the acceleration per
    /// height), and the phase at t = 0.
    omega: [f64; W],
    minus_omega2: [f64; W],
    phase0: [f64; W],
    /// What each pad sees of the tone (as the fixed-step disk).
    pads: PadFactors<W>,
}

/// The disk of a batch whose lanes keep their own times.
pub(super) struct DiskClock<const W: usize> {
    tones: Vec<ToneClock<W>>,
    /// The tones at the lanes' step starts (slot `cur`) and at the last step
    /// ends evaluated (slot `1 - cur`): accepting a step flips `cur`.
    pads: [PadState<W>; 2],
    cur: usize,
    /// The step of the last [`Self::at_end`] as Hermite data.
    span: Span<W>,
    bumps: Option<Box<BumpClock<W>>>,
    /// The longest step each lane's tones allow (s): `MAX_ANGLE / max k V`.
    pub tone_step: [f64; W],
    /// The longest step of any lane (s).
    h_cap: f64,
}

impl<const W: usize> DiskClock<W> {
    /// A batch's disk for runs of up to `tones` tones, with bumps if
    /// `bumps`, and steps of at most `h_cap` (s); no lane is set yet
    /// ([`Self::set_lane`]).
    pub(super) fn new(tones: usize, bumps: bool, h_cap: f64) -> Self {
        let zero = ToneClock {
            cos: [[1.0; W]; 2],
            sin: [[0.0; W]; 2],
            omega: [0.0; W],
            minus_omega2: [0.0; W],
            phase0: [0.0; W],
            pads: PadFactors::ZERO,
        };
        DiskClock {
            tones: vec![zero; tones],
            pads: [PadState::ZERO; 2],
            cur: 0,
            span: Span::ZERO,
            bumps: bumps.then(|| BumpClock::new(h_cap)),
            tone_step: [h_cap; W],
            h_cap,
        }
    }

    /// Lane `l` runs over `disk` under `pads` from its time 0; `t` are the
    /// lanes' times (s, `t[l] = 0`). Its phasors and start follow from
    /// [`Self::exact`] with the lane due. The disk must have at most the
    /// tones [`Self::new`] was given, and no bumps if it was given none.
    pub(super) fn set_lane(&mut self, l: usize, (disk, pads): (&DiskProfile, &PadGeometry), t: &[f64; W]) {
        assert!(disk.tones.len() <= self.tones.len(), "a lane's tones fit the batch");
        let v = pads.velocity;
        self.tone_step[l] = self.h_cap;
        for (j, tc) in self.tones.iter_mut().enumerate() {
            tc.pads.clear(l);
            tc.omega[l] = 0.0;
            tc.minus_omega2[l] = 0.0;
            tc.phase0[l] = 0.0;
            if let Some(t) = disk.tones.get(j) {
                tc.omega[l] = t.wavenumber * v;
                tc.minus_omega2[l] = -(t.wavenumber * v) * (t.wavenumber * v);
                tc.phase0[l] = t.phase;
                tc.pads.set(l, t, pads);
                self.tone_step[l] = self.tone_step[l].min(MAX_ANGLE / (t.wavenumber * v).abs().max(f64::MIN_POSITIVE));
            }
        }
        match &mut self.bumps {
            Some(b) => b.set_lane(l, disk, pads, t),
            None => assert!(disk.bumps.is_empty(), "a lane's bumps fit the batch"),
        }
    }

    /// Phasors from `sin_cos` at the times `t` (s) of the lanes `due`, and
    /// their step starts' heights, rates and accelerations from them.
    /// Inlined, so that it is compiled at the kernel's level (its series
    /// and projections are multiply-adds).
    #[inline(always)]
    pub(super) fn exact(&mut self, t: &[f64; W], due: &[bool; W]) {
        for tc in &mut self.tones {
            for l in 0..W {
                if due[l] {
                    let (s, c) = tc.omega[l].mul_add(t[l], tc.phase0[l]).sin_cos();
                    tc.cos[self.cur][l] = c;
                    tc.sin[self.cur][l] = s;
                }
            }
        }
        let mut at = PadState::ZERO;
        rotate::<W, false>(&mut self.tones, self.cur, &[0.0; W], &mut at);
        if let Some(b) = &self.bumps {
            b.add(t, &[0.0; W], &mut at);
        }
        for p in 0..3 {
            for l in 0..W {
                if due[l] {
                    let start = &mut self.pads[self.cur];
                    start.z[p][l] = at.z[p][l];
                    start.v[p][l] = at.v[p][l];
                    start.a[p][l] = at.a[p][l];
                }
            }
        }
    }

    /// The disk under the pads at the lanes' step ends `t + h` into `out`
    /// (the tones exactly, and kept for [`Self::between`] and
    /// [`Self::accept`]).
    #[inline(always)]
    pub(super) fn at_end(&mut self, t: &[f64; W], h: &[f64; W], out: &mut DiskSoa<W>) {
        let [p0, p1] = &mut self.pads;
        let (start, end) = if self.cur == 0 { (&*p0, p1) } else { (&*p1, p0) };
        rotate::<W, true>(&mut self.tones, self.cur, h, end);
        if let Some(b) = &self.bumps {
            b.add(t, h, end);
        }
        self.span = Span::new(start, end, h);
        write_pads(&end.z, &end.v, out);
    }

    /// The disk at `t + τ h`, `0 < τ < 1`, into `out`: the tones
    /// interpolated between the step's start and the end of [`Self::at_end`]
    /// with the basis `(w, dw)` of [`hermite`] at `τ`.
    #[inline(always)]
    pub(super) fn between<Lv: Level>(&self, lv: Lv, basis: &Basis, out: &mut DiskSoa<W>) {
        let (w, dw) = basis;
        let (vals, inv_h) = (&self.span.vals, &self.span.inv_h);
        let terms: [&[[f64; W]; 3]; 6] = [&vals[0], &vals[1], &vals[2], &vals[3], &vals[4], &vals[5]];
        let (mut z, mut r) = ([[0.0; W]; 3], [[0.0; W]; 3]);
        weighted_sum(lv, &[[0.0; W]; 3], terms, &w.map(|c| [c; W]), [true; 6], &mut z);
        weighted_sum(lv, &[[0.0; W]; 3], terms, &dw.map(|c| [c; W]), [true; 6], &mut r);
        for rp in &mut r {
            for l in 0..W {
                rp[l] *= inv_h[l];
            }
        }
        write_pads(&z, &r, out);
    }

    /// The disk at the step starts `t` into `out`.
    pub(super) fn at_start(&self, out: &mut DiskSoa<W>) {
        let start = &self.pads[self.cur];
        write_pads(&start.z, &start.v, out);
    }

    /// Move the lanes with `take[l]` (all bits set) to their step's end
    /// ([`Self::at_end`]): phasors and the step start's tones.
    #[inline(always)]
    pub(super) fn accept(&mut self, take: &[u64; W]) {
        use crate::math::lanes::Blend;
        let (c, n) = (self.cur, 1 - self.cur);
        self.cur = n;
        if take.iter().all(|&m| m != 0) {
            // Every lane accepted (the common case): the ends become the starts.
            return;
        }
        // The lanes that rejected keep their starts, copied to the new slot.
        for tc in &mut self.tones {
            let (old_c, old_s) = (tc.cos[c], tc.sin[c]);
            for l in 0..W {
                tc.cos[n][l] = f64::blend(tc.cos[n][l], old_c[l], take[l]);
                tc.sin[n][l] = f64::blend(tc.sin[n][l], old_s[l], take[l]);
            }
        }
        let [p0, p1] = &mut self.pads;
        let (a, b) = if c == 0 { (&*p0, p1) } else { (&*p1, p0) };
        for p in 0..3 {
            for l in 0..W {
                b.z[p][l] = f64::blend(b.z[p][l], a.z[p][l], take[l]);
                b.v[p][l] = f64::blend(b.v[p][l], a.v[p][l], take[l]);
                b.a[p][l] = f64::blend(b.a[p][l], a.a[p][l], take[l]);
            }
        }
    }

    /// Move each lane's bump windows to its step start `t` (s) and bound
    /// `h` (s) where a bump is within reach (see [`BumpClock::bound`]).
    #[inline(always)]
    pub(super) fn prepare(&mut self, t: &[f64; W], h: &mut [f64; W]) {
        if let Some(b) = &mut self.bumps {
            b.update(t);
            b.bound(h);
        }
    }
}

/// The tones at `δ` after the lanes' step starts into `out` (heights,
/// rates, accelerations), rotated from the phasors (`δ` within
/// [`MAX_ANGLE`] of every tone), from the phasors in slot `cur`; with
/// `KEEP`, the rotated phasors are kept in the other slot for
/// [`DiskClock::accept`]. One loop over lanes per tone, vectorised.
#[inline(always)]
fn rotate<const W: usize, const KEEP: bool>(
    tones: &mut [ToneClock<W>],
    cur: usize,
    delta: &[f64; W],
    out: &mut PadState<W>,
) {
    // Sums in a local, and the slots as values: the loop then reads one
    // slot and writes the other without an aliasing question, keeps the
    // sums in registers and vectorises.
    let mut acc = PadState::ZERO;
    for tc in tones {
        let (pc, ps) = (tc.cos[cur], tc.sin[cur]);
        let (mut nc, mut ns) = ([0.0; W], [0.0; W]);
        for l in 0..W {
            let (rc, rs) = small_sin_cos(tc.omega[l] * delta[l]);
            let c = pc[l].mul_add(rc, -(ps[l] * rs));
            let s = ps[l].mul_add(rc, pc[l] * rs);
            nc[l] = c;
            ns[l] = s;
            let f = &tc.pads;
            for p in 0..3 {
                let y = s.mul_add(f.h_re[p][l], c * f.h_im[p][l]);
                acc.z[p][l] += y;
                acc.a[p][l] = tc.minus_omega2[l].mul_add(y, acc.a[p][l]);
                acc.v[p][l] = c.mul_add(f.r_re[p][l], (-s).mul_add(f.r_im[p][l], acc.v[p][l]));
            }
        }
        if KEEP {
            tc.cos[1 - cur] = nc;
            tc.sin[1 - cur] = ns;
        }
    }
    *out = acc;
}

/// The bumps of a batch whose lanes keep their own times. Per pad and lane
/// a window `[first, next)` of the lane's bumps (sorted by where their
/// reach starts) holds every bump whose reach meets the pad's path over
/// `[t, t + h_cap]`, `t` the lane's step start; its time only grows, so the
/// windows only move forward. A lane's windows are looked at again only
/// from the time one of them may change (`recheck`).
struct BumpClock<const W: usize> {
    bumps: Vec<Vec<Bump>>,
    window: [[(usize, usize); W]; 3],
    pad_s: [[f64; W]; 3],
    velocity: [f64; W],
    h_cap: f64,
    /// Per lane: the step start from which a window may change (s).
    recheck: [f64; W],
    /// Per lane: the step bound of the bumps in its windows (s; ∞ without).
    bound: [f64; W],
    /// Whether any window of the batch holds a bump.
    occupied: bool,
}

impl<const W: usize> BumpClock<W> {
    fn new(h_cap: f64) -> Box<Self> {
        Box::new(BumpClock {
            bumps: vec![Vec::new(); W],
            window: [[(0, 0); W]; 3],
            pad_s: [[0.0; W]; 3],
            velocity: [0.0; W],
            h_cap,
            recheck: [f64::NEG_INFINITY; W],
            bound: [f64::INFINITY; W],
            occupied: false,
        })
    }

    /// Lane `l` meets the bumps of `disk` under `pads` from its time 0 (`t`
    /// the lanes' times, s).
    fn set_lane(&mut self, l: usize, disk: &DiskProfile, pads: &PadGeometry, t: &[f64; W]) {
        self.velocity[l] = pads.velocity;
        for (p, s) in super::disk::pad_offsets(pads).into_iter().enumerate() {
            self.pad_s[p][l] = s;
            self.window[p][l] = (0, 0);
        }
        self.bumps[l] = super::disk::by_reach_start(&disk.bumps);
        self.recheck[l] = f64::NEG_INFINITY;
        self.bound[l] = f64::INFINITY;
        self.update(t);
    }

    /// Windows for step starts `t`: the lanes due for a look move theirs
    /// ([`Self::move_windows`]; most attempts have none).
    #[inline(always)]
    fn update(&mut self, t: &[f64; W]) {
        if (0..W).fold(false, |due, l| due | (t[l] >= self.recheck[l])) {
            self.move_windows(t);
        }
    }

    /// The lanes due for a look move their windows, and learn when to look
    /// next and what their bumps bound the step to.
    fn move_windows(&mut self, t: &[f64; W]) {
        let mut moved = false;
        for l in 0..W {
            if t[l] < self.recheck[l] {
                continue;
            }
            moved = true;
            let bumps = &self.bumps[l];
            let v = self.velocity[l];
            let (mut recheck, mut bound) = (f64::INFINITY, f64::INFINITY);
            for p in 0..3 {
                let x0 = v * t[l] + self.pad_s[p][l];
                let x1 = v * (t[l] + self.h_cap) + self.pad_s[p][l];
                let (first, next) = &mut self.window[p][l];
                while *next < bumps.len() && bumps[*next].reach_start() <= x1 {
                    *next += 1;
                }
                while *first < *next && bumps[*first].reach_end() < x0 {
                    *first += 1;
                }
                // The window changes once the path's far end reaches the next
                // bump, or its start passes the first one's reach: a little
                // early, for the rounding of the positions.
                if v > 0.0 {
                    if let Some(b) = bumps.get(*next) {
                        recheck = recheck.min((b.reach_start() - self.pad_s[p][l]) / v - self.h_cap);
                    }
                    if *first < *next {
                        recheck = recheck.min((bumps[*first].reach_end() - self.pad_s[p][l]) / v);
                    }
                } else {
                    recheck = f64::NEG_INFINITY;
                }
                for b in &bumps[*first..*next] {
                    bound = bound.min(b.sigma / (STEPS_PER_SIGMA * v.abs().max(f64::MIN_POSITIVE)));
                }
            }
            self.recheck[l] = recheck - 1e-9 * recheck.abs();
            self.bound[l] = bound;
        }
        if moved {
            self.occupied = self.window.iter().flatten().any(|(first, next)| first < next);
        }
    }

    /// `h` at most σ / (8 V) of every bump in a lane's windows, so that a
    /// bump's passage is resolved whatever the error estimate says.
    #[inline(always)]
    fn bound(&self, h: &mut [f64; W]) {
        for l in 0..W {
            h[l] = h[l].min(self.bound[l]);
        }
    }

    /// Add the bumps in the windows at `t + δ` to the heights, rates and
    /// accelerations of `at` (m, m/s, m/s²).
    #[inline(always)]
    fn add(&self, t: &[f64; W], delta: &[f64; W], at: &mut PadState<W>) {
        if !self.occupied {
            return;
        }
        for l in 0..W {
            let v = self.velocity[l];
            for p in 0..3 {
                let (first, next) = self.window[p][l];
                if first == next {
                    continue;
                }
                let xi = v * (t[l] + delta[l]) + self.pad_s[p][l];
                for b in &self.bumps[l][first..next] {
                    let (hb, dh, d2h) = b.eval2(xi);
                    at.z[p][l] += hb;
                    at.v[p][l] += v * dh;
                    at.a[p][l] += v * v * d2h;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_small_angle_series_is_within_its_first_omitted_term() {
        for i in -1000..=1000 {
            let th = MAX_ANGLE * i as f64 / 1000.0;
            let (c, s) = small_sin_cos(th);
            let (s0, c0) = th.sin_cos();
            // θ¹⁰/10! and θ¹¹/11!, with a margin for the rounding.
            let (ec, es) = (th.powi(10) / 3_628_800.0 + 3e-16, th.powi(11).abs() / 39_916_800.0 + 3e-16);
            assert!((c - c0).abs() < ec && (s - s0).abs() < es, "θ = {th}: {c} {s} against {c0} {s0}");
        }
        let (c, _) = small_sin_cos(MAX_ANGLE);
        assert!((c - MAX_ANGLE.cos()).abs() < 3e-13);
    }
}

#[cfg(test)]
mod interpolation {
    use super::super::level::Baseline;
    use super::*;
    use crate::disk::Tone;
    use crate::math::lanes::Lanes;

    /// The disk between the step ends against the disk evaluated exactly,
    /// for a step at the angle bound of the fastest tone.
    #[test]
    fn the_interpolated_disk_is_the_exact_one_to_its_bound() {
        const W: usize = 4;
        let pads = PadGeometry { d_l: 0.5e-3, d_t: 0.45e-3, l: 0.6e-3, velocity: 15.0 };
        let tones: Vec<Tone> = (0..16)
            .map(|i| Tone {
                amplitude: 0.1e-9,
                wavenumber: 2.0 * std::f64::consts::PI / (1e-4 * (1.0 + 0.7 * i as f64)),
                phase: 0.3 * i as f64,
            })
            .collect();
        let disk = DiskProfile { tones, bumps: Vec::new() };
        let mut clock = DiskClock::<W>::new(disk.tones.len(), false, 1e-6);
        for l in 0..W {
            clock.set_lane(l, (&disk, &pads), &[0.0; W]);
        }
        let t = [0.0, 1e-6, 2.5e-5, 3e-4];
        clock.exact(&t, &[true; W]);
        let h: [f64; W] = std::array::from_fn(|l| clock.tone_step[l] * (0.25 + 0.25 * l as f64));
        let mut out: DiskSoa<W> = crate::model::plant::DiskInput::zeroed();
        clock.at_end(&t, &h, &mut out);
        // The interpolation's error bounds at the largest angle of each lane's
        // step (θ = k V h of the fastest tone): θ⁶/46080 of the amplitudes for
        // heights, θ⁵/1920 of the rate amplitudes for rates, with a factor 2.
        let amplitude: f64 = disk.tones.iter().map(|t| t.amplitude).sum();
        let rate: f64 = disk.tones.iter().map(|t| t.amplitude * t.wavenumber * pads.velocity).sum();
        for tau in [0.2, 0.3, 0.8, 8.0 / 9.0] {
            clock.between(Baseline::new().unwrap(), &hermite(tau), &mut out);
            for l in 0..W {
                let theta = MAX_ANGLE * h[l] / clock.tone_step[l];
                let want = disk.input(&pads, t[l] + tau * h[l]);
                let (dz, dv) = ((out.z_tip[l] - want.z_tip).abs(), (out.v_tip[l] - want.v_tip).abs());
                assert!(
                    dz <= 2.0 * theta.powi(6) / 46080.0 * amplitude + 1e-24,
                    "τ {tau}, lane {l}: height off by {dz:e}"
                );
                assert!(dv <= 2.0 * theta.powi(5) / 1920.0 * rate + 1e-18, "τ {tau}, lane {l}: rate off by {dv:e}");
            }
        }
    }
}
