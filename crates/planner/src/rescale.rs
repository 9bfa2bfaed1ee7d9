//! Rescaling a terrain experiment to another grid size: the start, goal and regions move with the grid, and
//! cost bounds can scale with the start-goal distance. Used by `--size`, the pruning sweep and the scaling
//! benchmark.

use terrain::{Cell, Rect};

use crate::Error;
use crate::experiment::{CellConfig, Experiment, GoalConfig, ModelSource, PlaceConfig, RectConfig, SizeConfig};

/// The cell of a `to` = (rows, cols) grid that corresponds to cell `c` of a `from` grid: indices scale
/// linearly from `0..=n-1` to `0..=m-1` (rounded), so that edge and corner cells stay on the same edge or
/// corner. ([`Cell::rescale`] maps cell centres instead, which moves a corner cell inwards when the grid grows:
/// the start would leave the top-right corner.)
pub fn rescale_cell(c: Cell, from: (usize, usize), to: (usize, usize)) -> Cell {
    let axis = |i: usize, a: usize, b: usize| {
        if a <= 1 || b <= 1 {
            return 0;
        }
        ((i.min(a - 1) as f64 * (b - 1) as f64 / (a - 1) as f64).round() as usize).min(b - 1)
    };
    Cell::new(axis(c.row, from.0, to.0), axis(c.col, from.1, to.1))
}

/// Rescales a terrain experiment to a `rows x cols` grid: sets `terrain.size`, moves the start and goal cells
/// with [`rescale_cell`] and the goal and region rectangles with [`Rect::rescale`]; with `scale_bounds`,
/// multiplies every cost bound by the ratio of the start-goal Manhattan distances (new / old). Returns that
/// ratio.
///
/// # Errors
/// [`Error::Field`] if `exp` is not a terrain experiment, has neither `size` nor `window` (so its grid size
/// is unknown), or uses a `label_raster` (a raster has a fixed size).
pub fn rescale(exp: &mut Experiment, rows: usize, cols: usize, scale_bounds: bool) -> Result<f64, Error> {
    let file = exp.file_name();
    let bad = |field: &str, m: &str| {
        Err(Error::Field { file: file.clone(), field: field.to_string(), message: m.to_string() })
    };
    let ModelSource::Terrain(t) = &mut exp.model else {
        return bad("terrain", "only a `[terrain]` experiment can be rescaled, this one has a `[model]` table");
    };
    let from = match (t.size, t.window) {
        (Some(s), _) => (s.rows, s.cols),
        (None, Some(w)) => (w.rows, w.cols),
        (None, None) => return bad("terrain.size", "expected the base grid size (`size = { rows, cols }`)"),
    };
    if from.0 == 0 || from.1 == 0 {
        return bad("terrain.size", &format!("{} x {} is empty", from.0, from.1));
    }
    if t.label_raster.is_some() {
        return bad("terrain.label_raster", "a label raster has a fixed size and cannot be rescaled; use rectangles");
    }
    if rows.checked_mul(cols).is_none_or(|n| n > crate::experiment::MAX_GRID_CELLS) {
        return bad(
            "terrain.size",
            &format!("{rows} x {cols} cells is more than the limit of {} cells", crate::experiment::MAX_GRID_CELLS),
        );
    }
    let to = (rows, cols);
    let cell = |c: CellConfig| {
        let r = rescale_cell(Cell::new(c.row, c.col), from, to);
        CellConfig { row: r.row, col: r.col }
    };
    let rect = |r: &[usize; 2], c: &[usize; 2]| Rect::new(r[0]..r[1], c[0]..c[1]).rescale(from, to);
    // Places in map coordinates stay where they are on the ground; the bounds scale with a distance in cells,
    // so they need the start and the goal in cells.
    let centre = |g: &GoalConfig| match g {
        GoalConfig::Cell(c) => Some((c.row as f64, c.col as f64)),
        GoalConfig::Rect(r) => {
            Some(((r.rows[0] + r.rows[1]) as f64 / 2.0 - 0.5, (r.cols[0] + r.cols[1]) as f64 / 2.0 - 0.5))
        }
        GoalConfig::Point(_) | GoalConfig::Area(_) => None,
    };
    let start_cell = |p: PlaceConfig| match p {
        PlaceConfig::Cell(c) => Some(c),
        PlaceConfig::Point(_) => None,
    };
    let manhattan = |s: PlaceConfig, g: &GoalConfig| {
        let (s, g) = (start_cell(s)?, centre(g)?);
        Some((s.row as f64 - g.0).abs() + (s.col as f64 - g.1).abs())
    };
    let old_distance = manhattan(t.start, &t.goal);
    if scale_bounds && old_distance.is_none() {
        return bad(
            "terrain.start",
            "the cost bounds scale with the start-goal distance in cells, which needs the start and the goal in \
             cells ({ row, col }), not in map coordinates",
        );
    }
    t.size = Some(SizeConfig { rows, cols });
    if let PlaceConfig::Cell(c) = t.start {
        t.start = PlaceConfig::Cell(cell(c));
    }
    t.goal = match &t.goal {
        GoalConfig::Cell(c) => GoalConfig::Cell(cell(*c)),
        GoalConfig::Rect(r) => {
            let n = rect(&r.rows, &r.cols);
            GoalConfig::Rect(RectConfig { rows: [n.rows.start, n.rows.end], cols: [n.cols.start, n.cols.end] })
        }
        g @ (GoalConfig::Point(_) | GoalConfig::Area(_)) => g.clone(),
    };
    for reg in &mut t.region {
        if let (Some(r), Some(c)) = (reg.rows, reg.cols) {
            let n = rect(&r, &c);
            reg.rows = Some([n.rows.start, n.rows.end]);
            reg.cols = Some([n.cols.start, n.cols.end]);
        }
    }
    let ratio = match (old_distance, manhattan(t.start, &t.goal)) {
        (Some(old), Some(new)) if old > 0.0 => new / old,
        _ => 1.0,
    };
    if scale_bounds {
        for b in &mut exp.bounds {
            b.max *= ratio;
        }
        // Budgets of chance bounds and specs move as the expected-cost bounds do.
        for c in &mut exp.chance {
            c.budget.budget *= ratio;
        }
        for w in exp.specs.iter_mut().filter_map(|s| s.within.as_mut()) {
            w.budget *= ratio;
        }
    }
    Ok(ratio)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A terrain experiment shaped like configs/paper.toml (50 x 51 grid, start top right, goal bottom left).
    const BASE: &str = r#"
[terrain]
map = "maps/jacksboro_fault_dem.asc"
size = { rows = 50, cols = 51 }
start = { row = 0, col = 50 }
goal = { row = 49, col = 0 }
[[terrain.region]]
letter = "D"
rows = [5, 10]
cols = [16, 20]
[[terrain.region]]
letter = "B"
rows = [0, 1]
cols = [0, 1]
[spec]
language = "(A+B+C)*D(D+C)*"
min_probability = 0.7
[objective]
minimize = "risk"
[[bound]]
cost = "length"
max = 140.0
"#;

    fn base() -> Experiment {
        Experiment::from_toml(BASE, std::path::Path::new("b.toml")).unwrap()
    }

    fn terrain(exp: &Experiment) -> &crate::experiment::TerrainConfig {
        match &exp.model {
            ModelSource::Terrain(t) => t,
            _ => panic!("a terrain experiment"),
        }
    }

    #[test]
    fn cells_keep_their_corners() {
        // Index i of n cells goes to round(i * (m - 1) / (n - 1)): corners are fixed points of the map.
        let (from, down, up) = ((50, 51), (12, 12), (300, 300));
        assert_eq!(rescale_cell(Cell::new(0, 50), from, down), Cell::new(0, 11));
        assert_eq!(rescale_cell(Cell::new(49, 0), from, down), Cell::new(11, 0));
        assert_eq!(rescale_cell(Cell::new(0, 50), from, up), Cell::new(0, 299));
        assert_eq!(rescale_cell(Cell::new(49, 0), from, up), Cell::new(299, 0));
        // An interior cell: 25 * 299 / 49 = 152.55 -> 153, 25 * 299 / 50 = 149.5 -> 150 (round half away).
        assert_eq!(rescale_cell(Cell::new(25, 25), from, up), Cell::new(153, 150));
        // terrain's centre mapping would move the corner inwards when growing: (0.5 * 300 / 50) = row 3.
        assert_eq!(Cell::new(0, 50).rescale(from, up).row, 3);
        // Degenerate axes do not divide by zero.
        assert_eq!(rescale_cell(Cell::new(0, 0), (1, 1), (5, 5)), Cell::new(0, 0));
    }

    #[test]
    fn rescale_moves_start_goal_regions_and_bounds() {
        let mut exp = base();
        let ratio = rescale(&mut exp, 12, 12, true).unwrap();
        let t = terrain(&exp);
        assert_eq!((t.size.unwrap().rows, t.size.unwrap().cols), (12, 12));
        assert_eq!(t.start, PlaceConfig::Cell(CellConfig { row: 0, col: 11 }));
        match &t.goal {
            GoalConfig::Cell(c) => assert_eq!((c.row, c.col), (11, 0)),
            _ => panic!("the goal stays a cell"),
        }
        // D rows [5, 10] -> [round(1.2), round(2.4)] = [1, 2]; cols [16, 20] -> [round(3.76), round(4.71)] = [4, 5].
        assert_eq!((t.region[0].rows, t.region[0].cols), (Some([1, 2]), Some([4, 5])));
        // B [0, 1] x [0, 1] -> [0, round(0.24)] = [0, 0] would be empty: Rect::rescale keeps one cell.
        assert_eq!((t.region[1].rows, t.region[1].cols), (Some([0, 1]), Some([0, 1])));
        // Manhattan start-goal distance 49 + 50 = 99 -> 11 + 11 = 22; the bound scales by 22 / 99.
        assert!((ratio - 22.0 / 99.0).abs() < 1e-12, "{ratio}");
        assert!((exp.bounds[0].max - 140.0 * 22.0 / 99.0).abs() < 1e-9, "{}", exp.bounds[0].max);

        let mut exp = base();
        rescale(&mut exp, 300, 300, false).unwrap();
        assert_eq!(exp.bounds[0].max, 140.0, "bounds stay without scale_bounds");
        let t = terrain(&exp);
        assert_eq!(t.start, PlaceConfig::Cell(CellConfig { row: 0, col: 299 }));
    }

    #[test]
    fn rescale_rejects_what_it_cannot_scale() {
        let load = |text: &str| Experiment::from_toml(text, std::path::Path::new("b.toml")).unwrap();
        let mut exp = load(&BASE.replace("size = { rows = 50, cols = 51 }\n", ""));
        let err = rescale(&mut exp, 12, 12, false).unwrap_err().to_string();
        assert_eq!(err, "b.toml: terrain.size: expected the base grid size (`size = { rows, cols }`)");
        let mut exp = load(&BASE.replace(
            "[[terrain.region]]\nletter = \"D\"",
            "label_raster = \"r.asc\"\n[[terrain.region]]\nletter = \"D\"",
        ));
        let err = rescale(&mut exp, 12, 12, false).unwrap_err().to_string();
        assert!(err.starts_with("b.toml: terrain.label_raster: "), "{err}");
    }
}
