//! A bearing with radial clearance as a non-linear element on two coordinates, the journal's
//! ux and uy at the bearing node (law in [`crate::elements::bearing::RadialClearance`]):
//!
//! ```text
//! g(u) = -k u min(1, c / |u|),   u = (ux, uy)
//! ```
//!
//! on top of the linear bearing k u that the linear model holds. The radial dead zone is not
//! piecewise linear in the coefficients (|u| couples both coordinates), so its harmonics are
//! sampled (alternating frequency-time, Cameron & Griffin 1989): ux(t), uy(t) at the N
//! uniform samples by inverse FFT, g and the 2 x 2 derivative dg/du at each sample, the
//! harmonics by forward FFT, and the Jacobian block of the sampled map from the two-sided
//! coefficients Gamma_ab of dg_a/du_b: one Toeplitz-plus-Hankel block per pair (a, b), as for
//! the mesh ([`super::residual`]). The map has a kink at |u| = c (the radial slope jumps
//! from -k to 0), whose aliasing falls off like 1/N^2 in the force (1/N in the Jacobian).

use num_complex::Complex64;

use super::element::{toeplitz_hankel_block, ElementOutput};
use super::fourier::{self, FourierWorkspace};
use super::HbError;
use crate::elements::bearing::RadialClearance;

/// A bearing in radial clearance: its law on the coordinates `coordinates` = [ux, uy].
#[derive(Debug, Clone, PartialEq)]
pub struct BearingContact {
    /// Indices of ux and uy among the condensed coordinates.
    pub coordinates: [usize; 2],
    /// Radial stiffness and clearance.
    pub law: RadialClearance,
}

/// Sample buffers of [`BearingContact::evaluate`].
#[derive(Debug, Default)]
pub(crate) struct ClearanceScratch {
    x: Vec<f64>,
    y: Vec<f64>,
    gx: Vec<f64>,
    gy: Vec<f64>,
    jxx: Vec<f64>,
    jxy: Vec<f64>,
    jyy: Vec<f64>,
    zero: Vec<f64>,
    gx_two: Vec<Complex64>,
    gy_two: Vec<Complex64>,
    gam_xx: Vec<Complex64>,
    gam_yy: Vec<Complex64>,
    gam_xy: Vec<Complex64>,
    unused: Vec<Complex64>,
    part: Vec<f64>,
}

impl ClearanceScratch {
    fn ensure(&mut self, h: usize, n: usize) {
        if self.x.len() == n && self.gx_two.len() == h + 1 {
            return;
        }
        let zc = Complex64::new(0.0, 0.0);
        let nh = fourier::coefficient_count(h);
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.gx,
            &mut self.gy,
            &mut self.jxx,
            &mut self.jxy,
            &mut self.jyy,
            &mut self.zero,
        ] {
            *v = vec![0.0; n];
        }
        self.gx_two = vec![zc; h + 1];
        self.gy_two = vec![zc; h + 1];
        for v in [
            &mut self.gam_xx,
            &mut self.gam_yy,
            &mut self.gam_xy,
            &mut self.unused,
        ] {
            *v = vec![zc; 2 * h + 1];
        }
        self.part = vec![0.0; nh * nh];
    }
}

impl BearingContact {
    /// Harmonics (and Jacobian block) of the correction force (see
    /// [`super::NonlinearElement::evaluate`]).
    pub(crate) fn evaluate(
        &self,
        coeffs: &[f64],
        harmonics: usize,
        fourier_ws: &mut FourierWorkspace,
        s: &mut ClearanceScratch,
        out: ElementOutput<'_>,
    ) {
        let h = harmonics;
        let nh = fourier::coefficient_count(h);
        let n = fourier_ws.samples();
        s.ensure(h, n);
        let [cx, cy] = self.coordinates;
        fourier_ws.synthesize(&coeffs[cx * nh..(cx + 1) * nh], &mut s.x);
        fourier_ws.synthesize(&coeffs[cy * nh..(cy + 1) * nh], &mut s.y);
        let with_jacobian = out.block.is_some();
        for i in 0..n {
            let [gx, gy] = self.law.correction_force_n(s.x[i], s.y[i]);
            s.gx[i] = gx;
            s.gy[i] = gy;
            if with_jacobian {
                let [a, b, d] = self.law.correction_stiffness_n_per_m(s.x[i], s.y[i]);
                s.jxx[i] = a;
                s.jxy[i] = b;
                s.jyy[i] = d;
            }
        }
        fourier_ws.analyze_pair(&s.gx, &s.gy, &mut s.gx_two, &mut s.gy_two);
        for (a, two) in [&s.gx_two, &s.gy_two].into_iter().enumerate() {
            let one = &mut out.harmonics[a * (h + 1)..(a + 1) * (h + 1)];
            one[0] = Complex64::new(two[0].re, 0.0);
            for (o, t) in one[1..].iter_mut().zip(&two[1..]) {
                *o = t * 2.0;
            }
        }
        let Some(block) = out.block else {
            return;
        };
        fourier_ws.analyze_pair(&s.jxx, &s.jyy, &mut s.gam_xx, &mut s.gam_yy);
        fourier_ws.analyze_pair(&s.jxy, &s.zero, &mut s.gam_xy, &mut s.unused);
        out.mean_slope[0] = s.gam_xx[0].re;
        out.mean_slope[1] = s.gam_yy[0].re;
        let width = 2 * nh;
        // dg/du is symmetric: the (x, y) and (y, x) blocks share Gamma_xy.
        for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let gamma = match (a, b) {
                (0, 0) => &s.gam_xx,
                (1, 1) => &s.gam_yy,
                _ => &s.gam_xy,
            };
            toeplitz_hankel_block(gamma, h, &mut s.part);
            for i in 0..nh {
                let row = (a * nh + i) * width + b * nh;
                block[row..row + nh].copy_from_slice(&s.part[i * nh..(i + 1) * nh]);
            }
        }
    }

    /// Adds the static shift of permanent contact (see
    /// [`super::NonlinearElement::add_permanent_contact_shift`]): with the journal on the race
    /// along the direction e of its linear mean displacement, the correction's mean is
    /// G_0 = -k c e, so shift = alpha_0 k c e (nothing when the linear mean is at the centre).
    pub(crate) fn add_permanent_contact_shift(
        &self,
        receptance_0: &[Complex64],
        linear_mean_m: &[f64],
        shift_m: &mut [f64],
    ) {
        let m = shift_m.len();
        let [cx, cy] = self.coordinates;
        let (x, y) = (linear_mean_m[cx], linear_mean_m[cy]);
        let r = x.hypot(y);
        if r == 0.0 {
            return;
        }
        let kc = self.law.stiffness_n_per_m * self.law.clearance_m;
        let (gx, gy) = (-kc * x / r, -kc * y / r);
        for (i, shift) in shift_m.iter_mut().enumerate() {
            *shift -= receptance_0[i * m + cx].re * gx + receptance_0[i * m + cy].re * gy;
        }
    }

    pub(crate) fn validate(&self, element: usize, coordinates: usize) -> Result<(), HbError> {
        let invalid = |reason: String| HbError::InvalidElement { element, reason };
        let [cx, cy] = self.coordinates;
        if cx >= coordinates || cy >= coordinates || cx == cy {
            return Err(invalid(format!(
                "acts on coordinates {cx} and {cy} of a problem with {coordinates} (two distinct ones needed)"
            )));
        }
        self.law.validate().map_err(invalid)
    }
}
