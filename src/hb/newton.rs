//! Damped Newton on the harmonic-balance residual R(P) = P + alpha G(P) - p_lin = 0
//! (see residual.rs), with the exact AFT Jacobian J = I + alpha dG/dP.
//!
//! Step: J d = -r (LU with partial pivoting). Globalisation: backtracking line search on
//! ||r||_2 with the Armijo condition ||r(x + t d)|| <= (1 - 1e-4 t) ||r(x)||, t = 1, 1/2, ...
//! down to `min_step`; if that fails (or J is singular, e.g. when every sample of some mesh
//! lies inside the gap, where dG/dP = -k I cancels the receptance at k = 0), up to
//! `levenberg_attempts` Levenberg-Marquardt steps (J^T J + mu D) d = -J^T r with
//! D = diag(J^T J) and mu = 1e-3, 1e-2, ... are tried (Nocedal & Wright 2006, ch. 10-11).
//! A Newton step on a dead zone is exact once the set of samples inside the gap stops
//! changing, so convergence is normally quadratic to round-off after a few steps.
//!
//! Convergence test: ||r||_2 <= tol * s with s = max(||p_lin||_2, max_j b_j)
//! ([`HarmonicProblem::reference_scale_m`]); r and p_lin are in metres, so this is a
//! relative error of the mesh displacement harmonics. Default tol = 1e-10: six orders of
//! magnitude above the round-off of an N-point FFT, and far below any engineering need.
//!
//! Fallbacks when damped Newton fails from the given start (a local minimum of ||r||,
//! typically the ghost of a fold just past the end of a branch): the amplitude homotopy
//! of homotopy.rs, then the relaxed fixed point of describing.rs; each hands its end point
//! to Newton, so a converged point always meets the Newton tolerance.
//!
//! The inner loop allocates nothing: all vectors live in the [`Workspace`].

use super::describing::{solve_point_describing, DescribingOptions};
use super::homotopy::{amplitude_homotopy, HomotopyOptions};
use super::residual::{HarmonicProblem, Workspace};
use super::{HbError, NotConvergedReason, PointSolution, PointStatus};
use crate::linalg::DenseLu;

/// Options of the damped Newton solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Maximum number of accepted Newton (or Levenberg-Marquardt) steps.
    pub max_iterations: usize,
    /// Tolerance on ||r||_2 / s (dimensionless, see module docs).
    pub relative_tolerance: f64,
    /// Smallest line-search step fraction tried before falling back to Levenberg-Marquardt.
    pub min_step: f64,
    /// Number of Levenberg-Marquardt damping values tried when the line search fails.
    pub levenberg_attempts: usize,
    /// Stall test: Newton stops (reason `Stalled`) if ||r|| has not halved over this many
    /// accepted steps; a Newton iteration that is getting anywhere gains far more. This
    /// hands the ghost of a fold to the homotopy early instead of spending the iteration
    /// limit there. 0 disables the test.
    pub stall_iterations: usize,
    /// Globalisation when damped Newton fails from the given start: the excitation-
    /// amplitude homotopy from the static contact solution, then Newton from its end point
    /// (`None`: report the failure of damped Newton as it is).
    pub homotopy: Option<HomotopyOptions>,
    /// Last-resort globalisation when the homotopy fails too: the thesis's relaxed fixed
    /// point (describing functions) from the linear start, polished by Newton. The two
    /// fail in different places (the homotopy where the kinks of the dead zone fold its
    /// path, the fixed point at superharmonic resonances), so together they leave fewer
    /// failures than either. `None`: no such fallback.
    pub fixed_point: Option<DescribingOptions>,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            relative_tolerance: 1e-10,
            min_step: 1.0 / 1024.0,
            levenberg_attempts: 8,
            stall_iterations: 10,
            homotopy: Some(HomotopyOptions::default()),
            fixed_point: Some(DescribingOptions {
                // Only a starting point for the polish is needed.
                rms_tolerance: 1e-6,
                max_iterations: 3000,
                ..DescribingOptions::default()
            }),
        }
    }
}

/// Solves one speed point by damped Newton from `initial` (mesh-major coefficients, m) or
/// from the linear solution in permanent contact ([`HarmonicProblem::contact_coeffs`],
/// P = p_lin shifted by the backlash at harmonic 0) if `None`. If damped Newton fails,
/// the fallbacks of `opts` run in turn (amplitude homotopy, then the relaxed fixed point),
/// each followed by a Newton polish, so a Converged status always means the Newton
/// tolerance was met. Errors only for invalid input; failure to converge is returned as
/// [`PointStatus::NotConverged`] with the last iterate.
pub fn solve_point(
    problem: &HarmonicProblem,
    initial: Option<&[f64]>,
    opts: &NewtonOptions,
    ws: &mut Workspace,
) -> Result<PointSolution, HbError> {
    let first = newton_with_homotopy(problem, initial, opts, ws)?;
    let Some(fp_opts) = opts.fixed_point.as_ref() else {
        return Ok(first);
    };
    if first.status.is_converged() {
        return Ok(first);
    }
    let fixed = solve_point_describing(problem, None, fp_opts, ws)?;
    let fp_iterations = fixed.status.iterations();
    if fixed.status.is_converged() {
        let polish_opts = NewtonOptions {
            homotopy: None,
            fixed_point: None,
            ..*opts
        };
        let polished = newton_with_homotopy(problem, Some(&fixed.coeffs), &polish_opts, ws)?;
        if let PointStatus::Converged {
            iterations,
            relative_residual,
        } = polished.status
        {
            return Ok(PointSolution {
                coeffs: polished.coeffs,
                status: PointStatus::Converged {
                    iterations: first.status.iterations() + iterations,
                    relative_residual,
                },
                homotopy_steps: first.homotopy_steps,
                fixed_point_iterations: fp_iterations,
            });
        }
    }
    Ok(PointSolution {
        fixed_point_iterations: fp_iterations,
        ..first
    })
}

/// Damped Newton, then (if configured) the amplitude homotopy and a Newton polish.
fn newton_with_homotopy(
    problem: &HarmonicProblem,
    initial: Option<&[f64]>,
    opts: &NewtonOptions,
    ws: &mut Workspace,
) -> Result<PointSolution, HbError> {
    problem.validate()?;
    if !(opts.relative_tolerance.is_finite() && opts.relative_tolerance > 0.0) {
        return Err(HbError::OutOfRange {
            what: "NewtonOptions::relative_tolerance".into(),
            value: opts.relative_tolerance,
            reason: "must be finite and > 0".into(),
        });
    }
    if !(opts.min_step > 0.0 && opts.min_step <= 1.0) {
        return Err(HbError::OutOfRange {
            what: "NewtonOptions::min_step".into(),
            value: opts.min_step,
            reason: "must lie in (0, 1]".into(),
        });
    }
    ws.ensure(problem);
    let n = problem.unknown_count();
    // Move the buffers out so that `ws` can be lent to the residual (no allocation).
    let mut b = NewtonBuffers {
        x: std::mem::take(&mut ws.x),
        r: std::mem::take(&mut ws.r),
        jac: std::mem::take(&mut ws.jac),
        x_trial: std::mem::take(&mut ws.x_trial),
        r_trial: std::mem::take(&mut ws.r_trial),
        jac_trial: std::mem::take(&mut ws.jac_trial),
        step: std::mem::take(&mut ws.step),
        lu: std::mem::take(&mut ws.lu),
        normal: std::mem::take(&mut ws.normal),
        gradient: std::mem::take(&mut ws.gradient),
    };
    match initial {
        Some(x0) => {
            if x0.len() != n {
                b.restore(ws);
                return Err(HbError::DimensionMismatch {
                    what: "initial coefficients".into(),
                    expected: n,
                    found: x0.len(),
                });
            }
            if let Some(index) = x0.iter().position(|v| !v.is_finite()) {
                b.restore(ws);
                return Err(HbError::NonFinite {
                    what: "initial coefficients".into(),
                    index,
                });
            }
            b.x.copy_from_slice(x0);
        }
        None => problem.write_contact_coeffs(&mut b.x),
    }
    let mut status = iterate(problem, opts, ws, &mut b, n);
    let mut homotopy_steps = 0;
    if let (false, Some(hopts)) = (status.is_converged(), opts.homotopy.as_ref()) {
        // The homotopy writes its end point into `step`, free between Newton iterations.
        let outcome = amplitude_homotopy(problem, hopts, ws, &mut b.step);
        if outcome.reached {
            let failed_x = std::mem::replace(&mut b.x, std::mem::take(&mut b.step));
            b.step = failed_x;
            let polished = iterate(problem, opts, ws, &mut b, n);
            let total = status.iterations() + outcome.solves + polished.iterations();
            homotopy_steps = outcome.steps;
            status = match polished {
                PointStatus::Converged {
                    relative_residual, ..
                } => PointStatus::Converged {
                    iterations: total,
                    relative_residual,
                },
                PointStatus::NotConverged {
                    relative_residual,
                    reason,
                    ..
                } => PointStatus::NotConverged {
                    iterations: total,
                    relative_residual,
                    reason,
                },
            };
        } else if let PointStatus::NotConverged {
            iterations,
            relative_residual,
            reason,
        } = status
        {
            homotopy_steps = outcome.steps;
            status = PointStatus::NotConverged {
                iterations: iterations + outcome.solves,
                relative_residual,
                reason,
            };
        }
    }
    let solution = PointSolution {
        coeffs: b.x.clone(),
        status,
        homotopy_steps,
        fixed_point_iterations: 0,
    };
    b.restore(ws);
    Ok(solution)
}

struct NewtonBuffers {
    x: Vec<f64>,
    r: Vec<f64>,
    jac: Vec<f64>,
    x_trial: Vec<f64>,
    r_trial: Vec<f64>,
    jac_trial: Vec<f64>,
    step: Vec<f64>,
    lu: DenseLu<f64>,
    normal: Vec<f64>,
    gradient: Vec<f64>,
}

impl NewtonBuffers {
    fn restore(self, ws: &mut Workspace) {
        ws.x = self.x;
        ws.r = self.r;
        ws.jac = self.jac;
        ws.x_trial = self.x_trial;
        ws.r_trial = self.r_trial;
        ws.jac_trial = self.jac_trial;
        ws.step = self.step;
        ws.lu = self.lu;
        ws.normal = self.normal;
        ws.gradient = self.gradient;
    }
}

fn norm2(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Evaluates r (and J if `with_jacobian`) at `x_trial`; returns ||r_trial|| or None if not
/// finite. A trial that may well be rejected (a backtracking or Levenberg-Marquardt step)
/// is evaluated without J, and J is added by [`complete_trial`] once it is accepted, where
/// the residual is the same to the bit either way (not for a varying mesh stiffness or a
/// sampled law: [`deferred_jacobians`]); most such trials are rejected.
fn evaluate_trial(
    problem: &HarmonicProblem,
    ws: &mut Workspace,
    b: &mut NewtonBuffers,
    with_jacobian: bool,
) -> Option<f64> {
    let jac = with_jacobian.then_some(&mut b.jac_trial[..]);
    match problem.residual(&b.x_trial, &mut b.r_trial, jac, ws) {
        Ok(()) => Some(norm2(&b.r_trial)),
        Err(_) => None,
    }
}

/// Whether trials that may be rejected are evaluated without their Jacobian: only where
/// that leaves the residual's rounding unchanged.
fn deferred_jacobians(problem: &HarmonicProblem) -> bool {
    !problem
        .elements
        .iter()
        .any(|e| e.residual_rounding_depends_on_jacobian())
}

/// J at an accepted trial that [`evaluate_trial`] evaluated without it (r is recomputed, to
/// the same values). False if J is not finite.
fn complete_trial(problem: &HarmonicProblem, ws: &mut Workspace, b: &mut NewtonBuffers) -> bool {
    problem
        .residual(&b.x_trial, &mut b.r_trial, Some(&mut b.jac_trial), ws)
        .is_ok()
}

/// J^T J (n x n, row-major) and J^T r of the row-major n x n `jac`, each entry summed over
/// the rows k in ascending order (the same rounding as the column-by-column products), row
/// by row of J so that the inner loop runs over contiguous memory; J^T J is symmetric and
/// its lower triangle is the mirror of the upper one (a b = b a exactly).
fn normal_equations(
    jac: &[f64],
    r: &[f64],
    n: usize,
    normal: &mut Vec<f64>,
    gradient: &mut Vec<f64>,
) {
    // Sized on first use (the workspace leaves them empty). Not zeroed: row k = 0 stores
    // 0.0 + a b (the value, sign of zero included, of adding to a zeroed entry), the other
    // rows add, and the lower triangle is only ever the mirror written below.
    normal.resize(n * n, 0.0);
    gradient.resize(n, 0.0);
    for k in 0..n {
        let row = &jac[k * n..(k + 1) * n];
        for i in 0..n {
            let a = row[i];
            let out = &mut normal[i * n + i..(i + 1) * n];
            if k == 0 {
                gradient[i] = 0.0 + a * r[k];
                for (o, &b) in out.iter_mut().zip(&row[i..]) {
                    *o = 0.0 + a * b;
                }
            } else {
                gradient[i] += a * r[k];
                for (o, &b) in out.iter_mut().zip(&row[i..]) {
                    *o += a * b;
                }
            }
        }
    }
    for i in 0..n {
        for j in 0..i {
            normal[i * n + j] = normal[j * n + i];
        }
    }
}

/// True if the row-major n x n matrix `jac` is the identity exactly (zeros of either sign).
/// Exits at the first other entry: the first row of a Jacobian with any non-linear term in
/// play usually differs already.
fn is_identity(jac: &[f64], n: usize) -> bool {
    jac.chunks_exact(n).enumerate().all(|(i, row)| {
        row.iter()
            .enumerate()
            .all(|(j, &v)| v == if i == j { 1.0 } else { 0.0 })
    })
}

/// Backtracking along `b.step` from `b.x`: the first t = 1, 1/2, ... (down to
/// `opts.min_step`) whose residual norm falls below (1 - 1e-4 t) `norm`, left in the trial
/// buffers with its Jacobian; its norm, or `None`.
fn line_search(
    problem: &HarmonicProblem,
    opts: &NewtonOptions,
    ws: &mut Workspace,
    b: &mut NewtonBuffers,
    n: usize,
    norm: f64,
    defer: bool,
) -> Option<f64> {
    let mut t = 1.0;
    while t >= opts.min_step {
        for i in 0..n {
            b.x_trial[i] = b.x[i] + t * b.step[i];
        }
        // The full step is usually taken: it gets its Jacobian with its residual.
        let with_jacobian = t == 1.0 || !defer;
        if let Some(nt) = evaluate_trial(problem, ws, b, with_jacobian) {
            // A trial whose J is not finite counts as rejected, as when r and J were
            // evaluated together.
            if nt <= (1.0 - 1e-4 * t) * norm && (with_jacobian || complete_trial(problem, ws, b)) {
                return Some(nt);
            }
        }
        t *= 0.5;
    }
    None
}

fn iterate(
    problem: &HarmonicProblem,
    opts: &NewtonOptions,
    ws: &mut Workspace,
    b: &mut NewtonBuffers,
    n: usize,
) -> PointStatus {
    let scale = problem.reference_scale_m();
    let rel = |norm: f64| if scale > 0.0 { norm / scale } else { norm };
    if problem
        .residual(&b.x, &mut b.r, Some(&mut b.jac), ws)
        .is_err()
    {
        return PointStatus::NotConverged {
            iterations: 0,
            relative_residual: f64::NAN,
            reason: NotConvergedReason::NonFinite,
        };
    }
    let defer = deferred_jacobians(problem);
    let mut norm = norm2(&b.r);
    let mut iterations = 0;
    let mut checkpoint = norm;
    loop {
        if rel(norm) <= opts.relative_tolerance {
            return PointStatus::Converged {
                iterations,
                relative_residual: rel(norm),
            };
        }
        if iterations >= opts.max_iterations {
            return PointStatus::NotConverged {
                iterations,
                relative_residual: rel(norm),
                reason: NotConvergedReason::MaxIterations,
            };
        }
        let mut accepted = None;
        // J = I exactly (no element's correction force varies along the orbit: a mesh in
        // contact all period, a bearing that stays inside its clearance): the step is -r,
        // which the LU of I would return to the bit (its multipliers and updates are zeros),
        // without the factorisation.
        if is_identity(&b.jac, n) {
            for i in 0..n {
                b.step[i] = -b.r[i];
            }
            accepted = line_search(problem, opts, ws, b, n, norm, defer);
        } else {
            // Newton direction with backtracking. The factorisation takes J's buffer where
            // nothing reads J after it (the Levenberg-Marquardt fallback does; an accepted
            // step brings its own J, and a failed one ends the solve): on the two-stage sweep
            // the copy was 1.7 % of the instructions.
            if opts.levenberg_attempts > 0 {
                b.lu.matrix_mut().copy_from_slice(&b.jac);
            } else {
                b.lu.swap_matrix(&mut b.jac);
            }
            if b.lu.factor() {
                for i in 0..n {
                    b.step[i] = -b.r[i];
                }
                b.lu.solve(&mut b.step);
                accepted = line_search(problem, opts, ws, b, n, norm, defer);
            }
        }
        // Levenberg-Marquardt fallback.
        if accepted.is_none() && opts.levenberg_attempts > 0 {
            normal_equations(&b.jac, &b.r, n, &mut b.normal, &mut b.gradient);
            let dmax = (0..n).fold(0.0f64, |s, i| s.max(b.normal[i * n + i]));
            let mut mu = 1e-3;
            for _ in 0..opts.levenberg_attempts {
                let damped = b.lu.matrix_mut();
                damped.copy_from_slice(&b.normal);
                for i in 0..n {
                    // Marquardt scaling, floored so that a zero column still gets damped.
                    let d = b.normal[i * n + i].max(1e-12 * dmax);
                    damped[i * n + i] += mu * d;
                }
                if b.lu.factor() {
                    for i in 0..n {
                        b.step[i] = -b.gradient[i];
                    }
                    b.lu.solve(&mut b.step);
                    for i in 0..n {
                        b.x_trial[i] = b.x[i] + b.step[i];
                    }
                    if let Some(nt) = evaluate_trial(problem, ws, b, !defer) {
                        if nt < norm && (!defer || complete_trial(problem, ws, b)) {
                            accepted = Some(nt);
                            break;
                        }
                    }
                }
                mu *= 10.0;
            }
        }
        match accepted {
            Some(nt) => {
                std::mem::swap(&mut b.x, &mut b.x_trial);
                std::mem::swap(&mut b.r, &mut b.r_trial);
                std::mem::swap(&mut b.jac, &mut b.jac_trial);
                norm = nt;
                iterations += 1;
                if opts.stall_iterations > 0 && iterations % opts.stall_iterations == 0 {
                    if norm > 0.5 * checkpoint && rel(norm) > opts.relative_tolerance {
                        return PointStatus::NotConverged {
                            iterations,
                            relative_residual: rel(norm),
                            reason: NotConvergedReason::Stalled,
                        };
                    }
                    checkpoint = norm;
                }
            }
            None => {
                return PointStatus::NotConverged {
                    iterations,
                    relative_residual: rel(norm),
                    reason: NotConvergedReason::LineSearchFailed,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{is_identity, normal_equations};

    /// The identity test behind Newton's shortcut: zeros of either sign count, any other
    /// entry (a last-bit departure from 1, a tiny off-diagonal term, a NaN) does not.
    #[test]
    fn identity_test_accepts_signed_zeros_only() {
        let n = 5;
        let mut eye = vec![0.0; n * n];
        for i in 0..n {
            eye[i * n + i] = 1.0;
        }
        assert!(is_identity(&eye, n));
        eye[3] = -0.0;
        assert!(is_identity(&eye, n));
        for (at, v) in [
            (0, 1.0 + f64::EPSILON),
            (n * n - 1, 1.0 - f64::EPSILON / 2.0),
            (7, 1e-300),
            (24, f64::NAN),
            (12, -1.0),
        ] {
            let mut m = eye.clone();
            m[at] = v;
            assert!(!is_identity(&m, n), "entry {at} = {v}");
        }
    }

    /// The row-by-row normal equations equal the column products entry for entry, bit for
    /// bit (the Levenberg-Marquardt steps must not change with the loop order).
    #[test]
    fn normal_equations_equal_the_column_products_bit_for_bit() {
        let n = 7;
        let jac: Vec<f64> = (0..n * n)
            .map(|i| ((i * 37 % 23) as f64 - 11.0) / 3.0 + 1e-3 * i as f64)
            .collect();
        let r: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let (mut normal, mut gradient) = (vec![f64::NAN; n * n], vec![f64::NAN; n]);
        normal_equations(&jac, &r, n, &mut normal, &mut gradient);
        for i in 0..n {
            let mut g = 0.0;
            for k in 0..n {
                g += jac[k * n + i] * r[k];
            }
            assert_eq!(gradient[i].to_bits(), g.to_bits());
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += jac[k * n + i] * jac[k * n + j];
                }
                assert_eq!(normal[i * n + j].to_bits(), s.to_bits(), "({i}, {j})");
            }
        }
    }
}
