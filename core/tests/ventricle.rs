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
