//! What a person sees: the study report (`report/index.html`, [`page`]),
//! its figures (`charts.rs` on the drawing layer [`chart`], the inputs'
//! correlation panel `drawn.rs`), the overview at its top ([`overview`]) and
//! the comparison of two studies ([`compare`]). It reads the analysis and
//! the store, and nothing below imports it.

pub mod chart;
mod charts;
pub mod compare;
mod drawn;
pub mod error;
pub mod html;
pub mod overview;
pub mod page;

pub use error::ReportError;
pub use page::write_report;
