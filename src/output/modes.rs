//! Writers for the modal analysis: tables (CSV) and plots (SVG) of `gearsim modes`.

use std::path::{Path, PathBuf};

use super::plot::{palette, units::MM_PER_M};
use super::{Cell, LinePlot, OutputError, Panels, Series, Table};
use crate::modal::{Campbell, ModalResult, Whirl};
use crate::model::{Dof, Model};

/// Modes per mode-shape panel (more lines in one panel become unreadable).
const SHAPES_PER_PANEL: usize = 6;
/// Most modes drawn in the mode-shape figures (a refined model can have hundreds below the
/// top mesh frequency; the CSV holds them all).
const SHAPES_MAX: usize = 36;

fn whirl_name(w: Whirl) -> &'static str {
    match w {
        Whirl::Forward => "forward",
        Whirl::Backward => "backward",
        Whirl::Mixed => "mixed",
        Whirl::None => "none",
    }
}

/// Write every modal output into `dir`; returns the files written.
pub fn write_modes(
    dir: &Path,
    model: &Model,
    modal: &ModalResult,
    campbell: &Campbell,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();

    let mut t = Table::new([
        "mode",
        "frequency_hz",
        "damping_ratio",
        "character",
        "torsion_energy_share",
        "lateral_energy_share",
        "axial_energy_share",
        "mesh_energy_share",
    ])?;
    for m in &modal.modes {
        t.push_row([
            Cell::from(m.number),
            m.frequency_hz.into(),
            m.damping_ratio.into(),
            m.energy.character().into(),
            m.energy.torsion.into(),
            m.energy.lateral.into(),
            m.energy.axial.into(),
            m.energy.mesh.into(),
        ])?;
    }
    let p = dir.join("modes.csv");
    t.write_csv(&p)?;
    written.push(p);

    let mut t = Table::new(["rigid_mode", "frequency_hz", "description"])?;
    for (i, r) in modal.rigid_modes.iter().enumerate() {
        t.push_row([Cell::from(i + 1), 0.0.into(), r.description.clone().into()])?;
    }
    let p = dir.join("rigid_modes.csv");
    t.write_csv(&p)?;
    written.push(p);

    let mut cols = vec![
        "mode".to_string(),
        "shaft".into(),
        "node".into(),
        "z_m".into(),
    ];
    cols.extend(Dof::ALL.iter().map(|d| d.label().to_string()));
    let mut t = Table::new(cols)?;
    for m in &modal.modes {
        // Scale each shape to a largest translation or r_b-weighted rotation of 1 (shape only).
        let scale = shape_scale(model, &m.shape);
        for (s, sh) in model.shafts.iter().enumerate() {
            for (node, &z) in sh.node_z_m.iter().enumerate() {
                let mut row: Vec<Cell> = vec![
                    m.number.into(),
                    sh.name.clone().into(),
                    node.into(),
                    z.into(),
                ];
                for d in Dof::ALL {
                    row.push((m.shape[model.dofs.index(s, node, d)] / scale).into());
                }
                t.push_row(row)?;
            }
        }
    }
    let p = dir.join("mode_shapes.csv");
    t.write_csv(&p)?;
    written.push(p);

    let shown = shape_modes_plotted(model, modal, campbell);
    for (s, sh) in model.shafts.iter().enumerate() {
        let mut panels = Panels::new(format!("Mode shapes: {}", model.title));
        let groups: Vec<&[crate::modal::Mode]> =
            modal.modes[..shown].chunks(SHAPES_PER_PANEL).collect();
        for group in &groups {
            let (first, last) = (group[0].number, group[group.len() - 1].number);
            let mut lateral = LinePlot::new(
                format!(
                    "Lateral (y, line of action), shaft {}, modes {first}-{last}",
                    sh.name
                ),
                "axial position z (mm)",
                "uy (normalised)",
            );
            let mut torsion = LinePlot::new(
                format!("Torsional, shaft {}, modes {first}-{last}", sh.name),
                "axial position z (mm)",
                "rz x r_b (normalised)",
            );
            for m in group.iter() {
                let scale = shape_scale(model, &m.shape);
                let name = format!(
                    "mode {} ({:.0} Hz, {})",
                    m.number,
                    m.frequency_hz,
                    m.energy.character()
                );
                // Rotations times the base radius, as in the normalisation: on one scale
                // with the translations (|value| <= 1).
                let pts = |d: Dof, weight: f64| -> Vec<(f64, f64)> {
                    sh.node_z_m
                        .iter()
                        .enumerate()
                        .map(|(node, &z)| {
                            (
                                z * MM_PER_M,
                                m.shape[model.dofs.index(s, node, d)] * weight / scale,
                            )
                        })
                        .collect()
                };
                // One colour per mode number across the panels of every shaft.
                let color = palette(m.number.saturating_sub(1));
                lateral = lateral.series(
                    Series::line(name.clone(), pts(Dof::Uy, 1.0))
                        .with_markers()
                        .with_color(color),
                );
                torsion = torsion.series(
                    Series::line(name, pts(Dof::Rz, rotation_weight(model)))
                        .with_markers()
                        .with_color(color),
                );
            }
            panels = panels.panel(lateral).panel(torsion);
        }
        let p = dir.join(format!("mode_shapes_{}.svg", sh.name));
        panels.write_svg(&p, 1100, 420 * 2 * groups.len().max(1) as u32)?;
        written.push(p);
    }

    if !model.probes.is_empty() {
        written.push(super::probes::write_mode_probes(
            dir,
            model,
            modal,
            |shape| shape_scale(model, shape),
        )?);
    }

    // A plain rotor's excitations are the orders of its shaft speeds (modal::Interference).
    let mut t = if model.meshes.is_empty() {
        Table::new(["mode", "frequency_hz", "excitation", "order", "speed_rpm"])?
    } else {
        Table::new(["mode", "frequency_hz", "mesh", "harmonic", "speed_rpm"])?
    };
    for i in &modal.interference {
        t.push_row([
            Cell::from(i.mode),
            i.frequency_hz.into(),
            i.mesh.clone().into(),
            i.harmonic.into(),
            i.speed_rpm.into(),
        ])?;
    }
    let p = dir.join("interference.csv");
    t.write_csv(&p)?;
    written.push(p);

    let mut t = Table::new([
        "speed_rpm",
        "mode",
        "frequency_hz",
        "damping_ratio",
        "whirl",
        "branch",
        "branch_mac",
    ])?;
    for (k, &rpm) in campbell.speeds_rpm.iter().enumerate() {
        for (m, &f) in campbell.frequencies_hz[k].iter().enumerate() {
            // The tracked branch this root belongs to (1-based), and its MAC with the
            // branch's previous root.
            let branch = campbell.branches[k].iter().position(|&r| r == Some(m));
            let (b_cell, mac_cell) = match branch {
                Some(b) => (Cell::from(b + 1), Cell::from(campbell.branch_mac[k][b])),
                None => (Cell::Text(String::new()), Cell::Text(String::new())),
            };
            t.push_row([
                Cell::from(rpm),
                (m + 1).into(),
                f.into(),
                campbell.damping_ratios[k][m].into(),
                whirl_name(campbell.whirl[k][m]).into(),
                b_cell,
                mac_cell,
            ])?;
        }
    }
    let p = dir.join("campbell.csv");
    t.write_csv(&p)?;
    written.push(p);

    let mut plot = LinePlot::new(
        format!("Campbell diagram: {}", model.title),
        "driver speed (rpm)",
        "damped natural frequency (Hz)",
    );
    let mut fmax: f64 = 0.0;
    let branches = campbell.branch_count();
    for b in 0..branches {
        let f = campbell.branch_frequencies_hz(b);
        fmax = f
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(fmax, f64::max);
        let pts: Vec<(f64, f64)> = campbell.speeds_rpm.iter().copied().zip(f).collect();
        // The whirl at the highest speed where it is forward or backward: at low speed a
        // forward / backward pair is still nearly planar (mixed), and a tilting whirl can read
        // as "none" at high speed, where its rotations outweigh its translations.
        let whirls: Vec<Whirl> = campbell.branch_whirl(b).into_iter().flatten().collect();
        let w = whirls
            .iter()
            .rev()
            .find(|w| matches!(w, Whirl::Forward | Whirl::Backward))
            .or(whirls.last())
            .copied()
            .unwrap_or(Whirl::None);
        plot = plot.series(Series::line(
            format!("mode {} ({})", b + 1, whirl_name(w)),
            pts,
        ));
    }
    if let (Some(&lo), Some(&hi)) = (campbell.speeds_rpm.first(), campbell.speeds_rpm.last()) {
        let mut k = branches;
        if model.meshes.is_empty() {
            for h in 1..=model.mesh_harmonics.min(3) {
                let f = |rpm: f64| h as f64 * rpm / 60.0;
                plot = plot.series(
                    Series::dashed(format!("{h}x shaft speed"), vec![(lo, f(lo)), (hi, f(hi))])
                        .with_color(palette(k)),
                );
                k += 1;
            }
        }
        for mesh in &model.meshes {
            for h in 1..=model.mesh_harmonics.min(3) {
                let f = |rpm: f64| h as f64 * mesh.mesh_frequency.value() * rpm / 60.0;
                plot = plot.series(
                    Series::dashed(
                        format!("{h}x mesh frequency ({})", mesh.name),
                        vec![(lo, f(lo)), (hi, f(hi))],
                    )
                    .with_color(palette(k)),
                );
                k += 1;
            }
        }
        if fmax > 0.0 {
            plot = plot.y_range(0.0, fmax * 1.05);
        }
    }
    let p = dir.join("campbell.svg");
    plot.write_svg(&p, 1000, 700)?;
    written.push(p);
    Ok(written)
}

/// How many of the modes (from the first) the shape figures draw: every mode up to the
/// highest mesh frequency of the Campbell speed range (5 % margin), at least through the mode
/// with the largest mesh energy share (the gear-pair mode that sets the main resonance) and at
/// least [`SHAPES_PER_PANEL`], at most [`SHAPES_MAX`].
fn shape_modes_plotted(model: &Model, modal: &ModalResult, campbell: &Campbell) -> usize {
    let top_rpm = campbell
        .speeds_rpm
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let top_mesh_hz = model
        .meshes
        .iter()
        .map(|m| m.mesh_frequency.value() * top_rpm / 60.0)
        .fold(0.0f64, f64::max);
    let below = modal
        .modes
        .iter()
        .take_while(|m| m.frequency_hz <= 1.05 * top_mesh_hz)
        .count();
    let gear_pair = modal
        .modes
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.energy.mesh.total_cmp(&b.1.energy.mesh))
        .map_or(0, |(i, _)| i + 1);
    // max then min, not clamp: SHAPES_MAX is the stronger limit.
    let wanted = below.max(gear_pair).max(SHAPES_PER_PANEL);
    wanted.min(SHAPES_MAX).min(modal.modes.len())
}

/// Weight of rotations in the shape normalisation: the largest base radius (m), so that
/// torsional and lateral shapes compare.
fn rotation_weight(model: &Model) -> f64 {
    model
        .gears
        .iter()
        .map(|g| g.base_radius_m)
        .fold(0.0, f64::max)
        .max(1e-3)
}

fn shape_scale(model: &Model, shape: &[f64]) -> f64 {
    let mut s: f64 = 0.0;
    let rot = rotation_weight(model);
    for (i, v) in shape.iter().enumerate() {
        let d = model.dofs.locate(i).2;
        let w = match d {
            Dof::Ux | Dof::Uy | Dof::Uz => 1.0,
            _ => rot,
        };
        s = s.max(v.abs() * w);
    }
    if s > 0.0 {
        s
    } else {
        1.0
    }
}
