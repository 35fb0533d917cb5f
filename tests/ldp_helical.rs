//! Helical gears in the load-distribution analysis (docs/ldp.md, "Helical gears"): the spur
//! pair as the limit, the STE against the overlap ratio (ISO 6336 / LTCA trends and the sinc
//! law of the thin-slice model), the mean mesh stiffness against ISO 6336-1 method B, the
//! contact-line length against its closed form, the transverse geometry against ISO 21771,
//! and bad input.

mod ldp_common;

use std::f64::consts::PI;

use gearsim::ldp::{analyze, GearPairGeometry, LdpError, LdpResult};
use ldp_common::PairToml;

/// A helical pair of the standard rack (x = 0): z1/z2, normal module, face width, helix angle,
/// right-hand pinion and left-hand gear.
fn helical(z1: u32, z2: u32, m_n: f64, b: f64, beta_deg: f64, loads_n: &[f64]) -> PairToml {
    let mut t = PairToml::new(z1, z2, m_n, b, loads_n);
    t.extra_pinion = format!("helix_angle_deg = {beta_deg}\nhand = \"right\"");
    t.extra_gear = format!("helix_angle_deg = {beta_deg}\nhand = \"left\"");
    t
}

fn run(t: &PairToml) -> LdpResult {
    analyze(&t.input()).unwrap_or_else(|e| panic!("{e}\n{}", t.text()))
}

/// Transverse contact ratio computed here from ISO 21771 (x = 0, h_a* = 1, at the reference
/// centre distance): m_t = m_n / cos(beta), tan(alpha_t) = tan(alpha_n) / cos(beta),
/// eps_alpha = (sqrt(r_a1^2 - r_b1^2) + sqrt(r_a2^2 - r_b2^2) - a sin(alpha_t)) / p_bt.
fn iso21771_transverse_contact_ratio(z1: f64, z2: f64, m_n: f64, beta: f64) -> f64 {
    let alpha_n = 20f64.to_radians();
    let m_t = m_n / beta.cos();
    let alpha_t = (alpha_n.tan() / beta.cos()).atan();
    let (r1, r2) = (m_t * z1 / 2.0, m_t * z2 / 2.0);
    let (rb1, rb2) = (r1 * alpha_t.cos(), r2 * alpha_t.cos());
    let (ra1, ra2) = (r1 + m_n, r2 + m_n);
    let g =
        (ra1 * ra1 - rb1 * rb1).sqrt() + (ra2 * ra2 - rb2 * rb2).sqrt() - (r1 + r2) * alpha_t.sin();
    g / (PI * m_t * alpha_t.cos())
}

#[test]
fn zero_helix_angle_is_the_spur_pair_and_a_tiny_one_tends_to_it() {
    let loads = [2295.0, 6885.0];
    let mut spur = PairToml::kubo(&loads);
    spur.extra_pinion = "tip_relief = { kind = \"linear\", amount_m = 1.0e-5, start = \"long\" }\n\
                         lead = { crowning_m = 5.0e-6 }"
        .into();
    let base = run(&spur);
    // An explicit zero is the default: the same numbers, bit for bit.
    let mut zero = PairToml::kubo(&loads);
    zero.extra_pinion = format!("{}\nhelix_angle_deg = 0.0", spur.extra_pinion);
    zero.extra_gear = "helix_angle_deg = 0.0".into();
    assert_eq!(run(&zero).load_cases, base.load_cases);
    // Hands on a spur pair (a study varying beta from 0 writes them once) change nothing,
    // whichever way round and even if equal.
    for (hp, hg) in [("right", "left"), ("left", "right"), ("left", "left")] {
        let mut handed = PairToml::kubo(&loads);
        handed.extra_pinion = format!(
            "{}
hand = \"{hp}\"",
            spur.extra_pinion
        );
        handed.extra_gear = format!("hand = \"{hg}\"");
        assert_eq!(run(&handed).load_cases, base.load_cases, "{hp}/{hg}");
    }
    assert_eq!(base.geometry.overlap_ratio, 0.0);
    assert_eq!(
        base.geometry.total_contact_ratio,
        base.geometry.contact_ratio
    );

    // A helix of 1e-7 deg runs the helical path (per-slice contact points, inclined contact
    // lines 3e-11 m apart across the face) and must give the spur numbers to about the size
    // of that inclination relative to the path of contact (1e-8), except where a pair sits
    // exactly on the start of contact (position 0: the spur pair's slices all touch, the
    // helical pair's trailing slices are not yet in the path; that pair carries load there
    // because of the tip relief of its partner).
    let mut tiny = PairToml::kubo(&loads);
    tiny.extra_pinion = format!(
        "{}\nhelix_angle_deg = 1e-7\nhand = \"right\"",
        spur.extra_pinion
    );
    tiny.extra_gear = "helix_angle_deg = 1e-7\nhand = \"left\"".into();
    let near = run(&tiny);
    for (a, b) in base.load_cases.iter().zip(&near.load_cases) {
        for (p, q) in a.positions.iter().zip(&b.positions).skip(1) {
            let rel = |x: f64, y: f64| (x - y).abs() / x.abs();
            assert!(
                rel(p.loaded_ste_m, q.loaded_ste_m) < 1e-6,
                "{} {}",
                p.loaded_ste_m,
                q.loaded_ste_m
            );
            assert!(
                rel(
                    p.mesh_stiffness_secant_n_per_m,
                    q.mesh_stiffness_secant_n_per_m
                ) < 1e-6,
                "{} {}",
                p.mesh_stiffness_secant_n_per_m,
                q.mesh_stiffness_secant_n_per_m
            );
            assert_eq!(p.pairs_in_contact, q.pairs_in_contact);
        }
    }
}

#[test]
fn transverse_geometry_and_contact_ratios_follow_iso_21771() {
    for (z1, z2, m_n, b, beta_deg) in [
        (25, 25, 0.004, 0.040, 15.0),
        (20, 61, 0.003, 0.030, 25.0),
        (31, 45, 0.002, 0.025, 8.0),
    ] {
        let t = helical(z1, z2, m_n, b, beta_deg, &[1000.0]);
        let g = GearPairGeometry::new(&t.input()).unwrap();
        let beta = f64::to_radians(beta_deg);
        let alpha_n = 20f64.to_radians();
        let alpha_t = (alpha_n.tan() / beta.cos()).atan();
        let beta_b = (beta.sin() * alpha_n.cos()).asin();
        // Same formulas evaluated in another order: round-off only.
        assert!((g.pressure_angle_rad - alpha_t).abs() < 1e-14);
        assert!((g.base_helix_angle_rad - beta_b).abs() < 1e-14);
        // tan(beta_b) = tan(beta) cos(alpha_t) (ISO 21771), an independent identity.
        assert!((beta_b.tan() - beta.tan() * alpha_t.cos()).abs() < 1e-14);
        let r1 = m_n * z1 as f64 / (2.0 * beta.cos());
        assert!((g.pinion.reference_radius_m - r1).abs() < 1e-15);
        assert!((g.pinion.base_radius_m - r1 * alpha_t.cos()).abs() < 1e-15);
        assert!(
            (g.operating_centre_distance_m - m_n * (z1 + z2) as f64 / (2.0 * beta.cos())).abs()
                < 1e-12
        );
        let eps_a = iso21771_transverse_contact_ratio(z1 as f64, z2 as f64, m_n, beta);
        let eps_b = b * beta.sin() / (PI * m_n);
        println!(
            "{z1}/{z2} m_n {m_n} beta {beta_deg}: eps_alpha {:.5} ({eps_a:.5}), eps_beta {:.5} ({eps_b:.5})",
            g.contact_ratio, g.overlap_ratio
        );
        assert!((g.contact_ratio - eps_a).abs() < 1e-10);
        assert!((g.overlap_ratio - eps_b).abs() < 1e-12);
        // eps_beta = b tan(beta_b) / p_bt: the contact line spans the face in that many pitches.
        assert!((g.overlap_ratio - b * beta_b.tan() / g.base_pitch_m).abs() < 1e-12);
        assert!((g.total_contact_ratio - eps_a - eps_b).abs() < 1e-12);
    }
    // The shipped case's numbers (cases/helical_ste.toml header).
    let loaded = gearsim::case::load(std::path::Path::new("cases/helical_ste.toml")).unwrap();
    let input = loaded.case().meshes[0].ldp.clone().unwrap();
    let g = GearPairGeometry::new(&input).unwrap();
    assert!(
        (g.contact_ratio - 1.5401).abs() < 1e-4,
        "{}",
        g.contact_ratio
    );
    assert!(
        (g.overlap_ratio - 0.8238).abs() < 1e-4,
        "{}",
        g.overlap_ratio
    );
    assert!((g.operating_centre_distance_m - 0.10352762).abs() < 1e-8);
    assert!((g.pinion.base_radius_m * 2.0 - 0.09687817).abs() < 1e-8);
}

#[test]
fn mean_contact_line_length_is_b_eps_alpha_over_cos_beta_b() {
    // Closed form: each face slice of width db has a contact line of length db / cos(beta_b)
    // in every pair whose contact point on it is within the path of contact; averaged over a
    // base pitch of travel that is eps_alpha pairs per slice, so the mean total length is
    // b eps_alpha / cos(beta_b) whatever the overlap ratio. Sampling N positions counts each
    // slice's pairs with an error below 1/N at each end of the path, so the mean is within
    // 2 / (N eps_alpha) of the closed form.
    let n = 128;
    for (b, beta_deg) in [(0.020, 10.0), (0.040, 15.0), (0.050, 30.0)] {
        let mut t = helical(25, 41, 0.004, b, beta_deg, &[3000.0]);
        t.positions = n;
        t.slices = 50;
        let r = run(&t);
        let g = &r.geometry;
        let closed = b * g.contact_ratio / g.base_helix_angle_rad.cos();
        let s = &r.load_cases[0].summary;
        let rel = (s.mean_contact_line_length_m - closed).abs() / closed;
        println!(
            "b {b} beta {beta_deg}: eps_beta {:.3}, mean contact length {:.5e} m, closed form {closed:.5e} m ({rel:.2e})",
            g.overlap_ratio, s.mean_contact_line_length_m
        );
        assert!(rel < 2.0 / (n as f64 * g.contact_ratio), "{rel}");
        // Several pairs share the load: with eps_gamma > 2 at least two pairs somewhere.
        let max_pairs = r.load_cases[0]
            .positions
            .iter()
            .map(|p| p.pairs_in_contact)
            .max()
            .unwrap();
        assert!(
            max_pairs as f64 >= g.total_contact_ratio.floor(),
            "{max_pairs}"
        );
    }
    // The length at every position against its closed form: with the leading face end of
    // pair k at x_k = t + k base pitches from the start of contact (t the mesh-cycle
    // fraction), its contact line covers [x_k - eps_beta, x_k], and the part within
    // [0, eps_alpha] has length b' / eps_beta times their overlap (b' = b / cos(beta_b)).
    // The slicing counts whole slices: at most one slice length off at each end of each of
    // the (at most ceil(eps_gamma) + 1) lines. At an integer overlap ratio the closed form is
    // constant.
    for eps_beta in [0.5, 1.0, 1.37] {
        let beta: f64 = 15f64.to_radians();
        let b = eps_beta * PI * 0.004 / beta.sin();
        let mut t = helical(25, 41, 0.004, b, 15.0, &[3000.0]);
        t.slices = 60;
        let r = run(&t);
        let g = &r.geometry;
        let full = b / g.base_helix_angle_rad.cos();
        let slice = full / 60.0;
        let lines = g.total_contact_ratio.ceil() + 1.0;
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for p in &r.load_cases[0].positions {
            let tt = p.mesh_cycle_fraction;
            let closed: f64 = (0..6)
                .map(|k| {
                    let x = tt + k as f64;
                    let overlap = x.min(g.contact_ratio) - (x - eps_beta).max(0.0);
                    overlap.max(0.0) * full / eps_beta
                })
                .sum();
            lo = lo.min(closed);
            hi = hi.max(closed);
            assert!(
                (p.contact_line_length_m - closed).abs() <= 2.0 * lines * slice + 1e-12,
                "eps_beta {eps_beta}, t {tt}: {} vs closed form {closed}",
                p.contact_line_length_m
            );
        }
        println!("eps_beta {eps_beta}: closed-form contact length {lo:.4e} .. {hi:.4e} m");
        if eps_beta == 1.0 {
            assert!(hi - lo < 1e-12 * full);
        }
    }
}

/// STE peak-to-peak (m), STE first-harmonic amplitude (m), mean STE (m), mean secant
/// stiffness per unit face width (N/m^2) and first-harmonic amplitude of the secant stiffness
/// per unit face width (N/m^2) of an unmodified 25/41 pair, m_n = 4 mm, beta = 15 deg, at
/// overlap ratio `eps_beta` and 300 N/mm.
fn ste_at_overlap(eps_beta: f64) -> (f64, f64, f64, f64, f64) {
    let beta = 15f64.to_radians();
    let b = eps_beta * PI * 0.004 / beta.sin();
    let mut t = helical(25, 41, 0.004, b, 15.0, &[3.0e5 * b]);
    t.slices = 80;
    let r = run(&t);
    let lc = &r.load_cases[0];
    let k: Vec<f64> = lc
        .positions
        .iter()
        .map(|p| p.mesh_stiffness_secant_n_per_m / b)
        .collect();
    let k1 = gearsim::ldp::fourier_coefficients(&k, 1).unwrap()[1].norm();
    (
        lc.summary.ste_peak_to_peak_m,
        lc.harmonics.amplitudes_m[1],
        lc.summary.ste_mean_m,
        lc.summary.mean_mesh_stiffness_secant_n_per_m / b,
        k1,
    )
}

#[test]
fn ste_falls_with_the_overlap_ratio_and_is_least_near_one() {
    // ISO 6336-1 (the K_v and mesh-stiffness background) and published LTCA results (e.g.
    // Umezawa's helical-gear vibration charts): at constant load per unit face width the STE
    // fluctuation of an unmodified pair falls as the overlap ratio grows and has its minima
    // at integer overlap ratios, where the total contact-line length is constant.
    // The thin-slice model also gives the law of the first harmonic: the mesh stiffness is
    // the face integral of the same transverse stiffness shifted by z tan(beta_b), so its
    // harmonic h is that of a zero-overlap pair times sinc(h eps_beta) =
    // sin(pi h eps_beta) / (pi h eps_beta); the STE, W / k to first order, follows it.
    let eps = [0.1, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0];
    let rows: Vec<(f64, f64, f64, f64, f64)> = eps.iter().map(|&e| ste_at_overlap(e)).collect();
    let sinc = |x: f64| (PI * x).sin() / (PI * x);
    let (_, a_ref, _, _, k1_ref) = rows[0];
    for (e, (pp, a1, mean, k, k1)) in eps.iter().zip(&rows) {
        println!(
            "eps_beta {e:4.2}: STE p-p {:.4e} m, |X_1| {:.4e} m ({:.4} of eps 0.1), |K_1|/b {:.4e} N/m^2 ({:.4} of eps 0.1; sinc ratio {:.4}), mean {:.4e} m, k/b {:.4e} N/m^2",
            pp,
            a1,
            a1 / a_ref,
            k1,
            k1 / k1_ref,
            (sinc(*e) / sinc(0.1)).abs(),
            mean,
            k
        );
    }
    // Monotone fall up to eps_beta = 1.
    for i in 0..4 {
        assert!(
            rows[i + 1].0 < rows[i].0,
            "p-p not falling at eps_beta {}",
            eps[i + 1]
        );
        assert!(
            rows[i + 1].1 < rows[i].1,
            "|X_1| not falling at eps_beta {}",
            eps[i + 1]
        );
    }
    // A minimum near 1: smaller than at 0.75 and 1.25 (the fluctuation comes back between
    // integers), and the first harmonic nearly gone (sinc(1) = 0; what is left comes from the
    // slicing and the non-linear Hertzian compliance): below 3 % of that at 0.1.
    assert!(rows[4].0 < rows[3].0 && rows[4].0 < rows[5].0);
    assert!(rows[4].1 < 0.03 * a_ref, "{}", rows[4].1 / a_ref);
    assert!(rows[7].1 < 0.03 * a_ref, "{}", rows[7].1 / a_ref);
    // The first harmonic of the mesh stiffness follows the sinc law within 0.01 of the
    // eps 0.1 value (the Hertzian non-linearity and the slicing make the rest). The STE's
    // first harmonic falls faster (measured 0.89, 0.58, 0.26 against sinc 0.92, 0.65, 0.31 at
    // 0.25, 0.5, 0.75): W / k is far from linear in k when k swings by +-30 %.
    for i in 1..7 {
        let law = (sinc(eps[i]) / sinc(0.1)).abs();
        assert!(
            (rows[i].4 / k1_ref - law).abs() < 0.01,
            "eps_beta {}: {} vs sinc {}",
            eps[i],
            rows[i].4 / k1_ref,
            law
        );
        assert!(rows[i].1 / a_ref < law + 0.01);
    }
    // At constant load per unit face width the mean stiffness per unit face width hardly
    // changes with the face width (the same transverse section): within 1 % (measured 0.4 %).
    // The mean STE does change (by 6 %): the mean of W / k exceeds W / mean(k) by about the
    // variance of k, which the overlap removes.
    for r in &rows {
        assert!(
            (r.3 / rows[0].3 - 1.0).abs() < 0.01,
            "{} vs {}",
            r.3,
            rows[0].3
        );
    }
}

#[test]
fn mean_mesh_stiffness_against_iso_6336_method_b_for_helical_pairs() {
    // ISO 6336-1 method B with the helical factors (virtual numbers of teeth z_n, c' x
    // cos(beta)), computed here independently of gearsim's iso6336_mesh_stiffness, and
    // compared with the mean secant stiffness along the transverse line of action within
    // the 15 % band of the spur check (tests/ldp_stiffness.rs).
    for (z1, z2, m_n, b, beta_deg, w) in [
        (25, 25, 0.004, 0.040, 15.0, 8000.0),
        (20, 61, 0.003, 0.030, 25.0, 6000.0),
        (31, 45, 0.002, 0.025, 8.0, 4000.0),
        (25, 41, 0.004, 0.050, 30.0, 10000.0),
    ] {
        let t = helical(z1, z2, m_n, b, beta_deg, &[w]);
        let r = run(&t);
        let g = &r.geometry;
        let beta = f64::to_radians(beta_deg);
        let beta_b = g.base_helix_angle_rad;
        let zn = |z: u32| z as f64 / (beta_b.cos().powi(2) * beta.cos());
        let q = 0.04723 + 0.15551 / zn(z1) + 0.25791 / zn(z2);
        // N/(mm um): C_M = 0.8, C_R = 1, C_B = 1 + 0.5 (1.2 - 1.25) = 0.975 (h_fP = 1.25 m_n,
        // alpha_n = 20 deg), no load factor (F_t/b > 100 N/mm).
        let c_single = 1.0 / q * 0.8 * 0.975 * beta.cos();
        assert!(w * g.pressure_angle_rad.cos() / (b * 1e3) > 100.0);
        let c_gamma = c_single * (0.75 * g.contact_ratio + 0.25);
        let iso = c_gamma * 1e9 * b;
        let s = &r.load_cases[0].summary;
        assert!((s.iso6336_mesh_stiffness_n_per_m / iso - 1.0).abs() < 1e-12);
        let ratio = s.mean_mesh_stiffness_secant_n_per_m / iso;
        println!(
            "{z1}/{z2} m_n {m_n} b {b} beta {beta_deg}: eps {:.3} + {:.3}, k_mean {:.4e} N/m, ISO {iso:.4e} N/m, ratio {ratio:.3}",
            g.contact_ratio, g.overlap_ratio, s.mean_mesh_stiffness_secant_n_per_m
        );
        assert!((ratio - 1.0).abs() < 0.15, "ratio {ratio}");
    }
}

#[test]
fn shipped_helical_case_runs_with_ste_ldp() {
    let loaded = gearsim::case::load(std::path::Path::new("cases/helical_ste.toml")).unwrap();
    let input = loaded.case().meshes[0].ldp.clone().unwrap();
    let r = analyze(&input).unwrap();
    for lc in &r.load_cases {
        let s = &lc.summary;
        assert!(s.ste_peak_to_peak_m.is_finite() && s.ste_peak_to_peak_m > 0.0);
        // Stiffness rises with load (Hertz), and the pair with eps_gamma 2.36 always has at
        // least two pairs in the path of contact.
        assert!(lc.positions.iter().all(|p| p.pairs.len() >= 2));
    }
    let k: Vec<f64> = r
        .load_cases
        .iter()
        .map(|l| l.summary.mean_mesh_stiffness_secant_n_per_m)
        .collect();
    assert!(k[0] < k[1] && k[1] < k[2], "{k:?}");
    // The dynamic model takes the mean stiffness and loaded STE of the LDP at the static load.
    let model = gearsim::model::Model::from_case(&loaded).unwrap();
    let km = model.meshes[0].stiffness_n_per_m;
    assert!((km / k[1] - 1.0).abs() < 1e-12, "{km} vs {}", k[1]);
}

#[test]
fn bad_helical_input_is_rejected_with_the_field_named() {
    let cases: [(&str, &str, &str); 5] = [
        (
            "helix_angle_deg = 50.0\nhand = \"right\"",
            "helix_angle_deg = 50.0\nhand = \"left\"",
            "pinion.helix_angle_deg",
        ),
        (
            "helix_angle_deg = -5.0\nhand = \"right\"",
            "helix_angle_deg = -5.0\nhand = \"left\"",
            "pinion.helix_angle_deg",
        ),
        (
            "helix_angle_deg = 15.0",
            "helix_angle_deg = 15.0\nhand = \"left\"",
            "pinion.hand",
        ),
        (
            "helix_angle_deg = 15.0\nhand = \"right\"",
            "helix_angle_deg = 15.0\nhand = \"right\"",
            "gear.hand",
        ),
        (
            "helix_angle_deg = 15.0\nhand = \"right\"",
            "helix_angle_deg = 14.0\nhand = \"left\"",
            "gear.helix_angle_deg",
        ),
    ];
    for (pinion, gear, field) in cases {
        let mut t = PairToml::kubo(&[1000.0]);
        t.extra_pinion = pinion.into();
        t.extra_gear = gear.into();
        match analyze(&t.input()) {
            Err(LdpError::InvalidInput { field: f, message }) => {
                assert_eq!(f, field, "{message}");
            }
            other => panic!("{pinion} / {gear}: expected an error on {field}, got {other:?}"),
        }
    }
    // A misspelt hand is a parse error naming the field.
    let mut t = PairToml::kubo(&[1000.0]);
    t.extra_pinion = "helix_angle_deg = 15.0\nhand = \"rigth\"".into();
    let e = gearsim::ldp::LdpInput::from_toml_str(&t.text()).unwrap_err();
    assert!(e.to_string().contains("hand"), "{e}");
}
