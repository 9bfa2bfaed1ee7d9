//! Bad inputs of GeoTIFF maps (`terrain.map = "map.tif"`; the table of [`super`]). The files are built here,
//! tag by tag, by a TIFF writer independent of the planner's (`terrain::geotiff::write_bands`): the 6 x 6 map
//! of [`super::map_asc`] (90 m cells, corner at the origin, rising to the east) with one change each.

use super::{Case, TERRAIN_TOML, case, map_asc, run_exp, terrain, text};

/// A TIFF field: tag, type (2 ASCII, 3 SHORT, 4 LONG, 12 DOUBLE), count, little-endian value bytes.
type Field = (u16, u16, u32, Vec<u8>);

fn shorts(tag: u16, v: &[u16]) -> Field {
    (tag, 3, v.len() as u32, v.iter().flat_map(|x| x.to_le_bytes()).collect())
}
fn longs(tag: u16, v: &[u32]) -> Field {
    (tag, 4, v.len() as u32, v.iter().flat_map(|x| x.to_le_bytes()).collect())
}
fn doubles(tag: u16, v: &[f64]) -> Field {
    (tag, 12, v.len() as u32, v.iter().flat_map(|x| x.to_le_bytes()).collect())
}
fn ascii(tag: u16, s: &str) -> Field {
    let mut b = s.as_bytes().to_vec();
    b.push(0);
    (tag, 2, b.len() as u32, b)
}

/// A little-endian TIFF of `width x height` pixels whose samples are `data` (one strip), with `bits`-bit
/// samples of `format` (1 unsigned, 2 signed, 3 float) and `fields` replacing or adding to the baseline tags.
fn tiff(width: u32, height: u32, bits: u16, format: u16, data: &[u8], fields: Vec<Field>) -> Vec<u8> {
    let mut all = vec![
        longs(256, &[width]),
        longs(257, &[height]),
        shorts(258, &[bits]),
        shorts(259, &[1]),
        shorts(262, &[1]),
        longs(273, &[8]),
        shorts(277, &[1]),
        longs(278, &[height]),
        longs(279, &[data.len() as u32]),
        shorts(339, &[format]),
    ];
    for f in fields {
        all.retain(|g| g.0 != f.0);
        all.push(f);
    }
    all.sort_by_key(|f| f.0);
    let mut out = b"II*\0".to_vec();
    let ifd = 8 + data.len() + data.len() % 2;
    out.extend_from_slice(&(ifd as u32).to_le_bytes());
    out.extend_from_slice(data);
    out.resize(ifd, 0);
    let mut extra = ifd + 2 + 12 * all.len() + 4;
    let mut tail = Vec::new();
    out.extend_from_slice(&(all.len() as u16).to_le_bytes());
    for (tag, kind, count, bytes) in &all {
        out.extend_from_slice(&tag.to_le_bytes());
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
        if bytes.len() <= 4 {
            let mut v = bytes.clone();
            v.resize(4, 0);
            out.extend_from_slice(&v);
        } else {
            out.extend_from_slice(&(extra as u32).to_le_bytes());
            tail.extend_from_slice(bytes);
            if bytes.len() % 2 == 1 {
                tail.push(0);
            }
            extra = ifd + 2 + 12 * all.len() + 4 + tail.len();
        }
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&tail);
    out
}

/// The map's elevations (row-major, row 0 north), as [`map_asc`] writes them.
fn elevations() -> Vec<f32> {
    let asc = map_asc();
    asc.lines().skip(6).flat_map(|l| l.split_whitespace().map(|v| v.parse::<f32>().unwrap())).collect()
}

/// The georeference of [`map_asc`]: 90 m cells, the north-western corner at (0, 540), projected, in metres.
fn georef() -> Vec<Field> {
    vec![
        doubles(33550, &[90.0, 90.0, 0.0]),
        doubles(33922, &[0.0, 0.0, 0.0, 0.0, 540.0, 0.0]),
        shorts(34735, &[1, 1, 0, 2, 1024, 0, 1, 1, 3076, 0, 1, 9001]),
    ]
}

/// The map as 32-bit floats with `change` applied to the samples and `fields` to the tags.
fn map(change: impl Fn(&mut Vec<f32>), fields: Vec<Field>) -> Vec<u8> {
    let mut v = elevations();
    change(&mut v);
    let data: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    let mut f = georef();
    f.extend(fields);
    tiff(6, 6, 32, 3, &data, f)
}

pub(super) fn cases() -> Vec<Case> {
    let exp = || text(&TERRAIN_TOML.replacen("map = \"map.asc\"", "map = \"map.tif\"", 1));
    let g = |name, tif: Vec<u8>, exit, words| {
        case("GeoTIFF", name, vec![("exp.toml", exp()), ("map.tif", tif)], run_exp(), exit, words)
    };
    let no_change = |_: &mut Vec<f32>| {};
    let i16_map: Vec<u8> = elevations().iter().flat_map(|&x| (x as i16).to_le_bytes()).collect();
    vec![
        g("the_map_as_float32", map(no_change, vec![]), 0, &[]),
        g("the_map_as_int16", tiff(6, 6, 16, 2, &i16_map, georef()), 0, &[]),
        g("nan_declared_nodata", map(|v| v[7] = f32::NAN, vec![ascii(42113, "nan")]), 0, &[]),
        g("not_a_tiff", text("II*\0 this is not a TIFF"), 2, &["map.tif: not a readable TIFF"]),
        g("text_named_tif", text("hello"), 2, &["map.tif:1:"]),
        g(
            "jpeg_compressed",
            map(no_change, vec![shorts(259, &[7])]),
            2,
            &["map.tif: compression 7 (JPEG) is not supported; expected none, LZW, Deflate or PackBits"],
        ),
        g(
            "no_geotransform",
            tiff(6, 6, 16, 2, &i16_map, vec![shorts(34735, &[1, 1, 0, 1, 1024, 0, 1, 1])]),
            2,
            &["map.tif: no geotransform (ModelPixelScaleTag and ModelTiepointTag, or ModelTransformationTag)"],
        ),
        g(
            "scale_without_tiepoint",
            tiff(6, 6, 16, 2, &i16_map, vec![doubles(33550, &[90.0, 90.0, 0.0])]),
            2,
            &["map.tif: ModelPixelScaleTag without ModelTiepointTag: no geotransform"],
        ),
        g(
            "rotated",
            tiff(
                6,
                6,
                16,
                2,
                &i16_map,
                vec![doubles(
                    34264,
                    &[90.0, 10.0, 0.0, 0.0, 10.0, -90.0, 0.0, 540.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                )],
            ),
            2,
            &["map.tif: the ModelTransformationTag rotates or shears the raster"],
        ),
        g(
            "south_up",
            map(no_change, vec![doubles(33550, &[90.0, -90.0, 0.0])]),
            2,
            &["map.tif: the cell height is -90; expected a positive number", "south-up"],
        ),
        g(
            "zero_cell_width",
            map(no_change, vec![doubles(33550, &[0.0, 90.0, 0.0])]),
            2,
            &["map.tif: the cell width is 0; expected a positive number"],
        ),
        g(
            "huge_declared_size",
            tiff(1_000_000, 1_000_000, 16, 2, &i16_map, georef()),
            2,
            &["map.tif: the image is 1000000 x 1000000 pixels, more than the limit of 25000000 cells"],
        ),
        g(
            "truncated_samples",
            map(no_change, vec![longs(273, &[100_000])]),
            2,
            &["map.tif: cannot decode the samples"],
        ),
        g(
            "nan_elevation",
            map(|v| v[8] = f32::NAN, vec![]),
            2,
            &["map.tif: the elevation at row 1, column 2 is NaN; expected a number (declare GDAL_NODATA nan"],
        ),
        g(
            "infinite_elevation",
            map(|v| v[0] = f32::INFINITY, vec![]),
            2,
            &["map.tif: the elevation at row 0, column 0 is inf; expected a number"],
        ),
        g(
            "nodata_not_a_number",
            map(no_change, vec![ascii(42113, "none")]),
            2,
            &["map.tif: GDAL_NODATA is 'none'; expected a number"],
        ),
        g(
            "two_bands",
            map(
                |v| {
                    let w = v.clone();
                    v.extend(w);
                },
                vec![shorts(277, &[2]), shorts(258, &[32, 32]), shorts(339, &[3, 3])],
            ),
            2,
            &["map.tif: the image has 2 bands (samples per pixel); expected one band of elevations"],
        ),
        g(
            "geocentric",
            map(no_change, vec![shorts(34735, &[1, 1, 0, 1, 1024, 0, 1, 3])]),
            2,
            &["map.tif: GTModelTypeGeoKey is 3; expected 1 (projected) or 2 (geographic)"],
        ),
        g(
            "unknown_linear_unit",
            map(no_change, vec![shorts(34735, &[1, 1, 0, 2, 1024, 0, 1, 1, 3076, 0, 1, 9036])]),
            2,
            &["map.tif: ProjLinearUnitsGeoKey is 9036; expected 9001 (metre), 9002 (foot) or 9003"],
        ),
        g(
            "bad_geokey_directory",
            map(no_change, vec![shorts(34735, &[1, 1, 0, 5, 1024, 0, 1, 1])]),
            2,
            &["map.tif: GeoKeyDirectoryTag declares 5 keys but holds 1"],
        ),
    ]
    .into_iter()
    .chain(places())
    .collect()
}

/// Places in map coordinates (`start`, `goal`, regions as `x` and `y`) on the 6 x 6 map, which spans x and y
/// from 0 to 540 (cell centres at 45, 135, ..., 495).
fn places() -> Vec<Case> {
    let start = "start = { row = 0, col = 5 }";
    let goal = "goal = { row = 5, col = 0 }";
    let region = "letter = \"B\"\nrows = [0, 3]\ncols = [0, 3]";
    let p = |name, from: &str, to: &str, exit, words| {
        case("map coordinates", name, vec![("exp.toml", terrain(from, to))], run_exp(), exit, words)
    };
    vec![
        p("start_and_goal_as_points", goal, "goal = { x = 10, y = 10 }", 0, &[]),
        p("region_as_coordinates", region, "letter = \"B\"\nx = [0, 270]\ny = [270, 540]", 0, &[]),
        p(
            "start_outside",
            start,
            "start = { x = 1000, y = 10 }",
            2,
            &[
                "exp.toml: terrain.start: the point (1000, 10) is outside the map: the 6 x 6 grid spans x 0 to 540 and y 0 to 540",
            ],
        ),
        p(
            "start_half_given",
            start,
            "start = { x = 10 }",
            2,
            &["exp.toml:4: expected { row, col } (a cell) or { x, y } (a point in map coordinates)"],
        ),
        p("goal_mixed", goal, "goal = { row = 5, x = 10 }", 2, &["exp.toml:5: expected { row, col } (a cell), { rows"]),
        p(
            "goal_between_centres",
            goal,
            "goal = { x = [10, 20], y = [10, 20] }",
            2,
            &["exp.toml: terrain.goal: x = [10.0, 20.0], y = [10.0, 20.0] contains no cell centre"],
        ),
        p(
            "goal_reversed",
            goal,
            "goal = { x = [100, 0], y = [0, 100] }",
            2,
            &["exp.toml: terrain.goal: x = [100.0, 0.0], y = [0.0, 100.0]: expected [low, high] ranges"],
        ),
        p(
            "region_cells_and_coordinates",
            region,
            "letter = \"B\"\nrows = [0, 3]\ncols = [0, 3]\nx = [0, 270]",
            2,
            &[
                "exp.toml: terrain.region[0]: expected either `rows` and `cols` (cells) or `x` and `y` (map coordinates)",
            ],
        ),
    ]
}
