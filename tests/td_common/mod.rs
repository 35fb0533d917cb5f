//! Shared by the tests that check a harmonic-balance solution against a time integration.
#![allow(dead_code)] // each test file uses some of these helpers

use gearsim::model::Model;
use gearsim::sim::analysis::{steady_response, Periodicity, SimOptions, Start, SteadyResponse};
use gearsim::sim::model::Hysteresis;
use gearsim::sim::model::{initial_state_from_hb_period, GearedSystem};
use gearsim::sweep::SpeedResult;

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

/// Integrates `model` at the speed of the converged period-1 sweep point `p` from its HB orbit
/// perturbed by 0.1 % ([`perturbed_hb_state`], settings [`hb_check_options`]), asserts that it
/// settles to period-1 motion and that every mesh's max and min DSLR agree with the HB's
/// within 2e-3 (of max DSLR): the truncated HB against the integrated orbit sampled at 256
/// points per period, as the single-pair checks (tests/mesh_laws.rs). Prints the comparison
/// and returns the integration.
pub fn assert_hb_matches_time_domain(model: &Model, p: &SpeedResult) -> SteadyResponse {
    assert_eq!(p.period(), Some(1), "{} rpm", p.speed_rpm);
    let v = p.values().expect("a converged point");
    let y0 = perturbed_hb_state(model, p.speed_rpm, &p.coefficients, 1);
    let td = steady_response(model, p.speed_rpm, &hb_check_options(), Some(y0)).unwrap();
    assert_eq!(
        td.summary.periodicity,
        Periodicity::Period1,
        "{} rpm",
        p.speed_rpm
    );
    for (j, m) in v.meshes.iter().enumerate() {
        let t = &td.summary.meshes[j];
        let rel = (t.dslr_max - m.dslr_max).abs() / m.dslr_max;
        println!(
            "{} rpm mesh {j} {:?}: dslr_max HB {:.5} TD {:.5} ({rel:.1e}), dslr_min HB {:.5} TD {:.5}",
            p.speed_rpm, m.regime, m.dslr_max, t.dslr_max, m.dslr_min, t.dslr_min
        );
        assert!(
            rel < 2e-3,
            "{} rpm mesh {j}: HB {} TD {}",
            p.speed_rpm,
            m.dslr_max,
            t.dslr_max
        );
        assert!(
            (t.dslr_min - m.dslr_min).abs() < 2e-3 * m.dslr_max,
            "{} rpm mesh {j}: min HB {} TD {}",
            p.speed_rpm,
            m.dslr_min,
            t.dslr_min
        );
    }
    td
}
