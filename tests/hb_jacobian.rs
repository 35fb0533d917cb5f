//! The AFT Jacobian (Toeplitz-plus-Hankel from the harmonics of dg/dp) against central
//! finite differences of the residual, for random coefficients whose p(t) crosses both
//! edges of the gap, one mesh and three coupled meshes.
//!
//! Why central differences are exact here: on the N sampled points the residual is
//! piecewise LINEAR in the coefficients (g is piecewise linear in p, p is linear in the
//! coefficients), so a central difference is exact up to round-off unless a sample crosses
//! a kink p = +-b within the step. With step h = 1e-6 b the chance of that is ~ 4 N h / (3 b)
//! per column (~1e-3) and the pseudo-random coefficients below are fixed, so the test is
//! deterministic; round-off is eps |r| / h ~ 1e-10 relative to |J| ~ 1.

use gearsim::hb::{HarmonicProblem, MeshLaw, NonlinearElement, Workspace};
use num_complex::Complex64;

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

fn random_problem(m: usize, h: usize, seed: &mut u64) -> HarmonicProblem {
    let mut receptance = Vec::new();
    let mut linear = Vec::new();
    for k in 0..=h {
        let mut a = Vec::new();
        for i in 0..m * m {
            let im = if k == 0 { 0.0 } else { lcg(seed) };
            // Diagonal-dominant, O(1/k_h) like a real condensed receptance.
            let d = if i % (m + 1) == 0 { 1.0 } else { 0.3 };
            a.push(Complex64::new(d + 0.5 * lcg(seed), 0.5 * im) * 1e-8);
        }
        receptance.push(a);
        let mut p = Vec::new();
        for _ in 0..m {
            let im = if k == 0 { 0.0 } else { lcg(seed) };
            p.push(Complex64::new(lcg(seed), im) * 1e-5);
        }
        linear.push(p);
    }
    let laws: Vec<MeshLaw> = (0..m)
        .map(|j| MeshLaw::DeadZone {
            stiffness_n_per_m: 1e8 * (1.0 + j as f64),
            half_backlash_m: 1e-5 * (1.0 + 0.5 * j as f64),
        })
        .collect();
    HarmonicProblem::new(
        h,
        NonlinearElement::meshes(&laws, &vec![50.0; m]),
        1500.0,
        receptance,
        linear,
    )
    .unwrap()
}

/// Coefficients with p_j(t) = b_j (0.2 + 1.3 cos wt) + small random harmonics: p spans
/// about [-1.1 b, 1.5 b], crossing both edges of the gap.
fn crossing_coeffs(problem: &HarmonicProblem, seed: &mut u64) -> Vec<f64> {
    let h = problem.harmonics;
    let nh = 2 * h + 1;
    let mut c = vec![0.0; problem.unknown_count()];
    for (j, law) in problem.meshes().map(|mesh| mesh.law()).enumerate() {
        let b = law.half_backlash_m();
        c[j * nh] = 0.2 * b;
        c[j * nh + 1] = 1.3 * b;
        for i in 2..nh {
            c[j * nh + i] = 0.05 * b * lcg(seed);
        }
    }
    c
}

fn check(m: usize, h: usize, seed: u64) {
    let mut seed = seed;
    let problem = random_problem(m, h, &mut seed);
    let x = crossing_coeffs(&problem, &mut seed);
    // Confirm the premise: p crosses +b and -b for every mesh.
    for j in 0..m {
        let hist = gearsim::hb::time_history(&problem, &x, j, problem.time_samples).unwrap();
        let b = problem.mesh(j).unwrap().law().half_backlash_m();
        let (lo, hi) = hist
            .relative_displacement_m
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, u), &p| (l.min(p), u.max(p)));
        assert!(lo < -b && hi > b, "mesh {j}: p in [{lo}, {hi}], b = {b}");
    }
    let n = problem.unknown_count();
    let mut ws = Workspace::new(&problem);
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    problem
        .residual(&x, &mut r, Some(&mut jac), &mut ws)
        .unwrap();
    let jmax = jac.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let mut rp = vec![0.0; n];
    let mut rm = vec![0.0; n];
    let mut worst = 0.0f64;
    for col in 0..n {
        let step = 1e-6
            * problem
                .mesh(col / (2 * h + 1))
                .unwrap()
                .law()
                .half_backlash_m();
        let mut xp = x.clone();
        let mut xm = x.clone();
        xp[col] += step;
        xm[col] -= step;
        problem.residual(&xp, &mut rp, None, &mut ws).unwrap();
        problem.residual(&xm, &mut rm, None, &mut ws).unwrap();
        for row in 0..n {
            let fd = (rp[row] - rm[row]) / (2.0 * step);
            worst = worst.max((fd - jac[row * n + col]).abs());
        }
    }
    // Round-off bound of the comment at the top, with a factor 100 of margin.
    assert!(
        worst <= 1e-8 * jmax,
        "m = {m}: worst |J - J_fd| = {worst:e}, max |J| = {jmax:e}"
    );
    // And the Jacobian is not trivially the identity: the dead zone contributes.
    let off_identity = (0..n * n)
        .map(|i| (jac[i] - if i % (n + 1) == 0 { 1.0 } else { 0.0 }).abs())
        .fold(0.0, f64::max);
    assert!(off_identity > 0.1, "dG/dP part is only {off_identity:e}");
}

#[test]
fn aft_jacobian_matches_central_differences_one_mesh() {
    check(1, 10, 11);
    check(1, 20, 12);
}

#[test]
fn aft_jacobian_matches_central_differences_coupled_meshes() {
    check(3, 7, 13);
}
