//! Sparse assembly of the residual and the consistent tangent.
//!
//! Every quadrature point contributes through the same bilinear form: with the test vector
//! t_a = [φ_a, ∇̃φ_a] and trial vector s_b = [φ_b, ∇φ_b] of its particles, a point supplies
//! `G` (4×3) and `T` (12×12) such that
//!
//! ```text
//! R_a^i   += Σ_α t_a^α G[α][i]
//! K_ab^ik += Σ_{α,β} t_a^α T[(α,i),(k,β)] s_b^β
//! ```
//!
//! Volume stress terms use the gradient rows (G = Pᵀ w, T = 𝔸 w); surface loads and
//! constraints use the value row. Assembly is then one generic loop.
//!
//! The block pattern (particles sharing a point) is computed once per discretisation. Both
//! loops run in parallel over *particles*, each owning its residual rows or its tangent
//! columns and visiting its points in ascending order, so the floating-point summation order —
//! and the result — is the same for any number of threads.

use crate::numerics::discretisation::Discretisation;
use crate::numerics::linear::CscPattern;
use rayon::prelude::*;

/// The linearisation of one quadrature point, already multiplied by its weight.
#[derive(Clone, Debug)]
pub struct PointTerms {
    /// `G[α][i]`: α = 0 pairs with φ_a, α = 1..3 with ∂φ_a/∂X_α.
    pub g: [[f64; 3]; 4],
    /// `T[(α·3 + i)·12 + k·4 + β]`; `None` when the point has no tangent.
    pub t: Option<Box<[f64; 144]>>,
    /// Which test rows α can be non-zero; skipping the others saves scatter work.
    pub rows: TestRows,
    /// A tangent buffer from an earlier pass, kept for reuse (no allocation per point and pass).
    spare: Option<Box<[f64; 144]>>,
}

/// The non-zero test rows of a point's terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TestRows {
    /// α = 0 only (boundary loads and constraints pair with φ_a).
    Value,
    /// α = 1..3 only (volume stress pairs with ∇̃φ_a).
    Gradient,
}

impl TestRows {
    fn range(self) -> std::ops::Range<usize> {
        match self {
            TestRows::Value => 0..1,
            TestRows::Gradient => 1..4,
        }
    }
}

impl PointTerms {
    /// A point with no contribution, whose non-zero test rows will be `rows`.
    pub fn zero(rows: TestRows) -> Self {
        Self { g: [[0.0; 3]; 4], t: None, rows, spare: None }
    }

    /// Back to [`Self::zero`], keeping any tangent buffer for reuse.
    pub fn reset(&mut self, rows: TestRows) {
        self.g = [[0.0; 3]; 4];
        self.rows = rows;
        if let Some(t) = self.t.take() {
            self.spare = Some(t);
        }
    }

    /// Mutable tangent, created zero on first use.
    pub fn tangent_mut(&mut self) -> &mut [f64; 144] {
        let spare = &mut self.spare;
        self.t.get_or_insert_with(|| match spare.take() {
            Some(mut t) => {
                t.fill(0.0);
                t
            }
            None => Box::new([0.0; 144]),
        })
    }
}

/// Block sparsity of the tangent and, per particle, the points that see it.
#[derive(Clone, Debug)]
pub struct Pattern {
    /// Scalar CSC pattern (3 DOFs per particle, rows sorted).
    pub csc: CscPattern,
    block_ptr: Vec<usize>,
    block_rows: Vec<u32>,
    seen_ptr: Vec<usize>,
    /// (point, local index of the particle in that point's list), by particle, points ascending.
    seen: Vec<(u32, u16)>,
    /// The test vector [φ_a, ∇̃φ_a] of each `seen` entry, stored in the same order so that the
    /// residual gathers stream through memory instead of visiting every point's shape data.
    seen_test: Vec<[f64; 4]>,
}

impl Pattern {
    /// Builds the pattern from the points' particle lists.
    pub fn new(disc: &Discretisation) -> Self {
        let n = disc.particles.len();
        let mut count = vec![0usize; n + 1];
        for p in &disc.points {
            for &i in &p.shape.index {
                count[i as usize + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let seen_ptr = count.clone();
        let mut seen = vec![(0u32, 0u16); seen_ptr[n]];
        let mut fill = count;
        for (q, p) in disc.points.iter().enumerate() {
            for (m, &i) in p.shape.index.iter().enumerate() {
                seen[fill[i as usize]] = (q as u32, m as u16);
                fill[i as usize] += 1;
            }
        }
        let rows: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map(|j| {
                let mut r: Vec<u32> = seen[seen_ptr[j]..seen_ptr[j + 1]]
                    .iter()
                    .flat_map(|&(q, _)| disc.points[q as usize].shape.index.iter().copied())
                    .collect();
                r.sort_unstable();
                r.dedup();
                r
            })
            .collect();
        let mut block_ptr = vec![0usize; n + 1];
        for j in 0..n {
            block_ptr[j + 1] = block_ptr[j] + rows[j].len();
        }
        let block_rows: Vec<u32> = rows.into_iter().flatten().collect();
        let mut col_ptr = Vec::with_capacity(3 * n + 1);
        let mut row_idx = Vec::with_capacity(9 * block_rows.len());
        col_ptr.push(0u32);
        for j in 0..n {
            let r = &block_rows[block_ptr[j]..block_ptr[j + 1]];
            for _ in 0..3 {
                row_idx.extend(r.iter().flat_map(|&i| [3 * i, 3 * i + 1, 3 * i + 2]));
                col_ptr.push(row_idx.len() as u32);
            }
        }
        let csc = CscPattern { n: 3 * n, col_ptr, row_idx };
        let seen_test = seen.iter().map(|&(q, a)| test_vector(&disc.points[q as usize], a as usize)).collect();
        Self { csc, block_ptr, block_rows, seen_ptr, seen, seen_test }
    }

    /// Particles coupled to particle `j` (its block column), ascending.
    pub fn block_column(&self, j: usize) -> &[u32] {
        &self.block_rows[self.block_ptr[j]..self.block_ptr[j + 1]]
    }

    fn seen_by(&self, j: usize) -> &[(u32, u16)] {
        &self.seen[self.seen_ptr[j]..self.seen_ptr[j + 1]]
    }

    /// Residual R (length 3N) from the points' G terms.
    pub fn residual(&self, disc: &Discretisation, terms: &[PointTerms]) -> Vec<f64> {
        if serial() {
            return scatter(disc, disc.points.iter().zip(terms).map(|(p, t)| (p, t.rows, t.g)));
        }
        let mut r = vec![0.0; disc.dofs()];
        r.par_chunks_mut(3).enumerate().for_each(|(i, ri)| {
            let range = self.seen_ptr[i]..self.seen_ptr[i + 1];
            for (&(q, _), t) in self.seen[range.clone()].iter().zip(&self.seen_test[range]) {
                let terms = &terms[q as usize];
                for (c, rc) in ri.iter_mut().enumerate() {
                    *rc += test_pairing(t, terms.rows, &terms.g, c);
                }
            }
        });
        r
    }

    /// K v from the points' tangent terms without assembling K — the same sum as
    /// [`Self::tangent`]: (K v)_a^i = Σ_α t_a^α Σ_{k,β} T[(α,i),(k,β)] Σ_b s_b^β v_b^k.
    ///
    /// On one thread the product is gathered, applied and scattered point by point; on more,
    /// per-point products are formed in parallel and gathered per particle. Each entry sums
    /// the same terms in the same (ascending point) order either way: the same bits.
    pub fn apply(&self, disc: &Discretisation, terms: &[PointTerms], v: &[f64]) -> Vec<f64> {
        if serial() {
            return scatter(
                disc,
                disc.points
                    .iter()
                    .zip(terms)
                    .filter_map(|(p, t)| t.t.as_ref().map(|tt| (p, t.rows, point_product(p, tt, t.rows, v)))),
            );
        }
        let products: Vec<PointTerms> = disc
            .points
            .par_iter()
            .zip(terms)
            .map(|(p, t)| PointTerms {
                g: t.t.as_ref().map_or([[0.0; 3]; 4], |tt| point_product(p, tt, t.rows, v)),
                ..PointTerms::zero(t.rows)
            })
            .collect();
        self.residual(disc, &products)
    }

    /// Residual from the terms of a few points (`(point index, terms)`, ascending), the rest
    /// contributing nothing: a scatter in point order, deterministic.
    pub fn residual_of(&self, disc: &Discretisation, terms: &[(usize, PointTerms)]) -> Vec<f64> {
        scatter(disc, terms.iter().map(|(q, t)| (&disc.points[*q], t.rows, t.g)))
    }

    /// Tangent values on [`Self::csc`] from the points' T terms.
    pub fn tangent(&self, disc: &Discretisation, terms: &[PointTerms], values: &mut Vec<f64>) {
        let n = disc.particles.len();
        values.clear();
        values.resize(self.csc.nnz(), 0.0);
        let mut columns: Vec<&mut [f64]> = Vec::with_capacity(n);
        let mut rest: &mut [f64] = values;
        for j in 0..n {
            let (col, tail) = rest.split_at_mut(9 * self.block_column(j).len());
            columns.push(col);
            rest = tail;
        }
        columns.into_par_iter().enumerate().for_each_init(
            || vec![0u32; n],
            |slot, (j, vals)| {
                let rows = self.block_column(j);
                for (s, &r) in rows.iter().enumerate() {
                    slot[r as usize] = s as u32;
                }
                let stride = 3 * rows.len();
                for &(q, b) in self.seen_by(j) {
                    let Some(t) = &terms[q as usize].t else { continue };
                    let p = &disc.points[q as usize];
                    let sb = trial_vector(p, b as usize);
                    let rows = terms[q as usize].rows;
                    // H[α][k·3 + i] = Σ_β T[(α,i),(k,β)] s_b^β for the point's non-zero rows α
                    let mut h = [[0.0; 9]; 4];
                    for alpha in rows.range() {
                        for k in 0..3 {
                            for i in 0..3 {
                                let base = (alpha * 3 + i) * 12 + k * 4;
                                h[alpha][k * 3 + i] =
                                    t[base] * sb[0] + t[base + 1] * sb[1] + t[base + 2] * sb[2] + t[base + 3] * sb[3];
                            }
                        }
                    }
                    for (a, &ia) in p.shape.index.iter().enumerate() {
                        let ta = test_vector(p, a);
                        // K_ab^ik for the nine (k, i), one expression over all nine lanes.
                        let kab: [f64; 9] = match rows {
                            TestRows::Value => h[0].map(|x| ta[0] * x),
                            TestRows::Gradient => {
                                std::array::from_fn(|m| ta[1] * h[1][m] + ta[2] * h[2][m] + ta[3] * h[3][m])
                            }
                        };
                        let off = 3 * slot[ia as usize] as usize;
                        for k in 0..3 {
                            let col = &mut vals[k * stride + off..k * stride + off + 3];
                            for (v, x) in col.iter_mut().zip(&kab[3 * k..3 * k + 3]) {
                                *v += x;
                            }
                        }
                    }
                }
            },
        );
    }
}

/// Whether assembly runs on one thread, where a point-by-point scatter needs no per-particle
/// gather (and gives the same sums).
fn serial() -> bool {
    rayon::current_num_threads() == 1
}

/// Σ_α t^α G[α][c] over a point's non-zero test rows: one test vector paired with G.
fn test_pairing(t: &[f64; 4], rows: TestRows, g: &[[f64; 3]; 4], c: usize) -> f64 {
    match rows {
        TestRows::Value => t[0] * g[0][c],
        TestRows::Gradient => t[1] * g[1][c] + t[2] * g[2][c] + t[3] * g[3][c],
    }
}

/// The residual from per-point G terms, scattered point by point in ascending order: every
/// entry sums its points' contributions in the order the per-particle gather does.
fn scatter<'a>(
    disc: &Discretisation,
    points: impl Iterator<Item = (&'a crate::numerics::discretisation::Point, TestRows, [[f64; 3]; 4])>,
) -> Vec<f64> {
    let mut r = vec![0.0; disc.dofs()];
    // A point with G = 0 would add only zeros (x + 0 = x, and +0 + −0 = +0): skipped.
    for (p, rows, g) in points.filter(|(_, _, g)| g.iter().flatten().any(|&x| x != 0.0)) {
        for (a, &i) in p.shape.index.iter().enumerate() {
            let t = test_vector(p, a);
            let ri = &mut r[3 * i as usize..3 * i as usize + 3];
            for (c, rc) in ri.iter_mut().enumerate() {
                *rc += test_pairing(&t, rows, &g, c);
            }
        }
    }
    r
}

/// G[α][i] = Σ_{k,β} T[(α,i),(k,β)] s^β_k of one point's tangent applied to the trial
/// combination of `v` there (s^0 = Σ_b φ_b v_b, s^β = Σ_b ∂_β φ_b v_b).
fn point_product(
    p: &crate::numerics::discretisation::Point,
    tt: &[f64; 144],
    rows: TestRows,
    v: &[f64],
) -> [[f64; 3]; 4] {
    let (value, grad) = p.field(v);
    let s = [value, [0, 1, 2].map(|k| grad[k][0]), [0, 1, 2].map(|k| grad[k][1]), [0, 1, 2].map(|k| grad[k][2])];
    let mut g = [[0.0; 3]; 4];
    for alpha in rows.range() {
        for i in 0..3 {
            let base = (alpha * 3 + i) * 12;
            g[alpha][i] = (0..3).map(|k| (0..4).map(|beta| tt[base + k * 4 + beta] * s[beta][k]).sum::<f64>()).sum();
        }
    }
    g
}

/// [φ_a, ∇̃φ_a] at a point.
fn test_vector(p: &crate::numerics::discretisation::Point, a: usize) -> [f64; 4] {
    let g = p.test_grad[a];
    [p.shape.phi[a], g[0], g[1], g[2]]
}

/// [φ_b, ∇φ_b] at a point.
fn trial_vector(p: &crate::numerics::discretisation::Point, b: usize) -> [f64; 4] {
    let g = p.shape.grad[b];
    [p.shape.phi[b], g[0], g[1], g[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reset keeps the tangent buffer but not its values: the next tangent starts at zero,
    /// and a pass without one leaves `t` empty.
    #[test]
    fn reset_terms_reuse_their_buffer_from_zero() {
        let mut terms = PointTerms::zero(TestRows::Gradient);
        terms.tangent_mut()[17] = 3.0;
        terms.g[1][2] = 1.0;
        let buffer = terms.t.as_deref().map(|t| t.as_ptr());
        terms.reset(TestRows::Value);
        assert!(terms.t.is_none() && terms.g == [[0.0; 3]; 4] && terms.rows == TestRows::Value);
        assert!(terms.tangent_mut().iter().all(|&x| x == 0.0), "a reused tangent starts at zero");
        assert_eq!(terms.t.as_deref().map(|t| t.as_ptr()), buffer, "the buffer is reused");
    }
}
