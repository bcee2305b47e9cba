//! lvcal coordinator: reads a job file, runs it and writes its results.
//!
//! A job file is JSON with a `kind` tag; [`job::load`] parses and validates it, naming the
//! offending field on error; [`run`] executes it and writes `DIR/result.json`.

pub mod calibrate;
pub mod cantilever;
pub mod checkpoint;
pub mod cluster;
pub mod diagnose;
pub mod dispatch;
pub mod form;
pub mod import;
pub mod job;
pub mod land2015;
pub mod local;
pub mod outcome;
pub mod plot;
pub mod progress;
pub mod remote;
pub mod simulate;
pub mod subject;
pub mod synthesize;
pub mod vtu;

pub use dispatch::Dispatch;
pub use job::{run, JobResult};
pub use outcome::{Files, Outcome};
