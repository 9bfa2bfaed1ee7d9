//! `lcmdp sweep`: the pruning table on two tiny rescalings of a terrain experiment, end to end through the
//! binary.

use std::path::PathBuf;
use std::process::Command;

/// A temporary folder, removed on drop.
struct Dir(PathBuf);

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The base: the shipped map at 50 x 51 cells, start top right, goal bottom left inside region D with C above
/// it, a B corner;
/// the paper's spec with a length bound (scaled with the grid by the sweep).
fn base_toml() -> String {
    let map = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs/maps/jacksboro_fault_dem.asc");
    format!(
        r#"
[terrain]
map = "{}"
size = {{ rows = 50, cols = 51 }}
start = {{ row = 0, col = 50 }}
goal = {{ row = 49, col = 0 }}
[[terrain.region]]
letter = "B"
rows = [0, 10]
cols = [0, 10]
[[terrain.region]]
letter = "C"
rows = [30, 40]
cols = [0, 10]
[[terrain.region]]
letter = "D"
rows = [40, 50]
cols = [0, 10]
[spec]
language = "(A+B+C)*D(D+C)*"
min_probability = 0.7
[objective]
minimize = "risk"
[[bound]]
cost = "length"
max = 140.0
"#,
        map.display()
    )
}

const SWEEP_TOML: &str = r#"
[sweep]
base = "base.toml"
sizes = [[6, 6], [8, 9]]
unpruned_max_variables = 100000
pruned_max_variables = 100000
solve_time_limit = 60.0
scale_bounds = true
"#;

#[test]
fn sweep_writes_the_table_and_np_equals_wp() {
    let dir = Dir(std::env::temp_dir().join(format!("lcmdp-sweep-{}", std::process::id())));
    let _ = std::fs::remove_dir_all(&dir.0);
    std::fs::create_dir_all(&dir.0).unwrap();
    std::fs::write(dir.0.join("base.toml"), base_toml()).unwrap();
    let config = dir.0.join("table.toml");
    std::fs::write(&config, SWEEP_TOML).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lcmdp")).arg("sweep").arg(&config).arg("--quiet").output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "stderr: {stderr}");
    assert!(out.stdout.is_empty() && stderr.is_empty(), "--quiet prints nothing: {stderr}");

    // Default output folder: beside the config, named after it; files named after it too.
    let outdir = dir.0.join("table");
    for f in ["table.md", "table.csv", "table.png", "table.svg", "table_variables.png", "table_variables.svg"] {
        let len = std::fs::metadata(outdir.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 100, "{f}: {len} bytes");
    }
    let csv = std::fs::read_to_string(outdir.join("table.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    for col in [
        "rows",
        "cols",
        "model_states",
        "model_choices",
        "variables_np",
        "variables_wp",
        "status_np",
        "status_wp",
        "lp_seconds_np",
        "lp_seconds_wp",
        "objective_np",
        "objective_wp",
        "objectives_agree",
    ] {
        assert!(header.contains(&col), "column {col} missing from {header:?}");
    }
    assert_eq!(lines.len(), 3, "a header and two sizes: {csv}");
    for (line, (rows, cols)) in lines[1..].iter().zip([(6usize, 6usize), (8, 9)]) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{line}");
        let get = |name: &str| cells[header.iter().position(|h| *h == name).unwrap()];
        let int = |name: &str| get(name).parse::<u64>().unwrap();
        assert_eq!((int("rows"), int("cols")), (rows as u64, cols as u64));
        // The map has no gaps: every cell is a state; each has one move per grid neighbour, except the goal
        // corner, which absorbs (no choices): 4rc - 2(r + c) - 2.
        let (r, c) = (rows as u64, cols as u64);
        assert_eq!(int("model_states"), r * c);
        assert_eq!(int("model_choices"), 4 * r * c - 2 * (r + c) - 2);
        // No pruning: the full product of the model with the spec's 3-state DFA.
        assert_eq!(int("variables_np"), 3 * int("model_choices"));
        assert!(int("variables_wp") < int("variables_np"), "{line}");
        assert_eq!((get("status_np"), get("status_wp")), ("optimal", "optimal"), "{line}");
        let (np, wp): (f64, f64) = (get("objective_np").parse().unwrap(), get("objective_wp").parse().unwrap());
        assert!((np - wp).abs() <= 1e-6 * np.abs().max(1.0), "NP {np} vs WP {wp}");
        assert_eq!(get("objectives_agree"), "true");
    }
    let md = std::fs::read_to_string(outdir.join("table.md")).unwrap();
    assert!(md.starts_with("| grid |") && md.contains("| 6 x 6 | 36 |") && md.contains("| 8 x 9 | 72 |"), "{md}");
}

#[test]
fn sweep_config_errors_exit_2() {
    let dir = Dir(std::env::temp_dir().join(format!("lcmdp-sweep-bad-{}", std::process::id())));
    let _ = std::fs::remove_dir_all(&dir.0);
    std::fs::create_dir_all(&dir.0).unwrap();
    let config = dir.0.join("bad.toml");
    std::fs::write(&config, "[sweep]\nbase = \"missing.toml\"\nsizes = [[6, 6]]\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_lcmdp")).arg("sweep").arg(&config).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.starts_with("error: ") && stderr.contains("missing.toml: cannot read"), "{stderr}");
}
