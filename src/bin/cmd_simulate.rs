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

use crate::console::{self, detail, say};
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
    /// How --truncated advances the kept modes: `closed-form` (the exact solution while every
    /// mesh is in contact, the integrator inside the backlash only; every reached mode kept
    /// unless --participation says otherwise) or `integrated` (the Dormand-Prince integrator
    /// throughout, the automatic participation by default).
    #[arg(long, default_value = "closed-form", value_parser = ["closed-form", "integrated"], requires = "truncated")]
    pub contact: String,
}

/// Largest number of speeds of a time-domain sweep or bifurcation diagram.
const MAX_SIMULATED_SPEEDS: usize = 10_000;

/// `--speeds start:stop:step` (rpm): each speed is a time integration, hence the lower limit
/// than a harmonic-balance sweep's.
fn parse_speeds(text: &str) -> Result<Vec<f64>> {
    console::parse_speed_range("--speeds", text, MAX_SIMULATED_SPEEDS)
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
        say!(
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
        // clap's value parser admits the two names only.
        let contact = analysis::ContactPropagation::from_name(&args.contact)
            .unwrap_or(analysis::ContactPropagation::Exact);
        let participation =
            contact.participation(args.participation, a.continuation.participation_factor);
        opts.contact_propagation = contact;
        let tr = gearsim::sim::truncation::Truncation::new(
            &model,
            &gearsim::sim::truncation::TruncationOptions::for_speed(
                &model,
                top,
                args.cutoff_factor,
                participation,
            ),
        )
        .with_context(|| format!("{}: cannot truncate the model", path.display()))?;
        say!(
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
    say!("{}", model.title);
    if has_loss_factor(&model) {
        match opts.hysteresis {
            Hysteresis::EquivalentViscousAtMeshFrequency => say!(
                "note: the loss factor (hysteretic damping) is replaced by the equivalent viscous damping at the mesh frequency (exact at the mesh fundamental, h times too much at harmonic h; see docs/simulate.md)"
            ),
            Hysteresis::EquivalentViscousPerMode => say!(
                "note: the loss factor (hysteretic damping) is replaced by the viscous damping that gives every mode its hysteretic modal damping eta/2 (see docs/simulate.md)"
            ),
            Hysteresis::Reject => {}
        }
    }
    let mesh_names: Vec<String> = model.meshes.iter().map(|m| m.name.clone()).collect();
    // The stepped sweep, bifurcation diagram and ramp record mesh quantities (DSLR, Poincaré
    // force); a plain rotor has none, and its response is linear.
    if mesh_names.is_empty() && args.speed.is_none() {
        anyhow::bail!(
            "{}: the case has no gear mesh (a plain rotor): `simulate --speed RPM` integrates it (probe time histories); over speed its response is linear and `gearsim sweep` gives it exactly (probes.csv)",
            path.display()
        );
    }
    let start = std::time::Instant::now();
    detail!(
        "  settings: relative tolerance {:.1e}, {} periods kept, transient {}-{} periods, {} samples per period, model {}",
        opts.relative_tolerance,
        opts.periods_keep,
        opts.min_transient_periods,
        opts.max_transient_periods,
        opts.samples_per_period,
        if opts.truncation.is_some() {
            "modal truncation"
        } else if opts.reduced.is_some() {
            "reduced"
        } else {
            "full"
        }
    );
    if let Some(speed) = args.speed {
        let bar = console::progress_bar(0, "periods");
        let r = analysis::steady_response_observed(&model, speed, &opts, None, &|done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })
        .with_context(|| format!("{}: simulation at {speed} rpm", path.display()))?;
        bar.finish_and_clear();
        let elapsed = start.elapsed().as_secs_f64();
        let files = output::simulate::write_steady(folder.path(), &model.title, &mesh_names, &r)
            .with_context(|| format!("{}: writing the outputs", path.display()))?;
        let files = crate::commit_output(folder, "simulate", (path, loaded.text()), true, &files)?;
        let s = &r.summary;
        // The mesh frequency, of each mesh by name when there are several.
        let mesh_hz = match &mesh_names[..] {
            // A plain rotor: the fundamental is the shaft speed.
            [] => format!("{:.1} Hz shaft", speed / 60.0),
            [_] => format!("{:.1} Hz mesh", r.mesh_frequency_hz[0]),
            names => names
                .iter()
                .zip(&r.mesh_frequency_hz)
                .map(|(n, f)| format!("mesh {n} {f:.1} Hz"))
                .collect::<Vec<_>>()
                .join(", "),
        };
        say!(
            "{speed:.0} rpm ({mesh_hz}): {}, transient {} periods ({}), {} periods kept; {} steps ({:.0} per period), {elapsed:.2} s",
            s.periodicity.name(),
            s.transient_periods,
            if s.settled { "settled" } else { "NOT settled: limit reached" },
            s.periods_kept,
            r.stats.accepted_steps,
            r.stats.accepted_steps as f64 / (s.transient_periods + opts.periods_keep) as f64
        );
        for (n, m) in mesh_names.iter().zip(&s.meshes) {
            say!(
                "  mesh {n}: dslr_max {:.4}, dslr_min {:.4}, mean force {:.1} N, DTE p-p {:.3e} m",
                m.dslr_max,
                m.dslr_min,
                m.mean_force_n,
                m.dte_peak_to_peak_m
            );
        }
        say!("wrote {} files to {}", files.len(), dir.display());
        let mut json = console::json_head(&loaded.name(), path, &dir, &files, elapsed, None);
        json.insert("analysis".into(), "steady_state".into());
        json.insert("speed_rpm".into(), speed.into());
        json.insert("periodicity".into(), s.periodicity.name().into());
        json.insert("settled".into(), s.settled.into());
        json.insert("transient_periods".into(), s.transient_periods.into());
        json.insert("accepted_steps".into(), r.stats.accepted_steps.into());
        json.insert(
            "meshes".into(),
            mesh_names
                .iter()
                .zip(&s.meshes)
                .map(|(n, m)| {
                    serde_json::json!({
                        "mesh": n,
                        "dslr_max": m.dslr_max,
                        "dslr_min": m.dslr_min,
                        "mean_force_n": m.mean_force_n,
                        "dte_peak_to_peak_m": m.dte_peak_to_peak_m,
                    })
                })
                .collect::<Vec<_>>()
                .into(),
        );
        console::emit_json(json.into());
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
        // Progress in milliseconds of simulated time.
        let bar = console::progress_bar(0, "ms simulated");
        let r = analysis::speed_ramp_observed(
            &model,
            from,
            to,
            args.duration,
            &opts,
            &|done_s, total_s| {
                bar.set_length((total_s * 1e3).ceil() as u64);
                bar.set_position((done_s * 1e3) as u64);
            },
        )
        .with_context(|| format!("{}: run from {from} to {to} rpm", path.display()))?;
        bar.finish_and_clear();
        let elapsed = start.elapsed().as_secs_f64();
        let files = output::simulate::write_ramp(folder.path(), &model.title, &r)
            .with_context(|| format!("{}: writing the outputs", path.display()))?;
        let files = crate::commit_output(folder, "simulate", (path, loaded.text()), true, &files)?;
        say!(
            "ramp {from:.0} -> {to:.0} rpm in {} s: {} periods, {} steps, {elapsed:.2} s",
            args.duration,
            r.period_start_s.len(),
            r.stats.accepted_steps
        );
        let mut meshes = Vec::new();
        for (j, n) in r.mesh_names.iter().enumerate() {
            let (at, peak) = r.period_speed_rpm.iter().zip(&r.period_dslr_max[j]).fold(
                (f64::NAN, f64::NEG_INFINITY),
                |a, (&s, &d)| if d > a.1 { (s, d) } else { a },
            );
            say!("  mesh {n}: largest DSLR {peak:.3} at {at:.0} rpm");
            meshes.push(serde_json::json!({
                "mesh": n,
                "max_dslr": peak,
                "max_dslr_speed_rpm": at,
            }));
        }
        say!("wrote {} files to {}", files.len(), dir.display());
        let mut json = console::json_head(&loaded.name(), path, &dir, &files, elapsed, None);
        json.insert("analysis".into(), "ramp".into());
        json.insert("from_rpm".into(), from.into());
        json.insert("to_rpm".into(), to.into());
        json.insert("duration_s".into(), args.duration.into());
        json.insert("periods".into(), r.period_start_s.len().into());
        json.insert("meshes".into(), meshes.into());
        console::emit_json(json.into());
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
    if !console::get().quiet {
        estimate_stepped_sweep(&model, &speeds, directions.len(), &opts, args.bifurcation)?;
    }
    let start = std::time::Instant::now();
    let bar = console::progress_bar((speeds.len() * directions.len()) as u64, "speed points");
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
        detail!(
            "harmonic-balance sweep of the same speeds (overlay): {:.3} s",
            t.elapsed().as_secs_f64()
        );
        Some(r)
    } else {
        None
    };
    let files = output::simulate::write_stepped_sweep(folder.path(), &td, hb.as_ref())
        .with_context(|| format!("{}: writing the outputs", path.display()))?;
    let failed: usize = td
        .branches
        .iter()
        .flat_map(|b| &b.points)
        .filter(|p| p.summary.is_none())
        .count();
    let files = crate::commit_output(
        folder,
        "simulate",
        (path, loaded.text()),
        failed == 0,
        &files,
    )?;
    summarize(&td, elapsed);
    say!("wrote {} files to {}", files.len(), dir.display());
    let incomplete = (failed > 0).then(|| {
        format!(
            "{}: the integration failed at {failed} speed point(s) (status failed in sim_dslr.csv); try a smaller --rtol or --truncated",
            path.display()
        )
    });
    let mut json = console::json_head(
        &loaded.name(),
        path,
        &dir,
        &files,
        elapsed,
        incomplete.as_deref(),
    );
    json.insert(
        "analysis".into(),
        if args.bifurcation {
            "bifurcation"
        } else {
            "stepped_sweep"
        }
        .into(),
    );
    json.insert("speed_points".into(), speeds.len().into());
    json.insert("branches".into(), stepped_branches_json(&td));
    console::emit_json(json.into());
    match incomplete {
        Some(why) => Err(crate::Incomplete(why).into()),
        None => Ok(()),
    }
}

/// Per branch of a stepped time-domain sweep: the point counts and per mesh the largest DSLR
/// and its speed (docs/cli.md, "JSON summary").
fn stepped_branches_json(td: &SimSweep) -> serde_json::Value {
    td.branches
        .iter()
        .map(|b| {
            let with = |f: &dyn Fn(&analysis::PointSummary) -> bool| {
                b.points
                    .iter()
                    .filter(|p| p.summary.as_ref().is_some_and(f))
                    .count()
            };
            let meshes: Vec<serde_json::Value> = td
                .mesh_names
                .iter()
                .enumerate()
                .map(|(j, n)| {
                    let (at, peak) = b
                        .points
                        .iter()
                        .filter_map(|p| {
                            p.summary
                                .as_ref()
                                .map(|s| (p.speed_rpm, s.meshes[j].dslr_max))
                        })
                        .fold((f64::NAN, f64::NAN), |a, x| {
                            if a.1.is_nan() || x.1 > a.1 {
                                x
                            } else {
                                a
                            }
                        });
                    serde_json::json!({ "mesh": n, "max_dslr": peak, "max_dslr_speed_rpm": at })
                })
                .collect();
            serde_json::json!({
                "direction": b.direction.name(),
                "points": b.points.len(),
                "period1": with(&|s| s.periodicity == Periodicity::Period1),
                "not_period1": with(&|s| s.periodicity != Periodicity::Period1),
                "failed": b.points.iter().filter(|p| p.summary.is_none()).count(),
                "meshes": meshes,
            })
        })
        .collect::<Vec<_>>()
        .into()
}

/// Above this estimated duration the estimate is a warning with ways to shorten the run.
const LONG_RUN_S: f64 = 600.0;

/// Time the first periods of the slowest speed and print the estimated duration of a
/// stepped sweep or bifurcation diagram before it starts (it does not wait for an answer).
///
/// The integrator's step is set by the model's stiffness, not by the speed, so one period
/// costs about in proportion to its length, 1 / speed: the probe's cost per period at the
/// lowest speed, scaled by lowest / speed, summed over the grid for the shortest (every
/// transient at its minimum) and longest (at its limit) runs. Branches run in parallel, one
/// core each.
fn estimate_stepped_sweep(
    model: &Model,
    speeds: &[f64],
    branches: usize,
    opts: &SimOptions,
    bifurcation: bool,
) -> Result<()> {
    let Some(&lowest) = speeds.first() else {
        return Ok(());
    };
    let probe_opts = SimOptions {
        min_transient_periods: 1,
        max_transient_periods: 1,
        periods_keep: 2,
        ..opts.clone()
    };
    // The time at the end of each probe period: the first period (with the start from rest)
    // is left out of the cost per period.
    let ends = std::sync::Mutex::new(Vec::new());
    let probe = analysis::steady_response_observed(model, lowest, &probe_opts, None, &|_, _| {
        if let Ok(mut e) = ends.lock() {
            e.push(std::time::Instant::now());
        }
    });
    if probe.is_err() {
        // The sweep will report the failure at this speed itself.
        return Ok(());
    }
    let ends = ends.into_inner().unwrap_or_default();
    let (Some(first), Some(last)) = (ends.first(), ends.last()) else {
        return Ok(());
    };
    if ends.len() < 2 {
        return Ok(());
    }
    let per_period_s = last.duration_since(*first).as_secs_f64() / (ends.len() - 1) as f64;
    let relative_length: f64 = speeds.iter().map(|&s| lowest / s).sum();
    let parallel = branches.min(rayon::current_num_threads()).max(1) as f64;
    let per_branch = |periods_per_point: usize| {
        per_period_s * periods_per_point as f64 * relative_length * branches as f64 / parallel
    };
    let shortest = per_branch(opts.min_transient_periods + opts.periods_keep);
    let longest = per_branch(opts.max_transient_periods + opts.periods_keep);
    let what = if bifurcation {
        "bifurcation diagram"
    } else {
        "stepped sweep"
    };
    say!(
        "estimate: {} speed(s) x {branches} direction(s), {:.2} s per period at {lowest:.0} rpm: the {what} takes about {} to {} (transients of {} to {} periods)",
        speeds.len(),
        per_period_s,
        console::human_duration(shortest),
        console::human_duration(longest),
        opts.min_transient_periods,
        opts.max_transient_periods
    );
    let long = if shortest > LONG_RUN_S {
        Some(format!("at least {}", console::human_duration(shortest)))
    } else if longest > LONG_RUN_S {
        Some(format!(
            "up to {} if the transients last to their limit",
            console::human_duration(longest)
        ))
    } else {
        None
    };
    if let Some(long) = long {
        say!(
            "WARNING: this is a long run ({long}). To shorten it: fewer speeds (--speeds start:stop:step: a larger step, or only the range of interest), fewer kept periods (--periods, now {}), a shorter transient limit (--max-transient, now {}), or --truncated (about 100x fewer operations per period on models with stiff bearings, docs/simulate.md)",
            opts.periods_keep,
            opts.max_transient_periods
        );
    }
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
    say!(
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
            say!("  {} sweep: every point period-1", b.direction.name());
        } else {
            say!(
                "  {} sweep: NOT period-1 at {} rpm",
                b.direction.name(),
                not_p1.join(", ")
            );
        }
        if !failed.is_empty() {
            say!(
                "  {} sweep: integration FAILED at {failed:?} rpm (status failed in sim_dslr.csv)",
                b.direction.name()
            );
        }
    }
}
