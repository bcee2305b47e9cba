//! What a finished job hands back: its typed result (what a later stage of a `subject` job
//! reads), the lines for the terminal and the files it writes — `result.json` serialised from
//! the result only when it is written.

use serde::Serialize;
use std::path::Path;

/// What a finished job reports: its typed result, a short human summary and further files.
#[derive(Debug)]
pub struct Outcome<R> {
    /// What the job found.
    pub result: R,
    /// Lines printed to the terminal.
    pub summary: Vec<String>,
    /// Further files (name in the output directory, content): CSV, VTU.
    pub files: Files,
}

/// Files a job writes beside `result.json`: (name in the output directory, content).
pub type Files = Vec<(String, String)>;

/// A job's result: serialised into `result.json`, and able to say that the job, though it
/// ran, failed (a calibration that could not start, say).
pub trait Finding: Serialize {
    /// Why the job counts as failed.
    fn failed(&self) -> Option<&str> {
        None
    }
}

/// Creates the output directory (before any simulation runs: an unwritable output is an error
/// first).
pub fn create(out_dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| anyhow::anyhow!("cannot create output directory {}: {e}", out_dir.display()))
}

impl<R: Finding> Outcome<R> {
    /// Writes the files and `result.json` into `out_dir`; a job that ran but failed (`failed`
    /// in `result.json`) is then an error.
    pub fn write(&self, out_dir: &Path) -> anyhow::Result<()> {
        for (name, content) in &self.files {
            let path = out_dir.join(name);
            std::fs::write(&path, content).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        }
        let path = out_dir.join("result.json");
        std::fs::write(&path, serde_json::to_string_pretty(&serde_json::to_value(&self.result)?)? + "\n")
            .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        if let Some(why) = self.result.failed() {
            anyhow::bail!("{why}; what it has is in {}", out_dir.display());
        }
        Ok(())
    }

    /// The same outcome with its result mapped by `f`.
    pub fn map<S>(self, f: impl FnOnce(R) -> S) -> Outcome<S> {
        Outcome { result: f(self.result), summary: self.summary, files: self.files }
    }
}
