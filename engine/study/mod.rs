//! Study files (docs/reference.md): read in two stages — a raw serde layer
//! ([`raw`]) and validation ([`build`]) into a [`Study`] in SI units
//! ([`validated`]) — and sampled into runs ([`sample`]). Every numeric key is
//! declared once, in [`keys`].

mod access;
pub mod build;
pub mod correlation;
pub mod data;
pub mod dist;
pub mod entries;
pub mod error;
mod header;
pub mod keys;
pub mod measured;
pub mod method;
pub mod optimize;
mod physics;
pub mod raw;
pub mod rewrite;
pub mod sample;
pub mod settings;
pub mod sobol;
pub mod stream;
pub mod surface;
pub mod validated;
pub mod varied;
mod vary;

pub use build::{parse_study, parse_study_in, read_study};
pub use error::{shown, SpecError, StudyError};
pub use method::{Estimation, Method};
pub use sample::{Draws, PreparedRun, RunIndex, Sampler};
pub use stream::spec_hash;
pub use validated::{OutputSettings, Overrides, Study};
pub use varied::{Swept, Varied};
