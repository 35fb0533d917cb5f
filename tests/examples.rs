//! The three examples run as a user runs them, their printed lines checked: against the golden
//! files of the same case (which have their own physics checks), against linear superposition
//! (a linear mesh's dynamic load does not depend on the static load), and against each other
//! (the rig built in code and the case file give the same peak).

use std::path::Path;

#[allow(dead_code)]
#[path = "../examples/load_and_sweep.rs"]
mod load_and_sweep;

#[allow(dead_code)]
#[path = "../examples/case_in_code.rs"]
mod case_in_code;

#[allow(dead_code)]
#[path = "../examples/parameter_loop.rs"]
mod parameter_loop;

/// The example's output as text.
fn output_of(run: impl FnOnce(&mut Vec<u8>) -> Result<(), Box<dyn std::error::Error>>) -> String {
    let mut out = Vec::new();
    run(&mut out).expect("the example runs");
    String::from_utf8(out).expect("UTF-8 output")
}

/// The numbers of a line, in order ("mode 7:   4781.3 Hz" -> [7, 4781.3]).
fn numbers(line: &str) -> Vec<f64> {
    line.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .filter_map(|w| w.parse().ok())
        .collect()
}

/// A column of a golden CSV file, by name.
fn golden_column(file: &str, column: &str) -> Vec<String> {
    let text = std::fs::read_to_string(Path::new("tests/golden").join(file)).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let c = header.iter().position(|h| *h == column).unwrap();
    lines
        .map(|l| l.split(',').nth(c).unwrap().to_string())
        .collect()
}

#[test]
fn load_and_sweep_prints_the_golden_peak_of_its_grid() {
    let out = output_of(|o| load_and_sweep::run(Path::new("cases/kubo.toml"), o));
    let line = out
        .lines()
        .find(|l| l.starts_with("test_pair: max DSLR"))
        .unwrap_or_else(|| panic!("no peak line in {out:?}"));
    let v = numbers(line);
    let (dslr, speed) = (v[0], v[1]);
    // The sweep traces the solution curve and locates its peaks between grid points, so on
    // its coarse grid the example finds the same peak as the golden sweep (50 rpm grid): the
    // largest stable DSLR on the golden traced curve.
    let golden = std::fs::read_to_string("tests/golden/kubo_branches.csv").unwrap();
    let mut lines = golden.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c_speed, c_stability, c_dslr) = (
        col("speed_rpm"),
        col("stability"),
        col("test_pair_dslr_max"),
    );
    let (golden_speed, golden_dslr) = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[c_stability] == "stable")
        .map(|r| {
            (
                r[c_speed].parse::<f64>().unwrap(),
                r[c_dslr].parse::<f64>().unwrap(),
            )
        })
        .fold((f64::NAN, f64::MIN), |a, b| if b.1 > a.1 { b } else { a });
    // Printed to 3 decimals and to the rpm.
    assert!(
        (dslr - golden_dslr).abs() <= 5e-4 && (speed - golden_speed).abs() <= 0.5,
        "example {dslr} at {speed} rpm, golden peak {golden_dslr} at {golden_speed} rpm"
    );
}

#[test]
fn case_in_code_prints_the_golden_modes_and_the_file_cases_peak() {
    let out = output_of(|o| case_in_code::run(o));
    let golden: Vec<f64> = golden_column("kubo_modes.csv", "frequency_hz")
        .iter()
        .map(|f| f.parse().unwrap())
        .collect();
    let modes: Vec<Vec<f64>> = out
        .lines()
        .filter(|l| l.starts_with("mode "))
        .map(numbers)
        .collect();
    assert_eq!(modes.len(), 8, "{out}");
    for m in &modes {
        let (number, hz) = (m[0] as usize, m[1]);
        // Printed to 0.1 Hz.
        assert!(
            (hz - golden[number - 1]).abs() <= 0.051,
            "mode {number}: {hz} Hz, golden {}",
            golden[number - 1]
        );
    }
    // The gear-pair resonance line: mode frequency x 60 / 25 teeth.
    let pair = numbers(
        out.lines()
            .find(|l| l.starts_with("gear-pair mode"))
            .expect("gear-pair line"),
    );
    assert!((pair[1] - pair[0] * 60.0 / 25.0).abs() <= 1.0, "{pair:?}");
    // The same sweep of the same rig read from the file (parameter_loop's nominal variant,
    // computed here the same way) gives the same peak.
    let peak = numbers(
        out.lines()
            .find(|l| l.starts_with("test_pair: max DSLR"))
            .expect("peak line"),
    );
    let loop_out = output_of(|o| parameter_loop::run(o));
    let nominal = loop_out
        .lines()
        .map(|l| l.split(',').map(|x| x.parse::<f64>()).collect::<Vec<_>>())
        .filter_map(|r| r.into_iter().collect::<Result<Vec<f64>, _>>().ok())
        .find(|r| r[0] == 1e-4 && r[1] == 2295.0)
        .expect("nominal variant");
    assert!(
        (peak[0] - nominal[2]).abs() < 6e-4,
        "{peak:?} vs {nominal:?}"
    );
    assert_eq!(peak[1], nominal[3]);
}

#[test]
fn parameter_loop_obeys_linear_superposition_without_backlash() {
    let out = output_of(|o| parameter_loop::run(o));
    let mut lines = out.lines();
    assert_eq!(
        lines.next(),
        Some("backlash_m,static_load_n,max_dslr,resonance_speed_rpm")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 9);
    // Backlash 0 is a linear mesh: the dynamic part of the mesh force, (DSLR - 1) W, is the
    // same at every static load, and so is the resonance speed.
    let linear: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == 0.0).collect();
    assert_eq!(linear.len(), 3);
    let dynamic_n = |r: &Vec<f64>| (r[2] - 1.0) * r[1];
    for r in &linear[1..] {
        let (a, b) = (dynamic_n(linear[0]), dynamic_n(r));
        // DSLR printed to 6 decimals: 1e-6 x 4590 N at most.
        assert!(
            (a - b).abs() <= 5e-6 * r[1] + 1e-9 * a.abs(),
            "dynamic load {a} N at {} N, {b} N at {} N",
            linear[0][1],
            r[1]
        );
        assert_eq!(r[3], linear[0][3]);
    }
    // With backlash the teeth separate at the light load and the peak differs from the
    // linear mesh's there (the loop shows something the linear model does not).
    let light = |backlash: f64| {
        rows.iter()
            .find(|r| r[0] == backlash && r[1] == 1147.5)
            .unwrap()[2]
    };
    assert!((light(1e-4) - light(0.0)).abs() > 1e-3);
}
