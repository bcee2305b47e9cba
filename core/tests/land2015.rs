//! Land et al. (2015) Problem 1: the deflected tip (10, 0.5, 1) of the Guccione beam.
//! Published solutions (11 codes) put its z at about 4.17 mm.

use faer::Par;
use lvcal_core::benchmarks::land2015::problem1;
use lvcal_core::numerics::discretisation::Settings;

fn tip_z(bulk_order: Option<usize>, bulk_kpa: f64) -> f64 {
    let settings = Settings { particles: [31, 5, 5], bulk_order, ..Settings::default() };
    problem1(settings, bulk_kpa, 5, Par::rayon(0)).unwrap().points[2]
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

#[test]
fn problem2_apex_converges_in_the_bulk_penalty() {
    use lvcal_core::benchmarks::land2015::problem2;
    let apex = |k: f64| {
        let s = Settings { particles: [3, 12, 12], bulk_order: Some(1), ..Settings::default() };
        problem2(s, k, 10, Par::rayon(0)).unwrap().points
    };
    let ((endo_a, epi_a), (endo_b, epi_b)) = (apex(500.0), apex(5000.0));
    eprintln!("endo apex {endo_a:?} → {endo_b:?}, epi apex {epi_a:?} → {epi_b:?}");
    // Inflation lengthens the ventricle: both apices move down from −17 and −20 mm.
    assert!(endo_b[2] < -17.0 - 5.0 && epi_b[2] < -20.0 - 5.0);
    // Converged in A_comp to 0.1 mm, and on the axis.
    assert!((endo_a[2] - endo_b[2]).abs() < 0.1 && (epi_a[2] - epi_b[2]).abs() < 0.1);
    assert!(endo_b[0].hypot(endo_b[1]) < 0.1);
}

/// Problem 3 on the finer 4 × (16 × 16 + 1) lattice (an earlier solver failed there near 8 %
/// of the load): the load stepping gets through, and the apex lies within
/// 0.75 mm of the coarse 3 × (12 × 12 + 1) lattice's (−11.24 / −15.37 mm at 500 kPa,
/// `examples/land2015-problem3.json`): −11.78 / −15.16 mm.
#[test]
fn problem3_loads_through_on_the_finer_lattice() {
    use lvcal_core::benchmarks::land2015::problem3;
    let s = Settings { particles: [4, 16, 16], bulk_order: Some(1), ..Settings::default() };
    let (endo, epi) = problem3(s, 500.0, 10, Par::rayon(0)).unwrap().points;
    eprintln!("endo apex {endo:?}, epi apex {epi:?}");
    assert!((endo[2] - -11.24).abs() < 0.75 && (epi[2] - -15.37).abs() < 0.75, "{endo:?} {epi:?}");
}

/// Problem 2 as the example job runs it (3 × (12 × 12 + 1) particles, supports of 2 spacings
/// across the wall and 1.5 along it) against an independent code: fenicsx-pulse 0.12,
/// Taylor–Hood P2/P1 tetrahedra with 66 322 degrees of freedom, incompressible, gives
/// −26.588 / −28.256 mm for the endocardial / epicardial apex (`bench/land2015.sh 1.5`; its
/// 15 558-DOF mesh gives −26.524 / −28.173). Within 0.1 mm of it on both.
#[test]
fn problem2_example_lattice_agrees_with_the_refined_fem_peer() {
    use lvcal_core::benchmarks::land2015::problem2;
    use lvcal_core::numerics::discretisation::Support;
    let s = Settings {
        particles: [3, 12, 12],
        support: Support::PerDirection([2.0, 1.5, 1.5]),
        bulk_order: Some(1),
        ..Settings::default()
    };
    let (endo, epi) = problem2(s, 5000.0, 10, Par::rayon(0)).unwrap().points;
    eprintln!("endo apex {endo:?}, epi apex {epi:?}");
    assert!((endo[2] - -26.588).abs() < 0.1 && (epi[2] - -28.256).abs() < 0.1, "{endo:?} {epi:?}");
}
