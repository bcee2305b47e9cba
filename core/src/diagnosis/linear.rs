//! The baseline fit linearised (DESIGN §9): one batch of sensitivity columns of θ and of every
//! ψ at (θ̂, ψ₀), weighted by √W, with the weighted residual there. The score tests, the
//! confounding, the one-step starts, the lack of fit's null and the forward step all read it.

use super::sensitivity::columns;
use super::setup::{DiagnosisError, Evaluators};
use super::space::{Fitted, Space};
use crate::model::cycle::Phase;
use crate::model::parameters::Named;
use nalgebra::{DMatrix, DVector};

/// The linearisation at the baseline fit.
pub struct Linear {
    /// (θ̂, ψ₀): every column's value.
    pub centre: Vec<f64>,
    /// The outputs there.
    pub model: Vec<f64>,
    /// √W J, every column.
    pub every: DMatrix<f64>,
    /// √W r at the centre.
    pub e: DVector<f64>,
    /// θ's columns not held on a bound: the directions refitting θ can take.
    pub free: Vec<usize>,
    /// The weighted RSS, and the residual variance s₀² = RSS/(n − free θ) — with correlated
    /// noise Σ κ e²/(n − free θ), the long-run one ([`super::signals::Signals::long_run`]).
    pub rss: f64,
    pub s2: f64,
    /// Why a column's sensitivity could not be formed, per column.
    pub failed: Vec<Option<String>>,
    /// Each datum's signal and phase.
    pub labels: Vec<(&'static str, Phase)>,
}

impl Linear {
    /// The columns at `base` (one batch); an error names a θ whose column failed.
    pub fn at(space: &mut Space, ev: &mut dyn Evaluators, base: &Fitted) -> Result<Self, DiagnosisError> {
        let p = space.p();
        let centre: Vec<f64> = base.report.theta.iter().copied().chain(space.psi.iter().map(|x| x.neutral)).collect();
        let scale: Vec<f64> =
            (0..p).map(|i| base.report.theta[i].abs().max(1e-300)).chain(space.psi.iter().map(|x| x.scale)).collect();
        let (upper, precision) = (space.upper.clone(), space.setup.optimiser.evaluation_precision);
        let sensitivity = columns(&mut space.evaluator(ev, None)?, &centre, &upper, &scale, precision)?;
        if let Some((id, why)) =
            space.ids.iter().zip(&sensitivity.failed).take(p).find_map(|(n, f)| Some((n, f.as_ref()?)))
        {
            return Err(DiagnosisError::Sensitivity { name: id.name().into(), why: why.clone() });
        }
        let problem = &space.problem;
        let n = problem.data.len();
        let sw: Vec<f64> = problem.weights.iter().map(|w| w.sqrt()).collect();
        let model = sensitivity.centre;
        let e = Self::residual(&problem.data, &problem.weights, &model);
        let jac = sensitivity.jac;
        let every = DMatrix::from_fn(n, jac.ncols(), |i, j| sw[i] * jac[(i, j)]);
        // θ on a bound is held there by the constraint, not by the data: its column is no
        // direction refitting θ could take, so neither the score test nor the lack of fit
        // counts it.
        let free: Vec<usize> = (0..p).filter(|i| !base.report.active_bounds.iter().any(|(k, _)| k == i)).collect();
        let rss = e.norm_squared();
        let dof = (n - free.len()).max(1) as f64;
        let s2 = space.signals.long_run(e.iter().map(|e| e * e)).unwrap_or(rss) / dof;
        let labels = space
            .signals
            .signals
            .iter()
            .flat_map(|s| s.signal.phase.as_deref().expect("phases checked").iter().map(move |ph| (s.name, *ph)))
            .collect();
        Ok(Self { centre, model, every, e, free, rss, s2, failed: sensitivity.failed, labels })
    }

    /// The weighted columns `cols`.
    pub fn weighted(&self, cols: &[usize]) -> DMatrix<f64> {
        self.every.select_columns(cols)
    }

    /// The weighted residual of `model` (outputs) against `data` with `weights`.
    pub fn residual(data: &[f64], weights: &[f64], model: &[f64]) -> DVector<f64> {
        DVector::from_iterator(data.len(), data.iter().zip(model).zip(weights).map(|((d, m), w)| (d - m) * w.sqrt()))
    }
}
