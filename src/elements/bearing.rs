//! Bearing: linear springs and dampers from one node to ground,
//! f = -[kxx kxy; kyx kyy] [ux; uy] - [cxx cxy; cyx cyy] [ux'; uy'] (thesis fig. 4.3),
//! plus optional axial, tilting and torsional springs. Cross-coupled terms may make K and C
//! non-symmetric (fluid-film bearings); that is kept.

use super::{Contribution, Element};

/// A bearing on one node.
#[derive(Debug, Clone)]
pub struct BearingElement {
    /// Node on its shaft.
    pub node: usize,
    /// Radial stiffness [[kxx, kxy], [kyx, kyy]] (N/m).
    pub stiffness_n_per_m: [[f64; 2]; 2],
    /// Radial damping [[cxx, cxy], [cyx, cyy]] (N s/m).
    pub damping_n_s_per_m: [[f64; 2]; 2],
    /// Axial stiffness (N/m).
    pub axial_n_per_m: f64,
    /// Tilting stiffness about x and y (N m/rad).
    pub tilt_n_m_per_rad: f64,
    /// Torsional stiffness to ground (N m/rad).
    pub torsional_n_m_per_rad: f64,
}

impl Element for BearingElement {
    fn contribution(&self) -> Contribution {
        let mut c = Contribution::zeros(vec![self.node]);
        for i in 0..2 {
            for j in 0..2 {
                c.stiffness[(i, j)] = self.stiffness_n_per_m[i][j];
                c.damping[(i, j)] = self.damping_n_s_per_m[i][j];
            }
        }
        c.stiffness[(2, 2)] = self.axial_n_per_m;
        c.stiffness[(3, 3)] = self.tilt_n_m_per_rad;
        c.stiffness[(4, 4)] = self.tilt_n_m_per_rad;
        c.stiffness[(5, 5)] = self.torsional_n_m_per_rad;
        c
    }
}

/// Radial clearance of a bearing: a radial dead zone of the journal displacement
/// u = (ux, uy), r = |u|,
///
/// ```text
/// F(u) = k (r - c) u / r   (r > c),   0   (r <= c)
/// ```
///
/// the elastic force the journal puts on the race (the race pushes back with -F), continuous
/// at r = c; c = 0 is the linear bearing F = k u. The linear part k u stays in the bearing's
/// element matrices, so what the non-linear solvers add is the correction
///
/// ```text
/// g(u) = F(u) - k u = -k u min(1, c / r),
/// dg/du = -k I (r <= c),   -k (c / r) (I - e e^T) (r > c),  e = u / r,
/// ```
///
/// the same law in harmonic balance, Floquet analysis and time integration. Only an
/// isotropic bearing (kxx = kyy = k, no cross-coupled stiffness) takes a clearance (checked
/// in the case validation); the bearing's damping acts at all times (as a mesh's damper
/// without `gap_damping`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RadialClearance {
    /// Radial stiffness k (N/m) in contact.
    pub stiffness_n_per_m: f64,
    /// Radial clearance c (m), > 0.
    pub clearance_m: f64,
}

impl RadialClearance {
    /// min(1, c / r): the share of k u that the correction takes away.
    fn share(&self, ux: f64, uy: f64) -> f64 {
        let r = ux.hypot(uy);
        if r > self.clearance_m {
            self.clearance_m / r
        } else {
            1.0
        }
    }

    /// True when the journal touches the race: r > c.
    pub fn in_contact(&self, ux_m: f64, uy_m: f64) -> bool {
        ux_m.hypot(uy_m) > self.clearance_m
    }

    /// Elastic bearing force F(u) (N) on the race, [Fx, Fy].
    pub fn force_n(&self, ux_m: f64, uy_m: f64) -> [f64; 2] {
        let s = 1.0 - self.share(ux_m, uy_m);
        let k = self.stiffness_n_per_m;
        [k * s * ux_m, k * s * uy_m]
    }

    /// Correction g(u) = F(u) - k u (N), [gx, gy].
    pub fn correction_force_n(&self, ux_m: f64, uy_m: f64) -> [f64; 2] {
        let s = self.share(ux_m, uy_m);
        let k = self.stiffness_n_per_m;
        [-k * s * ux_m, -k * s * uy_m]
    }

    /// dg/du (N/m) as [d gx/d ux, d gx/d uy (= d gy/d ux), d gy/d uy]; at r = c the value
    /// inside the clearance.
    pub fn correction_stiffness_n_per_m(&self, ux_m: f64, uy_m: f64) -> [f64; 3] {
        let k = self.stiffness_n_per_m;
        let r = ux_m.hypot(uy_m);
        if r > self.clearance_m {
            let (ex, ey) = (ux_m / r, uy_m / r);
            let a = -k * self.clearance_m / r;
            [a * (1.0 - ex * ex), -a * ex * ey, a * (1.0 - ey * ey)]
        } else {
            [-k, 0.0, -k]
        }
    }

    /// Checks k > 0 and c > 0, both finite.
    pub fn validate(&self) -> Result<(), String> {
        let (k, c) = (self.stiffness_n_per_m, self.clearance_m);
        if !(k.is_finite() && k > 0.0) {
            return Err(format!("radial stiffness {k} N/m must be finite and > 0"));
        }
        if !(c.is_finite() && c > 0.0) {
            return Err(format!("radial clearance {c} m must be finite and > 0"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clearance_law_is_continuous_and_its_slope_matches_differences() {
        let law = RadialClearance {
            stiffness_n_per_m: 2.0e8,
            clearance_m: 1.0e-5,
        };
        // Inside: no force; outside: k (r - c) along e.
        assert_eq!(law.force_n(3e-6, -4e-6), [0.0, 0.0]);
        let f = law.force_n(3e-5, 4e-5);
        let r = 5e-5;
        assert!((f[0] - 2e8 * (r - 1e-5) * 0.6).abs() < 1e-6);
        assert!((f[1] - 2e8 * (r - 1e-5) * 0.8).abs() < 1e-6);
        // Jacobian against central differences, outside the clearance.
        let (x, y, h) = (2.0e-5, -1.5e-5, 1e-11);
        let j = law.correction_stiffness_n_per_m(x, y);
        let gx = |x: f64, y: f64| law.correction_force_n(x, y);
        let dxx = (gx(x + h, y)[0] - gx(x - h, y)[0]) / (2.0 * h);
        let dxy = (gx(x, y + h)[0] - gx(x, y - h)[0]) / (2.0 * h);
        let dyx = (gx(x + h, y)[1] - gx(x - h, y)[1]) / (2.0 * h);
        let dyy = (gx(x, y + h)[1] - gx(x, y - h)[1]) / (2.0 * h);
        for (a, b) in [(j[0], dxx), (j[1], dxy), (j[1], dyx), (j[2], dyy)] {
            assert!((a - b).abs() < 1e-4 * 2e8, "{a} vs {b}");
        }
    }
}
