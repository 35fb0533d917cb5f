//! Coupling of the load-distribution analysis to the dynamics (issue: `gearsim ste` and
//! `ste.kind = "ldp"` / `"table"`): one case file from gear geometry to dynamic response.

use std::path::Path;

use gearsim::case;
use gearsim::model::{ldp_excitation, Model};
use gearsim::sweep::{run, SweepOptions};

fn kubo_text() -> String {
    std::fs::read_to_string("cases/kubo.toml").expect("shipped case")
}

/// `kind = "ldp"` takes the mean secant stiffness and the STE harmonics of the analysis at
/// the mesh's static load.
fn ldp_case() -> String {
    kubo_text()
        .replace("mesh_stiffness_n_per_m = 0.2587e9\n", "")
        .replace(
            "kind = \"rectangular\"\npeak_to_peak_m = 2.479e-6",
            "kind = \"ldp\"\n# peak_to_peak_m = 2.479e-6",
        )
        .replace("contact_ratio = 1.56             # Table 5.3", "")
}

#[test]
fn ldp_source_feeds_the_sweep_with_its_stiffness_and_harmonics() {
    let loaded = case::parse(&ldp_case(), Path::new("kubo_ldp.toml")).expect("ldp case parses");
    let model = Model::from_case(&loaded).expect("model");
    let input = loaded.case().meshes[0].ldp.as_ref().unwrap();
    let (k, e) = ldp_excitation(input, 2295.0, 10).unwrap();
    assert_eq!(model.meshes[0].stiffness_n_per_m, k);
    assert_eq!(model.meshes[0].ste_harmonics_m, e);
    // ISO 6336 ballpark for this pair (2.68e8 N/m): the analysis is within 15 % of it.
    assert!((k / 2.68e8 - 1.0).abs() < 0.15, "{k}");
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = vec![6000.0, 10000.0, 12000.0];
    opts.time_history_speeds_rpm.clear();
    let r = run(&model, &opts).expect("sweep");
    for b in &r.branches {
        for p in &b.points {
            let v = p.values().unwrap_or_else(|| {
                panic!(
                    "{:?} sweep at {} rpm: {:?}",
                    b.direction,
                    p.speed_rpm,
                    p.status()
                )
            });
            // Mean mesh force is the static load (semi-definite drive train handled exactly).
            assert!((v.meshes[0].mean_force_n / 2295.0 - 1.0).abs() < 1e-6);
        }
    }
}

#[test]
fn stiffness_given_twice_or_missing_geometry_is_an_error() {
    let text = ldp_case().replace(
        "damping_ratio = 0.1",
        "mesh_stiffness_n_per_m = 2.6e8\ndamping_ratio = 0.1",
    );
    let e = case::parse(&text, Path::new("x.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("meshes[0].mesh_stiffness_n_per_m") && e.contains("given twice"),
        "{e}"
    );
    let cut = ldp_case();
    let start = cut.find("[meshes.ldp]").unwrap();
    let end = cut.find("[drive]").unwrap();
    let text = format!("{}{}", &cut[..start], &cut[end..]);
    let e = case::parse(&text, Path::new("x.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("meshes[0].ste.kind") && e.contains("[meshes.ldp]"),
        "{e}"
    );
}

/// A table written by `gearsim ste` read back through `kind = "table"` gives the same sweep as
/// `kind = "ldp"`: both reduce the same 64 samples by FFT.
#[test]
fn table_written_by_ste_reproduces_the_ldp_source() {
    let dir = std::env::temp_dir().join(format!("gearsim_ste_table_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let loaded = case::parse(&kubo_text(), Path::new("cases/kubo.toml")).unwrap();
    let input = loaded.case().meshes[0].ldp.clone().unwrap();
    let result = gearsim::ldp::analyze(&input).unwrap();
    gearsim::output::ste::write_ste(&dir, "test_pair", &result).unwrap();
    let table = dir.join("ste_test_pair_table_2295N.csv");
    assert!(table.exists());
    let (k, _) = ldp_excitation(&input, 2295.0, 10).unwrap();
    let table_case = kubo_text()
        .replace(
            "mesh_stiffness_n_per_m = 0.2587e9",
            &format!("mesh_stiffness_n_per_m = {k:e}"),
        )
        .replace(
            "kind = \"rectangular\"\npeak_to_peak_m = 2.479e-6",
            &format!(
                "kind = \"table\"\nfile = \"{}\"\n# peak_to_peak_m = 2.479e-6",
                table.display()
            ),
        )
        .replace("contact_ratio = 1.56             # Table 5.3", "");
    let a = Model::from_case(&case::parse(&table_case, Path::new("t.toml")).unwrap()).unwrap();
    let b = Model::from_case(&case::parse(&ldp_case(), Path::new("l.toml")).unwrap()).unwrap();
    for (x, y) in a.meshes[0]
        .ste_harmonics_m
        .iter()
        .zip(&b.meshes[0].ste_harmonics_m)
    {
        // The CSV holds shortest round-trip decimals, so the FFTs agree to round-off.
        assert!((x - y).norm() <= 1e-12 * y.norm().max(1e-9), "{x} vs {y}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
