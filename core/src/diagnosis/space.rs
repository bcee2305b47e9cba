//! The space a diagnosis works in: the baseline's θ followed by every ψ of every candidate, one
//! objective for all of them, so any point — the baseline, a one-step start, an extended fit
//! with the other ψ at ψ₀ — is evaluated in one batch, and every simulation is counted.

use super::remembered::{Embed, Memory, Remembered};
use super::report::Prediction;
use super::score::Side;
use super::setup::{DiagnosisError, Evaluators, Setup};
use super::signals::{recording_rms, Signals};
use super::statistics::Sample;
use crate::calibration::beat::{BeatOutputs, Comparison};
use crate::calibration::objective::Objective;
use crate::calibration::optim::{
    minimise, minimise_side_by_side, EvalFailure, Evaluator, Fit, Options, Problem, Report,
};
use crate::calibration::parameter::{Param, Parameter};
use crate::error::Invalid;
use crate::measured::recording::Recording;
use crate::model::parameters::Named;

/// One ψ of the candidates, each listed once (two causes may share one): its parameter, its
/// neutral value ψ₀, its bounds and the size that sets its difference step.
pub struct Psi {
    pub parameter: Param,
    pub neutral: f64,
    pub bounds: (f64, f64),
    pub scale: f64,
}

/// A fit's report and its outputs at the fitted θ (`report.theta`).
pub struct Fitted {
    pub report: Report,
    pub model: Vec<f64>,
}

/// (θ, every ψ): the baseline problem, the ψ table, the held-out beats, and the simulations run.
pub struct Space<'a> {
    pub setup: &'a Setup,
    pub signals: Signals,
    outputs: BeatOutputs,
    /// The baseline's problem (θ only), weighted by the noise.
    pub problem: Problem,
    /// The baseline's parameters, then every ψ, in the order of the columns.
    pub ids: Vec<Param>,
    /// The ψ in the order they follow θ.
    pub psi: Vec<Psi>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    heldout: Vec<(Objective, Recording, Memory)>,
    /// The recorded beat's simulations so far, by point ([`super::remembered`]).
    memory: Memory,
    /// The simulations run (a point asked again is not run again).
    pub simulations: usize,
    /// The points asked again, answered from memory.
    pub remembered: usize,
    /// The simulations of each step so far, in order ([`Space::tally`]).
    pub steps: Vec<super::report::StepCount>,
}

impl<'a> Space<'a> {
    /// The space of `setup`; an error names a ψ that is also a baseline parameter.
    pub fn of(setup: &'a Setup) -> Result<Self, DiagnosisError> {
        let rec = &setup.recording;
        let signals = Signals::of(rec, setup.noise.as_ref())?;
        let (data, weights) = (signals.data(), signals.weights());
        let problem = Problem {
            effective_size: signals.effective_size(),
            ..Parameter::problem(&setup.parameters, data, weights)
        };
        let mut psi: Vec<Psi> = Vec::new();
        for c in &setup.causes {
            for x in &c.parameters {
                if setup.parameters.iter().any(|b| b.name == x.parameter) {
                    let why = format!("`{}` of cause `{}` is a baseline parameter", x.parameter, c.name);
                    return Err(Invalid::new("catalogue", why).into());
                }
                if !psi.iter().any(|r| r.parameter == x.parameter) {
                    let v = x
                        .neutral_value(&setup.model, &setup.measurement)
                        .map_err(|e| Invalid::from(e).within("catalogue"))?;
                    psi.push(Psi { parameter: x.parameter, neutral: v, bounds: x.bounds(v), scale: x.step_scale(v) });
                }
            }
        }
        let ids: Vec<Param> =
            Parameter::ids(&setup.parameters).into_iter().chain(psi.iter().map(|x| x.parameter)).collect();
        let lower = problem.lower.iter().copied().chain(psi.iter().map(|x| x.bounds.0)).collect();
        let upper = problem.upper.iter().copied().chain(psi.iter().map(|x| x.bounds.1)).collect();
        let heldout = setup
            .heldout
            .iter()
            .map(|h| {
                let mut m = setup.model.clone();
                m.cycle = h.cycle.clone();
                let out = BeatOutputs::of_recording(&h.recording, Comparison::Series, setup.measurement);
                let objective = Objective::Beat { ventricle: Box::new(m), names: ids.clone(), outputs: out };
                (objective, h.recording.clone(), Memory::default())
            })
            .collect();
        let outputs = BeatOutputs::of_recording(rec, Comparison::Series, setup.measurement);
        Ok(Self {
            setup,
            signals,
            outputs,
            problem,
            ids,
            psi,
            lower,
            upper,
            heldout,
            memory: Memory::default(),
            simulations: 0,
            remembered: 0,
            steps: Vec::new(),
        })
    }

    /// The number of baseline parameters.
    pub fn p(&self) -> usize {
        self.setup.parameters.len()
    }

    /// The column of `parameter` (a θ or a ψ).
    pub fn column(&self, parameter: Param) -> usize {
        self.ids.iter().position(|x| *x == parameter).expect("listed")
    }

    /// The columns of θ and then of `psi`.
    pub fn columns(&self, psi: &[Param]) -> Vec<usize> {
        (0..self.p()).chain(psi.iter().map(|x| self.column(*x))).collect()
    }

    /// Where a cause's ψ₀ lies in its range, its ψ at `columns`: on a bound only for one
    /// parameter ([`Side`]: several are tested as if inside).
    pub fn side(&self, columns: &[usize]) -> Side {
        match columns {
            [col] => {
                let row = &self.psi[col - self.p()];
                Side::of(row.neutral, row.bounds)
            }
            _ => Side::Inside,
        }
    }

    /// The recorded beat's objective of the parameters `ids`.
    pub fn objective(&self, ids: &[Param]) -> Objective {
        self.objective_of(&self.setup.model, ids)
    }

    /// The objective of the parameters `ids` on `model` (the setup's on another lattice).
    pub fn objective_of(&self, model: &crate::model::heart::HeartModel, ids: &[Param]) -> Objective {
        Objective::Beat { ventricle: Box::new(model.clone()), names: ids.to_vec(), outputs: self.outputs.clone() }
    }

    /// Fits the parameters at `columns` from `start` (their values) within their bounds, and
    /// evaluates the fit once more for its outputs.
    pub fn fit(&mut self, ev: &mut dyn Evaluators, columns: &[usize], start: &[f64]) -> Result<Fitted, DiagnosisError> {
        let problem = self.problem_of(columns);
        self.fit_problem(ev, columns, problem, start, &self.setup.optimiser.clone())
    }

    /// [`Space::fit`] of `problem` (the columns' data, weights and bounds) with `options`.
    /// `columns` hold every θ; the ψ not among them are at their neutral values.
    pub fn fit_problem(
        &mut self,
        ev: &mut dyn Evaluators,
        columns: &[usize],
        problem: Problem,
        start: &[f64],
        options: &Options,
    ) -> Result<Fitted, DiagnosisError> {
        debug_assert!((0..self.p()).all(|c| columns.contains(&c)), "a fit refits every θ");
        let centre = self.neutral();
        let columns = columns.to_vec();
        let mut e = self.evaluator(ev, Some(Box::new(move |theta: &[f64]| point_of(&centre, &columns, theta))))?;
        let report = Self::ran(&problem, minimise(&problem, start, options, &mut e))?;
        let model = e.evaluate(std::slice::from_ref(&report.theta)).pop().expect("one");
        Self::fitted(&problem, report, model)
    }

    /// The setup's θ₀ and every ψ at its neutral value.
    fn neutral(&self) -> Vec<f64> {
        Parameter::starts(&self.setup.parameters).into_iter().chain(self.psi.iter().map(|x| x.neutral)).collect()
    }

    /// An evaluator of the recorded beat over every column, answering the points it has seen
    /// from memory and counting the simulations it runs; `embed` puts a fit's parameters into
    /// a point of every column.
    pub fn evaluator<'s>(
        &'s mut self,
        ev: &'s mut dyn Evaluators,
        embed: Option<Embed<'s>>,
    ) -> Result<Remembered<'s>, DiagnosisError> {
        let inner = ev.evaluator(&self.objective(&self.ids))?;
        let (memory, ran, reused) = (&mut self.memory, &mut self.simulations, &mut self.remembered);
        Ok(Remembered { inner, memory, ran, reused, embed })
    }

    /// Fits, side by side ([`minimise_side_by_side`]: every fit's batch of an iteration in one
    /// call), each (columns, start) of `fits` as [`Space::fit`] fits it alone, the columns
    /// not fitted at their values in `centre` (every column's value); then every fit's outputs
    /// in one batch. The reports are [`Space::fit`]'s bit for bit: a ψ at its neutral value is
    /// the model without it.
    pub fn fit_side_by_side(
        &mut self,
        ev: &mut dyn Evaluators,
        centre: &[f64],
        fits: &[(Vec<usize>, Vec<f64>)],
    ) -> Result<Vec<Fitted>, DiagnosisError> {
        let side: Vec<Fit> = fits
            .iter()
            .map(|(columns, start)| {
                let (columns, centre) = (columns.clone(), centre.to_vec());
                Fit {
                    problem: self.problem_of(&columns),
                    start: start.clone(),
                    embed: Box::new(move |theta: &[f64]| point_of(&centre, &columns, theta)),
                }
            })
            .collect();
        let options = self.setup.optimiser.clone();
        let mut e = self.evaluator(ev, None)?;
        let reports = minimise_side_by_side(&side, &options, &mut e);
        let reports = side.iter().zip(reports).map(|(f, r)| Self::ran(&f.problem, r)).collect::<Result<Vec<_>, _>>()?;
        let at: Vec<Vec<f64>> = side.iter().zip(&reports).map(|(f, r)| (f.embed)(&r.theta)).collect();
        let models = e.evaluate(&at);
        side.iter()
            .zip(reports)
            .zip(models)
            .map(|((f, report), model)| Self::fitted(&f.problem, report, model))
            .collect()
    }

    /// The problem of the columns `columns`: the baseline's data and weights, their bounds.
    pub fn problem_of(&self, columns: &[usize]) -> Problem {
        Problem {
            names: columns.iter().map(|&c| self.ids[c].name().to_string()).collect(),
            lower: columns.iter().map(|&c| self.lower[c]).collect(),
            upper: columns.iter().map(|&c| self.upper[c]).collect(),
            ..self.problem.clone()
        }
    }

    /// A fit's report, or the error that it could not run.
    fn ran(problem: &Problem, report: Report) -> Result<Report, DiagnosisError> {
        if report.cost.is_finite() {
            Ok(report)
        } else {
            Err(DiagnosisError::DidNotRun { names: problem.names.clone(), why: report.termination.brief() })
        }
    }

    /// A fit's report with its outputs at θ̂; an error where its θ̂ fails.
    fn fitted(
        problem: &Problem,
        report: Report,
        model: Result<Vec<f64>, EvalFailure>,
    ) -> Result<Fitted, DiagnosisError> {
        let model = model.map_err(|failure| DiagnosisError::AtFit { names: problem.names.clone(), failure })?;
        Ok(Fitted { report, model })
    }

    /// Records the simulations since the last step as the step `step` (a step that ran none
    /// is left out).
    pub fn tally(&mut self, step: impl Into<String>) {
        let before: usize = self.steps.iter().map(|s| s.simulations).sum();
        if self.simulations > before {
            self.steps.push(super::report::StepCount {
                round: 0,
                step: step.into(),
                simulations: self.simulations - before,
            });
        }
    }

    /// The outputs at each of `points` (every column's value), in one batch.
    pub fn evaluate(
        &mut self,
        ev: &mut dyn Evaluators,
        points: &[Vec<f64>],
    ) -> Result<Vec<Result<Vec<f64>, EvalFailure>>, DiagnosisError> {
        Ok(self.evaluator(ev, None)?.evaluate(points))
    }

    /// Every held-out beat predicted at each of `points` (every column's value): one batch
    /// per beat, so a pool has every point of it at once; per point, each beat's prediction.
    pub fn predict(
        &mut self,
        ev: &mut dyn Evaluators,
        points: &[Vec<f64>],
    ) -> Result<Vec<Vec<Prediction>>, DiagnosisError> {
        let (ran, reused) = (&mut self.simulations, &mut self.remembered);
        let mut by_point = vec![Vec::new(); points.len()];
        for (o, rec, memory) in &mut self.heldout {
            let (ran, reused) = (&mut *ran, &mut *reused);
            let mut e = Remembered { inner: ev.evaluator(o)?, memory, ran, reused, embed: None };
            for (predictions, y) in by_point.iter_mut().zip(e.evaluate(points)) {
                predictions.push(match y {
                    Ok(y) => Prediction::Rms(recording_rms(rec, &y)),
                    Err(f) => Prediction::Failed { failed: f.to_string() },
                });
            }
        }
        Ok(by_point)
    }

    /// The weighted squared residuals w (d − m)² of `model` against the recording.
    fn squares<'m>(&'m self, model: &'m [f64]) -> impl Iterator<Item = f64> + 'm {
        let p = &self.problem;
        p.data.iter().zip(model).zip(&p.weights).map(|((d, m), w)| w * (d - m).powi(2))
    }

    /// The weighted RSS of `model` against the recording.
    pub fn rss(&self, model: &[f64]) -> f64 {
        self.squares(model).sum()
    }

    /// What a fit with `parameters` parameters and outputs `model` measures a gain against: for
    /// white noise its n, RSS/(n − parameters) and n − parameters; with correlated noise the
    /// effective n = Σ n/κ (AIC and BIC count independent data), the long-run residual
    /// variance Σ κ e²/(n − parameters) ([`Signals::long_run`]) and the sum of squares' degrees
    /// of freedom less the parameters ([`Signals::square_dof`]).
    pub fn sample(&self, model: &[f64], parameters: usize) -> Sample {
        let n = self.problem.data.len();
        match (self.signals.long_run(self.squares(model)), self.signals.effective_size()) {
            (Some(long_run), Some(effective)) => Sample {
                n: effective,
                variance: long_run / (n - parameters).max(1) as f64,
                dof: (self.signals.square_dof() - parameters as f64).max(1.0),
            },
            _ => Sample::white(self.rss(model), n, parameters),
        }
    }
}

/// `centre` (every column's value) with the values `theta` at `columns`.
pub fn point_of(centre: &[f64], columns: &[usize], theta: &[f64]) -> Vec<f64> {
    let mut x = centre.to_vec();
    for (&c, t) in columns.iter().zip(theta) {
        x[c] = *t;
    }
    x
}
