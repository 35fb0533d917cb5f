//! Parameter studies (`gearsim study`, thesis chapter V): one base case, one or more varied
//! case-file fields, a speed sweep per variant, and a summary per variant with optional
//! empirical fits (thesis eqs. 5.1-5.3: log10(max DSLR) = a + b log10(m) [+ c log10^2(m)]).
//!
//! A study file (TOML, every table `deny_unknown_fields`) names the base case, optional fixed
//! edits of it (`set`, `remove`, `[analysis]` overrides) and `[[vary]]` entries. A variant is
//! made by editing the base case's `toml::Value` tree at field paths such as
//! `meshes[0].static_load_n` or `meshes[0].ldp.pinion.tip_relief` (tables by key, arrays by
//! index; a missing key in an existing table is created, so optional fields can be set; an
//! index past the end of an array is an error), then deserialising it to [`Case`] and
//! validating it into a [`LoadedCase`] ([`LoadedCase::new`]). So every field of the case file
//! can be varied, and variants that change the gear geometry go through the load-distribution
//! analysis again (`ste.kind = "ldp"`): their STE and mean mesh stiffness follow the module,
//! centre distance or relief, as LDP did for the thesis.
//!
//! Variants are the cartesian product of the vary entries (the first entry varies slowest);
//! fields that must move together (a module change: LDP module of both members, pitch and base
//! diameters, centre distance) go in one entry with `fields = [...]` and `values` a list of
//! lists. Variants run in parallel (rayon, outer level only); results keep the variant order.
//!
//! The summary is per mesh and the maxima are taken over every branch
//! (up and down sweeps) and every converged speed point.

pub mod montecarlo;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub mod shard;
pub use shard::{merge, merge_from, run_shard, Shard, ShardResult};

use crate::case::{Case, LoadedCase, SteSource};
use crate::hb::ContactRegime;
use crate::ldp::{LdpResult, PositionResult};
use crate::linalg::least_squares;
use crate::model::Model;
pub use crate::sweep::mesh_column;
use crate::sweep::{PointStatus, SweepOptions, SweepResult};

/// A study that cannot be read or run; every variant names the study file.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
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
    /// A variant whose edited case is not a valid case (bad path, bad value, failed validation).
    #[error("{}: vary[{entry}] ({field}), variant \"{variant}\": {message}", file.display())]
    Variant {
        file: PathBuf,
        entry: usize,
        field: String,
        variant: String,
        message: String,
    },
    /// A valid variant whose model or sweep failed.
    #[error("{}: variant \"{variant}\": {message}", file.display())]
    Run {
        file: PathBuf,
        variant: String,
        message: String,
    },
    /// A shard file that cannot be read, belongs to another study, or a set of shards that
    /// does not cover the study exactly once ([`shard`]).
    #[error("{}: {message}", file.display())]
    Shard { file: PathBuf, message: String },
}

/// The study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Base case file, relative to the study file.
    pub base: PathBuf,
    /// Free text for plots and tables.
    #[serde(default)]
    pub title: String,
    /// Fixed edits of the base before the variants: field path -> value.
    #[serde(default)]
    pub set: toml::Table,
    /// Fields removed from the base (e.g. `meshes[0].mesh_stiffness_n_per_m` when the STE comes
    /// from the load-distribution analysis, or a gear's mass/inertia overrides).
    #[serde(default)]
    pub remove: Vec<String>,
    /// Keys merged into the base's `[analysis]` table (speeds, harmonics, sweep, ...).
    #[serde(default)]
    pub analysis: toml::Table,
    /// Varied parameters; variants are their cartesian product.
    #[serde(default)]
    pub vary: Vec<Vary>,
    /// A tolerance Monte Carlo study instead of `[[vary]]`: each sample is a variant
    /// (docs/montecarlo.md).
    #[serde(default)]
    pub monte_carlo: Option<montecarlo::MonteCarloSpec>,
    /// Optional empirical fits of a summary column against another.
    #[serde(default)]
    pub regression: Vec<RegressionSpec>,
}

/// One varied parameter (or several fields moving together).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vary {
    /// A single field path.
    #[serde(default)]
    pub field: Option<String>,
    /// Several field paths set together; then each value is a list with one entry per field.
    #[serde(default)]
    pub fields: Option<Vec<String>>,
    /// The values (TOML values of the field's type).
    #[serde(default)]
    pub values: Option<Vec<toml::Value>>,
    /// Or a numeric range, stop included.
    #[serde(default)]
    pub range: Option<RangeSpec>,
    /// Name of this parameter in labels and the summary column (default: the first field path).
    #[serde(default)]
    pub label: Option<String>,
    /// Numbers shown for each value in labels, the summary and regressions (e.g. the module in
    /// mm when the fields are lengths in m). Default: the value itself when it is a number.
    #[serde(default)]
    pub label_values: Option<Vec<f64>>,
}

/// `range = { start, stop, step }`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
}

/// `[[regression]]`: y against x, both summary columns (a vary entry's label is one).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegressionSpec {
    pub x: String,
    #[serde(default = "default_y")]
    pub y: String,
}

fn default_y() -> String {
    "max_dslr".to_string()
}

/// A study ready to run: the parsed file and the variants' cases.
#[derive(Debug, Clone)]
pub struct Study {
    pub file: PathBuf,
    /// Text of the study file (hashed into the output manifest).
    pub text: String,
    pub name: String,
    pub spec: StudyFile,
    /// Names of the varied parameters (one per vary entry).
    pub parameters: Vec<String>,
    pub variants: Vec<Variant>,
    /// The seeds and drawn values of a Monte Carlo study (its variants are the samples).
    pub monte_carlo: Option<montecarlo::MonteCarloPlan>,
}

/// One variant: its label, the shown parameter values and the validated case.
#[derive(Debug, Clone)]
pub struct Variant {
    pub label: String,
    /// One per vary entry: the number shown (NaN when the value is not a number).
    pub parameter_values: Vec<f64>,
    /// One per vary entry: the value as written (TOML text).
    pub parameter_text: Vec<String>,
    pub case: LoadedCase,
}

/// One path step.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

/// Parse `meshes[0].ldp.pinion.tip_relief` into steps.
fn parse_path(path: &str) -> Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    if path.trim().is_empty() {
        return Err("empty field path".into());
    }
    for piece in path.split('.') {
        let (name, mut rest) = match piece.find('[') {
            Some(i) => (&piece[..i], &piece[i..]),
            None => (piece, ""),
        };
        if name.is_empty() && steps.is_empty() {
            return Err(format!("\"{path}\": a path starts with a key"));
        }
        if !name.is_empty() {
            steps.push(Step::Key(name.to_string()));
        } else if rest.is_empty() {
            return Err(format!("\"{path}\": empty key"));
        }
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("\"{path}\": bad index in \"{piece}\""))?;
            let idx: usize = rest[1..close]
                .trim()
                .parse()
                .map_err(|_| format!("\"{path}\": bad index in \"{piece}\""))?;
            steps.push(Step::Index(idx));
            rest = &rest[close + 1..];
        }
    }
    Ok(steps)
}

fn describe(steps: &[Step]) -> String {
    let mut s = String::new();
    for st in steps {
        match st {
            Step::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Step::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    if s.is_empty() {
        "(root)".into()
    } else {
        s
    }
}

/// Walk to the parent of the last step; missing tables on the way are not created (a missing
/// intermediate key is an error) except for the last key of the path.
fn parent_mut<'a>(
    root: &'a mut toml::Value,
    steps: &[Step],
) -> Result<&'a mut toml::Value, String> {
    let mut cur = root;
    for (i, st) in steps[..steps.len() - 1].iter().enumerate() {
        let here = describe(&steps[..i]);
        cur = match st {
            Step::Key(k) => match cur {
                toml::Value::Table(t) => {
                    if !t.contains_key(k) {
                        // Create intermediate sub-tables such as `meshes[0].ldp.pinion.lead`
                        // only when the next step is a key (an array index cannot be created).
                        match steps[i + 1] {
                            Step::Key(_) => {
                                t.insert(k.clone(), toml::Value::Table(toml::Table::new()));
                            }
                            Step::Index(_) => return Err(format!("{} has no array \"{k}\"", here)),
                        }
                    }
                    t.get_mut(k).expect("inserted above")
                }
                _ => return Err(format!("{here} is not a table, so it has no key \"{k}\"")),
            },
            Step::Index(n) => match cur {
                toml::Value::Array(a) => {
                    let len = a.len();
                    a.get_mut(*n).ok_or_else(|| {
                        format!("index {n} is past the end of {here}, which has {len} entries")
                    })?
                }
                _ => return Err(format!("{here} is not an array, so it has no index [{n}]")),
            },
        };
    }
    Ok(cur)
}

/// Set `path` in `root` to `value`.
pub fn set_path(root: &mut toml::Value, path: &str, value: toml::Value) -> Result<(), String> {
    let steps = parse_path(path)?;
    let parent = parent_mut(root, &steps)?;
    let here = describe(&steps[..steps.len() - 1]);
    match (steps.last().expect("non-empty"), parent) {
        (Step::Key(k), toml::Value::Table(t)) => {
            t.insert(k.clone(), value);
            Ok(())
        }
        (Step::Index(n), toml::Value::Array(a)) => {
            let len = a.len();
            let slot = a.get_mut(*n).ok_or_else(|| {
                format!("index {n} is past the end of {here}, which has {len} entries")
            })?;
            *slot = value;
            Ok(())
        }
        (Step::Key(k), _) => Err(format!("{here} is not a table, so it has no key \"{k}\"")),
        (Step::Index(n), _) => Err(format!("{here} is not an array, so it has no index [{n}]")),
    }
}

/// Remove `path` from `root` (it must exist).
pub fn remove_path(root: &mut toml::Value, path: &str) -> Result<(), String> {
    let steps = parse_path(path)?;
    let parent = parent_mut(root, &steps)?;
    match (steps.last().expect("non-empty"), parent) {
        (Step::Key(k), toml::Value::Table(t)) => t
            .remove(k)
            .map(|_| ())
            .ok_or_else(|| format!("there is no field \"{path}\" to remove")),
        _ => Err(format!("\"{path}\": only table keys can be removed")),
    }
}

fn value_number(v: &toml::Value) -> f64 {
    match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        _ => f64::NAN,
    }
}

fn short_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{f}"),
        toml::Value::Integer(i) => format!("{i}"),
        other => other.to_string(),
    }
}

/// Read a study file and build (and validate) every variant's case.
pub fn load(path: &Path) -> Result<Study, StudyError> {
    let text = crate::input::read_text(path).map_err(|message| StudyError::Io {
        file: path.to_path_buf(),
        message,
    })?;
    parse(&text, path)
}

/// Largest number of variants of one study (each is a whole sweep).
pub const MAX_VARIANTS: usize = 10_000;

/// Where a TOML value holds a non-finite float: "" for the value itself, "[i]" or ".key" (and
/// deeper) inside arrays and tables; None when every number is finite.
fn non_finite_in(v: &toml::Value) -> Option<String> {
    match v {
        toml::Value::Float(x) if !x.is_finite() => Some(String::new()),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| non_finite_in(x).map(|at| format!("[{i}]{at}"))),
        toml::Value::Table(t) => t
            .iter()
            .find_map(|(k, x)| non_finite_in(x).map(|at| format!(".{k}{at}"))),
        _ => None,
    }
}

/// The base case of a study-like file (`base` relative to the file at `path`) read into a TOML
/// tree and edited by the file's `set`, `remove` and `[analysis]` entries, in that order: the
/// base's path and the edited tree, or the field to blame and what is wrong. Shared by the
/// study and the optimisation files (`gearsim::optimize`).
pub fn edited_base(
    path: &Path,
    base: &Path,
    set: &toml::Table,
    remove: &[String],
    analysis: &toml::Table,
) -> Result<(PathBuf, toml::Value), (String, String)> {
    let invalid = |field: &str, message: String| (field.to_string(), message);
    let base_path = if base.is_absolute() {
        base.to_path_buf()
    } else {
        path.parent().unwrap_or(Path::new(".")).join(base)
    };
    let base_text = crate::input::read_text(&base_path)
        .map_err(|e| invalid("base", format!("{}: cannot read: {e}", base_path.display())))?;
    let mut base: toml::Value = toml::from_str::<toml::Table>(&base_text)
        .map(toml::Value::Table)
        .map_err(|e| invalid("base", format!("{}: {}", base_path.display(), e.message())))?;
    // A vary entry may overwrite a [set] or [analysis] value in every variant, so the
    // variants' validation would never see a NaN written there: refuse it here.
    for (table, entries) in [("set", set), ("analysis", analysis)] {
        for (k, v) in entries {
            if let Some(at) = non_finite_in(v) {
                return Err(invalid(
                    &format!("{table}.\"{k}\"{at}"),
                    "must be a finite number".into(),
                ));
            }
        }
    }
    for (k, v) in set {
        set_path(&mut base, k, v.clone()).map_err(|m| invalid(&format!("set.\"{k}\""), m))?;
    }
    for (i, k) in remove.iter().enumerate() {
        remove_path(&mut base, k).map_err(|m| invalid(&format!("remove[{i}]"), m))?;
    }
    for (k, v) in analysis {
        set_path(&mut base, &format!("analysis.{k}"), v.clone())
            .map_err(|m| invalid(&format!("analysis.{k}"), m))?;
    }
    Ok((base_path, base))
}

/// Parse study text; `path` names it in messages and anchors the relative base path.
pub fn parse(text: &str, path: &Path) -> Result<Study, StudyError> {
    let file = path.to_path_buf();
    let invalid = |field: &str, message: String| StudyError::Invalid {
        file: file.clone(),
        field: field.to_string(),
        message,
    };
    let spec: StudyFile = crate::input::from_toml(text).map_err(|e| StudyError::Syntax {
        file: file.clone(),
        message: format!("line {}: {e}", e.line),
    })?;
    let (base_path, base) = edited_base(path, &spec.base, &spec.set, &spec.remove, &spec.analysis)
        .map_err(|(field, message)| invalid(&field, message))?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "study".into());
    if let Some(mc) = &spec.monte_carlo {
        if !spec.vary.is_empty() {
            return Err(invalid(
                "monte_carlo",
                "give [monte_carlo] or [[vary]], not both".into(),
            ));
        }
        let (parameters, variants, plan) =
            montecarlo::build(mc, &spec.regression, &base, &base_path, &file)?;
        return Ok(Study {
            name,
            file,
            text: text.to_string(),
            parameters,
            spec,
            variants,
            monte_carlo: Some(plan),
        });
    }
    if spec.vary.is_empty() {
        return Err(invalid(
            "vary",
            "at least one [[vary]] entry is needed".into(),
        ));
    }
    // Each entry: (fields, values as per-field lists, shown numbers, label).
    struct Entry {
        fields: Vec<String>,
        values: Vec<Vec<toml::Value>>,
        shown: Vec<f64>,
        text: Vec<String>,
        label: String,
    }
    let mut entries = Vec::new();
    for (i, v) in spec.vary.iter().enumerate() {
        let f = |k: &str| format!("vary[{i}].{k}");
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
        for p in &fields {
            parse_path(p).map_err(|m| invalid(&f("field"), m))?;
        }
        let raw: Vec<toml::Value> = match (&v.values, &v.range) {
            (Some(vals), None) => vals.clone(),
            (None, Some(r)) => {
                if !(r.step.is_finite() && r.step > 0.0 && r.start.is_finite() && r.stop >= r.start)
                {
                    return Err(invalid(
                        &f("range"),
                        format!(
                            "needs finite start <= stop and step > 0, got start {} stop {} step {}",
                            r.start, r.stop, r.step
                        ),
                    ));
                }
                let n = ((r.stop - r.start) / r.step + 1e-9).floor() as usize + 1;
                if n > 10_000 {
                    return Err(invalid(
                        &f("range"),
                        format!("gives {n} values (at most 10000)"),
                    ));
                }
                (0..n)
                    .map(|k| toml::Value::Float(r.start + k as f64 * r.step))
                    .collect()
            }
            (Some(_), Some(_)) => {
                return Err(invalid(
                    &f("range"),
                    "give values or range, not both".into(),
                ))
            }
            (None, None) => return Err(invalid(&f("values"), "is required (or range)".into())),
        };
        if raw.is_empty() {
            return Err(invalid(&f("values"), "is empty".into()));
        }
        let mut values = Vec::new();
        for (k, val) in raw.iter().enumerate() {
            if fields.len() == 1 {
                values.push(vec![val.clone()]);
            } else {
                match val {
                    toml::Value::Array(a) if a.len() == fields.len() => values.push(a.clone()),
                    _ => {
                        return Err(invalid(
                            &f(&format!("values[{k}]")),
                            format!("must be a list of {} values, one per field", fields.len()),
                        ))
                    }
                }
            }
        }
        let shown = match &v.label_values {
            Some(s) if s.len() == values.len() => {
                if let Some(k) = s.iter().position(|v| !v.is_finite()) {
                    return Err(invalid(
                        &f(&format!("label_values[{k}]")),
                        format!("must be a finite number, got {}", s[k]),
                    ));
                }
                s.clone()
            }
            Some(s) => {
                return Err(invalid(
                    &f("label_values"),
                    format!(
                        "has {} entries but there are {} values",
                        s.len(),
                        values.len()
                    ),
                ))
            }
            None => values.iter().map(|vs| value_number(&vs[0])).collect(),
        };
        let text = values
            .iter()
            .zip(&shown)
            .map(|(vs, s)| {
                if s.is_finite() {
                    format!("{s}")
                } else {
                    short_text(&vs[0])
                }
            })
            .collect();
        entries.push(Entry {
            label: v.label.clone().unwrap_or_else(|| fields[0].clone()),
            fields,
            values,
            shown,
            text,
        });
    }
    // Cartesian product, first entry slowest; counted before it is built.
    let count = entries.iter().fold(1f64, |n, e| n * e.values.len() as f64);
    if count > MAX_VARIANTS as f64 {
        return Err(invalid(
            "vary",
            format!("the product of the vary entries gives {count:.0} variants, above the limit of {MAX_VARIANTS}: vary fewer values at once, or split the study"),
        ));
    }
    let mut combos: Vec<Vec<usize>> = vec![vec![]];
    for e in &entries {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                (0..e.values.len()).map(move |k| {
                    let mut c = c.clone();
                    c.push(k);
                    c
                })
            })
            .collect();
    }
    let mut variants = Vec::new();
    for combo in combos {
        let label = entries
            .iter()
            .zip(&combo)
            .map(|(e, &k)| format!("{}={}", e.label, e.text[k]))
            .collect::<Vec<_>>()
            .join(", ");
        let mut tree = base.clone();
        for (ei, (e, &k)) in entries.iter().zip(&combo).enumerate() {
            for (field, val) in e.fields.iter().zip(&e.values[k]) {
                set_path(&mut tree, field, val.clone()).map_err(|message| StudyError::Variant {
                    file: file.clone(),
                    entry: ei,
                    field: field.clone(),
                    variant: label.clone(),
                    message,
                })?;
            }
        }
        // The vary entry to blame: the one whose field is (a prefix of) the failing field, or
        // whose last key a serde message names; else the last entry.
        let blame = |failing: &str| -> usize {
            let unknown = failing
                .split_once("unknown field `")
                .and_then(|(_, rest)| rest.split_once('`'))
                .map(|(name, _)| name.to_string());
            let hit = entries.iter().position(|e| {
                e.fields.iter().any(|f| match &unknown {
                    Some(name) => f
                        .rsplit('.')
                        .next()
                        .is_some_and(|last| last.split('[').next() == Some(name.as_str())),
                    None => {
                        failing == f
                            || failing.starts_with(&format!("{f}."))
                            || failing.starts_with(&format!("{f}["))
                            || f.starts_with(&format!("{failing}."))
                    }
                })
            });
            hit.unwrap_or(entries.len().saturating_sub(1))
        };
        let variant_err = |failing: &str, message: String| {
            let entry = blame(failing);
            StudyError::Variant {
                file: file.clone(),
                entry,
                field: entries[entry].fields.join(", "),
                variant: label.clone(),
                message,
            }
        };
        let case: Case = crate::input::from_toml_value(tree.clone()).map_err(|e| {
            variant_err(
                &e.to_string(),
                format!("{e} (base {})", base_path.display()),
            )
        })?;
        let text = toml::to_string(&tree).unwrap_or_default();
        let case = LoadedCase::new(case, base_path.clone(), text)
            .map_err(|e| variant_err(&e.path, e.to_string()))?;
        variants.push(Variant {
            parameter_values: entries
                .iter()
                .zip(&combo)
                .map(|(e, &k)| e.shown[k])
                .collect(),
            parameter_text: entries
                .iter()
                .zip(&combo)
                .map(|(e, &k)| e.text[k].clone())
                .collect(),
            label,
            case,
        });
    }
    let columns = numeric_columns(&variants);
    for (i, r) in spec.regression.iter().enumerate() {
        let known =
            |c: &str| entries.iter().any(|e| e.label == c) || columns.iter().any(|k| k == c);
        for (axis, name) in [("x", &r.x), ("y", &r.y)] {
            if !known(name) {
                return Err(invalid(
                    &format!("regression[{i}].{axis}"),
                    format!(
                        "\"{name}\" is neither a vary label nor a summary column ({})",
                        columns.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(Study {
        name,
        file,
        text: text.to_string(),
        parameters: entries.iter().map(|e| e.label.clone()).collect(),
        spec,
        variants,
        monte_carlo: None,
    })
}

/// Numeric summary columns (usable in regressions). All but [`SYSTEM_SUMMARY_NUMERIC`] are per
/// mesh: for a case with several meshes they are `<mesh>_<column>`, one per mesh.
pub const SUMMARY_NUMERIC: [&str; 11] = [
    "mesh_mode_resonance_rpm",
    "max_dslr",
    "max_dslr_speed_rpm",
    "resonance_speed_rpm",
    "min_dslr",
    "separation_onset_rpm",
    "max_dte_peak_to_peak_m",
    "max_bearing_dynamic_force_n",
    "mean_mesh_stiffness_n_per_m",
    "ste_peak_to_peak_m",
    "ste_h1_m",
];

/// The numeric summary columns of the whole system; the others of [`SUMMARY_NUMERIC`] are per
/// mesh ([`MeshSummary`]).
pub const SYSTEM_SUMMARY_NUMERIC: [&str; 2] =
    ["mesh_mode_resonance_rpm", "max_bearing_dynamic_force_n"];

/// The numeric summary columns of a study's variants: per-mesh ones named after the meshes
/// when there are several (every variant has the base case's meshes).
fn numeric_columns(variants: &[Variant]) -> Vec<String> {
    let mesh_names: Vec<String> = variants
        .first()
        .map(|v| {
            v.case
                .case()
                .meshes
                .iter()
                .map(|m| m.name.clone())
                .collect()
        })
        .unwrap_or_default();
    SUMMARY_NUMERIC
        .iter()
        .flat_map(|c| {
            if is_mesh_column(c) && mesh_names.len() != 1 {
                mesh_names
                    .iter()
                    .map(|m| mesh_column(m, mesh_names.len(), c))
                    .collect()
            } else {
                vec![c.to_string()]
            }
        })
        .collect()
}

/// `name` is a per-mesh numeric summary column (by its unprefixed name).
pub fn is_mesh_column(name: &str) -> bool {
    SUMMARY_NUMERIC.contains(&name) && !SYSTEM_SUMMARY_NUMERIC.contains(&name)
}

/// STE and mesh stiffness over one mesh cycle of one mesh of a variant (from its LDP table, at
/// the mesh's static load).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LdpCurves {
    pub mesh_cycle_fraction: Vec<f64>,
    pub ste_m: Vec<f64>,
    pub mesh_stiffness_n_per_m: Vec<f64>,
    /// Amplitudes of harmonics 1..H of the mesh frequency (m).
    pub harmonic_amplitudes_m: Vec<f64>,
    pub ste_peak_to_peak_m: f64,
    pub mean_mesh_stiffness_n_per_m: f64,
    pub contact_ratio: f64,
    pub operating_pressure_angle_deg: f64,
}

/// Summary of one mesh of a variant, over every branch of its sweep.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MeshSummary {
    /// The mesh's name in the case.
    pub name: String,
    /// Largest max DSLR of the motion (stable periodic solutions, and the time integration
    /// where there is no stable periodic motion), and its speed (rpm).
    pub max_dslr: f64,
    pub max_dslr_speed_rpm: f64,
    /// Speed of the main resonance (rpm): the largest DSLR near the gear-pair mode's
    /// resonance speed, see [`main_resonance_speed`].
    pub resonance_speed_rpm: f64,
    /// Smallest min DSLR of the motion.
    pub min_dslr: f64,
    /// Lowest speed where min DSLR reaches 0 (teeth separate) (rpm); NaN if never.
    pub separation_onset_rpm: f64,
    /// Contact regime at the max DSLR (None: there the motion is not periodic).
    pub regime_at_max: Option<ContactRegime>,
    /// Largest DTE peak-to-peak of the periodic solutions (m).
    pub max_dte_peak_to_peak_m: f64,
    /// Mean mesh stiffness (N/m): the LDP table's with `ste = "ldp"`, else the case's.
    pub mean_mesh_stiffness_n_per_m: f64,
    /// STE peak-to-peak and first-harmonic amplitude of the LDP table (m); NaN without one.
    pub ste_peak_to_peak_m: f64,
    pub ste_h1_m: f64,
}

impl MeshSummary {
    fn new(name: String) -> Self {
        MeshSummary {
            name,
            max_dslr: f64::NAN,
            max_dslr_speed_rpm: f64::NAN,
            resonance_speed_rpm: f64::NAN,
            min_dslr: f64::NAN,
            separation_onset_rpm: f64::NAN,
            regime_at_max: None,
            max_dte_peak_to_peak_m: f64::NAN,
            mean_mesh_stiffness_n_per_m: f64::NAN,
            ste_peak_to_peak_m: f64::NAN,
            ste_h1_m: f64::NAN,
        }
    }

    /// Value of a per-mesh numeric column ([`is_mesh_column`]) by its unprefixed name.
    pub fn column(&self, name: &str) -> Option<f64> {
        Some(match name {
            "max_dslr" => self.max_dslr,
            "max_dslr_speed_rpm" => self.max_dslr_speed_rpm,
            "resonance_speed_rpm" => self.resonance_speed_rpm,
            "min_dslr" => self.min_dslr,
            "separation_onset_rpm" => self.separation_onset_rpm,
            "max_dte_peak_to_peak_m" => self.max_dte_peak_to_peak_m,
            "mean_mesh_stiffness_n_per_m" => self.mean_mesh_stiffness_n_per_m,
            "ste_peak_to_peak_m" => self.ste_peak_to_peak_m,
            "ste_h1_m" => self.ste_h1_m,
            _ => return None,
        })
    }
}

/// Summary of one variant: every mesh's (named, in case order) and the system's.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VariantSummary {
    /// Per mesh, in the case's order.
    pub meshes: Vec<MeshSummary>,
    /// Largest dynamic bearing force of the stable periodic solutions (N), and its bearing.
    pub max_bearing_dynamic_force_n: f64,
    pub max_force_bearing: String,
    /// Points where nothing converged (solver failures).
    pub not_converged_points: usize,
    /// Points without stable periodic motion (traced sweeps): their DSLR is the time
    /// integration's, and they count in the maxima above.
    pub not_periodic_points: usize,
    /// Points whose periodic solution is unstable (stepped sweeps with a stability verdict):
    /// left out of the maxima, the motion does not happen.
    pub unstable_points: usize,
    /// Linear gear-pair (mesh) mode: the elastic mode with the largest mesh strain-energy
    /// share (of all meshes together), at the mean mesh stiffness (Hz), and the driver speed
    /// at which the fundamental of the excitation meets it, 60 f / (fundamental per driver
    /// revolution): for a single mesh 60 f / z, the thesis's "torsional resonance" (Table
    /// 5.8). Whole-system quantities.
    pub mesh_mode_hz: f64,
    pub mesh_mode_resonance_rpm: f64,
}

impl VariantSummary {
    /// Value of a numeric summary column by name: a system column, a per-mesh column by its
    /// own name for a single mesh, or `<mesh>_<column>` (see [`mesh_column`]).
    pub fn column(&self, name: &str) -> Option<f64> {
        match name {
            "max_bearing_dynamic_force_n" => return Some(self.max_bearing_dynamic_force_n),
            "mesh_mode_resonance_rpm" => return Some(self.mesh_mode_resonance_rpm),
            _ => {}
        }
        let n = self.meshes.len();
        self.meshes.iter().find_map(|m| {
            SUMMARY_NUMERIC
                .iter()
                .filter(|c| is_mesh_column(c))
                .find(|c| mesh_column(&m.name, n, c) == name)
                .and_then(|c| m.column(c))
        })
    }
}

/// Everything one variant produced.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VariantResult {
    pub label: String,
    pub parameter_values: Vec<f64>,
    pub parameter_text: Vec<String>,
    pub sweep: SweepResult,
    /// Per mesh (case order), its load-distribution curves (None: no LDP table).
    pub ldp: Vec<Option<LdpCurves>>,
    pub summary: VariantSummary,
}

/// A fit y = f(x): linear, log10-log10 linear or log10-log10 quadratic.
#[derive(Debug, Clone)]
pub struct Fit {
    pub x: String,
    pub y: String,
    /// "linear", "log_log_linear", "log_log_quadratic".
    pub kind: &'static str,
    /// Coefficients c0, c1, (c2) of c0 + c1 u + c2 u^2 with u = x or log10 x (and y or log10 y).
    pub coefficients: Vec<f64>,
    /// Coefficient of determination in the fitted variables.
    pub r_squared: f64,
    pub points: usize,
}

/// Result of a whole study.
#[derive(Debug, Clone)]
pub struct StudyResult {
    pub title: String,
    pub name: String,
    pub parameters: Vec<String>,
    pub variants: Vec<VariantResult>,
    pub fits: Vec<Fit>,
    /// Percentiles, convergence and seeds of a Monte Carlo study.
    pub monte_carlo: Option<montecarlo::MonteCarloResult>,
}

impl StudyResult {
    /// Column `name` over the variants: a vary label or a summary column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        if let Some(i) = self.parameters.iter().position(|p| p == name) {
            return Some(
                self.variants
                    .iter()
                    .map(|v| v.parameter_values[i])
                    .collect(),
            );
        }
        self.variants
            .iter()
            .map(|v| v.summary.column(name))
            .collect()
    }
}

/// Least squares polynomial of `degree` (1 or 2) through (u, w); returns coefficients and R^2.
/// `None` with fewer points than coefficients or too few distinct u to fix them.
pub fn polyfit(u: &[f64], w: &[f64], degree: usize) -> Option<(Vec<f64>, f64)> {
    let n = degree + 1;
    // Pairs (u_i, w_i), as zipped.
    let rows = u.len().min(w.len());
    if rows < n {
        return None;
    }
    // QR on the Vandermonde matrix (rows 1, u, u^2), not the normal equations, whose
    // condition number is the square of it.
    let vandermonde: Vec<f64> = u[..rows]
        .iter()
        .flat_map(|&x| (0..n).map(move |k| x.powi(k as i32)))
        .collect();
    let coef = least_squares(&vandermonde, rows, n, &w[..rows])?;
    let mean = w.iter().sum::<f64>() / w.len() as f64;
    let ss_tot: f64 = w.iter().map(|y| (y - mean).powi(2)).sum();
    let ss_res: f64 = u
        .iter()
        .zip(w)
        .map(|(&x, &y)| {
            let f: f64 = coef
                .iter()
                .enumerate()
                .map(|(k, c)| c * x.powi(k as i32))
                .sum();
            (y - f).powi(2)
        })
        .sum();
    let r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        1.0
    };
    if coef.iter().all(|c| c.is_finite()) {
        Some((coef, r2))
    } else {
        None
    }
}

/// The three fits of thesis eqs. 5.1-5.3 for y against x (non-finite points dropped; log fits
/// only on positive points).
pub fn fits(x_name: &str, y_name: &str, x: &[f64], y: &[f64]) -> Vec<Fit> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    let logs: Vec<(f64, f64)> = pts
        .iter()
        .filter(|(a, b)| *a > 0.0 && *b > 0.0)
        .map(|(a, b)| (a.log10(), b.log10()))
        .collect();
    let mut out = Vec::new();
    let mut push = |kind: &'static str, p: &[(f64, f64)], degree: usize| {
        let (u, w): (Vec<f64>, Vec<f64>) = p.iter().copied().unzip();
        if let Some((coefficients, r_squared)) = polyfit(&u, &w, degree) {
            out.push(Fit {
                x: x_name.to_string(),
                y: y_name.to_string(),
                kind,
                coefficients,
                r_squared,
                points: p.len(),
            });
        }
    };
    push("linear", &pts, 1);
    push("log_log_linear", &logs, 1);
    push("log_log_quadratic", &logs, 2);
    out
}

impl Fit {
    /// Evaluate the fit at x.
    pub fn eval(&self, x: f64) -> f64 {
        let u = if self.kind == "linear" { x } else { x.log10() };
        let w: f64 = self
            .coefficients
            .iter()
            .enumerate()
            .map(|(k, c)| c * u.powi(k as i32))
            .sum();
        if self.kind == "linear" {
            w
        } else {
            10f64.powf(w)
        }
    }
}

/// The load-distribution curves of mesh `j` of `loaded` (None: it has no LDP table), its
/// supports resolved as the case runs them (`model::resolved_ldp_input`).
fn ldp_curves(loaded: &LoadedCase, j: usize) -> Result<Option<LdpCurves>, String> {
    let case = loaded.case();
    let Some(mesh) = case.meshes.get(j) else {
        return Ok(None);
    };
    if mesh.ldp.is_none() {
        return Ok(None);
    }
    let mut input = crate::model::resolved_ldp_input(loaded, j).map_err(|e| e.to_string())?;
    input.analysis.loads_n = vec![mesh.static_load_n];
    // Harmonics of the record: N per mesh harmonic over a hunting cycle of N mesh cycles.
    input.analysis.harmonics = input.analysis.harmonics.max(case.analysis.harmonics)
        * crate::mesh::excitation::hunting_mesh_cycles(&input) as usize;
    let result: LdpResult = crate::ldp::analyze(&input).map_err(|e| e.to_string())?;
    let lc = &result.load_cases[0];
    let first_cycle: Vec<&PositionResult> =
        lc.positions.iter().filter(|p| p.mesh_cycle == 0).collect();
    let mut fraction: Vec<f64> = first_cycle.iter().map(|p| p.mesh_cycle_fraction).collect();
    let mut ste: Vec<f64> = first_cycle.iter().map(|p| p.loaded_ste_m).collect();
    let mut k: Vec<f64> = first_cycle
        .iter()
        .map(|p| p.mesh_stiffness_secant_n_per_m)
        .collect();
    // Close the cycle for plotting.
    if let (Some(&s0), Some(&k0)) = (ste.first(), k.first()) {
        fraction.push(1.0);
        ste.push(s0);
        k.push(k0);
    }
    Ok(Some(LdpCurves {
        mesh_cycle_fraction: fraction,
        ste_m: ste,
        mesh_stiffness_n_per_m: k,
        harmonic_amplitudes_m: lc
            .harmonics
            .amplitudes_m
            .iter()
            // Mesh harmonics: every N-th harmonic of a hunting-cycle record of N mesh cycles.
            .step_by(result.record_mesh_cycles.max(1))
            .skip(1)
            .take(case.analysis.harmonics)
            .copied()
            .collect(),
        ste_peak_to_peak_m: lc.summary.ste_peak_to_peak_m,
        mean_mesh_stiffness_n_per_m: lc.summary.mean_mesh_stiffness_secant_n_per_m,
        contact_ratio: lc.summary.contact_ratio,
        operating_pressure_angle_deg: lc.summary.operating_pressure_angle_rad.to_degrees(),
    }))
}

/// Half width of the window around the gear-pair mode's resonance speed in which
/// [`main_resonance_speed`] looks for the main DSLR peak, as a fraction of that speed: wide
/// enough for the softening of a separating mesh (the peak moves down by 10-15 % with backlash,
/// docs/study.md case IX) and the offset of the peak from the linear mode.
pub const RESONANCE_WINDOW: f64 = 0.5;

/// Speed (rpm) of the main resonance of mesh `mesh`: the speed of the largest DSLR of the
/// motion (stable periodic solution, else the time integration; unstable and failed points
/// left out) among the grid speeds within `centre` x (1 +- [`RESONANCE_WINDOW`]), `centre`
/// being the gear-pair mode's resonance speed. Narrow side peaks far from it (a high mesh
/// harmonic meeting a lightly damped motor mode at 1 300-1 400 rpm in the Kubo studies) are
/// not the resonance a gear engineer means. Without a centre, or with no point in the window,
/// the speed of the global maximum (`max_dslr_speed_rpm`); NaN without any value.
pub fn main_resonance_speed(sweep: &SweepResult, mesh: usize, centre: Option<f64>) -> f64 {
    let window = centre
        .filter(|c| c.is_finite() && *c > 0.0)
        .map(|c| (c * (1.0 - RESONANCE_WINDOW), c * (1.0 + RESONANCE_WINDOW)));
    let peak = |window: Option<(f64, f64)>| {
        let mut best = (f64::NAN, f64::NAN);
        for p in sweep.branches.iter().flat_map(|b| &b.points) {
            if matches!(
                p.status(),
                PointStatus::NotConverged | PointStatus::Unstable
            ) {
                continue;
            }
            if window.is_some_and(|(lo, hi)| p.speed_rpm < lo || p.speed_rpm > hi) {
                continue;
            }
            if let Some((dslr_max, _)) = p.motion_dslr(mesh) {
                if exceeds(dslr_max, best.1) {
                    best = (p.speed_rpm, dslr_max);
                }
            }
        }
        best.0
    };
    match window.map(|w| peak(Some(w))) {
        Some(speed) if speed.is_finite() => speed,
        _ => peak(None),
    }
}

/// `value` beats the running maximum `best` (NaN: nothing recorded yet).
fn exceeds(value: f64, best: f64) -> bool {
    best.is_nan() || value > best
}

fn summarize(case: &Case, sweep: &SweepResult, ldp: &[Option<LdpCurves>]) -> VariantSummary {
    let mut s = VariantSummary {
        meshes: sweep
            .mesh_names
            .iter()
            .map(|n| MeshSummary::new(n.clone()))
            .collect(),
        max_bearing_dynamic_force_n: f64::NAN,
        max_force_bearing: String::new(),
        not_converged_points: 0,
        not_periodic_points: 0,
        unstable_points: 0,
        mesh_mode_hz: f64::NAN,
        mesh_mode_resonance_rpm: f64::NAN,
    };
    for b in &sweep.branches {
        for p in &b.points {
            match p.status() {
                PointStatus::NotConverged => {
                    s.not_converged_points += 1;
                    continue;
                }
                PointStatus::Unstable => {
                    s.unstable_points += 1;
                    continue;
                }
                PointStatus::NotPeriodic => s.not_periodic_points += 1,
                PointStatus::Converged => {}
            }
            for (j, m) in s.meshes.iter_mut().enumerate() {
                // The DSLR extremes of the motion at this speed: the periodic solution's, or
                // the time integration's where there is no stable periodic motion.
                let Some((dslr_max, dslr_min)) = p.motion_dslr(j) else {
                    continue;
                };
                let regime = p
                    .stable_values()
                    .and_then(|v| v.meshes.get(j))
                    .map(|m| m.regime);
                if exceeds(dslr_max, m.max_dslr) {
                    m.max_dslr = dslr_max;
                    m.max_dslr_speed_rpm = p.speed_rpm;
                    m.regime_at_max = regime;
                }
                if exceeds(-dslr_min, -m.min_dslr) {
                    m.min_dslr = dslr_min;
                }
                if dslr_min <= 1e-9 && exceeds(-p.speed_rpm, -m.separation_onset_rpm) {
                    m.separation_onset_rpm = p.speed_rpm;
                }
                if let Some(mp) = p.values().and_then(|v| v.meshes.get(j)) {
                    if exceeds(mp.dte_peak_to_peak_m, m.max_dte_peak_to_peak_m) {
                        m.max_dte_peak_to_peak_m = mp.dte_peak_to_peak_m;
                    }
                }
            }
            let Some(v) = p.values() else { continue };
            for (bi, bp) in v.bearings.iter().enumerate() {
                if exceeds(bp.dynamic_force_n, s.max_bearing_dynamic_force_n) {
                    s.max_bearing_dynamic_force_n = bp.dynamic_force_n;
                    s.max_force_bearing = sweep.bearing_names.get(bi).cloned().unwrap_or_default();
                }
            }
        }
    }
    for (j, m) in s.meshes.iter_mut().enumerate() {
        // Until the gear-pair mode is known (see `main_resonance_speed`).
        m.resonance_speed_rpm = m.max_dslr_speed_rpm;
        let l = ldp.get(j).and_then(|l| l.as_ref());
        if let Some(l) = l {
            m.ste_peak_to_peak_m = l.ste_peak_to_peak_m;
            m.ste_h1_m = l.harmonic_amplitudes_m.first().copied().unwrap_or(f64::NAN);
        }
        if let Some(mesh) = case.meshes.get(j) {
            m.mean_mesh_stiffness_n_per_m = match (&mesh.ste, l) {
                (SteSource::Ldp, Some(l)) => l.mean_mesh_stiffness_n_per_m,
                _ => mesh.mesh_stiffness_n_per_m.unwrap_or(f64::NAN),
            };
        }
    }
    s
}

/// Run every variant (in parallel) and fit the regressions.
///
/// # Examples
///
/// ```no_run
/// use gearsim::study;
/// let s = study::load(std::path::Path::new("cases/studies/module.toml")).unwrap();
/// let result = study::run(&s).unwrap();
/// let max_dslr = result.column("max_dslr").unwrap();
/// println!("{} variants, max DSLR {max_dslr:?}", result.variants.len());
/// ```
pub fn run(study: &Study) -> Result<StudyResult, StudyError> {
    run_with_progress(study, &|| {})
}

/// [`run`], calling `progress` once per speed point prepared, from several threads.
pub fn run_with_progress(
    study: &Study,
    progress: &(dyn Fn() + Sync),
) -> Result<StudyResult, StudyError> {
    let variants: Vec<VariantResult> = study
        .variants
        .par_iter()
        .map(|v| run_variant(&study.file, v, progress))
        .collect::<Result<_, StudyError>>()?;
    Ok(assemble(study, variants))
}

/// One variant end to end: model, sweep, load-distribution curves, summary (with the gear-pair
/// mode and the main resonance). `file` is the study file, named in errors. The same function
/// runs the variants of every kind of study (grid, Monte Carlo samples, shards, optimiser
/// evaluations), so their results are identical wherever they run.
pub fn run_variant(
    file: &Path,
    v: &Variant,
    progress: &(dyn Fn() + Sync),
) -> Result<VariantResult, StudyError> {
    let run_err = |v: &Variant, message: String| StudyError::Run {
        file: file.to_path_buf(),
        variant: v.label.clone(),
        message,
    };
    let model = Model::from_case(&v.case).map_err(|e| run_err(v, e.to_string()))?;
    let opts = SweepOptions::from_analysis(&v.case.case().analysis);
    let sweep = crate::sweep::run_with_progress(&model, &opts, progress)
        .map_err(|e| run_err(v, e.to_string()))?;
    let ldp = (0..v.case.case().meshes.len())
        .map(|j| ldp_curves(&v.case, j).map_err(|e| run_err(v, format!("meshes[{j}].ldp: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let mut summary = summarize(v.case.case(), &sweep, &ldp);
    let modes = crate::modal::analyse(&model, 24).map_err(|e| run_err(v, format!("modes: {e}")))?;
    // A plain rotor (no meshes) has no mesh mode: its cells stay empty.
    if let Some(m) = modes
        .modes
        .iter()
        .filter(|_| !model.meshes.is_empty())
        .max_by(|a, b| a.energy.mesh.total_cmp(&b.energy.mesh))
    {
        summary.mesh_mode_hz = m.frequency_hz;
        // One mesh: the speed whose mesh frequency is the mode's (the sweep's fundamental is
        // lower with a hunting-cycle STE or shaft-order excitations).
        let per_rev = match model.meshes.as_slice() {
            [one] => one.mesh_frequency.value(),
            _ => sweep.fundamental_per_driver_rev,
        };
        summary.mesh_mode_resonance_rpm = 60.0 * m.frequency_hz / per_rev;
    }
    // The gear-pair mode locates the main resonance of a single mesh; with several
    // meshes it is one system mode, not each mesh's, and the global peak is taken.
    let centre = (summary.meshes.len() == 1).then_some(summary.mesh_mode_resonance_rpm);
    for (j, m) in summary.meshes.iter_mut().enumerate() {
        m.resonance_speed_rpm = main_resonance_speed(&sweep, j, centre);
    }
    Ok(VariantResult {
        label: v.label.clone(),
        parameter_values: v.parameter_values.clone(),
        parameter_text: v.parameter_text.clone(),
        sweep,
        ldp,
        summary,
    })
}

/// The study's result from its variants' results (in the study's variant order): title and
/// the `[[regression]]` fits.
pub fn assemble(study: &Study, variants: Vec<VariantResult>) -> StudyResult {
    let mut result = StudyResult {
        title: if study.spec.title.is_empty() {
            study.name.clone()
        } else {
            study.spec.title.clone()
        },
        name: study.name.clone(),
        parameters: study.parameters.clone(),
        variants,
        fits: Vec::new(),
        monte_carlo: None,
    };
    result.monte_carlo = study
        .monte_carlo
        .as_ref()
        .map(|plan| montecarlo::analyse(plan, &result.variants));
    for r in &study.spec.regression {
        if let (Some(x), Some(y)) = (result.column(&r.x), result.column(&r.y)) {
            result.fits.extend(fits(&r.x, &r.y, &x, &y));
        }
    }
    result
}

/// Total number of speed points over all variants (for a progress bar).
pub fn total_speed_points(study: &Study) -> usize {
    study
        .variants
        .iter()
        .map(|v| v.case.case().analysis.speeds_rpm().len())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_and_set() {
        assert_eq!(
            parse_path("meshes[0].ldp.pinion").unwrap(),
            vec![
                Step::Key("meshes".into()),
                Step::Index(0),
                Step::Key("ldp".into()),
                Step::Key("pinion".into())
            ]
        );
        let mut v: toml::Value = toml::from_str::<toml::Table>("a = [{ b = 1 }]\nc = [1, 2]")
            .map(toml::Value::Table)
            .unwrap();
        set_path(&mut v, "a[0].b", toml::Value::Integer(5)).unwrap();
        set_path(&mut v, "a[0].new.x", toml::Value::Integer(6)).unwrap();
        set_path(&mut v, "c[1]", toml::Value::Integer(7)).unwrap();
        assert_eq!(v["a"][0]["b"].as_integer(), Some(5));
        assert_eq!(v["a"][0]["new"]["x"].as_integer(), Some(6));
        assert_eq!(v["c"][1].as_integer(), Some(7));
        let e = set_path(&mut v, "a[3].b", toml::Value::Integer(1)).unwrap_err();
        assert!(e.contains("past the end"), "{e}");
        remove_path(&mut v, "a[0].b").unwrap();
        assert!(remove_path(&mut v, "a[0].b").is_err());
    }

    #[test]
    fn fits_recover_power_law() {
        let x = [2.0, 2.5, 3.0, 4.0, 5.0];
        let y: Vec<f64> = x
            .iter()
            .map(|m: &f64| 10f64.powf(0.5758 - 0.3718 * m.log10()))
            .collect();
        let f = fits("module", "max_dslr", &x, &y);
        let ll = f.iter().find(|f| f.kind == "log_log_linear").unwrap();
        assert!((ll.coefficients[1] + 0.3718).abs() < 1e-10);
        assert!((ll.coefficients[0] - 0.5758).abs() < 1e-10);
        assert!(ll.r_squared > 1.0 - 1e-12);
        assert!((ll.eval(10.0) - y[0] * 0.0 - 10f64.powf(0.5758 - 0.3718)).abs() < 1e-10);
    }
}
