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

/// 1-norm (largest absolute column sum), each column summed from its first row down.
fn norm_1(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .map(|j| a.col_as_slice(j).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// True if every entry of `a` is finite (a scan of the columns' exponent bits).
fn all_finite(a: &Mat<f64>) -> bool {
    use crate::linalg::LuScalar;
    (0..a.ncols()).all(|j| f64::all_finite(a.col_as_slice(j)))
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

/// Buffers of [`expm_in`] for matrices of one order, reused over the segments of a
/// monodromy product (each exponential made about twenty matrices of its own before).
#[derive(Debug)]
pub struct ExpmWorkspace {
    /// The identity of the workspace's order (which it gives).
    identity: Mat<f64>,
    scaled: Mat<f64>,
    a2: Mat<f64>,
    a4: Mat<f64>,
    a6: Mat<f64>,
    power: Mat<f64>,
    next: Mat<f64>,
    inner: Mat<f64>,
    u_sum: Mat<f64>,
    u: Mat<f64>,
    v: Mat<f64>,
    numerator: Mat<f64>,
    denominator: Mat<f64>,
    /// The result exp(a).
    out: Mat<f64>,
}

impl ExpmWorkspace {
    /// Buffers for n x n exponentials.
    pub fn new(n: usize) -> Self {
        let zeros = || Mat::<f64>::zeros(n, n);
        Self {
            identity: Mat::identity(n, n),
            scaled: zeros(),
            a2: zeros(),
            a4: zeros(),
            a6: zeros(),
            power: zeros(),
            next: zeros(),
            inner: zeros(),
            u_sum: zeros(),
            u: zeros(),
            v: zeros(),
            numerator: zeros(),
            denominator: zeros(),
            out: zeros(),
        }
    }

    fn ensure(&mut self, n: usize) {
        if self.identity.nrows() != n {
            *self = Self::new(n);
        }
    }
}

/// dst <- a b, as `&a * &b` computes it (a zeroed destination, faer's product with
/// `Accum::Replace` at the global parallelism): the same numbers, without the allocation.
pub(crate) fn mul_into(dst: &mut Mat<f64>, a: &Mat<f64>, b: &Mat<f64>) {
    for j in 0..dst.ncols() {
        dst.col_as_slice_mut(j).fill(0.0);
    }
    faer::linalg::matmul::matmul(
        dst.as_mut(),
        faer::Accum::Replace,
        a.as_ref(),
        b.as_ref(),
        1.0,
        faer::get_global_parallelism(),
    );
}

/// dst <- a c entry by entry, as `a * faer::Scale(c)` computes it.
fn scale_into(dst: &mut Mat<f64>, a: &Mat<f64>, c: f64) {
    for j in 0..dst.ncols() {
        for (x, &y) in dst.col_as_slice_mut(j).iter_mut().zip(a.col_as_slice(j)) {
            *x = y * c;
        }
    }
}

/// dst <- a.
fn copy_into(dst: &mut Mat<f64>, a: &Mat<f64>) {
    for j in 0..dst.ncols() {
        dst.col_as_slice_mut(j).copy_from_slice(a.col_as_slice(j));
    }
}

/// exp(a); `None` if a is not square, has a non-finite entry, or the Pade denominator is
/// singular (which Higham's thresholds exclude for finite input). The tests' form of
/// [`expm_in`], with buffers of its own.
#[cfg(test)]
pub fn expm(a: &Mat<f64>) -> Option<Mat<f64>> {
    let mut ws = ExpmWorkspace::new(a.nrows());
    expm_in(a, &mut ws)?;
    Some(ws.out)
}

/// [`expm`] in the buffers of `ws`: exp(a) is left in the workspace and returned by
/// reference, the same numbers as [`expm`].
pub fn expm_in<'w>(a: &Mat<f64>, ws: &'w mut ExpmWorkspace) -> Option<&'w Mat<f64>> {
    let n = a.nrows();
    if a.ncols() != n || !all_finite(a) {
        return None;
    }
    ws.ensure(n);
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
    let ExpmWorkspace {
        identity,
        scaled,
        a2,
        a4,
        a6,
        power,
        next,
        inner,
        u_sum,
        u,
        v,
        numerator,
        denominator,
        out,
    } = ws;
    if s > 0 {
        scale_into(scaled, a, 0.5f64.powi(s));
    } else {
        copy_into(scaled, a);
    }
    let b = pade_coefficients(m);
    mul_into(a2, scaled, scaled);
    // The sums of scaled powers are accumulated in place (no temporary per term), term by
    // term in the order of Higham's formulas: the same roundings as the matrix expressions.
    if m < 13 {
        // U = A sum_i b_{2i+1} A^{2i},  V = sum_i b_{2i} A^{2i}.
        copy_into(power, identity);
        scale_into(u_sum, identity, b[1]);
        scale_into(v, identity, b[0]);
        for i in 1..=m / 2 {
            mul_into(next, power, a2);
            std::mem::swap(power, next);
            accumulate(u_sum, &[(power, b[2 * i + 1])], 0.0);
            accumulate(v, &[(power, b[2 * i])], 0.0);
        }
        mul_into(u, scaled, u_sum);
    } else {
        mul_into(a4, a2, a2);
        mul_into(a6, a4, a2);
        scale_into(inner, a6, b[13]);
        accumulate(inner, &[(a4, b[11]), (a2, b[9])], 0.0);
        mul_into(u_sum, a6, inner);
        accumulate(u_sum, &[(a6, b[7]), (a4, b[5]), (a2, b[3])], b[1]);
        mul_into(u, scaled, u_sum);
        scale_into(inner, a6, b[12]);
        accumulate(inner, &[(a4, b[10]), (a2, b[8])], 0.0);
        mul_into(v, a6, inner);
        accumulate(v, &[(a6, b[6]), (a4, b[4]), (a2, b[2])], b[0]);
    }
    // V - U and V + U.
    copy_into(denominator, v);
    accumulate(denominator, &[(u, -1.0)], 0.0);
    copy_into(numerator, v);
    accumulate(numerator, &[(u, 1.0)], 0.0);
    let lu = denominator.partial_piv_lu();
    *out = lu.solve(&*numerator);
    for _ in 0..s {
        mul_into(next, out, out);
        std::mem::swap(out, next);
    }
    all_finite(out).then_some(&*out)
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
