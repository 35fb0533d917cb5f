//! Physics tests on the 1-dof gear pair with backlash (tests/hb_common):
//! mean force = static load, the softening jump with hysteresis between up and down
//! sweeps, harmonic balance against a time-domain RK4 integration of the same model, the
//! thesis method against Newton, and non-convergence reported as a value.

mod hb_common;

use std::convert::Infallible;

use gearsim::hb::{
    follow_branch, solve_independent_at, solve_point, solve_point_describing, summarize_mesh,
    time_history, BranchOptions, BranchPoint, ContactRegime, DescribingOptions, HarmonicProblem,
    HomotopyOptions, NewtonOptions, NotConvergedReason, PointSolver, PointStatus, Workspace,
};
use hb_common::{initial_state, OneDof};

fn speeds(sys: &OneDof, from: f64, to: f64, count: usize) -> Vec<f64> {
    let wn = sys.natural_frequency_rad_s();
    (0..count)
        .map(|i| wn * (from + (to - from) * i as f64 / (count - 1) as f64))
        .collect()
}

fn dslr_max(sys: &OneDof, problem: &HarmonicProblem, coeffs: &[f64]) -> f64 {
    let hist = time_history(problem, coeffs, 0, 4096).unwrap();
    summarize_mesh(&hist, &sys.law(), sys.static_load_n)
        .unwrap()
        .dslr_max
}

#[test]
fn mean_mesh_force_equals_static_load() {
    let sys = OneDof::light_damped_jump();
    let wn = sys.natural_frequency_rad_s();
    // 1e-11: tighter than the default, still above the round-off floor of the residual
    // (~2e-12 measured at w/wn = 0.95).
    let opts = NewtonOptions {
        relative_tolerance: 1e-11,
        ..NewtonOptions::default()
    };
    let mut separated = 0;
    for &ratio in &[0.5, 0.7, 0.95, 1.0, 1.05, 1.3] {
        let problem = sys.problem(ratio * wn, 15);
        let mut ws = Workspace::new(&problem);
        let sol = solve_point(&problem, None, &opts, &mut ws).unwrap();
        assert!(sol.status.is_converged(), "{ratio}: {:?}", sol.status);
        // mean(k f_b) = k P_0 + G_0 = W exactly at R_0 = 0 (G_0 the exact mean of the
        // correction force); |R_0| <= 1e-11 s with s ~ 10 W/k bounds the error by ~1e-10 W.
        let g = problem.correction_harmonics(&sol.coeffs).unwrap();
        let mean = sys.stiffness_n_per_m * sol.coeffs[0] + g[0][0].re;
        assert!(
            (mean / sys.static_load_n - 1.0).abs() < 1e-9,
            "{ratio}: mean F = {mean} N"
        );
        let hist = time_history(&problem, &sol.coeffs, 0, problem.time_samples).unwrap();
        let s = summarize_mesh(&hist, &sys.law(), sys.static_load_n).unwrap();
        if s.regime != ContactRegime::NoImpact {
            separated += 1;
        }
    }
    // The statement is only interesting where the teeth separate.
    assert!(separated >= 3, "only {separated} points with separation");
}

struct Sweeps {
    ratios: Vec<f64>,
    up: Vec<BranchPoint>,
    down: Vec<BranchPoint>,
    dslr_up: Vec<f64>,
    dslr_down: Vec<f64>,
}

fn sweeps(sys: &OneDof, h: usize, from: f64, to: f64, count: usize) -> Sweeps {
    let up_speeds = speeds(sys, from, to, count);
    let down_speeds: Vec<f64> = up_speeds.iter().rev().copied().collect();
    let solver = PointSolver::Newton(NewtonOptions::default());
    let problem_at = |w: f64| -> Result<HarmonicProblem, Infallible> { Ok(sys.problem(w, h)) };
    let up = follow_branch(&up_speeds, problem_at, &solver, &BranchOptions::default()).unwrap();
    let mut down =
        follow_branch(&down_speeds, problem_at, &solver, &BranchOptions::default()).unwrap();
    down.reverse();
    let d = |pts: &[BranchPoint]| -> Vec<f64> {
        pts.iter()
            .map(|p| dslr_max(sys, &sys.problem(p.parameter, h), &p.solution.coeffs))
            .collect()
    };
    let wn = sys.natural_frequency_rad_s();
    Sweeps {
        ratios: up_speeds.iter().map(|w| w / wn).collect(),
        dslr_up: d(&up),
        dslr_down: d(&down),
        up,
        down,
    }
}

#[test]
fn up_and_down_sweeps_jump_with_hysteresis_and_agree_outside_it() {
    let sys = OneDof::light_damped_jump();
    let s = sweeps(&sys, 15, 0.7, 1.2, 51);
    for (i, r) in s.ratios.iter().enumerate() {
        assert!(s.up[i].solution.status.is_converged(), "up {r}");
        assert!(s.down[i].solution.status.is_converged(), "down {r}");
        println!(
            "w/wn {r:.3}  up DSLR {:.4} ({} it, {:?}, homotopy {})  down DSLR {:.4} ({} it, {:?}, homotopy {})",
            s.dslr_up[i],
            s.up[i].total_iterations,
            s.up[i].start,
            s.up[i].solution.homotopy_steps,
            s.dslr_down[i],
            s.down[i].total_iterations,
            s.down[i].start,
            s.down[i].solution.homotopy_steps
        );
    }
    // Hysteresis: the up sweep stays on the low branch and the down sweep on the resonant
    // branch over a range of speeds; the branches differ there by a DSLR of order 1.
    let differ: Vec<f64> = (0..s.ratios.len())
        .filter(|&i| (s.dslr_up[i] - s.dslr_down[i]).abs() > 0.3)
        .map(|i| s.ratios[i])
        .collect();
    println!("hysteresis at w/wn = {differ:?}");
    assert!(differ.len() >= 8, "hysteresis range too small: {differ:?}");
    // It is one contiguous range (one jump up, one jump down).
    for pair in differ.windows(2) {
        assert!(
            pair[1] - pair[0] < 0.011,
            "hysteresis range not contiguous: {differ:?}"
        );
    }
    // The down sweep is the upper branch there.
    for i in 0..s.ratios.len() {
        if differ.contains(&s.ratios[i]) {
            assert!(s.dslr_down[i] > s.dslr_up[i]);
        } else {
            // Outside the range both sweeps find the same unique solution: same DSLR to the
            // solver tolerance (1e-10 relative on the coefficients).
            assert!(
                (s.dslr_up[i] - s.dslr_down[i]).abs() < 1e-7,
                "w/wn {}: {} vs {}",
                s.ratios[i],
                s.dslr_up[i],
                s.dslr_down[i]
            );
        }
    }
    // Both ends of the sweep are outside the range.
    assert!(!differ.contains(&s.ratios[0]) && !differ.contains(&s.ratios[50]));
}

#[test]
fn harmonic_balance_matches_time_integration_on_both_branches() {
    let sys = OneDof::light_damped_jump();
    let h = 20;
    // Up sweep to 0.92 (low branch) and down sweep to 0.80 (resonant branch).
    let s = sweeps(&sys, h, 0.80, 1.0, 21);
    let wn = sys.natural_frequency_rad_s();
    let mut checked = Vec::new();
    for &target in &[0.82, 0.88, 0.92, 0.95, 1.0] {
        let i = s
            .ratios
            .iter()
            .position(|r| (r - target).abs() < 1e-9)
            .unwrap();
        for (branch, point) in [("up", &s.up[i]), ("down", &s.down[i])] {
            assert!(point.solution.status.is_converged());
            let w = target * wn;
            let problem = sys.problem(w, h);
            let hist = time_history(&problem, &point.solution.coeffs, 0, 4096).unwrap();
            let summary = summarize_mesh(&hist, &sys.law(), sys.static_load_n).unwrap();
            // Start from the HB state, perturbed by 1 % of the displacement, so that the
            // integration has to be attracted back to that branch.
            let (p0, v0) = initial_state(&point.solution.coeffs, w);
            let (last, ends) = sys.integrate(w, p0 * 1.01, v0, 300, 2000, 3);
            // Period-1 steady state: states one period apart agree (300 periods of
            // decay at zeta = 0.03 leave e^-56 of the transient).
            let ptp = summary.displacement_peak_to_peak_m;
            for pair in ends.windows(2) {
                assert!(
                    (pair[1].0 - pair[0].0).abs() < 1e-6 * ptp,
                    "{target} {branch}: not period-1"
                );
            }
            let f_max = last
                .iter()
                .map(|&(_, p, v)| sys.force(p, v))
                .fold(f64::MIN, f64::max);
            let p_min = last.iter().map(|&(_, p, _)| p).fold(f64::MAX, f64::min);
            let rel = f_max / (summary.dslr_max * sys.static_load_n) - 1.0;
            println!(
                "w/wn {target} {branch}: DSLR HB {:.5}  time domain {:.5}  rel {rel:+.2e}  {:?}",
                summary.dslr_max,
                f_max / sys.static_load_n,
                summary.regime
            );
            // Required: 1 %. Measured ~3e-5 (H = 20, RK4 with 2000 steps per period); 1e-3
            // still leaves a factor 30 for the RK4 error at the contact kinks.
            assert!(rel.abs() < 1e-3, "{target} {branch}: rel {rel:e}");
            // The time integration sees the same regime as the HB solution.
            let b = sys.half_backlash_m;
            assert_eq!(p_min > b, summary.regime == ContactRegime::NoImpact);
            checked.push((target, branch, summary.regime));
        }
    }
    // Points on two distinct branches at 0.82 and 0.88, with separation on the upper one.
    for &t in &[0.82, 0.88] {
        let regimes: Vec<_> = checked.iter().filter(|c| c.0 == t).map(|c| c.2).collect();
        assert_eq!(
            regimes,
            vec![ContactRegime::NoImpact, ContactRegime::SingleSided],
            "w/wn {t}"
        );
    }
}

#[test]
fn newton_and_describing_function_agree_where_both_converge() {
    let sys = OneDof::light_damped_jump();
    let h = 15;
    let ws_list = speeds(&sys, 0.5, 1.3, 33);
    let wn = sys.natural_frequency_rad_s();
    let problem_at = |w: f64| -> Result<HarmonicProblem, Infallible> { Ok(sys.problem(w, h)) };
    let newton = solve_independent_at(
        &ws_list,
        problem_at,
        &PointSolver::Newton(NewtonOptions::default()),
    );
    let df_opts = DescribingOptions {
        rms_tolerance: 1e-9,
        max_iterations: 5000,
        ..DescribingOptions::default()
    };
    let df = solve_independent_at(
        &ws_list,
        problem_at,
        &PointSolver::DescribingFunction(df_opts),
    );
    let mut df_failures = Vec::new();
    let mut compared = 0;
    for i in 0..ws_list.len() {
        let n = newton[i].as_ref().unwrap();
        let d = df[i].as_ref().unwrap();
        // Newton converges wherever the fixed point does (and everywhere here).
        assert!(
            n.status.is_converged(),
            "Newton failed at {}",
            ws_list[i] / wn
        );
        if !d.status.is_converged() {
            df_failures.push(ws_list[i] / wn);
            continue;
        }
        let s = sys.problem(ws_list[i], h).reference_scale_m();
        let diff = n
            .coeffs
            .iter()
            .zip(d.coeffs.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / s;
        // The fixed point stops on an update of 1e-9 relative; its distance to the true
        // solution is that times 1 / (1 - contraction rate), measured up to ~1e-8 here.
        assert!(diff < 1e-6, "w/wn {}: difference {diff:e}", ws_list[i] / wn);
        compared += 1;
    }
    println!("describing function failed at w/wn = {df_failures:?}; compared {compared}");
    assert!(compared >= 30);
}

#[test]
fn describing_function_is_slow_at_the_superharmonic_resonance_where_newton_is_fast() {
    // Backlash as large as the static deflection, STE amplitude as large too: at the
    // second-harmonic resonance (w ~ wn / 2) the relaxed fixed point contracts slowly. (With
    // the sampled dead zone of earlier versions it did not converge at all here; with the
    // exact harmonics it does, in hundreds of sweeps where Newton needs a handful of steps.)
    let sys = OneDof {
        half_backlash_m: 1e-5,
        ste_amplitude_m: 1e-5,
        ..OneDof::light_damped_jump()
    };
    let problem = sys.problem(0.516 * sys.natural_frequency_rad_s(), 15);
    let mut ws = Workspace::new(&problem);
    let df = solve_point_describing(
        &problem,
        None,
        &DescribingOptions {
            rms_tolerance: 1e-8,
            max_iterations: 5000,
            ..DescribingOptions::default()
        },
        &mut ws,
    )
    .unwrap();
    let newton = solve_point(&problem, None, &NewtonOptions::default(), &mut ws).unwrap();
    assert!(newton.status.is_converged(), "{:?}", newton.status);
    println!("DF: {:?}\nNewton: {:?}", df.status, newton.status);
    // Newton's answer is a genuine solution: the true HB residual is at tolerance.
    assert!(newton.status.relative_residual() <= 1e-10);
    // Ten times the iterations at least (measured: 243 fixed-point sweeps against 6 steps).
    assert!(
        df.status.iterations() >= 10 * newton.status.iterations(),
        "DF {:?} vs Newton {:?}",
        df.status,
        newton.status
    );
}

#[test]
fn non_convergence_is_a_value_not_a_number() {
    let sys = OneDof::light_damped_jump();
    // Just past the end of the low branch: from the linear start damped Newton stalls on
    // the ghost of the fold.
    let problem = sys.problem(0.93 * sys.natural_frequency_rad_s(), 15);
    let mut ws = Workspace::new(&problem);
    let one_step = NewtonOptions {
        max_iterations: 1,
        homotopy: None,
        fixed_point: None,
        ..NewtonOptions::default()
    };
    let sol = solve_point(&problem, None, &one_step, &mut ws).unwrap();
    match sol.status {
        PointStatus::NotConverged {
            iterations,
            relative_residual,
            reason,
        } => {
            assert_eq!(iterations, 1);
            assert_eq!(reason, NotConvergedReason::MaxIterations);
            assert!(relative_residual > 1e-10);
        }
        s => panic!("reported {s:?}"),
    }
    // Without the fallbacks, damped Newton with a generous budget still fails here...
    let no_homotopy = NewtonOptions {
        homotopy: None,
        fixed_point: None,
        ..NewtonOptions::default()
    };
    let sol = solve_point(&problem, None, &no_homotopy, &mut ws).unwrap();
    assert!(!sol.status.is_converged(), "{:?}", sol.status);
    // ...a homotopy cut to one step fails too, and says so...
    let short = NewtonOptions {
        homotopy: Some(HomotopyOptions {
            max_steps: 1,
            ..HomotopyOptions::default()
        }),
        fixed_point: None,
        ..NewtonOptions::default()
    };
    let sol = solve_point(&problem, None, &short, &mut ws).unwrap();
    assert!(!sol.status.is_converged(), "{:?}", sol.status);
    // ...and the default solver gets there.
    let sol = solve_point(&problem, None, &NewtonOptions::default(), &mut ws).unwrap();
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    assert!(sol.homotopy_steps > 0);
    // The thesis method with one sweep is not converged either.
    let df = solve_point_describing(
        &problem,
        None,
        &DescribingOptions {
            max_iterations: 1,
            ..DescribingOptions::default()
        },
        &mut ws,
    )
    .unwrap();
    assert!(!df.status.is_converged(), "{:?}", df.status);
    // In a branch, failed points are marked and do not seed the next point.
    let speeds = speeds(&sys, 0.90, 0.96, 4);
    let problem_at = |w: f64| -> Result<HarmonicProblem, Infallible> { Ok(sys.problem(w, 15)) };
    let pts = follow_branch(
        &speeds,
        problem_at,
        &PointSolver::Newton(one_step),
        &BranchOptions {
            max_subdivisions: 1,
            ..BranchOptions::default()
        },
    )
    .unwrap();
    assert!(pts
        .iter()
        .any(|p| !p.solution.status.is_converged() && p.start == gearsim::hb::StartGuess::Failed));
}

#[test]
fn branch_rejects_non_monotonic_speeds_and_passes_builder_errors() {
    let sys = OneDof::light_damped_jump();
    let solver = PointSolver::default();
    let ok = |w: f64| -> Result<HarmonicProblem, Infallible> { Ok(sys.problem(w, 5)) };
    let err = follow_branch(
        &[1e4, 1.1e4, 1.05e4],
        ok,
        &solver,
        &BranchOptions::default(),
    );
    assert!(matches!(
        err,
        Err(gearsim::hb::BranchError::NotMonotonic { index: 2, .. })
    ));
    #[derive(Debug, thiserror::Error)]
    #[error("no model at {0} rad/s")]
    struct NoModel(f64);
    let failing = |w: f64| -> Result<HarmonicProblem, NoModel> {
        if w > 1.05e4 {
            Err(NoModel(w))
        } else {
            Ok(sys.problem(w, 5))
        }
    };
    let err = follow_branch(&[1e4, 1.1e4], failing, &solver, &BranchOptions::default());
    assert!(matches!(
        err,
        Err(gearsim::hb::BranchError::Problem { parameter, .. }) if parameter == 1.1e4
    ));
}

#[test]
fn independent_points_in_parallel_keep_input_order() {
    let sys = OneDof::light_damped_jump();
    let list = speeds(&sys, 0.6, 1.3, 15);
    let problems: Vec<HarmonicProblem> = list.iter().map(|&w| sys.problem(w, 10)).collect();
    let solver = PointSolver::Newton(NewtonOptions::default());
    let parallel = gearsim::hb::solve_independent(&problems, &solver);
    for (problem, result) in problems.iter().zip(parallel.iter()) {
        let mut ws = Workspace::new(problem);
        let sequential = solve_point(problem, None, &NewtonOptions::default(), &mut ws).unwrap();
        // Same inputs, same operations: bit-identical.
        assert_eq!(result.as_ref().unwrap(), &sequential);
    }
}

#[test]
fn newton_fallbacks_cover_each_other() {
    // zeta = 0.02, just past the end of the low branch: damped Newton stalls on the ghost
    // of the fold, and the amplitude homotopy's path is folded back by a kink of the dead
    // zone and runs off to negative excitation; the relaxed fixed point then gets there,
    // and Newton polishes its result.
    let sys = OneDof {
        damping_ratio: 0.02,
        ..OneDof::light_damped_jump()
    };
    let problem = sys.problem(0.94 * sys.natural_frequency_rad_s(), 15);
    let mut ws = Workspace::new(&problem);
    let without = NewtonOptions {
        fixed_point: None,
        ..NewtonOptions::default()
    };
    let sol = solve_point(&problem, None, &without, &mut ws).unwrap();
    assert!(!sol.status.is_converged(), "{:?}", sol.status);
    assert!(sol.homotopy_steps > 0);
    let sol = solve_point(&problem, None, &NewtonOptions::default(), &mut ws).unwrap();
    assert!(sol.status.is_converged(), "{:?}", sol.status);
    assert!(sol.fixed_point_iterations > 0);
    assert!(sol.status.relative_residual() <= 1e-10);
    println!(
        "{:?}, homotopy steps {}, fixed-point sweeps {}",
        sol.status, sol.homotopy_steps, sol.fixed_point_iterations
    );
}
