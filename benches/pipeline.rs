//! Stages of the pipeline on the paper's experiment (configs/paper.toml): product, pruning, LP, exact
//! evaluation, simulation, each timed alone through `planner::Pipeline`. Run: `cargo bench --bench pipeline`;
//! figures are recorded in docs/results.md and docs/benchmarks.md.
#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use lp_solver::{LpSettings, Method};
use planner::{Experiment, Pipeline, PruneMode};
use product::ProductMode;

fn paper() -> Experiment {
    Experiment::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml")).expect("configs/paper.toml")
}

fn pipeline(c: &mut Criterion) {
    let exp = paper();
    let mut p = Pipeline::new();
    let model = p.model(&exp).unwrap();
    let task = p.resolve(&exp, &model).unwrap();

    let mut g = c.benchmark_group("paper");
    g.sample_size(10);
    g.bench_function("product_reachable", |b| b.iter(|| p.product(&model, &task, ProductMode::Reachable).unwrap()));
    g.bench_function("product_full", |b| b.iter(|| p.product(&model, &task, ProductMode::Full).unwrap()));
    let product = p.product(&model, &task, ProductMode::Reachable).unwrap();
    g.bench_function("prune_exact", |b| b.iter(|| p.prune(&product, &task, PruneMode::Exact)));
    let pruned = p.prune(&product, &task, PruneMode::Exact);
    let lp = LpSettings { method: Method::Lp, ..task.solver().lp_settings() };
    let decomposition = LpSettings { method: Method::Decomposition, ..task.solver().lp_settings() };
    let mut q = Pipeline::new();
    g.bench_function("lp_pruned", |b| b.iter(|| q.solve(&task, &product, &pruned, &lp, None).unwrap()));
    g.bench_function("decomposition_pruned", |b| {
        b.iter(|| q.solve(&task, &product, &pruned, &decomposition, None).unwrap())
    });
    let solution = q.solve(&task, &product, &pruned, &lp, None).unwrap();
    let policy = solution.policy.unwrap();
    g.bench_function("evaluation", |b| b.iter(|| q.evaluate(&product, &policy).unwrap()));
    let mut thousand = exp.clone();
    (thousand.simulation.trajectories, thousand.simulation.max_steps, thousand.simulation.keep_paths) =
        (1000, 100_000, 0);
    thousand.figures.trajectories = 0;
    let thousand = thousand.resolve(&model).unwrap();
    let mut s = Pipeline::new();
    g.bench_function("simulation_1000", |b| b.iter(|| s.simulate(&thousand, &model, &product, &policy).unwrap()));
    g.finish();
}

/// The decomposition on the paper's experiment rescaled to 100 x 100 cells (the clarabel LP takes ~80 s
/// there, so it is timed in the documented run of docs/benchmarks.md, not here).
fn window_100(c: &mut Criterion) {
    let mut exp = paper();
    planner::rescale(&mut exp, 100, 100, true).unwrap();
    let mut p = Pipeline::new();
    let model = p.model(&exp).unwrap();
    let task = p.resolve(&exp, &model).unwrap();
    let product = p.product(&model, &task, ProductMode::Reachable).unwrap();
    let pruned = p.prune(&product, &task, PruneMode::Exact);
    let decomposition = LpSettings { method: Method::Decomposition, ..task.solver().lp_settings() };
    let mut g = c.benchmark_group("window_100");
    g.sample_size(10);
    g.bench_function("decomposition_pruned", |b| {
        b.iter(|| p.solve(&task, &product, &pruned, &decomposition, None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, pipeline, window_100);
criterion_main!(benches);
