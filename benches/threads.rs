//! Thread scaling of the product construction and exact pruning on large terrain products: the paper's
//! experiment (configs/paper.toml) resampled to 300 x 300 and 1000 x 1000 cells (start, goal and regions
//! rescaled with `planner::rescale`), timed in 1-thread and 2-thread rayon pools side by side.
//! Run: `cargo bench --bench threads` (or `-- 300x300` for the smaller size only). The ratio of interest is
//! `both/1` over `both/2` (medians in target/criterion/threads_<size>/both/<k>/new/estimates.json).
#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use std::path::Path;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use planner::{Experiment, Pipeline, PruneMode};
use product::ProductMode;

/// Grid sizes (rows, cols).
const SIZES: [(usize, usize); 2] = [(300, 300), (1000, 1000)];

fn threads(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/paper.toml");
    for (rows, cols) in SIZES {
        let name = format!("{rows}x{cols}");
        // Skip building a model whose benches are all filtered out (`cargo bench --bench threads -- 300x300`).
        let sized: Vec<String> =
            std::env::args().skip(1).filter(|a| SIZES.iter().any(|(r, c)| a.contains(&format!("{r}x{c}")))).collect();
        if !sized.is_empty() && !sized.iter().any(|a| a.contains(&name)) {
            continue;
        }
        let mut exp = Experiment::load(&path).expect("configs/paper.toml");
        planner::rescale(&mut exp, rows, cols, false).unwrap();
        let mut p = Pipeline::new();
        let model = p.model(&exp).unwrap();
        let task = p.resolve(&exp, &model).unwrap();
        let product = p.product(&model, &task, ProductMode::Reachable).unwrap();
        eprintln!(
            "{name}: model {} states, product {} states, {} choices, {} transitions",
            model.model.num_states(),
            product.model().num_states(),
            product.model().num_choices(),
            product.model().num_transitions()
        );

        let mut g = c.benchmark_group(format!("threads_{name}"));
        g.sample_size(10);
        g.warm_up_time(Duration::from_secs(1));
        g.measurement_time(Duration::from_secs(if rows >= 1000 { 8 } else { 4 }));
        if rows >= 1000 {
            g.sampling_mode(SamplingMode::Flat);
        }
        for k in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(k).build().unwrap();
            g.bench_function(BenchmarkId::new("product", k), |b| {
                b.iter(|| pool.install(|| p.product(&model, &task, ProductMode::Reachable).unwrap()))
            });
            g.bench_function(BenchmarkId::new("prune", k), |b| {
                b.iter(|| pool.install(|| p.prune(&product, &task, PruneMode::Exact)))
            });
            g.bench_function(BenchmarkId::new("both", k), |b| {
                b.iter(|| {
                    pool.install(|| {
                        let built = p.product(&model, &task, ProductMode::Reachable).unwrap();
                        p.prune(&built, &task, PruneMode::Exact)
                    })
                })
            });
        }
        g.finish();
    }
}

criterion_group!(benches, threads);
criterion_main!(benches);
