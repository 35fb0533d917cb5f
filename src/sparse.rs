//! The sparse linear algebra of gearsim: faer's sparse matrices and sparse LU wrapped in one
//! place (as `linalg` wraps the dense calls), for the modal analysis of large models.
//!
//! - [`SparseMatrix`]: a compressed-column real matrix built from (row, column, value)
//!   triplets, duplicates summed in a fixed order (so results do not depend on a hash order);
//! - [`SparseLu`]: faer's sparse LU with partial pivoting (fill-reducing column ordering),
//!   checked after factorisation because faer does not report a singular matrix: the factors
//!   must solve A x = A 1 back to x = 1 within 1e-6, else the matrix is treated as singular;
//! - [`ComplexCombination`], [`ComplexSparseLu`]: the same LU of complex combinations
//!   sum_k c_k A_k of real sparse matrices (pattern and symbolic factorisation shared), for
//!   inverse iteration at a complex shift (`modal`'s root refinement). It is
//!   meant for matrices that are nearly singular on purpose (a shift next to an eigenvalue),
//!   so it checks only that the factors are finite, not that they solve accurately.

use faer::sparse::{SparseColMat, Triplet};
use faer::{c64, Mat};

use crate::error::ModelError;

/// A real sparse matrix in compressed-column form.
#[derive(Debug, Clone)]
pub struct SparseMatrix {
    inner: SparseColMat<usize, f64>,
}

impl SparseMatrix {
    /// Builds an `nrows` x `ncols` matrix from (row, column, value) triplets; repeated
    /// positions are summed, zeros are dropped.
    pub fn from_triplets(
        nrows: usize,
        ncols: usize,
        mut triplets: Vec<(usize, usize, f64)>,
    ) -> Result<Self, ModelError> {
        triplets.sort_by_key(|t| (t.1, t.0));
        let mut merged: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(triplets.len());
        for (i, j, v) in triplets {
            match merged.last_mut() {
                Some(t) if t.row == i && t.col == j => t.val += v,
                _ => merged.push(Triplet::new(i, j, v)),
            }
        }
        merged.retain(|t| t.val != 0.0);
        let inner = SparseColMat::try_new_from_triplets(nrows, ncols, &merged).map_err(|e| {
            ModelError::numerics("sparse matrix", format!("cannot build it: {e:?}"))
        })?;
        Ok(SparseMatrix { inner })
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.inner.nrows()
    }

    /// Stored entries (row, column, value), column by column.
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        let r = self.inner.as_ref();
        (0..r.ncols()).flat_map(move |j| {
            r.row_idx_of_col(j)
                .zip(r.val_of_col(j).iter())
                .map(move |(i, &v)| (i, j, v))
        })
    }

    /// y = A x.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.inner.nrows()];
        self.mul_vec_add(1.0, x, &mut y);
        y
    }

    /// y += alpha A x.
    pub fn mul_vec_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        let r = self.inner.as_ref();
        for (j, &xj) in x.iter().enumerate().take(r.ncols()) {
            if xj == 0.0 {
                continue;
            }
            let a = alpha * xj;
            for (i, &v) in r.row_idx_of_col(j).zip(r.val_of_col(j).iter()) {
                y[i] += v * a;
            }
        }
    }

    /// The linear combination sum_k c_k A_k of matrices of the same size.
    pub fn combination(terms: &[(f64, &SparseMatrix)]) -> Result<SparseMatrix, ModelError> {
        let (n, m) = terms
            .first()
            .map(|t| (t.1.inner.nrows(), t.1.inner.ncols()))
            .unwrap_or((0, 0));
        let mut triplets = Vec::new();
        for &(c, a) in terms {
            if c != 0.0 {
                triplets.extend(a.entries().map(|(i, j, v)| (i, j, c * v)));
            }
        }
        SparseMatrix::from_triplets(n, m, triplets)
    }

    /// Largest |a_ij| (a cheap norm for relative tolerances).
    pub fn max_abs(&self) -> f64 {
        self.entries().fold(0.0, |a, (_, _, v)| a.max(v.abs()))
    }

    /// The dense copy (tests, small models).
    pub fn to_dense(&self) -> Mat<f64> {
        let mut d = Mat::zeros(self.inner.nrows(), self.inner.ncols());
        for (i, j, v) in self.entries() {
            d[(i, j)] += v;
        }
        d
    }
}

/// The sparse LU factors of a square real matrix.
pub struct SparseLu {
    lu: faer::sparse::linalg::solvers::Lu<usize, f64>,
    n: usize,
}

impl SparseLu {
    /// Factorises `a`; `context` names the matrix in the error of a singular one.
    pub fn new(a: &SparseMatrix, context: &str) -> Result<Self, ModelError> {
        let n = a.nrows();
        let singular = || {
            ModelError::numerics(
                "sparse factorisation",
                format!("the {context} is singular to working precision"),
            )
        };
        let lu = a.inner.sp_lu().map_err(|_| singular())?;
        let out = SparseLu { lu, n };
        // faer does not flag a singular matrix: solve A x = A x0 and check that x0 comes
        // back (x0 varied, so that no simple null vector is orthogonal to it).
        let x0: Vec<f64> = (0..n).map(|i| 1.0 + 0.5 * (i as f64).sin()).collect();
        let mut x = a.mul_vec(&x0);
        out.solve_in_place(&mut x);
        // (f64::max would pass over a NaN from a zero pivot: test every entry.)
        if !x.iter().zip(&x0).all(|(v, w)| (v - w).abs() <= 1e-6) {
            return Err(singular());
        }
        Ok(out)
    }

    /// Overwrites `b` with A^-1 b.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        use faer::linalg::solvers::SolveCore;
        let mut m = faer::MatMut::from_column_major_slice_mut(b, self.n, 1);
        self.lu.solve_in_place_with_conj(faer::Conj::No, m.as_mut());
    }
}

/// The pattern of complex combinations sum_k c_k A_k of fixed real sparse matrices A_k (one
/// size): the union of their patterns, and its symbolic LU (the fill-reducing ordering and
/// elimination structure), computed once and shared by every factorisation with other
/// coefficients (the roots of one speed in `modal`).
pub struct ComplexCombination {
    template: SparseColMat<usize, c64>,
    symbolic: faer::sparse::linalg::solvers::SymbolicLu<usize>,
    /// Per matrix A_k: (slot in the template's values, value) of each entry.
    terms: Vec<Vec<(usize, f64)>>,
    n: usize,
}

impl ComplexCombination {
    /// The pattern of combinations of `matrices`; `context` names the matrix in errors.
    pub fn new(matrices: &[&SparseMatrix], context: &str) -> Result<Self, ModelError> {
        let n = matrices.first().map_or(0, |a| a.nrows());
        let mut all: Vec<(usize, usize, usize, f64)> = Vec::new();
        for (k, a) in matrices.iter().enumerate() {
            all.extend(a.entries().map(|(i, j, v)| (j, i, k, v)));
        }
        all.sort_by_key(|t| (t.0, t.1, t.2));
        let mut pattern: Vec<Triplet<usize, usize, c64>> = Vec::new();
        let mut terms = vec![Vec::new(); matrices.len()];
        for (j, i, k, v) in all {
            if !matches!(pattern.last(), Some(t) if t.row == i && t.col == j) {
                pattern.push(Triplet::new(i, j, c64::new(0.0, 0.0)));
            }
            terms[k].push((pattern.len() - 1, v));
        }
        let failed = |what: String| ModelError::numerics("complex sparse factorisation", what);
        // The triplets are sorted by column then row and unique: the matrix keeps their order,
        // so slot s is value s.
        let template = SparseColMat::<usize, c64>::try_new_from_triplets(n, n, &pattern)
            .map_err(|e| failed(format!("cannot build the {context}: {e:?}")))?;
        let symbolic = faer::sparse::linalg::solvers::SymbolicLu::try_new(template.symbolic())
            .map_err(|e| failed(format!("cannot order the {context}: {e:?}")))?;
        Ok(ComplexCombination {
            template,
            symbolic,
            terms,
            n,
        })
    }

    /// The LU factors of sum_k c_k A_k (`coefficients` in the order of the matrices).
    pub fn factor(
        &self,
        coefficients: &[c64],
        context: &str,
    ) -> Result<ComplexSparseLu, ModelError> {
        let mut a = self.template.clone();
        let values = a.val_mut();
        for (term, &c) in self.terms.iter().zip(coefficients) {
            for &(slot, v) in term {
                values[slot] += c * v;
            }
        }
        let lu = faer::sparse::linalg::solvers::Lu::try_new_with_symbolic(
            self.symbolic.clone(),
            a.as_ref(),
        )
        .map_err(|_| {
            ModelError::numerics(
                "complex sparse factorisation",
                format!("the {context} is singular"),
            )
        })?;
        Ok(ComplexSparseLu { lu, n: self.n })
    }
}

/// The sparse LU factors of a complex square matrix (see [`ComplexCombination`]).
pub struct ComplexSparseLu {
    lu: faer::sparse::linalg::solvers::Lu<usize, c64>,
    n: usize,
}

impl ComplexSparseLu {
    /// Overwrites `b` with A^-1 b; false if the result is not finite (an exactly singular
    /// pivot), `b` then holds no solution.
    pub fn solve_in_place(&self, b: &mut [c64]) -> bool {
        use faer::linalg::solvers::SolveCore;
        let mut m = faer::MatMut::from_column_major_slice_mut(b, self.n, 1);
        self.lu.solve_in_place_with_conj(faer::Conj::No, m.as_mut());
        b.iter().all(|v| v.re.is_finite() && v.im.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triplets_sum_and_lu_solves() {
        let a = SparseMatrix::from_triplets(
            3,
            3,
            vec![
                (0, 0, 2.0),
                (1, 1, 3.0),
                (2, 2, 4.0),
                (0, 1, 1.0),
                (0, 1, 0.5),
                (2, 0, -1.0),
            ],
        )
        .unwrap();
        let d = a.to_dense();
        assert_eq!(d[(0, 1)], 1.5);
        let lu = SparseLu::new(&a, "test matrix").unwrap();
        let mut b = a.mul_vec(&[1.0, -2.0, 3.0]);
        lu.solve_in_place(&mut b);
        for (x, e) in b.iter().zip([1.0, -2.0, 3.0]) {
            assert!((x - e).abs() < 1e-14);
        }
        let s = SparseMatrix::from_triplets(
            2,
            2,
            vec![(0, 0, 1.0), (0, 1, 1.0), (1, 0, 1.0), (1, 1, 1.0)],
        )
        .unwrap();
        assert!(SparseLu::new(&s, "singular matrix").is_err());
    }

    #[test]
    fn complex_combination_lu_solves() {
        // (2 + i) A + (-1 + 0.5 i) B against the same combination formed by hand.
        let a =
            SparseMatrix::from_triplets(2, 2, vec![(0, 0, 2.0), (1, 0, 1.0), (1, 1, 3.0)]).unwrap();
        let b = SparseMatrix::from_triplets(2, 2, vec![(0, 1, 4.0), (1, 1, -1.0)]).unwrap();
        let (ca, cb) = (c64::new(2.0, 1.0), c64::new(-1.0, 0.5));
        let lu = ComplexCombination::new(&[&a, &b], "test matrix")
            .unwrap()
            .factor(&[ca, cb], "test matrix")
            .unwrap();
        let (da, db) = (a.to_dense(), b.to_dense());
        let x = [c64::new(1.0, -2.0), c64::new(0.5, 3.0)];
        let mut y: Vec<c64> = (0..2)
            .map(|i| {
                (0..2)
                    .map(|j| (ca * da[(i, j)] + cb * db[(i, j)]) * x[j])
                    .sum()
            })
            .collect();
        assert!(lu.solve_in_place(&mut y));
        for (v, e) in y.iter().zip(x) {
            assert!((v - e).norm() < 1e-14, "{v} vs {e}");
        }
    }
}
