//! The sweep by arclength continuation (docs/continuation.md):
//!
//! 1. the period-1 curve is traced from the lowest speed to the highest through its folds
//!    (restarted from the linear solution past a point where the trace fails); a solution
//!    found from the linear start at the highest speed that lies on no traced curve starts
//!    another curve, traced downwards;
//! 2. every point gets its Floquet multipliers; folds, stability changes and DSLR peaks are
//!    located between points; at each period doubling the period-2n curve is traced (up to
//!    `max_period`);
//! 3. the run-up and the run-down walk the curves (walk.rs), jumping where the followed
//!    solution ends or loses stability to what a time integration from there reaches;
//! 4. at every grid speed the followed solution is solved exactly (Newton from the
//!    interpolated curve), with its values and its own Floquet verdict, in parallel.

use rayon::prelude::*;
use std::collections::HashMap;

use super::curves::{bifurcations, Curve, CurveOrigin, Family, TraceSettings, Tracer};
use super::walk::{landing_options, GridMotion, WalkStart, Walker};
use super::{
    observed_dofs, point_stability, Branch, BranchOut, BranchRecords, DirectedJump, Direction,
    PointFailure, PointOutcome, PointSink, PointStart, SpeedResult, StabilitySummary,
    StreamedSweep, SweepError, SweepOptions, SweepResult,
};
use crate::case::{Continuation as Settings, StabilityMethod};
use crate::hb::continuation::{ContinuationOptions, Scales};
use crate::hb::{NewtonOptions, PointSolver};
use crate::model::Model;
use crate::reduced::{ReducedModel, ReductionOptions};
use crate::stability::{FloquetMethod, StabilityModel};

/// Relative coefficient distance under which a solution at the top speed lies on a curve
/// already traced.
const SAME_SOLUTION: f64 = 1e-4;

/// The Newton options of the point solves (the sweep's solver, or its defaults).
fn newton_options(solver: &PointSolver) -> NewtonOptions {
    match solver {
        PointSolver::Newton(o) => *o,
        PointSolver::DescribingFunction(d) => NewtonOptions {
            relative_tolerance: d.rms_tolerance.min(1e-8),
            ..NewtonOptions::default()
        },
    }
}

/// The stability model of `model` for a sweep up to `top_rpm` (None if switched off).
pub(super) fn stability_model(
    model: &Model,
    family: &Family<'_>,
    settings: &Settings,
    top_rpm: f64,
) -> Result<Option<(StabilityModel, FloquetMethod)>, SweepError> {
    let Some(method) = floquet_method(settings, family.harmonics()) else {
        return Ok(None);
    };
    Ok(Some((
        reduced_stability_model(model, settings, top_rpm)?,
        method,
    )))
}

/// How the multipliers are computed for a family of `harmonics` harmonics (None: stability
/// switched off).
fn floquet_method(settings: &Settings, harmonics: usize) -> Option<FloquetMethod> {
    match settings.stability {
        StabilityMethod::None => None,
        StabilityMethod::Monodromy => Some(FloquetMethod::Monodromy),
        StabilityMethod::Hill => Some(FloquetMethod::Hill(if settings.hill_harmonics > 0 {
            settings.hill_harmonics
        } else {
            2 * harmonics
        })),
    }
}

/// The Floquet analysis's model of `model` (its reduced model) for a sweep up to `top_rpm`.
fn reduced_stability_model(
    model: &Model,
    settings: &Settings,
    top_rpm: f64,
) -> Result<StabilityModel, SweepError> {
    let reduced = ReducedModel::new(
        model,
        &ReductionOptions::for_speeds(
            model,
            top_rpm,
            settings.mode_cutoff_factor,
            settings.participation_factor,
        ),
    )?;
    Ok(StabilityModel::new(reduced)?)
}

/// Windows of the narrow linear resonances the mesh excites: (centre, step, half width) in
/// rpm, for every kept mode i and harmonic k of the fundamental whose resonance speed lies in
/// the range, is narrower (half-power width 2 zeta_i n_ik) than five times the largest speed
/// step, and at which the linear mesh response of harmonic k is at least 1 % of the static
/// deflection.
fn resonance_windows(
    family: &Family<'_>,
    reduced: &ReducedModel,
    bounds: (f64, f64),
    max_speed_step: f64,
    deflection_m: f64,
) -> Vec<(f64, f64, f64)> {
    let per_rpm = family.fundamental_rad_s(1.0);
    let candidates: Vec<(usize, f64, f64)> = reduced
        .kept
        .iter()
        .flat_map(|mode| {
            (1..=family.harmonics()).filter_map(move |k| {
                let centre = mode.frequency_rad_s / (k as f64 * per_rpm);
                let width = 2.0 * mode.damping_ratio.max(1e-6) * centre;
                let inside = centre >= bounds.0 && centre <= bounds.1;
                (inside && width <= 5.0 * max_speed_step).then_some((k, centre, width))
            })
        })
        .collect();
    let window = |&(k, centre, width): &(usize, f64, f64)| {
        let problem = family.cond.problem_at(centre).ok()?;
        let response = problem.linear_response[k]
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        (response >= 0.01 * deflection_m).then_some((centre, 0.25 * width, 3.0 * width))
    };
    // Each candidate's condensation is independent of the others': in parallel (the caller
    // has condensed a speed already, so the pole-residue forms they share are built).
    let windows: Vec<_> = candidates.par_iter().map(window).collect();
    windows.into_iter().flatten().collect()
}

/// The curves of the traced sweep over the grid's range: the period-1 curves from the lowest
/// speed up (a new one from the next grid speed where one ends inside the range, and one from
/// the highest speed down if its solution there is on none of them), then the period-doubled
/// curves branching off them.
fn trace_curves(
    tracer: &Tracer<'_, '_>,
    grid: &[f64],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Curve>, SweepError> {
    let (lo, hi) = (grid[0], grid[grid.len() - 1]);
    let range = (hi - lo).max(1e-6 * hi);
    // 1. Period-1 curves over the range.
    let mut curves: Vec<Curve> = Vec::new();
    let mut from = lo;
    while from <= hi {
        let Some(x) = tracer.solve(0, from, None)? else {
            // No solution from the linear start here: try the next grid speed.
            match grid.iter().find(|&&s| s > from) {
                Some(&s) => {
                    from = s;
                    continue;
                }
                None => break,
            }
        };
        let id = curves.len();
        let curve = tracer.trace(
            id,
            0,
            CurveOrigin::Linear { speed_rpm: from },
            from,
            x,
            1.0,
            None,
            None,
        )?;
        let last = curve
            .points
            .iter()
            .map(|p| p.speed_rpm)
            .fold(f64::NEG_INFINITY, f64::max);
        curves.push(curve);
        progress();
        if last >= hi - 1e-9 * range {
            break;
        }
        match grid.iter().find(|&&s| s > last) {
            Some(&s) => from = s,
            None => break,
        }
    }
    if let Some(x) = tracer.solve(0, hi, None)? {
        let on_curve = curves.iter().filter(|c| c.period == 1).any(|c| {
            c.points.iter().any(|p| {
                (p.speed_rpm - hi).abs() <= 1e-9 * range && {
                    let d: f64 = p
                        .coefficients()
                        .iter()
                        .zip(&x)
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    let n: f64 = x.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
                    d / n <= SAME_SOLUTION
                }
            })
        });
        if !on_curve {
            let id = curves.len();
            curves.push(tracer.trace(
                id,
                0,
                CurveOrigin::Linear { speed_rpm: hi },
                hi,
                x,
                -1.0,
                None,
                None,
            )?);
        }
    }
    // 2. Period-doubled curves.
    let mut next_id = curves.len();
    let mut k = 0;
    while k < curves.len() {
        let children = tracer.branch_at_doublings(&curves[k], &mut next_id)?;
        curves.extend(children);
        k += 1;
    }
    for (i, c) in curves.iter_mut().enumerate() {
        c.id = i;
    }
    progress();
    Ok(curves)
}

/// Run the traced sweep. With a `sink`, every grid point goes to it as it is made and the
/// result keeps the records (`branches` empty); without, the result holds every point.
pub(super) fn run(
    model: &Model,
    opts: &SweepOptions,
    settings: &Settings,
    progress: &(dyn Fn() + Sync),
    sink: Option<&dyn PointSink>,
) -> Result<StreamedSweep, SweepError> {
    let grid = &opts.speeds_rpm;
    let (lo, hi) = (grid[0], grid[grid.len() - 1]);
    let observed = observed_dofs(model);
    // The stability model (the reduced model's modes, serial) does not depend on the
    // families' condensations, nor they on it: it is made beside them and beside the first
    // grid speed's condensation (which builds the pole-residue forms, in parallel over the
    // harmonics). On one thread it is the same work in another order (the forms do not
    // depend on the speed that first asks for them).
    let chunk_speeds = &grid[..grid.len().min(super::GRID_CHUNK)];
    let wants_stability = settings.stability != StabilityMethod::None;
    let (made, stability_of_model) = rayon::join(
        || -> Result<_, SweepError> {
            let mut families = Vec::new();
            let mut period = 1;
            while period <= settings.max_period {
                families.push(Family::new(
                    model,
                    observed.clone(),
                    opts.time_samples,
                    period,
                )?);
                period *= 2;
            }
            let first_point = families[0].cond.at(chunk_speeds[0]);
            Ok((families, first_point))
        },
        || {
            wants_stability
                .then(|| reduced_stability_model(model, settings, hi))
                .transpose()
        },
    );
    let (families, first_point) = made?;
    let stability = match (
        stability_of_model?,
        floquet_method(settings, families[0].harmonics()),
    ) {
        (Some(sm), Some(method)) => Some((sm, method)),
        _ => None,
    };
    if let Some(sink) = sink {
        sink.begin(families[0].harmonics(), super::PointOrder::Ascending)?;
    }
    let deflection = model
        .meshes
        .iter()
        .map(|m| (m.static_load_n / m.stiffness_n_per_m).abs())
        .fold(0.0, f64::max)
        .max(1e-12);
    let range = (hi - lo).max(1e-6 * hi);
    let max_speed_step = settings.max_speed_step * range;
    let windows = match (&stability, settings.resolve_narrow_resonances) {
        (Some((sm, _)), true) => resonance_windows(
            &families[0],
            sm.reduced(),
            (lo, hi),
            max_speed_step,
            deflection,
        ),
        _ => Vec::new(),
    };
    let newton = newton_options(&opts.solver);
    let trace_settings = TraceSettings {
        continuation: ContinuationOptions {
            initial_step: settings.initial_step,
            min_step: settings.min_step,
            max_step: settings.max_step,
            max_turn_rad: settings.max_turn_deg.to_radians(),
            predictor_error: settings.predictor_error,
            tolerance: newton.relative_tolerance,
            ..ContinuationOptions::default()
        },
        scales: Scales {
            coefficient: deflection,
            parameter: range,
        },
        bounds: (lo, hi),
        max_period: settings.max_period,
        floquet: stability.as_ref().map(|s| s.1),
        windows,
        max_speed_step_rpm: max_speed_step,
        newton,
    };
    let tracer = Tracer {
        families: &families,
        stability: stability.as_ref().map(|s| &s.0),
        settings: &trace_settings,
    };

    // The condensation at the grid speeds of the first chunk, from which the grid's solutions
    // start (with the recovery of every observed dof), does not depend on the curves: it is
    // made while they are traced, by the threads the tracing leaves idle (a curve is traced
    // point after point). The first speed was condensed beside the stability model, so that
    // the pole-residue forms (built once, on first use) are built once. On one thread it is
    // the same work in another order.
    let (curves, rest_points) = rayon::join(
        || trace_curves(&tracer, grid, progress),
        || {
            chunk_speeds[1..]
                .par_iter()
                .map(|&s| families[0].cond.at(s))
                .collect::<Vec<_>>()
        },
    );
    let mut curves = curves?;
    let condensed_chunk: Vec<_> = std::iter::once(first_point).chain(rest_points).collect();

    // 3. The physical sweeps (nothing to walk on if no solution converged anywhere: every
    // point is then reported as not converged).
    if curves.is_empty() {
        let wanted = if sink.is_some() {
            super::time_history_indices(opts)
        } else {
            Vec::new()
        };
        let mut made = Vec::new();
        for &d in &opts.directions {
            let mut out = BranchOut::new(d, sink, grid.len(), &wanted).ascending();
            for &s in grid {
                out.push(SpeedResult::failed(
                    model,
                    s,
                    PointStart::Failed,
                    PointFailure::NoCurve,
                ))?;
            }
            made.push(out.finish());
        }
        return finish(
            model,
            &families,
            opts,
            sink,
            made,
            curves,
            Vec::new(),
            &stability,
        );
    }
    // The landings integrate the reduced model of the stability analysis where there is one:
    // on a finite-element model with stiff bearings the full model's explicit step is set by
    // bearing modes far above anything the meshes excite (hundreds of steps per mesh period).
    let mut sim = landing_options(families[0].harmonics(), settings.max_period);
    sim.reduced = stability
        .as_ref()
        .map(|(sm, _)| std::sync::Arc::new(sm.reduced().clone()));
    let walker = Walker {
        model,
        tracer: &tracer,
        grid,
        // Inside a region without periodic motion each speed starts on the attractor of the
        // one before: a shorter transient settles a periodic response that reappears.
        sim_step: crate::sim::analysis::SimOptions {
            max_transient_periods: 120,
            ..sim.clone()
        },
        sim,
        max_period: settings.max_period,
        always_integrate: settings.landing == crate::case::Landing::TimeIntegration,
    };
    let mut walks: Vec<(Direction, super::walk::Walk)> = Vec::new();
    let wants = |d: Direction| opts.directions.contains(&d);
    if wants(Direction::Up) || wants(Direction::Down) {
        // The run-up starts on the first curve if it starts at the lowest speed, else from
        // rest (the first speeds had no solution from the linear start).
        let up_start = if (curves[0].points[0].speed_rpm - lo).abs() <= 1e-9 * range {
            WalkStart::OnCurve(0, 0, 1)
        } else {
            WalkStart::State(crate::sim::model::GearedSystem::static_state(model)?)
        };
        let up = walker.walk(&mut curves, 1.0, up_start)?;
        // The run-down starts on the solution the run-up has at the top speed: the end of the
        // top grid speed's segment that lies at or above it.
        let top_segment = match up.grid.last() {
            Some(GridMotion::OnCurve { curve, segment }) => Some((*curve, *segment)),
            _ => None,
        };
        let down_start = match (top_segment, &up.end_state) {
            (Some((c, k)), _) => {
                let curve = &curves[c];
                let i = if curve.points[k].speed_rpm >= curve.points[k + 1].speed_rpm {
                    k
                } else {
                    k + 1
                };
                let d = if i == k { 1 } else { -1 };
                WalkStart::OnCurve(c, i, d)
            }
            // The run-up ended without periodic motion: the run-down goes on from its state.
            (None, Some(y)) => WalkStart::State(y.clone()),
            (None, None) => WalkStart::State(crate::sim::model::GearedSystem::static_state(model)?),
        };
        if wants(Direction::Down) {
            let start = down_start;
            let down = walker.walk(&mut curves, -1.0, start)?;
            if wants(Direction::Up) {
                walks.push((Direction::Up, up));
            }
            walks.push((Direction::Down, down));
        } else {
            walks.push((Direction::Up, up));
        }
    }
    progress();

    // 4. Grid solutions, made a chunk of grid speeds at a time in ascending speed for every
    // walk at once and handed to `sink` as they are made when there is one (a long sweep then
    // holds one chunk of results): a solution two walks share (the same curve segment at the
    // same speed) is made once, in parallel with the chunk's others.
    let wanted = if sink.is_some() {
        super::time_history_indices(opts)
    } else {
        Vec::new()
    };
    let mut outs: Vec<BranchOut<'_>> = walks
        .iter()
        .map(|(d, _)| BranchOut::new(*d, sink, grid.len(), &wanted).ascending())
        .collect();
    let on_curve = |w: &super::walk::Walk, g: usize| match w.grid[g] {
        GridMotion::OnCurve { curve, segment } => Some((curve, segment, g)),
        _ => None,
    };
    let speeds: Vec<usize> = (0..grid.len()).collect();
    for chunk in speeds.chunks(super::GRID_CHUNK) {
        let mut tasks: Vec<(usize, usize, usize)> = walks
            .iter()
            .flat_map(|(_, w)| chunk.iter().filter_map(|&g| on_curve(w, g)))
            .collect();
        tasks.sort_unstable();
        tasks.dedup();
        let mut solved: HashMap<(usize, usize, usize), SpeedResult> = tasks
            .par_iter()
            .map(|&(c, k, g)| {
                let r = (|| {
                    let curve = &curves[c];
                    let fi = families
                        .iter()
                        .position(|f| f.period == curve.period)
                        .ok_or(SweepError::UnknownPeriod {
                            curve: curve.id,
                            period: curve.period,
                        })?;
                    let speed = grid[g];
                    // Condensed while the curves were traced (period 1, first chunk), or now.
                    let condensed;
                    let point = match condensed_chunk.get(g).filter(|_| fi == 0) {
                        Some(Ok(point)) => point,
                        _ => {
                            condensed = families[fi].cond.at(speed)?;
                            &condensed
                        }
                    };
                    // `at` gives `problem_at`'s problem bit for bit: one condensation.
                    let sol = walker.solve_on_segment_in(&point.problem, curve, k, speed)?;
                    let iterations = sol.status.iterations();
                    SpeedResult::solved(
                        model,
                        point,
                        PointStart::Curve(c),
                        sol,
                        iterations,
                        opts.output_samples,
                        |x| {
                            (
                                point_stability(&tracer, fi, speed, x),
                                curve.period,
                                Some(c),
                            )
                        },
                    )
                })();
                progress();
                r.map(|r| ((c, k, g), r))
            })
            .collect::<Result<_, SweepError>>()?;
        // How many walks of the chunk still need each solution: the last one takes it.
        let mut uses: HashMap<(usize, usize, usize), usize> = HashMap::new();
        for (_, w) in &walks {
            for &g in chunk {
                if let Some(key) = on_curve(w, g) {
                    *uses.entry(key).or_default() += 1;
                }
            }
        }
        let branch_points: Vec<Vec<SpeedResult>> = walks
            .iter()
            .map(|(_, w)| {
                chunk
                    .iter()
                    .map(|&g| match on_curve(w, g) {
                        Some(key) => {
                            let left = uses.get_mut(&key).map(|n| {
                                *n -= 1;
                                *n
                            });
                            let taken = match left {
                                Some(0) => solved.remove(&key),
                                _ => solved.get(&key).cloned(),
                            };
                            // Not `None`: every grid speed on a curve is a task above.
                            taken.unwrap_or_else(|| {
                                unsolved_grid_point(model, grid[g], &GridMotion::Failed)
                            })
                        }
                        None => unsolved_grid_point(model, grid[g], &w.grid[g]),
                    })
                    .collect()
            })
            .collect();
        // Each branch's points go to the sink (the writers' rows) on a thread of their own:
        // a sink keeps each branch apart (see `PointSink::point`).
        outs.par_iter_mut()
            .zip(branch_points)
            .try_for_each(|(out, points)| points.into_iter().try_for_each(|p| out.push(p)))?;
    }
    let mut made = Vec::new();
    for ((_, w), out) in walks.iter().zip(outs) {
        let peak_dslr: Vec<(f64, f64)> = (0..model.meshes.len())
            .map(|j| {
                w.visited
                    .iter()
                    .filter_map(|&(c, k)| curves[c].points.get(k))
                    .filter(|p| !p.is_unstable())
                    .map(|p| (p.speed_rpm, p.meshes[j].dslr_max))
                    .fold(
                        (f64::NAN, f64::NEG_INFINITY),
                        |a, x| if x.1 > a.1 { x } else { a },
                    )
            })
            .filter(|p| p.1.is_finite())
            .collect();
        let (mut branch, mut records, held) = out.finish();
        branch.peak_dslr = peak_dslr.clone();
        records.peak_dslr = peak_dslr;
        made.push((branch, records, held));
    }
    let mut jumps = Vec::new();
    for (d, w) in &walks {
        jumps.extend(w.jumps.iter().map(|j| DirectedJump {
            direction: *d,
            jump: j.clone(),
        }));
    }
    if wants(Direction::Independent) {
        let mut out = BranchOut::new(Direction::Independent, sink, grid.len(), &wanted);
        super::independent_points(model, &families[0], opts, &tracer, progress, &mut out)?;
        made.push(out.finish());
    }
    let order = |d: Direction| {
        opts.directions
            .iter()
            .position(|&x| x == d)
            .unwrap_or(usize::MAX)
    };
    made.sort_by_key(|(b, _, _)| order(b.direction));
    finish(
        model, &families, opts, sink, made, curves, jumps, &stability,
    )
}

/// The point of a grid speed that no curve covers.
fn unsolved_grid_point(model: &Model, speed_rpm: f64, motion: &GridMotion) -> SpeedResult {
    match motion {
        GridMotion::NotPeriodic(td) => SpeedResult::unsolved(
            model,
            speed_rpm,
            PointStart::TimeIntegration,
            PointOutcome::NotPeriodic {
                time_domain: td.clone(),
            },
        ),
        // A point on a curve without its solution stands for a failure.
        GridMotion::Failed | GridMotion::OnCurve { .. } => SpeedResult::failed(
            model,
            speed_rpm,
            PointStart::Failed,
            PointFailure::NoSteadyState,
        ),
    }
}

/// The streamed sweep from its made branches (in the order of the case's directions): the
/// time histories from the points held for them, the branches kept whole without a sink.
#[allow(clippy::too_many_arguments)]
fn finish(
    model: &Model,
    families: &[Family<'_>],
    opts: &SweepOptions,
    sink: Option<&dyn PointSink>,
    made: Vec<super::MadeBranch>,
    curves: Vec<Curve>,
    jumps: Vec<DirectedJump>,
    stability: &Option<(StabilityModel, FloquetMethod)>,
) -> Result<StreamedSweep, SweepError> {
    let histories = super::made_histories(model, families, opts, sink.is_some(), &made)?;
    let (branches, records): (Vec<Branch>, Vec<BranchRecords>) =
        made.into_iter().map(|(b, r, _)| (b, r)).unzip();
    let (branches, records) = match sink {
        Some(_) => (Vec::new(), records),
        None => (branches, Vec::new()),
    };
    Ok(StreamedSweep {
        result: assemble(
            model, families, branches, histories, curves, jumps, stability,
        ),
        branches: records,
    })
}

/// The sweep's result from its parts.
fn assemble(
    model: &Model,
    families: &[Family<'_>],
    branches: Vec<Branch>,
    time_histories: Vec<super::TimeHistory>,
    curves: Vec<Curve>,
    jumps: Vec<DirectedJump>,
    stability: &Option<(StabilityModel, FloquetMethod)>,
) -> SweepResult {
    SweepResult {
        title: model.title.clone(),
        mesh_names: model.meshes.iter().map(|m| m.name.clone()).collect(),
        bearing_names: model.bearings.iter().map(|b| b.name.clone()).collect(),
        probes: model.probes.clone(),
        harmonics: families[0].harmonics(),
        fundamental_per_driver_rev: families[0].cond.fundamental().value(),
        branches,
        time_histories,
        bifurcations: bifurcations(&curves),
        curves,
        jumps,
        stability_model: stability
            .as_ref()
            .map(|(sm, m)| StabilitySummary::of(sm, *m)),
    }
}
