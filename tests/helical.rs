//! Helical gears in the dynamic model (docs/helical.md): the spur case unchanged, the static
//! axial load and tilting moments against a hand calculation, the modes of a lumped helical
//! pair against an independent assembly in this file, the harmonic balance against the time
//! integration, and the errors of bad helix data. Golden files of cases/helical.toml are in
//! tests/golden.rs.

use nalgebra::{DMatrix, Vector3};
use std::f64::consts::PI;
use std::path::Path;

mod td_common;

use gearsim::case::{self, Hand, LoadedCase};
use gearsim::model::{Dof, Model};
use gearsim::sweep::{self, Direction, PointStatus, SweepOptions};

fn load(path: &str) -> LoadedCase {
    case::load(Path::new(path)).expect("shipped case")
}

fn options(loaded: &LoadedCase, speeds_rpm: &[f64]) -> SweepOptions {
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = speeds_rpm.to_vec();
    opts.time_history_speeds_rpm.clear();
    opts
}

fn deg(x: f64) -> f64 {
    x * PI / 180.0
}

/// Kubo's spur pair with a zero helix angle and hands given: the same model and the same sweep,
/// bit for bit (the hands of a spur gear mean nothing).
#[test]
fn a_zero_helix_angle_is_the_spur_pair_bit_for_bit() {
    let spur = load("cases/kubo.toml");
    let zero = load("cases/kubo.toml")
        .edit(|c| {
            c.gears[0].helix_angle_deg = 0.0;
            c.gears[0].hand = Some(Hand::Right);
            c.gears[1].hand = Some(Hand::Right);
        })
        .expect("a spur gear may carry a hand");
    let (a, b) = (
        Model::from_case(&spur).unwrap(),
        Model::from_case(&zero).unwrap(),
    );
    assert!(!b.has_helical_mesh());
    assert_eq!(a.meshes[0].coupling, b.meshes[0].coupling);
    assert_eq!(a.static_force, b.static_force);
    // Below, near and above the main resonance, and where the teeth separate.
    let opts = options(&spur, &[6000.0, 11000.0, 12000.0, 15000.0]);
    let (ra, rb) = (
        sweep::run(&a, &opts).unwrap(),
        sweep::run(&b, &opts).unwrap(),
    );
    for (ba, bb) in ra.branches.iter().zip(&rb.branches) {
        for (pa, pb) in ba.points.iter().zip(&bb.points) {
            assert_eq!(pa.coefficients, pb.coefficients, "{} rpm", pa.speed_rpm);
            let (va, vb) = (pa.values().unwrap(), pb.values().unwrap());
            assert_eq!(va.meshes[0].dslr_max, vb.meshes[0].dslr_max);
            for (x, y) in va.bearings.iter().zip(&vb.bearings) {
                assert_eq!(x.static_force_n, y.static_force_n);
                assert_eq!(x.dynamic_force_n, y.dynamic_force_n);
                assert!(x.axial.is_none() && y.axial.is_none());
            }
        }
    }
}

/// The base helix angle by the route a gear handbook gives, sin(beta_b) = sin(beta)
/// cos(alpha_n) (the model uses tan(beta_b) = tan(beta) cos(alpha_t)).
fn base_helix_angle(beta_deg: f64, normal_pressure_angle_deg: f64) -> f64 {
    (deg(beta_deg).sin() * deg(normal_pressure_angle_deg).cos()).asin()
}

/// The static solution of `model` with the torsional rigid mode held by a soft spring at the
/// first node (the static loads balance, so the spring carries none of them): K x = f_static -
/// sum_mesh W w.
fn static_displacement(model: &Model) -> Vec<f64> {
    let n = model.dof_count();
    let g = model.global_matrices(0.0);
    let mut k = DMatrix::from_fn(n, n, |i, j| g.stiffness[(i, j)] + g.mesh_stiffness[(i, j)]);
    k[(Dof::Rz as usize, Dof::Rz as usize)] += 1.0;
    let mut f = nalgebra::DVector::from_vec(model.static_force.clone());
    for m in &model.meshes {
        for &(i, c) in &m.coupling {
            f[i] -= m.static_load_n * c;
        }
    }
    let x = k.lu().solve(&f).expect("static stiffness is regular");
    x.iter().copied().collect()
}

#[test]
fn static_axial_bearing_forces_carry_w_tan_beta_b_and_balance_the_tilting_moments() {
    let loaded = load("cases/helical.toml");
    let model = Model::from_case(&loaded).unwrap();
    let case = loaded.case();
    let w = case.meshes[0].static_load_n;
    let beta_b = base_helix_angle(15.0, 20.0);
    let axial = w * beta_b.tan();
    // 2306.1 N tan(14.076 deg) = 578.2 N.
    assert!((axial - 578.23).abs() < 0.01, "{axial}");
    assert!((model.meshes[0].base_helix_angle_rad - beta_b).abs() < 1e-14);

    // The mesh force on the pinion by hand: the pinion (right hand, turning in +z, pushing
    // the gear along the line of action n = +y) screws itself into the gear, towards +z:
    // F_p = (0, -W, +W tan beta_b), at the pitch point c_p = (r_p, 0, 0) from the pinion's
    // centre (the gear lies along +x); the gear takes -F_p at c_g = (-r_g, 0, 0).
    let (r_p, r_g) = (0.05, 0.05);
    let f_p = Vector3::new(0.0, -w, axial);
    let loads = [
        (0, f_p, Vector3::new(r_p, 0.0, 0.0)),
        (1, -f_p, Vector3::new(-r_g, 0.0, 0.0)),
    ];
    let x = static_displacement(&model);
    for (shaft, force, lever) in loads {
        let gear = model.gears.iter().find(|g| g.shaft == shaft).unwrap();
        let z_gear = model.shafts[shaft].node_z_m[gear.node];
        // The bearings' reactions on the shaft, -K u, and their moments about the gear.
        let mut reaction = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for b in model.bearings.iter().filter(|b| b.shaft == shaft) {
            let (ux, uy, uz) = (x[b.dof_x], x[b.dof_y], x[b.dof_z]);
            let k = &b.stiffness_n_per_m;
            let r = -Vector3::new(
                k[0][0] * ux + k[0][1] * uy,
                k[1][0] * ux + k[1][1] * uy,
                b.axial_n_per_m * uz,
            );
            let at = Vector3::new(0.0, 0.0, model.shafts[shaft].node_z_m[b.node] - z_gear);
            reaction += r;
            moment +=
                at.cross(&r) - b.tilt_n_m_per_rad * Vector3::new(x[b.dof_rx], x[b.dof_ry], 0.0);
        }
        let mesh_moment = lever.cross(&force);
        println!(
            "shaft {shaft}: bearing reactions {reaction:?}, moments about x, y {:.6} {:.6}; mesh force {force:?}, moment {mesh_moment:?}",
            moment.x, moment.y
        );
        // Forces: solved to round-off of the 3.5e12 N/m bearings (1e-6 N of 2306 N).
        for i in 0..3 {
            assert!(
                (reaction[i] + force[i]).abs() < 1e-6 * w,
                "shaft {shaft} force {i}"
            );
        }
        // Tilting moments about the gear's centre: the axial force's lever r (and no
        // moment from the transverse force, which acts in the gear's plane).
        for i in 0..2 {
            assert!(
                (moment[i] + mesh_moment[i]).abs() < 1e-6 * w * r_p,
                "shaft {shaft} moment {i}: {} against {}",
                moment[i],
                -mesh_moment[i]
            );
        }
        assert!(mesh_moment.y.abs() > 28.0, "the axial force tilts the gear");
    }

    // The sweep's output: the one locating bearing per shaft takes the whole axial load,
    // W tan(beta_b) along +z from the pinion and -z from the gear, at every speed.
    let r = sweep::run(&model, &options(&loaded, &[1000.0, 11000.0])).unwrap();
    let index = |name: &str| r.bearing_index(name).unwrap();
    for p in &r.branches[0].points {
        let v = p.values().unwrap();
        let pinion = v.bearings[index("pinion_left")].axial.unwrap();
        let gear = v.bearings[index("gear_left")].axial.unwrap();
        println!(
            "{} rpm: axial {} N and {} N",
            p.speed_rpm, pinion.static_axial_force_n, gear.static_axial_force_n
        );
        assert!((pinion.static_axial_force_n - axial).abs() < 1e-6 * axial);
        assert!((gear.static_axial_force_n + axial).abs() < 1e-6 * axial);
        assert!(pinion.axial_force_amplitude_n > 0.0);
        // The locating bearings carry the whole thrust: the axial forces of all bearings add
        // up to zero (the mesh's pair of axial forces cancels), whatever kzz the others have.
        let total: f64 = v
            .bearings
            .iter()
            .map(|b| b.axial.unwrap().static_axial_force_n)
            .sum();
        assert!(total.abs() < 3e-6 * axial, "net axial force {total} N");
    }
}

/// cases/idler.toml made helical (20 deg; right-hand pinion, left-hand idler, right-hand gear),
/// with axial bearing springs and the output mesh's line of action along x (perpendicular to
/// its line of centres, the idler-to-gear direction +y). The idler drives the output mesh
/// turning in -z, so its thrust there has the other sign of the screw rule: an idler passes
/// the load on with no net thrust (its two meshes push it equally both ways) but with a
/// tilting couple, W tan(beta_b) r at its two pitch points 90 deg apart: sqrt(2) W tan(beta_b) r.
#[test]
fn a_helical_idler_carries_no_net_thrust_but_a_tilting_couple() {
    let loaded = load("cases/idler.toml")
        .edit(|c| {
            for (g, hand) in c
                .gears
                .iter_mut()
                .zip([Hand::Right, Hand::Left, Hand::Right])
            {
                g.helix_angle_deg = 20.0;
                g.hand = Some(hand);
            }
            for b in &mut c.bearings {
                b.kzz_n_per_m = 1e9;
            }
            c.meshes[1].line_of_action_deg = 0.0;
        })
        .expect("valid helical idler train");
    let model = Model::from_case(&loaded).unwrap();
    let w = 1000.0;
    let thrust = w * base_helix_angle(20.0, 20.0).tan();
    let r = sweep::run(&model, &options(&loaded, &[3000.0])).unwrap();
    let v = r.branches[0].points[0].values().unwrap();
    let bearing = |name: &str| v.bearings[r.bearing_index(name).unwrap()].axial.unwrap();
    let moment = |name: &str| {
        let a = bearing(name);
        a.static_moment_x_n_m.hypot(a.static_moment_y_n_m)
    };
    for name in ["pinion_bearing", "idler_bearing", "gear_bearing"] {
        println!(
            "{name}: axial {:.6} N, tilting moment {:.6} N m",
            bearing(name).static_axial_force_n,
            moment(name)
        );
    }
    // Axial forces on the bearings: the right-hand pinion screws itself towards +z, the gear
    // is pushed towards -z, the idler not at all (1e-9 W: round-off of the 1e9 N/m springs).
    assert!((bearing("pinion_bearing").static_axial_force_n - thrust).abs() < 1e-9 * w);
    assert!(bearing("idler_bearing").static_axial_force_n.abs() < 1e-9 * w);
    assert!((bearing("gear_bearing").static_axial_force_n + thrust).abs() < 1e-9 * w);
    // Tilting moments (the bodies are single nodes: the bearings' tilt springs take them all),
    // pitch radii 50, 66 and 100 mm.
    for (name, lever) in [
        ("pinion_bearing", 0.050),
        ("idler_bearing", 2f64.sqrt() * 0.066),
        ("gear_bearing", 0.100),
    ] {
        let expected = thrust * lever;
        assert!(
            (moment(name) - expected).abs() < 1e-6 * expected,
            "{name}: {} N m against {expected} N m",
            moment(name)
        );
    }
}

/// A lumped helical pair: two rigid gears, each on one node with its own bearing (radial, axial,
/// tilting and torsional springs: no rigid mode), line of action at 60 deg, the gear shaft at
/// the angle the line of action is perpendicular to.
fn lumped_pair(pinion_hand: &str, gear_hand: &str) -> String {
    format!(
        r#"title = "lumped helical pair"
[[materials]]
name = "steel"
youngs_modulus_pa = 2.06e11
poisson_ratio = 0.3
density_kg_per_m3 = 7850.0
[[shafts]]
name = "a"
[[shafts]]
name = "b"
position_m = [0.06062177826491071, -0.035]
[[bearings]]
name = "ba"
shaft = "a"
node = 0
kxx_n_per_m = 3.0e8
kyy_n_per_m = 5.0e8
kzz_n_per_m = 2.0e8
tilt_stiffness_n_m_per_rad = 4.0e5
torsional_stiffness_n_m_per_rad = 1.0e4
[[bearings]]
name = "bb"
shaft = "b"
node = 0
kxx_n_per_m = 4.0e8
kyy_n_per_m = 2.5e8
kzz_n_per_m = 3.0e8
tilt_stiffness_n_m_per_rad = 9.0e5
torsional_stiffness_n_m_per_rad = 3.0e4
[[gears]]
name = "pinion"
shaft = "a"
node = 0
teeth = 20
pitch_diameter_m = 0.05
pressure_angle_deg = 20.0
helix_angle_deg = 25.0
hand = "{pinion_hand}"
face_width_m = 0.02
mass_kg = 0.6
polar_inertia_kg_m2 = 2.0e-4
diametral_inertia_kg_m2 = 1.3e-4
[[gears]]
name = "gear"
shaft = "b"
node = 0
teeth = 36
pitch_diameter_m = 0.09
pressure_angle_deg = 20.0
helix_angle_deg = 25.0
hand = "{gear_hand}"
face_width_m = 0.02
mass_kg = 1.9
polar_inertia_kg_m2 = 1.9e-3
diametral_inertia_kg_m2 = 1.0e-3
[[meshes]]
name = "m"
driver = "pinion"
driven = "gear"
mesh_stiffness_n_per_m = 4.0e8
damping_ratio = 0.05
static_load_n = 1000.0
line_of_action_deg = 60.0
[meshes.ste]
kind = "none"
[analysis]
speed_start_rpm = 1000.0
speed_stop_rpm = 2000.0
speed_step_rpm = 500.0
harmonics = 4
modes = 12
"#
    )
}

/// The 12 natural frequencies (Hz) of the lumped pair, assembled here: M = diag(m, m, m, Id,
/// Id, Ip) per gear, K = bearings + k w w^T, with w = dp/dx written from the geometry: p =
/// n.(u_p - u_g) + r_bp rz_p + r_bg rz_g + xi tan(beta_b) (axial displacement of the
/// pinion's contact point - the gear's), a contact point moving by u + theta x c (c the
/// pitch point from the gear's centre), xi = -1 for a right-hand driver turning in +z (it
/// screws itself along +z, so it pushes the gear towards -z).
fn lumped_frequencies_hz(pinion_right_hand: bool) -> Vec<f64> {
    let beta_b = base_helix_angle(25.0, 20.0);
    let alpha_t = (deg(20.0).tan() / deg(25.0).cos()).atan();
    let (rp, rg) = (0.025, 0.045);
    let (rbp, rbg) = (rp * alpha_t.cos(), rg * alpha_t.cos());
    let n = Vector3::new(deg(60.0).cos(), deg(60.0).sin(), 0.0);
    // From the pinion's centre towards the gear's, perpendicular to the line of action.
    let t = n.cross(&Vector3::z());
    let (cp, cg) = (rp * t, -rg * t);
    let xi = if pinion_right_hand { -1.0 } else { 1.0 };
    let mut w = [0.0; 12];
    for i in 0..2 {
        w[i] = n[i];
        w[6 + i] = -n[i];
    }
    w[5] = rbp;
    w[11] = rbg;
    // Axial displacement e_z.(u + theta x c): d/duz = 1, d/dtheta = c x e_z.
    let (lp, lg) = (cp.cross(&Vector3::z()), cg.cross(&Vector3::z()));
    let a = xi * beta_b.tan();
    w[2] += a;
    w[8] -= a;
    for i in 0..2 {
        w[3 + i] += a * lp[i];
        w[9 + i] -= a * lg[i];
    }
    let mass: [f64; 12] = [
        0.6, 0.6, 0.6, 1.3e-4, 1.3e-4, 2.0e-4, 1.9, 1.9, 1.9, 1.0e-3, 1.0e-3, 1.9e-3,
    ];
    let mut k = DMatrix::<f64>::zeros(12, 12);
    let bearings = [
        [3.0e8, 5.0e8, 2.0e8, 4.0e5, 4.0e5, 1.0e4],
        [4.0e8, 2.5e8, 3.0e8, 9.0e5, 9.0e5, 3.0e4],
    ];
    for (g, b) in bearings.iter().enumerate() {
        for d in 0..6 {
            k[(6 * g + d, 6 * g + d)] += b[d];
        }
    }
    for i in 0..12 {
        for j in 0..12 {
            k[(i, j)] += 4.0e8 * w[i] * w[j];
        }
    }
    // M^-1/2 K M^-1/2: symmetric, eigenvalues w^2.
    let a = DMatrix::from_fn(12, 12, |i, j| k[(i, j)] / (mass[i] * mass[j]).sqrt());
    let mut f: Vec<f64> = a
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|l| l.sqrt() / (2.0 * PI))
        .collect();
    f.sort_by(|x, y| x.partial_cmp(y).unwrap());
    f
}

// Frequencies cannot tell the hand: flipping it mirrors the model in z. The sign of the helical
// terms is checked by the static axial forces (pinion thrust along +z) and the kinematics unit
// test, not here.
#[test]
fn modes_of_a_lumped_helical_pair_match_an_independent_assembly() {
    for (pinion, gear, right) in [("right", "left", true), ("left", "right", false)] {
        let text = lumped_pair(pinion, gear);
        let loaded = case::parse(&text, Path::new("lumped_helical.toml")).expect("valid case");
        let model = Model::from_case(&loaded).unwrap();
        let modal = gearsim::modal::analyse(&model, 12).unwrap();
        assert!(modal.rigid_modes.is_empty());
        let expected = lumped_frequencies_hz(right);
        assert_eq!(modal.modes.len(), 12);
        for (m, e) in modal.modes.iter().zip(&expected) {
            let rel = (m.frequency_hz - e).abs() / e;
            println!(
                "{pinion}-hand pinion: mode {} {:.6} Hz, independent {e:.6} Hz ({rel:.1e})",
                m.number, m.frequency_hz
            );
            assert!(rel < 1e-6, "mode {}", m.number);
        }
        // The helix couples: the same pair as spur gears has other frequencies.
        let spur = loaded
            .clone()
            .edit(|c| c.gears.iter_mut().for_each(|g| g.helix_angle_deg = 0.0))
            .unwrap();
        let spur_modes = gearsim::modal::analyse(&Model::from_case(&spur).unwrap(), 12).unwrap();
        let moved = spur_modes
            .modes
            .iter()
            .zip(&expected)
            .map(|(m, e)| (m.frequency_hz - e).abs() / e)
            .fold(0.0f64, f64::max);
        assert!(moved > 1e-2, "the helix moved no mode ({moved})");
    }
    // Mirrored hands mirror the pair in z (uz, rx, ry change sign; the bearings and masses are
    // symmetric): the same frequencies, as both assemblies give.
}

/// Harmonic balance against the time integration of the same helical model at period-1
/// points in contact: below the gear-pair resonance and on its peak.
#[test]
fn harmonic_balance_matches_the_time_integration_of_the_helical_pair() {
    let loaded = load("cases/helical.toml");
    let model = Model::from_case(&loaded).unwrap();
    let mut opts = options(&loaded, &[6000.0, 11300.0]);
    opts.directions = vec![Direction::Up];
    let r = sweep::run(&model, &opts).unwrap();
    for p in &r.branches[0].points {
        assert_eq!(p.status(), PointStatus::Converged, "{} rpm", p.speed_rpm);
        td_common::assert_hb_matches_time_domain(&model, p);
    }
}

fn helical_error(edit: impl FnOnce(&mut gearsim::case::Case)) -> String {
    match load("cases/helical.toml").edit(edit) {
        Ok(_) => panic!("the edit should be refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_helix_data_is_refused_with_the_field_named() {
    type Edit = Box<dyn FnOnce(&mut gearsim::case::Case)>;
    let cases: [(&str, Edit); 7] = [
        (
            "gears[0].helix_angle_deg: must lie in [0, 45) deg",
            Box::new(|c| c.gears[0].helix_angle_deg = -15.0),
        ),
        (
            "gears[0].helix_angle_deg: must lie in [0, 45) deg",
            Box::new(|c| c.gears[0].helix_angle_deg = 45.0),
        ),
        (
            "gears[1].hand: is required for a helical gear",
            Box::new(|c| c.gears[1].hand = None),
        ),
        (
            "gears[1].hand: gears \"pinion\" and \"gear\" of an external mesh \"test_pair\" need opposite hands, got \"right\" and \"right\"",
            Box::new(|c| c.gears[1].hand = Some(Hand::Right)),
        ),
        (
            "gears[1].helix_angle_deg: gear \"gear\" has a helix angle of 20 deg but its mate \"pinion\"",
            Box::new(|c| c.gears[1].helix_angle_deg = 20.0),
        ),
        (
            "gears[1].helix_angle_deg: gear \"gear\" has a helix angle of 0 deg",
            Box::new(|c| {
                c.gears[1].helix_angle_deg = 0.0;
                c.gears[1].hand = None;
            }),
        ),
        (
            "gears[1].base_diameter_m: the base helix angles",
            Box::new(|c| {
                c.gears[1].pressure_angle_deg = None;
                c.gears[1].base_diameter_m = Some(0.090);
            }),
        ),
    ];
    for (expected, edit) in cases {
        let message = helical_error(edit);
        println!("{message}");
        assert!(
            message.contains(expected),
            "{message}\nexpected: {expected}"
        );
    }
    // The axial load needs an axial bearing on the shaft.
    let message = helical_error(|c| c.bearings[0].kzz_n_per_m = 0.0);
    assert!(
        message.contains("gears[0].helix_angle_deg: helical gear \"pinion\" needs an axial bearing on its shaft \"pinion_shaft\""),
        "{message}"
    );
    // An internal mesh needs the same hand on both gears.
    let message = helical_error(|c| c.meshes[0].internal = true);
    assert!(
        message.contains("gears[1].hand") && message.contains("need the same hand"),
        "{message}"
    );
    // A misspelt hand is a type error at its line.
    let text = std::fs::read_to_string("cases/helical.toml")
        .unwrap()
        .replace("hand = \"left\"", "hand = \"sinistral\"");
    let e = case::parse(&text, Path::new("cases/helical.toml"))
        .expect_err("refused")
        .to_string();
    println!("{e}");
    assert!(e.contains("unknown variant `sinistral`"), "{e}");
}
