//! Loaded static transmission error (STE) and mesh stiffness over the mesh cycle (thesis
//! sections 2.4-2.5; LDP's load-distribution analysis).
//!
//! Positions: the mesh cycle is one base pitch p_b of travel along the line of action; at
//! position r of N (r = 0..N-1) the newest pair is at pinion roll distance A + r p_b / N and
//! pair k (k = 0, 1, ...) at A + r p_b / N + k p_b while that is <= E. Pair k at mesh cycle n
//! is pinion tooth (n - k) mod z1 against gear tooth (n - k) mod z2. Without spacing errors the
//! record is one mesh cycle; with them it is the tooth-hunting cycle of lcm(z1, z2) mesh cycles.
//!
//! Helical pairs: the mesh cycle is one transverse base pitch p_bt, the pair index k counts
//! the face end that enters contact first (z = -b/2 for a right-hand pinion), and face slice
//! z meets pair k at A + r p_bt / N + k p_bt - u(z), u(z) = (z + b/2) tan(beta_b) (left-hand
//! pinion: (b/2 - z) tan(beta_b)): the contact lines are inclined across the path of contact,
//! and only the slices within [A, E] are contact points. Each slice is a thin spur gear of
//! the transverse section; its compliance along the transverse line of action is
//! [q_pinion + q_gear + q_Hertz,n(w) / cos(beta_b)] / (b/n_s), q_Hertz,n the Weber approach
//! along the normal with radii l_i / cos(beta_b) and depths h_i cos(beta_b), w = F_t / (b/n_s)
//! the normal load per unit length of contact line (docs/ldp.md, "Helical gears").
//!
//! At each position every pair is cut into `slices_across_face` slices of width b/n_s; each
//! slice is a contact point with compliance (q_pinion + q_gear + q_Hertz(w)) / (b/n_s)
//! ([`crate::ldp::compliance`]) and initial separation from [`crate::ldp::modifications`].
//! The slices are uncoupled across the face (the independent-slice model of analytical
//! face-load-distribution methods: no plate-bending coupling between neighbouring slices);
//! they are coupled through the common rigid-body approach. The contact solver itself accepts
//! a dense compliance matrix, so a coupled tooth model can be added without changing it.
//! System deflection (docs/ldp.md, "System deflection"): a support compliance S and the
//! torsional wind-up of the gear bodies add a load-independent, symmetric positive
//! semi-definite matrix A_jk = S00 + S01 (z_j + z_k) + S11 z_j z_k + r_b^2 min(s_j, s_k) / (G J)
//! over all contact points ([`crate::ldp::system`]); the slices are then coupled through the
//! dense compliance diag(q) + A, solved in one go (no outer iteration between deflection
//! and load distribution), and the STE handed out is the approach minus the part the dynamic
//! model already holds, c_dyn W. Without S and body torsion the diagonal path is today's.
//! The unilateral contact problem is solved exactly by [`crate::ldp::contact::solve_contact`];
//! the Hertzian compliance depends on the slice line load, so the contact solve is repeated
//! with updated compliances until the forces change by less than 1e-10 W (fixed point; the
//! map contracts by about the ratio of the Hertzian log-derivative to the total compliance,
//! ~0.1, so this takes ~10 solves, each a single warm-started subproblem).
//!
//! Definitions (all along the line of action):
//! - loaded STE delta (m): the approach of the gear bodies (positive = gear lags), i.e. the
//!   transmission error of the loaded pair including the modifications (thesis eq. 2.27);
//!   as angles delta / r_b1 (pinion) and delta / r_b2 (gear), rad;
//! - unloaded (kinematic) TE e_0 (m): the smallest initial separation of all contact points,
//!   the TE of the pair rolling without load;
//! - secant mesh stiffness k_s = W / (delta - e_0) (N/m): load over the elastic approach;
//! - tangent mesh stiffness k_t = dW / d(delta) (N/m) at constant active set, from the tangent
//!   compliances of the active points, k_t = sum_i 1 / q_t,i (uncoupled slices), or
//!   1 / (1 / (1^T (Q_t + A)_SS^-1 1) - c_dyn) with system deflection;
//! - face load factor K_Hbeta: the largest load per unit face width (all pairs at one face
//!   coordinate summed) over W / b; load centre z_c = sum F z / W;
//! - peak-to-peak of a quantity: its maximum minus its minimum over the record;
//!   amplitude: half the peak-to-peak (the thesis' "amplitude of STE" is ambiguous; gearsim
//!   always states which one it uses, and `amplitude` always means half of peak-to-peak);
//! - harmonics: x(t) = X_0 + sum_{k=1..H} Re(X_k exp(i k w t)), w the record's fundamental
//!   (mesh frequency for a one-cycle record), from the DFT of the N_rec samples (rustfft):
//!   X_0 = Y_0 / N_rec, X_k = 2 Y_k / N_rec; |X_k| is the amplitude of harmonic k.

use crate::ldp::compliance::{tooth_compliance, FilletSamples, HertzContact};
use crate::ldp::contact::{active_set_stiffness, solve_contact, ComplianceMatrix};
use crate::ldp::error::LdpError;
use crate::ldp::geometry::GearPairGeometry;
use crate::ldp::input::{Hand, LdpInput};
use crate::ldp::modifications::{check_lead, check_spacing, lead_separation_m, ProfileModel};
use crate::ldp::system::SystemCompliance;
use nalgebra::DMatrix;
use num_complex::Complex64;
use rayon::prelude::*;
use rustfft::FftPlanner;

/// Relative change of the contact forces (fraction of W) that ends the Hertzian update.
const HERTZ_TOLERANCE: f64 = 1e-10;
/// Maximum number of Hertzian updates per position.
const HERTZ_MAX_ITER: usize = 200;

/// Load and contact data of one tooth pair at one position.
#[derive(Debug, Clone, PartialEq)]
pub struct PairResult {
    /// Pair index k at this position (0 = newest pair, nearest the start of contact; for a
    /// helical pair the one whose leading face end is nearest it).
    pub pair_index: usize,
    /// Pinion tooth number (0-based, in order of engagement).
    pub pinion_tooth: usize,
    /// Gear tooth number (0-based, in order of engagement).
    pub gear_tooth: usize,
    /// Roll distance of the contact point on the pinion (from T1), m; for a helical pair that
    /// of the contact line at the face centre (z = 0), which may lie outside the path of
    /// contact while other slices are inside it.
    pub pinion_roll_distance_m: f64,
    /// Roll angle of the contact point on the pinion, degrees.
    pub pinion_roll_angle_deg: f64,
    /// Roll angle of the contact point on the gear, degrees.
    pub gear_roll_angle_deg: f64,
    /// Normal load carried by the pair, N.
    pub load_n: f64,
    /// Line load of each face slice (from z = -b/2 to +b/2), N/m. For a helical pair this
    /// is the normal load per unit length of contact line, which equals the transverse load
    /// per unit face width; 0 on slices outside the path of contact.
    pub line_load_n_per_m: Vec<f64>,
    /// Initial separation of each face slice, m; infinite on slices outside the path of
    /// contact (helical pairs), where the flanks do not meet.
    pub initial_separation_m: Vec<f64>,
}

/// Results at one mesh position.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionResult {
    /// Mesh cycle of the record this position belongs to (0-based).
    pub mesh_cycle: usize,
    /// Index of the position within its mesh cycle (0..positions_per_mesh_cycle).
    pub index_in_cycle: usize,
    /// Fraction of the mesh cycle, index_in_cycle / positions_per_mesh_cycle.
    pub mesh_cycle_fraction: f64,
    /// Pinion rotation from the start of the record, rad.
    pub pinion_rotation_rad: f64,
    /// Loaded STE along the line of action, m.
    pub loaded_ste_m: f64,
    /// Loaded STE as a pinion angle, delta / r_b1, rad.
    pub loaded_ste_pinion_rad: f64,
    /// Loaded STE as a gear angle, delta / r_b2, rad.
    pub loaded_ste_gear_rad: f64,
    /// Unloaded (kinematic) TE along the line of action, m.
    pub unloaded_te_m: f64,
    /// Secant mesh stiffness W / (STE - unloaded TE), N/m.
    pub mesh_stiffness_secant_n_per_m: f64,
    /// Tangent mesh stiffness dW / d(STE), N/m.
    pub mesh_stiffness_tangent_n_per_m: f64,
    /// Number of pairs carrying load.
    pub pairs_in_contact: usize,
    /// Total length of the contact lines within the path of contact (loaded or not), m:
    /// the number of slices in the path times b / (n_s cos(beta_b)). Its mean over a mesh
    /// cycle tends to b epsilon_alpha / cos(beta_b).
    pub contact_line_length_m: f64,
    /// All pairs within the path of contact at this position (loaded or not).
    pub pairs: Vec<PairResult>,
    /// Face load factor K_Hbeta at this position: the largest load per unit face width
    /// (all pairs at one face coordinate summed) over the mean W / b; 1 for a uniform
    /// distribution.
    pub face_load_factor: f64,
    /// Load centre sum F z / W, m from the face centre (positive towards z = +b/2).
    pub load_centre_m: f64,
    /// Deflection-induced misalignment F_beta_x, m: the separation the system deflection
    /// (supports, body torsion) adds at z = +b/2 minus that at z = -b/2 (docs/ldp.md,
    /// "System deflection"); 0 without system deflection.
    pub deflection_misalignment_m: f64,
}

/// STE harmonics of a record (see module docs for the convention).
#[derive(Debug, Clone, PartialEq)]
pub struct Harmonics {
    /// Mesh cycles in the record: the fundamental is the mesh frequency divided by this.
    pub record_mesh_cycles: usize,
    /// X_0 .. X_H, m (X_0 real).
    pub coefficients_m: Vec<Complex64>,
    /// |X_0| .. |X_H|, m (harmonic amplitudes; |X_0| is the mean).
    pub amplitudes_m: Vec<f64>,
}

impl Harmonics {
    /// Real coefficient vector [X_0, Re X_1, Im X_1, ..., Re X_H, Im X_H], m.
    pub fn real_vector(&self) -> Vec<f64> {
        let mut v = vec![self.coefficients_m[0].re];
        for c in &self.coefficients_m[1..] {
            v.push(c.re);
            v.push(c.im);
        }
        v
    }
    /// Evaluate the truncated series at fundamental phase `phase_rad` (= w t).
    pub fn evaluate(&self, phase_rad: f64) -> f64 {
        let mut x = self.coefficients_m[0].re;
        for (k, c) in self.coefficients_m.iter().enumerate().skip(1) {
            x += (c * Complex64::from_polar(1.0, k as f64 * phase_rad)).re;
        }
        x
    }
}

/// Summary of one load case.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Normal load, N.
    pub load_n: f64,
    /// Peak-to-peak loaded STE (max - min over the record), m.
    pub ste_peak_to_peak_m: f64,
    /// Amplitude of the loaded STE = half of its peak-to-peak, m.
    pub ste_amplitude_m: f64,
    /// Mean loaded STE, m.
    pub ste_mean_m: f64,
    /// Peak-to-peak unloaded TE, m.
    pub unloaded_te_peak_to_peak_m: f64,
    /// Transverse contact ratio.
    pub contact_ratio: f64,
    /// Overlap ratio epsilon_beta (0 for spur gears).
    pub overlap_ratio: f64,
    /// Total contact ratio epsilon_gamma = epsilon_alpha + epsilon_beta.
    pub total_contact_ratio: f64,
    /// Mean over the record of the total contact-line length in the path of contact, m.
    pub mean_contact_line_length_m: f64,
    /// Operating pressure angle, rad.
    pub operating_pressure_angle_rad: f64,
    /// Mean over the record of the secant mesh stiffness, N/m.
    pub mean_mesh_stiffness_secant_n_per_m: f64,
    /// Mean over the record of the tangent mesh stiffness, N/m.
    pub mean_mesh_stiffness_tangent_n_per_m: f64,
    /// Smallest and largest secant mesh stiffness over the record, N/m.
    pub min_mesh_stiffness_secant_n_per_m: f64,
    /// Largest secant mesh stiffness over the record, N/m.
    pub max_mesh_stiffness_secant_n_per_m: f64,
    /// Largest line load over the record, N/m.
    pub max_line_load_n_per_m: f64,
    /// ISO 6336-1 method B mesh stiffness b c_gamma_alpha at this load, N/m (reference).
    pub iso6336_mesh_stiffness_n_per_m: f64,
    /// Largest face load factor K_Hbeta over the record.
    pub max_face_load_factor: f64,
    /// Mean face load factor K_Hbeta over the record.
    pub mean_face_load_factor: f64,
    /// Mean load centre over the record, m from the face centre.
    pub mean_load_centre_m: f64,
    /// Mean deflection-induced misalignment F_beta_x over the record, m (0 without system
    /// deflection).
    pub mean_deflection_misalignment_m: f64,
    /// With system deflection or body torsion: the same pair on rigid supports with
    /// torsionally rigid bodies (a second solve). None otherwise.
    pub rigid_support: Option<RigidSupportSummary>,
    /// The compliance c_dyn the dynamic model already holds and the STE leaves out,
    /// S00 + sum r_b^2 (b/2) / (G J), m/N (0 without system deflection).
    pub dynamic_model_compliance_m_per_n: f64,
    /// Mean over the record of W / (STE + c_dyn W - unloaded TE), N/m: the stiffness of the
    /// whole approach, supports and body wind-up included, as an analysis without a dynamic
    /// model around it would count the mesh (equal to the mean secant stiffness without
    /// system deflection).
    pub whole_system_mean_mesh_stiffness_secant_n_per_m: f64,
}

/// STE and mean stiffness of the pair on rigid supports with torsionally rigid bodies, beside
/// a system-deflection analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidSupportSummary {
    /// Peak-to-peak loaded STE, m.
    pub ste_peak_to_peak_m: f64,
    /// Mean loaded STE, m.
    pub ste_mean_m: f64,
    /// Mean secant mesh stiffness, N/m.
    pub mean_mesh_stiffness_secant_n_per_m: f64,
    /// Largest face load factor K_Hbeta over the record.
    pub max_face_load_factor: f64,
}

/// Results for one load.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadCase {
    /// Normal load along the line of action, N.
    pub load_n: f64,
    /// Results per position, in record order.
    pub positions: Vec<PositionResult>,
    /// Harmonics of the loaded STE over the record.
    pub harmonics: Harmonics,
    /// Summary values.
    pub summary: Summary,
}

/// Results of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct LdpResult {
    /// Pair geometry.
    pub geometry: GearPairGeometry,
    /// Mesh cycles in each record (1, or lcm(z1, z2) with spacing errors).
    pub record_mesh_cycles: usize,
    /// Positions per mesh cycle.
    pub positions_per_mesh_cycle: usize,
    /// One load case per entry of `analysis.loads_n`, in input order.
    pub load_cases: Vec<LoadCase>,
    /// True when system deflection (a non-zero support compliance) or body torsion enters
    /// the analysis; the writers then add their columns.
    pub system_deflection: bool,
}

/// Run the load-distribution analysis for every load of the input.
pub fn analyze(input: &LdpInput) -> Result<LdpResult, LdpError> {
    let model = LoadDistributionModel::new(input)?;
    let load_cases = input
        .analysis
        .loads_n
        .iter()
        .map(|&w| model.solve_load(w))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(LdpResult {
        geometry: model.geometry.clone(),
        record_mesh_cycles: model.record_mesh_cycles,
        positions_per_mesh_cycle: model.positions_per_cycle,
        load_cases,
        system_deflection: model.system.is_some(),
    })
}

/// One face slice of a tooth pair within the path of contact.
#[derive(Debug, Clone)]
struct SliceSetup {
    /// Structural compliance of both teeth, per unit width, m^2/N.
    structural: f64,
    hertz: HertzContact,
    /// Profile separation of both members, m.
    profile_separation: f64,
}

#[derive(Debug, Clone)]
struct PairSetup {
    /// Pair index k (0 = the pair whose leading face end is nearest the start of contact).
    pair_index: usize,
    /// Pinion roll distance at the face centre (spur: of the contact line), m.
    pinion_roll: f64,
    gear_roll: f64,
    /// Face slices, None where the slice is outside the path of contact (helical pairs).
    slices: Vec<Option<SliceSetup>>,
}

/// A prepared load-distribution model: geometry, compliances and separations at every
/// position, ready to be solved for any load.
#[derive(Debug, Clone)]
pub struct LoadDistributionModel {
    geometry: GearPairGeometry,
    positions_per_cycle: usize,
    record_mesh_cycles: usize,
    harmonics: usize,
    slice_z: Vec<f64>,
    lead_separation: Vec<f64>,
    setups: Vec<Vec<PairSetup>>,
    /// Length of contact line of one face slice, b / (n_s cos(beta_b)), m.
    contact_line_length_per_slice: f64,
    /// Hertzian compliance factor from the normal to the transverse direction,
    /// 1 / cos(beta_b) (exactly 1 for spur gears).
    hertz_factor: f64,
    pinion_spacing: Vec<f64>,
    gear_spacing: Vec<f64>,
    /// Supports and body torsion; None when they add nothing (today's uncoupled path).
    system: Option<SystemCompliance>,
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl LoadDistributionModel {
    /// Check the input and prepare geometry, compliances and separations.
    pub fn new(input: &LdpInput) -> Result<Self, LdpError> {
        let a = &input.analysis;
        if a.loads_n.is_empty() {
            return Err(LdpError::input(
                "analysis.loads_n",
                "must contain at least one load",
            ));
        }
        for (i, w) in a.loads_n.iter().enumerate() {
            if !w.is_finite() || *w <= 0.0 {
                return Err(LdpError::input(
                    format!("analysis.loads_n[{i}]"),
                    format!("must be finite and > 0 N (got {w})"),
                ));
            }
        }
        if a.positions_per_mesh_cycle < 8 || a.positions_per_mesh_cycle > 100_000 {
            return Err(LdpError::input(
                "analysis.positions_per_mesh_cycle",
                format!(
                    "must be within [8, 100000] (got {})",
                    a.positions_per_mesh_cycle
                ),
            ));
        }
        if a.slices_across_face < 1 || a.slices_across_face > 1000 {
            return Err(LdpError::input(
                "analysis.slices_across_face",
                format!("must be within [1, 1000] (got {})", a.slices_across_face),
            ));
        }
        if a.profile_segments < 4 || a.profile_segments > 10_000 {
            return Err(LdpError::input(
                "analysis.profile_segments",
                format!("must be within [4, 10000] (got {})", a.profile_segments),
            ));
        }
        if !input.misalignment_m.is_finite() {
            return Err(LdpError::input("misalignment_m", "must be finite"));
        }
        check_lead("pinion", &input.pinion.lead)?;
        check_lead("gear", &input.gear.lead)?;
        check_spacing("pinion", &input.pinion)?;
        check_spacing("gear", &input.gear)?;

        let geometry = GearPairGeometry::new(input)?;
        let system = SystemCompliance::new(input, &geometry)?;
        let (z1, z2) = (input.pinion.teeth as usize, input.gear.teeth as usize);
        let hunting =
            input.pinion.spacing_errors_m.is_some() || input.gear.spacing_errors_m.is_some();
        let record_mesh_cycles = if hunting { z1 / gcd(z1, z2) * z2 } else { 1 };
        let n_pos = a.positions_per_mesh_cycle;
        let record_len = n_pos * record_mesh_cycles;
        if a.harmonics < 1 || 2 * a.harmonics >= record_len {
            return Err(LdpError::input(
                "analysis.harmonics",
                format!(
                    "must be >= 1 and below half the {record_len} positions of the record (got {})",
                    a.harmonics
                ),
            ));
        }

        let pinion_profile = ProfileModel::new("pinion", &input.pinion, &geometry.pinion)?;
        let gear_profile = ProfileModel::new("gear", &input.gear, &geometry.gear)?;

        let b = geometry.face_width_m;
        let ns = a.slices_across_face;
        let slice_z: Vec<f64> = (0..ns)
            .map(|j| -0.5 * b + (j as f64 + 0.5) * b / ns as f64)
            .collect();
        let lead_separation: Vec<f64> = slice_z
            .iter()
            .map(|&z| {
                lead_separation_m(&input.pinion.lead, z, b)
                    + lead_separation_m(&input.gear.lead, z, b)
                    + input.misalignment_m * z / b
            })
            .collect();

        let pb = geometry.base_pitch_m;
        let start = geometry.start_of_contact_m();
        let end = geometry.end_of_contact_m();
        let (p, g) = (&input.pinion, &input.gear);
        // Contact lines of a helical pair are inclined across the path of contact: the
        // face slice at z meets its tooth pair u(z) = (z + b/2) tan(beta_b) (right-hand
        // pinion; (b/2 - z) tan(beta_b) left-hand) behind the face end that enters first.
        // A spur pair has u = 0 on every slice.
        let slope = geometry.contact_line_slope();
        let left_hand = geometry.pinion_hand == Some(Hand::Left);
        let lag: Vec<f64> = slice_z
            .iter()
            .map(|&z| if left_hand { 0.5 * b - z } else { z + 0.5 * b } * slope)
            .collect();
        let face_lag = b * slope;
        // The thin-slice model along the normal to the tooth surface (docs/ldp.md,
        // "Helical gears"): Weber's Hertzian approach with the normal radii of curvature
        // l / cos(beta_b) and normal depths h cos(beta_b), expressed along the transverse
        // line of action (factor 1 / cos(beta_b)). All factors are exactly 1 for spur gears.
        let cos_bb = geometry.base_helix_angle_rad.cos();
        // An internal gear's flank is concave: its radius of curvature enters Hertz with a
        // negative sign, 1/R' = 1/l1 - 1/l2 (docs/ldp.md, "Internal gears").
        let gear_curvature_sign = if geometry.internal { -1.0 } else { 1.0 };
        let pinion_fillet = FilletSamples::new(&geometry.pinion_form, a.profile_segments);
        let gear_fillet = FilletSamples::new(&geometry.gear_form, a.profile_segments);
        let slice_setup = |l1: f64| -> Result<SliceSetup, LdpError> {
            let l2 = geometry.gear_roll_distance_m(l1);
            let cp = tooth_compliance(
                &geometry.pinion_form,
                &pinion_fillet,
                p.youngs_modulus_pa,
                p.poisson_ratio,
                l1,
            )?;
            let cg = tooth_compliance(
                &geometry.gear_form,
                &gear_fillet,
                g.youngs_modulus_pa,
                g.poisson_ratio,
                l2,
            )?;
            let hertz = HertzContact::new(
                [p.youngs_modulus_pa, g.youngs_modulus_pa],
                [p.poisson_ratio, g.poisson_ratio],
                [cp.weber_depth_m * cos_bb, cg.weber_depth_m * cos_bb],
                [l1 / cos_bb, gear_curvature_sign * l2 / cos_bb],
            );
            Ok(SliceSetup {
                structural: cp.structural() + cg.structural(),
                hertz,
                profile_separation: pinion_profile.separation_m(l1) + gear_profile.separation_m(l2),
            })
        };
        let helical = geometry.is_helical();
        let setups = (0..n_pos)
            .into_par_iter()
            .map(|r| {
                let s = r as f64 * pb / n_pos as f64;
                let mut pairs = Vec::new();
                let mut k = 0;
                loop {
                    // Roll distance of the face end that enters contact first.
                    let lead_end = start + s + k as f64 * pb;
                    if lead_end - face_lag > end + 1e-12 * pb {
                        break;
                    }
                    let in_path = |l1: f64| l1 >= start - 1e-12 * pb && l1 <= end + 1e-12 * pb;
                    let slices: Vec<Option<SliceSetup>> = if helical {
                        lag.iter()
                            .map(|u| {
                                let l1 = lead_end - u;
                                in_path(l1)
                                    .then(|| slice_setup(l1.clamp(start, end)))
                                    .transpose()
                            })
                            .collect::<Result<_, _>>()?
                    } else {
                        // One contact point across the face: every slice shares it.
                        vec![Some(slice_setup(lead_end.min(end))?); ns]
                    };
                    if slices.iter().any(Option::is_some) {
                        let centre = lead_end - 0.5 * face_lag;
                        let centre = if helical { centre } else { lead_end.min(end) };
                        pairs.push(PairSetup {
                            pair_index: k,
                            pinion_roll: centre,
                            gear_roll: geometry.gear_roll_distance_m(centre),
                            slices,
                        });
                    }
                    k += 1;
                }
                if pairs.is_empty() {
                    return Err(LdpError::NonFinite {
                        what: format!("no tooth pair in the path of contact at position {r}"),
                    });
                }
                Ok(pairs)
            })
            .collect::<Result<Vec<_>, LdpError>>()?;
        let contact_line_length_per_slice = b / ns as f64 / cos_bb;
        Ok(LoadDistributionModel {
            geometry,
            positions_per_cycle: n_pos,
            record_mesh_cycles,
            harmonics: a.harmonics,
            slice_z,
            lead_separation,
            setups,
            contact_line_length_per_slice,
            hertz_factor: 1.0 / cos_bb,
            pinion_spacing: p.spacing_errors_m.clone().unwrap_or_else(|| vec![0.0; z1]),
            gear_spacing: g.spacing_errors_m.clone().unwrap_or_else(|| vec![0.0; z2]),
            system,
        })
    }

    /// Pair geometry.
    pub fn geometry(&self) -> &GearPairGeometry {
        &self.geometry
    }
    /// Mesh cycles in the record (1, or lcm(z1, z2) with spacing errors).
    pub fn record_mesh_cycles(&self) -> usize {
        self.record_mesh_cycles
    }
    /// Positions per mesh cycle.
    pub fn positions_per_mesh_cycle(&self) -> usize {
        self.positions_per_cycle
    }
    /// Face coordinates of the slice centres (from the face centre), m.
    pub fn slice_positions_m(&self) -> &[f64] {
        &self.slice_z
    }

    /// Solve one position. `global_index` counts positions from the start of the record,
    /// cycle * positions_per_mesh_cycle + index; it may run past the record (the tooth
    /// pairing then continues, so index + record length gives the same result).
    pub fn solve_position(
        &self,
        load_n: f64,
        global_index: usize,
    ) -> Result<PositionResult, LdpError> {
        self.solve_position_with(load_n, global_index, self.system.as_ref())
    }

    /// Solve one position with the given system compliance (None: rigid supports and
    /// torsionally rigid bodies, the uncoupled slices of today's analysis).
    fn solve_position_with(
        &self,
        load_n: f64,
        global_index: usize,
        system: Option<&SystemCompliance>,
    ) -> Result<PositionResult, LdpError> {
        if !load_n.is_finite() || load_n <= 0.0 {
            return Err(LdpError::input(
                "load_n",
                format!("must be finite and > 0 N (got {load_n})"),
            ));
        }
        let n_pos = self.positions_per_cycle;
        let cycle = global_index / n_pos;
        let r = global_index % n_pos;
        let pairs = &self.setups[r];
        let ns = self.slice_z.len();
        let b = self.geometry.face_width_m;
        let db = b / ns as f64;
        let (z1, z2) = (self.pinion_spacing.len(), self.gear_spacing.len());
        let teeth: Vec<(usize, usize)> = pairs
            .iter()
            .map(|pair| {
                let c = cycle as i64 - pair.pair_index as i64;
                (
                    c.rem_euclid(z1 as i64) as usize,
                    c.rem_euclid(z2 as i64) as usize,
                )
            })
            .collect();
        // Contact points: the slices within the path of contact, pair by pair.
        let mut points: Vec<(usize, usize, &SliceSetup)> = Vec::with_capacity(pairs.len() * ns);
        let mut gaps = Vec::with_capacity(pairs.len() * ns);
        for (k, pair) in pairs.iter().enumerate() {
            let spacing = self.pinion_spacing[teeth[k].0] + self.gear_spacing[teeth[k].1];
            for (j, slice) in pair.slices.iter().enumerate() {
                if let Some(slice) = slice {
                    points.push((k, j, slice));
                    gaps.push(slice.profile_separation + self.lead_separation[j] + spacing);
                }
            }
        }
        let unloaded_te = gaps.iter().cloned().fold(f64::INFINITY, f64::min);
        let solver_err = |reason: String| LdpError::ContactSolver {
            load_n,
            position: global_index,
            reason,
        };
        let point_z: Vec<f64> = points.iter().map(|&(_, j, _)| self.slice_z[j]).collect();
        // The system compliance couples every pair of contact points (all pairs, all
        // slices); it does not depend on the load, so it is assembled once per position and
        // the Hertzian diagonal is added to it at every update.
        let coupling: Option<DMatrix<f64>> = system.map(|s| {
            DMatrix::from_fn(points.len(), points.len(), |a, c| {
                s.entry(point_z[a], point_z[c])
            })
        });
        let with_coupling = |diag: Vec<f64>| -> ComplianceMatrix {
            match &coupling {
                None => ComplianceMatrix::Diagonal(diag),
                Some(a) => {
                    let mut m = a.clone();
                    for (i, q) in diag.iter().enumerate() {
                        m[(i, i)] += q;
                    }
                    ComplianceMatrix::Dense(m)
                }
            }
        };

        let w_floor = 1e-6 * load_n / b;
        let mut line_loads = vec![load_n / b; gaps.len()];
        let mut forces: Option<Vec<f64>> = None;
        let mut converged = None;
        for _ in 0..HERTZ_MAX_ITER {
            let mut diag = Vec::with_capacity(gaps.len());
            for (i, (_, _, slice)) in points.iter().enumerate() {
                {
                    let w = line_loads[i].max(w_floor);
                    let q = (slice.structural + slice.hertz.secant(w) * self.hertz_factor) / db;
                    if !q.is_finite() || q <= 0.0 {
                        return Err(LdpError::NonFinite {
                            what: format!(
                                "contact compliance {q:.3e} m/N at line load {w:.3e} N/m (position {global_index}); \
                                 the load is beyond the range of Weber's Hertzian formula"
                            ),
                        });
                    }
                    diag.push(q);
                }
            }
            let sol = solve_contact(&with_coupling(diag), &gaps, load_n, forces.as_deref())
                .map_err(|e| solver_err(e.to_string()))?;
            let change = match &forces {
                Some(f) => f
                    .iter()
                    .zip(&sol.forces_n)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max),
                None => f64::INFINITY,
            };
            for (w, f) in line_loads.iter_mut().zip(&sol.forces_n) {
                *w = f / db;
            }
            forces = Some(sol.forces_n.clone());
            if change <= HERTZ_TOLERANCE * load_n {
                converged = Some(sol);
                break;
            }
        }
        let sol = converged.ok_or_else(|| {
            solver_err(format!(
                "Hertzian compliance update did not converge in {HERTZ_MAX_ITER} iterations"
            ))
        })?;

        // Tangent stiffness of the active set.
        let mut k_tangent = 0.0;
        let mut tangent_diag = Vec::with_capacity(points.len());
        for (i, (_, _, slice)) in points.iter().enumerate() {
            let in_active = sol.active.binary_search(&i).is_ok();
            let w = line_loads[i].max(w_floor);
            let qt = (slice.structural + slice.hertz.tangent(w) * self.hertz_factor) / db;
            if in_active {
                if !qt.is_finite() || qt <= 0.0 {
                    return Err(LdpError::NonFinite {
                        what: format!(
                            "tangent contact compliance {qt:.3e} m/N at position {global_index}"
                        ),
                    });
                }
                k_tangent += 1.0 / qt;
            }
            tangent_diag.push(qt.max(f64::MIN_POSITIVE));
        }
        // With system deflection: the approach the dynamic model already holds (the
        // supports' S00 W and the half-face wind-up under a load at the face centre, module
        // docs of `system`) is taken out of the STE, and so out of both stiffnesses.
        let (delta, k_tangent) = match system {
            None => (sol.approach_m, k_tangent),
            Some(s) => {
                let c_dyn = s.dynamic_model_compliance();
                let k_full = active_set_stiffness(&with_coupling(tangent_diag), &sol.active)
                    .map_err(|e| solver_err(e.to_string()))?;
                (
                    sol.approach_m - c_dyn * load_n,
                    1.0 / (1.0 / k_full - c_dyn),
                )
            }
        };

        let deflection = delta - unloaded_te;
        if let (Some(s), false) = (system, deflection > 0.0) {
            return Err(LdpError::NonFinite {
                what: format!(
                    "position {global_index}: with the system deflection the STE handed out ({delta:.3e} m, the approach less {:.3e} m the dynamic model holds) is not above the unloaded TE ({unloaded_te:.3e} m): the support compliance's S01 M or the body's wind-up exceeds the tooth deflection (docs/ldp.md, \"System deflection\")",
                    s.dynamic_model_compliance() * load_n
                ),
            });
        }
        let k_secant = load_n / deflection;
        let z1f = self.geometry.pinion.teeth as f64;
        // Per pair and slice: force (0 outside the path) and initial separation (infinite
        // outside the path: the flanks do not meet there).
        let mut slice_forces = vec![vec![0.0; ns]; pairs.len()];
        let mut slice_gaps = vec![vec![f64::INFINITY; ns]; pairs.len()];
        for (i, &(k, j, _)) in points.iter().enumerate() {
            slice_forces[k][j] = sol.forces_n[i];
            slice_gaps[k][j] = gaps[i];
        }
        // Face load factor: the load at each face coordinate, all pairs summed.
        let face_load_factor = (0..ns)
            .map(|j| slice_forces.iter().map(|f| f[j]).sum::<f64>())
            .fold(0.0, f64::max)
            * ns as f64
            / load_n;
        let load_centre_m = sol
            .forces_n
            .iter()
            .zip(&point_z)
            .map(|(f, z)| f * z)
            .sum::<f64>()
            / load_n;
        let deflection_misalignment_m =
            system.map_or(0.0, |s| s.misalignment_m(&point_z, &sol.forces_n));
        let pair_results: Vec<PairResult> = pairs
            .iter()
            .enumerate()
            .map(|(k, pair)| {
                let f = &slice_forces[k];
                PairResult {
                    pair_index: pair.pair_index,
                    pinion_tooth: teeth[k].0,
                    gear_tooth: teeth[k].1,
                    pinion_roll_distance_m: pair.pinion_roll,
                    pinion_roll_angle_deg: self.geometry.pinion.roll_angle_deg(pair.pinion_roll),
                    gear_roll_angle_deg: self.geometry.gear.roll_angle_deg(pair.gear_roll),
                    load_n: f.iter().sum(),
                    line_load_n_per_m: f.iter().map(|x| x / db).collect(),
                    initial_separation_m: slice_gaps[k].clone(),
                }
            })
            .collect();
        let pairs_in_contact = pair_results
            .iter()
            .filter(|p| p.load_n > 1e-9 * load_n)
            .count();
        let result = PositionResult {
            mesh_cycle: cycle,
            index_in_cycle: r,
            mesh_cycle_fraction: r as f64 / n_pos as f64,
            pinion_rotation_rad: global_index as f64 / n_pos as f64 * 2.0 * std::f64::consts::PI
                / z1f,
            loaded_ste_m: delta,
            loaded_ste_pinion_rad: delta / self.geometry.pinion.base_radius_m,
            loaded_ste_gear_rad: delta / self.geometry.gear.base_radius_m,
            unloaded_te_m: unloaded_te,
            mesh_stiffness_secant_n_per_m: k_secant,
            mesh_stiffness_tangent_n_per_m: k_tangent,
            pairs_in_contact,
            contact_line_length_m: points.len() as f64 * self.contact_line_length_per_slice,
            pairs: pair_results,
            face_load_factor,
            load_centre_m,
            deflection_misalignment_m,
        };
        if ![
            delta,
            unloaded_te,
            k_secant,
            k_tangent,
            face_load_factor,
            load_centre_m,
            deflection_misalignment_m,
        ]
        .iter()
        .all(|v| v.is_finite())
            || k_secant <= 0.0
            || k_tangent <= 0.0
        {
            return Err(LdpError::NonFinite {
                what: format!(
                    "position {global_index}: STE {delta:.3e} m, unloaded TE {unloaded_te:.3e} m, stiffness \
                     {k_secant:.3e} / {k_tangent:.3e} N/m"
                ),
            });
        }
        Ok(result)
    }

    /// The record on rigid supports with torsionally rigid bodies, for comparison beside a
    /// system-deflection analysis (a second solve of every position).
    fn rigid_support_summary(&self, load_n: f64) -> Result<RigidSupportSummary, LdpError> {
        let total = self.positions_per_cycle * self.record_mesh_cycles;
        let positions = (0..total)
            .into_par_iter()
            .map(|i| self.solve_position_with(load_n, i, None))
            .collect::<Result<Vec<_>, _>>()?;
        let n = positions.len() as f64;
        let ste = positions.iter().map(|p| p.loaded_ste_m);
        Ok(RigidSupportSummary {
            ste_peak_to_peak_m: ste.clone().fold(f64::NEG_INFINITY, f64::max)
                - ste.clone().fold(f64::INFINITY, f64::min),
            ste_mean_m: ste.sum::<f64>() / n,
            mean_mesh_stiffness_secant_n_per_m: positions
                .iter()
                .map(|p| p.mesh_stiffness_secant_n_per_m)
                .sum::<f64>()
                / n,
            max_face_load_factor: positions
                .iter()
                .map(|p| p.face_load_factor)
                .fold(f64::NEG_INFINITY, f64::max),
        })
    }

    /// Solve every position of the record for one load.
    pub fn solve_load(&self, load_n: f64) -> Result<LoadCase, LdpError> {
        let total = self.positions_per_cycle * self.record_mesh_cycles;
        let positions = (0..total)
            .into_par_iter()
            .map(|i| self.solve_position(load_n, i))
            .collect::<Result<Vec<_>, _>>()?;
        let ste: Vec<f64> = positions.iter().map(|p| p.loaded_ste_m).collect();
        let coefficients = fourier_coefficients(&ste, self.harmonics)?;
        let harmonics = Harmonics {
            record_mesh_cycles: self.record_mesh_cycles,
            amplitudes_m: coefficients.iter().map(|c| c.norm()).collect(),
            coefficients_m: coefficients,
        };
        let max = ste.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let min = ste.iter().cloned().fold(f64::INFINITY, f64::min);
        let te: Vec<f64> = positions.iter().map(|p| p.unloaded_te_m).collect();
        let te_pp = te.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - te.iter().cloned().fold(f64::INFINITY, f64::min);
        let n = positions.len() as f64;
        let ks: Vec<f64> = positions
            .iter()
            .map(|p| p.mesh_stiffness_secant_n_per_m)
            .collect();
        let c_dyn = self
            .system
            .as_ref()
            .map_or(0.0, SystemCompliance::dynamic_model_compliance);
        let summary = Summary {
            load_n,
            ste_peak_to_peak_m: max - min,
            ste_amplitude_m: 0.5 * (max - min),
            ste_mean_m: ste.iter().sum::<f64>() / n,
            unloaded_te_peak_to_peak_m: te_pp,
            contact_ratio: self.geometry.contact_ratio,
            overlap_ratio: self.geometry.overlap_ratio,
            total_contact_ratio: self.geometry.total_contact_ratio,
            mean_contact_line_length_m: positions
                .iter()
                .map(|p| p.contact_line_length_m)
                .sum::<f64>()
                / n,
            operating_pressure_angle_rad: self.geometry.operating_pressure_angle_rad,
            mean_mesh_stiffness_secant_n_per_m: ks.iter().sum::<f64>() / n,
            mean_mesh_stiffness_tangent_n_per_m: positions
                .iter()
                .map(|p| p.mesh_stiffness_tangent_n_per_m)
                .sum::<f64>()
                / n,
            min_mesh_stiffness_secant_n_per_m: ks.iter().cloned().fold(f64::INFINITY, f64::min),
            max_mesh_stiffness_secant_n_per_m: ks.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            max_line_load_n_per_m: positions
                .iter()
                .flat_map(|p| {
                    p.pairs
                        .iter()
                        .flat_map(|q| q.line_load_n_per_m.iter().cloned())
                })
                .fold(0.0, f64::max),
            iso6336_mesh_stiffness_n_per_m: iso6336_mesh_stiffness(&self.geometry, load_n)
                .mesh_stiffness_n_per_m,
            max_face_load_factor: positions
                .iter()
                .map(|p| p.face_load_factor)
                .fold(f64::NEG_INFINITY, f64::max),
            mean_face_load_factor: positions.iter().map(|p| p.face_load_factor).sum::<f64>() / n,
            mean_load_centre_m: positions.iter().map(|p| p.load_centre_m).sum::<f64>() / n,
            mean_deflection_misalignment_m: positions
                .iter()
                .map(|p| p.deflection_misalignment_m)
                .sum::<f64>()
                / n,
            rigid_support: match self.system {
                None => None,
                Some(_) => Some(self.rigid_support_summary(load_n)?),
            },
            dynamic_model_compliance_m_per_n: c_dyn,
            whole_system_mean_mesh_stiffness_secant_n_per_m: match self.system {
                None => ks.iter().sum::<f64>() / n,
                Some(_) => {
                    positions
                        .iter()
                        .map(|p| load_n / (p.loaded_ste_m + c_dyn * load_n - p.unloaded_te_m))
                        .sum::<f64>()
                        / n
                }
            },
        };
        Ok(LoadCase {
            load_n,
            positions,
            harmonics,
            summary,
        })
    }
}

/// Fourier coefficients X_0..X_H (m, or the unit of `samples`) of a periodic record sampled at
/// N equally spaced phases w t_r = 2 pi r / N, in the convention
/// x = X_0 + sum Re(X_k exp(i k w t)) (rustfft forward DFT Y_k: X_0 = Y_0/N, X_k = 2 Y_k/N).
/// Requires 2 H < N so that no harmonic reaches the Nyquist bin.
pub fn fourier_coefficients(samples: &[f64], harmonics: usize) -> Result<Vec<Complex64>, LdpError> {
    let n = samples.len();
    if n == 0 || 2 * harmonics >= n {
        return Err(LdpError::input(
            "harmonics",
            format!(
                "{harmonics} harmonics need more than {} samples (got {n})",
                2 * harmonics
            ),
        ));
    }
    if samples.iter().any(|x| !x.is_finite()) {
        return Err(LdpError::NonFinite {
            what: "sample of the record to transform".into(),
        });
    }
    let mut buf: Vec<Complex64> = samples.iter().map(|&x| Complex64::new(x, 0.0)).collect();
    let mut planner = FftPlanner::<f64>::new();
    planner.plan_fft_forward(n).process(&mut buf);
    let nf = n as f64;
    let mut out = Vec::with_capacity(harmonics + 1);
    out.push(Complex64::new(buf[0].re / nf, 0.0));
    for y in buf.iter().take(harmonics + 1).skip(1) {
        out.push(2.0 * y / nf);
    }
    Ok(out)
}

/// ISO 6336-1 (2006) method B mesh stiffness, for reference and checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsoMeshStiffness {
    /// Theoretical single stiffness c'_th per unit face width, N/m^2 (N/(mm um) * 1e9).
    pub theoretical_single_stiffness_n_per_m2: f64,
    /// Single stiffness c' = c'_th C_M C_R C_B (load factor below 100 N/mm), N/m^2.
    pub single_stiffness_n_per_m2: f64,
    /// Mesh stiffness c_gamma_alpha = c' (0.75 eps_alpha + 0.25), N/m^2.
    pub mesh_stiffness_per_width_n_per_m2: f64,
    /// b c_gamma_alpha, N/m.
    pub mesh_stiffness_n_per_m: f64,
}

/// ISO 6336-1 method B mesh stiffness of a solid spur or helical pair at the load `load_n`
/// along the (transverse) line of action:
/// q' = 0.04723 + 0.15551/z_n1 + 0.25791/z_n2 - 0.00635 x1 - 0.11654 x1/z_n1 - 0.00193 x2
///      - 0.24188 x2/z_n2 + 0.00529 x1^2 + 0.00182 x2^2   (mm um / N),  c'_th = 1/q',
/// with the virtual numbers of teeth z_n = z / (cos^2(beta_b) cos(beta)) (z for spur gears;
/// negative for an internal gear, whose x2 is positive towards its tip as in ISO 21771)
/// and the normal shift coefficients x,
/// c' = c'_th C_M C_R C_B cos(beta) (F_t/b / 100 N/mm)^0.25 when F_t/b < 100 N/mm,
/// C_M = 0.8, C_R = 1,
/// C_B = [1 + 0.5 (1.2 - h_fP/m_n)] [1 - 0.02 (20 deg - alpha_n)] (mean of the two racks),
/// c_gamma_alpha = c' (0.75 eps_alpha + 0.25) (eps_alpha transverse), F_t = W cos(alpha_t).
pub fn iso6336_mesh_stiffness(geometry: &GearPairGeometry, load_n: f64) -> IsoMeshStiffness {
    let beta = geometry.helix_angle_rad;
    let virtual_teeth = |z: u32| {
        let cb = geometry.base_helix_angle_rad.cos();
        z as f64 / (cb * cb * beta.cos())
    };
    let (z1, z2) = (
        virtual_teeth(geometry.pinion.teeth),
        virtual_teeth(geometry.gear.teeth),
    );
    // ISO 6336-1: z_n2 is negative for an internal gear.
    let z2 = if geometry.internal { -z2 } else { z2 };
    let (x1, x2) = (geometry.pinion.profile_shift, geometry.gear.profile_shift);
    let q = 0.04723 + 0.15551 / z1 + 0.25791 / z2
        - 0.00635 * x1
        - 0.11654 * x1 / z1
        - 0.00193 * x2
        - 0.24188 * x2 / z2
        + 0.00529 * x1 * x1
        + 0.00182 * x2 * x2;
    let c_th = 1.0 / q; // N/(mm um)
    let alpha_deg = geometry.normal_pressure_angle_rad.to_degrees();
    let cb = |hf: f64| (1.0 + 0.5 * (1.2 - hf)) * (1.0 - 0.02 * (20.0 - alpha_deg));
    let c_b =
        0.5 * (cb(geometry.pinion.dedendum_coefficient) + cb(geometry.gear.dedendum_coefficient));
    let b_mm = geometry.face_width_m * 1e3;
    let ft_per_b = load_n * geometry.pressure_angle_rad.cos() / b_mm;
    let load_factor = if ft_per_b < 100.0 {
        (ft_per_b / 100.0).powf(0.25)
    } else {
        1.0
    };
    let c_single = c_th * 0.8 * 1.0 * c_b * beta.cos() * load_factor;
    let c_gamma = c_single * (0.75 * geometry.contact_ratio + 0.25);
    IsoMeshStiffness {
        theoretical_single_stiffness_n_per_m2: c_th * 1e9,
        single_stiffness_n_per_m2: c_single * 1e9,
        mesh_stiffness_per_width_n_per_m2: c_gamma * 1e9,
        mesh_stiffness_n_per_m: c_gamma * 1e9 * geometry.face_width_m,
    }
}
