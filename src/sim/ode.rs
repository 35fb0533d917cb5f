//! Adaptive explicit Runge–Kutta integrator (Dormand–Prince 5(4)) with dense output and
//! event location, for dy/dt = f(t, y), y in R^n.
//!
//! Method (Hairer, Nørsett & Wanner, *Solving Ordinary Differential Equations I*, 2nd ed.,
//! Springer 1993; section II.4 for the error estimate and step-size control, II.5 table 5.2 for
//! the DOPRI5 tableau, II.6 for the continuous extension; the constants are those of Hairer's
//! code `DOPRI5`):
//!
//! ```text
//!   k_i     = f(t + c_i h, y + h * sum_j a_ij k_j),               i = 1..7  (k7 = f(t+h, y1), FSAL)
//!   y1      = y + h * sum_i b_i k_i                                 (5th order, propagated)
//!   err     = h * sum_i e_i k_i                                     (e = b - b_hat, 4th-order estimate)
//!   ||err|| = sqrt( (1/n) sum_i ( err_i / (atol_i + rtol * max(|y_i|, |y1_i|)) )^2 )
//!   y(t + theta h) = r1 + theta (r2 + (1-theta) (r3 + theta (r4 + (1-theta) r5)))   (4th order)
//! ```
//!
//! Step-size control is the PI controller of Gustafsson (ACM TOMS 17, 1991) as implemented in
//! Hairer's DOPRI5 ("Lund stabilisation", parameter BETA): `h_new = h / clamp(fac, 1/10, 5)` with
//! `fac = ||err||^(0.2 - 0.75 beta) / ||err_prev||^beta / 0.9`, `beta = 0.04`; after a rejection the
//! step is not allowed to grow. The PI controller is used because the plain I controller makes the
//! step size oscillate on problems whose step is limited by stability, which is what a stiff
//! bearing or mesh spring does to an explicit method. The starting step follows DOPRI5's `HINIT`
//! (Hairer II.4, "Starting step size").
//!
//! Event location. An event is a sign change of one of the user's event functions g_i(t, y)
//! (switching surfaces; for a backlash mesh g = p - b and g = p + b). After every accepted step
//! the event functions are evaluated at the step end (and optionally at interior dense-output
//! points, see [`Dopri5::with_event_scan_points`]); for every g_i that changed side, the crossing
//! is bracketed and located on the dense output with the Illinois variant of regula falsi (Dowell
//! & Jarratt, BIT 11, 1971), safeguarded by bisection, to a bracket width of
//! `max(1e-12 |h|, 4 eps |t|)`. The earliest crossing is reported, the rest of the step is
//! discarded, and integration restarts at the post-crossing end of the bracket with a fresh
//! k1 = f(t_event, y_event). So no Runge–Kutta step after an event straddles the surface, and the
//! loss of smoothness of f across the surface (a kink in the dead zone) costs only the one step
//! that detected it. The restart point is, by construction, on the new side of the surface (or
//! exactly on it), and each event function remembers which side the trajectory is on
//! (`side_i` = ±1), so an event is only reported when g_i becomes strictly of the opposite sign:
//! g_i == 0 at a restart point (or at t0) never fires again. An event function that is exactly
//! zero at t0 takes its side from the first non-zero value met, without firing.
//!
//! Aimed retries. A step that straddles a kink of f is rejected (its error estimate grows like
//! h times the distance travelled past the surface), and the plain controller then needs
//! several blind 5x cuts to get under the tolerance. When a rejected trial ends on the other
//! side of a surface, its (inaccurate) dense output still says roughly where the crossing is,
//! and the retry is sized to end just past it (see `aimed_retry`); at most three aimed retries
//! in a row, then the plain controller again. On the forced backlash oscillator of the tests
//! this cuts rejections from 191 to 69 and the global error 30x at the same tolerance, compared
//! with stepping over the kinks without event functions.
//!
//! Why the integrator is written here rather than taken from crates.io: the crate may only depend
//! on the libraries listed in the project rules, none of which integrates ODEs. Of the crates
//! looked at, `ode_solvers` 0.6 (DOPRI5, DOP853) has dense output but no event location and pins
//! nalgebra 0.34; `differential-equations` 0.7 locates events (Brent on the interpolant) but only
//! records them or terminates, without restarting the step at the event, and pulls in simba and a
//! derive crate; `diffsol` 0.19 has roots with restart but brings its own linear-algebra layers,
//! petgraph and serde_json. A DOPRI5 with events of a few hundred lines is smaller than any of
//! these dependencies and works on plain `&[f64]` slices with no allocation per step.
//!
//! Limits: forward integration only (t_end >= t0); events locate switching instants but do not
//! change the state (no impulses); two crossings of the same surface inside one step are missed
//! unless interior scan points are requested; the method is explicit, so stiff problems cost
//! many steps (no stiffness detection).

use thiserror::Error;

/// A system of first-order ODEs dy/dt = f(t, y) with optional event (switching) functions.
///
/// Units: t in seconds; y and dy/dt in whatever units the system defines (dy/dt in units of y
/// per second).
pub trait OdeSystem {
    /// Number of state variables n.
    fn dimension(&self) -> usize;
    /// dy/dt = f(t, y), written into `dydt` (length n). `t` in s.
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]);
    /// Number of event functions (switching surfaces). Default 0.
    fn event_count(&self) -> usize {
        0
    }
    /// Event function values g_i(t, y) written into `g` (length [`OdeSystem::event_count`]);
    /// an event is a sign change of g_i. Default: none.
    fn events(&self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
}

/// Accuracy and work limits for [`Dopri5`].
///
/// A step is accepted when the RMS over components of
/// `err_i / (atol_i + relative * max(|y_i|, |y1_i|))` is at most 1.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (dimensionless), >= 0.
    pub relative: f64,
    /// Absolute tolerance, in the units of the state, > 0; used for every component unless
    /// `absolute_per_component` is given.
    pub absolute: f64,
    /// Optional absolute tolerance per state component (length n, each > 0), for states that
    /// mix units (e.g. displacements in m and velocities in m/s). Overrides `absolute`.
    pub absolute_per_component: Option<Vec<f64>>,
    /// Largest step allowed, s (> 0; may be `f64::INFINITY`); the last step before t_end may
    /// exceed it by 1 %. Keep it below the shortest time between two crossings of one surface
    /// if interior event scanning is off.
    pub max_step_s: f64,
    /// First step, s; `None` lets the integrator choose (Hairer's HINIT).
    pub initial_step_s: Option<f64>,
    /// Largest number of attempted steps (accepted + rejected) in one `integrate` call.
    pub max_steps: usize,
}

impl Default for Tolerances {
    /// relative 1e-8, absolute 1e-10, no step limit, automatic first step, 10^6 steps.
    fn default() -> Self {
        Self {
            relative: 1e-8,
            absolute: 1e-10,
            absolute_per_component: None,
            max_step_s: f64::INFINITY,
            initial_step_s: None,
            max_steps: 1_000_000,
        }
    }
}

/// What a [`Sample`] passed to the observer is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// The initial point (t0, y0), reported once at the start of `integrate`.
    Initial,
    /// The end of an accepted step. A step cut short by an event ends with `Event` samples
    /// instead.
    Step,
    /// A requested output time, from the dense output.
    Output,
    /// An event: event function with this index changed sign at `t` (the state is on the new
    /// side of the surface, or exactly on it).
    Event(usize),
}

/// A point of the solution handed to the observer.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Time, s.
    pub t: f64,
    /// State at `t`.
    pub y: &'a [f64],
    /// Why this point is reported.
    pub kind: SampleKind,
}

/// Work done by one `integrate` call (counts, no timings).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps (including steps cut short by an event).
    pub accepted_steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Evaluations of the right-hand side f.
    pub rhs_evaluations: usize,
    /// Evaluations of the event functions (all g_i at once counts as one).
    pub event_evaluations: usize,
    /// Events reported.
    pub events: usize,
}

impl Stats {
    /// Adds the counts of `other` (work of a later `integrate` call) to these.
    pub fn add(&mut self, other: &Stats) {
        self.accepted_steps += other.accepted_steps;
        self.rejected_steps += other.rejected_steps;
        self.rhs_evaluations += other.rhs_evaluations;
        self.event_evaluations += other.event_evaluations;
        self.events += other.events;
    }
}

/// Errors of [`Dopri5::integrate`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OdeError {
    /// A length does not match the integrator's dimension.
    #[error("{what} has length {got}, expected {expected}")]
    DimensionMismatch {
        /// Which input is wrong.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A tolerance or step setting is out of range.
    #[error("invalid tolerance setting: {0}")]
    InvalidTolerance(String),
    /// t0 or t_end is not finite, or t_end < t0.
    #[error("invalid time interval: t0 = {t0} s, t_end = {t_end} s (need finite t0 <= t_end)")]
    InvalidInterval {
        /// Start time, s.
        t0: f64,
        /// End time, s.
        t_end: f64,
    },
    /// The requested output times are not sorted, not finite or outside [t0, t_end].
    #[error("output time #{index} = {t} s is not finite, not sorted, or outside [t0, t_end]")]
    InvalidOutputTime {
        /// Index into `outputs`.
        index: usize,
        /// The offending time, s.
        t: f64,
    },
    /// The initial state, the rhs or an event function produced a NaN or infinity.
    #[error("non-finite {what} component {index} at t = {t} s")]
    NonFinite {
        /// "initial state", "rhs" or "event function".
        what: &'static str,
        /// Component (or event) index.
        index: usize,
        /// Time, s.
        t: f64,
    },
    /// The step size fell below what t can resolve (singularity or extreme stiffness).
    #[error("step size underflow at t = {t} s (h = {h} s)")]
    StepSizeUnderflow {
        /// Time, s.
        t: f64,
        /// Step size, s.
        h: f64,
    },
    /// More than `Tolerances::max_steps` steps were attempted.
    #[error("maximum number of steps ({max_steps}) reached at t = {t} s")]
    MaxStepsExceeded {
        /// The limit.
        max_steps: usize,
        /// Time reached, s.
        t: f64,
    },
    /// Events keep firing at the same instant without the solution advancing.
    #[error("events repeat at t = {t} s without progress (chattering on a switching surface)")]
    EventChattering {
        /// Time, s.
        t: f64,
    },
}

// Dormand–Prince 5(4) tableau (Hairer I, table II.5.2).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// e = b - b_hat.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension (DOPRI5 CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size controller constants of DOPRI5.
const SAFETY: f64 = 0.9;
/// h_new >= FAC_MIN * h (shrink at most 5x per step).
const FAC_MIN: f64 = 0.2;
/// h_new <= FAC_MAX * h (grow at most 10x per step).
const FAC_MAX: f64 = 10.0;
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;

/// Error norm an aimed retry (see `aimed_retry`) is designed for: well below 1, because the
/// model behind it is rough.
const AIM_TARGET_ERR: f64 = 0.2;
/// Largest number of consecutive aimed retries before the plain controller is used again.
const MAX_AIMS: usize = 3;
/// Largest overshoot of an aimed retry past the predicted crossing, as a fraction of the
/// distance to it.
const AIM_MAX_OVERSHOOT: f64 = 0.05;
/// Relative width (to the step) to which an event time is located.
const EVENT_REL_TOL: f64 = 1e-12;
/// Safety cap on root-finder iterations (Illinois with bisection fallback needs ~10-50).
const EVENT_MAX_ITER: usize = 200;

/// Dormand–Prince 5(4) integrator with its workspace (all buffers allocated once in `new`).
#[derive(Debug, Clone)]
pub struct Dopri5 {
    dim: usize,
    tol: Tolerances,
    event_scan_points: usize,
    y: Vec<f64>,
    y_new: Vec<f64>,
    y_stage: Vec<f64>,
    y_dense: Vec<f64>,
    k: [Vec<f64>; 7],
    rcont: [Vec<f64>; 5],
    atol: Vec<f64>,
    // Event workspace (resized to the system's event count on each integrate call).
    g_tmp: Vec<f64>,
    g_scan: Vec<f64>,
    side: Vec<i8>,
    /// Per event function: bracket (a, b) of a crossing found in the last step and the side
    /// the function was on at a.
    crossing: Vec<Option<(f64, f64, i8)>>,
    /// Per event function: its side after the scan of the last step.
    scan_side: Vec<i8>,
    h_next: f64,
}

/// Sign of x as -1, 0 or +1.
fn sign(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

fn first_non_finite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}

/// Step size for the retry after a step (t, t + h_trial) with error norm `err` > 1 was rejected
/// and its (inaccurate) dense output puts a crossing at t_star.
///
/// Model: when f is continuous with a kink across the surface, the error estimate of a step of
/// size h that passes the surface by s is dominated by h * (jump of f at the stages past it),
/// i.e. err ~ C h s. The retry h = d + s with d = t_star - t keeps the surface in the step (so
/// the event is found and the step restarts there) with s chosen for err ~ AIM_TARGET_ERR,
/// capped at AIM_MAX_OVERSHOOT * d and half the trial's overshoot (so the retry is shorter
/// than the trial). Returns None when the crossing is not strictly inside the trial step.
fn aimed_retry(t: f64, h_trial: f64, err: f64, t_star: f64) -> Option<f64> {
    let d = t_star - t;
    let s_trial = t + h_trial - t_star;
    if !(d > 0.0 && s_trial > 0.0) {
        return None;
    }
    let s_model = s_trial * (h_trial / d) * (AIM_TARGET_ERR / err);
    let s = s_model.min(AIM_MAX_OVERSHOOT * d).min(0.5 * s_trial);
    let h = d + s;
    // Refuse steps t cannot resolve (the controller's underflow check handles the rest).
    (0.1 * h > 10.0 * t.abs() * f64::EPSILON).then_some(h)
}

/// Dense-output coefficients of one step and the step it belongs to.
struct StepGeom {
    t_old: f64,
    h: f64,
}

fn dense_eval(rcont: &[Vec<f64>; 5], geom: &StepGeom, t: f64, out: &mut [f64]) {
    let theta = (t - geom.t_old) / geom.h;
    let theta1 = 1.0 - theta;
    for (i, o) in out.iter_mut().enumerate() {
        *o = rcont[0][i]
            + theta
                * (rcont[1][i]
                    + theta1 * (rcont[2][i] + theta * (rcont[3][i] + theta1 * rcont[4][i])));
    }
}

impl Dopri5 {
    /// Integrator for systems of dimension `dim` with the given tolerances (validated when
    /// `integrate` is called).
    pub fn new(dim: usize, tol: Tolerances) -> Self {
        Self {
            dim,
            tol,
            event_scan_points: 0,
            y: vec![0.0; dim],
            y_new: vec![0.0; dim],
            y_stage: vec![0.0; dim],
            y_dense: vec![0.0; dim],
            k: std::array::from_fn(|_| vec![0.0; dim]),
            rcont: std::array::from_fn(|_| vec![0.0; dim]),
            atol: vec![0.0; dim],
            g_tmp: Vec::new(),
            g_scan: Vec::new(),
            side: Vec::new(),
            crossing: Vec::new(),
            scan_side: Vec::new(),
            h_next: f64::NAN,
        }
    }

    /// Also check the event functions at `n` equally spaced interior points of every accepted
    /// step (dense output), so that a surface crossed twice within one step (a grazing contact)
    /// is still seen. Default 0: only the step end is checked. Each point costs one dense-output
    /// evaluation (O(n)) and one call of `events`, no rhs evaluation.
    pub fn with_event_scan_points(mut self, n: usize) -> Self {
        self.event_scan_points = n;
        self
    }

    /// The tolerances in use.
    pub fn tolerances(&self) -> &Tolerances {
        &self.tol
    }

    /// State at the end of the last successful `integrate` call (at t_end), or wherever it
    /// stopped on error.
    pub fn state(&self) -> &[f64] {
        &self.y
    }

    /// Step size, s, the controller proposed for the next step at the end of the last
    /// `integrate` call (NaN before the first call). Pass it as `initial_step_s` to continue a
    /// long run in chunks without re-estimating the first step.
    pub fn suggested_step_s(&self) -> f64 {
        self.h_next
    }

    fn validate(
        &mut self,
        sys: &impl OdeSystem,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        outputs: &[f64],
    ) -> Result<(), OdeError> {
        let n = self.dim;
        if sys.dimension() != n {
            return Err(OdeError::DimensionMismatch {
                what: "system dimension",
                expected: n,
                got: sys.dimension(),
            });
        }
        if y0.len() != n {
            return Err(OdeError::DimensionMismatch {
                what: "initial state y0",
                expected: n,
                got: y0.len(),
            });
        }
        let tol = &self.tol;
        if !(tol.relative.is_finite() && tol.relative >= 0.0) {
            return Err(OdeError::InvalidTolerance(format!(
                "relative tolerance {} must be finite and >= 0",
                tol.relative
            )));
        }
        // A zero absolute tolerance would make the error norm 0/0 wherever a component is zero.
        match &tol.absolute_per_component {
            None => {
                if !(tol.absolute.is_finite() && tol.absolute > 0.0) {
                    return Err(OdeError::InvalidTolerance(format!(
                        "absolute tolerance {} must be finite and > 0",
                        tol.absolute
                    )));
                }
                self.atol.iter_mut().for_each(|a| *a = tol.absolute);
            }
            Some(v) => {
                if v.len() != n {
                    return Err(OdeError::DimensionMismatch {
                        what: "absolute_per_component",
                        expected: n,
                        got: v.len(),
                    });
                }
                for (i, &a) in v.iter().enumerate() {
                    if !(a.is_finite() && a > 0.0) {
                        return Err(OdeError::InvalidTolerance(format!(
                            "absolute tolerance of component {i} is {a}, must be finite and > 0"
                        )));
                    }
                }
                self.atol.copy_from_slice(v);
            }
        }
        if tol.max_step_s.is_nan() || tol.max_step_s <= 0.0 {
            return Err(OdeError::InvalidTolerance(format!(
                "max_step_s = {} s must be > 0",
                tol.max_step_s
            )));
        }
        if let Some(h0) = tol.initial_step_s {
            if !(h0.is_finite() && h0 > 0.0) {
                return Err(OdeError::InvalidTolerance(format!(
                    "initial_step_s = {h0} s must be finite and > 0"
                )));
            }
        }
        if tol.max_steps == 0 {
            return Err(OdeError::InvalidTolerance("max_steps must be > 0".into()));
        }
        if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
            return Err(OdeError::InvalidInterval { t0, t_end });
        }
        let mut prev = t0;
        for (index, &t) in outputs.iter().enumerate() {
            if !(t.is_finite() && t >= prev && t <= t_end) {
                return Err(OdeError::InvalidOutputTime { index, t });
            }
            prev = t;
        }
        if let Some(index) = first_non_finite(y0) {
            return Err(OdeError::NonFinite {
                what: "initial state",
                index,
                t: t0,
            });
        }
        Ok(())
    }

    fn eval_rhs(
        sys: &impl OdeSystem,
        t: f64,
        y: &[f64],
        out: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), OdeError> {
        sys.rhs(t, y, out);
        stats.rhs_evaluations += 1;
        match first_non_finite(out) {
            Some(index) => Err(OdeError::NonFinite {
                what: "rhs",
                index,
                t,
            }),
            None => Ok(()),
        }
    }

    fn eval_events(
        sys: &impl OdeSystem,
        t: f64,
        y: &[f64],
        g: &mut [f64],
        stats: &mut Stats,
    ) -> Result<(), OdeError> {
        if g.is_empty() {
            return Ok(());
        }
        sys.events(t, y, g);
        stats.event_evaluations += 1;
        match first_non_finite(g) {
            Some(index) => Err(OdeError::NonFinite {
                what: "event function",
                index,
                t,
            }),
            None => Ok(()),
        }
    }

    /// Weighted RMS norm sqrt(mean((v_i / (atol_i + rtol * max(|a_i|, |b_i|)))^2)).
    fn wrms(&self, v: &[f64], a: &[f64], b: &[f64]) -> f64 {
        let rtol = self.tol.relative;
        let mut s = 0.0;
        for i in 0..self.dim {
            let sk = self.atol[i] + rtol * a[i].abs().max(b[i].abs());
            let r = v[i] / sk;
            s += r * r;
        }
        (s / self.dim.max(1) as f64).sqrt()
    }

    /// Starting step (Hairer's HINIT for a method of order 5). Uses k[0] = f(t0, y0); writes
    /// scratch into y_stage and k[1].
    fn initial_step(
        &mut self,
        sys: &impl OdeSystem,
        t0: f64,
        t_end: f64,
        stats: &mut Stats,
    ) -> Result<f64, OdeError> {
        let n = self.dim;
        let hmax = self.tol.max_step_s.min(t_end - t0);
        let rtol = self.tol.relative;
        let mut dnf = 0.0;
        let mut dny = 0.0;
        for i in 0..n {
            let sk = self.atol[i] + rtol * self.y[i].abs();
            dnf += (self.k[0][i] / sk).powi(2);
            dny += (self.y[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(hmax);
        for i in 0..n {
            self.y_stage[i] = self.y[i] + h * self.k[0][i];
        }
        let (k0, rest) = self.k.split_at_mut(1);
        Self::eval_rhs(sys, t0 + h, &self.y_stage, &mut rest[0], stats)?;
        let mut der2 = 0.0;
        for i in 0..n {
            let sk = self.atol[i] + rtol * self.y[i].abs();
            der2 += ((rest[0][i] - k0[0][i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(0.2)
        };
        Ok((100.0 * h).min(h1).min(hmax))
    }

    /// One Dormand–Prince step of size h from (t, y) with k[0] = f(t, y). Leaves y1 in y_new,
    /// f(t+h, y1) in k[6]; returns the error norm.
    fn try_step(
        &mut self,
        sys: &impl OdeSystem,
        t: f64,
        h: f64,
        stats: &mut Stats,
    ) -> Result<f64, OdeError> {
        let n = self.dim;
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let y = &self.y;
        let ys = &mut self.y_stage;
        for i in 0..n {
            ys[i] = y[i] + h * A21 * k1[i];
        }
        Self::eval_rhs(sys, t + C2 * h, ys, k2, stats)?;
        for i in 0..n {
            ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        Self::eval_rhs(sys, t + C3 * h, ys, k3, stats)?;
        for i in 0..n {
            ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        Self::eval_rhs(sys, t + C4 * h, ys, k4, stats)?;
        for i in 0..n {
            ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        Self::eval_rhs(sys, t + C5 * h, ys, k5, stats)?;
        for i in 0..n {
            ys[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        Self::eval_rhs(sys, t + h, ys, k6, stats)?;
        let y_new = &mut self.y_new;
        for i in 0..n {
            y_new[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        Self::eval_rhs(sys, t + h, y_new, k7, stats)?;
        // Error estimate into y_stage (no longer needed as a stage).
        for i in 0..n {
            ys[i] =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        }
        let err = self.wrms(&self.y_stage, &self.y, &self.y_new);
        Ok(if err.is_nan() { f64::INFINITY } else { err })
    }

    /// Dense-output coefficients of the accepted step (t, y) -> (t+h, y_new).
    fn build_dense(&mut self, h: f64) {
        let [k1, _k2, k3, k4, k5, k6, k7] = &self.k;
        let [r1, r2, r3, r4, r5] = &mut self.rcont;
        for i in 0..self.dim {
            let ydiff = self.y_new[i] - self.y[i];
            let bspl = h * k1[i] - ydiff;
            r1[i] = self.y[i];
            r2[i] = ydiff;
            r3[i] = bspl;
            r4[i] = ydiff - h * k7[i] - bspl;
            r5[i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
    }

    /// g_idx on the dense output at time t.
    fn g_dense(
        &mut self,
        sys: &impl OdeSystem,
        geom: &StepGeom,
        t: f64,
        idx: usize,
        stats: &mut Stats,
    ) -> Result<f64, OdeError> {
        dense_eval(&self.rcont, geom, t, &mut self.y_dense);
        Self::eval_events(sys, t, &self.y_dense, &mut self.g_tmp, stats)?;
        Ok(self.g_tmp[idx])
    }

    /// Earliest crossing predicted by a rejected trial step (t, t+h): the trial's end state and
    /// dense output are not accurate enough to report an event, but they say roughly where the
    /// surface is. Returns None when the trial end is on the same side of every surface.
    fn event_hint(
        &mut self,
        sys: &impl OdeSystem,
        t: f64,
        h: f64,
        stats: &mut Stats,
    ) -> Result<Option<f64>, OdeError> {
        let ne = self.side.len();
        Self::eval_events(sys, t + h, &self.y_new, &mut self.g_scan[..ne], stats)?;
        let crossing = (0..ne).any(|i| self.side[i] != 0 && sign(self.g_scan[i]) == -self.side[i]);
        if !crossing {
            return Ok(None);
        }
        self.build_dense(h);
        let geom = StepGeom { t_old: t, h };
        // g at the step start, kept apart from g_tmp (which `locate` overwrites).
        Self::eval_events(sys, t, &self.y, &mut self.g_scan[ne..2 * ne], stats)?;
        let mut best: Option<f64> = None;
        for i in 0..ne {
            let side = self.side[i];
            let fb = self.g_scan[i];
            if side == 0 || sign(fb) != -side {
                continue;
            }
            let fa = self.g_scan[ne + i];
            let te = self.locate(sys, &geom, i, side, t, fa, t + h, fb, stats)?;
            if te > t && best.map_or(true, |b| te < b) {
                best = Some(te);
            }
        }
        Ok(best)
    }

    /// Locate the crossing of g_idx in [a, b], where g(a) is on side `side` or zero and g(b) is
    /// strictly on the other side. Returns the end of the final bracket that is on the new side
    /// (or a point where g is exactly zero).
    #[allow(clippy::too_many_arguments)]
    fn locate(
        &mut self,
        sys: &impl OdeSystem,
        geom: &StepGeom,
        idx: usize,
        side: i8,
        mut a: f64,
        mut fa: f64,
        mut b: f64,
        mut fb: f64,
        stats: &mut Stats,
    ) -> Result<f64, OdeError> {
        if fa == 0.0 {
            return Ok(a);
        }
        let tol = (EVENT_REL_TOL * geom.h.abs()).max(4.0 * f64::EPSILON * a.abs().max(b.abs()));
        // Which end was replaced last (Illinois halves the other end's value if it repeats).
        let mut last: i8 = 0;
        let mut width_before = b - a;
        for iter in 0..EVENT_MAX_ITER {
            if b - a <= tol {
                return Ok(b);
            }
            let mut c = if iter % 4 == 3 && (b - a) > 0.5 * width_before {
                // The bracket has not halved in four iterations: bisect.
                0.5 * (a + b)
            } else {
                b - fb * (b - a) / (fb - fa)
            };
            if iter % 4 == 3 {
                width_before = b - a;
            }
            // Keep c inside the bracket and at least tol/2 away from its ends.
            let half = 0.5 * tol;
            if c.is_nan() {
                c = 0.5 * (a + b);
            }
            c = c.clamp(a + half, b - half);
            let fc = self.g_dense(sys, geom, c, idx, stats)?;
            if fc == 0.0 {
                return Ok(c);
            }
            if sign(fc) == side {
                a = c;
                fa = fc;
                if last == -1 {
                    fb *= 0.5;
                }
                last = -1;
            } else {
                b = c;
                fb = fc;
                if last == 1 {
                    fa *= 0.5;
                }
                last = 1;
            }
        }
        Ok(b)
    }

    /// Integrate from (t0, y0) to t_end (t_end >= t0, times in s).
    ///
    /// The observer is called with the initial point, at every accepted step end, at every
    /// requested output time in `outputs` (sorted ascending, within [t0, t_end]; values from the
    /// 4th-order dense output, the step end itself when they coincide) and at every event (with
    /// the index of the event function that fired), always in increasing t. When an output time
    /// equals an event time the output comes first. Several events found at one instant are
    /// reported one after the other with the same t.
    pub fn integrate(
        &mut self,
        sys: &impl OdeSystem,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        outputs: &[f64],
        observer: &mut impl FnMut(Sample<'_>),
    ) -> Result<Stats, OdeError> {
        self.integrate_until(sys, t0, y0, t_end, outputs, &mut |s: Sample<'_>| {
            observer(s);
            false
        })
        .map(|(stats, _)| stats)
    }

    /// [`Dopri5::integrate`] that stops at an event when the observer returns true for one
    /// of the event samples of that instant: the state ([`Dopri5::state`]) is then the state
    /// at the event, and the time returned is the event's (t_end when no stop was asked for).
    /// The observer's answer for other samples is ignored. Used by the exact contact
    /// propagation (src/sim/exact.rs), which integrates only the tooth-separation intervals.
    pub fn integrate_until(
        &mut self,
        sys: &impl OdeSystem,
        t0: f64,
        y0: &[f64],
        t_end: f64,
        outputs: &[f64],
        observer: &mut impl FnMut(Sample<'_>) -> bool,
    ) -> Result<(Stats, f64), OdeError> {
        self.validate(sys, t0, y0, t_end, outputs)?;
        let ne = sys.event_count();
        let m = self.event_scan_points;
        self.g_tmp.resize(ne, 0.0);
        // At least two rows: `event_hint` keeps g at both ends of a rejected step here.
        self.g_scan.resize(ne * (m + 1).max(2), 0.0);
        self.side.resize(ne, 0);
        self.crossing.resize(ne, None);
        self.scan_side.resize(ne, 0);

        let mut stats = Stats::default();
        self.y.copy_from_slice(y0);
        let mut t = t0;
        {
            let (k0, _) = self.k.split_at_mut(1);
            Self::eval_rhs(sys, t, &self.y, &mut k0[0], &mut stats)?;
        }
        Self::eval_events(sys, t, &self.y, &mut self.g_tmp, &mut stats)?;
        for i in 0..ne {
            self.side[i] = sign(self.g_tmp[i]);
        }
        observer(Sample {
            t,
            y: &self.y,
            kind: SampleKind::Initial,
        });
        let mut out_idx = 0;
        while out_idx < outputs.len() && outputs[out_idx] <= t0 {
            observer(Sample {
                t: t0,
                y: &self.y,
                kind: SampleKind::Output,
            });
            out_idx += 1;
        }
        if t_end == t0 {
            self.h_next = self.tol.initial_step_s.unwrap_or(f64::NAN);
            return Ok((stats, t_end));
        }

        let mut h = match self.tol.initial_step_s {
            Some(h0) => h0,
            None => self.initial_step(sys, t, t_end, &mut stats)?,
        };
        let mut err_old: f64 = 1e-4;
        let mut last_rejected = false;
        let mut aims_in_a_row = 0usize;
        let mut attempts = 0usize;
        let mut stalled_events = 0usize;

        while t < t_end {
            if attempts >= self.tol.max_steps {
                self.h_next = h;
                return Err(OdeError::MaxStepsExceeded {
                    max_steps: self.tol.max_steps,
                    t,
                });
            }
            attempts += 1;
            h = h.min(self.tol.max_step_s);
            let mut last = false;
            // Stretch the step by up to 1 % (also past max_step_s) to land on t_end rather
            // than leave a sliver that t cannot resolve (as DOPRI5 does).
            if t + 1.01 * h >= t_end {
                h = t_end - t;
                last = true;
            }
            if h.is_nan() || 0.1 * h <= t.abs() * f64::EPSILON {
                self.h_next = h;
                return Err(OdeError::StepSizeUnderflow { t, h });
            }
            let err = self.try_step(sys, t, h, &mut stats)?;

            // PI step-size controller (DOPRI5).
            let fac11 = err.powf(EXPO1);
            if err > 1.0 {
                stats.rejected_steps += 1;
                last_rejected = true;
                // err > 1 so fac11 > 1: shrink by between 1/0.9 and 1/FAC_MIN (also for an
                // infinite error estimate).
                let h_trial = h;
                h /= (fac11 / SAFETY).min(1.0 / FAC_MIN);
                // A step that straddles a switching surface fails because f has a kink there.
                // Aim the retry so that the surface lies just inside its end (see
                // `aimed_retry`). Each aimed retry is shorter than the step it follows and
                // its dense output places the surface better; after MAX_AIMS in a row the
                // plain controller takes over, so progress does not depend on the aim.
                let aim = ne > 0 && aims_in_a_row < MAX_AIMS && err.is_finite();
                let mut aimed = false;
                if aim {
                    if let Some(t_star) = self.event_hint(sys, t, h_trial, &mut stats)? {
                        if let Some(h_hit) = aimed_retry(t, h_trial, err, t_star) {
                            h = h_hit;
                            aimed = true;
                        }
                    }
                }
                aims_in_a_row = if aimed { aims_in_a_row + 1 } else { 0 };
                continue;
            }
            aims_in_a_row = 0;
            let mut fac = fac11 / err_old.powf(BETA);
            fac = (fac / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
            let mut h_new = h / fac;
            if last_rejected {
                h_new = h_new.min(h);
            }
            last_rejected = false;
            err_old = err.max(1e-4);
            stats.accepted_steps += 1;

            let t_new = if last { t_end } else { t + h };
            self.build_dense(h);
            let geom = StepGeom { t_old: t, h };

            // Event detection on [t, t_new].
            let mut event_time = f64::INFINITY;
            if ne > 0 {
                // Samples: interior thetas k/(m+1), then the step end (exact y_new).
                for s in 0..=m {
                    let gs = &mut self.g_scan[s * ne..(s + 1) * ne];
                    if s < m {
                        let ts = t + h * (s + 1) as f64 / (m + 1) as f64;
                        dense_eval(&self.rcont, &geom, ts, &mut self.y_dense);
                        Self::eval_events(sys, ts, &self.y_dense, gs, &mut stats)?;
                    } else {
                        Self::eval_events(sys, t_new, &self.y_new, gs, &mut stats)?;
                    }
                }
                // For each function, the first sample strictly on the other side of its
                // surface brackets the crossing together with the sample before it (or the
                // step start). A function still without a side (zero so far) takes the sign
                // of its first non-zero sample, without firing.
                for i in 0..ne {
                    self.crossing[i] = None;
                    let mut side = self.side[i];
                    self.scan_side[i] = side;
                    let mut prev_t = t;
                    for s in 0..=m {
                        let g = self.g_scan[s * ne + i];
                        let ts = if s < m {
                            t + h * (s + 1) as f64 / (m + 1) as f64
                        } else {
                            t_new
                        };
                        if side == 0 {
                            side = sign(g);
                            self.scan_side[i] = side;
                        } else if sign(g) == -side {
                            self.crossing[i] = Some((prev_t, ts, side));
                            break;
                        }
                        prev_t = ts;
                    }
                }
                let mut first: Option<(usize, i8)> = None;
                for i in 0..ne {
                    let Some((a, b, side)) = self.crossing[i] else {
                        continue;
                    };
                    // Values at the bracket ends on the dense output (the right end of the
                    // step uses y_new exactly).
                    let fa = if a == t {
                        Self::eval_events(sys, t, &self.y, &mut self.g_tmp, &mut stats)?;
                        self.g_tmp[i]
                    } else {
                        self.g_dense(sys, &geom, a, i, &mut stats)?
                    };
                    let fb = if b == t_new {
                        Self::eval_events(sys, t_new, &self.y_new, &mut self.g_tmp, &mut stats)?;
                        self.g_tmp[i]
                    } else {
                        self.g_dense(sys, &geom, b, i, &mut stats)?
                    };
                    let te = self.locate(sys, &geom, i, side, a, fa, b, fb, &mut stats)?;
                    if te < event_time {
                        event_time = te;
                        first = Some((i, side));
                    }
                }

                if let Some((i_first, side_first)) = first {
                    let te = event_time;
                    // State at the event: exactly y_new if the event is at the step end.
                    if te == t_new {
                        self.y_dense.copy_from_slice(&self.y_new);
                    } else {
                        dense_eval(&self.rcont, &geom, te, &mut self.y_dense);
                    }
                    while out_idx < outputs.len() && outputs[out_idx] <= te {
                        let to = outputs[out_idx];
                        dense_eval(&self.rcont, &geom, to, &mut self.y_stage);
                        observer(Sample {
                            t: to,
                            y: &self.y_stage,
                            kind: SampleKind::Output,
                        });
                        out_idx += 1;
                    }
                    // All events that have crossed by te fire together; the located one first.
                    Self::eval_events(sys, te, &self.y_dense, &mut self.g_tmp, &mut stats)?;
                    self.side[i_first] = -side_first;
                    stats.events += 1;
                    let mut stop = observer(Sample {
                        t: te,
                        y: &self.y_dense,
                        kind: SampleKind::Event(i_first),
                    });
                    for j in 0..ne {
                        if j == i_first {
                            continue;
                        }
                        let sj = sign(self.g_tmp[j]);
                        if self.side[j] == 0 {
                            self.side[j] = sj;
                        } else if sj == -self.side[j] {
                            self.side[j] = sj;
                            stats.events += 1;
                            stop |= observer(Sample {
                                t: te,
                                y: &self.y_dense,
                                kind: SampleKind::Event(j),
                            });
                        }
                    }
                    if stop {
                        self.y.copy_from_slice(&self.y_dense);
                        self.h_next = h_new.min(h);
                        return Ok((stats, te));
                    }
                    if te == t {
                        stalled_events += 1;
                        if stalled_events > 2 * ne + 2 {
                            self.y.copy_from_slice(&self.y_dense);
                            self.h_next = h_new;
                            return Err(OdeError::EventChattering { t });
                        }
                    } else {
                        stalled_events = 0;
                    }
                    // Restart at the event with a fresh k1 (the rest of the step is discarded).
                    // At the step end f(t_new, y_new) is already in k7.
                    std::mem::swap(&mut self.y, &mut self.y_dense);
                    if te == t_new {
                        self.k.swap(0, 6);
                    } else {
                        let (k0, _) = self.k.split_at_mut(1);
                        Self::eval_rhs(sys, te, &self.y, &mut k0[0], &mut stats)?;
                    }
                    t = te;
                    // Do not start the next step longer than the one that found the event.
                    h = h_new.min(h);
                    continue;
                }
                stalled_events = 0;
                // Functions that were exactly on their surface take the first non-zero sign met
                // in this step (no crossing was found, so it is the sign at the step end too,
                // unless g returned to zero there).
                self.side.copy_from_slice(&self.scan_side);
            }

            while out_idx < outputs.len() && outputs[out_idx] <= t_new {
                let to = outputs[out_idx];
                if to == t_new {
                    self.y_stage.copy_from_slice(&self.y_new);
                } else {
                    dense_eval(&self.rcont, &geom, to, &mut self.y_stage);
                }
                observer(Sample {
                    t: to,
                    y: &self.y_stage,
                    kind: SampleKind::Output,
                });
                out_idx += 1;
            }
            observer(Sample {
                t: t_new,
                y: &self.y_new,
                kind: SampleKind::Step,
            });
            t = t_new;
            std::mem::swap(&mut self.y, &mut self.y_new);
            // FSAL: f(t_new, y_new) is the first stage of the next step.
            self.k.swap(0, 6);
            h = h_new;
        }
        self.h_next = h;
        Ok((stats, t_end))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tableau consistency: sum_j a_ij = c_i, b (row 7) sums to 1, e sums to 0, and the dense
    /// output coefficients d sum to 0 (so r5 vanishes for constant f). Round-off only.
    #[test]
    fn tableau_is_consistent() {
        let rows: [(f64, f64); 6] = [
            (A21, C2),
            (A31 + A32, C3),
            (A41 + A42 + A43, C4),
            (A51 + A52 + A53 + A54, C5),
            (A61 + A62 + A63 + A64 + A65, 1.0),
            (A71 + A73 + A74 + A75 + A76, 1.0),
        ];
        for (sum, c) in rows {
            assert!((sum - c).abs() < 1e-14, "row sum {sum} vs c {c}");
        }
        assert!((E1 + E3 + E4 + E5 + E6 + E7).abs() < 1e-15);
        assert!((D1 + D3 + D4 + D5 + D6 + D7).abs() < 1e-13);
    }

    struct Quartic;
    impl OdeSystem for Quartic {
        fn dimension(&self) -> usize {
            1
        }
        fn rhs(&self, t: f64, _y: &[f64], d: &mut [f64]) {
            d[0] = 5.0 * t.powi(4);
        }
    }

    struct Exp;
    impl OdeSystem for Exp {
        fn dimension(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[0];
        }
    }

    fn one_step(sys: &impl OdeSystem, y0: f64, h: f64) -> (Dopri5, f64) {
        let mut ode = Dopri5::new(1, Tolerances::default());
        let mut stats = Stats::default();
        ode.validate(sys, 0.0, &[y0], h, &[]).unwrap();
        ode.y[0] = y0;
        let (k0, _) = ode.k.split_at_mut(1);
        Dopri5::eval_rhs(sys, 0.0, &ode.y, &mut k0[0], &mut stats).unwrap();
        let err = ode.try_step(sys, 0.0, h, &mut stats).unwrap();
        ode.build_dense(h);
        (ode, err)
    }

    /// Order 5 means quadrature of a quartic is exact: y' = 5 t^4 gives y(1) = 1 in one step.
    #[test]
    fn quartic_quadrature_is_exact_in_one_step() {
        let (ode, err) = one_step(&Quartic, 0.0, 1.0);
        assert!(
            (ode.y_new[0] - 1.0).abs() < 1e-15,
            "y(1) = {}",
            ode.y_new[0]
        );
        // The embedded 4th-order solution is not exact for a quartic: the estimate is non-zero.
        assert!(err > 0.0);
    }

    /// The continuous extension matches the step ends, has slopes h k1 and h k7 there, and is
    /// 4th order: its error at mid-step falls by ~2^5 when h is halved.
    #[test]
    fn dense_output_is_c1_and_fourth_order() {
        let h = 0.2;
        let (mut ode, _) = one_step(&Exp, 1.0, h);
        let geom = StepGeom { t_old: 0.0, h };
        let mut y = [0.0];
        dense_eval(&ode.rcont, &geom, 0.0, &mut y);
        assert_eq!(y[0], 1.0);
        dense_eval(&ode.rcont, &geom, h, &mut y);
        assert!((y[0] - ode.y_new[0]).abs() < 1e-15);
        // Central differences of the polynomial in t, step 1e-6 s: error ~1e-12 relative.
        let slope = |ode: &mut Dopri5, t: f64| {
            let (mut a, mut b) = ([0.0], [0.0]);
            dense_eval(&ode.rcont, &geom, t - 1e-6, &mut a);
            dense_eval(&ode.rcont, &geom, t + 1e-6, &mut b);
            (b[0] - a[0]) / 2e-6
        };
        assert!((slope(&mut ode, 0.0) - ode.k[0][0]).abs() < 1e-8);
        assert!((slope(&mut ode, h) - ode.k[6][0]).abs() < 1e-8);
        let mid_err = |h: f64| {
            let (ode, _) = one_step(&Exp, 1.0, h);
            let mut y = [0.0];
            dense_eval(&ode.rcont, &StepGeom { t_old: 0.0, h }, 0.5 * h, &mut y);
            (y[0] - (0.5 * h).exp()).abs()
        };
        let ratio = mid_err(0.2) / mid_err(0.1);
        // Local error of a 4th-order interpolant is O(h^5): ratio 32, +-25 % for higher terms.
        assert!((24.0..40.0).contains(&ratio), "ratio {ratio}");
    }

    /// The aimed retry stays past the predicted crossing, shorter than the trial, and within the
    /// overshoot cap.
    #[test]
    fn aimed_retry_brackets_the_predicted_crossing() {
        let h = aimed_retry(1.0, 0.5, 1e4, 1.2).unwrap();
        assert!(h > 0.2 && h < 0.5);
        assert!(h <= 0.2 * (1.0 + AIM_MAX_OVERSHOOT) + 1e-15);
        // Small error: the cap at half the trial's overshoot applies.
        let h = aimed_retry(0.0, 1.0, 1.0 + 1e-9, 0.999).unwrap();
        assert!(h < 1.0 && h > 0.999);
        assert!(aimed_retry(0.0, 1.0, 10.0, 0.0).is_none());
        assert!(aimed_retry(0.0, 1.0, 10.0, 1.0).is_none());
    }

    /// Illinois on the dense output of a step of y' = y (g = y - 1.1, root at ln 1.1) converges
    /// to the bracket tolerance, with few evaluations.
    #[test]
    fn root_finder_converges_fast() {
        struct Level;
        impl OdeSystem for Level {
            fn dimension(&self) -> usize {
                1
            }
            fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
                d[0] = y[0];
            }
            fn event_count(&self) -> usize {
                1
            }
            fn events(&self, _t: f64, y: &[f64], g: &mut [f64]) {
                g[0] = y[0] - 1.1;
            }
        }
        let h = 0.2;
        let (mut ode, _) = one_step(&Level, 1.0, h);
        ode.g_tmp.resize(1, 0.0);
        let geom = StepGeom { t_old: 0.0, h };
        let mut stats = Stats::default();
        let fb = ode.y_new[0] - 1.1;
        let te = ode
            .locate(&Level, &geom, 0, -1, 0.0, -0.1, h, fb, &mut stats)
            .unwrap();
        // Exact root of the interpolant ~ ln 1.1 to the interpolation error (~1e-8 at h = 0.2).
        assert!((te - 1.1f64.ln()).abs() < 1e-7, "te = {te}");
        let mut y = [0.0];
        dense_eval(&ode.rcont, &geom, te, &mut y);
        // te is on the new side and within the bracket tolerance 1e-12 h of the root:
        // |g| <= |dg/dt| x 2e-13 ~ 2e-13.
        assert!(
            y[0] - 1.1 >= 0.0 && y[0] - 1.1 < 1e-12,
            "g = {}",
            y[0] - 1.1
        );
        // Superlinear convergence: far fewer than the ~40 bisections to 1e-12 h.
        assert!(
            stats.event_evaluations < 15,
            "{} evaluations",
            stats.event_evaluations
        );
    }
}
