//! Tolerance Monte Carlo studies (issue 15 item 2, docs/montecarlo.md): a `[monte_carlo]`
//! table in a study file instead of `[[vary]]`. Each sample is one ordinary study variant whose
//! scattered case fields are drawn from given distributions:
//!
//!   x_i,k ~ D_k  (normal, optionally truncated to [min, max], or uniform on [min, max]),
//!   drawn from a ChaCha8 stream seeded by s_i = first u64 of ChaCha8(master seed, stream i),
//!
//! so sample i depends only on the master seed and its number i (1-based) and can be rerun
//! alone ([`only_sample`], `gearsim study FILE --sample N`). The samples run through the
//! ordinary study machinery (`run_variant`, in parallel); [`analyse`] turns their summaries
//! into the distribution of max DSLR and of the resonance speed: mean with a normal-theory
//! confidence interval, P5/P50/P95 (Hyndman-Fan type 7, linear interpolation between order
//! statistics) with distribution-free order-statistic intervals, and the convergence of these
//! estimates with the number of samples.
//!
//! The ISO 1328-1:2013 accuracy-grade shortcut ([`iso1328_tolerances`]) turns a member's grade,
//! module, reference diameter and face width into the profile slope and helix slope tolerances
//! f_HalphaT, f_HbetaT and the single pitch tolerance f_pT, then into normal distributions with
//! sigma = T / 3 truncated at +-T about the nominal value. With `single_pitch = true` it also
//! draws the member's tooth spacing errors (one value per tooth, see [`PerTooth`]), which make
//! the STE repeat over the tooth-hunting cycle: the sweep balances them as harmonics of the
//! hunting frequency (src/mesh/excitation.rs, docs/montecarlo.md "Spacing errors").

use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution as _;
use serde::Deserialize;
use std::path::Path;

use super::{parse_path, set_path, Step, Study, StudyError, Variant, VariantResult};
use crate::case::{Case, LoadedCase, SteSource};

/// Two-sided normal quantile of the 95 % intervals (mean and percentiles).
pub const Z_95: f64 = 1.959_963_984_540_054;

/// The percentiles reported (percent).
pub const PERCENTS: [f64; 3] = [5.0, 50.0, 95.0];

/// Draws allowed for one truncated-normal value before the interval is declared too narrow
/// (an interval holding the mean keeps at least about 1/(sigma/width) of the mass; 10 000
/// rejections mean under 0.01 %, a scatter the user did not mean).
pub const MAX_REJECTIONS: usize = 10_000;

/// `[monte_carlo]` of a study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonteCarloSpec {
    /// Number of samples (>= 1, at most [`super::MAX_VARIANTS`]).
    pub samples: usize,
    /// Master seed; sample i's seed is [`sample_seed`]`(seed, i)`.
    pub seed: u64,
    /// Scattered case fields.
    #[serde(default)]
    pub scatter: Vec<ScatterSpec>,
    /// ISO 1328-1 accuracy-grade shortcuts, one per member.
    #[serde(default)]
    pub iso1328: Vec<Iso1328Spec>,
}

/// Distribution family of a scatter entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistributionKind {
    /// Normal (`mean`, `standard_deviation`, optional truncation `min`/`max`).
    Normal,
    /// Uniform on [`min`, `max`].
    Uniform,
}

/// `[[monte_carlo.scatter]]`: one scattered value, written to one field or several (the same
/// drawn value in each, e.g. the LDP centre distance and the gear shaft's position).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScatterSpec {
    #[serde(default)]
    pub field: Option<String>,
    #[serde(default)]
    pub fields: Option<Vec<String>>,
    pub distribution: DistributionKind,
    /// Normal: mean, in the field's unit. Default: the base case's value (the nominal).
    #[serde(default)]
    pub mean: Option<f64>,
    /// Normal: standard deviation (> 0), in the field's unit.
    #[serde(default)]
    pub standard_deviation: Option<f64>,
    /// Uniform: bounds (min < max); normal: optional truncation bounds.
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
    /// Column name (default: the first field path).
    #[serde(default)]
    pub label: Option<String>,
}

/// `[[monte_carlo.iso1328]]`: scatter a member's profile and helix slope deviations within the
/// tolerances of an ISO 1328-1:2013 accuracy grade.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iso1328Spec {
    /// Path of the member's LDP table, e.g. `meshes[0].ldp.pinion`.
    pub member: String,
    /// Flank tolerance class A, 1 (finest) ..= 11.
    pub accuracy_grade: u32,
    /// Also draw the member's tooth spacing errors from f_pT (default false).
    #[serde(default)]
    pub single_pitch: bool,
}

/// A resolved distribution (values in the field's SI unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Distribution {
    /// Normal, redrawn until inside [min, max] when bounds are given.
    Normal {
        mean: f64,
        standard_deviation: f64,
        min: f64,
        max: f64,
    },
    /// Uniform on [min, max].
    Uniform { min: f64, max: f64 },
}

impl Distribution {
    /// One value from `rng`; None when a truncated normal found no value inside its bounds.
    fn draw(&self, rng: &mut ChaCha8Rng) -> Option<f64> {
        match *self {
            Distribution::Normal {
                mean,
                standard_deviation,
                min,
                max,
            } => {
                let d = rand_distr::Normal::new(mean, standard_deviation).ok()?;
                (0..MAX_REJECTIONS)
                    .map(|_| d.sample(rng))
                    .find(|x| (min..=max).contains(x))
            }
            Distribution::Uniform { min, max } => Some(
                rand_distr::Uniform::new_inclusive(min, max)
                    .ok()?
                    .sample(rng),
            ),
        }
    }
}

/// One scattered parameter of a Monte Carlo study.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Column name in samples.csv and summary.csv.
    pub label: String,
    /// Case field paths that receive the drawn value.
    pub fields: Vec<String>,
    pub distribution: Distribution,
    /// Where it was given: `monte_carlo.scatter[i]` or `monte_carlo.iso1328[i]`.
    pub origin: String,
    /// A per-tooth parameter (tooth spacing errors, an array field): None for one value.
    pub per_tooth: Option<PerTooth>,
}

/// A parameter drawn once per tooth: each tooth's spacing error e_i (the position deviation of
/// its working flank, `spacing_errors_m`) independently from the parameter's distribution.
/// The parameter's value (its samples.csv column) is the drawn gear's largest single pitch
/// deviation max_i |e_i - e_(i-1)| (cyclic, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerTooth {
    /// Number of teeth (values drawn).
    pub teeth: usize,
    /// A drawn gear whose largest single pitch deviation exceeds this (m) is redrawn whole
    /// (rejected at inspection); infinite: no limit.
    pub single_pitch_limit_m: f64,
}

/// Largest single pitch deviation max_i |e_i - e_(i-1)| (cyclic) of per-tooth spacing errors
/// `e` (m).
pub fn largest_single_pitch_deviation(e: &[f64]) -> f64 {
    (0..e.len())
        .map(|i| (e[i] - e[(i + e.len() - 1) % e.len()]).abs())
        .fold(0.0, f64::max)
}

/// One sample: its number (1-based), seed, variant label and drawn values (one per parameter).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub number: usize,
    pub seed: u64,
    pub label: String,
    pub values: Vec<f64>,
    /// Per parameter: the per-tooth values of a [`PerTooth`] parameter (m), else empty.
    pub tooth_values: Vec<Vec<f64>>,
}

/// ISO 1328-1:2013 flank tolerances of one member (m), rounded as the standard rounds them.
#[derive(Debug, Clone, PartialEq)]
pub struct Iso1328Tolerances {
    /// The member's path (`meshes[0].ldp.pinion`).
    pub member: String,
    pub accuracy_grade: u32,
    pub normal_module_m: f64,
    pub reference_diameter_m: f64,
    pub face_width_m: f64,
    /// f_pT (eq. 5): drawn as the member's `spacing_errors_m` when `single_pitch_drawn`.
    pub single_pitch_m: f64,
    /// Whether the spacing errors were drawn (`single_pitch = true`).
    pub single_pitch_drawn: bool,
    /// f_HalphaT (eq. 7): drawn as the member's `profile_slope_deviation_m`.
    pub profile_slope_m: f64,
    /// f_HbetaT (eq. 10): drawn as the member's `lead.slope_m`.
    pub helix_slope_m: f64,
}

/// Everything needed to draw and name the samples of a Monte Carlo study.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloPlan {
    pub master_seed: u64,
    pub parameters: Vec<Parameter>,
    /// In sample order (all of them, or the one of [`only_sample`]).
    pub samples: Vec<Sample>,
    pub tolerances: Vec<Iso1328Tolerances>,
}

/// Seed of sample `number`: the first 64-bit output of ChaCha8 seeded with
/// `seed_from_u64(master_seed)` on stream `number` (rand_chacha 0.9; streams are independent
/// by construction of ChaCha).
pub fn sample_seed(master_seed: u64, number: usize) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(master_seed);
    rng.set_stream(number as u64);
    rng.next_u64()
}

/// The drawn values of one sample: one per parameter, in order, from ChaCha8 seeded with
/// `seed_from_u64(seed)`. Err(k): parameter k found no value (a truncated normal none inside
/// its bounds in [`MAX_REJECTIONS`] draws).
pub fn draw_values(parameters: &[Parameter], seed: u64) -> Result<Vec<f64>, usize> {
    draw_sample(parameters, seed).map(|(values, _)| values)
}

/// [`draw_values`] with the per-tooth values: per parameter in order, a scalar one draws one
/// value, a [`PerTooth`] one `teeth` values (tooth 0 first; the whole gear again while its
/// largest single pitch deviation exceeds the limit, at most [`MAX_REJECTIONS`] times) and
/// reports that deviation as its value. Returns (values, per-tooth values per parameter).
#[allow(clippy::type_complexity)]
pub fn draw_sample(
    parameters: &[Parameter],
    seed: u64,
) -> Result<(Vec<f64>, Vec<Vec<f64>>), usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut values = Vec::with_capacity(parameters.len());
    let mut teeth = Vec::with_capacity(parameters.len());
    for (k, p) in parameters.iter().enumerate() {
        match p.per_tooth {
            None => {
                values.push(p.distribution.draw(&mut rng).ok_or(k)?);
                teeth.push(Vec::new());
            }
            Some(t) => {
                let gear = (0..MAX_REJECTIONS)
                    .map(|_| {
                        (0..t.teeth)
                            .map(|_| p.distribution.draw(&mut rng))
                            .collect::<Option<Vec<f64>>>()
                    })
                    .find(|g| {
                        g.as_ref().map_or(true, |e| {
                            largest_single_pitch_deviation(e) <= t.single_pitch_limit_m
                        })
                    })
                    .flatten()
                    .ok_or(k)?;
                values.push(largest_single_pitch_deviation(&gear));
                teeth.push(gear);
            }
        }
    }
    Ok((values, teeth))
}

/// ISO 1328-1:2013 rounding of a tolerance (um): above 10 um to the integer, from 5 to 10 um
/// to 0.5 um, below 5 um to 0.1 um.
pub fn iso1328_round(value_um: f64) -> f64 {
    if value_um > 10.0 {
        value_um.round()
    } else if value_um >= 5.0 {
        (value_um * 2.0).round() / 2.0
    } else {
        (value_um * 10.0).round() / 10.0
    }
}

/// Flank tolerances of ISO 1328-1:2013 (um, rounded) for class `grade` (1..=11), normal module
/// `m_n_mm`, reference diameter `d_mm` and face width `b_mm`, as (f_pT, f_HalphaT, f_HbetaT):
///
///   f_pT      = (0.001 d + 0.4 m_n + 5) sqrt(2)^(A-5)            (eq. 5)
///   f_HalphaT = (0.4 m_n + 0.001 d + 4) sqrt(2)^(A-5)            (eq. 7)
///   f_HbetaT  = (0.05 sqrt(d) + 0.35 sqrt(b) + 4) sqrt(2)^(A-5)  (eq. 10)
pub fn iso1328_tolerances(grade: u32, m_n_mm: f64, d_mm: f64, b_mm: f64) -> (f64, f64, f64) {
    let step = 2f64.sqrt().powi(grade as i32 - 5);
    (
        iso1328_round((0.001 * d_mm + 0.4 * m_n_mm + 5.0) * step),
        iso1328_round((0.4 * m_n_mm + 0.001 * d_mm + 4.0) * step),
        iso1328_round((0.05 * d_mm.sqrt() + 0.35 * b_mm.sqrt() + 4.0) * step),
    )
}

/// The value at `path` of a TOML tree, if there is one.
fn get_path<'a>(root: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    let mut cur = root;
    for st in parse_path(path).ok()? {
        cur = match st {
            Step::Key(k) => cur.as_table()?.get(&k)?,
            Step::Index(i) => cur.as_array()?.get(i)?,
        };
    }
    Some(cur)
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// `meshes[j].ldp...` -> Some(j).
fn ldp_mesh(path: &str) -> Option<usize> {
    match parse_path(path).ok()?.as_slice() {
        [Step::Key(m), Step::Index(j), Step::Key(l), ..] if m == "meshes" && l == "ldp" => Some(*j),
        _ => None,
    }
}

/// The parameters, variants and plan of a Monte Carlo study; `base` is the base case tree with
/// `set`, `remove` and `[analysis]` applied, `regression` the study's fits (checked against
/// the parameter labels and summary columns). Called by [`super::parse`].
pub(super) fn build(
    mc: &MonteCarloSpec,
    regression: &[super::RegressionSpec],
    base: &toml::Value,
    base_path: &Path,
    file: &Path,
) -> Result<(Vec<String>, Vec<Variant>, MonteCarloPlan), StudyError> {
    let invalid = |field: String, message: String| StudyError::Invalid {
        file: file.to_path_buf(),
        field,
        message,
    };
    if mc.samples == 0 || mc.samples > super::MAX_VARIANTS {
        return Err(invalid(
            "monte_carlo.samples".into(),
            format!("must be 1 to {}, got {}", super::MAX_VARIANTS, mc.samples),
        ));
    }
    // The base with every default written out, for the nominal value of fields the base file
    // leaves at their default (e.g. `misalignment_m`).
    let filled: Option<toml::Value> = crate::input::from_toml_value::<Case>(base.clone())
        .ok()
        .and_then(|c| toml::Value::try_from(&c).ok());
    let nominal = |path: &str| {
        get_path(base, path)
            .or_else(|| filled.as_ref().and_then(|f| get_path(f, path)))
            .and_then(number)
    };
    let mut parameters = Vec::new();
    for (i, s) in mc.scatter.iter().enumerate() {
        let at = |k: &str| format!("monte_carlo.scatter[{i}].{k}");
        let fields = match (&s.field, &s.fields) {
            (Some(one), None) => vec![one.clone()],
            (None, Some(many)) if !many.is_empty() => many.clone(),
            (None, Some(_)) => return Err(invalid(at("fields"), "is empty".into())),
            (Some(_), Some(_)) => {
                return Err(invalid(
                    at("fields"),
                    "give field or fields, not both".into(),
                ))
            }
            (None, None) => return Err(invalid(at("field"), "is required (or fields)".into())),
        };
        for p in &fields {
            parse_path(p).map_err(|m| invalid(at("field"), m))?;
        }
        // An array of one value per tooth: the member's tooth count from the base case.
        let per_tooth = match fields[0].strip_suffix(".spacing_errors_m") {
            Some(member) => {
                let teeth = nominal(&format!("{member}.teeth")).ok_or_else(|| {
                    invalid(
                        at("field"),
                        format!("\"{}\": the base case has no tooth count at \"{member}.teeth\" for the per-tooth spacing errors", fields[0]),
                    )
                })?;
                if let Some(other) = fields.iter().find(|f| {
                    f.strip_suffix(".spacing_errors_m")
                        .and_then(|m| nominal(&format!("{m}.teeth")))
                        != Some(teeth)
                }) {
                    return Err(invalid(
                        at("fields"),
                        format!("\"{other}\" is not the spacing errors of a member with the {teeth} teeth of \"{}\"", fields[0]),
                    ));
                }
                Some(PerTooth {
                    teeth: teeth as usize,
                    single_pitch_limit_m: f64::INFINITY,
                })
            }
            None => None,
        };
        let finite = |k: &str, v: Option<f64>| match v {
            Some(x) if !x.is_finite() => Err(invalid(at(k), format!("must be finite, got {x}"))),
            _ => Ok(v),
        };
        let (min, max) = (finite("min", s.min)?, finite("max", s.max)?);
        if let (Some(lo), Some(hi)) = (min, max) {
            if lo >= hi {
                return Err(invalid(
                    at("min"),
                    format!("min {lo} must be below max {hi}"),
                ));
            }
        }
        let distribution = match s.distribution {
            DistributionKind::Normal => {
                let sd = match finite("standard_deviation", s.standard_deviation)? {
                    Some(sd) if sd > 0.0 => sd,
                    Some(sd) => {
                        return Err(invalid(
                            at("standard_deviation"),
                            format!("must be > 0, got {sd} (a fixed value belongs in [set])"),
                        ))
                    }
                    None => {
                        return Err(invalid(
                            at("standard_deviation"),
                            "is required for a normal distribution".into(),
                        ))
                    }
                };
                let mean = match finite("mean", s.mean)? {
                    Some(m) => m,
                    // Spacing errors: about the nominal (error-free) flank position.
                    None if per_tooth.is_some() => 0.0,
                    None => nominal(&fields[0]).ok_or_else(|| {
                        invalid(
                            at("mean"),
                            format!(
                                "the base case has no number at \"{}\" to take as the mean: give mean (or check the field path)",
                                fields[0]
                            ),
                        )
                    })?,
                };
                let (lo, hi) = (
                    min.unwrap_or(f64::NEG_INFINITY),
                    max.unwrap_or(f64::INFINITY),
                );
                if !(lo..=hi).contains(&mean) {
                    return Err(invalid(
                        at("mean"),
                        format!("the mean {mean} is outside the truncation min {lo}, max {hi}"),
                    ));
                }
                Distribution::Normal {
                    mean,
                    standard_deviation: sd,
                    min: lo,
                    max: hi,
                }
            }
            DistributionKind::Uniform => {
                for (k, v) in [
                    ("mean", s.mean),
                    ("standard_deviation", s.standard_deviation),
                ] {
                    if v.is_some() {
                        return Err(invalid(
                            at(k),
                            "is a field of a normal distribution, not of a uniform one".into(),
                        ));
                    }
                }
                match (min, max) {
                    (Some(min), Some(max)) if (max - min).is_finite() => {
                        Distribution::Uniform { min, max }
                    }
                    (Some(min), Some(max)) => {
                        return Err(invalid(
                            at("max"),
                            format!("max - min must be a finite number, got {max} - {min}"),
                        ))
                    }
                    _ => {
                        return Err(invalid(
                            at(if min.is_none() { "min" } else { "max" }),
                            "is required for a uniform distribution".into(),
                        ))
                    }
                }
            }
        };
        parameters.push(Parameter {
            label: s.label.clone().unwrap_or_else(|| fields[0].clone()),
            fields,
            distribution,
            origin: format!("monte_carlo.scatter[{i}]"),
            per_tooth,
        });
    }
    let mut tolerances = Vec::new();
    for (i, g) in mc.iso1328.iter().enumerate() {
        let at = |k: &str| format!("monte_carlo.iso1328[{i}].{k}");
        if !(1..=11).contains(&g.accuracy_grade) {
            return Err(invalid(
                at("accuracy_grade"),
                format!(
                    "ISO 1328-1:2013 has flank tolerance classes 1 to 11, got {}",
                    g.accuracy_grade
                ),
            ));
        }
        let member = get_path(base, &g.member).ok_or_else(|| {
            invalid(
                at("member"),
                format!("the base case has no table at \"{}\"", g.member),
            )
        })?;
        let gear: crate::ldp::GearInput =
            crate::input::from_toml_value(member.clone()).map_err(|e| {
                invalid(
                    at("member"),
                    format!(
                        "\"{}\" is not an LDP gear table (e.g. meshes[0].ldp.pinion): {} {}",
                        g.member, e.field, e.message
                    ),
                )
            })?;
        let m_n = gear.module_m * 1e3;
        let d = gear.teeth as f64 * m_n / gear.helix_angle_deg.to_radians().cos();
        let b = gear.face_width_m * 1e3;
        // The ranges of ISO 1328-1:2013 clause 1.
        for (what, v, lo, hi) in [
            ("normal module (mm)", m_n, 0.5, 70.0),
            ("reference diameter (mm)", d, 5.0, 15_000.0),
            ("face width (mm)", b, 4.0, 1_000.0),
        ] {
            if !(lo..=hi).contains(&v) {
                return Err(invalid(
                    at("member"),
                    format!("its {what} {v} is outside ISO 1328-1:2013's range {lo} to {hi}"),
                ));
            }
        }
        let (f_p, f_ha, f_hb) = iso1328_tolerances(g.accuracy_grade, m_n, d, b);
        for (key, t, nominal_value) in [
            (
                "profile_slope_deviation_m",
                f_ha,
                gear.profile_slope_deviation_m,
            ),
            ("lead.slope_m", f_hb, gear.lead.slope_m),
        ] {
            let t = t * 1e-6;
            let field = format!("{}.{key}", g.member);
            parameters.push(Parameter {
                label: field.clone(),
                fields: vec![field],
                // +-T is taken as +-3 sigma, and gears beyond it as rejected at inspection.
                distribution: Distribution::Normal {
                    mean: nominal_value,
                    standard_deviation: t / 3.0,
                    min: nominal_value - t,
                    max: nominal_value + t,
                },
                origin: format!("monte_carlo.iso1328[{i}]"),
                per_tooth: None,
            });
        }
        if g.single_pitch {
            // Our choice (the standard is silent): each tooth's flank position e_i normal
            // about its nominal 0 with sigma = f_pT / (3 sqrt 2), so that the single pitch
            // deviation f_pi = e_i - e_(i-1) has sigma = f_pT / 3 as the slopes have T / 3;
            // a gear with any |f_pi| > f_pT is rejected at inspection (redrawn whole).
            let t = f_p * 1e-6;
            if gear.spacing_errors_m.is_some() {
                return Err(invalid(
                    at("single_pitch"),
                    format!("the base case already gives {}.spacing_errors_m: remove them or set single_pitch = false", g.member),
                ));
            }
            parameters.push(Parameter {
                label: format!("{}.single_pitch_deviation_m", g.member),
                fields: vec![format!("{}.spacing_errors_m", g.member)],
                distribution: Distribution::Normal {
                    mean: 0.0,
                    standard_deviation: t / (3.0 * std::f64::consts::SQRT_2),
                    min: f64::NEG_INFINITY,
                    max: f64::INFINITY,
                },
                origin: format!("monte_carlo.iso1328[{i}]"),
                per_tooth: Some(PerTooth {
                    teeth: gear.teeth as usize,
                    single_pitch_limit_m: t,
                }),
            });
        }
        tolerances.push(Iso1328Tolerances {
            member: g.member.clone(),
            accuracy_grade: g.accuracy_grade,
            normal_module_m: gear.module_m,
            reference_diameter_m: d * 1e-3,
            face_width_m: gear.face_width_m,
            single_pitch_m: f_p * 1e-6,
            single_pitch_drawn: g.single_pitch,
            profile_slope_m: f_ha * 1e-6,
            helix_slope_m: f_hb * 1e-6,
        });
    }
    if parameters.is_empty() {
        return Err(invalid(
            "monte_carlo".into(),
            "needs at least one [[monte_carlo.scatter]] or [[monte_carlo.iso1328]] entry".into(),
        ));
    }
    // Errors the dynamic model would not see: refused rather than drawn for nothing.
    let mut seen: Vec<&str> = Vec::new();
    for p in &parameters {
        for f in &p.fields {
            let field = || format!("{}.field", p.origin);
            if seen.contains(&f.as_str()) {
                return Err(invalid(field(), format!("\"{f}\" is scattered twice")));
            }
            seen.push(f);
            if f.contains("spacing_errors_m[") {
                return Err(invalid(
                    field(),
                    format!("\"{f}\": scatter the member's whole spacing_errors_m (one value drawn per tooth), not one tooth of it"),
                ));
            }
        }
    }
    // (A base that does not deserialise is left to the samples' own error, which names it.)
    let base_case: Option<Case> = crate::input::from_toml_value(base.clone()).ok();
    for p in parameters.iter().filter(|_| base_case.is_some()) {
        for f in &p.fields {
            let Some(j) = ldp_mesh(f) else { continue };
            let ste_ldp = base_case
                .as_ref()
                .and_then(|c| c.meshes.get(j))
                .is_some_and(|m| matches!(m.ste, SteSource::Ldp));
            if !ste_ldp {
                return Err(invalid(
                    format!("{}.field", p.origin),
                    format!("\"{f}\" enters only the load-distribution analysis, but meshes[{j}].ste is not kind = \"ldp\": the drawn values would not reach the dynamics (set \"meshes[{j}].ste\" = {{ kind = \"ldp\" }})"),
                ));
            }
        }
    }

    let mut samples = Vec::with_capacity(mc.samples);
    let mut variants = Vec::with_capacity(mc.samples);
    for number in 1..=mc.samples {
        let seed = sample_seed(mc.seed, number);
        let label = format!("sample={number}");
        let (values, tooth_values) = draw_sample(&parameters, seed).map_err(|k| {
            invalid(
                format!("{}.min", parameters[k].origin),
                format!("sample {number}: no value drawn inside min, max in {MAX_REJECTIONS} draws of the normal distribution: widen the bounds"),
            )
        })?;
        let variant = sample_variant(
            &parameters,
            (&values, &tooth_values),
            number,
            &label,
            base,
            (base_path, file),
        )?;
        variants.push(variant);
        samples.push(Sample {
            number,
            seed,
            label,
            values,
            tooth_values,
        });
    }
    let mut names = vec!["sample".to_string()];
    names.extend(parameters.iter().map(|p| p.label.clone()));
    // `[[regression]]` of a summary column against a drawn value (a sensitivity): both names
    // must exist, as in a grid study.
    let mut columns: Vec<String> = names.clone();
    columns.extend(super::numeric_columns(&variants));
    for (i, r) in regression.iter().enumerate() {
        for (axis, name) in [("x", &r.x), ("y", &r.y)] {
            if !columns.contains(name) {
                return Err(invalid(
                    format!("regression[{i}].{axis}"),
                    format!(
                        "\"{name}\" is neither a scattered parameter nor a summary column ({})",
                        columns.join(", ")
                    ),
                ));
            }
        }
    }
    Ok((
        names,
        variants,
        MonteCarloPlan {
            master_seed: mc.seed,
            parameters,
            samples,
            tolerances,
        },
    ))
}

/// The variant of one sample: the base with the drawn values written in, validated.
fn sample_variant(
    parameters: &[Parameter],
    (values, tooth_values): (&[f64], &[Vec<f64>]),
    number: usize,
    label: &str,
    base: &toml::Value,
    (base_path, file): (&Path, &Path),
) -> Result<Variant, StudyError> {
    // The entries to blame for a failing field: those whose field the error names (or a
    // prefix of it, or whose last key a serde "unknown field" names); else every entry.
    let blame = |failing: &str, message: &str| -> String {
        let unknown = message
            .split_once("unknown field `")
            .and_then(|(_, rest)| rest.split_once('`'))
            .map(|(name, _)| name);
        let hits = |exact: bool| -> Vec<String> {
            let mut origins: Vec<String> = Vec::new();
            for p in parameters {
                let hit = p.fields.iter().any(|f| match unknown {
                    Some(name) => {
                        f.rsplit('.').next().and_then(|l| l.split('[').next()) == Some(name)
                    }
                    None if exact => f == failing,
                    None => {
                        !failing.is_empty()
                            && (f.starts_with(&format!("{failing}."))
                                || f.starts_with(&format!("{failing}["))
                                || failing.starts_with(&format!("{f}.")))
                    }
                });
                if hit && !origins.contains(&p.origin) {
                    origins.push(p.origin.clone());
                }
            }
            origins
        };
        let mut origins = hits(true);
        if origins.is_empty() {
            origins = hits(false);
        }
        if origins.is_empty() {
            origins = parameters.iter().map(|p| p.origin.clone()).collect();
            origins.dedup();
        }
        origins
            .iter()
            .map(|o| format!("{o}.field"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let err = |field: String, message: String| StudyError::Invalid {
        file: file.to_path_buf(),
        field,
        message: format!("sample {number}: {message}"),
    };
    let mut tree = base.clone();
    for ((p, &x), teeth) in parameters.iter().zip(values).zip(tooth_values) {
        let value = match p.per_tooth {
            None => toml::Value::Float(x),
            Some(_) => toml::Value::Array(teeth.iter().map(|&e| toml::Value::Float(e)).collect()),
        };
        for f in &p.fields {
            set_path(&mut tree, f, value.clone())
                .map_err(|m| err(format!("{}.field", p.origin), format!("\"{f}\": {m}")))?;
        }
    }
    let case: Case = crate::input::from_toml_value(tree.clone()).map_err(|e| {
        let msg = format!("{} (base {})", e, base_path.display());
        err(blame(&e.field, &e.message), msg)
    })?;
    let text = toml::to_string(&tree).unwrap_or_default();
    let case = LoadedCase::new(case, base_path.to_path_buf(), text)
        .map_err(|e| err(blame(&e.path, ""), e.to_string()))?;
    let mut parameter_values = vec![number as f64];
    parameter_values.extend_from_slice(values);
    Ok(Variant {
        label: label.to_string(),
        parameter_text: parameter_values.iter().map(|v| format!("{v}")).collect(),
        parameter_values,
        case,
    })
}

/// The study reduced to sample `number` (1-based) alone: the same seed, values and case as in
/// the full run, so its results are identical (`gearsim study FILE --sample N`).
pub fn only_sample(study: &Study, number: usize) -> Result<Study, StudyError> {
    let invalid = |message: String| StudyError::Invalid {
        file: study.file.clone(),
        field: "monte_carlo".into(),
        message,
    };
    let plan = study
        .monte_carlo
        .as_ref()
        .ok_or_else(|| invalid("--sample needs a Monte Carlo study ([monte_carlo])".into()))?;
    let k = plan
        .samples
        .iter()
        .position(|s| s.number == number)
        .ok_or_else(|| {
            invalid(format!(
                "there is no sample {number}: the samples are 1 to {}",
                plan.samples.len()
            ))
        })?;
    let label = &plan.samples[k].label;
    let variant = study
        .variants
        .iter()
        .find(|v| &v.label == label)
        .cloned()
        .ok_or_else(|| invalid(format!("sample {number} has no variant")))?;
    let mut one = study.clone();
    one.variants = vec![variant];
    one.monte_carlo = Some(MonteCarloPlan {
        samples: vec![plan.samples[k].clone()],
        ..plan.clone()
    });
    Ok(one)
}

/// An estimate of the distribution of one quantity from n samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Samples with a finite value.
    pub count: usize,
    pub mean: f64,
    /// 95 % interval of the mean: mean -+ 1.96 s / sqrt(n) (normal approximation).
    pub mean_ci: (f64, f64),
    /// Sample standard deviation s (n - 1 in the denominator).
    pub standard_deviation: f64,
    /// One per [`PERCENTS`]: (estimate, 95 % interval low, high); an interval end is NaN while
    /// the samples are too few to bound it.
    pub percentiles: Vec<(f64, f64, f64)>,
}

/// Percentile `q` (0..=1) of sorted values, linear interpolation between order statistics
/// (Hyndman & Fan 1996 type 7, the default of R and NumPy): h = (n - 1) q,
/// x(floor h) + (h - floor h) (x(floor h + 1) - x(floor h)), 0-based.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// The 1-based ranks (r, s) of the order statistics that bound percentile `q` of `n` values
/// with about 95 % confidence: r = ceil(n q - z sqrt(n q (1-q))), s = ceil(n q + z sqrt(n q
/// (1-q))), the binomial count of values below the percentile taken as normal and both ends
/// rounded up (Conover, Practical Nonparametric Statistics, 3rd ed., 1999, sec. 3.2). The exact
/// coverage P(x(r) <= x_q < x(s)) is 0.94-0.97 from n = 80 on (tests/montecarlo.rs).
pub fn percentile_interval_ranks(n: usize, q: f64) -> (i64, i64) {
    let n = n as f64;
    let h = Z_95 * (n * q * (1.0 - q)).sqrt();
    ((n * q - h).ceil() as i64, (n * q + h).ceil() as i64)
}

/// Distribution-free 95 % interval of percentile `q` from sorted values: the order statistics
/// x(r) and x(s) of [`percentile_interval_ranks`]. An end whose rank falls outside 1..=n is NaN
/// (more samples are needed to bound it).
pub fn percentile_interval(sorted: &[f64], q: f64) -> (f64, f64) {
    let n = sorted.len();
    let (r, s) = percentile_interval_ranks(n, q);
    let at = |rank: i64| {
        if rank >= 1 && rank as usize <= n {
            sorted[rank as usize - 1]
        } else {
            f64::NAN
        }
    };
    (at(r), at(s))
}

/// The estimate of the finite values among `values`.
pub fn estimate(values: &[f64]) -> Estimate {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let mean = if n == 0 {
        f64::NAN
    } else {
        sorted.iter().sum::<f64>() / n as f64
    };
    let sd = if n < 2 {
        f64::NAN
    } else {
        (sorted.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    };
    let half = Z_95 * sd / (n as f64).sqrt();
    Estimate {
        count: n,
        mean,
        mean_ci: (mean - half, mean + half),
        standard_deviation: sd,
        percentiles: PERCENTS
            .iter()
            .map(|p| {
                let q = p / 100.0;
                let (lo, hi) = percentile_interval(&sorted, q);
                (percentile(&sorted, q), lo, hi)
            })
            .collect(),
    }
}

/// One sample's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleOutcome {
    pub number: usize,
    pub seed: u64,
    /// Drawn values, one per parameter.
    pub values: Vec<f64>,
    /// One per [`MonteCarloResult::quantities`].
    pub quantities: Vec<f64>,
}

/// The estimates after the first `samples` samples (in sample order).
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergencePoint {
    pub samples: usize,
    /// One per [`MonteCarloResult::quantities`].
    pub estimates: Vec<Estimate>,
}

/// The distribution of the results of a Monte Carlo study.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloResult {
    pub master_seed: u64,
    /// The scattered parameters (labels, fields, distributions).
    pub parameters: Vec<Parameter>,
    /// Names of the estimated quantities, summary columns: per mesh `max_dslr` and
    /// `resonance_speed_rpm` (`<mesh>_...` with several meshes), then
    /// `mesh_mode_resonance_rpm`.
    pub quantities: Vec<String>,
    /// The samples that ran, in sample order.
    pub samples: Vec<SampleOutcome>,
    /// One per quantity, over every sample.
    pub estimates: Vec<Estimate>,
    /// The estimates over the first n samples, for growing n.
    pub convergence: Vec<ConvergencePoint>,
    pub tolerances: Vec<Iso1328Tolerances>,
}

/// Sample counts at which the convergence is reported: every count up to 100, then about 100
/// steps spread geometrically up to the total (and the total itself).
fn convergence_counts(n: usize) -> Vec<usize> {
    let mut counts: Vec<usize> = (1..=n.min(100)).collect();
    if n > 100 {
        let ratio = (n as f64 / 100.0).powf(0.01);
        let mut x = 100.0;
        while (x as usize) < n {
            x *= ratio;
            let k = (x.round() as usize).min(n);
            if counts.last() != Some(&k) {
                counts.push(k);
            }
        }
    }
    counts
}

/// The distribution of max DSLR and of the resonance speed over the samples of `plan` found
/// among `variants` (matched by label, so a subset, e.g. one shard or one sample, works).
pub fn analyse(plan: &MonteCarloPlan, variants: &[VariantResult]) -> MonteCarloResult {
    let mesh_names: Vec<String> = variants
        .first()
        .map(|v| v.summary.meshes.iter().map(|m| m.name.clone()).collect())
        .unwrap_or_default();
    let n = mesh_names.len();
    let mut quantities: Vec<String> = Vec::new();
    for column in ["max_dslr", "resonance_speed_rpm"] {
        quantities.extend(mesh_names.iter().map(|m| super::mesh_column(m, n, column)));
    }
    quantities.push("mesh_mode_resonance_rpm".into());
    let samples: Vec<SampleOutcome> = plan
        .samples
        .iter()
        .filter_map(|s| {
            let v = variants.iter().find(|v| v.label == s.label)?;
            Some(SampleOutcome {
                number: s.number,
                seed: s.seed,
                values: s.values.clone(),
                quantities: quantities
                    .iter()
                    .map(|q| v.summary.column(q).unwrap_or(f64::NAN))
                    .collect(),
            })
        })
        .collect();
    let column = |k: usize, upto: usize| -> Vec<f64> {
        samples[..upto].iter().map(|s| s.quantities[k]).collect()
    };
    let estimates = (0..quantities.len())
        .map(|k| estimate(&column(k, samples.len())))
        .collect();
    let convergence = convergence_counts(samples.len())
        .into_iter()
        .map(|upto| ConvergencePoint {
            samples: upto,
            estimates: (0..quantities.len())
                .map(|k| estimate(&column(k, upto)))
                .collect(),
        })
        .collect();
    MonteCarloResult {
        master_seed: plan.master_seed,
        parameters: plan.parameters.clone(),
        quantities,
        samples,
        estimates,
        convergence,
        tolerances: plan.tolerances.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_7_percentile_matches_hand_values() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&x, 0.5), 3.0);
        // h = 4 * 0.05 = 0.2: 1 + 0.2 (2 - 1).
        assert!((percentile(&x, 0.05) - 1.2).abs() < 1e-15);
        assert!((percentile(&x, 0.95) - 4.8).abs() < 1e-15);
    }

    #[test]
    fn seeds_differ_per_sample_and_repeat() {
        let a: Vec<u64> = (1..=5).map(|i| sample_seed(7, i)).collect();
        let b: Vec<u64> = (1..=5).map(|i| sample_seed(7, i)).collect();
        assert_eq!(a, b);
        for i in 0..5 {
            for j in 0..i {
                assert_ne!(a[i], a[j]);
            }
        }
        assert_ne!(sample_seed(8, 1), a[0]);
    }
}
