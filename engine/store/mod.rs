//! The study folder as storage (docs/reference.md "Output folder"): where
//! each file goes ([`folder`]), which runs each Parquet part holds and which
//! a shard owns ([`layout`]), the rows as Parquet ([`parquet`]) and read
//! back ([`readback`], [`table`]), and `manifest.json` ([`manifest`]); every
//! file written atomically. It knows nothing of what the rows mean.

pub mod file;
pub mod folder;
pub mod layout;
pub mod manifest;
pub mod parquet;
pub mod readback;
pub mod shard;
pub mod table;

pub use self::parquet::{write_parquet_atomic, Exposure, RunRow, TraceTable};
pub use file::{file_digest, write_atomic, write_atomic_with, OutputError};
pub use folder::StudyFolder;
pub use layout::{PartPlan, PartSpec};
pub use manifest::{Manifest, ManifestError, PartEntry};
pub use readback::{BadPart, RowDigest};
pub use shard::Shard;
