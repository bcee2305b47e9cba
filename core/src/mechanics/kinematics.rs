//! Finite-strain kinematics shared by every law and load: deformation gradient, Green–Lagrange
//! strain, cofactor and its derivative, and the Voigt conventions of the material tangents.
//!
//! Voigt order is [11, 22, 33, 23, 13, 12]; strain vectors carry engineering shears (2E₁₂),
//! stress vectors carry tensor components (S₁₂).

use nalgebra::{Matrix3, Matrix6, Vector6};

/// Second-order tensor (3×3).
pub type Tensor2 = Matrix3<f64>;

/// Index pairs of the Voigt order.
pub const VOIGT: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];

/// Voigt slot of the symmetric index pair (i, j).
pub const fn voigt_index(i: usize, j: usize) -> usize {
    match (i, j) {
        (0, 0) => 0,
        (1, 1) => 1,
        (2, 2) => 2,
        (1, 2) | (2, 1) => 3,
        (0, 2) | (2, 0) => 4,
        _ => 5,
    }
}

/// Green–Lagrange strain E = ½(FᵀF − I) (2.11) of F = I + H, formed from the displacement
/// gradient H as ½(H + Hᵀ + HᵀH): the same tensor, but strains far below the rounding of 1 keep
/// their digits (from F they are lost, and Newton cannot converge on loads of 1e-12).
pub fn green_lagrange(h: &Tensor2) -> Tensor2 {
    0.5 * (h + h.transpose() + h.transpose() * h)
}

/// Deformation gradient F = Grad φ = I + H of the displacement gradient H (2.1)–(2.2).
pub fn deformation_gradient(h: &Tensor2) -> Tensor2 {
    Tensor2::identity() + h
}

/// Symmetric tensor → Voigt vector with tensor components (stress-like).
pub fn to_voigt_stress(s: &Tensor2) -> Vector6<f64> {
    Vector6::from_fn(|k, _| s[VOIGT[k]])
}

/// Voigt stress vector → symmetric tensor.
pub fn from_voigt_stress(v: &Vector6<f64>) -> Tensor2 {
    Tensor2::from_fn(|i, j| v[voigt_index(i, j)])
}

/// Cofactor cof(F) = det(F) F⁻ᵀ, computed without inversion so it is defined for any F.
/// It maps reference area vectors to current ones: n da = cof(F) N dA (Nanson).
pub fn cofactor(f: &Tensor2) -> Tensor2 {
    let c0 = f.column(0);
    let c1 = f.column(1);
    let c2 = f.column(2);
    // cof(F) columns: the cross products of F's other two columns.
    Tensor2::from_columns(&[c1.cross(&c2), c2.cross(&c0), c0.cross(&c1)])
}

/// ∂cof(F)_{iA}/∂F_{kB} contracted with a reference vector N over A, as three matrices:
/// `out[B][(i, k)] = Σ_A ∂cof_{iA}/∂F_{kB} N_A`. Used by the follower-pressure tangent and the
/// cavity-volume derivative.
pub fn cofactor_derivative_dot(f: &Tensor2, n: &[f64; 3]) -> [Tensor2; 3] {
    // cof_{iA} = ½ ε_{ijk} ε_{ABC} F_{jB} F_{kC}, so ∂cof_{iA}/∂F_{kB} = ε_{ikj} ε_{ABC} F_{jC}.
    let mut out = [Tensor2::zeros(); 3];
    for (b, out_b) in out.iter_mut().enumerate() {
        for i in 0..3 {
            for k in 0..3 {
                let mut v = 0.0;
                for j in 0..3 {
                    let e1 = levi_civita(i, k, j);
                    if e1 == 0.0 {
                        continue;
                    }
                    for (a, n_a) in n.iter().enumerate() {
                        for c in 0..3 {
                            let e2 = levi_civita(a, b, c);
                            if e2 != 0.0 {
                                v += e1 * e2 * f[(j, c)] * n_a;
                            }
                        }
                    }
                }
                out_b[(i, k)] = v;
            }
        }
    }
    out
}

fn levi_civita(i: usize, j: usize, k: usize) -> f64 {
    match (i, j, k) {
        (0, 1, 2) | (1, 2, 0) | (2, 0, 1) => 1.0,
        (0, 2, 1) | (2, 1, 0) | (1, 0, 2) => -1.0,
        _ => 0.0,
    }
}

/// First elasticity tensor 𝔸_{iAkB} = ∂P_{iA}/∂F_{kB} = δ_{ik} S_{AB} + F_{iC} ℂ_{CADB} F_{kD},
/// from the second Piola–Kirchhoff stress and its Voigt tangent ℂ = ∂S/∂E.
/// Returned flat with index `((i*3 + a)*3 + k)*3 + b`.
pub fn first_elasticity(f: &Tensor2, s: &Tensor2, c: &Matrix6<f64>) -> [f64; 81] {
    // G[(C,A),(k,B)] = Σ_D ℂ_{CADB} F_{kD}
    let mut g = [0.0; 81];
    for ca in 0..9 {
        let (cc, a) = (ca / 3, ca % 3);
        let r = voigt_index(cc, a);
        for k in 0..3 {
            for b in 0..3 {
                let mut v = 0.0;
                for d in 0..3 {
                    v += c[(r, voigt_index(d, b))] * f[(k, d)];
                }
                g[(ca * 3 + k) * 3 + b] = v;
            }
        }
    }
    let mut out = [0.0; 81];
    for i in 0..3 {
        for a in 0..3 {
            for k in 0..3 {
                for b in 0..3 {
                    let mut v = if i == k { s[(a, b)] } else { 0.0 };
                    for cc in 0..3 {
                        v += f[(i, cc)] * g[((cc * 3 + a) * 3 + k) * 3 + b];
                    }
                    out[((i * 3 + a) * 3 + k) * 3 + b] = v;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_f() -> Tensor2 {
        Tensor2::new(1.1, 0.2, -0.1, 0.05, 0.9, 0.3, -0.2, 0.1, 1.2)
    }

    #[test]
    fn cofactor_is_det_times_inverse_transpose() {
        let f = sample_f();
        let expected = f.determinant() * f.try_inverse().unwrap().transpose();
        assert!((cofactor(&f) - expected).norm() < 1e-14);
    }

    #[test]
    fn cofactor_derivative_matches_finite_differences() {
        let f = sample_f();
        let n = [0.3, -0.5, 0.8];
        let d = cofactor_derivative_dot(&f, &n);
        let nv = nalgebra::Vector3::from(n);
        let h = 1e-6;
        for k in 0..3 {
            for b in 0..3 {
                let mut fp = f;
                let mut fm = f;
                fp[(k, b)] += h;
                fm[(k, b)] -= h;
                let fd = (cofactor(&fp) * nv - cofactor(&fm) * nv) / (2.0 * h);
                for i in 0..3 {
                    assert!((fd[i] - d[b][(i, k)]).abs() < 1e-8);
                }
            }
        }
    }

    #[test]
    fn voigt_round_trip() {
        let s = Tensor2::new(1.0, 2.0, 3.0, 2.0, 4.0, 5.0, 3.0, 5.0, 6.0);
        assert_eq!(from_voigt_stress(&to_voigt_stress(&s)), s);
    }
}
