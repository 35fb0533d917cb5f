//! The time-domain periodicity verdict sees the journals of bearings in radial clearance
//! (issue 14, item 3): their Poincaré samples ux(t_k), uy(t_k) must repeat as the mesh's do,
//! to `period_tolerance` times the radial clearance c. Before, the verdict read the mesh
//! force and mesh displacement only, so a motion whose period-2 content is carried by a
//! journal alone was called period-1.
//!
//! The motion that shows it: cases/clearance.toml above its period doubling (8 177.5 rpm in
//! the harmonic balance). The pinion journal whirls across the line of action, ux changing
//! sign every mesh period, while uy and the mesh force repeat every period: the model is
//! symmetric under x -> -x, so the mesh force depends on ux through even terms only and the
//! period-2 orbit (ux(t + T) = -ux(t)) leaves it period-1 to round-off. A start exactly at
//! rest keeps ux = 0 for ever (the symmetric period-1 orbit, unstable but never perturbed), so
//! the end-to-end check starts at rest with the journal moved off the line of action.

use gearsim::case;
use gearsim::model::Model;
use gearsim::sim::analysis::{
    classify, steady_response, JournalSamples, Periodicity, SimOptions, SteadyResponse,
};
use gearsim::sim::model::GearedSystem;
use std::path::Path;

/// The default classification tolerance (SimOptions::period_tolerance) and largest period.
const TOL: f64 = 1e-3;
const MAX_N: usize = 8;

/// Kept periods in the synthetic histories (as SimOptions::periods_keep).
const K: usize = 24;

/// One mesh's Poincaré samples F(t_k) (N) and p(t_k) (m), with its W (N) and k (N/m).
type MeshSamples = (Vec<Vec<f64>>, Vec<Vec<f64>>, [f64; 1], [f64; 1]);

/// A Kubo-like mesh whose Poincaré samples repeat every period: F = W, p = W / k.
fn steady_mesh() -> MeshSamples {
    let (w, k) = (1147.5, 2.6e8);
    (vec![vec![w; K]], vec![vec![w / k; K]], [w], [k])
}

/// Verdict of the steady mesh with one journal of clearance `c` at samples `ux`, `uy`.
fn verdict_with_journal(ux: &[f64], uy: &[f64], c: f64) -> Periodicity {
    let (f, p, w, k) = steady_mesh();
    let journal = JournalSamples {
        displacement_m: [ux, uy],
        radial_clearance_m: c,
    };
    classify(&f, &p, &w, &k, &[journal], TOL, MAX_N)
}

#[test]
fn a_journal_alone_decides_a_period_two_verdict() {
    let c = 1e-5;
    let (f, p, w, k) = steady_mesh();
    // The mesh alone: period-1.
    assert_eq!(
        classify(&f, &p, &w, &k, &[], TOL, MAX_N),
        Periodicity::Period1
    );
    // The journal on the race below the centre (uy = -(c + W / k_b)), ux alternating by a
    // fifth of the clearance, as cases/clearance.toml at 8 400 rpm: period-2.
    let uy = vec![-1.085e-5; K];
    let whirl: Vec<f64> = (0..K)
        .map(|i| if i % 2 == 0 { 1.04e-6 } else { -1.04e-6 })
        .collect();
    assert_eq!(
        verdict_with_journal(&whirl, &uy, c),
        Periodicity::PeriodN(2)
    );
    // The same journal held period-1 (ux = 0, or constant with a noise far below 1e-3 c).
    let still = vec![0.0; K];
    assert_eq!(verdict_with_journal(&still, &uy, c), Periodicity::Period1);
    let noisy: Vec<f64> = (0..K).map(|i| 1e-12 * ((i * 7) % 5) as f64).collect();
    assert_eq!(verdict_with_journal(&noisy, &uy, c), Periodicity::Period1);
    // A journal whose uy is period-3 beside a period-1 mesh: period-3.
    let three: Vec<f64> = (0..K).map(|i| -1.085e-5 + 1e-6 * (i % 3) as f64).collect();
    assert_eq!(
        verdict_with_journal(&still, &three, c),
        Periodicity::PeriodN(3)
    );
    // A journal that drifts (steps of 1e-4 c, range 2.3e-3 c over the window): no repeat.
    let drift: Vec<f64> = (0..K).map(|i| 1e-9 * i as f64).collect();
    assert_eq!(
        verdict_with_journal(&drift, &uy, c),
        Periodicity::NotPeriodic
    );
}

#[test]
fn the_journal_tolerance_is_relative_to_the_clearance() {
    // ux alternating by 1.5e-8 m: 1.5e-3 of a 10 um clearance (a period-2 motion of the
    // journal), 0.75e-3 of a 20 um one (period-1 at the tolerance 1e-3 c). The journal's own
    // reach (1.5e-8 m) is the same in both, so a reach-relative tolerance could not tell
    // them apart.
    let uy = vec![-1.085e-5; K];
    let ux: Vec<f64> = (0..K)
        .map(|i| if i % 2 == 0 { 0.0 } else { 1.5e-8 })
        .collect();
    assert_eq!(
        verdict_with_journal(&ux, &uy, 1e-5),
        Periodicity::PeriodN(2)
    );
    assert_eq!(verdict_with_journal(&ux, &uy, 2e-5), Periodicity::Period1);
}

/// A clearance far smaller than the race's deflection under load (c = 1e-8 m, the journal
/// pressed out to uy = -4.3e-7 m): the journal's small period-to-period changes (here a
/// bounded 1e-10 m jitter, as of a journal held on its race) are judged against its
/// displacement, not against 1e-3 c = 1e-11 m, which would call it not periodic.
#[test]
fn a_journal_pressed_far_beyond_a_tiny_clearance_is_judged_against_its_displacement() {
    let ux = vec![0.0; K];
    let uy: Vec<f64> = (0..K)
        .map(|i| -4.3e-7 + 1e-10 * ((i as f64 * 0.618_033_988_75).fract() - 0.5))
        .collect();
    assert_eq!(verdict_with_journal(&ux, &uy, 1e-8), Periodicity::Period1);
    // The same jitter about a journal inside its clearance (uy small against c) is judged
    // against c: 1e-10 m is 1e-2 of a 1e-8 m clearance, no repeat.
    let inside: Vec<f64> = uy.iter().map(|v| v + 4.3e-7 - 2e-9).collect();
    assert_eq!(
        verdict_with_journal(&ux, &inside, 1e-8),
        Periodicity::NotPeriodic
    );
}

/// The journal's recorded ux (m) at the period starts t_k (every `spp`-th uniform sample).
fn recorded_poincare(history: &[f64], spp: usize) -> Vec<f64> {
    history.iter().step_by(spp).copied().collect()
}

/// Share of the alternating power of the last two periods of `x` (2 spp uniform samples)
/// carried by the odd harmonics of half the fundamental: 0 for a period-1 signal, 1 for one
/// that changes sign every period. A plain DFT, independent of the code under test.
fn odd_share(x: &[f64], spp: usize) -> f64 {
    let x = &x[x.len() - 2 * spp..];
    let n = x.len();
    let (mut odd, mut all) = (0.0, 0.0);
    for m in 1..n / 2 {
        let (mut re, mut im) = (0.0, 0.0);
        for (i, &v) in x.iter().enumerate() {
            let theta = 2.0 * std::f64::consts::PI * (m * i) as f64 / n as f64;
            re += v * theta.cos();
            im -= v * theta.sin();
        }
        let power = re * re + im * im;
        all += power;
        if m % 2 == 1 {
            odd += power;
        }
    }
    if all > 0.0 {
        odd / all
    } else {
        0.0
    }
}

/// The steady state of cases/clearance.toml at `speed_rpm`, from rest with the pinion
/// journal moved by `ux_m` across the line of action; with the options, the journal's
/// radial clearance (m) and the model.
fn from_rest(speed_rpm: f64, ux_m: f64) -> (SteadyResponse, SimOptions, f64, Model) {
    let loaded = case::load(Path::new("cases/clearance.toml")).unwrap();
    let model = Model::from_case(&loaded).unwrap();
    let (_, bearing, law) = model.clearance_bearings().next().expect("one bearing");
    let mut y0 = GearedSystem::static_state(&model).unwrap();
    y0[bearing.dof_x] += ux_m;
    let c = law.clearance_m;
    // The sweep's landing allows 1000 transient periods; the seeded run settles in about 280
    // (the x motion grows from the seed at |mu| ~ 1.03 per period, then its amplitude
    // converges).
    let sim = SimOptions {
        max_transient_periods: 1000,
        ..SimOptions::default()
    };
    let r = steady_response(&model, speed_rpm, &sim, Some(y0)).unwrap();
    (r, sim, c, model)
}

#[test]
fn clearance_case_above_its_period_doubling_is_period_two_in_the_journal_only() {
    // 1e-6 m: a tenth of the clearance, about the period-2 orbit's ux (1.04e-6 m).
    let (r, sim, c, model) = from_rest(8400.0, 1e-6);
    let spp = sim.samples_per_period;
    let s = &r.summary;
    println!(
        "8400 rpm, seeded: {}, settled {}, transient {} periods",
        s.periodicity.name(),
        s.settled,
        s.transient_periods
    );
    assert!(s.settled, "the seeded run settles within 1000 periods");
    // Independent reading 1: the recorded journal samples at the period starts.
    let [ux, uy] = &r.journal_displacement_m[0];
    assert_eq!(ux.len(), spp * sim.periods_keep);
    let px = recorded_poincare(ux, spp);
    let py = recorded_poincare(uy, spp);
    let lag = |v: &[f64], n: usize| {
        v.windows(n + 1)
            .map(|w| (w[n] - w[0]).abs() / c)
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            })
    };
    let (alt_min, _) = lag(&px, 1);
    let (_, rep_x) = lag(&px, 2);
    let (_, rep_y1) = lag(&py, 1);
    println!(
        "journal ux(t_k): |lag-1| >= {alt_min:.3e} c, |lag-2| <= {rep_x:.3e} c; uy(t_k): |lag-1| <= {rep_y1:.3e} c"
    );
    // Measured: lag-1 0.208 c (ux = +-1.04e-6 m), lag-2 ~1e-12 c, uy lag-1 ~1e-13 c. The
    // bounds: a period-2 whirl well above the 1e-3 c tolerance, and a repeat every two
    // periods well below it.
    assert!(alt_min > 0.1, "ux alternates by {alt_min} c");
    assert!(rep_x < 1e-5, "ux repeats every two periods to {rep_x} c");
    assert!(rep_y1 < 1e-5, "uy repeats every period to {rep_y1} c");
    // Independent reading 2: the odd-harmonic share (subharmonic f_mesh / 2 and its odd
    // multiples) of the last two periods. Measured: ux 1 - O(1e-20), mesh force O(1e-20).
    let journal_share = odd_share(ux, spp);
    let force = &r.meshes[0].mesh_force_n;
    let force_share = odd_share(force, spp);
    println!("odd-harmonic share: journal ux {journal_share:.6}, mesh force {force_share:.3e}");
    assert!(journal_share > 0.99, "{journal_share}");
    assert!(force_share < 1e-6, "{force_share}");
    // The mesh-only reading (the old verdict): the mesh's Poincaré samples repeat every
    // period, F to 1e-12 W, far inside the 1e-3 W tolerance, so it said period-1.
    let w = r.static_load_n[0];
    let k = model.meshes[0].stiffness_n_per_m;
    let pf = &s.meshes[0].poincare_force_n;
    let pp = &r.meshes[0].poincare_displacement_m;
    let range = |v: &[f64]| {
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    println!(
        "mesh Poincaré: range F {:.3e} W, p {:.3e} W / k",
        range(pf) / w,
        range(pp) * k / w
    );
    assert!(range(pf) < TOL * w && range(pp) < TOL * w / k);
    let mesh_only = classify(
        std::slice::from_ref(pf),
        std::slice::from_ref(pp),
        &[w],
        &[k],
        &[],
        TOL,
        MAX_N,
    );
    assert_eq!(mesh_only, Periodicity::Period1);
    // The verdict, with the journal: period-2, as both readings say.
    assert_eq!(s.periodicity, Periodicity::PeriodN(2));
}

#[test]
fn clearance_case_started_exactly_at_rest_stays_on_the_symmetric_period_one_orbit() {
    // No seed: ux stays 0 at every sample (the x -> -x symmetry), the motion is period-1 and
    // the verdict must say so (the journal rule adds no spurious period).
    let (r, sim, _, _) = from_rest(8400.0, 0.0);
    let [ux, _] = &r.journal_displacement_m[0];
    assert_eq!(ux.len(), sim.samples_per_period * sim.periods_keep);
    assert!(
        ux.iter().all(|&x| x == 0.0),
        "ux stays on the line of action"
    );
    assert_eq!(r.summary.periodicity, Periodicity::Period1);
}
