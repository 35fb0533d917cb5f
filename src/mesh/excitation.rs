//! Where a mesh's excitation comes from: its mean stiffness k_h, its STE harmonics and, for a
//! time-varying stiffness, the harmonics of k(t) - k_h, from the case's `ste` and
//! `mesh_stiffness_variation` sources (a rectangular wave, Fourier coefficients, a CSV table,
//! or the load-distribution analysis).
//!
//! All harmonics here are at multiples of the record frequency, in the STE's convention
//! (`ste`): x(theta) = sum_{h>=1} Re(X_h exp(i h theta)), theta the phase of the record. The
//! record is one mesh cycle, or, when the load-distribution analysis has tooth spacing errors,
//! the tooth-hunting cycle of N = lcm(z1, z2) mesh cycles: harmonic h is then at h / N of the
//! mesh frequency, and H mesh harmonics become H N record harmonics (the same highest
//! frequency; a mesh-periodic table or Fourier series given beside it sits on every N-th one).
//! The STE and the stiffness share theta = 0, so their relative phase is that of the tables or
//! the analysis.
//!
//! Which transmission error excites (docs/case-format.md): with a constant stiffness the
//! excitation is the LOADED STE (the thesis's model: k_h (p - e_loaded)); with a varying one
//! it must be the UNLOADED (kinematic) TE e_u, since k(t) (p - e_u) = W already gives the
//! loaded STE e_u + W / k(t) as its static solution. For `ldp` the switch is made here: the
//! analysis's unloaded TE replaces its loaded STE when its secant stiffness is used.

use num_complex::Complex64;
use std::path::Path;

use super::ste;
use crate::case::{Mesh, MeshStiffnessVariation, SteSource};
use crate::error::ModelError;

/// Samples of the mesh cycle on which a varying stiffness must stay positive.
const POSITIVITY_SAMPLES: usize = 1024;

/// The mean stiffness and the excitation harmonics of one mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshExcitation {
    /// Mean mesh stiffness k_h (N/m).
    pub mean_stiffness_n_per_m: f64,
    /// Mesh cycles of the record the harmonics refer to: 1, or lcm(z1, z2) (the hunting cycle).
    pub record_mesh_cycles: u64,
    /// STE harmonics E_1..E_H (m) of the record frequency: loaded STE for a constant
    /// stiffness, unloaded TE for a varying one.
    pub ste_harmonics_m: Vec<Complex64>,
    /// Harmonics K_1..K_H of k(t) - k_h (N/m); empty for a constant stiffness.
    pub stiffness_variation_n_per_m: Vec<Complex64>,
}

/// What the load-distribution analysis gives a mesh at one load (one mesh cycle, or the
/// hunting cycle with spacing errors).
#[derive(Debug, Clone, PartialEq)]
pub struct LdpExcitation {
    /// Mesh cycles of the record: 1, or lcm(z1, z2) with tooth spacing errors.
    pub record_mesh_cycles: u64,
    /// Mean over the mesh cycle of the secant stiffness W / (STE - unloaded TE) (N/m).
    pub mean_secant_stiffness_n_per_m: f64,
    /// Loaded STE harmonics E_1..E_H (m).
    pub loaded_ste_m: Vec<Complex64>,
    /// Unloaded (kinematic) TE harmonics E_1..E_H (m).
    pub unloaded_te_m: Vec<Complex64>,
    /// Harmonics K_1..K_H of the secant stiffness about its mean (N/m).
    pub secant_stiffness_variation_n_per_m: Vec<Complex64>,
}

/// Mesh cycles of the load-distribution record of `input`: lcm(z1, z2) (the tooth-hunting
/// cycle) when either member has tooth spacing errors, else 1.
pub fn hunting_mesh_cycles(input: &crate::ldp::LdpInput) -> u64 {
    if input.pinion.spacing_errors_m.is_none() && input.gear.spacing_errors_m.is_none() {
        return 1;
    }
    let (z1, z2) = (input.pinion.teeth as u64, input.gear.teeth as u64);
    let (mut a, mut b) = (z1.max(1), z2.max(1));
    while b != 0 {
        (a, b) = (b, a % b);
    }
    z1.max(1) / a * z2.max(1)
}

/// The load-distribution analysis of `input` at the static load `load_n`, reduced to
/// `harmonics` mesh harmonics: `harmonics` harmonics of the mesh frequency, or, with tooth
/// spacing errors, `harmonics` N of the hunting frequency (N = [`hunting_mesh_cycles`]).
pub fn ldp_analysis(
    input: &crate::ldp::LdpInput,
    load_n: f64,
    harmonics: usize,
) -> Result<LdpExcitation, String> {
    let cycles = hunting_mesh_cycles(input);
    let harmonics = harmonics * cycles as usize;
    let mut input = input.clone();
    input.analysis.loads_n = vec![load_n];
    input.analysis.harmonics = harmonics;
    let result = crate::ldp::analyze(&input).map_err(|e| e.to_string())?;
    if result.record_mesh_cycles as u64 != cycles {
        return Err(format!(
            "the load-distribution record has {} mesh cycles, expected {cycles}",
            result.record_mesh_cycles
        ));
    }
    let case = &result.load_cases[0];
    let h = &case.harmonics.coefficients_m;
    let series = |values: Vec<f64>| ste::from_samples(&values, harmonics);
    let positions = &case.positions;
    Ok(LdpExcitation {
        record_mesh_cycles: cycles,
        mean_secant_stiffness_n_per_m: case.summary.mean_mesh_stiffness_secant_n_per_m,
        loaded_ste_m: (1..=harmonics)
            .map(|i| h.get(i).copied().unwrap_or_default())
            .collect(),
        unloaded_te_m: series(positions.iter().map(|p| p.unloaded_te_m).collect())?,
        secant_stiffness_variation_n_per_m: series(
            positions
                .iter()
                .map(|p| p.mesh_stiffness_secant_n_per_m)
                .collect(),
        )?,
    })
}

/// The excitation of case mesh `mesh` (index `index`, for the field names) with `harmonics`
/// mesh harmonics; `read_table` reads a CSV file given in the case into named columns. `ldp`
/// is the mesh's load-distribution input as the case resolved it (its `[meshes.ldp]` table
/// with a system deflection of `kind = "fe"` replaced by the FE model's support compliance,
/// `model::resolved_ldp_input`); it is analysed for `ste.kind = "ldp"`.
pub fn resolve(
    mesh: &Mesh,
    ldp: Option<&crate::ldp::LdpInput>,
    index: usize,
    harmonics: usize,
    read_table: &impl Fn(&Path) -> Result<Vec<(String, Vec<f64>)>, String>,
) -> Result<MeshExcitation, ModelError> {
    let field = |f: &str| format!("meshes[{index}].{f}");
    let varying_ldp = matches!(mesh.mesh_stiffness_variation, MeshStiffnessVariation::Ldp);
    let mut mean = mesh.mesh_stiffness_n_per_m.unwrap_or(0.0);
    let mut analysed = None;
    let mut cycles = 1;
    if let (SteSource::Ldp, Some(input)) = (&mesh.ste, ldp) {
        cycles = hunting_mesh_cycles(input);
        check_hunting_harmonics(input, cycles, harmonics).map_err(|(member, e)| {
            ModelError::input(field(&format!("ldp.{member}.spacing_errors_m")), e)
        })?;
        let analysis = ldp_analysis(input, mesh.static_load_n, harmonics)
            .map_err(|e| ModelError::input(field("ldp"), e))?;
        mean = analysis.mean_secant_stiffness_n_per_m;
        analysed = Some(analysis);
    }
    let ldp = analysed;
    let ste_harmonics_m = match &mesh.ste {
        SteSource::Rectangular {
            peak_to_peak_m,
            contact_ratio,
        } => at_record(
            ste::rectangular_wave(*peak_to_peak_m, *contact_ratio, harmonics),
            cycles,
        ),
        SteSource::Fourier { cos_m, sin_m } => {
            at_record(ste::from_fourier(cos_m, sin_m, harmonics), cycles)
        }
        SteSource::Table { file, column } => {
            let values = table_column(read_table, file, column, &field("ste"))?;
            ste::from_samples(&values, harmonics).map_err(|e| {
                ModelError::input(field("ste.file"), format!("{}: {e}", file.display()))
            })?
        }
        SteSource::Ldp => match &ldp {
            Some(a) if varying_ldp => a.unloaded_te_m.clone(),
            Some(a) => a.loaded_ste_m.clone(),
            None => Vec::new(),
        },
        SteSource::None => vec![Complex64::new(0.0, 0.0); harmonics * cycles as usize],
    };
    let stiffness_variation_n_per_m = match &mesh.mesh_stiffness_variation {
        MeshStiffnessVariation::Constant => Vec::new(),
        MeshStiffnessVariation::Fourier {
            cos_n_per_m,
            sin_n_per_m,
        } => at_record(
            ste::from_fourier(cos_n_per_m, sin_n_per_m, harmonics),
            cycles,
        ),
        MeshStiffnessVariation::Table { file, column } => {
            let path = field("mesh_stiffness_variation");
            let values = table_column(read_table, file, column, &path)?;
            if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return Err(ModelError::input(
                    format!("{path}.file"),
                    format!(
                        "{}: a mesh stiffness must be finite and > 0 N/m, found {v}",
                        file.display()
                    ),
                ));
            }
            mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
            at_record(
                ste::from_samples(&values, harmonics).map_err(|e| {
                    ModelError::input(format!("{path}.file"), format!("{}: {e}", file.display()))
                })?,
                cycles,
            )
        }
        MeshStiffnessVariation::Ldp => ldp
            .as_ref()
            .map(|a| a.secant_stiffness_variation_n_per_m.clone())
            .unwrap_or_default(),
    };
    check_positive(mean, &stiffness_variation_n_per_m, cycles)
        .map_err(|e| ModelError::input(field("mesh_stiffness_variation"), e))?;
    Ok(MeshExcitation {
        mean_stiffness_n_per_m: mean,
        record_mesh_cycles: cycles,
        ste_harmonics_m,
        stiffness_variation_n_per_m,
    })
}

/// The harmonics `x` of a mesh-periodic series as harmonics of a record of `cycles` mesh
/// cycles: mesh harmonic h is record harmonic h `cycles` (the others are zero).
fn at_record(x: Vec<Complex64>, cycles: u64) -> Vec<Complex64> {
    if cycles <= 1 {
        return x;
    }
    let n = cycles as usize;
    let mut out = vec![Complex64::new(0.0, 0.0); x.len() * n];
    for (h, v) in x.into_iter().enumerate() {
        out[(h + 1) * n - 1] = v;
    }
    out
}

/// A hunting-cycle record of `cycles` mesh cycles with `harmonics` mesh harmonics balances
/// `harmonics` x `cycles` harmonics of the hunting frequency; above
/// [`crate::condense::MAX_BALANCED_HARMONICS`] it is refused, naming the member with the
/// spacing errors, with the number of mesh harmonics that fit.
fn check_hunting_harmonics(
    input: &crate::ldp::LdpInput,
    cycles: u64,
    harmonics: usize,
) -> Result<(), (&'static str, String)> {
    let cap = crate::condense::MAX_BALANCED_HARMONICS;
    let needed = harmonics * cycles as usize;
    if cycles <= 1 || needed <= cap {
        return Ok(());
    }
    let member = if input.pinion.spacing_errors_m.is_some() {
        "pinion"
    } else {
        "gear"
    };
    Err((
        member,
        format!(
            "tooth spacing errors make the STE repeat over the tooth-hunting cycle of lcm({}, {}) = {cycles} mesh cycles, so the {harmonics} mesh harmonics of analysis.harmonics need {needed} harmonics of the hunting frequency, above the cap of {cap}; use at most {} mesh harmonics (analysis.harmonics; docs/montecarlo.md, \"Spacing errors\")",
            input.pinion.teeth,
            input.gear.teeth,
            (cap / cycles as usize).max(1)
        ),
    ))
}

/// k_h + dk(theta) > 0 over the record of `cycles` mesh cycles (the truncated series of a
/// positive table can dip below zero where it is steep).
fn check_positive(mean_n_per_m: f64, variation: &[Complex64], cycles: u64) -> Result<(), String> {
    if variation.is_empty() {
        return Ok(());
    }
    let samples = POSITIVITY_SAMPLES * cycles.max(1) as usize;
    let (mut low, mut at) = (f64::INFINITY, 0.0);
    for s in 0..samples {
        let theta = 2.0 * std::f64::consts::PI * s as f64 / samples as f64;
        let k = mean_n_per_m + ste::evaluate(variation, theta);
        if k < low {
            (low, at) = (k, s as f64 / samples as f64 * cycles.max(1) as f64);
        }
    }
    if low > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "the mesh stiffness k_h + dk would reach {low:.4e} N/m at {at:.4} mesh cycles (mean {mean_n_per_m:.4e} N/m): the variation must stay below the mean"
        ))
    }
}

/// The column `column` of the CSV table `file` (`at` names the source's field).
fn table_column(
    read_table: &impl Fn(&Path) -> Result<Vec<(String, Vec<f64>)>, String>,
    file: &Path,
    column: &str,
    at: &str,
) -> Result<Vec<f64>, ModelError> {
    let cols = read_table(file).map_err(|e| ModelError::input(format!("{at}.file"), e))?;
    let names = cols
        .iter()
        .map(|(n, _)| n.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    cols.iter()
        .find(|(name, _)| name == column)
        .map(|(_, values)| values.clone())
        .ok_or_else(|| {
            ModelError::input(
                format!("{at}.column"),
                format!(
                    "{} has no column \"{column}\" (it has: {names})",
                    file.display()
                ),
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_variation_above_the_mean_is_refused() {
        let v = ste::from_fourier(&[0.6e8], &[0.0], 3);
        assert!(check_positive(1.0e8, &v, 1).is_ok());
        let v = ste::from_fourier(&[0.8e8], &[0.7e8], 3);
        let e = check_positive(1.0e8, &v, 1).unwrap_err();
        assert!(e.contains("below the mean"), "{e}");
    }
}
