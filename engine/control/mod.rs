//! Observer-based sliding-mode controller (docs/model.md §8, paper Eq. 9–15): design
//! (A matrix, modes, observer pole placement) and the control law that runs on
//! each run's plant.

pub mod design;
pub mod law;
pub mod sampled;
pub mod settings;
pub mod terms;

pub use design::{ControllerDesign, DesignError};
pub use law::Controller;
pub use sampled::{DigitalLoop, LoopSettings, LoopState, MAX_DELAY};
pub use settings::{CalibrationErrors, ControllerSettings, DesignMode, Law};
pub use terms::LawTerms;
