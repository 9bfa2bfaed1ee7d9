//! Property tests of `lcmdp collect` on mutated and arbitrary jobs.json and report.json documents: it never
//! panics, refuses a malformed document with one `error:` line naming the file (exit 2), and never accepts a
//! changed meaning: every value it collects is the value that point's run solved (the reports are checked
//! against their jobs), and only certified answers are values.
//!
//! The jobs folder is made once: `lcmdp tradeoff configs/detour.toml --vary spec.task.min_probability --from 0
//! --to 1 --steps 5 --emit-jobs` and each point's `lcmdp run` (p = 1 is infeasible: the boundary is 0.9).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use serde_json::{Value, json};

/// The folder with the emitted and solved jobs, and the collected table: per point's values (as written in
/// the CSV) its status and value.
struct Fixture {
    dir: PathBuf,
    table: BTreeMap<String, (String, String)>,
}

fn lcmdp(dir: &Path, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lcmdp"))
        .args(args)
        .current_dir(dir)
        .env("LCMDP", env!("CARGO_BIN_EXE_lcmdp"))
        .output()
        .unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The collected CSV as (values -> (status, value)); values are the leading parameter columns.
fn read_table(file: &Path, params: usize) -> BTreeMap<String, (String, String)> {
    let mut rows = BTreeMap::new();
    let mut reader = csv::Reader::from_path(file).unwrap();
    for r in reader.records() {
        let r = r.unwrap();
        let key: Vec<&str> = (0..params).map(|i| &r[i]).collect();
        rows.insert(key.join(","), (r[params + 1].to_string(), r[params + 2].to_string()));
    }
    rows
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("lcmdp-collect-properties-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let exp = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/detour.toml");
        let jobs = dir.join("jobs");
        let args =
            ["tradeoff", exp.to_str().unwrap(), "--vary", "spec.task", "--from", "0", "--to", "1", "--steps", "5"];
        let (code, err) = lcmdp(&dir, &[&args[..], &["--quiet", "--emit-jobs", jobs.to_str().unwrap()]].concat());
        assert_eq!(code, 0, "{err}");
        for line in std::fs::read_to_string(jobs.join("jobs.txt")).unwrap().lines() {
            let status = Command::new("sh")
                .arg("-c")
                .arg(line)
                .current_dir(&jobs)
                .env("LCMDP", env!("CARGO_BIN_EXE_lcmdp"))
                .status()
                .unwrap();
            assert!(matches!(status.code(), Some(0 | 1)), "{line}: {status}");
        }
        let (code, err) = lcmdp(&jobs, &["collect", ".", "--quiet", "--out", "collected"]);
        assert_eq!(code, 0, "{err}");
        let table = read_table(&jobs.join("collected/tradeoff.csv"), 1);
        assert_eq!(table.len(), 5, "{table:?}");
        assert_eq!(table.values().filter(|(s, v)| s == "optimal" && !v.is_empty()).count(), 4, "{table:?}");
        Fixture { dir: jobs, table }
    })
}

/// A copy of the jobs folder (its jobs.json and reports as `edit` changes them), collected; checks the
/// properties and returns the exit code.
fn collect_edited(case: &str, edit: impl FnOnce(&Path)) -> i32 {
    let f = fixture();
    let dir = f.dir.with_file_name(format!("case-{case}"));
    let _ = std::fs::remove_dir_all(&dir);
    copy(&f.dir, &dir);
    let _ = std::fs::remove_dir_all(dir.join("collected"));
    edit(&dir);
    let (code, err) = lcmdp(&dir, &["collect", ".", "--quiet", "--out", "collected"]);
    assert!(!err.contains("panicked"), "{case}: {err}");
    assert!(matches!(code, 0..=2), "{case}: exit {code}: {err}");
    if code == 2 {
        assert!(err.starts_with("error: ") && err.trim_end().lines().count() == 1, "{case}: {err}");
        assert!(err.contains("jobs.json") || err.contains("report.json"), "{case}: {err}");
    } else {
        // Nothing with a changed meaning: each value is the one solved at those values, and certified.
        let params = std::fs::read_to_string(dir.join("jobs.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .and_then(|v| v["parameters"].as_array().map(Vec::len))
            .unwrap_or(1);
        let table = read_table(&dir.join("collected/tradeoff.csv"), params);
        for (values, (status, value)) in &table {
            if value.is_empty() {
                continue;
            }
            let original = f.table.get(values);
            assert_eq!(original, Some(&(status.clone(), value.clone())), "{case}: {values} -> {status} {value}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    code
}

fn copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// A random JSON value: the edge numbers, strings that look like the fields' values, containers.
fn random_value(rng: &mut impl Rng) -> Value {
    match rng.random_range(0..12) {
        0 => Value::Null,
        1 => json!(rng.random::<bool>()),
        2 => json!([0.0, 0.25, 0.5, 0.75, 1.0, -0.0, 1.5, -1.0, 1e300, -1.7e308, 2.0][rng.random_range(0..11)]),
        3 => json!(rng.random::<f64>()),
        4 => json!(rng.random_range(0..10u64)),
        5 => json!(
            ["point-0000", "point-0001.toml", "../x", "/tmp", "", "minimize", "maximize", "spec"]
                [rng.random_range(0..8)]
        ),
        6 => json!(format!("fnv1a64:{:016x}", rng.random::<u64>())),
        7 => json!(["spec.task.min_probability", "bound.length", "task", "length", "risk"][rng.random_range(0..5)]),
        8 => json!([]),
        9 => json!({}),
        10 => json!([rng.random::<f64>()]),
        _ => json!("certified"),
    }
}

/// A node of `v` at most `depth` levels down, on a random path.
fn pick<'v>(v: &'v mut Value, depth: usize, rng: &mut impl Rng) -> &'v mut Value {
    let children = match &*v {
        Value::Object(o) => o.len(),
        Value::Array(a) => a.len(),
        _ => 0,
    };
    if depth == 0 || children == 0 {
        return v;
    }
    let i = rng.random_range(0..children);
    match v {
        Value::Object(o) => {
            let k = o.keys().nth(i).cloned().unwrap_or_default();
            match o.get_mut(&k) {
                Some(child) => pick(child, depth - 1, rng),
                None => unreachable!(),
            }
        }
        Value::Array(a) => pick(&mut a[i], depth - 1, rng),
        _ => unreachable!(),
    }
}

/// A random node of `v` replaced, removed, or given a sibling.
fn mutate(v: &mut Value, rng: &mut impl Rng) {
    let depth = rng.random_range(0..6);
    let action = rng.random_range(0..4);
    let replacement = random_value(rng);
    let repeat: bool = rng.random();
    let node = pick(v, depth, rng);
    match (action, node) {
        (0, Value::Object(o)) if !o.is_empty() => {
            let k = o.keys().next().cloned().unwrap_or_default();
            o.remove(&k);
        }
        (1, Value::Object(o)) => {
            o.insert("extra".into(), replacement);
        }
        (2, Value::Array(a)) if !a.is_empty() => {
            // Drop, or repeat, the last element.
            if repeat {
                let e = a[a.len() - 1].clone();
                a.push(e);
            } else {
                a.pop();
            }
        }
        (_, n) => *n = replacement,
    }
}

fn rng(seed: u64) -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(seed)
}

fn edit_json(file: &Path, f: impl FnOnce(&mut Value)) {
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(file, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1CD3_0000 + 5), ..ProptestConfig::default() })]

    /// jobs.json with one to three random edits (a field replaced, removed or added anywhere, or in a point;
    /// a point dropped or repeated; two points' fields exchanged, or their whole entries): refused naming the
    /// file, or collected with every value the one its run solved.
    #[test]
    fn mutated_manifests(seed in any::<u64>()) {
        let mut r = rng(seed);
        collect_edited(&format!("manifest-{seed}"), |dir| {
            edit_json(&dir.join("jobs.json"), |v| {
                for _ in 0..r.random_range(1..=3) {
                    let (i, j) = (r.random_range(0..5), r.random_range(0..5));
                    let fields = ["file", "out", "values", "content_hash"];
                    match r.random_range(0..4) {
                        0 => mutate(v, &mut r),
                        1 => {
                            if let Some(p) = v.pointer_mut(&format!("/points/{i}")) {
                                mutate(p, &mut r);
                            }
                        }
                        2 => {
                            // One field of two points exchanged: a job that is not its report's.
                            let f = fields[r.random_range(0..4)];
                            let (pi, pj) = (format!("/points/{i}/{f}"), format!("/points/{j}/{f}"));
                            if let (Some(a), Some(b)) = (v.pointer(&pi).cloned(), v.pointer(&pj).cloned()) {
                                *v.pointer_mut(&pi).unwrap() = b;
                                *v.pointer_mut(&pj).unwrap() = a;
                            }
                        }
                        _ => {
                            // Two whole entries exchanged: the same jobs in another order.
                            if let Some(points) = v.get_mut("points").and_then(Value::as_array_mut)
                                && i < points.len()
                                && j < points.len()
                            {
                                points.swap(i, j);
                            }
                        }
                    }
                }
            });
        });
    }

    /// A point's report.json with random edits of what ties it to its job (the experiment file and its hash,
    /// the varied bound, the objective, the outcome, the versions) or swapped for another point's: refused
    /// naming the report, or collected with every value the one its run solved and certified.
    #[test]
    fn mutated_reports(seed in any::<u64>()) {
        let mut r = rng(seed);
        let k = r.random_range(0..5);
        let other = r.random_range(0..5);
        let field = r.random_range(0..9);
        collect_edited(&format!("report-{seed}"), |dir| {
            let file = dir.join(format!("point-{k:04}/report.json"));
            if field == 8 {
                let from = dir.join(format!("point-{other:04}/report.json"));
                std::fs::copy(from, &file).unwrap();
                return;
            }
            edit_json(&file, |v| {
                let value = random_value(&mut r);
                match field {
                    0 => v["experiment"]["file"] = value,
                    1 => v["experiment"]["file_hash"] = value,
                    2 => v["experiment"]["specs"][0]["min_probability"] = value,
                    3 => v["experiment"]["objective"]["cost"] = value,
                    4 => v["experiment"]["objective"]["sense"] = value,
                    5 => v["outcome"] = json!(["certified", "uncertified", "infeasible", "unbounded", "not_solved"][r.random_range(0..5)]),
                    6 => v["schema_version"] = value,
                    _ => mutate(v, &mut r),
                }
            });
        });
    }

    /// Arbitrary bytes, or text of JSON's characters, as jobs.json or as a report: refused (exit 2); never a
    /// panic.
    #[test]
    fn arbitrary_documents(
        bytes in proptest::collection::vec(any::<u8>(), 0..200),
        text in "[\\[\\]{}\":,0-9a-z._ -]{0,300}",
        as_text in any::<bool>(),
        report in any::<bool>(),
    ) {
        let body = if as_text { text.into_bytes() } else { bytes };
        let code = collect_edited(&format!("doc-{report}-{as_text}-{}", body.len()), |dir| {
            let file = if report { dir.join("point-0002/report.json") } else { dir.join("jobs.json") };
            std::fs::write(file, &body).unwrap();
        });
        prop_assert_eq!(code, 2);
    }
}

/// The fixture's table is the hand-derived curve at p = 0, 0.25, ..., 1 (length budget 1.9): 1 + 0.5p up to
/// 0.3, 5.75p - 0.575 up to 0.9, infeasible above; and every point's report is used.
#[test]
fn the_fixture_is_the_detour_curve() {
    let f = fixture();
    for (p, (status, value)) in &f.table {
        let p: f64 = p.parse().unwrap();
        match if p <= 0.3 {
            Some(1.0 + 0.5 * p)
        } else if p <= 0.9 {
            Some(5.75 * p - 0.575)
        } else {
            None
        } {
            Some(v) => assert!(status == "optimal" && (value.parse::<f64>().unwrap() - v).abs() < 1e-6, "{p}"),
            None => assert_eq!(status, "infeasible"),
        }
    }
    assert_eq!(collect_edited("unchanged", |_| {}), 0);
}
