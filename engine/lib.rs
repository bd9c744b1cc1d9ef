//! # cfp-mc
//!
//! Monte Carlo reliability and yield studies of controlled-flying-proximity
//! (CFP) hard-disk sliders: the model of `docs/model.md` (the slider, its
//! piezoelectric cantilever and the observer-based sliding-mode controller of
//! the paper), integrated with RK4 in SoA lanes across many runs (one kernel
//! for rows and traces; a scalar oracle checks it in the tests), and written as
//! one Parquet row per run. `engine/README.md` maps the layers.
//!
//! The modules follow the architecture:
//! - [`model`]: parameters, forces and the plant (docs/model.md §2–6);
//! - [`disk`]: disk morphology (docs/model.md §7);
//! - [`control`]: controller design, observer and law (docs/model.md §8);
//! - [`integrate`]: RK4 in lanes, traces, the dt check, the oracle (docs/model.md §9);
//! - [`stats`]: per-run statistics (docs/model.md §10) and the 95 % intervals;
//! - [`rare`]: rare-event estimators (importance sampling, subset simulation);
//! - [`math`]: branch-free elementary functions and the lanes' SoA layout;
//! - [`study`]: study files to validated studies, sampling;
//! - [`store`]: the study folder: Parquet parts, manifest, atomic writes;
//! - [`analysis`]: what the rows mean: summary, causes, sensitivity, Sobol indices;
//! - [`report`]: what a person sees: the HTML report, its charts, comparisons;
//! - [`runner`]: executing a study in parallel batches;
//! - [`optimize`]: which design to build (`[optimize]`, CMA-ES on common random numbers);
//! - [`validate`]: the paper's tables and figures beside its numbers;
//! - [`cli`]: the `cfp-mc` commands.

#![warn(missing_docs)]
// `!(x < limit)` is used on purpose: it rejects NaN where `x >= limit` would not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod cli;
pub mod control;
pub mod disk;
pub mod integrate;
pub mod math;
pub mod model;
pub mod optimize;
pub mod rare;
pub mod report;
pub mod runner;
pub mod stats;
pub mod store;
pub mod study;
pub mod validate;
