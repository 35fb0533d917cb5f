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
use std::sync::OnceLock;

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
    /// The same transposed (row-major 2n x n), for the sums over all rows at once.
    right_t_re: Vec<f64>,
    right_t_im: Vec<f64>,
    /// ((V^-1)[:, n..] A2^-1 / s)^T, real and imaginary parts, row-major n x 2n: row a maps a
    /// unit load on dof a onto the modal coordinates.
    left_re: Vec<f64>,
    left_im: Vec<f64>,
    /// Largest backward error found at the test frequencies.
    backward_error: f64,
    /// Highest test frequency (rad/s): the form is used up to it only.
    highest_checked_rad_s: f64,
    /// Per load column of [`Self::solve_in_place`], the first load met there and its modal
    /// coordinates before the frequency's gains: the condensation's mesh-coupling columns
    /// are the same at every speed, so their projection (the sum over the loaded dof) is
    /// made once. A load is reused only when it is bit for bit the one kept, so the
    /// coordinates are those the sums would give (and which thread kept them does not
    /// matter).
    projections: Vec<OnceLock<Projection>>,
}

/// A load column and its modal coordinates L^T f (real and imaginary parts, 2n each), as
/// [`PoleResidue::solve_in_place`] sums them.
#[derive(Debug, Clone)]
struct Projection {
    load_bits: Vec<(u64, u64)>,
    q_re: Vec<f64>,
    q_im: Vec<f64>,
}

impl Projection {
    /// Whether `load` is bit for bit the kept one.
    fn matches(&self, load: &[Complex64]) -> bool {
        self.load_bits.len() == load.len()
            && self
                .load_bits
                .iter()
                .zip(load)
                .all(|(&(re, im), z)| re == z.re.to_bits() && im == z.im.to_bits())
    }
}

/// Load columns per form whose projections are kept (the condensed coordinates and the
/// forces; a model with more coordinates sums the rest each time).
const KEPT_PROJECTIONS: usize = 16;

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
        let expansion = Expansion::new(n, a0, a1, a2, &dof_scale)?;
        Self::from_expansion(n, expansion, entries, beta)
    }

    /// The form of a group that splits exactly into forward and backward whirl: `pairs`
    /// lists (p, q, sigma), each dof once, such that in the coordinates (x_p, sigma x_q)
    /// every part of K, M, C, G, H has the block structure [[A, B], [-B, A]] bit for bit (an
    /// axisymmetric shaft on isotropic bearings: (x, y, +1) and (theta_y, theta_x, -1) per
    /// node). Then u = x_p + i sigma x_q and v = x_p - i sigma x_q obey the half-order systems
    /// (A - i B) u = f_p + i sigma f_q and (A + i B) v = f_p - i sigma f_q, whose companion
    /// eigen-solutions (two of order n, against one of 2n: about a quarter of the work) give
    /// the 2n poles and the expansion of [`PoleResidue::new`], checked in the same way
    /// against the group's own entries. `None` if the structure does not hold exactly or the
    /// form is refused.
    pub fn new_split(
        order: usize,
        entries: &[GroupEntry],
        beta: f64,
        pairs: &[(usize, usize, f64)],
    ) -> Option<Self> {
        let (n, h) = (order, pairs.len());
        if h == 0 || 2 * h != n {
            return None;
        }
        // Pair of each dof and whether it is the pair's second (q) member.
        let mut role: Vec<Option<(usize, bool)>> = vec![None; n];
        for (k, &(p, q, _)) in pairs.iter().enumerate() {
            if p >= n || q >= n || p == q || role[p].is_some() || role[q].is_some() {
                return None;
            }
            role[p] = Some((k, false));
            role[q] = Some((k, true));
        }
        // The parts K, M, C, G, H in the coordinates (x_p, sigma x_q), by block (0 pp, 1 pq,
        // 2 qp, 3 qq), row-major h x h each.
        let at =
            |part: usize, block: usize, a: usize, b: usize| ((part * 4 + block) * h + a) * h + b;
        let mut blocks = vec![0.0f64; 5 * 4 * h * h];
        for e in entries {
            let (ka, qa) = role[e.row]?;
            let (kb, qb) = role[e.col]?;
            let sign = if qa { pairs[ka].2 } else { 1.0 } * if qb { pairs[kb].2 } else { 1.0 };
            let block = 2 * usize::from(qa) + usize::from(qb);
            let parts = [e.stiffness, e.mass, e.damping, e.gyroscopic, e.hysteretic];
            for (part, v) in parts.into_iter().enumerate() {
                blocks[at(part, block, ka, kb)] += sign * v;
            }
        }
        for part in 0..5 {
            for a in 0..h {
                for b in 0..h {
                    let [pp, pq, qp, qq] = [0, 1, 2, 3].map(|block| blocks[at(part, block, a, b)]);
                    if pp != qq || pq != -qp {
                        return None;
                    }
                }
            }
        }
        let mut dof_scale = vec![1.0; h];
        for (a, scale) in dof_scale.iter_mut().enumerate() {
            let m = blocks[at(1, 0, a, a)];
            if m > 0.0 {
                *scale = 1.0 / m.sqrt();
            }
        }
        // The forward (whirl -1: A - i B) and backward (+1: A + i B) systems, scaled as in
        // `new`: A0 = K + i H, A1 = i C, A2 = -M + i beta G, each part X taken as
        // X_pp + whirl i X_pq.
        let half = |whirl: f64| {
            let part = |p: usize, a: usize, b: usize| {
                c64::new(blocks[at(p, 0, a, b)], whirl * blocks[at(p, 1, a, b)])
            };
            let i = c64::new(0.0, 1.0);
            let scaled = |f: &dyn Fn(usize, usize) -> c64| {
                Mat::<c64>::from_fn(h, h, |a, b| f(a, b) * (dof_scale[a] * dof_scale[b]))
            };
            let a0 = scaled(&|a, b| part(0, a, b) + i * part(4, a, b));
            let a1 = scaled(&|a, b| i * part(2, a, b));
            let a2 = scaled(&|a, b| -part(1, a, b) + i * beta * part(3, a, b));
            Expansion::new(h, a0, a1, a2, &dof_scale)
        };
        let forward = half(-1.0)?;
        let backward = half(1.0)?;
        // Back to the group's dof: x_p = (u + v) / 2, x_q = -i sigma (u - v) / 2; the loads
        // enter u as f_p + i sigma f_q and v as f_p - i sigma f_q.
        let (hp, p) = (2 * h, 2 * n);
        let zero = Complex64::new(0.0, 0.0);
        let mut right = vec![zero; n * p];
        let mut left_t = vec![zero; n * p];
        for (k, &(dp, dq, sigma)) in pairs.iter().enumerate() {
            for j in 0..hp {
                let (vf, vb) = (forward.right[k * hp + j], backward.right[k * hp + j]);
                let (lf, lb) = (forward.left_t[k * hp + j], backward.left_t[k * hp + j]);
                right[dp * p + j] = vf * 0.5;
                right[dp * p + hp + j] = vb * 0.5;
                right[dq * p + j] = vf * Complex64::new(0.0, -0.5 * sigma);
                right[dq * p + hp + j] = vb * Complex64::new(0.0, 0.5 * sigma);
                left_t[dp * p + j] = lf;
                left_t[dp * p + hp + j] = lb;
                left_t[dq * p + j] = lf * Complex64::new(0.0, sigma);
                left_t[dq * p + hp + j] = lb * Complex64::new(0.0, -sigma);
            }
        }
        let mut poles = forward.poles;
        poles.extend(backward.poles);
        let expansion = Expansion {
            poles,
            right,
            left_t,
        };
        Self::from_expansion(n, expansion, entries, beta)
    }

    /// The form from its expansion, if no root is on the real axis and the check at the test
    /// frequencies passes.
    fn from_expansion(
        n: usize,
        expansion: Expansion,
        entries: &[GroupEntry],
        beta: f64,
    ) -> Option<Self> {
        let Expansion {
            poles,
            right,
            left_t,
        } = expansion;
        let p = 2 * n;
        let mut form = PoleResidue {
            order: n,
            pole_norms_sqr: poles.iter().map(|z| z.norm_sqr()).collect(),
            poles,
            right_re: right.iter().map(|z| z.re).collect(),
            right_im: right.iter().map(|z| z.im).collect(),
            right_t_re: (0..p * n).map(|t| right[(t % n) * p + t / n].re).collect(),
            right_t_im: (0..p * n).map(|t| right[(t % n) * p + t / n].im).collect(),
            left_re: left_t.iter().map(|z| z.re).collect(),
            left_im: left_t.iter().map(|z| z.im).collect(),
            backward_error: 0.0,
            highest_checked_rad_s: 0.0,
            projections: Vec::new(),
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
        // The check's test loads are no loads of the sweep: keep none of them.
        form.projections = (0..KEPT_PROJECTIONS).map(|_| OnceLock::new()).collect();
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

    /// The modal coordinates L^T f of the load `load` (n entries) into `q_re`, `q_im` (2n
    /// each), summed over the loaded dof in order; false (and the coordinates unwritten) if
    /// nothing is loaded.
    fn project(&self, load: &[Complex64], q_re: &mut [f64], q_im: &mut [f64]) -> bool {
        let p = 2 * self.order;
        let mut loaded = false;
        for (a, f) in load.iter().enumerate() {
            if f.re == 0.0 && f.im == 0.0 {
                continue;
            }
            let l_re = &self.left_re[a * p..(a + 1) * p];
            let l_im = &self.left_im[a * p..(a + 1) * p];
            if loaded {
                for j in 0..p {
                    q_re[j] += l_re[j] * f.re - l_im[j] * f.im;
                    q_im[j] += l_re[j] * f.im + l_im[j] * f.re;
                }
            } else {
                // The first load entry starts the sums from an exact 0 (0 + t, not t: the
                // same rounding, and sign of zero, as accumulating onto zeros).
                for j in 0..p {
                    q_re[j] = 0.0 + (l_re[j] * f.re - l_im[j] * f.im);
                    q_im[j] = 0.0 + (l_re[j] * f.im + l_im[j] * f.re);
                }
                loaded = true;
            }
        }
        loaded
    }

    /// Solves D(w) x = f for `columns` loads stored column-major in `rhs` (n x columns),
    /// writing x into `rhs` at the `rows` only (the other entries keep the loads; a column
    /// without load gets zeros). `modal` is scratch (grown to 4n (columns + 1) + 2n, never
    /// cleared: every entry read is written first). Returns false if `w` is a pole.
    ///
    /// Every sum is formed in the same order with the same operations whichever loop computes
    /// it (each row's sum runs over the poles in order from an exact 0), so the result does
    /// not depend on how many rows are asked for.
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
        let need = 2 * p * columns + 2 * p + 2 * n;
        if modal.len() < need {
            modal.resize(need, 0.0);
        }
        let (coordinates, rest) = modal[..need].split_at_mut(2 * p * columns);
        let (gains, sums) = rest.split_at_mut(2 * p);
        let (gain_re, gain_im) = gains.split_at_mut(p);
        let (sum_re, sum_im) = sums.split_at_mut(n);
        for (j, lambda) in self.poles.iter().enumerate() {
            let d = Complex64::new(w - lambda.re, -lambda.im);
            let d2 = d.norm_sqr();
            if d2 == 0.0 {
                return false;
            }
            gain_re[j] = d.re / d2;
            gain_im[j] = -d.im / d2;
        }
        // Many rows: all n sums at once, pole by pole, over the transposed eigenvectors (the
        // loop over the rows vectorises); few rows: one dot product per row asked for.
        let all_rows = 2 * rows.len() >= n;
        for c in 0..columns {
            let load = &rhs[c * n..(c + 1) * n];
            let (q_re, q_im) = coordinates[2 * p * c..2 * p * (c + 1)].split_at_mut(p);
            let kept = self.projections.get(c).and_then(|slot| slot.get());
            let loaded = match kept.filter(|k| k.matches(load)) {
                Some(k) => {
                    q_re.copy_from_slice(&k.q_re);
                    q_im.copy_from_slice(&k.q_im);
                    true
                }
                None => {
                    let loaded = self.project(load, q_re, q_im);
                    if loaded && kept.is_none() {
                        if let Some(slot) = self.projections.get(c) {
                            let _ = slot.set(Projection {
                                load_bits: load
                                    .iter()
                                    .map(|z| (z.re.to_bits(), z.im.to_bits()))
                                    .collect(),
                                q_re: q_re.to_vec(),
                                q_im: q_im.to_vec(),
                            });
                        }
                    }
                    loaded
                }
            };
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
            if all_rows {
                sum_re.fill(0.0);
                sum_im.fill(0.0);
                for j in 0..p {
                    let (qr, qi) = (q_re[j], q_im[j]);
                    let v_re = &self.right_t_re[j * n..(j + 1) * n];
                    let v_im = &self.right_t_im[j * n..(j + 1) * n];
                    for a in 0..n {
                        sum_re[a] += v_re[a] * qr - v_im[a] * qi;
                        sum_im[a] += v_re[a] * qi + v_im[a] * qr;
                    }
                }
                for &a in rows {
                    rhs[c * n + a] = Complex64::new(sum_re[a], sum_im[a]);
                }
            } else {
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
        }
        true
    }
}

/// The eigen-expansion of a group's D(w)^-1: poles, the dof part of the right eigenvectors
/// and the load map, both row-major n x 2n, in the group's (unscaled) dof.
struct Expansion {
    poles: Vec<Complex64>,
    right: Vec<Complex64>,
    left_t: Vec<Complex64>,
}

impl Expansion {
    /// From the dof-scaled A0, A1, A2 of order `n` and the dof scale: the companion
    /// eigen-solution, balanced. `None` if A2 is singular or the solution is not finite.
    fn new(n: usize, a0: Mat<c64>, a1: Mat<c64>, a2: Mat<c64>, dof_scale: &[f64]) -> Option<Self> {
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
        Some(Expansion {
            poles,
            right,
            left_t,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped spring chain of `n` dof on a grounded spring with a gyroscopic-like skew
    /// coupling between neighbours.
    fn damped_chain(n: usize) -> Vec<GroupEntry> {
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
        entries
    }

    /// The damped chain: the form's solution against a dense complex solve.
    #[test]
    fn form_solves_a_damped_chain_as_a_dense_solve() {
        let n = 6;
        let entries = damped_chain(n);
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

    /// A load column met again is not projected again: the form that keeps its projection
    /// gives, bit for bit, what a freshly built form gives for the same loads, also when a
    /// column's load changes (a force that varies with speed) and changes back, and when
    /// the rows asked for change.
    #[test]
    fn kept_projections_give_the_fresh_forms_numbers() {
        let n = 6;
        let entries = damped_chain(n);
        let beta = 0.04;
        let form = PoleResidue::new(n, &entries, beta).expect("a well-conditioned form");
        let coupling: Vec<c64> = (0..n)
            .map(|a| {
                if a == 2 {
                    c64::new(1.0, 0.0)
                } else {
                    c64::new(0.0, 0.0)
                }
            })
            .collect();
        let force = |scale: f64| -> Vec<c64> {
            (0..n)
                .map(|a| c64::new(scale * (a as f64 - 2.0), 1.0))
                .collect()
        };
        let bits = |x: &[c64]| {
            x.iter()
                .map(|z| (z.re.to_bits(), z.im.to_bits()))
                .collect::<Vec<_>>()
        };
        let cases: [(f64, f64, &[usize]); 5] = [
            (2.0e4, 1.0, &[2, 4]),
            (4.5e4, 1.0, &[2, 4]),
            (9.0e4, 3.0, &[2]),
            (3.0e5, 1.0, &[0, 1, 2, 3, 4, 5]),
            (100.0, 3.0, &[2, 4]),
        ];
        let mut kept_modal = Vec::new();
        for (w, scale, rows) in cases {
            let mut rhs: Vec<c64> = coupling.iter().copied().chain(force(scale)).collect();
            let mut fresh_rhs = rhs.clone();
            assert!(form.solve_in_place(w, &mut rhs, 2, rows, &mut kept_modal));
            let fresh = PoleResidue::new(n, &entries, beta).expect("the same form");
            assert!(fresh.solve_in_place(w, &mut fresh_rhs, 2, rows, &mut Vec::new()));
            assert_eq!(bits(&rhs), bits(&fresh_rhs), "w {w}, force scale {scale}");
        }
        // The coupling column was kept from the first call, the force column from the first
        // force met: both slots are filled.
        assert!(form.projections[0].get().is_some() && form.projections[1].get().is_some());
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

    /// An axisymmetric chain of nodes (x, y, theta_x, theta_y) with bending coupling of the
    /// right signs, gyroscopic coupling of the rotations and damped isotropic supports: the
    /// whirl-split form against a dense complex solve at every row; with one support made
    /// anisotropic the split is refused (the whole form still works).
    #[test]
    fn whirl_split_solves_an_axisymmetric_chain_as_a_dense_solve() {
        let nodes = 3;
        let n = 4 * nodes;
        let chain = |kx_extra: f64| {
            let mut parts = vec![[0.0f64; 5]; n * n];
            let mut add = |r: usize, c: usize, part: usize, v: f64| parts[r * n + c][part] += v;
            for i in 0..nodes {
                let (x, y, rx, ry) = (4 * i, 4 * i + 1, 4 * i + 2, 4 * i + 3);
                let k = 1.0e8 * (1.0 + 0.2 * i as f64);
                add(x, x, 0, k + kx_extra);
                add(y, y, 0, k);
                add(rx, rx, 0, 2.0e5);
                add(ry, ry, 0, 2.0e5);
                for (a, b, v) in [
                    (x, ry, 3.0e6),
                    (ry, x, 3.0e6),
                    (y, rx, -3.0e6),
                    (rx, y, -3.0e6),
                ] {
                    add(a, b, 0, v);
                }
                for d in [x, y] {
                    add(d, d, 1, 2.0 + i as f64);
                    add(d, d, 2, 80.0);
                    add(d, d, 4, 1e5);
                }
                for d in [rx, ry] {
                    add(d, d, 1, 1e-3);
                    add(d, d, 2, 0.01);
                }
                add(rx, ry, 3, 4e-3);
                add(ry, rx, 3, -4e-3);
                if i + 1 < nodes {
                    for d in 0..4 {
                        let (a, b) = (4 * i + d, 4 * (i + 1) + d);
                        let kk = if d < 2 { 5.0e7 } else { 1.0e5 };
                        add(a, b, 0, -kk);
                        add(b, a, 0, -kk);
                        add(a, a, 0, kk);
                        add(b, b, 0, kk);
                    }
                }
            }
            parts
                .iter()
                .enumerate()
                .filter(|(_, v)| v.iter().any(|&x| x != 0.0))
                .map(|(t, v)| GroupEntry {
                    row: t / n,
                    col: t % n,
                    stiffness: v[0],
                    mass: v[1],
                    damping: v[2],
                    gyroscopic: v[3],
                    hysteretic: v[4],
                })
                .collect::<Vec<_>>()
        };
        let pairs: Vec<(usize, usize, f64)> = (0..nodes)
            .flat_map(|i| [(4 * i, 4 * i + 1, 1.0), (4 * i + 3, 4 * i + 2, -1.0)])
            .collect();
        let entries = chain(0.0);
        let beta = 0.3;
        let form =
            PoleResidue::new_split(n, &entries, beta, &pairs).expect("an axisymmetric group");
        assert!(form.backward_error() < 1e-13, "{}", form.backward_error());
        let rows: Vec<usize> = (0..n).collect();
        for w in [50.0, 3.0e3, 7.0e3, 1.2e4, 4.0e4] {
            let mut dense = Mat::<c64>::zeros(n, n);
            for e in &entries {
                dense[(e.row, e.col)] += e.dynamic_stiffness(w, beta * w);
            }
            let load: Vec<c64> = (0..n)
                .map(|a| c64::new(a as f64 - 2.0, 0.5 * a as f64))
                .collect();
            let mut b = Mat::<c64>::from_fn(n, 1, |i, _| load[i]);
            use faer::linalg::solvers::Solve;
            dense.partial_piv_lu().solve_in_place(b.as_mut());
            let mut x = load.clone();
            let mut modal = Vec::new();
            assert!(form.solve_in_place(w, &mut x, 1, &rows, &mut modal));
            let scale = (0..n).map(|i| b[(i, 0)].norm()).fold(0.0, f64::max);
            for a in 0..n {
                assert!((x[a] - b[(a, 0)]).norm() <= 1e-11 * scale, "w {w} row {a}");
            }
            // Few rows (one dot product each) give the same bits as all rows.
            let mut y = load.clone();
            assert!(form.solve_in_place(w, &mut y, 1, &[1, 6], &mut modal));
            assert_eq!((y[1], y[6]), (x[1], x[6]));
        }
        // The wrong sign of the rotations, or an anisotropic support: no split.
        let flipped: Vec<_> = pairs
            .iter()
            .map(|&(p, q, s)| (p, q, if p % 4 == 3 { -s } else { s }))
            .collect();
        assert!(PoleResidue::new_split(n, &entries, beta, &flipped).is_none());
        let anisotropic = chain(1e6);
        assert!(PoleResidue::new_split(n, &anisotropic, beta, &pairs).is_none());
        assert!(PoleResidue::new(n, &anisotropic, beta).is_some());
    }
}
