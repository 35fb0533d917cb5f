//! What the engineer sees: the plots of every command (titles and legends inside the canvas,
//! no artefacts in the titles, dashed lines as SVG dashes) and the mode tracking of the
//! Campbell diagram (a forward whirl crossing a speed-independent torsional mode keeps its
//! branch, where the frequency-sorted order swaps the two).
//!
//! The text check estimates each `<text>` element's width as characters x font size x
//! WIDTH_EM, an estimate independent of the plot code's own layout constant: DejaVu Sans (the
//! usual sans-serif face) averages ~0.55 em per character over lower case, 0.64 em for digits.

use std::path::{Path, PathBuf};
use std::process::Command;

use gearsim::case;
use gearsim::modal::{self, Whirl};
use gearsim::model::Model;

/// Estimated text width per character, em (see the module doc).
const WIDTH_EM: f64 = 0.58;

fn gearsim(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_gearsim"))
        .args(args)
        .output()
        .expect("run gearsim");
    assert!(
        out.status.success(),
        "gearsim {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearsim_plots_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn case_path(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("cases")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

fn svgs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no SVG in {}", dir.display());
    v
}

/// Value of attribute `name` in the tag text `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// A drawn text: its content, horizontal extent (estimated), y.
#[derive(Debug)]
struct TextBox {
    text: String,
    left: f64,
    right: f64,
    font_px: f64,
}

/// Canvas width and every unrotated `<text>` of an SVG written by plotters.
fn texts(svg: &str) -> (f64, Vec<TextBox>) {
    let head = &svg[svg.find("<svg").expect("svg tag")..];
    let width: f64 = attr(head, "width").unwrap().parse().unwrap();
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        rest = &rest[i..];
        let tag_end = rest.find('>').unwrap();
        let tag = &rest[..tag_end];
        let close = rest.find("</text>").unwrap();
        let raw = &rest[tag_end + 1..close];
        rest = &rest[close..];
        if tag.contains("transform=") {
            continue; // the rotated y-axis description
        }
        let text = raw
            .replace("&amp;", "&")
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&apos;", "'")
            .trim()
            .to_string();
        let x: f64 = attr(tag, "x").unwrap().parse().unwrap();
        let font_px: f64 = attr(tag, "font-size").unwrap().parse().unwrap();
        let w = text.chars().count() as f64 * WIDTH_EM * font_px;
        let (left, right) = match attr(tag, "text-anchor") {
            Some("middle") => (x - w / 2.0, x + w / 2.0),
            Some("end") => (x - w, x),
            _ => (x, x + w),
        };
        out.push(TextBox {
            text,
            left,
            right,
            font_px,
        });
    }
    (width, out)
}

/// Every text of every SVG in `dir` lies inside its canvas; returns the number of titles
/// (the largest font of each file) seen.
fn assert_text_fits(dir: &Path) -> usize {
    let mut titles = 0;
    for p in svgs(dir) {
        let svg = std::fs::read_to_string(&p).unwrap();
        let (width, boxes) = texts(&svg);
        for b in &boxes {
            assert!(
                b.left >= 0.0 && b.right <= width,
                "{}: text \"{}\" spans {:.0}..{:.0} px of a {width} px canvas",
                p.display(),
                b.text,
                b.left,
                b.right
            );
        }
        let biggest = boxes.iter().map(|b| b.font_px).fold(0.0, f64::max);
        titles += boxes.iter().filter(|b| b.font_px == biggest).count().min(1);
    }
    titles
}

/// The sweep, modes, steady-state, ramp, bifurcation, LDP and study plots: every text
/// inside the canvas, and the ramp title without the artefacts of an empty format field.
#[test]
fn every_plot_keeps_its_text_inside_the_canvas() {
    let kubo = case_path("kubo.toml");
    let light = case_path("light_pair.toml");
    let runs: Vec<(&str, Vec<String>)> = vec![
        ("sweep", vec!["sweep".into(), kubo.clone()]),
        ("modes", vec!["modes".into(), kubo.clone()]),
        ("ste", vec!["ste".into(), kubo.clone()]),
        (
            "steady",
            vec![
                "simulate".into(),
                kubo.clone(),
                "--speed".into(),
                "11600".into(),
            ],
        ),
        (
            "ramp",
            vec![
                "simulate".into(),
                light.clone(),
                "--ramp".into(),
                "6000:10000".into(),
                "--duration".into(),
                "0.05".into(),
            ],
        ),
        (
            "bifurcation",
            vec![
                "simulate".into(),
                light.clone(),
                "--bifurcation".into(),
                "--speeds".into(),
                "15000:16000:500".into(),
            ],
        ),
        (
            "study",
            vec!["study".into(), case_path("studies/tip_relief_linear.toml")],
        ),
    ];
    for (name, mut args) in runs {
        let dir = temp_dir(name);
        args.extend(["--out".to_string(), dir.to_string_lossy().into_owned()]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        gearsim(&args);
        let titles = assert_text_fits(&dir);
        assert!(titles > 0, "{name}: no title found");
        if name == "ramp" {
            let svg = std::fs::read_to_string(dir.join("sim_ramp_pair.svg")).unwrap();
            let (_, boxes) = texts(&svg);
            let title: String = boxes
                .iter()
                .filter(|b| b.font_px >= 15.0)
                .map(|b| b.text.as_str())
                .collect::<Vec<_>>()
                .join(" ");
            assert!(
                title.starts_with("Run-up, mesh pair"),
                "ramp title: {title}"
            );
            for bad in [" ,", ", ,", "()", "  "] {
                assert!(!title.contains(bad), "ramp title has \"{bad}\": {title}");
            }
        }
        if name == "modes" {
            let svg = std::fs::read_to_string(dir.join("campbell.svg")).unwrap();
            // The mesh-order lines are single polylines with an SVG dash pattern, not
            // pixel-cut dashes.
            assert!(svg.contains("stroke-dasharray"), "campbell: no SVG dashes");
            // Kubo's gear-pair mode (mode 7) is in the shape figures.
            let shapes = std::fs::read_to_string(dir.join("mode_shapes_pinion_shaft.svg")).unwrap();
            assert!(shapes.contains("mode 7 ("), "mode 7 is not drawn");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The overhung disk of tests/model_physics.rs: a rigid steel disk (D 250 mm, 15 mm thick) at
/// the tip of a light cantilever (d 20 mm, 300 mm), clamped at the other end to a 100 kg body on
/// stiff springs. Its axial mode (the disk on the shaft's axial stiffness) does not depend on
/// speed; its forward tilting whirl rises with speed (gyroscopic stiffening, 178 Hz at 1000 rpm)
/// through it (956 Hz) near 27 000 rpm.
const OVERHUNG: &str = r#"
title = "overhung disk"
[[materials]]
name = "massless"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7.85

[[shafts]]
name = "cantilever"
[[shafts.segments]]
length_m = 0.3
outer_diameter_m = 0.02
material = "massless"
[[shafts]]
name = "other"
position_m = [0.075, 0.0]
[[bearings]]
name = "clamp"
shaft = "cantilever"
node = 0
kxx_n_per_m = 1e12
kyy_n_per_m = 1e12
kzz_n_per_m = 1e10
tilt_stiffness_n_m_per_rad = 1e12
[[disks]]
name = "clamp_body"
shaft = "cantilever"
node = 0
mass_kg = 100.0
polar_inertia_kg_m2 = 1.0
diametral_inertia_kg_m2 = 1.0
[[disks]]
name = "overhung"
shaft = "cantilever"
node = 1
outer_diameter_m = 0.25
thickness_m = 0.015
density_kg_per_m3 = 7850.0
[[bearings]]
name = "other_b"
shaft = "other"
node = 0
kxx_n_per_m = 1e10
kyy_n_per_m = 1e10
kzz_n_per_m = 1e9
tilt_stiffness_n_m_per_rad = 1e7
[[gears]]
name = "pinion"
shaft = "cantilever"
node = 0
teeth = 20
pitch_diameter_m = 0.05
pressure_angle_deg = 20.0
face_width_m = 0.01
mass_kg = 0.0
polar_inertia_kg_m2 = 1e-3
[[gears]]
name = "gear"
shaft = "other"
node = 0
teeth = 40
pitch_diameter_m = 0.1
pressure_angle_deg = 20.0
face_width_m = 0.02
density_kg_per_m3 = 7850.0
[[meshes]]
name = "m"
driver = "pinion"
driven = "gear"
mesh_stiffness_n_per_m = 1e8
damping_ratio = 0.0
static_load_n = 100.0
[meshes.ste]
kind = "none"

[analysis]
speed_start_rpm = 1000.0
speed_stop_rpm = 2000.0
speed_step_rpm = 100.0
harmonics = 3
modes = 6
"#;

/// Axial natural frequency of the overhung disk (Hz): the two-mass chain clamp body (100 kg)
/// on the clamp's axial spring (1e10 N/m), disk on the shaft's EA / L. The shaft's own mass
/// (7.85 kg/m3) is 1e-5 of the disk's and left out.
fn overhung_axial_hz() -> f64 {
    let pi = std::f64::consts::PI;
    let k_shaft = 2.06e11 * pi * 0.01f64.powi(2) / 0.3;
    let (k_clamp, m_body) = (1e10, 100.0);
    let m_disk = 7850.0 * pi * 0.125f64.powi(2) * 0.015;
    // det([k_c + k_s - m_b w2, -k_s], [-k_s, k_s - m_d w2]) = 0, lower root.
    let a = m_body * m_disk;
    let b = -(m_body * k_shaft + m_disk * (k_clamp + k_shaft));
    let c = k_clamp * k_shaft;
    let w2 = (-b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    w2.sqrt() / (2.0 * pi)
}

#[test]
fn campbell_branches_follow_a_forward_whirl_through_the_axial_mode() {
    let loaded = case::parse(OVERHUNG, Path::new("overhung.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let speeds: Vec<f64> = (1..=30).map(|i| 1000.0 * i as f64).collect();
    let c = modal::campbell(&model, &speeds, 8).unwrap();
    let last = speeds.len() - 1;
    let f_axial = overhung_axial_hz();
    // The closed form leaves out the shaft's mass (1e-5 of the disk's) and the body's tilt
    // coupling; 1e-4 is well below the 6 % by which the crossing mode differs at the top speed.
    let is_axial = |f: f64| (f / f_axial - 1.0).abs() < 1e-4;

    // Sorted by frequency, the axial mode changes rank: the forward whirl passes it.
    let rank = |k: usize| {
        c.frequencies_hz[k]
            .iter()
            .position(|&f| is_axial(f))
            .unwrap_or_else(|| {
                panic!(
                    "{} rpm: no axial mode in {:?}",
                    speeds[k], c.frequencies_hz[k]
                )
            })
    };
    let (r0, r1) = (rank(0), rank(last));
    assert_eq!(r1 + 1, r0, "axial rank {r0} -> {r1}: no single crossing");
    // The root just below the axial one at the first speed is the forward tilting whirl.
    assert_eq!(c.whirl[0][r0 - 1], Whirl::Forward);

    let branch_of = |i: usize| {
        (0..c.branch_count())
            .find(|&b| c.branches[0][b] == Some(i))
            .unwrap()
    };
    let (axial, forward) = (branch_of(r0), branch_of(r0 - 1));
    // The tracked axial branch is the axial mode at every speed (closed form, no lateral
    // motion), where the sorted "mode r0 + 1" becomes the forward whirl after the crossing.
    let fa = c.branch_frequencies_hz(axial);
    for (k, f) in fa.iter().enumerate() {
        assert!(
            is_axial(*f),
            "{} rpm: axial branch at {f} Hz, closed form {f_axial} Hz",
            speeds[k]
        );
        assert_eq!(c.branch_whirl(axial)[k], Some(Whirl::None));
    }
    let sorted: Vec<f64> = c.frequencies_hz.iter().map(|f| f[r0]).collect();
    assert!(
        !is_axial(sorted[last]),
        "sorted order did not swap: {sorted:?}"
    );
    // The forward branch rises monotonically (gyroscopic stiffening) from below the axial
    // mode to above it: it crosses, it does not turn back at the axial frequency.
    let ff = c.branch_frequencies_hz(forward);
    assert!(ff.windows(2).all(|w| w[1] > w[0]), "forward branch {ff:?}");
    assert!(
        ff[0] < f_axial && ff[last] > f_axial,
        "forward branch {ff:?}"
    );
    // Every step of both branches is a confident match.
    for (rpm, mac) in speeds.iter().zip(&c.branch_mac).skip(1) {
        for b in [axial, forward] {
            assert!(mac[b] > 0.9, "{rpm} rpm: MAC {}", mac[b]);
        }
    }
}
