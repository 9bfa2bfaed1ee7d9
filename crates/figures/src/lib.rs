//! The figures of the planner, each written as PNG and SVG: the world maps of a terrain run (the terrain, the
//! risk map, the regions, trajectories, the policy), trade-off curves and heat maps, log-log plots and
//! histograms.
//!
//! Every function takes a *path stem* (`out/terrain` writes `out/terrain.png` and `out/terrain.svg`; the
//! directory must exist) and returns the files written. The data comes in as plain numbers, cells and the
//! grid world's [`terrain::Layout`]: this crate knows nothing of plans or reports, and nothing below it knows
//! plotters. Text uses the DejaVu Sans font shipped in `assets/`, so drawing needs no system font.
//!
//! | file | draws |
//! | --- | --- |
//! | `maps.rs` | [`plot_terrain`], [`plot_risk`], [`plot_regions`], [`plot_trajectories`] |
//! | `policy.rs` | [`plot_policy`] (a map too, with arrows and occupation shading) |
//! | `curves.rs` | [`plot_curve`] ([`CurvePlot`]) and [`plot_heatmap`] ([`HeatmapPlot`]) |
//! | `loglog.rs` | [`plot_loglog`] |
//! | `histograms.rs` | [`plot_histograms`] |
//! | `map.rs` | the renderer the maps share: raster layers, axes, overlays, hillshade |
//! | `style.rs`, `panel.rs` | the font, rendering to both formats, colour ramps, ticks; colour bars and legends |
//!
//! # Example
//! ```no_run
//! let series = vec![("quadratic", vec![(1.0, 1.0), (10.0, 100.0), (100.0, 10_000.0)])];
//! let files = figures::plot_loglog("y = x^2", "x", "y", &series, std::path::Path::new("out/square"))?;
//! assert_eq!(files.len(), 2); // out/square.png, out/square.svg
//! # Ok::<(), figures::Error>(())
//! ```
#![deny(missing_docs)]

mod curves;
mod error;
mod histograms;
mod loglog;
mod map;
mod maps;
mod panel;
mod policy;
mod style;
#[cfg(test)]
mod testutil;

pub use curves::{CurvePlot, HeatmapPlot, Polyline, plot_curve, plot_heatmap};
pub use error::Error;
pub use histograms::{Budget, plot_histograms, plot_histograms_with_budgets};
pub use loglog::plot_loglog;
pub use maps::{plot_regions, plot_risk, plot_terrain, plot_trajectories};
pub use policy::{MAX_ARROWS_PER_SIDE, POLICY_VISIT_FLOOR, plot_policy};
