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
use gearsim::sim::model::{initial_state_from_hb, GearedSystem, Hysteresis};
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

/// cases/clearance.toml swept from `start_rpm` to `stop_rpm` (its own step).
fn clearance_case(start_rpm: f64, stop_rpm: f64) -> (Model, SweepOptions) {
    let mut text = CASE.to_string();
    for (from, to) in [
        (
            "speed_start_rpm = 4000.0",
            format!("speed_start_rpm = {start_rpm:.1}"),
        ),
        (
            "speed_stop_rpm = 8000.0",
            format!("speed_stop_rpm = {stop_rpm:.1}"),
        ),
    ] {
        assert!(text.contains(from));
        text = text.replacen(from, &to, 1);
    }
    let loaded = case::parse(&text, Path::new("clearance.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    (model, opts)
}

#[test]
fn recorded_journals_are_the_harmonic_balance_journal_coordinates() {
    let (model, opts) = clearance_case(6200.0, 6200.0);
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

/// cases/clearance.toml above its period doubling (8 177.5 rpm in the harmonic balance): the
/// period-1 solution the run-up follows loses stability to a whirl of the pinion journal
/// across the line of action (ux changing sign every mesh period). The model is symmetric
/// under x -> -x, so a landing that integrates from the symmetric solution keeps ux = 0 and
/// settles back onto it; before, the sweep then reported no stable periodic motion at every
/// speed. The landing now restarts once from its final state nudged off an unstable
/// solution, and lands on the stable period-2 branch. Checked against an independent time
/// integration from rest with the journal moved off the line of action (its own start, not
/// the sweep's): the same DSLR.
#[test]
fn a_landing_that_stays_on_a_symmetric_unstable_solution_is_nudged_off_it() {
    let (model, opts) = clearance_case(8400.0, 8800.0);
    let result = sweep::run(&model, &opts).unwrap();
    for b in &result.branches {
        for p in &b.points {
            assert_eq!(
                (p.status().name(), p.period()),
                ("converged", Some(2)),
                "{} rpm, {}",
                p.speed_rpm,
                b.direction.name()
            );
        }
    }
    let p = &result.branches[0].points[0];
    assert_eq!(p.speed_rpm, 8400.0);
    let hb = p.values().unwrap().meshes[0].dslr_max;

    // The independent reference: from rest, the pinion journal 1e-6 m (a tenth of the
    // clearance) across the line of action; about 280 periods to reach the whirl.
    let (_, bearing, _) = model.clearance_bearings().next().expect("one bearing");
    let mut y0 = GearedSystem::static_state(&model).unwrap();
    y0[bearing.dof_x] += 1e-6;
    let sim = SimOptions {
        max_transient_periods: 1000,
        ..SimOptions::default()
    };
    let td = steady_response(&model, 8400.0, &sim, Some(y0)).unwrap();
    assert_eq!(
        td.summary.periodicity.order(),
        2,
        "{:?}",
        td.summary.periodicity
    );
    let td_dslr = td.summary.meshes[0].dslr_max;
    println!("8 400 rpm, period-2 DSLR: sweep {hb}, time integration {td_dslr}");
    assert!(
        (hb - td_dslr).abs() <= 1e-3 * td_dslr,
        "DSLR: sweep {hb}, time integration {td_dslr}"
    );
    // The symmetric period-1 solution it left is far off: the check tells them apart.
    assert!(hb > 1.55 && hb < 1.6, "{hb}");
}
