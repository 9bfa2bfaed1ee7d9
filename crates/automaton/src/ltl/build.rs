//! LTLf -> DFA by formula progression.
//!
//! The formula is put in negation normal form and hash-consed into an arena of nodes (`u32` ids, shared
//! subformulas stored once). A DFA state is a canonical DNF over *obligation atoms* `Xs(ψ)` ("there is a next
//! position and ψ holds there") and `Xw(ψ)` ("at the end, or ψ holds at the next position"); an atom is the
//! `u32` `2 * node + strong`. Reading a letter replaces every atom by the expansion of its formula at that
//! letter:
//! - `exp(F ψ) = exp(ψ) ∨ Xs(F ψ)`, `exp(G ψ) = exp(ψ) ∧ Xw(G ψ)`;
//! - `exp(φ U ψ) = exp(ψ) ∨ (exp(φ) ∧ Xs(φ U ψ))`, `exp(φ R ψ) = exp(ψ) ∧ (exp(φ) ∨ Xw(φ R ψ))`;
//! - `exp(φ W ψ) = exp(ψ) ∨ (exp(φ) ∧ Xw(φ W ψ))`, `exp(φ M ψ) = exp(ψ) ∧ (exp(φ) ∨ Xs(φ M ψ))`;
//! - `exp(X ψ) = Xs(ψ)`, `exp(WeakNext ψ) = Xw(ψ)`, literals evaluate on the letter.
//!
//! The initial state is `{{Xs(φ)}}` (φ must hold at a first position); a state accepts the word read so far
//! iff some clause has no `Xs` atom (the `Xw` atoms are true at the end); the empty DNF is the dead state.
//! Atoms range over a finite set, so exploration terminates; it is capped all the same.

use std::collections::HashMap;

use super::Ltl;

/// The most states the unminimised automaton of an LTL formula may have. A formula that needs more (such as a
/// coverage task over 20 regions, with 2^20 states) is an [`Error::Build`](crate::Error::Build).
pub const LTL_STATE_LIMIT: usize = 1 << 16;

/// The most clauses one DFA state (a DNF) may have.
const CLAUSE_LIMIT: usize = 1 << 12;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Node {
    True,
    False,
    /// Proposition index (into the formula's sorted propositions) and polarity (`true` = positive).
    Lit(u32, bool),
    And(u32, u32),
    Or(u32, u32),
    Xs(u32),
    Xw(u32),
    F(u32),
    G(u32),
    U(u32, u32),
    R(u32, u32),
    W(u32, u32),
    M(u32, u32),
}

const TRUE: u32 = 0;
const FALSE: u32 = 1;
/// `Xw(true)`: always true, never kept in a clause.
const XW_TRUE: u32 = 2 * TRUE;
/// `Xs(true)`: "there is a next position".
const XS_TRUE: u32 = 2 * TRUE + 1;
/// `Xw(false)`: "there is no next position".
const XW_FALSE: u32 = 2 * FALSE;
/// `Xs(false)`: never true.
const XS_FALSE: u32 = 2 * FALSE + 1;

/// A disjunction of clauses; a clause is a sorted conjunction of atoms. `[]` is false, `[[]]` true.
type Dnf = Vec<Vec<u32>>;

/// The formula's nodes, hash-consed, with constant folding.
struct Arena {
    nodes: Vec<Node>,
    ids: HashMap<Node, u32>,
}

impl Arena {
    fn new() -> Self {
        let mut arena = Arena { nodes: Vec::new(), ids: HashMap::new() };
        arena.intern(Node::True);
        arena.intern(Node::False);
        arena
    }

    fn intern(&mut self, node: Node) -> u32 {
        let node = match node {
            Node::And(a, b) if a == FALSE || b == FALSE => return FALSE,
            Node::And(a, b) if a == TRUE || a == b => return b,
            Node::And(a, TRUE) => return a,
            Node::Or(a, b) if a == TRUE || b == TRUE => return TRUE,
            Node::Or(a, b) if a == FALSE || a == b => return b,
            Node::Or(a, FALSE) => return a,
            Node::And(a, b) => Node::And(a.min(b), a.max(b)),
            Node::Or(a, b) => Node::Or(a.min(b), a.max(b)),
            Node::F(a) | Node::G(a) | Node::Xw(a) if a == TRUE => return TRUE,
            Node::F(a) | Node::G(a) | Node::Xs(a) if a == FALSE => return FALSE,
            // φ U true = φ R true = φ W true = true; φ U false = φ R false = φ M false = false.
            Node::U(_, b) | Node::R(_, b) if b == TRUE || b == FALSE => return b,
            Node::W(_, TRUE) => return TRUE,
            Node::M(_, FALSE) => return FALSE,
            other => other,
        };
        if let Some(&id) = self.ids.get(&node) {
            return id;
        }
        let id = self.nodes.len() as u32;
        self.nodes.push(node);
        self.ids.insert(node, id);
        id
    }

    /// Interns a formula in negation normal form; `props` are the formula's propositions, sorted.
    fn add(&mut self, f: &Ltl, props: &[String]) -> u32 {
        let lit = |p: &str| props.binary_search_by(|q| q.as_str().cmp(p)).expect("proposition of the formula") as u32;
        let node = match f {
            Ltl::True => Node::True,
            Ltl::False => Node::False,
            Ltl::Prop(p) => Node::Lit(lit(p), true),
            Ltl::Not(a) => match &**a {
                Ltl::Prop(p) => Node::Lit(lit(p), false),
                _ => unreachable!("negation normal form negates only propositions"),
            },
            Ltl::And(a, b) => Node::And(self.add(a, props), self.add(b, props)),
            Ltl::Or(a, b) => Node::Or(self.add(a, props), self.add(b, props)),
            Ltl::Implies(..) => unreachable!("negation normal form has no implication"),
            Ltl::Next(a) => Node::Xs(self.add(a, props)),
            Ltl::WeakNext(a) => Node::Xw(self.add(a, props)),
            Ltl::Eventually(a) => Node::F(self.add(a, props)),
            Ltl::Always(a) => Node::G(self.add(a, props)),
            Ltl::Until(a, b) => Node::U(self.add(a, props), self.add(b, props)),
            Ltl::Release(a, b) => Node::R(self.add(a, props), self.add(b, props)),
            Ltl::WeakUntil(a, b) => Node::W(self.add(a, props), self.add(b, props)),
            Ltl::StrongRelease(a, b) => Node::M(self.add(a, props), self.add(b, props)),
        };
        self.intern(node)
    }
}

/// Simplifies a clause: sorted, no duplicates, `Xw(ψ)` dropped beside `Xs(ψ)`, `Xw(true)` dropped,
/// `Xs(true)` dropped beside another `Xs` atom. `None` if the clause is false (`Xs(false)`, or `Xw(false)`
/// beside an `Xs` atom).
fn clause(mut c: Vec<u32>) -> Option<Vec<u32>> {
    c.sort_unstable();
    c.dedup();
    c.retain(|&a| a != XW_TRUE);
    let strong = c.iter().filter(|&&a| a & 1 == 1).count();
    if c.binary_search(&XS_FALSE).is_ok() || (strong > 0 && c.binary_search(&XW_FALSE).is_ok()) {
        return None;
    }
    let has = |c: &[u32], a: u32| c.binary_search(&a).is_ok();
    let keep: Vec<u32> =
        c.iter().copied().filter(|&a| if a & 1 == 0 { !has(&c, a | 1) } else { a != XS_TRUE || strong == 1 }).collect();
    Some(keep)
}

/// Whether clause `k` is implied by clause `c` (so `k ∨ c = k`).
fn subsumes(k: &[u32], c: &[u32]) -> bool {
    let has = |a: u32| c.binary_search(&a).is_ok();
    k.iter().all(|&a| has(a) || (a & 1 == 0 && has(a | 1)) || (a == XS_TRUE && c.iter().any(|&b| b & 1 == 1)))
}

/// The canonical form of a disjunction: simplified clauses, sorted (shortest first), without subsumed ones.
fn canonical(clauses: Vec<Vec<u32>>) -> Dnf {
    let mut cs: Vec<Vec<u32>> = clauses.into_iter().filter_map(clause).collect();
    cs.sort_unstable_by(|a, b| a.len().cmp(&b.len()).then_with(|| a.cmp(b)));
    cs.dedup();
    let mut out: Dnf = Vec::with_capacity(cs.len());
    for c in cs {
        if !out.iter().any(|k| subsumes(k, &c)) {
            out.push(c);
        }
    }
    out
}

/// Why exploration stopped early.
pub(crate) enum Overflow {
    /// More than [`LTL_STATE_LIMIT`] states.
    States,
    /// A state with more than `CLAUSE_LIMIT` clauses.
    Clauses,
}

impl Overflow {
    pub(crate) fn message(&self) -> String {
        match self {
            Overflow::States => {
                format!("the automaton exceeds {LTL_STATE_LIMIT} states before minimisation (LTL_STATE_LIMIT)")
            }
            Overflow::Clauses => format!("a state of the automaton needs more than {CLAUSE_LIMIT} clauses"),
        }
    }
}

fn and(x: &Dnf, y: &Dnf) -> Result<Dnf, Overflow> {
    if x.len().saturating_mul(y.len()) > CLAUSE_LIMIT * 4 {
        return Err(Overflow::Clauses);
    }
    let mut out = Vec::with_capacity(x.len() * y.len());
    for a in x {
        for b in y {
            out.push([&a[..], &b[..]].concat());
        }
    }
    limit(canonical(out))
}

fn or(mut x: Dnf, y: Dnf) -> Result<Dnf, Overflow> {
    x.extend(y);
    limit(canonical(x))
}

fn limit(d: Dnf) -> Result<Dnf, Overflow> {
    if d.len() > CLAUSE_LIMIT { Err(Overflow::Clauses) } else { Ok(d) }
}

/// Expansion of node formulas at one letter (a bitset over the formula's propositions), memoised.
struct Expander<'a> {
    arena: &'a Arena,
    memo: HashMap<(u32, u32), Dnf>,
}

impl Expander<'_> {
    fn expand(&mut self, id: u32, letter: u32, val: &[u64]) -> Result<Dnf, Overflow> {
        if let Some(d) = self.memo.get(&(id, letter)) {
            return Ok(d.clone());
        }
        let atom = |node: u32, strong: bool| -> Dnf { canonical(vec![vec![2 * node + strong as u32]]) };
        let d = match self.arena.nodes[id as usize] {
            Node::True => vec![vec![]],
            Node::False => vec![],
            Node::Lit(p, positive) => {
                let set = val[(p / 64) as usize] >> (p % 64) & 1 == 1;
                if set == positive { vec![vec![]] } else { vec![] }
            }
            Node::And(a, b) => and(&self.expand(a, letter, val)?, &self.expand(b, letter, val)?)?,
            Node::Or(a, b) => or(self.expand(a, letter, val)?, self.expand(b, letter, val)?)?,
            Node::Xs(a) => atom(a, true),
            Node::Xw(a) => atom(a, false),
            Node::F(a) => or(self.expand(a, letter, val)?, atom(id, true))?,
            Node::G(a) => and(&self.expand(a, letter, val)?, &atom(id, false))?,
            Node::U(a, b) => {
                let stay = and(&self.expand(a, letter, val)?, &atom(id, true))?;
                or(self.expand(b, letter, val)?, stay)?
            }
            Node::W(a, b) => {
                let stay = and(&self.expand(a, letter, val)?, &atom(id, false))?;
                or(self.expand(b, letter, val)?, stay)?
            }
            Node::R(a, b) => {
                let stop = or(self.expand(a, letter, val)?, atom(id, false))?;
                and(&self.expand(b, letter, val)?, &stop)?
            }
            Node::M(a, b) => {
                let stop = or(self.expand(a, letter, val)?, atom(id, true))?;
                and(&self.expand(b, letter, val)?, &stop)?
            }
        };
        self.memo.insert((id, letter), d.clone());
        Ok(d)
    }

    /// The state reached from `state` by reading the letter.
    fn step(&mut self, state: &Dnf, letter: u32, val: &[u64]) -> Result<Dnf, Overflow> {
        let mut out = Vec::new();
        for c in state {
            let mut acc: Dnf = vec![vec![]];
            for &a in c {
                acc = and(&acc, &self.expand(a / 2, letter, val)?)?;
                if acc.is_empty() {
                    break;
                }
            }
            out.extend(acc);
        }
        limit(canonical(out))
    }
}

/// Explores the automaton of `formula` over `letters` distinct valuations (bitsets over `props`, the formula's
/// sorted propositions). Returns the table over those letters (`delta[q * k + c]`, state 0 the initial one) and
/// the accepting flags.
pub(crate) fn explore(
    formula: &Ltl,
    props: &[String],
    letters: &[Vec<u64>],
) -> Result<(Vec<u32>, Vec<bool>), Overflow> {
    let mut arena = Arena::new();
    let root = arena.add(&formula.nnf(), props);
    let mut ex = Expander { arena: &arena, memo: HashMap::new() };
    let initial = canonical(vec![vec![2 * root + 1]]);
    let mut index: HashMap<Dnf, u32> = HashMap::from([(initial.clone(), 0)]);
    let mut states = vec![initial];
    let mut delta = Vec::new();
    let mut accepting = Vec::new();
    let mut next = 0;
    while next < states.len() {
        let q = states[next].clone();
        next += 1;
        accepting.push(q.iter().any(|c| c.iter().all(|&a| a & 1 == 0)));
        for (c, val) in letters.iter().enumerate() {
            let t = ex.step(&q, c as u32, val)?;
            let id = match index.get(&t) {
                Some(&id) => id,
                None => {
                    if states.len() >= LTL_STATE_LIMIT {
                        return Err(Overflow::States);
                    }
                    let id = states.len() as u32;
                    index.insert(t.clone(), id);
                    states.push(t);
                    id
                }
            };
            delta.push(id);
        }
    }
    Ok((delta, accepting))
}
