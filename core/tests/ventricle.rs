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

/// A thick-walled hemisphere (R_i = 10, R_o = 15 mm) under a small internal pressure, with a
/// symmetry plane at its cut (z = 0): the radial displacement against Lamé's closed form
/// u(r) = p R_i³ [(1 − 2ν) r + (1 + ν) R_o³ / (2r²)] / (E (R_o³ − R_i³)), converging under
/// refinement; and the cavity volume against (2/3)π (R_i + u(R_i))³.
#[test]
fn thick_hemisphere_matches_lame() {
    use lvcal_core::material::StVenantKirchhoff;
    use lvcal_core::solver::{NewtonSettings, Solver};
    use lvcal_core::statics::{field_at, Constraint, Load, Problem};
    use lvcal_core::ventricle::cavity_volume;
    let (ri, ro, e, nu, p): (f64, f64, f64, f64, f64) = (10.0, 15.0, 10.0, 0.3, 1e-4);
    let lame = |r: f64| {
        p * ri.powi(3) * ((1.0 - 2.0 * nu) * r + (1.0 + nu) * ro.powi(3) / (2.0 * r * r))
            / (e * (ro.powi(3) - ri.powi(3)))
    };
    let g = TruncatedEllipsoid {
        shape: Shape::Radii { endo_short_mm: ri, endo_long_mm: ri, epi_short_mm: ro, epi_long_mm: ro },
        base_height_mm: 0.0,
    };
    let mut errors = Vec::new();
    for n in [[3, 6, 12], [5, 12, 24]] {
        let d = Arc::new(Discretisation::new(Arc::new(g), Settings { particles: n, ..Settings::default() }).unwrap());
        let (endo, base) = (d.face("endo").unwrap(), d.face("base").unwrap());
        // Symmetry: u_z = 0 on the cut; u_y = 0 where φ = 0 and u_x = 0 where φ = 90° on it.
        let constraints = vec![
            Constraint::fixed(base, [false, false, true], 1000.0),
            Constraint { edge: Some((2, 0.0)), ..Constraint::fixed(base, [false, true, false], 1000.0) },
            Constraint { edge: Some((2, 0.25)), ..Constraint::fixed(base, [true, false, false], 1000.0) },
        ];
        let problem = Problem {
            material: Arc::new(StVenantKirchhoff { youngs_modulus: e, poisson_ratio: nu }),
            constraints,
            loads: vec![Load::Pressure { face: endo, pressure: p }],
            disc: d.clone(),
        };
        let u =
            Solver::new(&problem, NewtonSettings::default(), faer::Par::Seq).unwrap().solve(&problem, &[1.0]).unwrap()
                [0]
            .u
            .clone();
        let mut worst: f64 = 0.0;
        for xi in [[0.0, 0.5, 0.1], [1.0, 0.5, 0.1], [0.0, 0.9, 0.6], [1.0, 0.3, 0.8], [0.5, 0.7, 0.3]] {
            let probe = d.probe_xi(xi).unwrap();
            let x = nalgebra::Vector3::from(probe.x);
            let ur = nalgebra::Vector3::from(field_at(&probe, &u).0).dot(&x.normalize());
            worst = worst.max((ur / lame(x.norm()) - 1.0).abs());
        }
        let v = cavity_volume(&d, &u, 0.0).0;
        let v_exact = 2.0 / 3.0 * std::f64::consts::PI * (ri + lame(ri)).powi(3);
        let dv_exact = v_exact - 2.0 / 3.0 * std::f64::consts::PI * ri.powi(3);
        let v0 = cavity_volume(&d, &vec![0.0; d.dofs()], 0.0).0;
        eprintln!("{n:?}: max radial-displacement error {worst:.3e}, ΔV {:.5} vs {dv_exact:.5}", v - v0);
        errors.push(worst);
        assert!(((v - v0) / dv_exact - 1.0).abs() < 2.0 * worst.max(0.01));
    }
    assert!(errors[1] < errors[0], "refinement reduces the error: {errors:?}");
    assert!(errors[1] < 0.03, "{errors:?}");
}

/// End-diastolic volume at 1 kPa with the thesis's parameters converges over three resolutions,
/// the thesis's 363 and 2884 presets among them (thesis: ≈ 81 and ≈ 92 ml).
#[test]
fn end_diastolic_volume_converges_under_refinement() {
    use lvcal_core::ventricle::LeftVentricle;
    let edv = |n: [usize; 3]| {
        let lv = LeftVentricle::thesis(n);
        let pv = lv.filling(lv.discretise().unwrap(), &[0.25, 0.5, 0.75, 1.0], faer::Par::rayon(0)).unwrap().curve;
        pv.last().unwrap().volume_mm3 / 1e3
    };
    let v: Vec<f64> = [[3, 15, 8], [4, 20, 12], [4, 30, 24]].into_iter().map(edv).collect();
    eprintln!("EDV (ml) for 363, 964, 2884 particles: {v:?}");
    assert!(v.windows(2).all(|w| w[1] > w[0]), "refinement softens the coarse wall: {v:?}");
    assert!((v[2] - v[1]).abs() < 0.3 * (v[1] - v[0]).abs(), "converging: {v:?}");
    assert!((v[0] / 81.0 - 1.0).abs() < 0.1 && (v[2] / 92.0 - 1.0).abs() < 0.1, "near the thesis's: {v:?}");
}
