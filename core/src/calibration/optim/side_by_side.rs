//! Independent fits run side by side: every live fit's batch of an iteration — its difference
//! Jacobian, its line-search trials — goes to one evaluator in one call, so a pool of workers
//! sees the columns of all of them at once instead of one fit's n + 1 (a cluster then has work
//! for c (n + 1) workers where one fit had it for n + 1).
//!
//! Each fit runs [`minimise`] on a thread of its own against a relay that hands its batch to
//! the caller's thread and waits; that thread waits until every live fit has asked (or
//! finished), evaluates the asks concatenated in the fits' order, and hands each its part. An
//! evaluation depends on its point alone, so every report is the one the fit gives run alone,
//! bit for bit, whatever the grouping (tested).

use super::{minimise, EvalFailure, Evaluator, Iteration, Options, Problem, Report};
use std::sync::mpsc::{channel, Receiver, Sender};

/// How a fit's parameters become a point of the evaluator's (a fit of a subset of the
/// evaluator's parameters puts them into a full vector).
pub type Embedding<'a> = Box<dyn Fn(&[f64]) -> Vec<f64> + Send + Sync + 'a>;

/// One fit: its problem, its start, and its embedding.
pub struct Fit<'a> {
    pub problem: Problem,
    pub start: Vec<f64>,
    pub embed: Embedding<'a>,
}

type Answers = Vec<Result<Vec<f64>, EvalFailure>>;

/// What a fit's thread tells the caller's.
enum Ask {
    /// Evaluate these points (already embedded) and answer on the fit's channel.
    Batch(usize, Vec<Vec<f64>>),
    /// An accepted iteration, for the evaluator's checkpoints and progress.
    Iteration(Iteration),
    /// The fit has returned (or its thread has unwound): it asks nothing more.
    Done,
}

/// The evaluator a fit's thread sees.
struct Relay<'f, 'a> {
    k: usize,
    fit: &'f Fit<'a>,
    ask: Sender<Ask>,
    answers: Receiver<Answers>,
}

impl Evaluator for Relay<'_, '_> {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Answers {
        let embedded = points.iter().map(|p| (self.fit.embed)(p)).collect();
        self.ask.send(Ask::Batch(self.k, embedded)).expect("the caller waits for every live fit");
        self.answers.recv().expect("the caller answers every batch")
    }

    fn iteration_done(&mut self, iteration: &Iteration) {
        self.ask.send(Ask::Iteration(iteration.clone())).expect("the caller waits for every live fit");
    }
}

/// Sends `Done` when the fit's thread leaves, returned or unwinding, so the caller never waits
/// for a fit that has gone.
struct Leaving(Sender<Ask>);

impl Drop for Leaving {
    fn drop(&mut self) {
        let _ = self.0.send(Ask::Done);
    }
}

/// Minimises every fit, their evaluations handed to `eval` together; the reports in the fits'
/// order, each as [`minimise`] gives it alone.
pub fn minimise_side_by_side(fits: &[Fit], opts: &Options, eval: &mut dyn Evaluator) -> Vec<Report> {
    let (ask, asks) = channel::<Ask>();
    std::thread::scope(|scope| {
        let mut replies = Vec::with_capacity(fits.len());
        let handles: Vec<_> = fits
            .iter()
            .enumerate()
            .map(|(k, fit)| {
                let (reply, answers) = channel();
                replies.push(reply);
                let ask = ask.clone();
                scope.spawn(move || {
                    let _leaving = Leaving(ask.clone());
                    let mut relay = Relay { k, fit, ask, answers };
                    minimise(&fit.problem, &fit.start, opts, &mut relay)
                })
            })
            .collect();
        drop(ask);
        let mut live = fits.len();
        while live > 0 {
            let mut round: Vec<(usize, Vec<Vec<f64>>)> = Vec::new();
            while round.len() < live {
                match asks.recv().expect("a live fit's thread holds a sender") {
                    Ask::Batch(k, points) => round.push((k, points)),
                    Ask::Iteration(it) => eval.iteration_done(&it),
                    Ask::Done => live -= 1,
                }
            }
            if round.is_empty() {
                break;
            }
            round.sort_by_key(|(k, _)| *k);
            let points: Vec<Vec<f64>> = round.iter().flat_map(|(_, p)| p.iter().cloned()).collect();
            let mut answers = eval.evaluate(&points).into_iter();
            for (k, asked) in &round {
                // A fit whose thread has gone no longer listens; its answers are dropped.
                let _ = replies[*k].send(answers.by_ref().take(asked.len()).collect());
            }
        }
        handles.into_iter().map(|h| h.join().expect("a fit's thread panicked")).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a exp(b x) + c at six x, the fits of subsets of (a, b, c) embedded in the full vector.
    fn model(t: &[f64]) -> Result<Vec<f64>, EvalFailure> {
        if t[1] > 2.0 {
            return Err(EvalFailure::model("b above 2"));
        }
        Ok((0..6).map(|i| t[0] * (t[1] * i as f64 * 0.4).exp() + t[2]).collect())
    }

    fn fits() -> Vec<Fit<'static>> {
        let data: Vec<f64> =
            model(&[1.7, -0.8, 0.3]).unwrap().iter().enumerate().map(|(i, y)| y + 0.01 * (i as f64).sin()).collect();
        let problem = |n: usize| Problem {
            names: (0..n).map(|i| format!("p{i}")).collect(),
            lower: vec![-5.0; n],
            upper: vec![5.0; n],
            weights: vec![1.0; 6],
            data: data.clone(),
            effective_size: None,
        };
        vec![
            Fit { problem: problem(3), start: vec![1.0, -0.1, 0.0], embed: Box::new(|t: &[f64]| t.to_vec()) },
            Fit { problem: problem(2), start: vec![0.5, 0.5], embed: Box::new(|t: &[f64]| vec![t[0], t[1], 0.3]) },
            Fit { problem: problem(1), start: vec![3.0], embed: Box::new(|t: &[f64]| vec![1.7, -0.8, t[0]]) },
        ]
    }

    /// The model through a fit's embedding, counting its calls and points.
    struct Counting<'f> {
        embed: &'f (dyn Fn(&[f64]) -> Vec<f64> + Send + Sync),
        calls: usize,
        points: usize,
    }

    impl Evaluator for Counting<'_> {
        fn evaluate(&mut self, points: &[Vec<f64>]) -> Answers {
            self.calls += 1;
            self.points += points.len();
            points.iter().map(|p| model(&(self.embed)(p))).collect()
        }
    }

    #[test]
    fn side_by_side_gives_each_fit_its_own_report_bit_for_bit() {
        let fits = fits();
        let opts = Options { trial_batch: 2, ..Options::default() };
        let identity = |t: &[f64]| t.to_vec();
        let mut grouped = Counting { embed: &identity, calls: 0, points: 0 };
        let together = minimise_side_by_side(&fits, &opts, &mut grouped);
        let (mut calls, mut points, mut longest) = (0, 0, 0);
        for (fit, report) in fits.iter().zip(&together) {
            let mut alone = Counting { embed: fit.embed.as_ref(), calls: 0, points: 0 };
            assert_eq!(&minimise(&fit.problem, &fit.start, &opts, &mut alone), report);
            assert!(report.termination.is_converged(), "{:?}", report.termination);
            (calls, points, longest) = (calls + alone.calls, points + alone.points, longest.max(alone.calls));
        }
        // The same evaluations, handed over together: as many calls as the longest fit made.
        assert_eq!(grouped.points, points);
        assert_eq!(grouped.calls, longest, "{calls} calls one fit after another");
    }
}
