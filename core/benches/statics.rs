//! Timings of the statics core on the cantilever: shape-function precomputation, pattern,
//! one assembly, one numeric LU, one triangular solve and a full four-step load-stepped solve,
//! for 1 and 2 threads. Run: `cargo bench -p lvcal-core --bench statics` (add `-- --quick` for
//! the 189-particle case only). Prints a markdown table.

use lvcal_core::benchmarks::cantilever::Cantilever;
use lvcal_core::mechanics::solver::Solver;
use lvcal_core::numerics::assembly::Pattern;
use lvcal_core::numerics::linear::SparseLu;

mod common;
use common::{for_threads, time};

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let mut sizes = vec![[21, 3, 3]];
    if !quick {
        sizes.push([201, 7, 7]);
    }
    println!("| particles | DOFs | nonzeros | threads | shape fns (s) | pattern (s) | assembly (s) | LU numeric (s) | solve (s) | 4-step solve (s) | Newton its |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for n in sizes {
        for_threads(|threads, par| {
            let mut beam = Cantilever::thesis();
            beam.discretisation.particles = n;
            let (disc, t_shape) = time(|| beam.discretise().unwrap());
            let problem = beam.problem(disc.clone()).unwrap();
            let (pattern, t_pattern) = time(|| Pattern::new(&disc));
            let mut solver = Solver::new(&problem, beam.newton.clone(), par).unwrap();
            let u = vec![0.0; disc.dofs()];
            let (values, t_asm) = time(|| solver.tangent(&problem, &u, 1.0).to_vec());
            let mut lu = SparseLu::new(pattern.csc.clone(), par).unwrap();
            let (_, t_lu) = time(|| lu.factor(&values).unwrap());
            let mut rhs = solver.residual(&problem, &u, 1.0);
            let (_, t_solve) = time(|| lu.solve(&mut rhs).unwrap());
            let (steps, t_full) = time(|| solver.solve(&problem, &[0.25, 0.5, 0.75, 1.0]).unwrap());
            let its: usize = steps.iter().map(|s| s.iterations).sum();
            println!(
                    "| {} | {} | {} | {threads} | {t_shape:.3} | {t_pattern:.3} | {t_asm:.3} | {t_lu:.3} | {t_solve:.4} | {t_full:.2} | {its} |",
                    disc.particles.len(),
                    disc.dofs(),
                    pattern.csc.nnz()
                );
        });
    }
}
