//! Writers for the speed sweep (`gearsim sweep`): NLGRD's .dsl .msh .brf .brd as CSV, plus
//! time histories, and SVG plots with up and down sweeps distinguished. A point that did not
//! converge is written with its status and empty value cells, and is a gap in the plots.

use std::path::{Path, PathBuf};

use super::plot::palette;
use super::plot::units::{self, MS_PER_S, UM_PER_M};
use super::{Cell, CsvWriter, LinePlot, OutputError, Panels, Rgb, Series, Table};
use crate::hb::ContactRegime;
use crate::sweep::{
    mesh_columns, Direction, PointKind, PointStatus, PointValues, SpeedResult, SweepResult,
    TimeDomainSummary,
};

fn regime_name(r: ContactRegime) -> &'static str {
    match r {
        ContactRegime::NoImpact => "no_impact",
        ContactRegime::SingleSided => "single_sided",
        ContactRegime::DoubleSided => "double_sided",
    }
}

fn empty() -> Cell {
    Cell::Text(String::new())
}

/// Write `path`: the per-point columns every sweep file starts with, then `extra` columns
/// filled by `values` for points with a periodic solution (and left empty otherwise). Rows
/// are streamed to the file one speed point at a time (a long sweep's table is never held
/// whole). Returns the path.
pub(super) fn write_sweep_table(
    path: PathBuf,
    result: &SweepResult,
    extra: &[String],
    values: impl Fn(&PointValues) -> Vec<Cell>,
) -> Result<PathBuf, OutputError> {
    write_sweep_table_with(path, result, extra, values, |_| None)
}

/// [`write_sweep_table`] with `fallback` filling the extra columns of points without a
/// periodic solution from the time integration's steady state there (a speed without stable
/// periodic motion).
fn write_sweep_table_with(
    path: PathBuf,
    result: &SweepResult,
    extra: &[String],
    values: impl Fn(&PointValues) -> Vec<Cell>,
    fallback: impl Fn(&TimeDomainSummary) -> Option<Vec<Cell>>,
) -> Result<PathBuf, OutputError> {
    let mut cols: Vec<String> = vec!["speed_rpm".to_string()];
    cols.extend(mesh_columns(&result.mesh_names, "mesh_frequency_hz"));
    cols.extend(
        [
            "direction",
            "status",
            "period",
            "stability",
            "floquet_multiplier_max",
            "curve",
            "iterations",
            "relative_residual",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    cols.extend(extra.iter().cloned());
    let mut t = CsvWriter::create(&path, cols)?;
    for b in &result.branches {
        for p in &b.points {
            let (stability, multiplier) = match p.stability() {
                Some(s) => (
                    Cell::from(if s.stable { "stable" } else { "unstable" }),
                    Cell::from(s.max_multiplier_modulus),
                ),
                None => (empty(), empty()),
            };
            // The period of the motion: the solution's, or what the time integration found
            // (period_<n>) where no periodic solution was followed.
            let period = match (p.period(), p.time_domain()) {
                (Some(n), _) => Cell::from(n),
                (_, Some(td)) => td
                    .periodicity
                    .strip_prefix("period_")
                    .and_then(|n| n.parse::<usize>().ok())
                    .map(Cell::from)
                    .unwrap_or_else(empty),
                _ => empty(),
            };
            let mut row: Vec<Cell> = vec![p.speed_rpm.into()];
            row.extend(p.mesh_frequency_hz.iter().map(|&f| Cell::from(f)));
            row.extend([
                b.direction.name().into(),
                p.status().name().into(),
                period,
                stability,
                multiplier,
                p.curve().map(Cell::from).unwrap_or_else(empty),
                p.iterations.into(),
                if p.relative_residual.is_finite() {
                    p.relative_residual.into()
                } else {
                    empty()
                },
            ]);
            if let Some(v) = p.values() {
                row.extend(values(v));
            } else if let Some(cells) = p.time_domain().and_then(&fallback) {
                row.extend(cells);
            } else {
                row.extend(extra.iter().map(|_| empty()));
            }
            t.write_cells(&row)?;
        }
    }
    t.finish()?;
    Ok(path)
}

/// Runs a sweep curve is thinned to in the plots (about two points per pixel column of the
/// 1 000 px wide plots; the CSV files hold every point).
const PLOT_BUCKETS: usize = 1000;

fn series_for(
    result: &SweepResult,
    name: &str,
    value: impl Fn(&SpeedResult) -> Option<f64>,
) -> Vec<Series> {
    result
        .branches
        .iter()
        .map(|b| {
            let pts: Vec<(f64, f64)> = b
                .points
                .iter()
                .map(|p| (p.speed_rpm, value(p).unwrap_or(f64::NAN)))
                .collect();
            let label = format!("{name} ({} sweep)", b.direction.name());
            match b.direction {
                Direction::Down => Series::dashed(label, pts),
                _ => Series::line(label, pts),
            }
            .thinned(PLOT_BUCKETS)
        })
        .collect()
}

/// Write a sweep plot unless it has nothing to draw (every point of the sweep failed): it is
/// left out, and the tables say why.
fn write_plot(
    plot: &LinePlot,
    path: PathBuf,
    written: &mut Vec<PathBuf>,
) -> Result<(), OutputError> {
    match plot.write_svg(&path, 1000, 650) {
        Ok(()) => {
            written.push(path);
            Ok(())
        }
        Err(OutputError::NoData { .. }) => Ok(()),
        Err(e) => Err(e),
    }
}

/// Write all sweep outputs into `dir`; returns the files written.
pub fn write_sweep(dir: &Path, result: &SweepResult) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();
    let save = |t: Table, name: &str, written: &mut Vec<PathBuf>| -> Result<(), OutputError> {
        let p = dir.join(name);
        t.write_csv(&p)?;
        written.push(p);
        Ok(())
    };

    // A plain rotor (no meshes) has no DSLR or DTE to write.
    let geared = !result.mesh_names.is_empty();

    if geared {
        write_mesh_tables(dir, result, &mut written)?;
    }

    // Bearing forces (.brf) and displacements (.brd).
    let mut cols = Vec::new();
    for b in &result.bearing_names {
        for c in [
            "static_force_n",
            "dynamic_force_n",
            "max_force_n",
            "fx_amplitude_n",
            "fy_amplitude_n",
        ] {
            cols.push(format!("{b}_{c}"));
        }
    }
    let p = write_sweep_table(dir.join("bearing_forces.csv"), result, &cols, |v| {
        v.bearings
            .iter()
            .flat_map(|b| {
                vec![
                    Cell::from(b.static_force_n),
                    b.dynamic_force_n.into(),
                    b.max_force_n.into(),
                    b.fx_amplitude_n.into(),
                    b.fy_amplitude_n.into(),
                ]
            })
            .collect()
    })?;
    written.push(p);
    // Axial forces and tilting moments (helical meshes load them; spur models have none).
    let helical = result
        .branches
        .iter()
        .flat_map(|b| &b.points)
        .filter_map(|p| p.values())
        .any(|v| v.bearings.iter().any(|b| b.axial.is_some()));
    if helical {
        let mut cols = Vec::new();
        for b in &result.bearing_names {
            for c in [
                "static_axial_force_n",
                "axial_force_amplitude_n",
                "static_moment_x_n_m",
                "static_moment_y_n_m",
                "dynamic_moment_n_m",
            ] {
                cols.push(format!("{b}_{c}"));
            }
        }
        let p = write_sweep_table(dir.join("bearing_axial_forces.csv"), result, &cols, |v| {
            v.bearings
                .iter()
                .flat_map(|b| match b.axial {
                    Some(a) => vec![
                        Cell::from(a.static_axial_force_n),
                        a.axial_force_amplitude_n.into(),
                        a.static_moment_x_n_m.into(),
                        a.static_moment_y_n_m.into(),
                        a.dynamic_moment_n_m.into(),
                    ],
                    None => vec![empty(); 5],
                })
                .collect()
        })?;
        written.push(p);
    }
    let cols: Vec<String> = result
        .bearing_names
        .iter()
        .map(|b| format!("{b}_dynamic_displacement_m"))
        .collect();
    let p = write_sweep_table(dir.join("bearing_displacements.csv"), result, &cols, |v| {
        v.bearings
            .iter()
            .map(|b| Cell::from(b.dynamic_displacement_m))
            .collect()
    })?;
    written.push(p);
    // Bearings in radial clearance: contact per speed (only when the case has one, so that
    // other cases write the same files as before).
    let in_clearance: Vec<usize> = result
        .branches
        .iter()
        .flat_map(|b| b.points.iter())
        .find_map(|p| p.values())
        .map(|v| {
            v.bearings
                .iter()
                .enumerate()
                .filter(|(_, b)| b.clearance.is_some())
                .map(|(i, _)| i)
                .collect()
        })
        .unwrap_or_default();
    if !in_clearance.is_empty() {
        let mut cols = Vec::new();
        for &i in &in_clearance {
            let b = &result.bearing_names[i];
            for c in [
                "contact_fraction",
                "max_eccentricity_m",
                "max_radial_force_n",
            ] {
                cols.push(format!("{b}_{c}"));
            }
        }
        let p = write_sweep_table(dir.join("bearing_contact.csv"), result, &cols, |v| {
            in_clearance
                .iter()
                .flat_map(|&i| {
                    let c = v.bearings[i]
                        .clearance
                        .unwrap_or(crate::sweep::ClearancePoint {
                            contact_fraction: 0.0,
                            max_eccentricity_m: 0.0,
                            max_radial_force_n: 0.0,
                        });
                    vec![
                        Cell::from(c.contact_fraction),
                        c.max_eccentricity_m.into(),
                        c.max_radial_force_n.into(),
                    ]
                })
                .collect()
        })?;
        written.push(p);
    }
    if !result.probes.is_empty() {
        written.push(super::probes::write_sweep_probes(dir, result)?);
    }

    // Plots.
    for (j, m) in result.mesh_names.iter().enumerate() {
        let plot = dslr_plot(
            result,
            j,
            format!("Dynamic-to-static load ratio, mesh {m}: {}", result.title),
        );
        let p = dir.join(format!("dslr_{m}.svg"));
        write_plot(&plot, p, &mut written)?;
        if !result.curves.is_empty() {
            let mut plot = LinePlot::new(
                format!("Solution curves, mesh {m}: {}", result.title),
                "driver speed (rpm)",
                "DSLR max = F / W (-)",
            );
            for s in curve_series(result, j) {
                plot = plot.series(s);
            }
            let p = dir.join(format!("branches_{m}.svg"));
            write_plot(&plot, p, &mut written)?;
        }
        let plot = dte_plot(
            result,
            j,
            format!("Dynamic transmission error, mesh {m}: {}", result.title),
        );
        let p = dir.join(format!("dte_{m}.svg"));
        write_plot(&plot, p, &mut written)?;
    }
    if let Some((panels, drawable)) =
        bearing_force_panels(result, format!("Dynamic bearing forces: {}", result.title))
    {
        let p = dir.join("bearing_forces.svg");
        panels.write_svg(&p, 1000, bearing_force_panels_height_px(drawable))?;
        written.push(p);
    }

    if !result.curves.is_empty() {
        write_continuation(dir, result, &mut written)?;
    }

    // Time histories over one period (thesis figs. 5.49-5.52).
    for th in &result.time_histories {
        let mut cols = vec!["time_s".to_string()];
        for m in &result.mesh_names {
            cols.push(format!("{m}_relative_displacement_m"));
            cols.push(format!("{m}_mesh_force_n"));
            cols.push(format!("{m}_dte_m"));
        }
        let mut t = Table::new(cols)?;
        for (k, &time) in th.time_s.iter().enumerate() {
            let mut row = vec![Cell::from(time)];
            for j in 0..result.mesh_names.len() {
                row.push(th.relative_displacement_m[j][k].into());
                row.push(th.mesh_force_n[j][k].into());
                row.push(th.dte_m[j][k].into());
            }
            t.push_row(row)?;
        }
        let stem = format!(
            "time_history_{:.0}rpm_{}",
            th.speed_rpm,
            th.direction.name()
        );
        save(t, &format!("{stem}.csv"), &mut written)?;
        let mut panels = Panels::new(format!(
            "One period at {:.0} rpm ({} sweep)",
            th.speed_rpm,
            th.direction.name()
        ));
        for (j, m) in result.mesh_names.iter().enumerate() {
            let pts = |v: &Vec<f64>| -> Vec<(f64, f64)> {
                th.time_s.iter().copied().zip(v.iter().copied()).collect()
            };
            let (f_unit, f_name) = units::force(units::max_abs(&th.mesh_force_n[j]));
            panels = panels
                .panel(
                    LinePlot::new(
                        format!("relative displacement p, mesh {m}"),
                        "time (ms)",
                        "p (um)",
                    )
                    .series(
                        Series::line("", pts(&th.relative_displacement_m[j]))
                            .scaled(MS_PER_S, UM_PER_M),
                    ),
                )
                .panel(
                    LinePlot::new(
                        format!("mesh force, mesh {m}"),
                        "time (ms)",
                        format!("F ({f_name})"),
                    )
                    .series(Series::line("", pts(&th.mesh_force_n[j])).scaled(MS_PER_S, f_unit)),
                )
                .panel(
                    LinePlot::new(
                        format!("dynamic transmission error, mesh {m}"),
                        "time (ms)",
                        "DTE (um)",
                    )
                    .series(Series::line("", pts(&th.dte_m[j])).scaled(MS_PER_S, UM_PER_M)),
                );
        }
        let p = dir.join(format!("{stem}.svg"));
        panels.write_svg(&p, 900, 300 * 3 * result.mesh_names.len() as u32)?;
        written.push(p);
    }
    Ok(written)
}

/// The DSLR plot of mesh `j` (dslr_<mesh>.svg and the report): max and min of the stable
/// solutions per branch (down sweeps dashed), the unstable parts, the located bifurcations and
/// the time integration where no stable periodic motion exists.
pub(crate) fn dslr_plot(result: &SweepResult, j: usize, title: String) -> LinePlot {
    let mut plot = LinePlot::new(title, "driver speed (rpm)", "DSLR = F / W (-)");
    // Only stable solutions join a sweep's line; an unstable one (independent sweeps) is
    // drawn with the unstable curve parts.
    let stable_value = |p: &SpeedResult, f: &dyn Fn(&crate::sweep::MeshPoint) -> f64| {
        p.stable_values().map(|v| f(&v.meshes[j]))
    };
    for s in series_for(result, "max", |p| stable_value(p, &|m| m.dslr_max)) {
        plot = plot.series(s);
    }
    for s in series_for(result, "min", |p| stable_value(p, &|m| m.dslr_min)) {
        plot = plot.series(s);
    }
    for s in stability_series(result, j) {
        plot = plot.series(s);
    }
    plot
}

/// The peak-to-peak dynamic transmission error of mesh `j` per branch, in um (dte_<mesh>.svg
/// and the report).
pub(crate) fn dte_plot(result: &SweepResult, j: usize, title: String) -> LinePlot {
    let mut plot = LinePlot::new(title, "driver speed (rpm)", "DTE peak-to-peak (um)");
    for s in series_for(result, "DTE p-p", |p| {
        p.values().map(|v| v.meshes[j].dte_peak_to_peak_m)
    }) {
        plot = plot.series(s.scaled(1.0, UM_PER_M));
    }
    plot
}

/// Height (px) of the bearing-force panels for `panels` drawable bearings.
pub(crate) fn bearing_force_panels_height_px(panels: u32) -> u32 {
    60 + 260 * panels
}

/// The dynamic bearing forces, one panel per bearing with its own scale (on one axis the
/// lightly loaded bearings were flat lines under the legend of twelve curves), with the number
/// of panels; `None` when no bearing has a drawable point (bearing_forces.svg and the report).
pub(crate) fn bearing_force_panels(result: &SweepResult, title: String) -> Option<(Panels, u32)> {
    let force_of =
        |bi: usize| move |p: &SpeedResult| p.values().map(|v| v.bearings[bi].dynamic_force_n);
    let all_forces: Vec<f64> = (0..result.bearing_names.len())
        .flat_map(|bi| {
            result
                .branches
                .iter()
                .flat_map(|b| b.points.iter())
                .filter_map(force_of(bi))
                .collect::<Vec<_>>()
        })
        .collect();
    let (f_unit, f_name) = units::force(units::max_abs(&all_forces));
    let mut panels = Panels::new(title);
    let mut drawable = 0;
    for (bi, b) in result.bearing_names.iter().enumerate() {
        let mut plot = LinePlot::new(
            format!("bearing {b}"),
            "driver speed (rpm)",
            format!("dynamic force ({f_name})"),
        );
        let series: Vec<Series> = series_for(result, "", force_of(bi))
            .into_iter()
            .zip(&result.branches)
            .map(|(s, br)| {
                let mut s = s.scaled(1.0, f_unit);
                s.name = format!("{} sweep", br.direction.name());
                s
            })
            .collect();
        if series
            .iter()
            .any(|s| s.points.iter().any(|p| p.0.is_finite() && p.1.is_finite()))
        {
            drawable += 1;
            for s in series {
                plot = plot.series(s);
            }
            panels = panels.panel(plot);
        }
    }
    (drawable > 0).then_some((panels, drawable))
}

/// The per-mesh tables of a geared sweep: `dslr.csv` (.dsl) and `dte.csv` (.msh).
fn write_mesh_tables(
    dir: &Path,
    result: &SweepResult,
    written: &mut Vec<PathBuf>,
) -> Result<(), OutputError> {
    // DSLR (.dsl).
    let mut cols = Vec::new();
    for m in &result.mesh_names {
        for c in [
            "dslr_max",
            "dslr_min",
            "regime",
            "max_force_n",
            "min_force_n",
            "mean_force_n",
            "elastic_dslr_max",
            "elastic_dslr_min",
        ] {
            cols.push(format!("{m}_{c}"));
        }
    }
    let p = write_sweep_table_with(
        dir.join("dslr.csv"),
        result,
        &cols,
        |v| {
            v.meshes
                .iter()
                .flat_map(|m| {
                    vec![
                        Cell::from(m.dslr_max),
                        m.dslr_min.into(),
                        regime_name(m.regime).into(),
                        m.max_force_n.into(),
                        m.min_force_n.into(),
                        m.mean_force_n.into(),
                        m.elastic_dslr_max.into(),
                        m.elastic_dslr_min.into(),
                    ]
                })
                .collect()
        },
        |td| {
            // Without a stable periodic solution: the extreme force ratios the time
            // integration found there, nothing else.
            Some(
                (0..td.dslr_max.len())
                    .flat_map(|j| {
                        vec![
                            Cell::from(td.dslr_max[j]),
                            td.dslr_min[j].into(),
                            empty(),
                            empty(),
                            empty(),
                            empty(),
                            td.elastic_dslr_max[j].into(),
                            td.elastic_dslr_min[j].into(),
                        ]
                    })
                    .collect(),
            )
        },
    )?;
    written.push(p);

    // Dynamic transmission error (.msh), with each mesh's DTE harmonics.
    let mut cols = Vec::new();
    for (j, m) in result.mesh_names.iter().enumerate() {
        let harmonics = result
            .branches
            .iter()
            .flat_map(|b| b.points.iter())
            .find_map(|p| p.values().and_then(|v| v.meshes.get(j)))
            .map_or(0, |mp| mp.dte_harmonics_m.len());
        cols.push(format!("{m}_dte_peak_to_peak_m"));
        cols.push(format!("{m}_dte_rms_m"));
        for h in 1..=harmonics {
            cols.push(format!("{m}_dte_h{h}_m"));
        }
    }
    let p = write_sweep_table(dir.join("dte.csv"), result, &cols, |v| {
        v.meshes
            .iter()
            .flat_map(|m| {
                let mut r = vec![Cell::from(m.dte_peak_to_peak_m), m.dte_rms_m.into()];
                r.extend(m.dte_harmonics_m.iter().map(|&a| Cell::from(a)));
                r
            })
            .collect()
    })?;
    written.push(p);
    Ok(())
}

/// Light grey of the unstable parts of the solution curves.
const UNSTABLE_GREY: Rgb = Rgb(160, 160, 160);

/// The markers of a kind of located point, with its legend name and colour.
fn kind_style(kind: PointKind) -> (&'static str, Rgb) {
    match kind {
        PointKind::Fold => ("fold", Rgb(214, 39, 40)),
        PointKind::PeriodDoubling => ("period doubling", Rgb(148, 103, 189)),
        PointKind::NeimarkSacker => ("Neimark-Sacker", Rgb(44, 160, 44)),
        PointKind::Peak => ("DSLR peak", Rgb(127, 127, 127)),
        PointKind::Regular => ("", Rgb(0, 0, 0)),
    }
}

/// Unstable parts of the traced curves (grey, dashed), the located bifurcations (markers) and
/// the speeds without stable periodic motion (the time integration's DSLR, markers), for the
/// DSLR plot of mesh `j`.
fn stability_series(result: &SweepResult, j: usize) -> Vec<Series> {
    let mut out = Vec::new();
    let mut unstable: Vec<(f64, f64)> = Vec::new();
    for c in &result.curves {
        let mut last_unstable = false;
        for p in &c.points {
            if p.is_unstable() || (last_unstable && p.kind.is_bifurcation()) {
                unstable.push((p.speed_rpm, p.meshes[j].dslr_max));
                last_unstable = p.is_unstable();
            } else {
                if last_unstable {
                    // Close the unstable stretch on the boundary point.
                    unstable.push((p.speed_rpm, p.meshes[j].dslr_max));
                }
                unstable.push((f64::NAN, f64::NAN));
                last_unstable = false;
            }
        }
        unstable.push((f64::NAN, f64::NAN));
    }
    for b in &result.branches {
        for p in &b.points {
            if p.status() == PointStatus::Unstable {
                if let Some(v) = p.values() {
                    unstable.push((p.speed_rpm, v.meshes[j].dslr_max));
                    unstable.push((f64::NAN, f64::NAN));
                }
            }
        }
    }
    if unstable.iter().any(|p| p.0.is_finite()) {
        out.push(Series::dashed("unstable solutions", unstable).with_color(UNSTABLE_GREY));
    }
    for kind in [
        PointKind::Fold,
        PointKind::PeriodDoubling,
        PointKind::NeimarkSacker,
    ] {
        let pts: Vec<(f64, f64)> = result
            .bifurcations
            .iter()
            .filter(|b| b.kind == kind)
            .map(|b| (b.speed_rpm, b.dslr_max[j]))
            .collect();
        if !pts.is_empty() {
            let (name, color) = kind_style(kind);
            out.push(Series::scatter(name, pts).with_markers().with_color(color));
        }
    }
    for b in &result.branches {
        let pts: Vec<(f64, f64)> = b
            .points
            .iter()
            .filter_map(|p| p.time_domain().map(|td| (p.speed_rpm, td.dslr_max[j])))
            .collect();
        if !pts.is_empty() {
            out.push(
                Series::scatter(
                    format!(
                        "no stable periodic motion, time integration ({} sweep)",
                        b.direction.name()
                    ),
                    pts,
                )
                .with_markers()
                .with_color(Rgb(0, 0, 0)),
            );
        }
    }
    out
}

/// Every traced curve: stable parts solid (one colour per period), unstable parts grey dashed,
/// located points as markers.
fn curve_series(result: &SweepResult, j: usize) -> Vec<Series> {
    let mut out = Vec::new();
    let mut periods: Vec<usize> = result.curves.iter().map(|c| c.period).collect();
    periods.sort_unstable();
    periods.dedup();
    for (pi, &period) in periods.iter().enumerate() {
        let mut stable = Vec::new();
        for c in result.curves.iter().filter(|c| c.period == period) {
            for p in &c.points {
                if p.is_unstable() {
                    stable.push((f64::NAN, f64::NAN));
                } else {
                    stable.push((p.speed_rpm, p.meshes[j].dslr_max));
                }
            }
            stable.push((f64::NAN, f64::NAN));
        }
        out.push(Series::line(format!("stable, period {period}"), stable).with_color(palette(pi)));
    }
    out.extend(
        stability_series(result, j)
            .into_iter()
            .filter(|s| !s.name.starts_with("no stable")),
    );
    let peaks: Vec<(f64, f64)> = result
        .curves
        .iter()
        .flat_map(|c| c.points.iter())
        .filter(|p| p.kind == PointKind::Peak)
        .map(|p| (p.speed_rpm, p.meshes[j].dslr_max))
        .collect();
    if !peaks.is_empty() {
        let (name, color) = kind_style(PointKind::Peak);
        out.push(Series::scatter(name, peaks).with_color(color));
    }
    out
}

/// branches.csv (every traced point), bifurcations.csv and jumps.csv.
fn write_continuation(
    dir: &Path,
    result: &SweepResult,
    written: &mut Vec<PathBuf>,
) -> Result<(), OutputError> {
    let mut cols: Vec<String> = [
        "curve",
        "period",
        "point",
        "arclength",
        "speed_rpm",
        "stability",
        "floquet_multiplier_max",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for m in &result.mesh_names {
        for c in ["dslr_max", "dslr_min", "regime"] {
            cols.push(format!("{m}_{c}"));
        }
    }
    let mut t = Table::new(cols)?;
    for c in &result.curves {
        for p in &c.points {
            let (stability, modulus) = match &p.floquet {
                Some(f) => (
                    Cell::from(if p.kind.is_bifurcation() {
                        "critical"
                    } else if f.stable {
                        "stable"
                    } else {
                        "unstable"
                    }),
                    Cell::from(f.max_modulus),
                ),
                None => (empty(), empty()),
            };
            let mut row = vec![
                Cell::from(c.id),
                c.period.into(),
                p.kind.name().into(),
                p.arclength.into(),
                p.speed_rpm.into(),
                stability,
                modulus,
            ];
            for m in &p.meshes {
                row.push(m.dslr_max.into());
                row.push(m.dslr_min.into());
                row.push(regime_name(m.regime).into());
            }
            t.push_row(row)?;
        }
    }
    let path = dir.join("branches.csv");
    t.write_csv(&path)?;
    written.push(path);

    let mut cols: Vec<String> = [
        "curve",
        "period",
        "type",
        "speed_rpm",
        "arclength",
        "multiplier_re",
        "multiplier_im",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for m in &result.mesh_names {
        cols.push(format!("{m}_dslr_max"));
    }
    let mut t = Table::new(cols)?;
    for b in &result.bifurcations {
        let (re, im) = b
            .multiplier
            .map(|(re, im)| (Cell::from(re), Cell::from(im)))
            .unwrap_or_else(|| (empty(), empty()));
        let mut row = vec![
            Cell::from(b.curve),
            b.period.into(),
            b.kind.name().into(),
            b.speed_rpm.into(),
            b.arclength.into(),
            re,
            im,
        ];
        row.extend(b.dslr_max.iter().map(|&d| Cell::from(d)));
        t.push_row(row)?;
    }
    let path = dir.join("bifurcations.csv");
    t.write_csv(&path)?;
    written.push(path);

    let mut t = Table::new(
        [
            "direction",
            "from_speed_rpm",
            "to_speed_rpm",
            "from_curve",
            "to_curve",
            "cause",
        ]
        .iter()
        .map(|s| s.to_string()),
    )?;
    for j in &result.jumps {
        t.push_row(vec![
            Cell::from(j.direction.name()),
            j.jump.from_speed_rpm.into(),
            j.jump.to_speed_rpm.into(),
            j.jump.from_curve.map(Cell::from).unwrap_or_else(empty),
            j.jump.to_curve.map(Cell::from).unwrap_or_else(empty),
            j.jump.cause.as_str().into(),
        ])?;
    }
    let path = dir.join("jumps.csv");
    t.write_csv(&path)?;
    written.push(path);
    Ok(())
}

/// confirmation.csv: the time-domain check of the points that are not stable period-1
/// solutions (`gearsim sweep --confirm`). The DSLR columns are `sweep_dslr_max` and
/// `time_domain_dslr_max` for a single mesh, `<mesh>_sweep_dslr_max` and
/// `<mesh>_time_domain_dslr_max` per mesh (names in `mesh_names`, case order) for several.
pub fn write_confirmation(
    dir: &Path,
    mesh_names: &[String],
    confirmations: &[crate::sweep::confirm::Confirmation],
) -> Result<PathBuf, OutputError> {
    let per_mesh = |column: &str| mesh_columns(mesh_names, column);
    let mut cols: Vec<String> = ["speed_rpm", "direction", "status", "period"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    cols.extend(per_mesh("sweep_dslr_max"));
    cols.push("time_domain_periodicity".to_string());
    cols.extend(per_mesh("time_domain_dslr_max"));
    cols.push("agree".to_string());
    let mut t = Table::new(cols)?;
    for c in confirmations {
        let mut row = vec![
            Cell::from(c.speed_rpm),
            c.direction.name().into(),
            c.status.name().into(),
            c.period.map(Cell::from).unwrap_or_else(empty),
        ];
        row.extend(c.sweep_dslr_max.iter().map(|&d| {
            if d.is_finite() {
                Cell::from(d)
            } else {
                empty()
            }
        }));
        row.push(c.periodicity.as_str().into());
        row.extend(c.dslr_max.iter().map(|&d| Cell::from(d)));
        row.push((if c.agree { "yes" } else { "no" }).into());
        t.push_row(row)?;
    }
    let path = dir.join("confirmation.csv");
    t.write_csv(&path)?;
    Ok(path)
}
