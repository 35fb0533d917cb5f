//! `gearsim`: command-line front end. Parses arguments, runs one analysis, writes CSV and SVG,
//! prints a short summary. All numerics live in the library.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

mod cmd_kv;
mod cmd_optimize;
mod cmd_simulate;
mod cmd_study;
mod console;

use console::{detail, say};

/// mimalloc instead of the system allocator: a sweep makes and frees many short-lived
/// buffers (problems, Jacobians, workspaces), and glibc's malloc and free took about 6 % of a
/// two-stage sweep's time (`perf record`). The numbers do not depend on the allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use gearsim::case::{self, LoadedCase};
use gearsim::ldp::SystemDeflection;
use gearsim::model::Model;
use gearsim::sweep::BranchRecords;
use gearsim::{modal, output};

/// Non-linear dynamics of spur-gear / shaft / bearing systems.
///
/// Reads a case file (TOML, SI units, speeds in rpm; see docs/case-format.md) and writes CSV
/// tables and SVG plots into an output folder (default out/<case-name>/).
#[derive(Parser)]
#[command(name = "gearsim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print nothing but errors (on stderr): no progress, no summary lines.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Print more: solver settings, timings of each stage, the reason of every point that did
    /// not converge.
    #[arg(short, long, global = true)]
    verbose: bool,
    /// Print a machine-readable summary (one JSON object, docs/cli.md) on stdout; the human
    /// summary then goes to stderr.
    #[arg(long, global = true)]
    json: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Harmonic-balance speed sweep: DSLR (max/min, contact regime), dynamic transmission
    /// error, bearing forces and displacements per speed, forward and/or backward as the case
    /// asks (analysis.sweep), and time histories at analysis.time_history_speeds_rpm.
    Sweep {
        /// Case file (TOML).
        case: PathBuf,
        /// Output folder (default: the case's analysis.output_dir, else out/<case-name>).
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Override the number of mesh harmonics (analysis.harmonics).
        #[arg(long)]
        harmonics: Option<usize>,
        /// Override the method: newton or describing-function.
        #[arg(long, value_parser = ["newton", "describing-function"])]
        method: Option<String>,
        /// Override the sweep: forward, backward, both or independent.
        #[arg(long, value_parser = ["forward", "backward", "both", "independent"])]
        sweep: Option<String>,
        /// Stepped sweep from speed to speed instead of the arclength continuation
        /// (analysis.continuation.enabled = false); stability is still judged.
        #[arg(long)]
        stepped: bool,
        /// Confirm by time integration every speed that is not a stable period-1 solution
        /// (period-n, unstable or not periodic): writes confirmation.csv.
        #[arg(long)]
        confirm: bool,
        /// Speeds as start:stop:step (rpm), instead of the case's analysis.speed_* range.
        #[arg(long)]
        speeds: Option<String>,
        /// Also write report.html: the model drawn, the case data and this sweep (docs/report.md).
        #[arg(long)]
        report: bool,
    },
    /// Load distribution of every mesh that has an [meshes.ldp] table: loaded static
    /// transmission error, unloaded TE, secant and tangent mesh stiffness, pairs in contact and
    /// load sharing over the mesh cycle, STE harmonics and a summary, for each load of the
    /// table's analysis.loads_n (LDP's multi-torque analysis).
    Ste {
        /// Case file (TOML).
        case: PathBuf,
        /// Output folder (default: the case's analysis.output_dir, else out/<case-name>).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Natural frequencies, damping ratios, mode character, mode shapes, interference table and
    /// Campbell diagram of the linear model (mesh at its mean stiffness).
    Modes {
        /// Case file (TOML).
        case: PathBuf,
        /// Output folder (default: the case's analysis.output_dir, else out/<case-name>).
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Number of speeds in the Campbell diagram over the case's speed range (2 to 2000).
        #[arg(long, default_value_t = 31, value_parser = clap::value_parser!(u16).range(2..=2000))]
        campbell_points: u16,
        /// Eigen-solver: auto (dense up to 300 dof, sparse beyond), dense or sparse.
        #[arg(long, default_value = "auto", value_parser = ["auto", "dense", "sparse"])]
        solver: String,
        /// Also write report.html: the model drawn, the case data and these modes (docs/report.md).
        #[arg(long)]
        report: bool,
    },
    /// One self-contained HTML page, report.html: the model drawn to scale, the case data as
    /// tables, natural frequencies and interference, the sweep (DSLR, DTE, bearing forces,
    /// stability, convergence) and the STE of every mesh with an [meshes.ldp] table.
    Report {
        /// Case file (TOML).
        case: PathBuf,
        /// Output folder (default: the case's analysis.output_dir, else out/<case-name>).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Dynamic factor K_v by ISO 6336-1 method B beside gearsim's (the largest DSLR of the
    /// computed motion) over the case's speed range, for every mesh with an [meshes.iso6336]
    /// table: dynamic_factor.csv and .svg (docs/dynamic-factor.md).
    #[command(alias = "dynamic-factor")]
    Kv {
        /// Case file (TOML).
        case: PathBuf,
        /// Output folder (default: the case's analysis.output_dir, else out/<case-name>).
        #[arg(short, long)]
        out: Option<PathBuf>,
    },
    /// Time-domain simulation of the same model: steady state at a speed (time histories,
    /// phase plane, Poincare section, spectrum), stepped sweeps, run-up/run-down, bifurcation
    /// diagrams.
    Simulate(cmd_simulate::Args),
    /// Parameter study: a base case and varied fields, a sweep per variant, overlay plots,
    /// a summary table and optional regressions.
    Study(cmd_study::Args),
    /// Tip-relief optimisation against the dynamics: the design variables of an [optimize]
    /// table that minimise max DSLR or DTE over the speed range and a list of loads, beside the
    /// static STE optimum (docs/optimize.md).
    Optimize(cmd_optimize::Args),
}

fn output_dir(loaded: &LoadedCase, out: Option<PathBuf>) -> PathBuf {
    out.or_else(|| loaded.case().analysis.output_dir.clone())
        .unwrap_or_else(|| Path::new("out").join(loaded.name()))
}

/// A run that finished and wrote its results, but with points that have no result (not
/// converged): exit code 2, so that scripts can tell it from success (0) and from an input or
/// run error (1). docs/cli.md lists the codes.
#[derive(Debug)]
pub(crate) struct Incomplete(pub String);

impl std::fmt::Display for Incomplete {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Incomplete {}

/// Stack of the pool's threads (bytes): a Linux main thread's default, 8 MiB.
const MAIN_STACK_BYTES: usize = 8 << 20;

fn main() {
    // Rust ignores SIGPIPE, so `gearsim sweep case.toml | head` made println! panic once
    // `head` had closed the pipe. Restoring the default action ends the process quietly
    // instead, as other command-line tools do; the output folder is committed atomically, so
    // a run stopped this way leaves it as it was.
    #[cfg(unix)]
    // SAFETY: called first thing in main, before any thread exists; SIG_DFL is a valid action.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // No transparent huge pages for this process: mimalloc asks for them on its arenas, and the
    // kernel then zeroes 2 MiB at a time when mimalloc touches arena memory (again), which was
    // 4.5 % of a one-thread two-stage sweep's samples (perf: `clear_page_erms` under
    // `do_huge_pmd_anonymous_page`, from `mi_page_free_list_extend`; the sweep's peak resident
    // set is 35 MB) and 0.7 % with 4 KiB pages. At tens of MB huge pages save little in the TLB.
    #[cfg(target_os = "linux")]
    // SAFETY: prctl with PR_SET_THP_DISABLE takes integer arguments only and changes no memory
    // the program holds; a failure (an old kernel) leaves the default, which is harmless.
    unsafe {
        libc::prctl(libc::PR_SET_THP_DISABLE, 1, 0, 0, 0);
    }
    // Every command's parallel work starts inside rayon's pool (gearsim::parallel): with its
    // threads' stacks as large as a main thread's, since the command now runs on one.
    let _ = rayon::ThreadPoolBuilder::new()
        .stack_size(MAIN_STACK_BYTES)
        .build_global();
    if let Err(e) = gearsim::parallel::in_pool(run) {
        if let Some(i) = e.downcast_ref::<Incomplete>() {
            eprintln!("incomplete: {i}");
            std::process::exit(2);
        }
        let message = format!("{e:#}");
        console::emit_json_error(&message);
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}

/// Take the output folder for a run (before computing: a second run into it is refused
/// at once).
pub(crate) fn begin_output(dir: &Path) -> Result<output::folder::OutputFolder> {
    Ok(output::folder::OutputFolder::begin(dir)?)
}

/// Move a run's staged files into its folder with the manifest; the final paths.
pub(crate) fn commit_output(
    folder: output::folder::OutputFolder,
    command: &str,
    (input, input_text): (&Path, &str),
    complete: bool,
    staged: &[PathBuf],
) -> Result<Vec<PathBuf>> {
    use output::folder::{RunRecord, RunStatus};
    let record = RunRecord {
        command: command.to_string(),
        arguments: std::env::args().collect(),
        input_file: input.to_path_buf(),
        input_text: input_text.to_string(),
    };
    let status = if complete {
        RunStatus::Complete
    } else {
        RunStatus::Incomplete
    };
    Ok(folder.commit(&record, status, staged)?)
}

fn run() -> Result<()> {
    faer::set_global_parallelism(faer::Par::Seq);
    let cli = Cli::parse();
    let name = match &cli.command {
        Command::Simulate(_) => "simulate",
        Command::Study(_) => "study",
        Command::Optimize(_) => "optimize",
        Command::Ste { .. } => "ste",
        Command::Report { .. } => "report",
        Command::Kv { .. } => "kv",
        Command::Sweep { .. } => "sweep",
        Command::Modes { .. } => "modes",
    };
    console::init(
        console::Console {
            quiet: cli.quiet,
            verbose: cli.verbose,
            json: cli.json,
        },
        name,
    );
    match cli.command {
        Command::Simulate(args) => cmd_simulate::run(args),
        Command::Study(args) => cmd_study::run(args),
        Command::Optimize(args) => cmd_optimize::run(args),
        Command::Ste { case, out } => run_ste(&case, out),
        Command::Sweep {
            case,
            out,
            harmonics,
            method,
            sweep,
            stepped,
            confirm,
            speeds,
            report,
        } => run_sweep(
            &case,
            out,
            SweepOverrides {
                harmonics,
                method,
                sweep,
                speeds,
                stepped,
                confirm,
                report,
            },
        ),
        Command::Modes {
            case,
            out,
            campbell_points,
            solver,
            report,
        } => modes(&case, out, campbell_points, &solver, report),
        Command::Report { case, out } => run_report(&case, out),
        Command::Kv { case, out } => cmd_kv::run(&case, out),
    }
}

fn load(path: &Path) -> Result<(LoadedCase, Model)> {
    load_with(path, |_| {})
}

/// The case at `path` with the command line's `edit` of its analysis settings, and its model.
fn load_with(
    path: &Path,
    edit: impl FnOnce(&mut gearsim::case::Analysis),
) -> Result<(LoadedCase, Model)> {
    let loaded = case::load(path)?.edit_analysis(edit)?;
    let model = Model::from_case(&loaded)
        .with_context(|| format!("{}: cannot build the model", path.display()))?;
    Ok((loaded, model))
}

/// Write report.html into `dir` (docs/report.md); its path.
pub(crate) fn write_report(
    dir: &Path,
    input: &gearsim::report::ReportInput<'_>,
) -> Result<PathBuf> {
    let page = gearsim::report::html(input)?;
    let p = dir.join("report.html");
    std::fs::write(&p, page).with_context(|| format!("{}: cannot write", p.display()))?;
    Ok(p)
}

/// `gearsim report`: modes, sweep and load distribution of a case, in one page.
fn run_report(path: &Path, out: Option<PathBuf>) -> Result<()> {
    let (loaded, model) = load(path)?;
    let a = &loaded.case().analysis;
    let dir = output_dir(&loaded, out);
    let folder = begin_output(&dir)?;
    let modes = modal::analyse(&model, a.modes)
        .with_context(|| format!("{}: modal analysis failed", path.display()))?;
    let opts = gearsim::sweep::SweepOptions::from_analysis(a);
    let bar = console::progress_bar(
        (opts.speeds_rpm.len() * opts.directions.len()) as u64,
        "speed points",
    );
    let start = std::time::Instant::now();
    let sweep = gearsim::sweep::run_with_progress(&model, &opts, &|| bar.inc(1))
        .with_context(|| format!("{}: sweep failed", path.display()))?;
    bar.finish_and_clear();
    let elapsed = start.elapsed().as_secs_f64();
    let mut ldp = Vec::new();
    for (i, mesh) in loaded.case().meshes.iter().enumerate() {
        if mesh.ldp.is_some() {
            let input = gearsim::model::resolved_ldp_input(&loaded, i)
                .with_context(|| format!("{}", path.display()))?;
            let r = gearsim::ldp::analyze(&input)
                .with_context(|| format!("{}: meshes[{i}].ldp", path.display()))?;
            ldp.push((mesh.name.clone(), r));
        }
    }
    let input = gearsim::report::ReportInput {
        modes: Some(&modes),
        sweep: Some(&sweep),
        sweep_time_s: Some(elapsed),
        ldp: &ldp,
        ..gearsim::report::ReportInput::new(&loaded, &model)
    };
    let file = write_report(folder.path(), &input)?;
    let records: Vec<BranchRecords> = sweep.branches.iter().map(|b| b.records()).collect();
    let failed = sweep_failures(&records);
    let files = commit_output(
        folder,
        "report",
        (path, loaded.text()),
        failed.is_none(),
        &[file],
    )?;
    say!("{}", model.title);
    say!(
        "{} mode(s), {} speed points x {} branch(es) in {elapsed:.3} s, {} load-distribution analysis(es)",
        modes.modes.len(),
        opts.speeds_rpm.len(),
        records.len(),
        ldp.len()
    );
    for f in &files {
        say!("wrote {}", f.display());
    }
    let incomplete = failed
        .as_ref()
        .map(|why| format!("{}: {why}", path.display()));
    let mut json = console::json_head(
        &loaded.name(),
        path,
        &dir,
        &files,
        elapsed,
        incomplete.as_deref(),
    );
    json.insert("branches".into(), sweep_branches_json(&sweep, &records));
    console::emit_json(json.into());
    match failed {
        Some(why) => Err(Incomplete(format!("{}: {why}", path.display())).into()),
        None => Ok(()),
    }
}

fn modes(
    path: &Path,
    out: Option<PathBuf>,
    campbell_points: u16,
    solver: &str,
    report: bool,
) -> Result<()> {
    let (loaded, model) = load(path)?;
    let a = &loaded.case().analysis;
    let solver = match solver {
        "dense" => modal::Solver::Dense,
        "sparse" => modal::Solver::Sparse,
        _ => modal::Solver::Auto,
    };
    detail!(
        "  settings: {} modes, solver {solver:?}, {} dof, Campbell at {campbell_points} speeds {:.0}-{:.0} rpm",
        a.modes,
        model.dof_count(),
        a.speed_start_rpm,
        a.speed_stop_rpm
    );
    let start = std::time::Instant::now();
    let result = modal::analyse_with(&model, a.modes, solver)?;
    let modes_s = start.elapsed().as_secs_f64();
    let n = usize::from(campbell_points.max(2));
    let speeds: Vec<f64> = (0..n)
        .map(|i| {
            a.speed_start_rpm + (a.speed_stop_rpm - a.speed_start_rpm) * i as f64 / (n - 1) as f64
        })
        .collect();
    let dir = output_dir(&loaded, out);
    let folder = begin_output(&dir)?;
    let bar = console::progress_bar(n as u64, "Campbell speeds");
    let campbell = modal::campbell_with_progress(&model, &speeds, a.modes, solver, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let solve_s = start.elapsed().as_secs_f64();
    let mut files = output::modes::write_modes(folder.path(), &model, &result, &campbell)?;
    if report {
        let input = gearsim::report::ReportInput {
            modes: Some(&result),
            ..gearsim::report::ReportInput::new(&loaded, &model)
        };
        files.push(write_report(folder.path(), &input)?);
    }
    let files = commit_output(folder, "modes", (path, loaded.text()), true, &files)?;
    say!("{}", model.title);
    say!(
        "{} dof, {} rigid-body mode(s):",
        model.dof_count(),
        result.rigid_modes.len()
    );
    for r in &result.rigid_modes {
        say!("  rigid: {}", r.description);
    }
    say!(" mode  frequency_hz  damping  character                   torsion lateral  axial   mesh");
    for m in &result.modes {
        say!(
            "{:5}  {:12.2}  {:7.4}  {:26}  {:6.3}  {:6.3} {:6.3} {:6.3}",
            m.number,
            m.frequency_hz,
            m.damping_ratio,
            m.energy.character(),
            m.energy.torsion,
            m.energy.lateral,
            m.energy.axial,
            m.energy.mesh
        );
    }
    detail!(
        "  timings: modes {modes_s:.3} s, Campbell {:.3} s",
        solve_s - modes_s
    );
    say!("wrote {} files to {}", files.len(), dir.display());
    let mut json = console::json_head(&loaded.name(), path, &dir, &files, solve_s, None);
    json.insert("dof".into(), model.dof_count().into());
    json.insert(
        "rigid_modes".into(),
        result
            .rigid_modes
            .iter()
            .map(|r| r.description.clone())
            .collect::<Vec<_>>()
            .into(),
    );
    json.insert(
        "modes".into(),
        result
            .modes
            .iter()
            .map(|m| {
                serde_json::json!({
                    "number": m.number,
                    "frequency_hz": m.frequency_hz,
                    "damping_ratio": m.damping_ratio,
                    "character": m.energy.character(),
                    "energy_share": {
                        "torsion": m.energy.torsion,
                        "lateral": m.energy.lateral,
                        "axial": m.energy.axial,
                        "mesh": m.energy.mesh,
                    },
                })
            })
            .collect::<Vec<_>>()
            .into(),
    );
    json.insert("campbell_speeds".into(), n.into());
    console::emit_json(json.into());
    Ok(())
}

/// The options of `gearsim sweep` that change the case's analysis.
struct SweepOverrides {
    harmonics: Option<usize>,
    method: Option<String>,
    sweep: Option<String>,
    speeds: Option<String>,
    stepped: bool,
    confirm: bool,
    report: bool,
}

fn run_sweep(path: &Path, out: Option<PathBuf>, o: SweepOverrides) -> Result<()> {
    use gearsim::case::{Method, SweepDirection};
    let t_load = std::time::Instant::now();
    // Parsed before the case is read: a bad range is the option's error, whatever the case.
    let speeds = match &o.speeds {
        Some(t) => Some(console::parse_speed_range(
            "--speeds",
            t,
            gearsim::case::MAX_SPEED_POINTS,
        )?),
        None => None,
    };
    let (loaded, model) = load_with(path, |a| {
        if let Some(h) = o.harmonics {
            a.harmonics = h;
        }
        match o.method.as_deref() {
            Some("newton") => a.method = Method::Newton,
            Some("describing-function") => a.method = Method::DescribingFunction,
            _ => {}
        }
        match o.sweep.as_deref() {
            Some("forward") => a.sweep = SweepDirection::Forward,
            Some("backward") => a.sweep = SweepDirection::Backward,
            Some("both") => a.sweep = SweepDirection::Both,
            Some("independent") => a.sweep = SweepDirection::Independent,
            _ => {}
        }
        if o.stepped {
            a.continuation.enabled = false;
        }
        if let Some(v) = &speeds {
            a.use_speed_grid(v);
        }
    })?;
    let mut opts = gearsim::sweep::SweepOptions::from_analysis(&loaded.case().analysis);
    if let Some(v) = speeds {
        opts.speeds_rpm = v;
    }
    let load_s = t_load.elapsed().as_secs_f64();
    print_sweep_settings(&loaded.case().analysis, &opts);
    let dir = output_dir(&loaded, out);
    let folder = begin_output(&dir)?;
    let points = opts.speeds_rpm.len() * opts.directions.len();
    let bar = console::progress_bar(points as u64, "speed points");
    let start = std::time::Instant::now();
    let failed_sweep = || format!("{}: sweep failed", path.display());
    // --confirm and --report read every point after the sweep: they keep the whole result.
    // Otherwise the points stream to the writers as they are made, and only their records
    // stay (docs/sweep.md, "Memory of long sweeps").
    let (result, records, elapsed, t_write, files) = if o.confirm || o.report {
        let result = gearsim::sweep::run_with_progress(&model, &opts, &|| bar.inc(1))
            .with_context(failed_sweep)?;
        bar.finish_and_clear();
        let elapsed = start.elapsed();
        let t_write = std::time::Instant::now();
        let files = output::sweep::write_sweep(folder.path(), &result)?;
        let records: Vec<BranchRecords> = result.branches.iter().map(|b| b.records()).collect();
        (result, records, elapsed, t_write, files)
    } else {
        let branches: Vec<(gearsim::sweep::Direction, usize)> =
            gearsim::sweep::branch_directions(&model, &opts)
                .into_iter()
                .map(|d| (d, opts.speeds_rpm.len()))
                .collect();
        let writer = output::sweep::SweepWriter::new(
            folder.path(),
            output::sweep::SweepLayout::of_model(&model, 0),
            &branches,
        );
        let streamed = gearsim::sweep::run_streamed(&model, &opts, &|| bar.inc(1), &writer)
            .with_context(failed_sweep)?;
        bar.finish_and_clear();
        // The sweep's time includes writing its rows.
        let elapsed = start.elapsed();
        let t_write = std::time::Instant::now();
        let files = writer.finish(&streamed.result)?;
        (streamed.result, streamed.branches, elapsed, t_write, files)
    };
    say!("{}", model.title);
    say!(
        "{} speed points x {} branch(es), {} harmonics of the fundamental, solved in {:.3} s",
        opts.speeds_rpm.len(),
        records.len(),
        result.harmonics,
        elapsed.as_secs_f64()
    );
    print_mesh_phasing(&model);
    print_sweep_summary(&result, &records);
    let mut files = files;
    let mut confirmation = serde_json::Value::Null;
    if o.confirm {
        let found = gearsim::sweep::confirm::confirm(
            &model,
            &result,
            loaded.case().analysis.continuation.max_period,
        )
        .with_context(|| {
            format!(
                "{}: confirmation by time integration failed",
                path.display()
            )
        })?;
        let agree = found.iter().filter(|c| c.agree).count();
        confirmation = serde_json::json!({ "points": found.len(), "agree": agree });
        say!(
            "  confirmed by time integration: {agree} of {} point(s) agree (confirmation.csv)",
            found.len()
        );
        // DSLR maxima per mesh, named when there are several.
        let dslr = |values: &[f64]| -> String {
            match &result.mesh_names[..] {
                [_] => format!("{:.3}", values.first().copied().unwrap_or(f64::NAN)),
                names => names
                    .iter()
                    .zip(values)
                    .map(|(m, d)| format!("{m} {d:.3}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            }
        };
        for c in found.iter().filter(|c| !c.agree) {
            say!(
                "    {} sweep at {:.0} rpm: sweep {} (period {:?}, DSLR {}), integration {} (DSLR {})",
                c.direction.name(),
                c.speed_rpm,
                c.status.name(),
                c.period,
                dslr(&c.sweep_dslr_max),
                c.periodicity,
                dslr(&c.dslr_max)
            );
        }
        files.push(output::sweep::write_confirmation(
            folder.path(),
            &result.mesh_names,
            &found,
        )?);
    }
    if o.report {
        let input = gearsim::report::ReportInput {
            sweep: Some(&result),
            sweep_time_s: Some(elapsed.as_secs_f64()),
            ..gearsim::report::ReportInput::new(&loaded, &model)
        };
        files.push(write_report(folder.path(), &input)?);
    }
    let failed = sweep_failures(&records);
    let files = commit_output(
        folder,
        "sweep",
        (path, loaded.text()),
        failed.is_none(),
        &files,
    )?;
    detail!(
        "  timings: case and model {load_s:.3} s, sweep {:.3} s, writing {:.3} s",
        elapsed.as_secs_f64(),
        t_write.elapsed().as_secs_f64()
    );
    say!("wrote {} files to {}", files.len(), dir.display());
    let failed = failed.map(|why| format!("{}: {why}", path.display()));
    let mut json = console::json_head(
        &loaded.name(),
        path,
        &dir,
        &files,
        elapsed.as_secs_f64(),
        failed.as_deref(),
    );
    json.insert("harmonics".into(), result.harmonics.into());
    json.insert("speed_points".into(), opts.speeds_rpm.len().into());
    json.insert("branches".into(), sweep_branches_json(&result, &records));
    json.insert(
        "folds_disagreeing".into(),
        result
            .bifurcations
            .iter()
            .filter_map(|b| {
                let (re, im) = b.doubtful_multiplier()?;
                Some(serde_json::json!({
                    "curve": b.curve,
                    "period": b.period,
                    "speed_rpm": b.speed_rpm,
                    "multiplier_re": re,
                    "multiplier_im": im,
                }))
            })
            .collect::<Vec<_>>()
            .into(),
    );
    if !confirmation.is_null() {
        json.insert("confirmation".into(), confirmation);
    }
    console::emit_json(json.into());
    match failed {
        Some(why) => Err(Incomplete(why).into()),
        None => Ok(()),
    }
}

/// The solver settings of a sweep (--verbose).
fn print_sweep_settings(a: &gearsim::case::Analysis, opts: &gearsim::sweep::SweepOptions) {
    let first = opts.speeds_rpm.first().copied().unwrap_or(f64::NAN);
    let last = opts.speeds_rpm.last().copied().unwrap_or(f64::NAN);
    detail!(
        "  settings: {} speeds {first:.1}-{last:.1} rpm, directions {}, method {:?}, {} harmonics, tolerance {:.1e}, at most {} iterations, time samples {} (0: automatic), {}",
        opts.speeds_rpm.len(),
        opts.directions
            .iter()
            .map(|d| d.name())
            .collect::<Vec<_>>()
            .join("+"),
        a.method,
        a.harmonics,
        a.tolerance,
        a.max_iterations,
        a.time_samples,
        if opts.continuation.enabled {
            "arclength continuation"
        } else {
            "stepped sweep"
        }
    );
}

/// Per branch of a sweep: the point counts by status and per mesh the largest DSLR and its
/// speed (docs/cli.md, "JSON summary").
fn sweep_branches_json(
    result: &gearsim::sweep::SweepResult,
    records: &[BranchRecords],
) -> serde_json::Value {
    use gearsim::sweep::PointStatus;
    let branches: Vec<serde_json::Value> = records
        .iter()
        .map(|b| {
            let count = |st: PointStatus| b.points.iter().filter(|p| p.status == st).count();
            let meshes: Vec<serde_json::Value> = result
                .mesh_names
                .iter()
                .enumerate()
                .map(|(j, m)| {
                    let (speed, dslr) = b.max_dslr(j).unwrap_or((f64::NAN, f64::NAN));
                    serde_json::json!({
                        "mesh": m,
                        "max_dslr": dslr,
                        "max_dslr_speed_rpm": speed,
                    })
                })
                .collect();
            serde_json::json!({
                "direction": b.direction.name(),
                "points": b.points.len(),
                "converged": count(PointStatus::Converged),
                "not_converged": count(PointStatus::NotConverged),
                "unstable": count(PointStatus::Unstable),
                "not_periodic": count(PointStatus::NotPeriodic),
                "meshes": meshes,
            })
        })
        .collect();
    branches.into()
}

/// What a sweep left without a result, and what to try (None: every point has one).
fn sweep_failures(records: &[BranchRecords]) -> Option<String> {
    use gearsim::sweep::PointStatus;
    let all: usize = records.iter().map(|b| b.points.len()).sum();
    let failed: usize = records
        .iter()
        .flat_map(|b| &b.points)
        .filter(|p| p.status == PointStatus::NotConverged)
        .count();
    if failed == 0 {
        return None;
    }
    let hint = "try a smaller analysis.speed_step_rpm, more analysis.max_iterations, a looser \
        analysis.tolerance, or check the mesh (backlash, stiffness, STE) against the static \
        deflection W / k";
    Some(if failed == all {
        format!("no speed point converged ({all} tried); {hint}")
    } else {
        format!("{failed} of {all} speed points did not converge (status not_converged in dslr.csv); {hint}")
    })
}

/// Why a point has no result, in words (--verbose).
fn failure_reason(reason: &gearsim::sweep::PointFailure) -> &'static str {
    use gearsim::hb::NotConvergedReason as R;
    use gearsim::sweep::PointFailure as F;
    match reason {
        F::Solver(R::MaxIterations) => "iteration limit reached before the tolerance",
        F::Solver(R::Stalled) => "Newton stalled: the residual did not halve",
        F::Solver(R::LineSearchFailed) => "no step reduced the residual",
        F::Solver(R::NonFinite) => "the residual became NaN or infinite",
        F::Solver(R::Diverged) => "the describing-function iteration diverged",
        F::Solver(R::SingularSystem) => "singular system",
        F::NoSteadyState => "no solution to follow and the time integration gave nothing",
        F::NoCurve => "no harmonic-balance solution to start a curve from",
    }
}

/// Speeds as compact ranges of consecutive grid points: "1300-1450, 2000 rpm".
fn speed_ranges(all: &[f64], picked: &[f64]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < all.len() {
        if !picked.contains(&all[i]) {
            i += 1;
            continue;
        }
        let start = all[i];
        while i + 1 < all.len() && picked.contains(&all[i + 1]) {
            i += 1;
        }
        parts.push(if all[i] == start {
            format!("{start:.0}")
        } else {
            format!("{start:.0}-{:.0}", all[i])
        });
        i += 1;
    }
    format!("{} rpm", parts.join(", "))
}

/// What a sweep found, in a few lines: the traced curves and bifurcations, and per sweep
/// direction the peak DSLR, the jumps, the periods and anything not converged.
fn print_sweep_summary(result: &gearsim::sweep::SweepResult, records: &[BranchRecords]) {
    use gearsim::sweep::PointStatus;
    if let Some(s) = &result.stability_model {
        say!(
            "  stability: {} on {} elastic mode(s) (up to {:.0} Hz) and {} static correction(s); {} weakly coupled mode(s) left out",
            s.method,
            s.modes_kept,
            s.kept_frequencies_hz.last().copied().unwrap_or(0.0),
            s.attachments,
            s.modes_left_out
        );
    }
    if !result.curves.is_empty() {
        let mut periods: Vec<usize> = result.curves.iter().map(|c| c.period).collect();
        periods.sort_unstable();
        periods.dedup();
        say!(
            "  traced {} solution curve(s) (period {}) through {} points",
            result.curves.len(),
            periods
                .iter()
                .map(|p| p.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            result.curves.iter().map(|c| c.points.len()).sum::<usize>()
        );
        if !result.bifurcations.is_empty() {
            let list: Vec<String> = result
                .bifurcations
                .iter()
                .map(|b| {
                    format!(
                        "{} {:.1} rpm (period {})",
                        b.kind.name().replace('_', " "),
                        b.speed_rpm,
                        b.period
                    )
                })
                .collect();
            say!("  bifurcations: {}", list.join("; "));
        }
        let doubtful: Vec<String> = result
            .bifurcations
            .iter()
            .filter_map(|b| {
                let (re, im) = b.doubtful_multiplier()?;
                Some(if im == 0.0 {
                    format!("{:.1} rpm: {re:.3}", b.speed_rpm)
                } else {
                    format!("{:.1} rpm: {re:.3}{im:+.3}i", b.speed_rpm)
                })
            })
            .collect();
        if !doubtful.is_empty() {
            say!(
                "  check: at {} fold(s) the Floquet multiplier nearest +1 is far from it ({}): the harmonic balance and the stability analysis disagree there, most often a balance short of harmonics; compare with more (--harmonics)",
                doubtful.len(),
                doubtful.join("; ")
            );
        }
    }
    for b in records {
        let name = b.direction.name();
        let speeds: Vec<f64> = b.points.iter().map(|p| p.speed_rpm).collect();
        for (j, m) in result.mesh_names.iter().enumerate() {
            match b.max_dslr(j) {
                Some((speed, dslr)) => {
                    say!("  {name} sweep, mesh {m}: max DSLR {dslr:.3} at {speed:.0} rpm")
                }
                None => say!("  {name} sweep, mesh {m}: no point with a result"),
            }
        }
        // Bearings in radial clearance: where the journal leaves the race, and its largest
        // radial force.
        for (bi, bearing) in result.bearing_names.iter().enumerate() {
            let contact: Vec<(f64, gearsim::sweep::ClearancePoint)> = b
                .points
                .iter()
                .filter_map(|p| {
                    let (_, c) = p.clearance.iter().find(|(i, _)| *i == bi)?;
                    Some((p.speed_rpm, *c))
                })
                .collect();
            if contact.is_empty() {
                continue;
            }
            let (least_speed, least) = contact.iter().map(|(s, c)| (*s, c.contact_fraction)).fold(
                (f64::NAN, f64::INFINITY),
                |a, x| if x.1 < a.1 { x } else { a },
            );
            let (force_speed, force) = contact
                .iter()
                .map(|(s, c)| (*s, c.max_radial_force_n))
                .fold(
                    (f64::NAN, f64::NEG_INFINITY),
                    |a, x| if x.1 > a.1 { x } else { a },
                );
            let lost = contact
                .iter()
                .filter(|(_, c)| c.contact_fraction < 1.0)
                .count();
            say!(
                "  {name} sweep, bearing {bearing} (clearance): journal leaves the race at {lost} of {} speeds, least contact {:.0} % of the period at {least_speed:.0} rpm; max radial force {force:.1} N at {force_speed:.0} rpm",
                contact.len(),
                100.0 * least
            );
        }
        for jmp in result.jumps.iter().filter(|j| j.direction == b.direction) {
            let to = match jmp.jump.to_curve {
                Some(c) => format!("curve {c}"),
                None => "no stable periodic motion".to_string(),
            };
            say!(
                "  {name} sweep: jump at {:.1} rpm ({}) to {} at {:.0} rpm",
                jmp.jump.from_speed_rpm,
                jmp.jump.cause.replace('_', " "),
                to,
                jmp.jump.to_speed_rpm
            );
        }
        let mut periods: Vec<usize> = b
            .points
            .iter()
            .filter_map(|p| p.period)
            .filter(|&n| n > 1)
            .collect();
        periods.sort_unstable();
        periods.dedup();
        for n in periods {
            let at: Vec<f64> = b
                .points
                .iter()
                .filter(|p| p.period == Some(n))
                .map(|p| p.speed_rpm)
                .collect();
            say!(
                "  {name} sweep: period-{n} motion at {}",
                speed_ranges(&speeds, &at)
            );
        }
        let with = |st: PointStatus| -> Vec<f64> {
            b.points
                .iter()
                .filter(|p| p.status == st)
                .map(|p| p.speed_rpm)
                .collect()
        };
        let unstable = with(PointStatus::NotConverged);
        let chaotic = with(PointStatus::NotPeriodic);
        let flagged = with(PointStatus::Unstable);
        if !chaotic.is_empty() {
            say!(
                "  {name} sweep: NO stable periodic motion at {} (time integration; marked not_periodic)",
                speed_ranges(&speeds, &chaotic)
            );
        }
        if !flagged.is_empty() {
            say!(
                "  {name} sweep: UNSTABLE solutions at {} (marked unstable)",
                speed_ranges(&speeds, &flagged)
            );
        }
        if unstable.is_empty() && chaotic.is_empty() && flagged.is_empty() {
            if result.mesh_names.is_empty() {
                // A plain rotor: the linear response, solved directly, has no Floquet verdict.
                say!("  {name} sweep: every point solved (linear response; its stability is that of the damped modes, see gearsim modes)");
            } else {
                say!("  {name} sweep: every point converged and stable");
            }
        } else if !unstable.is_empty() {
            say!(
                "  {name} sweep: {} point(s) did NOT converge (marked not_converged in the CSV files): {}",
                unstable.len(),
                speed_ranges(&speeds, &unstable)
            );
        }
        for p in &b.points {
            if let Some(reason) = &p.failure {
                detail!(
                    "    {name} sweep at {:.1} rpm: not converged ({}), {} iterations, relative residual {:.2e}",
                    p.speed_rpm,
                    failure_reason(reason),
                    p.iterations,
                    p.relative_residual
                );
            }
        }
    }
}

/// Print the largest DSLR of a branch and its speed from (speed_rpm, dslr_max) pairs of the
/// points that have values (converged, or integrated).
fn print_max_dslr(direction: &str, mesh: &str, points: impl Iterator<Item = (f64, f64)>) {
    let best = points.fold(
        (f64::NAN, f64::NEG_INFINITY),
        |a, x| if x.1 > a.1 { x } else { a },
    );
    if best.1.is_finite() {
        say!(
            "  {direction} sweep, mesh {mesh}: max DSLR {:.3} at {:.0} rpm",
            best.1,
            best.0
        );
    } else {
        say!("  {direction} sweep, mesh {mesh}: no point with a result");
    }
}

fn run_ste(path: &Path, out: Option<PathBuf>) -> Result<()> {
    let start = std::time::Instant::now();
    let loaded = case::load(path)?;
    if loaded.case().meshes.is_empty() {
        anyhow::bail!(
            "{}: the case has no gear mesh (a plain rotor), so there is no load distribution to analyse; use gearsim modes or sweep",
            path.display()
        );
    }
    let mut meshes_json = Vec::new();
    let dir = output_dir(&loaded, out);
    let folder = begin_output(&dir)?;
    let mut staged = Vec::new();
    let mut any = false;
    for (i, mesh) in loaded.case().meshes.iter().enumerate() {
        let Some(given) = &mesh.ldp else { continue };
        any = true;
        let input = gearsim::model::resolved_ldp_input(&loaded, i)
            .with_context(|| format!("{}", path.display()))?;
        let result = gearsim::ldp::analyze(&input)
            .with_context(|| format!("{}: meshes[{i}].ldp", path.display()))?;
        let mut files = output::ste::write_ste(folder.path(), &mesh.name, &result)?;
        say!("mesh {}:", mesh.name);
        let mut support_json = None;
        if let (SystemDeflection::Fe, SystemDeflection::Compliance(s)) =
            (&given.system_deflection, &input.system_deflection)
        {
            let b = input.pinion.face_width_m.min(input.gear.face_width_m);
            say!(
                "  support compliance from the FE model: S00 {:.4e} m/N, S01 {:.4e} rad/N, S11 {:.4e} rad/(N m); misalignment {:.4e} m/N over b = {:.4} m",
                s.approach_per_force_m_per_n,
                s.tilt_per_force_rad_per_n,
                s.tilt_per_moment_rad_per_n_m,
                s.tilt_per_force_rad_per_n * b,
                b
            );
            files.push(output::support::write_support(
                folder.path(),
                &mesh.name,
                s,
                b,
            )?);
            support_json = Some(serde_json::json!({
                "s00_m_per_n": s.approach_per_force_m_per_n,
                "s01_rad_per_n": s.tilt_per_force_rad_per_n,
                "s11_rad_per_n_m": s.tilt_per_moment_rad_per_n_m,
            }));
        }
        say!("  load_n  ste_p-p_m    mean_stiffness_n_per_m  contact_ratio  operating_pressure_angle_deg");
        for lc in &result.load_cases {
            let s = &lc.summary;
            say!(
                "  {:6.0}  {:.4e}  {:.4e}              {:.4}         {:.3}",
                s.load_n,
                s.ste_peak_to_peak_m,
                s.mean_mesh_stiffness_secant_n_per_m,
                s.contact_ratio,
                s.operating_pressure_angle_rad.to_degrees()
            );
        }
        // System deflection or body wind-up on: what it did to the face load and the mesh.
        if result
            .load_cases
            .iter()
            .any(|lc| lc.summary.rigid_support.is_some())
        {
            say!("  load_n  K_Hbeta_max  K_Hbeta_mean  misalignment_m  load_centre_m  stiffness_rigid_supports_n_per_m");
            for lc in &result.load_cases {
                let s = &lc.summary;
                if let Some(r) = &s.rigid_support {
                    say!(
                        "  {:6.0}  {:.4}       {:.4}        {:.4e}      {:+.4e}    {:.4e}",
                        s.load_n,
                        s.max_face_load_factor,
                        s.mean_face_load_factor,
                        s.mean_deflection_misalignment_m,
                        s.mean_load_centre_m,
                        r.mean_mesh_stiffness_secant_n_per_m
                    );
                }
            }
        }
        let mut entry = serde_json::json!({
            "mesh": mesh.name,
            "load_cases": result.load_cases.iter().map(|lc| {
                let s = &lc.summary;
                let mut case = serde_json::json!({
                    "load_n": s.load_n,
                    "ste_peak_to_peak_m": s.ste_peak_to_peak_m,
                    "mean_mesh_stiffness_n_per_m": s.mean_mesh_stiffness_secant_n_per_m,
                    "contact_ratio": s.contact_ratio,
                    "operating_pressure_angle_deg": s.operating_pressure_angle_rad.to_degrees(),
                });
                if let Some(r) = &s.rigid_support {
                    case["max_face_load_factor"] = s.max_face_load_factor.into();
                    case["mean_face_load_factor"] = s.mean_face_load_factor.into();
                    case["mean_deflection_misalignment_m"] = s.mean_deflection_misalignment_m.into();
                    case["mean_load_centre_m"] = s.mean_load_centre_m.into();
                    case["rigid_support_mean_mesh_stiffness_n_per_m"] =
                        r.mean_mesh_stiffness_secant_n_per_m.into();
                }
                case
            }).collect::<Vec<_>>(),
        });
        if let Some(support) = support_json {
            entry["support_compliance"] = support;
        }
        meshes_json.push(entry);
        staged.extend(files);
    }
    if !any {
        anyhow::bail!(
            "{}: no mesh has an [meshes.ldp] table, so there is no gear geometry to analyse (see docs/ldp.md)",
            path.display()
        );
    }
    let files = commit_output(folder, "ste", (path, loaded.text()), true, &staged)?;
    say!("wrote {} files to {}", files.len(), dir.display());
    let mut json = console::json_head(
        &loaded.name(),
        path,
        &dir,
        &files,
        start.elapsed().as_secs_f64(),
        None,
    );
    json.insert("meshes".into(), meshes_json.into());
    console::emit_json(json.into());
    Ok(())
}

/// The meshes' phasing (docs/case-format.md, "Mesh phasing"), for a case with several meshes;
/// a single mesh has no phase to report.
fn print_mesh_phasing(model: &gearsim::model::Model) {
    if model.meshes.len() < 2 {
        return;
    }
    use gearsim::mesh::phasing::PhaseSource;
    let list: Vec<String> = model
        .meshes
        .iter()
        .map(|m| {
            let source = match m.mesh_phase_source {
                PhaseSource::Given => "given".to_string(),
                PhaseSource::Geometry { from } => {
                    format!("from the layout, after \"{}\"", model.meshes[from].name)
                }
                PhaseSource::Undetermined => "no earlier mesh shares a gear with it".to_string(),
            };
            format!("{} {:.4} ({source})", m.name, m.mesh_phase)
        })
        .collect();
    say!("  mesh phasing (delay in mesh cycles): {}", list.join(", "));
}
