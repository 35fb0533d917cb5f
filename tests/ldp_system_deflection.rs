//! System deflection (support compliance S) and body torsion in the load distribution
//! (docs/ldp.md, "System deflection"), each against something computed here: today's
//! analysis bit for bit when they add nothing, ISO 6336-1's linear-foundation K_Hbeta, the
//! closed-form wind-up of a Winkler foundation on a twisting cylinder, and the fixed-point
//! iteration "misalignment from the load centre, load centre from the misalignment" that the
//! coupled solve replaces.

mod ldp_common;

use gearsim::ldp::{analyze, LdpError, LdpInput, LdpResult, LoadDistributionModel, PositionResult};
use ldp_common::PairToml;

const W: f64 = 4590.0;

fn support(s00: f64, s01: f64, s11: f64) -> String {
    format!(
        "[system_deflection]\nkind = \"compliance\"\napproach_per_force_m_per_n = {s00:e}\n\
         tilt_per_force_rad_per_n = {s01:e}\ntilt_per_moment_rad_per_n_m = {s11:e}\n"
    )
}

/// Kubo's 25/25 spur pair (thesis table 5.3) with `slices` face slices.
fn kubo(loads: &[f64], slices: usize) -> PairToml {
    let mut t = PairToml::kubo(loads);
    t.slices = slices;
    t
}

/// A 25/41 helical pair, m_n 4 mm, b 30 mm, beta 15 deg (eps_beta 0.62).
fn helical(loads: &[f64], slices: usize) -> PairToml {
    let mut t = PairToml::new(25, 41, 0.004, 0.030, loads);
    t.extra_pinion = "helix_angle_deg = 15.0\nhand = \"right\"".into();
    t.extra_gear = "helix_angle_deg = 15.0\nhand = \"left\"".into();
    t.slices = slices;
    t
}

fn run(t: &PairToml) -> LdpResult {
    analyze(&t.input()).unwrap_or_else(|e| panic!("{e}\n{}", t.text()))
}

fn solve(input: &LdpInput, load_n: f64, position: usize) -> PositionResult {
    LoadDistributionModel::new(input)
        .unwrap()
        .solve_position(load_n, position)
        .unwrap()
}

/// Line load at each face coordinate, all pairs summed, N/m.
fn face_line_load(p: &PositionResult) -> Vec<f64> {
    let ns = p.pairs[0].line_load_n_per_m.len();
    (0..ns)
        .map(|j| p.pairs.iter().map(|q| q.line_load_n_per_m[j]).sum())
        .collect()
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn rigid_or_zero_support_and_no_torsion_is_todays_analysis_bit_for_bit() {
    let loads = [2295.0, 6885.0];
    let modifications = "tip_relief = { kind = \"linear\", amount_m = 1.0e-5, start = \"long\" }\n\
                         lead = { crowning_m = 5.0e-6 }";
    for (name, base) in [("spur", kubo(&loads, 10)), ("helical", helical(&loads, 30))] {
        let mut base = base;
        base.extra_pinion = format!("{}\n{modifications}", base.extra_pinion);
        base.extra_pair = "misalignment_m = 8.0e-6".into();
        let reference = run(&base);
        assert!(!reference.system_deflection);
        for extra in [
            "[system_deflection]\nkind = \"rigid\"\n".to_string(),
            support(0.0, 0.0, 0.0),
        ] {
            let mut t = base.clone_with_pair(format!("misalignment_m = 8.0e-6\n{extra}"));
            t.extra_pinion = base.extra_pinion.clone();
            let r = run(&t);
            assert_eq!(r.load_cases, reference.load_cases, "{name}: {extra}");
            assert!(!r.system_deflection);
            // And so the files: no new columns, the same bytes.
            let dir = |tag: &str| {
                let d = std::env::temp_dir().join(format!(
                    "gearsim_sysdefl_{name}_{tag}_{}",
                    std::process::id()
                ));
                std::fs::create_dir_all(&d).unwrap();
                d
            };
            let (da, db) = (dir("a"), dir("b"));
            gearsim::output::ste::write_ste(&da, "m", &reference).unwrap();
            gearsim::output::ste::write_ste(&db, "m", &r).unwrap();
            for f in ["ste_m_positions.csv", "ste_m_summary.csv"] {
                assert_eq!(
                    std::fs::read(da.join(f)).unwrap(),
                    std::fs::read(db.join(f)).unwrap(),
                    "{name}: {f}"
                );
            }
            // Temporary output of this comparison only.
            let _ = std::fs::remove_dir_all(&da);
            let _ = std::fs::remove_dir_all(&db);
        }
        // Aligned and unmodified the spur face carries a uniform load: K_Hbeta = 1.
        if name == "spur" {
            let plain = run(&kubo(&loads, 10));
            for p in &plain.load_cases[0].positions {
                assert!((p.face_load_factor - 1.0).abs() < 1e-9);
                assert!(p.load_centre_m.abs() < 1e-12);
            }
        }
    }
}

/// A pure approach S00 moves the bodies apart uniformly: the load distribution is that of
/// rigid supports and the STE handed out (approach minus S00 W, the part the dynamic model
/// holds) is today's; the rigid-support comparison is today's analysis bit for bit.
#[test]
fn a_pure_support_approach_changes_only_what_the_dynamic_model_already_holds() {
    let base = kubo(&[W], 10);
    let reference = run(&base);
    let mut t = kubo(&[W], 10);
    t.extra_pair = support(2.0e-9, 0.0, 0.0);
    let r = run(&t);
    assert!(r.system_deflection);
    let s = &r.load_cases[0].summary;
    let s0 = &reference.load_cases[0].summary;
    let rigid = s.rigid_support.expect("rigid-support comparison");
    assert_eq!(rigid.ste_mean_m, s0.ste_mean_m);
    assert_eq!(rigid.ste_peak_to_peak_m, s0.ste_peak_to_peak_m);
    assert_eq!(
        rigid.mean_mesh_stiffness_secant_n_per_m,
        s0.mean_mesh_stiffness_secant_n_per_m
    );
    // The whole approach (what an analysis without the FE model would call the mesh): the
    // tooth mesh in series with S00 at every position.
    assert_eq!(s.dynamic_model_compliance_m_per_n, 2.0e-9);
    let positions = &reference.load_cases[0].positions;
    let whole = positions
        .iter()
        .map(|p| 1.0 / (1.0 / p.mesh_stiffness_secant_n_per_m + 2.0e-9))
        .sum::<f64>()
        / positions.len() as f64;
    assert!(relative(s.whole_system_mean_mesh_stiffness_secant_n_per_m, whole) < 1e-9);
    assert_eq!(
        s0.whole_system_mean_mesh_stiffness_secant_n_per_m,
        s0.mean_mesh_stiffness_secant_n_per_m
    );
    for (p, p0) in r.load_cases[0]
        .positions
        .iter()
        .zip(&reference.load_cases[0].positions)
    {
        // S00 W = 9.2 um on top of ~15 um: round-off of the subtraction ~1e-15 m.
        assert!((p.loaded_ste_m - p0.loaded_ste_m).abs() < 1e-13);
        assert!(
            relative(
                p.mesh_stiffness_tangent_n_per_m,
                p0.mesh_stiffness_tangent_n_per_m
            ) < 1e-6
        );
        assert_eq!(p.deflection_misalignment_m, 0.0);
        for (q, q0) in p.pairs.iter().zip(&p0.pairs) {
            assert!((q.load_n - q0.load_n).abs() < 1e-8 * W);
        }
    }
}

/// ISO 6336-1 linear foundation: a mesh stiffness c_gamma_beta per unit face width and a
/// linear misalignment F_beta_y across b give K_Hbeta = 1 + x / 2 (x = F_beta_y c b / W <= 2,
/// full contact) and sqrt(2 x) beyond (partial contact). The slices carry their loads at
/// their centres, which span b - b/n_s: the slice model is the ISO foundation with
/// F_beta_y (b - b/n_s) / b (5 % of K - 1 at 20 slices). c is the aligned pair's tangent
/// stiffness per unit face width at the same position (the local modulus of the Winkler
/// foundation); what remains is the Hertzian non-linearity (a line load varying across the
/// face stiffens the more loaded end): found 0.03-0.2 % in full contact and 0.05-0.7 % in
/// partial contact for Kubo's pair (against 0.8-3 % without the slice-centre correction);
/// tolerance 1.5 %.
fn iso_face_load_factor(f_beta_y: f64, c: f64, b: f64, slices: usize, load_n: f64) -> f64 {
    let x = f_beta_y * (b - b / slices as f64) / b * c * b / load_n;
    if x <= 2.0 {
        1.0 + 0.5 * x
    } else {
        (2.0 * x).sqrt()
    }
}

#[test]
fn face_load_factor_of_a_given_misalignment_is_iso_6336_linear_foundation() {
    let ns = 20;
    let b = 0.015;
    let aligned = run(&kubo(&[W], ns));
    for f_beta_y in [10.0e-6, 20.0e-6, 80.0e-6] {
        let mut t = kubo(&[W], ns);
        t.extra_pair = format!("misalignment_m = {f_beta_y:e}");
        let r = run(&t);
        // Double contact (r = 0) and single contact (r = 48).
        for i in [0, 48] {
            let p = &r.load_cases[0].positions[i];
            let c = aligned.load_cases[0].positions[i].mesh_stiffness_tangent_n_per_m / b;
            let iso = iso_face_load_factor(f_beta_y, c, b, ns, W);
            assert!(
                relative(p.face_load_factor, iso) < 0.015,
                "F_beta_y {f_beta_y:e}, position {i}: K_Hbeta {} vs ISO {iso}",
                p.face_load_factor
            );
            // The load moves towards the end with less initial separation (z = -b/2).
            assert!(p.load_centre_m < 0.0);
        }
    }
}

/// With a pure support tilt S11 the converged misalignment is the given one plus
/// S11 M b, M = W z_c: K_Hbeta follows ISO's relation with that F_beta_y, and the reported
/// deflection misalignment is S11 W z_c b with z_c from the line loads.
#[test]
fn a_support_tilt_reduces_the_misalignment_to_the_iso_relation_of_the_converged_one() {
    let ns = 20;
    let b = 0.015;
    let s11 = 5.0e-5;
    let f_given = 30.0e-6;
    let aligned = run(&kubo(&[W], ns));
    let mut t = kubo(&[W], ns);
    t.extra_pair = format!("misalignment_m = {f_given:e}\n{}", support(0.0, 0.0, s11));
    let r = run(&t);
    for i in [0, 48] {
        let p = &r.load_cases[0].positions[i];
        let w = face_line_load(p);
        let db = b / ns as f64;
        let z_c: f64 = w
            .iter()
            .enumerate()
            .map(|(j, wj)| wj * db * (-0.5 * b + (j as f64 + 0.5) * db))
            .sum::<f64>()
            / W;
        assert!((p.load_centre_m - z_c).abs() < 1e-12);
        let theta_b = s11 * W * z_c * b;
        assert!(relative(p.deflection_misalignment_m, theta_b) < 1e-9);
        // The tilt opposes the misalignment (load centre at -z tilts the separation up there).
        assert!(theta_b < 0.0 && theta_b > -f_given);
        let c = aligned.load_cases[0].positions[i].mesh_stiffness_tangent_n_per_m / b;
        let iso = iso_face_load_factor(f_given + theta_b, c, b, ns, W);
        assert!(
            relative(p.face_load_factor, iso) < 0.015,
            "position {i}: K_Hbeta {} vs ISO {iso}",
            p.face_load_factor
        );
        // K_Hbeta from the line loads.
        let k = w.iter().cloned().fold(0.0, f64::max) / (W / b);
        assert!(relative(p.face_load_factor, k) < 1e-12);
    }
    let s = &r.load_cases[0].summary;
    let n = r.load_cases[0].positions.len() as f64;
    let mean_k = r.load_cases[0]
        .positions
        .iter()
        .map(|p| p.face_load_factor)
        .sum::<f64>()
        / n;
    assert!(relative(s.mean_face_load_factor, mean_k) < 1e-12);
    assert!(s.max_face_load_factor >= s.mean_face_load_factor);
    let rigid = s.rigid_support.unwrap();
    // Rigid supports: the whole 30 um misalignment, a larger K_Hbeta.
    assert!(rigid.max_face_load_factor > s.max_face_load_factor);
}

/// A Winkler foundation of modulus k' per unit face width on a cylinder twisting under the
/// torque it carries (torque entering at s = 0, the far end s = b free): with psi the
/// approach less the wind-up r_b phi, G J phi' = r_b int_s^b w and w = k' psi give
/// psi'' = lambda^2 psi, psi'(b) = 0, lambda^2 = k' r_b^2 / (G J), so
/// w(s) = W lambda cosh(lambda (b - s)) / sinh(lambda b) and K_Hbeta = lambda b coth(lambda b).
/// Body diameter 35 mm (lambda b about 0.9; a slender body to make the effect large), 40
/// slices. Compared: each slice's load with the closed form integrated over the slice.
/// Tolerance 0.2 % (found 0.06 %): k' is the aligned pair's tangent stiffness per unit face
/// width, and the line load varies by 30-40 % across the face, so the Hertzian non-linearity
/// remains (the discretisation error of the kernel min(s_j, s_k) at slice centres is
/// ~ (lambda b / n_s)^2 ~ 6e-4).
#[test]
fn body_torsion_is_the_winkler_foundation_on_a_twisting_cylinder() {
    let ns = 40;
    let b = 0.015;
    let d: f64 = 0.035;
    let aligned = run(&kubo(&[W], ns));
    let torsion = |member: &str, end: &str| {
        let mut t = kubo(&[W], ns);
        let line = format!("body_torsion = {{ torque_enters_at = \"{end}\", diameter_m = {d} }}");
        if member == "pinion" {
            t.extra_pinion = line;
        } else {
            t.extra_gear = line;
        }
        run(&t)
    };
    let minus = torsion("pinion", "minus");
    let plus = torsion("pinion", "plus");
    let gear_minus = torsion("gear", "minus");
    let g = &minus.geometry;
    let (e, nu) = (2.06e11, 0.3);
    let gj = e / (2.0 * (1.0 + nu)) * std::f64::consts::PI * d.powi(4) / 32.0;
    let r_b = g.pinion.base_radius_m;
    let c_dyn = minus.load_cases[0].summary.dynamic_model_compliance_m_per_n;
    assert!(relative(c_dyn, r_b * r_b * 0.5 * b / gj) < 1e-12);
    for i in [0, 48] {
        let p = &minus.load_cases[0].positions[i];
        let k_prime = aligned.load_cases[0].positions[i].mesh_stiffness_tangent_n_per_m / b;
        let lambda = (k_prime * r_b * r_b / gj).sqrt();
        let db = b / ns as f64;
        let w = face_line_load(p);
        for (j, wj) in w.iter().enumerate() {
            let (s0, s1) = (j as f64 * db, (j + 1) as f64 * db);
            let closed = W * ((lambda * (b - s0)).sinh() - (lambda * (b - s1)).sinh())
                / (lambda * b).sinh()
                / db;
            assert!(
                relative(*wj, closed) < 2e-3,
                "position {i}, slice {j}: {wj} vs closed form {closed} N/m"
            );
        }
        // K_Hbeta = lambda b coth(lambda b) at the end itself; the slice model's is the mean
        // over the end slice.
        let k_closed = lambda * b / (lambda * b).tanh();
        let k_slice =
            b * ((lambda * b).sinh() - (lambda * (b - db)).sinh()) / (lambda * b).sinh() / db;
        assert!(k_slice < k_closed && k_closed - k_slice < 0.6 * lambda * lambda * b * db);
        assert!(relative(p.face_load_factor, k_slice) < 2e-3);
        // The far end winds up by r_b^2 / (G J) sum F s (the separation rises towards +b/2).
        let wind_up: f64 = w
            .iter()
            .enumerate()
            .map(|(j, wj)| wj * db * (j as f64 + 0.5) * db)
            .sum::<f64>()
            * r_b
            * r_b
            / gj;
        assert!(relative(p.deflection_misalignment_m, wind_up) < 1e-9);

        // Torque entering at the other end: the mirror image.
        let q = &plus.load_cases[0].positions[i];
        let wq = face_line_load(q);
        for j in 0..ns {
            assert!((w[j] - wq[ns - 1 - j]).abs() < 1e-9 * w[j]);
        }
        assert!(relative(q.loaded_ste_m, p.loaded_ste_m) < 1e-9);
        assert!(relative(q.deflection_misalignment_m, -p.deflection_misalignment_m) < 1e-9);
        // The gear's body (equal base radius) entering at the same end: the same problem.
        let gq = &gear_minus.load_cases[0].positions[i];
        assert!(relative(gq.loaded_ste_m, p.loaded_ste_m) < 1e-9);
        assert!(relative(gq.face_load_factor, p.face_load_factor) < 1e-9);
        // The STE handed out is measured from the face-centre section under a load at the
        // face centre: the approach less W r_b^2 (b/2) / (G J). At the slice next to the
        // entry end (s = db/2, all other slices beyond it) the approach is the tooth
        // deflection under its line load w_0 plus the wind-up r_b^2 W (db/2) / (G J); the
        // tooth deflection under a uniform line load w_0 is the aligned pair's STE at the
        // load w_0 b (every slice alike). Exact up to the Hertzian update's tolerance.
        let tooth = solve(&kubo(&[W], ns).input(), w[0] * b, i).loaded_ste_m;
        let expected = tooth + r_b * r_b * W * (0.5 * db) / gj - W * r_b * r_b * (0.5 * b) / gj;
        assert!(
            (p.loaded_ste_m - expected).abs() < 1e-9 * tooth,
            "position {i}: STE {} vs {expected} m",
            p.loaded_ste_m
        );
    }
    // Default diameter (the root diameter, 90 mm): a small effect, K_Hbeta within 1 %.
    let mut t = kubo(&[W], ns);
    t.extra_pinion = "body_torsion = { torque_enters_at = \"minus\" }".into();
    let r = run(&t);
    let k = r.load_cases[0].summary.max_face_load_factor;
    assert!(k > 1.0 && k < 1.01, "K_Hbeta {k}");
}

/// The coupled solve is the fixed point of "rigid supports with misalignment_m = given +
/// theta b, theta = S01 W + S11 W z_c, z_c the load centre of the previous solve": iterate
/// it to consistency and compare the load distribution, K_Hbeta and the STE. The coupled
/// STE handed out is the rigid solve's approach plus the uniform part S00 W + S01 M of the
/// support's approach, less S00 W: delta_rigid + S01 W z_c. Tolerance 1e-9 relative (found
/// 1e-11): both solves stop their Hertzian update at force changes below 1e-10 W.
#[test]
fn the_coupled_solve_is_the_fixed_point_of_misalignment_and_load_centre() {
    let (s00, s01) = (2.0e-9, 5.0e-8);
    let given = 20.0e-6;
    // S11 such that the iteration contracts by about S11 c b^3 / 12 = 0.3 per step (c the
    // mesh stiffness per unit face width; the map z_c -> misalignment -> z_c of a linear
    // foundation); beyond 1 it would diverge, the coupled solve does not care.
    for (name, base, b, s11, positions) in [
        ("spur", kubo(&[W], 20), 0.015, 5.0e-5, vec![0, 48]),
        ("helical", helical(&[W], 30), 0.030, 6.0e-6, vec![10]),
    ] {
        let mut coupled = base_clone(&base);
        coupled.extra_pair = format!("misalignment_m = {given:e}\n{}", support(s00, s01, s11));
        let coupled_input = coupled.input();
        for &i in &positions {
            let target = solve(&coupled_input, W, i);
            let mut z_c = 0.0;
            let mut rigid = None;
            for _ in 0..200 {
                let mut t = base_clone(&base);
                let misalignment = given + (s01 * W + s11 * W * z_c) * b;
                t.extra_pair = format!("misalignment_m = {misalignment:e}");
                let p = solve(&t.input(), W, i);
                let change = (p.load_centre_m - z_c).abs();
                z_c = p.load_centre_m;
                rigid = Some(p);
                if change < 1e-15 {
                    break;
                }
            }
            let rigid = rigid.unwrap();
            let context = format!("{name}, position {i}");
            assert!(
                (rigid.load_centre_m - target.load_centre_m).abs() < 1e-9 * b,
                "{context}"
            );
            assert!(
                relative(target.face_load_factor, rigid.face_load_factor) < 1e-9,
                "{context}: K_Hbeta {} vs {}",
                target.face_load_factor,
                rigid.face_load_factor
            );
            let ste = rigid.loaded_ste_m + s01 * W * z_c;
            assert!(
                relative(target.loaded_ste_m, ste) < 1e-9,
                "{context}: STE {} vs {ste}",
                target.loaded_ste_m
            );
            let theta_b = (s01 * W + s11 * W * z_c) * b;
            assert!((target.deflection_misalignment_m - theta_b).abs() < 1e-9 * given);
            let (wt, wr) = (face_line_load(&target), face_line_load(&rigid));
            let w_max = wt.iter().cloned().fold(0.0, f64::max);
            for (a, c) in wt.iter().zip(&wr) {
                assert!((a - c).abs() < 1e-9 * w_max, "{context}: {a} vs {c} N/m");
            }
        }
    }
}

fn base_clone(t: &PairToml) -> PairToml {
    let mut c = PairToml::new(t.z1, t.z2, t.module_m, t.face_width_m, &t.loads_n);
    c.positions = t.positions;
    c.slices = t.slices;
    c.harmonics = t.harmonics;
    c.extra_pinion = t.extra_pinion.clone();
    c.extra_gear = t.extra_gear.clone();
    c.extra_pair = t.extra_pair.clone();
    c.extra_analysis = t.extra_analysis.clone();
    c
}

trait WithPair {
    fn clone_with_pair(&self, pair: String) -> PairToml;
}

impl WithPair for PairToml {
    fn clone_with_pair(&self, pair: String) -> PairToml {
        let mut c = base_clone(self);
        c.extra_pair = pair;
        c
    }
}

fn field_of(t: &PairToml) -> String {
    match LoadDistributionModel::new(&t.input()) {
        Err(LdpError::InvalidInput { field, message }) => {
            assert!(!message.is_empty());
            field
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted:\n{}", t.text()),
    }
}

#[test]
fn bad_system_deflection_is_refused_naming_the_field() {
    let with_pair = |pair: String| kubo(&[W], 4).clone_with_pair(pair);
    // Not positive semi-definite: S01^2 = 1e-14 > S00 S11 = 1e-15.
    assert_eq!(
        field_of(&with_pair(support(1.0e-9, 1.0e-7, 1.0e-6))),
        "system_deflection.tilt_per_force_rad_per_n"
    );
    assert_eq!(
        field_of(&with_pair(support(-1.0e-9, 0.0, 1.0e-6))),
        "system_deflection.approach_per_force_m_per_n"
    );
    assert_eq!(
        field_of(&with_pair(support(1.0e-9, 0.0, -1.0e-6))),
        "system_deflection.tilt_per_moment_rad_per_n_m"
    );
    assert_eq!(
        field_of(&with_pair(support(1.0e-9, f64::INFINITY, 1.0e-6))),
        "system_deflection.tilt_per_force_rad_per_n"
    );
    // Rank one (S01^2 = S00 S11, a single spring off the face centre) is PSD: accepted.
    let t = with_pair(support(1.0e-9, 1.0e-7, 1.0e-5));
    assert!(LoadDistributionModel::new(&t.input()).is_ok());
    // The FE model's compliance exists only in a case.
    let fe = with_pair("[system_deflection]\nkind = \"fe\"\n".into());
    assert_eq!(field_of(&fe), "system_deflection.kind");
    // An S01 M far beyond the tooth deflection (S01 = 5e-7 1/N: 11 um of face-centre approach
    // less under a load centre 5 mm off) leaves no elastic mesh deflection: a clear error, not
    // a negative stiffness.
    let mut t = helical(&[W], 30);
    t.extra_pair = format!(
        "misalignment_m = 2.0e-5\n{}",
        support(1.0e-8, 5.0e-7, 5.0e-5)
    );
    match LoadDistributionModel::new(&t.input())
        .unwrap()
        .solve_position(W, 10)
    {
        Err(LdpError::NonFinite { what }) => assert!(what.contains("system deflection"), "{what}"),
        other => panic!("expected a non-physical-result error, got {other:?}"),
    }
    // A body diameter must be positive.
    for d in ["-0.03", "0.0"] {
        let mut t = kubo(&[W], 4);
        t.extra_gear =
            format!("body_torsion = {{ torque_enters_at = \"plus\", diameter_m = {d} }}");
        assert_eq!(field_of(&t), "gear.body_torsion.diameter_m");
    }
}

#[test]
fn system_deflection_columns_are_written() {
    let mut t = kubo(&[W], 10);
    t.extra_pair = support(2.0e-9, 1.0e-8, 1.0e-6);
    let r = run(&t);
    let dir = std::env::temp_dir().join(format!("gearsim_sysdefl_cols_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    gearsim::output::ste::write_ste(&dir, "m", &r).unwrap();
    let summary = std::fs::read_to_string(dir.join("ste_m_summary.csv")).unwrap();
    let header = summary.lines().next().unwrap();
    for c in [
        "max_face_load_factor",
        "mean_face_load_factor",
        "mean_load_centre_m",
        "mean_deflection_misalignment_m",
        "rigid_support_ste_mean_m",
        "rigid_support_mean_mesh_stiffness_secant_n_per_m",
        "dynamic_model_compliance_m_per_n",
        "whole_system_mean_mesh_stiffness_secant_n_per_m",
    ] {
        assert!(header.split(',').any(|h| h == c), "{c} in {header}");
    }
    assert!(!summary.contains("NaN"));
    let positions = std::fs::read_to_string(dir.join("ste_m_positions.csv")).unwrap();
    let header = positions.lines().next().unwrap();
    for c in [
        "face_load_factor",
        "load_centre_m",
        "deflection_misalignment_m",
    ] {
        assert!(header.split(',').any(|h| h == c), "{c} in {header}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
