//! Bad inputs of `lcmdp collect`: jobs.json and the points' reports (the table of [`super`]). Each case's jobs
//! folder is what `lcmdp tradeoff exp.toml --vary bound.length --emit-jobs jobs` and the runs of its points
//! leave (the reports planned in-process by the planner library, as `lcmdp run` writes them), then changed.

use std::path::Path;

use serde_json::{Value, json};

use super::{Case, FORK_TOML, args, case, text};

/// A point file of the fork: its model is the shipped one, relative to configs/ (where the report is planned
/// in-process; the file's text, and so its hash, is the same in every checkout).
fn point_text(k: usize, length: f64, task: f64) -> String {
    let body = FORK_TOML
        .replacen("drn = \"fork.drn\"", "drn = \"models/fork.drn\"", 1)
        .replacen("max = 140.0", &format!("max = {length:?}"), 1)
        .replacen("min_probability = 0.7", &format!("min_probability = {task:?}\nname = \"task\""), 1);
    format!("# point {k} of `lcmdp tradeoff --emit-jobs` on exp.toml: bound.length = {length}\n{body}")
}

/// A planned point: its file's text and its report.json as a JSON value, naming the file as `lcmdp run
/// point-0000.toml` in the jobs folder does.
fn planned(k: usize, length: f64, task: f64) -> (String, Value) {
    let text = point_text(k, length, task);
    let file = format!("point-{k:04}.toml");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(&file);
    let exp = planner::Experiment::from_toml(&text, &path).unwrap();
    let mut report = serde_json::to_value(planner::plan(&exp).unwrap().report()).unwrap();
    report["experiment"]["file"] = json!(file);
    (text, report)
}

/// A jobs folder: jobs.json and each point's file, report and `COMPLETE`.
#[derive(Clone)]
struct Jobs {
    manifest: Value,
    points: Vec<(String, Value)>,
}

impl Jobs {
    /// Points over the length budget (`task` the spec's bound); `two` adds the task probability as a second
    /// parameter.
    fn new(lengths: &[f64], tasks: &[f64]) -> Jobs {
        let two = tasks.len() > 1;
        let mut entries = Vec::new();
        let mut points = Vec::new();
        for (k, (&l, &t)) in lengths.iter().zip(tasks.iter().cycle()).enumerate() {
            let (text, report) = planned(k, l, t);
            let values = if two { json!([l, t]) } else { json!([l]) };
            entries.push(json!({
                "file": format!("point-{k:04}.toml"),
                "out": format!("point-{k:04}"),
                "values": values,
                "content_hash": planner::experiment::content_hash(text.as_bytes()),
            }));
            points.push((text, report));
        }
        let mut parameters = vec![json!({"key": "bound.length", "kind": "bound", "name": "length"})];
        let mut base = vec![json!(140.0)];
        if two {
            parameters.push(json!({"key": "spec.task.min_probability", "kind": "spec", "name": "task"}));
            base.push(json!(0.7));
        }
        let manifest = json!({
            "schema_version": 2,
            "experiment": "exp.toml",
            "objective": "risk",
            "sense": "minimize",
            "parameters": parameters,
            "base": base,
            "points": entries,
        });
        Jobs { manifest, points }
    }

    /// The three points of the fork's budget 1, 2, 3 (1 is infeasible: the boundary is 1.7).
    fn three() -> Jobs {
        Jobs::new(&[1.0, 2.0, 3.0], &[0.7])
    }

    /// `jobs.json` with `f` applied.
    fn manifest(mut self, f: impl FnOnce(&mut Value)) -> Jobs {
        f(&mut self.manifest);
        self
    }

    /// Point `k`'s report with `f` applied.
    fn report(mut self, k: usize, f: impl FnOnce(&mut Value)) -> Jobs {
        f(&mut self.points[k].1);
        self
    }

    /// The files of the folder `jobs/`; jobs.json as written, or `raw` instead.
    fn files(&self, raw: Option<&str>) -> Vec<(&'static str, Vec<u8>)> {
        let leak = |s: String| -> &'static str { Box::leak(s.into_boxed_str()) };
        let json = raw.map_or_else(|| serde_json::to_string_pretty(&self.manifest).unwrap(), str::to_string);
        let mut files = vec![("jobs/jobs.json", text(&json))];
        for (k, (body, report)) in self.points.iter().enumerate() {
            files.push((leak(format!("jobs/point-{k:04}.toml")), text(body)));
            files.push((leak(format!("jobs/point-{k:04}/report.json")), serde_json::to_vec_pretty(report).unwrap()));
            files.push((leak(format!("jobs/point-{k:04}/COMPLETE")), text("report.json\n")));
        }
        files
    }
}

/// `collect jobs --quiet --out collected`.
fn collect() -> Vec<String> {
    args(&["collect", "jobs", "--quiet", "--out", "collected"])
}

pub(super) fn cases() -> Vec<Case> {
    let base = Jobs::three();
    let c = |name, jobs: Jobs, exit, words| case("collect", name, jobs.files(None), collect(), exit, words);
    let m = |name, f: &dyn Fn(&mut Value), words| c(name, base.clone().manifest(f), 2, words);
    let raw = |name, json: &str, words| case("collect", name, base.files(Some(json)), collect(), 2, words);
    let r = |name, k: usize, f: &dyn Fn(&mut Value), exit, words| c(name, base.clone().report(k, f), exit, words);
    let many: Vec<Value> = (0..10_001)
        .map(|k| json!({"file": format!("p{k}.toml"), "out": format!("p{k}"), "values": [k], "content_hash": "fnv1a64:0000000000000000"}))
        .collect();
    // A report of point 0's budget, planned from another file (the same values, another text).
    let (_, other) = planned(0, 1.0, 0.7);
    let mut other = other;
    other["experiment"]["file"] = json!("elsewhere/point-0000.toml");
    other["experiment"]["file_hash"] = json!("fnv1a64:0123456789abcdef");
    vec![
        // The round trip itself, and its edges.
        c("three_points", base.clone(), 0, &[]),
        c("single_point", Jobs::new(&[2.0], &[0.7]), 0, &[]),
        c("surface", Jobs::new(&[1.0, 3.0, 1.0, 3.0], &[0.3, 0.3, 0.9, 0.9]), 0, &[]),
        case(
            "collect",
            "no_complete",
            base.files(None).into_iter().filter(|f| f.0 != "jobs/point-0001/COMPLETE").collect(),
            collect(),
            1,
            &["1 of 3 points have no finished report: point-0001"],
        ),
        case(
            "collect",
            "no_manifest",
            vec![("jobs/x", text(""))],
            collect(),
            2,
            &["jobs/jobs.json", "cannot read", "--emit-jobs"],
        ),
        // jobs.json, field by field.
        raw("manifest_not_json", "{\"schema_version\": 2,", &["jobs/jobs.json", "not JSON"]),
        raw("manifest_an_array", "[1, 2]", &["jobs/jobs.json", "schema_version: missing"]),
        m(
            "schema_version_1",
            &|v| v["schema_version"] = json!(1),
            &["jobs/jobs.json", "schema_version: 1", "older lcmdp", "--emit-jobs"],
        ),
        m(
            "schema_version_99",
            &|v| v["schema_version"] = json!(99),
            &["jobs/jobs.json", "schema_version: 99: expected 2"],
        ),
        m(
            "schema_version_string",
            &|v| v["schema_version"] = json!("2"),
            &["jobs/jobs.json", "schema_version", "expected 2"],
        ),
        m("unknown_field", &|v| v["steps"] = json!(3), &["jobs/jobs.json", "steps: unknown field"]),
        m(
            "points_missing",
            &|v| drop(v.as_object_mut().unwrap().remove("points")),
            &["jobs/jobs.json", "points: missing"],
        ),
        m("points_empty", &|v| v["points"] = json!([]), &["jobs/jobs.json", "points: empty"]),
        m(
            "points_10001",
            &|v| v["points"] = Value::Array(many.clone()),
            &["jobs/jobs.json", "points: 10001 entries", "limit of 10000"],
        ),
        m(
            "point_unknown_field",
            &|v| v["points"][1]["seed"] = json!(1),
            &["jobs/jobs.json", "points[1].seed: unknown field"],
        ),
        m(
            "values_two_for_one_parameter",
            &|v| v["points"][0]["values"] = json!([1.0, 2.0]),
            &["jobs/jobs.json", "points[0].values: 2 values", "one per parameter"],
        ),
        m(
            "value_a_string",
            &|v| v["points"][1]["values"][0] = json!("2"),
            &["jobs/jobs.json", "points[1].values[0]", "invalid type"],
        ),
        raw(
            "value_1e400",
            &serde_json::to_string(&base.manifest).unwrap().replacen("[2.0]", "[1e400]", 1),
            &["jobs/jobs.json", "not JSON", "number out of range"],
        ),
        m(
            "probability_1.5",
            &|v| {
                v["parameters"][0] = json!({"key": "spec.task.min_probability", "kind": "spec", "name": "task"});
                v["base"] = json!([0.7]);
                v["points"][1]["values"] = json!([1.5]);
            },
            &["jobs/jobs.json", "points[1].values[0]: 1.5: outside [0, 1]", "spec.task.min_probability"],
        ),
        m("base_missing_value", &|v| v["base"] = json!([]), &["jobs/jobs.json", "base: 0 values"]),
        m(
            "file_outside",
            &|v| v["points"][0]["file"] = json!("../exp.toml"),
            &["jobs/jobs.json", "points[0].file: '../exp.toml'", "inside the jobs folder"],
        ),
        m(
            "out_absolute",
            &|v| v["points"][0]["out"] = json!("/tmp"),
            &["jobs/jobs.json", "points[0].out: '/tmp'", "inside the jobs folder"],
        ),
        m(
            "out_shared",
            &|v| v["points"][2]["out"] = json!("point-0001"),
            &["jobs/jobs.json", "points[2].out", "the same as points[1]'s"],
        ),
        m(
            "values_repeated",
            &|v| v["points"][2]["values"] = json!([2.0]),
            &["jobs/jobs.json", "points[2].values", "the same as points[1]'s"],
        ),
        m(
            "hash_malformed",
            &|v| v["points"][1]["content_hash"] = json!("md5:abc"),
            &["jobs/jobs.json", "points[1].content_hash", "fnv1a64"],
        ),
        m(
            "three_parameters",
            &|v| v["parameters"] = json!([{}, {}, {}]),
            &["jobs/jobs.json", "parameters: 3 entries", "limit of 2"],
        ),
        m(
            "parameter_kind_unknown",
            &|v| v["parameters"][0]["kind"] = json!("cost"),
            &["jobs/jobs.json", "parameters[0].kind", "unknown variant `cost`"],
        ),
        m(
            "parameter_key_of_another",
            &|v| v["parameters"][0]["key"] = json!("bound.risk"),
            &["jobs/jobs.json", "parameters[0].key: 'bound.risk'", "expected bound.length"],
        ),
        m(
            "parameter_the_experiment_lacks",
            &|v| v["parameters"][0] = json!({"key": "bound.time", "kind": "bound", "name": "time"}),
            &["jobs/point-0000/report.json", "point 0", "it has no bound.time"],
        ),
        m("sense_unknown", &|v| v["sense"] = json!("min"), &["jobs/jobs.json", "sense", "unknown variant `min`"]),
        m(
            "sense_not_the_reports",
            &|v| v["sense"] = json!("maximize"),
            &["jobs/point-0000/report.json", "point 0", "expected to maximize 'risk'"],
        ),
        m(
            "objective_not_the_reports",
            &|v| v["objective"] = json!("length"),
            &["jobs/point-0000/report.json", "point 0", "expected to minimize 'length'"],
        ),
        m(
            "value_not_the_reports",
            &|v| v["points"][1]["values"] = json!([2.5]),
            &[
                "jobs/point-0001/report.json",
                "point 1 (point-0001.toml, bound.length = 2.5)",
                "bound.length is 2, expected 2.5",
            ],
        ),
        m(
            "values_too_wide_to_draw",
            &|v| {
                v["points"][0]["values"] = json!([-1.7e308]);
                v["points"][2]["values"] = json!([1.7e308]);
            },
            &["jobs/jobs.json", "span [-1.7e308, 1.7e308]", "no figure can show"],
        ),
        m(
            "values_too_narrow_to_draw",
            &|v| {
                v["points"][1]["values"] = json!([1.0000000000000002]);
                v["points"][2]["values"] = json!([1.0000000000000004]);
            },
            &["jobs/jobs.json", "span [1, 1.0000000000000004]", "no figure can show"],
        ),
        // The reports, each checked against its job.
        r(
            "report_of_another_point",
            1,
            &|v| *v = base.points[2].1.clone(),
            2,
            &[
                "jobs/point-0001/report.json",
                "point 1",
                "experiment.file is 'point-0002.toml', expected point-0001.toml",
                "stale folder",
            ],
        ),
        r(
            "report_of_another_experiment",
            0,
            &|v| *v = other.clone(),
            2,
            &["jobs/point-0000/report.json", "point 0", "experiment.file_hash is fnv1a64:0123456789abcdef"],
        ),
        m(
            "stale_folder_of_an_earlier_emit",
            &|v| v["points"][2]["content_hash"] = json!("fnv1a64:fedcba9876543210"),
            &["jobs/point-0002/report.json", "point 2", "expected fnv1a64:fedcba9876543210", "earlier --emit-jobs"],
        ),
        r(
            "report_without_hash",
            1,
            &|v| v["experiment"]["file_hash"] = Value::Null,
            2,
            &["jobs/point-0001/report.json", "experiment.file_hash is null"],
        ),
        r("report_not_json", 1, &|v| *v = json!("not a report"), 2, &["jobs/point-0001/report.json", "invalid type"]),
        r(
            "report_schema_version_2",
            1,
            &|v| v["schema_version"] = json!(2),
            2,
            &["jobs/point-0001/report.json", "schema_version 2: expected 1"],
        ),
        r(
            "report_unknown_outcome",
            1,
            &|v| v["outcome"] = json!("optimal"),
            2,
            &["jobs/point-0001/report.json", "unknown variant `optimal`"],
        ),
        r(
            "report_uncertified",
            1,
            &|v| v["outcome"] = json!("uncertified"),
            1,
            &["1 of 3 points have no certified answer", "point-0001 (uncertified)"],
        ),
        r("report_not_solved", 2, &|v| v["outcome"] = json!("not_solved"), 1, &["point-0002 (not_solved)"]),
    ]
}
