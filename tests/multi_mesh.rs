//! Outputs of a case with two meshes (issue 10: no first-mesh assumption). A gear train
//! pinion (20 teeth) -> idler (30) -> gear (40) on single-node shafts: mesh "input" between
//! pinion and idler, mesh "output" between idler and gear. Both mesh frequencies are z_p n_p
//! (the idler passes the tooth rate on), so each column must hold 20 rpm / 60 Hz; what is
//! checked is that every mesh gets its own, named, columns, and that the per-mesh values are
//! the mesh's own.

use std::path::{Path, PathBuf};

use gearsim::case;
use gearsim::model::Model;
use gearsim::output::read_csv;
use gearsim::sim::analysis::{steady_response, SimOptions};
use gearsim::sweep::{self, PointStatus, SweepOptions};

fn out_dir(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("multi_mesh")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The three-gear train: one static load through both meshes (the idler transmits no
/// torque), different stiffness and STE per mesh.
fn train() -> (case::LoadedCase, Model) {
    let text = train_text();
    let loaded = case::parse(&text, Path::new("three_gear_train.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    (loaded, model)
}

/// A stiff bearing at node 0 of `shaft` (tilt held: see tests/hb_time_domain.rs).
fn bearing(name: &str, shaft: &str) -> String {
    format!(
        "[[bearings]]\nname = \"{name}\"\nshaft = \"{shaft}\"\nnode = 0\nkxx_n_per_m = 1e11\nkyy_n_per_m = 1e11\ncxx_n_s_per_m = 200.0\ncyy_n_s_per_m = 200.0\ntilt_stiffness_n_m_per_rad = 1e7\n"
    )
}

/// A steel spur gear of `teeth` teeth and pitch diameter `d` (m) at node 0 of `shaft`.
fn gear(name: &str, shaft: &str, teeth: u32, d: f64) -> String {
    format!(
        "[[gears]]\nname = \"{name}\"\nshaft = \"{shaft}\"\nnode = 0\nteeth = {teeth}\npitch_diameter_m = {d}\npressure_angle_deg = 20.0\nface_width_m = 0.015\ndensity_kg_per_m3 = 7850.0\n"
    )
}

/// The case text of [`train`].
fn train_text() -> String {
    format!(
        r#"title = "three-gear train"
[[materials]]
name = "steel"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7850.0
[[shafts]]
name = "pinion_shaft"
[[shafts]]
name = "idler_shaft"
position_m = [0.125, 0.0]
[[shafts]]
name = "gear_shaft"
position_m = [0.125, 0.175]
{}{}{}{}{}{}
[[meshes]]
name = "input"
driver = "pinion"
driven = "idler"
mesh_stiffness_n_per_m = 2.0e8
damping_ratio = 0.05
static_load_n = 1000.0
[meshes.ste]
kind = "rectangular"
peak_to_peak_m = 2e-6
contact_ratio = 1.5
[[meshes]]
name = "output"
driver = "idler"
driven = "gear"
mesh_stiffness_n_per_m = 3.0e8
damping_ratio = 0.05
static_load_n = 1000.0
[meshes.ste]
kind = "rectangular"
peak_to_peak_m = 1e-6
contact_ratio = 1.6
[analysis]
speed_start_rpm = 2000.0
speed_stop_rpm = 3000.0
speed_step_rpm = 500.0
harmonics = 4
sweep = "forward"
[analysis.continuation]
enabled = false
"#,
        bearing("pinion_bearing", "pinion_shaft"),
        bearing("idler_bearing", "idler_shaft"),
        bearing("gear_bearing", "gear_shaft"),
        gear("pinion", "pinion_shaft", 20, 0.1),
        gear("idler", "idler_shaft", 30, 0.15),
        gear("gear", "gear_shaft", 40, 0.2),
    )
}

/// Relative difference.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn every_mesh_has_its_named_columns_in_the_sweep_files() {
    let (loaded, model) = train();
    assert_eq!(model.meshes.len(), 2);
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    assert_eq!(opts.speeds_rpm, [2000.0, 2500.0, 3000.0]);
    let result = sweep::run(&model, &opts).unwrap();
    assert_eq!(result.mesh_index("input"), Some(0));
    assert_eq!(result.mesh_index("output"), Some(1));
    assert_eq!(result.mesh_index("pinion"), None);
    for p in &result.branches[0].points {
        assert_eq!(p.status(), PointStatus::Converged, "{} rpm", p.speed_rpm);
        // Both meshes pass 20 teeth per pinion revolution (exact up to the ratio's round-off).
        assert_eq!(p.mesh_frequency_hz.len(), 2);
        for f in &p.mesh_frequency_hz {
            assert!(rel(*f, 20.0 * p.speed_rpm / 60.0) < 1e-12, "{f} Hz");
        }
        // Each mesh's values are its own: the mean force is W, the DSLR differs (its own
        // stiffness and STE).
        let v = p.values().unwrap();
        assert!(rel(v.meshes[0].mean_force_n, 1000.0) < 1e-6);
        assert!(rel(v.meshes[1].mean_force_n, 1000.0) < 1e-6);
        assert!(rel(v.meshes[0].dslr_max, v.meshes[1].dslr_max) > 1e-3);
        let j = result.mesh_index("output").unwrap();
        assert_eq!(p.motion_dslr(j).unwrap().0, v.meshes[1].dslr_max);
    }
    let dir = out_dir("sweep");
    sweep_files(&dir, &result);
}

fn sweep_files(dir: &Path, result: &sweep::SweepResult) {
    gearsim::output::sweep::write_sweep(dir, result).unwrap();
    let dslr = read_csv(dir.join("dslr.csv")).unwrap();
    let cols = dslr.columns();
    assert_eq!(
        &cols[..3],
        [
            "speed_rpm",
            "input_mesh_frequency_hz",
            "output_mesh_frequency_hz"
        ]
    );
    assert!(!cols.iter().any(|c| c == "mesh_frequency_hz"));
    for m in ["input", "output"] {
        for c in ["dslr_max", "dslr_min", "regime", "mean_force_n"] {
            assert!(cols.contains(&format!("{m}_{c}")), "{m}_{c} in {cols:?}");
        }
    }
    let dslr_out = dslr.numeric_column("output_dslr_max").unwrap();
    for (b, p) in dslr_out.iter().zip(&result.branches[0].points) {
        assert_eq!(*b, p.values().unwrap().meshes[1].dslr_max);
    }
    // Each mesh's DTE harmonics.
    let dte = read_csv(dir.join("dte.csv")).unwrap();
    for m in ["input", "output"] {
        assert!(dte.columns().contains(&format!("{m}_dte_h4_m")));
    }
    for f in ["dslr_input.svg", "dslr_output.svg", "dte_output.svg"] {
        assert!(dir.join(f).exists(), "{f}");
    }
}

#[test]
fn confirmation_has_a_dslr_column_per_mesh() {
    use gearsim::sweep::confirm::Confirmation;
    use gearsim::sweep::Direction;
    let names = vec!["input".to_string(), "output".to_string()];
    let c = Confirmation {
        speed_rpm: 2500.0,
        direction: Direction::Up,
        status: PointStatus::Unstable,
        period: Some(1),
        sweep_dslr_max: vec![1.2, f64::NAN],
        periodicity: "period_2".to_string(),
        dslr_max: vec![1.3, 1.1],
        agree: true,
    };
    let dir = out_dir("confirmation");
    let path =
        gearsim::output::sweep::write_confirmation(&dir, &names, std::slice::from_ref(&c)).unwrap();
    let t = read_csv(&path).unwrap();
    assert_eq!(
        t.columns(),
        [
            "speed_rpm",
            "direction",
            "status",
            "period",
            "input_sweep_dslr_max",
            "output_sweep_dslr_max",
            "time_domain_periodicity",
            "input_time_domain_dslr_max",
            "output_time_domain_dslr_max",
            "agree"
        ]
    );
    assert_eq!(
        t.numeric_column("output_time_domain_dslr_max").unwrap(),
        vec![1.1]
    );
    // One mesh: the names without a mesh, as before.
    let one = Confirmation {
        sweep_dslr_max: vec![1.2],
        dslr_max: vec![1.3],
        ..c
    };
    let path = gearsim::output::sweep::write_confirmation(&dir, &names[..1], &[one]).unwrap();
    let t = read_csv(&path).unwrap();
    assert_eq!(t.columns()[4], "sweep_dslr_max");
    assert_eq!(t.columns()[6], "time_domain_dslr_max");
}

#[test]
fn steady_state_files_give_every_mesh_its_frequency_and_order() {
    let (_, model) = train();
    let opts = SimOptions {
        max_transient_periods: 200,
        periods_keep: 4,
        ..SimOptions::default()
    };
    let r = steady_response(&model, 2500.0, &opts, None).unwrap();
    assert_eq!(r.mesh_frequency_hz.len(), 2);
    let names = vec!["input".to_string(), "output".to_string()];
    let dir = out_dir("steady");
    gearsim::output::simulate::write_steady(&dir, &model.title, &names, &r).unwrap();
    let summary = read_csv(dir.join("sim_2500rpm_summary.csv")).unwrap();
    assert_eq!(
        &summary.columns()[..3],
        [
            "speed_rpm",
            "input_mesh_frequency_hz",
            "output_mesh_frequency_hz"
        ]
    );
    let spectrum = read_csv(dir.join("sim_2500rpm_spectrum.csv")).unwrap();
    assert_eq!(
        &spectrum.columns()[..3],
        ["frequency_hz", "input_mesh_order", "output_mesh_order"]
    );
    let f = spectrum.numeric_column("frequency_hz").unwrap();
    let order = spectrum.numeric_column("output_mesh_order").unwrap();
    let f_mesh = 20.0 * 2500.0 / 60.0;
    for (f, o) in f.iter().zip(&order) {
        assert!((o - f / f_mesh).abs() <= 1e-12 * o.abs().max(1.0));
    }
}

#[test]
fn a_study_summarises_every_mesh_by_name() {
    let dir = out_dir("study");
    std::fs::write(dir.join("train.toml"), train_text()).unwrap();
    let study_text = r#"base = "train.toml"
[[vary]]
field = "meshes[1].mesh_stiffness_n_per_m"
values = [2.0e8, 3.0e8]
label = "k_output"
[[regression]]
x = "k_output"
y = "output_max_dslr"
"#;
    let path = dir.join("study.toml");
    let s = gearsim::study::parse(study_text, &path).unwrap();
    let r = gearsim::study::run(&s).unwrap();
    for v in &r.variants {
        let names: Vec<&str> = v.summary.meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["input", "output"]);
        for (j, m) in v.summary.meshes.iter().enumerate() {
            // The summary's max is the largest of the mesh's own point values.
            let max = v.sweep.branches[0]
                .points
                .iter()
                .filter_map(|p| p.motion_dslr(j).map(|d| d.0))
                .fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(m.max_dslr, max, "mesh {}", m.name);
            assert_eq!(
                v.summary.column(&format!("{}_max_dslr", m.name)),
                Some(m.max_dslr)
            );
        }
        // The varied stiffness is the output mesh's.
        assert_eq!(
            v.summary.meshes[1].mean_mesh_stiffness_n_per_m,
            v.parameter_values[0]
        );
        assert_eq!(v.summary.meshes[0].mean_mesh_stiffness_n_per_m, 2.0e8);
        // Unprefixed per-mesh names mean nothing with two meshes.
        assert_eq!(v.summary.column("max_dslr"), None);
    }
    assert!(
        !r.fits.is_empty(),
        "the regression on output_max_dslr is fitted"
    );
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    gearsim::output::study::write_study(&out, &r).unwrap();
    let summary = read_csv(out.join("summary.csv")).unwrap();
    for c in [
        "input_max_dslr",
        "output_max_dslr",
        "input_regime_at_max",
        "output_contact_ratio",
        "mesh_mode_resonance_rpm",
        "not_converged_points",
    ] {
        assert!(summary.columns().iter().any(|k| k == c), "{c}");
    }
    assert!(!summary.columns().iter().any(|k| k == "max_dslr"));
    let sweeps = read_csv(out.join("sweeps.csv")).unwrap();
    assert!(sweeps
        .columns()
        .iter()
        .any(|k| k == "output_dte_peak_to_peak_m"));
    for f in [
        "dslr_max_input.svg",
        "dslr_max_output.svg",
        "dte_output.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    // The default regression y, max_dslr, names no mesh: refused with the names to use.
    let bad = study_text.replace("y = \"output_max_dslr\"\n", "");
    let e = gearsim::study::parse(&bad, &path).unwrap_err().to_string();
    assert!(
        e.contains("regression[0].y") && e.contains("output_max_dslr"),
        "{e}"
    );
}

/// DTE harmonics of meshes with different mesh frequencies (a compound two-stage train): each
/// mesh's `dte_h<k>_m` must be the DTE at k times its own mesh frequency, not at that of the
/// fastest mesh. Stage 1: pinion (20 teeth) -> wheel (40); stage 2 on the intermediate shaft:
/// pinion (25) -> wheel (50). Mesh frequencies 20 n and 12.5 n (n the input speed): the
/// common fundamental is 2.5 n, the mesh orders 8 and 5.
///
/// Linear meshes (no backlash) with an STE on stage 2 only: the response is at the multiples
/// of stage 2's mesh frequency (orders 5, 10, 15) alone, so stage 2's first DTE harmonic is
/// non-zero and stage 1's (order 8) is zero to round-off; reading every mesh at order 8
/// would give stage 2 a zero and is the error this test would catch.
fn two_stage_text() -> String {
    format!(
        r#"title = "compound two-stage train"
[[materials]]
name = "steel"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7850.0
[[shafts]]
name = "input_shaft"
[[shafts]]
name = "intermediate_shaft"
[[shafts]]
name = "output_shaft"
{}{}{}{}{}{}{}
[[meshes]]
name = "stage1"
driver = "pinion1"
driven = "wheel1"
mesh_stiffness_n_per_m = 2.0e8
damping_ratio = 0.05
static_load_n = 1000.0
[meshes.ste]
kind = "none"
[[meshes]]
name = "stage2"
driver = "pinion2"
driven = "wheel2"
mesh_stiffness_n_per_m = 3.0e8
damping_ratio = 0.05
static_load_n = 1600.0
[meshes.ste]
kind = "rectangular"
peak_to_peak_m = 2e-6
contact_ratio = 1.6
[analysis]
speed_start_rpm = 1000.0
speed_stop_rpm = 3000.0
speed_step_rpm = 1000.0
harmonics = 3
sweep = "forward"
[analysis.continuation]
enabled = false
"#,
        bearing("input_bearing", "input_shaft"),
        bearing("intermediate_bearing", "intermediate_shaft"),
        bearing("output_bearing", "output_shaft"),
        gear("pinion1", "input_shaft", 20, 0.1),
        gear("wheel1", "intermediate_shaft", 40, 0.2),
        gear("pinion2", "intermediate_shaft", 25, 0.125),
        gear("wheel2", "output_shaft", 50, 0.25),
    )
}

#[test]
fn each_mesh_reports_the_dte_at_its_own_mesh_frequency() {
    let loaded = case::parse(&two_stage_text(), Path::new("two_stage_train.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    let result = sweep::run(&model, &opts).unwrap();
    let (s1, s2) = (
        result.mesh_index("stage1").unwrap(),
        result.mesh_index("stage2").unwrap(),
    );
    for p in &result.branches[0].points {
        assert_eq!(p.status(), PointStatus::Converged, "{} rpm", p.speed_rpm);
        // Mesh frequencies 20 n and 12.5 n.
        let n_hz = p.speed_rpm / 60.0;
        assert!((p.mesh_frequency_hz[s1] / n_hz - 20.0).abs() < 1e-9);
        assert!((p.mesh_frequency_hz[s2] / n_hz - 12.5).abs() < 1e-9);
        let v = p.values().unwrap();
        let (d1, d2) = (&v.meshes[s1].dte_harmonics_m, &v.meshes[s2].dte_harmonics_m);
        assert_eq!((d1.len(), d2.len()), (3, 3));
        // Stage 2 answers its own STE: a DTE of the order of W/k ~ 1e-6 m at its mesh
        // frequency; stage 1 has nothing at its own (order 8 is no multiple of 5 below 24).
        assert!(d2[0] > 1e-9, "stage 2 first DTE harmonic {} m", d2[0]);
        for (k, a) in d1.iter().enumerate() {
            assert!(*a < 1e-9 * d2[0], "stage 1 DTE harmonic {}: {a} m", k + 1);
        }
        // The DTE peak-to-peak of stage 1 is not zero (it carries stage 2's orders through
        // the intermediate shaft): what is zero is only its own mesh harmonics.
        assert!(v.meshes[s1].dte_peak_to_peak_m > 1e-3 * v.meshes[s2].dte_peak_to_peak_m);
    }
}
