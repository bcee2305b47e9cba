//! The calibration's progress: a bar on a terminal (indicatif, on stderr), plain lines — one
//! per iteration — when stderr is a log file, so a long job under Slurm is never silent.

use indicatif::{ProgressBar, ProgressStyle};
use lvcal_core::calibration::optim::Iteration;

/// Announces a stage of a long job (`subject: passive`, `diagnose [12.0 s] baseline fit`) on
/// stderr, and as a `tracing` event of target `lvcal::progress` with the field `stage`.
pub fn stage(text: &str) {
    if !reported_elsewhere() {
        eprintln!("lvcal: {text}");
    }
    tracing::info!(target: "lvcal::progress", stage = text);
}

/// Whether a `tracing` subscriber takes the progress events (a host's display): then nothing
/// is drawn or printed on stderr.
fn reported_elsewhere() -> bool {
    tracing::enabled!(target: "lvcal::progress", tracing::Level::INFO)
}

/// Iterations done of the allowed maximum, with the cost and evaluations so far.
#[derive(Clone)]
pub struct Progress {
    bar: ProgressBar,
    /// stderr is not a terminal: print lines instead of drawing the bar.
    lines: bool,
}

impl Progress {
    /// A bar over `max_iterations`.
    pub fn new(max_iterations: usize) -> Self {
        let bar = ProgressBar::new(max_iterations as u64);
        bar.set_style(
            ProgressStyle::with_template("{elapsed_precise} iteration {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        use std::io::IsTerminal;
        if reported_elsewhere() {
            bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            return Self { bar, lines: false };
        }
        Self { bar, lines: !std::io::stderr().is_terminal() }
    }

    /// Shows an accepted iteration, and reports it as a `tracing` event of target
    /// `lvcal::progress` (fields `iteration`, `cost`, `evaluations`) for a host's own display
    /// (the Python package's callback).
    pub fn iteration(&self, it: &Iteration) {
        tracing::info!(target: "lvcal::progress", iteration = it.k, cost = it.cost, evaluations = it.evaluations);
        self.bar.set_position(it.k as u64);
        self.bar.set_message(format!("cost {:.6e}, {} evaluations", it.cost, it.evaluations));
        if self.lines {
            eprintln!(
                "lvcal: iteration {} [{:.0} s]: cost {:.6e}, {} evaluations",
                it.k,
                self.bar.elapsed().as_secs_f64(),
                it.cost,
                it.evaluations
            );
        }
    }

    /// Shows the jobs of the current batch and the workers alive.
    pub fn batch(&self, done: usize, total: usize, alive: usize) {
        self.bar.set_message(format!("jobs {done}/{total}, {alive} workers alive"));
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
