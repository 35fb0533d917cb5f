//! Writers tier: CSV / Markdown / SVG outputs of `gearsim::output`.
//!
//! These tests check the file contracts the rest of gearsim relies on: CSV round trips bit for
//! bit (golden files), non-finite values never reach a file, golden comparison reports what
//! changed, and plots are produced (with their text, without "NaN") for every degenerate input
//! instead of panicking.

use std::path::PathBuf;

use gearsim::output::{
    compare_tables, read_csv, BarChart, Cell, CsvWriter, LinePlot, OutputError, Panels, Rgb, Scale,
    Series, Table,
};

/// A fresh directory for one test's files (under cargo's per-target temporary directory).
fn out_dir(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("output_writers")
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read(path: &PathBuf) -> String {
    std::fs::read_to_string(path).unwrap()
}

/// Minimal well-formedness check: every element opened is closed in order (self-closing tags
/// allowed), attribute values are quoted, and the document is one `<svg>` element.
fn assert_xml_balanced(svg: &str) {
    let body = svg.trim();
    assert!(body.starts_with("<svg"), "does not start with <svg");
    assert!(body.ends_with("</svg>"), "does not end with </svg>");
    let mut stack: Vec<String> = Vec::new();
    let mut rest = body;
    while let Some(open) = rest.find('<') {
        let close = rest[open..].find('>').expect("unterminated tag") + open;
        let tag = &rest[open + 1..close];
        assert_eq!(
            tag.matches('"').count() % 2,
            0,
            "unbalanced quotes in <{tag}>"
        );
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
        } else if !tag.ends_with('/') && !tag.starts_with('?') && !tag.starts_with('!') {
            let name = tag.split_whitespace().next().unwrap_or("").to_string();
            stack.push(name);
        }
        rest = &rest[close + 1..];
    }
    assert!(stack.is_empty(), "unclosed elements: {stack:?}");
}

fn assert_no_nan(svg: &str) {
    assert!(!svg.contains("NaN"), "SVG contains NaN");
    assert!(!svg.to_lowercase().contains("inf\""), "SVG contains inf");
}

fn sine(n: usize, amp: f64) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let x = 500.0 + 10.0 * i as f64;
            (x, amp * (1.0 + (x / 300.0).sin()))
        })
        .collect()
}

// ------------------------------------------------------------------------------ tables

#[test]
fn csv_round_trip_is_bit_exact() {
    let dir = out_dir("csv_round_trip");
    let numbers = [
        1.0 / 3.0,
        0.1 + 0.2,
        -0.0,
        1e-300,
        5e-324, // smallest subnormal
        f64::MAX,
        f64::MIN_POSITIVE,
        std::f64::consts::PI * 1e20,
        -2.5e-5,
        123_456_789.012_345_67,
        0.0,
    ];
    let texts = [
        "plain",
        "comma, inside",
        "quote \" inside",
        "12",
        "",
        "two\nlines",
        " padded ",
        "NaN",
        "a",
        "b",
        "c",
    ];
    let mut t = Table::new(["speed_rpm", "label", "dte_m"]).unwrap();
    for (i, (&v, &s)) in numbers.iter().zip(&texts).enumerate() {
        t.push_row([
            Cell::Num(v),
            Cell::from(s),
            Cell::Num(if i % 2 == 0 { -v } else { v * 0.5 }),
        ])
        .unwrap();
    }
    let path = dir.join("sub/dir/table.csv"); // parent directories are created
    t.write_csv(&path).unwrap();
    let back = read_csv(&path).unwrap();
    assert_eq!(back.columns(), t.columns());
    assert_eq!(back.n_rows(), t.n_rows());
    for (r, (a, b)) in t.rows().iter().zip(back.rows()).enumerate() {
        for (c, (x, y)) in a.iter().zip(b).enumerate() {
            match (x, y) {
                // Bit comparison: also distinguishes -0.0 from 0.0.
                (Cell::Num(x), Cell::Num(y)) => {
                    assert_eq!(x.to_bits(), y.to_bits(), "row {r} col {c}: {x} vs {y}")
                }
                (Cell::Text(x), Cell::Text(y)) => assert_eq!(x, y, "row {r} col {c}"),
                _ => panic!("row {r} col {c}: cell type changed: {x:?} -> {y:?}"),
            }
        }
    }
    // The header is a plain CSV line with the names.
    assert!(read(&path).starts_with("speed_rpm,label,dte_m\n"));
}

#[test]
fn from_numeric_columns_and_column_access() {
    let t = Table::from_numeric_columns(vec![
        ("speed_rpm", vec![1000.0, 2000.0]),
        ("dslr", vec![1.1, 1.4]),
    ])
    .unwrap();
    assert_eq!(t.n_rows(), 2);
    assert_eq!(t.numeric_column("dslr").unwrap(), vec![1.1, 1.4]);
    assert!(matches!(
        t.numeric_column("missing"),
        Err(OutputError::Column { .. })
    ));
    let bad = Table::from_numeric_columns(vec![("a", vec![1.0]), ("b", vec![1.0, 2.0])]);
    assert!(matches!(bad, Err(OutputError::Column { .. })));
    assert!(matches!(
        Table::new(["a", "a"]),
        Err(OutputError::InvalidTable { .. })
    ));
    assert!(matches!(
        Table::new(Vec::<String>::new()),
        Err(OutputError::InvalidTable { .. })
    ));
}

#[test]
fn non_finite_is_refused_naming_file_column_and_row() {
    let dir = out_dir("nan_refused");
    let mut t = Table::new(["speed_rpm", "dte_m"]).unwrap();
    t.push_row([1000.0, 1e-6]).unwrap();
    t.push_row([1100.0, 2e-6]).unwrap();
    t.push_row([1200.0, f64::NAN]).unwrap();
    let path = dir.join("dte.csv");
    let err = t.write_csv(&path).unwrap_err();
    match &err {
        OutputError::NonFinite {
            path: p,
            column,
            row,
            ..
        } => {
            assert_eq!(p, &path);
            assert_eq!(column, "dte_m");
            assert_eq!(*row, 2);
        }
        other => panic!("wrong error {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("dte.csv") && msg.contains("\"dte_m\"") && msg.contains("row 2"));
    assert!(
        !path.exists(),
        "nothing may be written when a value is refused"
    );

    let mut t = Table::new(["f_n"]).unwrap();
    t.push_row([f64::NEG_INFINITY]).unwrap();
    assert!(matches!(
        t.write_markdown(dir.join("f.md")),
        Err(OutputError::NonFinite { row: 0, .. })
    ));
}

#[test]
fn streamed_csv_is_the_table_byte_for_byte_and_a_refused_row_leaves_no_file() {
    let dir = out_dir("csv_stream");
    let mut t = Table::new(["speed_rpm", "direction", "dte_m"]).unwrap();
    let rows: Vec<Vec<Cell>> = (0..50)
        .map(|i| {
            vec![
                Cell::from(1000.0 + 0.1 * i as f64),
                Cell::from(if i % 2 == 0 { "up" } else { "1e3" }),
                Cell::from(1e-7 / (1.0 + i as f64)),
            ]
        })
        .collect();
    for r in &rows {
        t.push_row(r.clone()).unwrap();
    }
    t.write_csv(dir.join("table.csv")).unwrap();
    let mut w = CsvWriter::create(dir.join("stream.csv"), t.columns().to_vec()).unwrap();
    for r in &rows {
        w.write_cells(r).unwrap();
    }
    assert_eq!(w.rows(), 50);
    // Not in place until finished.
    assert!(!dir.join("stream.csv").exists());
    w.finish().unwrap();
    assert_eq!(
        std::fs::read(dir.join("table.csv")).unwrap(),
        std::fs::read(dir.join("stream.csv")).unwrap()
    );

    let path = dir.join("refused.csv");
    let mut w = CsvWriter::create(&path, vec!["speed_rpm".into(), "dte_m".into()]).unwrap();
    w.write_row([1000.0, 1e-6]).unwrap();
    match w.write_row([1100.0, f64::INFINITY]).unwrap_err() {
        OutputError::NonFinite {
            path: p,
            column,
            row,
            ..
        } => {
            assert_eq!(p, path);
            assert_eq!(column, "dte_m");
            assert_eq!(row, 1);
        }
        other => panic!("wrong error {other:?}"),
    }
    // Given up: later rows and finish are errors, not a silently missing file.
    assert!(matches!(
        w.write_row([1200.0, 3e-6]),
        Err(OutputError::Io { .. })
    ));
    assert!(w.finish().is_err());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("refused"))
        .collect();
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");

    // A writer dropped unfinished leaves nothing either.
    let w = CsvWriter::create(dir.join("dropped.csv"), vec!["a".into()]).unwrap();
    drop(w);
    assert!(!dir.join("dropped.csv").exists() && !dir.join("dropped.csv.partial").exists());
    assert!(matches!(
        CsvWriter::create(dir.join("bad.csv"), vec!["a".into(), "a".into()]),
        Err(OutputError::InvalidTable { .. })
    ));
}

#[test]
fn a_long_curve_is_thinned_to_its_envelope_keeping_peaks_and_gaps() {
    // 100 000 points of a sine with one sharp peak and one gap.
    let n = 100_000;
    let mut pts: Vec<(f64, f64)> = (0..n)
        .map(|i| (i as f64, (i as f64 * 1e-3).sin()))
        .collect();
    pts[61_234].1 = 7.5;
    pts[80_000].1 = f64::NAN;
    let thin = Series::line("dslr", pts.clone()).thinned(1000);
    assert!(thin.points.len() <= 2001, "{} points", thin.points.len());
    assert!(thin.points.contains(&(61_234.0, 7.5)), "the peak is kept");
    assert!(thin.points.iter().any(|p| p.1.is_nan()), "the gap is kept");
    assert!(thin.points.windows(2).all(|w| w[1].0 > w[0].0), "in order");
    let lowest = pts
        .iter()
        .filter(|p| p.1.is_finite())
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min);
    assert!(
        thin.points.iter().any(|p| p.1 == lowest),
        "the lowest point is kept"
    );
    // Short curves are untouched.
    let short: Vec<(f64, f64)> = pts[..2000].to_vec();
    assert_eq!(Series::line("s", short.clone()).thinned(1000).points, short);
}

#[test]
fn push_row_checks_width() {
    let mut t = Table::new(["a", "b"]).unwrap();
    let err = t.push_row([1.0]).unwrap_err();
    assert!(matches!(
        err,
        OutputError::RowWidth {
            row: 0,
            expected: 2,
            found: 1
        }
    ));
    assert_eq!(t.n_rows(), 0, "a refused row is not stored");
}

#[test]
fn read_csv_accepts_hand_written_files_and_reports_bad_ones() {
    let dir = out_dir("read_csv");
    let ok = dir.join("user.csv");
    std::fs::write(
        &ok,
        "\u{feff}angle_rad , ste_m\r\n0.0, 1.5e-6\r\n\r\n 0.1 ,\"note, quoted\"\r\n",
    )
    .unwrap();
    let t = read_csv(&ok).unwrap();
    assert_eq!(t.columns(), ["angle_rad", "ste_m"]);
    assert_eq!(t.rows()[0], vec![Cell::Num(0.0), Cell::Num(1.5e-6)]);
    assert_eq!(
        t.rows()[1],
        vec![Cell::Num(0.1), Cell::from("note, quoted")]
    );

    let cases = [
        ("width.csv", "a,b\n1,2\n3\n", 3, "fields"),
        ("nan.csv", "a,b\n1,NaN\n", 2, "non-finite"),
        ("quote.csv", "a\n\"open\n", 2, "not closed"),
        ("empty.csv", "\n\n", 1, "empty"),
        ("dup.csv", "a,a\n1,2\n", 1, "twice"),
    ];
    for (name, text, line_expected, needle) in cases {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        match read_csv(&p) {
            Err(OutputError::Parse { line, reason, .. }) => {
                assert_eq!(line, line_expected, "{name}: {reason}");
                assert!(reason.contains(needle), "{name}: {reason}");
            }
            other => panic!("{name}: expected a parse error, got {other:?}"),
        }
    }
    assert!(matches!(
        read_csv(dir.join("does_not_exist.csv")),
        Err(OutputError::Io { .. })
    ));
}

#[test]
fn io_error_names_the_file() {
    let dir = out_dir("io_error");
    let blocker = dir.join("not_a_dir");
    std::fs::write(&blocker, "x").unwrap();
    let mut t = Table::new(["a"]).unwrap();
    t.push_row([1.0]).unwrap();
    let err = t.write_csv(blocker.join("t.csv")).unwrap_err();
    assert!(matches!(err, OutputError::Io { .. }));
    assert!(err.to_string().contains("not_a_dir"));
}

fn golden() -> Table {
    let mut t = Table::new(["speed_rpm", "dslr", "status"]).unwrap();
    for i in 0..5 {
        let s = 1000.0 + 100.0 * i as f64;
        t.push_row([
            Cell::Num(s),
            Cell::Num(1.0 + 0.01 * i as f64),
            Cell::from("ok"),
        ])
        .unwrap();
    }
    t
}

#[test]
fn golden_compare_finds_changes_and_accepts_tolerance() {
    let expected = golden();
    assert_eq!(compare_tables(&expected, &expected, 0.0, 0.0), Ok(()));

    // Within tolerance: a relative change of 1e-9 against rel_tol 1e-6.
    let mut rows: Vec<Vec<Cell>> = expected.rows().to_vec();
    rows[2][1] = Cell::Num(1.02 * (1.0 + 1e-9));
    let near = rebuild(&expected, rows);
    assert_eq!(compare_tables(&expected, &near, 1e-6, 0.0), Ok(()));

    // A real change (1e-3 relative) is found and described.
    let mut rows: Vec<Vec<Cell>> = expected.rows().to_vec();
    rows[3][1] = Cell::Num(1.03 * 1.001);
    rows[4][2] = Cell::from("not converged");
    let changed = rebuild(&expected, rows);
    let diffs = compare_tables(&expected, &changed, 1e-6, 1e-12).unwrap_err();
    assert_eq!(diffs.len(), 2, "{diffs:?}");
    assert!(
        diffs[0].contains("\"dslr\"") && diffs[0].contains("row 3"),
        "{diffs:?}"
    );
    assert!(diffs[0].contains("1.03"), "{diffs:?}");
    assert!(diffs[1].contains("\"status\"") && diffs[1].contains("not converged"));

    // abs_tol covers values that should be zero.
    let zero = Table::from_numeric_columns(vec![("f_n", vec![0.0])]).unwrap();
    let tiny = Table::from_numeric_columns(vec![("f_n", vec![1e-14])]).unwrap();
    assert!(compare_tables(&zero, &tiny, 1e-6, 0.0).is_err());
    assert_eq!(compare_tables(&zero, &tiny, 1e-6, 1e-12), Ok(()));

    // Shape differences.
    let other = Table::from_numeric_columns(vec![("rpm", vec![0.0])]).unwrap();
    assert!(compare_tables(&zero, &other, 0.0, 0.0).unwrap_err()[0].contains("columns"));
    let longer = Table::from_numeric_columns(vec![("f_n", vec![0.0, 1.0])]).unwrap();
    assert!(compare_tables(&zero, &longer, 0.0, 0.0).unwrap_err()[0].contains("row count"));
    assert!(compare_tables(&zero, &zero, -1.0, 0.0).is_err());
    // NaN never matches, even itself.
    let nan = Table::from_numeric_columns(vec![("f_n", vec![f64::NAN])]).unwrap();
    assert!(compare_tables(&nan, &nan, 1.0, 1.0).is_err());
}

#[test]
fn golden_compare_through_files() {
    let dir = out_dir("golden_files");
    let g = golden();
    let p = dir.join("golden.csv");
    g.write_csv(&p).unwrap();
    // Exact tolerances: the round trip must not change a single bit.
    assert_eq!(compare_tables(&g, &read_csv(&p).unwrap(), 0.0, 0.0), Ok(()));
}

#[test]
fn compare_lists_at_most_fifty_differences() {
    let a = Table::from_numeric_columns(vec![("x", vec![0.0; 200])]).unwrap();
    let b = Table::from_numeric_columns(vec![("x", vec![1.0; 200])]).unwrap();
    let diffs = compare_tables(&a, &b, 0.0, 0.0).unwrap_err();
    assert_eq!(diffs.len(), 51);
    assert!(diffs[50].contains("150 more") && diffs[50].contains("200 in total"));
}

fn rebuild(template: &Table, rows: Vec<Vec<Cell>>) -> Table {
    let mut t = Table::new(template.columns().to_vec()).unwrap();
    for r in rows {
        t.push_row(r).unwrap();
    }
    t
}

#[test]
fn markdown_has_github_table_shape() {
    let dir = out_dir("markdown");
    let mut t = Table::new(["variant", "f_n_hz", "dslr"]).unwrap();
    t.push_row([
        Cell::from("module 3|wide"),
        Cell::Num(1234.5678),
        Cell::Num(std::f64::consts::PI),
    ])
    .unwrap();
    t.push_row([Cell::from("base"), Cell::Num(2.0e-7), Cell::Num(1.0)])
        .unwrap();
    let p = dir.join("t.md");
    t.write_markdown(&p).unwrap();
    let text = read(&p);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[0], "| variant | f_n_hz | dslr |");
    assert_eq!(lines[1], "| :--- | ---: | ---: |");
    assert_eq!(lines[2], "| module 3\\|wide | 1235 | 3.142 |");
    assert_eq!(lines[3], "| base | 2.000e-7 | 1.000 |");
}

// ------------------------------------------------------------------------------ plots

#[test]
fn line_plot_svg_has_text_and_no_nan() {
    let dir = out_dir("line_plot");
    let mut gappy = sine(200, 2.0);
    for i in [20, 21, 22, 90, 150] {
        gappy[i].1 = f64::NAN; // non-converged speed points
    }
    gappy[60].0 = f64::INFINITY;
    let p = dir.join("dslr.svg");
    LinePlot::new("Dynamic load <DSLR> & friends", "speed (rpm)", "DSLR (-)")
        .series(Series::line("backlash 0.1 mm", gappy))
        .series(Series::dashed("linear", sine(200, 1.5)).with_markers())
        .series(Series::scatter("jumps", sine(50, 1.0)).with_color(Rgb(0, 0, 0)))
        .ref_line(1200.0, "f_1")
        .ref_line(99_999.0, "outside (not drawn)")
        .shade_x(800.0, 900.0)
        .write_svg(&p, 900, 600)
        .unwrap();
    let svg = read(&p);
    assert_xml_balanced(&svg);
    assert_no_nan(&svg);
    for text in [
        "Dynamic load &lt;DSLR&gt; &amp; friends",
        "speed (rpm)",
        "DSLR (-)",
        "backlash 0.1 mm",
        "linear",
        "jumps",
        "f_1",
    ] {
        assert!(svg.contains(text), "missing text {text:?}");
    }
    assert!(!svg.contains("outside (not drawn)"));
}

#[test]
fn legend_only_for_named_series() {
    let dir = out_dir("legend");
    let unnamed = dir.join("unnamed.svg");
    LinePlot::new("t", "time (s)", "force (N)")
        .series(Series::line("", sine(20, 1.0)))
        .write_svg(&unnamed, 400, 300)
        .unwrap();
    let named = dir.join("named.svg");
    LinePlot::new("t", "time (s)", "force (N)")
        .series(Series::line("F", sine(20, 1.0)))
        .write_svg(&named, 400, 300)
        .unwrap();
    // The legend box is the only element drawn with this border colour.
    let legend_border = "#A0A0A0";
    assert!(read(&named).contains(legend_border));
    assert!(!read(&unnamed).contains(legend_border));
}

#[test]
fn degenerate_line_plots_never_panic() {
    let dir = out_dir("degenerate");
    let plot = |name: &str, s: Series| {
        LinePlot::new(name, "x (m)", "y (N)").series(s).write_svg(
            dir.join(format!("{name}.svg")),
            500,
            400,
        )
    };
    // Errors for nothing drawable.
    assert!(matches!(
        plot("empty", Series::line("e", vec![])),
        Err(OutputError::NoData { .. })
    ));
    assert!(matches!(
        plot(
            "all_nan",
            Series::line("n", vec![(f64::NAN, 1.0), (2.0, f64::NAN)])
        ),
        Err(OutputError::NoData { .. })
    ));
    assert!(matches!(
        LinePlot::new("none", "x", "y").write_svg(dir.join("none.svg"), 500, 400),
        Err(OutputError::NoData { .. })
    ));
    // Drawable degenerate cases succeed and produce clean SVG.
    let ok_cases: Vec<(&str, Series)> = vec![
        ("one_point", Series::line("p", vec![(3.0, 4.0)])),
        (
            "constant",
            Series::line("c", vec![(1.0, 5.0), (2.0, 5.0), (3.0, 5.0)]),
        ),
        (
            "constant_zero",
            Series::line("z", vec![(0.0, 0.0), (0.0, 0.0)]),
        ),
        (
            "huge",
            Series::line("h", vec![(1e300, -1e300), (2e300, 1e300)]),
        ),
        (
            "tiny",
            Series::line("t", vec![(1e-300, 1e-310), (2e-300, 3e-310)]),
        ),
        (
            "near_constant",
            Series::line("n", vec![(0.0, 1e10), (1.0, 1e10 + 1e-3), (2.0, 1e10)]),
        ),
        (
            "isolated",
            Series::line("i", vec![(1.0, 1.0), (2.0, f64::NAN), (3.0, 2.0)]),
        ),
    ];
    for (name, s) in ok_cases {
        plot(name, s).unwrap_or_else(|e| panic!("{name}: {e}"));
        let svg = read(&dir.join(format!("{name}.svg")));
        assert_xml_balanced(&svg);
        assert_no_nan(&svg);
    }
    // The single point of a line is still visible (as a dot).
    assert!(read(&dir.join("one_point.svg")).contains("<circle"));
    // A span that does not fit in an f64 is a typed error, not a panic.
    assert!(matches!(
        plot(
            "too_wide",
            Series::line("w", vec![(0.0, -f64::MAX), (1.0, f64::MAX)])
        ),
        Err(OutputError::InvalidPlot { .. })
    ));
}

#[test]
fn log_axes_fixed_ranges_and_bad_configuration() {
    let dir = out_dir("log_axes");
    // Many orders of magnitude, plus non-positive values that must become gaps.
    let pts: Vec<(f64, f64)> = (0..60)
        .map(|i| {
            let f = 10f64.powf(i as f64 / 10.0);
            (f, if i % 17 == 5 { 0.0 } else { 1e-9 * f * f })
        })
        .collect();
    let p = dir.join("log.svg");
    LinePlot::new("Receptance", "frequency (Hz)", "|H| (m/N)")
        .x_scale(Scale::Log10)
        .y_scale(Scale::Log10)
        .series(Series::line("H11", pts.clone()))
        .write_svg(&p, 700, 500)
        .unwrap();
    let svg = read(&p);
    assert_xml_balanced(&svg);
    assert_no_nan(&svg);
    assert!(
        svg.contains("\n1e-9\n") && svg.contains("\n1000\n"),
        "decade labels expected"
    );

    // Less than a decade on a log axis still gets ticks.
    LinePlot::new("narrow", "f (Hz)", "a")
        .x_scale(Scale::Log10)
        .series(Series::line("", vec![(2.0, 1.0), (5.0, 2.0)]))
        .write_svg(dir.join("narrow.svg"), 500, 400)
        .unwrap();

    // Fixed ranges clip points far outside without NaN or overflow.
    let p = dir.join("fixed.svg");
    LinePlot::new("zoom", "speed (rpm)", "DTE (m)")
        .series(Series::line("", vec![(-1e30, -1e30), (0.5, 0.5), (1e30, 1e30)]).with_markers())
        .x_range(0.0, 1.0)
        .y_range(0.0, 1.0)
        .write_svg(&p, 500, 400)
        .unwrap();
    assert_no_nan(&read(&p));

    let base =
        || LinePlot::new("bad", "x", "y").series(Series::line("", vec![(1.0, -1.0), (2.0, 0.0)]));
    let f = dir.join("bad.svg");
    assert!(matches!(
        base().y_scale(Scale::Log10).write_svg(&f, 500, 400),
        Err(OutputError::NoData { .. })
    ));
    assert!(matches!(
        base().x_range(2.0, 1.0).write_svg(&f, 500, 400),
        Err(OutputError::InvalidPlot { .. })
    ));
    assert!(matches!(
        base()
            .x_scale(Scale::Log10)
            .x_range(0.0, 1.0)
            .write_svg(&f, 500, 400),
        Err(OutputError::InvalidPlot { .. })
    ));
    assert!(matches!(
        base().ref_line(f64::NAN, "f_n").write_svg(&f, 500, 400),
        Err(OutputError::InvalidPlot { .. })
    ));
    assert!(matches!(
        base().shade_x(0.0, f64::INFINITY).write_svg(&f, 500, 400),
        Err(OutputError::InvalidPlot { .. })
    ));
    assert!(matches!(
        base().write_svg(&f, 10, 10),
        Err(OutputError::InvalidPlot { .. })
    ));
    assert!(!f.exists(), "failed plots leave no file");
}

#[test]
fn large_scatter_is_deduplicated_per_pixel() {
    let dir = out_dir("scatter");
    // 100 000 points of a logistic-map bifurcation diagram.
    let mut pts = Vec::with_capacity(100_000);
    for i in 0..500 {
        let r = 2.8 + 1.2 * i as f64 / 499.0;
        let mut x = 0.5;
        for _ in 0..100 {
            x = r * x * (1.0 - x);
        }
        for _ in 0..200 {
            x = r * x * (1.0 - x);
            pts.push((r, x));
        }
    }
    assert_eq!(pts.len(), 100_000);
    let p = dir.join("bif.svg");
    LinePlot::new("Bifurcation", "r (-)", "x (-)")
        .series(Series::scatter("", pts))
        .write_svg(&p, 800, 600)
        .unwrap();
    let svg = read(&p);
    let circles = svg.matches("<circle").count();
    // At most one dot per plot-area pixel (< 800 x 600) and far fewer than the 100 000 points,
    // since the periodic windows put many points on the same pixel.
    assert!(circles > 1000 && circles < 100_000, "{circles} circles");
    assert_no_nan(&svg);
}

#[test]
fn bar_chart_groups_and_errors() {
    let dir = out_dir("bars");
    let p = dir.join("harmonics.svg");
    BarChart::new(
        "DTE harmonics",
        "harmonic of mesh frequency (-)",
        "amplitude (m)",
        (1..=5).map(|k| k.to_string()),
    )
    .group("module 3 mm", vec![4e-6, 1e-6, 3e-7, f64::NAN, 1e-8])
    .colored_group(
        "module 4 mm",
        vec![3e-6, -8e-7, 2e-7, 5e-8, 2e-8],
        Rgb(200, 0, 0),
    )
    .write_svg(&p, 700, 450)
    .unwrap();
    let svg = read(&p);
    assert_xml_balanced(&svg);
    assert_no_nan(&svg);
    for text in [
        "DTE harmonics",
        "harmonic of mesh frequency (-)",
        "amplitude (m)",
        "module 3 mm",
        "module 4 mm",
        "\n3\n",
        "#C80000",
    ] {
        assert!(svg.contains(text), "missing {text:?}");
    }
    let f = dir.join("bad.svg");
    let chart = || BarChart::new("b", "k", "a", ["1", "2"]);
    assert!(matches!(
        chart().group("g", vec![1.0]).write_svg(&f, 500, 400),
        Err(OutputError::InvalidPlot { .. })
    ));
    assert!(matches!(
        chart()
            .group("g", vec![f64::NAN, f64::NAN])
            .write_svg(&f, 500, 400),
        Err(OutputError::NoData { .. })
    ));
    assert!(matches!(
        chart().write_svg(&f, 500, 400),
        Err(OutputError::NoData { .. })
    ));
    assert!(matches!(
        BarChart::new("b", "k", "a", Vec::<String>::new())
            .group("g", vec![])
            .write_svg(&f, 500, 400),
        Err(OutputError::NoData { .. })
    ));
    // All-zero and single-category charts are drawable.
    chart()
        .group("", vec![0.0, 0.0])
        .write_svg(&f, 500, 400)
        .unwrap();
    BarChart::new("b", "k", "a", ["1"])
        .group("", vec![-2.0])
        .write_svg(dir.join("one.svg"), 500, 400)
        .unwrap();
    assert_no_nan(&read(&f));
}

#[test]
fn panels_stack_time_histories() {
    let dir = out_dir("panels");
    let t: Vec<f64> = (0..400).map(|i| i as f64 * 1e-5).collect();
    let series = |f: &dyn Fn(f64) -> f64| t.iter().map(|&x| (x, f(x))).collect::<Vec<_>>();
    let p = dir.join("history.svg");
    Panels::new("Kubo case at 3000 rpm")
        .panel(
            LinePlot::new("dynamic mesh deflection", "time (s)", "p (m)")
                .series(Series::line("", series(&|x| 1e-5 * (2000.0 * x).sin())))
                .shade_x(1e-3, 2e-3),
        )
        .panel(
            LinePlot::new("mesh force", "time (s)", "F (N)").series(Series::line(
                "",
                series(&|x| 1e3 * (1.0 + (2000.0 * x).cos()).max(0.0)),
            )),
        )
        .panel(
            LinePlot::new("DTE", "time (s)", "DTE (m)")
                .series(Series::line("DTE", series(&|x| 2e-6 * (4000.0 * x).sin()))),
        )
        .write_svg(&p, 800, 900)
        .unwrap();
    let svg = read(&p);
    assert_xml_balanced(&svg);
    assert_no_nan(&svg);
    for text in [
        "Kubo case at 3000 rpm",
        "dynamic mesh deflection",
        "mesh force",
        "DTE (m)",
        "F (N)",
    ] {
        assert!(svg.contains(text), "missing {text:?}");
    }
    assert!(matches!(
        Panels::new("x").write_svg(dir.join("e.svg"), 800, 900),
        Err(OutputError::NoData { .. })
    ));
    // Three panels need 3 x 150 px of height.
    let three = Panels::new("")
        .panel(LinePlot::new("a", "x", "y").series(Series::line("", vec![(0.0, 1.0)])))
        .panel(LinePlot::new("b", "x", "y").series(Series::line("", vec![(0.0, 1.0)])))
        .panel(LinePlot::new("c", "x", "y").series(Series::line("", vec![])));
    assert!(matches!(
        three.write_svg(dir.join("s.svg"), 800, 300),
        Err(OutputError::InvalidPlot { .. })
    ));
    // An invalid panel fails the whole figure before drawing.
    assert!(matches!(
        three.write_svg(dir.join("s.svg"), 800, 600),
        Err(OutputError::NoData { .. })
    ));
}
