//! Modal truncation with residual flexibility for the time domain (issue 11).
//!
//! ```text
//!   x = Phi q + x_r,     q'' + D q' + Lambda q = Phi^T (f(t) - sum_j w_j z_j)
//!   x_r = R (f(t) - sum_j w_j z_j),   R = K^+ - Phi Lambda^-1 Phi^T          (quasi-static)
//!   p_j = w_j.Phi q + e_j(t) + w_j.R f(t) - sum_k A_jk z_k,   A_jk = w_j.R w_k
//!   z_k = (k_k + dk_k(t)) f_b(p_k) - k_k p_k + k_k e_k + c_k e_k'           (mesh::law)
//! ```
//!
//! Phi are the undamped elastic modes of K + K_mesh up to a cutoff (mass-normalised,
//! [`crate::modal::ElasticModes`]), Lambda their squared frequencies, D = Phi^T (C + C_mesh +
//! Omega G + C_h) Phi the projected damping (full, so gyroscopic and non-proportional
//! coupling stay). The dropped modes answer quasi-statically: their response to every input
//! is the residual flexibility R of the inputs (Craig & Kurdila, "Fundamentals of
//! Structural Dynamics", 2006, sec. 14.5; "residual flexibility" / "static correction"),
//! kept exactly at the mesh coordinates, so the mesh deflection relation is algebraic: p
//! solves p + A z~(p) = a(q, t) with z~ piecewise linear in p (the dead zone), solved
//! exactly per piece (`GearedSystem`, src/sim/model.rs). What this removes from the integrator
//! are the modes above the cutoff (bearings of 3.5e12 N/m: 100 kHz and more), which set the
//! step of an explicit method on the full model; the non-linear mesh force stays exact.
//!
//! Damping acts on the kept modes only: the damping of a quasi-static part has no
//! velocity to act on (keeping it would make the algebraic relation a stiff differential
//! one with time constant A c). The mesh damper's force therefore uses the modal part of
//! p'; the reported relative velocity p' is the whole one (modal part plus the time
//! derivative of the residual part, from the same algebraic relation differentiated).
//!
//! Cutoff rule ([`TruncationOptions::for_speed`]): modes up to `factor` times the highest
//! excited frequency at the speed (the mesh frequency times the larger of the harmonic
//! balance's harmonic count and the STE series length, over every mesh). A dropped mode at
//! w_i answers an input at w with 1 / (1 - (w / w_i)^2) of its static share instead of its
//! static share: the error of the quasi-static part is (w / w_i)^2 of the (already small)
//! residual, a few percent of a few per mille of the mesh compliance for factor 2-3
//! (docs/simulate.md has the measured DSLR differences).
//!
//! Rigid-body modes are not in Phi and see no mesh (w_j . phi_rigid = 0); loads are
//! purged of their rigid components before R is applied, as in [`crate::reduced`].

use faer::Mat;

use crate::error::ModelError;
use crate::modal::{ElasticModes, StaticSolver};
use crate::model::Model;
use crate::reduced::{input_vectors, ReducedModel, ReductionOptions};

/// Default factor of the cutoff over the highest excited frequency (see the module doc).
pub const DEFAULT_CUTOFF_FACTOR: f64 = 2.0;

/// Largest row sum of |A_jk| k_k over the meshes: beyond it the residual flexibility is a
/// large part of the mesh compliance (the cutoff is too low for the quasi-static
/// assumption) and the fixed-point fallback of the multi-mesh solve would not contract.
const MAX_RESIDUAL_SHARE: f64 = 0.5;

/// Which modes to keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruncationOptions {
    /// Highest natural frequency of a kept elastic mode (rad/s).
    pub cutoff_rad_s: f64,
    /// Participation factor kappa of the mode selection of [`crate::reduced`]: below the
    /// cutoff a mode is kept when its participation in the inputs exceeds kappa times its
    /// damping ratio. `None`: automatic (as the stability analysis); `Some(0.0)`: every mode
    /// below the cutoff that a mesh or force reaches.
    pub participation_factor: Option<f64>,
    /// Highest reference-shaft spin (rad/s) of the run: the gyroscopic coupling of the
    /// selection is taken there.
    pub max_spin_rad_s: f64,
}

impl TruncationOptions {
    /// The options for runs up to `top_rpm` (the driver speed): cutoff `factor` times the
    /// highest excited frequency there, the mesh frequency times max(harmonics, STE series
    /// length) over every mesh (rad/s); participation as given.
    pub fn for_speed(
        model: &Model,
        top_rpm: f64,
        factor: f64,
        participation_factor: Option<f64>,
    ) -> Self {
        let spin = Model::reference_speed_rad_s(top_rpm);
        let highest = model
            .meshes
            .iter()
            .map(|m| {
                let record = m.record_mesh_cycles.max(1) as usize;
                let h = model
                    .mesh_harmonics
                    .max(m.ste_harmonics_m.len() / record)
                    .max(1);
                m.mesh_frequency.value() * spin * h as f64
            })
            .fold(0.0, f64::max);
        TruncationOptions {
            cutoff_rad_s: factor * highest,
            participation_factor,
            max_spin_rad_s: spin,
        }
    }
}

/// The truncated basis and the residual flexibility of the model's inputs (see the module
/// doc). Built once per run (for a sweep, at its top speed) and shared by every speed.
#[derive(Debug, Clone)]
pub struct Truncation {
    /// Kept elastic modes Phi (n x r), mass-normalised.
    pub shapes: Mat<f64>,
    /// M Phi (n x r): q = (M Phi)^T x projects a full state onto the kept modes.
    pub mass_shapes: Mat<f64>,
    /// Natural frequencies of the kept modes (rad/s), ascending.
    pub kept_rad_s: Vec<f64>,
    /// Number of elastic modes dropped (above the cutoff, or below it and reached by no input
    /// beyond the participation threshold).
    pub dropped: usize,
    /// Natural frequency of the lowest dropped mode (rad/s); infinite when none is dropped.
    pub lowest_dropped_rad_s: f64,
    /// The cutoff used (rad/s).
    pub cutoff_rad_s: f64,
    /// R w_j of every mesh (n-vectors; m/N per unit of mesh force).
    pub residual_mesh: Vec<Vec<f64>>,
    /// R u of every periodic force of the model (unit load at its dof), in the model's order.
    pub residual_force: Vec<Vec<f64>>,
    /// R f_static (m).
    pub residual_static: Vec<f64>,
}

impl Truncation {
    /// Truncates `model` at `opts.cutoff_rad_s`.
    pub fn new(model: &Model, opts: &TruncationOptions) -> Result<Self, ModelError> {
        if !(opts.cutoff_rad_s > 0.0 && opts.cutoff_rad_s.is_finite()) {
            return Err(ModelError::input(
                "truncation cutoff",
                format!("must be finite and > 0 rad/s, got {}", opts.cutoff_rad_s),
            ));
        }
        let elastic = ElasticModes::new(model)?;
        let n = model.dof_count();
        let mass = &elastic.matrices.mass;
        // The stability analysis's selection: below the cutoff, the modes the inputs reach
        // (directly or through damping and gyroscopic coupling) beyond kappa zeta_i. A mode
        // no mesh or force reaches only adds steps (its own ringing) and nothing at a mesh.
        let selection = ReducedModel::from_modes(
            model,
            &elastic,
            &ReductionOptions {
                cutoff_rad_s: opts.cutoff_rad_s,
                participation_factor: opts.participation_factor,
                max_spin_rad_s: opts.max_spin_rad_s,
            },
        )?;
        let mut kept: Vec<usize> = selection.kept.iter().map(|k| k.index).collect();
        kept.sort_unstable();
        let lowest_dropped_rad_s = (0..elastic.len())
            .filter(|i| !kept.contains(i))
            .map(|i| elastic.frequency_rad_s(i))
            .fold(f64::INFINITY, f64::min);
        let r = kept.len();
        let shapes = Mat::from_fn(n, r, |i, c| elastic.shapes[(i, kept[c])]);
        let mass_shapes = mass * &shapes;
        // Inputs: mesh couplings, unit periodic forces, the static load; rigid parts purged.
        let inputs = input_vectors(model, &elastic);
        let statics = StaticSolver::new(model)?;
        let rhs = Mat::from_fn(n, inputs.len(), |i, c| inputs[c][i]);
        let flex = statics.solve(&rhs)?;
        // R u = K^+ u - sum_kept phi_i (phi_i . u) / w_i^2.
        let residual: Vec<Vec<f64>> = inputs
            .iter()
            .enumerate()
            .map(|(c, u)| {
                let mut x: Vec<f64> = (0..n).map(|i| flex[(i, c)]).collect();
                for (col, &i) in kept.iter().enumerate() {
                    let a = (0..n).map(|d| shapes[(d, col)] * u[d]).sum::<f64>()
                        / elastic.eigenvalues[i];
                    for (d, xd) in x.iter_mut().enumerate() {
                        *xd -= a * shapes[(d, col)];
                    }
                }
                x
            })
            .collect();
        let nm = model.meshes.len();
        let nf = model.forces.len();
        let t = Truncation {
            shapes,
            mass_shapes,
            kept_rad_s: kept.iter().map(|&i| elastic.frequency_rad_s(i)).collect(),
            dropped: elastic.len() - r,
            lowest_dropped_rad_s,
            cutoff_rad_s: opts.cutoff_rad_s,
            residual_mesh: residual[..nm].to_vec(),
            residual_force: residual[nm..nm + nf].to_vec(),
            residual_static: residual[nm + nf].clone(),
        };
        if t.residual_mesh
            .iter()
            .chain(&t.residual_force)
            .chain(std::iter::once(&t.residual_static))
            .flatten()
            .any(|v| !v.is_finite())
        {
            return Err(ModelError::numerics(
                "modal truncation",
                "non-finite residual flexibility",
            ));
        }
        let share = t.residual_share(model);
        if share > MAX_RESIDUAL_SHARE {
            return Err(ModelError::input(
                "truncation cutoff",
                format!(
                    "the modes above the cutoff ({:.0} Hz) carry {:.0} % of a mesh's compliance: raise the cutoff",
                    opts.cutoff_rad_s / (2.0 * std::f64::consts::PI),
                    100.0 * share
                ),
            ));
        }
        Ok(t)
    }

    /// Number of kept modes r.
    pub fn dimension(&self) -> usize {
        self.kept_rad_s.len()
    }

    /// Residual flexibility between the meshes, A_jk = w_j . R w_k (m/N), row-major m x m.
    pub fn mesh_flexibility(&self, model: &Model) -> Vec<f64> {
        let m = model.meshes.len();
        let mut a = vec![0.0; m * m];
        for (j, mj) in model.meshes.iter().enumerate() {
            for k in 0..m {
                a[j * m + k] = mj
                    .coupling
                    .iter()
                    .map(|&(i, c)| c * self.residual_mesh[k][i])
                    .sum();
            }
        }
        a
    }

    /// Largest share of a mesh's contact compliance carried by the dropped modes:
    /// max_j sum_k |A_jk| k_k (-). Small (per mille) when the cutoff is well above the mesh
    /// harmonics and the dropped modes are stiff bearings.
    pub fn residual_share(&self, model: &Model) -> f64 {
        let m = model.meshes.len();
        let a = self.mesh_flexibility(model);
        (0..m)
            .map(|j| {
                (0..m)
                    .map(|k| a[j * m + k].abs() * model.meshes[k].stiffness_n_per_m)
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    }

    /// The kept-mode state [q, q'] of a full state [x, v] (the M-orthogonal projection).
    pub fn project_state(&self, full: &[f64]) -> Vec<f64> {
        crate::reduced::project_state(&self.mass_shapes, full)
    }
}
