//! The sparse modal path (`modal::Solver::Sparse`: shift-invert block Krylov for the lowest
//! undamped modes, block Arnoldi on the scaled state space for the Campbell diagram) against
//! the dense path, and the scaled damped eigenproblem against a closed form.
//!
//! Tolerances: the undamped frequencies of both paths agree to 1e-9 relative (measured
//! 2e-10: the dense symmetric solver's own round-off on the lowest torsional mode, whose
//! frequency is 1e-5 of the stiff bearings' scale); mode shapes to a MAC of 0.999999 against
//! the dense subspace of their (possibly repeated) frequency. Damped roots: both paths refine
//! each root by inverse iteration (src/modal/refine.rs), so both reach backward errors near
//! round-off and agree to 1e-9 relative, whirl labels included (before the refinement the
//! dense lowest torsional root was 2.5e-8 off, next to the rigid drive-train torsion, and the
//! sparse Ritz vectors of near-repeated x/y clusters had backward errors up to 4e-5); the
//! dense path is also checked against a closed form at 1e-9.

mod modal_common;

use std::path::Path;

use gearsim::case;
use gearsim::modal::{self, Solver};
use gearsim::model::Model;
use modal_common::kubo_refined;

/// Undamped: frequencies within 1e-9, shapes within MAC 0.999999 of the dense subspace of
/// the same frequency (repeated x/y frequencies make single dense shapes arbitrary).
fn assert_undamped_paths_agree(model: &Model, count: usize) {
    // The dense modes beyond `count` complete the subspace of a repeated last frequency.
    let dense = modal::analyse_with(model, count + 8, Solver::Dense).unwrap();
    let sparse = modal::analyse_with(model, count, Solver::Sparse).unwrap();
    assert_eq!(sparse.modes.len(), count);
    assert_eq!(dense.rigid_modes.len(), sparse.rigid_modes.len());
    let sm = model.sparse_matrices().unwrap();
    for (d, s) in dense.modes.iter().zip(&sparse.modes) {
        let rel = (d.frequency_hz - s.frequency_hz).abs() / d.frequency_hz;
        assert!(
            rel < 1e-9,
            "mode {}: dense {} sparse {} Hz ({rel:.2e})",
            d.number,
            d.frequency_hz,
            s.frequency_hz
        );
        assert!((d.damping_ratio - s.damping_ratio).abs() < 1e-9 * d.damping_ratio.abs().max(1e-3));
        // The dense modes of (nearly) the same frequency span the subspace.
        let ms = sm.mass.mul_vec(&s.shape);
        let mac: f64 = dense
            .modes
            .iter()
            .filter(|o| (o.frequency_hz - s.frequency_hz).abs() < 1e-6 * s.frequency_hz)
            .map(|o| {
                o.shape
                    .iter()
                    .zip(&ms)
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    .powi(2)
            })
            .sum();
        let self_mass: f64 = s.shape.iter().zip(&ms).map(|(a, b)| a * b).sum();
        assert!(
            mac / self_mass > 0.999999,
            "mode {}: MAC {}",
            s.number,
            mac / self_mass
        );
        // Energy shares are the same function of the shape.
        assert!(
            (d.energy.mesh - s.energy.mesh).abs() < 1e-6,
            "mode {}",
            d.number
        );
    }
}

#[test]
fn sparse_undamped_modes_match_the_dense_ones_on_kubo() {
    assert_undamped_paths_agree(&kubo_refined(1), 16);
}

#[test]
fn sparse_undamped_modes_match_the_dense_ones_on_a_refined_kubo() {
    // 12 x 20 = 240 segments, 1 452 dof: dense is still affordable here.
    let model = kubo_refined(20);
    assert_eq!(model.dof_count(), 1452);
    assert_undamped_paths_agree(&model, 16);
}

fn assert_campbell_paths_agree(model: &Model, speeds: &[f64], count: usize) {
    let dense = modal::campbell_with(model, speeds, count, Solver::Dense).unwrap();
    let sparse = modal::campbell_with(model, speeds, count, Solver::Sparse).unwrap();
    let (mut worst_f, mut worst_z, mut worst_be) = (0.0f64, 0.0f64, 0.0f64);
    for (k, rpm) in speeds.iter().enumerate() {
        assert_eq!(dense.frequencies_hz[k].len(), count);
        assert_eq!(sparse.frequencies_hz[k].len(), count);
        for m in 0..count {
            let (d, s) = (dense.frequencies_hz[k][m], sparse.frequencies_hz[k][m]);
            worst_f = worst_f.max((d - s).abs() / d);
            assert!(
                (d - s).abs() < 1e-9 * d,
                "{} rpm mode {}: {d} vs {s}",
                rpm,
                m + 1
            );
            let (zd, zs) = (dense.damping_ratios[k][m], sparse.damping_ratios[k][m]);
            worst_z = worst_z.max((zd - zs).abs());
            assert!(
                (zd - zs).abs() < 1e-9,
                "{} rpm mode {} damping: {zd} vs {zs}",
                rpm,
                m + 1
            );
            // Both paths refine each root by inverse iteration (src/modal/refine.rs): the
            // vectors of a near-repeated x/y cluster are separated, so the whirl is that of
            // one mode, not of a mixture.
            assert_eq!(
                dense.whirl[k][m],
                sparse.whirl[k][m],
                "{rpm} rpm mode {} whirl",
                m + 1
            );
            for be in [dense.backward_errors[k][m], sparse.backward_errors[k][m]] {
                worst_be = worst_be.max(be);
                assert!(be < 1e-12, "{rpm} rpm mode {}: backward error {be}", m + 1);
            }
        }
    }
    eprintln!(
        "{} dof: frequencies within {worst_f:.1e} relative, damping ratios {worst_z:.1e}, backward errors <= {worst_be:.1e}",
        model.dof_count()
    );
}

#[test]
fn sparse_campbell_matches_the_dense_one_on_kubo() {
    assert_campbell_paths_agree(&kubo_refined(1), &[1000.0, 9000.0, 16000.0], 16);
}

#[test]
fn sparse_campbell_matches_the_dense_one_on_a_refined_kubo() {
    // 444 dof: the dense Campbell (888 x 888 complex eigenproblem) stays affordable.
    let model = kubo_refined(6);
    assert_eq!(model.dof_count(), 444);
    assert_campbell_paths_agree(&model, &[2000.0, 12000.0], 16);
}

/// Two rigid gears on stiff bearings (3.5e12 N/m, so M^-1 K reaches 4e12 as in Kubo) with a
/// tilt spring k_t: each disk's tilt obeys I_d th'' +- W I_p th' + k_t th = 0, whose
/// forward and backward frequencies are w = (sqrt(W^2 I_p^2 + 4 I_d k_t) +- W I_p) / (2 I_d).
/// The unscaled state matrix (today's before issue 11) had these to about 1e-5; scaled, they
/// come out to 1e-9. (The sparse path is checked against the dense one on Kubo above; on this
/// 12-dof model its Krylov space is the whole state space.)
#[test]
fn scaled_damped_eigenproblem_reproduces_the_gyroscopic_tilt_closed_form() {
    let text = r#"
title = "two rigid gears on stiff bearings, tilt springs"
[[materials]]
name = "steel"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7850.0
[[shafts]]
name = "a"
[[shafts]]
name = "b"
position_m = [0.1, 0.0]
[[bearings]]
name = "ba"
shaft = "a"
node = 0
kxx_n_per_m = 3.5e12
kyy_n_per_m = 3.5e12
cxx_n_s_per_m = 3.5e5
cyy_n_s_per_m = 3.5e5
tilt_stiffness_n_m_per_rad = 2.0e4
[[bearings]]
name = "bb"
shaft = "b"
node = 0
kxx_n_per_m = 3.5e12
kyy_n_per_m = 3.5e12
cxx_n_s_per_m = 3.5e5
cyy_n_s_per_m = 3.5e5
tilt_stiffness_n_m_per_rad = 2.0e4
[[gears]]
name = "pa"
shaft = "a"
node = 0
teeth = 25
pitch_diameter_m = 0.1
base_diameter_m = 0.094
face_width_m = 0.015
mass_kg = 0.925
polar_inertia_kg_m2 = 1.152e-3
diametral_inertia_kg_m2 = 6.0e-4
[[gears]]
name = "pb"
shaft = "b"
node = 0
teeth = 25
pitch_diameter_m = 0.1
base_diameter_m = 0.094
face_width_m = 0.015
mass_kg = 0.925
polar_inertia_kg_m2 = 1.152e-3
diametral_inertia_kg_m2 = 6.0e-4
[[meshes]]
name = "pair"
driver = "pa"
driven = "pb"
mesh_stiffness_n_per_m = 2.6e8
damping_ratio = 0.05
backlash_m = 0.0
static_load_n = 500.0
[meshes.ste]
kind = "rectangular"
peak_to_peak_m = 1e-6
contact_ratio = 1.5
[analysis]
speed_start_rpm = 1000.0
speed_stop_rpm = 30000.0
speed_step_rpm = 1000.0
"#;
    let loaded = case::parse(text, Path::new("tilt.toml")).expect("case parses");
    let model = Model::from_case(&loaded).unwrap();
    let (ip, id, kt) = (1.152e-3, 6.0e-4, 2.0e4);
    let speeds = [0.0, 10000.0, 30000.0];
    // The sparse path too: on so small a model its Krylov basis is the whole state space,
    // and it must give every root there is (fewer than asked for) rather than fail.
    for solver in [Solver::Dense, Solver::Sparse] {
        let c = modal::campbell_with(&model, &speeds, 6, solver).unwrap();
        for (k, &rpm) in speeds.iter().enumerate() {
            let w = Model::reference_speed_rad_s(rpm);
            let root = (w * w * ip * ip + 4.0 * id * kt).sqrt();
            for exact_rad_s in [(root - w * ip) / (2.0 * id), (root + w * ip) / (2.0 * id)] {
                let exact = exact_rad_s / (2.0 * std::f64::consts::PI);
                let nearest = c.frequencies_hz[k]
                    .iter()
                    .map(|f| (f - exact).abs() / exact)
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    nearest < 1e-9,
                    "{solver:?} at {rpm} rpm: tilt {exact} Hz missed by {nearest:.2e} ({:?})",
                    c.frequencies_hz[k]
                );
            }
            // The sparse Ritz vectors of near-repeated roots are mixed (docs/modal.md): their
            // backward errors are larger than the frequencies' accuracy suggests.
            let bound = if solver == Solver::Sparse {
                1e-9
            } else {
                1e-12
            };
            for be in &c.backward_errors[k] {
                assert!(
                    *be < bound,
                    "{solver:?} at {rpm} rpm: backward error {be:.2e}"
                );
            }
        }
    }
}
