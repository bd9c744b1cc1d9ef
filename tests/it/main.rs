//! The integration tests, as one binary with a module per file (ripgrep's
//! layout): a binary per file would link arrow, parquet and plotters again.
//! Data they read stays beside them: `tests/data/` (digests), `tests/golden/`
//! (the runs away from the nominal point).

mod common;

mod adaptive;
mod batch;
mod check;
mod compare;
mod controllers;
mod correlation;
mod data_inputs;
mod digests;
mod digital_loop;
mod docs;
mod embedded;
mod folder_safety;
mod golden;
mod hostile;
mod layers;
mod margin;
mod measured_disk;
mod optimize;
mod paper;
mod physics;
mod prose;
mod rare;
mod reliability;
mod report;
mod sobol;
mod start;
mod study_errors;
mod study_fuzz;
mod study_run;
mod trace;
mod validate;
