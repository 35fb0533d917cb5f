//! Floquet multipliers of a linear time-periodic system with rank-one time-varying terms,
//! by the monodromy matrix and by Hill's method.
//!
//! ```text
//!   dz/dt = A(t) z,   A(t) = A_0 + sum_j b_j ( k_j(t) c_j^T + d_j(t) v_j^T ),   A(t + T) = A(t)
//! ```
//!
//! Each channel j is one non-linear coordinate (a gear mesh): c_j^T z and v_j^T z are its
//! displacement and velocity, b_j is where its force enters, and k_j(t), d_j(t) are the
//! linearised stiffness and damping of its law beyond what A_0 already holds. They are
//! piecewise constant over the period ([`Segment`]s): exact for a dead zone, whose
//! derivative jumps only where the mesh crosses a gap edge.
//!
//! Monodromy: Phi = exp(A_S tau_S) ... exp(A_1 tau_1) (each segment's exponential by
//! [`super::expm::expm_in`]); the multipliers are its eigenvalues, mu = exp(lambda T). Where
//! a segment's stiffness varies linearly, A(t) = A_m + (t - t_m) A', its exponent is the
//! fourth-order Magnus one, Omega = tau A_m - (tau^3 / 12) [A_m, A'] (Blanes, Casas, Oteo &
//! Ros 2009, eq. 253 with two Gauss points; exact for constant A).
//!
//! Hill (Hill 1886; for harmonic balance: Lazarus & Thomas 2010, C. R. Mecanique 338; Krack
//! & Gross 2019 ch. 5): with z = exp(lambda t) sum_{k=-K..K} Z_k exp(i k w t) the exponents
//! are the eigenvalues of the truncated Hill matrix
//!
//! ```text
//!   H_{kl} = delta_kl (A_0 - i k w I) + sum_j b_j ( K_j[k-l] c_j^T + D_j[k-l] v_j^T ),
//!   K_j[n] = (1/T) int_0^T k_j(t) exp(-i n w t) dt
//! ```
//!
//! (Fourier coefficients of the piecewise-constant coefficients, in closed form). Of its
//! d (2K+1) eigenvalues the d whose eigenvectors carry the largest share of their norm in
//! the central block k = 0 are the Floquet exponents (Lazarus & Thomas's criterion): the
//! others are copies shifted by multiples of i w, most distorted by the truncation.

use faer::{c64, Mat};
use num_complex::Complex64;

use super::expm::{expm_in, mul_into, ExpmWorkspace};
use super::StabilityError;

/// Eigenvalues of a small real matrix (the state matrix of a time-invariant point or a
/// monodromy matrix), each complex pair as exact conjugates with the positive imaginary part
/// first: [`super::eigenvalues::real_eigenvalues`], with faer's general solver where its QR
/// iteration does not converge. `what` names the matrix in the error.
fn eigenvalues(m: &Mat<f64>, what: &'static str) -> Result<Vec<Complex64>, StabilityError> {
    if let Some(values) = super::eigenvalues::real_eigenvalues(m.nrows(), |i, j| m[(i, j)]) {
        return Ok(values);
    }
    let values = m
        .eigenvalues()
        .map_err(|_| StabilityError::Numerics(what))?;
    Ok(values.iter().map(|z| Complex64::new(z.re, z.im)).collect())
}

/// One non-linear coordinate of the system: its force input and its observations.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// b_j: where the force of the law enters dz/dt (length d).
    pub input: Vec<f64>,
    /// c_j: the coordinate's displacement is c_j . z.
    pub displacement: Vec<f64>,
    /// v_j: the coordinate's velocity is v_j . z.
    pub velocity: Vec<f64>,
}

/// A part of the period on which every channel's damping is constant and its stiffness
/// linear in time (constant for a dead zone; a time-varying mesh stiffness is cut into
/// short segments).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Duration (s).
    pub duration_s: f64,
    /// k_j at the middle of this segment, per channel (units of the law: N/m for a mesh).
    pub stiffness: Vec<f64>,
    /// dk_j/dt on this segment, per channel (N/(m s)); empty or zeros: constant.
    pub stiffness_slope: Vec<f64>,
    /// d_j on this segment, per channel (N s/m for a mesh).
    pub damping: Vec<f64>,
}

/// A linear time-periodic system (see the module doc).
#[derive(Debug, Clone)]
pub struct PeriodicSystem {
    /// A_0 (d x d).
    pub base: Mat<f64>,
    pub channels: Vec<Channel>,
    /// Segments in time order from t = 0; their durations sum to the period.
    pub segments: Vec<Segment>,
}

impl PeriodicSystem {
    /// State dimension d.
    pub fn dimension(&self) -> usize {
        self.base.nrows()
    }

    /// Period T (s): the sum of the segment durations.
    pub fn period_s(&self) -> f64 {
        self.segments.iter().map(|s| s.duration_s).sum()
    }

    /// A at the middle of one segment.
    fn segment_matrix(&self, seg: &Segment) -> Mat<f64> {
        let mut a = self.base.clone();
        self.add_channels(&mut a, &seg.stiffness, &seg.damping);
        a
    }

    /// dA/dt on one segment, if the stiffness of a channel varies on it.
    fn segment_slope(&self, seg: &Segment) -> Option<Mat<f64>> {
        if seg.stiffness_slope.iter().all(|&s| s == 0.0) {
            return None;
        }
        let d = self.dimension();
        let mut a = Mat::<f64>::zeros(d, d);
        self.add_channels(
            &mut a,
            &seg.stiffness_slope,
            &vec![0.0; self.channels.len()],
        );
        Some(a)
    }

    /// a += sum_j b_j (k_j c_j^T + c_j v_j^T).
    fn add_channels(&self, a: &mut Mat<f64>, stiffness: &[f64], damping: &[f64]) {
        let d = self.dimension();
        for (j, ch) in self.channels.iter().enumerate() {
            let (k, c) = (stiffness[j], damping[j]);
            if k == 0.0 && c == 0.0 {
                continue;
            }
            for r in 0..d {
                let b = ch.input[r];
                if b == 0.0 {
                    continue;
                }
                for col in 0..d {
                    a[(r, col)] += b * (k * ch.displacement[col] + c * ch.velocity[col]);
                }
            }
        }
    }

    fn check(&self) -> Result<(), StabilityError> {
        let d = self.dimension();
        let bad = |what: &str| Err(StabilityError::Input(what.to_string()));
        if self.base.ncols() != d || d == 0 {
            return bad("the base matrix must be square and non-empty");
        }
        for ch in &self.channels {
            if ch.input.len() != d || ch.displacement.len() != d || ch.velocity.len() != d {
                return bad("channel vectors must have the state dimension");
            }
        }
        let m = self.channels.len();
        if self.segments.is_empty() {
            return bad("at least one segment is needed");
        }
        for s in &self.segments {
            if s.stiffness.len() != m
                || s.damping.len() != m
                || !(s.stiffness_slope.is_empty() || s.stiffness_slope.len() == m)
            {
                return bad("every segment needs one coefficient per channel");
            }
            if !(s.duration_s.is_finite() && s.duration_s >= 0.0) {
                return bad("segment durations must be finite and >= 0");
            }
        }
        if !(self.period_s() > 0.0) {
            return bad("the period must be > 0");
        }
        Ok(())
    }

    /// The monodromy matrix Phi(T) (state transition over one period from t = 0).
    pub fn monodromy(&self) -> Result<Mat<f64>, StabilityError> {
        self.check()?;
        self.product(&self.segments)
    }

    /// The state transition over `segments` in order (then the saltation of the jump from the
    /// last back to the first).
    fn product(&self, segments: &[Segment]) -> Result<Mat<f64>, StabilityError> {
        let d = self.dimension();
        let mut phi = Mat::<f64>::identity(d, d);
        // The exponentials' and the product's buffers, reused over the segments.
        let mut ws = ExpmWorkspace::new(d);
        let mut product = Mat::<f64>::zeros(d, d);
        let mut previous: Option<&Segment> = None;
        let mut first: Option<&Segment> = None;
        for seg in segments {
            if seg.duration_s == 0.0 {
                continue;
            }
            if let Some(before) = previous {
                self.apply_saltation(before, seg, &mut phi);
            }
            let tau = seg.duration_s;
            let mut a = self.segment_matrix(seg);
            if let Some(slope) = self.segment_slope(seg) {
                let commutator = &a * &slope - &slope * &a;
                a = a * faer::Scale(tau) - commutator * faer::Scale(tau * tau * tau / 12.0);
            } else {
                a *= faer::Scale(tau);
            }
            let e = expm_in(&a, &mut ws).ok_or(StabilityError::Numerics(
                "matrix exponential of a segment failed",
            ))?;
            mul_into(&mut product, e, &phi);
            std::mem::swap(&mut phi, &mut product);
            previous = Some(seg);
            first.get_or_insert(seg);
        }
        // A jump at t = 0 = T (conjugating the monodromy leaves its eigenvalues).
        if let (Some(last), Some(first)) = (previous, first) {
            self.apply_saltation(last, first, &mut phi);
        }
        Ok(phi)
    }

    /// Saltation at a boundary where a channel's damping jumps from `before` to `after`:
    /// the state derivative jumps by input (c_after - c_before) p' on the surface p = const,
    /// and the saltation matrix I + (f+ - f-) grad(p)^T / p' = I + (c_after - c_before) input
    /// displacement^T (p' cancels). Stiffness changes need none: the force is continuous.
    fn apply_saltation(&self, before: &Segment, after: &Segment, phi: &mut Mat<f64>) {
        for (j, ch) in self.channels.iter().enumerate() {
            let jump = after.damping[j] - before.damping[j];
            if jump == 0.0 {
                continue;
            }
            // phi <- (I + jump input displacement^T) phi.
            let d = self.dimension();
            let row: Vec<f64> = (0..d)
                .map(|col| (0..d).map(|k| ch.displacement[k] * phi[(k, col)]).sum())
                .collect();
            for r in 0..d {
                let b = ch.input[r] * jump;
                if b == 0.0 {
                    continue;
                }
                for col in 0..d {
                    phi[(r, col)] += b * row[col];
                }
            }
        }
    }

    /// The one matrix A of a system that is time-invariant over the period (every segment of
    /// non-zero duration with the same stiffness and damping, none varying): then
    /// Phi = exp(A T). None otherwise.
    fn time_invariant(&self) -> Option<&Segment> {
        let mut active = self.segments.iter().filter(|s| s.duration_s > 0.0);
        let first = active.next()?;
        let constant = |s: &Segment| s.stiffness_slope.iter().all(|&v| v == 0.0);
        (constant(first)
            && active.all(|s| {
                constant(s) && s.stiffness == first.stiffness && s.damping == first.damping
            }))
        .then_some(first)
    }

    /// The segments from the second on, the first merged into the last, when the two have the
    /// same constant coefficients (the period's start t = 0 inside one contact state: no
    /// kink there): exp(A tau_1) and exp(A tau_S) commute, so the cyclic shift of the product
    /// is exp(A (tau_S + tau_1)) ... exp(A_2 tau_2), the monodromy from t = tau_1, similar to
    /// Phi (same eigenvalues) with one exponential less. None otherwise.
    fn wrapped(&self) -> Option<Vec<Segment>> {
        let active: Vec<&Segment> = self
            .segments
            .iter()
            .filter(|s| s.duration_s > 0.0)
            .collect();
        let (first, last) = (active.first()?, active.last()?);
        let constant = |s: &Segment| s.stiffness_slope.iter().all(|&v| v == 0.0);
        if active.len() < 3
            || !constant(first)
            || !constant(last)
            || first.stiffness != last.stiffness
            || first.damping != last.damping
        {
            return None;
        }
        let mut out: Vec<Segment> = active[1..].iter().map(|s| (*s).clone()).collect();
        if let Some(merged) = out.last_mut() {
            merged.duration_s += first.duration_s;
        }
        Some(out)
    }

    /// Floquet multipliers from the eigenvalues of the monodromy matrix.
    ///
    /// A system that is time-invariant over the period (a mesh in permanent contact with a
    /// constant stiffness, no bearing in contact: most points of a sweep) has
    /// Phi = exp(A T), whose eigenvalues are exp(lambda T) of A's: these are taken without
    /// forming the exponential (a third of the cost), each conjugate pair as exact
    /// conjugates with the positive imaginary part first, as the real Schur form of Phi
    /// gives them. Otherwise the product is started after the first segment where that
    /// saves an exponential (see `wrapped`).
    pub fn multipliers_monodromy(&self) -> Result<Vec<Complex64>, StabilityError> {
        self.check()?;
        let out: Vec<Complex64> = if let Some(seg) = self.time_invariant() {
            let t = self.period_s();
            let values = eigenvalues(
                &self.segment_matrix(seg),
                "eigenvalues of the system matrix",
            )?;
            let mut out = Vec::with_capacity(values.len());
            let mut i = 0;
            while i < values.len() {
                let lambda = values[i];
                let mu = (lambda * t).exp();
                let pair = lambda.im != 0.0
                    && values
                        .get(i + 1)
                        .is_some_and(|z| z.re == lambda.re && z.im == -lambda.im);
                if pair {
                    let upper = if mu.im >= 0.0 { mu } else { mu.conj() };
                    out.push(upper);
                    out.push(upper.conj());
                    i += 2;
                } else {
                    out.push(mu);
                    i += 1;
                }
            }
            out
        } else {
            let phi = match self.wrapped() {
                Some(segments) => self.product(&segments)?,
                None => self.monodromy()?,
            };
            eigenvalues(&phi, "eigenvalues of the monodromy matrix")?
        };
        if out.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
            return Err(StabilityError::Numerics("non-finite Floquet multiplier"));
        }
        Ok(out)
    }

    /// [`Self::multipliers_monodromy`] always through the monodromy matrix: the reference of
    /// its time-invariant shortcut in tests.
    #[doc(hidden)]
    pub fn multipliers_of_monodromy_matrix(&self) -> Result<Vec<Complex64>, StabilityError> {
        let values = self
            .monodromy()?
            .eigenvalues()
            .map_err(|_| StabilityError::Numerics("eigenvalues of the monodromy matrix"))?;
        Ok(values.iter().map(|z| Complex64::new(z.re, z.im)).collect())
    }

    /// Two-sided Fourier coefficients X[n], n = -2K..2K, of a piecewise-linear function
    /// with middle value and slope `value(seg)` on each segment, at fundamental w = 2 pi / T.
    fn coefficients(
        &self,
        harmonics: usize,
        value: impl Fn(&Segment) -> (f64, f64),
    ) -> Vec<Complex64> {
        let t = self.period_s();
        let w = 2.0 * std::f64::consts::PI / t;
        let count = 4 * harmonics + 1;
        let mut out = vec![Complex64::new(0.0, 0.0); count];
        let mut start = 0.0;
        for seg in &self.segments {
            let (v, slope) = value(seg);
            let end = start + seg.duration_s;
            let mid = 0.5 * (start + end);
            if v != 0.0 || slope != 0.0 {
                for (idx, o) in out.iter_mut().enumerate() {
                    let n = idx as f64 - 2.0 * harmonics as f64;
                    *o += if n == 0.0 {
                        // The slope term is odd about the middle.
                        Complex64::new(v * seg.duration_s / t, 0.0)
                    } else {
                        // (1/T) int_a^b (v + s (t - m)) e^{-i n w t} dt with, for x = n w,
                        // int e^{-ixt} = (e^{-ixa} - e^{-ixb}) / (ix) and, by parts,
                        // int (t - m) e^{-ixt} = [(t - m) e^{-ixt}]_b^a / (ix) + (e^{-ixb} - e^{-ixa}) / x^2.
                        let x = n * w;
                        let ea = Complex64::from_polar(1.0, -x * start);
                        let eb = Complex64::from_polar(1.0, -x * end);
                        let ix = Complex64::new(0.0, x);
                        let constant = (ea - eb) / ix;
                        let linear =
                            ((ea * (start - mid)) - (eb * (end - mid))) / ix + (eb - ea) / (x * x);
                        (constant * v + linear * slope) / t
                    };
                }
            }
            start = end;
        }
        out
    }

    /// Floquet multipliers by Hill's method with harmonics -K..K of the perturbation (see
    /// the module doc). Dense complex eigen-solution of size d (2K+1): for checks and small
    /// systems.
    pub fn multipliers_hill(&self, harmonics: usize) -> Result<Vec<Complex64>, StabilityError> {
        self.check()?;
        let d = self.dimension();
        let blocks = 2 * harmonics + 1;
        let size = d * blocks;
        let t = self.period_s();
        let w = 2.0 * std::f64::consts::PI / t;
        let k_coef: Vec<Vec<Complex64>> = (0..self.channels.len())
            .map(|j| {
                self.coefficients(harmonics, |s| {
                    (
                        s.stiffness[j],
                        s.stiffness_slope.get(j).copied().unwrap_or(0.0),
                    )
                })
            })
            .collect();
        let d_coef: Vec<Vec<Complex64>> = (0..self.channels.len())
            .map(|j| self.coefficients(harmonics, |s| (s.damping[j], 0.0)))
            .collect();
        let mut h = Mat::<c64>::zeros(size, size);
        for kb in 0..blocks {
            let k = kb as f64 - harmonics as f64;
            for r in 0..d {
                for c in 0..d {
                    h[(kb * d + r, kb * d + c)] = c64::new(self.base[(r, c)], 0.0);
                }
                h[(kb * d + r, kb * d + r)] -= c64::new(0.0, k * w);
            }
            for lb in 0..blocks {
                let shift = kb as isize - lb as isize + 2 * harmonics as isize;
                for (j, ch) in self.channels.iter().enumerate() {
                    let kc = k_coef[j][shift as usize];
                    let dc = d_coef[j][shift as usize];
                    if kc.norm() == 0.0 && dc.norm() == 0.0 {
                        continue;
                    }
                    for r in 0..d {
                        if ch.input[r] == 0.0 {
                            continue;
                        }
                        for c in 0..d {
                            let v = (kc * ch.displacement[c] + dc * ch.velocity[c]) * ch.input[r];
                            h[(kb * d + r, lb * d + c)] += c64::new(v.re, v.im);
                        }
                    }
                }
            }
        }
        let (values, vectors) = crate::linalg::complex_eigen(&h)
            .map_err(|_| StabilityError::Numerics("eigenvalues of the Hill matrix"))?;
        // Central share of each eigenvector's norm.
        let mut share: Vec<(f64, usize)> = (0..size)
            .map(|e| {
                let total: f64 = (0..size).map(|i| vectors[(i, e)].norm_sqr()).sum();
                let central: f64 = (harmonics * d..(harmonics + 1) * d)
                    .map(|i| vectors[(i, e)].norm_sqr())
                    .sum();
                (if total > 0.0 { central / total } else { 0.0 }, e)
            })
            .collect();
        share.sort_by(|a, b| b.0.total_cmp(&a.0));
        // Most central first; a candidate that is an already accepted exponent shifted by
        // k i w (k != 0) is a copy of it, not a new exponent. This matters at -1: the two
        // copies a +- i w / 2 of a period-doubling exponent are equally central.
        let mut accepted: Vec<Complex64> = Vec::with_capacity(d);
        for &(_, e) in &share {
            if accepted.len() == d {
                break;
            }
            let lambda = Complex64::new(values[e].re, values[e].im);
            let copy = accepted.iter().any(|a| {
                let k = ((lambda.im - a.im) / w).round();
                k != 0.0 && (lambda - a - Complex64::new(0.0, k * w)).norm() <= 1e-3 * w
            });
            if !copy {
                accepted.push(lambda);
            }
        }
        if accepted.len() < d {
            return Err(StabilityError::Numerics(
                "Hill's method found fewer distinct exponents than states",
            ));
        }
        Ok(accepted.iter().map(|l| (l * t).exp()).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::super::Floquet;
    use super::*;

    /// A damped oscillator x'' + 2 zeta w x' + w^2 (1 + eps s(t)) x = 0 in the state
    /// z = [w x, x'], s(t) = -1 on the first `fraction` of the period (a dead-zone-like loss
    /// of stiffness), 0 elsewhere.
    fn oscillator(w: f64, zeta: f64, eps: f64, fraction: f64, period: f64) -> PeriodicSystem {
        let base = Mat::from_fn(2, 2, |i, j| match (i, j) {
            (0, 1) => w,
            (1, 0) => -w,
            (1, 1) => -2.0 * zeta * w,
            _ => 0.0,
        });
        PeriodicSystem {
            base,
            channels: vec![Channel {
                input: vec![0.0, -1.0],
                displacement: vec![1.0 / w, 0.0],
                velocity: vec![0.0, 1.0],
            }],
            segments: vec![
                Segment {
                    duration_s: fraction * period,
                    stiffness: vec![-eps * w * w],
                    stiffness_slope: Vec::new(),
                    damping: vec![0.0],
                },
                Segment {
                    duration_s: (1.0 - fraction) * period,
                    stiffness: vec![0.0],
                    stiffness_slope: Vec::new(),
                    damping: vec![0.0],
                },
            ],
        }
    }

    #[test]
    fn time_invariant_system_has_the_multipliers_of_its_eigenvalues() {
        let (w, zeta, t) = (7.0, 0.05, 0.37);
        let sys = oscillator(w, zeta, 0.0, 0.3, t);
        let wd = w * (1.0f64 - zeta * zeta).sqrt();
        let lambda = Complex64::new(-zeta * w, wd);
        let expected = (lambda * t).exp();
        for mu in sys.multipliers_monodromy().unwrap() {
            let target = if mu.im >= 0.0 {
                expected
            } else {
                expected.conj()
            };
            assert!((mu - target).norm() < 1e-13, "{mu} vs {target}");
        }
        for mu in sys.multipliers_hill(4).unwrap() {
            let target = if mu.im >= 0.0 {
                expected
            } else {
                expected.conj()
            };
            assert!((mu - target).norm() < 1e-10, "{mu} vs {target}");
        }
    }

    /// The time-invariant shortcut (exp of A's eigenvalues) against the eigenvalues of the
    /// monodromy matrix exp(A T) formed by scaling and squaring, on three coupled damped
    /// oscillators with gyroscopic-like skew coupling (complex pairs) and an overdamped mode
    /// (real multipliers), the period cut in three equal segments.
    #[test]
    fn time_invariant_shortcut_matches_the_monodromy_matrix() {
        let d = 6;
        let base = Mat::from_fn(d, d, |i, j| {
            let (w, zeta) = ([3.0, 7.5, 2.0][i / 2], [0.02, 0.05, 1.6][i / 2]);
            let coupling = 0.3 * ((i * 7 + j * 3) as f64).sin();
            match (i % 2, j) {
                (0, j) if j == i + 1 => w,
                (1, j) if j + 1 == i => -w,
                (1, j) if j == i => -2.0 * zeta * w,
                (1, j) if j % 2 == 1 && j / 2 != i / 2 => coupling,
                _ => 0.0,
            }
        });
        let channel = Channel {
            input: (0..d)
                .map(|i| if i % 2 == 1 { -0.2 } else { 0.0 })
                .collect(),
            displacement: (0..d).map(|i| if i % 2 == 0 { 1.0 } else { 0.0 }).collect(),
            velocity: vec![0.0; d],
        };
        let segment = |tau: f64| Segment {
            duration_s: tau,
            stiffness: vec![0.7],
            stiffness_slope: vec![0.0],
            damping: vec![0.0],
        };
        for period in [0.4, 1.3, 9.0] {
            let sys = PeriodicSystem {
                base: base.clone(),
                channels: vec![channel.clone()],
                segments: vec![segment(period / 3.0); 3],
            };
            assert!(sys.time_invariant().is_some());
            let fast = Floquet::from_multipliers(sys.multipliers_monodromy().unwrap());
            let full = Floquet::from_multipliers(sys.multipliers_of_monodromy_matrix().unwrap());
            // The multipliers of one period differ by the exponential's round-off.
            for (a, b) in fast.multipliers.iter().zip(&full.multipliers) {
                assert!(
                    (a - b).norm() <= 1e-12 * full.max_modulus,
                    "T = {period}: {a} vs {b}"
                );
            }
            assert!(
                (fast.critical - full.critical).norm() <= 1e-12 * full.max_modulus,
                "T = {period}: critical {} vs {}",
                fast.critical,
                full.critical
            );
            assert_eq!(fast.stable, full.stable);
            assert_eq!(fast.crossing(), full.crossing());
        }
        // A stiffness that changes over the period is not time-invariant.
        let mut sys = PeriodicSystem {
            base,
            channels: vec![channel],
            segments: vec![segment(0.5), segment(0.5)],
        };
        sys.segments[1].stiffness[0] = 0.0;
        assert!(sys.time_invariant().is_none());
    }

    /// A period that starts inside a contact state (gap in the middle, with a damper taken
    /// out there: saltations at both edges): the multipliers of the product started after the
    /// first segment, with the first merged into the last, are those of Phi from t = 0.
    #[test]
    fn merged_first_and_last_segments_keep_the_multipliers() {
        let (w, zeta, t) = (1.0f64, 0.03, 2.9);
        let mut sys = oscillator(w, zeta, 0.6, 0.3, t);
        let contact = sys.segments[1].clone();
        sys.segments[0].damping = vec![-0.02];
        let mut head = contact.clone();
        head.duration_s = 0.25 * t;
        let mut tail = contact;
        tail.duration_s = 0.45 * t;
        sys.segments[0].duration_s = 0.3 * t;
        sys.segments = vec![head, sys.segments[0].clone(), tail];
        assert_eq!(sys.wrapped().map(|s| s.len()), Some(2));
        let key = |z: &Complex64| (z.re, z.im);
        let mut fast = sys.multipliers_monodromy().unwrap();
        let mut full = sys.multipliers_of_monodromy_matrix().unwrap();
        fast.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
        full.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
        for (a, b) in fast.iter().zip(&full) {
            assert!((a - b).norm() < 1e-13, "{a} vs {b}");
        }
        // Liouville with the saltations: det Phi = exp(trace A T) times the jumps' factors.
        let det = fast.iter().fold(Complex64::new(1.0, 0.0), |a, b| a * b);
        let full_det = full.iter().fold(Complex64::new(1.0, 0.0), |a, b| a * b);
        assert!((det - full_det).norm() < 1e-13 * full_det.norm());
    }

    /// Parametric resonance: w = the excitation frequency / 2 is unstable for a modulation
    /// depth well above 4 zeta; Hill converges to the monodromy's multipliers.
    #[test]
    fn hill_converges_to_the_monodromy_multipliers() {
        let (w, eps) = (1.0f64, 0.4f64);
        // Excitation at twice the mean-stiffness frequency w sqrt(1 - eps / 2).
        let t = std::f64::consts::PI / (w * (1.0 - 0.5 * eps).sqrt());
        let sys = oscillator(w, 0.01, eps, 0.5, t);
        let mut exact = sys.multipliers_monodromy().unwrap();
        let max = exact.iter().map(|z| z.norm()).fold(0.0, f64::max);
        assert!(
            max > 1.0,
            "principal parametric resonance must be unstable: {max}"
        );
        // The product of the multipliers is exp(trace A T) (Liouville): -2 zeta w T here.
        let det = exact.iter().fold(Complex64::new(1.0, 0.0), |a, b| a * b);
        assert!((det.re - (-0.02 * t).exp()).abs() < 1e-12 && det.im.abs() < 1e-12);
        let key = |z: &Complex64| (z.re, z.im);
        exact.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
        let mut last = f64::INFINITY;
        for harmonics in [8, 32, 128] {
            let mut hill = sys.multipliers_hill(harmonics).unwrap();
            hill.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
            let err = exact
                .iter()
                .zip(&hill)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            // The jumps of the coefficient make Hill converge like 1/K.
            assert!(
                err < last,
                "K = {harmonics}: {err} did not improve on {last}"
            );
            last = err;
        }
        assert!(
            last < 1e-2,
            "Hill with K = 128 is {last} from the monodromy"
        );
    }
}
