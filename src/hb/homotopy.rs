//! Excitation-amplitude homotopy: the globalisation of Newton where line search fails.
//!
//! Near a fold of the frequency response (the end of a branch at a jump), ||r|| keeps a
//! local minimum where the vanished branch used to be (the "ghost" of the fold), and a
//! descent method started from the linear solution stalls there. No local method escapes
//! it. Instead, the alternating part of the excitation is scaled by lambda,
//!
//! ```text
//! F(P, lambda) = P + alpha G(P) - p_lin_0 - lambda p_lin_alt = 0,   lambda: 0 -> 1,
//! ```
//!
//! where p_lin_alt holds the harmonics k >= 1 of p_lin. At lambda = 0 the solution is
//! the static contact solution (exact, see `HarmonicProblem::contact_coeffs`), and the
//! solution curve in (P, lambda) is followed by pseudo-arclength continuation (Keller
//! 1977; Allgower & Georg 2003, ch. 2), which turns around folds in lambda. Since the
//! responses are bounded for bounded excitation and the lambda = 0 solution is unique, the
//! curve from it must reach lambda = 1, so the method finds a solution at every point where
//! the curve is traceable. The frequency is fixed, so the lead's receptances are not
//! needed at other frequencies.
//!
//! Unknowns are scaled, u = P / s with s the reference scale
//! (`HarmonicProblem::reference_scale_m`), so that u and lambda are both O(1) and one
//! arclength serves both. Predictor: unit tangent t from [J, -q/s; t_prev^T] t = e_{n+1},
//! oriented along t_prev; corrector: Newton on [F/s; t^T (y - y_pred)] = 0. Step length
//! doubles after a corrector that took <= 3 iterations and halves after a failure or when
//! the corrected point lies farther than half a step from the predicted one (a jump to
//! another part of the curve, which the kinks of the dead zone make possible).
//! On crossing lambda = 1 the point at lambda = 1 is interpolated linearly between the
//! last two points on the curve and handed back to plain Newton for the final polish.

// Index loops over several arrays at once read closer to the algebra here.
#![allow(clippy::needless_range_loop)]

use super::residual::{HarmonicProblem, Workspace};
use crate::hb::fourier;
use crate::linalg::DenseLu;

/// Options of the amplitude homotopy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HomotopyOptions {
    /// Maximum number of accepted continuation steps.
    pub max_steps: usize,
    /// First arclength step (scaled units, see module docs).
    pub initial_step: f64,
    /// Largest arclength step.
    pub max_step: f64,
    /// The continuation gives up when the step falls below this.
    pub min_step: f64,
    /// Corrector iterations per step.
    pub corrector_iterations: usize,
    /// Corrector tolerance on ||F||_2 / s along the path (looser than the final tolerance:
    /// the path only has to be followed, the end point is polished by Newton).
    pub corrector_tolerance: f64,
}

impl Default for HomotopyOptions {
    fn default() -> Self {
        Self {
            max_steps: 400,
            initial_step: 0.05,
            max_step: 0.5,
            min_step: 1e-7,
            corrector_iterations: 8,
            corrector_tolerance: 1e-8,
        }
    }
}

/// Buffers of the homotopy (n = m (2H+1) unknowns, n + 1 with lambda).
#[derive(Debug, Default)]
pub(crate) struct HomotopyBuffers {
    /// The bordered matrix [J, -q/s; row^T] ((n+1) x (n+1)) and its LU.
    ext: DenseLu<f64>,
    y: Vec<f64>,
    y_prev: Vec<f64>,
    y_corr: Vec<f64>,
    y_pred: Vec<f64>,
    tangent: Vec<f64>,
    tangent_prev: Vec<f64>,
    rhs: Vec<f64>,
    q: Vec<f64>,
    x: Vec<f64>,
    r: Vec<f64>,
    jac: Vec<f64>,
}

impl HomotopyBuffers {
    pub(crate) fn new(n: usize) -> Self {
        let n1 = n + 1;
        Self {
            ext: DenseLu::new(n1),
            y: vec![0.0; n1],
            y_prev: vec![0.0; n1],
            y_corr: vec![0.0; n1],
            y_pred: vec![0.0; n1],
            tangent: vec![0.0; n1],
            tangent_prev: vec![0.0; n1],
            rhs: vec![0.0; n1],
            q: vec![0.0; n],
            x: vec![0.0; n],
            r: vec![0.0; n],
            jac: vec![0.0; n * n],
        }
    }
}

/// Work done by a homotopy run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct HomotopyOutcome {
    /// True if lambda = 1 was reached; the interpolated point is in `x_out`.
    pub reached: bool,
    /// Accepted continuation steps.
    pub steps: usize,
    /// Linear solves (tangents and corrector iterations).
    pub solves: usize,
}

/// Evaluates F(y)/s into h.r and its u-Jacobian into h.jac; returns ||F||/s or None.
fn eval(
    problem: &HarmonicProblem,
    ws: &mut Workspace,
    h: &mut HomotopyBuffers,
    y: &[f64],
    scale: f64,
) -> Option<f64> {
    let n = h.x.len();
    let lambda = y[n];
    for i in 0..n {
        h.x[i] = scale * y[i];
    }
    problem
        .residual(&h.x, &mut h.r, Some(&mut h.jac), ws)
        .ok()?;
    let mut s2 = 0.0;
    for i in 0..n {
        // residual(x) uses the full p_lin; add back (1 - lambda) of its alternating part.
        h.r[i] = (h.r[i] + (1.0 - lambda) * h.q[i]) / scale;
        s2 += h.r[i] * h.r[i];
    }
    let norm = s2.sqrt();
    norm.is_finite().then_some(norm)
}

/// Fills the bordered matrix [J, -q/s; row^T] into h.ext and factorises it.
fn factor_bordered(h: &mut HomotopyBuffers, row: &[f64], scale: f64) -> bool {
    let n = h.x.len();
    let n1 = n + 1;
    let ext = h.ext.matrix_mut();
    for i in 0..n {
        ext[i * n1..i * n1 + n].copy_from_slice(&h.jac[i * n..(i + 1) * n]);
        ext[i * n1 + n] = -h.q[i] / scale;
    }
    ext[n * n1..(n + 1) * n1].copy_from_slice(row);
    h.ext.factor()
}

/// Runs the homotopy; on success writes the lambda = 1 point (m) into `x_out`.
pub(crate) fn amplitude_homotopy(
    problem: &HarmonicProblem,
    opts: &HomotopyOptions,
    ws: &mut Workspace,
    x_out: &mut [f64],
) -> HomotopyOutcome {
    let mut h = std::mem::take(&mut ws.homotopy);
    let outcome = run(problem, opts, ws, &mut h, x_out);
    ws.homotopy = h;
    outcome
}

fn run(
    problem: &HarmonicProblem,
    opts: &HomotopyOptions,
    ws: &mut Workspace,
    h: &mut HomotopyBuffers,
    x_out: &mut [f64],
) -> HomotopyOutcome {
    let mut out = HomotopyOutcome {
        reached: false,
        steps: 0,
        solves: 0,
    };
    let n = problem.unknown_count();
    if h.x.len() != n {
        *h = HomotopyBuffers::new(n);
    }
    let n1 = n + 1;
    let scale = problem.reference_scale_m();
    if scale <= 0.0 {
        return out;
    }
    // q: alternating part of p_lin (harmonic-0 entries zero).
    problem.write_linear_coeffs(&mut h.q);
    let nh = fourier::coefficient_count(problem.harmonics);
    for j in 0..problem.coordinate_count() {
        h.q[j * nh] = 0.0;
    }
    // Start: static contact solution at lambda = 0, corrected with lambda pinned.
    problem.write_contact_coeffs(&mut h.x);
    for i in 0..n {
        // Contact solution minus its alternating part: the response to the mean load only.
        h.y[i] = (h.x[i] - h.q[i]) / scale;
    }
    h.y[n] = 0.0;
    h.tangent_prev.iter_mut().for_each(|v| *v = 0.0);
    h.tangent_prev[n] = 1.0;
    h.y_pred.copy_from_slice(&h.y);
    if !correct(problem, opts, ws, h, scale, true, &mut out) {
        return out;
    }
    let mut step = opts.initial_step;
    while out.steps < opts.max_steps {
        // Tangent at y.
        let y = std::mem::take(&mut h.y);
        let ok = eval(problem, ws, h, &y, scale).is_some();
        h.y = y;
        if !ok {
            return out;
        }
        let row = std::mem::take(&mut h.tangent_prev);
        let factored = factor_bordered(h, &row, scale);
        h.tangent_prev = row;
        out.solves += 1;
        if !factored {
            return out;
        }
        h.tangent.iter_mut().for_each(|v| *v = 0.0);
        h.tangent[n] = 1.0;
        h.ext.solve(&mut h.tangent);
        let norm = h.tangent.iter().map(|v| v * v).sum::<f64>().sqrt();
        let dot: f64 = h
            .tangent
            .iter()
            .zip(h.tangent_prev.iter())
            .map(|(a, b)| a * b)
            .sum();
        let sign = if dot < 0.0 { -1.0 } else { 1.0 };
        if !(norm.is_finite() && norm > 0.0) {
            return out;
        }
        for v in h.tangent.iter_mut() {
            *v *= sign / norm;
        }
        // Predictor-corrector with step control. Near the end the step is capped so that
        // the predicted lambda overshoots 1 by at most 0.02: the lambda = 1 point is then
        // interpolated over a short chord.
        loop {
            let t_lambda = h.tangent[n];
            let this_step = if t_lambda > 0.0 {
                step.min((1.02 - h.y[n]) / t_lambda)
            } else {
                step
            };
            for i in 0..n1 {
                h.y_pred[i] = h.y[i] + this_step * h.tangent[i];
            }
            let before = out.solves;
            // A corrector that lands far from its predictor has jumped to another part of
            // the curve (the dead zone makes it only piecewise smooth): reject the step.
            if correct(problem, opts, ws, h, scale, false, &mut out)
                && distance(&h.y_corr, &h.y_pred) <= 0.5 * this_step
            {
                out.steps += 1;
                h.y_prev.copy_from_slice(&h.y);
                h.y.copy_from_slice(&h.y_corr);
                h.tangent_prev.copy_from_slice(&h.tangent);
                if out.solves - before <= 3 {
                    step = (2.0 * step).min(opts.max_step);
                }
                break;
            }
            step *= 0.5;
            if step < opts.min_step {
                return out;
            }
        }
        // Heading into reversed excitation: this curve is not coming back to lambda = 1
        // in any useful number of steps.
        if h.y[n] < -1.0 {
            return out;
        }
        if h.y[n] >= 1.0 {
            let (l0, l1) = (h.y_prev[n], h.y[n]);
            let theta = if l1 > l0 { (1.0 - l0) / (l1 - l0) } else { 1.0 };
            for i in 0..n {
                x_out[i] = scale * (h.y_prev[i] + theta * (h.y[i] - h.y_prev[i]));
            }
            out.reached = true;
            return out;
        }
    }
    out
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Newton corrector from y_pred on [F; t^T (y - y_pred)] = 0 (t = tangent, or the
/// lambda unit vector if `pinned`); result in y_corr (and y if pinned).
fn correct(
    problem: &HarmonicProblem,
    opts: &HomotopyOptions,
    ws: &mut Workspace,
    h: &mut HomotopyBuffers,
    scale: f64,
    pinned: bool,
    out: &mut HomotopyOutcome,
) -> bool {
    let n = h.x.len();
    let n1 = n + 1;
    h.y_corr.copy_from_slice(&h.y_pred);
    for it in 0..=opts.corrector_iterations {
        let y = std::mem::take(&mut h.y_corr);
        let norm = eval(problem, ws, h, &y, scale);
        h.y_corr = y;
        let Some(norm) = norm else { return false };
        if norm <= opts.corrector_tolerance {
            if pinned {
                h.y.copy_from_slice(&h.y_corr);
            }
            return true;
        }
        if it == opts.corrector_iterations {
            return false;
        }
        let row = if pinned {
            std::mem::take(&mut h.tangent_prev)
        } else {
            std::mem::take(&mut h.tangent)
        };
        let factored = factor_bordered(h, &row, scale);
        let mut border = 0.0;
        for i in 0..n1 {
            border += row[i] * (h.y_corr[i] - h.y_pred[i]);
        }
        if pinned {
            h.tangent_prev = row;
        } else {
            h.tangent = row;
        }
        out.solves += 1;
        if !factored {
            return false;
        }
        for i in 0..n {
            h.rhs[i] = -h.r[i];
        }
        h.rhs[n] = -border;
        h.ext.solve(&mut h.rhs);
        for i in 0..n1 {
            h.y_corr[i] += h.rhs[i];
        }
    }
    false
}
