//! Bearing radial clearance (issue 14 item 3): the radial dead zone F = k (r - c) e of a
//! journal, a two-coordinate non-linear element (docs/bearings.md). Checks: a zero clearance
//! is the linear bearing; a vanishing clearance through the element path tends to it; the
//! element's Jacobian against finite differences of its residual; the static closed form
//! c + F/k (with a preload across the mesh load); harmonic balance against the time
//! integration of the same model where the journal leaves the race; bad input named.

use gearsim::case;
use gearsim::hb::{BearingContact, HarmonicProblem, NonlinearElement, Workspace};
use gearsim::model::Model;
use gearsim::sim::model::{initial_state_from_hb, steady_state, GearedSystem};
use gearsim::sweep::{self, Direction, SweepOptions, SweepResult};
use num_complex::Complex64;
use std::path::Path;

const CASE: &str = include_str!("../cases/clearance.toml");

/// The shipped case with `from` replaced by `to` (each must occur).
fn variant(edits: &[(&str, &str)]) -> String {
    let mut text = CASE.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{from} not in cases/clearance.toml");
        text = text.replacen(from, to, 1);
    }
    text
}

fn model_of(text: &str) -> (case::LoadedCase, Model) {
    let loaded = case::parse(text, Path::new("clearance.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    (loaded, model)
}

fn sweep_of(text: &str) -> SweepResult {
    let (loaded, model) = model_of(text);
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.output_samples = 2048;
    sweep::run(&model, &opts).unwrap()
}

const CLEARANCE_LINE: &str = "radial_clearance_m = 1.0e-5";
const SPEEDS: (&str, &str) = ("speed_step_rpm = 100.0", "speed_step_rpm = 1000.0");

/// Every DSLR and bearing force of two sweeps, side by side.
fn values(r: &SweepResult) -> Vec<f64> {
    r.branches
        .iter()
        .flat_map(|b| b.points.iter())
        .flat_map(|p| {
            let v = p.values().expect("every point converges");
            let mut out = vec![v.meshes[0].dslr_max, v.meshes[0].dslr_min];
            for b in &v.bearings {
                out.extend([b.static_force_n, b.dynamic_force_n, b.max_force_n]);
            }
            out
        })
        .collect()
}

#[test]
fn zero_clearance_is_the_linear_bearing_and_a_vanishing_one_tends_to_it() {
    let linear = sweep_of(&variant(&[(CLEARANCE_LINE, ""), SPEEDS]));
    let zero = sweep_of(&variant(&[
        (CLEARANCE_LINE, "radial_clearance_m = 0.0"),
        SPEEDS,
    ]));
    // Bit for bit: a zero clearance builds no element.
    assert_eq!(values(&linear), values(&zero));
    // A clearance of 1e-15 m goes through the element, the condensation with two more
    // coordinates, AFT and the Floquet channels: it must land on the linear bearing to within
    // k c / F ~ 2e9 x 1e-15 / 1e3 = 2e-9 of the forces (measured below 1e-8).
    let tiny = sweep_of(&variant(&[
        (CLEARANCE_LINE, "radial_clearance_m = 1.0e-15"),
        SPEEDS,
    ]));
    let (a, b) = (values(&linear), values(&tiny));
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs() / x.abs().max(1.0))
        .fold(0.0, f64::max);
    println!("1e-15 m clearance against the linear bearing: worst relative difference {worst:.3e}");
    assert!(worst < 1e-6, "{worst}");
}

/// The element's Jacobian is that of its sampled residual: central differences of the
/// residual of a two-coordinate problem whose orbit crosses the clearance circle.
#[test]
fn clearance_jacobian_matches_finite_differences() {
    let h = 4;
    let nh = 2 * h + 1;
    let zc = Complex64::new(0.0, 0.0);
    let k = 1.0e8;
    let alpha = |z: Complex64| {
        vec![
            z,
            Complex64::new(0.2e-8, 0.0),
            Complex64::new(0.2e-8, 0.0),
            z,
        ]
    };
    let mut receptance = vec![alpha(Complex64::new(0.7e-8, -0.1e-8)); h + 1];
    receptance[0] = alpha(Complex64::new(1.0e-8, 0.0));
    let linear_response = vec![vec![zc, zc]; h + 1];
    let element = NonlinearElement::Bearing(BearingContact {
        coordinates: [0, 1],
        law: gearsim::elements::bearing::RadialClearance {
            stiffness_n_per_m: k,
            clearance_m: 1.0e-5,
        },
    });
    let problem =
        HarmonicProblem::new(h, vec![element], 100.0, receptance, linear_response).unwrap();
    // An orbit of radius about 1.2e-5 around an offset centre: in and out of contact.
    let mut x = vec![0.0; 2 * nh];
    x[0] = 0.3e-5;
    x[1] = 1.0e-5;
    x[2] = 0.2e-5;
    x[3] = 0.1e-5;
    x[nh] = -0.2e-5;
    x[nh + 1] = 0.1e-5;
    x[nh + 2] = -1.0e-5;
    x[nh + 5] = 0.05e-5;
    let n = x.len();
    let mut ws = Workspace::new(&problem);
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    problem
        .residual(&x, &mut r, Some(&mut jac), &mut ws)
        .unwrap();
    let mut worst: f64 = 0.0;
    let step = 1e-11;
    for c in 0..n {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[c] += step;
        xm[c] -= step;
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        problem.residual(&xp, &mut rp, None, &mut ws).unwrap();
        problem.residual(&xm, &mut rm, None, &mut ws).unwrap();
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * step);
            worst = worst.max((fd - jac[i * n + c]).abs());
        }
    }
    println!("clearance Jacobian against central differences: worst |difference| {worst:.3e}");
    // The Jacobian entries are O(1) (I + alpha dG/dQ with alpha k ~ 1); the sampled map is
    // smooth between the samples' crossings of r = c, so differences of 1e-11 m agree to
    // about 1e-5 (truncation and round-off of the differences).
    assert!(worst < 1e-4, "{worst}");
}

/// Static closed form: with (almost) no excitation the pinion journal, carrying the mesh load
/// W along the line of action and a preload P across it, sits on the race at c + |F|/k along
/// F = (P, W) (signs: the force the journal puts on the race), the displacement of a linear
/// bearing shifted by the clearance.
#[test]
fn a_loaded_journal_deflects_clearance_plus_force_over_stiffness() {
    let preload = 400.0;
    let text = variant(&[
        ("peak_to_peak_m = 2.479e-6", "peak_to_peak_m = 1e-12"),
        (
            CLEARANCE_LINE,
            &format!("{CLEARANCE_LINE}\npreload_n = [{preload}, 0.0]"),
        ),
        SPEEDS,
    ]);
    let (loaded, model) = model_of(&text);
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    let result = sweep::run(&model, &opts).unwrap();
    let p = &result.branches[0].points[0];
    let v = p.values().unwrap();
    let bearing = &v.bearings[0];
    let contact = bearing.clearance.unwrap();
    let (k, c) = (2e9, 1e-5);
    // The pinion is a rigid body on this one bearing: the bearing carries the mesh load and
    // the preload, |F| = sqrt(W^2 + P^2).
    let w: f64 = 1147.5;
    let f = w.hypot(preload);
    println!(
        "static bearing force {:.9e} N (closed form {f:.9e}), journal radius {:.9e} m (closed form {:.9e})",
        bearing.static_force_n,
        contact.max_eccentricity_m,
        c + f / k
    );
    assert!((bearing.static_force_n - f).abs() < 1e-6 * f);
    // The 1e-12 m STE (the smallest the case accepts) moves the journal by less than 1e-12 m.
    assert!((contact.max_eccentricity_m - (c + f / k)).abs() < 1e-7 * c);
    assert!((contact.max_radial_force_n - f).abs() < 1e-5 * f);
    assert_eq!(contact.contact_fraction, 1.0);
    // Direction of the displacement: along the static bearing force, read from the HB
    // coefficients of the bearing coordinates (after the mesh coordinate).
    let nh = 2 * result.harmonics + 1;
    let (ux, uy) = (p.coefficients[nh], p.coefficients[2 * nh]);
    let r = ux.hypot(uy);
    println!("journal mean (ux, uy) = ({ux:.6e}, {uy:.6e}) m");
    assert!(((ux / r).abs() - preload / f).abs() < 1e-6 && ((uy / r).abs() - w / f).abs() < 1e-6);
}

/// Harmonic balance against the time integration of the same model at speeds where the
/// journal rides on the race all the time (5 000 rpm) and where it leaves it for about 20 % of
/// the period (6 200 rpm): max DSLR, and the journal's position at the end of a period.
#[test]
fn harmonic_balance_matches_time_integration_where_the_journal_leaves_the_race() {
    let text = variant(&[
        ("speed_start_rpm = 4000.0", "speed_start_rpm = 5000.0"),
        ("speed_step_rpm = 100.0", "speed_step_rpm = 1200.0"),
        ("speed_stop_rpm = 8000.0", "speed_stop_rpm = 6200.0"),
        ("harmonics = 12", "harmonics = 24"),
    ]);
    let (loaded, model) = model_of(&text);
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.output_samples = 4096;
    let result = sweep::run(&model, &opts).unwrap();
    let up = result
        .branches
        .iter()
        .find(|b| b.direction == Direction::Up)
        .unwrap();
    let nh = 2 * result.harmonics + 1;
    let bearing = &model.bearings[0];
    let mut left_race = false;
    for p in &up.points {
        let v = p.values().expect("HB converged");
        assert!(p.is_periodic());
        let contact = v.bearings[0].clearance.unwrap();
        left_race |= contact.contact_fraction < 0.9;
        let y0 = initial_state_from_hb(&model, p.speed_rpm, &p.coefficients).unwrap();
        let rest = GearedSystem::static_state(&model).unwrap();
        let y0: Vec<f64> = y0
            .iter()
            .zip(&rest)
            .map(|(a, r)| a + 0.01 * (a - r))
            .collect();
        let tol = GearedSystem::suggested_tolerances(&model, p.speed_rpm, 1e-10);
        let ss = steady_state(&model, p.speed_rpm, 200, 5, tol, Some(y0)).unwrap();
        let (hb, td) = (v.meshes[0].dslr_max, ss.dslr_max(0));
        // The journal at the end of the run (phase 0 of the period) against the HB series
        // there, x(0) = X_0 + sum Re X_k.
        let at_zero = |c: usize| {
            let s = &p.coefficients[c * nh..(c + 1) * nh];
            s[0] + (1..=result.harmonics).map(|k| s[2 * k - 1]).sum::<f64>()
        };
        let (hx, hy) = (at_zero(1), at_zero(2));
        let (tx, ty) = (ss.final_state[bearing.dof_x], ss.final_state[bearing.dof_y]);
        let position = (hx - tx).hypot(hy - ty);
        // Scale of the journal's motion: how far its orbit reaches beyond the clearance.
        let reach = contact.max_eccentricity_m - 1e-5;
        println!(
            "{:6.0} rpm contact {:.3}: DSLR HB {hb:.6} TD {td:.6} (rel {:.2e}); journal at t = 0 HB ({hx:.6e}, {hy:.6e}) TD ({tx:.6e}, {ty:.6e}), |diff| / reach {:.2e}; period-1 in TD {}",
            p.speed_rpm,
            contact.contact_fraction,
            (hb - td).abs() / hb,
            position / reach,
            ss.period_one
        );
        assert!(
            ss.period_one,
            "the time response must be period-1 at {} rpm",
            p.speed_rpm
        );
        // 1e-3: the criterion. What separates the two is the truncation at 24 mesh
        // harmonics (the radial kink's spectrum falls like 1/h^2) and the AFT aliasing.
        assert!((hb - td).abs() < 1e-3 * hb, "DSLR {hb} vs {td}");
        assert!(
            position < 1e-2 * reach,
            "journal {position} m apart (reach {reach} m)"
        );
    }
    assert!(
        left_race,
        "the check must cover a speed where the journal leaves the race"
    );
}

#[test]
fn bad_clearance_input_is_named() {
    let cases = [
        (
            "radial_clearance_m = -1.0e-5",
            "bearings[0].radial_clearance_m",
            ">= 0",
        ),
        (
            "radial_clearance_m = nan",
            "bearings[0].radial_clearance_m",
            "finite",
        ),
        (
            "radial_clearance_m = 1.0e-5\npreload_n = [inf, 0.0]",
            "bearings[0].preload_n",
            "finite",
        ),
        (
            "radial_clearance_m = 1.0e-5\nkxy_n_per_m = 1e6",
            "bearings[0].radial_clearance_m",
            "cross-coupled",
        ),
    ];
    for (line, field, words) in cases {
        let text = variant(&[(CLEARANCE_LINE, line)]);
        let err = case::parse(&text, Path::new("clearance.toml"))
            .err()
            .unwrap_or_else(|| panic!("{line} was accepted"))
            .to_string();
        assert!(err.contains(field) && err.contains(words), "{line}: {err}");
    }
    let anisotropic = variant(&[("kyy_n_per_m = 2e9", "kyy_n_per_m = 3e9")]);
    let err = match case::parse(&anisotropic, Path::new("clearance.toml")) {
        Ok(_) => panic!("an anisotropic bearing in clearance is refused"),
        Err(e) => e.to_string(),
    };
    assert!(
        err.contains("radial_clearance_m") && err.contains("kyy_n_per_m"),
        "{err}"
    );
}
