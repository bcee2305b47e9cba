//! Moving-least-squares shape functions with a linear basis (thesis 2.6, (2.80)–(2.93)).
//!
//! At a point X the approximation is u(X) = Σ_I φ_I(X) u_I with
//! φ_I = pᵀ(X) A⁻¹(X) p(X_I) w_I(X), A = Σ_I w_I p(X_I) pᵀ(X_I), p = [1, X] — shifted to the
//! evaluation point and scaled by the local support size so A stays well conditioned.
//! Derivatives are exact: A γ = p, A γ_{,k} = p_{,k} − A_{,k} γ.
//!
//! The weight is a tensor product of cubic splines measured in the domain's parameter
//! coordinates ξ, with per-particle half-widths: w_I = Π_k w(|ξ_k − ξ_{I,k}| / h_{I,k}).
//! Its physical gradient is ∇_X w = J⁻ᵀ ∇_ξ w with J = ∂X/∂ξ. The basis stays linear in X,
//! so partition of unity and linear reproduction hold whatever the weight.

use kiddo::immutable::float::kdtree::ImmutableKdTree;
use kiddo::Chebyshev;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// Smallest accepted reciprocal condition number of the scaled moment matrix.
pub const MIN_RCOND: f64 = 1e-9;

/// Why shape functions could not be formed at a point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MlsError {
    /// Fewer than four particles cover the point.
    #[error(
        "point {point:?} is covered by {count} particles; a linear basis needs 4 non-coplanar ones (enlarge `support`)"
    )]
    TooFewNeighbours { point: [f64; 3], count: usize },
    /// The moment matrix is near-singular (particles nearly coplanar in the support).
    #[error("moment matrix at point {point:?} is ill-conditioned (rcond {rcond:.2e} < {MIN_RCOND:.0e}); enlarge `support`, or give more `particles` in the direction where they are few")]
    IllConditioned { point: [f64; 3], rcond: f64 },
}

/// Particles with their parameter coordinates and support half-widths.
#[derive(Debug)]
pub struct Particles {
    /// Reference positions X_I.
    pub x: Vec<[f64; 3]>,
    /// Parameter coordinates ξ_I.
    pub xi: Vec<[f64; 3]>,
    /// Support half-widths in ξ per direction.
    pub h: Vec<[f64; 3]>,
    periodic: [bool; 3],
    tree: ImmutableKdTree<f64, u32, 3, 32>,
    max_h: f64,
    /// Particles with an unbounded support direction (always candidates).
    unbounded: Vec<u32>,
}

/// Shape functions of the particles covering one point.
#[derive(Clone, Debug, Default)]
pub struct ShapeValues {
    /// Particle indices, ascending.
    pub index: Vec<u32>,
    /// φ_I(X).
    pub phi: Vec<f64>,
    /// ∇_X φ_I(X).
    pub grad: Vec<[f64; 3]>,
}

/// Cubic spline weight (2.84) on r ∈ [0, 1] and its derivative.
fn cubic_spline(r: f64) -> (f64, f64) {
    if r <= 0.5 {
        (2.0 / 3.0 - 4.0 * r * r + 4.0 * r * r * r, -8.0 * r + 12.0 * r * r)
    } else if r < 1.0 {
        let s = 1.0 - r;
        (4.0 / 3.0 * s * s * s, -4.0 * s * s)
    } else {
        (0.0, 0.0)
    }
}

impl Particles {
    /// Builds the particle set and its kd-tree (in ξ).
    pub fn new(x: Vec<[f64; 3]>, xi: Vec<[f64; 3]>, h: Vec<[f64; 3]>, periodic: [bool; 3]) -> Self {
        assert!(x.len() == xi.len() && x.len() == h.len());
        let tree = ImmutableKdTree::new_from_slice(&xi);
        let max_h = h.iter().flat_map(|h| h.iter().copied()).filter(|v| v.is_finite()).fold(0.0, f64::max);
        let unbounded = (0..h.len()).filter(|&i| h[i].iter().any(|v| v.is_infinite())).map(|i| i as u32).collect();
        Self { x, xi, h, periodic, tree, max_h, unbounded }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Offset ξ − ξ_I, wrapped into (−½, ½] along periodic directions.
    fn offset(&self, xi: &[f64; 3], i: usize) -> [f64; 3] {
        [0, 1, 2].map(|k| {
            let d = xi[k] - self.xi[i][k];
            if self.periodic[k] {
                d - d.round()
            } else {
                d
            }
        })
    }

    /// Weight w_I at parameter point ξ with its ξ-gradient; `None` outside the support.
    fn weight(&self, xi: &[f64; 3], i: usize) -> Option<(f64, [f64; 3])> {
        let d = self.offset(xi, i);
        let h = self.h[i];
        let mut w = [(0.0, 0.0); 3];
        for k in 0..3 {
            let r = d[k].abs() / h[k];
            if r >= 1.0 {
                return None;
            }
            let (v, dv) = cubic_spline(r);
            w[k] = (v, dv * d[k].signum() / h[k]);
        }
        let value = w[0].0 * w[1].0 * w[2].0;
        (value > 0.0).then(|| (value, [w[0].1 * w[1].0 * w[2].0, w[0].0 * w[1].1 * w[2].0, w[0].0 * w[1].0 * w[2].1]))
    }

    /// Indices of particles whose support contains ξ, ascending.
    pub fn covering(&self, xi: &[f64; 3]) -> Vec<u32> {
        let mut shifts = vec![[0.0; 3]];
        for k in 0..3 {
            if self.periodic[k] {
                let base = shifts.clone();
                for s in base {
                    for delta in [-1.0, 1.0] {
                        let mut t = s;
                        t[k] = delta;
                        shifts.push(t);
                    }
                }
            }
        }
        let mut out: Vec<u32> = shifts
            .iter()
            .flat_map(|s| {
                let q = [xi[0] + s[0], xi[1] + s[1], xi[2] + s[2]];
                self.tree.within_unsorted::<Chebyshev>(&q, self.max_h).into_iter().map(|n| n.item)
            })
            .chain(self.unbounded.iter().copied())
            .filter(|&i| self.weight(xi, i as usize).is_some())
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }

    /// Shape functions and physical gradients at X = X(ξ), with J = ∂X/∂ξ there.
    pub fn shape(&self, x: [f64; 3], xi: [f64; 3], jac: &Matrix3<f64>) -> Result<ShapeValues, MlsError> {
        let index = self.covering(&xi);
        if index.len() < 4 {
            return Err(MlsError::TooFewNeighbours { point: x, count: index.len() });
        }
        let jinv_t = jac.try_inverse().map(|m| m.transpose()).unwrap_or_else(Matrix3::zeros);
        let xv = Vector3::from(x);
        let scale = index
            .iter()
            .map(|&i| (Vector3::from(self.x[i as usize]) - xv).norm())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let mut p = Vec::with_capacity(index.len());
        let mut w = Vec::with_capacity(index.len());
        let mut dw = Vec::with_capacity(index.len());
        let mut a = Matrix4::zeros();
        let mut da = [Matrix4::zeros(); 3];
        for &i in &index {
            let (wi, gxi) = self.weight(&xi, i as usize).expect("covering particles have weight");
            let g = jinv_t * Vector3::from(gxi);
            let d = (Vector3::from(self.x[i as usize]) - xv) / scale;
            let pi = Vector4::new(1.0, d[0], d[1], d[2]);
            let ppt = pi * pi.transpose();
            a += wi * ppt;
            for k in 0..3 {
                da[k] += g[k] * ppt;
            }
            p.push(pi);
            w.push(wi);
            dw.push(g);
        }
        let eig = a.symmetric_eigenvalues();
        let (lmin, lmax) = (eig.min(), eig.max());
        let rcond = if lmax > 0.0 { lmin / lmax } else { 0.0 };
        if rcond.is_nan() || rcond < MIN_RCOND {
            return Err(MlsError::IllConditioned { point: x, rcond });
        }
        let lu = a.lu();
        let e0 = Vector4::new(1.0, 0.0, 0.0, 0.0);
        let gamma = lu.solve(&e0).expect("checked conditioning");
        let dgamma: [Vector4<f64>; 3] = [0, 1, 2].map(|k| {
            let mut dp = Vector4::zeros();
            dp[k + 1] = 1.0 / scale;
            lu.solve(&(dp - da[k] * gamma)).expect("checked conditioning")
        });
        let mut phi = Vec::with_capacity(index.len());
        let mut grad = Vec::with_capacity(index.len());
        for n in 0..index.len() {
            let gp = gamma.dot(&p[n]);
            phi.push(gp * w[n]);
            grad.push([0, 1, 2].map(|k| dgamma[k].dot(&p[n]) * w[n] + gp * dw[n][k]));
        }
        Ok(ShapeValues { index, phi, grad })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::domain::{lattice, Block, Domain};

    /// A distorted 6×5×4 particle set in a 3×2×1 box, with supports of 2.2 spacings.
    fn distorted() -> (Block, Particles) {
        let b = Block { origin: [0.0, 0.0, 0.0], size: [3.0, 2.0, 1.0] };
        let n = [6, 5, 4];
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let xi: Vec<[f64; 3]> = lattice(n, [false; 3])
            .into_iter()
            .map(|q| [0, 1, 2].map(|k| (q[k] + 0.25 * rnd() / (n[k] - 1) as f64).clamp(0.0, 1.0)))
            .collect();
        let x = xi.iter().map(|q| b.map(*q).0).collect();
        let h = vec![[0, 1, 2].map(|k| 2.2 / (n[k] - 1) as f64); xi.len()];
        (b, Particles::new(x, xi, h, [false; 3]))
    }

    fn random_points(count: usize) -> Vec<[f64; 3]> {
        let mut s = 99u64;
        (0..count)
            .map(|_| {
                [0; 3].map(|_| {
                    s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
                    (s >> 11) as f64 / (1u64 << 53) as f64
                })
            })
            .collect()
    }

    #[test]
    fn partition_of_unity_and_linear_reproduction() {
        let (b, p) = distorted();
        for xi in random_points(200) {
            let (x, j) = b.map(xi);
            let sv = p.shape(x, xi, &j).unwrap();
            let sum: f64 = sv.phi.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "Σφ = {sum}");
            for d in 0..3 {
                let rep: f64 = sv.index.iter().zip(&sv.phi).map(|(&i, f)| f * p.x[i as usize][d]).sum();
                assert!((rep - x[d]).abs() < 1e-12, "Σφ X_{d} = {rep} vs {}", x[d]);
                for k in 0..3 {
                    let g: f64 = sv.index.iter().zip(&sv.grad).map(|(&i, g)| g[k] * p.x[i as usize][d]).sum();
                    let want = if d == k { 1.0 } else { 0.0 };
                    assert!((g - want).abs() < 1e-11, "Σ∂φ/∂X_{k} X_{d} = {g}");
                }
            }
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let (b, p) = distorted();
        let h = 1e-6;
        for xi in random_points(30) {
            let xi = xi.map(|v| v.clamp(0.01, 0.99));
            let (x, j) = b.map(xi);
            let sv = p.shape(x, xi, &j).unwrap();
            for k in 0..3 {
                let mut xp = x;
                let mut xm = x;
                xp[k] += h;
                xm[k] -= h;
                let (sp, sm) = (
                    p.shape(xp, b.inverse(xp).unwrap(), &j).unwrap(),
                    p.shape(xm, b.inverse(xm).unwrap(), &j).unwrap(),
                );
                for (n, &i) in sv.index.iter().enumerate() {
                    let find = |s: &ShapeValues| s.index.iter().position(|&q| q == i).map_or(0.0, |m| s.phi[m]);
                    let fd = (find(&sp) - find(&sm)) / (2.0 * h);
                    assert!(
                        (fd - sv.grad[n][k]).abs() < 1e-6 * (1.0 + fd.abs()),
                        "particle {i} dir {k}: {fd} vs {}",
                        sv.grad[n][k]
                    );
                }
            }
        }
    }

    #[test]
    fn too_small_support_is_a_named_error() {
        let b = Block { origin: [0.0; 3], size: [1.0; 3] };
        let xi = lattice([3, 3, 3], [false; 3]);
        let x = xi.iter().map(|q| b.map(*q).0).collect();
        let p = Particles::new(x, xi.clone(), vec![[0.2; 3]; xi.len()], [false; 3]);
        let err = p.shape([0.25, 0.25, 0.25], [0.25, 0.25, 0.25], &Matrix3::identity()).unwrap_err();
        assert!(matches!(err, MlsError::TooFewNeighbours { count: 0, .. }), "{err}");
        assert!(err.to_string().contains("0.25"));
    }

    #[test]
    fn periodic_direction_wraps_supports() {
        let xi = lattice([3, 3, 8], [false, false, true]);
        let x = xi.clone();
        let p = Particles::new(x, xi.clone(), vec![[0.8, 0.8, 0.3]; xi.len()], [false, false, true]);
        let near_one = p.covering(&[0.5, 0.5, 0.99]);
        // Particles at ξ₃ = 0 (index k = 0) cover ξ₃ = 0.99 through the wrap.
        assert!(near_one.iter().any(|&i| xi[i as usize][2] == 0.0));
    }
}
