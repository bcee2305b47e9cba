//! The optimiser on the NIST StRD nonlinear-regression suite: 27 problems × 2 starts, success
//! when every parameter has LRE ≥ 4 against the certified values. The count reached is pinned
//! so it cannot silently fall. A solved problem must be reported as converged, with standard
//! errors matching NIST's; a miss must never be reported as convergence at the certified cost
//! with a wrong answer — misses are listed with the optimiser's own stop reason.

use lvcal::nist::{fit_all, lre};

/// Problem-starts solved (LRE ≥ 4 on every parameter) — the goal is ≥ 50 of 54. Missed:
/// MGH17 start 1 (a degenerate stationary point, b5 → ∞, where the third exponential vanishes)
/// and MGH10 start 1 (stalls in the flat valley; reported as stalled).
const PINNED_SOLVED: usize = 52;

#[test]
fn nist_suite() {
    let mut solved = 0;
    let mut misses = Vec::new();
    for o in fit_all() {
        let (p, r) = (&o.problem, &o.report);
        let label = format!("{} start {}", p.name, o.start);
        if o.min_lre >= 4.0 {
            solved += 1;
            assert!(r.termination.is_converged(), "{label}: solved but reported {}", r.termination.brief());
            let u = r.uncertainty.as_ref().expect("uncertainty at a solution");
            for (se, sd) in u.std_errors.iter().zip(&p.certified_sd) {
                assert!(lre(*se, *sd) >= 2.0, "{label}: std error {se} vs certified {sd}");
            }
        } else {
            assert!(
                !r.termination.is_converged() || r.cost > 1.0001 * 0.5 * p.certified_rss,
                "{label}: claims convergence at a wrong answer with the certified cost"
            );
            misses.push(format!(
                "{label}: min LRE {:.1}, {} after {} evaluations",
                o.min_lre,
                r.termination.brief(),
                r.evaluations
            ));
        }
    }
    eprintln!("solved {solved}/54; missed:\n  {}", misses.join("\n  "));
    assert!(solved >= PINNED_SOLVED, "solved {solved}/54 < pinned {PINNED_SOLVED}; missed:\n  {}", misses.join("\n  "));
}
