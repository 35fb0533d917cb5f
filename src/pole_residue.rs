//! Pole-residue form of a shaft group's dynamic receptance, computed once per sweep so that a
//! speed and harmonic cost a sum over the poles instead of a band factorisation (issue 11).
//!
//! At harmonic k of the fundamental, a group of kept dof of one shaft block has the dynamic
//! stiffness (w = k w0 the excitation frequency, Omega = beta w the shaft's spin, beta the
//! shaft speed over the harmonic's frequency, the same at every speed)
//!     D(w) = A0 + w A1 + w^2 A2,   A0 = K + i H,  A1 = i C,  A2 = -M + i beta G,
//! a quadratic matrix polynomial in w. With the scaled state z = [x; w x / s] (s a frequency
//! that balances the blocks, so that no entry near 1e12 sits next to 1) D(w) x = f becomes
//!     (w I - E) z = [0; A2^-1 f / s],   E = [[0, s I], [-A2^-1 A0 / s, -A2^-1 A1]],
//! and with E = V diag(lambda) V^-1 (2n eigenpairs)
//!     x = sum_j V_x[:, j] (V^-1 [0; A2^-1 f / s])_j / (w - lambda_j).
//! Per speed and harmonic this is 2n divisions and O(2n (inputs + rows)) products for the
//! inputs and the response rows wanted, against O(n b^2) for the band LU with its storage.
//!
//! The expansion is exact for a diagonalisable E; what limits it is the conditioning of V
//! (near-repeated or defective roots: a torsionally free chain's rigid rotation is a defective
//! double root at w = 0). Each form is therefore checked when it is built: at test
//! frequencies from below the lowest to above the highest pole, through every resonance and
//! between them, the normwise backward error ||D x - f|| / (||D|| ||x|| + ||f||) of its
//! solution of a fixed right-hand side must be at most [`BACKWARD_ERROR_LIMIT`] (a band LU
//! with partial pivoting reaches ~1e-16 n); a form that fails is not used and the group keeps
//! its band LU. The band path stays the reference (tests/condense_paths.rs).

use faer::{c64, Mat};
use num_complex::Complex64;

use crate::linalg::complex_eigen;

/// Largest normwise backward error accepted at the test frequencies. The LU of the band path
/// reaches ~1e-16 n; 1e-13 keeps the forward error within ~1e-13 cond(D) of the exact
/// response, well inside the 1e-9 the paths are held to.
pub const BACKWARD_ERROR_LIMIT: f64 = 1e-13;

/// One non-zero entry (row, column) of a group's matrices: stiffness (N/m), mass (kg),
/// damping (N s/m), gyroscopic (N s/m per rad/s of spin ... in the block's units) and
/// hysteretic (N/m) parts, in the units of the block's dof.
#[derive(Debug, Clone, Copy)]
pub struct GroupEntry {
    pub row: usize,
    pub col: usize,
    pub stiffness: f64,
    pub mass: f64,
    pub damping: f64,
    pub gyroscopic: f64,
    pub hysteretic: f64,
}

impl GroupEntry {
    /// The entry of D at frequency `w` (rad/s) and spin `omega` (rad/s): K - w^2 M +
    /// i (H + w (C + Omega G)), the expression of the whole-block path (same rounding).
    pub fn dynamic_stiffness(&self, w: f64, omega: f64) -> Complex64 {
        Complex64::new(
            self.stiffness - w * w * self.mass,
            self.hysteretic + w * (self.damping + omega * self.gyroscopic),
        )
    }
}

/// The pole-residue form of one group's D(w)^-1 at one ratio beta of spin to frequency.
#[derive(Debug, Clone)]
pub struct PoleResidue {
    /// Order n of the group.
    order: usize,
    /// The 2n poles lambda_j (rad/s): the complex frequencies at which D is singular.
    poles: Vec<Complex64>,
    /// |lambda_j|^2 (rad^2/s^2), for the distance test without square roots.
    pole_norms_sqr: Vec<f64>,
    /// V_x, real and imaginary parts, row-major n x 2n: the dof part of the right
    /// eigenvectors (split so that the sums over the poles vectorise).
    right_re: Vec<f64>,
    right_im: Vec<f64>,
    /// ((V^-1)[:, n..] A2^-1 / s)^T, real and imaginary parts, row-major n x 2n: row a maps a
    /// unit load on dof a onto the modal coordinates.
    left_re: Vec<f64>,
    left_im: Vec<f64>,
    /// Largest backward error found at the test frequencies.
    backward_error: f64,
    /// Highest test frequency (rad/s): the form is used up to it only.
    highest_checked_rad_s: f64,
}

impl PoleResidue {
    /// The form of the group of order `order` with non-zero entries `entries`, at spin over
    /// frequency `beta`; `None` if A2 is singular, the eigen-solution fails or the check at
    /// the test frequencies finds a backward error above [`BACKWARD_ERROR_LIMIT`].
    pub fn new(order: usize, entries: &[GroupEntry], beta: f64) -> Option<Self> {
        let n = order;
        if n == 0 {
            return None;
        }
        // The dof scaled by 1 / sqrt(mass diagonal) (translations in m and rotations in rad
        // differ by orders of magnitude in inertia): D~ = S D S with unit mass diagonal, whose
        // eigenvectors are far better conditioned; D^-1 = S D~^-1 S.
        let mut dof_scale = vec![1.0; n];
        for e in entries {
            if e.row == e.col && e.mass > 0.0 {
                dof_scale[e.row] = 1.0 / e.mass.sqrt();
            }
        }
        let mut a0 = Mat::<c64>::zeros(n, n);
        let mut a1 = Mat::<c64>::zeros(n, n);
        let mut a2 = Mat::<c64>::zeros(n, n);
        for e in entries {
            let s = dof_scale[e.row] * dof_scale[e.col];
            a0[(e.row, e.col)] += c64::new(e.stiffness, e.hysteretic) * s;
            a1[(e.row, e.col)] += c64::new(0.0, e.damping) * s;
            a2[(e.row, e.col)] += c64::new(-e.mass, beta * e.gyroscopic) * s;
        }
        let norm = |m: &Mat<c64>| {
            let mut largest = 0.0f64;
            for j in 0..n {
                for i in 0..n {
                    largest = largest.max(m[(i, j)].norm());
                }
            }
            largest
        };
        let (n0, n2) = (norm(&a0), norm(&a2));
        if !(n0 > 0.0 && n2 > 0.0) {
            return None;
        }
        let scale = (n0 / n2).sqrt();
        let lu2 = a2.partial_piv_lu();
        let pivots: Vec<f64> = (0..n).map(|i| lu2.U()[(i, i)].norm()).collect();
        let (pmin, pmax) = pivots.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
        if pmin.is_nan() || pmin <= 1e-12 * pmax {
            return None;
        }
        use faer::linalg::solvers::{DenseSolveCore, Solve};
        // A2^-1 A0 / s and A2^-1 A1.
        let mut stiffness_part = a0.clone();
        lu2.solve_in_place(stiffness_part.as_mut());
        let mut damping_part = a1.clone();
        lu2.solve_in_place(damping_part.as_mut());
        let a2_inv = lu2.inverse();
        let mut e = Mat::<c64>::zeros(2 * n, 2 * n);
        for i in 0..n {
            e[(i, n + i)] = c64::new(scale, 0.0);
            for j in 0..n {
                e[(n + i, j)] = -stiffness_part[(i, j)] / scale;
                e[(n + i, n + j)] = -damping_part[(i, j)];
            }
        }
        // Parlett-Reinsch balancing of E (LAPACK's gebal without permutation): a diagonal
        // similarity by powers of two that equalises each row's and column's norm, so that
        // the eigenvectors are computed in the balanced basis, then mapped back exactly. On
        // the shipped FE shafts it takes the stiff bearing rows' responses from ~100x to
        // ~2-4x the band LU's round-off (tests/condense_paths.rs, the direct coupled solve).
        let size = 2 * n;
        let mut balance = vec![1.0f64; size];
        {
            for _sweep in 0..40 {
                let mut converged = true;
                for i in 0..size {
                    let (mut c, mut r) = (0.0f64, 0.0f64);
                    for j in 0..size {
                        if j != i {
                            c += e[(j, i)].re.abs() + e[(j, i)].im.abs();
                            r += e[(i, j)].re.abs() + e[(i, j)].im.abs();
                        }
                    }
                    if c == 0.0 || r == 0.0 {
                        continue;
                    }
                    let total = c + r;
                    let mut f = 1.0f64;
                    while c < r / 2.0 {
                        c *= 2.0;
                        r /= 2.0;
                        f *= 2.0;
                    }
                    while c >= r * 2.0 {
                        c /= 2.0;
                        r *= 2.0;
                        f /= 2.0;
                    }
                    if (c + r) < 0.95 * total {
                        converged = false;
                        balance[i] *= f;
                        for j in 0..size {
                            e[(i, j)] /= f;
                            e[(j, i)] *= f;
                        }
                    }
                }
                if converged {
                    break;
                }
            }
        }
        let (poles, mut vectors) = complex_eigen(&e).ok()?;
        for i in 0..size {
            for j in 0..size {
                vectors[(i, j)] *= balance[i];
            }
        }
        let lu_v = vectors.partial_piv_lu();
        let v_inv = lu_v.inverse();
        let mut right = vec![Complex64::new(0.0, 0.0); n * 2 * n];
        for i in 0..n {
            for j in 0..2 * n {
                right[i * 2 * n + j] = vectors[(i, j)] * dof_scale[i];
            }
        }
        let mut left = vec![Complex64::new(0.0, 0.0); 2 * n * n];
        for j in 0..2 * n {
            for a in 0..n {
                let mut sum = c64::new(0.0, 0.0);
                for b in 0..n {
                    sum += v_inv[(j, n + b)] * a2_inv[(b, a)];
                }
                left[j * n + a] = sum * (dof_scale[a] / scale);
            }
        }
        if !(right.iter().chain(&left).chain(&poles)).all(|z| z.re.is_finite() && z.im.is_finite())
        {
            return None;
        }
        let p = 2 * n;
        let mut left_t = vec![Complex64::new(0.0, 0.0); n * p];
        for j in 0..p {
            for a in 0..n {
                left_t[a * p + j] = left[j * n + a];
            }
        }
        let mut form = PoleResidue {
            order: n,
            pole_norms_sqr: poles.iter().map(|z| z.norm_sqr()).collect(),
            poles,
            right_re: right.iter().map(|z| z.re).collect(),
            right_im: right.iter().map(|z| z.im).collect(),
            left_re: left_t.iter().map(|z| z.re).collect(),
            left_im: left_t.iter().map(|z| z.im).collect(),
            backward_error: 0.0,
            highest_checked_rad_s: 0.0,
        };
        // An undamped (or rigid: lambda = 0) root sits on the real axis, where the
        // excitation frequencies are: the band path judges such a matrix by its pivots.
        if form
            .poles
            .iter()
            .any(|p| p.im.is_nan() || p.im.abs() <= 1e-10 * p.norm())
        {
            return None;
        }
        let (backward_error, highest) = form.check(entries, beta)?;
        form.backward_error = backward_error;
        form.highest_checked_rad_s = highest;
        (form.backward_error <= BACKWARD_ERROR_LIMIT).then_some(form)
    }

    /// The largest backward error of the form's solution of a fixed load at the test
    /// frequencies: each pole's |Re lambda| (the resonances), the geometric means of
    /// neighbouring ones, a decade below the lowest and above the highest; with the highest
    /// test frequency (rad/s). `None` if a frequency is a pole.
    fn check(&self, entries: &[GroupEntry], beta: f64) -> Option<(f64, f64)> {
        let n = self.order;
        let mut peaks: Vec<f64> = self
            .poles
            .iter()
            .map(|p| p.re.abs())
            .filter(|w| *w > 0.0)
            .collect();
        peaks.sort_by(f64::total_cmp);
        // Roots come in near pairs (+-Re lambda of a lightly damped mode): one test each.
        peaks.dedup_by(|a, b| (*a - *b).abs() <= 1e-3 * *b);
        if peaks.is_empty() {
            return None;
        }
        let mut frequencies = vec![0.1 * peaks[0], 10.0 * peaks[peaks.len() - 1]];
        for pair in peaks.windows(2) {
            frequencies.push((pair[0] * pair[1]).sqrt());
        }
        frequencies.extend(&peaks);
        // A load on every dof, of varying phase, so that no response is left untested.
        let load: Vec<Complex64> = (0..n)
            .map(|a| Complex64::from_polar(1.0 + 0.5 * (a % 3) as f64, 0.7 * a as f64))
            .collect();
        let rows: Vec<usize> = (0..n).collect();
        let mut worst = 0.0f64;
        let mut x = load.clone();
        let mut modal = Vec::new();
        for &w in &frequencies {
            x.copy_from_slice(&load);
            if !self.solve_in_place(w, &mut x, 1, &rows, &mut modal) {
                return None;
            }
            // Moduli as |re| + |im| (within a factor sqrt 2 of the modulus, no square root).
            let modulus = |z: &Complex64| z.re.abs() + z.im.abs();
            let mut residual = load.iter().map(|f| -f).collect::<Vec<_>>();
            let mut row_norm = vec![0.0f64; n];
            for e in entries {
                let d = e.dynamic_stiffness(w, beta * w);
                residual[e.row] += d * x[e.col];
                row_norm[e.row] += modulus(&d);
            }
            let d_norm = row_norm.iter().fold(0.0f64, |a, &b| a.max(b));
            let x_norm = x.iter().fold(0.0f64, |a, z| a.max(modulus(z)));
            let f_norm = load.iter().fold(0.0f64, |a, z| a.max(modulus(z)));
            let r_norm = residual.iter().fold(0.0f64, |a, z| a.max(modulus(z)));
            let eta = r_norm / (d_norm * x_norm + f_norm);
            if !eta.is_finite() {
                return None;
            }
            worst = worst.max(eta);
        }
        Some((worst, 10.0 * peaks[peaks.len() - 1]))
    }

    /// Whether frequency `w` (rad/s) lies within the checked range (at most a decade above
    /// the highest resonance).
    pub fn covers(&self, w: f64) -> bool {
        w <= self.highest_checked_rad_s
    }

    /// Order of the group.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The largest backward error found when the form was checked.
    pub fn backward_error(&self) -> f64 {
        self.backward_error
    }

    /// Smallest |w - lambda_j| / |lambda_j| over the poles: how close `w` (rad/s) is to a
    /// singular D (the band path's pivot test, in the form's terms).
    pub fn nearest_pole_distance(&self, w: f64) -> f64 {
        let nearest = self
            .poles
            .iter()
            .zip(&self.pole_norms_sqr)
            .map(|(p, n2)| (Complex64::new(w, 0.0) - p).norm_sqr() / n2.max(f64::MIN_POSITIVE))
            .fold(f64::INFINITY, f64::min);
        nearest.sqrt()
    }

    /// Solves D(w) x = f for `columns` loads stored column-major in `rhs` (n x columns),
    /// writing x into `rhs` at the `rows` only (the other entries keep the loads; a column
    /// without load gets zeros). `modal` is scratch (resized to 4n x columns). Returns false
    /// if `w` is a pole.
    pub fn solve_in_place(
        &self,
        w: f64,
        rhs: &mut [Complex64],
        columns: usize,
        rows: &[usize],
        modal: &mut Vec<f64>,
    ) -> bool {
        let n = self.order;
        let p = 2 * n;
        modal.clear();
        modal.resize(2 * p * columns + 2 * p, 0.0);
        let (coordinates, gains) = modal.split_at_mut(2 * p * columns);
        let (gain_re, gain_im) = gains.split_at_mut(p);
        for (j, lambda) in self.poles.iter().enumerate() {
            let d = Complex64::new(w - lambda.re, -lambda.im);
            let d2 = d.norm_sqr();
            if d2 == 0.0 {
                return false;
            }
            gain_re[j] = d.re / d2;
            gain_im[j] = -d.im / d2;
        }
        for c in 0..columns {
            let load = &rhs[c * n..(c + 1) * n];
            let (q_re, q_im) = coordinates[2 * p * c..2 * p * (c + 1)].split_at_mut(p);
            let mut loaded = false;
            for (a, f) in load.iter().enumerate() {
                if f.re == 0.0 && f.im == 0.0 {
                    continue;
                }
                loaded = true;
                let l_re = &self.left_re[a * p..(a + 1) * p];
                let l_im = &self.left_im[a * p..(a + 1) * p];
                for j in 0..p {
                    q_re[j] += l_re[j] * f.re - l_im[j] * f.im;
                    q_im[j] += l_re[j] * f.im + l_im[j] * f.re;
                }
            }
            if !loaded {
                for &a in rows {
                    rhs[c * n + a] = Complex64::new(0.0, 0.0);
                }
                continue;
            }
            for j in 0..p {
                let (re, im) = (q_re[j], q_im[j]);
                q_re[j] = re * gain_re[j] - im * gain_im[j];
                q_im[j] = re * gain_im[j] + im * gain_re[j];
            }
            for &a in rows {
                let v_re = &self.right_re[a * p..(a + 1) * p];
                let v_im = &self.right_im[a * p..(a + 1) * p];
                let (mut sum_re, mut sum_im) = (0.0, 0.0);
                for j in 0..p {
                    sum_re += v_re[j] * q_re[j] - v_im[j] * q_im[j];
                    sum_im += v_re[j] * q_im[j] + v_im[j] * q_re[j];
                }
                rhs[c * n + a] = Complex64::new(sum_re, sum_im);
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped spring chain on a grounded spring with a gyroscopic-like skew coupling
    /// between neighbours: the form's solution against a dense complex solve.
    #[test]
    fn form_solves_a_damped_chain_as_a_dense_solve() {
        let n = 6;
        let mut entries = Vec::new();
        for i in 0..n {
            let k = if i == 0 { 2.0e9 } else { 1.0e9 };
            entries.push(GroupEntry {
                row: i,
                col: i,
                stiffness: 2.0 * k,
                mass: 1.0 + 0.3 * i as f64,
                damping: 50.0,
                gyroscopic: 0.0,
                hysteretic: 1e6,
            });
            if i + 1 < n {
                for (r, c, g) in [(i, i + 1, 0.2), (i + 1, i, -0.2)] {
                    entries.push(GroupEntry {
                        row: r,
                        col: c,
                        stiffness: -1.0e9,
                        mass: 0.05,
                        damping: -10.0,
                        gyroscopic: g,
                        hysteretic: 0.0,
                    });
                }
            }
        }
        let beta = 0.04;
        let form = PoleResidue::new(n, &entries, beta).expect("a well-conditioned form");
        assert!(form.backward_error() < 1e-13, "{}", form.backward_error());
        for w in [100.0, 2.0e4, 4.5e4, 9.0e4, 3.0e5] {
            let mut dense = Mat::<c64>::zeros(n, n);
            for e in &entries {
                dense[(e.row, e.col)] += e.dynamic_stiffness(w, beta * w);
            }
            let load: Vec<c64> = (0..n).map(|a| c64::new(a as f64 - 2.0, 1.0)).collect();
            let mut b = Mat::<c64>::from_fn(n, 1, |i, _| load[i]);
            use faer::linalg::solvers::Solve;
            dense.partial_piv_lu().solve_in_place(b.as_mut());
            let mut x = load.clone();
            let mut modal = Vec::new();
            assert!(form.solve_in_place(w, &mut x, 1, &[1, 4], &mut modal));
            let scale = (0..n).map(|i| b[(i, 0)].norm()).fold(0.0, f64::max);
            for a in [1, 4] {
                assert!((x[a] - b[(a, 0)]).norm() <= 1e-11 * scale, "w {w} row {a}");
            }
            // The rows not asked for keep the load.
            assert_eq!(x[0], load[0]);
        }
    }

    /// Two masses joined by a damped spring, nothing to ground: the rigid motion is a
    /// defective double root at w = 0; and the same chain grounded but undamped: roots on the
    /// real axis. Both are refused (the band path judges them by its pivots).
    #[test]
    fn free_and_undamped_groups_are_refused() {
        let chain = |ground: f64, damping: f64, damping_to_ground: f64| {
            let mut entries = Vec::new();
            for (r, c, sign) in [(0, 0, 1.0), (0, 1, -1.0), (1, 0, -1.0), (1, 1, 1.0)] {
                entries.push(GroupEntry {
                    row: r,
                    col: c,
                    stiffness: sign * 1e6 + if r == c { ground } else { 0.0 },
                    mass: if r == c { 1.0 } else { 0.0 },
                    damping: sign * damping + if r == c { damping_to_ground } else { 0.0 },
                    gyroscopic: 0.0,
                    hysteretic: 0.0,
                });
            }
            entries
        };
        assert!(PoleResidue::new(2, &chain(0.0, 30.0, 0.0), 0.0).is_none());
        assert!(PoleResidue::new(2, &chain(5e5, 0.0, 0.0), 0.0).is_none());
        // Grounded and damped: accepted, and used only up to a decade above its resonances.
        let form = PoleResidue::new(2, &chain(5e5, 30.0, 10.0), 0.0).expect("a damped chain");
        assert!(form.covers(1e3) && !form.covers(1e5));
    }
}
