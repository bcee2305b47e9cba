//! Right-preconditioned GMRES (Saad & Schultz 1986) for the Newton systems of the beat: the
//! operator is the current bordered Jacobian applied matrix-free, the preconditioner the
//! factorisation of an earlier one ([`crate::mechanics::solver::Solver::solve_bordered`]). A reused
//! factorisation that no longer contracts the Newton iteration on its own still clusters the
//! spectrum, so a few Krylov steps restore Newton's convergence without refactorising.

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves A x = b to ‖b − A x‖ ≤ `rtol` ‖b‖ in at most `max_iterations` steps, from x = 0,
/// with A applied by `apply` and the preconditioner M⁻¹ by `precondition`. Returns x and the
/// steps taken, or `None` if the tolerance was not reached (or a step broke down).
pub fn gmres(
    b: &[f64],
    apply: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    precondition: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    rtol: f64,
    max_iterations: usize,
) -> Option<(Vec<f64>, usize)> {
    let beta = dot(b, b).sqrt();
    if beta == 0.0 {
        return Some((vec![0.0; b.len()], 0));
    }
    let mut basis: Vec<Vec<f64>> = vec![b.iter().map(|x| x / beta).collect()];
    let mut directions: Vec<Vec<f64>> = Vec::new();
    // Hessenberg columns, Givens rotations (c, s) and the rotated right-hand side g.
    let mut h: Vec<Vec<f64>> = Vec::new();
    let mut rotations: Vec<(f64, f64)> = Vec::new();
    let mut g = vec![beta];
    for j in 0..max_iterations {
        let z = precondition(&basis[j]);
        let mut w = apply(&z);
        directions.push(z);
        let mut col = Vec::with_capacity(j + 2);
        for v in &basis {
            let hij = dot(&w, v);
            w.iter_mut().zip(v).for_each(|(x, y)| *x -= hij * y);
            col.push(hij);
        }
        let norm = dot(&w, &w).sqrt();
        col.push(norm);
        for (i, &(c, s)) in rotations.iter().enumerate() {
            let (p, q) = (col[i], col[i + 1]);
            col[i] = c * p + s * q;
            col[i + 1] = -s * p + c * q;
        }
        let (p, q) = (col[j], col[j + 1]);
        let r = p.hypot(q);
        if !r.is_finite() || r == 0.0 {
            return None;
        }
        let (c, s) = (p / r, q / r);
        col[j] = r;
        col[j + 1] = 0.0;
        rotations.push((c, s));
        g.push(-s * g[j]);
        g[j] *= c;
        h.push(col);
        let converged = g[j + 1].abs() <= rtol * beta;
        if converged || j + 1 == max_iterations || norm == 0.0 {
            if !converged && norm != 0.0 {
                return None;
            }
            // Back substitution for y, then x = Σ y_i z_i.
            let k = j + 1;
            let mut y = vec![0.0; k];
            for i in (0..k).rev() {
                let sum: f64 = (i + 1..k).map(|m| h[m][i] * y[m]).sum();
                y[i] = (g[i] - sum) / h[i][i];
            }
            let mut x = vec![0.0; b.len()];
            for (yi, z) in y.iter().zip(&directions) {
                x.iter_mut().zip(z).for_each(|(p, q)| *p += yi * q);
            }
            return Some((x, k));
        }
        basis.push(w.iter().map(|x| x / norm).collect());
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A non-symmetric system with an inexact preconditioner (the diagonal of a nearby
    /// matrix) is solved to the tolerance, and the answer satisfies the system.
    #[test]
    fn solves_a_nonsymmetric_system_with_a_stale_preconditioner() {
        let n = 30;
        let a = |i: usize, j: usize| {
            if i == j {
                4.0 + i as f64 * 0.1
            } else if j == i + 1 {
                -1.3
            } else if i == j + 1 {
                -0.7
            } else if j == (i * 7 + 3) % n {
                0.2
            } else {
                0.0
            }
        };
        let mul = |x: &[f64]| (0..n).map(|i| (0..n).map(|j| a(i, j) * x[j]).sum()).collect::<Vec<f64>>();
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let (x, k) = gmres(
            &b,
            &mut |x| mul(x),
            &mut |r| r.iter().enumerate().map(|(i, v)| v / (3.5 + i as f64 * 0.1)).collect(),
            1e-10,
            n,
        )
        .expect("converges");
        let r: Vec<f64> = mul(&x).iter().zip(&b).map(|(p, q)| p - q).collect();
        assert!(dot(&r, &r).sqrt() <= 1e-9 * dot(&b, &b).sqrt(), "residual after {k} steps");
        assert!(k < n, "{k}");
        assert!(gmres(&b, &mut |x| mul(x), &mut |r| r.to_vec(), 1e-10, 3).is_none(), "3 steps are too few");
    }
}
