//! Complex banded LU factorisation with partial (row) pivoting, for the dynamic-stiffness
//! systems of the harmonic-balance sweep:
//!
//! ```text
//!   D x = b,   D = K + iH + i w (C + Omega G) - w^2 M          (complex, n x n)
//!   P D = L U  (one row interchange per column)
//! ```
//!
//! `D` of a shaft block is banded: `D[i][j] = 0` when `i - j > kl` or `j - i > ku`
//! (6 dof per node, neighbouring nodes coupled, so `kl = ku = 11`).
//!
//! # Algorithm
//! Band Gaussian elimination with partial pivoting: Golub & Van Loan, *Matrix Computations*
//! (4th ed., 2013), §4.3 "Banded Systems" (band Gaussian elimination with pivoting), in the
//! column-oriented form of LAPACK `zgbtf2` (factor) and `zgbtrs` (solve), Anderson et al.,
//! *LAPACK Users' Guide*, 3rd ed., SIAM 1999. At step `j` the pivot is the largest of the
//! `kl + 1` candidates `D[j..=j+kl][j]`; its row is swapped with row `j` over the columns the
//! band can reach, the `kl` multipliers are formed and a rank-1 update is applied to the
//! `kl x (kl + ku)` block below and right of the pivot. The solve applies the interchanges and
//! `L` column by column (`L` is kept in elimination order, not permuted), then back-substitutes
//! with the banded `U`.
//!
//! Cost: factorisation `<= n kl (kl + ku)` complex multiply-adds, i.e. O(n kl (kl + ku))
//! instead of the dense `n^3 / 3`; each solve `n (2 kl + ku)` multiply-adds; storage
//! `n (2 kl + ku + 1)` complex numbers. The solve allocates nothing.
//!
//! # Storage layout (LAPACK band storage, column-major)
//! With `kv = kl + ku` and `ldab = 2 kl + ku + 1`, entry `(i, j)` lives at
//! `data[j * ldab + kv + i - j]`: column `j` of the band is contiguous, the diagonal is storage
//! row `kv`, the `ku` super-diagonals sit above it and the `kl` sub-diagonals below. Storage rows
//! `0..kl` are left empty for the fill-in of pivoting: a row swap at step `j` can bring a row
//! whose band reaches `ku + kl` columns to the right of `j`, so `U` has upper bandwidth
//! `kl + ku`. After factorisation, storage rows `0..=kv` hold `U` and rows `kv+1..=kv+kl` hold
//! the multipliers of `L` (unit diagonal not stored).
//!
//! # Why pivoting
//! Near a resonance `K - w^2 M` cancels on the diagonal, damping is light, and bearing
//! cross-coupling terms need not be symmetric, so `D` is neither Hermitian nor diagonally
//! dominant: a diagonal entry can be much smaller than the entries below it, or exactly zero.
//! Elimination without pivoting then divides by that small number and the growth of the
//! entries (hence the error) is unbounded. With partial pivoting the multipliers stay bounded
//! (`|l| <= sqrt 2` with the `|re| + |im|` pivot measure below), at the price of the `kl`
//! extra super-diagonals of fill-in.
//!
//! # Numerical choices
//! - Pivot measure `|re| + |im|` (LAPACK's `cabs1`): no square root, no overflow for finite
//!   entries, and within a factor `sqrt 2` of the modulus.
//! - Reciprocals of pivots by Smith's algorithm (scaling by the larger component), so a pivot
//!   near the under- or overflow threshold does not make `1 / |p|^2` overflow.
//! - The input is checked for non-finite entries, every pivot for zero / non-finite, and the
//!   finished factors and every solution for non-finite values: a failure is a typed error,
//!   never a silent NaN. A pivot that is tiny but non-zero is not an error; callers reject
//!   near-singular systems with [`BandedLu::pivot_ratio`].

use num_complex::Complex64;
use std::fmt;

const ZERO: Complex64 = Complex64 { re: 0.0, im: 0.0 };

/// What went wrong in building, factorising or solving a banded system, and where.
#[derive(Debug, Clone, PartialEq)]
pub enum BandedError {
    /// Entry `(row, col)` is outside the `n x n` matrix or outside its band.
    OutsideBand {
        /// Row index of the rejected entry.
        row: usize,
        /// Column index of the rejected entry.
        col: usize,
        /// Matrix order.
        n: usize,
        /// Number of sub-diagonals of the band.
        kl: usize,
        /// Number of super-diagonals of the band.
        ku: usize,
    },
    /// The matrix has order 0: there is nothing to factorise.
    EmptyMatrix,
    /// Input entry `(row, col)` is NaN or infinite.
    NonFiniteEntry {
        /// Row index of the entry.
        row: usize,
        /// Column index of the entry.
        col: usize,
    },
    /// Every pivot candidate of column `column` is exactly zero: the matrix is singular.
    Singular {
        /// Elimination step (0-based column) at which no non-zero pivot was found.
        column: usize,
    },
    /// The pivot of column `column` is NaN or infinite (overflow during elimination).
    NonFinitePivot {
        /// Elimination step (0-based column).
        column: usize,
    },
    /// The finished factors hold a NaN or infinite value in column `column` (overflow).
    NonFiniteFactor {
        /// Column of the band storage holding the non-finite value.
        column: usize,
    },
    /// A vector or right-hand-side block does not have the required length.
    DimensionMismatch {
        /// Required length.
        expected: usize,
        /// Length supplied.
        found: usize,
    },
    /// The solution has a NaN or infinite component at `index` (overflow, or a non-finite
    /// right-hand side).
    NonFiniteSolution {
        /// Index into the right-hand-side slice (column-major for several right-hand sides).
        index: usize,
    },
}

impl fmt::Display for BandedError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BandedError::OutsideBand {
                row,
                col,
                n,
                kl,
                ku,
            } => write!(
                f,
                "entry ({row}, {col}) is outside the band of a {n} x {n} matrix \
                 with {kl} sub- and {ku} super-diagonals"
            ),
            BandedError::EmptyMatrix => write!(f, "banded matrix has order 0"),
            BandedError::NonFiniteEntry { row, col } => {
                write!(f, "banded matrix entry ({row}, {col}) is not finite")
            }
            BandedError::Singular { column } => write!(
                f,
                "banded matrix is singular: no non-zero pivot in column {column}"
            ),
            BandedError::NonFinitePivot { column } => {
                write!(f, "banded LU: pivot of column {column} is not finite")
            }
            BandedError::NonFiniteFactor { column } => {
                write!(f, "banded LU: factor column {column} is not finite")
            }
            BandedError::DimensionMismatch { expected, found } => write!(
                f,
                "banded solve: vector length {found} does not match the required {expected}"
            ),
            BandedError::NonFiniteSolution { index } => {
                write!(f, "banded solve: solution component {index} is not finite")
            }
        }
    }
}

impl std::error::Error for BandedError {}

/// A complex `n x n` band matrix with `kl` sub-diagonals and `ku` super-diagonals, in LAPACK
/// band storage with room for the fill-in of a pivoted LU (see the module documentation).
///
/// Units are those of the system it holds (for a dynamic stiffness, N/m and N m/rad).
/// Bandwidths larger than `n - 1` are clamped to `n - 1` (they add nothing).
#[derive(Debug, Clone, PartialEq)]
pub struct BandedMatrix {
    n: usize,
    kl: usize,
    ku: usize,
    /// Column-major band storage, `n * (2 kl + ku + 1)` entries.
    data: Vec<Complex64>,
}

impl BandedMatrix {
    /// The zero `n x n` matrix with `kl` sub-diagonals and `ku` super-diagonals.
    pub fn zeros(n: usize, kl: usize, ku: usize) -> Self {
        let max_width = n.saturating_sub(1);
        let kl = kl.min(max_width);
        let ku = ku.min(max_width);
        let ldab = 2 * kl + ku + 1;
        BandedMatrix {
            n,
            kl,
            ku,
            data: vec![ZERO; n * ldab],
        }
    }

    /// Builds the band of a matrix from `f(i, j)`. `f` is called only for `(i, j)` inside the
    /// band (`i - j <= kl`, `j - i <= ku`); entries outside are zero and never asked for.
    pub fn from_dense_fn<F>(n: usize, kl: usize, ku: usize, mut f: F) -> Self
    where
        F: FnMut(usize, usize) -> Complex64,
    {
        let mut m = BandedMatrix::zeros(n, kl, ku);
        for j in 0..n {
            for i in j.saturating_sub(m.ku)..=(j + m.kl).min(n - 1) {
                let k = m.index(i, j);
                m.data[k] = f(i, j);
            }
        }
        m
    }

    /// Matrix order `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of sub-diagonals (after clamping to `n - 1`).
    pub fn kl(&self) -> usize {
        self.kl
    }

    /// Number of super-diagonals (after clamping to `n - 1`).
    pub fn ku(&self) -> usize {
        self.ku
    }

    /// True when `(i, j)` is inside the matrix and its band.
    pub fn in_band(&self, i: usize, j: usize) -> bool {
        i < self.n && j < self.n && i <= j + self.kl && j <= i + self.ku
    }

    fn ldab(&self) -> usize {
        2 * self.kl + self.ku + 1
    }

    /// Storage index of `(i, j)`; requires `in_band(i, j)`.
    fn index(&self, i: usize, j: usize) -> usize {
        j * self.ldab() + (self.kl + self.ku + i - j)
    }

    fn checked_index(&self, i: usize, j: usize) -> Result<usize, BandedError> {
        if self.in_band(i, j) {
            Ok(self.index(i, j))
        } else {
            Err(BandedError::OutsideBand {
                row: i,
                col: j,
                n: self.n,
                kl: self.kl,
                ku: self.ku,
            })
        }
    }

    /// Entry `(i, j)`; zero outside the band or outside the matrix.
    pub fn get(&self, i: usize, j: usize) -> Complex64 {
        if self.in_band(i, j) {
            self.data[self.index(i, j)]
        } else {
            ZERO
        }
    }

    /// Sets entry `(i, j)` to `v`; [`BandedError::OutsideBand`] if `(i, j)` is outside the band.
    pub fn set(&mut self, i: usize, j: usize, v: Complex64) -> Result<(), BandedError> {
        let k = self.checked_index(i, j)?;
        self.data[k] = v;
        Ok(())
    }

    /// Adds `v` to entry `(i, j)` (assembly scatter-add); [`BandedError::OutsideBand`] if
    /// `(i, j)` is outside the band.
    pub fn add(&mut self, i: usize, j: usize, v: Complex64) -> Result<(), BandedError> {
        let k = self.checked_index(i, j)?;
        self.data[k] += v;
        Ok(())
    }

    /// Position of entry `(i, j)` in [`BandedMatrix::storage_mut`], for assembling a matrix
    /// many times from the same sparsity (the sweep's dynamic stiffness at every speed and
    /// harmonic); [`BandedError::OutsideBand`] if `(i, j)` is outside the band.
    pub fn storage_index(&self, i: usize, j: usize) -> Result<usize, BandedError> {
        self.checked_index(i, j)
    }

    /// The band storage, written through the indices of [`BandedMatrix::storage_index`].
    /// Entries outside the band (the fill-in rows) are cleared by the factorisation, so
    /// writing only band entries is enough.
    pub fn storage_mut(&mut self) -> &mut [Complex64] {
        &mut self.data
    }

    /// Sets every entry to zero, keeping the storage (for re-assembly without allocation).
    pub fn fill_zero(&mut self) {
        self.data.fill(ZERO);
    }

    /// `y = A x`, both of length `n`.
    pub fn mul_vec(&self, x: &[Complex64], y: &mut [Complex64]) -> Result<(), BandedError> {
        for len in [x.len(), y.len()] {
            if len != self.n {
                return Err(BandedError::DimensionMismatch {
                    expected: self.n,
                    found: len,
                });
            }
        }
        y.fill(ZERO);
        for (j, &xj) in x.iter().enumerate() {
            let top = j.saturating_sub(self.ku);
            let bottom = (j + self.kl).min(self.n - 1);
            let start = self.index(top, j);
            let column = &self.data[start..=start + (bottom - top)];
            for (yi, aij) in y[top..=bottom].iter_mut().zip(column) {
                *yi += aij * xj;
            }
        }
        Ok(())
    }
}

/// `|re| + |im|`: LAPACK's `cabs1`, the pivot measure.
fn cabs1(z: Complex64) -> f64 {
    z.re.abs() + z.im.abs()
}

/// `1 / z` by Smith's algorithm (no overflow of `|z|^2`); `z` must be non-zero.
fn recip(z: Complex64) -> Complex64 {
    if z.re.abs() >= z.im.abs() {
        let r = z.im / z.re;
        let d = z.re + z.im * r;
        Complex64::new(1.0 / d, -r / d)
    } else {
        let r = z.re / z.im;
        let d = z.re * r + z.im;
        Complex64::new(r / d, -1.0 / d)
    }
}

/// LU factors `P A = L U` of a [`BandedMatrix`], with partial pivoting (LAPACK `zgbtrf` form).
#[derive(Debug, Clone)]
pub struct BandedLu {
    n: usize,
    kl: usize,
    ku: usize,
    /// `U` in storage rows `0..=kl+ku`, multipliers of `L` in rows `kl+ku+1..`.
    data: Vec<Complex64>,
    /// At step `j` row `j` was interchanged with row `pivots[j]` (`>= j`).
    pivots: Vec<usize>,
    /// `1 / u_jj`, so the solve multiplies instead of dividing.
    inv_diag: Vec<Complex64>,
    /// `min |u_jj|` and `max |u_jj|`.
    pivot_min: f64,
    pivot_max: f64,
}

impl BandedLu {
    /// Factorises `matrix` (its storage is reused for the factors).
    ///
    /// Errors: [`BandedError::EmptyMatrix`] for `n = 0`, [`BandedError::NonFiniteEntry`] for a
    /// NaN / infinite input entry, [`BandedError::Singular`] when a column has no non-zero pivot
    /// candidate, [`BandedError::NonFinitePivot`] / [`BandedError::NonFiniteFactor`] on overflow.
    pub fn factor(matrix: BandedMatrix) -> Result<Self, BandedError> {
        Self::factor_reusing(matrix, Vec::new(), Vec::new())
    }

    /// [`BandedLu::factor`] keeping its pivot rows and reciprocal pivots in `pivots` and
    /// `inv_diag` (resized to `n`; their content is overwritten): with the buffers of
    /// [`BandedLu::into_buffers`], a factorisation per harmonic allocates nothing. The same
    /// factors and errors as [`BandedLu::factor`].
    pub fn factor_reusing(
        matrix: BandedMatrix,
        pivots: Vec<usize>,
        inv_diag: Vec<Complex64>,
    ) -> Result<Self, BandedError> {
        // The condensation's small groups (a shaft's torsional chain is tridiagonal, a rigid
        // body's dof stand alone) are factorised at every speed and harmonic, where the loop
        // bounds of a run-time bandwidth cost more than the arithmetic: with the bandwidths
        // as constants the compiler unrolls the same operations, in the same order.
        match (matrix.kl, matrix.ku) {
            (0, 0) => factor_band(matrix, 0, 0, pivots, inv_diag),
            (1, 1) => factor_band(matrix, 1, 1, pivots, inv_diag),
            (kl, ku) => factor_band(matrix, kl, ku, pivots, inv_diag),
        }
    }

    /// Matrix order `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// `min |u_jj| / max |u_jj|` over the diagonal of `U`: a cheap indicator of
    /// near-singularity (not a condition number; compare it with a threshold such as `1e-12`).
    pub fn pivot_ratio(&self) -> f64 {
        self.pivot_min / self.pivot_max
    }

    /// `(min |u_jj|, max |u_jj|)` over the diagonal of `U` (units of the matrix), for judging
    /// several independent blocks of one matrix together as [`BandedLu::pivot_ratio`] judges one.
    pub fn pivot_extremes(&self) -> (f64, f64) {
        (self.pivot_min, self.pivot_max)
    }

    /// Row interchanges: at elimination step `j`, row `j` was swapped with row `pivot_rows()[j]`.
    pub fn pivot_rows(&self) -> &[usize] {
        &self.pivots
    }

    /// Gives the storage back as a zeroed [`BandedMatrix`] of the same shape, for the next
    /// assembly without allocation.
    pub fn into_matrix(self) -> BandedMatrix {
        let BandedLu {
            n,
            kl,
            ku,
            mut data,
            ..
        } = self;
        data.fill(ZERO);
        BandedMatrix { n, kl, ku, data }
    }

    /// Gives the storage back as [`BandedLu::into_matrix`] does, with the pivot buffers for
    /// [`BandedLu::factor_reusing`].
    pub fn into_buffers(self) -> (BandedMatrix, Vec<usize>, Vec<Complex64>) {
        let BandedLu {
            n,
            kl,
            ku,
            mut data,
            pivots,
            inv_diag,
            ..
        } = self;
        data.fill(ZERO);
        (BandedMatrix { n, kl, ku, data }, pivots, inv_diag)
    }

    /// Solves `A x = b` in place (`b` of length `n` becomes `x`). Allocation-free.
    pub fn solve_in_place(&self, b: &mut [Complex64]) -> Result<(), BandedError> {
        self.solve_many_in_place(b, 1)
    }

    /// Solves `A X = B` in place for `nrhs` right-hand sides stored column-major in `b`
    /// (`b.len() == n * nrhs`, column `k` at `b[k n..(k+1) n]`). Allocation-free.
    pub fn solve_many_in_place(&self, b: &mut [Complex64], nrhs: usize) -> Result<(), BandedError> {
        let expected = self.n.saturating_mul(nrhs);
        if b.len() != expected {
            return Err(BandedError::DimensionMismatch {
                expected,
                found: b.len(),
            });
        }
        for column in b.chunks_exact_mut(self.n) {
            self.solve_column(column);
        }
        match b.iter().position(|z| !z.is_finite()) {
            Some(index) => Err(BandedError::NonFiniteSolution { index }),
            None => Ok(()),
        }
    }

    /// `zgbtrs` (no transpose) for one right-hand side of length `n`, specialised for the
    /// small bandwidths as [`BandedLu::factor_reusing`] is.
    fn solve_column(&self, b: &mut [Complex64]) {
        match (self.kl, self.ku) {
            (0, 0) => solve_band(self, b, 0, 0),
            (1, 1) => solve_band(self, b, 1, 1),
            (kl, ku) => solve_band(self, b, kl, ku),
        }
    }
}

/// The factorisation of [`BandedLu::factor_reusing`] for a matrix with `kl` sub- and `ku`
/// super-diagonals (`matrix`'s own); inlined into each call so that constant bandwidths
/// specialise it.
#[inline(always)]
fn factor_band(
    matrix: BandedMatrix,
    kl: usize,
    ku: usize,
    mut pivots: Vec<usize>,
    mut inv_diag: Vec<Complex64>,
) -> Result<BandedLu, BandedError> {
    let BandedMatrix { n, mut data, .. } = matrix;
    if n == 0 {
        return Err(BandedError::EmptyMatrix);
    }
    let kv = kl + ku;
    let ldab = 2 * kl + ku + 1;

    for j in 0..n {
        // The fill-in rows must start at zero; `BandedMatrix` never writes them, this
        // only makes the factorisation independent of that invariant.
        data[j * ldab..j * ldab + kl].fill(ZERO);
    }
    // One pass without early exit (it vectorises) over the whole storage; only if it finds
    // something is the band searched for the first non-finite entry (an entry outside the
    // band is no error, as before).
    if !all_finite(&data) {
        for j in 0..n {
            for i in j.saturating_sub(ku)..=(j + kl).min(n - 1) {
                if !data[j * ldab + kv + i - j].is_finite() {
                    return Err(BandedError::NonFiniteEntry { row: i, col: j });
                }
            }
        }
    }

    // Every entry is written at its elimination step before it is read.
    pivots.clear();
    pivots.resize(n, 0);
    inv_diag.clear();
    inv_diag.resize(n, ZERO);
    // Last column reached by the row interchanges so far (the `JU` of zgbtf2).
    let mut ju = 0;
    for j in 0..n {
        let km = kl.min(n - 1 - j);
        let diag = j * ldab + kv;

        let mut p = 0;
        let mut best = cabs1(data[diag]);
        for r in 1..=km {
            let candidate = cabs1(data[diag + r]);
            if candidate > best {
                best = candidate;
                p = r;
            }
        }
        pivots[j] = j + p;
        let pivot = data[diag + p];
        if !pivot.is_finite() {
            return Err(BandedError::NonFinitePivot { column: j });
        }
        if pivot == ZERO {
            return Err(BandedError::Singular { column: j });
        }

        // The pivot row's band reaches column j + ku + p.
        ju = ju.max((j + ku + p).min(n - 1));
        if p != 0 {
            for c in j..=ju {
                // Storage index of entry (j, c); c - j <= kl + ku.
                let row_j = c * ldab + kv - (c - j);
                data.swap(row_j, row_j + p);
            }
        }

        let inv_pivot = recip(pivot);
        if !inv_pivot.is_finite() {
            // A subnormal pivot whose reciprocal overflows.
            return Err(BandedError::NonFinitePivot { column: j });
        }
        inv_diag[j] = inv_pivot;
        if km > 0 {
            for l in &mut data[diag + 1..=diag + km] {
                *l *= inv_pivot;
            }
            // Rank-1 update of rows j+1..=j+km, columns j+1..=ju.
            let (left, right) = data.split_at_mut((j + 1) * ldab);
            let multipliers = &left[diag + 1..=diag + km];
            for c in j + 1..=ju {
                // Storage index (within `right`) of entry (j, c); c - j <= kl + ku.
                let row_j = (c - j - 1) * ldab + kv - (c - j);
                let u_jc = right[row_j];
                if u_jc != ZERO {
                    for (a, l) in right[row_j + 1..=row_j + km].iter_mut().zip(multipliers) {
                        *a -= l * u_jc;
                    }
                }
            }
        }
    }

    if !all_finite(&data) {
        if let Some(k) = data.iter().position(|z| !z.is_finite()) {
            return Err(BandedError::NonFiniteFactor { column: k / ldab });
        }
    }
    // The extremes of |u_jj| from the squared moduli, one square root each at the end: a
    // `hypot` per pivot was a tenth of a short chain's factorisation (issue 11). Where a
    // square over- or underflows, `hypot` decides, pivot by pivot, as before.
    let (mut min_sq, mut max_sq) = (f64::INFINITY, 0.0_f64);
    let mut squares_exact = true;
    for j in 0..n {
        let z = data[j * ldab + kv];
        let sq = z.norm_sqr();
        squares_exact &= sq.is_finite() & (sq >= f64::MIN_POSITIVE || z == ZERO);
        min_sq = min_sq.min(sq);
        max_sq = max_sq.max(sq);
    }
    let (mut min_abs, mut max_abs) = (min_sq.sqrt(), max_sq.sqrt());
    if !squares_exact {
        (min_abs, max_abs) = (f64::INFINITY, 0.0);
        for j in 0..n {
            let a = data[j * ldab + kv].norm();
            if !a.is_finite() {
                // |u_jj| overflowed although its components are finite.
                return Err(BandedError::NonFiniteFactor { column: j });
            }
            min_abs = min_abs.min(a);
            max_abs = max_abs.max(a);
        }
    }

    Ok(BandedLu {
        n,
        kl,
        ku,
        data,
        pivots,
        inv_diag,
        pivot_min: min_abs,
        pivot_max: max_abs,
    })
}

/// The solve of [`BandedLu::solve_column`] with the factors' `kl` and `ku` as arguments;
/// inlined into each call so that constant bandwidths specialise it.
#[inline(always)]
fn solve_band(lu: &BandedLu, b: &mut [Complex64], kl: usize, ku: usize) {
    let n = lu.n;
    let kv = kl + ku;
    let ldab = 2 * kl + ku + 1;

    // L y = P b, interchanges applied in elimination order.
    if kl > 0 {
        for j in 0..n - 1 {
            let km = kl.min(n - 1 - j);
            let p = lu.pivots[j];
            if p != j {
                b.swap(p, j);
            }
            let bj = b[j];
            if bj != ZERO {
                let diag = j * ldab + kv;
                let multipliers = &lu.data[diag + 1..=diag + km];
                for (bi, l) in b[j + 1..=j + km].iter_mut().zip(multipliers) {
                    *bi -= l * bj;
                }
            }
        }
    }

    // U x = y, column-oriented back-substitution; U has upper bandwidth kl + ku.
    for j in (0..n).rev() {
        b[j] *= lu.inv_diag[j];
        let bj = b[j];
        if bj != ZERO && j > 0 {
            let top = j.saturating_sub(kv);
            let start = j * ldab + kv + top - j;
            let column = &lu.data[start..start + (j - top)];
            for (bi, u) in b[top..j].iter_mut().zip(column) {
                *bi -= u * bj;
            }
        }
    }
}

/// Whether every entry of `data` is finite, in one pass without early exit.
fn all_finite(data: &[Complex64]) -> bool {
    data.iter()
        .fold(true, |ok, z| ok & z.re.is_finite() & z.im.is_finite())
}
