//! Timing of exact evaluation and simulation on large grid models (formerly `#[ignore]`d measurements in the
//! sim crate's tests). Run: `cargo bench -p sim --bench speed`.
//!
//! - `evaluate_terrain`: `evaluate_with` on the layered terrain ([`testkit::layered_terrain`]) of
//!   `SIM_N x SIM_N` cells and `SIM_LAYERS` layers (defaults 300 and 1) with `SIM_METHOD` (`lu`, `iterative`,
//!   `auto`; `both`, the default, times the iterative method and the LU and checks that they agree within the
//!   iterative error bound). The model size and the peak RSS are printed once (run one size per process to
//!   read that size's peak).
//! - `evaluate_grid`: exact evaluation of the paper's product on a 300 x 300 quadrant grid (about 200 000
//!   product states).
//! - `simulate`: Monte Carlo throughput on the paper's product of a 50 x 51 grid (the paper's window), a
//!   300 x 300 grid (trajectories of about 700 steps) and a 1000 x 1000 grid, on one and on two threads; the
//!   two thread counts must give the same result, and the steps per second are printed.
#![allow(missing_docs)] // criterion_group! generates an undocumented public function.

use std::time::Duration;

use automaton::Dfa;
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use lcmdp::{Lcmdp, Policy};
use product::{Product, ProductMode, SpecAutomaton};
use sim::{EvalMethod, EvalSettings, SimConfig, evaluate, evaluate_with, simulate};

/// Peak resident set size of this process so far, in MB (`VmHWM` of /proc/self/status; 0 where unavailable).
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).map(str::to_owned))
        .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        .map_or(0.0, |kb| kb / 1024.0)
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// The paper's DFA over the model's region letters and the reachable product.
fn paper_product(m: &Lcmdp) -> Product {
    let dfa = Dfa::from_language("(A+B+C)*D(D+C)*", &m.labels().region_letters().unwrap()).unwrap();
    Product::build(m, &[SpecAutomaton::new(&dfa, m).unwrap()], ProductMode::Reachable).unwrap()
}

fn evaluate_terrain(c: &mut Criterion) {
    let n = env_usize("SIM_N", 300);
    let layers = env_usize("SIM_LAYERS", 1);
    let method = std::env::var("SIM_METHOD").unwrap_or_else(|_| "both".into());
    let (model, accepting) = testkit::layered_terrain(n, layers);
    let pi = Policy::toward_goal(&model, None);
    println!(
        "terrain n = {n}, layers = {layers}: {} states, {} choices, {} transitions, rss {:.0} MB",
        model.num_states(),
        model.num_choices(),
        model.num_transitions(),
        peak_rss_mb()
    );
    let methods: Vec<EvalMethod> = match method.as_str() {
        "lu" => vec![EvalMethod::Lu],
        "auto" => vec![EvalMethod::Auto],
        "iterative" => vec![EvalMethod::Iterative],
        _ => vec![EvalMethod::Iterative, EvalMethod::Lu],
    };
    let mut g = c.benchmark_group("evaluate_terrain");
    g.sample_size(10);
    let mut results = Vec::new();
    for m in methods {
        let settings = EvalSettings { method: m, ..EvalSettings::default() };
        let e = evaluate_with(&model, &pi, &[&accepting], &settings).unwrap();
        println!(
            "{m:?} -> {:?}: {} unknowns, sweeps {}, costs {:?}, reach {:.12}, bounds costs {:?} reach {:?}, \
             residual {:.1e}, peak rss {:.0} MB",
            e.method,
            e.system_size,
            e.sweeps,
            e.costs,
            e.reach_probabilities[0],
            e.error_bounds.costs,
            e.error_bounds.reach_probabilities,
            e.residual,
            peak_rss_mb()
        );
        g.bench_function(BenchmarkId::new(format!("{m:?}"), format!("{n}x{n}x{layers}")), |b| {
            b.iter(|| evaluate_with(&model, &pi, &[&accepting], &settings).unwrap())
        });
        results.push(e);
    }
    g.finish();
    if let [a, b] = &results[..] {
        for (k, (x, y)) in a.costs.iter().zip(&b.costs).enumerate() {
            println!("cost {k}: |iterative - lu| = {:.2e}, bound {:.2e}", (x - y).abs(), a.error_bounds.costs[k]);
            assert!((x - y).abs() <= a.error_bounds.costs[k] + b.error_bounds.costs[k]);
        }
    }
}

fn evaluate_grid(c: &mut Criterion) {
    let m = testkit::quadrant_grid(300, 300);
    let p = paper_product(&m);
    let pi = Policy::toward_goal(p.model(), None);
    let exact = evaluate(p.model(), &pi, &[p.accepting(0)]).unwrap();
    println!("exact evaluation of {} states (residual {:.1e})", exact.system_size, exact.residual);
    assert!((exact.absorption_probability - 1.0).abs() < 1e-8);
    let mut g = c.benchmark_group("evaluate_grid");
    g.sample_size(10);
    g.bench_function("paper_product_300x300", |b| b.iter(|| evaluate(p.model(), &pi, &[p.accepting(0)]).unwrap()));
    g.finish();
}

fn simulation(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for (w, h, trajectories) in [(50, 51, 200_000), (300, 300, 20_000), (1000, 1000, 4_000)] {
        let m = testkit::quadrant_grid(w, h);
        let p = paper_product(&m);
        let pi = Policy::toward_goal(p.model(), None);
        let cfg = SimConfig { trajectories, seed: 1, ..Default::default() };
        let mut results = Vec::new();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let sim = pool.install(|| simulate(&m, &p, &pi, &cfg).unwrap());
            println!(
                "{w} x {h} grid ({} product states), {threads} thread(s): {} steps: {:.3e} steps/s, {:.3e} steps/s/core \
                 (mean length {:.2})",
                p.model().num_states(),
                sim.total_steps,
                sim.steps_per_second,
                sim.steps_per_second / threads as f64,
                sim.costs[1].mean
            );
            g.throughput(Throughput::Elements(sim.total_steps));
            g.bench_function(BenchmarkId::new(format!("{w}x{h}"), format!("{threads}_threads")), |b| {
                b.iter(|| pool.install(|| simulate(&m, &p, &pi, &cfg).unwrap()))
            });
            // Everything but the timings.
            results.push((
                (sim.trajectories, sim.goal_reached, sim.truncated, sim.off_policy, sim.total_steps),
                (sim.satisfied.clone(), sim.costs.clone(), sim.steps, sim.paths.clone()),
            ));
        }
        // The same seed gives the same result on any number of threads.
        assert_eq!(results[0], results[1]);
        // The fixed cost inside `seconds` (input checks, cost table): one trajectory of one step at most.
        let one = simulate(&m, &p, &pi, &SimConfig { trajectories: 1, max_steps: 1, ..cfg }).unwrap();
        println!("{w} x {h} grid: setup inside seconds {:.3} s", one.seconds);
    }
    g.finish();
}

criterion_group!(benches, evaluate_terrain, evaluate_grid, simulation);
criterion_main!(benches);
