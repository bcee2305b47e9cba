//! Land et al. (2015) Problem 1: the deflected tip (10, 0.5, 1) of the Guccione beam.
//! Published solutions (11 codes) put its z at about 4.17 mm.

use faer::Par;
use lvcal_core::discretisation::Settings;
use lvcal_core::land2015::problem1;

fn tip_z(bulk_order: Option<usize>, bulk_kpa: f64) -> f64 {
    let settings = Settings { particles: [31, 5, 5], bulk_order, ..Settings::default() };
    problem1(settings, bulk_kpa, 5, Par::rayon(0)).unwrap()[2]
}

#[test]
fn problem1_converges_in_the_bulk_penalty_with_reduced_bulk_integration() {
    // Full integration of the bulk term locks: the beam stiffens as A_comp grows.
    let (soft, stiff) = (tip_z(None, 50.0), tip_z(None, 5000.0));
    assert!(stiff < 0.95 * soft, "locking expected without the reduced rule: {soft} → {stiff}");
    // One bulk point per cell: converged in A_comp, and at the published answer.
    let z: Vec<f64> = [50.0, 500.0, 5000.0].into_iter().map(|k| tip_z(Some(1), k)).collect();
    eprintln!("tip z for A_comp = 50, 500, 5000 kPa: {z:?}");
    assert!((z[2] - z[1]).abs() < 0.3 * (z[1] - z[0]).abs(), "{z:?}");
    assert!((z[2] - 4.17).abs() < 0.05, "z = {} mm vs ≈ 4.17 mm", z[2]);
}
