//! The analyses of one case, as the commands of src/bin run them: model, analysis, the
//! library's writers into an output folder (with its manifest), and the CSV tables read back.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use gearsim::case::LoadedCase;
use gearsim::model::Model;
use gearsim::output::folder::{OutputFolder, RunRecord, RunStatus};
use gearsim::sim::analysis::{self, SimOptions};
use gearsim::sim::model::Hysteresis;
use gearsim::sweep::{Direction, PointStatus, SweepOptions};
use gearsim::{modal, output};

use crate::convert::{columns_to_py, read_columns, Columns};
use crate::{guarded, Failure, NativeCase};

/// What a run wrote and found, handed to Python as a dict.
pub struct Output {
    /// The output folder.
    pub dir: PathBuf,
    /// Every file written (CSV, SVG, the manifest).
    pub files: Vec<PathBuf>,
    /// False when points have no result (the command's exit code 2).
    pub complete: bool,
    /// What is missing, when not complete.
    pub note: Option<String>,
    /// The CSV files, by their path in the folder without `.csv` (`dslr`, `ste_test_pair`).
    pub tables: Vec<(String, Columns)>,
    /// Numbers straight from the typed results (not through a file).
    pub summary: Vec<(&'static str, Summary)>,
}

/// A value of [`Output::summary`].
pub enum Summary {
    Numbers(Vec<f64>),
    Texts(Vec<String>),
    Count(usize),
}

impl Output {
    pub fn to_py<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("dir", &self.dir)?;
        d.set_item("files", &self.files)?;
        d.set_item("complete", self.complete)?;
        d.set_item("note", &self.note)?;
        let tables = PyDict::new(py);
        for (name, t) in &self.tables {
            tables.set_item(name, columns_to_py(py, t)?)?;
        }
        d.set_item("tables", tables)?;
        let summary = PyDict::new(py);
        for (k, v) in &self.summary {
            match v {
                Summary::Numbers(x) => summary.set_item(k, PyList::new(py, x)?)?,
                Summary::Texts(x) => summary.set_item(k, PyList::new(py, x)?)?,
                Summary::Count(n) => summary.set_item(k, n)?,
            }
        }
        d.set_item("summary", summary)?;
        Ok(d)
    }
}

/// What a job's body produced in the staging folder.
pub struct Written {
    pub files: Vec<PathBuf>,
    pub note: Option<String>,
    pub summary: Vec<(&'static str, Summary)>,
}

impl Written {
    pub fn complete(files: Vec<PathBuf>) -> Written {
        Written {
            files,
            note: None,
            summary: Vec::new(),
        }
    }
}

/// A library error as a run failure, with what was being done.
pub fn run_err<E: std::fmt::Display>(context: &str) -> impl Fn(E) -> Failure + '_ {
    move |e| Failure::Run(format!("{context}: {e}"))
}

/// Take `out` as an output folder, run `body` into its staging folder, commit the files with
/// `manifest_<command>.toml` and read the CSV files back.
pub fn in_folder(
    command: &str,
    out: &Path,
    (input, input_text): (&Path, String),
    body: impl FnOnce(&Path) -> Result<Written, Failure>,
) -> Result<Output, Failure> {
    guarded(command, || {
        let folder = OutputFolder::begin(out).map_err(run_err(&out.display().to_string()))?;
        let written = body(folder.path())?;
        let record = RunRecord {
            command: command.to_string(),
            arguments: vec![
                "python".into(),
                format!("gearsim.{command}"),
                input.display().to_string(),
            ],
            input_file: input.to_path_buf(),
            input_text,
        };
        let status = match written.note {
            None => RunStatus::Complete,
            Some(_) => RunStatus::Incomplete,
        };
        let files = folder
            .commit(&record, status, &written.files)
            .map_err(run_err(&out.display().to_string()))?;
        let mut tables = Vec::new();
        for f in &files {
            if f.extension().is_some_and(|e| e == "csv") {
                let name = f
                    .strip_prefix(out)
                    .unwrap_or(f)
                    .with_extension("")
                    .to_string_lossy()
                    .replace('\\', "/");
                tables.push((name, read_columns(f).map_err(run_err("reading back"))?));
            }
        }
        Ok(Output {
            dir: out.to_path_buf(),
            files,
            complete: written.note.is_none(),
            note: written.note,
            tables,
            summary: written.summary,
        })
    })
}

fn model_of(loaded: &LoadedCase) -> Result<Model, Failure> {
    Model::from_case(loaded).map_err(|e| {
        Failure::Run(format!(
            "{}: cannot build the model: {e}",
            loaded.path().display()
        ))
    })
}

fn input_of(case: &NativeCase) -> (&Path, String) {
    (case.loaded().path(), case.text())
}

pub fn modal_solver(name: &str) -> PyResult<modal::Solver> {
    match name {
        "auto" => Ok(modal::Solver::Auto),
        "dense" => Ok(modal::Solver::Dense),
        "sparse" => Ok(modal::Solver::Sparse),
        other => Err(PyValueError::new_err(format!(
            "solver {other:?}: expected \"auto\", \"dense\" or \"sparse\""
        ))),
    }
}

pub fn hysteresis(name: &str) -> PyResult<Hysteresis> {
    match name {
        "modal" => Ok(Hysteresis::EquivalentViscousPerMode),
        "viscous" => Ok(Hysteresis::EquivalentViscousAtMeshFrequency),
        "reject" => Ok(Hysteresis::Reject),
        other => Err(PyValueError::new_err(format!(
            "hysteresis {other:?}: expected \"modal\", \"viscous\" or \"reject\""
        ))),
    }
}

/// `gearsim modes`.
pub fn modes(
    case: &NativeCase,
    out: &Path,
    campbell_points: usize,
    solver: modal::Solver,
) -> Result<Output, Failure> {
    let loaded = case.loaded();
    let path = loaded.path().display().to_string();
    if !(2..=2000).contains(&campbell_points) {
        return Err(Failure::Run(format!(
            "campbell_points {campbell_points}: must be 2 to 2000"
        )));
    }
    in_folder("modes", out, input_of(case), |dir| {
        let model = model_of(loaded)?;
        let a = &loaded.case().analysis;
        let result = modal::analyse_with(&model, a.modes, solver).map_err(run_err(&path))?;
        let n = campbell_points;
        let speeds: Vec<f64> = (0..n)
            .map(|i| {
                a.speed_start_rpm
                    + (a.speed_stop_rpm - a.speed_start_rpm) * i as f64 / (n - 1) as f64
            })
            .collect();
        let campbell = modal::campbell_with_progress(&model, &speeds, a.modes, solver, &|| {})
            .map_err(run_err(&path))?;
        let files =
            output::modes::write_modes(dir, &model, &result, &campbell).map_err(run_err(&path))?;
        let mut w = Written::complete(files);
        w.summary = vec![
            ("dof", Summary::Count(model.dof_count())),
            (
                "frequencies_hz",
                Summary::Numbers(result.modes.iter().map(|m| m.frequency_hz).collect()),
            ),
            (
                "damping_ratios",
                Summary::Numbers(result.modes.iter().map(|m| m.damping_ratio).collect()),
            ),
            (
                "characters",
                Summary::Texts(
                    result
                        .modes
                        .iter()
                        .map(|m| m.energy.character().to_string())
                        .collect(),
                ),
            ),
            (
                "rigid_modes",
                Summary::Texts(
                    result
                        .rigid_modes
                        .iter()
                        .map(|r| r.description.clone())
                        .collect(),
                ),
            ),
        ];
        Ok(w)
    })
}

/// `gearsim ste`.
pub fn ste(case: &NativeCase, out: &Path) -> Result<Output, Failure> {
    use gearsim::ldp::SystemDeflection;
    let loaded = case.loaded();
    let path = loaded.path().display().to_string();
    let meshes = &loaded.case().meshes;
    if meshes.is_empty() {
        return Err(Failure::Run(format!(
            "{path}: the case has no gear mesh (a plain rotor), so there is no load distribution to analyse; use modes or sweep"
        )));
    }
    if meshes.iter().all(|m| m.ldp.is_none()) {
        return Err(Failure::Run(format!(
            "{path}: no mesh has an [meshes.ldp] table, so there is no gear geometry to analyse (see docs/ldp.md)"
        )));
    }
    in_folder("ste", out, input_of(case), |dir| {
        let mut files = Vec::new();
        for (i, mesh) in meshes.iter().enumerate() {
            let Some(given) = &mesh.ldp else { continue };
            let input = gearsim::model::resolved_ldp_input(loaded, i).map_err(run_err(&path))?;
            let result = gearsim::ldp::analyze(&input)
                .map_err(run_err(&format!("{path}: meshes[{i}].ldp")))?;
            files.extend(output::ste::write_ste(dir, &mesh.name, &result).map_err(run_err(&path))?);
            if let (SystemDeflection::Fe, SystemDeflection::Compliance(s)) =
                (&given.system_deflection, &input.system_deflection)
            {
                let b = input.pinion.face_width_m.min(input.gear.face_width_m);
                files.push(
                    output::support::write_support(dir, &mesh.name, s, b)
                        .map_err(run_err(&path))?,
                );
            }
        }
        Ok(Written::complete(files))
    })
}

/// The speed grid given in place of the case's, checked as `--speeds` is.
fn check_speeds(v: &[f64]) -> Result<(), Failure> {
    let bad = |why: String| Err(Failure::Run(format!("speeds: {why}")));
    if v.is_empty() {
        return bad("no speed given".into());
    }
    if v.len() > gearsim::case::MAX_SPEED_POINTS {
        return bad(format!(
            "{} speeds, above the limit of {}",
            v.len(),
            gearsim::case::MAX_SPEED_POINTS
        ));
    }
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return bad(format!("{x} rpm: every speed must be finite and > 0"));
    }
    if let Some(w) = v.windows(2).find(|w| w[1] <= w[0]) {
        return bad(format!(
            "{} then {} rpm: the speeds must ascend",
            w[0], w[1]
        ));
    }
    Ok(())
}

/// What a sweep left without a result (None: every point has one).
fn sweep_failures(result: &gearsim::sweep::SweepResult) -> Option<String> {
    let all: usize = result.branches.iter().map(|b| b.points.len()).sum();
    let failed = result
        .branches
        .iter()
        .flat_map(|b| &b.points)
        .filter(|p| p.status() == PointStatus::NotConverged)
        .count();
    (failed > 0).then(|| {
        format!(
            "{failed} of {all} speed points did not converge (status not_converged in dslr.csv)"
        )
    })
}

/// `gearsim sweep [--speeds] [--confirm]`.
pub fn sweep(
    case: &NativeCase,
    out: &Path,
    speeds: Option<Vec<f64>>,
    confirm: bool,
) -> Result<Output, Failure> {
    if let Some(v) = &speeds {
        check_speeds(v)?;
    }
    let path = case.loaded().path().display().to_string();
    // As `--speeds` does: the case's range follows the grid, so that everything derived from
    // it (narrow-resonance windows, the manifest) agrees with it.
    let loaded = match &speeds {
        None => case.loaded().clone(),
        Some(v) => case
            .loaded()
            .clone()
            .edit(|c| c.analysis.use_speed_grid(v))?,
    };
    in_folder("sweep", out, input_of(case), |dir| {
        let model = model_of(&loaded)?;
        let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
        if let Some(v) = speeds {
            opts.speeds_rpm = v;
        }
        let result = gearsim::sweep::run(&model, &opts)
            .map_err(run_err(&format!("{path}: sweep failed")))?;
        let mut files = output::sweep::write_sweep(dir, &result).map_err(run_err(&path))?;
        if confirm {
            let found = gearsim::sweep::confirm::confirm(
                &model,
                &result,
                loaded.case().analysis.continuation.max_period,
            )
            .map_err(run_err(&format!(
                "{path}: confirmation by time integration failed"
            )))?;
            files.push(
                output::sweep::write_confirmation(dir, &result.mesh_names, &found)
                    .map_err(run_err(&path))?,
            );
        }
        let peaks = result.max_dslr_per_mesh();
        let mut w = Written::complete(files);
        w.note = sweep_failures(&result).map(|why| format!("{path}: {why}"));
        w.summary = vec![
            (
                "meshes",
                Summary::Texts(peaks.iter().map(|(m, _)| m.to_string()).collect()),
            ),
            (
                "max_dslr",
                Summary::Numbers(
                    peaks
                        .iter()
                        .map(|(_, p)| p.as_ref().map_or(f64::NAN, |p| p.dslr))
                        .collect(),
                ),
            ),
            (
                "max_dslr_speed_rpm",
                Summary::Numbers(
                    peaks
                        .iter()
                        .map(|(_, p)| p.as_ref().map_or(f64::NAN, |p| p.speed_rpm))
                        .collect(),
                ),
            ),
            ("harmonics", Summary::Count(result.harmonics)),
        ];
        Ok(w)
    })
}

/// The options of `gearsim simulate`.
pub struct SimulateJob {
    pub speed: Option<f64>,
    pub speeds: Option<Vec<f64>>,
    pub overlay: bool,
    pub bifurcation: bool,
    pub ramp: Option<(f64, f64)>,
    pub duration: f64,
    pub periods: Option<usize>,
    pub max_transient: usize,
    pub rtol: f64,
    pub hysteresis: Hysteresis,
    pub truncated: bool,
    pub cutoff_factor: Option<f64>,
    pub participation: Option<f64>,
    /// `closed-form` or `integrated` (as `simulate --contact`).
    pub contact: String,
}

/// `gearsim simulate`.
pub fn simulate(case: &NativeCase, out: &Path, job: &SimulateJob) -> Result<Output, Failure> {
    let loaded = case.loaded();
    let path = loaded.path().display().to_string();
    let chosen = [
        job.speed.is_some(),
        job.ramp.is_some(),
        job.bifurcation,
        job.speeds.is_some() && !job.bifurcation,
    ];
    if chosen.iter().filter(|&&c| c).count() != 1 {
        return Err(Failure::Run(
            "simulate: give one of speed=RPM (steady state), speeds=[...] (stepped sweep), bifurcation=True (with speeds or the case's grid) or ramp=(from_rpm, to_rpm)".into(),
        ));
    }
    if let Some(v) = &job.speeds {
        check_speeds(v)?;
    }
    let model = model_of(loaded)?;
    let mut opts = SimOptions {
        relative_tolerance: job.rtol,
        max_transient_periods: job.max_transient,
        hysteresis: job.hysteresis,
        ..SimOptions::default()
    };
    let a = &loaded.case().analysis;
    if job.truncated {
        let top = job
            .speed
            .unwrap_or(a.speed_stop_rpm)
            .max(match (&job.speeds, job.ramp) {
                (Some(v), _) => v.last().copied().unwrap_or(0.0),
                (None, Some((from, to))) => from.max(to),
                (None, None) => 0.0,
            });
        let factor = job
            .cutoff_factor
            .unwrap_or(gearsim::sim::truncation::DEFAULT_CUTOFF_FACTOR);
        if !(factor.is_finite() && factor > 0.0) {
            return Err(Failure::Run(format!(
                "cutoff_factor {factor}: must be finite and > 0"
            )));
        }
        let contact = gearsim::sim::analysis::ContactPropagation::from_name(&job.contact)
            .ok_or_else(|| {
                Failure::Run(format!(
                    "contact \"{}\": must be \"closed-form\" or \"integrated\"",
                    job.contact
                ))
            })?;
        opts.contact_propagation = contact;
        let tr = gearsim::sim::truncation::Truncation::new(
            &model,
            &gearsim::sim::truncation::TruncationOptions::for_speed(
                &model,
                top,
                factor,
                contact.participation(job.participation, a.continuation.participation_factor),
            ),
        )
        .map_err(run_err(&format!("{path}: cannot truncate the model")))?;
        opts.truncation = Some(Arc::new(tr));
    }
    if job.bifurcation {
        opts.periods_keep = 64;
    }
    if let Some(k) = job.periods {
        opts.periods_keep = k;
    }
    opts.min_transient_periods = opts.min_transient_periods.min(opts.max_transient_periods);
    let mesh_names: Vec<String> = model.meshes.iter().map(|m| m.name.clone()).collect();
    if mesh_names.is_empty() && job.speed.is_none() {
        return Err(Failure::Run(format!(
            "{path}: the case has no gear mesh (a plain rotor): simulate(speed=RPM) integrates it; over speed its response is linear and sweep() gives it exactly"
        )));
    }
    in_folder("simulate", out, input_of(case), |dir| {
        if let Some(speed) = job.speed {
            let r = analysis::steady_response(&model, speed, &opts, None)
                .map_err(run_err(&format!("{path}: simulation at {speed} rpm")))?;
            let files = output::simulate::write_steady(dir, &model.title, &mesh_names, &r)
                .map_err(run_err(&path))?;
            return Ok(Written::complete(files));
        }
        if let Some((from, to)) = job.ramp {
            let r = analysis::speed_ramp(&model, from, to, job.duration, &opts)
                .map_err(run_err(&format!("{path}: run from {from} to {to} rpm")))?;
            let files =
                output::simulate::write_ramp(dir, &model.title, &r).map_err(run_err(&path))?;
            return Ok(Written::complete(files));
        }
        let speeds = job.speeds.clone().unwrap_or_else(|| a.speeds_rpm());
        let directions = if job.bifurcation {
            vec![Direction::Up]
        } else {
            vec![Direction::Up, Direction::Down]
        };
        let td = analysis::stepped_sweep(&model, &model.title, &speeds, &directions, &opts)
            .map_err(run_err(&format!("{path}: stepped sweep")))?;
        let hb = if job.overlay {
            let mut hb_opts = SweepOptions::from_analysis(a);
            hb_opts.speeds_rpm = speeds.clone();
            hb_opts.directions = vec![Direction::Up, Direction::Down];
            hb_opts.time_history_speeds_rpm.clear();
            Some(
                gearsim::sweep::run(&model, &hb_opts).map_err(run_err(&format!(
                    "{path}: harmonic-balance sweep for the overlay"
                )))?,
            )
        } else {
            None
        };
        let files =
            output::simulate::write_stepped_sweep(dir, &td, hb.as_ref()).map_err(run_err(&path))?;
        let failed = td
            .branches
            .iter()
            .flat_map(|b| &b.points)
            .filter(|p| p.summary.is_none())
            .count();
        let mut w = Written::complete(files);
        w.note = (failed > 0).then(|| {
            format!("{path}: the integration failed at {failed} speed point(s) (status failed in sim_dslr.csv)")
        });
        Ok(w)
    })
}
