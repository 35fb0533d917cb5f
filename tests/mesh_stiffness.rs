//! Time-varying mesh stiffness (issue 10, item 2): the parametric term k(t) f_b(p) in the
//! harmonic balance, the time integrator and the Floquet analysis, each checked against an
//! independent reference:
//! - the Floquet analysis of a Mathieu oscillator against the closed-form boundaries of its
//!   first instability region (Abramowitz & Stegun 20.2.25) and the damped onset;
//! - the quasi-static limit of the shipped case against the load-distribution analysis it
//!   came from (k(t) p = W must give back the loaded STE W / k(t));
//! - the harmonic balance against time integrations of the same model, with tooth
//!   separation and the period-2 motion of the principal parametric resonance;
//! - a vanishing variation against the constant-stiffness results (the special case).

use std::path::Path;

mod td_common;

use faer::Mat;
use gearsim::case::{self, LoadedCase, MeshStiffnessVariation};
use gearsim::hb::{ContactRegime, MeshContact, MeshLaw, NonlinearElement};
use gearsim::model::Model;
use gearsim::reduced::ReducedModel;
use gearsim::sim::analysis::{steady_response, Periodicity, SimOptions};
use gearsim::stability::{FloquetMethod, StabilityModel};
use gearsim::sweep::{self, PointStatus, SweepOptions};

/// The 1-dof oscillator x'' + 2 zeta x' + (1 + eps cos(W t)) x = 0 (w_0 = 1) as a one-mode
/// reduced model whose only stiffness is a mesh of mean stiffness 1 and no backlash.
fn mathieu(zeta: f64) -> StabilityModel {
    let one = |v: f64| Mat::from_fn(1, 1, |_, _| v);
    let reduced = ReducedModel {
        basis: one(1.0),
        mass: one(1.0),
        stiffness: one(1.0),
        damping: one(2.0 * zeta),
        gyroscopic: one(0.0),
        mesh_coupling: vec![vec![1.0]],
        clearance_coupling: Vec::new(),
        force_vectors: Vec::new(),
        static_force: vec![0.0],
        mass_basis: one(1.0),
        kept: Vec::new(),
        dropped: Vec::new(),
        attachments: 0,
    };
    StabilityModel::new(reduced).expect("1-dof model")
}

/// Largest |mu| of the Mathieu oscillator at parametric frequency `w` (w_0 = 1).
fn max_multiplier(model: &StabilityModel, eps: f64, w: f64, method: FloquetMethod) -> f64 {
    let law = MeshLaw::DeadZone {
        stiffness_n_per_m: 1.0,
        half_backlash_m: 0.0,
    };
    // One harmonic of the fundamental w: dk = eps cos(w t); p itself plays no part (b = 0).
    let mut mesh = MeshContact::new(0, law, 0.0);
    mesh.stiffness_variation_n_per_m = vec![0.0, eps, 0.0];
    model
        .analyse(0.0, w, &[NonlinearElement::Mesh(mesh)], &[0.0; 3], method)
        .expect("Floquet analysis")
        .max_modulus
}

/// The edge of the instability region between `inside` and `outside` (w), by bisection.
fn edge(model: &StabilityModel, eps: f64, inside: f64, outside: f64, method: FloquetMethod) -> f64 {
    let (mut a, mut b) = (inside, outside);
    for _ in 0..60 {
        let mid = 0.5 * (a + b);
        if max_multiplier(model, eps, mid, method) > 1.0 + 1e-9 {
            a = mid;
        } else {
            b = mid;
        }
    }
    0.5 * (a + b)
}

/// Abramowitz & Stegun 20.2.25: the characteristic values a_1(q) (sign = +1) and b_1(q)
/// (sign = -1) of y'' + (a - 2 q cos 2 tau) y = 0, to q^5.
fn mathieu_characteristic(q: f64, sign: f64) -> f64 {
    1.0 + sign * q - q * q / 8.0 - sign * q.powi(3) / 64.0 - q.powi(4) / 1536.0
        + sign * 11.0 * q.powi(5) / 36864.0
}

/// The closed-form edge: with tau = w t / 2 the oscillator is y'' + (a + a eps cos 2 tau) y = 0,
/// a = 4 / w^2, q = -a eps / 2; a = a_1(q) or b_1(q) solved by fixed point.
fn closed_form_edge(eps: f64, sign: f64) -> f64 {
    let mut a = 1.0;
    for _ in 0..100 {
        // The pair {a_1(q), b_1(q)} is even in q: take |q|.
        a = mathieu_characteristic(a * eps / 2.0, sign);
    }
    2.0 / a.sqrt()
}

#[test]
fn mathieu_instability_region_matches_its_closed_form() {
    let eps = 0.2;
    let model = mathieu(0.0);
    let (low_cf, high_cf) = (closed_form_edge(eps, 1.0), closed_form_edge(eps, -1.0));
    println!("closed form: {low_cf:.8} .. {high_cf:.8}");
    let edges: Vec<(FloquetMethod, f64, f64)> = [FloquetMethod::Monodromy, FloquetMethod::Hill(12)]
        .into_iter()
        .map(|method| {
            assert!(
                max_multiplier(&model, eps, 2.0, method) > 1.1,
                "w = 2 w_0 is inside"
            );
            let low = edge(&model, eps, 2.0, 1.7, method);
            let high = edge(&model, eps, 2.0, 2.3, method);
            println!("{method:?}: {low:.8} .. {high:.8}");
            (method, low, high)
        })
        .collect();
    for (_, low, high) in edges {
        // The series is good to about q^6 ~ 1e-6; Magnus-4 with 16 pieces per period to 1e-7.
        assert!((low - low_cf).abs() < 1e-5 * low_cf, "{low} vs {low_cf}");
        assert!(
            (high - high_cf).abs() < 1e-5 * high_cf,
            "{high} vs {high_cf}"
        );
    }
    // Outside the region the undamped multipliers stay on the unit circle.
    let outside = max_multiplier(&model, eps, 1.8, FloquetMethod::Monodromy);
    assert!((outside - 1.0).abs() < 1e-9, "{outside}");
}

#[test]
fn damping_closes_the_mathieu_region_below_eps_four_zeta() {
    // First order in eps: the region exists where eps > 4 zeta (w_0 = 1, W near 2).
    let zeta = 0.02;
    let model = mathieu(zeta);
    let scan = |eps: f64| {
        (0..=80)
            .map(|i| 1.96 + 0.001 * i as f64)
            .map(|w| max_multiplier(&model, eps, w, FloquetMethod::Monodromy))
            .fold(0.0f64, f64::max)
    };
    let below = scan(0.075);
    let above = scan(0.085);
    println!("max |mu| at eps = 0.075: {below:.6}, at 0.085: {above:.6}");
    assert!(below < 1.0, "eps = 0.075 < 4 zeta must be stable: {below}");
    assert!(
        above > 1.0,
        "eps = 0.085 > 4 zeta must be unstable: {above}"
    );
}

fn shipped(
    edit: impl FnOnce(&mut case::Case),
    start: f64,
    stop: f64,
    step: f64,
) -> (LoadedCase, Model) {
    let loaded = case::load(Path::new("cases/varying_stiffness.toml"))
        .expect("shipped case")
        .edit(|c| {
            c.analysis.speed_start_rpm = start;
            c.analysis.speed_stop_rpm = stop;
            c.analysis.speed_step_rpm = step;
            c.analysis.time_history_speeds_rpm.clear();
            edit(c);
        })
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    (loaded, model)
}

fn run(loaded: &LoadedCase, model: &Model) -> sweep::SweepResult {
    let opts = SweepOptions::from_analysis(&loaded.case().analysis);
    sweep::run(model, &opts).expect("sweep runs")
}

/// Asserts that two sweeps of the same speeds give the same max DSLR within `relative` at
/// every point both have values for; returns how many were compared.
fn same_dslr(a: &sweep::SweepResult, b: &sweep::SweepResult, relative: f64) -> usize {
    let mut compared = 0;
    for (ba, bb) in a.branches.iter().zip(&b.branches) {
        for (pa, pb) in ba.points.iter().zip(&bb.points) {
            let (Some(va), Some(vb)) = (pa.values(), pb.values()) else {
                continue;
            };
            let (x, y) = (va.meshes[0].dslr_max, vb.meshes[0].dslr_max);
            assert!(
                (x - y).abs() < relative * y,
                "{} rpm: {x} vs {y}",
                pa.speed_rpm
            );
            compared += 1;
        }
    }
    compared
}

#[test]
fn quasi_static_deflection_is_the_loaded_ste_of_the_load_distribution_analysis() {
    let (loaded, model) = shipped(|_| {}, 20.0, 40.0, 20.0);
    let r = run(&loaded, &model);
    let point = &r.branches[0].points[0];
    assert_eq!(point.status(), PointStatus::Converged);
    let mesh = &loaded.case().meshes[0];
    let ldp = gearsim::mesh::excitation::ldp_analysis(
        mesh.ldp.as_ref().unwrap(),
        mesh.static_load_n,
        loaded.case().analysis.harmonics,
    )
    .unwrap();
    // The unloaded TE of unmodified involutes is zero: the whole STE comes from k(t).
    assert!(ldp.unloaded_te_m.iter().all(|e| e.norm() < 1e-12));
    let c = &point.coefficients;
    let scale = ldp.loaded_ste_m[0].norm();
    println!("harmonic |P_h| hb  |E_h| ldp  |difference| / |E_1|");
    for (h, e) in ldp.loaded_ste_m.iter().enumerate().take(6) {
        let p = num_complex::Complex64::new(c[2 * h + 1], c[2 * h + 2]);
        let d = (p - e).norm() / scale;
        println!("{} {:.4e} {:.4e} {d:.2e}", h + 1, p.norm(), e.norm());
        // The harmonic balance inverts the 20-harmonic series of k; the analysis divides W
        // by k position by position: they differ by the truncation of k, a few 1e-3 of E_1.
        assert!(d < 1e-2, "harmonic {}: {p} vs {e}", h + 1);
    }
    let m = &point.values().unwrap().meshes[0];
    // F = k(t) p = W at every instant: the elastic DSLR is 1 up to the ripple of the
    // harmonics H+1..2H of k p that a 20-harmonic balance leaves (the stiffness steps at the
    // changes between one and two pairs in contact): 3.5 % here.
    assert!(
        (m.elastic_dslr_max - 1.0).abs() < 0.05,
        "{}",
        m.elastic_dslr_max
    );
    assert!(
        (m.elastic_dslr_min - 1.0).abs() < 0.05,
        "{}",
        m.elastic_dslr_min
    );
    assert!((m.mean_force_n / mesh.static_load_n - 1.0).abs() < 1e-9);
}

#[test]
fn varying_stiffness_matches_the_time_integration_with_tooth_separation() {
    let (loaded, model) = shipped(|_| {}, 6000.0, 26000.0, 2000.0);
    let r = run(&loaded, &model);
    let sim = td_common::hb_check_options();
    let (mut separating, mut doubled, mut checked) = (0, 0, 0);
    println!("direction speed_rpm period regime dslr_hb dslr_td rel elastic_hb elastic_td rel");
    for branch in &r.branches {
        for p in &branch.points {
            let Some(period) = p.period() else { continue };
            if p.status() != PointStatus::Converged {
                continue;
            }
            let m = &p.values().unwrap().meshes[0];
            // From the HB orbit perturbed by 0.1 %: the integration must stay on it.
            let y0 =
                td_common::perturbed_hb_state(&model, p.speed_rpm, &p.coefficients, period as u64);
            let td = steady_response(&model, p.speed_rpm, &sim, Some(y0)).unwrap();
            let t = &td.summary.meshes[0];
            let rel = (t.dslr_max - m.dslr_max).abs() / m.dslr_max;
            let rel_e = (t.elastic_dslr_max - m.elastic_dslr_max).abs() / m.elastic_dslr_max;
            println!(
                "{:?} {} {period} {:?} {:.5} {:.5} {rel:.1e} {:.5} {:.5} {rel_e:.1e}",
                branch.direction,
                p.speed_rpm,
                m.regime,
                m.dslr_max,
                t.dslr_max,
                m.elastic_dslr_max,
                t.elastic_dslr_max
            );
            let td_period = match td.summary.periodicity {
                Periodicity::Period1 => 1,
                Periodicity::PeriodN(n) => n,
                ref other => panic!("{} rpm: the integration is {other:?}", p.speed_rpm),
            };
            assert_eq!(td_period, period, "{} rpm", p.speed_rpm);
            // 20 harmonics and 256 samples per period against a 1e-9 integration; the
            // stiffness steps make the spectrum fall like 1/h.
            assert!(
                rel < 2e-3,
                "{} rpm: DSLR {} vs {}",
                p.speed_rpm,
                m.dslr_max,
                t.dslr_max
            );
            assert!(rel_e < 2e-3, "{} rpm: elastic DSLR", p.speed_rpm);
            checked += 1;
            if m.regime != ContactRegime::NoImpact {
                separating += 1;
            }
            if period == 2 {
                doubled += 1;
            }
        }
    }
    assert!(checked >= 16, "{checked} points checked");
    assert!(separating >= 4, "{separating} points with tooth separation");
    assert!(
        doubled >= 2,
        "{doubled} period-2 points (parametric resonance)"
    );
    // The principal parametric resonance: period 2 where the mesh frequency is near twice
    // the gear-pair mode (5 kHz at 24 000 rpm), on both sweeps.
    for b in &r.branches {
        let at = b.points.iter().find(|p| p.speed_rpm == 24000.0).unwrap();
        assert_eq!(at.period(), Some(2), "{:?} at 24000 rpm", b.direction);
    }
}

#[test]
fn a_vanishing_variation_gives_the_constant_stiffness_results() {
    let tiny = |c: &mut case::Case| {
        c.meshes[0].mesh_stiffness_variation = MeshStiffnessVariation::Fourier {
            cos_n_per_m: vec![1e-3, 0.0, 2e-3],
            sin_n_per_m: vec![0.0, 1e-3, 0.0],
        };
        c.meshes[0].mesh_stiffness_n_per_m = Some(2.6e8);
        c.meshes[0].ste = case::SteSource::Rectangular {
            peak_to_peak_m: 2.479e-6,
            contact_ratio: 1.56,
        };
    };
    let constant = |c: &mut case::Case| {
        c.meshes[0].mesh_stiffness_variation = MeshStiffnessVariation::Constant;
        c.meshes[0].mesh_stiffness_n_per_m = Some(2.6e8);
        c.meshes[0].ste = case::SteSource::Rectangular {
            peak_to_peak_m: 2.479e-6,
            contact_ratio: 1.56,
        };
    };
    let (la, ma) = shipped(tiny, 4000.0, 20000.0, 1000.0);
    let (lb, mb) = shipped(constant, 4000.0, 20000.0, 1000.0);
    // dk / k ~ 1e-11: the results may move by that, not more.
    let compared = same_dslr(&run(&la, &ma), &run(&lb, &mb), 1e-8);
    assert!(compared >= 30);
}

#[test]
fn stiffness_variation_errors_name_the_field() {
    let bad = |edit: &dyn Fn(&mut case::Case), field: &str| {
        let loaded = case::load(Path::new("cases/varying_stiffness.toml")).expect("shipped case");
        let message = match loaded.edit(edit) {
            Err(e) => e.to_string(),
            Ok(loaded) => match Model::from_case(&loaded) {
                Err(e) => e.to_string(),
                Ok(_) => panic!("accepted a bad case (expected an error at {field})"),
            },
        };
        assert!(message.contains(field), "{message} (expected {field})");
    };
    // The secant stiffness needs the analysis's own transmission error.
    bad(
        &|c| {
            c.meshes[0].ste = case::SteSource::None;
            c.meshes[0].mesh_stiffness_n_per_m = Some(2.6e8);
        },
        "meshes[0].mesh_stiffness_variation.kind",
    );
    // A mean given twice.
    bad(
        &|c| c.meshes[0].mesh_stiffness_n_per_m = Some(2.6e8),
        "meshes[0].mesh_stiffness_n_per_m",
    );
    // A variation larger than the mean.
    bad(
        &|c| {
            c.meshes[0].ste = case::SteSource::None;
            c.meshes[0].mesh_stiffness_n_per_m = Some(2.6e8);
            c.meshes[0].mesh_stiffness_variation = MeshStiffnessVariation::Fourier {
                cos_n_per_m: vec![2.0e8],
                sin_n_per_m: vec![2.0e8],
            };
        },
        "meshes[0].mesh_stiffness_variation",
    );
    // Unequal coefficient lists.
    bad(
        &|c| {
            c.meshes[0].ste = case::SteSource::None;
            c.meshes[0].mesh_stiffness_n_per_m = Some(2.6e8);
            c.meshes[0].mesh_stiffness_variation = MeshStiffnessVariation::Fourier {
                cos_n_per_m: vec![1.0e7, 0.0],
                sin_n_per_m: vec![1.0e7],
            };
        },
        "meshes[0].mesh_stiffness_variation.sin_n_per_m",
    );
    // A table without its column.
    bad(
        &|c| {
            c.meshes[0].ste = case::SteSource::None;
            c.meshes[0].mesh_stiffness_variation = MeshStiffnessVariation::Table {
                file: "no_such_table.csv".into(),
                column: "mesh_stiffness_n_per_m".into(),
            };
        },
        "meshes[0].mesh_stiffness_variation.file",
    );
}

/// The principal parametric resonance of the shipped case: the period-doubling speeds of the
/// period-1 curve against the first-order estimate for the 1-dof torsional pair with the
/// first stiffness harmonic eps = |K_1| / k_h (the Mathieu region with damping,
/// W = 2 w_n sqrt(1 -+ sqrt((eps/2)^2 - (2 zeta)^2))). The edges lie where the teeth stay in
/// contact, so the linear estimate applies; the rest of the model (bearings, higher stiffness
/// harmonics) moves them by less than 1 %.
#[test]
fn parametric_resonance_lies_where_the_mathieu_estimate_puts_it() {
    let (loaded, model) = shipped(|_| {}, 20000.0, 28000.0, 100.0);
    let r = run(&loaded, &model);
    let mesh = &model.meshes[0];
    let k = mesh.stiffness_n_per_m;
    let eps = mesh.stiffness_variation_n_per_m[0].norm() / k;
    let zeta = loaded.case().meshes[0].damping_ratio;
    let wn = (k / mesh.equivalent_mass_kg).sqrt();
    let half_width = ((eps / 2.0).powi(2) - (2.0 * zeta).powi(2)).sqrt();
    let rpm = |w: f64| w / (2.0 * std::f64::consts::PI) / mesh.driver_teeth as f64 * 60.0;
    let (low, high) = (
        rpm(2.0 * wn * (1.0 - half_width).sqrt()),
        rpm(2.0 * wn * (1.0 + half_width).sqrt()),
    );
    let doublings: Vec<f64> = r
        .bifurcations
        .iter()
        .filter(|b| b.period == 1 && b.kind == gearsim::sweep::curves::PointKind::PeriodDoubling)
        .map(|b| b.speed_rpm)
        .collect();
    println!("eps {eps:.4}: estimate {low:.0} .. {high:.0} rpm, period doublings {doublings:?}");
    assert_eq!(doublings.len(), 2, "{doublings:?}");
    assert!(
        (doublings[0] - low).abs() < 0.01 * low,
        "{} vs {low}",
        doublings[0]
    );
    assert!(
        (doublings[1] - high).abs() < 0.01 * high,
        "{} vs {high}",
        doublings[1]
    );
}

/// The table input: the per-load table `gearsim ste` writes, read back as the stiffness
/// (`mesh_stiffness_n_per_m`) and the unloaded TE (`unloaded_te_m`), gives the results of
/// `kind = "ldp"` (the same samples through the same reduction).
#[test]
fn the_ste_table_of_the_load_distribution_analysis_reproduces_kind_ldp() {
    let (la, ma) = shipped(|_| {}, 8000.0, 26000.0, 2000.0);
    let mesh = &la.case().meshes[0];
    let mut input = mesh.ldp.clone().unwrap();
    input.analysis.loads_n = vec![mesh.static_load_n];
    let result = gearsim::ldp::analyze(&input).unwrap();
    let dir = std::env::temp_dir().join(format!("gearsim_stiffness_table_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    gearsim::output::ste::write_ste(&dir, "pair", &result).unwrap();
    let table = dir.join("ste_pair_table_2295N.csv");
    assert!(table.exists());
    let from_table = |c: &mut case::Case| {
        c.meshes[0].ste = case::SteSource::Table {
            file: table.clone(),
            column: "unloaded_te_m".into(),
        };
        c.meshes[0].mesh_stiffness_variation = MeshStiffnessVariation::Table {
            file: table.clone(),
            column: "mesh_stiffness_n_per_m".into(),
        };
    };
    let (lb, mb) = shipped(from_table, 8000.0, 26000.0, 2000.0);
    assert!((ma.meshes[0].stiffness_n_per_m / mb.meshes[0].stiffness_n_per_m - 1.0).abs() < 1e-12);
    // The CSV holds every digit: round-off only.
    let compared = same_dslr(&run(&la, &ma), &run(&lb, &mb), 1e-8);
    assert!(compared >= 18, "{compared}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The thesis's describing-function iteration (also Newton's last fallback) sees the
/// parametric term through the same harmonics of the correction force: where it converges it
/// must land on Newton's solution.
#[test]
fn the_describing_function_method_solves_the_same_parametric_equations() {
    let newton = |c: &mut case::Case| c.analysis.tolerance = 1e-9;
    let (ln, mn) = shipped(newton, 14000.0, 21000.0, 1000.0);
    let describing = |c: &mut case::Case| {
        c.analysis.tolerance = 1e-9;
        c.analysis.method = case::Method::DescribingFunction;
        c.analysis.max_iterations = 20000;
    };
    let (ld, md) = shipped(describing, 14000.0, 21000.0, 1000.0);
    let (rn, rd) = (run(&ln, &mn), run(&ld, &md));
    let mut compared = 0;
    for (pn, pd) in rn.branches[0].points.iter().zip(&rd.branches[0].points) {
        let (Some(vn), Some(vd)) = (pn.values(), pd.values()) else {
            continue;
        };
        if pd.status() != PointStatus::Converged || pn.period() != Some(1) {
            continue;
        }
        let (a, b) = (vd.meshes[0].dslr_max, vn.meshes[0].dslr_max);
        println!("{} rpm: describing {a:.6}, newton {b:.6}", pn.speed_rpm);
        assert!((a - b).abs() < 1e-5 * b, "{} rpm: {a} vs {b}", pn.speed_rpm);
        compared += 1;
    }
    assert!(compared >= 3, "{compared} points compared");
}

/// Without backlash the model is linear: its periodic solution is unique, and inside the
/// parametric instability region it is unstable and the motion grows without bound (nothing
/// to trace or land on). The sweep reports the solution with its verdict: unstable exactly
/// where the Floquet multiplier of the linear time-periodic system leaves the unit circle,
/// between the period doublings of the case with backlash (whose edges lie in contact).
#[test]
fn without_backlash_the_parametric_resonance_is_an_unstable_range() {
    let linear = |c: &mut case::Case| c.meshes[0].backlash_m = 0.0;
    let (loaded, model) = shipped(linear, 21000.0, 27000.0, 250.0);
    let r = run(&loaded, &model);
    let (low, high) = (22768.7, 25471.6);
    for b in &r.branches {
        for p in &b.points {
            let unstable = p.status() == PointStatus::Unstable;
            let expected = p.speed_rpm > low && p.speed_rpm < high;
            assert_eq!(
                unstable,
                expected,
                "{:?} {} rpm: {:?}",
                b.direction,
                p.speed_rpm,
                p.status()
            );
            assert_eq!(p.period(), Some(1));
        }
    }
    assert!(r.curves.is_empty(), "a linear model is swept stepped");
}

/// A time integration from rest inside the parametric resonance starts next to the unstable
/// period-1 orbit, from which it drifts away only slowly; the settle test must not take the
/// slow growth for a steady state: it reaches the period-2 motion the sweep reports.
#[test]
fn a_run_from_rest_in_the_parametric_resonance_reaches_the_period_two_motion() {
    let (loaded, model) = shipped(|_| {}, 23500.0, 24500.0, 500.0);
    let r = run(&loaded, &model);
    let hb = r.branches[0]
        .points
        .iter()
        .find(|p| p.speed_rpm == 24000.0)
        .unwrap();
    assert_eq!(hb.period(), Some(2));
    let hb_dslr = hb.values().unwrap().meshes[0].dslr_max;
    let td = steady_response(&model, 24000.0, &SimOptions::default(), None).unwrap();
    assert_eq!(td.summary.periodicity, Periodicity::PeriodN(2));
    let td_dslr = td.summary.meshes[0].dslr_max;
    println!("24000 rpm from rest: DSLR {td_dslr:.5} (HB period 2: {hb_dslr:.5})");
    assert!((td_dslr - hb_dslr).abs() < 2e-3 * hb_dslr);
}
