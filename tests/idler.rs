//! The shipped idler train (cases/idler.toml): its geometric mesh phasing, and its harmonic
//! balance against the project's own time integration of the same model at speeds where both
//! meshes stay in contact and where one (the input mesh) separates while the other does not.
//! Golden files of the case are in tests/golden.rs.

use gearsim::mesh::phasing::PhaseSource;
use std::path::Path;

mod td_common;

use gearsim::case::{self, LoadedCase};
use gearsim::hb::ContactRegime;
use gearsim::model::Model;
use gearsim::sweep::{self, Direction, PointStatus, SweepOptions};

fn idler(speeds_rpm: &[f64]) -> (LoadedCase, Model, SweepOptions) {
    let loaded = case::load(Path::new("cases/idler.toml")).expect("shipped case");
    let model = Model::from_case(&loaded).expect("model");
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = speeds_rpm.to_vec();
    opts.time_history_speeds_rpm.clear();
    (loaded, model, opts)
}

#[test]
fn the_output_mesh_lags_three_quarters_of_a_cycle_from_the_layout() {
    let (_, model, _) = idler(&[]);
    // 33-tooth idler, 90 deg between its pitch points in its sense of rotation, opposite
    // flanks: frac(33 / 4 - 1 / 2) = 0.75 (docs/case-format.md, "Mesh phasing").
    assert_eq!(model.meshes[0].mesh_phase, 0.0);
    assert_eq!(model.meshes[1].mesh_phase, 0.75);
    assert_eq!(model.meshes[0].mesh_phase_source, PhaseSource::Undetermined);
    assert_eq!(
        model.meshes[1].mesh_phase_source,
        PhaseSource::Geometry { from: 0 }
    );
    // The same case with the phase given as 0 is another machine: the phase matters here.
    let loaded = case::load(Path::new("cases/idler.toml"))
        .unwrap()
        .edit(|c| c.meshes[1].mesh_phase = Some(0.0))
        .unwrap();
    let in_phase = Model::from_case(&loaded).unwrap();
    assert_eq!(in_phase.meshes[1].mesh_phase_source, PhaseSource::Given);
    // Below the first mode, between the modes and above the second (both meshes in contact
    // at the first two).
    let speeds = [4000.0, 9000.0, 15000.0];
    let (_, _, opts) = idler(&speeds);
    let a = sweep::run(&model, &opts).unwrap();
    let b = sweep::run(&in_phase, &opts).unwrap();
    let mut change: f64 = 0.0;
    for (pa, pb) in a.branches[0].points.iter().zip(&b.branches[0].points) {
        for j in 0..2 {
            let (x, y) = (
                pa.values().unwrap().meshes[j].dslr_max,
                pb.values().unwrap().meshes[j].dslr_max,
            );
            println!(
                "{} rpm mesh {j}: DSLR {x:.4} phased, {y:.4} in phase",
                pa.speed_rpm
            );
            change = change.max((x - y).abs() / y);
        }
    }
    // Measured: up to 27 % (the input mesh at 4 000 rpm, the output at 15 000).
    assert!(
        change > 0.1,
        "the phase changed the DSLR by at most {change}"
    );
}

#[test]
fn harmonic_balance_matches_the_time_integration_with_one_mesh_separating() {
    // 4 000 rpm: below the first gear-pair mode, both meshes in contact; 9 000: between the
    // modes, both in contact; 14 500: above the second, the input mesh (the larger STE)
    // separates every cycle while the output mesh stays in contact.
    let speeds = [4000.0, 9000.0, 14500.0];
    let (_, model, mut opts) = idler(&speeds);
    opts.directions = vec![Direction::Up];
    let r = sweep::run(&model, &opts).expect("sweep runs");
    let mut separated_one = false;
    for p in &r.branches[0].points {
        assert_eq!(p.status(), PointStatus::Converged, "{} rpm", p.speed_rpm);
        let v = p.values().unwrap();
        let td = td_common::assert_hb_matches_time_domain(&model, p);
        if p.speed_rpm == 14500.0 {
            assert_eq!(v.meshes[0].regime, ContactRegime::SingleSided);
            assert_eq!(v.meshes[1].regime, ContactRegime::NoImpact);
            // The time integration sees the separation too: the elastic force reaches 0.
            assert_eq!(td.summary.meshes[0].elastic_dslr_min, 0.0);
            assert!(td.summary.meshes[1].elastic_dslr_min > 0.1);
            separated_one = true;
        } else {
            for m in &v.meshes {
                assert_eq!(m.regime, ContactRegime::NoImpact, "{} rpm", p.speed_rpm);
            }
        }
    }
    assert!(separated_one);
}
