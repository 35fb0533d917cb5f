//! Banded LU (`gearsim::banded`) against a dense Gaussian elimination with partial pivoting
//! written here, on random complex band matrices, matrices that need pivoting, singular and
//! degenerate cases. Run with `--nocapture` to see the measured speed-up over the dense LU.

// The dense reference is written with index loops so it reads like the textbook algorithm.
#![allow(clippy::needless_range_loop)]

use gearsim::banded::{BandedError, BandedLu, BandedMatrix};
use num_complex::Complex64;
use std::time::Instant;

const ZERO: Complex64 = Complex64 { re: 0.0, im: 0.0 };

/// Normwise backward error bound asked of the solver. GEPP's backward error is of order
/// `n * growth * eps` (~2e-14 for n = 200 with modest growth); observed values are ~1e-16, so
/// 1e-12 leaves a wide margin yet catches any wrong index, sign or missed interchange (those
/// give residuals of order 1).
const RESIDUAL_TOL: f64 = 1e-12;

/// SplitMix64: a small, deterministic generator so the tests need no extra crate.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [-1, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn complex(&mut self) -> Complex64 {
        Complex64::new(self.uniform(), self.uniform())
    }
    fn vector(&mut self, n: usize) -> Vec<Complex64> {
        (0..n).map(|_| self.complex()).collect()
    }
}

/// Row-major dense copy of a band matrix.
fn to_dense(a: &BandedMatrix) -> Vec<Complex64> {
    let n = a.n();
    let mut d = vec![ZERO; n * n];
    for i in 0..n {
        for j in 0..n {
            d[i * n + j] = a.get(i, j);
        }
    }
    d
}

fn cabs1(z: Complex64) -> f64 {
    z.re.abs() + z.im.abs()
}

/// Dense LU with partial pivoting (Gaussian elimination, row-major, in place). Same pivot
/// measure `|re| + |im|` as the banded code, so both must choose the same pivot rows.
struct DenseLu {
    n: usize,
    lu: Vec<Complex64>,
    pivots: Vec<usize>,
}

impl DenseLu {
    /// `None` if a pivot is exactly zero.
    fn factor(mut a: Vec<Complex64>, n: usize) -> Option<Self> {
        let mut pivots = vec![0; n];
        for k in 0..n {
            let mut p = k;
            for i in k + 1..n {
                if cabs1(a[i * n + k]) > cabs1(a[p * n + k]) {
                    p = i;
                }
            }
            pivots[k] = p;
            if a[p * n + k] == ZERO {
                return None;
            }
            if p != k {
                for j in 0..n {
                    a.swap(k * n + j, p * n + j);
                }
            }
            // Textbook elimination of the whole trailing block, no skipping of zero
            // multipliers: the O(n^3 / 3) cost the banded code is compared against.
            let inv = 1.0 / a[k * n + k];
            for i in k + 1..n {
                let l = a[i * n + k] * inv;
                a[i * n + k] = l;
                for j in k + 1..n {
                    let u = a[k * n + j];
                    a[i * n + j] -= l * u;
                }
            }
        }
        Some(DenseLu { n, lu: a, pivots })
    }

    /// `||A^-1||_inf` from `n` solves with unit vectors (O(n^3), fine for test sizes).
    fn inverse_norm_inf(&self) -> f64 {
        let n = self.n;
        let mut row_sums = vec![0.0; n];
        let mut e = vec![ZERO; n];
        for k in 0..n {
            e.fill(ZERO);
            e[k] = Complex64::new(1.0, 0.0);
            self.solve(&mut e);
            for (s, z) in row_sums.iter_mut().zip(&e) {
                *s += z.norm();
            }
        }
        row_sums.into_iter().fold(0.0, f64::max)
    }

    fn solve(&self, b: &mut [Complex64]) {
        let n = self.n;
        for k in 0..n {
            b.swap(k, self.pivots[k]);
        }
        for i in 0..n {
            let mut s = b[i];
            for j in 0..i {
                s -= self.lu[i * n + j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..n {
                s -= self.lu[i * n + j] * b[j];
            }
            b[i] = s / self.lu[i * n + i];
        }
    }
}

fn norm_inf(v: &[Complex64]) -> f64 {
    v.iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// Infinity norm (max row sum of moduli) of a band matrix.
fn matrix_norm_inf(a: &BandedMatrix) -> f64 {
    (0..a.n())
        .map(|i| (0..a.n()).map(|j| a.get(i, j).norm()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `||A x - b|| / (||A|| ||x||)`, infinity norms.
fn relative_residual(a: &BandedMatrix, x: &[Complex64], b: &[Complex64]) -> f64 {
    let mut ax = vec![ZERO; a.n()];
    a.mul_vec(x, &mut ax).unwrap();
    let r: Vec<Complex64> = ax.iter().zip(b).map(|(p, q)| p - q).collect();
    norm_inf(&r) / (matrix_norm_inf(a) * norm_inf(x))
}

/// Entries uniform in the unit square of the complex plane.
fn random_band(rng: &mut Rng, n: usize, kl: usize, ku: usize) -> BandedMatrix {
    BandedMatrix::from_dense_fn(n, kl, ku, |_, _| rng.complex())
}

/// As [`random_band`] with `shift` added to the diagonal. Random *triangular* bands
/// (kl = 0 or ku = 0) have condition numbers growing exponentially with n (Viswanath &
/// Trefethen 1998; 1e27 seen at n = 200), which would make the solution comparison
/// meaningless; a shift of 2 keeps them well conditioned while |re| + |im| of an
/// off-diagonal entry (up to 2) can still beat the diagonal, so pivoting still happens.
fn random_band_shifted(rng: &mut Rng, n: usize, kl: usize, ku: usize, shift: f64) -> BandedMatrix {
    BandedMatrix::from_dense_fn(n, kl, ku, |i, j| {
        let z = rng.complex();
        if i == j {
            z + shift
        } else {
            z
        }
    })
}

/// Solves with both LUs; checks the residual, the pivot sequence and the agreement of the
/// two solutions. Returns the banded solution.
fn check_against_dense(a: &BandedMatrix, b: &[Complex64], label: &str) -> Vec<Complex64> {
    let n = a.n();
    let lu = BandedLu::factor(a.clone()).unwrap_or_else(|e| panic!("{label}: {e}"));
    let mut x = b.to_vec();
    lu.solve_in_place(&mut x).unwrap();

    let res = relative_residual(a, &x, b);
    assert!(res < RESIDUAL_TOL, "{label}: relative residual {res:e}");

    let dense = DenseLu::factor(to_dense(a), n).expect("dense LU of a non-singular matrix");
    // Same candidates, same measure, same update order: the interchanges must be identical.
    assert_eq!(lu.pivot_rows(), &dense.pivots[..], "{label}: pivot rows");
    let mut xd = b.to_vec();
    dense.solve(&mut xd);
    let diff: Vec<Complex64> = x.iter().zip(&xd).map(|(p, q)| p - q).collect();
    // Each solution has normwise backward error < RESIDUAL_TOL, so each is within
    // kappa * RESIDUAL_TOL (first order) of the exact one, and they are within twice that of
    // each other. Random triangular-like bands (kl = 0 or ku = 0) can have kappa ~1e10, so the
    // bound has to scale with kappa; for the well-conditioned cases it is tight.
    let kappa = matrix_norm_inf(a) * dense.inverse_norm_inf();
    let rel = norm_inf(&diff) / norm_inf(&xd);
    assert!(
        rel < 2.0 * kappa * RESIDUAL_TOL,
        "{label}: banded vs dense solution differ by {rel:e}, kappa = {kappa:e}"
    );
    x
}

#[test]
fn set_add_get_respect_the_band() {
    let mut a = BandedMatrix::zeros(10, 3, 7);
    assert_eq!((a.n(), a.kl(), a.ku()), (10, 3, 7));
    let v = Complex64::new(1.5, -2.0);
    a.set(5, 2, v).unwrap(); // i - j = kl
    a.set(2, 9, v).unwrap(); // j - i = ku
    a.add(5, 2, v).unwrap();
    assert_eq!(a.get(5, 2), 2.0 * v);
    assert_eq!(a.get(2, 9), v);
    assert_eq!(a.get(6, 2), ZERO, "outside the band reads as zero");
    assert_eq!(a.get(10, 10), ZERO, "outside the matrix reads as zero");

    let outside = a.set(6, 2, v);
    assert_eq!(
        outside,
        Err(BandedError::OutsideBand {
            row: 6,
            col: 2,
            n: 10,
            kl: 3,
            ku: 7
        })
    );
    assert!(a.add(0, 8, v).is_err(), "j - i = 8 > ku");
    assert!(a.set(10, 9, v).is_err(), "row out of range");
    assert!(a.set(3, 10, v).is_err(), "column out of range");
    assert!(!outside.unwrap_err().to_string().is_empty());

    a.fill_zero();
    assert_eq!(a.get(5, 2), ZERO);
}

#[test]
fn from_dense_fn_asks_only_for_band_entries() {
    let (n, kl, ku) = (20, 3, 7);
    let mut calls = 0;
    let a = BandedMatrix::from_dense_fn(n, kl, ku, |i, j| {
        assert!(i <= j + kl && j <= i + ku, "asked for ({i}, {j})");
        calls += 1;
        Complex64::new(i as f64, j as f64)
    });
    // Band entries: sum over diagonals d = -kl..=ku of (n - |d|).
    let expected: usize =
        (1..=kl).map(|d| n - d).sum::<usize>() + n + (1..=ku).map(|d| n - d).sum::<usize>();
    assert_eq!(calls, expected);
    assert_eq!(a.get(7, 4), Complex64::new(7.0, 4.0));
    assert_eq!(a.get(4, 11), Complex64::new(4.0, 11.0));
}

#[test]
fn mul_vec_matches_dense_product() {
    let mut rng = Rng(1);
    let (n, kl, ku) = (17, 4, 2);
    let a = random_band(&mut rng, n, kl, ku);
    let x = rng.vector(n);
    let mut y = vec![ZERO; n];
    a.mul_vec(&x, &mut y).unwrap();
    let d = to_dense(&a);
    for i in 0..n {
        let yi: Complex64 = (0..n).map(|j| d[i * n + j] * x[j]).sum();
        // Same products summed in a different order: round-off of a 7-term sum of O(1) terms.
        assert!((yi - y[i]).norm() < 1e-14, "row {i}");
    }
    assert!(a.mul_vec(&x[..n - 1], &mut y).is_err());
}

#[test]
fn random_band_matrices_match_dense_lu() {
    let mut rng = Rng(42);
    let shapes = [(11, 11), (3, 7), (7, 3), (0, 4), (4, 0), (1, 1), (0, 0)];
    let orders = [6, 7, 12, 13, 23, 42, 100, 168, 200];
    for &(kl, ku) in &shapes {
        for &n in &orders {
            let shift = if kl == 0 || ku == 0 { 2.0 } else { 0.0 };
            let a = random_band_shifted(&mut rng, n, kl, ku, shift);
            let b = rng.vector(n);
            check_against_dense(&a, &b, &format!("n={n} kl={kl} ku={ku}"));
        }
    }
}

#[test]
fn manufactured_solution_is_recovered() {
    // b = A x_true for a known x_true; diagonally heavy so cond(A) is small and the error
    // bound cond * backward error is ~1e-14.
    let mut rng = Rng(7);
    let (n, kl, ku) = (60, 11, 11);
    let a = BandedMatrix::from_dense_fn(n, kl, ku, |i, j| {
        let z = rng.complex();
        if i == j {
            z + Complex64::new(30.0, 10.0)
        } else {
            z
        }
    });
    let x_true = rng.vector(n);
    let mut b = vec![ZERO; n];
    a.mul_vec(&x_true, &mut b).unwrap();
    let lu = BandedLu::factor(a).unwrap();
    lu.solve_in_place(&mut b).unwrap();
    for (k, (x, t)) in b.iter().zip(&x_true).enumerate() {
        assert!((x - t).norm() < 1e-12, "component {k}");
    }
}

#[test]
fn zero_and_tiny_diagonals_need_and_get_pivoting() {
    let mut rng = Rng(3);
    for &(n, kl, ku) in &[(42, 11, 11), (50, 3, 7), (31, 7, 3), (168, 11, 11)] {
        for &diag in &[0.0, 1e-14] {
            let a = BandedMatrix::from_dense_fn(n, kl, ku, |i, j| {
                if i == j {
                    Complex64::new(diag, -diag)
                } else {
                    rng.complex()
                }
            });
            let b = rng.vector(n);
            let label = format!("n={n} kl={kl} ku={ku} diag={diag:e}");
            check_against_dense(&a, &b, &label);
            let lu = BandedLu::factor(a).unwrap();
            let swaps = lu
                .pivot_rows()
                .iter()
                .enumerate()
                .filter(|(j, &p)| p != *j)
                .count();
            assert!(swaps > n / 2, "{label}: only {swaps} interchanges");
        }
    }
}

#[test]
fn dynamic_stiffness_chain_near_resonance() {
    // A free-free chain of 6-dof nodes with k and m per dof, D = K - w^2 M + i w C with light
    // damping, at a frequency between two natural frequencies: indefinite, and the diagonal
    // 2k - w^2 m is nearly cancelled. Non-symmetric cross-coupling k_xy = -k_yx at node 3
    // (like a journal bearing).
    let nodes = 28;
    let n = 6 * nodes;
    let k: f64 = 1.0e8; // N/m
    let m = 2.0; // kg
    let c = 50.0; // N s/m
    let w = (2.0 * k / m).sqrt() * 0.999; // rad/s, close to the local frequency of a node
    let mut a = BandedMatrix::zeros(n, 11, 11);
    for e in 0..nodes - 1 {
        for d in 0..6 {
            let (p, q) = (6 * e + d, 6 * (e + 1) + d);
            for (i, j, s) in [(p, p, 1.0), (q, q, 1.0), (p, q, -1.0), (q, p, -1.0)] {
                a.add(i, j, Complex64::new(s * k, s * w * c)).unwrap();
            }
        }
    }
    for i in 0..n {
        a.add(i, i, Complex64::new(-w * w * m, 0.0)).unwrap();
    }
    a.add(18, 19, Complex64::new(0.3 * k, 0.0)).unwrap();
    a.add(19, 18, Complex64::new(-0.3 * k, 0.0)).unwrap();
    let mut rng = Rng(11);
    let b: Vec<Complex64> = rng.vector(n).iter().map(|z| z * 1.0e3).collect(); // N
    check_against_dense(&a, &b, "6-dof chain near resonance");
}

#[test]
fn several_right_hand_sides() {
    let mut rng = Rng(5);
    let (n, kl, ku, nrhs) = (75, 11, 11, 4);
    let a = random_band(&mut rng, n, kl, ku);
    let lu = BandedLu::factor(a.clone()).unwrap();
    let b = rng.vector(n * nrhs);
    let mut x = b.clone();
    lu.solve_many_in_place(&mut x, nrhs).unwrap();
    for k in 0..nrhs {
        let cols = k * n..(k + 1) * n;
        let mut single = b[cols.clone()].to_vec();
        lu.solve_in_place(&mut single).unwrap();
        // Same code path column by column: identical to the last bit.
        assert_eq!(&x[cols.clone()], &single[..], "column {k}");
        let res = relative_residual(&a, &x[cols.clone()], &b[cols]);
        assert!(res < RESIDUAL_TOL, "column {k}: residual {res:e}");
    }
    assert_eq!(
        lu.solve_many_in_place(&mut x[..n * nrhs - 1], nrhs),
        Err(BandedError::DimensionMismatch {
            expected: n * nrhs,
            found: n * nrhs - 1
        })
    );
    let mut empty: [Complex64; 0] = [];
    lu.solve_many_in_place(&mut empty, 0).unwrap();
}

#[test]
fn singular_matrices_are_errors_not_panics() {
    let zero = BandedMatrix::zeros(12, 3, 7);
    assert_eq!(
        BandedLu::factor(zero).unwrap_err(),
        BandedError::Singular { column: 0 }
    );

    // A zero column k stays zero under elimination: the pivot search fails exactly there.
    let mut rng = Rng(9);
    let a = BandedMatrix::from_dense_fn(
        30,
        11,
        11,
        |_, j| {
            if j == 17 {
                ZERO
            } else {
                rng.complex()
            }
        },
    );
    assert_eq!(
        BandedLu::factor(a).unwrap_err(),
        BandedError::Singular { column: 17 }
    );

    // Two equal columns: singular in exact arithmetic, a round-off-sized pivot in floating
    // point. Not an error, but pivot_ratio flags it (an O(1) matrix has ratio >> 1e-12 when
    // regular; here the last pivot is ~1e-16).
    let a = BandedMatrix::from_dense_fn(8, 11, 11, |i, j| {
        let j = if j == 7 { 6 } else { j };
        Complex64::new(1.0 / (1.0 + i as f64 + j as f64), (i * j) as f64 * 0.1)
    });
    match BandedLu::factor(a) {
        Ok(lu) => assert!(lu.pivot_ratio() < 1e-12, "ratio {}", lu.pivot_ratio()),
        Err(e) => assert_eq!(e, BandedError::Singular { column: 7 }),
    }

    let mut nan = BandedMatrix::zeros(5, 1, 1);
    for i in 0..5 {
        nan.set(i, i, Complex64::new(1.0, 0.0)).unwrap();
    }
    nan.set(3, 2, Complex64::new(f64::NAN, 0.0)).unwrap();
    assert_eq!(
        BandedLu::factor(nan).unwrap_err(),
        BandedError::NonFiniteEntry { row: 3, col: 2 }
    );

    assert_eq!(
        BandedLu::factor(BandedMatrix::zeros(0, 11, 11)).unwrap_err(),
        BandedError::EmptyMatrix
    );
}

#[test]
fn non_finite_right_hand_side_is_reported() {
    let mut a = BandedMatrix::zeros(4, 1, 1);
    for i in 0..4 {
        a.set(i, i, Complex64::new(2.0, 0.0)).unwrap();
    }
    let lu = BandedLu::factor(a).unwrap();
    let mut b = vec![Complex64::new(1.0, 0.0); 4];
    b[2] = Complex64::new(f64::INFINITY, 0.0);
    // The back-substitution spreads the infinity as NaN (0 * inf) to the rows above, so the
    // first non-finite component is 0.
    assert_eq!(
        lu.solve_in_place(&mut b),
        Err(BandedError::NonFiniteSolution { index: 0 })
    );
    assert!(lu.solve_in_place(&mut [ZERO; 3]).is_err());
}

#[test]
fn order_smaller_than_bandwidth() {
    let mut rng = Rng(13);
    for n in 1..=11 {
        let a = random_band(&mut rng, n, 11, 11);
        assert_eq!(
            (a.kl(), a.ku()),
            (n - 1, n - 1),
            "bandwidths clamp to n - 1"
        );
        let b = rng.vector(n);
        check_against_dense(&a, &b, &format!("dense-in-band n={n}"));
    }
}

#[test]
fn one_by_one_system() {
    let a_val = Complex64::new(2.0, 3.0);
    let mut a = BandedMatrix::zeros(1, 11, 11);
    a.set(0, 0, a_val).unwrap();
    let lu = BandedLu::factor(a).unwrap();
    assert_eq!(lu.n(), 1);
    assert_eq!(lu.pivot_ratio(), 1.0);
    let mut x = [Complex64::new(1.0, 0.0)];
    lu.solve_in_place(&mut x).unwrap();
    // x = 1 / (2 + 3i) = (2 - 3i) / 13; one Smith reciprocal: a few ulp.
    let exact = Complex64::new(2.0 / 13.0, -3.0 / 13.0);
    assert!((x[0] - exact).norm() < 1e-16, "x = {}", x[0]);

    // A subnormal pivot: its reciprocal overflows, reported instead of returning infinities.
    let mut tiny = BandedMatrix::zeros(1, 0, 0);
    tiny.set(0, 0, Complex64::new(1e-310, 0.0)).unwrap();
    assert_eq!(
        BandedLu::factor(tiny).unwrap_err(),
        BandedError::NonFinitePivot { column: 0 }
    );

    let zero = BandedMatrix::zeros(1, 0, 0);
    assert_eq!(
        BandedLu::factor(zero).unwrap_err(),
        BandedError::Singular { column: 0 }
    );
}

/// Bandwidths 0 and 1 (a rigid body's lone dof, a shaft's torsional chain: the groups the
/// condensation factorises at every speed and harmonic) run on instantiations of the
/// factorisation and solve with the bandwidths as constants. They must give what the general
/// code gives, which the same matrix stored with one more super-diagonal runs: that diagonal
/// is zero, so its eliminations are skipped and the same operations meet the same numbers.
/// Random entries in the unit square make the pivot search swap rows now and then.
#[test]
fn specialised_small_bandwidths_match_the_general_code() {
    let mut rng = Rng(29);
    let mut swaps = 0;
    for (kl, ku) in [(0, 0), (1, 1)] {
        for n in [3, 4, 7, 30] {
            let a = random_band(&mut rng, n, kl, ku);
            let wide = BandedMatrix::from_dense_fn(n, kl, ku + 1, |i, j| a.get(i, j));
            assert_eq!((wide.kl(), wide.ku()), (kl, ku + 1), "n = {n}");
            let b = rng.vector(2 * n);
            let lu = BandedLu::factor(a).unwrap();
            let general = BandedLu::factor(wide).unwrap();
            assert_eq!(lu.pivot_rows(), general.pivot_rows(), "kl = {kl}, n = {n}");
            assert_eq!(lu.pivot_extremes(), general.pivot_extremes());
            swaps += (0..n).filter(|&j| lu.pivot_rows()[j] != j).count();
            let (mut x, mut y) = (b.clone(), b.clone());
            lu.solve_many_in_place(&mut x, 2).unwrap();
            general.solve_many_in_place(&mut y, 2).unwrap();
            // Equal as numbers (a zero's sign may differ where the wider U subtracts 0 u).
            assert_eq!(x, y, "kl = {kl}, ku = {ku}, n = {n}");
        }
    }
    assert!(swaps > 0, "no row interchange exercised");
}

#[test]
fn pivot_ratio_of_a_diagonal_matrix() {
    let mut a = BandedMatrix::zeros(3, 2, 2);
    a.set(0, 0, Complex64::new(1.0, 0.0)).unwrap();
    a.set(1, 1, Complex64::new(0.0, -2.0)).unwrap();
    a.set(2, 2, Complex64::new(3.0, 4.0)).unwrap();
    let lu = BandedLu::factor(a).unwrap();
    // |u| = 1, 2, 5 exactly.
    assert_eq!(lu.pivot_ratio(), 0.2);
    assert_eq!(lu.pivot_rows(), &[0, 1, 2]);
}

#[test]
fn storage_is_reused_for_the_next_factorisation() {
    let mut rng = Rng(17);
    let (n, kl, ku) = (40, 11, 11);
    let first = random_band(&mut rng, n, kl, ku);
    let second = random_band(&mut rng, n, kl, ku);
    let lu = BandedLu::factor(first).unwrap();
    let mut reused = lu.into_matrix();
    assert_eq!(reused, BandedMatrix::zeros(n, kl, ku));
    for j in 0..n {
        for i in 0..n {
            if second.in_band(i, j) {
                reused.set(i, j, second.get(i, j)).unwrap();
            }
        }
    }
    let b = rng.vector(n);
    let mut x1 = b.clone();
    let mut x2 = b.clone();
    BandedLu::factor(reused)
        .unwrap()
        .solve_in_place(&mut x1)
        .unwrap();
    BandedLu::factor(second)
        .unwrap()
        .solve_in_place(&mut x2)
        .unwrap();
    assert_eq!(x1, x2);
}

/// Seconds per call of `f`: the fastest of 7 batches of `reps` calls (the machine is shared,
/// so the minimum is the least disturbed estimate).
fn seconds_per_call(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..7)
        .map(|_| {
            let start = Instant::now();
            for _ in 0..reps {
                f();
            }
            start.elapsed().as_secs_f64() / reps as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// Prints factor + solve time of the banded and the dense LU (no assertion on time).
#[test]
fn speedup_against_dense_lu_is_printed() {
    let mut rng = Rng(23);
    for &(n, reps) in &[(42usize, 200usize), (168, 10)] {
        let a = random_band(&mut rng, n, 11, 11);
        let dense = to_dense(&a);
        let b = rng.vector(n);

        let mut banded_x = b.clone();
        let banded_s = seconds_per_call(reps, || {
            let lu = BandedLu::factor(a.clone()).unwrap();
            banded_x.copy_from_slice(&b);
            lu.solve_in_place(&mut banded_x).unwrap();
        });
        let mut dense_x = b.clone();
        let dense_s = seconds_per_call(reps, || {
            let lu = DenseLu::factor(dense.clone(), n).unwrap();
            dense_x.copy_from_slice(&b);
            lu.solve(&mut dense_x);
        });

        // Keeps both loops honest (results used) and re-checks the answer.
        assert!(relative_residual(&a, &banded_x, &b) < RESIDUAL_TOL);
        assert!(relative_residual(&a, &dense_x, &b) < RESIDUAL_TOL);
        println!(
            "n = {n:3}, kl = ku = 11, factor + solve: banded {:7.1} us, dense {:7.1} us, \
             speed-up {:5.1}x",
            banded_s * 1e6,
            dense_s * 1e6,
            dense_s / banded_s
        );
    }
}
