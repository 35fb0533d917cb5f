//! Writers of a tip-relief optimisation (`gearsim optimize`, docs/optimize.md): the dynamic
//! and static optima (`optimum.csv`, `optimum_loads.csv`), every evaluation
//! (`history.csv`), the sensitivity around the dynamic optimum (`sensitivity.csv`), the
//! trade-off scans (`tradeoff.csv`, `tradeoff_<variable>.svg`: the dynamic objective and the
//! static STE over each variable, the two optima marked) and `summary.md`.

use std::path::{Path, PathBuf};

use super::plot::units::UM_PER_M;
use super::{Cell, LinePlot, OutputError, Panels, Series, Table};
use crate::optimize::{OptimizeResult, Optimum};

fn num_or_empty(v: f64) -> Cell {
    if v.is_finite() {
        Cell::Num(v)
    } else {
        Cell::Text(String::new())
    }
}

/// Four decimals, "-" where there is no value (a one-sided slope on a bound).
fn md_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "-".into()
    }
}

/// `max_dslr_load_2295_n`: a per-load column of the history.
fn load_column(quantity: &str, load_n: f64) -> String {
    format!("{quantity}_load_{load_n}_n")
}

fn optimum_rows(r: &OptimizeResult) -> [(&'static str, &Optimum); 2] {
    [("dynamic", &r.dynamic), ("static", &r.static_optimum)]
}

/// Write every file into `dir`; the paths written.
pub fn write_optimize(dir: &Path, r: &OptimizeResult) -> Result<Vec<PathBuf>, OutputError> {
    let mut files = Vec::new();
    let dyn_col = r.objective.column();
    let static_col = format!("static_objective_{}_m", r.static_objective.name());

    // The two optima (with a categorical choice: the two of every value, its column first
    // and `best` last).
    let mut columns = vec!["optimum".to_string()];
    if let Some(c) = &r.choice {
        columns.push(c.name.clone());
    }
    columns.extend(r.variables.iter().map(|v| v.name.clone()));
    columns.extend([
        dyn_col.to_string(),
        static_col.clone(),
        "ste_peak_to_peak_m".into(),
        "ste_h1_m".into(),
        "evaluations".into(),
        "termination".into(),
    ]);
    if r.choice.is_some() {
        columns.push("best".into());
    }
    let rows: Vec<(&str, Option<&str>, &Optimum)> = match &r.choice {
        None => optimum_rows(r)
            .into_iter()
            .map(|(name, o)| (name, None, o))
            .collect(),
        Some(c) => c
            .outcomes
            .iter()
            .flat_map(|o| {
                [
                    ("dynamic", Some(o.value.as_str()), &o.dynamic),
                    ("static", Some(o.value.as_str()), &o.static_optimum),
                ]
            })
            .collect(),
    };
    let mut t = Table::new(columns)?;
    for (name, value, o) in rows {
        let mut row: Vec<Cell> = vec![name.into()];
        if let Some(v) = value {
            row.push(v.into());
        }
        row.extend(o.x.iter().map(|&x| Cell::Num(x)));
        row.extend([
            num_or_empty(o.objective),
            num_or_empty(o.static_ste.objective_m),
            num_or_empty(o.static_ste.ste_peak_to_peak_m),
            num_or_empty(o.static_ste.ste_h1_m),
            o.evaluations.into(),
            o.termination.clone().into(),
        ]);
        if let (Some(v), Some(c)) = (value, &r.choice) {
            row.push(
                if name == "dynamic" && v == c.best {
                    "yes"
                } else {
                    "no"
                }
                .into(),
            );
        }
        t.push_row(row)?;
    }
    let p = dir.join("optimum.csv");
    t.write_csv(&p)?;
    files.push(p);

    // Per load at both optima.
    let mut t = Table::new([
        "optimum",
        "load_n",
        "max_dslr",
        "max_dslr_speed_rpm",
        "dte_rms_m",
        dyn_col,
        "not_converged_points",
    ])?;
    for (name, o) in optimum_rows(r) {
        for l in &o.loads {
            t.push_row([
                Cell::from(name),
                l.load_n.into(),
                num_or_empty(l.max_dslr),
                num_or_empty(l.max_dslr_speed_rpm),
                num_or_empty(l.dte_rms_m),
                num_or_empty(l.objective),
                l.not_converged_points.into(),
            ])?;
        }
    }
    let p = dir.join("optimum_loads.csv");
    t.write_csv(&p)?;
    files.push(p);

    // Every evaluation.
    let mut columns = vec!["evaluation".to_string(), "phase".to_string()];
    columns.extend(r.variables.iter().map(|v| v.name.clone()));
    columns.extend([
        dyn_col.to_string(),
        static_col.clone(),
        "ste_peak_to_peak_m".into(),
        "ste_h1_m".into(),
    ]);
    for &w in &r.loads_n {
        columns.push(load_column("max_dslr", w));
        columns.push(load_column("max_dslr_speed_rpm", w));
        columns.push(load_column("dte_rms_m", w));
    }
    let mut t = Table::new(columns)?;
    for (i, e) in r.history.iter().enumerate() {
        let mut row: Vec<Cell> = vec![i.into(), e.phase.name().into()];
        row.extend(e.x.iter().map(|&x| Cell::Num(x)));
        row.extend([
            num_or_empty(e.objective),
            num_or_empty(e.static_ste.objective_m),
            num_or_empty(e.static_ste.ste_peak_to_peak_m),
            num_or_empty(e.static_ste.ste_h1_m),
        ]);
        for k in 0..r.loads_n.len() {
            match e.loads.as_ref().and_then(|l| l.get(k)) {
                Some(l) => row.extend([
                    num_or_empty(l.max_dslr),
                    num_or_empty(l.max_dslr_speed_rpm),
                    num_or_empty(l.dte_rms_m),
                ]),
                None => row.extend([Cell::Text(String::new()), "".into(), "".into()]),
            }
        }
        t.push_row(row)?;
    }
    let p = dir.join("history.csv");
    t.write_csv(&p)?;
    files.push(p);

    // Sensitivity.
    let mut t = Table::new([
        "variable".to_string(),
        "value_minus".into(),
        "value_plus".into(),
        format!("{dyn_col}_minus"),
        format!("{dyn_col}_at_optimum"),
        format!("{dyn_col}_plus"),
        format!("d_{dyn_col}_per_variable_unit"),
        format!("slope_below_{dyn_col}_per_variable_unit"),
        format!("slope_above_{dyn_col}_per_variable_unit"),
        format!("{static_col}_minus"),
        format!("{static_col}_plus"),
        format!("d_{static_col}_per_variable_unit"),
    ])?;
    for s in &r.sensitivity {
        t.push_row([
            Cell::from(s.variable.as_str()),
            s.x_minus.into(),
            s.x_plus.into(),
            num_or_empty(s.objective_minus),
            num_or_empty(r.dynamic.objective),
            num_or_empty(s.objective_plus),
            num_or_empty(s.derivative),
            num_or_empty(s.slope_below),
            num_or_empty(s.slope_above),
            num_or_empty(s.static_minus_m),
            num_or_empty(s.static_plus_m),
            num_or_empty(s.static_derivative),
        ])?;
    }
    let p = dir.join("sensitivity.csv");
    t.write_csv(&p)?;
    files.push(p);

    // Trade-off scans: long format, and one plot per variable.
    let mut t = Table::new([
        "variable".to_string(),
        "value".into(),
        dyn_col.to_string(),
        static_col.clone(),
        "ste_peak_to_peak_m".into(),
    ])?;
    for (i, s) in r.scans.iter().enumerate() {
        for k in 0..s.x.len() {
            t.push_row([
                Cell::from(s.variable.as_str()),
                s.x[k].into(),
                num_or_empty(s.objective[k]),
                num_or_empty(s.static_objective_m[k]),
                num_or_empty(s.ste_peak_to_peak_m[k]),
            ])?;
        }
        let pts = |y: &[f64], f: f64| -> Vec<(f64, f64)> {
            s.x.iter().zip(y).map(|(&x, &v)| (x, v * f)).collect()
        };
        let (x_dyn, x_stat) = (r.dynamic.x[i], r.static_optimum.x[i]);
        let objective_label = match r.objective {
            crate::optimize::Objective::DteRms => "DTE rms (um)".to_string(),
            other => format!("{} (-)", other.name()),
        };
        let marks = |p: LinePlot| {
            p.ref_line(x_dyn, "dynamic optimum")
                .ref_line(x_stat, "static optimum")
        };
        let panels = Panels::new(format!("{}: trade-off over {}", r.title, s.variable))
            .panel(marks(
                LinePlot::new(
                    format!(
                        "dynamic objective ({} of {} loads)",
                        match r.combine {
                            crate::optimize::Combine::Worst => "worst",
                            crate::optimize::Combine::Mean => "weighted mean",
                        },
                        r.loads_n.len()
                    ),
                    s.variable.clone(),
                    objective_label,
                )
                .series(Series::line(r.objective.name(), pts(&s.objective, 1.0)).with_markers()),
            ))
            .panel(marks(
                LinePlot::new(
                    format!("static STE at the design load {} N", r.design_load_n),
                    s.variable.clone(),
                    "STE (um)",
                )
                .series(
                    Series::line("peak-to-peak", pts(&s.ste_peak_to_peak_m, UM_PER_M))
                        .with_markers(),
                )
                .series(
                    Series::dashed(
                        format!("static objective ({})", r.static_objective.name()),
                        pts(&s.static_objective_m, UM_PER_M),
                    )
                    .with_markers(),
                ),
            ));
        let p = dir.join(format!("tradeoff_{}.svg", s.variable));
        panels.write_svg(&p, 900, 800)?;
        files.push(p);
    }
    let p = dir.join("tradeoff.csv");
    t.write_csv(&p)?;
    files.push(p);

    // summary.md: the optima side by side.
    let mut md = format!("# {}\n\n", r.title);
    md.push_str(&format!(
        "Objective: {} ({} over the loads {:?} N), method {}; static objective {} at {} N (mesh {}).\n\n",
        r.objective.name(),
        match r.combine {
            crate::optimize::Combine::Worst => "worst case",
            crate::optimize::Combine::Mean => "weighted mean",
        },
        r.loads_n,
        r.method,
        r.static_objective.name(),
        r.design_load_n,
        r.mesh_name
    ));
    md.push_str("| optimum |");
    for v in &r.variables {
        md.push_str(&format!(" {} |", v.name));
    }
    md.push_str(&format!(" {dyn_col} | STE p-p (um) | STE h1 (um) |"));
    for &w in &r.loads_n {
        md.push_str(&format!(" max DSLR at {w} N |"));
    }
    md.push_str(" evaluations | termination |\n|---|");
    for _ in 0..r.variables.len() + 3 + r.loads_n.len() + 2 {
        md.push_str("---|");
    }
    md.push('\n');
    for (name, o) in optimum_rows(r) {
        md.push_str(&format!("| {name} |"));
        for x in &o.x {
            md.push_str(&format!(" {x:.4} |"));
        }
        md.push_str(&format!(
            " {:.4} | {:.4} | {:.4} |",
            o.objective,
            o.static_ste.ste_peak_to_peak_m * UM_PER_M,
            o.static_ste.ste_h1_m * UM_PER_M
        ));
        for l in &o.loads {
            md.push_str(&format!(
                " {:.4} at {:.0} rpm |",
                l.max_dslr, l.max_dslr_speed_rpm
            ));
        }
        md.push_str(&format!(" {} | {} |\n", o.evaluations, o.termination));
    }
    md.push_str("\nSensitivity around the dynamic optimum:\n\n| variable | step | objective - | objective + | d objective / d variable | slope below / above | d static (um) / d variable |\n|---|---|---|---|---|---|---|\n");
    for s in &r.sensitivity {
        md.push_str(&format!(
            "| {} | {:.4} .. {:.4} | {:.4} | {:.4} | {:.4} | {} / {} | {:.4} |\n",
            s.variable,
            s.x_minus,
            s.x_plus,
            s.objective_minus,
            s.objective_plus,
            s.derivative,
            md_number(s.slope_below),
            md_number(s.slope_above),
            s.static_derivative * UM_PER_M
        ));
    }
    if let Some(c) = &r.choice {
        md.push_str(&format!(
            "\nChoice {}: the numeric variables optimised for each value; best: {} (the tables above, history, sensitivity and trade-off are its optimisation).\n\n| {} |",
            c.name, c.best, c.name
        ));
        for v in &r.variables {
            md.push_str(&format!(" {} (dynamic) |", v.name));
        }
        md.push_str(&format!(" {dyn_col} | static optimum |"));
        for v in &r.variables {
            md.push_str(&format!(" {} (static) |", v.name));
        }
        md.push_str(&format!(" {dyn_col} at the static optimum | best |\n|---|"));
        for _ in 0..2 * r.variables.len() + 3 {
            md.push_str("---|");
        }
        md.push('\n');
        for o in &c.outcomes {
            md.push_str(&format!("| {} |", o.value));
            for x in &o.dynamic.x {
                md.push_str(&format!(" {x:.4} |"));
            }
            md.push_str(&format!(" {} | |", md_number(o.dynamic.objective)));
            for x in &o.static_optimum.x {
                md.push_str(&format!(" {x:.4} |"));
            }
            md.push_str(&format!(
                " {} | {} |\n",
                md_number(o.static_optimum.objective),
                if o.value == c.best { "yes" } else { "" }
            ));
        }
    }
    let p = dir.join("summary.md");
    super::write_text_file(&p, &md)?;
    files.push(p);
    Ok(files)
}
