//! The LV wall discretised: volumes against closed forms, for the Table 4.1 canine geometry
//! and a non-confocal (Land et al. 2015) ellipsoid.

use lvcal_core::model::geometry::{Shape, TruncatedEllipsoid};
use lvcal_core::numerics::discretisation::{Discretisation, PointKind, Settings};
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

/// A thick-walled hemisphere (radii `ri` < `ro`, mm) of `material` with symmetry conditions on
/// its cut (z = 0: u_z = 0; u_y = 0 where φ = 0 and u_x = 0 where φ = 90°), under internal
/// pressures `p` (kPa, one load step each) and `outer` × p on the outer surface, on a spring of
/// stiffness `spring` there: the displacement after each step.
fn pressurised_hemisphere(
    ri: f64,
    ro: f64,
    settings: Settings,
    material: impl Fn(&Discretisation) -> Arc<dyn lvcal_core::mechanics::material::MaterialField>,
    p: &[f64],
    (spring, outer): (f64, f64),
) -> (Arc<Discretisation>, Vec<Vec<f64>>) {
    use lvcal_core::mechanics::solver::{NewtonSettings, Solver};
    use lvcal_core::mechanics::statics::{Constraint, Load, Problem, Spring};
    let g = TruncatedEllipsoid {
        shape: Shape::Radii { endo_short_mm: ri, endo_long_mm: ri, epi_short_mm: ro, epi_long_mm: ro },
        base_height_mm: 0.0,
    };
    let d = Arc::new(Discretisation::new(Arc::new(g), settings).unwrap());
    let (endo, epi, base) = (d.face("endo").unwrap(), d.face("epi").unwrap(), d.face("base").unwrap());
    let constraints = vec![
        Constraint::fixed(base, [false, false, true], 1000.0),
        Constraint { edge: Some((2, 0.0)), ..Constraint::fixed(base, [false, true, false], 1000.0) },
        Constraint { edge: Some((2, 0.25)), ..Constraint::fixed(base, [true, false, false], 1000.0) },
    ];
    let problem = Problem {
        material: material(&d),
        constraints,
        loads: vec![Load::Pressure { face: endo, pressure: 1.0 }, Load::Pressure { face: epi, pressure: outer }],
        springs: vec![Spring { face: epi, stiffness: spring }],
        disc: d.clone(),
    };
    let steps = Solver::new(&problem, NewtonSettings::default(), faer::Par::Seq).unwrap().solve(&problem, p).unwrap();
    (d, steps.into_iter().map(|s| s.u).collect())
}

/// Small internal pressure p, the outer surface free, on an elastic foundation of stiffness k
/// (the pericardial spring) or under a pressure κ p (the epicardial load): the radial
/// displacement against Lamé's closed form u(r) = A r + B/r², σ_rr = (3λ + 2μ) A − 4μ B/r³ with
/// σ_rr(R_i) = −p and σ_rr(R_o) = −κ p − k u(R_o) — for k = κ = 0,
/// u = p R_i³ [(1 − 2ν) r + (1 + ν) R_o³/(2r²)] / (E (R_o³ − R_i³)) — converging under
/// refinement; and the cavity volume against (2/3)π (R_i + u(R_i))³.
#[test]
fn thick_hemisphere_matches_lame_free_on_a_spring_and_under_an_outer_pressure() {
    for (k, kappa) in [(0.0, 0.0), (1.0, 0.0), (0.0, 0.25)] {
        thick_hemisphere(k, kappa);
    }
}

fn thick_hemisphere(k: f64, kappa: f64) {
    use lvcal_core::mechanics::cavity::cavity_volume;
    use lvcal_core::mechanics::material::StVenantKirchhoff;
    use lvcal_core::mechanics::statics::field_at;
    let (ri, ro, e, nu, p): (f64, f64, f64, f64, f64) = (10.0, 15.0, 10.0, 0.3, 1e-4);
    let (lambda, mu) = (e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu)));
    // [3λ+2μ, −4μ/R_i³; 3λ+2μ + k R_o, −4μ/R_o³ + k/R_o²] (A, B) = (−p, −κ p).
    let m = nalgebra::Matrix2::new(
        3.0 * lambda + 2.0 * mu,
        -4.0 * mu / ri.powi(3),
        3.0 * lambda + 2.0 * mu + k * ro,
        -4.0 * mu / ro.powi(3) + k / (ro * ro),
    );
    let ab = m.lu().solve(&nalgebra::Vector2::new(-p, -kappa * p)).unwrap();
    let lame = |r: f64| ab[0] * r + ab[1] / (r * r);
    let free = |r: f64| {
        p * ri.powi(3) * ((1.0 - 2.0 * nu) * r + (1.0 + nu) * ro.powi(3) / (2.0 * r * r))
            / (e * (ro.powi(3) - ri.powi(3)))
    };
    if k == 0.0 && kappa == 0.0 {
        assert!((lame(12.0) / free(12.0) - 1.0).abs() < 1e-12);
    } else {
        assert!(lame(ro) < 0.6 * free(ro), "the outer surface is held back: {} vs {}", lame(ro), free(ro));
    }
    let mut errors = Vec::new();
    for n in [[3, 6, 12], [5, 12, 24]] {
        let settings = Settings { particles: n, ..Settings::default() };
        let svk = |_: &Discretisation| Arc::new(StVenantKirchhoff { youngs_modulus: e, poisson_ratio: nu }) as _;
        let (d, u) = pressurised_hemisphere(ri, ro, settings, svk, &[p], (k, kappa));
        let u = &u[0];
        let mut worst: f64 = 0.0;
        for xi in [[0.0, 0.5, 0.1], [1.0, 0.5, 0.1], [0.0, 0.9, 0.6], [1.0, 0.3, 0.8], [0.5, 0.7, 0.3]] {
            let probe = d.probe_xi(xi).unwrap();
            let x = nalgebra::Vector3::from(probe.x);
            let ur = nalgebra::Vector3::from(field_at(&probe, u).0).dot(&x.normalize());
            worst = worst.max((ur / lame(x.norm()) - 1.0).abs());
        }
        let v = cavity_volume(&d, u, 0.0).0;
        let v_exact = 2.0 / 3.0 * std::f64::consts::PI * (ri + lame(ri)).powi(3);
        let dv_exact = v_exact - 2.0 / 3.0 * std::f64::consts::PI * ri.powi(3);
        let v0 = cavity_volume(&d, &vec![0.0; d.dofs()], 0.0).0;
        eprintln!(
            "k = {k}, κ = {kappa}, {n:?}: max radial-displacement error {worst:.3e}, ΔV {:.5} vs {dv_exact:.5}",
            v - v0
        );
        errors.push(worst);
        assert!(((v - v0) / dv_exact - 1.0).abs() < 2.0 * worst.max(0.01));
    }
    assert!(errors[1] < errors[0], "refinement reduces the error: {errors:?}");
    assert!(errors[1] < 0.03, "{errors:?}");
}

/// Finite strain: a nearly incompressible neo-Hookean hemisphere (κ = 1000 μ, reduced bulk
/// rule) inflated until its inner radius grows by ≈ 25 %. For the incompressible solid,
/// r³ − R³ = a³ − A³ and P = ∫ₐᵇ (σ_θθ − σ_rr) 2/r dr integrate in closed form to
/// P/μ = [2/λ + 1/(2λ⁴)] from λ_a to λ_b (λ = r/R the hoop stretch at the inner and outer
/// surfaces). The inner radius from the computed cavity volume, V = (2/3)π a³, must follow
/// that pressure–radius relation at every load step and converge to it under refinement.
#[test]
fn finite_strain_hemisphere_follows_the_neo_hookean_pressure_radius_relation() {
    use lvcal_core::mechanics::cavity::cavity_volume;
    use lvcal_core::mechanics::material::{NeoHookean, PointMaterials};
    let (ri, ro, mu) = (10.0f64, 15.0f64, 10.0);
    let law = NeoHookean { shear_modulus: mu, bulk_modulus: 1000.0 * mu };
    let closed_form = |a: f64| {
        let b = (ro.powi(3) + a.powi(3) - ri.powi(3)).cbrt();
        let g = |l: f64| 2.0 / l + 0.5 / l.powi(4);
        mu * (g(b / ro) - g(a / ri))
    };
    // The inner radius at pressure p: closed_form increases with a below the limit point.
    let radius = |p: f64| {
        let (mut lo, mut hi) = (ri, 1.5 * ri);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if closed_form(mid) < p {
                lo = mid
            } else {
                hi = mid
            }
        }
        0.5 * (lo + hi)
    };
    let pressures = [1.0, 2.0, 3.0, 4.0];
    let mut errors = Vec::new();
    for n in [[3, 6, 12], [5, 12, 24]] {
        let settings = Settings { particles: n, bulk_order: Some(1), ..Settings::default() };
        let laws = |d: &Discretisation| {
            let split = d.settings.bulk_order.is_some();
            Arc::new(PointMaterials::new(d.points.iter().map(|p| law.part(split, p.kind == PointKind::Bulk)).collect()))
                as _
        };
        let (d, us) = pressurised_hemisphere(ri, ro, settings, laws, &pressures, (0.0, 0.0));
        let mut worst: f64 = 0.0;
        for (p, u) in pressures.iter().zip(&us) {
            let a = (1.5 * cavity_volume(&d, u, 0.0).0 / std::f64::consts::PI).cbrt();
            let exact = radius(*p);
            eprintln!("{n:?} P = {p} kPa: a = {a:.4} mm, closed form {exact:.4} mm");
            worst = worst.max(((a - ri) / (exact - ri) - 1.0).abs());
        }
        errors.push(worst);
    }
    eprintln!("relative error of the radial growth: {errors:?}");
    assert!(radius(4.0) > 1.2 * ri, "the test reaches finite strain");
    assert!(errors[1] < errors[0], "refinement reduces the error: {errors:?}");
    assert!(errors[1] < 0.03, "{errors:?}");
}

/// End-diastolic volume at 1 kPa with the thesis's parameters converges over three resolutions,
/// the thesis's 363 and 2884 presets among them (thesis: ≈ 81 and ≈ 92 ml): the changes shrink,
/// 3.3 then 1.2 ml (ratio 0.37 — the second refinement is along the wall only; with supports of
/// 2 everywhere they were 11.3 then 1.8 ml from a stiffer start), and the coarse wall is less
/// stiff than the thesis's coarse one, the fine within 10 % of its fine one.
#[test]
fn end_diastolic_volume_converges_under_refinement() {
    use lvcal_core::model::heart::HeartModel;
    let edv = |n: [usize; 3]| {
        let lv = HeartModel::thesis(n);
        let pv =
            lv.ventricle.filling(lv.discretise().unwrap(), &[0.25, 0.5, 0.75, 1.0], faer::Par::rayon(0)).unwrap().curve;
        pv.last().unwrap().volume_mm3 / 1e3
    };
    let v: Vec<f64> = [[3, 15, 8], [4, 20, 12], [4, 30, 24]].into_iter().map(edv).collect();
    eprintln!("EDV (ml) for 363, 964, 2884 particles: {v:?}");
    assert!(v.windows(2).all(|w| w[1] > w[0]), "refinement softens the coarse wall: {v:?}");
    assert!((v[2] - v[1]).abs() < 0.5 * (v[1] - v[0]).abs(), "converging: {v:?}");
    assert!(v[0] > 81.0 && (v[2] / 92.0 - 1.0).abs() < 0.1, "near the thesis's: {v:?}");
}

/// dV/du of the cavity volume against central differences along a random direction.
#[test]
fn volume_derivative_matches_finite_differences() {
    let lv = lvcal_core::model::ventricle::PassiveVentricle::thesis([3, 8, 8]);
    let disc = lv.discretise().unwrap();
    let mut s = 3u64;
    let mut rnd = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let u: Vec<f64> = (0..disc.dofs()).map(|_| 2.0 * rnd()).collect();
    let dir: Vec<f64> = (0..disc.dofs()).map(|_| rnd()).collect();
    let (_, g) = lvcal_core::mechanics::cavity::cavity_volume(&disc, &u, 24.8);
    let h = 1e-5;
    let at = |t: f64| {
        lvcal_core::mechanics::cavity::cavity_volume(
            &disc,
            &u.iter().zip(&dir).map(|(a, b)| a + t * b).collect::<Vec<_>>(),
            24.8,
        )
        .0
    };
    let fd = (at(h) - at(-h)) / (2.0 * h);
    let an: f64 = g.iter().zip(&dir).map(|(a, b)| a * b).sum();
    assert!((fd - an).abs() < 1e-7 * an.abs(), "{fd} vs {an}");
}
