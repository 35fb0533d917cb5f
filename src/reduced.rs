//! Reduced linear model: modal truncation with static correction (Rayleigh-Ritz).
//!
//! ```text
//!   x = V q,   V = [ phi_1 .. phi_r | psi_1 .. psi_a ]                        (M-orthonormal)
//!   q'' + (C_r + Omega G_r) q' + K_r q = V^T f(t) - sum_j w_r,j F~_j,   w_r,j = V^T w_j
//!   C_r = V^T (C + C_h) V,  G_r = V^T G V,  K_r = V^T (K + K_mesh) V
//! ```
//!
//! phi_i are undamped elastic modes of the model with every mesh at its mean stiffness
//! ([`crate::modal::ElasticModes`]); psi are the attachment (static-correction) vectors of the
//! inputs u (each mesh's coupling vector w_j, every periodic force, the static load):
//! psi_u = K^+ u - sum_kept phi_i phi_i^T u / w_i^2, the static response of the modes left
//! out, so that the reduced model is exact at zero frequency for every input and its
//! quasi-static flexibility above the kept modes is right (modal truncation augmentation,
//! Dickens, Nakagawa & Wittbrodt 1997; "static correction" in rotordynamics). The rigid-body
//! modes are not in V: no mesh, bearing or force sees them (w_j . phi_rigid = 0), so they
//! neither excite nor damp anything this model is used for.
//!
//! Which modes are kept. A mode takes part in the non-linear dynamics only through the
//! inputs that drive them (the meshes and the periodic forces), so each elastic mode i gets an
//! effective participation
//!
//! ```text
//!   e_i = max_u (phi_i . u)^2 / (w_i^2 u^T K^+ u)          (its share of u's static flexibility)
//!   e_i <- max(e_i, max_j rho_ij^2 e_j),   rho_ij = |D_ij| w_j / max(|w_i^2 - w_j^2|, D_ii w_j, |D_ij| w_j)
//! ```
//!
//! with D = Phi^T (C + C_h + Omega_max G) Phi the modal damping-and-gyroscopic coupling at the
//! highest speed: rho_ij is the amplitude with which mode i answers mode j's motion at w_j, so
//! a mode that the damping or the gyroscopic terms mix with a participating one (a whirl
//! partner of nearly equal frequency) inherits its participation. Kept: w_i <= `cutoff_rad_s`
//! and e_i > kappa zeta_i, zeta_i the modal damping ratio. Why the threshold scales with the
//! damping: for a mode with mesh participation e_i, losing the mesh stiffness (separation)
//! lowers w_i^2 by the fraction e_i, so the parametric drive can give it a growth rate of at
//! most about e_i w_i / 4 against its decay rate zeta_i w_i (principal parametric resonance
//! needs e_i > 4 zeta_i); a combination resonance with a strongly coupled mode s (e_s, zeta_s)
//! needs sqrt(e_i e_s) / 4 > sqrt(zeta_i zeta_s), i.e. e_i > 16 zeta_i zeta_s / e_s. The
//! automatic kappa is a tenth of the smaller threshold, 0.1 min(4, 16 min_s zeta_s / e_s)
//! over the strongly coupled modes (e_s >= 0.01), so every left-out mode sits ten times below
//! any resonance it could take part in. Left-out modes are linear and, to within that share,
//! decoupled; their quasi-static part is in psi. docs/continuation.md records the check that
//! the multipliers do not move when kappa is set to 0.
//!
//! The loss factor (i H) becomes the per-mode equivalent viscous damping C_h
//! ([`crate::modal::ElasticModes::hysteretic_equivalent_damping`]), the form `gearsim
//! simulate` uses by default, because the reduced model is a time-domain model.

use faer::Mat;

use crate::error::ModelError;
use crate::modal::{ElasticModes, StaticSolver};
use crate::model::Model;

/// What to keep in the reduced model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReductionOptions {
    /// Highest natural frequency of a kept mode (rad/s).
    pub cutoff_rad_s: f64,
    /// kappa: a mode is kept when e_i > kappa zeta_i (see the module doc); `None` chooses it
    /// from the model, `Some(0.0)` keeps every mode below the cutoff that any input reaches.
    pub participation_factor: Option<f64>,
    /// Highest reference-shaft spin (rad/s) at which the model will be used: the gyroscopic
    /// coupling of the mode selection is taken there.
    pub max_spin_rad_s: f64,
}

impl ReductionOptions {
    /// The options a sweep up to `top_rpm` uses: modes up to `cutoff_factor` times the
    /// highest balanced frequency (the mesh frequency times the mesh harmonics at the top
    /// speed), the participation factor as given (None: automatic).
    pub fn for_speeds(
        model: &Model,
        top_rpm: f64,
        cutoff_factor: f64,
        participation_factor: Option<f64>,
    ) -> Self {
        let spin = Model::reference_speed_rad_s(top_rpm);
        let highest = model
            .meshes
            .iter()
            .map(|m| m.mesh_frequency.value() * spin * model.mesh_harmonics as f64)
            .fold(0.0, f64::max);
        ReductionOptions {
            cutoff_rad_s: cutoff_factor * highest,
            participation_factor,
            max_spin_rad_s: spin,
        }
    }
}

/// A kept or dropped elastic mode, for reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeSelection {
    /// Index among the elastic modes (0-based, ascending frequency).
    pub index: usize,
    /// Natural frequency (rad/s).
    pub frequency_rad_s: f64,
    /// Effective participation e_i (-).
    pub participation: f64,
    /// Modal damping ratio estimate zeta_i = phi_i^T (C + C_h) phi_i / (2 w_i) (-).
    pub damping_ratio: f64,
}

/// The reduced model (see the module doc). Dimensions: r = kept modes + attachment vectors.
#[derive(Debug, Clone)]
pub struct ReducedModel {
    /// Basis V (n x r), M-orthonormal columns: kept modes, then attachment vectors.
    pub basis: Mat<f64>,
    /// Reduced mass V^T M V (r x r; the identity to round-off).
    pub mass: Mat<f64>,
    /// Reduced stiffness V^T (K + K_mesh) V (N/m in modal units).
    pub stiffness: Mat<f64>,
    /// Reduced viscous damping V^T (C + C_mesh + C_h) V.
    pub damping: Mat<f64>,
    /// Reduced gyroscopic matrix per unit reference-shaft spin (rad/s).
    pub gyroscopic: Mat<f64>,
    /// Reduced coupling vector V^T w_j of every mesh.
    pub mesh_coupling: Vec<Vec<f64>>,
    /// V^T e of ux, then uy, of every bearing in radial clearance (bearing order).
    pub clearance_coupling: Vec<Vec<f64>>,
    /// V^T e_i of every periodic force of the model (its unit load at its dof), in the
    /// model's force order.
    pub force_vectors: Vec<Vec<f64>>,
    /// V^T f_static.
    pub static_force: Vec<f64>,
    /// M V (n x r): the projection of a full state onto the reduced coordinates,
    /// q = (M V)^T x for x in the span of V (M-orthonormal basis).
    pub mass_basis: Mat<f64>,
    /// Kept elastic modes.
    pub kept: Vec<ModeSelection>,
    /// Elastic modes below the cutoff left out for their small participation.
    pub dropped: Vec<ModeSelection>,
    /// Number of attachment vectors (the last columns of `basis`).
    pub attachments: usize,
}

/// Participation below which a mode counts as structurally decoupled from every input
/// (round-off of the eigenvectors of a model whose inputs do not reach it).
const NEGLIGIBLE_PARTICIPATION: f64 = 1e-12;
/// Participation from which a mode counts as strongly coupled to an input (the gear-pair
/// mode, drive-train torsional modes) in the automatic factor.
const STRONG_PARTICIPATION: f64 = 0.01;
/// Safety factor of the automatic participation factor: a left-out mode sits at least ten
/// times below the smallest threshold of a parametric resonance it could take part in.
const SAFETY: f64 = 0.1;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn mat_vec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..a.nrows())
        .map(|i| (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum())
        .collect()
}

/// The input vectors of a model, in this order: every mesh's coupling vector, every periodic
/// force (unit amplitude at its dof), the static load. Rigid-body components are removed (a
/// torque fluctuation also accelerates the free drive train rigidly, which no output here
/// sees).
pub(crate) fn input_vectors(model: &Model, elastic: &ElasticModes) -> Vec<Vec<f64>> {
    let n = model.dof_count();
    let mut out = Vec::new();
    for mesh in &model.meshes {
        let mut w = vec![0.0; n];
        for &(i, c) in &mesh.coupling {
            w[i] += c;
        }
        out.push(w);
    }
    for f in &model.forces {
        let mut u = vec![0.0; n];
        u[f.dof] = 1.0;
        out.push(u);
    }
    out.push(model.static_force.clone());
    let mass = &elastic.matrices.mass;
    for u in &mut out {
        for r in &elastic.rigid {
            let mr = mat_vec(mass, &r.shape);
            let a = dot(&r.shape, u);
            for (ui, m) in u.iter_mut().zip(&mr) {
                *ui -= a * m;
            }
        }
    }
    out
}

/// Unit forces at ux and uy of every bearing in radial clearance (bearing order): the inputs
/// through which a clearance acts.
fn clearance_inputs(model: &Model) -> Vec<Vec<f64>> {
    let n = model.dof_count();
    model
        .clearance_bearings()
        .flat_map(|(_, b, _)| [b.dof_x, b.dof_y])
        .map(|dof| {
            let mut u = vec![0.0; n];
            u[dof] = 1.0;
            u
        })
        .collect()
}

/// [`input_vectors`], with the bearing clearances' unit forces before the static load,
/// without those that vanish (no static load, a purely rigid input).
fn inputs(model: &Model, elastic: &ElasticModes) -> Vec<Vec<f64>> {
    let mut out = input_vectors(model, elastic);
    let clearances = clearance_inputs(model);
    if !clearances.is_empty() {
        let at = out.len() - 1;
        out.splice(at..at, clearances);
    }
    out.retain(|u| u.iter().any(|&v| v != 0.0));
    out
}

impl ReducedModel {
    /// Reduces `model` (see the module doc).
    pub fn new(model: &Model, opts: &ReductionOptions) -> Result<Self, ModelError> {
        let elastic = ElasticModes::new(model)?;
        Self::from_modes(model, &elastic, opts)
    }

    /// Reduces `model` from its already computed elastic modes.
    pub fn from_modes(
        model: &Model,
        elastic: &ElasticModes,
        opts: &ReductionOptions,
    ) -> Result<Self, ModelError> {
        if !(opts.cutoff_rad_s > 0.0
            && opts
                .participation_factor
                .is_none_or(|k| k >= 0.0 && k.is_finite())
            && opts.max_spin_rad_s >= 0.0)
        {
            return Err(ModelError::input(
                "reduction options",
                "cutoff must be > 0, participation and spin >= 0",
            ));
        }
        let n = model.dof_count();
        let g = &elastic.matrices;
        let m_modes = elastic.len();
        let inputs = inputs(model, elastic);
        let statics = StaticSolver::new(model)?;
        let rhs = Mat::from_fn(n, inputs.len(), |i, c| inputs[c][i]);
        let flex = statics.solve(&rhs)?;
        // Participation of every mode in every input's static flexibility.
        let phi_t_u: Vec<Vec<f64>> = (0..m_modes)
            .map(|i| {
                let phi = elastic.shape(i);
                inputs.iter().map(|u| dot(&phi, u)).collect()
            })
            .collect();
        let flexibility: Vec<f64> = (0..inputs.len())
            .map(|c| (0..n).map(|i| inputs[c][i] * flex[(i, c)]).sum::<f64>())
            .collect();
        // The static load (last input, if any) only needs its attachment vector: the
        // dynamics are driven through the meshes and the periodic forces.
        let dynamic_inputs =
            model.meshes.len() + model.forces.len() + clearance_inputs(model).len();
        let mut e: Vec<f64> = (0..m_modes)
            .map(|i| {
                let w2 = elastic.eigenvalues[i];
                (0..inputs.len().min(dynamic_inputs))
                    .map(|c| {
                        if flexibility[c] > 0.0 && w2 > 0.0 {
                            phi_t_u[i][c].powi(2) / (w2 * flexibility[c])
                        } else {
                            0.0
                        }
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        // Coupling by damping and gyroscopic terms (modal matrix D at the highest spin).
        let hyst = elastic.hysteretic_equivalent_damping();
        let mut gyro = Mat::<f64>::zeros(n, n);
        for s in &model.shafts {
            let o = s.dofs.start;
            for i in 0..s.dofs.len() {
                for j in 0..s.dofs.len() {
                    gyro[(o + i, o + j)] = s.speed_ratio * s.block.gyroscopic[(i, j)];
                }
            }
        }
        let c_total = &g.damping + &hyst;
        let d_full = elastic.shapes.transpose()
            * (&c_total + &gyro * faer::Scale(opts.max_spin_rad_s))
            * &elastic.shapes;
        let c_modal = elastic.shapes.transpose() * &c_total * &elastic.shapes;
        let w: Vec<f64> = (0..m_modes).map(|i| elastic.frequency_rad_s(i)).collect();
        let candidates: Vec<usize> = (0..m_modes)
            .filter(|&i| w[i] <= opts.cutoff_rad_s)
            .collect();
        for _ in 0..candidates.len().min(20) {
            let mut changed = false;
            for &i in &candidates {
                for &j in &candidates {
                    if i == j || e[j] <= e[i] {
                        continue;
                    }
                    // Response of mode i to mode j's motion at w_j through D_ij q_j'.
                    let drive = d_full[(i, j)].abs() * w[j];
                    let gap = (w[i] * w[i] - w[j] * w[j])
                        .abs()
                        .max(d_full[(i, i)].abs() * w[j]);
                    let rho = if drive > 0.0 {
                        drive / gap.max(drive)
                    } else {
                        0.0
                    };
                    let inherited = rho * rho * e[j];
                    if inherited > e[i] * (1.0 + 1e-12) {
                        e[i] = inherited;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let zeta: Vec<f64> = (0..m_modes)
            .map(|i| {
                if w[i] > 0.0 {
                    (c_modal[(i, i)] / (2.0 * w[i])).max(0.0)
                } else {
                    0.0
                }
            })
            .collect();
        let factor = opts.participation_factor.unwrap_or_else(|| {
            // The weakest-damped strongly participating mode s sets how small a combination
            // resonance threshold 16 zeta_i zeta_s / e_s can get (see the module doc).
            let ratio = candidates
                .iter()
                .filter(|&&s| e[s] >= STRONG_PARTICIPATION)
                .map(|&s| zeta[s] / e[s])
                .fold(f64::INFINITY, f64::min);
            SAFETY * (16.0 * ratio).min(4.0)
        });
        let mut kept = Vec::new();
        let mut dropped = Vec::new();
        for &i in &candidates {
            let sel = ModeSelection {
                index: i,
                frequency_rad_s: w[i],
                participation: e[i],
                damping_ratio: zeta[i],
            };
            if e[i] > (factor * zeta[i]).max(NEGLIGIBLE_PARTICIPATION) {
                kept.push(sel);
            } else {
                dropped.push(sel);
            }
        }
        // Attachment vectors: what the kept modes miss of each input's static response,
        // M-orthonormalised (twice, against round-off), dropped when nothing is missing.
        let mut columns: Vec<Vec<f64>> = kept.iter().map(|k| elastic.shape(k.index)).collect();
        let mass = &g.mass;
        let m_norm = |v: &[f64]| dot(v, &mat_vec(mass, v)).max(0.0).sqrt();
        let mut attachments = 0;
        for c in 0..inputs.len() {
            let mut psi: Vec<f64> = (0..n).map(|i| flex[(i, c)]).collect();
            let reference = m_norm(&psi);
            if reference == 0.0 {
                continue;
            }
            for _ in 0..2 {
                for col in &columns {
                    let a = dot(col, &mat_vec(mass, &psi));
                    for (p, v) in psi.iter_mut().zip(col) {
                        *p -= a * v;
                    }
                }
            }
            let norm = m_norm(&psi);
            if norm > 1e-8 * reference {
                psi.iter_mut().for_each(|v| *v /= norm);
                columns.push(psi);
                attachments += 1;
            }
        }
        let r = columns.len();
        let basis = Mat::from_fn(n, r, |i, c| columns[c][i]);
        let k_total = &g.stiffness + &g.mesh_stiffness;
        let project = |a: &Mat<f64>| {
            let p = basis.transpose() * a * &basis;
            Mat::from_fn(r, r, |i, j| p[(i, j)])
        };
        let symmetric = |a: Mat<f64>| Mat::from_fn(r, r, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
        let reduce_vec = |u: &[f64]| -> Vec<f64> { (0..r).map(|c| dot(&columns[c], u)).collect() };
        let n_dof = n;
        let force_vectors = model
            .forces
            .iter()
            .map(|f| {
                let mut u = vec![0.0; n_dof];
                u[f.dof] = 1.0;
                reduce_vec(&u)
            })
            .collect();
        let static_force = reduce_vec(&model.static_force);
        let clearance_coupling = clearance_inputs(model)
            .iter()
            .map(|u| reduce_vec(u))
            .collect();
        let mass_basis = mass * &basis;
        let reduced = ReducedModel {
            force_vectors,
            static_force,
            mass_basis,
            mass: symmetric(project(mass)),
            stiffness: symmetric(project(&k_total)),
            damping: project(&c_total),
            gyroscopic: project(&gyro),
            mesh_coupling: inputs
                .iter()
                .take(model.meshes.len())
                .map(|w| (0..r).map(|c| dot(&columns[c], w)).collect())
                .collect(),
            clearance_coupling,
            basis,
            kept,
            dropped,
            attachments,
        };
        if (0..r).any(|i| {
            (0..r).any(|j| {
                !(reduced.stiffness[(i, j)].is_finite() && reduced.damping[(i, j)].is_finite())
            })
        }) {
            return Err(ModelError::numerics(
                "reduced model",
                "non-finite reduced matrix",
            ));
        }
        Ok(reduced)
    }

    /// Number of reduced coordinates r.
    pub fn dimension(&self) -> usize {
        self.basis.ncols()
    }

    /// The reduced state [q, q'] of a full state [x, v] (the M-orthogonal projection onto
    /// the basis; rigid-body motion, outside the basis, is dropped).
    pub fn project_state(&self, full: &[f64]) -> Vec<f64> {
        project_state(&self.mass_basis, full)
    }

    /// Reduced damping plus gyroscopic matrix at reference-shaft spin `spin_rad_s`.
    pub fn damping_at(&self, spin_rad_s: f64) -> Mat<f64> {
        &self.damping + &self.gyroscopic * faer::Scale(spin_rad_s)
    }
}

/// The state [q, q'] of the coordinates of an M-orthonormal basis V from a full state [x, v]:
/// q = (M V)^T x, q' = (M V)^T v, with `mass_basis` = M V (n x r). Shared by the reduced model
/// and the time domain's modal truncation (`sim::truncation`).
pub fn project_state(mass_basis: &Mat<f64>, full: &[f64]) -> Vec<f64> {
    let (n, r) = (mass_basis.nrows(), mass_basis.ncols());
    let mut out = vec![0.0; 2 * r];
    for c in 0..r {
        let (mut q, mut v) = (0.0, 0.0);
        for i in 0..n {
            q += mass_basis[(i, c)] * full[i];
            v += mass_basis[(i, c)] * full[n + i];
        }
        out[c] = q;
        out[r + c] = v;
    }
    out
}
