//! End-to-end: the `gearsim` binary as a user runs it from a fresh clone.

use std::path::PathBuf;
use std::process::Command;

fn gearsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args(args)
        .output()
        .expect("run gearsim")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearsim_cli_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn help_is_complete() {
    let out = gearsim(&["--help"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for verb in ["sweep", "modes", "ste"] {
        assert!(text.contains(verb), "--help does not list {verb}:\n{text}");
        let sub = gearsim(&[verb, "--help"]);
        assert!(sub.status.success());
        let t = String::from_utf8_lossy(&sub.stdout);
        assert!(
            t.contains("<CASE>") && t.contains("--out"),
            "{verb} --help:\n{t}"
        );
    }
}

#[test]
fn sweep_writes_every_output_with_units_and_no_nan() {
    let dir = temp_dir("sweep");
    let out = gearsim(&["sweep", "cases/kubo.toml", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("max DSLR"), "{stdout}");
    // Piped: no progress bar on stderr.
    assert!(
        out.stderr.is_empty(),
        "stderr not quiet: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "dslr.csv",
        "dte.csv",
        "bearing_forces.csv",
        "bearing_displacements.csv",
        "dslr_test_pair.svg",
        "dte_test_pair.svg",
        "bearing_forces.svg",
        "time_history_12000rpm_up.csv",
        "time_history_12000rpm_down.svg",
    ] {
        let p = dir.join(f);
        let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(!text.to_lowercase().contains("nan"), "{f} contains NaN");
        if f.ends_with(".csv") {
            let header = text.lines().next().unwrap();
            for col in header.split(',') {
                // Counts and verdicts: the period in excitation periods, the Floquet modulus,
                // the traced curve's number.
                let unitless = [
                    "direction",
                    "status",
                    "iterations",
                    "relative_residual",
                    "period",
                    "stability",
                    "floquet_multiplier_max",
                    "curve",
                ];
                let ok = unitless.contains(&col)
                    || col.contains("dslr")
                    || col.ends_with("_regime")
                    || ["_rpm", "_hz", "_n", "_m", "_s"]
                        .iter()
                        .any(|u| col.ends_with(u));
                assert!(ok, "{f}: column {col} carries no unit");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn modes_and_ste_run_on_the_shipped_case() {
    let dir = temp_dir("modes");
    let out = gearsim(&["modes", "cases/kubo.toml", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("rigid: torsion of the drive train"),
        "{stdout}"
    );
    assert!(stdout.contains("mesh (gear-pair torsional)"), "{stdout}");
    for f in [
        "modes.csv",
        "mode_shapes.csv",
        "interference.csv",
        "campbell.csv",
        "campbell.svg",
        "rigid_modes.csv",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let out = gearsim(&["ste", "cases/kubo.toml", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "ste_test_pair_positions.csv",
        "ste_test_pair_summary.csv",
        "ste_test_pair_harmonics.csv",
        "ste_test_pair_ste.svg",
        "ste_test_pair_stiffness.svg",
        "ste_test_pair_harmonics.svg",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_a_clear_error_not_a_panic() {
    let dir = temp_dir("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string("cases/kubo.toml")
        .unwrap()
        .replace("driven = \"gear\"", "driven = \"wheel\"");
    let p = dir.join("bad.toml");
    std::fs::write(&p, text).unwrap();
    for verb in ["sweep", "modes", "ste"] {
        let out = gearsim(&[verb, p.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1), "{verb}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("bad.toml")
                && err.contains("meshes[0].driven")
                && err.contains("\"wheel\" is not defined"),
            "{verb}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    let out = gearsim(&["sweep", "no/such/case.toml"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/case.toml"));
    let _ = std::fs::remove_dir_all(&dir);
}
