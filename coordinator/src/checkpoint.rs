//! The evaluation log and checkpoints of a calibration.
//!
//! Every evaluation with a result — values, or a model failure (the simulation failed for
//! those parameters) — is appended to `evaluations.jsonl` (θ as exact bit patterns and its
//! result) as it completes, and `checkpoint.json` is rewritten after every iteration. An
//! evaluation that was unavailable (no worker, a deadline) has no result and is not logged.
//! The log's first line holds the objective's hash, and a resume refuses another objective's.
//! The optimiser is deterministic, so `--resume` simply runs it again with the log preloaded:
//! the evaluations already done are answered from the log (none is redone) and the run
//! continues to the same result as an uninterrupted one.

use lvcal_core::calibration::optim::{EvalFailure, Evaluator, Iteration};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// One logged evaluation.
#[derive(Serialize, Deserialize, schemars::JsonSchema)]
struct Entry {
    /// θ as IEEE-754 bit patterns (exact).
    theta_bits: Vec<u64>,
    /// θ, readable.
    theta: Vec<f64>,
    /// The predictions as bit patterns (JSON decimal round trips are not always exact).
    values_bits: Option<Vec<u64>>,
    failure: Option<String>,
}

/// The first line of a log: whose evaluations it holds.
#[derive(Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct Header {
    objective_hash: String,
}

/// What every entry of an objective's log must hold: θ of `parameters` values, and a
/// prediction of `outputs` finite values (or a failure).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Parameters θ sets.
    pub parameters: usize,
    /// Values one evaluation predicts.
    pub outputs: usize,
}

impl Shape {
    /// The shape of `objective`'s evaluations.
    pub fn of(objective: &lvcal_core::calibration::objective::Objective) -> Self {
        Self { parameters: objective.names().len(), outputs: objective.outputs_len() }
    }

    /// Why `entry` cannot be one of this objective's evaluations, if it cannot.
    fn refuses(&self, entry: &Entry) -> Option<String> {
        if entry.theta_bits.len() != self.parameters {
            return Some(format!(
                "θ has {} values, the objective {} parameters",
                entry.theta_bits.len(),
                self.parameters
            ));
        }
        let values = entry.values_bits.as_ref()?;
        if values.len() != self.outputs {
            return Some(format!("{} predicted values, the objective predicts {}", values.len(), self.outputs));
        }
        values.iter().any(|b| !f64::from_bits(*b).is_finite()).then(|| "a predicted value is not finite".to_string())
    }
}

/// An evaluation log: the results known (loaded or logged this run) and the file they go to.
pub struct Log {
    known: HashMap<Vec<u64>, Result<Vec<f64>, EvalFailure>>,
    file: std::fs::File,
    path: PathBuf,
    /// Evaluations answered from the log.
    pub reused: usize,
}

impl Log {
    /// The log of the objective `hash` at `path`; with `resume`, its entries are loaded first
    /// and new ones appended, else it starts empty. Its first line names the objective, and a
    /// resume refuses the log of another (naming both hashes): its answers would be another
    /// model's. Every entry is checked against the objective's `shape`: a resume refuses a log
    /// with an entry that is not one of its evaluations (naming the log and the line), and
    /// skips only a last line cut short by a kill.
    pub fn open(path: &Path, hash: &str, shape: Shape, resume: bool) -> anyhow::Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("cannot create the log's directory {}: {e}", dir.display()))?;
        }
        let mut known = HashMap::new();
        if resume {
            let text = std::fs::read_to_string(path)
                .map_err(|e| anyhow::anyhow!("--resume: cannot read {}: {e}", path.display()))?;
            let header = text.lines().next().and_then(|l| serde_json::from_str::<Header>(l).ok());
            match header {
                Some(h) if h.objective_hash == hash => {}
                Some(h) => anyhow::bail!(
                    "--resume: {} is the log of objective {}, not of this job's objective {hash}; \
                     resume into the output directory of the same job, or start afresh",
                    path.display(),
                    h.objective_hash
                ),
                None if text.trim().is_empty() => {}
                None => anyhow::bail!("--resume: {} does not start with its objective's hash", path.display()),
            }
            let lines: Vec<&str> = text.lines().collect();
            for (k, line) in lines.iter().enumerate().skip(1) {
                let at = || format!("--resume: {} line {}", path.display(), k + 1);
                let e = match serde_json::from_str::<Entry>(line) {
                    Ok(e) => e,
                    // A line cut by a kill is incomplete: ignore it (that evaluation is redone).
                    Err(_) if k + 1 == lines.len() => continue,
                    Err(why) => anyhow::bail!("{}: not an evaluation ({why}); start afresh without --resume", at()),
                };
                if let Some(why) = shape.refuses(&e) {
                    anyhow::bail!("{}: {why}; start afresh without --resume", at());
                }
                let r = match (e.values_bits, e.failure) {
                    (Some(v), _) => Ok(v.into_iter().map(f64::from_bits).collect()),
                    (None, reason) => Err(EvalFailure::model(reason.unwrap_or_default())),
                };
                known.insert(e.theta_bits, r);
            }
        }
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(resume)
            .write(true)
            .truncate(!resume)
            .open(path)
            .map_err(|e| anyhow::anyhow!("cannot open the evaluation log {}: {e}", path.display()))?;
        if file.metadata().map(|m| m.len() == 0).unwrap_or(true) {
            let line = serde_json::to_string(&Header { objective_hash: hash.to_string() }).expect("serialises");
            writeln!(file, "{line}").map_err(|e| anyhow::anyhow!("cannot write {}: {e}", path.display()))?;
        }
        Ok(Self { known, file, path: path.to_path_buf(), reused: 0 })
    }

    /// Answers `points` from the log, evaluating the missing ones on `inner` and logging them.
    pub fn evaluate(&mut self, inner: &mut dyn Evaluator, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        let missing: Vec<Vec<f64>> = points.iter().filter(|p| !self.known.contains_key(&bits(p))).cloned().collect();
        self.reused += points.len() - missing.len();
        // Unavailable evaluations are answered this once and never remembered or logged: a later
        // batch, or a resumed run, asks again.
        let mut unavailable = HashMap::new();
        if !missing.is_empty() {
            for (p, r) in missing.iter().zip(inner.evaluate(&missing)) {
                let (values_bits, failure) = match &r {
                    Ok(v) => (Some(bits(v)), None),
                    Err(f) if f.is_model() => (None, Some(f.reason.clone())),
                    Err(f) => {
                        unavailable.insert(bits(p), f.clone());
                        continue;
                    }
                };
                let line =
                    serde_json::to_string(&Entry { theta_bits: bits(p), theta: p.clone(), values_bits, failure })
                        .expect("entries serialise");
                // A result that cannot be logged would be lost to a resume: the run stops
                // (unavailable), saying why, instead of going on without its log.
                if let Err(e) = writeln!(self.file, "{line}").and_then(|_| self.file.flush()) {
                    let why = format!("cannot write the evaluation log {}: {e}", self.path.display());
                    unavailable.insert(bits(p), EvalFailure::unavailable(why));
                    continue;
                }
                self.known.insert(bits(p), r);
            }
        }
        points
            .iter()
            .map(|p| {
                let b = bits(p);
                unavailable.get(&b).map_or_else(|| self.known[&b].clone(), |f| Err(f.clone()))
            })
            .collect()
    }
}

fn bits(theta: &[f64]) -> Vec<u64> {
    theta.iter().map(|v| v.to_bits()).collect()
}

/// An evaluator that logs to, and answers from, `evaluations.jsonl`, and rewrites
/// `checkpoint.json` after every iteration.
pub struct Logged<'a> {
    inner: &'a mut dyn Evaluator,
    log: Log,
    checkpoint: PathBuf,
    /// Shows every iteration.
    pub progress: Option<crate::progress::Progress>,
}

impl<'a> Logged<'a> {
    /// Logs into `dir`; with `resume`, first loads the log already there.
    pub fn new(
        inner: &'a mut dyn Evaluator,
        dir: &Path,
        objective: &lvcal_core::calibration::objective::Objective,
        resume: bool,
    ) -> anyhow::Result<Self> {
        let log = Log::open(&dir.join("evaluations.jsonl"), &objective.hash(), Shape::of(objective), resume)?;
        Ok(Self { inner, log, checkpoint: dir.join("checkpoint.json"), progress: None })
    }

    /// Evaluations answered from the log.
    pub fn reused(&self) -> usize {
        self.log.reused
    }
}

impl Evaluator for Logged<'_> {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        self.log.evaluate(self.inner, points)
    }

    fn iteration_done(&mut self, it: &Iteration) {
        if let Ok(json) = serde_json::to_string_pretty(it) {
            let tmp = self.checkpoint.with_extension("json.tmp");
            if std::fs::write(&tmp, json).is_ok() {
                let _ = std::fs::rename(&tmp, &self.checkpoint);
            }
        }
        if let Some(p) = &self.progress {
            p.iteration(it);
        }
        self.inner.iteration_done(it);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log that cannot be written (a full disk: /dev/full) is an error at once, naming it;
    /// one that fails later makes its evaluations unavailable, so the run stops saying why.
    #[test]
    fn a_log_that_cannot_be_written_stops_the_run_naming_it() {
        let full = Path::new("/dev/full");
        if !full.exists() {
            return;
        }
        let shape = Shape { parameters: 1, outputs: 1 };
        let e = Log::open(full, "h", shape, false).err().expect("refused").to_string();
        assert!(e.contains("/dev/full"), "{e}");
        let file = std::fs::OpenOptions::new().write(true).open(full).unwrap();
        let mut log = Log { known: HashMap::new(), file, path: full.to_path_buf(), reused: 0 };
        let mut model = |t: &[f64]| -> Result<Vec<f64>, EvalFailure> { Ok(vec![2.0 * t[0]]) };
        let out = log.evaluate(&mut model, &[vec![1.0]]);
        let f = out[0].as_ref().unwrap_err();
        assert!(!f.is_model() && f.reason.contains("/dev/full"), "{f:?}");
    }

    /// A resumed log is checked entry by entry: an entry with too few predictions, a non-finite
    /// one or θ of the wrong length is refused naming the log and its line; a corrupt line in
    /// the middle too; a last line cut short by a kill is skipped (redone).
    #[test]
    fn a_resumed_log_is_checked_entry_by_entry() {
        let dir = std::env::temp_dir().join(format!("lvcal-log-shape-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("evaluations.jsonl");
        let shape = Shape { parameters: 1, outputs: 2 };
        let entry = |theta: &[f64], values: &[f64]| {
            let e = Entry {
                theta_bits: bits(theta),
                theta: theta.to_vec(),
                values_bits: Some(bits(values)),
                failure: None,
            };
            serde_json::to_string(&e).unwrap()
        };
        let header = r#"{"objective_hash":"h"}"#;
        let write = |lines: &[String]| std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        let good = entry(&[1.0], &[2.0, 3.0]);
        write(&[header.into(), good.clone(), "{\"theta_bits\":[46".into()]);
        let log = Log::open(&path, "h", shape, true).expect("a cut last line is skipped");
        assert_eq!(log.known.len(), 1);
        for (bad, why) in [
            (entry(&[1.5], &[2.0]), "1 predicted values"),
            (entry(&[1.5], &[2.0, f64::NAN]), "not finite"),
            (entry(&[1.5, 2.0], &[2.0, 3.0]), "θ has 2 values"),
            ("not json".to_string(), "not an evaluation"),
        ] {
            write(&[header.into(), bad, good.clone()]);
            let e = Log::open(&path, "h", shape, true).err().expect("refused").to_string();
            assert!(e.contains("evaluations.jsonl line 2") && e.contains(why), "{e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
