//! Tests of the MPS export: golden files derived by hand, a reader that parses the export back and compares it
//! with the LP built independently from its definition (DESIGN.md section 5), and the solver's optimum
//! evaluated on the parsed objective.

use std::collections::HashMap;

use lcmdp::{ChoiceId, CostId, Lcmdp, LcmdpBuilder, StateId};
use proptest::prelude::*;

use crate::{CostBound, Error, LpExportInfo, LpProblem, LpSettings, LpStatus, ReachBound, Sense, solve, write_mps};

fn export(p: &LpProblem<'_>) -> (String, LpExportInfo) {
    let mut out = Vec::new();
    let info = write_mps(p, &mut out).unwrap();
    (String::from_utf8(out).unwrap(), info)
}

/// s0: `safe` (choice 0) -> goal s3 (accepting), risk 0, length 4; `fast` (choice 1) -> s0 or s1 w.p. 1/2,
/// risk 1, length 0.5. s1: `go` (choice 2) -> goal s2 (not accepting) w.p. 1/4, s3 w.p. 3/4, risk 0.5, length 2.
/// Initial: s0 w.p. 3/4, s3 w.p. 1/4.
fn hand_model() -> Lcmdp {
    let mut b = LcmdpBuilder::new(4, &["risk", "length"]);
    b.add_choice(StateId::new(0), "safe", &[(StateId::new(3), 1.0)], &[0.0, 4.0]);
    b.add_choice(StateId::new(0), "fast", &[(StateId::new(0), 0.5), (StateId::new(1), 0.5)], &[1.0, 0.5]);
    b.add_choice(StateId::new(1), "go", &[(StateId::new(2), 0.25), (StateId::new(3), 0.75)], &[0.5, 2.0]);
    b.set_goal(StateId::new(2))
        .set_goal(StateId::new(3))
        .set_initial(&[(StateId::new(0), 0.75), (StateId::new(3), 0.25)]);
    b.build().unwrap()
}

const ACC: [bool; 4] = [false, false, false, true];

fn hand_problem(m: &Lcmdp) -> LpProblem<'_> {
    let mut p = LpProblem::new(m, CostId::new(0));
    p.bounds.push(CostBound { cost: CostId::new(1), max: 2.5 });
    p.reach.push(ReachBound { name: "acc spec".into(), target: &ACC, min_probability: 0.75 });
    p
}

#[test]
fn golden_hand_model() {
    let m = hand_model();
    let (text, info) = export(&hand_problem(&m));
    // By hand from DESIGN.md section 5: rows for the transient states s0, s1. Column x_0_0 (safe): flow_0 +1,
    // length 4, P(acc) = 1, risk 0 (left out). x_0_1 (fast): risk 1, flow_0 1 - 1/2, flow_1 -1/2, length 0.5,
    // P(acc) 0 (left out). x_1_2 (go): risk 0.5, flow_1 +1, length 2, P(acc) 3/4. RHS: beta(s0) = 0.75, the
    // length budget 2.5, and P_l - beta(s3) = 0.75 - 0.25 = 0.5 on the reach row. The name "acc spec" loses
    // its space.
    let expected = "\
NAME lcmdp_lp
ROWS
 N  obj
 E  flow_0
 E  flow_1
 L  bound_length
 G  reach_acc_spec
COLUMNS
    x_0_0  flow_0  1
    x_0_0  bound_length  4
    x_0_0  reach_acc_spec  1
    x_0_1  obj  1
    x_0_1  flow_0  0.5
    x_0_1  flow_1  -0.5
    x_0_1  bound_length  0.5
    x_1_2  obj  0.5
    x_1_2  flow_1  1
    x_1_2  bound_length  2
    x_1_2  reach_acc_spec  0.75
RHS
    rhs  flow_0  0.75
    rhs  bound_length  2.5
    rhs  reach_acc_spec  0.5
ENDATA
";
    assert_eq!(text, expected);
    // 2 flow + 1 bound + 1 reach rows; 3 columns; 3 + 3 + 3 constraint entries (counted in the text above).
    let want = LpExportInfo {
        num_rows: 4,
        num_flow_rows: 2,
        num_columns: 3,
        num_nonzeros: 9,
        objective_offset: 0.0,
        reach_initial_mass: vec![0.25],
    };
    assert_eq!(info, want);
}

#[test]
fn hand_model_optimum_matches_hand_solution() {
    // By hand: flow gives safe = 0.75 - fast / 2 and go = fast / 2, so length = 4 safe + 0.5 fast + 2 go
    // = 3 - fast / 2 <= 2.5 forces fast >= 1; reach = safe + 0.75 go + 0.25 = 1 - fast / 8 >= 0.75 allows
    // fast <= 2; risk = fast + 0.5 go = 1.25 fast is least at fast = 1: risk 1.25.
    let m = hand_model();
    let p = hand_problem(&m);
    let sol = solve(&p, &LpSettings::default()).unwrap();
    assert_eq!(sol.status, LpStatus::Optimal);
    assert!((sol.objective - 1.25).abs() < 1e-7, "{}", sol.objective);
    let (text, info) = export(&p);
    let lp = Mps::parse(&text);
    assert_eq!((info.num_rows, info.num_columns), (sol.num_constraints, sol.num_variables));
    // The parsed objective at the solver's occupation measure is the solver's objective.
    assert!((lp.objective_at(&m, &sol.occupation) - sol.objective).abs() < 1e-9);
    // And the reach row's activity plus the moved constant is the solver's reach probability (0.875 by hand:
    // 1 - 1/8).
    let reach = lp.activity("reach_acc_spec", &m, &sol.occupation) + info.reach_initial_mass[0];
    assert!((reach - sol.reach_probabilities[0]).abs() < 1e-9);
    assert!((reach - 0.875).abs() < 1e-7);
}

#[test]
fn golden_maximize_duplicate_names_and_empty_column() {
    // s0: `stay` (choice 0) loops with probability 1 at no cost: its flow entry 1 - 1 = 0, so its column is
    // empty and gets an explicit `obj 0`. `go` (choice 1) -> goal s1 at cost 2. Two bounds on the same cost
    // "len m" need distinct names: the second one gets its index appended.
    let mut b = LcmdpBuilder::new(2, &["len m"]);
    b.add_choice(StateId::new(0), "stay", &[(StateId::new(0), 1.0)], &[0.0]);
    b.add_choice(StateId::new(0), "go", &[(StateId::new(1), 1.0)], &[2.0]);
    b.set_goal(StateId::new(1)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let mut p = LpProblem::new(&m, CostId::new(0));
    p.sense = Sense::Maximize;
    p.bounds.push(CostBound { cost: CostId::new(0), max: 5.0 });
    p.bounds.push(CostBound { cost: CostId::new(0), max: 7.0 });
    let (text, info) = export(&p);
    let expected = "\
NAME lcmdp_lp
OBJSENSE
    MAX
ROWS
 N  obj
 E  flow_0
 L  bound_len_m
 L  bound_len_m_1
COLUMNS
    x_0_0  obj  0
    x_0_1  obj  2
    x_0_1  flow_0  1
    x_0_1  bound_len_m  2
    x_0_1  bound_len_m_1  2
RHS
    rhs  flow_0  1
    rhs  bound_len_m  5
    rhs  bound_len_m_1  7
ENDATA
";
    assert_eq!(text, expected);
    assert_eq!((info.num_rows, info.num_columns, info.num_nonzeros), (3, 2, 3));
}

#[test]
fn dropped_choices_are_not_columns() {
    // Without `fast` (choice 1), s0 has only `safe` and s1 has `go`: columns x_0_0 and x_1_2; the transition
    // into s1 is gone, but s1 keeps its flow row (it has a kept choice).
    let m = hand_model();
    let keep = [true, false, true];
    let mut p = hand_problem(&m);
    p.keep_choice = Some(&keep);
    let (text, info) = export(&p);
    assert!(!text.contains("x_0_1"));
    assert_eq!((info.num_columns, info.num_flow_rows), (2, 2));
    // A state whose only choice is dropped has no flow row.
    let keep = [true, true, false];
    p.keep_choice = Some(&keep);
    let (text, info) = export(&p);
    assert!(!text.contains("flow_1"));
    assert_eq!((info.num_columns, info.num_flow_rows), (2, 1));
}

#[test]
fn malformed_problems_are_errors_before_writing() {
    let m = hand_model();
    let mut p = hand_problem(&m);
    p.bounds[0].max = f64::NAN;
    let mut out = Vec::new();
    let e = write_mps(&p, &mut out).unwrap_err();
    assert_eq!(e.to_string(), "bound 0 on cost 'length': maximum is NaN, expected a finite number");
    assert!(out.is_empty());
    p.bounds[0].cost = CostId::new(7);
    assert!(matches!(write_mps(&p, &mut out), Err(Error::UnknownCost { cost, .. }) if cost == CostId::new(7)));
}

#[test]
fn write_errors_are_reported() {
    struct Full;
    impl std::io::Write for Full {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::Error::other("disk full"))
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let m = hand_model();
    let e = write_mps(&hand_problem(&m), &mut Full).unwrap_err();
    assert_eq!(e.to_string(), "writing the mps export: disk full");
}

#[test]
fn numbers_round_trip() {
    // Each value must parse back bit for bit; the plain/exponent switch is at 1e-4 and 1e16.
    for (v, s) in
        [(0.1, "0.1"), (1e-300, "1e-300"), (2.5e20, "2.5e20"), (-3e-5, "-3e-5"), (1.0 / 3.0, "0.3333333333333333")]
    {
        let mut out = Vec::new();
        super::write_num(&mut out, v).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(text, s);
        assert_eq!(text.parse::<f64>().unwrap().to_bits(), v.to_bits());
    }
}

/// A tiny free-MPS reader (enough for what `write_mps` writes).
#[derive(Debug, Default)]
struct Mps {
    maximize: bool,
    /// Row name -> (type letter, position among the constraint rows); `obj` is not in it.
    rows: HashMap<String, (char, usize)>,
    row_types: Vec<char>,
    /// Column names in file order.
    columns: Vec<String>,
    /// (row, column) -> value; objective entries under the row `obj`.
    entries: HashMap<(String, String), f64>,
    rhs: HashMap<String, f64>,
}

impl Mps {
    fn parse(text: &str) -> Mps {
        let mut lp = Mps::default();
        let mut section = "";
        for line in text.lines() {
            let f: Vec<&str> = line.split_whitespace().collect();
            if !line.starts_with(' ') {
                section = f[0];
                continue;
            }
            match section {
                "OBJSENSE" => lp.maximize = f[0] == "MAX",
                "ROWS" => {
                    let t = f[0].chars().next().unwrap();
                    if t != 'N' {
                        lp.rows.insert(f[1].to_string(), (t, lp.row_types.len()));
                        lp.row_types.push(t);
                    }
                }
                "COLUMNS" => {
                    if lp.columns.last().is_none_or(|c| c != f[0]) {
                        assert!(!lp.columns.iter().any(|c| c == f[0]), "column {} is not contiguous", f[0]);
                        lp.columns.push(f[0].to_string());
                    }
                    let key = (f[1].to_string(), f[0].to_string());
                    assert!(lp.entries.insert(key, f[2].parse().unwrap()).is_none(), "duplicate entry: {line}");
                }
                "RHS" => {
                    lp.rhs.insert(f[1].to_string(), f[2].parse().unwrap());
                }
                s => panic!("unexpected section {s}"),
            }
        }
        assert_eq!(section, "ENDATA");
        lp
    }

    /// The choice of a column name `x_<s>_<c>`, checking that `s` is the state of `c`.
    fn choice(m: &Lcmdp, name: &str) -> ChoiceId {
        let mut it = name.strip_prefix("x_").unwrap().split('_').map(|x| x.parse::<usize>().unwrap());
        let (s, c) = (it.next().unwrap(), it.next().unwrap());
        assert_eq!(m.state_of(ChoiceId::new(c)), StateId::new(s));
        ChoiceId::new(c)
    }

    /// `sum_j a[row][j] rho(choice of j)`.
    fn activity(&self, row: &str, m: &Lcmdp, rho: &[f64]) -> f64 {
        self.columns
            .iter()
            .map(|c| self.entries.get(&(row.into(), c.clone())).unwrap_or(&0.0) * rho[Self::choice(m, c).as_usize()])
            .sum()
    }

    fn objective_at(&self, m: &Lcmdp, rho: &[f64]) -> f64 {
        self.activity("obj", m, rho)
    }
}

/// The LP of DESIGN.md section 5 (with `LpProblem`'s rule for which states and choices are in it), built
/// densely from its definition: row names, type, dense coefficients per column (keyed by the choice), rhs.
#[allow(clippy::type_complexity)]
fn dense_by_definition(p: &LpProblem<'_>) -> (Vec<(String, char, Vec<f64>, f64)>, Vec<ChoiceId>, Vec<f64>) {
    let m = p.model;
    let kept = |c: usize| p.keep_choice.is_none_or(|k| k[c]);
    let in_lp = |s: usize| !m.is_goal(StateId::new(s)) && m.choice_range(StateId::new(s)).any(kept);
    let cols: Vec<ChoiceId> = (0..m.num_choices())
        .filter(|&c| kept(c) && in_lp(m.state_of(ChoiceId::new(c)).as_usize()))
        .map(ChoiceId::new)
        .collect();
    let prob = |c: ChoiceId, t: usize| -> f64 {
        let (ts, ps) = m.successors(c);
        ts.iter().zip(ps).filter(|&(&x, _)| x as usize == t).map(|(_, &q)| q).sum()
    };
    let beta =
        |s: usize| m.initial().iter().filter(|(x, _)| x.as_usize() == s).map(|&(_, q)| q).next_back().unwrap_or(0.0);
    let mut rows = Vec::new();
    for y in (0..m.num_states()).filter(|&y| in_lp(y)) {
        let a = cols.iter().map(|&c| f64::from(u8::from(m.state_of(c).as_usize() == y)) - prob(c, y)).collect();
        rows.push((format!("flow_{y}"), 'E', a, beta(y)));
    }
    for b in &p.bounds {
        rows.push((String::new(), 'L', cols.iter().map(|&c| m.cost(c, b.cost)).collect(), b.max));
    }
    for r in &p.reach {
        let acc: Vec<usize> = (0..m.num_states()).filter(|&t| r.target[t] && m.is_goal(StateId::new(t))).collect();
        let a = cols.iter().map(|&c| acc.iter().map(|&t| prob(c, t)).sum()).collect();
        let b0: f64 = acc.iter().map(|&t| beta(t)).sum();
        rows.push((String::new(), 'G', a, r.min_probability - b0));
    }
    let obj = cols.iter().map(|&c| m.cost(c, p.objective)).collect();
    (rows, cols, obj)
}

/// A random model from the shared generator: `nt` = 1..=5 transient states with 1..=3 choices each, goals `nt`
/// (the target) and `nt + 1`; successor weights in [0, 1], some exactly 0 (zero-probability entries stay in
/// the rows); costs in [0, 3]; one to three initial states, goals allowed, so that initial mass on an accepting
/// goal reaches the reach row's right-hand side. With `edge_cases`, half of the costs are exactly 0 and a
/// transient state is a trap (a self-loop of probability 1, so a flow coefficient `1 - P` of exactly 0) with
/// probability 0.15.
fn random_model(seed: u64, edge_cases: bool) -> Lcmdp {
    let zero = if edge_cases { 0.5 } else { 0.0 };
    let options = testkit::ModelOptions {
        states: 3..=7,
        goals: testkit::Goals::Last(2..=2),
        traps: if edge_cases { 0.15 } else { 0.0 },
        choices: 1..=3,
        successors: 1..=3,
        weights: 0.0..=1.0,
        zero_probability: 0.1,
        goal_share: 0.05..=0.9,
        costs: vec![
            testkit::CostSpec::new("c0", 0.0..=3.0).with_zero(zero),
            testkit::CostSpec::new("c1", 0.0..=3.0).with_zero(zero),
        ],
        labels: testkit::LabelMode::None,
        initial: testkit::Initial { states: 1..=3, on_goals: true, uniform: false },
        ..testkit::ModelOptions::default()
    };
    testkit::random_model(seed, &options)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 19), ..ProptestConfig::default() })]

    /// The parsed export equals the LP built from its definition, entry by entry (to 1e-15: the export
    /// computes `1 - P` for self-loops exactly as the definition does), on random models with random masks.
    #[test]
    fn export_equals_lp_by_definition(
        seed in any::<u64>(),
        keep_bits in proptest::collection::vec(proptest::bool::weighted(0.8), 15),
        max in 0.0f64..20.0,
        pl in 0.0f64..=1.0,
        maximize in any::<bool>(),
    ) {
        let m = random_model(seed, true);
        let nt = m.num_states() - 2;
        let keep: Vec<bool> = (0..m.num_choices()).map(|i| keep_bits[i]).collect();
        let target: Vec<bool> = (0..m.num_states()).map(|s| s == nt).collect();
        let mut p = LpProblem::new(&m, CostId::new(0));
        p.keep_choice = Some(&keep);
        p.sense = if maximize { Sense::Maximize } else { Sense::Minimize };
        p.bounds.push(CostBound { cost: CostId::new(1), max });
        p.reach.push(ReachBound { name: "acc".into(), target: &target, min_probability: pl });
        let (text, info) = export(&p);
        let lp = Mps::parse(&text);
        let (rows, cols, obj) = dense_by_definition(&p);
        prop_assert_eq!(lp.maximize, maximize);
        prop_assert_eq!(info.num_columns, cols.len());
        prop_assert_eq!(info.num_rows, rows.len());
        prop_assert_eq!(lp.row_types.len(), rows.len());
        prop_assert_eq!(lp.columns.len(), cols.len(), "{}", text);
        let names: Vec<String> = {
            let mut v: Vec<(usize, String)> = lp.rows.iter().map(|(n, &(_, i))| (i, n.clone())).collect();
            v.sort();
            v.into_iter().map(|x| x.1).collect()
        };
        let mut nnz = 0;
        for (i, (name, t, a, rhs)) in rows.iter().enumerate() {
            prop_assert_eq!(lp.row_types[i], *t);
            if !name.is_empty() {
                prop_assert_eq!(&names[i], name);
            }
            let got_rhs = lp.rhs.get(&names[i]).copied().unwrap_or(0.0);
            prop_assert!((got_rhs - rhs).abs() <= 1e-15, "row {}: rhs {} != {}", names[i], got_rhs, rhs);
            for (j, col) in lp.columns.iter().enumerate() {
                prop_assert_eq!(Mps::choice(&m, col), cols[j]);
                let got = lp.entries.get(&(names[i].clone(), col.clone())).copied().unwrap_or(0.0);
                nnz += usize::from(got != 0.0);
                let (want, row) = (a[j], &names[i]);
                prop_assert!((got - want).abs() <= 1e-15, "row {} col {}: {} != {}\n{}", row, col, got, want, text);
            }
        }
        prop_assert_eq!(info.num_nonzeros, nnz);
        for (j, col) in lp.columns.iter().enumerate() {
            let got = lp.entries.get(&("obj".to_string(), col.clone())).copied().unwrap_or(0.0);
            prop_assert_eq!(got, obj[j]);
        }
    }

    /// At the solver's optimum, the parsed objective is the solver's objective and every parsed row holds.
    #[test]
    fn solver_optimum_is_feasible_and_optimal_value_in_the_export(
        seed in any::<u64>(),
        slack in 0.0f64..5.0,
    ) {
        let m = random_model(seed, false);
        // A length budget above the least expected length (its own LP) keeps the problem feasible.
        let least = solve(&LpProblem::new(&m, CostId::new(1)), &LpSettings::default()).unwrap();
        prop_assume!(least.status == LpStatus::Optimal);
        let mut p = LpProblem::new(&m, CostId::new(0));
        p.bounds.push(CostBound { cost: CostId::new(1), max: least.objective + slack });
        let sol = solve(&p, &LpSettings::default()).unwrap();
        prop_assert_eq!(sol.status, LpStatus::Optimal);
        let (text, _) = export(&p);
        let lp = Mps::parse(&text);
        let tol = 1e-6 * sol.objective.abs().max(1.0);
        prop_assert!((lp.objective_at(&m, &sol.occupation) - sol.objective).abs() <= tol);
        for (name, &(t, _)) in &lp.rows {
            let a = lp.activity(name, &m, &sol.occupation);
            let b = lp.rhs.get(name).copied().unwrap_or(0.0);
            let ok = match t {
                'E' => (a - b).abs() <= 1e-6,
                'L' => a <= b + 1e-6 * b.abs().max(1.0),
                _ => a >= b - 1e-6,
            };
            prop_assert!(ok, "row {} ({}): activity {} vs rhs {}", name, t, a, b);
        }
    }
}

/// A `side x side` grid: start top left, goal bottom right; every move fails (more often in the middle rows)
/// by staying put or, with a fifth of the failure probability, by falling into an absorbing trap.
fn grid(side: usize) -> Lcmdp {
    let n = side * side + 2;
    let (goal, trap) = (side * side, side * side + 1);
    let mut b = LcmdpBuilder::new(n, &["risk", "length"]);
    for s in 0..side * side - 1 {
        let (r, c) = (s / side, s % side);
        for (dr, dc, name) in [(0i64, 1i64, "right"), (1, 0, "down"), (0, -1, "left"), (-1, 0, "up")] {
            let (nr, nc) = (r as i64 + dr, c as i64 + dc);
            if nr < 0 || nc < 0 || nr >= side as i64 || nc >= side as i64 {
                continue;
            }
            let t = nr as usize * side + nc as usize;
            let t = if t == side * side - 1 { goal } else { t };
            let fail = if (r as f64 - side as f64 / 2.0).abs() < 3.0 { 0.3 } else { 0.05 };
            let mut succ =
                vec![(StateId::new(s), fail * 0.8), (StateId::new(t), 1.0 - fail), (StateId::new(trap), fail * 0.2)];
            succ.sort_by_key(|x| x.0);
            b.add_choice(StateId::new(s), name, &succ, &[fail, 1.0]);
        }
    }
    // The bottom-right cell is replaced by the goal; give it a dummy loop so that the model stays valid.
    b.add_choice(StateId::new(side * side - 1), "stay", &[(StateId::new(goal), 1.0)], &[0.0, 0.0]);
    b.set_goal(StateId::new(goal)).set_goal(StateId::new(trap)).set_initial(&[(StateId::new(0), 1.0)]);
    b.build().unwrap()
}

/// Writes `$LP_SOLVER_EXPORT_DIR/<case>/{lp.mps, report.json}` (default `/tmp/lp-solver-mps-check`) for a
/// 20 x 20 grid with a length bound and a reach bound, for `scripts/check_lp_with_highs.py`: cases `feasible`
/// (min risk, length <= 60, P(goal) >= 0.4), `infeasible` (length <= 12: reaching the goal w.p. 0.4 takes at
/// least 0.4 * 38 moves),
/// `maximize` (max length subject to risk <= 4 and P(goal) >= 0.4). Run with
/// `cargo test -p lp-solver export_for_highs -- --ignored --nocapture`.
#[test]
#[ignore = "writes files for scripts/check_lp_with_highs.py"]
fn export_for_highs() {
    let m = grid(20);
    let goal = 400;
    let target: Vec<bool> = (0..m.num_states()).map(|s| s == goal).collect();
    let root = std::path::PathBuf::from(
        std::env::var("LP_SOLVER_EXPORT_DIR").unwrap_or_else(|_| "/tmp/lp-solver-mps-check".into()),
    );
    for (case, objective, sense, bound, max) in [
        ("feasible", CostId::new(0), Sense::Minimize, CostId::new(1), 60.0),
        ("infeasible", CostId::new(0), Sense::Minimize, CostId::new(1), 12.0),
        ("maximize", CostId::new(1), Sense::Maximize, CostId::new(0), 4.0),
    ] {
        let mut p = LpProblem::new(&m, objective);
        p.sense = sense;
        p.bounds.push(CostBound { cost: bound, max });
        p.reach.push(ReachBound { name: "reach goal".into(), target: &target, min_probability: 0.4 });
        let sol = solve(&p, &LpSettings::default()).unwrap();
        let dir = root.join(case);
        std::fs::create_dir_all(&dir).unwrap();
        let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("lp.mps")).unwrap());
        let info = write_mps(&p, &mut f).unwrap();
        std::io::Write::flush(&mut f).unwrap();
        let status = match sol.status {
            LpStatus::Optimal => "optimal",
            LpStatus::Infeasible => "infeasible",
            LpStatus::Unbounded => "unbounded",
            _ => "numerical_error",
        };
        let objective = if sol.objective.is_finite() { format!("{:?}", sol.objective) } else { "null".into() };
        let report = format!("{{\"lp\": {{\"status\": \"{status}\", \"objective\": {objective}}}}}\n");
        std::fs::write(dir.join("report.json"), report).unwrap();
        eprintln!("{}: {info:?}, status {status}, objective {objective}", dir.display());
    }
}
