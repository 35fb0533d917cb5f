//! Refinement of a damped root of the quadratic eigenproblem (lambda^2 M + lambda D + K) x = 0
//! by inverse iteration at a fixed complex shift, for the Campbell diagram of both paths.
//!
//! Why: the dense path's eigen-solver leaves a backward error near 1e-13 of the largest matrix
//! entry, which on the lowest torsional root (1e-5 of the stiff bearings' scale, next to the
//! defective rigid drive-train torsion) is a relative error of 2.5e-8; the sparse path's Ritz
//! vectors of a near-repeated cluster (x/y lateral pairs split by 1e-5 of their frequency) are
//! mixtures of the cluster with backward errors up to 4e-5 and may carry the wrong whirl.
//! Both start close enough to one root that a few inverse iterations with the shift at the
//! starting value separate it: the convergence factor per step is |lambda - mu| over the
//! distance from mu to the next root, about 1e-3 or less even inside a cluster.
//!
//! One step, with the state z = [x; lambda x] of the companion form and Q(mu) =
//! mu^2 M + mu D + K: (A - mu)^-1 z has the x part x' = -Q(mu)^-1 ((lambda + mu) M + D) x (one
//! complex sparse solve), then lambda is the root nearest the last one of the scalar quadratic
//! x'^H Q(lambda) x' = 0 (the Rayleigh functional; for the undamped gyroscopic problem the
//! left eigenvector of lambda is conj(x), so the functional is the two-sided one and its error
//! goes with the square of the vector's).

use faer::c64;

use crate::sparse::{ComplexCombination, SparseMatrix};

/// The quadratic pencil of one speed, the norms of its backward error and the pattern of
/// its shifted matrices.
pub(crate) struct Pencil<'a> {
    /// Mass M.
    pub mass: &'a SparseMatrix,
    /// Damping and gyroscopic D = C + Omega G at the speed.
    pub damping: &'a SparseMatrix,
    /// Stiffness K (structure and mean mesh stiffness).
    pub stiffness: &'a SparseMatrix,
    /// (||M||, ||D||, ||K||), infinity norms.
    pub norms: [f64; 3],
    shifted: ComplexCombination,
}

/// A refined root: eigenvalue lambda (rad/s), right vector x (unit 2-norm), and its backward
/// error ||Q(lambda) x|| / ((|lambda|^2 ||M|| + |lambda| ||D|| + ||K||) ||x||).
pub(crate) struct RefinedRoot {
    pub lambda: c64,
    pub shape: Vec<c64>,
    pub mass_shape: Vec<c64>,
    pub backward_error: f64,
}

/// Backward error below which the iteration stops (a few eps).
const CONVERGED: f64 = 1e-15;
/// Inverse-iteration steps at most (each gains the convergence factor above; from a starting
/// backward error of 4e-5, two or three reach round-off).
const MAX_STEPS: usize = 6;
/// Largest relative move of lambda accepted: the start is accurate to ~1e-8 (the dense path's
/// worst), so a larger move means the iteration went to a neighbouring root.
const MAX_MOVE: f64 = 1e-6;

fn cdot(a: &[c64], b: &[c64]) -> c64 {
    a.iter().zip(b).map(|(x, y)| x.conj() * y).sum()
}

/// A root whose first-order error estimate is below this (relative) is left as it is: the
/// sparse path's Ritz pairs outside clusters (backward errors ~1e-16) need no factorisation.
const ACCURATE_ENOUGH: f64 = 1e-12;

impl<'a> Pencil<'a> {
    /// The pencil of M, D, K (see the fields).
    pub(crate) fn new(
        mass: &'a SparseMatrix,
        damping: &'a SparseMatrix,
        stiffness: &'a SparseMatrix,
        norms: [f64; 3],
    ) -> Result<Self, crate::error::ModelError> {
        let shifted = ComplexCombination::new(
            &[mass, damping, stiffness],
            "shifted dynamic stiffness mu^2 M + mu D + K",
        )?;
        Ok(Pencil {
            mass,
            damping,
            stiffness,
            norms,
            shifted,
        })
    }

    /// (M x, D x, K x).
    fn products(&self, x: &[c64]) -> [Vec<c64>; 3] {
        [
            super::cmul(self.mass, x),
            super::cmul(self.damping, x),
            super::cmul(self.stiffness, x),
        ]
    }

    /// Refines the root (`lambda0`, `x0`); `None` if it is accurate already (its error
    /// estimate below [`ACCURATE_ENOUGH`]), the shifted pencil cannot be factorised, or the
    /// iteration moved to another root or ended no better than its start: the caller then
    /// keeps the start.
    pub(crate) fn refine(&self, lambda0: c64, x0: &[c64]) -> Option<RefinedRoot> {
        let mu = lambda0;
        let unit = |v: Vec<c64>| {
            let s = cdot(&v, &v).re.sqrt();
            v.into_iter().map(|x| x / s).collect::<Vec<c64>>()
        };
        let mut x = unit(x0.to_vec());
        let [mut mx, mut dx, kx] = self.products(&x);
        let start_be = super::backward_error(lambda0, &mx, &dx, &kx, &x, self.norms);
        // First-order error of lambda0 from the backward error (left vector taken as conj(x),
        // see the module doc): be (|l|^2 ||M|| + |l| ||D|| + ||K||) / |x^H (2 l M + D) x|.
        let l = lambda0.norm();
        let slope = (cdot(&x, &mx) * lambda0 * 2.0 + cdot(&x, &dx)).norm();
        let scale = l * l * self.norms[0] + l * self.norms[1] + self.norms[2];
        if start_be * scale < ACCURATE_ENOUGH * l * slope {
            return None;
        }
        let lu = self
            .shifted
            .factor(
                &[mu * mu, mu, c64::new(1.0, 0.0)],
                "shifted dynamic stiffness mu^2 M + mu D + K",
            )
            .ok()?;
        let mut lambda = lambda0;
        let mut best: Option<RefinedRoot> = None;
        for _ in 0..MAX_STEPS {
            let mut next: Vec<c64> = mx
                .iter()
                .zip(&dx)
                .map(|(m, d)| -((lambda + mu) * m + d))
                .collect();
            if !lu.solve_in_place(&mut next) {
                break;
            }
            let norm = cdot(&next, &next).re.sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                break;
            }
            x = unit(next);
            let [m1, d1, k1] = self.products(&x);
            // x^H (lambda^2 M + lambda D + K) x = 0: the root nearest the last lambda.
            let (a, b, c) = (cdot(&x, &m1), cdot(&x, &d1), cdot(&x, &k1));
            let disc = (b * b - a * c * 4.0).sqrt();
            let (r1, r2) = ((-b + disc) / (a * 2.0), (-b - disc) / (a * 2.0));
            lambda = if (r1 - lambda).norm() <= (r2 - lambda).norm() {
                r1
            } else {
                r2
            };
            let be = super::backward_error(lambda, &m1, &d1, &k1, &x, self.norms);
            (mx, dx) = (m1, d1);
            if !be.is_finite() || (lambda - lambda0).norm() > MAX_MOVE * lambda0.norm() {
                return None;
            }
            let better = !matches!(&best, Some(r) if be >= r.backward_error);
            if better {
                best = Some(RefinedRoot {
                    lambda,
                    shape: x.clone(),
                    mass_shape: mx.clone(),
                    backward_error: be,
                });
            } else {
                break;
            }
            if be < CONVERGED {
                break;
            }
        }
        best.filter(|r| r.backward_error <= start_be)
    }
}
