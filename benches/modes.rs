//! Benchmarks of `gearsim modes` (criterion): the undamped modes and the Campbell diagram of
//! Kubo's rig refined, sparse against dense in the same run (ratios, no timing assertions).
//!
//! One group, 16 modes and one Campbell speed (12 000 rpm), so that the whole bench stays
//! within a few minutes: `dense_444_dof` against `sparse_444_dof` (the ratio of the two paths
//! where the dense one is still affordable: it costs a 2n x 2n complex eigen-solution per
//! speed, n^3, 17 s for four speeds at 444 dof on the loaded machine and about 35 times that
//! at 1 452), then the sparse path alone at 1 452 and 10 020 dof (the goal's model, Kubo with
//! every segment split in 139) for its growth with the model. The whole command with 31
//! Campbell speeds is measured with `/usr/bin/time` (docs/modal.md).

use criterion::{criterion_group, criterion_main, Criterion};

use gearsim::modal::{self, Solver};
use gearsim::model::Model;

#[path = "../tests/modal_common/mod.rs"]
mod modal_common;
use modal_common::kubo_refined;

fn run(model: &Model, speeds: &[f64], solver: Solver) {
    modal::analyse_with(model, 16, solver).expect("modes");
    modal::campbell_with(model, speeds, 16, solver).expect("campbell");
}

fn benches(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let mut g = c.benchmark_group("kubo_modes_16_campbell_1_speed");
    g.sample_size(10);
    let one = [12000.0];
    let model = kubo_refined(6);
    let n = model.dof_count();
    g.bench_function(format!("dense_{n}_dof"), |b| {
        b.iter(|| run(&model, &one, Solver::Dense))
    });
    for split in [6usize, 20, 139] {
        let model = kubo_refined(split);
        let n = model.dof_count();
        g.bench_function(format!("sparse_{n}_dof"), |b| {
            b.iter(|| run(&model, &one, Solver::Sparse))
        });
    }
    g.finish();
}

criterion_group!(modes, benches);
criterion_main!(modes);
