//! One full beat (filling, IVC, ejection, IVR) with the default model: steps, Newton
//! iterations, factorisations and the time split, for 1 and 2 threads; also with supports of
//! 1.5 lattice spacings instead of 2, and of 2 across the wall and 1.5 along it — the measured
//! way to a cheaper beat (`docs/performance.md`).
//! Run: `cargo bench -p lvcal-core --bench beat` (363 particles; `-- --fine` adds 2884).

use lvcal_core::discretisation::Support;
use lvcal_core::heart::Heart;
use lvcal_core::heart::HeartModel;

mod common;
use common::{for_threads, time};

fn main() {
    let mut narrow = HeartModel::preset_363();
    narrow.ventricle.discretisation.support = Support::Uniform(1.5);
    let mut wall = HeartModel::preset_363();
    wall.ventricle.discretisation.support = Support::PerDirection([2.0, 1.5, 1.5]);
    let mut models = vec![HeartModel::preset_363(), narrow, wall];
    if std::env::args().any(|a| a == "--fine") {
        models.push(HeartModel::preset_2884());
    }
    println!("| particles | support | threads | steps (rejected) | Newton its | factorisations | points (s) | assembly (s) | LU (s) | solves (s) | other (s) | beat (s) |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for lv in models {
        for_threads(|threads, par| {
            let disc = lv.discretise().unwrap();
            let (beat, total) = time(|| Heart::new(lv.clone(), disc.clone(), par).unwrap().beat());
            assert!(beat.failure.is_none(), "{:?}", beat.failure);
            let s = beat.stats.solver;
            let other = total - s.points_s - s.assembly_s - s.factorisation_s - s.solves_s;
            println!(
                "| {} | {} | {threads} | {} ({}) | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {other:.2} | {total:.2} |",
                disc.particles.len(),
                lv.ventricle.discretisation.support,
                beat.stats.steps,
                beat.stats.rejected_steps,
                s.newton_iterations,
                s.factorisations,
                s.points_s,
                s.assembly_s,
                s.factorisation_s,
                s.solves_s
            );
        });
    }
}
