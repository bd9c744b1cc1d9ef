//! What a study chooses for its controller (study keys `[controller]`,
//! `[calibration]`): the law, the design mode, the calibration errors and
//! the design settings. Below the design and the law, which read them.

/// Which parameters the controller is designed on (study key `controller.design`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignMode {
    /// Once per study on the nominal parameters (default): the robustness question.
    Nominal,
    /// On each run's own sampled parameters, for comparison.
    PerRun,
    /// On each run's parameters as measured at manufacture: its own values
    /// times `1 + ε`, ε drawn per run with the `[calibration]` relative
    /// standard deviations ([`CalibrationErrors`]).
    Calibrated,
}

impl crate::model::params::Word for DesignMode {
    const WORDS: &'static [(&'static str, Self)] =
        &[("nominal", DesignMode::Nominal), ("per_run", DesignMode::PerRun), ("calibrated", DesignMode::Calibrated)];
}

/// Relative standard deviations of the per-unit calibration (study section
/// `[calibration]`, `design = "calibrated"`): the design sees each quantity
/// times `1 + ε`, `ε ~ N(0, sd²)` drawn per run. 0 = measured exactly.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CalibrationErrors {
    /// Cantilever length `l` (from its resonance).
    pub length_rel_sd: f64,
    /// PZT thickness `t_p` (from the stroke per volt).
    pub t_pzt_rel_sd: f64,
    /// Trailing-pad stiffness `k_t` (from the air-bearing modes).
    pub k_t_rel_sd: f64,
    /// Leading-pad stiffness `k_l` (from the air-bearing modes).
    pub k_l_rel_sd: f64,
    /// Flying height `FH0` (from the read-back signal).
    pub fh0_rel_sd: f64,
}

/// The sliding-mode law (study key `controller.law`); each is written out
/// with its equations and sources in `engine/control/README.md`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Law {
    /// Paper Eq. 14: `u = m(A₆x̂ + l₆e + λ(x̂₆ + l₅e) + ηs) + F_act`, `s = x̂₆ + λx̂₅`.
    Paper,
    /// Slotine's boundary-layer sliding mode: Eq. 14 plus `m ρ sat(s/φ)`.
    BoundaryLayer,
    /// Integral sliding mode: `s = x̂₆ + λx̂₅ + ω_I λ z`, `z' = y` (the
    /// measured gap error), so a constant mismatch leaves no static FHM.
    Integral,
    /// Extended-state (disturbance) observer: a seventh observer state `d̂`,
    /// the lumped unmodelled acceleration of the tip, placed with the other
    /// poles and cancelled by the law (Gao 2003; Han 2009, ADRC).
    DisturbanceObserver,
}

impl crate::model::params::Word for Law {
    const WORDS: &'static [(&'static str, Self)] = &[
        ("paper", Law::Paper),
        ("boundary_layer", Law::BoundaryLayer),
        ("integral", Law::Integral),
        ("disturbance_observer", Law::DisturbanceObserver),
    ];
}

/// Controller settings (study section `[controller]`), SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// `false` gives the passive (open-loop) slider.
    pub enabled: bool,
    /// Design parameters: nominal or per run.
    pub design: DesignMode,
    /// Observer pole radius factor κ (**chosen** 3).
    pub observer_kappa: f64,
    /// Observer pole damping ζ (**chosen** 0.7).
    pub observer_zeta: f64,
    /// Sliding-surface slope λ (rad/s), **chosen** 2π·150 kHz.
    pub lambda: f64,
    /// Reaching rate η (rad/s), **chosen** 2π·150 kHz.
    pub eta: f64,
    /// Amplifier limit |V_ctrl| ≤ v_max (V); `None` = no limit.
    pub v_max: Option<f64>,
    /// Bias the controller's force model assumes (V); `None` = the run's own bias.
    pub assumed_bias_v: Option<f64>,
    /// The sliding-mode law.
    pub law: Law,
    /// Switching gain ρ of `boundary_layer` (m/s²), **chosen** 1000.
    pub switching_gain: f64,
    /// Boundary-layer width φ of `boundary_layer` (m/s), **chosen** 20 µm/s.
    pub boundary_layer: f64,
    /// Integral corner ω_I of `integral` (rad/s), **chosen** 2π·30 kHz.
    pub integral_omega: f64,
    /// Pole of the disturbance state of `disturbance_observer` (rad/s),
    /// **chosen** 2π·50 kHz (real).
    pub disturbance_omega: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        let w = 2.0 * std::f64::consts::PI * 150e3;
        ControllerSettings {
            enabled: true,
            design: DesignMode::Nominal,
            observer_kappa: 3.0,
            observer_zeta: 0.7,
            lambda: w,
            eta: w,
            v_max: None,
            assumed_bias_v: None,
            law: Law::Paper,
            switching_gain: 1000.0,
            boundary_layer: 20e-6,
            integral_omega: 2.0 * std::f64::consts::PI * 30e3,
            disturbance_omega: 2.0 * std::f64::consts::PI * 50e3,
        }
    }
}
