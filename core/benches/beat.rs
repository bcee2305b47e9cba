//! One full beat (filling, IVC, ejection, IVR) with the default model (supports of 2 lattice
//! spacings across the wall, 1.5 along it): steps, Newton iterations, factorisations and the time split, for 1 and 2
//! threads; also with the previous default's supports of 2 spacings (`docs/performance.md`).
//! Run: `cargo bench -p lvcal-core --bench beat` (363 particles; `-- --fine` adds 2884).

use lvcal_core::model::heart::Heart;
use lvcal_core::model::heart::HeartModel;
use lvcal_core::numerics::discretisation::Support;

mod common;
use common::{for_threads, time};

fn main() {
    let mut wide = HeartModel::preset_363();
    wide.ventricle.discretisation.support = Support::Uniform(2.0);
    let mut models = vec![HeartModel::preset_363(), wide];
    if std::env::args().any(|a| a == "--fine") {
        models.push(HeartModel::preset_2884());
    }
    println!("| particles | support | threads | steps (rejected) | Newton its (hardest step) | factorisations | Krylov steps | points (s) | assembly (s) | LU (s) | solves (s) | other (s) | beat (s) |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for lv in models {
        for_threads(|threads, par| {
            let disc = lv.discretise().unwrap();
            let (beat, total) = time(|| Heart::new(lv.clone(), disc.clone(), par).unwrap().beat());
            assert!(beat.failure.is_none(), "{:?}", beat.failure);
            let s = beat.stats.solver;
            let other = total - s.points_s - s.assembly_s - s.factorisation_s - s.solves_s;
            println!(
                "| {} | {} | {threads} | {} ({}) | {} ({}) | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {other:.2} | {total:.2} |",
                disc.particles.len(),
                lv.ventricle.discretisation.support,
                beat.stats.steps,
                beat.stats.rejected_steps,
                s.newton_iterations,
                s.hardest_solve,
                s.factorisations,
                s.krylov_steps,
                s.points_s,
                s.assembly_s,
                s.factorisation_s,
                s.solves_s
            );
        });
    }
}
