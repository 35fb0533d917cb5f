//! Harmonic balance against time integration of the same model where the teeth separate
//! (DESIGN.md "Verification", issue 3): a light-damped pair of rigid gears with backlash and a
//! jump, dslr_max within 1 % at every checked point whose time response is period-1.

use gearsim::case;
use gearsim::model::Model;
use gearsim::sim::model::{initial_state_from_hb, steady_state, GearedSystem};
use gearsim::sweep::{self, Direction, SweepOptions};
use std::path::Path;

/// Two rigid gears (single-node shafts, no segments) on stiff bearings: Kubo's gears (25/25
/// teeth, I = 1.152e-3 kg m^2, r_b = 47 mm, W = 2295 N, rectangular STE of 2.479 um, contact
/// ratio 1.56) with k_h = 2.6e8 N/m, zeta = 0.03 and 0.1 mm backlash. The gear-pair mode is
/// sqrt(k_h / m_e) = 5.03 kHz (m_e = 0.261 kg), the main resonance near 12 000 rpm.
/// Bearings of 1e11 N/m (400 k_h: the lateral modes near 52 kHz stay ten times above the mesh
/// frequency) with 3e4 N s/m (zeta about 0.05 on them, so they settle in a few periods), and a
/// tilting stiffness of 1e7 N m/rad (tilt modes near 21 kHz, uncoupled from the mesh): without
/// it a free rigid gear's tilt block -w^2 I_d + i w Omega G is exactly singular at w = 2 Omega
/// (I_p / I_d = 2), which a shaft-order harmonic hits (see the report on src/condense.rs).
/// 20 harmonics: the dead zone's spectrum decays like 1/h^2 once contact is lost, and the
/// rectangular STE like 1/h; the time-domain model sees the same 20-term STE.
fn case_text() -> String {
    case_text_with("backlash_m = 1.0e-4", "harmonics = 20", "")
}

/// The case text with the backlash line, the harmonics line and extra per-gear lines (added
/// to the pinion) chosen by the caller.
fn case_text_with(backlash: &str, harmonics: &str, pinion_extra: &str) -> String {
    let bearing = |name: &str, shaft: &str| {
        format!(
            "[[bearings]]\nname = \"{name}\"\nshaft = \"{shaft}\"\nnode = 0\nkxx_n_per_m = 1e11\nkyy_n_per_m = 1e11\ncxx_n_s_per_m = 3e4\ncyy_n_s_per_m = 3e4\ntilt_stiffness_n_m_per_rad = 1e7\n"
        )
    };
    let gear = |name: &str, shaft: &str, extra: &str| {
        format!(
            "[[gears]]\nname = \"{name}\"\nshaft = \"{shaft}\"\nnode = 0\nteeth = 25\npitch_diameter_m = 0.100\nbase_diameter_m = 0.094\nface_width_m = 0.015\nmass_kg = 0.925\npolar_inertia_kg_m2 = 1.152e-3\n{extra}"
        )
    };
    format!(
        r#"title = "two rigid gears, light damping"
[[materials]]
name = "steel"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7850.0
[[shafts]]
name = "pinion_shaft"
[[shafts]]
name = "gear_shaft"
position_m = [0.1, 0.0]
{}{}{}{}
[[meshes]]
name = "pair"
driver = "pinion"
driven = "gear"
mesh_stiffness_n_per_m = 2.6e8
damping_ratio = 0.03
{backlash}
static_load_n = 2295.0
[meshes.ste]
kind = "rectangular"
peak_to_peak_m = 2.479e-6
contact_ratio = 1.56
[analysis]
speed_start_rpm = 4000.0
speed_stop_rpm = 15000.0
speed_step_rpm = 100.0
{harmonics}
sweep = "both"
method = "newton"
tolerance = 1e-10
max_iterations = 60
"#,
        bearing("pinion_bearing", "pinion_shaft"),
        bearing("gear_bearing", "gear_shaft"),
        gear("pinion", "pinion_shaft", pinion_extra),
        gear("gear", "gear_shaft", ""),
    )
}

/// How a time integration starts.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Start {
    /// From the harmonic-balance state of the branch, its dynamic part scaled by 1.01 (a 1 %
    /// perturbation: small enough to stay in the basin of a stable orbit away from the folds,
    /// large enough that the orbit must attract the trajectory to be found again).
    HbPerturbed,
    /// From the static contact equilibrium at rest (the plain transient).
    Rest,
}

struct Check {
    speed_rpm: f64,
    branch: Direction,
    start: Start,
}

#[test]
fn harmonic_balance_matches_time_integration_where_teeth_separate() {
    let loaded = case::parse(&case_text(), Path::new("two_rigid_gears.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    // Fine output sampling, so that the sampled maximum of F is not what limits the comparison
    // (4096 samples per mesh period resolve the 20th harmonic with 200 points).
    opts.output_samples = 4096;
    let result = sweep::run(&model, &opts).unwrap();
    let branch = |d: Direction| {
        result
            .branches
            .iter()
            .find(|b| b.direction == d)
            .expect("both sweep directions were asked for")
    };
    let (up, down) = (branch(Direction::Up), branch(Direction::Down));
    let dslr = |p: &gearsim::sweep::SpeedResult| {
        p.values().map(|v| v.meshes[0].dslr_max).unwrap_or(f64::NAN)
    };

    // The jump: speeds where both sweeps converged and their dslr_max differ by more than 5 %.
    let jump: Vec<f64> = up
        .points
        .iter()
        .zip(&down.points)
        .filter(|(u, d)| {
            u.is_periodic() && d.is_periodic() && (dslr(u) - dslr(d)).abs() > 0.05 * dslr(u)
        })
        .map(|(u, _)| u.speed_rpm)
        .collect();
    println!(
        "jump (up and down differ by > 5 %): {} points, {:?} .. {:?} rpm",
        jump.len(),
        jump.first(),
        jump.last()
    );
    assert!(
        jump.len() >= 5,
        "the light-damped case must have a jump with hysteresis (at least 5 points of 100 rpm)"
    );
    // The upper branch of the jump is the one with the larger DSLR.
    let upper_dir = {
        let s = jump[jump.len() / 2];
        let at =
            |b: &gearsim::sweep::Branch| dslr(b.points.iter().find(|p| p.speed_rpm == s).unwrap());
        if at(up) > at(down) {
            Direction::Up
        } else {
            Direction::Down
        }
    };
    let lower_dir = if upper_dir == Direction::Up {
        Direction::Down
    } else {
        Direction::Up
    };

    // Points: three inside the jump range (away from its ends, where the orbits lose
    // stability at the folds) on each branch, started from the branch's HB state; and speeds
    // above the jump where only one branch exists and the teeth separate, started from rest.
    let mut checks = Vec::new();
    let inner = &jump[1..jump.len() - 1];
    for &f in &[0.2, 0.5, 0.8] {
        let s = inner[((inner.len() - 1) as f64 * f).round() as usize];
        for d in [upper_dir, lower_dir] {
            checks.push(Check {
                speed_rpm: s,
                branch: d,
                start: Start::HbPerturbed,
            });
        }
    }
    let top = *jump.last().unwrap();
    for s in [top + 400.0, top + 900.0, top + 1400.0, top + 1900.0] {
        checks.push(Check {
            speed_rpm: s,
            branch: Direction::Up,
            start: Start::Rest,
        });
    }

    println!(
        "speed_rpm branch start   regime       HB_dslr_max TD_dslr_max rel_diff   HB_dslr_min TD_dslr_min period_spread steps"
    );
    let mut separated_period_one = 0;
    let mut failures = Vec::new();
    for c in &checks {
        let b = branch(c.branch);
        let point = b
            .points
            .iter()
            .find(|p| p.speed_rpm == c.speed_rpm)
            .expect("checked speeds are sweep points");
        assert!(
            point.is_periodic(),
            "HB did not converge at {} rpm",
            c.speed_rpm
        );
        let values = point.values().unwrap();
        let hb_max = values.meshes[0].dslr_max;
        let hb_min = values.meshes[0].dslr_min;
        let regime = values.meshes[0].regime;
        let rest = GearedSystem::static_state(&model).unwrap();
        let y0 = match c.start {
            Start::Rest => rest,
            Start::HbPerturbed => {
                let y = initial_state_from_hb(&model, c.speed_rpm, &point.coefficients).unwrap();
                y.iter()
                    .zip(&rest)
                    .map(|(a, r)| a + 0.01 * (a - r))
                    .collect()
            }
        };
        // Relative tolerance 1e-9: the force error of the integration is then ~1e-7 W, far
        // below the 1 % being tested. 150 periods of transient: the gear-pair mode decays
        // by exp(-zeta w_n t) = exp(-0.03 x 31 600 x 150 T), below 1e-8 for T >= 0.17 ms, i.e.
        // every speed here, also from rest.
        let tol = GearedSystem::suggested_tolerances(&model, c.speed_rpm, 1e-9);
        let ss = steady_state(&model, c.speed_rpm, 150, 10, tol, Some(y0)).unwrap();
        let td_max = ss.dslr_max(0);
        let rel = (td_max - hb_max).abs() / hb_max;
        println!(
            "{:9.0} {:6} {:7} {:12} {hb_max:11.6} {td_max:11.6} {rel:10.3e} {hb_min:11.6} {:11.6} {:13.3e} {}",
            c.speed_rpm,
            c.branch.name(),
            format!("{:?}", c.start),
            format!("{regime:?}"),
            ss.dslr_min(0),
            ss.period_spread,
            ss.stats.accepted_steps
        );
        if !ss.period_one {
            println!("    not period-1 in the time domain: skipped");
            continue;
        }
        // 1 %: the issue's criterion. What separates the two solutions is the truncation of
        // the harmonic series at 20 terms (the time-domain model sees the same 20-term STE) and
        // the integration tolerance; both are far smaller, so a larger difference is a
        // different orbit or a wrong model, not round-off.
        if rel > 0.01 {
            failures.push(format!(
                "{} rpm ({} branch, start {:?}): HB {hb_max:.6} vs time domain {td_max:.6}",
                c.speed_rpm,
                c.branch.name(),
                c.start
            ));
        }
        if regime != gearsim::hb::ContactRegime::NoImpact {
            separated_period_one += 1;
        }
    }
    assert!(
        failures.is_empty(),
        "HB and time domain disagree: {failures:#?}"
    );
    // The comparison is only worth something if it covered separation: at least the three
    // upper-branch points and two single-branch points must have been period-1 with separation.
    assert!(
        separated_period_one >= 5,
        "only {separated_period_one} period-1 points with tooth separation were compared"
    );
}

/// The time-domain model and the harmonic balance see the same excitations with the same
/// conventions: with b = 0 (linear mesh) and, beside the STE, a pinion eccentricity, a mass
/// unbalance and a second-order torque fluctuation (so the fundamental is the shaft frequency
/// and the response has 200 harmonics of it, the cap: 8 mesh harmonics), the time integration started from the HB state
/// stays on it: F(t) over the last kept revolution equals the HB time history at the same
/// phases.
#[test]
fn linear_time_response_with_shaft_orders_equals_the_harmonic_balance() {
    let extra = "eccentricity_m = 5.0e-6\neccentricity_phase_deg = 30.0\nunbalance_kg_m = 2.0e-4\nunbalance_phase_deg = 45.0\n";
    let text = format!(
        "{}\n[[torque_fluctuations]]\nshaft = \"pinion_shaft\"\nnode = 0\namplitude_n_m = 5.0\norder = 2\nreference = \"shaft\"\nphase_deg = 10.0\n",
        case_text_with("backlash_m = 0.0", "harmonics = 8", extra)
    );
    let loaded = case::parse(&text, Path::new("two_rigid_gears_linear.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let speed = 9000.0;
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = vec![speed];
    opts.directions = vec![Direction::Independent];
    opts.time_history_speeds_rpm = vec![speed];
    // 4096 samples per revolution: a multiple of the 256 per period the time domain records.
    opts.output_samples = 4096;
    let result = sweep::run(&model, &opts).unwrap();
    assert_eq!(result.fundamental_per_driver_rev, 1.0);
    let point = &result.branches[0].points[0];
    assert!(point.is_periodic());
    let hb = &result.time_histories[0].mesh_force_n[0];
    let y0 = initial_state_from_hb(&model, speed, &point.coefficients).unwrap();
    let tol = GearedSystem::suggested_tolerances(&model, speed, 1e-10);
    let ss = steady_state(&model, speed, 2, 2, tol, Some(y0)).unwrap();
    let spp = gearsim::sim::model::STEADY_STATE_SAMPLES_PER_PERIOD;
    let last = &ss.mesh_force_n[0][spp..];
    let w = model.meshes[0].static_load_n;
    let stride = hb.len() / spp;
    let worst = last
        .iter()
        .enumerate()
        .map(|(i, f)| (f - hb[i * stride]).abs() / w)
        .fold(0.0f64, f64::max);
    let hb_max = hb.iter().fold(f64::NEG_INFINITY, |a, &f| a.max(f));
    println!(
        "linear, shaft orders, {speed} rpm: HB max F {hb_max:.3} N, time domain {:.3} N; largest difference of F(t) at equal phases {worst:.2e} W; period spread {:.2e}; {} steps",
        ss.max_force_n[0], ss.period_spread, ss.stats.accepted_steps
    );
    // 1e-6 W: both are exact for the linear model up to the integration tolerance (1e-10
    // relative, a few 1e-8 W on F after four revolutions) and round-off; a wrong sign or phase
    // of any of the four excitations changes F by percent.
    assert!(worst < 1e-6, "time domain and HB differ by {worst:e} W");
}
