//! Synthetic terrain-like models at planner scale, and the `#[ignore]`d measurements of evaluation and
//! simulation on them (run one size per process so that the peak RSS is that size's:
//! `SIM_N=1000 SIM_LAYERS=3 SIM_METHOD=iterative cargo test -p sim --release -- --ignored --nocapture measure_evaluation`).

use lcmdp::{ActionId, Lcmdp, LcmdpParts, Policy, StateId};

use crate::{EvalMethod, EvalSettings, evaluate_with};

/// A deterministic hash of a cell to [0, 1) (SplitMix64 finaliser), for cell-varying parameters.
fn cell_unit(x: usize, y: usize, salt: u64) -> f64 {
    let mut z = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ salt;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// An `n x n` terrain grid, `layers` copies chained like the layers of a product with a DFA.
///
/// Cell `(x, y)` (row-major, `y = 0` the top row) offers one move per in-grid neighbour (up, down, left,
/// right). A move succeeds with probability `p(x, y)` in `[0.8, 0.95]` (a hash of the cell); otherwise the robot
/// slips uniformly to one of the other neighbours or stays: up to 5 successors per move. Costs: `risk` (a hash
/// of the target cell in [0, 1)) and `length` 1. Start top right, goal bottom left in every layer (absorbing in
/// each layer: a goal reached in a lower layer is a "rejected" end). Layer `l` moves to layer `l + 1` when it
/// enters the column `x = n / 2^(l+1)` (`n / 2` from layer 0, `n / 4` from layer 1, ...), which every path
/// from the start to the goal must cross, left of the previous band. Returns the model and the mask of the last
/// layer's goal (the "accepting" target).
pub(crate) fn terrain(n: usize, layers: usize) -> (Lcmdp, Vec<bool>) {
    assert!(n >= 2 && layers >= 1);
    let cells = n * n;
    let num_states = cells * layers;
    let id = |l: usize, x: usize, y: usize| l * cells + y * n + x;
    let goal_cell = (0, n - 1);
    let mut row_groups = Vec::with_capacity(num_states + 1);
    let mut row_ptr = vec![0u32];
    let mut col_idx: Vec<u32> = Vec::with_capacity(num_states * 4 * 5);
    let mut values: Vec<f64> = Vec::with_capacity(num_states * 4 * 5);
    let mut choice_action = Vec::with_capacity(num_states * 4);
    let mut risk = Vec::with_capacity(num_states * 4);
    let mut goal = vec![false; num_states];
    row_groups.push(0u32);
    let mut succ: Vec<(u32, f64)> = Vec::with_capacity(6);
    for l in 0..layers {
        // The layer a move into (x, y) lands in.
        let band = n >> (l + 1);
        let land = |x: usize, _y: usize| if l + 1 < layers && x == band { l + 1 } else { l };
        for y in 0..n {
            for x in 0..n {
                if (x, y) == goal_cell {
                    goal[id(l, x, y)] = true;
                    row_groups.push(choice_action.len() as u32);
                    continue;
                }
                let mut nb: Vec<(usize, usize, usize)> = Vec::with_capacity(4);
                for (a, dx, dy) in [(0usize, 0i64, -1i64), (1, 0, 1), (2, -1, 0), (3, 1, 0)] {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < n && (ny as usize) < n {
                        nb.push((a, nx as usize, ny as usize));
                    }
                }
                let p = 0.8 + 0.15 * cell_unit(x, y, 1);
                for &(a, tx, ty) in &nb {
                    succ.clear();
                    // The slip outcomes: the other neighbours and staying put.
                    let slips = nb.len();
                    let q = (1.0 - p) / slips as f64;
                    succ.push((id(land(tx, ty), tx, ty) as u32, p));
                    for &(b, ux, uy) in &nb {
                        if b != a {
                            succ.push((id(land(ux, uy), ux, uy) as u32, q));
                        }
                    }
                    succ.push((id(l, x, y) as u32, q));
                    succ.sort_unstable_by_key(|&(t, _)| t);
                    for &(t, w) in &succ {
                        col_idx.push(t);
                        values.push(w);
                    }
                    row_ptr.push(col_idx.len() as u32);
                    choice_action.push(ActionId(a as u32));
                    risk.push(cell_unit(tx, ty, 2));
                }
                row_groups.push(choice_action.len() as u32);
            }
        }
    }
    let m = choice_action.len();
    let mut costs = risk;
    costs.extend(std::iter::repeat_n(1.0, m));
    let parts = LcmdpParts {
        row_groups,
        row_ptr,
        col_idx,
        values,
        choice_action,
        action_names: ["up", "down", "left", "right"].map(String::from).to_vec(),
        costs,
        cost_names: vec!["risk".into(), "length".into()],
        labels: None,
        initial: vec![(StateId::new(id(0, n - 1, 0)), 1.0)],
        goal,
    };
    let model = Lcmdp::from_parts(parts).expect("the terrain grid is a valid model");
    let mut accepting = vec![false; num_states];
    accepting[id(layers - 1, goal_cell.0, goal_cell.1)] = true;
    (model, accepting)
}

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

/// Times `evaluate_with` on [`terrain`]`(SIM_N, SIM_LAYERS)` with `SIM_METHOD` (lu, iterative, auto; `both`
/// runs the iterative method and then the LU and compares). Prints one line per method.
#[test]
#[ignore]
fn measure_evaluation() {
    let n = env_usize("SIM_N", 300);
    let layers = env_usize("SIM_LAYERS", 1);
    let method = std::env::var("SIM_METHOD").unwrap_or_else(|_| "iterative".into());
    let t0 = std::time::Instant::now();
    let (model, accepting) = terrain(n, layers);
    let pi = Policy::toward_goal(&model, None);
    println!(
        "n = {n}, layers = {layers}: {} states, {} choices, {} transitions built in {:.2} s, rss {:.0} MB",
        model.num_states(),
        model.num_choices(),
        model.num_transitions(),
        t0.elapsed().as_secs_f64(),
        peak_rss_mb()
    );
    let methods: Vec<EvalMethod> = match method.as_str() {
        "lu" => vec![EvalMethod::Lu],
        "auto" => vec![EvalMethod::Auto],
        "both" => vec![EvalMethod::Iterative, EvalMethod::Lu],
        _ => vec![EvalMethod::Iterative],
    };
    let mut results = Vec::new();
    for m in methods {
        let settings = EvalSettings { method: m, ..EvalSettings::default() };
        let e = evaluate_with(&model, &pi, &[&accepting], &settings).unwrap();
        println!(
            "{m:?} -> {:?}: {} unknowns, {:.3} s, peak rss {:.0} MB, sweeps {}, costs {:?}, reach {:.12}, steps {:.4}, \
             bounds costs {:?} reach {:?} occupation {:.2e}, residual {:.1e}",
            e.method,
            e.system_size,
            e.seconds,
            peak_rss_mb(),
            e.sweeps,
            e.costs,
            e.reach_probabilities[0],
            e.expected_steps(&model),
            e.error_bounds.costs,
            e.error_bounds.reach_probabilities,
            e.error_bounds.occupation,
            e.residual
        );
        results.push(e);
    }
    if let [a, b] = &results[..] {
        for (k, (x, y)) in a.costs.iter().zip(&b.costs).enumerate() {
            println!("cost {k}: |iterative - lu| = {:.2e}, bound {:.2e}", (x - y).abs(), a.error_bounds.costs[k]);
            assert!((x - y).abs() <= a.error_bounds.costs[k] + b.error_bounds.costs[k]);
        }
    }
}
