//! Post-processing of a harmonic-balance solution of one speed point.
//!
//! Time history over one period T = 2 pi / w at t_n = n T / N: p(t_n) and dp/dt(t_n) by
//! inverse FFT of P_k and i k w P_k (fourier.rs), and the mesh force
//!
//! ```text
//! F(t) = k_h f_b(p(t)) + c_m dp/dt(t)          (thesis eq. 2.46, W_1 = C_m dp/dt + k_h f(p))
//! ```
//!
//! DSLR max = max_t F / W and DSLR min = min_t F / W (thesis ch. V; min 0 means tooth
//! separation, negative means back-flank force), W the static load.
//!
//! Contact regime (thesis eq. 2.18-2.20, there for one harmonic q = q_m + q_a sin; here
//! from the whole time history, which is the same test without the one-harmonic
//! assumption), with the loaded flank the one on which the mean displacement lies
//! (p_mean >= 0: driving flank, contact while p > b; otherwise mirrored):
//! - NoImpact: p > b throughout (the teeth never separate);
//! - SingleSided: p dips to or below b but never below -b (separation, no back collision);
//! - DoubleSided: p < -b somewhere (back-flank impact).
//!
//! For b = 0 the same test reads: NoImpact while p > 0 throughout (the linear elastic force
//! k p stays positive); DoubleSided as soon as p < 0 somewhere, i.e. the linear mesh pulls
//! the teeth together, which a real pair with any backlash would answer with separation
//! and back-flank contact; SingleSided only in the degenerate case min p = 0 exactly.
//! Note F also contains c dp/dt, so min F can be slightly negative in the NoImpact regime.
//!
//! The peak-to-peak and rms helpers are plain functions of sampled signals so that the
//! caller can apply them to the dynamic transmission error it builds (p plus the STE and
//! geometry terms it knows about).

use serde::{Deserialize, Serialize};

use super::element::MeshContact;
use super::fourier::{self, FourierWorkspace};
use super::residual::HarmonicProblem;
use super::HbError;
use crate::mesh::law::MeshLaw;

/// Time history of one mesh over one period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshTimeHistory {
    /// Sample times t_n = n T / N (s), n = 0..N-1.
    pub time_s: Vec<f64>,
    /// Relative displacement along the line of action p(t_n) (m).
    pub relative_displacement_m: Vec<f64>,
    /// Its time derivative dp/dt(t_n) (m/s).
    pub relative_velocity_m_s: Vec<f64>,
    /// Mesh force F = k_h(t) f_b(p) + c_m dp/dt (N).
    pub mesh_force_n: Vec<f64>,
    /// Its elastic part k_h(t) f_b(p) (N).
    pub elastic_force_n: Vec<f64>,
}

/// Contact regime of a mesh over one period (thesis eq. 2.18-2.20; see module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactRegime {
    /// The teeth stay in contact on the loaded flank.
    NoImpact,
    /// Tooth separation without back-flank collision.
    SingleSided,
    /// Separation with back-flank collision.
    DoubleSided,
}

/// Summary of one mesh at one speed point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshSummary {
    /// Maximum mesh force over the period (N).
    pub max_force_n: f64,
    /// Minimum mesh force over the period (N).
    pub min_force_n: f64,
    /// Mean mesh force over the period (N); equals W at an exact solution.
    pub mean_force_n: f64,
    /// max F / W.
    pub dslr_max: f64,
    /// min F / W.
    pub dslr_min: f64,
    /// max and min of the elastic force k_h f_b(p) over W: the DSLR without the mesh
    /// damper's force (which acts also while the teeth are apart, so F can be negative
    /// without a back-flank contact; the elastic force cannot).
    pub elastic_dslr_max: f64,
    pub elastic_dslr_min: f64,
    /// Contact regime from the displacement history.
    pub regime: ContactRegime,
    /// Minimum and maximum of p over the period (m).
    pub min_displacement_m: f64,
    /// Maximum of p over the period (m).
    pub max_displacement_m: f64,
    /// Peak-to-peak of p (m).
    pub displacement_peak_to_peak_m: f64,
    /// RMS of p about its mean (m).
    pub displacement_rms_m: f64,
}

/// Time history of mesh `mesh` at `samples` points per period from the mesh-major
/// coefficients `coeffs` of `problem`'s layout. `samples` >= 2H+1.
pub fn time_history(
    problem: &HarmonicProblem,
    coeffs: &[f64],
    mesh: usize,
    samples: usize,
) -> Result<MeshTimeHistory, HbError> {
    problem.validate()?;
    let h = problem.harmonics;
    let nh = fourier::coefficient_count(h);
    if coeffs.len() != problem.unknown_count() {
        return Err(HbError::DimensionMismatch {
            what: "coeffs".into(),
            expected: problem.unknown_count(),
            found: coeffs.len(),
        });
    }
    let Some(contact) = problem.mesh(mesh) else {
        return Err(HbError::OutOfRange {
            what: "mesh index".into(),
            value: mesh as f64,
            reason: format!("the problem has {} meshes", problem.meshes().count()),
        });
    };
    if samples < nh {
        return Err(HbError::OutOfRange {
            what: "samples".into(),
            value: samples as f64,
            reason: format!("need at least 2H+1 = {nh} samples per period"),
        });
    }
    let j = contact.coordinate;
    mesh_time_history(
        contact,
        problem.fundamental_rad_s,
        &coeffs[j * nh..(j + 1) * nh],
        samples,
    )
}

/// Time history of the mesh `mesh` from the coefficients `coeffs` of its coordinate (2H+1,
/// `hb` layout, m) at fundamental `fundamental_rad_s`, with its law, damper (switched off
/// in the gap or not) and stiffness variation: what [`time_history`] computes, without a
/// whole problem (the continuation summarises points this way). `samples` >= 2H+1 is the
/// caller's to guarantee.
pub fn mesh_time_history(
    mesh: &MeshContact,
    fundamental_rad_s: f64,
    coeffs: &[f64],
    samples: usize,
) -> Result<MeshTimeHistory, HbError> {
    let force = &mesh.force;
    let law = &force.law;
    let nh = coeffs.len();
    let h = (nh - 1) / 2;
    let w = fundamental_rad_s;
    let c = coeffs;
    let mut dc = vec![0.0; nh];
    fourier::derivative(c, w, &mut dc);
    let mut p = vec![0.0; samples];
    let mut v = vec![0.0; samples];
    let varying = mesh.stiffness_variation_n_per_m.len() == nh;
    let mut dk = if varying {
        vec![0.0; samples]
    } else {
        Vec::new()
    };
    // One workspace per thread, not one per call: this runs for every point of a sweep.
    FourierWorkspace::with_cached(h, samples, |f| {
        f.synthesize(c, &mut p);
        f.synthesize(&dc, &mut v);
        if varying {
            f.synthesize(&mesh.stiffness_variation_n_per_m, &mut dk);
        }
    });
    let elastic: Vec<f64> = if varying {
        p.iter()
            .zip(&dk)
            .map(|(&pi, &dki)| force.elastic_force_n(pi, dki))
            .collect()
    } else {
        p.iter().map(|&pi| law.elastic_force_n(pi)).collect()
    };
    let mesh_force: Vec<f64> = p
        .iter()
        .zip(v.iter())
        .zip(&elastic)
        .map(|((&pi, &vi), &ei)| ei + force.damping_at_n_s_per_m(pi) * vi)
        .collect();
    let period = 2.0 * std::f64::consts::PI / w;
    let time_s = (0..samples)
        .map(|n| period * n as f64 / samples as f64)
        .collect();
    if let Some(index) = mesh_force.iter().position(|x| !x.is_finite()) {
        return Err(HbError::NonFinite {
            what: "mesh force time history".into(),
            index,
        });
    }
    Ok(MeshTimeHistory {
        time_s,
        relative_displacement_m: p,
        relative_velocity_m_s: v,
        mesh_force_n: mesh_force,
        elastic_force_n: elastic,
    })
}

/// Contact regime of the displacement samples `p_m` for half backlash `half_backlash_m`.
pub fn contact_regime(p_m: &[f64], half_backlash_m: f64) -> ContactRegime {
    if p_m.is_empty() {
        return ContactRegime::NoImpact;
    }
    let mean = p_m.iter().sum::<f64>() / p_m.len() as f64;
    let sign = if mean >= 0.0 { 1.0 } else { -1.0 };
    let min = p_m.iter().fold(f64::INFINITY, |a, &p| a.min(sign * p));
    if min > half_backlash_m {
        ContactRegime::NoImpact
    } else if min >= -half_backlash_m {
        ContactRegime::SingleSided
    } else {
        ContactRegime::DoubleSided
    }
}

/// max - min of a sampled signal (its unit); 0 for an empty slice.
pub fn peak_to_peak(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let (lo, hi) = extremes(x);
    hi - lo
}

/// Lanes of the extremes' scans: the samples of a period are hundreds, and one running
/// extreme per lane lets the scan vectorise where a single running extreme (each step waiting
/// for the last) does not.
const LANES: usize = 4;

/// (min, max) of `x` ((inf, -inf) if empty), NaN samples ignored as `f64::min` and `f64::max`
/// ignore them. Extremes of numbers do not depend on the order they are taken in (up to the
/// sign of a zero extreme), so the lanes give the sequential scan's values.
pub fn extremes(x: &[f64]) -> (f64, f64) {
    let mut lo = [f64::INFINITY; LANES];
    let mut hi = [f64::NEG_INFINITY; LANES];
    let mut chunks = x.chunks_exact(LANES);
    for chunk in &mut chunks {
        for l in 0..LANES {
            lo[l] = lo[l].min(chunk[l]);
            hi[l] = hi[l].max(chunk[l]);
        }
    }
    for &v in chunks.remainder() {
        lo[0] = lo[0].min(v);
        hi[0] = hi[0].max(v);
    }
    (
        lo.iter().fold(f64::INFINITY, |a, &v| a.min(v)),
        hi.iter().fold(f64::NEG_INFINITY, |a, &v| a.max(v)),
    )
}

/// RMS about the mean of a signal sampled uniformly over one period (its unit); 0 if empty.
pub fn rms_about_mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt()
}

/// Summary of one mesh's time history for static load `static_load_n` (N, finite, != 0).
pub fn summarize_mesh(
    history: &MeshTimeHistory,
    law: &MeshLaw,
    static_load_n: f64,
) -> Result<MeshSummary, HbError> {
    if !(static_load_n.is_finite() && static_load_n != 0.0) {
        return Err(HbError::OutOfRange {
            what: "static_load_n".into(),
            value: static_load_n,
            reason: "the static load must be finite and non-zero to form DSLR".into(),
        });
    }
    let f = &history.mesh_force_n;
    let p = &history.relative_displacement_m;
    if f.is_empty() || f.len() != p.len() {
        return Err(HbError::DimensionMismatch {
            what: "time history (force vs displacement samples)".into(),
            expected: p.len(),
            found: f.len(),
        });
    }
    let (min_f, max_f) = extremes(f);
    let mean_f = f.iter().sum::<f64>() / f.len() as f64;
    let (min_p, max_p) = extremes(p);
    // Extremes over the elastic force samples; without them (a history built by hand) from
    // those of p, the elastic force of a constant stiffness being monotonic in p (the same
    // numbers: rounding keeps k (p - b) monotonic).
    let (elastic_lo, elastic_hi) = if history.elastic_force_n.len() == p.len() {
        extremes(&history.elastic_force_n)
    } else {
        (law.elastic_force_n(min_p), law.elastic_force_n(max_p))
    };
    Ok(MeshSummary {
        elastic_dslr_max: elastic_hi / static_load_n,
        elastic_dslr_min: elastic_lo / static_load_n,
        max_force_n: max_f,
        min_force_n: min_f,
        mean_force_n: mean_f,
        dslr_max: max_f / static_load_n,
        dslr_min: min_f / static_load_n,
        regime: contact_regime(p, law.half_backlash_m()),
        min_displacement_m: min_p,
        max_displacement_m: max_p,
        displacement_peak_to_peak_m: max_p - min_p,
        displacement_rms_m: rms_about_mean(p),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The extremes in lanes are those of the plain sequential scan, bit for bit, at every
    /// length (whole lanes and remainders), with NaN samples ignored as the scan ignores them.
    #[test]
    fn extremes_in_lanes_are_the_sequential_ones() {
        let sequential = |x: &[f64]| {
            x.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                })
        };
        for len in 0..=19 {
            let x: Vec<f64> = (0..len)
                .map(|i| {
                    if i % 7 == 3 {
                        f64::NAN
                    } else {
                        ((i * 37 % 11) as f64 - 5.0) * 1.3e-6 + (i as f64 * 0.9).sin()
                    }
                })
                .collect();
            let (lo, hi) = extremes(&x);
            let (slo, shi) = sequential(&x);
            assert_eq!(
                (lo.to_bits(), hi.to_bits()),
                (slo.to_bits(), shi.to_bits()),
                "{x:?}"
            );
            if !x.is_empty() {
                assert_eq!(peak_to_peak(&x).to_bits(), (shi - slo).to_bits());
            }
        }
        assert_eq!(peak_to_peak(&[]), 0.0);
    }

    #[test]
    fn regimes_follow_eqs_2_18_to_2_20() {
        let b = 1.0;
        // q_m = 2, q_a = 0.5: no impact.
        let sig = |qm: f64, qa: f64| -> Vec<f64> {
            (0..64)
                .map(|i| qm + qa * (2.0 * std::f64::consts::PI * i as f64 / 64.0).sin())
                .collect()
        };
        assert_eq!(contact_regime(&sig(2.0, 0.5), b), ContactRegime::NoImpact);
        assert_eq!(
            contact_regime(&sig(2.0, 1.5), b),
            ContactRegime::SingleSided
        );
        assert_eq!(
            contact_regime(&sig(2.0, 3.5), b),
            ContactRegime::DoubleSided
        );
        // Mirrored (load on the back flank).
        assert_eq!(contact_regime(&sig(-2.0, 0.5), b), ContactRegime::NoImpact);
        // b = 0.
        assert_eq!(contact_regime(&sig(2.0, 1.5), 0.0), ContactRegime::NoImpact);
        assert_eq!(
            contact_regime(&sig(2.0, 2.5), 0.0),
            ContactRegime::DoubleSided
        );
    }

    #[test]
    fn time_history_is_the_series_and_the_force_law() {
        use num_complex::Complex64;
        let law = MeshLaw::DeadZone {
            stiffness_n_per_m: 1e8,
            half_backlash_m: 1e-5,
        };
        let h = 2;
        let c0 = Complex64::new(0.0, 0.0);
        let problem = HarmonicProblem::new(
            h,
            crate::hb::NonlinearElement::meshes(&[law], &[300.0]),
            1000.0,
            vec![vec![Complex64::new(1e-8, 0.0)]; h + 1],
            vec![vec![c0]; h + 1],
        )
        .unwrap();
        // p = 2e-5 + 1.5e-5 cos wt - 0.5e-5 sin 2wt.
        let coeffs = [2e-5, 1.5e-5, 0.0, 0.0, 0.5e-5];
        let hist = time_history(&problem, &coeffs, 0, 64).unwrap();
        for n in 0..64 {
            let t = hist.time_s[n];
            let (wt, w) = (1000.0 * t, 1000.0);
            let p = 2e-5 + 1.5e-5 * wt.cos() - 0.5e-5 * (2.0 * wt).sin();
            let v = -1.5e-5 * w * wt.sin() - 1e-5 * w * (2.0 * wt).cos();
            // FFT synthesis vs direct sum: round-off on values of order 1e-5 m, 1e-2 m/s.
            assert!((hist.relative_displacement_m[n] - p).abs() < 1e-18);
            assert!((hist.relative_velocity_m_s[n] - v).abs() < 1e-15);
            let f = law.elastic_force_n(p) + 300.0 * v;
            assert!((hist.mesh_force_n[n] - f).abs() < 1e-8);
        }
        let s = summarize_mesh(&hist, &law, 1000.0).unwrap();
        // p dips to about 0.3e-5 < b but stays above -b: single-sided.
        assert_eq!(s.regime, ContactRegime::SingleSided);
        assert!((s.dslr_max - s.max_force_n / 1000.0).abs() < 1e-15);
        assert!(summarize_mesh(&hist, &law, 0.0).is_err());
        assert!(time_history(&problem, &coeffs, 1, 64).is_err());
    }

    #[test]
    fn rms_and_peak_to_peak_of_a_sine() {
        let x: Vec<f64> = (0..256)
            .map(|i| 3.0 + 2.0 * (2.0 * std::f64::consts::PI * i as f64 / 256.0).cos())
            .collect();
        // Exact for a uniformly sampled sinusoid: rms = A / sqrt 2, p-p = 2 A.
        assert!((rms_about_mean(&x) - 2.0 / 2f64.sqrt()).abs() < 1e-12);
        assert!((peak_to_peak(&x) - 4.0).abs() < 1e-12);
    }
}
