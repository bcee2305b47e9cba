//! The LV wall discretised: volumes against closed forms, for the Table 4.1 canine geometry
//! and a non-confocal (Land et al. 2015) ellipsoid.

use lvcal_core::discretisation::{Discretisation, PointKind, Settings};
use lvcal_core::geometry::{Shape, TruncatedEllipsoid};
use std::sync::Arc;

fn land() -> TruncatedEllipsoid {
    TruncatedEllipsoid {
        shape: Shape::Radii { endo_short_mm: 7.0, endo_long_mm: 17.0, epi_short_mm: 10.0, epi_long_mm: 20.0 },
        base_height_mm: 5.0,
    }
}

/// Reference cavity volume from the endocardial quadrature: −∫_endo (Z − H) N_Z dA.
fn cavity_from_quadrature(d: &Discretisation, h: f64) -> f64 {
    let endo = d.face("endo").unwrap();
    -d.points
        .iter()
        .filter(|p| p.kind == PointKind::Surface(endo))
        .map(|p| (p.x[2] - h) * p.normal[2] * p.weight)
        .sum::<f64>()
}

#[test]
fn wall_and_cavity_volumes_match_the_closed_forms() {
    for (g, n) in [(TruncatedEllipsoid::table_4_1(), [3, 15, 8]), (land(), [3, 12, 12])] {
        let d = Discretisation::new(Arc::new(g), Settings { particles: n, ..Settings::default() }).unwrap();
        let wall: f64 = d.points[..d.n_volume].iter().map(|p| p.weight).sum();
        let cavity = cavity_from_quadrature(&d, g.base_height_mm);
        let (we, ce) = (g.wall_volume(), g.cavity_volume());
        assert!(((wall - we) / we).abs() < 0.005, "{:?}: wall {wall} vs {we}", g.shape);
        assert!(((cavity - ce) / ce).abs() < 0.005, "{:?}: cavity {cavity} vs {ce}", g.shape);
    }
}

#[test]
fn filling_363_preset() {
    use lvcal_core::ventricle::LeftVentricle;
    let lv = LeftVentricle::preset_363();
    let disc = lv.discretise().unwrap();
    let t = std::time::Instant::now();
    let pv = lv.filling(disc, &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0], faer::Par::Seq).unwrap();
    eprintln!(
        "{:?} in {:.2} s",
        pv.iter().map(|p| (p.pressure_kpa, p.volume_mm3 / 1e3)).collect::<Vec<_>>(),
        t.elapsed().as_secs_f64()
    );
}

#[test]
#[ignore]
fn filling_2884_preset() {
    use lvcal_core::ventricle::LeftVentricle;
    let lv = LeftVentricle::preset_2884();
    let t = std::time::Instant::now();
    let disc = lv.discretise().unwrap();
    eprintln!("disc {:.2}s", t.elapsed().as_secs_f64());
    let pv = lv.filling(disc, &[0.25, 0.5, 0.75, 1.0], faer::Par::rayon(2)).unwrap();
    eprintln!(
        "{:?} in {:.2} s",
        pv.iter().map(|p| (p.pressure_kpa, p.volume_mm3 / 1e3)).collect::<Vec<_>>(),
        t.elapsed().as_secs_f64()
    );
}
