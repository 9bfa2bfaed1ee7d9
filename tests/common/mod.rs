//! Shared helpers of the integration tests: experiments over in-memory models, planned by the planner library.

use std::path::PathBuf;
use std::sync::Arc;

use lcmdp::{CostId, Lcmdp};
use planner::{Experiment, Method, ModelSource, Objective, Plan, PruneMode, Spec, SpecForm};

/// The paper's spec in its formal-language syntax.
pub(crate) const PAPER: &str = "(A+B+C)*D(D+C)*";

/// An experiment over `model` minimising cost `objective` subject to `bounds` and every spec of `specs`
/// (name, form, min probability), pruned with `mode`, solved by the LP (clarabel), without simulation.
pub(crate) fn experiment(
    model: &Lcmdp,
    specs: &[(&str, SpecForm, f64)],
    objective: CostId,
    bounds: &[(CostId, f64)],
    mode: PruneMode,
) -> Experiment {
    let name = |k: CostId| model.cost_names()[k.as_usize()].clone();
    let mut exp = Experiment::new(ModelSource::Given(Arc::new(model.clone())), Objective::Minimize(name(objective)));
    for (n, form, p) in specs {
        exp = exp.with_spec(Spec::new(n, form.clone(), *p));
    }
    for &(k, max) in bounds {
        exp = exp.with_bound(&name(k), max);
    }
    exp.prune = mode;
    exp.solver.method = Method::Lp;
    exp.simulation.trajectories = 0;
    exp
}

/// Plans one spec in the formal-language syntax (`language`) with Pr >= `min_probability`; see [`experiment`].
pub(crate) fn plan(
    model: &Lcmdp,
    language: &str,
    objective: CostId,
    bounds: &[(CostId, f64)],
    min_probability: f64,
    mode: PruneMode,
) -> Plan {
    let specs = [("spec", SpecForm::Language(language.into()), min_probability)];
    planner::plan(&experiment(model, &specs, objective, bounds, mode)).unwrap()
}

/// Whether some policy of `m` reaches a goal state with probability 1 (the planner refuses the other models at
/// its model stage): the almost-sure part of the goal states keeps the initial states.
pub(crate) fn absorbing(m: &Lcmdp) -> bool {
    let goals: Vec<bool> = (0..m.num_states()).map(|s| m.is_goal(lcmdp::StateId::new(s))).collect();
    prune::almost_sure(m, &goals).keeps_initial(m)
}

/// |a - b| <= tol * max(1, |a|, |b|).
pub(crate) fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * 1f64.max(a.abs()).max(b.abs())
}

/// A fresh temporary folder for one test, `lcmdp-<name>-<pid>` (names carry their module: `cli-stale`), removed
/// when dropped.
pub(crate) struct Dir(pub(crate) PathBuf);

impl Dir {
    pub(crate) fn new(name: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("lcmdp-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }

    /// Writes `text` as `name` in the folder; returns its path.
    pub(crate) fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
