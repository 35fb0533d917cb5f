//! The model drawn to scale, as inline SVG: a side view of every shaft (stepped outline from its
//! segments, nodes, bearings, disks, inertias, gears, drive input and output) and an end view
//! of the gear layout (pitch and base circles at the shaft positions, the line of action of
//! every mesh between its base-circle tangent points).
//!
//! Each view has one scale (px per m, in the root's `data-scale-px-per-m` attribute) for both
//! directions, so lengths and diameters can be compared by eye and measured. The side view
//! stacks the shafts in lanes (their distance apart is not to scale) and shifts them axially
//! so that the two gears of each mesh line up; the end view places the shafts at their case
//! positions (`shafts.position_m`). Everything is taken from the case and the assembled model;
//! elements given by mass and inertia only (property-form disks, lumped inertias) have no size
//! and are drawn as fixed-size markers.

use std::collections::VecDeque;
use std::fmt::Write as _;

use super::html::{escape, mm, num};
use crate::case::Case;
use crate::model::{Dof, Model};

/// One drawn view: its SVG markup and its scale.
#[derive(Debug, Clone)]
pub struct Drawing {
    /// The `<svg>` element.
    pub svg: String,
    /// Pixels per metre, the same along both axes.
    pub scale_px_per_m: f64,
    /// Remarks on what could not be drawn as given (shown under the figure).
    pub notes: Vec<String>,
}

impl Drawing {
    /// Wrap a view's body in its `<svg>` root (white background, the scale as an attribute).
    fn new(
        class: &str,
        (width, height): (f64, f64),
        scale: f64,
        body: &str,
        notes: Vec<String>,
    ) -> Self {
        let svg = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"{class}\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" data-scale-px-per-m=\"{scale}\" font-family=\"sans-serif\">\n\
             <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#fff\"/>\n{body}</svg>",
            w = c(width),
            h = c(height),
        );
        Drawing {
            svg,
            scale_px_per_m: scale,
            notes,
        }
    }
}

/// Width of the drawn area of a view, px.
const DRAW_WIDTH_PX: f64 = 900.0;
/// Largest height of the drawn shafts of the side view, px.
const DRAW_HEIGHT_PX: f64 = 620.0;
/// Margin around the drawn area, px.
const MARGIN_PX: f64 = 50.0;
/// Room above a lane (gear names) and below it (node labels, bearing tags, drive marks), px.
const LANE_TOP_PX: f64 = 40.0;
const LANE_BOTTOM_PX: f64 = 84.0;

/// Estimated extent of a text of `chars` characters at `font_px` (DejaVu/Helvetica-like sans
/// average advance 0.6 em; ascent 0.8 em above the baseline, descent 0.25 em below).
fn text_box(x: f64, baseline_y: f64, chars: usize, font_px: f64, anchor: &str) -> [f64; 4] {
    let w = 0.6 * font_px * chars as f64;
    let x0 = match anchor {
        "middle" => x - w / 2.0,
        "end" => x - w,
        _ => x,
    };
    [
        x0,
        baseline_y - 0.8 * font_px,
        x0 + w,
        baseline_y + 0.25 * font_px,
    ]
}

/// Labels of a view placed so that none touches another: a label that would overlap one
/// already placed moves away from its object (up or down) one line at a time. Crowded trains
/// (a drive label beside a mesh name beside node numbers) otherwise printed text over text.
#[derive(Debug, Default)]
pub(crate) struct Labels {
    boxes: Vec<[f64; 4]>,
}

impl Labels {
    /// Keep the box of text drawn at a fixed place (node numbers): later labels avoid it.
    fn reserve(&mut self, x: f64, y: f64, text: &str, font_px: f64, anchor: &str) {
        self.boxes
            .push(text_box(x, y, text.chars().count(), font_px, anchor));
    }

    /// The baseline for `text` wanted at (`x`, `y`), moved by whole lines in the direction
    /// `step_sign` (-1 up, +1 down) until it overlaps no placed label (at most 12 lines).
    fn place(
        &mut self,
        x: f64,
        y: f64,
        text: &str,
        font_px: f64,
        anchor: &str,
        step_sign: f64,
    ) -> f64 {
        let overlaps = |b: &[f64; 4], o: &[f64; 4]| {
            b[0] < o[2] + 1.0 && o[0] < b[2] + 1.0 && b[1] < o[3] && o[1] < b[3]
        };
        let mut y_try = y;
        for _ in 0..12 {
            let b = text_box(x, y_try, text.chars().count(), font_px, anchor);
            if !self.boxes.iter().any(|o| overlaps(&b, o)) {
                self.boxes.push(b);
                return y_try;
            }
            y_try += step_sign * 1.1 * font_px;
        }
        self.boxes
            .push(text_box(x, y_try, text.chars().count(), font_px, anchor));
        y_try
    }
}

/// A coordinate for the SVG text (three decimals are far below a pixel).
fn c(v: f64) -> String {
    format!("{v:.3}")
}

/// Index of a shaft by name (validated cases always have it).
fn shaft_of(case: &Case, name: &str) -> usize {
    case.shaft_index(name).unwrap_or(0)
}

/// Axial coordinate of each node of a shaft from its node 0 (m).
fn node_z(case: &Case, s: usize) -> Vec<f64> {
    let mut z = vec![0.0];
    for seg in &case.shafts[s].segments {
        z.push(z.last().copied().unwrap_or(0.0) + seg.length_m);
    }
    z
}

/// Outer radius of the shaft at a node: the larger of its neighbouring segments (m).
fn outer_radius_at(case: &Case, s: usize, node: usize) -> f64 {
    let segs = &case.shafts[s].segments;
    let left = node
        .checked_sub(1)
        .and_then(|i| segs.get(i))
        .map_or(0.0, |g| g.outer_diameter_m / 2.0);
    let right = segs.get(node).map_or(0.0, |g| g.outer_diameter_m / 2.0);
    left.max(right)
}

/// A length for the scale bar: 1, 2 or 5 times a power of ten, about 120 px long.
fn scale_bar_m(scale: f64) -> f64 {
    let target = 120.0 / scale;
    let p = 10f64.powf(target.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|f| f * p)
        .min_by(|a, b| (a - target).abs().total_cmp(&(b - target).abs()))
        .unwrap_or(p)
}

fn scale_bar(out: &mut String, x: f64, y: f64, scale: f64) {
    let len = scale_bar_m(scale);
    let px = len * scale;
    let _ = writeln!(
        out,
        "<g class=\"scale-bar\"><path d=\"M {x0} {y0} L {x1} {y0} M {x0} {ya} L {x0} {yb} M {x1} {ya} L {x1} {yb}\" \
         stroke=\"#000\" stroke-width=\"1.5\" fill=\"none\"/>\
         <text x=\"{xt}\" y=\"{yt}\" font-size=\"12\" text-anchor=\"middle\">{label} mm</text></g>",
        x0 = c(x),
        x1 = c(x + px),
        y0 = c(y),
        ya = c(y - 4.0),
        yb = c(y + 4.0),
        xt = c(x + px / 2.0),
        yt = c(y - 7.0),
        // The bar is 1, 2 or 5 x 10^k m: print it without trailing zeros.
        label = (len * 1e3 * 1e6).round() / 1e6,
    );
}

/// Axial offsets of the shafts (m) that line up the two gears of each mesh, found through the
/// meshes from shaft 0 (a shaft reached twice keeps its first offset); shafts not joined by a
/// mesh keep 0.
fn axial_offsets(case: &Case) -> Vec<f64> {
    let n = case.shafts.len();
    let mut off: Vec<Option<f64>> = vec![None; n];
    let gear_at = |name: &str| {
        let g = &case.gears[case.gear_index(name).unwrap_or(0)];
        let s = shaft_of(case, &g.shaft);
        (s, node_z(case, s).get(g.node).copied().unwrap_or(0.0))
    };
    for start in 0..n {
        if off[start].is_some() {
            continue;
        }
        off[start] = Some(0.0);
        let mut queue = VecDeque::from([start]);
        while let Some(s) = queue.pop_front() {
            for m in &case.meshes {
                let (a, za) = gear_at(&m.driver);
                let (b, zb) = gear_at(&m.driven);
                let base = off[s].unwrap_or(0.0);
                let (other, z_other) = if a == s && off[b].is_none() {
                    (b, base + za - zb)
                } else if b == s && off[a].is_none() {
                    (a, base + zb - za)
                } else {
                    continue;
                };
                off[other] = Some(z_other);
                queue.push_back(other);
            }
        }
    }
    off.into_iter().map(|o| o.unwrap_or(0.0)).collect()
}

/// The radial half-height a lane needs (m): the largest of segments, gears and disks.
fn lane_radius(case: &Case, s: usize) -> f64 {
    let name = &case.shafts[s].name;
    let seg = case.shafts[s]
        .segments
        .iter()
        .map(|g| g.outer_diameter_m / 2.0)
        .fold(0.0, f64::max);
    let gear = case
        .gears
        .iter()
        .filter(|g| &g.shaft == name)
        .map(|g| g.pitch_diameter_m / 2.0)
        .fold(0.0, f64::max);
    let disk = case
        .disks
        .iter()
        .filter(|d| &d.shaft == name)
        .filter_map(|d| d.outer_diameter_m.map(|o| o / 2.0))
        .fold(0.0, f64::max);
    seg.max(gear).max(disk)
}

/// Axial extent (m, in the shaft's own coordinate) of what sits on a shaft.
fn axial_extent(case: &Case, s: usize) -> (f64, f64) {
    let z = node_z(case, s);
    let name = &case.shafts[s].name;
    let at = |node: usize| z.get(node).copied().unwrap_or(0.0);
    let mut lo = 0.0f64;
    let mut hi = z.last().copied().unwrap_or(0.0);
    for g in case.gears.iter().filter(|g| &g.shaft == name) {
        lo = lo.min(at(g.node) - g.face_width_m / 2.0);
        hi = hi.max(at(g.node) + g.face_width_m / 2.0);
    }
    for d in case.disks.iter().filter(|d| &d.shaft == name) {
        let t = d.thickness_m.unwrap_or(0.0) / 2.0;
        lo = lo.min(at(d.node) - t);
        hi = hi.max(at(d.node) + t);
    }
    (lo, hi)
}

/// The side view: every shaft in its lane, to one scale.
pub fn side_view(case: &Case, model: &Model) -> Drawing {
    let n = case.shafts.len();
    let offsets = axial_offsets(case);
    let extents: Vec<(f64, f64)> = (0..n)
        .map(|s| {
            let (lo, hi) = axial_extent(case, s);
            (lo + offsets[s], hi + offsets[s])
        })
        .collect();
    let z_min = extents.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
    let z_max = extents
        .iter()
        .map(|e| e.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let radii: Vec<f64> = (0..n).map(|s| lane_radius(case, s)).collect();
    let total_diameter: f64 = radii.iter().map(|r| 2.0 * r).sum();
    let span = z_max - z_min;
    let mut scale = f64::INFINITY;
    if span > 0.0 {
        scale = scale.min(DRAW_WIDTH_PX / span);
    }
    if total_diameter > 0.0 {
        scale = scale.min(DRAW_HEIGHT_PX / total_diameter);
    }
    if !scale.is_finite() {
        scale = 1000.0;
    }
    let notes = Vec::new();
    let mut body = String::new();
    let mut labels = Labels::default();
    let x_of = |s: usize, z: f64| MARGIN_PX + 40.0 + (z + offsets[s] - z_min) * scale;
    // Lane centres from the top.
    let mut centres = Vec::with_capacity(n);
    let mut y = MARGIN_PX;
    for r in &radii {
        y += LANE_TOP_PX + r * scale;
        centres.push(y);
        y += r * scale + LANE_BOTTOM_PX;
    }
    let height = y + 40.0;
    let width = MARGIN_PX * 2.0 + 80.0 + span * scale;
    let width = width.max(520.0);

    for s in 0..n {
        let shaft = &case.shafts[s];
        let yc = centres[s];
        let z = node_z(case, s);
        let r_lane = radii[s] * scale;
        let _ = writeln!(
            body,
            "<g class=\"shaft\" data-shaft=\"{}\">",
            escape(&shaft.name)
        );
        // Nodes and their numbers, staggered in two rows where they would touch; drawn last,
        // placed first (the other labels keep clear of them).
        let mut nodes = String::new();
        let label_y = yc + r_lane + 38.0;
        let mut last_x = f64::NEG_INFINITY;
        let mut row = 0;
        for (i, &zi) in z.iter().enumerate() {
            let x = x_of(s, zi);
            row = if x - last_x < 14.0 { 1 - row } else { 0 };
            last_x = x;
            let y = label_y + 11.0 * row as f64;
            labels.reserve(x, y, &i.to_string(), 10.0, "middle");
            let _ = writeln!(
                nodes,
                "<circle class=\"node\" cx=\"{}\" cy=\"{}\" r=\"2\" fill=\"#000\"/>\
                 <text class=\"node-label\" x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\" fill=\"#444\">{i}</text>",
                c(x),
                c(yc),
                c(x),
                c(y)
            );
        }
        let name_y = labels.place(
            MARGIN_PX * 0.4,
            yc - r_lane - 24.0,
            &shaft.name,
            14.0,
            "start",
            -1.0,
        );
        let _ = writeln!(
            body,
            "<text x=\"{}\" y=\"{}\" font-size=\"14\" font-weight=\"bold\">{}</text>",
            c(MARGIN_PX * 0.4),
            c(name_y),
            escape(&shaft.name)
        );
        // Stepped outline: the top edge left to right, the bottom edge back.
        if !shaft.segments.is_empty() {
            let mut d = String::new();
            for (i, seg) in shaft.segments.iter().enumerate() {
                let r = seg.outer_diameter_m / 2.0 * scale;
                let cmd = if i == 0 { "M" } else { "L" };
                let _ = write!(
                    d,
                    "{cmd} {} {} L {} {} ",
                    c(x_of(s, z[i])),
                    c(yc - r),
                    c(x_of(s, z[i + 1])),
                    c(yc - r)
                );
            }
            for (i, seg) in shaft.segments.iter().enumerate().rev() {
                let r = seg.outer_diameter_m / 2.0 * scale;
                let _ = write!(
                    d,
                    "L {} {} L {} {} ",
                    c(x_of(s, z[i + 1])),
                    c(yc + r),
                    c(x_of(s, z[i])),
                    c(yc + r)
                );
            }
            let _ = writeln!(
                body,
                "<path class=\"shaft-outline\" data-shaft=\"{}\" d=\"{d}Z\" fill=\"#d9d9d9\" stroke=\"#333\" stroke-width=\"1\"/>",
                escape(&shaft.name)
            );
            for (i, seg) in shaft.segments.iter().enumerate() {
                if seg.inner_diameter_m > 0.0 {
                    let r = seg.inner_diameter_m / 2.0 * scale;
                    let _ = writeln!(
                        body,
                        "<rect class=\"shaft-bore\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#ffffff\" stroke=\"#888\" stroke-dasharray=\"3 2\"/>",
                        c(x_of(s, z[i])),
                        c(yc - r),
                        c(seg.length_m * scale),
                        c(2.0 * r)
                    );
                }
            }
        }
        // Centre line.
        let _ = writeln!(
            body,
            "<path d=\"M {} {} L {} {}\" stroke=\"#666\" stroke-width=\"0.8\" stroke-dasharray=\"12 3 2 3\"/>",
            c(x_of(s, z[0]) - 10.0),
            c(yc),
            c(x_of(s, z[z.len() - 1]) + 10.0),
            c(yc)
        );
        // Disks (geometric form to scale, property form as markers).
        for d in case.disks.iter().filter(|d| d.shaft == shaft.name) {
            let x = x_of(s, z.get(d.node).copied().unwrap_or(0.0));
            match (d.outer_diameter_m, d.thickness_m) {
                (Some(od), Some(t)) => {
                    let _ = writeln!(
                        body,
                        "<rect class=\"disk\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#b5cf9f\" stroke=\"#333\"><title>disk {}: {} mm x {} mm</title></rect>",
                        c(x - t / 2.0 * scale),
                        c(yc - od / 2.0 * scale),
                        c(t * scale),
                        c(od * scale),
                        escape(&d.name),
                        mm(od),
                        mm(t)
                    );
                }
                _ => {
                    let h = (r_lane * 0.6).max(10.0);
                    let _ = writeln!(
                        body,
                        "<rect class=\"disk\" x=\"{}\" y=\"{}\" width=\"6\" height=\"{}\" fill=\"#b5cf9f\" stroke=\"#333\" stroke-dasharray=\"2 2\"><title>disk {} (mass and inertia given, drawn without size)</title></rect>",
                        c(x - 3.0),
                        c(yc - h),
                        c(2.0 * h),
                        escape(&d.name)
                    );
                }
            }
            let y = labels.place(x, yc - r_lane - 18.0, &d.name, 11.0, "middle", -1.0);
            let _ = writeln!(
                body,
                "<text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\" fill=\"#375\">{}</text>",
                c(x),
                c(y),
                escape(&d.name)
            );
        }
        // Lumped inertias: a hatched marker on the axis.
        for j in case.inertias.iter().filter(|j| j.shaft == shaft.name) {
            let x = x_of(s, z.get(j.node).copied().unwrap_or(0.0));
            let h = (outer_radius_at(case, s, j.node) * scale + 8.0).max(12.0);
            let label_y = labels.place(x, yc - h - 4.0, &j.name, 11.0, "middle", -1.0);
            let _ = writeln!(
                body,
                "<rect class=\"inertia\" x=\"{}\" y=\"{}\" width=\"8\" height=\"{}\" fill=\"#f2c57c\" stroke=\"#333\"><title>inertia {}: {} kg m^2 (drawn without size)</title></rect>\n\
                 <text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\" fill=\"#850\">{}</text>",
                c(x - 4.0),
                c(yc - h),
                c(2.0 * h),
                escape(&j.name),
                num(j.polar_inertia_kg_m2, 4),
                c(x),
                c(label_y),
                escape(&j.name)
            );
        }
        // Gears: face width x pitch diameter.
        for g in case.gears.iter().filter(|g| g.shaft == shaft.name) {
            let x = x_of(s, z.get(g.node).copied().unwrap_or(0.0));
            let r = g.pitch_diameter_m / 2.0 * scale;
            let w = g.face_width_m * scale;
            let driver = case.meshes.iter().any(|m| m.driver == g.name);
            let text = format!("{}{}", g.name, if driver { " (driver)" } else { "" });
            let label_y = labels.place(x, yc - r - 5.0, &text, 12.0, "middle", -1.0);
            let _ = writeln!(
                body,
                "<rect class=\"gear\" data-gear=\"{name}\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#9ec3e6\" fill-opacity=\"0.85\" stroke=\"#1f4e79\" stroke-width=\"1.2\"><title>gear {name}: {} teeth, pitch diameter {} mm, face width {} mm</title></rect>\n\
                 <text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\" fill=\"#1f4e79\">{}</text>",
                c(x - w / 2.0),
                c(yc - r),
                c(w),
                c(2.0 * r),
                g.teeth,
                mm(g.pitch_diameter_m),
                mm(g.face_width_m),
                c(x),
                c(label_y),
                escape(&text),
                name = escape(&g.name),
            );
        }
        // Bearings: a ground symbol under the shaft at the node, tagged B1, B2 ... .
        for (bi, b) in case.bearings.iter().enumerate() {
            if b.shaft != shaft.name {
                continue;
            }
            let bearing_tag = bi + 1;
            let x = x_of(s, z.get(b.node).copied().unwrap_or(0.0));
            let top = yc + outer_radius_at(case, s, b.node) * scale;
            let tag_y = labels.place(
                x,
                yc + r_lane + 18.0,
                &format!("B{bearing_tag}"),
                10.0,
                "middle",
                1.0,
            );
            let _ = writeln!(
                body,
                "<g class=\"bearing\" data-bearing=\"{name}\"><title>B{bearing_tag} {name}: kxx {} N/m, kyy {} N/m, cxx {} N s/m, cyy {} N s/m</title>\
                 <path d=\"M {} {} L {} {} L {} {} Z M {} {} L {} {}\" fill=\"#555\" stroke=\"#222\"/>\
                 <text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"middle\">B{bearing_tag}</text></g>",
                num(b.kxx_n_per_m, 4),
                num(b.kyy_n_per_m, 4),
                num(b.cxx_n_s_per_m, 4),
                num(b.cyy_n_s_per_m, 4),
                c(x),
                c(top),
                c(x - 6.0),
                c(top + 10.0),
                c(x + 6.0),
                c(top + 10.0),
                c(x - 9.0),
                c(top + 12.0),
                c(x + 9.0),
                c(top + 12.0),
                c(x),
                c(tag_y),
                name = escape(&b.name),
            );
        }
        body += &nodes;
        let _ = writeln!(body, "</g>");
    }

    // Drive input and output: an arrow and the static torque at the node.
    let drive = |loc: Option<&crate::case::Location>, gear: Option<&String>| {
        loc.map(|l| (shaft_of(case, &l.shaft), l.node)).or_else(|| {
            gear.and_then(|g| case.gear_index(g)).map(|i| {
                let g = &case.gears[i];
                (shaft_of(case, &g.shaft), g.node)
            })
        })
    };
    let first = case.meshes.first().map(|m| &m.driver);
    let last = case.meshes.last().map(|m| &m.driven);
    for (what, at) in [
        ("input torque", drive(case.drive.input.as_ref(), first)),
        ("load torque", drive(case.drive.output.as_ref(), last)),
    ] {
        let Some((s, node)) = at else { continue };
        let z = node_z(case, s);
        let x = x_of(s, z.get(node).copied().unwrap_or(0.0));
        let y = centres[s] + radii[s] * scale + 66.0;
        let torque = model
            .dofs
            .len()
            .checked_sub(1)
            .map(|_| model.static_force[model.dofs.index(s, node, Dof::Rz)])
            .unwrap_or(f64::NAN);
        let anchor = if x < width / 2.0 { "start" } else { "end" };
        let text = format!("{what} {} N m", num(torque, 4));
        let text_y = labels.place(x, y, &text, 11.0, anchor, 1.0);
        let _ = writeln!(
            body,
            "<g class=\"drive\"><path d=\"M {} {} L {} {} M {} {} L {} {} L {} {}\" stroke=\"#c00\" stroke-width=\"1.5\" fill=\"none\"/>\
             <text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"{anchor}\" fill=\"#c00\">{}</text></g>",
            c(x),
            c(y - 14.0),
            c(x),
            c(y - 24.0),
            c(x - 4.0),
            c(y - 19.0),
            c(x),
            c(y - 25.0),
            c(x + 4.0),
            c(y - 19.0),
            c(x),
            c(text_y),
            escape(&text),
        );
    }
    // Meshes: a dashed link between the two gears, named.
    for m in &case.meshes {
        let (Some(a), Some(b)) = (case.gear_index(&m.driver), case.gear_index(&m.driven)) else {
            continue;
        };
        let (ga, gb) = (&case.gears[a], &case.gears[b]);
        let (sa, sb) = (shaft_of(case, &ga.shaft), shaft_of(case, &gb.shaft));
        let xa = x_of(sa, node_z(case, sa).get(ga.node).copied().unwrap_or(0.0));
        let xb = x_of(sb, node_z(case, sb).get(gb.node).copied().unwrap_or(0.0));
        let (upper, lower, xu, xl, ru, rl) = if centres[sa] <= centres[sb] {
            (sa, sb, xa, xb, ga.pitch_diameter_m, gb.pitch_diameter_m)
        } else {
            (sb, sa, xb, xa, gb.pitch_diameter_m, ga.pitch_diameter_m)
        };
        let y0 = centres[upper] + ru / 2.0 * scale;
        let y1 = centres[lower] - rl / 2.0 * scale;
        // Along the right part of the faces, clear of the labels centred on the nodes.
        let dx = (ga.face_width_m.min(gb.face_width_m) * scale / 2.0 - 2.0).max(0.0);
        let (xu, xl) = (xu + dx, xl + dx);
        let text = format!("mesh {}", m.name);
        let text_x = (xu + xl) / 2.0 + 6.0;
        let text_y = labels.place(text_x, y1 - LANE_TOP_PX - 4.0, &text, 11.0, "start", 1.0);
        let _ = writeln!(
            body,
            "<g class=\"mesh-link\" data-mesh=\"{name}\"><path d=\"M {} {} L {} {}\" stroke=\"#c00\" stroke-width=\"1.2\" stroke-dasharray=\"5 3\"/>\
             <text x=\"{}\" y=\"{}\" font-size=\"11\" fill=\"#c00\">{}</text></g>",
            c(xu),
            c(y0),
            c(xl),
            c(y1 - 16.0),
            c(text_x),
            c(text_y),
            escape(&text),
            name = escape(&m.name),
        );
    }
    scale_bar(&mut body, MARGIN_PX, height - 20.0, scale);
    Drawing::new("model-side-view", (width, height), scale, &body, notes)
}

/// The centre distance of a mesh from the shaft positions (m), and whether the positions gave
/// it (false: the two shafts share a position, so the standard centre distance is used).
pub fn centre_distance(case: &Case, mesh: usize) -> (f64, bool) {
    let m = &case.meshes[mesh];
    let ga = &case.gears[case.gear_index(&m.driver).unwrap_or(0)];
    let gb = &case.gears[case.gear_index(&m.driven).unwrap_or(0)];
    let pa = case.shafts[shaft_of(case, &ga.shaft)].position_m;
    let pb = case.shafts[shaft_of(case, &gb.shaft)].position_m;
    let d = ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2)).sqrt();
    if d > 1e-9 {
        return (d, true);
    }
    let standard = if m.internal {
        (ga.pitch_diameter_m - gb.pitch_diameter_m).abs() / 2.0
    } else {
        (ga.pitch_diameter_m + gb.pitch_diameter_m) / 2.0
    };
    let given = m.ldp.as_ref().and_then(|l| l.operating_centre_distance_m);
    (given.filter(|a| *a > 0.0).unwrap_or(standard), false)
}

/// Base radius of a gear (m), from the base diameter or the pressure angle (the model's).
fn base_radius(case: &Case, model: &Model, gear: usize) -> f64 {
    model
        .gears
        .get(gear)
        .map(|g| g.base_radius_m)
        .unwrap_or(case.gears[gear].pitch_diameter_m / 2.0)
}

/// Shaft centres in the end view (m, y up): the case positions where every mesh's two shafts
/// are apart, else laid out along x through the meshes at their centre distances.
fn layout_positions(case: &Case, notes: &mut Vec<String>) -> Vec<[f64; 2]> {
    let mut pos: Vec<[f64; 2]> = case.shafts.iter().map(|s| s.position_m).collect();
    let all_given = (0..case.meshes.len()).all(|i| centre_distance(case, i).1);
    if all_given {
        return pos;
    }
    notes.push(
        "the shaft positions do not separate every meshing pair, so the end view lays the shafts \
         out along x at the meshes' centre distances"
            .into(),
    );
    let n = case.shafts.len();
    let mut placed = vec![false; n];
    let mut next_x = 0.0f64;
    for start in 0..n {
        if placed[start] {
            continue;
        }
        pos[start] = [next_x, 0.0];
        placed[start] = true;
        let mut queue = VecDeque::from([start]);
        while let Some(s) = queue.pop_front() {
            for (i, m) in case.meshes.iter().enumerate() {
                let a = shaft_of(
                    case,
                    &case.gears[case.gear_index(&m.driver).unwrap_or(0)].shaft,
                );
                let b = shaft_of(
                    case,
                    &case.gears[case.gear_index(&m.driven).unwrap_or(0)].shaft,
                );
                let other = if a == s {
                    b
                } else if b == s {
                    a
                } else {
                    continue;
                };
                if placed[other] {
                    continue;
                }
                let (d, _) = centre_distance(case, i);
                pos[other] = [pos[s][0] + d, pos[s][1]];
                placed[other] = true;
                queue.push_back(other);
            }
        }
        next_x = pos.iter().map(|p| p[0]).fold(next_x, f64::max) + 0.1;
    }
    pos
}

/// The end view (looking along -z, x to the right, y up): pitch circles (solid) and base
/// circles (dashed) at the shaft positions, and each mesh's line of action between the
/// base-circle tangent points, on the side the driver's spin sense puts it.
pub fn end_view(case: &Case, model: &Model) -> Drawing {
    let mut notes = Vec::new();
    let pos = layout_positions(case, &mut notes);
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for (gi, g) in case.gears.iter().enumerate() {
        let p = pos[shaft_of(case, &g.shaft)];
        let r = (g.pitch_diameter_m / 2.0).max(base_radius(case, model, gi));
        for k in 0..2 {
            lo[k] = lo[k].min(p[k] - r);
            hi[k] = hi[k].max(p[k] + r);
        }
    }
    let (w_m, h_m) = ((hi[0] - lo[0]).max(1e-6), (hi[1] - lo[1]).max(1e-6));
    let scale = (DRAW_WIDTH_PX * 0.85 / w_m).min(560.0 / h_m);
    let left = MARGIN_PX + 30.0;
    let top = MARGIN_PX + 30.0;
    // Wide enough for the mesh legend lines (about 7 px per character at 12 px).
    let legend_px = case
        .meshes
        .iter()
        .map(|m| 7.0 * (m.name.len() + m.driver.len() + 60) as f64)
        .fold(0.0, f64::max);
    let width = (left * 2.0 + w_m * scale)
        .max(520.0)
        .max(MARGIN_PX + legend_px);
    let height = top + h_m * scale + 90.0 + 16.0 * case.meshes.len() as f64;
    let px = |p: [f64; 2]| (left + (p[0] - lo[0]) * scale, top + (hi[1] - p[1]) * scale);
    let mut body = String::new();
    for (gi, g) in case.gears.iter().enumerate() {
        let s = shaft_of(case, &g.shaft);
        let (cx, cy) = px(pos[s]);
        let r = g.pitch_diameter_m / 2.0 * scale;
        let rb = base_radius(case, model, gi) * scale;
        let _ = writeln!(
            body,
            "<g class=\"gear-end\" data-gear=\"{name}\">\
             <circle class=\"pitch-circle\" data-gear=\"{name}\" cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"#9ec3e6\" fill-opacity=\"0.25\" stroke=\"#1f4e79\" stroke-width=\"1.3\"><title>{name}: pitch diameter {} mm</title></circle>\
             <circle class=\"base-circle\" data-gear=\"{name}\" cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"none\" stroke=\"#1f4e79\" stroke-width=\"0.8\" stroke-dasharray=\"4 3\"><title>{name}: base diameter {} mm</title></circle></g>",
            c(cx),
            c(cy),
            c(r),
            mm(g.pitch_diameter_m),
            c(cx),
            c(cy),
            c(rb),
            mm(2.0 * rb / scale),
            name = escape(&g.name),
        );
    }
    for (s, shaft) in case.shafts.iter().enumerate() {
        if !case.gears.iter().any(|g| g.shaft == shaft.name) {
            continue;
        }
        let (cx, cy) = px(pos[s]);
        let sense = match model.shafts.get(s).map(|m| m.speed_ratio) {
            Some(r) if r > 0.0 => "turns ccw",
            Some(r) if r < 0.0 => "turns cw",
            _ => "",
        };
        // The gears' names above the centre, the shaft's below: clear of the lines of
        // action, which run near the pitch points.
        let gears: Vec<String> = case
            .gears
            .iter()
            .filter(|g| g.shaft == shaft.name)
            .map(|g| {
                let driver = case.meshes.iter().any(|m| m.driver == g.name);
                format!(
                    "{}{} (z = {})",
                    g.name,
                    if driver { ", driver" } else { "" },
                    g.teeth
                )
            })
            .collect();
        // One line per gear above the centre (narrow enough for small gears), the shaft's name
        // and spin sense in two lines below.
        let _ = writeln!(
            body,
            "<path d=\"M {} {cy} L {} {cy} M {cx} {} L {cx} {}\" stroke=\"#000\" stroke-width=\"1\"/>",
            c(cx - 6.0),
            c(cx + 6.0),
            c(cy - 6.0),
            c(cy + 6.0),
            cx = c(cx),
            cy = c(cy),
        );
        for (k, g) in gears.iter().rev().enumerate() {
            let _ = writeln!(
                body,
                "<text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\" fill=\"#1f4e79\">{}</text>",
                c(cx),
                c(cy - 10.0 - 14.0 * k as f64),
                escape(g)
            );
        }
        let _ = writeln!(
            body,
            "<text x=\"{cx}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">{}</text>\
             <text x=\"{cx}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">{sense}</text>",
            c(cy + 18.0),
            escape(&shaft.name),
            c(cy + 31.0),
            cx = c(cx),
        );
    }
    for (i, m) in case.meshes.iter().enumerate() {
        let (Some(a), Some(b)) = (case.gear_index(&m.driver), case.gear_index(&m.driven)) else {
            continue;
        };
        let (sa, sb) = (
            shaft_of(case, &case.gears[a].shaft),
            shaft_of(case, &case.gears[b].shaft),
        );
        let (c1, c2) = (pos[sa], pos[sb]);
        let a_m = ((c2[0] - c1[0]).powi(2) + (c2[1] - c1[1]).powi(2)).sqrt();
        let (rb1, rb2) = (base_radius(case, model, a), base_radius(case, model, b));
        let cos_alpha = (rb1 + rb2) / a_m;
        // NaN-safe: a line of action exists only for a > 0 and r_b1 + r_b2 < a.
        let drawable = a_m > 0.0 && cos_alpha < 1.0;
        if m.internal || !drawable {
            notes.push(format!(
                "mesh {}: line of action not drawn ({})",
                m.name,
                if m.internal {
                    "internal mesh".to_string()
                } else {
                    format!(
                        "the base radii {} + {} mm do not fit the centre distance {} mm",
                        mm(rb1),
                        mm(rb2),
                        mm(a_m)
                    )
                }
            ));
            continue;
        }
        let alpha = cos_alpha.acos();
        let u = [(c2[0] - c1[0]) / a_m, (c2[1] - c1[1]) / a_m];
        let v = [-u[1], u[0]];
        // The driver's spin sense (+z: counter-clockwise here) picks the tangent: the force on
        // the driven gear must turn it against the driver (derivation in docs/report.md).
        let omega = model.shafts.get(sa).map_or(1.0, |s| s.speed_ratio);
        let sigma = if omega < 0.0 { 1.0 } else { -1.0 };
        let nrm = [
            alpha.cos() * u[0] + sigma * alpha.sin() * v[0],
            alpha.cos() * u[1] + sigma * alpha.sin() * v[1],
        ];
        let t1 = [c1[0] + rb1 * nrm[0], c1[1] + rb1 * nrm[1]];
        let t2 = [c2[0] - rb2 * nrm[0], c2[1] - rb2 * nrm[1]];
        let pitch_point = [
            c1[0] + a_m * rb1 / (rb1 + rb2) * u[0],
            c1[1] + a_m * rb1 / (rb1 + rb2) * u[1],
        ];
        let (x1, y1) = px(t1);
        let (x2, y2) = px(t2);
        let (xp, yp) = px(pitch_point);
        let (xc1, yc1) = px(c1);
        let (xc2, yc2) = px(c2);
        let (a_used, from_positions) = centre_distance(case, i);
        let _ = writeln!(
            body,
            "<g class=\"mesh-end\" data-mesh=\"{name}\" data-centre-distance-m=\"{}\" data-operating-pressure-angle-deg=\"{}\">\
             <path d=\"M {} {} L {} {}\" stroke=\"#999\" stroke-width=\"0.8\" stroke-dasharray=\"2 3\"/>\
             <path class=\"line-of-action\" data-mesh=\"{name}\" d=\"M {} {} L {} {}\" stroke=\"#c00\" stroke-width=\"1.6\"/>\
             <circle cx=\"{}\" cy=\"{}\" r=\"3\" fill=\"#c00\"/><circle cx=\"{}\" cy=\"{}\" r=\"3\" fill=\"#c00\"/>\
             <circle cx=\"{}\" cy=\"{}\" r=\"2.5\" fill=\"#fff\" stroke=\"#c00\"/>\
             <text x=\"{}\" y=\"{}\" font-size=\"12\" font-weight=\"bold\" fill=\"#c00\">M{tag}</text>\
             <text x=\"{}\" y=\"{}\" font-size=\"12\" fill=\"#c00\">M{tag} {name}: driver {driver}, a = {} mm{}, alpha' = {} deg</text></g>",
            c(a_used),
            c(alpha.to_degrees()),
            c(xc1),
            c(yc1),
            c(xc2),
            c(yc2),
            c(x1),
            c(y1),
            c(x2),
            c(y2),
            c(x1),
            c(y1),
            c(x2),
            c(y2),
            c(xp),
            c(yp),
            c(xp + 6.0),
            c(yp - 6.0),
            c(MARGIN_PX),
            c(top + h_m * scale + 40.0 + 16.0 * i as f64),
            mm(a_used),
            if from_positions { "" } else { " (standard)" },
            num(alpha.to_degrees(), 4),
            name = escape(&m.name),
            driver = escape(&m.driver),
            tag = i + 1,
        );
    }
    scale_bar(&mut body, MARGIN_PX, height - 20.0, scale);
    Drawing::new("model-end-view", (width, height), scale, &body, notes)
}
