//! `lcmdp tradeoff --emit-jobs DIR`: one experiment file per grid point and the files to run them (GNU
//! parallel, a Slurm job array), with the manifest `lcmdp collect` reads back ([`Manifest`], jobs.json).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Component, Path};

use planner::report::Sense;
use planner::study::{linspace, num};
use planner::{Experiment, Parameter, Slot, Study};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

use super::{TradeoffArgs, input};
use crate::error::{Error, Outcome};
use crate::output::{Output, print_stdout};

/// The version of jobs.json's layout: 2 records each point file's content hash and the parameters by kind and
/// name (version 1 had neither, and is refused: its reports cannot be checked against their jobs).
pub(super) const SCHEMA_VERSION: u32 = 2;

/// The manifest of `--emit-jobs` (DIR/jobs.json), read back by `lcmdp collect` ([`Manifest::parse`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub(crate) struct Manifest {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The base experiment file, as given to `lcmdp tradeoff`.
    pub experiment: String,
    /// The objective cost.
    pub objective: String,
    /// `minimize` or `maximize`.
    pub sense: Sense,
    /// The parameters: one, or two (the first varies along x, the second along y).
    pub parameters: Vec<JobParameter>,
    /// The base experiment's values of the parameters.
    pub base: Vec<f64>,
    /// The points (at most [`planner::study::MAX_JOB_POINTS`]).
    pub points: Vec<Job>,
}

/// A varied parameter of the jobs: its key and, unambiguously, which bound or spec it is.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub(crate) struct JobParameter {
    /// `bound.<cost>`, `spec.<name>.min_probability`, `chance.<name>.min_probability` or `chance.<name>.budget`
    /// (the tables' column).
    pub key: String,
    /// `bound`, `spec`, `chance` or `chance_budget`.
    pub kind: Kind,
    /// The bounded cost, the spec or the chance bound, exactly as the experiment names it.
    pub name: String,
}

/// What a [`JobParameter`] varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum Kind {
    /// A cost bound's `max`.
    Bound,
    /// A spec's `min_probability`.
    Spec,
    /// A chance bound's `min_probability`.
    Chance,
    /// A chance bound's `budget`.
    ChanceBudget,
}

impl JobParameter {
    /// The parameter it is.
    pub(crate) fn parameter(&self) -> Parameter {
        match self.kind {
            Kind::Bound => Parameter::Bound(self.name.clone()),
            Kind::Spec => Parameter::Spec(self.name.clone()),
            Kind::Chance => Parameter::Chance(self.name.clone()),
            Kind::ChanceBudget => Parameter::ChanceBudget(self.name.clone()),
        }
    }
}

/// One emitted run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub(crate) struct Job {
    /// The experiment file of this point, relative to the jobs folder.
    pub file: String,
    /// Its output folder, relative to the jobs folder.
    pub out: String,
    /// The parameters' values, in the manifest's order.
    pub values: Vec<f64>,
    /// [`planner::experiment::content_hash`] of the point's experiment file: its run's report.json must carry
    /// it (`experiment.file_hash`).
    pub content_hash: String,
}

/// `--emit-jobs DIR`: one experiment file per grid point, `jobs.txt` (one `lcmdp run` per line), `slurm.sh`
/// (a job array over those lines) and `jobs.json` (what `lcmdp collect` reads). The study was checked with
/// [`planner::StudyFlags::jobs`]: at most [`planner::study::MAX_JOB_POINTS`] distinct points.
pub(super) fn emit(args: &TradeoffArgs, exp: &Experiment, study: &Study, dir: &Path) -> Result<Outcome, Error> {
    let path = &args.experiment;
    let text = planner::experiment::read_text(path, planner::experiment::MAX_EXPERIMENT_BYTES)?;
    let base: toml::Table = text.parse().map_err(|e| input(format!("{}: {e}", path.display())))?;
    let xs = linspace(study.first.from, study.first.to, study.steps);
    let grid: Vec<Vec<f64>> = match &study.second {
        None => xs.iter().map(|&x| vec![x]).collect(),
        Some(_) => study.second_values().iter().flat_map(|&y| xs.iter().map(move |&x| vec![x, y])).collect(),
    };
    let mut params = vec![study.first.parameter.clone()];
    let mut slots: Vec<Slot> = vec![study.first.slot];
    if let Some((a, _)) = &study.second {
        params.push(a.parameter.clone());
        slots.push(a.slot);
    }
    let value = |slot: &Slot| exp.value(*slot);
    let output = Output::begin(dir)?;
    let mut jobs = Vec::new();
    let mut lines = String::new();
    for (k, values) in grid.iter().enumerate() {
        let mut table = base.clone();
        absolute_paths(&mut table, exp);
        for (slot, &v) in slots.iter().zip(values) {
            set_in_table(&mut table, exp, *slot, v)?;
        }
        if let Some(m) = &args.method {
            let solver = table.entry("solver").or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(t) = solver.as_table_mut() {
                t.insert("method".into(), toml::Value::String(m.name().into()));
            }
        }
        let name = format!("point-{k:04}");
        let mut body = format!("# point {k} of `lcmdp tradeoff --emit-jobs` on {}:", path.display());
        for (p, v) in params.iter().zip(values) {
            let _ = write!(body, " {} = {v}", p.key());
        }
        body.push('\n');
        body.push_str(&toml::to_string(&table).map_err(|e| input(format!("{}: {e}", path.display())))?);
        output.write(&format!("{name}.toml"), body.as_bytes())?;
        let _ = writeln!(lines, "${{LCMDP:-lcmdp}} run {name}.toml --out {name} --quiet --no-figures --no-policy");
        let content_hash = planner::experiment::content_hash(body.as_bytes());
        jobs.push(Job { file: format!("{name}.toml"), out: name, values: values.clone(), content_hash });
    }
    output.write("jobs.txt", lines.as_bytes())?;
    let abs = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let slurm = format!(
        "#!/bin/bash\n# A Slurm job array over jobs.txt: `sbatch {}/slurm.sh`, then `lcmdp collect {}`.\n\
         #SBATCH --job-name=lcmdp-tradeoff\n#SBATCH --array=0-{}\n#SBATCH --cpus-per-task=2\n#SBATCH --chdir={}\n\
         #SBATCH --output=slurm-%A_%a.out\nset -u\nline=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" jobs.txt)\neval \"$line\"\n",
        abs.display(),
        abs.display(),
        grid.len() - 1,
        abs.display()
    );
    output.write("slurm.sh", slurm.as_bytes())?;
    let manifest = Manifest {
        schema_version: SCHEMA_VERSION,
        experiment: path.display().to_string(),
        objective: exp.objective.cost().to_string(),
        sense: exp.objective.sense().into(),
        parameters: params
            .iter()
            .map(|p| JobParameter {
                key: p.key(),
                kind: match p {
                    Parameter::Bound(_) => Kind::Bound,
                    Parameter::Spec(_) => Kind::Spec,
                    Parameter::Chance(_) => Kind::Chance,
                    Parameter::ChanceBudget(_) => Kind::ChanceBudget,
                },
                name: p.name().to_string(),
            })
            .collect(),
        base: slots.iter().map(value).collect(),
        points: jobs,
    };
    let json = serde_json::to_vec_pretty(&manifest).map_err(|e| Error::write(&dir.join("jobs.json"), &e))?;
    output.write("jobs.json", &json)?;
    output.commit()?;
    if !args.quiet {
        print_stdout(&format!(
            "{} jobs in {d}: run them with `cd {d} && parallel < jobs.txt` (or `sbatch {d}/slurm.sh`), then `lcmdp \
             collect {d}`\n",
            grid.len(),
            d = dir.display()
        ));
    }
    Ok(Outcome::Success)
}

/// Makes the model's paths absolute (the point files live elsewhere).
fn absolute_paths(table: &mut toml::Table, exp: &Experiment) {
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()).display().to_string();
    match &exp.model {
        planner::ModelSource::Drn { path, .. } => {
            if let Some(m) = table.get_mut("model").and_then(|v| v.as_table_mut()) {
                m.insert("drn".into(), toml::Value::String(abs(path)));
            }
        }
        planner::ModelSource::Terrain(t) => {
            if let Some(m) = table.get_mut("terrain").and_then(|v| v.as_table_mut()) {
                m.insert("map".into(), toml::Value::String(abs(&t.map)));
                if let Some(r) = &t.label_raster {
                    m.insert("label_raster".into(), toml::Value::String(abs(r)));
                }
            }
        }
        planner::ModelSource::Given(_) => {}
    }
}

/// Sets `bound[i].max`, `spec[j].min_probability`, `chance[k].min_probability` or `chance[k].budget` in the
/// experiment file's table. A chance bound keeps its name (the default one spells the budget as written).
fn set_in_table(table: &mut toml::Table, exp: &Experiment, slot: Slot, v: f64) -> Result<(), Error> {
    let (key, k, field) = match slot {
        Slot::Bound(i) => ("bound", i, "max"),
        Slot::Spec(j) => ("spec", j, "min_probability"),
        Slot::Chance(k) => ("chance", k, "min_probability"),
        Slot::ChanceBudget(k) => ("chance", k, "budget"),
    };
    let entry = match table.get_mut(key) {
        Some(toml::Value::Array(a)) => a.get_mut(k).and_then(|v| v.as_table_mut()),
        Some(toml::Value::Table(t)) if k == 0 => Some(t),
        _ => None,
    };
    let entry = entry.ok_or_else(|| input(format!("{key}[{k}]: not found in the experiment file")))?;
    entry.insert(field.into(), toml::Value::Float(v));
    if let Slot::ChanceBudget(j) = slot
        && let Some(c) = exp.chance.get(j)
    {
        entry.insert("name".into(), toml::Value::String(c.name.clone()));
    }
    Ok(())
}

/// A field of jobs.json that is not what it must be: its path (`points[3].values[0]`) and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct FieldError {
    /// Where, as `key`, `key[i]` and `a.b`.
    pub field: String,
    /// What is wrong and what was expected.
    pub message: String,
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.field.is_empty() { f.write_str(&self.message) } else { write!(f, "{}: {}", self.field, self.message) }
    }
}

fn bad(field: impl Into<String>, message: impl Into<String>) -> FieldError {
    FieldError { field: field.into(), message: message.into() }
}

/// The fields of a JSON object, none unknown and every one of `required` there.
fn object<'v>(v: &'v Value, at: &str, required: &[&str]) -> Result<&'v serde_json::Map<String, Value>, FieldError> {
    let o = v.as_object().ok_or_else(|| bad(at, format!("expected an object, found {}", kind_of(v))))?;
    if let Some(k) = o.keys().find(|k| !required.contains(&k.as_str())) {
        let dot = if at.is_empty() { String::new() } else { format!("{at}.") };
        return Err(bad(format!("{dot}{k}"), format!("unknown field (expected {})", required.join(", "))));
    }
    Ok(o)
}

/// Field `name` of `o` (at `at`), deserialised as `T`.
fn get<T: DeserializeOwned>(o: &serde_json::Map<String, Value>, at: &str, name: &str) -> Result<T, FieldError> {
    let path = if at.is_empty() { name.to_string() } else { format!("{at}.{name}") };
    let v = o.get(name).ok_or_else(|| bad(&path, "missing"))?;
    T::deserialize(v).map_err(|e| bad(&path, e.to_string()))
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// Field `name` of `o`: an array of at most `max` elements.
fn array<'v>(
    o: &'v serde_json::Map<String, Value>,
    at: &str,
    name: &str,
    max: usize,
) -> Result<&'v [Value], FieldError> {
    let path = if at.is_empty() { name.to_string() } else { format!("{at}.{name}") };
    let v = o.get(name).ok_or_else(|| bad(&path, "missing"))?;
    let a = v.as_array().ok_or_else(|| bad(&path, format!("expected an array, found {}", kind_of(v))))?;
    if a.len() > max {
        return Err(bad(&path, format!("{} entries, more than the limit of {max}", a.len())));
    }
    Ok(a)
}

/// A path inside the jobs folder: relative, of plain names only (no `..`, no root, no `.`), as `--emit-jobs`
/// writes them.
fn inside(path: &str, at: &str) -> Result<(), FieldError> {
    let p = Path::new(path);
    let plain = !path.is_empty() && p.components().all(|c| matches!(c, Component::Normal(_)));
    if !plain || path.contains('\0') {
        return Err(bad(at, format!("'{path}': expected a path inside the jobs folder (plain names, no '..')")));
    }
    Ok(())
}

/// Whether `h` is a content hash as `planner::experiment::content_hash` writes it.
fn is_hash(h: &str) -> bool {
    h.strip_prefix("fnv1a64:").is_some_and(|d| d.len() == 16 && d.bytes().all(|b| b.is_ascii_hexdigit()))
}

impl Manifest {
    /// Reads jobs.json: every field typed and checked, unknown fields refused. The schema version first
    /// ([`SCHEMA_VERSION`]); one or two parameters, each's key the key of its kind and name, two different
    /// ones; the base values and every point's values one per parameter, finite and inside the parameter's
    /// domain; 1 to [`planner::study::MAX_JOB_POINTS`] points with distinct values, files and folders, each a
    /// path inside the jobs folder, with a content hash.
    ///
    /// # Errors
    /// The first field that is wrong, named by its path.
    pub(crate) fn parse(text: &str) -> Result<Manifest, FieldError> {
        let v: Value = serde_json::from_str(text).map_err(|e| bad("", format!("not JSON: {e}")))?;
        let version = v.get("schema_version").ok_or_else(|| bad("schema_version", "missing"))?;
        match version.as_u64() {
            Some(n) if n == u64::from(SCHEMA_VERSION) => {}
            Some(1) => {
                return Err(bad(
                    "schema_version",
                    "1: jobs written by an older lcmdp, without the points' content hashes (run `lcmdp tradeoff \
                     --emit-jobs` again)",
                ));
            }
            _ => return Err(bad("schema_version", format!("{version}: expected {SCHEMA_VERSION}"))),
        }
        let keys = ["schema_version", "experiment", "objective", "sense", "parameters", "base", "points"];
        let o = object(&v, "", &keys)?;
        let experiment: String = get(o, "", "experiment")?;
        let objective: String = get(o, "", "objective")?;
        if objective.is_empty() {
            return Err(bad("objective", "empty: expected the objective's cost"));
        }
        let sense: Sense = get(o, "", "sense")?;
        let raw = array(o, "", "parameters", 2)?;
        if raw.is_empty() {
            return Err(bad("parameters", "empty: expected one or two parameters"));
        }
        let mut parameters = Vec::new();
        for (i, p) in raw.iter().enumerate() {
            let at = format!("parameters[{i}]");
            let po = object(p, &at, &["key", "kind", "name"])?;
            let parameter =
                JobParameter { key: get(po, &at, "key")?, kind: get(po, &at, "kind")?, name: get(po, &at, "name")? };
            if parameter.name.is_empty() {
                return Err(bad(format!("{at}.name"), "empty"));
            }
            let key = parameter.parameter().key();
            if parameter.key != key {
                return Err(bad(
                    format!("{at}.key"),
                    format!("'{}': expected {key}, the key of its kind and name", parameter.key),
                ));
            }
            parameters.push(parameter);
        }
        if parameters.len() == 2 && parameters[0].kind == parameters[1].kind && parameters[0].name == parameters[1].name
        {
            return Err(bad("parameters[1]", format!("{}: the same as parameters[0]", parameters[1].key)));
        }
        let values = |a: &[Value], at: &str| -> Result<Vec<f64>, FieldError> {
            if a.len() != parameters.len() {
                return Err(bad(at, format!("{} values: expected one per parameter ({})", a.len(), parameters.len())));
            }
            a.iter()
                .enumerate()
                .map(|(i, x)| {
                    let at = format!("{at}[{i}]");
                    let x = f64::deserialize(x).map_err(|e| bad(&at, e.to_string()))?;
                    let (lo, hi) = parameters[i].parameter().domain();
                    if !(x.is_finite() && x >= lo && x <= hi) {
                        let (x, lo, hi) = (num(x), num(lo), num(hi));
                        return Err(bad(
                            &at,
                            format!("{x}: outside [{lo}, {hi}], the values of {}", parameters[i].key),
                        ));
                    }
                    Ok(x)
                })
                .collect()
        };
        let base = values(array(o, "", "base", 2)?, "base")?;
        let raw = array(o, "", "points", planner::study::MAX_JOB_POINTS)?;
        if raw.is_empty() {
            return Err(bad("points", "empty: expected at least one point"));
        }
        let mut points: Vec<Job> = Vec::with_capacity(raw.len());
        // Each file, folder and tuple of values belongs to one point (the first one that has it).
        let mut files: HashMap<String, usize> = HashMap::new();
        let mut outs: HashMap<String, usize> = HashMap::new();
        let mut tuples: HashMap<Vec<u64>, usize> = HashMap::new();
        for (k, p) in raw.iter().enumerate() {
            let at = format!("points[{k}]");
            let po = object(p, &at, &["file", "out", "values", "content_hash"])?;
            let file: String = get(po, &at, "file")?;
            inside(&file, &format!("{at}.file"))?;
            let out: String = get(po, &at, "out")?;
            inside(&out, &format!("{at}.out"))?;
            let values = values(array(po, &at, "values", 2)?, &format!("{at}.values"))?;
            let content_hash: String = get(po, &at, "content_hash")?;
            if !is_hash(&content_hash) {
                return Err(bad(
                    format!("{at}.content_hash"),
                    format!("'{content_hash}': expected fnv1a64: and 16 hex digits"),
                ));
            }
            let shared = |what: &str, i: usize| {
                bad(format!("{at}.{what}"), format!("the same as points[{i}]'s: each point is a run of its own"))
            };
            if let Some(&i) = files.get(&file).or_else(|| outs.get(&file)) {
                return Err(shared("file", i));
            }
            if let Some(&i) = outs.get(&out).or_else(|| files.get(&out)) {
                return Err(shared("out", i));
            }
            if out == file {
                return Err(bad(format!("{at}.out"), format!("'{out}': the same as its file")));
            }
            // -0 and 0 are one value.
            let tuple: Vec<u64> = values.iter().map(|v| (v + 0.0).to_bits()).collect();
            if let Some(&i) = tuples.get(&tuple) {
                return Err(shared("values", i));
            }
            files.insert(file.clone(), k);
            outs.insert(out.clone(), k);
            tuples.insert(tuple, k);
            points.push(Job { file, out, values, content_hash });
        }
        Ok(Manifest { schema_version: SCHEMA_VERSION, experiment, objective, sense, parameters, base, points })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest() -> String {
        serde_json::json!({
            "schema_version": 2,
            "experiment": "exp.toml",
            "objective": "risk",
            "sense": "minimize",
            "parameters": [{"key": "spec.task.min_probability", "kind": "spec", "name": "task"}],
            "base": [0.7],
            "points": [
                {"file": "point-0000.toml", "out": "point-0000", "values": [0.0], "content_hash": "fnv1a64:0123456789abcdef"},
                {"file": "point-0001.toml", "out": "point-0001", "values": [1.0], "content_hash": "fnv1a64:0123456789abcdef"}
            ]
        })
        .to_string()
    }

    fn err(from: &str, to: &str) -> String {
        let text = manifest();
        assert!(text.contains(from), "{from}");
        Manifest::parse(&text.replacen(from, to, 1)).unwrap_err().to_string()
    }

    #[test]
    fn manifests_are_read_with_types_and_every_field_checked() {
        let m = Manifest::parse(&manifest()).unwrap();
        assert_eq!(m.points.len(), 2);
        assert_eq!(m.parameters[0].parameter(), Parameter::Spec("task".into()));
        assert!(
            err("\"schema_version\":2", "\"schema_version\":1")
                .starts_with("schema_version: 1: jobs written by an older")
        );
        assert_eq!(err("\"sense\":\"minimize\"", "\"sense\":\"min\"").split(':').next(), Some("sense"));
        assert!(err("[0.7]", "[0.7, 0.1]").starts_with("base: 2 values: expected one per parameter"));
        assert!(err("[1.0]", "[1.5]").starts_with("points[1].values[0]: 1.5: outside [0, 1]"));
        assert!(err("[1.0]", "[\"x\"]").starts_with("points[1].values[0]: invalid type"));
        assert!(err("point-0001.toml", "../x.toml").starts_with("points[1].file: '../x.toml': expected a path inside"));
        assert!(err("point-0001.toml", "/etc/passwd").starts_with("points[1].file"));
        assert!(err("\"point-0001\"", "\"point-0000\"").starts_with("points[1].out: the same as points[0]'s"));
        assert!(err("[1.0]", "[0.0]").starts_with("points[1].values: the same as points[0]'s"));
        assert!(err("\"key\":\"spec.task.min_probability\"", "\"key\":\"spec.task\"").starts_with("parameters[0].key"));
        assert!(err("\"kind\":\"spec\"", "\"kind\":\"cost\"").starts_with("parameters[0].kind"));
        assert!(err("fnv1a64:0123456789abcdef", "abc").starts_with("points[0].content_hash"));
        assert!(
            err("\"objective\":\"risk\"", "\"objective\":\"risk\",\"extra\":1").starts_with("extra: unknown field")
        );
    }
}
