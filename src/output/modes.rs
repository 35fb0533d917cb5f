//! Writers for the modal analysis: tables (CSV) and plots (SVG) of `gearsim modes`.

use std::path::{Path, PathBuf};

use super::{Cell, LinePlot, OutputError, Panels, Series, Table};
use crate::modal::{Campbell, ModalResult, Whirl};
use crate::model::{Dof, Model};

/// How many modes the shape plots show (more become unreadable).
const SHAPES_PLOTTED: usize = 6;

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

    for (s, sh) in model.shafts.iter().enumerate() {
        let mut lateral = LinePlot::new(
            format!(
                "Lateral mode shapes, shaft {} (line-of-action direction y)",
                sh.name
            ),
            "axial position z (m)",
            "uy (normalised)",
        );
        let mut torsion = LinePlot::new(
            format!("Torsional mode shapes, shaft {}", sh.name),
            "axial position z (m)",
            "rz (normalised)",
        );
        for m in modal.modes.iter().take(SHAPES_PLOTTED) {
            let scale = shape_scale(model, &m.shape);
            let name = format!("mode {} ({:.0} Hz)", m.number, m.frequency_hz);
            let pts = |d: Dof| -> Vec<(f64, f64)> {
                sh.node_z_m
                    .iter()
                    .enumerate()
                    .map(|(node, &z)| (z, m.shape[model.dofs.index(s, node, d)] / scale))
                    .collect()
            };
            lateral = lateral.series(Series::line(name.clone(), pts(Dof::Uy)).with_markers());
            torsion = torsion.series(Series::line(name, pts(Dof::Rz)).with_markers());
        }
        let p = dir.join(format!("mode_shapes_{}.svg", sh.name));
        Panels::new(format!("Mode shapes: {}", model.title))
            .panel(lateral)
            .panel(torsion)
            .write_svg(&p, 900, 900)?;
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
    ])?;
    for (k, &rpm) in campbell.speeds_rpm.iter().enumerate() {
        for (m, &f) in campbell.frequencies_hz[k].iter().enumerate() {
            t.push_row([
                Cell::from(rpm),
                (m + 1).into(),
                f.into(),
                campbell.damping_ratios[k][m].into(),
                whirl_name(campbell.whirl[k][m]).into(),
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
    let count = campbell
        .frequencies_hz
        .iter()
        .map(|f| f.len())
        .min()
        .unwrap_or(0);
    let mut fmax: f64 = 0.0;
    for m in 0..count {
        let pts: Vec<(f64, f64)> = campbell
            .speeds_rpm
            .iter()
            .zip(&campbell.frequencies_hz)
            .map(|(&s, f)| (s, f[m]))
            .collect();
        fmax = fmax.max(pts.iter().map(|p| p.1).fold(0.0, f64::max));
        let w = campbell.whirl.first().map(|w| w[m]).unwrap_or(Whirl::None);
        plot = plot.series(Series::line(
            format!("mode {} ({})", m + 1, whirl_name(w)),
            pts,
        ));
    }
    if let (Some(&lo), Some(&hi)) = (campbell.speeds_rpm.first(), campbell.speeds_rpm.last()) {
        if model.meshes.is_empty() {
            for h in 1..=model.mesh_harmonics.min(3) {
                let f = |rpm: f64| h as f64 * rpm / 60.0;
                plot = plot.series(Series::dashed(
                    format!("{h}x shaft speed"),
                    vec![(lo, f(lo)), (hi, f(hi))],
                ));
            }
        }
        for mesh in &model.meshes {
            for h in 1..=model.mesh_harmonics.min(3) {
                let f = |rpm: f64| h as f64 * mesh.mesh_frequency.value() * rpm / 60.0;
                plot = plot.series(Series::dashed(
                    format!("{}x mesh frequency ({})", h, mesh.name),
                    vec![(lo, f(lo)), (hi, f(hi))],
                ));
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

fn shape_scale(model: &Model, shape: &[f64]) -> f64 {
    let mut s: f64 = 0.0;
    for (i, v) in shape.iter().enumerate() {
        let d = model.dofs.locate(i).2;
        let w = match d {
            Dof::Ux | Dof::Uy | Dof::Uz => 1.0,
            // Rotations weighted by a base radius so torsional and lateral shapes compare.
            _ => model
                .gears
                .iter()
                .map(|g| g.base_radius_m)
                .fold(0.0, f64::max)
                .max(1e-3),
        };
        s = s.max(v.abs() * w);
    }
    if s > 0.0 {
        s
    } else {
        1.0
    }
}
