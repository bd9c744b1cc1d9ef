//! The sampled loop (`[loop]`, docs/model.md §8, `engine/control/README.md`):
//! sensor, sample and hold, delay and amplifier, and its state between samples.

/// The loop as a drive runs it (study section `[loop]`), SI units; every part
/// is off at 0, so the paper's continuous loop is the default.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LoopSettings {
    /// Controller sample rate (Hz); 0 = the continuous law of the paper.
    pub sample_rate: f64,
    /// Computational delay in whole samples.
    pub delay_samples: f64,
    /// Sensor noise density (m/√Hz, one-sided); 0 = `[sensor] noise_rms_nm`.
    pub sensor_density: f64,
    /// Sensor bandwidth (Hz, first order); 0 = ideal.
    pub sensor_bandwidth: f64,
    /// Amplifier bandwidth (Hz, first order); 0 = ideal.
    pub amp_bandwidth: f64,
    /// Amplifier slew limit (V/s); 0 = none.
    pub amp_slew: f64,
}

impl LoopSettings {
    /// Whether any part is on (the run then holds its inputs over each step).
    pub fn active(&self) -> bool {
        self.sample_rate > 0.0 || self.sensor_bandwidth > 0.0 || self.amp_bandwidth > 0.0 || self.amp_slew > 0.0
    }
}

/// Longest computational delay (samples) the kernel holds.
pub const MAX_DELAY: usize = 8;

/// A run's digital loop at step `dt` ([`LoopSettings`] made discrete): at each
/// step start the sensor filter advances; every `sample_steps` steps the law
/// computes a voltage from the observer and the held sample, which reaches
/// the amplifier `delay` samples later and is held in between (zero-order
/// hold); the amplifier follows it at its bandwidth and slew limit. Over the
/// four RK4 stages of a step the measurement and the voltage are held, so
/// the observer runs on the held sample and the applied voltage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DigitalLoop {
    /// Steps per controller sample (≥ 1).
    pub sample_steps: u64,
    /// Delay in samples (≤ [`MAX_DELAY`]).
    pub delay: usize,
    /// Sensor filter weight per step `1 - e^{-ω_s dt}` (1 = ideal).
    pub alpha_sensor: f64,
    /// Amplifier weight per step `1 - e^{-ω_a dt}` (1 = ideal).
    pub alpha_amp: f64,
    /// Largest voltage change per step (V), ∞ without a slew limit.
    pub slew_step: f64,
    /// The step `dt` (s) the loop was made discrete for.
    pub dt: f64,
}

impl DigitalLoop {
    /// `settings` at step `dt` (s); `None` when the loop is continuous. The
    /// sample period must be a whole number of steps (checked by the study).
    pub fn new(settings: &LoopSettings, dt: f64) -> Option<Self> {
        if !settings.active() {
            return None;
        }
        let weight = |f: f64| if f > 0.0 { 1.0 - (-2.0 * std::f64::consts::PI * f * dt).exp() } else { 1.0 };
        Some(DigitalLoop {
            sample_steps: if settings.sample_rate > 0.0 {
                (1.0 / (settings.sample_rate * dt)).round().max(1.0) as u64
            } else {
                1
            },
            delay: settings.delay_samples as usize,
            alpha_sensor: weight(settings.sensor_bandwidth),
            alpha_amp: weight(settings.amp_bandwidth),
            slew_step: if settings.amp_slew > 0.0 { settings.amp_slew * dt } else { f64::INFINITY },
            dt,
        })
    }
}

/// The discrete state of a [`DigitalLoop`]: filtered measurement, held
/// sample, delay line of commanded voltages, amplifier output.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LoopState {
    /// Sensor output (m).
    pub y_filtered: f64,
    /// Sample held by the controller (m).
    pub y_held: f64,
    /// Commanded voltages, newest last (V): `ring[MAX_DELAY - delay]` reaches the amplifier.
    pub ring: [f64; MAX_DELAY + 1],
    /// Amplifier output = applied voltage (V).
    pub v_applied: f64,
    /// The last command was at the amplifier limit.
    pub saturated: bool,
}

crate::lanes!(LoopState => LoopStateLanes {
    y_filtered: f64, y_held: f64, ring: [f64; MAX_DELAY + 1], v_applied: f64, saturated: bool,
});

impl LoopState {
    /// Advance at step `step` with the gap error `y` (m, with sensor noise):
    /// the sensor filter, a new command from `command(y_held)` at sample
    /// instants, the delay and the amplifier.
    #[inline(always)]
    pub fn advance(&mut self, lp: &DigitalLoop, step: u64, y: f64, command: impl FnOnce(f64) -> (f64, bool)) {
        self.y_filtered = lp.alpha_sensor.mul_add(y - self.y_filtered, self.y_filtered);
        if step.is_multiple_of(lp.sample_steps) {
            self.y_held = self.y_filtered;
            let (v, sat) = command(self.y_held);
            self.ring.copy_within(1.., 0);
            self.ring[MAX_DELAY] = v;
            self.saturated = sat;
        }
        let target = self.ring[MAX_DELAY - lp.delay];
        let dv = lp.alpha_amp * (target - self.v_applied);
        self.v_applied += crate::math::min(crate::math::max(dv, -lp.slew_step), lp.slew_step);
    }
}
