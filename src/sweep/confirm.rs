//! Confirmation of a sweep's verdicts by time integration (`gearsim sweep --confirm`): at
//! every speed where the sweep reports anything but a stable period-1 solution (a period-n
//! solution, an unstable one, or no stable periodic motion), the model is integrated at that
//! speed, from the sweep's harmonic-balance state perturbed by 1 % where there is one (from
//! rest otherwise), until it settles; its periodicity and DSLR are set beside the sweep's.
//! They agree when the periods match and the DSLR maxima of every mesh differ by less than
//! 1 % (the integration uses the per-mode equivalent viscous form of any loss factor), or
//! when both find no periodic motion; an unstable solution is confirmed when the integration
//! leaves it (another period, or the DSLR maximum of some mesh 1 % or more away).

use rayon::prelude::*;
use serde::Serialize;

use super::{Direction, PointStatus, SweepError, SweepResult};
use crate::model::Model;
use crate::sim::analysis::{steady_response, SimOptions, Start};
use crate::sim::model::{initial_state_from_hb_period, GearedSystem, Hysteresis};

/// One confirmed speed point.
#[derive(Debug, Clone, Serialize)]
pub struct Confirmation {
    /// Driver speed (rpm).
    pub speed_rpm: f64,
    /// The sweep direction the point belongs to.
    pub direction: Direction,
    /// The sweep's status and period.
    pub status: PointStatus,
    pub period: Option<usize>,
    /// Per mesh (case order), the sweep's DSLR max (harmonic balance, or its own
    /// integration; NaN where the point has neither).
    pub sweep_dslr_max: Vec<f64>,
    /// What the integration found: `period_<n>` or `not_periodic`, and per mesh its DSLR max.
    pub periodicity: String,
    pub dslr_max: Vec<f64>,
    /// The verdicts agree (see the module doc).
    pub agree: bool,
}

/// Relative differences of the integration's DSLR max from the sweep's, per mesh.
fn relative_differences<'a>(
    sweep: &'a [f64],
    integrated: &'a [f64],
) -> impl Iterator<Item = f64> + 'a {
    sweep
        .iter()
        .zip(integrated)
        .map(|(s, t)| ((t - s) / s).abs())
}

/// Integrates the model at every speed of `result` that is not a stable period-1 solution.
pub fn confirm(
    model: &Model,
    result: &SweepResult,
    max_period: usize,
) -> Result<Vec<Confirmation>, SweepError> {
    let sim = SimOptions {
        hysteresis: Hysteresis::EquivalentViscousPerMode,
        start: Start::Rest,
        max_transient_periods: 2000,
        samples_per_period: (4 * (result.harmonics + 1)).next_power_of_two().max(128),
        max_subharmonic: max_period.max(8),
        ..SimOptions::default()
    };
    let tasks: Vec<(Direction, &super::SpeedResult)> = result
        .branches
        .iter()
        .flat_map(|b| b.points.iter().map(move |p| (b.direction, p)))
        .filter(|(_, p)| {
            let st = p.status();
            st == PointStatus::Unstable
                || st == PointStatus::NotPeriodic
                || (st == PointStatus::Converged && p.period().unwrap_or(1) > 1)
        })
        .collect();
    tasks
        .par_iter()
        .map(|&(direction, p)| {
            let y0 = if let Some(period) = p.period() {
                let y = initial_state_from_hb_period(
                    model,
                    p.speed_rpm,
                    &p.coefficients,
                    period as u64,
                )?;
                let rest = GearedSystem::static_state(model)?;
                y.iter()
                    .zip(&rest)
                    .map(|(a, r)| a + 0.01 * (a - r))
                    .collect()
            } else {
                GearedSystem::static_state(model)?
            };
            let td = steady_response(model, p.speed_rpm, &sim, Some(y0))?;
            let meshes = model.meshes.len();
            let sweep_dslr_max: Vec<f64> = match (p.values(), p.time_domain()) {
                (Some(v), _) => v.meshes.iter().map(|m| m.dslr_max).collect(),
                (None, Some(t)) => t.dslr_max.clone(),
                _ => vec![f64::NAN; meshes],
            };
            let period = p.period();
            let dslr_max: Vec<f64> = td.summary.meshes.iter().map(|m| m.dslr_max).collect();
            let n = td.summary.periodicity.order();
            let agree = match p.status() {
                PointStatus::Converged => {
                    period == Some(n)
                        && relative_differences(&sweep_dslr_max, &dslr_max).all(|d| d < 0.01)
                }
                // An unstable solution is confirmed when the integration leaves it.
                PointStatus::Unstable => {
                    n != 1 || relative_differences(&sweep_dslr_max, &dslr_max).any(|d| d >= 0.01)
                }
                PointStatus::NotPeriodic => n == 0 || n > max_period,
                PointStatus::NotConverged => false,
            };
            Ok(Confirmation {
                speed_rpm: p.speed_rpm,
                direction,
                status: p.status(),
                period,
                sweep_dslr_max,
                periodicity: td.summary.periodicity.name(),
                dslr_max,
                agree,
            })
        })
        .collect()
}
