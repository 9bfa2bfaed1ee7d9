//! The trade-off study: the experiment's `[tradeoff]` table ([`TradeoffSettings`]) merged with the command
//! line's [`StudyFlags`] and checked once, into the one [`Study`] that `lcmdp tradeoff`, its job files and
//! [`crate::tradeoff`] read.

use serde::Deserialize;

use crate::Error;
use crate::parameter::{Names, Parameter, Slot};

/// The most grid points of one parameter (`steps`, `steps2`): each is a job file or a column of the heat map.
pub const MAX_STEPS: usize = 10_000;

/// The most grid points of a study in all (`steps * steps2`: the heat map's cells).
pub const MAX_GRID_POINTS: usize = 1_000_000;

/// The most job files of `lcmdp tradeoff --emit-jobs` (`steps`, times `steps2` with a second parameter): each
/// is an experiment file, a line of jobs.txt, a task of the Slurm array and an output folder of its own, and
/// `lcmdp collect` reads one report per point.
pub const MAX_JOB_POINTS: usize = 10_000;

/// `[tradeoff]`: the trade-off study of the experiment as written, what `lcmdp tradeoff` computes when no
/// `--vary` is given. [`Study::new`] merges it with the command line's [`StudyFlags`] and checks it.
#[derive(Debug, Deserialize, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TradeoffSettings {
    /// The parameter: `bound.<cost>` or `spec.<name>.min_probability`.
    #[serde(deserialize_with = "parameter_key")]
    pub vary: Parameter,
    /// The interval's start.
    pub from: f64,
    /// The interval's end.
    pub to: f64,
    /// A second parameter: one exact curve of `vary` per value of it.
    #[serde(default, deserialize_with = "optional_parameter_key")]
    pub vary2: Option<Parameter>,
    /// The second parameter's start.
    #[serde(default)]
    pub from2: Option<f64>,
    /// The second parameter's end.
    #[serde(default)]
    pub to2: Option<f64>,
    /// Values of the second parameter, evenly spaced (default 11).
    #[serde(default)]
    pub steps2: Option<usize>,
    /// Grid points of `vary` for job files and the heat map's columns (default 41).
    #[serde(default)]
    pub steps: Option<usize>,
    /// Also write the policy at each vertex of the curve (default `false`).
    #[serde(default)]
    pub policies: bool,
    /// Start each solve from the earlier solves' work ([`lp_solver::solve_warm`]; default `true`). `false`
    /// solves every point cold, to measure what the warm starts save.
    #[serde(default = "default_true")]
    pub warm_starts: bool,
}

fn default_true() -> bool {
    true
}

fn parameter_key<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Parameter, D::Error> {
    let key = String::deserialize(d)?;
    Parameter::parse(&key).map_err(serde::de::Error::custom)
}

fn optional_parameter_key<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Parameter>, D::Error> {
    parameter_key(d).map(Some)
}

/// What the command line says about the study; each field overrides the table's.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StudyFlags {
    /// `--vary`.
    pub vary: Option<Parameter>,
    /// `--from`.
    pub from: Option<f64>,
    /// `--to`.
    pub to: Option<f64>,
    /// `--vary2`.
    pub vary2: Option<Parameter>,
    /// `--from2`.
    pub from2: Option<f64>,
    /// `--to2`.
    pub to2: Option<f64>,
    /// `--steps2`.
    pub steps2: Option<usize>,
    /// `--steps`.
    pub steps: Option<usize>,
    /// `--policies` (adds to the table's `policies`).
    pub policies: bool,
    /// `--cold` (turns the table's `warm_starts` off).
    pub cold: bool,
    /// `--emit-jobs`: the grid is written as job files, at most [`MAX_JOB_POINTS`] of them.
    pub jobs: bool,
}

/// One varied right-hand side over an interval, resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter, with its name as the experiment spells it.
    pub parameter: Parameter,
    /// Which bound or spec it is.
    pub slot: Slot,
    /// The interval's start.
    pub from: f64,
    /// The interval's end (`from < to`).
    pub to: f64,
}

/// The study, merged and checked: one exact curve along `first`, or one per value of `second`.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The curve's parameter.
    pub first: Axis,
    /// The second parameter of a surface, with its number of evenly spaced values.
    pub second: Option<(Axis, usize)>,
    /// Grid points of `first` for job files and the heat map's columns (2 to [`MAX_STEPS`]).
    pub steps: usize,
    /// Write the policy at each vertex of the curve.
    pub policies: bool,
    /// Start each solve from the earlier solves' work.
    pub warm_starts: bool,
}

/// Where a value of the study came from: the flag or the table field, for messages.
#[derive(Clone, Copy)]
enum From {
    Flag,
    Table,
}

impl From {
    fn name(self, flag: &str, field: &str) -> String {
        match self {
            From::Flag => flag.to_string(),
            From::Table => format!("tradeoff.{field}"),
        }
    }
}

impl Study {
    /// Merges the flags over the table (`--vary`, or the table, is required; the table's interval goes with
    /// the table's parameter only) and checks the result against the experiment's bounds and specs: known
    /// parameters whose keys name them alone, two different ones, intervals finite and inside the parameters'
    /// domains, step counts from 2 to [`MAX_STEPS`] and at most [`MAX_GRID_POINTS`] grid points (at most
    /// [`MAX_JOB_POINTS`] with [`StudyFlags::jobs`]). Where the grid is used (a second parameter, job files) its
    /// values must be distinct numbers and each interval's width a finite one.
    ///
    /// # Errors
    /// [`Error::Field`] naming the flag (`--vary`, `--from`, ...) or the table field (`tradeoff.vary`, ...).
    pub fn new(
        table: Option<&TradeoffSettings>,
        flags: &StudyFlags,
        names: Names<'_>,
        file: &str,
    ) -> Result<Study, Error> {
        let field = |f: String, message: String| Error::Field { file: file.to_string(), field: f, message };
        let (vary, vary_from) = match (&flags.vary, table) {
            (Some(v), _) => (v.clone(), From::Flag),
            (None, Some(t)) => (t.vary.clone(), From::Table),
            (None, None) => {
                return Err(field(
                    "--vary".into(),
                    format!(
                        "not given, and {file} has no [tradeoff] table (expected --vary bound.<cost> or --vary \
                         spec.<name>.min_probability with --from and --to)"
                    ),
                ));
            }
        };
        // The table's interval goes with the table's parameter.
        let same = table.filter(|t| t.vary == vary);
        let pick = |flag: Option<f64>, t: Option<f64>, name: &str| -> Result<(f64, From), Error> {
            match (flag, t) {
                (Some(v), _) => Ok((v, From::Flag)),
                (None, Some(v)) => Ok((v, From::Table)),
                (None, None) => Err(field(name.into(), format!("expected a number with --vary {}", vary.key()))),
            }
        };
        let (from, from_from) = pick(flags.from, same.map(|t| t.from), "--from")?;
        let (to, to_from) = pick(flags.to, same.map(|t| t.to), "--to")?;
        let interval_from =
            if matches!((from_from, to_from), (From::Table, From::Table)) { From::Table } else { From::Flag };
        let first = axis(&vary, vary_from, (from, to), interval_from, ("--vary", "--from", "--to"), names, &field)?;
        // Where a grid that does not fit is named: its step count when given, else its interval.
        let interval = |from: From, (flag_a, flag_b): (&str, &str), (a, b): (f64, f64)| match from {
            From::Flag => format!("{flag_a} {} {flag_b} {}", num(a), num(b)),
            From::Table => From::Table.name(flag_a, &flag_a[2..]),
        };
        let first_at = interval(interval_from, ("--from", "--to"), (from, to));
        // The table's second parameter only goes with the table's first one.
        let table2 = table.filter(|_| flags.vary.is_none());
        let (vary2, vary2_from) = match (&flags.vary2, table2.and_then(|t| t.vary2.as_ref())) {
            (Some(v), _) => (Some(v.clone()), From::Flag),
            (None, Some(v)) => (Some(v.clone()), From::Table),
            (None, None) => (None, From::Table),
        };
        let same2 = table.filter(|t| t.vary2.is_some() && t.vary2 == vary2);
        let from2 = flags.from2.map(|v| (v, From::Flag)).or(same2.and_then(|t| t.from2).map(|v| (v, From::Table)));
        let to2 = flags.to2.map(|v| (v, From::Flag)).or(same2.and_then(|t| t.to2).map(|v| (v, From::Table)));
        let steps_of = |flag: Option<usize>, t: Option<usize>, default: usize| match (flag, t) {
            (Some(v), _) => (v, From::Flag),
            (None, Some(v)) => (v, From::Table),
            (None, None) => (default, From::Table),
        };
        let given = |flag: Option<usize>, t: Option<usize>| flag.is_some() || t.is_some();
        let (steps, steps_from) = steps_of(flags.steps, table.and_then(|t| t.steps), 41);
        check_steps(steps, &steps_from.name("--steps", "steps"), &field)?;
        if flags.jobs && steps > MAX_JOB_POINTS {
            return Err(field(
                steps_from.name("--steps", "steps"),
                format!("{steps} job files is more than the limit of {MAX_JOB_POINTS} (--emit-jobs)"),
            ));
        }
        let second = match vary2 {
            None => {
                if let Some((_, f)) = from2.or(to2) {
                    return Err(field(f.name("--from2", "from2"), "given without --vary2".into()));
                }
                None
            }
            Some(v2) => {
                let ((a, fa), (b, fb)) = match (from2, to2) {
                    (Some(a), Some(b)) => (a, b),
                    _ => {
                        return Err(field(
                            vary2_from.name("--vary2", "vary2"),
                            match vary2_from {
                                From::Flag => "needs --from2 and --to2".into(),
                                From::Table => "give vary2, from2 and to2 together".into(),
                            },
                        ));
                    }
                };
                let at = if matches!((fa, fb), (From::Table, From::Table)) { From::Table } else { From::Flag };
                let second = axis(&v2, vary2_from, (a, b), at, ("--vary2", "--from2", "--to2"), names, &field)?;
                if second.slot == first.slot {
                    return Err(field(
                        vary2_from.name("--vary2", "vary2"),
                        format!("{}: must differ from {}", v2.key(), vary_from.name("--vary", "vary")),
                    ));
                }
                let (steps2, steps2_from) = steps_of(flags.steps2, table2.and_then(|t| t.steps2), 11);
                let at = steps2_from.name("--steps2", "steps2");
                check_steps(steps2, &at, &field)?;
                if steps.saturating_mul(steps2) > MAX_GRID_POINTS {
                    return Err(field(
                        at,
                        format!(
                            "{steps} x {steps2} grid points is more than the limit of {MAX_GRID_POINTS} (--steps \
                             times --steps2)"
                        ),
                    ));
                }
                if flags.jobs && steps.saturating_mul(steps2) > MAX_JOB_POINTS {
                    return Err(field(
                        at,
                        format!(
                            "{steps} x {steps2} job files is more than the limit of {MAX_JOB_POINTS} (--emit-jobs, \
                             --steps times --steps2)"
                        ),
                    ));
                }
                let grid_at = if given(flags.steps2, table2.and_then(|t| t.steps2)) {
                    at
                } else {
                    interval(
                        match (fa, fb) {
                            (From::Table, From::Table) => From::Table,
                            _ => From::Flag,
                        },
                        ("--from2", "--to2"),
                        (a, b),
                    )
                };
                check_grid(&second, steps2, &grid_at, &field)?;
                Some((second, steps2))
            }
        };
        if flags.jobs || second.is_some() {
            let at = if given(flags.steps, table.and_then(|t| t.steps)) {
                steps_from.name("--steps", "steps")
            } else {
                first_at
            };
            check_grid(&first, steps, &at, &field)?;
        }
        Ok(Study {
            first,
            second,
            steps,
            policies: flags.policies || table.is_some_and(|t| t.policies),
            warm_starts: !flags.cold && table.is_none_or(|t| t.warm_starts),
        })
    }

    /// `n` evenly spaced values of the second parameter (empty without one).
    pub fn second_values(&self) -> Vec<f64> {
        self.second.as_ref().map_or_else(Vec::new, |(a, n)| linspace(a.from, a.to, *n))
    }
}

/// `n` evenly spaced values from `a` to `b`, both included (`a` alone for `n <= 1`); also when `b - a` is
/// beyond the largest float.
pub fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n <= 1 {
        return vec![a];
    }
    let d = b - a;
    let at = |k: usize| {
        let t = k as f64 / (n - 1) as f64;
        if d.is_finite() { a + d * k as f64 / (n - 1) as f64 } else { a * (1.0 - t) + b * t }
    };
    (0..n).map(|k| if k + 1 == n { b } else { at(k) }).collect()
}

/// A number for a message: as Rust writes it, in exponent form beyond 1e16 and below 1e-5 (`1.7e308`, not
/// 309 digits).
pub fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-5..1e16).contains(&v.abs()) { format!("{v:e}") } else { format!("{v}") }
}

/// The grid of `axis` with `n` values must be `n` distinct numbers over an interval of finite width (a
/// heat map's cells, the job files' values).
fn check_grid(axis: &Axis, n: usize, at: &str, field: &dyn Fn(String, String) -> Error) -> Result<(), Error> {
    let (a, b) = (axis.from, axis.to);
    // The heat map's cells reach half a cell beyond the outer values.
    let w = b - a;
    if !(w.is_finite() && (a - w / 2.0).is_finite() && (b + w / 2.0).is_finite()) {
        return Err(field(
            at.to_string(),
            format!("a grid over [{}, {}]: too wide, its figure's axis is beyond the largest number", num(a), num(b)),
        ));
    }
    if w <= 1e-12 * a.abs().max(b.abs()) || linspace(a, b, n).windows(2).any(|q| q[1] <= q[0]) {
        return Err(field(
            at.to_string(),
            format!(
                "{n} values over [{}, {}] are not distinct numbers: the interval is too narrow for them",
                num(a),
                num(b)
            ),
        ));
    }
    Ok(())
}

fn check_steps(n: usize, at: &str, field: &dyn Fn(String, String) -> Error) -> Result<(), Error> {
    if n < 2 {
        return Err(field(at.to_string(), format!("{n}: expected at least 2")));
    }
    if n > MAX_STEPS {
        return Err(field(at.to_string(), format!("{n} is more than the limit of {MAX_STEPS} grid points")));
    }
    Ok(())
}

/// Resolves `p` and checks its interval; messages name the flags or the table's fields.
fn axis(
    p: &Parameter,
    p_from: From,
    (a, b): (f64, f64),
    interval_from: From,
    (flag, flag_a, flag_b): (&str, &str, &str),
    names: Names<'_>,
    field: &dyn Fn(String, String) -> Error,
) -> Result<Axis, Error> {
    let slot = p.resolve(names).map_err(|m| match p_from {
        From::Flag => field(format!("{flag} {}", p.key()), m),
        From::Table => field(From::Table.name(flag, &flag[2..]), m),
    })?;
    let parameter = Parameter::of(slot, names);
    // Every table and job file names the parameter by its key: it must name this bound or spec alone.
    let named = Parameter::parse(&parameter.key()).ok().and_then(|k| k.resolve(names).ok());
    if named != Some(slot) {
        let what = parameter.what();
        let m = match named {
            Some(other) => format!(
                "the key {} of {what} '{}' names '{}' instead: rename one of them",
                parameter.key(),
                parameter.name(),
                Parameter::of(other, names).name()
            ),
            None => format!("{what} '{}' has no key that names it: rename it", parameter.name()),
        };
        return Err(match p_from {
            From::Flag => field(format!("{flag} {}", p.key()), m),
            From::Table => field(From::Table.name(flag, &flag[2..]), m),
        });
    }
    let (lo, hi) = parameter.domain();
    let finite = a.is_finite() && b.is_finite() && a < b;
    if finite && a >= lo && b <= hi {
        return Ok(Axis { parameter, slot, from: a, to: b });
    }
    Err(match interval_from {
        From::Flag if !finite => {
            field(format!("{flag_a} {a} {flag_b} {b}"), format!("expected finite numbers with {} < {}", flag_a, flag_b))
        }
        From::Flag => field(
            format!("{flag_a} {a} {flag_b} {b}"),
            format!("{} is a probability, expected values in [0, 1]", parameter.key()),
        ),
        From::Table => field(
            From::Table.name(flag_a, &flag_a[2..]),
            format!(
                "[{a}, {b}]: expected finite numbers with {} < {}{}",
                &flag_a[2..],
                &flag_b[2..],
                if parameter.is_probability() { ", inside [0, 1] (a probability)" } else { "" }
            ),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> (Vec<&'static str>, Vec<&'static str>) {
        (vec!["length"], vec!["task"])
    }

    fn table(vary: &str, from: f64, to: f64) -> TradeoffSettings {
        TradeoffSettings {
            vary: Parameter::parse(vary).unwrap(),
            from,
            to,
            vary2: None,
            from2: None,
            to2: None,
            steps2: None,
            steps: None,
            policies: false,
            warm_starts: true,
        }
    }

    fn err(t: Option<&TradeoffSettings>, f: &StudyFlags) -> String {
        let (b, s) = names();
        Study::new(t, f, Names { bounds: &b, specs: &s, chance: &[] }, "x.toml").unwrap_err().to_string()
    }

    #[test]
    fn flags_override_the_table_and_messages_name_their_origin() {
        let (b, s) = names();
        let n = Names { bounds: &b, specs: &s, chance: &[] };
        let t = table("bound.length", 1.0, 2.0);
        let s0 = Study::new(Some(&t), &StudyFlags::default(), n, "x.toml").unwrap();
        assert_eq!((s0.first.slot, s0.first.from, s0.first.to, s0.steps), (Slot::Bound(0), 1.0, 2.0, 41));
        assert!(s0.warm_starts && !s0.policies && s0.second.is_none());
        let flags = StudyFlags { from: Some(1.5), cold: true, ..StudyFlags::default() };
        let s1 = Study::new(Some(&t), &flags, n, "x.toml").unwrap();
        assert_eq!((s1.first.from, s1.first.to, s1.warm_starts), (1.5, 2.0, false));
        // A flag's parameter other than the table's does not take the table's interval.
        let flags = StudyFlags { vary: Some(Parameter::parse("spec.task").unwrap()), ..StudyFlags::default() };
        assert_eq!(err(Some(&t), &flags), "x.toml: --from: expected a number with --vary spec.task.min_probability");
        assert_eq!(
            err(Some(&table("bound.foo", 1.0, 2.0)), &StudyFlags::default()),
            "x.toml: tradeoff.vary: no bound on cost 'foo' (bounded: length)"
        );
        assert_eq!(
            err(Some(&table("spec.task", 0.0, 2.0)), &StudyFlags::default()),
            "x.toml: tradeoff.from: [0, 2]: expected finite numbers with from < to, inside [0, 1] (a probability)"
        );
        let flags = StudyFlags {
            vary: Some(Parameter::parse("bound.length").unwrap()),
            from: Some(3.0),
            to: Some(2.0),
            ..StudyFlags::default()
        };
        assert_eq!(err(None, &flags), "x.toml: --from 3 --to 2: expected finite numbers with --from < --to");
        let flags = StudyFlags { to: Some(f64::INFINITY), ..flags };
        assert!(err(None, &flags).contains("expected finite numbers"));
    }

    #[test]
    fn step_counts_are_bounded_before_anything_is_allocated() {
        let t = table("bound.length", 1.0, 2.0);
        let flags = StudyFlags { steps: Some(usize::MAX), ..StudyFlags::default() };
        assert!(
            err(Some(&t), &flags)
                .ends_with(&format!("--steps: {} is more than the limit of 10000 grid points", usize::MAX))
        );
        let flags = StudyFlags {
            vary2: Some(Parameter::parse("spec.task").unwrap()),
            from2: Some(0.0),
            to2: Some(1.0),
            steps: Some(10_000),
            steps2: Some(10_000),
            ..StudyFlags::default()
        };
        assert!(err(Some(&t), &flags).contains("--steps2: 10000 x 10000 grid points is more than the limit"));
        let flags = StudyFlags { steps2: Some(1), ..flags };
        assert!(err(Some(&t), &flags).ends_with("--steps2: 1: expected at least 2"));
        let flags = StudyFlags { vary2: Some(Parameter::parse("bound.length").unwrap()), steps2: None, ..flags };
        assert!(err(Some(&t), &flags).ends_with("--vary2: bound.length: must differ from tradeoff.vary"));
    }

    /// `--emit-jobs` writes at most `MAX_JOB_POINTS` job files; the grid it writes (and a heat map's) has
    /// distinct values over a width that is a number.
    #[test]
    fn job_files_and_grids_are_bounded() {
        let (b, s) = names();
        let n = Names { bounds: &b, specs: &s, chance: &[] };
        let t = table("bound.length", 1.0, 2.0);
        let surface = |steps, steps2, jobs| StudyFlags {
            vary2: Some(Parameter::parse("spec.task").unwrap()),
            from2: Some(0.0),
            to2: Some(1.0),
            steps: Some(steps),
            steps2: Some(steps2),
            jobs,
            ..StudyFlags::default()
        };
        // 101 x 100 grid points are fine for a heat map, not as job files.
        assert!(Study::new(Some(&t), &surface(101, 100, false), n, "x.toml").is_ok());
        assert!(err(Some(&t), &surface(101, 100, true)).ends_with(
            "--steps2: 101 x 100 job files is more than the limit of 10000 (--emit-jobs, --steps times --steps2)"
        ));
        assert!(Study::new(Some(&t), &surface(100, 100, true), n, "x.toml").is_ok());
        let jobs = |from: f64, to: f64, steps| StudyFlags {
            from: Some(from),
            to: Some(to),
            steps: Some(steps),
            jobs: true,
            ..StudyFlags::default()
        };
        let e = err(Some(&t), &jobs(-1.7e308, 1.7e308, 3));
        assert!(
            e.ends_with(
                "--steps: a grid over [-1.7e308, 1.7e308]: too wide, its figure's axis is beyond the largest number"
            ),
            "{e}"
        );
        assert!(
            err(Some(&t), &jobs(1.0, 1.0 + 1e-15, 41))
                .contains("--steps: 41 values over [1, 1.000000000000001] are not distinct numbers")
        );
        // The curve alone needs no grid: the same intervals are fine without job files.
        let curve = StudyFlags { jobs: false, ..jobs(-1.7e308, 1.7e308, 3) };
        assert!(Study::new(Some(&t), &curve, n, "x.toml").is_ok());
        assert!(Study::new(Some(&t), &jobs(1.0, 1e9, 10_000), n, "x.toml").is_ok());
        assert_eq!(linspace(-1.7e308, 1.7e308, 3), vec![-1.7e308, 0.0, 1.7e308]);
        assert_eq!(linspace(1.0, 2.0, 3), vec![1.0, 1.5, 2.0]);
    }

    /// A spec named `t` beside one named `t.min_probability`: the key `spec.t.min_probability` names the second,
    /// so the first has no key of its own and is refused (tables and job files name parameters by key).
    #[test]
    fn parameters_whose_key_names_another_are_refused() {
        let bounds = vec!["length"];
        let specs = vec!["t", "t.min_probability", "a.b,c"];
        let n = Names { bounds: &bounds, specs: &specs, chance: &[] };
        let flags = |key: &str| StudyFlags {
            vary: Some(Parameter::parse(key).unwrap()),
            from: Some(0.0),
            to: Some(1.0),
            ..StudyFlags::default()
        };
        let e = Study::new(None, &flags("spec.t"), n, "x.toml").unwrap_err().to_string();
        assert_eq!(
            e,
            "x.toml: --vary spec.t.min_probability: the key spec.t.min_probability of spec 't' names \
             't.min_probability' instead: rename one of them"
        );
        let s = Study::new(None, &flags("spec.t.min_probability"), n, "x.toml").unwrap();
        assert_eq!(s.first.slot, Slot::Spec(1));
        let s = Study::new(None, &flags("spec.a.b,c"), n, "x.toml").unwrap();
        assert_eq!((s.first.slot, s.first.parameter.key()), (Slot::Spec(2), "spec.a.b,c.min_probability".to_string()));
    }
}
