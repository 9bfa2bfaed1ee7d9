//! Regions as GeoJSON polygons, GeoTIFF maps, places in map coordinates, and the GIS outputs:
//! configs/paper_geojson.toml (the paper's rectangles as polygons in the map's longitude and latitude) and
//! configs/paper_geotiff.toml (also the map as a GDAL-written GeoTIFF and the start and goal as longitude and
//! latitude) give paper.toml's report; the run's regions.geojson, trajectories.geojson and policy.tif sit where
//! the map's header puts the cells.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

use crate::common::Dir;

fn run(config: &Path, out: &Path) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
        .arg("run")
        .arg(config)
        .args(["--quiet", "--out"])
        .arg(out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

/// The report without what names the file or measures the run.
fn answer(mut r: Value) -> Value {
    let o = r.as_object_mut().unwrap();
    for k in ["timings", "memory"] {
        o.remove(k);
    }
    let e = o["experiment"].as_object_mut().unwrap();
    e.remove("file");
    e.remove("file_hash");
    let lp = o["lp"].as_object_mut().unwrap();
    lp.remove("solve_seconds");
    for a in lp["attempts"].as_array_mut().unwrap() {
        a.as_object_mut().unwrap().remove("seconds");
    }
    if let Some(profile) = lp.get_mut("decomposition").and_then(|d| d.get_mut("profile")).and_then(Value::as_object_mut)
    {
        for part in profile.values_mut() {
            part.as_object_mut().unwrap().remove("seconds");
        }
    }
    if let Some(s) = o.get_mut("simulation").and_then(Value::as_object_mut) {
        s.remove("steps_per_second");
    }
    r
}

#[test]
fn polygons_on_the_map_give_the_rectangles_report_and_georeferenced_outputs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = Dir::new("geo");
    let (a, b) = (d.0.join("rects"), d.0.join("polygons"));
    let rects = run(&root.join("configs/paper.toml"), &a);
    let polygons = run(&root.join("configs/paper_geojson.toml"), &b);
    let (polygons, rects) = (answer(polygons), answer(rects));
    for (k, v) in rects.as_object().unwrap() {
        assert!(polygons[k] == *v, "report.json's '{k}' differs between paper_geojson.toml and paper.toml");
    }
    assert_eq!(polygons.as_object().unwrap().len(), rects.as_object().unwrap().len());
    assert!(a.join("regions.geojson").is_file() && b.join("trajectories.geojson").is_file());
    let c = d.0.join("geotiff");
    let geotiff = answer(run(&root.join("configs/paper_geotiff.toml"), &c));
    for (k, v) in rects.as_object().unwrap() {
        // The model's file is the map's name (.tif for .asc); everything computed from it is the same.
        if k == "model" {
            let (mut m, mut n) = (v.clone(), geotiff[k].clone());
            m.as_object_mut().unwrap().remove("file");
            n.as_object_mut().unwrap().remove("file");
            assert_eq!(m, n, "report.json's 'model' differs between paper_geotiff.toml and paper.toml");
            continue;
        }
        assert!(geotiff[k] == *v, "report.json's '{k}' differs between paper_geotiff.toml and paper.toml");
    }

    // The georeference, by hand from maps/jacksboro_fault_dem.asc's header: 403 x 344 cells of 1/1200 degree
    // from (-84.41375, 36.44625), resampled to 51 x 50 cells, so a cell is 403/51/1200 degrees wide and
    // 344/50/1200 high. The start is cell (row 0, column 50): the north-eastern one.
    let (dx, dy) = (403.0 / 51.0 / 1200.0, 344.0 / 50.0 / 1200.0);
    let (west, south) = (-84.41375, 36.44625);
    let start = [west + 50.5 * dx, south + 49.5 * dy];
    let geo = |dir: &Path, name: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
    };
    let trajectories = geo(&b, "trajectories.geojson");
    let features = trajectories["features"].as_array().unwrap();
    assert!(!features.is_empty());
    for f in features {
        assert_eq!(f["geometry"]["type"], "LineString");
        let first = &f["geometry"]["coordinates"][0];
        for k in 0..2 {
            assert!((first[k].as_f64().unwrap() - start[k]).abs() < 1e-9, "{first} vs {start:?}");
        }
        // Every step moves one cell east-west or north-south.
        let c = f["geometry"]["coordinates"].as_array().unwrap();
        for w in c.windows(2) {
            let (ex, ny) = (
                w[1][0].as_f64().unwrap() - w[0][0].as_f64().unwrap(),
                w[1][1].as_f64().unwrap() - w[0][1].as_f64().unwrap(),
            );
            let one = |d: f64, size: f64| (d.abs() - size).abs() < 1e-9;
            assert!(
                (one(ex, dx) && ny.abs() < 1e-9)
                    || (one(ny, dy) && ex.abs() < 1e-9)
                    || (ex.abs() < 1e-9 && ny.abs() < 1e-9),
                "{w:?}"
            );
        }
    }
    // The run's regions: the B rectangle of paper.toml (rows 0-17, columns 0-13) at the map's north-west corner,
    // the same in both runs and equal to the shipped polygon to the 1e-9 degrees it is written with.
    let regions = geo(&b, "regions.geojson");
    assert_eq!(regions, geo(&a, "regions.geojson"));
    let b_rect: Vec<&Value> =
        regions["features"].as_array().unwrap().iter().filter(|f| f["properties"]["letter"] == "B").collect();
    assert_eq!(b_rect.len(), 1);
    let ring = b_rect[0]["geometry"]["coordinates"][0].as_array().unwrap();
    let xs: Vec<f64> = ring.iter().map(|p| p[0].as_f64().unwrap()).collect();
    let ys: Vec<f64> = ring.iter().map(|p| p[1].as_f64().unwrap()).collect();
    let (x0, x1) =
        (xs.iter().cloned().fold(f64::INFINITY, f64::min), xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
    let (y0, y1) =
        (ys.iter().cloned().fold(f64::INFINITY, f64::min), ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
    let top = south + 344.0 / 1200.0;
    for (got, want) in [(x0, west), (x1, west + 14.0 * dx), (y0, top - 18.0 * dy), (y1, top)] {
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }
    policy_tif(&c.join("policy.tif"), west, top, dx, dy, &geotiff);

    let shipped: Value =
        serde_json::from_str(&std::fs::read_to_string(root.join("configs/maps/paper_regions.geojson")).unwrap())
            .unwrap();
    let shipped_ring = shipped["features"][0]["geometry"]["coordinates"][0].as_array().unwrap();
    for (p, q) in ring.iter().zip(shipped_ring) {
        for k in 0..2 {
            assert!((p[k].as_f64().unwrap() - q[k].as_f64().unwrap()).abs() < 1e-9, "{p} vs {q}");
        }
    }
}

/// policy.tif of the GeoTIFF run, decoded with the `tiff` crate: the grid's 51 x 50 cells with the georeference
/// derived above (north-western corner at (west, top), cells dx x dy degrees), EPSG:4326 in its GeoKeys, and two
/// bands per memory value (the DFA of (A+B+C)*D(D+C)* has 3 states, all visited). Every step of a run is one
/// visit to a transient product state, so the visits bands sum to the expected length, 140 (the report's exact
/// evaluation; f32 samples, so to 1e-4); from the north-eastern start only "down" (2) and "left" (3) exist.
fn policy_tif(path: &Path, west: f64, top: f64, dx: f64, dy: f64, report: &Value) {
    use tiff::decoder::{Decoder, DecodingResult};
    use tiff::tags::Tag;
    let mut d = Decoder::new(std::io::Cursor::new(std::fs::read(path).unwrap())).unwrap();
    assert_eq!(d.dimensions().unwrap(), (51, 50));
    let scale = d.get_tag_f64_vec(Tag::ModelPixelScaleTag).unwrap();
    assert!((scale[0] - dx).abs() < 1e-15 && (scale[1] - dy).abs() < 1e-15, "{scale:?}");
    let tie = d.get_tag_f64_vec(Tag::ModelTiepointTag).unwrap();
    assert!(tie[..3] == [0.0; 3] && (tie[3] - west).abs() < 1e-12 && (tie[4] - top).abs() < 1e-12, "{tie:?}");
    let keys = d.get_tag_u16_vec(Tag::GeoKeyDirectoryTag).unwrap();
    let key = |id: u16| keys[4..].chunks(4).find(|k| k[0] == id).map(|k| k[3]);
    assert_eq!((key(1024), key(2048)), (Some(2), Some(4326)));
    let DecodingResult::F32(v) = d.read_image().unwrap() else { panic!("f32 samples") };
    let bands = v.len() / (51 * 50);
    assert_eq!(bands, 6);
    let visits: f64 = (0..v.len()).filter(|i| i % bands % 2 == 1 && !v[*i].is_nan()).map(|i| v[i] as f64).sum();
    let length = report["evaluation"]["costs"]["length"].as_f64().unwrap();
    assert!((length - 140.0).abs() < 1e-8 && (visits - length).abs() < 1e-4, "{visits} vs {length}");
    let start = 50 * bands;
    assert!([2.0, 3.0].contains(&v[start]), "the start's most likely move is {}", v[start]);
    assert!(v[start + 1] >= 1.0, "the start is visited at least once: {}", v[start + 1]);
}
