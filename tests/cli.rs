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

/// Exit codes (docs/cli.md): 0 complete, 1 input or run error, 2 ran but results incomplete.
#[test]
fn a_run_with_points_that_did_not_converge_exits_2_and_says_what_to_try() {
    let dir = temp_dir("incomplete");
    std::fs::create_dir_all(&dir).unwrap();
    // A relative tolerance of 1e-300 is below round-off: no point can converge.
    let text = std::fs::read_to_string("cases/lin.toml").unwrap();
    let case = dir.join("unreachable_tolerance.toml");
    let edited = text
        .replace("tolerance = 1e-9", "tolerance = 1e-300")
        .replace("speed_start_rpm = 1000.0", "speed_start_rpm = 9000.0")
        .replace("speed_stop_rpm = 16000.0", "speed_stop_rpm = 10000.0")
        .replace("speed_step_rpm = 50.0", "speed_step_rpm = 500.0");
    assert_ne!(edited, text);
    std::fs::write(&case, edited).unwrap();
    let out_dir = dir.join("out");
    let out = gearsim(&[
        "sweep",
        case.to_str().unwrap(),
        "--stepped",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("did not converge") || stderr.contains("no speed point converged"),
        "{stderr}"
    );
    assert!(
        stderr.contains("max_iterations"),
        "says what to try: {stderr}"
    );
    // The results are written, and the manifest says they are incomplete.
    let manifest = std::fs::read_to_string(out_dir.join("manifest_sweep.toml")).unwrap();
    assert!(manifest.contains("status = \"incomplete\""), "{manifest}");
    let dslr = std::fs::read_to_string(out_dir.join("dslr.csv")).unwrap();
    assert!(dslr.contains("not_converged"));
    assert!(!dslr.contains("NaN") && !dslr.contains("inf"));
}

#[test]
fn outputs_are_whole_or_untouched_and_one_folder_takes_one_run() {
    let dir = temp_dir("atomic");
    let d = dir.to_str().unwrap();
    let out = gearsim(&["sweep", "cases/lin.toml", "--out", d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let before = std::fs::read_to_string(dir.join("dslr.csv")).unwrap();
    let manifest = std::fs::read_to_string(dir.join("manifest_sweep.toml")).unwrap();
    assert!(manifest.contains("status = \"complete\"") && manifest.contains("dslr.csv"));
    // A run that fails (an invalid override) leaves the previous results, no staging folder
    // and no lock.
    let out = gearsim(&["sweep", "cases/lin.toml", "--harmonics", "0", "--out", d]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(dir.join("dslr.csv")).unwrap(),
        before
    );
    let hidden: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "left behind: {hidden:?}");
    // A folder held by a live run (pid 1 stands in for it) is refused in words.
    std::fs::write(dir.join(".gearsim.lock"), "1").unwrap();
    let out = gearsim(&["modes", "cases/lin.toml", "--out", d]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("another gearsim run"), "{stderr}");
    std::fs::remove_file(dir.join(".gearsim.lock")).unwrap();
    // --out naming a file.
    let file = dir.join("dslr.csv");
    let out = gearsim(&["modes", "cases/lin.toml", "--out", file.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("is a file, not a folder"), "{stderr}");
    // Another command's results in the same folder stay.
    let out = gearsim(&["modes", "cases/lin.toml", "--out", d]);
    assert!(out.status.success());
    assert_eq!(
        std::fs::read_to_string(dir.join("dslr.csv")).unwrap(),
        before
    );
    assert!(dir.join("manifest_modes.toml").exists());
}

#[test]
fn unreadable_inputs_and_type_errors_are_named() {
    for path in ["/dev/zero", "cases"] {
        let out = gearsim(&["sweep", path]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{path}: {stderr}");
        assert!(
            stderr.contains(path) && stderr.contains("cannot read"),
            "{stderr}"
        );
    }
    let dir = temp_dir("types");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string("cases/kubo.toml").unwrap();
    for (from, to, field) in [
        ("teeth = 25", "teeth = 25.5", "gears[0].teeth"),
        (
            "length_m = 0.05",
            "length_m = \"abc\"",
            "shafts[0].segments[0].length_m",
        ),
    ] {
        assert!(text.contains(from), "cases/kubo.toml has no {from:?}");
        let case = dir.join("typed.toml");
        std::fs::write(&case, text.replacen(from, to, 1)).unwrap();
        let out = gearsim(&["sweep", case.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1));
        assert!(stderr.contains(field), "{to}: {stderr}");
    }
}

/// `gearsim sweep case.toml | head`: the reader closes the pipe; the process must end quietly
/// (SIGPIPE, as other command-line tools), not panic in `println!` (it did: exit 101).
#[cfg(unix)]
#[test]
fn a_closed_stdout_ends_the_run_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let out = temp_dir("closed_stdout");
    let mut child = Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args(["modes", "cases/kubo.toml", "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read end before the first line is written.
    drop(child.stdout.take());
    let result = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        result.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {stderr}",
        result.status
    );
}

/// `simulate --truncated` as a user runs it: the modal truncation writes the same files as the
/// full integration with a DSLR close to it (the fast default mode selection: within 1e-3 at
/// this speed, tests/td_truncation.rs has the tight checks), and impossible settings are
/// refused with what to change.
#[test]
fn simulate_truncated_runs_and_refuses_impossible_settings() {
    let read = |dir: &PathBuf, column: &str| -> f64 {
        let t = gearsim::output::read_csv(dir.join("sim_10000rpm_summary.csv")).unwrap();
        t.numeric_column(column).unwrap()[0]
    };
    let full = temp_dir("sim_full");
    let truncated = temp_dir("sim_truncated");
    for (dir, extra) in [(&full, None), (&truncated, Some("--truncated"))] {
        let mut args = vec![
            "simulate",
            "cases/kubo.toml",
            "--speed",
            "10000",
            "--out",
            dir.to_str().unwrap(),
        ];
        args.extend(extra);
        let out = gearsim(&args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        for f in [
            "sim_10000rpm_summary.csv",
            "sim_10000rpm_time_history.csv",
            "sim_10000rpm_spectrum.csv",
        ] {
            assert!(dir.join(f).exists(), "{args:?}: {f} missing");
        }
    }
    let (a, b) = (
        read(&full, "test_pair_dslr_max"),
        read(&truncated, "test_pair_dslr_max"),
    );
    assert!(
        ((a - b) / a).abs() < 1e-3,
        "dslr_max full {a}, truncated {b}"
    );
    // The truncation was integrated, not the full model: its step is no longer set by the
    // 100 kHz bearing modes (92 against 638 steps per period when measured).
    let (full_steps, truncated_steps) = (
        read(&full, "accepted_steps"),
        read(&truncated, "accepted_steps"),
    );
    assert!(
        truncated_steps < full_steps / 3.0,
        "steps: full {full_steps}, truncated {truncated_steps}"
    );
    let out = gearsim(&[
        "simulate",
        "cases/kubo.toml",
        "--speed",
        "10000",
        "--truncated",
        "--cutoff-factor",
        "0.01",
        "--out",
        temp_dir("sim_low_cutoff").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("raise the cutoff"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    let out = gearsim(&[
        "simulate",
        "cases/kubo.toml",
        "--speed",
        "10000",
        "--truncated",
        "--reduced",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&truncated);
}
