//! Time integration (docs/model.md §9): the 12-state plant + observer system, classical
//! RK4 at fixed `dt` and the adaptive methods (Dormand–Prince 5(4), the
//! Rosenbrock–W method ROS34PW2) in structure-of-arrays lanes (the one
//! production path, for rows and traces alike), how a run starts
//! (docs/model.md §14), the dt check, and the scalar oracles the lane kernel
//! is tested against.

pub mod embedded;
pub mod isa;
pub mod lanes;
pub mod margin;
pub mod noise;
pub mod oracle;
pub mod rk4;
pub mod rosenbrock;
pub mod stability;
pub mod start;
pub mod system;
pub mod trace;

pub use margin::{margin, Margin};
pub use noise::SensorNoise;
pub use stability::{check_dt, StabilityReport, UnstableDt};
pub use start::{InitialState, Start};
pub use system::{Numerics, RunModel};
pub use trace::{NoTrace, StepObserver, TraceRecorder, TraceRow};
