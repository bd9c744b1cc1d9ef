//! Time integration (SPEC §9): the 12-state plant + observer system, classical
//! RK4 at fixed `dt`, the scalar single-run reference path, and the dt check.

pub mod lanes;
pub mod single;
pub mod stability;
pub mod system;

pub use single::{simulate, simulate_prepared, TraceRow};
pub use stability::{check_dt, StabilityReport, UnstableDt};
pub use system::{Numerics, RunModel};
