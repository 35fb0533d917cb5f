//! Non-linear mesh laws: the backlash dead zone (thesis section 2.3, eq. 2.17, Fig. 2.2).
//!
//! The elastic mesh force is k_h f_b(p) with the CONTINUOUS dead zone of total width 2b
//!
//! ```text
//! f_b(p) = p - b  (p > b),   0  (|p| <= b),   p + b  (p < -b).
//! ```
//!
//! The thesis prints k_h p outside the gap, which jumps by k_h b at the gap edges; the
//! continuous form is the standard one (Kahraman & Singh 1990) and the one DESIGN.md fixes.
//! The linear model already carries the mean mesh stiffness k_h, so the harmonic-balance
//! problem only sees the correction
//!
//! ```text
//! g(p) = k_h (f_b(p) - p) = -k_h b (p > b),  -k_h p (|p| <= b),  +k_h b (p < -b),
//! dg/dp = -k_h inside the open gap |p| < b, 0 outside.
//! ```
//!
//! At the two kinks p = +-b the one-sided derivative of the contact side (0) is taken; for
//! b = 0 this makes g and dg/dp vanish identically, so the linear mesh goes through the
//! same code and is exactly linear.
//!
//! The whole mesh force at one instant ([`MeshForce`]) adds the damper and the time-varying
//! part of the stiffness (issue 10):
//!
//! ```text
//! F = (k_h + dk(t)) f_b(p) + c(p) p',   c(p) = c_m, or c_m - c_gap inside the gap |p| < b
//! ```
//!
//! with c_gap = c_m for a damper acting only in contact (`damping_law = "contact_only"`)
//! and 0 for one that always acts (the thesis's model). The harmonic balance
//! (`hb::element`), the time integration (`sim`) and the Floquet analysis (`stability`) all
//! take the law from here.

use serde::{Deserialize, Serialize};

use super::MeshModel;

/// A law that is linear between breakpoints: g(p) = offset_r + slope_r p on region r,
/// region r lying above the first r of the ascending `breaks` (at most two breakpoints:
/// fixed arrays, so that asking a law for its pieces allocates nothing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pieces {
    breaks: [f64; 2],
    offset: [f64; 3],
    slope: [f64; 3],
    count: usize,
}

impl Pieces {
    /// The pieces from `breaks` (ascending, at most two) and one (offset, slope) per region.
    pub fn new(breaks: &[f64], offset: &[f64], slope: &[f64]) -> Self {
        assert!(
            breaks.len() <= 2 && offset.len() == breaks.len() + 1 && slope.len() == offset.len()
        );
        let mut p = Pieces {
            breaks: [0.0; 2],
            offset: [0.0; 3],
            slope: [0.0; 3],
            count: breaks.len(),
        };
        p.breaks[..breaks.len()].copy_from_slice(breaks);
        p.offset[..offset.len()].copy_from_slice(offset);
        p.slope[..slope.len()].copy_from_slice(slope);
        p
    }

    /// Breakpoints (ascending).
    pub fn breaks(&self) -> &[f64] {
        &self.breaks[..self.count]
    }

    /// Region of a displacement (the number of breakpoints below it).
    pub fn region(&self, p: f64) -> usize {
        self.breaks().iter().filter(|&&b| p > b).count()
    }

    /// (offset, slope) of region r.
    pub fn line(&self, r: usize) -> (f64, f64) {
        (self.offset[r], self.slope[r])
    }
}

/// Force law of one gear mesh along its line of action. A value, not a flag: the residual
/// asks the law for g(p) and dg/dp and never which variant it holds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MeshLaw {
    /// Linear mesh of stiffness `stiffness_n_per_m` (N/m): the correction force is zero.
    Linear { stiffness_n_per_m: f64 },
    /// Continuous dead zone: stiffness `stiffness_n_per_m` (N/m) in contact, total backlash
    /// 2 * `half_backlash_m` (m). `half_backlash_m = 0` is the linear mesh.
    DeadZone {
        stiffness_n_per_m: f64,
        half_backlash_m: f64,
    },
}

impl MeshLaw {
    /// Mesh stiffness in contact k_h (N/m).
    pub fn stiffness_n_per_m(&self) -> f64 {
        match *self {
            MeshLaw::Linear { stiffness_n_per_m } => stiffness_n_per_m,
            MeshLaw::DeadZone {
                stiffness_n_per_m, ..
            } => stiffness_n_per_m,
        }
    }

    /// Half backlash b (m); 0 for the linear mesh.
    pub fn half_backlash_m(&self) -> f64 {
        match *self {
            MeshLaw::Linear { .. } => 0.0,
            MeshLaw::DeadZone {
                half_backlash_m, ..
            } => half_backlash_m,
        }
    }

    /// Checks that k_h is finite and > 0 and b is finite and >= 0; the error says what is
    /// wrong (the caller names the mesh).
    pub fn validate(&self) -> Result<(), String> {
        let k = self.stiffness_n_per_m();
        let b = self.half_backlash_m();
        if !(k.is_finite() && k > 0.0) {
            return Err(format!(
                "mesh stiffness must be finite and > 0 N/m, got {k}"
            ));
        }
        if !(b.is_finite() && b >= 0.0) {
            return Err(format!("half backlash must be finite and >= 0 m, got {b}"));
        }
        Ok(())
    }

    /// Displacements (m) where dg/dp jumps: the gap edges -b and +b (none for b = 0). The
    /// linearised law is constant between them, which the stability analysis uses.
    pub fn kinks_m(&self) -> Vec<f64> {
        let b = self.half_backlash_m();
        if b > 0.0 {
            vec![-b, b]
        } else {
            Vec::new()
        }
    }

    /// The correction force g as a piecewise-linear law (N, N/m), for the exact harmonics of
    /// `hb::exact`; `None` would send a law through the sampled evaluation.
    pub fn pieces(&self) -> Option<Pieces> {
        let k = self.stiffness_n_per_m();
        let b = self.half_backlash_m();
        Some(if b > 0.0 {
            Pieces::new(&[-b, b], &[k * b, 0.0, -k * b], &[0.0, -k, 0.0])
        } else {
            Pieces::new(&[], &[0.0], &[0.0])
        })
    }

    /// Dead-zone displacement f_b(p) (m) for relative displacement `p_m` (m).
    pub fn dead_zone_m(&self, p_m: f64) -> f64 {
        let b = self.half_backlash_m();
        if p_m > b {
            p_m - b
        } else if p_m < -b {
            p_m + b
        } else if b == 0.0 {
            // |p| <= 0 means p = 0 (or -0): keep the linear law exact.
            p_m
        } else {
            0.0
        }
    }

    /// Slope of the dead zone df_b/dp (-): 0 strictly inside the gap, 1 outside and at its
    /// edges (the contact side, as [`Self::correction_stiffness_n_per_m`]).
    pub fn dead_zone_slope(&self, p_m: f64) -> f64 {
        if p_m.abs() < self.half_backlash_m() {
            0.0
        } else {
            1.0
        }
    }

    /// Elastic mesh force k_h f_b(p) (N).
    pub fn elastic_force_n(&self, p_m: f64) -> f64 {
        self.stiffness_n_per_m() * self.dead_zone_m(p_m)
    }

    /// Correction force g(p) = k_h (f_b(p) - p) (N) that the harmonic balance solves for.
    pub fn correction_force_n(&self, p_m: f64) -> f64 {
        let k = self.stiffness_n_per_m();
        let b = self.half_backlash_m();
        if p_m > b {
            -k * b
        } else if p_m < -b {
            k * b
        } else if b == 0.0 {
            0.0
        } else {
            -k * p_m
        }
    }

    /// dg/dp (N/m): -k_h strictly inside the gap, 0 outside and at its edges.
    pub fn correction_stiffness_n_per_m(&self, p_m: f64) -> f64 {
        let b = self.half_backlash_m();
        if p_m.abs() < b {
            -self.stiffness_n_per_m()
        } else {
            0.0
        }
    }
}

/// The force of one gear mesh at one instant: the law, the damper and the part of the damper
/// switched off inside the backlash (see the module doc). A value shared by the harmonic
/// balance, the time integration and the Floquet analysis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshForce {
    /// Elastic law: k_h and b.
    pub law: MeshLaw,
    /// Mesh damping c_m (N s/m).
    pub damping_n_s_per_m: f64,
    /// Damping switched off inside the backlash (N s/m): c_m for a damper acting only in
    /// contact, 0 for one that always acts.
    pub gap_damping_n_s_per_m: f64,
}

impl MeshForce {
    /// The damper acting at relative displacement `p_m` (N s/m): c_m in contact, c_m - c_gap
    /// strictly inside the gap.
    pub fn damping_at_n_s_per_m(&self, p_m: f64) -> f64 {
        if p_m.abs() < self.law.half_backlash_m() {
            self.damping_n_s_per_m - self.gap_damping_n_s_per_m
        } else {
            self.damping_n_s_per_m
        }
    }

    /// Elastic force (k_h + dk) f_b(p) (N) at `p_m` (m) with the stiffness variation
    /// `dk_n_per_m` (N/m; 0 for a constant stiffness) at that instant.
    pub fn elastic_force_n(&self, p_m: f64, dk_n_per_m: f64) -> f64 {
        self.law.elastic_force_n(p_m) + dk_n_per_m * self.law.dead_zone_m(p_m)
    }

    /// Whole mesh force F = (k_h + dk) f_b(p) + c(p) p' (N) at `p_m` (m), `dp_m_s` (m/s) and
    /// the stiffness variation `dk_n_per_m` (N/m) at that instant.
    pub fn force_n(&self, p_m: f64, dp_m_s: f64, dk_n_per_m: f64) -> f64 {
        self.elastic_force_n(p_m, dk_n_per_m) + self.damping_at_n_s_per_m(p_m) * dp_m_s
    }

    /// Checks the law, c_m >= 0 and 0 <= c_gap <= c_m (all finite); the error says what is
    /// wrong (the caller names the mesh).
    pub fn validate(&self) -> Result<(), String> {
        self.law.validate()?;
        let (c, gap) = (self.damping_n_s_per_m, self.gap_damping_n_s_per_m);
        if !(c.is_finite() && c >= 0.0) {
            return Err(format!(
                "mesh damping must be finite and >= 0 N s/m, got {c}"
            ));
        }
        if !(gap.is_finite() && (0.0..=c).contains(&gap)) {
            return Err(format!(
                "damping switched off in the gap must be finite, >= 0 and at most the mesh damping {c} N s/m, got {gap}"
            ));
        }
        Ok(())
    }
}

impl MeshModel {
    /// The elastic law of this mesh (k_h, b).
    pub fn law(&self) -> MeshLaw {
        MeshLaw::DeadZone {
            stiffness_n_per_m: self.stiffness_n_per_m,
            half_backlash_m: self.half_backlash_m,
        }
    }

    /// The instantaneous force description of this mesh (law, damper, damper in the gap).
    pub fn force(&self) -> MeshForce {
        MeshForce {
            law: self.law(),
            damping_n_s_per_m: self.damping_n_s_per_m,
            gap_damping_n_s_per_m: self.gap_damping_n_s_per_m(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dead_zone_is_continuous_and_linear_outside() {
        let law = MeshLaw::DeadZone {
            stiffness_n_per_m: 2.0e8,
            half_backlash_m: 1.0e-5,
        };
        // One subtraction: round-off of 1 ulp of 3e-5.
        assert!((law.dead_zone_m(3.0e-5) - 2.0e-5).abs() < 1e-20);
        assert!((law.dead_zone_m(-3.0e-5) + 2.0e-5).abs() < 1e-20);
        assert_eq!(law.dead_zone_m(0.5e-5), 0.0);
        // Continuity at the edge: the force just outside tends to 0.
        assert!(law.elastic_force_n(1.0e-5 * (1.0 + 1e-12)).abs() < 1e-6);
        // g + k p = k f_b everywhere.
        for &p in &[-4e-5, -1e-5, -3e-6, 0.0, 7e-6, 1e-5, 2.5e-5] {
            let lhs = law.correction_force_n(p) + 2.0e8 * p;
            assert!((lhs - law.elastic_force_n(p)).abs() < 1e-9);
        }
        assert_eq!(law.correction_stiffness_n_per_m(0.0), -2.0e8);
        assert_eq!(law.correction_stiffness_n_per_m(2e-5), 0.0);
    }

    #[test]
    fn zero_backlash_is_exactly_linear() {
        let law = MeshLaw::DeadZone {
            stiffness_n_per_m: 1.0e8,
            half_backlash_m: 0.0,
        };
        for &p in &[-1e-5, -0.0, 0.0, 1e-5] {
            assert_eq!(law.correction_force_n(p), 0.0);
            assert_eq!(law.correction_stiffness_n_per_m(p), 0.0);
            assert_eq!(law.elastic_force_n(p), 1.0e8 * p);
        }
    }

    #[test]
    fn bad_laws_are_rejected() {
        let bad = MeshLaw::DeadZone {
            stiffness_n_per_m: -1.0,
            half_backlash_m: 0.0,
        };
        assert!(bad.validate().is_err());
        let bad = MeshLaw::DeadZone {
            stiffness_n_per_m: 1.0,
            half_backlash_m: f64::NAN,
        };
        assert!(bad.validate().is_err());
    }
}
