//! `lcmdp tradeoff --emit-jobs DIR`: one experiment file per grid point and the files to run them (GNU
//! parallel, a Slurm job array), with the manifest `lcmdp collect` reads back.

use std::fmt::Write as _;
use std::path::Path;

use planner::study::linspace;
use planner::{Experiment, Slot, Study};

use super::{TradeoffArgs, input};
use crate::error::{Error, Outcome};
use crate::output::{Output, print_stdout};

/// The manifest of `--emit-jobs` (DIR/jobs.json), read back by `lcmdp collect`.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// 1.
    pub schema_version: u32,
    /// The base experiment file.
    pub experiment: String,
    /// The objective cost and `minimize` or `maximize`.
    pub objective: String,
    /// `minimize` or `maximize`.
    pub sense: String,
    /// The parameters' keys: one, or two (the first varies along x, the second along y).
    pub parameters: Vec<String>,
    /// The base experiment's values of the parameters.
    pub base: Vec<f64>,
    /// The points.
    pub points: Vec<Job>,
}

/// One emitted run.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Job {
    /// The experiment file of this point, relative to the jobs folder.
    pub file: String,
    /// Its output folder, relative to the jobs folder.
    pub out: String,
    /// The parameters' values, in the manifest's order.
    pub values: Vec<f64>,
}

/// `--emit-jobs DIR`: one experiment file per grid point, `jobs.txt` (one `lcmdp run` per line), `slurm.sh`
/// (a job array over those lines) and `jobs.json` (what `lcmdp collect` reads).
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
            set_in_table(&mut table, *slot, v)?;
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
        jobs.push(Job { file: format!("{name}.toml"), out: name, values: values.clone() });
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
        schema_version: 1,
        experiment: path.display().to_string(),
        objective: exp.objective.cost().to_string(),
        sense: if exp.objective.sense() == lp_solver::Sense::Minimize { "minimize" } else { "maximize" }.into(),
        parameters: params.iter().map(|p| p.key()).collect(),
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

/// Sets `bound[i].max` or `spec[j].min_probability` in the experiment file's table.
fn set_in_table(table: &mut toml::Table, slot: Slot, v: f64) -> Result<(), Error> {
    let (key, k, field) = match slot {
        Slot::Bound(i) => ("bound", i, "max"),
        Slot::Spec(j) => ("spec", j, "min_probability"),
    };
    let entry = match table.get_mut(key) {
        Some(toml::Value::Array(a)) => a.get_mut(k).and_then(|v| v.as_table_mut()),
        Some(toml::Value::Table(t)) if k == 0 => Some(t),
        _ => None,
    };
    let entry = entry.ok_or_else(|| input(format!("{key}[{k}]: not found in the experiment file")))?;
    entry.insert(field.into(), toml::Value::Float(v));
    Ok(())
}
