//! What a slow run-up and run-down of the machine does: the sweep walks along the traced
//! curves in the direction of its speed change and stays on a stable solution while one
//! goes on; where it ends (a fold) or loses stability (a period doubling, a Neimark-Sacker
//! bifurcation, a fold of multiplier +1), it jumps, and where it lands is decided by a time
//! integration of the same model from the state it had there.
//!
//! ```text
//!   on curve c, point i, index direction d (speed increases along d for a run-up):
//!     next point j = i + d
//!     segment i-j stable (neither end unstable) and j ahead in speed:  grid speeds in
//!         (speed_i, speed_j] lie on this segment; go to j
//!     otherwise, at point i:
//!       - a period doubling where a period-2n curve leaves stably in the sweep direction:
//!         follow it (a supercritical doubling: no jump)
//!       - the end of a period-2n curve back on its parent: continue on the parent
//!       - else jump: integrate the model at the next grid speed from the state of point i
//!         (harmonic-balance state, the per-mode equivalent viscous damping of the loss factor
//!         as the stability analysis uses) until it settles; a period-n steady state is
//!         matched against the stable solutions of the period-n curves at that speed (relative
//!         distance of the mesh coefficients below 5 %); if none matches, the harmonic balance
//!         is solved from the steady state's Fourier coefficients and a new curve is traced
//!         from it both ways; a steady state that is not periodic marks the speed "not
//!         periodic" and the integration steps on to the next speed from its final state.
//! ```
//!
//! The run-down starts where the run-up ended (the machine is run up, then down).

use std::collections::VecDeque;

use num_complex::Complex64;
use rustfft::FftPlanner;
use serde::Serialize;

use super::curves::{Curve, CurveEnd, CurveOrigin, PointKind, Tracer};
use super::SweepError;
use crate::hb::fourier;
use crate::model::Model;
use crate::sim::analysis::{steady_response, steady_response_watched, SimOptions, Start, Watched};
use crate::sim::model::{initial_state_from_hb_period, Hysteresis};

/// What the sweep is doing at one grid speed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum GridMotion {
    /// On segment `segment` (between points `segment` and `segment + 1`) of `curve`.
    OnCurve { curve: usize, segment: usize },
    /// No stable periodic solution: what the time integration found there.
    NotPeriodic(TimeDomainSummary),
    /// Nothing could be computed (the integration failed too).
    Failed,
}

/// A steady state of the time integration at a grid speed.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct TimeDomainSummary {
    /// `period_<n>` or `not_periodic`.
    pub periodicity: String,
    /// Per mesh max and min of F / W over the kept window.
    pub dslr_max: Vec<f64>,
    pub dslr_min: Vec<f64>,
    /// Per mesh max and min of the elastic force k_h f_b(p) over W.
    pub elastic_dslr_max: Vec<f64>,
    pub elastic_dslr_min: Vec<f64>,
}

impl TimeDomainSummary {
    /// The summary of a steady response's kept window.
    pub fn of(summary: &crate::sim::analysis::PointSummary) -> Self {
        let per_mesh = |f: fn(&crate::sim::analysis::MeshSummary) -> f64| {
            summary.meshes.iter().map(f).collect()
        };
        TimeDomainSummary {
            periodicity: summary.periodicity.name(),
            dslr_max: per_mesh(|m| m.dslr_max),
            dslr_min: per_mesh(|m| m.dslr_min),
            elastic_dslr_max: per_mesh(|m| m.elastic_dslr_max),
            elastic_dslr_min: per_mesh(|m| m.elastic_dslr_min),
        }
    }
}

/// A jump of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Jump {
    /// Speed where the followed solution ended or lost stability (rpm).
    pub from_speed_rpm: f64,
    /// Grid speed where the sweep landed (rpm).
    pub to_speed_rpm: f64,
    /// Curve left (None: the start of a sweep from rest).
    pub from_curve: Option<usize>,
    /// Curve landed on (None: no stable periodic motion there).
    pub to_curve: Option<usize>,
    /// Why: fold, period_doubling, neimark_sacker, end.
    pub cause: String,
    /// Mesh periods the landing integrated in the time domain at the speed it landed (0:
    /// the single stable solution known there; not written to jumps.csv, whose figures do
    /// not depend on how the landing was found).
    #[serde(default)]
    pub landing_periods: usize,
}

/// One sweep direction over the grid.
#[derive(Debug, Clone)]
pub struct Walk {
    /// Per grid speed (ascending grid order).
    pub grid: Vec<GridMotion>,
    pub jumps: Vec<Jump>,
    /// Where the walk ended: (curve, point index, index direction) if on a curve.
    #[allow(dead_code)] // kept for inspecting a walk in a debugger; no result reads it
    pub end: Option<(usize, usize, isize)>,
    /// Curve points the sweep passed (curve, point index), in order: the followed solution
    /// between grid speeds, up to the point where it jumped.
    pub visited: Vec<(usize, usize)>,
    /// The time-domain state at the end if the walk ended without periodic motion.
    pub end_state: Option<Vec<f64>>,
}

/// Relative coefficient distance below which a time-domain steady state is the harmonic
/// balance solution of a curve (5 %: the integration and the balance differ by the equivalent
/// viscous form of the loss factor and the truncation; distinct coexisting solutions differ
/// by far more).
const MATCH_TOLERANCE: f64 = 0.05;

/// Relative coefficient distance under which two harmonic-balance solutions are the same.
const SAME_SOLUTION: f64 = 1e-6;

/// Cause of a walk's first landing (from a state, not from a curve): not recorded as a jump.
const START: &str = "start";

/// Cause of the jump that leaves a region without periodic motion onto a curve.
const NOT_PERIODIC_END: &str = "not_periodic_end";

/// Where a landing starts.
#[derive(Clone)]
struct Landing {
    /// The curve left (None: a start from rest or from a time-domain state).
    curve: Option<usize>,
    speed_rpm: f64,
    state: Option<Vec<f64>>,
    /// The curve point (curve, index) left, whose harmonic-balance state the integration
    /// starts from: made only when a landing integrates (a recovery of every dof, about as
    /// costly as 35 condensations on the two-stage reducer), not where the single stable
    /// solution known at the next speed is where it lands.
    point: Option<(usize, usize)>,
}

/// How a landing ended.
enum Outcome {
    /// On (curve, point, index direction), the grid covered up to (excluding) the index.
    OnCurve(usize, usize, isize, usize),
    /// The grid ran out without periodic motion; the last state of the integration.
    Exhausted(Option<Vec<f64>>),
}

/// Where a walk starts.
#[derive(Debug, Clone)]
pub enum WalkStart {
    /// On a curve point (curve, point index, index direction).
    OnCurve(usize, usize, isize),
    /// From a state of the time-domain model ([x, v] at phase 0) at the first grid speed.
    State(Vec<f64>),
}

/// A stable solution known at a landing's speed: a segment of a traced curve, solved there.
struct Known {
    period: usize,
    curve: usize,
    segment: usize,
    /// Harmonic-balance coefficients (period-`period` layout) of the meshes' p.
    coeffs: Vec<f64>,
}

/// Relative coefficient distance to one known stable solution within which a landing's
/// integration is on it (2 %, inside MATCH_TOLERANCE, at which a settled steady state is
/// taken for a known solution: the settled integration of the two-stage reducer lies about
/// 0.2 % from the balance, docs/continuation.md, "Landing early").
const LANDING_NEAR: f64 = 0.02;

/// How many times farther than the nearest every other known solution must be.
const LANDING_APART: f64 = 10.0;

/// Consecutive periods the integration must stay within LANDING_NEAR of the same known
/// solution, and LANDING_APART times closer to it than to any other, to be on it.
const LANDING_HELD: usize = 8;

/// The test a landing's transient is put to after each period: has it reached one of the
/// known stable solutions?
struct LandingWatch<'k> {
    /// The stable solutions known at the speed, the motion may land on.
    known: &'k [Known],
    /// The unstable solutions known there (the saddles between the stable ones' basins): the
    /// motion must be as far from them as from the other stable ones.
    repellers: &'k [Known],
    /// Per known solution, its harmonics (of its own fundamental) and the samples per period.
    harmonics: Vec<usize>,
    samples_per_period: usize,
    meshes: usize,
    /// The nearest known solution after the last period, and its distances in the last
    /// periods (up to LANDING_HELD, oldest first) of the run in which it has been near and
    /// apart.
    nearest: Option<usize>,
    recent: VecDeque<f64>,
    /// The known solution reached.
    on: Option<usize>,
}

impl<'k> LandingWatch<'k> {
    fn new(walker: &Walker<'_, '_>, known: &'k [Known], repellers: &'k [Known]) -> Self {
        let harmonics = known
            .iter()
            .chain(repellers)
            .map(|c| {
                walker
                    .family_index(c.period)
                    .map_or(0, |fi| walker.tracer.families[fi].harmonics())
            })
            .collect();
        LandingWatch {
            known,
            repellers,
            harmonics,
            samples_per_period: walker.sim.samples_per_period,
            meshes: walker.model.meshes.len(),
            nearest: None,
            recent: VecDeque::with_capacity(LANDING_HELD + 1),
            on: None,
        }
    }

    /// True once the last LANDING_HELD periods have each been within LANDING_NEAR of the
    /// same known stable solution, LANDING_APART times closer to it than to any other known
    /// solution, stable or not, and the motion is no farther from it than at the first of
    /// them nor than a period before (not receding: a ringing that carries it away waits);
    /// the solution is then `on`.
    fn reached(&mut self, p: &[Vec<f64>]) -> bool {
        let mut distances = Vec::with_capacity(self.known.len() + self.repellers.len());
        for (i, c) in self.known.iter().chain(self.repellers).enumerate() {
            let count = c.period * self.samples_per_period;
            let histories = p.iter().map(|v| &v[..]);
            let Some(x) = last_periods_coefficients(histories, count, self.harmonics[i]) else {
                return false;
            };
            // The last periods start a whole number of periods (of the excitation) after a
            // start of the solution's own period, unknown: every shift is tried.
            let d = (0..c.period)
                .map(|shift| {
                    coefficient_distance(&x, &shifted(&c.coeffs, self.meshes, shift, c.period))
                })
                .fold(f64::INFINITY, f64::min);
            distances.push(d);
        }
        let Some((i, d)) = distances[..self.known.len()]
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return false;
        };
        let apart = distances
            .iter()
            .enumerate()
            .all(|(k, &e)| k == i || e >= LANDING_APART * d);
        let near = d <= LANDING_NEAR && apart;
        if !near || self.nearest != Some(i) {
            self.recent.clear();
        }
        if near {
            self.recent.push_back(d);
            if self.recent.len() > LANDING_HELD {
                self.recent.pop_front();
            }
        }
        self.nearest = Some(i);
        // Receding: farther than LANDING_HELD - 1 periods before, or than a period before.
        let n = self.recent.len();
        let receding = n < 2 || d > self.recent[0] || d > self.recent[n - 2];
        if n == LANDING_HELD && !receding {
            self.on = Some(i);
            true
        } else {
            false
        }
    }
}

/// Mesh-major coefficients `x` of a period-`period` solution moved `shift` excitation
/// periods on in time: harmonic k (of the fundamental / period) turned by 2 pi k shift /
/// period.
fn shifted(x: &[f64], meshes: usize, shift: usize, period: usize) -> Vec<f64> {
    if shift % period == 0 {
        return x.to_vec();
    }
    let nc = x.len() / meshes.max(1);
    let mut out = x.to_vec();
    for j in 0..meshes {
        for k in 1..=(nc - 1) / 2 {
            let angle = 2.0 * std::f64::consts::PI * (k * shift) as f64 / period as f64;
            let c = Complex64::new(x[j * nc + 2 * k - 1], x[j * nc + 2 * k])
                * Complex64::from_polar(1.0, angle);
            out[j * nc + 2 * k - 1] = c.re;
            out[j * nc + 2 * k] = c.im;
        }
    }
    out
}

/// Everything the walks need.
pub struct Walker<'a, 'm> {
    pub model: &'m Model,
    pub tracer: &'a Tracer<'a, 'm>,
    pub grid: &'a [f64],
    /// Time-domain options of a landing from a lost solution, and of the following speeds
    /// of a region without periodic motion.
    pub sim: SimOptions,
    pub sim_step: SimOptions,
    /// Largest period followed.
    pub max_period: usize,
    /// Integrate every landing, also where a single stable solution is known there.
    pub always_integrate: bool,
}

/// Share of the odd harmonics in the alternating part of mesh-major coefficients (2H+1 per
/// mesh): 0 for a solution of half the period written in this layout.
fn odd_fraction(x: &[f64], meshes: usize) -> f64 {
    let nc = x.len() / meshes;
    let (mut odd, mut all) = (0.0, 0.0);
    for j in 0..meshes {
        for k in 1..=(nc - 1) / 2 {
            let e = x[j * nc + 2 * k - 1].powi(2) + x[j * nc + 2 * k].powi(2);
            all += e;
            if k % 2 == 1 {
                odd += e;
            }
        }
    }
    if all > 0.0 {
        (odd / all).sqrt()
    } else {
        0.0
    }
}

/// The coefficients of half the period: harmonic k of the result is harmonic 2k of `x`.
fn halve(x: &[f64], meshes: usize) -> Vec<f64> {
    let nc = x.len() / meshes;
    let h = (nc - 1) / 2;
    let h2 = h / 2;
    let mut out = Vec::with_capacity(meshes * (2 * h2 + 1));
    for j in 0..meshes {
        out.push(x[j * nc]);
        for k in 1..=h2 {
            out.push(x[j * nc + 4 * k - 1]);
            out.push(x[j * nc + 4 * k]);
        }
    }
    out
}

/// Fourier coefficients (mean, then cos and sin of harmonics 1..=`harmonics`) of the last
/// `count` samples of every history, one after the other; None if a history is shorter or
/// the samples cannot resolve the harmonics.
fn last_periods_coefficients<'h>(
    histories: impl Iterator<Item = &'h [f64]>,
    count: usize,
    harmonics: usize,
) -> Option<Vec<f64>> {
    let nc = fourier::coefficient_count(harmonics);
    if count < 2 * nc {
        return None;
    }
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(count);
    let mut out = Vec::new();
    for p in histories {
        if p.len() < count {
            return None;
        }
        // The kept window starts at a period boundary, so its last n periods do too.
        let start = p.len() - count;
        let mut buf: Vec<Complex64> = p[start..].iter().map(|&v| Complex64::new(v, 0.0)).collect();
        fft.process(&mut buf);
        let inv = 1.0 / count as f64;
        out.push(buf[0].re * inv);
        for k in 1..=harmonics {
            let c = buf[k] * (2.0 * inv);
            out.push(c.re);
            out.push(c.im);
        }
    }
    Some(out)
}

fn coefficient_distance(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt();
    let n: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt().max(1e-300);
    d / n
}

/// Relative size of the nudge off an unstable periodic solution ([`nudged_off`]).
const NUDGE: f64 = 1e-3;

/// The time-domain state `y` = [x, v] moved off where it stands: every coordinate of x by
/// up to NUDGE of the largest |x_i|, every one of v by up to NUDGE of the largest |v_i|, in a
/// fixed pattern of signs and sizes (the same run gives the same result), so that every
/// mode, symmetric or not, is disturbed.
fn nudged_off(y: &[f64]) -> Vec<f64> {
    let n = y.len() / 2;
    let mut out = y.to_vec();
    for half in [0..n, n..y.len()] {
        let scale = y[half.clone()].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for i in half {
            // Golden-ratio sequence in [-1, 1): no two coordinates moved alike.
            let pattern = 2.0 * ((i as f64 + 1.0) * 0.618_033_988_749_895).fract() - 1.0;
            out[i] += NUDGE * scale * pattern;
        }
    }
    out
}

/// Time-domain options of the landings: the stability model's damping form and enough
/// samples for the harmonics of the longest period followed.
pub fn landing_options(harmonics: usize, max_period: usize) -> SimOptions {
    SimOptions {
        hysteresis: Hysteresis::EquivalentViscousPerMode,
        start: Start::Rest,
        max_transient_periods: 1000,
        samples_per_period: (4 * (harmonics + 1)).next_power_of_two().max(128),
        max_subharmonic: max_period.max(8),
        ..SimOptions::default()
    }
}

impl<'a, 'm> Walker<'a, 'm> {
    fn family_index(&self, period: usize) -> Option<usize> {
        self.tracer.families.iter().position(|f| f.period == period)
    }

    /// Index direction along which speed increases in sweep direction `sigma` at point i.
    fn direction_at(curve: &Curve, i: usize, sigma: f64) -> isize {
        let pts = &curve.points;
        if i + 1 < pts.len() && sigma * (pts[i + 1].speed_rpm - pts[i].speed_rpm) > 0.0 {
            1
        } else if i > 0 && sigma * (pts[i - 1].speed_rpm - pts[i].speed_rpm) > 0.0 {
            -1
        } else {
            1
        }
    }

    /// Solves the curve's family at `speed_rpm` from the segment (k, k+1) interpolated there.
    pub fn solve_on_segment(
        &self,
        curve: &Curve,
        k: usize,
        speed_rpm: f64,
    ) -> Result<Option<Vec<f64>>, SweepError> {
        let s = self.solve_on_segment_with_status(curve, k, speed_rpm)?;
        Ok(s.status.is_converged().then_some(s.coeffs))
    }

    /// [`Self::solve_on_segment`] with the whole point solution (iterations, residual).
    pub fn solve_on_segment_with_status(
        &self,
        curve: &Curve,
        k: usize,
        speed_rpm: f64,
    ) -> Result<crate::hb::PointSolution, SweepError> {
        let fi = self
            .family_index(curve.period)
            .ok_or(SweepError::UnknownPeriod {
                curve: curve.id,
                period: curve.period,
            })?;
        let p = self.tracer.families[fi].problem(speed_rpm)?;
        self.solve_on_segment_in(&p, curve, k, speed_rpm)
    }

    /// [`Self::solve_on_segment_with_status`] on the curve family's problem `p` at
    /// `speed_rpm`, made by the caller (who needs it for the point's values too).
    pub fn solve_on_segment_in(
        &self,
        p: &crate::hb::HarmonicProblem,
        curve: &Curve,
        k: usize,
        speed_rpm: f64,
    ) -> Result<crate::hb::PointSolution, SweepError> {
        let (a, b) = (&curve.points[k], &curve.points[k + 1]);
        let span = b.speed_rpm - a.speed_rpm;
        let t = if span != 0.0 {
            ((speed_rpm - a.speed_rpm) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let guess: Vec<f64> = a
            .coefficients()
            .iter()
            .zip(b.coefficients())
            .map(|(x, y)| x + t * (y - x))
            .collect();
        let local = crate::hb::NewtonOptions {
            homotopy: None,
            fixed_point: None,
            ..self.tracer.settings.newton
        };
        Ok(crate::hb::Workspace::with_kept(p, |ws| {
            crate::hb::solve_point(p, Some(&guess), &local, ws)
        })?)
    }

    /// Stable segments of period-`period` curves that contain `speed_rpm`, with the solution
    /// there.
    fn candidates(
        &self,
        curves: &[Curve],
        period: usize,
        speed_rpm: f64,
    ) -> Result<Vec<(usize, usize, Vec<f64>)>, SweepError> {
        self.segment_solutions(curves, period, speed_rpm, true)
    }

    /// The solutions known at `speed_rpm`, of every period followed: the stable ones if
    /// `stable`, else the unstable ones.
    fn known_solutions(
        &self,
        curves: &[Curve],
        speed_rpm: f64,
        stable: bool,
    ) -> Result<Vec<Known>, SweepError> {
        let mut known = Vec::new();
        let mut period = 1;
        while period <= self.max_period {
            for (curve, segment, coeffs) in
                self.segment_solutions(curves, period, speed_rpm, stable)?
            {
                known.push(Known {
                    period,
                    curve,
                    segment,
                    coeffs,
                });
            }
            period *= 2;
        }
        Ok(known)
    }

    /// Segments of period-`period` curves that contain `speed_rpm`, with the solution there:
    /// the stable ones (both ends stable) if `stable`, else the others (an end unstable).
    fn segment_solutions(
        &self,
        curves: &[Curve],
        period: usize,
        speed_rpm: f64,
        stable: bool,
    ) -> Result<Vec<(usize, usize, Vec<f64>)>, SweepError> {
        let mut out = Vec::new();
        for c in curves.iter().filter(|c| c.period == period) {
            for k in 0..c.points.len().saturating_sub(1) {
                let (a, b) = (&c.points[k], &c.points[k + 1]);
                let (lo, hi) = (a.speed_rpm.min(b.speed_rpm), a.speed_rpm.max(b.speed_rpm));
                let unstable = a.is_unstable() || b.is_unstable();
                if speed_rpm < lo || speed_rpm > hi || unstable == stable {
                    continue;
                }
                if let Some(x) = self.solve_on_segment(c, k, speed_rpm)? {
                    out.push((c.id, k, x));
                }
            }
        }
        Ok(out)
    }

    /// Fourier coefficients (period-n layout, harmonics n H) of the last n periods of every
    /// mesh's p in a steady response, then of every journal's ux and uy where the response
    /// holds them: the coordinates of the harmonic-balance problem in its order.
    fn steady_coefficients(
        &self,
        response: &crate::sim::analysis::SteadyResponse,
        n: usize,
        harmonics: usize,
    ) -> Option<Vec<f64>> {
        let histories = response
            .meshes
            .iter()
            .map(|mesh| &mesh.relative_displacement_m[..])
            .chain(
                response
                    .journal_displacement_m
                    .iter()
                    .flat_map(|[ux, uy]| [&ux[..], &uy[..]]),
            );
        last_periods_coefficients(histories, n * self.sim.samples_per_period, harmonics)
    }

    /// Lands a sweep that left curve `c` at point `i` onto whatever the time integration
    /// reaches at the grid speeds from `gi` on (sweep order `order`). Returns the new position
    /// on a curve and the first grid index it covers, after writing `NotPeriodic` / `Failed`
    /// into `out` for the speeds passed without one.
    #[allow(clippy::too_many_arguments)]
    fn land(
        &self,
        curves: &mut Vec<Curve>,
        from: Landing,
        order: &[usize],
        mut gi: usize,
        sigma: f64,
        out: &mut [GridMotion],
        jumps: &mut Vec<Jump>,
        cause: &str,
    ) -> Result<Outcome, SweepError> {
        let from_speed = from.speed_rpm;
        let mut state = from.state.clone();
        let mut lost_point = from.point;
        let mut first = true;
        // Whether the integration at this grid speed was restarted off an unstable solution.
        let mut nudged = false;
        // After speeds without periodic motion, the landing on a curve leaves that region:
        // a jump from its last speed.
        let mut region_end: Option<Landing> = None;
        // Periods integrated at the current speed (grid index `integrated_at`, a nudged
        // restart's included), for the jump's record.
        let (mut integrated, mut integrated_at) = (0, gi);
        while gi < order.len() {
            if integrated_at != gi {
                (integrated, integrated_at) = (0, gi);
            }
            let speed = self.grid[order[gi]];
            // A single stable solution known at this speed (of any period followed) is where
            // the jump lands, unless every landing is to be integrated: the time integration
            // decides between several, or when there is none.
            let mut known: Vec<Known> = Vec::new();
            if first && !self.always_integrate && from.curve.is_some() {
                known = self.known_solutions(curves, speed, true)?;
                if let [Known {
                    curve: cid,
                    segment: k,
                    ..
                }] = known[..]
                {
                    return Ok(self.land_on(
                        curves,
                        cid,
                        k,
                        sigma,
                        &from,
                        speed,
                        cause,
                        integrated,
                        jumps,
                        &mut out[order[gi]],
                        gi + 1,
                    ));
                }
            }
            let lost = lost_point
                .take()
                .and_then(|(c, i)| self.solution_state(curves, c, i));
            let Some(y0) = state.take().or(lost) else {
                out[order[gi]] = GridMotion::Failed;
                gi += 1;
                continue;
            };
            // The first integration starts from the lost solution (a long transient may be
            // needed to leave it); inside a region without periodic motion each speed starts
            // from the last one's final state, already on the attractor.
            let sim = if first || nudged {
                &self.sim
            } else {
                &self.sim_step
            };
            first = false;
            // Several stable solutions known here: the integration from the lost one stops
            // as soon as it is all but on one of them (`LandingWatch`).
            let watched =
                if known.len() > 1 && !self.model.bearings.iter().any(|b| b.clearance.is_some()) {
                    let repellers = self.known_solutions(curves, speed, false)?;
                    let mut watch = LandingWatch::new(self, &known, &repellers);
                    let r = {
                        let mut stop = |p: &[Vec<f64>]| watch.reached(p);
                        let mut w = crate::sim::analysis::TransientWatch {
                            periods: self.max_period,
                            stop: &mut stop,
                        };
                        steady_response_watched(self.model, speed, sim, Some(y0), &mut w)
                    };
                    // The watch stops the integration only once it names a known solution.
                    match r.map(|r| (r, watch.on)) {
                        Ok((Watched::Stopped { transient_periods }, Some(i))) => {
                            let Known {
                                curve: cid,
                                segment: k,
                                ..
                            } = known[i];
                            return Ok(self.land_on(
                                curves,
                                cid,
                                k,
                                sigma,
                                &from,
                                speed,
                                cause,
                                integrated + transient_periods,
                                jumps,
                                &mut out[order[gi]],
                                gi + 1,
                            ));
                        }
                        Ok((Watched::Steady(r), _)) => Ok(*r),
                        Ok((Watched::Stopped { .. }, None)) => {
                            unreachable!("the landing's watch stops only on a named solution")
                        }
                        Err(e) => Err(e),
                    }
                } else {
                    steady_response(self.model, speed, sim, Some(y0))
                };
            let response = match watched {
                Ok(r) => {
                    integrated += r.summary.transient_periods + sim.periods_keep;
                    r
                }
                Err(_) => {
                    out[order[gi]] = GridMotion::Failed;
                    gi += 1;
                    continue;
                }
            };
            let n = response.summary.periodicity.order();
            let summary = TimeDomainSummary::of(&response.summary);
            // A response the classification calls periodic gives its period; one that did not
            // settle may still be the slow decay (a lightly damped low mode ringing) onto a
            // stable period-1 solution: polished, that solution must then lie within the
            // match tolerance of the last period integrated.
            let settled = (1..=self.max_period).contains(&n);
            let n = if settled { n } else { 1 };
            let (from, cause) = match &region_end {
                Some(end) => (end, NOT_PERIODIC_END),
                None => (&from, cause),
            };
            let mut on_unstable = false;
            if let Some((n, fi, x_td, polished)) = self.periodic_solution(&response, n, speed)? {
                // A known stable solution? Compared with the steady state itself, and with the
                // harmonic balance solved from it (which removes what is left of the transient).
                let mut best: Option<(f64, usize, usize)> = None;
                for (cid, k, x) in &self.candidates(curves, n, speed)? {
                    let same = settled
                        && polished
                            .as_ref()
                            .is_some_and(|p| coefficient_distance(p, x) <= SAME_SOLUTION);
                    let d = if same {
                        0.0
                    } else {
                        coefficient_distance(&x_td, x)
                    };
                    if best.is_none_or(|b| d < b.0) {
                        best = Some((d, *cid, *k));
                    }
                }
                if let Some((_, cid, k)) = best.filter(|b| b.0 <= MATCH_TOLERANCE) {
                    return Ok(self.land_on(
                        curves,
                        cid,
                        k,
                        sigma,
                        &from,
                        speed,
                        cause,
                        integrated,
                        jumps,
                        &mut out[order[gi]],
                        gi + 1,
                    ));
                }
                // A new stable solution: from the steady state, traced both ways.
                if let Some(x) = polished
                    .filter(|p| settled || coefficient_distance(&x_td, p) <= MATCH_TOLERANCE)
                {
                    let stable = self.tracer.floquet(fi, speed, &x).is_none_or(|f| f.stable);
                    on_unstable = settled && !stable;
                    if stable {
                        let id = curves.len();
                        let curve = self.trace_both_ways(id, fi, speed, x)?;
                        let k = curve
                            .points
                            .iter()
                            .position(|p| p.speed_rpm == speed)
                            .unwrap_or(0)
                            .min(curve.points.len().saturating_sub(2));
                        curves.push(curve);
                        return Ok(self.land_on(
                            curves,
                            id,
                            k,
                            sigma,
                            &from,
                            speed,
                            cause,
                            integrated,
                            jumps,
                            &mut out[order[gi]],
                            gi + 1,
                        ));
                    }
                }
            }
            // Settled on a solution the Floquet analysis calls unstable: the integration
            // started on it and never left, which only a symmetric model does (a journal in
            // clearance on the line of action: the motion off it is never excited). A real
            // rig's imperfections would; so does one restart from the final state nudged off
            // the solution (`nudged_off`), before the speed counts as without periodic motion.
            if on_unstable && !nudged {
                nudged = true;
                state = Some(nudged_off(&response.final_state));
                continue;
            }
            nudged = false;
            let entering = region_end.is_none()
                && (gi == 0 || !matches!(out[order[gi - 1]], GridMotion::NotPeriodic(_)));
            if entering && cause != START {
                jumps.push(Jump {
                    from_speed_rpm: from_speed,
                    to_speed_rpm: speed,
                    from_curve: from.curve,
                    to_curve: None,
                    cause: cause.to_string(),
                    landing_periods: integrated,
                });
            }
            out[order[gi]] = GridMotion::NotPeriodic(summary);
            state = Some(response.final_state);
            region_end = Some(Landing {
                curve: None,
                speed_rpm: speed,
                state: None,
                point: None,
            });
            gi += 1;
        }
        Ok(Outcome::Exhausted(state))
    }

    /// Records a landing on segment k of curve `cid` at `speed_rpm` (the grid point `cell`)
    /// and returns the walk's new position: the segment's end behind the landing in the sweep
    /// direction, and the next grid index `next`.
    #[allow(clippy::too_many_arguments)]
    fn land_on(
        &self,
        curves: &[Curve],
        cid: usize,
        k: usize,
        sigma: f64,
        from: &Landing,
        speed_rpm: f64,
        cause: &str,
        integrated_periods: usize,
        jumps: &mut Vec<Jump>,
        cell: &mut GridMotion,
        next: usize,
    ) -> Outcome {
        let dir = Self::direction_at(&curves[cid], k, sigma);
        let at = if dir > 0 { k } else { k + 1 };
        // A walk's own start is no jump.
        if cause != START {
            jumps.push(Jump {
                from_speed_rpm: from.speed_rpm,
                to_speed_rpm: speed_rpm,
                from_curve: from.curve,
                to_curve: Some(cid),
                cause: cause.to_string(),
                landing_periods: integrated_periods,
            });
        }
        *cell = GridMotion::OnCurve {
            curve: cid,
            segment: k,
        };
        Outcome::OnCurve(cid, at, dir, next)
    }

    /// The landing that starts from point i of curve c (its harmonic-balance state).
    fn landing_from(&self, curves: &[Curve], c: usize, i: usize) -> Landing {
        Landing {
            curve: Some(c),
            speed_rpm: curves[c].points[i].speed_rpm,
            state: None,
            point: Some((c, i)),
        }
    }

    /// The time-domain state [x, v] at phase 0 of point i of curve c's harmonic-balance
    /// solution (None if it cannot be made).
    fn solution_state(&self, curves: &[Curve], c: usize, i: usize) -> Option<Vec<f64>> {
        let p = &curves[c].points[i];
        initial_state_from_hb_period(
            self.model,
            p.speed_rpm,
            p.coefficients(),
            curves[c].period as u64,
        )
        .ok()
    }

    /// The periodic solution a steady response of period `n` settled on: its period (reduced
    /// while the odd harmonics of the n-period coefficients are negligible: a slowly decaying
    /// remnant of a transient can make a period-1 state look period-2), family, Fourier
    /// coefficients, and the harmonic balance solved from them (None if it did not converge).
    fn periodic_solution(
        &self,
        response: &crate::sim::analysis::SteadyResponse,
        n: usize,
        speed_rpm: f64,
    ) -> Result<Option<(usize, usize, Vec<f64>, Option<Vec<f64>>)>, SweepError> {
        if n == 0 || n > self.max_period {
            return Ok(None);
        }
        let Some(fi) = self.family_index(n) else {
            return Ok(None);
        };
        let h = self.tracer.families[fi].harmonics();
        let Some(mut x) = self.steady_coefficients(response, n, h) else {
            return Ok(None);
        };
        let mut n = n;
        let mut meshes = self.model.meshes.len();
        if self.model.bearings.iter().any(|b| b.clearance.is_some()) {
            // The steady response gives the meshes' and the journals' coefficients, so that
            // a period-2 content in a journal keeps the period below; where the response
            // has no journal histories (a closed-form contact propagation), the journals
            // start from the problem's permanent-contact guess.
            let problem = self.tracer.families[fi].problem(speed_rpm)?;
            let guess = problem.contact_coeffs();
            if x.len() < guess.len() {
                x.extend_from_slice(&guess[x.len()..]);
            }
            meshes = problem.coordinate_count();
        }
        // A remnant of 0.1 % of the alternating part is noise of the steady state.
        while n > 1 && odd_fraction(&x, meshes) < 1e-3 {
            x = halve(&x, meshes);
            n /= 2;
        }
        loop {
            let Some(fi) = self.family_index(n) else {
                return Ok(None);
            };
            let polished = self.tracer.solve(fi, speed_rpm, Some(&x))?;
            match polished {
                Some(p) if n > 1 && odd_fraction(&p, meshes) < 1e-6 => {
                    x = halve(&x, meshes);
                    n /= 2;
                }
                other => return Ok(Some((n, fi, x, other))),
            }
        }
    }

    /// A new curve through the solution `x` at `speed_rpm`, traced towards both bounds.
    fn trace_both_ways(
        &self,
        id: usize,
        fi: usize,
        speed_rpm: f64,
        x: Vec<f64>,
    ) -> Result<Curve, SweepError> {
        let origin = CurveOrigin::TimeIntegration { speed_rpm };
        let down = self
            .tracer
            .trace(id, fi, origin, speed_rpm, x.clone(), -1.0, None, None)?;
        let up = self
            .tracer
            .trace(id, fi, origin, speed_rpm, x, 1.0, None, None)?;
        // Down trace reversed (arclength negated), then the up trace without its start.
        let mut points: Vec<_> = down
            .points
            .into_iter()
            .rev()
            .map(|mut p| {
                p.arclength = -p.arclength;
                p
            })
            .collect();
        points.extend(up.points.into_iter().skip(1));
        Ok(Curve {
            id,
            period: self.tracer.families[fi].period,
            origin,
            end: up.end,
            points,
        })
    }

    /// The child curve leaving curve `c` at its period-doubling point `i`, stably and ahead
    /// in speed, if there is one: (curve, index 0, direction +1).
    fn supercritical_child(
        &self,
        curves: &[Curve],
        c: usize,
        i: usize,
        sigma: f64,
    ) -> Option<(usize, usize, isize)> {
        let speed = curves[c].points[i].speed_rpm;
        let tol = 1e-6 * self.tracer.settings.scales.parameter;
        curves.iter().find_map(|child| {
            let CurveOrigin::PeriodDoubling { parent, speed_rpm } = child.origin else {
                return None;
            };
            if parent != c || (speed_rpm - speed).abs() > tol || child.points.len() < 2 {
                return None;
            }
            let (a, b) = (&child.points[0], &child.points[1]);
            (sigma * (b.speed_rpm - a.speed_rpm) > 0.0 && !b.is_unstable())
                .then_some((child.id, 0, 1))
        })
    }

    /// For a child curve that ended back on its parent: the parent's period-doubling point
    /// there and the direction ahead in speed, if the parent is stable ahead.
    fn parent_after_return(
        &self,
        curves: &[Curve],
        c: usize,
        i: usize,
        sigma: f64,
    ) -> Option<(usize, usize, isize)> {
        let child = &curves[c];
        let CurveOrigin::PeriodDoubling { parent, .. } = child.origin else {
            return None;
        };
        if child.end != CurveEnd::Reconnected || i + 1 != child.points.len() {
            return None;
        }
        let speed = child.points[i].speed_rpm;
        let pc = &curves[parent];
        let k = pc
            .points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::PeriodDoubling)
            .min_by(|a, b| {
                (a.1.speed_rpm - speed)
                    .abs()
                    .total_cmp(&(b.1.speed_rpm - speed).abs())
            })?
            .0;
        let dir = Self::direction_at(pc, k, sigma);
        let j = k as isize + dir;
        if j < 0 || j as usize >= pc.points.len() {
            return None;
        }
        let next = &pc.points[j as usize];
        (!next.is_unstable() && sigma * (next.speed_rpm - pc.points[k].speed_rpm) > 0.0)
            .then_some((parent, k, dir))
    }

    /// One sweep over the grid in direction `sigma` (+1 up, -1 down) from `start` (curve,
    /// point, index direction).
    pub fn walk(
        &self,
        curves: &mut Vec<Curve>,
        sigma: f64,
        start: WalkStart,
    ) -> Result<Walk, SweepError> {
        let n = self.grid.len();
        let order: Vec<usize> = if sigma > 0.0 {
            (0..n).collect()
        } else {
            (0..n).rev().collect()
        };
        let key = |s: f64| sigma * s;
        let eps = 1e-9 * self.tracer.settings.scales.parameter;
        let mut out = vec![GridMotion::Failed; n];
        let mut jumps = Vec::new();
        let mut gi = 0;
        let (mut c, mut i, mut d) = match start {
            WalkStart::OnCurve(c, i, d) => (c, i, d),
            WalkStart::State(y) => {
                let from = Landing {
                    curve: None,
                    speed_rpm: self.grid[order[0]],
                    state: Some(y),
                    point: None,
                };
                match self.land(curves, from, &order, 0, sigma, &mut out, &mut jumps, START)? {
                    Outcome::OnCurve(c, i, d, g) => {
                        gi = g;
                        (c, i, d)
                    }
                    Outcome::Exhausted(state) => {
                        return Ok(Walk {
                            grid: out,
                            jumps,
                            end: None,
                            visited: Vec::new(),
                            end_state: state,
                        })
                    }
                }
            }
        };
        // Grid speeds behind the start (none normally) stay Failed.
        while gi < n && key(self.grid[order[gi]]) < key(curves[c].points[i].speed_rpm) - eps {
            gi += 1;
        }
        let mut guard = 0usize;
        let mut end = None;
        let mut end_state = None;
        let mut visited = vec![(c, i)];
        if curves[c].points[i].is_unstable() {
            // The sweep cannot start on an unstable solution: integrate from it.
            let from = self.landing_from(curves, c, i);
            match self.land(
                curves, from, &order, gi, sigma, &mut out, &mut jumps, "unstable",
            )? {
                Outcome::OnCurve(nc, ni, nd, ngi) => {
                    c = nc;
                    i = ni;
                    d = nd;
                    gi = ngi;
                }
                Outcome::Exhausted(state) => {
                    return Ok(Walk {
                        grid: out,
                        jumps,
                        end: None,
                        visited,
                        end_state: state,
                    })
                }
            }
        }
        while gi < n {
            guard += 1;
            if guard > 1_000_000 {
                break;
            }
            let len = curves[c].points.len();
            let j = i as isize + d;
            let here = curves[c].points[i].speed_rpm;
            // Grid speeds exactly at the current point.
            while gi < n && (key(self.grid[order[gi]]) - key(here)).abs() <= eps {
                let seg = if j >= 0 && (j as usize) < len {
                    i.min(j as usize)
                } else {
                    i.saturating_sub(1)
                };
                if !curves[c].points[i].is_unstable() && len >= 2 {
                    out[order[gi]] = GridMotion::OnCurve {
                        curve: c,
                        segment: seg.min(len - 2),
                    };
                }
                gi += 1;
            }
            if gi >= n {
                end = Some((c, i, d));
                break;
            }
            let ahead = j >= 0 && (j as usize) < len && {
                let next = &curves[c].points[j as usize];
                key(next.speed_rpm) > key(here)
                    && !next.is_unstable()
                    && !curves[c].points[i].is_unstable()
            };
            if ahead {
                let j = j as usize;
                let there = curves[c].points[j].speed_rpm;
                while gi < n && key(self.grid[order[gi]]) <= key(there) + eps {
                    out[order[gi]] = GridMotion::OnCurve {
                        curve: c,
                        segment: i.min(j),
                    };
                    gi += 1;
                }
                i = j;
                visited.push((c, i));
                continue;
            }
            // An event at point i.
            let kind = curves[c].points[i].kind;
            if kind == PointKind::PeriodDoubling {
                if let Some(s) = self.supercritical_child(curves, c, i, sigma) {
                    (c, i, d) = s;
                    visited.push((c, i));
                    continue;
                }
            }
            if let Some(s) = self.parent_after_return(curves, c, i, sigma) {
                (c, i, d) = s;
                visited.push((c, i));
                continue;
            }
            let cause = if j < 0 || j as usize >= len {
                "end".to_string()
            } else if key(curves[c].points[j as usize].speed_rpm) <= key(here) {
                "fold".to_string()
            } else if kind == PointKind::Regular || kind == PointKind::Peak {
                // Stability lost without a located bifurcation in between (a coarse step).
                "unstable".to_string()
            } else {
                kind.name().to_string()
            };
            let from = self.landing_from(curves, c, i);
            match self.land(
                curves, from, &order, gi, sigma, &mut out, &mut jumps, &cause,
            )? {
                Outcome::OnCurve(nc, ni, nd, ngi) => {
                    c = nc;
                    i = ni;
                    d = nd;
                    gi = ngi;
                }
                Outcome::Exhausted(state) => {
                    end_state = state;
                    break;
                }
            }
        }
        if gi >= n && end.is_none() {
            end = Some((c, i, d));
        }
        Ok(Walk {
            grid: out,
            jumps,
            end,
            visited,
            end_state,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples of a mesh p over `periods` excitation periods of `spp` samples, from
    /// mesh-major coefficients of fundamental (excitation) / `period`: a0 + sum of
    /// re_k cos - im_k sin (the layout `last_periods_coefficients` reads).
    fn samples_of(c: &[f64], period: usize, spp: usize, periods: usize) -> Vec<f64> {
        let n = period * spp;
        (0..periods * spp)
            .map(|j| {
                let mut v = c[0];
                for k in 1..=(c.len() - 1) / 2 {
                    let a = 2.0 * std::f64::consts::PI * (k * j) as f64 / n as f64;
                    v += c[2 * k - 1] * a.cos() - c[2 * k] * a.sin();
                }
                v
            })
            .collect()
    }

    /// A period-4 solution read off a window that starts one excitation period later is the
    /// solution shifted by one period: harmonic k turned by 2 pi k / 4 (a turn the wrong way
    /// round gives other coefficients for k = 1, 3).
    #[test]
    fn a_window_one_period_later_reads_the_shifted_solution() {
        let (spp, period, h) = (32, 4, 5);
        let c: Vec<f64> = (0..2 * h + 1)
            .map(|i| 1.0 / (1.0 + i as f64) - 0.3)
            .collect();
        let p = samples_of(&c, period, spp, 8);
        let read = |end: usize| last_periods_coefficients([&p[..end]].into_iter(), period * spp, h);
        let c0 = read(period * spp).unwrap();
        let c1 = read((period + 1) * spp).unwrap();
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(&c0, &c), "{c0:?}");
        assert!(close(&shifted(&c0, 1, 1, period), &c1), "{c1:?}");
        assert!(!close(&shifted(&c0, 1, 3, period), &c1));
        assert!(close(&shifted(&c0, 1, period, period), &c0));
    }

    /// The landing's watch on a transient that closes in on solution A: it stops in the
    /// LANDING_HELD-th period after the motion came within LANDING_NEAR of A (and far
    /// from B), and names A; it never stops while the motion stays 3 % away, nor between two
    /// known solutions that are the same (not apart), nor next to an unstable one.
    #[test]
    fn the_landing_watch_stops_once_the_motion_has_stayed_on_one_known_solution() {
        let (spp, h) = (32, 3);
        let a = vec![1.0, 0.5, -0.2, 0.1, 0.05, 0.02, -0.01];
        let b = vec![1.0, -0.4, 0.3, 0.1, 0.0, 0.0, 0.02];
        let known = |coeffs: [&Vec<f64>; 2]| -> Vec<Known> {
            coeffs
                .iter()
                .enumerate()
                .map(|(i, c)| Known {
                    period: 1,
                    curve: i,
                    segment: 0,
                    coeffs: c.to_vec(),
                })
                .collect()
        };
        let watch_with = |known: &[Known], repellers: &[Known]| -> Vec<bool> {
            let mut w = LandingWatch {
                known,
                repellers,
                harmonics: vec![h; known.len() + repellers.len()],
                samples_per_period: spp,
                meshes: 1,
                nearest: None,
                recent: VecDeque::new(),
                on: None,
            };
            let norm = a.iter().map(|x| x * x).sum::<f64>().sqrt();
            // Away from A by 0.2 |A| e^(-i/2) along its first harmonic after period i.
            let mut calls = Vec::new();
            for i in 0..40 {
                let mut x = a.clone();
                x[1] += 0.2 * norm * (-(i as f64) / 2.0).exp();
                calls.push(w.reached(&[samples_of(&x, 1, spp, 1)]));
                if *calls.last().unwrap() {
                    assert_eq!(w.on, Some(0));
                    break;
                }
            }
            calls
        };
        let watch = |known: &[Known]| watch_with(known, &[]);
        let calls = watch(&known([&a, &b]));
        // Distance 0.2 e^(-i/2) <= 0.02 from i = 5 (0.0164) on: near for periods 5..=12.
        assert_eq!(calls.len(), 5 + LANDING_HELD, "{calls:?}");
        assert!(calls.last().unwrap());
        assert!(!watch(&known([&a, &a])).iter().any(|&c| c));
        let off: Vec<f64> = a.iter().map(|x| x * 1.03).collect();
        assert!(!watch(&known([&off, &b])).iter().any(|&c| c));
        // An unstable solution 0.1 % from A (A at its fold, the saddle beside it): the watch
        // waits until the motion is ten times nearer A than the saddle (0.2 e^(-i/2) <=
        // 1e-4 from i = 16 on), then LANDING_HELD periods more.
        let saddle: Vec<f64> = a.iter().map(|x| x * 1.001).collect();
        let calls = watch_with(&known([&a, &b]), &known([&saddle, &b])[..1]);
        assert_eq!(calls.len(), 16 + LANDING_HELD, "{calls:?}");
        // A motion that recedes from A while near it (a ringing) is not taken as landed.
        let mut w = LandingWatch {
            known: &known([&a, &b]),
            repellers: &[],
            harmonics: vec![h; 2],
            samples_per_period: spp,
            meshes: 1,
            nearest: None,
            recent: VecDeque::new(),
            on: None,
        };
        let norm = a.iter().map(|x| x * x).sum::<f64>().sqrt();
        for i in 0..40 {
            let mut x = a.clone();
            x[1] += 0.001 * norm * (1.0 + 0.1 * i as f64);
            assert!(!w.reached(&[samples_of(&x, 1, spp, 1)]), "period {i}");
        }
        // Nor one that came in close and recedes since: within 2 % from the first period on
        // (1.9 %, then 0.1 % and steadily away), always farther than LANDING_HELD - 1
        // periods before, though nearer than where it came in.
        let (mut w, mut seen) = (LandingWatch { nearest: None, ..w }, Vec::new());
        w.recent.clear();
        for (i, d) in std::iter::once(0.019)
            .chain((0..10).map(|k| 0.001 + 0.002 * k as f64))
            .enumerate()
        {
            let mut x = a.clone();
            x[1] += d * norm;
            seen.push(d);
            assert!(
                !w.reached(&[samples_of(&x, 1, spp, 1)]),
                "period {i}: {seen:?}"
            );
        }
    }

    /// A landing's period test on a mesh and a journal in clearance: the mesh p repeats every
    /// period but for a 5e-4 remnant of period-2 content, the journal's orbit carries most of
    /// the period-2 content (a subharmonic half-whirl of 30 % of its amplitude). The
    /// coefficients read off the integrated histories (closed form: the amplitudes put in)
    /// keep period 2; the journal's permanent-contact guess (period-1 content only, as the
    /// landing took it before) made the odd share fall under the 1e-3 of the halving test.
    #[test]
    fn journal_period_two_content_keeps_the_landing_period() {
        let (spp, n, h) = (64, 2, 8);
        let count = n * spp;
        // Phase over the two periods kept: harmonic k of the period-2 fundamental.
        let wave = |k: f64, a: f64, b: f64| -> Vec<f64> {
            (0..count)
                .map(|i| {
                    let theta = 2.0 * std::f64::consts::PI * i as f64 / count as f64;
                    a * (k * theta).cos() + b * (k * theta).sin()
                })
                .collect()
        };
        let sum = |a: Vec<f64>, b: Vec<f64>| -> Vec<f64> {
            a.iter().zip(&b).map(|(x, y)| x + y).collect()
        };
        let mesh = sum(wave(2.0, 1e-6, 0.0), wave(1.0, 5e-10, 0.0));
        let ux = sum(wave(2.0, 2e-6, 0.0), wave(1.0, 6e-7, 0.0));
        let uy = sum(wave(2.0, 0.0, 2e-6), wave(1.0, 0.0, 6e-7));
        let x =
            last_periods_coefficients([&mesh[..], &ux[..], &uy[..]].into_iter(), count, h).unwrap();
        let nc = fourier::coefficient_count(h);
        assert_eq!(x.len(), 3 * nc);
        // Layout: mean, then (re, im) of 2 X_k / N = (a_k, -b_k) per harmonic k.
        for (got, want) in [
            (x[1], 5e-10),
            (x[3], 1e-6),
            (x[nc + 1], 6e-7),
            (x[nc + 3], 2e-6),
            (x[2 * nc + 2], -6e-7),
            (x[2 * nc + 4], -2e-6),
        ] {
            assert!((got - want).abs() < 1e-18, "{got} vs {want}");
        }
        assert!(odd_fraction(&x, 3) > 1e-3, "{}", odd_fraction(&x, 3));
        // The journals replaced by a period-1 orbit of the same size (the guess).
        let mut guess = x.clone();
        for (c, g) in guess.iter_mut().enumerate().skip(nc) {
            if (c % nc).div_ceil(2) % 2 == 1 {
                *g = 0.0;
            }
        }
        assert!(
            odd_fraction(&guess, 3) < 1e-3,
            "{}",
            odd_fraction(&guess, 3)
        );
    }
}
