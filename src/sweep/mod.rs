//! Speed sweep: the harmonic-balance solutions over the speed range, which of them a run-up
//! and a run-down of the machine follow, their stability and period, and typed results per
//! speed point.
//!
//! Two ways (the case's `[analysis.continuation]`):
//! - traced (default, `traced.rs`): arclength continuation of the solution curves through
//!   their folds, Floquet stability of every point, bifurcations located, period-doubled
//!   curves, and physical up and down sweeps that jump where the followed solution ends or
//!   loses stability to what a time integration from there reaches (docs/continuation.md);
//! - stepped (`enabled = false`): the condensed problems at every grid speed are computed in
//!   parallel (rayon); the forward and backward sweeps follow one branch each, sequentially
//!   from the neighbouring speed's solution (hb::branch); every converged point still gets its
//!   Floquet verdict.
//!
//! A linear model (no backlash) with a time-varying mesh stiffness is always swept stepped:
//! its periodic solution is unique, and where it is unstable (a parametric resonance) the
//! motion grows without bound; those points are reported with status `unstable`.
//!
//! `independent` solves every grid speed in parallel from its linear solution, with its
//! verdict. A point that did not converge carries no values: its status says why.

pub mod confirm;
// The curve tracer: tests/continuation.rs builds a `curves::Family`; its result types are
// re-exported below.
#[doc(hidden)]
pub mod curves;
mod linear;
pub(crate) mod traced;
pub(crate) mod walk;

use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;

use crate::case::{Analysis, Continuation, Method, SweepDirection};
use crate::condense::SpeedPoint;
use crate::error::ModelError;
use crate::hb::continuation::ContinuationError;
use crate::hb::fourier::{self, FourierWorkspace};
use crate::hb::{
    self, follow_branch_with, summarize_mesh, time_history, BranchOptions, BranchPoint,
    ContactRegime, DescribingOptions, NewtonOptions, PointSolver, Relaxation, StartGuess,
};
use crate::model::Model;
use crate::sim::model::SimError;
use crate::stability::{FloquetMethod, StabilityError, StabilityModel};
pub use curves::{
    Bifurcation, Curve, CurveEnd, CurveOrigin, CurvePoint, MeshState, PointKind,
    FOLD_MULTIPLIER_MISMATCH,
};

/// Name of the per-mesh quantity `column` of mesh `mesh` among `mesh_count` meshes in files
/// and summaries: `column` itself for a single mesh (so single-mesh files keep their names),
/// `<mesh>_<column>` for several.
pub fn mesh_column(mesh: &str, mesh_count: usize, column: &str) -> String {
    if mesh_count == 1 {
        column.to_string()
    } else {
        format!("{mesh}_{column}")
    }
}

/// [`mesh_column`] of `column` for every mesh in `mesh_names`, in order.
pub fn mesh_columns(mesh_names: &[String], column: &str) -> Vec<String> {
    mesh_names
        .iter()
        .map(|m| mesh_column(m, mesh_names.len(), column))
        .collect()
}
pub use walk::{Jump, TimeDomainSummary};

/// Direction of a sweep branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum Direction {
    /// Increasing speed, following the branch.
    Up,
    /// Decreasing speed, following the branch.
    Down,
    /// Every point from its linear solution.
    Independent,
}

impl Direction {
    /// Lower-case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Up => "up",
            Direction::Down => "down",
            Direction::Independent => "independent",
        }
    }
}

/// Mesh quantities at one converged speed point.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct MeshPoint {
    /// max F / W.
    pub dslr_max: f64,
    /// min F / W (F = k_h f_b(p) + c p': negative when the teeth separate fast, since the
    /// damper acts while they are apart, or on back-side contact).
    pub dslr_min: f64,
    /// max and min of the elastic force k_h f_b(p) over W (0 while the teeth are apart,
    /// negative only on back-side contact).
    pub elastic_dslr_max: f64,
    pub elastic_dslr_min: f64,
    pub max_force_n: f64,
    pub min_force_n: f64,
    /// Mean mesh force (N); equals W.
    pub mean_force_n: f64,
    /// Contact regime (thesis eqs. 2.18-2.20).
    pub regime: ContactRegime,
    /// Dynamic transmission error w.x: peak-to-peak and rms about its mean (m).
    pub dte_peak_to_peak_m: f64,
    pub dte_rms_m: f64,
    /// Amplitudes |DTE_h| of the mesh-frequency harmonics h = 1..H (m).
    pub dte_harmonics_m: Vec<f64>,
}

/// Bearing quantities at one converged speed point.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct BearingPoint {
    /// Magnitude of the static (mean) bearing force (N).
    pub static_force_n: f64,
    /// Largest magnitude over the period of the dynamic part F(t) - F_mean (N).
    pub dynamic_force_n: f64,
    /// Largest magnitude of the total force over the period (N).
    pub max_force_n: f64,
    /// Half peak-to-peak of the x and y force components (N).
    pub fx_amplitude_n: f64,
    pub fy_amplitude_n: f64,
    /// Largest dynamic displacement magnitude at the bearing (m).
    pub dynamic_displacement_m: f64,
    /// Axial force and tilting moments, recovered when the model has a helical mesh (None
    /// otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axial: Option<BearingAxialPoint>,
    /// Contact of a bearing in radial clearance (None: a linear bearing).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clearance: Option<ClearancePoint>,
}

/// Contact of a bearing in radial clearance over one period, from the journal's orbit
/// (ux(t), uy(t)) at the output samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct ClearancePoint {
    /// Share of the period with the journal on the race, r = |u| > c (-): 1 permanent
    /// contact, 0 never touching.
    pub contact_fraction: f64,
    /// Largest radial displacement r = |u| of the journal over the period (m).
    pub max_eccentricity_m: f64,
    /// Largest elastic radial force k (r - c) over the period (N; 0 without contact).
    pub max_radial_force_n: f64,
}

/// The axial force and tilting moments a bearing transmits (helical meshes load them): kzz uz
/// and k_tilt (rx, ry) over the period.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize)]
pub struct BearingAxialPoint {
    /// Static (mean) axial force on the bearing, kzz uz_0 (N), signed along +z.
    pub static_axial_force_n: f64,
    /// Half peak-to-peak of the axial force (N).
    pub axial_force_amplitude_n: f64,
    /// Static tilting moments about x and y, k_tilt (rx_0, ry_0) (N m).
    pub static_moment_x_n_m: f64,
    pub static_moment_y_n_m: f64,
    /// Largest magnitude of the dynamic part of the tilting moment (N m).
    pub dynamic_moment_n_m: f64,
}

/// Response of one probe (case `[[probes]]`) at a converged point, per direction of the
/// probe (its order in the case).
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct ProbePoint {
    /// Peak-to-peak displacement over the period (m; rad for a rotation).
    pub peak_to_peak: Vec<f64>,
    /// Amplitudes |X_k| of the harmonics k = 1..H of the fundamental (m; rad for a rotation).
    pub harmonic_amplitudes: Vec<Vec<f64>>,
    /// The harmonics X_0..X_H themselves as (re, im), x(t) = X_0 + sum Re(X_k e^{i k w t})
    /// (m; rad for a rotation).
    pub harmonics: Vec<Vec<(f64, f64)>>,
}

/// Values at a converged point.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct PointValues {
    pub meshes: Vec<MeshPoint>,
    pub bearings: Vec<BearingPoint>,
    /// Per probe of the model (case order).
    pub probes: Vec<ProbePoint>,
}

/// Floquet verdict of a point's periodic solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct PointStability {
    /// Every multiplier inside the unit circle.
    pub stable: bool,
    /// Largest |Floquet multiplier|.
    pub max_multiplier_modulus: f64,
}

/// How a speed point was reached: where its accepted harmonic-balance attempt started, or
/// what stands in for one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum PointStart {
    /// From the linear permanent-contact solution, on its own (an independent sweep).
    Linear,
    /// Along a stepped branch ([`hb::follow_branch`]): where the accepted attempt started.
    Branch(StartGuess),
    /// On traced curve `curve` (Newton from the curve interpolated at the grid speed).
    Curve(usize),
    /// No periodic solution was followed here: the time integration's steady state.
    TimeIntegration,
    /// Nothing was followed here (a traced sweep without any curve, or whose integration
    /// failed at this speed).
    Failed,
}

/// Why a speed point has neither a periodic solution nor a time-domain steady state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum PointFailure {
    /// The point solver stopped without reaching its tolerance.
    Solver(hb::NotConvergedReason),
    /// A traced sweep had no solution to follow at this speed, and the time integration gave
    /// nothing (it failed, or had no state to start from).
    NoSteadyState,
    /// No harmonic-balance solution converged from the linear start at any speed of a traced
    /// sweep: there was no curve to walk on.
    NoCurve,
}

/// What a speed point found.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub enum PointOutcome {
    /// A converged periodic (harmonic-balance) solution.
    Periodic {
        /// Mesh and bearing quantities of the solution.
        values: PointValues,
        /// Floquet verdict (None: not analysed).
        stability: Option<PointStability>,
        /// Period of the solution in fundamental periods (1, 2, 4, ...).
        period: usize,
        /// Traced curve the solution lies on (None: a stepped or independent sweep).
        curve: Option<usize>,
    },
    /// No stable periodic solution here (traced sweeps): what the time integration found.
    NotPeriodic {
        /// The steady state of the integration at this speed.
        time_domain: TimeDomainSummary,
    },
    /// Nothing converged.
    NotConverged {
        /// Why.
        reason: PointFailure,
    },
}

/// One speed point of a branch.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct SpeedResult {
    /// Driver speed (rpm).
    pub speed_rpm: f64,
    /// Per mesh (in the case's mesh order), its mesh frequency at this speed (Hz).
    pub mesh_frequency_hz: Vec<f64>,
    /// Iterations spent on this point (all attempts; 0 where no solve ran).
    pub iterations: usize,
    /// Final relative residual of the accepted attempt (NaN where no solve ran).
    pub relative_residual: f64,
    /// How the point was reached.
    pub start: PointStart,
    /// Harmonic coefficients of each mesh's p (m; mesh-major, `hb` layout, harmonics of the
    /// fundamental divided by the period) of the accepted attempt, also when it did not
    /// converge (for diagnosis); empty where no solve ran.
    pub coefficients: Vec<f64>,
    /// What the point found.
    pub outcome: PointOutcome,
}

/// What a speed point is, for files and summaries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum PointStatus {
    /// A stable (or not analysed) periodic solution.
    Converged,
    /// A periodic solution that its Floquet multipliers say is unstable.
    Unstable,
    /// No stable periodic motion: the time integration says what happens instead.
    NotPeriodic,
    /// Nothing converged.
    NotConverged,
}

impl PointStatus {
    /// Lower-case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            PointStatus::Converged => "converged",
            PointStatus::Unstable => "unstable",
            PointStatus::NotPeriodic => "not_periodic",
            PointStatus::NotConverged => "not_converged",
        }
    }
}

impl SpeedResult {
    /// A point where nothing was solved: `outcome` as given, no iterations, NaN residual, no
    /// coefficients.
    pub(crate) fn unsolved(
        model: &Model,
        speed_rpm: f64,
        start: PointStart,
        outcome: PointOutcome,
    ) -> Self {
        SpeedResult {
            speed_rpm,
            mesh_frequency_hz: model
                .meshes
                .iter()
                .map(|m| m.mesh_frequency.value() * speed_rpm / 60.0)
                .collect(),
            iterations: 0,
            relative_residual: f64::NAN,
            start,
            coefficients: Vec::new(),
            outcome,
        }
    }

    /// A point that did not converge for `reason`, with nothing solved.
    pub(crate) fn failed(
        model: &Model,
        speed_rpm: f64,
        start: PointStart,
        reason: PointFailure,
    ) -> Self {
        Self::unsolved(
            model,
            speed_rpm,
            start,
            PointOutcome::NotConverged { reason },
        )
    }

    /// The point of a harmonic-balance solve `sol` at `point`, `iterations` spent on it: when
    /// it converged, a periodic outcome with its values and the stability, period and curve
    /// that `periodic` gives for its coefficients; else not converged, with the solver's reason.
    fn solved(
        model: &Model,
        point: &SpeedPoint,
        start: PointStart,
        sol: hb::PointSolution,
        iterations: usize,
        output_samples: usize,
        periodic: impl FnOnce(&[f64]) -> (Option<PointStability>, usize, Option<usize>),
    ) -> Result<Self, SweepError> {
        let outcome = match sol.status {
            hb::PointStatus::Converged { .. } => {
                let values = point_values(model, point, &sol.coeffs, output_samples)?;
                let (stability, period, curve) = periodic(&sol.coeffs);
                PointOutcome::Periodic {
                    values,
                    stability,
                    period,
                    curve,
                }
            }
            hb::PointStatus::NotConverged { reason, .. } => PointOutcome::NotConverged {
                reason: PointFailure::Solver(reason),
            },
        };
        let mut r = Self::unsolved(model, point.speed_rpm, start, outcome);
        r.iterations = iterations;
        r.relative_residual = sol.status.relative_residual();
        r.coefficients = sol.coeffs;
        Ok(r)
    }

    /// The point's status.
    pub fn status(&self) -> PointStatus {
        match &self.outcome {
            PointOutcome::Periodic {
                stability: Some(s), ..
            } if !s.stable => PointStatus::Unstable,
            PointOutcome::Periodic { .. } => PointStatus::Converged,
            PointOutcome::NotPeriodic { .. } => PointStatus::NotPeriodic,
            PointOutcome::NotConverged { .. } => PointStatus::NotConverged,
        }
    }

    /// A periodic solution converged here (stable, unstable or not analysed).
    pub fn is_periodic(&self) -> bool {
        matches!(self.outcome, PointOutcome::Periodic { .. })
    }

    /// The values of the periodic solution, stable or not (None without one).
    pub fn values(&self) -> Option<&PointValues> {
        match &self.outcome {
            PointOutcome::Periodic { values, .. } => Some(values),
            _ => None,
        }
    }

    /// The point's values where they describe the motion that happens: a stable (or not
    /// analysed) periodic solution.
    pub fn stable_values(&self) -> Option<&PointValues> {
        match self.status() {
            PointStatus::Converged => self.values(),
            _ => None,
        }
    }

    /// Floquet verdict of the periodic solution (None: none, or not analysed).
    pub fn stability(&self) -> Option<PointStability> {
        match &self.outcome {
            PointOutcome::Periodic { stability, .. } => *stability,
            _ => None,
        }
    }

    /// Period of the periodic solution in fundamental periods (None: no periodic solution).
    pub fn period(&self) -> Option<usize> {
        match &self.outcome {
            PointOutcome::Periodic { period, .. } => Some(*period),
            _ => None,
        }
    }

    /// Traced curve of the periodic solution (None: none, or a stepped sweep).
    pub fn curve(&self) -> Option<usize> {
        match &self.outcome {
            PointOutcome::Periodic { curve, .. } => *curve,
            _ => None,
        }
    }

    /// What the time integration found where there is no stable periodic solution.
    pub fn time_domain(&self) -> Option<&TimeDomainSummary> {
        match &self.outcome {
            PointOutcome::NotPeriodic { time_domain } => Some(time_domain),
            _ => None,
        }
    }

    /// Max and min DSLR of mesh `mesh` of the motion at this speed: the stable (or not
    /// analysed) periodic solution's, or the time integration's where there is no stable
    /// periodic motion; None for an unstable or failed point.
    pub fn motion_dslr(&self, mesh: usize) -> Option<(f64, f64)> {
        match self.status() {
            PointStatus::Converged => self
                .values()
                .and_then(|v| v.meshes.get(mesh))
                .map(|m| (m.dslr_max, m.dslr_min)),
            PointStatus::NotPeriodic => self
                .time_domain()
                .and_then(|t| Some((*t.dslr_max.get(mesh)?, *t.dslr_min.get(mesh)?))),
            PointStatus::Unstable | PointStatus::NotConverged => None,
        }
    }
}

/// A sweep branch.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Branch {
    pub direction: Direction,
    /// Points in ascending speed order (whatever the direction).
    pub points: Vec<SpeedResult>,
    /// Per mesh: the largest DSLR along the solution the sweep followed, between grid speeds
    /// included (located peaks and fold points of the traced curves): (speed rpm, DSLR).
    /// Empty for a stepped sweep.
    pub peak_dslr: Vec<(f64, f64)>,
}

impl Branch {
    /// Per mesh, the largest DSLR of the branch: the traced peak if known, else the largest
    /// over its grid points (speed rpm, DSLR); None for a mesh without any value.
    pub fn max_dslr(&self, mesh: usize) -> Option<(f64, f64)> {
        max_motion_dslr(
            self.points.iter().map(|p| {
                let dslr = p.motion_dslr(mesh).map_or(f64::NAN, |d| d.0);
                (p.speed_rpm, p.status(), dslr)
            }),
            self.peak_dslr.get(mesh).copied(),
        )
    }

    /// The compact record of the branch ([`BranchRecords`]): what the summaries read.
    pub fn records(&self) -> BranchRecords {
        BranchRecords {
            direction: self.direction,
            peak_dslr: self.peak_dslr.clone(),
            points: self.points.iter().map(SpeedResult::record).collect(),
        }
    }

    /// (speed rpm, `quantity`) at every point of the branch with a stable (or not analysed)
    /// periodic solution where `quantity` gives a value, in ascending speed order:
    /// `branch.series(|v| Some(v.meshes[0].dte_rms_m))`.
    pub fn series(&self, quantity: impl Fn(&PointValues) -> Option<f64>) -> Vec<(f64, f64)> {
        self.points
            .iter()
            .filter_map(|p| Some((p.speed_rpm, quantity(p.stable_values()?)?)))
            .collect()
    }

    /// (speed rpm, max DSLR) of mesh number `mesh` at every point with a motion
    /// ([`SpeedResult::motion_dslr`]: the stable periodic solution's, or the time
    /// integration's where there is none), in ascending speed order.
    pub fn dslr_max_series(&self, mesh: usize) -> Vec<(f64, f64)> {
        self.points
            .iter()
            .filter_map(|p| Some((p.speed_rpm, p.motion_dslr(mesh)?.0)))
            .collect()
    }
}

/// The largest of `points`' motion DSLR (speed rpm, status, DSLR of the motion or NaN): the
/// stable periodic points first, then the time-domain ones, then the traced `peak`; the first
/// of equal values wins.
fn max_motion_dslr(
    points: impl Iterator<Item = (f64, PointStatus, f64)> + Clone,
    peak: Option<(f64, f64)>,
) -> Option<(f64, f64)> {
    let of = |status: PointStatus| {
        points
            .clone()
            .filter(move |p| p.1 == status)
            .map(|p| (p.0, p.2))
    };
    of(PointStatus::Converged)
        .chain(of(PointStatus::NotPeriodic))
        .chain(peak)
        .fold(None, |best: Option<(f64, f64)>, x| match best {
            Some(b) if b.1 >= x.1 => Some(b),
            _ => Some(x),
        })
}

/// What the summaries of a sweep (console, failure list, JSON) need of a speed point, kept
/// for every point when the points themselves go to a [`PointSink`] (about 100 B against
/// 1.5 kB for a [`SpeedResult`] on Kubo).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointRecord {
    /// Driver speed (rpm).
    pub speed_rpm: f64,
    /// What the point is.
    pub status: PointStatus,
    /// Period of the periodic solution in fundamental periods (None without one).
    pub period: Option<usize>,
    /// Why nothing converged (None: something did).
    pub failure: Option<PointFailure>,
    /// Iterations spent on the point.
    pub iterations: usize,
    /// Final relative residual (NaN where no solve ran).
    pub relative_residual: f64,
    /// Per mesh, the max DSLR of the motion ([`SpeedResult::motion_dslr`]; NaN where none).
    pub motion_dslr_max: Box<[f64]>,
    /// The bearings in clearance with a contact value here: (bearing index, contact).
    pub clearance: Box<[(usize, ClearancePoint)]>,
}

impl SpeedResult {
    /// The point's compact record.
    pub fn record(&self) -> PointRecord {
        let meshes = self.mesh_frequency_hz.len();
        PointRecord {
            speed_rpm: self.speed_rpm,
            status: self.status(),
            period: self.period(),
            failure: match &self.outcome {
                PointOutcome::NotConverged { reason } => Some(*reason),
                _ => None,
            },
            iterations: self.iterations,
            relative_residual: self.relative_residual,
            motion_dslr_max: (0..meshes)
                .map(|j| self.motion_dslr(j).map_or(f64::NAN, |d| d.0))
                .collect(),
            clearance: self
                .values()
                .map(|v| {
                    v.bearings
                        .iter()
                        .enumerate()
                        .filter_map(|(i, b)| Some((i, b.clearance?)))
                        .collect()
                })
                .unwrap_or_default(),
        }
    }
}

/// The compact records of a branch, in ascending speed order.
#[derive(Debug, Clone, Serialize)]
pub struct BranchRecords {
    pub direction: Direction,
    /// As [`Branch::peak_dslr`].
    pub peak_dslr: Vec<(f64, f64)>,
    pub points: Vec<PointRecord>,
}

impl BranchRecords {
    /// [`Branch::max_dslr`] from the records (the same value).
    pub fn max_dslr(&self, mesh: usize) -> Option<(f64, f64)> {
        max_motion_dslr(
            self.points.iter().map(|p| {
                let dslr = p.motion_dslr_max.get(mesh).copied().unwrap_or(f64::NAN);
                (p.speed_rpm, p.status, dslr)
            }),
            self.peak_dslr.get(mesh).copied(),
        )
    }
}

/// Where a streamed sweep ([`run_streamed`]) hands its points as they are made (the CSV
/// writers: `output::sweep::SweepWriter`), so that a long sweep never holds them all.
pub trait PointSink: Sync {
    /// Called once, before the first point, with the number of harmonics of the fundamental
    /// the sweep balances (the probes' columns) and the order in which the run-down's points
    /// will come.
    fn begin(&self, harmonics: usize, run_down: PointOrder) -> Result<(), SweepError>;
    /// One finished point of the branch swept in `direction`. The points of `Up` and
    /// `Independent` come in ascending speed, those of `Down` in the order given to
    /// [`Self::begin`]; the branches may run at the same time, on different threads.
    fn point(&self, direction: Direction, point: &SpeedResult) -> Result<(), SweepError>;
}

/// The order in which a branch's points reach a [`PointSink`]. A stepped run-down makes its
/// points in descending speed (each from the one before); a traced sweep makes every
/// branch's grid points after its walks, in ascending speed, so that a solution both
/// directions share is made once and handed to both in the same chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointOrder {
    Ascending,
    Descending,
}

/// A streamed sweep's result: [`SweepResult`] without its points (`branches` is empty; the
/// curves, jumps and time histories are there) and the compact record of every point.
#[derive(Debug, Clone)]
pub struct StreamedSweep {
    pub result: SweepResult,
    /// Per branch, in the order of [`SweepOptions::directions`].
    pub branches: Vec<BranchRecords>,
}

/// Time histories over one period at one speed.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct TimeHistory {
    pub speed_rpm: f64,
    pub direction: Direction,
    pub time_s: Vec<f64>,
    /// Per mesh.
    pub relative_displacement_m: Vec<Vec<f64>>,
    pub mesh_force_n: Vec<Vec<f64>>,
    pub dte_m: Vec<Vec<f64>>,
}

/// A jump of a physical sweep.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct DirectedJump {
    pub direction: Direction,
    pub jump: Jump,
}

/// What the stability analysis used.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct StabilitySummary {
    /// "monodromy" or "hill".
    pub method: String,
    /// Elastic modes in the stability model, and their frequencies (Hz).
    pub modes_kept: usize,
    pub kept_frequencies_hz: Vec<f64>,
    /// Modes below the cutoff left out for their small participation.
    pub modes_left_out: usize,
    /// Static-correction vectors.
    pub attachments: usize,
}

impl StabilitySummary {
    pub(crate) fn of(sm: &StabilityModel, method: FloquetMethod) -> Self {
        let r = sm.reduced();
        StabilitySummary {
            method: match method {
                FloquetMethod::Monodromy => "monodromy".into(),
                FloquetMethod::Hill(k) => format!("hill ({k} harmonics)"),
            },
            modes_kept: r.kept.len(),
            kept_frequencies_hz: r
                .kept
                .iter()
                .map(|m| m.frequency_rad_s / (2.0 * std::f64::consts::PI))
                .collect(),
            modes_left_out: r.dropped.len(),
            attachments: r.attachments,
        }
    }
}

/// Everything a sweep produces.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct SweepResult {
    pub title: String,
    pub mesh_names: Vec<String>,
    pub bearing_names: Vec<String>,
    /// The response probes, whose values are [`PointValues::probes`].
    pub probes: Vec<crate::model::ProbeModel>,
    /// Harmonics of the fundamental balanced (period-1 solutions).
    pub harmonics: usize,
    /// Fundamental as a multiple of the driver speed.
    pub fundamental_per_driver_rev: f64,
    pub branches: Vec<Branch>,
    pub time_histories: Vec<TimeHistory>,
    /// Traced solution curves (empty for a stepped sweep).
    pub curves: Vec<Curve>,
    /// Located bifurcations on the curves.
    pub bifurcations: Vec<Bifurcation>,
    /// Jumps of the up and down sweeps.
    pub jumps: Vec<DirectedJump>,
    /// The stability model (None when stability is off).
    pub stability_model: Option<StabilitySummary>,
}

impl SweepResult {
    /// Index of the mesh called `name` (the case's `meshes[].name`) in every per-mesh vector
    /// of the result ([`PointValues::meshes`], [`TimeDomainSummary::dslr_max`],
    /// [`SpeedResult::mesh_frequency_hz`], [`Branch::max_dslr`], ...).
    pub fn mesh_index(&self, name: &str) -> Option<usize> {
        self.mesh_names.iter().position(|m| m == name)
    }

    /// Index of the bearing called `name` (the case's `bearings[].name`) in
    /// [`PointValues::bearings`].
    pub fn bearing_index(&self, name: &str) -> Option<usize> {
        self.bearing_names.iter().position(|b| b == name)
    }

    /// The branch swept in `direction` (None: not swept).
    pub fn branch(&self, direction: Direction) -> Option<&Branch> {
        self.branches.iter().find(|b| b.direction == direction)
    }

    /// The largest DSLR of mesh number `mesh` over every branch ([`Branch::max_dslr`]: the
    /// motion that happens, traced peaks included); None when no point has a value, or
    /// there is no mesh `mesh`.
    pub fn max_dslr_of_mesh(&self, mesh: usize) -> Option<PeakDslr> {
        if mesh >= self.mesh_names.len() {
            return None;
        }
        self.branches
            .iter()
            .filter_map(|b| {
                b.max_dslr(mesh).map(|(speed_rpm, dslr)| PeakDslr {
                    dslr,
                    speed_rpm,
                    direction: b.direction,
                    mesh,
                })
            })
            .fold(None, |best: Option<PeakDslr>, x| match best {
                Some(b) if b.dslr >= x.dslr => Some(b),
                _ => Some(x),
            })
    }

    /// [`SweepResult::max_dslr_of_mesh`] of the mesh called `name` (None: no such mesh, or
    /// no value).
    pub fn max_dslr_of(&self, name: &str) -> Option<PeakDslr> {
        self.max_dslr_of_mesh(self.mesh_index(name)?)
    }

    /// The largest DSLR of the sweep over every mesh and branch.
    pub fn max_dslr(&self) -> Option<PeakDslr> {
        (0..self.mesh_names.len())
            .filter_map(|m| self.max_dslr_of_mesh(m))
            .fold(None, |best: Option<PeakDslr>, x| match best {
                Some(b) if b.dslr >= x.dslr => Some(b),
                _ => Some(x),
            })
    }

    /// Per mesh, in the order of [`SweepResult::mesh_names`]: its name and largest DSLR.
    pub fn max_dslr_per_mesh(&self) -> Vec<(&str, Option<PeakDslr>)> {
        self.mesh_names
            .iter()
            .enumerate()
            .map(|(m, name)| (name.as_str(), self.max_dslr_of_mesh(m)))
            .collect()
    }

    /// (speed rpm, max DSLR) of the mesh called `mesh` along the branch swept in
    /// `direction` ([`Branch::dslr_max_series`]); None: no such mesh or branch.
    pub fn dslr_series(&self, direction: Direction, mesh: &str) -> Option<Vec<(f64, f64)>> {
        Some(
            self.branch(direction)?
                .dslr_max_series(self.mesh_index(mesh)?),
        )
    }

    /// (speed rpm, peak-to-peak dynamic transmission error in m) of the mesh called `mesh`
    /// along the branch swept in `direction` (stable points only).
    pub fn dte_series(&self, direction: Direction, mesh: &str) -> Option<Vec<(f64, f64)>> {
        let m = self.mesh_index(mesh)?;
        Some(
            self.branch(direction)?
                .series(|v| v.meshes.get(m).map(|p| p.dte_peak_to_peak_m)),
        )
    }

    /// (speed rpm, largest dynamic bearing force in N) of the bearing called `bearing` along
    /// the branch swept in `direction` (stable points only).
    pub fn bearing_force_series(
        &self,
        direction: Direction,
        bearing: &str,
    ) -> Option<Vec<(f64, f64)>> {
        let b = self.bearing_index(bearing)?;
        Some(
            self.branch(direction)?
                .series(|v| v.bearings.get(b).map(|p| p.dynamic_force_n)),
        )
    }
}

/// The largest dynamic-to-static load ratio of a sweep and where it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeakDslr {
    /// max F / W (-).
    pub dslr: f64,
    /// Driver speed at which it occurs (rpm).
    pub speed_rpm: f64,
    /// The branch it is on.
    pub direction: Direction,
    /// Index of the mesh in [`SweepResult::mesh_names`].
    pub mesh: usize,
}

/// Sweep settings (from the case's analysis table, or built by hand).
#[derive(Debug, Clone)]
pub struct SweepOptions {
    pub speeds_rpm: Vec<f64>,
    pub directions: Vec<Direction>,
    pub solver: PointSolver,
    pub time_history_speeds_rpm: Vec<f64>,
    /// AFT samples (0: automatic).
    pub time_samples: usize,
    /// Samples per period in the reported time histories and maxima.
    pub output_samples: usize,
    /// Continuation and stability settings (`[analysis.continuation]`).
    pub continuation: Continuation,
}

impl Default for SweepOptions {
    /// The settings a case file's `[analysis]` table gives when it sets nothing but the
    /// speeds (`Analysis::default()`: up and down sweeps by arclength continuation with
    /// stability, Newton to the case file's tolerance and iteration limit, no time
    /// histories, automatic sample counts), and no speeds yet.
    fn default() -> Self {
        SweepOptions::settings(&Analysis::default())
    }
}

impl SweepOptions {
    /// Settings from a case's analysis table.
    pub fn from_analysis(a: &Analysis) -> Self {
        SweepOptions {
            speeds_rpm: a.speeds_rpm(),
            ..SweepOptions::settings(a)
        }
    }

    /// Everything of [`SweepOptions::from_analysis`] but the speeds (none).
    fn settings(a: &Analysis) -> Self {
        let directions = match a.sweep {
            SweepDirection::Forward => vec![Direction::Up],
            SweepDirection::Backward => vec![Direction::Down],
            SweepDirection::Both => vec![Direction::Up, Direction::Down],
            SweepDirection::Independent => vec![Direction::Independent],
        };
        let solver = match a.method {
            Method::Newton => PointSolver::Newton(NewtonOptions {
                max_iterations: a.max_iterations,
                relative_tolerance: a.tolerance,
                ..NewtonOptions::default()
            }),
            Method::DescribingFunction => PointSolver::DescribingFunction(DescribingOptions {
                relaxation: Relaxation::Adaptive {
                    min: a.relaxation[0].min(a.relaxation[1]),
                    max: a.relaxation[0].max(a.relaxation[1]),
                },
                rms_tolerance: a.tolerance,
                max_iterations: a.max_iterations,
                ..DescribingOptions::default()
            }),
        };
        SweepOptions {
            speeds_rpm: Vec::new(),
            directions,
            solver,
            time_history_speeds_rpm: a.time_history_speeds_rpm.clone(),
            time_samples: a.time_samples,
            output_samples: 0,
            continuation: a.continuation.clone(),
        }
    }
}

/// Errors of a sweep: bad data or failed numerics in a layer below, each with its source
/// (non-convergence at a speed is not one: it is [`PointOutcome::NotConverged`]).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The model or its condensation at a speed failed (also a continuation's problem
    /// builder, [`ContinuationError::Problem`]).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The harmonic-balance layer rejected a problem or a solution (also a continuation's
    /// [`ContinuationError::Hb`]).
    #[error("harmonic balance: {0}")]
    Hb(#[from] hb::HbError),
    /// The stepped branch driver failed (problem builder, solver input, speed order).
    #[error("harmonic balance: {0}")]
    Branch(#[from] hb::BranchError<ModelError>),
    /// The Floquet stability model could not be built.
    #[error(transparent)]
    Stability(#[from] StabilityError),
    /// A time integration (landing, confirmation) or its initial state failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A converged solution gave non-finite mesh or bearing values.
    #[error("harmonic balance: non-finite result at {speed_rpm} rpm")]
    NonFinite {
        /// Driver speed of the point (rpm).
        speed_rpm: f64,
    },
    /// The point sink of a streamed sweep refused a point (writing a file failed).
    #[error(transparent)]
    Sink(Box<dyn std::error::Error + Send + Sync>),
    /// A curve of a period that no harmonic-balance family of the sweep balances.
    #[error(
        "harmonic balance: curve {curve} has period {period}, which the sweep does not balance"
    )]
    UnknownPeriod {
        /// The curve's id.
        curve: usize,
        /// Its period (fundamental periods).
        period: usize,
    },
}

impl From<ContinuationError<ModelError>> for SweepError {
    /// A continuation fails where its problem builder (the model) or the harmonic balance
    /// does: the error of that layer.
    fn from(e: ContinuationError<ModelError>) -> Self {
        match e {
            ContinuationError::Problem { source, .. } => SweepError::Model(source),
            ContinuationError::Hb(h) => SweepError::Hb(h),
        }
    }
}

/// The dof whose responses a sweep recovers: bearing nodes' ux, uy (pairs in bearing order),
/// then every probe's directions (probe order), then, with a helical mesh, the bearing nodes'
/// uz, rx, ry (triples in bearing order).
pub fn observed_dofs(model: &Model) -> Vec<usize> {
    let axial = if model.has_helical_mesh() {
        model.bearings.as_slice()
    } else {
        &[]
    };
    model
        .bearings
        .iter()
        .flat_map(|b| [b.dof_x, b.dof_y])
        .chain(
            model
                .probes
                .iter()
                .flat_map(|p| p.dofs.iter().map(|&(_, i)| i)),
        )
        .chain(axial.iter().flat_map(|b| [b.dof_z, b.dof_rx, b.dof_ry]))
        .collect()
}

/// Run a sweep of `model` with `opts`: the up and down (or independent) branches over
/// `opts.speeds_rpm`, each point with its values, status and stability.
///
/// # Examples
///
/// ```
/// use gearsim::{case, sweep, Model, SweepOptions};
/// let loaded = case::load(std::path::Path::new("cases/kubo.toml")).unwrap();
/// let model = Model::from_case(&loaded).unwrap();
/// let opts = SweepOptions {
///     speeds_rpm: vec![6000.0, 11600.0, 14000.0],
///     ..SweepOptions::from_analysis(&loaded.case().analysis)
/// };
/// let result = sweep::run(&model, &opts).unwrap();
/// let peak = result.max_dslr_of("test_pair").unwrap();
/// assert!(peak.dslr > 2.0 && peak.dslr < 2.3, "{peak:?}");
/// ```
pub fn run(model: &Model, opts: &SweepOptions) -> Result<SweepResult, SweepError> {
    run_with_progress(model, opts, &|| {})
}

/// [`run`], calling `progress` as work completes (from several threads; a progress bar
/// counts speed points with it). Called from a thread outside rayon's pool, every parallel
/// step hands its work to the pool and waits; [`crate::parallel::in_pool`] around the call
/// runs the sweep on a worker instead, as the command line does.
pub fn run_with_progress(
    model: &Model,
    opts: &SweepOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<SweepResult, SweepError> {
    check_speeds(opts)?;
    // No gear mesh, no non-linear element: the harmonic balance is linear (a plain rotor).
    if model.meshes.is_empty() {
        return Ok(linear::run(model, opts, progress, None)?.result);
    }
    if is_traced(model, opts) {
        Ok(traced::run(model, opts, &opts.continuation, progress, None)?.result)
    } else {
        Ok(stepped(model, opts, progress, None)?.result)
    }
}

/// [`run_with_progress`], handing every point to `sink` as it is made and keeping only its
/// [`PointRecord`] (and the few points whose time histories are asked for), so that a long
/// stepped sweep holds a bounded amount of its results (docs/sweep.md, "Memory of long
/// sweeps"). A traced sweep holds its curves (the walks need them whole) and hands the grid
/// points over a chunk at a time, as a plain rotor's sweep does.
pub fn run_streamed(
    model: &Model,
    opts: &SweepOptions,
    progress: &(dyn Fn() + Sync),
    sink: &dyn PointSink,
) -> Result<StreamedSweep, SweepError> {
    check_speeds(opts)?;
    if model.meshes.is_empty() {
        linear::run(model, opts, progress, Some(sink))
    } else if is_traced(model, opts) {
        traced::run(model, opts, &opts.continuation, progress, Some(sink))
    } else {
        stepped(model, opts, progress, Some(sink))
    }
}

/// The branches a sweep of `model` with `opts` gives, in the order of its result: the case's
/// directions for a geared model, one `independent` branch for a plain rotor (its response is
/// unique). Each has one point per speed of `opts.speeds_rpm`.
pub fn branch_directions(model: &Model, opts: &SweepOptions) -> Vec<Direction> {
    if model.meshes.is_empty() {
        vec![Direction::Independent]
    } else {
        opts.directions.clone()
    }
}

/// The speeds must be given, > 0 and strictly ascending.
fn check_speeds(opts: &SweepOptions) -> Result<(), SweepError> {
    if opts.speeds_rpm.is_empty() {
        return Err(ModelError::input("speeds_rpm", "no speed to sweep").into());
    }
    let ascending = opts.speeds_rpm.windows(2).all(|w| w[1] > w[0]);
    if !ascending || !(opts.speeds_rpm[0] > 0.0) {
        return Err(
            ModelError::input("speeds_rpm", "speeds must be > 0 and strictly ascending").into(),
        );
    }
    Ok(())
}

/// A geared sweep is traced unless the case asks for a stepped one or the model is linear
/// with a time-varying stiffness: it has one periodic solution per speed and, inside a
/// parametric instability region, unbounded motion: no folds to trace, no period-doubled
/// branch to switch to (it is degenerate), nothing for a time integration to land on. The
/// stepped sweep gives the solution with its verdict.
fn is_traced(model: &Model, opts: &SweepOptions) -> bool {
    let linear_parametric = model.meshes.iter().all(|m| m.half_backlash_m == 0.0)
        && model.meshes.iter().any(|m| m.has_varying_stiffness());
    opts.continuation.enabled && opts.speeds_rpm.len() >= 2 && !linear_parametric
}

/// Where the finished points of a branch go, in the order they are made: kept whole (the
/// in-memory result), or handed to a sink and kept as records, whole only at the speeds whose
/// time histories are asked for.
struct BranchOut<'s> {
    direction: Direction,
    /// Whether the points come in descending speed (a stepped run-down).
    descending: bool,
    sink: Option<&'s dyn PointSink>,
    /// Points of the branch.
    count: usize,
    /// Indices (ascending speed) of the points kept whole for the time histories.
    wanted: &'s [usize],
    points: Vec<SpeedResult>,
    records: Vec<PointRecord>,
    held: Vec<(usize, SpeedResult)>,
}

impl<'s> BranchOut<'s> {
    fn new(
        direction: Direction,
        sink: Option<&'s dyn PointSink>,
        count: usize,
        wanted: &'s [usize],
    ) -> Self {
        BranchOut {
            direction,
            descending: direction == Direction::Down,
            sink,
            count,
            wanted,
            // Sized once: a doubling vector would hold up to twice what a long sweep needs.
            points: Vec::with_capacity(if sink.is_some() { 0 } else { count }),
            records: Vec::with_capacity(if sink.is_some() { count } else { 0 }),
            held: Vec::new(),
        }
    }

    /// The branch with its points made in ascending speed, whatever its direction.
    fn ascending(mut self) -> Self {
        self.descending = false;
        self
    }

    fn push(&mut self, r: SpeedResult) -> Result<(), SweepError> {
        let Some(sink) = self.sink else {
            self.points.push(r);
            return Ok(());
        };
        sink.point(self.direction, &r)?;
        let made = self.records.len();
        let index = if self.descending {
            self.count - 1 - made
        } else {
            made
        };
        self.records.push(r.record());
        if self.wanted.contains(&index) {
            self.held.push((index, r));
        }
        Ok(())
    }

    /// The branch (its points in ascending speed order; none when streamed), its records
    /// (streamed only) and the points held for the time histories.
    fn finish(mut self) -> (Branch, BranchRecords, Vec<(usize, SpeedResult)>) {
        if self.descending {
            self.points.reverse();
            self.records.reverse();
        }
        let branch = Branch {
            direction: self.direction,
            points: self.points,
            peak_dslr: Vec::new(),
        };
        let records = BranchRecords {
            direction: self.direction,
            peak_dslr: Vec::new(),
            points: self.records,
        };
        (branch, records, self.held)
    }
}

/// Floquet verdict of a solution of `tracer`'s family `fi` (None when stability is off).
fn point_stability(
    tracer: &curves::Tracer<'_, '_>,
    fi: usize,
    speed_rpm: f64,
    coeffs: &[f64],
) -> Option<PointStability> {
    tracer
        .floquet(fi, speed_rpm, coeffs)
        .map(|f| PointStability {
            stable: f.stable,
            max_multiplier_modulus: f.max_modulus,
        })
}

/// The points of an independent branch into `out`, in ascending speed order, solved in
/// parallel a chunk of speeds at a time (so that a streamed sweep holds one chunk).
fn independent_points(
    model: &Model,
    family: &curves::Family<'_>,
    opts: &SweepOptions,
    tracer: &curves::Tracer<'_, '_>,
    progress: &(dyn Fn() + Sync),
    out: &mut BranchOut<'_>,
) -> Result<(), SweepError> {
    for speeds in opts.speeds_rpm.chunks(GRID_CHUNK) {
        let points: Vec<SpeedResult> = speeds
            .par_iter()
            .map(|&speed| -> Result<SpeedResult, SweepError> {
                let point = family.cond.at(speed)?;
                let mut ws = hb::Workspace::new(&point.problem);
                let sol = opts.solver.solve(&point.problem, None, &mut ws)?;
                let iterations = sol.status.iterations();
                let r = SpeedResult::solved(
                    model,
                    &point,
                    PointStart::Linear,
                    sol,
                    iterations,
                    opts.output_samples,
                    |x| (point_stability(tracer, 0, speed, x), 1, None),
                )?;
                progress();
                Ok(r)
            })
            .collect::<Result<_, _>>()?;
        for r in points {
            out.push(r)?;
        }
    }
    Ok(())
}

/// Indices of the grid speeds nearest to the asked time-history speeds (ascending speed
/// order, the repeats of consecutive asks removed).
fn time_history_indices(opts: &SweepOptions) -> Vec<usize> {
    let mut wanted: Vec<usize> = opts
        .time_history_speeds_rpm
        .iter()
        .filter_map(|&want| {
            opts.speeds_rpm
                .iter()
                .enumerate()
                .min_by(|a, c| (a.1 - want).abs().total_cmp(&(c.1 - want).abs()))
                .map(|(i, _)| i)
        })
        .collect();
    wanted.dedup();
    wanted
}

/// [`time_histories`] of `branches` branches whose point at grid index `i` of branch `b` is
/// `point(b, i)` (with the branch's direction).
fn histories_at<'p>(
    model: &Model,
    families: &[curves::Family<'_>],
    opts: &SweepOptions,
    branches: usize,
    point: impl Fn(usize, usize) -> Option<(Direction, &'p SpeedResult)>,
) -> Result<Vec<TimeHistory>, SweepError> {
    let mut out = Vec::new();
    for i in time_history_indices(opts) {
        for b in 0..branches {
            let Some((direction, p)) = point(b, i) else {
                continue;
            };
            let Some(period) = p.period() else {
                continue;
            };
            let Some(family) = families.iter().find(|f| f.period == period) else {
                continue;
            };
            let point = family.cond.at(p.speed_rpm)?;
            out.push(point_time_history(
                model,
                &point,
                &p.coefficients,
                direction,
                opts.output_samples,
            )?);
        }
    }
    Ok(out)
}

/// A made branch ([`BranchOut::finish`]): the branch (its points unless streamed), its records
/// (streamed only) and the points held for the time histories.
type MadeBranch = (Branch, BranchRecords, Vec<(usize, SpeedResult)>);

/// The time histories of made branches: from their points, or streamed (`streamed`) from the
/// points held for them.
fn made_histories(
    model: &Model,
    families: &[curves::Family<'_>],
    opts: &SweepOptions,
    streamed: bool,
    made: &[MadeBranch],
) -> Result<Vec<TimeHistory>, SweepError> {
    histories_at(model, families, opts, made.len(), |b, i| {
        let (branch, _, held) = &made[b];
        let p = if streamed {
            &held.iter().find(|(k, _)| *k == i)?.1
        } else {
            &branch.points[i]
        };
        Some((branch.direction, p))
    })
}

/// The stepped sweep (natural-parameter continuation on the grid), with the verdicts.
/// With a `sink`, every point goes to it as it is made and the result keeps the records
/// (`branches` empty); without, the result holds every point (no records).
fn stepped(
    model: &Model,
    opts: &SweepOptions,
    progress: &(dyn Fn() + Sync),
    sink: Option<&dyn PointSink>,
) -> Result<StreamedSweep, SweepError> {
    let family = curves::Family::new(model, observed_dofs(model), opts.time_samples, 1)?;
    let top = opts.speeds_rpm[opts.speeds_rpm.len() - 1];
    let stability = traced::stability_model(model, &family, &opts.continuation, top)?;
    let settings = curves::TraceSettings {
        continuation: hb::continuation::ContinuationOptions::default(),
        scales: hb::continuation::Scales {
            coefficient: 1.0,
            parameter: 1.0,
        },
        bounds: (opts.speeds_rpm[0], top),
        max_period: 1,
        floquet: stability.as_ref().map(|s| s.1),
        windows: Vec::new(),
        max_speed_step_rpm: f64::INFINITY,
        newton: NewtonOptions::default(),
    };
    let families = [family];
    let tracer = curves::Tracer {
        families: &families,
        stability: stability.as_ref().map(|s| &s.0),
        settings: &settings,
    };
    let cond = &families[0].cond;
    if let Some(sink) = sink {
        sink.begin(cond.harmonics(), PointOrder::Descending)?;
    }
    let wanted = if sink.is_some() {
        time_history_indices(opts)
    } else {
        Vec::new()
    };
    let branch_opts = BranchOptions::default();
    // Each direction condenses its speed points as its walk reaches them and drops them once
    // their values are made, so that a long sweep never holds every speed's receptances at
    // once (10^5 speeds: gigabytes). Up to SHARED_SPEEDS speeds, the walks of two directions
    // share one condensation of every speed, made beforehand in parallel.
    let walking = opts
        .directions
        .iter()
        .filter(|&&d| d != Direction::Independent)
        .count();
    let shared: Vec<SpeedPoint> = if walking > 1 && opts.speeds_rpm.len() <= SHARED_SPEEDS {
        opts.speeds_rpm
            .par_iter()
            .map(|&s| cond.at(s))
            .collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    let walk_point = |s: f64| -> Result<WalkPoint<'_>, ModelError> {
        let held = opts
            .speeds_rpm
            .binary_search_by(|x| x.total_cmp(&s))
            .ok()
            .and_then(|i| shared.get(i));
        match held {
            Some(p) => Ok(WalkPoint::Shared(p)),
            None => cond.at(s).map(WalkPoint::Own),
        }
    };
    let solve_branch = |d: Direction| -> Result<MadeBranch, SweepError> {
        let mut out = BranchOut::new(d, sink, opts.speeds_rpm.len(), &wanted);
        if d == Direction::Independent {
            independent_points(model, &families[0], opts, &tracer, &|| {}, &mut out)?;
            return Ok(out.finish());
        }
        let mut speeds = opts.speeds_rpm.clone();
        if d == Direction::Down {
            speeds.reverse();
        }
        // The directions run side by side: the first one's points measure the progress (one
        // tick per speed, as the caller's count expects).
        let ticks = opts.directions.first() == Some(&d);
        // The branch is followed in order; each point's values and Floquet verdict are
        // independent of the others, so they are made in parallel (issue 11: two directions
        // alone leave a thread idle when one branch is the longer job), a chunk of solved
        // points at a time, so that only a chunk's speed points are held at once.
        let make = |(bp, item): (BranchPoint, WalkPoint<'_>)| {
            let point = item.point();
            let speed = point.speed_rpm;
            SpeedResult::solved(
                model,
                point,
                PointStart::Branch(bp.start),
                bp.solution,
                bp.total_iterations,
                opts.output_samples,
                |x| (point_stability(&tracer, 0, speed, x), 1, None),
            )
        };
        let mut chunk: Vec<(BranchPoint, WalkPoint<'_>)> = Vec::with_capacity(VALUE_CHUNK);
        let mut failure: Option<SweepError> = None;
        let mut flush = |chunk: &mut Vec<(BranchPoint, WalkPoint<'_>)>| {
            let made: Vec<Result<SpeedResult, SweepError>> =
                std::mem::take(chunk).into_par_iter().map(make).collect();
            for r in made {
                if let Err(e) = r.and_then(|r| out.push(r)) {
                    failure.get_or_insert(e);
                }
            }
        };
        follow_branch_with(
            &speeds,
            walk_point,
            &opts.solver,
            &branch_opts,
            |bp, point: WalkPoint<'_>| {
                if ticks {
                    progress();
                }
                chunk.push((bp, point));
                if chunk.len() == VALUE_CHUNK {
                    flush(&mut chunk);
                }
            },
        )?;
        flush(&mut chunk);
        if let Some(e) = failure {
            return Err(e);
        }
        Ok(out.finish())
    };
    let made: Vec<MadeBranch> = opts
        .directions
        .par_iter()
        .map(|&d| solve_branch(d))
        .collect::<Result<_, _>>()?;
    let histories = made_histories(model, &families, opts, sink.is_some(), &made)?;
    let (branches, records): (Vec<Branch>, Vec<BranchRecords>) =
        made.into_iter().map(|(b, r, _)| (b, r)).unzip();
    // Streamed, the records stand for the branches.
    let branches = if sink.is_some() { Vec::new() } else { branches };
    let result = SweepResult {
        title: model.title.clone(),
        mesh_names: model.meshes.iter().map(|m| m.name.clone()).collect(),
        bearing_names: model.bearings.iter().map(|b| b.name.clone()).collect(),
        probes: model.probes.clone(),
        harmonics: cond.harmonics(),
        fundamental_per_driver_rev: cond.fundamental().value(),
        branches,
        time_histories: histories,
        curves: Vec::new(),
        bifurcations: Vec::new(),
        jumps: Vec::new(),
        stability_model: stability
            .as_ref()
            .map(|(sm, m)| StabilitySummary::of(sm, *m)),
    };
    Ok(StreamedSweep {
        branches: if sink.is_some() { records } else { Vec::new() },
        result,
    })
}

/// Most speeds whose condensation the two walks of a stepped sweep share (held for the whole
/// sweep: about 5 kB each on Kubo); longer sweeps condense per walk.
const SHARED_SPEEDS: usize = 4096;

/// A speed point a stepped walk stands on: condensed once for both directions, or for this
/// walk alone.
enum WalkPoint<'a> {
    Shared(&'a SpeedPoint),
    Own(SpeedPoint),
}

impl WalkPoint<'_> {
    fn point(&self) -> &SpeedPoint {
        match self {
            WalkPoint::Shared(p) => p,
            WalkPoint::Own(p) => p,
        }
    }
}

impl std::borrow::Borrow<hb::HarmonicProblem> for WalkPoint<'_> {
    fn borrow(&self) -> &hb::HarmonicProblem {
        &self.point().problem
    }
}

/// Solved points of a stepped branch whose values are made together (in parallel), and so the
/// most speed points a branch holds at once.
const VALUE_CHUNK: usize = 256;

/// Speeds solved together (in parallel) and then handed on, where every speed is solved on
/// its own (an independent branch, a plain rotor, a traced sweep's grid): the most points
/// such a sweep holds at once.
const GRID_CHUNK: usize = 4 * VALUE_CHUNK;

/// Samples per period for outputs: enough to resolve the highest harmonic well.
fn output_sample_count(harmonics: usize, asked: usize) -> usize {
    if asked > 0 {
        asked.max(2 * harmonics + 1)
    } else {
        (16 * (harmonics + 1)).next_power_of_two().max(64)
    }
}

/// Complex harmonics of the DTE of mesh j: DTE = w.x = p - e (e: the kinematic excitation of p).
fn dte_harmonics(point: &SpeedPoint, coeffs: &[f64], j: usize) -> Vec<Complex64> {
    let h = point.problem.harmonics;
    let nc = fourier::coefficient_count(h);
    let mut p = vec![Complex64::new(0.0, 0.0); h + 1];
    fourier::to_complex(&coeffs[j * nc..(j + 1) * nc], &mut p);
    p.iter()
        .zip(&point.excitation)
        .map(|(p, e)| p - e[j])
        .collect()
}

/// Real time samples of complex harmonics X_0..X_K.
fn synthesize(harmonics: &[Complex64], ws: &mut FourierWorkspace, out: &mut [f64]) {
    let mut c = vec![0.0; 2 * harmonics.len() - 1];
    fourier::from_complex(harmonics, &mut c);
    ws.synthesize(&c, out);
}

/// DSLR, DTE and bearing forces at a converged point.
fn point_values(
    model: &Model,
    point: &SpeedPoint,
    coeffs: &[f64],
    asked_samples: usize,
) -> Result<PointValues, SweepError> {
    let h = point.problem.harmonics;
    let samples = output_sample_count(h, asked_samples);
    let mut meshes = Vec::new();
    let g = point.problem.correction_harmonics(coeffs)?;
    // The thread's kept workspace (the same plans, the same numbers): a fresh one per point
    // was zeroed for nothing. The recovery data hold harmonics 0..=h, as the problem does.
    debug_assert_eq!(point.recovery.len(), h + 1);
    let (bearings, probes) = FourierWorkspace::with_cached(h, samples, |ws| {
        point_mesh_values(model, point, coeffs, &g, samples, ws, &mut meshes)?;
        Ok::<_, SweepError>(structure_values_in(
            model,
            &point.recovery,
            &g,
            point.problem.fundamental_rad_s,
            samples,
            ws,
        ))
    })?;
    checked_values(
        PointValues {
            meshes,
            bearings,
            probes,
        },
        point.speed_rpm,
    )
}

/// The DSLR and DTE values of every mesh of a converged point, into `meshes`
/// ([`point_values`]).
fn point_mesh_values(
    model: &Model,
    point: &SpeedPoint,
    coeffs: &[f64],
    g: &[Vec<Complex64>],
    samples: usize,
    ws: &mut FourierWorkspace,
    meshes: &mut Vec<MeshPoint>,
) -> Result<(), SweepError> {
    let mut dte_t = vec![0.0; samples];
    let nc = fourier::coefficient_count(point.problem.harmonics);
    for (j, mesh) in model.meshes.iter().enumerate() {
        let history = time_history(&point.problem, coeffs, j, samples)?;
        let summary = summarize_mesh(&history, &mesh.law(), mesh.static_load_n)?;
        let dte = dte_harmonics(point, coeffs, j);
        synthesize(&dte, ws, &mut dte_t);
        // This mesh's own frequency: with several meshes their orders of the fundamental differ.
        let order = point.mesh_orders[j] as usize;
        meshes.push(MeshPoint {
            dslr_max: summary.dslr_max,
            dslr_min: summary.dslr_min,
            elastic_dslr_max: summary.elastic_dslr_max,
            elastic_dslr_min: summary.elastic_dslr_min,
            max_force_n: summary.max_force_n,
            min_force_n: summary.min_force_n,
            // Exact: mean(k f_b(p) + c p') = k P_0 + G_0 (sampled F would carry the aliasing
            // of its kinks).
            mean_force_n: mesh.stiffness_n_per_m * coeffs[j * nc] + g[j][0].re,
            regime: summary.regime,
            dte_peak_to_peak_m: hb::peak_to_peak(&dte_t),
            dte_rms_m: hb::rms_about_mean(&dte_t),
            dte_harmonics_m: (1..=model.mesh_harmonics)
                .map(|m| dte.get(m * order).map(|v| v.norm()).unwrap_or(0.0))
                .collect(),
        });
    }
    Ok(())
}

/// The bearing forces and displacements and the probe responses of a point, from the
/// recovery data of the observed dof per harmonic 0..=K (`recovery`, see [`observed_dofs`]),
/// the correction harmonics `g` of the meshes (none for a plain rotor), the fundamental `w0`
/// (rad/s) and `samples` time samples per period.
fn structure_values(
    model: &Model,
    recovery: &[crate::condense::HarmonicRecovery],
    g: &[Vec<Complex64>],
    w0: f64,
    samples: usize,
) -> (Vec<BearingPoint>, Vec<ProbePoint>) {
    let h = recovery.len() - 1;
    FourierWorkspace::with_cached(h, samples, |ws| {
        structure_values_in(model, recovery, g, w0, samples, ws)
    })
}

/// [`structure_values`] with the Fourier workspace `ws` for (recovery.len() - 1, `samples`).
fn structure_values_in(
    model: &Model,
    recovery: &[crate::condense::HarmonicRecovery],
    g: &[Vec<Complex64>],
    w0: f64,
    samples: usize,
    ws: &mut FourierWorkspace,
) -> (Vec<BearingPoint>, Vec<ProbePoint>) {
    let h = recovery.len() - 1;
    // Every condensed coordinate's correction acts: the meshes', then the bearing clearances'.
    let m = g.len();
    // The coordinate of ux of each bearing in clearance (uy follows it).
    let mut clearance_coordinate = model.meshes.len();
    // Observed dof response x_k = x_lin - X~_W G_k, at bearing ux, uy (pairs in bearing order).
    let response = |o: usize, k: usize| -> Complex64 {
        let rec = &recovery[k];
        let mut x = rec.x_lin[o];
        for (b, gj) in g.iter().enumerate().take(m) {
            x -= rec.x_w[o * m + b] * gj[k];
        }
        x
    };
    let mut bearings = Vec::new();
    let (mut fx_t, mut fy_t, mut ux_t, mut uy_t) = (
        vec![0.0; samples],
        vec![0.0; samples],
        vec![0.0; samples],
        vec![0.0; samples],
    );
    for (bi, b) in model.bearings.iter().enumerate() {
        let (ox, oy) = (2 * bi, 2 * bi + 1);
        let mut fx = vec![Complex64::new(0.0, 0.0); h + 1];
        let mut fy = fx.clone();
        let mut ux = fx.clone();
        let mut uy = fx.clone();
        for k in 0..=h {
            let (x, y) = (response(ox, k), response(oy, k));
            let iw = Complex64::new(0.0, k as f64 * w0);
            let kk = &b.stiffness_n_per_m;
            let cc = &b.damping_n_s_per_m;
            // Force transmitted to the bearing: (K + i w C) u.
            fx[k] = (kk[0][0] + iw * cc[0][0]) * x + (kk[0][1] + iw * cc[0][1]) * y;
            fy[k] = (kk[1][0] + iw * cc[1][0]) * x + (kk[1][1] + iw * cc[1][1]) * y;
            ux[k] = x;
            uy[k] = y;
        }
        if b.clearance.is_some() {
            // In clearance: (K + i w C) u + G, G the clearance's correction k (r-c)+ e - k u.
            let c = clearance_coordinate;
            for k in 0..=h {
                fx[k] += g[c][k];
                fy[k] += g[c + 1][k];
            }
            clearance_coordinate += 2;
        }
        synthesize(&fx, ws, &mut fx_t);
        synthesize(&fy, ws, &mut fy_t);
        synthesize(&ux, ws, &mut ux_t);
        synthesize(&uy, ws, &mut uy_t);
        let (f0x, f0y) = (fx[0].re, fy[0].re);
        let (u0x, u0y) = (ux[0].re, uy[0].re);
        // The largest squared magnitude, one square root at the end: `hypot` per sample was a
        // visible share of the sweep (issue 11); forces (N) and displacements (m) are far
        // from where their squares over- or underflow.
        let squared = |x: f64, y: f64| x * x + y * y;
        let mut dynamic: f64 = 0.0;
        let mut total: f64 = 0.0;
        let mut disp: f64 = 0.0;
        for t in 0..samples {
            dynamic = dynamic.max(squared(fx_t[t] - f0x, fy_t[t] - f0y));
            total = total.max(squared(fx_t[t], fy_t[t]));
            disp = disp.max(squared(ux_t[t] - u0x, uy_t[t] - u0y));
        }
        let (dynamic, total, disp) = (dynamic.sqrt(), total.sqrt(), disp.sqrt());
        let clearance = b.clearance.map(|law| {
            let mut touching = 0usize;
            let (mut radius, mut force): (f64, f64) = (0.0, 0.0);
            for t in 0..samples {
                let (x, y) = (ux_t[t], uy_t[t]);
                touching += usize::from(law.in_contact(x, y));
                radius = radius.max(x.hypot(y));
                let [f_x, f_y] = law.force_n(x, y);
                force = force.max(f_x.hypot(f_y));
            }
            ClearancePoint {
                contact_fraction: touching as f64 / samples as f64,
                max_eccentricity_m: radius,
                max_radial_force_n: force,
            }
        });
        bearings.push(BearingPoint {
            static_force_n: f0x.hypot(f0y),
            dynamic_force_n: dynamic,
            max_force_n: total,
            fx_amplitude_n: hb::peak_to_peak(&fx_t) / 2.0,
            fy_amplitude_n: hb::peak_to_peak(&fy_t) / 2.0,
            dynamic_displacement_m: disp,
            axial: None,
            clearance,
        });
    }
    // The probes' dof follow the bearing pairs among the observed dof.
    let mut o = 2 * model.bearings.len();
    let mut probes = Vec::with_capacity(model.probes.len());
    let mut u_t = vec![0.0; samples];
    for probe in &model.probes {
        let mut pp = ProbePoint {
            peak_to_peak: Vec::with_capacity(probe.dofs.len()),
            harmonic_amplitudes: Vec::with_capacity(probe.dofs.len()),
            harmonics: Vec::with_capacity(probe.dofs.len()),
        };
        for _ in &probe.dofs {
            let u: Vec<Complex64> = (0..=h).map(|k| response(o, k)).collect();
            synthesize(&u, ws, &mut u_t);
            pp.peak_to_peak.push(hb::peak_to_peak(&u_t));
            pp.harmonic_amplitudes
                .push(u[1..].iter().map(|x| x.norm()).collect());
            pp.harmonics.push(u.iter().map(|x| (x.re, x.im)).collect());
            o += 1;
        }
        probes.push(pp);
    }
    // The bearings' uz, rx, ry follow the probes' dof (helical meshes only).
    if model.has_helical_mesh() {
        let (mut fz_t, mut mx_t, mut my_t) =
            (vec![0.0; samples], vec![0.0; samples], vec![0.0; samples]);
        for (b, point) in model.bearings.iter().zip(bearings.iter_mut()) {
            let series = |o: usize, k_b: f64| -> Vec<Complex64> {
                (0..=h).map(|k| k_b * response(o, k)).collect()
            };
            let fz = series(o, b.axial_n_per_m);
            let mx = series(o + 1, b.tilt_n_m_per_rad);
            let my = series(o + 2, b.tilt_n_m_per_rad);
            o += 3;
            synthesize(&fz, ws, &mut fz_t);
            synthesize(&mx, ws, &mut mx_t);
            synthesize(&my, ws, &mut my_t);
            let (m0x, m0y) = (mx[0].re, my[0].re);
            let dynamic = (0..samples)
                .map(|t| (mx_t[t] - m0x).hypot(my_t[t] - m0y))
                .fold(0.0f64, f64::max);
            point.axial = Some(BearingAxialPoint {
                static_axial_force_n: fz[0].re,
                axial_force_amplitude_n: hb::peak_to_peak(&fz_t) / 2.0,
                static_moment_x_n_m: m0x,
                static_moment_y_n_m: m0y,
                dynamic_moment_n_m: dynamic,
            });
        }
    }
    (bearings, probes)
}

/// `values`, or an error naming the speed if any is not finite.
fn checked_values(values: PointValues, speed_rpm: f64) -> Result<PointValues, SweepError> {
    let finite = values.meshes.iter().all(|m| {
        [m.dslr_max, m.dslr_min, m.dte_peak_to_peak_m, m.dte_rms_m]
            .iter()
            .all(|v| v.is_finite())
    }) && values.bearings.iter().all(|b| {
        b.dynamic_force_n.is_finite()
            && b.max_force_n.is_finite()
            && b.clearance.map_or(true, |c| {
                c.max_eccentricity_m.is_finite() && c.max_radial_force_n.is_finite()
            })
            && b.axial.map_or(true, |a| {
                [
                    a.static_axial_force_n,
                    a.axial_force_amplitude_n,
                    a.static_moment_x_n_m,
                    a.static_moment_y_n_m,
                    a.dynamic_moment_n_m,
                ]
                .iter()
                .all(|v| v.is_finite())
            })
    }) && values
        .probes
        .iter()
        .all(|p| p.peak_to_peak.iter().all(|v| v.is_finite()));
    if !finite {
        return Err(SweepError::NonFinite { speed_rpm });
    }
    Ok(values)
}

/// Time histories of p, F and DTE over one period at a converged point.
fn point_time_history(
    model: &Model,
    point: &SpeedPoint,
    coeffs: &[f64],
    direction: Direction,
    asked_samples: usize,
) -> Result<TimeHistory, SweepError> {
    let h = point.problem.harmonics;
    let samples = output_sample_count(h, asked_samples);
    let mut ws = FourierWorkspace::new(h, samples);
    let mut th = TimeHistory {
        speed_rpm: point.speed_rpm,
        direction,
        time_s: Vec::new(),
        relative_displacement_m: Vec::new(),
        mesh_force_n: Vec::new(),
        dte_m: Vec::new(),
    };
    for j in 0..model.meshes.len() {
        let hist = time_history(&point.problem, coeffs, j, samples)?;
        let dte = dte_harmonics(point, coeffs, j);
        let mut dte_t = vec![0.0; samples];
        synthesize(&dte, &mut ws, &mut dte_t);
        th.time_s = hist.time_s.clone();
        th.relative_displacement_m
            .push(hist.relative_displacement_m);
        th.mesh_force_n.push(hist.mesh_force_n);
        th.dte_m.push(dte_t);
    }
    Ok(th)
}
