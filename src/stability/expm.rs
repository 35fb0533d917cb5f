//! Matrix exponential exp(A) of a real square matrix by scaling and squaring with Pade
//! approximants (Higham 2005, "The scaling and squaring method for the matrix exponential
//! revisited", SIAM J. Matrix Anal. Appl. 26(4), Algorithm 2.3).
//!
//! The degree m in {3, 5, 7, 9, 13} is the smallest whose threshold theta_m bounds the
//! 1-norm of A; above theta_13 = 5.37, A is scaled by 2^-s so that ||A 2^-s||_1 <= theta_13
//! and the result squared s times. The thresholds are Higham's: they keep the backward error
//! of the approximant below the unit round-off of double precision.

use faer::linalg::solvers::Solve;
use faer::Mat;

/// Thresholds theta_m of the degrees 3, 5, 7, 9 (Higham 2005, Table 2.3).
const THETA: [(usize, f64); 4] = [
    (3, 1.495_585_217_958_292e-2),
    (5, 2.539_398_330_063_230e-1),
    (7, 9.504_178_996_162_932e-1),
    (9, 2.097_847_961_257_068),
];
const THETA_13: f64 = 5.371_920_351_148_152;

fn pade_coefficients(m: usize) -> &'static [f64] {
    match m {
        3 => &[120.0, 60.0, 12.0, 1.0],
        5 => &[30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0],
        7 => &[
            17_297_280.0,
            8_648_640.0,
            1_995_840.0,
            277_200.0,
            25_200.0,
            1_512.0,
            56.0,
            1.0,
        ],
        9 => &[
            17_643_225_600.0,
            8_821_612_800.0,
            2_075_673_600.0,
            302_702_400.0,
            30_270_240.0,
            2_162_160.0,
            110_880.0,
            3_960.0,
            90.0,
            1.0,
        ],
        _ => &[
            64_764_752_532_480_000.0,
            32_382_376_266_240_000.0,
            7_771_770_303_897_600.0,
            1_187_353_796_428_800.0,
            129_060_195_264_000.0,
            10_559_470_521_600.0,
            670_442_572_800.0,
            33_522_128_640.0,
            1_323_241_920.0,
            40_840_800.0,
            960_960.0,
            16_380.0,
            182.0,
            1.0,
        ],
    }
}

/// 1-norm (largest absolute column sum).
fn norm_1(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// acc <- acc + sum_k c_k M_k + c_I I, term by term in the order given (the identity last);
/// a term with c = +-1 is added or subtracted without a product, as the matrix operators do.
fn accumulate(acc: &mut Mat<f64>, terms: &[(&Mat<f64>, f64)], identity: f64) {
    for j in 0..acc.ncols() {
        let out = acc.col_as_slice_mut(j);
        for &(m, c) in terms {
            let col = m.col_as_slice(j);
            if c == 1.0 {
                out.iter_mut().zip(col).for_each(|(x, &y)| *x += y);
            } else if c == -1.0 {
                out.iter_mut().zip(col).for_each(|(x, &y)| *x -= y);
            } else {
                out.iter_mut().zip(col).for_each(|(x, &y)| *x += y * c);
            }
        }
        if identity != 0.0 {
            for (i, x) in out.iter_mut().enumerate() {
                *x += if i == j { identity } else { 0.0 };
            }
        }
    }
}

/// exp(a); `None` if a is not square, has a non-finite entry, or the Pade denominator is
/// singular (which Higham's thresholds exclude for finite input).
pub fn expm(a: &Mat<f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    if a.ncols() != n || (0..n).any(|i| (0..n).any(|j| !a[(i, j)].is_finite())) {
        return None;
    }
    let identity = Mat::<f64>::identity(n, n);
    let norm = norm_1(a);
    let (m, s) = match THETA.iter().find(|(_, t)| norm <= *t) {
        Some(&(m, _)) => (m, 0),
        None => {
            let s = if norm > THETA_13 {
                (norm / THETA_13).log2().ceil().max(0.0) as i32
            } else {
                0
            };
            (13, s)
        }
    };
    let scaled = if s > 0 {
        a * faer::Scale(0.5f64.powi(s))
    } else {
        a.clone()
    };
    let b = pade_coefficients(m);
    let a2 = &scaled * &scaled;
    // The sums of scaled powers are accumulated in place (no temporary per term), term by
    // term in the order of Higham's formulas: the same roundings as the matrix expressions.
    let (u, v) = if m < 13 {
        // U = A sum_i b_{2i+1} A^{2i},  V = sum_i b_{2i} A^{2i}.
        let mut power = identity.clone();
        let mut u_sum = &identity * faer::Scale(b[1]);
        let mut v_sum = &identity * faer::Scale(b[0]);
        for i in 1..=m / 2 {
            power = &power * &a2;
            accumulate(&mut u_sum, &[(&power, b[2 * i + 1])], 0.0);
            accumulate(&mut v_sum, &[(&power, b[2 * i])], 0.0);
        }
        (&scaled * &u_sum, v_sum)
    } else {
        let a4 = &a2 * &a2;
        let a6 = &a4 * &a2;
        let mut inner_u = &a6 * faer::Scale(b[13]);
        accumulate(&mut inner_u, &[(&a4, b[11]), (&a2, b[9])], 0.0);
        let mut sum_u = &a6 * &inner_u;
        accumulate(&mut sum_u, &[(&a6, b[7]), (&a4, b[5]), (&a2, b[3])], b[1]);
        let u = &scaled * &sum_u;
        let mut inner_v = &a6 * faer::Scale(b[12]);
        accumulate(&mut inner_v, &[(&a4, b[10]), (&a2, b[8])], 0.0);
        let mut v = &a6 * &inner_v;
        accumulate(&mut v, &[(&a6, b[6]), (&a4, b[4]), (&a2, b[2])], b[0]);
        (u, v)
    };
    // V - U and V + U.
    let mut denominator = v.clone();
    accumulate(&mut denominator, &[(&u, -1.0)], 0.0);
    let mut numerator = v;
    accumulate(&mut numerator, &[(&u, 1.0)], 0.0);
    let lu = denominator.partial_piv_lu();
    let mut x = lu.solve(&numerator);
    for _ in 0..s {
        x = &x * &x;
    }
    let finite = (0..n).all(|i| (0..n).all(|j| x[(i, j)].is_finite()));
    finite.then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// exp of a rotation generator [[0, w], [-w, 0]] t is the rotation by w t; with decay.
    #[test]
    fn exponential_of_a_damped_rotation_is_closed_form() {
        for &(w, d, t) in &[(1.0, 0.0, 1e-3), (3.0, 0.2, 0.7), (2.0e4, 50.0, 1.3e-3)] {
            let a = Mat::from_fn(2, 2, |i, j| match (i, j) {
                (0, 0) | (1, 1) => -d * t,
                (0, 1) => w * t,
                _ => -w * t,
            });
            let e = expm(&a).unwrap();
            let decay = (-d * t).exp();
            let (c, s) = ((w * t).cos() * decay, (w * t).sin() * decay);
            // Round-off grows with the s squarings: ||A|| = 26 needs 3 of them.
            for (i, j, v) in [(0, 0, c), (0, 1, s), (1, 0, -s), (1, 1, c)] {
                assert!(
                    (e[(i, j)] - v).abs() < 1e-12,
                    "({i},{j}) {} vs {v}",
                    e[(i, j)]
                );
            }
        }
    }

    /// exp(A) exp(-A) = I for a non-normal matrix across the degree thresholds.
    #[test]
    fn exponential_times_its_inverse_is_identity() {
        for scale in [1e-3, 0.2, 0.9, 2.0, 5.0, 40.0] {
            let a = Mat::from_fn(4, 4, |i, j| {
                scale * (((i * 4 + j) as f64 * 0.7).sin() + if i == j { 0.3 } else { 0.0 })
            });
            let e = expm(&a).unwrap();
            let f = expm(&(&a * faer::Scale(-1.0))).unwrap();
            let p = &e * &f;
            let big = (0..4)
                .flat_map(|i| (0..4).map(move |j| (i, j)))
                .fold(0.0f64, |m, (i, j)| m.max(e[(i, j)].abs()));
            for i in 0..4 {
                for j in 0..4 {
                    let want = if i == j { 1.0 } else { 0.0 };
                    // Conditioning: the error scales with ||exp(A)|| ||exp(-A)||.
                    assert!(
                        (p[(i, j)] - want).abs() < 1e-12 * big.max(1.0).powi(2),
                        "scale {scale}: ({i},{j}) {}",
                        p[(i, j)]
                    );
                }
            }
        }
    }
}
