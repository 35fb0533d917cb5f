//! Assembled linear model of the geared rotor: case file -> typed elements -> shaft blocks.
//!
//! Equation of motion (thesis eq. 3.1, mesh linearised at its mean stiffness):
//!     M x'' + (C + Omega_ref G + C_mesh) x' + (K + i H + K_mesh) x = f_static + f(t) - W g(p)
//! Each shaft owns one contiguous dof block (see `dofs`); shafts couple only through the gear
//! meshes, so M, C, G, H and K are block diagonal per shaft and the meshes add rank-one terms
//! k_h w w^T and c_m w w^T. G is stored per shaft per unit spin of that shaft; the shaft spin
//! is its signed speed ratio times the reference (driver) speed.
//!
//! Assembly (`build`, from a validated [`LoadedCase`] only) runs in three steps: element
//! conversion (case -> element structs scattered into the shaft blocks, dof map), kinematics
//! (shaft speed ratios through the meshes; each mesh's coupling vector, equivalent mass and
//! damping asked of `mesh::kinematics`, its excitation of [`crate::mesh::excitation`])
//! and loads (static mesh torques, unbalance, torque fluctuations).

pub(crate) mod block;
pub(crate) mod dofs;
pub(crate) mod support;

use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;
use std::collections::VecDeque;
use std::f64::consts::PI;

use crate::case::{Case, FrequencyReference, LoadedCase};
use crate::elements::beam::TimoshenkoBeam;
use crate::elements::bearing::{BearingElement, RadialClearance};
use crate::elements::disk::RigidDisk;
use crate::elements::gear::{DiskElement, GearBody};
use crate::elements::segment::SegmentElement;
use crate::elements::{Contribution, Element};
use crate::error::ModelError;
use crate::mesh::{kinematics, MeshModel};
pub use crate::ratio::Ratio;
use crate::sparse::SparseMatrix;
pub use block::BlockMatrix;
pub use dofs::{Dof, DofMap, Motion, DOF_PER_NODE};

/// Matrices of one shaft block (size 6 * nodes), banded (see `model::block`): mass (kg, kg m^2),
/// viscous damping (N s/m), gyroscopic (per rad/s of spin), hysteretic and stiffness (N/m).
#[derive(Debug, Clone)]
pub struct ShaftBlock {
    pub mass: BlockMatrix,
    pub damping: BlockMatrix,
    /// Per unit spin speed (rad/s) of this shaft.
    pub gyroscopic: BlockMatrix,
    pub hysteretic: BlockMatrix,
    pub stiffness: BlockMatrix,
}

impl ShaftBlock {
    fn zeros(n: usize) -> Self {
        ShaftBlock {
            mass: BlockMatrix::zeros(n),
            damping: BlockMatrix::zeros(n),
            gyroscopic: BlockMatrix::zeros(n),
            hysteretic: BlockMatrix::zeros(n),
            stiffness: BlockMatrix::zeros(n),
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
                        self.mass.add(gi, gj, c.mass[(li, lj)]);
                        self.damping.add(gi, gj, c.damping[(li, lj)]);
                        self.gyroscopic.add(gi, gj, c.gyroscopic[(li, lj)]);
                        self.hysteretic.add(gi, gj, c.hysteretic[(li, lj)]);
                        self.stiffness.add(gi, gj, c.stiffness[(li, lj)]);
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
    /// Global indices of uz, rx and ry at the bearing node (axial force and tilting moments,
    /// reported when a helical mesh loads them).
    pub dof_z: usize,
    pub dof_rx: usize,
    pub dof_ry: usize,
    /// Axial stiffness kzz (N/m).
    pub axial_n_per_m: f64,
    /// Tilting stiffness about x and y (N m/rad).
    pub tilt_n_m_per_rad: f64,
    /// The radial clearance law (case `radial_clearance_m` > 0), a non-linear element on
    /// (ux, uy); `None`: the linear bearing.
    pub clearance: Option<RadialClearance>,
}

/// A gear of the assembled model.
#[derive(Debug, Clone, Serialize)]
pub struct GearModel {
    pub name: String,
    pub shaft: usize,
    pub node: usize,
    pub teeth: u32,
    /// Base radius r_b (m), transverse.
    pub base_radius_m: f64,
    /// Pitch (reference) radius r (m).
    pub pitch_radius_m: f64,
    /// Base helix angle beta_b (rad); 0 for a spur gear.
    pub base_helix_angle_rad: f64,
    /// Hand of a helical gear's teeth; None for a spur gear.
    pub hand: Option<crate::case::Hand>,
    pub polar_inertia_kg_m2: f64,
}

/// A response probe of the assembled model: the dof of one node whose displacements the
/// analyses report (case `[[probes]]`).
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ProbeModel {
    pub name: String,
    pub shaft: usize,
    pub node: usize,
    /// The directions asked for, each with its global dof index (case order).
    pub dofs: Vec<(Dof, usize)>,
}

impl ProbeModel {
    /// Column-name stem of direction `dof` of this probe, with its unit: `<name>_ux_m`.
    pub fn column(&self, dof: Dof) -> String {
        format!("{}_{}", self.name, dof.label())
    }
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
    /// Response probes (case order).
    pub probes: Vec<ProbeModel>,
    /// Shaft of the driver gear of the first mesh (shaft 0 without meshes): speeds in the
    /// case refer to it.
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

/// The global matrices in sparse form, for models too large for dense n x n matrices (the
/// modal analysis beyond its dense limit). Same contents as [`GlobalMatrices`], except that
/// the gyroscopic matrix is per unit reference spin (rad/s): each shaft's block times its
/// signed speed ratio.
#[derive(Debug, Clone)]
pub struct SparseGlobalMatrices {
    /// Mass (kg, kg m^2).
    pub mass: SparseMatrix,
    /// Viscous damping of structure and meshes (N s/m).
    pub damping: SparseMatrix,
    /// Gyroscopic matrix per rad/s of the reference shaft's spin.
    pub gyroscopic_per_rad_s: SparseMatrix,
    /// Hysteretic matrix (N/m).
    pub hysteretic: SparseMatrix,
    /// Structural stiffness without the meshes (N/m).
    pub stiffness: SparseMatrix,
    /// Mean mesh stiffness sum k_h w w^T (N/m).
    pub mesh_stiffness: SparseMatrix,
}

fn deg(x: f64) -> f64 {
    x * PI / 180.0
}

impl Model {
    /// Whether a mesh is helical (couples axial and tilting dof): the outputs then carry the
    /// bearings' axial forces and tilting moments.
    pub fn has_helical_mesh(&self) -> bool {
        self.meshes.iter().any(|m| m.base_helix_angle_rad != 0.0)
    }

    /// Assemble the model of a validated case (see [`LoadedCase`]: only validation makes one,
    /// so an edited or built case is checked again before it gets here).
    ///
    /// # Examples
    ///
    /// ```
    /// use gearsim::{case, Model};
    /// let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
    /// let model = Model::from_case(&loaded).unwrap();
    /// // Two shafts of 7 nodes, 6 dof per node.
    /// assert_eq!(model.dof_count(), 2 * 7 * 6);
    /// assert_eq!(model.meshes[0].name, "test_pair");
    /// ```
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

    /// The bearings in radial clearance, in bearing order, with their index in `bearings` and
    /// their law: the one order of the clearance coordinates (ux, uy of each, after the mesh
    /// coordinates) that the condensation, the reduced model and the time domain share.
    pub fn clearance_bearings(
        &self,
    ) -> impl Iterator<Item = (usize, &BearingModel, RadialClearance)> + '_ {
        self.bearings
            .iter()
            .enumerate()
            .filter_map(|(i, b)| b.clearance.map(|law| (i, b, law)))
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
            let b = &s.block;
            for (dense, block, factor) in [
                (&mut g.mass, &b.mass, 1.0),
                (&mut g.damping, &b.damping, 1.0),
                (&mut g.gyroscopic, &b.gyroscopic, spin),
                (&mut g.hysteretic, &b.hysteretic, 1.0),
                (&mut g.stiffness, &b.stiffness, 1.0),
            ] {
                for (i, j, v) in block.entries() {
                    dense[(o + i, o + j)] = factor * v;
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

impl Model {
    /// The global matrices in sparse form (see [`SparseGlobalMatrices`]), assembled from the
    /// banded shaft blocks and the mesh couplings without any dense n x n matrix.
    pub fn sparse_matrices(&self) -> Result<SparseGlobalMatrices, ModelError> {
        let n = self.dof_count();
        let blocks = |pick: fn(&ShaftBlock) -> &BlockMatrix, spin: bool| {
            let mut t = Vec::new();
            for s in &self.shafts {
                let o = s.dofs.start;
                let f = if spin { s.speed_ratio } else { 1.0 };
                t.extend(
                    pick(&s.block)
                        .entries()
                        .map(|(i, j, v)| (o + i, o + j, f * v)),
                );
            }
            t
        };
        let mesh = |damping: bool| {
            let mut t = Vec::new();
            for m in &self.meshes {
                let k = if damping {
                    m.damping_n_s_per_m
                } else {
                    m.stiffness_n_per_m
                };
                for &(i, ci) in &m.coupling {
                    for &(j, cj) in &m.coupling {
                        t.push((i, j, k * ci * cj));
                    }
                }
            }
            t
        };
        let build = |t| SparseMatrix::from_triplets(n, n, t);
        let mut damping = blocks(|b| &b.damping, false);
        damping.extend(mesh(true));
        Ok(SparseGlobalMatrices {
            mass: build(blocks(|b| &b.mass, false))?,
            damping: build(damping)?,
            gyroscopic_per_rad_s: build(blocks(|b| &b.gyroscopic, true))?,
            hysteretic: build(blocks(|b| &b.hysteretic, false))?,
            stiffness: build(blocks(|b| &b.stiffness, false))?,
            mesh_stiffness: build(mesh(false))?,
        })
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

/// Assemble from a validated case, in three steps: the elements ([`convert_elements`]), the
/// kinematics of the gear train ([`shaft_models`], [`mesh_models`]) and the loads
/// ([`static_force`], [`periodic_forces`]). `read_table` reads an STE table file into named
/// columns.
fn build(
    case: &Case,
    read_table: impl Fn(&std::path::Path) -> Result<Vec<(String, Vec<f64>)>, String>,
) -> Result<Model, ModelError> {
    let Elements {
        dofs,
        blocks,
        bearings,
        gears,
    } = convert_elements(case)?;
    let (reference_shaft, shafts) = shaft_models(case, &dofs, &gears, blocks)?;
    let meshes = mesh_models(case, &dofs, &gears, &shafts, &read_table)?;
    let mut static_force = static_force(case, &dofs, &gears, &shafts, &meshes)?;
    // Bearing preloads: constant forces on the journals (added only where given, so that a
    // case without them keeps its static force bit for bit).
    for (b, cb) in bearings.iter().zip(&case.bearings) {
        for (dof, f) in [b.dof_x, b.dof_y].into_iter().zip(cb.preload_n) {
            if f != 0.0 {
                static_force[dof] += f;
            }
        }
    }
    if meshes.is_empty() {
        if let Some(i) = bearings.iter().position(|b| b.clearance.is_some()) {
            return Err(ModelError::input(
                format!("bearings[{i}].radial_clearance_m"),
                "a bearing clearance needs at least one gear mesh in the case: the sweep of a plain rotor is linear (give radial_clearance_m = 0, or add the meshes)",
            ));
        }
    }
    let forces = periodic_forces(case, &dofs, &gears, &shafts, &meshes)?;
    let probes = case
        .probes
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = shaft_of(case, &p.shaft, &format!("probes[{i}].shaft"))?;
            let dofs = p
                .directions
                .iter()
                .map(|d| {
                    let k = crate::case::PROBE_DIRECTIONS
                        .iter()
                        .position(|x| x == d)
                        .ok_or_else(|| {
                            ModelError::input(
                                format!("probes[{i}].directions"),
                                format!("unknown direction \"{d}\""),
                            )
                        })?;
                    let dof = Dof::ALL[k];
                    Ok((dof, dofs.index(s, p.node, dof)))
                })
                .collect::<Result<Vec<_>, ModelError>>()?;
            Ok(ProbeModel {
                name: p.name.clone(),
                shaft: s,
                node: p.node,
                dofs,
            })
        })
        .collect::<Result<Vec<_>, ModelError>>()?;
    Ok(Model {
        title: case.title.clone(),
        dofs,
        shafts,
        bearings,
        gears,
        meshes,
        static_force,
        forces,
        probes,
        reference_shaft,
        mesh_harmonics: case.analysis.harmonics,
    })
}

/// The case's elements converted to element structs and scattered into one block per shaft.
struct Elements {
    /// The dof map of every shaft's nodes.
    dofs: DofMap,
    /// Matrices per shaft, in case order (segments, bearings, disks, inertias, gear bodies).
    blocks: Vec<ShaftBlock>,
    bearings: Vec<BearingModel>,
    gears: Vec<GearModel>,
}

/// The index of the shaft named `name`; the error names `field`.
fn shaft_of(case: &Case, name: &str, field: &str) -> Result<usize, ModelError> {
    case.shaft_index(name)
        .ok_or_else(|| ModelError::input(field, format!("shaft \"{name}\" is not defined")))
}

/// The index of the gear named `name`; the error names `field`.
fn gear_of(case: &Case, name: &str, field: String) -> Result<usize, ModelError> {
    case.gear_index(name)
        .ok_or_else(|| ModelError::input(field, format!("gear \"{name}\" is not defined")))
}

/// Element conversion: the dof map, and the case's shaft segments (Timoshenko beams),
/// bearings, disks, inertias and gear bodies as element structs scattered into their shaft's
/// block; the bearings and gears kept for the later steps (force recovery, meshes).
fn convert_elements(case: &Case) -> Result<Elements, ModelError> {
    let node_counts: Vec<usize> = case.shafts.iter().map(|s| s.node_count()).collect();
    let dofs = DofMap::new(&node_counts);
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
        let s = shaft_of(case, &b.shaft, &format!("bearings[{i}].shaft"))?;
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
            dof_z: dofs.index(s, b.node, Dof::Uz),
            dof_rx: dofs.index(s, b.node, Dof::Rx),
            dof_ry: dofs.index(s, b.node, Dof::Ry),
            axial_n_per_m: b.kzz_n_per_m,
            tilt_n_m_per_rad: b.tilt_stiffness_n_m_per_rad,
            clearance: b.has_clearance().then_some(RadialClearance {
                stiffness_n_per_m: b.kxx_n_per_m,
                clearance_m: b.radial_clearance_m,
            }),
        });
    }
    for (i, d) in case.disks.iter().enumerate() {
        let s = shaft_of(case, &d.shaft, &format!("disks[{i}].shaft"))?;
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
        let s = shaft_of(case, &d.shaft, &format!("inertias[{i}].shaft"))?;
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
        let s = shaft_of(case, &g.shaft, &format!("gears[{i}].shaft"))?;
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
        // Transverse: a helical gear's pressure angle is the normal one (Gear::base_radius_m).
        let base_radius_m = g.base_radius_m().ok_or_else(|| {
            ModelError::input(
                format!("gears[{i}].pressure_angle_deg"),
                "give pressure_angle_deg or base_diameter_m",
            )
        })?;
        gears.push(GearModel {
            name: g.name.clone(),
            shaft: s,
            node: g.node,
            teeth: g.teeth,
            base_radius_m,
            pitch_radius_m: g.pitch_diameter_m / 2.0,
            base_helix_angle_rad: g.base_helix_angle_rad(),
            hand: g.hand.filter(|_| g.is_helical()),
            polar_inertia_kg_m2: disk.polar_inertia_kg_m2,
        });
        blocks[s].add(&GearBody { node: g.node, disk }.contribution());
    }
    Ok(Elements {
        dofs,
        blocks,
        bearings,
        gears,
    })
}

/// Kinematics of the gear train: the signed speed ratio of every shaft, found breadth-first
/// from the driver of the first mesh (the reference shaft, ratio +1) through the meshes
/// (pitch-line speeds match: W_b z_b = W_a z_a; an external mesh reverses the spin). Returns
/// the reference shaft and the shaft models, each owning its block. A shaft reached at two
/// speeds, or not reached at all, is an error. Without meshes (a plain rotor) every shaft
/// turns at the analysis speed (ratio +1) and shaft 0 is the reference.
fn shaft_models(
    case: &Case,
    dofs: &DofMap,
    gears: &[GearModel],
    blocks: Vec<ShaftBlock>,
) -> Result<(usize, Vec<ShaftModel>), ModelError> {
    let nshaft = case.shafts.len();
    let mut ratio: Vec<Option<(i8, Ratio)>> = vec![None; nshaft];
    let reference_shaft = match case.meshes.first() {
        Some(first) => gears[gear_of(case, &first.driver, "meshes[0].driver".into())?].shaft,
        None => {
            ratio.fill(Some((1, Ratio::new(1, 1))));
            0
        }
    };
    ratio[reference_shaft] = Some((1, Ratio::new(1, 1)));
    let mut queue = VecDeque::from([reference_shaft]);
    while let Some(s) = queue.pop_front() {
        let (sign_s, r_s) = ratio[s].expect("queued shafts have a speed");
        for (mi, m) in case.meshes.iter().enumerate() {
            let gd = &gears[gear_of(case, &m.driver, format!("meshes[{mi}].driver"))?];
            let gg = &gears[gear_of(case, &m.driven, format!("meshes[{mi}].driven"))?];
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
    Ok((reference_shaft, shafts))
}

/// Kinematics of the meshes: each case mesh's gears handed to [`crate::mesh::kinematics`]
/// (coupling vector, equivalent mass, damping, mesh frequency, eccentricities) and its
/// excitation to [`crate::mesh::excitation::resolve`] (mean stiffness, STE, stiffness
/// variation).
fn mesh_models(
    case: &Case,
    dofs: &DofMap,
    gears: &[GearModel],
    shafts: &[ShaftModel],
    read_table: &impl Fn(&std::path::Path) -> Result<Vec<(String, Vec<f64>)>, String>,
) -> Result<Vec<MeshModel>, ModelError> {
    let harmonics = case.analysis.harmonics;
    let spin: Vec<f64> = shafts.iter().map(|s| s.speed_ratio.signum()).collect();
    let phases = crate::mesh::phasing::resolve(case, &spin)?;
    let mut meshes = Vec::new();
    for (mi, m) in case.meshes.iter().enumerate() {
        let MeshPair {
            driver_gear: gd,
            driver,
            driven,
            geometry,
        } = mesh_pair(case, mi, dofs, gears, shafts)?;
        // The load distribution runs here only for ste.kind = "ldp" (its supports resolved
        // from the element matrices above, never from this model).
        let ldp = match m.ste {
            crate::case::SteSource::Ldp => {
                ldp_with_supports(case, mi, &geometry, &driver, &driven, shafts, dofs)?
            }
            _ => None,
        };
        let equivalent_mass_kg = kinematics::equivalent_mass_kg(&driver, &driven);
        let excitation =
            crate::mesh::excitation::resolve(m, ldp.as_ref(), mi, harmonics, read_table)?;
        let k = excitation.mean_stiffness_n_per_m;
        // The one place where the phasing enters: HB and time integration both read these.
        let (mesh_phase, mesh_phase_source) = phases[mi];
        // The phase is in mesh cycles; harmonic h of a hunting-cycle record is h / N of the
        // mesh frequency, so its delay is mesh_phase / N record cycles.
        let record_mesh_cycles = excitation.record_mesh_cycles;
        let delay = |x: &[Complex64]| {
            crate::mesh::phasing::delay(x, mesh_phase / record_mesh_cycles as f64)
        };
        meshes.push(MeshModel {
            name: m.name.clone(),
            driver: m.driver.clone(),
            driven: m.driven.clone(),
            coupling: kinematics::coupling(&geometry, &driver, &driven),
            stiffness_n_per_m: k,
            damping_n_s_per_m: kinematics::damping_n_s_per_m(
                m.damping_ratio,
                k,
                equivalent_mass_kg,
            ),
            damping_law: m.damping_law,
            half_backlash_m: m.backlash_m / 2.0,
            static_load_n: m.static_load_n,
            driver_base_radius_m: driver.base_radius_m,
            driven_base_radius_m: driven.base_radius_m,
            driver_teeth: driver.teeth,
            driven_teeth: driven.teeth,
            base_helix_angle_rad: gears[gd].base_helix_angle_rad,
            equivalent_mass_kg,
            mesh_frequency: kinematics::mesh_frequency(&driver),
            mesh_phase,
            mesh_phase_source,
            record_mesh_cycles,
            ste_harmonics_m: delay(&excitation.ste_harmonics_m),
            stiffness_variation_n_per_m: delay(&excitation.stiffness_variation_n_per_m),
            eccentricities: kinematics::eccentricity_excitations(&driver, &driven),
        });
    }
    Ok(meshes)
}

/// The two gears of case mesh `index` as the kinematics needs them.
struct MeshPair {
    /// Index of the driver gear.
    driver_gear: usize,
    driver: kinematics::MeshGear,
    driven: kinematics::MeshGear,
    geometry: kinematics::MeshGeometry,
}

/// The gears and the geometry of case mesh `index` (dof indices, radii, inertias, spin).
fn mesh_pair(
    case: &Case,
    index: usize,
    dofs: &DofMap,
    gears: &[GearModel],
    shafts: &[ShaftModel],
) -> Result<MeshPair, ModelError> {
    let m = &case.meshes[index];
    let mesh_gear = |gi: usize| {
        let (g, cg) = (&gears[gi], &case.gears[gi]);
        kinematics::MeshGear {
            dof_ux: dofs.index(g.shaft, g.node, Dof::Ux),
            dof_uy: dofs.index(g.shaft, g.node, Dof::Uy),
            dof_uz: dofs.index(g.shaft, g.node, Dof::Uz),
            dof_rx: dofs.index(g.shaft, g.node, Dof::Rx),
            dof_ry: dofs.index(g.shaft, g.node, Dof::Ry),
            dof_rz: dofs.index(g.shaft, g.node, Dof::Rz),
            base_radius_m: g.base_radius_m,
            pitch_radius_m: g.pitch_radius_m,
            polar_inertia_kg_m2: g.polar_inertia_kg_m2,
            teeth: g.teeth,
            shaft_speed: shafts[g.shaft].speed,
            eccentricity_m: cg.eccentricity_m,
            eccentricity_phase_deg: cg.eccentricity_phase_deg,
        }
    };
    let gd = gear_of(case, &m.driver, format!("meshes[{index}].driver"))?;
    let gg = gear_of(case, &m.driven, format!("meshes[{index}].driven"))?;
    let geometry = kinematics::MeshGeometry {
        line_of_action_deg: m.line_of_action_deg,
        internal: m.internal,
        driver_spin_sign: shafts[gears[gd].shaft].speed_ratio.signum(),
        // Validation made the pair's helices match; the driver's base helix angle is the
        // mesh's.
        helix: gears[gd].hand.map(|driver_hand| kinematics::Helix {
            base_helix_angle_rad: gears[gd].base_helix_angle_rad,
            driver_hand,
        }),
    };
    Ok(MeshPair {
        driver_gear: gd,
        driver: mesh_gear(gd),
        driven: mesh_gear(gg),
        geometry,
    })
}

/// The load-distribution input of case mesh `mesh` (None: it has no `[meshes.ldp]` table),
/// with `system_deflection.kind = "fe"` replaced by the support compliance S of the shafts and
/// bearings ([`support`]: structure without the meshes, so nothing here needs an excitation).
fn ldp_with_supports(
    case: &Case,
    index: usize,
    geometry: &kinematics::MeshGeometry,
    driver: &kinematics::MeshGear,
    driven: &kinematics::MeshGear,
    shafts: &[ShaftModel],
    dofs: &DofMap,
) -> Result<Option<crate::ldp::LdpInput>, ModelError> {
    let mesh = &case.meshes[index];
    let Some(input) = &mesh.ldp else {
        return Ok(None);
    };
    let mut input = input.clone();
    // The analysis's face coordinate runs so that a right-hand pinion's z = -b/2 end (a
    // left-hand one's +b/2 end) enters the mesh first (docs/ldp.md, "Inclined contact
    // lines"). On the case's shafts a driver tooth line advances h sigma tan(beta) along the
    // line of action per unit of +z (docs/helical.md), and the end furthest along it enters
    // first: the analysis's convention is that of a driver turning in -z (sigma = -1), for
    // either hand. For a driver turning in +z the case hands the analysis the mirror image of
    // the pair (both hands swapped): the same contact, with the analysis's z along the shafts'
    // +z for the supports, the bodies' wind-up, the lead modifications and the misalignment.
    if geometry.helix.is_some() && geometry.driver_spin_sign > 0.0 {
        for member in [&mut input.pinion, &mut input.gear] {
            member.hand = member.hand.map(crate::ldp::Hand::opposite);
        }
    }
    if matches!(input.system_deflection, crate::ldp::SystemDeflection::Fe) {
        // The whole system's deflection includes the gear bodies' wind-up across the face,
        // with the torque entering from the side of the shaft that carries it; a member's
        // own `body_torsion` wins.
        for (member, gear) in [
            (&mut input.pinion, &mesh.driver),
            (&mut input.gear, &mesh.driven),
        ] {
            // A ring's wind-up is not modelled (ldp::system).
            if member.body_torsion.is_none() && !member.internal {
                member.body_torsion =
                    torque_entry_side(case, gear).map(|torque_enters_at| crate::ldp::BodyTorsion {
                        torque_enters_at,
                        diameter_m: None,
                    });
            }
        }
        let w0 = kinematics::coupling(geometry, driver, driven);
        let w1 = kinematics::face_tilt_coupling(geometry, driver, driven);
        let s = support::support_compliance(shafts, dofs, &w0, &w1, &support::Torsion::Dropped)
            .map_err(|e| ModelError::input(format!("meshes[{index}].ldp.system_deflection"), e))?;
        input.system_deflection = crate::ldp::SystemDeflection::Compliance(s);
    }
    Ok(Some(input))
}

/// The face end of gear `gear`'s body through which its shaft carries the torque in or out:
/// every other torque on the shaft (the drive's input or output, the other gears on it) acts
/// at nodes on one side of the gear's node (lower node = the -z face). None when the torques
/// act at the gear's own node, on both sides, or nowhere (an idler's torque passes from mesh
/// to mesh through the body's teeth, not along the face).
fn torque_entry_side(case: &Case, gear: &str) -> Option<crate::ldp::FaceEnd> {
    let g = &case.gears[case.gear_index(gear)?];
    let drive = [&case.drive.input, &case.drive.output];
    let drive_nodes = drive
        .into_iter()
        .flatten()
        .filter(|l| l.shaft == g.shaft)
        .map(|l| l.node);
    let meshed = |name: &str| {
        case.meshes
            .iter()
            .any(|m| m.driver == name || m.driven == name)
    };
    let gear_nodes = case
        .gears
        .iter()
        .filter(|o| o.name != g.name && o.shaft == g.shaft && meshed(&o.name))
        .map(|o| o.node);
    let (mut below, mut above) = (false, false);
    for node in drive_nodes.chain(gear_nodes) {
        below |= node < g.node;
        above |= node > g.node;
    }
    match (below, above) {
        (true, false) => Some(crate::ldp::FaceEnd::Minus),
        (false, true) => Some(crate::ldp::FaceEnd::Plus),
        _ => None,
    }
}

/// The load-distribution input of mesh `mesh` (index in the case) of a validated case, as the
/// case runs it: the mesh's `[meshes.ldp]` table with `system_deflection.kind = "fe"` replaced
/// by `kind = "compliance"` and the support compliance S computed from the case's
/// finite-element model of the shafts, bearings and housing (without the meshes; docs/ldp.md,
/// "System deflection from the FE model"). Every other kind is returned as given. Model
/// building (`ste.kind = "ldp"`), `gearsim ste`, `gearsim report` and the studies all call
/// this, so they analyse the same input.
///
/// Errors: the mesh has no `[meshes.ldp]` table, or (for `"fe"`) a shaft of the mesh is left
/// free by its supports (field `meshes[i].ldp.system_deflection`).
///
/// # Examples
///
/// ```
/// use gearsim::{case, model};
/// let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
/// let input = model::resolved_ldp_input(&loaded, 0).unwrap();
/// assert!(input.system_deflection.is_rigid());
/// ```
pub fn resolved_ldp_input(
    loaded: &LoadedCase,
    mesh: usize,
) -> Result<crate::ldp::LdpInput, ModelError> {
    let case = loaded.case();
    let field = format!("meshes[{mesh}].ldp");
    let m = case.meshes.get(mesh).ok_or_else(|| {
        ModelError::input(
            format!("meshes[{mesh}]"),
            format!("the case has {} mesh(es)", case.meshes.len()),
        )
    })?;
    if m.ldp.is_none() {
        return Err(ModelError::input(
            field,
            format!(
                "mesh \"{}\" has no [meshes.ldp] table (gear geometry for the load-distribution analysis)",
                m.name
            ),
        ));
    }
    let Elements {
        dofs,
        blocks,
        gears,
        ..
    } = convert_elements(case)?;
    let (_, shafts) = shaft_models(case, &dofs, &gears, blocks)?;
    let pair = mesh_pair(case, mesh, &dofs, &gears, &shafts)?;
    ldp_with_supports(
        case,
        mesh,
        &pair.geometry,
        &pair.driver,
        &pair.driven,
        &shafts,
        &dofs,
    )?
    .ok_or_else(|| ModelError::input(format!("meshes[{mesh}].ldp"), "no table"))
}

/// Static loads: each mesh puts W * (dp/drz) on its gears' shafts (N m); the drive input
/// (default: the first mesh's driver gear) and output (default: the last mesh's driven gear)
/// take them, every other shaft must balance by itself. Returns the static generalised
/// force, length `dofs.len()`.
fn static_force(
    case: &Case,
    dofs: &DofMap,
    gears: &[GearModel],
    shafts: &[ShaftModel],
    meshes: &[MeshModel],
) -> Result<Vec<f64>, ModelError> {
    let n = dofs.len();
    let mut shaft_torque = vec![0.0; case.shafts.len()];
    for m in meshes {
        for &(i, c) in &m.coupling {
            let (s, _, d) = dofs.locate(i);
            if d == Dof::Rz {
                shaft_torque[s] += m.static_load_n * c;
            }
        }
    }
    // A plain rotor carries no static mesh torque: nothing to drive or load.
    let (Some(first), Some(last)) = (case.meshes.first(), case.meshes.last()) else {
        return Ok(vec![0.0; n]);
    };
    let at_gear = |name: &str| {
        let g = &gears[case.gear_index(name).unwrap_or(0)];
        (g.shaft, g.node)
    };
    let input = match &case.drive.input {
        Some(l) => (shaft_of(case, &l.shaft, "drive.input.shaft")?, l.node),
        None => at_gear(&first.driver),
    };
    let output = match &case.drive.output {
        Some(l) => (shaft_of(case, &l.shaft, "drive.output.shaft")?, l.node),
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
    Ok(static_force)
}

/// Periodic loads: the gears' and disks' mass unbalances (rotating with their shaft,
/// amplitude in kg m, squared shaft speed applied by the solver) and the torque fluctuations
/// (at an order of their shaft's speed or of the first mesh's frequency).
fn periodic_forces(
    case: &Case,
    dofs: &DofMap,
    gears: &[GearModel],
    shafts: &[ShaftModel],
    meshes: &[MeshModel],
) -> Result<Vec<PeriodicForce>, ModelError> {
    let mut forces = Vec::new();
    // (shaft, node, unbalance kg m, phase deg): the gears', then the disks'.
    let mut unbalances: Vec<(usize, usize, f64, f64)> = gears
        .iter()
        .zip(&case.gears)
        .map(|(g, cg)| (g.shaft, g.node, cg.unbalance_kg_m, cg.unbalance_phase_deg))
        .collect();
    for (i, d) in case.disks.iter().enumerate() {
        let s = shaft_of(case, &d.shaft, &format!("disks[{i}].shaft"))?;
        unbalances.push((s, d.node, d.unbalance_kg_m, d.unbalance_phase_deg));
    }
    for (shaft, node, unbalance, phase_deg) in unbalances {
        if unbalance > 0.0 {
            let sh = &shafts[shaft];
            let spin = sh.speed_ratio.signum();
            let u = unbalance * Complex64::from_polar(1.0, deg(phase_deg));
            // F = u W^2 (cos(Wt+phi), spin sin(Wt+phi)).
            forces.push(PeriodicForce {
                dof: dofs.index(shaft, node, Dof::Ux),
                frequency: sh.speed,
                amplitude: u,
                unbalance: true,
                shaft,
            });
            forces.push(PeriodicForce {
                dof: dofs.index(shaft, node, Dof::Uy),
                frequency: sh.speed,
                amplitude: u * Complex64::new(0.0, -spin),
                unbalance: true,
                shaft,
            });
        }
    }
    for (i, t) in case.torque_fluctuations.iter().enumerate() {
        let s = shaft_of(case, &t.shaft, &format!("torque_fluctuations[{i}].shaft"))?;
        let base = match (t.reference, meshes.first()) {
            (FrequencyReference::Shaft, _) => shafts[s].speed,
            (FrequencyReference::Mesh, Some(first)) => first.mesh_frequency,
            (FrequencyReference::Mesh, None) => {
                return Err(ModelError::input(
                    format!("torque_fluctuations[{i}].reference"),
                    "\"mesh\" needs a gear mesh, and the case has none",
                ))
            }
        };
        forces.push(PeriodicForce {
            dof: dofs.index(s, t.node, Dof::Rz),
            frequency: base.times(Ratio::new(t.order as u64, 1)),
            amplitude: Complex64::from_polar(t.amplitude_n_m, deg(t.phase_deg)),
            unbalance: false,
            shaft: s,
        });
    }
    Ok(forces)
}
