//! Gear mesh interface (thesis ch. II).
//!
//! Relative displacement along the line of action n (a unit vector in the x-y plane):
//!     p = n.(u_p - u_g) + sigma (r_bp rz_p + s r_bg rz_g) + e_ecc(t) - e_ste(t)   (thesis eq. 2.44)
//! with r_b the base radii, s = +1 for an external mesh (the gears turn opposite ways: the
//! thesis's theta_g is -rz_g) and -1 for an internal one, sigma = +1 when the driver turns in
//! +z (the reference shaft does) and -1 when it turns in -z. Backlash is
//! the continuous dead zone of total width 2b (the thesis's eq. 2.17 is discontinuous):
//!     f(p) = p - b (p > b), 0 (|p| <= b), p + b (p < -b),
//! and the mesh force is F = k_h f(p) + c_m p' (k_h(t) f(p) + c_m p' with a time-varying
//! stiffness, p then measured from the unloaded TE: [`excitation`]) with c_m = 2 zeta m_e w_n, w_n = sqrt(k_h/m_e),
//! m_e = I_p I_g / (r_bp^2 I_g + r_bg^2 I_p) (eqs. 2.46-2.49, 2.55). F acts on the structure as
//! the generalised force -w F, w = dp/dx. DTE = w.x (eq. 2.38).
//! Geometric eccentricities give e_ecc = eps_p sin(W_p t + phi_p) - eps_g sin(W_g t + phi_g)
//! (eq. 2.44); the mean of the STE is dropped (the static load gives the mean deflection).
//! w, m_e, c_m and e_ecc are computed in `kinematics` from the gears' geometry and dof
//! indices; the STE and stiffness sources in [`excitation`].

pub mod excitation;
pub(crate) mod kinematics;
pub mod law;
pub mod phasing;
pub(crate) mod ste;

use num_complex::Complex64;
use serde::Serialize;

use crate::ratio::Ratio;

/// A kinematic displacement excitation of p at a multiple of the reference shaft speed.
#[derive(Debug, Clone, Serialize)]
pub struct KinematicExcitation {
    /// Frequency as a multiple of the reference (driver) shaft speed.
    pub frequency: Ratio,
    /// Complex amplitude (m) in the crate's Fourier convention.
    #[serde(skip)]
    pub amplitude_m: Complex64,
}

/// One gear mesh of the assembled model.
#[derive(Debug, Clone, Serialize)]
pub struct MeshModel {
    /// Name from the case file.
    pub name: String,
    /// Driver gear name.
    pub driver: String,
    /// Driven gear name.
    pub driven: String,
    /// dp/dx as (global dof, coefficient) pairs: p = sum coefficient * x_dof + excitations.
    pub coupling: Vec<(usize, f64)>,
    /// Mean mesh stiffness k_h (N/m).
    pub stiffness_n_per_m: f64,
    /// Mesh viscous damping c_m (N s/m).
    pub damping_n_s_per_m: f64,
    /// Whether the damper acts inside the backlash too (`Always`) or only in contact.
    pub damping_law: crate::case::DampingLaw,
    /// Half of the total backlash, b (m).
    pub half_backlash_m: f64,
    /// Static transmitted load W (N).
    pub static_load_n: f64,
    /// Base radii of driver and driven gear (m).
    pub driver_base_radius_m: f64,
    pub driven_base_radius_m: f64,
    /// Tooth counts.
    pub driver_teeth: u32,
    pub driven_teeth: u32,
    /// Base helix angle beta_b (rad); 0 for a spur pair. W, k_h, the STE, the backlash and the
    /// mesh force are along the transverse line of action; the axial load is W tan(beta_b)
    /// (docs/helical.md).
    pub base_helix_angle_rad: f64,
    /// Equivalent mass m_e (kg) used for the damping.
    pub equivalent_mass_kg: f64,
    /// Mesh frequency as a multiple of the reference shaft speed.
    pub mesh_frequency: Ratio,
    /// Delay gamma of the excitation behind the time origin, in mesh cycles ([0, 1)); already
    /// applied to `ste_harmonics_m` and `stiffness_variation_n_per_m` ([`phasing`]).
    pub mesh_phase: f64,
    /// Where `mesh_phase` came from (the case, the layout, or undetermined: 0).
    pub mesh_phase_source: phasing::PhaseSource,
    /// Mesh cycles over which the STE and the stiffness variation repeat: 1, or lcm(z1, z2)
    /// (the tooth-hunting cycle) when the load-distribution analysis has tooth spacing
    /// errors. Their harmonics are at multiples of `mesh_frequency / record_mesh_cycles`.
    pub record_mesh_cycles: u64,
    /// STE harmonics E_1..E_H at multiples of the record frequency (the mesh frequency, or the
    /// hunting frequency: see `record_mesh_cycles`) (m), delayed by `mesh_phase`.
    #[serde(skip)]
    pub ste_harmonics_m: Vec<Complex64>,
    /// Harmonics K_1..K_H of the time-varying part of the mesh stiffness, k(theta) - k_h, at
    /// multiples of the record frequency (as the STE) in the STE's phase (N/m), delayed by `mesh_phase` like
    /// the STE; empty: constant stiffness.
    /// With a varying stiffness `ste_harmonics_m` holds the unloaded TE (see [`excitation`]).
    #[serde(skip)]
    pub stiffness_variation_n_per_m: Vec<Complex64>,
    /// Eccentricity excitations at shaft frequencies.
    pub eccentricities: Vec<KinematicExcitation>,
}

impl MeshModel {
    /// The damping switched off inside the backlash (N s/m): c_m for a mesh whose damper
    /// acts only in contact, 0 when it always acts or there is no backlash.
    pub fn gap_damping_n_s_per_m(&self) -> f64 {
        match self.damping_law {
            crate::case::DampingLaw::ContactOnly if self.half_backlash_m > 0.0 => {
                self.damping_n_s_per_m
            }
            _ => 0.0,
        }
    }

    /// DTE = w.x for a (complex) response vector.
    pub fn dte(&self, x: &[Complex64]) -> Complex64 {
        self.coupling.iter().map(|&(i, c)| x[i] * c).sum()
    }

    /// The frequency of the STE's first harmonic (the mesh frequency over the record's mesh
    /// cycles), as a multiple of the reference shaft speed.
    pub fn record_frequency(&self) -> Ratio {
        self.mesh_frequency
            .times(Ratio::new(1, self.record_mesh_cycles.max(1)))
    }

    /// Whether the mesh stiffness varies over the mesh cycle.
    pub fn has_varying_stiffness(&self) -> bool {
        self.stiffness_variation_n_per_m
            .iter()
            .any(|k| k.re != 0.0 || k.im != 0.0)
    }

    /// The uncoupled torsional natural frequency of the pair, w_n = sqrt(k_h/m_e) (rad/s).
    pub fn torsional_natural_frequency_rad_s(&self) -> f64 {
        (self.stiffness_n_per_m / self.equivalent_mass_kg).sqrt()
    }
}
