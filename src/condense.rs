//! Condensation of the linear model onto the non-linear coordinates (the mesh coordinates),
//! harmonic by harmonic: what turns an assembled [`Model`] into the [`HarmonicProblem`] of
//! each speed. It sits between the model and the solver: `hb/` knows nothing of it.
//!
//! At harmonic k (frequency w = k w0) each shaft block has the dynamic stiffness
//!     D_s = K_s + i H_s + i w (C_s + Omega_s G_s) - w^2 M_s
//! and the meshes couple the blocks by rank-one terms kappa_j w_j w_j^T, kappa_j = k_j + i w c_j.
//! With the structure-only solves X_W = D^-1 W and X_F = D^-1 F (per block, dense LU: blocks
//! are chains of nodes, so their matrices are banded: banded LU with pivoting, O(n b^2)), the structure receptance is alpha_s = W^T X_W and by Woodbury
//!     alpha  = (I + alpha_s kappa)^-1 alpha_s                (condensed mesh receptance)
//!     p_lin  = (I + alpha_s kappa)^-1 (W^T X_F + e)          (linear mesh response)
//!     x      = x_lin - X~_W G,   X~_W = X_W (I + kappa alpha_s)^-1,
//!     x_lin  = X_F - X~_W kappa (W^T X_F + e)
//! so that the harmonic-balance problem is P_k + alpha_k G_k - p_lin_k = 0 (thesis eq. 3.20)
//! and every other dof follows from the same solves. e is the kinematic excitation of p
//! (eccentricity minus STE). Harmonic 0 is the static problem of the coupled system, solved
//! once per model with its rigid-body modes removed (`modal::StaticSolver`), so that a
//! torsionally free drive train is handled exactly and the mean mesh force equals W.
//! The hysteretic term i H is applied at k >= 1 only (a loss factor has no meaning at rest).

use faer::Mat;
use num_complex::Complex64;

use crate::banded::{BandedLu, BandedMatrix};
use crate::error::ModelError;
use crate::hb::{HarmonicProblem, HbError, MeshContact, NonlinearElement};
use crate::linalg::DenseLu;
use crate::modal::StaticSolver;
use crate::model::Model;
use crate::ratio::Ratio;

/// Responses at the observed dof for one harmonic: x = x_lin - x_w G (x_w row-major obs x m).
#[derive(Debug, Clone)]
pub struct HarmonicRecovery {
    /// Linear response x_lin of each observed dof (m or rad).
    pub x_lin: Vec<Complex64>,
    /// X~_W: response of each observed dof to a unit correction force on each mesh
    /// coordinate (m/N, row-major observed x meshes).
    pub x_w: Vec<Complex64>,
}

/// Everything the sweep needs at one speed. Mesh j of the model is coordinate j and element j
/// of the problem, and column j of the recovery and excitation data.
#[derive(Debug, Clone)]
pub struct SpeedPoint {
    /// Driver (reference shaft) speed (rpm).
    pub speed_rpm: f64,
    /// The condensed non-linear problem.
    pub problem: HarmonicProblem,
    /// Recovery data per harmonic 0..=K.
    pub recovery: Vec<HarmonicRecovery>,
    /// Kinematic excitation e of each mesh coordinate (eccentricity - STE) per harmonic 0..=K (m).
    pub excitation: Vec<Vec<Complex64>>,
    /// Harmonic of the problem's fundamental that is the mesh frequency of each mesh.
    pub mesh_orders: Vec<u64>,
}

/// Largest number of harmonics of the common fundamental balanced (period-1 motion; a
/// period-n family balances n times as many of its own fundamental).
pub const MAX_BALANCED_HARMONICS: usize = 200;

/// The condensation of a model, with what is independent of speed computed once.
pub struct Condensation<'m> {
    model: &'m Model,
    observed: Vec<usize>,
    /// Fundamental as a multiple of the reference shaft speed.
    fundamental: Ratio,
    /// Number of harmonics of the fundamental.
    harmonics: usize,
    /// Mesh-frequency multiple of the fundamental, per mesh.
    mesh_order: Vec<u64>,
    /// The non-linear elements: mesh j on coordinate j, with its stiffness variation over
    /// the fundamental period.
    elements: Vec<NonlinearElement>,
    /// Static (harmonic 0) data.
    alpha0: Vec<Complex64>,
    plin0: Vec<Complex64>,
    recovery0: HarmonicRecovery,
    /// AFT samples (0: the hb default).
    time_samples: usize,
    /// Per shaft: the block dof that are solved (those connected, through non-zero matrix
    /// entries, to a mesh, a force or an observed dof), in block order.
    kept: Vec<Vec<usize>>,
    /// Per shaft: block dof -> position among the kept dof.
    position: Vec<Vec<Option<usize>>>,
    /// Half-bandwidth of each reduced shaft block (largest |i - j| of a non-zero entry).
    bandwidth: Vec<usize>,
}

/// The non-linear element of every mesh: mesh j on coordinate j, its force law and the
/// mesh-harmonic series K_h of k(t) - k_h as real coefficients of the fundamental (harmonic h
/// of mesh j is harmonic h mesh_order[j] of the fundamental), up to harmonic `harmonics`.
fn mesh_elements(model: &Model, mesh_order: &[u64], harmonics: usize) -> Vec<NonlinearElement> {
    model
        .meshes
        .iter()
        .zip(mesh_order)
        .enumerate()
        .map(|(j, (mesh, &order))| {
            let mut stiffness_variation_n_per_m = Vec::new();
            if mesh.has_varying_stiffness() {
                let mut c = vec![0.0; 2 * harmonics + 1];
                for (i, k) in mesh.stiffness_variation_n_per_m.iter().enumerate() {
                    let at = (i + 1) * order as usize;
                    if at <= harmonics {
                        c[2 * at - 1] = k.re;
                        c[2 * at] = k.im;
                    }
                }
                stiffness_variation_n_per_m = c;
            }
            NonlinearElement::Mesh(MeshContact {
                coordinate: j,
                force: mesh.force(),
                stiffness_variation_n_per_m,
            })
        })
        .collect()
}

fn cz(re: f64) -> Complex64 {
    Complex64::new(re, 0.0)
}

/// The inverse of a small complex matrix (row-major m x m, m = the mesh count, the size of
/// `lu`), or `None` if it is singular or nearly so (see [`DenseLu::factor`]).
fn invert_small(lu: &mut DenseLu<Complex64>, a: &[Complex64]) -> Option<Vec<Complex64>> {
    lu.matrix_mut().copy_from_slice(a);
    lu.factor().then(|| lu.inverse())
}

fn matmul(
    a: &[Complex64],
    b: &[Complex64],
    rows: usize,
    inner: usize,
    cols: usize,
) -> Vec<Complex64> {
    let mut c = vec![cz(0.0); rows * cols];
    for i in 0..rows {
        for k in 0..inner {
            let aik = a[i * inner + k];
            for j in 0..cols {
                c[i * cols + j] += aik * b[k * cols + j];
            }
        }
    }
    c
}

impl<'m> Condensation<'m> {
    /// Prepare the condensation of `model`, recovering the dof listed in `observed`.
    /// `time_samples` is the AFT sample count (0: automatic).
    pub fn new(
        model: &'m Model,
        observed: Vec<usize>,
        time_samples: usize,
    ) -> Result<Self, ModelError> {
        Self::with_period(model, observed, time_samples, 1)
    }

    /// The condensation for responses of `period` fundamental periods (a period-n motion
    /// after period doublings): the fundamental is divided by `period` and the harmonics
    /// multiplied by it, so that the same highest frequency is balanced; the excitations sit
    /// on every `period`-th harmonic. `time_samples` 0 chooses the default for the larger
    /// harmonic count.
    pub fn with_period(
        model: &'m Model,
        observed: Vec<usize>,
        time_samples: usize,
        period: u64,
    ) -> Result<Self, ModelError> {
        if period == 0 {
            return Err(ModelError::input("period", "must be at least 1"));
        }
        // Fundamental: the largest frequency of which every excitation is a whole multiple.
        let mut freqs: Vec<Ratio> = model.meshes.iter().map(|m| m.mesh_frequency).collect();
        for m in &model.meshes {
            freqs.extend(m.eccentricities.iter().map(|e| e.frequency));
        }
        freqs.extend(model.forces.iter().map(|f| f.frequency));
        let common = freqs[1..].iter().fold(freqs[0], |a, &b| a.gcd(b));
        let fundamental = common.times(Ratio::new(1, period));
        let time_samples = time_samples * period as usize;
        let mesh_order: Vec<u64> = model
            .meshes
            .iter()
            .map(|m| m.mesh_frequency.divide_exact(fundamental).unwrap_or(1))
            .collect();
        let max_order = *mesh_order.iter().max().unwrap_or(&1) as usize;
        let harmonics = model.mesh_harmonics * max_order;
        // The documented cap of analysis.harmonics (200) holds for the harmonics balanced over
        // one period of the excitations: a shaft-order excitation makes the fundamental the
        // shaft frequency and multiplies them by the mesh order (10 mesh harmonics of a
        // 25-tooth pinion: 250), at a cost that grows like their square.
        let per_period = harmonics / period as usize;
        if per_period > MAX_BALANCED_HARMONICS {
            let mesh_order_1 = max_order / period as usize;
            let fits = (MAX_BALANCED_HARMONICS / mesh_order_1.max(1)).max(1);
            // Which excitations set so low a fundamental: the meshes' own frequencies (tooth
            // counts that share little) or shaft-order excitations.
            let mesh_common = model.meshes[1..]
                .iter()
                .fold(model.meshes[0].mesh_frequency, |a, m| {
                    a.gcd(m.mesh_frequency)
                });
            let message = if model.meshes.len() > 1 && mesh_common == common {
                let list = model
                    .meshes
                    .iter()
                    .map(|m| format!("\"{}\" {:.4}", m.name, m.mesh_frequency.value()))
                    .collect::<Vec<_>>()
                    .join(", ");
                format!(
                    "the excitations need {per_period} harmonics of their common fundamental ({} mesh harmonics x mesh order {mesh_order_1}: the mesh frequencies, {list} x the driver speed, have the common fundamental {:.4} x the driver speed), above the cap of {MAX_BALANCED_HARMONICS}; use at most {fits} mesh harmonics, or tooth counts whose mesh frequencies share a larger common divisor",
                    model.mesh_harmonics,
                    common.value(),
                )
            } else {
                format!(
                    "the excitations need {per_period} harmonics of their common fundamental ({} mesh harmonics x mesh order {mesh_order_1}: the shaft-order excitations make the fundamental {:.4} x the driver speed), above the cap of {MAX_BALANCED_HARMONICS}; use at most {fits} mesh harmonics, or drop or change the shaft-order excitations (eccentricities, unbalances, torque fluctuations) so that their orders share more with the mesh frequency",
                    model.mesh_harmonics,
                    common.value(),
                )
            };
            return Err(ModelError::input("analysis.harmonics", message));
        }
        for f in &freqs {
            let order = f.divide_exact(fundamental).unwrap_or(0) as usize;
            if order > harmonics {
                return Err(ModelError::input(
                    "torque_fluctuations",
                    format!(
                        "an excitation at {} times the driver speed lies above the highest harmonic kept ({} x mesh frequency); raise analysis.harmonics",
                        f.value(),
                        model.mesh_harmonics
                    ),
                ));
            }
        }
        let n = model.dof_count();
        let m = model.meshes.len();
        let statics = StaticSolver::new(model)?;
        let mut rhs = Mat::<f64>::zeros(n, m + 1);
        for (j, mesh) in model.meshes.iter().enumerate() {
            for &(i, c) in &mesh.coupling {
                rhs[(i, j)] += c;
            }
        }
        for i in 0..n {
            rhs[(i, m)] = model.static_force[i];
        }
        let x = statics.solve(&rhs)?;
        let mut alpha0 = vec![cz(0.0); m * m];
        let mut plin0 = vec![cz(0.0); m];
        for (a, mesh) in model.meshes.iter().enumerate() {
            for &(i, c) in &mesh.coupling {
                for b in 0..m {
                    alpha0[a * m + b] += cz(c * x[(i, b)]);
                }
                plin0[a] += cz(c * x[(i, m)]);
            }
        }
        let recovery0 = HarmonicRecovery {
            x_lin: observed.iter().map(|&i| cz(x[(i, m)])).collect(),
            x_w: observed
                .iter()
                .flat_map(|&i| (0..m).map(move |b| (i, b)))
                .map(|(i, b)| cz(x[(i, b)]))
                .collect(),
        };
        // Dof connected to nothing excited or observed (e.g. the free tilt of a rigid gear on
        // plain bearings, whose gyroscopic block is singular at w = W Ip / Id) are left out of
        // the block solves: their response is zero and they would only make D singular.
        let mut kept = Vec::new();
        let mut position = Vec::new();
        let mut bandwidth = Vec::new();
        for sh in &model.shafts {
            let b = &sh.block;
            let n = sh.dofs.len();
            let nonzero = |i: usize, j: usize| {
                [
                    &b.mass,
                    &b.damping,
                    &b.gyroscopic,
                    &b.hysteretic,
                    &b.stiffness,
                ]
                .iter()
                .any(|mat| mat[(i, j)] != 0.0 || mat[(j, i)] != 0.0)
            };
            let mut reached = vec![false; n];
            let mut stack: Vec<usize> = Vec::new();
            let seeds = model
                .meshes
                .iter()
                .flat_map(|mesh| mesh.coupling.iter().map(|&(i, _)| i))
                .chain(model.forces.iter().map(|f| f.dof))
                .chain(observed.iter().copied());
            for g in seeds {
                if sh.dofs.contains(&g) && !reached[g - sh.dofs.start] {
                    reached[g - sh.dofs.start] = true;
                    stack.push(g - sh.dofs.start);
                }
            }
            while let Some(i) = stack.pop() {
                for j in 0..n {
                    if !reached[j] && nonzero(i, j) {
                        reached[j] = true;
                        stack.push(j);
                    }
                }
            }
            let k: Vec<usize> = (0..n).filter(|&i| reached[i]).collect();
            let mut pos = vec![None; n];
            for (a, &i) in k.iter().enumerate() {
                pos[i] = Some(a);
            }
            let mut w = 0;
            for (a, &i) in k.iter().enumerate() {
                for (c, &j) in k.iter().enumerate() {
                    if nonzero(i, j) {
                        w = w.max(a.abs_diff(c));
                    }
                }
            }
            kept.push(k);
            position.push(pos);
            bandwidth.push(w);
        }
        Ok(Condensation {
            kept,
            position,
            bandwidth,
            model,
            observed,
            fundamental,
            harmonics,
            elements: mesh_elements(model, &mesh_order, harmonics),
            mesh_order,
            alpha0,
            plin0,
            recovery0,
            time_samples,
        })
    }

    /// Number of harmonics of the fundamental that are balanced.
    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    /// Fundamental as a multiple of the driver speed.
    pub fn fundamental(&self) -> Ratio {
        self.fundamental
    }

    /// Which harmonic of the fundamental is the first mesh-frequency harmonic of each mesh.
    pub fn mesh_orders(&self) -> &[u64] {
        &self.mesh_order
    }

    /// The non-linear elements of every speed's problem: mesh j on coordinate j, with its
    /// force law and stiffness variation over the fundamental period (the same at every
    /// speed).
    pub fn elements(&self) -> &[NonlinearElement] {
        &self.elements
    }

    /// The observed dof (global indices), in the order of the recovery vectors.
    pub fn observed(&self) -> &[usize] {
        &self.observed
    }

    /// Fundamental (rad/s) at a driver speed (rpm).
    pub fn fundamental_rad_s(&self, speed_rpm: f64) -> f64 {
        Model::reference_speed_rad_s(speed_rpm) * self.fundamental.value()
    }

    /// Condensed problem and recovery data at one driver speed (rpm).
    pub fn at(&self, speed_rpm: f64) -> Result<SpeedPoint, ModelError> {
        let model = self.model;
        let m = model.meshes.len();
        let n_obs = self.observed.len();
        let spin = Model::reference_speed_rad_s(speed_rpm);
        let w0 = self.fundamental_rad_s(speed_rpm);
        let mut receptance = vec![self.alpha0.clone()];
        let mut linear_response = vec![self.plin0.clone()];
        let mut recovery = vec![self.recovery0.clone()];
        let mut excitation = vec![vec![cz(0.0); m]];
        // One set of LU buffers for the m x m inverses of every harmonic (called at every
        // speed of a sweep, tens of thousands of times).
        let mut lu = DenseLu::new(m);
        for k in 1..=self.harmonics {
            let w = k as f64 * w0;
            let order = self.fundamental.times(Ratio::new(k as u64, 1));
            // Kinematic excitation e_j of each mesh coordinate at this harmonic.
            let mut e = vec![cz(0.0); m];
            for (j, mesh) in model.meshes.iter().enumerate() {
                let mo = self.mesh_order[j] as usize;
                if k % mo == 0 {
                    if let Some(ste) = mesh.ste_harmonics_m.get(k / mo - 1) {
                        e[j] -= ste;
                    }
                }
                for ecc in &mesh.eccentricities {
                    if ecc.frequency == order {
                        e[j] += ecc.amplitude_m;
                    }
                }
            }
            let mut alpha_s = vec![cz(0.0); m * m];
            let mut p_free = vec![cz(0.0); m];
            // Full-length structure responses at observed dof.
            let mut xw_obs = vec![cz(0.0); n_obs * m];
            let mut xf_obs = vec![cz(0.0); n_obs];
            for (si, shaft) in model.shafts.iter().enumerate() {
                let r = shaft.dofs.clone();
                let b = &shaft.block;
                let omega_s = shaft.speed_ratio * spin;
                let bw = self.bandwidth[si];
                let kept = &self.kept[si];
                let pos = &self.position[si];
                let ns = kept.len();
                if ns == 0 {
                    continue;
                }
                let d = BandedMatrix::from_dense_fn(ns, bw, bw, |a, c| {
                    let (i, j) = (kept[a], kept[c]);
                    Complex64::new(
                        b.stiffness[(i, j)] - w * w * b.mass[(i, j)],
                        b.hysteretic[(i, j)]
                            + w * (b.damping[(i, j)] + omega_s * b.gyroscopic[(i, j)]),
                    )
                });
                // Right-hand sides, column-major ns x (m + 1): the m mesh vectors, then the forces.
                let mut rhs = vec![cz(0.0); ns * (m + 1)];
                let mut touched = false;
                for (j, mesh) in model.meshes.iter().enumerate() {
                    for &(i, c) in &mesh.coupling {
                        if let Some(a) = r.contains(&i).then(|| pos[i - r.start]).flatten() {
                            rhs[j * ns + a] += c;
                            touched = true;
                        }
                    }
                }
                for f in &model.forces {
                    if f.frequency == order && r.contains(&f.dof) {
                        let scale = if f.unbalance {
                            let ws = model.shafts[f.shaft].speed_ratio * spin;
                            ws * ws
                        } else {
                            1.0
                        };
                        if let Some(a) = pos[f.dof - r.start] {
                            rhs[m * ns + a] += f.amplitude * scale;
                            touched = true;
                        }
                    }
                }
                if !touched {
                    continue;
                }
                let context = || {
                    format!(
                        "dynamic stiffness of shaft \"{}\" at {:.1} Hz",
                        shaft.name,
                        w / (2.0 * std::f64::consts::PI)
                    )
                };
                let lu = BandedLu::factor(d)
                    .map_err(|e| ModelError::numerics(context(), e.to_string()))?;
                if lu.pivot_ratio() < 1e-14 {
                    return Err(ModelError::numerics(
                        context(),
                        "the matrix is singular or nearly so",
                    ));
                }
                lu.solve_many_in_place(&mut rhs, m + 1)
                    .map_err(|e| ModelError::numerics(context(), e.to_string()))?;
                let at = |i: usize, c: usize| {
                    pos[i - r.start]
                        .map(|a| rhs[c * ns + a])
                        .unwrap_or_default()
                };
                for (a, mesh) in model.meshes.iter().enumerate() {
                    for &(i, c) in &mesh.coupling {
                        if r.contains(&i) {
                            for bb in 0..m {
                                alpha_s[a * m + bb] += at(i, bb) * c;
                            }
                            p_free[a] += at(i, m) * c;
                        }
                    }
                }
                for (o, &i) in self.observed.iter().enumerate() {
                    if r.contains(&i) {
                        for bb in 0..m {
                            xw_obs[o * m + bb] = at(i, bb);
                        }
                        xf_obs[o] = at(i, m);
                    }
                }
            }
            let kappa: Vec<Complex64> = model
                .meshes
                .iter()
                .map(|mesh| Complex64::new(mesh.stiffness_n_per_m, w * mesh.damping_n_s_per_m))
                .collect();
            // A = I + alpha_s kappa ; C = I + kappa alpha_s.
            let mut a_mat = alpha_s.clone();
            let mut c_mat = alpha_s.clone();
            for i in 0..m {
                for j in 0..m {
                    a_mat[i * m + j] = alpha_s[i * m + j] * kappa[j];
                    c_mat[i * m + j] = kappa[i] * alpha_s[i * m + j];
                }
                a_mat[i * m + i] += 1.0;
                c_mat[i * m + i] += 1.0;
            }
            let singular = || {
                ModelError::numerics(
                    "mesh condensation",
                    format!("singular coupled receptance at harmonic {k}, {speed_rpm} rpm"),
                )
            };
            let a_inv = invert_small(&mut lu, &a_mat).ok_or_else(singular)?;
            let c_inv = invert_small(&mut lu, &c_mat).ok_or_else(singular)?;
            let alpha = matmul(&a_inv, &alpha_s, m, m, m);
            let drive: Vec<Complex64> = p_free.iter().zip(&e).map(|(a, b)| a + b).collect();
            let plin = matmul(&a_inv, &drive, m, m, 1);
            let xw_tilde = matmul(&xw_obs, &c_inv, n_obs, m, m);
            let kd: Vec<Complex64> = kappa.iter().zip(&drive).map(|(a, b)| a * b).collect();
            let corr = matmul(&xw_tilde, &kd, n_obs, m, 1);
            let x_lin: Vec<Complex64> = xf_obs.iter().zip(&corr).map(|(a, b)| a - b).collect();
            receptance.push(alpha);
            linear_response.push(plin);
            recovery.push(HarmonicRecovery {
                x_lin,
                x_w: xw_tilde,
            });
            excitation.push(e);
        }
        let mut problem = HarmonicProblem::new(
            self.harmonics,
            self.elements.clone(),
            w0,
            receptance,
            linear_response,
        )
        .map_err(|e| match e {
            // Element j is mesh j: name the mesh's field.
            HbError::InvalidElement { element, reason } => {
                ModelError::input(format!("meshes[{element}]"), reason)
            }
            e => ModelError::numerics("harmonic problem", e.to_string()),
        })?;
        if self.time_samples > 0 {
            problem = problem
                .with_time_samples(self.time_samples)
                .map_err(|e| ModelError::input("analysis.time_samples", e.to_string()))?;
        }
        Ok(SpeedPoint {
            speed_rpm,
            problem,
            recovery,
            excitation,
            mesh_orders: self.mesh_order.clone(),
        })
    }
}

/// A speed point is, for the solvers, its condensed problem (so that a stepped sweep can walk
/// on the points themselves and recover every dof as each is solved).
impl std::borrow::Borrow<HarmonicProblem> for SpeedPoint {
    fn borrow(&self) -> &HarmonicProblem {
        &self.problem
    }
}
