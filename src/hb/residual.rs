//! Harmonic-balance residual and its exact alternating frequency-time (AFT) Jacobian.
//!
//! ```text
//! R_k = Q_k + alpha_k G_k(Q) - q_lin_k,   k = 0..H,   G = sum_e G_e     (cf. thesis eq. 3.20)
//! ```
//!
//! over the m coordinates q (a mesh's p), G_e the correction force of non-linear element e
//! ([`super::element`]; exact harmonics for piecewise-linear laws). Where sampled, G_k is
//! obtained by AFT (Cameron & Griffin 1989; as in NLvib, Krack & Gross 2019): q_j(t_n) from
//! the coefficients by inverse FFT at N samples, g(q_j(t_n)) from the law, G_k by forward FFT. The Jacobian is that of the same discrete map: with
//! Gamma_n = (1/N) sum_s dg/dp(t_s) exp(-i n theta_s) the two-sided coefficients of the
//! sampled dg/dp(t), and dP_l = a + i b,
//!
//! ```text
//! dG_0 = Gamma_0 dP_0 + sum_l Re( conj(Gamma_l) dP_l ),
//! dG_k = 2 Gamma_k dP_0 + sum_l ( Gamma_{k-l} dP_l + Gamma_{k+l} conj(dP_l) ),
//! ```
//!
//! a Toeplitz (k-l) plus Hankel (k+l) structure, so one extra FFT (of dg/dp, packed with g
//! into the same complex FFT) gives the whole (2H+1)^2 block in O((2H+1)^2) instead of
//! O(N (2H+1)^2). It is exact for the discrete residual (indices mod N), not an
//! approximation, provided N >= 2 (2H+1) which is enforced.
//!
//! Why N = next power of two >= 16 (H+1) by default: the dead zone makes g(t) non-smooth
//! where contact is lost, and sixteen samples per highest harmonic keep aliasing of its
//! spectrum into harmonics 0..H well below the truncation error (see fourier.rs).
//!
//! At k = 0 everything is real: only Re R_0 is an equation, the imaginary parts of
//! alpha_0 and p_lin_0 must be zero to round-off (checked) and are ignored.

use num_complex::Complex64;

use super::element::{ElementOutput, ElementScratch, MeshContact, NonlinearElement};
use super::fourier;
use super::homotopy::HomotopyBuffers;
use super::HbError;
use crate::linalg::DenseLu;

/// The non-linear algebraic problem of one speed point.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicProblem {
    /// Highest harmonic H (harmonics 0..H are balanced).
    pub harmonics: usize,
    /// The non-linear elements acting on the m condensed coordinates (for gear meshes: mesh
    /// j on coordinate j).
    pub elements: Vec<NonlinearElement>,
    /// Fundamental w (rad/s) of the periodic response.
    pub fundamental_rad_s: f64,
    /// Condensed receptance alpha_k (m/N), one m x m row-major matrix per harmonic 0..H.
    pub receptance: Vec<Vec<Complex64>>,
    /// Linear response q_lin_k (m) of the coordinates, one m-vector per harmonic 0..H.
    pub linear_response: Vec<Vec<Complex64>>,
    /// Number N of time samples per period in the AFT evaluation (>= 2 (2H+1)).
    pub time_samples: usize,
}

impl HarmonicProblem {
    /// Builds and validates a problem with the default sample count
    /// [`fourier::default_sample_count`].
    pub fn new(
        harmonics: usize,
        elements: Vec<NonlinearElement>,
        fundamental_rad_s: f64,
        receptance: Vec<Vec<Complex64>>,
        linear_response: Vec<Vec<Complex64>>,
    ) -> Result<Self, HbError> {
        let problem = Self {
            harmonics,
            elements,
            fundamental_rad_s,
            receptance,
            linear_response,
            time_samples: fourier::default_sample_count(harmonics),
        };
        problem.validate()?;
        Ok(problem)
    }

    /// Same problem with another AFT sample count (validated).
    pub fn with_time_samples(mut self, time_samples: usize) -> Result<Self, HbError> {
        self.time_samples = time_samples;
        self.validate()?;
        Ok(self)
    }

    /// Number of condensed non-linear coordinates m.
    pub fn coordinate_count(&self) -> usize {
        self.linear_response.first().map_or(0, Vec::len)
    }

    /// Number of real unknowns m (2H+1).
    pub fn unknown_count(&self) -> usize {
        self.coordinate_count() * fourier::coefficient_count(self.harmonics)
    }

    /// The gear-mesh elements, in the order of the elements.
    pub fn meshes(&self) -> impl Iterator<Item = &MeshContact> {
        self.elements.iter().filter_map(NonlinearElement::as_mesh)
    }

    /// The `index`-th gear-mesh element.
    pub fn mesh(&self, index: usize) -> Option<&MeshContact> {
        self.meshes().nth(index)
    }

    /// Checks dimensions, finiteness, elements, w > 0, real harmonic-0 data and
    /// N >= 2 (2H+1).
    pub fn validate(&self) -> Result<(), HbError> {
        let m = self.coordinate_count();
        if m == 0 {
            return Err(HbError::NoCoordinate);
        }
        let h = self.harmonics;
        for (e, element) in self.elements.iter().enumerate() {
            element.validate(e, m, h)?;
        }
        let w = self.fundamental_rad_s;
        if !(w.is_finite() && w > 0.0) {
            return Err(HbError::OutOfRange {
                what: "fundamental_rad_s".into(),
                value: w,
                reason: "the fundamental must be finite and > 0 rad/s".into(),
            });
        }
        let min_samples = 2 * fourier::coefficient_count(h);
        if self.time_samples < min_samples {
            return Err(HbError::OutOfRange {
                what: "time_samples".into(),
                value: self.time_samples as f64,
                reason: format!("need at least 2 (2H+1) = {min_samples} samples per period"),
            });
        }
        check_len("receptance (harmonics 0..H)", h + 1, self.receptance.len())?;
        check_len(
            "linear_response (harmonics 0..H)",
            h + 1,
            self.linear_response.len(),
        )?;
        for k in 0..=h {
            // Names are formatted only on failure: validation runs once per speed point.
            if self.receptance[k].len() != m * m {
                check_len(
                    &format!("receptance[{k}] (m x m)"),
                    m * m,
                    self.receptance[k].len(),
                )?;
            }
            if self.linear_response[k].len() != m {
                check_len(
                    &format!("linear_response[{k}]"),
                    m,
                    self.linear_response[k].len(),
                )?;
            }
            if let Some(index) = first_non_finite(&self.receptance[k]) {
                return Err(HbError::NonFinite {
                    what: format!("receptance[{k}]"),
                    index,
                });
            }
            if let Some(index) = first_non_finite(&self.linear_response[k]) {
                return Err(HbError::NonFinite {
                    what: format!("linear_response[{k}]"),
                    index,
                });
            }
        }
        check_real("receptance", &self.receptance[0])?;
        check_real("linear_response", &self.linear_response[0])?;
        Ok(())
    }

    /// The part of [`Self::validate`] that guards indexing (no finiteness or physics
    /// checks), cheap enough for every residual evaluation: O(H + elements) comparisons.
    pub fn check_dimensions(&self) -> Result<(), HbError> {
        let m = self.coordinate_count();
        if m == 0 {
            return Err(HbError::NoCoordinate);
        }
        let h = self.harmonics;
        check_len("receptance (harmonics 0..H)", h + 1, self.receptance.len())?;
        check_len(
            "linear_response (harmonics 0..H)",
            h + 1,
            self.linear_response.len(),
        )?;
        for k in 0..=h {
            if self.receptance[k].len() != m * m || self.linear_response[k].len() != m {
                return self.validate();
            }
        }
        let min_samples = 2 * fourier::coefficient_count(h);
        if self.time_samples < min_samples {
            return self.validate();
        }
        let nh = fourier::coefficient_count(h);
        let bad_element = self.elements.iter().any(|e| {
            e.coordinates().iter().any(|&c| c >= m)
                || e.as_mesh().is_some_and(|mesh| {
                    mesh.has_varying_stiffness() && mesh.stiffness_variation_n_per_m.len() != nh
                })
        });
        if bad_element {
            return self.validate();
        }
        Ok(())
    }

    /// Real coefficient vector of the linear solution Q = q_lin (coordinate-major layout), the
    /// exact solution when g = 0 and the default starting guess.
    pub fn linear_coeffs(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.unknown_count()];
        self.write_linear_coeffs(&mut out);
        out
    }

    /// Coefficients of the "linear solution in permanent contact", the default starting
    /// guess of every solver here: each mesh j is assumed to stay in contact on the flank
    /// s_j = sign(Re p_lin_0,j) (+1 if zero), where g_j = -s_j k_j b_j is constant, so
    ///
    /// ```text
    /// P_0 = p_lin_0 + alpha_0 (s k b),   P_k = p_lin_k  (k >= 1),
    /// ```
    ///
    /// the exact solution whenever the teeth never separate. It differs from p_lin only by
    /// the backlash offset of the mean; starting from p_lin itself would put the mean
    /// inside the gap whenever b > |p_lin_0| (e.g. b > W/k for one mesh), where the
    /// residual is flat (dG_0/dP_0 = -k cancels alpha_0 = 1/k) and no method can move.
    /// For b = 0 it is p_lin exactly.
    pub fn contact_coeffs(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.unknown_count()];
        self.write_contact_coeffs(&mut out);
        out
    }

    /// Writes [`Self::contact_coeffs`] into `out` (length m (2H+1)).
    pub fn write_contact_coeffs(&self, out: &mut [f64]) {
        self.write_linear_coeffs(out);
        let m = self.coordinate_count();
        let nh = fourier::coefficient_count(self.harmonics);
        let mean: Vec<f64> = self.linear_response[0].iter().map(|z| z.re).collect();
        let mut shift = vec![0.0; m];
        for element in &self.elements {
            element.add_permanent_contact_shift(&self.receptance[0], &mean, &mut shift);
        }
        for (i, s) in shift.iter().enumerate() {
            out[i * nh] += s;
        }
    }

    /// Writes [`Self::linear_coeffs`] into `out` (length m (2H+1)).
    pub fn write_linear_coeffs(&self, out: &mut [f64]) {
        let nh = fourier::coefficient_count(self.harmonics);
        for j in 0..self.coordinate_count() {
            out[j * nh] = self.linear_response[0][j].re;
            for k in 1..=self.harmonics {
                let z = self.linear_response[k][j];
                out[j * nh + 2 * k - 1] = z.re;
                out[j * nh + 2 * k] = z.im;
            }
        }
    }

    /// Reference scale s (m) of the convergence tests: max(||q_lin||_2, max_e l_e), with
    /// ||q_lin||_2 the Euclidean norm of the real coefficient vector of q_lin (all
    /// coordinates) and l_e the elements' reference lengths (a mesh's half backlash b), so
    /// that a problem with no excitation still has a length scale.
    pub fn reference_scale_m(&self) -> f64 {
        let mut s = self.linear_response[0]
            .iter()
            .map(|z| z.re * z.re)
            .sum::<f64>();
        for k in 1..=self.harmonics {
            s += self.linear_response[k]
                .iter()
                .map(|z| z.norm_sqr())
                .sum::<f64>();
        }
        let b = self
            .elements
            .iter()
            .map(NonlinearElement::reference_length_m)
            .fold(0.0, f64::max);
        s.sqrt().max(b)
    }

    /// Relative residual ||r||_2 / s ([`Self::reference_scale_m`]), or ||r||_2 if s = 0.
    pub fn relative_norm(&self, r: &[f64]) -> f64 {
        let n = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        let s = self.reference_scale_m();
        if s > 0.0 {
            n / s
        } else {
            n
        }
    }

    /// Real residual r (length m (2H+1), coordinate-major layout, unit m) at `coeffs` and,
    /// if `jac` is given, its exact AFT Jacobian d r / d coeffs (row-major n x n,
    /// dimensionless). A pure function of (coeffs, self); `ws` only holds buffers and is
    /// re-planned if it was made for another size. Errors: wrong slice lengths, or a
    /// non-finite coefficient / result.
    pub fn residual(
        &self,
        coeffs: &[f64],
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        ws: &mut Workspace,
    ) -> Result<(), HbError> {
        self.check_dimensions()?;
        let n = self.unknown_count();
        check_len("coeffs", n, coeffs.len())?;
        check_len("residual", n, r.len())?;
        if let Some(j) = jac.as_ref() {
            check_len("jacobian (n x n)", n * n, j.len())?;
        }
        check_finite_real("coeffs", coeffs)?;
        ws.ensure(self);
        let want_jac = jac.is_some();
        self.evaluate_nonlinear(coeffs, ws, want_jac);
        self.assemble_residual(coeffs, ws, r);
        check_finite_real("residual", r)?;
        if let Some(jac) = jac {
            self.assemble_jacobian(ws, jac);
            check_finite_real("jacobian", jac)?;
        }
        Ok(())
    }

    /// The one-sided harmonics G_0..G_H of the correction force on every coordinate at
    /// `coeffs` (summed over the elements; the same evaluation as the residual: exact for
    /// piecewise-linear laws), per coordinate. For the recovery of every other dof,
    /// x_k = x_lin,k - X~_W,k G_k.
    pub fn correction_harmonics(&self, coeffs: &[f64]) -> Result<Vec<Vec<Complex64>>, HbError> {
        self.check_dimensions()?;
        check_len("coeffs", self.unknown_count(), coeffs.len())?;
        check_finite_real("coeffs", coeffs)?;
        // Only the force buffers (the Newton and homotopy buffers of a full workspace, three
        // n x n matrices and two LU factorisations, would be allocated and zeroed for
        // nothing), kept by the thread between calls: this runs once per speed point. The
        // evaluation does not depend on what the buffers held (see `residual`).
        thread_local! {
            static FORCES: std::cell::RefCell<Option<Workspace>> =
                const { std::cell::RefCell::new(None) };
        }
        let mut ws = FORCES
            .with(|kept| kept.borrow_mut().take())
            .filter(|ws| ws.fits_forces(self))
            .unwrap_or_else(|| Workspace::for_forces(self));
        self.evaluate_nonlinear(coeffs, &mut ws, false);
        let h = self.harmonics;
        let g = (0..self.coordinate_count())
            .map(|j| ws.g_harm[j * (h + 1)..(j + 1) * (h + 1)].to_vec())
            .collect();
        FORCES.with(|kept| *kept.borrow_mut() = Some(ws));
        Ok(g)
    }

    /// Fills `ws.g_harm` (G_k, one-sided, per coordinate, summed over the elements) and, if
    /// `with_jacobian`, every element's Jacobian block into `ws.blocks` and `ws.mean_slope`
    /// (dG_0/dQ_0 per coordinate). `ws` must have been ensured.
    pub(crate) fn evaluate_nonlinear(
        &self,
        coeffs: &[f64],
        ws: &mut Workspace,
        with_jacobian: bool,
    ) {
        let h = self.harmonics;
        let zero = Complex64::new(0.0, 0.0);
        ws.g_harm.iter_mut().for_each(|g| *g = zero);
        ws.mean_slope.iter_mut().for_each(|g| *g = 0.0);
        let mut offset = 0;
        for element in &self.elements {
            let coordinates = element.coordinates();
            let q = coordinates.len();
            let len = element.block_len(h);
            // A forces-only workspace has no blocks: they are sliced only when wanted.
            let block = with_jacobian.then(|| &mut ws.blocks[offset..offset + len]);
            element.evaluate(
                coeffs,
                h,
                self.fundamental_rad_s,
                &mut ws.scratch,
                ElementOutput {
                    harmonics: &mut ws.g_element[..q * (h + 1)],
                    mean_slope: &mut ws.slope_element[..q],
                    block,
                },
            );
            for (a, &c) in coordinates.iter().enumerate() {
                let from = &ws.g_element[a * (h + 1)..(a + 1) * (h + 1)];
                for (g, f) in ws.g_harm[c * (h + 1)..(c + 1) * (h + 1)]
                    .iter_mut()
                    .zip(from)
                {
                    *g += f;
                }
                if with_jacobian {
                    ws.mean_slope[c] += ws.slope_element[a];
                }
            }
            offset += len;
        }
    }

    fn assemble_residual(&self, coeffs: &[f64], ws: &Workspace, r: &mut [f64]) {
        let h = self.harmonics;
        let nh = fourier::coefficient_count(h);
        let m = self.coordinate_count();
        for i in 0..m {
            // k = 0: real equation.
            let mut s = coeffs[i * nh] - self.linear_response[0][i].re;
            for j in 0..m {
                s += self.receptance[0][i * m + j].re * ws.g_harm[j * (h + 1)].re;
            }
            r[i * nh] = s;
            for k in 1..=h {
                let mut z = Complex64::new(coeffs[i * nh + 2 * k - 1], coeffs[i * nh + 2 * k])
                    - self.linear_response[k][i];
                for j in 0..m {
                    z += self.receptance[k][i * m + j] * ws.g_harm[j * (h + 1) + k];
                }
                r[i * nh + 2 * k - 1] = z.re;
                r[i * nh + 2 * k] = z.im;
            }
        }
    }

    /// J = I + sum_e A_k[:, c(e)] (x) B_e: each element's block B_e (rows: the harmonics of
    /// its force on coordinate c_a, columns: the coefficients of coordinate c_b) scattered
    /// with A_k, the real 2x2 form of alpha_k[i, c_a], into rows of every coordinate i and
    /// the columns of c_b.
    ///
    /// The matrix is not zeroed first: the first contribution to each column block stores
    /// 0.0 + v (the same value, sign of zero included, as adding v to a zeroed entry) and only
    /// the columns of coordinates that no element acts on are zeroed, so J is the same to the
    /// bit as with zeroing and accumulating, without a pass over all n^2 entries.
    fn assemble_jacobian(&self, ws: &Workspace, jac: &mut [f64]) {
        let h = self.harmonics;
        let nh = fourier::coefficient_count(h);
        let m = self.coordinate_count();
        let n = m * nh;
        let acted_on = |e: usize, c: usize| {
            self.elements[..e]
                .iter()
                .any(|el| el.coordinates().contains(&c))
        };
        for cb in (0..m).filter(|&c| !acted_on(self.elements.len(), c)) {
            for r in 0..n {
                jac[r * n + cb * nh..r * n + (cb + 1) * nh].fill(0.0);
            }
        }
        let mut offset = 0;
        for (e, element) in self.elements.iter().enumerate() {
            let coordinates = element.coordinates();
            let width = coordinates.len() * nh;
            let block = &ws.blocks[offset..offset + width * width];
            offset += width * width;
            for i in 0..m {
                for (a, &ca) in coordinates.iter().enumerate() {
                    for (bb, &cb) in coordinates.iter().enumerate() {
                        // Entry order of the sum: elements, then a, then bb (as the loops).
                        let first = a == 0 && !coordinates[..bb].contains(&cb) && !acted_on(e, cb);
                        let sub = &block[a * nh * width + bb * nh..];
                        if first {
                            self.scatter_block::<true>(jac, i, ca, cb, sub, width);
                        } else {
                            self.scatter_block::<false>(jac, i, ca, cb, sub, width);
                        }
                    }
                }
            }
        }
        for d in 0..n {
            jac[d * n + d] += 1.0;
        }
    }

    /// Adds A_k[i, ca] (x) B (B: the nh x nh part of an element block starting at `sub`, row
    /// stride `width`) into the rows of coordinate i and the columns of coordinate cb of
    /// `jac`; with `FIRST` the entries are stored as 0.0 + v instead of added to.
    fn scatter_block<const FIRST: bool>(
        &self,
        jac: &mut [f64],
        i: usize,
        ca: usize,
        cb: usize,
        sub: &[f64],
        width: usize,
    ) {
        let h = self.harmonics;
        let nh = fourier::coefficient_count(h);
        let m = self.coordinate_count();
        let n = m * nh;
        let (row, col) = (i * nh, cb * nh);
        let a0 = self.receptance[0][i * m + ca].re;
        // Row slices (the same operations entry by entry, without index checks in the loops).
        let first = &mut jac[row * n + col..row * n + col + nh];
        for (dst, b) in first.iter_mut().zip(&sub[..nh]) {
            accumulate::<FIRST>(dst, a0 * b);
        }
        for k in 1..=h {
            let alpha = self.receptance[k][i * m + ca];
            let (rr, ri) = (row + 2 * k - 1, row + 2 * k);
            let (br, bi) = ((2 * k - 1) * width, 2 * k * width);
            // Row ri = rr + 1 starts after row rr's columns col..col + nh (col + nh <= n).
            let (upper, lower) = jac.split_at_mut(ri * n);
            let dst_re = &mut upper[rr * n + col..rr * n + col + nh];
            let dst_im = &mut lower[col..col + nh];
            let (sub_re, sub_im) = (&sub[br..br + nh], &sub[bi..bi + nh]);
            for (((d_re, d_im), &x), &y) in dst_re.iter_mut().zip(dst_im).zip(sub_re).zip(sub_im) {
                accumulate::<FIRST>(d_re, alpha.re * x - alpha.im * y);
                accumulate::<FIRST>(d_im, alpha.im * x + alpha.re * y);
            }
        }
    }
}

/// `dst += v`, or for the first contribution to an entry that was not zeroed `dst = 0.0 + v`
/// (not `v`: 0.0 + (-0.0) is +0.0, as in a zeroed entry).
#[inline(always)]
fn accumulate<const FIRST: bool>(dst: &mut f64, v: f64) {
    if FIRST {
        *dst = 0.0 + v;
    } else {
        *dst += v;
    }
}

/// Buffers and FFT plans for residual, Newton and describing-function evaluations of one
/// problem size (m coordinates, H harmonics, N samples, element sizes). Create once per thread and reuse: it is
/// re-planned automatically (allocating) only when a problem of another size is passed.
#[derive(Debug)]
pub struct Workspace {
    /// Coordinates m and total Jacobian-block length of the problem it was made for.
    pub(crate) coordinates: usize,
    pub(crate) block_len: usize,
    /// Buffers of the element evaluations (and the FFT plan).
    pub(crate) scratch: ElementScratch,
    /// One element's output: harmonics per coordinate and small-amplitude gains.
    pub(crate) g_element: Vec<Complex64>,
    pub(crate) slope_element: Vec<f64>,
    /// One-sided G_k per coordinate: `g_harm[j * (H+1) + k]`.
    pub(crate) g_harm: Vec<Complex64>,
    /// dG_0/dQ_0 per coordinate (the describing-function method's small-amplitude gain).
    pub(crate) mean_slope: Vec<f64>,
    /// Every element's Jacobian block, one after the other in the order of the elements.
    pub(crate) blocks: Vec<f64>,
    // Newton buffers (n = m (2H+1)).
    pub(crate) x: Vec<f64>,
    pub(crate) r: Vec<f64>,
    pub(crate) jac: Vec<f64>,
    pub(crate) x_trial: Vec<f64>,
    pub(crate) r_trial: Vec<f64>,
    pub(crate) jac_trial: Vec<f64>,
    pub(crate) step: Vec<f64>,
    /// LU of the Newton and Levenberg-Marquardt matrices (n x n).
    pub(crate) lu: DenseLu<f64>,
    pub(crate) normal: Vec<f64>,
    pub(crate) gradient: Vec<f64>,
    // Describing-function buffers (m x m complex systems).
    pub(crate) quasi: DenseLu<Complex64>,
    pub(crate) rhs: Vec<Complex64>,
    pub(crate) nu: Vec<Complex64>,
    // Amplitude-homotopy buffers.
    pub(crate) homotopy: HomotopyBuffers,
}

impl Workspace {
    /// Workspace sized for `problem`.
    pub fn new(problem: &HarmonicProblem) -> Self {
        let (widest, block_len) = element_sizes(problem);
        Self::with_sizes(
            problem.coordinate_count(),
            problem.harmonics,
            problem.time_samples,
            widest,
            block_len,
        )
    }

    /// Runs `f` with a workspace for `problem` kept by the calling thread between calls, for
    /// callers that solve one point at a time (the grid solutions of a traced sweep) and would
    /// otherwise allocate and zero three n x n matrices per point. The numbers are those of a
    /// fresh workspace: no evaluation or Newton step reads what a buffer held before it wrote
    /// it (see [`HarmonicProblem::residual`]). A nested call gets a workspace of its own.
    pub fn with_kept<R>(problem: &HarmonicProblem, f: impl FnOnce(&mut Workspace) -> R) -> R {
        thread_local! {
            static KEPT: std::cell::RefCell<Option<Workspace>> =
                const { std::cell::RefCell::new(None) };
        }
        let mut ws = KEPT
            .with(|kept| kept.borrow_mut().take())
            .unwrap_or_else(|| Workspace::new(problem));
        ws.ensure(problem);
        let out = f(&mut ws);
        KEPT.with(|kept| *kept.borrow_mut() = Some(ws));
        out
    }

    /// Workspace for m coordinates, H harmonics, N time samples (N >= 2 (2H+1) is assumed),
    /// elements of at most `widest` coordinates and Jacobian blocks of `block_len` entries
    /// in all.
    fn with_sizes(
        coordinates: usize,
        harmonics: usize,
        samples: usize,
        widest: usize,
        block_len: usize,
    ) -> Self {
        let h = harmonics;
        let nh = fourier::coefficient_count(h);
        let n = coordinates * nh;
        let zc = Complex64::new(0.0, 0.0);
        Self {
            coordinates,
            block_len,
            scratch: ElementScratch::new(h, samples),
            g_element: vec![zc; widest * (h + 1)],
            slope_element: vec![0.0; widest],
            g_harm: vec![zc; coordinates * (h + 1)],
            mean_slope: vec![0.0; coordinates],
            blocks: vec![0.0; block_len],
            x: vec![0.0; n],
            r: vec![0.0; n],
            jac: vec![0.0; n * n],
            x_trial: vec![0.0; n],
            r_trial: vec![0.0; n],
            jac_trial: vec![0.0; n * n],
            step: vec![0.0; n],
            lu: DenseLu::new(n),
            // The Levenberg-Marquardt and homotopy buffers are sized on first use (most
            // points converge without either; each would be n x n zeroed for nothing).
            normal: Vec::new(),
            gradient: Vec::new(),
            quasi: DenseLu::new(coordinates),
            rhs: vec![zc; coordinates],
            nu: vec![zc; coordinates * (h + 1)],
            homotopy: HomotopyBuffers::default(),
        }
    }

    /// Only the buffers of the force evaluation (`evaluate_nonlinear` without Jacobian
    /// blocks) for `problem`: no Newton, describing-function or homotopy buffers. For a
    /// one-off evaluation, never handed out (its `block_len` of 0 would make
    /// [`Self::ensure`] re-plan it for any problem with elements).
    fn for_forces(problem: &HarmonicProblem) -> Self {
        let (widest, _) = element_sizes(problem);
        let (m, h) = (problem.coordinate_count(), problem.harmonics);
        let zc = Complex64::new(0.0, 0.0);
        Self {
            coordinates: m,
            block_len: 0,
            scratch: ElementScratch::new(h, problem.time_samples),
            g_element: vec![zc; widest * (h + 1)],
            slope_element: vec![0.0; widest],
            g_harm: vec![zc; m * (h + 1)],
            mean_slope: vec![0.0; m],
            blocks: Vec::new(),
            x: Vec::new(),
            r: Vec::new(),
            jac: Vec::new(),
            x_trial: Vec::new(),
            r_trial: Vec::new(),
            jac_trial: Vec::new(),
            step: Vec::new(),
            lu: DenseLu::new(0),
            normal: Vec::new(),
            gradient: Vec::new(),
            quasi: DenseLu::new(0),
            rhs: Vec::new(),
            nu: Vec::new(),
            homotopy: HomotopyBuffers::default(),
        }
    }

    /// Whether the force buffers (those of [`Self::for_forces`]) fit `problem`.
    fn fits_forces(&self, problem: &HarmonicProblem) -> bool {
        let (widest, _) = element_sizes(problem);
        self.coordinates == problem.coordinate_count()
            && self.scratch.fourier.harmonics() == problem.harmonics
            && self.scratch.fourier.samples() == problem.time_samples
            && self.slope_element.len() >= widest
    }

    /// Re-plans if `problem` has another (m, H, N) or other element sizes than this
    /// workspace.
    pub fn ensure(&mut self, problem: &HarmonicProblem) {
        let (widest, block_len) = element_sizes(problem);
        if self.coordinates != problem.coordinate_count()
            || self.scratch.fourier.harmonics() != problem.harmonics
            || self.scratch.fourier.samples() != problem.time_samples
            || self.block_len != block_len
            || self.slope_element.len() < widest
        {
            *self = Self::new(problem);
        }
    }
}

/// The most coordinates of one element (at least 1) and the total length of the elements'
/// Jacobian blocks of `problem`.
fn element_sizes(problem: &HarmonicProblem) -> (usize, usize) {
    let widest = problem
        .elements
        .iter()
        .map(|e| e.coordinates().len())
        .max()
        .unwrap_or(1);
    let block_len = problem
        .elements
        .iter()
        .map(|e| e.block_len(problem.harmonics))
        .sum();
    (widest, block_len)
}

fn check_len(what: &str, expected: usize, found: usize) -> Result<(), HbError> {
    if expected != found {
        return Err(HbError::DimensionMismatch {
            what: what.to_string(),
            expected,
            found,
        });
    }
    Ok(())
}

fn check_finite_real(what: &str, v: &[f64]) -> Result<(), HbError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(HbError::NonFinite {
            what: what.to_string(),
            index,
        }),
        None => Ok(()),
    }
}

fn first_non_finite(v: &[Complex64]) -> Option<usize> {
    v.iter()
        .position(|z| !(z.re.is_finite() && z.im.is_finite()))
}

/// Harmonic-0 data must be real: |Im| <= 1e-9 max|entry| (round-off of the lead's complex
/// solves is far below that; a genuine phase would be far above it).
fn check_real(what: &str, v: &[Complex64]) -> Result<(), HbError> {
    let scale = v.iter().fold(0.0f64, |s, z| s.max(z.norm()));
    for (index, z) in v.iter().enumerate() {
        if z.im.abs() > 1e-9 * scale {
            return Err(HbError::NotRealAtZeroHarmonic {
                what: what.to_string(),
                index,
                imaginary: z.im,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::law::MeshLaw;

    /// The Toeplitz-plus-Hankel Jacobian against central differences of the exact residual
    /// (continuously differentiable: the piecewise-linear harmonics are exact integrals).
    #[test]
    fn jacobian_equals_central_differences_of_the_residual() {
        check_jacobian(0.0, 1.0);
    }

    /// The same with the damper switched off inside the backlash (damping_law =
    /// "contact_only"): its block, end terms included, against central differences.
    #[test]
    fn jacobian_with_contact_only_damping_equals_central_differences() {
        check_jacobian(0.7, 1.3);
    }

    /// The same with a time-varying stiffness (the parametric term by AFT): the Jacobian of
    /// the sampled map is exact while no sample crosses a gap edge within the step.
    #[test]
    fn jacobian_with_varying_stiffness_equals_central_differences() {
        check_jacobian_with(0.7, 1.3, varying_stiffness(4));
    }

    /// dk = 0.8 cos(2 w t) + 0.5 sin(w t) - 0.3 cos(3 w t) (N/m) in the hb layout for H.
    fn varying_stiffness(h: usize) -> Vec<f64> {
        let mut v = vec![0.0; 2 * h + 1];
        v[2] = -0.5; // sin(w t) = Re(-i e^{i w t})
        v[3] = 0.8;
        v[5] = -0.3;
        v
    }

    /// One mesh on coordinate 0 with the damper `gap_damping` switched off in the gap (the
    /// mesh damping equals it: a damper acting only in contact) and the stiffness variation
    /// `variation` (empty: constant).
    fn one_mesh(law: MeshLaw, gap_damping: f64, variation: Vec<f64>) -> NonlinearElement {
        let mut mesh = MeshContact::new(0, law, gap_damping);
        mesh.force.gap_damping_n_s_per_m = gap_damping;
        mesh.stiffness_variation_n_per_m = variation;
        NonlinearElement::Mesh(mesh)
    }

    /// Two elements on one coordinate add: dead zones of stiffness k1 and k2 with the same
    /// backlash are the dead zone of k1 + k2, in residual and Jacobian (the scatter of the
    /// elements' harmonics and blocks).
    #[test]
    fn elements_on_one_coordinate_add_up() {
        let h = 3;
        let zc = Complex64::new(0.0, 0.0);
        let dead_zone = |k: f64| MeshLaw::DeadZone {
            stiffness_n_per_m: k,
            half_backlash_m: 0.4,
        };
        let mut receptance = vec![vec![Complex64::new(0.7, -0.2)]; h + 1];
        receptance[0] = vec![Complex64::new(0.7, 0.0)];
        let linear_response = vec![vec![zc]; h + 1];
        let build = |elements| {
            HarmonicProblem::new(
                h,
                elements,
                1.0,
                receptance.clone(),
                linear_response.clone(),
            )
            .unwrap()
        };
        let pair = build(vec![
            one_mesh(dead_zone(1.0), 0.0, Vec::new()),
            one_mesh(dead_zone(2.0), 0.0, Vec::new()),
        ]);
        let single = build(vec![one_mesh(dead_zone(3.0), 0.0, Vec::new())]);
        let coeffs = [0.3, 0.5, -0.2, 0.1, 0.15, -0.05, 0.02];
        let nh = 2 * h + 1;
        let (mut r1, mut r2) = (vec![0.0; nh], vec![0.0; nh]);
        let (mut j1, mut j2) = (vec![0.0; nh * nh], vec![0.0; nh * nh]);
        let mut ws = Workspace::new(&pair);
        pair.residual(&coeffs, &mut r1, Some(&mut j1), &mut ws)
            .unwrap();
        let mut ws = Workspace::new(&single);
        single
            .residual(&coeffs, &mut r2, Some(&mut j2), &mut ws)
            .unwrap();
        // The same integrals in another sum order: round-off of O(1).
        for (a, b) in r1.iter().zip(&r2).chain(j1.iter().zip(&j2)) {
            assert!((a - b).abs() < 1e-13, "{a} vs {b}");
        }
    }

    /// The Jacobian assembled without zeroing equals, bit for bit, the plain assembly (J
    /// zeroed, every element's block accumulated, identity added) written out here: with two
    /// meshes on coordinate 0, a bearing in clearance on coordinates 1-2 and 0 again (two
    /// elements share a column block, one element has two coordinates) and coordinate 3 free
    /// of any element, starting from a buffer full of NaN so that an entry left unwritten
    /// shows.
    #[test]
    fn jacobian_without_zeroing_equals_the_accumulated_one_bit_for_bit() {
        use crate::elements::bearing::RadialClearance;
        let (h, m) = (3, 4);
        let nh = 2 * h + 1;
        let n = m * nh;
        let dead_zone = |k: f64, b: f64| MeshLaw::DeadZone {
            stiffness_n_per_m: k,
            half_backlash_m: b,
        };
        let bearing = |coordinates| {
            NonlinearElement::Bearing(super::super::clearance::BearingContact {
                coordinates,
                law: RadialClearance {
                    stiffness_n_per_m: 2.5,
                    clearance_m: 0.05,
                },
            })
        };
        let elements = vec![
            one_mesh(dead_zone(3.0, 0.4), 0.0, Vec::new()),
            bearing([1, 2]),
            one_mesh(dead_zone(1.5, 0.2), 0.7, Vec::new()),
            bearing([2, 0]),
        ];
        let zc = Complex64::new(0.0, 0.0);
        let receptance: Vec<Vec<Complex64>> = (0..=h)
            .map(|k| {
                (0..m * m)
                    .map(|e| {
                        let im = if k == 0 { 0.0 } else { 0.1 * (e as f64 - 3.0) };
                        Complex64::new(0.2 + 0.05 * (e * (k + 1)) as f64, im)
                    })
                    .collect()
            })
            .collect();
        let problem =
            HarmonicProblem::new(h, elements, 1.3, receptance, vec![vec![zc; m]; h + 1]).unwrap();
        let coeffs: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 0.9).sin()).collect();
        let mut ws = Workspace::new(&problem);
        let mut r = vec![0.0; n];
        let mut jac = vec![f64::NAN; n * n];
        problem
            .residual(&coeffs, &mut r, Some(&mut jac), &mut ws)
            .unwrap();
        // The plain assembly from the blocks the evaluation left in the workspace.
        let mut want = vec![0.0; n * n];
        let mut offset = 0;
        for element in &problem.elements {
            let coordinates = element.coordinates();
            let width = coordinates.len() * nh;
            let block = &ws.blocks[offset..offset + width * width];
            offset += width * width;
            for i in 0..m {
                for (a, &ca) in coordinates.iter().enumerate() {
                    for (bb, &cb) in coordinates.iter().enumerate() {
                        for rr in 0..nh {
                            // Row rr of the harmonics of coordinate i: alpha_k[i, ca] times
                            // the block's rows of harmonic k, as a real 2 x 2 form.
                            let k = rr.div_ceil(2);
                            let alpha = problem.receptance[k][i * m + ca];
                            for c in 0..nh {
                                let at = |r: usize| block[(a * nh + r) * width + bb * nh + c];
                                let v = if k == 0 {
                                    alpha.re * at(0)
                                } else if rr % 2 == 1 {
                                    alpha.re * at(rr) - alpha.im * at(rr + 1)
                                } else {
                                    alpha.im * at(rr - 1) + alpha.re * at(rr)
                                };
                                want[(i * nh + rr) * n + cb * nh + c] += v;
                            }
                        }
                    }
                }
            }
        }
        for d in 0..n {
            want[d * n + d] += 1.0;
        }
        for (e, (got, want)) in jac.iter().zip(&want).enumerate() {
            assert_eq!(got.to_bits(), want.to_bits(), "entry {e}: {got} vs {want}");
        }
        // The free coordinate's columns are the identity's.
        assert!((0..n)
            .all(|row| (3 * nh..4 * nh)
                .all(|c| jac[row * n + c] == if row == c { 1.0 } else { 0.0 })));
    }

    /// Without backlash the parametric term dk(t) p(t) is a product of two trigonometric
    /// polynomials: its harmonics are a convolution in closed form, which the AFT must give
    /// to round-off (N > 3H: no aliasing).
    #[test]
    fn varying_stiffness_term_is_the_convolution_of_the_two_series() {
        let h = 4;
        let law = MeshLaw::DeadZone {
            stiffness_n_per_m: 3.0,
            half_backlash_m: 0.0,
        };
        let zc = Complex64::new(0.0, 0.0);
        let problem = HarmonicProblem::new(
            h,
            vec![one_mesh(law, 0.0, varying_stiffness(h))],
            2.0,
            vec![vec![Complex64::new(1.0, 0.0)]; h + 1],
            vec![vec![zc]; h + 1],
        )
        .unwrap();
        let coeffs = [0.3, 0.5, -0.2, 0.1, 0.15, -0.05, 0.02, 0.03, 0.01];
        let g = problem.correction_harmonics(&coeffs).unwrap();
        // Two-sided coefficients: x(t) = sum_n x_n e^{i n w t}, x_n = X_n / 2 (n > 0).
        let two = |c: &[f64]| -> Vec<Complex64> {
            let mut out = vec![zc; 2 * h + 1];
            out[h] = Complex64::new(c[0], 0.0);
            for k in 1..=h {
                let z = Complex64::new(c[2 * k - 1], c[2 * k]) * 0.5;
                out[h + k] = z;
                out[h - k] = z.conj();
            }
            out
        };
        let (p2, k2) = (two(&coeffs), two(&varying_stiffness(h)));
        for (k, gk) in g[0].iter().enumerate() {
            let mut conv = zc;
            for (a, ka) in k2.iter().enumerate() {
                // (a - H) + (b - H) = k.
                let b = k as isize + 2 * h as isize - a as isize;
                if (0..=2 * h as isize).contains(&b) {
                    conv += ka * p2[b as usize];
                }
            }
            // Harmonic k > 0: one-sided amplitude 2 x_k.
            let want = if k == 0 { conv } else { conv * 2.0 };
            assert!((gk - want).norm() < 1e-14, "harmonic {k}: {gk} vs {want}");
        }
    }

    fn check_jacobian(gap_damping_n_s_per_m: f64, fundamental_rad_s: f64) {
        check_jacobian_with(gap_damping_n_s_per_m, fundamental_rad_s, Vec::new());
    }

    fn check_jacobian_with(
        gap_damping_n_s_per_m: f64,
        fundamental_rad_s: f64,
        stiffness_variation_n_per_m: Vec<f64>,
    ) {
        let h = 4;
        let n = 64;
        let law = MeshLaw::DeadZone {
            stiffness_n_per_m: 3.0,
            half_backlash_m: 0.4,
        };
        let c = Complex64::new(0.0, 0.0);
        let problem = HarmonicProblem {
            harmonics: h,
            elements: vec![one_mesh(
                law,
                gap_damping_n_s_per_m,
                stiffness_variation_n_per_m,
            )],
            fundamental_rad_s,
            // alpha = 1 at every harmonic makes J = I + dG/dP.
            receptance: vec![vec![Complex64::new(1.0, 0.0)]; h + 1],
            linear_response: vec![vec![c]; h + 1],
            time_samples: n,
        };
        problem.validate().unwrap();
        let coeffs = [0.3, 0.5, -0.2, 0.1, 0.15, -0.05, 0.02, 0.03, 0.01];
        let nh = 2 * h + 1;
        let mut ws = Workspace::new(&problem);
        let mut r = vec![0.0; nh];
        let mut jac = vec![0.0; nh * nh];
        problem
            .residual(&coeffs, &mut r, Some(&mut jac), &mut ws)
            .unwrap();
        let step = 1e-6;
        let (mut rp, mut rm) = (vec![0.0; nh], vec![0.0; nh]);
        for d in 0..nh {
            let mut x = coeffs.to_vec();
            x[d] += step;
            problem.residual(&x, &mut rp, None, &mut ws).unwrap();
            x[d] -= 2.0 * step;
            problem.residual(&x, &mut rm, None, &mut ws).unwrap();
            for c in 0..nh {
                let fd = (rp[c] - rm[c]) / (2.0 * step);
                // Central differences: O(step^2) truncation (the Jacobian is Lipschitz away
                // from grazing), round-off 1e-16 / step.
                assert!(
                    (jac[c * nh + d] - fd).abs() < 1e-7,
                    "entry ({c},{d}): {} vs {fd}",
                    jac[c * nh + d]
                );
            }
        }
    }
}
