//! Harmonic balance of non-linear elements on condensed coordinates (thesis ch. III, and
//! beyond it).
//!
//! At one speed point the response is periodic with fundamental w and harmonics 0..H. The
//! linear model, condensed onto m non-linear coordinates q (one per gear mesh today: its
//! relative displacement p along the line of action), is given as the receptance alpha_k
//! (m x m, complex) and the linear response q_lin_k at each harmonic k. What is not linear is
//! a set of non-linear elements ([`element`]), each a force law on one or more of the
//! coordinates, evaluated at the phase of every time sample, giving the correction force
//! g_e(q, q', theta) on top of the linear part the linear model already holds (for a mesh
//! with backlash: k (f_b(p) - p), the damper switched off in the gap, dk(theta) f_b(p)). So
//! the harmonic-balance equations are
//!
//! ```text
//! Q_k + alpha_k G_k(Q) - q_lin_k = 0,   k = 0..H,   G = sum_e G_e      (cf. thesis eq. 3.20)
//! ```
//!
//! with G_k the k-th harmonic of g(t) (convention in [`fourier`]). This module knows nothing
//! of shafts or finite elements: the condensation that gives alpha_k and q_lin_k is
//! [`crate::condense`], the gear-mesh physics is [`crate::mesh::law`].
//!
//! Pieces, each usable on its own:
//! - [`fourier`]: coefficients <-> time samples (rustfft), derivative;
//! - [`element`]: the non-linear elements (the gear mesh) and their harmonics and Jacobian
//!   blocks, exact for piecewise-linear laws ([`exact`]), by AFT otherwise;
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
//! Unknown layout (used by every function here): coordinate-major real coefficients,
//! `coeffs[j * (2H+1) + c]` with c indexing [Q_0, Re Q_1, Im Q_1, ..., Re Q_H, Im Q_H] of
//! coordinate j. The residual has the same layout; the Jacobian is row-major n x n,
//! n = m (2H+1).

pub mod branch;
pub mod clearance;
pub mod continuation;
pub mod describing;
pub mod element;
pub mod exact;
pub mod fourier;
pub mod homotopy;
pub mod newton;
pub mod post;
pub mod residual;

use serde::{Deserialize, Serialize};

/// The gear-mesh laws the mesh elements take (defined with the mesh, in [`crate::mesh::law`]).
pub use crate::mesh::law::{MeshForce, MeshLaw};
pub use branch::{
    follow_branch, follow_branch_with, solve_independent, solve_independent_at, BranchError,
    BranchOptions, BranchPoint, PointSolver, Predictor, StartGuess,
};
pub use clearance::BearingContact;
pub use describing::{solve_point_describing, DescribingOptions, Relaxation};
pub use element::{MeshContact, NonlinearElement};
pub use homotopy::HomotopyOptions;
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
    /// A non-linear element has non-physical parameters (`element` indexes
    /// [`HarmonicProblem::elements`]).
    #[error("non-linear element {element}: {reason}")]
    InvalidElement { element: usize, reason: String },
    /// A scalar parameter is out of its admissible range.
    #[error("{what} = {value} is out of range: {reason}")]
    OutOfRange {
        what: String,
        value: f64,
        reason: String,
    },
    /// The problem has no non-linear coordinate.
    #[error("the problem has no non-linear coordinate (m = 0)")]
    NoCoordinate,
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
