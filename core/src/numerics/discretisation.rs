//! The discretisation of a reference domain: particles with supports, MLS shape functions at
//! every quadrature point of the background cells and boundary faces, and the variationally
//! consistent gradient correction. Built once per geometry and shared by every solve.
//!
//! # Integration
//! Background-cell Gauss quadrature (2.7) in parameter space, `order` points per direction per
//! cell; boundary faces likewise with `order²` points per face cell. Plain Gauss quadrature of
//! rational MLS functions violates the integration constraint ∫_Ω ∇φ_I dV = ∫_Γ φ_I N dA, which
//! is why EFG fails the patch test. With `vci` on, the test-function gradients are corrected
//! per particle, ∇̃φ_I = ∇φ_I + ξ_I with ξ_I = (∫_Γ φ_I N dA − ∫_Ω ∇φ_I dV) / |Ω_I| (Chen,
//! Hillman & Rüter 2013, linear VCI, Petrov–Galerkin form), so the discrete constraint holds to
//! rounding and the linear patch test is passed exactly.

use crate::numerics::domain::{BoundaryFace, Counts, Domain};
use crate::numerics::mls::{MlsError, Particles, ShapeValues};
use crate::numerics::quadrature::gauss_legendre_unit;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Support half-widths in lattice spacings (dimensionless, each in (1, 10)): one value for
/// every parameter direction, or one per direction in the lattice's order (for the ventricle
/// [transmural, longitudinal, circumferential]) — supports that follow the wall (DESIGN §4).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(untagged)]
pub enum Support {
    /// The same number of spacings in every direction.
    Uniform(f64),
    /// Spacings per parameter direction.
    PerDirection([f64; 3]),
}

impl Support {
    /// Spacings per parameter direction.
    pub fn spacings(self) -> [f64; 3] {
        match self {
            Support::Uniform(s) => [s; 3],
            Support::PerDirection(s) => s,
        }
    }
}

impl std::fmt::Display for Support {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Support::Uniform(s) => write!(f, "{s}"),
            Support::PerDirection(s) => write!(f, "{s:?}"),
        }
    }
}

/// How a domain is discretised.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Particles per parameter direction (lattice including the faces).
    pub particles: Counts,
    /// Support half-widths, in lattice spacings.
    pub support: Support,
    /// Background cells per direction; `None` = one cell per particle interval.
    pub cells: Option<Counts>,
    /// Gauss points per direction per cell (1–10).
    pub order: usize,
    /// Variationally consistent correction of the test gradients (exact patch test).
    pub vci: bool,
    /// Selective reduced integration of the bulk (volumetric) term: Gauss points per direction
    /// per cell for it alone (1 is the usual choice). `None`: the bulk term is integrated with
    /// everything else. Near incompressibility the full rule imposes more volume constraints
    /// than the particles can satisfy and the solution locks; the reduced rule does not.
    pub bulk_order: Option<usize>,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            particles: [5, 5, 5],
            support: Support::Uniform(2.0),
            cells: None,
            order: 2,
            vci: true,
            bulk_order: None,
        }
    }
}

/// Why a discretisation could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscretisationError {
    /// A setting is out of range; names the field.
    #[error("discretisation.{field}: {reason}")]
    Invalid { field: &'static str, reason: String },
    /// Shape functions could not be formed at a quadrature point (the particles and supports
    /// the settings give do not span a linear basis there).
    #[error("discretisation.support / discretisation.particles: {0}")]
    Mls(#[from] MlsError),
    /// A probe point lies outside the domain.
    #[error("point {point:?} lies outside the domain")]
    Outside { point: [f64; 3] },
}

/// The role of a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    /// Volume quadrature point.
    Volume,
    /// Surface quadrature point of a boundary face (index into [`Discretisation::faces`]).
    Surface(usize),
    /// A particle lying on a boundary face, weighted by its tributary area ∫_face φ_J dA:
    /// where essential conditions are collocated.
    Node(usize),
    /// Volume point of the reduced rule for the bulk term (see [`Settings::bulk_order`]).
    Bulk,
}

/// One quadrature point with its shape functions.
#[derive(Clone, Debug)]
pub struct Point {
    /// Parameter coordinates ξ.
    pub xi: [f64; 3],
    /// Reference position X.
    pub x: [f64; 3],
    /// Quadrature weight including the volume or area Jacobian.
    pub weight: f64,
    /// Outward unit normal N (zero for volume points).
    pub normal: [f64; 3],
    /// What the point integrates.
    pub kind: PointKind,
    /// Trial functions φ_I and ∇φ_I.
    pub shape: ShapeValues,
    /// Test-function gradients ∇̃φ_I (VCI-corrected on volume points; = ∇φ_I otherwise).
    pub test_grad: Vec<[f64; 3]>,
}

impl Point {
    /// The field Σ_I φ_I u_I and its gradient Σ_I u_I ⊗ ∇φ_I (row r, column c: ∂u_r/∂X_c) at
    /// the point, from the coefficients `u` (3 per particle) — the displacement and H (2.4),
    /// or the trial combination a tangent is applied to.
    pub fn field(&self, u: &[f64]) -> ([f64; 3], [[f64; 3]; 3]) {
        let (mut up, mut h) = ([0.0; 3], [[0.0; 3]; 3]);
        for ((&i, &phi), g) in self.shape.index.iter().zip(&self.shape.phi).zip(&self.shape.grad) {
            let ui = &u[3 * i as usize..3 * i as usize + 3];
            for r in 0..3 {
                up[r] += phi * ui[r];
                for c in 0..3 {
                    h[r][c] += ui[r] * g[c];
                }
            }
        }
        (up, h)
    }
}

/// Particles and quadrature points of one reference domain.
#[derive(Debug)]
pub struct Discretisation {
    /// The reference geometry.
    pub domain: Arc<dyn Domain>,
    /// The settings it was built with.
    pub settings: Settings,
    /// Particles and supports.
    pub particles: Particles,
    /// Named boundary faces.
    pub faces: Vec<BoundaryFace>,
    /// Volume points first, then surface points, boundary nodes and bulk points.
    pub points: Vec<Point>,
    /// Number of volume points (the first ones in `points`).
    pub n_volume: usize,
    /// Characteristic particle spacing (cube root of volume per particle).
    pub spacing: f64,
}

/// The most particles one discretisation may have (the 2884-particle preset is 0.15 % of it):
/// beyond, shape functions and tangent outgrow any machine this runs on.
pub const MAX_PARTICLES: usize = 2_000_000;

/// The most quadrature points one discretisation may have.
pub const MAX_POINTS: usize = 50_000_000;

impl Settings {
    /// Particles: the lattice's product, None where it overflows.
    pub fn particle_count(&self) -> Option<usize> {
        self.particles.iter().try_fold(1usize, |a, &n| a.checked_mul(n))
    }

    /// Quadrature points, an upper estimate from the cells (one per particle interval by
    /// default) and the order: order³ per cell and order² per cell of each boundary face;
    /// None where it overflows.
    pub fn point_count(&self) -> Option<usize> {
        let c = self.cells.unwrap_or(self.particles);
        let o = self.order;
        let volume = c.iter().try_fold(1usize, |a, &n| a.checked_mul(n))?.checked_mul(o.checked_pow(3)?)?;
        let faces = [(0, 1), (1, 2), (0, 2)]
            .iter()
            .try_fold(0usize, |a, &(i, j)| a.checked_add(c[i].checked_mul(c[j])?.checked_mul(2 * o * o)?))?;
        volume.checked_add(faces)
    }

    /// Bytes the shape functions (index, value and gradient of each neighbour at each point)
    /// and the tangent (3 × 3 blocks of each particle pair that share a point) take, estimated
    /// from the supports; None where it overflows.
    pub fn memory_bytes(&self) -> Option<u64> {
        let s = self.support.spacings();
        let reach = |k: f64| s.iter().map(|h| (k * h).ceil() + 1.0).product::<f64>();
        let shape = self.point_count()? as f64 * reach(2.0) * 36.0;
        let tangent = self.particle_count()? as f64 * reach(4.0) * 9.0 * 8.0 * 2.0;
        let bytes = shape + tangent;
        (bytes < u64::MAX as f64).then_some(bytes as u64)
    }

    /// Checks ranges, naming the bad field.
    pub fn validate(&self) -> Result<(), DiscretisationError> {
        let bad = |field, reason: String| Err(DiscretisationError::Invalid { field, reason });
        if self.particles.iter().any(|&n| n < 2) {
            return bad("particles", format!("{:?}: need at least 2 per direction", self.particles));
        }
        if self.particle_count().is_none_or(|n| n > MAX_PARTICLES) {
            return bad("particles", format!("{:?}: more than {MAX_PARTICLES} particles", self.particles));
        }
        if !self.support.spacings().iter().all(|s| *s > 1.0 && *s < 10.0) {
            return bad("support", format!("{} spacings: each must lie in (1, 10)", self.support));
        }
        if let Some(c) = self.cells {
            if c.contains(&0) {
                return bad("cells", format!("{c:?}: need at least 1 per direction"));
            }
        }
        if !(1..=10).contains(&self.order) {
            return bad("order", format!("{}: must lie in 1..=10", self.order));
        }
        if let Some(b) = self.bulk_order {
            if !(1..=self.order).contains(&b) {
                return bad("bulk_order", format!("{b}: must lie in 1..={}", self.order));
            }
        }
        if self.point_count().is_none_or(|n| n > MAX_POINTS) {
            let field = if self.cells.is_some() { "cells" } else { "order" };
            return bad(
                field,
                format!(
                    "{:?} cells of order {}: more than {MAX_POINTS} quadrature points",
                    self.cells.unwrap_or(self.particles),
                    self.order
                ),
            );
        }
        Ok(())
    }
}

impl Discretisation {
    /// Builds particles, supports, shape functions at every point and the VCI correction.
    pub fn new(domain: Arc<dyn Domain>, settings: Settings) -> Result<Self, DiscretisationError> {
        settings.validate()?;
        let periodic = domain.periodic();
        let n = settings.particles;
        let lat = domain.lattice(n);
        let x: Vec<[f64; 3]> = lat.xi.iter().map(|q| domain.map(*q).0).collect();
        let support = settings.support.spacings();
        let spacing = lat.spacing;
        let mut h = vec![[0, 1, 2].map(|k| support[k] * spacing[k]); lat.xi.len()];
        for &(i, k) in &lat.axis {
            h[i][k] = f64::INFINITY;
        }
        let particles = Particles::new(x, lat.xi.clone(), h, periodic);
        let cells = settings.cells.unwrap_or(lat.cells);
        let faces = domain.boundary();
        let (gx, gw) = gauss_legendre_unit(settings.order);

        let mut raw = volume_points(domain.as_ref(), cells, &gx, &gw);
        let n_volume = raw.len();
        for (f, face) in faces.iter().enumerate() {
            raw.extend(face_points(domain.as_ref(), face, f, cells, &gx, &gw));
        }
        for (f, face) in faces.iter().enumerate() {
            raw.extend(lat.xi.iter().filter(|q| q[face.axis] == face.side as f64).map(|&xi| RawPoint {
                xi,
                x: domain.map(xi).0,
                weight: 0.0,
                normal: [0.0; 3],
                kind: PointKind::Node(f),
            }));
        }
        if let Some(order) = settings.bulk_order {
            let (bx, bw) = gauss_legendre_unit(order);
            raw.extend(
                volume_points(domain.as_ref(), cells, &bx, &bw)
                    .into_iter()
                    .map(|r| RawPoint { kind: PointKind::Bulk, ..r }),
            );
        }
        let shapes: Vec<ShapeValues> = raw
            .par_iter()
            .map(|r| {
                let (x, j) = domain.map(r.xi);
                particles.shape(x, r.xi, &j)
            })
            .collect::<Result<_, _>>()?;
        let mut points: Vec<Point> = raw
            .into_iter()
            .zip(shapes)
            .map(|(r, shape)| Point {
                xi: r.xi,
                x: r.x,
                weight: r.weight,
                normal: r.normal,
                kind: r.kind,
                test_grad: shape.grad.clone(),
                shape,
            })
            .collect();
        tributary_areas(&mut points, faces.len());
        let volume: f64 = points[..n_volume].iter().map(|p| p.weight).sum();
        let spacing = (volume / particles.len() as f64).cbrt();
        if settings.vci {
            apply_vci(&mut points, PointKind::Volume, particles.len());
            apply_vci(&mut points, PointKind::Bulk, particles.len());
        }
        Ok(Self { domain, settings, particles, faces, points, n_volume, spacing })
    }

    /// Index of the boundary face called `name`.
    pub fn face(&self, name: &str) -> Option<usize> {
        self.faces.iter().position(|f| f.name == name)
    }

    /// A probe at an arbitrary reference point X, for evaluating fields there (outputs).
    pub fn probe(&self, x: [f64; 3]) -> Result<Point, DiscretisationError> {
        let xi = self.domain.inverse(x).ok_or(DiscretisationError::Outside { point: x })?;
        self.probe_xi(xi)
    }

    /// A probe at parameter coordinates ξ.
    pub fn probe_xi(&self, xi: [f64; 3]) -> Result<Point, DiscretisationError> {
        let (x, j) = self.domain.map(xi);
        let shape = self.particles.shape(x, xi, &j)?;
        Ok(Point {
            xi,
            x,
            weight: 0.0,
            normal: [0.0; 3],
            kind: PointKind::Volume,
            test_grad: shape.grad.clone(),
            shape,
        })
    }

    /// Number of unknowns (three displacement components per particle).
    pub fn dofs(&self) -> usize {
        3 * self.particles.len()
    }
}

/// A quadrature point before its shape functions are known.
struct RawPoint {
    xi: [f64; 3],
    x: [f64; 3],
    weight: f64,
    normal: [f64; 3],
    kind: PointKind,
}

fn volume_points(domain: &dyn Domain, cells: Counts, gx: &[f64], gw: &[f64]) -> Vec<RawPoint> {
    let mut out = Vec::new();
    let cell_size = cells.map(|c| 1.0 / c as f64);
    for (ck, cj, ci) in grid3([cells[2], cells[1], cells[0]]) {
        for (gk, gj, gi) in grid3([gx.len(); 3]) {
            let xi = [
                (ci as f64 + gx[gi]) * cell_size[0],
                (cj as f64 + gx[gj]) * cell_size[1],
                (ck as f64 + gx[gk]) * cell_size[2],
            ];
            let (x, j) = domain.map(xi);
            let w = gw[gi] * gw[gj] * gw[gk] * cell_size.iter().product::<f64>() * j.determinant().abs();
            if w > 0.0 {
                out.push(RawPoint { xi, x, weight: w, normal: [0.0; 3], kind: PointKind::Volume });
            }
        }
    }
    out
}

fn face_points(
    domain: &dyn Domain,
    face: &BoundaryFace,
    index: usize,
    cells: Counts,
    gx: &[f64],
    gw: &[f64],
) -> Vec<RawPoint> {
    let (a, b, c) = (face.axis, (face.axis + 1) % 3, (face.axis + 2) % 3);
    let (sb, sc) = (1.0 / cells[b] as f64, 1.0 / cells[c] as f64);
    let mut out = Vec::new();
    for (cc, cb, _) in grid3([cells[c], cells[b], 1]) {
        for (gc, gb, _) in grid3([gx.len(), gx.len(), 1]) {
            let mut xi = [0.0; 3];
            xi[a] = face.side as f64;
            xi[b] = (cb as f64 + gx[gb]) * sb;
            xi[c] = (cc as f64 + gx[gc]) * sc;
            let (x, j) = domain.map(xi);
            // cof(J) e_a = J_b × J_c is the area vector of the face ξ_a = const.
            let area = Vector3::from(j.column(b)).cross(&Vector3::from(j.column(c)));
            let norm = area.norm();
            let sign = if face.side == 1 { 1.0 } else { -1.0 } * j.determinant().signum();
            let w = gw[gb] * gw[gc] * sb * sc * norm;
            if w > 1e-14 * (sb * sc) {
                let nrm = (sign * area / norm).into();
                out.push(RawPoint { xi, x, weight: w, normal: nrm, kind: PointKind::Surface(index) });
            }
        }
    }
    out
}

/// Weights of the node points: the particle's tributary area ∫_face φ_J dA on its face.
fn tributary_areas(points: &mut [Point], n_faces: usize) {
    let mut area = vec![std::collections::BTreeMap::<u32, f64>::new(); n_faces];
    for p in points.iter() {
        if let PointKind::Surface(f) = p.kind {
            for (m, &i) in p.shape.index.iter().enumerate() {
                *area[f].entry(i).or_default() += p.shape.phi[m] * p.weight;
            }
        }
    }
    for p in points.iter_mut() {
        if let PointKind::Node(f) = p.kind {
            // A node's own particle is the one at its position: the largest φ there.
            let own = (0..p.shape.index.len()).max_by(|&a, &b| p.shape.phi[a].total_cmp(&p.shape.phi[b]));
            p.weight = own.and_then(|m| area[f].get(&p.shape.index[m]).copied()).unwrap_or(0.0).max(0.0);
        }
    }
}

/// (k, j, i) over `n[0] × n[1] × n[2]`, last index fastest.
fn grid3(n: [usize; 3]) -> impl Iterator<Item = (usize, usize, usize)> {
    (0..n[0]).flat_map(move |k| (0..n[1]).flat_map(move |j| (0..n[2]).map(move |i| (k, j, i))))
}

/// Linear VCI for the volume points of one rule (`kind`: Volume or Bulk):
/// ∇̃φ_I = ∇φ_I + (∫_Γ φ_I N − ∫_Ω ∇φ_I) / |Ω_I|, both volume integrals with that rule.
fn apply_vci(points: &mut [Point], kind: PointKind, n_particles: usize) {
    let mut defect = vec![[0.0; 3]; n_particles];
    let mut measure = vec![0.0; n_particles];
    for p in points.iter() {
        for (m, &i) in p.shape.index.iter().enumerate() {
            let d = &mut defect[i as usize];
            if p.kind == kind {
                measure[i as usize] += p.weight;
                for k in 0..3 {
                    d[k] -= p.shape.grad[m][k] * p.weight;
                }
            } else if let PointKind::Surface(_) = p.kind {
                for k in 0..3 {
                    d[k] += p.shape.phi[m] * p.normal[k] * p.weight;
                }
            }
        }
    }
    for p in points.iter_mut().filter(|p| p.kind == kind) {
        for (m, &i) in p.shape.index.iter().enumerate() {
            let (d, w) = (defect[i as usize], measure[i as usize]);
            for k in 0..3 {
                p.test_grad[m][k] = p.shape.grad[m][k] + d[k] / w;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::domain::Block;

    fn beam(vci: bool, order: usize) -> Discretisation {
        let domain = Arc::new(Block { origin: [0.0; 3], size: [4.0, 1.0, 1.0] });
        Discretisation::new(domain, Settings { particles: [9, 3, 3], order, vci, ..Settings::default() }).unwrap()
    }

    #[test]
    fn volume_and_area_are_exact() {
        let d = beam(true, 2);
        let vol: f64 = d.points[..d.n_volume].iter().map(|p| p.weight).sum();
        assert!((vol - 4.0).abs() < 1e-12);
        let surface = || d.points.iter().filter(|p| matches!(p.kind, PointKind::Surface(_)));
        let area: f64 = surface().map(|p| p.weight).sum();
        assert!((area - 18.0).abs() < 1e-12);
        // Closed surface: ∮ N dA = 0.
        for k in 0..3 {
            let s: f64 = surface().map(|p| p.normal[k] * p.weight).sum();
            assert!(s.abs() < 1e-12);
        }
        // Node weights are tributary areas: they sum to each face's area.
        let x0 = d.face("x0").unwrap();
        let nodes: Vec<_> = d.points.iter().filter(|p| p.kind == PointKind::Node(x0)).collect();
        assert_eq!(nodes.len(), 9);
        let total: f64 = nodes.iter().map(|p| p.weight).sum();
        assert!((total - 1.0).abs() < 0.05, "tributary areas of the face particles: {total}");
    }

    /// max_I |∫_Ω ∇̃φ_I − ∫_Γ φ_I N| over all particles.
    fn integration_defect(d: &Discretisation) -> f64 {
        let mut defect = vec![[0.0; 3]; d.particles.len()];
        for p in &d.points {
            for (m, &i) in p.shape.index.iter().enumerate() {
                for k in 0..3 {
                    defect[i as usize][k] += match p.kind {
                        PointKind::Volume => p.test_grad[m][k] * p.weight,
                        PointKind::Surface(_) => -p.shape.phi[m] * p.normal[k] * p.weight,
                        PointKind::Node(_) | PointKind::Bulk => 0.0,
                    };
                }
            }
        }
        defect.iter().flatten().fold(0.0, |a: f64, b| a.max(b.abs()))
    }

    #[test]
    fn vci_satisfies_the_integration_constraint() {
        let plain = integration_defect(&beam(false, 2));
        let corrected = integration_defect(&beam(true, 2));
        assert!(plain > 1e-4, "plain Gauss should violate it: {plain}");
        assert!(corrected < 1e-13, "VCI: {corrected}");
    }

    #[test]
    fn bad_settings_name_the_field() {
        let domain = Arc::new(Block { origin: [0.0; 3], size: [1.0; 3] });
        let err = Discretisation::new(domain, Settings { order: 0, ..Settings::default() }).unwrap_err();
        assert!(err.to_string().contains("discretisation.order"), "{err}");
    }

    /// Supports per direction: the JSON takes a number or three; a narrower support in one
    /// direction shrinks the particle lists between those of the uniform supports; each entry
    /// is checked, the error naming `support`.
    #[test]
    fn supports_can_differ_per_direction() {
        let parse = |t: &str| serde_json::from_str::<Settings>(t).unwrap().support;
        assert_eq!(parse(r#"{"support": 1.5}"#), Support::Uniform(1.5));
        assert_eq!(parse(r#"{"support": [2, 1.5, 1.5]}"#), Support::PerDirection([2.0, 1.5, 1.5]));
        let mean = |support: Support| {
            let domain = Arc::new(Block { origin: [0.0; 3], size: [4.0, 1.0, 1.0] });
            let settings = Settings { particles: [9, 5, 5], support, ..Settings::default() };
            let d = Discretisation::new(domain, settings).unwrap();
            d.points.iter().map(|p| p.shape.index.len()).sum::<usize>() as f64 / d.points.len() as f64
        };
        let (narrow, mixed, wide) =
            (mean(Support::Uniform(1.5)), mean(Support::PerDirection([1.5, 2.0, 2.0])), mean(Support::Uniform(2.0)));
        assert!(narrow < mixed && mixed < wide, "{narrow} {mixed} {wide}");
        let bad = Settings { support: Support::PerDirection([2.0, 0.9, 2.0]), ..Settings::default() };
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("support") && e.contains("0.9"), "{e}");
    }

    /// Shape functions that cannot be formed name the settings that set them: supports and
    /// particle counts.
    #[test]
    fn an_ill_conditioned_moment_matrix_names_the_fields() {
        let e =
            DiscretisationError::from(MlsError::IllConditioned { point: [1.0, 2.0, 3.0], rcond: 1e-14 }).to_string();
        assert!(
            e.contains("discretisation.support") && e.contains("discretisation.particles") && e.contains("rcond"),
            "{e}"
        );
    }
}
