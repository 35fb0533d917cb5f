//! Tooth and mesh compliance at a contact point, per unit face width (m^2/N = m per N/m).
//!
//! **Tooth bending, shear and radial compression** as a tapered cantilever over the true
//! tooth form (involute + generated trochoidal fillet, [`crate::ldp::geometry`]), clamped at
//! the root chord (the junction of the fillet with the root circle). This is the continuous
//! form of the segment sums of Cornell (1981) / Yoon & Rao (1996), thesis eqs. 2.21-2.25: by
//! Castigliano, the deflection along the load line of a load at (x_c, y_c) with load angle
//! beta (between the load line and the normal to the centre line) is
//!
//! ```text
//! q_b = 1/E' int_{y0}^{y_c} [cos(beta) (y_c - y) - sin(beta) x_c]^2 / I(y) dy
//! q_s = 1.2 cos^2(beta) / G  int_{y0}^{y_c} dy / A(y)
//! q_a = sin^2(beta) / E'     int_{y0}^{y_c} dy / A(y)
//! ```
//!
//! with I = (2h)^3/12, A = 2h per unit width, h(y) the half thickness, E' = E/(1 - nu^2)
//! (plane strain: gear teeth are wide compared with their thickness) and G = E/(2(1 + nu)).
//! The segment sums 2.21-2.23 are this integral with piecewise-constant h; here it is
//! evaluated with 4-point Gauss-Legendre on `profile_segments` segments in each of the fillet
//! (parameter: generating rotation) and the involute (parameter: radius), with the exact
//! profile at each Gauss point, so it converges fast (8 segments: 1e-8 relative, see tests).
//!
//! **Fillet foundation** (tooth base and gear body): Sainsot, Velex & Duverger,
//! "Contribution of gear body to tooth deflections - a new bidimensional analytical formula",
//! J. Mech. Des. 126 (2004) 748-752:
//!
//! ```text
//! q_f = cos^2(beta)/E [ L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2 beta) ]
//! X*  = A/theta_f^2 + B h_fi^2 + C h_fi/theta_f + D/theta_f + E h_fi + F,  h_fi = r_f / r_int
//! ```
//!
//! u_f is the distance along the centre line from the root circle to the intersection of the
//! load line, S_f = 2 r_f theta_f the root-circle arc of the tooth, theta_f the angle of the
//! fillet's junction with the root circle (coefficients below, from the paper). E is used as
//! published (the formula is a fit to plane-strain finite elements).
//!
//! **Internal gears** (ring): the same cantilever over the ring's tooth form in the frame
//! y = -(distance from the centre), so that y grows from the root (outside) to the tip
//! (inside); the load pushes the tooth towards its root, and its angle to the normal of the
//! centre line is beta = alpha_c + psi_c (external: alpha_c - psi_c). Sainsot's foundation
//! formula, a fit for external gears, is applied with the ring's own theta_f, S_f, u_f and beta,
//! and with h_fi = r_f / r_int for r_int = 2 r_f - r_rim, i.e. a body of the same radial depth
//! below the root circle as the ring's rim (docs/ldp.md, "Internal gears").
//!
//! **Hertzian contact**: Weber's formula for the approach of the contact point relative to
//! the tooth centre line at depth h_i = x_c / cos(beta) along the load line (Weber 1949, the
//! basis of Weber-Banaschek and of ISO 6336's stiffness background):
//!
//! ```text
//! delta_H = w sum_i 2 (1 - nu_i^2)/(pi E_i) [ ln(2 h_i / a) - nu_i / (2 (1 - nu_i)) ]
//! a^2     = 4 w R' / (pi E*),   1/E* = sum_i (1 - nu_i^2)/E_i,   R' = l1 l2 / (l1 + l2)
//! ```
//!
//! with w the line load and l_i the roll distances (involute radii of curvature; an internal
//! gear's concave flank enters with -l2, so that 1/R' = 1/l1 - 1/l2). It is only
//! the local approach down to the centre line, the point whose deflection the cantilever
//! gives, so the tooth core is not counted twice. The approach is non-linear in w (stiffening
//! with load); its secant and tangent compliances differ by sum_i (1 - nu_i^2)/(pi E_i).

use crate::ldp::error::LdpError;
use crate::ldp::geometry::ToothForm;

/// Sainsot et al. (2004) coefficients [A, B, C, D, E, F] for L*, M*, P*, Q*.
const SAINSOT: [[f64; 6]; 4] = [
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [
        -6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904,
    ],
];

/// 4-point Gauss-Legendre nodes and weights on [-1, 1].
const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// Compliances of one tooth at one contact point, per unit face width (m^2/N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToothPointCompliance {
    /// Cantilever bending, m^2/N.
    pub bending: f64,
    /// Cantilever shear, m^2/N.
    pub shear: f64,
    /// Radial compression of the cantilever, m^2/N.
    pub axial: f64,
    /// Fillet foundation (gear body), m^2/N.
    pub foundation: f64,
    /// Depth of the centre-line point below the contact point along the load line, m
    /// (Weber's h).
    pub weber_depth_m: f64,
    /// Load angle beta between the load line and the normal to the centre line, rad.
    pub load_angle_rad: f64,
}

impl ToothPointCompliance {
    /// Sum of the load-independent parts, m^2/N.
    pub fn structural(&self) -> f64 {
        self.bending + self.shear + self.axial + self.foundation
    }
}

/// The fillet's quadrature points of a tooth form (x, y, dy/dphi and the weight 0.5 dphi w
/// of each Gauss point, root to form point): they do not depend on where the tooth is
/// loaded, so a load-distribution model computes them once per gear rather than at every
/// contact position.
#[derive(Debug, Clone)]
pub(crate) struct FilletSamples {
    points: Vec<[f64; 4]>,
    /// Segments per part of the profile (at least one); the involute part uses as many.
    segments: usize,
}

impl FilletSamples {
    /// The samples of `form` over `segments` Gauss-Legendre segments (at least one).
    pub(crate) fn new(form: &ToothForm, segments: usize) -> Self {
        let n = segments.max(1);
        let (p0, p1) = (form.phi_start, form.phi_form);
        let dp = (p1 - p0) / n as f64;
        let mut points = Vec::with_capacity(4 * n);
        for i in 0..n {
            let a = p0 + dp * i as f64;
            for (t, w) in GAUSS4 {
                let phi = a + 0.5 * dp * (t + 1.0);
                let (x, y) = form.fillet_point(phi);
                let (_, dy) = form.fillet_derivative(phi);
                points.push([x, y, dy, 0.5 * dp * w]);
            }
        }
        FilletSamples {
            points,
            segments: n,
        }
    }
}

/// Compliance of a tooth loaded at roll distance `roll_distance_m` (from its own base
/// tangency point) by a normal load along the line of action, with the form's fillet samples
/// `fillet` ([`FilletSamples::new`] of the same form; the involute part takes as many
/// segments).
pub(crate) fn tooth_compliance(
    form: &ToothForm,
    fillet: &FilletSamples,
    youngs_modulus_pa: f64,
    poisson_ratio: f64,
    roll_distance_m: f64,
) -> Result<ToothPointCompliance, LdpError> {
    let rb = form.base_radius;
    let rc = (rb * rb + roll_distance_m * roll_distance_m).sqrt();
    let (xc, yc, beta) = form.load_point(roll_distance_m);
    let (sb, cb) = beta.sin_cos();
    let e_plane = youngs_modulus_pa / (1.0 - poisson_ratio * poisson_ratio);
    let shear_modulus = youngs_modulus_pa / (2.0 * (1.0 + poisson_ratio));

    // Integrals over the cantilever: J_b = int m(y)^2 / I, J_a = int 1 / A.
    let mut jb = 0.0;
    let mut ja = 0.0;
    let mut add = |x: f64, y: f64, dy: f64, w: f64| {
        let h = x;
        let moment_arm = cb * (yc - y) - sb * xc;
        let inertia = 2.0 * h * h * h / 3.0;
        jb += w * moment_arm * moment_arm / inertia * dy;
        ja += w / (2.0 * h) * dy;
    };
    let n = fillet.segments;
    // Fillet part, parameter phi from the root to the form point.
    for &[x, y, dy, w] in &fillet.points {
        add(x, y, dy, w);
    }
    // Involute part, parameter r from the form radius to the contact radius.
    let rf = form.form_radius();
    let dr = (rc - rf) / n as f64;
    // From the form circle towards the tip: outwards on an external tooth, inwards on an
    // internal one (whose cantilever frame has y growing inwards).
    if if form.internal { dr < 0.0 } else { dr > 0.0 } {
        for i in 0..n {
            let a = rf + dr * i as f64;
            for (t, w) in GAUSS4 {
                let r = a + 0.5 * dr * (t + 1.0);
                let ((x, y), (_, dy)) = form.involute_point_and_derivative(r);
                add(x, y, dy, 0.5 * dr * w);
            }
        }
    }
    let bending = jb / e_plane;
    let shear = 1.2 * cb * cb * ja / shear_modulus;
    let axial = sb * sb * ja / e_plane;

    // Sainsot fillet foundation.
    let theta_f = form.root_half_angle;
    let r_f = form.root_radius;
    let h_fi = r_f / form.bore_radius;
    let vars = [
        1.0 / (theta_f * theta_f),
        h_fi * h_fi,
        h_fi / theta_f,
        1.0 / theta_f,
        h_fi,
        1.0,
    ];
    let coef = |k: usize| -> f64 { SAINSOT[k].iter().zip(vars.iter()).map(|(c, v)| c * v).sum() };
    let (l, m, p, q) = (coef(0), coef(1), coef(2), coef(3));
    let u_f = yc - xc * beta.tan() - form.root_y();
    let s_f = 2.0 * r_f * theta_f;
    let ratio = u_f / s_f;
    let foundation = cb * cb / youngs_modulus_pa
        * (l * ratio * ratio + m * ratio + p * (1.0 + q * beta.tan() * beta.tan()));

    let out = ToothPointCompliance {
        bending,
        shear,
        axial,
        foundation,
        weber_depth_m: xc / cb,
        load_angle_rad: beta,
    };
    let ok = [bending, shear, axial, foundation, out.weber_depth_m]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0);
    if !ok {
        return Err(LdpError::NonFinite {
            what: format!(
                "tooth compliance at roll distance {roll_distance_m:.4e} m: bending {bending:.3e}, shear \
                 {shear:.3e}, axial {axial:.3e}, foundation {foundation:.3e} m^2/N"
            ),
        });
    }
    Ok(out)
}

/// Weber's Hertzian approach of one contact point between two teeth (per unit face width).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct HertzContact {
    /// 2 (1 - nu_i^2) / (pi E_i) for each member, m^2/N.
    c: [f64; 2],
    /// nu_i / (2 (1 - nu_i)).
    nu_term: [f64; 2],
    /// ln(2 h_i).
    ln_2h: [f64; 2],
    /// a^2 = kappa * w.
    kappa: f64,
}

impl HertzContact {
    pub(crate) fn new(
        e: [f64; 2],
        nu: [f64; 2],
        weber_depth_m: [f64; 2],
        roll_distance_m: [f64; 2],
    ) -> Self {
        let c = [
            2.0 * (1.0 - nu[0] * nu[0]) / (std::f64::consts::PI * e[0]),
            2.0 * (1.0 - nu[1] * nu[1]) / (std::f64::consts::PI * e[1]),
        ];
        let inv_e_star = (1.0 - nu[0] * nu[0]) / e[0] + (1.0 - nu[1] * nu[1]) / e[1];
        let r_eq =
            roll_distance_m[0] * roll_distance_m[1] / (roll_distance_m[0] + roll_distance_m[1]);
        HertzContact {
            c,
            nu_term: [nu[0] / (2.0 * (1.0 - nu[0])), nu[1] / (2.0 * (1.0 - nu[1]))],
            ln_2h: [(2.0 * weber_depth_m[0]).ln(), (2.0 * weber_depth_m[1]).ln()],
            kappa: 4.0 * r_eq * inv_e_star / std::f64::consts::PI,
        }
    }

    /// Secant compliance delta_H / w at line load `w` (N/m), m^2/N.
    pub(crate) fn secant(&self, line_load_n_per_m: f64) -> f64 {
        let ln_a = 0.5 * (self.kappa * line_load_n_per_m).ln();
        (0..2)
            .map(|i| self.c[i] * (self.ln_2h[i] - ln_a - self.nu_term[i]))
            .sum()
    }

    /// Tangent compliance d(delta_H)/dw at line load `w` (N/m), m^2/N.
    pub(crate) fn tangent(&self, line_load_n_per_m: f64) -> f64 {
        self.secant(line_load_n_per_m) - 0.5 * (self.c[0] + self.c[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn concave_contact_uses_the_relative_curvature() {
        // Pinion flank radius l1 = 12 mm against a ring flank of l2 = 32 mm (concave): Weber's
        // approach with 1/R' = 1/l1 - 1/l2, written out here from the closed form.
        let (e, nu, h) = (2.06e11, 0.3, [3e-3, 4e-3]);
        let (l1, l2) = (0.012, 0.032);
        let hz = HertzContact::new([e; 2], [nu; 2], h, [l1, -l2]);
        let w = 1.0e5;
        let r_rel = 1.0 / (1.0 / l1 - 1.0 / l2);
        let e_star = 1.0 / (2.0 * (1.0 - nu * nu) / e);
        let a = (4.0 * w * r_rel / (std::f64::consts::PI * e_star)).sqrt();
        let c = 2.0 * (1.0 - nu * nu) / (std::f64::consts::PI * e);
        let nu_t = nu / (2.0 * (1.0 - nu));
        let expected = c * ((2.0 * h[0] / a).ln() - nu_t) + c * ((2.0 * h[1] / a).ln() - nu_t);
        // Same formula, two evaluations: round-off.
        assert!((hz.secant(w) / expected - 1.0).abs() < 1e-12);
        // The conforming contact is wider (a larger), hence stiffer than the convex one.
        let convex = HertzContact::new([e; 2], [nu; 2], h, [l1, l2]);
        assert!(hz.secant(w) < convex.secant(w));
    }

    #[test]
    fn hertz_tangent_is_derivative_of_approach() {
        let h = HertzContact::new([2.06e11; 2], [0.3; 2], [3e-3, 3.5e-3], [0.012, 0.02]);
        let w = 1.5e5;
        let dw = 1.0;
        let approach = |w: f64| h.secant(w) * w;
        let fd = (approach(w + dw) - approach(w - dw)) / (2.0 * dw);
        // Central difference of a smooth w ln w function: error ~ dw^2/w^2 ~ 1e-10.
        assert!((fd - h.tangent(w)).abs() < 1e-8 * h.tangent(w));
    }
}
