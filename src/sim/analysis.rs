//! Time-domain analyses on the time-domain model of [`super::model`] (the same assembled model
//! and mesh interface as the harmonic-balance sweep): steady state at one speed with automatic
//! transient removal, Poincaré section, spectrum and periodicity classification; stepped
//! sweeps over speed carrying the state from one speed to the next (up and down), whose
//! Poincaré samples are also the bifurcation diagram.
//!
//! Steady state at one speed (T = 2 pi / w_0, w_0 the fundamental of [`GearedSystem`]: the
//! mesh frequency, or the common frequency of mesh and shaft orders):
//!
//! ```text
//!   integrate period by period, t_k = k T (every excitation is at phase 0 at t_k, so a state
//!   at t_k is a valid start of the next speed of a stepped sweep);
//!   per period k and mesh j: A_k = max F_j over the period's uniform samples,
//!                            P_k = F_j(t_k)                     (Poincaré sample)
//!   per period k and bearing b in radial clearance c_b: U_k = (ux_b(t_k), uy_b(t_k))
//!   settled at k when, for some n in 1..=N_sub and every i in k-2n+1..=k,
//!       max(|A_i - A_{i-n}|, |P_i - P_{i-n}|) <= settle_tolerance |W_j|  and
//!       max |U_i - U_{i-n}| (per component) <= settle_tolerance L_b,
//!       L_b = max(c_b, |ux_b|, |uy_b|)            (the journal's length, [`classify`])
//!   (or after max_transient_periods: "not settled"), then keep K periods.
//!   classification over the K kept Poincaré samples (F_j(t_k), p_j(t_k); U_b(t_k)):
//!       smallest n <= min(N_sub, K/2) such that within every class k mod n the range of F is
//!       <= tol |W_j|, that of p <= tol |W_j| / k_j and those of ux_b and uy_b <= tol L_b
//!       ->  Period1 (n = 1) or PeriodN(n),
//!       none  ->  NotPeriodic (within the window: quasi-periodic, chaotic, or unsettled).
//! ```
//!
//! The journals are judged because their period can differ from the mesh's: a whirl across
//! the line of action that changes sign every period leaves the mesh force period-1
//! ([`classify`]); their tolerance is relative to the clearance, the length of their law
//! (or to the journal's displacement where a load presses it farther out than c).
//!
//! The settle test on both the per-period maximum and the Poincaré sample accepts a period-n
//! response as settled (a chaotic one never is); 2n consecutive repeats are asked for so that a
//! slow monotone decay is not mistaken for a repeat at the first small difference, and the
//! period-to-period differences must not grow at every one of the last four periods (above a
//! noise floor of 5 % of the tolerance; nor the lag-n ones over the window): a slowly
//! unstable orbit, e.g. the period-1 solution inside a parametric resonance, which a start
//! from rest sits close to, is not taken for a steady state.
//! `settle_tolerance` (1e-5 W by default) is a hundred times below the classification tolerance
//! (1e-3 W, as [`super::model::PERIOD_ONE_TOLERANCE`]), so what is left of the transient when
//! it is declared settled cannot decide the classification.
//!
//! Spectrum: the one-sided amplitude spectrum of F_j over the kept window (K T long, sampled
//! uniformly, no window function: K whole periods make every harmonic and every subharmonic
//! 1/n with n dividing K fall on a bin, so there is no leakage for those), |X_0| / N at 0 Hz
//! and 2 |X_m| / N above, resolution f_0 / K.
//!
//! dslr_max / dslr_min are max / min of F_j / W_j over the kept window from every step end,
//! event (contact change, located) and uniform sample, as `gearsim sweep` reports them.

use num_complex::Complex64;
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

use super::exact::{ContactPropagator, Phase};
use super::model::{GearedSystem, Hysteresis, SimError, TimeModelOptions};
use super::ode::{Dopri5, OdeSystem, Sample, SampleKind, Stats, Tolerances};
use crate::error::ModelError;
use crate::model::Model;
use crate::sweep::Direction;

/// Periodicity of a steady state, judged on its Poincaré samples at the fundamental period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Periodicity {
    /// Repeats every fundamental period.
    Period1,
    /// Repeats every n > 1 periods (a subharmonic response of order 1/n).
    PeriodN(usize),
    /// No repeat of at most `max_subharmonic` periods within the kept window.
    NotPeriodic,
}

impl Periodicity {
    /// Name used in files: `period_1`, `period_<n>`, `not_periodic`.
    pub fn name(self) -> String {
        match self {
            Periodicity::Period1 => "period_1".to_string(),
            Periodicity::PeriodN(n) => format!("period_{n}"),
            Periodicity::NotPeriodic => "not_periodic".to_string(),
        }
    }

    /// The period in fundamental periods (0 when not periodic).
    pub fn order(self) -> usize {
        match self {
            Periodicity::Period1 => 1,
            Periodicity::PeriodN(n) => n,
            Periodicity::NotPeriodic => 0,
        }
    }
}

/// Where the integration of a speed starts (the first speed of a stepped sweep; the others
/// start from the previous speed's final state).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Start {
    /// The harmonic-balance solution at that speed (Newton from the linear solution), when it
    /// converges, else rest. The default: a start from rest excites every mode, and the
    /// low-frequency shaft modes of a real model, whose damping is small once the loss factor
    /// is made viscous at the mesh frequency (zeta = eta w / (2 w_mesh)), ring for thousands of
    /// periods; a start on the HB orbit leaves only the difference between the two models.
    #[default]
    HarmonicBalance,
    /// The static contact equilibrium at rest ([`GearedSystem::static_state`]).
    Rest,
}

/// Settings of the time-domain analyses.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Relative tolerance of the integrator; absolute tolerances and the largest step follow
    /// from it ([`GearedSystem::suggested_tolerances`]). Default 1e-7.
    pub relative_tolerance: f64,
    /// Periods kept after the transient (K). Default 24 (a multiple of 2, 3, 4, 6 and 8, so
    /// those subharmonics fall on spectrum bins).
    pub periods_keep: usize,
    /// Periods always discarded before the settle test may stop the transient. Default 10.
    pub min_transient_periods: usize,
    /// Largest transient (periods) before the kept window starts anyway. Default 400.
    pub max_transient_periods: usize,
    /// Settle test tolerance, relative to |W|. Default 1e-5.
    pub settle_tolerance: f64,
    /// Classification tolerance, relative to |W| (and |W| / k for p). Default 1e-3.
    pub period_tolerance: f64,
    /// Largest period n looked for (period-n). Default 8.
    pub max_subharmonic: usize,
    /// Uniform samples per fundamental period in time histories, maxima and spectrum.
    /// Default 128.
    pub samples_per_period: usize,
    /// Treatment of the loss-factor matrix H. Default: the equivalent viscous damping at the
    /// mesh frequency (the shipped cases have a loss factor); see [`Hysteresis`].
    pub hysteresis: Hysteresis,
    /// Initial state of a run. Default [`Start::HarmonicBalance`].
    pub start: Start,
    /// Integrate this reduced model instead of the full one (default None: the full model).
    pub reduced: Option<std::sync::Arc<crate::reduced::ReducedModel>>,
    /// Integrate this modal truncation with residual flexibility instead of the full model
    /// (default None: the full model; see [`crate::sim::truncation`]).
    pub truncation: Option<std::sync::Arc<crate::sim::truncation::Truncation>>,
    /// How a modal truncation is advanced while every mesh is in contact (ignored without
    /// `truncation`). Default [`ContactPropagation::Integrated`].
    pub contact_propagation: ContactPropagation,
}

/// How the time domain advances a modal truncation (src/sim/exact.rs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ContactPropagation {
    /// The Dormand-Prince integrator throughout (the reference).
    #[default]
    Integrated,
    /// The closed-form solution while every mesh is in contact, the integrator inside the
    /// backlash only (falls back to the integrator for a time-varying mesh stiffness).
    Exact,
}

impl ContactPropagation {
    /// The setting named `name` as `simulate --contact` spells it (`closed-form`,
    /// `integrated`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "closed-form" => Some(Self::Exact),
            "integrated" => Some(Self::Integrated),
            _ => None,
        }
    }

    /// The participation factor of the truncation's mode selection with this propagation:
    /// the one `given`, else for the closed form 0 (every mode a mesh or force reaches: the
    /// closed form costs the same per kept mode whatever its frequency, and keeps the DSLR
    /// within 1e-5 of the full model, docs/simulate.md), else the case's `case_default`.
    /// One rule for the CLI and the Python package.
    pub fn participation(self, given: Option<f64>, case_default: Option<f64>) -> Option<f64> {
        given.or(match self {
            Self::Exact => Some(0.0),
            Self::Integrated => case_default,
        })
    }
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            relative_tolerance: 1e-7,
            periods_keep: 24,
            min_transient_periods: 10,
            max_transient_periods: 400,
            settle_tolerance: 1e-5,
            period_tolerance: 1e-3,
            max_subharmonic: 8,
            samples_per_period: 128,
            hysteresis: Hysteresis::EquivalentViscousAtMeshFrequency,
            start: Start::HarmonicBalance,
            reduced: None,
            truncation: None,
            contact_propagation: ContactPropagation::default(),
        }
    }
}

impl SimOptions {
    fn validate(&self) -> Result<(), ModelError> {
        let bad = |field: &str, msg: String| Err(ModelError::input(field, msg));
        if !(self.relative_tolerance > 0.0 && self.relative_tolerance < 1e-2) {
            return bad(
                "relative_tolerance",
                format!("must lie in (0, 1e-2), got {}", self.relative_tolerance),
            );
        }
        if self.periods_keep < 2 {
            return bad(
                "periods_keep",
                format!(
                    "at least 2 kept periods are needed, got {}",
                    self.periods_keep
                ),
            );
        }
        if self.max_transient_periods < self.min_transient_periods {
            return bad(
                "max_transient_periods",
                "must be >= min_transient_periods".to_string(),
            );
        }
        if self.max_subharmonic < 1 {
            return bad("max_subharmonic", "must be >= 1".to_string());
        }
        if self.samples_per_period < 8 {
            return bad(
                "samples_per_period",
                format!(
                    "at least 8 samples per period, got {}",
                    self.samples_per_period
                ),
            );
        }
        for (f, v) in [
            ("settle_tolerance", self.settle_tolerance),
            ("period_tolerance", self.period_tolerance),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(f, format!("must be finite and > 0, got {v}"));
            }
        }
        Ok(())
    }

    fn model_options(&self) -> TimeModelOptions {
        TimeModelOptions {
            hysteresis: self.hysteresis,
            reduced: self.reduced.clone(),
            truncation: self.truncation.clone(),
        }
    }
}

/// Per-mesh summary of a steady state over the kept window.
#[derive(Debug, Clone, Serialize)]
pub struct MeshSummary {
    /// max F / W and min F / W.
    pub dslr_max: f64,
    pub dslr_min: f64,
    /// max and min of the elastic force k_h f_b(p) over W, from the uniform samples of p.
    pub elastic_dslr_max: f64,
    pub elastic_dslr_min: f64,
    pub max_force_n: f64,
    pub min_force_n: f64,
    /// Mean of the uniformly sampled F (N): W for a settled response.
    pub mean_force_n: f64,
    /// Dynamic transmission error w.x: peak-to-peak and rms about its mean (m).
    pub dte_peak_to_peak_m: f64,
    pub dte_rms_m: f64,
    /// Poincaré samples F(t_k) of the kept periods (N).
    pub poincare_force_n: Vec<f64>,
}

/// What the time integration found at one speed.
#[derive(Debug, Clone, Serialize)]
pub struct PointSummary {
    pub periodicity: Periodicity,
    /// Where the integration started: "harmonic_balance", "rest", "previous_speed" or
    /// "given".
    pub started_from: String,
    /// Whether the settle test stopped the transient (false: `max_transient_periods` reached).
    pub settled: bool,
    /// Periods discarded as the transient.
    pub transient_periods: usize,
    /// Periods of the kept window (after the transient).
    pub periods_kept: usize,
    pub meshes: Vec<MeshSummary>,
}

/// One mesh's time histories over the kept window (uniform samples).
#[derive(Debug, Clone, Serialize)]
pub struct MeshHistory {
    /// Relative displacement p (m) and its rate (m/s).
    pub relative_displacement_m: Vec<f64>,
    pub relative_velocity_m_per_s: Vec<f64>,
    pub mesh_force_n: Vec<f64>,
    pub dte_m: Vec<f64>,
    /// Poincaré section: p(t_k), dp/dt(t_k) of the kept periods.
    pub poincare_displacement_m: Vec<f64>,
    pub poincare_velocity_m_per_s: Vec<f64>,
    /// One-sided amplitude spectrum of F (see module docs).
    pub spectrum_frequency_hz: Vec<f64>,
    pub spectrum_amplitude_n: Vec<f64>,
}

/// Steady state at one speed ([`steady_response`]).
#[derive(Debug, Clone, Serialize)]
pub struct SteadyResponse {
    pub speed_rpm: f64,
    /// Fundamental period (s).
    pub period_s: f64,
    /// Per mesh (case order), its mesh frequency at this speed (Hz).
    pub mesh_frequency_hz: Vec<f64>,
    pub static_load_n: Vec<f64>,
    pub summary: PointSummary,
    /// Times of the uniform samples (s), absolute (the kept window starts at
    /// `transient_periods` T).
    pub time_s: Vec<f64>,
    pub meshes: Vec<MeshHistory>,
    /// Per probe direction (model probes in order, each probe's directions in order): its
    /// column name and displacement at the uniform samples. Full model only: empty for a
    /// reduced model or a modal truncation.
    pub probes: Vec<ProbeHistory>,
    /// Per bearing in radial clearance ([`Model::clearance_bearings`] order), its journal's
    /// [ux, uy] displacement (m) at the uniform samples: the coordinates of the bearing's
    /// element in the harmonic balance. Empty where the closed-form contact propagation of a
    /// truncated model ran (it does not hold the state at every sample).
    #[serde(skip)]
    pub journal_displacement_m: Vec<[Vec<f64>; 2]>,
    /// State [x, v] at the end (phase 0 of every excitation).
    #[serde(skip)]
    pub final_state: Vec<f64>,
    #[serde(skip)]
    pub stats: Stats,
}

/// The time history of one probe direction.
#[derive(Debug, Clone, Serialize)]
pub struct ProbeHistory {
    /// Column name with its unit: `<probe>_<ux|..|rz>_displacement_<m|rad>`.
    pub column: String,
    /// Displacement at the uniform samples (m; rad for a rotation).
    pub displacement: Vec<f64>,
}

/// One speed of a stepped sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SimPoint {
    pub speed_rpm: f64,
    /// Per mesh (case order), its mesh frequency at this speed (Hz).
    pub mesh_frequency_hz: Vec<f64>,
    /// None when the integration failed at this speed (see `failure`).
    pub summary: Option<PointSummary>,
    pub failure: Option<String>,
    /// Integrator steps (accepted) and rhs evaluations spent at this speed.
    pub accepted_steps: usize,
    pub rhs_evaluations: usize,
    /// Periods integrated (transient + kept).
    pub periods: usize,
}

/// A stepped sweep in one direction; points in ascending speed order whatever the direction.
#[derive(Debug, Clone, Serialize)]
pub struct SimBranch {
    pub direction: Direction,
    pub points: Vec<SimPoint>,
}

/// Result of [`stepped_sweep`]: the branches and what is needed to plot them.
#[derive(Debug, Clone, Serialize)]
pub struct SimSweep {
    pub title: String,
    pub mesh_names: Vec<String>,
    pub static_load_n: Vec<f64>,
    pub branches: Vec<SimBranch>,
}

/// What one period of integration records.
struct PeriodRecord {
    /// Per mesh: max / min of F over all samples (N).
    max_f: Vec<f64>,
    min_f: Vec<f64>,
    /// Per mesh: max of F over the uniform samples (N).
    max_uniform: Vec<f64>,
    /// Per mesh: (F, p, dp/dt) at the period start.
    poincare: Vec<(f64, f64, f64)>,
}

/// Uniform samples, when recorded.
#[derive(Default)]
struct Recording {
    time_s: Vec<f64>,
    p: Vec<Vec<f64>>,
    dp: Vec<Vec<f64>>,
    f: Vec<Vec<f64>>,
    dte: Vec<Vec<f64>>,
    /// Global dof of the probe directions recorded, and their samples.
    probe_dofs: Vec<usize>,
    probe: Vec<Vec<f64>>,
    /// Per bearing in radial clearance, its journal's [ux, uy] samples (m).
    journal: Vec<[Vec<f64>; 2]>,
}

fn add_stats(a: &mut Stats, b: &Stats) {
    a.add(b);
}

/// The integrator state carried from period to period.
struct Runner<'a> {
    sys: &'a GearedSystem,
    tol: Tolerances,
    /// The state at the start of the next period; stale while `phase` holds it.
    y: Vec<f64>,
    h_next: Option<f64>,
    spp: usize,
    stats: Stats,
    f_buf: Vec<f64>,
    /// The closed-form contact propagation of a truncated model, when used.
    exact: Option<ContactPropagator>,
    phase: Option<Phase>,
}

/// Notes one sample of a period: extremes of F from every sample, per-period maximum, Poincaré
/// values and recording from the uniform outputs (`dte` evaluated only when recorded).
#[allow(clippy::too_many_arguments)]
fn note_sample(
    r: &mut PeriodRecord,
    rec: Option<&mut Recording>,
    first_output: &mut bool,
    t: f64,
    output: bool,
    (p, dp, f): (&[f64], &[f64], &[f64]),
    dte: impl FnOnce() -> Vec<f64>,
) {
    for ((hi, lo), &fj) in r.max_f.iter_mut().zip(&mut r.min_f).zip(f) {
        *hi = hi.max(fj);
        *lo = lo.min(fj);
    }
    if !output {
        return;
    }
    for (hi, &fj) in r.max_uniform.iter_mut().zip(f) {
        *hi = hi.max(fj);
    }
    if *first_output {
        *first_output = false;
        for j in 0..f.len() {
            r.poincare[j] = (f[j], p[j], dp[j]);
        }
    }
    if let Some(rec) = rec {
        rec.time_s.push(t);
        let dte = dte();
        for j in 0..f.len() {
            rec.p[j].push(p[j]);
            rec.dp[j].push(dp[j]);
            rec.f[j].push(f[j]);
            rec.dte[j].push(dte[j]);
        }
    }
}

impl<'a> Runner<'a> {
    /// A runner of `sys` from state `y` (at t = 0), with the closed-form contact
    /// propagation when `opts` asks for it and the model allows it.
    fn new(
        sys: &'a GearedSystem,
        model: &Model,
        opts: &SimOptions,
        y: Vec<f64>,
        h_next: Option<f64>,
    ) -> Result<Self, SimError> {
        let exact = if opts.contact_propagation == ContactPropagation::Exact {
            ContactPropagator::new(sys)?
        } else {
            None
        };
        Ok(Runner {
            sys,
            tol: sys.tolerances(model, opts.relative_tolerance),
            y,
            h_next,
            spp: opts.samples_per_period,
            stats: Stats::default(),
            f_buf: vec![0.0; sys.mesh_count()],
            exact,
            phase: None,
        })
    }

    /// Brings `y` up to date (the closed-form phase holds the state between periods).
    fn sync(&mut self) {
        if let (Some(e), Some(ph)) = (&self.exact, &self.phase) {
            self.y = e.state_of(ph);
        }
    }

    /// Integrate period k (from k T to (k+1) T); `rec` collects the uniform samples if given.
    fn period(
        &mut self,
        k: usize,
        mut rec: Option<&mut Recording>,
    ) -> Result<PeriodRecord, SimError> {
        let sys = self.sys;
        let m = sys.mesh_count();
        let period = sys.period_s();
        let t0 = k as f64 * period;
        let t1 = (k + 1) as f64 * period;
        let spp = self.spp;
        let mut r = PeriodRecord {
            max_f: vec![f64::NEG_INFINITY; m],
            min_f: vec![f64::INFINITY; m],
            max_uniform: vec![f64::NEG_INFINITY; m],
            poincare: vec![(0.0, 0.0, 0.0); m],
        };
        let mut first_output = true;
        let ode_error = |source| SimError::Ode {
            speed_rpm: sys.speed_rpm(),
            source,
        };
        if let Some(exact) = &self.exact {
            let phase = match self.phase.take() {
                Some(ph) => ph,
                None => exact.phase_of(sys, t0, &self.y),
            };
            let phase = exact
                .period(
                    sys,
                    &self.tol,
                    phase,
                    (t0, t1),
                    spp,
                    &mut self.h_next,
                    &mut self.stats,
                    &mut |t, kind, p, dp, f| {
                        note_sample(
                            &mut r,
                            rec.as_deref_mut(),
                            &mut first_output,
                            t,
                            kind == SampleKind::Output,
                            (p, dp, f),
                            || (0..m).map(|j| p[j] - sys.excitation(j, t).0).collect(),
                        )
                    },
                )
                .map_err(ode_error)?;
            self.phase = Some(phase);
            return Ok(r);
        }
        let outputs: Vec<f64> = (0..spp)
            .map(|i| t0 + i as f64 * period / spp as f64)
            .collect();
        let mut tol = self.tol.clone();
        tol.initial_step_s = self.h_next;
        let mut solver = Dopri5::new(sys.dimension(), tol);
        let y0 = std::mem::take(&mut self.y);
        let f_buf = &mut self.f_buf;
        let stats = solver
            .integrate(sys, t0, &y0, t1, &outputs, &mut |s: Sample<'_>| {
                sys.mesh_force_into(s.y, s.t, f_buf);
                let output = matches!(s.kind, SampleKind::Output);
                let (p, dp) = if output {
                    (sys.mesh_displacement(s.y, s.t), sys.mesh_velocity(s.y, s.t))
                } else {
                    (Vec::new(), Vec::new())
                };
                if output {
                    if let Some(rec) = rec.as_deref_mut() {
                        for (d, &i) in rec.probe_dofs.iter().enumerate() {
                            if let Some(x) = sys.displacement(s.y, i) {
                                rec.probe[d].push(x);
                            }
                        }
                        if !rec.journal.is_empty() {
                            for (j, u) in rec
                                .journal
                                .iter_mut()
                                .zip(sys.clearance_displacements_m(s.y))
                            {
                                j[0].push(u[0]);
                                j[1].push(u[1]);
                            }
                        }
                    }
                }
                note_sample(
                    &mut r,
                    rec.as_deref_mut(),
                    &mut first_output,
                    s.t,
                    output,
                    (&p, &dp, f_buf),
                    || sys.dte(s.y, s.t),
                );
            })
            .map_err(ode_error)?;
        add_stats(&mut self.stats, &stats);
        let h = solver.suggested_step_s();
        self.h_next = if h.is_finite() && h > 0.0 {
            Some(h)
        } else {
            None
        };
        self.y = solver.state().to_vec();
        Ok(r)
    }
}

/// The length a journal's period-to-period changes are judged against (m): its radial
/// clearance `c`, or the largest |ux|, |uy| of its `samples` where the journal stands farther
/// out (pressed into its race by a load that deflects the race by more than c: a clearance
/// much smaller than that deflection would otherwise put the tolerance at the level of the
/// small changes of a journal held on its race).
fn journal_scale_m(c: f64, samples: [&[f64]; 2]) -> f64 {
    samples
        .iter()
        .flat_map(|u| u.iter())
        .fold(c, |a, &v| a.max(v.abs()))
}

/// Poincaré samples of the journal of a bearing in radial clearance, for [`classify`].
#[derive(Debug, Clone, Copy)]
pub struct JournalSamples<'a> {
    /// The journal's ux(t_k) and uy(t_k) at the kept period starts (m).
    pub displacement_m: [&'a [f64]; 2],
    /// The bearing's radial clearance c (m): the length the journal's tolerance is relative
    /// to (the journal's largest |ux|, |uy| where that is larger).
    pub radial_clearance_m: f64,
}

/// Periodicity of Poincaré samples (F, p per mesh and period) at tolerance `tol` |W| (and
/// `tol` |W| / k on p), and of the journals of the bearings in radial clearance (ux, uy per
/// period) at `tol` c: the smallest n <= min(max_subharmonic, K / 2) for which, within every
/// residue class k mod n, all samples of every series lie within its tolerance of each
/// other (their range, not only neighbours k and k - n: a slow drift or modulation whose
/// period-to-period change is small but whose range is not is no repeat). All series hold
/// the same K samples.
///
/// The journals are judged too because a journal can carry a period-2 motion of its own
/// that the mesh hardly sees: a whirl across the line of action, x alternating in sign every
/// period, leaves the mesh force, which depends on x only through even terms, repeating every
/// period (cases/clearance.toml above 8 200 rpm). Their tolerance is relative to the
/// clearance, the length on which the bearing's law changes (the race is at |u| = c): it is
/// 1e-8 m for a 10 um clearance, of the order of the mesh's `tol` |W| / k (4e-9 m for
/// Kubo's pair), and it does not shrink to the integration noise for a journal that barely
/// moves, as a tolerance relative to the journal's own reach would; where the journal stands
/// farther out than c (a clearance much smaller than the race's deflection under load) it
/// is relative to the journal's largest |ux|, |uy| instead.
pub fn classify(
    force_n: &[Vec<f64>],
    displacement_m: &[Vec<f64>],
    static_load_n: &[f64],
    stiffness_n_per_m: &[f64],
    journals: &[JournalSamples<'_>],
    tol: f64,
    max_subharmonic: usize,
) -> Periodicity {
    // Every series with the largest range within a residue class that is still a repeat.
    let mut series: Vec<(&[f64], f64)> = Vec::with_capacity(2 * force_n.len() + 2 * journals.len());
    for j in 0..force_n.len() {
        let w = static_load_n[j].abs();
        series.push((&force_n[j], tol * w));
        series.push((&displacement_m[j], tol * w / stiffness_n_per_m[j]));
    }
    for journal in journals {
        let t = tol * journal_scale_m(journal.radial_clearance_m, journal.displacement_m);
        series.extend(journal.displacement_m.iter().map(|&u| (u, t)));
    }
    let k = series.first().map_or(0, |(v, _)| v.len());
    let max_n = max_subharmonic.min(k / 2);
    let range = |v: &[f64], n: usize, r: usize| {
        let (lo, hi) = v
            .iter()
            .skip(r)
            .step_by(n)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        hi - lo
    };
    let repeats = |n: usize| (0..n).all(|r| series.iter().all(|&(v, t)| range(v, n, r) <= t));
    match (1..=max_n).find(|&n| repeats(n)) {
        Some(1) => Periodicity::Period1,
        Some(n) => Periodicity::PeriodN(n),
        None => Periodicity::NotPeriodic,
    }
}

/// One-sided amplitude spectrum of `x` sampled every `dt` s (see module docs).
pub fn amplitude_spectrum(x: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    let mut planner = rustfft::FftPlanner::new();
    planner.plan_fft_forward(n).process(&mut buf);
    let df = 1.0 / (n as f64 * dt);
    let half = n / 2;
    let freqs = (0..=half).map(|i| i as f64 * df).collect();
    let amps = (0..=half)
        .map(|i| {
            let a = buf[i].norm() / n as f64;
            if i == 0 || (n % 2 == 0 && i == half) {
                a
            } else {
                2.0 * a
            }
        })
        .collect();
    (freqs, amps)
}

/// Lag differences below this fraction of the settle tolerance are integration noise, whose
/// ups and downs say nothing about growth.
const GROWTH_FLOOR: f64 = 0.05;

/// Periods over which a steadily growing period-to-period difference stops the settle test.
const GROWTH_WINDOW: usize = 4;

/// True if the window's period-to-period differences grow at every period and end above
/// `floor`: a slowly unstable orbit (a parametric resonance started on its unstable periodic
/// solution, a period doubling whose multiplier is just below -1) whose differences are still
/// small, not a transient that has died out.
fn growing(diffs: &[f64], floor: f64) -> bool {
    diffs.len() >= 2
        && diffs.last().is_some_and(|&d| d > floor)
        && diffs.windows(2).all(|w| w[1] > w[0])
}

/// Integrate one speed: transient until settled (or the limit), then the kept window.
/// What [`run_point`] returns: the summary, the kept window's uniform samples (empty unless
/// recorded), the Poincaré p and dp/dt, the final state and the integrator work.
type PointRun = (
    PointSummary,
    Recording,
    Vec<MeshHistoryExtra>,
    Vec<f64>,
    Stats,
);

/// A test the transient is put to after each of its periods ([`steady_response_watched`]).
pub struct TransientWatch<'w> {
    /// Whole periods of the mesh displacements the test is given (at least 1): the longest
    /// period it looks for.
    pub periods: usize,
    /// Given every mesh's p (m) at the uniform samples of the transient's last periods (up to
    /// `periods` of them, whole periods, the last ending at a period boundary: phase 0 of
    /// every excitation), true to stop the integration there.
    pub stop: &'w mut dyn FnMut(&[Vec<f64>]) -> bool,
}

/// How a watched steady response ended.
pub enum Watched {
    /// The watch stopped the transient after this many periods: no kept window, no summary.
    Stopped { transient_periods: usize },
    /// The transient ran its course (settled or at its limit): the whole steady response.
    Steady(Box<SteadyResponse>),
}

fn run_point(
    model: &Model,
    sys: &GearedSystem,
    y0: Vec<f64>,
    opts: &SimOptions,
    record: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<PointRun, SimError> {
    match run_point_watched(model, sys, y0, opts, record, progress, None)? {
        Ok(run) => Ok(run),
        // Without a watch nothing stops the transient early.
        Err(_) => unreachable!("an unwatched transient stopped early"),
    }
}

/// [`run_point`] with the transient put to `watch` after every period: Err(the periods
/// integrated) if it stopped the integration.
fn run_point_watched(
    model: &Model,
    sys: &GearedSystem,
    y0: Vec<f64>,
    opts: &SimOptions,
    record: bool,
    progress: &(dyn Fn(usize, usize) + Sync),
    mut watch: Option<&mut TransientWatch<'_>>,
) -> Result<Result<PointRun, usize>, SimError> {
    let m = sys.mesh_count();
    let loads = sys.static_loads_n().to_vec();
    let stiff: Vec<f64> = model.meshes.iter().map(|x| x.stiffness_n_per_m).collect();
    let mut run = Runner::new(sys, model, opts, y0, None)?;
    // The journals of the bearings in radial clearance (the order of `sys.clearances`) are
    // judged with the meshes, relative to their clearance: a journal's period-n motion may
    // hardly show in the mesh force (see [`classify`]).
    let clearance_m: Vec<f64> = model
        .clearance_bearings()
        .map(|(_, _, law)| law.clearance_m)
        .collect();
    // Every journal's [ux, uy] at the start of the next period (m).
    let journals_now = |run: &mut Runner<'_>| -> Vec<[f64; 2]> {
        if clearance_m.is_empty() {
            return Vec::new();
        }
        run.sync();
        sys.clearance_displacements_m(&run.y)
    };
    // Transient.
    let mut hist_a: Vec<Vec<f64>> = vec![Vec::new(); m];
    let mut hist_p: Vec<Vec<f64>> = vec![Vec::new(); m];
    let mut hist_u: Vec<Vec<[f64; 2]>> = Vec::new();
    // A plain rotor (no mesh) has no mesh force to judge by: the coordinates (first half of
    // the state) at the period ends stand in, relative to the largest of them.
    let mut hist_x: Vec<Vec<f64>> = Vec::new();
    let mut k = 0;
    let mut settled = false;
    // The watch's samples: only the mesh displacements are kept, at most its periods' worth.
    let mut watched = Recording {
        p: vec![Vec::new(); m],
        dp: vec![Vec::new(); m],
        f: vec![Vec::new(); m],
        dte: vec![Vec::new(); m],
        ..Default::default()
    };
    while k < opts.max_transient_periods {
        hist_u.push(journals_now(&mut run));
        let r = run.period(k, watch.is_some().then_some(&mut watched))?;
        if let Some(w) = watch.as_deref_mut() {
            let keep = w.periods.max(1) * opts.samples_per_period;
            let Recording {
                p,
                dp,
                f,
                dte,
                time_s,
                ..
            } = &mut watched;
            for v in p
                .iter_mut()
                .chain(dp.iter_mut())
                .chain(f.iter_mut())
                .chain(dte.iter_mut())
            {
                let excess = v.len().saturating_sub(keep);
                v.drain(..excess);
            }
            time_s.clear();
            if (w.stop)(&watched.p) {
                return Ok(Err(k + 1));
            }
        }
        for j in 0..m {
            hist_a[j].push(r.max_uniform[j]);
            hist_p[j].push(r.poincare[j].0);
        }
        if m == 0 {
            run.sync();
            hist_x.push(coordinates(&run.y).to_vec());
        }
        k += 1;
        // Until it settles the transient may last to its limit.
        progress(k, opts.max_transient_periods + opts.periods_keep);
        if k >= opts.min_transient_periods.max(1) {
            let len = k;
            // Largest lag-n difference over the meshes (relative to |W_j|) at periods `from..len`.
            let x_scale = coordinate_scale(&hist_x);
            let lag = |n: usize, from: usize| -> Vec<f64> {
                (from..len)
                    .map(|i| {
                        if m == 0 {
                            return hist_x[i]
                                .iter()
                                .zip(&hist_x[i - n])
                                .map(|(a, b)| (a - b).abs() / x_scale)
                                .fold(0.0, f64::max);
                        }
                        let mesh = (0..m)
                            .map(|j| {
                                let a = (hist_a[j][i] - hist_a[j][i - n]).abs();
                                let p = (hist_p[j][i] - hist_p[j][i - n]).abs();
                                a.max(p) / loads[j].abs()
                            })
                            .fold(0.0, f64::max);
                        // Relative to their clearance (none without bearings in clearance).
                        hist_u[i]
                            .iter()
                            .zip(&hist_u[i - n])
                            .zip(&clearance_m)
                            .map(|((u, v), &c)| {
                                let scale = journal_scale_m(c, [&u[..], &v[..]]);
                                (u[0] - v[0]).abs().max((u[1] - v[1]).abs()) / scale
                            })
                            .fold(mesh, f64::max)
                    })
                    .collect()
            };
            let floor = GROWTH_FLOOR * opts.settle_tolerance;
            // A period-to-period difference that grows at every one of the last periods is an
            // orbit being left (an alternation growing from a multiplier just outside -1
            // repeats well at lag 2 long before it shows at lag 1's tolerance).
            let leaving = len > GROWTH_WINDOW && growing(&lag(1, len - GROWTH_WINDOW), floor);
            let settled_now = !leaving
                && (1..=opts.max_subharmonic).any(|n| {
                    len >= 3 * n && {
                        let diffs = lag(n, len - 2 * n);
                        diffs.iter().all(|&d| d <= opts.settle_tolerance) && !growing(&diffs, floor)
                    }
                });
            if settled_now {
                settled = true;
                break;
            }
        }
    }
    let transient = k;
    // Kept window.
    // The probes are recorded where the state holds the physical displacements.
    let probe_dofs: Vec<usize> = if record && sys.displacement(&run.y, 0).is_some() {
        model
            .probes
            .iter()
            .flat_map(|p| p.dofs.iter().map(|&(_, i)| i))
            .collect()
    } else {
        Vec::new()
    };
    let mut rec = Recording {
        p: vec![Vec::new(); m],
        dp: vec![Vec::new(); m],
        f: vec![Vec::new(); m],
        dte: vec![Vec::new(); m],
        probe: vec![Vec::new(); probe_dofs.len()],
        probe_dofs,
        // The journals are read where the integrator holds the state at every sample (not
        // inside the closed-form contact propagation's periods).
        journal: if record && run.exact.is_none() {
            vec![[Vec::new(), Vec::new()]; sys.clearances.len()]
        } else {
            Vec::new()
        },
        ..Default::default()
    };
    let mut max_f = vec![f64::NEG_INFINITY; m];
    let mut min_f = vec![f64::INFINITY; m];
    let mut pf = vec![Vec::new(); m];
    let mut pp = vec![Vec::new(); m];
    let mut pv = vec![Vec::new(); m];
    let mut pu: Vec<[Vec<f64>; 2]> = vec![[Vec::new(), Vec::new()]; clearance_m.len()];
    // The DTE and mean force are always needed for the summary, so the uniform samples are
    // always recorded; `record` only decides whether they are returned.
    let mut kept_x: Vec<Vec<f64>> = Vec::new();
    for i in 0..opts.periods_keep {
        for (samples, u) in pu.iter_mut().zip(journals_now(&mut run)) {
            samples[0].push(u[0]);
            samples[1].push(u[1]);
        }
        let r = run.period(transient + i, Some(&mut rec))?;
        progress(transient + i + 1, transient + opts.periods_keep);
        if m == 0 {
            run.sync();
            kept_x.push(coordinates(&run.y).to_vec());
        }
        for j in 0..m {
            max_f[j] = max_f[j].max(r.max_f[j]);
            min_f[j] = min_f[j].min(r.min_f[j]);
            pf[j].push(r.poincare[j].0);
            pp[j].push(r.poincare[j].1);
            pv[j].push(r.poincare[j].2);
        }
    }
    let periodicity = if m == 0 {
        // Every coordinate a sample series of its own, at the tolerance of the largest.
        let scale = coordinate_scale(&kept_x);
        let n_coord = kept_x.first().map_or(0, |x| x.len());
        let series: Vec<Vec<f64>> = (0..n_coord)
            .map(|c| kept_x.iter().map(|x| x[c]).collect())
            .collect();
        classify(
            &series,
            &series,
            &vec![scale; n_coord],
            &vec![1.0; n_coord],
            // The coordinates already hold the journals.
            &[],
            opts.period_tolerance,
            opts.max_subharmonic,
        )
    } else {
        let journals: Vec<JournalSamples<'_>> = pu
            .iter()
            .zip(&clearance_m)
            .map(|([ux, uy], &c)| JournalSamples {
                displacement_m: [ux, uy],
                radial_clearance_m: c,
            })
            .collect();
        classify(
            &pf,
            &pp,
            &loads,
            &stiff,
            &journals,
            opts.period_tolerance,
            opts.max_subharmonic,
        )
    };
    let meshes = (0..m)
        .map(|j| {
            let f = &rec.f[j];
            let mean_force_n = f.iter().sum::<f64>() / f.len() as f64;
            let d = &rec.dte[j];
            let dmean = d.iter().sum::<f64>() / d.len() as f64;
            let (lo, hi) = d
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let rms =
                (d.iter().map(|v| (v - dmean) * (v - dmean)).sum::<f64>() / d.len() as f64).sqrt();
            // Over the uniform samples (with a constant stiffness: those of p's extremes).
            let (e_lo, e_hi) = rec.p[j].iter().zip(&rec.time_s).fold(
                (f64::INFINITY, f64::NEG_INFINITY),
                |(a, b), (&p, &t)| {
                    let e = sys.elastic_force_n(j, p, t);
                    (a.min(e), b.max(e))
                },
            );
            MeshSummary {
                dslr_max: max_f[j] / loads[j],
                dslr_min: min_f[j] / loads[j],
                elastic_dslr_max: e_hi / loads[j],
                elastic_dslr_min: e_lo / loads[j],
                max_force_n: max_f[j],
                min_force_n: min_f[j],
                mean_force_n,
                dte_peak_to_peak_m: hi - lo,
                dte_rms_m: rms,
                poincare_force_n: pf[j].clone(),
            }
        })
        .collect();
    let extra = (0..m)
        .map(|j| MeshHistoryExtra {
            poincare_p: std::mem::take(&mut pp[j]),
            poincare_v: std::mem::take(&mut pv[j]),
        })
        .collect();
    if !record {
        rec = Recording::default();
    }
    run.sync();
    Ok(Ok((
        PointSummary {
            periodicity,
            started_from: String::new(),
            settled,
            transient_periods: transient,
            periods_kept: opts.periods_keep,
            meshes,
        },
        rec,
        extra,
        run.y,
        run.stats,
    )))
}

/// The coordinates of a state [x, v] (its first half).
fn coordinates(y: &[f64]) -> &[f64] {
    &y[..y.len() / 2]
}

/// The largest coordinate magnitude of a history (a floor keeps a state at rest finite).
fn coordinate_scale(history: &[Vec<f64>]) -> f64 {
    history
        .iter()
        .flat_map(|x| x.iter())
        .fold(0.0f64, |a, &b| a.max(b.abs()))
        .max(1e-300)
}

struct MeshHistoryExtra {
    poincare_p: Vec<f64>,
    poincare_v: Vec<f64>,
}

fn check_initial(sys: &GearedSystem, y: &[f64]) -> Result<(), SimError> {
    if y.len() != sys.dimension() {
        return Err(ModelError::input(
            "initial",
            format!(
                "the initial state has {} components, the model needs {} ([x, v])",
                y.len(),
                sys.dimension()
            ),
        )
        .into());
    }
    Ok(())
}

/// Per mesh, its mesh frequency at driver speed `speed_rpm` (Hz).
fn mesh_frequency_hz(model: &Model, speed_rpm: f64) -> Vec<f64> {
    model
        .meshes
        .iter()
        .map(|m| m.mesh_frequency.value() * Model::reference_speed_rad_s(speed_rpm) / (2.0 * PI))
        .collect()
}

/// Steady state at `speed_rpm` from `initial` (state [x, v] at t = 0; default the static
/// contact equilibrium at rest): transient removed automatically, then `periods_keep`
/// periods with time histories, Poincaré section, spectrum and classification.
///
/// # Examples
///
/// ```
/// use gearsim::sim::analysis::{steady_response, SimOptions};
/// use gearsim::{case, Model};
/// let model = Model::from_case(&case::load("cases/light_pair.toml".as_ref()).unwrap()).unwrap();
/// let r = steady_response(&model, 6000.0, &SimOptions::default(), None).unwrap();
/// let mesh = &r.summary.meshes[0];
/// println!("{}: max DSLR {:.3}", r.summary.periodicity.name(), mesh.dslr_max);
/// assert!((mesh.mean_force_n / r.static_load_n[0] - 1.0).abs() < 1e-2);
/// ```
pub fn steady_response(
    model: &Model,
    speed_rpm: f64,
    opts: &SimOptions,
    initial: Option<Vec<f64>>,
) -> Result<SteadyResponse, SimError> {
    steady_response_observed(model, speed_rpm, opts, initial, &|_, _| {})
}

/// [`steady_response`] reporting its progress: `progress(periods_done, periods_total)` after
/// each integrated period of the excitation, where the total is the transient limit plus the
/// kept window until the transient settles, and the true count after.
pub fn steady_response_observed(
    model: &Model,
    speed_rpm: f64,
    opts: &SimOptions,
    initial: Option<Vec<f64>>,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<SteadyResponse, SimError> {
    match steady_response_inner(model, speed_rpm, opts, initial, progress, None)? {
        Watched::Steady(r) => Ok(*r),
        Watched::Stopped { .. } => unreachable!("an unwatched transient stopped early"),
    }
}

/// [`steady_response`] with the transient put to `watch` after every period: the sweep's
/// landings stop integrating once the motion is all but on one of the stable solutions
/// they know (docs/continuation.md, "Landing early").
pub fn steady_response_watched(
    model: &Model,
    speed_rpm: f64,
    opts: &SimOptions,
    initial: Option<Vec<f64>>,
    watch: &mut TransientWatch<'_>,
) -> Result<Watched, SimError> {
    steady_response_inner(model, speed_rpm, opts, initial, &|_, _| {}, Some(watch))
}

fn steady_response_inner(
    model: &Model,
    speed_rpm: f64,
    opts: &SimOptions,
    initial: Option<Vec<f64>>,
    progress: &(dyn Fn(usize, usize) + Sync),
    watch: Option<&mut TransientWatch<'_>>,
) -> Result<Watched, SimError> {
    opts.validate()?;
    let sys = GearedSystem::with_options(model, speed_rpm, &opts.model_options())?;
    let (y0, from) = match initial {
        Some(y) => (y, "given"),
        None => start_state(model, speed_rpm, opts.start)?,
    };
    // A full-model state given to a reduced model is projected onto its coordinates.
    let y0 = sys.state_of(y0);
    check_initial(&sys, &y0)?;
    let (mut summary, rec, extra, final_state, stats) =
        match run_point_watched(model, &sys, y0, opts, true, progress, watch)? {
            Ok(run) => run,
            Err(transient_periods) => return Ok(Watched::Stopped { transient_periods }),
        };
    summary.started_from = from.to_string();
    let period = sys.period_s();
    let dt = period / opts.samples_per_period as f64;
    let meshes = extra
        .into_iter()
        .enumerate()
        .map(|(j, e)| {
            let (fr, amp) = amplitude_spectrum(&rec.f[j], dt);
            MeshHistory {
                relative_displacement_m: rec.p[j].clone(),
                relative_velocity_m_per_s: rec.dp[j].clone(),
                mesh_force_n: rec.f[j].clone(),
                dte_m: rec.dte[j].clone(),
                poincare_displacement_m: e.poincare_p,
                poincare_velocity_m_per_s: e.poincare_v,
                spectrum_frequency_hz: fr,
                spectrum_amplitude_n: amp,
            }
        })
        .collect();
    let columns = model.probes.iter().flat_map(|p| {
        p.dofs.iter().map(move |&(dof, _)| {
            let (direction, unit) = dof.label().split_once('_').unwrap_or((dof.label(), ""));
            format!("{}_{direction}_displacement_{unit}", p.name)
        })
    });
    let probes = columns
        .zip(rec.probe)
        .map(|(column, displacement)| ProbeHistory {
            column,
            displacement,
        })
        .collect();
    Ok(Watched::Steady(Box::new(SteadyResponse {
        probes,
        speed_rpm,
        period_s: period,
        mesh_frequency_hz: mesh_frequency_hz(model, speed_rpm),
        static_load_n: sys.static_loads_n().to_vec(),
        summary,
        time_s: rec.time_s,
        meshes,
        journal_displacement_m: rec.journal,
        final_state,
        stats,
    })))
}

/// The initial state of a run at `speed_rpm` without a previous state (see [`Start`]).
pub fn start_state(
    model: &Model,
    speed_rpm: f64,
    start: Start,
) -> Result<(Vec<f64>, &'static str), SimError> {
    if start == Start::HarmonicBalance {
        let opts = crate::sweep::SweepOptions {
            speeds_rpm: vec![speed_rpm],
            directions: vec![Direction::Independent],
            solver: crate::hb::PointSolver::Newton(crate::hb::NewtonOptions {
                relative_tolerance: 1e-10,
                ..Default::default()
            }),
            time_history_speeds_rpm: Vec::new(),
            time_samples: 0,
            output_samples: 0,
            // Only the solution is needed here: no continuation, no stability analysis.
            continuation: crate::case::Continuation {
                enabled: false,
                stability: crate::case::StabilityMethod::None,
                ..Default::default()
            },
        };
        if let Ok(r) = crate::sweep::run(model, &opts) {
            if let Some(p) = r.branches.first().and_then(|b| b.points.first()) {
                if p.is_periodic() {
                    if let Ok(y) =
                        super::model::initial_state_from_hb(model, speed_rpm, &p.coefficients)
                    {
                        return Ok((y, "harmonic_balance"));
                    }
                }
            }
        }
    }
    Ok((GearedSystem::static_state(model)?, "rest"))
}

/// One branch of a stepped sweep: speeds visited in the order given, the state carried.
fn sweep_branch(
    model: &Model,
    speeds: &[f64],
    opts: &SimOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<SimPoint>, SimError> {
    let mut y: Option<Vec<f64>> = None;
    let mut out = Vec::with_capacity(speeds.len());
    for &s in speeds {
        let sys = GearedSystem::with_options(model, s, &opts.model_options())?;
        let (y0, from) = match y.take() {
            Some(y) => (y, "previous_speed"),
            None => start_state(model, s, opts.start)?,
        };
        let y0 = sys.state_of(y0);
        let point = match run_point(model, &sys, y0, opts, false, &|_, _| {}) {
            Ok((mut summary, _, _, fin, stats)) => {
                summary.started_from = from.to_string();
                y = Some(fin);
                let periods = summary.transient_periods + opts.periods_keep;
                SimPoint {
                    speed_rpm: s,
                    mesh_frequency_hz: mesh_frequency_hz(model, s),
                    summary: Some(summary),
                    failure: None,
                    accepted_steps: stats.accepted_steps,
                    rhs_evaluations: stats.rhs_evaluations,
                    periods,
                }
            }
            Err(SimError::Ode { source, .. }) => {
                // The next speed starts afresh (`opts.start`).
                y = None;
                SimPoint {
                    speed_rpm: s,
                    mesh_frequency_hz: mesh_frequency_hz(model, s),
                    summary: None,
                    failure: Some(source.to_string()),
                    accepted_steps: 0,
                    rhs_evaluations: 0,
                    periods: 0,
                }
            }
            Err(e) => return Err(e),
        };
        out.push(point);
        progress();
    }
    Ok(out)
}

/// Stepped sweep over `speeds_rpm` (sorted ascending, > 0) in each of `directions` (Up: in
/// ascending order, Down: descending; Independent: every speed from rest). Each speed starts
/// from the final state of the previous one (phase 0 of every excitation), so the sweep follows
/// a branch through a jump as the harmonic balance's forward and backward sweeps do. The
/// branches run in parallel (rayon).
pub fn stepped_sweep(
    model: &Model,
    title: &str,
    speeds_rpm: &[f64],
    directions: &[Direction],
    opts: &SimOptions,
) -> Result<SimSweep, SimError> {
    stepped_sweep_with_progress(model, title, speeds_rpm, directions, opts, &|| {})
}

/// [`stepped_sweep`], calling `progress` once per speed point finished (from several
/// threads).
pub fn stepped_sweep_with_progress(
    model: &Model,
    title: &str,
    speeds_rpm: &[f64],
    directions: &[Direction],
    opts: &SimOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<SimSweep, SimError> {
    opts.validate()?;
    if speeds_rpm.is_empty() {
        return Err(ModelError::input("speeds_rpm", "no speed to sweep").into());
    }
    let ascending = speeds_rpm.windows(2).all(|w| w[1] > w[0]);
    if !ascending || speeds_rpm[0].is_nan() || speeds_rpm[0] <= 0.0 {
        return Err(
            ModelError::input("speeds_rpm", "speeds must be > 0 and strictly ascending").into(),
        );
    }
    let branches: Vec<SimBranch> = directions
        .par_iter()
        .map(|&d| -> Result<SimBranch, SimError> {
            let points = match d {
                Direction::Up => sweep_branch(model, speeds_rpm, opts, progress)?,
                Direction::Down => {
                    let rev: Vec<f64> = speeds_rpm.iter().rev().copied().collect();
                    let mut p = sweep_branch(model, &rev, opts, progress)?;
                    p.reverse();
                    p
                }
                Direction::Independent => speeds_rpm
                    .par_iter()
                    .map(|&s| sweep_branch(model, &[s], opts, progress).map(|mut v| v.remove(0)))
                    .collect::<Result<_, _>>()?,
            };
            Ok(SimBranch {
                direction: d,
                points,
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(SimSweep {
        title: title.to_string(),
        mesh_names: model.meshes.iter().map(|m| m.name.clone()).collect(),
        static_load_n: model.meshes.iter().map(|m| m.static_load_n).collect(),
        branches,
    })
}

/// A run-up or run-down ([`speed_ramp`]): per fundamental period, its speed and extremes, and
/// the uniform samples of F against time and speed.
#[derive(Debug, Clone, Serialize)]
pub struct RampResponse {
    pub mesh_names: Vec<String>,
    pub static_load_n: Vec<f64>,
    /// Per period: start time (s), speed (rpm), and per mesh max / min of F / W.
    pub period_start_s: Vec<f64>,
    pub period_speed_rpm: Vec<f64>,
    pub period_dslr_max: Vec<Vec<f64>>,
    pub period_dslr_min: Vec<Vec<f64>>,
    /// Uniform samples: time (s), speed of the step integrated (rpm), per mesh F (N).
    pub time_s: Vec<f64>,
    pub speed_rpm: Vec<f64>,
    pub mesh_force_n: Vec<Vec<f64>>,
    #[serde(skip)]
    pub stats: Stats,
}

/// Run-up (or run-down) with a linear speed ramp from `from_rpm` to `to_rpm` over `duration_s`,
/// started from `opts.start` at `from_rpm`.
///
/// The ramp is a staircase of whole fundamental periods: period k is integrated at the constant
/// speed Omega_k = Omega(t_k) of the ramp at its start, over its own period T_k, so every
/// period starts at phase 0 of every excitation and the excitation phase is the integral of
/// the (piecewise constant) mesh frequency, continuous across the steps. The speed changes by
/// (dOmega/dt) T_k per period, a small fraction of a per cent for any realistic ramp; the
/// speed-dependent matrices (gyroscopic, viscous substitute of H) and the unbalance forces
/// follow the staircase. The inertia torque of the angular acceleration itself is not applied
/// (the speed is imposed, as in a run-up of a test rig on a stiff drive).
pub fn speed_ramp(
    model: &Model,
    from_rpm: f64,
    to_rpm: f64,
    duration_s: f64,
    opts: &SimOptions,
) -> Result<RampResponse, SimError> {
    speed_ramp_observed(model, from_rpm, to_rpm, duration_s, opts, &|_, _| {})
}

/// [`speed_ramp`] reporting its progress: `progress(time_done_s, duration_s)` after each
/// integrated period.
pub fn speed_ramp_observed(
    model: &Model,
    from_rpm: f64,
    to_rpm: f64,
    duration_s: f64,
    opts: &SimOptions,
    progress: &(dyn Fn(f64, f64) + Sync),
) -> Result<RampResponse, SimError> {
    opts.validate()?;
    if !(from_rpm > 0.0 && to_rpm > 0.0 && from_rpm.is_finite() && to_rpm.is_finite()) {
        return Err(ModelError::input("speed", "ramp speeds must be finite and > 0 rpm").into());
    }
    if !(duration_s > 0.0 && duration_s.is_finite()) {
        return Err(
            ModelError::input("duration_s", "the ramp needs a finite duration > 0 s").into(),
        );
    }
    let m = model.meshes.len();
    let (mut y, _) = start_state(model, from_rpm, opts.start)?;
    y = GearedSystem::with_options(model, from_rpm, &opts.model_options())?.state_of(y);
    let mut out = RampResponse {
        mesh_names: model.meshes.iter().map(|x| x.name.clone()).collect(),
        static_load_n: model.meshes.iter().map(|x| x.static_load_n).collect(),
        period_start_s: Vec::new(),
        period_speed_rpm: Vec::new(),
        period_dslr_max: vec![Vec::new(); m],
        period_dslr_min: vec![Vec::new(); m],
        time_s: Vec::new(),
        speed_rpm: Vec::new(),
        mesh_force_n: vec![Vec::new(); m],
        stats: Stats::default(),
    };
    let mut t = 0.0;
    let mut h_next = None;
    while t < duration_s {
        let speed = from_rpm + (to_rpm - from_rpm) * t / duration_s;
        let sys = GearedSystem::with_options(model, speed, &opts.model_options())?;
        let mut run = Runner::new(&sys, model, opts, y, h_next)?;
        let mut rec = Recording {
            p: vec![Vec::new(); m],
            dp: vec![Vec::new(); m],
            f: vec![Vec::new(); m],
            dte: vec![Vec::new(); m],
            ..Default::default()
        };
        let r = run.period(0, Some(&mut rec))?;
        add_stats(&mut out.stats, &run.stats);
        h_next = run.h_next;
        run.sync();
        y = run.y;
        out.period_start_s.push(t);
        out.period_speed_rpm.push(speed);
        for j in 0..m {
            out.period_dslr_max[j].push(r.max_f[j] / out.static_load_n[j]);
            out.period_dslr_min[j].push(r.min_f[j] / out.static_load_n[j]);
            out.mesh_force_n[j].extend_from_slice(&rec.f[j]);
        }
        let period = sys.period_s();
        for &tl in &rec.time_s {
            out.time_s.push(t + tl);
            out.speed_rpm.push(speed);
        }
        t += period;
        progress(t.min(duration_s), duration_s);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The watch sees, after every transient period, the mesh p at the uniform samples of up
    /// to its last `periods` whole periods, the same samples an unwatched run integrates (the
    /// recording does not change the steps), and stopping it ends the run there.
    #[test]
    fn a_watched_transient_shows_its_last_periods_and_stops_when_told() {
        let loaded = crate::case::load("cases/light_pair.toml".as_ref()).unwrap();
        let model = Model::from_case(&loaded).unwrap();
        let opts = SimOptions {
            samples_per_period: 64,
            ..SimOptions::default()
        };
        let mut lengths = Vec::new();
        let mut last = Vec::new();
        let mut stop = |p: &[Vec<f64>]| {
            lengths.push(p[0].len());
            last = p[0].clone();
            lengths.len() == 5
        };
        let mut watch = TransientWatch {
            periods: 2,
            stop: &mut stop,
        };
        let r = steady_response_watched(&model, 6000.0, &opts, None, &mut watch).unwrap();
        assert!(matches!(
            r,
            Watched::Stopped {
                transient_periods: 5
            }
        ));
        assert_eq!(lengths, [64, 128, 128, 128, 128]);
        // The same motion unwatched: its kept periods 4 and 5 are the watch's last samples.
        let unwatched = SimOptions {
            min_transient_periods: 3,
            max_transient_periods: 3,
            periods_keep: 2,
            ..opts
        };
        let r = steady_response(&model, 6000.0, &unwatched, None).unwrap();
        assert_eq!(r.meshes[0].relative_displacement_m, last);
    }

    #[test]
    fn classification_finds_the_smallest_period() {
        let w = [100.0];
        let k = [1e8];
        let p1 = vec![vec![5.0; 12]];
        let d = vec![vec![0.0; 12]];
        assert_eq!(
            classify(&p1, &d, &w, &k, &[], 1e-3, 8),
            Periodicity::Period1
        );
        let p2 = vec![(0..12)
            .map(|i| if i % 2 == 0 { 1.0 } else { 9.0 })
            .collect()];
        assert_eq!(
            classify(&p2, &d, &w, &k, &[], 1e-3, 8),
            Periodicity::PeriodN(2)
        );
        let p3 = vec![(0..12).map(|i| (i % 3) as f64).collect()];
        assert_eq!(
            classify(&p3, &d, &w, &k, &[], 1e-3, 8),
            Periodicity::PeriodN(3)
        );
        let chaos = vec![(0..12)
            .map(|i| ((i * i) % 7) as f64 + i as f64 * 0.37)
            .collect()];
        assert_eq!(
            classify(&chaos, &d, &w, &k, &[], 1e-3, 8),
            Periodicity::NotPeriodic
        );
        // A slow drift: steps of 5e-4 W (below the 1e-3 W tolerance), range 5.5e-3 W (above).
        let drift = vec![(0..12).map(|i| 5.0 + 0.05 * i as f64).collect()];
        assert_eq!(
            classify(&drift, &d, &w, &k, &[], 1e-3, 8),
            Periodicity::NotPeriodic
        );
    }

    #[test]
    fn spectrum_of_a_cosine_has_its_amplitude_on_its_bin() {
        let n = 256;
        let dt = 1e-3;
        let x: Vec<f64> = (0..n)
            .map(|i| 2.0 + 3.0 * (2.0 * PI * 31.25 * i as f64 * dt).cos())
            .collect();
        let (f, a) = amplitude_spectrum(&x, dt);
        // Bin width 1 / (256 ms) = 3.906 Hz: 31.25 Hz is bin 8.
        assert!((f[8] - 31.25).abs() < 1e-9);
        assert!((a[0] - 2.0).abs() < 1e-12 && (a[8] - 3.0).abs() < 1e-12);
        assert!(a
            .iter()
            .enumerate()
            .all(|(i, &v)| i == 0 || i == 8 || v < 1e-12));
    }
}
