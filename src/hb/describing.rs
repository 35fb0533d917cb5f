//! The thesis method (NLGRD v2.0, thesis ch. III, eqs. 3.6-3.10 and 3.20, Figs. 3.1-3.2):
//! describing-function quasi-linearisation with a relaxed fixed-point iteration.
//!
//! Each harmonic of the correction force is written as a response-level dependent gain on
//! the same harmonic of the displacement (eq. 3.6-3.9, multi-harmonic describing function):
//!
//! ```text
//! G_{k,j} = nu_{k,j}(P) P_{k,j},   nu_{k,j} = G_{k,j} / P_{k,j}   (complex, per mesh j),
//! ```
//!
//! evaluated at the previous iterate (the thesis's first trial is the linear response).
//! The HB equations then decouple into H+1 independent m x m quasi-linear systems
//! (eq. 3.20, "n+1 sets of equations with 3 unknowns" in the thesis):
//!
//! ```text
//! (I + alpha_k diag(nu_k)) P~_k = p_lin_k,   k = 0..H,
//! ```
//!
//! and the new iterate is the weighted average P <- P + lambda (P~ - P) (thesis ch. IV:
//! "the result of NLGRD is modified by a weighted average of the results of the previous
//! and present iterations"). A fixed point P~ = P is exactly a solution of
//! P + alpha G(P) = p_lin, so the two methods solve the same equations.
//!
//! Interpretation of the thesis's two relaxation factors (recommended 0.001 and 0.13; the
//! thesis does not say how they are combined), offered as values of [`Relaxation`]:
//! - `Adaptive { min, max }` (default, min = 0.001, max = 0.13): lambda starts at `max`,
//!   is halved (not below `min`) whenever the rms error grows, and grows by 10 % (not above
//!   `max`) whenever it falls;
//! - `MeanAndAlternating { mean, alternating }`: one factor for the mean, one for harmonics
//!   1..H;
//! - `Constant { factor }`.
//!
//! Stopping rule: the rms error is that of the UNRELAXED update,
//! e = ||P~ - P||_2 / max(||P~||_2, s) (real coefficient vectors, s the reference scale of
//! [`HarmonicProblem::reference_scale_m`]). Measuring the relaxed change instead would
//! stop a heavily relaxed iteration (lambda = 0.001) after one step with a wrong answer.
//! The thesis recommends a tolerance of 0.01. Returned coefficients are P~ of the last
//! sweep, and the reported residual is the true HB residual there, comparable with Newton.
//!
//! Where |P_{k,j}| <= 1e-12 s (a harmonic absent from the response) the gain G/P is
//! undefined, and where |G/P| > k_j it is no describing function at all (|dg/dp| <= k_j
//! bounds the gain of a harmonic on itself to [-k_j, 0]; a larger ratio means G_{k,j} is
//! produced by the other harmonics, and the gain would freeze P_{k,j} near zero). There
//! the small-amplitude gain nu = Gamma_0 = mean of dg/dp over the period (the incremental
//! stiffness loss of mesh j) is used instead, and the part of G_{k,j} it does not account
//! for is kept on the right-hand side:
//!
//! ```text
//! (I + alpha_k diag(nu_k)) P~_k = p_lin_k - alpha_k (G_k - diag(nu_k) P_k).
//! ```
//!
//! With the thesis gain the bracket vanishes and this is eq. 3.20 as printed. Without the
//! bracket a harmonic that is absent from p_lin (p_lin_k = 0, e.g. above the number of STE
//! terms) would see a homogeneous system and stay zero for ever, so the printed iteration
//! can only converge to a point that satisfies the HB equations at the excited harmonics;
//! with it, every fixed point solves all H+1 harmonic equations, as Newton's do.

use num_complex::Complex64;

use super::fourier;
use super::residual::{HarmonicProblem, Workspace};
use super::{HbError, NotConvergedReason, PointSolution, PointStatus};

/// How the thesis's relaxation factors are applied (see module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Relaxation {
    /// The same factor for every harmonic.
    Constant { factor: f64 },
    /// `mean` for harmonic 0, `alternating` for harmonics 1..H.
    MeanAndAlternating { mean: f64, alternating: f64 },
    /// Start at `max`; halve on error growth (floor `min`); grow 10 % on decrease (cap `max`).
    Adaptive { min: f64, max: f64 },
}

/// Options of the describing-function (NLGRD) solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DescribingOptions {
    /// Relaxation scheme (default `Adaptive { min: 0.001, max: 0.13 }`, the thesis values).
    pub relaxation: Relaxation,
    /// Tolerance on the relative rms error of the unrelaxed update (thesis: 0.01).
    pub rms_tolerance: f64,
    /// Maximum number of fixed-point sweeps over all harmonics.
    pub max_iterations: usize,
    /// The iteration is declared divergent once the rms error exceeds this value.
    pub divergence_limit: f64,
}

impl Default for DescribingOptions {
    fn default() -> Self {
        Self {
            relaxation: Relaxation::Adaptive {
                min: 0.001,
                max: 0.13,
            },
            rms_tolerance: 0.01,
            max_iterations: 5000,
            divergence_limit: 1e6,
        }
    }
}

fn check_factor(what: &str, v: f64) -> Result<(), HbError> {
    if !(v.is_finite() && v > 0.0 && v <= 1.0) {
        return Err(HbError::OutOfRange {
            what: what.into(),
            value: v,
            reason: "a relaxation factor must lie in (0, 1]".into(),
        });
    }
    Ok(())
}

/// Solves one speed point with the describing-function fixed point from `initial` or from
/// the linear solution in permanent contact ([`HarmonicProblem::contact_coeffs`], the
/// thesis's first trial "linear response", shifted by the backlash at harmonic 0) if `None`.
pub fn solve_point_describing(
    problem: &HarmonicProblem,
    initial: Option<&[f64]>,
    opts: &DescribingOptions,
    ws: &mut Workspace,
) -> Result<PointSolution, HbError> {
    problem.validate()?;
    match opts.relaxation {
        Relaxation::Constant { factor } => check_factor("Relaxation::Constant::factor", factor)?,
        Relaxation::MeanAndAlternating { mean, alternating } => {
            check_factor("Relaxation::MeanAndAlternating::mean", mean)?;
            check_factor("Relaxation::MeanAndAlternating::alternating", alternating)?;
        }
        Relaxation::Adaptive { min, max } => {
            check_factor("Relaxation::Adaptive::min", min)?;
            check_factor("Relaxation::Adaptive::max", max)?;
            if min > max {
                return Err(HbError::OutOfRange {
                    what: "Relaxation::Adaptive::min".into(),
                    value: min,
                    reason: format!("must not exceed max = {max}"),
                });
            }
        }
    }
    if !(opts.rms_tolerance.is_finite() && opts.rms_tolerance > 0.0) {
        return Err(HbError::OutOfRange {
            what: "DescribingOptions::rms_tolerance".into(),
            value: opts.rms_tolerance,
            reason: "must be finite and > 0".into(),
        });
    }
    ws.ensure(problem);
    let n = problem.unknown_count();
    let mut x = std::mem::take(&mut ws.x);
    let mut x_new = std::mem::take(&mut ws.x_trial);
    let mut r = std::mem::take(&mut ws.r);
    match initial {
        Some(x0) if x0.len() != n => {
            let found = x0.len();
            ws.x = x;
            ws.x_trial = x_new;
            ws.r = r;
            return Err(HbError::DimensionMismatch {
                what: "initial coefficients".into(),
                expected: n,
                found,
            });
        }
        Some(x0) if x0.iter().any(|v| !v.is_finite()) => {
            let index = x0.iter().position(|v| !v.is_finite()).unwrap_or(0);
            ws.x = x;
            ws.x_trial = x_new;
            ws.r = r;
            return Err(HbError::NonFinite {
                what: "initial coefficients".into(),
                index,
            });
        }
        Some(x0) => x.copy_from_slice(x0),
        None => problem.write_contact_coeffs(&mut x),
    }
    let outcome = iterate(problem, opts, ws, &mut x, &mut x_new);
    // Report the true HB residual at the returned coefficients.
    let (iterations, reason) = outcome;
    let returned = if reason.is_none() { &x_new } else { &x };
    let relative_residual = match problem.residual(returned, &mut r, None, ws) {
        Ok(()) => problem.relative_norm(&r),
        Err(_) => f64::NAN,
    };
    let status = match reason {
        None if relative_residual.is_finite() => PointStatus::Converged {
            iterations,
            relative_residual,
        },
        None => PointStatus::NotConverged {
            iterations,
            relative_residual,
            reason: NotConvergedReason::NonFinite,
        },
        Some(reason) => PointStatus::NotConverged {
            iterations,
            relative_residual,
            reason,
        },
    };
    let solution = PointSolution {
        coeffs: returned.clone(),
        status,
        homotopy_steps: 0,
        fixed_point_iterations: 0,
    };
    ws.x = x;
    ws.x_trial = x_new;
    ws.r = r;
    Ok(solution)
}

/// Runs the fixed point; returns (iterations, None) on convergence with the answer in
/// `x_new`, or (iterations, Some(reason)) with the last iterate in `x`.
fn iterate(
    problem: &HarmonicProblem,
    opts: &DescribingOptions,
    ws: &mut Workspace,
    x: &mut [f64],
    x_new: &mut [f64],
) -> (usize, Option<NotConvergedReason>) {
    let h = problem.harmonics;
    let m = problem.coordinate_count();
    let nh = fourier::coefficient_count(h);
    // |dG/dQ| of coordinate j is at most the sum of its elements' bounds (k_j for a mesh).
    let mut bound = vec![0.0; m];
    for element in &problem.elements {
        for &c in element.coordinates() {
            bound[c] += element.stiffness_bound_n_per_m();
        }
    }
    let scale = problem.reference_scale_m();
    let tiny = 1e-12 * scale;
    let (mut lambda, lambda_min, lambda_max) = match opts.relaxation {
        Relaxation::Adaptive { min, max } => (max, min, max),
        Relaxation::Constant { factor } => (factor, factor, factor),
        Relaxation::MeanAndAlternating { alternating, .. } => {
            (alternating, alternating, alternating)
        }
    };
    let mut previous_error = f64::INFINITY;
    for iteration in 1..=opts.max_iterations {
        if x.iter().any(|v| !v.is_finite()) {
            return (iteration - 1, Some(NotConvergedReason::NonFinite));
        }
        problem.evaluate_nonlinear(x, ws, true);
        // Describing functions nu_{k,j} = G_{k,j} / P_{k,j}.
        for j in 0..m {
            // |dg/dp| <= k_j, so a single-harmonic gain lies in [-k_j, 0]; a larger |G/P|
            // means the harmonic is driven by the others, not by its own amplitude.
            let k_j = bound[j];
            let gamma0 = ws.mean_slope[j];
            for k in 0..=h {
                let p = if k == 0 {
                    Complex64::new(x[j * nh], 0.0)
                } else {
                    Complex64::new(x[j * nh + 2 * k - 1], x[j * nh + 2 * k])
                };
                let g = ws.g_harm[j * (h + 1) + k];
                ws.nu[j * (h + 1) + k] = if p.norm() > tiny && g.norm() <= k_j * p.norm() {
                    g / p
                } else {
                    Complex64::new(gamma0, 0.0)
                };
            }
        }
        // Quasi-linear systems (I + alpha_k diag(nu_k)) P~_k = p_lin_k, one per harmonic.
        for k in 0..=h {
            for i in 0..m {
                for j in 0..m {
                    let a = if k == 0 {
                        Complex64::new(problem.receptance[0][i * m + j].re, 0.0)
                    } else {
                        problem.receptance[k][i * m + j]
                    };
                    let delta = if i == j { 1.0 } else { 0.0 };
                    let entry = Complex64::new(delta, 0.0) + a * ws.nu[j * (h + 1) + k];
                    ws.quasi.matrix_mut()[i * m + j] = entry;
                }
                let mut rhs = if k == 0 {
                    Complex64::new(problem.linear_response[0][i].re, 0.0)
                } else {
                    problem.linear_response[k][i]
                };
                // Remainder alpha_k (G_k - nu_k P_k): zero (to round-off) for the thesis gain
                // nu = G / P, non-zero only where the small-amplitude gain stands in.
                for j in 0..m {
                    let a = if k == 0 {
                        Complex64::new(problem.receptance[0][i * m + j].re, 0.0)
                    } else {
                        problem.receptance[k][i * m + j]
                    };
                    let p = if k == 0 {
                        Complex64::new(x[j * nh], 0.0)
                    } else {
                        Complex64::new(x[j * nh + 2 * k - 1], x[j * nh + 2 * k])
                    };
                    let g = ws.g_harm[j * (h + 1) + k];
                    rhs -= a * (g - ws.nu[j * (h + 1) + k] * p);
                }
                ws.rhs[i] = rhs;
            }
            if !ws.quasi.factor() {
                return (iteration - 1, Some(NotConvergedReason::SingularSystem));
            }
            ws.quasi.solve(&mut ws.rhs);
            for i in 0..m {
                if k == 0 {
                    x_new[i * nh] = ws.rhs[i].re;
                } else {
                    x_new[i * nh + 2 * k - 1] = ws.rhs[i].re;
                    x_new[i * nh + 2 * k] = ws.rhs[i].im;
                }
            }
        }
        // rms error of the unrelaxed update.
        let mut d2 = 0.0;
        let mut p2 = 0.0;
        for (a, b) in x_new.iter().zip(x.iter()) {
            d2 += (a - b) * (a - b);
            p2 += a * a;
        }
        let error = d2.sqrt() / p2.sqrt().max(scale);
        if !error.is_finite() {
            return (iteration, Some(NotConvergedReason::NonFinite));
        }
        if error < opts.rms_tolerance {
            return (iteration, None);
        }
        if error > opts.divergence_limit {
            return (iteration, Some(NotConvergedReason::Diverged));
        }
        if let Relaxation::Adaptive { .. } = opts.relaxation {
            if error > previous_error {
                lambda = (0.5 * lambda).max(lambda_min);
            } else {
                lambda = (1.1 * lambda).min(lambda_max);
            }
        }
        previous_error = error;
        for j in 0..m {
            for c in 0..nh {
                let l = match opts.relaxation {
                    Relaxation::MeanAndAlternating { mean, alternating } => {
                        if c == 0 {
                            mean
                        } else {
                            alternating
                        }
                    }
                    _ => lambda,
                };
                let idx = j * nh + c;
                x[idx] += l * (x_new[idx] - x[idx]);
            }
        }
    }
    (opts.max_iterations, Some(NotConvergedReason::MaxIterations))
}
