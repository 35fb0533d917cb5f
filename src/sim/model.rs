//! Time-domain model of the assembled geared system: the SAME [`Model`] and gear-mesh interface
//! the harmonic-balance sweep uses (no second model), as a first-order system for the
//! integrator of [`super::ode`].
//!
//! State y = [x, v] (length 2n, n = the model's dof). At a constant driver speed Omega:
//!
//! ```text
//!   x' = v
//!   M v' = f_static + f_ext(t) - (C + Omega G + C_mesh) v - (K + K_mesh) x
//!          - sum_j w_j g_j(p_j) - sum_j w_j (k_j e_j(t) + c_j e_j'(t))
//!   p_j  = w_j.x + e_j(t),   e_j = e_ecc,j - e_ste,j                      (thesis eq. 2.44)
//!   g_j(p) = k_j (f_b(p) - p)                                             (mesh::law)
//! ```
//!
//! K_mesh = sum k_j w_j w_j^T and C_mesh = sum c_j w_j w_j^T are the mean mesh stiffness and
//! the mesh damping (`Model::global_matrices`). This is the mesh force F_j = k_j f_b(p_j) +
//! c_j p_j' acting on the structure as -w_j F_j, split exactly as the condensation does it
//! (condense.rs: there the linear mesh force is kappa_j (w_j.x + e_j), kappa = k + i w c,
//! and g is the only non-linear term), so a harmonic-balance solution and a periodic orbit of
//! this system solve the same equations. The excitations are the model's own: the STE as its
//! truncated series e_ste(t) = sum_h Re(E_h exp(i h w_mesh t)) (the harmonics the case asked
//! for, exactly those the harmonic balance sees), the eccentricities Re(A exp(i W t)) and the
//! periodic forces Re(F exp(i W t)) (times the shaft speed squared for an unbalance). t = 0 is
//! phase 0 of the harmonic-balance fundamental, so a harmonic-balance state is a valid initial
//! state ([`initial_state_from_hb`]).
//!
//! Linear part: the FULL model, dense: M^-1 is formed once (LU of `crate::linalg`), and the
//! right-hand side is two dense n x n products (M^-1 (K + K_mesh) and M^-1 (C + Omega G +
//! C_mesh), precomputed). The shipped models have 12-110 dof, where this costs a few
//! microseconds per evaluation; what limits the step is the stiffest mode (bearings), which
//! an explicit method must resolve. [`TimeModelOptions::truncation`] removes them: the kept
//! modes are integrated and the dropped ones answer through their residual flexibility at
//! the meshes (src/sim/truncation.rs; state [q, q'] of the kept modes, p from the algebraic
//! relation solved per dead-zone piece in `mesh_states`).
//!
//! Hysteretic damping: the loss-factor matrix H (i H in the frequency domain) has no
//! time-domain form. [`GearedSystem::new`] therefore refuses a model with a non-zero H;
//! [`GearedSystem::with_options`] with [`Hysteresis::EquivalentViscousAtMeshFrequency`]
//! replaces it by the viscous matrix H / w_mesh (w_mesh: the lowest mesh frequency of the
//! model at this speed, rad/s; with one mesh, its mesh frequency), which equals i H at that
//! mesh fundamental and over-damps harmonic h by
//! the factor h: an explicit approximation, so the two solvers then no longer solve the same
//! equations.
//!
//! Events: for each mesh with b > 0 the surfaces p_j - b_j and p_j + b_j (the kinks of the dead
//! zone), so that contact changes are located (two events per such mesh, in mesh order:
//! p_j - b_j first). A mesh with b = 0 has no kink and no event.
//!
//! [`steady_state`]: integrate a number of fundamental periods, discard them as the transient,
//! keep more, and report the extreme mesh forces and whether consecutive kept periods repeat
//! (period-1 test on the maximum force of each period).

use faer::Mat;
use num_complex::Complex64;
use std::f64::consts::PI;

use super::ode::{Dopri5, OdeError, OdeSystem, Sample, Stats, Tolerances};
use super::truncation::Truncation;
use crate::condense::Condensation;
use crate::elements::bearing::RadialClearance;
use crate::error::ModelError;
use crate::hb::fourier;
use crate::linalg::RealLu;
use crate::mesh::law::MeshForce;
use crate::modal::StaticSolver;
use crate::model::Model;
use crate::ratio::Ratio;
use crate::reduced::ReducedModel;
use std::sync::Arc;

/// How the loss-factor matrix H is treated in the time domain (see module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Hysteresis {
    /// A model with a non-zero H is an error (default).
    #[default]
    Reject,
    /// Replace i H by the viscous damping H / w_mesh (w_mesh: the lowest mesh frequency of
    /// the model, rad/s).
    EquivalentViscousAtMeshFrequency,
    /// Replace i H by the viscous damping that gives every undamped mode i its own
    /// hysteretic modal damping: C_h = M Phi diag(h_i / w_i) Phi^T M, h_i = phi_i^T H phi_i
    /// (mass-normalised modes of K + K_mesh), so zeta_i = h_i / (2 w_i^2) = eta / 2 for a
    /// uniform loss factor at every mode, low drive-train modes included (rigid modes get none).
    EquivalentViscousPerMode,
}

/// Options of [`GearedSystem::with_options`].
#[derive(Debug, Clone, Default)]
pub struct TimeModelOptions {
    pub hysteresis: Hysteresis,
    /// Integrate the reduced model (kept modes plus static corrections, src/reduced.rs)
    /// instead of the full one: the stiff modes that set an explicit step on a finite-element
    /// model with stiff bearings are then quasi-static. Its loss factor is always the per-mode
    /// equivalent viscous damping (the reduced model carries it).
    pub reduced: Option<Arc<ReducedModel>>,
    /// Integrate the kept modes of this modal truncation, the modes above its cutoff
    /// answering quasi-statically through their residual flexibility at the meshes
    /// (src/sim/truncation.rs): the step is set by accuracy at the mesh harmonics, not by
    /// the stiff bearing modes. The loss factor follows `hysteresis`, projected on the modes.
    pub truncation: Option<Arc<Truncation>>,
}

/// Errors of the time-domain analyses.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("time integration at {speed_rpm} rpm: {source}")]
    Ode { speed_rpm: f64, source: OdeError },
}

impl TimeClearance {
    /// [ux, uy] (m) of the journal at the system coordinates `x`.
    fn displacement_m(&self, x: &[f64]) -> [f64; 2] {
        let along = |w: &[(usize, f64)]| w.iter().map(|&(i, c)| c * x[i]).sum::<f64>();
        [along(&self.coupling[0]), along(&self.coupling[1])]
    }
}

/// One mesh as the time-domain model needs it.
#[derive(Debug, Clone)]
pub(super) struct TimeMesh {
    /// dp/dx as (dof, coefficient).
    pub(super) coupling: Vec<(usize, f64)>,
    /// M^-1 w (length n).
    pub(super) minv_w: Vec<f64>,
    /// Law, mesh damping and the damping switched off inside the backlash.
    pub(super) force: MeshForce,
    /// Frequency of the STE's first harmonic (rad/s) at this speed: the mesh frequency, or
    /// the hunting frequency of a hunting-cycle record.
    pub(super) mesh_rad_s: f64,
    /// STE harmonics E_1..E_H (m).
    pub(super) ste_m: Vec<Complex64>,
    /// Harmonics K_1..K_H of k(t) - k_h at the mesh frequency (N/m); empty: constant.
    pub(super) stiffness_variation_n_per_m: Vec<Complex64>,
    /// Eccentricities: (frequency rad/s, complex amplitude m).
    pub(super) eccentricities: Vec<(f64, Complex64)>,
}

/// A bearing in radial clearance as the time-domain model needs it: the journal's ux and uy
/// in the system's coordinates and the clearance's correction force g(u) =
/// F(u) - k u ([`RadialClearance`]) applied through M^-1. No event surfaces: g is continuous
/// (only its slope jumps at |u| = c), and the step-size control resolves the kink.
#[derive(Debug, Clone)]
pub(super) struct TimeClearance {
    /// ux and uy as (coordinate, coefficient) pairs.
    coupling: [Vec<(usize, f64)>; 2],
    /// M^-1 e_x and M^-1 e_y (length n).
    minv: [Vec<f64>; 2],
    law: RadialClearance,
}

/// A periodic force, already turned into an acceleration pattern.
#[derive(Debug, Clone)]
pub(super) struct TimeForce {
    pub(super) omega_rad_s: f64,
    /// Complex amplitude (N or N m; unbalance already times the shaft speed squared).
    pub(super) amplitude: Complex64,
    /// Column of M^-1 at the loaded dof.
    pub(super) minv_col: Vec<f64>,
}

/// The geared system at one constant driver speed as an [`OdeSystem`] (state [x, v]).
#[derive(Debug, Clone)]
pub struct GearedSystem {
    pub(super) n: usize,
    pub(super) speed_rpm: f64,
    /// Fundamental of the periodic response (rad/s): the common frequency of every excitation.
    pub(super) fundamental_rad_s: f64,
    /// M^-1 (K + K_mesh), row-major n x n.
    pub(super) stiffness_acc: Vec<f64>,
    /// M^-1 (C + C_mesh + Omega G [+ H / w_mesh]), row-major n x n.
    pub(super) damping_acc: Vec<f64>,
    /// M^-1 f_static.
    pub(super) static_acc: Vec<f64>,
    pub(super) meshes: Vec<TimeMesh>,
    /// Bearings in radial clearance.
    pub(super) clearances: Vec<TimeClearance>,
    pub(super) forces: Vec<TimeForce>,
    /// Event surfaces: (mesh, offset), g = p_mesh - offset.
    pub(super) events: Vec<(usize, f64)>,
    /// Static loads W_j (N).
    pub(super) static_loads_n: Vec<f64>,
    /// For a reduced model: the projection M V of full states onto its coordinates, and the
    /// absolute tolerance of a coordinate (per unit of the mesh deflection scale).
    pub(super) reduction: Option<Arc<ReducedModel>>,
    /// For a modal truncation: the residual flexibility at the meshes (see [`TimeResidual`]).
    pub(super) residual: Option<TimeResidual>,
}

/// Largest number of meshes of a truncated model: the algebraic mesh relation is solved on
/// the stack (fixed arrays), allocation-free at every right-hand side.
pub const MAX_TRUNCATED_MESHES: usize = 8;

/// The quasi-static part of a truncated model at the meshes (src/sim/truncation.rs):
/// p_j = w_j.Phi q + e_j + static_p_j + sum_f force_p[f][j] s_f(t) - sum_k A_jk z_k.
#[derive(Debug, Clone)]
pub(super) struct TimeResidual {
    pub(super) basis: Arc<Truncation>,
    /// A_jk = w_j.R w_k (m/N), row-major m x m.
    pub(super) flexibility: Vec<f64>,
    /// w_j.R f_static (m).
    pub(super) static_p: Vec<f64>,
    /// w_j.R u_f (m/N) per periodic force f (unit load), then per mesh j.
    pub(super) force_p: Vec<Vec<f64>>,
}

/// Piece of the dead zone at p: 0 below -b, 1 inside the gap, 2 above b (b = 0: always 2,
/// the linear law).
fn piece(p: f64, b: f64) -> usize {
    if p > b || b == 0.0 {
        2
    } else if p < -b {
        0
    } else {
        1
    }
}

/// Slope and offset of z~(p) = (k + dk) f_b(p) - k p on a piece: z~ = s p + c.
fn piece_line(piece: usize, k: f64, dk: f64, b: f64) -> (f64, f64) {
    match piece {
        0 => (dk, (k + dk) * b),
        1 => (-k, 0.0),
        _ => (dk, -(k + dk) * b),
    }
}

/// Solves the m x m system `a x = rhs` in place (row-major `a`, overwritten; partial
/// pivoting). m <= MAX_TRUNCATED_MESHES; I + A S with small A is far from singular.
fn solve_small(m: usize, a: &mut [f64], rhs: &mut [f64]) {
    for c in 0..m {
        let piv = (c..m)
            .max_by(|&i, &j| a[i * m + c].abs().total_cmp(&a[j * m + c].abs()))
            .unwrap_or(c);
        if piv != c {
            for k in 0..m {
                a.swap(c * m + k, piv * m + k);
            }
            rhs.swap(c, piv);
        }
        let d = a[c * m + c];
        for i in c + 1..m {
            let f = a[i * m + c] / d;
            if f != 0.0 {
                for k in c..m {
                    a[i * m + k] -= f * a[c * m + k];
                }
                rhs[i] -= f * rhs[c];
            }
        }
    }
    for c in (0..m).rev() {
        let mut s = rhs[c];
        for k in c + 1..m {
            s -= a[c * m + k] * rhs[k];
        }
        rhs[c] = s / a[c * m + c];
    }
}

/// Displacement scale of the absolute tolerances of a plain rotor, which has no static mesh
/// deflection to scale by: 1 um, below what is read of an unbalance response (m).
pub const PLAIN_ROTOR_SCALE_M: f64 = 1e-6;
/// Lever arm turning [`PLAIN_ROTOR_SCALE_M`] into the rotation scale of a plain rotor (m).
pub const PLAIN_ROTOR_LEVER_M: f64 = 0.01;

/// Fundamental of a model as a multiple of the driver speed: the largest frequency of which
/// every excitation (mesh, eccentricity, periodic force) is a whole multiple.
fn fundamental_ratio(model: &Model) -> Ratio {
    let mut freqs: Vec<Ratio> = model.meshes.iter().map(|m| m.mesh_frequency).collect();
    for m in &model.meshes {
        freqs.extend(m.eccentricities.iter().map(|e| e.frequency));
        freqs.push(m.record_frequency());
    }
    freqs.extend(model.forces.iter().map(|f| f.frequency));
    freqs[1..].iter().fold(freqs[0], |a, &b| a.gcd(b))
}

/// What every time-domain model needs: a finite speed > 0 and an excitation (a mesh or a
/// periodic force).
fn check_speed_and_meshes(model: &Model, speed_rpm: f64) -> Result<(), ModelError> {
    if !(speed_rpm.is_finite() && speed_rpm > 0.0) {
        return Err(ModelError::input(
            "speed_rpm",
            format!("the time-domain model needs a finite speed > 0 rpm, got {speed_rpm}"),
        ));
    }
    // A plain rotor (no mesh) is integrated like any other model; something periodic must set
    // its fundamental (an unbalance, a torque fluctuation).
    if model.meshes.is_empty() && model.forces.is_empty() {
        return Err(ModelError::input(
            "meshes",
            "the model has no gear mesh and no periodic force (unbalance, torque fluctuation): nothing excites it, so there is no steady state to integrate",
        ));
    }
    Ok(())
}

fn mat_to_row_major(a: &Mat<f64>) -> Vec<f64> {
    let (r, c) = (a.nrows(), a.ncols());
    let mut out = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            out.push(a[(i, j)]);
        }
    }
    out
}

impl GearedSystem {
    /// The model at driver speed `speed_rpm` (> 0). Refuses a model with hysteretic damping
    /// (a non-zero loss factor): see [`GearedSystem::with_options`].
    pub fn new(model: &Model, speed_rpm: f64) -> Result<Self, ModelError> {
        Self::with_options(model, speed_rpm, &TimeModelOptions::default())
    }

    /// The model at driver speed `speed_rpm` (> 0) with explicit options.
    pub fn with_options(
        model: &Model,
        speed_rpm: f64,
        opts: &TimeModelOptions,
    ) -> Result<Self, ModelError> {
        check_speed_and_meshes(model, speed_rpm)?;
        if let Some(red) = &opts.reduced {
            if opts.truncation.is_some() {
                return Err(ModelError::input(
                    "time-domain model",
                    "a reduced model and a modal truncation were both asked for: choose one",
                ));
            }
            return Self::reduced(model, red.clone(), speed_rpm);
        }
        let n = model.dof_count();
        let spin = Model::reference_speed_rad_s(speed_rpm);
        let g = model.global_matrices(spin);
        let h_max = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .fold(0.0f64, |a, (i, j)| a.max(g.hysteretic[(i, j)].abs()));
        // The lowest mesh frequency: i H is matched there (with several meshes the faster
        // ones are over-damped by their frequency ratio, as higher harmonics are).
        let mesh_rad_s = model
            .meshes
            .iter()
            .map(|m| m.mesh_frequency.value() * spin)
            .fold(f64::INFINITY, f64::min);
        let mut damping = &g.damping + &g.gyroscopic;
        if h_max > 0.0 {
            match opts.hysteresis {
                Hysteresis::Reject => {
                    return Err(ModelError::input(
                        "materials.loss_factor",
                        "the model has hysteretic damping (a non-zero loss factor), which has no time-domain form; set the loss factor to 0 (use viscous_damping_s) or choose Hysteresis::EquivalentViscousAtMeshFrequency",
                    ))
                }
                Hysteresis::EquivalentViscousAtMeshFrequency => {
                    let s = 1.0 / mesh_rad_s;
                    damping = Mat::from_fn(n, n, |i, j| damping[(i, j)] + s * g.hysteretic[(i, j)]);
                }
                Hysteresis::EquivalentViscousPerMode => {
                    let ch = crate::modal::ElasticModes::new(model)?.hysteretic_equivalent_damping();
                    damping = &damping + &ch;
                }
            }
        }
        let k_total = &g.stiffness + &g.mesh_stiffness;
        if let Some(tr) = &opts.truncation {
            return Self::truncated(model, Arc::clone(tr), speed_rpm, &k_total, &damping);
        }
        let lu = RealLu::new(&g.mass, "mass matrix (time-domain model)")?;
        let minv = lu.inverse();
        let stiffness_acc = mat_to_row_major(&(&minv * &k_total));
        let damping_acc = mat_to_row_major(&(&minv * &damping));
        let mesh_couplings: Vec<Vec<f64>> = model
            .meshes
            .iter()
            .map(|m| {
                let mut w = vec![0.0; n];
                for &(i, c) in &m.coupling {
                    w[i] += c;
                }
                w
            })
            .collect();
        let unit = |dof: usize| {
            let mut v = vec![0.0; n];
            v[dof] = 1.0;
            v
        };
        let force_vectors: Vec<Vec<f64>> = model.forces.iter().map(|f| unit(f.dof)).collect();
        let clearance_couplings: Vec<Vec<f64>> = model
            .clearance_bearings()
            .flat_map(|(_, b, _)| [unit(b.dof_x), unit(b.dof_y)])
            .collect();
        Self::from_parts(
            model,
            speed_rpm,
            &minv,
            (stiffness_acc, damping_acc),
            &model.static_force,
            (&mesh_couplings, &clearance_couplings),
            &force_vectors,
            None,
        )
    }

    /// The reduced model at driver speed `speed_rpm`: state [q, q'] of the reduced
    /// coordinates, the same meshes (their coupling vectors reduced), forces and events.
    pub fn reduced(
        model: &Model,
        red: Arc<ReducedModel>,
        speed_rpm: f64,
    ) -> Result<Self, ModelError> {
        check_speed_and_meshes(model, speed_rpm)?;
        let spin = Model::reference_speed_rad_s(speed_rpm);
        let minv = RealLu::new(&red.mass, "reduced mass matrix (time-domain model)")?.inverse();
        let stiffness_acc = mat_to_row_major(&(&minv * &red.stiffness));
        let damping_acc = mat_to_row_major(&(&minv * &red.damping_at(spin)));
        Self::from_parts(
            model,
            speed_rpm,
            &minv,
            (stiffness_acc, damping_acc),
            &red.static_force,
            (&red.mesh_coupling, &red.clearance_coupling),
            &red.force_vectors,
            Some(Arc::clone(&red)),
        )
    }

    /// The modal truncation `tr` at driver speed `speed_rpm`: state [q, q'] of the kept
    /// modes, K_r = Phi^T K_total Phi, D = Phi^T `damping` Phi (the full model's damping,
    /// gyroscopic and loss-factor treatment), and the residual flexibility at the meshes.
    fn truncated(
        model: &Model,
        tr: Arc<Truncation>,
        speed_rpm: f64,
        k_total: &Mat<f64>,
        damping: &Mat<f64>,
    ) -> Result<Self, ModelError> {
        if model.bearings.iter().any(|b| b.clearance.is_some()) {
            return Err(ModelError::input(
                "time-domain model",
                "the modal truncation (--truncated) does not model bearings in radial clearance: use the full or the reduced model",
            ));
        }
        let m = model.meshes.len();
        if m > MAX_TRUNCATED_MESHES {
            return Err(ModelError::input(
                "meshes",
                format!(
                    "the modal truncation handles at most {MAX_TRUNCATED_MESHES} meshes, the model has {m}: use the full model"
                ),
            ));
        }
        if tr.shapes.nrows() != model.dof_count() {
            return Err(ModelError::input(
                "truncation",
                "the modal truncation was built for another model",
            ));
        }
        let r = tr.dimension();
        if r == 0 {
            return Err(ModelError::input(
                "truncation cutoff",
                "no elastic mode lies below the cutoff: raise it",
            ));
        }
        let phi = &tr.shapes;
        let project = |a: &Mat<f64>| mat_to_row_major(&(phi.transpose() * a * phi));
        let reduce = |u: &[f64]| -> Vec<f64> {
            (0..r)
                .map(|c| (0..u.len()).map(|i| phi[(i, c)] * u[i]).sum())
                .collect()
        };
        let n = model.dof_count();
        let mesh_couplings: Vec<Vec<f64>> = model
            .meshes
            .iter()
            .map(|mm| {
                let mut w = vec![0.0; n];
                for &(i, c) in &mm.coupling {
                    w[i] += c;
                }
                reduce(&w)
            })
            .collect();
        let force_vectors: Vec<Vec<f64>> = model
            .forces
            .iter()
            .map(|f| {
                let mut u = vec![0.0; n];
                u[f.dof] = 1.0;
                reduce(&u)
            })
            .collect();
        let at_meshes = |x: &[f64]| -> Vec<f64> {
            model
                .meshes
                .iter()
                .map(|mm| mm.coupling.iter().map(|&(i, c)| c * x[i]).sum())
                .collect()
        };
        let residual = TimeResidual {
            flexibility: tr.mesh_flexibility(model),
            static_p: at_meshes(&tr.residual_static),
            force_p: tr.residual_force.iter().map(|x| at_meshes(x)).collect(),
            basis: Arc::clone(&tr),
        };
        if let Some(v) = residual
            .flexibility
            .iter()
            .chain(&residual.static_p)
            .chain(residual.force_p.iter().flatten())
            .find(|v| !v.is_finite())
        {
            return Err(ModelError::numerics(
                "truncated time-domain model",
                format!("non-finite residual flexibility at the meshes ({v})"),
            ));
        }
        let identity = Mat::<f64>::identity(r, r);
        let mut sys = Self::from_parts(
            model,
            speed_rpm,
            &identity,
            (project(k_total), project(damping)),
            &reduce(&model.static_force),
            (&mesh_couplings, &[]),
            &force_vectors,
            None,
        )?;
        sys.residual = Some(residual);
        Ok(sys)
    }

    /// What the full and the reduced model share: meshes, forces, events and the static load
    /// from the coupling and force vectors in the system's own coordinates (dense), and the
    /// check that M^-1 K, M^-1 C and M^-1 f are finite.
    #[allow(clippy::too_many_arguments)]
    fn from_parts(
        model: &Model,
        speed_rpm: f64,
        minv: &Mat<f64>,
        (stiffness_acc, damping_acc): (Vec<f64>, Vec<f64>),
        static_force: &[f64],
        (mesh_couplings, clearance_couplings): (&[Vec<f64>], &[Vec<f64>]),
        force_vectors: &[Vec<f64>],
        reduction: Option<Arc<ReducedModel>>,
    ) -> Result<Self, ModelError> {
        let n = minv.nrows();
        let spin = Model::reference_speed_rad_s(speed_rpm);
        let minv_vec = |v: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| (0..n).map(|j| minv[(i, j)] * v[j]).sum())
                .collect()
        };
        let mut meshes = Vec::new();
        let mut events = Vec::new();
        for (j, (m, w)) in model.meshes.iter().zip(mesh_couplings).enumerate() {
            if m.half_backlash_m > 0.0 {
                events.push((j, m.half_backlash_m));
                events.push((j, -m.half_backlash_m));
            }
            meshes.push(TimeMesh {
                coupling: w
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| **c != 0.0)
                    .map(|(i, &c)| (i, c))
                    .collect(),
                minv_w: minv_vec(w),
                force: m.force(),
                // The STE's first harmonic: the mesh frequency, or the hunting frequency.
                mesh_rad_s: m.record_frequency().value() * spin,
                ste_m: m.ste_harmonics_m.clone(),
                stiffness_variation_n_per_m: if m.has_varying_stiffness() {
                    m.stiffness_variation_n_per_m.clone()
                } else {
                    Vec::new()
                },
                eccentricities: m
                    .eccentricities
                    .iter()
                    .map(|e| (e.frequency.value() * spin, e.amplitude_m))
                    .collect(),
            });
        }
        let sparse = |w: &[f64]| -> Vec<(usize, f64)> {
            w.iter()
                .enumerate()
                .filter(|(_, c)| **c != 0.0)
                .map(|(i, &c)| (i, c))
                .collect()
        };
        let clearances = model
            .clearance_bearings()
            .map(|(_, _, law)| law)
            .zip(clearance_couplings.chunks(2))
            .map(|(law, pair)| TimeClearance {
                coupling: [sparse(&pair[0]), sparse(&pair[1])],
                minv: [minv_vec(&pair[0]), minv_vec(&pair[1])],
                law,
            })
            .collect();
        let forces = model
            .forces
            .iter()
            .zip(force_vectors)
            .map(|(f, v)| {
                let scale = if f.unbalance {
                    let ws = model.shafts[f.shaft].speed_ratio * spin;
                    ws * ws
                } else {
                    1.0
                };
                TimeForce {
                    omega_rad_s: f.frequency.value() * spin,
                    amplitude: f.amplitude * scale,
                    minv_col: minv_vec(v),
                }
            })
            .collect();
        let what = if reduction.is_some() {
            "reduced time-domain model"
        } else {
            "time-domain model"
        };
        let sys = GearedSystem {
            n,
            speed_rpm,
            fundamental_rad_s: fundamental_ratio(model).value() * spin,
            stiffness_acc,
            damping_acc,
            static_acc: minv_vec(static_force),
            meshes,
            clearances,
            forces,
            events,
            static_loads_n: model.meshes.iter().map(|m| m.static_load_n).collect(),
            reduction,
            residual: None,
        };
        if let Some(i) = sys
            .stiffness_acc
            .iter()
            .chain(&sys.damping_acc)
            .chain(&sys.static_acc)
            .position(|v| !v.is_finite())
        {
            return Err(ModelError::numerics(
                what,
                format!("non-finite entry {i} in M^-1 K, M^-1 C or M^-1 f"),
            ));
        }
        Ok(sys)
    }

    /// A full state [x, v] of the model as a state of this system: itself for the full
    /// model, its projection for a reduced one (a state of this system's own size passes).
    pub fn state_of(&self, y: Vec<f64>) -> Vec<f64> {
        if y.len() == 2 * self.n {
            return y;
        }
        match (&self.reduction, &self.residual) {
            (Some(red), _) => red.project_state(&y),
            (None, Some(res)) => res.basis.project_state(&y),
            (None, None) => y,
        }
    }

    /// Tolerances of this system at `relative` (see [`Self::suggested_tolerances`]): for a
    /// reduced model the coordinates are scaled so that the absolute error of the mesh
    /// displacement stays `relative` times the static mesh deflection.
    pub fn tolerances(&self, model: &Model, relative: f64) -> Tolerances {
        let mut tol = Self::suggested_tolerances(model, self.speed_rpm, relative);
        if self.reduction.is_some() || self.residual.is_some() {
            let d = tol.absolute / relative;
            let largest = self
                .meshes
                .iter()
                .flat_map(|m| m.coupling.iter().map(|c| c.1.abs()))
                .fold(0.0f64, f64::max)
                .max(1e-300);
            let q = relative * d / largest;
            let w = self.fundamental_rad_s;
            let r = self.n;
            tol.absolute_per_component =
                Some((0..2 * r).map(|i| if i < r { q } else { q * w }).collect());
        }
        tol
    }

    /// Number of structural dof n (the state has 2n components).
    pub fn dof_count(&self) -> usize {
        self.n
    }

    /// Displacement (m or rad) of global dof `dof` in state `y`: known directly for the full
    /// model; None for a reduced model or a modal truncation (whose coordinates are modal).
    pub fn displacement(&self, y: &[f64], dof: usize) -> Option<f64> {
        match (&self.reduction, &self.residual) {
            (None, None) => y.get(dof).copied(),
            _ => None,
        }
    }

    /// Journal displacement [ux, uy] (m) of every bearing in radial clearance (bearing order)
    /// at state `y` (this system's own state).
    pub fn clearance_displacements_m(&self, y: &[f64]) -> Vec<[f64; 2]> {
        self.clearances
            .iter()
            .map(|cl| cl.displacement_m(&y[..self.n]))
            .collect()
    }

    /// Elastic force F(u) (N) of every bearing in radial clearance (bearing order) at state
    /// `y` (this system's own state).
    pub fn clearance_forces_n(&self, y: &[f64]) -> Vec<[f64; 2]> {
        self.clearances
            .iter()
            .map(|cl| {
                let [ux, uy] = cl.displacement_m(&y[..self.n]);
                cl.law.force_n(ux, uy)
            })
            .collect()
    }

    /// Number of meshes.
    pub fn mesh_count(&self) -> usize {
        self.meshes.len()
    }

    /// Driver speed (rpm).
    pub fn speed_rpm(&self) -> f64 {
        self.speed_rpm
    }

    /// Fundamental of the periodic response (rad/s): the mesh frequency, or the common
    /// frequency of mesh and shaft excitations when the model has eccentricity, unbalance or
    /// shaft-order torques (as the harmonic balance's fundamental).
    pub fn fundamental_rad_s(&self) -> f64 {
        self.fundamental_rad_s
    }

    /// Period of the fundamental (s).
    pub fn period_s(&self) -> f64 {
        2.0 * PI / self.fundamental_rad_s
    }

    /// Static loads W_j of the meshes (N).
    pub fn static_loads_n(&self) -> &[f64] {
        &self.static_loads_n
    }

    /// Kinematic excitation e_j(t) = e_ecc - e_ste and its derivative (m, m/s) of mesh `j`.
    pub(super) fn excitation(&self, j: usize, t: f64) -> (f64, f64) {
        let m = &self.meshes[j];
        let z = Complex64::from_polar(1.0, m.mesh_rad_s * t);
        let mut zh = z;
        let (mut e, mut de) = (0.0, 0.0);
        for (h, eh) in m.ste_m.iter().enumerate() {
            let term = eh * zh;
            let hw = (h + 1) as f64 * m.mesh_rad_s;
            e -= term.re;
            // d/dt Re(E z^h) = Re(i h w E z^h) = -h w Im(E z^h).
            de += hw * term.im;
            zh *= z;
        }
        for &(w, a) in &m.eccentricities {
            let term = a * Complex64::from_polar(1.0, w * t);
            e += term.re;
            de -= w * term.im;
        }
        (e, de)
    }

    /// Second derivative e_j'' (m/s^2) of the kinematic excitation of mesh `j`.
    fn excitation_acceleration(&self, j: usize, t: f64) -> f64 {
        let m = &self.meshes[j];
        let z = Complex64::from_polar(1.0, m.mesh_rad_s * t);
        let mut zh = z;
        let mut dde = 0.0;
        for (h, eh) in m.ste_m.iter().enumerate() {
            let hw = (h + 1) as f64 * m.mesh_rad_s;
            // d2/dt2 of -Re(E z^h) = h^2 w^2 Re(E z^h).
            dde += hw * hw * (eh * zh).re;
            zh *= z;
        }
        for &(w, a) in &m.eccentricities {
            dde -= w * w * (a * Complex64::from_polar(1.0, w * t)).re;
        }
        dde
    }

    /// d/dt dk_j(t) (N/m/s) of mesh j.
    fn stiffness_variation_rate(&self, j: usize, t_s: f64) -> f64 {
        let m = &self.meshes[j];
        let z = Complex64::from_polar(1.0, m.mesh_rad_s * t_s);
        let mut zh = z;
        let mut rate = 0.0;
        for (h, k) in m.stiffness_variation_n_per_m.iter().enumerate() {
            rate -= (h + 1) as f64 * m.mesh_rad_s * (k * zh).im;
            zh *= z;
        }
        rate
    }

    /// p_j and p_j' of every mesh into `p`, `dp` (length: mesh count). The full and reduced
    /// models: p = w.x + e. A truncated model solves the algebraic relation of
    /// src/sim/truncation.rs exactly (piece by piece of the dead zone) and adds to p' the
    /// rate of the residual part when `rate` is true; otherwise `dp` is the kept modes' part
    /// of p' (w.Phi q' + e'), the velocity the mesh damper acts on in that model.
    pub(super) fn mesh_states(&self, y: &[f64], t: f64, p: &mut [f64], dp: &mut [f64], rate: bool) {
        let n = self.n;
        let m = self.meshes.len();
        let mut de_buf = [0.0; MAX_TRUNCATED_MESHES];
        for (j, mesh) in self.meshes.iter().enumerate() {
            let (e, de) = self.excitation(j, t);
            let (mut pj, mut dpj) = (e, de);
            for &(i, c) in &mesh.coupling {
                pj += c * y[i];
                dpj += c * y[n + i];
            }
            p[j] = pj;
            dp[j] = dpj;
            if j < MAX_TRUNCATED_MESHES {
                de_buf[j] = de;
            }
        }
        let Some(res) = &self.residual else {
            return;
        };
        // Explicit part a_j and its rate: static and periodic loads through R, minus the
        // residual response to the excitation terms k e + c e' of every mesh.
        let mut a = [0.0; MAX_TRUNCATED_MESHES];
        let mut da = [0.0; MAX_TRUNCATED_MESHES];
        let mut kk = [0.0; MAX_TRUNCATED_MESHES];
        let mut dk = [0.0; MAX_TRUNCATED_MESHES];
        let mut bb = [0.0; MAX_TRUNCATED_MESHES];
        let mut zx = [0.0; MAX_TRUNCATED_MESHES];
        let mut dzx = [0.0; MAX_TRUNCATED_MESHES];
        for j in 0..m {
            let mesh = &self.meshes[j];
            let (e, de) = (p[j] - self.modal_dte(j, y), de_buf[j]);
            let k = mesh.force.law.stiffness_n_per_m();
            let c = mesh.force.damping_n_s_per_m;
            kk[j] = k;
            bb[j] = mesh.force.law.half_backlash_m();
            dk[j] = self.stiffness_variation_n_per_m(j, t);
            zx[j] = k * e + c * de;
            if rate {
                dzx[j] = k * de + c * self.excitation_acceleration(j, t);
            }
            a[j] = p[j] + res.static_p[j];
            da[j] = dp[j];
        }
        for (f, fp) in self.forces.iter().zip(&res.force_p) {
            let z = f.amplitude * Complex64::from_polar(1.0, f.omega_rad_s * t);
            let (s, ds) = (z.re, -f.omega_rad_s * z.im);
            for j in 0..m {
                a[j] += fp[j] * s;
                da[j] += fp[j] * ds;
            }
        }
        let fl = &res.flexibility;
        for j in 0..m {
            for k in 0..m {
                a[j] -= fl[j * m + k] * zx[k];
                da[j] -= fl[j * m + k] * dzx[k];
            }
        }
        // p + A z~(p) = a, z~ = (k + dk) f_b(p) - k p piecewise linear: on a guessed piece
        // per mesh the relation is linear; solve, re-read the pieces, repeat (one mesh: at
        // most three tries, the left side being monotone in p). A multi-mesh cycle falls
        // back to the fixed point p <- a - A z~(p), a contraction (Truncation::new checks
        // that sum_k |A_jk| k_k <= 1/2).
        let mut pieces = [2usize; MAX_TRUNCATED_MESHES];
        for j in 0..m {
            pieces[j] = piece(a[j], bb[j]);
        }
        let mut mat = [0.0; MAX_TRUNCATED_MESHES * MAX_TRUNCATED_MESHES];
        let mut sol = [0.0; MAX_TRUNCATED_MESHES];
        let mut slope = [0.0; MAX_TRUNCATED_MESHES];
        let mut solved = false;
        for _ in 0..3 * m + 3 {
            let mut off = [0.0; MAX_TRUNCATED_MESHES];
            for j in 0..m {
                (slope[j], off[j]) = piece_line(pieces[j], kk[j], dk[j], bb[j]);
            }
            for j in 0..m {
                sol[j] = a[j];
                for k in 0..m {
                    mat[j * m + k] = fl[j * m + k] * slope[k] + if j == k { 1.0 } else { 0.0 };
                    sol[j] -= fl[j * m + k] * off[k];
                }
            }
            solve_small(m, &mut mat[..m * m], &mut sol[..m]);
            let mut same = true;
            for j in 0..m {
                let pc = piece(sol[j], bb[j]);
                // A solution on the edge of its piece (p = +-b) belongs to both.
                if pc != pieces[j] && (sol[j].abs() - bb[j]).abs() > 1e-14 * bb[j].max(1e-300) {
                    pieces[j] = pc;
                    same = false;
                }
            }
            if same {
                solved = true;
                break;
            }
        }
        if !solved {
            sol[..m].copy_from_slice(&a[..m]);
            for _ in 0..200 {
                let mut next = [0.0; MAX_TRUNCATED_MESHES];
                for j in 0..m {
                    next[j] = a[j];
                    for k in 0..m {
                        let mesh = &self.meshes[k].force;
                        let zt = mesh.elastic_force_n(sol[k], dk[k]) - kk[k] * sol[k];
                        next[j] -= fl[j * m + k] * zt;
                    }
                }
                sol[..m].copy_from_slice(&next[..m]);
            }
            for j in 0..m {
                pieces[j] = piece(sol[j], bb[j]);
                slope[j] = piece_line(pieces[j], kk[j], dk[j], bb[j]).0;
            }
        }
        p[..m].copy_from_slice(&sol[..m]);
        if !rate {
            return;
        }
        // Rate: (I + A S) p' = a' - A dk' f_b(p), S = dz~/dp on the solution's pieces.
        let mut rate = [0.0; MAX_TRUNCATED_MESHES];
        for j in 0..m {
            rate[j] = da[j];
            for k in 0..m {
                let ddk = if self.meshes[k].stiffness_variation_n_per_m.is_empty() {
                    0.0
                } else {
                    self.stiffness_variation_rate(k, t)
                        * self.meshes[k].force.law.dead_zone_m(sol[k])
                };
                rate[j] -= fl[j * m + k] * ddk;
                mat[j * m + k] = fl[j * m + k] * slope[k] + if j == k { 1.0 } else { 0.0 };
            }
        }
        solve_small(m, &mut mat[..m * m], &mut rate[..m]);
        dp[..m].copy_from_slice(&rate[..m]);
    }

    /// w_j.x of the system's own coordinates (the kept modes' part of the DTE for a
    /// truncated model).
    fn modal_dte(&self, j: usize, y: &[f64]) -> f64 {
        self.meshes[j].coupling.iter().map(|&(i, c)| c * y[i]).sum()
    }

    fn mesh_p(&self, j: usize, y: &[f64], t: f64) -> (f64, f64) {
        if self.residual.is_some() {
            let mut p = [0.0; MAX_TRUNCATED_MESHES];
            let mut dp = [0.0; MAX_TRUNCATED_MESHES];
            let m = self.meshes.len();
            self.mesh_states(y, t, &mut p[..m], &mut dp[..m], true);
            return (p[j], dp[j]);
        }
        let n = self.n;
        let (e, de) = self.excitation(j, t);
        let m = &self.meshes[j];
        let mut p = e;
        let mut dp = de;
        for &(i, c) in &m.coupling {
            p += c * y[i];
            dp += c * y[n + i];
        }
        (p, dp)
    }

    /// Relative displacement p_j = w_j.x + e_j(t) of every mesh (m).
    pub fn mesh_displacement(&self, y: &[f64], t: f64) -> Vec<f64> {
        (0..self.meshes.len())
            .map(|j| self.mesh_p(j, y, t).0)
            .collect()
    }

    /// Relative velocity dp_j/dt of every mesh (m/s).
    pub fn mesh_velocity(&self, y: &[f64], t: f64) -> Vec<f64> {
        (0..self.meshes.len())
            .map(|j| self.mesh_p(j, y, t).1)
            .collect()
    }

    /// Mesh force F_j = k_j f_b(p_j) + c_j dp_j/dt of every mesh (N).
    pub fn mesh_force(&self, y: &[f64], t: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.meshes.len()];
        self.mesh_force_into(y, t, &mut out);
        out
    }

    /// [`GearedSystem::mesh_force`] into a caller's buffer (length: mesh count).
    pub fn mesh_force_into(&self, y: &[f64], t: f64, out: &mut [f64]) {
        if self.residual.is_some() {
            let m = self.meshes.len();
            let mut p = [0.0; MAX_TRUNCATED_MESHES];
            let mut dp = [0.0; MAX_TRUNCATED_MESHES];
            self.mesh_states(y, t, &mut p[..m], &mut dp[..m], true);
            for (j, o) in out.iter_mut().enumerate() {
                let dk = self.stiffness_variation_n_per_m(j, t);
                *o = self.meshes[j].force.force_n(p[j], dp[j], dk);
            }
            return;
        }
        for (j, o) in out.iter_mut().enumerate() {
            let (p, dp) = self.mesh_p(j, y, t);
            let dk = self.stiffness_variation_n_per_m(j, t);
            *o = self.meshes[j].force.force_n(p, dp, dk);
        }
    }

    /// Elastic force k_j(t) f_b(p) (N) of mesh j at relative displacement `p_m` (m) and
    /// time `t_s` (s): k_j(t) = k_h + dk_j(t) with a time-varying stiffness.
    pub fn elastic_force_n(&self, j: usize, p_m: f64, t_s: f64) -> f64 {
        self.meshes[j]
            .force
            .elastic_force_n(p_m, self.stiffness_variation_n_per_m(j, t_s))
    }

    /// dk_j(t) = k_j(t) - k_h (N/m) of mesh j at time `t_s` (s), in the STE's phase.
    fn stiffness_variation_n_per_m(&self, j: usize, t_s: f64) -> f64 {
        let m = &self.meshes[j];
        if m.stiffness_variation_n_per_m.is_empty() {
            return 0.0;
        }
        // Powers of one phasor, as the STE in `excitation` (called at every rhs evaluation).
        let z = Complex64::from_polar(1.0, m.mesh_rad_s * t_s);
        let mut zh = z;
        let mut dk = 0.0;
        for k in &m.stiffness_variation_n_per_m {
            dk += (k * zh).re;
            zh *= z;
        }
        dk
    }

    /// Dynamic transmission error DTE_j = w_j.x of every mesh (m) at time `t` (s): p_j - e_j,
    /// with a truncated model's residual part included.
    pub fn dte(&self, y: &[f64], t: f64) -> Vec<f64> {
        if self.residual.is_some() {
            return (0..self.meshes.len())
                .map(|j| self.mesh_p(j, y, t).0 - self.excitation(j, t).0)
                .collect();
        }
        (0..self.meshes.len())
            .map(|j| self.modal_dte(j, y))
            .collect()
    }

    /// Static equilibrium with every mesh in contact on its loaded flank, at rest: x solves
    /// (K + K_mesh) x = f_static - sum_j w_j g_j with g_j = -k_j b_j sign(W_j) (rigid-body
    /// modes removed, as the harmonic balance's harmonic 0), v = 0. The usual start of a run
    /// from rest; the excitation then produces a transient.
    pub fn static_state(model: &Model) -> Result<Vec<f64>, ModelError> {
        let n = model.dof_count();
        let statics = StaticSolver::new(model)?;
        let mut rhs = Mat::<f64>::zeros(n, 1);
        for i in 0..n {
            rhs[(i, 0)] = model.static_force[i];
        }
        for m in &model.meshes {
            let g = -m.stiffness_n_per_m * m.half_backlash_m * m.static_load_n.signum();
            for &(i, c) in &m.coupling {
                rhs[(i, 0)] -= c * g;
            }
        }
        let x = statics.solve(&rhs)?;
        let mut y = vec![0.0; 2 * n];
        for (i, yi) in y.iter_mut().take(n).enumerate() {
            *yi = x[(i, 0)];
        }
        Ok(y)
    }

    /// Tolerances scaled to this model: relative `relative`; absolute `relative` times the
    /// largest static mesh deflection d = max_j |W_j| / k_j for translations, d / r_b,min for
    /// rotations (r_b,min the smallest base radius), and those times the fundamental for
    /// velocities (a plain rotor, without meshes: [`PLAIN_ROTOR_SCALE_M`] and
    /// [`PLAIN_ROTOR_LEVER_M`]). `max_step_s` is a fifth of the shortest excitation period present (mesh
    /// harmonic H), so that no step can straddle two crossings of a contact surface unseen.
    pub fn suggested_tolerances(model: &Model, speed_rpm: f64, relative: f64) -> Tolerances {
        let n = model.dof_count();
        let d = model
            .meshes
            .iter()
            .map(|m| m.static_load_n.abs() / m.stiffness_n_per_m)
            .fold(0.0f64, f64::max)
            .max(1e-12);
        let r = model
            .meshes
            .iter()
            .flat_map(|m| [m.driver_base_radius_m, m.driven_base_radius_m])
            .fold(f64::INFINITY, f64::min);
        // A plain rotor has no mesh deflection to scale by.
        let (d, r) = if model.meshes.is_empty() {
            (PLAIN_ROTOR_SCALE_M, PLAIN_ROTOR_LEVER_M)
        } else {
            (d, r)
        };
        let spin = Model::reference_speed_rad_s(speed_rpm);
        let w = fundamental_ratio(model).value() * spin;
        let top = model
            .meshes
            .iter()
            .map(|m| m.record_frequency().value() * spin * m.ste_harmonics_m.len().max(1) as f64)
            .fold(w, f64::max);
        let mut atol = vec![0.0; 2 * n];
        for i in 0..n {
            let x = if i % 6 < 3 { d } else { d / r };
            atol[i] = relative * x;
            atol[n + i] = relative * x * w;
        }
        Tolerances {
            relative,
            absolute: relative * d,
            absolute_per_component: Some(atol),
            max_step_s: 2.0 * PI / top / 5.0,
            initial_step_s: None,
            max_steps: 50_000_000,
        }
    }
}

impl OdeSystem for GearedSystem {
    fn dimension(&self) -> usize {
        2 * self.n
    }

    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) {
        let n = self.n;
        let (x, v) = y.split_at(n);
        let (dx, dv) = dydt.split_at_mut(n);
        dx.copy_from_slice(v);
        for (i, a) in dv.iter_mut().enumerate() {
            let ka = &self.stiffness_acc[i * n..(i + 1) * n];
            let ca = &self.damping_acc[i * n..(i + 1) * n];
            let mut s = self.static_acc[i];
            for k in 0..n {
                s -= ka[k] * x[k] + ca[k] * v[k];
            }
            *a = s;
        }
        // A truncated model's p (the algebraic relation with the residual flexibility) and
        // the kept modes' part of p', solved once for every mesh.
        let mut res_p = [0.0; MAX_TRUNCATED_MESHES];
        let mut res_dp = [0.0; MAX_TRUNCATED_MESHES];
        if self.residual.is_some() {
            let m = self.meshes.len();
            self.mesh_states(y, t, &mut res_p[..m], &mut res_dp[..m], false);
        }
        for (j, m) in self.meshes.iter().enumerate() {
            let (e, de) = self.excitation(j, t);
            let p = if self.residual.is_some() {
                res_p[j]
            } else {
                let mut p = e;
                for &(i, c) in &m.coupling {
                    p += c * x[i];
                }
                p
            };
            // Generalised mesh force beyond the linear k w w^T x + c w w^T v:
            // w (g(p) + k e + c e').
            // w (g(p) + k e + c e') plus, with a varying stiffness, dk(t) f_b(p).
            let (law, force) = (&m.force.law, &m.force);
            let mut q = law.correction_force_n(p)
                + law.stiffness_n_per_m() * e
                + force.damping_n_s_per_m * de;
            if !m.stiffness_variation_n_per_m.is_empty() {
                q += self.stiffness_variation_n_per_m(j, t) * law.dead_zone_m(p);
            }
            // A damper that acts only in contact: inside the backlash its whole force
            // c p' = c (w.v + e') is taken back out (the events at +-b stop the steps there).
            if force.gap_damping_n_s_per_m > 0.0 && p.abs() < law.half_backlash_m() {
                let mut dp = de;
                for &(i, c) in &m.coupling {
                    dp += c * v[i];
                }
                q -= force.gap_damping_n_s_per_m * dp;
            }
            if q != 0.0 {
                for (d, mw) in dv.iter_mut().zip(&m.minv_w) {
                    *d -= mw * q;
                }
            }
        }
        for cl in &self.clearances {
            let [ux, uy] = cl.displacement_m(x);
            let [gx, gy] = cl.law.correction_force_n(ux, uy);
            if gx != 0.0 || gy != 0.0 {
                for ((d, ax), ay) in dv.iter_mut().zip(&cl.minv[0]).zip(&cl.minv[1]) {
                    *d -= ax * gx + ay * gy;
                }
            }
        }
        for f in &self.forces {
            let s = (f.amplitude * Complex64::from_polar(1.0, f.omega_rad_s * t)).re;
            for (d, c) in dv.iter_mut().zip(&f.minv_col) {
                *d += c * s;
            }
        }
    }

    fn event_count(&self) -> usize {
        self.events.len()
    }

    fn events(&self, t: f64, y: &[f64], g: &mut [f64]) {
        if self.residual.is_some() {
            let m = self.meshes.len();
            let mut p = [0.0; MAX_TRUNCATED_MESHES];
            let mut dp = [0.0; MAX_TRUNCATED_MESHES];
            self.mesh_states(y, t, &mut p[..m], &mut dp[..m], false);
            for (gi, &(j, offset)) in g.iter_mut().zip(&self.events) {
                *gi = p[j] - offset;
            }
            return;
        }
        let mut last: Option<(usize, f64)> = None;
        for (gi, &(j, offset)) in g.iter_mut().zip(&self.events) {
            let p = match last {
                Some((lj, p)) if lj == j => p,
                _ => {
                    let p = self.mesh_p(j, y, t).0;
                    last = Some((j, p));
                    p
                }
            };
            *gi = p - offset;
        }
    }
}

/// Relative spread of the per-period maximum force below which a steady state counts as
/// period-1: 1e-3 of the static load. Integration errors at the tolerances used here are
/// below 1e-6 W and a settled transient leaves far less; a period-2 or chaotic response
/// differs by percent from one period to the next.
pub const PERIOD_ONE_TOLERANCE: f64 = 1e-3;

/// Samples per fundamental period in the recorded time histories of [`SteadyState`].
pub const STEADY_STATE_SAMPLES_PER_PERIOD: usize = 256;

/// The steady state at one speed (see [`steady_state`]).
#[derive(Debug, Clone)]
pub struct SteadyState {
    pub speed_rpm: f64,
    /// Fundamental period (s).
    pub period_s: f64,
    /// Number of kept periods.
    pub periods_kept: usize,
    /// Per mesh: max and min of F over the kept periods (N), from every step end, event and
    /// dense-output sample.
    pub max_force_n: Vec<f64>,
    pub min_force_n: Vec<f64>,
    /// Per mesh, per kept period: max of F over that period's uniform samples (N).
    pub period_max_force_n: Vec<Vec<f64>>,
    /// max over meshes of (max - min of the per-period maxima) / |W_j|.
    pub period_spread: f64,
    /// `period_spread <= PERIOD_ONE_TOLERANCE`.
    pub period_one: bool,
    /// Uniform samples over the kept periods ([`STEADY_STATE_SAMPLES_PER_PERIOD`] per
    /// period): times (s), and per mesh the force F (N) and the relative displacement p (m).
    pub time_s: Vec<f64>,
    pub mesh_force_n: Vec<Vec<f64>>,
    pub relative_displacement_m: Vec<Vec<f64>>,
    /// Mean of the sampled mesh force over the kept periods (N), per mesh.
    pub mean_force_n: Vec<f64>,
    /// Static loads (N), per mesh.
    pub static_load_n: Vec<f64>,
    /// State at the end of the run (a start for the next speed of a stepped sweep).
    pub final_state: Vec<f64>,
    /// Integrator work.
    pub stats: Stats,
}

impl SteadyState {
    /// max F / W of mesh `j` over the kept periods.
    pub fn dslr_max(&self, j: usize) -> f64 {
        self.max_force_n[j] / self.static_load_n[j]
    }

    /// min F / W of mesh `j` over the kept periods.
    pub fn dslr_min(&self, j: usize) -> f64 {
        self.min_force_n[j] / self.static_load_n[j]
    }
}

/// Integrate the model at `speed_rpm` from `initial` (state [x, v] at t = 0; default the
/// static contact equilibrium at rest, [`GearedSystem::static_state`]) over `periods_discard`
/// fundamental periods (the transient, discarded) and then `periods_keep` periods (>= 2, kept),
/// with the integrator `tolerances` (e.g. [`GearedSystem::suggested_tolerances`]).
pub fn steady_state(
    model: &Model,
    speed_rpm: f64,
    periods_discard: usize,
    periods_keep: usize,
    tolerances: Tolerances,
    initial: Option<Vec<f64>>,
) -> Result<SteadyState, SimError> {
    steady_state_with_options(
        model,
        speed_rpm,
        &TimeModelOptions::default(),
        periods_discard,
        periods_keep,
        tolerances,
        initial,
    )
}

/// [`steady_state`] with explicit model options (e.g. the equivalent viscous damping for a
/// model with a loss factor, see [`Hysteresis`]).
pub fn steady_state_with_options(
    model: &Model,
    speed_rpm: f64,
    opts: &TimeModelOptions,
    periods_discard: usize,
    periods_keep: usize,
    tolerances: Tolerances,
    initial: Option<Vec<f64>>,
) -> Result<SteadyState, SimError> {
    let sys = GearedSystem::with_options(model, speed_rpm, opts)?;
    if periods_keep < 2 {
        return Err(ModelError::input(
            "periods_keep",
            "at least two kept periods are needed to test periodicity",
        )
        .into());
    }
    let y0 = match initial {
        Some(y) => {
            if y.len() != sys.dimension() {
                return Err(ModelError::input(
                    "initial",
                    format!(
                        "the initial state has {} components, the model needs {} ([x, v])",
                        y.len(),
                        sys.dimension()
                    ),
                )
                .into());
            }
            y
        }
        None => GearedSystem::static_state(model)?,
    };
    let m = sys.mesh_count();
    let period = sys.period_s();
    let t_keep = periods_discard as f64 * period;
    let t_end = (periods_discard + periods_keep) as f64 * period;
    let spp = STEADY_STATE_SAMPLES_PER_PERIOD;
    let outputs: Vec<f64> = (0..periods_keep * spp)
        .map(|i| t_keep + i as f64 * period / spp as f64)
        .collect();
    let mut period_max = vec![vec![f64::NEG_INFINITY; periods_keep]; m];
    let mut max_f = vec![f64::NEG_INFINITY; m];
    let mut min_f = vec![f64::INFINITY; m];
    let mut time_s = Vec::with_capacity(outputs.len());
    let mut forces = vec![Vec::with_capacity(outputs.len()); m];
    let mut disps = vec![Vec::with_capacity(outputs.len()); m];
    let mut f_buf = vec![0.0; m];
    let mut solver = Dopri5::new(sys.dimension(), tolerances);
    let stats = solver
        .integrate(&sys, 0.0, &y0, t_end, &outputs, &mut |s: Sample<'_>| {
            if s.t < t_keep - 1e-12 * period {
                return;
            }
            sys.mesh_force_into(s.y, s.t, &mut f_buf);
            for j in 0..m {
                let f = f_buf[j];
                max_f[j] = max_f[j].max(f);
                min_f[j] = min_f[j].min(f);
            }
            if matches!(s.kind, super::ode::SampleKind::Output) {
                // Output i lies in kept period i / spp (rounded: t is i T / spp up to round-off).
                let i = ((s.t - t_keep) / period * spp as f64).round().max(0.0) as usize;
                let k = (i / spp).min(periods_keep - 1);
                time_s.push(s.t);
                for j in 0..m {
                    // Per-period maxima from the output samples only: they sit at the same
                    // phases in every period, so their spread measures aperiodicity, not the
                    // varying positions of the step ends.
                    period_max[j][k] = period_max[j][k].max(f_buf[j]);
                    forces[j].push(f_buf[j]);
                    disps[j].push(sys.mesh_p(j, s.y, s.t).0);
                }
            }
        })
        .map_err(|source| SimError::Ode { speed_rpm, source })?;
    let loads = sys.static_loads_n().to_vec();
    let period_spread = (0..m)
        .map(|j| {
            let (lo, hi) = period_max[j]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            (hi - lo) / loads[j].abs()
        })
        .fold(0.0f64, f64::max);
    let mean_force_n = forces
        .iter()
        .map(|f| f.iter().sum::<f64>() / f.len().max(1) as f64)
        .collect();
    Ok(SteadyState {
        speed_rpm,
        period_s: period,
        periods_kept: periods_keep,
        max_force_n: max_f,
        min_force_n: min_f,
        period_max_force_n: period_max,
        period_spread,
        period_one: period_spread <= PERIOD_ONE_TOLERANCE,
        time_s,
        mesh_force_n: forces,
        relative_displacement_m: disps,
        mean_force_n,
        static_load_n: loads,
        final_state: solver.state().to_vec(),
        stats,
    })
}

/// The state [x, v] at t = 0 of a harmonic-balance solution: `coefficients` are the real
/// Fourier coefficients of every mesh's p in the `hb` layout (e.g.
/// `SpeedResult::coefficients` of a sweep of the same model; harmonics of the same
/// fundamental). Every dof is recovered from the condensation's receptances,
/// X_k = X_lin,k - X~_W,k G_k, with G_k the harmonics of g(p(t)) evaluated at the default AFT
/// sample count; then x(0) = sum_k Re X_k and v(0) = sum_k Re(i k w X_k). The starting point
/// for reaching the upper branch of a jump in the time domain.
pub fn initial_state_from_hb(
    model: &Model,
    speed_rpm: f64,
    coefficients: &[f64],
) -> Result<Vec<f64>, SimError> {
    initial_state_from_hb_period(model, speed_rpm, coefficients, 1)
}

/// [`initial_state_from_hb`] for a period-n solution: `coefficients` are harmonics of the
/// fundamental divided by `period` (the layout of `Condensation::with_period`).
pub fn initial_state_from_hb_period(
    model: &Model,
    speed_rpm: f64,
    coefficients: &[f64],
    period: u64,
) -> Result<Vec<f64>, SimError> {
    let n = model.dof_count();
    let cond = Condensation::with_period(model, (0..n).collect(), 0, period)?;
    let point = cond.at(speed_rpm)?;
    // Every condensed coordinate: the meshes, then ux and uy of each bearing in clearance.
    let m = point.problem.coordinate_count();
    let h = point.problem.harmonics;
    let nc = fourier::coefficient_count(h);
    if coefficients.len() != m * nc {
        return Err(ModelError::input(
            "coefficients",
            format!(
                "expected {} coefficients ({m} condensed coordinates x (2H+1), H = {h}), got {}",
                m * nc,
                coefficients.len()
            ),
        )
        .into());
    }
    let g = point
        .problem
        .correction_harmonics(coefficients)
        .map_err(|e| ModelError::numerics("initial state from harmonic balance", e.to_string()))?;
    let w0 = point.problem.fundamental_rad_s;
    let mut y = vec![0.0; 2 * n];
    for (k, rec) in point.recovery.iter().enumerate() {
        for i in 0..n {
            let mut x = rec.x_lin[i];
            for (b, gb) in g.iter().enumerate() {
                x -= rec.x_w[i * m + b] * gb[k];
            }
            y[i] += x.re;
            y[n + i] += (Complex64::new(0.0, k as f64 * w0) * x).re;
        }
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(ModelError::numerics(
            "initial state from harmonic balance",
            format!("non-finite component {i}"),
        )
        .into());
    }
    Ok(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small lumped case: two rigid gears on bearings; `loss` is the material loss factor
    /// (only shaft segments carry it, so a segment is added when it is non-zero).
    fn case(loss: f64) -> Model {
        let segs = if loss > 0.0 {
            "[[shafts.segments]]\nlength_m = 0.05\nouter_diameter_m = 0.03\nmaterial = \"steel\"\n"
        } else {
            ""
        };
        let text = format!(
            r#"
[[materials]]
name = "steel"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7850.0
loss_factor = {loss}
[[shafts]]
name = "a"
{segs}
[[shafts]]
name = "b"
[[bearings]]
name = "ba"
shaft = "a"
node = 0
kxx_n_per_m = 1e11
kyy_n_per_m = 1e11
cxx_n_s_per_m = 3e4
cyy_n_s_per_m = 3e4
[[bearings]]
name = "bb"
shaft = "b"
node = 0
kxx_n_per_m = 1e11
kyy_n_per_m = 1e11
cxx_n_s_per_m = 3e4
cyy_n_s_per_m = 3e4
[[gears]]
name = "p"
shaft = "a"
node = 0
teeth = 25
pitch_diameter_m = 0.1
base_diameter_m = 0.094
face_width_m = 0.015
mass_kg = 0.925
polar_inertia_kg_m2 = 1.152e-3
[[gears]]
name = "g"
shaft = "b"
node = 0
teeth = 25
pitch_diameter_m = 0.1
base_diameter_m = 0.094
face_width_m = 0.015
mass_kg = 0.925
polar_inertia_kg_m2 = 1.152e-3
[[meshes]]
name = "m"
driver = "p"
driven = "g"
mesh_stiffness_n_per_m = 2.6e8
damping_ratio = 0.05
backlash_m = 1e-4
static_load_n = 2295.0
[meshes.ste]
kind = "rectangular"
peak_to_peak_m = 2.479e-6
contact_ratio = 1.56
[analysis]
speed_start_rpm = 1000.0
speed_stop_rpm = 2000.0
speed_step_rpm = 500.0
harmonics = 5
"#
        );
        let loaded = crate::case::parse(&text, std::path::Path::new("inline.toml")).unwrap();
        Model::from_case(&loaded).unwrap()
    }

    #[test]
    fn static_state_is_an_equilibrium_in_contact() {
        let model = case(0.0);
        let sys = GearedSystem::new(&model, 3000.0).unwrap();
        let y = GearedSystem::static_state(&model).unwrap();
        // Contact on the drive flank with the static mesh force W: F = k (p - b) = W.
        let p = sys.mesh_displacement(&y, 0.0)[0];
        let w = model.meshes[0].static_load_n;
        let k = model.meshes[0].stiffness_n_per_m;
        // The STE at t = 0 shifts p by e(0); remove it to compare with the static deflection.
        let (e, _) = sys.excitation(0, 0.0);
        // Static solve in double precision: 1e-9 relative is round-off of a 12-dof LU.
        assert!(((p - e - 5e-5) * k - w).abs() < 1e-9 * w, "p = {p}");
        // Without the excitation the acceleration vanishes: check the residual of the linear
        // part plus the backlash correction.
        let mut dydt = vec![0.0; y.len()];
        let mut quiet = sys.clone();
        quiet.meshes[0]
            .ste_m
            .iter_mut()
            .for_each(|e| *e = Complex64::new(0.0, 0.0));
        quiet.rhs(0.0, &y, &mut dydt);
        let scale = quiet.static_acc.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(dydt.iter().all(|a| a.abs() < 1e-8 * scale), "{dydt:?}");
    }

    #[test]
    fn hysteretic_damping_is_refused_unless_asked_for() {
        let model = case(0.01);
        assert!(GearedSystem::new(&model, 3000.0).is_err());
        let opts = TimeModelOptions {
            hysteresis: Hysteresis::EquivalentViscousAtMeshFrequency,
            ..TimeModelOptions::default()
        };
        assert!(GearedSystem::with_options(&model, 3000.0, &opts).is_ok());
        assert!(GearedSystem::new(&case(0.0), 3000.0).is_ok());
    }

    #[test]
    fn excitation_derivative_matches_finite_difference() {
        let model = case(0.0);
        let sys = GearedSystem::new(&model, 6000.0).unwrap();
        let t = 1.234e-4;
        let dt = 1e-9;
        let (e1, _) = sys.excitation(0, t - dt);
        let (e2, _) = sys.excitation(0, t + dt);
        let (_, de) = sys.excitation(0, t);
        // Central difference error O(dt^2 (5 w)^3 e) is far below 1e-6 of de here.
        assert!(((e2 - e1) / (2.0 * dt) - de).abs() < 1e-6 * de.abs().max(1e-3));
    }
}
