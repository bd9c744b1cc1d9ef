//! Observer-based sliding-mode controller (SPEC §8, paper Eq. 9–15): design
//! (A matrix, modes, observer pole placement) and the control law that runs on
//! each run's plant.

pub mod design;
pub mod law;

pub use design::{ControllerDesign, DesignError};
pub use law::Controller;

/// Which parameters the controller is designed on (study key `controller.design`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignMode {
    /// Once per study on the nominal parameters (default): the robustness question.
    Nominal,
    /// On each run's own sampled parameters, for comparison.
    PerRun,
}

impl crate::model::params::Word for DesignMode {
    const WORDS: &'static [(&'static str, Self)] = &[("nominal", DesignMode::Nominal), ("per_run", DesignMode::PerRun)];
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
        }
    }
}
