//! Eigenvalues of the small dense real matrices of the Floquet analysis (the first-order
//! state matrix of a time-invariant point, the monodromy matrix otherwise: 16-18 rows on the
//! shipped cases, a few hundred such matrices per sweep).
//!
//! The classical path of EISPACK's `rg` (balancing by powers of two, reduction to upper
//! Hessenberg form by stabilised elementary similarity transformations, the Francis
//! double-shift QR iteration; Wilkinson and Reinsch, Handbook for Automatic Computation II,
//! procedures `balance`, `elmhes`, `hqr`), written for these sizes: plain loops over one
//! contiguous array, no blocking and no workspace queries. On the 16 x 16 state matrices of
//! cases/kubo.toml it takes two thirds of the instructions of faer's general eigenvalue
//! solver, which is built for large matrices (265e3 against 390e3 per matrix). Balancing
//! multiplies by powers of two and the elimination is backward stable in practice, so the
//! eigenvalues agree with faer's to round-off (the tests below; the Floquet multipliers of
//! the shipped cases' sweeps move by at most 5e-13 of their largest value, Kubo's by 6e-15).
//! If the QR iteration does not converge (more than [`MAX_ITERATIONS_PER_EIGENVALUE`]
//! iterations for one eigenvalue) the caller falls back to faer.

use num_complex::Complex64;

/// QR iterations allowed for one eigenvalue (or pair) before giving up; exceptional shifts
/// are made after every 10 (EISPACK allows 30 in all per eigenvalue).
const MAX_ITERATIONS_PER_EIGENVALUE: usize = 60;

/// Eigenvalues of the n x n real matrix whose entry (i, j) is `entry(i, j)`, each complex
/// pair as exact conjugates with the positive imaginary part first; `None` if an entry is
/// not finite or the iteration does not converge.
pub(crate) fn real_eigenvalues(
    n: usize,
    entry: impl Fn(usize, usize) -> f64,
) -> Option<Vec<Complex64>> {
    if n == 0 {
        return Some(Vec::new());
    }
    // 1-based storage, row-major with stride n + 1, as the Handbook's procedures index.
    let s = n + 1;
    let mut a = vec![0.0; s * s];
    for i in 1..=n {
        for j in 1..=n {
            let v = entry(i - 1, j - 1);
            if !v.is_finite() {
                return None;
            }
            a[i * s + j] = v;
        }
    }
    balance(&mut a, n);
    reduce_to_hessenberg(&mut a, n);
    // The multipliers left below the subdiagonal are not part of the Hessenberg matrix.
    for i in 3..=n {
        for j in 1..i - 1 {
            a[i * s + j] = 0.0;
        }
    }
    let (wr, wi) = hessenberg_qr(&mut a, n)?;
    let mut out = Vec::with_capacity(n);
    let mut i = 1;
    while i <= n {
        if wi[i] != 0.0 && i < n && wi[i + 1] == -wi[i] && wr[i + 1] == wr[i] {
            let im = wi[i].abs();
            out.push(Complex64::new(wr[i], im));
            out.push(Complex64::new(wr[i], -im));
            i += 2;
        } else {
            out.push(Complex64::new(wr[i], wi[i]));
            i += 1;
        }
    }
    out.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(out)
}

/// Balancing (Handbook `balance` without the permutation to isolate eigenvalues): row and
/// column i are scaled by a power of two until their off-diagonal 1-norms are within a factor
/// of two; exact in floating point, the eigenvalues are unchanged.
fn balance(a: &mut [f64], n: usize) {
    const RADIX: f64 = 2.0;
    let s = n + 1;
    let sqrdx = RADIX * RADIX;
    // Every pass that scales reduces the norm by at least 5 %; the cap only guards against a
    // pathological cycle.
    for _pass in 0..200 {
        let mut done = true;
        for i in 1..=n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 1..=n {
                if j != i {
                    c += a[j * s + i].abs();
                    r += a[i * s + j].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let mut g = r / RADIX;
            let mut f = 1.0;
            let total = c + r;
            while c < g {
                f *= RADIX;
                c *= sqrdx;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= sqrdx;
            }
            if (c + r) / f < 0.95 * total {
                done = false;
                let g = 1.0 / f;
                for j in 1..=n {
                    a[i * s + j] *= g;
                }
                for j in 1..=n {
                    a[j * s + i] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Reduction to upper Hessenberg form by elimination with partial pivoting (Handbook
/// `elmhes`); the multipliers are left below the subdiagonal.
fn reduce_to_hessenberg(a: &mut [f64], n: usize) {
    let s = n + 1;
    for m in 2..n {
        let mut x: f64 = 0.0;
        let mut pivot = m;
        for j in m..=n {
            if a[j * s + m - 1].abs() > x.abs() {
                x = a[j * s + m - 1];
                pivot = j;
            }
        }
        if pivot != m {
            for j in m - 1..=n {
                a.swap(pivot * s + j, m * s + j);
            }
            for j in 1..=n {
                a.swap(j * s + pivot, j * s + m);
            }
        }
        if x != 0.0 {
            for i in m + 1..=n {
                let mut y = a[i * s + m - 1];
                if y != 0.0 {
                    y /= x;
                    a[i * s + m - 1] = y;
                    // Row i -= y row m over columns m..=n (rows m < i: disjoint slices), then
                    // column m += y column i over rows 1..=n: the same operations in the same
                    // order as entry by entry, on slices without per-entry index checks.
                    let (upper, lower) = a.split_at_mut(i * s);
                    let row_m = &upper[m * s + m..m * s + n + 1];
                    let row_i = &mut lower[m..n + 1];
                    for (ai, am) in row_i.iter_mut().zip(row_m) {
                        *ai -= y * *am;
                    }
                    for row in a[s..(n + 1) * s].chunks_exact_mut(s) {
                        row[m] += y * row[i];
                    }
                }
            }
        }
    }
}

/// Eigenvalues of the upper Hessenberg matrix `a` (destroyed) by the Francis double-shift QR
/// iteration (Handbook `hqr`): real and imaginary parts, 1-based, a complex pair in
/// consecutive places. `None` if an eigenvalue needs more than
/// [`MAX_ITERATIONS_PER_EIGENVALUE`] iterations.
fn hessenberg_qr(a: &mut [f64], n: usize) -> Option<(Vec<f64>, Vec<f64>)> {
    let s = n + 1;
    let at = |i: usize, j: usize| i * s + j;
    let mut wr = vec![0.0; n + 1];
    let mut wi = vec![0.0; n + 1];
    let mut anorm = 0.0;
    for i in 1..=n {
        for j in (i.max(2) - 1)..=n {
            anorm += a[at(i, j)].abs();
        }
    }
    let mut nn = n;
    // Accumulated exceptional shifts.
    let mut t = 0.0;
    while nn >= 1 {
        let mut its = 0;
        loop {
            // Look for a negligible subdiagonal element.
            let mut l = nn;
            while l >= 2 {
                let mut sc = a[at(l - 1, l - 1)].abs() + a[at(l, l)].abs();
                if sc == 0.0 {
                    sc = anorm;
                }
                if a[at(l, l - 1)].abs() + sc == sc {
                    a[at(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[at(nn, nn)];
            if l == nn {
                // One root found.
                wr[nn] = x + t;
                wi[nn] = 0.0;
                nn -= 1;
                break;
            }
            let mut y = a[at(nn - 1, nn - 1)];
            let mut w = a[at(nn, nn - 1)] * a[at(nn - 1, nn)];
            if l == nn - 1 {
                // Two roots found.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                x += t;
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    wr[nn - 1] = x + z;
                    wr[nn] = if z != 0.0 { x - w / z } else { x + z };
                    wi[nn - 1] = 0.0;
                    wi[nn] = 0.0;
                } else {
                    wr[nn - 1] = x + p;
                    wr[nn] = x + p;
                    wi[nn - 1] = -z;
                    wi[nn] = z;
                }
                nn = nn.saturating_sub(2);
                break;
            }
            if its == MAX_ITERATIONS_PER_EIGENVALUE {
                return None;
            }
            if its > 0 && its % 10 == 0 {
                // Exceptional shift.
                t += x;
                for i in 1..=nn {
                    a[at(i, i)] -= x;
                }
                let sc = a[at(nn, nn - 1)].abs() + a[at(nn - 1, nn - 2)].abs();
                x = 0.75 * sc;
                y = x;
                w = -0.4375 * sc * sc;
            }
            its += 1;
            // Form the shift and look for two consecutive small subdiagonal elements.
            let (mut p, mut q, mut r);
            let mut m = nn - 2;
            loop {
                let z = a[at(m, m)];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / a[at(m + 1, m)] + a[at(m, m + 1)];
                q = a[at(m + 1, m + 1)] - z - rr - ss;
                r = a[at(m + 2, m + 1)];
                let sc = p.abs() + q.abs() + r.abs();
                p /= sc;
                q /= sc;
                r /= sc;
                if m == l {
                    break;
                }
                let u = a[at(m, m - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs() * (a[at(m - 1, m - 1)].abs() + z.abs() + a[at(m + 1, m + 1)].abs());
                if u + v == v {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..=nn {
                a[at(i, i - 2)] = 0.0;
                if i != m + 2 {
                    a[at(i, i - 3)] = 0.0;
                }
            }
            // Double QR step on rows l..nn and columns m..nn.
            for k in m..nn {
                if k != m {
                    p = a[at(k, k - 1)];
                    q = a[at(k + 1, k - 1)];
                    r = if k != nn - 1 {
                        a[at(k + 2, k - 1)]
                    } else {
                        0.0
                    };
                    x = p.abs() + q.abs() + r.abs();
                    if x != 0.0 {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                let sg = (p * p + q * q + r * r).sqrt().copysign(p);
                if sg == 0.0 {
                    continue;
                }
                if k == m {
                    if l != m {
                        a[at(k, k - 1)] = -a[at(k, k - 1)];
                    }
                } else {
                    a[at(k, k - 1)] = -sg * x;
                }
                p += sg;
                x = p / sg;
                y = q / sg;
                let z = r / sg;
                q /= p;
                r /= p;
                // Row modification (rows k..k+2, columns k..nn: contiguous slices).
                let (upper, lower) = a.split_at_mut((k + 1) * s);
                let row_k = &mut upper[k * s + k..k * s + nn + 1];
                if k != nn - 1 {
                    let (middle, below) = lower.split_at_mut(s);
                    let row_k1 = &mut middle[k..=nn];
                    let row_k2 = &mut below[k..=nn];
                    for ((a0, a1), a2) in row_k.iter_mut().zip(row_k1).zip(row_k2) {
                        let pj = *a0 + q * *a1 + r * *a2;
                        *a2 -= pj * z;
                        *a1 -= pj * y;
                        *a0 -= pj * x;
                    }
                } else {
                    let row_k1 = &mut lower[k..=nn];
                    for (a0, a1) in row_k.iter_mut().zip(row_k1) {
                        let pj = *a0 + q * *a1;
                        *a1 -= pj * y;
                        *a0 -= pj * x;
                    }
                }
                // Column modification (rows l..min(nn, k + 3), columns k..k+2).
                let last = nn.min(k + 3);
                for row in a[l * s..(last + 1) * s].chunks_exact_mut(s) {
                    if k != nn - 1 {
                        let c = &mut row[k..k + 3];
                        let pi = x * c[0] + y * c[1] + z * c[2];
                        c[2] -= pi * r;
                        c[1] -= pi * q;
                        c[0] -= pi;
                    } else {
                        let c = &mut row[k..k + 2];
                        let pi = x * c[0] + y * c[1];
                        c[1] -= pi * q;
                        c[0] -= pi;
                    }
                }
            }
        }
    }
    Some((wr, wi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn faer_eigenvalues(a: &Mat<f64>) -> Vec<Complex64> {
        a.eigenvalues()
            .unwrap()
            .iter()
            .map(|z| Complex64::new(z.re, z.im))
            .collect()
    }

    /// Greedy matching of two eigenvalue lists; the largest distance over the matrix's norm.
    fn mismatch(a: &[Complex64], b: &[Complex64], norm: f64) -> f64 {
        assert_eq!(a.len(), b.len());
        let mut used = vec![false; b.len()];
        let mut worst: f64 = 0.0;
        for x in a {
            let (k, d) = b
                .iter()
                .enumerate()
                .filter(|(k, _)| !used[*k])
                .map(|(k, y)| (k, (x - y).norm()))
                .min_by(|p, q| p.1.total_cmp(&q.1))
                .unwrap();
            used[k] = true;
            worst = worst.max(d / norm);
        }
        worst
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    /// Random matrices of every size from 1 to 40, some with entries spread over twelve
    /// decades (what balancing is for): the eigenvalues of faer's solver to round-off, and
    /// complex pairs as exact conjugates with the positive part first.
    #[test]
    fn random_matrices_have_faers_eigenvalues() {
        let mut seed = 7u64;
        for n in 1..=40 {
            for graded in [false, true] {
                let a = Mat::<f64>::from_fn(n, n, |i, j| {
                    let v = lcg(&mut seed);
                    if graded {
                        v * 10f64.powi(i as i32 % 7 - j as i32 % 6)
                    } else {
                        v
                    }
                });
                let ours = real_eigenvalues(n, |i, j| a[(i, j)]).unwrap();
                let norm = (0..n)
                    .flat_map(|i| (0..n).map(move |j| (i, j)))
                    .map(|(i, j)| a[(i, j)].abs())
                    .sum::<f64>();
                let d = mismatch(&ours, &faer_eigenvalues(&a), norm);
                assert!(d < 1e-11, "n = {n}, graded {graded}: {d:e}");
                let mut i = 0;
                while i < ours.len() {
                    if ours[i].im != 0.0 {
                        assert!(ours[i].im > 0.0 && ours[i + 1] == ours[i].conj());
                        i += 2;
                    } else {
                        i += 1;
                    }
                }
            }
        }
    }

    /// Matrices like the Floquet analysis's: monodromy matrices exp(A T) of damped systems
    /// with gyroscopic-like skew coupling (eigenvalues inside the unit circle, spread over
    /// decades in modulus, far from normal) and their state matrices A, 4 to 36 rows.
    #[test]
    fn state_and_monodromy_matrices_have_faers_eigenvalues() {
        let mut seed = 11u64;
        for r in [2usize, 5, 8, 9, 13, 18] {
            let d = 2 * r;
            let stiffness: Vec<f64> = (0..r).map(|i| (1.0 + i as f64).powi(2) * 1e2).collect();
            let skew: Vec<f64> = (0..r * r).map(|_| lcg(&mut seed)).collect();
            let a = Mat::<f64>::from_fn(d, d, |i, j| match (i < r, j < r) {
                (true, true) => 0.0,
                (true, false) => f64::from(u8::from(j - r == i)) * stiffness[i].sqrt(),
                (false, true) => {
                    let k = if i - r == j {
                        stiffness[j]
                    } else {
                        0.1 * skew[(i - r) * r + j]
                    };
                    -k / stiffness[j].sqrt()
                }
                (false, false) => {
                    let (p, q) = (i - r, j - r);
                    let damping = if p == q {
                        0.02 * 2.0 * stiffness[p].sqrt()
                    } else {
                        0.0
                    };
                    -(damping + 3.0 * (skew[p * r + q] - skew[q * r + p]))
                }
            });
            let period = 0.7;
            let phi = crate::stability::expm::expm(&(&a * faer::Scale(period))).unwrap();
            for (m, what) in [(&a, "state"), (&phi, "monodromy")] {
                let norm = (0..d)
                    .flat_map(|i| (0..d).map(move |j| (i, j)))
                    .map(|(i, j)| m[(i, j)].abs())
                    .sum::<f64>();
                let ours = real_eigenvalues(d, |i, j| m[(i, j)]).unwrap();
                let dist = mismatch(&ours, &faer_eigenvalues(m), norm);
                assert!(dist < 1e-12, "{what} matrix of {r} modes: {dist:e}");
            }
        }
    }

    /// Known spectra: a companion matrix of (z - 1)(z - 2)(z^2 + 1) (1, 2, +-i), a Jordan
    /// block (defective, all 3), a rotation block inside a triangular matrix, the zero
    /// matrix, and a damped oscillator chain's state matrix against its closed-form roots.
    #[test]
    fn known_spectra() {
        // z^4 - 3 z^3 + 3 z^2 - 3 z + 2 = (z - 1)(z - 2)(z^2 + 1).
        let coeffs = [2.0, -3.0, 3.0, -3.0];
        let companion = |i: usize, j: usize| {
            if i == 0 {
                -coeffs[3 - j]
            } else if j + 1 == i {
                1.0
            } else {
                0.0
            }
        };
        let mut z = real_eigenvalues(4, companion).unwrap();
        z.sort_by(|a, b| a.re.total_cmp(&b.re).then(b.im.total_cmp(&a.im)));
        let want = [
            Complex64::new(0.0, 1.0),
            Complex64::new(0.0, -1.0),
            Complex64::new(1.0, 0.0),
            Complex64::new(2.0, 0.0),
        ];
        for (a, b) in z.iter().zip(&want) {
            assert!((a - b).norm() < 1e-13, "{a} vs {b}");
        }
        let jordan = |i: usize, j: usize| match j as isize - i as isize {
            0 => 3.0,
            1 => 1.0,
            _ => 0.0,
        };
        for zj in real_eigenvalues(3, jordan).unwrap() {
            // A defective triple root is only known to eps^(1/3).
            assert!((zj - Complex64::new(3.0, 0.0)).norm() < 1e-4, "{zj}");
        }
        let rotation = [[0.5, -2.0, 7.0], [2.0, 0.5, -1.0], [0.0, 0.0, -4.0]];
        let mut z = real_eigenvalues(3, |i, j| rotation[i][j]).unwrap();
        z.sort_by(|a, b| a.re.total_cmp(&b.re));
        assert!((z[0] - Complex64::new(-4.0, 0.0)).norm() < 1e-14);
        assert!((z[1] - Complex64::new(0.5, 2.0)).norm() < 1e-14, "{}", z[1]);
        assert_eq!(z[2], z[1].conj());
        assert_eq!(
            real_eigenvalues(5, |_, _| 0.0).unwrap(),
            vec![Complex64::new(0.0, 0.0); 5]
        );
        assert!(real_eigenvalues(2, |i, _| if i == 0 { f64::NAN } else { 1.0 }).is_none());
        // x'' + 2 zeta w x' + w^2 x = 0 for w = 1..6, zeta = 0.02: first-order form.
        let n = 6;
        let state = |i: usize, j: usize| {
            if i < n {
                if j == i + n {
                    1.0
                } else {
                    0.0
                }
            } else if j == i - n {
                -((i - n + 1) as f64).powi(2)
            } else if j == i {
                -2.0 * 0.02 * (i - n + 1) as f64
            } else {
                0.0
            }
        };
        let z = real_eigenvalues(2 * n, state).unwrap();
        for k in 1..=n {
            let w = k as f64;
            let root = Complex64::new(-0.02 * w, w * (1.0f64 - 0.02 * 0.02).sqrt());
            assert!(
                z.iter().any(|zj| (zj - root).norm() < 1e-13 * w),
                "mode {k}: {root} not in {z:?}"
            );
        }
    }
}
