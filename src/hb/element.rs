//! Non-linear elements of the harmonic-balance problem: force laws acting on the condensed
//! non-linear coordinates q, on top of the linear part that the linear model already holds.
//!
//! ```text
//! R_k = Q_k + sum_e alpha_k[:, c(e)] G_{e,k}(Q) - q_lin_k,   k = 0..H       (thesis eq. 3.20)
//! ```
//!
//! Element e acts on its coordinates c(e) and gives, from the coefficients of those
//! coordinates and the phase theta = w t of every time sample, the one-sided harmonics
//! G_{e,k} of its correction force on each of them and, for Newton, its Jacobian block
//! dG_e / dQ_c(e) ((q nh) x (q nh), q = |c(e)|, nh = 2H+1, rows and columns in the hb layout,
//! coordinate-major). The residual ([`super::residual`]) sums the elements and scatters the
//! blocks without asking which kind it holds; a bearing clearance (a 2-D dead zone on x and y)
//! is another element of the same kind, over two coordinates.
//!
//! The one kind today is the gear mesh ([`MeshContact`]), on one coordinate p:
//!
//! ```text
//! g(p, p', theta) = k_h (f_b(p) - p) + dk(theta) f_b(p) - c_gap chi(|p| < b) p'
//! ```
//!
//! (law in [`crate::mesh::law`]). Its dead-zone and gap-damper parts are piecewise linear in
//! p and p': their harmonics and Jacobian are exact integrals over the contact intervals
//! ([`super::exact`]); the parametric part dk(theta) f_b(p) is sampled (alternating
//! frequency-time, Cameron & Griffin 1989), with the Toeplitz-plus-Hankel Jacobian of the
//! sampled map (see [`super::residual`]).

use num_complex::Complex64;

use super::clearance::{BearingContact, ClearanceScratch};
use super::exact::{self, ExactScratch};
use super::fourier::{self, FourierWorkspace};
use super::HbError;
use crate::mesh::law::{MeshForce, MeshLaw};

/// A gear mesh as a non-linear element: the force law of its relative displacement p (the
/// coordinate `coordinate`) and the time-varying part of its stiffness.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshContact {
    /// Index of p among the condensed coordinates.
    pub coordinate: usize,
    /// Law, mesh damping and damping switched off in the gap.
    pub force: MeshForce,
    /// Time-varying part dk(theta) = k(theta) - k_h (N/m) as real Fourier coefficients over
    /// the fundamental period in the hb layout (2H+1, mean entry 0: the mean is the law's
    /// k_h); empty: constant stiffness.
    pub stiffness_variation_n_per_m: Vec<f64>,
}

impl MeshContact {
    /// A mesh on `coordinate` with law `law`, damper `damping_n_s_per_m` (N s/m) that always
    /// acts, and a constant stiffness.
    pub fn new(coordinate: usize, law: MeshLaw, damping_n_s_per_m: f64) -> Self {
        MeshContact {
            coordinate,
            force: MeshForce {
                law,
                damping_n_s_per_m,
                gap_damping_n_s_per_m: 0.0,
            },
            stiffness_variation_n_per_m: Vec::new(),
        }
    }

    /// The elastic law (k_h, b).
    pub fn law(&self) -> &MeshLaw {
        &self.force.law
    }

    /// True when the stiffness varies over the period.
    pub fn has_varying_stiffness(&self) -> bool {
        !self.stiffness_variation_n_per_m.is_empty()
    }

    /// Harmonics of the correction force of this mesh (see [`NonlinearElement::evaluate`]).
    fn evaluate(
        &self,
        coeffs: &[f64],
        harmonics: usize,
        fundamental_rad_s: f64,
        s: &mut ElementScratch,
        out: ElementOutput<'_>,
    ) {
        let h = harmonics;
        let nh = fourier::coefficient_count(h);
        let own = &coeffs[self.coordinate * nh..(self.coordinate + 1) * nh];
        let with_jacobian = out.block.is_some();
        let law = self.force.law;
        s.fourier.synthesize(own, &mut s.p_samples);
        let g_two = &mut s.g_two_sided[..h + 1];
        let mut gap_active = false;
        if let Some(pieces) = law.pieces() {
            exact::harmonics(
                own,
                &s.p_samples,
                &pieces,
                g_two,
                with_jacobian.then_some(&mut s.gamma[..]),
                &mut s.exact,
            );
            let gap = self.force.gap_damping_n_s_per_m;
            if gap > 0.0 && law.half_backlash_m() > 0.0 {
                gap_active = true;
                exact::add_gap_damping(
                    own,
                    law.half_backlash_m(),
                    gap * fundamental_rad_s,
                    g_two,
                    with_jacobian.then_some(&mut s.gap_block[..]),
                    &mut s.exact,
                );
            }
        } else {
            // A law that is not piecewise linear (none ships today: both MeshLaw variants
            // give pieces) is sampled. Without a Jacobian the derivative samples stay 0; they
            // share the complex FFT with the force samples, so the force harmonics round
            // differently with and without a Jacobian (residual_rounding_depends_on_jacobian).
            for (i, &p) in s.p_samples.iter().enumerate() {
                s.g_samples[i] = law.correction_force_n(p);
                s.dg_samples[i] = if with_jacobian {
                    law.correction_stiffness_n_per_m(p)
                } else {
                    0.0
                };
            }
            s.fourier
                .analyze_pair(&s.g_samples, &s.dg_samples, g_two, &mut s.gamma);
        }
        if self.has_varying_stiffness() {
            self.add_stiffness_variation(h, s, with_jacobian);
        }
        let g_two = &s.g_two_sided[..h + 1];
        out.harmonics[0] = Complex64::new(g_two[0].re, 0.0);
        for (one_sided, two_sided) in out.harmonics[1..=h].iter_mut().zip(&g_two[1..]) {
            *one_sided = two_sided * 2.0;
        }
        if let Some(block) = out.block {
            out.mean_slope[0] = s.gamma[0].re;
            toeplitz_hankel_block(&s.gamma, h, block);
            // The damper switched off in the gap has its own block (not Toeplitz-plus-Hankel
            // in Gamma: it depends on p' and on where the gap begins and ends).
            if gap_active {
                for (d, g) in block.iter_mut().zip(&s.gap_block) {
                    *d += g;
                }
            }
        }
    }

    /// Adds the parametric term dk(t) f_b(p(t)) to `s.g_two_sided` and its derivative
    /// dk(t) f_b'(p(t)) to `s.gamma`, by AFT on the samples of p in `s.p_samples`. Sampled, not
    /// exact: for b = 0 the product is band-limited to 2H and N > 3H makes it exact; at the
    /// gap edges f_b has a kink, whose aliasing falls off like 1/N^2 (its derivative's like
    /// 1/N). Without a Jacobian the derivative samples stay 0 (see the sampled law above).
    fn add_stiffness_variation(&self, h: usize, s: &mut ElementScratch, with_jacobian: bool) {
        let law = self.force.law;
        s.fourier
            .synthesize(&self.stiffness_variation_n_per_m, &mut s.dk_samples);
        for i in 0..s.p_samples.len() {
            let (p, dk) = (s.p_samples[i], s.dk_samples[i]);
            s.g_samples[i] = dk * law.dead_zone_m(p);
            s.dg_samples[i] = if with_jacobian {
                dk * law.dead_zone_slope(p)
            } else {
                0.0
            };
        }
        let (g_extra, gam_extra) = (&mut s.g_extra[..h + 1], &mut s.gamma_extra[..]);
        s.fourier
            .analyze_pair(&s.g_samples, &s.dg_samples, g_extra, gam_extra);
        for (g, e) in s.g_two_sided[..h + 1].iter_mut().zip(g_extra.iter()) {
            *g += e;
        }
        if with_jacobian {
            for (g, e) in s.gamma.iter_mut().zip(gam_extra.iter()) {
                *g += e;
            }
        }
    }

    fn validate(
        &self,
        element: usize,
        coordinates: usize,
        harmonics: usize,
    ) -> Result<(), HbError> {
        let invalid = |reason: String| HbError::InvalidElement { element, reason };
        if self.coordinate >= coordinates {
            return Err(invalid(format!(
                "acts on coordinate {} of a problem with {coordinates}",
                self.coordinate
            )));
        }
        self.force.validate().map_err(invalid)?;
        let v = &self.stiffness_variation_n_per_m;
        if !v.is_empty() {
            let nh = fourier::coefficient_count(harmonics);
            if v.len() != nh {
                return Err(HbError::DimensionMismatch {
                    what: format!("elements[{element}].stiffness_variation_n_per_m"),
                    expected: nh,
                    found: v.len(),
                });
            }
            if let Some(index) = v.iter().position(|x| !x.is_finite()) {
                return Err(HbError::NonFinite {
                    what: format!("elements[{element}].stiffness_variation_n_per_m"),
                    index,
                });
            }
            if v[0] != 0.0 {
                return Err(HbError::OutOfRange {
                    what: format!("elements[{element}].stiffness_variation_n_per_m[0]"),
                    value: v[0],
                    reason: "the mean of the stiffness variation must be 0 (the mean stiffness is the law's)".into(),
                });
            }
        }
        Ok(())
    }
}

/// One non-linear element of a [`super::HarmonicProblem`] (see the module doc). A value: the
/// residual asks an element for its coordinates, its harmonics and its Jacobian block, never
/// which kind it is.
#[derive(Debug, Clone, PartialEq)]
pub enum NonlinearElement {
    /// A gear mesh with backlash, damper and time-varying stiffness on one coordinate.
    Mesh(MeshContact),
    /// A bearing with radial clearance on two coordinates (ux, uy of its node).
    Bearing(BearingContact),
}

/// Where an element writes what it computes: the one-sided harmonics of its force on each
/// of its coordinates (q (H+1), coordinate-major) and, if a block is given, its Jacobian
/// block ((q nh)^2, row-major) and the small-amplitude gain dG_0/dQ_0 of each coordinate
/// (the describing-function method's fallback gain; q entries; left as is without a block).
pub(crate) struct ElementOutput<'a> {
    /// One-sided harmonics of the force on each coordinate (N), q (H+1).
    pub harmonics: &'a mut [Complex64],
    /// dG_0/dQ_0 of each coordinate (N/m), q entries.
    pub mean_slope: &'a mut [f64],
    /// The Jacobian block (N/m), (q nh)^2, row-major; None: force harmonics only.
    pub block: Option<&'a mut [f64]>,
}

impl NonlinearElement {
    /// One mesh element per law, law j on coordinate j with damping `damping_n_s_per_m[j]`
    /// (N s/m, always acting) and a constant stiffness: the problem of m uncoupled meshes
    /// that the thesis solves.
    pub fn meshes(laws: &[MeshLaw], damping_n_s_per_m: &[f64]) -> Vec<NonlinearElement> {
        laws.iter()
            .zip(damping_n_s_per_m)
            .enumerate()
            .map(|(j, (&law, &c))| NonlinearElement::Mesh(MeshContact::new(j, law, c)))
            .collect()
    }

    /// True when this element's force harmonics round differently with and without its
    /// Jacobian: a sampled law or a varying stiffness shares one complex FFT between the
    /// force and derivative samples, and the derivative samples are zero without a
    /// Jacobian. Newton then evaluates every trial with its Jacobian, so that the accept
    /// tests see the same residual as before deferred Jacobians (src/hb/newton.rs).
    pub(crate) fn residual_rounding_depends_on_jacobian(&self) -> bool {
        match self {
            NonlinearElement::Mesh(mesh) => {
                mesh.has_varying_stiffness() || mesh.force.law.pieces().is_none()
            }
            NonlinearElement::Bearing(_) => false,
        }
    }

    /// The coordinates this element acts on (indices among the condensed coordinates).
    pub fn coordinates(&self) -> &[usize] {
        match self {
            NonlinearElement::Mesh(mesh) => std::slice::from_ref(&mesh.coordinate),
            NonlinearElement::Bearing(bearing) => &bearing.coordinates,
        }
    }

    /// The gear mesh this element is, if it is one.
    pub fn as_mesh(&self) -> Option<&MeshContact> {
        match self {
            NonlinearElement::Mesh(mesh) => Some(mesh),
            NonlinearElement::Bearing(_) => None,
        }
    }

    /// The bearing clearance this element is, if it is one.
    pub fn as_bearing(&self) -> Option<&BearingContact> {
        match self {
            NonlinearElement::Bearing(bearing) => Some(bearing),
            NonlinearElement::Mesh(_) => None,
        }
    }

    /// A length (m) that sets the scale of the response when there is no excitation: the
    /// half backlash of a mesh, the radial clearance of a bearing.
    pub fn reference_length_m(&self) -> f64 {
        match self {
            NonlinearElement::Mesh(mesh) => mesh.law().half_backlash_m(),
            NonlinearElement::Bearing(bearing) => bearing.law.clearance_m,
        }
    }

    /// Largest |dG/dQ| (N/m) the element can have on its coordinates: k_h for a mesh (the
    /// bound of a single-harmonic gain in the describing-function method), the radial
    /// stiffness for a bearing in clearance.
    pub fn stiffness_bound_n_per_m(&self) -> f64 {
        match self {
            NonlinearElement::Mesh(mesh) => mesh.law().stiffness_n_per_m(),
            NonlinearElement::Bearing(bearing) => bearing.law.stiffness_n_per_m,
        }
    }

    /// Adds to `shift_m` (m, one entry per coordinate) the static response -alpha_0 G_0 to the
    /// constant correction force G_0 of this element when the motion stays in permanent
    /// contact on the side of the linear mean response `linear_mean_m` (m, of every
    /// coordinate); `receptance_0` is alpha_0 (m x m, row-major, real). For a mesh,
    /// G_0 = -s k_h b with s the sign of its mean p (+1 if zero).
    pub fn add_permanent_contact_shift(
        &self,
        receptance_0: &[Complex64],
        linear_mean_m: &[f64],
        shift_m: &mut [f64],
    ) {
        let m = shift_m.len();
        match self {
            NonlinearElement::Mesh(mesh) => {
                let c = mesh.coordinate;
                let s = if linear_mean_m[c] < 0.0 { -1.0 } else { 1.0 };
                let law = mesh.law();
                for (i, shift) in shift_m.iter_mut().enumerate() {
                    *shift += receptance_0[i * m + c].re
                        * s
                        * law.stiffness_n_per_m()
                        * law.half_backlash_m();
                }
            }
            NonlinearElement::Bearing(bearing) => {
                bearing.add_permanent_contact_shift(receptance_0, linear_mean_m, shift_m)
            }
        }
    }

    /// Checks the element against a problem of `coordinates` coordinates and `harmonics`
    /// harmonics; `element` is its index, for the message.
    pub fn validate(
        &self,
        element: usize,
        coordinates: usize,
        harmonics: usize,
    ) -> Result<(), HbError> {
        match self {
            NonlinearElement::Mesh(mesh) => mesh.validate(element, coordinates, harmonics),
            NonlinearElement::Bearing(bearing) => bearing.validate(element, coordinates),
        }
    }

    /// Size of the element's Jacobian block: (q (2H+1))^2.
    pub(crate) fn block_len(&self, harmonics: usize) -> usize {
        let w = self.coordinates().len() * fourier::coefficient_count(harmonics);
        w * w
    }

    /// Harmonics (and Jacobian block) of the element's correction force at the coefficients
    /// `coeffs` of every coordinate (hb layout), fundamental `fundamental_rad_s` (rad/s).
    pub(crate) fn evaluate(
        &self,
        coeffs: &[f64],
        harmonics: usize,
        fundamental_rad_s: f64,
        scratch: &mut ElementScratch,
        out: ElementOutput<'_>,
    ) {
        match self {
            NonlinearElement::Mesh(mesh) => {
                mesh.evaluate(coeffs, harmonics, fundamental_rad_s, scratch, out)
            }
            NonlinearElement::Bearing(bearing) => bearing.evaluate(
                coeffs,
                harmonics,
                &mut scratch.fourier,
                &mut scratch.clearance,
                out,
            ),
        }
    }
}

/// Buffers and FFT plan of the element evaluations for one (H, N): samples, two-sided
/// harmonics, Gamma and the gap-damper block of the element being evaluated.
#[derive(Debug)]
pub(crate) struct ElementScratch {
    pub fourier: FourierWorkspace,
    p_samples: Vec<f64>,
    g_samples: Vec<f64>,
    dg_samples: Vec<f64>,
    /// Samples of a mesh's stiffness variation dk(t) (N/m).
    dk_samples: Vec<f64>,
    g_two_sided: Vec<Complex64>,
    /// Two-sided Gamma_n (n = 0..2H) of the element being evaluated.
    gamma: Vec<Complex64>,
    /// Two-sided harmonics of a parametric term (G and Gamma parts).
    g_extra: Vec<Complex64>,
    gamma_extra: Vec<Complex64>,
    /// Jacobian block of a damper switched off in the gap (nh x nh).
    gap_block: Vec<f64>,
    exact: ExactScratch,
    /// Sample buffers of bearing clearances (sized on first use).
    clearance: ClearanceScratch,
}

impl ElementScratch {
    /// Buffers for H = `harmonics` and N = `samples` time samples.
    pub fn new(harmonics: usize, samples: usize) -> Self {
        let h = harmonics;
        let nh = fourier::coefficient_count(h);
        let zc = Complex64::new(0.0, 0.0);
        ElementScratch {
            fourier: FourierWorkspace::new(h, samples),
            p_samples: vec![0.0; samples],
            g_samples: vec![0.0; samples],
            dg_samples: vec![0.0; samples],
            dk_samples: vec![0.0; samples],
            g_two_sided: vec![zc; h + 1],
            gamma: vec![zc; 2 * h + 1],
            g_extra: vec![zc; h + 1],
            gamma_extra: vec![zc; 2 * h + 1],
            gap_block: vec![0.0; nh * nh],
            exact: ExactScratch::default(),
            clearance: ClearanceScratch::default(),
        }
    }
}

/// The real Jacobian block d(G one-sided)/d(coeffs) (nh x nh, row-major) of a force whose
/// sampled derivative dg/dq has the two-sided coefficients `gamma` (n = 0..2H): with
/// dP_l = a + i b,
///
/// ```text
/// dG_0 = Gamma_0 dP_0 + sum_l Re( conj(Gamma_l) dP_l ),
/// dG_k = 2 Gamma_k dP_0 + sum_l ( Gamma_{k-l} dP_l + Gamma_{k+l} conj(dP_l) ),
/// ```
///
/// a Toeplitz (k-l) plus Hankel (k+l) structure.
pub(super) fn toeplitz_hankel_block(gamma: &[Complex64], h: usize, b: &mut [f64]) {
    let nh = fourier::coefficient_count(h);
    let g = |idx: isize| -> Complex64 {
        if idx >= 0 {
            gamma[idx as usize]
        } else {
            gamma[(-idx) as usize].conj()
        }
    };
    b[0] = g(0).re;
    for l in 1..=h {
        let gl = g(l as isize);
        b[2 * l - 1] = gl.re;
        b[2 * l] = gl.im;
    }
    // Rows 2k - 1 and 2k, entries 2l - 1 and 2l of each: T = gamma_(k-l) (its conjugate
    // gamma_(l-k) for l > k) and H = gamma_(k+l), written without a branch or an index check
    // per entry (the same values; the block was 2.7 % of the two-stage sweep).
    let rows = &mut b[nh..nh * nh];
    for (k, pair) in (1..=h).zip(rows.chunks_exact_mut(2 * nh)) {
        let (re_row, im_row) = pair.split_at_mut(nh);
        let gk = gamma[k];
        re_row[0] = 2.0 * gk.re;
        im_row[0] = 2.0 * gk.im;
        let hankel = &gamma[k + 1..=k + h];
        let mut entries = re_row[1..]
            .chunks_exact_mut(2)
            .zip(im_row[1..].chunks_exact_mut(2))
            .zip(hankel);
        let write = |re: &mut [f64], im: &mut [f64], t: Complex64, hk: &Complex64| {
            re[0] = t.re + hk.re;
            re[1] = -t.im + hk.im;
            im[0] = t.im + hk.im;
            im[1] = t.re - hk.re;
        };
        // l = 1..=k: T = gamma_(k-1) down to gamma_0; l = k+1..=h: T = conj(gamma_(l-k)).
        for (((re, im), hk), t) in entries.by_ref().take(k).zip(gamma[..k].iter().rev()) {
            write(re, im, *t, hk);
        }
        for (((re, im), hk), t) in entries.zip(&gamma[1..]) {
            write(re, im, t.conj(), hk);
        }
    }
}
