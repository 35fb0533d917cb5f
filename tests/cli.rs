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
    let case = unconvergeable_case(&dir);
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
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("cases/lin.toml: analysis.harmonics: must lie in 1..=200, got 0"),
        "{said}"
    );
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

/// The fields of one CSV line (quoted fields may hold commas; no line breaks in them).
fn csv_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut field)),
            _ => field.push(ch),
        }
    }
    fields.push(field);
    fields
}

/// The values of column `name` of a CSV file.
fn csv_column(path: &std::path::Path, name: &str) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = csv_fields(lines.next().unwrap());
    let c = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("{}: no column {name}", path.display()));
    lines.map(|l| csv_fields(l)[c].clone()).collect()
}

fn json_of(out: &std::process::Output) -> serde_json::Value {
    let stdout = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not one JSON object ({e}):\n{stdout}\nstderr:\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

#[test]
fn quiet_prints_nothing_on_success() {
    let dir = temp_dir("quiet");
    for (args, sub) in [
        (
            vec![
                "sweep",
                "cases/kubo.toml",
                "--speeds",
                "5000:6000:500",
                "--quiet",
            ],
            "sweep",
        ),
        (vec!["--quiet", "modes", "cases/kubo.toml"], "modes"),
        (vec!["ste", "cases/kubo.toml", "-q"], "ste"),
    ] {
        let out_dir = dir.join(sub);
        let mut a = args.clone();
        a.extend(["--out", out_dir.to_str().unwrap()]);
        let out = gearsim(&a);
        assert_eq!(out.status.code(), Some(0), "{a:?}");
        assert!(
            out.stdout.is_empty() && out.stderr.is_empty(),
            "{a:?} not quiet:\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out_dir.join(format!("manifest_{sub}.toml")).is_file());
    }
    // Errors still show.
    let out = gearsim(&["sweep", "no/such/case.toml", "--quiet"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/case.toml"));
    // --verbose says more than the default: the solver settings and the timings.
    let out = gearsim(&[
        "sweep",
        "cases/kubo.toml",
        "--speeds",
        "5000:6000:500",
        "--verbose",
        "--out",
        dir.join("verbose").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("settings:") && text.contains("timings:") && text.contains("max DSLR"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--json`: stdout is one JSON object (the human summary goes to stderr), whose maxima are
/// those of the written tables; `--speeds` gives exactly the requested grid.
#[test]
fn json_summary_parses_and_agrees_with_the_written_tables() {
    let dir = temp_dir("json");
    let out_dir = dir.join("sweep");
    let out = gearsim(&[
        "sweep",
        "cases/kubo.toml",
        "--stepped",
        "--speeds",
        "9000:13000:250",
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let j = json_of(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("max DSLR"));
    assert_eq!(j["command"], "sweep");
    assert_eq!(j["case"], "kubo");
    assert_eq!(j["exit_status"], 0);
    assert_eq!(j["status"], "complete");
    assert!(j["solve_time_s"].as_f64().unwrap() >= 0.0);
    let files: Vec<&str> = j["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(files.iter().any(|f| f.ends_with("dslr.csv")), "{files:?}");
    for f in &files {
        assert!(std::path::Path::new(f).is_file(), "{f} listed but missing");
    }
    // The grid: 9000, 9250, ..., 13000 in each direction, nothing else.
    let dslr = out_dir.join("dslr.csv");
    let speeds = csv_column(&dslr, "speed_rpm");
    let directions = csv_column(&dslr, "direction");
    let expected: Vec<f64> = (0..17).map(|i| 9000.0 + 250.0 * i as f64).collect();
    for dir_name in ["up", "down"] {
        let mut got: Vec<f64> = speeds
            .iter()
            .zip(&directions)
            .filter(|(_, d)| *d == dir_name)
            .map(|(s, _)| s.parse().unwrap())
            .collect();
        got.sort_by(f64::total_cmp);
        assert_eq!(got, expected, "{dir_name}");
    }
    // Per branch: the largest dslr_max of the stable converged rows of dslr.csv.
    let values = csv_column(&dslr, "test_pair_dslr_max");
    let status = csv_column(&dslr, "status");
    let stability = csv_column(&dslr, "stability");
    let branches = j["branches"].as_array().unwrap();
    assert_eq!(branches.len(), 2);
    for b in branches {
        let name = b["direction"].as_str().unwrap();
        let (mut best, mut at) = (f64::NEG_INFINITY, f64::NAN);
        for i in 0..values.len() {
            if directions[i] == name && status[i] == "converged" && stability[i] != "unstable" {
                let v: f64 = values[i].parse().unwrap();
                if v > best {
                    best = v;
                    at = speeds[i].parse().unwrap();
                }
            }
        }
        let m = &b["meshes"][0];
        assert_eq!(m["mesh"], "test_pair");
        assert_eq!(m["max_dslr"].as_f64().unwrap(), best, "{name}");
        assert_eq!(m["max_dslr_speed_rpm"].as_f64().unwrap(), at, "{name}");
        assert_eq!(b["points"], 17);
        let counted = ["converged", "not_converged", "unstable", "not_periodic"]
            .iter()
            .map(|k| b[k].as_u64().unwrap())
            .sum::<u64>();
        assert_eq!(counted, 17, "{name}: counts add up");
    }
    // modes: the natural frequencies of modes.csv.
    let modes_dir = dir.join("modes");
    let out = gearsim(&[
        "modes",
        "cases/kubo.toml",
        "--json",
        "--out",
        modes_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let j = json_of(&out);
    let csv: Vec<f64> = csv_column(&modes_dir.join("modes.csv"), "frequency_hz")
        .iter()
        .map(|s| s.parse().unwrap())
        .collect();
    let json: Vec<f64> = j["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .collect();
    assert_eq!(json, csv);
    assert_eq!(j["dof"], 84);
    // An error is a JSON object too, with exit status 1.
    let out = gearsim(&["modes", "no/such/case.toml", "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let j = json_of(&out);
    assert_eq!(j["exit_status"], 1);
    assert!(j["error"].as_str().unwrap().contains("no/such/case.toml"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_speed_ranges_are_refused_naming_the_option() {
    for (range, says) in [
        ("6000:5000:100", "below the start"),
        ("5000:6000:0", "step must be > 0"),
        ("5000:6000:-10", "step must be > 0"),
        ("5000:six:100", "is not a number"),
        ("5000:6000", "start:stop:step"),
        ("1:1000000:0.001", "above the limit"),
    ] {
        for verb in ["sweep", "simulate"] {
            let mut args = vec![verb, "cases/kubo.toml", "--speeds", range];
            if verb == "simulate" {
                args.push("--sweep");
            }
            let out = gearsim(&args);
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
            assert!(
                err.contains("--speeds") && err.contains(says),
                "{args:?}: {err}"
            );
        }
    }
}

/// A copy of cases/lin.toml whose tolerance no point can reach (a relative tolerance of
/// 1e-300 is below round-off), on a short grid: every speed point ends not_converged.
fn unconvergeable_case(dir: &std::path::Path) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let text = std::fs::read_to_string("cases/lin.toml").unwrap();
    let edited = text
        .replace("tolerance = 1e-9", "tolerance = 1e-300")
        .replace("speed_start_rpm = 1000.0", "speed_start_rpm = 9000.0")
        .replace("speed_stop_rpm = 16000.0", "speed_stop_rpm = 10000.0")
        .replace("speed_step_rpm = 50.0", "speed_step_rpm = 500.0");
    assert_ne!(edited, text);
    let case = dir.join("unreachable_tolerance.toml");
    std::fs::write(&case, edited).unwrap();
    case
}

/// Exit codes of every command (docs/cli.md): 0 complete, 1 input error, 2 written but
/// incomplete; and the JSON's exit_status says the same.
#[test]
fn exit_codes_of_every_command() {
    let dir = temp_dir("exit_codes");
    let case = unconvergeable_case(&dir);
    let case = case.to_str().unwrap();
    // 2: sweep (JSON too), study over the unconvergeable case.
    let out = gearsim(&[
        "sweep",
        case,
        "--stepped",
        "--json",
        "--out",
        dir.join("sweep").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let j = json_of(&out);
    assert_eq!(j["exit_status"], 2);
    assert_eq!(j["status"], "incomplete");
    assert!(j["branches"][0]["not_converged"].as_u64().unwrap() > 0);
    let study = dir.join("study.toml");
    std::fs::write(
        &study,
        format!(
            "base = {case:?}\ntitle = \"unconvergeable\"\n[analysis]\ncontinuation = {{ enabled = false }}\n\n[[vary]]\nfield = \"meshes[0].damping_ratio\"\nvalues = [0.05, 0.1]\n"
        ),
    )
    .unwrap();
    let out = gearsim(&[
        "study",
        study.to_str().unwrap(),
        "--json",
        "--out",
        dir.join("study").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let j = json_of(&out);
    assert_eq!(j["exit_status"], 2);
    assert!(
        j["studies"][0]["variants"][0]["not_converged"]
            .as_u64()
            .unwrap()
            > 0
    );
    // summary.md: counts are whole numbers, printed without decimals.
    let md = std::fs::read_to_string(dir.join("study").join("summary.md")).unwrap();
    let mut lines = md.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split('|')
        .map(|c| c.trim().to_string())
        .collect();
    let c = header
        .iter()
        .position(|h| h == "not_converged_points")
        .expect("summary.md has not_converged_points");
    for row in lines.skip(1) {
        let cell = row.split('|').nth(c).unwrap().trim();
        assert!(
            !cell.contains('.') && cell.parse::<u64>().unwrap() > 0,
            "count {cell:?} in {row}"
        );
    }
    // 1: an input error, for every command.
    for args in [
        vec!["sweep", "no/such/case.toml"],
        vec!["modes", "no/such/case.toml"],
        vec!["ste", "no/such/case.toml"],
        vec!["simulate", "no/such/case.toml", "--speed", "5000"],
        vec!["study", "no/such/study.toml"],
    ] {
        let out = gearsim(&args);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/"));
    }
    // 0: complete runs of every command are checked in the tests above and below.
    let _ = std::fs::remove_dir_all(&dir);
}

/// The study's resonance speed is the main DSLR peak near the gear-pair mode, not a narrow
/// side peak (docs/study.md): case study IX at backlash 0.005 mm, zeta 0.1 has its largest
/// DSLR at 1 400 rpm (a mesh harmonic meeting the motor mode), the main resonance near the
/// gear-pair mode's 14 841 rpm.
#[test]
fn study_resonance_speed_is_the_main_peak_near_the_gear_pair_mode() {
    let dir = temp_dir("resonance");
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::canonicalize("cases/kubo.toml").unwrap();
    let text = std::fs::read_to_string("cases/studies/tooth_separation.toml").unwrap();
    let edited = text
        .replace("base = \"../kubo.toml\"", &format!("base = {:?}", base))
        .replace("speed_start_rpm = 1000.0", "speed_start_rpm = 1400.0")
        .replace("speed_stop_rpm = 25000.0", "speed_stop_rpm = 15800.0")
        .replace("speed_step_rpm = 200.0", "speed_step_rpm = 800.0")
        .replace(
            "values = [0.0, 0.005e-3, 0.05e-3, 0.1e-3]",
            "values = [0.005e-3]",
        )
        .replace(
            "label_values = [0.0, 0.005, 0.05, 0.1]",
            "label_values = [0.005]",
        )
        .replace("values = [0.1, 0.08]", "values = [0.1]");
    let study = dir.join("tooth_separation_reduced.toml");
    std::fs::write(&study, &edited).unwrap();
    let out_dir = dir.join("out");
    let out = gearsim(&[
        "study",
        study.to_str().unwrap(),
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j = json_of(&out);
    let v = &j["studies"][0]["variants"][0];
    let mode_rpm = v["mesh_mode_resonance_rpm"].as_f64().unwrap();
    let m = &v["meshes"][0];
    let resonance = m["resonance_speed_rpm"].as_f64().unwrap();
    println!(
        "gear-pair mode {mode_rpm:.0} rpm, resonance {resonance:.0} rpm, max DSLR {} at {} rpm",
        m["max_dslr"], m["max_dslr_speed_rpm"]
    );
    assert!((mode_rpm - 14841.0).abs() < 50.0, "{mode_rpm}");
    // Backlash softens the mesh: the peak lies a little below the linear mode.
    assert!(
        resonance < mode_rpm && resonance > 0.85 * mode_rpm,
        "{resonance}"
    );
    // Independently, from sweeps.csv: the largest DSLR of the grid at or above 5 000 rpm
    // (well clear of the motor-mode peak) is at the resonance speed.
    let sweeps = out_dir.join("sweeps.csv");
    let speeds = csv_column(&sweeps, "speed_rpm");
    let dslr = csv_column(&sweeps, "dslr_max");
    let status = csv_column(&sweeps, "status");
    let (mut best, mut at) = (f64::NEG_INFINITY, f64::NAN);
    for i in 0..speeds.len() {
        let s: f64 = speeds[i].parse().unwrap();
        if s >= 5000.0 && status[i] != "not_converged" && status[i] != "unstable" {
            let d: f64 = dslr[i].parse().unwrap();
            if d > best {
                (best, at) = (d, s);
            }
        }
    }
    assert_eq!(resonance, at, "main peak {best} at {at} rpm");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fold has a Floquet multiplier at +1 exactly. cases/two_stage.toml's 8 harmonics are too
/// few for its superharmonic resonance near 1 110 rpm: one of the balance's folds there
/// carries a multiplier 0.31 away from +1, and the summary says so (and `--json` lists it).
/// With 16 harmonics the resonance's folds move by up to 11 rpm, the two analyses agree
/// (within 0.03 of +1) and the check is silent.
#[test]
fn folds_where_balance_and_floquet_disagree_are_named() {
    let dir = temp_dir("fold_check");
    let run = |harmonics: &str, name: &str| {
        let out = gearsim(&[
            "sweep",
            "cases/two_stage.toml",
            "--speeds",
            "1050:1250:5",
            "--harmonics",
            harmonics,
            "--json",
            "--out",
            dir.join(name).to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(0), "{out:?}");
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        (json_of(&out), stderr)
    };
    let (j, stderr) = run("8", "h8");
    let listed = j["folds_disagreeing"].as_array().expect("array").clone();
    assert!(!listed.is_empty(), "{j}");
    for f in &listed {
        let (re, im) = (
            f["multiplier_re"].as_f64().unwrap(),
            f["multiplier_im"].as_f64().unwrap(),
        );
        assert!(((re - 1.0).powi(2) + im * im).sqrt() > 0.05, "{f}");
    }
    assert!(
        stderr.contains("fold(s) the Floquet multiplier nearest +1 is far from it"),
        "{stderr}"
    );
    // The same folds in bifurcations.csv, with the multiplier that the check read.
    let types = csv_column(&dir.join("h8").join("bifurcations.csv"), "type");
    assert!(types.iter().filter(|t| *t == "fold").count() >= listed.len());
    let (j, stderr) = run("16", "h16");
    assert_eq!(
        j["folds_disagreeing"].as_array().map(|a| a.len()),
        Some(0),
        "{j}"
    );
    assert!(!stderr.contains("is far from it"), "{stderr}");
    let re = csv_column(&dir.join("h16").join("bifurcations.csv"), "multiplier_re");
    let im = csv_column(&dir.join("h16").join("bifurcations.csv"), "multiplier_im");
    let types = csv_column(&dir.join("h16").join("bifurcations.csv"), "type");
    let mut folds = 0;
    for ((t, re), im) in types.iter().zip(&re).zip(&im) {
        if t == "fold" {
            let (re, im): (f64, f64) = (re.parse().unwrap(), im.parse().unwrap());
            assert!(((re - 1.0).powi(2) + im * im).sqrt() < 0.03, "{re} {im}");
            folds += 1;
        }
    }
    assert!(folds >= 2, "{types:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A traced sweep writes the same tables on one thread as on several. Its curve points'
/// states and stability, its events (folds, stability changes, period doublings), its DSLR
/// peaks and the condensation of its grid are made in parallel and put back in order, and
/// each branch's rows reach the writers from a thread of their own (docs/sweep.md, "Speed,
/// ninth session"). cases/two_stage.toml has folds, Neimark-Sacker points and peaks;
/// cases/light_pair.toml period doublings and a period-2 curve.
#[test]
fn a_traced_sweep_writes_the_same_tables_on_any_number_of_threads() {
    for (case, kinds) in [
        ("cases/two_stage.toml", &["fold", "neimark_sacker"][..]),
        ("cases/light_pair.toml", &["fold", "period_doubling"][..]),
    ] {
        let name = std::path::Path::new(case)
            .file_stem()
            .and_then(|s| s.to_str())
            .expect("case name");
        let run = |threads: &str| {
            let dir = temp_dir(&format!("threads_{name}_{threads}"));
            let out = Command::new(env!("CARGO_BIN_EXE_gearsim"))
                .env("RAYON_NUM_THREADS", threads)
                .args(["sweep", "-q", case, "--out", dir.to_str().unwrap()])
                .output()
                .expect("run gearsim");
            assert!(
                out.status.success(),
                "{case} on {threads} thread(s): {}",
                String::from_utf8_lossy(&out.stderr)
            );
            dir
        };
        let (one, three) = (run("1"), run("3"));
        let bifurcations = csv_column(&one.join("bifurcations.csv"), "type");
        for kind in kinds {
            assert!(
                bifurcations.iter().any(|t| t == kind),
                "{case}: no {kind} to locate in parallel: {bifurcations:?}"
            );
        }
        assert!(
            csv_column(&one.join("branches.csv"), "point")
                .iter()
                .any(|p| p == "peak"),
            "{case}: no DSLR peak refined"
        );
        let mut tables: Vec<_> = std::fs::read_dir(&one)
            .expect("output folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        tables.sort();
        assert!(tables.len() >= 7, "{case}: {tables:?}");
        for table in &tables {
            let file = table.file_name().expect("file name");
            let a = std::fs::read(table).expect("one-thread table");
            let b = std::fs::read(three.join(file)).expect("three-thread table");
            assert!(
                a == b,
                "{case}: {} differs between one and three threads",
                file.to_string_lossy()
            );
        }
        let _ = std::fs::remove_dir_all(&one);
        let _ = std::fs::remove_dir_all(&three);
    }
}
