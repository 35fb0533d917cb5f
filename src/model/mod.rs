//! Assembled linear model of the geared rotor: case file -> typed elements -> shaft blocks.
//!
//! Equation of motion (thesis eq. 3.1, mesh linearised at its mean stiffness):
//!     M x'' + (C + Omega_ref G + C_mesh) x' + (K + i H + K_mesh) x = f_static + f(t) - W g(p)
//! Each shaft owns one contiguous dof block (see `dofs`); shafts couple only through the gear
//! meshes, so M, C, G, H and K are block diagonal per shaft and the meshes add rank-one terms
//! k_h w w^T and c_m w w^T. G is stored per shaft per unit spin of that shaft; the shaft spin
//! is its signed speed ratio times the reference (driver) speed.

pub mod dofs;

use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;
use std::collections::VecDeque;
use std::f64::consts::PI;

use crate::case::{Case, FrequencyReference, LoadedCase};
use crate::elements::beam::TimoshenkoBeam;
use crate::elements::bearing::BearingElement;
use crate::elements::disk::RigidDisk;
use crate::elements::gear::{DiskElement, GearBody};
use crate::elements::segment::SegmentElement;
use crate::elements::{Contribution, Element};
use crate::error::ModelError;
use crate::mesh::{KinematicExcitation, MeshModel};
pub use dofs::{Dof, DofMap, Motion, DOF_PER_NODE};

/// A positive rational number num/den (speeds and frequencies as multiples of the reference
/// shaft speed are rational because tooth counts are integers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Ratio {
    pub num: u64,
    pub den: u64,
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

impl Ratio {
    /// num/den in lowest terms.
    pub fn new(num: u64, den: u64) -> Self {
        let g = gcd(num, den).max(1);
        Ratio {
            num: num / g,
            den: den / g,
        }
    }
    /// The value as a float.
    pub fn value(self) -> f64 {
        self.num as f64 / self.den as f64
    }
    /// Product.
    pub fn times(self, other: Ratio) -> Ratio {
        Ratio::new(self.num * other.num, self.den * other.den)
    }
    /// Greatest common divisor of two rationals: the largest r with a/r and b/r integers.
    pub fn gcd(self, other: Ratio) -> Ratio {
        let den = self.den / gcd(self.den, other.den) * other.den;
        let a = self.num * (den / self.den);
        let b = other.num * (den / other.den);
        Ratio::new(gcd(a, b), den)
    }
    /// self / other when that is a whole number.
    pub fn divide_exact(self, other: Ratio) -> Option<u64> {
        let num = self.num * other.den;
        let den = self.den * other.num;
        (num % den == 0).then_some(num / den)
    }
}

/// Dense matrices of one shaft block (size 6 * nodes).
#[derive(Debug, Clone)]
pub struct ShaftBlock {
    pub mass: Mat<f64>,
    pub damping: Mat<f64>,
    /// Per unit spin speed (rad/s) of this shaft.
    pub gyroscopic: Mat<f64>,
    pub hysteretic: Mat<f64>,
    pub stiffness: Mat<f64>,
}

impl ShaftBlock {
    fn zeros(n: usize) -> Self {
        ShaftBlock {
            mass: Mat::zeros(n, n),
            damping: Mat::zeros(n, n),
            gyroscopic: Mat::zeros(n, n),
            hysteretic: Mat::zeros(n, n),
            stiffness: Mat::zeros(n, n),
        }
    }

    /// The one scatter-add: an element's local matrices into this block.
    fn add(&mut self, c: &Contribution) {
        for (a, &na) in c.nodes.iter().enumerate() {
            for (b, &nb) in c.nodes.iter().enumerate() {
                for i in 0..DOF_PER_NODE {
                    for j in 0..DOF_PER_NODE {
                        let (li, lj) = (DOF_PER_NODE * a + i, DOF_PER_NODE * b + j);
                        let (gi, gj) = (DOF_PER_NODE * na + i, DOF_PER_NODE * nb + j);
                        self.mass[(gi, gj)] += c.mass[(li, lj)];
                        self.damping[(gi, gj)] += c.damping[(li, lj)];
                        self.gyroscopic[(gi, gj)] += c.gyroscopic[(li, lj)];
                        self.hysteretic[(gi, gj)] += c.hysteretic[(li, lj)];
                        self.stiffness[(gi, gj)] += c.stiffness[(li, lj)];
                    }
                }
            }
        }
    }
}

/// A shaft of the assembled model.
#[derive(Debug, Clone)]
pub struct ShaftModel {
    pub name: String,
    /// Axis position in the x-y plane (m).
    pub position_m: [f64; 2],
    /// Axial coordinate of each node from node 0 (m).
    pub node_z_m: Vec<f64>,
    /// Signed spin speed as a multiple of the reference shaft speed (negative: turns in -z).
    pub speed_ratio: f64,
    /// |speed ratio| as an exact rational.
    pub speed: Ratio,
    /// Global dof range.
    pub dofs: std::ops::Range<usize>,
    /// Matrices.
    pub block: ShaftBlock,
}

/// A bearing of the assembled model (for force recovery).
#[derive(Debug, Clone, Serialize)]
pub struct BearingModel {
    pub name: String,
    pub shaft: usize,
    pub node: usize,
    /// Global indices of ux and uy at the bearing node.
    pub dof_x: usize,
    pub dof_y: usize,
    /// [[kxx, kxy], [kyx, kyy]] (N/m).
    pub stiffness_n_per_m: [[f64; 2]; 2],
    /// [[cxx, cxy], [cyx, cyy]] (N s/m).
    pub damping_n_s_per_m: [[f64; 2]; 2],
}

/// A gear of the assembled model.
#[derive(Debug, Clone, Serialize)]
pub struct GearModel {
    pub name: String,
    pub shaft: usize,
    pub node: usize,
    pub teeth: u32,
    pub base_radius_m: f64,
    pub polar_inertia_kg_m2: f64,
}

/// A periodic external force on one dof.
#[derive(Debug, Clone, Serialize)]
pub struct PeriodicForce {
    /// Global dof.
    pub dof: usize,
    /// Frequency as a multiple of the reference shaft speed.
    pub frequency: Ratio,
    /// Complex amplitude (N or N m); multiplied by the shaft speed squared (rad/s)^2 when
    /// `unbalance` is set (then the amplitude is in kg m).
    #[serde(skip)]
    pub amplitude: Complex64,
    /// Mass-unbalance force: amplitude * Omega_shaft^2.
    pub unbalance: bool,
    /// Shaft whose speed squares the unbalance.
    pub shaft: usize,
}

/// The assembled model.
#[derive(Debug, Clone)]
pub struct Model {
    pub title: String,
    pub dofs: DofMap,
    pub shafts: Vec<ShaftModel>,
    pub bearings: Vec<BearingModel>,
    pub gears: Vec<GearModel>,
    pub meshes: Vec<MeshModel>,
    /// Static generalised force (driving and load torques), length dofs.len().
    pub static_force: Vec<f64>,
    /// Periodic external forces (unbalance, torque fluctuation).
    pub forces: Vec<PeriodicForce>,
    /// Shaft of the driver gear of the first mesh: speeds in the case refer to it.
    pub reference_shaft: usize,
    /// Number of mesh harmonics asked for.
    pub mesh_harmonics: usize,
}

/// The assembled global matrices (for modal analysis and time integration).
#[derive(Debug, Clone)]
pub struct GlobalMatrices {
    pub mass: Mat<f64>,
    /// Viscous damping of structure and meshes.
    pub damping: Mat<f64>,
    /// Gyroscopic matrix at the given reference spin speed (already multiplied by it).
    pub gyroscopic: Mat<f64>,
    pub hysteretic: Mat<f64>,
    /// Structural stiffness (without the meshes).
    pub stiffness: Mat<f64>,
    /// Mean mesh stiffness sum k_h w w^T.
    pub mesh_stiffness: Mat<f64>,
}

fn deg(x: f64) -> f64 {
    x * PI / 180.0
}

impl Model {
    /// Assemble the model of a validated case (see [`LoadedCase`]: only validation makes one).
    pub fn from_case(loaded: &LoadedCase) -> Result<Model, ModelError> {
        build(loaded.case(), |p| {
            let path = loaded.resolve(p);
            read_ste_table(&path)
        })
    }

    /// Total number of dof.
    pub fn dof_count(&self) -> usize {
        self.dofs.len()
    }

    /// Reference-shaft speed (rad/s) of a driver speed in rpm.
    pub fn reference_speed_rad_s(speed_rpm: f64) -> f64 {
        speed_rpm * 2.0 * PI / 60.0
    }

    /// Global matrices at reference spin speed `spin_rad_s`.
    pub fn global_matrices(&self, spin_rad_s: f64) -> GlobalMatrices {
        let n = self.dof_count();
        let mut g = GlobalMatrices {
            mass: Mat::zeros(n, n),
            damping: Mat::zeros(n, n),
            gyroscopic: Mat::zeros(n, n),
            hysteretic: Mat::zeros(n, n),
            stiffness: Mat::zeros(n, n),
            mesh_stiffness: Mat::zeros(n, n),
        };
        for s in &self.shafts {
            let o = s.dofs.start;
            let spin = s.speed_ratio * spin_rad_s;
            for i in 0..s.dofs.len() {
                for j in 0..s.dofs.len() {
                    g.mass[(o + i, o + j)] = s.block.mass[(i, j)];
                    g.damping[(o + i, o + j)] = s.block.damping[(i, j)];
                    g.gyroscopic[(o + i, o + j)] = spin * s.block.gyroscopic[(i, j)];
                    g.hysteretic[(o + i, o + j)] = s.block.hysteretic[(i, j)];
                    g.stiffness[(o + i, o + j)] = s.block.stiffness[(i, j)];
                }
            }
        }
        for m in &self.meshes {
            for &(i, ci) in &m.coupling {
                for &(j, cj) in &m.coupling {
                    g.mesh_stiffness[(i, j)] += m.stiffness_n_per_m * ci * cj;
                    g.damping[(i, j)] += m.damping_n_s_per_m * ci * cj;
                }
            }
        }
        g
    }
}

fn read_ste_table(path: &std::path::Path) -> Result<Vec<(String, Vec<f64>)>, String> {
    let text = crate::input::read_text(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| format!("{} is empty", path.display()))?
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for (row, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(format!(
                "{}: row {} has {} cells, the header has {}",
                path.display(),
                row + 2,
                cells.len(),
                header.len()
            ));
        }
        for (c, cell) in cells.iter().enumerate() {
            let v: f64 = cell.trim().parse().map_err(|_| {
                format!(
                    "{}: row {}, column {}: \"{}\" is not a number",
                    path.display(),
                    row + 2,
                    header[c],
                    cell.trim()
                )
            })?;
            columns[c].push(v);
        }
    }
    Ok(header.into_iter().zip(columns).collect())
}

/// Mean secant mesh stiffness (N/m) and loaded STE harmonics E_1..E_H (m) from the
/// load-distribution analysis of `input` at the static load `load_n` (one mesh cycle; see
/// [`crate::mesh::excitation::ldp_analysis`]).
pub fn ldp_excitation(
    input: &crate::ldp::LdpInput,
    load_n: f64,
    harmonics: usize,
) -> Result<(f64, Vec<Complex64>), String> {
    crate::mesh::excitation::ldp_analysis(input, load_n, harmonics)
        .map(|a| (a.mean_secant_stiffness_n_per_m, a.loaded_ste_m))
}

/// Assemble from a validated case. `read_table` reads an STE table file into named columns.
pub fn build(
    case: &Case,
    read_table: impl Fn(&std::path::Path) -> Result<Vec<(String, Vec<f64>)>, String>,
) -> Result<Model, ModelError> {
    let node_counts: Vec<usize> = case.shafts.iter().map(|s| s.node_count()).collect();
    let dofs = DofMap::new(&node_counts);
    let shaft_of = |name: &str, field: &str| {
        case.shaft_index(name)
            .ok_or_else(|| ModelError::input(field, format!("shaft \"{name}\" is not defined")))
    };

    // Elements per shaft.
    let mut blocks: Vec<ShaftBlock> = node_counts
        .iter()
        .map(|&n| ShaftBlock::zeros(DOF_PER_NODE * n))
        .collect();
    for (s, shaft) in case.shafts.iter().enumerate() {
        for (j, seg) in shaft.segments.iter().enumerate() {
            let mat = case
                .materials
                .iter()
                .find(|m| m.name == seg.material)
                .ok_or_else(|| {
                    ModelError::input(format!("shafts[{s}].segments[{j}].material"), "not defined")
                })?;
            let beam = TimoshenkoBeam::new(
                seg.length_m,
                seg.outer_diameter_m,
                seg.inner_diameter_m,
                mat.youngs_modulus_pa,
                mat.shear_modulus(),
                mat.density_kg_per_m3,
                seg.axial_load_n,
            )
            .map_err(|e| ModelError::input(format!("shafts[{s}].segments[{j}]"), e.to_string()))?;
            blocks[s].add(
                &SegmentElement {
                    first_node: j,
                    beam,
                    viscous_damping_s: mat.viscous_damping_s,
                    loss_factor: mat.loss_factor,
                }
                .contribution(),
            );
        }
    }
    let mut bearings = Vec::new();
    for (i, b) in case.bearings.iter().enumerate() {
        let s = shaft_of(&b.shaft, &format!("bearings[{i}].shaft"))?;
        let k = [
            [b.kxx_n_per_m, b.kxy_n_per_m],
            [b.kyx_n_per_m, b.kyy_n_per_m],
        ];
        let c = [
            [b.cxx_n_s_per_m, b.cxy_n_s_per_m],
            [b.cyx_n_s_per_m, b.cyy_n_s_per_m],
        ];
        blocks[s].add(
            &BearingElement {
                node: b.node,
                stiffness_n_per_m: k,
                damping_n_s_per_m: c,
                axial_n_per_m: b.kzz_n_per_m,
                tilt_n_m_per_rad: b.tilt_stiffness_n_m_per_rad,
                torsional_n_m_per_rad: b.torsional_stiffness_n_m_per_rad,
            }
            .contribution(),
        );
        bearings.push(BearingModel {
            name: b.name.clone(),
            shaft: s,
            node: b.node,
            dof_x: dofs.index(s, b.node, Dof::Ux),
            dof_y: dofs.index(s, b.node, Dof::Uy),
            stiffness_n_per_m: k,
            damping_n_s_per_m: c,
        });
    }
    for (i, d) in case.disks.iter().enumerate() {
        let s = shaft_of(&d.shaft, &format!("disks[{i}].shaft"))?;
        let disk = match (d.outer_diameter_m, d.thickness_m, d.density_kg_per_m3) {
            (Some(od), Some(t), Some(rho)) => {
                RigidDisk::from_geometry(od, d.inner_diameter_m.unwrap_or(0.0), t, rho)
            }
            _ => RigidDisk::from_properties(
                d.mass_kg.unwrap_or(0.0),
                d.polar_inertia_kg_m2.unwrap_or(0.0),
                d.diametral_inertia_kg_m2,
            ),
        }
        .map_err(|e| ModelError::input(format!("disks[{i}]"), e.to_string()))?;
        blocks[s].add(&DiskElement { node: d.node, disk }.contribution());
    }
    for (i, d) in case.inertias.iter().enumerate() {
        let s = shaft_of(&d.shaft, &format!("inertias[{i}].shaft"))?;
        let disk = RigidDisk::from_properties(
            d.mass_kg,
            d.polar_inertia_kg_m2,
            Some(d.diametral_inertia_kg_m2),
        )
        .map_err(|e| ModelError::input(format!("inertias[{i}]"), e.to_string()))?;
        blocks[s].add(&DiskElement { node: d.node, disk }.contribution());
    }
    let mut gears = Vec::new();
    for (i, g) in case.gears.iter().enumerate() {
        let s = shaft_of(&g.shaft, &format!("gears[{i}].shaft"))?;
        let disk = match (g.mass_kg, g.polar_inertia_kg_m2) {
            (Some(m), Some(ip)) => RigidDisk::from_properties(m, ip, g.diametral_inertia_kg_m2),
            _ => RigidDisk::from_geometry(
                g.pitch_diameter_m,
                g.bore_diameter_m,
                g.face_width_m,
                g.density_kg_per_m3.unwrap_or(0.0),
            ),
        }
        .map_err(|e| ModelError::input(format!("gears[{i}]"), e.to_string()))?;
        let base_radius_m = match (g.base_diameter_m, g.pressure_angle_deg) {
            (Some(db), _) => db / 2.0,
            (None, Some(a)) => g.pitch_diameter_m / 2.0 * deg(a).cos(),
            (None, None) => {
                return Err(ModelError::input(
                    format!("gears[{i}].pressure_angle_deg"),
                    "give pressure_angle_deg or base_diameter_m",
                ))
            }
        };
        gears.push(GearModel {
            name: g.name.clone(),
            shaft: s,
            node: g.node,
            teeth: g.teeth,
            base_radius_m,
            polar_inertia_kg_m2: disk.polar_inertia_kg_m2,
        });
        blocks[s].add(&GearBody { node: g.node, disk }.contribution());
    }

    // Shaft speeds from the meshes: breadth-first from the driver of the first mesh.
    let gear_idx = |name: &str, field: String| {
        case.gear_index(name)
            .ok_or_else(|| ModelError::input(field, format!("gear \"{name}\" is not defined")))
    };
    let reference_shaft = gears[gear_idx(&case.meshes[0].driver, "meshes[0].driver".into())?].shaft;
    let nshaft = case.shafts.len();
    let mut ratio: Vec<Option<(i8, Ratio)>> = vec![None; nshaft];
    ratio[reference_shaft] = Some((1, Ratio::new(1, 1)));
    let mut queue = VecDeque::from([reference_shaft]);
    while let Some(s) = queue.pop_front() {
        let (sign_s, r_s) = ratio[s].expect("queued shafts have a speed");
        for (mi, m) in case.meshes.iter().enumerate() {
            let gd = &gears[gear_idx(&m.driver, format!("meshes[{mi}].driver"))?];
            let gg = &gears[gear_idx(&m.driven, format!("meshes[{mi}].driven"))?];
            let flip: i8 = if m.internal { 1 } else { -1 };
            for (a, b) in [(gd, gg), (gg, gd)] {
                if a.shaft != s {
                    continue;
                }
                // Pitch-line speeds match: W_b z_b = W_a z_a.
                let r_b = r_s.times(Ratio::new(a.teeth as u64, b.teeth as u64));
                let sign_b = sign_s * flip;
                match ratio[b.shaft] {
                    None => {
                        ratio[b.shaft] = Some((sign_b, r_b));
                        queue.push_back(b.shaft);
                    }
                    Some((sg, rr)) if sg != sign_b || rr != r_b => {
                        return Err(ModelError::input(
                            format!("meshes[{mi}]"),
                            format!(
                                "the gear train is kinematically inconsistent: shaft \"{}\" would turn at two different speeds",
                                case.shafts[b.shaft].name
                            ),
                        ))
                    }
                    Some(_) => {}
                }
            }
        }
    }
    let mut shafts = Vec::with_capacity(nshaft);
    for (s, (shaft, block)) in case.shafts.iter().zip(blocks).enumerate() {
        let (sign, speed) = ratio[s].ok_or_else(|| {
            ModelError::input(
                format!("shafts[{s}]"),
                format!(
                    "shaft \"{}\" is not connected to the driver by gear meshes, so its speed is undefined",
                    shaft.name
                ),
            )
        })?;
        let mut node_z_m = vec![0.0];
        for seg in &shaft.segments {
            node_z_m.push(node_z_m.last().copied().unwrap_or(0.0) + seg.length_m);
        }
        shafts.push(ShaftModel {
            name: shaft.name.clone(),
            position_m: shaft.position_m,
            node_z_m,
            speed_ratio: sign as f64 * speed.value(),
            speed,
            dofs: dofs.shaft_range(s),
            block,
        });
    }

    // Meshes.
    let harmonics = case.analysis.harmonics;
    let mut meshes = Vec::new();
    for (mi, m) in case.meshes.iter().enumerate() {
        let gd = &gears[gear_idx(&m.driver, format!("meshes[{mi}].driver"))?];
        let gg = &gears[gear_idx(&m.driven, format!("meshes[{mi}].driven"))?];
        let (nx, ny) = (
            deg(m.line_of_action_deg).cos(),
            deg(m.line_of_action_deg).sin(),
        );
        let s = if m.internal { -1.0 } else { 1.0 };
        // A driver turning in -z touches on the other side of the line of centres: the
        // rotational terms change sign with its spin (sigma).
        let sigma = shafts[gd.shaft].speed_ratio.signum();
        let mut coupling = vec![
            (dofs.index(gd.shaft, gd.node, Dof::Ux), nx),
            (dofs.index(gd.shaft, gd.node, Dof::Uy), ny),
            (
                dofs.index(gd.shaft, gd.node, Dof::Rz),
                sigma * gd.base_radius_m,
            ),
            (dofs.index(gg.shaft, gg.node, Dof::Ux), -nx),
            (dofs.index(gg.shaft, gg.node, Dof::Uy), -ny),
            (
                dofs.index(gg.shaft, gg.node, Dof::Rz),
                sigma * s * gg.base_radius_m,
            ),
        ];
        coupling.retain(|&(_, c)| c.abs() > 1e-15);
        let (ip, ig) = (gd.polar_inertia_kg_m2, gg.polar_inertia_kg_m2);
        let (rp, rg) = (gd.base_radius_m, gg.base_radius_m);
        let equivalent_mass_kg = ip * ig / (rp * rp * ig + rg * rg * ip);
        let excitation = crate::mesh::excitation::resolve(m, mi, harmonics, &read_table)?;
        let k = excitation.mean_stiffness_n_per_m;
        let damping_n_s_per_m = 2.0 * m.damping_ratio * (k * equivalent_mass_kg).sqrt();
        let shaft_speed_d = shafts[gd.shaft].speed;
        let shaft_speed_g = shafts[gg.shaft].speed;
        let mut eccentricities = Vec::new();
        let cg_d = &case.gears[case.gear_index(&m.driver).unwrap_or(0)];
        let cg_g = &case.gears[case.gear_index(&m.driven).unwrap_or(0)];
        // eps sin(W t + phi) = Re(-i eps e^{i phi} e^{i W t}).
        for (cg, speed, sign) in [(cg_d, shaft_speed_d, 1.0), (cg_g, shaft_speed_g, -1.0)] {
            if cg.eccentricity_m > 0.0 {
                eccentricities.push(KinematicExcitation {
                    frequency: speed,
                    amplitude_m: Complex64::new(0.0, -sign * cg.eccentricity_m)
                        * Complex64::from_polar(1.0, deg(cg.eccentricity_phase_deg)),
                });
            }
        }
        meshes.push(MeshModel {
            name: m.name.clone(),
            driver: m.driver.clone(),
            driven: m.driven.clone(),
            coupling,
            stiffness_n_per_m: k,
            damping_n_s_per_m,
            damping_law: m.damping_law,
            half_backlash_m: m.backlash_m / 2.0,
            static_load_n: m.static_load_n,
            driver_base_radius_m: rp,
            driven_base_radius_m: rg,
            driver_teeth: gd.teeth,
            driven_teeth: gg.teeth,
            equivalent_mass_kg,
            mesh_frequency: shaft_speed_d.times(Ratio::new(gd.teeth as u64, 1)),
            ste_harmonics_m: excitation.ste_harmonics_m,
            stiffness_variation_n_per_m: excitation.stiffness_variation_n_per_m,
            eccentricities,
        });
    }

    // Static torques: each mesh puts W * (dp/drz) on its gears' shafts; the drive input and
    // output take them, every other shaft must balance by itself.
    let n = dofs.len();
    let mut shaft_torque = vec![0.0; nshaft];
    for m in &meshes {
        for &(i, c) in &m.coupling {
            let (s, _, d) = dofs.locate(i);
            if d == Dof::Rz {
                shaft_torque[s] += m.static_load_n * c;
            }
        }
    }
    let first = &case.meshes[0];
    let last = &case.meshes[case.meshes.len() - 1];
    let at_gear = |name: &str| {
        let g = &gears[case.gear_index(name).unwrap_or(0)];
        (g.shaft, g.node)
    };
    let input = match &case.drive.input {
        Some(l) => (shaft_of(&l.shaft, "drive.input.shaft")?, l.node),
        None => at_gear(&first.driver),
    };
    let output = match &case.drive.output {
        Some(l) => (shaft_of(&l.shaft, "drive.output.shaft")?, l.node),
        None => at_gear(&last.driven),
    };
    if input.0 == output.0 {
        return Err(ModelError::input(
            "drive.output",
            "the driving and load torques act on the same shaft",
        ));
    }
    let scale = shaft_torque.iter().fold(0.0f64, |a, t| a.max(t.abs()));
    let mut static_force = vec![0.0; n];
    for (s, &t) in shaft_torque.iter().enumerate() {
        if s == input.0 {
            static_force[dofs.index(s, input.1, Dof::Rz)] += t;
        } else if s == output.0 {
            static_force[dofs.index(s, output.1, Dof::Rz)] += t;
        } else if t.abs() > 1e-9 * scale {
            return Err(ModelError::input(
                "meshes",
                format!(
                    "the static loads of the meshes leave a net torque of {t:.6e} N m on shaft \"{}\", which has neither the drive input nor the output",
                    shafts[s].name
                ),
            ));
        }
    }

    // Periodic forces: unbalance (rotating with the shaft) and torque fluctuations.
    let mut forces = Vec::new();
    for (g, cg) in gears.iter().zip(&case.gears) {
        if cg.unbalance_kg_m > 0.0 {
            let sh = &shafts[g.shaft];
            let spin = sh.speed_ratio.signum();
            let u = cg.unbalance_kg_m * Complex64::from_polar(1.0, deg(cg.unbalance_phase_deg));
            // F = u W^2 (cos(Wt+phi), spin sin(Wt+phi)).
            forces.push(PeriodicForce {
                dof: dofs.index(g.shaft, g.node, Dof::Ux),
                frequency: sh.speed,
                amplitude: u,
                unbalance: true,
                shaft: g.shaft,
            });
            forces.push(PeriodicForce {
                dof: dofs.index(g.shaft, g.node, Dof::Uy),
                frequency: sh.speed,
                amplitude: u * Complex64::new(0.0, -spin),
                unbalance: true,
                shaft: g.shaft,
            });
        }
    }
    for (i, t) in case.torque_fluctuations.iter().enumerate() {
        let s = shaft_of(&t.shaft, &format!("torque_fluctuations[{i}].shaft"))?;
        let base = match t.reference {
            FrequencyReference::Shaft => shafts[s].speed,
            FrequencyReference::Mesh => meshes[0].mesh_frequency,
        };
        forces.push(PeriodicForce {
            dof: dofs.index(s, t.node, Dof::Rz),
            frequency: base.times(Ratio::new(t.order as u64, 1)),
            amplitude: Complex64::from_polar(t.amplitude_n_m, deg(t.phase_deg)),
            unbalance: false,
            shaft: s,
        });
    }

    Ok(Model {
        title: case.title.clone(),
        dofs,
        shafts,
        bearings,
        gears,
        meshes,
        static_force,
        forces,
        reference_shaft,
        mesh_harmonics: harmonics,
    })
}
