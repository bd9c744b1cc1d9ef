//! Time integration (docs/model.md §9, §14): one run's system at the bottom
//! ([`system`]: the 12-state plant + observer and the law's state), its time
//! program ([`numerics`]), how it starts ([`start`]), its stability margin
//! and linearisation ([`mod@margin`]), the methods (classical RK4 at a fixed
//! step, Dormand–Prince 5(4) in [`embedded`], the Rosenbrock–W method
//! ROS34PW2 in [`rosenbrock`]), the structure-of-arrays lane kernel that
//! runs them ([`lanes`]: the one production path, for rows and traces
//! alike), and the scalar oracles the kernel is tested against. The
//! exponential Runge–Kutta method ETD3(2) ([`exponential`]) is a scalar
//! oracle only, measured against the others in `benches/pairs.rs`
//! (`benches/README.md`): not yet a method of the lane kernel.

pub mod embedded;
pub mod exponential;
pub mod isa;
pub mod lanes;
pub mod margin;
pub mod noise;
pub mod numerics;
pub mod oracle;
pub mod rk4;
pub mod rosenbrock;
pub mod stability;
pub mod start;
pub mod system;
pub mod trace;

pub use margin::{margin, start_of, Margin};
pub use noise::SensorNoise;
pub use numerics::{Integrator, Numerics, Tolerances};
pub use stability::{check_dt, StabilityReport, UnstableDt};
pub use start::{InitialState, Start};
pub use system::RunModel;
pub use trace::{NoTrace, StepObserver, TraceRecorder, TraceRow};
