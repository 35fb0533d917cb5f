//! Drivers over a parameter (the speed, in whatever unit `problem_at` takes). They know
//! nothing about gears: they only build a [`HarmonicProblem`] per parameter value and call
//! a point solver on it.
//!
//! - [`solve_independent`] / [`solve_independent_at`]: every point from the linear
//!   solution in permanent contact ([`HarmonicProblem::contact_coeffs`]: P_k = p_lin_k,
//!   the mean shifted by the backlash; P = p_lin exactly when b = 0), in parallel with
//!   rayon, one [`Workspace`] per rayon task; results in input order so outputs are
//!   deterministic.
//! - [`follow_branch`]: sequential natural-parameter continuation, the "frequency sweep
//!   forward / backward" of VGR, which behaves like a slow physical sweep: the response
//!   stays on its branch while the branch exists and jumps when it ends. Each point
//!   starts from the previous solution, linearly extrapolated from the last two converged
//!   points (secant predictor), solved by the solver without its global fallback
//!   ([`PointSolver::local`]); on failure the step is subdivided (2, 4, 8, ... sub-steps,
//!   up to `max_subdivisions` halvings) marching from the last converged point; if that
//!   fails too the branch has ended (a fold) and the point is solved from the linear
//!   (permanent-contact) start with the full solver (Newton with its fallbacks): that is
//!   the jump, and it shows as the difference between an up and a down sweep.
//!   The order differs from "linear retry, then subdivide" on purpose: retrying from the
//!   linear start first can jump to another branch where the followed one merely needed a
//!   smaller step. (Arc-length continuation can be added later on the same residual.)

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::borrow::Borrow;

use super::describing::{solve_point_describing, DescribingOptions};
use super::newton::{solve_point, NewtonOptions};
use super::residual::{HarmonicProblem, Workspace};
use super::{HbError, PointSolution};

/// Which point solver a driver uses (a value, not a flag).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointSolver {
    /// Damped Newton on the HB residual with the AFT Jacobian.
    Newton(NewtonOptions),
    /// The thesis's describing-function fixed point (NLGRD).
    DescribingFunction(DescribingOptions),
}

impl Default for PointSolver {
    fn default() -> Self {
        PointSolver::Newton(NewtonOptions::default())
    }
}

impl PointSolver {
    /// The same solver without its global fallbacks (Newton's homotopy and fixed point), used by
    /// [`follow_branch`] while it tries to stay on a branch: a homotopy would find a
    /// solution, but not necessarily the one on the branch being followed.
    pub fn local(&self) -> PointSolver {
        match *self {
            PointSolver::Newton(o) => PointSolver::Newton(NewtonOptions {
                homotopy: None,
                fixed_point: None,
                ..o
            }),
            other => other,
        }
    }

    /// Solves `problem` from `initial` (or the permanent-contact linear solution if `None`).
    pub fn solve(
        &self,
        problem: &HarmonicProblem,
        initial: Option<&[f64]>,
        ws: &mut Workspace,
    ) -> Result<PointSolution, HbError> {
        match self {
            PointSolver::Newton(o) => solve_point(problem, initial, o, ws),
            PointSolver::DescribingFunction(o) => solve_point_describing(problem, initial, o, ws),
        }
    }
}

/// Errors of the drivers: the problem builder failed, the input was invalid, or the
/// parameter list is unusable. (Non-convergence is a per-point status, not an error.)
#[derive(Debug, thiserror::Error)]
pub enum BranchError<E: std::error::Error + 'static> {
    /// `problem_at(parameter)` failed.
    #[error("building the problem at parameter {parameter} failed: {source}")]
    Problem {
        parameter: f64,
        #[source]
        source: E,
    },
    /// The point solver rejected the problem built at `parameter`.
    #[error("invalid harmonic problem at parameter {parameter}: {source}")]
    Solver {
        parameter: f64,
        #[source]
        source: HbError,
    },
    /// The parameters of a branch must be finite and strictly monotonic.
    #[error("parameter {index} ({value}) breaks the strictly monotonic, finite sequence")]
    NotMonotonic { index: usize, value: f64 },
}

/// Solves every problem independently from its linear (permanent-contact) solution, in
/// parallel; results in input order.
pub fn solve_independent(
    problems: &[HarmonicProblem],
    solver: &PointSolver,
) -> Vec<Result<PointSolution, HbError>> {
    problems
        .par_iter()
        .map_init(
            || None::<Workspace>,
            |ws, problem| {
                let ws = ws.get_or_insert_with(|| Workspace::new(problem));
                solver.solve(problem, None, ws)
            },
        )
        .collect()
}

/// Builds the problem at each parameter with `problem_at` and solves it from its linear
/// solution, in parallel; results in input order.
pub fn solve_independent_at<E, F>(
    parameters: &[f64],
    problem_at: F,
    solver: &PointSolver,
) -> Vec<Result<PointSolution, BranchError<E>>>
where
    E: std::error::Error + Send + 'static,
    F: Fn(f64) -> Result<HarmonicProblem, E> + Sync,
{
    parameters
        .par_iter()
        .map_init(
            || None::<Workspace>,
            |ws, &parameter| {
                let problem = problem_at(parameter)
                    .map_err(|source| BranchError::Problem { parameter, source })?;
                let ws = ws.get_or_insert_with(|| Workspace::new(&problem));
                solver
                    .solve(&problem, None, ws)
                    .map_err(|source| BranchError::Solver { parameter, source })
            },
        )
        .collect()
}

/// Starting guess of the point solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Predictor {
    /// The previous converged solution as it is.
    Previous,
    /// Linear extrapolation from the last two converged solutions (the previous one alone
    /// when only one exists).
    Secant,
}

/// Options of [`follow_branch`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchOptions {
    /// Predictor for the next point.
    pub predictor: Predictor,
    /// Maximum number of step halvings when the predicted start fails (3 means up to 8
    /// sub-steps; each failed depth costs one failing solve, so keep it small).
    pub max_subdivisions: usize,
}

impl Default for BranchOptions {
    fn default() -> Self {
        Self {
            predictor: Predictor::Secant,
            max_subdivisions: 3,
        }
    }
}

/// Where the accepted solution of a branch point started from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StartGuess {
    /// The linear permanent-contact start (the first point, or the jump after the
    /// predictor and the subdivision failed: the followed branch ended here).
    Linear,
    /// The predictor from the previous point(s).
    Predicted,
    /// Reached by marching through `substeps` equal sub-steps from the last converged point.
    Subdivided { substeps: usize },
    /// Nothing converged; the status is NotConverged and the start is the predictor's.
    Failed,
}

/// One point of a followed branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BranchPoint {
    /// Parameter value (as passed in).
    pub parameter: f64,
    /// Accepted solution; its status says converged or not, and its own iterations.
    pub solution: PointSolution,
    /// Where the accepted solution started.
    pub start: StartGuess,
    /// Number of point solves spent on this point (1 if the predictor worked).
    pub solves: usize,
    /// Iterations summed over all those solves, failed ones and sub-steps included.
    pub total_iterations: usize,
}

fn predict(history: &[(f64, Vec<f64>)], predictor: Predictor, s: f64, out: &mut Vec<f64>) {
    out.clear();
    match (history, predictor) {
        ([.., (s0, x0), (s1, x1)], Predictor::Secant) => {
            let t = (s - s1) / (s1 - s0);
            out.extend(x1.iter().zip(x0.iter()).map(|(a, b)| a + t * (a - b)));
        }
        ([.., (_, x1)], _) => out.extend_from_slice(x1),
        ([], _) => {}
    }
}

fn push_history(history: &mut Vec<(f64, Vec<f64>)>, s: f64, x: &[f64]) {
    if history.len() == 2 {
        history.remove(0);
    }
    history.push((s, x.to_vec()));
}

/// Follows one solution branch through `parameters` (strictly ascending or descending),
/// sequentially, as described in the module docs. Every input parameter gets one
/// [`BranchPoint`], in input order; a point that did not converge is kept with its
/// NotConverged status and does not seed the next point.
pub fn follow_branch<E, F>(
    parameters: &[f64],
    problem_at: F,
    solver: &PointSolver,
    opts: &BranchOptions,
) -> Result<Vec<BranchPoint>, BranchError<E>>
where
    E: std::error::Error + 'static,
    F: Fn(f64) -> Result<HarmonicProblem, E>,
{
    follow_branch_with(parameters, problem_at, solver, opts, |point, _| point)
}

/// [`follow_branch`] for callers whose problems come with more than the problem (a sweep's
/// speed point also carries the data to recover every dof): `problem_at` gives an item that
/// borrows as the problem, and `visit` turns each point and the item of its parameter into
/// the output, as soon as the point is solved, so that the items are not all held at once.
pub fn follow_branch_with<E, P, F, V, R>(
    parameters: &[f64],
    problem_at: F,
    solver: &PointSolver,
    opts: &BranchOptions,
    mut visit: V,
) -> Result<Vec<R>, BranchError<E>>
where
    E: std::error::Error + 'static,
    P: Borrow<HarmonicProblem>,
    F: Fn(f64) -> Result<P, E>,
    V: FnMut(BranchPoint, P) -> R,
{
    for (index, &value) in parameters.iter().enumerate() {
        let bad = !value.is_finite()
            || (index >= 2
                && (parameters[index - 1] - parameters[index - 2])
                    * (value - parameters[index - 1])
                    <= 0.0)
            || (index == 1 && value == parameters[0]);
        if bad {
            return Err(BranchError::NotMonotonic { index, value });
        }
    }
    let build = |parameter: f64| {
        problem_at(parameter).map_err(|source| BranchError::Problem { parameter, source })
    };
    let solve = |p: &HarmonicProblem, init: Option<&[f64]>, ws: &mut Workspace, parameter| {
        solver
            .solve(p, init, ws)
            .map_err(|source| BranchError::Solver { parameter, source })
    };
    let local_solver = solver.local();
    let solve_local = |p: &HarmonicProblem, init: Option<&[f64]>, ws: &mut Workspace, parameter| {
        local_solver
            .solve(p, init, ws)
            .map_err(|source| BranchError::Solver { parameter, source })
    };
    let mut out = Vec::with_capacity(parameters.len());
    let mut history: Vec<(f64, Vec<f64>)> = Vec::with_capacity(2);
    let mut guess = Vec::new();
    let mut ws: Option<Workspace> = None;
    for &s in parameters {
        let item = build(s)?;
        let problem: &HarmonicProblem = item.borrow();
        let ws = ws.get_or_insert_with(|| Workspace::new(problem));
        if history.is_empty() {
            let sol = solve(problem, None, ws, s)?;
            let it = sol.status.iterations();
            let start = if sol.status.is_converged() {
                push_history(&mut history, s, &sol.coeffs);
                StartGuess::Linear
            } else {
                StartGuess::Failed
            };
            out.push(visit(
                BranchPoint {
                    parameter: s,
                    solution: sol,
                    start,
                    solves: 1,
                    total_iterations: it,
                },
                item,
            ));
            continue;
        }
        predict(&history, opts.predictor, s, &mut guess);
        let first = solve_local(problem, Some(&guess), ws, s)?;
        let mut solves = 1;
        let mut total = first.status.iterations();
        if first.status.is_converged() {
            push_history(&mut history, s, &first.coeffs);
            out.push(visit(
                BranchPoint {
                    parameter: s,
                    solution: first,
                    start: StartGuess::Predicted,
                    solves,
                    total_iterations: total,
                },
                item,
            ));
            continue;
        }
        // Stay on the branch if it goes on: subdivide the step from the last converged point.
        let s_prev = history[history.len() - 1].0;
        let mut accepted = None;
        for depth in 1..=opts.max_subdivisions {
            let substeps = 1usize << depth;
            let mut local = history.clone();
            let mut ok = true;
            let mut last = None;
            for q in 1..=substeps {
                let sq = if q == substeps {
                    s
                } else {
                    s_prev + (s - s_prev) * q as f64 / substeps as f64
                };
                let pq = if q == substeps {
                    None
                } else {
                    Some(build(sq)?)
                };
                let pr = pq.as_ref().map_or(problem, |p| p.borrow());
                predict(&local, opts.predictor, sq, &mut guess);
                let sol = solve_local(pr, Some(&guess), ws, sq)?;
                solves += 1;
                total += sol.status.iterations();
                if !sol.status.is_converged() {
                    ok = false;
                    break;
                }
                push_history(&mut local, sq, &sol.coeffs);
                last = Some(sol);
            }
            if ok {
                history = local;
                accepted = last.map(|sol| (sol, substeps));
                break;
            }
        }
        if let Some((sol, substeps)) = accepted {
            out.push(visit(
                BranchPoint {
                    parameter: s,
                    solution: sol,
                    start: StartGuess::Subdivided { substeps },
                    solves,
                    total_iterations: total,
                },
                item,
            ));
            continue;
        }
        // The branch has ended (a fold): jump, i.e. solve from the linear start with the
        // solver's full globalisation.
        let linear = solve(problem, None, ws, s)?;
        solves += 1;
        total += linear.status.iterations();
        if linear.status.is_converged() {
            // The jump breaks the branch: do not extrapolate across it.
            history.clear();
            push_history(&mut history, s, &linear.coeffs);
            out.push(visit(
                BranchPoint {
                    parameter: s,
                    solution: linear,
                    start: StartGuess::Linear,
                    solves,
                    total_iterations: total,
                },
                item,
            ));
        } else {
            out.push(visit(
                BranchPoint {
                    parameter: s,
                    solution: first,
                    start: StartGuess::Failed,
                    solves,
                    total_iterations: total,
                },
                item,
            ));
        }
    }
    Ok(out)
}
