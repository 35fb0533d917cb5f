//! Modal analysis of the linear model (mesh at its mean stiffness).
//!
//! Undamped modes: K phi = w^2 M phi with K = structure + sum k_h w w^T, solved once as a
//! dense symmetric generalised eigenproblem (models here have at most a few hundred dof).
//! Rigid-body modes (a torsionally free drive train, an axially free shaft ...) are found
//! exactly, not as tiny frequencies: each shaft's six rigid motions span a candidate space,
//! and the candidate modes whose frequency squared is below 1e-10 of the model's stiffness
//! scale (largest diagonal stiffness / largest diagonal mass) are rigid. That threshold is many
//! orders above round-off; it treats a ground spring that would give a mode below 1e-5 of the
//! scale frequency as absent (see docs/modal.md).
//! Modal damping ratios are the diagonal estimate zeta_i = phi_i^T C phi_i / (2 w_i) +
//! phi_i^T H phi_i / (2 w_i^2) (hysteretic eta ~ 2 zeta). The Campbell diagram solves the
//! damped, gyroscopic state-space problem at each speed (viscous damping; H omitted there
//! because a hysteretic term has no time-domain state-space form).

use faer::{c64, Mat};
use serde::Serialize;

use crate::error::ModelError;
use crate::linalg::{complex_eigen, symmetric_generalized_eigen, RealLu};
use crate::model::{Dof, GlobalMatrices, Model, Motion, DOF_PER_NODE};

/// Relative threshold of the rigid-mode test (see the module doc).
const RIGID_TOLERANCE: f64 = 1e-10;

/// A rigid-body mode of the model.
#[derive(Debug, Clone, Serialize)]
pub struct RigidMode {
    /// What moves: e.g. "torsion of the drive train (shafts a, b)".
    pub description: String,
    /// Mass-normalised shape.
    #[serde(skip)]
    pub shape: Vec<f64>,
}

/// Strain-energy shares of a mode (sum to 1).
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct EnergyShares {
    pub torsion: f64,
    pub lateral: f64,
    pub axial: f64,
    pub mesh: f64,
}

impl EnergyShares {
    /// The dominant kind, as a word.
    pub fn character(&self) -> &'static str {
        let v = [
            (self.torsion, "torsional"),
            (self.lateral, "lateral"),
            (self.axial, "axial"),
            (self.mesh, "mesh"),
        ];
        // A mode whose energy sits mostly in the mesh spring is the gear-pair torsional mode.
        let (share, name) = v
            .iter()
            .copied()
            .fold((0.0, "mixed"), |a, b| if b.0 > a.0 { b } else { a });
        if share < 0.5 {
            "coupled"
        } else if name == "mesh" {
            "mesh (gear-pair torsional)"
        } else {
            name
        }
    }
}

/// An elastic mode.
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// 1-based index among the elastic modes.
    pub number: usize,
    /// Natural frequency (Hz).
    pub frequency_hz: f64,
    /// Modal damping ratio estimate (-).
    pub damping_ratio: f64,
    /// Strain-energy shares.
    pub energy: EnergyShares,
    /// Mass-normalised shape, one value per dof.
    #[serde(skip)]
    pub shape: Vec<f64>,
}

/// One line of the interference table.
#[derive(Debug, Clone, Serialize)]
pub struct Interference {
    pub mode: usize,
    pub frequency_hz: f64,
    /// Mesh name.
    pub mesh: String,
    /// Harmonic of the mesh frequency.
    pub harmonic: usize,
    /// Driver (reference shaft) speed at which h * mesh frequency = natural frequency (rpm).
    pub speed_rpm: f64,
}

/// Whirl direction of a damped mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Whirl {
    Forward,
    Backward,
    /// Lateral motion is planar or mixed.
    Mixed,
    /// No lateral motion (torsional or axial mode).
    None,
}

/// Damped modes over speed.
#[derive(Debug, Clone, Serialize)]
pub struct Campbell {
    pub speeds_rpm: Vec<f64>,
    /// Per speed, per mode: damped natural frequency (Hz), ascending per speed.
    pub frequencies_hz: Vec<Vec<f64>>,
    /// Per speed, per mode: damping ratio.
    pub damping_ratios: Vec<Vec<f64>>,
    /// Per speed, per mode: whirl.
    pub whirl: Vec<Vec<Whirl>>,
}

/// Result of the modal analysis.
#[derive(Debug, Clone, Serialize)]
pub struct ModalResult {
    pub rigid_modes: Vec<RigidMode>,
    pub modes: Vec<Mode>,
    pub interference: Vec<Interference>,
}

/// The static problem with rigid modes removed: solves K_tot x = b for loads orthogonal to
/// the rigid modes, returning the solution mass-orthogonal to them. Built once per model.
pub struct StaticSolver {
    lu: RealLu,
    rigid: Vec<Vec<f64>>,
    mass: Mat<f64>,
}

impl StaticSolver {
    /// Factor K_tot + s M Phi_r Phi_r^T M (non-singular; same solution on loads orthogonal to Phi_r).
    pub fn new(model: &Model) -> Result<Self, ModelError> {
        let g = model.global_matrices(0.0);
        let k = &g.stiffness + &g.mesh_stiffness;
        let rigid = rigid_body_modes(model, &k, &g.mass)?;
        let n = k.nrows();
        let scale = stiffness_scale(&k, &g.mass);
        let mut shifted = k.clone();
        for r in &rigid.iter().map(|m| m.shape.clone()).collect::<Vec<_>>() {
            let mr = mat_vec(&g.mass, r);
            for i in 0..n {
                for j in 0..n {
                    shifted[(i, j)] += scale * mr[i] * mr[j];
                }
            }
        }
        let lu = RealLu::new(&shifted, "static stiffness (rigid modes removed)")?;
        Ok(StaticSolver {
            lu,
            rigid: rigid.into_iter().map(|m| m.shape).collect(),
            mass: g.mass,
        })
    }

    /// Solve for the columns of `b`. A load with a component along a rigid mode is an error
    /// (e.g. driving and load torques that do not balance).
    pub fn solve(&self, b: &Mat<f64>) -> Result<Mat<f64>, ModelError> {
        for c in 0..b.ncols() {
            let col: Vec<f64> = (0..b.nrows()).map(|i| b[(i, c)]).collect();
            let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
            for r in &self.rigid {
                // Work of the load on a mass-normalised rigid mode, relative to the load size.
                let work: f64 = r.iter().zip(&col).map(|(a, b)| a * b).sum();
                let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                if work.abs() > 1e-8 * norm * rn {
                    return Err(ModelError::numerics(
                        "static solution",
                        "the static loads do not balance: they drive a rigid-body mode of the model",
                    ));
                }
            }
        }
        let mut x = b.clone();
        self.lu.solve_in_place(&mut x);
        let _ = &self.mass;
        Ok(x)
    }

    /// Number of rigid-body modes.
    pub fn rigid_mode_count(&self) -> usize {
        self.rigid.len()
    }
}

/// Largest diagonal stiffness over largest diagonal mass: a frequency-squared scale.
fn stiffness_scale(k: &Mat<f64>, m: &Mat<f64>) -> f64 {
    let n = k.nrows();
    let kmax = (0..n).map(|i| k[(i, i)].abs()).fold(0.0, f64::max);
    let mmax = (0..n).map(|i| m[(i, i)].abs()).fold(0.0, f64::max);
    kmax / mmax.max(1e-300)
}

fn mat_vec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum())
        .collect()
}

/// The rigid-body modes of `stiffness` (the full stiffness, meshes included), mass-normalised.
pub fn rigid_body_modes(
    model: &Model,
    stiffness: &Mat<f64>,
    mass: &Mat<f64>,
) -> Result<Vec<RigidMode>, ModelError> {
    let n = model.dof_count();
    // Candidates: six rigid motions of each shaft about its node 0.
    let names = [
        "x translation",
        "y translation",
        "axial",
        "tilt about x",
        "tilt about y",
        "torsion",
    ];
    let mut cand: Vec<(usize, usize, Vec<f64>)> = Vec::new();
    for (s, sh) in model.shafts.iter().enumerate() {
        for kind in 0..6 {
            let mut v = vec![0.0; n];
            for (node, &z) in sh.node_z_m.iter().enumerate() {
                let i = |d: Dof| model.dofs.index(s, node, d);
                match kind {
                    0 => v[i(Dof::Ux)] = 1.0,
                    1 => v[i(Dof::Uy)] = 1.0,
                    2 => v[i(Dof::Uz)] = 1.0,
                    3 => {
                        v[i(Dof::Uy)] = -z;
                        v[i(Dof::Rx)] = 1.0;
                    }
                    4 => {
                        v[i(Dof::Ux)] = z;
                        v[i(Dof::Ry)] = 1.0;
                    }
                    _ => v[i(Dof::Rz)] = 1.0,
                }
            }
            cand.push((s, kind, v));
        }
    }
    // Axial motion couples to nothing else (no mesh or bearing term links uz to other dof),
    // so the axial candidates are searched apart: degenerate rigid modes then stay pure.
    let mut modes = Vec::new();
    for axial in [true, false] {
        let group: Vec<&(usize, usize, Vec<f64>)> =
            cand.iter().filter(|c| (c.1 == 2) == axial).collect();
        let c = group.len();
        let basis = Mat::from_fn(n, c, |i, j| group[j].2[i]);
        let kc = basis.transpose() * stiffness * &basis;
        let mc = basis.transpose() * mass * &basis;
        let kc = Mat::from_fn(c, c, |i, j| 0.5 * (kc[(i, j)] + kc[(j, i)]));
        let mc = Mat::from_fn(c, c, |i, j| 0.5 * (mc[(i, j)] + mc[(j, i)]));
        let (values, vectors) = symmetric_generalized_eigen(&kc, &mc)?;
        let scale = stiffness_scale(stiffness, mass);
        for (m, &lambda) in values.iter().enumerate() {
            if lambda.abs() > RIGID_TOLERANCE * scale {
                continue;
            }
            let y: Vec<f64> = (0..c).map(|j| vectors[(j, m)]).collect();
            let shape = mat_vec(&basis, &y);
            // Weight each candidate by its modal mass so metres and radians compare.
            let weight: Vec<f64> = (0..c).map(|j| y[j] * y[j] * mc[(j, j)]).collect();
            let total: f64 = weight.iter().sum();
            let taking_part: Vec<&(usize, usize, Vec<f64>)> = group
                .iter()
                .enumerate()
                .filter(|(j, _)| weight[*j] > 0.01 * total)
                .map(|(_, g)| *g)
                .collect();
            let parts: Vec<String> = taking_part
                .iter()
                .map(|(s, kind, _)| {
                    format!("{} of shaft \"{}\"", names[*kind], model.shafts[*s].name)
                })
                .collect();
            let description = if taking_part.len() > 1 && taking_part.iter().all(|t| t.1 == 5) {
                format!("torsion of the drive train ({})", parts.join(", "))
            } else {
                parts.join(" + ")
            };
            modes.push(RigidMode { description, shape });
        }
    }
    Ok(modes)
}

/// Every undamped elastic mode of the model (mesh at its mean stiffness, zero speed), with
/// the rigid-body modes set apart: the one dense eigen-solution that the modal analysis, the
/// reduced model of [`crate::reduced`] and the per-mode hysteretic damping all start from.
pub struct ElasticModes {
    /// Global matrices at zero spin.
    pub matrices: GlobalMatrices,
    /// Rigid-body modes (found exactly, see the module doc).
    pub rigid: Vec<RigidMode>,
    /// Squared natural frequencies w^2 (rad^2/s^2) of the elastic modes, ascending.
    pub eigenvalues: Vec<f64>,
    /// Mass-normalised elastic mode shapes, one column per entry of `eigenvalues`.
    pub shapes: Mat<f64>,
}

impl ElasticModes {
    /// Solves the undamped eigenproblem (K + K_mesh) phi = w^2 M phi of `model`.
    pub fn new(model: &Model) -> Result<Self, ModelError> {
        let g = model.global_matrices(0.0);
        let k_total = &g.stiffness + &g.mesh_stiffness;
        let rigid = rigid_body_modes(model, &k_total, &g.mass)?;
        let (values, vectors) = symmetric_generalized_eigen(&k_total, &g.mass)?;
        let n = model.dof_count();
        // Rigid participation of each eigenvector: || Phi_r^T M phi ||^2 (1 for a rigid mode).
        let mr: Vec<Vec<f64>> = rigid.iter().map(|r| mat_vec(&g.mass, &r.shape)).collect();
        let mut keep = Vec::new();
        for idx in 0..values.len() {
            let participation: f64 = mr
                .iter()
                .map(|m| {
                    let d: f64 = (0..n).map(|i| m[i] * vectors[(i, idx)]).sum();
                    d * d
                })
                .sum();
            if participation <= 0.5 {
                keep.push(idx);
            }
        }
        // A negative w^2 (beyond round-off) is a buckled shaft: compressive axial loads whose
        // geometric stiffness outweighs the bending stiffness (the case check compares each
        // segment with the pinned-pinned Euler load; an overhung shaft buckles sooner).
        let scale = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if let Some(&lambda) = keep
            .iter()
            .map(|&i| &values[i])
            .find(|&&v| v < -1e-9 * scale)
        {
            return Err(ModelError::input(
                "shafts[].segments[].axial_load_n",
                format!(
                    "the stiffness with the axial loads' geometric stiffness is not positive (an elastic mode has w^2 = {lambda:.4e} rad^2/s^2): a compressive axial load is above the buckling load of its shaft; reduce it"
                ),
            ));
        }
        Ok(ElasticModes {
            eigenvalues: keep.iter().map(|&i| values[i]).collect(),
            shapes: Mat::from_fn(n, keep.len(), |r, c| vectors[(r, keep[c])]),
            rigid,
            matrices: g,
        })
    }

    /// Number of elastic modes.
    pub fn len(&self) -> usize {
        self.eigenvalues.len()
    }

    /// True when the model has no elastic mode.
    pub fn is_empty(&self) -> bool {
        self.eigenvalues.is_empty()
    }

    /// Natural frequency of elastic mode `i` (rad/s).
    pub fn frequency_rad_s(&self, i: usize) -> f64 {
        self.eigenvalues[i].max(0.0).sqrt()
    }

    /// Shape of elastic mode `i` (mass-normalised, one value per dof).
    pub fn shape(&self, i: usize) -> Vec<f64> {
        (0..self.shapes.nrows())
            .map(|r| self.shapes[(r, i)])
            .collect()
    }

    /// The viscous damping matrix that gives every elastic mode i the damping of the loss
    /// factor at its own frequency: C_h = M Phi diag(h_i / w_i) Phi^T M with
    /// h_i = phi_i^T H phi_i, so zeta_i = h_i / (2 w_i^2) (= eta / 2 for a uniform loss
    /// factor). Rigid modes carry no strain and get none. The time-domain form of i H used
    /// by `gearsim simulate --hysteresis modal` and by the stability analysis.
    pub fn hysteretic_equivalent_damping(&self) -> Mat<f64> {
        let g = &self.matrices;
        let n = g.mass.nrows();
        let mphi = &g.mass * &self.shapes;
        let hphi = &g.hysteretic * &self.shapes;
        let coef: Vec<f64> = (0..self.len())
            .map(|i| {
                let w = self.frequency_rad_s(i);
                if w > 0.0 {
                    (0..n)
                        .map(|r| self.shapes[(r, i)] * hphi[(r, i)])
                        .sum::<f64>()
                        / w
                } else {
                    0.0
                }
            })
            .collect();
        let scaled = Mat::from_fn(n, self.len(), |r, i| mphi[(r, i)] * coef[i]);
        let c = &scaled * mphi.transpose();
        Mat::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]))
    }
}

/// Undamped modes, damping estimates and the interference table.
pub fn analyse(model: &Model, mode_count: usize) -> Result<ModalResult, ModelError> {
    let elastic = ElasticModes::new(model)?;
    let g = &elastic.matrices;
    let rigid = elastic.rigid.clone();
    let mut modes = Vec::new();
    for (idx, &lambda) in elastic.eigenvalues.iter().enumerate() {
        let phi = elastic.shape(idx);
        if modes.len() >= mode_count {
            break;
        }
        let omega = lambda.max(0.0).sqrt();
        let energy = energy_shares(model, &g.stiffness, &phi, lambda);
        let kc = quad(&g.damping, &phi);
        let kh = quad(&g.hysteretic, &phi);
        let damping_ratio = if omega > 0.0 {
            kc / (2.0 * omega) + kh / (2.0 * lambda)
        } else {
            0.0
        };
        modes.push(Mode {
            number: modes.len() + 1,
            frequency_hz: omega / (2.0 * std::f64::consts::PI),
            damping_ratio,
            energy,
            shape: phi,
        });
    }
    let mut interference = Vec::new();
    for mode in &modes {
        for mesh in &model.meshes {
            for h in 1..=model.mesh_harmonics {
                // h * (mesh frequency per unit reference speed) * n / 60 = f.
                let per_rpm = mesh.mesh_frequency.value() / 60.0;
                interference.push(Interference {
                    mode: mode.number,
                    frequency_hz: mode.frequency_hz,
                    mesh: mesh.name.clone(),
                    harmonic: h,
                    speed_rpm: mode.frequency_hz / (h as f64 * per_rpm),
                });
            }
        }
    }
    Ok(ModalResult {
        rigid_modes: rigid,
        modes,
        interference,
    })
}

fn quad(a: &Mat<f64>, x: &[f64]) -> f64 {
    let ax = mat_vec(a, x);
    ax.iter().zip(x).map(|(a, b)| a * b).sum()
}

/// Strain energy of a mass-normalised mode split by kind of motion; structure stiffness does
/// not couple dof of different kinds, so the split is exact.
fn energy_shares(model: &Model, structure: &Mat<f64>, phi: &[f64], lambda: f64) -> EnergyShares {
    let n = phi.len();
    let mut e = EnergyShares::default();
    for i in 0..n {
        let mi = model.dofs.locate(i).2.motion();
        for j in 0..n {
            if model.dofs.locate(j).2.motion() != mi {
                continue;
            }
            let v = phi[i] * structure[(i, j)] * phi[j];
            match mi {
                Motion::Torsion => e.torsion += v,
                Motion::Lateral => e.lateral += v,
                Motion::Axial => e.axial += v,
            }
        }
    }
    for m in &model.meshes {
        let d: f64 = m.coupling.iter().map(|&(i, c)| c * phi[i]).sum();
        e.mesh += m.stiffness_n_per_m * d * d;
    }
    let total = if lambda > 0.0 {
        e.torsion + e.lateral + e.axial + e.mesh
    } else {
        1.0
    };
    EnergyShares {
        torsion: e.torsion / total,
        lateral: e.lateral / total,
        axial: e.axial / total,
        mesh: e.mesh / total,
    }
}

/// Damped, gyroscopic modes at each speed: state-space eigenvalues of
/// [[0, I], [-M^-1 K, -M^-1 (C + W G)]]; `mode_count` lowest non-rigid modes per speed.
pub fn campbell(
    model: &Model,
    speeds_rpm: &[f64],
    mode_count: usize,
) -> Result<Campbell, ModelError> {
    let n = model.dof_count();
    let g0 = model.global_matrices(0.0);
    let k_total = &g0.stiffness + &g0.mesh_stiffness;
    let rigid = rigid_body_modes(model, &k_total, &g0.mass)?;
    let rigid_m: Vec<Vec<f64>> = rigid.iter().map(|r| mat_vec(&g0.mass, &r.shape)).collect();
    let lu = RealLu::new(&g0.mass, "mass matrix")?;
    let minv = lu.inverse();
    let mk = -(&minv * &k_total);
    let mut result = Campbell {
        speeds_rpm: speeds_rpm.to_vec(),
        frequencies_hz: Vec::new(),
        damping_ratios: Vec::new(),
        whirl: Vec::new(),
    };
    for &rpm in speeds_rpm {
        let g = model.global_matrices(Model::reference_speed_rad_s(rpm));
        let mc = -(&minv * (&g.damping + &g.gyroscopic));
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| {
            let v = match (i < n, j < n) {
                (true, true) => 0.0,
                (true, false) => {
                    if j - n == i {
                        1.0
                    } else {
                        0.0
                    }
                }
                (false, true) => mk[(i - n, j)],
                (false, false) => mc[(i - n, j - n)],
            };
            c64::new(v, 0.0)
        });
        let (values, vectors) = complex_eigen(&a)?;
        let mut found: Vec<(f64, f64, Whirl)> = Vec::new();
        for (m, lam) in values.iter().enumerate() {
            // One of each conjugate pair; rigid modes have |lambda| at round-off level, and a
            // damped rigid mode gives a real root (no oscillation): neither is a mode here.
            if lam.im <= 1e-6 * lam.norm() || lam.norm() < 1e-3 {
                continue;
            }
            let shape: Vec<c64> = (0..n).map(|i| vectors[(i, m)]).collect();
            // A root whose shape is mostly a rigid-body motion is a rigid mode, not a whirl mode.
            let norm_m: f64 = (0..n)
                .map(|i| {
                    let mu: c64 = (0..n).map(|j| shape[j] * g0.mass[(i, j)]).sum();
                    (shape[i].conj() * mu).re
                })
                .sum();
            let on_rigid: f64 = rigid_m
                .iter()
                .map(|r| {
                    r.iter()
                        .zip(&shape)
                        .map(|(a, b)| b * *a)
                        .sum::<c64>()
                        .norm_sqr()
                })
                .sum();
            if norm_m > 0.0 && on_rigid > 0.5 * norm_m {
                continue;
            }
            found.push((
                lam.im / (2.0 * std::f64::consts::PI),
                -lam.re / lam.norm(),
                whirl_of(model, &shape),
            ));
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        found.truncate(mode_count);
        result
            .frequencies_hz
            .push(found.iter().map(|f| f.0).collect());
        result
            .damping_ratios
            .push(found.iter().map(|f| f.1).collect());
        result.whirl.push(found.iter().map(|f| f.2).collect());
    }
    Ok(result)
}

/// Whirl of a complex mode shape: orbit sense of (ux, uy) at every node relative to the spin
/// of its shaft. x = Re(ux e^{iwt}), y = Re(uy e^{iwt}) turns counter-clockwise (+z) when
/// Im(ux conj(uy)) > 0 (ux = 1, uy = -i gives (cos wt, sin wt)).
fn whirl_of(model: &Model, shape: &[c64]) -> Whirl {
    let mut signed = 0.0;
    let mut lateral = 0.0;
    let mut total = 0.0;
    for (s, sh) in model.shafts.iter().enumerate() {
        let spin = sh.speed_ratio.signum();
        for node in 0..sh.node_z_m.len() {
            let ux = shape[model.dofs.index(s, node, Dof::Ux)];
            let uy = shape[model.dofs.index(s, node, Dof::Uy)];
            signed += spin * (ux * uy.conj()).im;
            lateral += ux.norm_sqr() + uy.norm_sqr();
        }
        for i in sh.dofs.clone() {
            let d = model.dofs.locate(i).2;
            // Scale rotations by a typical radius so they compare with translations.
            let w = if matches!(d, Dof::Rz | Dof::Rx | Dof::Ry) {
                0.05
            } else {
                1.0
            };
            total += (shape[i] * w).norm_sqr();
        }
    }
    let _ = DOF_PER_NODE;
    if lateral < 0.05 * total {
        return Whirl::None;
    }
    let ratio = 2.0 * signed / lateral;
    if ratio > 0.2 {
        Whirl::Forward
    } else if ratio < -0.2 {
        Whirl::Backward
    } else {
        Whirl::Mixed
    }
}
