//! Modal analysis of the linear model (mesh at its mean stiffness).
//!
//! Undamped modes: K phi = w^2 M phi with K = structure + sum k_h w w^T, solved once as a
//! dense symmetric generalised eigenproblem up to [`DENSE_LIMIT_DOF`] dof, and beyond it for
//! the lowest modes only by shift-invert block Krylov on sparse matrices (`src/krylov.rs`).
//! Rigid-body modes (a torsionally free drive train, an axially free shaft ...) are found
//! exactly, not as tiny frequencies: each shaft's six rigid motions span a candidate space,
//! and the candidate modes whose frequency squared is below 1e-10 of the model's stiffness
//! scale (largest diagonal stiffness / largest diagonal mass) are rigid. That threshold is many
//! orders above round-off; it treats a ground spring that would give a mode below 1e-5 of the
//! scale frequency as absent (see docs/modal.md).
//! Modal damping ratios are the diagonal estimate zeta_i = phi_i^T C phi_i / (2 w_i) +
//! phi_i^T H phi_i / (2 w_i^2) (hysteretic eta ~ 2 zeta). The Campbell diagram solves the
//! damped, gyroscopic state-space problem at each speed (viscous damping; H omitted there
//! because a hysteretic term has no time-domain state-space form), in a scaled form: the
//! unscaled state matrix has entries near 1e12 and its roots were only 1e-5 accurate (see
//! `campbell_dense`, `campbell_sparse` and docs/modal.md).

use faer::{c64, Mat};
use serde::Serialize;

use crate::error::ModelError;
use crate::krylov::{self, KrylovOptions};
use crate::linalg::{complex_eigen, symmetric_generalized_eigen, RealLu};
use crate::model::{Dof, GlobalMatrices, Model, Motion, SparseGlobalMatrices, DOF_PER_NODE};
use crate::sparse::{SparseLu, SparseMatrix};

mod refine;
mod tracking;
pub use tracking::{mac, track_modes, ModeShape, Step, Tracker};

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
    /// Mesh name; for a plain rotor (no meshes) `shaft <name>`, whose speed's orders take the
    /// place of the mesh harmonics.
    pub mesh: String,
    /// Harmonic of the mesh frequency (order of the shaft speed for a plain rotor).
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
    /// Per speed, per mode: backward error of the root, ||(l^2 M + l D + K) x|| /
    /// ((|l|^2 ||M|| + |l| ||D|| + ||K||) ||x||) (infinity norms of the matrices): a few
    /// eps for a root solved to round-off.
    pub backward_errors: Vec<Vec<f64>>,
    /// Per speed, per tracked branch: index of the branch's root in that speed's lists above
    /// (`frequencies_hz[k][i]`), `None` where the branch has no root. A branch follows one
    /// mode over speed by the MAC of its eigenvectors (see [`Tracker`] and docs/modal.md), so
    /// branches cross where the sorted lists swap modes. Branch b starts as mode b + 1 of the
    /// first speed.
    pub branches: Vec<Vec<Option<usize>>>,
    /// Per speed, per branch: MAC between the branch's root and its root at the previous
    /// speed (1 at the first speed, NaN without a root); a low value marks a speed step too
    /// coarse to follow the mode with confidence.
    pub branch_mac: Vec<Vec<f64>>,
}

impl Campbell {
    /// Number of tracked branches.
    pub fn branch_count(&self) -> usize {
        self.branches.first().map_or(0, Vec::len)
    }

    /// Damped natural frequency of branch `b` at every speed (Hz; NaN where it has no root).
    pub fn branch_frequencies_hz(&self, b: usize) -> Vec<f64> {
        self.branches
            .iter()
            .zip(&self.frequencies_hz)
            .map(|(br, f)| br.get(b).copied().flatten().map_or(f64::NAN, |i| f[i]))
            .collect()
    }

    /// Whirl of branch `b` at every speed (`None` entries where it has no root).
    pub fn branch_whirl(&self, b: usize) -> Vec<Option<Whirl>> {
        self.branches
            .iter()
            .zip(&self.whirl)
            .map(|(br, w)| br.get(b).copied().flatten().map(|i| w[i]))
            .collect()
    }
}

/// Result of the modal analysis.
#[derive(Debug, Clone, Serialize)]
pub struct ModalResult {
    pub rigid_modes: Vec<RigidMode>,
    pub modes: Vec<Mode>,
    pub interference: Vec<Interference>,
}

impl ModalResult {
    /// Natural frequencies of the elastic modes (Hz), ascending.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.modes.iter().map(|m| m.frequency_hz).collect()
    }

    /// The mode with the largest share of its strain energy in the mesh springs: the
    /// gear-pair (mesh) mode that the transmission error excites most (None: no mode, or
    /// no mesh).
    pub fn mesh_mode(&self) -> Option<&Mode> {
        self.modes
            .iter()
            .filter(|m| m.energy.mesh > 0.0)
            .max_by(|a, b| a.energy.mesh.total_cmp(&b.energy.mesh))
    }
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

/// [`stiffness_scale`] of sparse matrices.
fn sparse_stiffness_scale(k: &SparseMatrix, m: &SparseMatrix) -> f64 {
    let diag_max = |a: &SparseMatrix| {
        a.entries()
            .filter(|e| e.0 == e.1)
            .fold(0.0f64, |x, e| x.max(e.2.abs()))
    };
    diag_max(k) / diag_max(m).max(1e-300)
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
    let scale = stiffness_scale(stiffness, mass);
    rigid_modes_from(model, scale, |basis| {
        (
            basis.transpose() * stiffness * basis,
            basis.transpose() * mass * basis,
        )
    })
}

/// [`rigid_body_modes`] from sparse matrices (large models: no dense n x n matrix).
fn rigid_body_modes_sparse(
    model: &Model,
    stiffness: &SparseMatrix,
    mass: &SparseMatrix,
) -> Result<Vec<RigidMode>, ModelError> {
    let scale = sparse_stiffness_scale(stiffness, mass);
    rigid_modes_from(model, scale, |basis| {
        let c = basis.ncols();
        let kb: Vec<Vec<f64>> = (0..c)
            .map(|j| stiffness.mul_vec(basis.col_as_slice(j)))
            .collect();
        let mb: Vec<Vec<f64>> = (0..c)
            .map(|j| mass.mul_vec(basis.col_as_slice(j)))
            .collect();
        let proj = |a: &[Vec<f64>]| {
            Mat::from_fn(c, c, |i, j| {
                basis
                    .col_as_slice(i)
                    .iter()
                    .zip(&a[j])
                    .map(|(x, y)| x * y)
                    .sum()
            })
        };
        (proj(&kb), proj(&mb))
    })
}

/// The rigid-mode search of [`rigid_body_modes`], given the frequency-squared scale and the
/// projection (B^T K B, B^T M B) of the stiffness and mass on a candidate basis B.
fn rigid_modes_from(
    model: &Model,
    scale: f64,
    project: impl Fn(&Mat<f64>) -> (Mat<f64>, Mat<f64>),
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
    // Axial motion couples to nothing else (no bearing term and no spur mesh links uz to other
    // dof), so the axial candidates are searched apart: degenerate rigid modes then stay pure.
    // A helical mesh couples uz to torsion and tilt: then all candidates are searched together.
    let helical = model.meshes.iter().any(|m| {
        m.coupling
            .iter()
            .any(|&(i, _)| model.dofs.locate(i).2 == Dof::Uz)
    });
    let groups: &[Option<bool>] = if helical {
        &[None]
    } else {
        &[Some(true), Some(false)]
    };
    let mut modes = Vec::new();
    for &axial in groups {
        let group: Vec<&(usize, usize, Vec<f64>)> = cand
            .iter()
            .filter(|c| axial.map_or(true, |a| (c.1 == 2) == a))
            .collect();
        let c = group.len();
        let basis = Mat::from_fn(n, c, |i, j| group[j].2[i]);
        let (kc, mc) = project(&basis);
        let kc = Mat::from_fn(c, c, |i, j| 0.5 * (kc[(i, j)] + kc[(j, i)]));
        let mc = Mat::from_fn(c, c, |i, j| 0.5 * (mc[(i, j)] + mc[(j, i)]));
        let (values, vectors) = symmetric_generalized_eigen(&kc, &mc)?;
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
            return Err(buckling_error(lambda));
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

/// Which eigen-solver the modal analysis uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// Dense up to [`DENSE_LIMIT_DOF`] dof, sparse beyond.
    #[default]
    Auto,
    /// Dense eigen-solution of the whole model (every mode; cost grows as n^3).
    Dense,
    /// Sparse shift-invert block Krylov for the lowest modes only (see docs/modal.md).
    Sparse,
}

/// Largest model (dof) that [`Solver::Auto`] solves densely: the dense Campbell diagram
/// costs a 2n x 2n complex eigen-solution per speed (about 0.4 s at 300 dof, 30 s at
/// 1 000), the sparse one a few sparse factorisations.
pub const DENSE_LIMIT_DOF: usize = 300;

impl Solver {
    fn sparse_for(self, model: &Model) -> bool {
        match self {
            Solver::Auto => model.dof_count() > DENSE_LIMIT_DOF,
            Solver::Dense => false,
            Solver::Sparse => true,
        }
    }
}

/// Undamped modes, damping estimates and the interference table ([`Solver::Auto`]);
/// `mode_count` lowest elastic modes.
///
/// # Examples
///
/// ```
/// use gearsim::{case, modal, Model};
/// let model = Model::from_case(&case::load(std::path::Path::new("cases/kubo.toml")).unwrap())
///     .unwrap();
/// let modes = modal::analyse(&model, 12).unwrap();
/// // The gear-pair (mesh) mode of Kubo's rig sits near 4.8 kHz.
/// let f = modes.mesh_mode().unwrap().frequency_hz;
/// assert!((f - 4781.0).abs() < 50.0, "{f} Hz");
/// assert_eq!(modes.frequencies_hz().len(), 12);
/// ```
pub fn analyse(model: &Model, mode_count: usize) -> Result<ModalResult, ModelError> {
    analyse_with(model, mode_count, Solver::Auto)
}

/// [`analyse`] with the eigen-solver chosen.
pub fn analyse_with(
    model: &Model,
    mode_count: usize,
    solver: Solver,
) -> Result<ModalResult, ModelError> {
    let (rigid, modes) = if solver.sparse_for(model) {
        let sm = model.sparse_matrices()?;
        let lowest = LowestModes::new(model, &sm, mode_count)?;
        let modes = (0..lowest.values.len())
            .map(|idx| {
                let phi = lowest.shapes.col_as_slice(idx).to_vec();
                let kc = sparse_quad(&sm.damping, &phi);
                let kh = sparse_quad(&sm.hysteretic, &phi);
                make_mode(model, idx, lowest.values[idx], phi, kc, kh)
            })
            .collect();
        (lowest.rigid, modes)
    } else {
        let elastic = ElasticModes::new(model)?;
        let g = &elastic.matrices;
        let mut modes = Vec::new();
        for (idx, &lambda) in elastic.eigenvalues.iter().enumerate().take(mode_count) {
            let phi = elastic.shape(idx);
            let kc = quad(&g.damping, &phi);
            let kh = quad(&g.hysteretic, &phi);
            modes.push(make_mode(model, idx, lambda, phi, kc, kh));
        }
        (elastic.rigid, modes)
    };
    let mut interference = Vec::new();
    for mode in &modes {
        // A plain rotor (no meshes): the orders 1x..Hx of each shaft's speed instead.
        if model.meshes.is_empty() {
            for shaft in &model.shafts {
                for h in 1..=model.mesh_harmonics {
                    interference.push(Interference {
                        mode: mode.number,
                        frequency_hz: mode.frequency_hz,
                        mesh: format!("shaft {}", shaft.name),
                        harmonic: h,
                        speed_rpm: mode.frequency_hz * 60.0 / (h as f64 * shaft.speed_ratio.abs()),
                    });
                }
            }
        }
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

/// Elastic mode `idx` (0-based) from w^2 = `lambda`, its mass-normalised shape and the
/// quadratic forms phi^T C phi (`kc`) and phi^T H phi (`kh`).
fn make_mode(model: &Model, idx: usize, lambda: f64, phi: Vec<f64>, kc: f64, kh: f64) -> Mode {
    let omega = lambda.max(0.0).sqrt();
    let energy = energy_shares(model, &phi, lambda);
    let damping_ratio = if omega > 0.0 {
        kc / (2.0 * omega) + kh / (2.0 * lambda)
    } else {
        0.0
    };
    Mode {
        number: idx + 1,
        frequency_hz: omega / (2.0 * std::f64::consts::PI),
        damping_ratio,
        energy,
        shape: phi,
    }
}

/// The lowest elastic modes of a large model by the sparse solver: K phi = w^2 M phi with
/// the rigid-body modes deflated, shift-invert block Krylov (`src/krylov.rs`).
pub struct LowestModes {
    /// Rigid-body modes (found exactly, as in the dense path).
    pub rigid: Vec<RigidMode>,
    /// w^2 (rad^2/s^2) of the lowest elastic modes, ascending.
    pub values: Vec<f64>,
    /// Mass-normalised shapes, one column per entry of `values`.
    pub shapes: Mat<f64>,
    /// Backward error ||K phi - w^2 M phi|| / ((||K|| + w^2 ||M||) ||phi||) of each mode.
    pub backward_errors: Vec<f64>,
}

/// Largest absolute row sum (the infinity norm).
fn row_sum_norm(a: &SparseMatrix) -> f64 {
    let mut rows = vec![0.0f64; a.nrows()];
    for (i, _, v) in a.entries() {
        rows[i] += v.abs();
    }
    rows.into_iter().fold(0.0, f64::max)
}

impl LowestModes {
    /// The `count` lowest elastic modes of `model`, whose sparse matrices are `sm`.
    pub fn new(model: &Model, sm: &SparseGlobalMatrices, count: usize) -> Result<Self, ModelError> {
        let n = model.dof_count();
        let k = SparseMatrix::combination(&[(1.0, &sm.stiffness), (1.0, &sm.mesh_stiffness)])?;
        let m = &sm.mass;
        let rigid = rigid_body_modes_sparse(model, &k, m)?;
        let ksym = symmetric_part(&k)?;
        // The shift: below every eigenvalue (K - sigma M is then positive definite on the
        // elastic modes) and of the order of the lowest one, which min K_ii / M_ii bounds
        // from above (the Rayleigh quotient of a unit vector).
        let diag = |a: &SparseMatrix| {
            let mut d = vec![0.0; n];
            for (i, j, v) in a.entries() {
                if i == j {
                    d[i] = v;
                }
            }
            d
        };
        let (kd, md) = (diag(&ksym), diag(m));
        let bound = kd
            .iter()
            .zip(&md)
            .filter(|(k, m)| **m > 0.0 && **k > 0.0)
            .map(|(k, m)| k / m)
            .fold(f64::INFINITY, f64::min);
        let scale = sparse_stiffness_scale(&ksym, m);
        let mut sigma = -if bound.is_finite() {
            0.1 * bound
        } else {
            1e-6 * scale
        };
        // A shift on an eigenvalue (or a singular factor) moves further down.
        let mut attempt = 0;
        let lu = loop {
            let shifted = SparseMatrix::combination(&[(1.0, &ksym), (-sigma, m)])?;
            match SparseLu::new(&shifted, "shifted stiffness K - sigma M") {
                Ok(lu) => break lu,
                Err(e) if attempt >= 6 => return Err(e),
                Err(_) => {
                    attempt += 1;
                    sigma *= 3.7;
                }
            }
        };
        // Deflate the rigid modes (their w^2 = 0 would dominate the shift-inverted operator).
        let deflate: Vec<Vec<f64>> = rigid.iter().map(|r| r.shape.clone()).collect();
        let pairs = krylov::lowest_symmetric(
            n,
            (row_sum_norm(&ksym), row_sum_norm(m)),
            count,
            &|x| ksym.mul_vec(x),
            &|x| m.mul_vec(x),
            &|b| lu.solve_in_place(b),
            &deflate,
            &KrylovOptions::default(),
        )?;
        // A negative w^2 (beyond round-off) is a buckled shaft, as in the dense path.
        if let Some(&lambda) = pairs.values.iter().find(|&&v| v < -1e-9 * scale) {
            return Err(buckling_error(lambda));
        }
        Ok(LowestModes {
            rigid,
            values: pairs.values,
            shapes: pairs.vectors,
            backward_errors: pairs.residuals,
        })
    }
}

/// The symmetric part (A + A^T) / 2 (cross-coupled bearings make K non-symmetric; the
/// undamped analysis uses its symmetric part, as the dense path).
fn symmetric_part(a: &SparseMatrix) -> Result<SparseMatrix, ModelError> {
    let t: Vec<(usize, usize, f64)> = a
        .entries()
        .flat_map(|(i, j, v)| [(i, j, 0.5 * v), (j, i, 0.5 * v)])
        .collect();
    SparseMatrix::from_triplets(a.nrows(), a.nrows(), t)
}

fn buckling_error(lambda: f64) -> ModelError {
    ModelError::input(
        "shafts[].segments[].axial_load_n",
        format!(
            "the stiffness with the axial loads' geometric stiffness is not positive (an elastic mode has w^2 = {lambda:.4e} rad^2/s^2): a compressive axial load is above the buckling load of its shaft; reduce it"
        ),
    )
}

fn quad(a: &Mat<f64>, x: &[f64]) -> f64 {
    let ax = mat_vec(a, x);
    ax.iter().zip(x).map(|(a, b)| a * b).sum()
}

fn sparse_quad(a: &SparseMatrix, x: &[f64]) -> f64 {
    let ax = a.mul_vec(x);
    ax.iter().zip(x).map(|(a, b)| a * b).sum()
}

/// Strain energy of a mass-normalised mode split by kind of motion; structure stiffness does
/// not couple dof of different kinds, so the split is exact. Summed over the shaft blocks'
/// stored entries, row by row: the same terms in the same order as over the dense matrix.
fn energy_shares(model: &Model, phi: &[f64], lambda: f64) -> EnergyShares {
    let mut e = EnergyShares::default();
    for sh in &model.shafts {
        let o = sh.dofs.start;
        for (i, j, k) in sh.block.stiffness.entries() {
            let (gi, gj) = (o + i, o + j);
            let mi = model.dofs.locate(gi).2.motion();
            if model.dofs.locate(gj).2.motion() != mi {
                continue;
            }
            let v = phi[gi] * k * phi[gj];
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

/// Damped, gyroscopic modes at each speed ([`Solver::Auto`]): state-space eigenvalues of
/// [[0, I], [-M^-1 K, -M^-1 (C + W G)]]; `mode_count` lowest non-rigid modes per speed.
pub fn campbell(
    model: &Model,
    speeds_rpm: &[f64],
    mode_count: usize,
) -> Result<Campbell, ModelError> {
    campbell_with(model, speeds_rpm, mode_count, Solver::Auto)
}

/// One damped root: frequency (Hz), damping ratio, whirl, backward error, shape (for the
/// tracking).
type Root = (f64, f64, Whirl, f64, ModeShape);

/// [`campbell`] with the eigen-solver chosen.
pub fn campbell_with(
    model: &Model,
    speeds_rpm: &[f64],
    mode_count: usize,
    solver: Solver,
) -> Result<Campbell, ModelError> {
    campbell_with_progress(model, speeds_rpm, mode_count, solver, &|| {})
}

/// [`campbell_with`], calling `progress` once per speed solved (in speed order), e.g. to move
/// a progress bar.
pub fn campbell_with_progress(
    model: &Model,
    speeds_rpm: &[f64],
    mode_count: usize,
    solver: Solver,
    progress: &dyn Fn(),
) -> Result<Campbell, ModelError> {
    let mut result = Campbell {
        speeds_rpm: speeds_rpm.to_vec(),
        frequencies_hz: Vec::new(),
        damping_ratios: Vec::new(),
        whirl: Vec::new(),
        backward_errors: Vec::new(),
        branches: Vec::new(),
        branch_mac: Vec::new(),
    };
    let mut tracker = Tracker::new();
    // Speeds arrive in order: the tracker keeps only each branch's last shape.
    let mut add = |mut found: Vec<Root>| {
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        found.truncate(mode_count);
        result
            .frequencies_hz
            .push(found.iter().map(|f| f.0).collect());
        result
            .damping_ratios
            .push(found.iter().map(|f| f.1).collect());
        result.whirl.push(found.iter().map(|f| f.2).collect());
        result
            .backward_errors
            .push(found.iter().map(|f| f.3).collect());
        let shapes: Vec<ModeShape> = found.into_iter().map(|f| f.4).collect();
        let step = tracker.push(&shapes);
        result.branches.push(step.roots);
        result.branch_mac.push(step.mac);
        progress();
    };
    if solver.sparse_for(model) {
        campbell_sparse(model, speeds_rpm, mode_count, &mut add)?;
    } else {
        campbell_dense(model, speeds_rpm, mode_count, &mut add)?;
    }
    // Branches that start after the first speed: pad the earlier rows.
    let n = tracker.branch_count();
    for (b, m) in result.branches.iter_mut().zip(&mut result.branch_mac) {
        b.resize(n, None);
        m.resize(n, f64::NAN);
    }
    Ok(result)
}

/// The root of lambda with right shape x (length n), if it is an elastic oscillating mode:
/// one of each conjugate pair; rigid modes have |lambda| at round-off level, and a damped
/// rigid mode gives a real root (no oscillation): neither is a mode here; nor a root whose
/// shape is mostly a rigid-body motion. `mass_quad` gives x^H M x, `on_rigid` the squared
/// mass-weighted projections on the rigid modes.
fn elastic_root(
    model: &Model,
    lam: c64,
    shape: &[c64],
    mass_quad: f64,
    on_rigid: f64,
) -> Option<(f64, f64, Whirl)> {
    if lam.im <= 1e-6 * lam.norm() || lam.norm() < 1e-3 {
        return None;
    }
    if mass_quad > 0.0 && on_rigid > 0.5 * mass_quad {
        return None;
    }
    Some((
        lam.im / (2.0 * std::f64::consts::PI),
        -lam.re / lam.norm(),
        whirl_of(model, shape),
    ))
}

/// ||(lambda^2 M + lambda D + K) x|| / ((|lambda|^2 ||M|| + |lambda| ||D|| + ||K||) ||x||):
/// the backward error of a root of the quadratic eigenproblem, from the products M x, D x,
/// K x and the norms (||M||, ||D||, ||K||).
fn backward_error(lam: c64, mx: &[c64], dx: &[c64], kx: &[c64], x: &[c64], norms: [f64; 3]) -> f64 {
    let r: f64 = (0..x.len())
        .map(|i| (lam * lam * mx[i] + lam * dx[i] + kx[i]).norm_sqr())
        .sum::<f64>()
        .sqrt();
    let xn: f64 = x.iter().map(|v| v.norm_sqr()).sum::<f64>().sqrt();
    let l = lam.norm();
    r / ((l * l * norms[0] + l * norms[1] + norms[2]) * xn).max(f64::MIN_POSITIVE)
}

fn dense_cmul(a: &Mat<f64>, x: &[c64]) -> Vec<c64> {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| x[j] * a[(i, j)]).sum())
        .collect()
}

/// Dense Campbell: the scaled state-space matrix of every speed, all its eigenvalues.
///
/// The state is scaled as z = [x; x' / w_s] with w_s = sqrt(max |(M^-1 K)_ij|): then
/// A_s = [[0, w_s I], [-M^-1 K / w_s, -M^-1 D]] (a similarity transform of the unscaled
/// [[0, I], [-M^-1 K, -M^-1 D]], same eigenvalues, same x part of the eigenvectors), whose
/// blocks are of one size. The unscaled matrix has |A| ~ |M^-1 K| (1e13 for Kubo's stiff
/// bearings), and the eigen-solver's error eps |A| is then 1e-3 rad/s on roots of 3e3 rad/s
/// (relative 1e-6 .. 1e-5); scaled, |A_s| ~ sqrt(|M^-1 K|) and the error drops to eps
/// sqrt(|M^-1 K|) (relative ~1e-12 on Kubo).
fn campbell_dense(
    model: &Model,
    speeds_rpm: &[f64],
    mode_count: usize,
    sink: &mut dyn FnMut(Vec<Root>),
) -> Result<(), ModelError> {
    let n = model.dof_count();
    let g0 = model.global_matrices(0.0);
    let k_total = &g0.stiffness + &g0.mesh_stiffness;
    let rigid = rigid_body_modes(model, &k_total, &g0.mass)?;
    let rigid_m: Vec<Vec<f64>> = rigid.iter().map(|r| mat_vec(&g0.mass, &r.shape)).collect();
    let lu = RealLu::new(&g0.mass, "mass matrix")?;
    let minv = lu.inverse();
    let mk = -(&minv * &k_total);
    let w_s = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .fold(0.0f64, |a, (i, j)| a.max(mk[(i, j)].abs()))
        .sqrt()
        .max(1.0);
    // The same pencil in sparse form for the refinement of the roots (`refine`).
    let sm = model.sparse_matrices()?;
    let k_sparse = SparseMatrix::combination(&[(1.0, &sm.stiffness), (1.0, &sm.mesh_stiffness)])?;
    let (norm_m, norm_k) = (row_sum_norm(&sm.mass), row_sum_norm(&k_sparse));
    for &rpm in speeds_rpm {
        let spin = Model::reference_speed_rad_s(rpm);
        let g = model.global_matrices(spin);
        let d = &g.damping + &g.gyroscopic;
        let mc = -(&minv * &d);
        let a = Mat::from_fn(2 * n, 2 * n, |i, j| {
            let v = match (i < n, j < n) {
                (true, true) => 0.0,
                (true, false) => {
                    if j - n == i {
                        w_s
                    } else {
                        0.0
                    }
                }
                (false, true) => mk[(i - n, j)] / w_s,
                (false, false) => mc[(i - n, j - n)],
            };
            c64::new(v, 0.0)
        });
        let (values, vectors) = complex_eigen(&a)?;
        let mut candidates: Vec<(f64, c64, Vec<c64>)> = Vec::new();
        for (m, mu) in values.iter().enumerate() {
            // Eigenvalues of A_s are those of A: the similarity keeps lambda.
            let lam = *mu;
            let shape: Vec<c64> = (0..n).map(|i| vectors[(i, m)]).collect();
            if lam.im <= 1e-6 * lam.norm() || lam.norm() < 1e-3 {
                continue;
            }
            let mx = dense_cmul(&g0.mass, &shape);
            let norm_m_x: f64 = shape.iter().zip(&mx).map(|(a, b)| (a.conj() * b).re).sum();
            let on_rigid = rigid_projection(&rigid_m, &shape);
            if let Some((f, _, _)) = elastic_root(model, lam, &shape, norm_m_x, on_rigid) {
                candidates.push((f, lam, shape));
            }
        }
        // Only the roots the caller keeps are refined (two spare for a reordering).
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        candidates.truncate(mode_count + 2);
        let d_sparse =
            SparseMatrix::combination(&[(1.0, &sm.damping), (spin, &sm.gyroscopic_per_rad_s)])?;
        let norms = [norm_m, row_sum_norm(&d_sparse), norm_k];
        let pencil = refine::Pencil::new(&sm.mass, &d_sparse, &k_sparse, norms)?;
        let found = candidates
            .iter()
            .filter_map(|(_, lam, shape)| campbell_root(model, &pencil, &rigid_m, *lam, shape))
            .collect();
        sink(found);
    }
    Ok(())
}

/// Sum of the squared mass-weighted projections of `shape` on the rigid modes (`rigid_m`
/// holds M r for each rigid mode r).
fn rigid_projection(rigid_m: &[Vec<f64>], shape: &[c64]) -> f64 {
    rigid_m
        .iter()
        .map(|r| {
            r.iter()
                .zip(shape)
                .map(|(a, b)| b * *a)
                .sum::<c64>()
                .norm_sqr()
        })
        .sum()
}

/// A Campbell root from an eigen-solver's (lambda0, x0): refined by inverse iteration
/// (`refine`; the start is kept where that fails), then classified by [`elastic_root`] on
/// the refined vector (whirl included); `rigid_m` as in [`rigid_projection`].
fn campbell_root(
    model: &Model,
    pencil: &refine::Pencil,
    rigid_m: &[Vec<f64>],
    lambda0: c64,
    x0: &[c64],
) -> Option<Root> {
    let (lam, x, mx, be) = match pencil.refine(lambda0, x0) {
        Some(r) => (r.lambda, r.shape, r.mass_shape, r.backward_error),
        None => {
            let mx = cmul(pencil.mass, x0);
            let (dx, kx) = (cmul(pencil.damping, x0), cmul(pencil.stiffness, x0));
            let be = backward_error(lambda0, &mx, &dx, &kx, x0, pencil.norms);
            (lambda0, x0.to_vec(), mx, be)
        }
    };
    let mq: f64 = x.iter().zip(&mx).map(|(a, b)| (a.conj() * b).re).sum();
    let (f, z, w) = elastic_root(model, lam, &x, mq, rigid_projection(rigid_m, &x))?;
    let tracked = ModeShape {
        shape: x,
        mass_shape: mx,
    };
    Some((f, z, w, be, tracked))
}

/// Sparse Campbell: per speed, the roots nearest a real shift sigma < 0 by block Arnoldi on
/// the shift-inverted, scaled state-space operator (see docs/modal.md).
///
/// Scaled time tau = w_r t and state z = [x; x' / w_r] give A_s = [[0, I], [-K/w_r^2,
/// -D/w_r]] (M-weighted), mu = lambda / w_r; (A_s - s)^-1 [a; b] needs one solve with
/// Q(sigma) = sigma^2 M + sigma D + K (real, sigma = s w_r):
///     x = -w_r^2 Q(sigma)^-1 (M b + (D / w_r + s M) a),   v = a + s x.
/// w_r is the highest wanted undamped frequency, sigma = -w_1 / 2 (w_1 the lowest elastic
/// one): the roots nearest sigma are then those of lowest frequency, and the operator's
/// dominant part is of order one.
fn campbell_sparse(
    model: &Model,
    speeds_rpm: &[f64],
    mode_count: usize,
    sink: &mut dyn FnMut(Vec<Root>),
) -> Result<(), ModelError> {
    use rayon::prelude::*;
    let n = model.dof_count();
    let sm = model.sparse_matrices()?;
    let k = SparseMatrix::combination(&[(1.0, &sm.stiffness), (1.0, &sm.mesh_stiffness)])?;
    let undamped = LowestModes::new(model, &sm, mode_count.max(1))?;
    let (w1, wr) = match (undamped.values.first(), undamped.values.last()) {
        (Some(&a), Some(&b)) if a > 0.0 => (a.sqrt(), b.sqrt().max(a.sqrt())),
        _ => {
            speeds_rpm.iter().for_each(|_| sink(Vec::new()));
            return Ok(());
        }
    };
    let rigid_m: Vec<Vec<f64>> = undamped
        .rigid
        .iter()
        .map(|r| sm.mass.mul_vec(&r.shape))
        .collect();
    let (norm_m, norm_k) = (row_sum_norm(&sm.mass), row_sum_norm(&k));
    let m = &sm.mass;
    let one_speed = |rpm: f64| -> Result<Vec<Root>, ModelError> {
        let spin = Model::reference_speed_rad_s(rpm);
        let d = SparseMatrix::combination(&[(1.0, &sm.damping), (spin, &sm.gyroscopic_per_rad_s)])?;
        let mut sigma = -0.5 * w1;
        let mut attempt = 0;
        let lu = loop {
            let q = SparseMatrix::combination(&[(sigma * sigma, m), (sigma, &d), (1.0, &k)])?;
            match SparseLu::new(&q, "shifted dynamic stiffness sigma^2 M + sigma D + K") {
                Ok(lu) => break lu,
                Err(e) if attempt >= 6 => return Err(e),
                // A shift on a root: move it.
                Err(_) => {
                    attempt += 1;
                    sigma *= 1.37;
                }
            }
        };
        let s = sigma / wr;
        let apply = |z: &[f64]| -> Vec<f64> {
            let (a, b) = z.split_at(n);
            let mut rhs = m.mul_vec(b);
            d.mul_vec_add(1.0 / wr, a, &mut rhs);
            m.mul_vec_add(s, a, &mut rhs);
            lu.solve_in_place(&mut rhs);
            let mut out = Vec::with_capacity(2 * n);
            out.extend(rhs.iter().map(|v| -wr * wr * v));
            let x: Vec<f64> = out.clone();
            out.extend(a.iter().zip(&x).map(|(ai, xi)| ai + s * xi));
            out
        };
        let lambda_of = |theta: c64| (c64::new(s, 0.0) + theta.inv()) * wr;
        let rigid_test = |x: &[c64]| {
            let mx: Vec<c64> = cmul(m, x);
            let mq: f64 = x.iter().zip(&mx).map(|(a, b)| (a.conj() * b).re).sum();
            (mq, rigid_projection(&rigid_m, x))
        };
        let pairs = krylov::dominant_general(
            2 * n,
            mode_count,
            &apply,
            // The rigid roots (lambda = 0, defective) are neither wanted nor waited for.
            &|theta| lambda_of(theta).norm() < 1e-6 * w1,
            &|theta, z| {
                let (mq, on) = rigid_test(&z[..n]);
                elastic_root(model, lambda_of(theta), &z[..n], mq, on).is_some()
            },
            &KrylovOptions {
                block_size: 6,
                tolerance: 1e-10,
                max_dimension: 1200,
            },
        )?;
        let pencil = refine::Pencil::new(m, &d, &k, [norm_m, row_sum_norm(&d), norm_k])?;
        let mut found = Vec::new();
        for p in pairs {
            let lam = lambda_of(p.value);
            let x = &p.vector[..n];
            let (mq, on) = rigid_test(x);
            if elastic_root(model, lam, x, mq, on).is_some() {
                found.extend(campbell_root(model, &pencil, &rigid_m, lam, x));
            }
        }
        Ok(found)
    };
    // A few speeds per thread at a time, handed on in speed order: the tracking needs only
    // the previous speed's shapes, so the shapes of all speeds are never held at once.
    let chunk = 4 * rayon::current_num_threads().max(1);
    for speeds in speeds_rpm.chunks(chunk) {
        let roots: Vec<Vec<Root>> = speeds
            .par_iter()
            .map(|&rpm| one_speed(rpm))
            .collect::<Result<_, _>>()?;
        roots.into_iter().for_each(&mut *sink);
    }
    Ok(())
}

/// A x for a real sparse A and complex x.
fn cmul(a: &SparseMatrix, x: &[c64]) -> Vec<c64> {
    let re: Vec<f64> = x.iter().map(|v| v.re).collect();
    let im: Vec<f64> = x.iter().map(|v| v.im).collect();
    a.mul_vec(&re)
        .into_iter()
        .zip(a.mul_vec(&im))
        .map(|(r, i)| c64::new(r, i))
        .collect()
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
