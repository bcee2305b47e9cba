//! lvcal's projected LM on the 54 NIST StRD problem-starts: one row per problem-start,
//! `name start solved evaluations min_lre termination`, tab-separated. Driven by bench/nist.sh.

use lvcal::nist::{load, lre, NAMES};
use lvcal_core::optim::{minimise, EvalFailure, Options, Problem};

fn main() {
    let opts = Options {
        eps_cost: 0.0,
        eps_gradient: 1e-12,
        eps_step: 1e-12,
        eps_reduction: 1e-15,
        max_iterations: 1000,
        ..Options::default()
    };
    for name in NAMES {
        let p = load(name);
        for (s, start) in p.starts.iter().enumerate() {
            let names = (1..=start.len()).map(|i| format!("b{i}")).collect();
            let problem = Problem::unbounded(names, p.response());
            let mut eval = |b: &[f64]| -> Result<Vec<f64>, EvalFailure> { Ok(p.predict(b)) };
            let r = minimise(&problem, start, &opts, &mut eval);
            let worst = r.theta.iter().zip(&p.certified).map(|(x, c)| lre(*x, *c)).fold(11.0, f64::min);
            println!(
                "{name}\t{}\t{}\t{}\t{worst:.1}\t{}",
                s + 1,
                u8::from(worst >= 4.0),
                r.evaluations,
                r.termination.brief()
            );
        }
    }
}
