//! The shipped two-stage reducer (cases/two_stage.toml): its meshes' common fundamental, and
//! the explicit refusal of tooth counts whose mesh frequencies share too little (the rational
//! gcd of the mesh frequencies and the 200-harmonic cap: docs/case-format.md, "Several
//! meshes: the common fundamental"). Golden files of the case are in tests/golden.rs.

use std::path::Path;

mod td_common;

use gearsim::case::{self, LoadedCase};
use gearsim::model::Model;
use gearsim::sweep::{self, Direction, PointStatus, SweepOptions};

fn two_stage(edit: impl FnOnce(&mut gearsim::case::Case)) -> (LoadedCase, Model, SweepOptions) {
    let loaded = case::load(Path::new("cases/two_stage.toml"))
        .expect("shipped case")
        .edit(edit)
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = vec![3000.0];
    opts.time_history_speeds_rpm.clear();
    (loaded, model, opts)
}

#[test]
fn the_stages_mesh_at_24_and_12_times_the_input_speed() {
    let (_, model, opts) = two_stage(|_| {});
    // 24 teeth on the input; 20 teeth at 24/40 of the input speed.
    assert_eq!(model.meshes[0].mesh_frequency.value(), 24.0);
    assert_eq!(model.meshes[1].mesh_frequency.value(), 12.0);
    // The stages share no gear: no phasing from the layout.
    assert_eq!(model.meshes[1].mesh_phase, 0.0);
    let r = sweep::run(&model, &opts).unwrap();
    let p = &r.branches[0].points[0];
    assert_eq!(p.status(), PointStatus::Converged);
    let f = &p.mesh_frequency_hz;
    assert!(
        (f[0] - 24.0 * 50.0).abs() < 1e-9 && (f[1] - 12.0 * 50.0).abs() < 1e-9,
        "{f:?}"
    );
    let v = p.values().unwrap();
    // The intermediate shaft balances: stage 2 carries twice stage 1's load.
    assert!((v.meshes[0].mean_force_n - 1000.0).abs() < 1e-6);
    assert!((v.meshes[1].mean_force_n - 2000.0).abs() < 1e-6);
}

#[test]
fn mesh_frequencies_sharing_too_little_are_refused_at_analysis_harmonics() {
    // A 19-tooth second pinion: 11.4 n against 24 n, fundamental 0.6 n, orders 40 and 19:
    // 8 mesh harmonics need 320 harmonics of the fundamental, above the cap of 200.
    let (_, model, opts) = two_stage(|c| {
        let g = c.gear_index("c").unwrap();
        c.gears[g].teeth = 19;
        c.gears[g].pitch_diameter_m = 0.076;
        // The intermediate shaft still balances its torques: W_2 = W_1 r_bB / r_bC.
        c.meshes[1].static_load_n = 1000.0 * 40.0 / 19.0;
    });
    let e = sweep::run(&model, &opts).unwrap_err().to_string();
    assert!(e.contains("analysis.harmonics"), "{e}");
    assert!(e.contains("320 harmonics"), "{e}");
    assert!(e.contains("common fundamental 0.6000"), "{e}");
    assert!(e.contains("\"stage2\" 11.4000"), "{e}");
    assert!(e.contains("at most 5 mesh harmonics"), "{e}");
}

/// The shipped case's dynamics against a time integration of the same model (its golden
/// files' physics check): at 3 000 rpm both stages in contact; at 6 000 rpm (stage 1 meshing
/// at 2.4 kHz) the teeth of both stages separate briefly (DSLR min below 0 with the damper's
/// force), so the dead zones and the coupling of the two stages through the intermediate
/// shaft are both exercised.
#[test]
fn harmonic_balance_matches_the_time_integration_of_both_stages() {
    // Without the shafts' loss factor: the integration can only replace i H by a viscous
    // equivalent (exact at one frequency per mode), which would put a modelling difference of
    // about 1e-3 into a comparison of the two solvers on the same equations.
    let (_, model, mut opts) = two_stage(|c| c.materials[0].loss_factor = 0.0);
    opts.speeds_rpm = vec![3000.0, 6000.0];
    opts.directions = vec![Direction::Up];
    let r = sweep::run(&model, &opts).unwrap();
    let mut separated = false;
    for p in &r.branches[0].points {
        assert_eq!(p.status(), PointStatus::Converged, "{} rpm", p.speed_rpm);
        let td = td_common::assert_hb_matches_time_domain(&model, p);
        separated |= td.summary.meshes.iter().any(|m| m.elastic_dslr_min == 0.0);
    }
    assert!(
        separated,
        "no speed with tooth separation: the check would miss the dead zone"
    );
}

/// A landing among several stable solutions stops integrating once the motion has stayed
/// within 2 % of one of them, and ten times nearer it than any other, for eight periods
/// (docs/continuation.md, "Landing early"): it must land where the whole integration does. With
/// `landing = "time_integration"` every landing is integrated until it settles (no early
/// stop, no single-candidate shortcut); the case's two fold jumps land on a curve where
/// two stable solutions coexist, so both paths are exercised.
#[test]
fn landing_early_lands_where_the_whole_integration_does() {
    let sweep_with = |landing| {
        let (loaded, model, _) = two_stage(|c| c.analysis.continuation.landing = landing);
        let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
        opts.time_history_speeds_rpm.clear();
        sweep::run(&model, &opts).unwrap()
    };
    let early = sweep_with(gearsim::case::Landing::Auto);
    let whole = sweep_with(gearsim::case::Landing::TimeIntegration);
    // Every jump: direction, speeds (rpm, exactly) and the curve landed on.
    let landed = |r: &sweep::SweepResult| -> Vec<(Direction, f64, f64, Option<usize>)> {
        r.jumps
            .iter()
            .map(|j| {
                let to = j.jump.to_speed_rpm;
                (j.direction, j.jump.from_speed_rpm, to, j.jump.to_curve)
            })
            .collect()
    };
    assert!(
        early
            .jumps
            .iter()
            .filter(|j| j.jump.cause == "fold")
            .count()
            >= 2,
        "{:?}",
        early.jumps
    );
    assert_eq!(landed(&early), landed(&whole));
    // Most fold landings find a single stable solution and integrate nothing; those among
    // several are integrated, and the watch stops each in at most half the periods the whole
    // integration takes to settle (11 of 182 and 43 of 131 when written).
    let folds = |r: &sweep::SweepResult| -> Vec<usize> {
        r.jumps
            .iter()
            .filter(|j| j.jump.cause == "fold")
            .map(|j| j.jump.landing_periods)
            .collect()
    };
    let (early_periods, whole_periods) = (folds(&early), folds(&whole));
    eprintln!("fold landings: {early_periods:?} periods early, {whole_periods:?} whole");
    // A landing integrated in both runs from the same start: whole (no stable solution known
    // there, e = w) or stopped by the watch (e <= w / 2); never anything between.
    let pairs: Vec<(usize, usize)> = early_periods.iter().copied().zip(whole_periods).collect();
    assert!(
        pairs.iter().all(|&(e, w)| e == 0 || e == w || 2 * e <= w),
        "{pairs:?}"
    );
    assert!(
        pairs.iter().any(|&(e, w)| e > 0 && 2 * e <= w),
        "no watched fold landing: the watch is not exercised ({pairs:?})"
    );
    for (a, b) in early.branches.iter().zip(&whole.branches) {
        for (m, _) in early.mesh_names.iter().enumerate() {
            let (xs, ys) = (a.dslr_max_series(m), b.dslr_max_series(m));
            assert_eq!(xs.len(), ys.len());
            for ((s, x), (_, y)) in xs.iter().zip(ys) {
                assert!((x - y).abs() <= 1e-9 * y.abs(), "{s} rpm: {x} against {y}");
            }
        }
    }
}
