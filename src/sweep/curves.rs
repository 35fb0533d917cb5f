//! Solution curves of a sweep: arclength continuation of the periodic solutions in speed
//! (hb::continuation), the Floquet stability of every point (stability), the folds, stability
//! changes and DSLR peaks located on them, and the period-2n curves that branch off at period
//! doublings.
//!
//! A [`Family`] is the set of harmonic-balance problems of one period: period n balances the
//! harmonics of w_0 / n (w_0 the fundamental of the excitations) up to n H, so that a
//! period-doubled motion keeps the same highest frequency. A [`Curve`] is one traced curve of
//! one family; its points carry the Floquet verdict and the mesh summaries.
//!
//! Branch switching at a period doubling (the pitchfork of the period-2n problem, where the
//! period-n solution is also a solution): at the located point the period-2n Jacobian at the
//! embedded period-n solution splits into the even harmonics (the period-n Jacobian, regular)
//! and the odd ones, whose block is singular exactly where a Floquet multiplier is -1 (it is
//! the condensed Hill matrix at exponent i w / 2). Its null vector phi (inverse iteration) is
//! the direction of the new curve; the trace starts along phi with the speed free and stops
//! when the odd part's projection on phi changes sign, i.e. when the period-2n curve has come
//! back to the period-n curve at another period doubling.

use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::Mutex;

use super::SweepError;
use crate::condense::Condensation;
use crate::error::ModelError;
use crate::hb::continuation::{
    Continuation, ContinuationOptions, ContinuationPoint, Scales, TraceEnd,
};
use crate::hb::{self, fourier, ContactRegime, HarmonicProblem, NonlinearElement, Workspace};
use crate::linalg::DenseLu;
use crate::model::Model;
use crate::stability::{CrossingKind, Floquet, FloquetMethod, StabilityModel, STABILITY_MARGIN};

/// Samples per period of the mesh summaries of curve points (DSLR, regime): 16 per highest
/// harmonic, as the AFT evaluation.
fn summary_samples(harmonics: usize) -> usize {
    fourier::default_sample_count(harmonics).max(64)
}

/// The harmonic-balance problems of one period (see the module doc).
pub struct Family<'m> {
    /// Period in fundamental periods of the excitation (1, 2, 4, ...).
    pub period: usize,
    /// The condensation at this period.
    pub cond: Condensation<'m>,
    static_loads: Vec<f64>,
}

/// Mesh quantities of a curve point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct MeshState {
    /// max F / W and min F / W.
    pub dslr_max: f64,
    pub dslr_min: f64,
    /// Contact regime.
    pub regime: ContactRegime,
}

impl<'m> Family<'m> {
    /// The family of period `period` of `model`, recovering the dof `observed`.
    pub fn new(
        model: &'m Model,
        observed: Vec<usize>,
        time_samples: usize,
        period: usize,
    ) -> Result<Self, ModelError> {
        let cond = Condensation::with_period(model, observed, time_samples, period as u64)?;
        Ok(Family {
            period,
            cond,
            static_loads: model.meshes.iter().map(|m| m.static_load_n).collect(),
        })
    }

    /// The condensed problem at a driver speed (rpm).
    pub fn problem(&self, speed_rpm: f64) -> Result<HarmonicProblem, ModelError> {
        self.cond.problem_at(speed_rpm)
    }

    /// Fundamental (rad/s) of this family at a driver speed (rpm).
    pub fn fundamental_rad_s(&self, speed_rpm: f64) -> f64 {
        self.cond.fundamental_rad_s(speed_rpm)
    }

    /// Harmonics balanced.
    pub fn harmonics(&self) -> usize {
        self.cond.harmonics()
    }

    /// The non-linear elements of this family's problems (mesh j on coordinate j).
    pub fn elements(&self) -> &[NonlinearElement] {
        self.cond.elements()
    }

    /// DSLR and regime of every mesh for the coefficients `coeffs` at `speed_rpm`.
    pub fn states(&self, speed_rpm: f64, coeffs: &[f64]) -> Result<Vec<MeshState>, hb::HbError> {
        let nc = fourier::coefficient_count(self.harmonics());
        let w = self.fundamental_rad_s(speed_rpm);
        let samples = summary_samples(self.harmonics());
        self.elements()
            .iter()
            .filter_map(NonlinearElement::as_mesh)
            .zip(&self.static_loads)
            .map(|(mesh, &static_load_n)| {
                let j = mesh.coordinate;
                let h = hb::mesh_time_history(mesh, w, &coeffs[j * nc..(j + 1) * nc], samples)?;
                let s = hb::summarize_mesh(&h, mesh.law(), static_load_n)?;
                Ok(MeshState {
                    dslr_max: s.dslr_max,
                    dslr_min: s.dslr_min,
                    regime: s.regime,
                })
            })
            .collect()
    }
}

/// What a curve point is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum PointKind {
    /// An accepted continuation step.
    Regular,
    /// A located fold (turning point in speed, multiplier +1).
    Fold,
    /// A located period doubling (multiplier -1).
    PeriodDoubling,
    /// A located Neimark-Sacker bifurcation (a complex pair of multipliers on the unit circle).
    NeimarkSacker,
    /// A located local maximum of a mesh's DSLR.
    Peak,
}

impl PointKind {
    /// Lower-case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            PointKind::Regular => "regular",
            PointKind::Fold => "fold",
            PointKind::PeriodDoubling => "period_doubling",
            PointKind::NeimarkSacker => "neimark_sacker",
            PointKind::Peak => "peak",
        }
    }

    /// True for the bifurcation kinds.
    pub fn is_bifurcation(self) -> bool {
        matches!(
            self,
            PointKind::Fold | PointKind::PeriodDoubling | PointKind::NeimarkSacker
        )
    }

    fn of_crossing(kind: CrossingKind) -> Self {
        match kind {
            CrossingKind::Fold => PointKind::Fold,
            CrossingKind::PeriodDoubling => PointKind::PeriodDoubling,
            CrossingKind::NeimarkSacker => PointKind::NeimarkSacker,
        }
    }
}

/// A point of a traced curve.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct CurvePoint {
    /// Scaled arclength along the curve (see docs/continuation.md).
    pub arclength: f64,
    /// Driver speed (rpm).
    pub speed_rpm: f64,
    pub kind: PointKind,
    pub meshes: Vec<MeshState>,
    /// Floquet multipliers and verdict (None when the stability analysis is off or failed).
    pub floquet: Option<Floquet>,
    /// At a located bifurcation, the Floquet multiplier that crosses the unit circle there
    /// (re, im): of this point's multipliers the one nearest +1 at a fold, and at a
    /// stability change the one nearest the direction on the circle of the unstable
    /// neighbour's largest multiplier (-1 for a period doubling). None elsewhere.
    #[serde(default)]
    pub crossing_multiplier: Option<(f64, f64)>,
    /// The continuation point (coefficients in the family's layout, tangent).
    #[serde(skip)]
    pub(crate) point: ContinuationPoint,
}

impl CurvePoint {
    /// Harmonic coefficients of every mesh's p (the family's layout).
    pub fn coefficients(&self) -> &[f64] {
        &self.point.coeffs
    }

    /// Unstable by its Floquet multipliers (a located bifurcation point is the boundary and
    /// counts as not unstable).
    pub fn is_unstable(&self) -> bool {
        !self.kind.is_bifurcation() && self.floquet.as_ref().is_some_and(|f| !f.stable)
    }
}

/// Where a curve starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub enum CurveOrigin {
    /// From the linear (permanent-contact) solution at a speed.
    Linear { speed_rpm: f64 },
    /// Branching off curve `parent` at its period doubling at `speed_rpm`.
    PeriodDoubling { parent: usize, speed_rpm: f64 },
    /// From the steady state of a time integration at `speed_rpm` (a landing of a sweep).
    TimeIntegration { speed_rpm: f64 },
}

/// How a curve ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum CurveEnd {
    /// At a bound of the speed range.
    Bound,
    /// Back on its parent curve (a period-2n curve at a period doubling).
    Reconnected,
    /// The continuation could not go on (corrector failure at the smallest step).
    Failed,
    /// The step limit was reached.
    MaxSteps,
    /// The curve closed on itself (an isola, or a loop of a period-n curve).
    Closed,
}

/// One traced curve.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Curve {
    pub id: usize,
    /// Period in fundamental periods.
    pub period: usize,
    pub origin: CurveOrigin,
    pub end: CurveEnd,
    /// Points in arclength order.
    pub points: Vec<CurvePoint>,
}

/// A located bifurcation (read off the curves).
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Bifurcation {
    pub curve: usize,
    pub period: usize,
    pub kind: PointKind,
    pub speed_rpm: f64,
    pub arclength: f64,
    /// Per mesh.
    pub dslr_max: Vec<f64>,
    /// The Floquet multiplier that crosses the unit circle here (re, im), if computed
    /// ([`CurvePoint::crossing_multiplier`]).
    pub multiplier: Option<(f64, f64)>,
}

/// How far (|mu - 1|) a fold's crossing multiplier may lie from +1 before the fold is called
/// doubtful ([`Bifurcation::fold_disagrees`]). At a fold of the periodic solution one
/// multiplier is +1 exactly; the balance places the fold and the monodromy of the
/// linearisation about the balanced orbit gives the multipliers, so the two agree where the
/// balance is converged. The shipped cases' folds are within 0.036 of +1, except four of
/// cases/two_stage.toml's (0.10-0.56 away), which come within 0.02 of it when the harmonics
/// are doubled (docs/continuation.md, "Location").
pub const FOLD_MULTIPLIER_MISMATCH: f64 = 0.05;

impl Bifurcation {
    /// A fold whose crossing multiplier (the one nearest +1) is farther than
    /// [`FOLD_MULTIPLIER_MISMATCH`] from +1: the harmonic balance and the stability analysis
    /// disagree there, most often because the balance is short of harmonics (a superharmonic
    /// resonance at low speed). False for other kinds and where no multiplier was computed.
    pub fn fold_disagrees(&self) -> bool {
        self.kind == PointKind::Fold
            && self.multiplier.is_some_and(|(re, im)| {
                (Complex64::new(re, im) - 1.0).norm() > FOLD_MULTIPLIER_MISMATCH
            })
    }

    /// The crossing multiplier (re, im) of a doubtful fold ([`Self::fold_disagrees`]), what
    /// the summary, the JSON and the report name; None for any other point.
    pub fn doubtful_multiplier(&self) -> Option<(f64, f64)> {
        self.multiplier.filter(|_| self.fold_disagrees())
    }
}

/// The located bifurcations of `curves`, in curve and arclength order.
pub fn bifurcations(curves: &[Curve]) -> Vec<Bifurcation> {
    curves
        .iter()
        .flat_map(|c| {
            c.points
                .iter()
                .filter(|p| p.kind.is_bifurcation())
                .map(move |p| Bifurcation {
                    curve: c.id,
                    period: c.period,
                    kind: p.kind,
                    speed_rpm: p.speed_rpm,
                    arclength: p.arclength,
                    dslr_max: p.meshes.iter().map(|m| m.dslr_max).collect(),
                    multiplier: p.crossing_multiplier,
                })
        })
        .collect()
}

/// Settings of the tracing.
#[derive(Debug, Clone)]
pub struct TraceSettings {
    pub continuation: ContinuationOptions,
    pub scales: Scales,
    /// Speed range (rpm).
    pub bounds: (f64, f64),
    /// Largest period traced (period doublings beyond it are located, not followed).
    pub max_period: usize,
    /// Stability method (None: no stability analysis).
    pub floquet: Option<FloquetMethod>,
    /// Narrow-resonance windows: (centre rpm, largest speed step rpm, half width rpm).
    pub windows: Vec<(f64, f64, f64)>,
    /// Largest speed change of a step anywhere (rpm), so that stability changes and narrow
    /// features are bracketed closely enough to be located.
    pub max_speed_step_rpm: f64,
    /// Newton options of the point solves outside the continuation.
    pub newton: hb::NewtonOptions,
}

impl TraceSettings {
    /// Largest speed change (rpm) of a step from `speed_rpm`: the window's step inside a
    /// narrow-resonance window, and outside the distance to the nearest window's edge (but
    /// at least its step), so that no step straddles a window.
    pub fn step_limit(&self, speed_rpm: f64) -> f64 {
        let windows = self
            .windows
            .iter()
            .map(|&(centre, step, half_width)| {
                let d = (speed_rpm - centre).abs();
                if d <= half_width {
                    step
                } else {
                    (d - half_width).max(step)
                }
            })
            .fold(f64::INFINITY, f64::min);
        windows.min(self.max_speed_step_rpm)
    }
}

/// The multiplier of `floquet` nearest to `target` on the unit circle, as (re, im): the one
/// crossing at a bifurcation ([`CurvePoint::crossing_multiplier`]).
fn crossing(floquet: Option<&Floquet>, target: Complex64) -> Option<(f64, f64)> {
    floquet
        .and_then(|f| f.nearest(target))
        .map(|mu| (mu.re, mu.im))
}

/// Tracer of curves over a set of families (index i: period 2^i).
pub struct Tracer<'a, 'm> {
    pub families: &'a [Family<'m>],
    pub stability: Option<&'a StabilityModel>,
    pub settings: &'a TraceSettings,
}

impl<'a, 'm> Tracer<'a, 'm> {
    fn family_index(&self, period: usize) -> Option<usize> {
        self.families.iter().position(|f| f.period == period)
    }

    /// Floquet analysis of a solution of family `fi`.
    pub fn floquet(&self, fi: usize, speed_rpm: f64, coeffs: &[f64]) -> Option<Floquet> {
        let (model, method) = (self.stability?, self.settings.floquet?);
        let fam = &self.families[fi];
        model
            .analyse(
                Model::reference_speed_rad_s(speed_rpm),
                fam.fundamental_rad_s(speed_rpm),
                fam.elements(),
                coeffs,
                method,
            )
            .ok()
    }

    fn curve_point(
        &self,
        fi: usize,
        point: ContinuationPoint,
        kind: PointKind,
    ) -> Result<CurvePoint, SweepError> {
        let meshes = self.families[fi].states(point.parameter, &point.coeffs)?;
        Ok(CurvePoint {
            arclength: point.arclength,
            speed_rpm: point.parameter,
            kind,
            meshes,
            floquet: None,
            crossing_multiplier: None,
            point,
        })
    }

    /// Solves family `fi` at `speed_rpm` from `initial` (or its linear start) with the full
    /// Newton globalisation; None if it does not converge.
    pub fn solve(
        &self,
        fi: usize,
        speed_rpm: f64,
        initial: Option<&[f64]>,
    ) -> Result<Option<Vec<f64>>, SweepError> {
        let p = self.families[fi].problem(speed_rpm)?;
        let mut ws = Workspace::new(&p);
        let sol = hb::solve_point(&p, initial, &self.settings.newton, &mut ws)?;
        Ok(sol.status.is_converged().then_some(sol.coeffs))
    }

    /// Traces a curve of family `fi` from the solution `coeffs` at `speed_rpm`, towards
    /// increasing speed if `direction` > 0 (or along `tangent`), until a bound, a failure or
    /// (for `stop_along`, a branch-switch direction) the return to the parent curve.
    pub fn trace(
        &self,
        id: usize,
        fi: usize,
        origin: CurveOrigin,
        speed_rpm: f64,
        coeffs: Vec<f64>,
        direction: f64,
        tangent: Option<Vec<f64>>,
        stop_along: Option<Vec<f64>>,
    ) -> Result<Curve, SweepError> {
        let fam = &self.families[fi];
        let problem_at = |s: f64| fam.problem(s);
        let mut cont = Continuation::new(
            &problem_at,
            self.settings.scales,
            self.settings.continuation,
        )?;
        let start = match tangent {
            Some(t) => cont.start_along(speed_rpm, coeffs, t),
            None => cont.start(speed_rpm, coeffs, direction, None),
        }?;
        let limit = |s: f64| self.settings.step_limit(s);
        // A branch leaves its parent at a pitchfork with its odd part (the harmonics that the
        // parent does not have) growing from zero; it is back on the parent when that part
        // passes through zero again, seen as two consecutive odd parts pointing apart while
        // both are small against the largest one met (or the odd part all but vanished: the
        // trace has turned onto the parent, which is a solution of this family too).
        let odd_part = |x: &[f64]| -> Vec<f64> {
            stop_along
                .as_ref()
                .map(|phi| {
                    phi.iter()
                        .zip(x)
                        .map(|(f, v)| if *f != 0.0 { *v } else { 0.0 })
                        .collect()
                })
                .unwrap_or_default()
        };
        let mut largest = 0.0f64;
        let mut stop = |prev: &ContinuationPoint, next: &ContinuationPoint| {
            if stop_along.is_none() {
                return false;
            }
            let (a, b) = (odd_part(&prev.coeffs), odd_part(&next.coeffs));
            let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
            let (na, nb) = (norm(&a), norm(&b));
            largest = largest.max(na).max(nb);
            let dot: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            // Either through zero to the mirror image, or onto the parent itself.
            prev.arclength > 0.0
                && ((dot < 0.0 && na.min(nb) < 0.2 * largest) || nb < 1e-4 * largest)
        };
        // Each accepted point's mesh states and Floquet analysis depend on nothing the trace
        // does later: they are made as the points come, by the threads that the trace (one
        // step after another) leaves idle, and taken up below; the start and a point placed
        // on a bound, which `stop` does not see, are analysed after the trace. On one thread
        // the analyses run when the trace ends, as before.
        let analyse = |p: ContinuationPoint| -> Result<CurvePoint, SweepError> {
            let mut cp = self.curve_point(fi, p, PointKind::Regular)?;
            cp.floquet = self.floquet(fi, cp.speed_rpm, cp.coefficients());
            Ok(cp)
        };
        // The points of one trace differ in arclength.
        let key = |p: &ContinuationPoint| (p.parameter.to_bits(), p.arclength.to_bits());
        let analysed: Mutex<HashMap<(u64, u64), Result<CurvePoint, SweepError>>> =
            Mutex::new(HashMap::new());
        let trace = rayon::scope(|scope| {
            let (analyse, analysed) = (&analyse, &analysed);
            let mut pipelined = |prev: &ContinuationPoint, next: &ContinuationPoint| {
                let point = next.clone();
                scope.spawn(move |_| {
                    let k = key(&point);
                    let made = analyse(point);
                    analysed
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .insert(k, made);
                });
                stop(prev, next)
            };
            cont.trace(start, self.settings.bounds, &limit, &mut pipelined)
        })?;
        let mut analysed = analysed.into_inner().unwrap_or_else(|e| e.into_inner());
        let end = match trace.end {
            TraceEnd::Bound => CurveEnd::Bound,
            TraceEnd::Stopped => CurveEnd::Reconnected,
            TraceEnd::StepTooSmall => CurveEnd::Failed,
            TraceEnd::MaxSteps => CurveEnd::MaxSteps,
            TraceEnd::Closed => CurveEnd::Closed,
        };
        // The mesh states and the stability of the points not analysed during the trace, in
        // parallel.
        let points = trace
            .points
            .into_iter()
            .map(|p| analysed.remove(&key(&p)).ok_or(p))
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|made| made.unwrap_or_else(analyse))
            .collect::<Result<Vec<_>, SweepError>>()?;
        let mut curve = Curve {
            id,
            period: fam.period,
            origin,
            end,
            points,
        };
        self.locate_events(fi, &mut curve)?;
        Ok(curve)
    }

    /// A continuation of family `fi` with the trace's settings: the events and peaks of a
    /// curve are each located with one of their own ([`Self::locate_events`]).
    fn continuation<'f>(
        &self,
        problem_at: &'f (dyn Fn(f64) -> Result<HarmonicProblem, ModelError> + Sync),
    ) -> Result<Continuation<'f, ModelError>, SweepError> {
        Ok(Continuation::new(
            problem_at,
            self.settings.scales,
            self.settings.continuation,
        )?)
    }

    /// Locates folds, stability changes and DSLR peaks between the points of `curve` and
    /// inserts them. Each event lies between two consecutive points and each peak around one
    /// point, independently of the others: they are located in parallel, each with a
    /// continuation of its own (a continuation's caches only spare recomputation, the same
    /// point gives the same numbers), and inserted in the order of the curve.
    fn locate_events(&self, fi: usize, curve: &mut Curve) -> Result<(), SweepError> {
        let points = std::mem::take(&mut curve.points);
        let events = (1..points.len())
            .into_par_iter()
            .map(|i| self.event_between(fi, &points[i - 1], &points[i]))
            .collect::<Result<Vec<_>, _>>()?;
        let mut out: Vec<CurvePoint> = Vec::with_capacity(points.len() + 8);
        for (p, event) in points.iter().zip(std::iter::once(None).chain(events)) {
            out.extend(event);
            out.push(p.clone());
        }
        // DSLR peaks: a parabola through a local maximum and its neighbours, corrected at its
        // vertex (twice), for every mesh.
        let meshes = out.first().map_or(0, |p| p.meshes.len());
        let maxima: Vec<(usize, usize)> = (0..meshes)
            .flat_map(|j| (1..out.len().saturating_sub(1)).map(move |i| (j, i)))
            .filter(|&(j, i)| {
                let (da, db, dc) = (
                    out[i - 1].meshes[j].dslr_max,
                    out[i].meshes[j].dslr_max,
                    out[i + 1].meshes[j].dslr_max,
                );
                db >= da && db > dc
            })
            .collect();
        let peaks = maxima
            .into_par_iter()
            .map(|(j, i)| self.peak_around(fi, j, [&out[i - 1], &out[i], &out[i + 1]]))
            .collect::<Result<Vec<_>, _>>()?;
        out.extend(peaks.into_iter().flatten());
        out.sort_by(|a, b| a.arclength.total_cmp(&b.arclength));
        curve.points = out;
        Ok(())
    }

    /// The fold or stability change between the consecutive points `a` and `p` of a curve of
    /// family `fi`, located, if the tangent's speed component or the stability verdict
    /// changes between them (a fold where both do: a stability change at a fold is that
    /// fold).
    fn event_between(
        &self,
        fi: usize,
        a: &CurvePoint,
        p: &CurvePoint,
    ) -> Result<Option<CurvePoint>, SweepError> {
        let fold = a.point.parameter_rate() * p.point.parameter_rate() < 0.0;
        let flip = match (&a.floquet, &p.floquet) {
            (Some(fa), Some(fb)) => fa.stable != fb.stable,
            _ => false,
        };
        let stability_change = flip && self.stability.is_some();
        if !(fold || stability_change) {
            return Ok(None);
        }
        let fam = &self.families[fi];
        let problem_at = |s: f64| fam.problem(s);
        let mut cont = self.continuation(&problem_at)?;
        if fold {
            let located = cont.locate(&a.point, &p.point, &mut |q| q.parameter_rate(), 1e-9)?;
            let mut cp = self.curve_point(fi, located, PointKind::Fold)?;
            cp.floquet = self.floquet(fi, cp.speed_rpm, cp.coefficients());
            cp.crossing_multiplier = crossing(cp.floquet.as_ref(), Complex64::new(1.0, 0.0));
            return Ok(Some(cp));
        }
        // Zero on the circle |mu| = 1, or at the verdict's margin 1 + 1e-7 where the stable
        // side has a multiplier on the circle already: an undamped mode keeps one there (at
        // 1 +- 1e-14) at every speed, and |mu| - 1 then changes sign at random along the
        // stable side.
        let stable_largest = [&a.floquet, &p.floquet]
            .into_iter()
            .flatten()
            .filter(|f| f.stable)
            .map(|f| f.max_modulus)
            .fold(0.0, f64::max);
        let circle = if stable_largest < 1.0 {
            1.0
        } else {
            1.0 + STABILITY_MARGIN
        };
        // The kind from the multiplier that crossed, read on the unstable side.
        let unstable = if a.floquet.as_ref().is_some_and(|f| !f.stable) {
            a
        } else {
            p
        };
        let kind = unstable
            .floquet
            .as_ref()
            .map(|f| PointKind::of_crossing(f.crossing()))
            .unwrap_or(PointKind::NeimarkSacker);
        // A period doubling is placed where the harmonic balance's own period-2n problem
        // bifurcates (the odd block's determinant vanishes), so that the branch switch starts
        // exactly on the pitchfork; the two agree to the truncation of the balance (see
        // docs/continuation.md). Only where that fails (no period-2n family, or no sign
        // change of the determinant) is the change located on the multipliers.
        let refined = if kind == PointKind::PeriodDoubling {
            self.refine_doubling(&mut cont, fi, &a.point, &p.point)?
        } else {
            None
        };
        let located = match refined {
            Some(located) => located,
            None => {
                // The bracket ends are the curve points themselves, whose analyses (of the
                // same speed and coefficients) are at hand: only the trials are analysed.
                let mut test = |q: &ContinuationPoint| {
                    let end = [a, p].into_iter().find(|c| std::ptr::eq(&c.point, q));
                    let largest = match end {
                        Some(c) => c.floquet.as_ref().map(|f| f.max_modulus),
                        None => self
                            .floquet(fi, q.parameter, &q.coeffs)
                            .map(|f| f.max_modulus),
                    };
                    largest.map(|m| m - circle).unwrap_or(0.0)
                };
                cont.locate(&a.point, &p.point, &mut test, 1e-9)?
            }
        };
        let floquet = self.floquet(fi, located.parameter, &located.coeffs);
        let mut cp = self.curve_point(fi, located, kind)?;
        // The crossing multiplier: the one nearest where the unstable neighbour's largest
        // multiplier points on the circle.
        let direction = unstable
            .floquet
            .as_ref()
            .map(|f| f.critical / f.critical.norm())
            .filter(|d| d.is_finite());
        cp.crossing_multiplier = direction.and_then(|d| crossing(floquet.as_ref(), d));
        cp.floquet = floquet;
        Ok(Some(cp))
    }

    /// The DSLR peak of mesh `j` around the local maximum `around[1]` (between its neighbours
    /// `around[0]` and `around[2]`): a parabola through the three, corrected at its vertex,
    /// twice; `None` if the corrected vertex is no higher than the maximum.
    fn peak_around(
        &self,
        fi: usize,
        j: usize,
        around: [&CurvePoint; 3],
    ) -> Result<Option<CurvePoint>, SweepError> {
        let [a, b, c] = around;
        let (da, db, dc) = (
            a.meshes[j].dslr_max,
            b.meshes[j].dslr_max,
            c.meshes[j].dslr_max,
        );
        let fam = &self.families[fi];
        let problem_at = |s: f64| fam.problem(s);
        let mut cont = self.continuation(&problem_at)?;
        let mut base = b.point.clone();
        let mut tri = [(a.arclength, da), (b.arclength, db), (c.arclength, dc)];
        let mut best: Option<CurvePoint> = None;
        for _ in 0..2 {
            let [(s0, f0), (s1, f1), (s2, f2)] = tri;
            let denom = (s0 - s1) * (s0 - s2) * (s1 - s2);
            if denom == 0.0 {
                break;
            }
            let aa = (s2 * (f1 - f0) + s1 * (f0 - f2) + s0 * (f2 - f1)) / denom;
            let bb = (s2 * s2 * (f0 - f1) + s1 * s1 * (f2 - f0) + s0 * s0 * (f1 - f2)) / denom;
            if aa >= 0.0 {
                break;
            }
            let vertex = -bb / (2.0 * aa);
            if !(vertex > s0 && vertex < s2) {
                break;
            }
            let Some(q) = cont.point_at(&base, vertex - base.arclength)? else {
                break;
            };
            let cp = self.curve_point(fi, q, PointKind::Peak)?;
            let v = cp.meshes[j].dslr_max;
            let s = cp.arclength;
            // Keep the three best points around the vertex.
            let mut pts = vec![tri[0], tri[1], tri[2], (s, v)];
            pts.sort_by(|x, y| x.0.total_cmp(&y.0));
            let top = (0..4)
                .max_by(|&x, &y| pts[x].1.total_cmp(&pts[y].1))
                .unwrap_or(1)
                .clamp(1, 2);
            tri = [pts[top - 1], pts[top], pts[top + 1]];
            if best.as_ref().is_none_or(|bp| v > bp.meshes[j].dslr_max) {
                base = cp.point.clone();
                best = Some(cp);
            }
        }
        Ok(best.filter(|cp| cp.meshes[j].dslr_max > db).map(|mut cp| {
            cp.floquet = self.floquet(fi, cp.speed_rpm, cp.coefficients());
            cp
        }))
    }

    /// The curves branching off `curve` at its period doublings (period 2n), each traced to
    /// its return or a bound. A period doubling at which an earlier branch came back is not
    /// switched again.
    pub fn branch_at_doublings(
        &self,
        curve: &Curve,
        next_id: &mut usize,
    ) -> Result<Vec<Curve>, SweepError> {
        let Some(child_fi) = self.family_index(2 * curve.period) else {
            return Ok(Vec::new());
        };
        let Some(parent_fi) = self.family_index(curve.period) else {
            return Ok(Vec::new());
        };
        let mut children: Vec<Curve> = Vec::new();
        for p in curve
            .points
            .iter()
            .filter(|p| p.kind == PointKind::PeriodDoubling)
        {
            let tol = 1e-3 * self.settings.scales.parameter;
            let reached = children.iter().any(|c| {
                c.end == CurveEnd::Reconnected
                    && c.points
                        .last()
                        .is_some_and(|q| (q.speed_rpm - p.speed_rpm).abs() <= tol)
            });
            if reached {
                continue;
            }
            let Some((x2, phi)) = self.doubling_direction(parent_fi, child_fi, p)? else {
                continue;
            };
            let xs = self.settings.scales.coefficient;
            let mut tangent: Vec<f64> = phi.iter().map(|v| v / xs).collect();
            tangent.push(0.0);
            let len = tangent.iter().map(|v| v * v).sum::<f64>().sqrt();
            tangent.iter_mut().for_each(|v| *v /= len);
            let id = *next_id;
            *next_id += 1;
            let child = self.trace(
                id,
                child_fi,
                CurveOrigin::PeriodDoubling {
                    parent: curve.id,
                    speed_rpm: p.speed_rpm,
                },
                p.speed_rpm,
                x2,
                1.0,
                Some(tangent),
                Some(phi),
            )?;
            children.push(child);
        }
        Ok(children)
    }

    /// The period-n solution `coeffs` of family `parent_fi` at `speed_rpm` embedded in the
    /// layout of family `child_fi` (harmonic k -> 2k), and the odd-harmonic block of the
    /// child's Jacobian there with the indices of its rows (row-major, square).
    fn odd_block(
        &self,
        parent_fi: usize,
        child_fi: usize,
        speed_rpm: f64,
        coeffs: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>, Vec<usize>), SweepError> {
        let parent = &self.families[parent_fi];
        let child = &self.families[child_fi];
        let (h1, h2) = (parent.harmonics(), child.harmonics());
        let (n1, n2) = (2 * h1 + 1, 2 * h2 + 1);
        // Every condensed coordinate: the meshes, then any bearing clearances.
        let m = coeffs.len() / n1;
        let mut x2 = vec![0.0; m * n2];
        for j in 0..m {
            let src = &coeffs[j * n1..(j + 1) * n1];
            x2[j * n2] = src[0];
            for k in 1..=h1.min(h2 / 2) {
                x2[j * n2 + 4 * k - 1] = src[2 * k - 1];
                x2[j * n2 + 4 * k] = src[2 * k];
            }
        }
        let problem = child.problem(speed_rpm)?;
        let mut ws = Workspace::new(&problem);
        let nt = m * n2;
        let mut r = vec![0.0; nt];
        let mut jac = vec![0.0; nt * nt];
        problem.residual(&x2, &mut r, Some(&mut jac), &mut ws)?;
        let odd: Vec<usize> = (0..m)
            .flat_map(|j| {
                (1..=h2)
                    .filter(|k| k % 2 == 1)
                    .flat_map(move |k| [j * n2 + 2 * k - 1, j * n2 + 2 * k])
            })
            .collect();
        let no = odd.len();
        let mut a = vec![0.0; no * no];
        for (ri, &r_idx) in odd.iter().enumerate() {
            for (ci, &c_idx) in odd.iter().enumerate() {
                a[ri * no + ci] = jac[r_idx * nt + c_idx];
            }
        }
        Ok((x2, a, odd))
    }

    /// sign(det) |det|^(1/n) of the odd block at a period-n solution: zero where the
    /// period-2n harmonic balance bifurcates from it (continuous, unlike the pivots).
    fn odd_determinant(
        &self,
        parent_fi: usize,
        child_fi: usize,
        speed_rpm: f64,
        coeffs: &[f64],
    ) -> Option<f64> {
        let (_, a, odd) = self
            .odd_block(parent_fi, child_fi, speed_rpm, coeffs)
            .ok()?;
        let no = odd.len();
        if no == 0 {
            return None;
        }
        let mut lu = DenseLu::new(no);
        lu.matrix_mut().copy_from_slice(&a);
        let (sign, ln_abs) = lu.sign_and_ln_abs_determinant()?;
        Some(sign * (ln_abs / no as f64).exp())
    }

    /// The point between `a` and `b` where the odd block of the period-2n problem is
    /// singular, if its determinant changes sign there.
    fn refine_doubling(
        &self,
        cont: &mut Continuation<'_, ModelError>,
        fi: usize,
        a: &ContinuationPoint,
        b: &ContinuationPoint,
    ) -> Result<Option<ContinuationPoint>, SweepError> {
        let period = self.families[fi].period;
        let Some(child_fi) = self.family_index(2 * period) else {
            return Ok(None);
        };
        let mut test = |q: &ContinuationPoint| {
            self.odd_determinant(fi, child_fi, q.parameter, &q.coeffs)
                .unwrap_or(f64::NAN)
        };
        let (fa, fb) = (test(a), test(b));
        if !(fa * fb < 0.0) {
            return Ok(None);
        }
        cont.locate(a, b, &mut test, 1e-12)
            .map(Some)
            .map_err(SweepError::from)
    }

    /// The period-n solution at a period doubling embedded in the period-2n layout, and the
    /// null vector of the odd-harmonic block of the period-2n Jacobian there (inverse
    /// iteration, with a shift of 1e-10 of the diagonal against an exact singularity).
    fn doubling_direction(
        &self,
        parent_fi: usize,
        child_fi: usize,
        p: &CurvePoint,
    ) -> Result<Option<(Vec<f64>, Vec<f64>)>, SweepError> {
        let (x2, mut a, odd) =
            self.odd_block(parent_fi, child_fi, p.speed_rpm, p.coefficients())?;
        let no = odd.len();
        let scale = (0..no)
            .map(|i| a[i * no + i].abs())
            .fold(0.0, f64::max)
            .max(1e-300);
        for i in 0..no {
            a[i * no + i] += 1e-10 * scale;
        }
        let mut lu = DenseLu::new(no);
        lu.matrix_mut().copy_from_slice(&a);
        if !lu.factor() {
            return Ok(None);
        }
        let mut v: Vec<f64> = (0..no).map(|i| 1.0 + 0.1 * (i as f64).sin()).collect();
        for _ in 0..4 {
            lu.solve(&mut v);
            let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(len.is_finite() && len > 0.0) {
                return Ok(None);
            }
            v.iter_mut().for_each(|x| *x /= len);
        }
        let mut phi = vec![0.0; x2.len()];
        for (i, &idx) in odd.iter().enumerate() {
            phi[idx] = v[i];
        }
        Ok(Some((x2, phi)))
    }
}
