//! Per-run statistics of docs/model.md §10, accumulated while stepping (no stored time
//! series), and the run status.

pub mod flight;
pub mod intervals;
pub mod sobol;

/// The FHM budget as a fraction of the design gap (docs/model.md §10): a
/// run whose `max|FHM|` exceeds it is `fhm_exceeded` (the ±10 % of the
/// gap that a drive's spacing tolerates).
pub const FHM_BUDGET: f64 = 0.1;

/// Outcome class of a run (docs/model.md §10); the worst wins, in this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// FHM within ±10 % of FH0ᵈ and no contact.
    Ok,
    /// max |h - FH0ᵈ| > 10 % of FH0ᵈ (the paper's read/write requirement).
    FhmExceeded,
    /// Linearly unstable at its own equilibrium (docs/model.md §12: `margin_per_s < 0`),
    /// or no equilibrium out of contact: it fails given time, however well it
    /// did during the run.
    Unstable,
    /// At least one contact event.
    Contact,
    /// The state became non-finite or the gap left [-100 nm, 1 µm].
    Diverged,
    /// The run's own fastest eigenvalue breaks RK4's limit at the study's `dt`
    /// (docs/model.md §9, checked per run): its statistics are not to be trusted.
    /// Ranked above `diverged` (**chosen**).
    DtUnstable,
    /// The adaptive integrator could not meet the study's tolerances within
    /// its work bound (docs/model.md §9: a step below 0.1 ps still rejected,
    /// or more attempts than 100 RK4 steps of 10 ns would take): stopped, its
    /// statistics those of the part it ran. A numerics failure, not the
    /// slider's: never counted as `diverged`. Ranked above `dt_unstable`.
    StepLimit,
    /// The run's own controller could not be designed (`design = "per_run"`):
    /// it has no statistics. Ranked worst.
    DesignFailed,
}

impl Status {
    /// The Parquet / JSON spelling.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::FhmExceeded => "fhm_exceeded",
            Status::Unstable => "unstable",
            Status::Contact => "contact",
            Status::Diverged => "diverged",
            Status::DtUnstable => "dt_unstable",
            Status::StepLimit => "step_limit",
            Status::DesignFailed => "design_failed",
        }
    }

    /// Every status, best first.
    pub const ALL: [Status; 8] = [
        Status::Ok,
        Status::FhmExceeded,
        Status::Unstable,
        Status::Contact,
        Status::Diverged,
        Status::DtUnstable,
        Status::StepLimit,
        Status::DesignFailed,
    ];
}

/// What a run's linearisation says (computed by `integrate::margin`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stability {
    /// `-max Re λ` (1/s); NaN without an equilibrium out of contact.
    pub margin_per_s: f64,
    /// `|Im λ|/2π` of the least-stable eigenvalue (kHz).
    pub critical_mode_khz: f64,
    /// `-Re λ/|λ|` of the least-stable eigenvalue.
    pub critical_zeta: f64,
    /// The run's fastest eigenvalue breaks RK4's limit at the study's step.
    pub dt_unstable: bool,
    /// The run was to start at its equilibrium (docs/model.md §14) and has
    /// none it can hold: it started from rest instead.
    pub no_equilibrium_start: bool,
}

/// The docs/model.md §10 statistics of one run, in output units (nm, µs, V).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunStats {
    /// Mean of h - FH0ᵈ (nm).
    pub fhm_mean_nm: f64,
    /// Standard deviation of h (nm).
    pub fhm_rms_nm: f64,
    /// max h - min h (nm).
    pub fhm_pkpk_nm: f64,
    /// max |h - FH0ᵈ| (nm).
    pub fhm_max_abs_nm: f64,
    /// min h (nm).
    pub gap_min_nm: f64,
    /// max h (nm).
    pub gap_max_nm: f64,
    /// Entries into contact (docs/model.md §5).
    pub contact_events: i64,
    /// Time in contact (µs).
    pub contact_time_us: f64,
    /// max (h_contact - h) while in contact (nm), 0 without contact.
    pub max_penetration_nm: f64,
    /// Time of the first contact since `t = 0`, settling included (µs);
    /// NaN (a null in the rows) when the run never touched (docs/model.md §14).
    pub first_contact_us: f64,
    /// The run is in contact at its last counted step: captured, where a
    /// touchdown that recovers is not (docs/model.md §14).
    pub in_contact_at_end: bool,
    /// Mean control voltage (V).
    pub v_mean_v: f64,
    /// rms of the control voltage about its mean (V).
    pub v_rms_v: f64,
    /// max |V_ctrl| (V).
    pub v_peak_v: f64,
    /// max V - min V (V).
    pub v_pkpk_v: f64,
    /// Fraction of steps at the amplifier limit.
    pub v_saturated_frac: f64,
    /// rms of y - x̂5 (nm); NaN open loop.
    pub obs_err_rms_nm: f64,
    /// Outcome class.
    pub status: Status,
    /// Time the run was stopped as diverged (µs); NaN otherwise.
    pub diverged_at_us: f64,
    /// Steps that entered the statistics.
    pub samples: i64,
    /// Steps taken from `t = 0` (accepted ones, with adaptive steps).
    pub steps: i64,
    /// Rejected attempts (adaptive steps; 0 with RK4).
    pub rejected_steps: i64,
    /// Right-hand-side evaluations: `4 · steps` with RK4, one plus six per
    /// attempt with Dormand–Prince 5(4).
    pub rhs_evaluations: i64,
    /// Linear stability margin `-max Re λ` (1/s), docs/model.md §12; NaN without an
    /// equilibrium out of contact.
    pub margin_per_s: f64,
    /// Frequency `|Im λ|/2π` of the least-stable eigenvalue (kHz), docs/model.md §12.
    pub critical_mode_khz: f64,
    /// Damping ratio `-Re λ/|λ|` of the least-stable eigenvalue, docs/model.md §12.
    pub critical_zeta: f64,
}

impl RunStats {
    /// The row of a run whose controller could not be designed: every
    /// statistic NaN, status `design_failed`.
    pub fn design_failed(self) -> Self {
        RunStats {
            fhm_mean_nm: f64::NAN,
            fhm_rms_nm: f64::NAN,
            fhm_pkpk_nm: f64::NAN,
            fhm_max_abs_nm: f64::NAN,
            gap_min_nm: f64::NAN,
            gap_max_nm: f64::NAN,
            contact_events: 0,
            contact_time_us: f64::NAN,
            max_penetration_nm: f64::NAN,
            first_contact_us: f64::NAN,
            in_contact_at_end: false,
            v_mean_v: f64::NAN,
            v_rms_v: f64::NAN,
            v_peak_v: f64::NAN,
            v_pkpk_v: f64::NAN,
            v_saturated_frac: f64::NAN,
            obs_err_rms_nm: f64::NAN,
            status: Status::DesignFailed,
            diverged_at_us: f64::NAN,
            samples: 0,
            steps: 0,
            rejected_steps: 0,
            rhs_evaluations: 0,
            ..self
        }
    }

    /// These statistics with the work of `steps` fixed RK4 steps.
    pub fn with_fixed_steps(self, steps: u64) -> Self {
        RunStats { steps: steps as i64, rejected_steps: 0, rhs_evaluations: 4 * steps as i64, ..self }
    }

    /// These statistics as those of a run the adaptive integrator stopped
    /// at its work bound (`hit`): status [`Status::StepLimit`].
    pub fn with_step_limit(self, hit: bool) -> Self {
        if hit {
            RunStats { status: self.status.max(Status::StepLimit), ..self }
        } else {
            self
        }
    }

    /// These statistics with the work of an adaptive run: `accepted` steps
    /// and `rejected` attempts of an `stages`-stage FSAL pair (one evaluation
    /// to start, `stages - 1` per attempt).
    pub fn with_adaptive_steps(self, accepted: u64, rejected: u64, stages: u64) -> Self {
        let attempts = (accepted + rejected) as i64;
        RunStats {
            steps: accepted as i64,
            rejected_steps: rejected as i64,
            rhs_evaluations: 1 + (stages as i64 - 1) * attempts,
            ..self
        }
    }

    /// These statistics with the run's linear stability `s` (docs/model.md §12, and
    /// its own RK4 check of docs/model.md §9) folded into the status.
    pub fn with_stability(mut self, s: &Stability) -> Self {
        self.margin_per_s = s.margin_per_s;
        self.critical_mode_khz = s.critical_mode_khz;
        self.critical_zeta = s.critical_zeta;
        if !(s.margin_per_s >= 0.0) {
            self.status = self.status.max(Status::Unstable);
        }
        // No equilibrium it can hold (docs/model.md §14): the run started
        // from rest and its contact is the switch-on's, not a measurement of
        // the slider, so it is `unstable` whatever it touched; a run that
        // left the model (`diverged` and worse) keeps that.
        if s.no_equilibrium_start && self.status == Status::Contact {
            self.status = Status::Unstable;
        }
        if s.dt_unstable {
            self.status = self.status.max(Status::DtUnstable);
        }
        self
    }

    /// `status = ok`.
    pub fn pass(&self) -> bool {
        self.status == Status::Ok
    }
}

/// Running sums over the counted steps of one run. FHM and voltage sums are
/// shifted by the run's first counted sample, so that the variance keeps its
/// precision when the spread is tiny against the mean (a slider in contact).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatsAccumulator {
    pub(crate) n: i64,
    pub(crate) sum_d: f64,
    pub(crate) sum_d2: f64,
    pub(crate) h_min: f64,
    pub(crate) h_max: f64,
    pub(crate) max_abs_d: f64,
    pub(crate) contact_steps: i64,
    pub(crate) events: i64,
    pub(crate) prev_contact: bool,
    pub(crate) max_pen: f64,
    pub(crate) sum_v: f64,
    pub(crate) sum_v2: f64,
    pub(crate) v_min: f64,
    pub(crate) v_max: f64,
    pub(crate) sat_steps: i64,
    pub(crate) sum_e2: f64,
    pub(crate) shift_d: f64,
    pub(crate) shift_v: f64,
    /// Step of the first contact since `t = 0`; -1 while there was none.
    pub(crate) first_contact: i64,
}

crate::lanes!(StatsAccumulator => StatsLanes {
    n: i64, sum_d: f64, sum_d2: f64, h_min: f64, h_max: f64, max_abs_d: f64, contact_steps: i64, events: i64,
    prev_contact: bool, max_pen: f64, sum_v: f64, sum_v2: f64, v_min: f64, v_max: f64, sat_steps: i64, sum_e2: f64,
    shift_d: f64, shift_v: f64, first_contact: i64,
});

impl Default for StatsAccumulator {
    fn default() -> Self {
        StatsAccumulator {
            n: 0,
            sum_d: 0.0,
            sum_d2: 0.0,
            h_min: f64::INFINITY,
            h_max: f64::NEG_INFINITY,
            max_abs_d: 0.0,
            contact_steps: 0,
            events: 0,
            prev_contact: false,
            max_pen: 0.0,
            sum_v: 0.0,
            sum_v2: 0.0,
            v_min: f64::INFINITY,
            v_max: f64::NEG_INFINITY,
            sat_steps: 0,
            sum_e2: 0.0,
            shift_d: 0.0,
            shift_v: 0.0,
            first_contact: -1,
        }
    }
}

/// One counted sample: the state at the start of a step with `t ≥ settle`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// FHM `h - FH0ᵈ` (m).
    pub fhm: f64,
    /// Gap `h` (m).
    pub h: f64,
    /// Penetration `h_contact - h` (m); in contact when > 0.
    pub penetration: f64,
    /// Control voltage (V).
    pub v: f64,
    /// At the amplifier limit.
    pub saturated: bool,
    /// Observer error `y - x̂5` (m).
    pub obs_err: f64,
}

impl StatsAccumulator {
    /// Watch step `step` (every step from `t = 0`, settling included) at
    /// penetration `penetration` (m; in contact when > 0) for the first
    /// contact. Branch-free, as [`Self::add`]: the count starts at -1, so
    /// adding `step + 1` once sets it.
    #[inline(always)]
    pub fn watch(&mut self, step: i64, penetration: f64) {
        let first = (penetration > 0.0) & (self.first_contact < 0);
        self.first_contact += first as i64 * (step + 1);
    }

    /// Add one counted step.
    #[inline(always)]
    pub fn add(&mut self, s: &Sample) {
        let d = s.fhm * 1e9;
        let h = s.h * 1e9;
        // The shifts are set once, at the first sample (they start at 0). No
        // select of a stored value below: vectorised over lanes, LLVM makes
        // such a select a masked store, which AMD's cores run in microcode.
        let first = self.n == 0;
        self.shift_d += if first { d } else { 0.0 };
        self.shift_v += if first { s.v } else { 0.0 };
        self.n += 1;
        let dd = d - self.shift_d;
        self.sum_d += dd;
        self.sum_d2 += dd * dd;
        self.h_min = self.h_min.min(h);
        self.h_max = self.h_max.max(h);
        self.max_abs_d = self.max_abs_d.max(d.abs());
        // Branch-free (0/1 counts; out of contact the penetration counts as
        // 0, and `max_pen` ≥ 0), so that the lane kernel's loop over lanes
        // vectorises.
        let contact = s.penetration > 0.0;
        self.contact_steps += contact as i64;
        self.max_pen = self.max_pen.max(if contact { s.penetration * 1e9 } else { 0.0 });
        self.events += (contact & !self.prev_contact) as i64;
        self.prev_contact = contact;
        let dv = s.v - self.shift_v;
        self.sum_v += dv;
        self.sum_v2 += dv * dv;
        self.v_min = self.v_min.min(s.v);
        self.v_max = self.v_max.max(s.v);
        self.sat_steps += s.saturated as i64;
        let e = s.obs_err * 1e9;
        self.sum_e2 += e * e;
    }

    /// Final statistics: `dt` (s) converts steps to time, `fh0_design` (m) sets
    /// the FHM limit, `closed_loop` whether observer columns are defined,
    /// `diverged_at` the stop time (s) of a diverged run.
    pub fn finish(&self, dt: f64, fh0_design: f64, closed_loop: bool, diverged_at: Option<f64>) -> RunStats {
        Totals {
            weight: self.n.max(1) as f64,
            samples: self.n,
            sum_d: self.sum_d,
            sum_d2: self.sum_d2,
            sum_v: self.sum_v,
            sum_v2: self.sum_v2,
            sum_e2: self.sum_e2,
            shift_d: self.shift_d,
            shift_v: self.shift_v,
            h_min: self.h_min,
            h_max: self.h_max,
            max_abs_d: self.max_abs_d,
            v_min: self.v_min,
            v_max: self.v_max,
            saturated: self.sat_steps as f64,
            events: self.events,
            max_pen: self.max_pen,
            contact_time: self.contact_steps as f64 * dt,
            first_contact: if self.first_contact >= 0 { self.first_contact as f64 * dt } else { f64::NAN },
            in_contact_at_end: self.prev_contact,
        }
        .finish(fh0_design, closed_loop, diverged_at)
    }
}

/// What a run's counted samples add up to, as weighted sums: the fixed step
/// weights each step start by 1, the adaptive one each step by its length
/// (`flight.rs`). FHM in nm, voltages in V, times in s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Totals {
    /// Total weight (steps, or s), at least one step's.
    pub weight: f64,
    /// Samples (steps) counted.
    pub samples: i64,
    /// Weighted sums of the shifted FHM, voltage, and the squared observer error.
    pub sum_d: f64,
    pub sum_d2: f64,
    pub sum_v: f64,
    pub sum_v2: f64,
    pub sum_e2: f64,
    /// The shifts (the first sample's FHM and voltage).
    pub shift_d: f64,
    pub shift_v: f64,
    /// Extremes.
    pub h_min: f64,
    pub h_max: f64,
    pub max_abs_d: f64,
    pub v_min: f64,
    pub v_max: f64,
    /// Weight at the amplifier limit.
    pub saturated: f64,
    /// Contact entries, deepest penetration (nm), time in contact (s).
    pub events: i64,
    pub max_pen: f64,
    pub contact_time: f64,
    /// First contact since `t = 0` (s), NaN without one.
    pub first_contact: f64,
    /// In contact at the last counted sample.
    pub in_contact_at_end: bool,
}

impl Totals {
    /// The docs/model.md §10 statistics of these totals (see [`StatsAccumulator::finish`]).
    pub fn finish(&self, fh0_design: f64, closed_loop: bool, diverged_at: Option<f64>) -> RunStats {
        let n = self.weight;
        let nan_if_empty = |v: f64| if self.samples == 0 { f64::NAN } else { v };
        let (md, mv) = (self.sum_d / n, self.sum_v / n);
        let var_d = (self.sum_d2 / n - md * md).max(0.0);
        let var_v = (self.sum_v2 / n - mv * mv).max(0.0);
        let mean_d = self.shift_d + md;
        let mean_v = self.shift_v + mv;
        let max_abs_d = nan_if_empty(self.max_abs_d);
        let mut status = Status::Ok;
        if max_abs_d > FHM_BUDGET * fh0_design * 1e9 {
            status = Status::FhmExceeded;
        }
        if self.events > 0 {
            status = Status::Contact;
        }
        if diverged_at.is_some() {
            status = Status::Diverged;
        }
        let (v_mean, v_rms, v_peak, v_pkpk) = if closed_loop {
            (
                nan_if_empty(mean_v),
                nan_if_empty(var_v.sqrt()),
                nan_if_empty(self.v_max.max(-self.v_min)),
                nan_if_empty(self.v_max - self.v_min),
            )
        } else {
            (0.0, 0.0, 0.0, 0.0)
        };
        RunStats {
            fhm_mean_nm: nan_if_empty(mean_d),
            fhm_rms_nm: nan_if_empty(var_d.sqrt()),
            fhm_pkpk_nm: nan_if_empty(self.h_max - self.h_min),
            fhm_max_abs_nm: max_abs_d,
            gap_min_nm: nan_if_empty(self.h_min),
            gap_max_nm: nan_if_empty(self.h_max),
            contact_events: self.events,
            contact_time_us: self.contact_time * 1e6,
            max_penetration_nm: self.max_pen,
            first_contact_us: self.first_contact * 1e6,
            in_contact_at_end: self.in_contact_at_end,
            v_mean_v: v_mean,
            v_rms_v: v_rms,
            v_peak_v: v_peak,
            v_pkpk_v: v_pkpk,
            v_saturated_frac: if closed_loop { self.saturated / n } else { 0.0 },
            obs_err_rms_nm: if closed_loop { nan_if_empty((self.sum_e2 / n).sqrt()) } else { f64::NAN },
            status,
            diverged_at_us: diverged_at.map_or(f64::NAN, |t| t * 1e6),
            samples: self.samples,
            steps: 0,
            rejected_steps: 0,
            rhs_evaluations: 0,
            margin_per_s: f64::NAN,
            critical_mode_khz: f64::NAN,
            critical_zeta: f64::NAN,
        }
    }
}

/// Reads one statistic of a run.
pub type StatGetter = fn(&RunStats) -> f64;

/// The f64 statistic columns of a row, in schema order (the Parquet
/// schema, the digests and `optimize`'s quantities read them by name).
pub const F64_STATS: [(&str, StatGetter); 19] = [
    ("fhm_mean_nm", |s| s.fhm_mean_nm),
    ("fhm_rms_nm", |s| s.fhm_rms_nm),
    ("fhm_pkpk_nm", |s| s.fhm_pkpk_nm),
    ("fhm_max_abs_nm", |s| s.fhm_max_abs_nm),
    ("gap_min_nm", |s| s.gap_min_nm),
    ("gap_max_nm", |s| s.gap_max_nm),
    ("contact_time_us", |s| s.contact_time_us),
    ("max_penetration_nm", |s| s.max_penetration_nm),
    ("first_contact_us", |s| s.first_contact_us),
    ("v_mean_v", |s| s.v_mean_v),
    ("v_rms_v", |s| s.v_rms_v),
    ("v_peak_v", |s| s.v_peak_v),
    ("v_pkpk_v", |s| s.v_pkpk_v),
    ("v_saturated_frac", |s| s.v_saturated_frac),
    ("obs_err_rms_nm", |s| s.obs_err_rms_nm),
    ("diverged_at_us", |s| s.diverged_at_us),
    ("margin_per_s", |s| s.margin_per_s),
    ("critical_mode_khz", |s| s.critical_mode_khz),
    ("critical_zeta", |s| s.critical_zeta),
];

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(h_nm: f64, v: f64) -> Sample {
        Sample {
            fhm: (h_nm - 2.35) * 1e-9,
            h: h_nm * 1e-9,
            penetration: (0.5 - h_nm) * 1e-9,
            v,
            saturated: false,
            obs_err: 0.0,
        }
    }

    #[test]
    fn contact_events_count_entries() {
        let mut acc = StatsAccumulator::default();
        for h in [0.4, 0.45, 1.0, 0.3, 0.2, 2.0, 0.1] {
            acc.add(&sample(h, 1.0));
        }
        let s = acc.finish(1e-8, 2.35e-9, true, None);
        assert_eq!(s.contact_events, 3);
        assert!((s.contact_time_us - 5.0 * 0.01).abs() < 1e-12);
        assert!((s.max_penetration_nm - 0.4).abs() < 1e-12);
        assert_eq!(s.status, Status::Contact);
    }

    /// A sample that is not a number leaves the extremes as they were, as
    /// the comparisons did before the update was made branch-free.
    #[test]
    fn a_nan_sample_leaves_the_extremes() {
        let mut one = StatsAccumulator::default();
        one.add(&sample(0.3, 1.0));
        let mut acc = one;
        acc.add(&Sample { fhm: f64::NAN, h: f64::NAN, penetration: f64::NAN, v: f64::NAN, ..sample(0.3, 1.0) });
        let extremes = |a: &StatsAccumulator| (a.h_min, a.h_max, a.max_abs_d, a.max_pen, a.v_min, a.v_max);
        assert_eq!(extremes(&acc), extremes(&one));
        assert_eq!((acc.contact_steps, acc.events), (1, 1));
    }

    #[test]
    fn the_first_contact_and_the_end_state() {
        let mut acc = StatsAccumulator::default();
        for (step, h) in [(0, 2.0), (1, 0.4), (2, 2.0), (3, 0.3)] {
            acc.watch(step, (0.5 - h) * 1e-9);
        }
        assert_eq!(acc.first_contact, 1);
        for h in [2.0, 0.3] {
            acc.add(&sample(h, 1.0));
        }
        let s = acc.finish(1e-8, 2.35e-9, true, None);
        assert!((s.first_contact_us - 0.01).abs() < 1e-15);
        assert!(s.in_contact_at_end);
        let mut free = StatsAccumulator::default();
        free.watch(0, -1e-9);
        free.add(&sample(2.0, 1.0));
        let s = free.finish(1e-8, 2.35e-9, true, None);
        assert!(s.first_contact_us.is_nan());
        assert!(!s.in_contact_at_end);
    }

    #[test]
    fn moments_and_status() {
        let mut acc = StatsAccumulator::default();
        for (h, v) in [(2.3, 1.0), (2.4, 3.0)] {
            acc.add(&sample(h, v));
        }
        let s = acc.finish(1e-8, 2.35e-9, true, None);
        assert!(s.fhm_mean_nm.abs() < 1e-12);
        assert!((s.fhm_rms_nm - 0.05).abs() < 1e-9);
        assert!((s.fhm_pkpk_nm - 0.1).abs() < 1e-9);
        assert!((s.v_mean_v - 2.0).abs() < 1e-12);
        assert!((s.v_rms_v - 1.0).abs() < 1e-12);
        assert_eq!(s.v_peak_v, 3.0);
        assert_eq!(s.status, Status::Ok);
        let mut acc = StatsAccumulator::default();
        acc.add(&sample(2.0, 0.0));
        assert_eq!(acc.finish(1e-8, 2.35e-9, true, None).status, Status::FhmExceeded);
        assert_eq!(acc.finish(1e-8, 2.35e-9, true, Some(1e-4)).status, Status::Diverged);
        assert!(acc.finish(1e-8, 2.35e-9, false, None).obs_err_rms_nm.is_nan());
    }
}
