//! Sensor noise of one run (docs/model.md §8): one Gaussian sample of rms
//! `noise_rms_nm` per step, held over the step's four RK4 stages. The stream
//! is handed in already keyed by the run (see `study::stream::stream`).

use rand_chacha::ChaCha12Rng;
use rand_distr::{Distribution, StandardNormal};

/// Per-step Gaussian sensor noise of one run (docs/model.md §8), rms in m.
#[derive(Clone, Debug)]
pub struct SensorNoise {
    rms: f64,
    rng: ChaCha12Rng,
}

impl SensorNoise {
    /// Noise of rms `rms` (m) from stream `rng`.
    pub fn new(rms: f64, rng: ChaCha12Rng) -> Self {
        SensorNoise { rms, rng }
    }

    /// Whether samples are drawn at all (`rms > 0`).
    pub fn is_active(&self) -> bool {
        self.rms > 0.0
    }

    /// Next sample (m); 0 without noise (and no draw).
    #[inline]
    pub fn next_sample(&mut self) -> f64 {
        if self.rms == 0.0 {
            return 0.0;
        }
        let z: f64 = StandardNormal.sample(&mut self.rng);
        self.rms * z
    }
}
