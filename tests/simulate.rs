//! Physics tests of the time-domain analyses (`gearsim simulate`, src/sim/analysis.rs), issue 6:
//! linear steady state against the exact superposition (HB with b = 0), stepped sweep against
//! the harmonic-balance sweep where the teeth separate, energy balance of a free undamped
//! system, convergence in the tolerance, and Munro's rig at a quarter of its design load.

use gearsim::case;
use gearsim::model::Model;
use gearsim::sim::analysis::{
    speed_ramp, steady_response, stepped_sweep, Periodicity, SimOptions, SimSweep, Start,
};
use gearsim::sim::model::GearedSystem;
use gearsim::sim::ode::{Dopri5, OdeSystem, Sample};
use gearsim::sweep::{self, Direction, SweepOptions};
use std::path::Path;

/// Two rigid gears (single-node shafts) on stiff bearings, as in tests/hb_time_domain.rs:
/// Kubo's gears, k_h = 2.6e8 N/m, gear-pair mode 5.03 kHz (main resonance near 12 000 rpm),
/// bearings 1e11 N/m, tilt 1e7 N m/rad. `mesh` holds the backlash, damping and STE lines,
/// `bearing_damping` the bearings' cxx/cyy.
fn two_gears(mesh: &str, bearing_damping: f64, harmonics: usize) -> Model {
    let text = two_gears_text(mesh, bearing_damping, harmonics);
    let loaded = case::parse(&text, Path::new("two_rigid_gears.toml")).unwrap();
    Model::from_case(&loaded).unwrap()
}

/// The case text of [`two_gears`].
fn two_gears_text(mesh: &str, bearing_damping: f64, harmonics: usize) -> String {
    let bearing = |name: &str, shaft: &str| {
        format!(
            "[[bearings]]\nname = \"{name}\"\nshaft = \"{shaft}\"\nnode = 0\nkxx_n_per_m = 1e11\nkyy_n_per_m = 1e11\ncxx_n_s_per_m = {bearing_damping}\ncyy_n_s_per_m = {bearing_damping}\ntilt_stiffness_n_m_per_rad = 1e7\n"
        )
    };
    let gear = |name: &str, shaft: &str| {
        format!(
            "[[gears]]\nname = \"{name}\"\nshaft = \"{shaft}\"\nnode = 0\nteeth = 25\npitch_diameter_m = 0.100\nbase_diameter_m = 0.094\nface_width_m = 0.015\nmass_kg = 0.925\npolar_inertia_kg_m2 = 1.152e-3\n"
        )
    };
    let text = format!(
        r#"title = "two rigid gears"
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
static_load_n = 2295.0
{mesh}
[analysis]
speed_start_rpm = 4000.0
speed_stop_rpm = 15000.0
speed_step_rpm = 100.0
harmonics = {harmonics}
sweep = "both"
method = "newton"
tolerance = 1e-10
max_iterations = 60
"#,
        bearing("pinion_bearing", "pinion_shaft"),
        bearing("gear_bearing", "gear_shaft"),
        gear("pinion", "pinion_shaft"),
        gear("gear", "gear_shaft"),
    );
    text
}

const RECTANGULAR_STE: &str =
    "[meshes.ste]\nkind = \"rectangular\"\npeak_to_peak_m = 2.479e-6\ncontact_ratio = 1.56\n";

fn light_damped_with_backlash() -> Model {
    two_gears(
        &format!("damping_ratio = 0.03\nbacklash_m = 1.0e-4\n{RECTANGULAR_STE}"),
        3e4,
        20,
    )
}

/// b = 0: the steady state reached from rest equals the harmonic balance with b = 0, which is
/// the exact superposition of the harmonic responses to the 20-term STE (tests/hb_linear.rs).
#[test]
fn linear_steady_state_equals_the_superposed_harmonics() {
    let model = two_gears(
        &format!("damping_ratio = 0.05\nbacklash_m = 0.0\n{RECTANGULAR_STE}"),
        3e4,
        20,
    );
    let opts = SimOptions {
        relative_tolerance: 1e-9,
        periods_keep: 4,
        start: Start::Rest,
        ..SimOptions::default()
    };
    for speed in [6000.0, 12000.0] {
        let hb_opts = hb_options(vec![speed], vec![Direction::Independent], vec![speed]);
        let hb = sweep::run(&model, &hb_opts).unwrap();
        let f_hb = &hb.time_histories[0].mesh_force_n[0];
        let r = steady_response(&model, speed, &opts, None).unwrap();
        let spp = opts.samples_per_period;
        let stride = f_hb.len() / spp;
        let f_td = &r.meshes[0].mesh_force_n;
        let last = &f_td[f_td.len() - spp..];
        let w = model.meshes[0].static_load_n;
        let worst = last
            .iter()
            .enumerate()
            .map(|(i, f)| (f - f_hb[i * stride]).abs() / w)
            .fold(0.0f64, f64::max);
        println!(
            "linear, {speed} rpm: transient {} periods (settled {}), {:?}, dslr_max TD {:.6} HB {:.6}, max |F_TD - F_HB| = {worst:.2e} W, {} steps",
            r.summary.transient_periods,
            r.summary.settled,
            r.summary.periodicity,
            r.summary.meshes[0].dslr_max,
            hb.branches[0].points[0].values().unwrap().meshes[0].dslr_max,
            r.stats.accepted_steps
        );
        assert!(r.summary.settled);
        assert_eq!(r.summary.periodicity, Periodicity::Period1);
        // 1e-4 W: the transient is stopped when consecutive periods differ by 1e-5 W (what is
        // left of it decays geometrically, a few times that), and the integration error at
        // rtol 1e-9 is ~1e-7 W; a wrong phase or amplitude of any harmonic is percent.
        assert!(
            worst < 1e-4,
            "time domain differs from superposition by {worst:e} W"
        );
        // The mean mesh force is the static load.
        let mean = r.summary.meshes[0].mean_force_n;
        assert!((mean - w).abs() < 1e-4 * w, "mean force {mean} vs W {w}");
    }
}

/// HB sweep settings: Newton to 1e-10, 4096 output samples per period (so the sampled maximum
/// of F is not what limits a comparison).
fn hb_options(speeds: Vec<f64>, directions: Vec<Direction>, histories: Vec<f64>) -> SweepOptions {
    SweepOptions {
        speeds_rpm: speeds,
        directions,
        solver: gearsim::hb::PointSolver::Newton(gearsim::hb::NewtonOptions {
            relative_tolerance: 1e-10,
            max_iterations: 60,
            ..Default::default()
        }),
        time_history_speeds_rpm: histories,
        output_samples: 4096,
        ..Default::default()
    }
}

fn hb_dslr(p: &gearsim::sweep::SpeedResult) -> Option<f64> {
    p.values().map(|v| v.meshes[0].dslr_max)
}

/// The light-damped pair with 0.1 mm backlash (jump near the resonance, separation above it):
/// stepped sweeps up and down against the HB sweeps up and down at the same speeds.
#[test]
fn stepped_sweep_agrees_with_the_harmonic_balance_where_period_one() {
    let model = light_damped_with_backlash();
    let speeds: Vec<f64> = (0..13).map(|i| 9000.0 + 500.0 * i as f64).collect();
    let hb_opts = hb_options(speeds.clone(), vec![Direction::Up, Direction::Down], vec![]);
    let hb = sweep::run(&model, &hb_opts).unwrap();
    let opts = SimOptions {
        relative_tolerance: 1e-8,
        periods_keep: 16,
        // The transient decays like exp(-zeta w_n t): 1e-5 needs ~60 periods at 12 000 rpm.
        max_transient_periods: 300,
        samples_per_period: 512,
        // From rest, so that no point is started on the HB orbit it is compared with.
        start: Start::Rest,
        ..SimOptions::default()
    };
    let t = std::time::Instant::now();
    let td = stepped_sweep(
        &model,
        "two rigid gears",
        &speeds,
        &[Direction::Up, Direction::Down],
        &opts,
    )
    .unwrap();
    println!(
        "stepped sweep, 2 x {} speeds: {:?}",
        speeds.len(),
        t.elapsed()
    );
    println!("dir  speed_rpm  class         HB_up     HB_down   TD_dslr_max TD_dslr_min rel_diff(same dir)");
    let mut compared = 0;
    let mut separated = 0;
    let mut failures = Vec::new();
    for b in &td.branches {
        let hb_same = hb
            .branches
            .iter()
            .find(|x| x.direction == b.direction)
            .unwrap();
        let hb_other = hb
            .branches
            .iter()
            .find(|x| x.direction != b.direction)
            .unwrap();
        for (i, p) in b.points.iter().enumerate() {
            let s = p.summary.as_ref().expect("no integration failure");
            let m = &s.meshes[0];
            let h_same = hb_dslr(&hb_same.points[i]);
            let h_other = hb_dslr(&hb_other.points[i]);
            let rel = h_same.map(|h| (m.dslr_max - h).abs() / h);
            println!(
                "{:4} {:9.0}  {:12} {:9.5} {:9.5} {:11.5} {:11.5} {}",
                b.direction.name(),
                p.speed_rpm,
                s.periodicity.name(),
                h_same.unwrap_or(f64::NAN),
                h_other.unwrap_or(f64::NAN),
                m.dslr_max,
                m.dslr_min,
                rel.map_or("HB not converged".to_string(), |r| format!("{r:.2e}"))
            );
            if s.periodicity != Periodicity::Period1 {
                println!("     not period-1: not compared");
                continue;
            }
            let Some(rel) = rel else { continue };
            compared += 1;
            if m.dslr_min < 1e-9 {
                separated += 1;
            }
            // 1 %: the issue's criterion; the two solutions differ by the 20-harmonic truncation
            // (the time-domain model sees the same 20-term STE) and tolerances, both far smaller.
            if rel > 0.01 {
                failures.push(format!(
                    "{} {} rpm: rel {rel:.3e}",
                    b.direction.name(),
                    p.speed_rpm
                ));
            }
        }
    }
    println!("{compared} period-1 points compared, {separated} with tooth separation");
    assert!(
        failures.is_empty(),
        "stepped sweep and HB disagree: {failures:#?}"
    );
    assert!(compared >= 20 && separated >= 6, "too few points compared");
    // The up and down stepped sweeps differ inside the jump (hysteresis), as the HB ones do.
    let up = &td.branches[0].points;
    let down = &td.branches[1].points;
    let jump = up
        .iter()
        .zip(down)
        .filter(|(u, d)| {
            let (u, d) = (u.summary.as_ref().unwrap(), d.summary.as_ref().unwrap());
            (u.meshes[0].dslr_max - d.meshes[0].dslr_max).abs() > 0.05 * u.meshes[0].dslr_max
        })
        .count();
    println!("speeds where the stepped sweeps up and down differ by > 5 %: {jump}");
    assert!(jump >= 1, "the stepped sweeps show no jump");
    write_outputs_smoke(&td);
}

/// The writers accept a sweep result (files land in a temporary folder).
fn write_outputs_smoke(td: &SimSweep) {
    let dir = std::env::temp_dir().join(format!("gearsim_simulate_test_{}", std::process::id()));
    let files = gearsim::output::simulate::write_stepped_sweep(&dir, td, None).unwrap();
    assert!(files.iter().any(|f| f.ends_with("sim_dslr.csv")));
    let text = std::fs::read_to_string(dir.join("sim_dslr.csv")).unwrap();
    assert!(text.lines().next().unwrap().contains("periodicity"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Free, undamped, linear: no STE, no damping, b = 0; started from the static equilibrium with
/// a velocity kick. E = 1/2 v'Mv + 1/2 x'(K + K_mesh)x - f'x is conserved (the gyroscopic
/// forces do no work).
#[test]
fn energy_of_a_free_undamped_linear_system_is_conserved() {
    let model = two_gears(
        "damping_ratio = 0.0\nbacklash_m = 0.0\n[meshes.ste]\nkind = \"none\"\n",
        0.0,
        5,
    );
    let speed = 6000.0;
    let sys = GearedSystem::new(&model, speed).unwrap();
    let n = model.dof_count();
    let g = model.global_matrices(Model::reference_speed_rad_s(speed));
    let energy = |y: &[f64]| {
        let (x, v) = y.split_at(n);
        let mut e = 0.0;
        for i in 0..n {
            for j in 0..n {
                e += 0.5 * v[i] * g.mass[(i, j)] * v[j]
                    + 0.5 * x[i] * (g.stiffness[(i, j)] + g.mesh_stiffness[(i, j)]) * x[j];
            }
            e -= model.static_force[i] * x[i];
        }
        e
    };
    let mut y0 = GearedSystem::static_state(&model).unwrap();
    // Kick every velocity (translations 0.01 m/s, rotations 1 rad/s): excites the gear-pair,
    // lateral and tilt modes (and the rigid torsional drift, which E also covers).
    for i in 0..n {
        y0[n + i] = if i % 6 < 3 { 0.01 } else { 1.0 } * (1.0 + 0.1 * i as f64);
    }
    let e0 = energy(&y0);
    let e_static = energy(&GearedSystem::static_state(&model).unwrap());
    let scale = (e0 - e_static).abs();
    // 1000 periods of the gear-pair mode (5.03 kHz).
    let t_end = 1000.0 / 5030.0;
    let mut tol = GearedSystem::suggested_tolerances(&model, speed, 1e-10);
    tol.max_step_s = f64::INFINITY;
    let mut ode = Dopri5::new(sys.dimension(), tol);
    let mut worst = 0.0f64;
    let stats = ode
        .integrate(&sys, 0.0, &y0, t_end, &[], &mut |s: Sample<'_>| {
            worst = worst.max((energy(s.y) - e0).abs() / scale);
        })
        .unwrap();
    println!(
        "free undamped linear system: {} steps over 1000 gear-pair periods, max |E - E0| / E_dyn = {worst:.2e}",
        stats.accepted_steps
    );
    // DOPRI5 is not symplectic: its energy error grows about linearly with time, by at most the
    // local error per step (rtol 1e-10) times the number of steps (~9e5 here, the stiff
    // bearing and tilt modes set the step): 9e-5 at worst; the measured drift is ~6e-6, and
    // 2e-5 is the bound held to.
    assert!(worst < 2e-5, "energy drift {worst:e}");
}

/// Tightening the tolerance converges: dslr_max at a period-1 point with back-side impacts
/// (12 000 rpm, where the up and down branches coincide) against a 1e-11 reference. The
/// transient is fixed at 300 periods (exp(-zeta w_n t) = exp(-57): fully decayed), so what
/// differs between the runs is the integration error alone.
#[test]
fn steady_state_converges_as_the_tolerance_is_tightened() {
    let model = light_damped_with_backlash();
    let speed = 12000.0;
    let run = |rtol: f64| {
        let opts = SimOptions {
            relative_tolerance: rtol,
            periods_keep: 4,
            min_transient_periods: 300,
            max_transient_periods: 300,
            samples_per_period: 512,
            start: Start::Rest,
            ..SimOptions::default()
        };
        steady_response(&model, speed, &opts, None).unwrap()
    };
    let reference = run(1e-11);
    assert_eq!(reference.summary.periodicity, Periodicity::Period1);
    assert!(
        reference.summary.meshes[0].dslr_min < 1e-9,
        "the teeth separate at this speed"
    );
    let r0 = reference.summary.meshes[0].dslr_max;
    let f0 = &reference.meshes[0].mesh_force_n;
    let w = model.meshes[0].static_load_n;
    let mut errors = Vec::new();
    for rtol in [1e-5, 1e-7, 1e-9] {
        let r = run(rtol);
        // The same absolute sample times in every run (fixed transient): the largest
        // difference of F(t) over the kept window measures the integration error. (dslr_max
        // itself also carries the sampling of the maximum between step ends, ~5e-6 here.)
        let e = r.meshes[0]
            .mesh_force_n
            .iter()
            .zip(f0)
            .map(|(a, b)| (a - b).abs() / w)
            .fold(0.0f64, f64::max);
        println!(
            "rtol {rtol:.0e}: max |F - F_ref| = {e:.2e} W, dslr_max {:.9} (ref {r0:.9}), {} steps, {} rejected",
            r.summary.meshes[0].dslr_max, r.stats.accepted_steps, r.stats.rejected_steps
        );
        errors.push(e);
    }
    println!(
        "reference rtol 1e-11: {} steps",
        reference.stats.accepted_steps
    );
    // The error falls as the tolerance tightens; at 1e-9 it is below 1e-6 W, ten thousand
    // times below the 1 % HB comparison.
    assert!(errors[2] < errors[1] && errors[1] < errors[0], "{errors:?}");
    assert!(errors[2] < 1e-6, "{errors:?}");
}

/// Munro's rig at a quarter of its design load (thesis: unrepeatable, probably chaotic response
/// in the experiment; NLGRD could not run it): a result at every speed, each point classified.
/// A reduced range at the main resonance (4 570 rpm) and short windows keep the test time
/// small. Two branches side by side: a stepped sweep up (each speed from the previous one's
/// final state, the first from its HB orbit) and independent points each started on its own
/// harmonic-balance orbit. Where the two differ, the response depends on its history
/// (coexisting responses, or one that has not settled in the window).
#[test]
fn munro_at_a_quarter_load_gives_a_bifurcation_result() {
    let loaded = case::load(Path::new("cases/munro.toml"))
        .unwrap()
        .edit(|c| c.meshes[0].static_load_n /= 4.0)
        .unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let speeds = [4000.0, 4250.0, 4500.0];
    // The gear-pair mode (2.44 kHz, zeta 0.0175) decays by exp(-0.11) per mesh period near the
    // resonance; 60 periods of transient at most keep the test short (the CLI default is 400).
    let opts = SimOptions {
        relative_tolerance: 1e-6,
        periods_keep: 16,
        min_transient_periods: 20,
        max_transient_periods: 60,
        samples_per_period: 64,
        ..SimOptions::default()
    };
    let t = std::time::Instant::now();
    let td = stepped_sweep(
        &model,
        "Munro 1/4 load",
        &speeds,
        &[Direction::Up, Direction::Independent],
        &opts,
    )
    .unwrap();
    println!(
        "Munro at W/4, {} speeds x 2 branches: {:?}",
        speeds.len(),
        t.elapsed()
    );
    for b in &td.branches {
        let mut not_p1 = Vec::new();
        for p in &b.points {
            let s = p.summary.as_ref().expect("every speed integrates");
            let m = &s.meshes[0];
            let spread = m
                .poincare_force_n
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            println!(
                "  {:11} {:6.0} rpm (from {:16}): {:12} settled {:5} after {:3} periods, dslr_max {:.3}, dslr_min {:.3}, Poincare F/W in [{:.4}, {:.4}], {} steps/period",
                b.direction.name(),
                p.speed_rpm,
                s.started_from,
                s.periodicity.name(),
                s.settled,
                s.transient_periods,
                m.dslr_max,
                m.dslr_min,
                spread.0 / td.static_load_n[0],
                spread.1 / td.static_load_n[0],
                p.accepted_steps / p.periods.max(1)
            );
            assert!(m.dslr_max.is_finite() && m.dslr_max > 0.0);
            assert_eq!(m.poincare_force_n.len(), opts.periods_keep);
            if s.periodicity != Periodicity::Period1 {
                not_p1.push(p.speed_rpm);
            }
        }
        println!(
            "Munro at W/4, {} branch: speeds not period-1: {not_p1:?}",
            b.direction.name()
        );
    }
}

/// The command line: `gearsim simulate CASE --sweep --speeds a:b:step` and `--speed` on the
/// light-damped pair write their CSV and SVG files and name the non-period-1 speeds.
#[test]
fn command_line_writes_the_outputs() {
    let dir = std::env::temp_dir().join(format!("gearsim_simulate_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let case_path = dir.join("pair.toml");
    std::fs::write(
        &case_path,
        two_gears_text(
            &format!("damping_ratio = 0.03\nbacklash_m = 1.0e-4\n{RECTANGULAR_STE}"),
            3e4,
            10,
        ),
    )
    .unwrap();
    let exe = env!("CARGO_BIN_EXE_gearsim");
    let out = std::process::Command::new(exe)
        .args([
            "simulate",
            case_path.to_str().unwrap(),
            "--sweep",
            "--speeds",
            "11000:13000:1000",
            "--periods",
            "8",
            "--out",
        ])
        .arg(dir.join("sweep"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success());
    assert!(stdout.contains("up sweep"));
    for f in [
        "sim_dslr.csv",
        "sim_bifurcation.csv",
        "sim_dslr_pair.svg",
        "sim_bifurcation_pair.svg",
    ] {
        assert!(dir.join("sweep").join(f).exists(), "{f} missing");
    }
    let out = std::process::Command::new(exe)
        .args([
            "simulate",
            case_path.to_str().unwrap(),
            "--speed",
            "12000",
            "--periods",
            "8",
            "--out",
        ])
        .arg(dir.join("one"))
        .output()
        .unwrap();
    println!("{}", String::from_utf8_lossy(&out.stdout));
    assert!(out.status.success());
    for f in [
        "sim_12000rpm_time_history.csv",
        "sim_12000rpm_spectrum.csv",
        "sim_12000rpm_phase_plane_pair.svg",
        "sim_12000rpm_poincare_pair.svg",
    ] {
        assert!(dir.join("one").join(f).exists(), "{f} missing");
    }
    // A short run-up.
    let out = std::process::Command::new(exe)
        .args([
            "simulate",
            case_path.to_str().unwrap(),
            "--ramp",
            "11000:13000",
            "--duration",
            "0.02",
            "--out",
        ])
        .arg(dir.join("ramp"))
        .output()
        .unwrap();
    println!("{}", String::from_utf8_lossy(&out.stdout));
    assert!(out.status.success());
    for f in [
        "sim_ramp_time_history.csv",
        "sim_ramp_dslr.csv",
        "sim_ramp_pair.svg",
    ] {
        assert!(dir.join("ramp").join(f).exists(), "{f} missing");
    }
    // A bad --speeds names the option.
    let out = std::process::Command::new(exe)
        .args([
            "simulate",
            case_path.to_str().unwrap(),
            "--sweep",
            "--speeds",
            "5:x:1",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--speeds"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A slow run-up and run-down through the resonance of the light-damped pair (9 000 <->
/// 15 000 rpm in 0.3 s, about 4 rpm per mesh period): the largest DSLR of each run lies at the
/// jump of the HB sweep in the same direction.
#[test]
fn run_up_and_run_down_follow_the_sweep_branches() {
    let model = light_damped_with_backlash();
    let speeds: Vec<f64> = (0..61).map(|i| 9000.0 + 100.0 * i as f64).collect();
    let hb = sweep::run(
        &model,
        &hb_options(speeds, vec![Direction::Up, Direction::Down], vec![]),
    )
    .unwrap();
    let opts = SimOptions {
        relative_tolerance: 1e-7,
        samples_per_period: 64,
        ..SimOptions::default()
    };
    for (from, to, dir) in [
        (9000.0, 15000.0, Direction::Up),
        (15000.0, 9000.0, Direction::Down),
    ] {
        let r = speed_ramp(&model, from, to, 0.3, &opts).unwrap();
        let (at, peak) = r.period_speed_rpm.iter().zip(&r.period_dslr_max[0]).fold(
            (f64::NAN, f64::NEG_INFINITY),
            |a, (&s, &d)| if d > a.1 { (s, d) } else { a },
        );
        let b = hb.branches.iter().find(|b| b.direction == dir).unwrap();
        let (hb_at, hb_peak) = b
            .points
            .iter()
            .filter_map(|p| hb_dslr(p).map(|d| (p.speed_rpm, d)))
            .fold(
                (f64::NAN, f64::NEG_INFINITY),
                |a, x| if x.1 > a.1 { x } else { a },
            );
        println!(
            "run {}: {} periods, {} steps; peak DSLR {peak:.4} at {at:.0} rpm; HB {} sweep peak {hb_peak:.4} at {hb_at:.0} rpm",
            dir.name(),
            r.period_start_s.len(),
            r.stats.accepted_steps,
            dir.name()
        );
        // Where: within 300 rpm of the HB branch's peak (the jump); how high: within 20 %. A
        // ramp is not a steady state: at a jump the response overshoots the branch it jumps to
        // (measured +13 % on the way up) and lags the speed.
        assert!(
            (at - hb_at).abs() <= 300.0,
            "ramp peak at {at} rpm vs HB at {hb_at} rpm"
        );
        assert!(
            (peak - hb_peak).abs() < 0.2 * hb_peak,
            "ramp peak {peak} vs HB {hb_peak}"
        );
        let dir_out = std::env::temp_dir().join(format!(
            "gearsim_ramp_{}_{}",
            dir.name(),
            std::process::id()
        ));
        let files = gearsim::output::simulate::write_ramp(&dir_out, "pair", &r).unwrap();
        assert!(files.len() >= 3);
        let _ = std::fs::remove_dir_all(&dir_out);
    }
}
