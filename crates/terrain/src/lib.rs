//! World builder for the paper's experiment: ESRI ASCII elevation grids to risk-aware grid LCMDPs.
//!
//! The pipeline is: read a terrain ([`Grid::read_asc`]), cut a [`Grid::window`] and/or [`Grid::resample`] it
//! to the size wanted (the same terrain from a few hundred cells to millions), describe the task in a
//! [`WorldConfig`] (the [`RiskModel`], the [`Regions`] that label cells A, B, C, D, the start [`Cell`] and the
//! goal [`Rect`]), and [`build_world`]: the [`World`] holds the [`lcmdp::Lcmdp`] (four moves `up`, `down`,
//! `left`, `right`; costs `risk` and `length`; labels the region letters plus `init` and `goal`) and the maps
//! between cells and states (the [`Layout`], which is also what the `figures` crate draws its maps from).
//!
//! A move fails with a probability that grows with the grade to the target cell (see [`RiskModel`]); on
//! failure the robot lands on a uniformly chosen 4-neighbour. This is DESIGN.md section 8 and the
//! experiment of Feyzabadi & Carpin.
//!
//! # Example
//! A 3 x 3 terrain with a 10 m bump in the middle, start top right, goal bottom left, region D on the
//! bottom row:
//! ```
//! use terrain::{Cell, Grid, Rect, Region, WorldConfig, build_world};
//!
//! let text = "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 10\n0 0 0\n0 10 0\n0 0 0\n";
//! let grid = Grid::parse_asc(text, "bump.asc")?;
//! let mut config = WorldConfig::new(Cell::new(0, 2), Rect::cell(Cell::new(2, 0)));
//! config.regions.rects.push(Region { letter: 'D', rect: Rect::new(2..3, 0..3) });
//! let world = build_world(&grid, &config)?;
//! let model = world.model();
//! // 3 corners x 2 moves + 4 edge cells x 3 + the centre 4 = 22 (the goal corner absorbs: no choice).
//! assert_eq!((model.num_states(), model.num_choices()), (9, 22));
//! assert_eq!(model.cost_names(), ["risk", "length"]);
//! // From the start, "down" climbs nothing: p_fail = p_min = 0.01, so the risk cost is 100 * 0.01 = 1.
//! let s = world.state(Cell::new(0, 2)).unwrap();
//! let c = model.choice_range(s).start;
//! assert_eq!(model.action_name(lcmdp::ChoiceId::new(c)), "down");
//! assert!((model.cost(lcmdp::ChoiceId::new(c), lcmdp::CostId::new(0)) - 1.0).abs() < 1e-12);
//! assert_eq!(model.labels().state_props(s).collect::<Vec<_>>(), ["A", "init"]);
//!
//! // Errors name the file and line.
//! let err = Grid::parse_asc("ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 x1\n", "map.asc");
//! assert_eq!(err.unwrap_err().to_string(), "map.asc:6: expected a number, found 'x1'");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod error;
pub mod geojson;
pub mod geotiff;
mod grid;
mod regions;
mod risk;
mod world;

pub use error::{ConfigError, Error, GridError, LetterSource, RectSource};
pub use geojson::PolygonRegion;
pub use grid::{Crs, Grid};
pub use regions::{Cell, LabelRaster, Rect, Region, Regions};
pub use risk::RiskModel;
pub use world::{Layout, MOVES, World, WorldConfig, build_world};
