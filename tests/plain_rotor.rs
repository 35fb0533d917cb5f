//! Plain rotors (no gears, no meshes) and response probes (issue 13, item 5).
//!
//! - The first natural frequency of cases/plain_rotor.toml made nearly massless in its shaft
//!   is the Jeffcott rotor's: the disk mass on the shaft's midspan stiffness (bending
//!   48 E I / L^3 and shear 4 kappa G A / L, Timoshenko) in series with the two bearings.
//! - The unbalance response at the disk probe over speed, through the critical speed, is the
//!   closed-form Jeffcott response with damped bearings; on the steel case (shaft mass,
//!   stiffness-proportional damping) it is a direct dense solve of
//!   (K + i H + i w (C + G) - w^2 M) X = F of the assembled matrices (nalgebra).
//! - A probe at a bearing node reproduces the bearing displacement; probes on the geared Kubo
//!   case give back the DTE harmonics of the mesh from the dof the mesh couples, and adding
//!   probes changes no other output (byte for byte).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use gearsim::case::{self, LoadedCase};
use gearsim::model::Model;
use gearsim::sweep::{self, SweepOptions, SweepResult};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

const CASE: &str = "cases/plain_rotor.toml";

/// The shipped plain rotor with a (nearly) massless, undamped shaft: density 1 kg/m^3
/// (the shaft then weighs 1 g against the 11.6 kg disk), no stiffness-proportional damping.
fn jeffcott(bearing_damping: bool) -> LoadedCase {
    case::load(Path::new(CASE))
        .unwrap()
        .edit(|c| {
            c.materials[0].density_kg_per_m3 = 1.0;
            c.materials[0].viscous_damping_s = 0.0;
            if !bearing_damping {
                for b in &mut c.bearings {
                    b.cxx_n_s_per_m = 0.0;
                    b.cyy_n_s_per_m = 0.0;
                }
            }
        })
        .unwrap()
}

/// The Jeffcott data of the case, from its numbers (not from the model): disk mass (kg),
/// shaft midspan stiffness (N/m), one bearing's stiffness (N/m) and damping (N s/m).
struct Jeffcott {
    mass_kg: f64,
    shaft_n_per_m: f64,
    bearing_n_per_m: f64,
    bearing_n_s_per_m: f64,
}

fn jeffcott_data(loaded: &LoadedCase) -> Jeffcott {
    let c = loaded.case();
    let d = &c.disks[0];
    let (od, t, rho) = (
        d.outer_diameter_m.unwrap(),
        d.thickness_m.unwrap(),
        d.density_kg_per_m3.unwrap(),
    );
    let mass_kg = rho * PI / 4.0 * od * od * t;
    let m = &c.materials[0];
    let nu = m.poisson_ratio.unwrap();
    let (e, g) = (
        m.youngs_modulus_pa,
        m.youngs_modulus_pa / (2.0 * (1.0 + nu)),
    );
    let length: f64 = c.shafts[0].segments.iter().map(|s| s.length_m).sum();
    let dia = c.shafts[0].segments[0].outer_diameter_m;
    let i = PI / 64.0 * dia.powi(4);
    let a = PI / 4.0 * dia * dia;
    // Cowper's shear coefficient of a solid circular section.
    let kappa = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu);
    // Midspan deflection under a midspan load P of a simply supported beam: bending
    // P L^3 / (48 E I) plus shear P L / (4 kappa G A).
    let compliance = length.powi(3) / (48.0 * e * i) + length / (4.0 * kappa * g * a);
    Jeffcott {
        mass_kg,
        shaft_n_per_m: 1.0 / compliance,
        bearing_n_per_m: c.bearings[0].kxx_n_per_m,
        bearing_n_s_per_m: c.bearings[0].cxx_n_s_per_m,
    }
}

impl Jeffcott {
    /// Both bearings together at frequency w (rad/s), N/m.
    fn supports(&self, w: f64) -> Complex64 {
        2.0 * Complex64::new(self.bearing_n_per_m, w * self.bearing_n_s_per_m)
    }

    /// Shaft in series with the supports (N/m).
    fn effective(&self, w: f64) -> Complex64 {
        1.0 / (1.0 / self.shaft_n_per_m + 1.0 / self.supports(w))
    }

    /// Disk and journal displacement amplitudes (m) under unbalance u (kg m) at w (rad/s).
    fn response(&self, u: f64, w: f64) -> (f64, f64) {
        let disk = u * w * w / (self.effective(w) - self.mass_kg * w * w);
        let journal = disk * self.shaft_n_per_m / (self.shaft_n_per_m + self.supports(w));
        (disk.norm(), journal.norm())
    }
}

fn run_sweep(model: &Model, loaded: &LoadedCase) -> SweepResult {
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    sweep::run(model, &opts).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn plain_rotor_case_loads_without_gears() {
    let loaded = case::load(Path::new(CASE)).unwrap();
    assert!(loaded.case().gears.is_empty() && loaded.case().meshes.is_empty());
    let model = Model::from_case(&loaded).unwrap();
    assert!(model.meshes.is_empty());
    assert_eq!(model.probes.len(), 3);
    // Unbalance of the disk: a rotating force at the shaft speed on ux and uy.
    assert_eq!(model.forces.len(), 2);
    assert!(model.static_force.iter().all(|&f| f == 0.0));
}

#[test]
fn first_natural_frequency_is_the_jeffcott_rotors() {
    let loaded = jeffcott(false);
    let j = jeffcott_data(&loaded);
    let model = Model::from_case(&loaded).unwrap();
    let modal = gearsim::modal::analyse(&model, 4).unwrap();
    let expected = (j.effective(0.0).re / j.mass_kg).sqrt() / (2.0 * PI);
    // The two lateral planes: a pair of equal modes.
    for m in &modal.modes[..2] {
        assert!(
            rel(m.frequency_hz, expected) < 2e-4,
            "mode {}: {} Hz, Jeffcott {expected} Hz",
            m.number,
            m.frequency_hz
        );
    }
    // The shaft's mass moves it a lot: the steel case is well below (a check that the
    // massless edit is what makes the closed form apply).
    let steel = Model::from_case(&case::load(Path::new(CASE)).unwrap()).unwrap();
    let f_steel = gearsim::modal::analyse(&steel, 2).unwrap().modes[0].frequency_hz;
    assert!(f_steel < 0.9 * expected, "{f_steel} vs {expected}");
}

#[test]
fn unbalance_response_at_the_disk_probe_is_the_jeffcott_response() {
    let loaded = jeffcott(true);
    let j = jeffcott_data(&loaded);
    let u = loaded.case().disks[0].unbalance_kg_m;
    let model = Model::from_case(&loaded).unwrap();
    let result = run_sweep(&model, &loaded);
    assert_eq!(result.branches.len(), 1);
    assert!(result.mesh_names.is_empty());
    assert_eq!(result.fundamental_per_driver_rev, 1.0);
    let critical_rpm = (j.effective(0.0).re / j.mass_kg).sqrt() * 60.0 / (2.0 * PI);
    let mut near_critical = 0;
    let mut largest: f64 = 0.0;
    for p in &result.branches[0].points {
        let w = p.speed_rpm * 2.0 * PI / 60.0;
        let (disk, journal) = j.response(u, w);
        let v = p
            .values()
            .expect("every point of a linear sweep has values");
        let probe = &v.probes[0]; // disk_probe: x, y
                                  // The closed form leaves out the shaft's 1 g (under 1e-4 of the disk's mass): near
                                  // the critical speed that error is amplified by m w^2 / |k - m w^2|.
        let amplification = j.mass_kg * w * w / (j.effective(w) - j.mass_kg * w * w).norm();
        let tol = 1e-4 + 2e-4 * amplification;
        for d in 0..2 {
            let amp = probe.harmonic_amplitudes[d][0];
            assert!(
                rel(amp, disk) < tol,
                "{} rpm, direction {d}: probe {amp} m, Jeffcott {disk} m",
                p.speed_rpm
            );
            // One harmonic only: peak to peak is twice the amplitude, to the sampling of the
            // period (64 samples: a peak half-way between two is low by 1 - cos(pi/64)).
            let ptp = probe.peak_to_peak[d];
            assert!(ptp <= 2.0 * amp * (1.0 + 1e-12) && ptp >= 2.0 * amp * (1.0 - 1.3e-3));
            // Nothing at 2x.
            assert!(probe.harmonic_amplitudes[d][1] <= 1e-12 * disk);
        }
        let bearing_probe = &v.probes[2];
        assert!(rel(bearing_probe.harmonic_amplitudes[0][0], journal) < 2.0 * tol);
        if (p.speed_rpm - critical_rpm).abs() < 100.0 {
            near_critical += 1;
        }
        largest = largest.max(probe.harmonic_amplitudes[0][0]);
    }
    assert!(near_critical >= 4, "the grid must cross the critical speed");
    // Through resonance: the peak is far above the response at the start of the sweep.
    let first = result.branches[0].points[0].values().unwrap().probes[0].harmonic_amplitudes[0][0];
    assert!(largest > 50.0 * first, "{largest} vs {first}");
}

/// x = (K + i H + i w (C + G(w)) - w^2 M)^-1 F of the assembled dense matrices, F the disk
/// unbalance force u w^2 (1, -i) at the disk node.
fn direct_solve(model: &Model, u: f64, disk_ux: usize, w: f64) -> DVector<Complex64> {
    let g = model.global_matrices(w);
    let n = model.dof_count();
    let d = DMatrix::<Complex64>::from_fn(n, n, |r, c| {
        Complex64::new(
            g.stiffness[(r, c)] + g.mesh_stiffness[(r, c)] - w * w * g.mass[(r, c)],
            g.hysteretic[(r, c)] + w * (g.damping[(r, c)] + g.gyroscopic[(r, c)]),
        )
    });
    let mut f = DVector::<Complex64>::zeros(n);
    f[disk_ux] = Complex64::new(u * w * w, 0.0);
    f[disk_ux + 1] = Complex64::new(0.0, -u * w * w);
    d.lu()
        .solve(&f)
        .expect("the dynamic stiffness is regular at w > 0")
}

#[test]
fn steel_rotor_probes_match_a_direct_solve_of_the_assembled_matrices() {
    let loaded = case::load(Path::new(CASE)).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let u = loaded.case().disks[0].unbalance_kg_m;
    let result = run_sweep(&model, &loaded);
    let mut checked = 0;
    for p in result.branches[0].points.iter().step_by(7) {
        let w = p.speed_rpm * 2.0 * PI / 60.0;
        let disk_ux = model.probes[0].dofs[0].1;
        let x = direct_solve(&model, u, disk_ux, w);
        let v = p.values().unwrap();
        for (probe, values) in model.probes.iter().zip(&v.probes) {
            for (d, &(_, dof)) in probe.dofs.iter().enumerate() {
                let (re, im) = values.harmonics[d][1];
                let got = Complex64::new(re, im);
                let scale = x.iter().map(|z| z.norm()).fold(0.0, f64::max);
                assert!(
                    (got - x[dof]).norm() <= 1e-8 * scale,
                    "{} rpm, probe {} dof {dof}: {got} vs {}",
                    p.speed_rpm,
                    probe.name,
                    x[dof]
                );
            }
        }
        checked += 1;
    }
    assert!(checked > 20);
}

#[test]
fn probe_at_a_bearing_node_reproduces_the_bearing_displacement() {
    let loaded = case::load(Path::new(CASE)).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let result = run_sweep(&model, &loaded);
    assert_eq!(model.probes[2].node, model.bearings[0].node);
    for p in &result.branches[0].points {
        let v = p.values().unwrap();
        let probe = &v.probes[2];
        // Isotropic bearings and a rotating unbalance: a circular orbit, whose radius is the
        // bearing's largest dynamic displacement and each direction's 1x amplitude.
        let radius = v.bearings[0].dynamic_displacement_m;
        for d in 0..2 {
            assert!(
                rel(probe.harmonic_amplitudes[d][0], radius) < 1e-9,
                "{} rpm: {} vs {radius}",
                p.speed_rpm,
                probe.harmonic_amplitudes[d][0]
            );
        }
    }
}

#[test]
fn probe_validation_names_the_field() {
    let base = std::fs::read_to_string(CASE).unwrap();
    let bad = |extra: &str, field: &str| {
        let text = format!("{base}\n{extra}");
        let err = case::parse(&text, Path::new(CASE)).unwrap_err().to_string();
        assert!(err.contains(field), "{err} does not name {field}");
    };
    bad(
        "[[probes]]\nname = \"p\"\nshaft = \"nowhere\"\nnode = 0\n",
        "probes[3].shaft",
    );
    bad(
        "[[probes]]\nname = \"p\"\nshaft = \"rotor\"\nnode = 5\n",
        "probes[3].node",
    );
    bad(
        "[[probes]]\nname = \"disk_probe\"\nshaft = \"rotor\"\nnode = 1\n",
        "probes[3].name",
    );
    bad(
        "[[probes]]\nname = \"p\"\nshaft = \"rotor\"\nnode = 1\ndirections = [\"x\", \"w\"]\n",
        "probes[3].directions[1]",
    );
    // A torque fluctuation at the mesh frequency needs a mesh.
    bad(
        "[[torque_fluctuations]]\nshaft = \"rotor\"\nnode = 0\namplitude_n_m = 1.0\norder = 1\nreference = \"mesh\"\n",
        "torque_fluctuations[0].reference",
    );
}

/// A temporary folder for this test's files.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearsim_plain_rotor_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn probes_on_the_geared_kubo_case_change_nothing_else_and_give_the_mesh_dofs() {
    let kubo = std::fs::read_to_string("cases/kubo.toml").unwrap();
    let plain = case::parse(&kubo, Path::new("cases/kubo.toml")).unwrap();
    let model0 = Model::from_case(&plain).unwrap();
    // One probe per dof that the mesh's coordinate reads (p = sum c_i x_i + e), named after
    // the gear's shaft and node.
    let names = ["x", "y", "z", "theta_x", "theta_y", "theta_z"];
    let mut probes = String::new();
    let coupling = model0.meshes[0].coupling.clone();
    for (k, &(i, _)) in coupling.iter().enumerate() {
        let (s, node, dof) = model0.dofs.locate(i);
        probes.push_str(&format!(
            "\n[[probes]]\nname = \"p{k}\"\nshaft = \"{}\"\nnode = {node}\ndirections = [\"{}\"]\n",
            model0.shafts[s].name,
            names[dof.index()]
        ));
    }
    let dir = temp_dir("kubo");
    let probed_path = dir.join("kubo_probed.toml");
    std::fs::write(&probed_path, format!("{kubo}{probes}")).unwrap();
    let narrow = |c: &mut gearsim::case::Case| {
        c.analysis.speed_start_rpm = 9000.0;
        c.analysis.speed_stop_rpm = 12000.0;
        c.analysis.speed_step_rpm = 250.0;
        c.analysis.time_history_speeds_rpm = vec![11000.0];
    };
    let plain = plain.edit(narrow).unwrap();
    let probed = case::load(&probed_path).unwrap().edit(narrow).unwrap();
    let model1 = Model::from_case(&probed).unwrap();
    assert_eq!(model1.probes.len(), coupling.len());
    let r0 = run_sweep(&model0, &plain);
    let r1 = run_sweep(&model1, &probed);
    let (d0, d1) = (dir.join("without"), dir.join("with"));
    std::fs::create_dir_all(&d0).unwrap();
    std::fs::create_dir_all(&d1).unwrap();
    let f0 = gearsim::output::sweep::write_sweep(&d0, &r0).unwrap();
    let f1 = gearsim::output::sweep::write_sweep(&d1, &r1).unwrap();
    assert!(f1.iter().any(|p| p.ends_with("probes.csv")));
    assert!(!f0.iter().any(|p| p.ends_with("probes.csv")));
    for f in &f0 {
        let name = f.file_name().unwrap();
        if f.extension().is_some_and(|e| e == "csv") {
            let a = std::fs::read(f).unwrap();
            let b = std::fs::read(d1.join(name)).unwrap();
            assert!(a == b, "{name:?} changed when probes were added");
        }
    }
    // The probes' harmonics combined with the mesh's coupling are the DTE harmonics
    // (DTE = w.x), which the sweep computes from the condensed mesh coordinate instead.
    let order = gearsim::condense::Condensation::new(&model1, Vec::new(), 0)
        .unwrap()
        .mesh_orders()[0] as usize;
    let mut compared = 0;
    for b in &r1.branches {
        for p in &b.points {
            let Some(v) = p.values() else { continue };
            let dte = &v.meshes[0].dte_harmonics_m;
            for (h, &expected) in dte.iter().enumerate() {
                let k = (h + 1) * order;
                let sum: Complex64 = coupling
                    .iter()
                    .zip(&v.probes)
                    .map(|(&(_, c), pp)| {
                        let (re, im) = pp.harmonics[0][k];
                        c * Complex64::new(re, im)
                    })
                    .sum();
                let scale = dte[0].max(1e-12);
                assert!(
                    (sum.norm() - expected).abs() <= 1e-6 * scale,
                    "{} rpm ({:?}), harmonic {}: probes {} vs DTE {expected}",
                    p.speed_rpm,
                    b.direction,
                    h + 1,
                    sum.norm()
                );
                compared += 1;
            }
        }
    }
    assert!(compared > 50);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_records_the_probes_and_they_give_back_the_dte() {
    // Lin's gear set (a quick time integration) with one probe per dof the mesh couples.
    let text = std::fs::read_to_string("cases/lin.toml").unwrap();
    let plain = case::parse(&text, Path::new("cases/lin.toml")).unwrap();
    let model0 = Model::from_case(&plain).unwrap();
    let names = ["x", "y", "z", "theta_x", "theta_y", "theta_z"];
    let coupling = model0.meshes[0].coupling.clone();
    let mut probes = String::new();
    for (k, &(i, _)) in coupling.iter().enumerate() {
        let (s, node, dof) = model0.dofs.locate(i);
        probes.push_str(&format!(
            "\n[[probes]]\nname = \"p{k}\"\nshaft = \"{}\"\nnode = {node}\ndirections = [\"{}\"]\n",
            model0.shafts[s].name,
            names[dof.index()]
        ));
    }
    let probed = case::parse(&format!("{text}{probes}"), Path::new("cases/lin.toml")).unwrap();
    let model = Model::from_case(&probed).unwrap();
    let opts = gearsim::sim::analysis::SimOptions::default();
    let r = gearsim::sim::analysis::steady_response(&model, 9000.0, &opts, None).unwrap();
    assert_eq!(r.probes.len(), coupling.len());
    assert!(r.probes[0].column.starts_with("p0_") && r.probes[0].column.contains("_displacement_"));
    let dte = &r.meshes[0].dte_m;
    let scale = dte.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
    for (k, &d) in dte.iter().enumerate() {
        let sum: f64 = coupling
            .iter()
            .zip(&r.probes)
            .map(|(&(_, c), p)| c * p.displacement[k])
            .sum();
        assert!(
            (sum - d).abs() <= 1e-9 * scale,
            "sample {k}: {sum} vs DTE {d}"
        );
    }
    // The probes add columns only: the mesh histories are those of the case without them.
    let r0 = gearsim::sim::analysis::steady_response(&model0, 9000.0, &opts, None).unwrap();
    assert!(r0.probes.is_empty());
    assert_eq!(r0.meshes[0].mesh_force_n, r.meshes[0].mesh_force_n);
}

#[test]
fn time_integration_of_the_plain_rotor_gives_the_sweeps_linear_response() {
    // The same plain rotor by two independent routes: the time integrator (Dormand-Prince on
    // the full model, settled from rest) and the sweep's direct linear solve per harmonic.
    // The 1x harmonic of every probe direction, phase included (t = 0 is phase 0 of the
    // unbalance), must agree.
    let loaded = case::load(Path::new(CASE)).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let speed = 3000.0;
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.speeds_rpm = vec![speed];
    let sweep = sweep::run(&model, &opts).unwrap();
    let point = &sweep.branches[0].points[0];
    let values = point.values().expect("the linear solve has a result");
    let sim_opts = gearsim::sim::analysis::SimOptions::default();
    let r = gearsim::sim::analysis::steady_response(&model, speed, &sim_opts, None).unwrap();
    assert_eq!(
        r.summary.periodicity,
        gearsim::sim::analysis::Periodicity::Period1
    );
    assert!(r.summary.settled);
    assert_eq!(r.summary.periods_kept, sim_opts.periods_keep);
    let w = 2.0 * PI / r.period_s;
    let n = r.time_s.len() as f64;
    let expected: Vec<Complex64> = values
        .probes
        .iter()
        .flat_map(|p| p.harmonics.iter().map(|h| Complex64::new(h[1].0, h[1].1)))
        .collect();
    assert_eq!(expected.len(), r.probes.len());
    for (p, x1) in r.probes.iter().zip(&expected) {
        let dft: Complex64 = p
            .displacement
            .iter()
            .zip(&r.time_s)
            .map(|(&x, &t)| x * Complex64::from_polar(1.0, -w * t))
            .sum::<Complex64>()
            * (2.0 / n);
        assert!(
            (dft - x1).norm() <= 1e-5 * x1.norm(),
            "{}: time domain {dft} vs linear solve {x1}",
            p.column
        );
    }
}

#[test]
fn simulate_over_speed_refuses_a_plain_rotor_and_steady_state_runs() {
    let dir = std::env::temp_dir().join(format!("gearsim_plain_sim_{}", std::process::id()));
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_gearsim"))
            .args(args)
            .output()
            .unwrap()
    };
    let out = dir.to_str().unwrap();
    let ramp = run(&["simulate", CASE, "--ramp", "1000:3000", "--out", out]);
    assert_eq!(ramp.status.code(), Some(1));
    let err = String::from_utf8_lossy(&ramp.stderr);
    assert!(
        err.contains("plain rotor") && err.contains("--speed"),
        "{err}"
    );
    let steady = run(&["simulate", CASE, "--speed", "2000", "--out", out]);
    assert_eq!(
        steady.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&steady.stderr)
    );
    let history = std::fs::read_to_string(dir.join("sim_2000rpm_time_history.csv")).unwrap();
    assert!(history
        .lines()
        .next()
        .unwrap()
        .contains("disk_probe_ux_displacement_m"));
    let _ = std::fs::remove_dir_all(&dir);
}
