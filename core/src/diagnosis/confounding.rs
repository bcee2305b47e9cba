//! Confounding (DESIGN §9): can these data tell two candidates apart? Each candidate's weighted
//! columns are projected off the baseline's (B̃, what refitting θ cannot absorb). The part of
//! the residual candidate j explains is P_j e (P_j the projector onto B̃_j) before it is fitted,
//! its fit's change of the outputs after; of it, candidate k cannot mimic ‖(I − P_k) d_j‖².
//! Divided by s², that is a χ²(rank B̃_j) statistic of "k is
//! as good as j here": where it is not significant the data cannot separate them — at the
//! data's own signal-to-noise, which a fixed threshold on the angle between the columns
//! ignores. The smallest principal angle between the two column spaces is reported beside it,
//! and where the two most aligned directions differ most (signal and phase) says which data
//! would separate them.

use super::score::project_off;
use super::statistics::chi2_sf;
use crate::model::cycle::Phase;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// A candidate the data cannot tell from another.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Confounding {
    /// The other candidate.
    pub with: String,
    /// cos of the smallest principal angle between the two projected column spaces.
    pub cosine: f64,
    /// ‖(I − P_k) P_j e‖²/s²: what of this candidate's gain the other cannot give.
    pub separation: f64,
    /// Its p-value against χ²(rank): above the test's level, the two are not separated.
    pub p_value: f64,
    /// The signal and phase where the two candidates' most aligned effects differ most: the
    /// data that would separate them (more samples there, or a held-out beat).
    pub differ_most: String,
}

/// One candidate's projected weighted columns, with an orthonormal basis of their span.
pub struct Projected {
    basis: DMatrix<f64>,
}

impl Projected {
    /// The columns `b` projected off the baseline's `a`, and their basis (rank-revealing).
    pub fn of(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Self {
        let bt = project_off(a, b);
        let svd = bt.svd(true, false);
        let u = svd.u.expect("requested");
        let before = b.column_iter().map(|c| c.norm()).fold(0.0, f64::max);
        let keep: Vec<usize> = (0..svd.singular_values.len())
            .filter(|&i| svd.singular_values[i] > 1e-5 * before.max(f64::MIN_POSITIVE))
            .collect();
        Self { basis: u.select_columns(&keep) }
    }

    /// P e: the part of the residual `e` these columns explain, linearised.
    pub fn explained(&self, e: &DVector<f64>) -> DVector<f64> {
        self.project(e)
    }

    fn rank(&self) -> usize {
        self.basis.ncols()
    }

    fn project(&self, x: &DVector<f64>) -> DVector<f64> {
        &self.basis * (self.basis.transpose() * x)
    }
}

/// Whether candidate `j` (its projection `pj`), whose gain is `effect` (weighted outputs, off
/// the baseline's columns), is confounded with `k` at level `alpha`, the residual variance `s2`;
/// `labels` name each datum's signal and phase. Before a fit the effect is the linearised one,
/// P_j e ([`Projected::explained`]); after it, the fit's own change of the outputs, which is
/// what the linearisation misses where the baseline is far from the extended optimum.
pub fn confounded(
    effect: &DVector<f64>,
    (pj, pk): (&Projected, &Projected),
    other: &str,
    s2: f64,
    alpha: f64,
    labels: &[(&str, Phase)],
) -> Option<Confounding> {
    if pj.rank() == 0 || pk.rank() == 0 {
        return None;
    }
    let left = effect - pk.project(effect);
    let separation = left.norm_squared() / s2;
    let p_value = chi2_sf(separation, pj.rank() as f64);
    if p_value <= alpha {
        return None;
    }
    let svd = (pj.basis.transpose() * &pk.basis).svd(true, true);
    let (u, vt) = (svd.u.expect("requested"), svd.v_t.expect("requested"));
    let cosine = svd.singular_values[0].min(1.0);
    let (x, y) = (&pj.basis * u.column(0), &pk.basis * vt.row(0).transpose());
    Some(Confounding {
        with: other.to_string(),
        cosine,
        separation,
        p_value,
        differ_most: differ_most(&(x - y), labels),
    })
}

/// The signal and phase holding the largest share of `d`'s square.
fn differ_most(d: &DVector<f64>, labels: &[(&str, Phase)]) -> String {
    let mut shares: Vec<((&str, Phase), f64)> = Vec::new();
    for (v, label) in d.iter().zip(labels) {
        match shares.iter_mut().find(|(l, _)| l == label) {
            Some((_, s)) => *s += v * v,
            None => shares.push((*label, v * v)),
        }
    }
    let total: f64 = shares.iter().map(|s| s.1).sum();
    shares.into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or(String::new(), |((signal, phase), s)| {
        format!(
            "{signal} in {} ({:.0} % of the difference)",
            phase.name().to_uppercase(),
            100.0 * s / total.max(f64::MIN_POSITIVE)
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two bumps in a linear model y = Aθ + ψ_j b_j + ε: where they overlap almost entirely
    /// and the effect is small they are confounded; the same pair with the effect 30 times the
    /// noise is separated (the data's signal-to-noise decides, not the angle alone); and the
    /// datum where they differ most is named by its label.
    #[test]
    fn confounding_depends_on_the_signal_to_noise() {
        let n = 100;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let a = DMatrix::from_fn(n, 1, |_, _| 1.0);
        let bump = |c: f64| DMatrix::from_fn(n, 1, |i, _| (-((t[i] - c) / 0.1).powi(2)).exp());
        let (bj, bk) = (Projected::of(&a, &bump(0.50)), Projected::of(&a, &bump(0.52)));
        let labels: Vec<(&str, Phase)> =
            (0..n).map(|i| ("pressure", if t[i] < 0.5 { Phase::Ejection } else { Phase::Ivr })).collect();
        let effect = |size: f64| {
            let y = bump(0.50).column(0) * size;
            &y - DVector::from_element(n, y.mean())
        };
        let small = confounded(&bj.explained(&effect(1.0)), (&bj, &bk), "k", 1.0, 0.05, &labels);
        let c = small.expect("confounded at a small effect");
        assert!(c.cosine > 0.9 && c.p_value > 0.05, "{c:?}");
        assert!(confounded(&bj.explained(&effect(30.0)), (&bj, &bk), "k", 1.0, 0.05, &labels).is_none());
        // A bump far away is never confounded with this one.
        assert!(confounded(
            &bj.explained(&effect(3.0)),
            (&bj, &Projected::of(&a, &bump(0.1))),
            "far",
            1.0,
            0.05,
            &labels
        )
        .is_none());
        assert!(c.differ_most.starts_with("pressure in"), "{}", c.differ_most);
    }
}
