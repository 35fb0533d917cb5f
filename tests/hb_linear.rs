//! b = 0 (linear mesh): the harmonic balance must return the linear solution p_lin exactly
//! (to round-off), i.e. the exact superposition of the single-harmonic responses
//! p_lin_k = alpha_k f_k that the lead assembles, in one Newton step from any start.

mod hb_common;

use gearsim::hb::{
    solve_point, solve_point_describing, DescribingOptions, HarmonicProblem, MeshLaw,
    NewtonOptions, NonlinearElement, PointStatus, Workspace,
};
use hb_common::OneDof;
use num_complex::Complex64;

fn max_rel_diff(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn zero_backlash_one_mesh_is_the_linear_solution_in_one_newton_step() {
    let sys = OneDof {
        half_backlash_m: 0.0,
        ..OneDof::light_damped_jump()
    };
    let wn = sys.natural_frequency_rad_s();
    for &ratio in &[0.3, 0.5, 0.93, 1.0, 1.7] {
        let problem = sys.problem(ratio * wn, 15);
        let mut ws = Workspace::new(&problem);
        let p_lin = problem.linear_coeffs();
        // From the default start (the permanent-contact solution, = p_lin for b = 0):
        // already converged, zero steps.
        let sol = solve_point(&problem, None, &NewtonOptions::default(), &mut ws).unwrap();
        assert!(matches!(
            sol.status,
            PointStatus::Converged { iterations: 0, .. }
        ));
        assert_eq!(sol.coeffs, p_lin);
        // From zero: J = I exactly (g = 0, dg/dp = 0), so one step lands on p_lin.
        let zero = vec![0.0; p_lin.len()];
        let sol = solve_point(&problem, Some(&zero), &NewtonOptions::default(), &mut ws).unwrap();
        assert!(
            matches!(sol.status, PointStatus::Converged { iterations: 1, .. }),
            "{:?}",
            sol.status
        );
        // x = 0 + (p_lin - 0): one subtraction per entry, exact to 1 ulp.
        assert!(max_rel_diff(&sol.coeffs, &p_lin) <= 1e-15);
        // The thesis method: nu = 0 everywhere, the quasi-linear systems are the linear ones.
        let df = solve_point_describing(
            &problem,
            Some(&zero),
            &DescribingOptions::default(),
            &mut ws,
        )
        .unwrap();
        assert!(df.status.is_converged());
        assert!(max_rel_diff(&df.coeffs, &p_lin) <= 1e-14);
    }
}

/// Deterministic pseudo-random numbers in [-1, 1) (no rand crate in the allowed set).
fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn zero_backlash_coupled_meshes_are_the_linear_solution() {
    // m = 3 meshes, fully coupled complex receptances: still exactly linear when b = 0.
    let m = 3;
    let h = 6;
    let mut seed = 7u64;
    let mut receptance = Vec::new();
    let mut linear = Vec::new();
    for k in 0..=h {
        let mut a = Vec::new();
        for _ in 0..m * m {
            let im = if k == 0 { 0.0 } else { lcg(&mut seed) };
            a.push(Complex64::new(lcg(&mut seed), im) * 1e-8);
        }
        receptance.push(a);
        let mut p = Vec::new();
        for _ in 0..m {
            let im = if k == 0 { 0.0 } else { lcg(&mut seed) };
            p.push(Complex64::new(lcg(&mut seed), im) * 1e-5);
        }
        linear.push(p);
    }
    let laws = vec![
        MeshLaw::DeadZone {
            stiffness_n_per_m: 1e8,
            half_backlash_m: 0.0,
        },
        MeshLaw::Linear {
            stiffness_n_per_m: 3e8,
        },
        MeshLaw::DeadZone {
            stiffness_n_per_m: 5e7,
            half_backlash_m: 0.0,
        },
    ];
    let problem = HarmonicProblem::new(
        h,
        NonlinearElement::meshes(&laws, &[10.0, 20.0, 30.0]),
        2000.0,
        receptance,
        linear,
    )
    .unwrap();
    let mut ws = Workspace::new(&problem);
    let p_lin = problem.linear_coeffs();
    let zero = vec![0.0; p_lin.len()];
    let sol = solve_point(&problem, Some(&zero), &NewtonOptions::default(), &mut ws).unwrap();
    assert!(
        matches!(sol.status, PointStatus::Converged { iterations: 1, .. }),
        "{:?}",
        sol.status
    );
    assert!(max_rel_diff(&sol.coeffs, &p_lin) <= 1e-15);
}

#[test]
fn malformed_problems_are_errors_not_panics() {
    let sys = OneDof::light_damped_jump();
    let good = sys.problem(1e4, 5);
    let mut ws = Workspace::new(&good);
    let n = good.unknown_count();
    let (mut r, x) = (vec![0.0; n], good.linear_coeffs());
    let mut bad = good.clone();
    bad.time_samples = 8;
    assert!(bad.residual(&x, &mut r, None, &mut ws).is_err());
    let mut bad = good.clone();
    bad.receptance.pop();
    assert!(bad.residual(&x, &mut r, None, &mut ws).is_err());
    assert!(solve_point(&bad, None, &NewtonOptions::default(), &mut ws).is_err());
    let mut bad = good.clone();
    bad.linear_response[0][0].im = 1e-3;
    assert!(bad.validate().is_err());
    let mut bad = good.clone();
    bad.receptance[2][0].re = f64::NAN;
    assert!(solve_point(&bad, None, &NewtonOptions::default(), &mut ws).is_err());
    assert!(good.residual(&x[1..], &mut r, None, &mut ws).is_err());
    let nan = vec![f64::NAN; n];
    assert!(solve_point(&good, Some(&nan), &NewtonOptions::default(), &mut ws).is_err());
}
