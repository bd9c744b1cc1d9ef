//! Whether a run's start is still in its statistics window (docs/model.md
//! §14, docs/guide.md "How a run starts"): the share of a switch-on
//! transient each run keeps at `settle`, from its own least-damped mode and
//! the disk's fade-in. `check` and the summary warn on it.

/// The share of runs slow to settle ([`super::summary::PointSummary::slow_settling_rate`])
/// from which `check` and the summary warn (**chosen**: 1 %).
pub const SLOW_SETTLING_WARN: f64 = 0.01;

/// What a start leaves of a switch-on transient at `settle` (docs/model.md
/// §14): the share of the warning (**chosen**: 5 %, `e^-3`, the old rule's
/// `settle ≥ 3/margin`) below which a run's statistics window is free of its
/// start.
pub const SETTLED_SHARE: f64 = 0.05;

/// How the runs of a study start, for [`Settling::left`]: what the start
/// leaves in the statistics window is judged on each run's own
/// least-damped mode (its margin and frequency) and on the fade-in.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Settling {
    /// The settling time (s).
    pub settle: f64,
    /// The disk's fade-in (s).
    pub fade_in: f64,
    /// The runs start from rest (a switch-on step at t = 0).
    pub from_rest: bool,
    /// The fastest tone of the disk (rad/s), 0 without tones: the ramp
    /// moves a tone's content by its own spectrum, so what it excites of a
    /// mode is its leakage at the mode's distance from the nearest tone.
    pub tone_top_rad_s: f64,
}

impl Settling {
    /// The settling of `study`'s runs.
    pub fn of(study: &crate::study::Study) -> Settling {
        let b = study.base();
        let v = b.params.velocity;
        let mut top: f64 = 0.0;
        for h in &b.harmonics {
            top = top.max(2.0 * std::f64::consts::PI * v / h.wavelength);
        }
        if b.waviness_rms > 0.0 || study.vary().iter().any(|x| x.key.name() == "waviness_rms_nm") {
            top = top.max(2.0 * std::f64::consts::PI * v / b.waviness_lambda_min);
        }
        let measured = study.measured_disk();
        if let Some(p) = &measured.profile {
            top = p.series.tones.iter().map(|t| t.wavenumber * v).fold(top, f64::max);
        }
        if let Some(p) = &measured.psd {
            top = top.max(2.0 * std::f64::consts::PI * v * p.spectrum.band().1);
        }
        Settling {
            settle: study.settle(),
            fade_in: study.fade_in(),
            from_rest: study.start() == crate::integrate::Start::Rest,
            tone_top_rad_s: top,
        }
    }

    /// A study of settling time `settle` (s) that starts from rest.
    pub fn from_rest(settle: f64) -> Settling {
        Settling { settle, fade_in: 0.0, from_rest: true, tone_top_rad_s: 0.0 }
    }

    /// The share of a switch-on transient left at `settle` by a run whose
    /// least-damped mode decays at `margin_per_s` (1/s) and rings at
    /// `mode_khz`: `ε · exp(-margin · (settle - T_f))`. From rest, or with no
    /// fade-in, `ε = 1` and the decay runs from 0 (the old `3/margin` rule).
    /// With a raised-cosine fade-in of `T_f`, `ε` is the ramp's leakage at
    /// the mode: `|R'(Ω)| ≤ π²/|π² - (ΩT_f)²|` with `Ω` the mode's distance
    /// from the disk's fastest tone (1 when `ΩT_f ≤ 2π`, where the ramp is
    /// no slower than the mode). NaN for an unstable run (it fails anyway).
    pub fn left(&self, margin_per_s: f64, mode_khz: f64) -> f64 {
        if !(margin_per_s >= 0.0) {
            return f64::NAN;
        }
        if self.from_rest || self.fade_in <= 0.0 {
            return (-margin_per_s * self.settle).exp();
        }
        let omega = (2.0 * std::f64::consts::PI * mode_khz * 1e3 - self.tone_top_rad_s).abs();
        let x = omega * self.fade_in;
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        let leak = if x.is_finite() && x > 2.0 * std::f64::consts::PI { (pi2 / (x * x - pi2)).min(1.0) } else { 1.0 };
        leak * (-margin_per_s * (self.settle - self.fade_in)).exp()
    }

    /// Whether the run has settled by `settle` ([`Self::left`] at most
    /// [`SETTLED_SHARE`]); unstable runs fail anyway and count as settled.
    pub fn settled(&self, margin_per_s: f64, mode_khz: f64) -> bool {
        !(self.left(margin_per_s, mode_khz) > SETTLED_SHARE)
    }
}
