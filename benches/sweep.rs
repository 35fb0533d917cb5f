//! Benchmarks of the harmonic-balance sweep (criterion). Figures are reported as ratios against
//! the baseline in the same run (Kubo, 301 speeds, both directions, 10 harmonics); no timing
//! assertions anywhere.

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

use gearsim::case;
use gearsim::model::Model;
use gearsim::output::sweep::{SweepLayout, SweepWriter};
use gearsim::sweep::{branch_directions, run, run_streamed, SweepOptions};

/// The binary's allocator (src/bin/gearsim.rs), so that the figures are those of the command.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn kubo(edit: impl FnOnce(&mut gearsim::case::Case)) -> Model {
    let loaded = case::load(Path::new("cases/kubo.toml"))
        .expect("shipped case loads")
        .edit(edit)
        .expect("edited case is valid");
    Model::from_case(&loaded).expect("model builds")
}

/// A rayon pool of `threads` threads for one bench group's runs.
fn pool_of(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool builds")
}

fn options() -> SweepOptions {
    let mut opts = SweepOptions::from_analysis(
        &case::load(Path::new("cases/kubo.toml"))
            .unwrap()
            .case()
            .analysis,
    );
    opts.time_history_speeds_rpm.clear();
    opts
}

fn benches(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let opts = options();
    let mut g = c.benchmark_group("kubo_sweep_301_points_both_directions");
    g.sample_size(10);
    for h in [5usize, 10, 20] {
        let model = kubo(|c| c.analysis.harmonics = h);
        g.bench_function(format!("harmonics_{h}"), |b| {
            b.iter(|| run(&model, &opts).expect("sweep runs"))
        });
    }
    // Model size: every shaft segment split in four (4x the nodes).
    let model = kubo(|c| {
        for s in &mut c.shafts {
            let mut segs = Vec::new();
            for seg in &s.segments {
                for _ in 0..4 {
                    let mut q = seg.clone();
                    q.length_m /= 4.0;
                    segs.push(q);
                }
            }
            s.segments = segs;
        }
        for b in &mut c.bearings {
            b.node *= 4;
        }
        for g in &mut c.gears {
            g.node *= 4;
        }
        for i in &mut c.inertias {
            i.node *= 4;
        }
        for l in [&mut c.drive.input, &mut c.drive.output]
            .into_iter()
            .flatten()
        {
            l.node *= 4;
        }
    });
    g.bench_function("harmonics_10_model_4x_nodes", |b| {
        b.iter(|| run(&model, &opts).expect("sweep runs"))
    });
    g.finish();

    // Issue 9: the traced sweep (arclength continuation of the whole curve, Floquet stability
    // of every traced and grid point, located peaks, up and down walks) against the stepped
    // sweep of earlier versions (no stability: today's baseline) and the stepped sweep with
    // the stability of every point. All with the case's settings: 301 grid speeds, 10 harmonics.
    let model = kubo(|_| {});
    let mut g = c.benchmark_group("kubo_continuation_vs_stepped");
    g.sample_size(10);
    let mut stepped = options();
    stepped.continuation.enabled = false;
    stepped.continuation.stability = gearsim::case::StabilityMethod::None;
    g.bench_function("stepped_no_stability_baseline", |b| {
        b.iter(|| run(&model, &stepped).expect("sweep runs"))
    });
    let mut stepped_stable = options();
    stepped_stable.continuation.enabled = false;
    g.bench_function("stepped_with_stability", |b| {
        b.iter(|| run(&model, &stepped_stable).expect("sweep runs"))
    });
    g.bench_function("traced_with_stability", |b| {
        b.iter(|| run(&model, &opts).expect("sweep runs"))
    });
    g.finish();

    // Issue 11: the default (traced) and the stepped sweep of Kubo (301 speeds, both
    // directions, the case's settings) on one and on two threads, for the single-thread speed-up
    // against the baseline of the same run and the scaling from one to two threads.
    let mut g = c.benchmark_group("kubo_issue11_threads");
    g.sample_size(10);
    for threads in [1usize, 2] {
        let pool = pool_of(threads);
        g.bench_function(format!("traced_{threads}_threads"), |b| {
            b.iter(|| pool.install(|| run(&model, &opts).expect("sweep runs")))
        });
        g.bench_function(format!("stepped_{threads}_threads"), |b| {
            b.iter(|| pool.install(|| run(&model, &stepped_stable).expect("sweep runs")))
        });
    }
    g.finish();

    // The same on what `gearsim sweep cases/kubo.toml` does between reading the case and
    // its summary line: the case's time histories included, the points streamed to the CSV
    // writers as they are made and the tables and plots written (into a scratch folder).
    let command_opts = SweepOptions::from_analysis(
        &case::load(Path::new("cases/kubo.toml"))
            .unwrap()
            .case()
            .analysis,
    );
    let mut g = c.benchmark_group("kubo_issue11_command");
    g.sample_size(10);
    for threads in [1usize, 2] {
        let pool = pool_of(threads);
        let dir = std::env::temp_dir().join(format!(
            "gearsim_bench_command_{threads}_{}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        g.bench_function(format!("sweep_and_write_{threads}_threads"), |b| {
            b.iter(|| {
                pool.install(|| {
                    let branches: Vec<_> = branch_directions(&model, &command_opts)
                        .into_iter()
                        .map(|d| (d, command_opts.speeds_rpm.len()))
                        .collect();
                    let writer =
                        SweepWriter::new(&dir, SweepLayout::of_model(&model, 0), &branches);
                    let streamed =
                        run_streamed(&model, &command_opts, &|| {}, &writer).expect("sweep runs");
                    writer.finish(&streamed.result).expect("tables written")
                })
            })
        });
        let _ = std::fs::remove_dir_all(&dir);
    }
    g.finish();

    // Issue 14's target: the two-stage reducer at 300 speeds x 10 harmonics per mesh
    // (cases/two_stage.toml with `speed_step_rpm = 46.82`, `harmonics = 10`), traced and
    // stepped, on one thread. Kubo's traced sweep on one thread (above) is the same run's
    // baseline for the ratio.
    let loaded = case::load(Path::new("cases/two_stage.toml"))
        .expect("shipped case loads")
        .edit(|c| {
            c.analysis.speed_step_rpm = 46.82;
            c.analysis.harmonics = 10;
        })
        .expect("edited case is valid");
    let two_stage = Model::from_case(&loaded).expect("model builds");
    let mut ts_opts = SweepOptions::from_analysis(&loaded.case().analysis);
    ts_opts.time_history_speeds_rpm.clear();
    assert_eq!(ts_opts.speeds_rpm.len(), 300);
    let mut ts_stepped = ts_opts.clone();
    ts_stepped.continuation.enabled = false;
    let one = pool_of(1);
    let mut g = c.benchmark_group("two_stage_300_speeds_10_harmonics");
    g.sample_size(10);
    g.bench_function("kubo_traced_1_thread_baseline", |b| {
        b.iter(|| one.install(|| run(&model, &opts).expect("sweep runs")))
    });
    g.bench_function("traced_1_thread", |b| {
        b.iter(|| one.install(|| run(&two_stage, &ts_opts).expect("sweep runs")))
    });
    g.bench_function("stepped_1_thread", |b| {
        b.iter(|| one.install(|| run(&two_stage, &ts_stepped).expect("sweep runs")))
    });
    g.finish();

    // Issue 11: one condensation of Kubo (10 harmonics) at a speed, observing the bearing
    // dof: the unit of work the continuation asks for (and twice per linearisation, for the
    // forward-difference speed derivative); docs/sweep.md, "Speed".
    let observed = model
        .bearings
        .iter()
        .flat_map(|b| [b.dof_x, b.dof_y])
        .collect();
    let cond =
        gearsim::condense::Condensation::new(&model, observed, 0).expect("condensation builds");
    let mut g = c.benchmark_group("kubo_condensation");
    g.bench_function("at_11000_rpm", |b| {
        b.iter(|| cond.at(11_000.0).expect("condenses"))
    });
    g.bench_function("at_reference_11000_rpm", |b| {
        b.iter(|| cond.at_reference(11_000.0).expect("condenses"))
    });
    g.finish();
}

criterion_group!(sweeps, benches);
criterion_main!(sweeps);
