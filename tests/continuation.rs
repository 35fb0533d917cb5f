//! Arclength continuation, Floquet stability and bifurcations of the sweep (issue 9), checked
//! against time integrations of the same model that the tests run themselves (the project's
//! DOPRI5 integrator with event location, gearsim::sim), against a fine stepped sweep, and
//! Hill's method against the monodromy matrix.
//!
//! The model is the shipped cases/light_pair.toml (Kubo's gears as rigid bodies at a quarter
//! of Kubo's load, zeta = 0.05, 0.1 mm backlash): a softening jump with hysteresis, a small
//! S-curve near 5 400 rpm and a period-doubling range near 15 300-19 100 rpm. It has no loss
//! factor, so the harmonic balance and the time integration solve the same equations.

use std::path::Path;

mod td_common;

use gearsim::case::{self, LoadedCase};
use gearsim::model::Model;
use gearsim::sim::analysis::{steady_response, Periodicity, SimOptions, Start};
use gearsim::sim::model::Hysteresis;
use gearsim::stability::{FloquetMethod, STABILITY_MARGIN};
use gearsim::sweep::{self, Direction, PointKind, PointStatus, SweepOptions, SweepResult};

fn light_pair(edit: impl FnOnce(&mut gearsim::case::Case)) -> (LoadedCase, Model) {
    let loaded = case::load(Path::new("cases/light_pair.toml"))
        .expect("shipped case")
        .edit(edit)
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    (loaded, model)
}

fn run(loaded: &LoadedCase, model: &Model) -> SweepResult {
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.time_history_speeds_rpm.clear();
    sweep::run(model, &opts).expect("sweep runs")
}

fn branch(r: &SweepResult, d: Direction) -> &gearsim::sweep::Branch {
    r.branches
        .iter()
        .find(|b| b.direction == d)
        .expect("branch")
}

fn point(r: &SweepResult, d: Direction, speed: f64) -> &gearsim::sweep::SpeedResult {
    branch(r, d)
        .points
        .iter()
        .find(|p| (p.speed_rpm - speed).abs() < 1e-9)
        .expect("grid speed")
}

/// Time-domain options of these checks: the shared HB-check settings (tight tolerance, long
/// transients, 256 samples per period: 20 harmonics resolved 6 times over) with the default
/// number of kept periods.
fn sim_options() -> SimOptions {
    SimOptions {
        periods_keep: SimOptions::default().periods_keep,
        ..td_common::hb_check_options()
    }
}

/// The HB state of a sweep point (period-n layout), its dynamic part scaled by `1 + eps`.
fn perturbed_state(model: &Model, p: &gearsim::sweep::SpeedResult, eps: f64) -> Vec<f64> {
    td_common::hb_state_moved_by(
        model,
        p.speed_rpm,
        &p.coefficients,
        p.period().unwrap_or(1) as u64,
        eps,
    )
}

#[test]
fn period_doubling_range_and_period_two_branch_match_time_integration() {
    let (loaded, model) = light_pair(|c| {
        c.analysis.speed_start_rpm = 14000.0;
        c.analysis.speed_stop_rpm = 20000.0;
        c.analysis.speed_step_rpm = 200.0;
    });
    let r = run(&loaded, &model);
    let doublings: Vec<f64> = r
        .bifurcations
        .iter()
        .filter(|b| b.kind == PointKind::PeriodDoubling && b.period == 1)
        .map(|b| b.speed_rpm)
        .collect();
    println!("period doublings of the period-1 curve: {doublings:?}");
    assert_eq!(doublings.len(), 2, "{doublings:?}");
    // The time-domain bracket below puts them within 15 200-15 400 and 19 000-19 200 rpm.
    assert!(doublings[0] > 15200.0 && doublings[0] < 15400.0);
    assert!(doublings[1] > 19000.0 && doublings[1] < 19200.0);
    // The up sweep is period 2 between them, period 1 outside.
    for p in &branch(&r, Direction::Up).points {
        let want = if p.speed_rpm > doublings[0] && p.speed_rpm < 19030.0 {
            2
        } else {
            1
        };
        assert_eq!(p.period(), Some(want), "up sweep at {} rpm", p.speed_rpm);
        assert_eq!(p.status(), PointStatus::Converged);
    }
    // Against the time integration: from the HB state perturbed by 1 %, every check point
    // settles where the sweep says, with the sweep's DSLR (the two solve the same
    // equations: the harmonic balance differs by its truncation at 20 and 40 harmonics).
    let mut sim = sim_options();
    sim.periods_keep = 48;
    println!("speed_rpm period_hb td_periodicity dslr_hb dslr_td rel");
    for speed in [15000.0, 15400.0, 16400.0, 17600.0, 18800.0, 19400.0] {
        let p = point(&r, Direction::Up, speed);
        let hb = p.values().unwrap().meshes[0].dslr_max;
        let y0 = perturbed_state(&model, p, 0.01);
        let td = steady_response(&model, speed, &sim, Some(y0)).unwrap();
        let td_max = td.summary.meshes[0].dslr_max;
        let rel = (td_max - hb).abs() / hb;
        println!(
            "{speed} {:?} {:?} {hb:.6} {td_max:.6} {rel:.2e}",
            p.period(),
            td.summary.periodicity
        );
        let expected = if p.period() == Some(2) {
            Periodicity::PeriodN(2)
        } else {
            Periodicity::Period1
        };
        assert_eq!(td.summary.periodicity, expected, "at {speed} rpm");
        // 2e-3: the maxima of 40-harmonic HB and integrated orbits (measured 1e-5 .. 6e-4).
        assert!(rel < 2e-3, "at {speed} rpm: HB {hb}, TD {td_max}");
        // The elastic force k f_b(p) alone (issue 10, item 3): the same agreement, and while
        // the teeth only separate (no back-flank contact) it never goes below zero, where the
        // total force with the damper's c p' does.
        let m = &p.values().unwrap().meshes[0];
        let tm = &td.summary.meshes[0];
        let rel_e = (tm.elastic_dslr_max - m.elastic_dslr_max).abs() / m.elastic_dslr_max;
        println!(
            "  elastic: HB {:.6} / {:.6}, TD {:.6} / {:.6} ({rel_e:.1e}); total min HB {:.4}",
            m.elastic_dslr_max,
            m.elastic_dslr_min,
            tm.elastic_dslr_max,
            tm.elastic_dslr_min,
            m.dslr_min
        );
        assert!(
            rel_e < 2e-3,
            "at {speed} rpm: elastic HB {} TD {}",
            m.elastic_dslr_max,
            tm.elastic_dslr_max
        );
        assert!((tm.elastic_dslr_min - m.elastic_dslr_min).abs() < 2e-3 * m.elastic_dslr_max);
        if m.regime != gearsim::hb::ContactRegime::DoubleSided {
            assert!(
                m.elastic_dslr_min >= 0.0,
                "at {speed} rpm: {}",
                m.elastic_dslr_min
            );
            assert!(m.elastic_dslr_min >= m.dslr_min - 1e-12);
        }
    }
}

#[test]
fn unstable_solutions_are_left_by_the_time_integration_and_stable_ones_kept() {
    let (loaded, model) = light_pair(|c| {
        c.analysis.speed_start_rpm = 6000.0;
        c.analysis.speed_stop_rpm = 18000.0;
        c.analysis.speed_step_rpm = 200.0;
    });
    let r = run(&loaded, &model);
    let sim = sim_options();
    // Stable and unstable period-1 points of the traced curves (regular points away from the
    // bifurcations), one of each kind of instability: the middle branch of the softening jump
    // (a multiplier beyond +1) and the period-1 solution between the doublings (beyond -1).
    let mut checked = (0, 0);
    let curve = &r.curves[0];
    let picks = [7800.0, 8600.0, 10000.0, 14000.0, 17000.0];
    println!("speed_rpm stable max|mu| dslr_hb dslr_td rel");
    for &target in &picks {
        for (i, p) in curve.points.iter().enumerate() {
            if i == 0 || i + 1 == curve.points.len() || p.kind != PointKind::Regular {
                continue;
            }
            let prev = &curve.points[i - 1];
            if !((prev.speed_rpm - target) * (p.speed_rpm - target) <= 0.0) {
                continue;
            }
            let f = p.floquet.as_ref().unwrap();
            let hb = p.meshes[0].dslr_max;
            // A period-1 point (6000 rpm) carrying this curve point's solution.
            let mut sr = point(&r, Direction::Up, 6000.0).clone();
            assert_eq!(sr.period(), Some(1));
            sr.speed_rpm = p.speed_rpm;
            sr.coefficients = p.coefficients().to_vec();
            // 0.1 %: small enough to stay near a stable orbit, large enough to grow out of an
            // unstable one within the transient allowed.
            let y0 = perturbed_state(&model, &sr, 1e-3);
            let td = steady_response(&model, p.speed_rpm, &sim, Some(y0)).unwrap();
            let td_max = td.summary.meshes[0].dslr_max;
            let rel = (td_max - hb).abs() / hb;
            println!(
                "{:.1} {} {:.5} {hb:.5} {td_max:.5} {rel:.2e} {:?}",
                p.speed_rpm, f.stable, f.max_modulus, td.summary.periodicity
            );
            if f.stable {
                assert!(
                    rel < 1e-3,
                    "stable at {} rpm but the integration left it: {hb} -> {td_max}",
                    p.speed_rpm
                );
                assert_eq!(td.summary.periodicity, Periodicity::Period1);
                checked.0 += 1;
            } else {
                assert!(
                    rel > 1e-2 || td.summary.periodicity != Periodicity::Period1,
                    "unstable at {} rpm but the integration stayed on it: {hb} -> {td_max}",
                    p.speed_rpm
                );
                checked.1 += 1;
            }
        }
    }
    assert!(
        checked.0 >= 3 && checked.1 >= 2,
        "checked (stable, unstable) = {checked:?}"
    );
}

#[test]
fn hill_and_monodromy_multipliers_agree() {
    let (loaded, model) = light_pair(|c| {
        c.analysis.speed_start_rpm = 6000.0;
        c.analysis.speed_stop_rpm = 18000.0;
        c.analysis.speed_step_rpm = 500.0;
    });
    let r = run(&loaded, &model);
    let fam = gearsim::sweep::curves::Family::new(&model, vec![], 0, 1).unwrap();
    let top = 18000.0;
    let sm = gearsim::reduced::ReducedModel::new(
        &model,
        &gearsim::reduced::ReductionOptions {
            cutoff_rad_s: 2.0 * fam.harmonics() as f64 * fam.fundamental_rad_s(top),
            participation_factor: None,
            max_spin_rad_s: Model::reference_speed_rad_s(top),
        },
    )
    .unwrap();
    let sm = gearsim::stability::StabilityModel::new(sm).unwrap();
    let mut compared = 0;
    println!("speed_rpm max|mu| monodromy  hill(K=40)  hill(K=80)");
    for p in r.curves[0].points.iter().step_by(15) {
        let spin = Model::reference_speed_rad_s(p.speed_rpm);
        let w = fam.fundamental_rad_s(p.speed_rpm);
        let mono = sm
            .analyse(
                spin,
                w,
                fam.elements(),
                p.coefficients(),
                FloquetMethod::Monodromy,
            )
            .unwrap();
        let hill80 = sm
            .analyse(
                spin,
                w,
                fam.elements(),
                p.coefficients(),
                FloquetMethod::Hill(40),
            )
            .unwrap();
        let hill160 = sm
            .analyse(
                spin,
                w,
                fam.elements(),
                p.coefficients(),
                FloquetMethod::Hill(80),
            )
            .unwrap();
        println!(
            "{:.1} {:.6} {:.6} {:.6}",
            p.speed_rpm, mono.max_modulus, hill80.max_modulus, hill160.max_modulus
        );
        // Hill converges like 1/K here (the linearised stiffness jumps at contact changes):
        // 80 harmonics bring it within 2e-4 of the exact monodromy value (measured <= 2e-5),
        // closer than 40.
        let (e80, e160) = (
            (hill80.max_modulus - mono.max_modulus).abs(),
            (hill160.max_modulus - mono.max_modulus).abs(),
        );
        assert!(e160 < 2e-4, "at {} rpm: {e160}", p.speed_rpm);
        assert!(
            e160 <= e80 + 1e-9,
            "at {} rpm: Hill did not converge ({e80} -> {e160})",
            p.speed_rpm
        );
        // Same verdict away from the unit circle.
        if (mono.max_modulus - 1.0).abs() > 2e-2 {
            assert_eq!(mono.stable, hill160.stable, "at {} rpm", p.speed_rpm);
        }
        compared += 1;
    }
    assert!(compared >= 6);
}

#[test]
fn folds_lie_where_a_fine_stepped_sweep_jumps() {
    let (loaded, model) = light_pair(|_| {});
    let r = run(&loaded, &model);
    let folds: Vec<f64> = r
        .bifurcations
        .iter()
        .filter(|b| b.kind == PointKind::Fold && b.period == 1)
        .map(|b| b.speed_rpm)
        .collect();
    println!("period-1 folds: {folds:?}");
    // The softening jump: up at the lower fold of the S near 9 000 rpm, down at its upper end
    // near 7 200 rpm. A stepped sweep on a 1 rpm grid jumps between the two grid speeds around
    // each fold.
    let up_fold = folds
        .iter()
        .copied()
        .filter(|&f| f > 8500.0 && f < 9500.0)
        .fold(f64::NAN, f64::max);
    let down_fold = folds
        .iter()
        .copied()
        .filter(|&f| f > 7000.0 && f < 7500.0)
        .fold(f64::NAN, f64::min);
    assert!(up_fold.is_finite() && down_fold.is_finite(), "{folds:?}");
    let stepped = |from: f64, to: f64, dir: Direction| -> Vec<(f64, f64)> {
        let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
        opts.continuation.enabled = false;
        opts.continuation.stability = gearsim::case::StabilityMethod::None;
        opts.time_history_speeds_rpm.clear();
        opts.directions = vec![dir];
        opts.speeds_rpm = (0..=((to - from) as usize))
            .map(|i| from + i as f64)
            .collect();
        let s = sweep::run(&model, &opts).unwrap();
        s.branches[0]
            .points
            .iter()
            .map(|p| {
                (
                    p.speed_rpm,
                    p.values().map_or(f64::NAN, |v| v.meshes[0].dslr_max),
                )
            })
            .collect()
    };
    // The jump: the largest change of DSLR between neighbouring grid speeds.
    let jump_between = |pts: &[(f64, f64)]| {
        pts.windows(2)
            .max_by(|a, b| (a[1].1 - a[0].1).abs().total_cmp(&(b[1].1 - b[0].1).abs()))
            .map(|w| (w[0].0, w[1].0))
            .unwrap()
    };
    let (a, b) = jump_between(&stepped(up_fold - 20.0, up_fold + 20.0, Direction::Up));
    println!("up: fold {up_fold:.3} rpm, stepped sweep jumps between {a} and {b} rpm");
    assert!(up_fold >= a - 1e-6 && up_fold <= b + 1e-6);
    // The run-down must start on the upper branch: above the up fold only that branch exists.
    let down: Vec<(f64, f64)> = stepped(down_fold - 20.0, up_fold + 50.0, Direction::Down)
        .into_iter()
        .filter(|p| p.0 <= down_fold + 20.0)
        .collect();
    let (a, b) = jump_between(&down);
    println!("down: fold {down_fold:.3} rpm, stepped sweep jumps between {a} and {b} rpm");
    assert!(down_fold >= a - 1e-6 && down_fold <= b + 1e-6);
    // And the traced sweeps jump there too.
    let jumps = |d: Direction| -> Vec<f64> {
        r.jumps
            .iter()
            .filter(|j| j.direction == d)
            .map(|j| j.jump.from_speed_rpm)
            .collect()
    };
    println!(
        "up jumps {:?}, down jumps {:?}",
        jumps(Direction::Up),
        jumps(Direction::Down)
    );
    // 0.01 rpm: the tip of the fold may be a pair of folds a fraction of an rpm apart (a
    // grazing contact kinks the curve there); the sweep jumps at the outer one.
    assert!(jumps(Direction::Up)
        .iter()
        .any(|&s| (s - up_fold).abs() < 0.01));
    assert!(jumps(Direction::Down)
        .iter()
        .any(|&s| (s - down_fold).abs() < 0.01));
}

#[test]
fn narrow_resonance_is_resolved_not_clipped_by_the_grid() {
    // Kubo's motor torsional mode (543 Hz, zeta 0.005) meets the mesh frequency near 1 303
    // rpm: a peak a few rpm wide between the 50 rpm grid speeds.
    let loaded = case::load(Path::new("cases/kubo.toml"))
        .unwrap()
        .edit(|c| {
            c.analysis.speed_start_rpm = 1000.0;
            c.analysis.speed_stop_rpm = 2000.0;
        })
        .unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let r = run(&loaded, &model);
    let (speed, peak) = branch(&r, Direction::Up).max_dslr(0).unwrap();
    let grid_max = branch(&r, Direction::Up)
        .points
        .iter()
        .filter_map(|p| p.values().map(|v| v.meshes[0].dslr_max))
        .fold(0.0, f64::max);
    // Reference: a stepped sweep on a 0.05 rpm grid over the peak.
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.continuation.enabled = false;
    opts.continuation.stability = gearsim::case::StabilityMethod::None;
    opts.time_history_speeds_rpm.clear();
    opts.directions = vec![Direction::Up];
    opts.speeds_rpm = (0..=400).map(|i| 1295.0 + 0.05 * i as f64).collect();
    let fine = sweep::run(&model, &opts).unwrap();
    let (fine_speed, fine_peak) = fine.branches[0]
        .points
        .iter()
        .filter_map(|p| p.values().map(|v| (p.speed_rpm, v.meshes[0].dslr_max)))
        .fold((0.0, 0.0), |a, x| if x.1 > a.1 { x } else { a });
    println!("traced peak {peak:.5} at {speed:.2} rpm; 0.05 rpm sweep {fine_peak:.5} at {fine_speed:.2} rpm; 50 rpm grid max {grid_max:.5}");
    assert!((speed - fine_speed).abs() < 0.5);
    // The located peak is the vertex of the continuous curve: at least the fine grid's max,
    // within 1e-4 (the fine grid misses the vertex by at most 0.025 rpm).
    assert!(
        peak >= fine_peak - 1e-6 && peak - fine_peak < 1e-4,
        "{peak} vs {fine_peak}"
    );
    assert!(
        peak > grid_max + 0.01,
        "the 50 rpm grid clips the peak: {grid_max} vs {peak}"
    );
}

#[test]
fn impossible_continuation_settings_are_rejected_naming_the_field() {
    let text = std::fs::read_to_string("cases/light_pair.toml").unwrap();
    for (line, field) in [
        ("initial_step = -0.01", "analysis.continuation.initial_step"),
        (
            "predictor_error = 0.0",
            "analysis.continuation.predictor_error",
        ),
        ("min_step = 0.5", "analysis.continuation.min_step"),
        ("max_period = 3", "analysis.continuation.max_period"),
        (
            "max_speed_step = 2.0",
            "analysis.continuation.max_speed_step",
        ),
        (
            "participation_factor = -1.0",
            "analysis.continuation.participation_factor",
        ),
    ] {
        let case = format!("{text}\n[analysis.continuation]\n{line}\n");
        match case::parse(&case, Path::new("bad.toml")) {
            Err(gearsim::error::CaseError::Invalid { field: f, .. }) => {
                assert_eq!(f, field, "{line}")
            }
            other => panic!("{line}: expected an invalid-field error, got {other:?}"),
        }
    }
    // And a misspelt setting is an error, not a silent default.
    let case = format!("{text}\n[analysis.continuation]\nmax_stepp = 0.1\n");
    assert!(case::parse(&case, Path::new("bad.toml")).is_err());
}

#[test]
fn a_point_whose_solve_fails_is_a_reported_status_not_a_stop() {
    // One Newton iteration and no fallbacks cannot converge at the grid points: the sweep
    // still completes and says so per point.
    let (loaded, model) = light_pair(|c| {
        c.analysis.speed_start_rpm = 8000.0;
        c.analysis.speed_stop_rpm = 9000.0;
        c.analysis.speed_step_rpm = 100.0;
    });
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.time_history_speeds_rpm.clear();
    opts.solver = gearsim::hb::PointSolver::Newton(gearsim::hb::NewtonOptions {
        max_iterations: 1,
        homotopy: None,
        fixed_point: None,
        ..Default::default()
    });
    let r = sweep::run(&model, &opts).expect("the sweep completes");
    for b in &r.branches {
        assert_eq!(b.points.len(), 11);
        for p in &b.points {
            if !p.is_periodic() {
                assert_eq!(p.status(), PointStatus::NotConverged);
                assert!(p.values().is_none());
            }
        }
    }
}

#[test]
fn run_down_follows_the_branch_a_time_integrated_run_down_stays_on() {
    // cases/three_branches.toml: three stable period-1 solutions between the folds at about
    // 5 932 and 6 082 rpm. Leaving the upper branch at its fold, a physical run-down lands on
    // the middle branch; restarting from the linear solution lands on the lowest.
    let loaded = case::load(Path::new("cases/three_branches.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let r = run(&loaded, &model);
    // Three stable period-1 solutions at 6 000 rpm on the traced curve.
    let stable_at = |speed: f64| {
        r.curves
            .iter()
            .filter(|c| c.period == 1)
            .flat_map(|c| c.points.windows(2))
            .filter(|w| {
                (w[0].speed_rpm - speed) * (w[1].speed_rpm - speed) <= 0.0
                    && !w[0].is_unstable()
                    && !w[1].is_unstable()
            })
            .count()
    };
    assert_eq!(stable_at(6000.0), 3);
    let down = |s: f64| point(&r, Direction::Down, s).values().unwrap().meshes[0].dslr_max;
    // The time-integrated run-down: 6 200 -> 5 800 rpm in 50 rpm steps, the state carried,
    // from 6 200 rpm, above the folds, where the upper branch is the only solution.
    let speeds: Vec<f64> = (0..=8).map(|i| 5800.0 + 50.0 * i as f64).collect();
    let mut sim = sim_options();
    sim.start = Start::HarmonicBalance;
    let td = gearsim::sim::analysis::stepped_sweep(&model, "", &speeds, &[Direction::Down], &sim)
        .unwrap();
    println!("speed_rpm traced_down time_domain_down");
    for p in &td.branches[0].points {
        let s = p.summary.as_ref().unwrap();
        assert_eq!(
            s.periodicity,
            Periodicity::Period1,
            "at {} rpm",
            p.speed_rpm
        );
        let (hb, t) = (down(p.speed_rpm), s.meshes[0].dslr_max);
        println!("{} {hb:.4} {t:.4}", p.speed_rpm);
        // 1e-3: both on the same orbit (measured within 3e-4).
        assert!(
            (hb - t).abs() < 1e-3 * hb,
            "at {} rpm: traced {hb}, integrated {t}",
            p.speed_rpm
        );
    }
    // The middle branch at 5 900 rpm: above the lowest branch's DSLR by far.
    let mut stepped_opts = SweepOptions::from_analysis(&loaded.case().analysis);
    stepped_opts.continuation.enabled = false;
    stepped_opts.time_history_speeds_rpm.clear();
    let stepped = sweep::run(&model, &stepped_opts).unwrap();
    let lowest = point(&stepped, Direction::Down, 5900.0)
        .values()
        .unwrap()
        .meshes[0]
        .dslr_max;
    println!(
        "at 5900 rpm: traced run-down {:.4}, stepped sweep (linear restart) {lowest:.4}",
        down(5900.0)
    );
    assert!(down(5900.0) > lowest + 0.3);
    // And the run-down jumped at the upper branch's fold, to curve 0 (the same S-curve).
    assert!(r
        .jumps
        .iter()
        .any(|j| j.direction == Direction::Down && (j.jump.from_speed_rpm - 5931.7).abs() < 1.0));
}

/// Kubo's rig at module 2 with 0.1 mm backlash and zeta = 0.08 (the shipped tooth-separation
/// study, its variant b = 0.1 mm, zeta = 0.08), over 12 400-14 800 rpm: a finite-element model
/// on stiff bearings with a loss factor.
fn tooth_separation_variant(start: f64, stop: f64, step: f64) -> (LoadedCase, Model) {
    let study = gearsim::study::load(Path::new("cases/studies/tooth_separation.toml"))
        .expect("shipped study");
    let v = study
        .variants
        .iter()
        .find(|v| v.parameter_values == [0.1, 0.08])
        .expect("variant b = 0.1 mm, zeta = 0.08");
    let loaded = v
        .case
        .clone()
        .edit(|c| {
            c.analysis.speed_start_rpm = start;
            c.analysis.speed_stop_rpm = stop;
            c.analysis.speed_step_rpm = step;
        })
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    (loaded, model)
}

#[test]
fn no_stable_periodic_motion_is_reported_where_the_full_model_never_settles() {
    // Past a fold and between two Neimark-Sacker points the period-1 solution is unstable and
    // the teeth rattle onto the back flank. The sweep must say `not_periodic` there (with the
    // DSLR of its own reduced-model integration) and period-1 where the motion is period-1;
    // the full model (every dof, stiff bearings), integrated from the HB orbit, must agree.
    let (loaded, model) = tooth_separation_variant(12400.0, 14800.0, 600.0);
    let r = run(&loaded, &model);
    assert!(
        r.bifurcations
            .iter()
            .any(|b| b.kind == PointKind::NeimarkSacker && b.period == 1),
        "a Neimark-Sacker point: {:?}",
        r.bifurcations
    );
    let full = SimOptions {
        hysteresis: Hysteresis::EquivalentViscousPerMode,
        start: Start::HarmonicBalance,
        ..SimOptions::default()
    };
    // Period-1 side: the same DSLR (the loss factor enters the two as hysteretic and as its
    // per-mode viscous equivalent: 1 %).
    let p = point(&r, Direction::Up, 12400.0);
    assert_eq!(p.status(), PointStatus::Converged);
    assert_eq!(p.period(), Some(1));
    let hb = p.values().unwrap().meshes[0].dslr_max;
    let td = steady_response(&model, 12400.0, &full, None).expect("integrates");
    assert_eq!(td.summary.periodicity, Periodicity::Period1);
    let rel = (td.summary.meshes[0].dslr_max - hb).abs() / hb;
    println!(
        "12400 rpm: HB {hb:.4}, full-model TD {:.4} ({rel:.1e})",
        td.summary.meshes[0].dslr_max
    );
    assert!(
        rel < 1e-2,
        "12400 rpm: HB {hb} vs TD {}",
        td.summary.meshes[0].dslr_max
    );
    // Non-periodic side, on both sweeps.
    for d in [Direction::Up, Direction::Down] {
        let p = point(&r, d, 14200.0);
        assert_eq!(p.status(), PointStatus::NotPeriodic, "{d:?} 14200 rpm");
    }
    let sweep_td = point(&r, Direction::Up, 14200.0)
        .time_domain()
        .cloned()
        .unwrap();
    let td = steady_response(&model, 14200.0, &full, None).expect("integrates");
    println!(
        "14200 rpm: sweep (reduced model) DSLR {:.3}, full model {:.3}, {:?}",
        sweep_td.dslr_max[0], td.summary.meshes[0].dslr_max, td.summary.periodicity
    );
    assert_eq!(td.summary.periodicity, Periodicity::NotPeriodic);
    assert!(!td.summary.settled);
    // A non-periodic window's maximum is a statistic of the attractor, not a number to 1e-3:
    // the two integrations agree on its level.
    let rel = (td.summary.meshes[0].dslr_max - sweep_td.dslr_max[0]).abs() / sweep_td.dslr_max[0];
    assert!(
        rel < 0.1,
        "14200 rpm: DSLR {} vs {}",
        sweep_td.dslr_max[0],
        td.summary.meshes[0].dslr_max
    );
}

/// cases/helical_ste.toml's axial and tilting bearings have no damping, and the mode in which
/// both gears move alike along them is not damped by the mesh either: a pair of multipliers
/// stays on the unit circle at every speed (the verdict takes it as neutral). A period
/// doubling must still report the multiplier that crosses at -1, not that pair (which is as
/// large: it did before, 0.93 + 0.36i and 0.99 + 0.12i).
#[test]
fn a_bifurcation_reports_the_crossing_multiplier_beside_undamped_modes() {
    let loaded = case::load(Path::new("cases/helical_ste.toml")).expect("shipped case");
    let model = Model::from_case(&loaded).expect("model");
    let r = run(&loaded, &model);
    // The premise: the stable traced points all have their largest multiplier on the circle.
    let stable: Vec<f64> = r
        .curves
        .iter()
        .flat_map(|c| &c.points)
        .filter_map(|p| p.floquet.as_ref())
        .filter(|f| f.stable)
        .map(|f| f.max_modulus)
        .collect();
    assert!(stable.len() > 100, "{} stable points", stable.len());
    for m in &stable {
        assert!(
            (m - 1.0).abs() < 1e-10,
            "largest |mu| {m} on a stable point"
        );
    }
    let doublings: Vec<_> = r
        .bifurcations
        .iter()
        .filter(|b| b.kind == PointKind::PeriodDoubling)
        .collect();
    assert!(!doublings.is_empty(), "{:?}", r.bifurcations);
    for b in doublings {
        let (re, im) = b.multiplier.expect("multiplier at a located doubling");
        // The doubling is placed where the balance's period-2 problem bifurcates; the
        // monodromy's multiplier is -1 there to the truncation of the balance.
        assert!(
            (re + 1.0).abs() < 0.01 && im == 0.0,
            "period doubling at {} rpm reports {re} + {im}i",
            b.speed_rpm
        );
    }
    // Without the period-2 family the doubling is placed by the Floquet test alone: where
    // the verdict changes, |mu| = 1 + 1e-7 beside the neutral pair. (|mu| - 1 had no sign
    // change there, and the bracket's traced end points were reported as the doublings.)
    let loaded = loaded
        .edit(|c| c.analysis.continuation.max_period = 1)
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    let r = run(&loaded, &model);
    let traced: Vec<f64> = r.curves[0]
        .points
        .iter()
        .filter(|p| p.kind == PointKind::Regular)
        .map(|p| p.speed_rpm)
        .collect();
    let doublings: Vec<_> = r
        .bifurcations
        .iter()
        .filter(|b| b.kind == PointKind::PeriodDoubling)
        .collect();
    assert_eq!(doublings.len(), 2, "{:?}", r.bifurcations);
    for b in doublings {
        let (re, im) = b.multiplier.expect("multiplier at a located doubling");
        assert!(
            (re + 1.0 + STABILITY_MARGIN).abs() < 1e-8 && im == 0.0,
            "period doubling at {} rpm reports {re} + {im}i",
            b.speed_rpm
        );
        assert!(
            traced.iter().all(|&s| (s - b.speed_rpm).abs() > 1e-6),
            "the doubling at {} rpm is a traced point, not located",
            b.speed_rpm
        );
    }
}

/// The traced sweep does the same arithmetic on any number of threads: the analyses of the
/// traced points run beside the trace, the stability model beside the first condensation,
/// and every result is taken up in the curve's order. On light_pair (folds, stability
/// changes, a period-doubling range and its period-2 curve) the whole result, every curve
/// point with its Floquet multipliers and every grid point, is the same to the bit on one
/// thread and on two (its `Debug` text prints each number to its last bit).
#[test]
fn traced_sweep_is_the_same_to_the_bit_on_one_and_two_threads() {
    let (loaded, model) = light_pair(|_| {});
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        pool.install(|| run(&loaded, &model))
    };
    let (one, two) = (on(1), on(2));
    assert!(
        one.curves.iter().any(|c| c.period == 2),
        "the case traces a period-2 curve"
    );
    assert!(one
        .curves
        .iter()
        .flat_map(|c| &c.points)
        .all(|p| p.floquet.is_some()));
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
}
