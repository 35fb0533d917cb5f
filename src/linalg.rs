//! The dense linear algebra of gearsim: faer calls wrapped in one place (faer's API moves
//! between minor versions). Each wrapper checks what faer does not: finite results and
//! singular factors.
//!
//! - [`DenseLu`]: LU with partial pivoting of small row-major systems, factorised in place on
//!   its own buffers (allocation-free after construction): the Newton, homotopy and
//!   continuation systems of the harmonic balance (n = m (2H+1), 11..61 unknowns) and the
//!   m x m complex systems of the describing-function method and the mesh condensation;
//! - [`RealLu`]: LU of a faer matrix (mass and stiffness matrices of the model);
//! - [`least_squares`]: Householder QR least squares (the fits of a parameter study);
//! - [`symmetric_generalized_eigen`], [`complex_eigen`], [`real_eigen`]: modal and Floquet
//!   eigenproblems, Ritz values.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor as lu_factor, solve as lu_solve};
use faer::linalg::solvers::{DenseSolveCore, Solve, SolveLstsq};
use faer::perm::PermRef;
use faer::{c64, Col, Mat, MatMut, MatRef, Par, Side};

use crate::error::ModelError;

/// True if the pivots (the diagonal of a triangular factor, as moduli) show a regular matrix:
/// all finite and the smallest at least `n eps` times the largest, n the number of pivots.
/// Below that the factors carry no correct digit in some direction, which the callers treat
/// as a singular matrix (Newton falls back to Levenberg-Marquardt, continuation tries another
/// border, ...).
fn pivots_are_regular(pivots: impl Iterator<Item = f64>) -> bool {
    let (mut count, mut smallest, mut largest) = (0usize, f64::INFINITY, 0.0f64);
    for p in pivots {
        if !p.is_finite() {
            return false;
        }
        count += 1;
        smallest = smallest.min(p);
        largest = largest.max(p);
    }
    largest > 0.0 && smallest >= count as f64 * f64::EPSILON * largest
}

/// The two scalars of [`DenseLu`]: real (the Newton systems) and complex (the quasi-linear
/// systems of the describing-function method, the mesh condensation).
pub trait LuScalar: faer::traits::ComplexField + Copy {
    /// |x| (the modulus for complex numbers).
    fn modulus(self) -> f64;
    /// True if every value (both parts of each complex number) is finite: one pass without
    /// early exit over the exponent bits, which vectorises (the scan before every Newton
    /// factorisation took 7 instructions an entry with `iter().all`).
    fn all_finite(values: &[Self]) -> bool;
}

/// The exponent bits of an f64: all ones exactly for infinities and NaNs.
const EXPONENT_BITS: u64 = 0x7ff0_0000_0000_0000;

impl LuScalar for f64 {
    fn modulus(self) -> f64 {
        self.abs()
    }
    fn all_finite(values: &[Self]) -> bool {
        values
            .iter()
            .fold(0, |worst: u64, v| worst.max(v.to_bits() & EXPONENT_BITS))
            != EXPONENT_BITS
    }
}

impl LuScalar for c64 {
    fn modulus(self) -> f64 {
        self.norm()
    }
    fn all_finite(values: &[Self]) -> bool {
        values.iter().fold(0, |worst: u64, v| {
            worst
                .max(v.re.to_bits() & EXPONENT_BITS)
                .max(v.im.to_bits() & EXPONENT_BITS)
        }) != EXPONENT_BITS
    }
}

/// LU factorisation with partial pivoting of a dense n x n system, reused for many matrices of
/// one size: the matrix, the permutation and faer's scratch are allocated once by
/// [`DenseLu::new`], and [`DenseLu::factor`] / [`DenseLu::solve`] allocate nothing (they run
/// in Newton's inner loop; faer's matrix kernels allocate once per process on first use, when
/// they read the cache sizes).
///
/// Fill the matrix row-major through [`DenseLu::matrix_mut`], factorise, then solve any number
/// of right-hand sides. faer factorises the buffer read column-major, that is A^T = P^T L U
/// (partial pivoting of A^T), and solves A x = b as U^T L^T P x = b: column-major is faer's
/// fast layout (about 1.3x faster than a row-major view at n = 41), and either way the
/// factorisation is backward stable. Against a plain triple loop faer costs up to 0.3 us more
/// per factorisation at n <= 21 and saves a third to a half at n >= 41.
pub struct DenseLu<T: LuScalar> {
    n: usize,
    /// A row-major before [`DenseLu::factor`], faer's L and U of A^T (column-major) after.
    matrix: Vec<T>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    /// One column of the inverse, solved for in [`DenseLu::inverse_into`].
    column: Vec<T>,
    scratch: MemBuffer,
    factored: bool,
}

impl<T: LuScalar> DenseLu<T> {
    /// Buffers for n x n systems (the matrix zero).
    pub fn new(n: usize) -> Self {
        let par = Par::Seq;
        let scratch = StackReq::any_of(&[
            lu_factor::lu_in_place_scratch::<usize, T>(n, n, par, Default::default()),
            lu_solve::solve_transpose_in_place_scratch::<usize, T>(n, 1, par),
        ]);
        Self {
            n,
            matrix: vec![T::zero_impl(); n * n],
            perm: vec![0; n],
            perm_inv: vec![0; n],
            column: vec![T::zero_impl(); n],
            scratch: MemBuffer::new(scratch),
            factored: false,
        }
    }

    /// Order n of the systems.
    pub fn order(&self) -> usize {
        self.n
    }

    /// The matrix A, row-major (`a[i * n + j]` = A_ij), to be filled before
    /// [`DenseLu::factor`]. Its content is unspecified after a factorisation.
    pub fn matrix_mut(&mut self) -> &mut [T] {
        self.factored = false;
        &mut self.matrix
    }

    /// Exchanges the matrix buffer with `other` (row-major n x n, as [`DenseLu::matrix_mut`]
    /// holds it): A becomes `other`'s content without a copy, and `other` gets the old
    /// buffer, whose content is unspecified.
    ///
    /// # Panics
    /// If `other` does not hold n x n entries.
    pub fn swap_matrix(&mut self, other: &mut Vec<T>) {
        assert_eq!(other.len(), self.n * self.n, "matrix of order {}", self.n);
        self.factored = false;
        std::mem::swap(&mut self.matrix, other);
    }

    /// Factorises the matrix in place. Returns false, leaving nothing to solve with, if an
    /// entry is not finite or the matrix is singular or nearly so: the smallest |pivot| is
    /// below n eps times the largest.
    pub fn factor(&mut self) -> bool {
        let n = self.n;
        self.factored = n > 0
            && self.factor_unchecked().is_some()
            && pivots_are_regular((0..n).map(|i| self.matrix[i * n + i].modulus()));
        self.factored
    }

    /// faer's factorisation in place, without the pivot check; returns the number of row
    /// transpositions, or `None` (the matrix untouched) if an entry is not finite. U's diagonal
    /// is then at `matrix[i * n + i]`, the same place whichever way the buffer is read.
    fn factor_unchecked(&mut self) -> Option<usize> {
        let n = self.n;
        self.factored = false;
        if !T::all_finite(&self.matrix) {
            return None;
        }
        if n == 1 {
            // faer leaves a 1 x 1 matrix as it is (no row below the pivot, no update): only
            // its call overhead is saved, about 600 instructions, 13 460 times a Kubo sweep
            // (the one mesh's coupled receptance at every harmonic).
            self.perm[0] = 0;
            self.perm_inv[0] = 0;
            return Some(0);
        }
        let (info, _) = lu_factor::lu_in_place(
            MatMut::from_column_major_slice_mut(&mut self.matrix, n, n),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.scratch),
            Default::default(),
        );
        Some(info.transposition_count)
    }

    /// Solves A x = b in place in `b` (length n) with the factors of the last successful
    /// [`DenseLu::factor`].
    ///
    /// # Panics
    /// If the last factorisation failed or the matrix was changed since.
    pub fn solve(&mut self, b: &mut [T]) {
        let n = self.n;
        assert!(self.factored, "DenseLu::solve without a successful factor");
        assert_eq!(b.len(), n, "DenseLu::solve: right-hand side length");
        if n == 1 {
            // What faer's transposed solve does for n = 1 (its lower-triangular base case:
            // x times the pivot's reciprocal; nothing to permute): the same bits. `x * inv` as
            // faer writes it, not `*=`, whose complex form is another expression.
            #[allow(clippy::assign_op_pattern)]
            {
                b[0] = b[0] * T::recip_impl(&self.matrix[0]);
            }
            return;
        }
        let factors = MatRef::from_column_major_slice(&self.matrix, n, n);
        lu_solve::solve_transpose_in_place(
            factors,
            factors,
            PermRef::new_checked(&self.perm, &self.perm_inv, n),
            MatMut::from_column_major_slice_mut(b, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
    }

    /// A^-1 row-major, by n solves (allocates: for small matrices off the hot path).
    ///
    /// # Panics
    /// As [`DenseLu::solve`].
    pub fn inverse(&mut self) -> Vec<T> {
        let mut inverse = vec![T::zero_impl(); self.n * self.n];
        self.inverse_into(&mut inverse);
        inverse
    }

    /// A^-1 row-major into `inverse` (length n^2), by n solves, without allocating: the same
    /// numbers as [`DenseLu::inverse`].
    ///
    /// # Panics
    /// As [`DenseLu::solve`], or if `inverse` is not of length n^2.
    pub fn inverse_into(&mut self, inverse: &mut [T]) {
        let n = self.n;
        assert_eq!(inverse.len(), n * n, "DenseLu::inverse_into: output length");
        let mut column = std::mem::take(&mut self.column);
        for j in 0..n {
            column.iter_mut().for_each(|v| *v = T::zero_impl());
            column[j] = T::one_impl();
            self.solve(&mut column);
            for i in 0..n {
                inverse[i * n + j] = column[i];
            }
        }
        self.column = column;
    }
}

impl DenseLu<f64> {
    /// Factorises the matrix in place and returns sign(det A) and ln |det A|, without the
    /// pivot check of [`DenseLu::factor`]: the determinant is wanted right up to a singular
    /// matrix (a sign change of det locates a bifurcation). An exactly singular matrix gives
    /// (0, -inf); `None` if an entry is not finite. Nothing is left to solve with.
    pub fn sign_and_ln_abs_determinant(&mut self) -> Option<(f64, f64)> {
        let n = self.n;
        let transpositions = self.factor_unchecked()?;
        let pivots = (0..n).map(|i| self.matrix[i * n + i]);
        // After an exactly zero pivot faer's later pivots are not finite; det A = 0 anyway.
        if pivots.clone().any(|p| p == 0.0) {
            return Some((0.0, f64::NEG_INFINITY));
        }
        let mut sign = if transpositions % 2 == 0 { 1.0 } else { -1.0 };
        let mut ln_abs = 0.0;
        for p in pivots {
            if !p.is_finite() {
                return None;
            }
            sign *= p.signum();
            ln_abs += p.abs().ln();
        }
        Some((sign, ln_abs))
    }
}

impl<T: LuScalar> Default for DenseLu<T> {
    /// The 0 x 0 system: allocates nothing (a placeholder while buffers are lent out).
    fn default() -> Self {
        Self::new(0)
    }
}

impl<T: LuScalar> std::fmt::Debug for DenseLu<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseLu")
            .field("n", &self.n)
            .field("factored", &self.factored)
            .finish_non_exhaustive()
    }
}

/// Least squares solution x of A x ~ b for the row-major `rows` x `cols` matrix `a`
/// (rows >= cols) by Householder QR, or `None` if A is rank deficient (a pivot of R below
/// cols eps times the largest, after scaling the columns to unit length so that the test does
/// not depend on the units of the columns) or a result is not finite.
pub fn least_squares(a: &[f64], rows: usize, cols: usize, b: &[f64]) -> Option<Vec<f64>> {
    assert_eq!(a.len(), rows * cols, "least_squares: matrix size");
    assert_eq!(b.len(), rows, "least_squares: right-hand side length");
    if rows < cols || cols == 0 {
        return None;
    }
    let column_norm: Vec<f64> = (0..cols)
        .map(|j| {
            (0..rows)
                .map(|i| a[i * cols + j].powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    if !column_norm.iter().all(|s| s.is_finite() && *s > 0.0) || !b.iter().all(|v| v.is_finite()) {
        return None;
    }
    let scaled = Mat::from_fn(rows, cols, |i, j| a[i * cols + j] / column_norm[j]);
    let qr = scaled.qr();
    let r = qr.thin_R();
    if !pivots_are_regular((0..cols).map(|i| r[(i, i)].abs())) {
        return None;
    }
    let y = qr.solve_lstsq(Col::from_fn(rows, |i| b[i]));
    let x: Vec<f64> = (0..cols).map(|j| y[j] / column_norm[j]).collect();
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Real symmetric generalised eigenproblem K phi = lambda M phi with M symmetric positive
/// definite. Returns eigenvalues ascending and mass-normalised eigenvectors (phi^T M phi = I),
/// via the Cholesky factor M = L L^T and the standard problem L^-1 K L^-T.
pub fn symmetric_generalized_eigen(
    stiffness: &Mat<f64>,
    mass: &Mat<f64>,
) -> Result<(Vec<f64>, Mat<f64>), ModelError> {
    let n = mass.nrows();
    let llt = mass.llt(Side::Lower).map_err(|e| {
        ModelError::numerics(
            "modal analysis",
            format!("the mass matrix is not positive definite ({e:?}): every dof needs mass or rotary inertia"),
        )
    })?;
    let l = llt.L().to_owned();
    // A = L^-1 K L^-T, formed by two triangular solves.
    let mut a = stiffness.clone();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        a.as_mut(),
        faer::Par::Seq,
    );
    let mut at = a.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        at.as_mut(),
        faer::Par::Seq,
    );
    // Symmetrise against round-off. The eigen-solver is nalgebra's: faer 0.24's
    // self-adjoint solver returned inaccurate pairs on some 130-250 dof models with
    // degenerate x/y bending pairs (residuals as large as |K phi|); every pair is checked below.
    let sym = nalgebra::DMatrix::from_fn(n, n, |i, j| 0.5 * (at[(i, j)] + at[(j, i)]));
    let evd = nalgebra::SymmetricEigen::new(sym.clone());
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| evd.eigenvalues[a].total_cmp(&evd.eigenvalues[b]));
    let values: Vec<f64> = order.iter().map(|&i| evd.eigenvalues[i]).collect();
    let scale = values
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    for (k, &i) in order.iter().enumerate() {
        let y = evd.eigenvectors.column(i);
        let residual = (&sym * y - y * values[k]).norm();
        if !(residual <= 1e-9 * scale) {
            return Err(ModelError::numerics(
                "modal analysis",
                format!("eigenpair {k} has residual {residual:.3e} against the scale {scale:.3e}"),
            ));
        }
    }
    let mut vectors = Mat::from_fn(n, n, |r, c| evd.eigenvectors[(r, order[c])]);
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        vectors.as_mut(),
        faer::Par::Seq,
    );
    if values.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::numerics(
            "modal analysis",
            "non-finite eigenvalue",
        ));
    }
    Ok((values, vectors))
}

/// Eigenvalues and right eigenvectors of a general complex matrix.
pub fn complex_eigen(a: &Mat<c64>) -> Result<(Vec<c64>, Mat<c64>), ModelError> {
    let evd = a
        .eigen()
        .map_err(|e| ModelError::numerics("complex eigenvalues", format!("{e:?}")))?;
    checked_eigenpairs("complex eigenvalues", evd.S().column_vector(), evd.U())
}

/// Eigenvalues and right eigenvectors of a general real matrix (complex, in conjugate
/// pairs): the Ritz values of the Krylov solver, cheaper than [`complex_eigen`] on a copy.
pub fn real_eigen(a: &Mat<f64>) -> Result<(Vec<c64>, Mat<c64>), ModelError> {
    let evd = a
        .eigen()
        .map_err(|e| ModelError::numerics("real eigenvalues", format!("{e:?}")))?;
    checked_eigenpairs("real eigenvalues", evd.S().column_vector(), evd.U())
}

/// The eigenvalues as a vector and the eigenvectors owned, or an error if any eigenvalue is
/// not finite.
fn checked_eigenpairs(
    what: &str,
    s: faer::ColRef<'_, c64>,
    u: faer::MatRef<'_, c64>,
) -> Result<(Vec<c64>, Mat<c64>), ModelError> {
    let values: Vec<c64> = (0..s.nrows()).map(|i| s[i]).collect();
    if values
        .iter()
        .any(|v| !(v.re.is_finite() && v.im.is_finite()))
    {
        return Err(ModelError::numerics(what, "non-finite eigenvalue"));
    }
    Ok((values, u.to_owned()))
}

/// An LU factorisation of a square real matrix that refuses singular matrices.
pub struct RealLu {
    lu: faer::linalg::solvers::PartialPivLu<f64>,
}

impl RealLu {
    /// Factor `a`; `context` names the matrix in the error.
    pub fn new(a: &Mat<f64>, context: &str) -> Result<Self, ModelError> {
        let lu = a.partial_piv_lu();
        let u = lu.U();
        let n = a.nrows();
        let mut max = 0.0f64;
        let mut min = f64::INFINITY;
        for i in 0..n {
            let d = u[(i, i)].abs();
            max = max.max(d);
            min = min.min(d);
        }
        if !(min.is_finite() && max.is_finite()) || min <= 1e-14 * max || max == 0.0 {
            return Err(ModelError::numerics(
                context,
                format!(
                    "the matrix is singular or nearly so (pivot ratio {:.3e})",
                    min / max
                ),
            ));
        }
        Ok(RealLu { lu })
    }

    /// Solve A X = B in place.
    pub fn solve_in_place(&self, b: &mut Mat<f64>) {
        self.lu.solve_in_place(b.as_mut());
    }

    /// The inverse (small matrices only).
    pub fn inverse(&self) -> Mat<f64> {
        self.lu.inverse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn product(a: &[f64], x: &[f64]) -> Vec<f64> {
        let n = x.len();
        (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum())
            .collect()
    }

    #[test]
    fn real_lu_solves_a_pivoting_system() {
        // First pivot is zero: partial pivoting must swap.
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0];
        let x = [1.0, -2.0, 0.5];
        let mut b = product(&a, &x);
        let mut lu = DenseLu::new(3);
        lu.matrix_mut().copy_from_slice(&a);
        assert!(lu.factor());
        lu.solve(&mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
        // The same buffers serve the next matrix: a non-symmetric one (catches a transpose).
        let a = [2.0, 1.0, 0.0, -1.0, 3.0, 1.0, 0.5, 0.0, 4.0];
        let mut b = product(&a, &x);
        lu.matrix_mut().copy_from_slice(&a);
        assert!(lu.factor());
        lu.solve(&mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn real_lu_reports_singular_matrices() {
        let mut lu = DenseLu::new(2);
        lu.matrix_mut().copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
        assert!(!lu.factor());
        // Singular to round-off: the second pivot is zero or ~1e-16 of the first.
        lu.matrix_mut().copy_from_slice(&[1.0, 1.0 / 3.0, 3.0, 1.0]);
        assert!(!lu.factor());
        // Badly scaled but regular (pivot ratio 1e-12) is accepted.
        lu.matrix_mut().copy_from_slice(&[1.0, 0.0, 0.0, 1e-12]);
        assert!(lu.factor());
        for bad in [f64::NAN, f64::INFINITY] {
            lu.matrix_mut().copy_from_slice(&[1.0, 0.0, 0.0, bad]);
            assert!(!lu.factor());
        }
        lu.matrix_mut().fill(0.0);
        assert!(!lu.factor());
    }

    /// faer's own factorisation and transposed solve of a 1 x 1 system, as `DenseLu` called
    /// them before its n = 1 shortcut.
    fn faer_one_by_one<T: LuScalar>(a: T, b: T) -> T {
        let mut matrix = vec![a];
        let (mut perm, mut perm_inv) = (vec![0usize], vec![0usize]);
        let par = Par::Seq;
        let mut scratch = MemBuffer::new(StackReq::any_of(&[
            lu_factor::lu_in_place_scratch::<usize, T>(1, 1, par, Default::default()),
            lu_solve::solve_transpose_in_place_scratch::<usize, T>(1, 1, par),
        ]));
        lu_factor::lu_in_place(
            MatMut::from_column_major_slice_mut(&mut matrix, 1, 1),
            &mut perm,
            &mut perm_inv,
            par,
            MemStack::new(&mut scratch),
            Default::default(),
        );
        let mut x = vec![b];
        let factors = MatRef::from_column_major_slice(&matrix, 1, 1);
        lu_solve::solve_transpose_in_place(
            factors,
            factors,
            PermRef::new_checked(&perm, &perm_inv, 1),
            MatMut::from_column_major_slice_mut(&mut x, 1, 1),
            par,
            MemStack::new(&mut scratch),
        );
        x[0]
    }

    /// The n = 1 shortcut gives faer's numbers bit for bit (solutions and inverses, real and
    /// complex, over every exponent range and signs, including signed zeros in b).
    #[test]
    fn one_by_one_shortcut_matches_faer_bit_for_bit() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let value = |next: &mut dyn FnMut() -> u64| {
            let bits = next();
            let mantissa = (bits >> 12) as f64 / (1u64 << 52) as f64 + 1.0;
            let exponent = ((bits >> 2) % 80) as i32 - 40;
            let sign = if bits & 1 == 1 { -1.0 } else { 1.0 };
            match bits % 97 {
                0 => 0.0,
                1 => -0.0,
                _ => sign * mantissa * 10f64.powi(exponent),
            }
        };
        let mut lu_real = DenseLu::<f64>::new(1);
        let mut lu_complex = DenseLu::<c64>::new(1);
        for _ in 0..200_000 {
            let (a, b) = (value(&mut next), value(&mut next));
            lu_real.matrix_mut()[0] = a;
            if lu_real.factor() {
                let mut x = [b];
                lu_real.solve(&mut x);
                assert_eq!(x[0].to_bits(), faer_one_by_one(a, b).to_bits(), "{a} {b}");
                assert_eq!(
                    lu_real.inverse()[0].to_bits(),
                    faer_one_by_one(a, 1.0).to_bits()
                );
            }
            let a = c64::new(value(&mut next), value(&mut next));
            let b = c64::new(value(&mut next), value(&mut next));
            lu_complex.matrix_mut()[0] = a;
            if lu_complex.factor() {
                let bits = |z: c64| (z.re.to_bits(), z.im.to_bits());
                let mut x = [b];
                lu_complex.solve(&mut x);
                assert_eq!(bits(x[0]), bits(faer_one_by_one(a, b)), "{a} {b}");
                let mut inverse = [c64::new(0.0, 0.0)];
                lu_complex.inverse_into(&mut inverse);
                let one = c64::new(1.0, 0.0);
                assert_eq!(bits(inverse[0]), bits(faer_one_by_one(a, one)), "{a}");
            }
        }
    }

    /// The bit scan's verdict is `iter().all(is_finite)`'s, wherever the non-finite entry is.
    #[test]
    fn all_finite_finds_every_non_finite_entry() {
        let specials = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -f64::NAN];
        let finite = [
            0.0,
            -0.0,
            1.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            -f64::MAX,
        ];
        for n in [0, 1, 2, 7, 31, 82] {
            let base: Vec<f64> = (0..n).map(|i| finite[i % finite.len()]).collect();
            assert!(f64::all_finite(&base));
            let complex: Vec<c64> = base.iter().map(|&v| c64::new(v, -v)).collect();
            assert!(c64::all_finite(&complex));
            for i in 0..n {
                for &bad in &specials {
                    let mut v = base.clone();
                    v[i] = bad;
                    assert!(!f64::all_finite(&v), "{n} {i} {bad}");
                    let mut z = complex.clone();
                    z[i].re = bad;
                    assert!(!c64::all_finite(&z));
                    let mut z = complex.clone();
                    z[i].im = bad;
                    assert!(!c64::all_finite(&z));
                }
            }
        }
    }

    #[test]
    #[should_panic(expected = "without a successful factor")]
    fn solve_after_a_failed_factor_panics() {
        let mut lu = DenseLu::new(2);
        lu.matrix_mut().copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
        let _ = lu.factor();
        lu.solve(&mut [1.0, 1.0]);
    }

    #[test]
    fn complex_lu_solves_a_system_and_inverts() {
        let c = c64::new;
        let a = [c(0.0, 1.0), c(2.0, 0.0), c(1.0, -1.0), c(0.5, 0.0)];
        let x = [c(1.0, 2.0), c(-0.5, 0.25)];
        let mut b = [a[0] * x[0] + a[1] * x[1], a[2] * x[0] + a[3] * x[1]];
        let mut lu = DenseLu::new(2);
        lu.matrix_mut().copy_from_slice(&a);
        assert!(lu.factor());
        lu.solve(&mut b);
        assert!((b[0] - x[0]).norm() < 1e-14 && (b[1] - x[1]).norm() < 1e-14);
        let inv = lu.inverse();
        for i in 0..2 {
            for j in 0..2 {
                let e: c64 = (0..2).map(|k| a[i * 2 + k] * inv[k * 2 + j]).sum();
                let delta = if i == j { 1.0 } else { 0.0 };
                assert!((e - c(delta, 0.0)).norm() < 1e-14, "(A A^-1)_{i}{j} = {e}");
            }
        }
    }

    #[test]
    fn determinant_sign_and_magnitude() {
        // det = 1 * 2 - 4 * 3 = -10.
        let mut lu = DenseLu::new(2);
        lu.matrix_mut().copy_from_slice(&[1.0, 4.0, 3.0, 2.0]);
        let (sign, ln_abs) = lu.sign_and_ln_abs_determinant().unwrap();
        assert_eq!(sign, -1.0);
        // A positive determinant, with the pivots of both signs: det = (-1)(-2) = 2.
        lu.matrix_mut().copy_from_slice(&[-1.0, 0.0, 0.0, -2.0]);
        let (sign, ln_abs_2) = lu.sign_and_ln_abs_determinant().unwrap();
        assert_eq!(sign, 1.0);
        assert!((ln_abs_2 - 2.0f64.ln()).abs() < 1e-15);
        assert!((ln_abs - 10.0f64.ln()).abs() < 1e-14);
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]; // det = -2 - 3 = -5
        let mut lu = DenseLu::new(3);
        lu.matrix_mut().copy_from_slice(&a);
        let (sign, ln_abs) = lu.sign_and_ln_abs_determinant().unwrap();
        assert_eq!(sign, -1.0);
        assert!((ln_abs - 5.0f64.ln()).abs() < 1e-14);
        lu.matrix_mut()
            .copy_from_slice(&[1.0, 2.0, 0.0, 2.0, 4.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(lu.sign_and_ln_abs_determinant().unwrap().0, 0.0);
    }

    #[test]
    fn least_squares_fits_a_line_and_refuses_a_rank_deficient_matrix() {
        // w = 1 + 2 u + e with residuals e orthogonal to (1, u): the fit is exact 1 + 2 u.
        let u = [0.0, 1.0, 2.0, 3.0];
        let e = [0.1, -0.1, -0.1, 0.1];
        let a: Vec<f64> = u.iter().flat_map(|&x| [1.0, x]).collect();
        let w: Vec<f64> = u.iter().zip(e).map(|(x, e)| 1.0 + 2.0 * x + e).collect();
        let x = least_squares(&a, 4, 2, &w).unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-14 && (x[1] - 2.0).abs() < 1e-14,
            "{x:?}"
        );
        // Units of the columns do not matter (u in the thousands).
        let a: Vec<f64> = u.iter().flat_map(|&x| [1.0, 1e3 * x]).collect();
        let x = least_squares(&a, 4, 2, &w).unwrap();
        assert!((x[1] - 2e-3).abs() < 1e-16, "{x:?}");
        // All u equal: the slope is not determined.
        let a = [1.0, 2.0, 1.0, 2.0, 1.0, 2.0];
        assert!(least_squares(&a, 3, 2, &[1.0, 2.0, 3.0]).is_none());
    }
}
