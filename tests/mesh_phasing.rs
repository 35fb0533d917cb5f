//! Mesh phasing in a pinion-idler-gear train against a closed-form torsional model.
//!
//! Three rigid gears (pinion 1, idler 2, gear 3) on bearings a million times stiffer than the
//! meshes, both meshes linear (backlash 0) with the same single-harmonic STE e_j(t) =
//! Re(E exp(i w t) exp(-i 2 pi gamma_j)), w the mesh frequency (the same for both: the idler
//! passes the tooth rate on). With phi_k the rotation of gear k in its own sense of rotation,
//! the meshes' compressions p_j, the mesh forces and the equations of motion are
//!
//! ```text
//! p_1 = r_1 phi_1 - r_2 phi_2 - e_1,   p_2 = r_2 phi_2 - r_3 phi_3 - e_2,
//! F_j = k_j p_j + c_j p_j',            I_1 phi_1'' = -r_1 F_1 + T,
//! I_2 phi_2'' = r_2 (F_1 - F_2),       I_3 phi_3'' = r_3 F_2 - T,
//! ```
//!
//! so at the mesh frequency, with a_1 = (r_1, -r_2, 0), a_2 = (0, r_2, -r_3), z_j = k_j + i w c_j:
//! (-w^2 diag(I) + sum_j z_j a_j a_j^T) q = sum_j z_j a_j E_j, DTE_j = a_j.q, F_j = z_j (a_j.q - E_j).
//! The test solves this 3x3 complex system by Cramer's rule, on its own (no gearsim
//! assembly), and compares the harmonic balance's DTE and dynamic force amplitudes of both
//! meshes at phases 0 and 1/2, below, at and between the two torsional modes.

use std::f64::consts::PI;
use std::path::Path;

use gearsim::case;
use gearsim::model::Model;
use gearsim::sweep::{self, PointStatus, SweepOptions};
use num_complex::Complex64;

/// Polar inertias (kg m^2) of pinion, idler, gear: steel disks of 0.1, 0.15 and 0.2 m
/// diameter and 20 mm face (rho pi d^4 b / 32).
const INERTIA: [f64; 3] = [1.54e-3, 7.80e-3, 2.47e-2];
/// Base radii (m): pitch radii 0.05, 0.075, 0.1 times cos 20 deg.
const BASE_RADIUS: [f64; 3] = [0.046985, 0.070477, 0.093969];
/// Lateral bearing stiffness (N/m), a million times the meshes: the closed form's rigid
/// bearings (see the tolerance of the closed-form test).
const KB: f64 = 2.0e14;
/// Tooth counts (module 5 mm).
const TEETH: [u32; 3] = [20, 30, 40];
/// Mean mesh stiffness (N/m) of the two meshes: different, so the modes are not symmetric.
const K: [f64; 2] = [2.0e8, 3.0e8];
/// Mesh damping ratio.
const ZETA: f64 = 0.05;
/// Amplitude of the single STE harmonic (m) on both meshes.
const STE_M: f64 = 1.0e-6;
/// Static load (N): large enough that the dynamic force stays far from contact loss.
const LOAD_N: f64 = 5000.0;

/// The case text: `idler_teeth` for the idler, `positions` of the three shafts (None: all at
/// the origin), `phase` the output mesh's `mesh_phase` (None: not given).
fn case_text(idler_teeth: u32, positions: Option<[[f64; 2]; 3]>, phase: Option<f64>) -> String {
    let names = ["pinion", "idler", "gear"];
    let pitch = [0.1, 0.15, 0.2];
    let teeth = [TEETH[0], idler_teeth, TEETH[2]];
    let mut text = String::from(
        "title = \"phased train\"\n[[materials]]\nname = \"steel\"\nyoungs_modulus_pa = 2.06e11\npoisson_ratio = 0.3\ndensity_kg_per_m3 = 7850.0\n",
    );
    for (k, name) in names.iter().enumerate() {
        text += &format!("[[shafts]]\nname = \"{name}_shaft\"\n");
        if let Some(p) = positions {
            text += &format!("position_m = [{:?}, {:?}]\n", p[k][0], p[k][1]);
        }
    }
    for name in names {
        text += &format!(
            "[[bearings]]\nname = \"{name}_bearing\"\nshaft = \"{name}_shaft\"\nnode = 0\nkxx_n_per_m = {KB:e}\nkyy_n_per_m = {KB:e}\ntilt_stiffness_n_m_per_rad = 1e7\n"
        );
    }
    for k in 0..3 {
        text += &format!(
            "[[gears]]\nname = \"{}\"\nshaft = \"{}_shaft\"\nnode = 0\nteeth = {}\npitch_diameter_m = {}\nbase_diameter_m = {}\nface_width_m = 0.02\nmass_kg = 5.0\npolar_inertia_kg_m2 = {}\n",
            names[k],
            names[k],
            teeth[k],
            pitch[k],
            2.0 * BASE_RADIUS[k],
            INERTIA[k]
        );
    }
    for (j, (driver, driven)) in [("pinion", "idler"), ("idler", "gear")].iter().enumerate() {
        text += &format!(
            "[[meshes]]\nname = \"m{}\"\ndriver = \"{driver}\"\ndriven = \"{driven}\"\nmesh_stiffness_n_per_m = {:e}\ndamping_ratio = {ZETA}\nstatic_load_n = {LOAD_N}\nste = {{ kind = \"fourier\", cos_m = [{STE_M:e}], sin_m = [0.0] }}\n",
            j + 1,
            K[j]
        );
        if j == 1 {
            if let Some(g) = phase {
                text += &format!("mesh_phase = {g}\n");
            }
        }
    }
    text += "[analysis]\nspeed_start_rpm = 1000.0\nspeed_stop_rpm = 2000.0\nspeed_step_rpm = 1000.0\nharmonics = 1\nsweep = \"independent\"\n[analysis.continuation]\nenabled = false\n";
    text
}

fn model(text: &str) -> Model {
    let loaded = case::parse(text, Path::new("phased_train.toml")).unwrap();
    Model::from_case(&loaded).unwrap()
}

/// Mesh damping c = 2 zeta sqrt(k m_e), m_e = I_a I_b / (r_a^2 I_b + r_b^2 I_a) (thesis eq. 2.49).
fn damping(j: usize) -> f64 {
    let (a, b) = (j, j + 1);
    let me = INERTIA[a] * INERTIA[b]
        / (BASE_RADIUS[a].powi(2) * INERTIA[b] + BASE_RADIUS[b].powi(2) * INERTIA[a]);
    2.0 * ZETA * (K[j] * me).sqrt()
}

type C3 = [[Complex64; 3]; 3];

fn det3(m: &C3) -> Complex64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Closed form: (|DTE_j|, |F_j|) of both meshes at mesh frequency `w` (rad/s), the output
/// mesh's excitation delayed by `gamma` cycles.
fn closed_form(w: f64, gamma: f64) -> [(f64, f64); 2] {
    let a = [
        [BASE_RADIUS[0], -BASE_RADIUS[1], 0.0],
        [0.0, BASE_RADIUS[1], -BASE_RADIUS[2]],
    ];
    let e = [
        Complex64::new(STE_M, 0.0),
        Complex64::from_polar(STE_M, -2.0 * PI * gamma),
    ];
    let z: Vec<Complex64> = (0..2)
        .map(|j| Complex64::new(K[j], w * damping(j)))
        .collect();
    let mut m: C3 = [[Complex64::new(0.0, 0.0); 3]; 3];
    let mut f = [Complex64::new(0.0, 0.0); 3];
    for k in 0..3 {
        m[k][k] -= w * w * INERTIA[k];
    }
    for j in 0..2 {
        for r in 0..3 {
            f[r] += z[j] * a[j][r] * e[j];
            for c in 0..3 {
                m[r][c] += z[j] * a[j][r] * a[j][c];
            }
        }
    }
    let d = det3(&m);
    let q: Vec<Complex64> = (0..3)
        .map(|c| {
            let mut mc = m;
            for r in 0..3 {
                mc[r][c] = f[r];
            }
            det3(&mc) / d
        })
        .collect();
    let mut out = [(0.0, 0.0); 2];
    for j in 0..2 {
        let dte: Complex64 = (0..3).map(|k| q[k] * a[j][k]).sum();
        out[j] = (dte.norm(), (z[j] * (dte - e[j])).norm());
    }
    out
}

/// The two torsional natural frequencies (rad/s) of the undamped closed-form model: the roots
/// w^2 of det(K - w^2 I) / w^2 = 0, a quadratic in w^2 (the third root is the rigid mode).
fn torsional_modes() -> [f64; 2] {
    // det(K - l M) is a cubic in l with a zero root; find the two others by bisection on
    // the sign of det / l between its poles-free brackets.
    let det = |l: f64| {
        let mut m = [[0.0f64; 3]; 3];
        let a = [
            [BASE_RADIUS[0], -BASE_RADIUS[1], 0.0],
            [0.0, BASE_RADIUS[1], -BASE_RADIUS[2]],
        ];
        for k in 0..3 {
            m[k][k] -= l * INERTIA[k];
        }
        for j in 0..2 {
            for r in 0..3 {
                for c in 0..3 {
                    m[r][c] += K[j] * a[j][r] * a[j][c];
                }
            }
        }
        let d = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        d / l
    };
    // det / l = -I1 I2 I3 (l - l1)(l - l2): scan for sign changes on a log grid.
    let mut roots = Vec::new();
    let mut prev = (1.0e3f64, det(1.0e3));
    let mut l = 1.0e3;
    while l < 1.0e12 && roots.len() < 2 {
        l *= 1.01;
        let v = det(l);
        if v.signum() != prev.1.signum() {
            let (mut lo, mut hi) = (prev.0, l);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if det(mid).signum() == det(lo).signum() {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        prev = (l, v);
    }
    assert_eq!(roots.len(), 2, "two elastic torsional modes");
    [roots[0].sqrt(), roots[1].sqrt()]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Speeds (rpm of the pinion) whose mesh frequency is at the given multiples of the modes.
fn speeds_rpm(modes: [f64; 2]) -> Vec<f64> {
    let to_rpm = |w: f64| w / (2.0 * PI) / TEETH[0] as f64 * 60.0;
    vec![
        to_rpm(0.5 * modes[0]),
        to_rpm(modes[0]),
        to_rpm((modes[0] * modes[1]).sqrt()),
        to_rpm(modes[1]),
        to_rpm(1.6 * modes[1]),
    ]
}

/// Runs the sweep of `text` at `speeds` and returns (speed, [(|DTE_1|, |F_1|), ..]) per point.
fn sweep_amplitudes(text: &str, speeds: &[f64]) -> Vec<(f64, [(f64, f64); 2])> {
    let loaded = case::parse(text, Path::new("phased_train.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = speeds.to_vec();
    // The force extremes come from the sampled period: 4096 samples put the sampled peak of
    // a sinusoid within (pi / 4096)^2 / 2 = 3e-7 of the true one.
    opts.output_samples = 4096;
    let result = sweep::run(&model, &opts).unwrap();
    result.branches[0]
        .points
        .iter()
        .map(|p| {
            assert_eq!(p.status(), PointStatus::Converged, "{} rpm", p.speed_rpm);
            let v = p.values().unwrap();
            let mut out = [(0.0, 0.0); 2];
            for (o, m) in out.iter_mut().zip(&v.meshes) {
                assert!(
                    rel(m.mean_force_n, LOAD_N) < 1e-9,
                    "mean force {}",
                    m.mean_force_n
                );
                // A single harmonic: the dynamic force amplitude is half its peak to peak.
                *o = (m.dte_harmonics_m[0], 0.5 * (m.max_force_n - m.min_force_n));
            }
            (p.speed_rpm, out)
        })
        .collect()
}

#[test]
fn the_idlers_two_meshes_add_or_cancel_with_their_phase_as_the_closed_form_says() {
    let modes = torsional_modes();
    let speeds = speeds_rpm(modes);
    // The damping the model uses is the closed form's.
    let m = model(&case_text(30, None, Some(0.5)));
    for j in 0..2 {
        assert!(rel(m.meshes[j].damping_n_s_per_m, damping(j)) < 1e-4);
    }
    assert_eq!(m.meshes[1].mesh_phase, 0.5);
    let mut worst = [0.0f64; 2];
    let mut spread = 0.0f64;
    for gamma in [0.0, 0.5] {
        let hb = sweep_amplitudes(&case_text(30, None, Some(gamma)), &speeds);
        for (speed, values) in &hb {
            let w = 2.0 * PI * speed / 60.0 * TEETH[0] as f64;
            let exact = closed_form(w, gamma);
            let other = closed_form(w, 0.5 - gamma);
            for j in 0..2 {
                worst[0] = worst[0].max(rel(values[j].0, exact[j].0));
                worst[1] = worst[1].max(rel(values[j].1, exact[j].1));
                // How much the phase matters here: the test could fail if it were ignored.
                spread = spread.max(rel(other[j].0, exact[j].0));
            }
        }
    }
    eprintln!("closed form: worst relative error |DTE| {:.3e}, |F| {:.3e}; phase changes |DTE| by up to {:.2}", worst[0], worst[1], spread);
    // 1e-4: the bearings (2e14 N/m) let the gear centres move along the line of action,
    // which the rigid-bearing closed form leaves out; the error scales as 1 / k_b (measured
    // worst over both meshes, 5 speeds, 2 phases: |DTE| 2.1e-2 at 2e11 N/m, 2.0e-4 at 2e13,
    // 2.0e-5 at 2e14; |F| 1.2e-5 at 2e14), so 1e-4 is five times what it leaves.
    assert!(worst[0] < 1e-4 && worst[1] < 1e-4, "{worst:?}");
    assert!(spread > 0.5, "the phase must change the response: {spread}");
}

#[test]
fn the_positions_give_the_idlers_phase() {
    // Collinear train (psi = pi at the idler, opposite flanks): lambda = frac(Z/2 - 1/2),
    // 1/2 for an even idler, 0 for an odd one.
    let line = [[0.0, 0.0], [0.125, 0.0], [0.3, 0.0]];
    let even = model(&case_text(30, Some(line), None));
    assert_eq!(even.meshes[0].mesh_phase, 0.0);
    assert_eq!(even.meshes[1].mesh_phase, 0.5);
    let odd = model(&case_text(
        31,
        Some([[0.0, 0.0], [0.12625, 0.0], [0.30125, 0.0]]),
        None,
    ));
    assert_eq!(odd.meshes[1].mesh_phase, 0.0);
    // A right angle at the idler (the gear above it): 30 teeth, the idler turning in -z
    // (the pinion turns in +z), psi = +pi/2 in its sense: 7.5 - 0.5 pitches, in phase; the
    // gear below it: psi = -pi/2 -> frac(-7.5 - 0.5) = 0.
    let up = model(&case_text(
        30,
        Some([[0.0, 0.0], [0.125, 0.0], [0.125, 0.175]]),
        None,
    ));
    assert_eq!(up.meshes[1].mesh_phase, 0.0);
    // 60 deg: 30 / 6 = 5 pitches, 5 - 0.5 -> 1/2 either way.
    let (c, s) = ((PI / 3.0).cos(), (PI / 3.0).sin());
    let p3 = [0.125 - 0.175 * c, 0.175 * s];
    let sixty = model(&case_text(30, Some([[0.0, 0.0], [0.125, 0.0], p3]), None));
    assert!((sixty.meshes[1].mesh_phase - 0.5).abs() < 1e-12);
    // The given phase wins over the geometry, and its harmonics are the geometric ones'.
    let given = model(&case_text(30, Some(line), Some(0.25)));
    assert_eq!(given.meshes[1].mesh_phase, 0.25);
    let explicit = model(&case_text(30, None, Some(0.5)));
    assert_eq!(
        even.meshes[1].ste_harmonics_m,
        explicit.meshes[1].ste_harmonics_m
    );
    // E_1 = 1e-6 delayed by half a cycle: -1e-6.
    assert!((even.meshes[1].ste_harmonics_m[0] + Complex64::new(STE_M, 0.0)).norm() < 1e-20);
    // No positions and no phase: 0, the harmonics untouched.
    let none = model(&case_text(30, None, None));
    assert_eq!(none.meshes[1].mesh_phase, 0.0);
    assert_eq!(
        none.meshes[1].ste_harmonics_m[0],
        Complex64::new(STE_M, 0.0)
    );
}

#[test]
fn inconsistent_positions_and_phases_are_refused_with_the_field() {
    let err = |text: String| -> String {
        match case::parse(&text, Path::new("phased_train.toml")) {
            Err(e) => e.to_string(),
            Ok(l) => match Model::from_case(&l) {
                Err(e) => e.to_string(),
                Ok(_) => panic!("the case must be refused"),
            },
        }
    };
    // The gear left at the idler's position while the pinion is placed.
    let e = err(case_text(
        30,
        Some([[0.0, 0.0], [0.125, 0.0], [0.125, 0.0]]),
        None,
    ));
    assert!(
        e.contains("shafts[2].position_m") && e.contains("gear_shaft"),
        "{e}"
    );
    // Positions in mm.
    let e = err(case_text(
        30,
        Some([[0.0, 0.0], [125.0, 0.0], [300.0, 0.0]]),
        None,
    ));
    assert!(
        e.contains("shafts[0].position_m") && e.contains("pitch radii"),
        "{e}"
    );
    for bad in [1.0, -0.1, 90.0] {
        let e = err(case_text(30, None, Some(bad)));
        assert!(
            e.contains("meshes[1].mesh_phase") && e.contains("[0, 1)"),
            "{e}"
        );
    }
}
