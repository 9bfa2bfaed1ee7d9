//! The figures of a terrain run, drawn from its [`Plan`] by the `figures` crate: the terrain, the risk map, the
//! regions, example trajectories, and the policy's pictures. This is glue: it reduces the plan (the product's
//! memory values, the exact occupation, the simulated totals) to the per-cell numbers and samples the
//! `figures` crate draws, which knows nothing of plans.
//!
//! - `policy_0`, `policy_1`, `policy_2` (PNG and SVG): the optimal policy of the memory values (tuples of DFA
//!   states) that carry the most expected visits, in decreasing order: per cell the most likely move as an
//!   arrow, the cell shaded by its expected number of visits in that memory (from the exact evaluation).
//! - `policy.tif`: the policy as a georeferenced GeoTIFF over the map (its cells, corner and CRS), two `f32`
//!   bands per memory value with positive expected visits, by decreasing visits: the most likely move (1 up,
//!   2 down, 3 left, 4 right) and the expected visits; NaN (the no-data value) where that memory value never
//!   visits the cell. Each band's description names the memory value.
//! - `regions.geojson`, `trajectories.geojson`: the regions (one polygon per rectangle of one letter) and the
//!   example trajectories (line strings through the cells' centres) in the map's coordinates, for GIS tools.
//! - `lengths`, `risks` (one histogram per cost of the model, named after it): the distribution of the cost
//!   over the simulated trajectories, with its mean, the experiment's bound on it and the budgets of its
//!   chance bounds.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use lcmdp::{Policy, StateId};
use planner::Plan;
use sim::Evaluation;
use terrain::{Cell, Layout};

use crate::error::Error;

/// Policy figures drawn at most: one per memory value, by decreasing occupation.
const MAX_MEMORIES: usize = 3;

/// Draws the figures of a terrain run into `dir` (nothing for other models, or with figures off): terrain,
/// risk map, regions, example trajectories, the policy maps and the histograms. Returns the files written.
///
/// # Errors
/// [`Error::Write`] naming `dir` when a figure cannot be drawn or written.
pub(crate) fn run_figures(plan: &Plan, dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let Some(layout) = &plan.model.layout else { return Ok(Vec::new()) };
    if !plan.task.figures().enabled {
        return Ok(Vec::new());
    }
    let err = |e: figures::Error| Error::Write { file: dir.display().to_string(), message: format!("figures: {e}") };
    let mut files = figures::plot_terrain(layout.elevation(), &dir.join("terrain")).map_err(err)?;
    files.extend(figures::plot_risk(layout, &dir.join("risk")).map_err(err)?);
    files.extend(figures::plot_regions(layout, &dir.join("regions")).map_err(err)?);
    files.push(write_geojson(
        &terrain::geojson::regions_geojson(layout.elevation(), layout.letters()),
        dir,
        "regions",
    )?);
    if let Some(s) = &plan.simulation {
        let paths: Vec<Vec<Cell>> =
            s.paths.iter().take(plan.task.figures().trajectories).map(|p| layout.path_cells(p)).collect();
        files.extend(figures::plot_trajectories(layout, &paths, &dir.join("trajectories")).map_err(err)?);
        files.push(write_geojson(&terrain::geojson::paths_geojson(layout.elevation(), &paths), dir, "trajectories")?);
    }
    if let (Some(policy), Some(eval)) = (plan.policy(), &plan.evaluation) {
        files.extend(policy_maps(plan, layout, policy, eval, dir)?);
    }
    if plan.policy().is_some() {
        files.extend(histograms(plan, dir).map_err(err)?);
    }
    Ok(files)
}

/// Writes `dir/NAME.geojson` (the map's coordinates: GIS tools lay it over the map).
fn write_geojson(value: &serde_json::Value, dir: &Path, name: &str) -> Result<PathBuf, Error> {
    let path = dir.join(format!("{name}.geojson"));
    let text = serde_json::to_string(value).map_err(|e| Error::Internal(format!("{name}.geojson: {e}")))?;
    std::fs::write(&path, text + "\n")
        .map_err(|e| Error::Write { file: path.display().to_string(), message: e.to_string() })?;
    Ok(path)
}

/// One memory value's share of the policy: expected visits and move weights per cell.
struct Memory {
    dfa_states: Vec<u32>,
    visits: f64,
}

/// The policy maps of the (at most [`MAX_MEMORIES`]) memory values with the most expected visits.
fn policy_maps(
    plan: &Plan,
    layout: &Layout,
    policy: &Policy,
    eval: &Evaluation,
    dir: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let product = &plan.product;
    let pm = product.model();
    let k = product.num_specs();
    // The memory value of every visited transient product state (an index into `memories`), and the expected
    // visits of every memory value.
    let mut index: HashMap<Vec<u32>, usize> = HashMap::new();
    let mut memories: Vec<Memory> = Vec::new();
    let mut memory_of: Vec<Option<usize>> = vec![None; eval.state_occupation.len()];
    let mut total = 0.0;
    let mut key = Vec::with_capacity(k);
    for (x, &y) in eval.state_occupation.iter().enumerate() {
        let xid = StateId::new(x);
        if y.is_nan() || y <= 0.0 || pm.is_goal(xid) {
            continue;
        }
        key.clear();
        key.extend((0..k).map(|j| product.dfa_state(xid, j).as_u32()));
        let m = *index.entry(key.clone()).or_insert_with(|| {
            memories.push(Memory { dfa_states: key.clone(), visits: 0.0 });
            memories.len() - 1
        });
        memories[m].visits += y;
        memory_of[x] = Some(m);
        total += y;
    }
    // Decreasing visits; ties by DFA states, so that the order is deterministic.
    let mut order: Vec<usize> = (0..memories.len()).collect();
    order.sort_by(|&a, &b| {
        let (a, b) = (&memories[a], &memories[b]);
        b.visits.total_cmp(&a.visits).then_with(|| a.dfa_states.cmp(&b.dfa_states))
    });

    // The move index (into terrain::MOVES) of every action name of the model.
    let move_of: Vec<Option<usize>> =
        pm.action_names().iter().map(|a| terrain::MOVES.iter().position(|&(m, _, _)| m == a)).collect();
    let (nr, nc) = (layout.nrows(), layout.ncols());
    let mut files = Vec::new();
    let mut bands: Vec<(String, Vec<f32>)> = Vec::with_capacity(2 * order.len());
    for (rank, &mi) in order.iter().enumerate() {
        let mem = &memories[mi];
        // Per cell: expected visits and the visit-weighted probability of each move.
        let mut visits = vec![0.0f64; nr * nc];
        let mut weights = vec![[0.0f64; 4]; nr * nc];
        let mut present = vec![false; nr * nc];
        for (x, &y) in eval.state_occupation.iter().enumerate() {
            if memory_of[x] != Some(mi) {
                continue;
            }
            let x = StateId::new(x);
            let cell = layout.cell(product.origin(x));
            let i = cell.row * nc + cell.col;
            present[i] = true;
            visits[i] += y;
            let (choices, probs) = policy.distribution(x);
            for (&c, &p) in choices.iter().zip(probs) {
                if let Some(m) = move_of[pm.action(c).as_usize()] {
                    weights[i][m] += y * p;
                }
            }
        }
        let cells: Vec<Option<(usize, f64)>> = (0..nr * nc)
            .map(|i| {
                present[i].then(|| {
                    let m = (0..4).max_by(|&a, &b| weights[i][a].total_cmp(&weights[i][b])).unwrap_or(0);
                    (m, visits[i])
                })
            })
            .collect();
        let names: Vec<String> = mem
            .dfa_states
            .iter()
            .enumerate()
            .map(|(j, &q)| {
                let spec = plan.task.specs().get(j);
                let name = spec.map_or("spec", |s| s.name());
                let q_id = automaton::DfaState::from_u32(q);
                let what = match spec.map(|s| s.dfa()) {
                    Some(d) if d.is_dead(q_id) => " (failed)",
                    Some(d) if d.is_accepting(q_id) => " (accepting)",
                    Some(d) if d.initial() == q_id => " (initial)",
                    _ => "",
                };
                format!("{name} in q{q}{what}")
            })
            .collect();
        let memory = names.join(", ");
        if rank < MAX_MEMORIES {
            let share = if total > 0.0 { 100.0 * mem.visits / total } else { 0.0 };
            let title = format!("Policy, {memory}: {share:.0}% of the visits");
            let figure = figures::plot_policy(layout, &title, &cells, &dir.join(format!("policy_{rank}")));
            files.extend(
                figure
                    .map_err(|e| Error::Write { file: dir.display().to_string(), message: format!("figures: {e}") })?,
            );
        }
        let moves = cells.iter().map(|c| c.map_or(f32::NAN, |(m, _)| (m + 1) as f32)).collect();
        let visits = cells.iter().map(|c| c.map_or(f32::NAN, |(_, v)| v as f32)).collect();
        bands.push((format!("move, {memory} (1 up, 2 down, 3 left, 4 right)"), moves));
        bands.push((format!("expected visits, {memory}"), visits));
    }
    let bands: Vec<(&str, &[f32])> = bands.iter().map(|(n, b)| (n.as_str(), b.as_slice())).collect();
    if !bands.is_empty() {
        let path = dir.join("policy.tif");
        terrain::geotiff::write_bands(&path, layout.elevation(), &bands)
            .map_err(|e| Error::Write { file: path.display().to_string(), message: e.to_string() })?;
        files.push(path);
    }
    Ok(files)
}

/// One histogram per cost of the model over the simulated trajectories, with the experiment's bound on it and
/// the budgets of its chance bounds.
fn histograms(plan: &Plan, dir: &Path) -> Result<Vec<PathBuf>, figures::Error> {
    let Some(sim) = &plan.simulation else { return Ok(Vec::new()) };
    let mut files = Vec::new();
    for (k, name) in plan.model.model.cost_names().iter().enumerate() {
        let Some(samples) = sim.totals.get(k).filter(|t| !t.is_empty()) else { continue };
        let bound = plan.task.bounds().iter().find(|b| &b.name == name).map(|b| b.bound.max);
        let of = if samples.len() < sim.trajectories {
            format!("the first {} of {} simulated trajectories", samples.len(), sim.trajectories)
        } else {
            format!("{} simulated trajectories", sim.trajectories)
        };
        let mut title = format!("Total {name} over {of}");
        if k == plan.task.objective().as_usize() {
            title.push_str(" (the objective)");
        }
        if sim.truncated + sim.off_policy > 0 {
            title.push_str(&format!(" ({} stopped early)", sim.truncated + sim.off_policy));
        }
        let stem: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
        // The chance bounds on this cost: their budgets, with the exact probability of staying within.
        let budgets: Vec<figures::Budget> = plan
            .task
            .chance()
            .iter()
            .enumerate()
            .filter(|(_, c)| plan.task.counters()[c.counter].cost_name == *name)
            .map(|(i, c)| {
                let budget = plan.task.counters()[c.counter].budget;
                let exact = plan.evaluation.as_ref().map(|e| e.reach_probabilities[plan.task.chance_target(i)]);
                let exact = exact.map_or_else(String::new, |p| format!(": exactly {p:.4}"));
                let shown = if budget.fract() == 0.0 { format!("{budget}") } else { format!("{budget:.2}") };
                let label = format!("P({name} <= {shown}) >= {}{exact}", c.min_probability);
                figures::Budget { at: budget, label }
            })
            .collect();
        files.extend(figures::plot_histograms_with_budgets(
            &title,
            &[(name.as_str(), samples.as_slice(), bound)],
            &[&budgets],
            &dir.join(format!("{stem}s")),
        )?);
    }
    Ok(files)
}
