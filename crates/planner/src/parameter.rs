//! A right-hand side that a trade-off study varies or [`crate::Task::set`] moves: a cost budget, a spec's
//! probability bound, or a chance bound's probability or budget, named as in the experiment file.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A right-hand side, by name: `bound.<cost>` (the `max` of the bound on that cost),
/// `spec.<name>.min_probability` (the probability bound of that spec), `chance.<name>.min_probability` (the
/// probability of a chance bound) or `chance.<name>.budget` (its budget).
///
/// Names may contain dots: [`Parameter::resolve`] matches the name as written first, and only then without
/// a trailing `.max` or `.min_probability`. A chance bound's `.budget` suffix is always the suffix.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, rename_all = "snake_case", tag = "kind", content = "name")]
pub enum Parameter {
    /// `bound.<cost>`: the `max` of the bound on that cost.
    Bound(String),
    /// `spec.<name>.min_probability`: the probability bound of that spec.
    Spec(String),
    /// `chance.<name>.min_probability`: the probability a chance bound's total must stay within its budget
    /// with.
    Chance(String),
    /// `chance.<name>.budget`: a chance bound's budget.
    ChanceBudget(String),
}

/// A resolved [`Parameter`]: the index of the bound, the spec or the chance bound, in the experiment's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slot {
    /// The `i`-th `[[bound]]`.
    Bound(usize),
    /// The `j`-th spec.
    Spec(usize),
    /// The probability of the `k`-th `[[chance]]`.
    Chance(usize),
    /// The budget of the `k`-th `[[chance]]`.
    ChanceBudget(usize),
}

impl Slot {
    /// Larger values are feasible for more problems (a budget), or for fewer (a probability).
    pub fn feasible_above(self) -> bool {
        matches!(self, Slot::Bound(_) | Slot::ChanceBudget(_))
    }

    /// Whether it is a probability bound (of a spec or a chance bound).
    pub fn is_probability(self) -> bool {
        matches!(self, Slot::Spec(_) | Slot::Chance(_))
    }

    /// The index of its probability row among the LP's reach bounds (the specs, then the chance bounds:
    /// [`crate::Task::problem`]), with `specs` specs; `None` for a budget.
    pub fn reach_row(self, specs: usize) -> Option<usize> {
        match self {
            Slot::Spec(j) => Some(j),
            Slot::Chance(k) => Some(specs + k),
            Slot::Bound(_) | Slot::ChanceBudget(_) => None,
        }
    }
}

/// The names a [`Parameter`] resolves against: the bounded costs, the specs and the chance bounds, each in the
/// experiment's order.
#[derive(Debug, Clone, Copy)]
pub struct Names<'a> {
    /// The cost of each `[[bound]]`.
    pub bounds: &'a [&'a str],
    /// The name of each spec.
    pub specs: &'a [&'a str],
    /// The name of each `[[chance]]`.
    pub chance: &'a [&'a str],
}

impl Parameter {
    /// Reads `bound.<cost>` (or `bound.<cost>.max`), `spec.<name>.min_probability` (or `spec.<name>`),
    /// `chance.<name>.min_probability` (or `chance.<name>`) and `chance.<name>.budget`. The name is kept as
    /// written (but for `.budget`); [`Parameter::resolve`] decides which suffix is part of it.
    ///
    /// # Errors
    /// A one-line message saying what was expected.
    pub fn parse(s: &str) -> Result<Parameter, String> {
        let bad = || {
            format!(
                "'{s}': expected bound.<cost>, spec.<name>.min_probability, chance.<name>.min_probability or \
                 chance.<name>.budget"
            )
        };
        let (make, rest): (fn(String) -> Parameter, &str) = if let Some(rest) = s.strip_prefix("bound.") {
            (Parameter::Bound, rest)
        } else if let Some(rest) = s.strip_prefix("spec.") {
            (Parameter::Spec, rest)
        } else if let Some(rest) = s.strip_prefix("chance.") {
            match rest.strip_suffix(".budget") {
                Some(name) if !name.is_empty() => return Ok(Parameter::ChanceBudget(name.to_string())),
                Some(_) => return Err(bad()),
                None => (Parameter::Chance, rest),
            }
        } else {
            return Err(bad());
        };
        let suffix = match make(String::new()) {
            Parameter::Bound(_) => ".max",
            _ => ".min_probability",
        };
        if rest.is_empty() || rest == &suffix[1..] || rest.strip_suffix(suffix).is_some_and(str::is_empty) {
            return Err(bad());
        }
        Ok(make(rest.to_string()))
    }

    /// Its key: `bound.<cost>`, `spec.<name>.min_probability`, `chance.<name>.min_probability` or
    /// `chance.<name>.budget` (a name as written that already ends in `.min_probability` gets no second one).
    /// [`Parameter::parse`] of the key resolves to the same slot.
    pub fn key(&self) -> String {
        match self {
            Parameter::Bound(c) => format!("bound.{c}"),
            Parameter::Spec(n) if n.ends_with(".min_probability") => format!("spec.{n}"),
            Parameter::Spec(n) => format!("spec.{n}.min_probability"),
            Parameter::Chance(n) if n.ends_with(".min_probability") => format!("chance.{n}"),
            Parameter::Chance(n) => format!("chance.{n}.min_probability"),
            Parameter::ChanceBudget(n) => format!("chance.{n}.budget"),
        }
    }

    /// The name as written (after `bound.`, `spec.` or `chance.`, without a `.budget`).
    pub fn name(&self) -> &str {
        match self {
            Parameter::Bound(n) | Parameter::Spec(n) | Parameter::Chance(n) | Parameter::ChanceBudget(n) => n,
        }
    }

    /// Which bound, spec or chance bound of `names` it is: the name as written, else without the key's suffix
    /// (`.max`, `.min_probability`).
    ///
    /// # Errors
    /// A one-line message naming what there is instead, e.g. `no bound on cost 'foo' (bounded: length)`.
    pub fn resolve(&self, names: Names<'_>) -> Result<Slot, String> {
        let find = |list: &[&str], name: &str, suffix: &str| {
            list.iter().position(|n| *n == name).or_else(|| {
                let stem = name.strip_suffix(suffix)?;
                list.iter().position(|n| *n == stem)
            })
        };
        let listed = |list: &[&str]| if list.is_empty() { "none".to_string() } else { list.join(", ") };
        let no_chance = |n: &str| format!("no chance bound named '{n}' (chance bounds: {})", listed(names.chance));
        match self {
            Parameter::Bound(c) => find(names.bounds, c, ".max")
                .map(Slot::Bound)
                .ok_or_else(|| format!("no bound on cost '{c}' (bounded: {})", listed(names.bounds))),
            Parameter::Spec(n) => find(names.specs, n, ".min_probability")
                .map(Slot::Spec)
                .ok_or_else(|| format!("no spec named '{n}' (specs: {})", listed(names.specs))),
            Parameter::Chance(n) => {
                find(names.chance, n, ".min_probability").map(Slot::Chance).ok_or_else(|| no_chance(n))
            }
            Parameter::ChanceBudget(n) => {
                names.chance.iter().position(|c| c == n).map(Slot::ChanceBudget).ok_or_else(|| no_chance(n))
            }
        }
    }

    /// The parameter of `slot` in `names`, with the name exactly as there (the canonical form).
    pub fn of(slot: Slot, names: Names<'_>) -> Parameter {
        match slot {
            Slot::Bound(i) => Parameter::Bound(names.bounds[i].to_string()),
            Slot::Spec(j) => Parameter::Spec(names.specs[j].to_string()),
            Slot::Chance(k) => Parameter::Chance(names.chance[k].to_string()),
            Slot::ChanceBudget(k) => Parameter::ChanceBudget(names.chance[k].to_string()),
        }
    }

    /// The values it may take: any finite number for a budget, `[0, 1]` for a probability.
    pub fn domain(&self) -> (f64, f64) {
        match self {
            Parameter::Bound(_) | Parameter::ChanceBudget(_) => (f64::MIN, f64::MAX),
            Parameter::Spec(_) | Parameter::Chance(_) => (0.0, 1.0),
        }
    }

    /// Whether it is a probability bound.
    pub fn is_probability(&self) -> bool {
        matches!(self, Parameter::Spec(_) | Parameter::Chance(_))
    }

    /// What it names, for messages: `spec`, `chance bound` or `the bound on`.
    pub fn what(&self) -> &'static str {
        match self {
            Parameter::Bound(_) => "the bound on",
            Parameter::Spec(_) => "spec",
            Parameter::Chance(_) | Parameter::ChanceBudget(_) => "chance bound",
        }
    }
}

impl std::fmt::Display for Parameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.key())
    }
}

impl std::str::FromStr for Parameter {
    type Err = String;

    fn from_str(s: &str) -> Result<Parameter, String> {
        Parameter::parse(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_parse() {
        assert_eq!(Parameter::parse("bound.length"), Ok(Parameter::Bound("length".into())));
        assert_eq!(Parameter::parse("bound.length.max"), Ok(Parameter::Bound("length.max".into())));
        assert_eq!(Parameter::parse("spec.task.min_probability"), Ok(Parameter::Spec("task.min_probability".into())));
        assert_eq!(Parameter::parse("spec.task"), Ok(Parameter::Spec("task".into())));
        assert!(Parameter::parse("length").unwrap_err().contains("expected bound.<cost>"));
        assert!(Parameter::parse("bound.").is_err());
        assert!(Parameter::parse("bound..max").is_err());
        assert!(Parameter::parse("spec.min_probability").is_err());
        assert_eq!(Parameter::parse("chance.c.budget"), Ok(Parameter::ChanceBudget("c".into())));
        assert_eq!(Parameter::parse("chance.c"), Ok(Parameter::Chance("c".into())));
        assert!(Parameter::parse("chance..budget").is_err());
        assert!(Parameter::parse("chance.min_probability").is_err());
        assert_eq!(Parameter::Spec("t".into()).key(), "spec.t.min_probability");
    }

    /// A name as written wins over the same name without the suffix; dots inside names work.
    #[test]
    fn names_with_dots_resolve() {
        let bounds = ["length", "e.max", "e"];
        let specs = ["task", "a.b"];
        let chance = ["length<=150", "x.budget"];
        let names = Names { bounds: &bounds, specs: &specs, chance: &chance };
        let r = |s: &str| Parameter::parse(s).unwrap().resolve(names);
        assert_eq!(r("bound.length"), Ok(Slot::Bound(0)));
        assert_eq!(r("bound.length.max"), Ok(Slot::Bound(0)));
        assert_eq!(r("bound.e.max"), Ok(Slot::Bound(1)));
        assert_eq!(r("bound.e.max.max"), Ok(Slot::Bound(1)));
        assert_eq!(r("bound.e"), Ok(Slot::Bound(2)));
        assert_eq!(r("spec.a.b"), Ok(Slot::Spec(1)));
        assert_eq!(r("spec.a.b.min_probability"), Ok(Slot::Spec(1)));
        assert_eq!(r("bound.foo").unwrap_err(), "no bound on cost 'foo' (bounded: length, e.max, e)");
        assert_eq!(r("spec.nope").unwrap_err(), "no spec named 'nope' (specs: task, a.b)");
        assert_eq!(Parameter::of(Slot::Bound(1), names).key(), "bound.e.max");
        assert_eq!(r("chance.length<=150"), Ok(Slot::Chance(0)));
        assert_eq!(r("chance.length<=150.min_probability"), Ok(Slot::Chance(0)));
        assert_eq!(r("chance.length<=150.budget"), Ok(Slot::ChanceBudget(0)));
        assert_eq!(r("chance.x.budget.budget"), Ok(Slot::ChanceBudget(1)));
        assert_eq!(r("chance.x.budget.min_probability"), Ok(Slot::Chance(1)));
        assert_eq!(r("chance.x"), Err("no chance bound named 'x' (chance bounds: length<=150, x.budget)".into()));
        assert_eq!(Parameter::of(Slot::ChanceBudget(0), names).key(), "chance.length<=150.budget");
        assert_eq!(Parameter::of(Slot::Chance(0), names).key(), "chance.length<=150.min_probability");
    }
}
