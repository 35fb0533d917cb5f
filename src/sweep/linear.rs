//! The sweep of a model without non-linear elements: a plain rotor (no gear meshes). Its
//! harmonic balance is linear, so each speed is one direct solve per harmonic k of the
//! fundamental (the shaft speed, 1x),
//!     (K + i H + i k w0 (C + Omega G) - (k w0)^2 M) X_k = F_k,
//! through the same condensation (`condense.rs`, with no coordinate to condense onto) and the
//! same recovery of bearing forces and probe displacements as a geared sweep. The response is
//! unique, so there is one branch, `independent`, whatever the case's sweep direction; no
//! Floquet verdict is made (a linear rotor's stability is that of its damped modes,
//! `gearsim modes`, Campbell diagram).

use rayon::prelude::*;

use super::{
    checked_values, observed_dofs, output_sample_count, structure_values, BranchOut, Direction,
    PointOrder, PointOutcome, PointSink, PointStart, PointValues, SpeedResult, StreamedSweep,
    SweepError, SweepOptions, SweepResult, GRID_CHUNK,
};
use crate::condense::Condensation;
use crate::model::Model;

/// Every grid speed solved directly, in parallel a chunk of speeds at a time. With a `sink`,
/// every point goes to it as its chunk is done and the result keeps the records (`branches`
/// empty); without, the result holds every point.
pub(super) fn run(
    model: &Model,
    opts: &SweepOptions,
    progress: &(dyn Fn() + Sync),
    sink: Option<&dyn PointSink>,
) -> Result<StreamedSweep, SweepError> {
    let cond = Condensation::new(model, observed_dofs(model), opts.time_samples)?;
    if let Some(sink) = sink {
        sink.begin(cond.harmonics(), PointOrder::Ascending)?;
    }
    let mut out = BranchOut::new(Direction::Independent, sink, opts.speeds_rpm.len(), &[]);
    for speeds in opts.speeds_rpm.chunks(GRID_CHUNK) {
        let points = speeds
            .par_iter()
            .map(|&speed| -> Result<SpeedResult, SweepError> {
                let recovery = cond.recovery_at(speed)?;
                let samples = output_sample_count(cond.harmonics(), opts.output_samples);
                let w0 = cond.fundamental_rad_s(speed);
                let (bearings, probes) = structure_values(model, &recovery, &[], w0, samples);
                let values = checked_values(
                    PointValues {
                        meshes: Vec::new(),
                        bearings,
                        probes,
                    },
                    speed,
                )?;
                let outcome = PointOutcome::Periodic {
                    values,
                    stability: None,
                    period: 1,
                    curve: None,
                };
                let mut r = SpeedResult::unsolved(model, speed, PointStart::Linear, outcome);
                // One direct solve: exact to round-off, no iteration.
                r.relative_residual = 0.0;
                progress();
                Ok(r)
            })
            .collect::<Result<Vec<_>, _>>()?;
        for r in points {
            out.push(r)?;
        }
    }
    let (branch, records, _) = out.finish();
    let (branches, records) = match sink {
        Some(_) => (Vec::new(), vec![records]),
        None => (vec![branch], Vec::new()),
    };
    Ok(StreamedSweep {
        result: SweepResult {
            title: model.title.clone(),
            mesh_names: Vec::new(),
            bearing_names: model.bearings.iter().map(|b| b.name.clone()).collect(),
            probes: model.probes.clone(),
            harmonics: cond.harmonics(),
            fundamental_per_driver_rev: cond.fundamental().value(),
            branches,
            time_histories: Vec::new(),
            curves: Vec::new(),
            bifurcations: Vec::new(),
            jumps: Vec::new(),
            stability_model: None,
        },
        branches: records,
    })
}
