//! Writers of the response probes (case `[[probes]]`): the sweep's `probes.csv` (peak-to-peak
//! and harmonic amplitudes per probe direction), the modes' `mode_shapes_probes.csv` (each
//! mode's shape at the probes, normalised as `mode_shapes.csv` is). Column names carry the
//! probe, the direction as the dof are named (`ux`, `uy`, `uz`, `rx`, `ry`, `rz`) and the unit
//! (m, or rad for a rotation): `<probe>_ux_peak_to_peak_m`.

use std::path::{Path, PathBuf};

use super::sweep::SweepTable;
use super::{Cell, OutputError, Table};
use crate::modal::ModalResult;
use crate::model::{Dof, Model, ProbeModel};
use crate::sweep::SweepResult;

/// (direction, unit) of a dof's column stem (`ux_m` -> (`ux`, `m`)).
fn direction_and_unit(dof: Dof) -> (&'static str, &'static str) {
    dof.label().split_once('_').unwrap_or((dof.label(), ""))
}

/// `<probe>_<direction>_<what>_<unit>`.
fn column(probe: &ProbeModel, dof: Dof, what: &str) -> String {
    let (direction, unit) = direction_and_unit(dof);
    format!("{}_{direction}_{what}_{unit}", probe.name)
}

/// Write `probes.csv` of a sweep into `dir`: the sweep file's leading columns, then per probe
/// and direction the peak-to-peak displacement over the period and the amplitude of each
/// harmonic of the fundamental (h1 = the fundamental: the shaft speed of a plain rotor). Points
/// without a periodic solution have empty cells. Returns the path.
pub fn write_sweep_probes(dir: &Path, result: &SweepResult) -> Result<PathBuf, OutputError> {
    sweep_probe_table(&result.mesh_names, &result.probes, result.harmonics).write_all(dir, result)
}

/// The `probes.csv` table of a sweep of `probes` balancing `harmonics` harmonics of the
/// fundamental.
pub(super) fn sweep_probe_table(
    mesh_names: &[String],
    probes: &[ProbeModel],
    harmonics: usize,
) -> SweepTable {
    let mut cols = Vec::new();
    for probe in probes {
        for &(dof, _) in &probe.dofs {
            cols.push(column(probe, dof, "peak_to_peak"));
            for k in 1..=harmonics {
                cols.push(column(probe, dof, &format!("h{k}_amplitude")));
            }
        }
    }
    SweepTable::new(
        "probes.csv",
        mesh_names,
        cols,
        Box::new(|v| {
            let mut row = Vec::new();
            for p in &v.probes {
                for (ptp, harmonics) in p.peak_to_peak.iter().zip(&p.harmonic_amplitudes) {
                    row.push(Cell::from(*ptp));
                    row.extend(harmonics.iter().map(|&a| Cell::from(a)));
                }
            }
            row
        }),
    )
}

/// Write `mode_shapes_probes.csv` into `dir`: per mode its frequency and the shape value at
/// every probe direction, each shape divided by `scale(shape)` (the normalisation of
/// `mode_shapes.csv`). Returns the path.
pub fn write_mode_probes(
    dir: &Path,
    model: &Model,
    modal: &ModalResult,
    scale: impl Fn(&[f64]) -> f64,
) -> Result<PathBuf, OutputError> {
    let mut cols = vec!["mode".to_string(), "frequency_hz".to_string()];
    for probe in &model.probes {
        for &(dof, _) in &probe.dofs {
            cols.push(probe.column(dof));
        }
    }
    let mut t = Table::new(cols)?;
    for m in &modal.modes {
        let s = scale(&m.shape);
        let mut row = vec![Cell::from(m.number), m.frequency_hz.into()];
        for probe in &model.probes {
            row.extend(probe.dofs.iter().map(|&(_, i)| Cell::from(m.shape[i] / s)));
        }
        t.push_row(row)?;
    }
    let p = dir.join("mode_shapes_probes.csv");
    t.write_csv(&p)?;
    Ok(p)
}
