//! An extended fit (DESIGN §9, step 5): one cause fitted on top of a reference fit — the
//! baseline, or the causes a forward step has named — with its gain, lack of fit and held-out
//! predictions.

use super::catalogue::Cause;
use super::lack_of_fit::lack_of_fit;
use super::linear::Linear;
use super::report::{Bound, Candidate, Estimate, Test};
use super::score::Side;
use super::setup::{DiagnosisError, Evaluators};
use super::space::{point_of, Fitted, Space};
use super::statistics::Gain;
use crate::calibration::optim::Report;
use crate::calibration::parameter::Param;
use crate::model::parameters::Named;

/// Fits `cause` on top of a reference fit — its point (every column's value), the columns it
/// fitted and its weighted RSS — from `from` (every column's value), and fills `cand` with the
/// fit, its gain over the reference, its lack of fit and its held-out predictions.
pub fn extend(
    space: &mut Space,
    ev: &mut dyn Evaluators,
    lin: &Linear,
    reference: (&[f64], &[usize], f64),
    cause: &Cause,
    from: &[f64],
    cand: &mut Candidate,
) -> Result<Extended, DiagnosisError> {
    let (columns, start) = columns_and_start(space, reference.1, cause, from);
    let f = space.fit(ev, &columns, &start)?;
    let e = complete(space, lin, reference, cause, (columns, f), cand);
    cand.heldout_rms = space.predict(ev, std::slice::from_ref(&e.point))?.pop().expect("one point");
    Ok(e)
}

/// The columns an extended fit of `cause` on top of the columns `fitted` fits, and its start
/// there from `from` (every column's value).
pub fn columns_and_start(space: &Space, fitted: &[usize], cause: &Cause, from: &[f64]) -> (Vec<usize>, Vec<f64>) {
    let psi = cause.parameters.iter().map(|x| space.column(x.parameter));
    let columns: Vec<usize> = fitted.iter().copied().chain(psi).collect();
    let start = columns.iter().map(|&c| from[c]).collect();
    (columns, start)
}

/// An extended fit, made: its gain over the reference and its lack of fit, into `cand`
/// ([`extend`]'s second half, but for the held-out beats; the first may run side by side with
/// other candidates', [`Space::fit_side_by_side`], and their held-out beats in one batch).
pub fn complete(
    space: &Space,
    lin: &Linear,
    (at, fitted, reference): (&[f64], &[usize], f64),
    cause: &Cause,
    (columns, f): (Vec<usize>, Fitted),
    cand: &mut Candidate,
) -> Extended {
    let k = cause.parameters.len();
    let at_bound = space.side(&columns[fitted.len()..]) != Side::Inside;
    let gain = Gain::of(reference, space.rss(&f.model), space.sample(&f.model, fitted.len() + k), k, at_bound);
    let p = space.p();
    let (estimated, theta): (Vec<Estimate>, Vec<Estimate>) = columns
        .iter()
        .enumerate()
        .map(|(i, &c)| estimate(&f.report, i, space.ids[c], (c >= p).then(|| space.psi[c - p].neutral)))
        .partition(|e| e.neutral.is_some());
    cand.parameters = estimated[estimated.len() - k..].to_vec();
    cand.theta = theta;
    cand.fitted = true;
    cand.stop_reason = Some(f.report.termination.brief());
    cand.lr = Some(Test { statistic: gain.statistic, p_value: gain.p_value });
    cand.delta_aic = Some(gain.delta_aic);
    cand.delta_bic = Some(gain.delta_bic);
    cand.rms = Some(space.signals.rms(&f.model));
    let design: Vec<usize> = columns
        .iter()
        .enumerate()
        .filter(|(i, _)| !f.report.active_bounds.iter().any(|(k, _)| k == i))
        .map(|(_, &col)| col)
        .collect();
    cand.lack_of_fit = Some(lack_of_fit(&space.signals, &f.model, &lin.weighted(&design)));
    let point = point_of(at, &columns, &f.report.theta);
    let rss = space.rss(&f.model);
    cand.rss_fitted = Some(rss);
    cand.model = Some(f.model.clone());
    Extended { point, columns, rss, psi: estimated, model: f.model }
}

/// An extended fit: every column's value at it, the columns it fitted, its weighted RSS and
/// the estimates of every ψ it fitted.
#[derive(Clone)]
pub struct Extended {
    pub point: Vec<f64>,
    pub columns: Vec<usize>,
    pub rss: f64,
    pub psi: Vec<Estimate>,
    /// Its outputs.
    pub model: Vec<f64>,
}

/// The fit's estimate of its parameter `i` (`id`, with ψ₀ `neutral` for an extension): value,
/// standard error, interval, and the bound it ended on, if any.
pub fn estimate(report: &Report, i: usize, id: Param, neutral: Option<f64>) -> Estimate {
    let unc = report.uncertainty.as_ref();
    let at_bound =
        report.active_bounds.iter().find(|(k, _)| *k == i).map(|b| if b.1 { Bound::Upper } else { Bound::Lower });
    Estimate {
        name: id.name().into(),
        value: report.theta[i],
        std_error: unc.map(|u| u.std_errors[i]).filter(|s| s.is_finite()),
        ci95: unc.map(|u| [u.ci95[i].0, u.ci95[i].1]).filter(|c| c[0].is_finite()),
        neutral,
        at_bound,
        step_left_se: report.step_left_se.as_ref().map(|s| s[i]).filter(|s| s.is_finite()),
    }
}
