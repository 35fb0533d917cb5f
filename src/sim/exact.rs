//! Exact propagation of a modal truncation while every tooth pair is in contact (issue 11).
//!
//! In contact (every mesh above +b, or below -b on the back flank) with a constant mesh
//! stiffness, the dead zone's correction g_j = k_j (f_b(p_j) - p_j) is the constant -+ k_j b_j,
//! and the truncated model of src/sim/truncation.rs is linear and time-invariant with periodic
//! inputs (static load, STE, eccentricities, periodic forces):
//!
//! ```text
//!   s' = A s + f(t) - sum_j b_j g_j,   s = [q, q'],  A = [[0, I], [-Lambda, -D]]
//!   p_j = w_j.Phi q + p_known,j(t) - sum_k A_jk g_k                (residual flexibility)
//! ```
//!
//! Its solution is known in closed form. In the eigenvectors of the scaled state matrix
//! (u = T s, T = diag(w_i, 1): entries of order w, not w^2, so the eigenvectors of a lightly
//! damped model are well conditioned), A_s = V diag(lambda) V^-1, c = V^-1 u:
//!
//! ```text
//!   c(t) = c_inf + d(t0) exp(lambda (t - t0)) + sum_h S_h exp(i w_h t),
//!   c_inf = beta g / lambda (beta = V^-1 T b),  S_h = V^-1 T B_h / (i w_h - lambda)
//! ```
//!
//! so p, p' and the mesh force at any instant cost O(r) per mesh, and no step size exists: the
//! highest kept mode costs no more than the lowest, which is why every mode a mesh reaches can
//! be kept (`--participation 0`) at the price of the six strongest. Contact losses (p crossing
//! +b downward, -b upward) are looked for on a grid no coarser than half the integrator's
//! largest step (a fifth of the shortest excitation period) and the uniform output samples,
//! and located on the closed form (regula falsi, Illinois, to 1e-13 of the grid interval).
//! While any mesh is inside its backlash the state is handed to the Dormand-Prince
//! integrator on the same truncated model (src/sim/ode.rs), which stops at the event that
//! brings every mesh back into contact; the state is projected back there. The non-linear
//! mesh force is therefore exact: closed form in contact, the reference integrator in the gap.
//!
//! Not covered (the caller falls back to the integrator everywhere): a time-varying mesh
//! stiffness (in contact the system is then parametrically excited, not time-invariant),
//! bearings in radial clearance (refused by the truncation anyway), models without a mesh.

use faer::linalg::solvers::DenseSolveCore;
use faer::Mat;
use num_complex::Complex64;

use super::model::{GearedSystem, MAX_TRUNCATED_MESHES};
use super::ode::{Dopri5, OdeError, Sample, SampleKind, Stats, Tolerances};
use crate::error::ModelError;
use crate::linalg::real_eigen;

type C = Complex64;

/// The observer of [`ContactPropagator::period`]: (t, kind, p, p', F), per-mesh slices.
pub type MeshObserver<'a> = dyn FnMut(f64, SampleKind, &[f64], &[f64], &[f64]) + 'a;

/// Contact piece of the dead zone: 2 drive flank (p > b), 0 back flank (p < -b), 1 gap.
const DRIVE: u8 = 2;
const BACK: u8 = 0;
const GAP: u8 = 1;

/// One known periodic input (static load: w = 0) and its steady response.
struct Term {
    /// Frequency (rad/s).
    omega: f64,
    /// Complex amplitude of the response in the eigen-coordinates c.
    coeff: Vec<C>,
    /// Complex amplitude of p_j (m) and of p_j' (m/s) per mesh.
    p: Vec<C>,
    dp: Vec<C>,
    /// Complex amplitude of p_j'' (m/s^2).
    ddp: Vec<C>,
}

/// Closed-form propagator of a truncated [`GearedSystem`] in contact (see the module doc).
pub struct ContactPropagator {
    /// State dimension 2r.
    dim: usize,
    /// Eigenvalues of A (1/s).
    lambda: Vec<C>,
    /// Eigenvectors V of the scaled A_s (row-major dim x dim) and V^-1.
    vectors: Vec<C>,
    inverse: Vec<C>,
    /// T: u = T s.
    scale: Vec<f64>,
    /// Per mesh: p's modal part w.Phi q = Re(lq . d), p' = Re(lv . d), lv = lq lambda.
    lq: Vec<Vec<C>>,
    lv: Vec<Vec<C>>,
    /// Per mesh: p'' = Re(la . d) + ..., la = lv lambda.
    la: Vec<Vec<C>>,
    /// Per mesh: beta_j = V^-1 T b_j (its input g_j enters as -beta_j g_j).
    beta: Vec<Vec<C>>,
    terms: Vec<Term>,
    /// A_jk (m/N), row-major m x m.
    flexibility: Vec<f64>,
    stiffness: Vec<f64>,
    damping: Vec<f64>,
    half_backlash: Vec<f64>,
}

/// The grid interval holding the largest (or smallest) local extremum of F_j seen so far in a
/// contact interval: F there, and d and z at its left end.
struct Extremum {
    value: f64,
    t: f64,
    d: Vec<C>,
    z: Vec<C>,
}

/// Where a run stands at some instant.
#[derive(Debug, Clone)]
pub enum Phase {
    /// Every mesh in contact: c(t) = c_inf(pieces) + exp(lambda (t - t_ref)) d + sum S z(t).
    Contact {
        t: f64,
        d: Vec<C>,
        pieces: [u8; MAX_TRUNCATED_MESHES],
    },
    /// Some mesh in its backlash: the state [q, q'] at t, integrated.
    Gap {
        t: f64,
        y: Vec<f64>,
        pieces: [u8; MAX_TRUNCATED_MESHES],
    },
}

/// The constant loads of a combination of contact pieces.
struct PieceLoad {
    /// c_inf.
    c_inf: Vec<C>,
    /// p_j's constant part Re(lq . c_inf) - sum_k A_jk g_k (m).
    p_const: [f64; MAX_TRUNCATED_MESHES],
}

fn piece_of(p: f64, b: f64) -> u8 {
    if p > b || b == 0.0 {
        DRIVE
    } else if p < -b {
        BACK
    } else {
        GAP
    }
}

fn re_dot(a: &[C], b: &[C]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.re * y.re - x.im * y.im)
        .sum()
}

impl ContactPropagator {
    /// The propagator of `sys`, or None when `sys` is not a truncated model whose contact
    /// phases are time-invariant (see the module doc).
    pub fn new(sys: &GearedSystem) -> Result<Option<Self>, ModelError> {
        let Some(res) = &sys.residual else {
            return Ok(None);
        };
        let m = sys.meshes.len();
        if m == 0
            || !sys.clearances.is_empty()
            || sys
                .meshes
                .iter()
                .any(|mm| !mm.stiffness_variation_n_per_m.is_empty())
        {
            return Ok(None);
        }
        let r = sys.n;
        let dim = 2 * r;
        let (kacc, dacc) = (&sys.stiffness_acc, &sys.damping_acc);
        let w: Vec<f64> = (0..r).map(|i| kacc[i * r + i].sqrt()).collect();
        if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(ModelError::numerics(
                "exact contact propagation",
                format!("kept mode {i} has no positive stiffness"),
            ));
        }
        let mut scale = w.clone();
        scale.extend(std::iter::repeat(1.0).take(r));
        // A_s = T A T^-1 = [[0, W], [-K W^-1, -D]].
        let a = Mat::<f64>::from_fn(dim, dim, |i, j| match (i < r, j < r) {
            (true, true) => 0.0,
            (true, false) => {
                if j - r == i {
                    w[i]
                } else {
                    0.0
                }
            }
            (false, true) => -kacc[(i - r) * r + j] / w[j],
            (false, false) => -dacc[(i - r) * r + (j - r)],
        });
        let (lambda, v) = real_eigen(&a)?;
        let vinv = v.partial_piv_lu().inverse();
        let vectors: Vec<C> = (0..dim * dim).map(|k| v[(k / dim, k % dim)]).collect();
        let inverse: Vec<C> = (0..dim * dim).map(|k| vinv[(k / dim, k % dim)]).collect();
        // V V^-1 x = x to 1e-8 for a fixed x (O(dim^2), not the O(dim^3) of the whole
        // product): otherwise A_s is (nearly) defective and the closed form is not to be
        // trusted.
        let x: Vec<f64> = (0..dim).map(|i| 1.0 + i as f64 / dim as f64).collect();
        let vx: Vec<C> = (0..dim)
            .map(|k| (0..dim).map(|i| inverse[k * dim + i] * x[i]).sum())
            .collect();
        let worst = (0..dim)
            .map(|i| {
                let back: C = (0..dim).map(|k| vectors[i * dim + k] * vx[k]).sum();
                (back - x[i]).norm() / x[i]
            })
            .fold(0.0f64, f64::max);
        if worst.is_nan() || worst >= 1e-8 {
            return Err(ModelError::numerics(
                "exact contact propagation",
                format!("the eigenvectors of the truncated model are ill-conditioned (|V V^-1 x - x| = {worst:.1e} |x|)"),
            ));
        }
        // V^-1 T [0; x]: a load x on the kept modes in eigen-coordinates.
        let to_eigen = |x: &[C]| -> Vec<C> {
            (0..dim)
                .map(|k| (0..r).map(|i| inverse[k * dim + r + i] * x[i]).sum())
                .collect()
        };
        let real = |x: &[f64]| -> Vec<C> { x.iter().map(|&v| C::new(v, 0.0)).collect() };
        let lq: Vec<Vec<C>> = sys
            .meshes
            .iter()
            .map(|mm| {
                (0..dim)
                    .map(|k| {
                        mm.coupling
                            .iter()
                            .map(|&(i, c)| vectors[i * dim + k] * (c / w[i]))
                            .sum()
                    })
                    .collect()
            })
            .collect();
        let times_lambda = |x: &Vec<Vec<C>>| -> Vec<Vec<C>> {
            x.iter()
                .map(|l| l.iter().zip(&lambda).map(|(a, b)| a * b).collect())
                .collect()
        };
        let lv = times_lambda(&lq);
        let la = times_lambda(&lv);
        let beta = sys
            .meshes
            .iter()
            .map(|mm| to_eigen(&real(&mm.minv_w)))
            .collect();
        let stiffness: Vec<f64> = sys
            .meshes
            .iter()
            .map(|mm| mm.force.law.stiffness_n_per_m())
            .collect();
        let damping: Vec<f64> = sys
            .meshes
            .iter()
            .map(|mm| mm.force.damping_n_s_per_m)
            .collect();
        let flex = &res.flexibility;
        let term = |omega: f64, load: Vec<C>, extra_p: Vec<C>| -> Term {
            let g = to_eigen(&load);
            let iw = C::new(0.0, omega);
            let coeff: Vec<C> = g.iter().zip(&lambda).map(|(g, l)| g / (iw - l)).collect();
            let p: Vec<C> = (0..m)
                .map(|j| lq_dot(&lq, j, &coeff) + extra_p[j])
                .collect();
            let dp: Vec<C> = p.iter().map(|v| iw * v).collect();
            let ddp = dp.iter().map(|v| iw * v).collect();
            Term {
                omega,
                coeff,
                p,
                dp,
                ddp,
            }
        };
        let mut terms = vec![term(
            0.0,
            real(&sys.static_acc),
            res.static_p.iter().map(|&v| C::new(v, 0.0)).collect(),
        )];
        for (f, fp) in sys.forces.iter().zip(&res.force_p) {
            let load = f.minv_col.iter().map(|&c| f.amplitude * c).collect();
            let extra = (0..m).map(|j| f.amplitude * fp[j]).collect();
            terms.push(term(f.omega_rad_s, load, extra));
        }
        for (jm, mm) in sys.meshes.iter().enumerate() {
            // A kinematic excitation e = Re(X exp(i w t)) of mesh jm enters the modes as
            // -w (k e + c e') and p_j as delta_j,jm X - A_j,jm (k + i w c) X.
            let mut inputs: Vec<(f64, C)> = mm
                .ste_m
                .iter()
                .enumerate()
                .map(|(h, e)| ((h + 1) as f64 * mm.mesh_rad_s, -e))
                .collect();
            inputs.extend(mm.eccentricities.iter().copied());
            for (omega, x) in inputs {
                let z = C::new(stiffness[jm], omega * damping[jm]) * x;
                let load = mm.minv_w.iter().map(|&c| -z * c).collect();
                let extra = (0..m)
                    .map(|j| if j == jm { x } else { C::new(0.0, 0.0) } - flex[j * m + jm] * z)
                    .collect();
                terms.push(term(omega, load, extra));
            }
        }
        let prop = ContactPropagator {
            dim,
            lambda,
            vectors,
            inverse,
            scale,
            lq,
            lv,
            la,
            beta,
            damping,
            terms,
            flexibility: flex.clone(),
            half_backlash: sys
                .meshes
                .iter()
                .map(|mm| mm.force.law.half_backlash_m())
                .collect(),
            stiffness,
        };
        if prop
            .lambda
            .iter()
            .chain(prop.terms.iter().flat_map(|t| t.coeff.iter().chain(&t.p)))
            .any(|v| !(v.re.is_finite() && v.im.is_finite()))
        {
            return Err(ModelError::numerics(
                "exact contact propagation",
                "non-finite eigenvalue or steady response",
            ));
        }
        Ok(Some(prop))
    }

    fn mesh_count(&self) -> usize {
        self.lq.len()
    }

    /// c_inf and the constant part of p of a combination of contact pieces.
    fn load(&self, pieces: &[u8; MAX_TRUNCATED_MESHES]) -> PieceLoad {
        let m = self.mesh_count();
        let mut g = [0.0; MAX_TRUNCATED_MESHES];
        for j in 0..m {
            let kb = self.stiffness[j] * self.half_backlash[j];
            g[j] = if pieces[j] == BACK { kb } else { -kb };
        }
        let c_inf: Vec<C> = (0..self.dim)
            .map(|k| (0..m).map(|j| self.beta[j][k] * g[j]).sum::<C>() / self.lambda[k])
            .collect();
        let mut p_const = [0.0; MAX_TRUNCATED_MESHES];
        for (j, pc) in p_const.iter_mut().enumerate().take(m) {
            *pc = re_dot(&self.lq[j], &c_inf)
                - (0..m)
                    .map(|k| self.flexibility[j * m + k] * g[k])
                    .sum::<f64>();
        }
        PieceLoad { c_inf, p_const }
    }

    /// e^{i w t} of every term.
    fn phasors(&self, t: f64) -> Vec<C> {
        self.terms
            .iter()
            .map(|term| C::from_polar(1.0, term.omega * t))
            .collect()
    }

    /// p and p' of every mesh from d and the term phasors z at one instant.
    fn eval(&self, d: &[C], z: &[C], load: &PieceLoad, p: &mut [f64], dp: &mut [f64]) {
        for j in 0..self.mesh_count() {
            let mut pj = re_dot(&self.lq[j], d) + load.p_const[j];
            let mut dpj = re_dot(&self.lv[j], d);
            for (term, zt) in self.terms.iter().zip(z) {
                pj += term.p[j].re * zt.re - term.p[j].im * zt.im;
                dpj += term.dp[j].re * zt.re - term.dp[j].im * zt.im;
            }
            p[j] = pj;
            dp[j] = dpj;
        }
    }

    /// dF_j/dt = k_j p_j' + c_j p_j'' of every mesh in contact (constant stiffness).
    fn force_rate(&self, d: &[C], z: &[C], dp: &[f64], out: &mut [f64]) {
        for j in 0..self.mesh_count() {
            let mut ddp = re_dot(&self.la[j], d);
            for (term, zt) in self.terms.iter().zip(z) {
                ddp += term.ddp[j].re * zt.re - term.ddp[j].im * zt.im;
            }
            out[j] = self.stiffness[j] * dp[j] + self.damping[j] * ddp;
        }
    }

    /// d and z moved on by `tau` (s).
    fn shift(&self, d: &[C], z: &[C], tau: f64, out_d: &mut [C], out_z: &mut [C]) {
        for k in 0..self.dim {
            out_d[k] = d[k] * (self.lambda[k] * tau).exp();
        }
        for (k, term) in self.terms.iter().enumerate() {
            out_z[k] = z[k] * C::from_polar(1.0, term.omega * tau);
        }
    }

    /// Locates the extremum of F_j held by `ext` (dF/dt = 0 inside its grid interval of
    /// length `dt`, regula falsi on dF/dt) and reports it as a step sample: the extremes of
    /// the mesh force are those of the solution, not of the grid.
    fn report_extremum(
        &self,
        ext: &Extremum,
        j: usize,
        load: &PieceLoad,
        dt: f64,
        sys: &GearedSystem,
        sample: &mut MeshObserver<'_>,
    ) {
        let m = self.mesh_count();
        let mut bd = ext.d.clone();
        let mut bz = ext.z.clone();
        let (mut p, mut dp, mut fr) = (
            [0.0; MAX_TRUNCATED_MESHES],
            [0.0; MAX_TRUNCATED_MESHES],
            [0.0; MAX_TRUNCATED_MESHES],
        );
        let mut rate = |tau: f64, bd: &mut [C], bz: &mut [C]| -> f64 {
            self.shift(&ext.d, &ext.z, tau, bd, bz);
            self.eval(bd, bz, load, &mut p[..m], &mut dp[..m]);
            self.force_rate(bd, bz, &dp[..m], &mut fr[..m]);
            fr[j]
        };
        let (a, fa) = (0.0, rate(0.0, &mut bd, &mut bz));
        let (b, fb) = (dt, rate(dt, &mut bd, &mut bz));
        if fa.signum() == fb.signum() {
            return;
        }
        // F is stationary at the root: 1e-7 dt in time is far below round-off in F.
        let (a, b) = illinois((a, fa), (b, fb), 1e-7 * dt, |c| rate(c, &mut bd, &mut bz));
        let c = 0.5 * (a + b);
        self.shift(&ext.d, &ext.z, c, &mut bd, &mut bz);
        self.eval(&bd, &bz, load, &mut p[..m], &mut dp[..m]);
        let mut f = [0.0; MAX_TRUNCATED_MESHES];
        for k in 0..m {
            f[k] = sys.meshes[k].force.force_n(p[k], dp[k], 0.0);
        }
        sample(ext.t + c, SampleKind::Step, &p[..m], &dp[..m], &f[..m]);
    }

    /// The state [q, q'] at an instant of a contact phase.
    fn state(&self, d: &[C], z: &[C], load: &PieceLoad) -> Vec<f64> {
        let c: Vec<C> = (0..self.dim)
            .map(|k| {
                load.c_inf[k]
                    + d[k]
                    + self
                        .terms
                        .iter()
                        .zip(z)
                        .map(|(term, zt)| term.coeff[k] * zt)
                        .sum::<C>()
            })
            .collect();
        (0..self.dim)
            .map(|i| re_dot(&self.vectors[i * self.dim..(i + 1) * self.dim], &c) / self.scale[i])
            .collect()
    }

    /// The state [q, q'] of `phase`.
    pub fn state_of(&self, phase: &Phase) -> Vec<f64> {
        match phase {
            Phase::Contact { t, d, pieces } => self.state(d, &self.phasors(*t), &self.load(pieces)),
            Phase::Gap { y, .. } => y.clone(),
        }
    }

    /// The phase of state `y` ([q, q'] of `sys`) at time `t`.
    pub fn phase_of(&self, sys: &GearedSystem, t: f64, y: &[f64]) -> Phase {
        let m = self.mesh_count();
        let mut p = [0.0; MAX_TRUNCATED_MESHES];
        let mut dp = [0.0; MAX_TRUNCATED_MESHES];
        sys.mesh_states(y, t, &mut p[..m], &mut dp[..m], false);
        let mut pieces = [DRIVE; MAX_TRUNCATED_MESHES];
        for j in 0..m {
            pieces[j] = piece_of(p[j], self.half_backlash[j]);
        }
        if pieces[..m].contains(&GAP) {
            Phase::Gap {
                t,
                y: y.to_vec(),
                pieces,
            }
        } else {
            self.project(t, y, pieces)
        }
    }

    fn project(&self, t: f64, y: &[f64], pieces: [u8; MAX_TRUNCATED_MESHES]) -> Phase {
        let dim = self.dim;
        let load = self.load(&pieces);
        let z = self.phasors(t);
        let u: Vec<f64> = y.iter().zip(&self.scale).map(|(a, s)| a * s).collect();
        let d = (0..dim)
            .map(|k| {
                let c: C = (0..dim).map(|i| self.inverse[k * dim + i] * u[i]).sum();
                c - load.c_inf[k]
                    - self
                        .terms
                        .iter()
                        .zip(&z)
                        .map(|(term, zt)| term.coeff[k] * zt)
                        .sum::<C>()
            })
            .collect();
        Phase::Contact { t, d, pieces }
    }

    /// Mesh `j` has left its contact piece at p (drive flank: p <= b; back flank: p >= -b).
    fn left(&self, j: usize, piece: u8, p: f64) -> bool {
        let b = self.half_backlash[j];
        b > 0.0 && ((piece == DRIVE && p <= b) || (piece == BACK && p >= -b))
    }

    /// One fundamental period from `phase` at t0 to t1 with `spp` uniform outputs, calling
    /// `sample(t, kind, p, p', F)` (per-mesh slices) at every output, grid point, event and
    /// integrator step in the gap, in increasing t. `tol` and `h_next` are the integrator's
    /// for the gap intervals; `stats` adds its work plus one step per closed-form contact
    /// interval.
    #[allow(clippy::too_many_arguments)]
    pub fn period(
        &self,
        sys: &GearedSystem,
        tol: &Tolerances,
        mut phase: Phase,
        (t0, t1): (f64, f64),
        spp: usize,
        h_next: &mut Option<f64>,
        stats: &mut Stats,
        sample: &mut MeshObserver<'_>,
    ) -> Result<Phase, OdeError> {
        let m = self.mesh_count();
        let period = t1 - t0;
        // Grid: the outputs, subdivided so that no interval exceeds half the integrator's
        // largest step (contact changes are looked for at least as finely as it does).
        let sub = ((period / spp as f64) / (0.5 * tol.max_step_s))
            .ceil()
            .max(1.0) as usize;
        let nt = spp * sub;
        let grid = |i: usize| {
            if i == nt {
                t1
            } else {
                t0 + i as f64 * period / nt as f64
            }
        };
        let dt = period / nt as f64;
        let step_d: Vec<C> = self.lambda.iter().map(|l| (l * dt).exp()).collect();
        let step_z: Vec<C> = self
            .terms
            .iter()
            .map(|term| C::from_polar(1.0, term.omega * dt))
            .collect();
        let mut f = [0.0; MAX_TRUNCATED_MESHES];
        let force = |p: &[f64], dp: &[f64], f: &mut [f64; MAX_TRUNCATED_MESHES]| {
            for j in 0..m {
                f[j] = sys.meshes[j].force.force_n(p[j], dp[j], 0.0);
            }
        };
        let mut i = 0usize;
        loop {
            match phase {
                Phase::Contact {
                    t: t_ref,
                    d: d_ref,
                    mut pieces,
                } => {
                    stats.accepted_steps += 1;
                    let load = self.load(&pieces);
                    let ti = grid(i);
                    let mut d: Vec<C> = if ti == t_ref {
                        d_ref
                    } else {
                        d_ref
                            .iter()
                            .zip(&self.lambda)
                            .map(|(dk, l)| dk * (l * (ti - t_ref)).exp())
                            .collect()
                    };
                    let mut z = self.phasors(ti);
                    let mut p = [0.0; MAX_TRUNCATED_MESHES];
                    let mut dp = [0.0; MAX_TRUNCATED_MESHES];
                    let mut fr = [0.0; MAX_TRUNCATED_MESHES];
                    self.eval(&d, &z, &load, &mut p[..m], &mut dp[..m]);
                    self.force_rate(&d, &z, &dp[..m], &mut fr[..m]);
                    force(&p, &dp, &mut f);
                    let mut d_next = d.clone();
                    let mut z_next = z.clone();
                    let mut pn = [0.0; MAX_TRUNCATED_MESHES];
                    let mut dpn = [0.0; MAX_TRUNCATED_MESHES];
                    let mut frn = [0.0; MAX_TRUNCATED_MESHES];
                    let mut f_next = [0.0; MAX_TRUNCATED_MESHES];
                    // Per mesh: the largest local maximum and smallest local minimum of F
                    // bracketed by the grid in this contact interval.
                    let mut highs: Vec<Option<Extremum>> = (0..m).map(|_| None).collect();
                    let mut lows: Vec<Option<Extremum>> = (0..m).map(|_| None).collect();
                    let extremes =
                        |highs: &[Option<Extremum>],
                         lows: &[Option<Extremum>],
                         sample: &mut MeshObserver<'_>| {
                            for j in 0..m {
                                for ext in [&highs[j], &lows[j]].into_iter().flatten() {
                                    self.report_extremum(ext, j, &load, dt, sys, sample);
                                }
                            }
                        };
                    loop {
                        let kind = if i % sub == 0 && i < nt {
                            SampleKind::Output
                        } else {
                            SampleKind::Step
                        };
                        sample(grid(i), kind, &p[..m], &dp[..m], &f[..m]);
                        if i == nt {
                            extremes(&highs, &lows, sample);
                            return Ok(Phase::Contact { t: t1, d, pieces });
                        }
                        for k in 0..self.dim {
                            d_next[k] = d[k] * step_d[k];
                        }
                        for k in 0..z.len() {
                            z_next[k] = z[k] * step_z[k];
                        }
                        self.eval(&d_next, &z_next, &load, &mut pn[..m], &mut dpn[..m]);
                        if (0..m).any(|j| self.left(j, pieces[j], pn[j])) {
                            let (tau, j) = self.locate(&d, &z, &load, &pieces, &p, &pn, dt);
                            let te = grid(i) + tau;
                            let de: Vec<C> = d
                                .iter()
                                .zip(&self.lambda)
                                .map(|(dk, l)| dk * (l * tau).exp())
                                .collect();
                            let ze: Vec<C> = z
                                .iter()
                                .zip(&self.terms)
                                .map(|(zk, term)| zk * C::from_polar(1.0, term.omega * tau))
                                .collect();
                            let (mut pe, mut dpe) =
                                ([0.0; MAX_TRUNCATED_MESHES], [0.0; MAX_TRUNCATED_MESHES]);
                            self.eval(&de, &ze, &load, &mut pe[..m], &mut dpe[..m]);
                            let y = self.state(&de, &ze, &load);
                            extremes(&highs, &lows, sample);
                            stats.events += 1;
                            pieces[j] = GAP;
                            force(&pe, &dpe, &mut f);
                            sample(te, SampleKind::Event(j), &pe[..m], &dpe[..m], &f[..m]);
                            phase = Phase::Gap { t: te, y, pieces };
                            i += 1;
                            break;
                        }
                        self.force_rate(&d_next, &z_next, &dpn[..m], &mut frn[..m]);
                        force(&pn, &dpn, &mut f_next);
                        for j in 0..m {
                            let keep = |slot: &mut Option<Extremum>, value: f64, higher: bool| {
                                let better = slot.as_ref().map_or(true, |e| {
                                    if higher {
                                        value > e.value
                                    } else {
                                        value < e.value
                                    }
                                });
                                if better {
                                    *slot = Some(Extremum {
                                        value,
                                        t: grid(i),
                                        d: d.clone(),
                                        z: z.clone(),
                                    });
                                }
                            };
                            if fr[j] > 0.0 && frn[j] <= 0.0 {
                                keep(&mut highs[j], f[j].max(f_next[j]), true);
                            } else if fr[j] < 0.0 && frn[j] >= 0.0 {
                                keep(&mut lows[j], f[j].min(f_next[j]), false);
                            }
                        }
                        std::mem::swap(&mut d, &mut d_next);
                        std::mem::swap(&mut z, &mut z_next);
                        p = pn;
                        dp = dpn;
                        fr = frn;
                        f = f_next;
                        i += 1;
                    }
                }
                Phase::Gap { t, y, mut pieces } => {
                    let outputs: Vec<f64> = (i..nt)
                        .filter(|k| k % sub == 0)
                        .map(grid)
                        .filter(|&to| to >= t)
                        .collect();
                    let mut tol = tol.clone();
                    tol.initial_step_s = *h_next;
                    let mut solver = Dopri5::new(sys.n * 2, tol);
                    let (mut p, mut dp) =
                        ([0.0; MAX_TRUNCATED_MESHES], [0.0; MAX_TRUNCATED_MESHES]);
                    let (st, t_stop) = solver.integrate_until(
                        sys,
                        t,
                        &y,
                        t1,
                        &outputs,
                        &mut |s: Sample<'_>| {
                            if s.kind == SampleKind::Initial {
                                // Reported already: the event that began the gap, or the
                                // period start (as its first output).
                                return false;
                            }
                            sys.mesh_states(s.y, s.t, &mut p[..m], &mut dp[..m], true);
                            if let SampleKind::Event(e) = s.kind {
                                let (j, offset) = sys.events[e];
                                // The side after the crossing, from its direction.
                                pieces[j] = match (offset > 0.0, dp[j] > 0.0) {
                                    (true, true) => DRIVE,
                                    (false, false) => BACK,
                                    _ => GAP,
                                };
                            }
                            force(&p, &dp, &mut f);
                            sample(s.t, s.kind, &p[..m], &dp[..m], &f[..m]);
                            matches!(s.kind, SampleKind::Event(_)) && !pieces[..m].contains(&GAP)
                        },
                    )?;
                    stats.add(&st);
                    let h = solver.suggested_step_s();
                    *h_next = (h.is_finite() && h > 0.0).then_some(h);
                    if t_stop < t1 {
                        phase = self.project(t_stop, solver.state(), pieces);
                        while i <= nt && grid(i) <= t_stop {
                            i += 1;
                        }
                        if i > nt {
                            return Ok(phase);
                        }
                    } else {
                        return Ok(Phase::Gap {
                            t: t1,
                            y: solver.state().to_vec(),
                            pieces,
                        });
                    }
                }
            }
        }
    }

    /// The first contact loss in (0, dt] after a grid point (d, z: state there; p, pn: p at
    /// both ends): (tau, mesh), located by regula falsi (Illinois) to 1e-13 dt.
    #[allow(clippy::too_many_arguments)]
    fn locate(
        &self,
        d: &[C],
        z: &[C],
        load: &PieceLoad,
        pieces: &[u8; MAX_TRUNCATED_MESHES],
        p: &[f64],
        pn: &[f64],
        dt: f64,
    ) -> (f64, usize) {
        let m = self.mesh_count();
        let mut buf_d = d.to_vec();
        let mut buf_z = z.to_vec();
        let mut pb = [0.0; MAX_TRUNCATED_MESHES];
        let mut dpb = [0.0; MAX_TRUNCATED_MESHES];
        let mut at = |tau: f64, j: usize| -> f64 {
            for k in 0..self.dim {
                buf_d[k] = d[k] * (self.lambda[k] * tau).exp();
            }
            for (k, term) in self.terms.iter().enumerate() {
                buf_z[k] = z[k] * C::from_polar(1.0, term.omega * tau);
            }
            self.eval(&buf_d, &buf_z, load, &mut pb[..m], &mut dpb[..m]);
            pb[j]
        };
        let mut best: Option<(f64, usize)> = None;
        for j in 0..m {
            if !self.left(j, pieces[j], pn[j]) {
                continue;
            }
            let offset = if pieces[j] == BACK {
                -self.half_backlash[j]
            } else {
                self.half_backlash[j]
            };
            let (_, b) = illinois(
                (0.0, p[j] - offset),
                (dt, pn[j] - offset),
                1e-13 * dt,
                |c| at(c, j) - offset,
            );
            // The end on the new side: the state handed on is across the surface (or on it).
            if best.map_or(true, |(t, _)| b < t) {
                best = Some((b, j));
            }
        }
        best.unwrap_or((dt, 0))
    }
}

fn lq_dot(lq: &[Vec<C>], j: usize, c: &[C]) -> C {
    lq[j].iter().zip(c).map(|(a, b)| a * b).sum()
}

/// Regula falsi with the Illinois modification for the sign change of `f` between `a` and
/// `b` (values of opposite signs, a < b), to a bracket no wider than `width` (or an exact
/// zero): the final bracket (a, b), b on the side of the original b.
fn illinois(
    (mut a, mut fa): (f64, f64),
    (mut b, mut fb): (f64, f64),
    width: f64,
    mut f: impl FnMut(f64) -> f64,
) -> (f64, f64) {
    let mut side = 0i8;
    for _ in 0..100 {
        if b - a <= width || fb == 0.0 {
            break;
        }
        let c = (a * fb - b * fa) / (fb - fa);
        let c = if c > a && c < b { c } else { 0.5 * (a + b) };
        let fc = f(c);
        if fc == 0.0 {
            return (c, c);
        }
        if (fc > 0.0) == (fa > 0.0) {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        } else {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
    }
    (a, b)
}
