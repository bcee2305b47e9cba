//! What a calibration found, typed: the fitted parameters with their uncertainty, the
//! optimiser's record, and the fit against the data — the value the subject's stages read and
//! `result.json` is written from.

use crate::outcome::Finding;
use lvcal_core::calibration::optim::{Combination, Problem, Report};
use lvcal_core::calibration::parameter::Param;
use serde::ser::{SerializeMap, SerializeSeq};
use serde::{Serialize, Serializer};
use std::collections::BTreeMap;

/// A finished calibration.
#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    /// `"calibrate"`.
    pub kind: &'static str,
    /// Each fitted parameter, in the job's order.
    pub parameters: Vec<Estimate>,
    /// Final and initial cost J (dimensionless: weighted).
    pub cost: f64,
    pub initial_cost: f64,
    /// Why the optimiser stopped, and whether that is convergence.
    pub stop_reason: String,
    pub converged: bool,
    pub iterations: usize,
    pub evaluations: usize,
    pub failed_evaluations: usize,
    /// The parameters' correlation matrix (null where undetermined).
    pub correlation: Option<Vec<Vec<f64>>>,
    /// Combinations the data do not constrain, and those they constrain poorly.
    pub unidentifiable: Option<Vec<Combination>>,
    pub poorly_determined: Option<Vec<Combination>>,
    /// One row per iteration.
    pub history: Vec<HistoryRow>,
    /// Why the calibration counts as failed (it could not start, or the model failed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failed: Option<String>,
    /// Evaluations answered from the log of an earlier run (`--resume`).
    pub evaluations_from_log: usize,
    /// `"cantilever"`, `"ventricle"` (a filling curve), `"beat"` or `"beats"`.
    pub model: &'static str,
    /// Data against the fitted model.
    pub fit: Fit,
}

/// One fitted parameter.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    pub name: Param,
    /// Fitted value, its standard error and 95 % interval (its own unit; null where undetermined).
    pub value: f64,
    pub std_error: Option<f64>,
    pub ci95: Option<[f64; 2]>,
    /// Its bounds, and whether it ended on one.
    pub lower: f64,
    pub upper: f64,
    pub at_bound: bool,
    /// The Gauss–Newton step the optimiser left in this parameter, in its standard errors: ≈ 0
    /// at a solution, a stall's size otherwise (0 where a bound holds it).
    pub step_left_se: Option<f64>,
}

/// One iteration of the optimiser.
#[derive(Clone, Debug, Serialize)]
pub struct HistoryRow {
    pub iteration: usize,
    pub theta: Vec<f64>,
    pub cost: f64,
    pub mu: f64,
    pub step: lvcal_core::calibration::optim::StepKind,
    pub evaluations: usize,
}

impl Calibration {
    /// The optimiser's `report` of `problem` for parameters `ids`, with the fit against the data.
    pub fn new(ids: &[Param], problem: &Problem, report: &Report, model: &'static str, fit: Fit) -> Self {
        let unc = report.uncertainty.as_ref();
        let parameters = ids
            .iter()
            .enumerate()
            .map(|(i, &name)| Estimate {
                name,
                value: report.theta[i],
                std_error: unc.map(|u| u.std_errors[i]),
                ci95: unc.map(|u| [u.ci95[i].0, u.ci95[i].1]),
                lower: problem.lower[i],
                upper: problem.upper[i],
                at_bound: report.active_bounds.iter().any(|(k, _)| *k == i),
                step_left_se: report.step_left_se.as_ref().map(|s| s[i]),
            })
            .collect();
        let history = report
            .history
            .iter()
            .map(|h| HistoryRow {
                iteration: h.k,
                theta: h.theta.clone(),
                cost: h.cost,
                mu: h.mu,
                step: h.step,
                evaluations: h.evaluations,
            })
            .collect();
        Self {
            kind: "calibrate",
            parameters,
            cost: report.cost,
            initial_cost: report.initial_cost,
            stop_reason: report.termination.brief(),
            converged: report.termination.is_converged(),
            iterations: report.iterations,
            evaluations: report.evaluations,
            failed_evaluations: report.failed_evaluations,
            correlation: unc.map(|u| u.correlation.clone()),
            unidentifiable: unc.map(|u| u.unidentifiable.clone()),
            poorly_determined: unc.map(|u| u.poorly_determined.clone()),
            history,
            failed: None,
            evaluations_from_log: 0,
            model,
            fit,
        }
    }

    /// The fitted value of `p`, if it was fitted.
    pub fn value(&self, p: Param) -> Option<f64> {
        self.parameters.iter().find(|e| e.name == p).map(|e| e.value)
    }
}

/// Data against the fitted model.
#[derive(Clone, Debug, Serialize)]
#[serde(untagged)]
pub enum Fit {
    /// A recorded beat's.
    Beat(BeatFit),
    /// Each beat's of a family, in order.
    Beats(Vec<BeatFit>),
    /// A curve's: tip deflections against tractions, or volumes against pressures.
    Curve(Curve),
}

/// A recorded beat's fit: each signal's RMS misfit (its unit; null without a fitted model)
/// and the compared landmarks.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BeatFit {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub series_rms: Option<BTreeMap<&'static str, Option<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub landmarks: Option<Vec<LandmarkFit>>,
}

/// One landmark's pressure and volume, measured and modelled.
#[derive(Clone, Debug, Serialize)]
pub struct LandmarkFit {
    pub landmark: &'static str,
    #[serde(rename = "pressure_kPa_data")]
    pub pressure_kpa_data: f64,
    #[serde(rename = "pressure_kPa_model")]
    pub pressure_kpa_model: Option<f64>,
    pub volume_mm3_data: f64,
    pub volume_mm3_model: Option<f64>,
}

/// A fitted curve: (input, data, model) rows, its columns named by `columns` with their units.
#[derive(Clone, Debug)]
pub struct Curve {
    pub columns: [&'static str; 3],
    pub rows: Vec<(f64, f64, Option<f64>)>,
}

impl Curve {
    /// `fit.csv`: the three columns.
    pub fn csv(&self) -> String {
        let cell = |v: Option<f64>| v.filter(|v| v.is_finite()).map_or(String::new(), |v| v.to_string());
        let mut csv = self.columns.join(",") + "\n";
        for (x, d, m) in &self.rows {
            csv.push_str(&format!("{},{},{}\n", cell(Some(*x)), cell(Some(*d)), cell(*m)));
        }
        csv
    }
}

/// Rows of {input: x, data: d, model: m}, as `result.json` has them.
impl Serialize for Curve {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        struct Row<'a>(&'a [&'static str; 3], &'a (f64, f64, Option<f64>));
        impl Serialize for Row<'_> {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                let mut m = s.serialize_map(Some(3))?;
                m.serialize_entry(self.0[0], &self.1 .0)?;
                m.serialize_entry(self.0[1], &self.1 .1)?;
                m.serialize_entry(self.0[2], &self.1 .2)?;
                m.end()
            }
        }
        let mut seq = s.serialize_seq(Some(self.rows.len()))?;
        for r in &self.rows {
            seq.serialize_element(&Row(&self.columns, r))?;
        }
        seq.end()
    }
}

impl Finding for Calibration {
    fn failed(&self) -> Option<&str> {
        self.failed.as_deref()
    }
}
