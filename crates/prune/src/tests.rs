//! Tests of pruning, the graph functions and the absorbing check.

use super::*;
use lcmdp::LcmdpBuilder;
use petgraph::visit::IntoNeighbors;
use std::collections::VecDeque;

/// 0 --a--> {1: 0.5, 2: 0.5}, 0 --b--> 3 (goal); 1 -> 3; 2 -> 2 (trap loop). State 4 unreachable -> 3.
/// By hand: 2 cannot reach the goal, so choice `a` (which reaches 2) is dropped; then 1 is unreachable.
/// Exact pruning keeps {0, 3} and the single choice `b`. Rounds: 1 drops `a`, `loop` and 4's `go`; 2 finds
/// state 1 unreachable and drops its `go`; 3 changes nothing.
#[test]
fn exact_fixpoint_by_hand() {
    let mut b = LcmdpBuilder::new(5, &["c"]);
    b.add_choice(StateId::new(0), "a", &[(StateId::new(1), 0.5), (StateId::new(2), 0.5)], &[1.0]);
    b.add_choice(StateId::new(0), "b", &[(StateId::new(3), 1.0)], &[5.0]);
    b.add_choice(StateId::new(1), "go", &[(StateId::new(3), 1.0)], &[1.0]);
    b.add_choice(StateId::new(2), "loop", &[(StateId::new(2), 1.0)], &[0.0]);
    b.add_choice(StateId::new(4), "go", &[(StateId::new(3), 1.0)], &[0.0]);
    b.set_goal(StateId::new(3)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let p = prune(&m, None, PruneMode::Exact);
    assert_eq!(p.keep_state, vec![true, false, false, true, false]);
    assert_eq!(p.keep_choice, vec![false, true, false, false, false]);
    assert_eq!(p.stats.rounds, 3);
    assert_eq!(p.stats.transient_after, 1);
    // The paper's rule keeps state 1 (reachable, reaches the goal, which accepts) and all of 0's choices.
    let paper = prune(&m, None, PruneMode::Paper);
    assert_eq!(paper.keep_state, vec![true, true, false, true, false]);
    assert_eq!(paper.keep_choice, vec![true, true, true, false, false]);
    let none = prune(&m, None, PruneMode::None);
    assert_eq!(none.stats.variables_after, 5);
}

/// The paper's rule also drops states that cannot reach an accepting goal state.
#[test]
fn paper_rule_uses_acceptance() {
    let mut b = LcmdpBuilder::new(3, &["c"]);
    b.add_choice(StateId::new(0), "good", &[(StateId::new(1), 1.0)], &[1.0]);
    b.add_choice(StateId::new(0), "bad", &[(StateId::new(2), 1.0)], &[1.0]);
    b.set_goal(StateId::new(1)).set_goal(StateId::new(2)).set_initial(&[(StateId::new(0), 1.0)]);
    let m = b.build().unwrap();
    let acc = vec![false, true, false];
    let p = prune(&m, Some(&[&acc]), PruneMode::Paper);
    assert_eq!(p.keep_state, vec![true, true, false]);
    // Exact keeps both choices: the non-accepting goal is still a legal place to end.
    let e = prune(&m, Some(&[&acc]), PruneMode::Exact);
    assert_eq!(e.keep_choice, vec![true, true]);
}

/// A random model of `n` states from the shared generator: 1-3 choices per transient state, 1-3 successors
/// each (mostly among the next 30 states), one probability in eight zero, ~3% goals, and ~2.5% trap states
/// that only loop, so that exact pruning needs several rounds (a choice that can fall into a trap goes, then
/// states left without choices, then the choices into those, ...).
fn random_model(seed: u64, n: usize) -> Lcmdp {
    let options = testkit::ModelOptions {
        states: n..=n,
        goals: testkit::Goals::Random(0.03),
        traps: 0.025,
        choices: 1..=3,
        successors: 1..=3,
        weights: 1.0..=1.0,
        zero_probability: 0.125,
        local_window: 30,
        local_share: 0.8,
        goal_share: 0.05..=0.3,
        costs: vec![testkit::CostSpec::new("c", 1.0..=1.0)],
        labels: testkit::LabelMode::None,
        actions: vec!["go".into()],
        initial: testkit::Initial { states: 2..=2, on_goals: false, uniform: true },
    };
    testkit::random_model(seed, &options)
}

/// The exact rule written out plainly (queue-based forward search, backward fixpoint by repeated sweeps
/// over all choices), as an independent reference.
fn exact_reference(m: &Lcmdp) -> (Vec<bool>, Vec<bool>, usize) {
    let n = m.num_states();
    let mut keep_choice = vec![true; m.num_choices()];
    let mut rounds = 0;
    loop {
        rounds += 1;
        let mut reach = vec![false; n];
        let mut queue: VecDeque<usize> = VecDeque::new();
        for &(s, _) in m.initial() {
            if !std::mem::replace(&mut reach[s.as_usize()], true) {
                queue.push_back(s.as_usize());
            }
        }
        while let Some(s) = queue.pop_front() {
            for c in m.choice_range(StateId::new(s)).filter(|&c| keep_choice[c]) {
                let (ts, ps) = m.successors(ChoiceId::new(c));
                for (&t, &p) in ts.iter().zip(ps) {
                    if p > 0.0 && !std::mem::replace(&mut reach[t as usize], true) {
                        queue.push_back(t as usize);
                    }
                }
            }
        }
        let mut live: Vec<bool> = m.goal_mask().to_vec();
        let mut grew = true;
        while grew {
            grew = false;
            for s in 0..n {
                let reaches = m.choice_range(StateId::new(s)).filter(|&c| keep_choice[c]).any(|c| {
                    let (ts, ps) = m.successors(ChoiceId::new(c));
                    ts.iter().zip(ps).any(|(&t, &p)| p > 0.0 && live[t as usize])
                });
                if !live[s] && reaches {
                    live[s] = true;
                    grew = true;
                }
            }
        }
        let keep: Vec<bool> = (0..n).map(|s| reach[s] && live[s]).collect();
        let mut changed = false;
        for s in 0..n {
            for c in m.choice_range(StateId::new(s)) {
                let (ts, ps) = m.successors(ChoiceId::new(c));
                if keep_choice[c] && !(keep[s] && ts.iter().zip(ps).all(|(&t, &p)| p == 0.0 || keep[t as usize])) {
                    keep_choice[c] = false;
                    changed = true;
                }
            }
        }
        if !changed {
            return (keep, keep_choice, rounds);
        }
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

/// Exact pruning agrees with the plain reference, and every mode gives identical masks and stats on 1, 2
/// and 3 threads.
#[test]
fn parallel_pruning_matches_the_reference_on_any_thread_count() {
    let mut multi_round = 0;
    for seed in 1..=8 {
        let m = random_model(seed, 3000);
        let (keep, keep_choice, rounds) = exact_reference(&m);
        let acc: Vec<bool> = (0..m.num_states()).map(|s| m.is_goal(StateId::new(s)) && s % 2 == 0).collect();
        let runs: Vec<[Pruned; 3]> = [1, 2, 3]
            .into_iter()
            .map(|t| {
                pool(t).install(|| {
                    [PruneMode::Exact, PruneMode::Paper, PruneMode::None].map(|mode| prune(&m, Some(&[&acc]), mode))
                })
            })
            .collect();
        assert_eq!(runs[0][0].keep_state, keep, "seed {seed}");
        assert_eq!(runs[0][0].keep_choice, keep_choice, "seed {seed}");
        assert_eq!(runs[0][0].stats.rounds, rounds, "seed {seed}");
        assert!(keep.iter().any(|&k| k) && keep.iter().any(|&k| !k), "seed {seed}: a non-trivial pruning");
        multi_round += usize::from(rounds > 2);
        assert_eq!(runs[0], runs[1], "seed {seed}: 1 vs 2 threads");
        assert_eq!(runs[0], runs[2], "seed {seed}: 1 vs 3 threads");
    }
    assert!(multi_round > 0, "some model needs more than two rounds");
}

/// `almost_sure` against the textbook `Prob1E` (Baier & Katoen, Algorithm 46), written independently:
/// `U` = all states; repeat { `R` = the states that reach `target` through choices whose successors all lie
/// in `U` (backward search); `U = R` } until `U` is stable. The initial states are kept exactly when they
/// lie in `U`; every kept choice stays in `U`.
#[test]
fn almost_sure_matches_textbook_prob1e() {
    let mut sure_some = 0;
    for seed in 0..60 {
        let m = random_model(seed, 40 + seed as usize % 50);
        let n = m.num_states();
        // Target: every other goal state.
        let target: Vec<bool> = (0..n).map(|s| m.is_goal(StateId::new(s)) && s % 2 == 0).collect();
        let mut u = vec![true; n];
        loop {
            let mut r: Vec<bool> = target.clone();
            let mut changed = true;
            while changed {
                changed = false;
                for s in 0..n {
                    if r[s] || !u[s] || m.is_goal(StateId::new(s)) {
                        continue;
                    }
                    let ok = m.choice_range(StateId::new(s)).any(|c| {
                        let (ts, ps) = m.successors(ChoiceId::new(c));
                        let stays = ts.iter().zip(ps).all(|(&t, &p)| p == 0.0 || u[t as usize]);
                        stays && ts.iter().zip(ps).any(|(&t, &p)| p > 0.0 && r[t as usize])
                    });
                    if ok {
                        r[s] = true;
                        changed = true;
                    }
                }
            }
            if r == u {
                break;
            }
            u = r;
        }
        let sure = almost_sure(&m, &target);
        let expected = m.initial().iter().all(|(s, _)| u[s.as_usize()]);
        assert_eq!(sure.keeps_initial(&m), expected, "seed {seed}");
        sure_some += usize::from(expected);
        for (s, (&kept, &inside)) in sure.keep_state.iter().zip(&u).enumerate() {
            assert!(!kept || inside, "seed {seed}: state {s} kept outside Prob1E");
        }
    }
    // Both outcomes occur among the seeds (the test would be vacuous otherwise).
    assert!(sure_some > 0 && sure_some < 60, "{sure_some} of 60 seeds reach the target surely");
}

/// The successors of `s` through the kept choices, as the plain loops the old searches ran.
fn successors(m: &Lcmdp, s: usize, keep: &[bool]) -> Vec<usize> {
    let mut out = Vec::new();
    for c in m.choice_range(StateId::new(s)).filter(|&c| keep[c]) {
        let (ts, ps) = m.successors(ChoiceId::new(c));
        out.extend(ts.iter().zip(ps).filter(|&(_, &p)| p > 0.0).map(|(&t, _)| t as usize));
    }
    out
}

/// The breadth-first search backward that `lp_solver::ssp::backward_reach` ran (predecessor lists in the
/// order of the edges, FIFO from the seeds in increasing order): the order of the non-seeds and the mask.
fn backward_reference(m: &Lcmdp, seed: &[bool], keep: &[bool]) -> (Vec<u32>, Vec<bool>) {
    let n = m.num_states();
    let mut pred: Vec<Vec<u32>> = vec![Vec::new(); n];
    for s in 0..n {
        for t in successors(m, s, keep) {
            pred[t].push(s as u32);
        }
    }
    let mut reached = seed.to_vec();
    let mut frontier: Vec<u32> = (0..n as u32).filter(|&s| reached[s as usize]).collect();
    let seeds = frontier.len();
    let mut head = 0;
    while head < frontier.len() {
        let t = frontier[head] as usize;
        head += 1;
        for &s in &pred[t] {
            if !std::mem::replace(&mut reached[s as usize], true) {
                frontier.push(s);
            }
        }
    }
    frontier.drain(..seeds);
    (frontier, reached)
}

/// Forward and backward reachability through a choice filter agree with plain searches, and the backward
/// order is the old breadth-first order exactly, on 1, 2 and 3 threads.
#[test]
fn reachability_matches_plain_searches_on_any_thread_count() {
    for seed in 1..=6 {
        let m = random_model(seed, 2500);
        let n = m.num_states();
        let keep: Vec<bool> = (0..m.num_choices()).map(|c| (c * 7 + seed as usize) % 5 != 0).collect();
        let seeds: Vec<bool> = (0..n).map(|s| m.is_goal(StateId::new(s)) || s % 97 == 3).collect();
        let mut forward = vec![false; n];
        let mut stack: Vec<usize> = m.initial().iter().map(|(s, _)| s.as_usize()).collect();
        stack.iter().for_each(|&s| forward[s] = true);
        while let Some(s) = stack.pop() {
            for t in successors(&m, s, &keep) {
                if !std::mem::replace(&mut forward[t], true) {
                    stack.push(t);
                }
            }
        }
        let (order, backward) = backward_reference(&m, &seeds, &keep);
        assert!(order.len() > 10 && forward.iter().any(|&r| !r), "seed {seed}: a non-trivial search");
        for threads in [1, 2, 3] {
            pool(threads).install(|| {
                let graph = Csr::of(&m);
                let reverse = Reverse::new(graph);
                let starts = m.initial().iter().map(|(s, _)| s.as_u32());
                assert_eq!(forward_reach(graph, starts, |c| keep[c]), forward, "seed {seed}, {threads} threads");
                assert_eq!(backward_reach(&reverse, |s| seeds[s], |c| keep[c]), backward, "seed {seed}");
                assert_eq!(backward_order(&reverse, |s| seeds[s], |c| keep[c]), (order.clone(), backward.clone()));
            });
        }
    }
}

/// The reverse graph lists, for every state, the kept choices into it in increasing order with their states
/// (checked against a direct scan), whatever the number of threads; so does the petgraph view.
#[test]
fn reverse_graphs_match_a_direct_scan() {
    let m = random_model(99, 2000);
    let keep: Vec<bool> = (0..m.num_choices()).map(|c| c % 3 != 0).collect();
    let mut into: Vec<Vec<u32>> = vec![Vec::new(); m.num_states()];
    let mut from: Vec<Vec<u32>> = vec![Vec::new(); m.num_states()];
    for s in 0..m.num_states() {
        for c in m.choice_range(StateId::new(s)) {
            let (ts, ps) = m.successors(ChoiceId::new(c));
            for (&t, &p) in ts.iter().zip(ps) {
                if p > 0.0 {
                    into[t as usize].push(c as u32);
                    if keep[c] {
                        from[t as usize].push(s as u32);
                    }
                }
            }
        }
    }
    for threads in [1, 2, 3] {
        let (view, reverse) = pool(threads).install(|| (ReverseView::new(&m, &keep), Reverse::new(Csr::of(&m))));
        for t in 0..m.num_states() {
            assert_eq!(&(&view).neighbors(t as u32).collect::<Vec<_>>(), &from[t], "state {t}, {threads} threads");
            assert_eq!(reverse.incoming(t), &into[t][..], "state {t}, {threads} threads");
        }
        for c in 0..m.num_choices() {
            assert_eq!(reverse.node(c), m.state_of(ChoiceId::new(c)).as_u32());
        }
    }
}

/// Components against mutual reachability (one search from every node) on small random models through a
/// filter, and on the arrays of an SSP-like graph whose targets past the last node are not nodes.
#[test]
fn scc_is_mutual_reachability() {
    let mut nontrivial = 0;
    for seed in 0..40 {
        let m = random_model(seed, 30 + seed as usize);
        let n = m.num_states();
        let keep: Vec<bool> = (0..m.num_choices()).map(|c| (c + seed as usize) % 4 != 0).collect();
        let comp = scc(Csr::of(&m), |c| keep[c]);
        let reach: Vec<Vec<bool>> = (0..n).map(|s| forward_reach(Csr::of(&m), [s as u32], |c| keep[c])).collect();
        for a in 0..n {
            for b in 0..n {
                assert_eq!(comp[a] == comp[b], reach[a][b] && reach[b][a], "seed {seed}: states {a} and {b}");
            }
            nontrivial += usize::from(a != 0 && comp[a] == comp[a - 1]);
        }
    }
    assert!(nontrivial > 0, "some component has two states");
    // Node 0 -> {1, 3 (outside)}, node 1 -> {0}, node 2 -> {3 (outside)}: the edges into 3 are ignored.
    let (groups, rows, cols) = ([0u32, 1, 2, 3], [0u32, 2, 3, 4], [1u32, 3, 0, 3]);
    let graph = Csr::new(&groups, &rows, &cols, None);
    let comp = scc(graph, |_| true);
    assert!(comp[0] == comp[1] && comp[2] != comp[0]);
    assert_eq!(forward_reach(graph, [2], |_| true), [false, false, true]);
    assert_eq!(backward_reach(&Reverse::new(graph), |t| t == 0, |_| true), [true, true, false]);
}

/// A cycle through a million nodes is one component, found without recursion (a recursive Tarjan would
/// overflow a test thread's stack here).
#[test]
fn scc_of_a_long_cycle_does_not_recurse() {
    let n = 1_000_000u32;
    let groups: Vec<u32> = (0..=n).collect();
    let cols: Vec<u32> = (0..n).map(|i| (i + 1) % n).collect();
    let comp = scc(Csr::new(&groups, &groups, &cols, None), |_| true);
    assert!(comp.iter().all(|&k| k == comp[0]));
    let comp = scc(Csr::new(&groups, &groups, &cols, None), |c| c != n as usize - 1);
    assert_eq!(comp.iter().collect::<std::collections::HashSet<_>>().len(), n as usize);
}

/// The absorbing check on hand models: absorbing (a trap that a policy can avoid), and not absorbing with the
/// witness written out.
#[test]
fn check_absorbing_by_hand() {
    let s = StateId::new;
    // 0 -go-> goal 1; 0 -trap-> 2, which loops: a policy that always goes reaches the goal.
    let mut b = LcmdpBuilder::new(3, &["c"]);
    b.add_choice(s(0), "go", &[(s(1), 1.0)], &[1.0]).add_choice(s(0), "trap", &[(s(2), 1.0)], &[1.0]);
    b.add_choice(s(2), "loop", &[(s(2), 1.0)], &[1.0]);
    b.set_goal(s(1)).set_initial(&[(s(0), 1.0)]);
    assert_eq!(check_absorbing(&b.build().unwrap()), Ok(()));

    // 0 -a-> {goal 1: 1/2, 2: 1/2}, 0 -b-> 3; 2 <-> 4 (a cycle without a goal), 3 loops, 6 -> 5 -> goal 1
    // and 7 loops, both unreachable; 8 -> goal 1 from the second initial state. Every policy of 0 gets stuck
    // with positive probability: the witness is {2, 3, 4} (not 5, 6, 7: unreachable; not 8: it reaches a goal).
    let mut b = LcmdpBuilder::new(9, &["c"]);
    b.add_choice(s(0), "a", &[(s(1), 0.5), (s(2), 0.5)], &[1.0]).add_choice(s(0), "b", &[(s(3), 1.0)], &[1.0]);
    b.add_choice(s(2), "on", &[(s(4), 1.0)], &[1.0]).add_choice(s(3), "loop", &[(s(3), 1.0)], &[1.0]);
    b.add_choice(s(4), "back", &[(s(2), 1.0)], &[1.0]).add_choice(s(5), "go", &[(s(1), 1.0)], &[1.0]);
    b.add_choice(s(6), "go", &[(s(5), 1.0)], &[1.0]).add_choice(s(7), "loop", &[(s(7), 1.0)], &[1.0]);
    b.add_choice(s(8), "go", &[(s(1), 1.0)], &[1.0]);
    b.set_goal(s(1)).set_initial(&[(s(0), 0.5), (s(8), 0.5)]);
    b.add_label(s(2), "B").add_label(s(2), "pit").add_label(s(3), "C");
    let err = check_absorbing(&b.build().unwrap()).unwrap_err();
    assert_eq!(err, Error::NotAbsorbing { stuck: vec![s(2), s(3), s(4)], labels: vec!["B".into(), "pit".into()] });
    assert_eq!(
        err.to_string(),
        "no policy reaches a goal state with probability 1: every policy reaches, with positive probability, states \
         from which no goal state is reachable (e.g. state 2, labels B pit; 3 such states); make such states goals or \
         give them a way out"
    );
}

/// The check against the planner's former `check_absorbing` (planner/src/pipeline.rs), written out as it was,
/// on random models with traps.
#[test]
fn check_absorbing_matches_the_planner_s_former_check() {
    let mut failed = 0;
    for seed in 0..40 {
        let m = random_model(seed, 40 + seed as usize);
        let n = m.num_states();
        let goals: Vec<bool> = (0..n).map(|s| m.is_goal(StateId::new(s))).collect();
        let expected = if almost_sure(&m, &goals).keeps_initial(&m) {
            None
        } else {
            let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
            for s in 0..n {
                for t in successors(&m, s, &vec![true; m.num_choices()]) {
                    preds[t].push(s as u32);
                }
            }
            let mut live = goals.clone();
            let mut stack: Vec<usize> = (0..n).filter(|&s| goals[s]).collect();
            while let Some(t) = stack.pop() {
                for &s in &preds[t] {
                    if !std::mem::replace(&mut live[s as usize], true) {
                        stack.push(s as usize);
                    }
                }
            }
            let mut seen = vec![false; n];
            let mut stack: Vec<usize> = m.initial().iter().map(|(s, _)| s.as_usize()).collect();
            stack.iter().for_each(|&s| seen[s] = true);
            let mut stuck = Vec::new();
            while let Some(s) = stack.pop() {
                if !live[s] {
                    stuck.push(s);
                }
                for t in successors(&m, s, &vec![true; m.num_choices()]) {
                    if !std::mem::replace(&mut seen[t], true) {
                        stack.push(t);
                    }
                }
            }
            stuck.sort_unstable();
            Some(stuck.into_iter().map(StateId::new).collect::<Vec<_>>())
        };
        match (check_absorbing(&m), expected) {
            (Ok(()), None) => {}
            (Err(Error::NotAbsorbing { stuck, .. }), Some(e)) => {
                assert!(!e.is_empty(), "seed {seed}: a witness exists");
                assert_eq!(stuck, e, "seed {seed}");
                failed += 1;
            }
            (got, e) => panic!("seed {seed}: got {got:?}, expected {e:?}"),
        }
    }
    assert!(failed > 0 && failed < 40, "{failed} of 40 models are not absorbing");
}
