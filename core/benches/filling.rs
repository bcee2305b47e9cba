//! LV filling to 1 kPa (10 pressure steps) with the thesis's parameters: time and its breakdown
//! for 1 and 2 threads, and the end-diastolic volume per resolution (the convergence study).
//! Run: `cargo bench -p lvcal-core --bench filling` (`-- --quick`: the 363 preset only).

use lvcal_core::model::ventricle::PassiveVentricle;
use lvcal_core::numerics::assembly::Pattern;
use lvcal_core::numerics::linear::SparseLu;

mod common;
use common::{for_threads, time};

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let mut sizes = vec![[3, 15, 8]];
    if !quick {
        sizes.extend([[4, 20, 12], [4, 30, 24]]);
    }
    let pressures: Vec<f64> = (1..=10).map(|k| 0.1 * k as f64).collect();
    println!("| particles | DOFs | nonzeros | threads | precompute (s) | assembly (s) | LU numeric (s) | filling (s) | Newton its | EDV at 1 kPa (ml) |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for n in sizes {
        for_threads(|threads, par| {
            let lv = PassiveVentricle::thesis(n);
            let (disc, t_pre) = time(|| lv.discretise().unwrap());
            let problem = lv.problem(disc.clone());
            let pattern = Pattern::new(&disc);
            let terms = problem.point_terms(&vec![0.0; disc.dofs()], 1.0, true);
            let mut values = Vec::new();
            let (_, t_asm) = time(|| pattern.tangent(&disc, &terms, &mut values));
            let mut lu = SparseLu::new(pattern.csc.clone(), par).unwrap();
            let (_, t_lu) = time(|| lu.factor(&values).unwrap());
            let mut solver = lvcal_core::mechanics::solver::Solver::new(&problem, lv.newton.clone(), par).unwrap();
            let (steps, t_fill) = time(|| solver.solve(&problem, &pressures).unwrap());
            let its: usize = steps.iter().map(|s| s.iterations).sum();
            let edv = lvcal_core::mechanics::cavity::cavity_volume(
                &disc,
                &steps.last().unwrap().u,
                lv.geometry.base_height_mm,
            )
            .0;
            println!(
                "| {} | {} | {} | {threads} | {t_pre:.3} | {t_asm:.3} | {t_lu:.3} | {t_fill:.2} | {its} | {:.2} |",
                disc.particles.len(),
                disc.dofs(),
                pattern.csc.nnz(),
                edv / 1e3
            );
        });
    }
}
