//! Every simulation of a diagnosis run once (issue 30): the results kept by their point —
//! every column's value, θ and every ψ, as bit patterns — so a point asked again is answered,
//! not simulated again. A diagnosis asks many points twice: the baseline's θ̂ is the score
//! batch's centre and is evaluated once more for its outputs; an extended fit that starts at
//! the baseline takes the score batch's columns as its first Jacobian where its steps are the
//! batch's; the baseline refitted with its bounds moved starts where the score batch was taken.
//!
//! A simulation depends on its point alone, and a ψ at its neutral value is the model without
//! it (tested bit for bit over the catalogue, `every_cause_at_its_neutral_value_is_the_baseline`
//! and `a_cause_with_every_other_at_its_neutral_value_is_that_cause_alone`), so an answer from
//! memory is the simulation's, bit for bit, and what a diagnosis counts as `simulations` is what
//! its evaluators ran.

use crate::calibration::optim::{EvalFailure, Evaluator, Iteration};
use std::collections::{HashMap, HashSet};

/// The results of one objective's simulations, by point. A model failure is a result (the
/// simulation fails there, deterministically); an evaluation that was unavailable is not, and
/// is asked again.
#[derive(Default)]
pub struct Memory {
    known: HashMap<Vec<u64>, Result<Vec<f64>, EvalFailure>>,
}

/// A fit's parameters put into a point of every column (a fit of some columns, the rest at
/// their neutral values).
pub type Embed<'a> = Box<dyn Fn(&[f64]) -> Vec<f64> + 'a>;

/// An evaluator that answers from `memory`, hands only the points it has not seen (each once)
/// to `inner` in one batch, and adds their number to `ran`, the others' to `reused`.
pub struct Remembered<'a> {
    pub inner: Box<dyn Evaluator + 'a>,
    pub memory: &'a mut Memory,
    pub ran: &'a mut usize,
    pub reused: &'a mut usize,
    /// How the points asked become points of every column; `None` where they are.
    pub embed: Option<Embed<'a>>,
}

impl Evaluator for Remembered<'_> {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Vec<Result<Vec<f64>, EvalFailure>> {
        let full: Vec<Vec<f64>> = match &self.embed {
            Some(embed) => points.iter().map(|p| embed(p)).collect(),
            None => points.to_vec(),
        };
        let keys: Vec<Vec<u64>> = full.iter().map(|p| p.iter().map(|x| x.to_bits()).collect()).collect();
        // The first asking of each point not yet known: the batch to run.
        let mut asked = HashSet::new();
        let new: Vec<usize> =
            (0..keys.len()).filter(|&i| !self.memory.known.contains_key(&keys[i]) && asked.insert(&keys[i])).collect();
        *self.ran += new.len();
        *self.reused += points.len() - new.len();
        let mut unavailable = HashMap::new();
        if !new.is_empty() {
            let batch: Vec<Vec<f64>> = new.iter().map(|&i| full[i].clone()).collect();
            for (&i, r) in new.iter().zip(self.inner.evaluate(&batch)) {
                match r {
                    Err(f) if !f.is_model() => {
                        unavailable.insert(&keys[i], f);
                    }
                    r => {
                        self.memory.known.insert(keys[i].clone(), r);
                    }
                }
            }
        }
        keys.iter()
            .map(|k| unavailable.get(k).map_or_else(|| self.memory.known[k].clone(), |f| Err(f.clone())))
            .collect()
    }

    fn iteration_done(&mut self, iteration: &Iteration) {
        self.inner.iteration_done(iteration);
    }
}

#[cfg(test)]
mod tests {
    use super::{Memory, Remembered};
    use crate::calibration::optim::{EvalFailure, Evaluator};
    use std::cell::RefCell;

    /// A point asked twice — in one batch, or in a later one, or through an embedding that
    /// gives the same point — runs once; a model failure is remembered, an unavailable
    /// evaluation is not.
    #[test]
    fn a_point_asked_again_is_answered_from_memory() {
        let asked = RefCell::new(Vec::new());
        let model = |p: &[f64]| {
            asked.borrow_mut().push(p.to_vec());
            match p[0] {
                x if x < 0.0 => Err(EvalFailure::model("negative")),
                x if x > 10.0 => Err(EvalFailure::unavailable("no worker")),
                _ => Ok(vec![p[0] + 2.0 * p[1]]),
            }
        };
        let (mut memory, mut ran, mut reused) = (Memory::default(), 0, 0);
        let mut e =
            Remembered { inner: Box::new(model), memory: &mut memory, ran: &mut ran, reused: &mut reused, embed: None };
        let first = e.evaluate(&[vec![1.0, 2.0], vec![1.0, 2.0], vec![-1.0, 0.0], vec![11.0, 0.0]]);
        assert_eq!(first[0].as_ref().unwrap(), &vec![5.0]);
        assert_eq!(first[1].as_ref().unwrap(), &vec![5.0]);
        assert!(first[2].as_ref().unwrap_err().is_model());
        assert!(!first[3].as_ref().unwrap_err().is_model());
        let again = e.evaluate(&[vec![-1.0, 0.0], vec![1.0, 2.0], vec![11.0, 0.0]]);
        assert!(
            again[0].as_ref().unwrap_err().is_model() && again[1].is_ok() && !again[2].as_ref().unwrap_err().is_model()
        );
        drop(e);
        let mut e = Remembered {
            inner: Box::new(model),
            memory: &mut memory,
            ran: &mut ran,
            reused: &mut reused,
            embed: Some(Box::new(|t: &[f64]| vec![1.0, t[0]])),
        };
        assert_eq!(e.evaluate(&[vec![2.0], vec![3.0]])[1].as_ref().unwrap(), &vec![7.0]);
        drop(e);
        let asked = asked.into_inner();
        assert_eq!(asked, vec![vec![1.0, 2.0], vec![-1.0, 0.0], vec![11.0, 0.0], vec![11.0, 0.0], vec![1.0, 3.0]]);
        assert_eq!((ran, reused), (asked.len(), 4));
    }
}
