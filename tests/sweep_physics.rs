//! The physics the thesis reports, from the shipped cases (issue 3, "How it is checked"):
//! - Kubo's rig (cases/kubo.toml as shipped): main resonance (speed of max DSLR) near
//!   12 000 rpm, sub-resonances near a half and a third of it (thesis Figs. 5.6, 5.8), and a
//!   max DSLR near the thesis's empirical value for module 4 (eq. 5.1);
//! - Munro's rig (cases/munro.toml) at half the design load: a jump with hysteresis between
//!   the up and down sweeps near the main resonance (Fig. 5.4), and the same response away
//!   from it;
//! - the mean mesh force equals the static load W at every converged point;
//! - the describing-function method (the thesis's) and Newton find the same solutions where
//!   both converge, and Newton converges wherever the describing function does.

use gearsim::case;
use gearsim::model::Model;
use gearsim::sweep::{self, Branch, Direction, SweepOptions, SweepResult};
use std::path::Path;
use std::sync::OnceLock;

fn case_text(name: &str) -> String {
    let path = format!("{}/cases/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Replace `from` by `to` in a case text, insisting that the line exists (so that an edit of
/// the shipped case cannot silently turn this test into a test of something else).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(
        text.contains(from),
        "the case no longer contains \"{from}\""
    );
    text.replace(from, to)
}

fn run(text: &str, name: &str) -> (Model, SweepResult) {
    let loaded = case::parse(text, Path::new(name)).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let mut opts = SweepOptions::from_analysis(&loaded.case().analysis);
    opts.time_history_speeds_rpm.clear();
    let result = sweep::run(&model, &opts).unwrap();
    check_mean_force(&model, &result, name);
    (model, result)
}

/// The mean mesh force equals W at every converged point. 1e-6 relative: the Newton sweeps
/// stop at a relative HB residual of 1e-9 (the describing-function ones at an rms update of
/// 1e-6, see `describing`), and the mean of F over the AFT samples is the harmonic-0 equation
/// itself, so anything above 1e-6 is a wrong static problem (e.g. a rigid-body mode taking
/// load), not convergence noise.
fn check_mean_force(model: &Model, result: &SweepResult, name: &str) {
    let mut worst: f64 = 0.0;
    for b in &result.branches {
        for p in b.points.iter().filter(|p| p.is_periodic()) {
            for (j, mp) in p.values().unwrap().meshes.iter().enumerate() {
                let w = model.meshes[j].static_load_n;
                let rel = (mp.mean_force_n - w).abs() / w.abs();
                assert!(
                    rel < 1e-6,
                    "{name}: mean mesh force {} N vs W = {w} N at {} rpm ({:?})",
                    mp.mean_force_n,
                    p.speed_rpm,
                    b.direction
                );
                worst = worst.max(rel);
            }
        }
    }
    println!("{name}: mean mesh force = W to {worst:.2e} (relative) at every converged point");
}

fn branch(r: &SweepResult, d: Direction) -> &Branch {
    r.branches
        .iter()
        .find(|b| b.direction == d)
        .unwrap_or_else(|| panic!("no {d:?} branch"))
}

/// (speed, dslr_max) of the converged points of a branch.
fn dslr_curve(b: &Branch) -> Vec<(f64, f64)> {
    b.points
        .iter()
        .filter_map(|p| p.values().map(|v| (p.speed_rpm, v.meshes[0].dslr_max)))
        .collect()
}

/// Local maxima of a curve inside [lo, hi] (rpm), each with its prominence inside the
/// window: height above the higher of the two lowest points between it and either window end.
fn peaks_in(curve: &[(f64, f64)], lo: f64, hi: f64) -> Vec<(f64, f64, f64)> {
    let w: Vec<(f64, f64)> = curve
        .iter()
        .copied()
        .filter(|&(s, _)| s >= lo && s <= hi)
        .collect();
    let mut out = Vec::new();
    for i in 1..w.len().saturating_sub(1) {
        if w[i].1 > w[i - 1].1 && w[i].1 >= w[i + 1].1 {
            let left = w[..=i].iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let right = w[i..].iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            out.push((w[i].0, w[i].1, w[i].1 - left.max(right)));
        }
    }
    out
}

fn kubo() -> &'static (Model, SweepResult) {
    static KUBO: OnceLock<(Model, SweepResult)> = OnceLock::new();
    KUBO.get_or_init(|| run(&case_text("kubo.toml"), "kubo.toml"))
}

/// Munro's rig at half the design load (Table 5.1: 3780 N design load).
fn munro_half_load_text() -> String {
    edit(
        &case_text("munro.toml"),
        "static_load_n = 3780.0",
        "static_load_n = 1890.0",
    )
}

fn munro_half_load() -> &'static (Model, SweepResult) {
    static MUNRO: OnceLock<(Model, SweepResult)> = OnceLock::new();
    MUNRO.get_or_init(|| run(&munro_half_load_text(), "munro.toml at 1890 N"))
}

#[test]
fn kubo_main_resonance_sub_resonances_and_dslr_level() {
    let (_, r) = kubo();
    for b in &r.branches {
        let failed = b.points.iter().filter(|p| !p.is_periodic()).count();
        assert_eq!(
            failed, 0,
            "kubo: {failed} points did not converge ({:?})",
            b.direction
        );
    }
    let curve = dslr_curve(branch(r, Direction::Up));
    let (main_rpm, max_dslr) =
        curve.iter().copied().fold(
            (f64::NAN, f64::NEG_INFINITY),
            |a, p| if p.1 > a.1 { p } else { a },
        );
    // Thesis eq. 5.1 (empirical fit of DSLR against module): log10 DSLR = -0.3718 log10 m
    // + 0.5758, at m = 4 mm.
    let empirical = 10f64.powf(-0.3718 * 4f64.log10() + 0.5758);
    println!(
        "kubo: main resonance at {main_rpm} rpm, max DSLR {max_dslr:.4} (thesis eq. 5.1 at module 4: {empirical:.4})"
    );
    // The thesis puts the main resonance near 12 000 rpm (Figs. 5.6, 5.8); the window allows
    // the softening of the backlash (which moves the peak down) and our choice of the shaft
    // geometry the thesis does not give (docs in cases/kubo.toml).
    assert!(
        (11_000.0..=12_500.0).contains(&main_rpm),
        "main resonance at {main_rpm} rpm, expected 11 000-12 500"
    );
    // Eq. 5.1 is a fit through scattered measurements; +-20 % around its 2.25.
    assert!(
        (1.8..=2.7).contains(&max_dslr),
        "max DSLR {max_dslr}, expected 1.8-2.7 (eq. 5.1: {empirical:.3})"
    );
    // Sub-resonances: the mesh harmonics 2 and 3 of the STE excite the gear-pair mode at a half
    // and a third of the main resonance speed. A peak is a local maximum inside the window with
    // its prominence there (height above the higher of the lowest points between it and the two
    // window ends). Prominence >= 0.04 (4 % of W): between 1400 and 4500 rpm the curve carries
    // wiggles from the shaft and bearing modes of up to ~0.03 (and one narrow spike of a
    // lightly damped torsional shaft mode at 1300 rpm), so 0.04 is a resonance, not a wiggle;
    // the half sub-resonance is weak in this rig because the second STE harmonic is
    // (|sin(2 pi 0.56)| = 0.37 at contact ratio 1.56, against 0.98 for the first).
    for (what, lo, hi) in [("half", 0.4, 0.6), ("third", 0.28, 0.40)] {
        let peaks = peaks_in(&curve, lo * main_rpm, hi * main_rpm);
        println!(
            "kubo: local maxima of DSLR in {lo}-{hi} of the main resonance ({what}), (speed rpm, DSLR, prominence): {peaks:.4?}"
        );
        assert!(
            peaks.iter().any(|p| p.2 >= 0.04),
            "no sub-resonance near a {what} of the main resonance ({:.0}-{:.0} rpm)",
            lo * main_rpm,
            hi * main_rpm,
        );
    }
}

#[test]
fn munro_half_load_has_a_jump_with_hysteresis() {
    let (_, r) = munro_half_load();
    let (up, down) = (branch(r, Direction::Up), branch(r, Direction::Down));
    let up_curve = dslr_curve(up);
    let (peak_rpm, peak) =
        up_curve.iter().copied().fold(
            (f64::NAN, f64::NEG_INFINITY),
            |a, p| if p.1 > a.1 { p } else { a },
        );
    println!("munro 1890 N: up-sweep max DSLR {peak:.4} at {peak_rpm} rpm");
    let mut jump = Vec::new();
    let mut differ = Vec::new();
    let mut agree = 0;
    for (u, d) in up.points.iter().zip(&down.points) {
        assert_eq!(u.speed_rpm, d.speed_rpm);
        let (Some(vu), Some(vd)) = (u.values(), d.values()) else {
            println!("  {} rpm: not converged on one branch", u.speed_rpm);
            continue;
        };
        let (a, b) = (vu.meshes[0].dslr_max, vd.meshes[0].dslr_max);
        let rel = (a - b).abs() / a.min(b);
        // 1e-6: two Newton solutions of the same branch, each to a relative residual of 1e-9,
        // agree far better than this; a different branch differs by percent.
        if rel > 1e-6 {
            differ.push((u.speed_rpm, a, b));
        } else {
            agree += 1;
        }
        if rel > 0.05 {
            jump.push(u.speed_rpm);
        }
    }
    println!(
        "munro 1890 N: up and down differ by > 5 % at {} speeds, {:?}..{:?} rpm; agree to 1e-6 at {agree} speeds",
        jump.len(),
        jump.first(),
        jump.last()
    );
    for &(s, a, b) in &differ {
        println!("  {s:6.0} rpm: up {a:.5}, down {b:.5}");
    }
    // The jump: several speeds (25 rpm apart) where the branches differ by more than 5 %,
    // on the low-speed side of the peak (the dead zone softens the mesh) and near it.
    assert!(
        jump.len() >= 5,
        "no jump with hysteresis: {} points differ by > 5 %",
        jump.len()
    );
    let near = |s: f64| (0.75 * peak_rpm..=1.05 * peak_rpm).contains(&s);
    // The only other place allowed to differ is the superharmonic resonance at half the main
    // one (mesh harmonic 2 excites the same mode, and with zeta = 0.0175 it has a small jump of
    // its own).
    let half = |s: f64| (0.45 * peak_rpm..=0.55 * peak_rpm).contains(&s);
    for &(s, a, b) in &differ {
        assert!(
            near(s) || half(s),
            "up ({a}) and down ({b}) differ at {s} rpm, away from the resonance at {peak_rpm} rpm"
        );
    }
    let main_jump = jump.iter().filter(|&&s| near(s)).count();
    assert!(
        main_jump >= 5,
        "only {main_jump} speeds near the resonance differ by > 5 %: no jump there"
    );
    let half_jump: Vec<f64> = differ.iter().filter(|d| half(d.0)).map(|d| d.0).collect();
    println!("munro 1890 N: branches also differ at the half-speed superharmonic resonance: {half_jump:?} rpm");
    assert!(
        agree >= 150,
        "only {agree} speeds agree away from the resonance"
    );
}

/// The describing-function (thesis) version of a case text: rms tolerance 1e-6 on the
/// unrelaxed update (the thesis recommends 0.01, too loose for a 1 % comparison; 1e-6 leaves
/// dslr_max within ~1e-5) and 5000 fixed-point sweeps (the solver's default limit; the case's
/// 60 is a Newton limit).
fn describing(text: &str) -> String {
    let t = edit(
        text,
        "method = \"newton\"",
        "method = \"describing_function\"",
    );
    let t = edit(&t, "tolerance = 1e-9", "tolerance = 1e-6");
    edit(&t, "max_iterations = 60", "max_iterations = 5000")
}

/// Newton and the describing function on the same case: the same solutions where both
/// converge, and Newton converged wherever the describing function did.
fn compare_methods(name: &str, newton: &SweepResult, text: &str) {
    let (_, df) = run(&describing(text), &format!("{name} (describing function)"));
    let dslr = |b: &Branch, i: usize| b.points[i].values().map(|v| v.meshes[0].dslr_max);
    let mut df_fails = Vec::new();
    let mut df_left_branch = Vec::new();
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for d in [Direction::Up, Direction::Down] {
        let (bn, bd) = (branch(newton, d), branch(&df, d));
        let other = branch(
            newton,
            if d == Direction::Up {
                Direction::Down
            } else {
                Direction::Up
            },
        );
        for i in 0..bn.points.len() {
            let s = bn.points[i].speed_rpm;
            assert_eq!(s, bd.points[i].speed_rpm);
            match (dslr(bn, i), dslr(bd, i)) {
                (None, Some(_)) => panic!(
                    "{name}: the describing function converged at {s} rpm ({d:?}), Newton did not"
                ),
                (Some(_), None) => df_fails.push((s, d)),
                (None, None) => {}
                (Some(a), Some(b)) => {
                    compared += 1;
                    let rel = (a - b).abs() / a;
                    // 1 %: the criterion; both solve the same HB equations, to 1e-9
                    // (Newton) and ~1e-5 (describing function), so the same solution agrees
                    // far better and a different branch differs by far more.
                    if rel <= 0.01 {
                        worst = worst.max(rel);
                        continue;
                    }
                    // Not the solution Newton followed on this sweep: it must then be the one
                    // Newton found on the other branch at this speed (the describing function
                    // fell off the branch being followed, and jumped earlier).
                    let on_other = dslr(other, i).is_some_and(|c| (c - b).abs() / c <= 0.01);
                    assert!(
                        on_other,
                        "{name}: at {s} rpm ({d:?}) the describing function gives dslr_max {b}, Newton {a}: no Newton solution there"
                    );
                    df_left_branch.push((s, d));
                }
            }
        }
    }
    println!(
        "{name}: Newton and the describing function agree at {compared} points (worst dslr_max difference {worst:.2e} relative, where on the same branch)"
    );
    println!("{name}: describing function failed, Newton converged: {df_fails:?}");
    println!(
        "{name}: describing function converged on the other branch than Newton's sweep followed (it could not follow it): {df_left_branch:?}"
    );
    assert!(compared > 0);
}

#[test]
fn describing_function_agrees_with_newton_and_never_converges_alone() {
    compare_methods("kubo.toml", &kubo().1, &case_text("kubo.toml"));
    compare_methods(
        "munro.toml at 1890 N",
        &munro_half_load().1,
        &munro_half_load_text(),
    );
}
