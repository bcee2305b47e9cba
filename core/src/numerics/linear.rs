//! Sparse direct solves with faer: the symbolic LU (ordering, supernodes) is computed once per
//! sparsity pattern and every Newton iteration refactorises values only.
//! Parallelism is passed explicitly ([`faer::Par`]), never read from a global.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

/// Failure of a linear solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearError {
    /// The factorisation failed (structurally singular or out of memory).
    #[error("sparse LU failed: {0}")]
    Factorisation(String),
    /// The solution is not finite: the matrix is numerically singular.
    #[error("the tangent matrix is numerically singular (non-finite solution)")]
    Singular,
}

/// A compressed-sparse-column pattern (square, sorted rows per column).
#[derive(Clone, Debug)]
pub struct CscPattern {
    /// Order of the matrix.
    pub n: usize,
    /// Column start offsets, length n + 1.
    pub col_ptr: Vec<u32>,
    /// Row index of each stored entry.
    pub row_idx: Vec<u32>,
}

impl CscPattern {
    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, u32> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// y = A x for values laid out on this pattern.
    pub fn mul(&self, values: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for (j, xj) in x.iter().enumerate() {
            for e in self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize {
                y[self.row_idx[e] as usize] += values[e] * xj;
            }
        }
        y
    }
}

/// LU factorisation of matrices sharing one pattern.
pub struct SparseLu {
    pattern: CscPattern,
    symbolic: SymbolicLu<u32>,
    numeric: NumericLu<u32, f64>,
    factor_buf: MemBuffer,
    solve_buf: MemBuffer,
    par: Par,
    factored: bool,
}

impl std::fmt::Debug for SparseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseLu").field("n", &self.pattern.n).field("nnz", &self.pattern.nnz()).finish()
    }
}

/// Below this many unknowns the numeric LU runs on one thread whatever `par` says: faer's
/// parallel LU is slower there (363-particle beat, 1 089 DOFs, 75 factorisations: 2.30 s on two
/// threads against 1.56 s on one, this machine).
const PARALLEL_LU_MIN_DOFS: usize = 4000;

impl SparseLu {
    /// Symbolic analysis of `pattern`, done once.
    pub fn new(pattern: CscPattern, par: Par) -> Result<Self, LinearError> {
        let par = if pattern.n < PARALLEL_LU_MIN_DOFS { Par::Seq } else { par };
        let symbolic = factorize_symbolic_lu(pattern.symbolic(), Default::default())
            .map_err(|e| LinearError::Factorisation(format!("{e:?}")))?;
        let factor_buf = MemBuffer::new(symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default()));
        let solve_buf = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, par));
        Ok(Self { pattern, symbolic, numeric: NumericLu::new(), factor_buf, solve_buf, par, factored: false })
    }

    /// The pattern this factorisation was analysed for.
    pub fn pattern(&self) -> &CscPattern {
        &self.pattern
    }

    /// Numeric factorisation of the matrix with `values` on the analysed pattern.
    pub fn factor(&mut self, values: &[f64]) -> Result<(), LinearError> {
        let a = SparseColMatRef::new(self.pattern.symbolic(), values);
        self.factored = false;
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                a,
                self.par,
                MemStack::new(&mut self.factor_buf),
                Default::default(),
            )
            .map_err(|e| LinearError::Factorisation(format!("{e:?}")))?;
        self.factored = true;
        Ok(())
    }

    /// Solves A x = b in place with the last factorisation.
    pub fn solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearError> {
        assert!(self.factored, "solve before factor");
        // `numeric` is only ever filled by `symbolic.factorize_numeric_lu` (in `factor`).
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let n = rhs.len();
        lu.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(rhs, n, 1),
            self.par,
            MemStack::new(&mut self.solve_buf),
        );
        if rhs.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(LinearError::Singular)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_nonsymmetric_system_and_refactors() {
        // [[4, 1, 0], [2, 5, 1], [0, 3, 6]] in CSC.
        let pattern = CscPattern { n: 3, col_ptr: vec![0, 2, 5, 7], row_idx: vec![0, 1, 0, 1, 2, 1, 2] };
        let mut lu = SparseLu::new(pattern.clone(), Par::Seq).unwrap();
        for scale in [1.0, 2.0] {
            let vals: Vec<f64> = [4.0, 2.0, 1.0, 5.0, 3.0, 1.0, 6.0].iter().map(|v| v * scale).collect();
            lu.factor(&vals).unwrap();
            let x = [1.0, -2.0, 0.5];
            let mut b = pattern.mul(&vals, &x);
            lu.solve(&mut b).unwrap();
            for k in 0..3 {
                assert!((b[k] - x[k]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn singular_matrix_is_an_error() {
        let pattern = CscPattern { n: 2, col_ptr: vec![0, 2, 4], row_idx: vec![0, 1, 0, 1] };
        let mut lu = SparseLu::new(pattern, Par::Seq).unwrap();
        let r = lu.factor(&[1.0, 2.0, 2.0, 4.0]).and_then(|_| lu.solve(&mut [1.0, 1.0]));
        assert!(r.is_err());
    }
}
