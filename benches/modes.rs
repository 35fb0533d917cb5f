//! Benchmarks of `gearsim modes` (criterion): the undamped modes and the Campbell diagram of
//! Kubo's rig refined, sparse against dense in the same run (ratios, no timing assertions).
//!
//! - `dense_*` / `sparse_*` at 444 and 1 452 dof: the ratio of the two paths where the dense
//!   one is still affordable (the dense Campbell costs a 2n x 2n complex eigen-solution per
//!   speed, n^3: at 3 036 dof the issue measured 321 s for the whole command before stopping
//!   it, so the dense path is not run at 10 000 dof);
//! - `sparse_10020_dof`: the goal's model, Kubo with every segment split in 139 (1 668
//!   segments), 16 modes and a 31-speed Campbell diagram as `gearsim modes` runs them.

use criterion::{criterion_group, criterion_main, Criterion};

use gearsim::modal::{self, Solver};
use gearsim::model::Model;

#[path = "../tests/modal_common/mod.rs"]
mod modal_common;
use modal_common::kubo_refined;

fn speeds(points: usize) -> Vec<f64> {
    (0..points)
        .map(|i| 1000.0 + 15000.0 * i as f64 / (points - 1) as f64)
        .collect()
}

fn run(model: &Model, speeds: &[f64], solver: Solver) {
    modal::analyse_with(model, 16, solver).expect("modes");
    modal::campbell_with(model, speeds, 16, solver).expect("campbell");
}

fn benches(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut g = c.benchmark_group("kubo_modes_16_campbell_4_speeds");
    g.sample_size(10);
    let four = speeds(4);
    for split in [6usize, 20] {
        let model = kubo_refined(split);
        let n = model.dof_count();
        g.bench_function(format!("dense_{n}_dof"), |b| {
            b.iter(|| run(&model, &four, Solver::Dense))
        });
        g.bench_function(format!("sparse_{n}_dof"), |b| {
            b.iter(|| run(&model, &four, Solver::Sparse))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("kubo_modes_16_campbell_31_speeds");
    g.sample_size(10);
    let model = kubo_refined(139);
    let all = speeds(31);
    g.bench_function(format!("sparse_{}_dof", model.dof_count()), |b| {
        b.iter(|| run(&model, &all, Solver::Sparse))
    });
    g.finish();
}

criterion_group!(modes, benches);
criterion_main!(modes);
