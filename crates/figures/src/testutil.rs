//! Helpers of the unit tests: an output folder, the checks of a written figure, the paper's world.

use std::path::{Path, PathBuf};

use terrain::{Cell, Grid, Rect, Region, World, WorldConfig, build_world};

pub(crate) fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("figures-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub(crate) fn check_files(files: &[PathBuf], min_png: u64) {
    assert_eq!(files.len(), 2);
    let png = std::fs::read(&files[0]).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() as u64 > min_png, "{:?}: {}", files[0], png.len());
    let svg = std::fs::read_to_string(&files[1]).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("data:image/png;base64,"), "{:?}", files[1]);
    assert!(svg.len() < 3_000_000, "{:?} is {} bytes: the raster should be one embedded image", files[1], svg.len());
}

/// The paper's setting on the shipped map: the whole Jacksboro terrain resampled to 50 x 51 cells, start
/// top right, goal bottom left (Manhattan distance 49 + 50 = 99, as in the paper), regions A-D.
pub(crate) fn paper_world() -> World {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/maps/jacksboro_fault_dem.asc");
    let grid = Grid::read_asc(&path).unwrap().resample(50, 51).unwrap();
    let mut cfg = WorldConfig::new(Cell::new(0, 50), Rect::cell(Cell::new(49, 0)));
    cfg.regions.rects = vec![
        Region { letter: 'B', rect: Rect::new(0..25, 0..25) },
        Region { letter: 'C', rect: Rect::new(25..50, 25..51) },
        Region { letter: 'D', rect: Rect::new(30..50, 0..20) },
    ];
    build_world(&grid, &cfg).unwrap()
}
