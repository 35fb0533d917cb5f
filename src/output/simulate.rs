//! Writers for the time-domain analyses (`gearsim simulate`, `crate::sim::analysis`): CSV with
//! SI units in the column names and SVG plots a vibration engineer looks at first.
//!
//! Steady state at one speed (`sim_<speed>rpm_*`): time history (p, F, DTE), phase plane
//! (p against dp/dt with the Poincaré points on it), Poincaré map (F at t_k against F at
//! t_(k+1)), spectrum of F against the mesh order (f / f_mesh, each mesh's own mesh
//! frequency). Mesh-frequency and mesh-order columns are `mesh_frequency_hz` and `mesh_order`
//! for a single mesh, `<mesh>_mesh_frequency_hz` and `<mesh>_mesh_order` per mesh for several.
//! Stepped sweep: `sim_dslr.csv` (one row per speed and direction, with the periodicity),
//! `sim_bifurcation.csv` (one row per Poincaré sample), `sim_dslr_<mesh>.svg` (the overlay with
//! the harmonic-balance sweep when one is given; points that are not period-1 drawn apart) and
//! `sim_bifurcation_<mesh>.svg` (Poincaré samples of F / W against speed). A speed at which the
//! integration failed is written with status `failed` and empty value cells.

use std::path::{Path, PathBuf};

use super::plot::units::{self, MS_PER_S, UM_PER_M};
use super::{Cell, LinePlot, OutputError, Panels, Rgb, Scale, Series, Table};
use crate::sim::analysis::{Periodicity, RampResponse, SimSweep, SteadyResponse};
use crate::sweep::mesh_columns;
use crate::sweep::{Direction, SweepResult};

const RED: Rgb = Rgb(214, 39, 40);
const BLUE: Rgb = Rgb(31, 119, 180);
const ORANGE: Rgb = Rgb(255, 127, 14);
const GREY: Rgb = Rgb(90, 90, 90);

/// Relative floor of the force spectrum plot: components below this fraction of the largest
/// are not drawn. The integrator's relative tolerance (1e-7 by default) and the leakage of the
/// finite record put numerical noise at 1e-8 .. 1e-7 of the largest component (Kubo's case at
/// 11 600 rpm: 2e-4 N between harmonics of 2 kN); a tenfold margin above it keeps the plot to
/// what the model computes. The CSV holds every component.
pub const SPECTRUM_FLOOR: f64 = 1e-6;

fn save(t: Table, path: PathBuf, written: &mut Vec<PathBuf>) -> Result<(), OutputError> {
    t.write_csv(&path)?;
    written.push(path);
    Ok(())
}

/// Write the steady state at one speed into `dir`; returns the files written.
pub fn write_steady(
    dir: &Path,
    title: &str,
    mesh_names: &[String],
    r: &SteadyResponse,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();
    let stem = format!("sim_{:.0}rpm", r.speed_rpm);
    let m = mesh_names.len();

    // Time history.
    let mut cols = vec!["time_s".to_string()];
    for n in mesh_names {
        for c in [
            "relative_displacement_m",
            "relative_velocity_m_per_s",
            "mesh_force_n",
            "dte_m",
        ] {
            cols.push(format!("{n}_{c}"));
        }
    }
    cols.extend(r.probes.iter().map(|p| p.column.clone()));
    let mut t = Table::new(cols)?;
    for (k, &time) in r.time_s.iter().enumerate() {
        let mut row = vec![Cell::from(time)];
        for h in &r.meshes {
            row.push(h.relative_displacement_m[k].into());
            row.push(h.relative_velocity_m_per_s[k].into());
            row.push(h.mesh_force_n[k].into());
            row.push(h.dte_m[k].into());
        }
        row.extend(r.probes.iter().map(|p| Cell::from(p.displacement[k])));
        t.push_row(row)?;
    }
    save(
        t,
        dir.join(format!("{stem}_time_history.csv")),
        &mut written,
    )?;

    // Poincaré section.
    let mut cols = vec!["period".to_string(), "time_s".to_string()];
    for n in mesh_names {
        for c in [
            "relative_displacement_m",
            "relative_velocity_m_per_s",
            "mesh_force_n",
        ] {
            cols.push(format!("{n}_{c}"));
        }
    }
    let mut t = Table::new(cols)?;
    let k_count = r.summary.periods_kept;
    for k in 0..k_count {
        let mut row = vec![
            Cell::from(k + r.summary.transient_periods),
            Cell::from((k + r.summary.transient_periods) as f64 * r.period_s),
        ];
        for j in 0..m {
            row.push(r.meshes[j].poincare_displacement_m[k].into());
            row.push(r.meshes[j].poincare_velocity_m_per_s[k].into());
            row.push(r.summary.meshes[j].poincare_force_n[k].into());
        }
        t.push_row(row)?;
    }
    save(t, dir.join(format!("{stem}_poincare.csv")), &mut written)?;

    // Spectrum (one frequency grid for every mesh: the samples are common).
    let mut cols = vec!["frequency_hz".to_string()];
    cols.extend(mesh_columns(mesh_names, "mesh_order"));
    for n in mesh_names {
        cols.push(format!("{n}_mesh_force_amplitude_n"));
    }
    let mut t = Table::new(cols)?;
    if let Some(h0) = r.meshes.first() {
        for (i, &f) in h0.spectrum_frequency_hz.iter().enumerate() {
            let mut row = vec![Cell::from(f)];
            row.extend(r.mesh_frequency_hz.iter().map(|&fm| Cell::from(f / fm)));
            for h in &r.meshes {
                row.push(h.spectrum_amplitude_n[i].into());
            }
            t.push_row(row)?;
        }
    }
    save(t, dir.join(format!("{stem}_spectrum.csv")), &mut written)?;

    // Summary.
    let mut cols = vec!["speed_rpm".to_string()];
    cols.extend(mesh_columns(mesh_names, "mesh_frequency_hz"));
    cols.extend([
        "periodicity".to_string(),
        "settled".to_string(),
        "transient_periods".to_string(),
        "periods_kept".to_string(),
        "accepted_steps".to_string(),
    ]);
    for n in mesh_names {
        for c in [
            "dslr_max",
            "dslr_min",
            "elastic_dslr_max",
            "elastic_dslr_min",
            "mean_force_n",
            "dte_peak_to_peak_m",
            "dte_rms_m",
        ] {
            cols.push(format!("{n}_{c}"));
        }
    }
    let mut t = Table::new(cols)?;
    let s = &r.summary;
    let mut row = vec![Cell::from(r.speed_rpm)];
    row.extend(r.mesh_frequency_hz.iter().map(|&f| Cell::from(f)));
    row.extend([
        s.periodicity.name().into(),
        if s.settled { "yes" } else { "no" }.into(),
        s.transient_periods.into(),
        k_count.into(),
        r.stats.accepted_steps.into(),
    ]);
    for x in &s.meshes {
        row.extend([
            Cell::from(x.dslr_max),
            x.dslr_min.into(),
            x.elastic_dslr_max.into(),
            x.elastic_dslr_min.into(),
            x.mean_force_n.into(),
            x.dte_peak_to_peak_m.into(),
            x.dte_rms_m.into(),
        ]);
    }
    t.push_row(row)?;
    save(t, dir.join(format!("{stem}_summary.csv")), &mut written)?;

    // Plots, per mesh.
    // "period_1" reads "period-1" in a title.
    let class = s.periodicity.name().replace('_', "-");
    for (j, n) in mesh_names.iter().enumerate() {
        let h = &r.meshes[j];
        let pts = |v: &[f64]| -> Vec<(f64, f64)> {
            r.time_s.iter().copied().zip(v.iter().copied()).collect()
        };
        let (f_unit, f_name) = units::force(units::max_abs(&h.mesh_force_n));
        let panels = Panels::new(format!(
            "{title}: {:.0} rpm, mesh {n}, {class}, last {k_count} periods",
            r.speed_rpm
        ))
        .panel(
            LinePlot::new("mesh force", "time (ms)", format!("F ({f_name})"))
                .series(Series::line("", pts(&h.mesh_force_n)).scaled(MS_PER_S, f_unit)),
        )
        .panel(
            LinePlot::new(
                "relative displacement along the line of action",
                "time (ms)",
                "p (um)",
            )
            .series(Series::line("", pts(&h.relative_displacement_m)).scaled(MS_PER_S, UM_PER_M)),
        )
        .panel(
            LinePlot::new("dynamic transmission error", "time (ms)", "DTE (um)")
                .series(Series::line("", pts(&h.dte_m)).scaled(MS_PER_S, UM_PER_M)),
        );
        let p = dir.join(format!("{stem}_time_history_{n}.svg"));
        panels.write_svg(&p, 1000, 900)?;
        written.push(p);

        let orbit: Vec<(f64, f64)> = h
            .relative_displacement_m
            .iter()
            .copied()
            .zip(h.relative_velocity_m_per_s.iter().copied())
            .collect();
        let poincare: Vec<(f64, f64)> = h
            .poincare_displacement_m
            .iter()
            .copied()
            .zip(h.poincare_velocity_m_per_s.iter().copied())
            .collect();
        let plot = LinePlot::new(
            format!("Phase plane, mesh {n}, {:.0} rpm ({class})", r.speed_rpm),
            "relative displacement p (um)",
            "dp/dt (m/s)",
        )
        .series(
            Series::line("orbit", orbit)
                .with_color(BLUE)
                .scaled(UM_PER_M, 1.0),
        )
        .series(
            Series::scatter("Poincare points (t = k T)", poincare)
                .with_markers()
                .with_color(RED)
                .scaled(UM_PER_M, 1.0),
        );
        let p = dir.join(format!("{stem}_phase_plane_{n}.svg"));
        plot.write_svg(&p, 800, 700)?;
        written.push(p);

        let pf = &s.meshes[j].poincare_force_n;
        let map: Vec<(f64, f64)> = pf.windows(2).map(|w| (w[0], w[1])).collect();
        let diag = {
            let (lo, hi) = pf
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let pad = ((hi - lo) * 0.1).max(1e-6 * hi.abs().max(1.0));
            vec![(lo - pad, lo - pad), (hi + pad, hi + pad)]
        };
        let (f_unit, f_name) = units::force(units::max_abs(pf));
        let plot = LinePlot::new(
            format!(
                "Poincare map of the mesh force, mesh {n}, {:.0} rpm ({class})",
                r.speed_rpm
            ),
            format!("F(t_k) ({f_name})"),
            format!("F(t_k+1) ({f_name})"),
        )
        .series(
            Series::dashed("F(t_k+1) = F(t_k)", diag)
                .with_color(GREY)
                .scaled(f_unit, f_unit),
        )
        .series(
            Series::scatter("samples", map)
                .with_markers()
                .with_color(RED)
                .scaled(f_unit, f_unit),
        );
        let p = dir.join(format!("{stem}_poincare_{n}.svg"));
        plot.write_svg(&p, 800, 700)?;
        written.push(p);

        // A line spectrum: one stem per component from the axis floor, SPECTRUM_FLOOR of the
        // largest component; those below it are numerical noise (see its doc) and not drawn.
        let largest = units::max_abs(&h.spectrum_amplitude_n);
        let floor = largest * SPECTRUM_FLOOR;
        let mut stems: Vec<(f64, f64)> = Vec::new();
        for (&f, &a) in h
            .spectrum_frequency_hz
            .iter()
            .zip(&h.spectrum_amplitude_n)
            .skip(1)
        {
            if a >= floor && a.is_finite() {
                let order = f / r.mesh_frequency_hz[j];
                stems.extend([(order, floor), (order, a), (f64::NAN, f64::NAN)]);
            }
        }
        let mut plot = LinePlot::new(
            format!(
                "Spectrum of the mesh force, mesh {n}, {:.0} rpm (mean removed; components \
                 below {SPECTRUM_FLOOR:.0e} of the largest not drawn)",
                r.speed_rpm
            ),
            "mesh order f / f_mesh (-)",
            "amplitude (N)",
        )
        .y_scale(Scale::Log10)
        .series(Series::line("", stems).with_color(BLUE));
        if largest > 0.0 && largest.is_finite() {
            plot = plot.y_range(floor, 2.0 * largest);
        }
        let p = dir.join(format!("{stem}_spectrum_{n}.svg"));
        plot.write_svg(&p, 1000, 600)?;
        written.push(p);
    }
    Ok(written)
}

fn empty(n: usize) -> impl Iterator<Item = Cell> {
    (0..n).map(|_| Cell::Text(String::new()))
}

/// Write a stepped sweep into `dir`, with the overlay of the harmonic-balance sweep `hb` (same
/// model; any speeds) when given; returns the files written.
pub fn write_stepped_sweep(
    dir: &Path,
    td: &SimSweep,
    hb: Option<&SweepResult>,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();
    let per_mesh = [
        "dslr_max",
        "dslr_min",
        "max_force_n",
        "min_force_n",
        "mean_force_n",
        "dte_peak_to_peak_m",
        "dte_rms_m",
    ];
    let mut cols = vec!["speed_rpm".to_string()];
    cols.extend(mesh_columns(&td.mesh_names, "mesh_frequency_hz"));
    cols.extend(
        [
            "direction",
            "status",
            "periodicity",
            "period_order",
            "settled",
            "transient_periods",
            "periods",
            "accepted_steps",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    for n in &td.mesh_names {
        for c in per_mesh {
            cols.push(format!("{n}_{c}"));
        }
    }
    let mut t = Table::new(cols)?;
    let mut bif_cols = vec![
        "speed_rpm".to_string(),
        "direction".to_string(),
        "sample".to_string(),
    ];
    for n in &td.mesh_names {
        bif_cols.push(format!("{n}_poincare_force_n"));
        bif_cols.push(format!("{n}_poincare_dslr"));
    }
    let mut bif = Table::new(bif_cols)?;
    for b in &td.branches {
        for p in &b.points {
            let mut row = vec![Cell::from(p.speed_rpm)];
            row.extend(p.mesh_frequency_hz.iter().map(|&f| Cell::from(f)));
            row.push(b.direction.name().into());
            match &p.summary {
                Some(s) => {
                    row.extend([
                        Cell::from("ok"),
                        s.periodicity.name().into(),
                        s.periodicity.order().into(),
                        if s.settled { "yes" } else { "no" }.into(),
                        s.transient_periods.into(),
                        p.periods.into(),
                        p.accepted_steps.into(),
                    ]);
                    for m in &s.meshes {
                        row.extend([
                            Cell::from(m.dslr_max),
                            m.dslr_min.into(),
                            m.max_force_n.into(),
                            m.min_force_n.into(),
                            m.mean_force_n.into(),
                            m.dte_peak_to_peak_m.into(),
                            m.dte_rms_m.into(),
                        ]);
                    }
                    // Every mesh has one Poincaré sample per kept period.
                    let k = s.periods_kept;
                    for i in 0..k {
                        let mut r =
                            vec![Cell::from(p.speed_rpm), b.direction.name().into(), i.into()];
                        for (j, m) in s.meshes.iter().enumerate() {
                            r.push(m.poincare_force_n[i].into());
                            r.push((m.poincare_force_n[i] / td.static_load_n[j]).into());
                        }
                        bif.push_row(r)?;
                    }
                }
                None => {
                    row.push("failed".into());
                    row.extend(empty(6 + per_mesh.len() * td.mesh_names.len()));
                }
            }
            t.push_row(row)?;
        }
    }
    save(t, dir.join("sim_dslr.csv"), &mut written)?;
    save(bif, dir.join("sim_bifurcation.csv"), &mut written)?;

    for (j, n) in td.mesh_names.iter().enumerate() {
        // DSLR overlay.
        let mut plot = LinePlot::new(
            format!("DSLR, mesh {n}: harmonic balance (lines), time integration (dots)"),
            "driver speed (rpm)",
            "DSLR = F / W (-)",
        );
        if let Some(hb) = hb {
            for b in &hb.branches {
                let kind = |pts, label: String| match b.direction {
                    Direction::Down => Series::dashed(label, pts),
                    _ => Series::line(label, pts),
                };
                for (what, f) in [("max", true), ("min", false)] {
                    let pts: Vec<(f64, f64)> = b
                        .points
                        .iter()
                        .map(|p| {
                            let v = p.values().map(|v| {
                                if f {
                                    v.meshes[j].dslr_max
                                } else {
                                    v.meshes[j].dslr_min
                                }
                            });
                            (p.speed_rpm, v.unwrap_or(f64::NAN))
                        })
                        .collect();
                    // One legend row for the max and min curves of the same style.
                    let label = if what == "max" {
                        format!("HB max and min ({} sweep)", b.direction.name())
                    } else {
                        String::new()
                    };
                    plot = plot.series(kind(pts, label).with_color(GREY));
                }
            }
        }
        for b in &td.branches {
            let color = if b.direction == Direction::Down {
                ORANGE
            } else {
                BLUE
            };
            for (what, f) in [("max", true), ("min", false)] {
                let (p1, other): (Vec<_>, Vec<_>) = b
                    .points
                    .iter()
                    .filter_map(|p| p.summary.as_ref().map(|s| (p.speed_rpm, s)))
                    .partition(|(_, s)| s.periodicity == Periodicity::Period1);
                let val = |s: &crate::sim::analysis::PointSummary| {
                    if f {
                        s.meshes[j].dslr_max
                    } else {
                        s.meshes[j].dslr_min
                    }
                };
                let p1: Vec<(f64, f64)> = p1.iter().map(|(x, s)| (*x, val(s))).collect();
                let other: Vec<(f64, f64)> = other.iter().map(|(x, s)| (*x, val(s))).collect();
                let label = |periodic: &str| {
                    if what == "max" {
                        format!(
                            "simulation max and min ({}, {periodic})",
                            b.direction.name()
                        )
                    } else {
                        String::new()
                    }
                };
                if !p1.is_empty() {
                    plot = plot.series(
                        Series::scatter(label("period-1"), p1)
                            .with_markers()
                            .with_color(color),
                    );
                }
                if !other.is_empty() {
                    plot = plot.series(
                        Series::scatter(label("NOT period-1"), other)
                            .with_markers()
                            .with_color(RED),
                    );
                }
            }
        }
        let p = dir.join(format!("sim_dslr_{n}.svg"));
        plot.write_svg(&p, 1000, 650)?;
        written.push(p);

        // Bifurcation diagram.
        let mut plot = LinePlot::new(
            format!("Bifurcation diagram, mesh {n}: Poincare samples F(kT) / W"),
            "driver speed (rpm)",
            "F(t_k) / W (-)",
        );
        for b in &td.branches {
            let color = if b.direction == Direction::Down {
                ORANGE
            } else {
                BLUE
            };
            let pts: Vec<(f64, f64)> = b
                .points
                .iter()
                .filter_map(|p| p.summary.as_ref().map(|s| (p.speed_rpm, s)))
                .flat_map(|(x, s)| {
                    s.meshes[j]
                        .poincare_force_n
                        .iter()
                        .map(move |&f| (x, f / td.static_load_n[j]))
                })
                .collect();
            plot = plot.series(
                Series::scatter(format!("{} sweep", b.direction.name()), pts).with_color(color),
            );
        }
        let p = dir.join(format!("sim_bifurcation_{n}.svg"));
        plot.write_svg(&p, 1000, 650)?;
        written.push(p);
    }
    Ok(written)
}

/// Title of the ramp plot of mesh `mesh`: "Run-up, mesh m: mesh force against speed (case
/// title)"; a run whose speed falls is a run-down, an empty case title is left out.
pub fn ramp_title(mesh: &str, case_title: &str, r: &RampResponse) -> String {
    let run = if r.period_speed_rpm.last() >= r.period_speed_rpm.first() {
        "Run-up"
    } else {
        "Run-down"
    };
    let case_title = case_title.trim();
    if case_title.is_empty() {
        format!("{run}, mesh {mesh}: mesh force against speed")
    } else {
        format!("{run}, mesh {mesh}: mesh force against speed ({case_title})")
    }
}

/// Write a run-up / run-down into `dir` (`sim_ramp_*`); returns the files written.
pub fn write_ramp(dir: &Path, title: &str, r: &RampResponse) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();
    let mut cols = vec!["time_s".to_string(), "speed_rpm".to_string()];
    for n in &r.mesh_names {
        cols.push(format!("{n}_mesh_force_n"));
    }
    let mut t = Table::new(cols)?;
    for (k, &time) in r.time_s.iter().enumerate() {
        let mut row = vec![Cell::from(time), r.speed_rpm[k].into()];
        for f in &r.mesh_force_n {
            row.push(f[k].into());
        }
        t.push_row(row)?;
    }
    save(t, dir.join("sim_ramp_time_history.csv"), &mut written)?;
    let mut cols = vec!["period_start_s".to_string(), "speed_rpm".to_string()];
    for n in &r.mesh_names {
        cols.push(format!("{n}_dslr_max"));
        cols.push(format!("{n}_dslr_min"));
    }
    let mut t = Table::new(cols)?;
    for (k, &time) in r.period_start_s.iter().enumerate() {
        let mut row = vec![Cell::from(time), r.period_speed_rpm[k].into()];
        for j in 0..r.mesh_names.len() {
            row.push(r.period_dslr_max[j][k].into());
            row.push(r.period_dslr_min[j][k].into());
        }
        t.push_row(row)?;
    }
    save(t, dir.join("sim_ramp_dslr.csv"), &mut written)?;
    for (j, n) in r.mesh_names.iter().enumerate() {
        let w = r.static_load_n[j];
        let pts: Vec<(f64, f64)> = r
            .speed_rpm
            .iter()
            .zip(&r.mesh_force_n[j])
            .map(|(&s, &f)| (s, f / w))
            .collect();
        let env_max: Vec<(f64, f64)> = r
            .period_speed_rpm
            .iter()
            .copied()
            .zip(r.period_dslr_max[j].iter().copied())
            .collect();
        let env_min: Vec<(f64, f64)> = r
            .period_speed_rpm
            .iter()
            .copied()
            .zip(r.period_dslr_min[j].iter().copied())
            .collect();
        let plot = LinePlot::new(ramp_title(n, title, r), "driver speed (rpm)", "F / W (-)")
            .series(Series::line("F(t) / W", pts).with_color(BLUE))
            .series(Series::line("max per period", env_max).with_color(RED))
            .series(Series::line("min per period", env_min).with_color(ORANGE));
        let p = dir.join(format!("sim_ramp_{n}.svg"));
        plot.write_svg(&p, 1100, 650)?;
        written.push(p);
    }
    Ok(written)
}
