//! Discretisation before physiology (issue 28): a real heart is always "finer" than the model,
//! and a misfit the model's own discretisation makes must not be blamed on a cause. Before the
//! verdict, the baseline fit θ̂ (ψ at ψ₀) is evaluated once more on the next finer lattice of
//! the same wall; the report says how much of the baseline's excess misfit that removes, and a
//! cause whose extended fit does no better than the refined lattice at θ̂ is not named.

use super::linear::Linear;
use super::report::Refined;
use super::setup::{DiagnosisError, Evaluators};
use super::space::Space;

/// The next lattice of `[transmural, rings, around]`: one more particle across the wall, 4/3
/// the rings and 3/2 the particles around, rounded up — the refinement sequence of the
/// convergence study (363 → 960 → … particles: [3, 15, 8] → [4, 20, 12]).
pub fn next_lattice([nt, nl, nc]: [usize; 3]) -> [usize; 3] {
    [nt + 1, (4 * nl).div_ceil(3), (3 * nc).div_ceil(2)]
}

/// Evaluates the baseline linearised in `lin` — its centre (θ̂, ψ₀) — on the next lattice,
/// against its weighted RSS and n − p (p its free θ).
pub fn refine(space: &mut Space, ev: &mut dyn Evaluators, lin: &Linear) -> Result<Refined, DiagnosisError> {
    let (rss, dof) = (lin.rss, (space.problem.data.len() - lin.free.len()) as f64);
    let mut model = space.setup.model.clone();
    let particles = next_lattice(model.ventricle.discretisation.particles);
    model.ventricle.discretisation.particles = particles;
    let objective = space.objective_of(&model, &space.ids);
    let y = ev.evaluator(&objective)?.evaluate(std::slice::from_ref(&lin.centre)).pop().expect("one");
    space.simulations += 1;
    Ok(match y {
        Ok(y) => {
            let fine = space.rss(&y);
            let excess = (rss - dof).max(0.0);
            let removed = if excess > 0.0 { ((rss - fine) / excess).clamp(0.0, 1.0) } else { 0.0 };
            Refined { particles, rss: Some(fine), failed: None, removed }
        }
        Err(f) => Refined { particles, rss: None, failed: Some(f.to_string()), removed: 0.0 },
    })
}

#[cfg(test)]
mod tests {
    use super::next_lattice;

    #[test]
    fn the_next_lattice_is_the_convergence_studys() {
        assert_eq!(next_lattice([3, 15, 8]), [4, 20, 12]);
        assert_eq!(next_lattice([2, 6, 4]), [3, 8, 6]);
    }
}
