//! The discretisation by accuracy per cost: one default beat on lattices from 363 particles up,
//! with supports of 2 and 1.5 lattice spacings and of 2 across the wall, 1.5 along it (the
//! default), against the finest lattice in the list — EDV
//! at the end-diastolic pressure, the peak pressure and the end-ejection point, with the time
//! each beat takes on one thread (`docs/performance.md`, "Choosing the discretisation").
//! Run: `cargo bench -p lvcal-core --bench convergence` (`-- --fine` adds the finest lattice,
//! ≈ 30 min).

use lvcal_core::model::cycle::Landmark;
use lvcal_core::model::heart::{Heart, HeartModel};
use lvcal_core::numerics::discretisation::Support;

#[allow(dead_code)] // one thread only: `for_threads` is not used here
mod common;
use common::time;

fn main() {
    let mut lattices = vec![[3, 15, 8], [4, 20, 12], [4, 30, 24]];
    if std::env::args().any(|a| a == "--fine") {
        lattices.push([5, 40, 32]);
    }
    let supports = [Support::Uniform(2.0), Support::Uniform(1.5), Support::PerDirection([2.0, 1.5, 1.5])];
    println!("| particles | support | particles per point | beat (s) | steps | Newton its | factorisations | EDV (ml) | peak (kPa at ml) | end-ejection (kPa at ml) | end |");
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a thread pool");
    pool.install(|| {
        for &lattice in &lattices {
            for support in supports {
                let mut lv = HeartModel::thesis(lattice);
                lv.ventricle.discretisation.support = support;
                let disc = lv.discretise().expect("a discretisation");
                let per_point =
                    disc.points.iter().map(|p| p.shape.index.len()).sum::<usize>() as f64 / disc.points.len() as f64;
                let (beat, secs) =
                    time(|| Heart::new(lv.clone(), disc.clone(), faer::Par::Seq).expect("a heart").beat());
                let l = &beat.landmarks;
                let pv = |m: &Option<Landmark>| {
                    m.as_ref().map_or("–".into(), |m| format!("{:.2} at {:.2}", m.pressure_kpa, m.volume_mm3 / 1e3))
                };
                let edv = l.end_diastole.as_ref().map_or(f64::NAN, |m| m.volume_mm3 / 1e3);
                let end = beat.failure.as_ref().map_or("closes".to_string(), |f| format!("{f}"));
                let s = beat.stats.solver;
                println!(
                    "| {} | {support} | {per_point:.1} | {secs:.2} | {} ({}) | {} | {} | {edv:.2} | {} | {} | {end} |",
                    disc.particles.len(),
                    beat.stats.steps,
                    beat.stats.rejected_steps,
                    s.newton_iterations,
                    s.factorisations,
                    pv(&l.peak_pressure),
                    pv(&l.end_ejection),
                );
            }
        }
    });
}
