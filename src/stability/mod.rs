//! Stability of a periodic solution of the geared system: Floquet multipliers of the full
//! linearised model about the harmonic-balance orbit.
//!
//! The perturbation dx of a periodic solution obeys the linear time-periodic system
//!
//! ```text
//!   M dx'' + (C + Omega G + C_h + C_mesh) dx' + (K + K_mesh) dx + sum_j w_j gamma_j(t) w_j^T dx = 0
//!   gamma_j(t) = dg_j/dp (p_j(t))    (-k_j while mesh j is inside its backlash, 0 in contact)
//! ```
//!
//! about the orbit p_j(t) of the harmonic balance, with the loss factor as the per-mode
//! equivalent viscous damping C_h (a time-domain model is needed; the same form `gearsim
//! simulate` uses by default). It is written on the reduced model of [`crate::reduced`]
//! (kept elastic modes plus static correction: bearing, shaft and gear-body modes all take
//! part, not only the mesh coordinates) in the scaled first-order state
//! z = [S q, q'], S = diag(sqrt(K_r,ii)), whose entries are all of the order of the
//! frequencies (so the matrix exponentials need few squarings):
//!
//! ```text
//!   A_0 = [[0, S], [-M_r^-1 K_r S^-1, -M_r^-1 (C_r + Omega G_r)]],
//!   channel j: input b_j = [0, -M_r^-1 w_r,j], displacement c_j = [S^-1 w_r,j, 0], velocity [0, w_r,j]
//! ```
//!
//! gamma_j(t) is piecewise constant: it jumps where p_j(t) crosses a kink of the law (the
//! gap edges +-b_j), located on the truncated Fourier series of the orbit to round-off.
//! `floquet` gives the multipliers from the monodromy matrix (the default) or by Hill's
//! method. Rigid-body modes are outside the reduced model: they decouple exactly (no mesh,
//! bearing or damper sees them) and would only add the trivial multiplier 1.
//!
//! Verdict: stable when no multiplier lies outside the unit circle (|mu| <= 1 + 1e-7, the
//! margin against round-off; a neutral multiplier of an undamped mode counts as stable). Where one leaves it, its position says what happens
//! ([`CrossingKind`]): +1 a fold (saddle-node), -1 a period doubling, a complex pair a
//! Neimark-Sacker (secondary Hopf) bifurcation to quasi-periodic motion.

pub(crate) mod eigenvalues;
pub(crate) mod expm;
pub(crate) mod floquet;

use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;

use crate::hb::exact;
use crate::hb::{BearingContact, MeshContact, NonlinearElement};
use crate::linalg::RealLu;
use crate::mesh::law::MeshLaw;
use crate::reduced::ReducedModel;

/// Pieces per period of the highest stiffness harmonic in the Floquet analysis of a mesh
/// with a time-varying stiffness: with the fourth-order Magnus step the edges of a Mathieu
/// oscillator's instability region come out within 3e-6 of their closed form
/// (tests/mesh_stiffness.rs).
pub const SUBSTEPS_PER_HARMONIC: usize = 16;
pub use floquet::{Channel, PeriodicSystem, Segment};

/// Margin on |mu| against round-off in the stability verdict: a neutral multiplier (an
/// undamped mode) counts as stable.
pub const STABILITY_MARGIN: f64 = 1e-7;

/// Errors of the stability analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StabilityError {
    /// Inconsistent input (dimensions, non-finite values).
    #[error("stability analysis: {0}")]
    Input(String),
    /// A factorisation, exponential or eigen-solution failed.
    #[error("stability analysis: {0}")]
    Numerics(&'static str),
}

/// How the multipliers are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub enum FloquetMethod {
    /// Eigenvalues of the monodromy matrix (piecewise exponentials): exact for the
    /// piecewise-constant linearisation, the default.
    #[default]
    Monodromy,
    /// Hill's method with this many harmonics of the perturbation.
    Hill(usize),
}

/// Where a multiplier leaves the unit circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum CrossingKind {
    /// Through +1: a fold (saddle-node) of the periodic solution.
    Fold,
    /// Through -1: a period doubling.
    PeriodDoubling,
    /// A complex pair: a Neimark-Sacker (secondary Hopf) bifurcation.
    NeimarkSacker,
}

impl CrossingKind {
    /// The kind of a multiplier on (or near) the unit circle: real (|Im| <= 1e-6 |mu|)
    /// positive is a fold, real negative a period doubling, complex a Neimark-Sacker pair.
    pub fn of(mu: Complex64) -> Self {
        if mu.im.abs() <= 1e-6 * mu.norm() {
            if mu.re > 0.0 {
                CrossingKind::Fold
            } else {
                CrossingKind::PeriodDoubling
            }
        } else {
            CrossingKind::NeimarkSacker
        }
    }

    /// Lower-case name used in files.
    pub fn name(self) -> &'static str {
        match self {
            CrossingKind::Fold => "fold",
            CrossingKind::PeriodDoubling => "period_doubling",
            CrossingKind::NeimarkSacker => "neimark_sacker",
        }
    }
}

/// Floquet multipliers of one periodic solution and the verdict.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Floquet {
    /// Multipliers, largest modulus first.
    #[serde(skip)]
    pub multipliers: Vec<Complex64>,
    /// Largest |mu|.
    pub max_modulus: f64,
    /// The multiplier of largest modulus.
    #[serde(skip)]
    pub critical: Complex64,
    /// Every |mu| <= 1 + [`STABILITY_MARGIN`].
    pub stable: bool,
}

impl Floquet {
    /// Sorts `multipliers` and judges them.
    pub fn from_multipliers(multipliers: Vec<Complex64>) -> Self {
        // Each modulus once (a square root each), not twice per comparison; the same stable
        // sort on the same values, so the same order.
        let mut by_modulus: Vec<(f64, Complex64)> =
            multipliers.into_iter().map(|mu| (mu.norm(), mu)).collect();
        by_modulus.sort_by(|a, b| b.0.total_cmp(&a.0));
        let multipliers: Vec<Complex64> = by_modulus.into_iter().map(|(_, mu)| mu).collect();
        let critical = multipliers
            .first()
            .copied()
            .unwrap_or(Complex64::new(0.0, 0.0));
        let max_modulus = critical.norm();
        Floquet {
            multipliers,
            max_modulus,
            critical,
            stable: max_modulus <= 1.0 + STABILITY_MARGIN,
        }
    }

    /// Kind of the critical multiplier's position.
    pub fn crossing(&self) -> CrossingKind {
        CrossingKind::of(self.critical)
    }

    /// The multiplier nearest to `target` (None if there are none: a verdict read back
    /// without its multipliers). At a bifurcation, with `target` where its kind puts the
    /// crossing multiplier on the unit circle, this is the multiplier that crosses there,
    /// which need not be the largest: an undamped mode keeps a pair on the circle at every
    /// speed, and a fold on an unstable stretch has another multiplier outside it already.
    pub fn nearest(&self, target: Complex64) -> Option<Complex64> {
        self.multipliers
            .iter()
            .copied()
            .min_by(|a, b| (a - target).norm().total_cmp(&(b - target).norm()))
    }
}

/// Appends to `out` the phases (rad, in [0, 2 pi)) where the orbit (x, y) with two-sided
/// series `orbit` crosses the circle r = `clearance` (m): the sign changes of r^2 - c^2 on
/// `samples` uniform samples, each refined by bisection to round-off.
fn contact_changes(
    orbit: &[Vec<Complex64>; 2],
    clearance: f64,
    samples: usize,
    out: &mut Vec<f64>,
) {
    let f = |theta: f64| {
        let (x, y) = (
            exact::value(&orbit[0], theta),
            exact::value(&orbit[1], theta),
        );
        x * x + y * y - clearance * clearance
    };
    let step = 2.0 * std::f64::consts::PI / samples as f64;
    let mut fa = f(0.0);
    for s in 0..samples {
        let (a, b) = (s as f64 * step, (s + 1) as f64 * step);
        let fb = f(b);
        if fa == 0.0 {
            out.push(a);
        } else if fa * fb < 0.0 {
            let (mut lo, mut hi, mut flo) = (a, b, fa);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let fm = f(mid);
                if (fm < 0.0) == (flo < 0.0) {
                    lo = mid;
                    flo = fm;
                } else {
                    hi = mid;
                }
                if hi - lo <= 4.0 * f64::EPSILON * (1.0 + mid) {
                    break;
                }
            }
            out.push(0.5 * (lo + hi));
        }
        fa = fb;
    }
}

/// The reduced model in the first-order form of the module doc, built once per sweep.
#[derive(Debug, Clone)]
pub struct StabilityModel {
    reduced: ReducedModel,
    /// M_r^-1 (r x r).
    mass_inverse: Mat<f64>,
    /// M_r^-1 K_r, M_r^-1 C_r and M_r^-1 G_r (per unit reference spin).
    stiffness_acc: Mat<f64>,
    damping_acc: Mat<f64>,
    gyroscopic_acc: Mat<f64>,
    /// S = diag(sqrt(K_r,ii)).
    scale: Vec<f64>,
}

impl StabilityModel {
    /// First-order form of `reduced`.
    pub fn new(reduced: ReducedModel) -> Result<Self, StabilityError> {
        let r = reduced.dimension();
        let lu = RealLu::new(&reduced.mass, "reduced mass matrix")
            .map_err(|_| StabilityError::Numerics("the reduced mass matrix is singular"))?;
        let mass_inverse = lu.inverse();
        let scale: Vec<f64> = (0..r)
            .map(|i| reduced.stiffness[(i, i)].max(0.0).sqrt())
            .collect();
        if scale.iter().any(|&s| !(s > 0.0 && s.is_finite())) {
            return Err(StabilityError::Numerics(
                "a reduced coordinate has no stiffness",
            ));
        }
        Ok(StabilityModel {
            stiffness_acc: &mass_inverse * &reduced.stiffness,
            damping_acc: &mass_inverse * &reduced.damping,
            gyroscopic_acc: &mass_inverse * &reduced.gyroscopic,
            reduced,
            mass_inverse,
            scale,
        })
    }

    /// The reduced model behind it.
    pub fn reduced(&self) -> &ReducedModel {
        &self.reduced
    }

    /// State dimension d = 2 r.
    pub fn dimension(&self) -> usize {
        2 * self.reduced.dimension()
    }

    /// The linear time-periodic system of the perturbations of the periodic solution with
    /// mesh coefficients `coeffs` (hb layout: coordinate-major, 2H+1 each, of p) at fundamental
    /// `fundamental_rad_s`, with the non-linear elements `elements` of the harmonic-balance
    /// problem (one gear mesh on each mesh coordinate: its law, damper in the gap and
    /// stiffness variation in the coefficients' layout), reference-shaft spin `spin_rad_s`.
    ///
    /// A varying stiffness makes gamma_j(t) = dg_j/dp + dk_j(t) f_b'(p_j) vary inside the
    /// segments: each is then cut into pieces of at most 1 / [`SUBSTEPS_PER_HARMONIC`] of
    /// the period of the highest stiffness harmonic, on which gamma_j is taken linear in time
    /// through its values at the two Gauss points, integrated by the fourth-order Magnus
    /// step.
    pub fn system(
        &self,
        spin_rad_s: f64,
        fundamental_rad_s: f64,
        elements: &[NonlinearElement],
        coeffs: &[f64],
    ) -> Result<PeriodicSystem, StabilityError> {
        let red = &self.reduced;
        let r = red.dimension();
        let m = red.mesh_coupling.len();
        // The segments below hold piecewise-constant mesh stiffnesses: one gear mesh per
        // mesh coordinate, in order; then the bearings in clearance on the next coordinates
        // in pairs (ux, uy), in the order of the reduced model's clearance couplings.
        let meshes: Vec<&MeshContact> = elements.iter().filter_map(|e| e.as_mesh()).collect();
        let bearings: Vec<&BearingContact> =
            elements.iter().filter_map(|e| e.as_bearing()).collect();
        let in_order = meshes.iter().enumerate().all(|(j, mc)| mc.coordinate == j)
            && bearings
                .iter()
                .enumerate()
                .all(|(i, b)| b.coordinates == [m + 2 * i, m + 2 * i + 1]);
        let coordinates = m + 2 * bearings.len();
        if meshes.len() + bearings.len() != elements.len()
            || meshes.len() != m
            || 2 * bearings.len() != red.clearance_coupling.len()
            || !in_order
            || m == 0
            || coeffs.len() % coordinates != 0
        {
            return Err(StabilityError::Input(format!(
                "{} non-linear elements ({} gear meshes, one per mesh coordinate in order, and {} bearing clearances on the next pairs expected) for {m} meshes, {} clearance couplings and {} coefficients",
                elements.len(),
                meshes.len(),
                bearings.len(),
                red.clearance_coupling.len(),
                coeffs.len()
            )));
        }
        let laws: Vec<MeshLaw> = meshes.iter().map(|mc| mc.force.law).collect();
        if !(fundamental_rad_s > 0.0 && fundamental_rad_s.is_finite())
            || coeffs.iter().any(|c| !c.is_finite())
        {
            return Err(StabilityError::Input(
                "the fundamental must be > 0 and the coefficients finite".into(),
            ));
        }
        let nc = coeffs.len() / coordinates;
        debug_assert_eq!(nc % 2, 1);
        let s = &self.scale;
        let mk = &self.stiffness_acc;
        let (mc, mg) = (&self.damping_acc, &self.gyroscopic_acc);
        let base = Mat::from_fn(2 * r, 2 * r, |i, j| match (i < r, j < r) {
            (true, true) => 0.0,
            (true, false) => {
                if j - r == i {
                    s[i]
                } else {
                    0.0
                }
            }
            (false, true) => -mk[(i - r, j)] / s[j],
            (false, false) => -(mc[(i - r, j - r)] + spin_rad_s * mg[(i - r, j - r)]),
        });
        // Channels: one per mesh; three per bearing in clearance, along ux, uy and ux + uy, since
        // a symmetric 2 x 2 stiffness [a b; b d] is (a - b) e_x e_x^T + (d - b) e_y e_y^T +
        // b (e_x + e_y)(e_x + e_y)^T.
        let clearance_channels: Vec<Vec<f64>> = red
            .clearance_coupling
            .chunks(2)
            .flat_map(|pair| {
                let sum: Vec<f64> = pair[0].iter().zip(&pair[1]).map(|(a, b)| a + b).collect();
                [pair[0].clone(), pair[1].clone(), sum]
            })
            .collect();
        let channels: Vec<Channel> = red
            .mesh_coupling
            .iter()
            .chain(&clearance_channels)
            .map(|w| {
                let minv_w: Vec<f64> = (0..r)
                    .map(|i| (0..r).map(|k| self.mass_inverse[(i, k)] * w[k]).sum())
                    .collect();
                let mut input = vec![0.0; 2 * r];
                let mut displacement = vec![0.0; 2 * r];
                let mut velocity = vec![0.0; 2 * r];
                for i in 0..r {
                    input[r + i] = -minv_w[i];
                    displacement[i] = w[i] / s[i];
                    velocity[r + i] = w[i];
                }
                Channel {
                    input,
                    displacement,
                    velocity,
                }
            })
            .collect();
        // Segment boundaries: every crossing of every kink of every law, on the samples of
        // the series (16 per highest harmonic) refined to round-off.
        let two_pi = 2.0 * std::f64::consts::PI;
        let h = (nc - 1) / 2;
        let samples = crate::hb::fourier::default_sample_count(h);
        let mut p_t = vec![0.0; samples];
        let mut two: Vec<Vec<Complex64>> = Vec::with_capacity(m);
        let mut bounds = vec![0.0, two_pi];
        // The thread's kept workspace: this runs once per speed point.
        crate::hb::fourier::FourierWorkspace::with_cached(h, samples, |fws| {
            for (j, law) in laws.iter().enumerate() {
                let cj = &coeffs[j * nc..(j + 1) * nc];
                let mut c = Vec::new();
                exact::two_sided(cj, &mut c);
                let kinks = law.kinks_m();
                if !kinks.is_empty() {
                    fws.synthesize(cj, &mut p_t);
                    for kink in kinks {
                        exact::crossings(&c, &p_t, kink, &mut bounds);
                    }
                }
                two.push(c);
            }
        });
        // Bearings in clearance: the orbit's two-sided series and the contact changes
        // r(theta) = c.
        let orbits: Vec<[Vec<Complex64>; 2]> = bearings
            .iter()
            .map(|b| {
                let series = |c: usize| {
                    let mut two_sided = Vec::new();
                    exact::two_sided(&coeffs[c * nc..(c + 1) * nc], &mut two_sided);
                    two_sided
                };
                [series(b.coordinates[0]), series(b.coordinates[1])]
            })
            .collect();
        for (b, orbit) in bearings.iter().zip(&orbits) {
            contact_changes(orbit, b.law.clearance_m, samples, &mut bounds);
        }
        bounds.sort_by(f64::total_cmp);
        bounds.dedup_by(|a, b| (*a - *b).abs() <= 1e-14);
        let period = two_pi / fundamental_rad_s;
        // Stiffness variations: two-sided series of dk_j.
        let variation: Vec<Option<Vec<Complex64>>> = (0..m)
            .map(|j| {
                let v = Some(&meshes[j].stiffness_variation_n_per_m).filter(|v| v.len() == nc)?;
                let mut two_sided = Vec::new();
                exact::two_sided(v, &mut two_sided);
                Some(two_sided)
            })
            .collect();
        let top_harmonic = meshes
            .iter()
            .map(|mc| &mc.stiffness_variation_n_per_m)
            .filter(|v| v.len() == nc)
            .filter_map(|v| {
                (1..=h)
                    .rev()
                    .find(|&k| v[2 * k - 1] != 0.0 || v[2 * k] != 0.0)
            })
            .max()
            .unwrap_or(0);
        // A bearing in contact has a stiffness that varies smoothly with the orbit: cut the
        // period as for the highest balanced harmonic.
        let top_harmonic = if bearings.is_empty() {
            top_harmonic
        } else {
            h.max(1)
        };
        let max_piece = if top_harmonic > 0 {
            two_pi / (top_harmonic * SUBSTEPS_PER_HARMONIC) as f64
        } else {
            f64::INFINITY
        };
        let mut pieces = Vec::with_capacity(bounds.len());
        for pair in bounds.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            if b <= a {
                continue;
            }
            let count = ((b - a) / max_piece).ceil().max(1.0) as usize;
            let width = (b - a) / count as f64;
            for i in 0..count {
                // The last piece ends exactly at b (no drift of the kink times).
                let end = if i + 1 == count {
                    b
                } else {
                    a + width * (i + 1) as f64
                };
                pieces.push((a + width * i as f64, end));
            }
        }
        let mut segments = Vec::with_capacity(pieces.len());
        for (a, b) in pieces {
            let mid = 0.5 * (a + b);
            let mut stiffness: Vec<f64> = laws
                .iter()
                .zip(&two)
                .map(|(law, c)| law.correction_stiffness_n_per_m(exact::value(c, mid)))
                .collect();
            let mut stiffness_slope = vec![0.0; m];
            // The fourth-order Magnus step needs A at the two Gauss points t_m -+ delta,
            // delta = tau / (2 sqrt 3): their mean and difference quotient are the segment's
            // value and slope (a linear fit at the middle would cost two orders).
            let half_gauss = (b - a) / (2.0 * 3f64.sqrt());
            for (j, dk) in variation.iter().enumerate() {
                if let Some(dk) = dk {
                    let contact = laws[j].dead_zone_slope(exact::value(&two[j], mid));
                    let (k1, k2) = (
                        exact::value(dk, mid - half_gauss),
                        exact::value(dk, mid + half_gauss),
                    );
                    stiffness[j] += contact * 0.5 * (k1 + k2);
                    // Per unit phase -> per second: d/dt = w d/dtheta.
                    stiffness_slope[j] =
                        contact * (k2 - k1) / (2.0 * half_gauss) * fundamental_rad_s;
                }
            }
            // A damper acting only in contact is taken out inside the backlash; the jumps of
            // the vector field at the gap edges enter the monodromy as saltation matrices.
            let damping = laws
                .iter()
                .zip(&two)
                .enumerate()
                .map(|(j, (law, c))| {
                    let gap = meshes[j].force.gap_damping_n_s_per_m;
                    if gap > 0.0 && exact::value(c, mid).abs() < law.half_backlash_m() {
                        -gap
                    } else {
                        0.0
                    }
                })
                .collect();
            let mut damping: Vec<f64> = damping;
            for (bearing, orbit) in bearings.iter().zip(&orbits) {
                // Values at the Gauss points, as for a varying mesh stiffness.
                let at = |theta: f64| {
                    let (x, y) = (
                        exact::value(&orbit[0], theta),
                        exact::value(&orbit[1], theta),
                    );
                    let [a, b, d] = bearing.law.correction_stiffness_n_per_m(x, y);
                    [a - b, d - b, b]
                };
                let (k1, k2) = (at(mid - half_gauss), at(mid + half_gauss));
                for i in 0..3 {
                    stiffness.push(0.5 * (k1[i] + k2[i]));
                    stiffness_slope.push((k2[i] - k1[i]) / (2.0 * half_gauss) * fundamental_rad_s);
                    damping.push(0.0);
                }
            }
            segments.push(Segment {
                duration_s: (b - a) / two_pi * period,
                stiffness,
                stiffness_slope,
                damping,
            });
        }
        Ok(PeriodicSystem {
            base,
            channels,
            segments,
        })
    }

    /// Floquet multipliers and verdict of a periodic solution (see [`Self::system`]).
    pub fn analyse(
        &self,
        spin_rad_s: f64,
        fundamental_rad_s: f64,
        elements: &[NonlinearElement],
        coeffs: &[f64],
        method: FloquetMethod,
    ) -> Result<Floquet, StabilityError> {
        let sys = self.system(spin_rad_s, fundamental_rad_s, elements, coeffs)?;
        let multipliers = match method {
            FloquetMethod::Monodromy => sys.multipliers_monodromy()?,
            FloquetMethod::Hill(k) => sys.multipliers_hill(k)?,
        };
        Ok(Floquet::from_multipliers(multipliers))
    }
}
