//! A two-stage train whose stages decouple, against the single-pair results of each stage.
//!
//! Stage 1: pinion A (20 teeth) drives gear B (40); stage 2: pinion C (20) on B's shaft drives
//! gear D (40). B and C sit on one rigid intermediate body with a large polar inertia I_i: the
//! body's equivalent mass at the pitch radii, I_i / r_b^2, is thousands of times the pinion's,
//! so neither stage's dynamic force moves it and each stage behaves as the pair it is on its
//! own, meshing with an inertial wheel. The single-pair reference of each stage is the same
//! stage alone (the intermediate body with its inertia on one side). Both meshes have
//! backlash and the speeds include tooth separation, so what is compared is the non-linear
//! response of each mesh. The mesh frequencies differ (stage 2's is half stage 1's): the
//! train is solved over the common fundamental, 10 x the input speed, with twice the mesh
//! harmonics; stage 2 alone runs at half the input speed with the same harmonics of its own.
//! With a light intermediate body the stages are coupled and the results differ: the check
//! can fail.

use std::path::Path;

use gearsim::case;
use gearsim::model::Model;
use gearsim::sweep::{self, PointStatus, SweepOptions, SweepResult};

/// Mesh harmonics of stage 1 in the train (the case's `analysis.harmonics`).
const MESH_HARMONICS: usize = 12;
/// Static load of stage 1 (N); stage 2 carries r_bB / r_bC = 2 times it (the intermediate
/// body balances its torques).
const LOAD_1_N: f64 = 500.0;

/// Cosine and sine STE coefficients (m) of stage 1's first three mesh harmonics (stage 2 has
/// 1.5 times them). Three, fewer than the mesh harmonics: the STE is then the same whatever
/// the number of harmonics, in the train (where it is truncated to `analysis.harmonics` of
/// each mesh's own frequency) and alone (stage 2 there with twice as many).
const STE_COS_M: [f64; 3] = [1.0e-6, 0.3e-6, 0.1e-6];
const STE_SIN_M: [f64; 3] = [0.5e-6, -0.2e-6, 0.05e-6];

/// (name, shaft, teeth, pitch diameter) of the four gears.
const GEARS: [(&str, &str, u32, f64); 4] = [
    ("a", "input", 20, 0.08),
    ("b", "intermediate", 40, 0.16),
    ("c", "intermediate", 20, 0.08),
    ("d", "output", 40, 0.16),
];

/// The case text of `stages` (1, 2 or both) with the intermediate body's extra inertia
/// `intermediate_kg_m2` and `harmonics` in the analysis.
fn case_text(stages: &[usize], intermediate_kg_m2: f64, harmonics: usize) -> String {
    let mut text = String::from(
        "title = \"two stages\"\n[[materials]]\nname = \"steel\"\nyoungs_modulus_pa = 2.06e11\npoisson_ratio = 0.3\ndensity_kg_per_m3 = 7850.0\n",
    );
    let gears: Vec<_> = GEARS
        .iter()
        .enumerate()
        .filter(|(k, _)| {
            stages
                .iter()
                .any(|s| *k == 2 * (s - 1) || *k == 2 * (s - 1) + 1)
        })
        .map(|(_, g)| *g)
        .collect();
    let mut shafts: Vec<&str> = gears.iter().map(|g| g.1).collect();
    shafts.dedup();
    for s in &shafts {
        // 2e13 N/m: the bearings take no part (the stages must not couple laterally either).
        text += &format!(
            "[[shafts]]\nname = \"{s}\"\n[[bearings]]\nname = \"{s}_bearing\"\nshaft = \"{s}\"\nnode = 0\nkxx_n_per_m = 2e13\nkyy_n_per_m = 2e13\ntilt_stiffness_n_m_per_rad = 1e7\n"
        );
    }
    if shafts.contains(&"intermediate") {
        text += &format!(
            "[[inertias]]\nname = \"body\"\nshaft = \"intermediate\"\nnode = 0\npolar_inertia_kg_m2 = {intermediate_kg_m2:e}\n"
        );
    }
    for (name, shaft, teeth, d) in &gears {
        text += &format!(
            "[[gears]]\nname = \"{name}\"\nshaft = \"{shaft}\"\nnode = 0\nteeth = {teeth}\npitch_diameter_m = {d}\npressure_angle_deg = 20.0\nface_width_m = 0.015\ndensity_kg_per_m3 = 7850.0\n"
        );
    }
    for &s in stages {
        let (driver, driven, load, scale) = if s == 1 {
            ("a", "b", LOAD_1_N, 1.0)
        } else {
            ("c", "d", 2.0 * LOAD_1_N, 1.5)
        };
        text += &format!(
            "[[meshes]]\nname = \"stage{s}\"\ndriver = \"{driver}\"\ndriven = \"{driven}\"\nmesh_stiffness_n_per_m = 2.6e8\ndamping_ratio = 0.05\nbacklash_m = 1e-4\nstatic_load_n = {load}\nste = {{ kind = \"fourier\", cos_m = [{:e}, {:e}, {:e}], sin_m = [{:e}, {:e}, {:e}] }}\n",
            STE_COS_M[0] * scale,
            STE_COS_M[1] * scale,
            STE_COS_M[2] * scale,
            STE_SIN_M[0] * scale,
            STE_SIN_M[1] * scale,
            STE_SIN_M[2] * scale,
        );
    }
    text += &format!("[analysis]\nspeed_start_rpm = 1000.0\nspeed_stop_rpm = 2000.0\nspeed_step_rpm = 1000.0\nharmonics = {harmonics}\nsweep = \"independent\"\ntolerance = 1e-10\n[analysis.continuation]\nenabled = false\n");
    text
}

fn run(text: &str, speeds_rpm: &[f64]) -> SweepResult {
    let loaded = case::parse(text, Path::new("two_stages.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = speeds_rpm.to_vec();
    opts.time_history_speeds_rpm.clear();
    sweep::run(&model, &opts).unwrap()
}

/// (max DSLR, min DSLR, DTE peak to peak) of mesh `j` at every point.
fn mesh_values(r: &SweepResult, j: usize) -> Vec<[f64; 3]> {
    r.branches[0]
        .points
        .iter()
        .map(|p| {
            // Converged (an unstable periodic solution too: the pair alone has the same one).
            assert!(
                matches!(p.status(), PointStatus::Converged | PointStatus::Unstable),
                "{} rpm: {:?}",
                p.speed_rpm,
                p.status()
            );
            let m = &p.values().unwrap().meshes[j];
            [m.dslr_max, m.dslr_min, m.dte_peak_to_peak_m]
        })
        .collect()
}

/// Largest difference over the points, relative to the point's max DSLR (DSLRs) or DTE.
fn worst(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let dslr = ((x[0] - y[0]).abs()).max((x[1] - y[1]).abs()) / y[0];
            dslr.max((x[2] - y[2]).abs() / y[2])
        })
        .fold(0.0, f64::max)
}

#[test]
fn stages_on_a_heavy_intermediate_body_are_the_single_pairs() {
    // Input speeds: below both stage modes (each near 13 000 rpm of the input), near them
    // (teeth separating) and above.
    let speeds = [6000.0, 12500.0, 13500.0, 18000.0];
    let stage2_speeds: Vec<f64> = speeds.iter().map(|s| s * 20.0 / 40.0).collect();
    let deviation = |intermediate_kg_m2: f64| {
        let train = run(
            &case_text(&[1, 2], intermediate_kg_m2, MESH_HARMONICS),
            &speeds,
        );
        let one = run(
            &case_text(&[1], intermediate_kg_m2, MESH_HARMONICS),
            &speeds,
        );
        // Stage 2 alone: its mesh frequency is the fundamental, 2 x 12 harmonics of it as
        // in the train.
        let two = run(
            &case_text(&[2], intermediate_kg_m2, 2 * MESH_HARMONICS),
            &stage2_speeds,
        );
        let f = &train.branches[0].points[0].mesh_frequency_hz;
        assert!((f[0] - 2.0 * f[1]).abs() < 1e-9 * f[0], "{f:?}");
        let separated = mesh_values(&train, 0)
            .iter()
            .chain(&mesh_values(&train, 1))
            .any(|v| v[1] < 0.0);
        (
            worst(&mesh_values(&train, 0), &mesh_values(&one, 0)),
            worst(&mesh_values(&train, 1), &mesh_values(&two, 0)),
            separated,
        )
    };
    // 10 kg m^2: I / r_b^2 = 1 770 kg at B, 7 100 kg at C, against the pinion's 0.33 kg and
    // gear D's 1.3 kg equivalent masses.
    let (d1, d2, separated) = deviation(10.0);
    // The gear bodies' own inertia (7.6e-3 kg m^2 at B, 4.7e-4 at C) and no extra body: the
    // stages are coupled.
    let (c1, c2, _) = deviation(1.0e-6);
    println!("decoupled: stage 1 {d1:.2e}, stage 2 {d2:.2e}; coupled: {c1:.2e}, {c2:.2e}");
    assert!(separated, "the comparison covers tooth separation");
    // 2e-3: the body's finite inertia leaves a coupling of about the ratio of the equivalent
    // masses, 0.33 / 1 770 = 2e-4 on stage 1 and 1.3 / 7 100 = 2e-4 on stage 2, amplified near
    // the modes (measured 6.1e-4 and 5.6e-5; coupled, 0.37 and 1.4).
    assert!(d1 < 2e-3 && d2 < 2e-3, "{d1} {d2}");
    assert!(c1 > 0.05 && c2 > 0.05, "coupled stages differ: {c1} {c2}");
}
