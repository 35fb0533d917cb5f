//! The journals of bearings in clearance as a landing reads them off the time integration
//! (issue 14, the landing's period test): the steady response records every journal's
//! [ux, uy] at the uniform samples, and their Fourier coefficients are the harmonic
//! balance's journal coordinates, checked here against the harmonic-balance solution of the
//! same model where the journal leaves the race (cases/clearance.toml at 6 200 rpm, in
//! contact for about 80 % of the period). Before, the landing took the journals from the
//! permanent-contact guess, which has no period-2 content (the walk's unit test
//! `journal_period_two_content_keeps_the_landing_period` shows what that did to the period
//! test).

use gearsim::case;
use gearsim::model::Model;
use gearsim::sim::analysis::{steady_response, SimOptions};
use gearsim::sim::model::{initial_state_from_hb, Hysteresis};
use gearsim::sweep::{self, SweepOptions};
use std::path::Path;

const CASE: &str = include_str!("../cases/clearance.toml");

/// Mean, then (cos, -sin) amplitude of harmonics 1..=h of one period of uniform samples: a
/// plain DFT, independent of the FFT the landing uses.
fn dft(x: &[f64], h: usize) -> Vec<f64> {
    let n = x.len() as f64;
    let mut out = vec![x.iter().sum::<f64>() / n];
    for k in 1..=h {
        let (mut re, mut im) = (0.0, 0.0);
        for (i, &v) in x.iter().enumerate() {
            let theta = 2.0 * std::f64::consts::PI * (k * i) as f64 / n;
            re += v * theta.cos();
            im -= v * theta.sin();
        }
        out.push(2.0 * re / n);
        out.push(2.0 * im / n);
    }
    out
}

#[test]
fn recorded_journals_are_the_harmonic_balance_journal_coordinates() {
    let mut text = CASE.to_string();
    for (from, to) in [
        ("speed_start_rpm = 4000.0", "speed_start_rpm = 6200.0"),
        ("speed_stop_rpm = 8000.0", "speed_stop_rpm = 6200.0"),
    ] {
        assert!(text.contains(from));
        text = text.replacen(from, to, 1);
    }
    let loaded = case::parse(&text, Path::new("clearance.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    let result = sweep::run(&model, &opts).unwrap();
    let p = &result.branches[0].points[0];
    let contact = p.values().unwrap().bearings[0].clearance.unwrap();
    assert!(
        contact.contact_fraction < 0.9,
        "the journal must leave the race: contact {}",
        contact.contact_fraction
    );
    let h = result.harmonics;
    let nh = 2 * h + 1;
    // The landing's options: the loss factor as per-mode viscous damping, 128 samples.
    let sim = SimOptions {
        hysteresis: Hysteresis::EquivalentViscousPerMode,
        samples_per_period: 128,
        ..SimOptions::default()
    };
    let y0 = initial_state_from_hb(&model, p.speed_rpm, &p.coefficients).unwrap();
    let r = steady_response(&model, p.speed_rpm, &sim, Some(y0)).unwrap();
    assert_eq!(
        r.journal_displacement_m.len(),
        1,
        "one bearing in clearance"
    );
    let spp = sim.samples_per_period;
    let mut distance: f64 = 0.0;
    let mut size: f64 = 0.0;
    for (axis, history) in r.journal_displacement_m[0].iter().enumerate() {
        assert_eq!(history.len(), spp * sim.periods_keep);
        let td = dft(&history[history.len() - spp..], h);
        // Coordinates 1 and 2 of the problem: the journal's ux and uy after the mesh.
        let hb = &p.coefficients[(1 + axis) * nh..(2 + axis) * nh];
        // The alternating part (the mean is the static deflection, c + W / k, large).
        distance += td[1..]
            .iter()
            .zip(&hb[1..])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>();
        size += hb[1..].iter().map(|b| b * b).sum::<f64>();
        assert!(
            (td[0] - hb[0]).abs() < 1e-3 * hb[0].abs().max(1e-6),
            "axis {axis}: mean {} vs {}",
            td[0],
            hb[0]
        );
    }
    let relative = (distance / size).sqrt();
    println!("journal alternating part: time integration vs harmonic balance {relative:.3e}");
    // 2.5e-4 measured: the integration's per-mode viscous form of the loss factor against
    // the balance's hysteretic one, and the truncation at 12 harmonics of the radial kink.
    // 2e-3 keeps a margin and stays far inside the landing's 5 % match tolerance; journals
    // in another frame or order (or the permanent-contact guess) are off by order one.
    assert!(relative < 2e-3, "{relative}");
}
