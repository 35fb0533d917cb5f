//! Case file: the TOML description of a geared-rotor system and of the analysis to run.
//!
//! Everything NLGRD v2.0 / VGR took for the dynamic model (thesis ch. IV, appendix C) has a
//! field here; `docs/case-format.md` lists every field with its unit and default. Unknown
//! fields are errors (`deny_unknown_fields`), so a misspelt key never silently becomes a default.
//!
//! Reading is two steps: serde parses the text (syntax, types, unknown keys: errors carry the
//! line and column), then [`Case::validate`] checks the physics (positive lengths, existing
//! references, contact ratio >= 1, non-empty speed range ...). Errors name the file, the field
//! path (`meshes[0].driver`) and, where it can be found, the line. A case that passed is a
//! [`LoadedCase`], the only input of [`crate::model::Model::from_case`]; it is changed only by
//! [`LoadedCase::edit`], which validates it again.

use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

pub use crate::case_builder::CaseBuilder;
use crate::error::{CaseError, FieldError};

/// A whole case: materials, shafts and what sits on them, meshes and the analysis settings.
/// `Case::default()` is an empty case (to fill in code; see [`CaseBuilder`]).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Free text shown in outputs.
    #[serde(default)]
    pub title: String,
    /// Materials referenced by shaft segments (and gears, for their density).
    pub materials: Vec<Material>,
    /// Shafts: chains of nodes joined by segments. A shaft with no segments is one node (a rigid body).
    pub shafts: Vec<Shaft>,
    /// Bearings: node-to-ground springs and dampers.
    #[serde(default)]
    pub bearings: Vec<Bearing>,
    /// Weight elements (disks, flywheels).
    #[serde(default)]
    pub disks: Vec<Disk>,
    /// Lumped inertias (prime mover, load).
    #[serde(default)]
    pub inertias: Vec<Inertia>,
    /// Gears (disks with teeth); none for a plain rotor.
    #[serde(default)]
    pub gears: Vec<Gear>,
    /// Gear meshes coupling two gears; none for a plain rotor (every shaft then turns at the
    /// analysis speed and the fundamental is the shaft speed, 1x).
    #[serde(default)]
    pub meshes: Vec<Mesh>,
    /// Where the static driving and load torques act (default: at the gears of the first mesh).
    #[serde(default)]
    pub drive: Drive,
    /// Extra periodic torques (prime-mover or load torque fluctuation).
    #[serde(default)]
    pub torque_fluctuations: Vec<TorqueFluctuation>,
    /// Response probes: nodes (with or without a bearing) whose displacements the analyses
    /// report (`probes.csv`, probe time histories, mode shapes at the probes).
    #[serde(default)]
    pub probes: Vec<Probe>,
    /// Analysis settings (VGR's "data window").
    pub analysis: Analysis,
}

/// Shaft / gear material.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub name: String,
    /// Young's modulus E (Pa).
    pub youngs_modulus_pa: f64,
    /// Shear modulus G (Pa). Give this or `poisson_ratio`, not both.
    #[serde(default)]
    pub shear_modulus_pa: Option<f64>,
    /// Poisson's ratio (-); G = E / (2 (1 + nu)).
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
    /// Density (kg/m^3).
    pub density_kg_per_m3: f64,
    /// Stiffness-proportional viscous damping coefficient beta (s): C = beta K (thesis "viscous damping (s)").
    #[serde(default)]
    pub viscous_damping_s: f64,
    /// Hysteretic loss factor eta (-): H = eta K, i.e. complex stiffness K (1 + i eta).
    #[serde(default)]
    pub loss_factor: f64,
}

impl Material {
    /// Shear modulus (Pa), from G or from Poisson's ratio.
    pub fn shear_modulus(&self) -> f64 {
        match (self.shear_modulus_pa, self.poisson_ratio) {
            (Some(g), _) => g,
            (None, Some(nu)) => self.youngs_modulus_pa / (2.0 * (1.0 + nu)),
            // validate() rejects a material with neither.
            (None, None) => f64::NAN,
        }
    }
}

/// A shaft: nodes 0..=segments.len() along its axis (z), placed at (x, y) in the plane.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Shaft {
    pub name: String,
    /// Position of the shaft axis in the global x-y plane (m). Sets the mesh phasing of a gear
    /// shared by two meshes (an idler; `mesh::phasing`); the line of action stays
    /// `meshes.line_of_action_deg`.
    #[serde(default)]
    pub position_m: [f64; 2],
    /// Segments from node 0 to the last node. Empty: a single-node rigid body.
    #[serde(default)]
    pub segments: Vec<Segment>,
}

impl Shaft {
    /// Number of nodes of this shaft.
    pub fn node_count(&self) -> usize {
        self.segments.len() + 1
    }
}

/// A Timoshenko shaft segment between two consecutive nodes.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Length (m).
    pub length_m: f64,
    /// Outer diameter (m).
    pub outer_diameter_m: f64,
    /// Inner (bore) diameter (m); 0 for a solid shaft.
    #[serde(default)]
    pub inner_diameter_m: f64,
    /// Name of the material.
    pub material: String,
    /// Axial load (N), tension positive (geometric stiffness).
    #[serde(default)]
    pub axial_load_n: f64,
}

/// Where on which shaft an element sits.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Location {
    /// Shaft name.
    pub shaft: String,
    /// Node index on the shaft, 0-based.
    pub node: usize,
}

/// Bearing: springs and dampers from a node to ground.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Bearing {
    pub name: String,
    pub shaft: String,
    pub node: usize,
    /// Radial stiffness terms (N/m); force = -[kxx kxy; kyx kyy] [ux; uy].
    pub kxx_n_per_m: f64,
    pub kyy_n_per_m: f64,
    #[serde(default)]
    pub kxy_n_per_m: f64,
    #[serde(default)]
    pub kyx_n_per_m: f64,
    /// Radial damping terms (N s/m).
    #[serde(default)]
    pub cxx_n_s_per_m: f64,
    #[serde(default)]
    pub cyy_n_s_per_m: f64,
    #[serde(default)]
    pub cxy_n_s_per_m: f64,
    #[serde(default)]
    pub cyx_n_s_per_m: f64,
    /// Optional axial spring (N/m).
    #[serde(default)]
    pub kzz_n_per_m: f64,
    /// Optional tilting stiffness about x and y (N m/rad), e.g. a wide or paired bearing.
    #[serde(default)]
    pub tilt_stiffness_n_m_per_rad: f64,
    /// Optional torsional spring to ground (N m/rad).
    #[serde(default)]
    pub torsional_stiffness_n_m_per_rad: f64,
    /// Radial clearance c (m): a radial dead zone of the journal, no radial force while
    /// r = |(ux, uy)| <= c, the radial force k (r - c) beyond it (k = kxx = kyy; a bearing in
    /// clearance must be isotropic and without cross-coupled stiffness). 0: the linear
    /// bearing.
    #[serde(default)]
    pub radial_clearance_m: f64,
    /// Constant radial preload [Fx, Fy] (N) on the journal at this bearing (a spring preload,
    /// or the share of the weight the bearing carries): a static force on the node that
    /// pushes the journal towards the race. Default [0, 0].
    #[serde(default)]
    pub preload_n: [f64; 2],
}

impl Bearing {
    /// True when the bearing has a radial clearance (a non-linear element).
    pub fn has_clearance(&self) -> bool {
        self.radial_clearance_m > 0.0
    }
}

/// Weight element (disk, flywheel): from geometry and density, or from mass and inertias.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Disk {
    pub name: String,
    pub shaft: String,
    pub node: usize,
    /// Outer diameter (m) - geometric form.
    #[serde(default)]
    pub outer_diameter_m: Option<f64>,
    /// Bore diameter (m) - geometric form (default 0).
    #[serde(default)]
    pub inner_diameter_m: Option<f64>,
    /// Thickness (m) - geometric form.
    #[serde(default)]
    pub thickness_m: Option<f64>,
    /// Density (kg/m^3) - geometric form.
    #[serde(default)]
    pub density_kg_per_m3: Option<f64>,
    /// Mass (kg) - property form.
    #[serde(default)]
    pub mass_kg: Option<f64>,
    /// Polar mass moment of inertia (kg m^2) - property form.
    #[serde(default)]
    pub polar_inertia_kg_m2: Option<f64>,
    /// Diametral mass moment of inertia (kg m^2) - property form (default Ip/2).
    #[serde(default)]
    pub diametral_inertia_kg_m2: Option<f64>,
    /// Mass unbalance (kg m): rotating force u * Omega^2 at the disk node, at the shaft speed.
    #[serde(default)]
    pub unbalance_kg_m: f64,
    /// Phase of the unbalance (deg).
    #[serde(default)]
    pub unbalance_phase_deg: f64,
}

/// A response probe: a node whose displacements the analyses report, with or without a
/// bearing there.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Name used in column names (`<name>_ux_peak_to_peak_m`).
    pub name: String,
    /// Shaft name.
    pub shaft: String,
    /// Node index on the shaft, 0-based.
    pub node: usize,
    /// Directions reported, named as the dof are (src/model/dofs.rs): `x`, `y`, `z`,
    /// `theta_x`, `theta_y`, `theta_z`. Default `["x", "y"]` (the lateral displacements).
    #[serde(default = "default_probe_directions")]
    pub directions: Vec<String>,
}

pub(crate) fn default_probe_directions() -> Vec<String> {
    vec!["x".into(), "y".into()]
}

/// Probe direction names in dof order (ux, uy, uz, rx, ry, rz).
pub const PROBE_DIRECTIONS: [&str; 6] = ["x", "y", "z", "theta_x", "theta_y", "theta_z"];

/// Lumped inertia (prime mover, load) on a node: torsional inertia, optionally mass.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Inertia {
    pub name: String,
    pub shaft: String,
    pub node: usize,
    /// Polar mass moment of inertia (kg m^2).
    pub polar_inertia_kg_m2: f64,
    /// Translational mass (kg), default 0.
    #[serde(default)]
    pub mass_kg: f64,
    /// Diametral inertia (kg m^2), default 0.
    #[serde(default)]
    pub diametral_inertia_kg_m2: f64,
}

/// A spur or helical gear on a node: a disk with teeth.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Gear {
    pub name: String,
    pub shaft: String,
    pub node: usize,
    /// Number of teeth.
    pub teeth: u32,
    /// Pitch (reference) diameter (m).
    pub pitch_diameter_m: f64,
    /// Pressure angle (deg); base diameter = pitch diameter * cos(pressure angle). For a
    /// helical gear this is the normal pressure angle alpha_n (the hob's), and the transverse
    /// one is alpha_t = atan(tan alpha_n / cos beta) (docs/helical.md).
    #[serde(default)]
    pub pressure_angle_deg: Option<f64>,
    /// Base diameter (m), instead of the pressure angle.
    #[serde(default)]
    pub base_diameter_m: Option<f64>,
    /// Face width (m).
    pub face_width_m: f64,
    /// Reference helix angle beta (deg) at the pitch diameter, 0 <= beta < 45; 0 (the
    /// default) is a spur gear. The two gears of an external mesh have equal angles and
    /// opposite hands, of an internal mesh equal angles and the same hand (docs/helical.md).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub helix_angle_deg: f64,
    /// Hand of the helix, `"left"` or `"right"`; required when `helix_angle_deg` is not 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hand: Option<Hand>,
    /// Bore diameter (m) of the gear body (default 0).
    #[serde(default)]
    pub bore_diameter_m: f64,
    /// Density (kg/m^3) of the gear body; needed unless the inertias are given.
    #[serde(default)]
    pub density_kg_per_m3: Option<f64>,
    /// Mass override (kg).
    #[serde(default)]
    pub mass_kg: Option<f64>,
    /// Polar inertia override (kg m^2).
    #[serde(default)]
    pub polar_inertia_kg_m2: Option<f64>,
    /// Diametral inertia override (kg m^2) (default Ip/2 when Ip is overridden).
    #[serde(default)]
    pub diametral_inertia_kg_m2: Option<f64>,
    /// Geometric eccentricity (m): a kinematic error along the line of action at shaft frequency.
    #[serde(default)]
    pub eccentricity_m: f64,
    /// Phase of the eccentricity (deg).
    #[serde(default)]
    pub eccentricity_phase_deg: f64,
    /// Mass unbalance (kg m): rotating force u * Omega^2 at the gear node.
    #[serde(default)]
    pub unbalance_kg_m: f64,
    /// Phase of the unbalance (deg).
    #[serde(default)]
    pub unbalance_phase_deg: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// Hand of a helical gear's teeth (one type for the case's gears and their load-distribution
/// tables: `crate::ldp::Hand`).
pub use crate::ldp::Hand;

/// `"left"`, `"right"` or `"no hand"` (a spur gear), for messages.
fn hand_name(hand: Option<Hand>) -> &'static str {
    match hand {
        Some(Hand::Left) => "\"left\"",
        Some(Hand::Right) => "\"right\"",
        None => "no hand",
    }
}

impl Gear {
    /// Whether the gear is helical (a helix angle other than 0).
    pub fn is_helical(&self) -> bool {
        self.helix_angle_deg != 0.0
    }

    /// Base radius r_b (m): half the base diameter, given or from the pressure angle. For a
    /// helical gear the pressure angle is the normal one, alpha_n, and r_b = r cos alpha_t with
    /// tan alpha_t = tan alpha_n / cos beta; a spur gear keeps r cos alpha exactly. None when
    /// neither the base diameter nor the pressure angle is given.
    pub fn base_radius_m(&self) -> Option<f64> {
        // x * PI / 180 as model::deg has it: the spur base radius stays the same to the bit.
        let rad = |x: f64| x * std::f64::consts::PI / 180.0;
        match (self.base_diameter_m, self.pressure_angle_deg) {
            (Some(db), _) => Some(db / 2.0),
            (None, Some(a)) if self.is_helical() => {
                let transverse = (rad(a).tan() / rad(self.helix_angle_deg).cos()).atan();
                Some(self.pitch_diameter_m / 2.0 * transverse.cos())
            }
            (None, Some(a)) => Some(self.pitch_diameter_m / 2.0 * rad(a).cos()),
            (None, None) => None,
        }
    }

    /// Base helix angle beta_b (rad): tan beta_b = tan beta cos alpha_t = tan beta r_b / r (the
    /// helix on the base cylinder, along which the contact lines lie). 0 for a spur gear.
    pub fn base_helix_angle_rad(&self) -> f64 {
        if !self.is_helical() {
            return 0.0;
        }
        let r = self.pitch_diameter_m / 2.0;
        let rb = self.base_radius_m().unwrap_or(r);
        ((self.helix_angle_deg * std::f64::consts::PI / 180.0).tan() * rb / r).atan()
    }
}

/// Largest reference helix angle accepted (deg): industrial helical gears have 8-35 deg (double
/// helical up to 45); at 45 deg and above the axial load exceeds the tangential one.
pub const MAX_HELIX_ANGLE_DEG: f64 = 45.0;

/// A gear mesh between a driver and a driven gear.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    pub name: String,
    /// Name of the driving gear.
    pub driver: String,
    /// Name of the driven gear.
    pub driven: String,
    /// Mean mesh stiffness k_h (N/m) along the line of action. Required unless the STE comes
    /// from the load-distribution analysis (`ste.kind = "ldp"`), which then gives it.
    #[serde(default)]
    pub mesh_stiffness_n_per_m: Option<f64>,
    /// Mesh damping ratio zeta (-): c_m = 2 zeta m_e w_n (thesis eq. 2.48).
    pub damping_ratio: f64,
    /// When the mesh damper acts: `always` (F = k f_b(p) + c p', the thesis's model, the
    /// default) or `contact_only` (F = k f_b(p) + c p' only while the teeth touch, zero
    /// inside the backlash).
    #[serde(default)]
    pub damping_law: DampingLaw,
    /// Total backlash 2b (m) along the line of action; 0 for a linear mesh.
    #[serde(default)]
    pub backlash_m: f64,
    /// Static transmitted load W (N) along the line of action.
    pub static_load_n: f64,
    /// Direction of the line of action in the global x-y plane (deg from x); default 90 (the y axis, as in the thesis).
    #[serde(default = "default_line_of_action_deg")]
    pub line_of_action_deg: f64,
    /// Internal mesh (ring gear): both gears turn the same way.
    #[serde(default)]
    pub internal: bool,
    /// Delay of this mesh's excitation (STE and stiffness variation) behind the time origin,
    /// as a fraction of its mesh cycle, 0 <= gamma < 1: e(theta) = e0(theta - 2 pi gamma).
    /// Default: from the positions when the mesh shares a gear with an earlier mesh, else 0
    /// (`mesh::phasing`, docs/case-format.md "Mesh phasing").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh_phase: Option<f64>,
    /// Static transmission error source (`ste = { kind = "...", ... }`).
    #[serde(with = "ste_kind_table")]
    pub ste: SteSource,
    /// Variation of the mesh stiffness over the mesh cycle (`mesh_stiffness_variation = {
    /// kind = "...", ... }`); default constant.
    #[serde(default, with = "stiffness_kind_table")]
    pub mesh_stiffness_variation: MeshStiffnessVariation,
    /// Gear geometry, material, modifications and settings for the load-distribution analysis
    /// of this pair (src/ldp; `gearsim ste`, and `ste.kind = "ldp"`). See docs/ldp.md.
    #[serde(default)]
    pub ldp: Option<crate::ldp::LdpInput>,
    /// Data for the ISO 6336-1 method B dynamic factor beside the DSLR (`gearsim kv`):
    /// deviations, running-in, tip relief, K_A. See docs/dynamic-factor.md.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iso6336: Option<crate::iso6336::Iso6336Input>,
}

pub(crate) fn default_line_of_action_deg() -> f64 {
    90.0
}

/// When a mesh's viscous damper acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DampingLaw {
    /// Always: F = k f_b(p) + c p' (thesis eq. 2.47 and NLGRD; Kahraman & Singh 1990).
    #[default]
    Always,
    /// Only while the teeth are in contact (|p| > b): no force at all inside the backlash.
    ContactOnly,
}

/// The static transmission error excitation of a mesh. Only its alternating part excites the
/// model: the mean mesh deflection comes from the static load.
///
/// In a case file it is a table tagged by `kind` (`{ kind = "rectangular", peak_to_peak_m =
/// ..., contact_ratio = ... }`); [`ste_kind_table`] reads it so that errors name the key.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SteSource {
    /// Rectangular wave (thesis eqs. 2.33-2.34, written out in src/mesh/ste.rs): high during
    /// single-tooth contact, low during double-tooth contact.
    Rectangular {
        /// Peak-to-peak value of the wave (m): the jump between single- and double-tooth contact.
        peak_to_peak_m: f64,
        /// Contact ratio (-), 1 < eps < 2 for this wave.
        contact_ratio: f64,
    },
    /// Given Fourier coefficients of e(t) = sum a_m cos(m w t) + b_m sin(m w t), m = 1..n (thesis eq. 2.32).
    Fourier {
        /// Cosine coefficients a_1..a_n (m).
        cos_m: Vec<f64>,
        /// Sine coefficients b_1..b_n (m).
        sin_m: Vec<f64>,
    },
    /// A table of STE over one mesh period (CSV with a header), reduced to its first harmonics by FFT.
    Table {
        /// Path of the CSV file, relative to the case file.
        file: PathBuf,
        /// Column holding the STE (m); default "ste_m".
        #[serde(default = "default_ste_column")]
        column: String,
    },
    /// Computed by the load-distribution analysis of the mesh's `ldp` table at the mesh's
    /// static load: its first harmonics and its mean secant mesh stiffness feed the sweep.
    Ldp,
    /// No transmission error (e.g. unbalance-only studies).
    None,
}

/// How a mesh's stiffness varies over the mesh cycle (parametric excitation). With a
/// varying stiffness the mesh force is F = k(t) f_b(p) + c p' with p measured from the
/// UNLOADED (kinematic) transmission error: the STE given in `ste` must then be the unloaded
/// TE (profile modifications and errors), the loaded STE e_u + W / k(t) being the static
/// solution (docs/case-format.md, "Time-varying mesh stiffness").
///
/// In a case file: `mesh_stiffness_variation = { kind = "...", ... }`, default constant.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum MeshStiffnessVariation {
    /// k(t) = k_h (the thesis's model).
    #[default]
    Constant,
    /// k(t) = k_h + sum a_m cos(m w t) + b_m sin(m w t), m = 1..n at the mesh frequency w, in
    /// the phase of the STE (its t = 0).
    Fourier {
        /// Cosine coefficients a_1..a_n (N/m).
        cos_n_per_m: Vec<f64>,
        /// Sine coefficients b_1..b_n (N/m).
        sin_n_per_m: Vec<f64>,
    },
    /// k over one mesh cycle from a CSV table (uniform samples from the STE's t = 0, the last
    /// not repeating the first), reduced to its first harmonics by FFT; its mean is k_h.
    Table {
        /// Path of the CSV file, relative to the case file.
        file: PathBuf,
        /// Column holding the stiffness (N/m); default "mesh_stiffness_n_per_m".
        #[serde(default = "default_stiffness_column")]
        column: String,
    },
    /// The secant stiffness W / (loaded STE - unloaded TE) at each position of the
    /// load-distribution analysis at the static load (needs `ste.kind = "ldp"`, whose
    /// excitation then becomes the unloaded TE of the same analysis).
    Ldp,
}

fn default_stiffness_column() -> String {
    "mesh_stiffness_n_per_m".to_string()
}

fn default_ste_column() -> String {
    "ste_m".to_string()
}

/// The `kind`-tagged table form of [`SteSource`]. serde's internally tagged enums buffer
/// their content and lose the path of a bad key (`meshes[0].ste: invalid type` without
/// `peak_to_peak_m`); this reads the table, takes `kind` off and deserialises the rest as the
/// variant with its key path tracked (passed on to `crate::input::from_toml` by the
/// `crate::input::SUB_FIELD` marker).
pub mod ste_kind_table {
    use super::SteSource;
    use serde::{Deserializer, Serializer};

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<SteSource, D::Error> {
        super::kind_table::deserialize(d, "rectangular, fourier, table, ldp or none", "STE")
    }

    pub fn serialize<S: Serializer>(ste: &SteSource, s: S) -> Result<S::Ok, S::Error> {
        super::kind_table::serialize(ste, s)
    }
}

/// The `kind`-tagged table form of [`MeshStiffnessVariation`] (see [`ste_kind_table`]).
pub mod stiffness_kind_table {
    use super::MeshStiffnessVariation;
    use serde::{Deserializer, Serializer};

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<MeshStiffnessVariation, D::Error> {
        super::kind_table::deserialize(
            d,
            "constant, fourier, table or ldp",
            "mesh stiffness variation",
        )
    }

    pub fn serialize<S: Serializer>(v: &MeshStiffnessVariation, s: S) -> Result<S::Ok, S::Error> {
        super::kind_table::serialize(v, s)
    }
}

/// Reading and writing an enum as a table tagged by `kind` with the key path of a bad key
/// kept (shared by [`ste_kind_table`] and [`stiffness_kind_table`]).
mod kind_table {
    use serde::{
        de::DeserializeOwned, de::Error as _, ser::Error as _, Deserialize, Deserializer,
        Serialize, Serializer,
    };
    use toml::{Table, Value};

    /// `kinds` lists the accepted kinds for the messages, `what` names the quantity.
    pub fn deserialize<'de, D: Deserializer<'de>, T: DeserializeOwned>(
        d: D,
        kinds: &str,
        what: &str,
    ) -> Result<T, D::Error> {
        let mut table = Table::deserialize(d)?;
        let kind = match table.remove("kind") {
            Some(Value::String(k)) => k,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "{}kind: must be a string naming the {what} source ({kinds}), got {other}",
                    crate::input::SUB_FIELD
                )))
            }
            None => return Err(D::Error::custom(format!("missing field `kind` ({kinds})"))),
        };
        let value = if table.is_empty() {
            Value::String(kind)
        } else {
            let mut outer = Table::new();
            outer.insert(kind, Value::Table(table));
            Value::Table(outer)
        };
        serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
            // The path starts with the variant (`rectangular.peak_to_peak_m`): the key is
            // what follows it.
            let path = e.path().to_string();
            let key = path.split_once('.').map(|(_, k)| k.to_string());
            let message = e.into_inner().to_string();
            match key {
                Some(k) if !k.is_empty() => {
                    D::Error::custom(format!("{}{k}: {message}", crate::input::SUB_FIELD))
                }
                _ => D::Error::custom(message.replace("variant", &format!("{what} kind"))),
            }
        })
    }

    pub fn serialize<S: Serializer, T: Serialize>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        let tagged = match Value::try_from(v).map_err(S::Error::custom)? {
            Value::String(kind) => {
                let mut t = Table::new();
                t.insert("kind".into(), Value::String(kind));
                t
            }
            Value::Table(outer) => {
                let (kind, inner) = outer
                    .into_iter()
                    .next()
                    .ok_or_else(|| S::Error::custom("empty kind table"))?;
                let mut t = match inner {
                    Value::Table(t) => t,
                    _ => Table::new(),
                };
                t.insert("kind".into(), Value::String(kind));
                t
            }
            _ => return Err(S::Error::custom("neither a kind nor a table")),
        };
        tagged.serialize(s)
    }
}

/// Where the static torques enter and leave the drive train.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Node where the driving torque acts (default: the driver gear of the first mesh).
    #[serde(default)]
    pub input: Option<Location>,
    /// Node where the load torque acts (default: the driven gear of the last mesh).
    #[serde(default)]
    pub output: Option<Location>,
}

/// A periodic torque (prime-mover or load torque fluctuation) on a node.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueFluctuation {
    pub shaft: String,
    pub node: usize,
    /// Amplitude (N m).
    pub amplitude_n_m: f64,
    /// Order: multiple of the frequency named by `reference`.
    pub order: u32,
    /// "shaft" (that shaft's rotation frequency) or "mesh" (mesh frequency of the first mesh).
    pub reference: FrequencyReference,
    /// Phase (deg).
    #[serde(default)]
    pub phase_deg: f64,
}

/// Which frequency an order refers to.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FrequencyReference {
    Shaft,
    Mesh,
}

/// Sweep direction(s).
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SweepDirection {
    /// Up in speed, following the branch.
    Forward,
    /// Down in speed, following the branch.
    Backward,
    /// Both, written side by side.
    #[default]
    Both,
    /// Every speed point from the linear solution, in parallel.
    Independent,
}

/// Harmonic-balance method.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Damped Newton on the harmonic residual with an AFT dead zone.
    #[default]
    Newton,
    /// The thesis (NLGRD) describing-function fixed-point iteration with relaxation.
    DescribingFunction,
}

/// Analysis settings (VGR "data window").
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Analysis {
    /// First speed of the driver shaft (rpm).
    pub speed_start_rpm: f64,
    /// Last speed (rpm).
    pub speed_stop_rpm: f64,
    /// Speed increment (rpm).
    pub speed_step_rpm: f64,
    /// Number of mesh harmonics in the response and excitation (NLGRD: "number of FFT terms").
    #[serde(default = "default_harmonics")]
    pub harmonics: usize,
    /// Sweep direction.
    #[serde(default)]
    pub sweep: SweepDirection,
    /// Solution method.
    #[serde(default)]
    pub method: Method,
    /// Convergence tolerance on the relative residual (Newton) or rms change (describing function).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Maximum iterations per speed point.
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// The thesis's two relaxation factors (describing-function method only).
    #[serde(default = "default_relaxation")]
    pub relaxation: [f64; 2],
    /// Time samples per period for the alternating frequency-time evaluation (power of two; 0 = automatic).
    #[serde(default)]
    pub time_samples: usize,
    /// Driver speeds (rpm) at which time histories over one period are written.
    #[serde(default)]
    pub time_history_speeds_rpm: Vec<f64>,
    /// Number of modes reported by `gearsim modes` (default 12).
    #[serde(default = "default_mode_count")]
    pub modes: usize,
    /// Output folder (default `out/<case-name>`).
    #[serde(default)]
    pub output_dir: Option<PathBuf>,
    /// Arclength continuation, stability and bifurcations of the sweep (docs/continuation.md).
    #[serde(default)]
    pub continuation: Continuation,
}

/// How periodic solutions are judged stable.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum StabilityMethod {
    /// Floquet multipliers from the monodromy matrix (default).
    #[default]
    Monodromy,
    /// Floquet multipliers by Hill's method (`hill_harmonics` harmonics of the perturbation).
    Hill,
    /// No stability analysis (every converged solution is reported as found).
    None,
}

/// Where a sweep lands after a jump.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Landing {
    /// On the single stable solution known at the next speed if there is exactly one; the
    /// time integration decides between several, or when there is none (default).
    #[default]
    Auto,
    /// Always by time integration from the lost solution.
    TimeIntegration,
}

/// `[analysis.continuation]`: arclength continuation of the sweep (docs/continuation.md).
/// Steps are in scaled arclength: a speed change of the whole sweep range or a mesh
/// displacement change of the largest static mesh deflection W/k both count as 1.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Continuation {
    /// Trace the solution curves by arclength continuation (default). `false`: the stepped
    /// sweep (natural-parameter continuation from the neighbouring speed), with the stability
    /// verdict of every point but no folds traced.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// First step (scaled arclength, default 0.01).
    #[serde(default = "default_initial_step")]
    pub initial_step: f64,
    /// Smallest step before the trace gives up (default 1e-7).
    #[serde(default = "default_min_step")]
    pub min_step: f64,
    /// Largest step (default 0.1).
    #[serde(default = "default_max_step")]
    pub max_step: f64,
    /// Largest speed change of one step as a fraction of the speed range (default 0.01).
    #[serde(default = "default_max_speed_step")]
    pub max_speed_step: f64,
    /// Target distance between predicted and corrected points (scaled, default 0.01).
    #[serde(default = "default_predictor_error")]
    pub predictor_error: f64,
    /// Largest turn of the tangent between two points (deg, default 45): a guard against
    /// jumping to another part of the curve.
    #[serde(default = "default_max_turn_deg")]
    pub max_turn_deg: f64,
    /// Longest period (in excitation periods) whose curves are traced after period
    /// doublings: 1, 2, 4, 8 (default 4).
    #[serde(default = "default_max_period")]
    pub max_period: usize,
    /// Stability method (default monodromy).
    #[serde(default)]
    pub stability: StabilityMethod,
    /// Harmonics of the perturbation in Hill's method (0: twice the balanced harmonics).
    #[serde(default)]
    pub hill_harmonics: usize,
    /// Modes up to this multiple of the highest balanced frequency (at the top speed) enter
    /// the stability model (default 2).
    #[serde(default = "default_mode_cutoff_factor")]
    pub mode_cutoff_factor: f64,
    /// Participation factor kappa of the stability model (a mode is kept when its
    /// participation exceeds kappa times its damping ratio); absent: chosen from the model,
    /// 0: every mode below the cutoff (docs/continuation.md).
    #[serde(default)]
    pub participation_factor: Option<f64>,
    /// Limit the step near lightly damped linear resonances that the mesh excites, so that a
    /// narrow peak is resolved (default true).
    #[serde(default = "yes")]
    pub resolve_narrow_resonances: bool,
    /// Where a jump lands (default auto).
    #[serde(default)]
    pub landing: Landing,
}

fn yes() -> bool {
    true
}
fn default_initial_step() -> f64 {
    0.01
}
fn default_min_step() -> f64 {
    1e-7
}
fn default_max_step() -> f64 {
    0.1
}
fn default_max_speed_step() -> f64 {
    0.01
}
fn default_predictor_error() -> f64 {
    0.01
}
fn default_max_turn_deg() -> f64 {
    45.0
}
fn default_max_period() -> usize {
    4
}
fn default_mode_cutoff_factor() -> f64 {
    2.0
}

impl Default for Continuation {
    fn default() -> Self {
        Continuation {
            enabled: true,
            initial_step: default_initial_step(),
            min_step: default_min_step(),
            max_step: default_max_step(),
            max_speed_step: default_max_speed_step(),
            predictor_error: default_predictor_error(),
            max_turn_deg: default_max_turn_deg(),
            max_period: default_max_period(),
            stability: StabilityMethod::default(),
            hill_harmonics: 0,
            mode_cutoff_factor: default_mode_cutoff_factor(),
            participation_factor: None,
            resolve_narrow_resonances: true,
            landing: Landing::default(),
        }
    }
}

impl Continuation {
    /// Checks every setting; the error names the field under `analysis.continuation`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let f = |k: &str| format!("analysis.continuation.{k}");
        for (k, v) in [
            ("initial_step", self.initial_step),
            ("min_step", self.min_step),
            ("max_step", self.max_step),
            ("max_speed_step", self.max_speed_step),
            ("predictor_error", self.predictor_error),
            ("max_turn_deg", self.max_turn_deg),
            ("mode_cutoff_factor", self.mode_cutoff_factor),
        ] {
            positive(f(k), v)?;
        }
        if self.min_step > self.max_step {
            return Err(FieldError::new(
                f("min_step"),
                format!(
                    "must not exceed max_step ({} > {})",
                    self.min_step, self.max_step
                ),
            ));
        }
        if self.initial_step < self.min_step || self.initial_step > self.max_step {
            return Err(FieldError::new(
                f("initial_step"),
                format!(
                    "must lie between min_step {} and max_step {}, got {}",
                    self.min_step, self.max_step, self.initial_step
                ),
            ));
        }
        if self.max_speed_step > 1.0 {
            return Err(FieldError::new(
                f("max_speed_step"),
                format!(
                    "is a fraction of the speed range, at most 1, got {}",
                    self.max_speed_step
                ),
            ));
        }
        if self.max_turn_deg >= 180.0 {
            return Err(FieldError::new(
                f("max_turn_deg"),
                format!("must be below 180, got {}", self.max_turn_deg),
            ));
        }
        if ![1, 2, 4, 8].contains(&self.max_period) {
            return Err(FieldError::new(
                f("max_period"),
                format!(
                    "must be 1, 2, 4 or 8 (periods reached by doublings), got {}",
                    self.max_period
                ),
            ));
        }
        if self.hill_harmonics > 400 {
            return Err(FieldError::new(
                f("hill_harmonics"),
                format!("must be at most 400, got {}", self.hill_harmonics),
            ));
        }
        if let Some(k) = self.participation_factor {
            if !(k.is_finite() && k >= 0.0) {
                return Err(FieldError::new(
                    f("participation_factor"),
                    format!("must be finite and >= 0, got {k}"),
                ));
            }
        }
        Ok(())
    }
}

/// The settings a case file gets for the keys it leaves out (one source: the serde defaults
/// below), and no speed range (0, 0, 0 rpm: set one, validation rejects a zero step).
impl Default for Analysis {
    fn default() -> Self {
        Analysis {
            speed_start_rpm: 0.0,
            speed_stop_rpm: 0.0,
            speed_step_rpm: 0.0,
            harmonics: default_harmonics(),
            sweep: SweepDirection::default(),
            method: Method::default(),
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            relaxation: default_relaxation(),
            time_samples: 0,
            time_history_speeds_rpm: Vec::new(),
            modes: default_mode_count(),
            output_dir: None,
            continuation: Continuation::default(),
        }
    }
}

fn default_harmonics() -> usize {
    5
}
fn default_tolerance() -> f64 {
    1e-8
}
fn default_max_iterations() -> usize {
    100
}
fn default_relaxation() -> [f64; 2] {
    [0.001, 0.13]
}
fn default_mode_count() -> usize {
    12
}

/// Largest number of speed points of a sweep (per direction).
pub const MAX_SPEED_POINTS: usize = 100_000;

/// Largest time_samples (the FFT size of the time grid per period): 2^16, far above the
/// 4 (H + 1) that H <= 200 harmonics need.
pub const MAX_TIME_SAMPLES: usize = 1 << 16;

/// Largest number of time-history speeds (each writes files).
pub const MAX_TIME_HISTORY_SPEEDS: usize = 100;

/// Largest relative residual `analysis.tolerance` may accept.
pub const MAX_TOLERANCE: f64 = 0.01;

/// Largest backlash (m): 10 mm, five times that of the coarsest industrial gears (module 50,
/// about 2 mm); above it the mesh is not a gear mesh and the sweep cannot converge.
pub const MAX_BACKLASH_M: f64 = 0.01;

impl Analysis {
    /// Checks the analysis settings on their own (they refer to nothing else in the case);
    /// the error names the field under `analysis`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let a = self;
        positive("analysis.speed_start_rpm".into(), a.speed_start_rpm)?;
        positive("analysis.speed_step_rpm".into(), a.speed_step_rpm)?;
        finite("analysis.speed_stop_rpm".into(), a.speed_stop_rpm)?;
        if a.speed_stop_rpm < a.speed_start_rpm {
            return Err(FieldError::new(
                "analysis.speed_stop_rpm",
                format!(
                    "the speed range is empty: stop {} rpm is below start {} rpm",
                    a.speed_stop_rpm, a.speed_start_rpm
                ),
            ));
        }
        let count = a.speed_count();
        if !(count.is_finite() && count <= MAX_SPEED_POINTS as f64) {
            return Err(FieldError::new(
                "analysis.speed_step_rpm",
                format!(
                    "gives {count:.3e} speed points from {:.6e} to {:.6e} rpm, above the limit of {MAX_SPEED_POINTS}: use a larger step or a narrower range",
                    a.speed_start_rpm, a.speed_stop_rpm
                ),
            ));
        }
        if a.harmonics == 0 || a.harmonics > 200 {
            return Err(FieldError::new(
                "analysis.harmonics",
                format!("must lie in 1..=200, got {}", a.harmonics),
            ));
        }
        positive("analysis.tolerance".into(), a.tolerance)?;
        // Above 1 % every start "converges" and the sweep reports its guesses (the thesis
        // recommends 0.01 for the describing function; Newton's default is 1e-8).
        if a.tolerance > MAX_TOLERANCE {
            return Err(FieldError::new(
                "analysis.tolerance",
                format!(
                    "{} is above {MAX_TOLERANCE}: the relative residual of an accepted point would be meaningless",
                    a.tolerance
                ),
            ));
        }
        if a.max_iterations == 0 {
            return Err(FieldError::new(
                "analysis.max_iterations",
                "must be at least 1",
            ));
        }
        for (k, r) in a.relaxation.iter().enumerate() {
            if !(r.is_finite() && *r > 0.0 && *r <= 1.0) {
                return Err(FieldError::new(
                    format!("analysis.relaxation[{k}]"),
                    format!("must lie in (0, 1], got {r}"),
                ));
            }
        }
        if a.time_samples != 0 && (!a.time_samples.is_power_of_two() || a.time_samples < 16) {
            return Err(FieldError::new(
                "analysis.time_samples",
                format!(
                    "must be 0 (automatic) or a power of two >= 16, got {}",
                    a.time_samples
                ),
            ));
        }
        if a.time_samples > MAX_TIME_SAMPLES {
            return Err(FieldError::new(
                "analysis.time_samples",
                format!(
                    "{} is above the limit of {MAX_TIME_SAMPLES} (200 harmonics need 1024; the memory grows with it): use 0 (automatic) or a smaller power of two",
                    a.time_samples
                ),
            ));
        }
        if a.time_history_speeds_rpm.len() > MAX_TIME_HISTORY_SPEEDS {
            return Err(FieldError::new(
                "analysis.time_history_speeds_rpm",
                format!(
                    "has {} speeds, above the limit of {MAX_TIME_HISTORY_SPEEDS} (each writes its own files)",
                    a.time_history_speeds_rpm.len()
                ),
            ));
        }
        for (k, s) in a.time_history_speeds_rpm.iter().enumerate() {
            positive(format!("analysis.time_history_speeds_rpm[{k}]"), *s)?;
            if a.time_history_speeds_rpm[..k].contains(s) {
                return Err(FieldError::new(
                    format!("analysis.time_history_speeds_rpm[{k}]"),
                    format!("{s} rpm is listed twice"),
                ));
            }
        }
        a.continuation.validate()
    }

    /// Make the case's speed range follow an explicit grid `speeds_rpm` (ascending, at least one
    /// point; `--speeds`): start, stop and step from the grid, so that everything derived from
    /// the range (the narrow-resonance windows, the manifest's record) agrees with it, and time
    /// histories outside it dropped (they would fall on its end points).
    pub fn use_speed_grid(&mut self, speeds_rpm: &[f64]) {
        let (Some(&first), Some(&last)) = (speeds_rpm.first(), speeds_rpm.last()) else {
            return;
        };
        self.speed_start_rpm = first;
        self.speed_stop_rpm = last;
        if speeds_rpm.len() > 1 {
            self.speed_step_rpm = speeds_rpm[1] - speeds_rpm[0];
        }
        self.time_history_speeds_rpm
            .retain(|&s| s >= first && s <= last);
    }

    /// Number of speed points of the grid, computed without building it (infinite or huge
    /// for a range the step cannot cover).
    pub fn speed_count(&self) -> f64 {
        let span = self.speed_stop_rpm - self.speed_start_rpm;
        (span / self.speed_step_rpm + 1e-9).floor() + 1.0
    }

    /// The speed points (rpm), start to stop inclusive (at most [`MAX_SPEED_POINTS`]).
    pub fn speeds_rpm(&self) -> Vec<f64> {
        let count = self.speed_count().min(MAX_SPEED_POINTS as f64) as usize;
        (0..count)
            .map(|i| self.speed_start_rpm + i as f64 * self.speed_step_rpm)
            .collect()
    }
}

/// A validated case: the data plus where it came from (for messages and relative paths).
///
/// The only input of [`crate::model::Model::from_case`], and made only by validation
/// ([`load`], [`parse`], [`LoadedCase::new`], [`LoadedCase::edit`]): its fields are private and
/// the case is read through [`LoadedCase::case`], so a case cannot be changed after it was
/// checked. To change one, [`LoadedCase::edit`] edits a copy and validates it again.
#[derive(Debug, Clone)]
pub struct LoadedCase {
    case: Case,
    /// The file it was read from.
    path: PathBuf,
    /// Its text (to point at lines in error messages).
    text: String,
}

impl LoadedCase {
    /// Validate `case` ([`Case::validate`]) and keep it with the file `path` its relative paths
    /// (STE tables) resolve from and the `text` it was read from (hashed into manifests; for a
    /// case made in code, its TOML or an empty string).
    pub fn new(
        case: Case,
        path: impl Into<PathBuf>,
        text: impl Into<String>,
    ) -> Result<LoadedCase, FieldError> {
        case.validate()?;
        Ok(LoadedCase {
            case,
            path: path.into(),
            text: text.into(),
        })
    }

    /// The validated case (read only).
    pub fn case(&self) -> &Case {
        &self.case
    }

    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The text it was read from (the case file's text; for an edited case, that of the case
    /// before the edit).
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The case, given up for editing (validate it again with [`LoadedCase::new`]).
    pub fn into_case(self) -> Case {
        self.case
    }

    /// Edit the case and validate it again. The path and text stay those of the file
    /// (relative paths resolve as before). An edit that makes the case invalid is a
    /// [`CaseError::Invalid`] naming the file and the field, without a line (the edited value
    /// is not in the file).
    ///
    /// ```
    /// use gearsim::case;
    /// let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
    /// let half_load = loaded.edit(|c| c.meshes[0].static_load_n /= 2.0).unwrap();
    /// assert_eq!(half_load.case().meshes[0].static_load_n, 2295.0 / 2.0);
    /// let err = half_load.edit(|c| c.meshes[0].backlash_m = -1e-4).unwrap_err();
    /// assert!(err.to_string().starts_with("cases/kubo.toml: meshes[0].backlash_m: "));
    /// ```
    pub fn edit(mut self, edit: impl FnOnce(&mut Case)) -> Result<LoadedCase, CaseError> {
        edit(&mut self.case);
        let checked = self.case.validate();
        self.checked_after_edit(checked)
    }

    /// [`LoadedCase::edit`] for an edit of the analysis settings only, which are checked
    /// again on their own ([`Analysis::validate`]): nothing else in the case refers to them,
    /// so the rest stays valid without its checks being made again (a load-distribution
    /// table's check builds its whole model). The command line's options edit the case this
    /// way.
    ///
    /// ```
    /// use gearsim::case;
    /// let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
    /// let five = loaded.edit_analysis(|a| a.harmonics = 5).unwrap();
    /// assert_eq!(five.case().analysis.harmonics, 5);
    /// let err = five.edit_analysis(|a| a.speed_step_rpm = -1.0).unwrap_err();
    /// assert!(err.to_string().starts_with("cases/kubo.toml: analysis.speed_step_rpm: "));
    /// ```
    pub fn edit_analysis(
        mut self,
        edit: impl FnOnce(&mut Analysis),
    ) -> Result<LoadedCase, CaseError> {
        edit(&mut self.case.analysis);
        let checked = self.case.analysis.validate();
        self.checked_after_edit(checked)
    }

    /// The edited case, or the check's error naming the file and the field without a line
    /// (the edited value is not in the file).
    fn checked_after_edit(self, checked: Result<(), FieldError>) -> Result<LoadedCase, CaseError> {
        match checked {
            Ok(()) => Ok(self),
            Err(FieldError { path, problem }) => Err(CaseError::Invalid {
                file: self.path,
                line: None,
                field: path,
                message: problem,
            }),
        }
    }

    /// Name of the case: the file stem (`kubo` for `cases/kubo.toml`).
    pub fn name(&self) -> String {
        self.path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "case".to_string())
    }

    /// Resolve a path given in the case file relative to the case file's folder.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new(".")).join(p)
        }
    }
}

/// Read, parse and validate a case file. A wrong value is a [`CaseError::Invalid`] naming
/// the file, line and field.
///
/// # Examples
///
/// ```
/// use gearsim::case;
/// let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
/// assert_eq!(loaded.name(), "kubo");
/// assert_eq!(loaded.case().meshes[0].static_load_n, 2295.0);
/// let err = case::load(std::path::Path::new("cases/no_such.toml")).unwrap_err();
/// assert!(err.to_string().starts_with("cases/no_such.toml: cannot read"), "{err}");
/// ```
pub fn load(path: &Path) -> Result<LoadedCase, CaseError> {
    let text = crate::input::read_text(path).map_err(|message| CaseError::Io {
        file: path.to_path_buf(),
        message,
    })?;
    parse(&text, path)
}

/// Parse and validate case text; `path` is used in messages and for relative paths. An invalid
/// case is a [`CaseError::Invalid`] with the line of the field when it can be found in `text`.
pub fn parse(text: &str, path: &Path) -> Result<LoadedCase, CaseError> {
    let case: Case = crate::input::from_toml(text).map_err(|e| CaseError::Syntax {
        file: path.to_path_buf(),
        line: e.line,
        column: e.column,
        message: e.to_string(),
    })?;
    LoadedCase::new(case, path, text).map_err(
        |FieldError {
             path: field,
             problem,
         }| {
            CaseError::Invalid {
                file: path.to_path_buf(),
                line: locate(text, &field),
                field,
                message: problem,
            }
        },
    )
}

/// Best-effort line of a field path such as `meshes[1].driver` or `shafts[0].segments[2].length_m`:
/// finds the n-th `[[table]]` header (nested headers `[[shafts.segments]]` counted within their
/// parent) and then the key below it. Returns None when the text is laid out otherwise.
fn locate(text: &str, field: &str) -> Option<usize> {
    let mut parts: Vec<(String, Option<usize>)> = Vec::new();
    for piece in field.split('.') {
        match piece.find('[') {
            Some(i) => {
                let idx = piece[i + 1..piece.len() - 1].parse().ok()?;
                parts.push((piece[..i].to_string(), Some(idx)));
            }
            None => parts.push((piece.to_string(), None)),
        }
    }
    let lines: Vec<&str> = text.lines().collect();
    let mut start = 0usize;
    let mut end = lines.len();
    let mut header_path = String::new();
    let mut key: Option<String> = None;
    for (name, idx) in &parts {
        match idx {
            Some(n) => {
                header_path = if header_path.is_empty() {
                    name.clone()
                } else {
                    format!("{header_path}.{name}")
                };
                let header = format!("[[{header_path}]]");
                let hits: Vec<usize> = (start..end)
                    .filter(|&i| lines[i].trim() == header)
                    .collect();
                let at = *hits.get(*n)?;
                start = at;
                // The entry ends at the next header of the same array or of a parent.
                end = hits.get(n + 1).copied().unwrap_or(end);
            }
            None => {
                if key.is_some() {
                    // A sub-table such as `meshes[0].ste.kind`: look for `[meshes.ste]` or the key itself.
                    header_path = format!("{header_path}.{}", key.take().unwrap_or_default());
                }
                key = Some(name.clone());
            }
        }
    }
    let key = key?;
    (start..end)
        .find(|&i| {
            let l = lines[i].trim_start();
            l.starts_with(&key)
                && l[key.len()..]
                    .trim_start()
                    .starts_with(|c| c == '=' || c == '.')
        })
        .or(Some(start))
        .map(|i| i + 1)
}

/// Plausible magnitudes of a gear-system quantity, by the unit suffix of its field name:
/// (smallest positive value, largest magnitude, what it is). Far outside these the model is
/// not a gearbox (a 1e300 N/m bearing, a 1e-300 m shaft) and the solvers fail without saying
/// why; a value in the wrong unit (mm for m) is the usual cause. Checked longest suffix first.
const PLAUSIBLE: [(&str, f64, f64, &str); 13] = [
    ("_n_m_per_rad", 1e-6, 1e16, "N m/rad"),
    ("_kg_m", 0.0, 1e3, "kg m"),
    ("_n_s_per_m", 0.0, 1e12, "N s/m"),
    ("_kg_per_m3", 1.0, 1e6, "kg/m^3"),
    ("_n_per_m", 1e-6, 1e16, "N/m"),
    ("_kg_m2", 1e-15, 1e8, "kg m^2"),
    ("_n_m", 0.0, 1e12, "N m"),
    ("_kg", 1e-9, 1e8, "kg"),
    ("_pa", 1e3, 1e13, "Pa"),
    ("_rpm", 1e-3, 1e7, "rpm"),
    ("_n", 0.0, 1e12, "N"),
    // Down to 1e-12 m: STE harmonics and eccentricities are small, a 1e-300 m shaft is not.
    ("_m", 1e-12, 1e3, "m"),
    ("_s", 0.0, 1.0, "s"),
];

/// `v` within the plausible magnitudes of its unit (see [`PLAUSIBLE`]); a zero passes.
fn plausible(field: &str, v: f64) -> Result<(), String> {
    let key = field.rsplit('.').next().unwrap_or(field);
    let key = key.split('[').next().unwrap_or(key);
    let Some(&(_, lo, hi, unit)) = PLAUSIBLE.iter().find(|(suffix, ..)| key.ends_with(suffix))
    else {
        return Ok(());
    };
    if v.abs() > hi || (v != 0.0 && v.abs() < lo) {
        return Err(format!(
            "{v} {unit} is outside the range of a gear system ({lo:e} to {hi:e} {unit} in magnitude): SI units are expected (metres, not millimetres)"
        ));
    }
    Ok(())
}

/// The radial clearance and preload of bearing `b` (`f` names its fields): the clearance
/// finite and >= 0 (a preloaded, negative-clearance bearing is not modelled: give the
/// preload as a force), the preload finite; a clearance only on a bearing whose radial
/// stiffness is isotropic (kxx = kyy) and without cross-coupled terms, since the law
/// k (r - c) along the radial direction has one stiffness k.
fn check_clearance(f: &dyn Fn(&str) -> String, b: &Bearing) -> Result<(), FieldError> {
    let c = b.radial_clearance_m;
    if !c.is_finite() {
        return Err(FieldError::new(
            f("radial_clearance_m"),
            format!("must be finite, got {c}"),
        ));
    }
    if c < 0.0 {
        return Err(FieldError::new(
            f("radial_clearance_m"),
            format!("must be >= 0 m, got {c} (a preloaded bearing is given by preload_n, not by a negative clearance)"),
        ));
    }
    for (axis, v) in ["x", "y"].iter().zip(b.preload_n) {
        if !v.is_finite() {
            return Err(FieldError::new(
                f("preload_n"),
                format!("the {axis} component must be finite, got {v}"),
            ));
        }
    }
    if c > 0.0 {
        if b.kxx_n_per_m != b.kyy_n_per_m {
            return Err(FieldError::new(
                f("radial_clearance_m"),
                format!(
                    "a bearing in clearance needs one radial stiffness (the law is k (r - c) along the radial direction): kxx_n_per_m = {} and kyy_n_per_m = {} differ",
                    b.kxx_n_per_m, b.kyy_n_per_m
                ),
            ));
        }
        if b.kxy_n_per_m != 0.0 || b.kyx_n_per_m != 0.0 {
            return Err(FieldError::new(
                f("radial_clearance_m"),
                format!(
                    "a bearing in clearance cannot have cross-coupled stiffness (kxy_n_per_m = {}, kyx_n_per_m = {}): the radial dead zone acts along the radial direction only",
                    b.kxy_n_per_m, b.kyx_n_per_m
                ),
            ));
        }
    }
    Ok(())
}

fn positive(field: String, v: f64) -> Result<(), FieldError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(FieldError::new(
            field,
            format!("must be a positive number, got {v}"),
        ));
    }
    plausible(&field, v).map_err(|m| FieldError::new(field, m))
}

fn non_negative(field: String, v: f64) -> Result<(), FieldError> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(FieldError::new(
            field,
            format!("must be zero or positive, got {v}"),
        ));
    }
    plausible(&field, v).map_err(|m| FieldError::new(field, m))
}

/// Cosine and sine coefficients of one series (an STE, a stiffness variation) under the table
/// `at`: equal lengths, at least one harmonic, every coefficient finite.
fn fourier_pair(
    at: &str,
    (cos_name, cos): (&str, &[f64]),
    (sin_name, sin): (&str, &[f64]),
) -> Result<(), FieldError> {
    if cos.len() != sin.len() {
        return Err(FieldError::new(
            format!("{at}.{sin_name}"),
            format!(
                "has {} coefficients but {cos_name} has {}: give one cosine and one sine coefficient per mesh harmonic",
                sin.len(),
                cos.len()
            ),
        ));
    }
    if cos.is_empty() {
        return Err(FieldError::new(
            format!("{at}.{cos_name}"),
            "needs at least one harmonic",
        ));
    }
    for (k, v) in cos.iter().chain(sin).enumerate() {
        finite(format!("{at}.coefficient[{k}]"), *v)?;
    }
    Ok(())
}

fn finite(field: String, v: f64) -> Result<(), FieldError> {
    if !v.is_finite() {
        return Err(FieldError::new(
            field,
            format!("must be a finite number, got {v}"),
        ));
    }
    plausible(&field, v).map_err(|m| FieldError::new(field, m))
}

fn unique<'a>(what: &str, names: impl Iterator<Item = &'a String>) -> Result<(), FieldError> {
    let mut seen = HashSet::new();
    for (i, n) in names.enumerate() {
        if n.trim().is_empty() {
            return Err(FieldError::new(
                format!("{what}[{i}].name"),
                "must not be empty",
            ));
        }
        if !seen.insert(n.clone()) {
            return Err(FieldError::new(
                format!("{what}[{i}].name"),
                format!("\"{n}\" is defined twice"),
            ));
        }
    }
    Ok(())
}

impl Case {
    /// Find a shaft index by name.
    pub fn shaft_index(&self, name: &str) -> Option<usize> {
        self.shafts.iter().position(|s| s.name == name)
    }

    /// Find a gear index by name.
    pub fn gear_index(&self, name: &str) -> Option<usize> {
        self.gears.iter().position(|g| g.name == name)
    }

    fn check_location(&self, field: &str, shaft: &str, node: usize) -> Result<(), FieldError> {
        let s = self.shaft_index(shaft).ok_or_else(|| {
            FieldError::new(
                format!("{field}.shaft"),
                format!("shaft \"{shaft}\" is not defined"),
            )
        })?;
        let n = self.shafts[s].node_count();
        if node >= n {
            return Err(FieldError::new(
                format!("{field}.node"),
                format!(
                    "node {node} is past the end of shaft \"{shaft}\", which has nodes 0..={}",
                    n - 1
                ),
            ));
        }
        Ok(())
    }

    /// The helices of mesh `m` (index `i`), its driver `d` and driven gear `g`, mesh, and its
    /// load-distribution table (if any) has the same helices: equal helix angles, opposite
    /// hands on an external mesh and the same hand on an internal one (the tooth lines must
    /// coincide at the contact), and equal base helix angles (equal transverse pressure angles).
    fn check_helix_pair(&self, i: usize, m: &Mesh, d: usize, g: usize) -> Result<(), FieldError> {
        let (gd, gg) = (&self.gears[d], &self.gears[g]);
        // The mesh's load-distribution table describes the same two gears: its STE and
        // stiffness (ste.kind = "ldp") must come from the same helix.
        if let Some(ldp) = &m.ldp {
            for (member, input, gear) in [("pinion", &ldp.pinion, gd), ("gear", &ldp.gear, gg)] {
                let field = |f: &str| format!("meshes[{i}].ldp.{member}.{f}");
                if input.helix_angle_deg != gear.helix_angle_deg {
                    return Err(FieldError::new(
                        field("helix_angle_deg"),
                        format!(
                            "mesh \"{}\": the load-distribution {member} has a helix angle of {} deg but gear \"{}\" has {} deg: the table must describe the mesh's gears",
                            m.name, input.helix_angle_deg, gear.name, gear.helix_angle_deg
                        ),
                    ));
                }
                if gear.is_helical() && input.hand != gear.hand {
                    return Err(FieldError::new(
                        field("hand"),
                        format!(
                            "mesh \"{}\": the load-distribution {member} has {} but gear \"{}\" has {}",
                            m.name,
                            hand_name(input.hand),
                            gear.name,
                            hand_name(gear.hand)
                        ),
                    ));
                }
            }
        }
        if !gd.is_helical() && !gg.is_helical() {
            return Ok(());
        }
        if gd.helix_angle_deg != gg.helix_angle_deg {
            return Err(FieldError::new(
                format!("gears[{g}].helix_angle_deg"),
                format!(
                    "gear \"{}\" has a helix angle of {} deg but its mate \"{}\" in mesh \"{}\" has {} deg: meshing helical gears have equal helix angles",
                    gg.name, gg.helix_angle_deg, gd.name, m.name, gd.helix_angle_deg
                ),
            ));
        }
        if (gd.hand == gg.hand) != m.internal {
            let (want, why) = if m.internal {
                ("the same hand", "an internal mesh")
            } else {
                ("opposite hands", "an external mesh")
            };
            return Err(FieldError::new(
                format!("gears[{g}].hand"),
                format!(
                    "gears \"{}\" and \"{}\" of {why} \"{}\" need {want}, got {} and {}",
                    gd.name,
                    gg.name,
                    m.name,
                    hand_name(gd.hand),
                    hand_name(gg.hand)
                ),
            ));
        }
        let (bd, bg) = (gd.base_helix_angle_rad(), gg.base_helix_angle_rad());
        // A thousandth of the angle: base diameters rounded to 0.1 mm stay well inside it.
        if (bd - bg).abs() > 1e-3 * bd.abs().max(bg.abs()) {
            return Err(FieldError::new(
                format!("gears[{g}].base_diameter_m"),
                format!(
                    "the base helix angles of \"{}\" ({:.6} deg) and \"{}\" ({:.6} deg) differ: their base-to-pitch diameter ratios (transverse pressure angles) must be equal for the gears to mesh",
                    gd.name,
                    bd.to_degrees(),
                    gg.name,
                    bg.to_degrees()
                ),
            ));
        }
        Ok(())
    }

    /// Physical and referential checks: the first problem found, with its field path. A case
    /// that passes becomes a [`LoadedCase`] ([`LoadedCase::new`], [`parse`], [`load`]), the
    /// only input of [`crate::model::Model::from_case`].
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.materials.is_empty() {
            return Err(FieldError::new(
                "materials",
                "at least one material is needed",
            ));
        }
        unique("materials", self.materials.iter().map(|m| &m.name))?;
        for (i, m) in self.materials.iter().enumerate() {
            let f = |k: &str| format!("materials[{i}].{k}");
            positive(f("youngs_modulus_pa"), m.youngs_modulus_pa)?;
            positive(f("density_kg_per_m3"), m.density_kg_per_m3)?;
            non_negative(f("viscous_damping_s"), m.viscous_damping_s)?;
            non_negative(f("loss_factor"), m.loss_factor)?;
            match (m.shear_modulus_pa, m.poisson_ratio) {
                (Some(_), Some(_)) => {
                    return Err(FieldError::new(
                        f("poisson_ratio"),
                        "give shear_modulus_pa or poisson_ratio, not both",
                    ))
                }
                (None, None) => {
                    return Err(FieldError::new(
                        f("shear_modulus_pa"),
                        "give shear_modulus_pa or poisson_ratio",
                    ))
                }
                (Some(g), None) => positive(f("shear_modulus_pa"), g)?,
                (None, Some(nu)) => {
                    if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
                        return Err(FieldError::new(
                            f("poisson_ratio"),
                            format!("must lie in (-1, 0.5), got {nu}"),
                        ));
                    }
                }
            }
        }
        if self.shafts.is_empty() {
            return Err(FieldError::new("shafts", "at least one shaft is needed"));
        }
        unique("shafts", self.shafts.iter().map(|s| &s.name))?;
        for (i, s) in self.shafts.iter().enumerate() {
            finite(format!("shafts[{i}].position_m"), s.position_m[0])?;
            finite(format!("shafts[{i}].position_m"), s.position_m[1])?;
            for (j, seg) in s.segments.iter().enumerate() {
                let f = |k: &str| format!("shafts[{i}].segments[{j}].{k}");
                positive(f("length_m"), seg.length_m)?;
                positive(f("outer_diameter_m"), seg.outer_diameter_m)?;
                non_negative(f("inner_diameter_m"), seg.inner_diameter_m)?;
                if seg.inner_diameter_m >= seg.outer_diameter_m {
                    return Err(FieldError::new(
                        f("inner_diameter_m"),
                        format!(
                            "inner diameter {} m must be less than the outer diameter {} m",
                            seg.inner_diameter_m, seg.outer_diameter_m
                        ),
                    ));
                }
                finite(f("axial_load_n"), seg.axial_load_n)?;
                let Some(material) = self.materials.iter().find(|m| m.name == seg.material) else {
                    return Err(FieldError::new(
                        f("material"),
                        format!("material \"{}\" is not defined", seg.material),
                    ));
                };
                // A compression above the Euler load of the whole shaft, pinned at both ends,
                // pi^2 E I / L^2 with this segment's E I, buckles it: the geometric stiffness
                // then makes the stiffness indefinite (modes at 0 Hz, negative energies).
                if seg.axial_load_n < 0.0 {
                    let shaft_length: f64 = s.segments.iter().map(|g| g.length_m).sum();
                    let second_moment = std::f64::consts::PI / 64.0
                        * (seg.outer_diameter_m.powi(4) - seg.inner_diameter_m.powi(4));
                    let euler =
                        std::f64::consts::PI.powi(2) * material.youngs_modulus_pa * second_moment
                            / shaft_length.powi(2);
                    if -seg.axial_load_n >= euler {
                        return Err(FieldError::new(
                            f("axial_load_n"),
                            format!(
                                "a compression of {} N is above the Euler buckling load pi^2 E I / L^2 = {euler:.4e} N of the shaft (length {shaft_length} m, pinned at both ends, this segment's E I): the shaft buckles",
                                -seg.axial_load_n
                            ),
                        ));
                    }
                }
            }
        }
        unique("bearings", self.bearings.iter().map(|b| &b.name))?;
        for (i, b) in self.bearings.iter().enumerate() {
            let f = |k: &str| format!("bearings[{i}].{k}");
            self.check_location(&format!("bearings[{i}]"), &b.shaft, b.node)?;
            // Direct terms must be positive; cross-coupled terms may have any sign.
            positive(f("kxx_n_per_m"), b.kxx_n_per_m)?;
            positive(f("kyy_n_per_m"), b.kyy_n_per_m)?;
            finite(f("kxy_n_per_m"), b.kxy_n_per_m)?;
            finite(f("kyx_n_per_m"), b.kyx_n_per_m)?;
            non_negative(f("cxx_n_s_per_m"), b.cxx_n_s_per_m)?;
            non_negative(f("cyy_n_s_per_m"), b.cyy_n_s_per_m)?;
            finite(f("cxy_n_s_per_m"), b.cxy_n_s_per_m)?;
            finite(f("cyx_n_s_per_m"), b.cyx_n_s_per_m)?;
            non_negative(f("kzz_n_per_m"), b.kzz_n_per_m)?;
            non_negative(
                f("tilt_stiffness_n_m_per_rad"),
                b.tilt_stiffness_n_m_per_rad,
            )?;
            non_negative(
                f("torsional_stiffness_n_m_per_rad"),
                b.torsional_stiffness_n_m_per_rad,
            )?;
            check_clearance(&f, b)?;
        }
        unique("disks", self.disks.iter().map(|d| &d.name))?;
        for (i, d) in self.disks.iter().enumerate() {
            let f = |k: &str| format!("disks[{i}].{k}");
            self.check_location(&format!("disks[{i}]"), &d.shaft, d.node)?;
            let geometric = d.outer_diameter_m.is_some()
                || d.thickness_m.is_some()
                || d.density_kg_per_m3.is_some();
            let by_properties = d.mass_kg.is_some() || d.polar_inertia_kg_m2.is_some();
            match (geometric, by_properties) {
                (true, true) => {
                    return Err(FieldError::new(
                        f("mass_kg"),
                        "give either geometry (outer_diameter_m, thickness_m, density_kg_per_m3) or properties (mass_kg, polar_inertia_kg_m2), not both",
                    ))
                }
                (false, false) => {
                    return Err(FieldError::new(
                        f("outer_diameter_m"),
                        "give geometry (outer_diameter_m, thickness_m, density_kg_per_m3) or properties (mass_kg, polar_inertia_kg_m2)",
                    ))
                }
                (true, false) => {
                    let od = d.outer_diameter_m.ok_or_else(|| FieldError::new(f("outer_diameter_m"), "is required with the geometric form"))?;
                    let t = d.thickness_m.ok_or_else(|| FieldError::new(f("thickness_m"), "is required with the geometric form"))?;
                    let rho = d.density_kg_per_m3.ok_or_else(|| FieldError::new(f("density_kg_per_m3"), "is required with the geometric form"))?;
                    positive(f("outer_diameter_m"), od)?;
                    positive(f("thickness_m"), t)?;
                    positive(f("density_kg_per_m3"), rho)?;
                    let id = d.inner_diameter_m.unwrap_or(0.0);
                    non_negative(f("inner_diameter_m"), id)?;
                    if id >= od {
                        return Err(FieldError::new(f("inner_diameter_m"), format!("inner diameter {id} m must be less than the outer diameter {od} m")));
                    }
                }
                (false, true) => {
                    let m = d.mass_kg.ok_or_else(|| FieldError::new(f("mass_kg"), "is required with the property form"))?;
                    let ip = d.polar_inertia_kg_m2.ok_or_else(|| FieldError::new(f("polar_inertia_kg_m2"), "is required with the property form"))?;
                    non_negative(f("mass_kg"), m)?;
                    positive(f("polar_inertia_kg_m2"), ip)?;
                    if let Some(id) = d.diametral_inertia_kg_m2 {
                        non_negative(f("diametral_inertia_kg_m2"), id)?;
                    }
                }
            }
            non_negative(f("unbalance_kg_m"), d.unbalance_kg_m)?;
            finite(f("unbalance_phase_deg"), d.unbalance_phase_deg)?;
        }
        unique("inertias", self.inertias.iter().map(|d| &d.name))?;
        for (i, d) in self.inertias.iter().enumerate() {
            let f = |k: &str| format!("inertias[{i}].{k}");
            self.check_location(&format!("inertias[{i}]"), &d.shaft, d.node)?;
            positive(f("polar_inertia_kg_m2"), d.polar_inertia_kg_m2)?;
            non_negative(f("mass_kg"), d.mass_kg)?;
            non_negative(f("diametral_inertia_kg_m2"), d.diametral_inertia_kg_m2)?;
        }
        unique("gears", self.gears.iter().map(|g| &g.name))?;
        for (i, g) in self.gears.iter().enumerate() {
            let f = |k: &str| format!("gears[{i}].{k}");
            self.check_location(&format!("gears[{i}]"), &g.shaft, g.node)?;
            if g.teeth < 3 {
                return Err(FieldError::new(
                    f("teeth"),
                    format!("must be at least 3, got {}", g.teeth),
                ));
            }
            positive(f("pitch_diameter_m"), g.pitch_diameter_m)?;
            positive(f("face_width_m"), g.face_width_m)?;
            non_negative(f("bore_diameter_m"), g.bore_diameter_m)?;
            if g.bore_diameter_m >= g.pitch_diameter_m {
                return Err(FieldError::new(
                    f("bore_diameter_m"),
                    "must be less than the pitch diameter",
                ));
            }
            match (g.pressure_angle_deg, g.base_diameter_m) {
                (Some(_), Some(_)) => {
                    return Err(FieldError::new(
                        f("base_diameter_m"),
                        "give pressure_angle_deg or base_diameter_m, not both",
                    ))
                }
                (None, None) => {
                    return Err(FieldError::new(
                        f("pressure_angle_deg"),
                        "give pressure_angle_deg or base_diameter_m",
                    ))
                }
                (Some(a), None) => {
                    if !(a.is_finite() && a > 0.0 && a < 45.0) {
                        return Err(FieldError::new(
                            f("pressure_angle_deg"),
                            format!("must lie in (0, 45) deg, got {a}"),
                        ));
                    }
                }
                (None, Some(db)) => {
                    positive(f("base_diameter_m"), db)?;
                    if db >= g.pitch_diameter_m {
                        return Err(FieldError::new(
                            f("base_diameter_m"),
                            format!(
                                "base diameter {db} m must be less than the pitch diameter {} m",
                                g.pitch_diameter_m
                            ),
                        ));
                    }
                }
            }
            let has_override = g.polar_inertia_kg_m2.is_some() || g.mass_kg.is_some();
            if has_override {
                let ip = g.polar_inertia_kg_m2.ok_or_else(|| {
                    FieldError::new(
                        f("polar_inertia_kg_m2"),
                        "is required when mass_kg is given",
                    )
                })?;
                positive(f("polar_inertia_kg_m2"), ip)?;
                let m = g.mass_kg.ok_or_else(|| {
                    FieldError::new(
                        f("mass_kg"),
                        "is required when polar_inertia_kg_m2 is given",
                    )
                })?;
                non_negative(f("mass_kg"), m)?;
                if let Some(id) = g.diametral_inertia_kg_m2 {
                    non_negative(f("diametral_inertia_kg_m2"), id)?;
                }
            } else {
                let rho = g.density_kg_per_m3.ok_or_else(|| {
                    FieldError::new(
                        f("density_kg_per_m3"),
                        "is required unless mass_kg and polar_inertia_kg_m2 are given",
                    )
                })?;
                positive(f("density_kg_per_m3"), rho)?;
            }
            let beta = g.helix_angle_deg;
            if !(beta.is_finite() && (0.0..MAX_HELIX_ANGLE_DEG).contains(&beta)) {
                return Err(FieldError::new(
                    f("helix_angle_deg"),
                    format!("must lie in [0, {MAX_HELIX_ANGLE_DEG}) deg (0: spur), got {beta}; give the hand with hand = \"left\" or \"right\", not a negative angle"),
                ));
            }
            if g.is_helical() && g.hand.is_none() {
                return Err(FieldError::new(
                    f("hand"),
                    format!("is required for a helical gear (helix_angle_deg = {beta}): give hand = \"left\" or \"right\""),
                ));
            }
            // The axial load W tan(beta_b) must reach the ground: without an axial spring the
            // shaft screws along its axis (a rigid-body mode the drive torque works on).
            if g.is_helical()
                && !self
                    .bearings
                    .iter()
                    .any(|b| b.shaft == g.shaft && b.kzz_n_per_m > 0.0)
            {
                return Err(FieldError::new(
                    f("helix_angle_deg"),
                    format!("helical gear \"{}\" needs an axial bearing on its shaft \"{}\" (a bearing there with kzz_n_per_m > 0) to carry its axial load", g.name, g.shaft),
                ));
            }
            non_negative(f("eccentricity_m"), g.eccentricity_m)?;
            finite(f("eccentricity_phase_deg"), g.eccentricity_phase_deg)?;
            non_negative(f("unbalance_kg_m"), g.unbalance_kg_m)?;
            finite(f("unbalance_phase_deg"), g.unbalance_phase_deg)?;
        }
        // No meshes is a plain rotor (every shaft at the analysis speed); gears without a
        // mesh are then only disks.
        unique("meshes", self.meshes.iter().map(|m| &m.name))?;
        for (i, m) in self.meshes.iter().enumerate() {
            let f = |k: &str| format!("meshes[{i}].{k}");
            let d = self.gear_index(&m.driver).ok_or_else(|| {
                FieldError::new(f("driver"), format!("gear \"{}\" is not defined", m.driver))
            })?;
            let g = self.gear_index(&m.driven).ok_or_else(|| {
                FieldError::new(f("driven"), format!("gear \"{}\" is not defined", m.driven))
            })?;
            if d == g {
                return Err(FieldError::new(
                    f("driven"),
                    "a gear cannot mesh with itself",
                ));
            }
            if self.gears[d].shaft == self.gears[g].shaft {
                return Err(FieldError::new(
                    f("driven"),
                    format!(
                        "gears \"{}\" and \"{}\" sit on the same shaft",
                        m.driver, m.driven
                    ),
                ));
            }
            self.check_helix_pair(i, m, d, g)?;
            if let Some(iso) = &m.iso6336 {
                iso.check()
                    .map_err(|(k, message)| FieldError::new(f(&format!("iso6336.{k}")), message))?;
            }
            // Where the mean stiffness k_h comes from when the field does not give it.
            let mean_from = match (&m.mesh_stiffness_variation, &m.ste) {
                (MeshStiffnessVariation::Ldp, SteSource::Ldp) => {
                    Some("mesh_stiffness_variation.kind = \"ldp\"")
                }
                (MeshStiffnessVariation::Ldp, _) => {
                    return Err(FieldError::new(f("mesh_stiffness_variation.kind"), "\"ldp\" needs ste.kind = \"ldp\": the secant stiffness and the unloaded transmission error that goes with it come from the same load-distribution analysis"))
                }
                (MeshStiffnessVariation::Table { .. }, SteSource::Ldp) => {
                    return Err(FieldError::new(f("mesh_stiffness_variation.kind"), "a stiffness table with ste.kind = \"ldp\" mixes two stiffness sources; use mesh_stiffness_variation.kind = \"ldp\" for the analysis's own secant stiffness"))
                }
                (MeshStiffnessVariation::Table { .. }, _) => {
                    Some("the mesh stiffness table (its mean)")
                }
                (_, SteSource::Ldp) => Some("ste.kind = \"ldp\""),
                _ => None,
            };
            match (m.mesh_stiffness_n_per_m, mean_from) {
                (Some(k), None) => positive(f("mesh_stiffness_n_per_m"), k)?,
                (None, None) => {
                    return Err(FieldError::new(f("mesh_stiffness_n_per_m"), "is required (or take it from the load-distribution analysis with ste.kind = \"ldp\")"))
                }
                (Some(_), Some(source)) => {
                    return Err(FieldError::new(f("mesh_stiffness_n_per_m"), format!("is given twice: {source} computes the mean mesh stiffness; remove this field")))
                }
                (None, Some(_)) => {}
            }
            if let MeshStiffnessVariation::Fourier {
                cos_n_per_m,
                sin_n_per_m,
            } = &m.mesh_stiffness_variation
            {
                fourier_pair(
                    &f("mesh_stiffness_variation"),
                    ("cos_n_per_m", cos_n_per_m),
                    ("sin_n_per_m", sin_n_per_m),
                )?;
            }
            if matches!(m.ste, SteSource::Ldp) && m.ldp.is_none() {
                return Err(FieldError::new(f("ste.kind"), "\"ldp\" needs the mesh's [meshes.ldp] table (gear geometry for the load-distribution analysis)"));
            }
            if let Some(l) = &m.ldp {
                // The table describes this mesh's gears: a ring gear exactly when the mesh is
                // internal (the pinion of an ldp table is always external).
                if l.gear.internal != m.internal {
                    return Err(FieldError::new(
                        f("ldp.gear.internal"),
                        format!(
                            "is {} but mesh \"{}\" has internal = {}: the load-distribution table must describe the mesh's gears",
                            l.gear.internal, m.name, m.internal
                        ),
                    ));
                }
                // kind = "fe" is resolved from the model (`model::resolved_ldp_input`, which
                // names meshes[i].ldp.system_deflection if the supports leave a shaft free);
                // the rest of the table is checked here with rigid supports in its place.
                let rigid;
                let l = if matches!(l.system_deflection, crate::ldp::SystemDeflection::Fe) {
                    rigid = crate::ldp::LdpInput {
                        system_deflection: crate::ldp::SystemDeflection::Rigid,
                        ..l.clone()
                    };
                    &rigid
                } else {
                    l
                };
                crate::ldp::LoadDistributionModel::new(l).map_err(|e| match &e {
                    crate::ldp::LdpError::InvalidInput { field, message } => {
                        FieldError::new(f(&format!("ldp.{field}")), message.clone())
                    }
                    // Too short a path of contact: the centre distance pulls the teeth apart.
                    crate::ldp::LdpError::ContactRatioBelowOne { .. } => {
                        FieldError::new(f("ldp.operating_centre_distance_m"), e.to_string())
                    }
                    _ => FieldError::new(f("ldp"), e.to_string()),
                })?;
            }
            non_negative(f("damping_ratio"), m.damping_ratio)?;
            if m.damping_ratio > 2.0 {
                return Err(FieldError::new(
                    f("damping_ratio"),
                    format!(
                        "{} is above 2: gear meshes have 0.03-0.17 (a ratio, not a percentage)",
                        m.damping_ratio
                    ),
                ));
            }
            non_negative(f("backlash_m"), m.backlash_m)?;
            if m.backlash_m > MAX_BACKLASH_M {
                return Err(FieldError::new(
                    f("backlash_m"),
                    format!(
                        "{} m is above {MAX_BACKLASH_M} m (10 mm; gears of module 50 have about 2 mm): give the backlash in metres",
                        m.backlash_m
                    ),
                ));
            }
            positive(f("static_load_n"), m.static_load_n)?;
            finite(f("line_of_action_deg"), m.line_of_action_deg)?;
            if let Some(g) = m.mesh_phase {
                if !(g.is_finite() && (0.0..1.0).contains(&g)) {
                    return Err(FieldError::new(
                        f("mesh_phase"),
                        format!("{g} is not a fraction of a mesh cycle in [0, 1) (a delay of 1 cycle is no delay; give 0.25, not 90 deg)"),
                    ));
                }
            }
            match &m.ste {
                SteSource::Rectangular {
                    peak_to_peak_m,
                    contact_ratio,
                } => {
                    non_negative(f("ste.peak_to_peak_m"), *peak_to_peak_m)?;
                    if !(contact_ratio.is_finite() && *contact_ratio >= 1.0) {
                        return Err(FieldError::new(f("ste.contact_ratio"), format!("contact ratio {contact_ratio} is below 1: the teeth would lose contact once per mesh")));
                    }
                    if *contact_ratio >= 2.0 {
                        return Err(FieldError::new(f("ste.contact_ratio"), format!("the rectangular wave describes 1 < contact ratio < 2 (one or two pairs in contact), got {contact_ratio}; give Fourier coefficients or a table instead")));
                    }
                }
                SteSource::Fourier { cos_m, sin_m } => {
                    fourier_pair(&f("ste"), ("cos_m", cos_m), ("sin_m", sin_m))?;
                }
                SteSource::Table { .. } | SteSource::Ldp | SteSource::None => {}
            }
        }
        for (name, loc) in [
            ("drive.input", &self.drive.input),
            ("drive.output", &self.drive.output),
        ] {
            if let Some(l) = loc {
                self.check_location(name, &l.shaft, l.node)?;
            }
        }
        for (i, t) in self.torque_fluctuations.iter().enumerate() {
            self.check_location(&format!("torque_fluctuations[{i}]"), &t.shaft, t.node)?;
            finite(
                format!("torque_fluctuations[{i}].amplitude_n_m"),
                t.amplitude_n_m,
            )?;
            if t.order == 0 {
                return Err(FieldError::new(
                    format!("torque_fluctuations[{i}].order"),
                    "must be at least 1",
                ));
            }
            if t.reference == FrequencyReference::Mesh && self.meshes.is_empty() {
                return Err(FieldError::new(
                    format!("torque_fluctuations[{i}].reference"),
                    "\"mesh\" needs a gear mesh, and the case has none: use \"shaft\"",
                ));
            }
        }
        unique("probes", self.probes.iter().map(|p| &p.name))?;
        for (i, p) in self.probes.iter().enumerate() {
            self.check_location(&format!("probes[{i}]"), &p.shaft, p.node)?;
            if p.directions.is_empty() {
                return Err(FieldError::new(
                    format!("probes[{i}].directions"),
                    format!("must name at least one of {}", PROBE_DIRECTIONS.join(", ")),
                ));
            }
            for (k, d) in p.directions.iter().enumerate() {
                if !PROBE_DIRECTIONS.contains(&d.as_str()) {
                    return Err(FieldError::new(
                        format!("probes[{i}].directions[{k}]"),
                        format!(
                            "unknown direction \"{d}\": use {}",
                            PROBE_DIRECTIONS.join(", ")
                        ),
                    ));
                }
                if p.directions[..k].contains(d) {
                    return Err(FieldError::new(
                        format!("probes[{i}].directions[{k}]"),
                        format!("\"{d}\" is listed twice"),
                    ));
                }
            }
        }
        self.analysis.validate()
    }
}
