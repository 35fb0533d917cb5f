//! Harmonic-balance residual and its exact alternating frequency-time (AFT) Jacobian.
//!
//! ```text
//! R_k = P_k + alpha_k G_k(P) - p_lin_k,   k = 0..H                (cf. thesis eq. 3.20)
//! ```
//!
//! G_k is obtained by AFT (Cameron & Griffin 1989; as in NLvib, Krack & Gross 2019):
//! p_j(t_n) from the coefficients by inverse FFT at N samples, g_j(p_j(t_n)) from the law,
//! G_k by forward FFT. The Jacobian is that of the same discrete map: with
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

use super::exact::{self, ExactScratch};
use super::fourier::{self, FourierWorkspace};
use super::homotopy::HomotopyBuffers;
use super::law::MeshLaw;
use super::HbError;
use crate::linalg::DenseLu;

/// The non-linear algebraic problem of one speed point.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicProblem {
    /// Highest harmonic H (harmonics 0..H are balanced).
    pub harmonics: usize,
    /// Force law of each mesh (m entries).
    pub laws: Vec<MeshLaw>,
    /// Mesh damping c_j (N s/m) of each mesh; enters only the reported force
    /// F = k f_b(p) + c dp/dt (the linear model already contains it).
    pub damping_n_s_per_m: Vec<f64>,
    /// Mesh damping switched off inside the backlash (N s/m) of each mesh: c_j for a mesh
    /// whose damper acts only in contact (`damping_law = "contact_only"`), 0 for one whose
    /// damper always acts; empty: 0 for every mesh. The correction force then carries
    /// -c_j p' while |p| < b_j.
    pub gap_damping_n_s_per_m: Vec<f64>,
    /// Time-varying part of each mesh's stiffness, dk_j(t) = k_j(t) - k_j (N/m), as real
    /// Fourier coefficients over the fundamental period in the unknowns' layout (2H+1, the
    /// mean entry 0: the mean is the law's k_j); empty: constant stiffness for every mesh,
    /// an empty entry: constant for that mesh. The correction force then carries
    /// dk_j(t) f_b(p_j) (parametric excitation), evaluated by AFT.
    pub stiffness_variation_n_per_m: Vec<Vec<f64>>,
    /// Fundamental w (rad/s) of the periodic response.
    pub fundamental_rad_s: f64,
    /// Condensed receptance alpha_k (m/N), one m x m row-major matrix per harmonic 0..H.
    pub receptance: Vec<Vec<Complex64>>,
    /// Linear response p_lin_k (m) of the mesh coordinates, one m-vector per harmonic 0..H.
    pub linear_response: Vec<Vec<Complex64>>,
    /// Number N of time samples per period in the AFT evaluation (>= 2 (2H+1)).
    pub time_samples: usize,
}

impl HarmonicProblem {
    /// Builds and validates a problem with the default sample count
    /// [`fourier::default_sample_count`].
    pub fn new(
        harmonics: usize,
        laws: Vec<MeshLaw>,
        damping_n_s_per_m: Vec<f64>,
        fundamental_rad_s: f64,
        receptance: Vec<Vec<Complex64>>,
        linear_response: Vec<Vec<Complex64>>,
    ) -> Result<Self, HbError> {
        let problem = Self {
            harmonics,
            laws,
            damping_n_s_per_m,
            gap_damping_n_s_per_m: Vec::new(),
            stiffness_variation_n_per_m: Vec::new(),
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

    /// Number of meshes m.
    pub fn mesh_count(&self) -> usize {
        self.laws.len()
    }

    /// Number of real unknowns m (2H+1).
    pub fn unknown_count(&self) -> usize {
        self.mesh_count() * fourier::coefficient_count(self.harmonics)
    }

    /// Checks dimensions, finiteness, laws, damping >= 0, w > 0, real harmonic-0 data and
    /// N >= 2 (2H+1).
    pub fn validate(&self) -> Result<(), HbError> {
        let m = self.mesh_count();
        if m == 0 {
            return Err(HbError::NoMesh);
        }
        let h = self.harmonics;
        for (j, law) in self.laws.iter().enumerate() {
            law.validate(j)?;
        }
        check_len("damping_n_s_per_m", m, self.damping_n_s_per_m.len())?;
        if !self.gap_damping_n_s_per_m.is_empty() {
            check_len("gap_damping_n_s_per_m", m, self.gap_damping_n_s_per_m.len())?;
            if let Some(j) = self
                .gap_damping_n_s_per_m
                .iter()
                .position(|c| !(c.is_finite() && *c >= 0.0))
            {
                return Err(HbError::OutOfRange {
                    what: format!("gap_damping_n_s_per_m[{j}]"),
                    value: self.gap_damping_n_s_per_m[j],
                    reason: "must be finite and >= 0".into(),
                });
            }
        }
        if !self.stiffness_variation_n_per_m.is_empty() {
            check_len(
                "stiffness_variation_n_per_m",
                m,
                self.stiffness_variation_n_per_m.len(),
            )?;
            let nh = fourier::coefficient_count(h);
            for (j, v) in self.stiffness_variation_n_per_m.iter().enumerate() {
                if v.is_empty() {
                    continue;
                }
                check_len(&format!("stiffness_variation_n_per_m[{j}]"), nh, v.len())?;
                check_finite_real(&format!("stiffness_variation_n_per_m[{j}]"), v)?;
                if v[0] != 0.0 {
                    return Err(HbError::OutOfRange {
                        what: format!("stiffness_variation_n_per_m[{j}][0]"),
                        value: v[0],
                        reason: "the mean of the stiffness variation must be 0 (the mean stiffness is the law's)".into(),
                    });
                }
            }
        }
        for (j, &c) in self.damping_n_s_per_m.iter().enumerate() {
            if !(c.is_finite() && c >= 0.0) {
                return Err(HbError::OutOfRange {
                    what: format!("damping_n_s_per_m[{j}]"),
                    value: c,
                    reason: "mesh damping must be finite and >= 0 N s/m".into(),
                });
            }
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
    /// checks), cheap enough for every residual evaluation: O(H) length comparisons.
    pub fn check_dimensions(&self) -> Result<(), HbError> {
        let m = self.mesh_count();
        if m == 0 {
            return Err(HbError::NoMesh);
        }
        let h = self.harmonics;
        check_len("damping_n_s_per_m", m, self.damping_n_s_per_m.len())?;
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
        if !self.stiffness_variation_n_per_m.is_empty()
            && (self.stiffness_variation_n_per_m.len() != m
                || self
                    .stiffness_variation_n_per_m
                    .iter()
                    .any(|v| !v.is_empty() && v.len() != fourier::coefficient_count(h)))
        {
            return self.validate();
        }
        Ok(())
    }

    /// Real coefficient vector of the linear solution P = p_lin (mesh-major layout), the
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
        let m = self.mesh_count();
        let nh = fourier::coefficient_count(self.harmonics);
        for i in 0..m {
            let mut shift = 0.0;
            for j in 0..m {
                let s = if self.linear_response[0][j].re < 0.0 {
                    -1.0
                } else {
                    1.0
                };
                let law = &self.laws[j];
                shift += self.receptance[0][i * m + j].re
                    * s
                    * law.stiffness_n_per_m()
                    * law.half_backlash_m();
            }
            out[i * nh] += shift;
        }
    }

    /// Writes [`Self::linear_coeffs`] into `out` (length m (2H+1)).
    pub fn write_linear_coeffs(&self, out: &mut [f64]) {
        let nh = fourier::coefficient_count(self.harmonics);
        for j in 0..self.mesh_count() {
            out[j * nh] = self.linear_response[0][j].re;
            for k in 1..=self.harmonics {
                let z = self.linear_response[k][j];
                out[j * nh + 2 * k - 1] = z.re;
                out[j * nh + 2 * k] = z.im;
            }
        }
    }

    /// Reference scale s (m) of the convergence tests: max(||p_lin||_2, max_j b_j), with
    /// ||p_lin||_2 the Euclidean norm of the real coefficient vector of p_lin (all meshes).
    /// The backlash enters so that a problem with no excitation still has a length scale.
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
            .laws
            .iter()
            .map(|l| l.half_backlash_m())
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

    /// Real residual r (length m (2H+1), mesh-major layout, unit m) at `coeffs` and,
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

    /// The one-sided harmonics G_0..G_H of every mesh's correction force g(p(t)) at
    /// `coeffs` (the same evaluation as the residual: exact for piecewise-linear laws), per
    /// mesh. For the recovery of every other dof, x_k = x_lin,k - X~_W,k G_k.
    pub fn correction_harmonics(&self, coeffs: &[f64]) -> Result<Vec<Vec<Complex64>>, HbError> {
        self.check_dimensions()?;
        check_len("coeffs", self.unknown_count(), coeffs.len())?;
        check_finite_real("coeffs", coeffs)?;
        let mut ws = Workspace::new(self);
        self.evaluate_nonlinear(coeffs, &mut ws, false);
        let h = self.harmonics;
        Ok((0..self.mesh_count())
            .map(|j| ws.g_harm[j * (h + 1)..(j + 1) * (h + 1)].to_vec())
            .collect())
    }

    /// Fills `ws.g_harm` (G_k, one-sided, per mesh) and, if `with_gamma`, `ws.gamma`
    /// (two-sided Gamma_n, n = 0..2H, per mesh). `ws` must have been ensured.
    pub(crate) fn evaluate_nonlinear(&self, coeffs: &[f64], ws: &mut Workspace, with_gamma: bool) {
        let h = self.harmonics;
        let nh = fourier::coefficient_count(h);
        let m = self.mesh_count();
        for j in 0..m {
            let law = self.laws[j];
            ws.fourier
                .synthesize(&coeffs[j * nh..(j + 1) * nh], &mut ws.p_samples);
            if let Some(pieces) = law.pieces() {
                let g_two = &mut ws.g_two_sided[..h + 1];
                let gam = &mut ws.gamma[j * (2 * h + 1)..(j + 1) * (2 * h + 1)];
                exact::harmonics(
                    &coeffs[j * nh..(j + 1) * nh],
                    &ws.p_samples,
                    &pieces,
                    g_two,
                    with_gamma.then_some(gam),
                    &mut ws.exact,
                );
                let gap = self.gap_damping(j);
                if gap > 0.0 && law.half_backlash_m() > 0.0 {
                    let block = &mut ws.gap_block[j * nh * nh..(j + 1) * nh * nh];
                    exact::add_gap_damping(
                        &coeffs[j * nh..(j + 1) * nh],
                        law.half_backlash_m(),
                        gap * self.fundamental_rad_s,
                        g_two,
                        with_gamma.then_some(block),
                        &mut ws.exact,
                    );
                }
            } else {
                for s in 0..ws.p_samples.len() {
                    let p = ws.p_samples[s];
                    ws.g_samples[s] = law.correction_force_n(p);
                    ws.dg_samples[s] = if with_gamma {
                        law.correction_stiffness_n_per_m(p)
                    } else {
                        0.0
                    };
                }
                let g_two = &mut ws.g_two_sided[..h + 1];
                let gam = &mut ws.gamma[j * (2 * h + 1)..(j + 1) * (2 * h + 1)];
                ws.fourier
                    .analyze_pair(&ws.g_samples, &ws.dg_samples, g_two, gam);
            }
            self.add_stiffness_variation(j, ws, with_gamma);
            let g_two = &ws.g_two_sided[..h + 1];
            let gh = &mut ws.g_harm[j * (h + 1)..(j + 1) * (h + 1)];
            gh[0] = Complex64::new(g_two[0].re, 0.0);
            for k in 1..=h {
                gh[k] = g_two[k] * 2.0;
            }
        }
    }

    /// Adds the parametric term dk_j(t) f_b(p_j(t)) of mesh j to `ws.g_two_sided` and, if
    /// `with_gamma`, its derivative dk_j(t) f_b'(p_j(t)) to mesh j's Gamma, by AFT on the
    /// samples of p_j already in `ws.p_samples`. Sampled, not exact: for b = 0 the product
    /// is band-limited to 2H and N > 3H makes it exact; at the gap edges f_b has a kink,
    /// whose aliasing falls off like 1/N^2 (its derivative's like 1/N).
    fn add_stiffness_variation(&self, j: usize, ws: &mut Workspace, with_gamma: bool) {
        let Some(variation) = self
            .stiffness_variation_n_per_m
            .get(j)
            .filter(|v| !v.is_empty())
        else {
            return;
        };
        let h = self.harmonics;
        let law = self.laws[j];
        ws.fourier.synthesize(variation, &mut ws.dk_samples);
        for s in 0..ws.p_samples.len() {
            let (p, dk) = (ws.p_samples[s], ws.dk_samples[s]);
            ws.g_samples[s] = dk * law.dead_zone_m(p);
            ws.dg_samples[s] = if with_gamma {
                dk * law.dead_zone_slope(p)
            } else {
                0.0
            };
        }
        let (g_extra, gam_extra) = (&mut ws.g_extra[..h + 1], &mut ws.gamma_extra[..]);
        ws.fourier
            .analyze_pair(&ws.g_samples, &ws.dg_samples, g_extra, gam_extra);
        for (g, e) in ws.g_two_sided[..h + 1].iter_mut().zip(g_extra.iter()) {
            *g += e;
        }
        if with_gamma {
            let gam = &mut ws.gamma[j * (2 * h + 1)..(j + 1) * (2 * h + 1)];
            for (g, e) in gam.iter_mut().zip(gam_extra.iter()) {
                *g += e;
            }
        }
    }

    /// Damping switched off inside the backlash of mesh j (N s/m; 0 when the damper always
    /// acts).
    pub fn gap_damping(&self, j: usize) -> f64 {
        self.gap_damping_n_s_per_m.get(j).copied().unwrap_or(0.0)
    }

    fn assemble_residual(&self, coeffs: &[f64], ws: &Workspace, r: &mut [f64]) {
        let h = self.harmonics;
        let nh = fourier::coefficient_count(h);
        let m = self.mesh_count();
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

    fn assemble_jacobian(&self, ws: &mut Workspace, jac: &mut [f64]) {
        let h = self.harmonics;
        let nh = fourier::coefficient_count(h);
        let m = self.mesh_count();
        let n = m * nh;
        // dG_j / dP_j blocks from the Toeplitz-plus-Hankel structure.
        for j in 0..m {
            let gam = &ws.gamma[j * (2 * h + 1)..(j + 1) * (2 * h + 1)];
            let g = |idx: isize| -> Complex64 {
                if idx >= 0 {
                    gam[idx as usize]
                } else {
                    gam[(-idx) as usize].conj()
                }
            };
            let b = &mut ws.dg_block[j * nh * nh..(j + 1) * nh * nh];
            b[0] = g(0).re;
            for l in 1..=h {
                let gl = g(l as isize);
                b[2 * l - 1] = gl.re;
                b[2 * l] = gl.im;
            }
            for k in 1..=h {
                let (re_row, im_row) = ((2 * k - 1) * nh, 2 * k * nh);
                let gk = g(k as isize);
                b[re_row] = 2.0 * gk.re;
                b[im_row] = 2.0 * gk.im;
                for l in 1..=h {
                    let t = g(k as isize - l as isize);
                    let hk = g((k + l) as isize);
                    b[re_row + 2 * l - 1] = t.re + hk.re;
                    b[re_row + 2 * l] = -t.im + hk.im;
                    b[im_row + 2 * l - 1] = t.im + hk.im;
                    b[im_row + 2 * l] = t.re - hk.re;
                }
            }
        }
        // The damper switched off in the gap: its own block (not Toeplitz-plus-Hankel in
        // Gamma: it depends on p' and on where the gap begins and ends).
        for j in 0..m {
            if self.gap_damping(j) > 0.0 && self.laws[j].half_backlash_m() > 0.0 {
                let (blocks, gaps) = (&mut ws.dg_block, &ws.gap_block);
                for (d, g) in blocks[j * nh * nh..(j + 1) * nh * nh]
                    .iter_mut()
                    .zip(&gaps[j * nh * nh..(j + 1) * nh * nh])
                {
                    *d += g;
                }
            }
        }
        // J = I + A_k (x) B_j, A_k the real 2x2 form of alpha_k[i, j].
        for i in 0..m {
            for j in 0..m {
                let b = &ws.dg_block[j * nh * nh..(j + 1) * nh * nh];
                let a0 = self.receptance[0][i * m + j].re;
                let row = i * nh;
                for c in 0..nh {
                    jac[row * n + j * nh + c] = a0 * b[c];
                }
                for k in 1..=h {
                    let a = self.receptance[k][i * m + j];
                    let (rr, ri) = (row + 2 * k - 1, row + 2 * k);
                    let (br, bi) = ((2 * k - 1) * nh, 2 * k * nh);
                    for c in 0..nh {
                        let (x, y) = (b[br + c], b[bi + c]);
                        jac[rr * n + j * nh + c] = a.re * x - a.im * y;
                        jac[ri * n + j * nh + c] = a.im * x + a.re * y;
                    }
                }
            }
        }
        for d in 0..n {
            jac[d * n + d] += 1.0;
        }
    }
}

/// Buffers and FFT plans for residual, Newton and describing-function evaluations of one
/// problem size (m meshes, H harmonics, N samples). Create once per thread and reuse: it is
/// re-planned automatically (allocating) only when a problem of another size is passed.
#[derive(Debug)]
pub struct Workspace {
    pub(crate) meshes: usize,
    pub(crate) fourier: FourierWorkspace,
    pub(crate) p_samples: Vec<f64>,
    pub(crate) g_samples: Vec<f64>,
    pub(crate) dg_samples: Vec<f64>,
    /// Samples of a mesh's stiffness variation dk(t) (N/m).
    pub(crate) dk_samples: Vec<f64>,
    pub(crate) g_two_sided: Vec<Complex64>,
    /// Two-sided harmonics of the parametric term of one mesh (G and Gamma parts).
    pub(crate) g_extra: Vec<Complex64>,
    pub(crate) gamma_extra: Vec<Complex64>,
    /// One-sided G_k per mesh: `g_harm[j * (H+1) + k]`.
    pub(crate) g_harm: Vec<Complex64>,
    /// Two-sided Gamma_n per mesh: `gamma[j * (2H+1) + n]`, n = 0..2H.
    pub(crate) gamma: Vec<Complex64>,
    pub(crate) dg_block: Vec<f64>,
    /// Jacobian block of the damping switched off in the gap, per mesh (nh x nh).
    pub(crate) gap_block: Vec<f64>,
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
    // Exact piecewise-linear harmonics.
    pub(crate) exact: ExactScratch,
}

impl Workspace {
    /// Workspace sized for `problem`.
    pub fn new(problem: &HarmonicProblem) -> Self {
        Self::with_sizes(
            problem.mesh_count(),
            problem.harmonics,
            problem.time_samples,
        )
    }

    /// Workspace for m meshes, H harmonics and N time samples (N >= 2 (2H+1) is assumed).
    pub fn with_sizes(meshes: usize, harmonics: usize, samples: usize) -> Self {
        let h = harmonics;
        let nh = fourier::coefficient_count(h);
        let n = meshes * nh;
        let zc = Complex64::new(0.0, 0.0);
        Self {
            meshes,
            fourier: FourierWorkspace::new(h, samples),
            p_samples: vec![0.0; samples],
            g_samples: vec![0.0; samples],
            dg_samples: vec![0.0; samples],
            dk_samples: vec![0.0; samples],
            g_two_sided: vec![zc; h + 1],
            g_extra: vec![zc; h + 1],
            gamma_extra: vec![zc; 2 * h + 1],
            g_harm: vec![zc; meshes * (h + 1)],
            gamma: vec![zc; meshes * (2 * h + 1)],
            dg_block: vec![0.0; meshes * nh * nh],
            gap_block: vec![0.0; meshes * nh * nh],
            x: vec![0.0; n],
            r: vec![0.0; n],
            jac: vec![0.0; n * n],
            x_trial: vec![0.0; n],
            r_trial: vec![0.0; n],
            jac_trial: vec![0.0; n * n],
            step: vec![0.0; n],
            lu: DenseLu::new(n),
            normal: vec![0.0; n * n],
            gradient: vec![0.0; n],
            quasi: DenseLu::new(meshes),
            rhs: vec![zc; meshes],
            nu: vec![zc; meshes * (h + 1)],
            homotopy: HomotopyBuffers::new(n),
            exact: ExactScratch::default(),
        }
    }

    /// Re-plans if `problem` has another (m, H, N) than this workspace.
    pub fn ensure(&mut self, problem: &HarmonicProblem) {
        if self.meshes != problem.mesh_count()
            || self.fourier.harmonics() != problem.harmonics
            || self.fourier.samples() != problem.time_samples
        {
            *self = Self::new(problem);
        }
    }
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

    /// The Toeplitz-plus-Hankel Jacobian against central differences of the exact residual
    /// (continuously differentiable: the piecewise-linear harmonics are exact integrals).
    #[test]
    fn jacobian_equals_central_differences_of_the_residual() {
        check_jacobian(Vec::new(), 1.0);
    }

    /// The same with the damper switched off inside the backlash (damping_law =
    /// "contact_only"): its block, end terms included, against central differences.
    #[test]
    fn jacobian_with_contact_only_damping_equals_central_differences() {
        check_jacobian(vec![0.7], 1.3);
    }

    /// The same with a time-varying stiffness (the parametric term by AFT): the Jacobian of
    /// the sampled map is exact while no sample crosses a gap edge within the step.
    #[test]
    fn jacobian_with_varying_stiffness_equals_central_differences() {
        check_jacobian_with(vec![0.7], 1.3, varying_stiffness(4));
    }

    /// dk = 0.8 cos(2 w t) + 0.5 sin(w t) - 0.3 cos(3 w t) (N/m) in the hb layout for H.
    fn varying_stiffness(h: usize) -> Vec<Vec<f64>> {
        let mut v = vec![0.0; 2 * h + 1];
        v[2] = -0.5; // sin(w t) = Re(-i e^{i w t})
        v[3] = 0.8;
        v[5] = -0.3;
        vec![v]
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
        let mut problem = HarmonicProblem::new(
            h,
            vec![law],
            vec![0.0],
            2.0,
            vec![vec![Complex64::new(1.0, 0.0)]; h + 1],
            vec![vec![zc]; h + 1],
        )
        .unwrap();
        problem.stiffness_variation_n_per_m = varying_stiffness(h);
        problem.validate().unwrap();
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
        let (p2, k2) = (two(&coeffs), two(&problem.stiffness_variation_n_per_m[0]));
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

    fn check_jacobian(gap_damping_n_s_per_m: Vec<f64>, fundamental_rad_s: f64) {
        check_jacobian_with(gap_damping_n_s_per_m, fundamental_rad_s, Vec::new());
    }

    fn check_jacobian_with(
        gap_damping_n_s_per_m: Vec<f64>,
        fundamental_rad_s: f64,
        stiffness_variation_n_per_m: Vec<Vec<f64>>,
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
            laws: vec![law],
            damping_n_s_per_m: vec![0.0],
            fundamental_rad_s,
            // alpha = 1 at every harmonic makes J = I + dG/dP.
            receptance: vec![vec![Complex64::new(1.0, 0.0)]; h + 1],
            linear_response: vec![vec![c]; h + 1],
            gap_damping_n_s_per_m,
            stiffness_variation_n_per_m,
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
