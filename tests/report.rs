//! The HTML report (`gearsim report`, src/report): well-formed and self-contained, the model
//! drawn to scale (checked against the case file's own numbers, read here as plain TOML), every
//! shipped case reported, and the command line.

use std::path::{Path, PathBuf};
use std::process::Command;

use gearsim::case::{self, LoadedCase};
use gearsim::model::Model;
use gearsim::report::{self, ReportInput};
use gearsim::{ldp, modal, sweep};

const SVG_NS: &str = "http://www.w3.org/2000/svg";
const XHTML_NS: &str = "http://www.w3.org/1999/xhtml";

fn parse(text: &str) -> roxmltree::Document<'_> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    match roxmltree::Document::parse_with_options(text, opts) {
        Ok(d) => d,
        Err(e) => panic!("report is not well-formed XML: {e}"),
    }
}

/// Everything a report must be whatever it holds: XML-parseable, every inline SVG parseable
/// on its own, no network reference, no NaN or inf.
fn check_page(html: &str) {
    let doc = parse(html);
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "html");
    assert_eq!(root.tag_name().namespace(), Some(XHTML_NS));
    // Every inline SVG is a document of its own too.
    let mut rest = html;
    let mut svgs = 0;
    while let Some(start) = rest.find("<svg ") {
        let end = rest[start..].find("</svg>").expect("unclosed svg") + start + "</svg>".len();
        let svg = &rest[start..end];
        let d =
            roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("inline SVG {svgs}: {e}"));
        assert_eq!(d.root_element().tag_name().namespace(), Some(SVG_NS));
        svgs += 1;
        rest = &rest[end..];
    }
    assert!(svgs >= 2, "the model drawings are missing ({svgs} svg)");
    // No external reference: the only URIs are the two namespaces.
    let stripped = html.replace(SVG_NS, "").replace(XHTML_NS, "");
    for scheme in ["http://", "https://", "url(", "@import", "<script", "<link"] {
        assert!(
            !stripped.contains(scheme),
            "report refers outside itself: {scheme}"
        );
    }
    // No NaN or inf as a word anywhere (text, attributes, coordinates).
    for word in html.split(|c: char| !c.is_ascii_alphanumeric()) {
        let w = word.to_ascii_lowercase();
        assert!(
            w != "nan" && w != "inf" && w != "infinity",
            "report contains {word:?}"
        );
    }
}

fn load(path: &str) -> (LoadedCase, Model) {
    let loaded = case::load(Path::new(path)).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    (loaded, model)
}

fn attr(n: roxmltree::Node<'_, '_>, name: &str) -> f64 {
    n.attribute(name)
        .unwrap_or_else(|| panic!("<{}> has no {name}", n.tag_name().name()))
        .parse()
        .unwrap()
}

fn has_class(n: &roxmltree::Node<'_, '_>, class: &str) -> bool {
    n.attribute("class") == Some(class)
}

/// The numbers of cases/kubo.toml, read as plain TOML (not through gearsim's case reader).
struct KuboNumbers {
    pitch_radius_m: [f64; 2],
    base_radius_m: [f64; 2],
    centre_distance_m: f64,
    shaft_length_m: Vec<f64>,
    nodes: usize,
}

fn kubo_numbers() -> KuboNumbers {
    let text = std::fs::read_to_string("cases/kubo.toml").unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let gears = v["gears"].as_array().unwrap();
    let f = |x: &toml::Value| x.as_float().unwrap();
    let shafts = v["shafts"].as_array().unwrap();
    let pos: Vec<Vec<f64>> = shafts
        .iter()
        .map(|s| s["position_m"].as_array().unwrap().iter().map(f).collect())
        .collect();
    let shaft_length_m: Vec<f64> = shafts
        .iter()
        .map(|s| {
            s["segments"]
                .as_array()
                .unwrap()
                .iter()
                .map(|g| f(&g["length_m"]))
                .sum()
        })
        .collect();
    let nodes = shafts
        .iter()
        .map(|s| s["segments"].as_array().unwrap().len() + 1)
        .sum();
    KuboNumbers {
        pitch_radius_m: [
            f(&gears[0]["pitch_diameter_m"]) / 2.0,
            f(&gears[1]["pitch_diameter_m"]) / 2.0,
        ],
        base_radius_m: [
            f(&gears[0]["base_diameter_m"]) / 2.0,
            f(&gears[1]["base_diameter_m"]) / 2.0,
        ],
        centre_distance_m: ((pos[1][0] - pos[0][0]).powi(2) + (pos[1][1] - pos[0][1]).powi(2))
            .sqrt(),
        shaft_length_m,
        nodes,
    }
}

#[test]
fn kubo_drawing_is_to_scale() {
    let k = kubo_numbers();
    // The case file as the thesis gives it: 100 mm gears at 100 mm, two 220 mm shafts of 7 nodes.
    assert!((k.centre_distance_m - 0.1).abs() < 1e-12);
    assert!(k.shaft_length_m.iter().all(|l| (l - 0.22).abs() < 1e-12));
    assert_eq!(k.nodes, 14);

    let (loaded, model) = load("cases/kubo.toml");
    let html = report::html(&ReportInput::new(&loaded, &model)).unwrap();
    check_page(&html);
    let doc = parse(&html);
    let svg_of = |class: &str| {
        doc.descendants()
            .find(|n| n.tag_name().name() == "svg" && has_class(n, class))
            .unwrap_or_else(|| panic!("no svg of class {class}"))
    };

    // End view: pitch and base circles are the gears' radii times the scale, at the centre
    // distance; the line of action runs between the tangent points of the base circles.
    let end = svg_of("model-end-view");
    let s = attr(end, "data-scale-px-per-m");
    assert!(s > 0.0);
    let circles = |class: &str| -> Vec<(f64, f64, f64)> {
        end.descendants()
            .filter(|n| has_class(n, class))
            .map(|n| (attr(n, "cx"), attr(n, "cy"), attr(n, "r")))
            .collect()
    };
    let pitch = circles("pitch-circle");
    let base = circles("base-circle");
    assert_eq!(pitch.len(), 2);
    assert_eq!(base.len(), 2);
    let tol = 2e-3; // px: coordinates are written with three decimals
    for i in 0..2 {
        assert!(
            (pitch[i].2 - k.pitch_radius_m[i] * s).abs() < tol,
            "pitch circle {i}: r {} px",
            pitch[i].2
        );
        assert!(
            (base[i].2 - k.base_radius_m[i] * s).abs() < tol,
            "base circle {i}: r {} px",
            base[i].2
        );
    }
    let a_px = ((pitch[1].0 - pitch[0].0).powi(2) + (pitch[1].1 - pitch[0].1).powi(2)).sqrt();
    assert!(
        (a_px - k.centre_distance_m * s).abs() < tol,
        "centre distance {a_px} px"
    );
    let loa = end
        .descendants()
        .find(|n| has_class(n, "line-of-action"))
        .expect("line of action");
    let d: Vec<f64> = loa
        .attribute("d")
        .unwrap()
        .split_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect();
    assert_eq!(d.len(), 4);
    let (t1, t2) = ((d[0], d[1]), (d[2], d[3]));
    let dist =
        |p: (f64, f64), c: (f64, f64, f64)| ((p.0 - c.0).powi(2) + (p.1 - c.1).powi(2)).sqrt();
    assert!(
        (dist(t1, base[0]) - base[0].2).abs() < 0.01,
        "T1 is not on the driver's base circle"
    );
    assert!(
        (dist(t2, base[1]) - base[1].2).abs() < 0.01,
        "T2 is not on the driven base circle"
    );
    // Length of the line of action between the tangent points: sqrt(a^2 - (rb1 + rb2)^2).
    let rb = k.base_radius_m[0] + k.base_radius_m[1];
    let expected = (k.centre_distance_m.powi(2) - rb * rb).sqrt() * s;
    let len = ((t2.0 - t1.0).powi(2) + (t2.1 - t1.1).powi(2)).sqrt();
    assert!(
        (len - expected).abs() < 0.01,
        "line of action {len} px, expected {expected}"
    );
    // The pinion (on the left) turns counter-clockwise: it pushes the gear up at the pitch
    // point, so the line runs from below the centre line on the pinion to above it on the
    // gear (SVG y grows downwards).
    assert!(
        t1.1 > pitch[0].1 && t2.1 < pitch[1].1,
        "line of action on the wrong tangent"
    );

    // Side view: each shaft outline is as long as its segments, and every node is numbered.
    let side = svg_of("model-side-view");
    let s = attr(side, "data-scale-px-per-m");
    let outlines: Vec<_> = side
        .descendants()
        .filter(|n| has_class(n, "shaft-outline"))
        .collect();
    assert_eq!(outlines.len(), k.shaft_length_m.len());
    for (o, len_m) in outlines.iter().zip(&k.shaft_length_m) {
        let xs: Vec<f64> = o
            .attribute("d")
            .unwrap()
            .split_whitespace()
            .filter_map(|t| t.parse().ok())
            .step_by(2)
            .collect();
        let span = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - xs.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(
            (span - len_m * s).abs() < tol,
            "outline {span} px for {len_m} m"
        );
    }
    let labels = side
        .descendants()
        .filter(|n| has_class(n, "node-label"))
        .count();
    assert_eq!(labels, k.nodes);
    assert_eq!(labels, model.dofs.len() / 6);
    // The gears are face width x pitch diameter (15 x 100 mm).
    for g in side.descendants().filter(|n| has_class(n, "gear")) {
        assert!((attr(g, "width") - 0.015 * s).abs() < tol);
        assert!((attr(g, "height") - 0.100 * s).abs() < tol);
    }
}

#[test]
fn text_is_escaped() {
    let (loaded, _) = load("cases/kubo.toml");
    let loaded = loaded
        .edit(|c| c.title = "rig <A & B> \"quoted\" 'single'".into())
        .unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let html = report::html(&ReportInput::new(&loaded, &model)).unwrap();
    check_page(&html);
    assert!(html.contains("rig &lt;A &amp; B&gt; &quot;quoted&quot;"));
    assert!(!html.contains("<A & B>"));
}

fn shipped_cases() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir("cases")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_case_is_reported() {
    let cases = shipped_cases();
    assert!(cases.len() >= 8);
    for path in cases {
        let loaded = case::load(&path).unwrap();
        let model = Model::from_case(&loaded).unwrap();
        let a = &loaded.case().analysis;
        let modes = modal::analyse(&model, a.modes).unwrap();
        let mut opts = sweep::SweepOptions::from_analysis(a);
        // A coarser grid keeps the test short; the report does not depend on its density.
        opts.speeds_rpm = opts.speeds_rpm.iter().copied().step_by(4).collect();
        let sweep = sweep::run(&model, &opts).unwrap();
        let ldp: Vec<(String, ldp::LdpResult)> = loaded
            .case()
            .meshes
            .iter()
            .enumerate()
            .filter(|(_, m)| m.ldp.is_some())
            .map(|(i, m)| {
                // As `gearsim report` runs it: kind = "fe" resolved from the case's model.
                let input = gearsim::model::resolved_ldp_input(&loaded, i).unwrap();
                (m.name.clone(), ldp::analyze(&input).unwrap())
            })
            .collect();
        let input = ReportInput {
            modes: Some(&modes),
            sweep: Some(&sweep),
            sweep_time_s: Some(1.0),
            ldp: &ldp,
            ..ReportInput::new(&loaded, &model)
        };
        let html = report::html(&input).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        check_page(&html);
        let doc = parse(&html);
        // One node label per model node, one pitch circle per gear, one line of action per
        // external mesh, every mode and every mesh in the tables.
        let count = |class: &str| doc.descendants().filter(|n| has_class(n, class)).count();
        assert_eq!(
            count("node-label"),
            model.dofs.len() / 6,
            "{}",
            path.display()
        );
        assert_eq!(
            count("pitch-circle"),
            loaded.case().gears.len(),
            "{}",
            path.display()
        );
        let external = loaded.case().meshes.iter().filter(|m| !m.internal).count();
        assert_eq!(count("line-of-action"), external, "{}", path.display());
        for m in &modes.modes {
            assert!(html.contains(&format!("<td>{}</td>", m.number)));
        }
        for m in &loaded.case().meshes {
            assert!(
                html.contains(&format!("DSLR, mesh {}", m.name)),
                "{}",
                path.display()
            );
        }
        // Folds where the balance and the Floquet analysis disagree are said so, one each
        // (cases/two_stage.toml has some at its 8 harmonics: tests/cli.rs).
        let doubtful = sweep
            .bifurcations
            .iter()
            .filter(|b| b.fold_disagrees())
            .count();
        assert_eq!(
            html.matches("the stability analysis disagree here").count(),
            doubtful,
            "{}",
            path.display()
        );
        if path.ends_with("two_stage.toml") {
            assert!(doubtful > 0, "{:?}", sweep.bifurcations);
        }
        if !ldp.is_empty() {
            assert!(
                html.contains("Loaded static transmission error, mesh"),
                "{}",
                path.display()
            );
        }
    }
}

#[test]
fn cli_report_writes_one_page() {
    let dir = std::env::temp_dir().join(format!("gearsim_report_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args(["report", "cases/kubo.toml", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "gearsim report failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    check_page(&html);
    for heading in [
        "Model",
        "Case data",
        "Natural frequencies",
        "Speed sweep",
        "Load distribution",
    ] {
        assert!(
            html.contains(&format!(">{heading}")),
            "no section {heading}"
        );
    }
    // Beside the page only the run's manifest.
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["manifest_report.toml", "report.html"]);

    // `modes --report` writes the page beside its usual files, covering the modes only.
    let dir2 = dir.join("modes");
    let out = Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args([
            "modes",
            "cases/kubo.toml",
            "--campbell-points",
            "3",
            "--report",
            "--out",
        ])
        .arg(&dir2)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(dir2.join("report.html")).unwrap();
    check_page(&html);
    assert!(html.contains("Natural frequencies") && !html.contains("Speed sweep"));
    assert!(dir2.join("modes.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Estimated box of an SVG text (0.6 em average advance, 0.8 em ascent, 0.25 em descent: the
/// sans-serif metrics the drawing places its labels with).
fn text_box(n: roxmltree::Node<'_, '_>) -> [f64; 4] {
    let font = attr(n, "font-size");
    let chars = n.text().unwrap_or("").chars().count() as f64;
    let w = 0.6 * font * chars;
    let (x, y) = (attr(n, "x"), attr(n, "y"));
    let x0 = match n.attribute("text-anchor") {
        Some("middle") => x - w / 2.0,
        Some("end") => x - w,
        _ => x,
    };
    [x0, y - 0.8 * font, x0 + w, y + 0.25 * font]
}

/// The labels of the side view of a report page, with their estimated boxes (the scale bar's
/// label, under its own bar outside the lanes, left out).
fn side_view_labels(html: &str) -> Vec<(String, [f64; 4])> {
    let doc = parse(html);
    let side = doc
        .descendants()
        .find(|n| n.tag_name().name() == "svg" && has_class(n, "model-side-view"))
        .expect("side view");
    side.descendants()
        .filter(|n| n.tag_name().name() == "text")
        .filter(|n| !n.text().unwrap_or("").ends_with(" mm"))
        .map(|n| (n.text().unwrap_or("").to_string(), text_box(n)))
        .collect()
}

/// Panics naming the first two labels whose boxes overlap.
fn assert_no_overlap(what: &str, texts: &[(String, [f64; 4])]) {
    for (i, (a, ba)) in texts.iter().enumerate() {
        for (b, bb) in &texts[i + 1..] {
            let overlap = ba[0] < bb[2] && bb[0] < ba[2] && ba[1] < bb[3] && bb[1] < ba[3];
            assert!(
                !overlap,
                "{what}: labels {a:?} {ba:?} and {b:?} {bb:?} overlap"
            );
        }
    }
}

#[test]
fn no_two_labels_of_a_side_view_overlap() {
    // The crowded trains (two_stage: a drive label beside a mesh name beside node numbers)
    // printed text over text before the labels were placed.
    for path in shipped_cases() {
        let (loaded, model) = load(path.to_str().unwrap());
        let html = report::html(&ReportInput::new(&loaded, &model)).unwrap();
        let texts = side_view_labels(&html);
        assert!(
            texts.len() > 5,
            "{}: {} labels",
            path.display(),
            texts.len()
        );
        assert_no_overlap(&path.display().to_string(), &texts);
    }
}

#[test]
fn labels_of_a_crowded_shaft_do_not_overlap() {
    // Two_stage with everything at gear b's node: a disk and an inertia above (their names
    // and the gear's at the same x) and a second bearing below (two tags at the same x). Drawn
    // where each object is, the labels lie on top of each other.
    let text = std::fs::read_to_string("cases/two_stage.toml").unwrap()
        + r#"
[[disks]]
name = "flywheel_at_gear_b"
shaft = "intermediate_shaft"
node = 0
mass_kg = 1.0
polar_inertia_kg_m2 = 1e-3
diametral_inertia_kg_m2 = 5e-4
[[inertias]]
name = "coupling_at_gear_b"
shaft = "intermediate_shaft"
node = 0
polar_inertia_kg_m2 = 1e-3
[[bearings]]
name = "second_bearing_at_gear_b"
shaft = "intermediate_shaft"
node = 0
kxx_n_per_m = 1e9
kyy_n_per_m = 1e9
"#;
    let loaded = case::parse(&text, Path::new("crowded.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let html = report::html(&ReportInput::new(&loaded, &model)).unwrap();
    let texts = side_view_labels(&html);
    for name in ["flywheel_at_gear_b", "coupling_at_gear_b", "b", "B5"] {
        assert!(texts.iter().any(|(t, _)| t == name), "no label {name:?}");
    }
    assert_no_overlap("crowded two_stage", &texts);
}
