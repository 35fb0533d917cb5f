//! Benchmarks of the time-domain analyses (criterion), on the shipped Kubo case (84 dof, full
//! model, loss factor made viscous at the mesh frequency): one steady-state point (full model,
//! and the modal truncation with residual flexibility: accurate and fast selections integrated,
//! and every reached mode with the closed-form contact propagation) and a short stepped sweep
//! (full, fast truncation, exact contact propagation), with the harmonic-balance sweep of the
//! same speeds for the ratio. The
//! transient length is fixed (min = max) so every iteration integrates the same number of
//! periods; the cost per mesh period is the time divided by the count in the benchmark name.
//! No timing assertions anywhere.

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

use gearsim::case;
use gearsim::model::Model;
use gearsim::sim::analysis::{
    steady_response, stepped_sweep, ContactPropagation, SimOptions, Start,
};
use gearsim::sim::truncation::{Truncation, TruncationOptions, DEFAULT_CUTOFF_FACTOR};
use gearsim::sweep::{self, Direction, SweepOptions};

fn benches(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let loaded = case::load(Path::new("cases/kubo.toml")).expect("shipped case loads");
    let model = Model::from_case(&loaded).expect("model builds");
    let opts = SimOptions {
        min_transient_periods: 10,
        max_transient_periods: 10,
        periods_keep: 8,
        start: Start::Rest,
        ..SimOptions::default()
    };
    let mut g = c.benchmark_group("kubo_simulate");
    g.sample_size(10);
    g.bench_function("steady_state_10000rpm_18_periods", |b| {
        b.iter(|| steady_response(&model, 10000.0, &opts, None).expect("integrates"))
    });
    // The modal truncation with residual flexibility (src/sim/truncation.rs), cutoff for the
    // sweep's top speed: every reached mode below the cutoff (accurate to ~1e-5 in DSLR) and
    // the automatic selection of the stability analysis (~2e-4, fastest).
    let truncation = |kappa: Option<f64>| {
        std::sync::Arc::new(
            Truncation::new(
                &model,
                &TruncationOptions::for_speed(&model, 13000.0, DEFAULT_CUTOFF_FACTOR, kappa),
            )
            .expect("truncates"),
        )
    };
    // "exact": every reached mode (as "accurate") with the closed-form contact propagation
    // (src/sim/exact.rs), the integrator only inside the backlash.
    for (name, kappa, propagation) in [
        ("accurate", Some(0.0), ContactPropagation::Integrated),
        ("fast", None, ContactPropagation::Integrated),
        ("exact", Some(0.0), ContactPropagation::Exact),
    ] {
        let t_opts = SimOptions {
            truncation: Some(truncation(kappa)),
            contact_propagation: propagation,
            ..opts.clone()
        };
        g.bench_function(
            format!("steady_state_10000rpm_18_periods_truncated_{name}"),
            |b| b.iter(|| steady_response(&model, 10000.0, &t_opts, None).expect("integrates")),
        );
    }
    let speeds: Vec<f64> = (0..5).map(|i| 9000.0 + 1000.0 * i as f64).collect();
    let sweep_opts = SimOptions {
        min_transient_periods: 5,
        max_transient_periods: 5,
        periods_keep: 4,
        ..opts.clone()
    };
    g.bench_function("stepped_sweep_up_5_speeds_45_periods", |b| {
        b.iter(|| {
            stepped_sweep(&model, "kubo", &speeds, &[Direction::Up], &sweep_opts)
                .expect("integrates")
        })
    });
    let sweep_fast = SimOptions {
        truncation: Some(truncation(None)),
        ..sweep_opts.clone()
    };
    g.bench_function("stepped_sweep_up_5_speeds_45_periods_truncated_fast", |b| {
        b.iter(|| {
            stepped_sweep(&model, "kubo", &speeds, &[Direction::Up], &sweep_fast)
                .expect("integrates")
        })
    });
    let sweep_exact = SimOptions {
        truncation: Some(truncation(Some(0.0))),
        contact_propagation: ContactPropagation::Exact,
        ..sweep_opts.clone()
    };
    g.bench_function(
        "stepped_sweep_up_5_speeds_45_periods_truncated_exact",
        |b| {
            b.iter(|| {
                stepped_sweep(&model, "kubo", &speeds, &[Direction::Up], &sweep_exact)
                    .expect("integrates")
            })
        },
    );
    // A long window (the use the closed form is for): 10 + 170 periods, exact only; with the
    // 18-period run it gives the cost of one more period without the per-speed set-up.
    let long_exact = SimOptions {
        truncation: Some(truncation(Some(0.0))),
        contact_propagation: ContactPropagation::Exact,
        periods_keep: 170,
        ..opts.clone()
    };
    g.bench_function("steady_state_10000rpm_180_periods_truncated_exact", |b| {
        b.iter(|| steady_response(&model, 10000.0, &long_exact, None).expect("integrates"))
    });
    let mut hb = SweepOptions::from_analysis(&loaded.case().analysis);
    hb.speeds_rpm = speeds.clone();
    hb.directions = vec![Direction::Up];
    hb.time_history_speeds_rpm.clear();
    g.bench_function("harmonic_balance_sweep_up_same_5_speeds", |b| {
        b.iter(|| sweep::run(&model, &hb).expect("sweep runs"))
    });
    g.finish();
}

criterion_group!(simulate, benches);
criterion_main!(simulate);
