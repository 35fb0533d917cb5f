//! Physics tests of the modal truncation with residual flexibility in the time domain
//! (src/sim/truncation.rs, issue 11): against today's full-model integrator on Kubo's rig
//! (in contact and with tooth separation), against the harmonic balance at period-1 points
//! (loss factor off, so both solve the same equations), and against the exact superposition
//! of a linear mesh (b = 0). Tolerances are commented with why they are that size.

use std::path::Path;
use std::sync::Arc;

mod td_common;

use gearsim::case::{self, LoadedCase};
use gearsim::model::Model;
use gearsim::sim::analysis::{
    steady_response, ContactPropagation, Periodicity, SimOptions, SteadyResponse,
};
use gearsim::sim::model::Hysteresis;
use gearsim::sim::truncation::{Truncation, TruncationOptions, DEFAULT_CUTOFF_FACTOR};
use gearsim::sweep::{self, Direction, PointStatus, SweepOptions};

fn kubo(edit: impl FnOnce(&mut gearsim::case::Case)) -> (LoadedCase, Model) {
    let loaded = case::load(Path::new("cases/kubo.toml"))
        .expect("shipped case")
        .edit(edit)
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    (loaded, model)
}

/// The truncation for runs up to `top_rpm` at the default cutoff, participation `kappa`
/// (None: the automatic selection of the stability analysis; Some(0): every reached mode).
fn truncation(model: &Model, top_rpm: f64, kappa: Option<f64>) -> Arc<Truncation> {
    Arc::new(
        Truncation::new(
            model,
            &TruncationOptions::for_speed(model, top_rpm, DEFAULT_CUTOFF_FACTOR, kappa),
        )
        .expect("truncates"),
    )
}

fn with_truncation(opts: &SimOptions, tr: &Arc<Truncation>) -> SimOptions {
    SimOptions {
        truncation: Some(Arc::clone(tr)),
        ..opts.clone()
    }
}

fn steps_per_period(r: &SteadyResponse) -> f64 {
    r.stats.accepted_steps as f64
        / (r.summary.transient_periods + r.summary.meshes[0].poincare_force_n.len()) as f64
}

/// The settings of the Kubo comparisons: the loss factor per mode (the `simulate` default)
/// and 2 048 samples per period: the extremes of two integrations of one orbit are compared
/// to 1e-4, finer than the spread of sampled extremes at 128 samples near a sharp minimum.
fn kubo_options() -> SimOptions {
    SimOptions {
        hysteresis: Hysteresis::EquivalentViscousPerMode,
        samples_per_period: 2048,
        ..SimOptions::default()
    }
}

/// Kubo (84 dof, bearings of 3.5e12 N/m), loss factor as the per-mode viscous equivalent
/// (the `simulate` default), every run started on its HB orbit: the truncation with every
/// reached mode below the cutoff against today's integrator of the full model, at 6 000 and
/// 10 000 rpm (in contact) and 12 000 rpm (tooth separation, dslr_min < 0).
#[test]
fn truncation_matches_the_full_integrator_on_kubo() {
    let (_, model) = kubo(|_| {});
    let opts = kubo_options();
    let accurate = truncation(&model, 12000.0, Some(0.0));
    let fast = truncation(&model, 12000.0, None);
    println!(
        "kept modes: accurate {} (residual share {:.1e}), fast {} (residual share {:.1e})",
        accurate.dimension(),
        accurate.residual_share(&model),
        fast.dimension(),
        fast.residual_share(&model)
    );
    let mut separated = false;
    for speed in [6000.0, 10000.0, 12000.0] {
        let full = steady_response(&model, speed, &opts, None).unwrap();
        let acc = steady_response(&model, speed, &with_truncation(&opts, &accurate), None).unwrap();
        let quick = steady_response(&model, speed, &with_truncation(&opts, &fast), None).unwrap();
        let (f, a, q) = (
            &full.summary.meshes[0],
            &acc.summary.meshes[0],
            &quick.summary.meshes[0],
        );
        println!(
            "{speed} rpm: dslr_max full {:.6} accurate {:.6} ({:.1e}) fast {:.6} ({:.1e}); dslr_min full {:.6} accurate {:.6} ({:.1e}) fast {:.6} ({:.1e}); steps/period full {:.0} accurate {:.0} fast {:.0}",
            f.dslr_max,
            a.dslr_max,
            (a.dslr_max - f.dslr_max).abs(),
            q.dslr_max,
            (q.dslr_max - f.dslr_max).abs(),
            f.dslr_min,
            a.dslr_min,
            (a.dslr_min - f.dslr_min).abs(),
            q.dslr_min,
            (q.dslr_min - f.dslr_min).abs(),
            steps_per_period(&full),
            steps_per_period(&acc),
            steps_per_period(&quick)
        );
        for r in [&full, &acc, &quick] {
            assert_eq!(r.summary.periodicity, Periodicity::Period1, "{speed} rpm");
        }
        // 1e-4: the requirement. Measured 5e-6 to 1e-5: the dropped modes (above
        // twice the highest STE harmonic, a share ~1e-4 of the mesh compliance) answer with
        // (w / w_i)^2 of their static part, and the settle test leaves ~1e-5.
        assert!((a.dslr_max - f.dslr_max).abs() < 1e-4, "{speed} rpm max");
        assert!((a.dslr_min - f.dslr_min).abs() < 1e-4, "{speed} rpm min");
        // The automatic selection keeps only the strongly participating modes (6 of 81):
        // measured 1.6e-4 to 4e-4 (docs/simulate.md): the low-participation modes below the
        // cutoff are then quasi-static, wrong by their share near their own resonance.
        // 1e-3 bounds what the faster setting is documented to give.
        assert!(
            (q.dslr_max - f.dslr_max).abs() < 1e-3,
            "{speed} rpm max (fast)"
        );
        assert!(
            (q.dslr_min - f.dslr_min).abs() < 1e-3,
            "{speed} rpm min (fast)"
        );
        // Solver work, not time: the stiff bearing modes no longer set the step.
        assert!(
            steps_per_period(&quick) < 0.3 * steps_per_period(&full),
            "{speed} rpm: fast truncation takes {} steps per period, full {}",
            steps_per_period(&quick),
            steps_per_period(&full)
        );
        separated |= f.dslr_min < 0.0;
    }
    assert!(separated, "no speed with tooth separation");
}

/// Harmonic balance against the truncated integration at period-1 points of the two-stage
/// reducer (both stages separate at 6 000 rpm) with the loss factor off, the same check as
/// tests/two_stage.rs runs for the full model; and the truncated against the full integration
/// started from the same perturbed HB state.
#[test]
fn truncation_matches_the_harmonic_balance_at_period_one_points() {
    truncation_against_the_harmonic_balance(ContactPropagation::Integrated);
}

/// The same with the closed-form contact propagation: both stages separate at 6 000 rpm, so
/// the hand-over to the integrator inside the backlash and back is exercised at two meshes.
#[test]
fn exact_contact_propagation_matches_the_harmonic_balance_at_period_one_points() {
    truncation_against_the_harmonic_balance(ContactPropagation::Exact);
}

fn truncation_against_the_harmonic_balance(propagation: ContactPropagation) {
    let loaded = case::load(Path::new("cases/two_stage.toml"))
        .expect("shipped case")
        .edit(|c| c.materials[0].loss_factor = 0.0)
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    let mut hb = SweepOptions::from_analysis(&loaded.case().analysis);
    hb.speeds_rpm = vec![3000.0, 6000.0];
    hb.directions = vec![Direction::Up];
    hb.time_history_speeds_rpm.clear();
    let r = sweep::run(&model, &hb).unwrap();
    let tr = truncation(&model, 6000.0, Some(0.0));
    println!(
        "two-stage: {} of {} elastic modes kept, residual share {:.1e}, {} dof",
        tr.dimension(),
        tr.dimension() + tr.dropped,
        tr.residual_share(&model),
        model.dof_count()
    );
    // 4 096 samples per period: the extremes of F are read from step ends, located contact
    // changes and samples, and at 256 samples two integrations of the same orbit differ by
    // 1e-4 in dslr_min only because their step ends fall elsewhere near a sharp extreme.
    let opts = SimOptions {
        samples_per_period: 4096,
        contact_propagation: propagation,
        ..with_truncation(&td_common::hb_check_options(), &tr)
    };
    let mut separated = false;
    for p in &r.branches[0].points {
        assert_eq!(p.status(), PointStatus::Converged, "{} rpm", p.speed_rpm);
        let v = p.values().unwrap();
        let y0 = td_common::perturbed_hb_state(&model, p.speed_rpm, &p.coefficients, 1);
        let t = steady_response(&model, p.speed_rpm, &opts, Some(y0.clone())).unwrap();
        let full = steady_response(
            &model,
            p.speed_rpm,
            &SimOptions {
                truncation: None,
                ..opts.clone()
            },
            Some(y0),
        )
        .unwrap();
        println!(
            "{propagation:?} {} rpm: {:.1} steps per period (full {:.0})",
            p.speed_rpm,
            steps_per_period(&t),
            steps_per_period(&full)
        );
        assert_eq!(t.summary.periodicity, Periodicity::Period1);
        for (j, m) in v.meshes.iter().enumerate() {
            let (tm, fm) = (&t.summary.meshes[j], &full.summary.meshes[j]);
            println!(
                "{} rpm mesh {j}: dslr_max HB {:.6} truncated {:.6} full {:.6}; dslr_min HB {:.6} truncated {:.6} full {:.6}",
                p.speed_rpm, m.dslr_max, tm.dslr_max, fm.dslr_max, m.dslr_min, tm.dslr_min, fm.dslr_min
            );
            // Truncated against full on the same equations: the truncation's own error.
            // 1e-4 as the issue asks (measured below 1e-5).
            assert!(
                (tm.dslr_max - fm.dslr_max).abs() < 1e-4,
                "{} rpm",
                p.speed_rpm
            );
            assert!(
                (tm.dslr_min - fm.dslr_min).abs() < 1e-4,
                "{} rpm",
                p.speed_rpm
            );
            // Against the HB: the HB's harmonic truncation at separation dominates (full
            // model 9e-6 to 1.4e-4, tests/two_stage.rs); 2e-3 of max DSLR is the bound that
            // check uses, 3e-4 what the truncation must not add beyond the full model's gap.
            let gap_full = (fm.dslr_max - m.dslr_max).abs();
            let gap_trunc = (tm.dslr_max - m.dslr_max).abs();
            assert!(gap_trunc < 2e-3 * m.dslr_max, "{} rpm", p.speed_rpm);
            assert!(gap_trunc < gap_full + 1e-4, "{} rpm", p.speed_rpm);
            separated |= tm.elastic_dslr_min == 0.0;
        }
    }
    assert!(
        separated,
        "no separation: the dead zone would not be exercised"
    );
}

/// b = 0 on Kubo with the loss factor off: the truncated steady state equals the harmonic
/// balance with b = 0, the exact superposition of the harmonic responses of the FULL model,
/// so the residual flexibility is what makes them agree (the dropped modes are 75 of 81 with
/// the automatic selection). Started on the full model's HB orbit (projected): with the loss
/// factor off the low drive-train modes of a start from rest ring for thousands of periods.
#[test]
fn linear_truncated_steady_state_equals_the_superposition() {
    let (loaded, model) = kubo(|c| {
        c.materials.iter_mut().for_each(|m| m.loss_factor = 0.0);
        c.meshes[0].backlash_m = 0.0;
    });
    let speed = 10000.0;
    let mut hb = SweepOptions::from_analysis(&loaded.case().analysis);
    hb.speeds_rpm = vec![speed];
    hb.directions = vec![Direction::Independent];
    hb.time_history_speeds_rpm = vec![speed];
    let r = sweep::run(&model, &hb).unwrap();
    let f_hb = &r.time_histories[0].mesh_force_n[0];
    let w = model.meshes[0].static_load_n;
    for (kappa, propagation) in [
        (Some(0.0), ContactPropagation::Integrated),
        (None, ContactPropagation::Integrated),
        (Some(0.0), ContactPropagation::Exact),
    ] {
        let tr = truncation(&model, speed, kappa);
        let opts = SimOptions {
            relative_tolerance: 1e-9,
            periods_keep: 4,
            truncation: Some(tr.clone()),
            contact_propagation: propagation,
            ..SimOptions::default()
        };
        let t = steady_response(&model, speed, &opts, None).unwrap();
        let spp = opts.samples_per_period;
        let stride = f_hb.len() / spp;
        let f_td = &t.meshes[0].mesh_force_n;
        let last = &f_td[f_td.len() - spp..];
        let worst = last
            .iter()
            .enumerate()
            .map(|(i, f)| (f - f_hb[i * stride]).abs() / w)
            .fold(0.0f64, f64::max);
        println!(
            "linear Kubo {speed} rpm, {propagation:?}, {} kept modes: max |F_TD - F_HB| = {worst:.2e} W, transient {} periods, {} steps",
            tr.dimension(),
            t.summary.transient_periods,
            t.stats.accepted_steps
        );
        assert!(t.summary.settled);
        // Every reached mode kept: 1e-4 W as tests/simulate.rs for the full model (settle
        // tolerance 1e-5 W, integration ~1e-7 W; what the truncation adds is the dynamic
        // part of the dropped modes, (w / w_i)^2 of a 1e-4 share). The automatic selection:
        // 5e-4 W, the quasi-static error of its low-participation modes.
        let bound = if kappa == Some(0.0) { 1e-4 } else { 5e-4 };
        assert!(worst < bound, "{kappa:?}: {worst:e} W");
        let mean = t.summary.meshes[0].mean_force_n;
        assert!((mean - w).abs() < 1e-4 * w, "mean force {mean} vs W {w}");
    }
}

fn exact(opts: &SimOptions) -> SimOptions {
    SimOptions {
        contact_propagation: ContactPropagation::Exact,
        ..opts.clone()
    }
}

/// The closed-form contact propagation (src/sim/exact.rs) of the truncation with every reached
/// mode, on Kubo with the loss factor per mode, started on the HB orbit: against today's
/// integrator of the FULL model (the 1e-4 on DSLR) and against the integrated
/// truncation (the same equations: what the closed form itself adds), at 6 000 and 10 000 rpm
/// (in contact throughout: no integrator step at all) and 12 000 rpm (dslr_min < 0 through
/// the mesh damper while p stays above b: still one closed-form interval per period).
#[test]
fn exact_contact_propagation_matches_the_full_integrator_on_kubo() {
    let (_, model) = kubo(|_| {});
    let opts = kubo_options();
    let accurate = truncation(&model, 12000.0, Some(0.0));
    let mut separated = false;
    for speed in [6000.0, 10000.0, 12000.0] {
        let full = steady_response(&model, speed, &opts, None).unwrap();
        let t_opts = with_truncation(&opts, &accurate);
        let integrated = steady_response(&model, speed, &t_opts, None).unwrap();
        let closed = steady_response(&model, speed, &exact(&t_opts), None).unwrap();
        let (f, a, e) = (
            &full.summary.meshes[0],
            &integrated.summary.meshes[0],
            &closed.summary.meshes[0],
        );
        println!(
            "{speed} rpm: dslr_max full {:.7} integrated {:.7} exact {:.7} (vs full {:.1e}, vs integrated {:.1e}); dslr_min full {:.7} integrated {:.7} exact {:.7} (vs full {:.1e}, vs integrated {:.1e}); steps/period full {:.0} exact {:.1}, transient {} / {} / {}",
            f.dslr_max,
            a.dslr_max,
            e.dslr_max,
            (e.dslr_max - f.dslr_max).abs(),
            (e.dslr_max - a.dslr_max).abs(),
            f.dslr_min,
            a.dslr_min,
            e.dslr_min,
            (e.dslr_min - f.dslr_min).abs(),
            (e.dslr_min - a.dslr_min).abs(),
            steps_per_period(&full),
            steps_per_period(&closed),
            full.summary.transient_periods,
            integrated.summary.transient_periods,
            closed.summary.transient_periods,
        );
        assert_eq!(closed.summary.periodicity, Periodicity::Period1);
        // The bound against the full model.
        assert!((e.dslr_max - f.dslr_max).abs() < 1e-4, "{speed} rpm max");
        assert!((e.dslr_min - f.dslr_min).abs() < 1e-4, "{speed} rpm min");
        separated |= f.dslr_min < 0.0;
    }
    assert!(separated, "no speed with tooth separation");
}

/// Munro's rig at a quarter of its design load (W = 945 N), 5 000 rpm: tooth separation every
/// period (the elastic force drops to zero; the negative total force is the damper's), the
/// closed-form contact propagation against today's integrator of the
/// full model (108 dof), both started on the HB orbit, loss factor per mode.
#[test]
fn exact_contact_propagation_with_tooth_separation_matches_the_full_integrator_on_munro() {
    let loaded = case::load(Path::new("cases/munro.toml"))
        .expect("shipped case")
        .edit(|c| c.meshes[0].static_load_n = 945.0)
        .expect("valid case");
    let model = Model::from_case(&loaded).expect("model");
    let speed = 5000.0;
    let opts = SimOptions {
        hysteresis: Hysteresis::EquivalentViscousPerMode,
        samples_per_period: 2048,
        max_transient_periods: 200,
        ..SimOptions::default()
    };
    let tr = truncation(&model, speed, Some(0.0));
    let full = steady_response(&model, speed, &opts, None).unwrap();
    let closed =
        steady_response(&model, speed, &exact(&with_truncation(&opts, &tr)), None).unwrap();
    let (f, e) = (&full.summary.meshes[0], &closed.summary.meshes[0]);
    println!(
        "Munro W/4 {speed} rpm, {} kept modes: dslr_max full {:.7} exact {:.7} ({:.1e}); dslr_min full {:.7} exact {:.7} ({:.1e}); elastic min {:.4} / {:.4}; {} / {} periods, steps/period full {:.0} exact {:.1}",
        tr.dimension(),
        f.dslr_max,
        e.dslr_max,
        (e.dslr_max - f.dslr_max).abs(),
        f.dslr_min,
        e.dslr_min,
        (e.dslr_min - f.dslr_min).abs(),
        f.elastic_dslr_min,
        e.elastic_dslr_min,
        full.summary.transient_periods,
        closed.summary.transient_periods,
        steps_per_period(&full),
        steps_per_period(&closed)
    );
    // Tooth separation: the elastic force vanishes somewhere in the window.
    assert!(f.elastic_dslr_min == 0.0 && e.elastic_dslr_min == 0.0);
    assert_eq!(closed.summary.periodicity, full.summary.periodicity);
    assert!((e.dslr_max - f.dslr_max).abs() < 1e-4);
    assert!((e.dslr_min - f.dslr_min).abs() < 1e-4);
}
