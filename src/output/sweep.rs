//! Writers for the speed sweep (`gearsim sweep`): NLGRD's .dsl .msh .brf .brd as CSV, plus
//! time histories, and SVG plots with up and down sweeps distinguished. A point that did not
//! converge is written with its status and empty value cells, and is a gap in the plots.
//!
//! [`SweepWriter`] takes the points as a sweep makes them ([`crate::sweep::run_streamed`]):
//! the rows go to the files (a run-down's through a [`RowSpool`], reversed at the end when
//! it is made in descending speed) and the plots keep only their thinned curves, so a long sweep's
//! results are never held whole; [`write_sweep`] writes a result held in memory through the
//! same writer, so both give the same bytes.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use super::plot::palette;
use super::plot::units::{self, MS_PER_S, UM_PER_M};
use super::{
    Cell, CsvWriter, LinePlot, OutputError, Panels, Rgb, RowSpool, Series, Table, ThinnedCurve,
};
use crate::hb::ContactRegime;
use crate::model::{Model, ProbeModel};
use crate::sweep::{
    mesh_columns, Direction, PointKind, PointOrder, PointSink, PointStatus, PointValues,
    SpeedResult, SweepError, SweepResult, TimeDomainSummary,
};

fn regime_name(r: ContactRegime) -> &'static str {
    match r {
        ContactRegime::NoImpact => "no_impact",
        ContactRegime::SingleSided => "single_sided",
        ContactRegime::DoubleSided => "double_sided",
    }
}

fn empty() -> Cell {
    Cell::Text(String::new())
}

/// What the sweep's tables hold besides the per-point columns: which tables there are and
/// their value columns.
#[derive(Debug, Clone)]
pub struct SweepLayout {
    pub mesh_names: Vec<String>,
    pub bearing_names: Vec<String>,
    pub probes: Vec<ProbeModel>,
    /// Harmonics of the fundamental balanced (the probes' columns).
    pub harmonics: usize,
    /// The bearings carry axial forces and tilting moments (a helical mesh):
    /// bearing_axial_forces.csv.
    pub helical: bool,
    /// Indices of the bearings in radial clearance: bearing_contact.csv.
    pub in_clearance: Vec<usize>,
    /// Per mesh, the DTE harmonics in dte.csv.
    pub dte_harmonics: Vec<usize>,
}

impl SweepLayout {
    /// The layout a sweep of `model` balancing `harmonics` harmonics of the fundamental
    /// gives, known before its first point (every point with values has them all).
    pub fn of_model(model: &Model, harmonics: usize) -> Self {
        SweepLayout {
            mesh_names: model.meshes.iter().map(|m| m.name.clone()).collect(),
            bearing_names: model.bearings.iter().map(|b| b.name.clone()).collect(),
            probes: model.probes.clone(),
            harmonics,
            helical: model.has_helical_mesh() && !model.bearings.is_empty(),
            in_clearance: (model.bearings.iter().enumerate())
                .filter(|(_, b)| b.clearance.is_some())
                .map(|(i, _)| i)
                .collect(),
            dte_harmonics: vec![model.mesh_harmonics; model.meshes.len()],
        }
    }

    /// The layout of a result held in memory, read from its points (a result without any
    /// point with values has no DTE harmonic, axial or contact columns).
    pub fn of_result(result: &SweepResult) -> Self {
        let mut values = result
            .branches
            .iter()
            .flat_map(|b| &b.points)
            .filter_map(|p| p.values());
        let first = values.clone().next();
        SweepLayout {
            mesh_names: result.mesh_names.clone(),
            bearing_names: result.bearing_names.clone(),
            probes: result.probes.clone(),
            harmonics: result.harmonics,
            helical: values.any(|v| v.bearings.iter().any(|b| b.axial.is_some())),
            in_clearance: first
                .map(|v| {
                    (v.bearings.iter().enumerate())
                        .filter(|(_, b)| b.clearance.is_some())
                        .map(|(i, _)| i)
                        .collect()
                })
                .unwrap_or_default(),
            dte_harmonics: (0..result.mesh_names.len())
                .map(|j| {
                    first
                        .and_then(|v| v.meshes.get(j))
                        .map_or(0, |m| m.dte_harmonics_m.len())
                })
                .collect(),
        }
    }
}

/// Cells of a table's value columns from what a point found.
type Cells<T> = Box<dyn Fn(&T) -> Vec<Cell> + Send + Sync>;

/// One sweep table: the per-point columns every sweep file starts with, then value columns
/// filled by `values` for points with a periodic solution, by `fallback` from the time
/// integration's steady state where there is none (a speed without stable periodic motion),
/// and left empty otherwise.
pub(super) struct SweepTable {
    file: &'static str,
    columns: Vec<String>,
    extra: usize,
    values: Cells<PointValues>,
    fallback: Option<Cells<TimeDomainSummary>>,
}

impl SweepTable {
    pub(super) fn new(
        file: &'static str,
        mesh_names: &[String],
        extra: Vec<String>,
        values: Cells<PointValues>,
    ) -> Self {
        let mut columns: Vec<String> = vec!["speed_rpm".to_string()];
        columns.extend(mesh_columns(mesh_names, "mesh_frequency_hz"));
        columns.extend(
            [
                "direction",
                "status",
                "period",
                "stability",
                "floquet_multiplier_max",
                "curve",
                "iterations",
                "relative_residual",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        let n = extra.len();
        columns.extend(extra);
        SweepTable {
            file,
            columns,
            extra: n,
            values,
            fallback: None,
        }
    }

    fn with_fallback(mut self, fallback: Cells<TimeDomainSummary>) -> Self {
        self.fallback = Some(fallback);
        self
    }

    /// The row of point `p` of the branch swept in `direction`.
    fn row(&self, direction: Direction, p: &SpeedResult) -> Vec<Cell> {
        let (stability, multiplier) = match p.stability() {
            Some(s) => (
                Cell::from(if s.stable { "stable" } else { "unstable" }),
                Cell::from(s.max_multiplier_modulus),
            ),
            None => (empty(), empty()),
        };
        // The period of the motion: the solution's, or what the time integration found
        // (period_<n>) where no periodic solution was followed.
        let period = match (p.period(), p.time_domain()) {
            (Some(n), _) => Cell::from(n),
            (_, Some(td)) => td
                .periodicity
                .strip_prefix("period_")
                .and_then(|n| n.parse::<usize>().ok())
                .map(Cell::from)
                .unwrap_or_else(empty),
            _ => empty(),
        };
        let mut row: Vec<Cell> = vec![p.speed_rpm.into()];
        row.extend(p.mesh_frequency_hz.iter().map(|&f| Cell::from(f)));
        row.extend([
            direction.name().into(),
            p.status().name().into(),
            period,
            stability,
            multiplier,
            p.curve().map(Cell::from).unwrap_or_else(empty),
            p.iterations.into(),
            if p.relative_residual.is_finite() {
                p.relative_residual.into()
            } else {
                empty()
            },
        ]);
        let fallback = || Some((self.fallback.as_ref()?)(p.time_domain()?));
        if let Some(v) = p.values() {
            row.extend((self.values)(v));
        } else if let Some(cells) = fallback() {
            row.extend(cells);
        } else {
            row.extend((0..self.extra).map(|_| empty()));
        }
        row
    }

    /// Write the table of every point of `result` into `dir`; returns the path.
    pub(super) fn write_all(
        &self,
        dir: &Path,
        result: &SweepResult,
    ) -> Result<PathBuf, OutputError> {
        let path = dir.join(self.file);
        let mut t = CsvWriter::create(&path, self.columns.clone())?;
        for b in &result.branches {
            for p in &b.points {
                t.write_cells(&self.row(b.direction, p))?;
            }
        }
        t.finish()?;
        Ok(path)
    }
}

/// The tables of a sweep with `layout`, in the order they are written.
fn sweep_tables(layout: &SweepLayout) -> Vec<SweepTable> {
    let meshes = &layout.mesh_names;
    let per_bearing = |stems: &[&str]| -> Vec<String> {
        (layout.bearing_names.iter())
            .flat_map(|b| stems.iter().map(move |c| format!("{b}_{c}")))
            .collect()
    };
    let mut tables = Vec::new();
    // A plain rotor (no meshes) has no DSLR or DTE to write.
    if !meshes.is_empty() {
        tables.extend(mesh_tables(layout));
    }
    // Bearing forces (.brf) and displacements (.brd).
    let cols = per_bearing(&[
        "static_force_n",
        "dynamic_force_n",
        "max_force_n",
        "fx_amplitude_n",
        "fy_amplitude_n",
    ]);
    tables.push(SweepTable::new(
        "bearing_forces.csv",
        meshes,
        cols,
        Box::new(|v| {
            v.bearings
                .iter()
                .flat_map(|b| {
                    vec![
                        Cell::from(b.static_force_n),
                        b.dynamic_force_n.into(),
                        b.max_force_n.into(),
                        b.fx_amplitude_n.into(),
                        b.fy_amplitude_n.into(),
                    ]
                })
                .collect()
        }),
    ));
    // Axial forces and tilting moments (helical meshes load them; spur models have none).
    if layout.helical {
        let cols = per_bearing(&[
            "static_axial_force_n",
            "axial_force_amplitude_n",
            "static_moment_x_n_m",
            "static_moment_y_n_m",
            "dynamic_moment_n_m",
        ]);
        tables.push(SweepTable::new(
            "bearing_axial_forces.csv",
            meshes,
            cols,
            Box::new(|v| {
                v.bearings
                    .iter()
                    .flat_map(|b| match b.axial {
                        Some(a) => vec![
                            Cell::from(a.static_axial_force_n),
                            a.axial_force_amplitude_n.into(),
                            a.static_moment_x_n_m.into(),
                            a.static_moment_y_n_m.into(),
                            a.dynamic_moment_n_m.into(),
                        ],
                        None => vec![empty(); 5],
                    })
                    .collect()
            }),
        ));
    }
    tables.push(SweepTable::new(
        "bearing_displacements.csv",
        meshes,
        per_bearing(&["dynamic_displacement_m"]),
        Box::new(|v| {
            v.bearings
                .iter()
                .map(|b| Cell::from(b.dynamic_displacement_m))
                .collect()
        }),
    ));
    // Bearings in radial clearance: contact per speed (only when the case has one, so that
    // other cases write the same files as before).
    if !layout.in_clearance.is_empty() {
        let mut cols = Vec::new();
        for &i in &layout.in_clearance {
            let b = &layout.bearing_names[i];
            for c in [
                "contact_fraction",
                "max_eccentricity_m",
                "max_radial_force_n",
            ] {
                cols.push(format!("{b}_{c}"));
            }
        }
        let in_clearance = layout.in_clearance.clone();
        tables.push(SweepTable::new(
            "bearing_contact.csv",
            meshes,
            cols,
            Box::new(move |v| {
                in_clearance
                    .iter()
                    .flat_map(|&i| match v.bearings.get(i).and_then(|b| b.clearance) {
                        Some(c) => vec![
                            Cell::from(c.contact_fraction),
                            c.max_eccentricity_m.into(),
                            c.max_radial_force_n.into(),
                        ],
                        // No contact value: empty cells, as every missing value.
                        None => vec![empty(); 3],
                    })
                    .collect()
            }),
        ));
    }
    if !layout.probes.is_empty() {
        tables.push(super::probes::sweep_probe_table(
            meshes,
            &layout.probes,
            layout.harmonics,
        ));
    }
    tables
}

/// The per-mesh tables of a geared sweep: `dslr.csv` (.dsl) and `dte.csv` (.msh).
fn mesh_tables(layout: &SweepLayout) -> [SweepTable; 2] {
    // DSLR (.dsl).
    let mut cols = Vec::new();
    for m in &layout.mesh_names {
        for c in [
            "dslr_max",
            "dslr_min",
            "regime",
            "max_force_n",
            "min_force_n",
            "mean_force_n",
            "elastic_dslr_max",
            "elastic_dslr_min",
        ] {
            cols.push(format!("{m}_{c}"));
        }
    }
    let dslr = SweepTable::new(
        "dslr.csv",
        &layout.mesh_names,
        cols,
        Box::new(|v| {
            v.meshes
                .iter()
                .flat_map(|m| {
                    vec![
                        Cell::from(m.dslr_max),
                        m.dslr_min.into(),
                        regime_name(m.regime).into(),
                        m.max_force_n.into(),
                        m.min_force_n.into(),
                        m.mean_force_n.into(),
                        m.elastic_dslr_max.into(),
                        m.elastic_dslr_min.into(),
                    ]
                })
                .collect()
        }),
    )
    .with_fallback(Box::new(|td| {
        // Without a stable periodic solution: the extreme force ratios the time
        // integration found there, nothing else.
        (0..td.dslr_max.len())
            .flat_map(|j| {
                vec![
                    Cell::from(td.dslr_max[j]),
                    td.dslr_min[j].into(),
                    empty(),
                    empty(),
                    empty(),
                    empty(),
                    td.elastic_dslr_max[j].into(),
                    td.elastic_dslr_min[j].into(),
                ]
            })
            .collect()
    }));

    // Dynamic transmission error (.msh), with each mesh's DTE harmonics.
    let mut cols = Vec::new();
    for (m, &harmonics) in layout.mesh_names.iter().zip(&layout.dte_harmonics) {
        cols.push(format!("{m}_dte_peak_to_peak_m"));
        cols.push(format!("{m}_dte_rms_m"));
        for h in 1..=harmonics {
            cols.push(format!("{m}_dte_h{h}_m"));
        }
    }
    let dte = SweepTable::new(
        "dte.csv",
        &layout.mesh_names,
        cols,
        Box::new(|v| {
            v.meshes
                .iter()
                .flat_map(|m| {
                    let mut r = vec![Cell::from(m.dte_peak_to_peak_m), m.dte_rms_m.into()];
                    r.extend(m.dte_harmonics_m.iter().map(|&a| Cell::from(a)));
                    r
                })
                .collect()
        }),
    );
    [dslr, dte]
}

/// Runs a sweep curve is thinned to in the plots (about two points per pixel column of the
/// 1 000 px wide plots; the CSV files hold every point).
const PLOT_BUCKETS: usize = 1000;

/// The plotted curves of one branch, made point by point: per mesh the stable solutions'
/// DSLR max and min and the DTE, per bearing the dynamic force (thinned as
/// [`Series::thinned`]), and the few marked points (unstable solutions, speeds without
/// stable periodic motion), with their index along the branch.
struct BranchPlots {
    direction: Direction,
    dslr_max: Vec<ThinnedCurve>,
    dslr_min: Vec<ThinnedCurve>,
    dte: Vec<ThinnedCurve>,
    force: Vec<ThinnedCurve>,
    unstable: Vec<Vec<(usize, (f64, f64))>>,
    time_domain: Vec<Vec<(usize, (f64, f64))>>,
    /// Largest |dynamic bearing force| (N) over the branch's points with values.
    force_max_abs: f64,
}

impl BranchPlots {
    fn new(direction: Direction, count: usize, meshes: usize, bearings: usize) -> Self {
        let curves = |n: usize| {
            (0..n)
                .map(|_| ThinnedCurve::new(count, PLOT_BUCKETS))
                .collect()
        };
        BranchPlots {
            direction,
            dslr_max: curves(meshes),
            dslr_min: curves(meshes),
            dte: curves(meshes),
            force: curves(bearings),
            unstable: vec![Vec::new(); meshes],
            time_domain: vec![Vec::new(); meshes],
            force_max_abs: 0.0,
        }
    }

    /// Point number `index` (ascending speed) of the branch.
    fn push(&mut self, index: usize, p: &SpeedResult) {
        let s = p.speed_rpm;
        let or_gap = |v: Option<f64>| (s, v.unwrap_or(f64::NAN));
        // Only stable solutions join a sweep's DSLR line; an unstable one (independent
        // sweeps) is drawn with the unstable curve parts.
        let stable = p.stable_values();
        for (j, c) in self.dslr_max.iter_mut().enumerate() {
            c.push(index, or_gap(stable.map(|v| v.meshes[j].dslr_max)));
        }
        for (j, c) in self.dslr_min.iter_mut().enumerate() {
            c.push(index, or_gap(stable.map(|v| v.meshes[j].dslr_min)));
        }
        let values = p.values();
        for (j, c) in self.dte.iter_mut().enumerate() {
            c.push(
                index,
                or_gap(values.map(|v| v.meshes[j].dte_peak_to_peak_m)),
            );
        }
        for (bi, c) in self.force.iter_mut().enumerate() {
            let f = values.map(|v| v.bearings[bi].dynamic_force_n);
            if let Some(f) = f.filter(|f| f.is_finite()) {
                self.force_max_abs = self.force_max_abs.max(f.abs());
            }
            c.push(index, or_gap(f));
        }
        if let (PointStatus::Unstable, Some(v)) = (p.status(), values) {
            for (j, u) in self.unstable.iter_mut().enumerate() {
                u.push((index, (s, v.meshes[j].dslr_max)));
            }
        }
        if let Some(td) = p.time_domain() {
            for (j, t) in self.time_domain.iter_mut().enumerate() {
                t.push((index, (s, td.dslr_max[j])));
            }
        }
    }

    fn finish(self) -> BranchCurves {
        let done = |c: Vec<ThinnedCurve>| c.into_iter().map(ThinnedCurve::finish).collect();
        let ordered = |lists: Vec<Vec<(usize, (f64, f64))>>| {
            lists
                .into_iter()
                .map(|mut l| {
                    l.sort_by_key(|x| x.0);
                    l.into_iter().map(|x| x.1).collect()
                })
                .collect()
        };
        BranchCurves {
            direction: self.direction,
            dslr_max: done(self.dslr_max),
            dslr_min: done(self.dslr_min),
            dte: done(self.dte),
            force: done(self.force),
            unstable: ordered(self.unstable),
            time_domain: ordered(self.time_domain),
            force_max_abs: self.force_max_abs,
        }
    }
}

/// The plotted curves of a branch ([`BranchPlots`] finished), in ascending speed order.
struct BranchCurves {
    direction: Direction,
    dslr_max: Vec<Vec<(f64, f64)>>,
    dslr_min: Vec<Vec<(f64, f64)>>,
    dte: Vec<Vec<(f64, f64)>>,
    force: Vec<Vec<(f64, f64)>>,
    unstable: Vec<Vec<(f64, f64)>>,
    time_domain: Vec<Vec<(f64, f64)>>,
    force_max_abs: f64,
}

/// The plotted curves of every branch of a sweep.
pub(crate) struct SweepCurves {
    branches: Vec<BranchCurves>,
}

impl SweepCurves {
    /// The curves of a result held in memory.
    pub(crate) fn of(result: &SweepResult) -> Self {
        SweepCurves {
            branches: result
                .branches
                .iter()
                .map(|b| {
                    let mut plots = BranchPlots::new(
                        b.direction,
                        b.points.len(),
                        result.mesh_names.len(),
                        result.bearing_names.len(),
                    );
                    for (i, p) in b.points.iter().enumerate() {
                        plots.push(i, p);
                    }
                    plots.finish()
                })
                .collect(),
        }
    }
}

/// Per branch, the series of `name` with the points `pick` takes from its curves (down sweeps
/// dashed).
fn series_for(
    curves: &SweepCurves,
    name: &str,
    pick: impl Fn(&BranchCurves) -> &Vec<(f64, f64)>,
) -> Vec<Series> {
    curves
        .branches
        .iter()
        .map(|b| {
            let label = format!("{name} ({} sweep)", b.direction.name());
            let pts = pick(b).clone();
            match b.direction {
                Direction::Down => Series::dashed(label, pts),
                _ => Series::line(label, pts),
            }
        })
        .collect()
}

/// Write a sweep plot unless it has nothing to draw (every point of the sweep failed): it is
/// left out, and the tables say why.
fn write_plot(
    plot: &LinePlot,
    path: PathBuf,
    written: &mut Vec<PathBuf>,
) -> Result<(), OutputError> {
    match plot.write_svg(&path, 1000, 650) {
        Ok(()) => {
            written.push(path);
            Ok(())
        }
        Err(OutputError::NoData { .. }) => Ok(()),
        Err(e) => Err(e),
    }
}

/// Write all sweep outputs of a result held in memory into `dir`; returns the files written.
/// The same bytes as a [`SweepWriter`] given the points as the sweep made them.
pub fn write_sweep(dir: &Path, result: &SweepResult) -> Result<Vec<PathBuf>, OutputError> {
    let branches: Vec<(Direction, usize)> = (result.branches.iter())
        .map(|b| (b.direction, b.points.len()))
        .collect();
    let writer = SweepWriter::new(dir, SweepLayout::of_result(result), &branches);
    writer.open(result.harmonics, PointOrder::Descending)?;
    for b in &result.branches {
        // As a stepped sweep makes them (a run-down in descending speed).
        let mut feed = |p: &SpeedResult| writer.take(b.direction, p);
        if b.direction == Direction::Down {
            b.points.iter().rev().try_for_each(&mut feed)?;
        } else {
            b.points.iter().try_for_each(&mut feed)?;
        }
    }
    writer.finish(result)
}

/// The writer of a streamed sweep ([`crate::sweep::run_streamed`]): a [`PointSink`] that
/// writes each point's rows as it comes and keeps only the thinned plot curves, then
/// [`SweepWriter::finish`] writes the rest (plots, traced curves, time histories).
///
/// Every table lists the first branch's points in ascending speed, then the next branch's.
/// The first branch's rows go straight to the files when it is made in ascending speed; the
/// others (and a first run-down made in descending speed) go to a [`RowSpool`] each, appended
/// (reversed for a run-down made in descending speed) when the sweep is done. Dropped before `finish` (the sweep failed), it leaves no file.
pub struct SweepWriter {
    dir: PathBuf,
    layout: Mutex<SweepLayout>,
    /// The branches, in file order: direction and number of points.
    branches: Vec<(Direction, usize)>,
    open: OnceLock<Open>,
}

/// The files of a [`SweepWriter`] once the sweep began.
struct Open {
    tables: Vec<SweepTable>,
    files: Mutex<Vec<CsvWriter>>,
    branches: Vec<Mutex<BranchRows>>,
    run_down: PointOrder,
}

/// Where one branch's rows and plot points go.
struct BranchRows {
    direction: Direction,
    count: usize,
    made: usize,
    /// Per table (None: the rows go straight into the files).
    spools: Option<Vec<RowSpool>>,
    plots: BranchPlots,
}

impl SweepWriter {
    /// A writer into `dir` of the tables of `layout` (its `harmonics` are set when the sweep
    /// begins) for `branches` (direction and number of points, in the order of the sweep's
    /// directions). Nothing is written before the sweep begins.
    pub fn new(dir: &Path, layout: SweepLayout, branches: &[(Direction, usize)]) -> Self {
        SweepWriter {
            dir: dir.to_path_buf(),
            layout: Mutex::new(layout),
            branches: branches.to_vec(),
            open: OnceLock::new(),
        }
    }

    /// Open the files (once).
    fn open(&self, harmonics: usize, run_down: PointOrder) -> Result<(), OutputError> {
        if self.open.get().is_some() {
            return Ok(());
        }
        let mut layout = self.layout.lock().expect("layout lock");
        layout.harmonics = harmonics;
        let tables = sweep_tables(&layout);
        let files = (tables.iter())
            .map(|t| CsvWriter::create(self.dir.join(t.file), t.columns.clone()))
            .collect::<Result<Vec<_>, _>>()?;
        let mut first_row = 0;
        let mut branches = Vec::new();
        for (k, &(direction, count)) in self.branches.iter().enumerate() {
            let reversed = direction == Direction::Down && run_down == PointOrder::Descending;
            let spools = if k == 0 && !reversed {
                None
            } else {
                let spool = |t: &SweepTable| {
                    RowSpool::create(
                        self.dir.join(t.file),
                        t.columns.clone(),
                        direction.name(),
                        first_row,
                        reversed,
                        count,
                    )
                };
                Some(tables.iter().map(spool).collect::<Result<Vec<_>, _>>()?)
            };
            branches.push(Mutex::new(BranchRows {
                direction,
                count,
                made: 0,
                spools,
                plots: BranchPlots::new(
                    direction,
                    count,
                    layout.mesh_names.len(),
                    layout.bearing_names.len(),
                ),
            }));
            first_row += count;
        }
        let _ = self.open.set(Open {
            tables,
            files: Mutex::new(files),
            branches,
            run_down,
        });
        Ok(())
    }

    /// Point `p` of the branch swept in `direction`, in the order the sweep makes them.
    fn take(&self, direction: Direction, p: &SpeedResult) -> Result<(), OutputError> {
        let refused = |why: String| OutputError::InvalidTable { reason: why };
        let open = self
            .open
            .get()
            .ok_or_else(|| refused("a point before the sweep began".into()))?;
        let k = (self.branches.iter())
            .position(|b| b.0 == direction)
            .ok_or_else(|| refused(format!("a point of an unknown {} branch", direction.name())))?;
        let mut branch = open.branches[k].lock().expect("branch lock");
        if branch.made == branch.count {
            return Err(refused(format!(
                "more than {} points in the {} branch",
                branch.count,
                direction.name()
            )));
        }
        let index = match (direction, open.run_down) {
            (Direction::Down, PointOrder::Descending) => branch.count - 1 - branch.made,
            _ => branch.made,
        };
        match branch.spools.as_mut() {
            Some(spools) => {
                for (t, spool) in open.tables.iter().zip(spools.iter_mut()) {
                    spool.write_cells(&t.row(direction, p))?;
                }
            }
            None => {
                let mut files = open.files.lock().expect("files lock");
                for (t, file) in open.tables.iter().zip(files.iter_mut()) {
                    file.write_cells(&t.row(direction, p))?;
                }
            }
        }
        branch.plots.push(index, p);
        branch.made += 1;
        Ok(())
    }

    /// Put every branch's rows in place and write the plots, the traced curves
    /// (branches.csv, bifurcations.csv, jumps.csv) and the time histories of `result` (the
    /// sweep's result; its branches' points are not read); returns the files written.
    pub fn finish(self, result: &SweepResult) -> Result<Vec<PathBuf>, OutputError> {
        let refused = |why: String| OutputError::InvalidTable { reason: why };
        let open =
            (self.open.into_inner()).ok_or_else(|| refused("the sweep never began".into()))?;
        let mut files = open.files.into_inner().expect("files lock");
        let mut curves = Vec::new();
        for branch in open.branches {
            let branch = branch.into_inner().expect("branch lock");
            if branch.made != branch.count {
                return Err(refused(format!(
                    "{} of {} points in the {} branch",
                    branch.made,
                    branch.count,
                    branch.direction.name()
                )));
            }
            for (file, spool) in files.iter_mut().zip(branch.spools.into_iter().flatten()) {
                file.append_spool(spool)?;
            }
            curves.push(branch.plots.finish());
        }
        let mut written = Vec::new();
        for (t, file) in open.tables.iter().zip(files) {
            file.finish()?;
            written.push(self.dir.join(t.file));
        }
        write_figures(
            &self.dir,
            result,
            &SweepCurves { branches: curves },
            &mut written,
        )?;
        Ok(written)
    }
}

impl PointSink for SweepWriter {
    fn begin(&self, harmonics: usize, run_down: PointOrder) -> Result<(), SweepError> {
        self.open(harmonics, run_down)
            .map_err(|e| SweepError::Sink(Box::new(e)))
    }

    fn point(&self, direction: Direction, point: &SpeedResult) -> Result<(), SweepError> {
        self.take(direction, point)
            .map_err(|e| SweepError::Sink(Box::new(e)))
    }
}

/// The plots, the traced curves' tables and the time histories of a sweep into `dir`.
fn write_figures(
    dir: &Path,
    result: &SweepResult,
    curves: &SweepCurves,
    written: &mut Vec<PathBuf>,
) -> Result<(), OutputError> {
    for (j, m) in result.mesh_names.iter().enumerate() {
        let plot = dslr_plot_of(
            result,
            curves,
            j,
            format!("Dynamic-to-static load ratio, mesh {m}: {}", result.title),
        );
        let p = dir.join(format!("dslr_{m}.svg"));
        write_plot(&plot, p, written)?;
        if !result.curves.is_empty() {
            let mut plot = LinePlot::new(
                format!("Solution curves, mesh {m}: {}", result.title),
                "driver speed (rpm)",
                "DSLR max = F / W (-)",
            );
            for s in curve_series(result, curves, j) {
                plot = plot.series(s);
            }
            let p = dir.join(format!("branches_{m}.svg"));
            write_plot(&plot, p, written)?;
        }
        let plot = dte_plot_of(
            curves,
            j,
            format!("Dynamic transmission error, mesh {m}: {}", result.title),
        );
        let p = dir.join(format!("dte_{m}.svg"));
        write_plot(&plot, p, written)?;
    }
    if let Some((panels, drawable)) = bearing_force_panels_of(
        result,
        curves,
        format!("Dynamic bearing forces: {}", result.title),
    ) {
        let p = dir.join("bearing_forces.svg");
        panels.write_svg(&p, 1000, bearing_force_panels_height_px(drawable))?;
        written.push(p);
    }

    if !result.curves.is_empty() {
        write_continuation(dir, result, written)?;
    }

    // Time histories over one period (thesis figs. 5.49-5.52).
    for th in &result.time_histories {
        let mut cols = vec!["time_s".to_string()];
        for m in &result.mesh_names {
            cols.push(format!("{m}_relative_displacement_m"));
            cols.push(format!("{m}_mesh_force_n"));
            cols.push(format!("{m}_dte_m"));
        }
        let mut t = Table::new(cols)?;
        for (k, &time) in th.time_s.iter().enumerate() {
            let mut row = vec![Cell::from(time)];
            for j in 0..result.mesh_names.len() {
                row.push(th.relative_displacement_m[j][k].into());
                row.push(th.mesh_force_n[j][k].into());
                row.push(th.dte_m[j][k].into());
            }
            t.push_row(row)?;
        }
        let stem = format!(
            "time_history_{:.0}rpm_{}",
            th.speed_rpm,
            th.direction.name()
        );
        let p = dir.join(format!("{stem}.csv"));
        t.write_csv(&p)?;
        written.push(p);
        let mut panels = Panels::new(format!(
            "One period at {:.0} rpm ({} sweep)",
            th.speed_rpm,
            th.direction.name()
        ));
        for (j, m) in result.mesh_names.iter().enumerate() {
            let pts = |v: &Vec<f64>| -> Vec<(f64, f64)> {
                th.time_s.iter().copied().zip(v.iter().copied()).collect()
            };
            let (f_unit, f_name) = units::force(units::max_abs(&th.mesh_force_n[j]));
            panels = panels
                .panel(
                    LinePlot::new(
                        format!("relative displacement p, mesh {m}"),
                        "time (ms)",
                        "p (um)",
                    )
                    .series(
                        Series::line("", pts(&th.relative_displacement_m[j]))
                            .scaled(MS_PER_S, UM_PER_M),
                    ),
                )
                .panel(
                    LinePlot::new(
                        format!("mesh force, mesh {m}"),
                        "time (ms)",
                        format!("F ({f_name})"),
                    )
                    .series(Series::line("", pts(&th.mesh_force_n[j])).scaled(MS_PER_S, f_unit)),
                )
                .panel(
                    LinePlot::new(
                        format!("dynamic transmission error, mesh {m}"),
                        "time (ms)",
                        "DTE (um)",
                    )
                    .series(Series::line("", pts(&th.dte_m[j])).scaled(MS_PER_S, UM_PER_M)),
                );
        }
        let p = dir.join(format!("{stem}.svg"));
        panels.write_svg(&p, 900, 300 * 3 * result.mesh_names.len() as u32)?;
        written.push(p);
    }
    Ok(())
}

/// The DSLR plot of mesh `j` (dslr_<mesh>.svg and the report): max and min of the stable
/// solutions per branch (down sweeps dashed), the unstable parts, the located bifurcations and
/// the time integration where no stable periodic motion exists.
pub(crate) fn dslr_plot(result: &SweepResult, j: usize, title: String) -> LinePlot {
    dslr_plot_of(result, &SweepCurves::of(result), j, title)
}

/// [`dslr_plot`] from the branches' `curves`.
fn dslr_plot_of(result: &SweepResult, curves: &SweepCurves, j: usize, title: String) -> LinePlot {
    let mut plot = LinePlot::new(title, "driver speed (rpm)", "DSLR = F / W (-)");
    for s in series_for(curves, "max", |b| &b.dslr_max[j]) {
        plot = plot.series(s);
    }
    for s in series_for(curves, "min", |b| &b.dslr_min[j]) {
        plot = plot.series(s);
    }
    for s in stability_series(result, curves, j) {
        plot = plot.series(s);
    }
    plot
}

/// The peak-to-peak dynamic transmission error of mesh `j` per branch, in um (dte_<mesh>.svg
/// and the report).
pub(crate) fn dte_plot(result: &SweepResult, j: usize, title: String) -> LinePlot {
    dte_plot_of(&SweepCurves::of(result), j, title)
}

/// [`dte_plot`] from the branches' `curves`.
fn dte_plot_of(curves: &SweepCurves, j: usize, title: String) -> LinePlot {
    let mut plot = LinePlot::new(title, "driver speed (rpm)", "DTE peak-to-peak (um)");
    for s in series_for(curves, "DTE p-p", |b| &b.dte[j]) {
        plot = plot.series(s.scaled(1.0, UM_PER_M));
    }
    plot
}

/// Height (px) of the bearing-force panels for `panels` drawable bearings.
pub(crate) fn bearing_force_panels_height_px(panels: u32) -> u32 {
    60 + 260 * panels
}

/// The dynamic bearing forces, one panel per bearing with its own scale (on one axis the
/// lightly loaded bearings were flat lines under the legend of twelve curves), with the number
/// of panels; `None` when no bearing has a drawable point (bearing_forces.svg and the report).
pub(crate) fn bearing_force_panels(result: &SweepResult, title: String) -> Option<(Panels, u32)> {
    bearing_force_panels_of(result, &SweepCurves::of(result), title)
}

/// [`bearing_force_panels`] from the branches' `curves`.
fn bearing_force_panels_of(
    result: &SweepResult,
    curves: &SweepCurves,
    title: String,
) -> Option<(Panels, u32)> {
    let largest = (curves.branches.iter())
        .map(|b| b.force_max_abs)
        .fold(0.0, f64::max);
    let (f_unit, f_name) = units::force(largest);
    let mut panels = Panels::new(title);
    let mut drawable = 0;
    for (bi, b) in result.bearing_names.iter().enumerate() {
        let mut plot = LinePlot::new(
            format!("bearing {b}"),
            "driver speed (rpm)",
            format!("dynamic force ({f_name})"),
        );
        let series: Vec<Series> = series_for(curves, "", |br| &br.force[bi])
            .into_iter()
            .zip(&curves.branches)
            .map(|(s, br)| {
                let mut s = s.scaled(1.0, f_unit);
                s.name = format!("{} sweep", br.direction.name());
                s
            })
            .collect();
        if series
            .iter()
            .any(|s| s.points.iter().any(|p| p.0.is_finite() && p.1.is_finite()))
        {
            drawable += 1;
            for s in series {
                plot = plot.series(s);
            }
            panels = panels.panel(plot);
        }
    }
    (drawable > 0).then_some((panels, drawable))
}

/// Light grey of the unstable parts of the solution curves.
const UNSTABLE_GREY: Rgb = Rgb(160, 160, 160);

/// The markers of a kind of located point, with its legend name and colour.
fn kind_style(kind: PointKind) -> (&'static str, Rgb) {
    match kind {
        PointKind::Fold => ("fold", Rgb(214, 39, 40)),
        PointKind::PeriodDoubling => ("period doubling", Rgb(148, 103, 189)),
        PointKind::NeimarkSacker => ("Neimark-Sacker", Rgb(44, 160, 44)),
        PointKind::Peak => ("DSLR peak", Rgb(127, 127, 127)),
        PointKind::Regular => ("", Rgb(0, 0, 0)),
    }
}

/// Unstable parts of the traced curves (grey, dashed), the located bifurcations (markers) and
/// the speeds without stable periodic motion (the time integration's DSLR, markers), for the
/// DSLR plot of mesh `j`.
fn stability_series(result: &SweepResult, curves: &SweepCurves, j: usize) -> Vec<Series> {
    let mut out = Vec::new();
    let mut unstable: Vec<(f64, f64)> = Vec::new();
    for c in &result.curves {
        let mut last_unstable = false;
        for p in &c.points {
            if p.is_unstable() || (last_unstable && p.kind.is_bifurcation()) {
                unstable.push((p.speed_rpm, p.meshes[j].dslr_max));
                last_unstable = p.is_unstable();
            } else {
                if last_unstable {
                    // Close the unstable stretch on the boundary point.
                    unstable.push((p.speed_rpm, p.meshes[j].dslr_max));
                }
                unstable.push((f64::NAN, f64::NAN));
                last_unstable = false;
            }
        }
        unstable.push((f64::NAN, f64::NAN));
    }
    for b in &curves.branches {
        for &p in &b.unstable[j] {
            unstable.push(p);
            unstable.push((f64::NAN, f64::NAN));
        }
    }
    if unstable.iter().any(|p| p.0.is_finite()) {
        out.push(Series::dashed("unstable solutions", unstable).with_color(UNSTABLE_GREY));
    }
    for kind in [
        PointKind::Fold,
        PointKind::PeriodDoubling,
        PointKind::NeimarkSacker,
    ] {
        let pts: Vec<(f64, f64)> = result
            .bifurcations
            .iter()
            .filter(|b| b.kind == kind)
            .map(|b| (b.speed_rpm, b.dslr_max[j]))
            .collect();
        if !pts.is_empty() {
            let (name, color) = kind_style(kind);
            out.push(Series::scatter(name, pts).with_markers().with_color(color));
        }
    }
    for b in &curves.branches {
        let pts = b.time_domain[j].clone();
        if !pts.is_empty() {
            out.push(
                Series::scatter(
                    format!(
                        "no stable periodic motion, time integration ({} sweep)",
                        b.direction.name()
                    ),
                    pts,
                )
                .with_markers()
                .with_color(Rgb(0, 0, 0)),
            );
        }
    }
    out
}

/// Every traced curve: stable parts solid (one colour per period), unstable parts grey dashed,
/// located points as markers.
fn curve_series(result: &SweepResult, curves: &SweepCurves, j: usize) -> Vec<Series> {
    let mut out = Vec::new();
    let mut periods: Vec<usize> = result.curves.iter().map(|c| c.period).collect();
    periods.sort_unstable();
    periods.dedup();
    for (pi, &period) in periods.iter().enumerate() {
        let mut stable = Vec::new();
        for c in result.curves.iter().filter(|c| c.period == period) {
            for p in &c.points {
                if p.is_unstable() {
                    stable.push((f64::NAN, f64::NAN));
                } else {
                    stable.push((p.speed_rpm, p.meshes[j].dslr_max));
                }
            }
            stable.push((f64::NAN, f64::NAN));
        }
        out.push(Series::line(format!("stable, period {period}"), stable).with_color(palette(pi)));
    }
    out.extend(
        stability_series(result, curves, j)
            .into_iter()
            .filter(|s| !s.name.starts_with("no stable")),
    );
    let peaks: Vec<(f64, f64)> = result
        .curves
        .iter()
        .flat_map(|c| c.points.iter())
        .filter(|p| p.kind == PointKind::Peak)
        .map(|p| (p.speed_rpm, p.meshes[j].dslr_max))
        .collect();
    if !peaks.is_empty() {
        let (name, color) = kind_style(PointKind::Peak);
        out.push(Series::scatter(name, peaks).with_color(color));
    }
    out
}

/// branches.csv (every traced point), bifurcations.csv and jumps.csv.
fn write_continuation(
    dir: &Path,
    result: &SweepResult,
    written: &mut Vec<PathBuf>,
) -> Result<(), OutputError> {
    let mut cols: Vec<String> = [
        "curve",
        "period",
        "point",
        "arclength",
        "speed_rpm",
        "stability",
        "floquet_multiplier_max",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for m in &result.mesh_names {
        for c in ["dslr_max", "dslr_min", "regime"] {
            cols.push(format!("{m}_{c}"));
        }
    }
    let mut t = Table::new(cols)?;
    for c in &result.curves {
        for p in &c.points {
            let (stability, modulus) = match &p.floquet {
                Some(f) => (
                    Cell::from(if p.kind.is_bifurcation() {
                        "critical"
                    } else if f.stable {
                        "stable"
                    } else {
                        "unstable"
                    }),
                    Cell::from(f.max_modulus),
                ),
                None => (empty(), empty()),
            };
            let mut row = vec![
                Cell::from(c.id),
                c.period.into(),
                p.kind.name().into(),
                p.arclength.into(),
                p.speed_rpm.into(),
                stability,
                modulus,
            ];
            for m in &p.meshes {
                row.push(m.dslr_max.into());
                row.push(m.dslr_min.into());
                row.push(regime_name(m.regime).into());
            }
            t.push_row(row)?;
        }
    }
    let path = dir.join("branches.csv");
    t.write_csv(&path)?;
    written.push(path);

    let mut cols: Vec<String> = [
        "curve",
        "period",
        "type",
        "speed_rpm",
        "arclength",
        "multiplier_re",
        "multiplier_im",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for m in &result.mesh_names {
        cols.push(format!("{m}_dslr_max"));
    }
    let mut t = Table::new(cols)?;
    for b in &result.bifurcations {
        let (re, im) = b
            .multiplier
            .map(|(re, im)| (Cell::from(re), Cell::from(im)))
            .unwrap_or_else(|| (empty(), empty()));
        let mut row = vec![
            Cell::from(b.curve),
            b.period.into(),
            b.kind.name().into(),
            b.speed_rpm.into(),
            b.arclength.into(),
            re,
            im,
        ];
        row.extend(b.dslr_max.iter().map(|&d| Cell::from(d)));
        t.push_row(row)?;
    }
    let path = dir.join("bifurcations.csv");
    t.write_csv(&path)?;
    written.push(path);

    let mut t = Table::new(
        [
            "direction",
            "from_speed_rpm",
            "to_speed_rpm",
            "from_curve",
            "to_curve",
            "cause",
        ]
        .iter()
        .map(|s| s.to_string()),
    )?;
    for j in &result.jumps {
        t.push_row(vec![
            Cell::from(j.direction.name()),
            j.jump.from_speed_rpm.into(),
            j.jump.to_speed_rpm.into(),
            j.jump.from_curve.map(Cell::from).unwrap_or_else(empty),
            j.jump.to_curve.map(Cell::from).unwrap_or_else(empty),
            j.jump.cause.as_str().into(),
        ])?;
    }
    let path = dir.join("jumps.csv");
    t.write_csv(&path)?;
    written.push(path);
    Ok(())
}

/// confirmation.csv: the time-domain check of the points that are not stable period-1
/// solutions (`gearsim sweep --confirm`). The DSLR columns are `sweep_dslr_max` and
/// `time_domain_dslr_max` for a single mesh, `<mesh>_sweep_dslr_max` and
/// `<mesh>_time_domain_dslr_max` per mesh (names in `mesh_names`, case order) for several.
pub fn write_confirmation(
    dir: &Path,
    mesh_names: &[String],
    confirmations: &[crate::sweep::confirm::Confirmation],
) -> Result<PathBuf, OutputError> {
    let per_mesh = |column: &str| mesh_columns(mesh_names, column);
    let mut cols: Vec<String> = ["speed_rpm", "direction", "status", "period"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    cols.extend(per_mesh("sweep_dslr_max"));
    cols.push("time_domain_periodicity".to_string());
    cols.extend(per_mesh("time_domain_dslr_max"));
    cols.push("agree".to_string());
    let mut t = Table::new(cols)?;
    for c in confirmations {
        let mut row = vec![
            Cell::from(c.speed_rpm),
            c.direction.name().into(),
            c.status.name().into(),
            c.period.map(Cell::from).unwrap_or_else(empty),
        ];
        row.extend(c.sweep_dslr_max.iter().map(|&d| {
            if d.is_finite() {
                Cell::from(d)
            } else {
                empty()
            }
        }));
        row.push(c.periodicity.as_str().into());
        row.extend(c.dslr_max.iter().map(|&d| Cell::from(d)));
        row.push((if c.agree { "yes" } else { "no" }).into());
        t.push_row(row)?;
    }
    let path = dir.join("confirmation.csv");
    t.write_csv(&path)?;
    Ok(path)
}
