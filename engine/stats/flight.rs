//! The docs/model.md §10 statistics of a run integrated with adaptive steps:
//! means, rms and fractions as time integrals over the accepted steps (the
//! trapezoid rule), extremes and contact entries at the step ends, and the
//! contact time and first contact with each crossing of the contact height
//! located inside its step ([`crossing`]), and the
//! gap's extremes also at its turning points inside a step
//! ([`hermite_turns`], [`FlightAccumulator::turn`]). With
//! steps of any length the statistics are those of the solution, nearly
//! independent of the step; the fixed-step statistics
//! ([`super::StatsAccumulator`]) are sums over step starts instead.

use super::{RunStats, Sample, Totals};

/// Running time integrals of one run from its first counted instant (the
/// settling time, on which a step ends). FHM in nm, voltages in V, times in s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightAccumulator {
    steps: i64,
    time: f64,
    sum_d: f64,
    sum_d2: f64,
    sum_v: f64,
    sum_v2: f64,
    sum_e2: f64,
    saturated: f64,
    contact_time: f64,
    h_min: f64,
    h_max: f64,
    max_abs_d: f64,
    v_min: f64,
    v_max: f64,
    events: i64,
    max_pen: f64,
    shift_d: f64,
    shift_v: f64,
    first_contact: f64,
    /// The last sample: shifted FHM, shifted voltage, observer error (nm)
    /// and saturated (0 or 1); `started` once there is one.
    last: [f64; 4],
    started: bool,
    /// The penetration (m) at the last sample (in contact where it is
    /// positive), and at the last step end watched.
    last_pen: f64,
    watched_pen: f64,
}

impl Default for FlightAccumulator {
    fn default() -> Self {
        FlightAccumulator {
            steps: 0,
            time: 0.0,
            sum_d: 0.0,
            sum_d2: 0.0,
            sum_v: 0.0,
            sum_v2: 0.0,
            sum_e2: 0.0,
            saturated: 0.0,
            contact_time: 0.0,
            h_min: f64::INFINITY,
            h_max: f64::NEG_INFINITY,
            max_abs_d: 0.0,
            v_min: f64::INFINITY,
            v_max: f64::NEG_INFINITY,
            events: 0,
            max_pen: 0.0,
            shift_d: 0.0,
            shift_v: 0.0,
            first_contact: f64::NAN,
            last: [0.0; 4],
            started: false,
            last_pen: f64::NEG_INFINITY,
            watched_pen: f64::NEG_INFINITY,
        }
    }
}

impl FlightAccumulator {
    /// The solution at the end `t` (s) of a step of `h` (s; every step end
    /// from `t = 0`, where `h = 0`) with penetration `penetration` (m): the
    /// first contact, at the crossing inside the step ([`crossing`]).
    #[inline(always)]
    pub fn watch(&mut self, t: f64, h: f64, penetration: f64) {
        if penetration > 0.0 && self.first_contact.is_nan() {
            self.first_contact = t - h * (1.0 - crossing(self.watched_pen, penetration));
        }
        self.watched_pen = penetration;
    }

    /// The sample `s` at the end of a step of `h` (s) that ends after the
    /// first counted instant; `h` is ignored for the first sample (at that
    /// instant), which opens the integrals. Inlined into the kernel's loop
    /// over its lanes.
    #[inline(always)]
    pub fn add(&mut self, s: &Sample, h: f64) {
        let d = s.fhm * 1e9;
        let contact = s.penetration > 0.0;
        if !self.started {
            self.shift_d = d;
            self.shift_v = s.v;
        }
        let now = [d - self.shift_d, s.v - self.shift_v, s.obs_err * 1e9, s.saturated as u8 as f64];
        if self.started {
            let half = 0.5 * h;
            let [d0, v0, e0, s0] = self.last;
            let [d1, v1, e1, s1] = now;
            self.time += h;
            self.sum_d += half * (d0 + d1);
            self.sum_d2 += half * (d0 * d0 + d1 * d1);
            self.sum_v += half * (v0 + v1);
            self.sum_v2 += half * (v0 * v0 + v1 * v1);
            self.sum_e2 += half * (e0 * e0 + e1 * e1);
            self.saturated += half * (s0 + s1);
            self.contact_time += h * contact_share(self.last_pen, s.penetration);
            self.steps += 1;
        }
        let prev_contact = self.started && self.last_pen > 0.0;
        self.events += (contact && !prev_contact) as i64;
        let h_nm = s.h * 1e9;
        self.h_min = self.h_min.min(h_nm);
        self.h_max = self.h_max.max(h_nm);
        self.max_abs_d = self.max_abs_d.max(d.abs());
        self.v_min = self.v_min.min(s.v);
        self.v_max = self.v_max.max(s.v);
        self.max_pen = self.max_pen.max(if contact { s.penetration * 1e9 } else { 0.0 });
        self.last = now;
        self.last_pen = s.penetration;
        self.started = true;
    }

    /// An extreme of the gap inside a counted step: gap `h` and FHM `fhm`
    /// (m) at an interior turning point of the solution (see
    /// [`hermite_turns`]); it counts in the gap's and the FHM's extremes.
    #[inline]
    pub fn turn(&mut self, h: f64, fhm: f64) {
        if !self.started {
            return;
        }
        let h_nm = h * 1e9;
        self.h_min = self.h_min.min(h_nm);
        self.h_max = self.h_max.max(h_nm);
        self.max_abs_d = self.max_abs_d.max((fhm * 1e9).abs());
    }

    /// Final statistics (see [`super::StatsAccumulator::finish`]); `samples`
    /// counts the accepted steps.
    pub fn finish(&self, fh0_design: f64, closed_loop: bool, diverged_at: Option<f64>) -> RunStats {
        let counted = self.steps + self.started as i64;
        // A run stopped at its first counted instant has one sample and no
        // length: the sample alone, with unit weight.
        let (weight, flat) = if self.time > 0.0 { (self.time, false) } else { (1.0, true) };
        let [d, v, e, s] = self.last;
        let pick = |integral: f64, point: f64| if flat { point } else { integral };
        Totals {
            weight,
            samples: counted,
            sum_d: pick(self.sum_d, d),
            sum_d2: pick(self.sum_d2, d * d),
            sum_v: pick(self.sum_v, v),
            sum_v2: pick(self.sum_v2, v * v),
            sum_e2: pick(self.sum_e2, e * e),
            shift_d: self.shift_d,
            shift_v: self.shift_v,
            h_min: self.h_min,
            h_max: self.h_max,
            max_abs_d: self.max_abs_d,
            v_min: self.v_min,
            v_max: self.v_max,
            saturated: pick(self.saturated, s),
            events: self.events,
            max_pen: self.max_pen,
            contact_time: if flat { 0.0 } else { self.contact_time },
            first_contact: self.first_contact,
            in_contact_at_end: self.last_pen > 0.0,
        }
        .finish(fh0_design, closed_loop, diverged_at)
    }
}

/// Where the penetration, linear over a step from `p0` to `p1` (m), first
/// rises above 0, as a fraction of the step: 0 when it is in contact from
/// the start, 1 when it never is. An entry or exit is then placed to
/// `O(h²)` where the step ends alone place it to `O(h)`.
#[inline(always)]
pub fn crossing(p0: f64, p1: f64) -> f64 {
    if p0 > 0.0 {
        0.0
    } else if p1 > 0.0 && p0 > f64::NEG_INFINITY {
        p0 / (p0 - p1)
    } else {
        1.0
    }
}

/// The share of a step in contact with the penetration linear from `p0` to
/// `p1` (m): 1 or 0 when both ends agree, else up to the crossing of 0.
#[inline(always)]
fn contact_share(p0: f64, p1: f64) -> f64 {
    match (p0 > 0.0, p1 > 0.0) {
        (true, true) => 1.0,
        (false, false) => 0.0,
        (false, true) => p1 / (p1 - p0),
        (true, false) => p0 / (p0 - p1),
    }
}

/// The interior turning points of the cubic Hermite interpolant through
/// `y0`, `y1` with slopes `s0`, `s1` per unit `τ` (the rate times the step)
/// over `τ ∈ (0, 1)`: the values at the zeros of its derivative there, NaN
/// where there is none. The interpolant follows a solution that is smooth
/// within the step to `O(h⁴)`, where the step ends alone miss a peak by
/// `O(h²)`. Inlined, so that the adaptive kernel's copy for each level
/// holds it (it is called per lane and accepted step).
#[inline(always)]
pub fn hermite_turns(y0: f64, y1: f64, s0: f64, s1: f64) -> [f64; 2] {
    let p = |t: f64| {
        let (t2, t3) = (t * t, t * t * t);
        (2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + t) * s0 + (-2.0 * t3 + 3.0 * t2) * y1 + (t3 - t2) * s1
    };
    // p'(τ) = a τ² + b τ + c.
    let dy = y0 - y1;
    let a = 6.0 * dy + 3.0 * (s0 + s1);
    let b = -6.0 * dy - 4.0 * s0 - 2.0 * s1;
    let c = s0;
    // Most steps are monotone: with slopes of one sign at both ends
    // (`p'(0) = s0`, `p'(1) = s1`), p' has a zero inside only if its vertex
    // is inside and of the other sign; else no turn, without the roots.
    if s0 * s1 > 0.0 {
        let tv = -b / (2.0 * a);
        if !(tv > 0.0 && tv < 1.0) || (c - b * b / (4.0 * a)) * c > 0.0 {
            return [f64::NAN; 2];
        }
    }
    let inside = |t: f64| if t > 0.0 && t < 1.0 { p(t) } else { f64::NAN };
    let scale = a.abs().max(b.abs()).max(c.abs());
    if !(scale > 0.0) {
        return [f64::NAN; 2];
    }
    if a.abs() <= 1e-12 * scale {
        return [if b != 0.0 { inside(-c / b) } else { f64::NAN }, f64::NAN];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [f64::NAN; 2];
    }
    // The numerically stable pair of roots.
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    let r1 = q / a;
    let r2 = if q != 0.0 { c / q } else { f64::NAN };
    [inside(r1), inside(r2)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::Status;

    fn sample(h_nm: f64, v: f64) -> Sample {
        Sample {
            fhm: (h_nm - 2.35) * 1e-9,
            h: h_nm * 1e-9,
            penetration: (0.5 - h_nm) * 1e-9,
            v,
            saturated: v > 2.5,
            obs_err: 0.0,
        }
    }

    /// A linear ramp of FHM over unequal steps: the trapezoid rule
    /// integrates it exactly, whatever the steps.
    #[test]
    fn a_ramp_is_integrated_exactly_over_unequal_steps() {
        let mut acc = FlightAccumulator::default();
        let ts = [0.0, 1e-8, 3e-8, 3.5e-8, 8e-8, 1e-7];
        let fhm = |t: f64| 2.35 + 1e7 * t; // 0 to 1 nm over 100 ns
        acc.add(&sample(fhm(0.0), 1.0), 0.0);
        for w in ts.windows(2) {
            acc.add(&sample(fhm(w[1]), 1.0 + 2e7 * w[1]), w[1] - w[0]);
        }
        let s = acc.finish(2.35e-9, true, None);
        assert!((s.fhm_mean_nm - 0.5).abs() < 1e-12, "{}", s.fhm_mean_nm);
        assert!((s.v_mean_v - 2.0).abs() < 1e-12, "{}", s.v_mean_v);
        assert_eq!(s.samples, 6);
        assert_eq!(s.fhm_max_abs_nm, fhm(1e-7) - 2.35);
        // 1 nm is more than 10 % of 2.35 nm.
        assert_eq!(s.status, Status::FhmExceeded);
        // Saturated (v > 2.5) at the last two step ends (80 and 100 ns): the
        // trapezoid counts the last step whole and half of the one before.
        assert!((s.v_saturated_frac - (2e-8 + 0.5 * 4.5e-8) / 1e-7).abs() < 1e-12, "{}", s.v_saturated_frac);
    }

    /// A sine sampled every 0.2 of its period: the step ends miss its peak
    /// by 5 %, the Hermite interpolant (with the exact slopes) by 0.3 %.
    #[test]
    fn the_interpolant_finds_the_peaks_between_step_ends() {
        let w = 2.0 * std::f64::consts::PI;
        let h = 0.2;
        let mut best = f64::NEG_INFINITY;
        let mut at_ends = f64::NEG_INFINITY;
        for i in 0..10 {
            let (t0, t1) = (i as f64 * h + 0.1, (i + 1) as f64 * h + 0.1);
            let (y0, y1) = ((w * t0).sin(), (w * t1).sin());
            at_ends = at_ends.max(y0).max(y1);
            for y in hermite_turns(y0, y1, h * w * (w * t0).cos(), h * w * (w * t1).cos()) {
                if !y.is_nan() {
                    best = best.max(y);
                }
            }
        }
        assert!(at_ends < 0.97, "{at_ends}");
        assert!((best - 1.0).abs() < 5e-3, "{best}");
        // A monotone step has no turn; a parabola's vertex is found exactly.
        assert!(hermite_turns(0.0, 1.0, 1.0, 1.0).iter().all(|y| y.is_nan()));
        let [y, _] = hermite_turns(0.0, 0.0, 1.0, -1.0);
        assert!((y - 0.25).abs() < 1e-15, "{y}");
    }

    #[test]
    fn contact_entries_and_the_first_contact() {
        let mut acc = FlightAccumulator::default();
        acc.add(&sample(2.0, 0.0), 0.0);
        acc.watch(0.0, 0.0, (0.5 - 2.0) * 1e-9);
        for (i, h) in [0.4, 0.45, 1.0, 0.3, 2.0].into_iter().enumerate() {
            acc.watch((i + 1) as f64 * 1e-8, 1e-8, (0.5 - h) * 1e-9);
            acc.add(&sample(h, 0.0), 1e-8);
        }
        let s = acc.finish(2.35e-9, true, None);
        assert_eq!(s.contact_events, 2);
        // The penetration goes -1.5, 0.1, 0.05, -0.5, 0.2, -1.5 (0.1 nm) at
        // the step ends: it crosses 0 at 15/16 of step 1, ...
        assert!((s.first_contact_us - 0.01 * 15.0 / 16.0).abs() < 1e-15, "{}", s.first_contact_us);
        assert!((s.max_penetration_nm - 0.2).abs() < 1e-12);
        // ... is in contact for 1/16 of step 1, steps 2, 1/11 of step 3, 2/7
        // of step 4 and 2/17 of step 5 (steps of 0.01 µs).
        let share = 1.0 / 16.0 + 1.0 + 1.0 / 11.0 + 2.0 / 7.0 + 2.0 / 17.0;
        assert!((s.contact_time_us - 0.01 * share).abs() < 1e-12, "{}", s.contact_time_us);
        assert!(!s.in_contact_at_end);
        assert_eq!(s.status, Status::Contact);
    }
}
