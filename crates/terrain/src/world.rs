//! The world: a grid LCMDP over a terrain, with risk and length costs and region labels.

use lcmdp::{ActionId, Labels, Lcmdp, LcmdpParts, PropId, StateId, SymbolId};

use crate::{Cell, ConfigError, Error, Grid, Rect, RectSource, Regions, RiskModel};

/// The four moves, in the order their choices appear in every state: name, row step, column step.
pub const MOVES: [(&str, isize, isize); 4] = [("up", -1, 0), ("down", 1, 0), ("left", 0, -1), ("right", 0, 1)];

/// Everything [`build_world`] needs besides the terrain.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldConfig {
    /// The failure and risk model. Default [`RiskModel::default`].
    pub risk: RiskModel,
    /// The region letters. Default: every cell `A`.
    pub regions: Regions,
    /// The start cell: the initial state (probability 1), labelled `init`.
    pub start: Cell,
    /// The goal cells (absorbing), labelled `goal`; obstacle cells inside are skipped.
    pub goal: Rect,
    /// The ground size of a cell in metres, (east-west, north-south); `None` takes [`Grid::cell_metres`].
    pub cell_size_m: Option<(f64, f64)>,
}

impl WorldConfig {
    /// A config with the given start and goal and defaults for everything else.
    pub fn new(start: Cell, goal: Rect) -> Self {
        WorldConfig { risk: RiskModel::default(), regions: Regions::default(), start, goal, cell_size_m: None }
    }
}

/// A grid world over a terrain: the model and its [`Layout`] (the maps between cells and states, and what
/// the figures need).
///
/// States are the usable cells, numbered row-major (north to south, west to east). A cell is not a state if
/// it has no elevation (an obstacle) or, unless it is a goal cell, if none of its 4-neighbours is usable (an
/// isolated cell: no move is possible from it).
#[derive(Clone, Debug)]
pub struct World {
    /// The model: costs `risk` and `length`, actions `up`, `down`, `left`, `right`, propositions the region
    /// letters, `init` (the start) and `goal`.
    model: Lcmdp,
    /// Everything else.
    layout: Layout,
}

impl World {
    /// The model: costs `risk` and `length`, actions `up`, `down`, `left`, `right`, propositions the region
    /// letters, `init` (the start) and `goal`.
    #[inline]
    pub fn model(&self) -> &Lcmdp {
        &self.model
    }

    /// The layout: cells and states, risk map, region letters, start, goal, terrain.
    #[inline]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The model and the layout, separately (to hand the model to a pipeline and keep the layout for the
    /// figures).
    pub fn into_parts(self) -> (Lcmdp, Layout) {
        (self.model, self.layout)
    }

    /// The cell of state `s` (see [`Layout::cell`]).
    #[inline]
    pub fn cell(&self, s: StateId) -> Cell {
        self.layout.cell(s)
    }

    /// The state of cell `c`, if it is one (see [`Layout::state`]).
    #[inline]
    pub fn state(&self, c: Cell) -> Option<StateId> {
        self.layout.state(c)
    }

    /// The cells of a sequence of states (see [`Layout::path_cells`]).
    pub fn path_cells(&self, states: &[StateId]) -> Vec<Cell> {
        self.layout.path_cells(states)
    }
}

/// The layout of a [`World`]: the grid, the maps between its cells and the model's states, and what the
/// figures (crate `figures`) draw: risk map, region letters, start, goal, terrain.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Rows of the grid.
    nrows: usize,
    /// Columns of the grid.
    ncols: usize,
    /// The state of each cell (row-major), `None` for obstacles and isolated cells.
    state_of_cell: Vec<Option<StateId>>,
    /// The cell (row-major index) of each state.
    cell_of_state: Vec<u32>,
    /// Per cell: the mean failure probability of its moves (goal cells included), NaN where there is no state.
    risk_map: Vec<f64>,
    /// Per cell: its region letter (an ASCII byte), also for cells that are not states.
    letters: Vec<u8>,
    /// The start cell.
    start: Cell,
    /// The goal rectangle (its usable cells are the goal states).
    goal: Rect,
    /// The terrain the world was built on.
    elevation: Grid,
    /// The ground size of a cell in metres, (east-west, north-south).
    cell_size_m: (f64, f64),
    /// The risk model the costs were computed with.
    risk: RiskModel,
}

impl Layout {
    /// Rows of the grid.
    #[inline]
    pub fn nrows(&self) -> usize {
        self.nrows
    }

    /// Columns of the grid.
    #[inline]
    pub fn ncols(&self) -> usize {
        self.ncols
    }

    /// The number of states (usable cells).
    #[inline]
    pub fn num_states(&self) -> usize {
        self.cell_of_state.len()
    }

    /// The cell of state `s`.
    ///
    /// # Panics
    /// If `s` is not a state of the world.
    pub fn cell(&self, s: StateId) -> Cell {
        let i = self.cell_of_state[s.as_usize()] as usize;
        Cell::new(i / self.ncols, i % self.ncols)
    }

    /// The state of cell `c`, if it is one (and inside the grid).
    pub fn state(&self, c: Cell) -> Option<StateId> {
        if c.row < self.nrows && c.col < self.ncols { self.state_of_cell[c.row * self.ncols + c.col] } else { None }
    }

    /// The cells of a sequence of states (a simulated trajectory), for example to draw it as a path.
    ///
    /// # Panics
    /// If a state is not a state of the world.
    pub fn path_cells(&self, states: &[StateId]) -> Vec<Cell> {
        states.iter().map(|&s| self.cell(s)).collect()
    }

    /// Per cell (row-major): the mean failure probability of its moves (goal cells included), NaN where there
    /// is no state.
    #[inline]
    pub fn risk_map(&self) -> &[f64] {
        &self.risk_map
    }

    /// Per cell (row-major): its region letter (an ASCII byte), also for cells that are not states.
    #[inline]
    pub fn letters(&self) -> &[u8] {
        &self.letters
    }

    /// The start cell.
    #[inline]
    pub fn start(&self) -> Cell {
        self.start
    }

    /// The goal rectangle (its usable cells are the goal states).
    #[inline]
    pub fn goal(&self) -> &Rect {
        &self.goal
    }

    /// The terrain the world was built on.
    #[inline]
    pub fn elevation(&self) -> &Grid {
        &self.elevation
    }

    /// The ground size of a cell in metres, (east-west, north-south).
    #[inline]
    pub fn cell_size_m(&self) -> (f64, f64) {
        self.cell_size_m
    }

    /// The risk model the costs were computed with.
    #[inline]
    pub fn risk(&self) -> &RiskModel {
        &self.risk
    }

    /// The state of each cell (row-major), `None` for obstacles and isolated cells.
    pub fn state_of_cell(&self) -> &[Option<StateId>] {
        &self.state_of_cell
    }

    /// The cell (row-major index) of each state.
    pub fn cell_of_state(&self) -> &[u32] {
        &self.cell_of_state
    }
}

/// Builds the grid LCMDP of a terrain.
///
/// Every state has one choice per move (`up`, `down`, `left`, `right`, in this order) whose target cell is
/// on the grid and a state. A move from `u` towards `v` fails with probability `p = p_fail(u, v)` of
/// [`RiskModel`]; on failure the next cell is uniform over the `k` neighbours of `u` (the targets of its
/// moves, `v` included), so the choice moves to `v` with probability `1 - p + p / k` and to each other
/// neighbour with `p / k`. Costs: `risk = risk_scale * p` and `length = 1`. Goal states have no choice.
///
/// Labels: each state carries its region letter; the start also `init`, goal states also `goal`. The
/// labelling is built as a handful of symbols and one [`SymbolId`] per state (no per-state strings).
///
/// Cost: O(cells); a 1000 x 1000 grid (10^6 states, about 4 * 10^6 choices) builds in about a second in
/// release.
///
/// # Errors
/// [`Error::Config`] for an invalid risk model, region map, cell size, a start outside the grid, on an
/// obstacle or isolated, a goal rectangle outside the grid or without a usable cell, or no goal reachable
/// from the start; [`Error::Model`] if the model fails validation otherwise.
pub fn build_world(grid: &Grid, config: &WorldConfig) -> Result<World, Error> {
    let (nrows, ncols) = (grid.nrows(), grid.ncols());
    let n_cells = nrows * ncols;
    let heights = grid.values();
    config.risk.validate()?;
    let (dx, dy) = config.cell_size_m.unwrap_or_else(|| grid.cell_metres());
    if !(dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0) {
        return Err(ConfigError::CellSize { dx, dy }.into());
    }
    let letters = config.regions.assign_on(grid)?;
    let start = config.start;
    if start.row >= nrows || start.col >= ncols {
        return Err(ConfigError::StartOutside { start, nrows, ncols }.into());
    }
    config.goal.check(nrows, ncols, RectSource::Goal)?;

    // Usable cells: data, and a usable neighbour unless a goal cell.
    let valid = |r: usize, c: usize| heights[r * ncols + c].is_some();
    let neighbour = |r: usize, c: usize, (dr, dc): (isize, isize)| -> Option<(usize, usize)> {
        let (r2, c2) = (r.checked_add_signed(dr)?, c.checked_add_signed(dc)?);
        (r2 < nrows && c2 < ncols && valid(r2, c2)).then_some((r2, c2))
    };
    let mut state_of_cell: Vec<Option<StateId>> = vec![None; n_cells];
    let mut cell_of_state: Vec<u32> = Vec::new();
    for r in 0..nrows {
        for c in 0..ncols {
            let has_move = MOVES.iter().any(|&(_, dr, dc)| neighbour(r, c, (dr, dc)).is_some());
            if valid(r, c) && (has_move || config.goal.contains(r, c)) {
                state_of_cell[r * ncols + c] = Some(StateId::new(cell_of_state.len()));
                cell_of_state.push(u32::try_from(r * ncols + c).expect("more than 2^32 cells"));
            }
        }
    }
    let Some(start_state) = state_of_cell[start.row * ncols + start.col] else {
        return Err(if valid(start.row, start.col) {
            ConfigError::StartIsolated { start }
        } else {
            ConfigError::StartObstacle { start }
        }
        .into());
    };
    let n = cell_of_state.len();
    let mut goal = vec![false; n];
    for r in config.goal.rows.clone() {
        for c in config.goal.cols.clone() {
            if let Some(s) = state_of_cell[r * ncols + c] {
                goal[s.as_usize()] = true;
            }
        }
    }
    if !goal.iter().any(|&g| g) {
        return Err(ConfigError::GoalUnusable { goal: config.goal.clone() }.into());
    }

    // Choices. Neighbours in increasing state order (up, left, right, down under row-major numbering), so
    // each row of the transition matrix comes out sorted.
    const SORTED: [usize; 4] = [0, 2, 3, 1];
    let mut row_groups = Vec::with_capacity(n + 1);
    row_groups.push(0u32);
    let mut row_ptr = Vec::with_capacity(4 * n + 1);
    row_ptr.push(0u32);
    let mut col_idx: Vec<u32> = Vec::with_capacity(16 * n);
    let mut values: Vec<f64> = Vec::with_capacity(16 * n);
    let mut choice_action: Vec<ActionId> = Vec::with_capacity(4 * n);
    let mut risk: Vec<f64> = Vec::with_capacity(4 * n);
    let mut risk_map = vec![f64::NAN; n_cells];
    for (s, &cell) in cell_of_state.iter().enumerate() {
        let (r, c) = (cell as usize / ncols, cell as usize % ncols);
        let h = heights[cell as usize].expect("states have data");
        // Per move: target state and failure probability.
        let mut targets: [Option<(u32, f64)>; 4] = [None; 4];
        let mut k = 0usize;
        for (m, &(_, dr, dc)) in MOVES.iter().enumerate() {
            if let Some((r2, c2)) = neighbour(r, c, (dr, dc)) {
                if let Some(t) = state_of_cell[r2 * ncols + c2] {
                    let h2 = heights[r2 * ncols + c2].expect("states have data");
                    let run = if dr != 0 { dy } else { dx };
                    targets[m] = Some((t.as_u32(), config.risk.p_fail(h2 - h, run)));
                    k += 1;
                }
            }
        }
        if k > 0 {
            risk_map[cell as usize] = targets.iter().flatten().map(|&(_, p)| p).sum::<f64>() / k as f64;
        }
        if !goal[s] {
            for (m, target) in targets.iter().enumerate() {
                let Some((t, p)) = *target else { continue };
                let spread = p / k as f64;
                for &j in &SORTED {
                    if let Some((u, _)) = targets[j] {
                        col_idx.push(u);
                        values.push(if u == t { 1.0 - p + spread } else { spread });
                    }
                }
                row_ptr.push(col_idx.len() as u32);
                choice_action.push(ActionId::new(m));
                risk.push(config.risk.risk_cost(p));
            }
        }
        row_groups.push(choice_action.len() as u32);
    }
    let m = choice_action.len();
    let mut costs = risk;
    costs.resize(2 * m, 1.0);

    let labels = build_labels(&letters, &cell_of_state, start_state, &goal)?;
    let parts = LcmdpParts {
        row_groups,
        row_ptr,
        col_idx,
        values,
        choice_action,
        action_names: MOVES.iter().map(|&(name, _, _)| name.to_string()).collect(),
        costs,
        cost_names: vec!["risk".into(), "length".into()],
        labels: Some(labels),
        initial: vec![(start_state, 1.0)],
        goal,
    };
    let model = Lcmdp::from_parts(parts).map_err(|e| match e {
        lcmdp::Error::GoalUnreachable(_) => ConfigError::GoalUnreachable { start }.into(),
        e => Error::Model(e),
    })?;
    let layout = Layout {
        nrows,
        ncols,
        state_of_cell,
        cell_of_state,
        risk_map,
        letters,
        start,
        goal: config.goal.clone(),
        elevation: grid.clone(),
        cell_size_m: (dx, dy),
        risk: config.risk,
    };
    Ok(World { model, layout })
}

/// The labelling: propositions are the region letters that occur (sorted), then `init` and `goal`; symbols
/// are the distinct (letter, init, goal) combinations, in order of first occurrence over the states.
fn build_labels(letters: &[u8], cell_of_state: &[u32], start: StateId, goal: &[bool]) -> Result<Labels, Error> {
    let mut used = [false; 128];
    for &cell in cell_of_state {
        used[letters[cell as usize] as usize] = true;
    }
    let mut props: Vec<String> = Vec::new();
    let mut prop_of_letter = [u32::MAX; 128];
    for (b, _) in used.iter().enumerate().filter(|(_, u)| **u) {
        prop_of_letter[b] = props.len() as u32;
        props.push((b as u8 as char).to_string());
    }
    let init = PropId::new(props.len());
    props.push("init".into());
    let goal_prop = PropId::new(props.len());
    props.push("goal".into());
    // Key: letter * 4 + 2 * goal + init.
    let mut symbol_of_key = vec![u32::MAX; 128 * 4];
    let mut symbols: Vec<Vec<PropId>> = Vec::new();
    let mut state_symbol: Vec<SymbolId> = Vec::with_capacity(cell_of_state.len());
    for (s, &cell) in cell_of_state.iter().enumerate() {
        let letter = letters[cell as usize] as usize;
        let (is_init, is_goal) = (s == start.as_usize(), goal[s]);
        let key = letter * 4 + 2 * usize::from(is_goal) + usize::from(is_init);
        if symbol_of_key[key] == u32::MAX {
            symbol_of_key[key] = symbols.len() as u32;
            let mut set = vec![PropId::from_u32(prop_of_letter[letter])];
            if is_init {
                set.push(init);
            }
            if is_goal {
                set.push(goal_prop);
            }
            symbols.push(set);
        }
        state_symbol.push(SymbolId::from_u32(symbol_of_key[key]));
    }
    Ok(Labels::from_parts(props, symbols, state_symbol)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Region;
    use lcmdp::{ChoiceId, CostId};

    /// Transition row of choice `c` as (state, probability) pairs.
    fn row(w: &World, c: usize) -> Vec<(u32, f64)> {
        let (t, p) = w.model().successors(ChoiceId::new(c));
        t.iter().copied().zip(p.iter().copied()).collect()
    }

    fn close(a: &[(u32, f64)], b: &[(u32, f64)]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.0 == y.0 && (x.1 - y.1).abs() < 1e-12)
    }

    /// The 3 x 3 world of the hand computation below: elevations in metres, 10 m cells, no obstacle.
    ///
    /// ```text
    ///  0  0  0        states 0 1 2
    ///  0 10  0               3 4 5
    ///  0  0 20               6 7 8   (goal: state 8; start: state 0)
    /// ```
    fn three_by_three() -> World {
        let g = Grid::from_rows(
            &[
                vec![Some(0.0), Some(0.0), Some(0.0)],
                vec![Some(0.0), Some(10.0), Some(0.0)],
                vec![Some(0.0), Some(0.0), Some(20.0)],
            ],
            10.0,
        )
        .unwrap();
        let mut cfg = WorldConfig::new(Cell::new(0, 0), Rect::cell(Cell::new(2, 2)));
        cfg.risk = RiskModel { p_min: 0.1, gain: 0.2, p_max: 0.5, risk_scale: 10.0 };
        cfg.regions.rects.push(Region { letter: 'D', rect: Rect::new(1..3, 1..3) });
        build_world(&g, &cfg).unwrap()
    }

    #[test]
    fn three_by_three_transition_rows_by_hand() {
        let w = three_by_three();
        let m = &w.model();
        assert_eq!((m.num_states(), m.num_choices()), (9, 2 + 3 + 2 + 3 + 4 + 3 + 2 + 3));
        // State 0 (corner, flat to both neighbours): moves down (to 3) and right (to 1), k = 2,
        // p = p_min = 0.1. down: 3 gets 1 - 0.1 + 0.05 = 0.95, 1 gets 0.05.
        assert_eq!(m.choice_range(StateId::new(0)), 0..2);
        assert_eq!(m.action_name(ChoiceId::new(0)), "down");
        assert!(close(&row(&w, 0), &[(1, 0.05), (3, 0.95)]));
        assert_eq!(m.action_name(ChoiceId::new(1)), "right");
        assert!(close(&row(&w, 1), &[(1, 0.95), (3, 0.05)]));
        assert!((m.cost(ChoiceId::new(0), CostId::new(0)) - 1.0).abs() < 1e-12); // risk 10 * 0.1
        assert_eq!(m.cost(ChoiceId::new(0), CostId::new(1)), 1.0);
        // State 1 (top middle): up is off the grid; down to 4 climbs 10 m over 10 m, grade 1:
        // p = min(0.5, 0.1 + 0.2 * 1) = 0.3; left (0) and right (2) are flat, p = 0.1; k = 3.
        let c = m.choice_range(StateId::new(1));
        let names: Vec<&str> = c.clone().map(|c| m.action_name(ChoiceId::new(c))).collect();
        assert_eq!(names, ["down", "left", "right"]);
        // down: 4 gets 0.7 + 0.1 = 0.8, 0 and 2 get 0.1 each.
        assert!(close(&row(&w, c.start), &[(0, 0.1), (2, 0.1), (4, 0.8)]));
        // left: 0 gets 0.9 + 0.1/3, the others 0.1/3.
        assert!(close(&row(&w, c.start + 1), &[(0, 0.9 + 0.1 / 3.0), (2, 0.1 / 3.0), (4, 0.1 / 3.0)]));
        assert!((m.cost(ChoiceId::new(c.start), CostId::new(0)) - 3.0).abs() < 1e-12);
        // State 4 (centre, 10 m): all four neighbours at 0 m, grade 1, p = 0.3 each, k = 4.
        // up: 1 gets 0.7 + 0.075 = 0.775, 3, 5, 7 get 0.075.
        let c = m.choice_range(StateId::new(4));
        assert_eq!(c.len(), 4);
        assert!(close(&row(&w, c.start), &[(1, 0.775), (3, 0.075), (5, 0.075), (7, 0.075)]));
        // State 5 (right middle, 0 m): down to 8 climbs 20 m: 0.1 + 0.2 * 2 = 0.5 = p_max; up to 2 flat (0.1);
        // left to 4 climbs 10 m (0.3). k = 3. down: 8 gets 0.5 + 0.5/3, 2 and 4 get 0.5/3.
        let c = m.choice_range(StateId::new(5));
        let names: Vec<&str> = c.clone().map(|c| m.action_name(ChoiceId::new(c))).collect();
        assert_eq!(names, ["up", "down", "left"]);
        assert!(close(&row(&w, c.start + 1), &[(2, 0.5 / 3.0), (4, 0.5 / 3.0), (8, 0.5 + 0.5 / 3.0)]));
        // Goal state 8 absorbs: no choice.
        assert!(m.is_goal(StateId::new(8)) && m.choice_range(StateId::new(8)).is_empty());
        // Risk map: the mean p of the moves. State 5: (0.1 + 0.5 + 0.3) / 3 = 0.3; goal 8: both moves descend
        // 20 m (0.5); centre 0.3.
        assert!((w.layout.risk_map[5] - 0.3).abs() < 1e-12);
        assert!((w.layout.risk_map[8] - 0.5).abs() < 1e-12);
        assert!((w.layout.risk_map[4] - 0.3).abs() < 1e-12);
    }

    #[test]
    fn three_by_three_labels() {
        let w = three_by_three();
        let l = w.model().labels();
        assert_eq!(l.props(), ["A", "D", "init", "goal"]);
        let names = |s: u32| l.state_props(StateId::from_u32(s)).collect::<Vec<_>>();
        assert_eq!(names(0), ["A", "init"]);
        assert_eq!(names(1), ["A"]);
        assert_eq!(names(4), ["D"]);
        assert_eq!(names(8), ["D", "goal"]);
        // Symbols: {A,init}, {A}, {D}, {D,goal}.
        assert_eq!(l.symbols().len(), 4);
        assert_eq!(l.region_letters().unwrap(), b"AADD".to_vec());
        assert_eq!(w.model().initial(), &[(StateId::new(0), 1.0)]);
    }

    #[test]
    fn obstacles_and_isolated_cells_are_not_states() {
        // . = obstacle. Cell (0, 2) is isolated (its neighbours (0, 1) and (1, 2) are obstacles).
        //  1 .  1
        //  1 1  .
        //  1 1  1
        let x = None;
        let g = Grid::from_rows(
            &[vec![Some(1.0), x, Some(1.0)], vec![Some(1.0), Some(1.0), x], vec![Some(1.0), Some(1.0), Some(1.0)]],
            1.0,
        )
        .unwrap();
        let w = build_world(&g, &WorldConfig::new(Cell::new(0, 0), Rect::cell(Cell::new(2, 2)))).unwrap();
        assert_eq!(w.layout.cell_of_state, vec![0, 3, 4, 6, 7, 8]);
        assert_eq!(w.layout.state_of_cell[2], None);
        assert_eq!(w.state(Cell::new(1, 1)), Some(StateId::new(2)));
        assert_eq!(w.cell(StateId::new(2)), Cell::new(1, 1));
        assert!(w.layout.risk_map[1].is_nan() && w.layout.risk_map[2].is_nan());
        // State 0 (cell (0,0)) has only "down" (right is an obstacle), which always lands on cell (1, 0).
        assert_eq!(w.model().choice_range(StateId::new(0)).len(), 1);
        assert!(close(&row(&w, 0), &[(1, 1.0)]));
        // State 2, cell (1, 1): up and right are obstacles; down, left: k = 2.
        let names: Vec<&str> =
            w.model().choice_range(StateId::new(2)).map(|c| w.model().action_name(ChoiceId::new(c))).collect();
        assert_eq!(names, ["down", "left"]);
        // Every successor of every choice is a state, and rows sum to 1 (the model validated).
        assert_eq!(w.path_cells(&[StateId::new(0), StateId::new(1)]), vec![Cell::new(0, 0), Cell::new(1, 0)]);
    }

    #[test]
    fn config_errors_name_the_cell() {
        let g = Grid::from_rows(&[vec![Some(0.0), None, Some(0.0)], vec![Some(0.0), None, Some(0.0)]], 1.0).unwrap();
        let err = |start: Cell, goal: Rect| build_world(&g, &WorldConfig::new(start, goal)).unwrap_err().to_string();
        assert_eq!(
            err(Cell::new(0, 1), Rect::cell(Cell::new(0, 0))),
            "world config: start cell (row 0, column 1) is an obstacle (no data)"
        );
        assert_eq!(
            err(Cell::new(5, 0), Rect::cell(Cell::new(0, 0))),
            "world config: start cell (row 5, column 0) is outside the 2 x 3 grid"
        );
        assert_eq!(
            err(Cell::new(0, 0), Rect::cell(Cell::new(1, 2))),
            "world config: no goal cell is reachable from the start cell (row 0, column 0): obstacles cut it off"
        );
        assert!(err(Cell::new(0, 0), Rect::new(0..2, 1..2)).contains("has no usable cell"));
        assert!(err(Cell::new(0, 0), Rect::new(0..3, 0..1)).contains("the goal rectangle covers rows 0..3"));
        let mut cfg = WorldConfig::new(Cell::new(0, 0), Rect::cell(Cell::new(1, 0)));
        cfg.cell_size_m = Some((0.0, 1.0));
        assert!(build_world(&g, &cfg).unwrap_err().to_string().contains("cell size is 0 m x 1 m"));
    }

    #[test]
    fn overflowing_risk_scales_and_extreme_elevations() {
        // A risk scale whose costs (or sums of them) would overflow is a config error naming the field.
        let g = Grid::from_rows(&[vec![Some(1e308), Some(-1e308)], vec![Some(-1e308), Some(1e308)]], 10.0).unwrap();
        let mut cfg = WorldConfig::new(Cell::new(0, 0), Rect::cell(Cell::new(1, 1)));
        cfg.risk.risk_scale = 1e308;
        let err = build_world(&g, &cfg).unwrap_err().to_string();
        assert!(
            err.contains("risk model: risk_scale is 1e308,") && err.contains("risk_scale * p_max <= 1e100"),
            "{err}"
        );
        // Elevation differences that overflow (1e308 - -1e308 = inf) saturate at p_max: every cost is finite.
        cfg.risk.risk_scale = 100.0;
        let w = build_world(&g, &cfg).unwrap();
        let risk = w.model().cost_id("risk").unwrap();
        for c in 0..w.model().num_choices() {
            assert_eq!(w.model().cost(ChoiceId::new(c), risk), 50.0, "choice {c}");
        }
        cfg.risk.gain = 0.0;
        let w = build_world(&g, &cfg).unwrap();
        assert!((0..w.model().num_choices()).all(|c| w.model().cost(ChoiceId::new(c), risk) == 1.0));
    }

    /// Scale check: the shipped map resampled to 1000 x 1000 cells gives 10^6 states and, with four moves
    /// except on the border, about 4 * 10^6 choices (under a second even in the dev profile).
    #[test]
    fn scale_1000_by_1000() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/maps/jacksboro_fault_dem.asc");
        let grid = Grid::read_asc(&path).unwrap().resample(1000, 1000).unwrap();
        let cfg = WorldConfig::new(Cell::new(0, 999), Rect::new(990..1000, 0..10));
        let t = std::time::Instant::now();
        let w = build_world(&grid, &cfg).unwrap();
        eprintln!("1000 x 1000 world built in {:.2?}", t.elapsed());
        assert_eq!(w.model().num_states(), 1_000_000);
        // Goal cells (100) have no choice; of the others, the 4 corners have 2 moves, border cells 3, the rest 4.
        // All choices: 4 * 10^6 - 4 * 1000 (each border side loses one move per cell); minus the goal's:
        // the 10 x 10 goal corner block has 4 * 100 - 2 * 10 = 380 moves.
        assert_eq!(w.model().num_choices(), 4_000_000 - 4_000 - 380);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0100), ..proptest::prelude::ProptestConfig::default() })]
        /// On random terrains with random obstacles: every choice's probabilities sum to 1; its successors are
        /// exactly the usable 4-neighbours of its cell; the intended target gets 1 - p + p/k with p recovered
        /// from the risk cost; and no obstacle is a state.
        #[test]
        fn random_worlds_have_the_documented_rows(
            nr in 2usize..7, nc in 2usize..7,
            cells in proptest::collection::vec((0.0f64..50.0, 0u8..5), 36),
        ) {
            let values: Vec<Option<f64>> = (0..nr * nc)
                .map(|i| if cells[i].1 == 0 && i != 0 && i != nr * nc - 1 { None } else { Some(cells[i].0) })
                .collect();
            let grid = Grid::new(nr, nc, 7.0, values).unwrap();
            let cfg = WorldConfig::new(Cell::new(0, 0), Rect::cell(Cell::new(nr - 1, nc - 1)));
            let w = match build_world(&grid, &cfg) {
                Ok(w) => w,
                // Obstacles may cut the start off or isolate it: a config error, never a panic.
                Err(Error::Config(_)) => return Ok(()),
                Err(e) => return Err(proptest::test_runner::TestCaseError::fail(e.to_string())),
            };
            let m = &w.model();
            for (i, v) in grid.values().iter().enumerate() {
                if v.is_none() {
                    proptest::prop_assert!(w.layout.state_of_cell[i].is_none());
                }
            }
            for s in 0..m.num_states() {
                let s = StateId::new(s);
                let cell = w.cell(s);
                let mut nbs: Vec<u32> = MOVES
                    .iter()
                    .filter_map(|&(_, dr, dc)| {
                        let r = cell.row.checked_add_signed(dr)?;
                        let c = cell.col.checked_add_signed(dc)?;
                        w.state(Cell::new(r, c)).map(|t| t.as_u32())
                    })
                    .collect();
                nbs.sort_unstable();
                let range = m.choice_range(s);
                proptest::prop_assert_eq!(range.len(), if m.is_goal(s) { 0 } else { nbs.len() });
                for c in range {
                    let c = ChoiceId::new(c);
                    let (ts, ps) = m.successors(c);
                    proptest::prop_assert_eq!(ts, &nbs[..]);
                    proptest::prop_assert!((ps.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                    let p = m.cost(c, CostId::new(0)) / cfg.risk.risk_scale;
                    let k = nbs.len() as f64;
                    let top = ps.iter().cloned().fold(0.0, f64::max);
                    proptest::prop_assert!((top - (1.0 - p + p / k)).abs() < 1e-12);
                    proptest::prop_assert!(p >= cfg.risk.p_min - 1e-15 && p <= cfg.risk.p_max + 1e-15);
                }
            }
        }
    }
}
