//! Stationary randomized policies, and the fallback policy that walks toward the goal.

use crate::{ChoiceId, Error, Lcmdp, ShapeError, StateId};

/// A stationary randomized policy: for every transient state, a probability distribution over its choices.
///
/// Stored flat: the entries of state `s` are `offsets[s]..offsets[s + 1]` of `choices` / `probs`. Goal states
/// have no entry.
///
/// # Invariants
/// - every choice listed for state `s` belongs to `s`;
/// - the probabilities of each transient state are positive and sum to 1 (within 1e-9).
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    offsets: Vec<u32>,
    choices: Vec<ChoiceId>,
    probs: Vec<f64>,
}

impl Policy {
    /// A policy from one list of (choice, probability) per state; zero probabilities are dropped and each list
    /// is normalised to sum to one.
    ///
    /// # Errors
    /// [`Error::Shape`] if a choice does not belong to its state, a probability is negative or not finite, or
    /// a transient state gets no positive probability.
    pub fn from_lists(model: &Lcmdp, per_state: &[Vec<(ChoiceId, f64)>]) -> Result<Self, Error> {
        if per_state.len() != model.num_states() {
            return Err(ShapeError::PolicyStates { expected: model.num_states(), found: per_state.len() }.into());
        }
        let mut offsets = Vec::with_capacity(per_state.len() + 1);
        offsets.push(0u32);
        let mut choices = Vec::new();
        let mut probs = Vec::new();
        for (s, list) in per_state.iter().enumerate() {
            let range = model.choice_range(StateId::new(s));
            if !model.is_goal(StateId::new(s)) {
                let total: f64 = list.iter().map(|&(_, p)| p).sum();
                for &(c, p) in list {
                    if !range.contains(&c.as_usize()) {
                        return Err(ShapeError::ForeignChoice { state: StateId::new(s), choice: c }.into());
                    }
                    if !p.is_finite() || p < 0.0 {
                        return Err(ShapeError::PolicyProbability { state: StateId::new(s), choice: c, prob: p }.into());
                    }
                    if p > 0.0 {
                        choices.push(c);
                        probs.push(p / total);
                    }
                }
                if total.is_nan() || total <= 0.0 {
                    return Err(ShapeError::PolicyNoAction { state: StateId::new(s) }.into());
                }
            }
            offsets.push(choices.len() as u32);
        }
        Ok(Policy { offsets, choices, probs })
    }

    /// The deterministic policy that takes choice `pick[s]` in every transient state `s` (`None` for goals).
    ///
    /// # Errors
    /// As [`Policy::from_lists`].
    pub fn deterministic(model: &Lcmdp, pick: &[Option<ChoiceId>]) -> Result<Self, Error> {
        let lists: Vec<Vec<(ChoiceId, f64)>> =
            pick.iter().map(|c| c.map(|c| vec![(c, 1.0)]).unwrap_or_default()).collect();
        Self::from_lists(model, &lists)
    }

    /// The documented *fallback* policy: in every transient state, the choice with the largest probability of
    /// moving one hop closer to a goal state (hop distance in the transition graph, ties to the lowest choice
    /// index). Only choices with `allowed[c]` are considered where a state has any (all otherwise).
    ///
    /// Under this policy every state that can reach the goal reaches it with probability one, provided the
    /// allowed choices never leave the set of such states (true after exact pruning): from every state there
    /// is a positive-probability path down the hop layers. States that cannot reach the goal get their first
    /// choice.
    pub fn toward_goal(model: &Lcmdp, allowed: Option<&[bool]>) -> Self {
        let n = model.num_states();
        let dist = hop_distance_to_goal(model);
        let mut pick = vec![None; n];
        for (s, slot) in pick.iter_mut().enumerate() {
            let sid = StateId::new(s);
            if model.is_goal(sid) {
                continue;
            }
            let range = model.choice_range(sid);
            let any_allowed = allowed.is_some_and(|a| range.clone().any(|c| a[c]));
            let mut best: Option<(f64, usize)> = None;
            for c in range.clone() {
                if any_allowed && !allowed.unwrap()[c] {
                    continue;
                }
                let (ts, ps) = model.successors(ChoiceId::new(c));
                let closer: f64 =
                    ts.iter().zip(ps).filter(|&(&t, _)| dist[t as usize] < dist[s]).map(|(_, &p)| p).sum();
                if best.is_none_or(|(b, _)| closer > b) {
                    best = Some((closer, c));
                }
            }
            *slot = best.map(|(_, c)| ChoiceId::new(c));
        }
        Self::deterministic(model, &pick).expect("toward_goal picks one own choice per transient state")
    }

    /// The (choice, probability) entries of state `s`.
    #[inline]
    pub fn entries(&self, s: StateId) -> impl Iterator<Item = (ChoiceId, f64)> + '_ {
        let (a, b) = (self.offsets[s.as_usize()] as usize, self.offsets[s.as_usize() + 1] as usize);
        self.choices[a..b].iter().copied().zip(self.probs[a..b].iter().copied())
    }

    /// The choices and probabilities of state `s` as slices.
    #[inline]
    pub fn distribution(&self, s: StateId) -> (&[ChoiceId], &[f64]) {
        let (a, b) = (self.offsets[s.as_usize()] as usize, self.offsets[s.as_usize() + 1] as usize);
        (&self.choices[a..b], &self.probs[a..b])
    }

    /// Number of states the policy covers.
    pub fn num_states(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Number of transient states where the policy randomises (more than one choice).
    pub fn num_randomized(&self) -> usize {
        self.offsets.windows(2).filter(|w| w[1] - w[0] > 1).count()
    }
}

/// Hop distance of every state to the nearest goal state in the transition graph (`u32::MAX` if none).
pub fn hop_distance_to_goal(model: &Lcmdp) -> Vec<u32> {
    let n = model.num_states();
    let (ptr, src) = model.reverse_state_graph();
    let mut dist = vec![u32::MAX; n];
    let mut queue = std::collections::VecDeque::new();
    for s in model.states().filter(|&s| model.is_goal(s)) {
        dist[s] = 0;
        queue.push_back(s.as_u32());
    }
    while let Some(t) = queue.pop_front() {
        let d = dist[t as usize] + 1;
        for &s in &src[ptr[t as usize] as usize..ptr[t as usize + 1] as usize] {
            if dist[s as usize] == u32::MAX {
                dist[s as usize] = d;
                queue.push_back(s);
            }
        }
    }
    dist
}
