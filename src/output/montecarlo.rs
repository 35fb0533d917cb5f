//! Writers of a tolerance Monte Carlo study (docs/montecarlo.md), beside the ordinary study
//! outputs: `samples.csv` (number, seed, drawn values, results per sample), `percentiles.csv`
//! and `.md` (mean and P5/P50/P95 with their 95 % intervals), `convergence.csv` and
//! `convergence_<quantity>.svg` (the estimates against the number of samples),
//! `histogram_<quantity>.svg`, and `tolerances.csv` for the ISO 1328-1 shortcut.

use std::path::{Path, PathBuf};

use super::study::num_or_empty as num;
use super::{Cell, LinePlot, OutputError, Series, Table};
use crate::study::montecarlo::{Distribution, Estimate, MonteCarloResult, PERCENTS};

/// Axis label of a quantity column (`max_dslr`, `<mesh>_resonance_speed_rpm`, ...).
fn axis_label(quantity: &str) -> String {
    if quantity.ends_with("max_dslr") {
        format!("{quantity}: max DSLR = max F / W (-)")
    } else {
        format!("{} (rpm)", quantity.trim_end_matches("_rpm"))
    }
}

/// The estimate columns with a prefix (`mean`, `mean_ci_low`, ... `p95_ci_high`).
fn estimate_columns(prefix: &str) -> Vec<String> {
    let mut c = vec![
        format!("{prefix}mean"),
        format!("{prefix}mean_ci_low"),
        format!("{prefix}mean_ci_high"),
    ];
    for p in PERCENTS {
        for s in ["", "_ci_low", "_ci_high"] {
            c.push(format!("{prefix}p{p:.0}{s}"));
        }
    }
    c
}

fn estimate_cells(e: &Estimate) -> Vec<Cell> {
    let mut row = vec![num(e.mean), num(e.mean_ci.0), num(e.mean_ci.1)];
    for &(v, lo, hi) in &e.percentiles {
        row.extend([num(v), num(lo), num(hi)]);
    }
    row
}

/// Write the Monte Carlo outputs into `dir`; returns the files written.
pub fn write_monte_carlo(
    dir: &Path,
    mc: &MonteCarloResult,
    title: &str,
) -> Result<Vec<PathBuf>, OutputError> {
    let mut written = Vec::new();

    // samples.csv: the seed as text (a u64 does not fit a float exactly).
    let mut cols = vec!["sample".to_string(), "seed".to_string()];
    cols.extend(mc.parameters.iter().map(|p| p.label.clone()));
    cols.extend(mc.quantities.iter().cloned());
    let mut t = Table::new(cols)?;
    for s in &mc.samples {
        let mut row: Vec<Cell> = vec![s.number.into(), s.seed.to_string().into()];
        row.extend(s.values.iter().map(|&v| num(v)));
        row.extend(s.quantities.iter().map(|&v| num(v)));
        t.push_row(row)?;
    }
    let p = dir.join("samples.csv");
    t.write_csv(&p)?;
    written.push(p);

    // percentiles.csv / .md: one row per quantity.
    let mut cols = vec![
        "quantity".to_string(),
        "samples".to_string(),
        "standard_deviation".to_string(),
    ];
    cols.extend(estimate_columns(""));
    let mut t = Table::new(cols)?;
    for (q, e) in mc.quantities.iter().zip(&mc.estimates) {
        let mut row: Vec<Cell> = vec![q.clone().into(), e.count.into(), num(e.standard_deviation)];
        row.extend(estimate_cells(e));
        t.push_row(row)?;
    }
    let (csv, md) = (dir.join("percentiles.csv"), dir.join("percentiles.md"));
    t.write_csv(&csv)?;
    t.write_markdown(&md)?;
    written.extend([csv, md]);

    // convergence.csv: the estimates after the first n samples, per quantity.
    let mut cols = vec!["samples".to_string()];
    for q in &mc.quantities {
        cols.extend(estimate_columns(&format!("{q}_")));
    }
    let mut t = Table::new(cols)?;
    for c in &mc.convergence {
        let mut row: Vec<Cell> = vec![c.samples.into()];
        for e in &c.estimates {
            row.extend(estimate_cells(e));
        }
        t.push_row(row)?;
    }
    let p = dir.join("convergence.csv");
    t.write_csv(&p)?;
    written.push(p);

    for (k, q) in mc.quantities.iter().enumerate() {
        // Convergence plot: mean with its interval, and the three percentiles.
        let line = |f: &dyn Fn(&Estimate) -> f64| -> Vec<(f64, f64)> {
            mc.convergence
                .iter()
                .map(|c| (c.samples as f64, f(&c.estimates[k])))
                .filter(|(_, y)| y.is_finite())
                .collect()
        };
        let mut plot = LinePlot::new(
            format!("Convergence of the estimates of {q}: {title}"),
            "samples (-)",
            axis_label(q),
        )
        .series(Series::line("mean", line(&|e| e.mean)))
        .series(Series::dashed(
            "mean, 95 % interval",
            line(&|e| e.mean_ci.0),
        ))
        .series(Series::dashed("", line(&|e| e.mean_ci.1)));
        for (i, p) in PERCENTS.iter().enumerate() {
            plot = plot.series(Series::line(
                format!("P{p:.0}"),
                line(&|e| e.percentiles[i].0),
            ));
        }
        if mc
            .convergence
            .iter()
            .any(|c| c.estimates[k].mean.is_finite())
        {
            let p = dir.join(format!("convergence_{q}.svg"));
            plot.write_svg(&p, 1000, 650)?;
            written.push(p);
        }

        // Histogram: counts in ceil(sqrt(n)) equal bins (5 to 30), P5/P50/P95 marked.
        let values: Vec<f64> = mc
            .samples
            .iter()
            .map(|s| s.quantities[k])
            .filter(|v| v.is_finite())
            .collect();
        if values.is_empty() {
            continue;
        }
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let bins = ((values.len() as f64).sqrt().ceil() as usize).clamp(5, 30);
        // Equal values (e.g. one sample): a bin of +-0.5 % around them.
        let (lo, hi) = if hi > lo {
            (lo, hi)
        } else {
            let w = (lo.abs() * 5e-3).max(1e-12);
            (lo - w, hi + w)
        };
        let width = (hi - lo) / bins as f64;
        let mut counts = vec![0usize; bins];
        for v in &values {
            counts[(((v - lo) / width) as usize).min(bins - 1)] += 1;
        }
        let mut outline = vec![(lo, 0.0)];
        for (b, &c) in counts.iter().enumerate() {
            let x0 = lo + b as f64 * width;
            outline.push((x0, c as f64));
            outline.push((x0 + width, c as f64));
        }
        outline.push((hi, 0.0));
        let e = &mc.estimates[k];
        let mut plot = LinePlot::new(
            format!("Distribution of {q} over {} samples: {title}", values.len()),
            axis_label(q),
            "samples per bin (-)",
        )
        .series(Series::line("", outline));
        for (p, (v, _, _)) in PERCENTS.iter().zip(&e.percentiles) {
            if v.is_finite() {
                plot = plot.ref_line(*v, format!("P{p:.0}"));
            }
        }
        let p = dir.join(format!("histogram_{q}.svg"));
        plot.write_svg(&p, 1000, 650)?;
        written.push(p);
    }

    // The scattered parameters and their distributions.
    let mut t = Table::new([
        "parameter",
        "fields",
        "given_in",
        "distribution",
        "mean",
        "standard_deviation",
        "min",
        "max",
    ])?;
    for p in &mc.parameters {
        let (kind, mean, sd, lo, hi) = match p.distribution {
            Distribution::Normal {
                mean,
                standard_deviation,
                min,
                max,
            } => ("normal", mean, standard_deviation, min, max),
            Distribution::Uniform { min, max } => ("uniform", f64::NAN, f64::NAN, min, max),
        };
        t.push_row(vec![
            p.label.clone().into(),
            p.fields.join(" ").into(),
            p.origin.clone().into(),
            kind.into(),
            num(mean),
            num(sd),
            num(lo),
            num(hi),
        ])?;
    }
    let p = dir.join("distributions.csv");
    t.write_csv(&p)?;
    written.push(p);

    if !mc.tolerances.is_empty() {
        let mut t = Table::new([
            "member",
            "accuracy_grade",
            "normal_module_m",
            "reference_diameter_m",
            "face_width_m",
            "single_pitch_tolerance_m",
            "profile_slope_tolerance_m",
            "helix_slope_tolerance_m",
            "single_pitch_drawn",
        ])?;
        for g in &mc.tolerances {
            t.push_row(vec![
                g.member.clone().into(),
                (g.accuracy_grade as usize).into(),
                num(g.normal_module_m),
                num(g.reference_diameter_m),
                num(g.face_width_m),
                num(g.single_pitch_m),
                num(g.profile_slope_m),
                num(g.helix_slope_m),
                if g.single_pitch_drawn { "yes" } else { "no" }.into(),
            ])?;
        }
        let p = dir.join("tolerances.csv");
        t.write_csv(&p)?;
        written.push(p);
    }
    Ok(written)
}
