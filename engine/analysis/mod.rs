//! What a study's rows mean: the summary of each point (`summary.json`:
//! yield, failure rates and their intervals, quantiles), what the failures
//! have in common ([`causes`]), which inputs matter ([`sensitivity`],
//! [`sobol`]), the rare-event estimators' account ([`estimator`]) and how
//! the runs settled ([`settling`]). It reads the store and draws nothing.

pub mod causes;
pub mod estimator;
pub mod format;
pub mod quantiles;
pub mod sensitivity;
pub mod settling;
pub mod sobol;
pub mod summary;

pub use summary::{PointSummary, Summary};
