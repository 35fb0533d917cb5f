//! `gearsim._gearsim`: the native part of the `gearsim` Python package (docs/python.md).
//!
//! A thin layer over the library, in the order the command line runs a job (src/bin): a case is
//! read and validated (`case::load`), edited at field paths of its TOML tree
//! (`study::set_path` / `remove_path`, then deserialised and validated again, as a study builds
//! its variants), the model is built and an analysis run, and the library's writers put the
//! same CSV and SVG files as the command's into an output folder (`output::folder`, manifest
//! included). The tables handed to Python are those CSV files read back, which is exact (the
//! writers print the shortest text that parses back to the same f64): column names, units and
//! values are the command's by construction.
//!
//! Every error is a Python exception (`gearsim.CaseError`, `StudyError`, `RunError`, all
//! `GearsimError`); a panic in the library is caught and raised as `RunError` as well. The GIL
//! is released while the library computes, so Python threads (and Dask workers) run meanwhile.

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

mod convert;
mod run;
mod shard;
mod study;

use gearsim::case::{self, Case, LoadedCase};
use gearsim::CaseError as LibCaseError;

// The exceptions are named as `gearsim` exports them (`gearsim.CaseError`), so that they
// pickle: an error raised in a Dask worker reaches the client as itself.
create_exception!(
    gearsim,
    GearsimError,
    PyException,
    "Base class of every gearsim error."
);
create_exception!(
    gearsim,
    CaseError,
    GearsimError,
    "A case file that cannot be read or an edit that makes the case invalid; `field` names the field (None when the whole file is at fault), `file` the case file."
);
create_exception!(
    gearsim,
    StudyError,
    GearsimError,
    "A study file that cannot be read, or a variant that cannot be built or run; `field` names the study-file field when one is at fault."
);
create_exception!(
    gearsim,
    RunError,
    GearsimError,
    "A valid case whose model, analysis or outputs failed."
);

/// Why a call failed, before it becomes a Python exception.
pub(crate) enum Failure {
    Case(LibCaseError),
    Study(gearsim::study::StudyError),
    Run(String),
}

impl From<LibCaseError> for Failure {
    fn from(e: LibCaseError) -> Self {
        Failure::Case(e)
    }
}

impl From<gearsim::study::StudyError> for Failure {
    fn from(e: gearsim::study::StudyError) -> Self {
        Failure::Study(e)
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        use gearsim::study::StudyError as S;
        Python::attach(|py| {
            let (err, attrs): (PyErr, Vec<(&str, Option<String>)>) = match f {
                Failure::Case(e) => {
                    let (file, field) = match &e {
                        LibCaseError::Io { file, .. } | LibCaseError::Syntax { file, .. } => {
                            (file.display().to_string(), None)
                        }
                        LibCaseError::Invalid { file, field, .. } => {
                            (file.display().to_string(), Some(field.clone()))
                        }
                    };
                    (
                        CaseError::new_err(e.to_string()),
                        vec![("file", Some(file)), ("field", field)],
                    )
                }
                Failure::Study(e) => {
                    let field = match &e {
                        S::Invalid { field, .. } | S::Variant { field, .. } => Some(field.clone()),
                        _ => None,
                    };
                    (StudyError::new_err(e.to_string()), vec![("field", field)])
                }
                Failure::Run(m) => (RunError::new_err(m), vec![]),
            };
            for (name, value) in attrs {
                // The exception is raised whatever happens to its attributes.
                let _ = err.value(py).setattr(name, value);
            }
            err
        })
    }
}

/// Run `f`, with a panic of the library turned into a [`Failure::Run`]: a Python caller gets
/// an exception, never a dead interpreter.
pub(crate) fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, Failure>) -> Result<T, Failure> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let message = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Err(Failure::Run(format!(
            "{what}: internal error (please report it): {message}"
        )))
    })
}

/// A validated case and the TOML tree it was made from (edits act on the tree).
#[pyclass(module = "gearsim._gearsim", name = "NativeCase", frozen)]
#[derive(Clone)]
pub(crate) struct NativeCase {
    tree: toml::Value,
    loaded: LoadedCase,
    /// Edited since it was read (the manifest then records the edited TOML).
    edited: bool,
}

impl NativeCase {
    pub(crate) fn loaded(&self) -> &LoadedCase {
        &self.loaded
    }

    /// The TOML text a run records in its manifest: the file's, or the edited tree's.
    pub(crate) fn text(&self) -> String {
        if self.edited {
            toml::to_string(&self.tree).unwrap_or_default()
        } else {
            self.loaded.text().to_string()
        }
    }
}

/// A case from its TOML tree, checked as a case file is (the study's variants are built the
/// same way): type errors and validation name the field; no line, as the edited value is not
/// in the file.
fn case_from_tree(tree: &toml::Value, path: &Path) -> Result<LoadedCase, LibCaseError> {
    let invalid = |field: String, message: String| LibCaseError::Invalid {
        file: path.to_path_buf(),
        line: None,
        field,
        message,
    };
    let case: Case = gearsim::input::from_toml_value(tree.clone())
        .map_err(|e| invalid(e.field.clone(), e.message.clone()))?;
    let text = toml::to_string(tree).unwrap_or_default();
    LoadedCase::new(case, path, text).map_err(|e| invalid(e.path, e.problem))
}

#[pymethods]
impl NativeCase {
    /// Read and validate a case file (errors as `gearsim sweep` gives them: file, line, field).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<NativeCase> {
        let result = py.detach(|| {
            guarded("load_case", || {
                let loaded = case::load(&path)?;
                // The file parsed as a case, so it parses as a TOML table.
                let tree = toml::from_str::<toml::Table>(loaded.text())
                    .map(toml::Value::Table)
                    .map_err(|e| Failure::Run(format!("{}: {}", path.display(), e.message())))?;
                Ok(NativeCase {
                    tree,
                    loaded,
                    edited: false,
                })
            })
        });
        Ok(result?)
    }

    /// A new case with the edits applied in order: `(path, value)` sets the field at `path`
    /// (created if missing in an existing table), `(path, None)` removes it. The result is
    /// validated as a whole; the first bad edit, or a case that is invalid after all of them, is
    /// a `CaseError` naming the field. This case is unchanged either way.
    fn edited(&self, edits: Vec<(String, Option<Bound<'_, PyAny>>)>) -> PyResult<NativeCase> {
        let path = self.loaded.path().to_path_buf();
        let mut tree = self.tree.clone();
        for (field, value) in edits {
            let applied = match value {
                Some(v) => gearsim::study::set_path(&mut tree, &field, convert::py_to_toml(&v)?),
                None => gearsim::study::remove_path(&mut tree, &field),
            };
            applied.map_err(|message| {
                Failure::Case(LibCaseError::Invalid {
                    file: path.clone(),
                    line: None,
                    field: field.clone(),
                    message,
                })
            })?;
        }
        let loaded = guarded("edit", || Ok(case_from_tree(&tree, &path)?))?;
        Ok(NativeCase {
            tree,
            loaded,
            edited: true,
        })
    }

    /// The case's TOML tree as nested dicts and lists.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        convert::toml_to_py(py, &self.tree)
    }

    /// The case as TOML text (the file's text if it was not edited).
    fn to_toml(&self) -> String {
        self.text()
    }

    /// The case file it was read from (relative paths in it resolve from its folder).
    #[getter]
    fn path(&self) -> PathBuf {
        self.loaded.path().to_path_buf()
    }

    /// The case's name (the file stem), as in out/<name>/.
    #[getter]
    fn name(&self) -> String {
        self.loaded.name()
    }

    /// The case's title.
    #[getter]
    fn title(&self) -> String {
        self.loaded.case().title.clone()
    }

    /// Names of the gear meshes, in case order.
    #[getter]
    fn mesh_names(&self) -> Vec<String> {
        self.loaded
            .case()
            .meshes
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }

    /// The grid of driver speeds of the case's `[analysis]` (rpm).
    #[getter]
    fn speeds_rpm(&self) -> Vec<f64> {
        self.loaded.case().analysis.speeds_rpm()
    }

    /// `gearsim modes`: natural frequencies, mode shapes, Campbell diagram into `out`.
    #[pyo3(signature = (out, campbell_points = 31, solver = "auto"))]
    fn run_modes<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        campbell_points: usize,
        solver: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let solver = run::modal_solver(solver)?;
        let case = self.clone();
        let output = py.detach(|| run::modes(&case, &out, campbell_points, solver))?;
        output.to_py(py)
    }

    /// `gearsim ste`: load distribution of every mesh with an `[meshes.ldp]` table into `out`.
    fn run_ste<'py>(&self, py: Python<'py>, out: PathBuf) -> PyResult<Bound<'py, PyDict>> {
        let case = self.clone();
        let output = py.detach(|| run::ste(&case, &out))?;
        output.to_py(py)
    }

    /// `gearsim sweep`: the harmonic-balance sweep into `out`; `speeds` (rpm, ascending)
    /// replaces the case's grid as `--speeds` does, `confirm` is `--confirm`.
    #[pyo3(signature = (out, speeds = None, confirm = false))]
    fn run_sweep<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        speeds: Option<Vec<f64>>,
        confirm: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let case = self.clone();
        let output = py.detach(|| run::sweep(&case, &out, speeds, confirm))?;
        output.to_py(py)
    }

    /// `gearsim simulate`: one of a steady state (`speed`), a stepped sweep (`speeds`, with
    /// the harmonic-balance overlay if `overlay`), a bifurcation diagram (`bifurcation`) or a
    /// ramp (`ramp = (from_rpm, to_rpm)` over `duration` s), into `out`.
    #[pyo3(signature = (out, *, speed = None, speeds = None, overlay = false, bifurcation = false,
        ramp = None, duration = 1.0, periods = None, max_transient = 400, rtol = 1e-7,
        hysteresis = "modal", truncated = false, cutoff_factor = None, participation = None,
        contact = "closed-form"))]
    #[allow(clippy::too_many_arguments)]
    fn run_simulate<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        speed: Option<f64>,
        speeds: Option<Vec<f64>>,
        overlay: bool,
        bifurcation: bool,
        ramp: Option<(f64, f64)>,
        duration: f64,
        periods: Option<usize>,
        max_transient: usize,
        rtol: f64,
        hysteresis: &str,
        truncated: bool,
        cutoff_factor: Option<f64>,
        participation: Option<f64>,
        contact: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let job = run::SimulateJob {
            speed,
            speeds,
            overlay,
            bifurcation,
            ramp,
            duration,
            periods,
            max_transient,
            rtol,
            hysteresis: run::hysteresis(hysteresis)?,
            truncated,
            cutoff_factor,
            participation,
            contact: contact.to_string(),
        };
        let case = self.clone();
        let output = py.detach(|| run::simulate(&case, &out, &job))?;
        output.to_py(py)
    }
}

#[pymodule]
fn _gearsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // As the command line does: the linear algebra is sequential, the parallelism is rayon's
    // over speed points and variants (so results are those of `gearsim`, bit for bit).
    faer::set_global_parallelism(faer::Par::Seq);
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("GearsimError", py.get_type::<GearsimError>())?;
    m.add("CaseError", py.get_type::<CaseError>())?;
    m.add("StudyError", py.get_type::<StudyError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add_class::<NativeCase>()?;
    study::register(m)?;
    shard::register(m)?;
    Ok(())
}
