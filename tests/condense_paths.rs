//! The condensation's fast path (one band LU per independent group of a shaft block, assembled
//! from parts stored once per sweep: `Condensation::at`) against the reference path (one band
//! LU per whole shaft block assembled from the dense matrices: `Condensation::at_reference`),
//! on every shipped case and on cases made to exercise gyroscopic coupling, non-proportional
//! and cross-coupled bearing damping and a soft, strongly coupled rotor. Both solve the same
//! equations; the fast path performs the same floating-point operations in the same order
//! (docs/sweep.md, "Speed"), so the bound 1e-9 relative to the largest magnitude of each
//! quantity (the bound on results) has orders of magnitude to spare. Where a group
//! is on its pole-residue form (src/pole_residue.rs) the fast path is a different, equally
//! exact expansion: there the bound is what is tested.

use std::path::Path;

use gearsim::case::{self, Case};
use gearsim::condense::{Condensation, SpeedPoint};
use gearsim::model::Model;
use gearsim::sweep::observed_dofs;
use num_complex::Complex64;

/// The bound of issue 11 on any change of results.
const TOLERANCE: f64 = 1e-9;

/// max |a - b| / max |b| over one quantity (0 when both are zero).
fn relative_difference(a: &[Complex64], b: &[Complex64]) -> f64 {
    assert_eq!(a.len(), b.len(), "same layout");
    let scale = b.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let diff = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm())
        .fold(0.0, f64::max);
    // f64::max ignores NaN: a non-finite result must fail, not vanish.
    assert!(
        a.iter()
            .chain(b)
            .all(|z| z.re.is_finite() && z.im.is_finite()),
        "non-finite values"
    );
    if scale == 0.0 {
        diff
    } else {
        diff / scale
    }
}

/// Largest relative difference of receptance, linear response and recovery over all
/// harmonics of two speed points, with the name of the quantity.
fn compare(fast: &SpeedPoint, reference: &SpeedPoint) -> (f64, String) {
    let mut worst = (0.0, String::new());
    let mut check = |what: String, a: &[Complex64], b: &[Complex64]| {
        let d = relative_difference(a, b);
        if d > worst.0 || worst.1.is_empty() {
            worst = (d, what);
        }
    };
    let h = reference.problem.harmonics;
    assert_eq!(fast.problem.harmonics, h);
    for k in 0..=h {
        check(
            format!("receptance at harmonic {k}"),
            &fast.problem.receptance[k],
            &reference.problem.receptance[k],
        );
        check(
            format!("linear response at harmonic {k}"),
            &fast.problem.linear_response[k],
            &reference.problem.linear_response[k],
        );
        check(
            format!("recovered linear response at harmonic {k}"),
            &fast.recovery[k].x_lin,
            &reference.recovery[k].x_lin,
        );
        check(
            format!("recovered correction response at harmonic {k}"),
            &fast.recovery[k].x_w,
            &reference.recovery[k].x_w,
        );
    }
    worst
}

/// Speeds over the case's range and beyond it (to the double of its top speed), 97 of them so
/// that every case has points next to its resonances.
fn speeds(case: &Case) -> Vec<f64> {
    let a = &case.analysis;
    let (lo, hi) = (a.speed_start_rpm.max(1.0), 2.0 * a.speed_stop_rpm);
    (0..97).map(|i| lo + (hi - lo) * i as f64 / 96.0).collect()
}

/// Compares both paths on `model` at `speeds`, observing every dof and then the dof a sweep
/// observes (with few observed dof the FE shafts' bending groups take their pole-residue
/// forms, docs/sweep.md "Speed"); also checks that the problem alone (`problem_at`, what the
/// continuation asks for) is `at`'s problem bit for bit. Returns the worst difference and the
/// number of groups on pole-residue forms at harmonic 1 with the sweep's observed dof.
fn check_model(name: &str, model: &Model, speeds: &[f64]) -> (f64, usize) {
    let mut worst = 0.0_f64;
    let mut forms = 0;
    let every: Vec<usize> = (0..model.dof_count()).collect();
    for (set, observed) in [("every dof", every), ("sweep's dof", observed_dofs(model))] {
        let cond = Condensation::new(model, observed, 0).expect("condensation builds");
        let on_forms: usize = cond.pole_residue_groups(1).iter().sum();
        eprintln!(
            "{name}, {set}: groups (order, half-bandwidth) per shaft {:?}, {on_forms} on pole-residue forms",
            cond.block_groups()
        );
        forms = on_forms;
        let mut worst_set = 0.0_f64;
        let mut worst_what = String::new();
        for &speed in speeds {
            let (fast, reference) = (cond.at(speed), cond.at_reference(speed));
            match (fast, reference) {
                (Ok(fast), Ok(reference)) => {
                    let (d, what) = compare(&fast, &reference);
                    assert!(
                        d <= TOLERANCE,
                        "{name} ({set}) at {speed} rpm: {what} differs by {d:e} relative"
                    );
                    if d > worst_set {
                        worst_set = d;
                        worst_what = format!("{what} at {speed:.0} rpm");
                    }
                    let alone = cond.problem_at(speed).expect("the problem alone");
                    assert_eq!(alone.receptance, fast.problem.receptance, "{name} {speed}");
                    assert_eq!(
                        alone.linear_response, fast.problem.linear_response,
                        "{name} {speed}"
                    );
                }
                (Err(a), Err(b)) => assert_eq!(
                    a.to_string().split(':').next(),
                    b.to_string().split(':').next(),
                    "{name} ({set}) at {speed} rpm: both paths fail, in the same place"
                ),
                (a, b) => panic!(
                    "{name} ({set}) at {speed} rpm: one path fails: fast {:?}, reference {:?}",
                    a.err(),
                    b.err()
                ),
            }
        }
        eprintln!(
            "{name}, {set}: worst relative difference fast vs reference {worst_set:e} ({worst_what})"
        );
        worst = worst.max(worst_set);
    }
    (worst, forms)
}

/// Checks shipped case `name`; `fe_shafts`: its shafts are FE beams whose bending groups must
/// be on pole-residue forms with the sweep's observed dof (so that the forms are what is
/// tested, not only the band path).
fn shipped_with(name: &str, fe_shafts: bool) {
    let loaded = case::load(Path::new(&format!("cases/{name}.toml"))).expect("case loads");
    let model = Model::from_case(&loaded).expect("model builds");
    let (_, forms) = check_model(name, &model, &speeds(loaded.case()));
    if fe_shafts {
        assert!(forms > 0, "{name}: no group on a pole-residue form");
    }
}

fn shipped(name: &str) {
    shipped_with(name, false);
}

#[test]
fn fast_condensation_matches_reference_kubo() {
    shipped_with("kubo", true);
}

#[test]
fn fast_condensation_matches_reference_light_pair() {
    shipped("light_pair");
}

#[test]
fn fast_condensation_matches_reference_lin() {
    shipped_with("lin", true);
}

#[test]
fn fast_condensation_matches_reference_munro() {
    shipped_with("munro", true);
}

#[test]
fn fast_condensation_matches_reference_three_branches() {
    shipped("three_branches");
}

#[test]
fn fast_condensation_matches_reference_two_stage() {
    shipped_with("two_stage", true);
}

#[test]
fn fast_condensation_matches_reference_idler() {
    shipped("idler");
}

#[test]
fn fast_condensation_matches_reference_varying_stiffness() {
    shipped("varying_stiffness");
}

/// Kubo with heavy, wide gears (polar inertia 100x) on soft bearings with cross-coupled and
/// unequal, non-proportional damping and an unbalance, swept to 60 000 rpm: the gyroscopic
/// terms couple the two bending planes with the speed, the damping is not a combination of M
/// and K, and the groups of the fast path are then the whole bending motion.
#[test]
fn fast_condensation_matches_reference_gyroscopic_non_proportional() {
    let loaded = case::load(Path::new("cases/kubo.toml"))
        .expect("case loads")
        .edit(|c| {
            // The unbalance makes the fundamental the shaft speed: 2 mesh harmonics of the
            // 25-tooth pair are 50 harmonics of it.
            c.analysis.harmonics = 2;
            for g in &mut c.gears {
                g.polar_inertia_kg_m2 = Some(0.1);
                g.diametral_inertia_kg_m2 = Some(0.05);
                g.unbalance_kg_m = 1e-4;
            }
            for (i, b) in c.bearings.iter_mut().enumerate() {
                b.kxx_n_per_m = 2e7 * (1.0 + i as f64);
                b.kyy_n_per_m = 3e7;
                b.kxy_n_per_m = 4e6;
                b.kyx_n_per_m = -4e6;
                b.cxx_n_s_per_m = 300.0;
                b.cyy_n_s_per_m = 1200.0;
                b.cxy_n_s_per_m = 150.0;
                b.cyx_n_s_per_m = -80.0;
            }
        })
        .expect("edited case is valid");
    let model = Model::from_case(&loaded).expect("model builds");
    let speeds: Vec<f64> = (0..121).map(|i| 100.0 + 500.0 * i as f64).collect();
    let (_, forms) = check_model("gyroscopic kubo", &model, &speeds);
    assert!(
        forms > 0,
        "gyroscopic kubo: no group on a pole-residue form"
    );
}

/// A light pair whose second bearing has no damping in y: mutation #1516 of the seeded tier
/// (tests/mutations.rs), whose sweep once panicked in the fast path (a harmonic whose solve
/// failed did not give its band storage back, and the next harmonic on the same buffers
/// indexed an empty matrix). The mutation tier is the check that reaches the failing
/// condensation; here the same sweep must end in a result or an error, and both paths must
/// agree, failures included, with the sweep's observed dof, in both speed orders on one
/// condensation's pooled buffers.
#[test]
fn fast_condensation_recovers_after_a_failed_harmonic() {
    let loaded = case::load(Path::new("cases/light_pair.toml"))
        .expect("case loads")
        .edit(|c| {
            c.bearings[1].cyy_n_s_per_m = 0.0;
            let a = &mut c.analysis;
            a.speed_step_rpm = (a.speed_stop_rpm - a.speed_start_rpm) / 4.0;
            a.time_history_speeds_rpm.clear();
        })
        .expect("edited case is valid");
    let model = Model::from_case(&loaded).expect("model builds");
    let mut opts = gearsim::sweep::SweepOptions::from_analysis(&loaded.case().analysis);
    opts.time_history_speeds_rpm.clear();
    // A result or an error, never a panic.
    let outcome = gearsim::sweep::run(&model, &opts);
    eprintln!(
        "light_pair without y damping: sweep {}",
        match &outcome {
            Ok(_) => "ran".to_string(),
            Err(e) => format!("failed: {e}"),
        }
    );
    let observed: Vec<usize> = model
        .bearings
        .iter()
        .flat_map(|b| [b.dof_x, b.dof_y])
        .collect();
    let cond = Condensation::new(&model, observed, 0).expect("condensation builds");
    let mut failures = 0;
    let speeds = speeds(loaded.case());
    for &speed in speeds.iter().chain(speeds.iter().rev()) {
        let (fast, reference) = (cond.at(speed), cond.at_reference(speed));
        assert_eq!(fast.is_ok(), reference.is_ok(), "at {speed} rpm");
        failures += fast.is_err() as usize;
        if let (Ok(fast), Ok(reference)) = (fast, reference) {
            let (d, what) = compare(&fast, &reference);
            assert!(d <= TOLERANCE, "at {speed} rpm: {what} differs by {d:e}");
        }
    }
    eprintln!(
        "light_pair without y damping: {failures} of {} condensations fail on both paths",
        2 * speeds.len()
    );
}

/// The recovered linear response x_lin of the sweep's observed dof against a direct dense
/// solve of the whole coupled linear system (D + sum_j kappa_j w_j w_j^T) x = F - sum_j
/// kappa_j e_j w_j, which has no Woodbury step and so none of its cancellation: both paths'
/// differences from it, at every harmonic of 97 speeds. Where the mesh makes x_lin a small
/// difference of large terms (bearing responses near a resonance) both paths lose digits to
/// round-off; the pole-residue forms must lose no more than a few times what the band LU
/// loses, and both stay within the 1e-9.
fn check_against_direct_solve(name: &str, model: &Model, speeds: &[f64]) {
    use faer::{c64, Mat};
    let observed = observed_dofs(model);
    let cond = Condensation::new(model, observed.clone(), 0).expect("condensation builds");
    assert!(model.bearings.iter().all(|b| b.clearance.is_none()));
    let n = model.dof_count();
    let (mut worst_fast, mut worst_reference) = (0.0_f64, 0.0_f64);
    let mut compared = 0;
    for &speed in speeds {
        let (Ok(fast), Ok(reference)) = (cond.at(speed), cond.at_reference(speed)) else {
            continue;
        };
        compared += 1;
        let spin = Model::reference_speed_rad_s(speed);
        for k in 1..=cond.harmonics() {
            let w = k as f64 * cond.fundamental_rad_s(speed);
            let order = k as f64 * cond.fundamental().value();
            let mut d = Mat::<c64>::zeros(n, n);
            let mut rhs = Mat::<c64>::zeros(n, 1);
            for shaft in &model.shafts {
                let b = &shaft.block;
                let omega = shaft.speed_ratio * spin;
                let r = shaft.dofs.clone();
                for i in 0..r.len() {
                    for j in 0..r.len() {
                        d[(r.start + i, r.start + j)] = c64::new(
                            b.stiffness[(i, j)] - w * w * b.mass[(i, j)],
                            b.hysteretic[(i, j)]
                                + w * (b.damping[(i, j)] + omega * b.gyroscopic[(i, j)]),
                        );
                    }
                }
            }
            for (j, mesh) in model.meshes.iter().enumerate() {
                let kappa = c64::new(mesh.stiffness_n_per_m, w * mesh.damping_n_s_per_m);
                let e = fast.excitation[k][j];
                for &(a, ca) in &mesh.coupling {
                    rhs[(a, 0)] -= kappa * e * ca;
                    for &(b, cb) in &mesh.coupling {
                        d[(a, b)] += kappa * ca * cb;
                    }
                }
            }
            for f in &model.forces {
                if (f.frequency.value() - order).abs() <= 1e-12 * order {
                    let scale = if f.unbalance {
                        let ws = model.shafts[f.shaft].speed_ratio * spin;
                        ws * ws
                    } else {
                        1.0
                    };
                    rhs[(f.dof, 0)] += f.amplitude * scale;
                }
            }
            use faer::linalg::solvers::Solve;
            d.partial_piv_lu().solve_in_place(rhs.as_mut());
            let direct: Vec<Complex64> = observed.iter().map(|&i| rhs[(i, 0)]).collect();
            worst_fast = worst_fast.max(relative_difference(&fast.recovery[k].x_lin, &direct));
            worst_reference =
                worst_reference.max(relative_difference(&reference.recovery[k].x_lin, &direct));
        }
    }
    eprintln!(
        "{name}: x_lin against the direct coupled solve: fast {worst_fast:e}, band reference {worst_reference:e} ({compared} speeds)"
    );
    assert!(
        compared >= speeds.len() / 2,
        "{name}: too few speeds compared"
    );
    assert!(worst_fast <= TOLERANCE && worst_reference <= TOLERANCE);
    assert!(
        worst_fast <= 10.0 * worst_reference.max(1e-13),
        "{name}: the fast path loses more than 10x the band LU's digits"
    );
}

#[test]
fn recovered_response_matches_a_direct_coupled_solve() {
    for name in ["kubo", "munro", "lin"] {
        let loaded = case::load(Path::new(&format!("cases/{name}.toml"))).expect("case loads");
        let model = Model::from_case(&loaded).expect("model builds");
        check_against_direct_solve(name, &model, &speeds(loaded.case()));
    }
}
