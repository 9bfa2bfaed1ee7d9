//! Deterministic grid worlds of any size (no randomness): the quadrant-labelled grid and the layered terrain.

use lcmdp::{ActionId, Lcmdp, LcmdpBuilder, LcmdpParts, StateId};

/// A `w x h` grid with four moves that succeed with probability 0.9 (else a uniform other neighbour), labelled
/// by quadrant (A top left, B top right, C bottom right, D bottom left), start top right, goal bottom left.
/// Costs `risk` (0.1 per move) and `length` (1). Every policy is proper: a move slips with positive probability.
///
/// # Panics
/// If `w` or `h` is smaller than 2.
pub fn quadrant_grid(w: usize, h: usize) -> Lcmdp {
    assert!(w >= 2 && h >= 2, "a grid of at least 2 x 2 cells");
    let id = |x: usize, y: usize| StateId::new(y * w + x);
    let goal = id(0, h - 1);
    let mut b = LcmdpBuilder::new(w * h, &["risk", "length"]);
    for y in 0..h {
        for x in 0..w {
            let s = id(x, y);
            let mut nb = Vec::new();
            for (name, dx, dy) in [("up", 0i64, -1i64), ("down", 0, 1), ("left", -1, 0), ("right", 1, 0)] {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                    nb.push((name, id(nx as usize, ny as usize)));
                }
            }
            if s != goal {
                for &(name, t) in &nb {
                    let mut succ = vec![(t, 0.9)];
                    let others: Vec<StateId> = nb.iter().map(|&(_, u)| u).filter(|&u| u != t).collect();
                    if others.is_empty() {
                        succ[0].1 = 1.0;
                    }
                    succ.extend(others.iter().map(|&u| (u, 0.1 / others.len() as f64)));
                    b.add_choice(s, name, &succ, &[0.1, 1.0]);
                }
            }
            let l = match (x < w / 2, y < h / 2) {
                (true, true) => "A",
                (false, true) => "B",
                (false, false) => "C",
                (true, false) => "D",
            };
            b.add_label(s, l);
        }
    }
    b.set_goal(goal).set_initial(&[(id(w - 1, 0), 1.0)]);
    b.build().expect("the quadrant grid is a valid model")
}

/// A deterministic hash of a cell to [0, 1) (SplitMix64 finaliser), for cell-varying parameters.
fn cell_unit(x: usize, y: usize, salt: u64) -> f64 {
    let mut z = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F) ^ salt;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// An `n x n` terrain grid, `layers` copies chained like the layers of a product with a DFA, built straight
/// into CSR arrays (fast enough for millions of states).
///
/// Cell `(x, y)` (row-major, `y = 0` the top row) offers one move per in-grid neighbour (up, down, left,
/// right). A move succeeds with probability `p(x, y)` in `[0.8, 0.95]` (a hash of the cell); otherwise the robot
/// slips uniformly to one of the other neighbours or stays: up to 5 successors per move. Costs: `risk` (a hash
/// of the target cell in [0, 1)) and `length` 1. Start top right, goal bottom left in every layer (absorbing in
/// each layer: a goal reached in a lower layer is a "rejected" end). Layer `l` moves to layer `l + 1` when it
/// enters the column `x = n / 2^(l+1)` (`n / 2` from layer 0, `n / 4` from layer 1, ...), which every path
/// from the start to the goal must cross, left of the previous band. Returns the model and the mask of the last
/// layer's goal (the "accepting" target).
///
/// # Panics
/// If `n < 2` or `layers == 0`.
pub fn layered_terrain(n: usize, layers: usize) -> (Lcmdp, Vec<bool>) {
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
                    choice_action.push(ActionId::new(a));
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
