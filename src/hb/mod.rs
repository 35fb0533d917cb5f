//! Harmonic balance of gear meshes with backlash (thesis ch. III, and beyond it).
//!
//! At one speed point the response is periodic with fundamental w and harmonics 0..H. The
//! linear model, condensed onto the m mesh coordinates, is given as the receptance alpha_k
//! (m x m, complex) and the linear response p_lin_k at each harmonic k. The only non-linear
//! part is the backlash correction force g_j(p_j) = k_j (f_b(p_j) - p_j) of each mesh
//! (see [`law`]), so the harmonic-balance equations are
//!
//! ```text
//! P_k + alpha_k G_k(P) - p_lin_k = 0,   k = 0..H                    (cf. thesis eq. 3.20)
//! ```
//!
//! with G_k the k-th harmonic of g(p(t)) (convention in [`fourier`]).
//!
//! Pieces, each usable on its own:
//! - [`fourier`]: coefficients <-> time samples (rustfft), derivative;
//! - [`law`]: the dead-zone law as a value;
//! - [`residual`]: [`HarmonicProblem`], the real residual and its exact alternating
//!   frequency-time (AFT) Jacobian, and the [`Workspace`] that makes them allocation-free;
//! - [`newton`]: damped Newton (line search, Levenberg-Marquardt fallback), globalised by
//! - [`homotopy`]: pseudo-arclength continuation in the excitation amplitude at fixed w,
//!   which gets past the ghost of a fold where every descent method stalls, and, as a last
//!   resort, by the relaxed fixed point of [`describing`];
//! - [`describing`]: the thesis method (NLGRD): describing functions + relaxed fixed point;
//! - [`branch`]: drivers that know nothing about gears: independent points in parallel
//!   (rayon) and sequential branch following (up / down sweeps through a jump);
//! - [`post`]: time histories of p, dp/dt and F, DSLR, contact regime, DTE helpers.
//!
//! Unknown layout (used by every function here): mesh-major real coefficients,
//! `coeffs[j * (2H+1) + c]` with c indexing [P_0, Re P_1, Im P_1, ..., Re P_H, Im P_H] of
//! mesh j. The residual has the same layout; the Jacobian is row-major n x n, n = m (2H+1).

pub mod branch;
pub mod condense;
pub mod continuation;
pub mod describing;
pub mod exact;
pub mod fourier;
pub mod homotopy;
pub mod law;
pub mod newton;
pub mod post;
pub mod residual;

use serde::{Deserialize, Serialize};

pub use branch::{
    follow_branch, solve_independent, solve_independent_at, BranchError, BranchOptions,
    BranchPoint, PointSolver, Predictor, StartGuess,
};
pub use describing::{solve_point_describing, DescribingOptions, Relaxation};
pub use homotopy::HomotopyOptions;
pub use law::MeshLaw;
pub use newton::{solve_point, NewtonOptions};
pub use post::{
    contact_regime, mesh_time_history, peak_to_peak, rms_about_mean, summarize_mesh, time_history,
    ContactRegime, MeshSummary, MeshTimeHistory,
};
pub use residual::{HarmonicProblem, Workspace};

/// Errors of the harmonic-balance layer: bad input, said with where it is. Non-convergence
/// is NOT an error: it is [`PointStatus::NotConverged`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HbError {
    /// A vector or matrix has the wrong length.
    #[error("{what}: expected length {expected}, found {found}")]
    DimensionMismatch {
        what: String,
        expected: usize,
        found: usize,
    },
    /// An input or computed value is NaN or infinite.
    #[error("{what} is not finite at index {index}")]
    NonFinite { what: String, index: usize },
    /// The harmonic-0 data must be real (the mean of a real signal).
    #[error("{what} at harmonic 0 must be real, entry {index} has imaginary part {imaginary}")]
    NotRealAtZeroHarmonic {
        what: String,
        index: usize,
        imaginary: f64,
    },
    /// A mesh law has non-physical parameters.
    #[error("mesh {mesh}: {reason}")]
    InvalidLaw { mesh: usize, reason: String },
    /// A scalar parameter is out of its admissible range.
    #[error("{what} = {value} is out of range: {reason}")]
    OutOfRange {
        what: String,
        value: f64,
        reason: String,
    },
    /// The problem has no mesh.
    #[error("the problem has no mesh (m = 0)")]
    NoMesh,
}

/// Why a point did not converge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NotConvergedReason {
    /// The iteration limit was reached before the tolerance.
    MaxIterations,
    /// Newton's ||r|| did not halve over `NewtonOptions::stall_iterations` steps.
    Stalled,
    /// Neither the damped Newton step nor the Levenberg-Marquardt steps reduced ||r||.
    LineSearchFailed,
    /// The residual (or an iterate) became NaN or infinite.
    NonFinite,
    /// The fixed-point (describing-function) iteration diverged (error grew beyond limit).
    Diverged,
    /// A quasi-linear or Newton system was singular.
    SingularSystem,
}

/// Outcome of one speed point. `relative_residual` is always the harmonic-balance residual
/// ||r||_2 / s at the returned coefficients, with s = max(||p_lin||_2, max_j b_j) (m) the
/// reference scale of [`HarmonicProblem::reference_scale_m`] (||r||_2 itself if s = 0), so
/// Newton and describing-function results are comparable.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum PointStatus {
    /// Tolerance reached after `iterations` steps (for Newton: all linear solves, those of
    /// a homotopy fallback included).
    Converged {
        iterations: usize,
        relative_residual: f64,
    },
    /// Stopped without reaching the tolerance; the coefficients are the last iterate and must
    /// not be used as a result.
    NotConverged {
        iterations: usize,
        relative_residual: f64,
        reason: NotConvergedReason,
    },
}

impl PointStatus {
    /// True for [`PointStatus::Converged`].
    pub fn is_converged(&self) -> bool {
        matches!(self, PointStatus::Converged { .. })
    }

    /// Iterations taken (Newton steps or fixed-point sweeps).
    pub fn iterations(&self) -> usize {
        match *self {
            PointStatus::Converged { iterations, .. }
            | PointStatus::NotConverged { iterations, .. } => iterations,
        }
    }

    /// Final relative residual (see [`PointStatus`]).
    pub fn relative_residual(&self) -> f64 {
        match *self {
            PointStatus::Converged {
                relative_residual, ..
            }
            | PointStatus::NotConverged {
                relative_residual, ..
            } => relative_residual,
        }
    }
}

/// Solution of one speed point: mesh-major real coefficients of p (m) and the status.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointSolution {
    /// `coeffs[j * (2H+1) + c]`: real Fourier coefficients of mesh j's relative displacement (m).
    pub coeffs: Vec<f64>,
    /// Converged or not, iterations, final residual.
    pub status: PointStatus,
    /// Accepted steps of the amplitude homotopy ([`homotopy`]) if Newton needed it, else 0.
    pub homotopy_steps: usize,
    /// Fixed-point sweeps of Newton's last fallback ([`NewtonOptions::fixed_point`]) if it
    /// ran, else 0 (for the describing-function solver itself see `status`).
    pub fixed_point_iterations: usize,
}
