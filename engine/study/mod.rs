//! Study files (docs/reference.md): read in two stages — a raw serde layer
//! ([`raw`]) and validation ([`build`]) into a [`Study`] in SI units
//! ([`validated`]) — and sampled into runs ([`sample`]). Every numeric key is
//! declared once, in [`keys`].

pub mod build;
pub mod correlation;
pub mod data;
pub mod dist;
pub mod error;
mod header;
pub mod keys;
pub mod measured;
pub mod optimize;
mod physics;
pub mod raw;
pub mod rewrite;
pub mod sample;
pub mod settings;
pub mod sobol;
pub mod surface;
pub mod validated;
mod vary;

pub use build::{parse_study, parse_study_in, read_study};
pub use error::{SpecError, StudyError};
pub use sample::{Draws, PreparedRun, RunIndex, Sampler};
pub use validated::{spec_hash, Estimation, Method, OutputSettings, Overrides, Study, Swept, Varied};

/// `x` with at most 6 significant digits, for messages.
/// A number as a person writes it in a message: the shortest text that
/// reads back to `x`, in scientific notation outside [1e-4, 1e7) (so 1e300
/// is `1e300`, not 301 digits).
pub fn shown(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e7).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

pub(crate) fn summary_number(x: f64) -> String {
    let s = format!("{x:.6e}");
    match s.parse::<f64>() {
        Ok(v) if (1e-3..1e7).contains(&v.abs()) => format!("{}", (v * 1e6).round() / 1e6),
        _ => format!("{x:.5e}"),
    }
}
