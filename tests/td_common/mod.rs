//! Shared by the tests that check a harmonic-balance solution against a time integration.
#![allow(dead_code)] // each test file uses some of these helpers

use gearsim::model::Model;
use gearsim::sim::analysis::{SimOptions, Start};
use gearsim::sim::model::Hysteresis;
use gearsim::sim::model::{initial_state_from_hb_period, GearedSystem};

/// The state of the period-`period` HB orbit with mesh coefficients `coefficients` at
/// `speed_rpm`, moved 0.1 % of the way further from the static state: an integration started
/// there must come back to the orbit if it is stable (and shows it is not a start on it).
pub fn perturbed_hb_state(
    model: &Model,
    speed_rpm: f64,
    coefficients: &[f64],
    period: u64,
) -> Vec<f64> {
    hb_state_moved_by(model, speed_rpm, coefficients, period, 1e-3)
}

/// The same state moved the fraction `eps` of the way further from the static state (its
/// dynamic part scaled by 1 + eps).
pub fn hb_state_moved_by(
    model: &Model,
    speed_rpm: f64,
    coefficients: &[f64],
    period: u64,
    eps: f64,
) -> Vec<f64> {
    let y = initial_state_from_hb_period(model, speed_rpm, coefficients, period).unwrap();
    let rest = GearedSystem::static_state(model).unwrap();
    y.iter()
        .zip(&rest)
        .map(|(a, s)| a + eps * (a - s))
        .collect()
}

/// The integration settings of the HB-against-time-domain checks: 1e-9 relative tolerance,
/// the loss factor as the per-mode viscous equivalent, up to 3 000 transient periods, 256
/// samples per period and 32 periods kept (the orbit sampled finely enough for a 2e-3
/// comparison of force extremes).
pub fn hb_check_options() -> SimOptions {
    SimOptions {
        relative_tolerance: 1e-9,
        hysteresis: Hysteresis::EquivalentViscousPerMode,
        start: Start::Rest,
        max_transient_periods: 3000,
        samples_per_period: 256,
        periods_keep: 32,
        ..SimOptions::default()
    }
}
