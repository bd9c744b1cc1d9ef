//! Study files (STUDY-SPEC): read in two stages — a raw serde layer
//! ([`raw`]) and validation into a [`Study`] in SI units ([`validate`]) — and
//! sampled into runs ([`sample`]).

pub mod dist;
pub mod error;
pub mod keys;
pub mod raw;
pub mod sample;
pub mod settings;
pub mod validate;

pub use error::{SpecError, StudyError};
pub use sample::{PreparedRun, Sampler};
pub use validate::{parse_study, read_study, Study};
