//! Tooth spacing errors through the dynamics (issue 15): the load-distribution STE over the
//! tooth-hunting cycle as an excitation of the HB sweep and of the time integration.
//!
//! * Zero spacing errors (a hunting-cycle record of 25 identical mesh cycles) give the
//!   mesh-periodic excitation to 1e-12 and max DSLR to round-off (1e-10).
//! * The sweep's max DSLR against a time integration (gearsim::sim) of the same model at one
//!   speed, with real spacing errors.
//! * Too many harmonics for the hunting cycle: an error naming the spacing field and how many
//!   mesh harmonics fit.
//!
//! The superposition check of a linear mesh is in tests/hb_superposition.rs.
//!
//! `cargo test --release --test hunting_cycle -- --nocapture` prints the numbers.

use std::path::Path;

mod td_common;

use gearsim::case::{self, LoadedCase, SteSource};
use gearsim::model::Model;
use gearsim::sim::analysis::steady_response;
use gearsim::sweep::{self, Direction, SweepOptions};

/// Kubo's rig with the STE from the LDP (32 positions per mesh cycle), `harmonics` mesh
/// harmonics and the pinion's spacing errors `spacing` (None: a mesh-periodic record).
fn kubo_ldp(spacing: Option<Vec<f64>>, harmonics: usize) -> LoadedCase {
    case::load(Path::new("cases/kubo.toml"))
        .unwrap()
        .edit(|c| {
            let m = &mut c.meshes[0];
            m.ste = SteSource::Ldp;
            m.mesh_stiffness_n_per_m = None;
            let ldp = m.ldp.as_mut().unwrap();
            ldp.analysis.positions_per_mesh_cycle = 32;
            ldp.pinion.spacing_errors_m = spacing;
            c.analysis.harmonics = harmonics;
            c.analysis.time_history_speeds_rpm.clear();
            // Newton to round-off, so that the comparison sees the excitation, not the
            // solver's stopping point.
            c.analysis.tolerance = 1e-13;
        })
        .unwrap()
}

/// Max DSLR of a run-up through `speeds` with `samples` output samples per period.
fn dslr_max_up(model: &Model, speeds: &[f64], samples: usize) -> Vec<f64> {
    let mut opts = SweepOptions::from_analysis(&kubo_ldp(None, 4).case().analysis);
    opts.speeds_rpm = speeds.to_vec();
    opts.directions = vec![Direction::Up];
    opts.output_samples = samples;
    opts.time_history_speeds_rpm.clear();
    let r = sweep::run(model, &opts).unwrap();
    r.branches[0]
        .points
        .iter()
        .map(|p| {
            assert!(p.is_periodic(), "{} rpm did not converge", p.speed_rpm);
            p.values().unwrap().meshes[0].dslr_max
        })
        .collect()
}

#[test]
fn zero_spacing_errors_give_the_mesh_periodic_results() {
    let nominal = Model::from_case(&kubo_ldp(None, 4)).unwrap();
    let hunting = Model::from_case(&kubo_ldp(Some(vec![0.0; 25]), 4)).unwrap();
    let (a, b) = (&nominal.meshes[0], &hunting.meshes[0]);
    assert_eq!((a.record_mesh_cycles, b.record_mesh_cycles), (1, 25));
    assert_eq!(b.ste_harmonics_m.len(), 100);
    // The record's harmonic 25 h is mesh harmonic h; the others vanish.
    let scale = a
        .ste_harmonics_m
        .iter()
        .map(|x| x.norm())
        .fold(0.0, f64::max);
    let mut worst_ste: f64 = 0.0;
    for (r, x) in b.ste_harmonics_m.iter().enumerate() {
        let want = if (r + 1) % 25 == 0 {
            a.ste_harmonics_m[(r + 1) / 25 - 1]
        } else {
            num_complex::Complex64::new(0.0, 0.0)
        };
        worst_ste = worst_ste.max((x - want).norm() / scale);
    }
    let dk = (a.stiffness_n_per_m - b.stiffness_n_per_m).abs() / a.stiffness_n_per_m;
    let speeds = [9000.0, 10500.0, 12000.0];
    let (ra, rb) = (
        dslr_max_up(&nominal, &speeds, 512),
        dslr_max_up(&hunting, &speeds, 512 * 25),
    );
    let mut worst_dslr: f64 = 0.0;
    for (da, db) in ra.iter().zip(&rb) {
        worst_dslr = worst_dslr.max((da - db).abs() / da);
    }
    println!(
        "zero spacing errors: STE harmonics {worst_ste:.2e}, mean stiffness {dk:.2e}, max DSLR {worst_dslr:.2e} (relative); DSLR {:?}",
        ra
    );
    // The excitation is the same to round-off; the max DSLR to the round-off of two harmonic
    // balance problems of 9 and 201 unknowns per mesh solving the same equations (the
    // dynamic stiffness of Kubo's shafts has cond ~1e5, tests/hb_superposition.rs).
    assert!(worst_ste < 1e-12 && dk < 1e-12 && worst_dslr < 1e-10);
}

#[test]
fn too_many_harmonics_for_the_hunting_cycle_name_the_spacing_field() {
    let e = Model::from_case(&kubo_ldp(Some(vec![1e-6; 25]), 10)).unwrap_err();
    let text = e.to_string();
    println!("{text}");
    assert!(
        text.contains("meshes[0].ldp.pinion.spacing_errors_m"),
        "{text}"
    );
    assert!(text.contains("250 harmonics"), "{text}");
    assert!(text.contains("at most 8 mesh harmonics"), "{text}");
}

/// The light pair (Kubo's gears as rigid bodies, no loss factor: the HB and the integrator
/// solve the same equations) with Kubo's LDP and pinion spacing errors, at a speed near the
/// main resonance; `backlash` 0 is a linear mesh.
fn light_pair_with_spacing(backlash_m: f64) -> Model {
    let kubo = case::load(Path::new("cases/kubo.toml")).unwrap();
    let mut ldp = kubo.case().meshes[0].ldp.clone().unwrap();
    ldp.analysis.positions_per_mesh_cycle = 32;
    let mut spacing = vec![0.0; 25];
    spacing[3] = 6.0e-6;
    spacing[11] = -3.0e-6;
    spacing[17] = 2.0e-6;
    ldp.pinion.spacing_errors_m = Some(spacing);
    let loaded = case::load(Path::new("cases/light_pair.toml"))
        .unwrap()
        .edit(|c| {
            let m = &mut c.meshes[0];
            m.ste = SteSource::Ldp;
            m.mesh_stiffness_n_per_m = None;
            m.backlash_m = backlash_m;
            m.static_load_n = 2295.0;
            m.ldp = Some(ldp);
            c.analysis.harmonics = 4;
            c.analysis.time_history_speeds_rpm.clear();
        })
        .unwrap();
    Model::from_case(&loaded).unwrap()
}

#[test]
fn hunting_cycle_sweep_matches_the_time_integration() {
    let model = light_pair_with_spacing(0.0);
    assert_eq!(model.meshes[0].record_mesh_cycles, 25);
    let speed = 11000.0;
    let mut opts = SweepOptions::from_analysis(
        &case::load(Path::new("cases/light_pair.toml"))
            .unwrap()
            .case()
            .analysis,
    );
    opts.speeds_rpm = vec![speed];
    opts.directions = vec![Direction::Up];
    opts.output_samples = 25 * 256;
    opts.time_history_speeds_rpm.clear();
    let r = sweep::run(&model, &opts).unwrap();
    let p = &r.branches[0].points[0];
    assert!(p.is_periodic());
    let hb = p.values().unwrap().meshes[0].dslr_max;
    let y0 = td_common::perturbed_hb_state(&model, speed, &p.coefficients, 1);
    let mut sim = td_common::hb_check_options();
    sim.samples_per_period = 25 * 256;
    sim.periods_keep = 2;
    sim.max_transient_periods = 200;
    let td = steady_response(&model, speed, &sim, Some(y0)).unwrap();
    let t = td.summary.meshes[0].dslr_max;
    let rel = (t - hb).abs() / hb;
    println!("{speed} rpm, hunting-cycle STE (25 mesh cycles), linear mesh: max DSLR HB {hb:.6}, time integration {t:.6}, relative difference {rel:.2e}");
    assert!(rel < 1e-4);
}
