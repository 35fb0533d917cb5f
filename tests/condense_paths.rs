//! The condensation's fast path (one band LU per independent group of a shaft block, assembled
//! from parts stored once per sweep: `Condensation::at`) against the reference path (one band
//! LU per whole shaft block assembled from the dense matrices: `Condensation::at_reference`),
//! on every shipped case and on cases made to exercise gyroscopic coupling, non-proportional
//! and cross-coupled bearing damping and a soft, strongly coupled rotor. Both solve the same
//! equations; the fast path performs the same floating-point operations in the same order
//! (docs/sweep.md, "Speed"), so the bound 1e-9 relative to the largest magnitude of each
//! quantity (the bound on results) has orders of magnitude to spare.

use std::path::Path;

use gearsim::case::{self, Case};
use gearsim::condense::{Condensation, SpeedPoint, TAYLOR_ORDER};
use gearsim::model::Model;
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

/// Compares both paths on `model` at `speeds`, observing every dof; returns the worst.
fn check_model(name: &str, model: &Model, speeds: &[f64]) -> f64 {
    let observed: Vec<usize> = (0..model.dof_count()).collect();
    let cond = Condensation::new(model, observed, 0).expect("condensation builds");
    eprintln!(
        "{name}: groups (order, half-bandwidth) per shaft {:?}",
        cond.block_groups()
    );
    let mut worst = 0.0_f64;
    for &speed in speeds {
        let (fast, reference) = (cond.at(speed), cond.at_reference(speed));
        match (fast, reference) {
            (Ok(fast), Ok(reference)) => {
                let (d, what) = compare(&fast, &reference);
                assert!(
                    d <= TOLERANCE,
                    "{name} at {speed} rpm: {what} differs by {d:e} relative"
                );
                worst = worst.max(d);
            }
            (Err(a), Err(b)) => assert_eq!(
                a.to_string().split(':').next(),
                b.to_string().split(':').next(),
                "{name} at {speed} rpm: both paths fail, in the same place"
            ),
            (a, b) => panic!(
                "{name} at {speed} rpm: one path fails: fast {:?}, reference {:?}",
                a.err(),
                b.err()
            ),
        }
    }
    eprintln!("{name}: worst relative difference fast vs reference {worst:e}");
    worst
}

fn shipped(name: &str) {
    let loaded = case::load(Path::new(&format!("cases/{name}.toml"))).expect("case loads");
    let model = Model::from_case(&loaded).expect("model builds");
    check_model(name, &model, &speeds(loaded.case()));
}

#[test]
fn fast_condensation_matches_reference_kubo() {
    shipped("kubo");
}

#[test]
fn fast_condensation_matches_reference_light_pair() {
    shipped("light_pair");
}

#[test]
fn fast_condensation_matches_reference_lin() {
    shipped("lin");
}

#[test]
fn fast_condensation_matches_reference_munro() {
    shipped("munro");
}

#[test]
fn fast_condensation_matches_reference_three_branches() {
    shipped("three_branches");
}

#[test]
fn fast_condensation_matches_reference_two_stage() {
    shipped("two_stage");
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
    check_model("gyroscopic kubo", &model, &speeds);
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

/// Largest relative difference between the condensation's speed derivatives
/// (`Condensation::at_with_slope`, orders 1..=TAYLOR_ORDER) and Richardson-extrapolated
/// central differences at `speeds`, over every harmonic of the receptance and linear
/// response: order 1 against the difference quotient of the reference path's values, each
/// higher order against the quotient of the order below it at the neighbouring speeds (a
/// first difference, well conditioned, instead of an n-th one). The problem given with the
/// derivatives must be that of `Condensation::at` bit for bit.
///
/// Step 1e-4 of the speed: against a resonance of half-power width 2 zeta s (zeta >= 0.005 on
/// the shipped cases, so >= 1e-2 s) the extrapolated difference is accurate to about
/// (h / width)^4 ~ 1e-8, and its round-off is about 1e-16 width / h ~ 1e-14, both relative to
/// the derivative's largest magnitude.
fn check_slope(name: &str, model: &Model, speeds: &[f64]) -> f64 {
    let observed: Vec<usize> = model
        .bearings
        .iter()
        .flat_map(|b| [b.dof_x, b.dof_y])
        .collect();
    let cond = Condensation::new(model, observed, 0).expect("condensation builds");
    let mut worst = 0.0_f64;
    let mut largest = 0.0_f64;
    for &speed in speeds {
        let (point, slope) = match cond.at_with_slope(speed) {
            Ok(found) => found,
            Err(e) => {
                assert!(cond.at(speed).is_err(), "{name} at {speed} rpm: {e}");
                continue;
            }
        };
        assert_eq!(
            point.problem,
            cond.at(speed).expect("same point").problem,
            "{name} at {speed} rpm: the problem given with the slope is that of `at`"
        );
        assert_eq!(slope.receptance.len(), TAYLOR_ORDER);
        let h = 1e-4 * speed;
        let offsets = [h, -h, 0.5 * h, -0.5 * h];
        let values: Vec<_> = offsets
            .iter()
            .map(|d| {
                cond.at_reference(speed + d)
                    .expect("neighbour condenses")
                    .problem
            })
            .collect();
        let slopes: Vec<_> = offsets
            .iter()
            .map(|d| {
                cond.at_with_slope(speed + d)
                    .expect("neighbour condenses")
                    .1
            })
            .collect();
        // (4 narrow - wide) / 3 of the central quotients of f at the four neighbours.
        let richardson = |f: &dyn Fn(usize) -> Vec<Complex64>| -> Vec<Complex64> {
            let (p1, m1, p2, m2) = (f(0), f(1), f(2), f(3));
            (0..p1.len())
                .map(|i| {
                    let wide = (p1[i] - m1[i]) / (2.0 * h);
                    let narrow = (p2[i] - m2[i]) / h;
                    (4.0 * narrow - wide) / 3.0
                })
                .collect()
        };
        for k in 0..=point.problem.harmonics {
            for order in 1..=TAYLOR_ORDER {
                let (receptance, linear_response) = if order == 1 {
                    (
                        richardson(&|i| values[i].receptance[k].clone()),
                        richardson(&|i| values[i].linear_response[k].clone()),
                    )
                } else {
                    (
                        richardson(&|i| slopes[i].receptance[order - 2][k].clone()),
                        richardson(&|i| slopes[i].linear_response[order - 2][k].clone()),
                    )
                };
                let d = relative_difference(&slope.receptance[order - 1][k], &receptance).max(
                    relative_difference(&slope.linear_response[order - 1][k], &linear_response),
                );
                assert!(
                    d <= SLOPE_TOLERANCE,
                    "{name} at {speed} rpm, harmonic {k}: derivative of order {order} off by {d:e}"
                );
                worst = worst.max(d);
            }
            largest = slope.receptance[0][k]
                .iter()
                .chain(&slope.linear_response[0][k])
                .map(|z| z.norm())
                .fold(largest, f64::max);
        }
        let w_rate = (values[0].fundamental_rad_s - values[1].fundamental_rad_s) / (2.0 * h);
        assert!((slope.fundamental_rad_s - w_rate).abs() <= 1e-9 * w_rate);
    }
    assert!(largest > 0.0, "{name}: the slope is not identically zero");
    eprintln!(
        "{name}: worst relative difference of the speed derivatives against the difference quotients {worst:e}"
    );
    worst
}

/// Bound on the derivatives against the extrapolated difference quotients (see
/// `check_slope`).
const SLOPE_TOLERANCE: f64 = 1e-6;

#[test]
fn speed_slope_matches_difference_quotient_on_shipped_cases() {
    for name in [
        "kubo",
        "light_pair",
        "lin",
        "munro",
        "three_branches",
        "two_stage",
        "idler",
        "varying_stiffness",
    ] {
        let loaded = case::load(Path::new(&format!("cases/{name}.toml"))).expect("case loads");
        let model = Model::from_case(&loaded).expect("model builds");
        let speeds: Vec<f64> = speeds(loaded.case()).into_iter().step_by(4).collect();
        let worst = check_slope(name, &model, &speeds);
        assert!(worst <= SLOPE_TOLERANCE, "{name}: slope off by {worst:e}");
    }
}

/// The slope with gyroscopic coupling (d Omega / d speed), non-proportional damping and an
/// unbalance (whose force u W^2 changes with the speed): the variant of
/// `fast_condensation_matches_reference_gyroscopic_non_proportional`.
#[test]
fn speed_slope_matches_difference_quotient_gyroscopic_unbalance() {
    let loaded = case::load(Path::new("cases/kubo.toml"))
        .expect("case loads")
        .edit(|c| {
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
    let speeds: Vec<f64> = (0..25).map(|i| 100.0 + 2500.0 * i as f64).collect();
    let worst = check_slope("gyroscopic kubo", &model, &speeds);
    assert!(worst <= SLOPE_TOLERANCE, "slope off by {worst:e}");
}
