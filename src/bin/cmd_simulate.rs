//! `gearsim simulate`: command-line wiring of the time-domain analyses (the numerics live in
//! `gearsim::sim::analysis`, the writers in `gearsim::output::simulate`; see docs/simulate.md).
//!
//!     gearsim simulate CASE --speed RPM        steady state at one speed
//!     gearsim simulate CASE --sweep            stepped sweep up and down + HB overlay
//!     gearsim simulate CASE --bifurcation      stepped sweep up, Poincare samples vs speed
//!     gearsim simulate CASE --ramp A:B --duration S   run-up / run-down

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

use gearsim::case;
use gearsim::model::Model;
use gearsim::output;
use gearsim::sim::analysis::{self, Periodicity, SimOptions, SimSweep};
use gearsim::sim::model::Hysteresis;
use gearsim::sweep::{Direction, SweepOptions};

/// Arguments of `gearsim simulate`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("analysis").required(true).args(["speed", "sweep", "bifurcation", "ramp"])))]
pub struct Args {
    /// Case file (TOML).
    pub file: PathBuf,
    /// Steady state at this driver speed (rpm): time histories, phase plane, Poincare section,
    /// spectrum.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Stepped sweep up and down over the speeds (the state carried from speed to speed), with
    /// the harmonic-balance sweep of the same speeds overlaid.
    #[arg(long)]
    pub sweep: bool,
    /// Bifurcation diagram: stepped sweep up, Poincare samples of the mesh force against speed.
    #[arg(long)]
    pub bifurcation: bool,
    /// Run-up or run-down with a linear speed ramp from:to (rpm), over --duration seconds:
    /// the mesh force against speed.
    #[arg(long)]
    pub ramp: Option<String>,
    /// Duration of the ramp (s).
    #[arg(long, default_value_t = 1.0)]
    pub duration: f64,
    /// Speeds of a sweep or bifurcation diagram as start:stop:step (rpm); default the case's
    /// analysis speed range.
    #[arg(long)]
    pub speeds: Option<String>,
    /// Output folder (default: the case's analysis.output_dir, else out/<case-name>).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// Periods kept after the transient (default 24; 64 for --bifurcation).
    #[arg(long)]
    pub periods: Option<usize>,
    /// Largest transient, in periods, before the kept window starts anyway.
    #[arg(long, default_value_t = 400)]
    pub max_transient: usize,
    /// Relative tolerance of the integrator.
    #[arg(long, default_value_t = 1e-7)]
    pub rtol: f64,
    /// Loss factor (hysteretic damping) treatment: `modal` (equivalent viscous damping giving
    /// every mode its hysteretic modal damping eta/2), `viscous` (equivalent viscous damping at
    /// the mesh frequency) or `reject` (refuse a model with a loss factor).
    #[arg(long, default_value = "modal", value_parser = ["modal", "viscous", "reject"])]
    pub hysteresis: String,
    /// Integrate the reduced model of the stability analysis (the modes the meshes and forces
    /// excite, plus static corrections; docs/continuation.md) instead of the full model: its
    /// explicit step is not set by stiff bearings. The loss factor is then always per mode.
    #[arg(long)]
    pub reduced: bool,
    /// Participation factor of the mode selection (with --reduced or --truncated): 0 keeps
    /// every mode below the cutoff that a mesh or force reaches; default automatic.
    #[arg(long)]
    pub participation: Option<f64>,
    /// Integrate a modal truncation: the elastic modes up to --cutoff-factor times the
    /// highest excited frequency (mesh frequency x harmonics at the top speed), the modes above
    /// it as their residual flexibility at the meshes (quasi-static), the mesh force exact.
    /// Much faster on models with stiff bearings (docs/simulate.md, "Modal truncation").
    #[arg(long, conflicts_with = "reduced")]
    pub truncated: bool,
    /// Cutoff of --truncated, as a multiple of the highest excited frequency.
    #[arg(long, default_value_t = gearsim::sim::truncation::DEFAULT_CUTOFF_FACTOR, requires = "truncated")]
    pub cutoff_factor: f64,
}

/// Parse `start:stop:step` (rpm).
/// Largest number of speeds of a time-domain sweep or bifurcation diagram.
const MAX_SIMULATED_SPEEDS: usize = 10_000;

fn parse_speeds(text: &str) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() != 3 {
        bail!("--speeds {text:?}: expected start:stop:step in rpm, e.g. 4000:6000:100");
    }
    let mut v = [0.0f64; 3];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p
            .trim()
            .parse()
            .with_context(|| format!("--speeds {text:?}: {p:?} is not a number"))?;
    }
    let [a, b, s] = v;
    if !(a > 0.0 && b >= a && s > 0.0 && a.is_finite() && b.is_finite()) {
        bail!("--speeds {text:?}: need 0 < start <= stop and step > 0");
    }
    // Counted before anything is allocated: a tiny step would ask for billions of speeds.
    let n = ((b - a) / s + 1e-9).floor() + 1.0;
    if !(n <= MAX_SIMULATED_SPEEDS as f64) {
        bail!(
            "--speeds {text:?}: gives {n:.3e} speeds, above the limit of {MAX_SIMULATED_SPEEDS} (each is a time integration): use a larger step"
        );
    }
    Ok((0..n as usize).map(|i| a + i as f64 * s).collect())
}

fn has_loss_factor(model: &Model) -> bool {
    let g = model.global_matrices(1.0);
    let n = model.dof_count();
    (0..n).any(|i| (0..n).any(|j| g.hysteretic[(i, j)] != 0.0))
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let path = args.file.as_path();
    let loaded = case::load(path)?;
    let model = Model::from_case(&loaded)
        .with_context(|| format!("{}: cannot build the model", path.display()))?;
    let dir = args
        .out
        .clone()
        .or_else(|| loaded.case().analysis.output_dir.clone())
        .unwrap_or_else(|| Path::new("out").join(loaded.name()));
    let folder = crate::begin_output(&dir)?;
    let mut opts = SimOptions {
        relative_tolerance: args.rtol,
        max_transient_periods: args.max_transient,
        hysteresis: match args.hysteresis.as_str() {
            "reject" => Hysteresis::Reject,
            "viscous" => Hysteresis::EquivalentViscousAtMeshFrequency,
            _ => Hysteresis::EquivalentViscousPerMode,
        },
        ..SimOptions::default()
    };
    if args.reduced {
        let a = &loaded.case().analysis;
        let red = gearsim::reduced::ReducedModel::new(
            &model,
            &gearsim::reduced::ReductionOptions::for_speeds(
                &model,
                a.speed_stop_rpm.max(args.speed.unwrap_or(0.0)),
                a.continuation.mode_cutoff_factor,
                args.participation.or(a.continuation.participation_factor),
            ),
        )
        .with_context(|| format!("{}: cannot reduce the model", path.display()))?;
        println!(
            "reduced model: {} elastic mode(s) and {} static correction(s) of {} dof",
            red.kept.len(),
            red.attachments,
            model.dof_count()
        );
        opts.reduced = Some(std::sync::Arc::new(red));
    }
    if args.truncated {
        let a = &loaded.case().analysis;
        let top = args
            .speed
            .unwrap_or(a.speed_stop_rpm)
            .max(match (&args.speeds, &args.ramp) {
                (Some(t), _) => parse_speeds(t)?.last().copied().unwrap_or(0.0),
                (None, Some(r)) => r
                    .split(':')
                    .filter_map(|p| p.trim().parse::<f64>().ok())
                    .fold(0.0, f64::max),
                (None, None) => 0.0,
            });
        if !(args.cutoff_factor.is_finite() && args.cutoff_factor > 0.0) {
            bail!(
                "--cutoff-factor {}: must be finite and > 0",
                args.cutoff_factor
            );
        }
        let tr = gearsim::sim::truncation::Truncation::new(
            &model,
            &gearsim::sim::truncation::TruncationOptions::for_speed(
                &model,
                top,
                args.cutoff_factor,
                args.participation.or(a.continuation.participation_factor),
            ),
        )
        .with_context(|| format!("{}: cannot truncate the model", path.display()))?;
        println!(
            "modal truncation: {} of {} elastic modes kept (up to {:.0} Hz, cutoff {:.0} Hz at {top:.0} rpm), {} dropped as residual flexibility ({:.2e} of the mesh compliance)",
            tr.dimension(),
            tr.dimension() + tr.dropped,
            tr.kept_rad_s.last().copied().unwrap_or(0.0) / (2.0 * std::f64::consts::PI),
            tr.cutoff_rad_s / (2.0 * std::f64::consts::PI),
            tr.dropped,
            tr.residual_share(&model)
        );
        opts.truncation = Some(std::sync::Arc::new(tr));
    }
    if args.bifurcation {
        opts.periods_keep = 64;
    }
    if let Some(k) = args.periods {
        opts.periods_keep = k;
    }
    opts.min_transient_periods = opts.min_transient_periods.min(opts.max_transient_periods);
    println!("{}", model.title);
    if has_loss_factor(&model) {
        match opts.hysteresis {
            Hysteresis::EquivalentViscousAtMeshFrequency => println!(
                "note: the loss factor (hysteretic damping) is replaced by the equivalent viscous damping at the mesh frequency (exact at the mesh fundamental, h times too much at harmonic h; see docs/simulate.md)"
            ),
            Hysteresis::EquivalentViscousPerMode => println!(
                "note: the loss factor (hysteretic damping) is replaced by the viscous damping that gives every mode its hysteretic modal damping eta/2 (see docs/simulate.md)"
            ),
            Hysteresis::Reject => {}
        }
    }
    let mesh_names: Vec<String> = model.meshes.iter().map(|m| m.name.clone()).collect();
    let start = std::time::Instant::now();
    if let Some(speed) = args.speed {
        let r = analysis::steady_response(&model, speed, &opts, None)
            .with_context(|| format!("{}: simulation at {speed} rpm", path.display()))?;
        let elapsed = start.elapsed().as_secs_f64();
        let files = output::simulate::write_steady(folder.path(), &model.title, &mesh_names, &r)
            .with_context(|| format!("{}: writing the outputs", path.display()))?;
        let files = crate::commit_output(folder, "simulate", (path, loaded.text()), true, &files)?;
        let s = &r.summary;
        // The mesh frequency, of each mesh by name when there are several.
        let mesh_hz = match &mesh_names[..] {
            [_] => format!("{:.1} Hz mesh", r.mesh_frequency_hz[0]),
            names => names
                .iter()
                .zip(&r.mesh_frequency_hz)
                .map(|(n, f)| format!("mesh {n} {f:.1} Hz"))
                .collect::<Vec<_>>()
                .join(", "),
        };
        println!(
            "{speed:.0} rpm ({mesh_hz}): {}, transient {} periods ({}), {} periods kept; {} steps ({:.0} per period), {elapsed:.2} s",
            s.periodicity.name(),
            s.transient_periods,
            if s.settled { "settled" } else { "NOT settled: limit reached" },
            // Every mesh has one Poincaré sample per kept period.
            s.meshes.first().map_or(0, |m| m.poincare_force_n.len()),
            r.stats.accepted_steps,
            r.stats.accepted_steps as f64 / (s.transient_periods + opts.periods_keep) as f64
        );
        for (n, m) in mesh_names.iter().zip(&s.meshes) {
            println!(
                "  mesh {n}: dslr_max {:.4}, dslr_min {:.4}, mean force {:.1} N, DTE p-p {:.3e} m",
                m.dslr_max, m.dslr_min, m.mean_force_n, m.dte_peak_to_peak_m
            );
        }
        println!("wrote {} files to {}", files.len(), dir.display());
        return Ok(());
    }
    if let Some(text) = &args.ramp {
        let parts: Vec<&str> = text.split(':').collect();
        let parse = |p: &str| -> Result<f64> {
            p.trim()
                .parse::<f64>()
                .with_context(|| format!("--ramp {text:?}: {p:?} is not a number"))
        };
        if parts.len() != 2 {
            bail!("--ramp {text:?}: expected from:to in rpm, e.g. 3000:6000");
        }
        let (from, to) = (parse(parts[0])?, parse(parts[1])?);
        let r = analysis::speed_ramp(&model, from, to, args.duration, &opts)
            .with_context(|| format!("{}: run from {from} to {to} rpm", path.display()))?;
        let elapsed = start.elapsed().as_secs_f64();
        let files = output::simulate::write_ramp(folder.path(), &model.title, &r)
            .with_context(|| format!("{}: writing the outputs", path.display()))?;
        let files = crate::commit_output(folder, "simulate", (path, loaded.text()), true, &files)?;
        println!(
            "ramp {from:.0} -> {to:.0} rpm in {} s: {} periods, {} steps, {elapsed:.2} s",
            args.duration,
            r.period_start_s.len(),
            r.stats.accepted_steps
        );
        for (j, n) in r.mesh_names.iter().enumerate() {
            let (at, peak) = r.period_speed_rpm.iter().zip(&r.period_dslr_max[j]).fold(
                (f64::NAN, f64::NEG_INFINITY),
                |a, (&s, &d)| if d > a.1 { (s, d) } else { a },
            );
            println!("  mesh {n}: largest DSLR {peak:.3} at {at:.0} rpm");
        }
        println!("wrote {} files to {}", files.len(), dir.display());
        return Ok(());
    }
    let speeds = match &args.speeds {
        Some(t) => parse_speeds(t)?,
        None => loaded.case().analysis.speeds_rpm(),
    };
    let directions = if args.bifurcation {
        vec![Direction::Up]
    } else {
        vec![Direction::Up, Direction::Down]
    };
    let bar = crate::progress_bar((speeds.len() * directions.len()) as u64, "speed points");
    let td = analysis::stepped_sweep_with_progress(
        &model,
        &model.title,
        &speeds,
        &directions,
        &opts,
        &|| bar.inc(1),
    )
    .with_context(|| format!("{}: stepped sweep", path.display()))?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let hb = if args.sweep {
        let mut hb_opts = SweepOptions::from_analysis(&loaded.case().analysis);
        hb_opts.speeds_rpm = speeds.clone();
        hb_opts.directions = vec![Direction::Up, Direction::Down];
        hb_opts.time_history_speeds_rpm.clear();
        let t = std::time::Instant::now();
        let r = gearsim::sweep::run(&model, &hb_opts).with_context(|| {
            format!("{}: harmonic-balance sweep for the overlay", path.display())
        })?;
        println!(
            "harmonic-balance sweep of the same speeds (overlay): {:.3} s",
            t.elapsed().as_secs_f64()
        );
        Some(r)
    } else {
        None
    };
    let files = output::simulate::write_stepped_sweep(folder.path(), &td, hb.as_ref())
        .with_context(|| format!("{}: writing the outputs", path.display()))?;
    let files = crate::commit_output(folder, "simulate", (path, loaded.text()), true, &files)?;
    summarize(&td, elapsed);
    println!("wrote {} files to {}", files.len(), dir.display());
    Ok(())
}

fn summarize(td: &SimSweep, elapsed: f64) {
    let steps: usize = td
        .branches
        .iter()
        .flat_map(|b| b.points.iter())
        .map(|p| p.accepted_steps)
        .sum();
    let periods: usize = td
        .branches
        .iter()
        .flat_map(|b| b.points.iter())
        .map(|p| p.periods)
        .sum();
    println!(
        "stepped sweep: {} speed(s) x {} direction(s), {periods} periods, {steps} steps, {elapsed:.2} s",
        td.branches.first().map_or(0, |b| b.points.len()),
        td.branches.len()
    );
    for b in &td.branches {
        let mut not_p1 = Vec::new();
        let mut failed = Vec::new();
        for p in &b.points {
            match &p.summary {
                Some(s) if s.periodicity != Periodicity::Period1 => {
                    not_p1.push(format!("{:.0} ({})", p.speed_rpm, s.periodicity.name()))
                }
                Some(_) => {}
                None => failed.push(p.speed_rpm),
            }
        }
        for (j, n) in td.mesh_names.iter().enumerate() {
            crate::print_max_dslr(
                b.direction.name(),
                n,
                b.points.iter().filter_map(|p| {
                    p.summary
                        .as_ref()
                        .map(|s| (p.speed_rpm, s.meshes[j].dslr_max))
                }),
            );
        }
        if not_p1.is_empty() {
            println!("  {} sweep: every point period-1", b.direction.name());
        } else {
            println!(
                "  {} sweep: NOT period-1 at {} rpm",
                b.direction.name(),
                not_p1.join(", ")
            );
        }
        if !failed.is_empty() {
            println!(
                "  {} sweep: integration FAILED at {failed:?} rpm (status failed in sim_dslr.csv)",
                b.direction.name()
            );
        }
    }
}
