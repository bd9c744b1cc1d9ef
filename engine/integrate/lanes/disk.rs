//! The disk under a batch's pads (docs/model.md §7): tones by phasor rotation, bumps
//! only while a pad is within their reach. Writes the heights and rates of
//! [`DiskSoa`] each half step; the kernel's one departure from the oracle's
//! `sin_cos` (see the module above).

use crate::disk::{Bump, DiskProfile, PadGeometry};
use crate::math::lanes::Lanes;
use crate::model::plant::DiskInput;

/// Half steps between exact re-evaluations of the disk phasors.
pub const RENORM_HALF_STEPS: u64 = 1024;

/// The disk inputs of `W` lanes: what the pads see, each lane at its own
/// time (heights m, rates m/s).
pub(super) type DiskSoa<const W: usize> = <DiskInput as Lanes>::Soa<W>;

/// One tone of every lane of a batch (zero amplitude where a lane has fewer
/// tones), stored together so that a half step reads each tone's data once.
#[derive(Clone, Copy)]
#[repr(align(64))]
struct ToneLanes<const W: usize> {
    /// Phasor `P = e^{iθ}` of the phase at the mass centre.
    p_cos: [f64; W],
    p_sin: [f64; W],
    /// Rotation by `k V dt/2` per half step.
    rot_c: [f64; W],
    rot_s: [f64; W],
    /// Phase advance per half step `k V dt/2` and phase at t = 0 `φ`, for the exact re-evaluation.
    omega_half: [f64; W],
    phase0: [f64; W],
    /// What each pad sees of the tone.
    pads: PadFactors<W>,
}

/// One tone's factors per pad and lane: height `A e^{iks}` and rate
/// `A k V e^{iks}`, so that a pad at `s` sees `Im(P · A e^{iks})` and its rate
/// `Re(P · A k V e^{iks})` for the phasor `P` at the mass centre.
#[derive(Clone, Copy)]
pub(super) struct PadFactors<const W: usize> {
    pub h_re: [[f64; W]; 3],
    pub h_im: [[f64; W]; 3],
    pub r_re: [[f64; W]; 3],
    pub r_im: [[f64; W]; 3],
}

impl<const W: usize> PadFactors<W> {
    pub(super) const ZERO: Self =
        PadFactors { h_re: [[0.0; W]; 3], h_im: [[0.0; W]; 3], r_re: [[0.0; W]; 3], r_im: [[0.0; W]; 3] };

    /// Lane `l` without the tone.
    pub(super) fn clear(&mut self, l: usize) {
        for p in 0..3 {
            self.h_re[p][l] = 0.0;
            self.h_im[p][l] = 0.0;
            self.r_re[p][l] = 0.0;
            self.r_im[p][l] = 0.0;
        }
    }

    /// Lane `l`'s factors of `tone` under `pads`.
    pub(super) fn set(&mut self, l: usize, tone: &crate::disk::Tone, pads: &PadGeometry) {
        let (k, v) = (tone.wavenumber, pads.velocity);
        for (p, s) in pad_offsets(pads).into_iter().enumerate() {
            let (s, c) = (k * s).sin_cos();
            self.h_re[p][l] = tone.amplitude * c;
            self.h_im[p][l] = tone.amplitude * s;
            self.r_re[p][l] = tone.amplitude * k * v * c;
            self.r_im[p][l] = tone.amplitude * k * v * s;
        }
    }
}

impl<const W: usize> ToneLanes<W> {
    /// Add this tone's heights and rates under the three pads to `z` and `r`.
    #[inline(always)]
    fn project(&self, z: &mut [[f64; W]; 3], r: &mut [[f64; W]; 3]) {
        for p in 0..3 {
            for l in 0..W {
                let (c, s) = (self.p_cos[l], self.p_sin[l]);
                let f = &self.pads;
                z[p][l] = s.mul_add(f.h_re[p][l], c.mul_add(f.h_im[p][l], z[p][l]));
                r[p][l] = c.mul_add(f.r_re[p][l], (-s).mul_add(f.r_im[p][l], r[p][l]));
            }
        }
    }
}

/// Phasor-rotation disk for a batch. Each tone keeps one phasor `P = e^{iθ}`
/// of its phase at the mass centre, `θ = k V t + φ`, rotated by `e^{i k V dt/2}`
/// per half step; a pad at `s` sees `A sin(θ + k s) = Im(P · A e^{iks})` and the
/// rate `A k V cos(θ + k s) = Re(P · A k V e^{iks})`, with the complex factors
/// fixed per pad. Tones are padded with zero amplitude to the batch's largest
/// count. Bumps are evaluated only while a pad is within their reach.
pub(super) struct DiskLanes<const W: usize> {
    tones: Vec<ToneLanes<W>>,
    half_steps: u64,
    /// `None` when no lane of the batch has a bump.
    bumps: Option<Box<BumpLanes<W>>>,
}

impl<const W: usize> DiskLanes<W> {
    /// The disks and pad geometries of a batch's lanes, for steps of `dt` (s).
    pub(super) fn new(surfaces: [(&DiskProfile, &PadGeometry); W], dt: f64) -> Self {
        let tones = surfaces.iter().map(|(disk, _)| disk.tones.len()).max().unwrap_or(0);
        let zero = ToneLanes {
            p_cos: [0.0; W],
            p_sin: [0.0; W],
            rot_c: [0.0; W],
            rot_s: [0.0; W],
            omega_half: [0.0; W],
            phase0: [0.0; W],
            pads: PadFactors::ZERO,
        };
        let mut d = DiskLanes { tones: vec![zero; tones], half_steps: 0, bumps: BumpLanes::new(&surfaces, dt) };
        for (l, (disk, pads)) in surfaces.iter().enumerate() {
            let v = pads.velocity;
            for (j, t) in disk.tones.iter().enumerate() {
                let tl = &mut d.tones[j];
                let w = t.wavenumber * v * 0.5 * dt;
                tl.omega_half[l] = w;
                tl.phase0[l] = t.phase;
                let (s, c) = w.sin_cos();
                tl.rot_c[l] = c;
                tl.rot_s[l] = s;
                tl.pads.set(l, t, pads);
            }
        }
        d.exact();
        d
    }

    /// Phasors from `sin_cos` at the current half step.
    fn exact(&mut self) {
        let n = self.half_steps as f64;
        for t in &mut self.tones {
            for l in 0..W {
                let (s, c) = (t.omega_half[l] * n + t.phase0[l]).sin_cos();
                t.p_cos[l] = c;
                t.p_sin[l] = s;
            }
        }
    }

    /// Advance half a step and write the pad heights and rates to `out`: each
    /// tone is rotated and projected in one pass over its data.
    #[inline(always)]
    pub(super) fn advance(&mut self, out: &mut DiskSoa<W>) {
        self.half_steps += 1;
        if self.half_steps.is_multiple_of(RENORM_HALF_STEPS) {
            self.exact();
            self.sample(out);
            return;
        }
        let mut z = [[0.0; W]; 3];
        let mut r = [[0.0; W]; 3];
        for t in &mut self.tones {
            for l in 0..W {
                let (c, s) = (t.p_cos[l], t.p_sin[l]);
                t.p_cos[l] = c.mul_add(t.rot_c[l], -(s * t.rot_s[l]));
                t.p_sin[l] = s.mul_add(t.rot_c[l], c * t.rot_s[l]);
            }
            t.project(&mut z, &mut r);
        }
        self.finish(z, r, out);
    }

    /// Heights and rates under the pads now.
    #[inline(always)]
    pub(super) fn sample(&mut self, out: &mut DiskSoa<W>) {
        let mut z = [[0.0; W]; 3];
        let mut r = [[0.0; W]; 3];
        for t in &self.tones {
            t.project(&mut z, &mut r);
        }
        self.finish(z, r, out);
    }

    /// Add the bumps near the pads to the tone sums `z`, `r` and write `out`.
    #[inline(always)]
    fn finish(&mut self, mut z: [[f64; W]; 3], mut r: [[f64; W]; 3], out: &mut DiskSoa<W>) {
        if let Some(bumps) = &mut self.bumps {
            bumps.add(self.half_steps, &mut z, &mut r);
        }
        write_pads(&z, &r, out);
    }
}

/// Heights `z` (m) and rates `r` (m/s) of the three pads (leading,
/// trailing, tip) into `out`.
#[inline(always)]
pub(super) fn write_pads<const W: usize>(z: &[[f64; W]; 3], r: &[[f64; W]; 3], out: &mut DiskSoa<W>) {
    out.z_l = z[0];
    out.v_l = r[0];
    out.z_t = z[1];
    out.v_t = r[1];
    out.z_tip = z[2];
    out.v_tip = r[2];
}

/// Pad offsets `s` from the mass centre (m): leading `+d_l`, trailing `-d_t`,
/// pole tip `-l` (docs/model.md §1).
pub(super) fn pad_offsets(pads: &PadGeometry) -> [f64; 3] {
    [pads.d_l, -pads.d_t, -pads.l]
}

/// A lane's bumps in the order its windows walk them: by where their reach
/// begins.
pub(super) fn by_reach_start(bumps: &[Bump]) -> Vec<Bump> {
    let mut sorted = bumps.to_vec();
    sorted.sort_by(|x, y| x.reach_start().total_cmp(&y.reach_start()));
    sorted
}

/// The bumps of a batch, as seen by its pads. Per pad and lane, a window
/// `[first, next)` of the lane's bumps (sorted by where their reach starts)
/// holds those that may be non-zero; only the occupied windows are evaluated,
/// and the windows are checked only from the half step at which one of them
/// may change.
struct BumpLanes<const W: usize> {
    bumps: Vec<Vec<Bump>>,
    window: [[(usize, usize); W]; 3],
    /// Per pad and lane: where the next bump's reach begins and the first
    /// bump's ends (∞ when there is none).
    enter: [[f64; W]; 3],
    leave: [[f64; W]; 3],
    /// The (pad, lane) pairs whose window is non-empty (capacity `3 W`, set
    /// in [`Self::new`]: refilling it does not allocate).
    occupied: Vec<(usize, usize)>,
    /// The first half step at which a window may change: before it every pad
    /// is short of its `enter` and `leave` (see [`Self::first_change`]).
    next_check: u64,
    /// Pad offsets `s` (m) and velocity (m/s) per lane.
    pad_s: [[f64; W]; 3],
    velocity: [f64; W],
    dt: f64,
}

impl<const W: usize> BumpLanes<W> {
    /// The batch's bumps; `None` when no lane has one.
    fn new(surfaces: &[(&DiskProfile, &PadGeometry); W], dt: f64) -> Option<Box<Self>> {
        if surfaces.iter().all(|(disk, _)| disk.bumps.is_empty()) {
            return None;
        }
        let mut b = Box::new(BumpLanes {
            bumps: Vec::with_capacity(W),
            window: [[(0, 0); W]; 3],
            // -∞: the first half step refreshes every window.
            enter: [[f64::NEG_INFINITY; W]; 3],
            leave: [[f64::INFINITY; W]; 3],
            occupied: Vec::with_capacity(3 * W),
            next_check: 0,
            pad_s: [[0.0; W]; 3],
            velocity: [0.0; W],
            dt,
        });
        for (l, (disk, pads)) in surfaces.iter().enumerate() {
            b.velocity[l] = pads.velocity;
            for (p, s) in pad_offsets(pads).into_iter().enumerate() {
                b.pad_s[p][l] = s;
            }
            b.bumps.push(by_reach_start(&disk.bumps));
        }
        Some(b)
    }

    /// Where pad `p` of lane `l` is on the track at time `t` (m).
    #[inline(always)]
    fn pad_at(&self, p: usize, l: usize, t: f64) -> f64 {
        self.velocity[l] * t + self.pad_s[p][l]
    }

    /// Add the heights and rates of the bumps near the pads at half step
    /// `half_steps` to `z` and `r` (m, m/s).
    #[inline(always)]
    fn add(&mut self, half_steps: u64, z: &mut [[f64; W]; 3], r: &mut [[f64; W]; 3]) {
        let t = half_steps as f64 * 0.5 * self.dt;
        // A window changes when a pad reaches the next bump's reach or
        // leaves the first one's; no pad can before `next_check`.
        if half_steps >= self.next_check {
            let xi: [[f64; W]; 3] = std::array::from_fn(|p| std::array::from_fn(|l| self.pad_at(p, l, t)));
            let mut changed = false;
            for p in 0..3 {
                for l in 0..W {
                    changed |= (xi[p][l] >= self.enter[p][l]) | (xi[p][l] > self.leave[p][l]);
                }
            }
            if changed {
                self.update_windows(half_steps, &xi);
            }
        }
        for &(p, l) in &self.occupied {
            let xi = self.pad_at(p, l, t);
            let (first, next) = self.window[p][l];
            for b in &self.bumps[l][first..next] {
                let (h, dh) = b.eval(xi);
                z[p][l] += h;
                r[p][l] += self.velocity[l] * dh;
            }
        }
    }

    /// Move each pad's window `[first, next)` to the bumps whose reach covers
    /// `xi`, refresh the positions where the windows change next, and the half
    /// step from which they may.
    fn update_windows(&mut self, now: u64, xi: &[[f64; W]; 3]) {
        self.occupied.clear();
        for l in 0..W {
            let bumps = &self.bumps[l];
            for p in 0..3 {
                let x = xi[p][l];
                let (first, next) = &mut self.window[p][l];
                while *next < bumps.len() && bumps[*next].reach_start() <= x {
                    *next += 1;
                }
                while *first < *next && bumps[*first].reach_end() < x {
                    *first += 1;
                }
                self.enter[p][l] = bumps.get(*next).map_or(f64::INFINITY, Bump::reach_start);
                self.leave[p][l] = if *first < *next { bumps[*first].reach_end() } else { f64::INFINITY };
                if *first < *next {
                    self.occupied.push((p, l));
                }
            }
        }
        self.next_check = self.first_change(now);
    }

    /// The first half step after `now` at which some pad may reach its
    /// `enter` or pass its `leave`. The estimate from the pad's speed is
    /// checked with the exact position of [`Self::pad_at`], which does not
    /// decrease with the half step (each rounding is monotone), so every
    /// half step before the one returned has no change; when the check fails
    /// (or the pad does not move forward), the next half step.
    fn first_change(&self, now: u64) -> u64 {
        let mut first = u64::MAX;
        for p in 0..3 {
            for l in 0..W {
                let target = self.enter[p][l].min(self.leave[p][l]);
                if target == f64::INFINITY {
                    continue;
                }
                let per_half_step = self.velocity[l] * 0.5 * self.dt;
                // Two half steps short of the estimate, for its rounding.
                let estimate = ((target - self.pad_s[p][l]) / per_half_step).floor() - 2.0;
                let n = estimate as u64;
                let ahead = per_half_step > 0.0 && estimate > now as f64 && estimate < u64::MAX as f64;
                let quiet = ahead && {
                    let xi = self.pad_at(p, l, n as f64 * 0.5 * self.dt);
                    xi < self.enter[p][l] && xi <= self.leave[p][l]
                };
                first = first.min(if quiet { n + 1 } else { now + 1 });
            }
        }
        first
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::lanes::Lanes;

    /// Lanes of bumps only (no tones): dense, of several widths, some
    /// overlapping, with pads at different speeds, so that windows open,
    /// overlap and close at many half steps, some within one half step of
    /// each other.
    fn bumpy(lane: usize) -> (DiskProfile, PadGeometry) {
        let pads = PadGeometry { d_l: 0.5e-3, d_t: 0.45e-3, l: 0.6e-3, velocity: 10.0 + 1.7 * lane as f64 };
        let bumps = (0..40)
            .map(|i| {
                let i = i as f64;
                let centre = -0.7e-3 + 0.031e-3 * i * (1.0 + 0.1 * lane as f64);
                Bump { centre, height: 1e-9 * (1.0 + 0.05 * i), sigma: 1e-6 * (2.0 + (i * 0.7).sin().abs() * 5.0) }
            })
            .collect();
        (DiskProfile { tones: Vec::new(), bumps }, pads)
    }

    /// What a pad at `xi` sees: every bump, in the order the lanes sort them
    /// (a bump out of reach adds zeros).
    fn direct(disk: &DiskProfile, velocity: f64, xi: f64) -> (f64, f64) {
        let (mut z, mut r) = (0.0, 0.0);
        for b in &by_reach_start(&disk.bumps) {
            let (h, dh) = b.eval(xi);
            z += h;
            r += velocity * dh;
        }
        (z, r)
    }

    #[test]
    fn the_bump_windows_miss_no_bump() {
        const W: usize = 4;
        let dt = 1e-8;
        let surfaces: [(DiskProfile, PadGeometry); W] = std::array::from_fn(bumpy);
        let mut lanes = DiskLanes::<W>::new(std::array::from_fn(|l| (&surfaces[l].0, &surfaces[l].1)), dt);
        let mut out: DiskSoa<W> = crate::model::plant::DiskInput::zeroed();
        lanes.sample(&mut out);
        let (mut checks, mut nonzero) = (0u64, 0usize);
        for _ in 0..40_000 {
            let n = lanes.half_steps;
            let bumps = lanes.bumps.as_ref().expect("bumps");
            checks += (n >= bumps.next_check) as u64;
            for (l, (disk, pads)) in surfaces.iter().enumerate() {
                let t = n as f64 * 0.5 * dt;
                let got = [(out.z_l[l], out.v_l[l]), (out.z_t[l], out.v_t[l]), (out.z_tip[l], out.v_tip[l])];
                for (p, &(z, r)) in got.iter().enumerate() {
                    let want = direct(disk, pads.velocity, bumps.pad_at(p, l, t));
                    assert_eq!((z, r), want, "half step {n}, lane {l}, pad {p}");
                    nonzero += (z != 0.0) as usize;
                }
            }
            lanes.advance(&mut out);
        }
        // The test means something: bumps were seen, and the windows were
        // checked on only a part of the half steps.
        assert!(nonzero > 10_000, "{nonzero}");
        assert!(checks > 100 && checks < 20_000, "{checks}");
    }

    /// The tones' arrays start on cache lines (see `Aligned` in the module
    /// above), in their `Vec` too.
    #[test]
    fn the_tones_are_on_cache_lines() {
        assert_eq!(std::mem::align_of::<ToneLanes<4>>(), 64);
        assert_eq!(std::mem::align_of::<ToneLanes<8>>(), 64);
        let (mut disk, pads) = bumpy(0);
        disk.tones = vec![crate::disk::Tone { amplitude: 1e-9, wavenumber: 3e4, phase: 0.1 }; 3];
        let lanes = DiskLanes::<4>::new([(&disk, &pads); 4], 1e-8);
        assert_eq!(lanes.tones.len(), 3);
        assert_eq!(lanes.tones.as_ptr() as usize % 64, 0);
    }
}
