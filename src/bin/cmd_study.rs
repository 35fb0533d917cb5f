//! `gearsim study`: command-line wiring (the numerics live in `gearsim::study`, the writers in
//! `gearsim::output::study`). Several study files may be given at once:
//! `gearsim study cases/studies/*.toml` runs every shipped study.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

use gearsim::{output, study};

/// Arguments of `gearsim study`.
#[derive(clap::Args)]
pub struct Args {
    /// Study file(s) (TOML; see docs/study.md).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output folder (default out/studies/<study-name>); with several study files, each study
    /// writes into <out>/<study-name>.
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Also write report.html: the first variant's model drawn, its case data and the study's
    /// variants (docs/report.md).
    #[arg(long)]
    pub report: bool,
}

fn fmt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "-".into()
    }
}

fn run_one(path: &Path, dir: PathBuf, report: bool) -> Result<()> {
    let start = std::time::Instant::now();
    let s = study::load(path)?;
    let folder = crate::begin_output(&dir)?;
    let bar = crate::progress_bar(study::total_speed_points(&s) as u64, "speed points");
    let result = study::run(&s, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let mut files = output::study::write_study(folder.path(), &result)
        .with_context(|| format!("{}: writing the outputs", path.display()))?;
    if report {
        if let Some(first) = s.variants.first() {
            let model = gearsim::model::Model::from_case(&first.case)
                .with_context(|| format!("{}: cannot build the model", path.display()))?;
            let input = gearsim::report::ReportInput {
                study: Some(&result),
                ..gearsim::report::ReportInput::new(&first.case, &model)
            };
            files.push(crate::write_report(folder.path(), &input)?);
        }
    }
    let failed: usize = result
        .variants
        .iter()
        .map(|v| v.summary.not_converged_points)
        .sum();
    let files = crate::commit_output(folder, "study", (path, &s.text), failed == 0, &files)?;
    println!("{}", result.title);
    println!(
        "{} variant(s), {} speed points, run in {elapsed:.2} s",
        result.variants.len(),
        study::total_speed_points(&s)
    );
    println!("  variant                                   max_dslr  at_rpm   regime        min_dslr  k_mean_n_per_m  ste_pp_m    max_bearing_n");
    for v in &result.variants {
        let s = &v.summary;
        // One line per mesh, named after the mesh when there are several.
        for m in &s.meshes {
            let label = if s.meshes.len() == 1 {
                v.label.clone()
            } else {
                format!("{} [mesh {}]", v.label, m.name)
            };
            println!(
                "  {:40}  {:>8}  {:>7}  {:12}  {:>8}  {:>14}  {:>10}  {:>10}{}",
                label,
                fmt(m.max_dslr, 3),
                fmt(m.max_dslr_speed_rpm, 0),
                match m.regime_at_max {
                    Some(gearsim::hb::ContactRegime::NoImpact) => "no_impact",
                    Some(gearsim::hb::ContactRegime::SingleSided) => "single_sided",
                    Some(gearsim::hb::ContactRegime::DoubleSided) => "double_sided",
                    None => "-",
                },
                fmt(m.min_dslr, 3),
                if m.mean_mesh_stiffness_n_per_m.is_finite() {
                    format!("{:.4e}", m.mean_mesh_stiffness_n_per_m)
                } else {
                    "-".into()
                },
                if m.ste_peak_to_peak_m.is_finite() {
                    format!("{:.3e}", m.ste_peak_to_peak_m)
                } else {
                    "-".into()
                },
                fmt(s.max_bearing_dynamic_force_n, 1),
                point_notes(s)
            );
        }
    }
    for f in &result.fits {
        println!(
            "  fit {} of {} against {}: coefficients {:?}, R^2 {:.5}",
            f.kind, f.y, f.x, f.coefficients, f.r_squared
        );
    }
    println!("wrote {} files to {}", files.len(), dir.display());
    if failed > 0 {
        return Err(crate::Incomplete(format!(
            "{}: {failed} speed point(s) of the variants did not converge (status not_converged in sweeps.csv)",
            path.display()
        ))
        .into());
    }
    Ok(())
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let many = args.files.len() > 1;
    for file in &args.files {
        let name = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "study".into());
        let dir = match (&args.out, many) {
            (Some(o), false) => o.clone(),
            (Some(o), true) => o.join(&name),
            (None, _) => Path::new("out").join("studies").join(&name),
        };
        run_one(file, dir, args.report)?;
    }
    Ok(())
}

/// What a variant's sweep left without a stable periodic solution, for the summary line.
fn point_notes(m: &gearsim::study::VariantSummary) -> String {
    let mut notes = Vec::new();
    if m.not_converged_points > 0 {
        notes.push(format!(
            "{} points did NOT converge",
            m.not_converged_points
        ));
    }
    if m.not_periodic_points > 0 {
        notes.push(format!(
            "{} points without stable periodic motion (time integration)",
            m.not_periodic_points
        ));
    }
    if m.unstable_points > 0 {
        notes.push(format!("{} unstable points left out", m.unstable_points));
    }
    if notes.is_empty() {
        String::new()
    } else {
        format!("  ({})", notes.join("; "))
    }
}
