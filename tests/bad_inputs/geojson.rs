//! Bad inputs of GeoJSON region files (`terrain.regions_geojson`; the table of [`super`]): the 6 x 6 terrain of
//! 90 m cells with its corner at (0, 0), so the map spans x and y from 0 to 540.

use super::{Case, TERRAIN_TOML, case, run_exp, text};

/// The terrain experiment with its B rectangle replaced by the polygons of `r.geojson` (property `letter`,
/// or the table `table`).
fn exp(table: &str) -> Vec<u8> {
    let rect = "[[terrain.region]]\nletter = \"B\"\nrows = [0, 3]\ncols = [0, 3]\n";
    assert!(TERRAIN_TOML.contains(rect));
    text(
        &TERRAIN_TOML
            .replace(rect, "")
            .replace("default_region = \"A\"\n", &format!("default_region = \"A\"\n{table}\n")),
    )
}

/// A FeatureCollection of one feature with these properties and this geometry.
fn one(properties: &str, geometry: &str) -> Vec<u8> {
    text(&format!(
        r#"{{"type": "FeatureCollection", "features": [{{"type": "Feature", "properties": {properties}, "geometry": {geometry}}}]}}"#
    ))
}

/// The B rectangle of the terrain experiment (rows 0-2, columns 0-2: x 0 to 270, y 270 to 540) as a polygon.
const B: &str = r#"{"type": "Polygon", "coordinates": [[[0, 270], [270, 270], [270, 540], [0, 540], [0, 270]]]}"#;

pub(super) fn cases() -> Vec<Case> {
    let table = "regions_geojson = { path = \"r.geojson\" }";
    let g = |name, geojson: Vec<u8>, exit, words| {
        case("GeoJSON", name, vec![("exp.toml", exp(table)), ("r.geojson", geojson)], run_exp(), exit, words)
    };
    let t = |name, table: &str, exit, words| {
        let files = vec![("exp.toml", exp(table)), ("r.geojson", one(r#"{"letter": "B"}"#, B))];
        case("GeoJSON", name, files, run_exp(), exit, words)
    };
    vec![
        g("the_b_rectangle", one(r#"{"letter": "B"}"#, B), 0, &[]),
        g(
            "multipolygon",
            one(
                r#"{"letter": "B"}"#,
                &B.replace("\"Polygon\"", "\"MultiPolygon\"").replace("[[[", "[[[[").replace("]]]", "]]]]"),
            ),
            0,
            &[],
        ),
        g("not_json", text("{\"type\": \"FeatureCollection\", "), 2, &["r.geojson: not JSON"]),
        g("empty_file", text(""), 2, &["r.geojson: not JSON"]),
        g(
            "a_point",
            one(r#"{"letter": "B"}"#, r#"{"type": "Point", "coordinates": [10, 10]}"#),
            2,
            &["r.geojson: features[0]: geometry.type: 'Point', expected \"Polygon\" or \"MultiPolygon\""],
        ),
        g(
            "unclosed_ring",
            one(
                r#"{"letter": "B"}"#,
                r#"{"type": "Polygon", "coordinates": [[[0, 270], [270, 270], [270, 540], [0, 540]]]}"#,
            ),
            2,
            &["r.geojson: features[0]: ring 0 is not closed: it starts at [0, 270] and ends at [0, 540]"],
        ),
        g(
            "three_positions",
            one(r#"{"letter": "B"}"#, r#"{"type": "Polygon", "coordinates": [[[0, 270], [270, 270], [0, 270]]]}"#),
            2,
            &["r.geojson: features[0]: ring 0: 3 positions, expected at least 4"],
        ),
        g(
            "outside_the_map",
            one(r#"{"letter": "B"}"#, &B.replace("270", "1270").replace("540", "1540").replace("[0, ", "[1000, ")),
            2,
            &[
                "r.geojson: features[0] (region 'B') covers no cell centre of the 6 x 6 grid, which spans x 0 to 540 and y 0 to 540",
            ],
        ),
        g(
            "between_cell_centres",
            one(
                r#"{"letter": "B"}"#,
                r#"{"type": "Polygon", "coordinates": [[[50, 50], [80, 50], [80, 80], [50, 80], [50, 50]]]}"#,
            ),
            2,
            &["covers no cell centre"],
        ),
        g(
            "letter_missing",
            one(r#"{"name": "forest"}"#, B),
            2,
            &["r.geojson: features[0]: properties: no 'letter', the region's letter"],
        ),
        g(
            "letter_a_word",
            one(r#"{"letter": "forest"}"#, B),
            2,
            &["r.geojson: features[0]: properties.letter: \"forest\", expected one ASCII letter"],
        ),
        g("letter_a_number", one(r#"{"letter": 2}"#, B), 2, &["properties.letter: 2, expected one ASCII letter"]),
        g("no_geometry", one(r#"{"letter": "B"}"#, "null"), 2, &["r.geojson: features[0]: geometry: missing"]),
        g(
            "coordinate_not_a_number",
            one(r#"{"letter": "B"}"#, &B.replacen("[0, 270]", "[\"0\", 270]", 1)),
            2,
            &["r.geojson: features[0]: ring 0, position 0: [\"0\",270], expected [x, y] of finite numbers"],
        ),
        g(
            "huge_coordinate",
            one(r#"{"letter": "B"}"#, &B.replacen("270", "1e999", 1)),
            2,
            &["r.geojson: not JSON", "number out of range"],
        ),
        g(
            "no_features",
            text(r#"{"type": "FeatureCollection", "features": []}"#),
            2,
            &["r.geojson: features: empty, expected at least one polygon"],
        ),
        g(
            "a_geometry_alone",
            text(B),
            2,
            &["r.geojson: type: 'Polygon', expected a FeatureCollection or a Feature of polygons"],
        ),
        case("GeoJSON", "missing_file", vec![("exp.toml", exp(table))], run_exp(), 2, &["r.geojson", "No such file"]),
        t(
            "another_property",
            "regions_geojson = { path = \"r.geojson\", property = \"label\" }",
            2,
            &["properties: no 'label'"],
        ),
        t(
            "unknown_key",
            "regions_geojson = { path = \"r.geojson\", layer = 1 }",
            2,
            &["exp.toml", "unknown field `layer`"],
        ),
    ]
}
