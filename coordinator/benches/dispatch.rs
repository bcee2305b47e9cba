//! The gRPC path against in-process on a coarse LV filling (3 × (8 × 6 + 1) particles, 5
//! pressures): per-job overhead, and the wall time of one batch of 10 points (a Jacobian's
//! worth) with 1 and 2 local workers. Needs the `worker` binary beside the bench
//! (`cargo build --release --workspace` first).
//! Run: `cargo bench -p lvcal-coordinator --bench dispatch`.

use lvcal_coordinator::local::LocalWorkers;
use lvcal_coordinator::remote::{Pool, PoolSettings, Sources};
use lvcal_core::calibration::objective::Objective;
use lvcal_core::calibration::optim::Evaluator;
use lvcal_core::model::heart::HeartModel;
use lvcal_core::model::ventricle::PassiveParameter;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let objective = Objective::Filling {
        ventricle: Box::new(HeartModel::thesis([3, 8, 6])),
        names: vec![PassiveParameter::A.into(), PassiveParameter::AComp.into()],
        pressures_kpa: vec![0.2, 0.4, 0.6, 0.8, 1.0],
    };
    let point = |k: usize| vec![0.301 * (1.0 + 1e-3 * k as f64), 98.8];
    let batch: Vec<Vec<f64>> = (0..10).map(point).collect();
    let reps = 5;
    let time = |e: &mut dyn Evaluator, pts: &[Vec<f64>]| {
        let t = Instant::now();
        assert!(e.evaluate(pts).iter().all(|r| r.is_ok()));
        t.elapsed().as_secs_f64()
    };
    println!("| path | threads per simulation | one job (s) | batch of 10 (s) | batch speed-up |");
    println!("|---|---:|---:|---:|---:|");
    let mut in_process = objective.evaluator(faer::Par::Seq).map_err(anyhow::Error::msg)?;
    let single = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (one, nine) = single.install(|| {
        time(in_process.as_mut(), &batch[..1]);
        let one = (0..reps).map(|k| time(in_process.as_mut(), &[point(100 + k)])).sum::<f64>() / reps as f64;
        (one, time(in_process.as_mut(), &batch))
    });
    println!("| in-process | 1 | {one:.3} | {nine:.3} | 1.00 |");
    for workers in [1, 2] {
        let local = LocalWorkers::spawn(workers, workers, None, &[])?;
        let sources = Sources { addresses: local.addresses.clone(), ..Default::default() };
        let mut pool = Pool::new(&objective, sources, PoolSettings::default())?;
        time(&mut pool, &batch[..workers]);
        let job = (0..reps).map(|k| time(&mut pool, &[point(200 + k)])).sum::<f64>() / reps as f64;
        let b = time(&mut pool, &batch.iter().map(|p| vec![p[0] * 1.01, p[1]]).collect::<Vec<_>>());
        println!("| gRPC, {workers} local worker(s) | 1 | {job:.3} | {b:.3} | {:.2} |", nine / b);
    }
    Ok(())
}
