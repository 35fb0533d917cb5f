//! `gearsim optimize` (docs/optimize.md): the optimiser against optima located independently
//! in the test (a dense scan and golden-section refinement of the same quantity), bounds, bad
//! input, and the shipped file end to end through the binary.

use std::path::{Path, PathBuf};

use gearsim::optimize;

fn kubo() -> String {
    format!("{}/cases/kubo.toml", env!("CARGO_MANIFEST_DIR"))
}

/// An optimisation of the tied linear long relief on Kubo's rig, `[optimize]` extra lines
/// and the variable's bounds given. A short speed grid around the main resonance.
fn relief_file(optimize_lines: &str, lower: f64, upper: f64) -> String {
    format!(
        r#"base = "{base}"
remove = ["meshes[0].mesh_stiffness_n_per_m"]
[set]
"meshes[0].ste" = {{ kind = "ldp" }}
"meshes[0].ldp.pinion.tip_relief" = {{ kind = "linear", amount_m = 0.0, start = "long" }}
"meshes[0].ldp.gear.tip_relief" = {{ kind = "linear", amount_m = 0.0, start = "long" }}
"meshes[0].ldp.analysis.positions_per_mesh_cycle" = 32
"meshes[0].ldp.analysis.slices_across_face" = 4
[analysis]
speed_start_rpm = 9000.0
speed_stop_rpm = 12500.0
speed_step_rpm = 250.0
sweep = "forward"
continuation = {{ enabled = false }}
time_history_speeds_rpm = []
[optimize]
objective = "max_dslr"
{optimize_lines}
[[optimize.variables]]
name = "relief_um"
fields = ["meshes[0].ldp.pinion.tip_relief.amount_m", "meshes[0].ldp.gear.tip_relief.amount_m"]
scale = 1e-6
lower = {lower}
upper = {upper}
"#,
        base = kubo()
    )
}

/// First STE harmonic (m) at 2295 N of Kubo's rig with the tied relief `amount_um`, computed
/// here from the case and the LDP directly (not through gearsim::optimize).
fn ste_h1_m(amount_um: f64) -> f64 {
    use gearsim::ldp::{ProfileRelief, ReliefKind, ReliefStart};
    let loaded = gearsim::case::load(Path::new(&kubo()))
        .unwrap()
        .edit(|c| {
            let ldp = c.meshes[0].ldp.as_mut().unwrap();
            let relief = ProfileRelief {
                kind: ReliefKind::Linear,
                amount_m: amount_um * 1e-6,
                start: ReliefStart::Long,
            };
            ldp.pinion.tip_relief = Some(relief);
            ldp.gear.tip_relief = Some(relief);
            ldp.analysis.positions_per_mesh_cycle = 32;
            ldp.analysis.slices_across_face = 4;
        })
        .unwrap();
    let mut input = gearsim::model::resolved_ldp_input(&loaded, 0).unwrap();
    input.analysis.loads_n = vec![2295.0];
    let r = gearsim::ldp::analyze(&input).unwrap();
    r.load_cases[0].harmonics.amplitudes_m[1]
}

/// Golden-section minimum of `f` on [a, b] down to `tol`.
fn golden(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > tol {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

#[test]
fn static_optimum_is_the_relief_that_cancels_the_first_ste_harmonic() {
    // Independent: a scan every 0.5 um over 0-24 um, then golden section inside the bracket.
    let grid: Vec<f64> = (0..=48).map(|k| k as f64 * 0.5).collect();
    let h1: Vec<f64> = grid.iter().map(|&a| ste_h1_m(a)).collect();
    let k = (0..grid.len())
        .min_by(|&i, &j| h1[i].total_cmp(&h1[j]))
        .unwrap();
    let reference = golden(ste_h1_m, grid[k - 1], grid[k + 1], 1e-3);
    let h1_ref = ste_h1_m(reference);
    println!(
        "h1 minimum at {reference:.4} um: {h1_ref:.3e} m (h1 without relief {:.3e} m)",
        h1[0]
    );
    // The harmonic is cancelled there (a V-shaped zero, not a shallow minimum).
    assert!(h1_ref < 0.01 * h1[0], "{h1_ref} against {}", h1[0]);

    let text = relief_file(
        "loads_n = [2295.0]\nstatic_objective = \"ste_h1\"",
        0.0,
        24.0,
    );
    let o = optimize::parse(&text, Path::new("static_test.toml")).unwrap();
    let r = optimize::run(&o).unwrap();
    let x = r.static_optimum.x[0];
    println!(
        "optimiser: static optimum {x:.4} um (h1 {:.3e} m, {} evaluations, {}), dynamic {:.4} um",
        r.static_optimum.static_ste.ste_h1_m,
        r.static_optimum.evaluations,
        r.static_optimum.termination,
        r.dynamic.x[0]
    );
    // x_tolerance 0.005 of the 24 um range: Brent's bracket below 0.12 um.
    assert!((x - reference).abs() < 0.15, "{x} against {reference}");
    assert!(r.static_optimum.static_ste.ste_h1_m < 0.05 * h1[0]);
}

#[test]
fn dynamic_optimum_matches_a_dense_scan_of_the_worst_max_dslr() {
    let text = relief_file(
        "loads_n = [2295.0, 4590.0]\ncombine = \"worst\"\nscan_points = 9\nmax_evaluations = 16",
        0.0,
        24.0,
    );
    let o = optimize::parse(&text, Path::new("dynamic_test.toml")).unwrap();
    let r = optimize::run(&o).unwrap();
    let (x, f) = (r.dynamic.x[0], r.dynamic.objective);
    println!(
        "optimiser: {x:.4} um, worst max DSLR {f:.4} ({})",
        r.dynamic.termination
    );
    // Independent: a study (gearsim::study, not the optimiser) over 0-24 um every 0.25 um at
    // both loads; the worst of the two at each amount.
    let study_text = |load: f64| {
        let t = relief_file("loads_n = [1.0]", 0.0, 1.0);
        let head = t.split("[optimize]").next().unwrap().to_string();
        format!(
            "{head}\n[[vary]]\nfields = [\"meshes[0].ldp.pinion.tip_relief.amount_m\", \"meshes[0].ldp.gear.tip_relief.amount_m\"]\n\
             values = [{}]\n\n[[vary]]\nfield = \"meshes[0].static_load_n\"\nvalues = [{load}]\n",
            (0..=96)
                .map(|k| {
                    let a = k as f64 * 0.25e-6;
                    format!("[{a:e}, {a:e}]")
                })
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let worst: Vec<f64> = {
        let runs: Vec<Vec<f64>> = [2295.0, 4590.0]
            .iter()
            .map(|&w| {
                let s = gearsim::study::parse(&study_text(w), Path::new("scan.toml")).unwrap();
                gearsim::study::run(&s).unwrap().column("max_dslr").unwrap()
            })
            .collect();
        runs[0]
            .iter()
            .zip(&runs[1])
            .map(|(a, b)| a.max(*b))
            .collect()
    };
    let k = (0..worst.len())
        .min_by(|&i, &j| worst[i].total_cmp(&worst[j]))
        .unwrap();
    let (x_scan, f_scan) = (k as f64 * 0.25, worst[k]);
    println!("dense scan: {x_scan:.2} um, worst max DSLR {f_scan:.4}");
    // The optimiser is at least as good as the 0.25 um scan (up to the resolution of the
    // scan's own kink, a DSLR slope of about 0.1 per um times 0.125 um) and in the same place.
    assert!(f <= f_scan + 0.015, "{f} against {f_scan}");
    assert!((x - x_scan).abs() <= 0.5, "{x} against {x_scan}");
    // And it beats the static optimum on the dynamic objective.
    assert!(f <= r.static_optimum.objective + 1e-12);
}

#[test]
fn bounds_are_respected_and_an_optimum_outside_them_is_on_the_bound() {
    // The h1-cancelling relief (about 11 um) and the dynamic optimum (about 15 um) lie above
    // the upper bound of 6 um; between 0 and 6 um both objectives fall with the amount.
    let text = relief_file(
        "loads_n = [2295.0]\nmethod = \"nelder_mead\"\nmax_evaluations = 20\nscan_points = 4",
        0.0,
        6.0,
    );
    let o = optimize::parse(&text, Path::new("bounds_test.toml")).unwrap();
    let r = optimize::run(&o).unwrap();
    for e in &r.history {
        assert!(
            (0.0..=6.0).contains(&e.x[0]),
            "evaluated outside: {}",
            e.x[0]
        );
    }
    println!(
        "dynamic {:.4} um, static {:.4} um, {} evaluations",
        r.dynamic.x[0],
        r.static_optimum.x[0],
        r.history.len()
    );
    assert!(ste_h1_m(6.0) < ste_h1_m(5.5));
    assert!(r.static_optimum.x[0] > 5.9, "{}", r.static_optimum.x[0]);
    assert!(r.dynamic.x[0] > 5.9, "{}", r.dynamic.x[0]);
}

fn parse_err(text: &str) -> String {
    optimize::parse(text, Path::new("bad_optimize.toml"))
        .map(|_| ())
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_input_names_the_file_and_the_field() {
    let ok = relief_file("loads_n = [2295.0]", 0.0, 10.0);
    assert!(optimize::parse(&ok, Path::new("ok.toml")).is_ok());
    let cases = [
        (
            ok.replace("tip_relief.amount_m\", \"", "tip_relief.amout_m\", \""),
            "optimize.variables[0].fields[0]",
            "amout_m",
        ),
        (
            ok.replace(
                "\"meshes[0].ldp.gear.tip_relief.amount_m\"",
                "\"meshes[3].ldp.gear.tip_relief.amount_m\"",
            ),
            "optimize.variables[0].fields[1]",
            "past the end",
        ),
        (
            relief_file("loads_n = [2295.0]", 10.0, 2.0),
            "optimize.variables[0].lower",
            "below upper",
        ),
        (
            relief_file("loads_n = []", 0.0, 10.0),
            "optimize.loads_n",
            "empty",
        ),
        (
            relief_file("loads_n = [2295.0, -1.0]", 0.0, 10.0),
            "optimize.loads_n[1]",
            "> 0",
        ),
        (
            relief_file("loads_n = [2295.0]\nload_weights = [1.0]", 0.0, 10.0),
            "optimize.load_weights",
            "combine",
        ),
        (
            ok.replace("objective = \"max_dslr\"", "objective = \"mix\""),
            "optimize.weights",
            "needs weights",
        ),
        (
            relief_file(
                "loads_n = [2295.0]\nload_field = \"gears[0].mass_kg\"",
                0.0,
                10.0,
            ),
            "optimize.load_field",
            "not the load",
        ),
        (
            relief_file("loads_n = [2295.0]\nmesh = \"other\"", 0.0, 10.0),
            "optimize.mesh",
            "test_pair",
        ),
        (
            ok.replace("scale = 1e-6", "scale = 1e-6\nstart = 20.0"),
            "optimize.variables[0].start",
            "outside",
        ),
        (
            relief_file("loads_n = [2295.0]\nmax_evalutions = 3", 0.0, 10.0),
            "max_evalutions",
            "unknown field",
        ),
    ];
    for (text, field, what) in cases {
        let m = parse_err(&text);
        println!("{m}");
        assert!(m.starts_with("bad_optimize.toml: "), "{m}");
        assert!(
            m.contains(field) && m.contains(what),
            "{field} / {what}: {m}"
        );
    }
}

#[test]
fn shipped_file_runs_end_to_end_through_the_binary() {
    let out: PathBuf =
        std::env::temp_dir().join(format!("gearsim_optimize_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["--json", "optimize", "cases/optimize/tip_relief.toml", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    println!("{stderr}");
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let dynamic = &json["dynamic_optimum"];
    let stat = &json["static_optimum"];
    let x_dyn = dynamic["variables"]["relief_um"].as_f64().unwrap();
    let x_stat = stat["variables"]["relief_um"].as_f64().unwrap();
    assert!((0.0..=24.0).contains(&x_dyn) && (0.0..=24.0).contains(&x_stat));
    // Each optimum is the better one on its own objective.
    assert!(dynamic["objective"].as_f64().unwrap() <= stat["objective"].as_f64().unwrap());
    assert!(stat["ste_h1_m"].as_f64().unwrap() <= dynamic["ste_h1_m"].as_f64().unwrap());
    // The worst load's max DSLR is the objective.
    let worst = dynamic["loads"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["max_dslr"].as_f64().unwrap())
        .fold(f64::MIN, f64::max);
    assert_eq!(worst, dynamic["objective"].as_f64().unwrap());
    for f in [
        "optimum.csv",
        "optimum_loads.csv",
        "history.csv",
        "sensitivity.csv",
        "tradeoff.csv",
        "tradeoff_relief_um.svg",
        "summary.md",
        "manifest_optimize.toml",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let history = gearsim::output::read_csv(out.join("history.csv")).unwrap();
    for c in [
        "relief_um",
        "dynamic_objective",
        "static_objective_ste_h1_m",
        "ste_peak_to_peak_m",
        "max_dslr_load_2295_n",
        "dte_rms_m_load_4590_n",
    ] {
        assert!(
            history.column_index(c).is_some(),
            "{c}: {:?}",
            history.columns()
        );
    }
    // No point is run twice (the cache).
    let phase = history.column_index("phase").unwrap();
    let x = history.numeric_column("relief_um").unwrap();
    let mut seen = std::collections::HashSet::new();
    for (row, xi) in history.rows().iter().zip(&x) {
        let dynamic =
            !matches!(&row[phase], gearsim::output::Cell::Text(t) if t == "static_search");
        assert!(seen.insert((xi.to_bits(), dynamic)), "{xi} twice");
    }
    let svg = std::fs::read_to_string(out.join("tradeoff_relief_um.svg")).unwrap();
    assert!(svg.contains("dynamic optimum") && svg.contains("static optimum"));
    let _ = std::fs::remove_dir_all(&out);
}

/// The relief kind as a categorical choice (`[[optimize.choices]]`) on the shipped tip-relief
/// problem: both kinds optimised, the best the lower of the two optima that two single-kind
/// optimisations (the shipped file and the same with `kind = "parabolic"`) find on their own;
/// every value's optima in optimum.csv and summary.md.
#[test]
fn relief_kind_choice_reports_the_better_of_the_two_single_kind_optima() {
    // The shipped problem (linear kind in [set]) and the same file with the parabolic kind.
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/optimize/tip_relief.toml");
    let linear = std::fs::read_to_string(&shipped).unwrap();
    let parabolic = linear.replace("kind = \"linear\"", "kind = \"parabolic\"");
    assert_eq!(
        parabolic.matches("kind = \"parabolic\"").count(),
        2,
        "both members' relief kind"
    );
    let choice = format!(
        "{linear}\n[[optimize.choices]]\nname = \"relief_kind\"\nfields = [\"meshes[0].ldp.pinion.tip_relief.kind\", \"meshes[0].ldp.gear.tip_relief.kind\"]\nchoices = [\"linear\", \"parabolic\"]\n"
    );
    let run = |text: &str| optimize::run(&optimize::parse(text, &shipped).unwrap()).unwrap();
    let (rl, rp, rc) = (run(&linear), run(&parabolic), run(&choice));
    let c = rc.choice.as_ref().expect("a choice result");
    println!(
        "linear: {:.4} um, max DSLR {:.6}; parabolic: {:.4} um, max DSLR {:.6}; best {}",
        rl.dynamic.x[0], rl.dynamic.objective, rp.dynamic.x[0], rp.dynamic.objective, c.best
    );
    assert_eq!(c.outcomes.len(), 2);
    for (o, single) in c.outcomes.iter().zip([&rl, &rp]) {
        assert_eq!(o.dynamic.x, single.dynamic.x, "{}", o.value);
        assert_eq!(o.dynamic.objective, single.dynamic.objective, "{}", o.value);
        assert_eq!(o.static_optimum.x, single.static_optimum.x, "{}", o.value);
    }
    let best = if rl.dynamic.objective <= rp.dynamic.objective {
        ("linear", &rl)
    } else {
        ("parabolic", &rp)
    };
    assert_eq!(c.best, best.0);
    assert_eq!(rc.dynamic.objective, best.1.dynamic.objective);
    assert_eq!(rc.dynamic.x, best.1.dynamic.x);
    // The outputs: both values' optima, the best marked.
    let dir = std::env::temp_dir().join(format!("gearsim_opt_kind_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    gearsim::output::optimize::write_optimize(&dir, &rc).unwrap();
    let csv = std::fs::read_to_string(dir.join("optimum.csv")).unwrap();
    assert!(csv.starts_with("optimum,relief_kind,relief_um,"), "{csv}");
    assert!(csv.contains(&format!("dynamic,{},", best.0)), "{csv}");
    assert_eq!(csv.matches(",yes").count(), 1, "{csv}");
    assert_eq!(csv.lines().count(), 5, "{csv}");
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(
        md.contains("Choice relief_kind") && md.contains("parabolic"),
        "{md}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    // Bad choices name the field.
    let bad = choice.replace("\"parabolic\"]", "\"cubic\"]");
    let e = optimize::parse(&bad, &shipped).unwrap_err().to_string();
    assert!(
        e.contains("optimize.choices[0].choices[1]") && e.contains("cubic"),
        "{e}"
    );
}
