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
    checked_values, observed_dofs, output_sample_count, structure_values, Branch, Direction,
    PointOutcome, PointStart, PointValues, SpeedResult, SweepError, SweepOptions, SweepResult,
};
use crate::condense::Condensation;
use crate::model::Model;

/// Every grid speed solved directly, in parallel.
pub(super) fn run(
    model: &Model,
    opts: &SweepOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<SweepResult, SweepError> {
    let cond = Condensation::new(model, observed_dofs(model), opts.time_samples)?;
    let points = opts
        .speeds_rpm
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
    Ok(SweepResult {
        title: model.title.clone(),
        mesh_names: Vec::new(),
        bearing_names: model.bearings.iter().map(|b| b.name.clone()).collect(),
        probes: model.probes.clone(),
        harmonics: cond.harmonics(),
        fundamental_per_driver_rev: cond.fundamental().value(),
        branches: vec![Branch {
            direction: Direction::Independent,
            points,
            peak_dslr: Vec::new(),
        }],
        time_histories: Vec::new(),
        curves: Vec::new(),
        bifurcations: Vec::new(),
        jumps: Vec::new(),
        stability_model: None,
    })
}
