//! Tip-relief (profile-modification) optimisation against the dynamics (`gearsim optimize`,
//! issue 15 item 1): choose the case-file fields named as design variables (relief amounts,
//! start roll angles or lengths, on one or both members) that minimise a dynamic objective
//! over the study's speed range and a list of loads,
//!
//!   J(x) = combine_k J_k(x),  J_k = max DSLR, or sqrt(mean over speeds of DTE_rms^2) (um),
//!   or w_dslr max DSLR + w_dte DTE_rms (um), at load W_k,
//!
//! through the load-distribution analysis (the STE and mesh stiffness follow the relief) and
//! the harmonic-balance sweep together, and beside it the static objective that today's tools
//! optimise (STE peak-to-peak or its first harmonic at the design load, LDP only).
//!
//! An optimisation file is a study file (`base`, `title`, `set`, `remove`, `[analysis]`: the
//! same edits of the base's `toml::Value` tree, [`crate::study::set_path`]) with an
//! `[optimize]` table instead of `[[vary]]`. Every evaluation is one
//! [`crate::study::run_variant`] per load (a whole sweep), so its numbers are those a study of
//! the same variant gives.
//!
//! Method (docs/optimize.md): the variables are mapped to u in [0, 1] (u = (x - lower) /
//! (upper - lower)). One variable: a scan of `scan_points` equally spaced values (also the
//! trade-off curve), then Brent's method (argmin `BrentOpt`, golden section with parabolic
//! steps) inside the bracket of the best scan point, stopped when the bracket is below
//! `x_tolerance` (a fraction of the range). Several variables: Nelder-Mead (argmin) from the
//! start values, simplex steps of a quarter of each range, stopped when the standard deviation
//! of the objective over the simplex is below `f_tolerance`; bounds by projection: the model is
//! only ever run at the point clamped into the box, and the distance outside is added as a
//! penalty (1 + |J|) 10 |u - clamp(u)|_1, so the simplex is pushed back inside. Both stop at
//! `max_evaluations` new evaluations. Repeated points are taken from a cache (exact variable
//! values), so the scan, the search and the sensitivity never run a point twice.

use rayon::prelude::*;
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::case::{Case, LoadedCase};
use crate::study::{run_variant, set_path, Variant, VariantResult};

/// An optimisation that cannot be read or run; every message names the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    #[error("{}: cannot read: {message}", file.display())]
    Io { file: PathBuf, message: String },
    #[error("{}: {message}", file.display())]
    Syntax { file: PathBuf, message: String },
    #[error("{}: {field}: {message}", file.display())]
    Invalid {
        file: PathBuf,
        field: String,
        message: String,
    },
    /// A point of the design space whose case, model or sweep failed.
    #[error("{}: evaluation at {at}: {message}", file.display())]
    Evaluation {
        file: PathBuf,
        at: String,
        message: String,
    },
}

/// The optimisation file: a study file's base and edits, and `[optimize]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizeFile {
    /// Base case file, relative to this file.
    pub base: PathBuf,
    /// Free text for plots and tables.
    #[serde(default)]
    pub title: String,
    /// Fixed edits of the base: field path -> value.
    #[serde(default)]
    pub set: toml::Table,
    /// Fields removed from the base.
    #[serde(default)]
    pub remove: Vec<String>,
    /// Keys merged into the base's `[analysis]` table (the speed range of the objective).
    #[serde(default)]
    pub analysis: toml::Table,
    /// The design variables, objective, loads and stopping rule.
    pub optimize: OptimizeSpec,
}

/// The dynamic objective at one load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// Largest max DSLR of the motion over the speed range (-).
    MaxDslr,
    /// RMS over the speed points of the DTE rms of the stable periodic solutions (um).
    DteRms,
    /// `weights.max_dslr` max DSLR + `weights.dte_rms_per_um` DTE rms (um).
    Mix,
}

/// How the objectives at the loads are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Combine {
    /// The largest (a design must be good at every load). Default.
    #[default]
    Worst,
    /// The weighted mean with `load_weights` (a duty cycle; equal weights by default).
    Mean,
}

/// The static objective optimised beside the dynamic one (LDP only, at the design load).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StaticObjective {
    /// Peak-to-peak of the loaded STE over a mesh cycle (m).
    StePeakToPeak,
    /// Amplitude of the first mesh-frequency harmonic of the loaded STE (m). Default.
    #[default]
    SteH1,
}

impl StaticObjective {
    /// Name in files.
    pub fn name(self) -> &'static str {
        match self {
            StaticObjective::StePeakToPeak => "ste_peak_to_peak",
            StaticObjective::SteH1 => "ste_h1",
        }
    }
}

impl Objective {
    /// Name in files.
    pub fn name(self) -> &'static str {
        match self {
            Objective::MaxDslr => "max_dslr",
            Objective::DteRms => "dte_rms",
            Objective::Mix => "mix",
        }
    }

    /// Column name of the objective's value, with its unit.
    pub fn column(self) -> &'static str {
        match self {
            Objective::MaxDslr => "dynamic_objective",
            Objective::DteRms => "dynamic_objective_um",
            Objective::Mix => "dynamic_objective",
        }
    }
}

/// The search method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Scan + Brent for one variable, Nelder-Mead for several. Default.
    #[default]
    Auto,
    /// Scan + Brent (one variable only).
    Brent,
    /// Nelder-Mead from the start values.
    NelderMead,
}

/// Weights of the mixed objective.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixWeights {
    /// Weight of the max DSLR (-).
    pub max_dslr: f64,
    /// Weight of the DTE rms, per um.
    pub dte_rms_per_um: f64,
}

/// `[optimize]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizeSpec {
    /// The design variables (at least one).
    pub variables: Vec<VariableSpec>,
    /// The dynamic objective at each load.
    pub objective: Objective,
    /// Weights of `objective = "mix"` (required then, refused otherwise).
    #[serde(default)]
    pub weights: Option<MixWeights>,
    /// Loads at which the objective is evaluated (N, along the line of action): each is
    /// written into `load_field` and the case is run whole (LDP at that load, sweep).
    pub loads_n: Vec<f64>,
    /// The case field that holds the load. Default `meshes[0].static_load_n`.
    #[serde(default = "default_load_field")]
    pub load_field: String,
    /// How the objectives at the loads are combined. Default `worst`.
    #[serde(default)]
    pub combine: Combine,
    /// Weights of the loads for `combine = "mean"` (default equal).
    #[serde(default)]
    pub load_weights: Option<Vec<f64>>,
    /// The static objective optimised beside it. Default `ste_h1`.
    #[serde(default)]
    pub static_objective: StaticObjective,
    /// The design load of the static objective (N). Default the first of `loads_n`.
    #[serde(default)]
    pub design_load_n: Option<f64>,
    /// The mesh whose DSLR, DTE and STE count (by name). Default the first.
    #[serde(default)]
    pub mesh: Option<String>,
    /// Search method. Default `auto`.
    #[serde(default)]
    pub method: Method,
    /// Largest number of new evaluations of the search (the scan and the sensitivity come on
    /// top). Default 30.
    #[serde(default = "default_max_evaluations")]
    pub max_evaluations: usize,
    /// Brent: stop when the bracket is below this fraction of the range. Default 0.005.
    #[serde(default = "default_x_tolerance")]
    pub x_tolerance: f64,
    /// Nelder-Mead: stop when the standard deviation of the objective over the simplex is
    /// below this (objective units). Default 1e-3.
    #[serde(default = "default_f_tolerance")]
    pub f_tolerance: f64,
    /// Points of the trade-off scan over each variable's range (>= 3). Default 9.
    #[serde(default = "default_scan_points")]
    pub scan_points: usize,
    /// Step of the sensitivity (objective at optimum +- step), as a fraction of each range.
    /// Default 0.05.
    #[serde(default = "default_sensitivity_step")]
    pub sensitivity_step: f64,
    /// A categorical design choice (`[[optimize.choices]]`, at most one): the numeric
    /// variables are optimised for each of its values and the best value is reported.
    #[serde(default)]
    pub choices: Vec<ChoiceSpec>,
}

/// `[[optimize.choices]]`: a string field (e.g. the relief kind) that takes each of a list of
/// values in turn.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChoiceSpec {
    /// Name in tables (`relief_kind`).
    pub name: String,
    /// The case field it is written into ...
    #[serde(default)]
    pub field: Option<String>,
    /// ... or several fields that take the same value.
    #[serde(default)]
    pub fields: Option<Vec<String>>,
    /// The values, e.g. `["linear", "parabolic"]` (at least one, each once).
    pub choices: Vec<String>,
}

/// A checked categorical choice.
#[derive(Debug, Clone)]
pub struct Choice {
    pub name: String,
    /// Case fields that take the value (tied).
    pub fields: Vec<String>,
    pub values: Vec<String>,
}

/// The optimum of one value of the categorical choice.
#[derive(Debug, Clone)]
pub struct ChoiceOutcome {
    pub value: String,
    /// Optimum of the dynamic objective with this value.
    pub dynamic: Optimum,
    /// Optimum of the static objective with this value.
    pub static_optimum: Optimum,
}

/// Every value's optimum of a categorical choice and the best of them.
#[derive(Debug, Clone)]
pub struct ChoiceResult {
    pub name: String,
    /// The value with the lowest dynamic optimum (the first on a tie).
    pub best: String,
    /// In the order of the file.
    pub outcomes: Vec<ChoiceOutcome>,
}

fn default_load_field() -> String {
    "meshes[0].static_load_n".into()
}
fn default_max_evaluations() -> usize {
    30
}
fn default_x_tolerance() -> f64 {
    0.005
}
fn default_f_tolerance() -> f64 {
    1e-3
}
fn default_scan_points() -> usize {
    9
}
fn default_sensitivity_step() -> f64 {
    0.05
}

/// One design variable: a number written into one field, or into several tied together (the
/// same relief on both members).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableSpec {
    /// Name in tables and plots; end it with its unit (`relief_um`).
    pub name: String,
    /// The case field it is written into ...
    #[serde(default)]
    pub field: Option<String>,
    /// ... or several fields that take the same value.
    #[serde(default)]
    pub fields: Option<Vec<String>>,
    /// Field value = variable x `scale` (e.g. 1e-6 for a variable in um and a field in m).
    /// Default 1.
    #[serde(default = "one")]
    pub scale: f64,
    /// Bounds, in the variable's unit.
    pub lower: f64,
    pub upper: f64,
    /// Start of Nelder-Mead. Default the middle of the range.
    #[serde(default)]
    pub start: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// A checked design variable.
#[derive(Debug, Clone)]
pub struct Variable {
    /// Name in tables and plots (with its unit, e.g. `relief_um`).
    pub name: String,
    /// Case fields that take the value x `scale` (tied).
    pub fields: Vec<String>,
    /// Field value per variable unit (e.g. 1e-6 m per um).
    pub scale: f64,
    /// Bounds and start (variable units).
    pub lower: f64,
    pub upper: f64,
    pub start: f64,
}

impl Variable {
    fn to_unit(&self, x: f64) -> f64 {
        (x - self.lower) / (self.upper - self.lower)
    }
    fn at_unit(&self, u: f64) -> f64 {
        self.lower + u * (self.upper - self.lower)
    }
}

/// An optimisation ready to run.
#[derive(Debug, Clone)]
pub struct Optimization {
    /// The optimisation file (named in every error).
    pub file: PathBuf,
    /// Text of the file (hashed into the manifest).
    pub text: String,
    /// File stem (the output folder's name) and title (default the name).
    pub name: String,
    pub title: String,
    /// The `[optimize]` table as read.
    pub spec: OptimizeSpec,
    /// The checked design variables.
    pub variables: Vec<Variable>,
    /// The categorical choice, if any.
    pub choice: Option<Choice>,
    /// The mesh whose quantities count (index, name).
    pub mesh: usize,
    pub mesh_name: String,
    pub design_load_n: f64,
    /// Load weights (normalised to sum 1) for `combine = "mean"`.
    pub load_weights: Vec<f64>,
    base_path: PathBuf,
    base: toml::Value,
}

/// Read an optimisation file.
pub fn load(path: &Path) -> Result<Optimization, OptimizeError> {
    let text = crate::input::read_text(path).map_err(|message| OptimizeError::Io {
        file: path.to_path_buf(),
        message,
    })?;
    parse(&text, path)
}

/// Parse optimisation text; `path` names it in messages and anchors the base path.
pub fn parse(text: &str, path: &Path) -> Result<Optimization, OptimizeError> {
    let file = path.to_path_buf();
    let invalid = |field: &str, message: String| OptimizeError::Invalid {
        file: file.clone(),
        field: field.to_string(),
        message,
    };
    let spec: OptimizeFile = crate::input::from_toml(text).map_err(|e| OptimizeError::Syntax {
        file: file.clone(),
        message: format!("line {}: {e}", e.line),
    })?;
    let (base_path, base) =
        crate::study::edited_base(path, &spec.base, &spec.set, &spec.remove, &spec.analysis)
            .map_err(|(field, message)| invalid(&field, message))?;
    let o = &spec.optimize;
    // The numbers of [optimize].
    let finite = |field: &str, v: f64| {
        if v.is_finite() {
            Ok(())
        } else {
            Err(invalid(field, format!("must be a finite number, got {v}")))
        }
    };
    if o.variables.is_empty() {
        return Err(invalid(
            "optimize.variables",
            "at least one design variable is needed".into(),
        ));
    }
    let mut variables = Vec::new();
    for (i, v) in o.variables.iter().enumerate() {
        let f = |k: &str| format!("optimize.variables[{i}].{k}");
        if v.name.trim().is_empty() {
            return Err(invalid(&f("name"), "is empty".into()));
        }
        if variables.iter().any(|w: &Variable| w.name == v.name) {
            return Err(invalid(&f("name"), format!("\"{}\" is used twice", v.name)));
        }
        let fields = match (&v.field, &v.fields) {
            (Some(one), None) => vec![one.clone()],
            (None, Some(many)) if !many.is_empty() => many.clone(),
            (None, Some(_)) => return Err(invalid(&f("fields"), "is empty".into())),
            (Some(_), Some(_)) => {
                return Err(invalid(
                    &f("fields"),
                    "give field or fields, not both".into(),
                ))
            }
            (None, None) => return Err(invalid(&f("field"), "is required (or fields)".into())),
        };
        finite(&f("lower"), v.lower)?;
        finite(&f("upper"), v.upper)?;
        finite(&f("scale"), v.scale)?;
        if v.scale == 0.0 {
            return Err(invalid(&f("scale"), "must not be 0".into()));
        }
        if v.lower >= v.upper {
            return Err(invalid(
                &f("lower"),
                format!(
                    "must be below upper, got lower {} and upper {}",
                    v.lower, v.upper
                ),
            ));
        }
        let start = v.start.unwrap_or(0.5 * (v.lower + v.upper));
        finite(&f("start"), start)?;
        if !(v.lower..=v.upper).contains(&start) {
            return Err(invalid(
                &f("start"),
                format!("{start} is outside [{}, {}]", v.lower, v.upper),
            ));
        }
        variables.push(Variable {
            name: v.name.clone(),
            fields,
            scale: v.scale,
            lower: v.lower,
            upper: v.upper,
            start,
        });
    }
    if o.loads_n.is_empty() {
        return Err(invalid(
            "optimize.loads_n",
            "is empty: give at least one load (N)".into(),
        ));
    }
    for (k, &w) in o.loads_n.iter().enumerate() {
        if !(w.is_finite() && w > 0.0) {
            return Err(invalid(
                &format!("optimize.loads_n[{k}]"),
                format!("must be a finite load > 0 N, got {w}"),
            ));
        }
    }
    let load_weights = match (&o.load_weights, o.combine) {
        (Some(_), Combine::Worst) => {
            return Err(invalid(
                "optimize.load_weights",
                "only with combine = \"mean\" (the worst case has no weights)".into(),
            ))
        }
        (Some(w), Combine::Mean) => {
            if w.len() != o.loads_n.len() {
                return Err(invalid(
                    "optimize.load_weights",
                    format!(
                        "has {} entries but loads_n has {}",
                        w.len(),
                        o.loads_n.len()
                    ),
                ));
            }
            if let Some(k) = w.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(invalid(
                    &format!("optimize.load_weights[{k}]"),
                    format!("must be a finite weight >= 0, got {}", w[k]),
                ));
            }
            let sum: f64 = w.iter().sum();
            if sum <= 0.0 {
                return Err(invalid("optimize.load_weights", "sum to 0".into()));
            }
            w.iter().map(|x| x / sum).collect()
        }
        (None, _) => vec![1.0 / o.loads_n.len() as f64; o.loads_n.len()],
    };
    match (o.objective, &o.weights) {
        (Objective::Mix, None) => {
            return Err(invalid(
                "optimize.weights",
                "objective = \"mix\" needs weights = { max_dslr = .., dte_rms_per_um = .. }".into(),
            ))
        }
        (Objective::Mix, Some(w)) => {
            for (k, x) in [
                ("max_dslr", w.max_dslr),
                ("dte_rms_per_um", w.dte_rms_per_um),
            ] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(invalid(
                        &format!("optimize.weights.{k}"),
                        format!("must be a finite weight >= 0, got {x}"),
                    ));
                }
            }
        }
        (_, Some(_)) => {
            return Err(invalid(
                "optimize.weights",
                "only with objective = \"mix\"".into(),
            ))
        }
        (_, None) => {}
    }
    let design_load_n = o.design_load_n.unwrap_or(o.loads_n[0]);
    if !(design_load_n.is_finite() && design_load_n > 0.0) {
        return Err(invalid(
            "optimize.design_load_n",
            format!("must be a finite load > 0 N, got {design_load_n}"),
        ));
    }
    if o.max_evaluations < 2 * (variables.len() + 1) || o.max_evaluations > 10_000 {
        return Err(invalid(
            "optimize.max_evaluations",
            format!(
                "must be between {} (twice the simplex of {} variable(s)) and 10000, got {}",
                2 * (variables.len() + 1),
                variables.len(),
                o.max_evaluations
            ),
        ));
    }
    if !(o.x_tolerance.is_finite() && o.x_tolerance > 0.0 && o.x_tolerance < 1.0) {
        return Err(invalid(
            "optimize.x_tolerance",
            format!(
                "must be a fraction of the range in (0, 1), got {}",
                o.x_tolerance
            ),
        ));
    }
    if !(o.f_tolerance.is_finite() && o.f_tolerance > 0.0) {
        return Err(invalid(
            "optimize.f_tolerance",
            format!("must be a finite number > 0, got {}", o.f_tolerance),
        ));
    }
    if !(3..=1000).contains(&o.scan_points) {
        return Err(invalid(
            "optimize.scan_points",
            format!("must be between 3 and 1000, got {}", o.scan_points),
        ));
    }
    if !(o.sensitivity_step.is_finite() && o.sensitivity_step > 0.0 && o.sensitivity_step <= 0.5) {
        return Err(invalid(
            "optimize.sensitivity_step",
            format!(
                "must be a fraction of the range in (0, 0.5], got {}",
                o.sensitivity_step
            ),
        ));
    }
    if o.method == Method::Brent && variables.len() != 1 {
        return Err(invalid(
            "optimize.method",
            format!(
                "\"brent\" takes one variable, there are {}: use \"nelder_mead\"",
                variables.len()
            ),
        ));
    }
    let mut opt = Optimization {
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "optimize".into()),
        title: spec.title.clone(),
        text: text.to_string(),
        file: file.clone(),
        spec: o.clone(),
        variables,
        choice: None,
        mesh: 0,
        mesh_name: String::new(),
        design_load_n,
        load_weights,
        base_path,
        base,
    };
    opt.choice = choice(o, &opt, &invalid)?;
    // Each field on its own at the start values, so that a bad path or value is blamed on the
    // variable and the field that carry it.
    let start: Vec<f64> = opt.variables.iter().map(|v| v.start).collect();
    for (i, v) in opt.variables.iter().enumerate() {
        for (k, field) in v.fields.iter().enumerate() {
            let at = format!("optimize.variables[{i}].fields[{k}] (\"{field}\")");
            let mut tree = opt.base.clone();
            set_path(&mut tree, field, toml::Value::Float(v.start * v.scale))
                .map_err(|m| invalid(&at, m))?;
            opt.case_from_tree(tree).map_err(|m| invalid(&at, m))?;
        }
    }
    let mut tree = opt
        .tree_at(&start)
        .map_err(|m| invalid("optimize.variables", m))?;
    set_path(
        &mut tree,
        &opt.spec.load_field,
        toml::Value::Float(opt.spec.loads_n[0]),
    )
    .map_err(|m| invalid("optimize.load_field", m))?;
    let case = opt
        .case_from_tree(tree)
        .map_err(|m| invalid("optimize.load_field", m))?;
    let meshes = &case.case().meshes;
    opt.mesh = match &opt.spec.mesh {
        None => 0,
        Some(name) => meshes.iter().position(|m| &m.name == name).ok_or_else(|| {
            invalid(
                "optimize.mesh",
                format!(
                    "no mesh \"{name}\" in the case (meshes: {})",
                    meshes
                        .iter()
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?,
    };
    let Some(mesh) = meshes.get(opt.mesh) else {
        return Err(invalid("base", "the case has no mesh to optimise".into()));
    };
    opt.mesh_name = mesh.name.clone();
    if mesh.ldp.is_none() {
        return Err(invalid(
            "optimize.static_objective",
            format!(
                "mesh \"{}\" has no [meshes.ldp] table: the relief acts through the load-distribution analysis",
                mesh.name
            ),
        ));
    }
    // The load field must be the mesh's load: each load of loads_n, and one the base cannot
    // already hold by chance, must arrive in static_load_n.
    let sentinel = 1.5 * opt.spec.loads_n.iter().fold(0.0, |a: f64, &b| a.max(b));
    for (k, &load) in opt.spec.loads_n.iter().chain([&sentinel]).enumerate() {
        let at = if k < opt.spec.loads_n.len() {
            format!("optimize.loads_n[{k}]")
        } else {
            "optimize.load_field".to_string()
        };
        let case = opt
            .case_at(&start, load)
            .map_err(|m| invalid(&at, format!("{load} N in \"{}\": {m}", opt.spec.load_field)))?;
        let got = case.case().meshes[opt.mesh].static_load_n;
        if got != load {
            return Err(invalid(
                "optimize.load_field",
                format!(
                    "\"{}\" is not the load of mesh \"{}\" (writing {load} N there left static_load_n = {got} N)",
                    opt.spec.load_field, opt.mesh_name
                ),
            ));
        }
    }
    opt.title = if opt.title.is_empty() {
        opt.name.clone()
    } else {
        opt.title
    };
    Ok(opt)
}

/// The checked `[[optimize.choices]]` of `o` (every value written into the base on its own
/// must give a valid case).
fn choice(
    o: &OptimizeSpec,
    opt: &Optimization,
    invalid: &impl Fn(&str, String) -> OptimizeError,
) -> Result<Option<Choice>, OptimizeError> {
    let Some(c) = o.choices.first() else {
        return Ok(None);
    };
    if o.choices.len() > 1 {
        return Err(invalid(
            "optimize.choices",
            format!(
                "one categorical choice is supported, got {}: run one file per combination of the others",
                o.choices.len()
            ),
        ));
    }
    let f = |k: &str| format!("optimize.choices[0].{k}");
    if c.name.trim().is_empty() || opt.variables.iter().any(|v| v.name == c.name) {
        return Err(invalid(
            &f("name"),
            format!("\"{}\" is empty or the name of a variable", c.name),
        ));
    }
    let fields = match (&c.field, &c.fields) {
        (Some(one), None) => vec![one.clone()],
        (None, Some(many)) if !many.is_empty() => many.clone(),
        (Some(_), Some(_)) => {
            return Err(invalid(
                &f("fields"),
                "give field or fields, not both".into(),
            ))
        }
        _ => return Err(invalid(&f("field"), "is required (or fields)".into())),
    };
    if c.choices.is_empty() {
        return Err(invalid(
            &f("choices"),
            "is empty: give at least one value".into(),
        ));
    }
    for (k, value) in c.choices.iter().enumerate() {
        let at = format!("{}[{k}]", f("choices"));
        if c.choices[..k].contains(value) {
            return Err(invalid(&at, format!("\"{value}\" is given twice")));
        }
        let one = opt
            .with_choice(&fields, value)
            .map_err(|m| invalid(&at, format!("\"{value}\": {m}")))?;
        one.case_from_tree(one.base.clone())
            .map_err(|m| invalid(&at, format!("\"{value}\": {m}")))?;
    }
    Ok(Some(Choice {
        name: c.name.clone(),
        fields,
        values: c.choices.clone(),
    }))
}

/// Where an evaluation comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The trade-off scan over a variable's range.
    Scan,
    /// The search for the dynamic optimum.
    Search,
    /// The search for the static optimum (LDP only).
    StaticSearch,
    /// The dynamic objective at the static optimum.
    StaticOptimum,
    /// The sensitivity around the optimum.
    Sensitivity,
}

impl Phase {
    /// Name in files.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Scan => "scan",
            Phase::Search => "search",
            Phase::StaticSearch => "static_search",
            Phase::StaticOptimum => "static_optimum",
            Phase::Sensitivity => "sensitivity",
        }
    }
}

/// The dynamic result at one load.
#[derive(Debug, Clone)]
pub struct LoadOutcome {
    /// The load (N).
    pub load_n: f64,
    /// Largest max DSLR of the motion over the speed range, and its speed (rpm).
    pub max_dslr: f64,
    pub max_dslr_speed_rpm: f64,
    /// RMS over the stable periodic speed points of the DTE rms (m).
    pub dte_rms_m: f64,
    /// The objective at this load (see [`Objective`]).
    pub objective: f64,
    /// Speed points without a result (not converged), left out of the maxima.
    pub not_converged_points: usize,
}

/// The static STE at the design load.
#[derive(Debug, Clone, Copy)]
pub struct StaticOutcome {
    /// Loaded STE peak-to-peak and first-harmonic amplitude (m).
    pub ste_peak_to_peak_m: f64,
    pub ste_h1_m: f64,
    /// The static objective (m).
    pub objective_m: f64,
}

/// One evaluated point of the design space.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Which step of the run asked for it first.
    pub phase: Phase,
    /// The variables (their units).
    pub x: Vec<f64>,
    /// Per load (None: static only).
    pub loads: Option<Vec<LoadOutcome>>,
    /// The combined dynamic objective (NaN: static only).
    pub objective: f64,
    pub static_ste: StaticOutcome,
}

/// The optimum of one objective, with both objectives there.
#[derive(Debug, Clone)]
pub struct Optimum {
    /// The variables (their units).
    pub x: Vec<f64>,
    /// The combined dynamic objective there.
    pub objective: f64,
    /// The dynamic result at each load.
    pub loads: Vec<LoadOutcome>,
    /// The static STE at the design load.
    pub static_ste: StaticOutcome,
    /// Evaluations the search used, and why it stopped.
    pub evaluations: usize,
    pub termination: String,
}

/// Objective at optimum +- step along one variable.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    /// The variable's name.
    pub variable: String,
    /// The points below and above the optimum (variable units; clamped to the bounds).
    pub x_minus: f64,
    pub x_plus: f64,
    /// The dynamic objective there.
    pub objective_minus: f64,
    pub objective_plus: f64,
    /// Central (one-sided at a bound) difference of the dynamic objective per variable unit.
    pub derivative: f64,
    /// One-sided slopes below and above the optimum (per variable unit; NaN on a bound): at a
    /// kink (the worst case switching load) they differ in sign where the central difference
    /// is small.
    pub slope_below: f64,
    pub slope_above: f64,
    /// The static objective at the two points (m).
    pub static_minus_m: f64,
    pub static_plus_m: f64,
    /// The same for the static objective (m per variable unit).
    pub static_derivative: f64,
}

/// A trade-off curve along one variable (the others at the dynamic optimum).
#[derive(Debug, Clone)]
pub struct Scan {
    /// The variable scanned.
    pub variable: String,
    /// Its values (variable units), the dynamic objective, the STE peak-to-peak (m) and the
    /// static objective (m) at each.
    pub x: Vec<f64>,
    pub objective: Vec<f64>,
    pub ste_peak_to_peak_m: Vec<f64>,
    pub static_objective_m: Vec<f64>,
}

/// Everything an optimisation produced.
#[derive(Debug, Clone)]
pub struct OptimizeResult {
    pub name: String,
    pub title: String,
    pub objective: Objective,
    pub static_objective: StaticObjective,
    pub combine: Combine,
    pub method: &'static str,
    pub variables: Vec<Variable>,
    pub loads_n: Vec<f64>,
    pub design_load_n: f64,
    pub mesh_name: String,
    /// Optimum of the dynamic objective.
    pub dynamic: Optimum,
    /// Optimum of the static objective, with the dynamic objective evaluated there.
    pub static_optimum: Optimum,
    pub sensitivity: Vec<Sensitivity>,
    pub scans: Vec<Scan>,
    /// Every evaluation, in order (of the best choice's optimisation, with a choice).
    pub history: Vec<Evaluation>,
    /// With `[[optimize.choices]]`: every value's optima; the rest of the result is the best
    /// value's optimisation.
    pub choice: Option<ChoiceResult>,
}

/// Key of the cache: the exact variable values, and whether the dynamics were run.
type Key = (Vec<u64>, bool);

/// The evaluations so far (history in order, and an index by point).
#[derive(Default)]
struct Cache {
    history: Vec<Evaluation>,
    index: HashMap<Key, usize>,
}

impl Optimization {
    /// This optimisation with `value` written into `fields` of the base and no choice left.
    fn with_choice(&self, fields: &[String], value: &str) -> Result<Optimization, String> {
        let mut one = self.clone();
        for field in fields {
            set_path(&mut one.base, field, toml::Value::String(value.to_string()))
                .map_err(|m| format!("{field}: {m}"))?;
        }
        one.choice = None;
        Ok(one)
    }

    /// The base tree with the variables at `x` written into their fields.
    fn tree_at(&self, x: &[f64]) -> Result<toml::Value, String> {
        let mut tree = self.base.clone();
        for (v, &xi) in self.variables.iter().zip(x) {
            for field in &v.fields {
                set_path(&mut tree, field, toml::Value::Float(xi * v.scale))
                    .map_err(|m| format!("{field}: {m}"))?;
            }
        }
        Ok(tree)
    }

    /// A validated case from an edited tree (as a study's variant).
    fn case_from_tree(&self, tree: toml::Value) -> Result<LoadedCase, String> {
        let case: Case = crate::input::from_toml_value(tree.clone())
            .map_err(|e| format!("{e} (base {})", self.base_path.display()))?;
        let text = toml::to_string(&tree).unwrap_or_default();
        LoadedCase::new(case, self.base_path.clone(), text).map_err(|e| e.to_string())
    }

    /// The case at `x` and load `load_n`.
    fn case_at(&self, x: &[f64], load_n: f64) -> Result<LoadedCase, String> {
        let mut tree = self.tree_at(x)?;
        set_path(&mut tree, &self.spec.load_field, toml::Value::Float(load_n))?;
        self.case_from_tree(tree)
    }

    /// "relief_um = 7.5, ..." for messages and labels.
    pub fn describe(&self, x: &[f64]) -> String {
        self.variables
            .iter()
            .zip(x)
            .map(|(v, xi)| format!("{} = {xi}", v.name))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn eval_err(&self, x: &[f64], message: String) -> OptimizeError {
        OptimizeError::Evaluation {
            file: self.file.clone(),
            at: self.describe(x),
            message,
        }
    }

    /// Static STE at the design load (LDP only).
    fn static_at(&self, x: &[f64]) -> Result<StaticOutcome, OptimizeError> {
        let case = self
            .case_at(x, self.design_load_n)
            .map_err(|m| self.eval_err(x, m))?;
        let j = self.mesh;
        let ldp_err = |m: String| self.eval_err(x, format!("meshes[{j}].ldp: {m}"));
        let mut input =
            crate::model::resolved_ldp_input(&case, j).map_err(|e| ldp_err(e.to_string()))?;
        input.analysis.loads_n = vec![self.design_load_n];
        let result = crate::ldp::analyze(&input).map_err(|e| ldp_err(e.to_string()))?;
        let lc = &result.load_cases[0];
        let pp = lc.summary.ste_peak_to_peak_m;
        let h1 = lc
            .harmonics
            .amplitudes_m
            .get(1)
            .copied()
            .unwrap_or(f64::NAN);
        let objective_m = match self.spec.static_objective {
            StaticObjective::StePeakToPeak => pp,
            StaticObjective::SteH1 => h1,
        };
        if !objective_m.is_finite() {
            return Err(ldp_err(
                "the static transmission error is not finite".into(),
            ));
        }
        Ok(StaticOutcome {
            ste_peak_to_peak_m: pp,
            ste_h1_m: h1,
            objective_m,
        })
    }

    /// The dynamic objective of one load's variant result.
    fn load_outcome(&self, load_n: f64, r: &VariantResult) -> LoadOutcome {
        let m = &r.summary.meshes[self.mesh];
        let (mut sum, mut n) = (0.0, 0usize);
        for p in r.sweep.branches.iter().flat_map(|b| &b.points) {
            if let Some(mp) = p.stable_values().and_then(|v| v.meshes.get(self.mesh)) {
                sum += mp.dte_rms_m * mp.dte_rms_m;
                n += 1;
            }
        }
        let dte_rms_m = if n > 0 {
            (sum / n as f64).sqrt()
        } else {
            f64::NAN
        };
        let objective = match self.spec.objective {
            Objective::MaxDslr => m.max_dslr,
            Objective::DteRms => dte_rms_m * 1e6,
            Objective::Mix => {
                let w = self.spec.weights.expect("checked in parse");
                w.max_dslr * m.max_dslr + w.dte_rms_per_um * dte_rms_m * 1e6
            }
        };
        LoadOutcome {
            load_n,
            max_dslr: m.max_dslr,
            max_dslr_speed_rpm: m.max_dslr_speed_rpm,
            dte_rms_m,
            objective,
            not_converged_points: r.summary.not_converged_points,
        }
    }

    /// Combine the objectives at the loads.
    fn combine(&self, loads: &[LoadOutcome]) -> f64 {
        match self.spec.combine {
            Combine::Worst => loads
                .iter()
                .map(|l| l.objective)
                .fold(f64::NEG_INFINITY, f64::max),
            Combine::Mean => loads
                .iter()
                .zip(&self.load_weights)
                .map(|(l, w)| w * l.objective)
                .sum(),
        }
    }

    /// Compute one point (no cache): every load's sweep in parallel, and the static STE.
    fn compute(&self, x: &[f64], dynamic: bool, phase: Phase) -> Result<Evaluation, OptimizeError> {
        let static_ste = self.static_at(x)?;
        if !dynamic {
            return Ok(Evaluation {
                phase,
                x: x.to_vec(),
                loads: None,
                objective: f64::NAN,
                static_ste,
            });
        }
        let loads: Vec<LoadOutcome> = self
            .spec
            .loads_n
            .par_iter()
            .map(|&load_n| {
                let case = self.case_at(x, load_n).map_err(|m| self.eval_err(x, m))?;
                let variant = Variant {
                    label: format!("{}, load {load_n} N", self.describe(x)),
                    parameter_values: x.to_vec(),
                    parameter_text: x.iter().map(|v| v.to_string()).collect(),
                    case,
                };
                let r = run_variant(&self.file, &variant, &|| {})
                    .map_err(|e| self.eval_err(x, format!("load {load_n} N: {e}")))?;
                let out = self.load_outcome(load_n, &r);
                if !out.objective.is_finite() {
                    return Err(self.eval_err(
                        x,
                        format!("load {load_n} N: no speed point has a result, so the objective is undefined"),
                    ));
                }
                Ok(out)
            })
            .collect::<Result<_, _>>()?;
        Ok(Evaluation {
            phase,
            x: x.to_vec(),
            objective: self.combine(&loads),
            loads: Some(loads),
            static_ste,
        })
    }
}

/// The running optimisation: the problem and its cache.
struct Runner<'a> {
    opt: &'a Optimization,
    cache: Mutex<Cache>,
    /// The first failed evaluation (the search stops there).
    failure: Mutex<Option<OptimizeError>>,
}

fn key(x: &[f64], dynamic: bool) -> Key {
    (x.iter().map(|v| v.to_bits()).collect(), dynamic)
}

impl Runner<'_> {
    fn lookup(&self, x: &[f64], dynamic: bool) -> Option<Evaluation> {
        let c = self.cache.lock().expect("cache lock");
        let i = c.index.get(&key(x, dynamic)).copied().or_else(|| {
            // A dynamic evaluation also answers a static question.
            (!dynamic)
                .then(|| c.index.get(&key(x, true)).copied())
                .flatten()
        })?;
        Some(c.history[i].clone())
    }

    fn count(&self, phase: Phase) -> usize {
        let c = self.cache.lock().expect("cache lock");
        c.history.iter().filter(|e| e.phase == phase).count()
    }

    /// Evaluate several points (in parallel, new ones only), recorded in the given order.
    fn evaluate_many(
        &self,
        points: &[Vec<f64>],
        dynamic: bool,
        phase: Phase,
    ) -> Result<Vec<Evaluation>, OptimizeError> {
        let fresh: Vec<Option<Result<Evaluation, OptimizeError>>> = points
            .par_iter()
            .map(|x| {
                if self.lookup(x, dynamic).is_some() {
                    None
                } else {
                    Some(self.opt.compute(x, dynamic, phase))
                }
            })
            .collect();
        let mut out = Vec::new();
        for (x, f) in points.iter().zip(fresh) {
            match f {
                Some(r) => {
                    let e = r?;
                    let mut c = self.cache.lock().expect("cache lock");
                    if !c.index.contains_key(&key(x, dynamic)) {
                        let i = c.history.len();
                        c.index.insert(key(x, dynamic), i);
                        c.history.push(e.clone());
                    }
                    out.push(e);
                }
                None => out.push(self.lookup(x, dynamic).expect("cached")),
            }
        }
        Ok(out)
    }

    fn evaluate(
        &self,
        x: &[f64],
        dynamic: bool,
        phase: Phase,
    ) -> Result<Evaluation, OptimizeError> {
        Ok(self
            .evaluate_many(&[x.to_vec()], dynamic, phase)?
            .pop()
            .expect("one point"))
    }

    /// The value the search minimises at `x` (projected into the bounds).
    fn value(&self, e: &Evaluation, dynamic: bool) -> f64 {
        if dynamic {
            e.objective
        } else {
            e.static_ste.objective_m
        }
    }

    /// The cost of the search at unit coordinates `u` (outside the box: the value at the
    /// projection plus a penalty); a failure or the used budget stop the search.
    fn cost(&self, u: &[f64], dynamic: bool, phase: Phase) -> Result<f64, argmin::core::Error> {
        let clamped: Vec<f64> = u.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        let outside: f64 = u.iter().zip(&clamped).map(|(a, b)| (a - b).abs()).sum();
        if self.failure.lock().expect("failure lock").is_some() {
            // A point failed: the search is over (its error is returned).
            return Err(argmin::core::Error::msg("evaluation failed"));
        }
        let x: Vec<f64> = self
            .opt
            .variables
            .iter()
            .zip(&clamped)
            .map(|(v, &c)| v.at_unit(c))
            .collect();
        if self.lookup(&x, dynamic).is_none() && self.count(phase) >= self.opt.spec.max_evaluations
        {
            return Err(argmin::core::Error::msg(BUDGET));
        }
        match self.evaluate(&x, dynamic, phase) {
            Ok(e) => {
                let f = self.value(&e, dynamic);
                Ok(f + (1.0 + f.abs()) * 10.0 * outside)
            }
            Err(err) => {
                let mut slot = self.failure.lock().expect("failure lock");
                if slot.is_none() {
                    *slot = Some(err);
                }
                Err(argmin::core::Error::msg("evaluation failed"))
            }
        }
    }

    /// The best evaluated point of the given phases.
    fn best(&self, phases: &[Phase], dynamic: bool) -> Option<Evaluation> {
        let c = self.cache.lock().expect("cache lock");
        c.history
            .iter()
            .filter(|e| phases.contains(&e.phase) && (!dynamic || e.loads.is_some()))
            .min_by(|a, b| self.value(a, dynamic).total_cmp(&self.value(b, dynamic)))
            .cloned()
    }

    /// Search one objective; the best point found and why the search stopped.
    fn search(&self, dynamic: bool) -> Result<(Vec<f64>, String), OptimizeError> {
        let opt = self.opt;
        let n = opt.variables.len();
        let phase = if dynamic {
            Phase::Search
        } else {
            Phase::StaticSearch
        };
        let brent = match opt.spec.method {
            Method::Auto => n == 1,
            Method::Brent => true,
            Method::NelderMead => false,
        };
        let scan_phases = [Phase::Scan, phase];
        let outcome = if brent {
            // The scan brackets the best point; Brent refines inside the bracket.
            let v = &opt.variables[0];
            let m = opt.spec.scan_points;
            let grid: Vec<Vec<f64>> = (0..m)
                .map(|k| vec![v.at_unit(k as f64 / (m - 1) as f64)])
                .collect();
            let scan_phase = if dynamic {
                Phase::Scan
            } else {
                Phase::StaticSearch
            };
            let scanned = self.evaluate_many(&grid, dynamic, scan_phase)?;
            let k = (0..m)
                .min_by(|&a, &b| {
                    self.value(&scanned[a], dynamic)
                        .total_cmp(&self.value(&scanned[b], dynamic))
                })
                .expect("scan points >= 3");
            let lo = k.saturating_sub(1) as f64 / (m - 1) as f64;
            let hi = (k + 1).min(m - 1) as f64 / (m - 1) as f64;
            let solver = argmin::solver::brent::BrentOpt::new(lo, hi)
                .set_tolerance(f64::EPSILON.sqrt(), opt.spec.x_tolerance / 3.0);
            let problem = Brent1 {
                runner: self,
                dynamic,
                phase,
            };
            argmin::core::Executor::new(problem, solver)
                .configure(|s| s.max_iters(opt.spec.max_evaluations as u64))
                .run()
                .map(|r| termination(r.state()))
        } else {
            let start: Vec<f64> = opt.variables.iter().map(|v| v.to_unit(v.start)).collect();
            let mut simplex = vec![start.clone()];
            for i in 0..n {
                let mut p = start.clone();
                // A quarter of the range, towards the inside.
                p[i] += if p[i] + 0.25 <= 1.0 { 0.25 } else { -0.25 };
                simplex.push(p);
            }
            let solver = argmin::solver::neldermead::NelderMead::new(simplex)
                .with_sd_tolerance(if dynamic {
                    opt.spec.f_tolerance
                } else {
                    // The static objective is in m: the same relative resolution, about a
                    // nanometre.
                    opt.spec.f_tolerance * 1e-6
                })
                .map_err(|e| OptimizeError::Invalid {
                    file: opt.file.clone(),
                    field: "optimize.f_tolerance".into(),
                    message: e.to_string(),
                })?;
            let problem = NelderMeadCost {
                runner: self,
                dynamic,
                phase,
            };
            argmin::core::Executor::new(problem, solver)
                .configure(|s| s.max_iters(opt.spec.max_evaluations as u64))
                .run()
                .map(|r| termination(r.state()))
        };
        if let Some(e) = self.failure.lock().expect("failure lock").take() {
            return Err(e);
        }
        let reason = match outcome {
            Ok(reason) => reason,
            Err(e) if e.to_string() == BUDGET => format!(
                "evaluation budget used ({} new evaluations)",
                opt.spec.max_evaluations
            ),
            Err(e) => format!("stopped: {e}"),
        };
        let phases: &[Phase] = if brent { &scan_phases } else { &[phase] };
        let best = self.best(phases, dynamic).expect("at least one evaluation");
        Ok((best.x, reason))
    }
}

/// Message of the cost function when `max_evaluations` is reached.
const BUDGET: &str = "evaluation budget used";

fn termination<S: argmin::core::State>(state: &S) -> String {
    match state.get_termination_reason() {
        Some(argmin::core::TerminationReason::SolverConverged) => {
            "converged (tolerance met)".into()
        }
        Some(argmin::core::TerminationReason::MaxItersReached) => {
            "iteration limit (max_evaluations) reached".into()
        }
        Some(r) => r.text().to_string(),
        None => "stopped".into(),
    }
}

/// One variable for Brent (unit coordinate).
struct Brent1<'a, 'b> {
    runner: &'a Runner<'b>,
    dynamic: bool,
    phase: Phase,
}

impl argmin::core::CostFunction for Brent1<'_, '_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, u: &f64) -> Result<f64, argmin::core::Error> {
        self.runner.cost(&[*u], self.dynamic, self.phase)
    }
}

/// Several variables for Nelder-Mead (unit coordinates).
struct NelderMeadCost<'a, 'b> {
    runner: &'a Runner<'b>,
    dynamic: bool,
    phase: Phase,
}

impl argmin::core::CostFunction for NelderMeadCost<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        // Nelder-Mead's first simplex is evaluated with unwrap() inside argmin: never fail
        // there (the budget admits it, see `parse`), record a failure and return a high cost.
        match self.runner.cost(u, self.dynamic, self.phase) {
            Err(e) if e.to_string() != BUDGET => Ok(f64::MAX),
            r => r,
        }
    }
}

/// (f1 - f0) / (x1 - x0); NaN when x1 = x0 (a bound).
fn slope(x0: f64, f0: f64, x1: f64, f1: f64) -> f64 {
    if x1 > x0 {
        (f1 - f0) / (x1 - x0)
    } else {
        f64::NAN
    }
}

/// Run an optimisation: the dynamic search (with its scans), the static search, the dynamic
/// objective at the static optimum, the sensitivity and the trade-off scans.
///
/// # Examples
///
/// ```no_run
/// let o = gearsim::optimize::load(std::path::Path::new("cases/optimize/tip_relief.toml")).unwrap();
/// let r = gearsim::optimize::run(&o).unwrap();
/// println!("optimum {:?}: objective {}", r.dynamic.x, r.dynamic.objective);
/// ```
pub fn run(opt: &Optimization) -> Result<OptimizeResult, OptimizeError> {
    let Some(choice) = &opt.choice else {
        return run_numeric(opt);
    };
    // Each value on its own: the numeric optimisation of the case with that value.
    let mut results = Vec::new();
    for value in &choice.values {
        let one =
            opt.with_choice(&choice.fields, value)
                .map_err(|message| OptimizeError::Invalid {
                    file: opt.file.clone(),
                    field: "optimize.choices[0]".into(),
                    message,
                })?;
        results.push(run_numeric(&one)?);
    }
    let outcomes: Vec<ChoiceOutcome> = choice
        .values
        .iter()
        .zip(&results)
        .map(|(value, r)| ChoiceOutcome {
            value: value.clone(),
            dynamic: r.dynamic.clone(),
            static_optimum: r.static_optimum.clone(),
        })
        .collect();
    // The lowest dynamic optimum; a NaN objective (no converged point) is never the best.
    let key = |r: &OptimizeResult| {
        if r.dynamic.objective.is_nan() {
            f64::INFINITY
        } else {
            r.dynamic.objective
        }
    };
    let best = (0..results.len())
        .min_by(|&a, &b| key(&results[a]).total_cmp(&key(&results[b])))
        .unwrap_or(0);
    let mut r = results.swap_remove(best);
    r.choice = Some(ChoiceResult {
        name: choice.name.clone(),
        best: choice.values[best].clone(),
        outcomes,
    });
    Ok(r)
}

/// The optimisation of the numeric variables (no categorical choice).
fn run_numeric(opt: &Optimization) -> Result<OptimizeResult, OptimizeError> {
    let runner = Runner {
        opt,
        cache: Mutex::new(Cache::default()),
        failure: Mutex::new(None),
    };
    let (x_dyn, why_dyn) = runner.search(true)?;
    let search_count = runner.count(Phase::Search) + runner.count(Phase::Scan);
    let (x_stat, why_stat) = runner.search(false)?;
    let static_count = runner.count(Phase::StaticSearch);
    let at_dyn = runner.evaluate(&x_dyn, true, Phase::Search)?;
    let at_stat = runner.evaluate(&x_stat, true, Phase::StaticOptimum)?;
    let optimum = |e: &Evaluation, evaluations: usize, termination: String| Optimum {
        x: e.x.clone(),
        objective: e.objective,
        loads: e.loads.clone().unwrap_or_default(),
        static_ste: e.static_ste,
        evaluations,
        termination,
    };
    // Sensitivity: +- step along each variable, one-sided at a bound.
    let mut sens_points = Vec::new();
    for (i, v) in opt.variables.iter().enumerate() {
        let step = opt.spec.sensitivity_step * (v.upper - v.lower);
        for s in [-step, step] {
            let mut p = x_dyn.clone();
            p[i] = (p[i] + s).clamp(v.lower, v.upper);
            sens_points.push(p);
        }
    }
    let sens = runner.evaluate_many(&sens_points, true, Phase::Sensitivity)?;
    let sensitivity = opt
        .variables
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let (m, p) = (&sens[2 * i], &sens[2 * i + 1]);
            let dx = p.x[i] - m.x[i];
            Sensitivity {
                variable: v.name.clone(),
                x_minus: m.x[i],
                x_plus: p.x[i],
                objective_minus: m.objective,
                objective_plus: p.objective,
                derivative: (p.objective - m.objective) / dx,
                slope_below: slope(m.x[i], m.objective, x_dyn[i], at_dyn.objective),
                slope_above: slope(x_dyn[i], at_dyn.objective, p.x[i], p.objective),
                static_minus_m: m.static_ste.objective_m,
                static_plus_m: p.static_ste.objective_m,
                static_derivative: (p.static_ste.objective_m - m.static_ste.objective_m) / dx,
            }
        })
        .collect();
    // Trade-off scans: the whole range of each variable through the dynamic optimum (for one
    // variable with Brent, the search's own scan).
    let m = opt.spec.scan_points;
    let mut scans = Vec::new();
    for (i, v) in opt.variables.iter().enumerate() {
        let points: Vec<Vec<f64>> = (0..m)
            .map(|k| {
                let mut p = x_dyn.clone();
                p[i] = v.at_unit(k as f64 / (m - 1) as f64);
                p
            })
            .collect();
        let evals = runner.evaluate_many(&points, true, Phase::Scan)?;
        scans.push(Scan {
            variable: v.name.clone(),
            x: evals.iter().map(|e| e.x[i]).collect(),
            objective: evals.iter().map(|e| e.objective).collect(),
            ste_peak_to_peak_m: evals
                .iter()
                .map(|e| e.static_ste.ste_peak_to_peak_m)
                .collect(),
            static_objective_m: evals.iter().map(|e| e.static_ste.objective_m).collect(),
        });
    }
    let history = runner.cache.into_inner().expect("cache lock").history;
    let n = opt.variables.len();
    Ok(OptimizeResult {
        name: opt.name.clone(),
        title: opt.title.clone(),
        objective: opt.spec.objective,
        static_objective: opt.spec.static_objective,
        combine: opt.spec.combine,
        method: match (opt.spec.method, n) {
            (Method::Auto, 1) | (Method::Brent, _) => "scan + Brent",
            _ => "Nelder-Mead",
        },
        variables: opt.variables.clone(),
        loads_n: opt.spec.loads_n.clone(),
        design_load_n: opt.design_load_n,
        mesh_name: opt.mesh_name.clone(),
        dynamic: optimum(&at_dyn, search_count, why_dyn),
        static_optimum: optimum(&at_stat, static_count, why_stat),
        sensitivity,
        scans,
        history,
        choice: None,
    })
}
