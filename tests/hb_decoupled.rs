//! m = 2 meshes with a diagonal receptance are two independent gear pairs: the coupled
//! solve must reproduce the two m = 1 solutions (the mesh-major layout, the block-diagonal
//! dG/dP and the m x m systems of both methods are exercised).

mod hb_common;

use gearsim::hb::{
    solve_point, solve_point_describing, DescribingOptions, HarmonicProblem, NewtonOptions,
    NonlinearElement, Workspace,
};
use hb_common::OneDof;
use num_complex::Complex64;

fn pair() -> (OneDof, OneDof) {
    let a = OneDof::light_damped_jump();
    let b = OneDof {
        mass_kg: 0.6,
        stiffness_n_per_m: 2.0e8,
        damping_ratio: 0.05,
        half_backlash_m: 2.0e-5,
        static_load_n: 1500.0,
        ste_amplitude_m: 5.0e-6,
        contact_ratio: 1.4,
        ste_harmonics: 4,
    };
    (a, b)
}

fn combined(a: &HarmonicProblem, b: &HarmonicProblem) -> HarmonicProblem {
    let zero = Complex64::new(0.0, 0.0);
    let receptance = (0..=a.harmonics)
        .map(|k| vec![a.receptance[k][0], zero, zero, b.receptance[k][0]])
        .collect();
    let linear = (0..=a.harmonics)
        .map(|k| vec![a.linear_response[k][0], b.linear_response[k][0]])
        .collect();
    HarmonicProblem::new(
        a.harmonics,
        vec![a.elements[0].clone(), {
            // b's mesh moves to coordinate 1.
            let mut mesh = b.mesh(0).unwrap().clone();
            mesh.coordinate = 1;
            NonlinearElement::Mesh(mesh)
        }],
        a.fundamental_rad_s,
        receptance,
        linear,
    )
    .unwrap()
}

#[test]
fn diagonal_two_mesh_problem_equals_two_single_mesh_solutions() {
    let (sa, sb) = pair();
    let h = 12;
    let nh = 2 * h + 1;
    let tight = NewtonOptions {
        relative_tolerance: 1e-11,
        ..NewtonOptions::default()
    };
    let df_opts = DescribingOptions {
        rms_tolerance: 1e-10,
        ..DescribingOptions::default()
    };
    // Speeds where both pairs separate and each has one solution.
    for &w in &[0.97e4, 1.0e4, 1.05e4] {
        let pa = sa.problem(w, h);
        let pb = sb.problem(w, h);
        let pc = combined(&pa, &pb);
        let mut ws = Workspace::new(&pc);
        let sol_a = solve_point(&pa, None, &tight, &mut ws).unwrap();
        let sol_b = solve_point(&pb, None, &tight, &mut ws).unwrap();
        let sol_c = solve_point(&pc, None, &tight, &mut ws).unwrap();
        assert!(sol_a.status.is_converged() && sol_b.status.is_converged());
        assert!(sol_c.status.is_converged(), "{:?}", sol_c.status);
        // Each mesh's block vs its own problem: both solves stop at 1e-11 of their own
        // scale, so they agree to ~1e-10 of the larger scale.
        let scale = pa.reference_scale_m().max(pb.reference_scale_m());
        for c in 0..nh {
            assert!((sol_c.coeffs[c] - sol_a.coeffs[c]).abs() < 1e-9 * scale);
            assert!((sol_c.coeffs[nh + c] - sol_b.coeffs[c]).abs() < 1e-9 * scale);
        }
        // The premise: mesh a loses contact somewhere (otherwise the test is linear).
        let hist = gearsim::hb::time_history(&pc, &sol_c.coeffs, 0, 512).unwrap();
        let pmin = hist
            .relative_displacement_m
            .iter()
            .fold(f64::MAX, |a, &b| a.min(b));
        assert!(pmin < sa.half_backlash_m, "w = {w}: no separation");
        // The describing-function method on the coupled problem, likewise.
        let df_a = solve_point_describing(&pa, None, &df_opts, &mut ws).unwrap();
        let df_b = solve_point_describing(&pb, None, &df_opts, &mut ws).unwrap();
        let df_c = solve_point_describing(&pc, None, &df_opts, &mut ws).unwrap();
        assert!(df_a.status.is_converged() && df_b.status.is_converged());
        assert!(df_c.status.is_converged(), "{:?}", df_c.status);
        // Fixed-point stop at 1e-10 relative update: agreement to ~1e-8 of the scale.
        for c in 0..nh {
            assert!((df_c.coeffs[c] - df_a.coeffs[c]).abs() < 1e-7 * scale);
            assert!((df_c.coeffs[nh + c] - df_b.coeffs[c]).abs() < 1e-7 * scale);
        }
    }
}
