//! Pseudo-arclength continuation of harmonic-balance solutions in a parameter (the speed),
//! through folds, with step control; and the location of points on the traced curve where
//! a test function changes sign (folds, stability changes).
//!
//! The solution curve R(x, lambda) = 0 (x: the coefficients of the problem built by
//! `problem_at(lambda)`, lambda: the parameter) is followed in scaled coordinates
//! u = (x / x_s, lambda / lambda_s) with arclength s in those units (Keller 1977; Allgower &
//! Georg 2003, ch. 2 and 10):
//!
//! ```text
//!   tangent:    [ J x_s / x_s , R_lambda lambda_s / x_s ; t_prev^T ] t = e_{n+1},  |t| = 1
//!   predictor:  u_p = u + h t
//!   corrector:  local parameterisation (Rheinboldt 1986): one coordinate i* is held at its
//!               predicted value and Newton solves R = 0 for the others. i* = lambda (plain
//!               Newton at fixed speed: quadratic, one condensed problem per step) unless the
//!               curve is steep (|t_lambda| < 0.05) because J_x is nearly singular (a fold:
//!               ||J^-1 R_lambda|| > 10 ||R_lambda||); then i* is the x_i of largest |t_i|
//!               and lambda moves (bordered Newton with the chord R_lambda of the last
//!               tangent). A narrow resonance makes the curve steep with J_x near I, and
//!               keeps the fixed speed. When the fixed-speed corrector fails, the step is
//!               retried with the speed free (a grazing contact can turn the curve
//!               abruptly without J_x announcing it)
//! ```
//!
//! R_lambda is a forward difference with step 1e-6 lambda (the condensed receptances are
//! smooth in speed; the chord is only used in the corrector's Jacobian and the tangent).
//!
//! Step control: a step is accepted when the corrector converges, the corrected point lies
//! within half a step and within four times `predictor_error` of the prediction, and the
//! tangent turned by at most `max_turn_rad` (these guard against a jump to another part of
//! the curve); the next step is h sqrt(predictor_error / error) (the predictor error grows
//! like h^2 kappa / 2, kappa the curvature), within [h/2, 2h] and shrunk by 0.7 after a
//! slow corrector; a rejected step is halved down to `min_step`. Measuring the error in
//! absolute scaled units (not the turning of the tangent) lets the trace step over
//! features too small to matter, such as a high harmonic of tiny amplitude passing a
//! lightly damped mode, while a DSLR peak of a few per cent of the scale is resolved. The caller may cap the parameter change per
//! step as a function of the parameter ([`StepLimit`]): the sweep uses it to resolve narrow
//! resonances that a large step would straddle before the curvature could be felt.
//!
//! Location ([`Continuation::locate`]): a test function f of the corrected points (the
//! parameter component of the tangent for a fold, |mu| - 1 for a stability change) that
//! changes sign between two consecutive points is driven to zero by the Illinois variant of
//! regula falsi on the arclength from the first point; every trial point is predicted along
//! that point's tangent and corrected as above.

use super::newton::{solve_point, NewtonOptions};
use super::residual::{HarmonicProblem, Workspace};
use super::HbError;
use crate::linalg::DenseLu;
use std::sync::Arc;

/// |d parameter / ds| (scaled) above which the corrector holds the parameter fixed.
const FIXED_PARAMETER_RATE: f64 = 0.05;
/// ||J^-1 R_lambda|| / ||R_lambda|| below which J_x counts as far from singular, so that the
/// corrector holds the parameter fixed however steep the curve.
const WELL_CONDITIONED_AMPLIFICATION: f64 = 10.0;

/// Options of the continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationOptions {
    /// First step (scaled arclength).
    pub initial_step: f64,
    /// Smallest step before the continuation gives up.
    pub min_step: f64,
    /// Largest step.
    pub max_step: f64,
    /// Largest angle between the tangents of two consecutive points (rad): a guard against
    /// jumping to another part of the curve, not the step control.
    pub max_turn_rad: f64,
    /// Target distance (scaled) between predicted and corrected points: the step control
    /// aims at it (the error grows like the square of the step); a step whose error exceeds
    /// four times it is rejected.
    pub predictor_error: f64,
    /// Corrector tolerance on ||R||_2 / s (the problem's reference scale), as Newton's.
    pub tolerance: f64,
    /// Corrector iterations per step.
    pub max_corrector_iterations: usize,
    /// Largest number of accepted steps of one trace.
    pub max_steps: usize,
    /// Location tolerance: the bracket (scaled arclength) at which [`Continuation::locate`]
    /// stops if the test function has not reached its tolerance.
    pub location_tolerance: f64,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        Self {
            initial_step: 0.01,
            min_step: 1e-7,
            max_step: 0.1,
            max_turn_rad: 0.8,
            predictor_error: 0.01,
            tolerance: 1e-10,
            max_corrector_iterations: 12,
            max_steps: 5_000,
            location_tolerance: 1e-9,
        }
    }
}

impl ContinuationOptions {
    /// Checks that every option is usable; the error names the option.
    pub fn validate(&self) -> Result<(), HbError> {
        let bad = |what: &str, value: f64, reason: &str| {
            Err(HbError::OutOfRange {
                what: what.into(),
                value,
                reason: reason.into(),
            })
        };
        for (what, v) in [
            ("initial_step", self.initial_step),
            ("min_step", self.min_step),
            ("max_step", self.max_step),
            ("max_turn_rad", self.max_turn_rad),
            ("predictor_error", self.predictor_error),
            ("tolerance", self.tolerance),
            ("location_tolerance", self.location_tolerance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(what, v, "must be finite and > 0");
            }
        }
        if self.min_step > self.max_step {
            return bad("min_step", self.min_step, "must not exceed max_step");
        }
        if self.max_turn_rad >= std::f64::consts::PI {
            return bad("max_turn_rad", self.max_turn_rad, "must be below pi");
        }
        if self.max_corrector_iterations == 0 {
            return bad("max_corrector_iterations", 0.0, "must be at least 1");
        }
        Ok(())
    }
}

/// Scales of the arclength metric: a coefficient change of `coefficient` (m) counts as
/// much as a parameter change of `parameter`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    pub coefficient: f64,
    pub parameter: f64,
}

/// A point of a traced curve.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContinuationPoint {
    /// Parameter (the speed, in the unit `problem_at` takes).
    pub parameter: f64,
    /// Coefficients (the problem's layout).
    pub coeffs: Vec<f64>,
    /// Unit tangent in scaled coordinates, n + 1 entries (parameter last), oriented along
    /// the direction of the trace.
    pub tangent: Vec<f64>,
    /// Scaled arclength from the start of the trace.
    pub arclength: f64,
    /// Corrector iterations of this point.
    pub iterations: usize,
    /// Relative residual of the accepted point.
    pub relative_residual: f64,
    /// Scaled distance between the predicted and the corrected point (0 for a start).
    pub predictor_error: f64,
}

impl ContinuationPoint {
    /// d parameter / d s (scaled): its sign says whether the curve goes up or down in speed.
    pub fn parameter_rate(&self) -> f64 {
        self.tangent[self.tangent.len() - 1]
    }
}

/// Why a trace ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceEnd {
    /// The parameter reached the bound it was heading for (a point lies on it).
    Bound,
    /// The caller's stop test held.
    Stopped,
    /// The step fell below `min_step` (the corrector failed): the point where it stopped is
    /// the last one.
    StepTooSmall,
    /// `max_steps` accepted steps.
    MaxSteps,
    /// The trace ran over an earlier part of itself: the curve is closed.
    Closed,
}

/// Largest parameter change allowed for a step starting at a parameter value, in the
/// parameter's unit (`f64::INFINITY` for none).
pub type StepLimit<'a> = &'a (dyn Fn(f64) -> f64 + Sync);

/// A traced curve.
#[derive(Debug, Clone)]
pub struct Trace {
    pub points: Vec<ContinuationPoint>,
    pub end: TraceEnd,
    /// Condensed problems built (the cost driver).
    pub problems_built: usize,
}

/// The continuation of one family of problems (see the module doc).
pub struct Continuation<'a, E> {
    problem_at: &'a (dyn Fn(f64) -> Result<HarmonicProblem, E> + Sync),
    scales: Scales,
    opts: ContinuationOptions,
    ws: Option<Workspace>,
    cache: Vec<(f64, HarmonicProblem)>,
    /// The last few linearisations: [`Continuation::point_at`] asks again for the tangent of
    /// a point whose tangent was just computed (the bisections of `locate`).
    linearised: Vec<Linearisation>,
    /// R and J at the last point a corrector converged to: the tangent there asks for them
    /// again ([`Continuation::linearise`]), and the corrector's last residual evaluation
    /// made exactly these numbers.
    at_solution: Option<SolutionJacobian>,
    /// The buffers of the last tangent's bordered factorisation, kept for the next tangent of
    /// the same order (it fills the whole matrix first). The bordered corrector, rarer, makes
    /// its own.
    lu: Option<DenseLu<f64>>,
    built: usize,
}

/// R (m) and J at one (parameter, coefficients).
struct SolutionJacobian {
    parameter: f64,
    coeffs: Vec<f64>,
    residual: Vec<f64>,
    jacobian: Vec<f64>,
}

/// R (m), J and R_lambda at one (parameter, coefficients), with the problem's reference
/// scale (m): what [`Continuation::linearise`] returns.
#[derive(Clone)]
struct Linearisation {
    parameter: f64,
    coeffs: Vec<f64>,
    residual: Vec<f64>,
    /// Shared with the callers that read it (the tangent), not copied: n x n entries.
    jacobian: Arc<Vec<f64>>,
    r_lambda: Vec<f64>,
    scale_m: f64,
}

/// Linearisations kept by [`Continuation::linearise`], at most, and the most Jacobian
/// entries they may hold together (16 MB): a big problem keeps fewer.
const LINEARISATIONS_KEPT: usize = 8;
const LINEARISATION_ENTRIES: usize = 1 << 21;

/// Errors of the continuation: building a problem failed, or the problem was invalid.
#[derive(Debug, thiserror::Error)]
pub enum ContinuationError<E: std::error::Error + 'static> {
    #[error("building the problem at parameter {parameter} failed: {source}")]
    Problem {
        parameter: f64,
        #[source]
        source: E,
    },
    #[error(transparent)]
    Hb(#[from] HbError),
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl<'a, E: std::error::Error + 'static> Continuation<'a, E> {
    /// A continuation of the problems `problem_at(parameter)`.
    pub fn new(
        problem_at: &'a (dyn Fn(f64) -> Result<HarmonicProblem, E> + Sync),
        scales: Scales,
        opts: ContinuationOptions,
    ) -> Result<Self, ContinuationError<E>> {
        opts.validate()?;
        if !(scales.coefficient > 0.0 && scales.parameter > 0.0) {
            return Err(HbError::OutOfRange {
                what: "continuation scales".into(),
                value: scales.coefficient.min(scales.parameter),
                reason: "must be > 0".into(),
            }
            .into());
        }
        Ok(Self {
            problem_at,
            scales,
            opts,
            ws: None,
            cache: Vec::new(),
            linearised: Vec::new(),
            at_solution: None,
            lu: None,
            built: 0,
        })
    }

    /// Options in use.
    pub fn options(&self) -> &ContinuationOptions {
        &self.opts
    }

    /// Condensed problems built so far.
    pub fn problems_built(&self) -> usize {
        self.built
    }

    /// The problem at `parameter` (a few recent ones are cached: the corrector and the
    /// tangent revisit them).
    pub fn problem(&mut self, parameter: f64) -> Result<HarmonicProblem, ContinuationError<E>> {
        if let Some((_, p)) = self.cache.iter().find(|(q, _)| *q == parameter) {
            return Ok(p.clone());
        }
        let p = (self.problem_at)(parameter)
            .map_err(|source| ContinuationError::Problem { parameter, source })?;
        self.keep(parameter, p.clone());
        Ok(p)
    }

    /// Puts a problem just built into the cache of recent ones.
    fn keep(&mut self, parameter: f64, problem: HarmonicProblem) {
        self.built += 1;
        if self.cache.len() >= 4 {
            self.cache.remove(0);
        }
        self.cache.push((parameter, problem));
    }

    /// LU buffers for systems of order `n`: the kept ones if they have that order.
    fn dense_lu(&mut self, n: usize) -> DenseLu<f64> {
        match self.lu.take() {
            Some(lu) if lu.order() == n => lu,
            _ => DenseLu::new(n),
        }
    }

    fn workspace(&mut self, p: &HarmonicProblem) -> Workspace {
        let mut ws = self.ws.take().unwrap_or_else(|| Workspace::new(p));
        ws.ensure(p);
        ws
    }

    /// Step of the forward difference for R_lambda.
    fn difference_step(parameter: f64, scale: f64) -> f64 {
        1e-6 * parameter.abs().max(scale)
    }

    /// R (m) and J at (x, parameter), and R_lambda (m per parameter unit) by a forward
    /// difference.
    fn linearise(
        &mut self,
        parameter: f64,
        x: &[f64],
    ) -> Result<(Vec<f64>, Arc<Vec<f64>>, Vec<f64>, f64), ContinuationError<E>> {
        // The same (parameter, x) gives the same numbers: a kept one is returned as it was.
        if let Some(l) = self
            .linearised
            .iter()
            .find(|l| l.parameter == parameter && l.coeffs == x)
        {
            return Ok((
                l.residual.clone(),
                Arc::clone(&l.jacobian),
                l.r_lambda.clone(),
                l.scale_m,
            ));
        }
        let p = self.problem(parameter)?;
        let n = x.len();
        let mut ws = self.workspace(&p);
        let (r, jac, res) = match self
            .at_solution
            .take()
            .filter(|s| s.parameter == parameter && s.coeffs == x)
        {
            Some(s) => (s.residual, s.jacobian, Ok(())),
            None => {
                let mut r = vec![0.0; n];
                let mut jac = vec![0.0; n * n];
                let res = p.residual(x, &mut r, Some(&mut jac), &mut ws);
                (r, jac, res)
            }
        };
        let delta = Self::difference_step(parameter, self.scales.parameter);
        let p2 = self.problem(parameter + delta)?;
        let mut r2 = vec![0.0; n];
        let res2 = p2.residual(x, &mut r2, None, &mut ws);
        self.ws = Some(ws);
        res?;
        res2?;
        let r_lambda: Vec<f64> = r2.iter().zip(&r).map(|(a, b)| (a - b) / delta).collect();
        let jac = Arc::new(jac);
        let kept = (LINEARISATION_ENTRIES / (n * n).max(1)).clamp(1, LINEARISATIONS_KEPT);
        while self.linearised.len() >= kept {
            self.linearised.remove(0);
        }
        self.linearised.push(Linearisation {
            parameter,
            coeffs: x.to_vec(),
            residual: r.clone(),
            jacobian: Arc::clone(&jac),
            r_lambda: r_lambda.clone(),
            scale_m: p.reference_scale_m(),
        });
        Ok((r, jac, r_lambda, p.reference_scale_m()))
    }

    /// R_lambda at (parameter, x), the one [`Self::linearise`] gives, without copying a kept
    /// R and J out or solving for the tangent: what a predictor from a point that carries
    /// its tangent needs (the trials of [`Self::locate`] from the points found before).
    fn r_lambda(&mut self, parameter: f64, x: &[f64]) -> Result<Vec<f64>, ContinuationError<E>> {
        if let Some(l) = self
            .linearised
            .iter()
            .find(|l| l.parameter == parameter && l.coeffs == x)
        {
            return Ok(l.r_lambda.clone());
        }
        self.linearise(parameter, x)
            .map(|(_, _, r_lambda, _)| r_lambda)
    }

    /// Unit tangent (scaled) at a solution, oriented along `previous` (or along
    /// `direction` times the parameter axis when there is none).
    pub fn tangent(
        &mut self,
        parameter: f64,
        x: &[f64],
        previous: Option<&[f64]>,
        direction: f64,
    ) -> Result<(Vec<f64>, Vec<f64>), ContinuationError<E>> {
        let n = x.len();
        let (_, jac, r_lambda, _) = self.linearise(parameter, x)?;
        let (xs, ls) = (self.scales.coefficient, self.scales.parameter);
        let mut reference = vec![0.0; n + 1];
        match previous {
            Some(t) => reference.copy_from_slice(t),
            None => reference[n] = direction.signum(),
        }
        // Bordered system, rows scaled by 1 / x_s: [J, R_lambda l_s / x_s; t_ref^T] t = e_{n+1}.
        // It is singular when t_ref is orthogonal to the curve's direction (or the curve has
        // no unique direction, as at a pitchfork); then the parameter axis and the
        // coefficient axis of t_ref's largest component are tried as references.
        let size = n + 1;
        let largest = (0..size)
            .max_by(|&a, &b| reference[a].abs().total_cmp(&reference[b].abs()))
            .unwrap_or(n);
        let mut axis_lambda = vec![0.0; size];
        axis_lambda[n] = if reference[n] < 0.0 { -1.0 } else { 1.0 };
        let mut axis_largest = vec![0.0; size];
        axis_largest[largest] = reference[largest].signum();
        let mut lu = self.dense_lu(size);
        for candidate in [&reference, &axis_lambda, &axis_largest] {
            let a = lu.matrix_mut();
            // Row by row: J's row, then R_lambda's entry (slices, not an index per entry).
            for ((row, jac_row), r) in a
                .chunks_exact_mut(size)
                .zip(jac.chunks_exact(n))
                .zip(&r_lambda)
            {
                row[..n].copy_from_slice(jac_row);
                row[n] = r * ls / xs;
            }
            a[n * size..(n + 1) * size].copy_from_slice(candidate);
            if !lu.factor() {
                continue;
            }
            let mut t = vec![0.0; size];
            t[n] = 1.0;
            lu.solve(&mut t);
            let len = norm(&t);
            if !(len.is_finite() && len > 0.0) {
                continue;
            }
            t.iter_mut().for_each(|v| *v /= len);
            if dot(&t, &reference) < 0.0 {
                t.iter_mut().for_each(|v| *v = -*v);
            }
            self.lu = Some(lu);
            return Ok((t, r_lambda));
        }
        self.lu = Some(lu);
        Err(HbError::OutOfRange {
            what: "tangent of the solution curve at the speed".into(),
            value: parameter,
            reason: "singular bordered Jacobian (the curve has no unique direction here)".into(),
        }
        .into())
    }

    /// Corrects the predicted point (parameter, x) with the coordinate of largest |t_i|
    /// held fixed (see the module doc). Returns the corrected point and its iterations, or
    /// `None` if the corrector did not converge.
    fn correct(
        &mut self,
        parameter: f64,
        x: &[f64],
        tangent: &[f64],
        r_lambda: &[f64],
    ) -> Result<Option<(f64, Vec<f64>, usize, f64)>, ContinuationError<E>> {
        match self.correct_with(parameter, x, tangent, r_lambda, false)? {
            Some(found) => Ok(Some(found)),
            // A fixed speed may lie beyond a fold that the tangent did not announce (a
            // grazing contact can turn the curve abruptly): let the speed move instead.
            None => self.correct_with(parameter, x, tangent, r_lambda, true),
        }
    }

    /// [`Self::correct`] with the parameter forced free if `free_parameter`.
    fn correct_with(
        &mut self,
        parameter: f64,
        x: &[f64],
        tangent: &[f64],
        r_lambda: &[f64],
        free_parameter: bool,
    ) -> Result<Option<(f64, Vec<f64>, usize, f64)>, ContinuationError<E>> {
        let n = x.len();
        // Fixed parameter unless the curve is steep there because J_x is nearly singular
        // (a fold): the fixed-speed Newton converges quadratically and needs one condensed
        // problem per step. A curve that is steep only because the receptances change fast
        // (a narrow resonance, where J_x stays close to I) keeps the fixed parameter. The
        // amplification ||J^-1 R_lambda|| / ||R_lambda|| follows from the tangent:
        // t_x = -J^-1 R_lambda t_lambda l_s / x_s.
        let (xs, ls) = (self.scales.coefficient, self.scales.parameter);
        let amplification = {
            let tx = norm(&tangent[..n]) * xs;
            let rl = norm(r_lambda) * tangent[n].abs() * ls;
            if rl > 0.0 {
                tx / rl
            } else {
                f64::INFINITY
            }
        };
        let fixed = if !free_parameter
            && (tangent[n].abs() >= FIXED_PARAMETER_RATE
                || amplification <= WELL_CONDITIONED_AMPLIFICATION)
        {
            n
        } else {
            (0..n)
                .max_by(|&a, &b| tangent[a].abs().total_cmp(&tangent[b].abs()))
                .unwrap_or(0)
        };

        if fixed == n {
            let p = match self.problem(parameter) {
                Ok(p) => p,
                Err(ContinuationError::Problem { .. }) => return Ok(None),
                Err(e) => return Err(e),
            };
            let mut ws = self.workspace(&p);
            // Newton with backtracking but without the Levenberg-Marquardt fallback: a
            // prediction one step away is within reach of the curve, or it is past a fold /
            // too far, and then the remedy is the speed set free (below) or a shorter step,
            // not a damped least-squares search. With it, each hopeless prediction cost ~130
            // residuals before the corrector gave up (issue 14's two-stage sweep: 28 of
            // them, 3 585 residuals, a third of the sweep's); now ~14. The line search is
            // kept: a correction that needs a backtrack converges as before (without it,
            // such a step went to the bordered corrector instead of being halved, and a
            // trace could cut across the corner where two copies of a period-2 curve meet).
            let opts = NewtonOptions {
                max_iterations: self.opts.max_corrector_iterations,
                relative_tolerance: self.opts.tolerance,
                levenberg_attempts: 0,
                homotopy: None,
                fixed_point: None,
                ..NewtonOptions::default()
            };
            // The corrected point keeps this speed, so its tangent will ask for the problem
            // at this speed + delta (`linearise`): with a thread to spare it is built while
            // Newton corrects (the same numbers; it waits in the cache). On one thread it is
            // left to the tangent, which a failed correction never asks for it.
            let partner = parameter + Self::difference_step(parameter, self.scales.parameter);
            let speculate =
                rayon::current_num_threads() > 1 && !self.cache.iter().any(|(q, _)| *q == partner);
            let problem_at = self.problem_at;
            let (sol, built) = if speculate {
                rayon::join(
                    || solve_point(&p, Some(x), &opts, &mut ws),
                    // A failure is left for the tangent to meet and report.
                    || problem_at(partner).ok(),
                )
            } else {
                (solve_point(&p, Some(x), &opts, &mut ws), None)
            };
            if let Some(q) = built {
                self.keep(partner, q);
            }
            let sol = match sol {
                Ok(sol) => sol,
                Err(e) => {
                    self.ws = Some(ws);
                    return Err(e.into());
                }
            };
            let found = match sol.status {
                super::PointStatus::Converged {
                    iterations,
                    relative_residual,
                } => {
                    // Newton's buffers hold R and J at its last iterate, the solution
                    // (every accepted step is evaluated with its Jacobian, a backtracked
                    // one when it is accepted: `complete_trial`).
                    let nn = sol.coeffs.len();
                    self.at_solution = Some(SolutionJacobian {
                        parameter,
                        coeffs: sol.coeffs.clone(),
                        residual: ws.r[..nn].to_vec(),
                        jacobian: ws.jac[..nn * nn].to_vec(),
                    });
                    Some((parameter, sol.coeffs, iterations, relative_residual))
                }
                _ => None,
            };
            self.ws = Some(ws);
            return Ok(found);
        }
        // Bordered Newton on (x without x_fixed, lambda) with the chord R_lambda.
        let mut lambda = parameter;
        let mut x = x.to_vec();
        let mut lu = DenseLu::new(n);
        // The residual writes every entry of R and J: one pair of buffers for all iterations.
        let mut r = vec![0.0; n];
        let mut jac = vec![0.0; n * n];
        for iteration in 0..=self.opts.max_corrector_iterations {
            // A corrector that wanders to an impossible parameter (a speed <= 0) has failed.
            let p = match self.problem(lambda) {
                Ok(p) => p,
                Err(ContinuationError::Problem { .. }) => return Ok(None),
                Err(e) => return Err(e),
            };
            let mut ws = self.workspace(&p);
            let res = p.residual(&x, &mut r, Some(&mut jac), &mut ws);
            self.ws = Some(ws);
            if res.is_err() {
                return Ok(None);
            }
            let rel = p.relative_norm(&r);
            if rel <= self.opts.tolerance {
                self.at_solution = Some(SolutionJacobian {
                    parameter: lambda,
                    coeffs: x.clone(),
                    residual: r,
                    jacobian: jac,
                });
                return Ok(Some((lambda, x, iteration, rel)));
            }
            if iteration == self.opts.max_corrector_iterations {
                return Ok(None);
            }
            let a = lu.matrix_mut();
            // J with its column `fixed` replaced by R_lambda, row by row.
            for ((row, jac_row), r) in a.chunks_exact_mut(n).zip(jac.chunks_exact(n)).zip(r_lambda)
            {
                row.copy_from_slice(jac_row);
                row[fixed] = *r;
            }
            if !lu.factor() {
                return Ok(None);
            }
            let mut d: Vec<f64> = r.iter().map(|v| -v).collect();
            lu.solve(&mut d);
            for j in 0..n {
                if j == fixed {
                    lambda += d[j];
                } else {
                    x[j] += d[j];
                }
            }
            if !(lambda.is_finite() && x.iter().all(|v| v.is_finite())) {
                return Ok(None);
            }
        }
        Ok(None)
    }

    /// Predicts from `from` by arclength `h` along its tangent and corrects; the new point
    /// carries its own tangent (oriented along `from`'s). `None` when the corrector fails or
    /// lands farther than half a step from the prediction.
    pub fn step(
        &mut self,
        from: &ContinuationPoint,
        r_lambda: &[f64],
        h: f64,
    ) -> Result<Option<(ContinuationPoint, Vec<f64>)>, ContinuationError<E>> {
        let n = from.coeffs.len();
        let (xs, ls) = (self.scales.coefficient, self.scales.parameter);
        let lambda_p = from.parameter + h * from.tangent[n] * ls;
        let x_p: Vec<f64> = (0..n)
            .map(|i| from.coeffs[i] + h * from.tangent[i] * xs)
            .collect();
        let Some((lambda, x, iterations, relative_residual)) =
            self.correct(lambda_p, &x_p, &from.tangent, r_lambda)?
        else {
            return Ok(None);
        };
        let moved = ((lambda - lambda_p) / ls).powi(2)
            + (0..n).map(|i| ((x[i] - x_p[i]) / xs).powi(2)).sum::<f64>();
        let predictor_error = moved.sqrt();
        if predictor_error > 0.5 * h.abs() {
            return Ok(None);
        }
        let (tangent, r_lambda) = match self.tangent(lambda, &x, Some(&from.tangent), 1.0) {
            Ok(t) => t,
            Err(ContinuationError::Hb(_) | ContinuationError::Problem { .. }) => return Ok(None),
        };
        let ds = (((lambda - from.parameter) / ls).powi(2)
            + (0..n)
                .map(|i| ((x[i] - from.coeffs[i]) / xs).powi(2))
                .sum::<f64>())
        .sqrt();
        Ok(Some((
            ContinuationPoint {
                parameter: lambda,
                coeffs: x,
                tangent,
                arclength: from.arclength + ds * h.signum(),
                iterations,
                relative_residual,
                predictor_error,
            },
            r_lambda,
        )))
    }

    /// The first point of a trace: a converged solution `coeffs` at `parameter`, heading in
    /// `direction` (+1: increasing parameter) along the curve, or along `tangent` if given.
    pub fn start(
        &mut self,
        parameter: f64,
        coeffs: Vec<f64>,
        direction: f64,
        tangent: Option<&[f64]>,
    ) -> Result<(ContinuationPoint, Vec<f64>), ContinuationError<E>> {
        let p = self.problem(parameter)?;
        let mut ws = self.workspace(&p);
        let mut r = vec![0.0; coeffs.len()];
        let res = p.residual(&coeffs, &mut r, None, &mut ws);
        self.ws = Some(ws);
        res?;
        let (t, r_lambda) = self.tangent(parameter, &coeffs, tangent, direction)?;
        Ok((
            ContinuationPoint {
                parameter,
                relative_residual: p.relative_norm(&r),
                coeffs,
                tangent: t,
                arclength: 0.0,
                iterations: 0,
                predictor_error: 0.0,
            },
            r_lambda,
        ))
    }

    /// The first point of a trace that leaves the solution `coeffs` at `parameter` along the
    /// given unit `tangent` (scaled): a branch switch, where the curve's own tangent is not
    /// unique (at a pitchfork the bordered Jacobian is singular).
    pub fn start_along(
        &mut self,
        parameter: f64,
        coeffs: Vec<f64>,
        tangent: Vec<f64>,
    ) -> Result<(ContinuationPoint, Vec<f64>), ContinuationError<E>> {
        let (r, _, r_lambda, _) = self.linearise(parameter, &coeffs)?;
        let p = self.problem(parameter)?;
        Ok((
            ContinuationPoint {
                parameter,
                relative_residual: p.relative_norm(&r),
                coeffs,
                tangent,
                arclength: 0.0,
                iterations: 0,
                predictor_error: 0.0,
            },
            r_lambda,
        ))
    }

    /// Traces the curve from `start` (see [`Self::start`]) until the parameter reaches
    /// `bound` (a last point is placed on it), `stop` holds for a new point, or the step
    /// control gives up. `bounds` = (lower, upper): the trace also ends when the curve turns
    /// back and leaves through the other bound. `limit` caps the parameter change per step.
    pub fn trace(
        &mut self,
        start: (ContinuationPoint, Vec<f64>),
        bounds: (f64, f64),
        limit: StepLimit<'_>,
        stop: &mut dyn FnMut(&ContinuationPoint, &ContinuationPoint) -> bool,
    ) -> Result<Trace, ContinuationError<E>> {
        let (lo, hi) = bounds;
        let (mut current, mut r_lambda) = start;
        let built0 = self.built;
        let mut points = vec![current.clone()];
        let mut h = self.opts.initial_step;
        let ls = self.scales.parameter;
        let n = current.coeffs.len();
        let end = loop {
            if points.len() > self.opts.max_steps {
                break TraceEnd::MaxSteps;
            }
            let rate = current.tangent[n];
            // Cap by the caller's limit on the parameter change.
            let cap = limit(current.parameter);
            let mut step = h;
            if cap.is_finite() && rate != 0.0 {
                step = step.min(cap / (rate.abs() * ls)).max(self.opts.min_step);
            }
            // Land on a bound instead of passing it.
            let target = current.parameter + step * rate * ls;
            let mut on_bound = None;
            if rate > 0.0 && target >= hi {
                step = (hi - current.parameter) / (rate * ls);
                on_bound = Some(hi);
            } else if rate < 0.0 && target <= lo {
                step = (lo - current.parameter) / (rate * ls);
                on_bound = Some(lo);
            }
            if let Some(b) = on_bound {
                if step <= 1e-12 {
                    break TraceEnd::Bound;
                }
                // Fixed-parameter correction on the bound.
                let mut probe = current.tangent.clone();
                probe.iter_mut().for_each(|v| *v = 0.0);
                probe[n] = 1.0;
                let xs = self.scales.coefficient;
                let x_p: Vec<f64> = (0..n)
                    .map(|i| current.coeffs[i] + step * current.tangent[i] * xs)
                    .collect();
                // A correction that had to let the speed move off the bound is no point on
                // it: the step is shortened instead.
                let corrected = self
                    .correct(b, &x_p, &probe, &r_lambda)?
                    .filter(|&(lambda, ..)| lambda == b);
                let with_tangent = match corrected {
                    Some((lambda, x, iterations, rel)) => {
                        match self.tangent(lambda, &x, Some(&current.tangent), 1.0) {
                            Ok((t, _)) => Some((lambda, x, iterations, rel, t)),
                            Err(ContinuationError::Hb(_)) => None,
                            Err(e) => return Err(e),
                        }
                    }
                    None => None,
                };
                if let Some((lambda, x, iterations, rel, tangent)) = with_tangent {
                    let ds = (((lambda - current.parameter) / ls).powi(2)
                        + (0..n)
                            .map(|i| ((x[i] - current.coeffs[i]) / xs).powi(2))
                            .sum::<f64>())
                    .sqrt();
                    let p = ContinuationPoint {
                        parameter: lambda,
                        coeffs: x,
                        tangent,
                        arclength: current.arclength + ds,
                        iterations,
                        relative_residual: rel,
                        predictor_error: 0.0,
                    };
                    if dot(&p.tangent, &current.tangent).clamp(-1.0, 1.0).acos()
                        <= self.opts.max_turn_rad
                        || step <= 2.0 * self.opts.min_step
                    {
                        points.push(p);
                        break TraceEnd::Bound;
                    }
                }
                h = 0.5 * step;
                if h < self.opts.min_step {
                    break TraceEnd::StepTooSmall;
                }
                continue;
            }
            match self.step(&current, &r_lambda, step)? {
                Some((p, rl))
                    if dot(&p.tangent, &current.tangent).clamp(-1.0, 1.0).acos()
                        <= self.opts.max_turn_rad
                        && p.predictor_error <= 4.0 * self.opts.predictor_error =>
                {
                    // The predictor error grows like h^2: aim at the target error.
                    let ratio = if p.predictor_error > 0.0 {
                        (self.opts.predictor_error / p.predictor_error).sqrt()
                    } else {
                        2.0
                    };
                    let slow: f64 = if p.iterations >= 7 { 0.7 } else { 1.0 };
                    h = (step * ratio.clamp(0.5, 2.0) * slow)
                        .clamp(self.opts.min_step, self.opts.max_step);
                    let stopped = stop(&current, &p);
                    let closed = self.closes_loop(&points, &p, step);
                    current = p.clone();
                    r_lambda = rl;
                    points.push(p);
                    if stopped {
                        break TraceEnd::Stopped;
                    }
                    if closed {
                        break TraceEnd::Closed;
                    }
                    if current.parameter >= hi || current.parameter <= lo {
                        break TraceEnd::Bound;
                    }
                }
                _ => {
                    h = 0.5 * step;
                    if h < self.opts.min_step {
                        break TraceEnd::StepTooSmall;
                    }
                }
            }
        };
        Ok(Trace {
            points,
            end,
            problems_built: self.built - built0,
        })
    }

    /// True when `p` runs over an earlier point of the trace (not one of the last ten) in the
    /// same direction: the curve is closed (an isola, or a loop of a period-n curve), and
    /// going on would only trace it again. "Over" means within a quarter of the step in the
    /// scaled coordinates, with tangents within 25 deg.
    fn closes_loop(&self, points: &[ContinuationPoint], p: &ContinuationPoint, step: f64) -> bool {
        let (xs, ls) = (self.scales.coefficient, self.scales.parameter);
        let radius = 0.25 * step;
        let n = p.coeffs.len();
        points.iter().rev().skip(10).any(|q| {
            let dl = (q.parameter - p.parameter) / ls;
            if dl.abs() > radius {
                return false;
            }
            let d2 = dl * dl
                + (0..n)
                    .map(|i| ((q.coeffs[i] - p.coeffs[i]) / xs).powi(2))
                    .sum::<f64>();
            d2 <= radius * radius && dot(&q.tangent, &p.tangent) > 0.9
        })
    }

    /// The point at arclength offset `h` from `from` along the curve (predicted along
    /// `from`'s tangent and corrected), with its tangent.
    pub fn point_at(
        &mut self,
        from: &ContinuationPoint,
        h: f64,
    ) -> Result<Option<ContinuationPoint>, ContinuationError<E>> {
        // `from` carries its tangent: only R_lambda is wanted, as its tangent had it.
        let r_lambda = match self.r_lambda(from.parameter, &from.coeffs) {
            Ok(r) => r,
            Err(ContinuationError::Hb(_)) => return Ok(None),
            Err(e) => return Err(e),
        };
        Ok(self.step(from, &r_lambda, h)?.map(|(p, _)| p))
    }

    /// Locates the zero of `test` between the consecutive points `a` and `b` of a trace
    /// (`test(a)` and `test(b)` of opposite signs) by Illinois regula falsi on the arclength
    /// from `a`, until |test| falls below `test_tolerance` or the bracket is narrower than
    /// `location_tolerance`. Returns the best point found (the end point whose test value
    /// is smaller if a trial fails).
    pub fn locate(
        &mut self,
        a: &ContinuationPoint,
        b: &ContinuationPoint,
        test: &mut dyn FnMut(&ContinuationPoint) -> f64,
        test_tolerance: f64,
    ) -> Result<ContinuationPoint, ContinuationError<E>> {
        let fa0 = test(a);
        let fb0 = test(b);
        let (mut sa, mut fa) = (0.0, fa0);
        let (mut sb, mut fb) = (b.arclength - a.arclength, fb0);
        let mut best = if fa0.abs() <= fb0.abs() {
            a.clone()
        } else {
            b.clone()
        };
        if fa * fb > 0.0 || sb == 0.0 {
            return Ok(best);
        }
        let mut best_f = fa0.abs().min(fb0.abs());
        let mut side = 0i32;
        // Points found inside the bracket: a trial is predicted from the nearest one before it,
        // so that a long interval is crossed in short predictor steps.
        let mut known: Vec<ContinuationPoint> = vec![a.clone()];
        let offset = |p: &ContinuationPoint| p.arclength - a.arclength;
        for _ in 0..60 {
            let mut s = (sa * fb - sb * fa) / (fb - fa);
            let mut found = None;
            for _attempt in 0..3 {
                let base = known
                    .iter()
                    .filter(|k| offset(k) <= s)
                    .max_by(|x, y| x.arclength.total_cmp(&y.arclength))
                    .unwrap_or(a)
                    .clone();
                if let Some(p) = self.point_at(&base, s - offset(&base))? {
                    found = Some(p);
                    break;
                }
                // The corrector failed from there: try half-way into the bracket.
                s = 0.5 * (sa + s);
            }
            let Some(p) = found else {
                break;
            };
            let s = offset(&p);
            let f = test(&p);
            if f.abs() < best_f {
                best_f = f.abs();
                best = p.clone();
            }
            if f.abs() <= test_tolerance {
                break;
            }
            known.push(p);
            if (f > 0.0) == (fa > 0.0) {
                sa = s;
                fa = f;
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            } else {
                sb = s;
                fb = f;
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            }
            if (sb - sa).abs() <= self.opts.location_tolerance {
                break;
            }
        }
        Ok(best)
    }
}
