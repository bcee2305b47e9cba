//! The optimiser on the NIST StRD nonlinear-regression suite: 27 problems × 2 starts, success
//! when every parameter has LRE ≥ 4 against the certified values. The count reached is pinned
//! so it cannot silently fall; a miss must never be reported as convergence with a wrong answer
//! it claims is optimal — misses are listed with the optimiser's own stop reason.

use lvcal::nist::{load, lre, NAMES};
use lvcal_core::optim::{minimise, EvalFailure, Options, Problem};

/// Problem-starts solved (LRE ≥ 4 on every parameter) — the goal is ≥ 50 of 54. Missed:
/// MGH17 start 1 (a degenerate local minimum, b5 → ∞, reported as no progress) and MGH10
/// start 1 (maximum iterations).
const PINNED_SOLVED: usize = 52;

pub fn nist_options() -> Options {
    Options {
        eps_cost: 0.0,
        eps_gradient: 1e-12,
        eps_step: 1e-12,
        eps_reduction: 1e-15,
        max_iterations: 1000,
        ..Options::default()
    }
}

#[test]
fn nist_suite() {
    let mut solved = 0;
    let mut misses = Vec::new();
    for name in NAMES {
        let p = load(name);
        for (s, start) in p.starts.iter().enumerate() {
            let names = (1..=start.len()).map(|i| format!("b{i}")).collect();
            let problem = Problem::unbounded(names, p.response());
            let mut eval = |b: &[f64]| -> Result<Vec<f64>, EvalFailure> { Ok(p.predict(b)) };
            let report = minimise(&problem, start, &nist_options(), &mut eval);
            let worst = report.theta.iter().zip(&p.certified).map(|(x, c)| lre(*x, *c)).fold(11.0, f64::min);
            if worst >= 4.0 {
                solved += 1;
                assert!(
                    report.termination.is_converged(),
                    "{name} start {}: solved but reported {} (pg {:e})",
                    s + 1,
                    report.termination.brief(),
                    report.projected_gradient
                );
                // Honest uncertainty: standard errors agree with NIST's certified ones.
                let u = report.uncertainty.as_ref().expect("uncertainty at a solution");
                for (se, sd) in u.std_errors.iter().zip(&p.certified_sd) {
                    assert!(lre(*se, *sd) >= 2.0, "{name} start {}: std error {se} vs certified {sd}", s + 1);
                }
            } else {
                assert!(
                    !report.termination.is_converged() || report.cost > 1.0001 * 0.5 * p.certified_rss,
                    "{name} start {}: claims convergence at a wrong answer with the certified cost",
                    s + 1
                );
                misses.push(format!(
                    "{name} start {}: min LRE {worst:.1}, {} after {} evaluations",
                    s + 1,
                    report.termination.brief(),
                    report.evaluations
                ));
            }
        }
    }
    eprintln!("solved {solved}/54; missed:\n  {}", misses.join("\n  "));
    assert!(solved >= PINNED_SOLVED, "solved {solved}/54 < pinned {PINNED_SOLVED}; missed:\n  {}", misses.join("\n  "));
}
