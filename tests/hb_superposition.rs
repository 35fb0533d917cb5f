//! b = 0 (linear mesh): the sweep equals the exact superposition of the single-harmonic
//! responses, to round-off (DESIGN.md "Verification", issue 3).
//!
//! The reference is built independently of the condensation (src/condense.rs: block LU per
//! shaft, Woodbury over the mesh coupling, static harmonic with rigid modes removed): at every
//! harmonic k of the fundamental w0 the FULL global complex system
//!
//! ```text
//!   (K + K_mesh + i H - w^2 M + i w (C + C_mesh + Omega G)) x_k = F_k - sum_j w_j kappa_j e_j,k,
//!   w = k w0,  kappa_j = k_j + i w c_j,  e_j,k = (eccentricity - STE)_k of mesh j,
//! ```
//!
//! is solved by a dense LU of nalgebra (not faer, not the crate's wrappers); then
//! DTE_k = w_j.x_k, P_k = DTE_k + e_k, F_k = kappa_j P_k, and the mean force is W (harmonic 0
//! of a linear mesh: the static load passes through the mesh alone). The sweep's harmonic
//! coefficients of p, its DTE harmonics and peak-to-peak and its max / min mesh force must
//! agree with these.

use gearsim::case;
use gearsim::model::{Model, Ratio};
use gearsim::sweep::{self, Direction, SweepOptions};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::f64::consts::PI;
use std::path::Path;

fn kubo_text() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/cases/kubo.toml")).unwrap()
}

/// Kubo's case with the backlash set to zero.
fn linear_kubo() -> String {
    let text = kubo_text();
    let edited = text.replace("backlash_m = 1.0e-4", "backlash_m = 0.0");
    assert_ne!(
        edited, text,
        "cases/kubo.toml no longer has the backlash line this test edits"
    );
    edited
}

/// Linear Kubo with excitations at the shaft frequency and its orders beside the STE: pinion
/// eccentricity and mass unbalance, gear eccentricity, a second-order motor torque
/// fluctuation. The common period is then one revolution (25/25 teeth: the fundamental is the
/// shaft frequency and the 8 mesh harmonics are its multiples 25, 50, ... 200).
fn linear_kubo_with_shaft_orders() -> String {
    let text = linear_kubo();
    let pinion = "polar_inertia_kg_m2 = 1.152e-3   # Table 5.3 I_p";
    let gear = "polar_inertia_kg_m2 = 1.152e-3   # Table 5.3 I_g";
    assert!(text.contains(pinion) && text.contains(gear));
    let text = text
        .replace(
            pinion,
            &format!(
                "{pinion}\neccentricity_m = 5.0e-6\neccentricity_phase_deg = 30.0\nunbalance_kg_m = 2.0e-4\nunbalance_phase_deg = 45.0"
            ),
        )
        .replace(gear, &format!("{gear}\neccentricity_m = 3.0e-6"));
    // 8 mesh harmonics: 200 harmonics of the shaft frequency, the cap of the balanced ones.
    let analysis = "speed_step_rpm = 50.0            # 301 points\nharmonics = 10";
    assert!(
        text.contains(analysis),
        "cases/kubo.toml: [analysis] harmonics line moved"
    );
    let text = text.replace(analysis, "speed_step_rpm = 50.0\nharmonics = 8");
    format!(
        "{text}\n[[torque_fluctuations]]\nshaft = \"pinion_shaft\"\nnode = 0\namplitude_n_m = 5.0\norder = 2\nreference = \"shaft\"\nphase_deg = 10.0\n"
    )
}

/// The reference harmonics at one speed: P_k (per mesh), DTE_k and F_k, k = 0..=H.
struct Reference {
    p: Vec<Vec<Complex64>>,
    dte: Vec<Vec<Complex64>>,
    force: Vec<Vec<Complex64>>,
}

/// `hysteretic = false` drops i H (only for the sensitivity check: the comparison must see it).
fn reference(
    model: &Model,
    speed_rpm: f64,
    fundamental: Ratio,
    harmonics: usize,
    hysteretic: bool,
) -> Reference {
    let h_factor = if hysteretic { 1.0 } else { 0.0 };
    let n = model.dof_count();
    let m = model.meshes.len();
    let spin = speed_rpm * 2.0 * PI / 60.0;
    let w0 = fundamental.value() * spin;
    let g = model.global_matrices(spin);
    let c = |re: f64| Complex64::new(re, 0.0);
    let mut p = vec![vec![c(0.0); harmonics + 1]; m];
    let mut dte = p.clone();
    let mut force = p.clone();
    for (j, mesh) in model.meshes.iter().enumerate() {
        // Harmonic 0: F_0 = W, P_0 = W / k, DTE_0 = P_0 (no mean excitation).
        force[j][0] = c(mesh.static_load_n);
        p[j][0] = c(mesh.static_load_n / mesh.stiffness_n_per_m);
        dte[j][0] = p[j][0];
    }
    for k in 1..=harmonics {
        let w = k as f64 * w0;
        let order = fundamental.times(Ratio::new(k as u64, 1));
        let mut e = vec![c(0.0); m];
        for (j, mesh) in model.meshes.iter().enumerate() {
            // STE harmonics are of the record frequency (the hunting frequency with spacing errors).
            if let Some(h) = order.divide_exact(mesh.record_frequency()) {
                if h >= 1 && (h as usize) <= mesh.ste_harmonics_m.len() {
                    e[j] -= mesh.ste_harmonics_m[h as usize - 1];
                }
            }
            for ecc in &mesh.eccentricities {
                if ecc.frequency == order {
                    e[j] += ecc.amplitude_m;
                }
            }
        }
        let kappa: Vec<Complex64> = model
            .meshes
            .iter()
            .map(|mesh| Complex64::new(mesh.stiffness_n_per_m, w * mesh.damping_n_s_per_m))
            .collect();
        let mut rhs = DVector::from_element(n, c(0.0));
        for f in &model.forces {
            if f.frequency == order {
                let scale = if f.unbalance {
                    let ws = model.shafts[f.shaft].speed_ratio * spin;
                    ws * ws
                } else {
                    1.0
                };
                rhs[f.dof] += f.amplitude * scale;
            }
        }
        for (j, mesh) in model.meshes.iter().enumerate() {
            for &(i, cw) in &mesh.coupling {
                rhs[i] -= kappa[j] * e[j] * cw;
            }
        }
        if rhs.iter().all(|v| v.norm() == 0.0) {
            continue;
        }
        let a = DMatrix::from_fn(n, n, |r, s| {
            Complex64::new(
                g.stiffness[(r, s)] + g.mesh_stiffness[(r, s)] - w * w * g.mass[(r, s)],
                h_factor * g.hysteretic[(r, s)] + w * (g.damping[(r, s)] + g.gyroscopic[(r, s)]),
            )
        });
        let x = a
            .lu()
            .solve(&rhs)
            .expect("the dynamic stiffness is regular for w > 0");
        for (j, mesh) in model.meshes.iter().enumerate() {
            let d: Complex64 = mesh.coupling.iter().map(|&(i, cw)| x[i] * cw).sum();
            dte[j][k] = d;
            p[j][k] = d + e[j];
            force[j][k] = kappa[j] * p[j][k];
        }
    }
    Reference { p, dte, force }
}

/// x_n = Re sum_k X_k exp(i 2 pi k n / N), n = 0..N-1 (the crate's Fourier convention and
/// sample phases), summed directly.
fn samples(x: &[Complex64], count: usize) -> Vec<f64> {
    (0..count)
        .map(|s| {
            x.iter()
                .enumerate()
                .map(|(k, xk)| {
                    (xk * Complex64::from_polar(1.0, 2.0 * PI * (k * s) as f64 / count as f64)).re
                })
                .sum()
        })
        .collect()
}

fn max_min(x: &[f64]) -> (f64, f64) {
    x.iter()
        .fold((f64::NEG_INFINITY, f64::INFINITY), |(hi, lo), &v| {
            (hi.max(v), lo.min(v))
        })
}

/// Round-off bound of the comparison, relative to the largest value of each quantity. The two
/// computations take different routes (per-shaft LU + Woodbury + modal static solve against
/// one dense LU of the whole model); the dynamic stiffness mixes the bearing stiffness
/// 3.5e12 N/m with the mesh's 2.6e8 N/m, so cond ~ 1e4-1e6 and an error of a few 1e-12 is
/// round-off. 1e-8 leaves room for that while any modelling difference (a sign, a missing
/// term, a wrong harmonic) is at least 1e-3.
const ROUND_OFF: f64 = 1e-8;

/// Largest relative difference per quantity: p harmonics, DTE harmonic amplitudes, force
/// extremes, DTE peak-to-peak, mean force.
#[derive(Debug, Default, Clone, Copy)]
struct Worst {
    p: f64,
    dte_harmonics: f64,
    force_extremes: f64,
    dte_pp: f64,
    mean_force: f64,
}

impl Worst {
    fn max(&self) -> f64 {
        self.p
            .max(self.dte_harmonics)
            .max(self.force_extremes)
            .max(self.dte_pp)
            .max(self.mean_force)
    }
}

fn check_case(text: &str, speeds_rpm: &[f64], output_samples: usize) {
    let loaded = case::parse(text, Path::new("linear_kubo.toml")).unwrap();
    check_loaded(&loaded, speeds_rpm, output_samples);
}

fn check_loaded(loaded: &case::LoadedCase, speeds_rpm: &[f64], output_samples: usize) {
    let model = Model::from_case(loaded).unwrap();
    assert!(model.meshes.iter().all(|m| m.half_backlash_m == 0.0));
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = speeds_rpm.to_vec();
    opts.directions = vec![Direction::Independent, Direction::Up];
    opts.output_samples = output_samples;
    opts.time_history_speeds_rpm.clear();
    let result = sweep::run(&model, &opts).unwrap();
    let h = result.harmonics;
    // The fundamental as the exact ratio the model's frequencies share.
    let fundamental = {
        let mut freqs: Vec<Ratio> = model.meshes.iter().map(|m| m.mesh_frequency).collect();
        for m in &model.meshes {
            freqs.extend(m.eccentricities.iter().map(|e| e.frequency));
            freqs.push(m.record_frequency());
        }
        freqs.extend(model.forces.iter().map(|f| f.frequency));
        freqs[1..].iter().fold(freqs[0], |a, &b| a.gcd(b))
    };
    assert!((fundamental.value() - result.fundamental_per_driver_rev).abs() < 1e-12);
    let nc = 2 * h + 1;
    let mut worst = Worst::default();
    let mut report = format!(
        "{}: {} harmonics of {} x driver speed, {} samples\n  speed_rpm  max_force_N(ref)  min_force_N(ref)  dte_pp_m(ref)  worst_rel_diff\n",
        model.title,
        h,
        fundamental.value(),
        output_samples
    );
    for (si, &speed) in speeds_rpm.iter().enumerate() {
        let r = reference(&model, speed, fundamental, h, true);
        let mut worst_here: f64 = 0.0;
        let mut line = String::new();
        for b in &result.branches {
            let pt = &b.points[si];
            assert_eq!(pt.speed_rpm, speed);
            assert!(
                pt.is_periodic(),
                "{speed} rpm did not converge ({:?})",
                b.direction
            );
            let values = pt.values().unwrap();
            for (j, mesh) in model.meshes.iter().enumerate() {
                let mp = &values.meshes[j];
                // Harmonic coefficients of p.
                let c = &pt.coefficients[j * nc..(j + 1) * nc];
                let scale_p = r.p[j].iter().map(|v| v.norm()).fold(0.0, f64::max);
                let mut dp = (c[0] - r.p[j][0].re).abs();
                for k in 1..=h {
                    let sweep_k = Complex64::new(c[2 * k - 1], c[2 * k]);
                    dp = dp.max((sweep_k - r.p[j][k]).norm());
                }
                let rel_p = dp / scale_p;
                // DTE harmonics at the mesh harmonics (the sweep reports their amplitudes).
                let mo = mesh.mesh_frequency.divide_exact(fundamental).unwrap() as usize;
                let scale_d = r.dte[j][1..].iter().map(|v| v.norm()).fold(0.0, f64::max);
                let mut dd: f64 = 0.0;
                for (hh, &amp) in mp.dte_harmonics_m.iter().enumerate() {
                    dd = dd.max((amp - r.dte[j][(hh + 1) * mo].norm()).abs());
                }
                let rel_d = dd / scale_d;
                // Time-domain extremes at the same sample phases.
                let f_t = samples(&r.force[j], output_samples);
                let (fmax, fmin) = max_min(&f_t);
                let mut dte_ac = r.dte[j].clone();
                dte_ac[0] = Complex64::new(0.0, 0.0);
                let (dmax, dmin) = max_min(&samples(&dte_ac, output_samples));
                let rel_f = ((mp.max_force_n - fmax)
                    .abs()
                    .max((mp.min_force_n - fmin).abs()))
                    / fmax.abs().max(fmin.abs());
                let rel_pp = (mp.dte_peak_to_peak_m - (dmax - dmin)).abs() / (dmax - dmin);
                let rel_mean = (mp.mean_force_n - mesh.static_load_n).abs() / mesh.static_load_n;
                let w = rel_p.max(rel_d).max(rel_f).max(rel_pp).max(rel_mean);
                worst_here = worst_here.max(w);
                worst = Worst {
                    p: worst.p.max(rel_p),
                    dte_harmonics: worst.dte_harmonics.max(rel_d),
                    force_extremes: worst.force_extremes.max(rel_f),
                    dte_pp: worst.dte_pp.max(rel_pp),
                    mean_force: worst.mean_force.max(rel_mean),
                };
                assert!(
                    w < ROUND_OFF,
                    "{speed} rpm, {:?}, mesh {j}: relative differences p {rel_p:.2e}, DTE harmonics {rel_d:.2e}, force extremes {rel_f:.2e}, DTE p-p {rel_pp:.2e}, mean force {rel_mean:.2e}",
                    b.direction
                );
                if line.is_empty() {
                    line = format!(
                        "  {speed:9.0}  {fmax:16.6}  {fmin:16.6}  {:13.6e}",
                        dmax - dmin
                    );
                }
            }
        }
        report += &format!("{line}  {worst_here:.3e}\n");
    }
    report += &format!("  worst relative differences: p {:.2e}, DTE harmonics {:.2e}, force extremes {:.2e}, DTE p-p {:.2e}, mean force {:.2e} (bound {ROUND_OFF:e})",
        worst.p, worst.dte_harmonics, worst.force_extremes, worst.dte_pp, worst.mean_force
    );
    println!("{report}");
    assert!(worst.max() < ROUND_OFF);
}

#[test]
fn linear_mesh_sweep_is_the_superposition_of_harmonic_responses() {
    // Below, at and above the main resonance and at the half-speed sub-resonance.
    check_case(
        &linear_kubo(),
        &[2000.0, 6000.0, 11000.0, 12000.0, 15000.0],
        512,
    );
}

/// The comparison can fail: leaving out one term of the model (here the hysteretic i H of
/// the shafts, loss factor 0.01) moves the reference far outside the round-off bound.
#[test]
fn the_comparison_sees_a_missing_term() {
    let loaded = case::parse(&linear_kubo(), Path::new("linear_kubo.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let mesh = &model.meshes[0];
    let with = reference(&model, 12000.0, mesh.mesh_frequency, 10, true);
    let without = reference(&model, 12000.0, mesh.mesh_frequency, 10, false);
    let scale = with.p[0].iter().map(|v| v.norm()).fold(0.0, f64::max);
    let diff = with.p[0]
        .iter()
        .zip(&without.p[0])
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    println!("dropping i H changes p by {:.3e} (relative)", diff / scale);
    assert!(diff / scale > 1e3 * ROUND_OFF);
}

#[test]
fn linear_mesh_with_shaft_order_excitations_is_the_superposition() {
    // 200 harmonics of the shaft frequency: at least 2 x 200 + 1 samples; 2048 is the next
    // power of two above 4 x that.
    check_case(
        &linear_kubo_with_shaft_orders(),
        &[3000.0, 11500.0, 12000.0],
        2048,
    );
}

/// Tooth spacing errors (issue 15): the LDP's STE repeats over the tooth-hunting cycle,
/// lcm(25, 25) = 25 mesh cycles = one revolution, and the sweep balances 8 mesh harmonics as
/// 200 harmonics of the hunting frequency. The reference reads the model's hunting-cycle STE
/// at its own frequencies (h / 25 of the mesh frequency) and solves the full model per harmonic.
#[test]
fn linear_mesh_with_a_hunting_cycle_ste_is_the_superposition() {
    let loaded = case::parse(&linear_kubo(), Path::new("linear_kubo.toml"))
        .unwrap()
        .edit(|c| {
            let m = &mut c.meshes[0];
            m.ste = case::SteSource::Ldp;
            m.mesh_stiffness_n_per_m = None;
            let ldp = m.ldp.as_mut().expect("kubo.toml has an LDP table");
            ldp.analysis.positions_per_mesh_cycle = 32;
            // One pinion tooth 6 um behind, one 3 um ahead: a once-per-revolution excitation.
            let mut spacing = vec![0.0; 25];
            spacing[3] = 6.0e-6;
            spacing[11] = -3.0e-6;
            ldp.pinion.spacing_errors_m = Some(spacing);
            c.analysis.harmonics = 8;
        })
        .unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let mesh = &model.meshes[0];
    assert_eq!(mesh.record_mesh_cycles, 25);
    assert_eq!(mesh.ste_harmonics_m.len(), 200);
    // The spacing errors put content between the mesh harmonics (the first shaft order).
    assert!(
        mesh.ste_harmonics_m[0].norm() > 1e-7,
        "{}",
        mesh.ste_harmonics_m[0]
    );
    check_loaded(&loaded, &[3000.0, 11000.0, 12000.0], 2048);
}
