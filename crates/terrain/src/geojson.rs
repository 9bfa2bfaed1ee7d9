//! GeoJSON in and out: region polygons read from a file (rasterised by cell centre in [`crate::Regions`]),
//! and the world's regions and paths written as GeoJSON in the map's coordinates, for GIS tools.
//!
//! Coordinates are the map's own (those of the ESRI grid's `xllcorner`, `yllcorner` and `cellsize`): GeoJSON
//! (RFC 7946) means longitude and latitude on WGS 84, which is what the shipped map uses (NAD83 geographic,
//! within a metre of WGS 84); for a projected map the files carry its eastings and northings, and a GIS tool
//! must be told the map's CRS.

use std::path::Path;

use serde_json::{Map, Value, json};

use crate::{Cell, Error, Grid};

/// The largest GeoJSON file read (bytes).
pub const MAX_GEOJSON_BYTES: u64 = 256 << 20;

/// A polygon (with holes) that labels the cells whose centres lie inside it, in the map's coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct PolygonRegion {
    /// The region's letter.
    pub letter: char,
    /// The outer ring, then the holes; each ring closed (its first position repeated last).
    pub rings: Vec<Vec<[f64; 2]>>,
    /// Where it came from, for messages: `regions.geojson: features[2]`.
    pub source: String,
}

/// The cell-centre coordinates of a grid: the map's `x` (easting or longitude) of column `col`'s centre and
/// `y` (northing or latitude) of row `row`'s centre (row 0 north).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Georef {
    xll: f64,
    yll: f64,
    dx: f64,
    dy: f64,
    nrows: usize,
    ncols: usize,
}

impl Georef {
    pub(crate) fn of(grid: &Grid) -> Georef {
        Georef {
            xll: grid.xll(),
            yll: grid.yll(),
            dx: grid.cellsize(),
            dy: grid.cellsize_y(),
            nrows: grid.nrows(),
            ncols: grid.ncols(),
        }
    }

    fn x(&self, col: f64) -> f64 {
        self.xll + col * self.dx
    }

    /// `y` of the edge `row` rows below the northern edge.
    fn y(&self, row: f64) -> f64 {
        self.yll + (self.nrows as f64 - row) * self.dy
    }

    /// The ring of the cell's four corners (counter-clockwise, as RFC 7946 asks of outer rings).
    fn cell_ring(&self, rows: (usize, usize), cols: (usize, usize)) -> Vec<[f64; 2]> {
        let (x0, x1) = (self.x(cols.0 as f64), self.x(cols.1 as f64));
        let (y0, y1) = (self.y(rows.1 as f64), self.y(rows.0 as f64));
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
    }
}

impl PolygonRegion {
    /// Sets `letters[i]` to this polygon's letter byte for every cell whose centre lies inside it (even-odd
    /// rule over all its rings, so holes are left out; a centre on a left edge is inside, on a right edge
    /// outside). Returns how many cells it labelled.
    pub(crate) fn fill(&self, letter: u8, g: &Georef, letters: &mut [u8]) -> usize {
        let mut filled = 0;
        let mut xs = Vec::new();
        for row in 0..g.nrows {
            let y = g.y(row as f64 + 0.5);
            xs.clear();
            for ring in &self.rings {
                for e in ring.windows(2) {
                    let ([x0, y0], [x1, y1]) = (e[0], e[1]);
                    if (y0 <= y && y < y1) || (y1 <= y && y < y0) {
                        xs.push(x0 + (y - y0) / (y1 - y0) * (x1 - x0));
                    }
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                // Columns whose centre x lies in [pair[0], pair[1]).
                let first = ((pair[0] - g.xll) / g.dx - 0.5).ceil().max(0.0);
                let end = ((pair[1] - g.xll) / g.dx - 0.5).ceil().min(g.ncols as f64);
                if first >= end {
                    continue;
                }
                let (first, end) = (first as usize, end as usize);
                letters[row * g.ncols + first..row * g.ncols + end].fill(letter);
                filled += end - first;
            }
        }
        filled
    }
}

/// Reads the polygons of a GeoJSON file (a `FeatureCollection` of `Polygon` and `MultiPolygon` features, or
/// one such `Feature`), each labelled by the string property `property`, which must be one ASCII letter.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read or is larger than [`MAX_GEOJSON_BYTES`]; [`Error::GeoJson`]
/// naming the file and the feature for anything else: not JSON, another GeoJSON type, a geometry that is not
/// a polygon, a ring with fewer than four positions, not closed or with a coordinate that is not a finite
/// number, a missing property or one that is not a letter.
pub fn read_regions(path: &Path, property: &str) -> Result<Vec<PolygonRegion>, Error> {
    let file = path.display().to_string();
    let bytes = lcmdp::files::read_bounded(path, MAX_GEOJSON_BYTES)
        .map_err(|source| Error::Io { file: file.clone(), source })?;
    let value: Value = serde_json::from_slice(&bytes)
        .map_err(|e| Error::GeoJson { file: file.clone(), msg: format!("not JSON: {e}") })?;
    parse_regions(&value, &file, property)
}

/// [`read_regions`] on a parsed document; `file` names it in messages.
///
/// # Errors
/// As [`read_regions`].
pub fn parse_regions(value: &Value, file: &str, property: &str) -> Result<Vec<PolygonRegion>, Error> {
    let bad = |msg: String| Error::GeoJson { file: file.to_string(), msg };
    let kind = value.get("type").and_then(Value::as_str);
    let features: Vec<(String, &Value)> = match kind {
        Some("FeatureCollection") => match value.get("features").and_then(Value::as_array) {
            Some(list) => list.iter().enumerate().map(|(i, f)| (format!("features[{i}]"), f)).collect(),
            None => return Err(bad("features: missing or not an array".into())),
        },
        Some("Feature") => vec![("the feature".to_string(), value)],
        Some(other) => {
            return Err(bad(format!("type: '{other}', expected a FeatureCollection or a Feature of polygons")));
        }
        None => return Err(bad("type: missing, expected \"FeatureCollection\" or \"Feature\"".into())),
    };
    if features.is_empty() {
        return Err(bad("features: empty, expected at least one polygon".into()));
    }
    let mut out = Vec::new();
    for (name, f) in features {
        let at = |msg: String| bad(format!("{name}: {msg}"));
        if f.get("type").and_then(Value::as_str) != Some("Feature") {
            return Err(at("type: expected \"Feature\"".into()));
        }
        let letter = match f.get("properties").and_then(|p| p.get(property)) {
            None | Some(Value::Null) => return Err(at(format!("properties: no '{property}', the region's letter"))),
            Some(Value::String(s)) if s.len() == 1 && s.as_bytes()[0].is_ascii_alphabetic() => s.as_bytes()[0] as char,
            Some(v) => return Err(at(format!("properties.{property}: {v}, expected one ASCII letter (\"B\")"))),
        };
        let Some(geometry) = f.get("geometry").filter(|g| !g.is_null()) else {
            return Err(at("geometry: missing".into()));
        };
        let coordinates = geometry.get("coordinates");
        let polygons: Vec<(String, &Value)> = match (geometry.get("type").and_then(Value::as_str), coordinates) {
            (Some("Polygon"), Some(c)) => vec![(name.clone(), c)],
            (Some("MultiPolygon"), Some(Value::Array(parts))) => {
                parts.iter().enumerate().map(|(k, c)| (format!("{name}.coordinates[{k}]"), c)).collect()
            }
            (Some(t @ ("Polygon" | "MultiPolygon")), _) => {
                return Err(at(format!("geometry.coordinates: missing or not the array of a {t}")));
            }
            (Some(t), _) => return Err(at(format!("geometry.type: '{t}', expected \"Polygon\" or \"MultiPolygon\""))),
            (None, _) => return Err(at("geometry.type: missing".into())),
        };
        for (source, c) in polygons {
            let rings = rings(c).map_err(|msg| bad(format!("{source}: {msg}")))?;
            out.push(PolygonRegion { letter, rings, source: format!("{file}: {source}") });
        }
    }
    Ok(out)
}

/// The rings of a polygon's `coordinates`, checked.
fn rings(c: &Value) -> Result<Vec<Vec<[f64; 2]>>, String> {
    let Some(list) = c.as_array().filter(|l| !l.is_empty()) else {
        return Err("coordinates: expected a non-empty array of rings".into());
    };
    let mut rings = Vec::with_capacity(list.len());
    for (j, ring) in list.iter().enumerate() {
        let Some(positions) = ring.as_array() else { return Err(format!("ring {j}: not an array of positions")) };
        let mut points = Vec::with_capacity(positions.len());
        for (k, p) in positions.iter().enumerate() {
            let xy = p.as_array().filter(|a| a.len() >= 2).and_then(|a| Some([a[0].as_f64()?, a[1].as_f64()?]));
            match xy {
                Some([x, y]) if x.is_finite() && y.is_finite() => points.push([x, y]),
                _ => return Err(format!("ring {j}, position {k}: {p}, expected [x, y] of finite numbers")),
            }
        }
        if points.len() < 4 {
            return Err(format!("ring {j}: {} positions, expected at least 4 (a closed ring)", points.len()));
        }
        let (first, last) = (points[0], points[points.len() - 1]);
        if first != last {
            return Err(format!(
                "ring {j} is not closed: it starts at [{}, {}] and ends at [{}, {}] (RFC 7946 repeats the first \
                 position last)",
                first[0], first[1], last[0], last[1]
            ));
        }
        rings.push(points);
    }
    Ok(rings)
}

/// The world's regions as GeoJSON: one `Polygon` feature per run of cells of one letter along a row, merged
/// with the runs below it that span the same columns (so a rectangle is one feature), with the properties
/// `letter`, `rows` and `cols` (half-open cell ranges, as in the experiment file).
pub fn regions_geojson(grid: &Grid, letters: &[u8]) -> Value {
    let g = Georef::of(grid);
    // Open rectangles: (first row, cols, letter), extended while the next row has the same run.
    let mut open: Vec<(usize, (usize, usize), u8)> = Vec::new();
    let mut done: Vec<(usize, usize, (usize, usize), u8)> = Vec::new();
    for row in 0..=g.nrows {
        let mut runs = Vec::new();
        if row < g.nrows {
            let line = &letters[row * g.ncols..(row + 1) * g.ncols];
            let mut start = 0;
            for col in 1..=g.ncols {
                if col == g.ncols || line[col] != line[start] {
                    runs.push(((start, col), line[start]));
                    start = col;
                }
            }
        }
        let mut still = Vec::new();
        for (first, cols, letter) in open.drain(..) {
            if let Some(i) = runs.iter().position(|&r| r == (cols, letter)) {
                runs.swap_remove(i);
                still.push((first, cols, letter));
            } else {
                done.push((first, row, cols, letter));
            }
        }
        still.extend(runs.into_iter().map(|(cols, letter)| (row, cols, letter)));
        open = still;
    }
    done.sort_by_key(|&(r0, _, (c0, _), l)| (l, r0, c0));
    let features: Vec<Value> = done
        .into_iter()
        .map(|(r0, r1, (c0, c1), l)| {
            feature(
                json!({"type": "Polygon", "coordinates": [g.cell_ring((r0, r1), (c0, c1))]}),
                json!({"letter": (l as char).to_string(), "rows": [r0, r1], "cols": [c0, c1]}),
            )
        })
        .collect();
    json!({"type": "FeatureCollection", "features": features})
}

/// Paths over the grid as GeoJSON: one `LineString` feature per path through its cells' centres, with the
/// properties `index` and `steps` (a path of one cell is a `Point`).
pub fn paths_geojson(grid: &Grid, paths: &[Vec<Cell>]) -> Value {
    let g = Georef::of(grid);
    let centre = |c: &Cell| [g.x(c.col as f64 + 0.5), g.y(c.row as f64 + 0.5)];
    let features: Vec<Value> = paths
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let coords: Vec<[f64; 2]> = p.iter().map(centre).collect();
            let geometry = match coords.len() {
                1 => json!({"type": "Point", "coordinates": coords[0]}),
                _ => json!({"type": "LineString", "coordinates": coords}),
            };
            feature(geometry, json!({"index": i, "steps": p.len().saturating_sub(1)}))
        })
        .collect();
    json!({"type": "FeatureCollection", "features": features})
}

fn feature(geometry: Value, properties: Value) -> Value {
    let mut f = Map::new();
    f.insert("type".into(), "Feature".into());
    f.insert("geometry".into(), geometry);
    f.insert("properties".into(), properties);
    Value::Object(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 x 5 grid of unit cells with its lower-left corner at (10, 20): cell (row r, col c) spans x in
    /// [10 + c, 11 + c] and y in [23 - r, 24 - r].
    fn grid() -> Grid {
        Grid::new(4, 5, 1.0, vec![Some(0.0); 20]).unwrap().with_corner(10.0, 20.0)
    }

    fn square(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
        vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
    }

    fn fill(p: &PolygonRegion) -> String {
        let g = grid();
        let mut letters = vec![b'.'; 20];
        p.fill(b'B', &Georef::of(&g), &mut letters);
        String::from_utf8(letters).unwrap()
    }

    #[test]
    fn a_rectangle_on_cell_edges_fills_its_cells() {
        // x in [11, 14], y in [21, 23]: columns 1..4, rows 1..3 (y 23 is row 1's northern edge).
        let p = PolygonRegion { letter: 'B', rings: vec![square(11.0, 21.0, 14.0, 23.0)], source: String::new() };
        assert_eq!(fill(&p), ".....\n.BBB.\n.BBB.\n.....".replace('\n', ""));
    }

    #[test]
    fn holes_and_triangles_by_cell_centre() {
        // The whole grid minus a hole around cell (1, 2) (centre 12.5, 22.5).
        let outer = square(10.0, 20.0, 15.0, 24.0);
        let hole = square(12.2, 22.2, 12.8, 22.8);
        let p = PolygonRegion { letter: 'B', rings: vec![outer, hole], source: String::new() };
        assert_eq!(fill(&p), "BBBBB\nBB.BB\nBBBBB\nBBBBB".replace('\n', ""));
        // A triangle (10, 20), (15, 20), (10, 25): centres with (x - 10) + (y - 20) < 5.
        let t = vec![[10.0, 20.0], [15.0, 20.0], [10.0, 25.0], [10.0, 20.0]];
        let p = PolygonRegion { letter: 'B', rings: vec![t], source: String::new() };
        // Row r's centre y = 23.5 - r; col c's centre x = 10.5 + c: inside when c + 0.5 + 3.5 - r < 5.
        let expected: String = (0..4)
            .flat_map(|r| (0..5).map(move |c| if (c as f64) + 4.0 - (r as f64) < 5.0 { 'B' } else { '.' }))
            .collect();
        assert_eq!(fill(&p), expected);
    }

    #[test]
    fn bad_documents_name_the_feature() {
        let parse = |text: &str| parse_regions(&serde_json::from_str(text).unwrap(), "r.geojson", "letter");
        let poly = |ring: &str, props: &str| {
            format!(
                r#"{{"type":"FeatureCollection","features":[{{"type":"Feature","properties":{props},"geometry":{{"type":"Polygon","coordinates":[{ring}]}}}}]}}"#
            )
        };
        let closed = "[[0,0],[1,0],[1,1],[0,0]]";
        assert_eq!(parse(&poly(closed, r#"{"letter":"B"}"#)).unwrap()[0].letter, 'B');
        let err = |text: String| parse(&text).unwrap_err().to_string();
        assert_eq!(
            err(poly("[[0,0],[1,0],[1,1],[0,1]]", r#"{"letter":"B"}"#)),
            "r.geojson: features[0]: ring 0 is not closed: it starts at [0, 0] and ends at [0, 1] (RFC 7946 repeats \
             the first position last)"
        );
        assert_eq!(err(poly(closed, "{}")), "r.geojson: features[0]: properties: no 'letter', the region's letter");
        assert_eq!(
            err(poly(closed, r#"{"letter":"forest"}"#)),
            "r.geojson: features[0]: properties.letter: \"forest\", expected one ASCII letter (\"B\")"
        );
        assert_eq!(
            err(poly("[[0,0],[1,0],[0,0]]", r#"{"letter":"B"}"#)),
            "r.geojson: features[0]: ring 0: 3 positions, expected at least 4 (a closed ring)"
        );
        assert_eq!(
            err(r#"{"type":"Point","coordinates":[0,0]}"#.into()),
            "r.geojson: type: 'Point', expected a FeatureCollection or a Feature of polygons"
        );
    }

    #[test]
    fn regions_merge_into_rectangles_on_the_map() {
        // Letters of the 4 x 5 grid: a B rectangle rows 1..3 x cols 1..4 in A.
        let letters = b"AAAAAABBBAABBBAAAAAA";
        let v = regions_geojson(&grid(), letters);
        let f = v["features"].as_array().unwrap();
        let b: Vec<&Value> = f.iter().filter(|f| f["properties"]["letter"] == "B").collect();
        assert_eq!(b.len(), 1);
        assert_eq!(b[0]["properties"]["rows"], json!([1, 3]));
        assert_eq!(
            b[0]["geometry"]["coordinates"][0],
            json!([[11.0, 21.0], [14.0, 21.0], [14.0, 23.0], [11.0, 23.0], [11.0, 21.0]])
        );
        // Every cell is in exactly one feature: the areas add up to the grid's.
        let cells: usize = f
            .iter()
            .map(|f| {
                let p = &f["properties"];
                let span = |k: &str| (p[k][1].as_u64().unwrap() - p[k][0].as_u64().unwrap()) as usize;
                span("rows") * span("cols")
            })
            .sum();
        assert_eq!(cells, 20);
        // Read back as regions, the features give the same letters.
        let regions = parse_regions(&v, "out.geojson", "letter").unwrap();
        let mut back = vec![b'.'; 20];
        for r in &regions {
            r.fill(r.letter as u8, &Georef::of(&grid()), &mut back);
        }
        assert_eq!(back, letters.to_vec());
    }

    #[test]
    fn paths_through_cell_centres() {
        let v = paths_geojson(&grid(), &[vec![Cell::new(0, 4), Cell::new(1, 4)], vec![Cell::new(3, 0)]]);
        assert_eq!(v["features"][0]["geometry"]["coordinates"], json!([[14.5, 23.5], [14.5, 22.5]]));
        assert_eq!(v["features"][0]["properties"]["steps"], 1);
        assert_eq!(v["features"][1]["geometry"], json!({"type": "Point", "coordinates": [10.5, 20.5]}));
    }
}
