//! Typed finite elements. Each element returns its local matrices in the documented dof order
//! (see `model::dofs`) for the nodes it touches; one assembler (`model::assemble`) scatter-adds
//! them without asking which element it holds.
//!
//! Matrices per element: mass M, viscous damping C, gyroscopic G (per unit spin speed, rad/s,
//! of the shaft it sits on), hysteretic H (complex stiffness K + iH) and stiffness K (including
//! axial-load geometric stiffness).

pub mod beam;
pub mod bearing;
pub mod disk;
pub(crate) mod gear;
pub(crate) mod segment;

use nalgebra::DMatrix;

/// Local matrices of one element on `nodes` (node indices on its shaft), each of size
/// 6 * nodes.len() square, in the node-by-node dof order [ux, uy, uz, rx, ry, rz].
#[derive(Debug, Clone)]
pub struct Contribution {
    /// Shaft-local node indices the matrices refer to.
    pub nodes: Vec<usize>,
    /// Mass (kg, kg m^2).
    pub mass: DMatrix<f64>,
    /// Viscous damping (N s/m, N m s/rad).
    pub damping: DMatrix<f64>,
    /// Gyroscopic matrix per unit spin speed (kg m^2).
    pub gyroscopic: DMatrix<f64>,
    /// Hysteretic (loss) stiffness (N/m, N m/rad).
    pub hysteretic: DMatrix<f64>,
    /// Stiffness (N/m, N m/rad).
    pub stiffness: DMatrix<f64>,
}

impl Contribution {
    /// An all-zero contribution on the given nodes.
    pub fn zeros(nodes: Vec<usize>) -> Self {
        let n = 6 * nodes.len();
        Contribution {
            nodes,
            mass: DMatrix::zeros(n, n),
            damping: DMatrix::zeros(n, n),
            gyroscopic: DMatrix::zeros(n, n),
            hysteretic: DMatrix::zeros(n, n),
            stiffness: DMatrix::zeros(n, n),
        }
    }
}

/// Anything that contributes matrices to its shaft.
pub trait Element {
    /// The element's local matrices.
    fn contribution(&self) -> Contribution;
}
