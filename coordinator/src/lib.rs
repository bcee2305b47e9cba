//! lvcal coordinator: reads a job file, runs it and writes its results.
//!
//! A job file is JSON with a `kind` tag; [`job::load`] parses and validates it, naming the
//! offending field on error; [`run`] executes it and writes `DIR/result.json`.

pub mod calibrate;
pub mod cantilever;
pub mod checkpoint;
pub mod cluster;
pub mod diagnose;
pub mod diagnose_report;
pub mod import;
pub mod job;
pub mod land2015;
pub mod local;
pub mod plot;
pub mod progress;
pub mod recorded;
pub mod remote;
pub mod simulate;
pub mod subject;
pub mod synthesize;
pub mod vtu;

use std::path::{Path, PathBuf};

/// Where a calibration's simulations run.
#[derive(Clone, Debug, Default)]
pub struct Dispatch {
    /// Local workers to spawn on loopback (0 and no other source: in-process).
    pub local: usize,
    /// Worker addresses (host:port) and host file.
    pub sources: remote::Sources,
    /// File with the bearer token workers require.
    pub token_file: Option<PathBuf>,
    /// Deadlines and retries.
    pub settings: remote::PoolSettings,
    /// Continue from the evaluation log in the output directory.
    pub resume: bool,
    /// Wait for this many workers in the rendezvous directory before the first batch.
    pub expect_workers: Option<usize>,
}

impl Dispatch {
    /// No workers at all: evaluate in this process.
    pub fn in_process(&self) -> bool {
        self.local == 0
            && self.sources.addresses.is_empty()
            && self.sources.hostfile.is_none()
            && self.sources.rendezvous.is_none()
            && self.sources.dns.is_empty()
    }

    /// A worker pool for `objective` (spawning the local workers, returned so they live as
    /// long as the pool).
    pub fn pool(
        &self,
        objective: &lvcal_core::calibration::objective::Objective,
        threads: usize,
    ) -> anyhow::Result<(remote::Pool, Option<local::LocalWorkers>)> {
        let mut sources = self.sources.clone();
        let mut settings = self.settings.clone();
        if let Some(f) = &self.token_file {
            let t = std::fs::read_to_string(f).map_err(|e| anyhow::anyhow!("--token-file {}: {e}", f.display()))?;
            settings.token = Some(t.trim().to_string());
        }
        if let (Some(dir), Some(n)) = (&sources.rendezvous, self.expect_workers) {
            cluster::wait_for_workers(dir, n, settings.wait_for_workers)?;
        }
        let local = if self.local > 0 {
            let w = local::LocalWorkers::spawn(self.local, threads, self.token_file.as_deref(), &[])?;
            sources.addresses.extend(w.addresses.iter().cloned());
            Some(w)
        } else {
            None
        };
        Ok((remote::Pool::new(objective, sources, settings)?, local))
    }
}

/// What a finished job reports: its typed result (written to `result.json`), a short human
/// summary and further files.
#[derive(Debug)]
pub struct Outcome {
    /// What the job found.
    pub result: JobResult,
    /// Lines printed to the terminal.
    pub summary: Vec<String>,
    /// Further files (name in the output directory, content): CSV, VTU.
    pub files: Files,
}

/// Files a job writes beside `result.json`: (name in the output directory, content).
pub type Files = Vec<(String, String)>;

/// What a job of each kind found: a stage of a `subject` job reads the result of the stage
/// before it as this value; JSON only when `result.json` is written.
#[derive(Debug, serde::Serialize)]
#[serde(untagged)]
pub enum JobResult {
    Cantilever(cantilever::Solved),
    Calibrate(Box<calibrate::found::Calibration>),
    Simulate(simulate::Simulated),
    Land2015(land2015::Solved),
    Synthesize(synthesize::Synthesized),
    Diagnose(Box<diagnose::Diagnosed>),
    Import(Box<import::ImportReport>),
    Subject(Box<subject::Subject>),
}

impl JobResult {
    /// Why a job that ran counts as failed (a calibration that could not start, say).
    pub fn failed(&self) -> Option<&str> {
        match self {
            JobResult::Calibrate(c) => c.failed.as_deref(),
            _ => None,
        }
    }

    /// The `result.json` value.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("results serialise")
    }
}

/// Runs a validated job and writes `out_dir/result.json` (created first: an unwritable
/// output is an error before any simulation runs). A job that ran but failed (a calibration
/// that could not start, say; `failed` in `result.json`) writes its files, then is an error.
pub fn run(job: &job::Job, out_dir: &Path, threads: usize, dispatch: &Dispatch) -> anyhow::Result<Outcome> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| anyhow::anyhow!("cannot create output directory {}: {e}", out_dir.display()))?;
    let outcome = match job {
        job::Job::Cantilever(c) => cantilever::run(c, threads)?,
        job::Job::Calibrate(c) => calibrate::run(c, out_dir, threads, dispatch)?,
        job::Job::Simulate(s) => simulate::run(s, threads)?,
        job::Job::Land2015(l) => land2015::run(l, threads)?,
        job::Job::Synthesize(s) => synthesize::run(s, threads)?,
        job::Job::Diagnose(d) => diagnose::run(d, out_dir, threads, dispatch)?,
        job::Job::Import(i) => import::run(i)?,
        job::Job::Subject(s) => subject::run(s, out_dir, threads, dispatch)?,
    };
    for (name, content) in &outcome.files {
        let path = out_dir.join(name);
        std::fs::write(&path, content).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    }
    let path = out_dir.join("result.json");
    std::fs::write(&path, serde_json::to_string_pretty(&outcome.result.to_json())? + "\n")
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
    if let Some(why) = outcome.result.failed() {
        anyhow::bail!("{why}; what it has is in {}", out_dir.display());
    }
    Ok(outcome)
}
